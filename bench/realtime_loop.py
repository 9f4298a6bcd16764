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
The real-time loop: the node's stepping logic driven by a steady timer, without ROS.

:class:`corexy_sim.ros.realtime.RealTimeStepper` (the node's rclpy-free stepping
logic) advances a :class:`~corexy_sim.device.CoreXYDevice` from a loop that
sleeps to each timer deadline on the steady clock and, like an rclpy timer,
skips deadlines it has missed rather than bursting.  A command is sent every
10 ms (a circle, v0 = 2 V).  Reported: steps per wall second, dropped steps,
sim time against wall time at the end (drift), tick callback cost
percentiles and the process's CPU share (``time.process_time`` over wall).
"""

import math
import time

from bench_util import standalone_main
from corexy_sim.device import CoreXYDevice
from corexy_sim.ros import realtime
import numpy as np


def loop(seconds: float, timer_period: float, solver: str = 'zoh',
         time_step: float = 0.001) -> dict:
    """
    Drive the stepper from a steady timer for ``seconds`` of wall time.

    :param timer_period: timer period [s] (the node's ``timer_period``)
    :returns: plain data for the results file
    """
    device = CoreXYDevice(solver=solver)
    clock = time.monotonic
    # As the node builds it: the schedule and the command guard on one steady clock.
    schedule = realtime.StepSchedule(time_step, clock)
    guard = realtime.CommandGuard(clock, lambda: device.t, command_timeout=0.5)
    stepper = realtime.RealTimeStepper(device, schedule, guard)
    costs = []
    next_command = 0.0
    cpu0, wall0 = time.process_time(), clock()
    deadline = wall0
    end = wall0 + seconds
    while True:
        deadline += timer_period
        now = clock()
        if deadline > now:
            time.sleep(deadline - now)
        else:
            # Missed deadlines are skipped (an rclpy timer does not burst).
            deadline += math.floor((now - deadline) / timer_period) * timer_period
        if deadline >= end:
            break
        t0 = time.perf_counter()
        if device.t >= next_command:
            w = 2.0 * math.pi * device.t
            guard.command([2.0 * math.cos(w), 2.0 * math.sin(w)])
            next_command += 0.01
        stepper.tick()
        costs.append(time.perf_counter() - t0)
    # One last tick at the end, so the step count is compared with the due count.
    stepper.tick()
    wall = clock() - wall0
    cpu = time.process_time() - cpu0
    due = schedule.steps + schedule.dropped_steps
    c = np.array(costs) * 1e6
    return {
        'timer_period_s': timer_period, 'wall_s': wall, 'ticks': len(costs),
        'steps': schedule.steps, 'dropped_steps': schedule.dropped_steps,
        'steps_per_wall_s': schedule.steps / wall,
        'sim_minus_wall_s': device.t - wall, 'due_minus_done': due - schedule.steps,
        'max_steps_per_tick': stepper.statistics.max_steps_per_tick,
        'cpu_share': cpu / wall,
        'tick_cost_us': {f'p{q}': float(np.percentile(c, q)) for q in (50, 90, 99, 99.9)}
        | {'max': float(c.max())},
        'solver': solver,
    }


def run(quick: bool = False) -> dict:
    """
    Run the loop at a 1 ms timer (and the node's default 4 ms in full mode).

    :param quick: 0.3 s instead of 10 s, 1 ms timer only
    """
    seconds = 0.3 if quick else 10.0
    runs = [loop(seconds, 0.001)]
    if not quick:
        runs.append(loop(seconds, 0.004))
    return {'module': 'corexy_sim.ros.realtime', 'runs': runs}


def main() -> None:
    """Run the benchmark and print its results as JSON."""
    standalone_main(__doc__, 'realtime', run)


if __name__ == '__main__':
    main()
