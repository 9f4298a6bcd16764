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
The two solvers: ``exact`` (velocity-level, sticks exactly) and ``article`` (AB2, Eqs. 40-56).

Both step functions take a :class:`corexy_sim.dynamics.Coefficients`, the state
at the start of the step and the generalized input (v_x, v_y) = B v [N m], and
return a :data:`StepOutput` tuple of plain floats:
``(x, y, dx, dy, step_x, step_y, friction_x, friction_y, flags)`` where
step_x, step_y [m] are the displacement over the step, friction_x, friction_y
[N m] the generalized friction (and end-stop) force that acted, and ``flags``
the bits below.
"""

from typing import Tuple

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

SOLVERS = ('exact', 'article')


def group_flags(dx: float, dy: float) -> int:
    """Return the STUCK_* bits of the groups whose rate d . (dx, dy) is exactly zero."""
    return ((dx == 0.0) * STUCK_X | (dy == 0.0) * STUCK_Y
            | (dx + dy == 0.0) * STUCK_U | (dx - dy == 0.0) * STUCK_W)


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
