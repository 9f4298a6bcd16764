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
Record every step of one corexy_sim machine with ``ros2 bag record``.

``ros2 launch corexy_sim record.launch.py [namespace:=m1] [stack:=true] [output:=my_bag]``

Records the node's per-step topics, its command topics and /diagnostics of the
machine in ``namespace`` (``python3 -m corexy_sim.ros.topics --record-topics``),
with the recorder's QoS overrides generated for that namespace (deep reliable
reader queues, so a busy machine does not make it lose steps).  ``stack:=true``
is for a machine under ``control.launch.py``, whose node publishes its joint
states on ``sim/joint_states`` (``joint_states`` there is joint_state_broadcaster's
250 Hz copy).  Ctrl-C stops the recorder, which closes the bag.  The QoS
overrides file is in a temporary folder of the launch, removed when it shuts down.
"""

from corexy_sim.ros.launch_actions import declare, getter, launch_folder, recorder, truthy
from corexy_sim.ros.topics import record_topics
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction


def _setup(context, *args, **kwargs):
    """Return the recorder, with its QoS overrides written for the namespace."""
    get = getter(context)
    namespace = get('namespace')
    # The overrides file lives as long as the launch (removed at its shutdown).
    folder, cleanup = launch_folder('corexy_record_')
    return cleanup + recorder(folder, namespace, record_topics(namespace, truthy(get('stack'))),
                              storage=get('storage'), output=get('output'),
                              name='ros2_bag_record')


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: one ros2 bag record of one machine."""
    return LaunchDescription(declare('namespace') + [
        DeclareLaunchArgument('stack', default_value='false',
                              description='true: the machine runs under control.launch.py '
                              '(the node publishes sim/joint_states)'),
        DeclareLaunchArgument('output', default_value='',
                              description="the bag's folder (default: ros2 bag record's, "
                              'rosbag2_<date>_<time> in the current folder)'),
        DeclareLaunchArgument('storage', default_value='mcap',
                              description='mcap or sqlite3'),
        OpaqueFunction(function=_setup),
    ])
