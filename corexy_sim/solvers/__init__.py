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
The solvers, one registry: name -> :class:`Solver` (its kernel and a Python step).

Every solver is one module whose step is written once, as plain scalar float code
(:mod:`corexy_sim.solvers.common` gives the kernel signature)::

    prepare(c) -> m                     # constants precomputed per parameter set
    step_kernel(c, m, x, y, dx, dy, fx, fy, h) -> (StepOutput, h)
    step(c, x, y, dx, dy, fx, fy, memory) -> (StepOutput, memory)   # a convenience

``c`` is a :class:`~corexy_sim.model.dynamics.Coefficients`, the state is the
collar position [m] and velocity [m/s] at the start of the step, (fx, fy) = B v
[N m] the generalized input held over the step, and ``h`` what the solver
carries from one step to the next (the article's AB2 history).
:class:`corexy_sim.device.CoreXYDevice` calls the kernel interpreted, step by
step; its ``run`` and :class:`corexy_sim.batch.BatchDevices` call it compiled
(:mod:`corexy_sim.solvers.compiled`, numba, loaded only then).  Adding a solver
is one module, one line below and one driver in ``compiled``.
"""

import importlib
import os
import types
from typing import Any, Callable, Dict, NamedTuple, Optional

from corexy_sim.errors import InputError
from corexy_sim.solvers import article, exact, zoh
from corexy_sim.solvers.common import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, group_flags,
                                       NO_HISTORY, StepOutput, STUCK_U, STUCK_W, STUCK_X,
                                       STUCK_Y)


class Solver(NamedTuple):
    """
    A solver: its kernel, its Python step, what it is for and its parameter check.

    ``check(params)``, if given, raises :class:`corexy_sim.errors.ParameterError` for a
    parameter set the solver cannot run (e.g. a time step beyond its stability limit);
    :class:`corexy_sim.device.CoreXYDevice` and :class:`corexy_sim.batch.BatchDevices`
    call it whenever the parameters or the solver change.  ``index`` numbers the
    solver for the compiled drivers.
    """

    name: str
    index: int
    kernel: Callable[..., Any]
    prepare: Callable[[Any], tuple]
    step: Callable[..., Any]
    summary: str
    check: Optional[Callable[[Any], None]] = None


#: Every solver by name; the first is the default.
SOLVERS: Dict[str, Solver] = {s.name: s for s in (
    Solver('zoh', 0, zoh.step_kernel, zoh.prepare, zoh.step,
           'every zero-order-hold step in closed form: exact'),
    Solver('exact', 1, exact.step_kernel, exact.prepare, exact.step,
           'velocity-level time stepping (Moreau, maximal dissipation); sticks exactly',
           exact.check),
    Solver('article', 2, article.step_kernel, article.prepare, article.step,
           "the article's two-step Adams-Bashforth with its Section 3 mode logic", article.check),
)}

#: The solver used when none is named.
DEFAULT_SOLVER = 'zoh'


def get_solver(name: str) -> Solver:
    """
    Return the registered solver called ``name``.

    :raises InputError: (a ValueError) naming the known solvers, if there is none of that name
    """
    try:
        return SOLVERS[name]
    except (KeyError, TypeError):
        raise InputError('solver', name, f'must be one of {tuple(SOLVERS)}') from None


_COMPILED: list = []


def load_compiled() -> Optional[types.ModuleType]:
    """
    Return :mod:`corexy_sim.solvers.compiled` (numba's drivers), loading it on first call.

    None if numba cannot be imported or the environment sets ``COREXY_SIM_JIT=0``;
    the callers then run the same kernels interpreted.
    """
    if not _COMPILED:
        module = None
        if os.environ.get('COREXY_SIM_JIT', '1') != '0':
            try:
                module = importlib.import_module('corexy_sim.solvers.compiled')
            except ImportError:
                module = None
        _COMPILED.append(module)
    return _COMPILED[0]


__all__ = ['AT_X_MAX', 'AT_X_MIN', 'AT_Y_MAX', 'AT_Y_MIN', 'DEFAULT_SOLVER', 'get_solver',
           'group_flags', 'load_compiled', 'NO_HISTORY', 'Solver', 'SOLVERS', 'StepOutput',
           'STUCK_U', 'STUCK_W', 'STUCK_X', 'STUCK_Y']
