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
from typing import List, Tuple

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.model.dead_zone import facet_bounds, holding_extent
from corexy_sim.model.dynamics import input_gain
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np

#: Share of the duration spent on the sliding part.
SLIDING_SHARE = 0.3
#: Share spent sliding along one axis while the other push sweeps (see _sweeps).
SWEEP_SHARE = 0.2
#: Length of one sweep [s]: slow next to the mechanical time constant, so that the
#: sliding axis' rate reaches zero while the swept push is still inside the window.
SWEEP_SECONDS = 1.0
_KICK = 30    # steps of the kick that starts a slide
#: Each ramp is cut into this many pieces, each from rest.
RAMP_PIECES = 4
#: The ramps span this range of the prior's threshold.
RAMP_SPAN = (0.4, 2.5)
#: Aim points along each facet, in units of the sum of the capacities (see the ramps).
RAMP_OFFSETS = (0.0, 0.3, -0.3)
_DIRECTIONS = ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0))
#: Facet normals n_d (x, y, u, w) in the plane of generalized force (B v).
_NORMALS = ((0.0, 1.0), (-1.0, 0.0), (-1.0, 1.0), (1.0, 1.0))


def _volts(p: CoreXYParams, fx: float, fy: float) -> Tuple[float, float]:
    g = input_gain(p)
    return (fx + fy) / (2.0 * g), (fx - fy) / (2.0 * g)


def ramp_resolution(params: CoreXYParams, duration: float) -> List[float]:
    """
    Return each facet's support bracket width [N m] the ramps of an excitation give.

    :param params: the prior the excitation is designed for
    :param duration: the excitation's length [s]
    :returns: four widths (x, y, u, w): one ramp step of |n_d . F|
    """
    n = int(round(duration / params.time_step))
    ramp_steps = (n - int(SLIDING_SHARE * n) - int(SWEEP_SHARE * n)) // 4
    piece = ramp_steps // (2 * RAMP_PIECES * len(RAMP_OFFSETS)) - _RISE - _REST
    supports = facet_bounds(group_capacities(params))
    # A piece spans levels L_j .. L_j+1 of a geometric ladder over RAMP_SPAN.
    ratio = (RAMP_SPAN[1] / RAMP_SPAN[0]) ** (1.0 / RAMP_PIECES)
    return [s * RAMP_SPAN[1] * (1.0 - 1.0 / ratio) / max(piece, 1) for s in supports]


_RISE = 5     # steps of the quick rise to a piece's first level
_REST = 80    # steps at 0 V after each piece (the collar stops: 1.5 mechanical time constants)


def design_excitation(params: CoreXYParams, duration: float, seed: int) -> np.ndarray:
    """
    Design the identification input for a machine like ``params``.

    :param params: the prior (its dead zone places the ramps, its travel limits bound
        the motion, its ``time_step`` is the sample time)
    :param duration: length [s], at least 4 s
    :param seed: seed of the random level sequence
    :returns: voltages [V], shape (n, 2), n = round(duration / time_step)
    :raises InputError: on a bad duration or seed, or if the prior's simulated motion
        leaves the travel limits (give a longer travel or a shorter duration)
    """
    if not isinstance(params, CoreXYParams):
        raise InputError('params', params, 'must be a CoreXYParams')
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) \
            or not math.isfinite(duration) or duration < 4.0:
        raise InputError('duration', duration, 'must be a number >= 4 [s]')
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError('seed', seed, 'must be an int >= 0')
    tau = params.time_step
    n = int(round(duration / tau))
    rng = np.random.default_rng(seed)
    out = np.zeros((n, 2))
    g = input_gain(params)
    caps = group_capacities(params)
    dev = CoreXYDevice(params)
    home = (dev.x, dev.y)
    # -- sliding part: levels beyond the dead zone, sign toward the start ---------------
    n_slide = int(SLIDING_SHARE * n)
    patterns = ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0), (1.0, 0.5), (0.5, -1.0))
    k = 0
    while k < n_slide:
        length = min(int(rng.uniform(0.15, 0.4) / tau), n_slide - k)
        pat = patterns[rng.integers(len(patterns))]
        # Just beyond the holding set along this push (1.15x-1.8x), so the collar moves
        # at a machine's pace and the kinetic friction is a fair share of the force.
        fx, fy = g * (pat[0] + pat[1]), g * (pat[0] - pat[1])
        level = rng.uniform(1.15, 1.8) * holding_extent(caps, fx, fy)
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
    # -- sweeps: slide along one axis, sweep the other push through the stick window ------
    n_sweep = int(SWEEP_SHARE * n)
    k = _sweeps(params, dev, home, out, k, n_sweep)
    # -- ramps: each facet, both signs, in pieces from rest ------------------------------
    per_ramp = (n - k) // 4
    piece = per_ramp // (2 * RAMP_PIECES * len(RAMP_OFFSETS))
    slow = piece - _RISE - _REST
    if slow < 10:
        raise InputError('duration', duration, 'is too short for the breakaway ramps')
    for d in range(4):
        # Aim at the middle of facet d (for the prior) and at points along the facet
        # beyond it: the push leaves the octagon through facet d, so the collar breaks
        # away along group d's line with d holding, and the breakaway bounds that
        # facet's support alone.  The offsets matter for the short facets (y, and x
        # when one belt's friction dominates): another machine's facet sits elsewhere.
        mx, my = facet_middle(caps, d)
        dx_, dy_ = _DIRECTIONS[d]
        reach = sum(caps) / math.hypot(dx_, dy_)
        levels = np.geomspace(RAMP_SPAN[0], RAMP_SPAN[1], RAMP_PIECES + 1)
        for offset in RAMP_OFFSETS:
            ax, ay = mx + offset * reach * dx_, my + offset * reach * dy_
            for j in range(RAMP_PIECES):
                # Out and back: the sign that first heads toward the start.
                first = -1.0 if (dev.x - home[0]) * ax + (dev.y - home[1]) * ay > 0.0 else 1.0
                for sign in (first, -first):
                    ramp = np.concatenate([np.linspace(0.0, levels[j], _RISE, endpoint=False),
                                           np.linspace(levels[j], levels[j + 1], slow),
                                           np.zeros(_REST)])
                    for lam in ramp:
                        if k >= n:
                            break
                        v = _volts(params, sign * lam * ax, sign * lam * ay)
                        out[k] = v
                        dev.step(v[0], v[1])
                        k += 1
    _check_travel(params, out)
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
