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
Reading recordings: offline runs (bag and CSV), hand-made bags like real ones, bad input.

The bags are written here with rosbags' own writer and typestore (the format
ros2 bag record writes), from schedules the test knows, so the expected
recording follows from the schedule, not from the reader's code.
"""

import hashlib
import math
import os

from corexy_sim.errors import InputError
from corexy_sim.identify.readers import read_recording, read_recordings, Topics
from corexy_sim.model.measurement import MeasurementParams
from corexy_sim.offline import scenario
from corexy_sim.offline.run_to_folder import run_to_folder
import numpy as np
import pytest

rosbag2 = pytest.importorskip('rosbags.rosbag2', reason='needs rosbags (the offline extra)')
typesys = pytest.importorskip('rosbags.typesys', reason='needs rosbags (the offline extra)')
pytest.importorskip('yaml', reason='needs PyYAML (the offline extra)')
StoragePlugin, Writer = rosbag2.StoragePlugin, rosbag2.Writer

STORE = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
JS = 'sensor_msgs/msg/JointState'
POSE = 'geometry_msgs/msg/PoseStamped'
ARRAY = 'std_msgs/msg/Float64MultiArray'
STRING = 'std_msgs/msg/String'


def _tree_hash(path):
    h = hashlib.sha256()
    for root, _, files in sorted(os.walk(path)):
        for name in sorted(files):
            full = os.path.join(root, name)
            h.update(full.encode())
            with open(full, 'rb') as f:
                h.update(f.read())
            h.update(str(os.stat(full).st_mtime_ns).encode())
    return h.hexdigest()


# -- hand-made bags ---------------------------------------------------------------------

def _stamp(ns):
    time_type = STORE.types['builtin_interfaces/msg/Time']
    return time_type(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)


def _header(ns):
    header_type = STORE.types['std_msgs/msg/Header']
    return header_type(stamp=_stamp(ns), frame_id='')


def joint_state(ns, names, position=(), effort=()):
    return STORE.types[JS](header=_header(ns), name=list(names),
                           position=np.array(position, dtype=float),
                           velocity=np.zeros(0), effort=np.array(effort, dtype=float))


def pose(ns, x, y):
    types = STORE.types
    p = types['geometry_msgs/msg/Pose'](
        position=types['geometry_msgs/msg/Point'](x=x, y=y, z=0.0),
        orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
    return types[POSE](header=_header(ns), pose=p)


def array(values):
    types = STORE.types
    layout = types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
    return types[ARRAY](layout=layout, data=np.array(values, dtype=float))


def write_bag(path, messages, storage=StoragePlugin.MCAP):
    """Write ``messages``: a list of (topic, type, log time [ns], message)."""
    writer = Writer(str(path), version=9, storage_plugin=storage)
    writer.open()
    conns = {}
    for topic, kind, ns, msg in sorted(messages, key=lambda m: m[2]):
        if topic not in conns:
            conns[topic] = writer.add_connection(topic, kind, typestore=STORE)
        writer.write(conns[topic], ns, STORE.serialize_cdr(msg, kind))
    writer.close()
    return str(path)


MOTORS = ('motor_1', 'motor_2')
NAMES = ('motor_1', 'motor_2', 'gantry_y', 'collar_x')


def _motion(n, step=0.001):
    t = step * np.arange(n)
    return t, 2.0 * np.sin(2.0 * np.pi * 0.7 * t), 1.5 * np.sin(2.0 * np.pi * 0.4 * t + 0.3)


# -- offline runs -----------------------------------------------------------------------

@pytest.fixture(scope='module')
def noisy_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('run')
    data = {'duration': 2.0, 'input': {'circle': {'amplitude': 3.0, 'frequency': 0.5}},
            'measurement': {'encoder_counts': 4096, 'position_noise': 2.0e-5, 'noise_seed': 5}}
    scen = scenario.from_dict(data)
    run_to_folder(scen, str(tmp / 'out'), bag=True)
    return scen, tmp / 'out'


def test_an_offline_bag_reads_with_the_applied_voltage_from_each_sample_on(noisy_run):
    scen, out = noisy_run
    rec = read_recording(str(out / 'bag'))
    csv = read_recording(str(out / 'trajectory.csv'))
    tau = scen.params.time_step
    assert rec.meta['topics'] == {'joint_states': '/joint_states'}
    assert len(rec.t) == len(csv.t) == 2000
    # The bag's time counts from its first sample (after the first step, t = T).
    assert np.allclose(rec.t, tau * np.arange(2000), atol=1e-12)
    assert np.allclose(csv.t, tau * np.arange(1, 2001), atol=1e-12)
    # Sample k's voltage is the one applied from its time on: the scenario's input at
    # t = (k + 1) T (the last sample holds).
    expected = scen.signal.sample(csv.t)
    for r in (rec, csv):
        assert np.allclose(r.v1[:-1], expected[:-1, 0], atol=1e-12)
        assert np.allclose(r.v2[:-1], expected[:-1, 1], atol=1e-12)


def test_the_measurement_section_reaches_the_bag_and_the_csv(noisy_run):
    scen, out = noisy_run
    rec = read_recording(str(out / 'bag'), Topics(pose='/collar/pose'))
    csv = read_recording(str(out / 'trajectory.csv'))
    count = 2.0 * math.pi / 4096
    # Encoder angles: whole counts.
    for theta in (rec.theta_1, rec.theta_2):
        assert np.allclose(theta / count, np.round(theta / count), atol=1e-6)
    # Pose = the collar from the counted angles (Eqs. 11-12) plus 20 um of noise.
    r = scen.params.pulley_radius
    noise = np.concatenate([rec.x - r * (rec.theta_1 + rec.theta_2) / 2.0,
                            rec.y - r * (rec.theta_1 - rec.theta_2) / 2.0])
    assert abs(np.std(noise) / 2.0e-5 - 1.0) < 0.06
    assert abs(np.mean(noise)) < 3 * 2.0e-5 / math.sqrt(len(noise))
    # The CSV holds the same measured positions as the bag (to its 12 digits).
    assert np.allclose(csv.x, rec.x, rtol=1e-11, atol=1e-16)
    assert np.allclose(csv.y, rec.y, rtol=1e-11, atol=1e-16)


def test_the_measured_angles_are_the_exact_ones_floored_to_a_count(noisy_run):
    scen, out = noisy_run
    exact = scenario.from_dict({'duration': 2.0, 'input': scen.input_spec})
    run_to_folder(exact, str(out.parent / 'exact'), bag=True)
    ideal = read_recording(str(out.parent / 'exact' / 'bag'))
    rec = read_recording(str(out / 'bag'))
    count = 2.0 * math.pi / 4096
    for q, e in ((rec.theta_1, ideal.theta_1), (rec.theta_2, ideal.theta_2)):
        assert np.all(e - q >= -1e-9) and np.all(e - q < count + 1e-9)
    assert scen.measurement == MeasurementParams(encoder_counts=4096, position_noise=2.0e-5,
                                                 noise_seed=5)


# -- bags like a real machine's ---------------------------------------------------------

def _real_like(tmp_path, storage):
    """States at 1 kHz with jitter and drops, no effort; commands on two topics."""
    rng = np.random.default_rng(1)
    n = 1500
    t, th1, th2 = _motion(n)
    stamps = np.round((5.0 + t + rng.uniform(-2e-4, 2e-4, n)) * 1e9).astype(np.int64)
    dropped = {100, 101, 102, 700, 1200}
    offset = 1000 * 10 ** 9    # the recorder's clock runs 1000 s ahead of the stamps
    msgs = []
    for k in range(n):
        if k in dropped:
            continue
        msgs.append(('/sim/joint_states', JS, int(stamps[k]) + offset,
                     joint_state(int(stamps[k]), NAMES, (th1[k], th2[k], 0.0, 0.0))))
    # Commands at known times [s on the stamps' clock], never on a sample's stamp.
    schedule = [(5.0, '/sim/joint_commands', {'motor_1': 1.0, 'motor_2': -1.0}),
                (5.3003, '/sim/motor_voltages', {'motor_1': 2.0, 'motor_2': 0.5}),
                (5.6007, '/sim/joint_commands', {'motor_2': 3.0}),
                (6.1001, '/sim/motor_voltages', {'motor_1': -2.5, 'motor_2': -0.5})]
    for when, topic, values in schedule:
        ns = int(round(when * 1e9)) - 500_000 + offset
        if topic.endswith('joint_commands'):
            msg = joint_state(0, list(values), (), list(values.values()))
            msgs.append((topic, JS, ns, msg))
        else:
            msgs.append((topic, ARRAY, ns, array([values['motor_1'], values['motor_2']])))
    path = write_bag(tmp_path / f'real_{storage.name}', msgs, storage)
    keep = np.array([k for k in range(n) if k not in dropped])
    return path, stamps[keep], th1[keep], th2[keep], schedule, offset


@pytest.mark.parametrize('storage', [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_a_namespaced_bag_with_commands_only_holds_each_command(tmp_path, storage):
    path, stamps, th1, th2, schedule, _ = _real_like(tmp_path, storage)
    before = _tree_hash(path)
    rec = read_recording(path)
    assert _tree_hash(path) == before          # read-only
    assert rec.meta['topics']['joint_states'] == '/sim/joint_states'
    assert rec.meta['format'] == 'rosbag2/' + ('sqlite3' if storage.name == 'SQLITE3'
                                               else 'mcap')
    assert rec.meta['gaps'] == 3               # 100-102 is one gap, 700, 1200
    assert np.allclose(rec.t, (stamps - stamps[0]) / 1e9)
    assert np.array_equal(rec.theta_1, th1) and np.array_equal(rec.theta_2, th2)
    # Expected from the schedule: each motor's latest command at or before the
    # sample (0.5 ms early: each command arrived 0.5 ms before its time).
    v = np.zeros((len(stamps), 2))
    current = [0.0, 0.0]
    for when, _, values in schedule:
        current = [values.get('motor_1', current[0]), values.get('motor_2', current[1])]
        v[stamps / 1e9 >= when - 0.0005] = current
    assert np.array_equal(np.column_stack([rec.v1, rec.v2]), v)


def test_the_fuller_states_topic_wins_and_an_option_names_another(tmp_path):
    n = 1500
    t, th1, th2 = _motion(n)
    msgs = []
    for k in range(n):
        ns = int(round((1.0 + t[k]) * 1e9))
        msgs.append(('/sim/joint_states', JS, ns,
                     joint_state(ns, NAMES, (th1[k], th2[k], 0, 0), (1.0, 2.0, 0, 0))))
        if k % 4 == 0:   # a broadcaster's copy at a quarter of the rate
            msgs.append(('/joint_states', JS, ns,
                         joint_state(ns, MOTORS, (th1[k], th2[k]), (1.0, 2.0))))
        msgs.append(('/collar/pose', POSE, ns, pose(ns, 0.05 * (th1[k] + th2[k]) / 2, 0.0)))
    path = write_bag(tmp_path / 'two', msgs)
    rec = read_recording(path)
    assert rec.meta['topics']['joint_states'] == '/sim/joint_states' and len(rec.t) == n
    assert np.all(rec.v1 == 1.0) and np.all(rec.v2 == 2.0)
    assert rec.x is None          # the pose only where asked for or without states
    posed = read_recording(path, Topics(pose='collar/pose'))
    assert np.allclose(posed.x, 0.05 * (th1 + th2) / 2, atol=1e-15)
    other = read_recording(path, Topics(joint_states='joint_states'))
    assert other.meta['topics']['joint_states'] == '/joint_states' and len(other.t) == n // 4
    both = read_recordings([path, path])
    assert len(both) == 2 and np.array_equal(both[0].t, both[1].t)


# -- bad input --------------------------------------------------------------------------

def _states(tmp_path, name, th1, th2=None, t=None, extra=()):
    th2 = th1 if th2 is None else th2
    t = 0.001 * np.arange(len(th1)) if t is None else t
    msgs = list(extra)
    for k in range(len(th1)):
        ns = int(round((2.0 + t[k]) * 1e9))
        msgs.append(('/joint_states', JS, 10 ** 9 + k,
                     joint_state(ns, MOTORS, (th1[k], th2[k]), (1.0, 1.0))))
    return write_bag(tmp_path / name, msgs)


def _fails(path, *words, topics=Topics()):
    with pytest.raises(InputError) as info:
        read_recording(str(path), topics)
    text = str(info.value)
    assert '\n' not in text and str(path) in text
    for w in words:
        assert w in text, text
    return text


def test_every_bad_recording_is_one_line_naming_it(tmp_path):
    _, th1, th2 = _motion(1500)
    # No states nor pose: another type only.
    other = write_bag(tmp_path / 'other', [('/chatter', STRING, 1, STORE.types[STRING](data='x'))])
    _fails(other, 'no states topic', '/chatter')
    good = _states(tmp_path, 'good', th1, th2)
    _fails(good, 'type sensor_msgs/msg/JointState', topics=Topics(pose='/joint_states'))
    _fails(good, 'no topic /nothing', topics=Topics(joint_states='/nothing'))
    bad = th1.copy()
    bad[700] = math.nan
    _fails(_states(tmp_path, 'nan', bad, th2), 'theta_1 is nan', 'finite')
    bad[700] = math.inf
    _fails(_states(tmp_path, 'inf', bad, th2), 'theta_1 is inf')
    t = 0.001 * np.arange(1500)
    t[900] = t[898]
    _fails(_states(tmp_path, 'back', th1, th2, t=t), 'go back')
    _fails(_states(tmp_path, 'short', th1[:900], th2[:900]), 'shorter than 1 s')
    count = 2 * math.pi / 4096
    still = np.where(np.arange(1500) % 7 == 0, count, 0.0)    # one count of jitter at rest
    _fails(_states(tmp_path, 'still', still, still), 'nothing moved')
    empty = tmp_path / 'empty'
    empty.mkdir()
    _fails(empty, 'not a rosbag2')
    _fails(tmp_path / 'missing', 'not found')
    # No voltages: states without effort and no command topic.
    msgs = [('/js', JS, 10 ** 9 + k, joint_state(10 ** 9 + k * 10 ** 6, MOTORS, (th1[k], th2[k])))
            for k in range(1500)]
    _fails(write_bag(tmp_path / 'noeffort', msgs), 'has no voltages')


def test_bad_csv_files(tmp_path):
    t, th1, _ = _motion(1500)
    good = tmp_path / 'good.csv'
    rows = '\n'.join(f'{a:.17g},{b:.17g},{b / 2:.17g},1.0,0.5' for a, b in zip(t, th1))
    good.write_text('t,x,y,v1,v2\n' + rows + '\n')
    rec = read_recording(str(good))
    assert rec.theta_1 is None and np.array_equal(rec.x, th1) and np.all(rec.v1 == 1.0)
    (tmp_path / 'cols.csv').write_text('t,a,b\n0,1,2\n')
    _fails(tmp_path / 'cols.csv', 'needs the columns t, v1, v2')
    (tmp_path / 'text.csv').write_text('t,x,y,v1,v2\n0,1,2,hello,3\n')
    _fails(tmp_path / 'text.csv', 'not a table of numbers')
    (tmp_path / 'nan.csv').write_text('t,x,y,v1,v2\n' + rows.replace('1.0,0.5', 'nan,0.5', 1))
    _fails(tmp_path / 'nan.csv', 'v1 is nan')
    (tmp_path / 'bin.csv').write_bytes(b'\xff\xfe\x00garbage')
    _fails(tmp_path / 'bin.csv', 'UTF-8')


def test_a_params_file_is_not_mistaken_for_a_recording(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    rotor_inertia: 0.001\n')
    _fails(path, 'needs the columns')
