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
``corexy-sim excite`` and ``corexy-sim identify``: what they write, and every bad input.

The command bag is read back with rosbags' deserializer and compared with the
excitation's own table; a bad input must give exit 2, one line on stderr, and
leave the output folder unwritten and the inputs untouched.
"""

import hashlib
import json
import math
import os

from corexy_sim.cli import main
from corexy_sim.identify.excitation import design_excitation
from corexy_sim.model.params import CoreXYParams
import numpy as np
import pytest

rosbag2 = pytest.importorskip('rosbags.rosbag2', reason='needs rosbags (the offline extra)')
typesys = pytest.importorskip('rosbags.typesys', reason='needs rosbags (the offline extra)')
pytest.importorskip('yaml', reason='needs PyYAML (the offline extra)')
pytest.importorskip('scipy', reason='needs scipy (the identify extra)')

from corexy_sim.identify.commands import LEAD_IN  # noqa: E402, I100
from corexy_sim.offline import scenario  # noqa: E402

#: The excitation's length [s]: the shortest the designed input takes at Table 1.
DURATION = 20.0


def _run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(capsys, out_dir, *args, words=()):
    code, out, err = _run(capsys, *args)
    assert code == 2, (code, err)
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith('note:')]
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], lines[0]
    assert not os.path.exists(out_dir)
    return lines[0]


def _held_commands(bag, tau):
    """Return the voltage in force on the time-step grid, from the bag's messages."""
    store = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
    times, values = [], []
    with rosbag2.Reader(bag) as reader:
        (conn,) = reader.connections
        for c, ns, raw in reader.messages():
            msg = store.deserialize_cdr(raw, c.msgtype)
            if c.msgtype == 'sensor_msgs/msg/JointState':
                assert list(msg.name) == ['motor_1', 'motor_2'] and not len(msg.position)
                values.append(np.array(msg.effort))
            else:
                values.append(np.array(msg.data))
            times.append(ns)
    grid = np.round(np.array(times) / 1e9 / tau).astype(int)
    return conn.topic, grid, np.array(values)


@pytest.mark.parametrize('kind, topic', [('joint_commands', '/joint_commands'),
                                         ('motor_voltages', '/xy/motor_voltages'),
                                         ('effort_controller', '/xy/effort_controller/commands')])
def test_excite_writes_the_scenario_and_a_bag_of_the_same_input(tmp_path, capsys, kind, topic):
    out = tmp_path / 'exc'
    ns = [] if kind == 'joint_commands' else ['--namespace', 'xy']
    code, _, err = _run(capsys, 'excite', '--out', out, '--duration', DURATION, '--seed', 2,
                        '--command', kind, *ns, '-q')
    assert code == 0, err
    assert sorted(os.listdir(out)) == ['bag', 'excitation.csv', 'scenario.yaml']
    p = CoreXYParams()
    expected = design_excitation(p, DURATION, 2)
    table = np.loadtxt(out / 'excitation.csv', delimiter=',', skiprows=1)
    assert np.array_equal(table[:, 1:], expected)
    scen = scenario.load(str(out / 'scenario.yaml'))
    assert scen.duration == pytest.approx(DURATION) and scen.params == p
    assert np.array_equal(scen.signal.sample(table[:, 0]), expected)
    name, grid, values = _held_commands(str(out / 'bag'), p.time_step)
    assert name == topic
    lead = int(round(LEAD_IN / p.time_step))
    # One message per step: the lead-in at 0 V, the excitation, a final 0 V.
    assert np.array_equal(grid, np.arange(lead + len(expected) + 1))
    assert not values[:lead].any() and not values[-1].any()
    assert np.array_equal(values[lead:-1], expected)


def test_excite_bad_input_writes_nothing(tmp_path, capsys):
    out = tmp_path / 'exc'
    _one_line_error(capsys, out, 'excite', '--out', out, '--duration', 1, words=['duration'])
    _one_line_error(capsys, out, 'excite', '--out', out, '--params', tmp_path / 'none.yaml',
                    words=['none.yaml'])
    _one_line_error(capsys, out, 'excite', '--out', out, '--set', 'rotor_inertia=-1',
                    words=['rotor_inertia'])


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    """Run a short excitation noise-free offline on a machine with another back-EMF."""
    tmp = tmp_path_factory.mktemp('rec')
    p = CoreXYParams(back_emf_constant=0.036)
    volts = design_excitation(CoreXYParams(), DURATION, 1)
    t = p.time_step * np.arange(len(volts))
    (tmp / 'in.csv').write_text('t,v1,v2\n' + '\n'.join(
        f'{a:.17g},{b:.17g},{c:.17g}' for a, (b, c) in zip(t, volts)) + '\n')
    scen = scenario.from_dict({'duration': DURATION, 'parameters': {'back_emf_constant': 0.036},
                               'input': {'csv': 'in.csv'}}, base_dir=str(tmp))
    from corexy_sim.offline.run_to_folder import run_to_folder
    run_to_folder(scen, str(tmp / 'run'), bag=True)
    prior = tmp / 'prior.yaml'
    prior.write_text('/**:\n  ros__parameters:\n    back_emf_constant: 0.03\n'
                     '    encoder_counts: 0\n')
    return tmp


def _hash(path):
    h = hashlib.sha256()
    for root, _, files in sorted(os.walk(path)):
        for name in sorted(files):
            with open(os.path.join(root, name), 'rb') as f:
                h.update(name.encode() + f.read())
    return h.hexdigest()


def test_identify_fits_and_writes_a_params_file_the_cli_reads(recording, tmp_path, capsys):
    bag, prior = recording / 'run' / 'bag', recording / 'prior.yaml'
    before = _hash(bag)
    out = tmp_path / 'fit'
    code, text, err = _run(capsys, 'identify', bag, '--params', prior, '--out', out,
                           '--free', 'back_emf_constant', '-q')
    assert code == 0, err
    assert _hash(bag) == before
    assert {'params.yaml', 'report.json', 'report.md', 'fit.png'} <= set(os.listdir(out))
    assert 'fit x' in text and str(out / 'params.yaml') in text
    # The fitted file is a --params file: dead-zone reads it (back-EMF does not enter the
    # dead zone, so the numbers are the prior's), and the fitted value is the truth.
    code, _, err = _run(capsys, 'dead-zone', '--params', out / 'params.yaml', '--format',
                        'json')
    assert code == 0, err
    import yaml
    fitted = yaml.safe_load((out / 'params.yaml').read_text())['/**']['ros__parameters']
    assert math.isclose(fitted['back_emf_constant'], 0.036, rel_tol=1e-3)


def test_identify_bad_input_is_exit_2_one_line_nothing_written(recording, tmp_path, capsys):
    bag, prior = recording / 'run' / 'bag', recording / 'prior.yaml'
    out = tmp_path / 'fit'
    base = ['identify', bag, '--params', prior, '--out', out]
    _one_line_error(capsys, out, *base, '--free', 'rotor_inertia,mass',
                    words=["'mass'", 'not a parameter'])
    _one_line_error(capsys, out, *base, '--free', 'belt_tension_1,mu_belt_1_kinetic,'
                    'mu_belt_1_static', words=['belt_tension_1'])
    _one_line_error(capsys, out, *base, '--delay', 'soon', words=['--delay'])
    _one_line_error(capsys, out, *base, '--holdout', '0.9', words=['--holdout'])
    _one_line_error(capsys, out, 'identify', bag, '--params', tmp_path / 'nope.yaml',
                    '--out', out, words=['nope.yaml'])
    (tmp_path / 'bad.yaml').write_text('/**:\n  ros__parameters:\n    rotor_inertia: [1\n')
    _one_line_error(capsys, out, 'identify', bag, '--params', tmp_path / 'bad.yaml',
                    '--out', out, words=['bad.yaml'])
    _one_line_error(capsys, out, 'identify', recording / 'in.csv', '--params', prior, '--out',
                    out, words=['in.csv', 'needs the columns'])
    _one_line_error(capsys, out, *base, '--joint-states-topic', '/collar/pose',
                    words=['type geometry_msgs/msg/PoseStamped'])
    # An input inside the output folder would be replaced by the outputs.
    _one_line_error(capsys, recording / 'run' / 'x', 'identify', bag, '--params', prior,
                    '--out', recording / 'run', '--force', words=['contains an input'])


def test_excite_refine_designs_a_second_pass_from_a_fit(recording, tmp_path, capsys):
    # A first fit (only back-EMF free: quick), then excite --refine from its report.
    bag, prior = recording / 'run' / 'bag', recording / 'prior.yaml'
    fit = tmp_path / 'fit'
    code, _, err = _run(capsys, 'identify', bag, '--params', prior, '--out', fit,
                        '--free', 'back_emf_constant', '-q')
    assert code == 0, err
    report = json.loads((fit / 'report.json').read_text())
    raw = report['info']['support_brackets_Nm']
    out = tmp_path / 'exc2'
    code, _, err = _run(capsys, 'excite', '--out', out, '--duration', 30, '--seed', 3,
                        '--params', fit / 'params.yaml', '--refine', fit, '-q')
    assert code == 0, err
    from corexy_sim.identify.excitation import refinement_brackets
    # The machine it was designed for, as the scenario keeps it: the fitted one.
    params = scenario.load(str(out / 'scenario.yaml')).params
    assert params.back_emf_constant == pytest.approx(
        report['free']['back_emf_constant']['value'], rel=1e-12)
    brackets = refinement_brackets(params, [raw[g][0] for g in 'xyuw'],
                                   [math.inf if raw[g][1] is None else raw[g][1]
                                    for g in 'xyuw'])
    expected = design_excitation(params, 30.0, 3, brackets=brackets)
    table = np.loadtxt(out / 'excitation.csv', delimiter=',', skiprows=1)
    assert np.array_equal(table[:, 1:], expected)
    # A report that is not one: exit 2, nothing written.
    (tmp_path / 'bad.json').write_text('{}')
    _one_line_error(capsys, tmp_path / 'exc3', 'excite', '--out', tmp_path / 'exc3',
                    '--refine', tmp_path / 'bad.json', words=['--refine'])
