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
The shipped SROS2 policy: generated from the tables, and enough under Enforce.

The first test needs nothing; the second makes a keystore and the enclaves of
``security/corexy_sim.policy.xml`` with the real ``ros2 security`` (sros2),
runs the installed sim_node and p_controller in them with
``ROS_SECURITY_STRATEGY=Enforce`` and watches the collar reach the
controller's goal from a third participant in the controller's enclave, which
is then refused a publisher the policy does not grant.
"""

import os
import pathlib
import shutil
import signal
import subprocess

from corexy_sim.ros import security
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
POLICY = ROOT / 'security' / 'corexy_sim.policy.xml'
GOAL_X = 0.03


def test_shipped_policy_is_the_generated_one():
    assert POLICY.read_text(encoding='utf-8') == security.policy_xml(), (
        'regenerate: python3 -m corexy_sim.ros.security > security/corexy_sim.policy.xml')
    namespaced = security.policy_xml('/xy')
    assert 'ns="/xy"' in namespaced and 'ns="/"' not in namespaced


def _ros2_security_available():
    if shutil.which('ros2') is None:
        return False
    result = subprocess.run(['ros2', 'security', '--help'], capture_output=True, text=True)
    return result.returncode == 0


#: The observer: a participant in the controller's enclave with nothing of its own but
#: what that enclave grants (no parameter or type description services).  It runs in a
#: process of its own: Cyclone DDS keeps one domain per process, so a secure participant
#: cannot share a process with the other tests' plain ones.
OBSERVER = """
import sys, time
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Float64MultiArray
goal, enclave = float(sys.argv[1]), sys.argv[2]
context = Context()
rclpy.init(context=context, args=['--ros-args', '--enclave', enclave])
node = rclpy.create_node('corexy_observer', context=context, start_parameter_services=False,
                         parameter_overrides=[Parameter('start_type_description_service',
                                                        value=False)])
executor = SingleThreadedExecutor(context=context)
executor.add_node(node)
poses = []
node.create_subscription(PoseStamped, 'collar/pose', poses.append, 10)
deadline = time.monotonic() + 30.0
while time.monotonic() < deadline:
    executor.spin_once(timeout_sec=0.05)
    if poses and abs(poses[-1].pose.position.x - goal) < 2e-3:
        break
print('poses', len(poses), poses[-1].pose.position.x if poses else 'none', flush=True)
try:
    node.create_publisher(Float64MultiArray, 'dead_zone', 10)
    print('publisher granted', flush=True)
except RuntimeError as error:  # rclpy.RCLError
    print('publisher refused:', error, flush=True)
rclpy.try_shutdown(context=context)
"""


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _executable(name):
    prefix = subprocess.run(['ros2', 'pkg', 'prefix', 'corexy_sim'], capture_output=True,
                            text=True)
    if prefix.returncode != 0:
        pytest.skip('needs the built and sourced package: .ci/ros_tests.sh')
    return str(pathlib.Path(prefix.stdout.strip()) / 'lib' / 'corexy_sim' / name)


def test_node_and_controller_work_under_enforce(tmp_path):
    import sys
    pytest.importorskip('rclpy', reason='needs ROS 2 Jazzy: .ci/ros_tests.sh')
    if not _ros2_security_available():
        pytest.skip('needs the ros2 CLI with sros2 (ros2 security)')
    sim_node, p_controller = _executable('sim_node'), _executable('p_controller')
    keys = tmp_path / 'keys'
    for command in (['create_keystore', str(keys)],
                    ['generate_artifacts', '-k', str(keys), '-p', str(POLICY)]):
        result = subprocess.run(['ros2', 'security', *command], capture_output=True, text=True)
        assert result.returncode == 0, result.stdout + result.stderr
    # The permissions are for the domain set now (ros_tests.sh: ROS_DOMAIN_ID=77).
    domain = os.environ.get('ROS_DOMAIN_ID', '0')
    permissions = (keys / 'enclaves' / 'corexy_sim' / 'permissions.xml').read_text()
    assert f'<id>{domain}</id>' in permissions
    env = dict(os.environ, ROS_SECURITY_KEYSTORE=str(keys), ROS_SECURITY_ENABLE='true',
               ROS_SECURITY_STRATEGY='Enforce')
    logs = {name: open(tmp_path / f'{name}.log', 'w') for name in ('sim', 'controller')}
    sim = subprocess.Popen([sim_node, '--ros-args', '--enclave', security.SIM_ENCLAVE],
                           env=env, stdout=logs['sim'], stderr=subprocess.STDOUT)
    controller = subprocess.Popen(
        [p_controller, '--ros-args', '--enclave', security.CONTROLLER_ENCLAVE,
         '-p', f'goal_x:={GOAL_X}', '-p', 'goal_y:=0.0'],
        env=env, stdout=logs['controller'], stderr=subprocess.STDOUT)
    try:
        observer = subprocess.run(
            [sys.executable, '-c', OBSERVER, str(GOAL_X), security.CONTROLLER_ENCLAVE],
            env=env, capture_output=True, text=True, timeout=90)
    finally:
        _stop(controller)
        _stop(sim)
        for log in logs.values():
            log.close()
    text = '\n'.join([observer.stdout, observer.stderr]
                     + [(tmp_path / f'{n}.log').read_text() for n in logs])
    poses = observer.stdout.split('publisher')[0].split()
    assert poses[0] == 'poses' and int(poses[1]) > 0, text
    assert abs(float(poses[2]) - GOAL_X) < 2e-3, 'the collar did not reach the goal:\n' + text
    # Enforced: the controller's enclave does not grant publishing the sim's outputs.
    assert 'publisher refused: Failed to create publisher' in observer.stdout, text
    assert sim.returncode == 0 and controller.returncode == 0, text
