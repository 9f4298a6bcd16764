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


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            return proc.communicate(timeout=15)[0]
        except subprocess.TimeoutExpired:
            proc.kill()
    return proc.communicate()[0]


def test_node_and_controller_work_under_enforce(tmp_path, monkeypatch):
    rclpy = pytest.importorskip('rclpy', reason='needs ROS 2 Jazzy: .ci/ros_tests.sh')
    if not _ros2_security_available():
        pytest.skip('needs the ros2 CLI with sros2 (ros2 security)')
    if shutil.which('sim_node') is None and subprocess.run(
            ['ros2', 'pkg', 'prefix', 'corexy_sim'], capture_output=True).returncode != 0:
        pytest.skip('needs the built and sourced package: .ci/ros_tests.sh')
    keys = tmp_path / 'keys'
    for command in (['create_keystore', str(keys)],
                    ['generate_artifacts', '-k', str(keys), '-p', str(POLICY)]):
        result = subprocess.run(['ros2', 'security', *command], capture_output=True, text=True)
        assert result.returncode == 0, result.stdout + result.stderr
    # The permissions are for the domain set now (ros_tests.sh: ROS_DOMAIN_ID=77).
    domain = os.environ.get('ROS_DOMAIN_ID', '0')
    permissions = (keys / 'enclaves' / 'corexy_sim' / 'permissions.xml').read_text()
    assert f'<id>{domain}</id>' in permissions
    secure = {'ROS_SECURITY_KEYSTORE': str(keys), 'ROS_SECURITY_ENABLE': 'true',
              'ROS_SECURITY_STRATEGY': 'Enforce'}
    env = dict(os.environ, **secure)
    sim = subprocess.Popen(['ros2', 'run', 'corexy_sim', 'sim_node', '--ros-args',
                            '--enclave', security.SIM_ENCLAVE], env=env, text=True,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    controller = subprocess.Popen(
        ['ros2', 'run', 'corexy_sim', 'p_controller', '--ros-args', '--enclave',
         security.CONTROLLER_ENCLAVE, '-p', f'goal_x:={GOAL_X}', '-p', 'goal_y:=0.0'],
        env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    for name, value in secure.items():
        monkeypatch.setenv(name, value)
    from geometry_msgs.msg import PoseStamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from ros_helpers import wait_for
    from std_msgs.msg import Float64MultiArray
    context = Context()
    rclpy.init(context=context, args=['--ros-args', '--enclave', security.CONTROLLER_ENCLAVE])
    outputs = ('', '')
    try:
        # A participant with only what the controller's enclave grants: no
        # parameter or type description services of its own.
        observer = rclpy.create_node(
            'corexy_observer', context=context, start_parameter_services=False,
            parameter_overrides=[Parameter('start_type_description_service', value=False)])
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(observer)
        poses = []
        observer.create_subscription(PoseStamped, 'collar/pose', poses.append, 10)
        reached = wait_for(executor, lambda: poses and abs(poses[-1].pose.position.x - GOAL_X)
                           < 2e-3, timeout=30.0)
        # Enforced: the controller's enclave does not grant publishing the sim's outputs.
        with pytest.raises(Exception, match='(?i)publisher|permission|denied|fail'):
            observer.create_publisher(Float64MultiArray, 'dead_zone', 10)
        executor.shutdown()
        observer.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        outputs = (_stop(controller), _stop(sim))
    assert reached, 'the collar did not reach the goal under Enforce:\n' + '\n'.join(outputs)
    assert sim.returncode == 0 and controller.returncode == 0, '\n'.join(outputs)
