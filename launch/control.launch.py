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
The virtual CoreXY machine under the standard ros2_control stack.

``ros2 launch corexy_sim control.launch.py [params_file:=my.yaml] [namespace:=xy] [name:=m1]
[use_sim_time:=true] [active_controller:=joint_trajectory_controller] [rviz:=true]``

Starts sim_node (its JointState output on ``sim/joint_states``, commands on
``sim/joint_commands``, frame ``base_link``), robot_state_publisher with the
URDF expanded from ``urdf/corexy.urdf.xacro`` (travel limits, pulley radius and
supply voltage from the node's parameters file), ``ros2_control_node`` with
``config/controllers.yaml`` (two JointStateTopicSystem hardware components) and
the spawners: joint_state_broadcaster and the active controller, the other
controller loaded inactive.
"""

import os

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
from corexy_sim.ros.description import node_parameters, robot_description, xacro_arguments
from corexy_sim.ros.params_file import entries, load_document
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODE_NAME = 'corexy_sim'
#: The node's JointState topics under the stack (relative: they follow the namespace).
JOINT_COMMANDS_TOPIC = 'sim/joint_commands'
JOINT_STATES_TOPIC = 'sim/joint_states'
CONTROLLERS = ('effort_controller', 'joint_trajectory_controller')


def _truthy(text: str) -> bool:
    return text.strip().lower() in ('true', '1', 'yes', 'on')


def _setup(context, *args, **kwargs):
    share = get_package_share_directory('corexy_sim')
    get = lambda name: LaunchConfiguration(name).perform(context)  # noqa: E731
    namespace = get('namespace')
    params_file = get('params_file')
    controllers_file = get('controllers_file')
    active = get('active_controller')
    use_sim_time = _truthy(get('use_sim_time'))
    if active not in CONTROLLERS:
        raise RuntimeError(f'active_controller:={active} is invalid: must be one of '
                           f'{", ".join(CONTROLLERS)}')
    name = get('name')
    # rcl's rule (corexy_sim.ros.params_file); a file rcl refuses stops the launch here.
    document = load_document(params_file)
    parameters = node_parameters(document, name, namespace)
    keys = ', '.join(key for key, _ in entries(document)) or 'none'
    warnings = []
    if not parameters:
        full = '/' + '/'.join(p for p in (namespace.strip('/'), name) if p)
        warnings.append(LogInfo(msg=f'WARNING: {params_file} has no section for {full} (its '
                                f'keys: {keys}), so none '
                                'of its parameters apply; key the section /** or ' + full))
    urdf = robot_description(
        os.path.join(share, 'urdf', 'corexy.urdf.xacro'),
        xacro_arguments(parameters, JOINT_COMMANDS_TOPIC, JOINT_STATES_TOPIC))
    sim_time = {'use_sim_time': use_sim_time}
    actions = warnings + [
        Node(package='corexy_sim', executable='sim_node', name=name, namespace=namespace,
             output='screen', emulate_tty=True,
             parameters=[params_file, {'frame_id': 'base_link',
                                       'joint_commands_topic': JOINT_COMMANDS_TOPIC,
                                       'joint_states_topic': JOINT_STATES_TOPIC,
                                       'command_timeout': float(get('command_timeout')),
                                       'publish_clock': use_sim_time}],
             arguments=['--ros-args', '--log-level', get('log_level')]),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             namespace=namespace, output='screen',
             parameters=[{'robot_description': urdf}, sim_time]),
        # The controller manager takes the URDF from robot_state_publisher's topic.
        Node(package='controller_manager', executable='ros2_control_node', namespace=namespace,
             output='screen', parameters=[controllers_file, sim_time],
             remappings=[('~/robot_description', 'robot_description')]),
    ]
    spawn = ['--param-file', controllers_file, '--controller-manager', 'controller_manager',
             '--controller-manager-timeout', '60']
    inactive = [c for c in CONTROLLERS if c != active]
    actions += [
        Node(package='controller_manager', executable='spawner', namespace=namespace,
             output='screen', parameters=[sim_time],
             arguments=['joint_state_broadcaster', active] + spawn),
        Node(package='controller_manager', executable='spawner', namespace=namespace,
             output='screen', parameters=[sim_time],
             arguments=inactive + ['--inactive'] + spawn),
    ]
    if _truthy(get('rviz')):
        try:
            get_package_share_directory('rviz2')
        except PackageNotFoundError:
            actions.append(LogInfo(msg='rviz:=true, but rviz2 is not installed: no RViz '
                                   '(install ros-jazzy-rviz2)'))
        else:
            actions.append(Node(package='rviz2', executable='rviz2', namespace=namespace,
                                output='screen', parameters=[sim_time],
                                arguments=['-d', os.path.join(share, 'rviz', 'corexy.rviz')]))
    return actions


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: the node, the ros2_control stack and (optionally) RViz."""
    share = get_package_share_directory('corexy_sim')
    return LaunchDescription([
        DeclareLaunchArgument('params_file',
                              default_value=os.path.join(share, 'config', 'corexy_sim.yaml'),
                              description="the node's parameters file (also sets the URDF's "
                              'travel limits, pulley radius and supply voltage)'),
        DeclareLaunchArgument('controllers_file',
                              default_value=os.path.join(share, 'config', 'controllers.yaml'),
                              description='controller_manager and controller parameters'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node and topic of the stack'),
        DeclareLaunchArgument('name', default_value=NODE_NAME,
                              description='name of the sim_node (the stack finds it by its '
                              'topics, which follow the namespace, not the name)'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='true: the node publishes /clock (publish_clock) '
                              'and the other nodes run on it'),
        DeclareLaunchArgument('command_timeout', default_value='0.05',
                              description="the node's watchdog [s] under the stack: 0 V after "
                              'this long without a command (12 control periods; a stalled '
                              'controller manager must not leave a voltage on)'),
        DeclareLaunchArgument('active_controller', default_value='effort_controller',
                              description='effort_controller or joint_trajectory_controller; '
                              'the other one is loaded inactive'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='true: start RViz with rviz/corexy.rviz'),
        DeclareLaunchArgument('log_level', default_value='info',
                              description='ROS log level of sim_node'),
        OpaqueFunction(function=_setup),
    ])
