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
2-core machine) or ``--quick`` (2 000 runs x 0.2 s, for CI).  In the same
process, one after the other:

- the sweep: ``run_sweep`` on its own in-process LocalCluster (one worker per
  core; its start and stop included), metrics final_x, final_y (what the
  baseline gives) computed in the workers, Parquet parts, merge and summary
  included; then the same sweep on a LocalCluster already running (given by
  address, as ``--scheduler``), whose start is timed apart;
- baseline: the same parameter sets (read from the sweep's own table) in ONE
  ``BatchDevices``, built two ways (a CoreXYParams per set and
  ``BatchDevices(list)``, as a hand-written sweep does; and
  ``BatchDevices.from_columns``) and run (``BatchDevices.run`` over blocks of
  steps, the compiled batch, one numba thread per core) with the same voltages.

The strict ratio is ``ratio_stepping_only``: the baseline's stepping alone
(the parameter sets in hand) over the whole sweep.  Metrics that need every
step's state (path_length, breakaway_time, ...) record it and cost more:
``--metrics`` names them, e.g. ``--metrics final_x,path_length``.

``--memory RUNS`` instead runs a sweep of about RUNS runs (default 10^6: a
1000 x 1000 grid of initial positions, one step each, four metrics) and prints
the client process's peak resident set size (``ru_maxrss`` of RUSAGE_SELF: the
client with the LocalCluster's scheduler, not the worker processes).  Prints
JSON with the machine and its load; not a test.
"""

import argparse
import json
import math
import os
import resource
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


def baseline(plan, table) -> dict:
    """
    Time one BatchDevices over the sweep's parameter sets, stepped with the same inputs.

    Two constructions of the same batch: a CoreXYParams per set then
    ``BatchDevices(list)`` (what a hand-written loop does), and
    ``BatchDevices.from_columns`` (the sets checked column-wise); their
    coefficient tables must be equal bit for bit, so only the second is stepped.
    """
    axes = plan.axis_names
    cols = {a: table.column(a).to_numpy() for a in axes}
    # Load the compiled kernels first (the workers did that in the sweep's time).
    BatchDevices(n=1, solver=plan.scenario.solver).run(np.zeros((1, 1, 2)))
    t0 = time.perf_counter()
    params = [CoreXYParams(**{a: float(cols[a][i]) for a in axes}) for i in range(plan.runs)]
    listed = BatchDevices(params, solver=plan.scenario.solver)
    t1 = time.perf_counter()
    batch = BatchDevices.from_columns(cols, solver=plan.scenario.solver)
    t2 = time.perf_counter()
    same_table = bool(np.array_equal(listed._table[listed._index].view(np.int64),
                                     batch._table.view(np.int64)))
    del listed, params
    tau = plan.scenario.params.time_step
    volts = plan.scenario.signal.sample(tau * np.arange(plan.steps))
    n = plan.runs
    # BatchDevices.run over blocks of steps (the voltages of all steps for all
    # devices at once would not fit: 1.6 GB at 100 000 x 1000).
    block = max(1, (1 << 22) // n)
    t3 = time.perf_counter()
    for b0 in range(0, plan.steps, block):
        b1 = min(plan.steps, b0 + block)
        batch.run(np.broadcast_to(volts[b0:b1, None, :], (b1 - b0, n, 2)))
    t4 = time.perf_counter()
    final_x = table.column('final_x').to_numpy()
    return {'build_list_s': t1 - t0, 'build_columns_s': t2 - t1, 'step_s': t4 - t3,
            'same_table': same_table,
            'same_final_x': bool(np.array_equal(batch.x.view(np.int64),
                                                final_x.view(np.int64)))}


def _sweep(plan, tmp, name, **kwargs):
    t0 = time.perf_counter()
    result = run_sweep(plan, os.path.join(tmp, name), log=None, **kwargs)
    return result, time.perf_counter() - t0


def throughput(runs: int, duration: float, workers: int, metrics) -> dict:
    """Run the sweep and the baseline; return times and device-steps per second."""
    import distributed
    import pyarrow.parquet as pq
    plan = from_dict(spec(runs, duration, metrics))
    env = {'NUMBA_NUM_THREADS': str(max(1, (os.cpu_count() or 1) // workers)), **WORKER_ENV}
    with tempfile.TemporaryDirectory() as tmp:
        load_before = os.getloadavg()
        # 1. the default: run_sweep starts (and stops) its own LocalCluster.
        result, sweep_s = _sweep(plan, tmp, 'own', workers=workers)
        # 2. the same sweep on a cluster already running (as with --scheduler): the
        # engine's cost without the cluster's start, which is per sweep, not per run.
        t0 = time.perf_counter()
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                           dashboard_address=':0', env=env)
        start_s = time.perf_counter() - t0
        try:
            _r, running_s = _sweep(plan, tmp, 'running', scheduler=cluster.scheduler_address)
        finally:
            cluster.close()
        table = pq.read_table(os.path.join(tmp, 'own', 'results.parquet'))
        same_tables = table.equals(pq.read_table(os.path.join(tmp, 'running',
                                                              'results.parquet')))
        base = baseline(plan, table)
    device_steps = plan.runs * plan.steps
    built_s = base['build_columns_s'] + base['step_s']
    return {
        'runs': plan.runs, 'steps_per_run': plan.steps, 'workers': workers,
        'metrics': list(plan.metrics), 'status': result.status,
        'load_average_before': [round(x, 2) for x in load_before],
        'sweep_wall_s': sweep_s, 'sweep_on_running_cluster_s': running_s,
        'cluster_start_s': start_s, 'same_tables': same_tables,
        'sweep_device_steps_per_s': device_steps / sweep_s,
        'baseline': base,
        'baseline_list_built_device_steps_per_s':
            device_steps / (base['build_list_s'] + base['step_s']),
        'baseline_columns_built_device_steps_per_s': device_steps / built_s,
        'baseline_stepping_only_device_steps_per_s': device_steps / base['step_s'],
        'ratio_stepping_only': base['step_s'] / sweep_s,
        'ratio_stepping_only_running_cluster': base['step_s'] / running_s,
        'ratio_columns_built': built_s / sweep_s,
        'ratio_list_built': (base['build_list_s'] + base['step_s']) / sweep_s,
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
        return throughput(2000, 0.2, workers, ('final_x', 'final_y'))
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
    args = parser.parse_args()
    out = {'machine': machine()}
    metrics = tuple(args.metrics.split(','))
    if args.memory:
        out['sweep_memory'] = memory(args.memory, args.workers)
    elif args.quick:
        out['sweep_throughput'] = throughput(2000, 0.2, args.workers, metrics)
    else:
        out['sweep_throughput'] = throughput(100000, 1.0, args.workers, metrics)
    out['load_average_after'] = [round(x, 2) for x in os.getloadavg()]
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == '__main__':
    main()
