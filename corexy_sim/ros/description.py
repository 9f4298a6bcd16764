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
(:func:`node_parameters`), turns the parameters the URDF depends on (travel
limits, pulley radius, supply voltage) into xacro arguments
(:func:`xacro_arguments`) and expands ``urdf/corexy.urdf.xacro``
(:func:`robot_description`, which needs the ROS ``xacro`` package).

Fleets: :func:`frame_prefix` decides the TF frame prefix of a machine from the
launch arguments (robot_state_publisher's ``frame_prefix`` convention, default
the namespace), :func:`stack_frame` the machine's base frame under the stack
(the URDF's root link, the node's ``frame_id``), :func:`tf_remappings` the
remappings of a namespaced TF tree and :func:`rviz_config` the RViz
configuration with the machine's frames.
"""

import math
import re
from typing import Any, Dict, List, Mapping, Optional, Tuple

from corexy_sim.errors import ParameterError
from corexy_sim.model.params import CoreXYParams
from corexy_sim.ros.node_params import NODE_PARAMETERS

#: The ``frame_prefix`` launch argument's default: the namespace and a slash.
AUTO_PREFIX = 'auto'
#: ``frame_prefix:=none``: no prefix (``ros2 launch`` refuses an empty ``frame_prefix:=``).
NO_PREFIX = 'none'
#: The machine's base frame under the stack when the params file does not choose one:
#: REP-105's base_link, the URDF's root link.
STACK_FRAME = 'base_link'
#: A frame or prefix: ROS name characters; tf2 refuses a leading slash.
_FRAME = re.compile(r'[A-Za-z0-9_][A-Za-z0-9_/]*')

#: Parameters of the node that the URDF depends on.
URDF_PARAMETERS = ('x_min', 'x_max', 'y_min', 'y_max', 'pulley_radius', 'supply_voltage')
#: Node parameters (not physical) the URDF depends on, with the node's defaults.
URDF_NODE_PARAMETERS = {'initial_x': 0.0, 'initial_y': 0.0}


def node_parameters(document: Mapping[str, Any], node_name: str, namespace: str = ''
                    ) -> Dict[str, Any]:
    """
    Return the ``ros__parameters`` a node gets from a loaded parameters file.

    Keys match as in rcl: the node's full name (``/ns/name``; a key without a
    leading slash counts from the root, so ``corexy_sim`` matches only the
    node in the root namespace), or a pattern with ``*`` / ``**`` wildcards such as ``/**`` or
    ``/**/corexy_sim``.  Sections are merged in file order (a later key wins).

    :param document: the YAML file as loaded by ``yaml.safe_load``
    :param node_name: e.g. ``'corexy_sim'``
    :param namespace: e.g. ``'xy'`` or ``'/xy'``; empty for the root
    """
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    full = f'{ns}/{node_name}'
    merged: Dict[str, Any] = {}
    for key, section in (document or {}).items():
        if not isinstance(section, Mapping) or 'ros__parameters' not in section:
            continue
        pattern = str(key)
        if not pattern.startswith('/'):
            # rcl reads a key without a leading slash from the root: 'corexy_sim'
            # is '/corexy_sim' and does not match '/xy/corexy_sim'.
            pattern = '/' + pattern
        if _key_regex(pattern).fullmatch(full):
            merged.update(section['ros__parameters'] or {})
    return merged


def _key_regex(pattern: str) -> 're.Pattern[str]':
    # rcl's wildcards: '/**' any number of namespace levels (also none), '*' one name.
    parts = [re.escape(part).replace(r'\*', '[^/]*') for part in pattern.split('/**')]
    return re.compile('(?:/[^/]+)*'.join(parts))


def xacro_arguments(parameters: Mapping[str, Any],
                    joint_commands_topic: Optional[str] = None,
                    joint_states_topic: Optional[str] = None,
                    base_frame: Optional[str] = None) -> Dict[str, str]:
    """
    Return the xacro arguments of ``urdf/corexy.urdf.xacro`` for node parameters.

    Parameters the file does not set take the node's defaults (the article's
    Table 1, infinite travel limits, the collar starting at (0, 0)).  Infinite
    limits are passed as ``inf``; the xacro file makes them finite for the URDF.

    :param parameters: the node's parameters (e.g. from :func:`node_parameters`)
    :param joint_commands_topic: the node's JointState command topic, for
        JointStateTopicSystem (None: the xacro default)
    :param joint_states_topic: the node's JointState output topic
    :param base_frame: the URDF's root link (None: the xacro default, base_link)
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
    if base_frame is not None:
        args['base_frame'] = base_frame
    return args


def robot_description(xacro_file: str, arguments: Mapping[str, str]) -> str:
    """
    Expand the URDF xacro file with arguments; return the URDF text.

    :raises ImportError: if the ROS ``xacro`` package is not installed
    """
    import xacro  # the ROS package (exec_depend); only the control launch needs it
    return xacro.process_file(xacro_file, mappings=dict(arguments)).toxml()


def check_frame(name: str, value: str, allow_empty: bool = False) -> str:
    """
    Return a TF frame name or prefix if tf2 and ROS names accept it.

    :param name: the argument or parameter it came from (for the error)
    :param value: e.g. ``base_link``, ``m1/`` or (if ``allow_empty``) ``''``
    :param allow_empty: True for a prefix, which may be empty
    :raises ParameterError: on a leading ``/`` (tf2 refuses such frames), a
        character outside letters, digits, ``_`` and ``/``, or an empty frame
    """
    if not isinstance(value, str):
        raise ParameterError(name, value, 'must be a string')
    if value == '' and allow_empty:
        return value
    if value.startswith('/'):
        raise ParameterError(name, value, 'must not start with / (tf2 refuses such frames)')
    if not _FRAME.fullmatch(value):
        raise ParameterError(name, value, 'must be letters, digits, _ and / only'
                             + ('' if allow_empty else ', not empty'))
    return value


def frame_prefix(argument: str, namespace: str, namespaced_tf: bool = False) -> str:
    """
    Return the TF frame prefix of one machine from the launch arguments.

    robot_state_publisher's ``frame_prefix`` convention: the prefix is put in
    front of every frame name as written (``m1/`` gives ``m1/base_link``).

    :param argument: the ``frame_prefix`` launch argument; :data:`AUTO_PREFIX`
        (the default) means the namespace and ``/`` when a namespace is given and TF
        is shared (as diff_drive_controller's ``tf_frame_prefix``), no prefix
        otherwise; :data:`NO_PREFIX` or ``''`` mean no prefix; any other value is
        used as given
    :param namespace: the launch's namespace, e.g. ``m1``, ``/m1`` or ``''``
    :param namespaced_tf: True when /tf and /tf_static are remapped into the
        namespace (frame names then stay as in the URDF)
    :raises ParameterError: for a prefix :func:`check_frame` refuses
    """
    if argument == AUTO_PREFIX:
        ns = namespace.strip('/')
        return ns + '/' if ns and not namespaced_tf else ''
    if argument == NO_PREFIX:
        return ''
    return check_frame('frame_prefix', argument, allow_empty=True)


def stack_frame(parameters: Mapping[str, Any]) -> str:
    """
    Return the machine's base frame (unprefixed) under ``launch/control.launch.py``.

    The params file's ``frame_id`` when it chooses one; the node's default
    (``corexy_base``, which the shipped file lists) and no value mean
    :data:`STACK_FRAME`.  The URDF's root link gets this name, so the pose,
    the markers and TF share one frame.

    :param parameters: the node's parameters (e.g. from :func:`node_parameters`)
    :raises ParameterError: for a frame :func:`check_frame` refuses
    """
    value = parameters.get('frame_id', STACK_FRAME)
    if value == NODE_PARAMETERS['frame_id'].default:
        return STACK_FRAME
    return check_frame('frame_id', value)


def node_frame(parameters: Mapping[str, Any]) -> str:
    """
    Return the node's ``frame_id`` (unprefixed) under ``launch/sim.launch.py``.

    :param parameters: the node's parameters (e.g. from :func:`node_parameters`)
    :raises ParameterError: for a frame :func:`check_frame` refuses
    """
    return check_frame('frame_id', parameters.get('frame_id',
                                                  NODE_PARAMETERS['frame_id'].default))


def tf_remappings(namespaced_tf: bool) -> List[Tuple[str, str]]:
    """
    Return the remappings that move /tf and /tf_static into the node's namespace.

    Relative targets resolve in the node's namespace: ``/m1/tf``, ``/m1/tf_static``
    (the Nav2 multi-robot layout); none when TF is shared.

    :param namespaced_tf: the ``namespaced_tf`` launch argument
    """
    return [('/tf', 'tf'), ('/tf_static', 'tf_static')] if namespaced_tf else []


def rviz_config(template: str, frame: str) -> str:
    """
    Return the RViz configuration with the machine's base frame as fixed frame.

    :param template: the text of ``rviz/corexy.rviz`` (its frames are ``base_link``)
    :param frame: the machine's base frame, prefixed (e.g. ``m1/base_link``)
    """
    return re.sub(r'^(\s*(?:Fixed|Reference) Frame: )base_link$', lambda m: m.group(1) + frame,
                  template, flags=re.M)
