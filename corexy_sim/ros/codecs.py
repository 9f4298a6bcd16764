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
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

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


class CdrBody:
    """
    Build a CDR body, remembering where the stamps and the changing float64s go.

    The builder of every :class:`Codec` (the per-step topics here, the RViz
    markers in :mod:`corexy_sim.ros.markers`).  Offsets count from the first
    byte after the encapsulation header, as CDR's alignment does.
    """

    def __init__(self):
        self.buf = bytearray()
        self.stamp_offsets: List[int] = []
        self.slots: List[Tuple[str, int]] = []  # (field, offset in the body)

    def _align(self, n: int) -> None:
        self.buf += b'\x00' * (-len(self.buf) % n)

    def uint32(self, value: int) -> None:
        """Append a constant uint32."""
        self._align(4)
        self.buf += struct.pack('<I', value)

    def int32(self, value: int) -> None:
        """Append a constant int32."""
        self._align(4)
        self.buf += struct.pack('<i', value)

    def boolean(self, value: bool) -> None:
        """Append a constant bool (one byte)."""
        self.buf += b'\x01' if value else b'\x00'

    def float32s(self, values: Sequence[float]) -> None:
        """Append constant float32s."""
        for value in values:
            self._align(4)
            self.buf += struct.pack('<f', value)

    def stamp(self) -> None:
        """Append a builtin_interfaces/Time slot: the codec's stamp."""
        self._align(4)
        self.stamp_offsets.append(len(self.buf))
        self.buf += b'\x00' * _STAMP.size

    def time(self, sec: int = 0, nanosec: int = 0) -> None:
        """Append a constant builtin_interfaces/Time or Duration."""
        self._align(4)
        self.buf += _STAMP.pack(sec, nanosec)

    def string(self, text: str) -> None:
        """Append a constant string."""
        data = text.encode('utf-8') + b'\x00'
        self.uint32(len(data))
        self.buf += data

    def strings(self, texts: Sequence[str]) -> None:
        """Append a constant string sequence."""
        self.uint32(len(texts))
        for text in texts:
            self.string(text)

    def float64s(self, entries: Sequence[Entry]) -> None:
        """Append float64s: a field name is a changing slot, a number a constant."""
        for entry in entries:
            self._align(_F64)
            if isinstance(entry, str):
                self.slots.append((entry, len(self.buf)))
                self.buf += b'\x00' * _F64
            else:
                self.buf += struct.pack('<d', entry)

    def float64_sequence(self, entries: Sequence[Entry]) -> None:
        """Append a float64 sequence of fixed length (see :meth:`float64s`)."""
        self.uint32(len(entries))
        self.float64s(entries)

    def header(self, frame_id: str) -> None:
        """Append a std_msgs/Header: the stamp slot and a constant frame id."""
        self.stamp()
        self.string(frame_id)


class Codec:
    """
    The CDR encoder of one message type with a fixed layout.

    Built by the functions below (:func:`pose_codec` ...) or from a
    :class:`CdrBody`; immutable.  One message is one call of a precompiled
    :class:`struct.Struct` of the whole message, the constant runs of the
    template passed as ``s`` fields, so that a message costs one allocation
    (the publishing node's hot path: six messages every step).

    :param msg_type: ``pkg/msg/Name``
    :param body: the built body; every stamp slot gets the same stamp
    :ivar msg_type: ``pkg/msg/Name``
    :ivar fields: names of the changing float64 values, in argument order: the
        :class:`~corexy_sim.device.DeviceState` fields they come from (a field may
        appear more than once)
    :ivar size: bytes of every message (header included)
    :ivar template: the message with stamp 0 and every changing value 0.0
    """

    def __init__(self, msg_type: str, body: CdrBody):
        self.msg_type = msg_type
        self.template = CDR_HEADER + bytes(body.buf)
        self.size = len(self.template)
        self.fields: Tuple[str, ...] = tuple(name for name, _ in body.slots)
        head = len(CDR_HEADER)
        #: Whether the message has a stamp (Float64MultiArray has none).
        self.stamped = bool(body.stamp_offsets)
        stamp_offsets = [head + off for off in body.stamp_offsets]
        offsets = [head + off for _, off in body.slots]
        self._encode, self._encode_state = self._compile(stamp_offsets, offsets)
        # The chunk form: a structured view of each (size,) row.
        names: List[str] = []
        formats: List[str] = []
        places: List[int] = []
        for k, off in enumerate(stamp_offsets):
            names += [f'sec{k}', f'nanosec{k}']
            formats += ['<i4', '<u4']
            places += [off, off + 4]
        self._dtype = np.dtype({
            'names': names + [f'f{k}' for k in range(len(offsets))],
            'formats': formats + ['<f8'] * len(offsets),
            'offsets': places + offsets, 'itemsize': self.size})
        self._template_row = np.frombuffer(self.template, dtype=np.uint8)
        self._get = operator.attrgetter(*self.fields) if self.fields else None

    def _compile(self, stamp_offsets: List[int], offsets: List[int]
                 ) -> Tuple[Callable[..., bytes], Callable[[Any], bytes]]:
        # The message as one struct format: constant runs of the template ('Ns'),
        # the stamps ('iI') and the float64 slots ('d'), in byte order; then the
        # two encoders as functions generated for this layout (as dataclasses and
        # namedtuple do), so that a message is one pack call with no loop.
        items = sorted([(off, 'stamp', -1) for off in stamp_offsets]
                       + [(off, 'value', k) for k, off in enumerate(offsets)])
        fmt, args, consts = ['<'], [], {}
        at = 0
        for off, kind, k in items + [(self.size, 'end', -1)]:
            if off > at:
                name = f'c{len(consts)}'
                consts[name] = self.template[at:off]
                fmt.append(f'{off - at}s')
                args.append(name)
            if kind == 'stamp':
                fmt.append('iI')
                args += ['sec', 'nsec']
                at = off + _STAMP.size
            elif kind == 'value':
                fmt.append('d')
                args.append(f'v{k}')
                at = off + _F64
        unique = list(dict.fromkeys(self.fields))
        reads = [f'    v{k} = state.{name}' for k, name in enumerate(self.fields)
                 if unique.index(name) == k]
        reads += [f'    v{k} = v{self.fields.index(name)}'
                  for k, name in enumerate(self.fields) if self.fields.index(name) != k]
        count = len(self.fields)
        pack = f"    return _pack({', '.join(args)})"
        source = '\n'.join([
            'def encode(stamp, *values):',
            f'    if len(values) != {count}:',
            '        _wrong_count(values)',
            '    sec, nsec = _split_stamp(stamp)',
            *[f'    v{k} = values[{k}]' for k in range(count)],
            pack,
            '',
            'def encode_state(state):',
            '    ns = _round(state.t * _NS_PER_S)',
            # Without a stamp field, struct does not range-check the stamp: here.
            *([] if stamp_offsets else ['    if not _STAMP_MIN <= ns <= _STAMP_MAX:',
                                        '        return _encode_checked(state)']),
            '    sec, nsec = _divmod(ns, _NS_PER_S)',
            *reads,
            '    try:',
            '    ' + pack,
            # A stamp beyond int32 seconds, a value that is no number: the checked
            # path says which.
            '    except _error:',
            '        return _encode_checked(state)',
            ''])
        namespace: Dict[str, Any] = dict(
            consts, _pack=struct.Struct(''.join(fmt)).pack, _split_stamp=_split_stamp,
            _divmod=divmod, _round=round, _NS_PER_S=NS_PER_S, _error=struct.error,
            _STAMP_MIN=STAMP_MIN, _STAMP_MAX=STAMP_MAX,
            _wrong_count=self._wrong_count, _encode_checked=self._encode_checked)
        exec(compile(source, f'<codec {self.msg_type}>', 'exec'), namespace)  # noqa: S102
        return namespace['encode'], namespace['encode_state']

    def _wrong_count(self, values: Sequence[float]) -> None:
        raise InputError('values', values, f'{self.msg_type} takes {len(self.fields)} '
                         f'values {self.fields}')

    def _encode_checked(self, state: Any) -> bytes:
        if self._get is None:
            return self.encode(stamp_ns(state.t))
        values = self._get(state)
        if len(self.fields) == 1:
            values = (values,)
        return self.encode(stamp_ns(state.t), *[float(v) for v in values])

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
        return self._encode(stamp, *values)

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
            for name in self._dtype.names:
                if name.startswith('sec'):
                    view[name] = sec
                elif name.startswith('nanosec'):
                    view[name] = nanosec
        for k, col in enumerate(columns):
            col = np.asarray(col)
            if col.shape != (n,):
                raise InputError(self.fields[k], col.shape, f'must have shape ({n},)')
            view[f'f{k}'] = col.astype(np.float64)
        return rows

    @property
    def row_dtype(self) -> np.dtype:
        """
        Return the structured dtype of one message (itemsize :attr:`size`), its changing slots.

        Fields ``sec0``, ``nanosec0``, ... (int32, uint32: each stamp slot) and
        ``f0``, ``f1``, ... (float64: the :attr:`fields`, in order) at their byte
        offsets; :meth:`encode_chunk` writes them over rows of :attr:`template`.
        For writing messages into a larger record in place.
        """
        return self._dtype

    def encode_state(self, state: Any) -> bytes:
        """
        Return the message of one state.

        :param state: a :class:`~corexy_sim.device.DeviceState` or a device
            (``t`` [s] and the :attr:`fields`)
        :raises InputError: a sim time beyond int32 seconds
        """
        return self._encode_state(state)

    @property
    def encode_state_fast(self) -> Callable[[Any], bytes]:
        """Return the function :meth:`encode_state` calls (one call less per message)."""
        return self._encode_state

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


def check_text(name: str, text: str) -> str:
    """
    Return ``text`` if a CDR string can hold it.

    :param name: the parameter's name, for the error
    :param text: the string
    :raises ParameterError: not a str, a NUL in it, or not encodable as UTF-8
    """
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
    body = CdrBody()
    body.header(check_text('frame_id', frame_id))
    body.float64s(('x', 'y', 0.0, 0.0, 0.0, 0.0, 1.0))
    return Codec(POSE_TYPE, body)


def twist_codec(frame_id: str = 'corexy_base') -> Codec:
    """
    geometry_msgs/TwistStamped of the collar: linear (dx, dy, 0) [m/s], angular 0.

    :param frame_id: the header's frame
    """
    body = CdrBody()
    body.header(check_text('frame_id', frame_id))
    body.float64s(('dx', 'dy', 0.0, 0.0, 0.0, 0.0))
    return Codec(TWIST_TYPE, body)


def joint_states_codec() -> Codec:
    """
    sensor_msgs/JointState of :data:`corexy_sim.ros.joints.JOINT_NAMES`, empty frame id.

    position (theta_1, theta_2 [rad], y, x [m]), velocity (omega_1, omega_2
    [rad/s], dy, dx [m/s]), effort (v1, v2 [V], force_y, force_x [N]).
    """
    body = CdrBody()
    body.header('')
    body.strings(JOINT_NAMES)
    body.float64_sequence(('theta_1', 'theta_2', 'y', 'x'))
    body.float64_sequence(('omega_1', 'omega_2', 'dy', 'dx'))
    body.float64_sequence(('v1', 'v2', 'force_y', 'force_x'))
    return Codec(JOINT_STATE_TYPE, body)


def _labeled_array_codec(labels: Sequence[str], fields: Sequence[str]) -> Codec:
    # A one-dimension layout labeled with the entries: label, size, stride,
    # data_offset 0 (as corexy_sim.ros.messages._label_array); no stamp.
    body = CdrBody()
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
    body = CdrBody()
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
