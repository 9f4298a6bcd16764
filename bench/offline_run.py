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
Benchmark: ``corexy-sim run``, whole process, against a baseline revision in the same run.

Run ``python3 bench/offline_run.py`` (60 s and 600 s of a circle input, 3 V,
0.5 Hz, T = 1 ms, the default solver: CSV only and with ``--bag``),
``--long`` adds the 1 h run with ``--bag``, ``--quick`` runs 2 s cases only
(a smoke test, for CI).  Every case is a fresh ``python3 -m corexy_sim.cli run``
process (interpreter start and imports included) of this working tree and of
the baseline (``--baseline REV``, default ``main``, extracted with
``git archive`` into a temporary folder; ``--baseline none`` skips it; not run
for the 1 h case), warm caches (Python's bytecode written, as an installed package
has it, whatever PYTHONDONTWRITEBYTECODE says): the 60 s cases run once untimed first, then
``--repeat`` times interleaved (this tree, baseline, ...), the longer ones
once (numba's cache of each tree filled first by an untimed 120 s run); the best
wall time counts.  Prints per case the wall time, the CPU time
(user + sys of the child, from ``wait4``), the peak RSS, the speed as a
multiple of real time and the ratio to the baseline, and the machine with its
load average.  ``--cold`` also times a 200 s run (long enough for the compiled
path) with an empty numba cache (``NUMBA_CACHE_DIR`` a new folder) and again
with that cache filled: what a newcomer's first call costs.  ``--bounds`` times
what bounds a short run, by CPU time: interpreter start, each import, 60 000
interpreted steps, the CSV rows by ``%`` and by the compiled formatter.
``--threads-off`` adds this tree with ``COREXY_SIM_OFFLINE_THREADS=1`` and ``=0``
(background threads forced on, and off: the same bytes, written by the main
thread alone; "this tree" decides by the load, as by default);
``--repeat-long N`` times the longer cases N times too.  ``--threshold``
(alone) times runs of 20 s to 100 s interpreted and compiled, CSV only and with
``--bag`` (and the baseline's compiled runs): where they cross is the runner's
threshold.  ``--json FILE`` writes the results.  Not a test: the numbers depend on
the machine and its load.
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
import yaml

#: The scenario: the circle input of the issue (3 V, 0.5 Hz), the default solver.
SCENARIO = {'description': 'circle input, 3 V, 0.5 Hz', 'input': {
    'circle': {'amplitude': 3.0, 'frequency': 0.5, 'phase': 0.0}}}
#: (simulated seconds, --bag, goal as a multiple of real time) of the issue.
CASES = ((60.0, False, 100.0), (60.0, True, 60.0), (600.0, False, 300.0), (600.0, True, 150.0))
LONG = ((3600.0, True, 120.0),)
QUICK = ((2.0, False, None), (2.0, True, None))
#: The newcomer's case (--cold): 200 000 steps, past the runner's compiled threshold.
COLD_DURATION = 200.0
#: The untimed run that fills numba's cache of each tree first (compiled path).
WARM_DURATION = 120.0


def extract(rev: str, work: str) -> str:
    """Return a folder holding revision ``rev`` of this repository (``git archive``)."""
    dest = os.path.join(work, 'baseline')
    os.makedirs(dest)
    archive = subprocess.run(['git', '-C', str(ROOT), 'archive', rev], check=True,
                             capture_output=True).stdout
    subprocess.run(['tar', '-x', '-C', dest], input=archive, check=True)
    return dest


def run_once(tree: str, scenario: str, out: str, bag: bool, env_extra=None) -> dict:
    """
    Run ``corexy-sim run`` of ``tree`` in a child process; return wall, CPU and peak RSS.

    :param tree: the source folder (put first on PYTHONPATH)
    :param scenario: the scenario file
    :param out: the output folder (replaced, removed afterwards)
    :param bag: also write the bag
    :param env_extra: more environment variables
    """
    argv = [sys.executable, '-m', 'corexy_sim.cli', 'run', scenario, '--out', out, '-q',
            '--force'] + (['--bag'] if bag else [])
    env = dict(os.environ, PYTHONPATH=tree, **(env_extra or {}))
    # An installed package has its bytecode compiled (pip does it); a tree run with
    # PYTHONDONTWRITEBYTECODE would recompile every module in every timed process.
    env.pop('PYTHONDONTWRITEBYTECODE', None)
    start = time.perf_counter()
    child = subprocess.Popen(argv, env=env, cwd=tree)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f'{tree}: run of {scenario} failed with exit status {code}')
    shutil.rmtree(out, ignore_errors=True)
    return {'wall_s': wall, 'cpu_s': usage.ru_utime + usage.ru_stime,
            'peak_rss_mb': usage.ru_maxrss / 1024.0}


#: What bounds a short run (--bounds): child processes timed whole, best of --repeat.
BOUND_PROCESSES = (
    ('interpreter start (python3 -c pass)', 'pass'),
    ('+ import numpy', 'import numpy'),
    ('+ import corexy_sim.cli (run path: cli, runner, scenario)',
     'import corexy_sim.cli, corexy_sim.offline.scenario'),
    ("+ import rosbags and the bag writer's typestore (--bag)",
     'import corexy_sim.cli; from corexy_sim.offline import bag; bag._rosbags()'),
    ('import numba (the compiled path)', 'import numba'),
    ('numba as the package loads it (scipy, coverage, cffi kept out)',
     'from corexy_sim.solvers import load_compiled; load_compiled()'),
    ('import numba + load the cached zoh run kernel and the CSV formatter',
     'import numpy as np; from corexy_sim import CoreXYDevice, CoreXYParams; '
     'from corexy_sim.offline import csvformat; CoreXYDevice(CoreXYParams()).run('
     'np.zeros((1, 2))); csvformat._compiled()'),
)
#: In one process (--bounds): the work of a 60 s run, 60 000 steps, by part.
BOUND_WORK = """
import time, numpy as np
from corexy_sim import CoreXYDevice, CoreXYParams
from corexy_sim.offline import csvformat, runner
n = 60000
t = 1e-3 * np.arange(n)
v = 3.0 * np.stack([np.cos(np.pi * t), np.sin(np.pi * t)], axis=1)
dev = CoreXYDevice(CoreXYParams())
c0 = time.process_time()
for a, b in v.tolist():
    dev.step(a, b)
c1 = time.process_time()
cols = runner.step_chunk(CoreXYDevice(CoreXYParams()), v, compiled=False)
c2 = time.process_time()
sink = runner.CsvSink('/dev/null', compiled=False)
sink(0, cols)
c3 = time.process_time()
sink = runner.CsvSink('/dev/null', compiled=True)
sink(0, cols)
c4 = time.process_time()
sink(0, cols)
c5 = time.process_time()
print(c1 - c0, c2 - c1, c3 - c2, c5 - c4)
"""
BOUND_WORK_NAMES = ('60 000 device.step() calls alone', 'the same stepped by the runner, '
                    'rows read into columns', "the 60 000 CSV rows by '%' (the short path)",
                    'the 60 000 CSV rows by the compiled formatter (loaded)')


def cpu_of(argv, env, cwd=None) -> float:
    """Return the CPU time [s] (user + sys) of a child process running ``argv`` in ``cwd``."""
    child = subprocess.Popen(argv, env=env, cwd=cwd)
    _, status, usage = os.wait4(child.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f'{argv} failed')
    return usage.ru_utime + usage.ru_stime


def bounds(repeat: int) -> dict:
    """Time what bounds a short run: start, imports, stepping, formatting (CPU seconds)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = {}
    for label, code in BOUND_PROCESSES:
        out[label] = min(cpu_of([sys.executable, '-c', code], env) for _ in range(repeat))
    best = None
    for _ in range(repeat):
        text = subprocess.run([sys.executable, '-c', BOUND_WORK], env=env, check=True,
                              capture_output=True, text=True).stdout
        got = [float(x) for x in text.split()]
        best = got if best is None else [min(a, b) for a, b in zip(best, got)]
    out.update(zip(BOUND_WORK_NAMES, best))
    for label, cpu in out.items():
        print(f'bound: {label:72s} {cpu:6.3f} s CPU', flush=True)
    return out


#: A run with the runner's interpreted/compiled threshold forced (--threshold).
FORCED_RUN = """
import sys
from corexy_sim.offline import run_to_folder, runner
least = int(sys.argv[1])
runner.COMPILED_MIN_STEPS = run_to_folder.COMPILED_MIN_STEPS = least
from corexy_sim.cli import main
sys.exit(main(sys.argv[2:]))
"""
#: Simulated seconds (x 1000 steps) of the --threshold cases.
THRESHOLD_DURATIONS = (20.0, 40.0, 60.0, 80.0, 100.0)


def threshold(work: str, repeat: int, baseline: str) -> list:
    """
    Time whole runs interpreted and compiled at several lengths (CPU s, best of ``repeat``).

    Each run is a fresh process whose runner threshold is forced to every run
    (compiled) or to none (interpreted), CSV only and with ``--bag``; where the
    two cross is what ``runner.COMPILED_MIN_STEPS`` should be.  The baseline
    revision's compiled runs are timed too (its fixed cost, the same run).
    """
    trees = {'': str(ROOT)}
    if baseline != 'none':
        trees[baseline] = extract(baseline, work)
    out_dir = os.path.join(work, 'out')
    cases = [('interpreted', '', 10 ** 12), ('compiled', '', 0)] + [
        (f'compiled {name}', name, 0) for name in trees if name]

    def forced(case, path, bag):
        _, tree, least = case
        env = dict(os.environ, PYTHONPATH=trees[tree])
        env.pop('PYTHONDONTWRITEBYTECODE', None)
        argv = [sys.executable, '-c', FORCED_RUN, str(least), 'run', path, '--out', out_dir,
                '-q', '--force'] + (['--bag'] if bag else [])
        # In the tree: ``python3 -c`` puts the working directory first on sys.path.
        cpu = cpu_of(argv, env, trees[tree])
        shutil.rmtree(out_dir, ignore_errors=True)
        return cpu

    rows = []
    for duration in THRESHOLD_DURATIONS:
        path = os.path.join(work, f'threshold{duration:g}.yaml')
        with open(path, 'w', encoding='utf-8') as f:
            yaml.safe_dump(dict(SCENARIO, duration=duration), f)
        for bag in (False, True):
            if not rows:
                for case in cases:  # untimed: numba's cache of each tree filled
                    forced(case, path, bag)
            best = {}
            for _ in range(repeat):
                for case in cases:
                    cpu = forced(case, path, bag)
                    best[case[0]] = min(best.get(case[0], cpu), cpu)
            rows.append({'duration_s': duration, 'bag': bag, **best})
            print(f'threshold: {duration:5g} s ({duration * 1000:6.0f} steps) '
                  f'{"CSV + bag" if bag else "CSV only "} '
                  + ', '.join(f'{name} {cpu:6.3f} s' for name, cpu in best.items())
                  + f' (CPU); load average {tuple(round(x, 2) for x in os.getloadavg())}',
                  flush=True)
    return rows


def configurations(args, work: str):
    """Return {name: source folder} and {name: environment} of every configuration timed."""
    trees = {'this tree': str(ROOT)}
    envs = {}
    if args.threads_off:
        for name, value in (('threads on', '1'), ('threads off', '0')):
            trees[name] = str(ROOT)
            envs[name] = {'COREXY_SIM_OFFLINE_THREADS': value}
    if args.baseline != 'none':
        trees[f'baseline {args.baseline}'] = extract(args.baseline, work)
    return trees, envs


def main() -> None:
    """Time every case for this tree and the baseline; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='2 s cases only (CI)')
    parser.add_argument('--long', action='store_true', help='also the 1 h run with --bag')
    parser.add_argument('--baseline', default='main', help="revision to compare ('none': skip)")
    parser.add_argument('--repeat', type=int, default=3, help='timed runs per case (best)')
    parser.add_argument('--cold', action='store_true', help='also a run with an empty numba '
                        'cache')
    parser.add_argument('--bounds', action='store_true', help='also time what bounds a '
                        'short run (start, imports, stepping, formatting), CPU seconds')
    parser.add_argument('--threshold', action='store_true', help='only time runs of several '
                        'lengths interpreted and compiled (where runner.COMPILED_MIN_STEPS '
                        'belongs), CPU seconds')
    parser.add_argument('--repeat-long', type=int, default=1, help='timed runs per case of '
                        'more than 60 s (best)')
    parser.add_argument('--threads-off', action='store_true', help='also time this tree with '
                        'COREXY_SIM_OFFLINE_THREADS=1 and =0 (background threads forced on, '
                        'and off: the CSV and the bag written by the main thread alone)')
    parser.add_argument('--json', help='write the results to this file')
    args = parser.parse_args()
    cases = QUICK if args.quick else CASES + (LONG if args.long else ())
    m = machine()
    print('machine: ' + machine_line(m), flush=True)
    results = {'machine': m, 'baseline': args.baseline, 'cases': []}
    if args.threshold:
        with tempfile.TemporaryDirectory() as work:
            results['threshold'] = threshold(work, args.repeat, args.baseline)
        write_json(args.json, results)
        return
    with tempfile.TemporaryDirectory() as work:
        trees, envs = configurations(args, work)
        out = os.path.join(work, 'out')
        # Warm numba's cache (a fresh tree compiles on its first long run): one run
        # of each tree past the compiled threshold before anything is timed.
        path = os.path.join(work, 'warm.yaml')
        with open(path, 'w', encoding='utf-8') as f:
            yaml.safe_dump(dict(SCENARIO, duration=WARM_DURATION), f)
        for tree in trees.values():
            run_once(tree, path, out, False)
        for duration, bag, goal in cases:
            path = os.path.join(work, f'{duration:g}.yaml')
            with open(path, 'w', encoding='utf-8') as f:
                yaml.safe_dump(dict(SCENARIO, duration=duration), f)
            repeat = args.repeat if duration <= 60 else args.repeat_long
            best = {}
            # The baseline of the hour-long case alone would take a quarter of an hour.
            here = {k: v for k, v in trees.items()
                    if duration <= 600 or not k.startswith('baseline')}
            if duration <= 60:
                for name, tree in here.items():
                    run_once(tree, path, out, bag, envs.get(name))   # warm: page, numba cache
            for _ in range(repeat):
                for name, tree in here.items():
                    r = run_once(tree, path, out, bag, envs.get(name))
                    if name not in best or r['wall_s'] < best[name]['wall_s']:
                        best[name] = r
            row = {'duration_s': duration, 'bag': bag, 'goal_x_real_time': goal,
                   'load_average': os.getloadavg(), 'runs': best}
            results['cases'].append(row)
            label = f'{duration:6g} s {"CSV + bag" if bag else "CSV only "}'
            mine = best['this tree']
            for name, r in best.items():
                ratio = (f'; this tree {r["wall_s"] / mine["wall_s"]:.2f}x faster by wall, '
                         f'{r["cpu_s"] / mine["cpu_s"]:.2f}x by CPU' if r is not mine else '')
                print(f'{label} {name:16s} wall {r["wall_s"]:7.2f} s '
                      f'({duration / r["wall_s"]:6.0f}x real time), CPU {r["cpu_s"]:7.2f} s '
                      f'({duration / r["cpu_s"]:6.0f}x), peak RSS {r["peak_rss_mb"]:6.1f} MB'
                      f'{ratio}', flush=True)
            if goal:
                print(f'{label} goal >= {goal:g}x real time: '
                      f'{"met" if duration / mine["wall_s"] >= goal else "missed"} by wall, '
                      f'{"met" if duration / mine["cpu_s"] >= goal else "missed"} by CPU; '
                      f'load average {tuple(round(x, 2) for x in os.getloadavg())}',
                      flush=True)
        if args.cold:
            # Long enough to take the compiled path (runner.COMPILED_MIN_STEPS).
            path = os.path.join(work, 'cold.yaml')
            with open(path, 'w', encoding='utf-8') as f:
                yaml.safe_dump(dict(SCENARIO, duration=COLD_DURATION), f)
            cache = tempfile.mkdtemp(dir=work)
            cold = run_once(str(ROOT), path, out, False, {'NUMBA_CACHE_DIR': cache})
            warm = run_once(str(ROOT), path, out, False, {'NUMBA_CACHE_DIR': cache})
            results['cold'] = {'cold': cold, 'warm': warm}
            print(f'{COLD_DURATION:g} s CSV only, empty numba cache: wall {cold["wall_s"]:.2f} s, '
                  f'CPU '
                  f'{cold["cpu_s"]:.2f} s; the next run (cache filled): wall '
                  f'{warm["wall_s"]:.2f} s, CPU {warm["cpu_s"]:.2f} s', flush=True)
    if args.bounds:
        results['bounds'] = bounds(args.repeat)
    print('load average at the end: ' + str(tuple(round(x, 2) for x in os.getloadavg())))
    write_json(args.json, results)


def write_json(path, results: dict) -> None:
    """Write ``results`` to the file ``path`` as JSON (nothing if ``path`` is None)."""
    if path:
        with open(path, 'w', encoding='utf-8') as f:
            json.dump(results, f, indent=2)


if __name__ == '__main__':
    main()
