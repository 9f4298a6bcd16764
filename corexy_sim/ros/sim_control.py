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
simulation_interfaces' simulation control mapped onto the stepper, without rclpy.

The ROS 2 standard ``simulation_interfaces`` (ros-simulation, jazzy) has a
simulator offer GetSimulatorFeatures, Get/SetSimulationState (stopped,
playing, paused), ResetSimulation with a scope, StepSimulation and the
SimulateSteps action.  :class:`SimulationControl` decides what each request
means for :class:`~corexy_sim.ros.realtime.StepSchedule` and answers with
the standard's result codes; the node (``corexy_sim.ros.node``) only wraps it
in services, and only when the ``simulation_interfaces`` package is installed.

The constants below are the values of the standard's messages (checked against
them under ROS), so this module needs neither rclpy nor the package.

The mapping:

- **PLAYING**: stepping on the clock (or as fast as possible).  **PAUSED**:
  the clock steps nothing: paused, or lockstep (the simulation advances only
  when asked).  **STOPPED**: paused after a full reset (state and time).
- **StepSimulation** / **SimulateSteps** need PAUSED (the standard's rule):
  they advance the requested steps with the current command, publishing
  every step, and return when done.  A StepSimulation call holds the node's
  executor until it returns, so it takes at most :data:`MAX_SERVICE_STEPS`
  steps (a request for more is refused, nothing stepped); SimulateSteps hands
  the executor back between chunks and can be canceled, so it takes any number.
- **ResetSimulation** scopes: ``SCOPE_STATE`` puts the collar at rest at
  ``initial_x``, ``initial_y`` and forgets the command, and sim time (so
  ``/clock``) runs on; ``SCOPE_TIME`` sets sim time back to 0 (``/clock``
  jumps back); ``SCOPE_DEFAULT`` and ``SCOPE_ALL`` do both.  There are no
  spawned entities, so ``SCOPE_SPAWNED`` alone is unsupported.
"""

from typing import Any, Callable, NamedTuple, Optional, Tuple

# simulation_interfaces/msg/SimulationState
STATE_STOPPED, STATE_PLAYING, STATE_PAUSED, STATE_QUITTING = 0, 1, 2, 3
STATE_NO_WORLD, STATE_LOADING_WORLD = 4, 5
# simulation_interfaces/msg/Result
RESULT_FEATURE_UNSUPPORTED, RESULT_OK, RESULT_NOT_FOUND = 0, 1, 2
RESULT_INCORRECT_STATE, RESULT_OPERATION_FAILED = 3, 4
# simulation_interfaces/srv/SetSimulationState
ALREADY_IN_TARGET_STATE, STATE_TRANSITION_ERROR, INCORRECT_TRANSITION = 101, 102, 103
# simulation_interfaces/srv/ResetSimulation
SCOPE_DEFAULT, SCOPE_TIME, SCOPE_STATE, SCOPE_SPAWNED, SCOPE_ALL = 0, 1, 2, 4, 255
# simulation_interfaces/msg/SimulatorFeatures
SIMULATION_RESET, SIMULATION_RESET_TIME, SIMULATION_RESET_STATE = 20, 21, 22
SIMULATION_STATE_GETTING, SIMULATION_STATE_SETTING, SIMULATION_STATE_PAUSE = 24, 25, 26
STEP_SIMULATION_SINGLE, STEP_SIMULATION_MULTIPLE, STEP_SIMULATION_ACTION = 31, 32, 33

#: Most steps one StepSimulation call advances [steps]: 100 s of sim time at 1 ms,
#: a few seconds of wall time on this machine.  The call blocks the node (commands,
#: services, parameters) until it returns; longer runs go through SimulateSteps.
MAX_SERVICE_STEPS = 100_000

#: What the node supports (GetSimulatorFeatures).
FEATURES = (SIMULATION_RESET, SIMULATION_RESET_TIME, SIMULATION_RESET_STATE,
            SIMULATION_STATE_GETTING, SIMULATION_STATE_SETTING, SIMULATION_STATE_PAUSE,
            STEP_SIMULATION_SINGLE, STEP_SIMULATION_MULTIPLE, STEP_SIMULATION_ACTION)

STATE_NAMES = {STATE_STOPPED: 'stopped', STATE_PLAYING: 'playing', STATE_PAUSED: 'paused',
               STATE_QUITTING: 'quitting', STATE_NO_WORLD: 'no world',
               STATE_LOADING_WORLD: 'loading world'}

#: The services and the action, relative to the node (``~/``), as Gazebo names them.
SERVICE_NAMES = {
    'GetSimulatorFeatures': '~/get_simulator_features',
    'GetSimulationState': '~/get_simulation_state',
    'SetSimulationState': '~/set_simulation_state',
    'ResetSimulation': '~/reset_simulation',
    'StepSimulation': '~/step_simulation',
}
ACTION_NAME = '~/simulate_steps'


class Outcome(NamedTuple):
    """A result code of simulation_interfaces/msg/Result (or a service's own) and its text."""

    result: int
    message: str = ''

    @property
    def ok(self) -> bool:
        """Return True for RESULT_OK."""
        return self.result == RESULT_OK


def reset_scope(scope: int) -> Tuple[Optional[Tuple[bool, bool]], str]:
    """
    Decode a ResetSimulation scope into (reset the state, reset the time).

    :param scope: the request's bit field
    :returns: ((state, time), '') or (None, why it is unsupported)
    """
    if scope in (SCOPE_DEFAULT, SCOPE_ALL):
        return (True, True), ''
    if scope & ~(SCOPE_TIME | SCOPE_STATE):
        return None, (f'scope {scope} is not supported: only SCOPE_STATE (2), SCOPE_TIME (1), '
                      'both, SCOPE_DEFAULT or SCOPE_ALL (there are no spawned entities)')
    return (bool(scope & SCOPE_STATE), bool(scope & SCOPE_TIME)), ''


class SimulationControl:
    """
    The simulation state machine of one node.

    :param schedule: the node's :class:`~corexy_sim.ros.realtime.StepSchedule`
    :param reset: ``reset(state, time)`` resets the device (the collar to its
        initial position and/or sim time to 0) and returns None, or the reason
        it could not
    """

    def __init__(self, schedule: Any, reset: Callable[[bool, bool], Optional[str]]):
        self.schedule = schedule
        self._reset = reset
        self.stopped = False

    @property
    def state(self) -> int:
        """Return the simulation_interfaces state: STOPPED, PAUSED or PLAYING."""
        if self.stopped:
            return STATE_STOPPED
        if self.schedule.mode.on_request:
            return STATE_PAUSED
        return STATE_PLAYING

    def set_paused(self, paused: bool) -> None:
        """Pause or resume (``~/set_paused``); either leaves STOPPED."""
        self.stopped = False
        self.schedule.set_paused(paused)

    def set_state(self, target: int) -> Outcome:
        """
        Move to a target state (SetSimulationState).

        :param target: a simulation_interfaces/msg/SimulationState value
        """
        current = self.state
        name = STATE_NAMES.get(target, str(target))
        if target not in (STATE_STOPPED, STATE_PLAYING, STATE_PAUSED):
            return Outcome(RESULT_FEATURE_UNSUPPORTED,
                           f'state {name} is not supported (stop the node to quit; there are '
                           'no worlds to load)')
        if target == current:
            return Outcome(ALREADY_IN_TARGET_STATE, f'already {name}')
        if target == STATE_PLAYING:
            if self.schedule.lockstep:
                return Outcome(STATE_TRANSITION_ERROR, 'lockstep is on: the simulation '
                               'advances only when stepped; set the lockstep parameter to '
                               'false to play')
            self.set_paused(False)
        elif target == STATE_PAUSED:
            self.set_paused(True)
        else:
            reason = self._reset(True, True)
            if reason is not None:
                return Outcome(STATE_TRANSITION_ERROR, f'reset failed: {reason}')
            self.schedule.set_paused(True)
            self.stopped = True
        return Outcome(RESULT_OK, f'{STATE_NAMES[current]} -> {name}')

    def reset(self, scope: int) -> Outcome:
        """
        Reset by scope (ResetSimulation); the play state stays as it is.

        :param scope: the request's bit field (see :func:`reset_scope`)
        """
        decoded, why = reset_scope(scope)
        if decoded is None:
            return Outcome(RESULT_FEATURE_UNSUPPORTED, why)
        state, time = decoded
        reason = self._reset(state, time)
        if reason is not None:
            return Outcome(RESULT_OPERATION_FAILED, reason)
        what = ' and '.join(w for w, on in (('state', state), ('time', time)) if on)
        return Outcome(RESULT_OK, f'reset {what}')

    def check_steps(self, steps: int, limit: Optional[int] = None) -> Outcome:
        """
        Say whether ``steps`` steps may be stepped now (StepSimulation, SimulateSteps).

        :param steps: the requested number of steps
        :param limit: most steps allowed in one request (StepSimulation:
            :data:`MAX_SERVICE_STEPS`); None: no limit (SimulateSteps)
        """
        if self.state != STATE_PAUSED:
            return Outcome(RESULT_INCORRECT_STATE,
                           f'the simulation is {STATE_NAMES[self.state]}: stepping needs it '
                           'paused (SetSimulationState PAUSED, ~/set_paused or lockstep)')
        if steps < 1:
            return Outcome(RESULT_OPERATION_FAILED, 'steps must be >= 1')
        if limit is not None and steps > limit:
            return Outcome(RESULT_OPERATION_FAILED,
                           f'steps {steps} > {limit}, the most one StepSimulation call '
                           'advances (it blocks the node until done): use the '
                           'SimulateSteps action, which can be canceled')
        return Outcome(RESULT_OK)
