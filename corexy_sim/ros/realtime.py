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
per callback.  Each tick asks :class:`StepSchedule` how many fixed steps of
``time_step`` are due by the steady clock since an anchor, and advances that
many (at most ``max_catch_up_steps``; the rest are dropped and counted, so
sim time falls behind by exactly the dropped steps and never races to catch
up a long stall).  Because the due count is computed from the anchor, not
summed from tick periods, sim time does not drift from wall time.

Three other ways to advance, each a :class:`Mode`: *lockstep* (only the steps
asked for with :meth:`StepSchedule.request_steps`, optionally a control period
per accepted command: ``step_on_command``), stepping while *paused* on request
(simulation_interfaces' StepSimulation), and *as fast as possible* (a fixed
chunk every tick, no clock, nothing dropped).  Wherever the clock does not
drive the steps, the watchdog counts sim time.

The pieces, each doing one thing:

- :class:`StepSchedule`: how many steps are due (the clock, the mode, the
  requests, the cap, the dropped-step count);
- :class:`CommandGuard`: the command (validation of ``[v1, v2]`` from
  ``motor_voltages`` or, by joint name, from a sensor_msgs/JointState, the last
  good command, the accepted/rejected counters, the watchdog and the
  :class:`CommandLatency`);
- :class:`StepStats`: the per-window step rate and the tick counters;
- :class:`RealTimeStepper`: advances a device by the schedule with the guard's
  voltages, and merges the statistics for /diagnostics.
"""

import enum
import math
import time
from typing import Any, Callable, Dict, Optional, Sequence, Tuple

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


def _check_step_count(value: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SettingError('step count', value, 'must be an int >= 1')


class Mode(enum.Enum):
    """
    What drives the steps: one of four, derived from the settings by :meth:`of`.

    ``REAL_TIME``: the steady clock (times the real-time factor), the excess
    beyond the cap dropped.  ``AS_FAST_AS_POSSIBLE``: a fixed chunk per tick.
    ``LOCKSTEP`` and ``PAUSED``: only requested steps (:attr:`on_request`).
    """

    REAL_TIME = 'real_time'
    AS_FAST_AS_POSSIBLE = 'as_fast_as_possible'
    LOCKSTEP = 'lockstep'
    PAUSED = 'paused'

    @staticmethod
    def of(paused: bool, lockstep: bool, as_fast_as_possible: bool) -> 'Mode':
        """
        Return the mode of a set of settings; the only place they are combined.

        Pausing wins over lockstep (a paused lockstep run resumes in lockstep),
        and lockstep over the fast mode (leaving lockstep returns to it).
        """
        if paused:
            return Mode.PAUSED
        if lockstep:
            return Mode.LOCKSTEP
        return Mode.AS_FAST_AS_POSSIBLE if as_fast_as_possible else Mode.REAL_TIME

    @property
    def on_request(self) -> bool:
        """Return True when only requested steps run (lockstep or paused)."""
        return self is Mode.LOCKSTEP or self is Mode.PAUSED

    @property
    def by_clock(self) -> bool:
        """Return True when the steady clock drives the steps (the watchdog counts wall time)."""
        return self is Mode.REAL_TIME


class StepSchedule:
    """
    Decide how many fixed steps are due at each tick (no device, no command).

    :param time_step: the fixed step T [s]
    :param clock: steady clock returning seconds (default :func:`time.monotonic`)
    :param real_time_factor: sim seconds per wall second (> 0)
    :param max_catch_up_steps: most steps one tick may advance (>= 1)
    :param lockstep: advance only on :meth:`request_steps`, never by the clock
    :param as_fast_as_possible: outside lockstep, advance ``fast_chunk`` steps
        every tick regardless of the clock (no drops, sim time runs ahead)
    :param lockstep_steps: steps one control period has: what a ``~/step`` call
        or, with ``step_on_command``, an accepted command asks for (>= 1)
    :param fast_chunk: steps per tick in the as-fast-as-possible mode (>= 1)
    :param step_on_command: in lockstep, every accepted command requests
        ``lockstep_steps`` steps (deterministic closed loops)
    """

    def __init__(self, time_step: float, clock: Callable[[], float] = time.monotonic,
                 real_time_factor: float = 1.0, max_catch_up_steps: int = 1000,
                 lockstep: bool = False, as_fast_as_possible: bool = False,
                 lockstep_steps: int = 1, fast_chunk: int = 1, step_on_command: bool = False):
        if not (math.isfinite(time_step) and time_step > 0.0):
            raise SettingError('time_step', time_step, 'must be > 0')
        self.check_real_time_factor(real_time_factor)
        self.check_max_catch_up_steps(max_catch_up_steps)
        _check_step_count(lockstep_steps)
        _check_step_count(fast_chunk)
        self.time_step = float(time_step)
        self.clock = clock
        self.real_time_factor = float(real_time_factor)
        self.max_catch_up_steps = int(max_catch_up_steps)
        self.lockstep_steps = int(lockstep_steps)
        self.fast_chunk = int(fast_chunk)
        self.step_on_command = bool(step_on_command)
        # The settings (node parameters and ~/set_paused); self.mode follows them.
        self.paused = False
        self.lockstep = bool(lockstep)
        self.as_fast_as_possible = bool(as_fast_as_possible)
        self._set_mode()
        # Counters since construction; a reset of the device does not clear them.
        self.steps = 0
        self.dropped_steps = 0
        self.pending_steps = 0
        self._anchor(clock())

    # -- rules -------------------------------------------------------------------------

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
        _check_step_count(value)

    # -- settings ----------------------------------------------------------------------

    def _set_mode(self) -> None:
        # Read on every tick: stored, not recomputed.
        self.mode = Mode.of(self.paused, self.lockstep, self.as_fast_as_possible)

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

    def set_paused(self, paused: bool) -> None:
        """
        Pause or resume the clock-driven stepping.

        On resume the anchor moves to now, so the paused wall time is not caught
        up, and steps still pending from requests while paused are forgotten
        (those of a lockstep run are kept).
        """
        if self.paused and not paused:
            self._anchor(self.clock())
            if not self.lockstep:
                self.pending_steps = 0
        self.paused = bool(paused)
        self._set_mode()

    def set_lockstep(self, lockstep: bool) -> None:
        """Switch lockstep on or off; leaving it re-anchors to now (no burst)."""
        if self.lockstep and not lockstep:
            self._anchor(self.clock())
        self.lockstep = bool(lockstep)
        self.pending_steps = 0
        self._set_mode()

    def set_lockstep_steps(self, n: int) -> None:
        """Change the steps of one control period (``~/step``, ``step_on_command``)."""
        _check_step_count(n)
        self.lockstep_steps = int(n)

    def set_step_on_command(self, enabled: bool) -> None:
        """In lockstep, advance one control period per accepted command (or stop doing so)."""
        self.step_on_command = bool(enabled)

    def set_as_fast_as_possible(self, enabled: bool) -> None:
        """Step as fast as the loop can, or back to the clock (re-anchored: no burst)."""
        if self.as_fast_as_possible and not enabled:
            self._anchor(self.clock())
        self.as_fast_as_possible = bool(enabled)
        self._set_mode()

    @property
    def on_request(self) -> bool:
        """Return True when only requested steps run (lockstep or paused)."""
        return self.mode.on_request

    # -- requests ----------------------------------------------------------------------

    def request_steps(self, n: int) -> None:
        """
        Ask for n more steps in lockstep mode or while paused; the next ticks run them.

        :raises ValueError: if n is not a positive int, or neither lockstep nor paused
        """
        _check_step_count(n)
        if not self.mode.on_request:
            raise CoreXYError('steps can only be requested in lockstep mode or while paused')
        self.pending_steps += n

    def command_accepted(self) -> None:
        """Note an accepted command: with ``step_on_command`` in lockstep, one control period."""
        if self.step_on_command and self.mode is Mode.LOCKSTEP:
            # One control period per command: the sequence of states then depends
            # on the sequence of commands only, not on when they arrive.
            self.pending_steps += self.lockstep_steps

    def resync(self) -> None:
        """
        Re-anchor the clock to now: steps due so far are neither run nor dropped.

        For the start of a loop that begins some time after construction.
        """
        self._anchor(self.clock())

    def restart(self) -> None:
        """Forget the pending requests and re-anchor the clock (after a device reset)."""
        self.pending_steps = 0
        self._anchor(self.clock())

    # -- the due count -----------------------------------------------------------------

    def due_steps(self, now: float) -> int:
        """Return how many steps are due at steady time ``now`` [s] (before the cap)."""
        mode = self.mode
        if mode.on_request:
            return self.pending_steps
        if mode is Mode.AS_FAST_AS_POSSIBLE:
            return self.fast_chunk
        elapsed = (now - self._anchor_wall) * self.real_time_factor / self.time_step
        target = self._anchor_steps + int(math.floor(elapsed + _TIE_SLACK))
        return max(0, target - self.steps - self.dropped_steps)

    def take(self, now: float) -> Tuple[int, int]:
        """
        Return (steps to run now, steps dropped now) and account for them.

        At most the cap runs: in real time the excess is dropped and counted; in
        lockstep (or paused) it stays pending for the next tick; the fast mode
        never has more than ``fast_chunk`` due and drops nothing.  The caller adds
        the steps it ran to :attr:`steps`.
        """
        due = self.due_steps(now)
        cap = self.max_catch_up_steps
        mode = self.mode
        dropped = 0
        if due > cap:
            if mode is Mode.REAL_TIME:
                dropped = due - cap
                self.dropped_steps += dropped
            due = cap
        if mode.on_request:
            self.pending_steps -= due
        return due, dropped

    @property
    def sim_lag(self) -> float:
        """Return how far sim time trails the clock [s] (the dropped steps), real time only."""
        return self.dropped_steps * self.time_step


class CommandGuard:
    """
    The command of one device: validation, the last good ``[v1, v2]``, counters, watchdog.

    :param clock: steady clock returning seconds (the schedule's)
    :param sim_clock: returns sim time [s] (the device's ``t``): the watchdog
        counts it where the clock does not drive the steps
    :param command_timeout: watchdog timeout [s]; 0 disables the watchdog
    :param on_accept: called after each accepted command (the stepper wires the
        schedule's :meth:`StepSchedule.command_accepted` here)
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic,
                 sim_clock: Callable[[], float] = lambda: 0.0,
                 command_timeout: float = 0.5,
                 on_accept: Optional[Callable[[], None]] = None):
        self.check_command_timeout(command_timeout)
        self.clock = clock
        self.sim_clock = sim_clock
        self.command_timeout = float(command_timeout)
        self.on_accept = on_accept
        # Counters since construction; forget() does not clear them.
        self.accepted_commands = 0
        self.rejected_commands = 0
        self.watchdog_trips = 0
        self.last_reject_reason = ''
        self.last_stamp_ns = 0
        #: Stamp of a JointState command -> the first tick stepping with it.
        self.latency = CommandLatency()
        #: Age [s] of the last good command when the watchdog last tripped: at most
        #: command_timeout plus one tick while the ticks keep time.
        self.watchdog_trip_age = math.nan
        self.forget()

    @staticmethod
    def check_command_timeout(value: float) -> None:
        """Raise SettingError unless ``value`` is a finite number >= 0 [s] (0 disables)."""
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
            raise SettingError('command_timeout', value, 'must be >= 0 (0 disables)')

    def set_command_timeout(self, value: float) -> None:
        """Change the watchdog timeout [s]; 0 disables it."""
        self.check_command_timeout(value)
        self.command_timeout = float(value)

    def forget(self) -> None:
        """Forget the command (0 V, watchdog clear and idle until the next command)."""
        # The command: last good [v1, v2] [V] and when it came (steady s, sim s).
        self.v1 = self.v2 = 0.0
        self._command_wall: Optional[float] = None
        self._command_sim = 0.0
        self.watchdog_tripped = False

    # -- taking commands ---------------------------------------------------------------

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
        self._command_sim = self.sim_clock()
        self.watchdog_tripped = False
        self.accepted_commands += 1
        if self.on_accept is not None:
            self.on_accept()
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
        left in :attr:`last_stamp_ns` (0 if unstamped) and given to :attr:`latency`.

        :returns: None if accepted, else the reason
        """
        try:
            msg = decode_joint_state(data)
        except CommandDecodeError as error:
            return self._reject(str(error))
        reason = self.joint_command(msg)
        if reason is None:
            self.last_stamp_ns = msg.stamp_ns
            self.latency.stamped(msg.stamp_ns)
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

    def refuse(self, error: Exception) -> None:
        """Drop the command the device refused mid-step (counted as rejected): 0 V from now."""
        self._reject(f'{REJECT_BY_DEVICE}: {error}')
        self.v1 = self.v2 = 0.0

    # -- the watchdog ------------------------------------------------------------------

    def watch(self, now: float, sim_time: bool) -> None:
        """
        Trip the watchdog if the last good command is ``command_timeout`` old or more.

        :param now: the steady clock [s]
        :param sim_time: count the age in sim time (lockstep, paused, fast: wall
            time between steps is meaningless there), else in steady time
        """
        if self._command_wall is None or self.command_timeout <= 0.0 or self.watchdog_tripped:
            return
        if sim_time:
            age = self.sim_clock() - self._command_sim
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


class StepStats:
    """
    Tick counters and the step rate over a window of wall time.

    :param window: width [s] of the window the step rate is measured over
    :param now: the steady clock [s] at the start
    """

    def __init__(self, window: float, now: float):
        self.window = float(window)
        self.ticks = 0
        self.max_steps_per_tick = 0
        #: Steps per wall second over the last full window, and its drops.
        self.step_rate = 0.0
        self.dropped_recent = 0
        self._start, self._steps, self._dropped = now, 0, 0

    def record(self, now: float, steps: int, dropped: int) -> None:
        """Count one tick at ``now`` [s] that ran ``steps`` and dropped ``dropped``."""
        self.ticks += 1
        if steps > self.max_steps_per_tick:
            self.max_steps_per_tick = steps
        self._steps += steps
        self._dropped += dropped
        span = now - self._start
        if span >= self.window:
            self.step_rate = self._steps / span
            self.dropped_recent = self._dropped
            self._start, self._steps, self._dropped = now, 0, 0


class RealTimeStepper:
    """
    Advance a device by a :class:`StepSchedule` with the voltages of a :class:`CommandGuard`.

    The guard's accepted commands are wired to the schedule
    (:meth:`StepSchedule.command_accepted`: ``step_on_command``).

    :param device: any object with ``step(v1, v2)`` and ``t`` [s] (a CoreXYDevice)
    :param schedule: how many steps each tick advances
    :param guard: the command and its watchdog (on the schedule's clock)
    :param stats_window: width [s] of the window the step rate is measured over
    """

    def __init__(self, device: Any, schedule: StepSchedule, guard: CommandGuard,
                 stats_window: float = 1.0):
        self.device = device
        self.schedule = schedule
        self.guard = guard
        guard.on_accept = schedule.command_accepted
        self.statistics = StepStats(stats_window, schedule.clock())

    def tick(self, on_step: Optional[Callable[[], None]] = None) -> int:
        """
        Advance every due step (at most the cap); call ``on_step()`` after each.

        :returns: the number of steps advanced
        """
        schedule, guard, device = self.schedule, self.guard, self.device
        now = schedule.clock()
        due, dropped = schedule.take(now)
        # In real time the watchdog is judged once per tick on the steady clock;
        # elsewhere once per step on sim time.
        per_step = not schedule.mode.by_clock
        if not per_step:
            guard.watch(now, False)
        done = 0
        try:
            for _ in range(due):
                if per_step:
                    guard.watch(now, True)
                if guard.watchdog_tripped:
                    device.step(0.0, 0.0)
                else:
                    try:
                        device.step(guard.v1, guard.v2)
                    except ValueError as error:
                        # The device refused a finite command (e.g. an unsaturated huge
                        # voltage would overflow the state): drop it, as a rejected one,
                        # and go on at 0 V.
                        guard.refuse(error)
                        device.step(0.0, 0.0)
                done += 1
                if on_step is not None:
                    on_step()
        finally:
            schedule.steps += done
            self.statistics.record(now, done, dropped)
        return done

    def restart(self) -> None:
        """
        Forget the command and the requests and re-anchor the clock (after a device reset).

        Counters are kept (they describe the node's life, not the episode).
        """
        self.guard.forget()
        self.schedule.restart()

    def stats(self) -> Dict[str, Any]:
        """
        Return the loop statistics for /diagnostics.

        ``step_rate`` is steps per wall second over the last window (1/T times
        the real-time factor when keeping up); ``dropped_steps_recent`` the
        drops in that window.
        """
        schedule, guard, statistics = self.schedule, self.guard, self.statistics
        return {
            'step_rate': statistics.step_rate,
            'steps': schedule.steps,
            'dropped_steps': schedule.dropped_steps,
            'dropped_steps_recent': statistics.dropped_recent,
            'max_steps_per_tick': statistics.max_steps_per_tick,
            'ticks': statistics.ticks,
            'accepted_commands': guard.accepted_commands,
            'rejected_commands': guard.rejected_commands,
            'last_reject_reason': guard.last_reject_reason,
            'watchdog': guard.watchdog_tripped,
            'watchdog_trips': guard.watchdog_trips,
            'watchdog_trip_age': guard.watchdog_trip_age,
            'command_timeout': guard.command_timeout,
            'real_time_factor': schedule.real_time_factor,
            'paused': schedule.paused,
            'lockstep': schedule.lockstep,
            'step_on_command': schedule.step_on_command,
            'as_fast_as_possible': schedule.as_fast_as_possible,
            'pending_steps': schedule.pending_steps,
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
