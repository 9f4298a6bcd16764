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
``sim.launch.py respawn:=true``: a killed sim_node comes back, from sim time 0 (launch_testing).

The node runs in ``/rs``; the test kills it with SIGKILL (as a crash would), then
waits for the respawned process: a new pid, ``collar/pose`` again after about
``respawn_delay`` plus the start-up, its stamps starting again near 0 (what the
README tells a user to expect), /diagnostics named as before.  Run with
``launch_test`` after the package is built and sourced (.ci/ros_tests.sh).
"""

import os
import signal
import sys
import time
import unittest

import pytest

# launch_test loads this file without its folder on sys.path (for launch_helpers).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

_WHY = 'needs ROS 2 Jazzy (launch_testing, rclpy) and the built package: .ci/ros_tests.sh'
rclpy = pytest.importorskip('rclpy', reason=_WHY)
pytest.importorskip('launch_testing', reason=_WHY)

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402, I100 (after the skip)
from geometry_msgs.msg import PoseStamped  # noqa: E402
import launch  # noqa: E402
import launch_helpers  # noqa: E402
import launch_testing.actions  # noqa: E402
import launch_testing.markers  # noqa: E402

NAMESPACE = 'rs'
DELAY = 0.5  # [s] respawn_delay
PARAMS = """/**:
  ros__parameters:
    diagnostics_period: 0.2
"""


@pytest.mark.launch_test
@launch_testing.markers.keep_alive
def generate_test_description():
    """Include the installed sim.launch.py with respawn:=true."""
    sim = launch_helpers.with_params_file(PARAMS, namespace=NAMESPACE, respawn='true',
                                          respawn_delay=str(DELAY))
    return launch.LaunchDescription(sim + [launch_testing.actions.ReadyToTest()]), {}


class TestRespawn(launch_helpers.LaunchTestCase):
    """Kill the node; the launch starts it again."""

    TEST_NODE, TEST_NAMESPACE = 'respawn_tester', NAMESPACE

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.poses = []  # (arrival on the steady clock [s], sim time stamp [s])
        cls.node.create_subscription(
            PoseStamped, 'collar/pose', lambda m: cls.poses.append(
                (time.monotonic(), m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)), 100)
        cls.names = set()
        cls.node.create_subscription(
            DiagnosticArray, '/diagnostics',
            lambda a: cls.names.update(s.name for s in a.status), 10)

    def test_a_killed_node_comes_back_from_sim_time_zero(self, proc_info):
        self.assertTrue(self.wait_for(lambda: self.poses and self.poses[-1][1] > 1.0, 60.0),
                        'the node does not step')
        [started] = [i for i in proc_info if i.action.process_details['name'].startswith(
            'sim_node')]
        pid = started.pid
        os.kill(pid, signal.SIGKILL)
        killed_at = time.monotonic()
        before = self.poses[-1][1]
        self.names.clear()

        def back():
            return any(t > killed_at + 0.1 and stamp < 0.5 for t, stamp in self.poses)
        self.assertTrue(self.wait_for(back, 60.0), 'no pose from a respawned node')
        first = next(t for t, stamp in self.poses if t > killed_at + 0.1 and stamp < 0.5)
        gap = first - killed_at
        [restarted] = [i for i in proc_info if i.action.process_details['name'].startswith(
            'sim_node')]
        self.assertNotEqual(restarted.pid, pid)
        # respawn_delay, then the start-up of a new process; sim time from 0 again.
        self.assertGreater(gap, DELAY)
        self.assertGreater(before, 1.0)
        self.assertTrue(self.wait_for(lambda: f'/{NAMESPACE}/corexy_sim' in self.names, 10.0))
        print(f'respawn: {gap:.2f} s from SIGKILL to the first pose (respawn_delay {DELAY} s); '
              f'sim time {before:.3f} s before, from 0 after', file=sys.stderr)


@launch_testing.post_shutdown_test()
class TestShutdown(unittest.TestCase):
    """The respawned node exits cleanly on SIGINT."""

    def test_exit_codes(self, proc_info):
        launch_testing.asserts.assertExitCodes(proc_info, allowable_exit_codes=[0])
