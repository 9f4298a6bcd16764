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
The example P position controller for corexy_sim, with dead-zone compensation.

``ros2 run corexy_sim p_controller --ros-args -p goal_x:=0.1 -p goal_y:=-0.05`` next
to the sim.  It reads ``collar/pose``, ``collar/twist`` and the live dead-zone
bounds on ``dead_zone`` (they follow belt-tension changes), and publishes
``motor_voltages``.  The law is :func:`corexy_sim.ros.control_law.axis_voltage`.

Two ways to run:

- **timer** (default): a command every ``control_period`` of this node's clock,
  from the newest state, as a real controller does.
- **lockstep** (``lockstep:=true``, with the sim's ``lockstep`` and
  ``step_on_command`` and ``lockstep_steps`` = control_period / time_step): a
  command answers the state at the end of each period
  (:class:`~corexy_sim.ros.control_law.PeriodTrigger`), so two runs of the same
  goal give bit-identical pose sequences.  The first command is 0 V (there is
  no state before the sim steps); a command is sent again if no state came back
  for ``resend_timeout`` (a lost message), which is logged and counted.
"""

from typing import List, Optional

from corexy_sim.ros.control_law import (axis_voltage, DEFAULT_BOUND_DIFF, DEFAULT_BOUND_SUM,
                                        motor_voltages, PeriodTrigger, STATE_TOPICS)
from corexy_sim.ros.messages import DEAD_ZONE_FIELDS
from corexy_sim.ros.spin import spin_node
from corexy_sim.ros.topics import COMMAND
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

NODE_NAME = 'corexy_p_controller'
BOUND_SUM_INDEX = DEAD_ZONE_FIELDS.index('voltage_bound_sum')
BOUND_DIFF_INDEX = DEAD_ZONE_FIELDS.index('voltage_bound_diff')
#: Parameters with their defaults: goal [m], gains [V/m, V s/m], kinetic/static
#: ratio [1], tolerance [m], control period [s], the sim's time step [s], lockstep,
#: resend timeout [s].
PARAMETERS = (('goal_x', 0.1), ('goal_y', -0.05), ('kp', 30.0), ('kd', 3.0),
              ('kinetic_ratio', 0.5), ('tolerance', 0.0005), ('control_period', 0.004),
              ('sim_time_step', 0.001), ('lockstep', False), ('resend_timeout', 1.0))


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class PController(Node):
    """
    Drive the collar of a corexy_sim node to (goal_x, goal_y).

    :param kwargs: passed to :class:`rclpy.node.Node` (``context``,
        ``parameter_overrides``, ``namespace``, ...)
    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        for name, value in PARAMETERS:
            self.declare_parameter(name, value)
        self.x = self.y = self.dx = self.dy = None
        self.bound_sum, self.bound_diff = DEFAULT_BOUND_SUM, DEFAULT_BOUND_DIFF
        self.have_bounds = False
        self.commands = 0
        self.resends = 0
        self.lockstep = bool(self._p('lockstep'))
        # Lockstep needs each state of a period: reliable and deep enough for them.  The
        # timer acts on the newest state only: with a queue, an executor that fell behind
        # the 1 kHz states (a loaded machine) took them oldest first and controlled on
        # states up to the queue's length (100 ms) old.
        state_qos = QoSProfile(depth=100 if self.lockstep else 1,
                               reliability=ReliabilityPolicy.RELIABLE)
        pose, twist, dead_zone = STATE_TOPICS
        self.create_subscription(PoseStamped, pose, self._on_pose, state_qos)
        self.create_subscription(TwistStamped, twist, self._on_twist, state_qos)
        self.create_subscription(Float64MultiArray, dead_zone, self._on_dead_zone, state_qos)
        self.pub = self.create_publisher(
            Float64MultiArray, COMMAND.name,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.msg = Float64MultiArray(data=[0.0, 0.0])
        period = self._p('control_period')
        if self.lockstep:
            self.trigger = PeriodTrigger(int(round(period * 1e9)),
                                         int(round(self._p('sim_time_step') * 1e9)))
            self._last_sent = None
            self._state_since_sent = False
            self.create_timer(0.05, self._watch)
        else:
            self.create_timer(period, self._control)

    def _p(self, name: str) -> float:
        value = self.get_parameter(name).value
        return value if isinstance(value, bool) else float(value)

    # -- inputs -----------------------------------------------------------------------

    def _on_pose(self, msg: PoseStamped) -> None:
        self.x, self.y = msg.pose.position.x, msg.pose.position.y
        if self.lockstep:
            self._state_since_sent = True
            if self.trigger.pose(_ns(msg.header.stamp)):
                self._answer()

    def _on_twist(self, msg: TwistStamped) -> None:
        self.dx, self.dy = msg.twist.linear.x, msg.twist.linear.y
        if self.lockstep:
            self._state_since_sent = True
            if self.trigger.twist(_ns(msg.header.stamp)):
                self._answer()

    def _on_dead_zone(self, msg: Float64MultiArray) -> None:
        self.bound_sum = msg.data[BOUND_SUM_INDEX]
        self.bound_diff = msg.data[BOUND_DIFF_INDEX]
        self.have_bounds = True
        if self.lockstep and self._pending_answer:
            self._answer()

    _pending_answer = False

    # -- the law -------------------------------------------------------------------------

    def _voltages(self):
        kp, kd, ratio, tol = (self._p(n) for n in ('kp', 'kd', 'kinetic_ratio', 'tolerance'))
        ux = axis_voltage(self._p('goal_x') - self.x, self.dx, kp, kd, self.bound_sum,
                          ratio, tol)
        uy = axis_voltage(self._p('goal_y') - self.y, self.dy, kp, kd, self.bound_diff,
                          ratio, tol)
        return motor_voltages(ux, uy)

    def _send(self, v1: float, v2: float) -> None:
        self.msg.data[0], self.msg.data[1] = v1, v2
        self.pub.publish(self.msg)
        self.commands += 1

    def _control(self) -> None:
        if self.x is None or self.dx is None:
            return
        self._send(*self._voltages())

    # -- lockstep ------------------------------------------------------------------------

    def _answer(self) -> None:
        # The bounds are constant for a parameter set, but the first ones must be
        # in: the defaults are only close to them, and a run must not depend on
        # which topic came first.
        if not self.have_bounds:
            self._pending_answer = True
            return
        self._pending_answer = False
        self._lockstep_send(*self._voltages())

    def _lockstep_send(self, v1: float, v2: float) -> None:
        self.trigger.commanded()
        self._state_since_sent = False
        self._last_sent = (v1, v2, self.get_clock().now().nanoseconds)
        self._send(v1, v2)

    def _watch(self) -> None:
        if self._last_sent is None:
            # Nothing to answer before the sim steps: start it with 0 V once it listens.
            if self.pub.get_subscription_count() > 0:
                self._lockstep_send(0.0, 0.0)
            return
        v1, v2, sent = self._last_sent
        age = (self.get_clock().now().nanoseconds - sent) * 1e-9
        if not self._state_since_sent and age > self._p('resend_timeout'):
            self.resends += 1
            self.get_logger().warning(f'no state {age:.2f} s after the last command: sent '
                                      f'again ({self.resends} so far)')
            self._lockstep_send(v1, v2)


def main(args: Optional[List[str]] = None) -> None:
    """Run the controller until Ctrl-C or an external shutdown."""
    spin_node(PController, args, name=NODE_NAME)


if __name__ == '__main__':
    main()
