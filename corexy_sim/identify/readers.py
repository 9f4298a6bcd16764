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
Read recorded runs (rosbag2 folders, CSV files) into :class:`~.recording.Recording`.

A rosbag2 folder (MCAP or sqlite3 storage, as ``ros2 bag record`` writes it) is
read with the ``rosbags`` library, no ROS needed; the inputs are opened
read-only.  The topics are found by message type and joint names, wherever
they were remapped or namespaced, unless named (:class:`Topics`):

- **states**: a ``sensor_msgs/msg/JointState`` topic whose messages carry
  ``position`` for ``motor_1`` and ``motor_2`` (sim_node's ``joint_states``,
  ``sim/joint_states`` under the control stack, a real driver's): the motor
  angles [rad] (the encoder) and, in ``effort``, the applied voltage [V].  The
  node fills message k with the state *after* step k and the voltage applied
  *during* it, so the voltage applied from sample k on is the effort of
  message k + 1.  With several candidates, the one with the most messages.
- **pose**: a ``geometry_msgs/msg/PoseStamped`` topic (``collar/pose``): the
  collar x, y [m], interpolated onto the samples' times; read only where there
  is no states topic or :attr:`Topics.pose` names it (the motor angles are the
  better measurement: the encoder itself).
- **commands**, used for the voltages where the states carry no effort:
  JointState commands (``effort`` only: ``joint_commands``),
  ``std_msgs/msg/Float64MultiArray`` ``[v1, v2]`` on a topic called
  ``motor_voltages`` or ``commands`` (the effort controller's).  Each command
  holds from the time it was recorded until the next; a JointState naming one
  motor keeps the other's voltage, as the node does.

The samples are the states' (or else the pose's) messages, on their header
stamps.  Topics without a usable stamp are put on that clock by the smallest
difference between record time and stamp the samples show.  Gaps (dropped
messages) are kept as they are: the time base may be irregular.

A CSV file is the ``corexy-sim run`` table (``t, x, y, ..., v1, v2, ...``:
row k the state after step k + 1, with the voltage applied during it), or any
table with columns ``t, v1, v2`` and ``x, y`` or ``theta_1, theta_2``.

Every problem is a :class:`RecordingError` (an
:class:`~corexy_sim.errors.InputError`) naming the recording, with one line
saying what is wrong.
"""

import math
import os
from typing import Dict, List, NamedTuple, Optional, Sequence, Tuple

from corexy_sim.errors import InputError, require
from corexy_sim.identify.recording import Recording
from corexy_sim.ros.joints import MOTOR_JOINTS
from corexy_sim.ros.topics import ARRAY_TYPE, JOINT_STATE_TYPE, POSE_TYPE
import numpy as np

#: The shortest recording identification accepts [s].
MIN_DURATION = 1.0
#: Names (the last part) of Float64MultiArray topics that carry [v1, v2] commands.
COMMAND_ARRAY_NAMES = ('motor_voltages', 'commands')
#: A sample interval over this many times the median counts as dropped messages.
GAP_FACTOR = 1.5


class RecordingError(InputError):
    """
    A recording cannot be used: ``recording PATH: what is wrong``, on one line.

    An :class:`~corexy_sim.errors.InputError` (``name`` is ``'recording'``,
    ``value`` the path) whose message gives the path whole.

    :param path: the recording as given
    :param rule: what is wrong
    """

    def __init__(self, path: str, rule: str):
        super().__init__('recording', path, rule)
        self.args = (f'recording {path}: {" ".join(rule.split())}',)


class Topics(NamedTuple):
    """
    Topic names given by the user; None: found by type and joint names.

    :param joint_states: the JointState states topic (motor angles, applied voltage)
    :param pose: the PoseStamped collar pose topic
    :param command: a command topic (JointState effort commands or Float64MultiArray
        ``[v1, v2]``), used for the voltages when the states carry no effort
    """

    joint_states: Optional[str] = None
    pose: Optional[str] = None
    command: Optional[str] = None


def read_recordings(paths: Sequence[str], topics: Topics = Topics()) -> List[Recording]:
    """
    Read several recordings of one machine.

    :param paths: rosbag2 folders or CSV files
    :param topics: topic names (the same for every bag), None to find them
    :raises InputError: naming the first recording that cannot be used
    """
    return [read_recording(p, topics) for p in paths]


def read_recording(path: str, topics: Topics = Topics()) -> Recording:
    """
    Read one recording: a rosbag2 folder or a CSV file.

    :param path: the folder (with ``metadata.yaml``) or the ``.csv`` file
    :param topics: topic names, None to find them by type and joint names
    :raises InputError: if it cannot be read or used (one line, naming it)
    """
    if not isinstance(path, str) or not path:
        raise RecordingError(path, 'must name a rosbag2 folder or a CSV file')
    if os.path.isdir(path):
        return _read_bag(path, topics)
    if os.path.isfile(path):
        return _read_csv(path)
    raise RecordingError(path, 'not found (give a rosbag2 folder or a CSV file)')


# -- checks shared by both formats ------------------------------------------------------

def _check(path: str, t: np.ndarray, values: Dict[str, np.ndarray]) -> None:
    def fail(rule: str):
        raise RecordingError(path, rule)

    if len(t) < 2:
        fail(f'has {len(t)} samples: at least {MIN_DURATION:g} s of them are needed')
    for name, col in (('t', t),) + tuple(values.items()):
        bad = ~np.isfinite(col)
        if bad.any():
            k = int(np.argmax(bad))
            when = f't = {float(t[k])!r} s' if np.isfinite(t[k]) else f'sample {k}'
            fail(f'{name} is {float(col[k])!r} at {when} (sample {k}): every sample must be '
                 'finite')
    back = np.nonzero(np.diff(t) <= 0.0)[0]
    if len(back):
        k = int(back[0])
        fail(f'time stamps go back (or repeat): {float(t[k + 1])!r} s follows '
             f'{float(t[k])!r} s (sample {k + 1})')
    if t[-1] - t[0] < MIN_DURATION:
        fail(f'lasts {t[-1] - t[0]:.6g} s: shorter than {MIN_DURATION:g} s')
    positions = [values[k] for k in ('theta_1', 'theta_2', 'x', 'y') if k in values]
    if not any(_moved(col) for col in positions):
        fail('nothing moved: the measured positions stay within their noise and resolution')


def _moved(col: np.ndarray) -> bool:
    # Moved: the range exceeds what a still sensor shows: 20 times the noise
    # (from the median absolute deviation of the first differences, which
    # smooth motion hardly raises) and 3 times the resolution (the smallest step).
    span = float(np.ptp(col))
    d = np.diff(col)
    noise = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / math.sqrt(2.0)
    steps = np.abs(d[d != 0.0])
    quantum = float(steps.min()) if len(steps) else 0.0
    return span > max(1e-9, 20.0 * noise, 3.0 * quantum)


def _meta_time(t: np.ndarray) -> Dict[str, object]:
    dt = np.diff(t)
    step = float(np.median(dt))
    gaps = int(np.count_nonzero(dt > GAP_FACTOR * step))
    return {'time_step': step, 'gaps': gaps, 'samples': int(len(t)),
            'irregular': bool(np.ptp(dt) > 1e-6 * step)}


def _next_applied(effort: np.ndarray) -> np.ndarray:
    # Message k carries the voltage of the step ending at its stamp; the
    # Recording wants the voltage applied from sample k on: message k + 1's.
    out = np.empty_like(effort)
    out[:-1] = effort[1:]
    out[-1:] = effort[-1:]
    return out


# -- CSV --------------------------------------------------------------------------------

def _read_csv(path: str) -> Recording:
    def fail(rule: str):
        raise RecordingError(path, rule)

    try:
        with open(path, 'r', encoding='utf-8', newline='') as f:
            header = [h.strip() for h in f.readline().strip().split(',')]
            has = set(header)
            if not {'t', 'v1', 'v2'} <= has or not ({'x', 'y'} <= has
                                                    or {'theta_1', 'theta_2'} <= has):
                fail('needs the columns t, v1, v2 and x, y or theta_1, theta_2 (the '
                     f'corexy-sim run CSV); its first line is: {",".join(header)[:200]}')
            if len(has) != len(header):
                fail(f'its header names a column twice: {",".join(header)}')
            try:
                data = np.loadtxt(f, delimiter=',', ndmin=2)
            except ValueError as e:
                fail(f'is not a table of numbers under its header: {" ".join(str(e).split())}')
    except OSError as e:
        fail(f'cannot be read: {e.strerror}')
    except UnicodeDecodeError:
        fail('is not UTF-8 text (neither a CSV file nor a rosbag2 folder)')
    if data.shape[1] != len(header):
        fail(f'has rows of {data.shape[1]} fields under a header of {len(header)}')
    col = {name: np.ascontiguousarray(data[:, j], dtype=float) for j, name in enumerate(header)}
    t = col['t']
    values = {'v1': col['v1'], 'v2': col['v2']}
    for name in ('theta_1', 'theta_2', 'x', 'y'):
        if name in col:
            values[name] = col[name]
    _check(path, t, values)
    meta: Dict[str, object] = {'format': 'csv', 'voltage_source': 'v1, v2 columns'}
    meta.update(_meta_time(t))
    return Recording(source=path, t=t, v1=_next_applied(col['v1']), v2=_next_applied(col['v2']),
                     theta_1=col.get('theta_1'), theta_2=col.get('theta_2'),
                     x=col.get('x'), y=col.get('y'), meta=meta)


# -- rosbag2 ----------------------------------------------------------------------------

def _rosbags():
    require('rosbags.rosbag2', 'reading rosbag2 recordings')
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError
    from rosbags.typesys import get_typestore, Stores
    return Reader, ReaderError, get_typestore(Stores.ROS2_JAZZY)


def _stamp(msg) -> int:
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


def _read_bag(path: str, topics: Topics) -> Recording:
    def fail(rule: str):
        raise RecordingError(path, rule)

    reader_type, reader_error, store = _rosbags()
    if not os.path.isfile(os.path.join(path, 'metadata.yaml')):
        fail('is a folder without metadata.yaml: not a rosbag2 folder')
    try:
        with reader_type(path) as reader:
            return _from_reader(path, reader, store, topics)
    except reader_error as e:
        fail(f'cannot be read as a rosbag2: {" ".join(str(e).split())}')
    except (KeyError, ValueError, AssertionError, IndexError, TypeError) as e:
        if isinstance(e, InputError):
            raise
        fail(f'holds a message that cannot be decoded: {type(e).__name__}: '
             f'{" ".join(str(e).split())[:200]}')


def _from_reader(path: str, reader, store, topics: Topics) -> Recording:
    def fail(rule: str):
        raise RecordingError(path, rule)

    conns = {}
    for c in reader.connections:
        conns.setdefault(c.topic, []).append(c)
    types = {name: cs[0].msgtype for name, cs in conns.items()}
    listing = ', '.join(f'{n} ({types[n].split("/")[-1]})' for n in sorted(types)) or 'none'

    def named(name: Optional[str], allowed: Tuple[str, ...], option: str) -> Optional[str]:
        return _named_topic(path, types, listing, name, allowed, option)

    state_name = named(topics.joint_states, (JOINT_STATE_TYPE,), '--joint-states-topic')
    pose_name = named(topics.pose, (POSE_TYPE,), '--pose-topic')
    command_name = named(topics.command, (JOINT_STATE_TYPE, ARRAY_TYPE), '--command-topic')
    states, joint_cmds, arrays, poses = _read_topics(reader, store, conns, state_name,
                                                     pose_name, command_name)
    if state_name is not None and state_name not in states:
        fail(f'topic {state_name} (--joint-states-topic) has no message with the positions of '
             f'{", ".join(MOTOR_JOINTS)}')
    if pose_name is not None and pose_name not in poses:
        fail(f'topic {pose_name} (--pose-topic) has no message')
    state_name = state_name or _most(states)
    pose_name = pose_name or _pick_pose(poses)
    if state_name is None and pose_name is None:
        fail('has no states topic (sensor_msgs/msg/JointState with the positions of motor_1, '
             'motor_2, e.g. joint_states) nor a collar pose (geometry_msgs/msg/PoseStamped); '
             f'its topics: {listing}')

    meta: Dict[str, object] = {'format': 'rosbag2/' + _storage(path),
                               'topics': {}}
    if state_name is not None:
        log, stamps, pos, effort = states[state_name]
        meta['topics']['joint_states'] = state_name
    else:
        log, stamps, _, _ = poses[pose_name]
        pos = effort = None
    if not stamps.any():
        stamps = log   # no stamps at all: the record times are all there is
    # The samples' clock against the recorder's: the smallest lag (the fastest
    # delivery) puts record times of unstamped topics on the stamps' clock.
    offset = int(np.min(log - stamps))
    t0 = int(stamps[0])
    t = (stamps - t0) / 1e9

    values: Dict[str, np.ndarray] = {}
    theta_1 = theta_2 = None
    if pos is not None:
        theta_1, theta_2 = pos[:, 0].copy(), pos[:, 1].copy()
        values.update(theta_1=theta_1, theta_2=theta_2)
    x, y = _collar(poses, pose_name, state_name, t, t0, meta)
    if x is not None:
        values.update(x=x, y=y)

    # Voltages: the states' effort, else the command topics (held from each message).
    if effort is not None and command_name is None:
        v = _next_applied(effort)
        meta['voltage_source'] = f'{state_name} effort (applied voltage)'
    else:
        sources = [command_name] if command_name else sorted(set(joint_cmds) | set(arrays))
        events = _command_events(sources, joint_cmds, arrays, offset)
        if not events:
            fail('has no voltages: the states carry no effort and there is no command topic '
                 '(JointState effort commands, or Float64MultiArray [v1, v2] on motor_voltages '
                 f'or .../commands); its topics: {listing}')
        v = _hold(events, stamps)
        meta['voltage_source'] = ', '.join(sources) + ' (commands, held)'
    values.update(v1=v[:, 0], v2=v[:, 1])
    _check(path, t, values)
    meta.update(_meta_time(t))
    meta['start_stamp'] = t0 / 1e9
    used = ', '.join(str(n) for n in meta['topics'].values())
    return Recording(source=f'{path} [{used}]', t=t, v1=np.ascontiguousarray(v[:, 0]),
                     v2=np.ascontiguousarray(v[:, 1]), theta_1=theta_1, theta_2=theta_2,
                     x=x, y=y, meta=meta)


def _named_topic(path: str, types: Dict[str, str], listing: str, name: Optional[str],
                 allowed: Tuple[str, ...], option: str) -> Optional[str]:
    """Return the recorded topic an option names (with or without the leading /)."""
    if name is None:
        return None
    full = name if name.startswith('/') else '/' + name
    hit = full if full in types else (name if name in types else None)
    if hit is None:
        raise RecordingError(path, f'has no topic {name} ({option}); its topics: {listing}')
    if types[hit] not in allowed:
        raise RecordingError(path, f'topic {hit} ({option}) has type {types[hit]}, expected '
                             f'{" or ".join(allowed)}')
    return hit


def _read_topics(reader, store, conns: dict, state_name: Optional[str],
                 pose_name: Optional[str], command_name: Optional[str]):
    """Return (states, joint commands, command arrays, poses) per topic, in one pass each."""
    # Pass 1: the JointState topics and the command arrays; the pose only if needed.
    def raws(kinds, keep=lambda topic: True):
        wanted = [c for cs in conns.values() for c in cs if c.msgtype in kinds and keep(c.topic)]
        found: Dict[str, Tuple[list, list]] = {}
        # (An empty list would mean every connection to rosbags.)
        for conn, log_ns, raw in (reader.messages(connections=wanted) if wanted else ()):
            logs, data = found.setdefault(conn.topic, ([], []))
            logs.append(log_ns)
            data.append(raw)
        return found

    def is_command_array(topic: str) -> bool:
        return topic.rsplit('/', 1)[-1] in COMMAND_ARRAY_NAMES or topic == command_name

    states: Dict[str, tuple] = {}
    joint_cmds: Dict[str, list] = {}
    arrays: Dict[str, list] = {}
    for topic, (logs, data) in raws((JOINT_STATE_TYPE,)).items():
        state, cmds = _joint_states(store, logs, data)
        if state is not None:
            states[topic] = state
        if cmds:
            joint_cmds[topic] = cmds
    for topic, (logs, data) in raws((ARRAY_TYPE,), is_command_array).items():
        arrays[topic] = [(log_ns, np.asarray(store.deserialize_cdr(raw, ARRAY_TYPE).data, float))
                         for log_ns, raw in zip(logs, data)]
    poses: Dict[str, tuple] = {}
    if pose_name is not None or (state_name is None and not states):
        for topic, (logs, data) in raws((POSE_TYPE,),
                                        lambda t: pose_name in (None, t)).items():
            poses[topic] = _poses(store, logs, data)
    return states, joint_cmds, arrays, poses


def _collar(poses: dict, pose_name: Optional[str], state_name: Optional[str], t: np.ndarray,
            t0: int, meta: dict) -> Tuple[Optional[np.ndarray], Optional[np.ndarray]]:
    """Return the collar x, y [m] on the samples from the pose topic (None, None if none)."""
    if pose_name is None:
        return None, None
    _, pstamps, px, py = poses[pose_name]
    pt = (pstamps - t0) / 1e9
    meta['topics']['pose'] = pose_name
    if state_name is None:
        return px, py
    if len(pt) >= 2 and np.all(np.diff(pt) > 0):
        # Onto the states' samples, inside the pose's time range only.
        inside = (t >= pt[0]) & (t <= pt[-1])
        if inside.all():
            return np.interp(t, pt, px), np.interp(t, pt, py)
    return None, None


def _command_events(sources: List[str], joint_cmds: dict, arrays: dict, offset: int) -> list:
    """Return the command messages as (time on the stamps' clock [ns], {joint: V})."""
    events = []
    for name in sources:
        for log_ns, pairs in joint_cmds.get(name, ()):
            events.append((log_ns - offset, pairs))
        for log_ns, data in arrays.get(name, ()):
            if len(data) == 2:
                events.append((log_ns - offset, dict(zip(MOTOR_JOINTS, data.tolist()))))
    return events


def _joint_states(store, logs: list, data: list):
    """
    Decode one JointState topic: the states (if it carries motor positions) and commands.

    :returns: ``((log, stamps, pos (n, 2), effort (n, 2) or None) or None, commands)``,
        commands a list of (log time [ns], {motor: voltage})
    """
    log = np.array(logs, dtype=np.int64)
    fast = _fast_joint_states(store, data)
    if fast is not None:
        names, stamps, position, velocity, effort = fast
        if all(m in names for m in MOTOR_JOINTS) and position.shape[1] == len(names):
            idx = [names.index(m) for m in MOTOR_JOINTS]
            eff = effort[:, idx] if effort.shape[1] == len(names) else None
            return (log, stamps, position[:, idx], eff), []
        if position.shape[1] == 0 and velocity.shape[1] == 0 and \
                any(m in names for m in MOTOR_JOINTS) and effort.shape[1] == len(names):
            cmds = [(int(t), {n: float(v) for n, v in zip(names, row) if n in MOTOR_JOINTS})
                    for t, row in zip(log.tolist(), effort)]
            return None, cmds
        return None, []
    rows, cmds = [], []
    for log_ns, raw in zip(logs, data):
        msg = store.deserialize_cdr(raw, JOINT_STATE_TYPE)
        names = list(msg.name)
        if len(msg.position) == len(names) and all(m in names for m in MOTOR_JOINTS):
            idx = [names.index(m) for m in MOTOR_JOINTS]
            effort = (np.asarray(msg.effort, float)[idx] if len(msg.effort) == len(names)
                      else None)
            rows.append((log_ns, _stamp(msg), np.asarray(msg.position, float)[idx], effort))
        elif not len(msg.position) and not len(msg.velocity) and \
                any(m in names for m in MOTOR_JOINTS):
            cmds.append((log_ns, {n: float(e) for n, e in zip(names, msg.effort)
                                  if n in MOTOR_JOINTS}))
    if not rows:
        return None, cmds
    # The applied voltage, if every message carries effort (a driver may leave it empty).
    effort = (None if any(r[3] is None for r in rows)
              else np.array([r[3] for r in rows], dtype=float))
    return (np.array([r[0] for r in rows], dtype=np.int64),
            np.array([r[1] for r in rows], dtype=np.int64),
            np.array([r[2] for r in rows], dtype=float), effort), cmds


def _poses(store, logs: list, data: list):
    """Decode one PoseStamped topic: (log, stamps, x, y), arrays of shape (n,)."""
    log = np.array(logs, dtype=np.int64)
    fast = _fast_poses(store, data)
    if fast is not None:
        return (log,) + fast
    msgs = [store.deserialize_cdr(raw, POSE_TYPE) for raw in data]
    return (log, np.array([_stamp(m) for m in msgs], dtype=np.int64),
            np.array([m.pose.position.x for m in msgs], dtype=float),
            np.array([m.pose.position.y for m in msgs], dtype=float))


# -- the fast path: every message of a topic laid out alike -----------------------------
# A recorder's messages of one topic are usually the same bytes but for the stamp and
# the numbers (same names, same frame).  Then the whole topic is one byte table whose
# columns are read with numpy instead of deserializing every message; the first and
# last messages are checked against rosbags' deserializer, and anything else (lengths
# or fixed bytes that differ, big-endian CDR) takes the message-by-message path.

def _align(offset: int, n: int) -> int:
    # CDR aligns relative to the end of the 4-byte encapsulation header.
    return 4 + -(-(offset - 4) // n) * n


def _u32(buf: bytes, offset: int) -> int:
    return int.from_bytes(buf[offset:offset + 4], 'little')


def _after_header(buf: bytes) -> int:
    # stamp (int32 sec, uint32 nanosec) then frame_id (uint32 length with the NUL, bytes).
    return 16 + _u32(buf, 12)


def _joint_state_layout(buf: bytes):
    if buf[:2] != b'\x00\x01':   # little-endian CDR only
        return None
    o = _align(_after_header(buf), 4)
    count, o = _u32(buf, o), o + 4
    names = []
    for _ in range(count):
        o = _align(o, 4)
        length = _u32(buf, o)
        names.append(buf[o + 4:o + 3 + length].decode('utf-8'))
        o += 4 + length
    arrays = {}
    for key in ('position', 'velocity', 'effort'):
        o = _align(o, 4)
        n, o = _u32(buf, o), o + 4
        if n:
            o = _align(o, 8)
        arrays[key] = (o, n)
        o += 8 * n
    return (names, arrays) if o == len(buf) else None


def _byte_table(data: list, varying) -> Optional[np.ndarray]:
    size = len(data[0])
    if any(len(raw) != size for raw in data):
        return None
    table = np.frombuffer(b''.join(bytes(raw) for raw in data), dtype=np.uint8)
    table = table.reshape(len(data), size)
    fixed = np.ones(size, dtype=bool)
    fixed[4:12] = False       # the stamp
    for off, n in varying:
        fixed[off:off + 8 * n] = False
    if not np.array_equal(table[:, fixed], np.broadcast_to(table[0, fixed],
                                                           (len(data), int(fixed.sum())))):
        return None
    return table


def _stamps(table: np.ndarray) -> np.ndarray:
    sec = np.ascontiguousarray(table[:, 4:8]).view('<i4').ravel().astype(np.int64)
    nsec = np.ascontiguousarray(table[:, 8:12]).view('<u4').ravel().astype(np.int64)
    return sec * 1_000_000_000 + nsec


def _doubles(table: np.ndarray, off: int, n: int) -> np.ndarray:
    return np.ascontiguousarray(table[:, off:off + 8 * n]).view('<f8').reshape(len(table), n)


def _fast_joint_states(store, data: list):
    first = bytes(data[0])
    layout = _joint_state_layout(first)
    if layout is None:
        return None
    names, arrays = layout
    table = _byte_table(data, arrays.values())
    if table is None:
        return None
    out = (names, _stamps(table)) + tuple(_doubles(table, *arrays[k])
                                          for k in ('position', 'velocity', 'effort'))
    for k in (0, len(data) - 1):
        msg = store.deserialize_cdr(data[k], JOINT_STATE_TYPE)
        if list(msg.name) != names or _stamp(msg) != out[1][k] or not all(
                np.array_equal(np.asarray(getattr(msg, key), float), col[k])
                for key, col in zip(('position', 'velocity', 'effort'), out[2:])):
            return None
    return out


def _fast_poses(store, data: list):
    first = bytes(data[0])
    if first[:2] != b'\x00\x01':
        return None
    off = _align(_after_header(first), 8)
    if off + 56 != len(first):
        return None
    table = _byte_table(data, [(off, 7)])
    if table is None:
        return None
    values = _doubles(table, off, 7)
    stamps, x, y = _stamps(table), values[:, 0].copy(), values[:, 1].copy()
    for k in (0, len(data) - 1):
        msg = store.deserialize_cdr(data[k], POSE_TYPE)
        if _stamp(msg) != stamps[k] or msg.pose.position.x != x[k] \
                or msg.pose.position.y != y[k]:
            return None
    return stamps, x, y


def _hold(events: list, stamps: np.ndarray) -> np.ndarray:
    # The voltages in force at each sample: the latest command at or before it
    # (0 V before the first), a motor a JointState leaves out keeping its value.
    events.sort(key=lambda e: e[0])
    times = np.array([e[0] for e in events], dtype=np.int64)
    table = np.zeros((len(events) + 1, 2))
    current = [0.0, 0.0]
    for k, (_, pairs) in enumerate(events):
        for j, name in enumerate(MOTOR_JOINTS):
            if name in pairs:
                current[j] = pairs[name]
        table[k + 1] = current
    return table[np.searchsorted(times, stamps, side='right')]


def _most(candidates: Dict[str, list]) -> Optional[str]:
    if not candidates:
        return None
    # The most messages (sim_node's 1 kHz states over a broadcaster's copy); ties: shortest.
    return sorted(candidates, key=lambda n: (-len(candidates[n][0]), len(n), n))[0]


def _pick_pose(poses: Dict[str, list]) -> Optional[str]:
    collar = {n: r for n, r in poses.items() if n.endswith('collar/pose')}
    return _most(collar or poses)


def _storage(path: str) -> str:
    names = os.listdir(path)
    kinds = [kind for kind, ext in (('mcap', '.mcap'), ('sqlite3', '.db3'))
             if any(n.endswith(ext) for n in names)]
    return '+'.join(kinds) or 'unknown'
