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
Benchmark: a 60 s offline run without bag or plots, against the bare device loop.

Run ``python3 bench/offline_run.py``.  Prints the wall time of the bare loop
(``device.step`` for every step, nothing recorded), of ``runner.run`` and of
the whole ``corexy-sim run`` (scenario, run, CSV), their ratios and the
machine, for every registered solver.  The input is the shipped Fig. 6 scenario
(``scenarios/fig6_circle.yaml``, the experiment of
:data:`corexy_sim.offline.experiments.FIGURE_EXPERIMENTS`) run for 60 s.  Not a
test: the numbers depend on the machine and its load.
"""

import os
import platform
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench_util import best_of  # noqa: E402, I100 (after the path insert)
from corexy_sim import cli  # noqa: E402
from corexy_sim.device import CoreXYDevice  # noqa: E402
from corexy_sim.offline import runner  # noqa: E402
from corexy_sim.offline.experiments import FIGURE_EXPERIMENTS  # noqa: E402
from corexy_sim.solvers import SOLVERS  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

DURATION = 60.0
EXPERIMENT = FIGURE_EXPERIMENTS['fig6_circle']
SCENARIO = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        'scenarios', 'fig6_circle.yaml')


def main() -> None:
    """Time the three variants for every solver and print a table."""
    signal = EXPERIMENT.signal
    with open(SCENARIO, encoding='utf-8') as f:
        base = yaml.safe_load(f)
    n = runner.step_count(DURATION, 0.001)
    volts = signal.sample(0.001 * np.arange(n)).tolist()
    print(f'machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, '
          f'Python {platform.python_version()}, {platform.platform()}')
    print(f'load average: {os.getloadavg()}')
    print(f'{DURATION:g} s at T = 1 ms ({n} steps), {EXPERIMENT.description}')
    with tempfile.TemporaryDirectory() as tmp:
        for solver in SOLVERS:
            params = EXPERIMENT.params()

            def bare():
                dev = CoreXYDevice(params, solver=solver)
                step = dev.step
                for v1, v2 in volts:
                    step(v1, v2)

            def run():
                runner.run(CoreXYDevice(params, solver=solver), signal, DURATION)

            path = os.path.join(tmp, f'{solver}.yaml')
            with open(path, 'w', encoding='utf-8') as f:
                yaml.safe_dump(dict(base, duration=DURATION, solver=solver), f)

            def whole():
                code = cli.main(['run', path, '--out', os.path.join(tmp, 'out'), '-q',
                                 '--force'])
                assert code == 0, f'corexy-sim run failed with exit status {code}'

            t_bare, t_run, t_cli = best_of(bare), best_of(run), best_of(whole)
            print(f'{solver:8s} bare loop {t_bare:.3f} s | runner.run {t_run:.3f} s '
                  f'({t_run / t_bare:.2f}x) | corexy-sim run incl. CSV {t_cli:.3f} s '
                  f'({t_cli / t_bare:.2f}x) | {DURATION / t_cli:.0f}x real time')


if __name__ == '__main__':
    main()
