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
The CDR encoders against rclpy's ``serialize_message`` (skipped without ROS 2).

The node's own rclpy messages, filled by :class:`corexy_sim.ros.messages.MessageSet`
as the node fills them, serialized by the middleware, must be the codecs' bytes;
and ``deserialize_message`` of the codecs' bytes must give those messages back.
"""

import math

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='needs ROS 2 Jazzy rclpy: source /opt/ros/jazzy/setup.bash (.ci/ros_tests.sh)')

from corexy_sim.ros import codecs  # noqa: E402, I100
from corexy_sim.ros.markers import fill_markers, markers_codec  # noqa: E402
from corexy_sim.ros.messages import MessageSet  # noqa: E402
from corexy_sim.ros.node import rclpy_backend  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosidl_runtime_py.utilities import get_message  # noqa: E402
from test_codecs import FRAMES, hostile_states  # noqa: E402
from test_markers_codec import GEOMETRIES  # noqa: E402


def _same(a, b) -> bool:
    # Messages compare their float fields with ==, so nan never equals nan: compare
    # the re-serialized bytes instead (bit patterns).
    return serialize_message(a) == serialize_message(b)


@pytest.mark.parametrize('frame_id', FRAMES)
def test_rclpy_serializes_the_same_bytes(frame_id):
    messages = MessageSet(rclpy_backend(), frame_id=frame_id)
    objects = dict(messages.per_step())
    objects['/clock'] = messages.clock
    table = codecs.topic_codecs(frame_id)
    checked = 0
    for state in hostile_states(40, seed=11):
        messages.update(state)
        for topic, codec in table.items():
            data = codec.encode_state(state)
            assert serialize_message(objects[topic]) == data, (topic, state)
            back = deserialize_message(data, get_message(codec.msg_type))
            assert _same(back, objects[topic])
            checked += 1
    assert checked == 40 * len(table)
    assert any(math.isnan(s.x) for s in hostile_states(40, seed=11))


@pytest.mark.parametrize('geometry', GEOMETRIES)
@pytest.mark.parametrize('frame_id', FRAMES)
def test_rclpy_serializes_the_markers_the_node_built_to_the_same_bytes(geometry, frame_id):
    # The message the node built before the markers were pre-serialized, by rclpy.
    codec = markers_codec(geometry, frame_id)
    backend = rclpy_backend()
    for state in hostile_states(12, seed=13):
        msg = fill_markers(backend, state, geometry, frame_id)
        data = codec.encode_state(state)
        assert serialize_message(msg) == data
        assert _same(deserialize_message(data, get_message(codec.msg_type)), msg)
