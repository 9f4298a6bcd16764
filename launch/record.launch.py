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
250 Hz copy).  Ctrl-C stops the recorder, which closes the bag.
"""

import tempfile

from corexy_sim.ros.launch_actions import truthy
from corexy_sim.ros.topics import record_qos_yaml, record_topics
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration


def _setup(context, *args, **kwargs):
    """Return the recorder, with its QoS overrides written for the namespace."""
    get = lambda name: LaunchConfiguration(name).perform(context)  # noqa: E731
    namespace, output, storage = get('namespace'), get('output'), get('storage')
    topics = record_topics(namespace, truthy(get('stack')))
    with tempfile.NamedTemporaryFile('w', prefix='corexy_record_qos_', suffix='.yaml',
                                     delete=False) as qos:
        qos.write(record_qos_yaml(namespace))
    command = ['ros2', 'bag', 'record', '-s', storage, '--qos-profile-overrides-path', qos.name,
               '--disable-keyboard-controls']
    if output:
        command += ['-o', output]
    return [LogInfo(msg=f'recording {" ".join(topics)} (QoS overrides {qos.name})'),
            ExecuteProcess(cmd=command + ['--topics'] + topics, output='screen',
                           name='ros2_bag_record')]


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: one ros2 bag record of one machine."""
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description="the machine's namespace (as given to sim.launch.py "
                              'or control.launch.py)'),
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
