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
Launch actions shared by ``launch/sim.launch.py`` and ``launch/control.launch.py``.

The fleet and restart arguments (``frame_prefix``, ``namespaced_tf``,
``respawn``, ``respawn_delay``) are declared once here, so both launch files
offer them with the same words, and :func:`respawn_notices` logs a sim_node
exit and its restart.  Needs ROS 2 ``launch``; imported only by the launch files.
"""

from typing import Any, List

from corexy_sim.ros.description import AUTO_PREFIX


def truthy(text: str) -> bool:
    """Return True for a launch argument reading true, 1, yes or on (any case)."""
    return text.strip().lower() in ('true', '1', 'yes', 'on')


def fleet_arguments() -> List[Any]:
    """Return the DeclareLaunchArgument actions of the fleet and restart arguments."""
    from launch.actions import DeclareLaunchArgument
    return [
        DeclareLaunchArgument(
            'frame_prefix', default_value=AUTO_PREFIX,
            description='put in front of every TF frame of the machine, as written '
            "(robot_state_publisher's convention: m1/ gives m1/base_link); auto: "
            '<namespace>/ with a namespace and shared TF, none otherwise; none: no prefix'),
        DeclareLaunchArgument(
            'namespaced_tf', default_value='false',
            description='true: /tf and /tf_static remapped into the namespace '
            '(<namespace>/tf) and frame names unprefixed (the Nav2 multi-robot layout)'),
        DeclareLaunchArgument(
            'respawn', default_value='false',
            description='true: restart sim_node when it exits (launch_ros respawn); the '
            'new node starts at sim time 0 with the collar at initial_x, initial_y'),
        DeclareLaunchArgument('respawn_delay', default_value='2.0',
                              description='[s] before a respawned sim_node starts'),
    ]


def respawn_notices(node: Any, meanwhile: str) -> List[Any]:
    """
    Return event handlers that log when sim_node exits and when it (re)starts.

    :param node: the sim_node ``launch_ros.actions.Node``
    :param meanwhile: what the nodes that outlive it see during the gap (logged)
    """
    from launch.actions import LogInfo, RegisterEventHandler
    from launch.event_handlers import OnProcessExit, OnProcessStart
    starts = []

    def exited(event: Any, context: Any) -> Any:
        if context.is_shutdown:
            return None  # stopped with the launch: not respawned
        return [LogInfo(msg=f'sim_node exited (code {event.returncode}); respawning it. '
                        + meanwhile)]

    def started(event: Any, context: Any) -> Any:
        starts.append(event.pid)
        if len(starts) == 1:
            return None
        return [LogInfo(msg=f'sim_node restarted (start {len(starts)}, pid {event.pid}): sim '
                        'time starts again at 0 s (stamps and /clock jump back), the collar '
                        'at initial_x, initial_y')]
    return [RegisterEventHandler(OnProcessExit(target_action=node, on_exit=exited)),
            RegisterEventHandler(OnProcessStart(target_action=node, on_start=started))]
