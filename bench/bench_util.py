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
Shared pieces of the benchmarks: paths, the machine, timing, the article's inputs.

Importing this module puts the repository root first on ``sys.path``, so the
benchmarks measure the working tree's ``corexy_sim`` even when another copy is
installed.  The machines these run on are shared and noisy, so every figure is
reported next to a baseline measured in the same run, as a ratio.
"""

import gc
import math
import os
import pathlib
import platform
import statistics
import sys
import time
from typing import Callable, Dict, List, Tuple

ROOT = pathlib.Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from corexy_sim.model.params import CoreXYParams  # noqa: E402
from corexy_sim.offline.experiments import ACCURACY_EXPERIMENTS  # noqa: E402
import numpy as np  # noqa: E402


def machine() -> Dict[str, object]:
    """Return the machine and software versions the figures were measured on."""
    cpu = 'unknown'
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as f:
            for line in f:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        cpu = platform.processor() or 'unknown'
    try:
        import mujoco
        mj = mujoco.__version__
    except ImportError:
        mj = 'not installed'
    try:
        load = os.getloadavg()
    except OSError:
        load = (math.nan,) * 3
    return {
        'cpu': cpu,
        'nproc': os.cpu_count(),
        'python': platform.python_version(),
        'numpy': np.__version__,
        'mujoco': mj,
        'platform': platform.platform(),
        'load_average_1_5_15_min': [round(x, 2) for x in load],
    }


def machine_line(m: Dict[str, object]) -> str:
    """Return the machine as one Markdown line."""
    return (f'{m["cpu"]}, nproc = {m["nproc"]}, Python {m["python"]}, numpy {m["numpy"]}, '
            f'mujoco {m["mujoco"]}; load average {m["load_average_1_5_15_min"]} '
            '(1, 5, 15 min) at the start of the run')


def best_of(func, repeat: int = 3) -> float:
    """Return the shortest wall time [s] of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return min(times)


def interleaved_timings(runs: Dict[str, Callable[[], int]], repeats: int) -> Dict[str, dict]:
    """
    Time several runs round-robin and keep the fastest of each.

    On a loaded machine the minimum over repeats is the least disturbed
    estimate of the cost; interleaving exposes every contender to the same load.
    Each run returns the number of steps (device-steps) it did.

    :param runs: name -> callable doing the work, returning its step count
    :param repeats: rounds over all runs
    :returns: name -> {'best_s', 'median_s', 'steps', 'us_per_step', 'steps_per_s'}
    """
    times: Dict[str, List[float]] = {name: [] for name in runs}
    steps: Dict[str, int] = {}
    for _ in range(max(1, repeats)):
        for name, run in runs.items():
            gc.collect()
            gc.disable()
            t0 = time.perf_counter()
            n = run()
            dt = time.perf_counter() - t0
            gc.enable()
            times[name].append(dt)
            steps[name] = n
    out = {}
    for name, ts in times.items():
        best = min(ts)
        out[name] = {'best_s': best, 'median_s': statistics.median(ts), 'steps': steps[name],
                     'us_per_step': 1e6 * best / steps[name],
                     'steps_per_s': steps[name] / best}
    return out


# -- the article's experiments (Section 4), as voltage sequences --------------------------
# From corexy_sim.offline.experiments.ACCURACY_EXPERIMENTS, the short excerpts meant for
# timing many repeats; the benchmark's own names are kept in the results.

#: Benchmark case -> experiment of ACCURACY_EXPERIMENTS (``stuck``: Fig. 7b, v0 = 1 V at
#: P = 3 N, inside the holding set all the time).
CASES = {'rectangular': 'fig4_rectangular', 'ramp': 'fig5_ramp', 'circle': 'fig6_circle',
         'stuck': 'fig7b_circle'}


def experiment_voltages(name: str, steps: int, time_step: float = 0.001
                        ) -> Tuple[List[Tuple[float, float]], CoreXYParams]:
    """
    Return the voltages (v1, v2) [V] of one benchmark case at each step, and its parameters.

    :param name: a key of :data:`CASES`
    :param steps: number of steps
    :param time_step: T [s]
    """
    if name not in CASES:
        raise ValueError(f'experiment {name!r} is unknown: one of {tuple(CASES)}')
    exp = ACCURACY_EXPERIMENTS[CASES[name]]
    return ([exp.signal(k * time_step) for k in range(steps)],
            exp.params(time_step=time_step))


#: The single-device cases and their durations [s] at full length.
EXPERIMENTS = {name: ACCURACY_EXPERIMENTS[exp].duration for name, exp in CASES.items()}


def fleet_voltages(n: int, steps: int, time_step: float = 0.001,
                   seed: int = 1) -> np.ndarray:
    """
    Return circle inputs for a fleet, shape (steps, n, 2) [V].

    Device i gets v0_i in [0.5, 3] V and a random phase, so some devices stick
    and some slide at every step.
    """
    rng = np.random.default_rng(seed)
    v0 = rng.uniform(0.5, 3.0, size=n)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=n)
    t = np.arange(steps)[:, None] * time_step
    w = 2.0 * math.pi * t + phase[None, :]
    return np.stack([v0 * np.cos(w), v0 * np.sin(w)], axis=2)


def fmt(value: float, digits: int = 3) -> str:
    """Format a number with a few significant digits for the tables."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'n/a'
    return f'{value:.{digits}g}'


def ratio(a: float, b: float) -> float:
    """Return a / b, or nan if either is missing."""
    if a is None or b is None or b == 0.0:
        return math.nan
    return a / b


def standalone_main(doc: str, key: str, run: Callable[[bool], Dict]) -> None:
    """
    Run one benchmark from the command line and print its results as JSON.

    :param doc: the benchmark module's docstring (its first line is the --help text)
    :param key: the name of its results in run_all's results file
    :param run: the benchmark, ``run(quick)``
    """
    import argparse
    import json
    parser = argparse.ArgumentParser(description=doc.strip().splitlines()[0])
    parser.add_argument('--quick', action='store_true')
    args = parser.parse_args()
    print(json.dumps({'machine': machine(), key: run(args.quick)}, indent=1))
