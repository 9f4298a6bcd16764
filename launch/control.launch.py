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
[frame_prefix:=auto] [namespaced_tf:=false] [use_sim_time:=true]
[active_controller:=joint_trajectory_controller] [rviz:=true] [respawn:=true]
[hardware:=topic|polled|mock] [stack_cpus:=1]``

Starts sim_node (its JointState output on ``sim/joint_states`` every step, the
same for the hardware interface on ``sim/hardware_joint_states`` at the
controller manager's ``update_rate``, commands on ``sim/joint_commands``, frame
``base_link`` or the params file's ``frame_id``),
robot_state_publisher with the URDF expanded from ``urdf/corexy.urdf.xacro``
(travel limits, pulley radius and supply voltage from the node's parameters
file), ``ros2_control_node`` with ``config/controllers.yaml`` (two
hardware components, see ``hardware:=`` below) and the spawners:
joint_state_broadcaster and the active controller, the other controller loaded
inactive.

Several machines in one graph, one launch each with its ``namespace:=``: by
default every frame gets the prefix ``<namespace>/`` on the shared /tf
(robot_state_publisher's ``frame_prefix``; the node's ``frame_id`` and RViz
follow); ``namespaced_tf:=true`` instead remaps /tf and /tf_static into the
namespace and keeps the frame names (the Nav2 multi-robot layout).

The files the launch writes for its processes (the nodes' parameters that are
not in a params file, the spawners' second params file with
joint_state_broadcaster's ``frame_id``, the RViz configuration with the
machine's fixed frame) are in one temporary folder per launch, removed when the
launch shuts down; launch_ros would leave a ``/tmp/launch_params_*`` file behind
for each dict of parameters.

``hardware:=polled`` (the default ``auto`` where it is installed, ``topic``
otherwise, the choice logged) uses this repository's own component,
``corexy_sim_hardware/PolledTopicSystem`` (``hardware/``, C++, built beside the
package), in place of JointStateTopicSystem: the same topics and messages, but
the state is taken in ``read()`` by the update thread from a subscription no
executor spins, so the 250 state messages a second no longer wake the
controller manager's executor (README, The stack's CPU).
``hardware:=mock`` runs the same joints and controllers on ros2_control's own
``mock_components/GenericSystem`` and starts no sim_node: the controller
manager's and robot_state_publisher's cost without the simulator (the floor
``bench/control_stack.py floor`` measures), or a dry run of the controllers.
``stack_cpus:=1`` starts sim_node, ros2_control_node and robot_state_publisher
under ``taskset -c 1`` (a CPU list), which cut ros2_control_node's CPU on the
2-CPU virtual machine, likely by sparing its wake-ups the trip to another CPU
(README, The stack's CPU).
"""

import os
import re
import shutil

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
from corexy_sim.ros.description import (frame_prefix, node_parameters, robot_description,
                                        rviz_config, stack_frame, tf_remappings,
                                        xacro_arguments)
from corexy_sim.ros.launch_actions import (declare, fleet_arguments, getter, launch_folder,
                                           parameters_file, params_warning, respawn_notices,
                                           truthy)
from corexy_sim.ros.params_file import load_document
from corexy_sim.ros.topics import STACK_NAMES
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch_ros.actions import Node
import yaml

#: The node's JointState topics under the stack (relative: they follow the namespace).
JOINT_COMMANDS_TOPIC = STACK_NAMES['joint_commands_topic']
JOINT_STATES_TOPIC = STACK_NAMES['joint_states_topic']
#: What the hardware interface reads: the same JointState once per control cycle.
HARDWARE_STATES_TOPIC = STACK_NAMES['hardware_states_topic']
CONTROLLERS = ('effort_controller', 'joint_trajectory_controller')
#: ``hardware:=``: the node's topics (JointStateTopicSystem, or this repository's
#: PolledTopicSystem; ``auto`` the latter where it is installed) or ros2_control's mock.
HARDWARE = ('auto', 'topic', 'polled', 'mock')
#: The package of PolledTopicSystem (hardware/ in this repository).
POLLED_PACKAGE = 'corexy_sim_hardware'


def control_rate(controllers_file: str) -> float:
    """
    Return the controller manager's ``update_rate`` [Hz] in a controllers file.

    :raises RuntimeError: if the file has no controller_manager section with a
        positive update_rate (the node would not know how often to feed the hardware)
    """
    with open(controllers_file, encoding='utf-8') as f:
        document = yaml.safe_load(f) or {}
    for key, section in document.items():
        if str(key).rstrip('/').endswith('controller_manager') and isinstance(section, dict):
            rate = (section.get('ros__parameters') or {}).get('update_rate')
            if isinstance(rate, (int, float)) and not isinstance(rate, bool) and rate > 0:
                return float(rate)
    raise RuntimeError(f'{controllers_file} has no controller_manager ros__parameters '
                       'update_rate > 0 [Hz]: the node feeds the hardware interface at it')


def _thread_priority(value: str) -> int:
    """
    Return the ``thread_priority:=`` argument as the node's parameter (0-99).

    :raises RuntimeError: if it is not an integer from 0 to 99 (the node would refuse it
        at start, after the rest of the stack came up)
    """
    try:
        priority = int(value)
    except ValueError:
        priority = -1
    if not 0 <= priority <= 99:
        raise RuntimeError(f'thread_priority:={value!r}: must be an integer from 0 (normal '
                           'scheduling) to 99 (SCHED_FIFO)')
    return priority


def _stack_prefix(cpus: str) -> str:
    """
    Return the ``prefix`` of the stack's three processes for ``stack_cpus:=`` ('' for none).

    :raises RuntimeError: if it is not a CPU list as taskset takes it (0, 1, 0-1, 0,2), or
        taskset is not installed
    """
    cpus = cpus.strip()
    if not cpus:
        return ''
    if not re.fullmatch(r'\d+(-\d+)?(,\d+(-\d+)?)*', cpus):
        raise RuntimeError(f'stack_cpus:={cpus!r}: must be a CPU list as taskset -c takes '
                           "it (1, 0-1, 0,2) or '' (no pinning)")
    if shutil.which('taskset') is None:
        raise RuntimeError(f'stack_cpus:={cpus}: needs taskset (util-linux), not found')
    return f'taskset -c {cpus}'


def _one_of(get, argument: str, choices) -> str:
    """
    Return the launch argument's value if it is one of ``choices``.

    :raises RuntimeError: naming the argument, its value and the choices
    """
    value = get(argument)
    if value not in choices:
        raise RuntimeError(f'{argument}:={value} is invalid: must be one of '
                           f'{", ".join(choices)}')
    return value


def _polled_installed() -> bool:
    try:
        get_package_share_directory(POLLED_PACKAGE)
    except PackageNotFoundError:
        return False
    return True


_BUILD_POLLED = (f'colcon build --base-paths src src/corexy_sim/hardware --packages-select '
                 f'corexy_sim {POLLED_PACKAGE}')


def _choose_hardware(get):
    """
    Return (the hardware:= to use, LogInfo actions saying what ``auto`` chose).

    :raises RuntimeError: for ``polled`` without its package (pluginlib would only say,
        once the controller manager is up, that the class is unknown)
    """
    hardware = _one_of(get, 'hardware', HARDWARE)
    if hardware == 'polled' and not _polled_installed():
        raise RuntimeError(f'hardware:=polled needs the {POLLED_PACKAGE} package, which is not '
                           f'installed: build it beside corexy_sim ({_BUILD_POLLED}), or use '
                           f'hardware:=topic')
    if hardware != 'auto':
        return hardware, []
    if _polled_installed():
        return 'polled', [LogInfo(msg='hardware:=auto: corexy_sim_hardware/PolledTopicSystem')]
    return 'topic', [LogInfo(msg=f'hardware:=auto: JointStateTopicSystem ({POLLED_PACKAGE} is '
                                 f'not installed; for the lighter PolledTopicSystem: '
                                 f'{_BUILD_POLLED})')]


def _setup(context, *args, **kwargs):
    share = get_package_share_directory('corexy_sim')
    get = getter(context)
    namespace = get('namespace')
    params_file = get('params_file')
    controllers_file = get('controllers_file')
    active = _one_of(get, 'active_controller', CONTROLLERS)
    use_sim_time = truthy(get('use_sim_time'))
    hardware, chosen = _choose_hardware(get)
    name = get('name')
    # rcl's rule (corexy_sim.ros.params_file); a file rcl refuses stops the launch here.
    document = load_document(params_file)
    parameters = node_parameters(document, name, namespace)
    warnings = params_warning(document, params_file, name, namespace)
    namespaced_tf = truthy(get('namespaced_tf'))
    prefix = frame_prefix(get('frame_prefix'), namespace, namespaced_tf)
    base = stack_frame(parameters)
    remap_tf = tf_remappings(namespaced_tf)
    urdf = robot_description(
        os.path.join(share, 'urdf', 'corexy.urdf.xacro'),
        {**xacro_arguments(parameters, JOINT_COMMANDS_TOPIC, HARDWARE_STATES_TOPIC, base),
         'hardware': hardware})
    # The files written for the processes (parameters, RViz's config) are in a folder of
    # this launch, removed at its shutdown (launch_folder), so that none is left behind.
    folder, cleanup = launch_folder('corexy_control_')
    sim_time = parameters_file(folder, 'use_sim_time', {'use_sim_time': use_sim_time})
    respawn = truthy(get('respawn'))
    pinned = _stack_prefix(get('stack_cpus'))
    prefix_kw = {'prefix': pinned} if pinned else {}
    # The params file first; then what the stack needs.  frame_id is the file's own
    # (stack_frame) with the machine's prefix, so a file can still choose it.
    sim = Node(package='corexy_sim', executable='sim_node', name=name, namespace=namespace,
               output='screen', emulate_tty=True,
               parameters=[params_file, parameters_file(folder, 'sim_node', {
                   'frame_id': prefix + base,
                   'joint_commands_topic': JOINT_COMMANDS_TOPIC,
                   'joint_states_topic': JOINT_STATES_TOPIC,
                   'hardware_states_topic': HARDWARE_STATES_TOPIC,
                   'hardware_states_rate': control_rate(controllers_file),
                   'command_timeout': float(get('command_timeout')),
                   'thread_priority': _thread_priority(get('thread_priority')),
                   'publish_clock': use_sim_time})],
               arguments=['--ros-args', '--log-level', get('log_level')],
               respawn=respawn, respawn_delay=float(get('respawn_delay')), **prefix_kw)
    # hardware:=mock: the controllers on ros2_control's mock, no simulator at all.
    actions = cleanup + warnings + chosen + ([sim] if hardware != 'mock' else []) + [
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             namespace=namespace, output='screen', remappings=remap_tf, **prefix_kw,
             parameters=[parameters_file(folder, 'robot_state_publisher', {
                 'robot_description': urdf, 'frame_prefix': prefix}), sim_time]),
        # The controller manager takes the URDF from robot_state_publisher's topic; its
        # diagnostics are named by its full name (/m1/controller_manager: ...), so that two
        # machines' statuses differ.
        Node(package='controller_manager', executable='ros2_control_node', namespace=namespace,
             output='screen', **prefix_kw,
             parameters=[controllers_file, sim_time, parameters_file(
                 folder, 'ros2_control_node', {'diagnostic_updater.use_fqn': True})],
             remappings=[('~/robot_description', 'robot_description')]),
    ]
    if respawn and hardware != 'mock':
        actions += respawn_notices(sim, (
            'Meanwhile the controllers run on: the hardware interface keeps the last state '
            'it received (stale), joint_state_broadcaster and TF repeat it' +
            (', and /clock stops' if use_sim_time else '') + '.'))
    spawn = ['--param-file', controllers_file, '--controller-manager', 'controller_manager',
             '--controller-manager-timeout', '60']
    if prefix + base != 'base_link':
        # joint_state_broadcaster stamps its joint_states with frame_id (default base_link):
        # the machine's frame too, from a second file read after the controllers file.
        jsb = os.path.join(folder, 'joint_state_broadcaster.yaml')
        with open(jsb, 'w', encoding='utf-8') as f:
            yaml.safe_dump({'/**/joint_state_broadcaster': {
                'ros__parameters': {'frame_id': prefix + base}}}, f)
        spawn += ['--param-file', jsb]
    inactive = [c for c in CONTROLLERS if c != active]
    actions += [
        Node(package='controller_manager', executable='spawner', namespace=namespace,
             output='screen', parameters=[sim_time],
             arguments=['joint_state_broadcaster', active] + spawn),
        Node(package='controller_manager', executable='spawner', namespace=namespace,
             output='screen', parameters=[sim_time],
             arguments=inactive + ['--inactive'] + spawn),
    ]
    if truthy(get('rviz')):
        try:
            get_package_share_directory('rviz2')
        except PackageNotFoundError:
            actions.append(LogInfo(msg='rviz:=true, but rviz2 is not installed: no RViz '
                                   '(install ros-jazzy-rviz2)'))
        else:
            with open(os.path.join(share, 'rviz', 'corexy.rviz'), encoding='utf-8') as f:
                config = rviz_config(f.read(), prefix + base)
            # A file per launch: the fixed frame is this machine's (m1/base_link).
            rviz = os.path.join(folder, 'corexy.rviz')
            with open(rviz, 'w', encoding='utf-8') as f:
                f.write(config)
            actions.append(Node(package='rviz2', executable='rviz2', namespace=namespace,
                                output='screen', parameters=[sim_time], remappings=remap_tf,
                                arguments=['-d', rviz]))
    return actions


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: the node, the ros2_control stack and (optionally) RViz."""
    share = get_package_share_directory('corexy_sim')
    return LaunchDescription(declare('params_file') + [
        DeclareLaunchArgument('controllers_file',
                              default_value=os.path.join(share, 'config', 'controllers.yaml'),
                              description='controller_manager and controller parameters'),
    ] + declare('namespace', 'name') + [
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='true: the node publishes /clock (publish_clock) '
                              'and the other nodes run on it'),
        DeclareLaunchArgument('command_timeout', default_value='0.05',
                              description="the node's watchdog [s] under the stack: 0 V after "
                              'this long without a command (12 control periods; a stalled '
                              'controller manager must not leave a voltage on)'),
        DeclareLaunchArgument('thread_priority', default_value='50',
                              description="sim_node's SCHED_FIFO priority (its thread_priority "
                              "parameter; 50, ros2_control_node's own default, so that the "
                              'node is not the process a busy machine starves; where not '
                              'permitted the node logs a warning and runs normally; 0: normal '
                              'scheduling)'),
        DeclareLaunchArgument('active_controller', default_value='effort_controller',
                              description='effort_controller or joint_trajectory_controller; '
                              'the other one is loaded inactive'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='true: start RViz with rviz/corexy.rviz'),
        DeclareLaunchArgument('hardware', default_value='auto',
                              description='auto: polled where corexy_sim_hardware is '
                              "installed, else topic; topic: JointStateTopicSystem on the node's "
                              'topics; polled: corexy_sim_hardware/PolledTopicSystem on the '
                              "same topics, read without waking the controller manager's "
                              "executor (less CPU; build hardware/); mock: ros2_control's "
                              'mock_components/GenericSystem and no sim_node (the controllers '
                              'alone)'),
        DeclareLaunchArgument('stack_cpus', default_value='',
                              description='a CPU list (taskset -c: 1, 0-1): sim_node, '
                              'ros2_control_node and robot_state_publisher run on those CPUs '
                              "only (fewer cross-CPU wake-ups); '': anywhere"),
    ] + declare('log_level') + fleet_arguments() + [OpaqueFunction(function=_setup)])
