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


"""The exact first stage: the zoh recurrence against the simulator and the matrix exponential."""

from corexy_sim.device import CoreXYDevice
from corexy_sim.identify.recurrence import (recurrence_fit, step_factors, window_fit,
                                            WINDOW_LENGTHS)
from corexy_sim.identify.structure import combinations
from corexy_sim.model.params import CoreXYParams
import numpy as np
import pytest

scipy_linalg = pytest.importorskip('scipy.linalg')


@pytest.mark.parametrize('a', [-18.0, -0.5, 0.0, -250.0, 3.0])
def test_step_factors_are_the_matrix_exponential(a):
    # x' = v, v' = a v + 1 from rest: after T, v = P1 and x = P2; with v(0) = 1, no
    # input: v = E, x = P1.  The augmented 3x3 system's exponential gives all three.
    tau = 1e-3
    m = np.array([[0.0, 1.0, 0.0], [0.0, a, 1.0], [0.0, 0.0, 0.0]]) * tau
    phi = scipy_linalg.expm(m)
    e, p1, p2 = step_factors(a, tau)
    assert e == pytest.approx(phi[1, 1], rel=1e-14, abs=1e-300)
    assert p1 == pytest.approx(phi[0, 1], rel=1e-13)
    assert p1 == pytest.approx(phi[1, 2], rel=1e-13)
    assert p2 == pytest.approx(phi[0, 2], rel=1e-12)


def _levels(seconds: float, seed: int) -> np.ndarray:
    # Held levels beyond the dead zone in every direction of (v1 + v2, v1 - v2), with
    # rests: every group slides in both directions, x or y faster (all the sign
    # patterns of the x and y rows), and the collar stops (events) many times.
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < seconds * 1000:
        n = int(rng.uniform(120, 300))
        angle = rng.uniform(0.0, 2.0 * np.pi)
        push = rng.uniform(5.0, 8.0) * np.array([np.cos(angle), np.sin(angle)])
        level = (0.5 * (push[0] + push[1]), 0.5 * (push[0] - push[1]))
        out += [level] * n + [(0.0, 0.0)] * int(rng.uniform(60, 150))
    return np.array(out[:int(seconds * 1000)])


def _record(truth: CoreXYParams, volts: np.ndarray):
    dev = CoreXYDevice(truth, x=0.01, y=-0.02)
    traj = dev.run(volts)
    q = np.column_stack([np.concatenate([[0.01], traj.x]), np.concatenate([[-0.02], traj.y])])
    return q


HIDDEN = CoreXYParams().replace(rotor_inertia=0.0019, pulley_inertia=0.0003,
                                back_emf_constant=0.052, belt_tension_1=2.2,
                                belt_tension_2=0.7, mu_belt_1_static=0.5,
                                mu_belt_1_kinetic=0.07, mu_belt_2_static=0.6,
                                mu_belt_2_kinetic=0.45, mu_rail_x_static=0.3,
                                mu_rail_x_kinetic=0.16, mu_rail_y_static=0.9,
                                mu_rail_y_kinetic=0.5)


def test_the_seven_combinations_are_recovered_to_rounding_noise_free():
    volts = _levels(8.0, 4)
    q = _record(HIDDEN, volts)
    truth = combinations(HIDDEN)[:7]
    # A start 2x-3x off: it only scales the problem.
    start = combinations(CoreXYParams())[:7] * np.array([2, 0.5, 3, 0.4, 2.5, 0.3, 3])
    theta, counts, info = recurrence_fit([(q, volts)], HIDDEN.time_step, start)
    np.testing.assert_allclose(theta, truth, rtol=1e-8)
    assert (counts > 500).all()
    assert info['relative'] < 1e-9
    assert info['rank'] == 7


def test_pairs_with_an_event_are_set_aside_and_two_recordings_fit_together():
    # Short levels: most pairs of steps sit next to a stop or a start (events, sign
    # changes) that the rows must not contain; two recordings give one answer.
    rng_volts = [_levels(3.0, s) for s in (7, 8)]
    data = [(_record(HIDDEN, v), v) for v in rng_volts]
    theta, counts, info = recurrence_fit(data, HIDDEN.time_step, combinations(HIDDEN)[:7])
    np.testing.assert_allclose(theta, combinations(HIDDEN)[:7], rtol=1e-8)
    one, _, _ = recurrence_fit(data[:1], HIDDEN.time_step, combinations(HIDDEN)[:7])
    np.testing.assert_allclose(one, theta, rtol=1e-7)
    # The recurrence is exact only on pairs without events: the rows kept are fewer than
    # the steps that move.
    moving = sum(int((np.abs(np.diff(q, axis=0)).max(axis=1) > 0).sum()) for q, _ in data)
    assert info['rows'] < moving


def test_noisy_positions_are_not_exact():
    volts = _levels(4.0, 5)
    q = _record(HIDDEN, volts)
    noisy = q + 20e-6 * np.random.default_rng(0).standard_normal(q.shape)
    theta, _, info = recurrence_fit([(noisy, volts)], HIDDEN.time_step,
                                    combinations(HIDDEN)[:7])
    assert info['relative'] > 1e-3


def test_a_group_that_never_slides_leaves_the_problem_undetermined():
    # Motor 1 alone: the collar moves along u, the w group (motor 2) never turns, so no
    # row has all its groups sliding; the start comes back, marked undetermined.
    volts = _levels(3.0, 6)
    volts[:, 1] = 0.0
    start = combinations(CoreXYParams())[:7]
    theta, counts, info = recurrence_fit([(_record(HIDDEN, volts), volts)],
                                         HIDDEN.time_step, start)
    assert counts[3] == 0
    assert info['rank'] < 7
    np.testing.assert_array_equal(theta, start)


def test_the_window_fit_on_noisy_positions_recovers_them_and_knows_how_well():
    # 20 um white position noise: the window fit (no differentiated data) is unbiased;
    # its covariance sigma2 (J^T J)^-1 must describe its actual error.
    volts = _levels(8.0, 4)
    q = _record(HIDDEN, volts)
    noisy = q + 20e-6 * np.random.default_rng(3).standard_normal(q.shape)
    truth = combinations(HIDDEN)[:7]
    start = truth * np.array([1.3, 0.8, 1.2, 0.7, 1.3, 0.8, 1.25])
    theta, counts, info = window_fit([(noisy, volts)], HIDDEN.time_step, start, 20e-6)
    assert info['rank'] == 7 and (counts > 0).all()
    sd = np.sqrt(np.diag(info['sigma2'] * np.linalg.inv(info['jac'].T @ info['jac'])))
    assert np.all(np.abs(theta - truth) <= 4.5 * sd), (theta - truth) / sd
    np.testing.assert_allclose(theta, truth, rtol=0.01)
    # The residual is the noise: sigma about 20 um.
    assert 15e-6 < np.sqrt(info['sigma2']) < 25e-6


def test_longer_windows_know_the_capacities_better_and_stay_honest():
    # The same noisy record cut into 40-step windows only and into the default lengths
    # (longest first): a constant force shows in a window's positions as about L^2 once
    # its start is projected out, so the long windows must pin the kinetic capacities
    # several times better, and both covariances must still describe the actual error.
    volts = _levels(8.0, 4)
    q = _record(HIDDEN, volts)
    noisy = q + 20e-6 * np.random.default_rng(5).standard_normal(q.shape)
    truth = combinations(HIDDEN)[:7]
    sds = {}
    for lengths in ((40,), WINDOW_LENGTHS):
        theta, counts, info = window_fit([(noisy, volts)], HIDDEN.time_step, truth * 1.1,
                                         20e-6, lengths=lengths)
        assert info['rank'] == 7 and (counts > 0).all()
        sd = np.sqrt(np.diag(info['sigma2'] * np.linalg.inv(info['jac'].T @ info['jac'])))
        assert np.all(np.abs(theta - truth) <= 4.5 * sd), (lengths, (theta - truth) / sd)
        sds[lengths] = sd
    assert max(WINDOW_LENGTHS) > 40
    assert np.all(sds[WINDOW_LENGTHS][3:] < 0.5 * sds[(40,)][3:]), sds
