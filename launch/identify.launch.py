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
Record the virtual device under an excitation: sim_node, ``ros2 bag play``, ``ros2 bag record``.

``ros2 launch corexy_sim identify.launch.py bag:=EXC/bag out:=REC [params_file:=P.yaml]``

Starts sim_node with ``params_file``, ``ros2 bag record`` (MCAP, the node's
deep per-step QoS) of the topics identification reads (``joint_states``,
``collar/pose``, and the command topics), then after ``play_delay`` seconds
``ros2 bag play`` of the command bag that ``corexy-sim excite`` wrote.  When
the play ends, everything is shut down after ``tail`` seconds (the machine
coasts to rest meanwhile) and ``REC`` is the recording for
``corexy-sim identify REC --params PRIOR.yaml --out DIR``.  The excitation's
namespace (``corexy-sim excite --namespace``) and ``namespace:=`` must agree.

``lockstep:=true`` runs the node in lockstep with ``step_on_command``: each
command of the bag (one per time step) advances exactly one step, so the node
applies the excitation sample by sample however loaded the machine is (in real
time, a busy machine applies the commands at slightly different sim times on
every run; the recording is still exact, since identification reads the applied
voltages, but two runs differ).  A command the node cannot take in time is
lost (its subscription is best effort, keep last 5); on a loaded computer,
``rate:=0.25`` plays the bag at a quarter of its speed, which in lockstep
changes nothing but the wall time.
"""

from corexy_sim.ros.launch_actions import (declare, getter, launch_folder, parameters_file,
                                           recorder, truthy)
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, ExecuteProcess, OpaqueFunction,
                            RegisterEventHandler, TimerAction)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch_ros.actions import Node

#: The node's topics recorded (relative to its namespace).
RECORDED = ('joint_states', 'collar/pose', 'joint_commands', 'motor_voltages')


def _topic(name: str, namespace: str) -> str:
    ns = namespace.strip('/')
    return '/' + (ns + '/' if ns else '') + name


def _actions(context, *args, **kwargs):
    """Return the node, the recorder and the player, once the arguments are known."""
    get = getter(context)
    namespace = get('namespace')
    # The recorder's QoS overrides and the lockstep parameters go in the launch's own
    # folder (removed at shutdown), generated for the namespace.
    folder, actions = launch_folder('corexy_identify_')
    actions += recorder(folder, namespace, [_topic(t, namespace) for t in RECORDED],
                        output=get('out'), sigterm_timeout='10', sigkill_timeout='10')
    play = ExecuteProcess(cmd=['ros2', 'bag', 'play', get('bag'), '--disable-keyboard-controls',
                               '--rate', get('rate')], output='screen')
    done = RegisterEventHandler(OnProcessExit(
        target_action=play,
        on_exit=[TimerAction(period=float(get('tail')),
                             actions=[EmitEvent(event=Shutdown(reason='excitation played'))])]))
    node_params = [get('params_file')]
    if truthy(get('lockstep')):
        # A file, not a dict (launch_ros would leave a /tmp/launch_params_* file behind).
        node_params.append(parameters_file(folder, 'sim_node', {
            'lockstep': True, 'step_on_command': True,
            'lockstep_steps': int(get('lockstep_steps'))}))
    node = Node(package='corexy_sim', executable='sim_node', name='corexy_sim',
                namespace=namespace, output='screen', parameters=node_params)
    return actions + [node, done,
                      TimerAction(period=float(get('play_delay')), actions=[play])]


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: sim_node, the recorder, then the player."""
    return LaunchDescription([
        DeclareLaunchArgument('bag', description='the command bag (corexy-sim excite: DIR/bag)'),
        DeclareLaunchArgument('out', description='the recording to write (must not exist)'),
    ] + declare('params_file', 'namespace') + [
        DeclareLaunchArgument('play_delay', default_value='3.0',
                              description='seconds from start to the play (discovery) [s]'),
        DeclareLaunchArgument('tail', default_value='1.0',
                              description='seconds recorded after the play ends [s]'),
        DeclareLaunchArgument('lockstep', default_value='false',
                              description='true: one step per command (deterministic)'),
        DeclareLaunchArgument('lockstep_steps', default_value='1',
                              description='steps per command in lockstep (the bag written '
                                          'with steps_per_command = N)'),
        DeclareLaunchArgument('rate', default_value='1.0',
                              description='ros2 bag play --rate: below 1 gives a loaded '
                                          'computer time to take every command (lockstep)'),
        OpaqueFunction(function=_actions),
    ])
