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
An input designed to identify every default free parameter (README, Identification).

Two parts, in time order:

* **sliding** (the first ``SLIDING_SHARE`` of the duration): held voltage
  levels of 0.25-0.6 s, well beyond the dead zone, in six patterns (each motor
  alone, both together along x, along y, and two mixed), with rests between:
  every group slides in both directions, with transients that separate the
  masses from the damping.  Each level's sign is chosen, by simulating the
  prior, to bring the collar back toward its start, so the motion stays inside
  the travel limits;
* **breakaway ramps** (the rest): for each facet of the holding octagon (x, y,
  u, w) and both signs, from rest, a push along the facet's normal rising slowly
  through the prior's breakaway level, in ``RAMP_PIECES`` pieces that each
  start from rest, so the collar slides only briefly after breaking away.  The
  ramps span 0.4x to 2.5x the prior's threshold: a static coefficient is
  bracketed by one voltage step of its ramp, so the ramp slope sets the
  precision (see :func:`ramp_resolution`).
"""

import math
from typing import List, Optional, Sequence, Tuple

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.model.dead_zone import facet_bounds, holding_extent
from corexy_sim.model.dynamics import input_gain
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np

#: Share of the duration spent on the sliding part: HEAD_SHARE of it first, the rest
#: last, so that the held-out end of a recording (identify's default: the last 25 %)
#: is sliding, which judges the fit, and every ramp and sweep is in the fitted part.
SLIDING_SHARE = 0.35
HEAD_SHARE = 0.05
#: A second pass (``brackets`` given) spends less on sliding and sweeps (the first
#: pass fitted the smooth parameters) and more on its fine ramps: shares of
#: (head sliding, sweeps, tail sliding).
REFINE_SHARES = (0.0, 0.1, 0.3)
#: Half the sliding levels are up to this many times further beyond the prior's dead zone.
LEVEL_REACH = 4.0
#: Share spent sliding along one axis while the other push sweeps (see _sweeps).
SWEEP_SHARE = 0.2
#: Length of one sweep [s]: slow next to the mechanical time constant, so that the
#: sliding axis' rate reaches zero while the swept push is still inside the window.
SWEEP_SECONDS = 1.0
_KICK = 30    # steps of the kick that starts a slide
#: Each ramp is cut into this many pieces, each from rest.
RAMP_PIECES = 6
#: The ramps span this range of the prior's threshold: the issue's machines (friction
#: 0.3x-3x, tensions 0.5-3 N against the prior's 1 N) have facets at 0.15x-9x of Table 1's.
RAMP_SPAN = (0.13, 10.0)
#: A second pass's fine ramp spans the first fit's bracket widened by this share of
#: its width on either side (and 0.1 % of the support), in case the bracket was tight.
REFINE_MARGIN = 0.5
#: A second pass aims at points spread over this share of a facet's support along a
#: short facet (see _fine_aims), at most FINE_MAX_AIMS + 1 of them.
FINE_AIM_SPREAD = 0.02
FINE_MAX_AIMS = 8
#: Aim points along each facet, in units of the sum of the capacities (see the ramps).
RAMP_OFFSETS = (0.0, 0.3, -0.3)
_DIRECTIONS = ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0))
#: Facet normals n_d (x, y, u, w) in the plane of generalized force (B v).
_NORMALS = ((0.0, 1.0), (-1.0, 0.0), (-1.0, 1.0), (1.0, 1.0))


def _volts(p: CoreXYParams, fx: float, fy: float) -> Tuple[float, float]:
    g = input_gain(p)
    return (fx + fy) / (2.0 * g), (fx - fy) / (2.0 * g)


def _coarse_pieces(per_ramp: int) -> Tuple[int, int]:
    """Return (pieces, slow steps per piece) of a facet's coarse ramps (0 if too short)."""
    per_sign = per_ramp // (2 * len(RAMP_OFFSETS))
    pieces = min(RAMP_PIECES, per_sign // (_RISE + _REST + _MIN_SLOW))
    if pieces < 2:
        return 0, 0
    return pieces, per_sign // pieces - _RISE - _REST


def ramp_resolution(params: CoreXYParams, duration: float) -> List[float]:
    """
    Return each facet's support bracket width [N m] a first-pass excitation gives.

    For a machine whose facet support is the prior's: one step of the geometric
    ramp at that level (the relative step is the same at every level).

    :param params: the prior the excitation is designed for
    :param duration: the excitation's length [s]
    :returns: four widths (x, y, u, w)
    """
    n = int(round(duration / params.time_step))
    pieces, slow = _coarse_pieces(_ramp_steps(n))
    supports = facet_bounds(group_capacities(params))
    if not pieces:
        return [math.nan] * 4
    step = (RAMP_SPAN[1] / RAMP_SPAN[0]) ** (1.0 / (pieces * (slow - 1))) - 1.0
    return [s * step for s in supports]


_RISE = 5     # steps of the quick rise to a piece's first level
_MIN_SLOW = 40   # fewest steps of a coarse piece's slow part
_REST = 80    # steps at 0 V after each piece (the collar stops: 1.5 mechanical time constants)
_FINE_REST = 200   # steps at 0 V after a fine ramp (it may break away high and slide fast)


def design_excitation(params: CoreXYParams, duration: float, seed: int,
                      brackets: Optional[Sequence[Tuple[float, float]]] = None) -> np.ndarray:
    """
    Design the identification input for a machine like ``params``.

    Without ``brackets`` this is the first pass (the shipped excitation): its ramps
    span :data:`RAMP_SPAN` of the prior's thresholds, so that a machine whose dead
    zone is far from the prior's (0.15x-9x) still breaks away through every facet.
    With ``brackets`` (each facet support's interval from a first fit, e.g.
    ``result.info['support_brackets_Nm']``) it is a second pass designed from that
    fit: ``params`` should then be the fitted set, and each facet gets one slow
    linear ramp per sign across its bracket (widened by :data:`REFINE_MARGIN`), so
    the voltage step per time step, and with it the static coefficients' bracket,
    shrinks by the ramp's length in steps (see :func:`refine_resolution`).

    :param params: the prior (its dead zone places the ramps, its travel limits bound
        the motion, its ``time_step`` is the sample time)
    :param duration: length [s], at least 4 s
    :param seed: seed of the random level sequence
    :param brackets: optional, four (low, high) facet supports [N m] in x, y, u, w
        order; a side that is not finite (0 or inf) gives that facet the coarse ramps
    :returns: voltages [V], shape (n, 2), n = round(duration / time_step)
    :raises InputError: on a bad duration, seed or bracket, or if the prior's simulated
        motion leaves the travel limits (give a longer travel or a shorter duration)
    """
    _check_design_args(params, duration, seed, brackets)
    tau = params.time_step
    n = int(round(duration / tau))
    rng = np.random.default_rng(seed)
    out = np.zeros((n, 2))
    dev = CoreXYDevice(params)
    home = (dev.x, dev.y)
    n_head, n_sweep, n_tail = _layout(n, brackets is not None)
    k = _sliding(params, dev, home, out, rng, 0, n_head)
    k = _sweeps(params, dev, home, out, k, n_sweep)
    per_ramp = _ramp_steps(n, brackets is not None)
    for d in range(4):
        bracket = None if brackets is None else brackets[d]
        if bracket is not None and 0.0 < bracket[0] <= bracket[1] < math.inf:
            k = _fine_ramps(params, dev, home, out, k, per_ramp, d, bracket)
        else:
            k = _coarse_ramps(params, dev, home, out, k, per_ramp, d, duration)
    for _ in range(max(n - n_tail - k, 0)):
        dev.step(0.0, 0.0)
    _sliding(params, dev, home, out, rng, n - n_tail, n)
    _check_travel(params, out)
    return out


def _check_design_args(params, duration, seed, brackets) -> None:
    if not isinstance(params, CoreXYParams):
        raise InputError('params', params, 'must be a CoreXYParams')
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) \
            or not math.isfinite(duration) or duration < 4.0:
        raise InputError('duration', duration, 'must be a number >= 4 [s]')
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError('seed', seed, 'must be an int >= 0')
    if brackets is None:
        return
    try:
        arr = np.asarray(brackets, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError('brackets', brackets, 'must be four (low, high) pairs [N m]')
    if arr.shape != (4, 2) or np.isnan(arr).any() or (arr < 0.0).any():
        raise InputError('brackets', brackets, 'must be four (low, high) pairs [N m], >= 0')


def _layout(n: int, refine: bool) -> Tuple[int, int, int]:
    """Return the steps of (head sliding, sweeps, tail sliding) of an n-step excitation."""
    if refine:
        return tuple(int(share * n) for share in REFINE_SHARES)
    head = int(HEAD_SHARE * n)
    return head, int(SWEEP_SHARE * n), int(SLIDING_SHARE * n) - head


def _ramp_steps(n: int, refine: bool = False) -> int:
    """Return the steps of one facet's ramps in an n-step excitation."""
    return (n - sum(_layout(n, refine))) // 4


def _sliding(params: CoreXYParams, dev: CoreXYDevice, home: Tuple[float, float],
             out: np.ndarray, rng: np.random.Generator, k: int, n_slide: int) -> int:
    # Held levels beyond the dead zone from step k up to step n_slide, each sign
    # toward the start.
    tau = params.time_step
    g = input_gain(params)
    caps = group_capacities(params)
    patterns = ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0), (1.0, 0.5), (0.5, -1.0))
    while k < n_slide:
        length = min(int(rng.uniform(0.15, 0.4) / tau), n_slide - k)
        pat = patterns[rng.integers(len(patterns))]
        # Beyond the holding set along this push (1.15x-1.8x), so the collar moves
        # at a machine's pace and the kinetic friction is a fair share of the force.
        fx, fy = g * (pat[0] + pat[1]), g * (pat[0] - pat[1])
        # Half the levels reach further (up to 6x), for a machine whose dead zone is
        # well beyond the prior's (the range: up to 9x).
        far = LEVEL_REACH if rng.random() < 0.5 else 1.0
        level = rng.uniform(1.15, 1.8) * far ** rng.random() * holding_extent(caps, fx, fy)
        best = None
        for sign in (1.0, -1.0):
            trial = _clone(dev)
            v = (sign * level * pat[0], sign * level * pat[1])
            for _ in range(length):
                trial.step(v[0], v[1])
            dist = math.hypot(trial.x - home[0], trial.y - home[1])
            if best is None or dist < best[0]:
                best = (dist, v)
        v = best[1]
        for i in range(length):
            out[k + i] = v
            dev.step(v[0], v[1])
        k += length
        rest = min(int(rng.uniform(0.1, 0.2) / tau), n_slide - k)
        for i in range(rest):
            dev.step(0.0, 0.0)
        k += rest
    return k


def _play(params: CoreXYParams, dev: CoreXYDevice, out: np.ndarray, k: int, end: int,
          lams: np.ndarray, ax: float, ay: float) -> int:
    """Append the pushes lam (ax, ay) [N m] (as voltages) from step k, up to ``end``."""
    for lam in lams:
        if k >= end:
            break
        v = _volts(params, lam * ax, lam * ay)
        out[k] = v
        dev.step(v[0], v[1])
        k += 1
    return k


def _first_sign(dev: CoreXYDevice, home: Tuple[float, float], ax: float, ay: float) -> float:
    # Out and back: the sign that first heads toward the start.
    return -1.0 if (dev.x - home[0]) * ax + (dev.y - home[1]) * ay > 0.0 else 1.0


def _coarse_ramps(params: CoreXYParams, dev: CoreXYDevice, home: Tuple[float, float],
                  out: np.ndarray, k: int, per_ramp: int, d: int, duration: float) -> int:
    # Aim at the middle of facet d (for the prior) and at points along the facet
    # beyond it: the push leaves the octagon through facet d, so the collar breaks
    # away along group d's line with d holding, and the breakaway bounds that
    # facet's support alone.  The offsets matter for the short facets (y, and x
    # when one belt's friction dominates): another machine's facet sits elsewhere.
    caps = group_capacities(params)
    pieces, slow = _coarse_pieces(per_ramp)
    if not pieces:
        raise InputError('duration', duration, 'is too short for the breakaway ramps')
    end = k + per_ramp
    mx, my = facet_middle(caps, d)
    dx_, dy_ = _DIRECTIONS[d]
    reach = sum(caps) / math.hypot(dx_, dy_)
    levels = np.geomspace(RAMP_SPAN[0], RAMP_SPAN[1], pieces + 1)
    for offset in RAMP_OFFSETS:
        ax, ay = mx + offset * reach * dx_, my + offset * reach * dy_
        for j in range(pieces):
            first = _first_sign(dev, home, ax, ay)
            for sign in (first, -first):
                ramp = np.concatenate([np.linspace(0.0, levels[j], _RISE, endpoint=False),
                                       np.geomspace(levels[j], levels[j + 1], slow),
                                       np.zeros(_REST)])
                k = _play(params, dev, out, k, end, sign * ramp, ax, ay)
    return k


def _fine_aims(caps: Tuple[float, float, float, float], d: int) -> List[float]:
    """Return the offsets along facet d [N m] a second pass aims its fine ramps at."""
    # A short facet (length 2 c_d |d|, e.g. y when c_y is small next to |c_u - c_w|)
    # can sit further from the fitted one's middle than its own half length when the
    # first fit is a little off: aims spread over FINE_AIM_SPREAD of the support, a
    # facet length and a half apart, so one of them crosses it.
    half = caps[d] * math.hypot(*_DIRECTIONS[d])
    spread = FINE_AIM_SPREAD * facet_bounds(caps)[d]
    m = 0 if half >= spread else min(int(math.ceil(spread / (1.5 * half))), FINE_MAX_AIMS // 2)
    return [1.5 * half * j for j in range(-m, m + 1)]


def _fine_ramps(params: CoreXYParams, dev: CoreXYDevice, home: Tuple[float, float],
                out: np.ndarray, k: int, per_ramp: int, d: int,
                bracket: Tuple[float, float]) -> int:
    # Linear ramps through facet d (of the fitted machine), across the bracket a
    # first fit gave its support: every step's push is one step higher, so the
    # breakaway step brackets S_d to (width / steps).  One ramp per sign through the
    # middle of a long facet; one per aim (signs alternating) along a short one.
    caps = group_capacities(params)
    mx, my = facet_middle(caps, d)
    nx, ny = _NORMALS[d]
    reach = abs(nx * mx + ny * my)        # |n_d . a| = S_d of params at lam = 1
    if reach <= 0.0:
        return k
    aims = _fine_aims(caps, d)
    pushes = 2 if len(aims) == 1 else len(aims)
    lo, hi = bracket
    width = hi - lo
    a = max(lo - REFINE_MARGIN * width - 1e-3 * lo, 0.5 * lo) / reach
    b = (hi + REFINE_MARGIN * width + 1e-3 * hi) / reach
    slow = per_ramp // pushes - _RISE - _FINE_REST
    if slow < 10:
        raise InputError('duration', per_ramp, 'is too short for the fine ramps')
    end = k + per_ramp
    dx_, dy_ = _DIRECTIONS[d]
    norm = math.hypot(dx_, dy_)
    for j in range(pushes):
        off = aims[j % len(aims)]
        ax, ay = mx + off * dx_ / norm, my + off * dy_ / norm
        # Along the facet the push's normal part is still reach at lam = 1.
        sign = _first_sign(dev, home, ax, ay)
        ramp = np.concatenate([np.linspace(0.0, a, _RISE, endpoint=False),
                               np.linspace(a, b, slow), np.zeros(_FINE_REST)])
        k = _play(params, dev, out, k, end, sign * ramp, ax, ay)
    return k


def refinement_brackets(fitted: CoreXYParams, lower: Sequence[float],
                        upper: Sequence[float]) -> List[Tuple[float, float]]:
    """
    Return the facet support intervals [N m] a second pass should ramp across.

    A facet the first recording bracketed keeps its bracket; one it bounded from
    one side only (no breakaway that could be told from the other facets', e.g. a
    short facet the first pass's aims missed) gets the fitted support +-3 % within
    the side that is known.

    :param fitted: the first fit's parameter set (``result.params``)
    :param lower: the four proved lower bounds (x, y, u, w) [N m] (0: none)
    :param upper: the four proved upper bounds [N m] (inf: none)
    :returns: four (low, high) pairs, 0 < low <= high < inf
    """
    supports = facet_bounds(group_capacities(fitted))
    out = []
    for s, lo, hi in zip(supports, lower, upper):
        if 0.0 < lo <= hi < math.inf:
            out.append((float(lo), float(hi)))
            continue
        a = max(float(lo), 0.97 * s) if lo > 0.0 else 0.97 * s
        b = min(float(hi), 1.03 * max(s, a)) if math.isfinite(hi) else 1.03 * max(s, a)
        out.append((a, max(a, b)))
    return out


def refine_resolution(params: CoreXYParams, duration: float,
                      brackets: Sequence[Tuple[float, float]]) -> List[float]:
    """
    Return each facet's support bracket width [N m] a second-pass excitation gives.

    :param params: the fitted set the second pass is designed from
    :param duration: the second pass's length [s]
    :param brackets: the first fit's facet support intervals (x, y, u, w) [N m]
    :returns: four widths: one step of the fine ramp in |n_d . F| (nan for a facet
        without a finite bracket, which gets the coarse ramps)
    """
    n = int(round(duration / params.time_step))
    per_ramp = _ramp_steps(n, True)
    caps = group_capacities(params)
    out = []
    for d, (lo, hi) in enumerate(brackets):
        aims = len(_fine_aims(caps, d))
        slow = per_ramp // (2 if aims == 1 else aims) - _RISE - _FINE_REST
        if not 0.0 < lo <= hi < math.inf:
            out.append(math.nan)
            continue
        width = hi - lo
        a = max(lo - REFINE_MARGIN * width - 1e-3 * lo, 0.5 * lo)
        b = hi + REFINE_MARGIN * width + 1e-3 * hi
        out.append((b - a) / max(slow - 1, 1))
    return out


def _sweeps(p: CoreXYParams, dev: CoreXYDevice, home: Tuple[float, float], out: np.ndarray,
            k: int, count: int) -> int:
    # While the collar slides along x, the y group holds |s (k_u - k_w) - F_y| up to
    # c_y: a window of F_y 2 c_y wide around s (k_u - k_w), which no push from rest
    # finds when c_y is small next to c_u - c_w (facet y of the octagon is short).  A
    # sweep of F_y across +-(c_u + c_w) under an F_x beyond the octagon (the collar
    # cannot stop) passes through the window: y sticks on entering it and breaks free
    # on leaving it, bounding c_y from both sides.  The same for x during slides along y.
    caps = group_capacities(p)
    kin = group_capacities(p, kinetic=True)
    supports = facet_bounds(caps)
    # The window's centre s (k_u - k_w) lies within +-(k_u + k_w).
    span = 1.2 * (kin[2] + kin[3])
    kick = _KICK
    per = int(round(SWEEP_SECONDS / p.time_step)) + kick + _REST
    pieces = max(count // per, 1)
    sweep = per - _REST - kick
    end = k + count
    for j in range(pieces):
        axis = j % 2                       # 0: slide along x (sweep F_y); 1: along y
        first = 1.0 if (dev.x, dev.y)[axis] - home[axis] < 0.0 else -1.0
        # A kick beyond the octagon's extent along the axis (S_y along x, S_x along y)
        # starts the slide; then a push just beyond the line's kinetic friction keeps
        # it going slowly (levels for machines with up to 2x the prior's friction).
        extent = supports[1] if axis == 0 else supports[0]
        line = kin[0] + kin[2] + kin[3] if axis == 0 else kin[1] + kin[2] + kin[3]
        level = (1.2, 1.6, 2.2)[(j // 2) % 3]
        push = first * level * line
        other = np.linspace(-span, span, max(sweep, 2)) * (1.0 if (j // 6) % 2 == 0 else -1.0)
        for i in range(per):
            if k >= end or k >= len(out):
                return k
            if i < kick:
                main, side = first * 1.3 * max(extent, level * line), other[0]
            elif i < kick + sweep:
                main, side = push, other[i - kick]
            else:
                main = side = 0.0
            fx, fy = (main, side) if axis == 0 else (side, main)
            v = _volts(p, fx, fy)
            out[k] = v
            dev.step(v[0], v[1])
            k += 1
    return k


def facet_middle(caps: Tuple[float, float, float, float], d: int) -> Tuple[float, float]:
    """
    Return the middle of the holding octagon's facet d [N m] (x, y, u, w order).

    The facet perpendicular to n_d is parallel to group d's direction; its middle
    is sum over the other groups e of c_e sign(n_d . e) e.
    """
    nx, ny = _NORMALS[d]
    mx = my = 0.0
    for c, (a, b) in zip(caps, ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0))):
        dot = nx * a + ny * b
        sgn = (dot > 0.0) - (dot < 0.0)
        mx += c * sgn * a
        my += c * sgn * b
    return mx, my


def _clone(dev: CoreXYDevice) -> CoreXYDevice:
    c = CoreXYDevice(dev.params, x=dev.x, y=dev.y)
    c.dx, c.dy, c.flags = dev.dx, dev.dy, dev.flags
    return c


def _check_travel(p: CoreXYParams, volts: np.ndarray) -> None:
    if not any(math.isfinite(getattr(p, n)) for n in ('x_min', 'x_max', 'y_min', 'y_max')):
        return
    dev = CoreXYDevice(p)
    for a, b in volts.tolist():
        dev.step(a, b)
        if dev.at_x_min or dev.at_x_max or dev.at_y_min or dev.at_y_max:
            raise InputError('excitation', f't = {dev.t:.3f} s',
                             'the prior reaches a travel limit under the designed input; '
                             'widen the limits or shorten the duration')
