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
The zoh solver is exact in time, not only at rest.

Checked against the event-driven reference (test/reference.py: solve_ivp with
events, rtol 1e-12, the input held over the same steps), the energy balance of
each step, the breakaway thresholds of the holding octagon (recomputed by linear
programming in the helpers) and the semigroup property of an exact integrator
(one step of 10 ms = ten of 1 ms under the same held input).
"""

import math

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import ParameterError
from corexy_sim.model.dynamics import coefficients
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline.experiments import ACCURACY_EXPERIMENTS
from corexy_sim.solvers import zoh
from helpers import article_capacities, gain, holding_extent_lp, voltages_for
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from reference import Reference
from scipy.integrate import quad

DIRS = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]])
LINES = np.array([[0.0, 1.0], [1.0, 0.0], [1.0, -1.0], [1.0, 1.0]])


def _run(p, signal, steps, solver='zoh', x0=0.0, y0=0.0):
    dev = CoreXYDevice(p, solver=solver, x=x0, y=y0)
    rows = [(dev.x, dev.y, dev.dx, dev.dy)]
    for k in range(steps):
        dev.step(*signal(k * p.time_step))
        rows.append((dev.x, dev.y, dev.dx, dev.dy))
    a = np.array(rows)
    return {'x': a[:, 0], 'y': a[:, 1], 'dx': a[:, 2], 'dy': a[:, 3], 'device': dev}


def _errors(p, signal, steps, solver='zoh'):
    ref = Reference(p).simulate_zoh(signal, p.time_step, steps)
    r = _run(p, signal, steps, solver)
    pos = max(np.max(np.abs(r['x'] - ref['x'])), np.max(np.abs(r['y'] - ref['y'])))
    vel = max(np.max(np.abs(r['dx'] - ref['dx'])), np.max(np.abs(r['dy'] - ref['dy'])))
    return pos, vel, r, ref


def _experiment_params(exp, **extra):
    return CoreXYParams(belt_tension_1=exp.belt_tension_1, belt_tension_2=exp.belt_tension_2,
                        **extra)


@pytest.mark.parametrize('time_step', [1e-3, 1e-2, 0.1])
@pytest.mark.parametrize('name, arm', [('fig4_rectangular', 1.0), ('fig5_ramp', 1.0),
                                       ('fig6_circle', 1.0), ('fig7a_circle', 0.3),
                                       ('fig7b_circle', 1.0)])
def test_article_experiments_match_reference(name, arm, time_step):
    exp = ACCURACY_EXPERIMENTS[name]
    p = _experiment_params(exp, friction_arm=arm, time_step=time_step)
    steps = int(round(exp.duration / time_step))
    pos, vel, r, _ = _errors(p, exp.signal, steps)
    assert pos <= 1e-9 and vel <= 1e-9, (pos, vel)
    if name != 'fig7b_circle':
        assert np.max(np.abs(r['x'])) > 0.1  # it does move (and switch modes)


def _random_case(seed):
    rng = np.random.default_rng(seed)
    p = CoreXYParams(belt_tension_1=rng.uniform(0.0, 3.0), belt_tension_2=rng.uniform(0.0, 3.0),
                     friction_arm=rng.uniform(0.2, 1.0),
                     time_step=float(rng.choice([1e-3, 1e-2, 0.1, 1.0])))
    # Piecewise-constant voltages on a random grid of holds, breakaways and reversals.
    hold = float(rng.choice([0.02, 0.05, 0.2, 1.0]))
    levels = rng.uniform(-5.0, 5.0, size=(int(4.0 / hold) + 2, 2))

    def signal(t):
        v = levels[int(math.floor(t / hold + 1e-9))]
        return float(v[0]), float(v[1])
    return p, signal, int(round(2.0 / p.time_step))


@pytest.mark.parametrize('seed', range(8))
def test_random_experiments_match_reference(seed):
    p, signal, steps = _random_case(seed)
    pos, vel, _, _ = _errors(p, signal, steps)
    assert pos <= 1e-9 and vel <= 1e-9, (p.time_step, pos, vel)


def test_reversal_stops_on_static_friction():
    # (10, 10) V for 0.1 s drives x alone; then (-1.3, -1.3) V brakes it: the collar
    # stops inside the step where its rate reaches zero and stays, since the push
    # |v_x| = 5.78 N m is held by static friction (b_s1 = 6.22 N m) though it exceeds
    # the kinetic resistance.  The exact solver only sees static friction when a
    # step starts at exactly zero, so it overshoots (millimetres at 1 ms).
    p = CoreXYParams()

    def signal(t):
        return (10.0, 10.0) if t < 0.1 - 1e-12 else (-1.3, -1.3)
    steps = 300
    pos, vel, r, ref = _errors(p, signal, steps)
    assert pos <= 1e-9 and vel <= 1e-9, (pos, vel)
    dev = r['device']
    assert dev.dx == 0.0 and dev.dy == 0.0 and np.all(r['y'] == 0.0)
    stop = int(np.argmax((r['dx'] == 0.0) & (np.arange(steps + 1) > 100)))
    assert 100 < stop < steps and np.all(r['x'][stop:] == r['x'][stop])
    exact_pos, _, _, _ = _errors(p, signal, steps, solver='exact')
    assert exact_pos > 1e-3


def _ten_ms_grid_signal(seed):
    rng = np.random.default_rng(seed)
    levels = rng.uniform(-4.0, 4.0, size=(400, 2))

    def signal(t):
        v = levels[int(math.floor(t / 0.01 + 1e-6))]
        return float(v[0]), float(v[1])
    return signal


@pytest.mark.parametrize('signal', [ACCURACY_EXPERIMENTS['fig4_rectangular'].signal,
                                    _ten_ms_grid_signal(3)], ids=['fig4', 'random'])
def test_ten_ms_steps_equal_one_ms_steps_on_a_ten_ms_input(signal):
    fine = _run(CoreXYParams(time_step=1e-3), signal, 2000)
    coarse = _run(CoreXYParams(time_step=1e-2), signal, 200)
    for name in ('x', 'y'):
        assert np.max(np.abs(fine[name][::10] - coarse[name])) <= 1e-9
    for name in ('dx', 'dy'):
        assert np.max(np.abs(fine[name][::10] - coarse[name])) <= 1e-9


# -- energy balance of a step ----------------------------------------------------------

def _piece_energy(ref, mode, duration, v0, v1, q):
    """
    Return (integral of |v|^2 dt, friction loss) of one piece, from its ends and its mode.

    Each axis velocity is A e^{a t} + B with a = c / m of the piece's mode (Eq. 34 with
    diagonal M, C = c I; along a line e: a = c (e.e) / (e^T M e)), so from its ends
    v(t) = v0 + (v1 - v0) expm1(a t) / expm1(a T), whose square is integrated by
    quadrature.  Friction loss: every sliding group's kinetic force times its
    displacement (its sign is fixed within the piece).
    """
    if mode[0] == zoh.REST or duration == 0.0:
        return 0.0, 0.0
    if mode[0] == zoh.SLIDE:
        rates = ref.c / ref.m
    else:
        e = LINES[mode[1]]
        rates = np.full(2, ref.c * float(e @ e) / float(e @ (ref.m * e)))
    total = 0.0
    for a, w0, w1 in zip(rates, v0, v1):
        span = math.expm1(a * duration)

        def square(t, a=a, w0=w0, w1=w1, span=span):
            return (w0 + (w1 - w0) * math.expm1(a * t) / span) ** 2
        total += quad(square, 0.0, duration, epsabs=0.0, epsrel=2e-14, limit=200)[0]
    dq = DIRS @ np.asarray(q)
    if mode[0] == zoh.SLIDE:
        sigma = np.asarray(mode[1])
    else:
        sigma = np.sign(DIRS @ LINES[mode[1]]) * mode[2]
    # Friction opposes each sliding group's motion over the whole piece.
    moving = sigma != 0.0
    assert np.all(sigma[moving] * dq[moving] >= 0.0)
    assert np.all(sigma[moving] * (DIRS @ v0)[moving] >= 0.0)
    assert np.all(sigma[moving] * (DIRS @ v1)[moving] >= 0.0)
    if mode[0] == zoh.LINE:
        d = mode[1]
        assert DIRS[d] @ v1 == 0.0 and DIRS[d] @ np.asarray(q) == 0.0  # stuck exactly
    return total, float(np.sum(ref.ck * np.abs(dq)))


@settings(max_examples=300, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-12, 12), st.floats(-12, 12),
       st.sampled_from(['free', 'rest', 'x', 'y', 'u', 'w']),
       st.sampled_from([1e-3, 1e-2, 0.1, 1.0]))
def test_energy_balance_per_step(dx, dy, fx, fy, start, time_step):
    p = CoreXYParams(belt_tension_1=1.5, time_step=time_step)
    c = coefficients(p)
    ref = Reference(p)
    # Also start from rest, or with one group at rest (on an axis or a belt diagonal).
    dx, dy = {'free': (dx, dy), 'rest': (0.0, 0.0), 'x': (0.0, dy), 'y': (dx, 0.0),
              'u': (dx, -dx), 'w': (dx, dx)}[start]
    out, _ = zoh.step(c, 0.0, 0.0, dx, dy, fx, fy, None)
    pieces = zoh.step_pieces(c, 0.0, 0.0, dx, dy, fx, fy)
    assert sum(pc[1] for pc in pieces) == pytest.approx(time_step, rel=1e-12)
    assert np.allclose(np.sum([pc[4] for pc in pieces], axis=0), out[4:6], rtol=1e-13,
                       atol=1e-15)
    vx, vy, qx, qy = out[2], out[3], out[4], out[5]
    kinetic = 0.5 * (ref.m[0] * (vx * vx - dx * dx) + ref.m[1] * (vy * vy - dy * dy))
    work = fx * qx + fy * qy
    square, friction = 0.0, 0.0
    for piece in pieces:
        s, f = _piece_energy(ref, *piece)
        square += s
        friction += f
    back_emf = -ref.c * square
    assert friction >= 0.0 and back_emf >= 0.0
    scale = abs(work) + back_emf + friction + 0.5 * (ref.m[0] * (vx * vx + dx * dx)
                                                     + ref.m[1] * (vy * vy + dy * dy))
    # (1e-30 J: a collar at 1e-60 m/s stops within one rounding of t = 0.)
    assert abs(kinetic - (work - back_emf - friction)) <= 1e-11 * scale + 1e-30, (
        kinetic, work, back_emf, friction, pieces)


# -- breakaway at the octagon's thresholds, to 1e-9 -----------------------------------

def _held(p, v1, v2, steps=1000):
    dev = CoreXYDevice(p, solver='zoh')
    for _ in range(steps):
        dev.step(v1, v2)
        if (dev.x, dev.y, dev.dx, dev.dy, dev.theta_1, dev.theta_2) != (0.0,) * 6:
            return False, dev
    return True, dev


def test_single_motor_breakaway_at_1_4665_volts():
    p = CoreXYParams()
    cx, cy, cu, cw = article_capacities(p)
    bound = (cx + cy + 2.0 * cu) / (2.0 * gain(p))
    assert bound == pytest.approx(1.4665, abs=1e-4)
    assert bound == pytest.approx(holding_extent_lp((cx, cy, cu, cw), (1, 1)) / gain(p),
                                  rel=1e-12)
    for v1, v2 in ((bound, 0.0), (-bound, 0.0), (0.0, bound), (0.0, -bound)):
        below = (v1 - math.copysign(1e-9, v1) if v1 else 0.0,
                 v2 - math.copysign(1e-9, v2) if v2 else 0.0)
        above = (v1 + math.copysign(1e-9, v1) if v1 else 0.0,
                 v2 + math.copysign(1e-9, v2) if v2 else 0.0)
        held, _ = _held(p, *below)
        assert held
        held, dev = _held(p, *above, steps=300)
        assert not held
        # It slides along the driven motor's belt; the other motor's group holds.
        if v2 == 0.0:
            assert dev.theta_2 == 0.0 and dev.x == dev.y and dev.stuck_w
        else:
            assert dev.theta_1 == 0.0 and dev.x == -dev.y and dev.stuck_u
        # Kinetic friction is half the static one: once moving it goes (0.15 m in 0.3 s),
        # as the reference does.
        pos, vel, r, _ = _errors(p, lambda t: above, 300)
        assert pos <= 1e-9 and vel <= 1e-9 and abs(r['x'][-1]) > 0.1


def test_unequal_tensions_push_along_x_breaks_away_at_7_649():
    p = CoreXYParams(belt_tension_1=2.0, belt_tension_2=1.0)
    cx, cy, cu, cw = caps = article_capacities(p)
    extent = holding_extent_lp(caps, (1.0, 0.0))
    assert extent == pytest.approx(cx + cy + 2.0 * cw, rel=1e-12)
    assert extent == pytest.approx(7.649, abs=1e-3)
    held, _ = _held(p, *voltages_for(p, extent - 1e-9, 0.0))
    assert held
    held, dev = _held(p, *voltages_for(p, extent + 1e-9, 0.0), steps=300)
    assert not held
    # Along w = (1, -1), the motor 1 group (u) holding.
    assert dev.x > 0.0 and dev.x == -dev.y and dev.theta_1 == 0.0


# -- any time step, and the other solvers' limits ---------------------------------------

@settings(max_examples=40, deadline=None)
@given(st.floats(-6.0, 0.0), st.floats(-24, 24), st.floats(-24, 24), st.integers(1, 30))
def test_finite_for_any_time_step(log_step, v1, v2, steps):
    p = CoreXYParams(time_step=10.0 ** log_step, x_min=-0.5, x_max=0.5)
    dev = CoreXYDevice(p, solver='zoh')
    for k in range(steps):
        dev.step(v1 if k % 7 < 4 else -v2, v2)
        state = (dev.x, dev.y, dev.dx, dev.dy, dev.friction_x, dev.friction_y)
        assert all(math.isfinite(v) for v in state)
        assert -0.5 <= dev.x <= 0.5


def test_one_second_steps_stay_exact():
    # T = 1 s, ten times the exact solver's stability limit: still the reference's states.
    exp = ACCURACY_EXPERIMENTS['fig4_rectangular']
    p = _experiment_params(exp, time_step=0.25)
    pos, vel, _, _ = _errors(p, exp.signal, 4)
    assert pos <= 1e-9 and vel <= 1e-9
    p = CoreXYParams(time_step=1.0)
    pos, vel, _, _ = _errors(p, lambda t: (3.0, -1.0 if t < 2.0 else 2.0), 5)
    assert pos <= 1e-9 and vel <= 1e-9


@pytest.mark.parametrize('solver, factor', [('exact', 2.0), ('article', 1.0)])
def test_explicit_solvers_reject_unstable_time_steps(solver, factor):
    p = CoreXYParams()
    c = coefficients(p)
    limit = factor * c.mass_x / abs(c.damping)
    CoreXYDevice(p.replace(time_step=0.99 * limit), solver=solver)
    with pytest.raises(ParameterError, match='time_step') as err:
        CoreXYDevice(p.replace(time_step=1.01 * limit), solver=solver)
    assert err.value.name == 'time_step'
    from corexy_sim.batch import BatchDevices
    with pytest.raises(ParameterError, match='time_step'):
        BatchDevices([p, p.replace(time_step=1.01 * limit)], solver=solver)
    dev = CoreXYDevice(p, solver=solver)
    with pytest.raises(ParameterError, match='time_step'):
        dev.set_params(p.replace(time_step=1.01 * limit))
    assert dev.params == p
    dev = CoreXYDevice(p.replace(time_step=1.01 * limit), solver='zoh')
    with pytest.raises(ParameterError, match='time_step'):
        dev.solver = solver
    assert dev.solver == 'zoh'


def test_batch_with_mixed_time_steps_matches_single_devices_bit_for_bit():
    # Steps of 1 ms to 1 s in one fleet: many events per step at the long ones.
    from corexy_sim.batch import BatchDevices
    rng = np.random.default_rng(5)
    n = 20
    params = [CoreXYParams(belt_tension_1=rng.uniform(0.0, 3.0),
                           belt_tension_2=rng.uniform(0.0, 3.0),
                           friction_arm=rng.uniform(0.2, 1.0),
                           time_step=float(rng.choice([1e-3, 1e-2, 0.1, 1.0])),
                           x_min=-0.3, y_max=0.4) for _ in range(n)]
    batch = BatchDevices(params, solver='zoh')
    singles = [CoreXYDevice(p, solver='zoh') for p in params]
    for k in range(120):
        volts = rng.uniform(-5.0, 5.0, size=(n, 2)) * (k % 3 != 2)
        batch.step(volts)
        for i, device in enumerate(singles):
            device.step(*volts[i])
    for name in ('x', 'y', 'dx', 'dy', 'theta_1', 'theta_2', 'friction_x', 'friction_y',
                 'flags'):
        np.testing.assert_array_equal(getattr(batch, name),
                                      np.array([getattr(d, name) for d in singles]),
                                      err_msg=name)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 2.0 * math.pi), st.sampled_from([(1.0, 1.0), (2.0, 1.0), (1.0, 2.5)]),
       st.sampled_from([1e-3, 0.1]))
def test_octagon_boundary_in_every_direction(angle, tensions, time_step):
    # Inside the octagon (LP extent, 1e-7 short: HiGHS solves the LP to about 1e-9
    # relative; the thresholds to 1e-9 absolute are the analytic ones above): bit-for-bit
    # at rest; beyond it: moves.
    p = CoreXYParams(belt_tension_1=tensions[0], belt_tension_2=tensions[1],
                     time_step=time_step)
    direction = (math.cos(angle), math.sin(angle))
    extent = holding_extent_lp(article_capacities(p), direction)
    inside = voltages_for(p, extent * (1.0 - 1e-7) * direction[0],
                          extent * (1.0 - 1e-7) * direction[1])
    held, _ = _held(p, *inside, steps=300)
    assert held
    outside = voltages_for(p, (extent + 1e-6) * direction[0], (extent + 1e-6) * direction[1])
    held, _ = _held(p, *outside, steps=10)
    assert not held


def _dipping_states(count, seed=1, time_step=0.1):
    """
    Find sliding states whose u or w rate is positive at both ends of a step but dips to zero.

    The test's own closed form, sampled finely: per axis v(t) = v0 e^{a t} + (g / a)
    (e^{a t} - 1) with a = c / m and g = (F - sum_d k_d sigma_d d) / m (Eq. 34, kinetic
    friction with the signs of v0).
    """
    ref = Reference(CoreXYParams(time_step=time_step))
    a = ref.c / ref.m
    t = np.linspace(0.0, time_step, 401)
    rng = np.random.default_rng(seed)
    found = []
    while len(found) < count:
        v0, force = rng.uniform(-1.0, 1.0, 2), rng.uniform(-10.0, 10.0, 2)
        sigma = np.sign(DIRS @ v0)
        g = (force - (ref.ck * sigma) @ DIRS) / ref.m
        grow = np.exp(np.outer(a, t))
        rates = DIRS @ (v0[:, None] * grow + (g / a)[:, None] * (grow - 1.0))
        signed = sigma[:, None] * rates
        if np.all(signed[:, [0, -1]] > 0.0) and np.any(signed < -1e-6):
            found.append((v0, force))
    return found


@pytest.mark.parametrize('v0, force', _dipping_states(4))
def test_rate_that_touches_zero_inside_a_step_is_caught(v0, force):
    # Both ends of the step say "no sign change"; the reference (internal steps of at
    # most 0.1 ms, so it sees the dip) switches modes inside the step.
    p = CoreXYParams(time_step=0.1)
    c = coefficients(p)
    out, _ = zoh.step(c, 0.0, 0.0, float(v0[0]), float(v0[1]), float(force[0]),
                      float(force[1]), None)
    volts = voltages_for(p, *force)
    r = Reference(p, max_step=1e-4).simulate_zoh(lambda t: volts, 0.1, 1, v0=tuple(v0))
    assert r['x'][-1] == pytest.approx(out[0], abs=1e-9)
    assert r['y'][-1] == pytest.approx(out[1], abs=1e-9)
    assert r['dx'][-1] == pytest.approx(out[2], abs=1e-9)
    assert r['dy'][-1] == pytest.approx(out[3], abs=1e-9)
    assert len(zoh.step_pieces(c, 0.0, 0.0, float(v0[0]), float(v0[1]), float(force[0]),
                               float(force[1]))) > 1


@pytest.mark.parametrize('time_step', [1e-3, 0.1])
@pytest.mark.parametrize('motor, volts', [(1, 2.0), (1, -3.0), (2, 6.0), (2, -2.0)])
def test_one_motor_moves_exactly_along_its_belt_diagonal(motor, volts, time_step):
    p = CoreXYParams(time_step=time_step)
    v = (volts, 0.0) if motor == 1 else (0.0, volts)
    dev = CoreXYDevice(p, solver='zoh')
    for _ in range(int(round(1.0 / time_step))):
        dev.step(*v)
        if motor == 1:
            assert dev.theta_2 == 0.0 and dev.x == dev.y and dev.dx == dev.dy
        else:
            assert dev.theta_1 == 0.0 and dev.x == -dev.y and dev.dx == -dev.dy
    assert abs(dev.x) > 0.1


# -- a group released exactly at its capacity, kinetic = static (review of issue 11) ---

_TANGENT = CoreXYParams(mu_belt_1_static=0.0, mu_belt_1_kinetic=0.0, mu_belt_2_kinetic=0.4,
                        mu_rail_x_kinetic=0.4, mu_rail_y_static=0.0, mu_rail_y_kinetic=0.0,
                        time_step=0.1)


@pytest.mark.parametrize('force', [(0.25, 2.9), (1.29, 3.96), (1.15, 3.84), (0.86, 3.53)])
def test_release_at_capacity_with_equal_kinetic_friction(force):
    # From rest the collar moves along u with the w group (kinetic = static capacity)
    # stuck until its holding force reaches the capacity; there w slips with zero net
    # force at first order, its rate starting at 0.0 and growing at second order.  The
    # step used to divide 0 by 0 in the root search (ValueError from the device step),
    # or re-stick and slip w at no time until MAX_EVENTS ran out and finish the step
    # stuck on the wrong line (2e-6 m and 2e-4 m/s off the reference at (0.25, 2.9)).
    from corexy_sim.batch import BatchDevices
    p = _TANGENT
    c = coefficients(p)
    fx, fy = force
    out, _ = zoh.step(c, 0.0, 0.0, 0.0, 0.0, fx, fy, None)
    assert len(zoh.step_pieces(c, 0.0, 0.0, 0.0, 0.0, fx, fy)) < 5
    volts = voltages_for(p, fx, fy)
    ref = Reference(p, max_step=1e-3).simulate_zoh(lambda t: volts, p.time_step, 1)
    for k, name in enumerate(('x', 'y', 'dx', 'dy')):
        assert abs(out[k] - ref[name][-1]) <= 1e-9, (name, out[k], ref[name][-1])
    assert out[2] != out[3]  # w slides: off the line vx = vy
    # Devices, several steps (the node's path), single and batch alike (with a device
    # of other parameters between them).
    dev = CoreXYDevice(p, solver='zoh')
    fleet = BatchDevices([p, CoreXYParams(), p], solver='zoh')
    for _ in range(5):
        dev.step(*volts)
        fleet.step(np.array([volts, volts, volts]))
        for i in (0, 2):
            assert (fleet.x[i], fleet.y[i], fleet.dx[i], fleet.dy[i], fleet.friction_x[i],
                    fleet.friction_y[i]) == (dev.x, dev.y, dev.dx, dev.dy, dev.friction_x,
                                             dev.friction_y)
