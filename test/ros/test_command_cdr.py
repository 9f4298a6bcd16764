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
The rclpy-free command decoders against rosbags' CDR serializer (Jazzy typestore).

rosbags writes the bytes independently of the decoder (its own code generator
from the .msg definitions), in both byte orders; every field the node reads
must come back as written, and every damaged buffer must be refused with a
:class:`CommandDecodeError`, never another exception.
"""

import math
import struct

from corexy_sim.errors import InputError
from corexy_sim.ros.command_cdr import (CommandDecodeError, decode_float64_array,
                                        decode_joint_state, MAX_ENTRIES)
from corexy_sim.ros.joints import MOTOR_JOINTS
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from stepper_helpers import make_stepper

rosbags = pytest.importorskip('rosbags.typesys', reason='rosbags (pip install .[test])')
STORE = rosbags.get_typestore(rosbags.Stores.ROS2_JAZZY)
T = STORE.types
JS = 'sensor_msgs/msg/JointState'
FMA = 'std_msgs/msg/Float64MultiArray'

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
names = st.lists(st.text(max_size=12), max_size=6)
arrays = st.lists(floats, max_size=6)


def joint_state_bytes(name, position=(), velocity=(), effort=(), sec=0, nanosec=0,
                      frame_id='', little_endian=True) -> bytes:
    header = T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec), frame_id=frame_id)
    msg = T[JS](header=header, name=list(name), position=np.array(position, dtype=np.float64),
                velocity=np.array(velocity, dtype=np.float64),
                effort=np.array(effort, dtype=np.float64))
    return bytes(STORE.serialize_cdr(msg, JS, little_endian=little_endian))


def array_bytes(data, labels=(), little_endian=True) -> bytes:
    dims = [T['std_msgs/msg/MultiArrayDimension'](label=lab, size=k, stride=2 * k)
            for k, lab in enumerate(labels)]
    msg = T[FMA](layout=T['std_msgs/msg/MultiArrayLayout'](dim=dims, data_offset=3),
                 data=np.array(data, dtype=np.float64))
    return bytes(STORE.serialize_cdr(msg, FMA, little_endian=little_endian))


def same_floats(a, b) -> bool:
    # Bit for bit: NaN payloads and -0.0 included.
    return len(a) == len(b) and all(struct.pack('<d', x) == struct.pack('<d', y)
                                    for x, y in zip(a, b))


@settings(max_examples=150, deadline=None)
@given(name=names, position=arrays, velocity=arrays, effort=arrays,
       sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 999_999_999),
       frame_id=st.text(max_size=10), little_endian=st.booleans())
def test_joint_state_fields_come_back_as_rosbags_wrote_them(
        name, position, velocity, effort, sec, nanosec, frame_id, little_endian):
    got = decode_joint_state(joint_state_bytes(name, position, velocity, effort, sec, nanosec,
                                               frame_id, little_endian))
    assert got.stamp_ns == sec * 1_000_000_000 + nanosec
    assert got.name == tuple(name)
    assert same_floats(got.position, position) and same_floats(got.velocity, velocity)
    assert same_floats(got.effort, effort)


@settings(max_examples=150, deadline=None)
@given(data=arrays, labels=st.lists(st.text(max_size=8), max_size=3),
       little_endian=st.booleans())
def test_float64_array_data_comes_back_as_rosbags_wrote_it(data, labels, little_endian):
    assert same_floats(decode_float64_array(array_bytes(data, labels, little_endian)), data)


@pytest.mark.parametrize('raw, decode', [
    (joint_state_bytes(MOTOR_JOINTS, effort=[1.0, 2.0], frame_id='base'), decode_joint_state),
    (array_bytes([1.0, 2.0], ['motor_1,motor_2']), decode_float64_array),
])
def test_every_truncation_is_refused_with_a_decode_error(raw, decode):
    # The full message decodes; cutting it anywhere before its last field ends
    # must raise the decoder's own error (an InputError), nothing else.
    decode(raw)
    for n in range(len(raw) - 1):
        if n >= len(raw.rstrip(b'\x00')):
            break  # only CDR padding is left beyond here
        with pytest.raises(CommandDecodeError):
            decode(raw[:n])


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=80))
def test_arbitrary_bytes_decode_or_raise_the_decode_error(raw):
    for decode in (decode_joint_state, decode_float64_array):
        try:
            decode(raw)
        except CommandDecodeError as error:
            assert isinstance(error, InputError) and error.rule


def test_forged_counts_and_strings_are_refused_with_the_field_named():
    raw = bytearray(joint_state_bytes(['motor_1'], effort=[1.0]))
    # header: 4 encapsulation + 8 stamp + 4 length + 1 NUL (+3 pad) -> name count at 20.
    struct.pack_into('<I', raw, 20, MAX_ENTRIES + 1)
    with pytest.raises(CommandDecodeError, match='JointState.name'):
        decode_joint_state(bytes(raw))
    struct.pack_into('<I', raw, 20, 1000)
    with pytest.raises(CommandDecodeError, match='do not fit'):
        decode_joint_state(bytes(raw))
    bad_utf8 = joint_state_bytes(['motor_1'], effort=[1.0]).replace(b'motor_1', b'motor\xff1')
    with pytest.raises(CommandDecodeError, match='UTF-8'):
        decode_joint_state(bad_utf8)
    no_nul = bytearray(joint_state_bytes(['motor_1'], effort=[1.0]))
    no_nul[no_nul.index(b'motor_1') + 7] = ord('x')
    with pytest.raises(CommandDecodeError, match='NUL'):
        decode_joint_state(bytes(no_nul))
    with pytest.raises(CommandDecodeError, match='encapsulation'):
        decode_float64_array(b'\x00\x07\x00\x00' + array_bytes([1.0, 2.0])[4:])
    with pytest.raises(CommandDecodeError, match='bytes'):
        decode_float64_array([1.0, 2.0])


class Clock:
    """A steady clock [s] the test moves."""

    def __init__(self):
        self.t = 10.0

    def __call__(self):
        return self.t


class Device:
    """The least a stepper needs of a device: sim time [s] and a step."""

    t = 0.0

    def step(self, v1, v2):
        self.t += 0.001


def test_the_stepper_takes_serialized_commands_through_the_same_rules():
    clock = Clock()
    s = make_stepper(Device(), 0.001, clock=clock, command_timeout=0.05)
    assert s.guard.joint_command_cdr(joint_state_bytes(['motor_2', 'motor_1'],
                                                       effort=[-2.0, 3.0])) is None
    assert s.guard.voltages == (3.0, -2.0)
    assert s.guard.command_cdr(array_bytes([1.5, 0.5])) is None
    assert s.guard.voltages == (1.5, 0.5)
    # Damaged bytes, a bad JointState and a NaN array are rejected and counted;
    # the last good command stays.
    truncated = joint_state_bytes(['motor_1'], effort=[1.0])[:20]
    assert 'truncated' in s.guard.joint_command_cdr(truncated)
    assert 'names a joint' in s.guard.joint_command_cdr(joint_state_bytes(['bogus'], effort=[1.0]))
    assert 'finite' in s.guard.command_cdr(array_bytes([math.nan, 0.0]))
    assert s.guard.rejected_commands == 3 and s.guard.accepted_commands == 2
    assert s.guard.voltages == (1.5, 0.5)
