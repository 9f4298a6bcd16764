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
Benchmark: corexy-sim sweep's device-steps per second against one direct BatchDevices call.

Run ``python3 bench/sweep_throughput.py`` (100 000 runs x 1 s at T = 1 ms:
random belt tensions and rail friction, the circle input; several minutes on a
2-core machine) or ``--quick`` (2 000 runs x 0.2 s, one round, for CI).
``--repeat N`` rounds (default 3), each:

- the sweep: ``run_sweep`` in a fresh Python process (``--one-sweep``: Dask and
  corexy_sim imported, the compiled kernels not loaded yet) on its own
  in-process LocalCluster (one worker thread per core; the kernels' load, the
  cluster's start and stop, Parquet parts, merge and summary in its time),
  metrics final_x, final_y (what the baseline gives) computed in the workers;
- baseline, right after it in this process: the same parameter sets (read from
  the sweep's table) in ONE ``BatchDevices``, built with
  ``BatchDevices.from_columns`` (and, in the first round, as a CoreXYParams per
  set and ``BatchDevices(list)``, as a hand-written sweep does: their
  coefficient tables must be equal) and run (``BatchDevices.run`` over blocks of
  steps, the compiled batch, one numba thread per core) with the same voltages.

Each round's ratio compares the two under about the same load (the machine may
be shared); the median is reported.  Then, once, the same sweep on a
LocalCluster of worker processes already running (given by address, as
``--scheduler``), whose start is timed apart, against one more baseline.

The strict ratio is ``ratio_stepping_only``: the baseline's stepping alone
(the parameter sets in hand) over the whole sweep.  Metrics that need every
step's state (path_length, breakaway_time, ...) record it and cost more:
``--metrics`` names them, e.g. ``--metrics final_x,path_length``.

``--memory RUNS`` instead runs a sweep of about RUNS runs (default 10^6: a
1000 x 1000 grid of initial positions, one step each, four metrics) and prints
the sweep process's peak resident set size (``ru_maxrss`` of RUSAGE_SELF: the
client with the LocalCluster's scheduler and its worker threads).  Prints
JSON with the machine and its load; not a test.
"""

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

from bench_util import machine
from corexy_sim.batch import BatchDevices
from corexy_sim.model.params import CoreXYParams
from corexy_sim.sweep import from_dict, run_sweep
from corexy_sim.sweep.engine import WORKER_ENV
import numpy as np


def spec(runs: int, duration: float, metrics=('final_x', 'final_y')) -> dict:
    """Return the benchmark's sweep: random tensions and friction, a circle input."""
    return {
        'scenario': {'duration': duration,
                     'input': {'circle': {'amplitude': 2.5, 'frequency': 1.0}}},
        'axes': {'belt_tension_1': {'uniform': [0.5, 3.0]},
                 'belt_tension_2': {'uniform': [0.5, 3.0]},
                 'mu_rail_x_kinetic': {'uniform': [0.1, 0.35]}},
        'samples': runs, 'seed': 1, 'metrics': list(metrics),
    }


def baseline(plan, table, build_list: bool = True) -> dict:
    """
    Time one BatchDevices over the sweep's parameter sets, stepped with the same inputs.

    Two constructions of the same batch: a CoreXYParams per set then
    ``BatchDevices(list)`` (what a hand-written loop does; only with
    ``build_list``, it takes seconds), and ``BatchDevices.from_columns`` (the
    sets checked column-wise); their coefficient tables must be equal bit for
    bit, so only the second is stepped.
    """
    axes = plan.axis_names
    cols = {a: table.column(a).to_numpy() for a in axes}
    # Load the compiled kernels first (the sweep pays that in its own time).
    BatchDevices(n=2, solver=plan.scenario.solver).run(np.zeros((1, 2, 2)))
    out = {}
    if build_list:
        t0 = time.perf_counter()
        params = [CoreXYParams(**{a: float(cols[a][i]) for a in axes})
                  for i in range(plan.runs)]
        listed = BatchDevices(params, solver=plan.scenario.solver)
        out['build_list_s'] = time.perf_counter() - t0
    t1 = time.perf_counter()
    batch = BatchDevices.from_columns(cols, solver=plan.scenario.solver)
    out['build_columns_s'] = time.perf_counter() - t1
    if build_list:
        out['same_table'] = bool(np.array_equal(listed._table[listed._index].view(np.int64),
                                                batch._table.view(np.int64)))
        del listed, params
    tau = plan.scenario.params.time_step
    volts = plan.scenario.signal.sample(tau * np.arange(plan.steps))
    n = plan.runs
    # BatchDevices.run over blocks of steps (the voltages of all steps for all
    # devices at once would not fit: 1.6 GB at 100 000 x 1000).
    block = max(1, (1 << 22) // n)
    c3, t3 = time.process_time(), time.perf_counter()
    for b0 in range(0, plan.steps, block):
        b1 = min(plan.steps, b0 + block)
        batch.run(np.broadcast_to(volts[b0:b1, None, :], (b1 - b0, n, 2)))
    out['step_s'] = time.perf_counter() - t3
    out['step_cpu_s'] = time.process_time() - c3
    final_x = table.column('final_x').to_numpy()
    out['same_final_x'] = bool(np.array_equal(batch.x.view(np.int64), final_x.view(np.int64)))
    return out


def _sweep(plan, tmp, name, **kwargs):
    t0 = time.perf_counter()
    result = run_sweep(plan, os.path.join(tmp, name), log=None, **kwargs)
    return result, time.perf_counter() - t0


def one_sweep(runs: int, duration: float, workers: int, metrics, out: str) -> dict:
    """
    Run the default sweep (its own in-process LocalCluster) once; return its times.

    What a fresh ``corexy-sim sweep`` process does after its imports: Dask and
    corexy_sim.sweep imported, the compiled kernels not loaded yet (their load,
    the cluster's start and stop, Parquet, merge and summary are in the time).
    """
    plan = from_dict(spec(runs, duration, metrics))
    load = os.getloadavg()[0]
    c0 = time.process_time()
    result, wall = _sweep(plan, os.path.dirname(out), os.path.basename(out), workers=workers)
    return {'wall_s': wall, 'cpu_s': time.process_time() - c0, 'status': result.status,
            'load_average_1min': round(load, 2)}


def _fresh_sweep(runs, duration, workers, metrics, out) -> dict:
    # One sweep in a new Python process, as a user's corexy-sim sweep runs.
    args = [sys.executable, os.path.abspath(__file__), '--one-sweep', out, '--runs', str(runs),
            '--duration', repr(duration), '--workers', str(workers),
            '--metrics', ','.join(metrics)]
    done = subprocess.run(args, capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def throughput(runs: int, duration: float, workers: int, metrics, repeat: int = 3) -> dict:
    """
    Run the sweep and the baseline, interleaved ``repeat`` times; return times and ratios.

    Each round is the default sweep in a fresh process, then the baseline's
    stepping in this one: the ratio of each round compares the two under about
    the same load (this machine is shared), and the median is reported.
    """
    import distributed
    import pyarrow.parquet as pq
    plan = from_dict(spec(runs, duration, metrics))
    env = {'NUMBA_NUM_THREADS': str(max(1, (os.cpu_count() or 1) // workers)), **WORKER_ENV}
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        load_before = os.getloadavg()
        table = None
        for k in range(repeat):
            out = os.path.join(tmp, f'own{k}')
            sw = _fresh_sweep(runs, duration, workers, metrics, out)
            got = pq.read_table(os.path.join(out, 'results.parquet'))
            if table is None:
                table = got
            sw['same_table'] = table.equals(got)
            base = baseline(plan, table, build_list=k == 0)
            if k == 0:
                listed = base
            rounds.append({'sweep': sw, 'baseline': base,
                           'ratio_stepping_only': base['step_s'] / sw['wall_s']})
        # The same sweep on a cluster of worker processes already running (as with
        # --scheduler): the engine's cost without a cluster's start, which is per
        # sweep, not per run.
        t0 = time.perf_counter()
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                           dashboard_address=':0', env=env)
        start_s = time.perf_counter() - t0
        try:
            _r, running_s = _sweep(plan, tmp, 'running', scheduler=cluster.scheduler_address)
        finally:
            cluster.close()
        same_tables = table.equals(pq.read_table(os.path.join(tmp, 'running',
                                                              'results.parquet')))
        base = baseline(plan, table, build_list=False)
    device_steps = plan.runs * plan.steps
    median = statistics.median
    ratios = [r['ratio_stepping_only'] for r in rounds]
    sweep_s = median(r['sweep']['wall_s'] for r in rounds)
    step_s = median(r['baseline']['step_s'] for r in rounds)
    built_s = median(r['baseline']['build_columns_s'] + r['baseline']['step_s'] for r in rounds)
    return {
        'runs': plan.runs, 'steps_per_run': plan.steps, 'workers': workers,
        'metrics': list(plan.metrics), 'status': rounds[0]['sweep']['status'],
        'load_average_before': [round(x, 2) for x in load_before],
        'rounds': rounds,
        'sweep_wall_s': sweep_s, 'sweep_on_running_cluster_s': running_s,
        'running_cluster_baseline_step_s': base['step_s'],
        'cluster_start_s': start_s,
        'same_tables': same_tables and all(r['sweep']['same_table'] for r in rounds),
        'same_final_x': all(r['baseline']['same_final_x'] for r in rounds),
        'same_coefficients_list_and_columns': listed['same_table'],
        'sweep_device_steps_per_s': device_steps / sweep_s,
        'baseline_stepping_only_device_steps_per_s': device_steps / step_s,
        'ratio_stepping_only': median(ratios),
        'ratio_stepping_only_each_round': ratios,
        'ratio_stepping_only_running_cluster': base['step_s'] / running_s,
        'ratio_columns_built': built_s / sweep_s,
        'ratio_list_built': (listed['build_list_s'] + listed['step_s'])
        / rounds[0]['sweep']['wall_s'],
        'runs_per_s_per_worker': plan.runs / sweep_s / workers,
    }


def memory(runs: int, workers: int) -> dict:
    """Run a sweep of ``runs`` one-step runs; return the client's peak RSS."""
    # A grid over the initial position: one parameter set for all, so the workers
    # are quick; the client's work (tasks, parts, merge, summary) is per run alone.
    side = int(math.ceil(math.sqrt(runs)))
    scen = {'duration': 0.001, 'input': {'constant': {'v1': 3.0, 'v2': 0.5}}}
    plan = from_dict({'scenario': scen,
                      'axes': {'initial.x': {'linspace': [-0.1, 0.1, side]},
                               'initial.y': {'linspace': [-0.1, 0.1, side]}},
                      'metrics': ['final_x', 'final_y', 'path_length', 'breakaway_time']})
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_sweep(plan, os.path.join(tmp, 'out'), workers=workers, log=None)
        wall = time.perf_counter() - t0
        size = os.path.getsize(os.path.join(tmp, 'out', 'results.parquet'))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {'runs': plan.runs, 'workers': workers, 'wall_s': wall, 'status': result.status,
            'results_parquet_MB': size / 1e6, 'client_peak_rss_MB': peak / 1e6}


def run(quick: bool) -> dict:
    """
    Return the throughput measurement for bench/run_all.py (quick: 2 000 runs x 0.2 s).

    :param quick: the CI smoke test instead of 100 000 runs x 1 s
    """
    try:
        import distributed  # noqa: F401  (the sweep extra)
        import pyarrow  # noqa: F401
    except ImportError:
        return {'skipped': 'the sweep extra (dask distributed, pyarrow) is not installed'}
    workers = os.cpu_count() or 1
    if quick:
        return throughput(2000, 0.2, workers, ('final_x', 'final_y'), repeat=1)
    return throughput(100000, 1.0, workers, ('final_x', 'final_y'))


def main() -> None:
    """Parse the command line and print the results as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='2 000 runs x 0.2 s')
    parser.add_argument('--memory', type=int, nargs='?', const=10**6, metavar='RUNS',
                        help='measure the client peak RSS over RUNS one-step runs instead')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--metrics', default='final_x,final_y',
                        help='comma-separated metrics of the sweep (default final_x,final_y)')
    parser.add_argument('--repeat', type=int, default=3,
                        help='rounds of (sweep, baseline), interleaved (default 3)')
    # One sweep into DIR, timed (the fresh process of each round).
    parser.add_argument('--one-sweep', metavar='DIR', help=argparse.SUPPRESS)
    parser.add_argument('--runs', type=int, default=100000, help=argparse.SUPPRESS)
    parser.add_argument('--duration', type=float, default=1.0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    metrics = tuple(args.metrics.split(','))
    if args.one_sweep:
        json.dump(one_sweep(args.runs, args.duration, args.workers, metrics, args.one_sweep),
                  sys.stdout)
        return
    out = {'machine': machine()}
    if args.memory:
        out['sweep_memory'] = memory(args.memory, args.workers)
    elif args.quick:
        out['sweep_throughput'] = throughput(2000, 0.2, args.workers, metrics, args.repeat)
    else:
        out['sweep_throughput'] = throughput(100000, 1.0, args.workers, metrics, args.repeat)
    out['load_average_after'] = [round(x, 2) for x in os.getloadavg()]
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == '__main__':
    main()
