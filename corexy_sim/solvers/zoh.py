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

The exponential inside a step is computed from + - * / and ldexp only
(:func:`_exp`), so :func:`batch_step`, the same step vectorized over N devices,
computes the same bits with numpy.
"""

import math
from typing import Optional, Tuple

from corexy_sim.model.dynamics import BatchCoefficients, Coefficients
from corexy_sim.solvers.common import (apply_travel_limits, apply_travel_limits_batch, StepOutput,
                                       STUCK_U, STUCK_W, STUCK_X, STUCK_Y)
from corexy_sim.solvers.exact import solve_velocity, solve_velocity_batch
import numpy as np

#: Most events one step resolves; beyond it the step ends in the mode it is in.
MAX_EVENTS = 32
#: Most iterations of one root search (it converges in a handful).
MAX_ITERATIONS = 60

_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e+00
_SQRT_HALF = math.sqrt(0.5)

# Friction groups by index: 0 x = (1, 0), 1 y = (0, 1), 2 u = (1, 1), 3 w = (1, -1).
# Group d's line d . v = 0 is spanned by _E[d].
_E = ((0.0, 1.0), (1.0, 0.0), (1.0, -1.0), (1.0, 1.0))
SLIDE, LINE, REST = 0, 1, 2


# -- elementary functions from + - * / (the same bits in the batch) --------------------
# Polynomials are Taylor series in Horner form: e^r for |r| <= ln2 / 2 after range
# reduction (coefficients 1/k!, k = 13 ... 0), and phi1 / t = (e^z - 1) / z,
# phi2 / t^2 = (e^z - 1 - z) / z^2 for |z| < 0.1 (1/(k+1)!, 1/(k+2)!, k = 10 ... 0).

_EXP_COEF = tuple(1.0 / math.factorial(k) for k in range(13, -1, -1))
_Q1_COEF = tuple(1.0 / math.factorial(k + 1) for k in range(10, -1, -1))
_Q2_COEF = tuple(1.0 / math.factorial(k + 2) for k in range(10, -1, -1))
(_E13, _E12, _E11, _E10, _E9, _E8, _E7, _E6, _E5, _E4, _E3, _E2, _E1, _E0) = _EXP_COEF
(_A10, _A9, _A8, _A7, _A6, _A5, _A4, _A3, _A2, _A1, _A0) = _Q1_COEF
(_B10, _B9, _B8, _B7, _B6, _B5, _B4, _B3, _B2, _B1, _B0) = _Q2_COEF
_SERIES = 0.1


def _exp(z: float) -> float:
    """Return e**z (0.0 below -700), to about 1 ulp, from + - * / and ldexp."""
    if z < -700.0:
        return 0.0
    n = math.floor(z * _INV_LN2 + 0.5)
    return math.ldexp(_exp_reduced(z, n), int(n))


def _exp_reduced(z, n):
    # e**(z - n ln 2) by the Taylor polynomial, for floats and arrays alike: the
    # scalar and the batch paths run the very same operations, hence the same bits.
    r = (z - n * _LN2_HI) - n * _LN2_LO
    p = _E13 * r + _E12
    p = p * r + _E11
    p = p * r + _E10
    p = p * r + _E9
    p = p * r + _E8
    p = p * r + _E7
    p = p * r + _E6
    p = p * r + _E5
    p = p * r + _E4
    p = p * r + _E3
    p = p * r + _E2
    p = p * r + _E1
    p = p * r + _E0
    return p


def _log(v: float) -> float:
    """Return log(v) for v > 0, to about 1 ulp, from + - * / and frexp."""
    m, e = math.frexp(v)
    if m < _SQRT_HALF:
        m, e = m * 2.0, e - 1
    f = (m - 1.0) / (m + 1.0)
    s = f * f
    # 2 atanh(f) = 2 f (1 + s/3 + s^2/5 + ...), |f| <= 0.172: ten terms.
    p = 1.0 / 21.0 * s + 1.0 / 19.0
    p = p * s + 1.0 / 17.0
    p = p * s + 1.0 / 15.0
    p = p * s + 1.0 / 13.0
    p = p * s + 1.0 / 11.0
    p = p * s + 1.0 / 9.0
    p = p * s + 1.0 / 7.0
    p = p * s + 1.0 / 5.0
    p = p * s + 1.0 / 3.0
    p = p * s + 1.0 / 1.0
    return e * _LN2_HI + (e * _LN2_LO + 2.0 * f * p)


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
    e = _exp(z)
    return e, (e - 1.0) / a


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
    e = _exp(z)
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


# -- one group stuck: the line mode ----------------------------------------------------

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


def _slide_g(c: Coefficients, sg, fx: float, fy: float) -> Tuple[float, float]:
    """Return (g_x, g_y) [m/s^2] of the slide mode with rate signs sg = (x, y, u, w)."""
    kx, ky, ku, kw = c.kinetic
    sx, sy, su, sw = sg
    return ((fx - (sx * kx + su * ku + sw * kw)) / c.mass_x,
            (fy - (sy * ky + su * ku - sw * kw)) / c.mass_y)


def _sgn(v: float) -> float:
    return 1.0 if v > 0.0 else -1.0


def _in_octagon(cs, fx: float, fy: float) -> bool:
    # The holding octagon's facets (the exact solver's origin test at tau = 1).
    cx, cy, cu, cw = cs
    return (abs(fy) <= cy + cu + cw and abs(fx) <= cx + cu + cw
            and abs(fy - fx) <= cx + cy + 2.0 * cw and abs(fx + fy) <= cx + cy + 2.0 * cu)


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
        return (REST,)
    mx, my = c.mass_x, c.mass_y
    zx, zy = solve_velocity(mx, my, 1.0, fx / mx, fy / my, cs[0], cs[1], cs[2], cs[3])
    if zx == 0.0 and zy == 0.0:
        return (REST,)
    if zx == 0.0:
        mode = (LINE, 0, _sgn(zy))
    elif zy == 0.0:
        mode = (LINE, 1, _sgn(zx))
    elif zx + zy == 0.0:
        mode = (LINE, 2, _sgn(zx))
    elif zx - zy == 0.0:
        mode = (LINE, 3, _sgn(zx))
    else:
        mode = (SLIDE, (_sgn(zx), _sgn(zy), _sgn(zx + zy), _sgn(zx - zy)))
    kx, ky, ku, kw = c.kinetic
    for _ in range(6):
        if mode[0] == LINE:
            _, d, ss = mode
            g, lam, _l1 = _line_setup(c, d, ss, fx, fy)
            if abs(lam) > cs[d]:
                sg = _line_signs(d, ss)
                sg[d] = -_sgn(lam)
                mode = (SLIDE, tuple(sg))
                continue
            if not g * ss > 0.0:
                return (REST,)
            break
        sg = mode[1]
        gx, gy = _slide_g(c, sg, fx, fy)
        rates = (gx, gy, gx + gy, gx - gy)
        bad = [d for d in range(4) if not sg[d] * rates[d] > 0.0]
        if not bad:
            break
        d = bad[0]
        mode = (LINE, d, sg[1] if d == 0 else sg[0])
    else:
        return (REST,)
    return _blocked(c, mode, fx, fy, wall_x, wall_y)


def _line_signs(d: int, ss: float) -> list:
    # The rate signs of every group when the collar moves along group d's line with sign ss.
    ex, ey = _E[d]
    return [_sgn(ex) * ss if ex != 0.0 else 0.0, _sgn(ey) * ss if ey != 0.0 else 0.0,
            (ss if ex + ey > 0.0 else -ss) if ex + ey != 0.0 else 0.0,
            (ss if ex - ey > 0.0 else -ss) if ex - ey != 0.0 else 0.0]


def _blocked(c: Coefficients, mode, fx: float, fy: float, wall_x: float, wall_y: float):
    # An end stop in contact holds the collar against motion into it: the motion left
    # is along the free axis (a 1-D breakaway test, static capacities), or none.
    if wall_x == 0.0 and wall_y == 0.0:
        return mode
    if mode[0] == SLIDE:
        mvx, mvy = mode[1][0], mode[1][1]
    else:
        ex, ey = _E[mode[1]]
        mvx, mvy = ex * mode[2], ey * mode[2]
    into_x = wall_x != 0.0 and mvx * wall_x > 0.0
    into_y = wall_y != 0.0 and mvy * wall_y > 0.0
    if into_x and into_y:
        return (REST,)
    cx, cy, cu, cw = c.static
    if into_x:
        return (LINE, 0, _sgn(fy), True) if abs(fy) > cy + cu + cw else (REST,)
    if into_y:
        return (LINE, 1, _sgn(fx), True) if abs(fx) > cx + cu + cw else (REST,)
    return mode


def _moving(c: Coefficients, vx: float, vy: float, fx: float, fy: float, wall_x: float,
            wall_y: float, slip: int = -1):
    """
    Return the mode of a moving collar; at most one group has a rate of exactly 0.0.

    That group sticks if the force holding it is within its static capacity
    (unless ``slip`` names it: its capacity was just reached), otherwise it
    passes through zero (the stiction rule).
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
        return (SLIDE, (_sgn(vx), _sgn(vy), _sgn(vx + vy), _sgn(vx - vy)))
    ss = _sgn(s)
    _g, lam0, lam1 = _line_setup(c, d, ss, fx, fy)
    lam = lam0 + lam1 * s
    wall = (d == 0 and wall_x != 0.0) or (d == 1 and wall_y != 0.0)
    if slip != d and abs(lam) <= c.static[d]:
        return (LINE, d, ss, False)
    sg = _line_signs(d, ss)
    sg[d] = -_sgn(lam)
    if wall and sg[d] == (wall_x if d == 0 else wall_y):
        return (LINE, d, ss, True)
    return (SLIDE, tuple(sg))


# -- event times ------------------------------------------------------------------------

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
            t = _log(w) * u / (w - 1.0) / a
    return t if 0.0 <= t < left else (0.0 if t < 0.0 else left)


def _rate(mux, muy, vx0, gx, ax, vy0, gy, ay, t):
    # mu . v(t), its time derivative and the size of its terms (its rounding scale).
    ex, p1x = _exp_phi1(ax, t)
    ey, p1y = _exp_phi1(ay, t)
    a, b, e, f = mux * vx0 * ex, mux * gx * p1x, muy * vy0 * ey, muy * gy * p1y
    return ((a + b) + (e + f), mux * (ax * vx0 + gx) * ex + muy * (ay * vy0 + gy) * ey,
            abs(a) + abs(b) + abs(e) + abs(f))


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
            ts = _log(-by / bx) / (ax - ay)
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

def _advance(c: Coefficients, fac: tuple, x: float, y: float, dx: float, dy: float,
             fx: float, fy: float, pieces: Optional[list] = None):
    """
    Integrate one step through its events; return (vx, vy, qx, qy) at its end.

    :param pieces: if a list, every piece (mode, duration, v0, v1, q) is appended to it
    """
    tau = c.time_step
    wall_x = -1.0 if x <= c.x_min else (1.0 if x >= c.x_max else 0.0)
    wall_y = -1.0 if y <= c.y_min else (1.0 if y >= c.y_max else 0.0)
    if dx == 0.0 and dy == 0.0:
        mode = _from_rest(c, fx, fy, wall_x, wall_y)
    else:
        mode = _moving(c, dx, dy, fx, fy, wall_x, wall_y)
    ax, ay, al = fac[0], fac[1], fac[2]
    vx, vy, qx, qy = dx, dy, 0.0, 0.0
    left = tau
    for n_event in range(MAX_EVENTS + 1):
        if mode[0] == REST:
            if pieces is not None:
                pieces.append((mode, left, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)))
            return 0.0, 0.0, qx, qy
        events = n_event < MAX_EVENTS
        if mode[0] == SLIDE:
            sg = mode[1]
            gx, gy = _slide_g(c, sg, fx, fy)
            if left == tau:
                ex, p1x, p2x, ey, p1y, p2y = fac[3:9]
            else:
                ex, p1x, p2x = _phi(ax, left)
                ey, p1y, p2y = _phi(ay, left)
            v1x, v1y = vx * ex + gx * p1x, vy * ey + gy * p1y
            best, kind = left, -1
            if events and not sg[0] * v1x > 0.0:
                best, kind = _time_to(vx, gx, ax, 0.0, left), 0
            if events and not sg[1] * v1y > 0.0:
                t = _time_to(vy, gy, ay, 0.0, left)
                if t < best or kind < 0:
                    best, kind = t, 1
            for d, muy in ((2, 1.0), (3, -1.0)):
                if events:
                    s = sg[d]
                    t = _first_zero(s, s * muy, vx, gx, ax, vy, gy, ay, left, ex, ey,
                                    s * (v1x + muy * v1y))
                    if t >= 0.0 and (t < best or kind < 0):
                        best, kind = t, d
            if kind < 0:
                q = (vx * p1x + gx * p2x, vy * p1y + gy * p2y)
                if pieces is not None:
                    pieces.append((mode, left, (vx, vy), (v1x, v1y), q))
                return v1x, v1y, qx + q[0], qy + q[1]
            ex, p1x, p2x = _phi(ax, best)
            ey, p1y, p2y = _phi(ay, best)
            nvx, nvy = vx * ex + gx * p1x, vy * ey + gy * p1y
            q = (vx * p1x + gx * p2x, vy * p1y + gy * p2y)
            # Put the velocity exactly on the line of the group whose rate reached zero.
            if kind == 0:
                nvx = 0.0
            elif kind == 1:
                nvy = 0.0
            elif kind == 2:
                nvy = -nvx
            else:
                nvy = nvx
        else:
            d, ss = mode[1], mode[2]
            wall = len(mode) > 3 and mode[3]
            g, lam0, lam1 = _line_setup(c, d, ss, fx, fy)
            s0 = vy if d == 0 else vx
            a = ay if d == 0 else (ax if d == 1 else al)
            if left == tau:
                k = 3 if d == 1 else (6 if d == 0 else 9)
                e, p1, p2 = fac[k], fac[k + 1], fac[k + 2]
            else:
                e, p1, p2 = _phi(a, left)
            s1 = s0 * e + g * p1
            best, kind = left, -1
            if events and not ss * s1 > 0.0:
                best, kind = _time_to(s0, g, a, 0.0, left), 'stop'
            if events and lam1 != 0.0 and not wall:
                cap = c.static[d]
                lam_end = lam0 + lam1 * s1
                if lam_end > cap or lam_end < -cap:
                    lim = cap if lam_end > cap else -cap
                    t = _time_to(s0, g, a, (lim - lam0) / lam1, left)
                    if t < best or kind == -1:
                        best, kind = t, 'slip'
            ex_, ey_ = _E[d]
            if kind == -1:
                qs = s0 * p1 + g * p2
                nvx, nvy, q = ex_ * s1, ey_ * s1, (ex_ * qs, ey_ * qs)
                if pieces is not None:
                    pieces.append((mode, left, (vx, vy), (nvx, nvy), q))
                return nvx, nvy, qx + q[0], qy + q[1]
            e, p1, p2 = _phi(a, best)
            sn = 0.0 if kind == 'stop' else s0 * e + g * p1
            qs = s0 * p1 + g * p2
            nvx, nvy, q = ex_ * sn, ey_ * sn, (ex_ * qs, ey_ * qs)
        if pieces is not None:
            pieces.append((mode, best, (vx, vy), (nvx, nvy), q))
        vx, vy, qx, qy = nvx, nvy, qx + q[0], qy + q[1]
        left = left - best
        if vx == 0.0 and vy == 0.0:
            mode = _from_rest(c, fx, fy, wall_x, wall_y)
        else:
            mode = _moving(c, vx, vy, fx, fy, wall_x, wall_y,
                           slip=mode[1] if kind == 'slip' else -1)
    raise AssertionError('unreachable')  # pragma: no cover


def step(c: Coefficients, x: float, y: float, dx: float, dy: float, fx: float, fy: float,
         memory: Optional[tuple] = None) -> Tuple[StepOutput, tuple]:
    """
    Advance one step of length ``c.time_step`` exactly (zero-order hold on the input).

    :param c: :class:`corexy_sim.model.dynamics.Coefficients`
    :param x: collar x at the start of the step [m] (likewise y)
    :param dx: collar x velocity [m/s] (likewise dy)
    :param fx: generalized input v_x = (B v)_1 [N m], held over the step (likewise fy)
    :param memory: what the previous step returned (c and its :func:`factors`), or None
    :returns: (a :data:`corexy_sim.solvers.common.StepOutput`, the memory); friction_x,
        friction_y are the mean generalized friction (and end-stop) force over the step
    """
    if memory is None or memory[0] is not c:
        memory = _memory(c)
    _, bounded, mx, my, cc, tau, ax, ay, ex, p1x, p2x, ey, p1y, p2y, fac = memory
    if not bounded or (c.x_min < x < c.x_max and c.y_min < y < c.y_max):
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
                    if not bounded:
                        return (x + qx, y + qy, vx, vy, qx, qy,
                                (mx * (vx - dx) - cc * qx) / tau - fx,
                                (my * (vy - dy) - cc * qy) / tau - fy, 0), memory
                    return _finish(c, x, y, dx, dy, fx, fy, vx, vy, qx, qy), memory
        elif dx == 0.0 and dy == 0.0:
            if _in_octagon(c.static, fx, fy):
                return (x, y, 0.0, 0.0, 0.0, 0.0, -fx, -fy,
                        STUCK_X | STUCK_Y | STUCK_U | STUCK_W), memory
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
                s1 = s * fac[k] + g * fac[k + 1]
                if ss * s1 > 0.0 and -cap <= lam0 + lam1 * s1 <= cap:
                    qs = s * fac[k + 1] + g * fac[k + 2]
                    a, b = _E[d]
                    return _finish(c, x, y, dx, dy, fx, fy, a * s1, b * s1, a * qs,
                                   b * qs), memory
    vx, vy, qx, qy = _advance(c, fac, x, y, dx, dy, fx, fy)
    return _finish(c, x, y, dx, dy, fx, fy, vx, vy, qx, qy), memory


def _memory(c: Coefficients) -> tuple:
    # What every step reads, unpacked at once: c, any finite travel limit, M, C, T,
    # the x and y decay rates and step factors, and all the factors.
    fac = factors(c)
    bounded = (c.x_min > -math.inf or c.x_max < math.inf or c.y_min > -math.inf
               or c.y_max < math.inf)
    return (c, bounded, c.mass_x, c.mass_y, c.damping, c.time_step) + fac[0:2] + fac[3:9] + (fac,)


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
        mode (0,) + signs for slide, (1, group, sign, wall) for line, (2,) for rest
    """
    pieces: list = []
    _advance(c, factors(c), x, y, dx, dy, fx, fy, pieces)
    return pieces


# -- the same, vectorized over N devices (BatchDevices) ------------------------------
#
# Every function below mirrors the scalar one of the same name (without _batch)
# expression by expression, branches becoming masks, so a batch of one reproduces
# the scalar step to the last bit.  The event-free step runs on every device; the
# devices with an event (or a mode decision) go on together, as a shrinking subset,
# through the same event loop; the root searches iterate until each device's own
# stopping rule holds, converged devices frozen.  No Python loop runs over devices.

_EX = np.array([0.0, 1.0, 1.0, 1.0])
_EY = np.array([1.0, 0.0, -1.0, 1.0])
# _line_signs as a table: row d, the rate signs (x, y, u, w) per unit ss.
_LINE_SIGNS = np.array([[0.0, 1.0, 1.0, -1.0], [1.0, 0.0, 1.0, 1.0],
                        [1.0, -1.0, 0.0, 1.0], [1.0, 1.0, 1.0, 0.0]])
_STOP, _SLIP = 4, 5


def _sgn_batch(v):
    return np.where(v > 0.0, 1.0, -1.0)


def _exp_batch(z):
    zc = np.maximum(z, -700.0)
    n = np.floor(zc * _INV_LN2 + 0.5)
    return np.where(z < -700.0, 0.0, np.ldexp(_exp_reduced(zc, n), n.astype(np.int32)))


def _log_batch(v):
    m, e = np.frexp(v)
    small = m < _SQRT_HALF
    m = np.where(small, m * 2.0, m)
    e = np.where(small, e - 1, e)
    f = (m - 1.0) / (m + 1.0)
    s = f * f
    p = 1.0 / 21.0 * s + 1.0 / 19.0
    p = p * s + 1.0 / 17.0
    p = p * s + 1.0 / 15.0
    p = p * s + 1.0 / 13.0
    p = p * s + 1.0 / 11.0
    p = p * s + 1.0 / 9.0
    p = p * s + 1.0 / 7.0
    p = p * s + 1.0 / 5.0
    p = p * s + 1.0 / 3.0
    p = p * s + 1.0 / 1.0
    return e * _LN2_HI + (e * _LN2_LO + 2.0 * f * p)


def _q1_batch(z):
    return ((((((((((_A10 * z + _A9) * z + _A8) * z + _A7) * z + _A6) * z + _A5) * z + _A4)
              * z + _A3) * z + _A2) * z + _A1) * z + _A0)


def _exp_phi1_batch(a, t):
    z = a * t
    series = (-_SERIES < z) & (z < _SERIES)
    if series.all():
        q1 = _q1_batch(z)
        return 1.0 + z * q1, t * q1
    e = _exp_batch(z)
    with np.errstate(divide='ignore', invalid='ignore'):
        p1 = (e - 1.0) / a
    if not series.any():
        return e, p1
    q1 = _q1_batch(z)
    return np.where(series, 1.0 + z * q1, e), np.where(series, t * q1, p1)


def _q2_batch(z):
    q2 = _B10 * z + _B9
    q2 = q2 * z + _B8
    q2 = q2 * z + _B7
    q2 = q2 * z + _B6
    q2 = q2 * z + _B5
    q2 = q2 * z + _B4
    q2 = q2 * z + _B3
    q2 = q2 * z + _B2
    q2 = q2 * z + _B1
    return q2 * z + _B0


def _phi_batch(a, t):
    # Each branch only where some device takes it (the values are the same either way).
    z = a * t
    series = (-_SERIES < z) & (z < _SERIES)
    if series.all():
        q1 = _q1_batch(z)
        return 1.0 + z * q1, t * q1, t * t * _q2_batch(z)
    e = _exp_batch(z)
    with np.errstate(divide='ignore', invalid='ignore'):
        p1 = (e - 1.0) / a
        p2 = (p1 - t) / a
    if not series.any():
        return e, p1, p2
    q1 = _q1_batch(z)
    return (np.where(series, 1.0 + z * q1, e), np.where(series, t * q1, p1),
            np.where(series, t * t * _q2_batch(z), p2))


def factors_batch(c: BatchCoefficients) -> tuple:
    """Vectorized :func:`factors`: a tuple of twelve (N,) arrays."""
    mx, my, cc, tau = c.mass_x, c.mass_y, c.damping, c.time_step
    ax, ay, al = cc / mx, cc / my, 2.0 * cc / (mx + my)
    return (ax, ay, al) + _phi_batch(ax, tau) + _phi_batch(ay, tau) + _phi_batch(al, tau)


class _Sub:
    """The constants of a subset of devices (the fields the event loop reads)."""

    def __init__(self, c: BatchCoefficients, idx: np.ndarray):
        self.mass_x, self.mass_y = c.mass_x[idx], c.mass_y[idx]
        self.damping, self.time_step = c.damping[idx], c.time_step[idx]
        self.static = tuple(a[idx] for a in c.static)
        self.kinetic = tuple(a[idx] for a in c.kinetic)


def _line_setup_batch(c, d, ss, fx, fy):
    mx, my, cc = c.mass_x, c.mass_y, c.damping
    kx, ky, ku, kw = c.kinetic
    with np.errstate(divide='ignore', invalid='ignore'):
        dm = 1.0 / mx + 1.0 / my
        lam1 = -cc * (1.0 / mx - 1.0 / my) / dm
        g = np.where(d == 0, (fy - ss * (ky + ku + kw)) / my,
                     np.where(d == 1, (fx - ss * (kx + ku + kw)) / mx,
                              np.where(d == 2, (fx - fy - ss * (kx + ky + 2.0 * kw)) / (mx + my),
                                       (fx + fy - ss * (kx + ky + 2.0 * ku)) / (mx + my))))
        lam0 = np.where(d == 0, ss * (ku - kw) - fx,
                        np.where(d == 1, ss * (ku - kw) - fy,
                                 np.where(d == 2,
                                          -((fx - ss * (kx + kw)) / mx
                                            + (fy + ss * (ky + kw)) / my) / dm,
                                          -((fx - ss * (kx + ku)) / mx
                                            - (fy - ss * (ky + ku)) / my) / dm)))
    return g, lam0, np.where(d < 2, 0.0, lam1)


def _slide_g_batch(c, sg, fx, fy):
    kx, ky, ku, kw = c.kinetic
    sx, sy, su, sw = sg
    return ((fx - (sx * kx + su * ku + sw * kw)) / c.mass_x,
            (fy - (sy * ky + su * ku - sw * kw)) / c.mass_y)


def _in_octagon_batch(cs, fx, fy):
    cx, cy, cu, cw = cs
    return ((np.abs(fy) <= cy + cu + cw) & (np.abs(fx) <= cx + cu + cw)
            & (np.abs(fy - fx) <= cx + cy + 2.0 * cw) & (np.abs(fx + fy) <= cx + cy + 2.0 * cu))


def _pick_batch(cols, d):
    # cols[d][i] for each device i.
    return np.choose(d, cols)


class _Mode:
    """Per-device mode arrays: kind, line group d, line sign ss, slide signs sg, wall flag."""

    def __init__(self, n):
        self.kind = np.full(n, REST, dtype=np.int64)
        self.d = np.zeros(n, dtype=np.int64)
        self.ss = np.ones(n)
        self.sg = [np.ones(n) for _ in range(4)]
        self.wall = np.zeros(n, dtype=bool)

    def set_line(self, m, d, ss, wall):
        self.kind = np.where(m, LINE, self.kind)
        self.d = np.where(m, d, self.d)
        self.ss = np.where(m, ss, self.ss)
        self.wall = np.where(m, wall, self.wall)

    def set_slide(self, m, sg):
        self.kind = np.where(m, SLIDE, self.kind)
        self.sg = [np.where(m, s, o) for s, o in zip(sg, self.sg)]

    def set_rest(self, m):
        self.kind = np.where(m, REST, self.kind)

    def take(self, m, other):
        # Devices m take ``other``'s mode.
        self.kind = np.where(m, other.kind, self.kind)
        self.d = np.where(m, other.d, self.d)
        self.ss = np.where(m, other.ss, self.ss)
        self.wall = np.where(m, other.wall, self.wall)
        self.sg = [np.where(m, s, o) for s, o in zip(other.sg, self.sg)]


def _line_signs_batch(d, ss):
    return [_LINE_SIGNS[d, k] * ss for k in range(4)]


def _blocked_batch(c, mode, m, fx, fy, wall_x, wall_y):
    # Devices m (not at rest) keep their mode unless it runs into an end stop in contact.
    ex, ey = _EX[mode.d], _EY[mode.d]
    slide = mode.kind == SLIDE
    mvx = np.where(slide, mode.sg[0], ex * mode.ss)
    mvy = np.where(slide, mode.sg[1], ey * mode.ss)
    into_x = (wall_x != 0.0) & (mvx * wall_x > 0.0)
    into_y = (wall_y != 0.0) & (mvy * wall_y > 0.0)
    walls = m & ((wall_x != 0.0) | (wall_y != 0.0))
    cx, cy, cu, cw = c.static
    both = walls & into_x & into_y
    only_x = walls & into_x & ~into_y
    only_y = walls & into_y & ~into_x
    mode.set_rest(both)
    go_x = only_x & (np.abs(fy) > cy + cu + cw)
    go_y = only_y & (np.abs(fx) > cx + cu + cw)
    mode.set_line(go_x, 0, _sgn_batch(fy), True)
    mode.set_line(go_y, 1, _sgn_batch(fx), True)
    mode.set_rest((only_x & ~go_x) | (only_y & ~go_y))


def _from_rest_batch(c, m, fx, fy, wall_x, wall_y, mode):
    """Set the mode of devices m (at rest) as _from_rest does."""
    cs = c.static
    mx, my = c.mass_x, c.mass_y
    held = m & _in_octagon_batch(cs, fx, fy)
    mode.set_rest(held)
    go = m & ~held
    if not go.any():
        return
    zx = np.zeros_like(fx)
    zy = np.zeros_like(fx)
    gi = np.flatnonzero(go)
    sx, sy = solve_velocity_batch(mx[gi], my[gi], np.ones(gi.size), fx[gi] / mx[gi],
                                  fy[gi] / my[gi], *(a[gi] for a in cs))
    zx[gi], zy[gi] = sx, sy
    origin = go & (zx == 0.0) & (zy == 0.0)
    mode.set_rest(origin)
    go &= ~origin
    on = [zx == 0.0, zy == 0.0, zx + zy == 0.0, zx - zy == 0.0]
    d = np.where(on[0], 0, np.where(on[1], 1, np.where(on[2], 2, 3)))
    line = go & (on[0] | on[1] | on[2] | on[3])
    mode.set_line(line, d, np.where(d == 0, _sgn_batch(zy), _sgn_batch(zx)), False)
    mode.set_slide(go & ~line, [_sgn_batch(zx), _sgn_batch(zy), _sgn_batch(zx + zy),
                                _sgn_batch(zx - zy)])
    settling = go.copy()
    for _ in range(6):
        if not settling.any():
            break
        ln = settling & (mode.kind == LINE)
        sl = settling & (mode.kind == SLIDE)
        # Line modes: the holding force with kinetic friction on the moving groups.
        g, lam, _l1 = _line_setup_batch(c, mode.d, mode.ss, fx, fy)
        over = ln & (np.abs(lam) > _pick_batch(cs, mode.d))
        lsg = _line_signs_batch(mode.d, mode.ss)
        nsg = -_sgn_batch(lam)
        lsg = [np.where(mode.d == k, nsg, lsg[k]) for k in range(4)]
        inconsistent = ln & ~over & ~(g * mode.ss > 0.0)
        settled = ln & ~over & ~inconsistent
        # Slide modes: every sliding group's acceleration keeps its sign.
        gx, gy = _slide_g_batch(c, mode.sg, fx, fy)
        rates = (gx, gy, gx + gy, gx - gy)
        bad = [~(mode.sg[k] * rates[k] > 0.0) for k in range(4)]
        any_bad = bad[0] | bad[1] | bad[2] | bad[3]
        first = np.where(bad[0], 0, np.where(bad[1], 1, np.where(bad[2], 2, 3)))
        to_line = sl & any_bad
        new_ss = np.where(first == 0, mode.sg[1], mode.sg[0])
        settled |= sl & ~any_bad
        mode.set_slide(over, lsg)
        mode.set_line(to_line, first, new_ss, False)
        mode.set_rest(inconsistent)
        settling &= ~(settled | inconsistent)
    mode.set_rest(settling)
    _blocked_batch(c, mode, go & ~settling & (mode.kind != REST), fx, fy, wall_x, wall_y)


def _moving_batch(c, m, vx, vy, fx, fy, wall_x, wall_y, slip, mode):
    """Set the mode of devices m (moving) as _moving does."""
    if not m.any():
        return
    on = [vx == 0.0, vy == 0.0, vx + vy == 0.0, vx - vy == 0.0]
    anyz = on[0] | on[1] | on[2] | on[3]
    mode.set_slide(m & ~anyz, [_sgn_batch(vx), _sgn_batch(vy), _sgn_batch(vx + vy),
                               _sgn_batch(vx - vy)])
    lm = m & anyz
    if not lm.any():
        return
    d = np.where(on[0], 0, np.where(on[1], 1, np.where(on[2], 2, 3)))
    s = np.where(d == 0, vy, vx)
    ss = _sgn_batch(s)
    _g, lam0, lam1 = _line_setup_batch(c, d, ss, fx, fy)
    lam = lam0 + lam1 * s
    wall = ((d == 0) & (wall_x != 0.0)) | ((d == 1) & (wall_y != 0.0))
    hold = lm & (slip != d) & (np.abs(lam) <= _pick_batch(c.static, d))
    mode.set_line(hold, d, ss, False)
    sg = _line_signs_batch(d, ss)
    nsg = -_sgn_batch(lam)
    sg = [np.where(d == k, nsg, sg[k]) for k in range(4)]
    into = lm & ~hold & wall & (nsg == np.where(d == 0, wall_x, wall_y))
    mode.set_line(into, d, ss, True)
    mode.set_slide(lm & ~hold & ~into, sg)


def _time_to_batch(y0, g, a, target, left):
    with np.errstate(divide='ignore', invalid='ignore'):
        t0 = (target - y0) / g
        u = a * (target - y0) / (a * y0 + g)
        w = 1.0 + u
        pos = w > 0.0
        tl = np.where(pos, np.where(w == 1.0, u / a,
                                    _log_batch(np.where(pos, w, 1.0)) * u / (w - 1.0) / a), left)
    t = np.where(a == 0.0, t0, tl)
    return np.where((0.0 <= t) & (t < left), t, np.where(t < 0.0, 0.0, left))


def _rate_batch(mux, muy, vx0, gx, ax, vy0, gy, ay, t):
    ex, p1x = _exp_phi1_batch(ax, t)
    ey, p1y = _exp_phi1_batch(ay, t)
    a, b, e, f = mux * vx0 * ex, mux * gx * p1x, muy * vy0 * ey, muy * gy * p1y
    return ((a + b) + (e + f), mux * (ax * vx0 + gx) * ex + muy * (ay * vy0 + gy) * ey,
            np.abs(a) + np.abs(b) + np.abs(e) + np.abs(f))


def _root_batch(mux, muy, vx0, gx, ax, vy0, gy, ay, lo, flo, hi, fhi):
    at_lo = ~(flo > 0.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.where(at_lo, lo, lo + (hi - lo) * (flo / (flo - fhi)))
    out = np.where(at_lo, lo, hi)
    active = ~at_lo
    if not active.any():
        return out
    for _ in range(MAX_ITERATIONS):
        f, df, size = _rate_batch(mux, muy, vx0, gx, ax, vy0, gy, ay, t)
        pos = f > 0.0
        lo = np.where(active & pos, t, lo)
        hi = np.where(active & ~pos, t, hi)
        with np.errstate(divide='ignore', invalid='ignore'):
            nt = np.where(df != 0.0, t - f / df, lo)
        nt = np.where((lo <= nt) & (nt <= hi), nt, 0.5 * (lo + hi))
        tol = 1e-15 * nt
        step = nt - t
        done = active & (((-tol <= step) & (step <= tol)) | (hi - lo <= 1e-15 * hi)
                         | ((-4e-16 * size <= f) & (f <= 4e-16 * size)))
        out = np.where(done, nt, out)
        active &= ~done
        if not active.any():
            return out
        t = np.where(active, nt, t)
    return np.where(active, hi, out)


def _first_zero_batch(mux, muy, vx0, gx, ax, vy0, gy, ay, left, ex, ey, f_end):
    bx, by = mux * (ax * vx0 + gx), muy * (ay * vy0 + gy)
    cand = (ax != ay) & (bx != 0.0) & (by != 0.0)
    d0, d1 = bx + by, bx * ex + by * ey
    cand &= ((d0 < 0.0) & (0.0 < d1)) | ((d1 < 0.0) & (0.0 < d0))
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.where(cand, -by / bx, 1.0)
        ts = _log_batch(ratio) / (ax - ay)
    ext = cand & (0.0 < ts) & (ts < left)
    ts = np.where(ext, ts, left)
    fs, _, _ = _rate_batch(mux, muy, vx0, gx, ax, vy0, gy, ay, ts)
    f0 = mux * vx0 + muy * vy0
    fall = d0 < 0.0
    released = ~(f0 > 0.0)
    skip = released & ((ext & fall) | ~ext)
    need = ~skip & ((ext & fall & (fs <= 0.0)) | (ext & ~fall & (f_end <= 0.0))
                    | (~ext & (f_end <= 0.0)))
    out = np.where(skip & ~(f_end > 0.0), left, -1.0)
    if need.any():
        i = np.flatnonzero(need)
        lo = np.where(ext & ~fall, ts, 0.0)[i]
        flo = np.where(ext & ~fall, fs, f0)[i]
        hi = np.where(ext & fall, ts, left)[i]
        fhi = np.where(ext & fall, fs, f_end)[i]
        out[i] = _root_batch(mux[i], muy[i], vx0[i], gx[i], ax[i], vy0[i], gy[i], ay[i], lo,
                             flo, hi, fhi)
    return out


def _advance_batch(c, fac, x, y, dx, dy, fx, fy, xmin, xmax, ymin, ymax):
    """Vectorized _advance on a subset (every argument shape (K,))."""
    n = dx.shape[0]
    tau = c.time_step
    wall_x = np.where(x <= xmin, -1.0, np.where(x >= xmax, 1.0, 0.0))
    wall_y = np.where(y <= ymin, -1.0, np.where(y >= ymax, 1.0, 0.0))
    mode = _Mode(n)
    rest0 = (dx == 0.0) & (dy == 0.0)
    _from_rest_batch(c, rest0, fx, fy, wall_x, wall_y, mode)
    _moving_batch(c, ~rest0, dx, dy, fx, fy, wall_x, wall_y, np.full(n, -1), mode)
    ax, ay, al = fac[0], fac[1], fac[2]
    vx, vy = dx.copy(), dy.copy()
    qx, qy = np.zeros(n), np.zeros(n)
    left = tau.copy()
    out_vx, out_vy = np.zeros(n), np.zeros(n)
    out_qx, out_qy = np.zeros(n), np.zeros(n)
    active = np.ones(n, dtype=bool)
    for n_event in range(MAX_EVENTS + 1):
        rest = active & (mode.kind == REST)
        out_vx, out_vy = np.where(rest, 0.0, out_vx), np.where(rest, 0.0, out_vy)
        out_qx, out_qy = np.where(rest, qx, out_qx), np.where(rest, qy, out_qy)
        active &= ~rest
        if not active.any():
            break
        events = n_event < MAX_EVENTS
        full = left == tau
        slide = active & (mode.kind == SLIDE)
        line = active & (mode.kind == LINE)
        no = np.zeros(n, dtype=bool)
        zero = np.zeros(n)
        s_done = s_ev = l_done = l_ev = no
        v1x = v1y = snvx = snvy = s1 = qs_full = sn = qs = zero
        sfin_q = sq = (zero, zero)
        best = lbest = left
        lkind = np.full(n, -1)
        d = mode.d
        # Slide pieces (skipped when no device slides: the values are the same).
        if slide.any():
            sg = mode.sg
            gx, gy = _slide_g_batch(c, sg, fx, fy)
            pex, pp1x, pp2x = _phi_batch(ax, left)
            pey, pp1y, pp2y = _phi_batch(ay, left)
            ex = np.where(full, fac[3], pex)
            p1x = np.where(full, fac[4], pp1x)
            p2x = np.where(full, fac[5], pp2x)
            ey = np.where(full, fac[6], pey)
            p1y = np.where(full, fac[7], pp1y)
            p2y = np.where(full, fac[8], pp2y)
            v1x, v1y = vx * ex + gx * p1x, vy * ey + gy * p1y
            best = left.copy()
            kind = np.full(n, -1)
            if events:
                ev = slide & ~(sg[0] * v1x > 0.0)
                if ev.any():
                    best = np.where(ev, _time_to_batch(vx, gx, ax, 0.0, left), best)
                    kind = np.where(ev, 0, kind)
                ev = slide & ~(sg[1] * v1y > 0.0)
                if ev.any():
                    t = _time_to_batch(vy, gy, ay, 0.0, left)
                    take = ev & ((t < best) | (kind < 0))
                    best, kind = np.where(take, t, best), np.where(take, 1, kind)
                si = np.flatnonzero(slide)
                for d, muy in ((2, 1.0), (3, -1.0)):
                    if si.size:
                        s = sg[d][si]
                        t = np.full(n, -1.0)
                        t[si] = _first_zero_batch(s, s * muy, vx[si], gx[si], ax[si], vy[si],
                                                  gy[si], ay[si], left[si], ex[si], ey[si],
                                                  s * (v1x[si] + muy * v1y[si]))
                        take = slide & (t >= 0.0) & ((t < best) | (kind < 0))
                        best, kind = np.where(take, t, best), np.where(take, d, kind)
            s_done = slide & (kind < 0)
            s_ev = slide & (kind >= 0)
            bex, bp1x, bp2x = _phi_batch(ax, best)
            bey, bp1y, bp2y = _phi_batch(ay, best)
            sfin_q = (vx * p1x + gx * p2x, vy * p1y + gy * p2y)
            snvx, snvy = vx * bex + gx * bp1x, vy * bey + gy * bp1y
            sq = (vx * bp1x + gx * bp2x, vy * bp1y + gy * bp2y)
            snvx = np.where(kind == 0, 0.0, snvx)
            snvy = np.where(kind == 1, 0.0, np.where(kind == 2, -snvx,
                                                     np.where(kind == 3, snvx, snvy)))
        # Line pieces.
        if line.any():
            d, ss = mode.d, mode.ss
            g, lam0, lam1 = _line_setup_batch(c, d, ss, fx, fy)
            s0 = np.where(d == 0, vy, vx)
            a = np.where(d == 0, ay, np.where(d == 1, ax, al))
            pe, pp1, pp2 = _phi_batch(a, left)
            fe = np.where(d == 1, fac[3], np.where(d == 0, fac[6], fac[9]))
            fp1 = np.where(d == 1, fac[4], np.where(d == 0, fac[7], fac[10]))
            fp2 = np.where(d == 1, fac[5], np.where(d == 0, fac[8], fac[11]))
            e = np.where(full, fe, pe)
            p1 = np.where(full, fp1, pp1)
            p2 = np.where(full, fp2, pp2)
            s1 = s0 * e + g * p1
            lbest = left.copy()
            lkind = np.full(n, -1)
            if events:
                ev = line & ~(ss * s1 > 0.0)
                if ev.any():
                    lbest = np.where(ev, _time_to_batch(s0, g, a, 0.0, left), lbest)
                    lkind = np.where(ev, _STOP, lkind)
                cap = _pick_batch(c.static, d)
                lam_end = lam0 + lam1 * s1
                ev = line & (lam1 != 0.0) & ~mode.wall & ((lam_end > cap) | (lam_end < -cap))
                if ev.any():
                    lim = np.where(lam_end > cap, cap, -cap)
                    with np.errstate(divide='ignore', invalid='ignore'):
                        target = (lim - lam0) / lam1
                    t = _time_to_batch(s0, g, a, target, left)
                    take = ev & ((t < lbest) | (lkind == -1))
                    lbest, lkind = np.where(take, t, lbest), np.where(take, _SLIP, lkind)
            l_done = line & (lkind == -1)
            l_ev = line & (lkind != -1)
            qs_full = s0 * p1 + g * p2
            be, bp1, bp2 = _phi_batch(a, lbest)
            sn = np.where(lkind == _STOP, 0.0, s0 * be + g * bp1)
            qs = s0 * bp1 + g * bp2
        ex_, ey_ = _EX[d], _EY[d]
        # Finished devices.
        out_vx = np.where(s_done, v1x, np.where(l_done, ex_ * s1, out_vx))
        out_vy = np.where(s_done, v1y, np.where(l_done, ey_ * s1, out_vy))
        out_qx = np.where(s_done, qx + sfin_q[0], np.where(l_done, qx + ex_ * qs_full, out_qx))
        out_qy = np.where(s_done, qy + sfin_q[1], np.where(l_done, qy + ey_ * qs_full, out_qy))
        active &= ~(s_done | l_done)
        # Devices with an event move to it and choose their next mode.
        nvx = np.where(s_ev, snvx, ex_ * sn)
        nvy = np.where(s_ev, snvy, ey_ * sn)
        nqx = np.where(s_ev, sq[0], ex_ * qs)
        nqy = np.where(s_ev, sq[1], ey_ * qs)
        moved = s_ev | l_ev
        vx, vy = np.where(moved, nvx, vx), np.where(moved, nvy, vy)
        qx, qy = np.where(moved, qx + nqx, qx), np.where(moved, qy + nqy, qy)
        left = np.where(moved, left - np.where(s_ev, best, lbest), left)
        if not moved.any():
            continue
        stopped = moved & (vx == 0.0) & (vy == 0.0)
        slip = np.where(l_ev & (lkind == _SLIP), d, -1)
        new = _Mode(n)
        new.take(moved, mode)
        _from_rest_batch(c, stopped, fx, fy, wall_x, wall_y, new)
        _moving_batch(c, moved & ~stopped, vx, vy, fx, fy, wall_x, wall_y, slip, new)
        mode.take(moved, new)
    return out_vx, out_vy, out_qx, out_qy


def batch_step(c: BatchCoefficients, x: np.ndarray, y: np.ndarray, dx: np.ndarray,
               dy: np.ndarray, fx: np.ndarray, fy: np.ndarray,
               memory: Optional[tuple] = None) -> Tuple[tuple, tuple]:
    """
    Vectorized :func:`step`; states and inputs shape (N,).

    :param memory: (c, factor arrays, bounded (N,) bool) from the previous step, or None
    :returns: ((x, y, dx, dy, step_x, step_y, friction_x, friction_y, limits), memory);
        as :func:`corexy_sim.solvers.exact.batch_step`
    """
    if memory is None or memory[0] is not c:
        bounded = ((c.x_min > -np.inf) | (c.x_max < np.inf) | (c.y_min > -np.inf)
                   | (c.y_max < np.inf))
        memory = (c, factors_batch(c), bounded)
    _, fac, bounded = memory
    tau, mx, my = c.time_step, c.mass_x, c.mass_y
    n = dx.shape[0]
    inside = ~bounded | ((c.x_min < x) & (x < c.x_max) & (c.y_min < y) & (y < c.y_max))
    ru, rw = dx + dy, dx - dy
    # Slide without events.
    kx, ky, ku, kw = c.kinetic
    kus = np.where(ru > 0.0, ku, -ku)
    kws = np.where(rw > 0.0, kw, -kw)
    gx = (fx - (np.where(dx > 0.0, kx, -kx) + kus + kws)) / mx
    gy = (fy - (np.where(dy > 0.0, ky, -ky) + kus - kws)) / my
    v1x = dx * fac[3] + gx * fac[4]
    v1y = dy * fac[6] + gy * fac[7]
    pu, pw = ru > 0.0, rw > 0.0
    ends = ((v1x * dx > 0.0) & (v1y * dy > 0.0) & ((v1x + v1y > 0.0) == pu)
            & ((v1x - v1y > 0.0) == pw) & (v1x + v1y != 0.0) & (v1x - v1y != 0.0))
    a0x, a0y = fac[0] * dx + gx, fac[1] * dy + gy
    a1x, a1y = fac[0] * v1x + gx, fac[1] * v1y + gy
    a = np.where((dx < v1x) == pu, dx, v1x)
    b = np.where((dy < v1y) == pu, dy, v1y)
    ok_u = ((a0x + a0y) * (a1x + a1y) > 0.0) | (((a + b > 0.0) == pu) & (a + b != 0.0))
    a = np.where((dx < v1x) == pw, dx, v1x)
    b = np.where((dy > v1y) == pw, dy, v1y)
    ok_w = ((a0x - a0y) * (a1x - a1y) > 0.0) | (((a - b > 0.0) == pw) & (a - b != 0.0))
    moving = (dx != 0.0) & (dy != 0.0) & (ru != 0.0) & (rw != 0.0)
    slide_ok = inside & moving & ends & ok_u & ok_w
    vx = np.where(slide_ok, v1x, 0.0)
    vy = np.where(slide_ok, v1y, 0.0)
    qx = np.where(slide_ok, dx * fac[4] + gx * fac[5], 0.0)
    qy = np.where(slide_ok, dy * fac[7] + gy * fac[8], 0.0)
    # At rest inside the holding octagon.
    at_rest = (dx == 0.0) & (dy == 0.0)
    rest_ok = np.zeros(n, dtype=bool)
    ri = np.flatnonzero(inside & at_rest)
    if ri.size:
        rest_ok[ri] = _in_octagon_batch(tuple(a[ri] for a in c.static), fx[ri], fy[ri])
    # One group stuck, the collar sliding along its line, no event (on those devices only).
    line_ok = np.zeros(n, dtype=bool)
    li = np.flatnonzero(inside & ~moving & ~at_rest)
    if li.size:
        lc = _Sub(c, li)
        ldx, ldy = dx[li], dy[li]
        d = np.where(ldx == 0.0, 0, np.where(ldy == 0.0, 1, np.where(ldx + ldy == 0.0, 2, 3)))
        s = np.where(d == 0, ldy, ldx)
        ss = _sgn_batch(s)
        g, lam0, lam1 = _line_setup_batch(lc, d, ss, fx[li], fy[li])
        cap = _pick_batch(lc.static, d)
        lam = lam0 + lam1 * s
        k_e = np.where(d == 1, fac[3][li], np.where(d == 0, fac[6][li], fac[9][li]))
        k_p1 = np.where(d == 1, fac[4][li], np.where(d == 0, fac[7][li], fac[10][li]))
        k_p2 = np.where(d == 1, fac[5][li], np.where(d == 0, fac[8][li], fac[11][li]))
        s1 = s * k_e + g * k_p1
        lam_end = lam0 + lam1 * s1
        ok = ((-cap <= lam) & (lam <= cap) & (ss * s1 > 0.0)
              & (-cap <= lam_end) & (lam_end <= cap))
        qs = s * k_p1 + g * k_p2
        ex, ey = _EX[d], _EY[d]
        line_ok[li] = ok
        vx[li] = np.where(ok, ex * s1, vx[li])
        vy[li] = np.where(ok, ey * s1, vy[li])
        qx[li] = np.where(ok, ex * qs, qx[li])
        qy[li] = np.where(ok, ey * qs, qy[li])
    rest = ~(slide_ok | rest_ok | line_ok)
    if rest.any():
        i = np.flatnonzero(rest)
        sub = _Sub(c, i)
        ivx, ivy, iqx, iqy = _advance_batch(sub, tuple(f[i] for f in fac), x[i], y[i], dx[i],
                                            dy[i], fx[i], fy[i], c.x_min[i], c.x_max[i],
                                            c.y_min[i], c.y_max[i])
        vx[i], vy[i], qx[i], qy[i] = ivx, ivy, iqx, iqy
    if c.finite_limits:
        nx, ny, vx, vy, qx, qy, limits = apply_travel_limits_batch(c, x, y, vx, vy, qx, qy)
    else:
        nx, ny, limits = x + qx, y + qy, 0
    cc = c.damping
    friction_x = np.where(rest_ok, -fx, (mx * (vx - dx) - cc * qx) / tau - fx)
    friction_y = np.where(rest_ok, -fy, (my * (vy - dy) - cc * qy) / tau - fy)
    nx = np.where(rest_ok, x, nx)
    ny = np.where(rest_ok, y, ny)
    return (nx, ny, vx, vy, qx, qy, friction_x, friction_y, limits), memory


__all__ = ['batch_step', 'factors', 'step', 'step_pieces']
