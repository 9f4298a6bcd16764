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

import math
from typing import Any, List, Sequence, Tuple

from corexy_sim.errors import ParameterError
from corexy_sim.model.friction import article_torque_bounds, group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np

#: Every coefficient a step uses (masses, gains, damping, capacities and their sums,
#: the time step) must lie in this range [SI], or be exactly zero where zero is
#: allowed.  A step multiplies at most a few of them with the state, so these
#: bounds keep every intermediate far from the float range (about 1e-308 to 1e308);
#: physical machines sit near 1e-6 to 1e4.
DERIVED_RANGE = (1.0e-60, 1.0e60)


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


def _blame(p: CoreXYParams, names: Sequence[str]) -> str:
    # Of the parameters a quantity depends on, those changed from Table 1 first, and
    # among them the one furthest from 1 in magnitude: the likeliest cause of an
    # out-of-range product (ties: the first listed).
    default = CoreXYParams.__dataclass_fields__

    def rank(name):
        value = abs(getattr(p, name))
        changed = getattr(p, name) != default[name].default
        return changed, abs(math.log10(value)) if value > 0.0 else -1.0
    return max(names, key=rank)


_MASS_X = ('collar_mass', 'pulley_inertia', 'rotor_inertia', 'pulley_radius')
_MASS_Y = ('gantry_mass', 'collar_mass', 'pulley_inertia', 'rotor_inertia', 'pulley_radius')
_GAIN = ('torque_constant', 'motor_resistance')
_DAMPING = ('torque_constant', 'back_emf_constant', 'pulley_radius', 'motor_resistance')
_EMF = ('back_emf_constant', 'pulley_radius', 'motor_resistance')
_FRICTION = {
    'x': ('belt_tension_1', 'belt_tension_2', 'mu_belt_1_static', 'mu_belt_2_static',
          'friction_arm', 'mu_rail_x_static', 'collar_mass', 'gravity', 'pulley_radius'),
    'y': ('mu_rail_y_static', 'gantry_mass', 'collar_mass', 'gravity', 'pulley_radius'),
    'u': ('belt_tension_1', 'mu_belt_1_static', 'friction_arm'),
    'w': ('belt_tension_2', 'mu_belt_2_static', 'friction_arm'),
}


def _quotient(num: float, den: float) -> float:
    if den == 0.0:
        return 0.0 if num == 0.0 else math.inf
    return num / den


def derived_quantities(p: CoreXYParams) -> List[Tuple[str, float, str, Tuple[str, ...], bool]]:
    """
    Return the coefficients a step computes from ``p``, with the parameters they come from.

    :returns: tuples (name, value, unit, parameters it depends on, may it be zero)
    """
    mx, my = mass_diagonal(p)
    caps = group_capacities(p)
    cx, cy, cu, cw = caps
    every = tuple(n for names in _FRICTION.values() for n in names)
    # r R can underflow to 0.0 for tiny positive r and R: judge the quotient, not a crash.
    r_times_r = p.pulley_radius * p.motor_resistance
    out = [('time step T', p.time_step, 's', ('time_step',), False),
           ("M_11 = m r + 8 J'/r + 2 J/r", mx, 'kg m', _MASS_X, False),
           ("M_22 = (M + m) r + 4 J'/r + 2 J/r", my, 'kg m', _MASS_Y, False),
           ('input gain Kt/R', input_gain(p), 'N m/V', _GAIN, False),
           ('1/R', 1.0 / p.motor_resistance, '1/ohm', ('motor_resistance',), False),
           ('1/r', 1.0 / p.pulley_radius, '1/m', ('pulley_radius',), False),
           ('damping |C| = 2 Kt Ke/(r R)',
            _quotient(2.0 * p.torque_constant * p.back_emf_constant, r_times_r), 'N s',
            _DAMPING, True),
           ('back-EMF current gain Ke/(r R)', _quotient(p.back_emf_constant, r_times_r),
            'A s/m', _EMF, True)]
    # The motor angles (x +- y)/r of a collar anywhere within finite travel limits.
    for name in ('x_min', 'x_max', 'y_min', 'y_max'):
        limit = getattr(p, name)
        if math.isfinite(limit):
            out.append((f'motor angle at the travel limit, |{name}|/r',
                        abs(limit) / p.pulley_radius, 'rad', (name, 'pulley_radius'), True))
    for g, c in zip('xyuw', caps):
        out.append((f'static capacity c_{g}', c, 'N m', _FRICTION[g], True))
    # The sums the solvers and the dead zone form (torque bounds, octagon facets).
    for label, value in (('c_x + c_u + c_w', cx + cu + cw), ('c_y + c_u + c_w', cy + cu + cw),
                         ('c_x + c_y + 2 c_u', cx + cy + 2.0 * cu),
                         ('c_x + c_y + 2 c_w', cx + cy + 2.0 * cw)):
        out.append((label, value, 'N m', every, True))
    if math.isfinite(p.supply_voltage):
        out.append(('largest input torque 2 (Kt/R) supply_voltage',
                    2.0 * input_gain(p) * p.supply_voltage, 'N m',
                    ('supply_voltage',) + _GAIN, False))
    return out


def check_derived(p: CoreXYParams) -> None:
    """
    Check that every coefficient a step computes from ``p`` is in :data:`DERIVED_RANGE`.

    :raises ParameterError: naming the parameter most likely responsible (the one
        furthest from 1 among those the coefficient depends on), with the coefficient
    """
    low, high = DERIVED_RANGE
    for label, value, unit, names, may_be_zero in derived_quantities(p):
        # Small is harmless for what may be zero (nothing divides by it); divisors
        # must not be tiny.
        if math.isfinite(value) and (0.0 if may_be_zero else low) <= abs(value) <= high:
            continue
        nonzero = [n for n in names if getattr(p, n) != 0.0] or list(names)
        culprit = _blame(p, nonzero)
        span = f'at most {high:g}' if may_be_zero else f'between {low:g} and {high:g}'
        raise ParameterError(culprit, getattr(p, culprit),
                             f'gives {label} = {value!r} {unit}, which must be {span} so '
                             f'that every step stays finite (from {", ".join(names)})')


def explicit_time_step_limit(p: CoreXYParams, factor: float) -> float:
    """
    Return the largest stable time step of a solver explicit in the back-EMF damping [s].

    The damping term of Eq. 34, M ddq = C dq, stepped explicitly multiplies the
    velocity by 1 + T C/M per step (forward Euler); it decays only while
    T < 2 M/|C|.  Two-step Adams-Bashforth is stable on the real axis only for
    T < M/|C| (factor 1).

    :param factor: 2 for forward Euler, 1 for AB2
    :returns: factor min(M_11, M_22)/|C|, inf without back-EMF
    """
    damping = -damping_coefficient(p)
    if damping == 0.0:
        return math.inf
    return factor * min(mass_diagonal(p)) / damping


def check_explicit_time_step(p: CoreXYParams, factor: float, solver: str) -> None:
    """
    Raise unless ``p.time_step`` is below :func:`explicit_time_step_limit`.

    :param factor: 2 for forward Euler, 1 for AB2
    :param solver: the solver's name, for the message
    :raises ParameterError: naming ``time_step`` (or, first, what
        :func:`check_derived` names)
    """
    check_derived(p)      # the limit is meaningful only for in-range masses and damping
    limit = explicit_time_step_limit(p, factor)
    if not p.time_step < limit:
        raise ParameterError('time_step', p.time_step,
                             f'must be < {limit:.6g} s with the {solver!r} solver: its '
                             f'explicit back-EMF damping is unstable beyond {factor:g} M/|C| '
                             f'(M = min(M_11, M_22) = {min(mass_diagonal(p)):.6g} kg m from '
                             f'{", ".join(_MASS_Y)}; |C| = 2 Kt Ke/(r R) = '
                             f'{-damping_coefficient(p):.6g} N s from {", ".join(_DAMPING)})')


class Coefficients:
    """
    Every constant a solver step needs, as plain floats (hot-path friendly).

    Computed once per parameter set by :func:`coefficients`, after
    :func:`check_derived` (a ParameterError names the parameter to blame).
    """

    __slots__ = ('time_step', 'radius', 'resistance', 'torque_constant', 'back_emf', 'mass_x',
                 'mass_y', 'damping', 'gain', 'static', 'kinetic', 'torque_bounds', 'supply',
                 'x_min', 'x_max', 'y_min', 'y_max')

    def __init__(self, p: CoreXYParams):
        check_derived(p)
        fill_coefficients(self, p)


def fill_coefficients(target: Any, p: Any) -> None:
    """
    Set on ``target`` every field of :class:`Coefficients` from the parameters ``p``.

    The one computation of the coefficients: :class:`Coefficients` (one parameter set,
    floats) and the batch's column-wise table (``p`` a namespace of arrays of shape
    (N,), elementwise the same operations, so bit for bit the scalar values) both use it.

    :param target: the object that receives the fields
    :param p: a :class:`CoreXYParams`, or anything with its fields (floats or arrays)
    """
    target.time_step = p.time_step
    target.radius = p.pulley_radius
    target.resistance = p.motor_resistance
    target.torque_constant = p.torque_constant
    target.back_emf = p.back_emf_constant
    target.mass_x, target.mass_y = mass_diagonal(p)
    target.damping = damping_coefficient(p)
    target.gain = input_gain(p)
    # group capacities (x, y, u, w) [N m]
    target.static = group_capacities(p)
    target.kinetic = group_capacities(p, kinetic=True)
    # The article's (b_s1, b_s2) [N m], the article solver's per-axis stick test.
    target.torque_bounds = article_torque_bounds(target.static)
    target.supply = p.supply_voltage
    target.x_min, target.x_max = p.x_min, p.x_max
    target.y_min, target.y_max = p.y_min, p.y_max


def coefficients(p: CoreXYParams) -> Coefficients:
    """Precompute the solver constants of a parameter set."""
    return Coefficients(p)
