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

"""
Breakaway from rest: the article's rectangle (Eq. 58) and the exact octagon.

Bounds are recomputed here from the article's normal forces (helpers) and, for
the octagon, by linear programming over the group forces, not from dead_zone.py.
"""

import math

from corexy_sim.device import CoreXYDevice
from corexy_sim.model.params import CoreXYParams
from helpers import article_capacities, constant, gain, holding_extent_lp, run, voltages_for
from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

INSIDE, OUTSIDE = 1.0 - 1e-6, 1.0 + 1e-3


def _moves(p, v1, v2, solver, steps=300):
    dev = CoreXYDevice(p, solver=solver)
    for _ in range(steps):
        dev.step(v1, v2)
    return (dev.x, dev.y) != (0.0, 0.0)


def _article_bounds(p):
    # Eq. 51 for a push along one axis: every x, u, w element resists x; y, u, w resist y.
    cx, cy, cu, cw = article_capacities(p)
    return (cx + cu + cw) / gain(p), (cy + cu + cw) / gain(p)


def test_article_voltage_bounds_eq_58_numbers():
    vs, vd = _article_bounds(CoreXYParams())
    assert vs == pytest.approx(2.801, abs=1e-3)
    assert vd == pytest.approx(1.871, abs=1e-3)


@pytest.mark.parametrize('p1, p2', [(1.0, 1.0), (2.0, 1.0), (1.0, 3.0)])
def test_article_solver_along_v1_equals_v2(p1, p2):
    p = CoreXYParams(belt_tension_1=p1, belt_tension_2=p2)
    vs, _ = _article_bounds(p)
    # v1 = v2 = v gives |v1 + v2| = 2 v and no y push.
    for sign in (1.0, -1.0):
        v = sign * vs / 2.0
        assert not _moves(p, INSIDE * v, INSIDE * v, 'article')
        assert _moves(p, OUTSIDE * v, OUTSIDE * v, 'article')


@pytest.mark.parametrize('p1, p2', [(1.0, 1.0), (2.0, 1.0), (1.0, 3.0)])
def test_article_solver_along_v1_equals_minus_v2(p1, p2):
    p = CoreXYParams(belt_tension_1=p1, belt_tension_2=p2)
    _, vd = _article_bounds(p)
    for sign in (1.0, -1.0):
        v = sign * vd / 2.0
        assert not _moves(p, INSIDE * v, -INSIDE * v, 'article')
        assert _moves(p, OUTSIDE * v, -OUTSIDE * v, 'article')


def _exact_constant(p, v1, v2, steps):
    dev = CoreXYDevice(p, solver='exact')
    states = set()
    for _ in range(steps):
        dev.step(v1, v2)
        states.add((dev.x, dev.y, dev.dx, dev.dy, dev.theta_1, dev.theta_2))
    return dev, states


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 2.0 * math.pi), st.sampled_from([(1.0, 1.0), (2.0, 1.0), (1.0, 2.5)]))
def test_exact_solver_octagon_boundary(angle, tensions):
    p = CoreXYParams(belt_tension_1=tensions[0], belt_tension_2=tensions[1])
    direction = (math.cos(angle), math.sin(angle))
    extent = holding_extent_lp(article_capacities(p), direction)
    fx, fy = extent * direction[0], extent * direction[1]
    v1, v2 = voltages_for(p, INSIDE * fx, INSIDE * fy)
    dev, states = _exact_constant(p, v1, v2, 500)
    assert states == {(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)}
    v1, v2 = voltages_for(p, OUTSIDE * fx, OUTSIDE * fy)
    dev, _ = _exact_constant(p, v1, v2, 100)
    assert (dev.x, dev.y) != (0.0, 0.0)


def test_single_motor_bound():
    p = CoreXYParams()
    cx, cy, cu, cw = article_capacities(p)
    bound = (cx + cy + 2.0 * cu) / (2.0 * gain(p))
    assert bound == pytest.approx(1.4665, abs=1e-4)
    assert bound == pytest.approx(holding_extent_lp((cx, cy, cu, cw), (1, 1)) / gain(p))
    for v1, v2 in ((bound, 0.0), (-bound, 0.0), (0.0, bound), (0.0, -bound)):
        _, states = _exact_constant(p, INSIDE * v1, INSIDE * v2, 500)
        assert states == {(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)}
        dev, _ = _exact_constant(p, OUTSIDE * v1, OUTSIDE * v2, 200)
        assert (dev.x, dev.y) != (0.0, 0.0)
        # The undriven motor's group holds: its angle stays exactly where it was.
        if v2 == 0.0:
            assert dev.theta_2 == 0.0 and dev.x == dev.y
        else:
            assert dev.theta_1 == 0.0 and dev.x == -dev.y
    # The article's voltage rectangle (Eq. 58) still holds there: 1.4665 V < 1.871 V.
    assert bound < min(_article_bounds(p))


def test_example_passes_article_test_but_moves_along_u():
    p = CoreXYParams()
    v1, v2 = 1.8, 0.45
    vs, vd = _article_bounds(p)
    assert abs(v1 + v2) <= vs and abs(v1 - v2) <= vd
    r = run(p, constant(v1, v2), 1.0)
    assert r['theta_2'][-1] == r['theta_2'][0] == 0.0
    assert r['x'][-1] == r['y'][-1]
    # Analytic motion along e = (1, 1) with group w stuck: (e.M.e) ds/dt = e.(C s e + B v)
    # - (k_x + k_y + 2 k_u), from rest: s(t) = s_inf (1 - exp(-t / tau)).
    kx, ky, ku, _ = article_capacities(p, kinetic=True)
    c = 2.0 * p.torque_constant * p.back_emf_constant / (p.pulley_radius * p.motor_resistance)
    m = 0.145 + 0.155
    push = gain(p) * 2.0 * v1 - (kx + ky + 2.0 * ku)
    s_inf, tau = push / (2.0 * c), m / (2.0 * c)
    x_end = s_inf * (1.0 - tau * (1.0 - math.exp(-1.0 / tau)))
    assert x_end == pytest.approx(0.84, abs=0.005)
    assert r['x'][-1] == pytest.approx(x_end, rel=3e-3)


def test_push_along_x_with_unequal_tensions():
    p = CoreXYParams(belt_tension_1=2.0, belt_tension_2=1.0)
    caps = article_capacities(p)
    cx, cy, cu, cw = caps
    extent = holding_extent_lp(caps, (1.0, 0.0))
    assert abs(cu - cw) > cy
    assert extent == pytest.approx(cx + cy + 2.0 * cw)
    assert extent == pytest.approx(7.649, abs=1e-3)
    assert cx + cu + cw == pytest.approx(9.286, abs=1e-3)
    v1, v2 = voltages_for(p, INSIDE * extent, 0.0)
    _, states = _exact_constant(p, v1, v2, 500)
    assert states == {(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)}
    v1, v2 = voltages_for(p, OUTSIDE * extent, 0.0)
    dev, _ = _exact_constant(p, v1, v2, 300)
    # It goes along w = (1, -1) while the motor 1 group (u) holds.
    assert dev.x > 0.0 and dev.x == -dev.y and dev.theta_1 == 0.0
    # Between 7.649 and 9.286 N m the article's test still holds x.
    v1, v2 = voltages_for(p, 8.5, 0.0)
    assert not _moves(p, v1, v2, 'article')
