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
The CDR encoders against rosbags' Jazzy typestore, field by field and byte for byte.

Independent references: rosbags' deserializer (every field of the decoded
message against the state it came from, compared as float64 bit patterns so
that nan and -0.0 count), and rosbags' serializer of the message objects
:class:`corexy_sim.ros.messages.MessageSet` fills (the same bytes).
"""

import dataclasses
import math
import struct
import types

from corexy_sim.device import CoreXYDevice, DeviceState
from corexy_sim.errors import InputError, ParameterError
from corexy_sim.ros import codecs
from corexy_sim.ros.joints import JOINT_NAMES
from corexy_sim.ros.messages import DEAD_ZONE_FIELDS, MessageSet, rosbags_backend, stamp_ns
from corexy_sim.ros.topics import TOPICS
import numpy as np
import pytest

typesys = pytest.importorskip('rosbags.typesys', reason='rosbags (pip install .[test])')
STORE = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)

#: Float64 values that a careless encoder would change: signed zero, nan with a
#: sign and a payload, infinities, the extremes and subnormals.
NAN_PAYLOAD = struct.unpack('<d', b'\x01\x00\x00\x00\x00\x00\xf8\x7f')[0]
HOSTILE = [0.0, -0.0, math.nan, -math.nan, NAN_PAYLOAD,
           math.inf, -math.inf, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
           -1.7976931348623157e308, 1e-300, 0.1, -3.0, 2.0 ** 60]
#: Times [s]: zero, sub-nanosecond, halves of a nanosecond (round half to even),
#: negative, the largest int32 second.
TIMES = [0.0, 1e-3, 0.0005, 2.5e-9, 3.5e-9, 1.0 - 1e-10, 123.456789, -0.25, -1e-9,
         2147483647.999999]
FIELDS = [f.name for f in dataclasses.fields(DeviceState)]
BOOLS = {f.name for f in dataclasses.fields(DeviceState) if f.type in (bool, 'bool')}


def bits(value: float) -> bytes:
    """Return the float64 bit pattern (nan payloads and -0.0 kept)."""
    return struct.pack('<d', value)


def hostile_states(count: int, seed: int = 1):
    """States with hostile and random values in every float field."""
    rng = np.random.default_rng(seed)
    states = []
    for k in range(count):
        values = {}
        for j, name in enumerate(FIELDS):
            if name in BOOLS:
                values[name] = bool(rng.integers(2))
            elif name == 'step_count':
                values[name] = k
            elif name == 't':
                values[name] = TIMES[k % len(TIMES)]
            elif (k + j) % 3:
                values[name] = HOSTILE[(k * 7 + j) % len(HOSTILE)]
            else:
                values[name] = float(rng.normal() * 10.0 ** rng.integers(-300, 300))
        states.append(types.SimpleNamespace(**values))
    return states


def expected_fields(topic: str, msg, state, frame_id: str):
    """Pairs (decoded value, expected value) of every field of a decoded message."""
    ns = stamp_ns(state.t)
    sec, nsec = divmod(ns, 10 ** 9)
    if topic == '/clock':
        return [(msg.clock.sec, sec), (msg.clock.nanosec, nsec)]
    out = []
    if topic in ('collar/pose', 'collar/twist', 'joint_states'):
        out += [(msg.header.stamp.sec, sec), (msg.header.stamp.nanosec, nsec),
                (msg.header.frame_id, frame_id if topic != 'joint_states' else '')]
    f = lambda v: bits(float(v))  # noqa: E731
    if topic == 'collar/pose':
        p, o = msg.pose.position, msg.pose.orientation
        out += [(f(p.x), f(state.x)), (f(p.y), f(state.y)), (f(p.z), f(0.0)),
                (f(o.x), f(0.0)), (f(o.y), f(0.0)), (f(o.z), f(0.0)), (f(o.w), f(1.0))]
    elif topic == 'collar/twist':
        lin, ang = msg.twist.linear, msg.twist.angular
        out += [(f(lin.x), f(state.dx)), (f(lin.y), f(state.dy)), (f(lin.z), f(0.0)),
                (f(ang.x), f(0.0)), (f(ang.y), f(0.0)), (f(ang.z), f(0.0))]
    elif topic == 'joint_states':
        out.append((list(msg.name), list(JOINT_NAMES)))
        want = {'position': ('theta_1', 'theta_2', 'y', 'x'),
                'velocity': ('omega_1', 'omega_2', 'dy', 'dx'),
                'effort': ('v1', 'v2', 'force_y', 'force_x')}
        for array, names in want.items():
            got = getattr(msg, array)
            out.append((len(got), len(names)))
            out += [(f(g), f(getattr(state, n))) for g, n in zip(got, names)]
    else:
        labels = ('motor_1', 'motor_2') if topic == 'motor_currents' else DEAD_ZONE_FIELDS
        names = ('i1', 'i2') if topic == 'motor_currents' else DEAD_ZONE_FIELDS
        dim = msg.layout.dim
        out += [(len(dim), 1), (dim[0].label, ','.join(labels)), (dim[0].size, len(labels)),
                (dim[0].stride, len(labels)), (msg.layout.data_offset, 0),
                (len(msg.data), len(names))]
        out += [(f(g), f(getattr(state, n))) for g, n in zip(msg.data, names)]
    return out


FRAMES = ['corexy_base', '', 'm1/base_link', 'b\u00e4se_\u6846']


@pytest.mark.parametrize('frame_id', FRAMES)
def test_every_topic_decodes_to_its_state_and_matches_rosbags_bytes(frame_id):
    table = codecs.topic_codecs(frame_id)
    assert list(table) == [t.name for t in TOPICS if t.per_step]
    messages = MessageSet(rosbags_backend(STORE), frame_id=frame_id)
    objects = dict(messages.per_step())
    objects['/clock'] = messages.clock
    for state in hostile_states(40):
        messages.update(state)
        for topic, codec in table.items():
            data = codec.encode_state(state)
            assert len(data) == codec.size
            assert data == bytes(STORE.serialize_cdr(objects[topic], codec.msg_type)), topic
            msg = STORE.deserialize_cdr(data, codec.msg_type)
            for got, want in expected_fields(topic, msg, state, frame_id):
                assert got == want, (topic, state)


def test_chunk_rows_are_the_one_message_bytes():
    states = hostile_states(64, seed=7)
    cols = {name: np.array([getattr(s, name) for s in states]) for name in FIELDS}
    for topic, codec in codecs.topic_codecs('base_link').items():
        rows = codec.encode_states(cols)
        assert rows.shape == (len(states), codec.size) and rows.dtype == np.uint8
        for row, state in zip(rows, states):
            assert row.tobytes() == codec.encode_state(state), topic
        assert codec.encode_states({k: v[:0] for k, v in cols.items()}).shape == (0, codec.size)


def test_stamps_round_as_stamp_ns():
    rng = np.random.default_rng(3)
    t = np.concatenate([np.array(TIMES), rng.uniform(-1e3, 1e6, 2000),
                        np.arange(20000) * 1e-3, (np.arange(40) + 0.5) * 1e-9])
    assert codecs.stamps_ns(t).tolist() == [stamp_ns(v) for v in t.tolist()]
    for bad in (math.nan, math.inf, 2.0 ** 31, -2.0 ** 31 - 1):
        with pytest.raises(InputError):
            codecs.stamps_ns(np.array([0.0, bad]))


def test_a_real_device_trajectory_decodes():
    device = CoreXYDevice()
    table = codecs.topic_codecs()
    for k in range(300):
        device.step(3.0 * math.sin(k / 30.0), 2.0)
        state = device.snapshot()
        for topic, codec in table.items():
            msg = STORE.deserialize_cdr(codec.encode_state(device), codec.msg_type)
            for got, want in expected_fields(topic, msg, state, 'corexy_base'):
                assert got == want


def test_bad_arguments_are_rejected():
    pose = codecs.pose_codec()
    with pytest.raises(InputError):
        pose.encode(0, 1.0)
    with pytest.raises(InputError):
        pose.encode(0.5, 1.0, 2.0)
    with pytest.raises(InputError):
        pose.encode(codecs.STAMP_MAX + 1, 1.0, 2.0)
    with pytest.raises(InputError):
        pose.encode_chunk(np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(InputError):
        pose.encode_chunk(np.zeros(3, dtype=int), np.zeros(3), np.zeros(2))
    with pytest.raises(InputError):
        pose.encode_chunk(np.array([codecs.STAMP_MIN - 1]), np.zeros(1), np.zeros(1))
    for bad in ('a\x00b', '\ud800', 3):
        with pytest.raises(ParameterError):
            codecs.pose_codec(bad)
    top = struct.pack('<iI', 2 ** 31 - 1, 999999999)
    assert pose.encode(codecs.STAMP_MAX, 1.0, 2.0)[4:12] == top


def test_a_time_beyond_int32_seconds_is_refused_by_every_codec():
    # The compiled encoders leave the range check to struct (stamped types) or
    # make it themselves (Float64MultiArray has no stamp): the same InputError.
    for topic, codec in codecs.topic_codecs().items():
        for t in (2.0 ** 31, -2.0 ** 31 - 1.0):
            state = hostile_states(1)[0]
            state.t = t
            with pytest.raises(InputError, match='int32 seconds'):
                codec.encode_state(state)
        state.t = 1.5
        assert codec.encode_state(state) == codec.encode(
            stamp_ns(1.5), *[float(getattr(state, n)) for n in codec.fields]), topic
