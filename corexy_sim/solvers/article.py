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

Per step: moving elements give kinetic friction against their rate (Eq. 46).
An axis at rest is tested per axis (Eqs. 50-53): Eq. 51 sums the static torques
of every element in that axis's row of Eq. 39, each signed by the axis's own
would-be acceleration, sgn(B v)_i (Eqs. 48-49, the only signs the article
gives), so |b_s1| = c_x + c_u + c_w and |b_s2| = c_y + c_u + c_w, the article's
torque bounds.  The axis stays stuck while |v_i| <= |b_s,i| and otherwise
accelerates by Eq. 54 against that full static friction.  (Signing the u and w
elements by their own would-be rate instead makes b_s collapse to c_y for a
push along a belt direction, breaking away at 0.13 V in Fig. 5, contrary to the
article's description and its Figs. 5-7; see the README.)

Discrete velocities rarely land on zero, so an axis velocity that changes sign
or reaches zero within a step is set to zero, and the stick test decides the
next step.  AB2's history is invalid across a mode change: it restarts with one
explicit Euler step whenever the set of stuck axes changes or a velocity is
clamped.  The per-axis clamp never makes dx + dy or dx - dy exactly zero, so in
diagonal motion the u and w elements chatter: that is the article's method.
"""

from typing import Optional, Tuple

from corexy_sim.model.dynamics import check_explicit_time_step, Coefficients
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers.common import (apply_travel_limits, kernel, NO_HISTORY, NO_PREP,
                                       StepOutput, STUCK_U, STUCK_W, STUCK_X, STUCK_Y)

#: AB2 history carried between steps: (stuck-axes mode, dx, dy, ax, ay) of the
#: previous step, mode -1.0 (:data:`corexy_sim.solvers.common.NO_HISTORY`) to
#: restart with an Euler step.
History = Tuple[float, float, float, float, float]


def check(p: CoreXYParams) -> None:
    """
    Check that the article's AB2 steps ``p`` stably.

    Two-step Adams-Bashforth is stable on the negative real axis only for
    |lambda| T < 1, so the back-EMF damping needs T < M/|C| (half the forward
    Euler limit); beyond it the oscillating AB2 mode grows, and the sign clamp
    turns it into chatter instead of a blow-up.

    :raises ParameterError: naming ``time_step`` beyond that limit
    """
    check_explicit_time_step(p, 1.0, 'article')


def prepare(c: Coefficients) -> Tuple[float, ...]:
    """Return the precomputed constants ``m`` of the kernel: none (:data:`NO_PREP`)."""
    return NO_PREP


@kernel
def _sign(value: float) -> float:
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


@kernel
def accelerations(c: Coefficients, dx: float, dy: float, fx: float, fy: float
                  ) -> Tuple[float, float, float, float, int]:
    """
    Evaluate Eq. 43 with the mode logic of Section 3 at one state.

    :param c: :class:`corexy_sim.model.dynamics.Coefficients`
    :param dx: collar x velocity [m/s] (likewise dy)
    :param fx: generalized input v_x [N m] (likewise fy)
    :returns: (ax, ay, b_x, b_y, mode): accelerations [m/s^2], the friction
        vector b [N m] that acted, and mode bits (1: x stuck, 2: y stuck)
    """
    cs, ck = c.static, c.kinetic
    base_x = c.damping * dx + fx
    base_y = c.damping * dy + fy
    # Elements of a moving row: kinetic against their own rate (Eq. 46); one whose
    # rate happens to be exactly zero is static against its would-be motion (Eq. 47).
    # Unrolled over the groups x, y, u = (1, 1), w = (1, -1) (the hot path).
    mx, my = c.mass_x, c.mass_y
    ru, rw = dx + dy, dx - dy
    tx = ty = 0.0
    if dx == 0.0 or dy == 0.0 or ru == 0.0 or rw == 0.0:
        tx, ty = base_x / mx, base_y / my
    s_x = ck[0] * _sign(dx) if dx != 0.0 else cs[0] * _sign(tx)
    s_y = ck[1] * _sign(dy) if dy != 0.0 else cs[1] * _sign(ty)
    s_u = ck[2] * _sign(ru) if ru != 0.0 else cs[2] * _sign(tx + ty)
    s_w = ck[3] * _sign(rw) if rw != 0.0 else cs[3] * _sign(tx - ty)
    bx = 0.0 - s_x - s_u - s_w
    by = 0.0 - s_y - s_u + s_w
    mode = 0
    # A row at rest: all its elements static, signed by the axis (Eqs. 48-53).
    if dx == 0.0:
        bound = c.torque_bounds[0]
        if abs(fx) <= bound:
            bx, mode = -base_x, 1
        else:
            bx = -bound * _sign(fx)
    if dy == 0.0:
        bound = c.torque_bounds[1]
        if abs(fy) <= bound:
            by, mode = -base_y, mode | 2
        else:
            by = -bound * _sign(fy)
    ax = 0.0 if mode & 1 else (base_x + bx) / mx
    ay = 0.0 if mode & 2 else (base_y + by) / my
    return ax, ay, bx, by, mode


def step(c: Coefficients, x: float, y: float, dx: float, dy: float, fx: float, fy: float,
         history: Optional[History] = None) -> Tuple[StepOutput, History]:
    """
    Advance one step with the article's AB2 scheme (:func:`step_kernel`).

    :param history: the previous step's :data:`History`, or None
    :returns: (:data:`corexy_sim.solvers.common.StepOutput`, the next history)
    """
    return step_kernel(c, NO_PREP, x, y, dx, dy, fx, fy,
                       NO_HISTORY if history is None else history)


@kernel
def step_kernel(c: Coefficients, m: tuple, x: float, y: float, dx: float, dy: float, fx: float,
                fy: float, h: History) -> Tuple[StepOutput, History]:
    """
    Advance one step of length ``c.time_step`` with the article's AB2 scheme.

    :param c: :class:`corexy_sim.model.dynamics.Coefficients` (or the kernel's tuple)
    :param m: unused (:func:`prepare`)
    :param x: collar x at the start of the step [m] (likewise y)
    :param dx: collar x velocity [m/s] (likewise dy)
    :param fx: generalized input v_x = (B v)_1 [N m] (likewise fy)
    :param h: the previous step's :data:`History` (``NO_HISTORY``: restart)
    :returns: (:data:`corexy_sim.solvers.common.StepOutput`, the next history)
    """
    tau = c.time_step
    ax, ay, bx, by, mode = accelerations(c, dx, dy, fx, fy)
    if h[0] != mode:
        sx, sy = tau * dx, tau * dy
        ndx, ndy = dx + tau * ax, dy + tau * ay
    else:
        _, pdx, pdy, pax, pay = h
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
    if clamped:
        return out, NO_HISTORY
    return out, (float(mode), dx, dy, ax, ay)
