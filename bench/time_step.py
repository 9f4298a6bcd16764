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
A 60 s run at T = 10 ms against T = 1 ms, for an input piecewise constant on a 10 ms grid.

The zoh solver integrates each held step exactly, so ten 1 ms steps and one
10 ms step under the same voltage end in the same state (to rounding): a run
at T = 10 ms gives the 1 ms run's states at the 10 ms instants in about a tenth
of the time.  Inputs: the article's rectangular voltages (Fig. 4's square waves,
repeated for 60 s) and a 100 Hz controller's command (a new random level every
10 ms).  Timed: the bare device loop and :func:`corexy_sim.offline.runner.run`
(which also records every step), best of the repeats, as the ratio T = 1 ms
time / T = 10 ms time in the same run.  The exact solver is run the same way
for comparison: it is first order in T, so its two runs differ.
"""

import math

from bench_util import interleaved_timings, standalone_main
from corexy_sim.device import CoreXYDevice
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import runner
from corexy_sim.offline.experiments import square_waves
import numpy as np

DURATION = 60.0
GRID = 0.01


def _levels(name: str, duration: float) -> np.ndarray:
    """Return the voltages of each 10 ms slot, shape (slots, 2) [V]."""
    slots = int(round(duration / GRID))
    if name == 'rectangular':
        signal = square_waves(duration=duration)
        return signal.sample((np.arange(slots) + 0.5) * GRID)
    rng = np.random.default_rng(100)
    return rng.uniform(-4.0, 4.0, size=(slots, 2))


def _bare(solver: str, time_step: float, levels: np.ndarray):
    per_slot = int(round(GRID / time_step))
    volts = np.repeat(levels, per_slot, axis=0).tolist()
    states = []

    def run():
        dev = CoreXYDevice(CoreXYParams(time_step=time_step), solver=solver)
        step = dev.step
        del states[:]
        for k, (v1, v2) in enumerate(volts):
            step(v1, v2)
            if (k + 1) % per_slot == 0:
                states.append((dev.x, dev.y))
        return len(volts)
    return run, states


def _runner(solver: str, time_step: float, levels: np.ndarray):
    def signal(t):
        v = levels[min(int(math.floor(t / GRID + 1e-6)), len(levels) - 1)]
        return v[0], v[1]

    def run():
        dev = CoreXYDevice(CoreXYParams(time_step=time_step), solver=solver)
        runner.run(dev, signal, len(levels) * GRID)
        return int(round(len(levels) * GRID / time_step))
    return run


def run(quick: bool = False) -> dict:
    """
    Time both runs of both inputs and compare their states at the 10 ms instants.

    :param quick: 2 s instead of 60 s, one repeat
    :returns: {'inputs': {name: {'timings': ..., 'ratio_bare', 'ratio_runner',
        'zoh_max_difference_m', 'exact_max_difference_m'}}, 'duration_s', 'repeats'}
    """
    duration = 2.0 if quick else DURATION
    repeats = 1 if quick else 3
    out = {}
    for name in ('rectangular', 'controller_100hz'):
        levels = _levels(name, duration)
        runs, states = {}, {}
        for solver in ('zoh', 'exact'):
            for label, ts in (('1ms', 1e-3), ('10ms', 1e-2)):
                runs[f'{solver}_{label}'], states[(solver, label)] = _bare(solver, ts, levels)
        for label, ts in (('1ms', 1e-3), ('10ms', 1e-2)):
            runs[f'runner_zoh_{label}'] = _runner('zoh', ts, levels)
        timings = interleaved_timings(runs, repeats)
        diff = {}
        for solver in ('zoh', 'exact'):
            fine = np.array(states[(solver, '1ms')])
            coarse = np.array(states[(solver, '10ms')])
            diff[solver] = float(np.max(np.abs(fine - coarse)))
        out[name] = {
            'timings': timings,
            'ratio_bare': timings['zoh_1ms']['best_s'] / timings['zoh_10ms']['best_s'],
            'ratio_runner': (timings['runner_zoh_1ms']['best_s']
                             / timings['runner_zoh_10ms']['best_s']),
            'zoh_max_difference_m': diff['zoh'],
            'exact_max_difference_m': diff['exact'],
        }
    return {'inputs': out, 'duration_s': duration, 'repeats': repeats}


def main() -> None:
    """Run the benchmark and print its results as JSON."""
    standalone_main(__doc__, 'time_step', run)


if __name__ == '__main__':
    main()
