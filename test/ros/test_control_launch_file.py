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
control.launch.py's actions for its arguments, without starting them (needs ROS launch).

The launch file's setup function runs in a real launch context; the test reads
the actions it returns: the node's parameters, the URDF handed to
robot_state_publisher (travel limits from the params file), the spawners and
the warnings.  The whole stack running is test_control_launch.py.
"""

import importlib.util
import pathlib
import re

import pytest

yaml = pytest.importorskip('yaml', reason='pyyaml')
launch = pytest.importorskip('launch', reason='needs ROS 2 Jazzy launch: .ci/ros_tests.sh')
pytest.importorskip('launch_ros', reason='needs ROS 2 Jazzy launch_ros: .ci/ros_tests.sh')
pytest.importorskip('xacro', reason='needs the ROS xacro package: .ci/ros_tests.sh')

from launch.actions import LogInfo  # noqa: E402, I100 (after the skip)
from launch_ros.actions import Node  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _temp_dir(tmp_path, monkeypatch):
    # The launch's own folder (launch_folder) is removed at its shutdown, which these tests
    # of the setup alone never reach: make it in the test's folder instead of /tmp.
    import tempfile
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))


def _module():
    spec = importlib.util.spec_from_file_location('control_launch',
                                                  ROOT / 'launch' / 'control.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# Not named setup: pytest would call a module-level setup() once before the tests, outside
# their fixtures (the control launch's folder then went to /tmp).
def build(**arguments):
    """Return the actions of control.launch.py for launch arguments (defaults for the rest)."""
    return build_with(_module(), **arguments)


def build_with(module, **arguments):
    """Return the actions of an already loaded control.launch.py module (see :func:`build`)."""
    context = launch.LaunchContext()
    description = module.generate_launch_description()
    for entity in description.entities:
        if isinstance(entity, launch.actions.DeclareLaunchArgument):
            context.launch_configurations[entity.name] = arguments.get(
                entity.name, ''.join(s.perform(context) for s in entity.default_value))
    return module._setup(context)


def nodes(actions):
    return {(a.node_package, a.node_executable): a for a in actions if isinstance(a, Node)}


def parameters(node):
    """
    Return the parameters the launch itself gives a launch_ros Node.

    They are in files the launch wrote into its own folder (``corexy_control_*``,
    launch_actions.launch_folder), read by rcl's rule; the user's params file
    and controllers file (elsewhere) are skipped.
    """
    from corexy_sim.ros.params_file import load_document, parameters_for_node
    merged = {}
    for entry in node._Node__parameters:
        assert not isinstance(entry, dict), 'a dict: launch_ros would leave a file in /tmp'
        path = launch.utilities.perform_substitutions(launch.LaunchContext(), entry.param_file)
        if pathlib.Path(path).parent.name.startswith('corexy_control_'):
            merged.update(parameters_for_node(load_document(path), 'any_node'))
    return merged


def _plain(value):
    return ''.join(v.perform(launch.LaunchContext()) if hasattr(v, 'perform') else str(v)
                   for v in value)


def _text(value):
    # launch_ros keeps a parameter value as substitutions yielding its YAML text.
    if isinstance(value, (list, tuple)):
        text = ''.join(v.perform(launch.LaunchContext()) if hasattr(v, 'perform') else str(v)
                       for v in value)
        return yaml.safe_load(text)
    return value


def test_the_stack_of_the_defaults():
    found = nodes(build())
    sim = parameters(found[('corexy_sim', 'sim_node')])
    assert {k: _text(v) for k, v in sim.items()} == {
        'frame_id': 'base_link', 'joint_commands_topic': 'sim/joint_commands',
        'joint_states_topic': 'sim/joint_states', 'command_timeout': 0.05,
        'hardware_states_topic': 'sim/hardware_joint_states',
        'hardware_states_rate': 250.0, 'publish_clock': False, 'thread_priority': 50}
    urdf = _text(parameters(found[('robot_state_publisher', 'robot_state_publisher')])[
        'robot_description'])
    # The hardware interface reads the state at the control rate, not every step.
    assert '<ros2_control name="corexy_motors"' in urdf
    assert urdf.count('<param name="joint_states_topic">sim/hardware_joint_states</param>') == 2
    assert ('controller_manager', 'ros2_control_node') in found


def test_the_hardware_state_rate_is_the_controller_managers(tmp_path):
    path = tmp_path / 'c.yaml'
    path.write_text('/**/controller_manager:\n  ros__parameters:\n    update_rate: 100\n')
    sim = parameters(nodes(build(controllers_file=str(path)))[('corexy_sim', 'sim_node')])
    assert _text(sim['hardware_states_rate']) == 100.0
    path.write_text('/**/controller_manager:\n  ros__parameters:\n    foo: 1\n')
    with pytest.raises(RuntimeError, match='update_rate'):
        build(controllers_file=str(path))


def test_thread_priority_reaches_sim_node_or_is_refused_by_name():
    sim = parameters(nodes(build(thread_priority='0'))[('corexy_sim', 'sim_node')])
    assert _text(sim['thread_priority']) == 0
    for bad in ('abc', '-1', '100', '2.5'):
        with pytest.raises(RuntimeError, match='thread_priority'):
            build(thread_priority=bad)


def test_travel_limits_of_the_params_file_reach_the_urdf(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    x_min: -0.2\n    x_max: 0.3\n')
    found = nodes(build(params_file=str(path), namespace='xy', use_sim_time='true'))
    rsp = parameters(found[('robot_state_publisher', 'robot_state_publisher')])
    assert 'lower="-0.2" upper="0.3"' in _text(rsp['robot_description'])
    assert _text(rsp['use_sim_time']) is True
    assert _text(parameters(found[('corexy_sim', 'sim_node')])['publish_clock']) is True


def test_a_params_file_that_misses_the_node_is_warned_about(tmp_path):
    path = tmp_path / 'old.yaml'
    path.write_text('corexy_sim:\n  ros__parameters:\n    x_max: 0.3\n')

    def logs(actions):   # not hardware:=auto's choice, logged every time
        return [a for a in actions if isinstance(a, launch.actions.LogInfo)
                and 'hardware:=auto' not in _plain(a.msg)]

    found = logs(build(params_file=str(path), namespace='xy'))
    assert len(found) == 1
    assert '/xy/corexy_sim' in _plain(found[0].msg)
    assert not logs(build(params_file=str(path)))


def test_the_spawners_and_a_bad_active_controller():
    spawners = [a for a in build(active_controller='joint_trajectory_controller')
                if isinstance(a, Node) and a.node_executable == 'spawner']
    arguments = [[_plain(x) for x in a.cmd[1:]] for a in spawners]
    flat = [' '.join(a) for a in arguments]
    assert any('joint_state_broadcaster joint_trajectory_controller' in f
               and '--inactive' not in f for f in flat), flat
    assert any('effort_controller --inactive' in f for f in flat), flat
    with pytest.raises(RuntimeError, match='active_controller'):
        build(active_controller='pid')


def test_rviz_starts_with_the_shipped_config_or_says_why_not():
    from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
    config = yaml.safe_load((ROOT / 'rviz' / 'corexy.rviz').read_text())
    displays = {d['Class'] for d in config['Visualization Manager']['Displays']}
    assert {'rviz_default_plugins/RobotModel', 'rviz_default_plugins/TF',
            'rviz_default_plugins/MarkerArray'} <= displays
    assert config['Visualization Manager']['Global Options']['Fixed Frame'] == 'base_link'
    actions = build(rviz='true')
    try:
        get_package_share_directory('rviz2')
    except PackageNotFoundError:
        logs = [_plain(a.msg) for a in actions if isinstance(a, launch.actions.LogInfo)]
        assert any('rviz2 is not installed' in text for text in logs), logs
    else:
        assert ('rviz2', 'rviz2') in nodes(actions)


def test_a_namespace_prefixes_every_frame_on_the_shared_tf():
    found = nodes(build(namespace='m1'))
    sim = {k: _text(v) for k, v in parameters(found[('corexy_sim', 'sim_node')]).items()}
    assert sim['frame_id'] == 'm1/base_link'
    rsp_node = found[('robot_state_publisher', 'robot_state_publisher')]
    rsp = parameters(rsp_node)
    # robot_state_publisher prefixes the URDF's links; the URDF keeps their names.
    assert _text(rsp['frame_prefix']) == 'm1/'
    assert '<link name="base_link">' in _text(rsp['robot_description'])
    assert not rsp_node.expanded_remapping_rules
    # The controller managers' diagnostics carry their full names (/m1/controller_manager).
    cm = parameters(found[('controller_manager', 'ros2_control_node')])
    assert _text(cm['diagnostic_updater.use_fqn']) is True
    # joint_state_broadcaster's frame_id, from a second file after the controllers file.
    for spawner in [a for a in build(namespace='m1') if isinstance(a, Node)
                    and a.node_executable == 'spawner']:
        args = [_plain(x) for x in spawner.cmd[1:]]
        files = [args[k + 1] for k, a in enumerate(args) if a == '--param-file']
        assert len(files) == 2 and files[0].endswith('controllers.yaml'), files
        assert yaml.safe_load(pathlib.Path(files[1]).read_text()) == {
            '/**/joint_state_broadcaster': {'ros__parameters': {'frame_id': 'm1/base_link'}}}
    # Without a prefix the broadcaster's default (base_link) is the frame already.
    spawners = [a for a in build() if isinstance(a, Node) and a.node_executable == 'spawner']
    assert all([_plain(x) for x in a.cmd[1:]].count('--param-file') == 1 for a in spawners)


def _remaps(node):
    return [(_plain(a) if not isinstance(a, str) else a, _plain(b) if not isinstance(b, str)
             else b) for a, b in node._Node__remappings]


def test_namespaced_tf_remaps_tf_into_the_namespace_and_keeps_the_frames():
    found = nodes(build(namespace='m2', namespaced_tf='true'))
    sim = {k: _text(v) for k, v in parameters(found[('corexy_sim', 'sim_node')]).items()}
    assert sim['frame_id'] == 'base_link'
    rsp_node = found[('robot_state_publisher', 'robot_state_publisher')]
    assert _text(parameters(rsp_node)['frame_prefix']) in ('', None)
    assert ('/tf', 'tf') in _remaps(rsp_node) and ('/tf_static', 'tf_static') in _remaps(rsp_node)
    # An explicit prefix still applies, with the frame the params file does not set.
    found = nodes(build(namespace='m2', frame_prefix='lab/m2_'))
    sim = {k: _text(v) for k, v in parameters(found[('corexy_sim', 'sim_node')]).items()}
    assert sim['frame_id'] == 'lab/m2_base_link'


def test_a_params_file_sets_the_frame_which_the_urdf_root_follows(tmp_path):
    path = tmp_path / 'frame.yaml'
    path.write_text('/**:\n  ros__parameters:\n    frame_id: plate\n')
    found = nodes(build(params_file=str(path), namespace='m1'))
    sim = {k: _text(v) for k, v in parameters(found[('corexy_sim', 'sim_node')]).items()}
    assert sim['frame_id'] == 'm1/plate'
    urdf = _text(parameters(found[('robot_state_publisher', 'robot_state_publisher')])[
        'robot_description'])
    assert '<link name="plate">' in urdf and '<parent link="plate"/>' in urdf
    assert urdf.count('<parent link="plate"/>') == 3  # gantry_y and both pulleys
    assert 'link="base_link"' not in urdf and 'name="base_link"' not in urdf
    # The node's default frame (the shipped file lists it) means the stack's base_link.
    shipped = ROOT / 'config' / 'corexy_sim.yaml'
    assert yaml.safe_load(shipped.read_text())['/**']['ros__parameters']['frame_id'] == \
        'corexy_base'
    sim = parameters(nodes(build(params_file=str(shipped)))[('corexy_sim', 'sim_node')])
    assert _text(sim['frame_id']) == 'base_link'


def test_a_bad_frame_prefix_is_refused_by_name():
    from corexy_sim.errors import ParameterError
    with pytest.raises(ParameterError, match='frame_prefix'):
        build(namespace='m1', frame_prefix='/m1/')
    with pytest.raises(ParameterError, match='frame_prefix'):
        build(frame_prefix='m 1/')


def test_the_rviz_config_gets_the_machines_frame():
    from corexy_sim.ros.description import rviz_config
    text = (ROOT / 'rviz' / 'corexy.rviz').read_text()
    config = yaml.safe_load(rviz_config(text, 'm1/base_link'))
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'm1/base_link'
    grid = [d for d in manager['Displays'] if d['Class'] == 'rviz_default_plugins/Grid']
    assert grid[0]['Reference Frame'] == 'm1/base_link'
    settings = [line for line in rviz_config(text, 'm1/base_link').splitlines()
                if not line.lstrip().startswith('#')]
    assert not [line for line in settings if 'base_link' in line.replace('m1/base_link', '')]


def _process_handlers(actions):
    # The respawn notices (OnProcessExit, OnProcessStart); the launch's OnShutdown handler,
    # which removes its temporary folder, is always there and not one of them.
    kinds = (launch.event_handlers.OnProcessExit, launch.event_handlers.OnProcessStart)
    return [a for a in actions if isinstance(a, launch.actions.RegisterEventHandler)
            and isinstance(a.event_handler, kinds)]


def test_respawn_restarts_sim_node_and_logs_it():
    actions = build()
    sim = nodes(actions)[('corexy_sim', 'sim_node')]
    assert sim._ExecuteLocal__respawn is False
    assert _process_handlers(actions) == []
    actions = build(respawn='true', respawn_delay='1.5')
    sim = nodes(actions)[('corexy_sim', 'sim_node')]
    assert sim._ExecuteLocal__respawn is True and sim._ExecuteLocal__respawn_delay == 1.5
    assert len(_process_handlers(actions)) == 2


def test_hardware_mock_starts_no_node_and_puts_the_mock_in_the_urdf():
    found = nodes(build(hardware='mock'))
    assert ('corexy_sim', 'sim_node') not in found
    assert ('controller_manager', 'ros2_control_node') in found
    urdf = _text(parameters(found[('robot_state_publisher', 'robot_state_publisher')])[
        'robot_description'])
    assert urdf.count('<plugin>mock_components/GenericSystem</plugin>') == 2
    assert '<plugin>joint_state_topic_hardware_interface' not in urdf
    with pytest.raises(RuntimeError, match='hardware'):
        build(hardware='gazebo')


def test_hardware_polled_puts_the_polled_component_in_the_urdf_or_says_what_to_build():
    if not _module()._polled_installed():
        with pytest.raises(RuntimeError, match=r'hardware:=polled needs the corexy_sim_hardware'
                                               r' package.*colcon build'):
            build(hardware='polled')
        return
    found = nodes(build(hardware='polled'))
    assert ('corexy_sim', 'sim_node') in found
    urdf = _text(parameters(found[('robot_state_publisher', 'robot_state_publisher')])[
        'robot_description'])
    assert urdf.count('<plugin>corexy_sim_hardware/PolledTopicSystem</plugin>') == 2
    assert '<plugin>joint_state_topic_hardware_interface' not in urdf


def test_hardware_auto_is_polled_where_it_is_installed_and_says_which(monkeypatch):
    def plugins(actions):
        urdf = _text(parameters(nodes(actions)[('robot_state_publisher',
                                                'robot_state_publisher')])['robot_description'])
        return set(re.findall(r'<plugin>([^<]+)</plugin>', urdf))

    def said(actions):
        return [_plain(a.msg) for a in actions if isinstance(a, LogInfo)
                and 'hardware:=auto' in _plain(a.msg)]

    module = _module()
    for installed, plugin in ((True, 'corexy_sim_hardware/PolledTopicSystem'),
                              (False, 'joint_state_topic_hardware_interface/'
                                      'JointStateTopicSystem')):
        monkeypatch.setattr(module, '_polled_installed', lambda: installed)
        actions = build_with(module)
        assert plugins(actions) == {plugin}
        assert len(said(actions)) == 1 and plugin.split('/')[1] in said(actions)[0]
    assert 'colcon build --base-paths src src/corexy_sim/hardware' in said(actions)[0]


def test_stack_cpus_pins_the_three_processes_or_is_refused_by_name():
    def prefix(node):
        # launch_ros's default prefix is the launch-prefix configuration, '' when unset.
        return _plain(node.process_description.prefix)

    stack = (('corexy_sim', 'sim_node'), ('controller_manager', 'ros2_control_node'),
             ('robot_state_publisher', 'robot_state_publisher'))
    pinned = nodes(build(stack_cpus='0-1'))
    for key, node in pinned.items():
        assert prefix(node) == ('taskset -c 0-1' if key in stack else ''), key
    for key, node in nodes(build()).items():
        assert prefix(node) == '', key
    for bad in ('x', '1;rm', '-1', '1,'):
        with pytest.raises(RuntimeError, match='stack_cpus'):
            build(stack_cpus=bad)
