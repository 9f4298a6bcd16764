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
A P position controller for corexy_sim with dead-zone compensation.

Run next to the sim: ``python3 examples/p_controller.py --ros-args -p goal_x:=0.1 -p
goal_y:=-0.05``.  It reads ``collar/pose``, ``collar/twist`` and the live
dead-zone bounds on ``dead_zone`` (they follow belt-tension changes), and
publishes ``motor_voltages`` every ``control_period``.

Per axis (x = v1 + v2, y = v1 - v2 in voltage, README: the model) the command is
kp e - kd de plus a push of the breakaway voltage in the direction of the
error (the static bound at rest, ``kinetic_ratio`` of it while moving), and
zero inside ``tolerance``, where friction holds the collar without chatter.
"""

import math
from typing import List, Optional

from geometry_msgs.msg import PoseStamped, TwistStamped
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

#: Defaults of the sim's Table 1 at P1 = P2 = 1 N, until dead_zone arrives [V].
DEFAULT_BOUND_SUM, DEFAULT_BOUND_DIFF = 2.801, 1.871
#: Entries of the dead_zone array (corexy_sim.ros.messages.DEAD_ZONE_FIELDS).
BOUND_SUM_INDEX, BOUND_DIFF_INDEX = 8, 9


def axis_voltage(error: float, rate: float, kp: float, kd: float, bound: float,
                 kinetic_ratio: float, tolerance: float) -> float:
    """
    Return one axis' generalized voltage [V] (v1 + v2 for x, v1 - v2 for y).

    :param error: goal minus position [m]
    :param rate: axis velocity [m/s]
    :param kp: proportional gain [V/m]
    :param kd: damping gain [V s/m]
    :param bound: the article's static voltage bound of the axis [V]
    :param kinetic_ratio: kinetic over static friction (0.5 for Table 1) [1]
    :param tolerance: no command inside this error [m]
    """
    if abs(error) < tolerance:
        return 0.0
    push = bound if abs(rate) < 1e-4 else kinetic_ratio * bound
    return kp * error - kd * rate + math.copysign(push, error)


class PController(Node):
    """Drive the collar of a corexy_sim node to (goal_x, goal_y)."""

    def __init__(self):
        super().__init__('corexy_p_controller')
        for name, value in (('goal_x', 0.1), ('goal_y', -0.05), ('kp', 30.0), ('kd', 3.0),
                            ('kinetic_ratio', 0.5), ('tolerance', 0.0005),
                            ('control_period', 0.004)):
            self.declare_parameter(name, value)
        self.x = self.y = self.dx = self.dy = None
        self.bound_sum, self.bound_diff = DEFAULT_BOUND_SUM, DEFAULT_BOUND_DIFF
        self.create_subscription(PoseStamped, 'collar/pose', self._on_pose, 10)
        self.create_subscription(TwistStamped, 'collar/twist', self._on_twist, 10)
        self.create_subscription(Float64MultiArray, 'dead_zone', self._on_dead_zone, 10)
        self.pub = self.create_publisher(
            Float64MultiArray, 'motor_voltages',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.msg = Float64MultiArray(data=[0.0, 0.0])
        self.create_timer(self._p('control_period'), self._control)

    def _p(self, name: str) -> float:
        return float(self.get_parameter(name).value)

    def _on_pose(self, msg: PoseStamped) -> None:
        self.x, self.y = msg.pose.position.x, msg.pose.position.y

    def _on_twist(self, msg: TwistStamped) -> None:
        self.dx, self.dy = msg.twist.linear.x, msg.twist.linear.y

    def _on_dead_zone(self, msg: Float64MultiArray) -> None:
        self.bound_sum = msg.data[BOUND_SUM_INDEX]
        self.bound_diff = msg.data[BOUND_DIFF_INDEX]

    def _control(self) -> None:
        if self.x is None or self.dx is None:
            return
        kp, kd, ratio, tol = (self._p(n) for n in ('kp', 'kd', 'kinetic_ratio', 'tolerance'))
        ux = axis_voltage(self._p('goal_x') - self.x, self.dx, kp, kd, self.bound_sum,
                          ratio, tol)
        uy = axis_voltage(self._p('goal_y') - self.y, self.dy, kp, kd, self.bound_diff,
                          ratio, tol)
        # (v1 + v2, v1 - v2) = (ux, uy)  ->  v1, v2
        self.msg.data[0] = (ux + uy) / 2.0
        self.msg.data[1] = (ux - uy) / 2.0
        self.pub.publish(self.msg)


def main(args: Optional[List[str]] = None) -> None:
    """Run the controller until Ctrl-C."""
    rclpy.init(args=args)
    node = PController()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
