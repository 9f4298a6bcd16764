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
The exact solver: velocity-level time stepping with maximal dissipation (Moreau).

Per step the new velocity z [m/s] minimizes::

    1/2 (z - v_free)^T M (z - v_free) + T * sum_d c_d |d . z|

with v_free = dq + T M^-1 (C dq + B v) and, for each friction group d, its
static capacity if the group is at rest at the start of the step and its kinetic
one otherwise.  The four kinks are lines through the origin, so the minimizer is
the origin, a point on one line (a soft threshold along it) or the stationary
point of one of the eight open sectors; all are enumerated.  Groups on their
line end the step with a rate of exactly 0.0, so sticking is exact.
"""

from typing import Optional, Tuple

from corexy_sim.model.dynamics import check_explicit_time_step, Coefficients
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers.common import (apply_travel_limits, kernel, NO_HISTORY, NO_PREP,
                                       StepOutput, STUCK_U, STUCK_W, STUCK_X, STUCK_Y)

#: Sign patterns (sigma_x, sigma_y, sigma_u, sigma_w) of the eight sectors between
#: the lines x = 0, y = 0, x + y = 0 and x - y = 0, counter-clockwise from +x.
SECTORS = ((1, 1, 1, 1), (1, 1, 1, -1), (-1, 1, 1, -1), (-1, 1, -1, -1),
           (-1, -1, -1, -1), (-1, -1, -1, 1), (1, -1, -1, 1), (1, -1, 1, 1))


def check(p: CoreXYParams) -> None:
    """
    Check that the exact solver steps ``p`` stably.

    Friction is implicit (the minimization), the back-EMF damping explicit
    (forward Euler in v_free): stable for T < 2 M/|C|.

    :raises ParameterError: naming ``time_step`` beyond that limit
    """
    check_explicit_time_step(p, 2.0, 'exact')


def prepare(c: Coefficients) -> Tuple[float, ...]:
    """Return the precomputed constants ``m`` of the kernel: none (:data:`NO_PREP`)."""
    return NO_PREP


@kernel
def _soft(value: float, threshold: float) -> float:
    if value > threshold:
        return value - threshold
    if value < -threshold:
        return value + threshold
    return 0.0


@kernel
def _best_candidate(mx: float, my: float, tau: float, vx: float, vy: float,
                    cx: float, cy: float, cu: float, cw: float) -> Tuple[float, float]:
    # solve_velocity's last resort: every candidate, best objective first-come: the
    # lines, then the sectors.
    tx, ty = tau / mx, tau / my
    found = False
    best_x = best_y = best_f = 0.0
    # On a line d . z = 0 the other three terms are linear in the position along it.
    # Line x = 0 (e = (0, 1)); line y = 0 (e = (1, 0)); line x + y = 0 (e = (1, -1));
    # line x - y = 0 (e = (1, 1)).
    for ex, ey, k in ((0.0, 1.0, cy + cu + cw), (1.0, 0.0, cx + cu + cw),
                      (1.0, -1.0, cx + cy + 2.0 * cw), (1.0, 1.0, cx + cy + 2.0 * cu)):
        s = _soft(mx * ex * vx + my * ey * vy, tau * k) / (mx * ex * ex + my * ey * ey)
        if s == 0.0:
            continue
        zx, zy = s * ex, s * ey
        dzx, dzy = zx - vx, zy - vy
        f = (0.5 * (mx * dzx * dzx + my * dzy * dzy)
             + tau * (cx * abs(zx) + cy * abs(zy) + cu * abs(zx + zy) + cw * abs(zx - zy)))
        if not found or f < best_f:
            found, best_x, best_y, best_f = True, zx, zy, f
    for sx, sy, su, sw in SECTORS:
        zx = vx - tx * (sx * cx + su * cu + sw * cw)
        zy = vy - ty * (sy * cy + su * cu - sw * cw)
        if (sx * zx >= 0.0 and sy * zy >= 0.0 and su * (zx + zy) >= 0.0
                and sw * (zx - zy) >= 0.0):
            dzx, dzy = zx - vx, zy - vy
            f = (0.5 * (mx * dzx * dzx + my * dzy * dzy)
                 + tau * (cx * abs(zx) + cy * abs(zy) + cu * abs(zx + zy) + cw * abs(zx - zy)))
            if not found or f < best_f:
                found, best_x, best_y, best_f = True, zx, zy, f
    return best_x, best_y


@kernel
def solve_velocity(mx: float, my: float, tau: float, vx: float, vy: float,
                   cx: float, cy: float, cu: float, cw: float) -> Tuple[float, float]:
    """
    Minimize 1/2 mx (zx - vx)^2 + 1/2 my (zy - vy)^2 + tau (cx|zx| + cy|zy| + cu|zx + zy| + cw|zx - zy|).

    :param mx: M_11 [kg m]
    :param my: M_22 [kg m]
    :param tau: the time step T [s]
    :param vx: free x velocity [m/s]
    :param vy: free y velocity [m/s]
    :param cx: capacity of group x [N m] (likewise cy, cu, cw)
    :returns: the minimizer (zx, zy) [m/s]; a group on its line has d . z == 0.0 exactly
    """  # noqa: E501
    tx, ty = tau / mx, tau / my
    # Moving freely is the common case: try the sector v_free lies in first (a
    # zero rate counts as positive: any closed sector holding v_free will do).
    sx = 1.0 if vx >= 0.0 else -1.0
    sy = 1.0 if vy >= 0.0 else -1.0
    su = 1.0 if vx + vy >= 0.0 else -1.0
    sw = 1.0 if vx - vy >= 0.0 else -1.0
    zx = vx - tx * (sx * cx + su * cu + sw * cw)
    zy = vy - ty * (sy * cy + su * cu - sw * cw)
    if (sx * zx >= 0.0 and sy * zy >= 0.0 and su * (zx + zy) >= 0.0
            and sw * (zx - zy) >= 0.0 and (zx != 0.0 or zy != 0.0)):
        return zx, zy
    # The origin is optimal when the free momentum per step, M v_free / T, lies in
    # the holding octagon (the subgradient condition at z = 0).
    px, py = mx * vx / tau, my * vy / tau
    if (abs(py) <= cy + cu + cw and abs(px) <= cx + cu + cw
            and abs(py - px) <= cx + cy + 2.0 * cw and abs(px + py) <= cx + cy + 2.0 * cu):
        return 0.0, 0.0
    # A group stuck while the collar slides along its line (one motor driving, the
    # other's group holding): the soft threshold along the line is the minimizer
    # when what is left of the subgradient across the line fits in that group's
    # capacity, |g . d| <= T c_d |d|^2 (g: gradient of the other terms).
    # Unrolled, belt lines first (the everyday CoreXY case); at most one passes.
    cxy, cuw = tau * (cx - cy), tau * (cu - cw)
    # Line x - y = 0 (group w stuck, motion along (1, 1)).
    s = _soft(mx * vx + my * vy, tau * (cx + cy + 2.0 * cu)) / (mx + my)
    if s != 0.0:
        g = mx * (s - vx) - my * (s - vy) + (cxy if s > 0.0 else -cxy)
        if abs(g) <= 2.0 * tau * cw:
            return s, s
    # Line x + y = 0 (group u stuck, motion along (1, -1)).
    s = _soft(mx * vx - my * vy, tau * (cx + cy + 2.0 * cw)) / (mx + my)
    if s != 0.0:
        g = mx * (s - vx) + my * (-s - vy) + (cxy if s > 0.0 else -cxy)
        if abs(g) <= 2.0 * tau * cu:
            return s, -s
    # Line x = 0 (group x stuck, motion along y).
    s = _soft(my * vy, tau * (cy + cu + cw)) / my
    if s != 0.0:
        g = -mx * vx + (cuw if s > 0.0 else -cuw)
        if abs(g) <= tau * cx:
            return 0.0, s
    # Line y = 0 (group y stuck, motion along x).
    s = _soft(mx * vx, tau * (cx + cu + cw)) / mx
    if s != 0.0:
        g = -my * vy + (cuw if s > 0.0 else -cuw)
        if abs(g) <= tau * cy:
            return s, 0.0
    # Otherwise (rare: near a kink) every candidate.
    return _best_candidate(mx, my, tau, vx, vy, cx, cy, cu, cw)


def step(c: Coefficients, x: float, y: float, dx: float, dy: float, fx: float, fy: float,
         memory: Optional[tuple] = None) -> Tuple[StepOutput, tuple]:
    """
    Advance one step with the exact solver (:func:`step_kernel` with its ``m`` and ``h``).

    :param memory: what the previous call returned, or None
    :returns: (a :data:`corexy_sim.solvers.common.StepOutput`, the memory)
    """
    if memory is None:
        memory = NO_HISTORY
    return step_kernel(c, NO_PREP, x, y, dx, dy, fx, fy, memory)


@kernel
def step_kernel(c: Coefficients, m: tuple, x: float, y: float, dx: float, dy: float, fx: float,
                fy: float, h: tuple) -> Tuple[StepOutput, tuple]:
    """
    Advance one step of length ``c.time_step`` with the exact solver.

    :param c: :class:`corexy_sim.model.dynamics.Coefficients` (or the kernel's tuple)
    :param m: unused (:func:`prepare`)
    :param x: collar x at the start of the step [m] (likewise y)
    :param dx: collar x velocity [m/s] (likewise dy)
    :param fx: generalized input v_x = (B v)_1 [N m] (likewise fy)
    :param h: unused: the step depends on the current state only; returned as it is
    :returns: (a :data:`corexy_sim.solvers.common.StepOutput`, h)
    """
    tau = c.time_step
    mx, my = c.mass_x, c.mass_y
    vx = dx + tau * (c.damping * dx + fx) / mx
    vy = dy + tau * (c.damping * dy + fy) / my
    cs, ck = c.static, c.kinetic
    cx = cs[0] if dx == 0.0 else ck[0]
    cy = cs[1] if dy == 0.0 else ck[1]
    cu = cs[2] if dx + dy == 0.0 else ck[2]
    cw = cs[3] if dx - dy == 0.0 else ck[3]
    # An end stop in contact blocks motion into the wall: the minimizer over the
    # half plane then lies on its boundary, a one-dimensional soft threshold.
    block_x = (x <= c.x_min and vx < 0.0) or (x >= c.x_max and vx > 0.0)
    block_y = (y <= c.y_min and vy < 0.0) or (y >= c.y_max and vy > 0.0)
    if block_x or block_y:
        zx, zy = solve_velocity(mx, my, tau, vx, vy, cx, cy, cu, cw)
        block_x = block_x and ((x <= c.x_min and zx < 0.0) or (x >= c.x_max and zx > 0.0))
        block_y = block_y and ((y <= c.y_min and zy < 0.0) or (y >= c.y_max and zy > 0.0))
        if block_x and block_y:
            zx = zy = 0.0
        elif block_x:
            zx, zy = 0.0, _soft(my * vy, tau * (cy + cu + cw)) / my
        elif block_y:
            zx, zy = _soft(mx * vx, tau * (cx + cu + cw)) / mx, 0.0
    else:
        zx, zy = solve_velocity(mx, my, tau, vx, vy, cx, cy, cu, cw)
    sx, sy = tau * zx, tau * zy
    nx, ny = x + sx, y + sy
    if nx <= c.x_min or nx >= c.x_max or ny <= c.y_min or ny >= c.y_max:
        nx, ny, zx, zy, sx, sy, limits = apply_travel_limits(c, x, y, zx, zy, sx, sy)
    else:
        limits = 0
    # The same expressions as group_flags, inline (the hot path).
    flags = ((zx == 0.0) * STUCK_X | (zy == 0.0) * STUCK_Y
             | (zx + zy == 0.0) * STUCK_U | (zx - zy == 0.0) * STUCK_W)
    return (nx, ny, zx, zy, sx, sy, mx * (zx - vx) / tau, my * (zy - vy) / tau,
            flags | limits), h
