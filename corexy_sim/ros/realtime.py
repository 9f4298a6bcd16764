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
Fixed-step stepping against a steady clock, without rclpy.

A 1 kHz timer jitters and skips late periods, so the node does not step once
per callback.  Each tick asks :class:`RealTimeStepper` how many fixed steps of
``time_step`` are due by the steady clock since an anchor, and advances that
many (at most ``max_catch_up_steps``; the rest are dropped and counted, so
sim time falls behind by exactly the dropped steps and never races to catch
up a long stall).  Because the due count is computed from the anchor, not
summed from tick periods, sim time does not drift from wall time.

Three other ways to advance: *lockstep* (only the steps asked for with
:meth:`RealTimeStepper.request_steps`, optionally a control period per
accepted command: ``step_on_command``), stepping while *paused* on request
(simulation_interfaces' StepSimulation), and *as fast as possible* (a fixed
chunk every tick, no clock, nothing dropped).  Wherever the clock does not
drive the steps, the watchdog counts sim time.

The stepper also owns the command path: validation of ``[v1, v2]`` commands
(from ``motor_voltages`` or, by joint name, from a sensor_msgs/JointState
command), the last good command, and the command watchdog.
"""

import math
import time
from typing import Any, Callable, Dict, Optional, Sequence

from corexy_sim.errors import CoreXYError, SettingError
from corexy_sim.ros.command_cdr import (CommandDecodeError, decode_float64_array,
                                        decode_joint_state)
from corexy_sim.ros.joints import joint_command_voltages

#: Why a command was rejected (the node logs these, throttled).
REJECT_LENGTH = 'command must have exactly 2 entries [v1, v2]'
REJECT_NOT_FINITE = 'command entries must be finite numbers (no NaN or Inf)'
#: A finite command the device refused mid-step (the state would not stay finite).
REJECT_BY_DEVICE = 'command refused by the device; 0 V applied instead'

# The due count is floor(elapsed / T); elapsed is a difference of floats, so a
# tick landing exactly on a step boundary may compute 3.9999999.  The slack (a
# millionth of a step, 1 ns at T = 1 ms, well above the rounding of a steady
# clock in float seconds after days of uptime) rounds such ties up.
_TIE_SLACK = 1e-6


class RealTimeStepper:
    """
    Decide how many fixed steps are due, advance a device, and guard its command.

    :param device: any object with ``step(v1, v2)`` and ``t`` [s] (a CoreXYDevice)
    :param time_step: the fixed step T [s]
    :param clock: steady clock returning seconds (default :func:`time.monotonic`)
    :param real_time_factor: sim seconds per wall second (> 0)
    :param max_catch_up_steps: most steps one tick may advance (>= 1)
    :param command_timeout: watchdog timeout [s]; 0 disables the watchdog
    :param lockstep: advance only on :meth:`request_steps`, never by the clock
    :param lockstep_steps: steps one control period has: what a ``~/step`` call
        or, with ``step_on_command``, an accepted command asks for (>= 1)
    :param step_on_command: in lockstep, every accepted command requests
        ``lockstep_steps`` steps (deterministic closed loops)
    :param as_fast_as_possible: outside lockstep, advance ``fast_chunk`` steps
        every tick regardless of the clock (no drops, sim time runs ahead)
    :param fast_chunk: steps per tick in the as-fast-as-possible mode (>= 1)
    :param stats_window: width [s] of the window the step rate is measured over
    """

    def __init__(self, device: Any, time_step: float,
                 clock: Callable[[], float] = time.monotonic,
                 real_time_factor: float = 1.0, max_catch_up_steps: int = 1000,
                 command_timeout: float = 0.5, lockstep: bool = False,
                 stats_window: float = 1.0, lockstep_steps: int = 1,
                 step_on_command: bool = False, as_fast_as_possible: bool = False,
                 fast_chunk: int = 1):
        if not (math.isfinite(time_step) and time_step > 0.0):
            raise SettingError('time_step', time_step, 'must be > 0')
        self.device = device
        self.time_step = float(time_step)
        self.clock = clock
        self.check_real_time_factor(real_time_factor)
        self.check_max_catch_up_steps(max_catch_up_steps)
        self.check_command_timeout(command_timeout)
        self.check_step_count(lockstep_steps)
        self.check_step_count(fast_chunk)
        self.real_time_factor = float(real_time_factor)
        self.max_catch_up_steps = int(max_catch_up_steps)
        self.command_timeout = float(command_timeout)
        self.lockstep = bool(lockstep)
        self.lockstep_steps = int(lockstep_steps)
        self.step_on_command = bool(step_on_command)
        self.as_fast_as_possible = bool(as_fast_as_possible)
        self.fast_chunk = int(fast_chunk)
        self.paused = False
        self.stats_window = float(stats_window)
        # Counters since construction; a reset of the device does not clear them.
        self.steps = 0
        self.dropped_steps = 0
        self.rejected_commands = 0
        self.accepted_commands = 0
        self.watchdog_trips = 0
        self.ticks = 0
        self.max_steps_per_tick = 0
        self.last_reject_reason = ''
        self.last_stamp_ns = 0
        self.pending_steps = 0
        # The command: last good [v1, v2] [V] and when it came (steady s, sim s).
        self.v1 = self.v2 = 0.0
        self._command_wall: Optional[float] = None
        self._command_sim = 0.0
        self.watchdog_tripped = False
        #: Age [s] of the last good command when the watchdog last tripped: at most
        #: command_timeout plus one tick while the ticks keep time.
        self.watchdog_trip_age = math.nan
        now = clock()
        self._anchor(now)
        self._window_start, self._window_steps, self._window_dropped = now, 0, 0
        self.step_rate = 0.0
        self.dropped_recent = 0

    # -- configuration ----------------------------------------------------------------

    @staticmethod
    def check_real_time_factor(value: float) -> None:
        """Raise SettingError unless ``value`` is a finite number > 0 (sim s per wall s)."""
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
            raise SettingError('real_time_factor', value, 'must be finite and > 0')

    @staticmethod
    def check_max_catch_up_steps(value: int) -> None:
        """Raise SettingError unless ``value`` is an int >= 1 (steps)."""
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise SettingError('max_catch_up_steps', value, 'must be an int >= 1')

    @staticmethod
    def check_step_count(value: int) -> None:
        """Raise SettingError unless ``value`` is an int >= 1 (steps)."""
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise SettingError('step count', value, 'must be an int >= 1')

    @staticmethod
    def check_command_timeout(value: float) -> None:
        """Raise SettingError unless ``value`` is a finite number >= 0 [s] (0 disables)."""
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
            raise SettingError('command_timeout', value, 'must be >= 0 (0 disables)')

    def _anchor(self, now: float) -> None:
        # Steps due at wall time w: anchor_steps + floor((w - anchor_wall) rtf / T).
        self._anchor_wall = now
        self._anchor_steps = self.steps + self.dropped_steps

    def set_real_time_factor(self, value: float) -> None:
        """
        Change the real-time factor from now on (no burst, no jump of sim time).

        :param value: sim seconds per wall second, > 0
        :raises ValueError: if not finite and positive
        """
        self.check_real_time_factor(value)
        self._anchor(self.clock())
        self.real_time_factor = float(value)

    def set_max_catch_up_steps(self, value: int) -> None:
        """Change the per-tick cap (an int >= 1)."""
        self.check_max_catch_up_steps(value)
        self.max_catch_up_steps = int(value)

    def set_command_timeout(self, value: float) -> None:
        """Change the watchdog timeout [s]; 0 disables it."""
        self.check_command_timeout(value)
        self.command_timeout = float(value)

    def set_paused(self, paused: bool) -> None:
        """
        Pause or resume the clock-driven stepping.

        On resume the anchor moves to now, so the paused wall time is not caught
        up, and steps still pending from requests while paused are forgotten.
        """
        if self.paused and not paused:
            self._anchor(self.clock())
            if not self.lockstep:
                self.pending_steps = 0
        self.paused = bool(paused)

    def set_lockstep(self, lockstep: bool) -> None:
        """Switch lockstep on or off; leaving it re-anchors to now (no burst)."""
        if self.lockstep and not lockstep:
            self._anchor(self.clock())
        self.lockstep = bool(lockstep)
        self.pending_steps = 0

    def set_lockstep_steps(self, n: int) -> None:
        """Change the steps of one control period (``~/step``, ``step_on_command``)."""
        self.check_step_count(n)
        self.lockstep_steps = int(n)

    def set_step_on_command(self, enabled: bool) -> None:
        """In lockstep, advance one control period per accepted command (or stop doing so)."""
        self.step_on_command = bool(enabled)

    def set_as_fast_as_possible(self, enabled: bool) -> None:
        """Step as fast as the loop can, or back to the clock (re-anchored: no burst)."""
        if self.as_fast_as_possible and not enabled:
            self._anchor(self.clock())
        self.as_fast_as_possible = bool(enabled)

    @property
    def on_request(self) -> bool:
        """Return True when only requested steps run (lockstep or paused)."""
        return self.lockstep or self.paused

    @property
    def sim_time_watchdog(self) -> bool:
        """Return True when the watchdog counts sim time (no clock drives the steps)."""
        return self.lockstep or self.paused or self.as_fast_as_possible

    def request_steps(self, n: int) -> None:
        """
        Ask for n more steps in lockstep mode or while paused; :meth:`tick` advances them.

        :raises ValueError: if n is not a positive int, or neither lockstep nor paused
        """
        self.check_step_count(n)
        if not self.on_request:
            raise CoreXYError('steps can only be requested in lockstep mode or while paused')
        self.pending_steps += n

    def resync(self) -> None:
        """
        Re-anchor the clock to now: steps due so far are neither run nor dropped.

        For the start of a loop that begins some time after construction.
        """
        self._anchor(self.clock())

    def restart(self) -> None:
        """
        Forget the command and re-anchor the clock, e.g. after the device was reset.

        Counters are kept (they describe the node's life, not the episode).
        """
        self.v1 = self.v2 = 0.0
        self._command_wall = None
        self._command_sim = 0.0
        self.watchdog_tripped = False
        self.pending_steps = 0
        self._anchor(self.clock())

    # -- commands ----------------------------------------------------------------------

    def command(self, data: Sequence[float]) -> Optional[str]:
        """
        Take a voltage command ``[v1, v2]`` [V]; return None if accepted, else the reason.

        A rejected command (wrong length, NaN, Inf, not a number) is counted and
        the last good command stays in force.  Values beyond the supply voltage
        are accepted: the device saturates them and flags it.
        """
        if len(data) != 2:
            return self._reject(REJECT_LENGTH + f', got {len(data)}')
        v1, v2 = data[0], data[1]
        try:
            ok = math.isfinite(v1) and math.isfinite(v2)
        except (TypeError, OverflowError):   # not a number, an int beyond a float
            ok = False
        if not ok or isinstance(v1, bool) or isinstance(v2, bool):
            return self._reject(REJECT_NOT_FINITE + f', got [{v1!r}, {v2!r}]')
        self.v1, self.v2 = float(v1), float(v2)
        self._command_wall = self.clock()
        self._command_sim = self.device.t
        self.watchdog_tripped = False
        self.accepted_commands += 1
        if self.step_on_command and self.lockstep and not self.paused:
            # One control period per command: the sequence of states then depends
            # on the sequence of commands only, not on when they arrive.
            self.pending_steps += self.lockstep_steps
        return None

    def joint_command(self, msg: Any) -> Optional[str]:
        """
        Take a sensor_msgs/JointState command; return None if accepted, else the reason.

        Entries are matched by name, ``effort`` is the motor voltage [V]; a
        motor the message leaves out keeps the voltage applied now (0 V after a
        watchdog trip or before the first command).  The voltages then pass
        through :meth:`command`, so both command paths share the validation,
        the counters and the watchdog.  See
        :func:`corexy_sim.ros.joints.joint_command_voltages` for the rules.
        """
        voltages, reason = joint_command_voltages(msg, self.voltages)
        if reason is not None:
            return self._reject(reason)
        return self.command(voltages)

    def joint_command_cdr(self, data: bytes) -> Optional[str]:
        """
        Take a serialized sensor_msgs/JointState command (CDR bytes, as rclpy's raw take).

        Decoded by :func:`corexy_sim.ros.command_cdr.decode_joint_state`, then
        :meth:`joint_command`; bytes that do not decode are rejected (and counted)
        with the decoder's reason.  An accepted command's header stamp [ns] is
        left in :attr:`last_stamp_ns` (0 if unstamped).

        :returns: None if accepted, else the reason
        """
        try:
            msg = decode_joint_state(data)
        except CommandDecodeError as error:
            return self._reject(str(error))
        reason = self.joint_command(msg)
        if reason is None:
            self.last_stamp_ns = msg.stamp_ns
        return reason

    def command_cdr(self, data: bytes) -> Optional[str]:
        """
        Take a serialized std_msgs/Float64MultiArray ``[v1, v2]`` command (CDR bytes).

        :returns: None if accepted, else the reason (bytes that do not decode included)
        """
        try:
            values = decode_float64_array(data)
        except CommandDecodeError as error:
            return self._reject(str(error))
        return self.command(values)

    def _reject(self, reason: str) -> str:
        self.rejected_commands += 1
        self.last_reject_reason = reason
        return reason

    def _watchdog(self, now: float) -> None:
        # Runs once per tick in real time, once per step otherwise.
        if self._command_wall is None or self.command_timeout <= 0.0 or self.watchdog_tripped:
            return
        if self.sim_time_watchdog:
            # Lockstep is for deterministic tests and the fast mode outruns the
            # wall clock: wall time between steps is meaningless there, so the
            # timeout counts sim time since the command.
            age = self.device.t - self._command_sim
        else:
            age = now - self._command_wall
        if age >= self.command_timeout:
            self.watchdog_tripped = True
            self.watchdog_trips += 1
            self.watchdog_trip_age = age

    @property
    def voltages(self) -> tuple:
        """Return the voltages [V] the next step applies: the command, or zeros on timeout."""
        if self.watchdog_tripped:
            return 0.0, 0.0
        return self.v1, self.v2

    # -- stepping ----------------------------------------------------------------------

    def due_steps(self, now: float) -> int:
        """Return how many steps are due at steady time ``now`` [s] (before the cap)."""
        if self.on_request:
            return self.pending_steps
        if self.as_fast_as_possible:
            return self.fast_chunk
        elapsed = (now - self._anchor_wall) * self.real_time_factor / self.time_step
        target = self._anchor_steps + int(math.floor(elapsed + _TIE_SLACK))
        return max(0, target - self.steps - self.dropped_steps)

    def tick(self, on_step: Optional[Callable[[], None]] = None) -> int:
        """
        Advance every due step (at most the cap); call ``on_step()`` after each.

        In real time, due steps beyond the cap are dropped and counted; in
        lockstep (or paused) they stay pending for the next tick; the fast mode
        never has more than ``fast_chunk`` due and drops nothing.

        :returns: the number of steps advanced
        """
        now = self.clock()
        self.ticks += 1
        due = self.due_steps(now)
        cap = self.max_catch_up_steps
        requested = self.on_request
        if due > cap:
            if requested:
                self.pending_steps -= cap
            elif not self.as_fast_as_possible:
                self.dropped_steps += due - cap
                self._window_dropped += due - cap
            due = cap
        elif requested:
            self.pending_steps -= due
        device = self.device
        per_step_watchdog = self.sim_time_watchdog
        if not per_step_watchdog:
            self._watchdog(now)
        for _ in range(due):
            if per_step_watchdog:
                self._watchdog(now)
            if self.watchdog_tripped:
                device.step(0.0, 0.0)
            else:
                try:
                    device.step(self.v1, self.v2)
                except ValueError as error:
                    # The device refused a finite command (e.g. an unsaturated huge voltage
                    # would overflow the state): drop it, as a rejected one, and go on at 0 V.
                    self._reject(f'{REJECT_BY_DEVICE}: {error}')
                    self.v1 = self.v2 = 0.0
                    device.step(0.0, 0.0)
            self.steps += 1
            if on_step is not None:
                on_step()
        if due > self.max_steps_per_tick:
            self.max_steps_per_tick = due
        self._window_steps += due
        self._update_rate(now)
        return due

    def _update_rate(self, now: float) -> None:
        span = now - self._window_start
        if span >= self.stats_window:
            self.step_rate = self._window_steps / span
            self.dropped_recent = self._window_dropped
            self._window_start, self._window_steps, self._window_dropped = now, 0, 0

    # -- statistics ----------------------------------------------------------------------

    @property
    def sim_lag(self) -> float:
        """Return how far sim time trails the clock [s] (the dropped steps), real time only."""
        return self.dropped_steps * self.time_step

    def stats(self) -> Dict[str, Any]:
        """
        Return the loop statistics for /diagnostics.

        ``step_rate`` is steps per wall second over the last window (1/T times
        the real-time factor when keeping up); ``dropped_steps_recent`` the
        drops in that window.
        """
        return {
            'step_rate': self.step_rate,
            'steps': self.steps,
            'dropped_steps': self.dropped_steps,
            'dropped_steps_recent': self.dropped_recent,
            'max_steps_per_tick': self.max_steps_per_tick,
            'ticks': self.ticks,
            'accepted_commands': self.accepted_commands,
            'rejected_commands': self.rejected_commands,
            'last_reject_reason': self.last_reject_reason,
            'watchdog': self.watchdog_tripped,
            'watchdog_trips': self.watchdog_trips,
            'watchdog_trip_age': self.watchdog_trip_age,
            'command_timeout': self.command_timeout,
            'real_time_factor': self.real_time_factor,
            'paused': self.paused,
            'lockstep': self.lockstep,
            'step_on_command': self.step_on_command,
            'as_fast_as_possible': self.as_fast_as_possible,
            'pending_steps': self.pending_steps,
        }


class CommandLatency:
    """
    Time from a stamped command to the first tick that steps with it, per window.

    The node calls :meth:`stamped` when it accepts a command that carries a
    header stamp (a JointState from JointStateTopicSystem, stamped in its
    ``write()``) and :meth:`applied` after a tick that advanced steps.  Both
    times are nanoseconds of the same clock (the system clock: ROS time when
    the controller does not use sim time); a latency outside [0, 1 s) means the
    clocks differ (e.g. a controller on ``use_sim_time``) and is not counted.
    """

    #: Latencies at or beyond this are clock mismatches, not latencies [ns].
    LIMIT_NS = 1_000_000_000

    def __init__(self):
        self._pending_ns = 0
        self.reset_window()

    def reset_window(self) -> None:
        """Start a new window (the node does this after each /diagnostics)."""
        self.count = 0
        self.total_ns = 0
        self.max_ns = 0

    def stamped(self, stamp_ns: int) -> None:
        """Note an accepted command stamped at ``stamp_ns``; 0 (no stamp) is ignored."""
        if stamp_ns > 0:
            self._pending_ns = stamp_ns

    @property
    def pending(self) -> bool:
        """Return True while a stamped command waits for its first step."""
        return self._pending_ns > 0

    def applied(self, now_ns: int) -> None:
        """Record the latency of the pending command, now that a tick stepped with it."""
        latency = now_ns - self._pending_ns
        self._pending_ns = 0
        if 0 <= latency < self.LIMIT_NS:
            self.count += 1
            self.total_ns += latency
            self.max_ns = max(self.max_ns, latency)

    def stats(self) -> Dict[str, Any]:
        """Return the window's ``command_latency_mean`` / ``_max`` [s] and their count."""
        mean = self.total_ns / self.count / 1e9 if self.count else math.nan
        return {'command_latency_mean': mean,
                'command_latency_max': self.max_ns / 1e9 if self.count else math.nan,
                'command_latency_count': self.count}
