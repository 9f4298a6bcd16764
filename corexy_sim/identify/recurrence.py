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
The exact first stage: the zero-order-hold recurrence of the sliding equation.

Divided by the input gain g = Kt/R, the x row of Eq. 34 while the groups x, u
and w slide with fixed signs (group y sliding or stuck: its holding force has no
x component) is ``m_x x'' = -c x' + V_k - f_x`` with ``m_x = M_11/g``,
``c = |C|/g``, ``V = v1 + v2`` held over step k and the constant
``f_x = (k_x s_x + k_u s_u + k_w s_w)/g`` [V].  With a = -c/m_x, E = e^{aT},
P1 = (E - 1)/a, P2 = (P1 - T)/a and b = 1/m_x, the zoh step is exactly

    v_{k+1} = E v_k + b P1 (V_k - f),   dq_k = q_{k+1} - q_k = P1 v_k + b P2 (V_k - f),

and eliminating the hidden velocity v_k between two steps gives a recurrence of
the sampled positions alone, with no differentiation:

    dq_{k+1} - dq_k = (E - 1) dq_k + b P2 V_{k+1} + b Q V_k - b (P2 + Q) f,
    Q = P1^2 - E P2.

The same holds for y (``V = v1 - v2``, ``f_y = (k_y s_y + k_u s_u - k_w s_w)/g``,
groups y, u, w sliding).  It is linear in (E - 1, b P2, b Q, and b (P2 + Q) times
each capacity): linear least squares on every pair of steps whose groups keep
their signs gives these to rounding on noise-free positions, then a small
nonlinear least squares on the same rows in the seven combinations (m_x, m_y, c
and the four kinetic capacities, all over g) ties the two rows together.  The
zoh solver's step map is exactly this in its slide and one-group-stuck modes
(corexy_sim.solvers.zoh: each axis rate is one exponential, events split a step
into pieces of the same linear map), so noise-free rows fit to rounding; a pair
of steps with an event that changed the friction (a group stopping or a travel
limit) does not, and is set aside by its residual.  Noisy positions make the
regressor dq_k noisy (errors in variables): then the result is biased and only a
start for the output error.
"""

import math
from typing import Dict, List, Sequence, Tuple

import numpy as np

#: Each row's friction columns: for axis x the groups x, u, w with signs +1; for y
#: the groups y, u and w, the last with -1 (w = (1, -1) has y component -1).
_ROW_GROUPS = ((0, 2, 3), (1, 2, 3))
_ROW_SIGN_W = (1.0, -1.0)
#: Group directions (x, y, u, w) as in fit.py.
_DIRS = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]])


def step_factors(a: float, tau: float) -> Tuple[float, float, float]:
    """
    Return (E, P1, P2) = (e^{a T}, (E - 1)/a, (P1 - T)/a) [1, s, s^2] of rate a [1/s].

    By their series where a T is small (no cancellation), a = 0 allowed.
    """
    z = a * tau
    if abs(z) < 0.1:
        q1 = q2 = 0.0
        for k in range(14, -1, -1):
            q1 = q1 * z + 1.0 / math.factorial(k + 1)
            q2 = q2 * z + 1.0 / math.factorial(k + 2)
        return 1.0 + z * q1, tau * q1, tau * tau * q2
    e = math.exp(z)
    p1 = (e - 1.0) / a
    return e, p1, (p1 - tau) / a


def _rows(dq: np.ndarray, volts: np.ndarray, axis: int, min_step: float):
    """
    Return (target (n,), V_{k+1}, V_k, dq_k, signs (n, 3), mask) for one axis of one stretch.

    Row k pairs steps k and k + 1; it is kept where the axis's three groups have
    the same non-zero sign over steps k - 1 ... k + 2 (no rate crosses zero inside
    the pair: each axis rate is monotone within a step, and a u or w rate that
    touched zero would show in its neighbours) and move at least ``min_step``.
    """
    rates = dq @ _DIRS.T                                   # (n, 4) per step
    groups = list(_ROW_GROUPS[axis])
    r = rates[:, groups]
    s = np.sign(r)
    big = np.abs(r) > min_step
    n = len(dq) - 1
    # Step j of the four around row k (k - 1 ... k + 2) must exist, move and keep the signs.
    ok = np.zeros(n, dtype=bool)
    k = np.arange(1, n - 1)
    if len(k):
        good = np.all(big[k], axis=1)
        for shift in (-1, 1, 2):
            good &= np.all(big[k + shift], axis=1) & np.all(s[k + shift] == s[k], axis=1)
        ok[k] = good
    v = volts[:, 0] + volts[:, 1] if axis == 0 else volts[:, 0] - volts[:, 1]
    target = dq[1:, axis] - dq[:-1, axis]
    return target, v[1:len(dq)], v[:len(dq) - 1], dq[:-1, axis], s[:-1], ok


def _axis_linear(parts: list, axis: int):
    """
    Return (rows kept (target, V_{k+1}, V_k, dq_k, signed signs), z (6,), rank) of one axis.

    The linear least squares of the recurrence in (E - 1, b P2, b Q, the three
    friction terms); rows with an event inside (a group stopping, a travel limit)
    do not fit it, so they are trimmed by their residual, a few times, from the
    rounding-level bulk.
    """
    cols = [np.concatenate([p[i] for p in parts]) for i in range(5)]
    mask = np.concatenate([p[5] for p in parts])
    target, v1, v0, dq0, s = (c[mask] for c in cols)
    s = s * np.array([1.0, 1.0, _ROW_SIGN_W[axis]])
    a = np.column_stack([dq0, v1, v0, -s])
    keep = np.ones(len(target), dtype=bool)
    z = np.zeros(6)
    rank = 0
    for _ in range(8):
        if keep.sum() < 12:
            break
        norm = np.maximum(np.abs(a[keep]).max(axis=0), 1e-300)
        zz, _, rank, _ = np.linalg.lstsq(a[keep] / norm, target[keep], rcond=1e-12)
        z = zz / norm
        res = np.abs(target - a @ z)
        scale = 1.4826 * np.median(res[keep])
        new = res <= max(20.0 * scale, 1e-13 * np.abs(target).max())
        if (new == keep).all():
            break
        keep = new
    return (target[keep], v1[keep], v0[keep], dq0[keep], s[keep]), z, int(rank)


def _from_linear(linear: list, tau: float, theta0: np.ndarray) -> np.ndarray:
    """Map the two axes' linear solutions to the seven combinations (``theta0`` where none)."""
    masses, damping, caps = {}, [], {g: [] for g in range(4)}
    for axis, z in enumerate(linear):
        if z is None or not -1.0 < z[0] < 0.0:
            continue
        alpha, g1, g0 = z[:3]
        rate = math.log1p(alpha) / tau
        e, p1, p2 = step_factors(rate, tau)
        qq = p1 * p1 - e * p2
        b = (g1 * p2 + g0 * qq) / (p2 * p2 + qq * qq)
        if not b > 0.0:
            continue
        masses[axis] = 1.0 / b
        damping.append(-rate / b)
        for j, g in enumerate(_ROW_GROUPS[axis]):
            caps[g].append(z[3 + j] / (g1 + g0))
    est = np.array(theta0, dtype=np.float64)
    for axis, m in masses.items():
        est[axis] = m
    if damping:
        est[2] = float(np.mean(damping))
    for g in range(4):
        if caps[g]:
            est[3 + g] = float(np.mean(caps[g]))
    return np.where(est > 0.0, est, theta0)


def _residuals(theta: np.ndarray, data: list, tau: float) -> np.ndarray:
    """Return the recurrence residuals [m] of both axes' kept rows at combinations theta."""
    out = []
    for axis in (0, 1):
        if data[axis] is None:
            continue
        target, v1, v0, dq0, s = data[axis]
        m = theta[axis]
        e, p1, p2 = step_factors(-theta[2] / m, tau)
        qq = p1 * p1 - e * p2
        f = s @ theta[[3 + g for g in _ROW_GROUPS[axis]]]
        out.append(target - ((e - 1.0) * dq0 + (p2 * (v1 - f) + qq * (v0 - f)) / m))
    return np.concatenate(out) if out else np.zeros(0)


def recurrence_fit(stretches: Sequence[Tuple[np.ndarray, np.ndarray]], tau: float,
                   start: np.ndarray) -> Tuple[np.ndarray, np.ndarray, Dict[str, float]]:
    """
    Estimate the seven smooth combinations from exact positions, by the zoh recurrence.

    :param stretches: per recording (positions (n + 1, 2) [m] one per step on the
        simulation grid, voltages (n, 2) [V] held over each step)
    :param tau: the time step T [s]
    :param start: a guess of the seven combinations (m_x, m_y, c, k_x, k_y, k_u,
        k_w, all over g: [kg m/(N m/V)], [N s/(N m/V)], [V]), used only to scale
        and where the data give nothing
    :returns: (the combinations (7,), the rows used per group x, y, u, w (4,),
        numbers: ``rows``, ``rms_m`` the residual RMS, ``relative`` it over the
        targets' RMS, ``rank`` of the joint problem in the seven (7: all
        determined), ``axis_ranks`` of the two linear problems (6 each at most))
    """
    optimize = __import__('scipy.optimize', fromlist=['least_squares'])
    parts: List[List[np.ndarray]] = [[], []]
    for q, volts in stretches:
        dq = np.diff(q, axis=0)
        if len(dq) >= 4:
            for axis in (0, 1):
                parts[axis].append(_rows(dq, volts, axis, 1e-9))
    data: List = [None, None]
    linear: List = [None, None]
    counts = np.zeros(4)
    ranks = []
    for axis in (0, 1):
        if parts[axis]:
            data[axis], linear[axis], rank = _axis_linear(parts[axis], axis)
            ranks.append(rank)
            counts[list(_ROW_GROUPS[axis])] += len(data[axis][0])
    theta0 = np.array(start, dtype=np.float64)
    est = _from_linear(linear, tau, theta0)
    n_rows = sum(len(d[0]) for d in data if d is not None)
    info = {'rows': n_rows, 'rms_m': math.inf, 'relative': math.inf, 'rank': 0,
            'axis_ranks': ranks}
    if n_rows < 2 * len(est):
        return est, counts, info
    scale = np.where(np.abs(est) > 0, np.abs(est), 1.0)
    sol = optimize.least_squares(lambda z: _residuals(z * scale, data, tau), est / scale,
                                 method='lm', xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                 x_scale='jac')
    theta = sol.x * scale
    r = _residuals(theta, data, tau)
    targets = np.concatenate([d[0] for d in data if d is not None])
    rms = float(np.sqrt(np.mean(r * r)))
    # The joint problem's rank (each axis alone may lack a sign pattern the other has).
    jac = sol.jac / np.maximum(np.linalg.norm(sol.jac, axis=0), 1e-300)
    sv = np.linalg.svd(jac, compute_uv=False)
    info.update(rms_m=rms,
                relative=rms / max(float(np.sqrt(np.mean(targets * targets))), 1e-300),
                rank=int(np.sum(sv > 1e-8 * sv[0])) if sv[0] > 0 else 0)
    return theta, counts, info


# -- noisy positions: short windows, their start state projected out -----------------


def _valid_steps(q: np.ndarray, axis: int, noise: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return (per step whether the axis's three groups surely slide, their signs (n, 3)).

    The rates are read over five steps (noise averages), and must stay beyond ten
    times their noise (and 1 nm a step) with one sign: then no group of the row stops
    or turns inside (a window with an event left in is set aside by its residual).
    """
    n = len(q) - 1
    if n < 8:
        return np.zeros(max(n, 0), dtype=bool), np.zeros((max(n, 0), 3))
    rate = np.zeros((n, 2))
    rate[2:n - 3] = (q[5:n] - q[:n - 5]) / 5.0
    groups = rate @ _DIRS[list(_ROW_GROUPS[axis])].T         # (n, 3)
    thr = 1e-9 + 10.0 * noise * math.sqrt(2.0) / 5.0
    ok = np.all(np.abs(groups) > thr, axis=1)
    return ok, np.sign(groups)


#: Window lengths [steps] of the window fit, longest first: each sliding run is cut
#: into as many of the longest as fit, the rest into the shorter ones.  A constant
#: force's effect on a window's positions, once its start position and velocity are
#: projected out, grows with its length (about as L^2 over L samples), so the
#: capacities' information per second of sliding grows steeply with it: measured on
#: bench case 0 (two passes, 20 um noise), the rail x share of c_x has a standard
#: error of 3.7 % with 40-step windows only, 1.0 % with 80, 0.31 % with 160 and
#: 0.09 % with 320.  The shortest keep the short slides.
WINDOW_LENGTHS = (320, 160, 80, 40)


def _windows(stretches, axis: int, lengths: Sequence[int], noise: float):
    """
    Cut each stretch into windows over which the row holds, longest lengths first.

    :param lengths: the window lengths [steps], longest first
    :returns: a list of (positions (w, L + 1), voltages V (w, L), signs (w, 3)), one
        per length L that got a window, or None if no window holds
    """
    lengths = sorted({int(n) for n in lengths}, reverse=True)
    got: Dict[int, Tuple[list, list, list]] = {n: ([], [], []) for n in lengths}
    for q, volts in stretches:
        ok, sg = _valid_steps(q, axis, noise)
        v = volts[:, 0] + volts[:, 1] if axis == 0 else volts[:, 0] - volts[:, 1]
        n = len(ok)
        k = 0
        while k < n:
            if not ok[k]:
                k += 1
                continue
            # The run of steps from k over which the row holds with k's signs.
            end = k + 1
            while end < n and ok[end] and (sg[end] == sg[k]).all():
                end += 1
            start = k
            for length in lengths:
                while end - start >= length:
                    qs, vs, ss = got[length]
                    qs.append(q[start:start + length + 1, axis])
                    vs.append(v[start:start + length])
                    ss.append(sg[k] * np.array([1.0, 1.0, _ROW_SIGN_W[axis]]))
                    start += length
            k = end
    out = [(np.array(qs), np.array(vs), np.array(ss)) for qs, vs, ss in got.values() if qs]
    return out or None


def _window_residuals(theta: np.ndarray, wins: list, tau: float) -> np.ndarray:
    """
    Return every window's positions [m] minus the model's, its start state projected out.

    Per window the model is q_j = q0 + v0 h_j + (forced response to V - f), exact for
    the zoh step; q0 and v0 (the window's unknown start) are removed by projecting
    onto the complement of (1, h): linear, so no start has to be guessed.
    """
    out = []
    for axis in (0, 1):
        if wins[axis] is None:
            continue
        m = theta[axis]
        e, p1, p2 = step_factors(-theta[2] / m, tau)
        for qw, vw, sw in wins[axis]:
            u = (vw - (sw @ theta[[3 + g for g in _ROW_GROUPS[axis]]])[:, None]) / m
            n_w, length = vw.shape
            forced = np.zeros((n_w, length + 1))
            v = np.zeros(n_w)
            for j in range(length):
                forced[:, j + 1] = forced[:, j] + p1 * v + p2 * u[:, j]
                v = e * v + p1 * u[:, j]
            h = np.zeros(length + 1)
            for j in range(length):
                h[j + 1] = h[j] + p1 * e ** j
            basis = np.column_stack([np.ones(length + 1), h])
            qb, _ = np.linalg.qr(basis)
            r = qw - forced
            out.append((r - (r @ qb) @ qb.T).ravel())
    return np.concatenate(out) if out else np.zeros(0)


def _count(wins: list) -> int:
    # The windows of both axes, every length.
    return sum(len(w[0]) for axis in wins if axis is not None for w in axis)


def window_fit(stretches: Sequence[Tuple[np.ndarray, np.ndarray]], tau: float,
               start: np.ndarray, noise: float,
               lengths: Sequence[int] = WINDOW_LENGTHS
               ) -> Tuple[np.ndarray, np.ndarray, Dict[str, object]]:
    """
    Estimate the seven smooth combinations from noisy positions, window by window.

    Windows over which the x row (or the y row) of the sliding equation holds with
    fixed signs, each run cut into windows of the given lengths, longest first
    (:data:`WINDOW_LENGTHS`); in each the zoh solution from an unknown start state
    (projected out, linear) is fitted to the measured positions: an output error on
    short stretches, with no derivative of the data, so white position noise leaves
    it unbiased.  Windows with an event inside (their residual RMS beyond three
    times the median window's) are set aside and the fit repeated.

    :param stretches: as :func:`recurrence_fit`
    :param tau: the time step T [s]
    :param start: the seven combinations to start from (as :func:`recurrence_fit`)
    :param noise: the position noise [m] (sets which steps surely slide)
    :param lengths: the window lengths [steps] (the shortest is the least run used)
    :returns: (the combinations (7,), the windows' steps per group x, y, u, w, numbers:
        ``windows``, ``rms_m``, ``sigma2`` the residual variance per degree of
        freedom [m^2], ``jac`` the residuals' Jacobian in the combinations (the
        covariance is sigma2 (J^T J)^-1), ``rank``)
    """
    optimize = __import__('scipy.optimize', fromlist=['least_squares'])
    wins = [_windows(stretches, axis, lengths, noise) for axis in (0, 1)]
    counts = np.zeros(4)
    theta = np.array(start, dtype=np.float64)
    info: Dict[str, object] = {'windows': 0, 'rms_m': math.inf, 'sigma2': math.inf,
                               'jac': None, 'rank': 0}
    for _ in range(3):
        n_win = _count(wins)
        if n_win < 8:
            return theta, counts, info
        scale = np.abs(theta)
        sol = optimize.least_squares(lambda z: _window_residuals(z * scale, wins, tau),
                                     theta / scale, method='lm', x_scale='jac',
                                     xtol=1e-12, ftol=1e-12, gtol=1e-12)
        theta = sol.x * scale
        # Set aside the windows with an event left in, then fit again without them.
        r = _window_residuals(theta, wins, tau)
        # Per window the residual RMS per degree of freedom (L + 1 samples, two taken
        # by the start), against the axis' median window over every length.
        pos, changed = 0, False
        for axis in (0, 1):
            if wins[axis] is None:
                continue
            per = []
            for qw, _, _ in wins[axis]:
                block = r[pos:pos + qw.size].reshape(qw.shape)
                per.append(np.sqrt(np.sum(block ** 2, axis=1) / (qw.shape[1] - 2)))
                pos += qw.size
            limit = 3.0 * np.median(np.concatenate(per)) + 1e-15
            kept = []
            for win, rms in zip(wins[axis], per):
                keep = rms <= limit
                changed = changed or not keep.all()
                if keep.any():
                    kept.append(tuple(a[keep] for a in win))
            wins[axis] = kept or None
        if not changed:
            break
    r = _window_residuals(theta, wins, tau)
    n_win = _count(wins)
    dof = max(len(r) - 2 * n_win - len(theta), 1)
    jac = sol.jac / scale
    sv = np.linalg.svd(jac / np.maximum(np.linalg.norm(jac, axis=0), 1e-300),
                       compute_uv=False)
    for axis in (0, 1):
        if wins[axis] is not None:
            counts[list(_ROW_GROUPS[axis])] += sum(w[1].size for w in wins[axis])
    info.update(windows=n_win, rms_m=float(np.sqrt(np.mean(r * r))),
                sigma2=float(r @ r) / dof, jac=jac,
                rank=int(np.sum(sv > 1e-8 * sv[0])) if sv[0] > 0 else 0)
    return theta, counts, info
