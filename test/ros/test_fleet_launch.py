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
Two machines under control.launch.py in one graph, in both fleet layouts (launch_testing).

``ros2 launch corexy_sim control.launch.py namespace:=m1`` and the same for ``m2``,
run twice:

* ``prefix`` (the default ``frame_prefix:=auto``): both on the shared /tf, the
  frames ``m1/...`` and ``m2/...``.  tf2 lookups ``m1/base_link -> m1/collar``
  and ``m2/...`` each follow their own machine while the two get different
  commands (m1 along x, m2 along y), and agree with that machine's
  ``collar/pose``; the statuses on /diagnostics are per machine.  Meanwhile
  ``ros2 launch corexy_sim record.launch.py stack:=true namespace:=m1`` (the
  README's command) records m1; after shutdown the bag holds, on every per-step
  topic, exactly as many messages as m1 made steps by /diagnostics (the node is
  paused at both ends of the recording, so the count is exact).
* ``namespaced_tf`` (``namespaced_tf:=true``): /tf and /tf_static remapped to
  ``/m1/tf`` and ``/m2/tf``, frame names unchanged.  A tf2 listener on each sees
  its own machine's ``base_link -> collar`` only; plain /tf carries neither.

Run with ``launch_test`` after the package is built and sourced
(.ci/ros_tests.sh, which skips it when the ros2_control packages are missing).
"""

import math
import os
import shutil
import sys
import tempfile
import time
import unittest

import pytest

# launch_test loads this file without its folder on sys.path (for launch_helpers).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

_WHY = ('needs ROS 2 Jazzy with the ros2_control stack, tf2_ros, rosbag2 and the built '
        'package: .ci/ros_tests.sh')
rclpy = pytest.importorskip('rclpy', reason=_WHY)
for _module in ('launch_testing', 'controller_manager', 'tf2_ros', 'xacro', 'rosbag2_py'):
    pytest.importorskip(_module, reason=_WHY)

from controller_manager_msgs.srv import ListControllers  # noqa: E402, I100 (after the skip)
from corexy_sim.ros.topics import (full_name, PER_STEP, record_topics,  # noqa: E402
                                   STACK_NAMES, topic_name)
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
import launch  # noqa: E402
import launch_helpers  # noqa: E402
import launch_testing  # noqa: E402
import launch_testing.actions  # noqa: E402
import launch_testing.markers  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rosidl_runtime_py.utilities import get_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402
import tf2_ros  # noqa: E402

MACHINES = ('m1', 'm2')
#: The voltages of each machine's moves: m1 along +x, m2 along +y (|v1 -+ v2| = 6 V is
#: beyond both dead zones).
MOVES = {'m1': (3.0, 3.0), 'm2': (3.0, -3.0)}
#: What /diagnostics told about m1 while it was paused at the start and at the end of
#: the recording (filled by the prefix run, checked after its shutdown).
RECORDED_STEPS = {}
#: The TF lookups each machine's track must hold (while it moves and at rest) for its
#: "only along its own axis" to mean anything.
MIN_SAMPLES = 11
BAG = os.path.join(tempfile.mkdtemp(prefix='corexy_fleet_'), 'm1_bag')


@pytest.mark.launch_test
@launch_testing.markers.keep_alive
@launch_testing.parametrize('mode', ['prefix', 'namespaced_tf'])
def generate_test_description(mode):
    """Start two stacks, as two `ros2 launch` commands would; record m1 in the prefix run."""
    actions = [launch_helpers.include('control.launch.py', namespace=m,
                                      namespaced_tf='true' if mode == 'namespaced_tf'
                                      else 'false')
               for m in MACHINES]
    if mode == 'prefix':
        actions.append(launch_helpers.include('record.launch.py', stack='true', namespace='m1',
                                              output=BAG))
    return launch.LaunchDescription(actions + [launch_testing.actions.ReadyToTest()]), {}


class TestFleet(launch_helpers.LaunchTestCase):
    """Two machines, each followed by its own TF; m1 recorded whole."""

    TEST_NODE, TEST_GLOBAL_ARGUMENTS = 'fleet_tester', False

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.poses = {m: [] for m in MACHINES}
        cls.steps = {}
        cls.status_names = set()
        for m in MACHINES:
            cls.node.create_subscription(PoseStamped, f'/{m}/collar/pose',
                                         cls.poses[m].append, 10)
        cls.node.create_subscription(DiagnosticArray, '/diagnostics', cls._diagnostics, 50)
        # joint_state_broadcaster's joint_states: their frame is the machine's too.
        cls.broadcast_frames = {m: set() for m in MACHINES}
        for m in MACHINES:
            cls.node.create_subscription(
                JointState, f'/{m}/joint_states',
                lambda msg, m=m: cls.broadcast_frames[m].add(msg.header.frame_id), 10)
        cls.effort = {m: cls.node.create_publisher(Float64MultiArray,
                                                   f'/{m}/effort_controller/commands', 10)
                      for m in MACHINES}
        # One tf2 buffer on the shared /tf, and one on each machine's own tf topics.
        cls.buffers = {}
        cls.listeners = []
        for key, remaps in [('/tf', [])] + [
                (m, ['-r', f'/tf:=/{m}/tf', '-r', f'/tf_static:=/{m}/tf_static'])
                for m in MACHINES]:
            node = cls.add_node('tf_' + key.strip('/'), remaps=remaps,
                                use_global_arguments=False)
            cls.buffers[key] = tf2_ros.Buffer()
            cls.listeners.append(tf2_ros.TransformListener(cls.buffers[key], node,
                                                           spin_thread=False))

    @classmethod
    def _diagnostics(cls, array):
        for status in array.status:
            cls.status_names.add(status.name)
            for m in MACHINES:
                if status.name == f'/{m}/corexy_sim':
                    values = {kv.key: kv.value for kv in status.values}
                    cls.steps[m] = (int(values['steps']), values['paused'])

    # -- helpers (wait_for, spin_for and call: LaunchTestCase) -------------------------

    def wait_for_controllers(self, machine, timeout=120.0):
        deadline = time.monotonic() + timeout
        states = {}
        while time.monotonic() < deadline:
            try:
                response = self.call(ListControllers,
                                     f'/{machine}/controller_manager/list_controllers',
                                     ListControllers.Request(), timeout=5.0)
            except AssertionError:
                # A request sent before the server's response writer matched the client
                # is lost (DDS discovery); ask again.
                continue
            states = {c.name: c.state for c in response.controller}
            # Both spawners done (the second loads the trajectory controller inactive): a
            # spawner still at work when the launch stops would be killed by SIGINT.
            if states == {'joint_state_broadcaster': 'active', 'effort_controller': 'active',
                          'joint_trajectory_controller': 'inactive'}:
                return
            self.spin_for(0.5)
        self.fail(f'{machine}: controllers not up: {states}')

    def collar(self, buffer, base, collar):
        t = self.buffers[buffer].lookup_transform(base, collar, Time()).transform.translation
        return t.x, t.y

    def can(self, buffer, base, collar):
        return self.buffers[buffer].can_transform(base, collar, Time())

    def move(self, frames, distance=0.05, timeout=60.0, samples=MIN_SAMPLES):
        """
        Drive each machine along its own axis until its pose moved ``distance`` [m], then 0 V.

        Until the stack's discovery has settled (slow on a loaded machine) the commands may
        not arrive yet, so a fixed time would not do.  Every 20 ms each machine's TF lookup
        is taken, also while it comes to rest (at least 0.3 s, and until each machine has
        ``samples`` lookups: a machine that stalls for tens of ms lets this loop go round
        less often): return them, {machine: [(x, y), ...]}.
        """
        start = {m: self.pose(m)[1:] for m in MACHINES}
        going = set(MACHINES)
        track = {m: [] for m in MACHINES}
        deadline = time.monotonic() + timeout
        while going and time.monotonic() < deadline:
            for m in MACHINES:
                volts = MOVES[m] if m in going else (0.0, 0.0)
                self.effort[m].publish(Float64MultiArray(data=list(volts)))
            self.spin_for(0.02)
            for m, (base, collar, buffer) in frames.items():
                track[m].append(self.collar(buffer, base, collar))
            for m in list(going):
                if self.poses[m]:
                    p = self.poses[m][-1].pose.position
                    if math.hypot(p.x - start[m][0], p.y - start[m][1]) > distance:
                        going.discard(m)
        self.assertFalse(going, f'{going} did not move within {timeout} s')
        rest = time.monotonic() + 0.3
        while time.monotonic() < rest or (min(len(t) for t in track.values()) < samples
                                          and time.monotonic() < rest + 30.0):
            for m in MACHINES:
                self.effort[m].publish(Float64MultiArray(data=[0.0, 0.0]))
            self.spin_for(0.02)
            for m, (base, collar, buffer) in frames.items():
                track[m].append(self.collar(buffer, base, collar))
        return track

    def pose(self, machine):
        self.poses[machine].clear()
        self.assertTrue(self.wait_for(lambda: self.poses[machine], 5.0))
        p = self.poses[machine][-1]
        return p.header.frame_id, p.pose.position.x, p.pose.position.y

    def set_paused(self, machine, paused):
        response = self.call(SetBool, f'/{machine}/corexy_sim/set_paused',
                             SetBool.Request(data=paused), timeout=30.0)
        self.assertTrue(response.success, response.message)

    def steps_while_paused(self, machine):
        """Return the step count /diagnostics reports twice the same while paused."""
        self.steps.pop(machine, None)
        first = None
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            self.spin_for(0.1)
            value = self.steps.get(machine)
            if value is None or value[1] != 'true':
                continue
            if value == first:
                return value[0]
            first = value
            self.steps.pop(machine, None)
        self.fail(f'{machine}: no settled step count while paused')

    def recorder_is_subscribed(self, topics):
        return all(any(e.node_name == 'rosbag2_recorder'
                       for e in self.node.get_subscriptions_info_by_topic(t)) for t in topics)

    # -- the test ----------------------------------------------------------------------

    def test_each_machine_is_followed_by_its_own_tf(self, mode):
        for m in MACHINES:
            self.wait_for_controllers(m)
            # The commands must reach the controller, not go out before discovery matched.
            self.assertTrue(self.wait_for(lambda: self.effort[m].get_subscription_count() > 0,
                                          30.0), f'{m}: effort_controller does not listen')
        per_step = [full_name(topic_name(t, stack=True), 'm1') for t in PER_STEP]
        if mode == 'prefix':
            # Pause m1 until the recorder takes each of its per-step topics: the
            # recording then starts at a known step.
            self.set_paused('m1', True)
            self.assertTrue(self.wait_for(lambda: self.recorder_is_subscribed(per_step), 60.0),
                            f'the recorder did not subscribe to all of {per_step}')
            RECORDED_STEPS['start'] = self.steps_while_paused('m1')
            # Paused for a /diagnostics period by now: a message the bag received after
            # this instant is a step after RECORDED_STEPS['start'].
            RECORDED_STEPS['mark_ns'] = time.time_ns()
            self.set_paused('m1', False)
            frames = {m: (f'{m}/base_link', f'{m}/collar', '/tf') for m in MACHINES}
        else:
            frames = {m: ('base_link', 'collar', m) for m in MACHINES}
        for m, (base, collar, buffer) in frames.items():
            self.assertTrue(self.wait_for(lambda: self.can(buffer, base, collar), 30.0),
                            f'no TF {base} -> {collar} on {buffer}')
        if mode == 'namespaced_tf':
            # The machines' trees are in their namespaces only: not on the shared /tf.
            self.spin_for(0.5)
            self.assertFalse(self.can('/tf', 'base_link', 'collar'))
            self.assertNotIn('collar', self.buffers['/tf'].all_frames_as_string())
        start = {m: self.collar(b, base, c) for m, (base, c, b) in frames.items()}
        for _ in range(2):
            track = self.move(frames)
            # While both move, each lookup follows its own machine: m1's collar only ever
            # along x, m2's only along y (frames that collided would mix the two).
            self.assertGreaterEqual(min(len(t) for t in track.values()), MIN_SAMPLES)
            self.assertLess(max(abs(y - start['m1'][1]) for _, y in track['m1']), 1e-6)
            self.assertLess(max(abs(x - start['m2'][0]) for x, _ in track['m2']), 1e-6)
            for m, (base, collar, buffer) in frames.items():
                self.assertEqual(self.pose(m)[0], base)
                # TF comes to this machine's own pose (not the other's) once it is at rest;
                # on a loaded machine TF may trail the pose for a while.
                last = {}

                def agree():
                    _, px, py = self.pose(m)
                    x, y = self.collar(buffer, base, collar)
                    last.update(tf=(x, y), pose=(px, py))
                    return math.hypot(x - px, y - py) < 1e-3
                self.assertTrue(self.wait_for(agree, 30.0), f'{m}: {last}')
        moved = {m: (self.collar(b, base, c)[0] - start[m][0],
                     self.collar(b, base, c)[1] - start[m][1])
                 for m, (base, c, b) in frames.items()}
        self.assertGreater(moved['m1'][0], 0.05, moved)  # m1 along +x only
        self.assertLess(abs(moved['m1'][1]), 1e-6, moved)
        self.assertGreater(moved['m2'][1], 0.05, moved)  # m2 along +y only
        self.assertLess(abs(moved['m2'][0]), 1e-6, moved)
        if mode == 'prefix':
            self.set_paused('m1', True)
            end = self.steps_while_paused('m1')
            # m1 is paused: whatever the recorder still has to take of its last steps
            # (a stalled recorder lags) arrives meanwhile, before the shutdown stops it.
            self.spin_for(2.0)
            RECORDED_STEPS['end'] = end
            self.assertEqual(self.broadcast_frames, {m: {f'{m}/base_link'} for m in MACHINES})
            # Diagnostics per machine: the nodes' and the controller managers' statuses.
            for m in MACHINES:
                self.assertIn(f'/{m}/corexy_sim', self.status_names)
                self.assertIn(f'/{m}/controller_manager: Controllers Activity',
                              self.status_names)


@launch_testing.post_shutdown_test()
class TestRecording(unittest.TestCase):
    """The bag of record.launch.py holds every step m1 made while it ran."""

    def test_every_step_of_every_per_step_topic_is_in_the_bag(self, mode):
        if mode != 'prefix':
            self.skipTest('m1 is recorded in the prefix run')
        import rosbag2_py
        self.assertIn('end', RECORDED_STEPS, 'the recording was not completed')
        expected = RECORDED_STEPS['end'] - RECORDED_STEPS['start']
        self.assertGreater(expected, 300)
        reader = rosbag2_py.SequentialReader()
        reader.open(rosbag2_py.StorageOptions(uri=BAG, storage_id='mcap'),
                    rosbag2_py.ConverterOptions('', ''))
        types = {t.name: t.type for t in reader.get_all_topics_and_types()}
        counts, stamps = {}, []
        mark = RECORDED_STEPS['mark_ns']
        while reader.has_next():
            # rosbag2 stamps each message with its arrival (system clock).
            topic, data, received_ns = reader.read_next()
            if received_ns < mark:
                continue
            counts[topic] = counts.get(topic, 0) + 1
            if topic == '/m1/collar/pose':
                stamp = deserialize_message(data, get_message(types[topic])).header.stamp
                stamps.append(stamp.sec + 1e-9 * stamp.nanosec)
        per_step = [full_name(topic_name(t, stack=True), 'm1') for t in PER_STEP]
        self.assertIn(f"/m1/{STACK_NAMES['joint_states_topic']}", per_step)
        self.assertLessEqual(set(per_step), set(record_topics('m1', stack=True)))
        # The broadcaster's /m1/joint_states is not what the README records.
        self.assertNotIn('/m1/joint_states', counts)
        for topic in per_step:
            self.assertEqual(counts.get(topic, 0), expected, f'{topic}: {counts}')
        # One pose per 1 ms step, none missing or repeated in between.
        # One pose per 1 ms step, from the step after the start to the last one.
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        self.assertTrue(all(math.isclose(g, 1e-3, abs_tol=1e-6) for g in gaps),
                        (min(gaps), max(gaps)))
        self.assertAlmostEqual(stamps[0], (RECORDED_STEPS['start'] + 1) * 1e-3, delta=1e-6)
        self.assertAlmostEqual(stamps[-1], RECORDED_STEPS['end'] * 1e-3, delta=1e-6)
        self.assertGreater(counts.get('/diagnostics', 0), 2)
        print(f'recorded: {expected} steps on each of {per_step}', file=sys.stderr)
        shutil.rmtree(os.path.dirname(BAG))  # kept for a look when a check above failed


@launch_testing.post_shutdown_test()
class TestShutdown(unittest.TestCase):
    """Every process of both stacks stops on SIGINT (ros2_control_node: see below)."""

    def test_exit_codes(self, proc_info):
        # ros2_control_node of Jazzy aborts (SIGABRT, -6) now and then on SIGINT
        # (ros-controls/realtime_tools#480), as in test_control_launch.py.
        for info in proc_info:
            name = info.action.process_details['name']
            allowed = (0, -6) if name.startswith('ros2_control_node') else (0,)
            self.assertIn(info.returncode, allowed, name)
