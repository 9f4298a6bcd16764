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
The JointState command protocol and the 4-joint state, without ROS.

Messages are the ``rosbags`` Jazzy typestore's sensor_msgs/msg/JointState,
serialized to CDR and back (what arrives from the wire), shaped as
``JointStateTopicSystem::write()`` builds them: one name per joint of the
``<ros2_control>`` block, effort entries for the effort command interfaces,
position and velocity empty.
"""

import math

from corexy_sim.device import CoreXYDevice
from corexy_sim.model.params import CoreXYParams
from corexy_sim.ros.joints import (AXIS_JOINTS, joint_command_voltages, JOINT_NAMES,
                                   joint_state_values, MOTOR_JOINTS, REJECT_DUPLICATE,
                                   REJECT_EFFORT_NOT_FINITE, REJECT_MISALIGNED,
                                   REJECT_NO_JOINTS, REJECT_NOT_EFFORT, REJECT_UNKNOWN)
import numpy as np
import pytest
from stepper_helpers import make_stepper

rosbags = pytest.importorskip('rosbags.typesys', reason='rosbags (pip install .[test])')
STORE = rosbags.get_typestore(rosbags.Stores.ROS2_JAZZY)
JointState = STORE.types['sensor_msgs/msg/JointState']
T = 0.001


def joint_state(names, effort=(), position=(), velocity=()):
    """Return a JointState as it comes off the wire (CDR round trip)."""
    header = STORE.types['std_msgs/msg/Header'](
        stamp=STORE.types['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id='')
    msg = JointState(header=header, name=list(names),
                     position=np.array(position, dtype=np.float64),
                     velocity=np.array(velocity, dtype=np.float64),
                     effort=np.array(effort, dtype=np.float64))
    raw = STORE.serialize_cdr(msg, JointState.__msgtype__)
    return STORE.deserialize_cdr(raw, JointState.__msgtype__)


class Clock:
    """A steady clock [s] the test moves."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def stepper(command_timeout=0.5):
    clock = Clock()
    device = CoreXYDevice()
    return make_stepper(device, T, clock=clock, command_timeout=command_timeout), clock


def test_the_plugins_message_gives_both_voltages():
    assert joint_command_voltages(joint_state(MOTOR_JOINTS, [3.0, -1.5]), (0.0, 0.0)) == (
        (3.0, -1.5), None)


def test_entries_are_matched_by_name_not_by_position():
    got, reason = joint_command_voltages(joint_state(['motor_2', 'motor_1'], [2.0, -4.0]),
                                         (0.0, 0.0))
    assert reason is None and got == (-4.0, 2.0)


@pytest.mark.parametrize('names, effort, expected', [
    (['motor_1'], [5.0], (5.0, -2.0)),
    (['motor_2'], [5.0], (1.0, 5.0)),
])
def test_a_missing_motor_keeps_its_current_voltage(names, effort, expected):
    assert joint_command_voltages(joint_state(names, effort), (1.0, -2.0)) == (expected, None)


@pytest.mark.parametrize('msg, reason', [
    (joint_state([], []), REJECT_NO_JOINTS),
    (joint_state(['motor_1', 'motor_1'], [1.0, 2.0]), REJECT_DUPLICATE),
    (joint_state(['motor_1', 'motor_3'], [1.0, 2.0]), REJECT_UNKNOWN),
    (joint_state(['motor1'], [1.0]), REJECT_UNKNOWN),
    (joint_state(list(MOTOR_JOINTS) + list(AXIS_JOINTS), [1.0, 2.0]), REJECT_UNKNOWN),
    (joint_state(MOTOR_JOINTS, [1.0]), REJECT_MISALIGNED),
    (joint_state(MOTOR_JOINTS, [1.0, 2.0, 3.0]), REJECT_MISALIGNED),
    (joint_state(MOTOR_JOINTS, []), REJECT_MISALIGNED),
    (joint_state(MOTOR_JOINTS, [1.0, 2.0], position=[0.1, 0.2]), REJECT_NOT_EFFORT),
    (joint_state(MOTOR_JOINTS, [1.0, 2.0], velocity=[0.1, 0.2]), REJECT_NOT_EFFORT),
    (joint_state(MOTOR_JOINTS, [math.nan, 2.0]), REJECT_EFFORT_NOT_FINITE),
    (joint_state(MOTOR_JOINTS, [1.0, math.inf]), REJECT_EFFORT_NOT_FINITE),
    (joint_state(['motor_2'], [-math.inf]), REJECT_EFFORT_NOT_FINITE),
])
def test_bad_messages_are_rejected_with_the_reason(msg, reason):
    got, why = joint_command_voltages(msg, (1.0, 1.0))
    assert got is None and why.startswith(reason)


def test_rejections_are_counted_with_the_array_commands_and_keep_the_last_good_one():
    s, clock = stepper()
    assert s.guard.joint_command(joint_state(MOTOR_JOINTS, [3.0, 2.0])) is None
    assert s.guard.command([math.nan, 0.0]) is not None
    why = s.guard.joint_command(joint_state(MOTOR_JOINTS, [math.nan, 1.0]))
    assert why.startswith(REJECT_EFFORT_NOT_FINITE)
    why = s.guard.joint_command(joint_state(MOTOR_JOINTS, [1.0]))
    assert why.startswith(REJECT_MISALIGNED)
    assert s.guard.rejected_commands == 3 and s.guard.accepted_commands == 1
    assert s.guard.last_reject_reason == why
    assert s.guard.voltages == (3.0, 2.0)
    clock.t += 2 * T
    s.tick()
    assert (s.device.v1, s.device.v2) == (3.0, 2.0)


def test_both_command_paths_feed_the_same_watchdog():
    s, clock = stepper(command_timeout=0.1)
    s.guard.command([3.0, 3.0])
    clock.t += 0.08
    s.tick()
    # A JointState command 80 ms later restarts the timeout of the array command.
    assert s.guard.joint_command(joint_state(['motor_2'], [2.0])) is None
    clock.t += 0.08
    s.tick()
    assert not s.guard.watchdog_tripped and s.guard.voltages == (3.0, 2.0)
    clock.t += 0.03
    s.tick()
    assert s.guard.watchdog_tripped and s.guard.voltages == (0.0, 0.0)
    # After a trip a partial command starts from the 0 V in force, not the old 3 V.
    assert s.guard.joint_command(joint_state(['motor_2'], [1.0])) is None
    assert s.guard.voltages == (0.0, 1.0)
    assert not s.guard.watchdog_tripped


def test_joint_state_values_follow_the_kinematics():
    dev = CoreXYDevice(CoreXYParams(supply_voltage=5.0))
    for _ in range(300):
        dev.step(6.0, 2.0)  # v1 beyond the supply: saturates to 5 V
    position, velocity, effort = joint_state_values(dev)
    assert len(position) == len(velocity) == len(effort) == len(JOINT_NAMES) == 4
    r = dev.params.pulley_radius
    theta_1, theta_2, y, x = position
    assert x == dev.x and y == dev.y and x > 0.0
    assert r * (theta_1 + theta_2) / 2.0 == pytest.approx(x, rel=1e-12, abs=1e-15)
    assert r * (theta_1 - theta_2) / 2.0 == pytest.approx(y, rel=1e-12, abs=1e-15)
    omega_1, omega_2, dy, dx = velocity
    assert (dx, dy) == (dev.dx, dev.dy)
    assert r * (omega_1 + omega_2) / 2.0 == pytest.approx(dx, rel=1e-12, abs=1e-15)
    # The motors' effort is the applied (saturated) voltage; the axes' the belt force
    # the motors apply along them, (B v) / r with B = (Kt/R) [[1, 1], [1, -1]] (Eq. 38).
    assert effort[:2] == (5.0, 2.0) == (dev.v1, dev.v2)
    gain = dev.params.torque_constant / dev.params.motor_resistance
    assert effort[2] == pytest.approx(gain * (5.0 - 2.0) / r, rel=1e-12)
    assert effort[3] == pytest.approx(gain * (5.0 + 2.0) / r, rel=1e-12)
    assert JOINT_NAMES[:2] == MOTOR_JOINTS and JOINT_NAMES[2:] == AXIS_JOINTS


def test_the_published_joint_state_is_joint_state_values_and_serializes():
    from corexy_sim.ros.messages import MessageSet, rosbags_backend
    dev = CoreXYDevice()
    for _ in range(200):
        dev.step(3.0, 1.0)
    messages = MessageSet(rosbags_backend(STORE), 'base_link')
    messages.update(dev)
    raw = STORE.serialize_cdr(messages.joint_states, JointState.__msgtype__)
    msg = STORE.deserialize_cdr(raw, JointState.__msgtype__)
    assert list(msg.name) == list(JOINT_NAMES)
    position, velocity, effort = joint_state_values(dev)
    np.testing.assert_array_equal(msg.position, position)
    np.testing.assert_array_equal(msg.velocity, velocity)
    np.testing.assert_array_equal(msg.effort, effort)
    assert np.all(np.isfinite(msg.effort))
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == round(dev.t * 1e9)
