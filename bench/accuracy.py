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
Accuracy against cost: both solvers against the event-driven reference at T = 1, 0.5, 0.1 ms.

The reference (``test/reference.py``, an event-driven integration of the exact
solver's physics with scipy) is imported by path from this repository's
``test/``.  Each reference run happens in a child process with a time limit, so
a reference that stalls on an input costs a note, not the run.  The inputs are
:data:`corexy_sim.offline.experiments.ACCURACY_EXPERIMENTS`.

Error: the largest distance [m] between the solver's and the reference's collar
position on a 10 ms grid.  Cost: CPU time per simulated second, best of the
repeats.  The article solver is measured against the same reference, which
follows the exact physics: where a friction group sticks the article's method
differs from it by design (README, Accuracy), so its error there is a difference in
physics, not only a discretization error.
"""

import importlib.util
import math
import multiprocessing
import os
import queue
import time

from bench_util import ROOT, standalone_main
from corexy_sim.device import CoreXYDevice
from corexy_sim.offline.experiments import ACCURACY_EXPERIMENTS
import numpy as np

TIME_STEPS = (1e-3, 5e-4, 1e-4)
GRID = 0.01


#: The reference integration (scipy), part of this repository's tests.
REFERENCE = str(ROOT / 'test' / 'reference.py')
#: Benchmark case -> experiment of ACCURACY_EXPERIMENTS.
CASES = {'circle': 'fig6_circle', 'ramp': 'fig5_ramp', 'rectangular': 'fig4_rectangular'}


def _signal(name):
    exp = ACCURACY_EXPERIMENTS[CASES[name]]
    return exp.signal, exp.params(), exp.signal.discontinuities(exp.duration)


def _reference_child(path, name, duration, out):
    try:
        spec = importlib.util.spec_from_file_location('corexy_reference_bench', path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        signal, params, jumps = _signal(name)
        grid = np.arange(int(round(duration / GRID)) + 1) * GRID
        t0 = time.process_time()
        res = module.Reference(params).simulate(signal, duration, grid,
                                                [t for t in jumps if t < duration])
        out.put(('ok', res['x'].tolist(), res['y'].tolist(), time.process_time() - t0))
    except Exception as exc:  # noqa: B902 (report any failure of a file under work)
        out.put(('error', f'{type(exc).__name__}: {exc}'))


def reference(path, name, duration, timeout):
    """Run the reference in a child process; return (x, y, cpu_s) or a note."""
    ctx = multiprocessing.get_context('fork' if hasattr(os, 'fork') else 'spawn')
    out = ctx.Queue()
    child = ctx.Process(target=_reference_child, args=(path, name, duration, out), daemon=True)
    child.start()
    try:
        res = out.get(timeout=timeout)
    except queue.Empty:
        res = ('timeout', f'reference did not finish within {timeout:g} s')
    child.join(1.0)
    if child.is_alive():
        child.terminate()
        child.join()
    if res[0] != 'ok':
        return res[1]
    return np.array(res[1]), np.array(res[2]), res[3]


def solver_run(name, solver, time_step, duration):
    """Run one solver; return (x on the grid, y on the grid)."""
    signal, params, _ = _signal(name)
    params = params.replace(time_step=time_step)
    steps = int(round(duration / time_step))
    every = int(round(GRID / time_step))
    volts = [signal(k * time_step) for k in range(steps)]
    device = CoreXYDevice(params, solver=solver)
    xs, ys = [device.x], [device.y]
    t0 = time.process_time()
    step = device.step
    for k, (v1, v2) in enumerate(volts):
        step(v1, v2)
        if (k + 1) % every == 0:
            xs.append(device.x)
            ys.append(device.y)
    cpu = time.process_time() - t0
    return np.array(xs), np.array(ys), cpu


def run(quick: bool = False) -> dict:
    """
    Measure error and cost for each experiment, solver and time step.

    :param quick: the circle for 0.2 s at T = 1 and 0.5 ms only
    """
    path = REFERENCE
    cases = {'circle': 0.2} if quick else {'circle': 1.0, 'ramp': 3.5, 'rectangular': 1.0}
    steps = TIME_STEPS[:2] if quick else TIME_STEPS
    repeats = 1 if quick else 3
    out = {'reference': path, 'cases': {}}
    for name, duration in cases.items():
        ref = reference(path, name, duration, timeout=10.0 if quick else 30.0)
        if isinstance(ref, str):
            out['cases'][name] = {'skipped': ref}
            continue
        rx, ry, ref_cpu = ref
        rows = []
        for solver in ('exact', 'article'):
            for ts in steps:
                best = math.inf
                for _ in range(repeats):
                    x, y, cpu = solver_run(name, solver, ts, duration)
                    best = min(best, cpu)
                err = float(np.max(np.hypot(x - rx, y - ry)))
                rows.append({'solver': solver, 'time_step': ts, 'max_error_m': err,
                             'cpu_s_per_sim_s': best / duration,
                             'final_error_m': float(math.hypot(x[-1] - rx[-1],
                                                               y[-1] - ry[-1]))})
        out['cases'][name] = {'duration_s': duration, 'reference_cpu_s': ref_cpu,
                              'path_length_m': float(np.sum(np.hypot(np.diff(rx),
                                                                     np.diff(ry)))),
                              'rows': rows}
    return out


def main() -> None:
    """Run the benchmark and print its results as JSON."""
    standalone_main(__doc__, 'accuracy', run)


if __name__ == '__main__':
    main()
