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

"""sim.launch.py's actions for its arguments, without starting them (needs ROS launch)."""

import importlib.util
import pathlib

import pytest

yaml = pytest.importorskip('yaml', reason='pyyaml')
launch = pytest.importorskip('launch', reason='needs ROS 2 Jazzy launch: .ci/ros_tests.sh')
pytest.importorskip('launch_ros', reason='needs ROS 2 Jazzy launch_ros: .ci/ros_tests.sh')

from corexy_sim.errors import ParameterError  # noqa: E402, I100 (after the skip)
from launch_ros.actions import Node  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHIPPED = ROOT / 'config' / 'corexy_sim.yaml'


@pytest.fixture(autouse=True)
def _temp_dir(tmp_path, monkeypatch):
    # The launch's own folder (launch_folder) is removed at its shutdown, which these tests
    # of the setup alone never reach: make it in the test's folder instead of /tmp.
    import tempfile
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path / 'tmp'))
    (tmp_path / 'tmp').mkdir()


def _launch_module():
    spec = importlib.util.spec_from_file_location('sim_launch', ROOT / 'launch' / 'sim.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# Not named setup: pytest would call a module-level setup() once before the tests, outside
# their fixtures (the control launch's folder then went to /tmp).
def build(**arguments):
    """Return sim.launch.py's actions for launch arguments (the declared defaults for the rest)."""
    module = _launch_module()
    context = launch.LaunchContext()
    for entity in module.generate_launch_description().entities:
        if isinstance(entity, launch.actions.DeclareLaunchArgument):
            context.launch_configurations[entity.name] = str(arguments.get(
                entity.name, ''.join(s.perform(context) for s in entity.default_value)))
    return module._setup(context)


def warnings(actions):
    return [''.join(s.perform(launch.LaunchContext()) for s in a.msg) for a in actions
            if isinstance(a, launch.actions.LogInfo)]


def node(actions):
    [found] = [a for a in actions if isinstance(a, Node)]
    return found


def overrides(actions):
    """
    Return the parameters the launch gives the node after its params file.

    They are in a file the launch wrote into its own folder (``corexy_sim_*``,
    launch_actions.launch_folder), read by rcl's rule.
    """
    from corexy_sim.ros.params_file import load_document, parameters_for_node
    merged = {}
    for entry in node(actions)._Node__parameters:
        assert not isinstance(entry, dict), 'a dict: launch_ros would leave a file in /tmp'
        path = launch.utilities.perform_substitutions(launch.LaunchContext(), entry.param_file)
        if pathlib.Path(path).parent.name.startswith('corexy_sim_'):
            merged.update(parameters_for_node(load_document(path), 'any_node'))
    return merged


def test_a_file_keyed_for_another_node_is_warned_about(tmp_path):
    path = tmp_path / 'old.yaml'
    path.write_text('corexy_sim:\n  ros__parameters:\n    belt_tension_1: 2.0\n')
    [text] = warnings(build(params_file=path, namespace='xy'))
    assert '/xy/corexy_sim' in text and 'corexy_sim' in text and '/**' in text
    assert warnings(build(params_file=path)) == []  # in the root namespace the old key works


def test_the_shipped_file_reaches_any_node():
    assert warnings(build(params_file=SHIPPED, namespace='xy', name='machine_1')) == []


def test_the_frame_gets_the_namespace_as_prefix_unless_tf_is_namespaced(tmp_path):
    # No namespace: the params file's frame_id, untouched.
    assert overrides(build()) == {}
    # A namespace: the node's default frame, prefixed (robot_state_publisher's convention).
    assert overrides(build(namespace='m1')) == {'frame_id': 'm1/corexy_base'}
    assert overrides(build(namespace='/a/m2')) == {'frame_id': 'a/m2/corexy_base'}
    # The file's own frame_id gets the prefix too.
    path = tmp_path / 'frame.yaml'
    path.write_text('/**:\n  ros__parameters:\n    frame_id: plate\n')
    assert overrides(build(params_file=path, namespace='m1')) == {'frame_id': 'm1/plate'}
    assert overrides(build(params_file=path, frame_prefix='lab_')) == {'frame_id': 'lab_plate'}
    # Namespaced TF (Nav2 layout) and an empty prefix keep the frame names.
    assert overrides(build(namespace='m1', namespaced_tf='true')) == {}
    assert overrides(build(namespace='m1', frame_prefix='')) == {}
    assert overrides(build(namespace='m1', frame_prefix='none')) == {}


def test_a_bad_prefix_or_frame_is_refused_with_its_name(tmp_path):
    with pytest.raises(ParameterError, match='frame_prefix.*must not start with /'):
        build(frame_prefix='/m1/')
    path = tmp_path / 'frame.yaml'
    path.write_text('/**:\n  ros__parameters:\n    frame_id: "bad frame"\n')
    with pytest.raises(ParameterError, match='frame_id'):
        build(params_file=path, namespace='m1')


def _respawn(action):
    # ExecuteLocal's private fields (launch has no public getter for them).
    context = launch.LaunchContext()
    value = action._ExecuteLocal__respawn
    flag = value if isinstance(value, bool) else launch.utilities.type_utils.\
        perform_typed_substitution(context, value, bool)
    return flag, action._ExecuteLocal__respawn_delay


def test_respawn_is_off_by_default_and_logged_when_on():
    assert _respawn(node(build()))[0] is False
    actions = build(respawn='true', respawn_delay='0.5')
    assert _respawn(node(actions)) == (True, 0.5)
    handlers = [a for a in actions if isinstance(a, launch.actions.RegisterEventHandler)]
    assert len(handlers) == 2
