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
A bag written offline (``run_to_folder(bag=True)``) read by ROS 2 itself.

rosbag2_py opens it (MCAP, the shipped Jazzy definitions in its schemas) and rclpy
deserializes every message with the installed Jazzy message packages; the values
equal what rosbags' own Jazzy store reads from the same bytes.
"""

import math

from corexy_sim.offline import run_to_folder, scenario
from corexy_sim.ros.topics import full_name, PUBLISHED
import pytest

_WHY = 'needs ROS 2 Jazzy (rclpy, rosbag2_py): source /opt/ros/jazzy/setup.bash (.ci/ros_tests.sh)'
rclpy = pytest.importorskip('rclpy', reason=_WHY)
rosbag2_py = pytest.importorskip('rosbag2_py', reason=_WHY)
typesys = pytest.importorskip('rosbags.typesys', reason='rosbags writes the bag')

from rclpy.serialization import deserialize_message  # noqa: E402, I100 (after the skip)
from rosidl_runtime_py.utilities import get_message  # noqa: E402


def test_rosbag2_and_rclpy_read_every_message_of_an_offline_bag(tmp_path):
    scen = scenario.from_dict({'duration': 1.1, 'input': {
        'circle': {'amplitude': 3.0, 'frequency': 0.5, 'phase': 0.0}}})
    run_to_folder.run_to_folder(scen, str(tmp_path / 'out'), bag=True)
    store = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
    reader = rosbag2_py.SequentialReader()
    reader.open(rosbag2_py.StorageOptions(uri=str(tmp_path / 'out' / 'bag'), storage_id='mcap'),
                rosbag2_py.ConverterOptions('cdr', 'cdr'))
    types = {t.name: t.type for t in reader.get_all_topics_and_types()}
    assert types == {full_name(t.name, ''): t.msg_type for t in PUBLISHED}
    counts = {}
    while reader.has_next():
        topic, data, stamp_ns = reader.read_next()
        msg = deserialize_message(data, get_message(types[topic]))
        ref = store.deserialize_cdr(data, types[topic])
        counts[topic] = counts.get(topic, 0) + 1
        if types[topic] == 'geometry_msgs/msg/PoseStamped':
            assert (msg.pose.position.x, msg.pose.position.y) == (ref.pose.position.x,
                                                                  ref.pose.position.y)
            assert math.isfinite(msg.pose.position.x)
            stamp = msg.header.stamp
            assert stamp.sec * 10 ** 9 + stamp.nanosec == stamp_ns
        elif types[topic] == 'rosgraph_msgs/msg/Clock':
            assert (msg.clock.sec, msg.clock.nanosec) == (ref.clock.sec, ref.clock.nanosec)
        elif types[topic] == 'diagnostic_msgs/msg/DiagnosticArray':
            assert [s.name for s in msg.status] == [s.name for s in ref.status]
            assert [(v.key, v.value) for v in msg.status[0].values] == [
                (v.key, v.value) for v in ref.status[0].values]
        elif types[topic] == 'visualization_msgs/msg/MarkerArray':
            assert [m.ns for m in msg.markers] == [m.ns for m in ref.markers]
    per_step = [topic for topic, count in counts.items() if count == 1100]
    assert len(per_step) == 6 and set(counts) == set(types), counts
