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

``ros2 launch corexy_sim sim.launch.py params_file:=my.yaml namespace:=xy name:=machine_1
[frame_prefix:=auto] [namespaced_tf:=false] [respawn:=true] [respawn_delay:=2.0]``

The shipped params file is keyed ``/**`` and so reaches the node under any
namespace and name.  A file with no section for the node (e.g. keyed
``corexy_sim:`` while the node is ``/xy/corexy_sim``) would be ignored by ROS
without a word; this launch file warns about it.

With a namespace the node's ``frame_id`` (the file's, default ``corexy_base``)
gets the prefix ``<namespace>/`` (``frame_prefix:=auto``), so that two machines'
poses and markers are in two frames; ``namespaced_tf:=true`` (TF kept inside the
namespace, Nav2 style) or ``frame_prefix:=none`` keep it unprefixed.  The node
itself publishes no TF.
"""

from corexy_sim.ros import params_file
from corexy_sim.ros.description import frame_prefix, node_frame, node_parameters
from corexy_sim.ros.launch_actions import (declare, fleet_arguments, getter, launch_folder,
                                           parameters_file, params_warning, respawn_notices,
                                           truthy)
from launch import LaunchDescription
from launch.actions import OpaqueFunction
from launch_ros.actions import Node


def _setup(context, *args, **kwargs):
    """Return the node, with a warning when the params file has no section that reaches it."""
    get = getter(context)
    path, namespace, name = get('params_file'), get('namespace'), get('name')
    # rcl's rule, and its refusals (ParamsFileError) stop the launch with one line.
    document = params_file.load_document(path)
    parameters = node_parameters(document, name, namespace)
    actions = params_warning(document, path, name, namespace)
    prefix = frame_prefix(get('frame_prefix'), namespace, truthy(get('namespaced_tf')))
    overrides = []
    if prefix:
        # In a file of the launch's own folder (removed at shutdown), not a dict, for
        # which launch_ros would leave a /tmp/launch_params_* file behind.
        folder, cleanup = launch_folder('corexy_sim_')
        actions += cleanup
        overrides.append(parameters_file(folder, 'sim_node',
                                         {'frame_id': prefix + node_frame(parameters)}))
    respawn = truthy(get('respawn'))
    node = Node(package='corexy_sim', executable='sim_node', name=name, namespace=namespace,
                output='screen', emulate_tty=True, parameters=[path] + overrides,
                arguments=['--ros-args', '--log-level', get('log_level')],
                respawn=respawn, respawn_delay=float(get('respawn_delay')))
    actions.append(node)
    if respawn:
        actions += respawn_notices(node, 'Subscribers get nothing until it is back.')
    return actions


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: one corexy_sim node."""
    return LaunchDescription(declare('params_file', 'namespace', 'name', 'log_level')
                             + fleet_arguments() + [OpaqueFunction(function=_setup)])
