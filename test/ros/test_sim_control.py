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
simulation_interfaces' state machine on the real stepper and device (no ROS needed).

The constants are checked against the simulation_interfaces messages under
ROS (test_sim_node.py); the services themselves are tested there too.
"""

from corexy_sim.device import CoreXYDevice
from corexy_sim.ros import sim_control as sc
import pytest
from stepper_helpers import make_stepper


class Clock:
    """A steady clock [s] the test moves."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def make(lockstep=False):
    device = CoreXYDevice()
    clock = Clock()
    stepper = make_stepper(device, device.params.time_step, clock=clock, lockstep=lockstep)
    resets = []

    def reset(state, time):
        resets.append((state, time))
        t = device.t
        if state:
            device.reset(0.0, 0.0)
            if not time:
                device.set_time(t)
        elif time:
            device.set_time(0.0)
        stepper.restart()
        return None
    return sc.SimulationControl(stepper.schedule, reset), stepper, device, clock, resets


def test_playing_paused_stopped_transitions():
    control, stepper, device, clock, resets = make()
    assert control.state == sc.STATE_PLAYING
    assert control.set_state(sc.STATE_PLAYING).result == sc.ALREADY_IN_TARGET_STATE
    assert control.set_state(sc.STATE_PAUSED).ok and stepper.schedule.paused
    assert control.state == sc.STATE_PAUSED
    assert control.set_state(sc.STATE_STOPPED).ok
    assert control.state == sc.STATE_STOPPED and stepper.schedule.paused
    assert resets == [(True, True)]
    # Stopped -> paused starts paused without a step; -> playing resumes the clock.
    assert control.set_state(sc.STATE_PAUSED).ok and control.state == sc.STATE_PAUSED
    assert control.set_state(sc.STATE_PLAYING).ok and not stepper.schedule.paused
    clock.t += 0.01
    assert stepper.tick() == 10


def test_unsupported_states_are_refused_with_the_standard_code():
    control = make()[0]
    for target in (sc.STATE_QUITTING, sc.STATE_NO_WORLD, sc.STATE_LOADING_WORLD, 77):
        outcome = control.set_state(target)
        assert outcome.result == sc.RESULT_FEATURE_UNSUPPORTED and outcome.message
    assert control.state == sc.STATE_PLAYING


def test_lockstep_reads_as_paused_and_cannot_play():
    control, stepper, *_ = make(lockstep=True)
    assert control.state == sc.STATE_PAUSED
    outcome = control.set_state(sc.STATE_PLAYING)
    assert outcome.result == sc.STATE_TRANSITION_ERROR and 'lockstep' in outcome.message
    assert control.check_steps(5).ok


def test_stepping_needs_the_paused_state():
    control, stepper, *_ = make()
    assert control.check_steps(1).result == sc.RESULT_INCORRECT_STATE
    control.set_state(sc.STATE_STOPPED)
    assert control.check_steps(1).result == sc.RESULT_INCORRECT_STATE
    control.set_state(sc.STATE_PAUSED)
    assert control.check_steps(3).ok
    assert control.check_steps(0).result == sc.RESULT_OPERATION_FAILED
    # A blocking StepSimulation has a ceiling; the cancelable action has none.
    assert control.check_steps(sc.MAX_SERVICE_STEPS, sc.MAX_SERVICE_STEPS).ok
    refused = control.check_steps(2 ** 64 - 1, sc.MAX_SERVICE_STEPS)
    assert refused.result == sc.RESULT_OPERATION_FAILED and 'SimulateSteps' in refused.message
    assert control.check_steps(2 ** 64 - 1).ok
    stepper.schedule.request_steps(3)
    assert stepper.tick() == 3


@pytest.mark.parametrize('scope, expected', [
    (sc.SCOPE_DEFAULT, (True, True)), (sc.SCOPE_ALL, (True, True)),
    (sc.SCOPE_STATE, (True, False)), (sc.SCOPE_TIME, (False, True)),
    (sc.SCOPE_STATE | sc.SCOPE_TIME, (True, True))])
def test_reset_scopes(scope, expected):
    control, stepper, device, clock, resets = make()
    stepper.guard.command([3.0, 3.0])
    clock.t += 0.2
    stepper.tick()
    x, t = device.x, device.t
    assert x > 0.0 and t == pytest.approx(0.2)
    outcome = control.reset(scope)
    assert outcome.ok and resets == [expected]
    state, time = expected
    assert device.x == (0.0 if state else x)
    assert device.t == (0.0 if time else t)
    assert stepper.guard.voltages == (0.0, 0.0)  # the command is forgotten either way
    assert control.state == sc.STATE_PLAYING  # a reset keeps the play state


@pytest.mark.parametrize('scope', [sc.SCOPE_SPAWNED, sc.SCOPE_SPAWNED | sc.SCOPE_STATE, 8, 64])
def test_unsupported_scopes_change_nothing(scope):
    control, stepper, device, clock, resets = make()
    outcome = control.reset(scope)
    assert outcome.result == sc.RESULT_FEATURE_UNSUPPORTED and 'scope' in outcome.message
    assert resets == []


def test_failed_reset_is_reported():
    device = CoreXYDevice()
    stepper = make_stepper(device, device.params.time_step, clock=Clock())
    control = sc.SimulationControl(stepper.schedule,
                                   lambda state, time: 'initial x outside the limits')
    outcome = control.reset(sc.SCOPE_STATE)
    assert outcome.result == sc.RESULT_OPERATION_FAILED and 'initial x' in outcome.message
    outcome = control.set_state(sc.STATE_STOPPED)
    assert outcome.result == sc.STATE_TRANSITION_ERROR and control.state == sc.STATE_PLAYING


def test_set_paused_leaves_stopped():
    control, stepper, *_ = make()
    control.set_state(sc.STATE_STOPPED)
    control.set_paused(False)
    assert control.state == sc.STATE_PLAYING and not stepper.schedule.paused
