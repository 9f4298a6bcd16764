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
The package's architecture, checked: rooms in a one-way order, no cycle, numpy-only core.

The order, lowest first (README, Development)::

    errors -> model -> solvers -> device -> batch -> ros -> offline -> identify -> sweep -> cli

A module imports only from its own room or lower ones; ``corexy_sim/__init__.py``
(the public API) gathers from below.
"""

import ast
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'corexy_sim'
ROOMS = ('errors', 'model', 'solvers', 'device', 'batch', 'ros', 'offline', 'identify', 'sweep',
         'cli')
#: The rooms a user gets with ``pip install corexy_sim`` alone (numpy and the stdlib).
CORE_ROOMS = ('errors', 'model', 'solvers', 'device', 'batch')
#: The one core module that imports numba (loaded lazily, by load_compiled()).
NUMBA_MODULE = 'corexy_sim.solvers.compiled'


def _module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(ROOT).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path: pathlib.Path):
    """Every module an import statement in the file names (at any depth)."""
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module
            # 'from corexy_sim.offline import signals' names a module too.
            yield from (f'{node.module}.{alias.name}' for alias in node.names)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob('*.py'))}


def _room(module: str) -> str:
    return module.split('.')[1] if '.' in module else ''


def _graph():
    graph = {}
    for name, path in MODULES.items():
        graph[name] = {m for m in _imports(path) if m in MODULES and m != name}
    return graph


def test_no_import_cycle():
    graph = _graph()
    done, stack = set(), []

    def visit(node):
        if node in stack:
            pytest.fail('import cycle: ' + ' -> '.join(stack[stack.index(node):] + [node]))
        if node in done:
            return
        stack.append(node)
        for nxt in sorted(graph[node]):
            # A package imports its own modules when they are first touched: skip the
            # package -> member edge, which is not a cycle of modules.
            if not nxt.startswith(node + '.'):
                visit(nxt)
        stack.pop()
        done.add(node)

    for node in sorted(graph):
        visit(node)


def test_rooms_import_only_downwards():
    graph = _graph()
    wrong = []
    for name, deps in graph.items():
        if name == 'corexy_sim':
            continue
        rank = ROOMS.index(_room(name))
        for dep in deps:
            if dep != 'corexy_sim' and ROOMS.index(_room(dep)) > rank:
                wrong.append(f'{name} imports {dep}')
    assert not wrong, wrong


def test_core_rooms_need_only_numpy_and_the_standard_library():
    allowed = set(sys.stdlib_module_names) | {'numpy', 'corexy_sim'}
    wrong = [f'{name} imports {m}' for name, path in MODULES.items()
             if _room(name) in CORE_ROOMS or name == 'corexy_sim'
             for m in _imports(path) if m.split('.')[0] not in allowed
             and not (name == NUMBA_MODULE and m.split('.')[0] == 'numba')]
    assert not wrong, wrong


def test_only_the_compiled_module_imports_numba_and_nothing_imports_it():
    users = sorted(name for name, path in MODULES.items()
                   if any(m.split('.')[0] == 'numba' for m in _imports(path)))
    assert users == [NUMBA_MODULE], users
    # Reached only through load_compiled() (importlib), never by an import statement.
    importers = sorted(name for name, path in MODULES.items() if NUMBA_MODULE in _imports(path))
    assert importers == [], importers


def test_only_the_nodes_import_rclpy():
    # The two executables (sim_node, p_controller) and the spin_node they share (ros.spin);
    # their logic lives in rclpy-free modules.
    users = sorted(name for name, path in MODULES.items()
                   if any(m.split('.')[0] == 'rclpy' for m in _imports(path)))
    assert users == ['corexy_sim.ros.node', 'corexy_sim.ros.p_controller',
                     'corexy_sim.ros.spin'], users


_BLOCKED = """
import importlib.abc, sys, warnings
BLOCKED = {'rclpy', 'yaml', 'matplotlib', 'rosbags', 'numba'}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in BLOCKED:
            raise ImportError(f'{name} is blocked by the test')
sys.meta_path.insert(0, Block())
import corexy_sim
from corexy_sim import BatchDevices, CoreXYDevice, CoreXYParams, DeviceState, InputError
import corexy_sim.model, corexy_sim.model.dead_zone, corexy_sim.model.measurement
from corexy_sim.solvers import SOLVERS
from corexy_sim.offline import analysis, experiments, runner, signals
dev = CoreXYDevice(CoreXYParams())
for _ in range(10):
    dev.step(3.0, 1.0)
assert isinstance(dev.snapshot(), DeviceState)
import numpy as np
for name in SOLVERS:
    # Without numba the device's run and the batch run the same kernels interpreted,
    # the batch with a warning; the same bits as the device's steps.
    dev = CoreXYDevice(solver=name)
    traj = CoreXYDevice(solver=name).run([[3.0, 1.0], [2.0, -1.0]])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        batch = BatchDevices(n=2, solver=name)
        batch.run(np.array([[[3.0, 1.0], [0.0, 0.0]], [[2.0, -1.0], [0.0, 0.0]]]))
    assert any('numba' in str(w.message) for w in caught) or name != 'zoh', caught
    for v1, v2 in ([3.0, 1.0], [2.0, -1.0]):
        dev.step(v1, v2)
    assert dev.snapshot() == traj.state(1), (name, dev.snapshot(), traj.state(1))
    assert (batch.x[0], batch.dx[0], batch.y[0]) == (dev.x, dev.dx, dev.y)
m = analysis.acceleration_map(CoreXYParams(), n=5)
assert m['ax'].shape == (5, 5)
assert not any(name.split('.')[0] in BLOCKED for name in sys.modules)
print('ok')
"""


def test_core_imports_with_the_optional_libraries_blocked():
    out = subprocess.run([sys.executable, '-c', _BLOCKED], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'


_NODE_IMPORTS = """
import sys
from corexy_sim import CoreXYDevice
import corexy_sim.ros
dev = CoreXYDevice()
for _ in range(10):
    dev.step(3.0, 1.0)
heavy = sorted(n for n in sys.modules
               if n.split('.')[0] in ('numba', 'scipy', 'dask', 'pyarrow', 'matplotlib',
                                      'llvmlite'))
assert not heavy, heavy
assert 'corexy_sim.solvers.compiled' not in sys.modules
print('ok')
"""


def test_the_nodes_dependencies_never_import_numba():
    # Every module of the ROS room but the three that import rclpy, and the device
    # stepping as the node does it: no numba (nor the other offline libraries).
    mods = sorted(name for name in MODULES if name.startswith('corexy_sim.ros.')
                  and name not in ('corexy_sim.ros.node', 'corexy_sim.ros.p_controller',
                                   'corexy_sim.ros.spin'))
    code = _NODE_IMPORTS.replace('import corexy_sim.ros\n',
                                 ''.join(f'import {m}\n' for m in mods))
    out = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'
