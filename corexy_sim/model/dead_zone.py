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
The coupled dead zone (the article's Section 3.3, Eqs. 48-58; README, 'The model in a paragraph').

Two descriptions of the set of inputs that cannot move a resting collar:

* the article's per-axis test: axis x holds while |v_x| <= |b_s1| and axis y
  while |v_y| <= |b_s2| (Eqs. 52-53), a rectangle whose half-sides are the
  "torque bounds" b_s1 = c_x + c_u + c_w and b_s2 = c_y + c_u + c_w;
* the exact holding set: static friction of the four groups can hold exactly
  the generalized forces sum_d lambda_d d with |lambda_d| <= c_d, a zonotope
  (an octagon) inscribed in that rectangle.

Capacities are tuples (c_x, c_y, c_u, c_w) [N m] (see
:func:`corexy_sim.model.friction.group_capacities`); forces are generalized torques
(v_x, v_y) = B v [N m] (Eq. 50).
"""

import math
from typing import List, Sequence, Tuple

from corexy_sim.model.dynamics import check_derived, input_gain
from corexy_sim.model.friction import article_torque_bounds, group_capacities, GROUP_DIRECTIONS
from corexy_sim.model.params import CoreXYParams

Capacities = Sequence[float]

_DIRECTIONS = tuple(GROUP_DIRECTIONS.values())
#: One normal per group, perpendicular to its direction: the octagon's facet normals.
_NORMALS = tuple((-b, a) for a, b in _DIRECTIONS)


def article_voltage_bounds(capacities: Capacities, gain: float) -> Tuple[float, float]:
    """
    Return the article's voltage bounds (Eq. 58, with B^-1 = R / (2 Kt) [[1, 1], [1, -1]]).

    :param gain: Kt / R [N m / V]
    :returns: (bound on |v1 + v2|, bound on |v1 - v2|) [V]
    """
    b1, b2 = article_torque_bounds(capacities)
    return b1 / gain, b2 / gain


def facet_bounds(capacities: Capacities) -> Tuple[float, float, float, float]:
    """
    Return the octagon's support along each facet normal, one per group (x, y, u, w).

    For the normal n_d perpendicular to group d, a force F is held only if
    |n_d . F| <= sum_e c_e |n_d . e|.  The normals are unnormalized:
    (0, 1), (-1, 0), (-1, 1) and (1, 1).
    """
    return tuple(sum(c * abs(n[0] * e[0] + n[1] * e[1]) for c, e in zip(capacities, _DIRECTIONS))
                 for n in _NORMALS)


def in_holding_set(capacities: Capacities, fx: float, fy: float) -> bool:
    """
    Test whether static friction can hold the push (fx, fy) [N m] at rest (the exact test).

    The zonotope's facets are perpendicular to its generators, so four
    inequalities decide membership.
    """
    for n, k in zip(_NORMALS, facet_bounds(capacities)):
        if abs(n[0] * fx + n[1] * fy) > k:
            return False
    return True


def holding_extent(capacities: Capacities, dx: float, dy: float) -> float:
    """
    Return the largest t >= 0 with t (dx, dy) in the holding set.

    :param dx: x component of the push direction (any length, not both zero)
    :param dy: y component of the push direction
    """
    best = math.inf
    for n, k in zip(_NORMALS, facet_bounds(capacities)):
        proj = abs(n[0] * dx + n[1] * dy)
        if proj > 0.0:
            best = min(best, k / proj)
    return best


def holding_octagon(capacities: Capacities) -> List[Tuple[float, float]]:
    """
    Return the vertices of the exact holding set [N m], counter-clockwise.

    A zonotope with generators g_d = c_d d (turned into the upper half plane and
    sorted by angle) has vertices sum(g) - 2 (g_1 + ... + g_k), then back up.
    Groups with zero capacity are left out, so the polygon has up to 8 vertices.
    """
    gens = []
    for c, (a, b) in zip(capacities, _DIRECTIONS):
        if c <= 0.0:
            continue
        gx, gy = c * a, c * b
        if gy < 0.0 or (gy == 0.0 and gx < 0.0):
            gx, gy = -gx, -gy
        gens.append((math.atan2(gy, gx), gx, gy))
    gens.sort()
    if not gens:
        return [(0.0, 0.0)]
    px = sum(g[1] for g in gens)
    py = sum(g[2] for g in gens)
    vertices = []
    for sign in (-2.0, 2.0):
        for _, gx, gy in gens:
            vertices.append((px, py))
            px += sign * gx
            py += sign * gy
    return vertices


def motor_bounds(capacities: Capacities, gain: float) -> Tuple[float, float]:
    """
    Return the largest |v_1| (with v_2 = 0) and |v_2| (with v_1 = 0) the exact set holds [V].

    Motor 1 alone pushes along u = (1, 1), motor 2 alone along w = (1, -1).

    :param gain: Kt / R [N m / V]
    """
    return (holding_extent(capacities, 1.0, 1.0) / gain,
            holding_extent(capacities, 1.0, -1.0) / gain)


def summary(p: CoreXYParams) -> dict:
    """
    Return the dead zone of a parameter set as plain data (SI units).

    Keys: ``group_capacities`` and ``group_capacities_kinetic`` (x, y, u, w)
    [N m], ``torque_bounds`` (x: b_s1, y: b_s2) [N m], ``voltage_bounds`` (sum:
    on |v1 + v2|, diff: on |v1 - v2|) [V], ``motor_bounds`` (v1, v2) [V] and
    ``octagon`` (vertices [v_x, v_y] [N m], counter-clockwise).

    :raises ParameterError: if a derived quantity is out of range
        (:func:`corexy_sim.model.dynamics.check_derived`)
    """
    check_derived(p)
    caps = group_capacities(p)
    gain = input_gain(p)
    b1, b2 = article_torque_bounds(caps)
    vs, vd = article_voltage_bounds(caps, gain)
    m1, m2 = motor_bounds(caps, gain)
    return {
        'group_capacities': dict(zip('xyuw', caps)),
        'group_capacities_kinetic': dict(zip('xyuw', group_capacities(p, kinetic=True))),
        'torque_bounds': {'x': b1, 'y': b2},
        'voltage_bounds': {'sum': vs, 'diff': vd},
        'motor_bounds': {'v1': m1, 'v2': m2},
        'octagon': [[vx, vy] for vx, vy in holding_octagon(caps)],
    }
