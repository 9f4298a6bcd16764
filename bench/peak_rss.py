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
Benchmark: peak memory of ``corexy-sim run`` against the simulated duration.

Run ``python3 bench/peak_rss.py`` (1 min, 10 min, 1 h and 10 h of simulated
time, the Fig. 6 circle input of ``scenarios/fig6_circle.yaml``, T = 1 ms; the
10 h run takes several minutes and writes a CSV of about 9 GB into a temporary
folder, removed afterwards) or pass
durations in seconds: ``python3 bench/peak_rss.py 60 600 --bag``.  Each run is
a separate ``python -m corexy_sim.cli run`` process of this working
tree; its peak resident set size comes from ``wait4`` (the kernel's
``ru_maxrss`` of that child alone).  Prints a table, the least-squares slope of
peak RSS against duration [MB per simulated hour] and the machine.  Not a test:
the numbers depend on the machine.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

from bench_util import machine, machine_line, ROOT
import numpy as np
import yaml

DURATIONS = (60.0, 600.0, 3600.0, 36000.0)
#: The shipped Fig. 6 scenario (checked against the experiments table by a test), run longer.
SCENARIO = ROOT / 'scenarios' / 'fig6_circle.yaml'


def measure(duration: float, solver: str, bag: bool, work: str) -> dict:
    """
    Run one scenario in a child process; return its peak RSS [MB], wall time and outputs.

    :param duration: simulated time [s]
    :param solver: the solver's name
    :param bag: also write the rosbag2
    :param work: a scratch folder (the outputs are removed after the run)
    """
    path = os.path.join(work, f'{duration:g}.yaml')
    scenario = yaml.safe_load(SCENARIO.read_text(encoding='utf-8'))
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump(dict(scenario, duration=duration, solver=solver), f)
    out = os.path.join(work, 'out')
    argv = [sys.executable, '-m', 'corexy_sim.cli', 'run', path, '--out', out, '-q']
    if bag:
        argv.append('--bag')
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    start = time.perf_counter()
    child = subprocess.Popen(argv, env=env)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0:
        raise SystemExit(f'run of {duration:g} s failed with exit status {child.returncode}')
    sizes = {}
    for name in ('trajectory.csv', 'bag'):
        p = os.path.join(out, name)
        if os.path.isdir(p):
            sizes[name] = sum(os.path.getsize(os.path.join(p, f)) for f in os.listdir(p))
        elif os.path.exists(p):
            sizes[name] = os.path.getsize(p)
    shutil.rmtree(out)
    return {'duration_s': duration, 'steps': int(round(duration / 0.001)),
            'peak_rss_mb': usage.ru_maxrss / 1024.0, 'wall_s': wall,
            'output_bytes': sizes}


def main() -> None:
    """Measure every duration and print the table, the slope and the machine."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('durations', nargs='*', type=float, default=DURATIONS,
                        help='simulated durations [s] (default: 1 min, 10 min, 1 h, 10 h)')
    parser.add_argument('--solver', default='exact')
    parser.add_argument('--bag', action='store_true', help='also write the rosbag2')
    parser.add_argument('--work', help='scratch folder (default: a temporary one)')
    parser.add_argument('--json', help='also write the results to this file')
    args = parser.parse_args()
    m = machine()
    rows = []
    with tempfile.TemporaryDirectory(dir=args.work) as work:
        for duration in args.durations:
            row = measure(duration, args.solver, args.bag, work)
            rows.append(row)
            out_mb = sum(row['output_bytes'].values()) / 1e6
            print(f'{duration:9.0f} s ({row["steps"]:>9d} steps): peak RSS '
                  f'{row["peak_rss_mb"]:7.1f} MB, {row["wall_s"]:7.1f} s wall, '
                  f'{out_mb:9.1f} MB written', flush=True)
    d = np.array([r['duration_s'] for r in rows]) / 3600.0
    rss = np.array([r['peak_rss_mb'] for r in rows])
    slope = float(np.polyfit(d, rss, 1)[0]) if len(rows) > 1 else float('nan')
    print(f'slope of peak RSS against duration: {slope:.3f} MB per simulated hour '
          f'({args.solver} solver{", with bag" if args.bag else ""})')
    print('machine: ' + machine_line(m))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump({'rows': rows, 'slope_mb_per_hour': slope, 'machine': m,
                       'solver': args.solver, 'bag': args.bag}, f, indent=2)


if __name__ == '__main__':
    main()
