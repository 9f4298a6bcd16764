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
``ros2 launch corexy_sim X.launch.py --show-args`` of the installed launch files.

The shared arguments are declared once, in ``corexy_sim/ros/launch_actions.py``;
every launch file must still offer the arguments and defaults it offered before
(the lists below were written out from ``--show-args`` of the launch files
before the move), each shared argument with its one description.  Needs ROS 2
and the built, sourced package (.ci/ros_tests.sh).
"""

import re
import shutil
import subprocess

import pytest

_WHY = 'needs ROS 2 Jazzy (ros2 launch) and the built, sourced package: .ci/ros_tests.sh'
pytest.importorskip('launch', reason=_WHY)
pytest.importorskip('ros2launch', reason=_WHY)
if shutil.which('ros2') is None:
    pytest.skip(_WHY, allow_module_level=True)

from ament_index_python.packages import (get_package_share_directory,  # noqa: E402, I100
                                         PackageNotFoundError)
from corexy_sim.ros.launch_actions import ARGUMENTS  # noqa: E402

try:
    SHARE = get_package_share_directory('corexy_sim')
except PackageNotFoundError:
    pytest.skip(_WHY, allow_module_level=True)

#: No default: the argument must be given.
REQUIRED = None
#: (name, default) of every argument, in order, as --show-args listed them before the
#: shared ones moved to launch_actions.py; '<share>' is the installed package's share folder.
_FLEET = [('frame_prefix', 'auto'), ('namespaced_tf', 'false'), ('respawn', 'false'),
          ('respawn_delay', '2.0')]
BEFORE = {
    'sim.launch.py': [
        ('params_file', '<share>/config/corexy_sim.yaml'), ('namespace', ''),
        ('name', 'corexy_sim'), ('log_level', 'info')] + _FLEET,
    'control.launch.py': [
        ('params_file', '<share>/config/corexy_sim.yaml'),
        ('controllers_file', '<share>/config/controllers.yaml'), ('namespace', ''),
        ('name', 'corexy_sim'), ('use_sim_time', 'false'), ('command_timeout', '0.05'),
        # Added after the move: sim_node's SCHED_FIFO priority under the stack.
        ('thread_priority', '50'),
        ('active_controller', 'effort_controller'), ('rviz', 'false'),
        # Added by issue 16: the component (auto: PolledTopicSystem where it is built) or
        # ros2_control's mock instead of the node (the CPU floor).
        ('hardware', 'auto'), ('stack_cpus', ''),
        ('log_level', 'info')] + _FLEET,
    'record.launch.py': [
        ('namespace', ''), ('stack', 'false'), ('output', ''), ('storage', 'mcap')],
    'identify.launch.py': [
        ('bag', REQUIRED), ('out', REQUIRED),
        ('params_file', '<share>/config/corexy_sim.yaml'), ('namespace', ''),
        ('play_delay', '3.0'), ('tail', '1.0'), ('lockstep', 'false'),
        ('lockstep_steps', '1'), ('rate', '1.0')],
}
_DEFAULT = re.compile(r"\s*\(default: '(.*)'\)")


def show_args(launch_file):
    """Return [(name, description, default or None)] as ``ros2 launch --show-args`` prints."""
    done = subprocess.run(['ros2', 'launch', 'corexy_sim', launch_file, '--show-args'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    # Each argument: "    'name':", its description, and "(default: 'value')" if it has one.
    arguments = []
    for block in re.split(r"^    '", done.stdout, flags=re.M)[1:]:
        head, description, *rest = block.rstrip('\n').split('\n')
        defaults = [m.group(1) for m in map(_DEFAULT.fullmatch, rest) if m]
        arguments.append((head[:head.index("':")], description.strip(),
                          defaults[0] if defaults else None))
    assert arguments, done.stdout
    return arguments


@pytest.mark.parametrize('launch_file', sorted(BEFORE))
def test_the_arguments_and_defaults_are_those_before_the_move(launch_file):
    arguments = show_args(launch_file)
    expected = [(name, None if default is None else default.replace('<share>', SHARE))
                for name, default in BEFORE[launch_file]]
    assert [(name, default) for name, _, default in arguments] == expected


@pytest.mark.parametrize('launch_file', sorted(BEFORE))
def test_each_shared_argument_has_its_one_description(launch_file):
    stem = launch_file[:-len('.launch.py')]
    arguments = {name: description for name, description, _ in show_args(launch_file)}
    shared = {name for name in arguments if name in ARGUMENTS}
    # The README's table says which launch files take each shared argument.
    assert shared == {name for name, a in ARGUMENTS.items() if stem in a.launch_files}
    for name in shared:
        assert arguments[name] == ARGUMENTS[name].description, name
