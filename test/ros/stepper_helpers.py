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

"""Build a RealTimeStepper from one set of keywords, as the node builds it (no ROS)."""

import inspect
import time

from corexy_sim.ros.realtime import CommandGuard, RealTimeStepper, StepSchedule

_SCHEDULE = set(inspect.signature(StepSchedule).parameters) - {'time_step', 'clock'}
_GUARD = {'command_timeout'}


def make_stepper(device, time_step, clock=time.monotonic, stats_window=1.0, **settings):
    """
    Return a stepper of ``device`` on ``clock``; each setting goes to the piece it names.

    :param settings: StepSchedule's keywords (real_time_factor, lockstep, ...) and
        CommandGuard's ``command_timeout``
    """
    unknown = set(settings) - _SCHEDULE - _GUARD
    if unknown:
        raise TypeError(f'unknown stepper settings {sorted(unknown)}')
    schedule = StepSchedule(time_step, clock,
                            **{k: v for k, v in settings.items() if k in _SCHEDULE})
    guard = CommandGuard(clock, lambda: device.t,
                         **{k: v for k, v in settings.items() if k in _GUARD})
    return RealTimeStepper(device, schedule, guard, stats_window)
