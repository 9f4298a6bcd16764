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
The machine's joints and the sensor_msgs/JointState command protocol, without rclpy.

The joints are those of ``urdf/corexy.urdf.xacro``: the two motor pulleys
(continuous, angle [rad]) and the two prismatic axes, the gantry along y and
the collar along x on the gantry [m].  CoreXY's x, y = r (theta_1 +- theta_2) / 2
cannot be a URDF mimic joint, so the node publishes all four and
robot_state_publisher builds TF from them directly.

A JointState *command* is what ros2_control's
``joint_state_topic_hardware_interface/JointStateTopicSystem`` publishes from
its ``write()``: one entry per joint of its ``<ros2_control>`` block, the
``effort`` array holding the effort command interfaces.  Here ``effort`` is the
motor voltage [V].  :func:`joint_command_voltages` turns such a message into
``(v1, v2)``; the node then passes them through the same validation and
watchdog as a ``motor_voltages`` command
(:meth:`corexy_sim.ros.realtime.RealTimeStepper.joint_command`).
"""

import math
from typing import Any, Optional, Sequence, Tuple

#: The motor pulleys: JointState effort is the motor voltage [V].
MOTOR_JOINTS = ('motor_1', 'motor_2')
#: The prismatic axes: the gantry along y, the collar along x on the gantry [m].
AXIS_JOINTS = ('gantry_y', 'collar_x')
#: Order of the node's JointState output (motors first, as in the URDF).
JOINT_NAMES = MOTOR_JOINTS + AXIS_JOINTS

#: Why a JointState command was rejected (prefixes; the node logs the full text).
REJECT_NO_JOINTS = 'JointState command names no joint'
REJECT_DUPLICATE = 'JointState command names a joint twice'
REJECT_UNKNOWN = 'JointState command names a joint the node does not drive'
REJECT_MISALIGNED = 'JointState command arrays must be aligned with name'
REJECT_NOT_EFFORT = ('JointState command must carry effort (motor voltage [V]) only; '
                     'position and velocity must be empty')
REJECT_EFFORT_NOT_FINITE = 'JointState command effort entries must be finite numbers'


def joint_command_voltages(msg: Any, current: Tuple[float, float]
                           ) -> Tuple[Optional[Tuple[float, float]], Optional[str]]:
    """
    Read the motor voltages of a sensor_msgs/JointState command.

    Entries are matched by ``name``; a motor the message does not name keeps
    its ``current`` voltage.  The message is rejected as a whole (nothing
    changes) if it names no joint, names one twice or names a joint other than
    ``motor_1`` / ``motor_2``, if ``effort`` does not have one entry per name,
    if ``position`` or ``velocity`` is not empty (the motors take voltages
    only) or if an effort is NaN, Inf or not a number.

    :param msg: any object with the fields ``name``, ``position``,
        ``velocity`` and ``effort`` of sensor_msgs/JointState (rclpy or
        rosbags message)
    :param current: the voltages [V] in force now, ``(v1, v2)``, for the
        motors the message leaves out
    :returns: ``((v1, v2), None)`` [V] when accepted, ``(None, reason)`` when not
    """
    names: Sequence[str] = msg.name
    effort = msg.effort
    n = len(names)
    if n == 0:
        return None, REJECT_NO_JOINTS
    if len(set(names)) != n:
        return None, f'{REJECT_DUPLICATE}: {list(names)}'
    unknown = [name for name in names if name not in MOTOR_JOINTS]
    if unknown:
        return None, f'{REJECT_UNKNOWN}: {unknown} (commands: {", ".join(MOTOR_JOINTS)})'
    if len(effort) != n:
        return None, f'{REJECT_MISALIGNED}: {n} names, {len(effort)} effort entries'
    if len(msg.position) or len(msg.velocity):
        return None, (f'{REJECT_NOT_EFFORT}, got {len(msg.position)} position and '
                      f'{len(msg.velocity)} velocity entries')
    voltages = list(current)
    for name, value in zip(names, effort):
        if isinstance(value, bool) or not _finite(value):
            return None, f'{REJECT_EFFORT_NOT_FINITE}, got {name} = {value!r}'
        voltages[MOTOR_JOINTS.index(name)] = float(value)
    return (voltages[0], voltages[1]), None


def _finite(value: Any) -> bool:
    try:
        return math.isfinite(value)
    except TypeError:
        return False


def joint_state_values(state: Any) -> Tuple[Tuple[float, ...], Tuple[float, ...],
                                            Tuple[float, ...]]:
    """
    Return (position, velocity, effort) of :data:`JOINT_NAMES` for a device state.

    Motors: angle theta_k [rad], rate omega_k [rad/s], effort the applied
    voltage v_k [V] (after saturation: what the hardware interface's effort
    state must mean for its command of the same name).  Axes: the gantry's y and
    the collar's x [m], [m/s], and as effort the belt force the motors apply
    along the axis, (B v) / r [N] (``force_y``, ``force_x``).

    :param state: a device or :class:`~corexy_sim.device.DeviceState` (or a
        measured state)
    """
    return ((state.theta_1, state.theta_2, state.y, state.x),
            (state.omega_1, state.omega_2, state.dy, state.dx),
            (state.v1, state.v2, state.force_y, state.force_x))
