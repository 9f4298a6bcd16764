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
The node's command messages decoded straight from their CDR bytes, without rclpy.

The node takes its commands as serialized messages (rclpy's ``raw=True``
subscriptions hand over the CDR bytes) and decodes only what it needs here, so
that a bad message is rejected in microseconds, without building an rclpy
message first (a flood of bogus commands then costs little).

Two types: sensor_msgs/msg/JointState (:func:`decode_joint_state`; the
JointStateTopicSystem commands) and std_msgs/msg/Float64MultiArray
(:func:`decode_float64_array`; ``motor_voltages``).  The bytes are the ROS 2
serialized form: a 4-byte encapsulation header (``00 01`` little endian, ``00 00``
big endian; options ignored) followed by XCDR1 plain data, each primitive
aligned to its size counted from the end of the header, strings as a uint32
length (with the NUL) then the bytes and the NUL, sequences as a uint32 count
then the elements.  Anything that does not fit (truncated, a length beyond
the buffer, a string without its NUL or not UTF-8, an unknown encapsulation)
raises :class:`CommandDecodeError`, an :class:`~corexy_sim.errors.InputError`
naming the field.
"""

import struct
from typing import NamedTuple, Tuple

from corexy_sim.errors import InputError

#: Encapsulation identifiers (first two bytes) -> struct byte order.
_BYTE_ORDER = {b'\x00\x01': '<', b'\x00\x00': '>'}
#: The encapsulation header's size [bytes]; alignment counts from its end.
_HEADER = 4
#: Fixed-size readers per byte order: uint32, (int32 sec, uint32 nanosec).
_U32 = {order: struct.Struct(order + 'I') for order in '<>'}
_STAMP = {order: struct.Struct(order + 'iI') for order in '<>'}
#: Most entries a command sequence may hold: far more than any real command (two
#: motors), few enough that a forged count cannot make the node allocate much.
MAX_ENTRIES = 1024


class CommandDecodeError(InputError):
    """The bytes are not a well-formed serialized message of the expected type."""


class JointStateCommand(NamedTuple):
    """
    The fields of a sensor_msgs/JointState command the node reads.

    The attributes match the message's, so :func:`corexy_sim.ros.joints.joint_command_voltages`
    takes it as it takes a message.

    :param stamp_ns: ``header.stamp`` as nanoseconds [ns]
    :param name: joint names, shape (n,)
    :param position: shape (p,) [rad or m]
    :param velocity: shape (q,) [rad/s or m/s]
    :param effort: shape (e,); for the motors the voltage [V]
    """

    stamp_ns: int
    name: Tuple[str, ...]
    position: Tuple[float, ...]
    velocity: Tuple[float, ...]
    effort: Tuple[float, ...]


class _Reader:
    """A cursor over CDR bytes: aligned primitives, strings and float64 sequences."""

    __slots__ = ('data', 'pos', 'order', 'u32', 'type_name')

    def __init__(self, data: bytes, type_name: str):
        self.type_name = type_name
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise CommandDecodeError(type_name, type(data).__name__,
                                     'must be the serialized message (bytes)')
        self.data = bytes(data)
        if len(self.data) < _HEADER:
            self.fail('encapsulation', f'{len(self.data)} bytes, fewer than the 4-byte header')
        self.order = _BYTE_ORDER.get(self.data[:2])
        if self.order is None:
            self.fail('encapsulation', f'unknown encapsulation {self.data[:2].hex()} '
                      '(expected CDR: 0001 little endian or 0000 big endian)')
        self.u32 = _U32[self.order]
        self.pos = _HEADER

    def fail(self, field: str, rule: str) -> None:
        raise CommandDecodeError(f'{self.type_name}.{field}', f'{len(self.data)} bytes', rule)

    def _align(self, size: int) -> None:
        # Alignment counts from the end of the encapsulation header.
        self.pos += -(self.pos - _HEADER) % size

    def _need(self, field: str, size: int) -> None:
        if self.pos + size > len(self.data):
            self.fail(field, f'truncated: needs {size} bytes at offset {self.pos}')

    def uint32(self, field: str) -> int:
        self._align(4)
        self._need(field, 4)
        (value,) = self.u32.unpack_from(self.data, self.pos)
        self.pos += 4
        return value

    def stamp(self, field: str) -> int:
        self._align(4)
        self._need(field, 8)
        sec, nanosec = _STAMP[self.order].unpack_from(self.data, self.pos)
        self.pos += 8
        return sec * 1_000_000_000 + nanosec

    def count(self, field: str, element_size: int) -> int:
        n = self.uint32(field)
        if n > MAX_ENTRIES:
            self.fail(field, f'{n} entries, more than {MAX_ENTRIES}')
        # Every element takes at least element_size bytes: a count beyond what is
        # left is a forged length, refused before anything is allocated.
        if n * element_size > len(self.data) - self.pos:
            self.fail(field, f'{n} entries do not fit in the {len(self.data) - self.pos} '
                      'bytes left')
        return n

    def string(self, field: str) -> str:
        n = self.uint32(field)
        if n == 0:
            self.fail(field, 'string length 0 (a CDR string holds at least its NUL)')
        self._need(field, n)
        end = self.pos + n - 1
        if self.data[end] != 0:
            self.fail(field, 'string without its terminating NUL')
        raw = self.data[self.pos:end]
        self.pos += n
        try:
            return raw.decode('utf-8')
        except UnicodeDecodeError:
            self.fail(field, 'string is not UTF-8')

    def float64s(self, field: str) -> Tuple[float, ...]:
        n = self.count(field, 8)
        if n == 0:
            return ()
        self._align(8)
        self._need(field, 8 * n)
        values = struct.unpack_from(f'{self.order}{n}d', self.data, self.pos)
        self.pos += 8 * n
        return values


def decode_joint_state(data: bytes) -> JointStateCommand:
    """
    Decode a serialized sensor_msgs/msg/JointState.

    :param data: the CDR bytes, encapsulation header included
    :returns: the stamp and the name, position, velocity and effort arrays
    :raises CommandDecodeError: if the bytes are not a well-formed JointState
    """
    r = _Reader(data, 'JointState')
    stamp = r.stamp('header.stamp')
    r.string('header.frame_id')
    n = r.count('name', 5)  # a string is at least its length and its NUL
    names = tuple(r.string('name') for _ in range(n))
    position = r.float64s('position')
    velocity = r.float64s('velocity')
    effort = r.float64s('effort')
    return JointStateCommand(stamp, names, position, velocity, effort)


def decode_float64_array(data: bytes) -> Tuple[float, ...]:
    """
    Decode a serialized std_msgs/msg/Float64MultiArray; return its ``data``.

    The layout (dimensions, data_offset) is checked for form and skipped: the
    command is ``data = [v1, v2]`` [V] whatever the layout says (the
    forward_command_controller convention).

    :param data: the CDR bytes, encapsulation header included
    :returns: ``data``, shape (n,)
    :raises CommandDecodeError: if the bytes are not a well-formed Float64MultiArray
    """
    r = _Reader(data, 'Float64MultiArray')
    dims = r.count('layout.dim', 13)  # label (4 + NUL) + size + stride
    for _ in range(dims):
        r.string('layout.dim.label')
        r.uint32('layout.dim.size')
        r.uint32('layout.dim.stride')
    r.uint32('layout.data_offset')
    return r.float64s('data')
