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
What every solver shares: the kernel signature, the step output, its flags, the end stops.

Every solver's step is one function of plain scalar float code (math, tuples, no
numpy arrays inside), marked with :func:`kernel`::

    step_kernel(c, m, x, y, dx, dy, fx, fy, h) -> (StepOutput, h)

``c`` holds the constants of a parameter set by name (a
:class:`corexy_sim.model.dynamics.Coefficients` from Python, a
:class:`KernelCoefficients` of the same names inside compiled code), ``m`` the
solver's precomputed constants (``prepare(c)``: a tuple of :data:`PREP_SIZE`
floats), the state the collar position [m] and velocity [m/s] at the start of
the step, (fx, fy) = B v [N m] the generalized input held over the step, and
``h`` what the solver carries from one step to the next (a tuple of
:data:`HISTORY_SIZE` floats, :data:`NO_HISTORY` at the start and after a reset:
the article's AB2 history; the others return it unchanged).  The step returns
a :data:`StepOutput` tuple: ``(x, y, dx, dy, step_x, step_y, friction_x,
friction_y, flags)`` where step_x, step_y [m] are the displacement over the
step, friction_x, friction_y [N m] the generalized friction (and end-stop)
force that acted, and ``flags`` the bits below.

The same source runs interpreted (the ROS node, a machine without numba) and
compiled by :mod:`corexy_sim.solvers.compiled` (numba ``njit``, nopython, no
fastmath), which registers every :func:`kernel` function for compiled callers;
this module imports no numba.
"""

from typing import Callable, List, NamedTuple, Tuple, TypeVar, Union

import numpy as np

#: Flag bits of a step's ``flags``: groups stuck at the end of the step ...
STUCK_X = 1
STUCK_Y = 2
STUCK_U = 4
STUCK_W = 8
#: ... and travel limits in contact.
AT_X_MIN = 16
AT_X_MAX = 32
AT_Y_MIN = 64
AT_Y_MAX = 128

StepOutput = Tuple[float, float, float, float, float, float, float, float, int]

#: Length of a solver's precomputed constants ``m`` (zoh's step factors; zeros for
#: the others) and of the history ``h`` carried between steps.
PREP_SIZE = 17
HISTORY_SIZE = 5
#: The history of a device that has not stepped yet (the article restarts with Euler).
NO_HISTORY = (-1.0, 0.0, 0.0, 0.0, 0.0)
#: ``m`` of a solver that precomputes nothing.
NO_PREP = (0.0,) * PREP_SIZE

F = TypeVar('F', bound=Callable)
#: Every function marked :func:`kernel`, in definition order (lowest callee first).
KERNELS: List[Callable] = []


def kernel(function: F) -> F:
    """
    Mark a scalar solver function as a kernel: compiled callers may call it.

    Returns the function itself: interpreted code calls it as it is;
    :mod:`corexy_sim.solvers.compiled` registers it with numba when loaded.
    """
    KERNELS.append(function)
    return function


class KernelCoefficients(NamedTuple):
    """
    The constants of :class:`corexy_sim.model.dynamics.Coefficients`, as a tuple of floats.

    The same names and units, so the solver steps read either; numba takes this
    one (the batch drivers build it from a row of :func:`coefficient_row`).
    """

    time_step: float
    radius: float
    resistance: float
    torque_constant: float
    back_emf: float
    mass_x: float
    mass_y: float
    damping: float
    gain: float
    static: Tuple[float, float, float, float]
    kinetic: Tuple[float, float, float, float]
    torque_bounds: Tuple[float, float]
    supply: float
    x_min: float
    x_max: float
    y_min: float
    y_max: float


#: Floats in a row of :func:`coefficient_row`: the coefficients, then ``m``.
COEF_SIZE = 24
ROW_SIZE = COEF_SIZE + PREP_SIZE
#: Column of each scalar coefficient in a row.
COEF_INDEX = {'time_step': 0, 'radius': 1, 'resistance': 2, 'torque_constant': 3,
              'back_emf': 4, 'mass_x': 5, 'mass_y': 6, 'damping': 7, 'gain': 8, 'supply': 19,
              'x_min': 20, 'x_max': 21, 'y_min': 22, 'y_max': 23}


def coefficient_row(c, m: Tuple[float, ...]) -> Tuple[float, ...]:
    """
    Flatten coefficients ``c`` and a solver's ``m`` into :data:`ROW_SIZE` floats.

    :param c: a :class:`corexy_sim.model.dynamics.Coefficients`
    :param m: the solver's ``prepare(c)``
    """
    return ((c.time_step, c.radius, c.resistance, c.torque_constant, c.back_emf, c.mass_x,
             c.mass_y, c.damping, c.gain) + tuple(c.static) + tuple(c.kinetic)
            + tuple(c.torque_bounds) + (c.supply, c.x_min, c.x_max, c.y_min, c.y_max)
            + tuple(m))


@kernel
def row_coefficients(row) -> Tuple[KernelCoefficients, Tuple[float, ...]]:
    """Return (c, m) from a row of :func:`coefficient_row` (a sequence of floats)."""
    c = KernelCoefficients(row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7],
                           row[8], (row[9], row[10], row[11], row[12]),
                           (row[13], row[14], row[15], row[16]), (row[17], row[18]), row[19],
                           row[20], row[21], row[22], row[23])
    m = (row[24], row[25], row[26], row[27], row[28], row[29], row[30], row[31], row[32],
         row[33], row[34], row[35], row[36], row[37], row[38], row[39], row[40])
    return c, m


def group_flags(dx: Union[float, np.ndarray], dy: Union[float, np.ndarray]
                ) -> Union[int, np.ndarray]:
    """
    Return the STUCK_* bits of the groups whose rate d . (dx, dy) is exactly zero.

    :param dx: collar x velocity [m/s], a float or an array of shape (N,) (likewise dy)
    :returns: an int, or an int array of shape (N,)
    """
    return ((dx == 0.0) * STUCK_X | (dy == 0.0) * STUCK_Y
            | (dx + dy == 0.0) * STUCK_U | (dx - dy == 0.0) * STUCK_W)


@kernel
def apply_travel_limits(c, x: float, y: float, dx: float, dy: float,
                        sx: float, sy: float) -> Tuple[float, float, float, float,
                                                       float, float, int]:
    """
    Move by (sx, sy) [m] and stop inelastically at the travel limits.

    A limit crossed during the step puts the collar on it with zero velocity
    into the wall; velocity away from the wall is kept.

    :returns: (x, y, dx, dy, sx, sy, limit flags)
    """
    flags = 0
    nx = x + sx
    if nx <= c.x_min:
        sx, flags = c.x_min - x, AT_X_MIN
        if dx < 0.0:
            dx = 0.0
        nx = c.x_min
    elif nx >= c.x_max:
        sx, flags = c.x_max - x, AT_X_MAX
        if dx > 0.0:
            dx = 0.0
        nx = c.x_max
    ny = y + sy
    if ny <= c.y_min:
        sy, flags = c.y_min - y, flags | AT_Y_MIN
        if dy < 0.0:
            dy = 0.0
        ny = c.y_min
    elif ny >= c.y_max:
        sy, flags = c.y_max - y, flags | AT_Y_MAX
        if dy > 0.0:
            dy = 0.0
        ny = c.y_max
    return nx, ny, dx, dy, sx, sy, flags


__all__ = ['apply_travel_limits', 'AT_X_MAX', 'AT_X_MIN', 'AT_Y_MAX', 'AT_Y_MIN',
           'COEF_INDEX', 'COEF_SIZE', 'coefficient_row', 'group_flags', 'HISTORY_SIZE',
           'kernel', 'KERNELS', 'KernelCoefficients', 'NO_HISTORY', 'NO_PREP', 'PREP_SIZE',
           'ROW_SIZE', 'row_coefficients', 'StepOutput', 'STUCK_U', 'STUCK_W', 'STUCK_X',
           'STUCK_Y']
