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
What a recording can determine: the eleven combinations the motion depends on.

Dividing Eq. 34 by the input gain g = Kt/R leaves the motion under a known
voltage depending on the parameters only through

* ``M_11/g``, ``M_22/g`` (the two diagonal masses, Eq. 36),
* ``|C|/g = 2 Ke/r`` (the back-EMF damping, Eq. 37),
* the four kinetic and the four static group capacities ``c_d/g`` (x, y, u, w),

so a free set is identifiable only if the map from its parameters to these
eleven numbers has full rank (:func:`check_free_set`).  Scaling the whole
equation (masses, damping, gain and friction together) changes nothing.
"""

import math
from typing import Dict, List, Sequence, Tuple

from corexy_sim.errors import InputError
from corexy_sim.model.dynamics import damping_coefficient, input_gain, mass_diagonal
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES
import numpy as np

#: The eleven combinations, in the order of :func:`combinations`.
COMBINATION_NAMES = ('M_11/g', 'M_22/g', '|C|/g',
                     'c_x kinetic/g', 'c_y kinetic/g', 'c_u kinetic/g', 'c_w kinetic/g',
                     'c_x static/g', 'c_y static/g', 'c_u static/g', 'c_w static/g')

#: Parameters that are settings of the run, not properties of the motion a fit can learn.
NOT_FITTABLE = {
    'time_step': 'the integration step is a setting of the simulation, not of the machine',
    'supply_voltage': 'the recorded voltages are the applied ones (already saturated)',
    'x_min': 'travel limits are measured, not fitted',
    'x_max': 'travel limits are measured, not fitted',
    'y_min': 'travel limits are measured, not fitted',
    'y_max': 'travel limits are measured, not fitted',
}

#: The static coefficients: they act only through breakaway instants (a separate search).
STATIC_NAMES = ('mu_belt_1_static', 'mu_belt_2_static', 'mu_rail_x_static', 'mu_rail_y_static')


def combinations(p: CoreXYParams) -> np.ndarray:
    """
    Return the eleven combinations the motion depends on, :data:`COMBINATION_NAMES` order.

    :returns: shape (11,): masses [kg m / (N m / V)], damping [N s / (N m / V)],
        capacities [V] (a capacity divided by the gain is the voltage it takes)
    """
    g = input_gain(p)
    mx, my = mass_diagonal(p)
    out = [mx / g, my / g, -damping_coefficient(p) / g]
    out += [c / g for c in group_capacities(p, kinetic=True)]
    out += [c / g for c in group_capacities(p)]
    return np.array(out)


def _scale(value: float) -> float:
    return abs(value) if value != 0.0 else 1.0


def sensitivity(free: Sequence[str], p: CoreXYParams) -> np.ndarray:
    """
    Return the relative sensitivity of the combinations to the free parameters.

    Entry (i, j) is d combination_i / d p_j times |p_j| / |combination_i| (a
    parameter at 0 is moved by 1 in its unit), by central differences; the
    combinations are linear or rational in every parameter, so a relative step
    of 1e-6 is accurate to about 1e-9.

    :returns: shape (11, len(free))
    """
    base = combinations(p)
    ref = np.where(base != 0.0, np.abs(base), 1.0)
    out = np.zeros((len(base), len(free)))
    for j, name in enumerate(free):
        value = getattr(p, name)
        h = 1e-6 * _scale(value)
        up = dict(p.to_dict())
        down = dict(up)
        up[name], down[name] = value + h, value - h
        # The kinetic <= static rule would reject a step across it: move the pair.
        for d in (up, down):
            _relax_pairs(d, name)
        out[:, j] = ((_combinations_dict(up) - _combinations_dict(down)) / (2.0 * h)
                     * _scale(value) / ref)
    return out


def _relax_pairs(values: Dict[str, float], moved: str) -> None:
    if moved.endswith('_kinetic'):
        static = moved[:-len('kinetic')] + 'static'
        values[static] = max(values[static], values[moved])
    elif moved.endswith('_static'):
        kinetic = moved[:-len('static')] + 'kinetic'
        values[kinetic] = min(values[kinetic], values[moved])


def _combinations_dict(values: Dict[str, float]) -> np.ndarray:
    # The combinations of a parameter dict, without the validation of CoreXYParams (a
    # central difference may step a non-negative parameter at 0 to -h).
    class _P:
        pass
    q = _P()
    q.__dict__.update(values)
    g = q.torque_constant / q.motor_resistance
    r = q.pulley_radius
    mx = q.collar_mass * r + 8.0 * q.pulley_inertia / r + 2.0 * q.rotor_inertia / r
    my = ((q.gantry_mass + q.collar_mass) * r + 4.0 * q.pulley_inertia / r
          + 2.0 * q.rotor_inertia / r)
    damping = 2.0 * q.torque_constant * q.back_emf_constant / (r * q.motor_resistance)
    out = [mx / g, my / g, damping / g]
    s2 = math.sqrt(2.0)
    for kind in ('kinetic', 'static'):
        m1 = values[f'mu_belt_1_{kind}'] * q.belt_tension_1 * q.friction_arm
        m2 = values[f'mu_belt_2_{kind}'] * q.belt_tension_2 * q.friction_arm
        cx = (2.0 * s2 * (m1 + m2)
              + values[f'mu_rail_x_{kind}'] * q.collar_mass * q.gravity * r)
        cy = values[f'mu_rail_y_{kind}'] * (q.gantry_mass + q.collar_mass) * q.gravity * r
        cu = (2.0 + 2.0 * s2) * m1
        cw = (2.0 + 2.0 * s2) * m2
        out += [cx / g, cy / g, cu / g, cw / g]
    return np.array(out)


def _describe_null(free: Sequence[str], vector: np.ndarray) -> Tuple[List[str], str]:
    # The parameters a null direction moves, and a phrase for how they are tied.
    big = np.abs(vector) > 0.05 * np.abs(vector).max()
    names = [n for n, b in zip(free, big) if b]
    signs = np.sign(vector[big])
    same = bool(np.all(signs == signs[0]))
    gain = {'torque_constant', 'motor_resistance'}
    if len(names) == 1:
        return names, 'does not change the motion at all'
    if set(names) >= {'torque_constant', 'motor_resistance'} and len(names) == 2:
        return names, ('enter the motion only through their ratio (the input gain Kt/R; '
                       'scaling the whole equation changes nothing)')
    if any(n in gain for n in names) and not same or len(names) > 3:
        return names, ('scale the whole equation together (masses, back-EMF damping, input gain '
                       'and friction) or trade off inside one combination, which changes nothing')
    return names, ('enter the motion only through a product or sum of theirs (one of the '
                   'combinations: diagonal masses, back-EMF damping, input gain, the eight '
                   'group capacities)')


def check_free_set(free: Sequence[str], prior: CoreXYParams) -> None:
    """
    Refuse a free set that no recording can determine, with one line naming why.

    :param free: names of the parameters to fit
    :param prior: the parameter set the fit starts from and the others keep
    :raises InputError: an empty set, a repeated or unknown name, a setting that is
        not a property of the motion, or a set whose parameters the motion sees only
        in combinations (rank of :func:`sensitivity` below the set's size)
    """
    if not isinstance(prior, CoreXYParams):
        raise InputError('prior', prior, 'must be a CoreXYParams')
    if isinstance(free, str) or not isinstance(free, Sequence):
        raise InputError('free', free, 'must be a sequence of parameter names')
    if not free:
        raise InputError('free', free, 'is empty: name at least one parameter to fit')
    seen = set()
    for name in free:
        if not isinstance(name, str) or name not in PARAMETER_NAMES:
            raise InputError('free', name, 'is not a parameter; known: '
                             + ', '.join(n for n in PARAMETER_NAMES if n not in NOT_FITTABLE))
        if name in seen:
            raise InputError('free', name, 'is named twice')
        seen.add(name)
        if name in NOT_FITTABLE:
            raise InputError('free', name, f'cannot be fitted: {NOT_FITTABLE[name]}')
    s = sensitivity(list(free), prior)
    for j, name in enumerate(free):
        if not np.any(np.abs(s[:, j]) > 1e-9):
            raise InputError('free', name, 'is structurally unidentifiable: it does not change '
                             'the motion at the prior values (every combination the motion '
                             'depends on is unchanged by it)')
    u, sv, vt = np.linalg.svd(s)
    rank = int(np.sum(sv > 1e-7 * sv[0]))
    if rank < len(free):
        names, why = _describe_null(list(free), vt[-1])
        raise InputError('free', ','.join(free),
                         f'is structurally unidentifiable: {", ".join(names)} {why}; '
                         f'at most {rank} of these {len(free)} parameters can be fitted '
                         'together; fix the others from the prior')
