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
Loading the compiled kernels keeps numba's optional imports (scipy, cffi) out.

Each case is a fresh child process: the kernels of every solver loaded and run on a
hostile input (levels beyond the supply, exact zeros, holds and reversals); the child
without scipy compares every row bit for bit with the same steps taken one ``step()``
at a time (interpreted), and each child hashes the run's bytes for the parent to
compare across the two processes.
"""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

_CHILD = """
import dataclasses, hashlib, json, sys
import numpy as np
if sys.argv[1] == 'scipy-first':
    import scipy.linalg
from corexy_sim import CoreXYDevice, CoreXYParams
from corexy_sim.solvers import load_compiled
compiled = load_compiled()
assert compiled is not None, 'numba did not load'
import numba.np.arraymath
rng = np.random.default_rng(11)
levels = np.repeat(rng.uniform(-5.0, 5.0, size=(30, 2)), 50, axis=0)
levels[rng.integers(0, len(levels), 30)] = 0.0
p = CoreXYParams(belt_tension_1=1.3, belt_tension_2=0.4, friction_arm=0.6, x_min=-0.05,
                 y_max=0.08, supply_voltage=3.5)
digest = hashlib.sha256()
for solver in ('zoh', 'exact', 'article'):
    traj = CoreXYDevice(p, solver=solver).run(levels)
    looped = CoreXYDevice(p, solver=solver)
    names = [f.name for f in dataclasses.fields(looped.snapshot())]
    for k, (v1, v2) in enumerate(levels.tolist() if sys.argv[1] == 'alone' else ()):
        looped.step(v1, v2)
        state = looped.snapshot()
        for name in names:
            got, value = getattr(traj, name)[k].item(), getattr(state, name)
            assert got == value or (got != got and value != value), (solver, k, name)
    for name, column in traj.columns().items():
        digest.update(name.encode() + np.ascontiguousarray(column).tobytes())
before = sorted(m for m in sys.modules if m.split('.')[0] in ('scipy', 'cffi', 'coverage'))
import scipy.linalg
solved = scipy.linalg.solve(np.eye(2), np.ones(2)).tolist()
print(json.dumps({'digest': digest.hexdigest(), 'imported': before,
                  'have_blas': numba.np.arraymath._HAVE_BLAS, 'solved': solved}))
"""


def _child(mode: str) -> dict:
    env = dict(os.environ, PYTHONPATH=ROOT)
    env.pop('COREXY_SIM_JIT', None)
    out = subprocess.run([sys.executable, '-c', _CHILD, mode], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope='module')
def children():
    pytest.importorskip('numba', reason='the compiled kernels need numba')
    pytest.importorskip('scipy.linalg', reason='the case is scipy installed but not imported')
    return {mode: _child(mode) for mode in ('alone', 'scipy-first')}


def test_loading_the_kernels_imports_no_scipy_nor_cffi(children):
    alone = children['alone']
    assert not [m for m in alone['imported'] if m.split('.')[0] in ('scipy', 'cffi')], alone
    if 'COVERAGE_PROCESS_START' not in os.environ:
        # (Under coverage the child imports it first, and it is left alone.)
        assert not [m for m in alone['imported'] if m.startswith('coverage')], alone
    # numba recorded no BLAS (the cost of the block); scipy imports fine afterwards.
    assert alone['have_blas'] is False
    assert alone['solved'] == [1.0, 1.0]


def test_a_process_that_imported_scipy_first_keeps_numbas_blas(children):
    first = children['scipy-first']
    assert 'scipy.linalg' in first['imported']
    assert first['have_blas'] is True


def test_the_runs_are_the_same_bits_with_and_without_scipy(children):
    # Each child checked its runs against step() bit for bit; across processes the
    # bytes of every column agree too.
    assert children['alone']['digest'] == children['scipy-first']['digest']
