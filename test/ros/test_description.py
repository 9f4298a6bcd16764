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
The URDF and its arguments: rcl's parameter-file keys, the xacro expansion, the kinematics.

The key matching and the xacro arguments need nothing but Python; the URDF
tests need the ROS ``xacro`` package (skipped without it) and check the
expanded file against the machine: the chain base_link -> gantry -> collar
puts the collar at (collar_x, gantry_y), the pulley limits are the travel
limits through theta = (x +- y) / r, and the ``<ros2_control>`` blocks make
JointStateTopicSystem publish commands that the node accepts.
"""

import math
import pathlib
import xml.etree.ElementTree as ElementTree

from corexy_sim.errors import ParamsFileError
from corexy_sim.ros.description import node_parameters, robot_description, xacro_arguments
from corexy_sim.ros.joints import AXIS_JOINTS, joint_command_voltages, JOINT_NAMES, MOTOR_JOINTS
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
XACRO = ROOT / 'urdf' / 'corexy.urdf.xacro'
PLUGIN = 'joint_state_topic_hardware_interface/JointStateTopicSystem'


def section(**values):
    return {'ros__parameters': values}


@pytest.mark.parametrize('key, namespace, matches', [
    ('corexy_sim', '', True), ('corexy_sim', 'xy', False), ('/corexy_sim', 'xy', False),
    ('/xy/corexy_sim', 'xy', True), ('/xy/corexy_sim', '', False),
    ('/**', 'xy', True), ('/**', '', True), ('/**/corexy_sim', 'a/b', True),
    ('/**/corexy_sim', '', True), ('/*/corexy_sim', 'xy', True), ('/*/corexy_sim', 'a/b', False),
    ('/*/corexy_sim', '', False), ('/xy/*', 'xy', True), ('/**/other', 'xy', False),
])
def test_keys_match_as_in_rcl(key, namespace, matches):
    got = node_parameters({key: section(x_max=0.2)}, 'corexy_sim', namespace)
    assert got == ({'x_max': 0.2} if matches else {})


def test_later_sections_win_and_other_nodes_are_ignored():
    document = {'/**': section(x_max=0.1, y_max=0.1), 'corexy_sim': section(x_max=0.3),
                'other_node': section(x_max=5.0)}
    assert node_parameters(document, 'corexy_sim') == {'x_max': 0.3, 'y_max': 0.1}


@pytest.mark.parametrize('entry', [{'not_a_node': 5}, {'no_params': {'x': 1}}])
def test_an_entry_rcl_refuses_is_an_error_not_ignored(entry):
    # rcl refuses the whole file (the node would not start): say so before launching.
    with pytest.raises(ParamsFileError):
        node_parameters({'/**': section(x_max=0.1), **entry}, 'corexy_sim')


def test_xacro_arguments_default_and_infinite():
    args = xacro_arguments({'x_max': 0.2, 'y_min': -math.inf, 'supply_voltage': 12})
    assert args == {'x_min': '-inf', 'x_max': '0.2', 'y_min': '-inf', 'y_max': 'inf',
                    'pulley_radius': '0.05', 'supply_voltage': '12.0', 'initial_x': '0.0',
                    'initial_y': '0.0'}
    assert xacro_arguments({'initial_x': 0.1, 'initial_y': -2})['initial_y'] == '-2.0'
    args = xacro_arguments({}, 'sim/joint_commands', 'sim/joint_states')
    assert args['joint_commands_topic'] == 'sim/joint_commands'
    assert args['joint_states_topic'] == 'sim/joint_states'


def test_the_shipped_config_gives_the_defaults():
    yaml = pytest.importorskip('yaml', reason='pyyaml')
    document = yaml.safe_load((ROOT / 'config' / 'corexy_sim.yaml').read_text())
    args = xacro_arguments(node_parameters(document, 'corexy_sim'))
    assert (args['x_min'], args['x_max'], args['pulley_radius']) == ('-inf', 'inf', '0.05')


# -- the expanded URDF (needs the ROS xacro package) -------------------------------------

def urdf(**arguments):
    pytest.importorskip('xacro', reason='the ROS xacro package (source ROS 2 Jazzy)')
    return ElementTree.fromstring(robot_description(str(XACRO), arguments))


def joints(robot):
    return {j.get('name'): j for j in robot.findall('joint')}


def origin(joint):
    element = joint.find('origin')
    return np.array([float(v) for v in element.get('xyz').split()])


def test_chain_puts_the_collar_at_collar_x_gantry_y():
    robot = urdf(x_min='-0.2', x_max='0.3', y_min='-0.1', y_max='0.15')
    j = joints(robot)
    assert set(j) == set(JOINT_NAMES)
    assert (j['gantry_y'].find('parent').get('link'), j['gantry_y'].find('child').get('link'),
            j['collar_x'].find('parent').get('link'), j['collar_x'].find('child').get('link')) \
        == ('base_link', 'gantry', 'gantry', 'collar')
    assert j['gantry_y'].get('type') == j['collar_x'].get('type') == 'prismatic'
    for q_x, q_y in ((0.0, 0.0), (0.12, -0.07), (-0.2, 0.15)):
        # Pure translations along the joint axes (no rotation in either origin).
        collar = (origin(j['gantry_y']) + q_y * np.array(
            [float(v) for v in j['gantry_y'].find('axis').get('xyz').split()])
            + origin(j['collar_x']) + q_x * np.array(
            [float(v) for v in j['collar_x'].find('axis').get('xyz').split()]))
        np.testing.assert_allclose(collar, [q_x, q_y, 0.0], atol=1e-15)
    limit = j['collar_x'].find('limit')
    assert (float(limit.get('lower')), float(limit.get('upper'))) == (-0.2, 0.3)
    limit = j['gantry_y'].find('limit')
    assert (float(limit.get('lower')), float(limit.get('upper'))) == (-0.1, 0.15)


def test_pulley_limits_are_the_travel_limits_in_motor_angles():
    r = 0.04
    robot = urdf(x_min='-0.2', x_max='0.3', y_min='-0.1', y_max='0.15', pulley_radius=str(r),
                 supply_voltage='12.0')
    j = joints(robot)
    corners = [(x, y) for x in (-0.2, 0.3) for y in (-0.1, 0.15)]
    for name, sign in (('motor_1', 1.0), ('motor_2', -1.0)):
        # Revolute, not continuous: JTC would wrap a continuous joint's error.
        assert j[name].get('type') == 'revolute'
        angles = [(x + sign * y) / r for x, y in corners]
        limit = j[name].find('limit')
        assert float(limit.get('lower')) == pytest.approx(min(angles))
        assert float(limit.get('upper')) == pytest.approx(max(angles))
        assert float(limit.get('effort')) == 12.0


def test_infinite_travel_gives_finite_urdf_numbers():
    robot = urdf()  # the xacro defaults: the node's infinite limits
    for joint in robot.findall('joint'):
        limit = joint.find('limit')
        for key in ('lower', 'upper'):
            assert math.isfinite(float(limit.get(key))), joint.get('name')
    limit = joints(robot)['collar_x'].find('limit')
    assert float(limit.get('upper')) == 1000.0


def _blocks(robot):
    return {block.get('name'): block for block in robot.findall('ros2_control')}


def test_ros2_control_blocks_use_the_topic_system_and_the_node_topics():
    robot = urdf(joint_commands_topic='a/cmd', joint_states_topic='a/js', supply_voltage='20')
    blocks = _blocks(robot)
    assert set(blocks) == {'corexy_motors', 'corexy_axes'}
    for block in blocks.values():
        hardware = block.find('hardware')
        assert hardware.find('plugin').text == PLUGIN
        params = {p.get('name'): p.text for p in hardware.findall('param')}
        assert params['joint_states_topic'] == 'a/js'
    motors = blocks['corexy_motors']
    params = {p.get('name'): p.text for p in motors.find('hardware').findall('param')}
    assert params['joint_commands_topic'] == 'a/cmd'
    assert params['trigger_joint_command_threshold'] == '-1'
    for joint in motors.findall('joint'):
        (command,) = joint.findall('command_interface')
        assert joint.find('state_interface').find('param').text == '0.0'  # theta at (0, 0)
        assert command.get('name') == 'effort'
        limits = {p.get('name'): float(p.text) for p in command.findall('param')}
        assert limits == {'min': -20.0, 'max': 20.0, 'initial_value': 0.0}
        # JointStateTopicSystem (PR #118): a state interface of the same name.
        assert [s.get('name') for s in joint.findall('state_interface')] == [
            'position', 'velocity', 'effort']
    for joint in blocks['corexy_axes'].findall('joint'):
        assert joint.findall('command_interface') == []
        # effort: the motors' belt force along the axis [N], finite like every state.
        assert [s.get('name') for s in joint.findall('state_interface')] == [
            'position', 'velocity', 'effort']
    assert [j.get('name') for j in motors.findall('joint')] == list(MOTOR_JOINTS)
    assert [j.get('name') for j in blocks['corexy_axes'].findall('joint')] == list(AXIS_JOINTS)


@pytest.mark.parametrize('hardware,plugin', [
    ('mock', 'mock_components/GenericSystem'),
    ('polled', 'corexy_sim_hardware/PolledTopicSystem')])
def test_another_hardware_changes_only_the_plugin_of_both_blocks(hardware, plugin):
    shipped, other = _blocks(urdf()), _blocks(urdf(hardware=hardware))
    assert set(other) == set(shipped)
    for name, block in other.items():
        assert block.find('hardware').find('plugin').text == plugin
        # The same topics and thresholds (the mock ignores them).
        assert [(p.get('name'), p.text) for p in block.find('hardware').findall('param')] == \
            [(p.get('name'), p.text) for p in shipped[name].find('hardware').findall('param')]
        # The same joints and interfaces: the controllers load as they do on the node.
        assert [(j.get('name'), [(i.tag, i.get('name')) for i in j]) for j in
                block.findall('joint')] == [(j.get('name'), [(i.tag, i.get('name')) for i in j])
                                            for j in shipped[name].findall('joint')]


class _Command:
    """A JointState command as JointStateTopicSystem::write() builds it from its block."""

    def __init__(self, block, efforts):
        self.name, self.position, self.velocity, self.effort = [], [], [], []
        for joint in block.findall('joint'):
            # write() pushes every joint's name, and one value per command interface.
            self.name.append(joint.get('name'))
            for command in joint.findall('command_interface'):
                getattr(self, command.get('name')).append(efforts[joint.get('name')])


def test_the_plugins_commands_from_the_motor_block_are_accepted_by_the_node():
    blocks = _blocks(urdf())
    msg = _Command(blocks['corexy_motors'], {'motor_1': 3.0, 'motor_2': -1.0})
    assert joint_command_voltages(msg, (0.0, 0.0)) == ((3.0, -1.0), None)
    # One block with all four joints would send 4 names and 2 efforts: misaligned.
    merged = ElementTree.Element('ros2_control')
    for block in blocks.values():
        merged.extend(block.findall('joint'))
    voltages, reason = joint_command_voltages(
        _Command(merged, {'motor_1': 3.0, 'motor_2': -1.0}), (0.0, 0.0))
    assert voltages is None and reason is not None


def test_position_states_start_where_the_node_starts_the_collar():
    robot = urdf(initial_x='0.03', initial_y='-0.01', pulley_radius='0.05')
    initial = {}
    for block in _blocks(robot).values():
        for joint in block.findall('joint'):
            state = joint.find('state_interface')
            assert state.get('name') == 'position'
            initial[joint.get('name')] = float(state.find('param').text)
    # theta = (x +- y) / r (the device's reset), and the axes themselves.
    assert initial == pytest.approx({'motor_1': 0.4, 'motor_2': 0.8, 'gantry_y': -0.01,
                                     'collar_x': 0.03})
