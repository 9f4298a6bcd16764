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
What every solver shares: the step output, its flag bits and the travel limits.

A scalar step takes a :class:`corexy_sim.model.dynamics.Coefficients`, the state
at the start of the step and the generalized input (v_x, v_y) = B v [N m], and
returns a :data:`StepOutput` tuple of plain floats:
``(x, y, dx, dy, step_x, step_y, friction_x, friction_y, flags)`` where
step_x, step_y [m] are the displacement over the step, friction_x, friction_y
[N m] the generalized friction (and end-stop) force that acted, and ``flags``
the bits below.  A batch step does the same on arrays of shape (N,) with a
:class:`corexy_sim.model.dynamics.BatchCoefficients`.
"""

from typing import Tuple, TYPE_CHECKING, Union

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from corexy_sim.model.dynamics import BatchCoefficients, Coefficients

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


def group_flags(dx: Union[float, np.ndarray], dy: Union[float, np.ndarray]
                ) -> Union[int, np.ndarray]:
    """
    Return the STUCK_* bits of the groups whose rate d . (dx, dy) is exactly zero.

    :param dx: collar x velocity [m/s], a float or an array of shape (N,) (likewise dy)
    :returns: an int, or an int array of shape (N,)
    """
    return ((dx == 0.0) * STUCK_X | (dy == 0.0) * STUCK_Y
            | (dx + dy == 0.0) * STUCK_U | (dx - dy == 0.0) * STUCK_W)


def apply_travel_limits(c: 'Coefficients', x: float, y: float, dx: float, dy: float,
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


def apply_travel_limits_batch(c: 'BatchCoefficients', x: np.ndarray, y: np.ndarray,
                              dx: np.ndarray, dy: np.ndarray, sx: np.ndarray,
                              sy: np.ndarray) -> Tuple[np.ndarray, ...]:
    """
    Vectorized :func:`apply_travel_limits`; every array shape (N,).

    :returns: (x, y, dx, dy, sx, sy, limit flags), each shape (N,)
    """
    nx, ny = x + sx, y + sy
    lo_x, hi_x = nx <= c.x_min, nx >= c.x_max
    hi_x &= ~lo_x
    lo_y, hi_y = ny <= c.y_min, ny >= c.y_max
    hi_y &= ~lo_y
    sx = np.where(lo_x, c.x_min - x, np.where(hi_x, c.x_max - x, sx))
    sy = np.where(lo_y, c.y_min - y, np.where(hi_y, c.y_max - y, sy))
    dx = np.where((lo_x & (dx < 0.0)) | (hi_x & (dx > 0.0)), 0.0, dx)
    dy = np.where((lo_y & (dy < 0.0)) | (hi_y & (dy > 0.0)), 0.0, dy)
    nx = np.where(lo_x, c.x_min, np.where(hi_x, c.x_max, nx))
    ny = np.where(lo_y, c.y_min, np.where(hi_y, c.y_max, ny))
    flags = lo_x * AT_X_MIN | hi_x * AT_X_MAX | lo_y * AT_Y_MIN | hi_y * AT_Y_MAX
    return nx, ny, dx, dy, sx, sy, flags


def soft_threshold_batch(value: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    """Shrink ``value`` towards zero by ``threshold`` (elementwise, the batch soft threshold)."""
    return np.where(value > threshold, value - threshold,
                    np.where(value < -threshold, value + threshold, 0.0))
