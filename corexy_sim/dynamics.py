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
Dynamics of the CoreXY (the article's Eqs. 15-39) in the article's torque units.

The article multiplies every force balance by the pulley radius r, so the
equation of motion (Eq. 34) reads ``M ddq = C dq + b + B v`` in [N m] with
q = (x, y) [m].  Friction enters through twelve elements (ten pulleys, two rails);
each opposes its own rate, and its generalized force is its torque times the
rate's coefficient (virtual work).  The elements only see four directions of the
collar velocity, the friction groups x, y, u and w (see MODEL.md).
"""

import math
from typing import NamedTuple, Tuple

from corexy_sim.kinematics import PULLEY_DIRECTIONS
from corexy_sim.params import CoreXYParams
import numpy as np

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


def mass_matrix(p: CoreXYParams) -> np.ndarray:
    """Return the inertia matrix M of Eq. 36 [kg m], shape (2, 2)."""
    return np.diag(mass_diagonal(p))


def mass_diagonal(p: CoreXYParams) -> Tuple[float, float]:
    """Return the diagonal of M (Eq. 36) [kg m]: (m r + 8J'/r + 2J/r, (M+m) r + 4J'/r + 2J/r)."""
    r, j, jp = p.pulley_radius, p.rotor_inertia, p.pulley_inertia
    return (p.collar_mass * r + 8.0 * jp / r + 2.0 * j / r,
            (p.gantry_mass + p.collar_mass) * r + 4.0 * jp / r + 2.0 * j / r)


def damping_coefficient(p: CoreXYParams) -> float:
    """Return the diagonal entry of C (Eq. 37), -2 Kt Ke / (r R) [N s] (negative)."""
    return -2.0 * p.torque_constant * p.back_emf_constant / (p.pulley_radius * p.motor_resistance)


def damping_matrix(p: CoreXYParams) -> np.ndarray:
    """Return the velocity matrix C of Eq. 37 [N s], shape (2, 2)."""
    return np.eye(2) * damping_coefficient(p)


def input_gain(p: CoreXYParams) -> float:
    """Return Kt / R [N m / V], the scale of the input matrix B (Eq. 38)."""
    return p.torque_constant / p.motor_resistance


def input_matrix(p: CoreXYParams) -> np.ndarray:
    """Return the input matrix B of Eq. 38 [N m / V], shape (2, 2)."""
    return input_gain(p) * np.array([[1.0, 1.0], [1.0, -1.0]])


def generalized_input(gain: float, v1: float, v2: float) -> Tuple[float, float]:
    """
    Generalized motor torques (v_x, v_y) = B v [N m] (Eq. 50).

    :param gain: Kt / R [N m / V]
    :param v1: motor 1 voltage [V]
    :param v2: motor 2 voltage [V]
    """
    return gain * (v1 + v2), gain * (v1 - v2)


def motor_currents(p: CoreXYParams, v1: float, v2: float,
                   dx: float, dy: float) -> Tuple[float, float]:
    """
    Armature currents i_k = (v_k - Ke omega_k) / R [A] (Eqs. 32-33).

    :param v1: motor 1 voltage [V]
    :param v2: motor 2 voltage [V]
    :param dx: collar x velocity [m/s]
    :param dy: collar y velocity [m/s]
    """
    r, ke, res = p.pulley_radius, p.back_emf_constant, p.motor_resistance
    return (v1 - ke * (dx + dy) / r) / res, (v2 - ke * (dx - dy) / r) / res


def saturate(v: float, limit: float) -> float:
    """Clip a voltage [V] to [-limit, limit]."""
    if v > limit:
        return limit
    if v < -limit:
        return -limit
    return v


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


def generalized_friction(p: CoreXYParams, dx: float, dy: float,
                         ax: float = 0.0, ay: float = 0.0) -> Tuple[float, float]:
    """
    Sum of :func:`element_forces`: the article's vector b of Eq. 39 (b_s of Eq. 51 at rest).

    Signs follow the physics (each element against its own rate), not Eq. 39's
    printed all-plus signs; see MODEL.md.
    """
    forces = element_forces(p, dx, dy, ax, ay)
    return sum(f[0] for f in forces), sum(f[1] for f in forces)


class Coefficients:
    """
    Every constant a solver step needs, as plain floats (hot-path friendly).

    Computed once per parameter set by :func:`coefficients`.
    """

    __slots__ = ('time_step', 'radius', 'resistance', 'torque_constant', 'back_emf', 'mass_x',
                 'mass_y', 'damping', 'gain', 'static', 'kinetic', 'torque_bounds', 'supply',
                 'x_min', 'x_max', 'y_min', 'y_max')

    def __init__(self, p: CoreXYParams):
        self.time_step = p.time_step
        self.radius = p.pulley_radius
        self.resistance = p.motor_resistance
        self.torque_constant = p.torque_constant
        self.back_emf = p.back_emf_constant
        self.mass_x, self.mass_y = mass_diagonal(p)
        self.damping = damping_coefficient(p)
        self.gain = input_gain(p)
        #: group capacities (x, y, u, w) [N m]
        self.static = group_capacities(p)
        self.kinetic = group_capacities(p, kinetic=True)
        # The article's (b_s1, b_s2) [N m], the article solver's per-axis stick test.
        from corexy_sim.dead_zone import article_torque_bounds
        self.torque_bounds = article_torque_bounds(self.static)
        self.supply = p.supply_voltage
        self.x_min, self.x_max = p.x_min, p.x_max
        self.y_min, self.y_max = p.y_min, p.y_max


def coefficients(p: CoreXYParams) -> Coefficients:
    """Precompute the solver constants of a parameter set."""
    return Coefficients(p)
