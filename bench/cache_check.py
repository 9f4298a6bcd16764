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
The numba cache in a read-only install, and after a solver's source changes.

1. Read-only: a copy of the package in a folder mounted read-only (a private
   mount namespace, ``unshare -m``; root ignores file modes), ``NUMBA_CACHE_DIR``
   unset and ``XDG_CACHE_HOME`` pointing at an empty folder: the first process
   compiles and writes numba's user-wide cache there, a second one loads it.
2. Not stale: a writable copy; a process compiles and caches in-tree, then one
   line is appended to ``solvers/exact.py`` (not the file holding the driver, the
   one numba alone would not look at) and the next process must compile again
   rather than load the old code; a third, with no change, loads the new cache.

Each step runs ``CoreXYDevice(solver='exact').run(...)`` in a fresh process and
reports the driver's cache hits and misses.  Needs root and ``unshare`` for step 1
(skipped otherwise).  Minutes on a loaded machine: not part of ``--quick``.
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

from bench_util import standalone_main

ROOT = pathlib.Path(__file__).resolve().parents[1]
_CHILD = r"""
import json
import numpy as np
from corexy_sim import CoreXYDevice
from corexy_sim.solvers import load_compiled
import corexy_sim
dev = CoreXYDevice(solver='exact')
dev.run(np.tile([3.0, 1.0], (10, 1)))
d = load_compiled().SERIAL[1]
print(json.dumps({'hits': sum(d.stats.cache_hits.values()),
                  'misses': sum(d.stats.cache_misses.values()),
                  'package': corexy_sim.__file__}))
"""


def _env(pythonpath: str, cache_home: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != 'NUMBA_CACHE_DIR'}
    env.update(PYTHONPATH=pythonpath, XDG_CACHE_HOME=cache_home)
    return env


def _child(env: dict, prefix=()) -> dict:
    cmd = list(prefix) + [sys.executable, '-c', _CHILD]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
    if out.returncode != 0:
        return {'error': out.stderr[-2000:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def _copy(dest: pathlib.Path) -> None:
    shutil.copytree(ROOT / 'corexy_sim', dest / 'corexy_sim',
                    ignore=shutil.ignore_patterns('__pycache__'))


def read_only() -> dict:
    """Step 1: compile and load through the user-wide cache of a read-only install."""
    if os.geteuid() != 0 or shutil.which('unshare') is None:
        return {'skipped': 'needs root and unshare for a read-only mount'}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        src, mnt, cache = tmp / 'src', tmp / 'ro', tmp / 'cache'
        for d in (src, mnt, cache):
            d.mkdir()
        _copy(src)
        # The mount lives in the child's private namespace only, and ends with it.
        prefix = ['unshare', '-m', 'sh', '-c',
                  f'mount --bind {src} {mnt} && mount -o remount,ro,bind {mnt} && '
                  f'! touch {mnt}/probe 2>/dev/null && exec "$0" "$@"']
        env = _env(str(mnt), str(cache))
        first, second = _child(env, prefix), _child(env, prefix)
        cached = sorted(str(p.relative_to(cache)) for p in cache.rglob('*.nbi'))
        in_tree = sorted(str(p.relative_to(src)) for p in src.rglob('*.nbi'))
    return {'first': first, 'second': second, 'user_wide_index_files': cached,
            'in_tree_index_files': in_tree,
            'ok': (first.get('misses', 0) >= 1 and second.get('hits', 0) >= 1
                   and second.get('misses', 1) == 0 and bool(cached) and not in_tree)}


def not_stale() -> dict:
    """Step 2: an edited kernel source recompiles instead of loading the old cache."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        _copy(tmp)
        env = _env(str(tmp), str(tmp / 'cache'))
        first = _child(env)
        with open(tmp / 'corexy_sim' / 'solvers' / 'exact.py', 'a') as f:
            f.write('# an edit: the compiled drivers must not load the old code\n')
        edited = _child(env)
        again = _child(env)
    return {'first': first, 'after_edit': edited, 'again': again,
            'ok': (edited.get('misses', 0) >= 1 and edited.get('hits', 1) == 0
                   and again.get('hits', 0) >= 1)}


def run(quick: bool = False) -> dict:
    """Run both checks (skipped in quick mode)."""
    if quick:
        return {'skipped': 'full mode only (compiles three times)'}
    return {'read_only': read_only(), 'not_stale': not_stale(), 'load_average': os.getloadavg()}


def main() -> None:
    """Run the checks and print the results as JSON."""
    standalone_main(__doc__, 'cache_check', run)


if __name__ == '__main__':
    main()
