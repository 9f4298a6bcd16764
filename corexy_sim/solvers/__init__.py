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
The solvers, one registry: name -> :class:`Solver` (a scalar and a batch step).

Every solver is one module with two functions of one signature::

    step(c, x, y, dx, dy, fx, fy, memory) -> (StepOutput, memory)
    batch_step(c, x, y, dx, dy, fx, fy, memory) -> (outputs, memory)

``c`` is a :class:`~corexy_sim.model.dynamics.Coefficients` (batch:
:class:`~corexy_sim.model.dynamics.BatchCoefficients`), the state is the collar
position [m] and velocity [m/s] at the start of the step, (fx, fy) = B v [N m]
the generalized input held over the step, and ``memory`` whatever the solver
carries from one step to the next (None at the start and after a reset; the
article's AB2 keeps its history there).  :mod:`corexy_sim.solvers.common`
defines the output tuple and its flag bits.  Adding a solver is one module and
one line below.
"""

from typing import Any, Callable, Dict, NamedTuple, Optional

from corexy_sim.errors import InputError
from corexy_sim.solvers import article, exact
from corexy_sim.solvers.common import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, group_flags,
                                       StepOutput, STUCK_U, STUCK_W, STUCK_X, STUCK_Y)


class Solver(NamedTuple):
    """
    A solver: its scalar step, its batch step, what it is for and its parameter check.

    ``check(params)``, if given, raises :class:`corexy_sim.errors.ParameterError` for a
    parameter set the solver cannot run (e.g. a time step beyond its stability limit);
    :class:`corexy_sim.device.CoreXYDevice` and :class:`corexy_sim.batch.BatchDevices`
    call it whenever the parameters or the solver change.
    """

    name: str
    step: Callable[..., Any]
    batch_step: Callable[..., Any]
    summary: str
    check: Optional[Callable[[Any], None]] = None


#: Every solver by name; the first is the default.
SOLVERS: Dict[str, Solver] = {s.name: s for s in (
    Solver('exact', exact.step, exact.batch_step,
           'velocity-level time stepping (Moreau, maximal dissipation); sticks exactly',
           exact.check),
    Solver('article', article.step, article.batch_step,
           "the article's two-step Adams-Bashforth with its Section 3 mode logic", article.check),
)}

#: The solver used when none is named.
DEFAULT_SOLVER = 'exact'


def get_solver(name: str) -> Solver:
    """
    Return the registered solver called ``name``.

    :raises InputError: (a ValueError) naming the known solvers, if there is none of that name
    """
    try:
        return SOLVERS[name]
    except (KeyError, TypeError):
        raise InputError('solver', name, f'must be one of {tuple(SOLVERS)}') from None


__all__ = ['AT_X_MAX', 'AT_X_MIN', 'AT_Y_MAX', 'AT_Y_MIN', 'DEFAULT_SOLVER', 'get_solver',
           'group_flags', 'Solver', 'SOLVERS', 'StepOutput', 'STUCK_U', 'STUCK_W', 'STUCK_X',
           'STUCK_Y']
