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
One device, many steps in one call: CoreXYDevice.run against the same steps from Python.

The circle input of Fig. 6 (3 V, 0.5 Hz) for 60 s at T = 1 ms (60 000 steps), per
solver: ``device.run(voltages)`` (the compiled kernel, one call; its Trajectory
holds every DeviceState field of every step) against a Python loop of
``device.step(v1, v2)`` that keeps the same per-step values (``snapshot()``
after each step is what ``run`` returns), and against a bare ``step`` loop that
keeps nothing.  Both start from rest; a warm-up call loads the compiled code
first (its compile or cache-load time is ``bench/compile_time.py``'s business).
The result of both is checked to agree bit for bit.

The fixed cost of one call: ``run`` of :data:`SHORT_STEPS` steps, repeated, its
wall and CPU time (thread time) per call, minimum and median (on a loaded machine
the wall median and tail are the scheduler's: a call is preempted now and then),
and the same with a new ``CoreXYDevice`` per call (what identification does).
"""

import math
import statistics
import time

from bench_util import interleaved_timings, standalone_main
from corexy_sim.device import CoreXYDevice
from corexy_sim.model.params import CoreXYParams
import numpy as np

STEPS = 60000
QUICK_STEPS = 600
#: Steps of a call whose time is run's fixed cost.
SHORT_STEPS = 10


def circle(steps: int, amplitude: float = 3.0, hz: float = 0.5, time_step: float = 1e-3
           ) -> np.ndarray:
    """Return the circle input v1 = a cos(wt), v2 = a sin(wt), shape (steps, 2) [V]."""
    t = np.arange(steps) * time_step
    w = 2.0 * math.pi * hz * t
    return np.stack([amplitude * np.cos(w), amplitude * np.sin(w)], axis=1)


def fixed_cost(solver: str, calls: int) -> dict:
    """
    Time ``calls`` calls of a :data:`SHORT_STEPS`-step ``run`` [ms per call].

    :returns: wall and CPU minimum and median of the call, and the wall median with a
        new device made for each call
    """
    volts = circle(SHORT_STEPS)
    device = CoreXYDevice(solver=solver)
    device.run(volts)
    wall, cpu, fresh = [], [], []
    for _ in range(calls):
        t0, c0 = time.perf_counter(), time.thread_time()
        device.run(volts)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - t0)
    for _ in range(calls):
        t0 = time.perf_counter()
        CoreXYDevice(solver=solver).run(volts)
        fresh.append(time.perf_counter() - t0)
    return {'steps': SHORT_STEPS, 'calls': calls,
            'wall_min_ms': 1e3 * min(wall), 'wall_median_ms': 1e3 * statistics.median(wall),
            'cpu_min_ms': 1e3 * min(cpu), 'cpu_median_ms': 1e3 * statistics.median(cpu),
            'new_device_and_run_wall_median_ms': 1e3 * statistics.median(fresh)}


def run(quick: bool = False) -> dict:
    """
    Time the compiled run against the Python loops, for every solver.

    :param quick: 600 steps, one repeat
    """
    steps = QUICK_STEPS if quick else STEPS
    repeats = 1 if quick else 3
    volts = circle(steps)
    rows = volts.tolist()
    out = {}
    for solver in ('zoh', 'exact', 'article'):
        params = CoreXYParams()
        device = CoreXYDevice(params, solver=solver)
        device.run(volts[:10])              # warm-up: load (or compile) the kernel

        def compiled(device=device):
            device.reset()
            device.run(volts)
            return steps

        def loop_snapshots(device=device):
            device.reset()
            step, snap = device.step, device.snapshot
            kept = []
            for v1, v2 in rows:
                step(v1, v2)
                kept.append(snap())
            return steps

        def loop_bare(device=device):
            device.reset()
            step = device.step
            for v1, v2 in rows:
                step(v1, v2)
            return steps
        res = interleaved_timings({'run': compiled, 'python_loop_snapshot': loop_snapshots,
                                   'python_loop_step_only': loop_bare}, repeats)
        # The same bits: the last state of both paths.
        a, b = CoreXYDevice(params, solver=solver), CoreXYDevice(params, solver=solver)
        traj = a.run(volts)
        for v1, v2 in rows:
            b.step(v1, v2)
        res['same_final_state'] = traj.state(steps - 1) == b.snapshot() == a.snapshot()
        res['speedup_vs_snapshot_loop'] = (res['python_loop_snapshot']['best_s']
                                           / res['run']['best_s'])
        res['speedup_vs_step_loop'] = (res['python_loop_step_only']['best_s']
                                       / res['run']['best_s'])
        res['fixed_cost'] = fixed_cost(solver, 20 if quick else 300)
        out[solver] = res
    return {'steps': steps, 'repeats': repeats, 'solvers': out}


def main() -> None:
    """Run the benchmark and print its results as JSON."""
    standalone_main(__doc__, 'device_run', run)


if __name__ == '__main__':
    main()
