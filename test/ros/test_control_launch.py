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
The whole ros2_control stack of ``control.launch.py``, driven as a user would (launch_testing).

The real controller_manager with the real
``joint_state_topic_hardware_interface/JointStateTopicSystem`` (``hardware:=topic``,
the default) or this repository's ``corexy_sim_hardware/PolledTopicSystem``
(``hardware:=polled``, built from ``hardware/`` by .ci/ros_tests.sh) talks to the
installed sim_node, the same tests for each; joint_state_broadcaster, effort_controller and
joint_trajectory_controller come from ``config/controllers.yaml``,
robot_state_publisher builds TF from the URDF.  Run with ``launch_test`` (or
pytest < 9) after the package is built and sourced: .ci/ros_tests.sh, which
skips it with the reason when the ros2_control packages are not installed.
"""

import math
import os
import sys
import time
import unittest

import pytest

# launch_test loads this file without its folder on sys.path (for launch_helpers).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

_WHY = ('needs ROS 2 Jazzy with the ros2_control stack (controller_manager, '
        'joint_state_topic_hardware_interface, controllers, robot_state_publisher, xacro, '
        'tf2_ros) and the built package: .ci/ros_tests.sh')
rclpy = pytest.importorskip('rclpy', reason=_WHY)
for _module in ('launch_testing', 'controller_manager', 'control_msgs', 'tf2_ros', 'xacro'):
    pytest.importorskip(_module, reason=_WHY)

from control_msgs.action import FollowJointTrajectory  # noqa: E402, I100 (after the skip)
from controller_manager_msgs.srv import (ListControllers, ListHardwareComponents,  # noqa: E402
                                         SwitchController)
from corexy_sim.ros.scheduling import fifo_permitted, thread_policies  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
import launch  # noqa: E402
import launch_helpers  # noqa: E402
import launch_testing.actions  # noqa: E402
import launch_testing.markers  # noqa: E402
from rcl_interfaces.srv import GetParameters  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.time import Time  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
import tf2_ros  # noqa: E402
from trajectory_msgs.msg import JointTrajectoryPoint  # noqa: E402

#: JointTrajectoryController's goal tolerance in config/controllers.yaml [rad].
GOAL_TOLERANCE = 0.05
PULLEY_RADIUS = 0.05  # [m], the shipped config


#: hardware:= of each run, and the plugin it must load in both components.
PLUGINS = {'topic': 'joint_state_topic_hardware_interface/JointStateTopicSystem',
           'polled': 'corexy_sim_hardware/PolledTopicSystem'}


@pytest.mark.launch_test
@launch_testing.markers.keep_alive
@launch_testing.parametrize('hardware', list(PLUGINS))
def generate_test_description(hardware):
    """Start control.launch.py with the installed files, as `ros2 launch` would."""
    stack = launch_helpers.include('control.launch.py', hardware=hardware)
    return launch.LaunchDescription([stack, launch_testing.actions.ReadyToTest()]), {}


class TestControlStack(launch_helpers.LaunchTestCase):
    """Controllers up, effort commands, a trajectory goal and bad commands, over the stack."""

    TEST_NODE = 'control_stack_tester'

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.poses, cls.joints, cls.diagnostics = [], [], {}
        cls.node.create_subscription(PoseStamped, 'collar/pose', cls.poses.append, 100)
        cls.node.create_subscription(JointState, 'joint_states', cls.joints.append, 100)
        cls.node.create_subscription(DiagnosticArray, '/diagnostics', cls._take_diagnostics, 10)
        cls.effort_pub = cls.node.create_publisher(Float64MultiArray,
                                                   'effort_controller/commands', 10)
        cls.bad_pub = cls.node.create_publisher(JointState, 'sim/joint_commands', 1)
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer, cls.node, spin_thread=False)

    @classmethod
    def _take_diagnostics(cls, array):
        for status in array.status:
            if status.name.endswith('corexy_sim'):
                cls.diagnostics.update({kv.key: kv.value for kv in status.values})

    # -- helpers (wait_for, spin_for and call: LaunchTestCase) -------------------------

    def controller_states(self):
        response = self.call(ListControllers, '/controller_manager/list_controllers',
                             ListControllers.Request(), timeout=30.0)
        return {c.name: c.state for c in response.controller}

    def wait_for_states(self, expected, timeout=90.0):
        deadline = time.monotonic() + timeout
        states = {}
        while time.monotonic() < deadline:
            states = self.controller_states()
            if all(states.get(name) == state for name, state in expected.items()):
                return states
            self.spin_for(0.5)
        self.fail(f'controllers not {expected}: {states}')

    def collar_in_tf(self):
        transform = self.tf_buffer.lookup_transform('base_link', 'collar', Time())
        return transform.transform.translation.x, transform.transform.translation.y

    def wait_for_tf(self):
        self.assertTrue(self.wait_for(lambda: self.tf_buffer.can_transform(
            'base_link', 'collar', Time()), timeout=30.0), 'no TF base_link -> collar')
        return self.collar_in_tf()

    def publish_effort_for(self, volts, seconds):
        msg = Float64MultiArray(data=[float(v) for v in volts])
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.effort_pub.publish(msg)
            self.spin_for(0.02)

    def motor_angles(self):
        self.joints.clear()
        self.assertTrue(self.wait_for(lambda: self.joints, timeout=5.0))
        msg = self.joints[-1]
        index = {name: k for k, name in enumerate(msg.name)}
        return [msg.position[index['motor_1']], msg.position[index['motor_2']]]

    def diagnostic(self, key):
        self.diagnostics.clear()
        self.assertTrue(self.wait_for(lambda: key in self.diagnostics, timeout=5.0))
        return self.diagnostics[key]

    # -- tests (in name order) ---------------------------------------------------------

    def test_0_both_components_run_the_chosen_plugin(self, hardware):
        deadline = time.monotonic() + 60.0
        components = []
        while time.monotonic() < deadline:
            components = self.call(ListHardwareComponents,
                                   '/controller_manager/list_hardware_components',
                                   ListHardwareComponents.Request(), timeout=30.0).component
            if len(components) == 2 and all(c.state.label == 'active' for c in components):
                break
            self.spin_for(0.5)
        self.assertEqual(sorted((c.name, c.plugin_name, c.state.label) for c in components),
                         [('corexy_axes', PLUGINS[hardware], 'active'),
                          ('corexy_motors', PLUGINS[hardware], 'active')])

    def test_1_controllers_come_up(self):
        states = self.wait_for_states({'joint_state_broadcaster': 'active',
                                       'effort_controller': 'active',
                                       'joint_trajectory_controller': 'inactive'})
        self.assertEqual(len(states), 3, states)
        # joint_state_broadcaster republishes all four joints for robot_state_publisher.
        self.assertTrue(self.wait_for(lambda: self.joints, timeout=10.0))
        self.assertEqual(set(self.joints[-1].name),
                         {'motor_1', 'motor_2', 'gantry_y', 'collar_x'})

    def test_2_effort_command_moves_the_collar_along_plus_x(self):
        self.wait_for_states({'effort_controller': 'active'})
        x0, y0 = self.wait_for_tf()
        self.assertTrue(self.wait_for(lambda: self.poses, timeout=10.0))
        pose_x0 = self.poses[-1].pose.position.x
        # |v1 + v2| = 6 V is beyond the dead zone's 2.80 V: the collar slides along +x.
        self.publish_effort_for([3.0, 3.0], 1.0)
        self.publish_effort_for([0.0, 0.0], 0.3)
        self.spin_for(0.2)
        x1, y1 = self.collar_in_tf()
        self.assertGreater(x1 - x0, 0.005, 'TF base_link -> collar did not move +x')
        self.assertLess(abs(y1 - y0), 1e-6)
        pose = self.poses[-1].pose.position
        self.assertEqual(self.poses[-1].header.frame_id, 'base_link')
        self.assertGreater(pose.x - pose_x0, 0.005, 'collar/pose did not move +x')
        # TF and the pose agree on where the collar is (TF is a little older).
        self.assertAlmostEqual(x1, pose.x, delta=0.002)

    def test_3_bad_joint_state_commands_are_rejected_and_the_stack_keeps_running(self):
        self.wait_for_states({'effort_controller': 'active'})
        before = int(self.diagnostic('rejected_commands'))
        nan = JointState(name=['motor_1', 'motor_2'], effort=[math.nan, 1.0])
        short = JointState(name=['motor_1', 'motor_2'], effort=[1.0])
        for msg in (nan, short):
            self.bad_pub.publish(msg)
            self.spin_for(0.05)
        self.assertTrue(self.wait_for(
            lambda: int(self.diagnostic('rejected_commands')) >= before + 2, timeout=10.0))
        # The controllers' own commands (0 V at 250 Hz) are still taken: nothing else is
        # rejected, the watchdog stays quiet, and the stack still moves the machine.
        self.spin_for(1.0)
        self.assertLessEqual(int(self.diagnostic('rejected_commands')), before + 2)
        self.assertEqual(self.diagnostic('watchdog'), 'false')
        self.wait_for_states({'joint_state_broadcaster': 'active',
                              'effort_controller': 'active'})
        x0, _ = self.collar_in_tf()
        self.publish_effort_for([-3.0, -3.0], 0.5)
        self.publish_effort_for([0.0, 0.0], 0.3)
        self.spin_for(0.2)
        self.assertLess(self.collar_in_tf()[0] - x0, -0.002)

    def test_4_trajectory_goal_is_tracked_to_the_goal_tolerance(self):
        request = SwitchController.Request(
            activate_controllers=['joint_trajectory_controller'],
            deactivate_controllers=['effort_controller'], strictness=2,
            timeout=Duration(seconds=10.0).to_msg())
        response = self.call(SwitchController, '/controller_manager/switch_controller', request,
                             timeout=30.0)
        self.assertTrue(response.ok)
        self.wait_for_states({'joint_trajectory_controller': 'active',
                              'effort_controller': 'inactive'})
        start = self.motor_angles()
        # The collar 40 mm along +x and 10 mm along +y: theta = (x +- y) / r.
        dx, dy = 0.04, 0.01
        goal_angles = [start[0] + (dx + dy) / PULLEY_RADIUS,
                       start[1] + (dx - dy) / PULLEY_RADIUS]
        client = ActionClient(self.node, FollowJointTrajectory,
                              'joint_trajectory_controller/follow_joint_trajectory')
        self.assertTrue(client.wait_for_server(timeout_sec=10.0))
        goal = FollowJointTrajectory.Goal()
        goal.trajectory.joint_names = ['motor_1', 'motor_2']
        goal.trajectory.points = [JointTrajectoryPoint(
            positions=goal_angles, velocities=[0.0, 0.0],
            time_from_start=Duration(seconds=1.5).to_msg())]
        pose_x0, pose_y0 = (self.poses[-1].pose.position.x, self.poses[-1].pose.position.y)
        sent = client.send_goal_async(goal)
        self.assertTrue(self.wait_for(sent.done, timeout=10.0))
        handle = sent.result()
        self.assertTrue(handle.accepted)
        result = handle.get_result_async()
        self.assertTrue(self.wait_for(result.done, timeout=15.0))
        self.assertEqual(result.result().result.error_code,
                         FollowJointTrajectory.Result.SUCCESSFUL,
                         result.result().result.error_string)
        end = self.motor_angles()
        for angle, target in zip(end, goal_angles):
            self.assertLess(abs(angle - target), GOAL_TOLERANCE)
        pose = self.poses[-1].pose.position
        tolerance = PULLEY_RADIUS * GOAL_TOLERANCE  # [m], one motor at its tolerance
        self.assertAlmostEqual(pose.x - pose_x0, dx, delta=tolerance)
        self.assertAlmostEqual(pose.y - pose_y0, dy, delta=tolerance)
        client.destroy()

    def test_5_sim_node_runs_sched_fifo_50_under_the_stack_where_permitted(self):
        # control.launch.py's thread_priority:=50 (ros2_control_node's own default) reaches
        # the node, and the kernel runs every thread of its process SCHED_FIFO 50, or, not
        # permitted, none (the node logs a warning and runs normally).
        response = self.call(GetParameters, '/corexy_sim/get_parameters',
                             GetParameters.Request(names=['thread_priority']))
        self.assertEqual(response.values[0].integer_value, 50)
        policies = thread_policies(launch_helpers.node_process('sim_node'))
        if fifo_permitted(50):
            self.assertEqual(list(policies), ['FIFO 50'])
        else:
            self.assertFalse(any(key.startswith('FIFO') for key in policies), policies)


#: ros2_control_node of Jazzy aborts (SIGABRT, -6) now and then on SIGINT: its RT loop sleeps
#: once more on a shut-down context (ros-controls/realtime_tools#480); not ours to fix.
ABORTS_ON_SHUTDOWN = {'ros2_control_node': (0, -6)}


@launch_testing.post_shutdown_test()
class TestShutdown(unittest.TestCase):
    """Every process of the stack exits cleanly on SIGINT (the spawners after spawning)."""

    def test_exit_codes(self, proc_info):
        names = proc_info.process_names()
        self.assertTrue(any(name.startswith('sim_node') for name in names), names)
        for info in proc_info:
            name = info.action.process_details['name']
            allowed = next((codes for prefix, codes in ABORTS_ON_SHUTDOWN.items()
                            if name.startswith(prefix)), (0,))
            self.assertIn(info.returncode, allowed, name)
