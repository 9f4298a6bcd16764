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
The files a launch writes for its processes are gone when it ends.

``control.launch.py namespace:=m1`` writes the nodes' parameters and
joint_state_broadcaster's frame into params files (and, with ``rviz:=true``, an
RViz copy), ``sim.launch.py namespace:=m1`` the node's prefixed frame,
``record.launch.py`` and ``identify.launch.py`` the recorder's QoS overrides.  Each is run with
``ros2 launch`` and its own empty ``TMPDIR``: the file must appear there while
the launch runs, and the folder must be empty again after Ctrl-C.  An
in-process ``LaunchService`` checks the same for :func:`launch_folder` when the
launch ends by itself (idle).  Needs ROS 2 and the built, sourced package
(.ci/ros_tests.sh); the control and record cases skip where their packages are
missing.
"""

import os
import shutil
import signal
import subprocess
import time

import pytest

_WHY = ('needs ROS 2 Jazzy (ros2 launch; the ros2_control stack and xacro for control.launch.py, '
        'ros2bag for record.launch.py) and the built, sourced package: .ci/ros_tests.sh')
launch = pytest.importorskip('launch', reason=_WHY)
pytest.importorskip('launch_ros', reason=_WHY)
if shutil.which('ros2') is None:
    pytest.skip(_WHY, allow_module_level=True)

from corexy_sim.ros.launch_actions import launch_folder  # noqa: E402, I100 (after the skip)


def files_under(folder):
    """Return every file and folder below ``folder`` (relative paths)."""
    found = []
    for root, dirs, names in os.walk(folder):
        found += [os.path.relpath(os.path.join(root, n), folder) for n in dirs + names]
    return sorted(found)


def run_until_written(arguments, tmp, expected, tmp_path, timeout=60.0):
    """
    Run ``ros2 launch corexy_sim ARGS`` with ``TMPDIR=tmp`` until ``expected`` is in it; Ctrl-C.

    :returns: the files below ``tmp`` while the launch ran, and after it ended
    """
    env = dict(os.environ, TMPDIR=str(tmp))
    log = open(tmp_path / 'launch.log', 'w')
    process = subprocess.Popen(['ros2', 'launch', 'corexy_sim'] + arguments, env=env,
                               stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and process.poll() is None:
            running = files_under(tmp)
            if any(f.endswith(expected) for f in running):
                break
            time.sleep(0.2)
        # The processes have started by now or are starting: a Ctrl-C at any point of a
        # launch must leave nothing behind.
        time.sleep(2.0)
        process.send_signal(signal.SIGINT)
        process.wait(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        log.close()
    return running, files_under(tmp), (tmp_path / 'launch.log').read_text()


#: launch file, its arguments, a file it writes in its folder, what it needs installed.
LAUNCHES = {
    'control': (['control.launch.py', 'namespace:=tmpcheck', 'rviz:=true'],
                'joint_state_broadcaster.yaml', ('xacro', 'controller_manager')),
    'record': (['record.launch.py', 'namespace:=tmpcheck'], 'record_qos.yaml', ('ros2bag',)),
    # No command bag: the recorder and the node start, the play fails, the launch ends.
    'identify': (['identify.launch.py', 'namespace:=tmpcheck', 'bag:=no_such_bag',
                  'lockstep:=true'], 'record_qos.yaml', ('ros2bag',)),
    'sim': (['sim.launch.py', 'namespace:=tmpcheck'], 'sim_node.yaml', ()),
}


@pytest.mark.parametrize('which', sorted(LAUNCHES))
def test_a_launch_leaves_no_file_in_the_temp_dir(which, tmp_path):
    arguments, expected, needs = LAUNCHES[which]
    for module in needs:
        pytest.importorskip(module, reason=_WHY)
    if which == 'record':
        arguments = arguments + [f'output:={tmp_path / "bag"}']
    if which == 'identify':
        arguments = arguments + [f'out:={tmp_path / "rec"}']
    tmp = tmp_path / 'tmp'
    tmp.mkdir()
    running, after, log = run_until_written(arguments, tmp, expected, tmp_path)
    assert any(f.endswith(expected) for f in running), (running, log[-3000:])
    # Nothing at all: neither the launch's own files nor launch_ros's launch_params_*.
    assert after == [], log[-3000:]


def test_a_launch_folder_is_removed_when_the_launch_ends_by_itself(tmp_path, monkeypatch):
    import tempfile
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    seen = []

    def setup(context):
        folder, cleanup = launch_folder('corexy_test_')
        with open(os.path.join(folder, 'a.yaml'), 'w', encoding='utf-8') as f:
            f.write('x: 1\n')
        seen.append(files_under(tmp_path))
        return cleanup
    service = launch.LaunchService()
    service.include_launch_description(launch.LaunchDescription(
        [launch.actions.OpaqueFunction(function=setup)]))
    assert service.run() == 0
    [during] = seen
    assert len(during) == 2 and during[0].startswith('corexy_test_'), during
    assert files_under(tmp_path) == []
