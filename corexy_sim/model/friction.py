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
Dry friction of the CoreXY: the twelve elements (Section 2.2) and their four groups.

Each element (ten pulleys, two rails) opposes its own rate with mu_k N when it
moves (Eq. 46) and up to mu_s N when it rests (Eq. 47), in the article's torque
units [N m].  The elements only see four directions of the collar velocity, so
they add up to four friction groups x, y, u = (1, 1) and w = (1, -1) with
capacities (c_x, c_y, c_u, c_w): every solver and the dead zone work on those.
"""

import math
from typing import NamedTuple, Tuple

from corexy_sim.model.kinematics import PULLEY_DIRECTIONS
from corexy_sim.model.params import CoreXYParams

#: Group name -> direction d: every element of the group has a rate proportional to d . dq.
GROUP_DIRECTIONS = {'x': (1.0, 0.0), 'y': (0.0, 1.0), 'u': (1.0, 1.0), 'w': (1.0, -1.0)}
#: Group names in the fixed order used by every tuple of four capacities.
GROUP_NAMES = ('x', 'y', 'u', 'w')

_SQRT2 = math.sqrt(2.0)


class FrictionElement(NamedTuple):
    """
    One dry-friction element with its generalized (torque-unit) capacities.

    ``direction`` (a, b): the element's rate is (a dx + b dy) / r for a pulley and
    a dx + b dy for a rail.  ``static`` and ``kinetic`` are the magnitudes [N m]
    of its generalized force: mu N rho for a pulley (rho the friction arm), mu N r
    for a rail (a force times the radius the article multiplies by).
    """

    name: str
    group: str
    direction: Tuple[int, int]
    normal_force: float
    static: float
    kinetic: float


def _group_of(direction: Tuple[int, int]) -> str:
    a, b = direction
    if b == 0:
        return 'x'
    if a == 0:
        return 'y'
    return 'u' if a == b else 'w'


def friction_elements(p: CoreXYParams) -> Tuple[FrictionElement, ...]:
    """
    Return the twelve friction elements of Section 2.2 for a parameter set.

    Normal forces: 2 P on a motor pulley, sqrt(2) P on the idlers (belts wrap
    them by about 90 degrees), m g on the horizontal rail, (M + m) g on the
    vertical rail.
    """
    elements = []
    for name, direction in PULLEY_DIRECTIONS.items():
        belt = name[0]
        tension = p.belt_tension_1 if belt == '1' else p.belt_tension_2
        normal = (2.0 if name.endswith('^0') else _SQRT2) * tension
        mu_s = getattr(p, f'mu_belt_{belt}_static')
        mu_k = getattr(p, f'mu_belt_{belt}_kinetic')
        elements.append(FrictionElement(
            'pulley_' + name, _group_of(direction), direction, normal,
            mu_s * normal * p.friction_arm, mu_k * normal * p.friction_arm))
    n_x = p.collar_mass * p.gravity
    n_y = (p.gantry_mass + p.collar_mass) * p.gravity
    r = p.pulley_radius
    elements.append(FrictionElement('rail_x', 'x', (1, 0), n_x, p.mu_rail_x_static * n_x * r,
                                    p.mu_rail_x_kinetic * n_x * r))
    elements.append(FrictionElement('rail_y', 'y', (0, 1), n_y, p.mu_rail_y_static * n_y * r,
                                    p.mu_rail_y_kinetic * n_y * r))
    return tuple(elements)


def group_capacities(p: CoreXYParams, kinetic: bool = False) -> Tuple[float, float, float, float]:
    """
    Sum each friction group's capacity [N m], in :data:`GROUP_NAMES` order (x, y, u, w).

    :param kinetic: the kinetic magnitudes instead of the static ones.
    """
    sums = dict.fromkeys(GROUP_NAMES, 0.0)
    for e in friction_elements(p):
        sums[e.group] += e.kinetic if kinetic else e.static
    return sums['x'], sums['y'], sums['u'], sums['w']


def _sign(value: float) -> float:
    return (value > 0.0) - (value < 0.0)


def element_forces(p: CoreXYParams, dx: float, dy: float,
                   ax: float = 0.0, ay: float = 0.0) -> Tuple[Tuple[float, float], ...]:
    """
    Generalized force (b_x, b_y) [N m] of each of the twelve elements.

    A moving element (rate != 0) gives kinetic friction against its rate
    (Eq. 46); a resting one gives its full static friction against the direction
    it would start to move, the sign of its rate under the trial acceleration
    (ax, ay) (Eq. 47), and nothing if that is zero.

    :param dx: collar x velocity [m/s]
    :param dy: collar y velocity [m/s]
    :param ax: trial x acceleration [m/s^2], used only for resting elements
    :param ay: trial y acceleration [m/s^2], used only for resting elements
    :returns: one (b_x, b_y) pair per element, :func:`friction_elements` order
    """
    out = []
    for e in friction_elements(p):
        a, b = e.direction
        rate = a * dx + b * dy
        if rate != 0.0:
            mag = e.kinetic * _sign(rate)
        else:
            mag = e.static * _sign(a * ax + b * ay)
        out.append((-mag * a, -mag * b))
    return tuple(out)


def article_torque_bounds(capacities: Tuple[float, float, float, float]) -> Tuple[float, float]:
    """
    Return the article's torque bounds (b_s1, b_s2) [N m] for a push along one axis alone.

    Every x, u and w element resists a push along x; every y, u and w element a
    push along y (Eq. 51 with the signs of Eqs. 47-49).
    """
    cx, cy, cu, cw = capacities
    return cx + cu + cw, cy + cu + cw
