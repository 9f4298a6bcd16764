# Copyright 2026 The corexy_sim Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Tests of the article's figures: each figure's data against the model, PNGs written."""

import os

from corexy_sim.errors import OFFLINE_EXTRA
from corexy_sim.model import dead_zone
from corexy_sim.model.friction import group_capacities
import numpy as np
import pytest

pytest.importorskip('matplotlib', reason=f'the figures need matplotlib: {OFFLINE_EXTRA}')

from corexy_sim.model.dynamics import input_gain  # noqa: E402, I100 (after the skip)
from corexy_sim.model.params import CoreXYParams  # noqa: E402
from corexy_sim.offline import plots as figures  # noqa: E402


def _png(data):
    assert os.path.getsize(data['path']) > 1000


def test_fig4_fig5(tmp_path):
    d4 = figures.fig4(str(tmp_path), duration=1.5, dpi=30)
    _png(d4)
    assert np.abs(d4['exact']['x']).max() > 0.1
    d5 = figures.fig5(str(tmp_path), duration=3.0, dpi=30)
    _png(d5)
    # Exact: the collar leaves along u = (1, 1) once v1 > 1.4665 V (README, the model).
    assert d5['start']['exact'] == pytest.approx(1.4665 + 0.001, abs=0.0015)
    tr = d5['exact']
    np.testing.assert_array_equal(tr['x'], tr['y'])
    # Article: y leaves once |v1 - v2| = v1 passes Eq. 58's 1.871 V (x waits for 2.801 V).
    assert d5['start']['article'] == pytest.approx(1.8707, abs=0.0015)


def test_fig6_fig7(tmp_path):
    d6 = figures.fig6(str(tmp_path), duration=2.0, dpi=30)
    _png(d6)
    assert d6['moved'][(1.0, 'exact')] == (True, True)
    d7a = figures.fig7a(str(tmp_path), duration=2.0, dpi=30)
    _png(d7a)
    assert d7a['moved'][(1.0, 'exact')] == (False, False)
    # Read literally (rho = 1 m) nothing moves under either solver (README, Accuracy); with
    # rho = 0.3 m the article solver shows the article's "x stops, y moves slightly",
    # while the exact physics moves both (once y slides the u and w pulls on x cancel).
    assert d7a['moved'][(1.0, 'article')] == (False, False)
    assert d7a['moved'][(0.3, 'article')] == (False, True)
    assert d7a['moved'][(0.3, 'exact')] == (True, True)
    d7b = figures.fig7b(str(tmp_path), duration=2.0, dpi=30)
    _png(d7b)
    tr = d7b['runs'][(1.0, 'exact')]
    assert np.all(tr['x'] == 0.0) and np.all(tr['y'] == 0.0)
    assert np.all(tr['stuck_x']) and np.all(tr['stuck_y'])


@pytest.mark.parametrize('func', [figures.fig8a, figures.fig8b, figures.fig9])
def test_tension_families(tmp_path, func):
    d = func(str(tmp_path), alphas=(1.0, 2.0), dpi=30)
    _png(d)
    for (p1, p2), oc, rect in zip(d['tensions'], d['octagons'], d['rectangles']):
        p = CoreXYParams(belt_tension_1=p1, belt_tension_2=p2)
        caps = group_capacities(p)
        np.testing.assert_array_equal(oc, np.array(dead_zone.holding_octagon(caps)))
        assert rect == dead_zone.article_torque_bounds(caps)
        # The rectangle is the octagon's bounding box.
        assert oc[:, 0].max() == pytest.approx(rect[0])
        assert oc[:, 1].max() == pytest.approx(rect[1])


def test_fig8_tilts_opposite(tmp_path):
    a = figures.fig8a(str(tmp_path), alphas=(2.0,), dpi=30)['octagons'][0]
    b = figures.fig8b(str(tmp_path), alphas=(2.0,), dpi=30)['octagons'][0]
    # Swapping P1 and P2 mirrors the octagon in v_y (u <-> w).
    assert sorted(map(tuple, np.round(a * [1, -1], 9))) == sorted(map(tuple, np.round(b, 9)))


def test_fig10a_zero_exactly_inside(tmp_path):
    d = figures.fig10a(str(tmp_path), n=41, dpi=30)
    _png(d)
    m = d['exact']
    mag = np.hypot(m['ax'], m['ay'])
    caps = group_capacities(d['params'])
    gain = input_gain(d['params'])
    # Points not on the boundary: scaled by 1 +- 1e-6 they stay on the same side.
    v1, v2 = np.meshgrid(m['v1'], m['v2'])
    for i2, i1 in np.ndindex(mag.shape):
        a, b = v1[i2, i1], v2[i2, i1]
        fx, fy = gain * (a + b), gain * (a - b)
        inner = dead_zone.in_holding_set(caps, fx * (1 + 1e-6), fy * (1 + 1e-6))
        outer = dead_zone.in_holding_set(caps, fx * (1 - 1e-6), fy * (1 - 1e-6))
        if inner:
            assert mag[i2, i1] == 0.0
        elif not outer:
            assert mag[i2, i1] > 0.0
    assert m['inside'].any() and (~m['inside']).any()


def test_fig10b_and_comparison(tmp_path):
    d = figures.fig10b(str(tmp_path), n=13, dpi=30)
    _png(d)
    a = d['exact'][(2.0, 0.0)]
    assert a[0] > 0.0 and a[-1] == 0.0
    assert np.all(np.diff(a) <= 1e-9)
    c = figures.comparison(str(tmp_path), duration=1.0, dpi=30)
    _png(c)
    s = c['sets'][(1.0, 1.0)]
    assert s['in_rectangle'] and not s['in_octagon']
    np.testing.assert_allclose(c['voltages'], (1.8, 0.45))
    tr = c['exact']
    assert tr['x'][-1] == pytest.approx(tr['y'][-1])
    assert tr['x'][-1] == pytest.approx(0.84, abs=0.02)
