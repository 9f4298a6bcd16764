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
q = (x, y) [m].  Friction (the vector b, Eq. 39) enters through the four group capacities of
:mod:`corexy_sim.model.friction`; :class:`Coefficients` gathers every constant
a solver step needs.
"""

from typing import Dict, Optional, Sequence, Tuple

from corexy_sim.model.friction import article_torque_bounds, group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np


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
        self.torque_bounds = article_torque_bounds(self.static)
        self.supply = p.supply_voltage
        self.x_min, self.x_max = p.x_min, p.x_max
        self.y_min, self.y_max = p.y_min, p.y_max


def coefficients(p: CoreXYParams) -> Coefficients:
    """Precompute the solver constants of a parameter set."""
    return Coefficients(p)


class BatchCoefficients:
    """
    The constants of N parameter sets, one array of shape (N,) per constant.

    The same names as :class:`Coefficients`; the capacities are tuples of four
    (N,) arrays, one per group (x, y, u, w), since numpy runs faster on contiguous
    arrays than on columns of an (N, 4) array.  ``finite_limits`` is False when
    no device has a finite travel limit, so that the steps can skip the end stops.
    """

    __slots__ = Coefficients.__slots__ + ('n', 'finite_limits')

    def __init__(self, coefs: Sequence[Coefficients], index: Optional[np.ndarray] = None):
        """
        Gather the constants.

        :param coefs: the distinct parameter sets' constants
        :param index: device -> entry of ``coefs``, shape (N,) (default: one entry each)
        """
        take = (lambda a: a) if index is None else (lambda a: a[index])
        self.n = len(coefs) if index is None else len(index)
        for name in Coefficients.__slots__:
            if name in ('static', 'kinetic', 'torque_bounds'):
                columns = tuple(take(np.array(col, dtype=np.float64))
                                for col in zip(*(getattr(c, name) for c in coefs)))
            else:
                columns = take(np.array([getattr(c, name) for c in coefs], dtype=np.float64))
            setattr(self, name, columns)
        self.finite_limits = bool(np.isfinite(np.concatenate(
            [self.x_min, self.x_max, self.y_min, self.y_max])).any())


def batch_coefficients(params: Sequence[CoreXYParams]) -> BatchCoefficients:
    """
    Precompute the solver constants of N parameter sets (arrays of shape (N,)).

    Each distinct parameter set is computed once, however many devices share it.
    """
    distinct: Dict[CoreXYParams, int] = {}
    index = np.fromiter((distinct.setdefault(p, len(distinct)) for p in params),
                        dtype=np.intp, count=len(params))
    return BatchCoefficients([coefficients(p) for p in distinct], index)
