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


"""The estimator: recovery of hidden parameter sets, the report files, bad input refused."""

import json
import math
import os

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.identify.excitation import design_excitation, refinement_brackets
from corexy_sim.identify.fit import DEFAULT_FREE, identify
from corexy_sim.identify.recording import Recording
from corexy_sim.model.params import CoreXYParams
import numpy as np
import pytest

pytest.importorskip('scipy')

SMOOTH = ('rotor_inertia', 'pulley_inertia', 'back_emf_constant', 'mu_belt_1_kinetic',
          'mu_belt_2_kinetic', 'mu_rail_x_kinetic', 'mu_rail_y_kinetic')


def simulate(truth: CoreXYParams, volts: np.ndarray, x0=0.0, y0=0.0, source='hidden'):
    """Record a run of the hidden machine: one sample per step, the voltage held after it."""
    dev = CoreXYDevice(truth, x=x0, y=y0)
    xs, ys = [x0], [y0]
    for a, b in volts.tolist():
        dev.step(a, b)
        xs.append(dev.x)
        ys.append(dev.y)
    t = np.arange(len(volts) + 1) * truth.time_step
    v = np.vstack([volts, volts[-1:]])
    return Recording(source, t, v[:, 0], v[:, 1], x=np.array(xs), y=np.array(ys))


def levels_input(seconds: float, seed: int, motors=(True, True)) -> np.ndarray:
    """Held levels of 0.15-0.35 s beyond the dead zone with rests: every group slides."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < seconds * 1000:
        n = int(rng.uniform(150, 350))
        level = rng.uniform(1.6, 3.5) * rng.choice([-1.0, 1.0], size=2)
        pattern = rng.choice([0, 1, 2])
        v = level * ([1.0, 0.0], [0.0, 1.0], [1.0, 1.0])[pattern]
        v = v * np.array(motors, dtype=float)
        out += [tuple(v)] * n + [(0.0, 0.0)] * int(rng.uniform(120, 200))
    return np.array(out[:int(seconds * 1000)])


#: The prior is Table 1; the hidden machine is 2x off in one inertia, 0.5x in the
#: other, and 3x / 0.4x in the kinetic coefficients (static ones as in the prior).
HIDDEN = CoreXYParams().replace(rotor_inertia=0.002, pulley_inertia=0.00025,
                                back_emf_constant=0.05, mu_belt_1_kinetic=0.06,
                                mu_belt_2_kinetic=0.35, mu_rail_x_kinetic=0.08,
                                mu_rail_y_kinetic=0.38)


@pytest.fixture(scope='module')
def smooth_fit():
    volts = levels_input(5.0, 3)
    rec = simulate(HIDDEN, volts, 0.02, -0.01)
    return identify([rec], CoreXYParams(), free=SMOOTH), rec


def test_smooth_parameters_are_recovered_from_a_far_prior_noise_free(smooth_fit):
    res, _ = smooth_fit
    for name in SMOOTH:
        assert res.estimates[name] == pytest.approx(getattr(HIDDEN, name), rel=1e-6), name
    assert res.params.rotor_inertia == res.estimates['rotor_inertia']
    # The free run of the fitted model reproduces the recording, held-out part too.
    for part in ('fit', 'holdout'):
        for axis in 'xy':
            assert res.fit_percent[0][part][axis] > 99.99
    assert res.start[0] == pytest.approx((0.02, -0.01), abs=1e-9)
    assert not res.warnings


def test_the_intervals_are_tight_and_contain_the_truth_noise_free(smooth_fit):
    res, _ = smooth_fit
    for name in SMOOTH:
        lo, hi = res.ci95[name]
        true = getattr(HIDDEN, name)
        assert lo <= res.estimates[name] <= hi
        assert hi - lo < 1e-4 * true
        assert res.std_errors[name] >= 0.0


def test_the_outputs_load_as_a_params_file_and_a_report(smooth_fit, tmp_path):
    pytest.importorskip('matplotlib')
    pytest.importorskip('yaml')
    from corexy_sim.cli import load_params_file
    res, _ = smooth_fit
    out = tmp_path / 'fit'
    names = res.write(str(out))
    assert sorted(os.listdir(out)) == sorted(names)
    loaded = CoreXYParams.from_dict(load_params_file(str(out / 'params.yaml')))
    assert loaded == res.params
    report = json.loads((out / 'report.json').read_text())
    for name in SMOOTH:
        entry = report['free'][name]
        assert entry['value'] == res.estimates[name]
        assert entry['prior'] == getattr(CoreXYParams(), name)
        assert entry['ci95'][0] <= entry['value'] <= entry['ci95'][1]
    assert report['recordings'][0]['fit_percent']['holdout']['x'] > 99.99
    assert (out / 'fit.png').stat().st_size > 10000
    assert 'rotor_inertia' in (out / 'report.md').read_text()


def test_a_group_that_never_slid_is_named_in_a_warning():
    # Motor 1 alone: the collar moves along u only; the w group (motor 2) never turns.
    volts = levels_input(2.0, 5, motors=(True, False))
    hidden = CoreXYParams(rotor_inertia=0.002, mu_belt_2_kinetic=0.3)
    rec = simulate(hidden, volts)
    res = identify([rec], CoreXYParams(), free=['rotor_inertia', 'mu_belt_2_kinetic'])
    assert any(w.startswith('mu_belt_2_kinetic') for w in res.warnings), res.warnings
    assert not any(w.startswith('rotor_inertia') for w in res.warnings), res.warnings
    assert res.estimates['rotor_inertia'] == pytest.approx(hidden.rotor_inertia, rel=1e-6)


def test_a_transport_delay_is_found_with_delay_auto():
    volts = levels_input(3.0, 3)
    hidden = CoreXYParams(rotor_inertia=0.0015, mu_belt_1_kinetic=0.25)
    # The machine answers 3 steps late: the recording holds the commands as sent.
    late = simulate(hidden, np.vstack([np.zeros((3, 2)), volts[:-3]]))
    sent = np.vstack([volts, volts[-1:]])
    rec = Recording('late', late.t, sent[:, 0], sent[:, 1], x=late.x, y=late.y)
    res = identify([rec], CoreXYParams(), free=['rotor_inertia', 'mu_belt_1_kinetic'],
                   delay='auto')
    assert res.delay == pytest.approx(0.003, abs=1e-9)
    assert res.estimates['rotor_inertia'] == pytest.approx(0.0015, rel=1e-6)


def _rec(**changes):
    n = 1500
    t = np.arange(n) * 1e-3
    v = np.where((t > 0.2) & (t < 0.6), 2.5, 0.0)
    base = {'source': 'r', 't': t, 'v1': v, 'v2': v * 0.0, 'x': np.linspace(0.0, 0.01, n),
            'y': np.zeros(n)}
    base.update(changes)
    return Recording(**base)


@pytest.mark.parametrize('changes, words', [
    ({'x': np.where(np.arange(1500) == 700, np.nan, 0.001)}, 'finite'),
    ({'v1': np.where(np.arange(1500) == 3, np.inf, 1.0)}, 'finite'),
    ({'t': np.concatenate([np.arange(800), np.arange(799, 1499)]) * 1e-3}, 'increase'),
    ({'t': np.arange(1500) * 1e-4}, 'at least 1 s'),
    ({'x': np.zeros(1500)}, 'nothing moved'),
    ({'x': None, 'y': None}, 'neither'),
])
def test_bad_recordings_are_refused(changes, words):
    with pytest.raises(InputError, match=words):
        identify([_rec(**changes)], CoreXYParams(), free=['rotor_inertia'])


@pytest.mark.parametrize('kwargs, words', [
    ({'free': ['rotor_inertia', 'bogus']}, 'not a parameter'),
    ({'free': ['torque_constant', 'motor_resistance']}, 'unidentifiable'),
    ({'holdout': 0.9}, 'holdout'),
    ({'delay': -1.0}, 'delay'),
    ({'delay': 'soon'}, 'delay'),
])
def test_bad_options_are_refused(kwargs, words):
    with pytest.raises(InputError, match=words):
        identify([_rec()], CoreXYParams(), **kwargs)


def test_nothing_but_recordings_is_accepted():
    with pytest.raises(InputError, match='Recording'):
        identify([], CoreXYParams())
    with pytest.raises(InputError, match='Recording'):
        identify(_rec(), CoreXYParams())


def test_default_set_on_the_shipped_excitation_noise_free():
    # Seconds since the exact first stage (minutes before: it was skipped unless asked).
    prior = CoreXYParams()
    truth = prior.replace(rotor_inertia=0.0017, pulley_inertia=0.0003, back_emf_constant=0.045,
                          mu_belt_1_static=0.55, mu_belt_1_kinetic=0.3, mu_belt_2_static=0.3,
                          mu_belt_2_kinetic=0.15, mu_rail_x_static=0.5,
                          mu_rail_x_kinetic=0.25, mu_rail_y_static=0.7,
                          mu_rail_y_kinetic=0.3)
    rec = simulate(truth, design_excitation(prior, 30.0, 1), 0.01, -0.02)
    res = identify([rec], prior)
    for name in DEFAULT_FREE:
        true = getattr(truth, name)
        if 'static' in name:
            lo, hi = res.ci95[name]
            assert lo <= true <= hi, name
        else:
            assert res.estimates[name] == pytest.approx(true, rel=1e-4), name
    assert math.isfinite(res.rms_residual_mm[0]['x'])


def test_a_held_out_part_without_motion_has_no_fit_and_says_why(tmp_path):
    pytest.importorskip('matplotlib')
    pytest.importorskip('yaml')
    # 3 s of levels, then 1.5 s of zero volts: the held-out last 25 % (1.125 s) starts
    # after the collar has stopped (friction stops it within a few tens of ms).
    volts = np.vstack([levels_input(3.0, 7), np.zeros((1500, 2))])
    hidden = CoreXYParams(rotor_inertia=0.002)
    rec = simulate(hidden, volts)
    res = identify([rec], CoreXYParams(), free=['rotor_inertia'])
    assert np.ptp(rec.x[-1125:]) == 0.0 and np.ptp(rec.y[-1125:]) == 0.0
    for axis in 'xy':
        assert res.fit_percent[0]['holdout'][axis] is None
        assert res.fit_percent[0]['fit'][axis] > 99.99
        assert any('held-out part' in w and f'axis {axis}: not defined' in w
                   for w in res.warnings), res.warnings
    out = tmp_path / 'fit'
    res.write(str(out))
    report = json.loads((out / 'report.json').read_text())
    assert report['recordings'][0]['fit_percent']['holdout'] == {'x': None, 'y': None}
    assert 'not defined (no motion)' in (out / 'report.md').read_text()


def _sensed(truth: CoreXYParams, volts: np.ndarray, seed: int) -> Recording:
    """Run the machine through the node's sensor model (4096 counts, 20 um noise)."""
    from corexy_sim.model.measurement import quantize_angle
    traj = CoreXYDevice(truth).run(volts)
    th1 = np.concatenate([[0.0], traj.theta_1])
    th2 = np.concatenate([[0.0], traj.theta_2])
    q1 = np.array([quantize_angle(a, 4096) for a in th1])
    q2 = np.array([quantize_angle(a, 4096) for a in th2])
    rng = np.random.default_rng(seed)
    r = truth.pulley_radius
    x = r * (q1 + q2) / 2.0 + 20e-6 * rng.standard_normal(len(q1))
    y = r * (q1 - q2) / 2.0 + 20e-6 * rng.standard_normal(len(q1))
    applied = np.column_stack([traj.v1, traj.v2])
    v = np.vstack([applied, applied[-1:]])
    t = np.arange(len(volts) + 1) * truth.time_step
    return Recording('hidden+sensor', t, v[:, 0], v[:, 1], x=x, y=y)


def test_noisy_static_intervals_hold_the_truth():
    # A machine of the range (bench/identify_fit.py case 3), both passes, on
    # which the output-error searches of the facets without a breakaway put S_y and S_w
    # 19-21 % low in intervals 0.04-0.2 % wide: the static intervals must come from the
    # certain brackets, and a wide one must be named.
    from corexy_sim.identify.fit import _FACETS, STATIC_PRECISION
    from corexy_sim.model.friction import group_capacities
    truth = CoreXYParams().replace(
        rotor_inertia=0.0005935, pulley_inertia=0.000731, back_emf_constant=0.05337,
        belt_tension_1=1.982, belt_tension_2=1.15, mu_belt_1_static=1.027,
        mu_belt_1_kinetic=0.3351, mu_belt_2_static=0.6718, mu_belt_2_kinetic=0.4666,
        mu_rail_x_static=0.5026, mu_rail_x_kinetic=0.2798, mu_rail_y_static=0.8579,
        mu_rail_y_kinetic=0.485)
    prior = CoreXYParams().replace(belt_tension_1=truth.belt_tension_1,
                                   belt_tension_2=truth.belt_tension_2)
    rec = _sensed(truth, design_excitation(CoreXYParams(), 60.0, 1), 1003)
    first = identify([rec], prior)
    # The second pass as `corexy-sim excite --refine FIT` designs it from the first fit.
    raw = first.info['support_brackets_Nm']
    brackets = refinement_brackets(first.params, [raw[g][0] for g in 'xyuw'],
                                   [raw[g][1] for g in 'xyuw'])
    rec2 = _sensed(truth, design_excitation(first.params, 80.0, 2, brackets=brackets), 1503)
    res = identify([rec, rec2], prior)
    supports = _FACETS @ np.array(group_capacities(truth))
    for d, g in enumerate('xyuw'):
        lo, hi = res.info['support_brackets_Nm'][g]
        assert lo <= supports[d] <= hi, (g, lo, supports[d], hi)
    for name in DEFAULT_FREE:
        if 'static' not in name:
            continue
        lo, hi = res.ci95[name]
        true = getattr(truth, name)
        assert lo <= true <= hi, (name, lo, true, hi)
        if hi - lo > 2 * STATIC_PRECISION * res.estimates[name]:
            assert any(w.startswith(name) for w in res.warnings), (name, res.warnings)
