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
The launch files' shared arguments and actions, declared once.

``launch/sim.launch.py``, ``control.launch.py``, ``record.launch.py`` and
``identify.launch.py`` take some arguments alike (``params_file``,
``namespace``, ``name``, ``log_level``, and the fleet and restart arguments
``frame_prefix``, ``namespaced_tf``, ``respawn``, ``respawn_delay``): each is
one row of :data:`ARGUMENTS` (its default and its one description), declared by
:func:`declare` and listed in the README by :func:`markdown_table`.
:func:`getter` reads them in an ``OpaqueFunction``, :func:`params_warning`
warns about a params file that misses the node, :func:`launch_folder` gives a
launch a temporary folder removed when it shuts down, and
:func:`respawn_notices` logs a sim_node exit and its restart, and :func:`recorder`
is the one ``ros2 bag record`` of a machine's topics (``record.launch.py``,
``identify.launch.py``).

The table and :func:`markdown_table` need only the standard library; the
functions that build actions import ROS 2 ``launch`` when called, so only the
launch files (and their tests) need it.
"""

import os
import shutil
import tempfile
from typing import Any, Callable, Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple

from corexy_sim.ros import params_file as params
from corexy_sim.ros.description import AUTO_PREFIX, NO_PREFIX

#: Where a default is the installed package's file (``share/corexy_sim/...``).
SHARE = '<share>/'


class Argument(NamedTuple):
    """One launch argument: its default (None: required) and what it means."""

    default: Optional[str]
    description: str
    #: The launch files that take it (for the README's table).
    launch_files: Tuple[str, ...]


_ALL = ('sim', 'control', 'record', 'identify')
_NODE = ('sim', 'control')

#: The arguments that several launch files take, each described once.
ARGUMENTS: Dict[str, Argument] = {
    'params_file': Argument(
        SHARE + 'config/corexy_sim.yaml',
        "the node's parameters file (ros__parameters: under a key that reaches the node: "
        "/** for any node, or /NS/NAME); control.launch.py also takes the URDF's travel "
        'limits, pulley radius and supply voltage from it',
        ('sim', 'control', 'identify')),
    'namespace': Argument(
        '', "the machine's namespace: of its nodes and topics (give record.launch.py the one "
        'the machine was launched with)', _ALL),
    'name': Argument(
        'corexy_sim', "the sim_node's name (its services are ~/...; the stack finds it by "
        'its topics, which follow the namespace, not the name)', _NODE),
    'log_level': Argument('info', 'ROS log level of sim_node', _NODE),
    'frame_prefix': Argument(
        AUTO_PREFIX, 'put in front of every TF frame of the machine, as written '
        "(robot_state_publisher's convention: m1/ gives m1/base_link); "
        f'{AUTO_PREFIX}: <namespace>/ with a namespace and shared TF, no prefix otherwise; '
        f'{NO_PREFIX}: no prefix (ros2 launch refuses an empty frame_prefix:=)', _NODE),
    'namespaced_tf': Argument(
        'false', 'true: /tf and /tf_static remapped into the namespace '
        '(<namespace>/tf) and frame names unprefixed (the Nav2 multi-robot layout)', _NODE),
    'respawn': Argument(
        'false', 'true: restart sim_node when it exits (launch_ros respawn); the '
        'new node starts at sim time 0 with the collar at initial_x, initial_y', _NODE),
    'respawn_delay': Argument('2.0', '[s] before a respawned sim_node starts', _NODE),
}

#: The fleet and restart arguments, in the order the launch files declare them.
FLEET = ('frame_prefix', 'namespaced_tf', 'respawn', 'respawn_delay')


def truthy(text: str) -> bool:
    """Return True for a launch argument reading true, 1, yes or on (any case)."""
    return text.strip().lower() in ('true', '1', 'yes', 'on')


def default_value(name: str) -> Optional[str]:
    """
    Return the default of a shared argument, the installed file's path for a file.

    :param name: a key of :data:`ARGUMENTS`
    """
    default = ARGUMENTS[name].default
    if default is not None and default.startswith(SHARE):
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory('corexy_sim') + '/' + default[len(SHARE):]
    return default


def declare(*names: str) -> List[Any]:
    """
    Return the ``DeclareLaunchArgument`` actions of shared arguments, in the order named.

    :param names: keys of :data:`ARGUMENTS`
    :raises KeyError: for a name that is not a shared argument
    """
    from launch.actions import DeclareLaunchArgument
    return [DeclareLaunchArgument(name, default_value=default_value(name),
                                  description=ARGUMENTS[name].description) for name in names]


def fleet_arguments() -> List[Any]:
    """Return the DeclareLaunchArgument actions of the fleet and restart arguments."""
    return declare(*FLEET)


def getter(context: Any) -> Callable[[str], str]:
    """
    Return a function giving a launch argument's value as text in a launch context.

    :param context: the ``launch.LaunchContext`` an ``OpaqueFunction`` receives
    """
    from launch.substitutions import LaunchConfiguration
    return lambda name: LaunchConfiguration(name).perform(context)


def params_warning(document: Mapping[str, Any], path: str, name: str, namespace: str
                   ) -> List[Any]:
    """
    Return a ``LogInfo`` warning when no section of a params file reaches the node, else [].

    ROS ignores such a file without a word (e.g. keyed ``corexy_sim:`` while
    the node is ``/xy/corexy_sim``); the warning names the keys found.

    :param document: the file as :func:`corexy_sim.ros.params_file.load_document` loads it
    :param path: the file's path (named in the warning)
    :param name: the node's name
    :param namespace: the node's namespace; empty for the root
    """
    if params.keys_for_node(document, name, namespace):
        return []
    from launch.actions import LogInfo
    full = params.full_name(name, namespace)
    keys = ', '.join(key for key, _ in params.entries(document)) or 'none'
    return [LogInfo(msg=f'WARNING: {path} has no section for {full} (its keys: {keys}), so '
                    f'none of its parameters apply; key the section /** (any node) or {full}')]


def launch_folder(prefix: str) -> Tuple[str, List[Any]]:
    """
    Return a new temporary folder and the action that removes it when the launch shuts down.

    The files a launch writes for its processes (an RViz config, a params file
    for the spawners, the recorder's QoS overrides) go there, so that none is
    left behind: the handler runs on the launch's ``Shutdown`` event, which
    ``ros2 launch`` emits on Ctrl-C and when every process has ended.  (A
    launch killed with SIGKILL leaves the folder, named ``prefix...`` in the
    temporary directory.)

    :param prefix: the folder name's start, e.g. ``'corexy_control_'``
    :returns: (the folder's path, [a ``RegisterEventHandler``] to add to the actions)
    """
    from launch.actions import RegisterEventHandler
    from launch.event_handlers import OnShutdown
    folder = tempfile.mkdtemp(prefix=prefix)

    def remove(event: Any, context: Any) -> None:
        shutil.rmtree(folder, ignore_errors=True)
    return folder, [RegisterEventHandler(OnShutdown(on_shutdown=remove))]


def parameters_file(folder: str, name: str, values: Mapping[str, Any]) -> str:
    """
    Write parameters for one node into ``folder`` and return the file's path.

    For a launch_ros ``Node``'s ``parameters=``: a dict there would make
    launch_ros write a ``launch_params_*`` file into the temporary directory
    that nothing removes; this file is in the launch's own folder
    (:func:`launch_folder`), keyed ``/**`` (the file is given to that node only).

    :param folder: the launch's folder
    :param name: the file's name without ``.yaml``, e.g. ``'sim_node'``
    :param values: parameter name -> bool, int, float or str (or a list of one type)
    :raises corexy_sim.errors.ParamsFileError: for a value no ROS parameter can hold
    """
    path = os.path.join(folder, name + '.yaml')
    params.write_params_file(path, values)
    return path


def _markdown(text: str) -> str:
    # <namespace> would be an HTML tag to Markdown, and /** the start of bold text.
    for raw, escaped in (('<', '&lt;'), ('>', '&gt;'), ('*', '\\*'), ('|', '\\|')):
        text = text.replace(raw, escaped)
    return text


def markdown_table(names: Sequence[str] = tuple(ARGUMENTS)) -> str:
    """
    Return the README's table of the shared launch arguments (Markdown).

    :param names: the arguments listed, by default all of :data:`ARGUMENTS`
    """
    rows = ['| argument | default | launch files | meaning |', '|---|---|---|---|']
    for name in names:
        argument = ARGUMENTS[name]
        default = '(required)' if argument.default is None else (
            f'`{argument.default}`' if argument.default else '(empty)')
        files = ', '.join(f'`{f}.launch.py`' for f in argument.launch_files)
        rows.append(f'| `{name}` | {default} | {files} | {_markdown(argument.description)} |')
    return '\n'.join(rows) + '\n'


def recorder(folder: str, namespace: str, topics: Sequence[str], storage: str = 'mcap',
             output: str = '', extra: Sequence[str] = (), **process: Any) -> List[Any]:
    """
    Return ``ros2 bag record`` of ``topics`` with the node's QoS, as one action list.

    The recorder's QoS overrides (:func:`corexy_sim.ros.topics.record_qos_yaml`, a
    deep reliable reader queue on every per-step topic) are written for the
    machine's namespace into ``folder``, the launch's own (:func:`launch_folder`),
    so a namespaced machine is recorded with the same overrides as one at the root.

    :param folder: the launch's folder (the overrides file goes there)
    :param namespace: the machine's namespace ('' for none)
    :param topics: the absolute topic names to record
    :param storage: ``mcap`` or ``sqlite3``
    :param output: the bag's folder ('' for ``ros2 bag record``'s default name)
    :param extra: more ``ros2 bag record`` options, before ``--topics``
    :param process: passed to ``launch.actions.ExecuteProcess`` (``name``, timeouts)
    :returns: [a ``LogInfo`` naming what is recorded, the ``ExecuteProcess``]
    """
    from corexy_sim.ros.topics import record_qos_yaml
    from launch.actions import ExecuteProcess, LogInfo
    qos = os.path.join(folder, 'record_qos.yaml')
    with open(qos, 'w', encoding='utf-8') as f:
        f.write(record_qos_yaml(namespace))
    command = ['ros2', 'bag', 'record', '-s', storage, '--qos-profile-overrides-path', qos,
               '--disable-keyboard-controls']
    if output:
        command += ['-o', output]
    command += list(extra) + ['--topics'] + list(topics)
    return [LogInfo(msg=f'recording {" ".join(topics)} (QoS overrides {qos})'),
            ExecuteProcess(cmd=command, output='screen', **process)]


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
