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

"""Tests of scenario files, the run loop, the CSV, the bag and the CLI."""

import json
import os

from corexy_sim import cli
from corexy_sim.device import CoreXYDevice
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import runner
from corexy_sim.offline import scenario
from corexy_sim.offline import signals
import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SCENARIOS = os.path.join(os.path.dirname(os.path.dirname(HERE)), 'scenarios')

GOOD = """\
duration: 0.5
solver: exact
parameters: {belt_tension_1: 1.0}
initial: {x: 0.01, y: -0.02}
input:
  circle: {amplitude: 2.0, frequency: 0.5}
"""


def _write(tmp_path, text, name='s.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _run_cli(argv):
    return cli.main(argv)


@pytest.mark.parametrize('text, field', [
    (GOOD + 'colour: red\n', 'colour'),
    (GOOD.replace('duration: 0.5', 'duration: fast'), 'duration'),
    (GOOD.replace('belt_tension_1: 1.0', 'belt_tension_1: -1.0'), 'parameters.belt_tension_1'),
    (GOOD.replace('belt_tension_1: 1.0', 'bogus_name: 1.0'), 'parameters.bogus_name'),
    (GOOD.replace('circle: {amplitude: 2.0, frequency: 0.5}', 'csv: missing.csv'),
     'input.csv'),
    (GOOD.replace('solver: exact', 'solver: euler'), 'solver'),
    (GOOD.replace('amplitude: 2.0', 'amplitude: [2]'), 'input.circle.amplitude'),
    (GOOD.replace('circle:', 'sine:'), 'input.sine'),
    (GOOD.replace('x: 0.01', 'x: 1'), 'initial.x'),
])
def test_bad_scenario_names_field_and_writes_nothing(tmp_path, capsys, text, field):
    if field == 'initial.x':  # outside the travel limits
        text = text.replace('{belt_tension_1: 1.0}', '{belt_tension_1: 1.0, x_max: 0.5}')
    path = _write(tmp_path, text)
    with pytest.raises(scenario.ScenarioError) as err:
        scenario.load(path)
    assert err.value.field == field
    out = tmp_path / 'out'
    assert _run_cli(['run', path, '--out', str(out), '--bag', '--plot']) == 2
    assert repr(field) in capsys.readouterr().err
    assert not out.exists()
    assert sorted(os.listdir(tmp_path)) == ['s.yaml']


def test_csv_input_relative_to_scenario(tmp_path):
    (tmp_path / 'in.csv').write_text('t,v1,v2\n0.0,3.0,0.5\n0.2,0.0,0.0\n')
    s = scenario.load(_write(tmp_path, GOOD.replace(
        'circle: {amplitude: 2.0, frequency: 0.5}', 'csv: in.csv')))
    assert s.signal(0.1) == (3.0, 0.5)
    assert s.signal(0.3) == (0.0, 0.0)


def test_signals_shapes():
    r = signals.rectangular([[0.0, 1.0, 2.0], [1.0, 3.0, 4.0]])
    assert r(-0.1) == (0.0, 0.0) and r(0.5) == (1.0, 2.0) and r(1.0) == (3.0, 4.0)
    c = signals.circle(2.0, 0.5)
    t = np.linspace(0, 3, 7)
    np.testing.assert_allclose(c.sample(t)[:, 0], 2 * np.cos(np.pi * t))
    np.testing.assert_allclose(c.sample(t)[:, 1], 2 * np.sin(np.pi * t))
    assert signals.ramp((1.0, 0.0), start=1.0)(3.0) == (2.0, 0.0)
    assert signals.constant(1.0, -1.0)(7.0) == (1.0, -1.0)
    with pytest.raises(signals.SignalError):
        signals.rectangular([[1.0, 0, 0], [1.0, 1, 1]])


def test_csv_matches_model_in_process(tmp_path):
    path = _write(tmp_path, GOOD)
    out = tmp_path / 'out'
    assert _run_cli(['run', path, '--out', str(out), '-q']) == 0
    data = np.genfromtxt(out / 'trajectory.csv', delimiter=',', names=True)
    assert data.dtype.names[:9] == runner.STATE_COLUMNS
    assert data.dtype.names == runner.COLUMNS
    dev = CoreXYDevice(CoreXYParams(belt_tension_1=1.0), 'exact', x=0.01, y=-0.02)
    rows = []
    for k in range(500):
        v1, v2 = 2.0 * np.cos(np.pi * k * 1e-3), 2.0 * np.sin(np.pi * k * 1e-3)
        dev.step(float(v1), float(v2))
        s = dev.snapshot()
        rows.append((s.t, s.x, s.y, s.dx, s.dy, s.v1, s.v2, s.i1, s.i2, s.stuck_x, s.stuck_u,
                     s.tau_x, s.friction_y, s.torque_bound_x))
    rows = np.array(rows, dtype=float)
    assert len(data) == 500
    for j, name in enumerate(('t', 'x', 'y', 'vx', 'vy', 'v1', 'v2', 'i1', 'i2', 'stuck_x',
                              'stuck_u', 'tau_x', 'friction_y', 'torque_bound_x')):
        np.testing.assert_allclose(data[name], rows[:, j], rtol=1e-10, atol=1e-12,
                                   err_msg=name)


def test_bag_round_trip(tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    path = _write(tmp_path, GOOD.replace('duration: 0.5', 'duration: 1.2'))
    out = tmp_path / 'out'
    assert _run_cli(['run', path, '--out', str(out), '--bag', '-q']) == 0
    csv_t = np.genfromtxt(out / 'trajectory.csv', delimiter=',', names=True)['t']
    expected = {'/collar/pose': 'geometry_msgs/msg/PoseStamped',
                '/collar/twist': 'geometry_msgs/msg/TwistStamped',
                '/joint_states': 'sensor_msgs/msg/JointState',
                '/motor_currents': 'std_msgs/msg/Float64MultiArray',
                '/dead_zone': 'std_msgs/msg/Float64MultiArray',
                '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
                '/markers': 'visualization_msgs/msg/MarkerArray',
                '/clock': 'rosgraph_msgs/msg/Clock'}
    with Reader(out / 'bag') as reader:
        assert [p.suffix for p in (out / 'bag').iterdir() if p.suffix != '.yaml'] == ['.mcap']
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics == expected
        for c in reader.connections:
            assert c.digest == store.hash_rihs01(c.msgtype)
            qos = c.ext.offered_qos_profiles[0]
            assert qos.reliability.name == 'RELIABLE' and qos.durability.name == 'VOLATILE'
        stamps = {name: [] for name in expected}
        for conn, ts, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            assert type(msg).__msgtype__ == conn.msgtype
            if conn.topic == '/clock':
                ns = msg.clock.sec * 10**9 + msg.clock.nanosec
            elif conn.topic == '/markers':
                h = msg.markers[0].header.stamp
                ns = h.sec * 10**9 + h.nanosec
            elif conn.topic == '/diagnostics':
                ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            elif conn.topic in ('/motor_currents', '/dead_zone'):
                ns = ts
            else:
                ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            assert ns == ts
            stamps[conn.topic].append(ts)
    for name in ('/collar/pose', '/collar/twist', '/joint_states', '/motor_currents',
                 '/dead_zone', '/clock'):
        s = np.array(stamps[name])
        assert np.all(np.diff(s) > 0)
        np.testing.assert_allclose(s * 1e-9, csv_t, rtol=0, atol=1e-12)
    assert len(stamps['/diagnostics']) == 2
    assert 30 <= len(stamps['/markers']) <= 40


def test_example_scenarios_load():
    names = [n for n in os.listdir(SCENARIOS) if n.endswith('.yaml')]
    assert {'fig4_rectangular.yaml', 'fig5_ramp.yaml', 'fig6_circle.yaml',
            'fig7a_circle.yaml', 'csv_example.yaml'} <= set(names)
    for name in names:
        scenario.load(os.path.join(SCENARIOS, name))


def test_dead_zone_json_matches_model(capsys):
    assert _run_cli(['dead-zone', '--format', 'json']) == 0
    s = json.loads(capsys.readouterr().out)
    caps = s['group_capacities']
    np.testing.assert_allclose([caps[k] for k in 'xyuw'], [2.3608, 0.2943, 1.9314, 1.9314],
                               atol=1e-4)
    np.testing.assert_allclose([s['torque_bounds']['x'], s['torque_bounds']['y']],
                               [6.2236, 4.1570], atol=1e-4)
    np.testing.assert_allclose([s['voltage_bounds']['sum'], s['voltage_bounds']['diff']],
                               [2.801, 1.871], atol=1e-3)
    np.testing.assert_allclose([s['motor_bounds']['v1'], s['motor_bounds']['v2']],
                               [1.4665, 1.4665], atol=1e-4)
    oc = np.array(s['octagon'])
    assert oc.shape == (8, 2)
    area = 0.5 * np.sum(oc[:, 0] * np.roll(oc[:, 1], -1) - np.roll(oc[:, 0], -1) * oc[:, 1])
    assert area > 0
    assert area / (4 * 6.2236 * 4.1570) == pytest.approx(0.71, abs=0.01)


def test_dead_zone_params_file_and_set(tmp_path, capsys):
    ros = tmp_path / 'ros.yaml'
    ros.write_text('corexy_sim:\n  ros__parameters:\n    belt_tension_1: 2.0\n')
    flat = tmp_path / 'flat.yaml'
    flat.write_text('belt_tension_1: 2.0\n')
    results = []
    for argv in (['--params', str(ros)], ['--params', str(flat)],
                 ['--set', 'belt_tension_1=2.0'], ['--params', str(ros), '--set',
                                                   'belt_tension_2=1']):
        assert _run_cli(['dead-zone', '--format', 'json'] + argv) == 0
        results.append(json.loads(capsys.readouterr().out))
    assert results[0] == results[1] == results[2] == results[3]
    assert results[0]['torque_bounds']['x'] == pytest.approx(9.286, abs=1e-3)
    assert _run_cli(['dead-zone']) == 0
    assert 'octagon' in capsys.readouterr().out


@pytest.mark.parametrize('argv', [
    ['dead-zone', '--set', 'no_such=1'],
    ['dead-zone', '--set', 'belt_tension_1=abc'],
    ['dead-zone', '--set', 'belt_tension_1'],
    ['dead-zone', '--params', '/nonexistent/file.yaml'],
    ['dead-zone', '--format', 'xml'],
    [],
    ['run'],
])
def test_cli_errors_exit_2(argv, capsys):
    try:
        code = _run_cli(argv)
    except SystemExit as e:
        code = e.code
    assert code == 2
    assert capsys.readouterr().err


def test_run_output_refused_then_replaced_whole_and_plots(tmp_path, capsys):
    path = _write(tmp_path, GOOD.replace('duration: 0.5', 'duration: 0.05'))
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'keep.txt').write_text('x')
    assert _run_cli(['run', path, '--out', str(out), '--plot', '-q']) == 2
    assert '--force' in capsys.readouterr().err
    assert sorted(os.listdir(out)) == ['keep.txt']
    assert _run_cli(['run', path, '--out', str(out), '--plot', '-q', '--force']) == 0
    # Replaced whole: nothing of the old folder is left beside the new outputs.
    assert sorted(os.listdir(out)) == ['scenario.yaml', 'trajectory.csv', 'trajectory.png']
    assert os.path.getsize(out / 'trajectory.png') > 0
    assert sorted(os.listdir(tmp_path)) == ['out', 's.yaml']
    again = scenario.load(str(out / 'scenario.yaml'))
    assert again.params == CoreXYParams(belt_tension_1=1.0)
