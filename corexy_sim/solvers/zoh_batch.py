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
The zoh solver vectorized over N devices (:class:`corexy_sim.batch.BatchDevices`).

Every function mirrors one of :mod:`corexy_sim.solvers.zoh` expression by
expression (branches become masks), so a batch of one reproduces the scalar step
to the last bit.  The event-free step runs on every device; the devices with an
event (or a mode decision) go on together, as a shrinking subset, through the
same event loop; the root searches iterate until each device's own stopping
rule holds, converged devices frozen.  No Python loop runs over devices.
"""

from typing import Optional, Tuple

from corexy_sim.model.dynamics import BatchCoefficients
from corexy_sim.solvers.common import apply_travel_limits_batch
from corexy_sim.solvers.exact import solve_velocity_batch
from corexy_sim.solvers.zoh import (_A0, _A1, _A10, _A2, _A3, _A4, _A5, _A6, _A7, _A8, _A9, _B0,
                                    _B1, _B10, _B2, _B3, _B4, _B5, _B6, _B7, _B8, _B9, _E0, _E1,
                                    _E10, _E11, _E12, _E13, _E2, _E3, _E4, _E5, _E6, _E7, _E8,
                                    _E9, _INV_LN2, _LN2_HI, _LN2_LO, _SERIES, _SQRT_HALF, LINE,
                                    MAX_EVENTS, MAX_ITERATIONS, REST, SLIDE)
import numpy as np

_EX = np.array([0.0, 1.0, 1.0, 1.0])
_EY = np.array([1.0, 0.0, -1.0, 1.0])
# _line_signs as a table: row d, the rate signs (x, y, u, w) per unit ss.
_LINE_SIGNS = np.array([[0.0, 1.0, 1.0, -1.0], [1.0, 0.0, 1.0, 1.0],
                        [1.0, -1.0, 0.0, 1.0], [1.0, 1.0, 1.0, 0.0]])
_STOP, _SLIP = 4, 5


def _sgn(v):
    return np.where(v > 0.0, 1.0, -1.0)


def _exp(z):
    zc = np.maximum(z, -700.0)
    n = np.floor(zc * _INV_LN2 + 0.5)
    r = (zc - n * _LN2_HI) - n * _LN2_LO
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
    return np.where(z < -700.0, 0.0, np.ldexp(p, n.astype(np.int32)))


def _log(v):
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


def _q1(z):
    return ((((((((((_A10 * z + _A9) * z + _A8) * z + _A7) * z + _A6) * z + _A5) * z + _A4)
              * z + _A3) * z + _A2) * z + _A1) * z + _A0)


def _exp_phi1(a, t):
    z = a * t
    series = (-_SERIES < z) & (z < _SERIES)
    q1 = _q1(z)
    e = _exp(z)
    with np.errstate(divide='ignore', invalid='ignore'):
        p1 = (e - 1.0) / a
    return np.where(series, 1.0 + z * q1, e), np.where(series, t * q1, p1)


def _phi(a, t):
    z = a * t
    series = (-_SERIES < z) & (z < _SERIES)
    q1 = _q1(z)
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
    e = _exp(z)
    with np.errstate(divide='ignore', invalid='ignore'):
        p1 = (e - 1.0) / a
        p2 = (p1 - t) / a
    return (np.where(series, 1.0 + z * q1, e), np.where(series, t * q1, p1),
            np.where(series, t * t * q2, p2))


def factors(c: BatchCoefficients) -> tuple:
    """Vectorized :func:`corexy_sim.solvers.zoh.factors`: a tuple of twelve (N,) arrays."""
    mx, my, cc, tau = c.mass_x, c.mass_y, c.damping, c.time_step
    ax, ay, al = cc / mx, cc / my, 2.0 * cc / (mx + my)
    return (ax, ay, al) + _phi(ax, tau) + _phi(ay, tau) + _phi(al, tau)


class _Sub:
    """The constants of a subset of devices (the fields the event loop reads)."""

    def __init__(self, c: BatchCoefficients, idx: np.ndarray):
        self.mass_x, self.mass_y = c.mass_x[idx], c.mass_y[idx]
        self.damping, self.time_step = c.damping[idx], c.time_step[idx]
        self.static = tuple(a[idx] for a in c.static)
        self.kinetic = tuple(a[idx] for a in c.kinetic)


def _line_setup(c, d, ss, fx, fy):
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


def _slide_g(c, sg, fx, fy):
    kx, ky, ku, kw = c.kinetic
    sx, sy, su, sw = sg
    return ((fx - (sx * kx + su * ku + sw * kw)) / c.mass_x,
            (fy - (sy * ky + su * ku - sw * kw)) / c.mass_y)


def _in_octagon(cs, fx, fy):
    cx, cy, cu, cw = cs
    return ((np.abs(fy) <= cy + cu + cw) & (np.abs(fx) <= cx + cu + cw)
            & (np.abs(fy - fx) <= cx + cy + 2.0 * cw) & (np.abs(fx + fy) <= cx + cy + 2.0 * cu))


def _pick(cols, d):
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


def _line_signs(d, ss):
    return [_LINE_SIGNS[d, k] * ss for k in range(4)]


def _blocked(c, mode, m, fx, fy, wall_x, wall_y):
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
    mode.set_line(go_x, 0, _sgn(fy), True)
    mode.set_line(go_y, 1, _sgn(fx), True)
    mode.set_rest((only_x & ~go_x) | (only_y & ~go_y))


def _from_rest(c, m, fx, fy, wall_x, wall_y, mode):
    """Set the mode of devices m (at rest) as zoh._from_rest does."""
    cs = c.static
    mx, my = c.mass_x, c.mass_y
    held = m & _in_octagon(cs, fx, fy)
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
    mode.set_line(line, d, np.where(d == 0, _sgn(zy), _sgn(zx)), False)
    mode.set_slide(go & ~line, [_sgn(zx), _sgn(zy), _sgn(zx + zy), _sgn(zx - zy)])
    settling = go.copy()
    for _ in range(6):
        if not settling.any():
            break
        ln = settling & (mode.kind == LINE)
        sl = settling & (mode.kind == SLIDE)
        # Line modes: the holding force with kinetic friction on the moving groups.
        g, lam, _l1 = _line_setup(c, mode.d, mode.ss, fx, fy)
        over = ln & (np.abs(lam) > _pick(cs, mode.d))
        lsg = _line_signs(mode.d, mode.ss)
        nsg = -_sgn(lam)
        lsg = [np.where(mode.d == k, nsg, lsg[k]) for k in range(4)]
        inconsistent = ln & ~over & ~(g * mode.ss > 0.0)
        settled = ln & ~over & ~inconsistent
        # Slide modes: every sliding group's acceleration keeps its sign.
        gx, gy = _slide_g(c, mode.sg, fx, fy)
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
    _blocked(c, mode, go & ~settling & (mode.kind != REST), fx, fy, wall_x, wall_y)


def _moving(c, m, vx, vy, fx, fy, wall_x, wall_y, slip, mode):
    """Set the mode of devices m (moving) as zoh._moving does."""
    on = [vx == 0.0, vy == 0.0, vx + vy == 0.0, vx - vy == 0.0]
    anyz = on[0] | on[1] | on[2] | on[3]
    mode.set_slide(m & ~anyz, [_sgn(vx), _sgn(vy), _sgn(vx + vy), _sgn(vx - vy)])
    lm = m & anyz
    if not lm.any():
        return
    d = np.where(on[0], 0, np.where(on[1], 1, np.where(on[2], 2, 3)))
    s = np.where(d == 0, vy, vx)
    ss = _sgn(s)
    _g, lam0, lam1 = _line_setup(c, d, ss, fx, fy)
    lam = lam0 + lam1 * s
    wall = ((d == 0) & (wall_x != 0.0)) | ((d == 1) & (wall_y != 0.0))
    hold = lm & (slip != d) & (np.abs(lam) <= _pick(c.static, d))
    mode.set_line(hold, d, ss, False)
    sg = _line_signs(d, ss)
    nsg = -_sgn(lam)
    sg = [np.where(d == k, nsg, sg[k]) for k in range(4)]
    into = lm & ~hold & wall & (nsg == np.where(d == 0, wall_x, wall_y))
    mode.set_line(into, d, ss, True)
    mode.set_slide(lm & ~hold & ~into, sg)


def _time_to(y0, g, a, target, left):
    with np.errstate(divide='ignore', invalid='ignore'):
        t0 = (target - y0) / g
        u = a * (target - y0) / (a * y0 + g)
        w = 1.0 + u
        pos = w > 0.0
        tl = np.where(pos, np.where(w == 1.0, u / a,
                                    _log(np.where(pos, w, 1.0)) * u / (w - 1.0) / a), left)
    t = np.where(a == 0.0, t0, tl)
    return np.where((0.0 <= t) & (t < left), t, np.where(t < 0.0, 0.0, left))


def _rate(mux, muy, vx0, gx, ax, vy0, gy, ay, t):
    ex, p1x = _exp_phi1(ax, t)
    ey, p1y = _exp_phi1(ay, t)
    return (mux * (vx0 * ex + gx * p1x) + muy * (vy0 * ey + gy * p1y),
            mux * (ax * vx0 + gx) * ex + muy * (ay * vy0 + gy) * ey)


def _root(mux, muy, vx0, gx, ax, vy0, gy, ay, lo, flo, hi, fhi):
    t = lo + (hi - lo) * (flo / (flo - fhi))
    out = hi.copy()
    active = np.ones(t.shape, dtype=bool)
    for _ in range(MAX_ITERATIONS):
        f, df = _rate(mux, muy, vx0, gx, ax, vy0, gy, ay, t)
        pos = f > 0.0
        lo = np.where(active & pos, t, lo)
        hi = np.where(active & ~pos, t, hi)
        with np.errstate(divide='ignore', invalid='ignore'):
            nt = np.where(df != 0.0, t - f / df, lo)
        nt = np.where((lo <= nt) & (nt <= hi), nt, 0.5 * (lo + hi))
        tol = 1e-15 * nt
        step = nt - t
        done = active & (((-tol <= step) & (step <= tol)) | (hi - lo <= 1e-15 * hi))
        out = np.where(done, nt, out)
        active &= ~done
        if not active.any():
            return out
        t = np.where(active, nt, t)
    return np.where(active, hi, out)


def _first_zero(mux, muy, vx0, gx, ax, vy0, gy, ay, left, ex, ey, f_end):
    bx, by = mux * (ax * vx0 + gx), muy * (ay * vy0 + gy)
    cand = (ax != ay) & (bx != 0.0) & (by != 0.0)
    d0, d1 = bx + by, bx * ex + by * ey
    cand &= ((d0 < 0.0) & (0.0 < d1)) | ((d1 < 0.0) & (0.0 < d0))
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.where(cand, -by / bx, 1.0)
        ts = _log(ratio) / (ax - ay)
    ext = cand & (0.0 < ts) & (ts < left)
    ts = np.where(ext, ts, left)
    fs, _ = _rate(mux, muy, vx0, gx, ax, vy0, gy, ay, ts)
    f0 = mux * vx0 + muy * vy0
    fall = d0 < 0.0
    need = ((ext & fall & (fs <= 0.0)) | (ext & ~fall & (f_end <= 0.0))
            | (~ext & (f_end <= 0.0)))
    out = np.full(left.shape, -1.0)
    if need.any():
        i = np.flatnonzero(need)
        lo = np.where(ext & ~fall, ts, 0.0)[i]
        flo = np.where(ext & ~fall, fs, f0)[i]
        hi = np.where(ext & fall, ts, left)[i]
        fhi = np.where(ext & fall, fs, f_end)[i]
        out[i] = _root(mux[i], muy[i], vx0[i], gx[i], ax[i], vy0[i], gy[i], ay[i], lo, flo,
                       hi, fhi)
    return out


def _advance(c, fac, x, y, dx, dy, fx, fy, xmin, xmax, ymin, ymax):
    """Vectorized zoh._advance on a subset (every argument shape (K,))."""
    n = dx.shape[0]
    tau = c.time_step
    wall_x = np.where(x <= xmin, -1.0, np.where(x >= xmax, 1.0, 0.0))
    wall_y = np.where(y <= ymin, -1.0, np.where(y >= ymax, 1.0, 0.0))
    mode = _Mode(n)
    rest0 = (dx == 0.0) & (dy == 0.0)
    _from_rest(c, rest0, fx, fy, wall_x, wall_y, mode)
    _moving(c, ~rest0, dx, dy, fx, fy, wall_x, wall_y, np.full(n, -1), mode)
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
        # Slide pieces.
        sg = mode.sg
        gx, gy = _slide_g(c, sg, fx, fy)
        pex, pp1x, pp2x = _phi(ax, left)
        pey, pp1y, pp2y = _phi(ay, left)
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
                best = np.where(ev, _time_to(vx, gx, ax, 0.0, left), best)
                kind = np.where(ev, 0, kind)
            ev = slide & ~(sg[1] * v1y > 0.0)
            if ev.any():
                t = _time_to(vy, gy, ay, 0.0, left)
                take = ev & ((t < best) | (kind < 0))
                best, kind = np.where(take, t, best), np.where(take, 1, kind)
            si = np.flatnonzero(slide)
            for d, muy in ((2, 1.0), (3, -1.0)):
                if si.size:
                    s = sg[d][si]
                    t = np.full(n, -1.0)
                    t[si] = _first_zero(s, s * muy, vx[si], gx[si], ax[si], vy[si], gy[si],
                                        ay[si], left[si], ex[si], ey[si],
                                        s * (v1x[si] + muy * v1y[si]))
                    take = slide & (t >= 0.0) & ((t < best) | (kind < 0))
                    best, kind = np.where(take, t, best), np.where(take, d, kind)
        s_done = slide & (kind < 0)
        s_ev = slide & (kind >= 0)
        bex, bp1x, bp2x = _phi(ax, best)
        bey, bp1y, bp2y = _phi(ay, best)
        sfin_q = (vx * p1x + gx * p2x, vy * p1y + gy * p2y)
        snvx, snvy = vx * bex + gx * bp1x, vy * bey + gy * bp1y
        sq = (vx * bp1x + gx * bp2x, vy * bp1y + gy * bp2y)
        snvx = np.where(kind == 0, 0.0, snvx)
        snvy = np.where(kind == 1, 0.0, np.where(kind == 2, -snvx,
                                                 np.where(kind == 3, snvx, snvy)))
        # Line pieces.
        d, ss = mode.d, mode.ss
        g, lam0, lam1 = _line_setup(c, d, ss, fx, fy)
        s0 = np.where(d == 0, vy, vx)
        a = np.where(d == 0, ay, np.where(d == 1, ax, al))
        pe, pp1, pp2 = _phi(a, left)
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
                lbest = np.where(ev, _time_to(s0, g, a, 0.0, left), lbest)
                lkind = np.where(ev, _STOP, lkind)
            cap = _pick(c.static, d)
            lam_end = lam0 + lam1 * s1
            ev = line & (lam1 != 0.0) & ~mode.wall & ((lam_end > cap) | (lam_end < -cap))
            if ev.any():
                lim = np.where(lam_end > cap, cap, -cap)
                with np.errstate(divide='ignore', invalid='ignore'):
                    target = (lim - lam0) / lam1
                t = _time_to(s0, g, a, target, left)
                take = ev & ((t < lbest) | (lkind == -1))
                lbest, lkind = np.where(take, t, lbest), np.where(take, _SLIP, lkind)
        ex_, ey_ = _EX[d], _EY[d]
        l_done = line & (lkind == -1)
        l_ev = line & (lkind != -1)
        qs_full = s0 * p1 + g * p2
        be, bp1, bp2 = _phi(a, lbest)
        sn = np.where(lkind == _STOP, 0.0, s0 * be + g * bp1)
        qs = s0 * bp1 + g * bp2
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
        stopped = moved & (vx == 0.0) & (vy == 0.0)
        slip = np.where(l_ev & (lkind == _SLIP), d, -1)
        new = _Mode(n)
        new.take(moved, mode)
        _from_rest(c, stopped, fx, fy, wall_x, wall_y, new)
        _moving(c, moved & ~stopped, vx, vy, fx, fy, wall_x, wall_y, slip, new)
        mode.take(moved, new)
    return out_vx, out_vy, out_qx, out_qy


def batch_step(c: BatchCoefficients, x: np.ndarray, y: np.ndarray, dx: np.ndarray,
               dy: np.ndarray, fx: np.ndarray, fy: np.ndarray,
               memory: Optional[tuple] = None) -> Tuple[tuple, tuple]:
    """
    Vectorized :func:`corexy_sim.solvers.zoh.step`; states and inputs shape (N,).

    :param memory: (c, factor arrays, bounded (N,) bool) from the previous step, or None
    :returns: ((x, y, dx, dy, step_x, step_y, friction_x, friction_y, limits), memory);
        as :func:`corexy_sim.solvers.exact.batch_step`
    """
    if memory is None or memory[0] is not c:
        bounded = ((c.x_min > -np.inf) | (c.x_max < np.inf) | (c.y_min > -np.inf)
                   | (c.y_max < np.inf))
        memory = (c, factors(c), bounded)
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
    a = np.where((dx < v1x) == pu, dx, v1x)
    b = np.where((dy < v1y) == pu, dy, v1y)
    ok_u = ((a + b > 0.0) == pu) & (a + b != 0.0)
    a = np.where((dx < v1x) == pw, dx, v1x)
    b = np.where((dy > v1y) == pw, dy, v1y)
    ok_w = ((a - b > 0.0) == pw) & (a - b != 0.0)
    moving = (dx != 0.0) & (dy != 0.0) & (ru != 0.0) & (rw != 0.0)
    slide_ok = inside & moving & (v1x * dx > 0.0) & (v1y * dy > 0.0) & ok_u & ok_w
    vx = np.where(slide_ok, v1x, 0.0)
    vy = np.where(slide_ok, v1y, 0.0)
    qx = np.where(slide_ok, dx * fac[4] + gx * fac[5], 0.0)
    qy = np.where(slide_ok, dy * fac[7] + gy * fac[8], 0.0)
    # At rest inside the holding octagon.
    at_rest = (dx == 0.0) & (dy == 0.0)
    rest_ok = inside & at_rest & _in_octagon(c.static, fx, fy)
    # One group stuck, the collar sliding along its line, no event.
    on_line = inside & ~moving & ~at_rest
    d = np.where(dx == 0.0, 0, np.where(dy == 0.0, 1, np.where(ru == 0.0, 2, 3)))
    s = np.where(d == 0, dy, dx)
    ss = _sgn(s)
    g, lam0, lam1 = _line_setup(c, d, ss, fx, fy)
    cap = _pick(c.static, d)
    lam = lam0 + lam1 * s
    k_e = np.where(d == 1, fac[3], np.where(d == 0, fac[6], fac[9]))
    k_p1 = np.where(d == 1, fac[4], np.where(d == 0, fac[7], fac[10]))
    k_p2 = np.where(d == 1, fac[5], np.where(d == 0, fac[8], fac[11]))
    s1 = s * k_e + g * k_p1
    lam_end = lam0 + lam1 * s1
    line_ok = (on_line & (-cap <= lam) & (lam <= cap) & (ss * s1 > 0.0)
               & (-cap <= lam_end) & (lam_end <= cap))
    qs = s * k_p1 + g * k_p2
    ex, ey = _EX[d], _EY[d]
    vx = np.where(line_ok, ex * s1, vx)
    vy = np.where(line_ok, ey * s1, vy)
    qx = np.where(line_ok, ex * qs, qx)
    qy = np.where(line_ok, ey * qs, qy)
    rest = ~(slide_ok | rest_ok | line_ok)
    if rest.any():
        i = np.flatnonzero(rest)
        sub = _Sub(c, i)
        ivx, ivy, iqx, iqy = _advance(sub, tuple(f[i] for f in fac), x[i], y[i], dx[i], dy[i],
                                      fx[i], fy[i], c.x_min[i], c.x_max[i], c.y_min[i],
                                      c.y_max[i])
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
    del n
    return (nx, ny, vx, vy, qx, qy, friction_x, friction_y, limits), memory
