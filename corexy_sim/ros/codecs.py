# Copyright 2026 The corexy_sim Authors  # noqa: A005 (the name the issues give it)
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
CDR encoders of the per-step messages, one per topic, without rclpy.

The per-step messages have a fixed layout: once the frame id, the joint names
and the array labels are chosen, only the stamp and a few float64 values change
from step to step.  A :class:`Codec` is built once from the parts that do not
change (a *template*: the whole serialized message with zeros in the changing
slots) and then writes the changing values in place:

- :meth:`Codec.encode` ``(stamp_ns, *values) -> bytes``: one message, the bytes
  the node hands to rclpy's ``publish`` (a serialized message);
- :meth:`Codec.encode_chunk` ``(stamps_ns, *columns) -> (n, size) uint8``: n
  messages at once, written with numpy (row k is message k, bit for bit what
  :meth:`~Codec.encode` gives for the values of row k);
- :meth:`Codec.encode_state` / :meth:`Codec.encode_states`: the same from a
  :class:`corexy_sim.device.DeviceState` (or a device), or from a mapping of
  (n,) arrays named by its fields (a chunk of a trajectory).

The bytes are ROS 2's serialization: the 4-byte encapsulation header
``00 01 00 00`` (CDR, little endian), then the fields in ``.msg`` order with
CDR alignment (an n-byte primitive starts at a multiple of n counted from the
byte after the header; strings and sequences are a uint32 count, strings with
their NUL).  :func:`topic_codecs` returns the codec of every per-step topic of
:data:`corexy_sim.ros.topics.TOPICS` (/clock included) with the field mapping of
:class:`corexy_sim.ros.messages.MessageSet` (which stays the one for message
objects); the tests check both against rosbags' serializer and deserializer and
against rclpy's ``serialize_message``.

Stamps are whole nanoseconds of sim time, :func:`corexy_sim.ros.messages.stamp_ns`
(:func:`stamps_ns` for arrays), split into ``sec`` (int32) and ``nanosec``
(uint32) as :func:`~corexy_sim.ros.messages.set_stamp` does.  Values are
written as IEEE float64 as given: nan, inf, -0.0 and subnormals pass unchanged.
"""

import operator
import struct
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from corexy_sim.errors import InputError, ParameterError
from corexy_sim.ros.joints import JOINT_NAMES
from corexy_sim.ros.messages import DEAD_ZONE_FIELDS, MOTOR_NAMES, NS_PER_S, stamp_ns
from corexy_sim.ros.topics import (ARRAY_TYPE, CLOCK, CLOCK_TYPE, JOINT_STATE_TYPE, POSE_TYPE,
                                   TOPICS, TWIST_TYPE)
import numpy as np

#: The encapsulation header of little-endian plain CDR (``CDR_LE``).
CDR_HEADER = b'\x00\x01\x00\x00'
#: Range of a stamp's ``sec`` (int32).
SEC_MIN, SEC_MAX = -2 ** 31, 2 ** 31 - 1
#: Stamps [ns] a builtin_interfaces/Time can hold.
STAMP_MIN, STAMP_MAX = SEC_MIN * NS_PER_S, SEC_MAX * NS_PER_S + NS_PER_S - 1

_STAMP = struct.Struct('<iI')
_F64 = 8

#: A float64 entry of a template: a field name (changing) or a constant.
Entry = Union[str, float]


class _Body:
    """Build a CDR body, remembering where the stamp and the changing float64s go."""

    def __init__(self):
        self.buf = bytearray()
        self.stamp_offset: Optional[int] = None
        self.slots: List[Tuple[str, int]] = []  # (field, offset in the body)

    def _align(self, n: int) -> None:
        self.buf += b'\x00' * (-len(self.buf) % n)

    def uint32(self, value: int) -> None:
        self._align(4)
        self.buf += struct.pack('<I', value)

    def stamp(self) -> None:
        self._align(4)
        self.stamp_offset = len(self.buf)
        self.buf += b'\x00' * _STAMP.size

    def string(self, text: str) -> None:
        data = text.encode('utf-8') + b'\x00'
        self.uint32(len(data))
        self.buf += data

    def strings(self, texts: Sequence[str]) -> None:
        self.uint32(len(texts))
        for text in texts:
            self.string(text)

    def float64s(self, entries: Sequence[Entry]) -> None:
        for entry in entries:
            self._align(_F64)
            if isinstance(entry, str):
                self.slots.append((entry, len(self.buf)))
                self.buf += b'\x00' * _F64
            else:
                self.buf += struct.pack('<d', entry)

    def float64_sequence(self, entries: Sequence[Entry]) -> None:
        self.uint32(len(entries))
        self.float64s(entries)

    def header(self, frame_id: str) -> None:
        self.stamp()
        self.string(frame_id)


class Codec:
    """
    The CDR encoder of one message type with a fixed layout.

    Built by the functions below (:func:`pose_codec` ...); immutable.

    :ivar msg_type: ``pkg/msg/Name``
    :ivar fields: names of the changing float64 values, in argument order: the
        :class:`~corexy_sim.device.DeviceState` fields they come from
    :ivar size: bytes of every message (header included)
    :ivar template: the message with stamp 0 and every changing value 0.0
    """

    def __init__(self, msg_type: str, body: _Body):
        self.msg_type = msg_type
        self.template = CDR_HEADER + bytes(body.buf)
        self.size = len(self.template)
        self.fields: Tuple[str, ...] = tuple(name for name, _ in body.slots)
        head = len(CDR_HEADER)
        #: Whether the message has a stamp (Float64MultiArray has none).
        self.stamped = body.stamp_offset is not None
        self._stamp_offset = head + body.stamp_offset if self.stamped else 0
        offsets = [head + off for _, off in body.slots]
        # Runs of adjacent float64 slots are packed by one struct call each.
        self._runs: List[Tuple[int, struct.Struct, int, int]] = []
        k = 0
        while k < len(offsets):
            j = k + 1
            while j < len(offsets) and offsets[j] == offsets[j - 1] + _F64:
                j += 1
            self._runs.append((offsets[k], struct.Struct(f'<{j - k}d'), k, j))
            k = j
        # The chunk form: a structured view of each (size,) row.
        stamp_names = ['sec', 'nanosec'] if self.stamped else []
        self._dtype = np.dtype({
            'names': stamp_names + [f'f{k}' for k in range(len(offsets))],
            'formats': ['<i4', '<u4'][:len(stamp_names)] + ['<f8'] * len(offsets),
            'offsets': [self._stamp_offset, self._stamp_offset + 4][:len(stamp_names)] + offsets,
            'itemsize': self.size})
        self._template_row = np.frombuffer(self.template, dtype=np.uint8)
        self._get = operator.attrgetter(*self.fields) if self.fields else None

    def __repr__(self) -> str:
        """Return e.g. ``Codec('geometry_msgs/msg/PoseStamped', 88 bytes, ('x', 'y'))``."""
        return f'Codec({self.msg_type!r}, {self.size} bytes, {self.fields!r})'

    def encode(self, stamp: int, *values: float) -> bytes:
        """
        Return one serialized message.

        :param stamp: sim time [ns] (an int, see :func:`corexy_sim.ros.messages.stamp_ns`);
            checked but not written for a type without a stamp (:attr:`stamped`)
        :param values: one float per entry of :attr:`fields` (units of that field)
        :raises InputError: wrong number of values, a stamp that is no int or
            outside int32 seconds
        """
        if len(values) != len(self.fields):
            raise InputError('values', values, f'{self.msg_type} takes {len(self.fields)} '
                             f'values {self.fields}')
        buf = bytearray(self.template)
        sec_nsec = _split_stamp(stamp)
        if self.stamped:
            _STAMP.pack_into(buf, self._stamp_offset, *sec_nsec)
        for offset, packer, a, b in self._runs:
            packer.pack_into(buf, offset, *values[a:b])
        return bytes(buf)

    def encode_chunk(self, stamps: Any, *columns: Any) -> np.ndarray:
        """
        Return n serialized messages as the rows of a uint8 array.

        :param stamps: sim times [ns], int array of shape (n,) (checked, not
            written, for a type without a stamp)
        :param columns: one array of shape (n,) per entry of :attr:`fields`
            (floats; booleans become 1.0 / 0.0)
        :returns: shape (n, :attr:`size`), row k = ``encode(stamps[k], ...)``
        :raises InputError: wrong number or shape of columns, stamps out of range
        """
        stamps = np.asarray(stamps)
        if stamps.ndim != 1 or not (stamps.dtype.kind in 'iu' or stamps.size == 0):
            raise InputError('stamps', stamps, 'must be integers [ns] of shape (n,)')
        if len(columns) != len(self.fields):
            raise InputError('columns', len(columns), f'{self.msg_type} takes '
                             f'{len(self.fields)} columns {self.fields}')
        n = len(stamps)
        stamps = stamps.astype(np.int64)
        if n and (stamps.min() < STAMP_MIN or stamps.max() > STAMP_MAX):
            raise InputError('stamps', stamps, f'must lie in [{STAMP_MIN}, {STAMP_MAX}] ns '
                             '(int32 seconds)')
        rows = np.empty((n, self.size), dtype=np.uint8)
        rows[:] = self._template_row
        view = rows.view(self._dtype).reshape(n)
        if self.stamped:
            sec, nanosec = np.divmod(stamps, NS_PER_S)
            view['sec'] = sec
            view['nanosec'] = nanosec
        for k, col in enumerate(columns):
            col = np.asarray(col)
            if col.shape != (n,):
                raise InputError(self.fields[k], col.shape, f'must have shape ({n},)')
            view[f'f{k}'] = col.astype(np.float64)
        return rows

    def encode_state(self, state: Any) -> bytes:
        """
        Return the message of one state.

        :param state: a :class:`~corexy_sim.device.DeviceState` or a device
            (``t`` [s] and the :attr:`fields`)
        """
        if self._get is None:
            return self.encode(stamp_ns(state.t))
        values = self._get(state)
        if len(self.fields) == 1:
            values = (values,)
        return self.encode(stamp_ns(state.t), *[float(v) for v in values])

    def encode_states(self, columns: Mapping[str, Any],
                      stamps: Optional[np.ndarray] = None) -> np.ndarray:
        """
        Return the messages of a chunk of states.

        :param columns: (n,) arrays named by the :attr:`fields` (and ``t`` [s]
            unless ``stamps`` is given), e.g. a :class:`~corexy_sim.device.DeviceState`
            trajectory's columns
        :param stamps: their stamps [ns], shape (n,) (default :func:`stamps_ns` of ``t``)
        :returns: shape (n, :attr:`size`)
        """
        if stamps is None:
            stamps = stamps_ns(columns['t'])
        return self.encode_chunk(stamps, *[columns[name] for name in self.fields])


def _split_stamp(stamp: int) -> Tuple[int, int]:
    try:
        ns = operator.index(stamp)
    except TypeError:
        raise InputError('stamp', stamp, 'must be an integer [ns]') from None
    if not STAMP_MIN <= ns <= STAMP_MAX:
        raise InputError('stamp', stamp, f'must lie in [{STAMP_MIN}, {STAMP_MAX}] ns '
                         '(int32 seconds)')
    return divmod(ns, NS_PER_S)


def stamps_ns(t: Any) -> np.ndarray:
    """
    Return sim times as whole nanoseconds, as :func:`~corexy_sim.ros.messages.stamp_ns`.

    Rounds half to even, as Python's ``round`` does, so element k equals
    ``stamp_ns(t[k])`` exactly.

    :param t: sim times [s], shape (n,)
    :returns: int64, shape (n,)
    :raises InputError: a time that is not finite or beyond int32 seconds
    """
    t = np.asarray(t, dtype=np.float64)
    ns = np.rint(t * NS_PER_S)
    # The bounds as exact floats (2**31 * 10**9 is one): a float compared with
    # STAMP_MAX would round it up to 2**31 s.
    if ns.size and not (np.isfinite(ns).all() and ns.min() >= float(STAMP_MIN)
                        and ns.max() < float(SEC_MAX + 1) * NS_PER_S):
        raise InputError('t', t, 'sim times must be finite and within int32 seconds')
    return ns.astype(np.int64)


def _check_text(name: str, text: str) -> str:
    if not isinstance(text, str) or '\x00' in text:
        raise ParameterError(name, text, 'must be a string without NUL characters')
    try:
        text.encode('utf-8')
    except UnicodeEncodeError:
        raise ParameterError(name, text, 'must be encodable as UTF-8') from None
    return text


def pose_codec(frame_id: str = 'corexy_base') -> Codec:
    """
    geometry_msgs/PoseStamped of the collar: position (x, y, 0) [m], identity orientation.

    :param frame_id: the header's frame
    """
    body = _Body()
    body.header(_check_text('frame_id', frame_id))
    body.float64s(('x', 'y', 0.0, 0.0, 0.0, 0.0, 1.0))
    return Codec(POSE_TYPE, body)


def twist_codec(frame_id: str = 'corexy_base') -> Codec:
    """
    geometry_msgs/TwistStamped of the collar: linear (dx, dy, 0) [m/s], angular 0.

    :param frame_id: the header's frame
    """
    body = _Body()
    body.header(_check_text('frame_id', frame_id))
    body.float64s(('dx', 'dy', 0.0, 0.0, 0.0, 0.0))
    return Codec(TWIST_TYPE, body)


def joint_states_codec() -> Codec:
    """
    sensor_msgs/JointState of :data:`corexy_sim.ros.joints.JOINT_NAMES`, empty frame id.

    position (theta_1, theta_2 [rad], y, x [m]), velocity (omega_1, omega_2
    [rad/s], dy, dx [m/s]), effort (v1, v2 [V], force_y, force_x [N]).
    """
    body = _Body()
    body.header('')
    body.strings(JOINT_NAMES)
    body.float64_sequence(('theta_1', 'theta_2', 'y', 'x'))
    body.float64_sequence(('omega_1', 'omega_2', 'dy', 'dx'))
    body.float64_sequence(('v1', 'v2', 'force_y', 'force_x'))
    return Codec(JOINT_STATE_TYPE, body)


def _labeled_array_codec(labels: Sequence[str], fields: Sequence[str]) -> Codec:
    # A one-dimension layout labeled with the entries: label, size, stride,
    # data_offset 0 (as corexy_sim.ros.messages._label_array); no stamp.
    body = _Body()
    body.uint32(1)
    body.string(','.join(labels))
    body.uint32(len(labels))
    body.uint32(len(labels))
    body.uint32(0)
    body.float64_sequence(tuple(fields))
    return Codec(ARRAY_TYPE, body)


def motor_currents_codec() -> Codec:
    """std_msgs/Float64MultiArray ``[i1, i2]`` [A], label ``motor_1,motor_2``."""
    return _labeled_array_codec(MOTOR_NAMES, ('i1', 'i2'))


def dead_zone_codec() -> Codec:
    """std_msgs/Float64MultiArray of :data:`corexy_sim.ros.messages.DEAD_ZONE_FIELDS`."""
    return _labeled_array_codec(DEAD_ZONE_FIELDS, DEAD_ZONE_FIELDS)


def clock_codec() -> Codec:
    """rosgraph_msgs/Clock: the sim time, no other field."""
    body = _Body()
    body.stamp()
    return Codec(CLOCK_TYPE, body)


def topic_codecs(frame_id: str = 'corexy_base') -> Dict[str, Codec]:
    """
    Return the codec of every per-step topic, keyed by topic name (``collar/pose`` ...).

    The keys are the per-step topics of :data:`corexy_sim.ros.topics.TOPICS`, in
    its order, ``/clock`` included (:data:`corexy_sim.ros.topics.CLOCK`).

    :param frame_id: frame of the pose and twist (the node's ``frame_id``)
    """
    makers = {'pose': lambda: pose_codec(frame_id), 'twist': lambda: twist_codec(frame_id),
              'joint_states': joint_states_codec, 'motor_currents': motor_currents_codec,
              'dead_zone': dead_zone_codec, CLOCK.attribute: clock_codec}
    return {t.name: makers[t.attribute]() for t in TOPICS if t.per_step}
