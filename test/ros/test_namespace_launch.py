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
sim.launch.py under a namespace with a renamed node, driven by the installed p_controller.

``ros2 launch corexy_sim sim.launch.py namespace:=xy name:=machine_1 params_file:=F``
with F keyed ``/**`` must apply F; ``ros2 run corexy_sim p_controller`` (the
installed executable) in the same namespace must bring the collar to its goal;
/diagnostics must name the status by the node's full name.  Run with
``launch_test`` after the package is built and sourced (.ci/ros_tests.sh).
"""

import os
import sys
import unittest

import pytest

# launch_test loads this file without its folder on sys.path (for launch_helpers).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

_WHY = 'needs ROS 2 Jazzy (launch_testing, rclpy) and the built package: .ci/ros_tests.sh'
rclpy = pytest.importorskip('rclpy', reason=_WHY)
pytest.importorskip('launch_testing', reason=_WHY)

from corexy_sim.ros.topics import COMMAND  # noqa: E402, I100 (after the skip)
from geometry_msgs.msg import PoseStamped  # noqa: E402
import launch  # noqa: E402
import launch_helpers  # noqa: E402
import launch_ros.actions  # noqa: E402
import launch_testing.actions  # noqa: E402
import launch_testing.asserts  # noqa: E402
import launch_testing.markers  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.srv import GetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

NAMESPACE, NAME = 'xy', 'machine_1'
GOAL = (0.04, -0.02)
PARAMS = """/**:
  ros__parameters:
    belt_tension_1: 1.5
    diagnostics_period: 0.2
"""


@pytest.mark.launch_test
@launch_testing.markers.keep_alive
def generate_test_description():
    """Include the installed sim.launch.py with a /**-keyed file, plus the p_controller."""
    sim = launch_helpers.with_params_file(PARAMS, namespace=NAMESPACE, name=NAME)
    controller = launch_ros.actions.Node(
        package='corexy_sim', executable='p_controller', namespace=NAMESPACE, output='screen',
        parameters=[{'goal_x': GOAL[0], 'goal_y': GOAL[1]}])
    return (launch.LaunchDescription(sim + [controller, launch_testing.actions.ReadyToTest()]),
            {'controller': controller})


class TestNamespacedSim(launch_helpers.LaunchTestCase):
    """The node in /xy as /xy/machine_1, its file applied, the controller driving it."""

    TEST_NODE, TEST_NAMESPACE = 'namespace_tester', NAMESPACE

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.poses = []
        cls.node.create_subscription(PoseStamped, 'collar/pose', cls.poses.append, 10)
        # The controller's commands, for the failure message.
        cls.commands = []
        cls.node.create_subscription(Float64MultiArray, COMMAND.name, cls.commands.append, 10)

    def setUp(self):
        # The node's first pose, and the controller's publisher on its command topic:
        # each test's own deadline starts once both processes are up.
        self.wait_for_startup(
            lambda: self.poses and self.node.count_publishers(COMMAND.name) > 0,
            f'collar/pose and a publisher on {COMMAND.name} in /{NAMESPACE}')

    def test_the_params_file_reaches_the_renamed_node(self):
        request = GetParameters.Request(names=['belt_tension_1'])
        response = self.call(GetParameters, f'/{NAMESPACE}/{NAME}/get_parameters', request,
                             timeout=20.0)
        value = Parameter.from_parameter_msg(
            ParameterMsg(name='belt_tension_1', value=response.values[0])).value
        self.assertEqual(value, 1.5)

    def test_the_installed_controller_brings_the_collar_to_its_goal(self):
        def at_goal():
            if not self.poses:
                return False
            p = self.poses[-1].pose.position
            return abs(p.x - GOAL[0]) < 2e-3 and abs(p.y - GOAL[1]) < 2e-3
        if not self.wait_for(at_goal, timeout=30.0):
            pose = self.poses[-1]
            self.fail(f'collar at {pose.pose.position} (stamp {pose.header.stamp}) after '
                      f'{len(self.commands)} commands, the last '
                      f'{list(self.commands[-1].data) if self.commands else None}')

    def test_diagnostics_status_is_the_full_node_name(self):
        from diagnostic_msgs.msg import DiagnosticArray
        names = set()
        sub = self.node.create_subscription(
            DiagnosticArray, '/diagnostics', lambda a: names.update(s.name for s in a.status),
            10)
        self.assertTrue(self.wait_for(lambda: names, timeout=30.0))
        self.node.destroy_subscription(sub)
        self.assertIn(f'/{NAMESPACE}/{NAME}', names)


@launch_testing.post_shutdown_test()
class TestShutdown(unittest.TestCase):
    """Both processes exit cleanly on SIGINT."""

    def test_exit_codes(self, proc_info):
        launch_testing.asserts.assertExitCodes(proc_info, allowable_exit_codes=[0])
