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
The article's solver: two-step Adams-Bashforth (Eqs. 40-45) with Section 3's modes.

Per step: moving elements give kinetic friction against their rate (Eq. 46);
resting ones give static friction against their would-be motion (Eq. 47), the
sign of d . M^-1 (C dq + B v + kinetic forces) (Eqs. 48-49, extended to the u
and w groups as MODEL.md says); an axis at rest stays stuck while
|v_i| <= |b_s,i| (Eqs. 50-53) and otherwise accelerates by Eq. 54.

Discrete velocities rarely land on zero, so an axis velocity that changes sign
or reaches zero within a step is set to zero, and the stick test decides the
next step.  AB2's history is invalid across a mode change: it restarts with one
explicit Euler step whenever the set of stuck axes changes or a velocity is
clamped.  The per-axis clamp never makes dx + dy or dx - dy exactly zero, so in
diagonal motion the u and w elements chatter: that is the article's method.
"""

from typing import Optional, Tuple

from corexy_sim.solvers import (apply_travel_limits, StepOutput, STUCK_U, STUCK_W, STUCK_X,
                                STUCK_Y)

#: AB2 history carried between steps: (dx, dy, ax, ay, stuck-axes mode) of the
#: previous step, or None to restart with an Euler step.
History = Optional[Tuple[float, float, float, float, int]]


def _sign(value: float) -> int:
    return (value > 0.0) - (value < 0.0)


def accelerations(c, dx: float, dy: float, fx: float, fy: float
                  ) -> Tuple[float, float, float, float, int]:
    """
    Evaluate Eq. 43 with the mode logic of Section 3 at one state.

    :param c: :class:`corexy_sim.dynamics.Coefficients`
    :param dx: collar x velocity [m/s] (likewise dy)
    :param fx: generalized input v_x [N m] (likewise fy)
    :returns: (ax, ay, b_x, b_y, mode): accelerations [m/s^2], the friction
        vector b [N m] that acted, and mode bits (1: x stuck, 2: y stuck)
    """
    cs, ck = c.static, c.kinetic
    rates = (dx, dy, dx + dy, dx - dy)
    # Forces of everything that moves: back-EMF, input and kinetic friction.
    base_x = c.damping * dx + fx
    base_y = c.damping * dy + fy
    kx = ky = 0.0
    resting = False
    for i, (a, b) in enumerate(((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0))):
        rate = rates[i]
        if rate != 0.0:
            s = ck[i] * _sign(rate)
            kx -= s * a
            ky -= s * b
        else:
            resting = True
    bx, by = kx, ky
    if resting:
        trial_x = (base_x + kx) / c.mass_x
        trial_y = (base_y + ky) / c.mass_y
        for i, (a, b) in enumerate(((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0))):
            if rates[i] == 0.0:
                s = cs[i] * _sign(a * trial_x + b * trial_y)
                bx -= s * a
                by -= s * b
    mode = 0
    ax = (base_x + bx) / c.mass_x
    ay = (base_y + by) / c.mass_y
    # Eqs. 52-53: an axis at rest holds while the input does not beat b_s on it.
    if dx == 0.0 and abs(fx) <= abs(bx - kx):
        ax, mode = 0.0, 1
    if dy == 0.0 and abs(fy) <= abs(by - ky):
        ay, mode = 0.0, mode | 2
    return ax, ay, bx, by, mode


def step(c, x: float, y: float, dx: float, dy: float, fx: float, fy: float,
         history: History) -> Tuple[StepOutput, History]:
    """
    Advance one step of length ``c.time_step`` with the article's AB2 scheme.

    :param c: :class:`corexy_sim.dynamics.Coefficients`
    :param x: collar x at the start of the step [m] (likewise y)
    :param dx: collar x velocity [m/s] (likewise dy)
    :param fx: generalized input v_x = (B v)_1 [N m] (likewise fy)
    :param history: the previous step's :data:`History`, or None
    :returns: (:data:`corexy_sim.solvers.StepOutput`, the next history)
    """
    tau = c.time_step
    ax, ay, bx, by, mode = accelerations(c, dx, dy, fx, fy)
    if history is None or history[4] != mode:
        sx, sy = tau * dx, tau * dy
        ndx, ndy = dx + tau * ax, dy + tau * ay
    else:
        pdx, pdy, pax, pay, _ = history
        sx = 1.5 * tau * dx - 0.5 * tau * pdx
        sy = 1.5 * tau * dy - 0.5 * tau * pdy
        ndx = dx + 1.5 * tau * ax - 0.5 * tau * pax
        ndy = dy + 1.5 * tau * ay - 0.5 * tau * pay
    if mode & 1:
        sx, ndx = 0.0, 0.0
    if mode & 2:
        sy, ndy = 0.0, 0.0
    clamped = False
    if dx != 0.0 and ndx * dx <= 0.0:
        ndx, clamped = 0.0, True
    if dy != 0.0 and ndy * dy <= 0.0:
        ndy, clamped = 0.0, True
    nx, ny = x + sx, y + sy
    if nx <= c.x_min or nx >= c.x_max or ny <= c.y_min or ny >= c.y_max:
        nx, ny, ndx, ndy, sx, sy, limits = apply_travel_limits(c, x, y, ndx, ndy, sx, sy)
        clamped = True
    else:
        limits = 0
    # The same expressions as group_flags, inline (the hot path).
    flags = ((ndx == 0.0) * STUCK_X | (ndy == 0.0) * STUCK_Y
             | (ndx + ndy == 0.0) * STUCK_U | (ndx - ndy == 0.0) * STUCK_W)
    out = (nx, ny, ndx, ndy, sx, sy, bx, by, flags | limits)
    return out, (None if clamped else (dx, dy, ax, ay, mode))
