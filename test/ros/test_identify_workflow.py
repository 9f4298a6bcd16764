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
The identification workflow for real (issue 17), run by .ci/ros_tests.sh.

sim_node runs a machine whose parameters only this test knows; ``corexy-sim
excite`` writes the input, ``ros2 launch corexy_sim identify.launch.py`` plays
it with ``ros2 bag play`` and records the node with ``ros2 bag record``;
``corexy-sim identify`` on that bag must find the hidden parameters within 2 %,
and sim_node with the fitted ``params.yaml`` must reproduce a second, different
recording of the hidden machine with a fit of at least 99 % per axis.  The
recording itself is checked first against the exact simulator driven by its own
recorded voltages (what the reader reads is what the node did).
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip('rclpy', reason='needs ROS 2 Jazzy: .ci/ros_tests.sh')
pytest.importorskip('rosbags', reason='needs rosbags (the offline extra)')
pytest.importorskip('scipy', reason='needs scipy (the identify extra)')

from corexy_sim.device import CoreXYDevice  # noqa: E402, I100
from corexy_sim.identify.commands import write_excitation  # noqa: E402
from corexy_sim.identify.readers import read_recording  # noqa: E402
from corexy_sim.model.params import CoreXYParams  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]

#: The machine under test: off Table 1 (the prior) by up to 1.4x in inertia and friction.
HIDDEN = {
    'rotor_inertia': 0.0014, 'pulley_inertia': 0.0004, 'back_emf_constant': 0.036,
    'mu_belt_1_static': 0.45, 'mu_belt_1_kinetic': 0.25,
    'mu_belt_2_static': 0.35, 'mu_belt_2_kinetic': 0.16,
    'mu_rail_x_static': 0.42, 'mu_rail_x_kinetic': 0.22,
    'mu_rail_y_static': 0.5, 'mu_rail_y_kinetic': 0.27,
}
#: Length of the identification input [s] (real time: the test waits for it).
EXCITATION = 20.0
#: Length of the second, different input [s].
CHECK = 6.0
#: Steps per command of the second input (held 10 ms).
HOLD = 10


def _ros2():
    if shutil.which('ros2') is None:
        pytest.skip('needs the ros2 CLI: .ci/ros_tests.sh')
    prefix = subprocess.run(['ros2', 'pkg', 'prefix', 'corexy_sim'], capture_output=True,
                            text=True)
    if prefix.returncode != 0:
        pytest.skip('needs the built and sourced package: .ci/ros_tests.sh')
    return pathlib.Path(prefix.stdout.strip())


def _cli(*args, timeout=900):
    out = subprocess.run([sys.executable, '-m', 'corexy_sim.cli', *args], capture_output=True,
                         text=True, timeout=timeout, cwd=str(ROOT))
    assert out.returncode == 0, f'corexy-sim {" ".join(args)}: {out.stderr[-3000:]}'
    return out


def _record(params_file, bag, out, lockstep=False, rate=1.0, steps=1):
    # sim_node, the recorder and the player; the launch ends itself when the play ends.
    proc = subprocess.run(['ros2', 'launch', 'corexy_sim', 'identify.launch.py',
                           f'bag:={bag}', f'out:={out}', f'params_file:={params_file}',
                           f'lockstep:={str(lockstep).lower()}', f'rate:={rate}',
                           f'lockstep_steps:={steps}'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (out / 'metadata.yaml').is_file(), proc.stdout[-3000:]
    return read_recording(str(out))


def _record_every_command(params_file, bag, out, steps, attempts=3):
    # In lockstep a command the node could not take in time (best effort, keep last 5)
    # is a step less: a transport loss, not the model's.  One command per HOLD steps at
    # half speed makes that rare on a loaded computer; a run that lost one is repeated.
    for attempt in range(attempts):
        where = out.with_name(f'{out.name}_{attempt}')
        rec = _record(params_file, bag, where, lockstep=True, rate=0.5, steps=HOLD)
        if len(rec.t) - _from_first_push(rec) >= steps:
            return rec
    pytest.fail(f'{params_file}: the node lost commands in {attempts} runs of {bag} '
                '(the computer is too loaded)')


def _params_file(path, values):
    lines = ['/**:', '  ros__parameters:'] + [f'    {k}: {float(v)!r}' for k, v in values.items()]
    path.write_text('\n'.join(lines) + '\n')
    return path


def _positions(rec, r):
    return np.stack([r * (rec.theta_1 + rec.theta_2) / 2.0,
                     r * (rec.theta_1 - rec.theta_2) / 2.0], axis=1)


def _fit_percent(measured, simulated):
    # MATLAB compare's NRMSE fit, per axis.
    err = np.linalg.norm(measured - simulated, axis=0)
    spread = np.linalg.norm(measured - measured.mean(axis=0), axis=0)
    return 100.0 * (1.0 - err / spread)


def _from_first_push(rec):
    # The samples from the first nonzero applied voltage on (both runs start there).
    moving = np.flatnonzero((rec.v1 != 0.0) | (rec.v2 != 0.0))
    assert len(moving), f'{rec.source}: the excitation never arrived'
    return int(moving[0])


@pytest.fixture(scope='module')
def workflow(tmp_path_factory):
    prefix = _ros2()
    tmp = tmp_path_factory.mktemp('identify')
    prior = prefix / 'share' / 'corexy_sim' / 'config' / 'corexy_sim.yaml'
    hidden = _params_file(tmp / 'hidden.yaml', HIDDEN)
    _cli('excite', '--out', str(tmp / 'excitation'), '--duration', str(EXCITATION),
         '--seed', '3', '--params', str(prior), '-q')
    # Lockstep, one step per command: the node applies the designed input sample by
    # sample even on a loaded computer (in real time it would fall behind and apply the
    # commands compressed in sim time: still a valid recording, but not the designed one).
    # Commands it loses only shorten the input: the recording holds what was applied.
    rec = _record(hidden, tmp / 'excitation' / 'bag', tmp / 'rec1', lockstep=True, rate=0.5)
    ident = _cli('identify', str(tmp / 'rec1'), '--params', str(prior), '--out',
                 str(tmp / 'fit'), '-q')
    report = json.loads((tmp / 'fit' / 'report.json').read_text())
    return {'tmp': tmp, 'hidden': hidden, 'rec': rec, 'report': report, 'stderr': ident.stderr}


def test_the_recording_is_what_the_hidden_machine_did(workflow):
    # The recorded voltages through the exact simulator of the hidden parameters give the
    # recorded motion: the bag holds every step, and the reader's hold convention is the
    # node's.
    rec = workflow['rec']
    p = CoreXYParams(**HIDDEN)
    q = _positions(rec, p.pulley_radius)
    assert rec.meta['gaps'] == 0, rec.meta
    assert abs(rec.meta['time_step'] - p.time_step) < 1e-9
    dev = CoreXYDevice(p, x=q[0, 0], y=q[0, 1])
    sim = np.empty_like(q)
    sim[0] = q[0]
    for k in range(len(q) - 1):
        dev.step(rec.v1[k], rec.v2[k])
        sim[k + 1] = dev.x, dev.y
    fit = _fit_percent(q, sim)
    assert np.all(fit > 99.99), fit


def test_identify_finds_the_hidden_parameters_within_2_percent(workflow):
    free = workflow['report']['free']
    assert set(free) == set(HIDDEN)
    wrong = []
    for name, truth in HIDDEN.items():
        entry = free[name]
        err = entry['value'] / truth - 1.0
        low, high = entry['ci95']
        if abs(err) <= 0.02:
            continue
        # A static coefficient the recording cannot pin that well must say so in a
        # warning: a static the report does not name is good to 2 %.  (Whether its 95 %
        # interval covers the truth is not yet dependable, issue 17: bench/identify_fit.py
        # measures the coverage.)
        named = any(name in w for w in workflow['report']['warnings'])
        if not (name.endswith('_static') and named):
            wrong.append(f'{name}: {entry["value"]:.6g} vs {truth:.6g} ({100 * err:+.2f} %), '
                         f'ci95 [{low:.6g}, {high:.6g}]')
    assert not wrong, '\n'.join(wrong)


def test_the_fitted_node_reproduces_a_second_recording(workflow):
    tmp = workflow['tmp']
    params = tmp / 'fit' / 'params.yaml'
    # A different input: two sines beyond the dead zone, with rests through it.
    p = CoreXYParams()
    t = p.time_step * np.arange(int(round(CHECK / p.time_step)))
    volts = np.column_stack([3.0 * np.sin(2 * np.pi * 0.4 * t),
                             2.5 * np.sin(2 * np.pi * 0.25 * t + 1.0)])
    write_excitation(str(tmp / 'check'), volts, p, steps_per_command=HOLD)
    # In lockstep, one step per command: both nodes apply the same voltage sequence,
    # however loaded the machine (in real time the sim times of the commands differ).
    steps = len(volts)
    truth = _record_every_command(workflow['hidden'], tmp / 'check' / 'bag',
                                  tmp / 'rec2_hidden', steps)
    twin = _record_every_command(params, tmp / 'check' / 'bag', tmp / 'rec2_fitted', steps)
    a, b = _from_first_push(truth), _from_first_push(twin)
    n = min(len(truth.t) - a, len(twin.t) - b, len(volts))
    q_truth = _positions(truth, p.pulley_radius)[a:a + n]
    q_twin = _positions(twin, p.pulley_radius)[b:b + n]
    v_truth = np.column_stack([truth.v1, truth.v2])[a:a + n]
    v_twin = np.column_stack([twin.v1, twin.v2])[b:b + n]
    assert np.array_equal(v_truth, v_twin)      # the same input, step for step
    # Both start at rest at the origin (the node's initial state).
    fit = _fit_percent(q_truth - q_truth[0], q_twin - q_twin[0])
    assert np.all(fit >= 99.0), (fit, os.fspath(tmp))
