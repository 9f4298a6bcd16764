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

"""sim.launch.py warns about a params file that cannot reach the node (needs ROS launch)."""

import importlib.util
import pathlib

import pytest

launch = pytest.importorskip('launch', reason='needs ROS 2 Jazzy launch: .ci/ros_tests.sh')
pytest.importorskip('launch_ros', reason='needs ROS 2 Jazzy launch_ros: .ci/ros_tests.sh')

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _launch_module():
    spec = importlib.util.spec_from_file_location('sim_launch', ROOT / 'launch' / 'sim.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _check(params_file, namespace, name='corexy_sim'):
    context = launch.LaunchContext()
    context.launch_configurations.update(
        {'params_file': str(params_file), 'namespace': namespace, 'name': name})
    return _launch_module()._check_params_file(context)


def test_a_file_keyed_for_another_node_is_warned_about(tmp_path):
    path = tmp_path / 'old.yaml'
    path.write_text('corexy_sim:\n  ros__parameters:\n    belt_tension_1: 2.0\n')
    actions = _check(path, 'xy')
    assert len(actions) == 1
    text = ''.join(s.perform(launch.LaunchContext()) for s in actions[0].msg)
    assert '/xy/corexy_sim' in text and 'corexy_sim' in text and '/**' in text
    assert _check(path, '') == []  # in the root namespace the old key still works


def test_the_shipped_file_reaches_any_node():
    shipped = ROOT / 'config' / 'corexy_sim.yaml'
    assert _check(shipped, 'xy', 'machine_1') == []
