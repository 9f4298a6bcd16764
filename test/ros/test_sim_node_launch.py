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
The installed sim_node as a process, driven over ROS (launch_testing).

Run with ``launch_test test/ros/test_sim_node_launch.py`` or pytest (launch_testing's
plugin needs pytest < 9) after the package is built and sourced; see
.ci/ros_tests.sh.  Skipped when ROS 2 is missing.
"""

import math
import os
import sys
import time
import unittest

import pytest

# launch_test loads this file without its folder on sys.path (for launch_helpers).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

_WHY = 'needs ROS 2 Jazzy (launch_testing, rclpy) and the built package: .ci/ros_tests.sh'
rclpy = pytest.importorskip('rclpy', reason=_WHY)
pytest.importorskip('launch_testing', reason=_WHY)
pytest.importorskip('launch_testing_ros', reason=_WHY)

from corexy_sim.ros.messages import DEAD_ZONE_FIELDS  # noqa: E402, I100 (after the skip)
from geometry_msgs.msg import PoseStamped  # noqa: E402
import launch  # noqa: E402
import launch_helpers  # noqa: E402
import launch_ros.actions  # noqa: E402
import launch_testing.actions  # noqa: E402
import launch_testing.asserts  # noqa: E402
import launch_testing.markers  # noqa: E402
from launch_testing_ros import WaitForTopics  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402


WATCHDOG = 0.3  # [s]
NAME = 'corexy_sim'


@pytest.mark.launch_test
@launch_testing.markers.keep_alive
def generate_test_description():
    """Start sim_node with the installed config plus a short watchdog."""
    from ament_index_python.packages import get_package_share_directory
    config = os.path.join(get_package_share_directory('corexy_sim'), 'config',
                          'corexy_sim.yaml')
    sim = launch_ros.actions.Node(
        package='corexy_sim', executable='sim_node', name=NAME, output='screen',
        parameters=[config, {'command_timeout': WATCHDOG}])
    return launch.LaunchDescription([sim, launch_testing.actions.ReadyToTest()]), {'sim': sim}


class TestSimNode(launch_helpers.LaunchTestCase):
    """Talk to the running node over topics, services and the parameter service."""

    TEST_NODE = 'sim_node_tester'

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.poses, cls.dead_zone = [], []
        cls.node.create_subscription(PoseStamped, 'collar/pose', cls.poses.append, 100)
        cls.node.create_subscription(Float64MultiArray, 'dead_zone', cls.dead_zone.append, 100)
        cls.pub = cls.node.create_publisher(
            Float64MultiArray, 'motor_voltages',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))

    # -- helpers (wait_for, spin_for and call: LaunchTestCase) -------------------------

    def reset(self):
        self.assertTrue(self.call(Trigger, f'/{NAME}/reset', Trigger.Request()).success)
        self.spin_for(0.1)
        self.poses.clear()
        self.dead_zone.clear()

    def command_for(self, data, seconds):
        msg = Float64MultiArray(data=[float(v) for v in data])
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.pub.publish(msg)
            self.spin_for(0.02)

    def diagnostic(self, key):
        from diagnostic_msgs.msg import DiagnosticArray
        found = {}

        def take(array):
            for status in array.status:
                if status.name == '/' + NAME:
                    found.update({kv.key: kv.value for kv in status.values})
        sub = self.node.create_subscription(DiagnosticArray, '/diagnostics', take, 10)
        self.assertTrue(self.wait_for(lambda: key in found, timeout=5.0))
        self.node.destroy_subscription(sub)
        return found[key]

    def set_parameter(self, name, value):
        request = SetParameters.Request()
        request.parameters = [Parameter(name, value=value).to_parameter_msg()]
        return self.call(SetParameters, f'/{NAME}/set_parameters', request).results[0]

    def get_parameter(self, name):
        request = GetParameters.Request(names=[name])
        value = self.call(GetParameters, f'/{NAME}/get_parameters', request).values[0]
        return Parameter.from_parameter_msg(ParameterMsg(name=name, value=value)).value

    # -- tests -----------------------------------------------------------------------

    def test_0_topics_are_published(self):
        topics = [('collar/pose', PoseStamped), ('joint_states', JointState),
                  ('dead_zone', Float64MultiArray), ('motor_currents', Float64MultiArray)]
        with WaitForTopics(topics, timeout=10.0) as wait:
            self.assertEqual(set(wait.topics_received()), {t for t, _ in topics})

    def test_command_outside_the_dead_zone_moves_the_collar(self):
        self.reset()
        self.command_for([3.0, 3.0], 0.5)
        self.assertTrue(self.wait_for(lambda: self.poses
                                      and self.poses[-1].pose.position.x > 1e-3))

    def test_command_inside_the_dead_zone_does_not_move(self):
        self.reset()
        self.command_for([1.0, 0.5], 0.5)
        self.assertGreater(len(self.poses), 100)
        self.assertTrue(all(p.pose.position.x == 0.0 and p.pose.position.y == 0.0
                            for p in self.poses))

    def test_watchdog_zeroes_the_voltages(self):
        self.reset()
        self.command_for([3.0, 3.0], 0.1)
        v1 = DEAD_ZONE_FIELDS.index('v1')
        self.assertTrue(self.wait_for(lambda: self.dead_zone
                                      and self.dead_zone[-1].data[v1] == 3.0))
        # The commands stop here.  The node's 1 kHz status may reach this subscriber late
        # on a loaded machine (reliable, depth 1000), so wait for the zero to arrive rather
        # than read the newest message at a fixed time; test_realtime.py bounds the delay.
        self.spin_for(WATCHDOG)
        self.assertTrue(self.wait_for(lambda: self.dead_zone[-1].data[v1] == 0.0),
                        f'v1 still {self.dead_zone[-1].data[v1]} after the commands stopped')
        self.assertEqual(self.diagnostic('watchdog'), 'true')

    def test_bad_commands_are_rejected_and_counted(self):
        before = int(self.diagnostic('rejected_commands'))
        for bad in ([math.nan, 1.0], [1.0, 2.0, 3.0]):
            self.command_for(bad, 0.1)
        self.assertTrue(self.wait_for(
            lambda: int(self.diagnostic('rejected_commands')) >= before + 2, timeout=5.0))

    def test_bad_parameter_rejected_good_one_applied(self):
        result = self.set_parameter('belt_tension_1', -1.0)
        self.assertFalse(result.successful)
        self.assertIn('belt_tension_1', result.reason)
        self.assertEqual(self.get_parameter('belt_tension_1'), 1.0)
        result = self.set_parameter('belt_tension_1', 2.0)
        self.assertTrue(result.successful, result.reason)
        self.assertEqual(self.get_parameter('belt_tension_1'), 2.0)
        self.assertTrue(self.set_parameter('belt_tension_1', 1.0).successful)


@launch_testing.post_shutdown_test()
class TestShutdown(unittest.TestCase):
    """The node exits with 0 on SIGINT (KeyboardInterrupt / ExternalShutdownException)."""

    def test_exit_code(self, proc_info):
        launch_testing.asserts.assertExitCodes(proc_info, allowable_exit_codes=[0])
