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
Compile and cache-load time of the numba kernels, per solver, each in a fresh process.

For each solver: a process with an empty ``NUMBA_CACHE_DIR`` makes the first
``CoreXYDevice.run`` call (numba compiles that solver's serial driver and writes
the cache), then the first call of a two-device ``BatchDevices.run`` (the parallel
driver, which reuses the serial one); a second process makes the same calls and
loads the cache.  Reported: the wall and CPU time of each first call [s] (CPU
time is what a loaded machine does not inflate), the import of corexy_sim and
numba apart, and of the whole process.  No baseline: these are absolute figures (the load
average is given next to them).
"""

import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

from bench_util import standalone_main

_CHILD = r"""
import json, sys, time
t0, c0 = time.perf_counter(), time.process_time()
import numpy as np
from corexy_sim import BatchDevices, CoreXYDevice
from corexy_sim.solvers import load_compiled
compiled = load_compiled()
t1, c1 = time.perf_counter(), time.process_time()
dev = CoreXYDevice(solver=sys.argv[1])
dev.run(np.tile([3.0, 1.0], (10, 1)))
t2, c2 = time.perf_counter(), time.process_time()
BatchDevices(n=2, solver=sys.argv[1]).run(np.tile([3.0, 1.0], (10, 2, 1)))
t3, c3 = time.perf_counter(), time.process_time()
index = dev._solver_def.index
serial, parallel = compiled.SERIAL[index], compiled.DRIVERS[index]
print(json.dumps({'import_s': t1 - t0, 'first_call_s': t2 - t1, 'first_call_cpu_s': c2 - c1,
                  'first_batch_call_s': t3 - t2, 'first_batch_call_cpu_s': c3 - c2,
                  'import_cpu_s': c1 - c0,
                  'cache_hits': sum(serial.stats.cache_hits.values())
                  + sum(parallel.stats.cache_hits.values()),
                  'cache_misses': sum(serial.stats.cache_misses.values())
                  + sum(parallel.stats.cache_misses.values())}))
"""


def _child(solver: str, cache_dir: str) -> dict:
    root = str(pathlib.Path(__file__).resolve().parents[1])
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir,
               PYTHONPATH=os.pathsep.join([root] + [p for p in (os.environ.get('PYTHONPATH'),)
                                                    if p]))
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, '-c', _CHILD, solver], env=env, capture_output=True,
                         text=True, check=True, timeout=1800)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res['process_s'] = time.perf_counter() - t0
    return res


def run(quick: bool = False) -> dict:
    """
    Measure compile and cache load per solver (minutes under load: not in quick mode).

    :param quick: skip (returns ``{'skipped': ...}``)
    """
    if quick:
        return {'skipped': 'compile time is measured by the full run only (minutes)'}
    out = {}
    for solver in ('zoh', 'exact', 'article'):
        with tempfile.TemporaryDirectory() as cache:
            compile_run = _child(solver, cache)
            load_run = _child(solver, cache)
        out[solver] = {'compile': compile_run, 'cache_load': load_run,
                       'load_average': os.getloadavg()}
    return {'solvers': out}


def main() -> None:
    """Run the benchmark and print its results as JSON."""
    standalone_main(__doc__, 'compile_time', run)


if __name__ == '__main__':
    main()
