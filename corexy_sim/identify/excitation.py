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
from corexy_sim.model.dead_zone import facet_bounds
from corexy_sim.model.dynamics import input_gain
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np

#: Share of the duration spent on the sliding part.
SLIDING_SHARE = 0.35
#: Each ramp is cut into this many pieces, each from rest.
RAMP_PIECES = 4
#: The ramps span this range of the prior's threshold.
RAMP_SPAN = (0.4, 2.5)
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
    ramp_steps = (n - int(SLIDING_SHARE * n)) // 8
    piece = ramp_steps // RAMP_PIECES - _RISE - _REST
    supports = facet_bounds(group_capacities(params))
    out = []
    for s in supports:
        span = (RAMP_SPAN[1] - RAMP_SPAN[0]) * s
        out.append(span / (RAMP_PIECES * max(piece, 1)))
    return out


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
    T = params.time_step
    n = int(round(duration / T))
    rng = np.random.default_rng(seed)
    out = np.zeros((n, 2))
    g = input_gain(params)
    caps = group_capacities(params)
    supports = facet_bounds(caps)
    dev = CoreXYDevice(params)
    x0, y0 = dev.x, dev.y
    center = (0.5 * (params.x_min + params.x_max) if math.isfinite(params.x_min + params.x_max)
              else x0,
              0.5 * (params.y_min + params.y_max) if math.isfinite(params.y_min + params.y_max)
              else y0)
    # -- sliding part: levels beyond the dead zone, sign toward the centre -------------
    n_slide = int(SLIDING_SHARE * n)
    # The largest push the octagon holds, in volts: levels go 1.3x-2.5x beyond it.
    hold = max(supports) / g
    patterns = ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0), (1.0, 0.5), (0.5, -1.0))
    k = 0
    while k < n_slide:
        length = min(int(rng.uniform(0.25, 0.6) / T), n_slide - k)
        pat = patterns[rng.integers(len(patterns))]
        level = rng.uniform(1.3, 2.5) * hold / max(abs(pat[0]) + abs(pat[1]), 1.0)
        best = None
        for sign in (1.0, -1.0):
            trial = _clone(dev)
            v = (sign * level * pat[0], sign * level * pat[1])
            for _ in range(length):
                trial.step(v[0], v[1])
            dist = math.hypot(trial.x - center[0], trial.y - center[1])
            if best is None or dist < best[0]:
                best = (dist, v)
        v = best[1]
        for i in range(length):
            out[k + i] = v
            dev.step(v[0], v[1])
        k += length
        rest = min(int(rng.uniform(0.1, 0.25) / T), n_slide - k)
        for i in range(rest):
            dev.step(0.0, 0.0)
        k += rest
    # -- ramps: each facet, both signs, in pieces from rest ------------------------------
    per_ramp = (n - k) // 8
    piece = per_ramp // RAMP_PIECES
    slow = piece - _RISE - _REST
    if slow < 10:
        raise InputError('duration', duration, 'is too short for the breakaway ramps')
    for d in range(4):
        nx, ny = _NORMALS[d]
        norm2 = nx * nx + ny * ny
        threshold = supports[d] / norm2
        levels = np.geomspace(RAMP_SPAN[0], RAMP_SPAN[1], RAMP_PIECES + 1) * threshold
        for sign in (1.0, -1.0):
            for j in range(RAMP_PIECES):
                ramp = np.concatenate([np.linspace(0.0, levels[j], _RISE, endpoint=False),
                                       np.linspace(levels[j], levels[j + 1], slow),
                                       np.zeros(_REST)])
                for lam in ramp:
                    if k >= n:
                        break
                    v = _volts(params, sign * lam * nx, sign * lam * ny)
                    out[k] = v
                    dev.step(v[0], v[1])
                    k += 1
    _check_travel(params, out)
    return out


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
