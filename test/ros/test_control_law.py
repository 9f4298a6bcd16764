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

"""The example controller's law and its lockstep trigger (no ROS needed)."""

import random

from corexy_sim.device import CoreXYDevice
from corexy_sim.ros.control_law import (axis_voltage, DEFAULT_BOUND_DIFF, DEFAULT_BOUND_SUM,
                                        motor_voltages, PeriodTrigger)
import pytest

STEP, PERIOD = 1_000_000, 4_000_000


def test_default_bounds_are_table_1s():
    # What the sim publishes on dead_zone at the defaults (the article's Eq. 58).
    device = CoreXYDevice()
    bound_sum, bound_diff = device.voltage_bound_sum, device.voltage_bound_diff
    assert DEFAULT_BOUND_SUM == pytest.approx(bound_sum, abs=1e-3)
    assert DEFAULT_BOUND_DIFF == pytest.approx(bound_diff, abs=1e-3)


def test_motor_voltages_invert_the_axis_voltages():
    v1, v2 = motor_voltages(5.0, 1.0)
    assert (v1 + v2, v1 - v2) == (5.0, 1.0)


def test_the_law_reaches_the_goal_on_the_device_and_holds_without_chatter():
    # Closed loop on the real device at 250 Hz: the breakaway push gets the collar
    # through the dead zone, and inside the tolerance the command is zero.
    device = CoreXYDevice()
    goal = (0.1, -0.05)
    bound_sum, bound_diff = device.voltage_bound_sum, device.voltage_bound_diff
    for _ in range(1000):  # 4 s
        ux = axis_voltage(goal[0] - device.x, device.dx, 30.0, 3.0, bound_sum, 0.5, 5e-4)
        uy = axis_voltage(goal[1] - device.y, device.dy, 30.0, 3.0, bound_diff, 0.5, 5e-4)
        for _ in range(4):
            device.step(*motor_voltages(ux, uy))
    assert abs(device.x - goal[0]) < 2e-3 and abs(device.y - goal[1]) < 2e-3
    assert axis_voltage(1e-4, 0.0, 30.0, 3.0, bound_sum, 0.5, 5e-4) == 0.0


def _burst(first, n=4):
    # The stamps of one period's states: (topic, stamp) for pose and twist.
    return [(topic, first + k * STEP) for k in range(n) for topic in ('pose', 'twist')]


@pytest.mark.parametrize('seed', range(5))
def test_trigger_answers_the_period_end_whatever_the_arrival_order(seed):
    rng = random.Random(seed)
    trigger = PeriodTrigger(PERIOD, STEP)
    trigger.commanded()
    answered = []
    first = 7 * STEP  # a sim time that ran on after a reset: not a multiple of the period
    for period in range(20):
        burst = _burst(first)
        poses = [m for m in burst if m[0] == 'pose']
        twists = [m for m in burst if m[0] == 'twist']
        # Each topic keeps its own order; the two interleave at random.
        merged, i, j = [], 0, 0
        while i < len(poses) or j < len(twists):
            if j == len(twists) or (i < len(poses) and rng.random() < 0.5):
                merged.append(poses[i])
                i += 1
            else:
                merged.append(twists[j])
                j += 1
        fired = [stamp for topic, stamp in merged if getattr(trigger, topic)(stamp)]
        assert fired == [first + PERIOD - STEP], (period, merged)
        answered += fired
        trigger.commanded()
        first += PERIOD
    assert answered == [7 * STEP + k * PERIOD + PERIOD - STEP for k in range(20)]


def test_trigger_waits_for_a_command_and_follows_time_set_back():
    trigger = PeriodTrigger(PERIOD, STEP)
    assert not any(getattr(trigger, t)(s) for t, s in _burst(STEP))  # no command yet
    trigger.commanded()
    assert [s for t, s in _burst(50 * STEP) if getattr(trigger, t)(s)] == [53 * STEP]
    trigger.commanded()  # then sim time set back to 0 by a reset
    assert [s for t, s in _burst(STEP) if getattr(trigger, t)(s)] == [4 * STEP]


def test_trigger_rejects_bad_periods():
    for period, step in ((0, 0), (STEP, 2 * STEP), (PERIOD, 0)):
        with pytest.raises(ValueError):
            PeriodTrigger(period, step)
