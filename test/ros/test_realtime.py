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
The fixed-step stepper against an injected clock function (no ROS needed).

The clock is a plain callable returning seconds, moved by the test; the
device is the real :class:`~corexy_sim.device.CoreXYDevice` unless a test
only counts steps.
"""

import math
import random

from corexy_sim.device import CoreXYDevice
from corexy_sim.ros.realtime import REJECT_LENGTH, REJECT_NOT_FINITE
import pytest
from stepper_helpers import make_stepper

T = 0.001


class Clock:
    """
    A settable steady clock [s].

    Like ``time.monotonic`` it counts whole nanoseconds and returns float
    seconds, so advancing it does not accumulate float rounding.
    """

    def __init__(self, t: float = 1000.0):
        self.ns = int(round(t * 1e9))

    def __call__(self) -> float:
        return self.ns / 1e9

    @property
    def t(self) -> float:
        return self.ns / 1e9

    def advance(self, dt: float) -> None:
        self.ns += int(round(dt * 1e9))


class CountingDevice:
    """Records the voltages of every step; t advances by T per step."""

    def __init__(self, record: bool = True):
        self.t = 0.0
        self.n = 0
        self.applied = [] if record else None

    def step(self, v1, v2):
        self.n += 1
        self.t = self.n * T
        if self.applied is not None:
            self.applied.append((v1, v2))


def make(clock=None, device=None, **kw):
    clock = clock or Clock()
    device = device or CountingDevice()
    return make_stepper(device, T, clock=clock, **kw), clock, device


# -- catch-up and drift -------------------------------------------------------------

def test_one_step_per_period_on_a_perfect_timer():
    s, clock, dev = make()
    for _ in range(100):
        clock.advance(T)
        assert s.tick() == 1
    assert dev.n == 100 and s.schedule.dropped_steps == 0


def test_nothing_due_before_a_full_step():
    s, clock, dev = make()
    clock.advance(0.4 * T)
    assert s.tick() == 0
    clock.advance(0.5 * T)
    assert s.tick() == 0
    clock.advance(0.2 * T)
    assert s.tick() == 1


def test_late_tick_catches_up_every_missed_step():
    s, clock, dev = make()
    clock.advance(T)
    assert s.tick() == 1
    clock.advance(7 * T)  # the timer skipped six periods
    assert s.tick() == 7
    assert s.schedule.dropped_steps == 0


def test_4ms_timer_advances_4_steps_per_tick():
    s, clock, dev = make()
    for _ in range(250):
        clock.advance(0.004)
        assert s.tick() == 4
    assert dev.n == 1000


@pytest.mark.parametrize('rtf', [1.0, 2.0, 0.5])
def test_no_drift_over_a_long_jittery_run(rtf):
    """Twenty simulated minutes of a jittery 1 kHz timer: sim time equals rtf x wall time."""
    rng = random.Random(7)
    s, clock, dev = make(device=CountingDevice(record=False), real_time_factor=rtf)
    start = clock.t
    wall = 1200.0
    while clock.t - start < wall:
        # Jitter of +-40 % and an occasional late tick of several periods.
        period = T * (rng.uniform(0.6, 1.4) if rng.random() > 0.01 else rng.uniform(2, 9))
        clock.advance(period)
        s.tick()
    elapsed = clock.t - start
    expected = math.floor(elapsed * rtf / T + 1e-6)
    assert s.schedule.steps == expected
    assert s.schedule.dropped_steps == 0
    assert abs(dev.t - elapsed * rtf) < T


def test_sim_time_of_the_real_device_tracks_the_clock():
    dev = CoreXYDevice()
    s, clock, _ = make(device=dev)
    start = clock.t
    for _ in range(2500):
        clock.advance(0.004)
        s.tick()
    assert dev.step_count == 10000
    assert dev.t == pytest.approx(clock.t - start, abs=1e-9)


def test_cap_drops_the_excess_and_counts_it():
    s, clock, dev = make(max_catch_up_steps=10)
    clock.advance(T)
    s.tick()
    clock.advance(250 * T)  # a quarter-second stall
    assert s.tick() == 10
    assert s.schedule.dropped_steps == 240
    assert s.schedule.sim_lag == pytest.approx(0.240)
    # Afterwards the loop runs at rate again: no burst to recover the dropped steps.
    clock.advance(T)
    assert s.tick() == 1
    assert s.schedule.dropped_steps == 240
    assert s.statistics.max_steps_per_tick == 10
    assert s.stats()['dropped_steps'] == 240


def test_dropped_steps_recent_is_per_window():
    s, clock, dev = make(max_catch_up_steps=5)
    clock.advance(20 * T)
    s.tick()
    clock.advance(1.0)
    s.tick()
    assert s.stats()['dropped_steps_recent'] > 0
    for _ in range(1100):
        clock.advance(T)
        s.tick()
    assert s.stats()['dropped_steps_recent'] == 0


def test_step_rate_is_measured_over_the_window():
    s, clock, dev = make(real_time_factor=2.0)
    for _ in range(3000):
        clock.advance(T)
        s.tick()
    assert s.stats()['step_rate'] == pytest.approx(2000.0, rel=0.01)


def test_changing_rtf_does_not_jump_sim_time():
    s, clock, dev = make()
    for _ in range(100):
        clock.advance(T)
        s.tick()
    s.schedule.set_real_time_factor(3.0)
    clock.advance(T)
    assert s.tick() == 3
    for _ in range(99):
        clock.advance(T)
        s.tick()
    assert dev.n == 100 + 300


@pytest.mark.parametrize('bad', [0.0, -1.0, math.nan, math.inf])
def test_bad_rtf_is_refused(bad):
    s, clock, dev = make()
    with pytest.raises(ValueError):
        s.schedule.set_real_time_factor(bad)
    assert s.schedule.real_time_factor == 1.0


def test_bad_construction_is_refused():
    with pytest.raises(ValueError):
        make(max_catch_up_steps=0)
    with pytest.raises(ValueError):
        make(command_timeout=-1.0)
    with pytest.raises(ValueError):
        make_stepper(CountingDevice(), 0.0, clock=Clock())


# -- pause and lockstep -------------------------------------------------------------------

def test_pause_stops_and_resume_does_not_burst():
    s, clock, dev = make()
    clock.advance(10 * T)
    assert s.tick() == 10
    s.schedule.set_paused(True)
    clock.advance(5.0)
    assert s.tick() == 0
    s.schedule.set_paused(False)
    assert s.tick() == 0
    clock.advance(2 * T)
    assert s.tick() == 2
    assert s.schedule.dropped_steps == 0


def test_lockstep_advances_only_on_request():
    s, clock, dev = make(lockstep=True)
    clock.advance(1.0)
    assert s.tick() == 0
    s.schedule.request_steps(4)
    assert s.tick() == 4
    assert s.tick() == 0
    assert dev.n == 4


def test_lockstep_keeps_requests_beyond_the_cap_pending():
    s, clock, dev = make(lockstep=True, max_catch_up_steps=3)
    s.schedule.request_steps(7)
    assert [s.tick(), s.tick(), s.tick(), s.tick()] == [3, 3, 1, 0]
    assert s.schedule.dropped_steps == 0


def test_lockstep_is_independent_of_the_clock():
    runs = []
    for jitter in (0.0, 0.3):
        dev = CoreXYDevice()
        s, clock, _ = make(device=dev, lockstep=True)
        s.guard.command([3.0, 1.0])
        for k in range(50):
            clock.advance(jitter * k)
            s.schedule.request_steps(10)
            s.tick()
        runs.append((dev.x, dev.y, dev.step_count))
    assert runs[0] == runs[1]
    assert runs[0][2] == 500


def test_request_steps_needs_lockstep_and_a_positive_int():
    s, clock, dev = make()
    with pytest.raises(ValueError):
        s.schedule.request_steps(1)
    s.schedule.set_lockstep(True)
    for bad in (0, -3, 1.5, True):
        with pytest.raises(ValueError):
            s.schedule.request_steps(bad)


def test_leaving_lockstep_does_not_burst():
    s, clock, dev = make(lockstep=True)
    clock.advance(10.0)
    s.schedule.set_lockstep(False)
    assert s.tick() == 0
    clock.advance(T)
    assert s.tick() == 1


def test_on_step_is_called_after_every_step():
    s, clock, dev = make()
    seen = []
    clock.advance(5 * T)
    s.tick(lambda: seen.append(dev.n))
    assert seen == [1, 2, 3, 4, 5]


# -- commands and watchdog -------------------------------------------------------------

def test_command_is_applied_to_every_step():
    s, clock, dev = make()
    assert s.guard.command([1.5, -2.0]) is None
    clock.advance(3 * T)
    s.tick()
    assert dev.applied == [(1.5, -2.0)] * 3


@pytest.mark.parametrize('bad, reason', [
    ([1.0], REJECT_LENGTH), ([1.0, 2.0, 3.0], REJECT_LENGTH), ([], REJECT_LENGTH),
    ([math.nan, 0.0], REJECT_NOT_FINITE), ([0.0, math.inf], REJECT_NOT_FINITE),
    ([-math.inf, 1.0], REJECT_NOT_FINITE), (['1', 2.0], REJECT_NOT_FINITE),
    ([None, 2.0], REJECT_NOT_FINITE), ([True, 2.0], REJECT_NOT_FINITE),
])
def test_rejected_commands_are_counted_and_the_last_good_one_kept(bad, reason):
    s, clock, dev = make()
    s.guard.command([1.0, 2.0])
    got = s.guard.command(bad)
    assert got.startswith(reason)
    assert s.guard.rejected_commands == 1 and s.guard.accepted_commands == 1
    assert s.guard.last_reject_reason == got
    assert s.guard.voltages == (1.0, 2.0)
    clock.advance(T)
    s.tick()
    assert dev.applied == [(1.0, 2.0)]


def test_a_rejected_command_does_not_feed_the_watchdog():
    s, clock, dev = make(command_timeout=0.5)
    s.guard.command([1.0, 1.0])
    for _ in range(6):
        clock.advance(0.1)
        s.guard.command([math.nan, 1.0])
    s.tick()
    assert s.guard.watchdog_tripped
    assert s.guard.voltages == (0.0, 0.0)


def test_saturating_commands_are_accepted_and_flagged_by_the_device():
    dev = CoreXYDevice()
    s, clock, _ = make(device=dev)
    assert s.guard.command([100.0, -100.0]) is None
    clock.advance(T)
    s.tick()
    assert dev.saturated
    assert (dev.v1, dev.v2) == (dev.params.supply_voltage, -dev.params.supply_voltage)
    assert (dev.v1_command, dev.v2_command) == (100.0, -100.0)


def test_watchdog_zeroes_voltages_after_the_timeout():
    s, clock, dev = make(command_timeout=0.5)
    s.guard.command([2.0, 1.0])
    for _ in range(499):
        clock.advance(T)
        s.tick()
    assert not s.guard.watchdog_tripped
    assert dev.applied[-1] == (2.0, 1.0)
    for _ in range(5):
        clock.advance(T)
        s.tick()
    assert s.guard.watchdog_tripped and s.guard.watchdog_trips == 1
    assert dev.applied[-1] == (0.0, 0.0)
    assert s.stats()['watchdog'] is True
    # Judged at the first tick at or past the timeout: within one tick of it.
    assert 0.5 - 1e-9 <= s.stats()['watchdog_trip_age'] < 0.5 + T
    # A new good command clears it.
    s.guard.command([0.5, 0.5])
    clock.advance(T)
    s.tick()
    assert not s.guard.watchdog_tripped and dev.applied[-1] == (0.5, 0.5)
    assert s.guard.watchdog_trips == 1


def test_watchdog_trips_during_a_single_long_tick():
    s, clock, dev = make(command_timeout=0.05)
    s.guard.command([2.0, 1.0])
    clock.advance(0.08)
    s.tick()
    assert s.guard.watchdog_tripped


def test_watchdog_zero_timeout_disables_it():
    s, clock, dev = make(command_timeout=0.0)
    s.guard.command([2.0, 1.0])
    clock.advance(100.0)
    s.tick()
    assert not s.guard.watchdog_tripped
    assert dev.applied[-1] == (2.0, 1.0)
    s.guard.set_command_timeout(0.2)
    clock.advance(T)
    s.tick()
    assert s.guard.watchdog_tripped


def test_watchdog_in_lockstep_counts_sim_time():
    s, clock, dev = make(command_timeout=0.01, lockstep=True)
    s.guard.command([1.0, 1.0])
    clock.advance(100.0)  # wall time alone never trips it in lockstep
    s.schedule.request_steps(5)
    s.tick()
    assert not s.guard.watchdog_tripped
    s.schedule.request_steps(10)
    s.tick()
    assert s.guard.watchdog_tripped
    assert dev.applied[:10] == [(1.0, 1.0)] * 10
    assert dev.applied[-1] == (0.0, 0.0)


def test_no_command_yet_means_zero_volts_and_no_alarm():
    s, clock, dev = make()
    clock.advance(10.0)
    s.tick(), clock.advance(T), s.tick()
    assert dev.applied[-1] == (0.0, 0.0)
    assert not s.guard.watchdog_tripped


def test_restart_forgets_the_command_and_keeps_counters():
    dev = CoreXYDevice()
    s, clock, _ = make(device=dev)
    s.guard.command([3.0, 3.0])
    s.guard.command([math.nan, 0.0])
    clock.advance(0.1)
    s.tick()
    dev.reset()
    s.restart()
    assert s.guard.voltages == (0.0, 0.0)
    assert s.guard.rejected_commands == 1
    clock.advance(T)
    assert s.tick() == 1
    assert dev.step_count == 1


def test_stats_has_the_diagnostics_keys():
    s, clock, dev = make()
    keys = set(s.stats())
    assert {'step_rate', 'dropped_steps', 'rejected_commands', 'watchdog', 'paused',
            'lockstep', 'real_time_factor'} <= keys


# -- stepping while paused, step on command, as fast as possible -----------------------

def test_steps_requested_while_paused_run_and_resume_forgets_the_rest():
    s, clock, dev = make(max_catch_up_steps=3)
    s.schedule.set_paused(True)
    clock.advance(1.0)
    assert s.tick() == 0
    s.schedule.request_steps(5)
    assert [s.tick(), s.tick(), s.tick()] == [3, 2, 0]
    s.schedule.request_steps(5)
    s.schedule.set_paused(False)  # resume: back to the clock, no burst of the leftover request
    assert s.schedule.pending_steps == 0 and s.tick() == 0
    clock.advance(2 * T)
    assert s.tick() == 2 and dev.n == 7 and s.schedule.dropped_steps == 0


def test_step_on_command_advances_one_period_per_accepted_command():
    s, clock, dev = make(lockstep=True, lockstep_steps=4, step_on_command=True)
    assert s.guard.command([1.0, 2.0]) is None
    assert s.guard.command([math.nan, 0.0]) is not None  # a rejected command asks for nothing
    assert s.tick() == 4 and s.tick() == 0
    s.guard.command([2.0, 1.0])
    s.guard.command([3.0, 0.0])
    # Two commands before a tick: eight steps, all with the newest command (as the
    # device would see them with no tick between), never lost.
    assert s.tick() == 8
    assert dev.applied == [(1.0, 2.0)] * 4 + [(3.0, 0.0)] * 8
    s.schedule.set_step_on_command(False)
    s.guard.command([1.0, 1.0])
    assert s.tick() == 0


def test_step_on_command_needs_lockstep():
    s, clock, dev = make(lockstep_steps=4, step_on_command=True)
    s.guard.command([1.0, 2.0])
    assert s.schedule.pending_steps == 0 and s.tick() == 0


def test_step_on_command_makes_a_state_driven_loop_independent_of_timing():
    # A P loop that answers each state with a command: the poses depend only on
    # the commands, whatever the wall clock does between them.
    runs = []
    for jitter in (0.0, 0.37):
        dev = CoreXYDevice()
        s, clock, _ = make(device=dev, lockstep=True, lockstep_steps=4, step_on_command=True)
        poses = []
        for k in range(200):
            clock.advance(jitter * (k % 3))
            ux = 40.0 * (0.05 - dev.x) + math.copysign(2.9, 0.05 - dev.x)
            s.guard.command([ux / 2.0, ux / 2.0])
            s.tick(lambda: poses.append((dev.x, dev.y)))
        runs.append(poses)
    assert len(runs[0]) == 800 and runs[0] == runs[1]
    assert abs(runs[0][-1][0] - 0.05) < 0.01


def test_as_fast_as_possible_steps_a_chunk_per_tick_without_the_clock():
    s, clock, dev = make(as_fast_as_possible=True, fast_chunk=4, max_catch_up_steps=3)
    assert [s.tick(), s.tick()] == [3, 3]  # the cap still bounds a tick
    s = make(clock=clock, as_fast_as_possible=True, fast_chunk=4)[0]
    clock.advance(5.0)  # a stall: nothing is due by the clock, nothing dropped
    assert [s.tick(), s.tick()] == [4, 4] and s.schedule.dropped_steps == 0
    s.schedule.set_as_fast_as_possible(False)  # back to the clock from now: no burst
    assert s.tick() == 0
    clock.advance(T)
    assert s.tick() == 1


def test_watchdog_in_fast_mode_counts_sim_time():
    dev = CountingDevice()
    s, clock, _ = make(device=dev, command_timeout=0.01, as_fast_as_possible=True,
                       fast_chunk=5)
    s.guard.command([1.0, 1.0])
    clock.advance(100.0)  # wall time alone never trips it
    s.tick()
    assert not s.guard.watchdog_tripped
    s.tick()
    s.tick()
    assert s.guard.watchdog_tripped
    # The step at sim age 10 ms is the first with 0 V (command at t = 0).
    assert dev.applied[:10] == [(1.0, 1.0)] * 10 and dev.applied[10] == (0.0, 0.0)


def test_step_counts_are_checked():
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError):
            make(lockstep_steps=bad)
        with pytest.raises(ValueError):
            make(fast_chunk=bad)
    s = make()[0]
    with pytest.raises(ValueError):
        s.schedule.set_lockstep_steps(0)


# -- command latency ---------------------------------------------------------------------

def test_command_latency_from_stamp_to_first_applying_tick():
    from corexy_sim.ros.realtime import CommandLatency
    latency = CommandLatency()
    assert not latency.pending and latency.stats()['command_latency_count'] == 0
    assert math.isnan(latency.stats()['command_latency_mean'])
    latency.stamped(0)  # an unstamped command: nothing to measure
    assert not latency.pending
    latency.stamped(10_000_000)
    latency.stamped(11_000_000)  # a newer command before any tick: measured from it
    latency.applied(13_000_000)
    assert not latency.pending
    latency.stamped(20_000_000)
    latency.applied(26_000_000)
    stats = latency.stats()
    assert stats['command_latency_count'] == 2
    assert stats['command_latency_mean'] == pytest.approx(0.004)
    assert stats['command_latency_max'] == pytest.approx(0.006)
    # Another clock (a controller on sim time): not a latency, not counted.
    latency.stamped(5_000_000_000)
    latency.applied(1_800_000_000_000_000_000)
    latency.stamped(30_000_000)
    latency.applied(29_000_000)
    assert latency.stats()['command_latency_count'] == 2
    latency.reset_window()
    assert latency.stats()['command_latency_count'] == 0


def test_a_command_the_device_refuses_is_dropped_and_the_loop_goes_on():
    # Unsaturated (supply inf) 1e308 V passes the finiteness check but would overflow the
    # state: the device refuses the step, the stepper counts a rejection and steps at 0 V.
    from corexy_sim.model.params import CoreXYParams
    from corexy_sim.ros.realtime import REJECT_BY_DEVICE
    device = CoreXYDevice(CoreXYParams(supply_voltage=math.inf))
    stepper, clock, _ = make(device=device)
    assert stepper.guard.command([1e308, 1e308]) is None
    clock.advance(10 * T)
    assert stepper.tick() == 10
    assert device.step_count == 10 and math.isfinite(device.x) and device.v1 == 0.0
    assert stepper.guard.rejected_commands == 1
    assert stepper.guard.last_reject_reason.startswith(REJECT_BY_DEVICE)
    assert stepper.guard.command([10**400, 0]) is not None    # an int beyond a float


# -- the pieces on their own: Mode, StepSchedule, CommandGuard, StepStats ---------------

@pytest.mark.parametrize('paused', [False, True])
@pytest.mark.parametrize('lockstep', [False, True])
@pytest.mark.parametrize('fast', [False, True])
def test_the_mode_of_each_combination_of_settings(paused, lockstep, fast):
    from corexy_sim.ros.realtime import Mode, StepSchedule
    # Precedence as the README states it: paused, then lockstep, then the fast mode.
    expected = (Mode.PAUSED if paused else Mode.LOCKSTEP if lockstep
                else Mode.AS_FAST_AS_POSSIBLE if fast else Mode.REAL_TIME)
    assert Mode.of(paused, lockstep, fast) is expected
    assert expected.on_request == (paused or lockstep)
    assert expected.by_clock == (not paused and not lockstep and not fast)
    # A schedule reaching those settings by its setters has that mode.
    schedule = StepSchedule(T, Clock())
    schedule.set_as_fast_as_possible(fast)
    schedule.set_lockstep(lockstep)
    schedule.set_paused(paused)
    assert schedule.mode is expected and schedule.on_request == expected.on_request


def test_schedule_alone_runs_floor_of_the_elapsed_steps():
    # No device: the due count of each tick summed equals floor(elapsed rtf / T), the
    # formula computed here from the clock alone.
    from corexy_sim.ros.realtime import StepSchedule
    rng = random.Random(3)
    clock = Clock()
    schedule = StepSchedule(T, clock, real_time_factor=1.5, max_catch_up_steps=10_000)
    start = clock.t
    for _ in range(5000):
        clock.advance(T * rng.uniform(0.1, 5.0))
        run, dropped = schedule.take(clock())
        assert dropped == 0 and run >= 0
        schedule.steps += run
        assert schedule.steps == math.floor((clock.t - start) * 1.5 / T + 1e-6)


def test_schedule_take_drops_in_real_time_and_keeps_requests_pending():
    from corexy_sim.ros.realtime import StepSchedule
    clock = Clock()
    schedule = StepSchedule(T, clock, max_catch_up_steps=4)
    clock.advance(10 * T)
    assert schedule.take(clock()) == (4, 6) and schedule.dropped_steps == 6
    assert schedule.sim_lag == pytest.approx(6 * T)
    schedule.set_lockstep(True)
    schedule.request_steps(9)
    assert [schedule.take(clock()) for _ in range(4)] == [(4, 0), (4, 0), (1, 0), (0, 0)]
    assert schedule.dropped_steps == 6
    schedule.set_lockstep(False)
    schedule.set_as_fast_as_possible(True)
    clock.advance(100.0)
    assert schedule.take(clock()) == (1, 0)  # fast_chunk 1 by default, the clock ignored


def test_step_on_command_requests_a_period_in_lockstep_only():
    from corexy_sim.ros.realtime import CommandGuard, StepSchedule
    clock = Clock()
    schedule = StepSchedule(T, clock, lockstep_steps=3, step_on_command=True)
    guard = CommandGuard(clock, on_accept=schedule.command_accepted)
    guard.command([1.0, 1.0])
    assert schedule.pending_steps == 0  # real time: the clock drives
    schedule.set_lockstep(True)
    guard.command([1.0, 1.0])
    guard.command([math.nan, 1.0])  # rejected: asks for nothing
    assert schedule.pending_steps == 3
    schedule.set_paused(True)
    guard.command([1.0, 1.0])  # paused: StepSimulation decides, not the commands
    assert schedule.pending_steps == 3


def test_guard_alone_ages_the_command_on_the_clock_it_is_told():
    from corexy_sim.ros.realtime import CommandGuard
    wall, sim = Clock(), Clock(0.0)
    guard = CommandGuard(wall, sim, command_timeout=0.1)
    guard.watch(wall(), False)
    assert not guard.watchdog_tripped  # no command yet: nothing to time out
    assert guard.command([2.0, -1.0]) is None
    wall.advance(0.0999)
    sim.advance(5.0)
    guard.watch(wall(), False)  # wall age 99.9 ms
    assert not guard.watchdog_tripped and guard.voltages == (2.0, -1.0)
    guard.watch(wall(), True)  # sim age 5 s
    assert guard.watchdog_tripped and guard.voltages == (0.0, 0.0)
    assert guard.watchdog_trip_age == pytest.approx(5.0) and guard.watchdog_trips == 1
    guard.forget()
    assert not guard.watchdog_tripped and guard.voltages == (0.0, 0.0)
    assert guard.accepted_commands == 1 and guard.watchdog_trips == 1


def test_guard_refusal_counts_and_zeroes_the_command():
    from corexy_sim.ros.realtime import CommandGuard, REJECT_BY_DEVICE
    guard = CommandGuard(Clock())
    guard.command([3.0, 3.0])
    guard.refuse(ValueError('state overflow'))
    assert guard.voltages == (0.0, 0.0) and guard.rejected_commands == 1
    assert guard.last_reject_reason == f'{REJECT_BY_DEVICE}: state overflow'


def test_step_stats_rate_is_steps_over_the_window_span():
    from corexy_sim.ros.realtime import StepStats
    stats = StepStats(1.0, 0.0)
    for k in range(1, 11):
        stats.record(0.125 * k, 3, 1 if k == 2 else 0)
    # Windows close at the first record at or past 1 s: 8 ticks of 3 steps over 1 s.
    assert stats.step_rate == pytest.approx(24.0) and stats.dropped_recent == 1
    assert stats.ticks == 10 and stats.max_steps_per_tick == 3
