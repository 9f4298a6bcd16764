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
The zoh solver: each zero-order-hold step integrated in closed form, events included.

With the input held over the step, M diagonal and C = c I, the motion between
events is linear with constant forcing, in one of three friction modes:

* slide: every group moves, friction k_d against its fixed sign; each axis
  obeys m v' = c v + G, so v(t) = v0 e^{a t} + g phi1(t) and the displacement
  v0 phi1(t) + g phi2(t), a = c / m, g = G / m, phi1 = (e^{a t} - 1) / a,
  phi2 = (phi1 - t) / a (a = c / M_11 for x and c / M_22 for y);
* line: one group d is stuck (static force lambda d, |lambda| <= its static
  capacity) and the collar moves along its line, v = s e, with the same form in
  s and a = c (e . e) / (e^T M e) (so three decay rates in all);
* rest: v = 0 while B v lies in the static holding octagon (no event within a
  step: the input is constant).

Events are a sliding group's rate reaching zero (the sum of two exponentials
for u and w: its single extremum is located first, so a rate that touches zero
and turns back inside a step is caught), the collar stopping on a line, and a
stuck line's force reaching its static capacity.  All but the u and w rates are
one exponential, solved in closed form (a logarithm); the u and w rates by
Newton's method kept inside a bracket on a monotone piece.  At an event the next mode is
the maximal-dissipation one (:func:`corexy_sim.solvers.exact.solve_velocity`'s
prox from rest; for one group at zero rate it reduces to the stiction rule: the
group sticks if the force that holds it is within its *static* capacity).  The
step factors e^{a T}, phi1(T), phi2(T) are computed once per parameter set (in
the solver's memory), so a step without events costs a few dozen float
operations.  Stuck rates are exactly 0.0 (the collar's velocity is built from
s along e), a state at rest is bit-for-bit constant.  Travel limits and
saturation are as in the exact solver: the end stops act at step ends (a stop
reached inside a step holds the collar there from the step's end on, and a
collar in contact cannot move into the stop during the step), so a run that
touches a travel limit is exact up to that step only.

The step is plain scalar float code (math.exp and math.log, tuples): the same
source runs interpreted (:class:`corexy_sim.device.CoreXYDevice`.step) and
compiled (:mod:`corexy_sim.solvers.compiled`: ``run``, the batch), with the same
bits.  A mode is the tuple (kind, group d, sign ss along the line, wall, rate
signs sg of the four groups), every field present whatever the kind, so that
numba sees one type.
"""

import math
from typing import Optional, Tuple

from corexy_sim.model.dynamics import Coefficients
from corexy_sim.solvers.common import (apply_travel_limits, kernel, NO_HISTORY, StepOutput,
                                       STUCK_U, STUCK_W, STUCK_X, STUCK_Y)
from corexy_sim.solvers.exact import solve_velocity

#: Most events one step resolves; beyond it the step ends in the mode it is in.
MAX_EVENTS = 32
#: Most iterations of one root search (it converges in a handful).
MAX_ITERATIONS = 60

# Friction groups by index: 0 x = (1, 0), 1 y = (0, 1), 2 u = (1, 1), 3 w = (1, -1).
# Group d's line d . v = 0 is spanned by _E[d].
_E = ((0.0, 1.0), (1.0, 0.0), (1.0, -1.0), (1.0, 1.0))
SLIDE, LINE, REST = 0, 1, 2
_NO_SIGNS = (0.0, 0.0, 0.0, 0.0)
#: A mode: (kind, group d, sign ss, wall, rate signs sg).
_REST_MODE = (REST, -1, 0.0, False, _NO_SIGNS)
# Line events: the collar stops on the line, or the stuck group slips.
_STOP, _SLIP = 4, 5
# What _advance returns for a piece it was not asked for.
_NO_PIECE = (_REST_MODE, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@kernel
def _line(d: int, ss: float, wall: bool):
    # The mode of group d stuck, the collar moving along its line with sign ss.
    return (LINE, d, ss, wall, _NO_SIGNS)


@kernel
def _slide(sg):
    # The mode of every group sliding, rate signs sg = (x, y, u, w).
    return (SLIDE, -1, 0.0, False, sg)


@kernel
def _with(t, d: int, v: float):
    # The 4-tuple t with entry d replaced by v.
    return (v if d == 0 else t[0], v if d == 1 else t[1], v if d == 2 else t[2],
            v if d == 3 else t[3])


# -- the step factors --------------------------------------------------------------------
# phi1 / t = (e^z - 1) / z and phi2 / t^2 = (e^z - 1 - z) / z^2 for |z| < 0.1 by their
# Taylor series in Horner form (1/(k+1)!, 1/(k+2)!, k = 10 ... 0), where e^z - 1 would
# cancel; math.exp beyond.

_Q1_COEF = tuple(1.0 / math.factorial(k + 1) for k in range(10, -1, -1))
_Q2_COEF = tuple(1.0 / math.factorial(k + 2) for k in range(10, -1, -1))
(_A10, _A9, _A8, _A7, _A6, _A5, _A4, _A3, _A2, _A1, _A0) = _Q1_COEF
(_B10, _B9, _B8, _B7, _B6, _B5, _B4, _B3, _B2, _B1, _B0) = _Q2_COEF
_SERIES = 0.1


@kernel
def _exp_phi1(a: float, t: float) -> Tuple[float, float]:
    """Return (e^{a t}, phi1(t) = (e^{a t} - 1) / a) [1, s]; a = 0 allowed."""
    z = a * t
    if -_SERIES < z < _SERIES:
        q1 = _A10 * z + _A9
        q1 = q1 * z + _A8
        q1 = q1 * z + _A7
        q1 = q1 * z + _A6
        q1 = q1 * z + _A5
        q1 = q1 * z + _A4
        q1 = q1 * z + _A3
        q1 = q1 * z + _A2
        q1 = q1 * z + _A1
        q1 = q1 * z + _A0
        return 1.0 + z * q1, t * q1
    e = math.exp(z)
    return e, (e - 1.0) / a


@kernel
def _phi(a: float, t: float) -> Tuple[float, float, float]:
    """Return (e^{a t}, phi1(t), phi2(t) = (phi1(t) - t) / a) [1, s, s^2]; a = 0 allowed."""
    z = a * t
    if -_SERIES < z < _SERIES:
        q1 = _A10 * z + _A9
        q1 = q1 * z + _A8
        q1 = q1 * z + _A7
        q1 = q1 * z + _A6
        q1 = q1 * z + _A5
        q1 = q1 * z + _A4
        q1 = q1 * z + _A3
        q1 = q1 * z + _A2
        q1 = q1 * z + _A1
        q1 = q1 * z + _A0
        q2 = _B10 * z + _B9
        q2 = q2 * z + _B8
        q2 = q2 * z + _B7
        q2 = q2 * z + _B6
        q2 = q2 * z + _B5
        q2 = q2 * z + _B4
        q2 = q2 * z + _B3
        q2 = q2 * z + _B2
        q2 = q2 * z + _B1
        q2 = q2 * z + _B0
        return 1.0 + z * q1, t * q1, t * t * q2
    e = math.exp(z)
    p1 = (e - 1.0) / a
    return e, p1, (p1 - t) / a


def factors(c: Coefficients) -> tuple:
    """
    Return the step factors of a parameter set.

    :returns: (a_x, a_y, a_l, then e^{aT}, phi1(T), phi2(T) for a_x, a_y and a_l):
        a_x = c/M_11, a_y = c/M_22, a_l = 2c/(M_11 + M_22) [1/s], phi1 [s], phi2 [s^2]
    """
    mx, my, cc, tau = c.mass_x, c.mass_y, c.damping, c.time_step
    ax, ay, al = cc / mx, cc / my, 2.0 * cc / (mx + my)
    return (ax, ay, al) + _phi(ax, tau) + _phi(ay, tau) + _phi(al, tau)


def prepare(c: Coefficients) -> Tuple[float, ...]:
    """
    Return the precomputed constants ``m`` of :func:`step_kernel`.

    :returns: :func:`factors` (12 floats), then whether any travel limit is finite
        (1.0 or 0.0), M_11, M_22 [kg m], C [N s] and T [s]
    """
    bounded = (c.x_min > -math.inf or c.x_max < math.inf or c.y_min > -math.inf
               or c.y_max < math.inf)
    return factors(c) + (1.0 if bounded else 0.0, c.mass_x, c.mass_y, c.damping, c.time_step)


# -- one group stuck: the line mode ----------------------------------------------------

@kernel
def _line_setup(c: Coefficients, d: int, ss: float, fx: float, fy: float):
    """
    Return (g, lambda0, lambda1) of group d stuck, the collar moving along e with sign ss.

    s' = a s + g along the line; the holding force is lambda = lambda0 + lambda1 s.
    """
    mx, my, cc = c.mass_x, c.mass_y, c.damping
    kx, ky, ku, kw = c.kinetic
    if d == 0:
        return (fy - ss * (ky + ku + kw)) / my, ss * (ku - kw) - fx, 0.0
    if d == 1:
        return (fx - ss * (kx + ku + kw)) / mx, ss * (ku - kw) - fy, 0.0
    dm = 1.0 / mx + 1.0 / my
    lam1 = -cc * (1.0 / mx - 1.0 / my) / dm
    if d == 2:
        return ((fx - fy - ss * (kx + ky + 2.0 * kw)) / (mx + my),
                -((fx - ss * (kx + kw)) / mx + (fy + ss * (ky + kw)) / my) / dm, lam1)
    return ((fx + fy - ss * (kx + ky + 2.0 * ku)) / (mx + my),
            -((fx - ss * (kx + ku)) / mx - (fy - ss * (ky + ku)) / my) / dm, lam1)


@kernel
def _slide_g(c: Coefficients, sg, fx: float, fy: float) -> Tuple[float, float]:
    """Return (g_x, g_y) [m/s^2] of the slide mode with rate signs sg = (x, y, u, w)."""
    kx, ky, ku, kw = c.kinetic
    sx, sy, su, sw = sg
    return ((fx - (sx * kx + su * ku + sw * kw)) / c.mass_x,
            (fy - (sy * ky + su * ku - sw * kw)) / c.mass_y)


@kernel
def _sgn(v: float) -> float:
    return 1.0 if v > 0.0 else -1.0


@kernel
def _in_octagon(cs, fx: float, fy: float) -> bool:
    # The holding octagon's facets (the exact solver's origin test at tau = 1).
    cx, cy, cu, cw = cs
    return (abs(fy) <= cy + cu + cw and abs(fx) <= cx + cu + cw
            and abs(fy - fx) <= cx + cy + 2.0 * cw and abs(fx + fy) <= cx + cy + 2.0 * cu)


@kernel
def _from_rest(c: Coefficients, fx: float, fy: float, wall_x: float, wall_y: float):
    """
    Return the mode of a collar at rest under the push (fx, fy) [N m].

    Stuck inside the holding octagon; otherwise the maximal-dissipation direction
    (the prox with static capacities), then settled with kinetic friction once
    moving, as the event-driven reference does it.  An end stop in contact blocks
    motion into it.
    """
    cs = c.static
    if _in_octagon(cs, fx, fy):
        return _REST_MODE
    mx, my = c.mass_x, c.mass_y
    zx, zy = solve_velocity(mx, my, 1.0, fx / mx, fy / my, cs[0], cs[1], cs[2], cs[3])
    if zx == 0.0 and zy == 0.0:
        return _REST_MODE
    if zx == 0.0:
        mode = _line(0, _sgn(zy), False)
    elif zy == 0.0:
        mode = _line(1, _sgn(zx), False)
    elif zx + zy == 0.0:
        mode = _line(2, _sgn(zx), False)
    elif zx - zy == 0.0:
        mode = _line(3, _sgn(zx), False)
    else:
        mode = _slide((_sgn(zx), _sgn(zy), _sgn(zx + zy), _sgn(zx - zy)))
    settled = False
    for _ in range(6):
        if mode[0] == LINE:
            d, ss = mode[1], mode[2]
            g, lam, _l1 = _line_setup(c, d, ss, fx, fy)
            if abs(lam) > cs[d]:
                mode = _slide(_with(_line_signs(d, ss), d, -_sgn(lam)))
                continue
            if not g * ss > 0.0:
                return _REST_MODE
            settled = True
            break
        sg = mode[4]
        gx, gy = _slide_g(c, sg, fx, fy)
        rates = (gx, gy, gx + gy, gx - gy)
        bad = -1
        for d in range(4):
            if not sg[d] * rates[d] > 0.0:
                bad = d
                break
        if bad < 0:
            settled = True
            break
        mode = _line(bad, sg[1] if bad == 0 else sg[0], False)
    if not settled:
        return _REST_MODE
    return _blocked(c, mode, fx, fy, wall_x, wall_y)


@kernel
def _line_signs(d: int, ss: float) -> Tuple[float, float, float, float]:
    # The rate signs of every group when the collar moves along group d's line with sign ss.
    ex, ey = _E[d]
    return (_sgn(ex) * ss if ex != 0.0 else 0.0, _sgn(ey) * ss if ey != 0.0 else 0.0,
            (ss if ex + ey > 0.0 else -ss) if ex + ey != 0.0 else 0.0,
            (ss if ex - ey > 0.0 else -ss) if ex - ey != 0.0 else 0.0)


@kernel
def _blocked(c: Coefficients, mode, fx: float, fy: float, wall_x: float, wall_y: float):
    # An end stop in contact holds the collar against motion into it: the motion left
    # is along the free axis (a 1-D breakaway test, static capacities), or none.
    if wall_x == 0.0 and wall_y == 0.0:
        return mode
    if mode[0] == SLIDE:
        mvx, mvy = mode[4][0], mode[4][1]
    else:
        ex, ey = _E[mode[1]]
        mvx, mvy = ex * mode[2], ey * mode[2]
    into_x = wall_x != 0.0 and mvx * wall_x > 0.0
    into_y = wall_y != 0.0 and mvy * wall_y > 0.0
    if into_x and into_y:
        return _REST_MODE
    cx, cy, cu, cw = c.static
    if into_x:
        return _line(0, _sgn(fy), True) if abs(fy) > cy + cu + cw else _REST_MODE
    if into_y:
        return _line(1, _sgn(fx), True) if abs(fx) > cx + cu + cw else _REST_MODE
    return mode


@kernel
def _moving(c: Coefficients, vx: float, vy: float, fx: float, fy: float, wall_x: float,
            wall_y: float, slip: int):
    """
    Return the mode of a moving collar; at most one group has a rate of exactly 0.0.

    That group sticks if the force holding it is within its static capacity
    (unless ``slip`` names it: its capacity was just reached; -1 names none),
    otherwise it passes through zero (the stiction rule).
    """
    if vx == 0.0:
        d, s = 0, vy
    elif vy == 0.0:
        d, s = 1, vx
    elif vx + vy == 0.0:
        d, s = 2, vx
    elif vx - vy == 0.0:
        d, s = 3, vx
    else:
        return _slide((_sgn(vx), _sgn(vy), _sgn(vx + vy), _sgn(vx - vy)))
    ss = _sgn(s)
    _g, lam0, lam1 = _line_setup(c, d, ss, fx, fy)
    lam = lam0 + lam1 * s
    wall = (d == 0 and wall_x != 0.0) or (d == 1 and wall_y != 0.0)
    if slip != d and abs(lam) <= c.static[d]:
        return _line(d, ss, False)
    sgd = -_sgn(lam)
    if wall and sgd == (wall_x if d == 0 else wall_y):
        return _line(d, ss, True)
    return _slide(_with(_line_signs(d, ss), d, sgd))


# -- event times ------------------------------------------------------------------------

@kernel
def _time_to(y0: float, g: float, a: float, target: float, left: float) -> float:
    """
    Return when y' = a y + g, y(0) = y0, reaches ``target`` (closed form), within [0, left].

    The caller knows it does: y is monotone (a * y + g never changes sign).
    """
    if a == 0.0:
        t = (target - y0) / g
    else:
        # t = log(1 + u) / a, u = a (target - y0) / (a y0 + g); log(1 + u) as
        # log(w) u / (w - 1), w = 1 + u, keeps full precision for a short time.
        u = a * (target - y0) / (a * y0 + g)
        w = 1.0 + u
        if not w > 0.0:
            t = left
        elif w == 1.0:
            t = u / a
        else:
            t = math.log(w) * u / (w - 1.0) / a
    return t if 0.0 <= t < left else (0.0 if t < 0.0 else left)


@kernel
def _rate(mux, muy, vx0, gx, ax, vy0, gy, ay, t):
    # mu . v(t), its time derivative and the size of its terms (its rounding scale).
    ex, p1x = _exp_phi1(ax, t)
    ey, p1y = _exp_phi1(ay, t)
    a, b, e, f = mux * vx0 * ex, mux * gx * p1x, muy * vy0 * ey, muy * gy * p1y
    return ((a + b) + (e + f), mux * (ax * vx0 + gx) * ex + muy * (ay * vy0 + gy) * ey,
            abs(a) + abs(b) + abs(e) + abs(f))


@kernel
def _root(mux, muy, vx0, gx, ax, vy0, gy, ay, lo, flo, hi, fhi):
    """
    Return the zero in [lo, hi] of f = mu . v(t), monotone there with f(lo) > 0 >= f(hi).

    Newton's method from the secant point, kept inside the bracket (bisection when
    a step leaves it), stopped when a step is below 1e-15 of t (relative, so an
    event a rounding after the start of a piece, a collar at 1e-200 m/s, is
    located as precisely as one at its end) or f is zero to the rounding of its terms.
    """
    if not flo > 0.0:
        return lo  # a zero at lo itself (f(lo) = f(hi) = 0 would divide 0 by 0)
    t = lo + (hi - lo) * (flo / (flo - fhi))
    for _ in range(MAX_ITERATIONS):
        f, df, size = _rate(mux, muy, vx0, gx, ax, vy0, gy, ay, t)
        if f > 0.0:
            lo = t
        else:
            hi = t
        nt = t - f / df if df != 0.0 else lo
        if not lo <= nt <= hi:
            nt = 0.5 * (lo + hi)
        tol = 1e-15 * nt
        if -tol <= nt - t <= tol or hi - lo <= 1e-15 * hi or -4e-16 * size <= f <= 4e-16 * size:
            return nt
        t = nt
    return hi


@kernel
def _first_zero(mux, muy, vx0, gx, ax, vy0, gy, ay, left, ex, ey, f_end):
    """
    Return the first t in (0, left] where f = mu . v(t) (u or w rate, signed) reaches 0, or -1.

    ex, ey are e^{a_x left}, e^{a_y left}; f_end = f(left).
    f(0) > 0, or f(0) = 0 and rising.  f' = b_x e^{a_x t} + b_y e^{a_y t} changes sign
    at most once: that extremum t* splits the step into monotone pieces, so a rate
    that touches zero and turns back inside the step is found too.
    """
    bx, by = mux * (ax * vx0 + gx), muy * (ay * vy0 + gy)
    f0 = mux * vx0 + muy * vy0
    # A rate exactly 0.0 at the start was just released in this sign by the mode
    # choice, whose rule makes it rise (f'(0) >= 0); f'(0) < 0 is then a rounding at a
    # tangency (kinetic = static capacity, the force just at it), and its zero at t = 0
    # is no event: an event there would stick and slip it again at no time until
    # MAX_EVENTS runs out.  If it is not positive by the step's end, it ends on zero.
    released = not f0 > 0.0
    if ax != ay and bx != 0.0 and by != 0.0:
        d0, d1 = bx + by, bx * ex + by * ey
        if (d0 < 0.0 < d1) or (d1 < 0.0 < d0):
            ts = math.log(-by / bx) / (ax - ay)
            if 0.0 < ts < left:
                fs, _, _ = _rate(mux, muy, vx0, gx, ax, vy0, gy, ay, ts)
                if d0 < 0.0:
                    if released:
                        return -1.0 if f_end > 0.0 else left
                    # Falling, then rising: zero only if the minimum reaches it.
                    if fs <= 0.0:
                        return _root(mux, muy, vx0, gx, ax, vy0, gy, ay, 0.0, f0, ts, fs)
                    return -1.0
                if f_end <= 0.0:
                    return _root(mux, muy, vx0, gx, ax, vy0, gy, ay, ts, fs, left, f_end)
                return -1.0
    if f_end <= 0.0:
        if released:
            return left
        return _root(mux, muy, vx0, gx, ax, vy0, gy, ay, 0.0, f0, left, f_end)
    return -1.0


# -- the step --------------------------------------------------------------------------

@kernel
def _slide_event(sg, vx: float, vy: float, gx: float, gy: float, ax: float, ay: float,
                 left: float, ex: float, ey: float, v1x: float, v1y: float, events: bool):
    # The first event of a slide piece within ``left`` [s]: (its time, the group whose
    # rate reaches zero), or (left, -1) if none (or ``events`` is off).
    best, kind = left, -1
    if not events:
        return best, kind
    if not sg[0] * v1x > 0.0:
        best, kind = _time_to(vx, gx, ax, 0.0, left), 0
    if not sg[1] * v1y > 0.0:
        t = _time_to(vy, gy, ay, 0.0, left)
        if t < best or kind < 0:
            best, kind = t, 1
    for d in range(2, 4):
        muy = 1.0 if d == 2 else -1.0
        s = sg[d]
        t = _first_zero(s, s * muy, vx, gx, ax, vy, gy, ay, left, ex, ey,
                        s * (v1x + muy * v1y))
        if t >= 0.0 and (t < best or kind < 0):
            best, kind = t, d
    return best, kind


@kernel
def _slide_piece(c: Coefficients, fac: tuple, sg, vx: float, vy: float, left: float,
                 fx: float, fy: float, events: bool):
    # Every group sliding (rate signs sg) from velocity (vx, vy) for at most ``left``
    # [s]: (the piece's duration, the event ending it or -1 if the step ends first,
    # the velocity at its end, the displacement over it).
    ax, ay = fac[0], fac[1]
    gx, gy = _slide_g(c, sg, fx, fy)
    if left == c.time_step:
        ex, p1x, p2x, ey, p1y, p2y = fac[3], fac[4], fac[5], fac[6], fac[7], fac[8]
    else:
        ex, p1x, p2x = _phi(ax, left)
        ey, p1y, p2y = _phi(ay, left)
    v1x, v1y = vx * ex + gx * p1x, vy * ey + gy * p1y
    best, kind = _slide_event(sg, vx, vy, gx, gy, ax, ay, left, ex, ey, v1x, v1y, events)
    if kind < 0:
        return left, -1, v1x, v1y, vx * p1x + gx * p2x, vy * p1y + gy * p2y
    ex, p1x, p2x = _phi(ax, best)
    ey, p1y, p2y = _phi(ay, best)
    nvx, nvy = vx * ex + gx * p1x, vy * ey + gy * p1y
    q0, q1 = vx * p1x + gx * p2x, vy * p1y + gy * p2y
    # Put the velocity exactly on the line of the group whose rate reached zero.
    if kind == 0:
        nvx = 0.0
    elif kind == 1:
        nvy = 0.0
    elif kind == 2:
        nvy = -nvx
    else:
        nvy = nvx
    return best, kind, nvx, nvy, q0, q1


@kernel
def _line_event(c: Coefficients, d: int, ss: float, wall: bool, s0: float, g: float,
                a: float, lam0: float, lam1: float, s1: float, left: float, events: bool):
    # The first event of a line piece within ``left`` [s]: (its time, _STOP or _SLIP),
    # or (left, -1) if none (or ``events`` is off).
    best, kind = left, -1
    if events and not ss * s1 > 0.0:
        best, kind = _time_to(s0, g, a, 0.0, left), _STOP
    if events and lam1 != 0.0 and not wall:
        cap = c.static[d]
        lam_end = lam0 + lam1 * s1
        if lam_end > cap or lam_end < -cap:
            lim = cap if lam_end > cap else -cap
            t = _time_to(s0, g, a, (lim - lam0) / lam1, left)
            if t < best or kind == -1:
                best, kind = t, _SLIP
    return best, kind


@kernel
def _line_piece(c: Coefficients, fac: tuple, d: int, ss: float, wall: bool, vx: float,
                vy: float, left: float, fx: float, fy: float, events: bool):
    # Group d stuck, the collar moving along its line (sign ss) from (vx, vy) for at
    # most ``left`` [s]: what :func:`_slide_piece` returns.
    g, lam0, lam1 = _line_setup(c, d, ss, fx, fy)
    s0 = vy if d == 0 else vx
    a = fac[1] if d == 0 else (fac[0] if d == 1 else fac[2])
    if left == c.time_step:
        k = 3 if d == 1 else (6 if d == 0 else 9)
        e, p1, p2 = fac[k], fac[k + 1], fac[k + 2]
    else:
        e, p1, p2 = _phi(a, left)
    s1 = s0 * e + g * p1
    best, kind = _line_event(c, d, ss, wall, s0, g, a, lam0, lam1, s1, left, events)
    ex_, ey_ = _E[d]
    if kind == -1:
        qs = s0 * p1 + g * p2
        return left, -1, ex_ * s1, ey_ * s1, ex_ * qs, ey_ * qs
    e, p1, p2 = _phi(a, best)
    sn = 0.0 if kind == _STOP else s0 * e + g * p1
    qs = s0 * p1 + g * p2
    return best, kind, ex_ * sn, ey_ * sn, ex_ * qs, ey_ * qs


@kernel
def _advance(c: Coefficients, fac: tuple, x: float, y: float, dx: float, dy: float,
             fx: float, fy: float, want: int):
    """
    Integrate one step through its events; return (vx, vy, qx, qy, pieces, piece).

    ``pieces`` is how many pieces (between events) the step had, ``piece`` the one
    numbered ``want`` (from 0) as (mode, duration, v0x, v0y, v1x, v1y, qx, qy), or a
    placeholder (``want`` = -1: none wanted, the stepping path).
    """
    tau = c.time_step
    wall_x = -1.0 if x <= c.x_min else (1.0 if x >= c.x_max else 0.0)
    wall_y = -1.0 if y <= c.y_min else (1.0 if y >= c.y_max else 0.0)
    if dx == 0.0 and dy == 0.0:
        mode = _from_rest(c, fx, fy, wall_x, wall_y)
    else:
        mode = _moving(c, dx, dy, fx, fy, wall_x, wall_y, -1)
    vx, vy, qx, qy = dx, dy, 0.0, 0.0
    left = tau
    piece = _NO_PIECE
    for n_event in range(MAX_EVENTS + 1):
        if mode[0] == REST:
            if n_event == want:
                piece = (mode, left, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            return 0.0, 0.0, qx, qy, n_event + 1, piece
        events = n_event < MAX_EVENTS
        if mode[0] == SLIDE:
            best, kind, nvx, nvy, q0, q1 = _slide_piece(c, fac, mode[4], vx, vy, left, fx, fy,
                                                        events)
        else:
            best, kind, nvx, nvy, q0, q1 = _line_piece(c, fac, mode[1], mode[2], mode[3], vx,
                                                       vy, left, fx, fy, events)
        if n_event == want:
            piece = (mode, best, vx, vy, nvx, nvy, q0, q1)
        if kind == -1:
            # No event before the step's end: this piece ends it.
            return nvx, nvy, qx + q0, qy + q1, n_event + 1, piece
        vx, vy, qx, qy = nvx, nvy, qx + q0, qy + q1
        left = left - best
        if vx == 0.0 and vy == 0.0:
            mode = _from_rest(c, fx, fy, wall_x, wall_y)
        else:
            mode = _moving(c, vx, vy, fx, fy, wall_x, wall_y,
                           mode[1] if kind == _SLIP else -1)
    raise AssertionError('unreachable')  # pragma: no cover


def step(c: Coefficients, x: float, y: float, dx: float, dy: float, fx: float, fy: float,
         memory: Optional[tuple] = None) -> Tuple[StepOutput, tuple]:
    """
    Advance one step exactly (:func:`step_kernel`, its ``m`` cached in ``memory``).

    :param memory: what the previous call returned (c and its :func:`prepare`), or None
    :returns: (a :data:`corexy_sim.solvers.common.StepOutput`, the memory)
    """
    if memory is None or memory[0] is not c:
        memory = (c, prepare(c))
    out, _ = step_kernel(c, memory[1], x, y, dx, dy, fx, fy, NO_HISTORY)
    return out, memory


@kernel
def step_kernel(c: Coefficients, m: tuple, x: float, y: float, dx: float, dy: float, fx: float,
                fy: float, h: tuple) -> Tuple[StepOutput, tuple]:
    """
    Advance one step of length ``c.time_step`` exactly (zero-order hold on the input).

    :param c: :class:`corexy_sim.model.dynamics.Coefficients` (or the kernel's tuple)
    :param m: :func:`prepare` of ``c``
    :param x: collar x at the start of the step [m] (likewise y)
    :param dx: collar x velocity [m/s] (likewise dy)
    :param fx: generalized input v_x = (B v)_1 [N m], held over the step (likewise fy)
    :param h: unused (the step depends on the current state only); returned as it is
    :returns: (a :data:`corexy_sim.solvers.common.StepOutput`, h); friction_x,
        friction_y are the mean generalized friction (and end-stop) force over the step
    """
    ax, ay, _al, ex, p1x, p2x, ey, p1y, p2y, _el, _p1l, _p2l, bounded, mx, my, cc, tau = m
    if bounded == 0.0 or (c.x_min < x < c.x_max and c.y_min < y < c.y_max):
        # The common cases, without events, inline (the hot path).
        ru, rw = dx + dy, dx - dy
        if dx != 0.0 and dy != 0.0 and ru != 0.0 and rw != 0.0:
            kx, ky, ku, kw = c.kinetic
            ku = ku if ru > 0.0 else -ku
            kw = kw if rw > 0.0 else -kw
            gx = (fx - ((kx if dx > 0.0 else -kx) + ku + kw)) / mx
            gy = (fy - ((ky if dy > 0.0 else -ky) + ku - kw)) / my
            vx = dx * ex + gx * p1x
            vy = dy * ey + gy * p1y
            # Each axis rate is monotone over the step, so the x and y rates keep their
            # signs if their ends do.  A u or w rate whose ends keep the sign does too if
            # it is monotone (its derivative, a sum of two exponentials, has the same
            # sign at both ends) or if the sum of its terms' ends nearer zero keeps it.
            if (vx * dx > 0.0 and vy * dy > 0.0 and (vx + vy > 0.0) == (ru > 0.0)
                    and (vx - vy > 0.0) == (rw > 0.0) and vx + vy != 0.0 and vx - vy != 0.0):
                a, b = ax * dx + gx, ay * dy + gy
                e, f = ax * vx + gx, ay * vy + gy
                ok = (a + b) * (e + f) > 0.0
                if not ok:
                    a = dx if (dx < vx) == (ru > 0.0) else vx
                    b = dy if (dy < vy) == (ru > 0.0) else vy
                    ok = (a + b > 0.0) == (ru > 0.0) and a + b != 0.0
                    a, b = ax * dx + gx, ay * dy + gy
                if ok and not (a - b) * (e - f) > 0.0:
                    a = dx if (dx < vx) == (rw > 0.0) else vx
                    b = dy if (dy > vy) == (rw > 0.0) else vy
                    ok = (a - b > 0.0) == (rw > 0.0) and a - b != 0.0
                if ok:
                    qx = dx * p1x + gx * p2x
                    qy = dy * p1y + gy * p2y
                    if bounded == 0.0:
                        return (x + qx, y + qy, vx, vy, qx, qy,
                                (mx * (vx - dx) - cc * qx) / tau - fx,
                                (my * (vy - dy) - cc * qy) / tau - fy, 0), h
                    return _finish(c, x, y, dx, dy, fx, fy, vx, vy, qx, qy), h
        elif dx == 0.0 and dy == 0.0:
            if _in_octagon(c.static, fx, fy):
                return (x, y, 0.0, 0.0, 0.0, 0.0, -fx, -fy,
                        STUCK_X | STUCK_Y | STUCK_U | STUCK_W), h
        else:
            if dx == 0.0:
                d, s = 0, dy
            elif dy == 0.0:
                d, s = 1, dx
            elif ru == 0.0:
                d, s = 2, dx
            else:
                d, s = 3, dx
            ss = 1.0 if s > 0.0 else -1.0
            g, lam0, lam1 = _line_setup(c, d, ss, fx, fy)
            cap = c.static[d]
            if -cap <= lam0 + lam1 * s <= cap:
                k = 3 if d == 1 else (6 if d == 0 else 9)
                s1 = s * m[k] + g * m[k + 1]
                if ss * s1 > 0.0 and -cap <= lam0 + lam1 * s1 <= cap:
                    qs = s * m[k + 1] + g * m[k + 2]
                    a, b = _E[d]
                    return _finish(c, x, y, dx, dy, fx, fy, a * s1, b * s1, a * qs,
                                   b * qs), h
    vx, vy, qx, qy, _n, _piece = _advance(c, m, x, y, dx, dy, fx, fy, -1)
    return _finish(c, x, y, dx, dy, fx, fy, vx, vy, qx, qy), h


@kernel
def _finish(c: Coefficients, x: float, y: float, dx: float, dy: float, fx: float, fy: float,
            vx: float, vy: float, qx: float, qy: float) -> StepOutput:
    # End stops, flags and the mean friction over the step.
    nx, ny = x + qx, y + qy
    if nx <= c.x_min or nx >= c.x_max or ny <= c.y_min or ny >= c.y_max:
        nx, ny, vx, vy, qx, qy, limits = apply_travel_limits(c, x, y, vx, vy, qx, qy)
    else:
        limits = 0
    cc, tau = c.damping, c.time_step
    flags = ((vx == 0.0) * STUCK_X | (vy == 0.0) * STUCK_Y
             | (vx + vy == 0.0) * STUCK_U | (vx - vy == 0.0) * STUCK_W)
    return (nx, ny, vx, vy, qx, qy, (c.mass_x * (vx - dx) - cc * qx) / tau - fx,
            (c.mass_y * (vy - dy) - cc * qy) / tau - fy, flags | limits)


def step_pieces(c: Coefficients, x: float, y: float, dx: float, dy: float, fx: float,
                fy: float) -> list:
    """
    Return the pieces of one step between its events (for checks such as energy balance).

    :returns: list of (mode, duration [s], v at its start, v at its end, displacement),
        mode (0, signs) for slide, (1, group, sign, wall) for line, (2,) for rest
    """
    m = prepare(c)
    pieces: list = []
    count = 1
    while len(pieces) < count:
        _vx, _vy, _qx, _qy, count, piece = _advance(c, m, x, y, dx, dy, fx, fy, len(pieces))
        mode, duration, v0x, v0y, v1x, v1y, q0, q1 = piece
        kind = mode[0]
        legacy = ((REST,) if kind == REST else
                  ((SLIDE, mode[4]) if kind == SLIDE else (LINE, mode[1], mode[2], mode[3])))
        pieces.append((legacy, duration, (v0x, v0y), (v1x, v1y), (q0, q1)))
    return pieces


__all__ = ['factors', 'prepare', 'step', 'step_kernel', 'step_pieces']
