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
Launch the corexy_sim device node with a parameter file.

``ros2 launch corexy_sim sim.launch.py params_file:=my.yaml namespace:=xy name:=machine_1``

The shipped params file is keyed ``/**`` and so reaches the node under any
namespace and name.  A file with no section for the node (e.g. keyed
``corexy_sim:`` while the node is ``/xy/corexy_sim``) would be ignored by ROS
without a word; this launch file warns about it.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _check_params_file(context, *args, **kwargs):
    """Warn when the params file has no section that reaches the node."""
    from corexy_sim.ros import params_file
    path = LaunchConfiguration('params_file').perform(context)
    namespace = LaunchConfiguration('namespace').perform(context)
    name = LaunchConfiguration('name').perform(context)
    # rcl's rule, and its refusals (ParamsFileError) stop the launch with one line.
    document = params_file.load_document(path)
    if params_file.keys_for_node(document, name, namespace):
        return []
    full = params_file.full_name(name, namespace)
    keys = ', '.join(key for key, _ in params_file.entries(document)) or 'none'
    return [LogInfo(msg=f'WARNING: {path} has no section for {full} (its keys: {keys}), so '
                        'none of its parameters apply; key the section /** (any node) or '
                        f'{full}')]


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: one corexy_sim node."""
    default_params = os.path.join(get_package_share_directory('corexy_sim'), 'config',
                                  'corexy_sim.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='YAML file keyed /** (any node) or /NS/NAME, '
                                          'with ros__parameters:'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the node and its topics'),
        DeclareLaunchArgument('name', default_value='corexy_sim',
                              description='name of the node (its services are ~/...)'),
        DeclareLaunchArgument('log_level', default_value='info',
                              description='ROS log level of the node'),
        OpaqueFunction(function=_check_params_file),
        Node(package='corexy_sim', executable='sim_node', name=LaunchConfiguration('name'),
             namespace=LaunchConfiguration('namespace'), output='screen', emulate_tty=True,
             parameters=[LaunchConfiguration('params_file')],
             arguments=['--ros-args', '--log-level', LaunchConfiguration('log_level')]),
    ])
