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
The example P position controller's law and its lockstep trigger, without rclpy.

:func:`axis_voltage` is the control law of ``ros2 run corexy_sim p_controller``
(:mod:`corexy_sim.ros.p_controller`, the rclpy node around it): per axis,
kp e - kd de plus the breakaway voltage in the direction of the error, and
zero inside a tolerance, where friction holds the collar without chatter.

:class:`PeriodTrigger` decides when the controller answers in a deterministic
closed loop: with the sim in lockstep and ``step_on_command``, each command
advances one control period, and the controller answers the state at the end
of that period, once both its pose and its twist (same stamp) are in.  Pose and
twist come on different topics in no fixed order; waiting for the pair is what
makes two runs bit-identical.
"""

import math
from typing import Optional, Tuple

from corexy_sim.errors import SettingError

#: What the controller subscribes to (relative to its namespace): the state it answers.
STATE_TOPICS = ('collar/pose', 'collar/twist', 'dead_zone')

#: Table 1 at P1 = P2 = 1 N: the static voltage bounds on |v1 + v2|, |v1 - v2| [V],
#: used until the first dead_zone message arrives (timer mode only).
DEFAULT_BOUND_SUM, DEFAULT_BOUND_DIFF = 2.801, 1.871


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


def motor_voltages(ux: float, uy: float) -> Tuple[float, float]:
    """
    Return (v1, v2) [V] from the axis voltages (ux, uy) = (v1 + v2, v1 - v2) [V].

    :param ux: the x axis' generalized voltage [V]
    :param uy: the y axis' generalized voltage [V]
    """
    return (ux + uy) / 2.0, (ux - uy) / 2.0


class PeriodTrigger:
    """
    Say when the state at the end of a control period is complete.

    Call :meth:`commanded` when a command goes out and feed every pose and
    twist stamp [ns] that comes back.  The sim (lockstep, ``step_on_command``)
    answers a command with the states of one period, the first stamped one
    step after the state it was computed from; the period ends ``period -
    step`` after that first stamp.  :meth:`pose` / :meth:`twist` return True
    once, when pose and twist of that end stamp are both in: the controller
    answers exactly that state, whatever order the topics arrive in.

    :param period_ns: the control period [ns] (the sim's lockstep_steps times its time_step)
    :param step_ns: the sim's time step [ns]
    """

    #: Stamps are whole nanoseconds of float sim time: allow their rounding.
    SLACK_NS = 1000

    def __init__(self, period_ns: int, step_ns: int):
        if step_ns < 1 or period_ns < step_ns:
            raise SettingError('step_ns', step_ns, f'need 1 <= step_ns <= period_ns = '
                               f'{period_ns!r}')
        self.period_ns, self.step_ns = int(period_ns), int(step_ns)
        self.pose_ns: Optional[int] = None
        self.twist_ns: Optional[int] = None
        self.target_ns: Optional[int] = None
        self.waiting = False

    def commanded(self) -> None:
        """Note that a command went out: wait for the end of the period it starts."""
        self.waiting, self.target_ns = True, None

    def pose(self, stamp_ns: int) -> bool:
        """Record a pose stamp [ns]; return True if the period's end state is complete."""
        self.pose_ns = stamp_ns
        return self._seen(stamp_ns)

    def twist(self, stamp_ns: int) -> bool:
        """Record a twist stamp [ns]; return True if the period's end state is complete."""
        self.twist_ns = stamp_ns
        return self._seen(stamp_ns)

    def _seen(self, stamp_ns: int) -> bool:
        if not self.waiting:
            return False
        if self.target_ns is None:
            self.target_ns = stamp_ns + self.period_ns - self.step_ns
        target = self.target_ns - self.SLACK_NS
        if self.pose_ns == self.twist_ns and self.pose_ns >= target:
            self.waiting = False
            return True
        return False
