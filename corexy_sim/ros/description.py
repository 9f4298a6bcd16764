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
The machine's URDF from the node's parameters, without rclpy.

``launch/control.launch.py`` reads the node's section of a parameters file
(:func:`node_parameters`, by :mod:`corexy_sim.ros.params_file`'s rule), turns
the parameters the URDF depends on (travel limits, pulley radius, supply
voltage) into xacro arguments
(:func:`xacro_arguments`) and expands ``urdf/corexy.urdf.xacro``
(:func:`robot_description`, which needs the ROS ``xacro`` package).
"""

import math
from typing import Any, Dict, Mapping, Optional

from corexy_sim.model.params import CoreXYParams
from corexy_sim.ros.params_file import parameters_for_node

#: Parameters of the node that the URDF depends on.
URDF_PARAMETERS = ('x_min', 'x_max', 'y_min', 'y_max', 'pulley_radius', 'supply_voltage')
#: Node parameters (not physical) the URDF depends on, with the node's defaults.
URDF_NODE_PARAMETERS = {'initial_x': 0.0, 'initial_y': 0.0}


def node_parameters(document: Mapping[str, Any], node_name: str, namespace: str = ''
                    ) -> Dict[str, Any]:
    """
    Return the parameters a node gets from a loaded parameters file (rcl's rule).

    The rule is :func:`corexy_sim.ros.params_file.parameters_for_node`'s (this name
    stays for the launch files): the node's full name, ``/**``, ``*`` and ``**``
    as rcl resolves them, later entries winning.

    :param document: the YAML file as loaded by ``yaml.safe_load``
    :param node_name: e.g. ``'corexy_sim'``
    :param namespace: e.g. ``'xy'`` or ``'/xy'``; empty for the root
    :raises corexy_sim.errors.ParamsFileError: where rcl would refuse the file
    """
    return parameters_for_node(document, node_name, namespace)


def xacro_arguments(parameters: Mapping[str, Any],
                    joint_commands_topic: Optional[str] = None,
                    joint_states_topic: Optional[str] = None) -> Dict[str, str]:
    """
    Return the xacro arguments of ``urdf/corexy.urdf.xacro`` for node parameters.

    Parameters the file does not set take the node's defaults (the article's
    Table 1, infinite travel limits, the collar starting at (0, 0)).  Infinite
    limits are passed as ``inf``; the xacro file makes them finite for the URDF.

    :param parameters: the node's parameters (e.g. from :func:`node_parameters`)
    :param joint_commands_topic: the node's JointState command topic, for
        JointStateTopicSystem (None: the xacro default)
    :param joint_states_topic: the node's JointState output topic
    """
    defaults = CoreXYParams()
    args = {}
    for name in URDF_PARAMETERS:
        value = float(parameters.get(name, getattr(defaults, name)))
        args[name] = repr(value) if math.isfinite(value) else ('inf' if value > 0 else '-inf')
    for name, default in URDF_NODE_PARAMETERS.items():
        args[name] = repr(float(parameters.get(name, default)))
    if joint_commands_topic is not None:
        args['joint_commands_topic'] = joint_commands_topic
    if joint_states_topic is not None:
        args['joint_states_topic'] = joint_states_topic
    return args


def robot_description(xacro_file: str, arguments: Mapping[str, str]) -> str:
    """
    Expand the URDF xacro file with arguments; return the URDF text.

    :raises ImportError: if the ROS ``xacro`` package is not installed
    """
    import xacro  # the ROS package (exec_depend); only the control launch needs it
    return xacro.process_file(xacro_file, mappings=dict(arguments)).toxml()
