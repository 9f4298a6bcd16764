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
Exactness: the exact solver sticks exactly, never chatters, and friction dissipates.

Also the steady states of both solvers against the analytic steady velocity.
"""

import itertools

from corexy_sim.device import CoreXYDevice
from corexy_sim.model.dynamics import coefficients
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers import article, exact
from helpers import article_capacities, constant, gain, holding_extent_lp, run, voltages_for
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

DIRS = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]])


def _steady_states(p, v1, v2):
    """
    Return every consistent steady velocity: ddq = 0 in Eq. 34 with kinetic friction.

    Sliding in a sector: 0 = C dq + B v - sum_d k_d sign(d . dq) d.  Sliding along
    a line d . dq = 0 with group d stuck: the same along the line, valid while the
    force lambda holding d is within its static capacity.  Static friction above
    kinetic can make both kinds consistent; which one a run reaches depends on
    its history.
    """
    c = 2.0 * p.torque_constant * p.back_emf_constant / (p.pulley_radius * p.motor_resistance)
    force = gain(p) * np.array([v1 + v2, v1 - v2])
    kin = np.array(article_capacities(p, kinetic=True))
    stat = np.array(article_capacities(p))
    found = []
    for sigma in itertools.product((-1, 1), repeat=4):
        dq = (force - (kin * np.array(sigma)) @ DIRS) / c
        if np.all(np.array(sigma) * (DIRS @ dq) > 0.0):
            found.append(('slide', dq))
    lines = np.array([[0.0, 1.0], [1.0, 0.0], [1.0, -1.0], [1.0, 1.0]])
    for d, e in enumerate(lines):
        for s_sign in (-1.0, 1.0):
            others = [i for i in range(4) if i != d]
            sig = np.zeros(4)
            sig[others] = np.sign(DIRS[others] @ e) * s_sign
            fric = -(kin * sig) @ DIRS
            # Along e: 0 = e.(C s e + F + fric)  ->  s = e.(F + fric) / (c e.e).
            s = float(e @ (force + fric)) / (c * float(e @ e))
            if s * s_sign <= 0.0:
                continue
            # The rest of the force is held by group d: F + fric - c s e = -lambda d.
            resid = force + fric - c * s * e
            lam = -float(resid @ DIRS[d]) / float(DIRS[d] @ DIRS[d])
            assert np.allclose(resid + lam * DIRS[d], 0.0, atol=1e-9)
            if abs(lam) <= stat[d]:
                found.append(('line', s * e))
    return found


@pytest.mark.parametrize('solver', ['exact', 'article'])
@pytest.mark.parametrize('v, unique', [((8.0, 2.0), True), ((-2.0, -6.5), True),
                                       ((2.0, -9.0), True), ((-9.0, 0.7), True),
                                       ((3.0, 1.0), False), ((-1.0, -3.5), False)])
def test_steady_state(solver, v, unique):
    p = CoreXYParams()
    r = run(p, constant(*v), 1.0, solver=solver)
    states = _steady_states(p, *v)
    assert (len(states) == 1) == unique
    got = np.array([r['dx'][-1], r['dy'][-1]])
    errors = [float(np.max(np.abs(got - dq))) / float(np.max(np.abs(dq))) for _, dq in states]
    assert min(errors) < 1e-6
    if solver == 'article':
        # The per-axis scheme never holds u or w: it ends up sliding in a sector.
        assert states[int(np.argmin(errors))][0] == 'slide'


def test_coasting_collar_stops_exactly_in_finite_time():
    p = CoreXYParams()
    dev = CoreXYDevice(p, solver='exact')
    for _ in range(300):
        dev.step(3.0, 1.0)
    assert dev.dx > 0.5 and dev.dy > 0.5
    stop = None
    for k in range(2000):
        dev.step(0.0, 0.0)
        if dev.dx == 0.0 and dev.dy == 0.0:
            stop = k
            break
    assert stop is not None
    # Friction and back-EMF stop it; the stop time is bounded by the x axis alone
    # decelerating under k_x against M_11: t <= M_11 dx0 / k_x.
    x, y = dev.x, dev.y
    for _ in range(1000):
        dev.step(0.0, 0.0)
        assert (dev.x, dev.y, dev.dx, dev.dy) == (x, y, 0.0, 0.0)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 6.3), st.floats(0.0, 0.999))
def test_rest_inside_holding_set_is_bit_for_bit_constant(angle, fraction):
    p = CoreXYParams()
    direction = (np.cos(angle), np.sin(angle))
    extent = holding_extent_lp(article_capacities(p), direction) * fraction
    v1, v2 = voltages_for(p, extent * direction[0], extent * direction[1])
    dev = CoreXYDevice(p, solver='exact', x=0.1, y=-0.2)
    before = (dev.x, dev.y, dev.theta_1, dev.theta_2)
    for _ in range(1000):
        dev.step(v1, v2)
        assert (dev.x, dev.y, dev.theta_1, dev.theta_2, dev.dx, dev.dy) == before + (0.0, 0.0)
        assert dev.stuck('x') and dev.stuck('y') and dev.stuck('u') and dev.stuck('w')


@pytest.mark.parametrize('motor', [1, 2])
@pytest.mark.parametrize('volts', [2.0, -3.0, 6.0])
def test_single_motor_moves_exactly_diagonally(motor, volts):
    p = CoreXYParams()
    v = (volts, 0.0) if motor == 1 else (0.0, volts)
    r = run(p, constant(*v), 1.0)
    moved = r['x'][-1]
    assert abs(moved) > 0.1
    if motor == 1:
        assert np.all(r['theta_2'] == 0.0) and np.all(r['x'] == r['y'])
    else:
        assert np.all(r['theta_1'] == 0.0) and np.all(r['x'] == -r['y'])


@settings(max_examples=200, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-12, 12), st.floats(-12, 12),
       st.sampled_from([0.0, 1.0]), st.sampled_from([0.0, 1.0]))
def test_exact_friction_never_does_positive_work(dx, dy, fx, fy, zero_x, zero_y):
    c = coefficients(CoreXYParams(belt_tension_1=1.5))
    dx, dy = dx * zero_x, dy * zero_y  # also start from rest or on an axis
    out, _ = exact.step(c, 0.0, 0.0, dx, dy, fx, fy, None)
    zx, zy, friction_x, friction_y = out[2], out[3], out[6], out[7]
    power = friction_x * zx + friction_y * zy
    assert power <= 1e-12 * (1.0 + abs(friction_x) + abs(friction_y))
    # Maximal dissipation: the friction that acted is a subgradient of the
    # capacity function, so its power equals -sum_d c_d |d . z| exactly (up to rounding),
    # with c_d static for groups at rest at the start of the step.
    rates0 = DIRS @ (dx, dy)
    caps = np.where(rates0 == 0.0, c.static, c.kinetic)
    assert power == pytest.approx(-float(caps @ np.abs(DIRS @ (zx, zy))), rel=1e-6, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-12, 12), st.floats(-12, 12))
def test_article_friction_never_does_positive_work(dx, dy, fx, fy):
    c = coefficients(CoreXYParams())
    out, _ = article.step(c, 0.0, 0.0, dx, dy, fx, fy, None)
    bx, by = out[6], out[7]
    assert bx * dx + by * dy <= 1e-12
