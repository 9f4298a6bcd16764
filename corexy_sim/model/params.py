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
Physical parameters of the CoreXY machine (the article's Table 1; README, Parameters).

All values are SI.  The field names are the project's vocabulary: the same names
are used in YAML files, on the command line and as ROS parameters.
"""

from dataclasses import asdict, dataclass, fields, replace
import math
import numbers
from typing import Any, Dict, Mapping

from corexy_sim.errors import ParameterError
import numpy as np


@dataclass(frozen=True)
class CoreXYParams:
    """
    Every physical parameter of the simulated machine, SI units.

    Defaults are the article's Table 1; belt tensions default to 1 N (the article
    varies them), the friction arm to 1 m (the article's literal reading, see
    the README's model section), the supply to 24 V and the travel limits to none (+-inf).
    """

    #: Integration step T [s] (Table 1).
    time_step: float = 0.001
    #: Collar mass m [kg], moves in x and y.
    collar_mass: float = 0.5
    #: Gantry ("vertical slider") mass M [kg], moves in y only.
    gantry_mass: float = 1.0
    #: Motor rotor inertia J [kg m^2].
    rotor_inertia: float = 0.001
    #: Idler pulley inertia J' [kg m^2].
    pulley_inertia: float = 0.0005
    #: Radius r of every pulley [m].
    pulley_radius: float = 0.05
    #: Armature resistance R [ohm].
    motor_resistance: float = 0.9
    #: Torque constant K_t [N m / A].
    torque_constant: float = 2.0
    #: Back-EMF constant K_e [V s / rad].
    back_emf_constant: float = 0.03
    #: Pre-tension P1 of belt 1 (red, motor 1) [N].
    belt_tension_1: float = 1.0
    #: Pre-tension P2 of belt 2 (blue, motor 2) [N].
    belt_tension_2: float = 1.0
    mu_belt_1_static: float = 0.4
    mu_belt_1_kinetic: float = 0.2
    mu_belt_2_static: float = 0.4
    mu_belt_2_kinetic: float = 0.2
    mu_rail_x_static: float = 0.4
    mu_rail_x_kinetic: float = 0.2
    mu_rail_y_static: float = 0.4
    mu_rail_y_kinetic: float = 0.2
    #: Lever arm rho [m] turning a pulley's friction force mu N into a torque.
    friction_arm: float = 1.0
    #: Gravitational acceleration g [m/s^2]; loads the rails (plan-view XY plane).
    gravity: float = 9.81
    #: Supply voltage [V]; |v_k| beyond it saturates. inf disables.
    supply_voltage: float = 24.0
    #: Travel limits of the collar [m]; -inf / +inf disable a limit.
    x_min: float = -math.inf
    x_max: float = math.inf
    y_min: float = -math.inf
    y_max: float = math.inf

    def __post_init__(self):
        # Stored as Python floats whatever number type was given (an int too large for a
        # float, a numpy scalar), so that every later computation is float arithmetic.
        for name in PARAMETER_NAMES:
            object.__setattr__(self, name, _as_float(name, getattr(self, name), strings=False))
        validate(self)

    def to_dict(self) -> Dict[str, float]:
        """Return the parameters as a plain ``{name: value}`` dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> 'CoreXYParams':
        """
        Build parameters from a mapping; missing names keep their defaults.

        :param values: ``{name: number}``; unknown names are an error.
        :raises ParameterError: on an unknown name, a non-number or a broken rule.
        """
        if not isinstance(values, Mapping):
            raise ParameterError('parameters', values, 'must be a mapping of names to numbers')
        for name, value in values.items():
            if not isinstance(name, str):
                raise ParameterError(repr(name), value, 'parameter names must be strings')
        return cls().replace(**dict(values))

    def replace(self, **changes: Any) -> 'CoreXYParams':
        """
        Return a copy with some parameters changed, validated.

        :raises ParameterError: on an unknown name, a non-number or a broken rule.
        """
        known = PARAMETER_NAMES
        clean = {}
        for name, value in changes.items():
            if name not in known:
                raise ParameterError(name, value, 'unknown parameter; known: ' + ', '.join(known))
            clean[name] = _as_float(name, value)
        return replace(self, **clean)


#: Parameter names in declaration order.
PARAMETER_NAMES = tuple(f.name for f in fields(CoreXYParams))

#: Units of every parameter, for documentation and ROS parameter descriptors.
PARAMETER_UNITS = {
    'time_step': 's', 'collar_mass': 'kg', 'gantry_mass': 'kg',
    'rotor_inertia': 'kg m^2', 'pulley_inertia': 'kg m^2', 'pulley_radius': 'm',
    'motor_resistance': 'ohm', 'torque_constant': 'N m/A', 'back_emf_constant': 'V s/rad',
    'belt_tension_1': 'N', 'belt_tension_2': 'N',
    'mu_belt_1_static': '1', 'mu_belt_1_kinetic': '1',
    'mu_belt_2_static': '1', 'mu_belt_2_kinetic': '1',
    'mu_rail_x_static': '1', 'mu_rail_x_kinetic': '1',
    'mu_rail_y_static': '1', 'mu_rail_y_kinetic': '1',
    'friction_arm': 'm', 'gravity': 'm/s^2', 'supply_voltage': 'V',
    'x_min': 'm', 'x_max': 'm', 'y_min': 'm', 'y_max': 'm',
}

_POSITIVE = ('time_step', 'collar_mass', 'gantry_mass', 'rotor_inertia', 'pulley_inertia',
             'pulley_radius', 'motor_resistance', 'torque_constant', 'friction_arm')
_NON_NEGATIVE = ('back_emf_constant', 'belt_tension_1', 'belt_tension_2', 'gravity')
_FRICTION_PAIRS = (('mu_belt_1_static', 'mu_belt_1_kinetic'),
                   ('mu_belt_2_static', 'mu_belt_2_kinetic'),
                   ('mu_rail_x_static', 'mu_rail_x_kinetic'),
                   ('mu_rail_y_static', 'mu_rail_y_kinetic'))
_LIMIT_PAIRS = (('x_min', 'x_max'), ('y_min', 'y_max'))
_MAY_BE_INFINITE = ('supply_voltage', 'x_min', 'x_max', 'y_min', 'y_max')


def _as_float(name: str, value: Any, strings: bool = True) -> float:
    if isinstance(value, str) and strings:
        try:
            value = float(value)
        except ValueError:
            raise ParameterError(name, value, 'must be a number') from None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(name, value, 'must be a number')
    try:
        return float(value)
    except OverflowError:
        raise ParameterError(name, value, f'must be representable as a float '
                             f'(|value| <= {_FLOAT_MAX:.6g})') from None


_FLOAT_MAX = 1.7976931348623157e308


def validate(p: CoreXYParams) -> None:
    """
    Check every rule on a parameter set.

    What the solvers compute from the parameters (masses, gains, capacities) is
    checked where it is computed: :func:`corexy_sim.model.dynamics.check_derived`,
    called by every consumer (the solver coefficients, the device, the dead zone).

    :raises ParameterError: naming the first parameter that breaks a rule.
    """
    # In this order, so that the first rule broken is the one named.
    _validate_values(p)
    _validate_friction(p)
    _validate_limits(p)


def _validate_values(p: CoreXYParams) -> None:
    # Each value alone: a number, not NaN, finite unless it may be, and its sign.
    for name in PARAMETER_NAMES:
        value = getattr(p, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(name, value, 'must be a number')
        if math.isnan(value):
            raise ParameterError(name, value, 'must not be NaN')
        if math.isinf(value) and name not in _MAY_BE_INFINITE:
            raise ParameterError(name, value, 'must be finite')
    for name in _POSITIVE:
        if not getattr(p, name) > 0.0:
            raise ParameterError(name, getattr(p, name), 'must be > 0')
    for name in _NON_NEGATIVE:
        if not getattr(p, name) >= 0.0:
            raise ParameterError(name, getattr(p, name), 'must be >= 0')
    if not p.supply_voltage > 0.0:
        raise ParameterError('supply_voltage', p.supply_voltage, 'must be > 0 (inf disables)')


def _validate_friction(p: CoreXYParams) -> None:
    for static, kinetic in _FRICTION_PAIRS:
        mu_s, mu_k = getattr(p, static), getattr(p, kinetic)
        if mu_k < 0.0:
            raise ParameterError(kinetic, mu_k, 'must be >= 0')
        if mu_k > mu_s:
            raise ParameterError(kinetic, mu_k, f'must be <= {static} = {mu_s!r}')


def _validate_limits(p: CoreXYParams) -> None:
    for low, high in _LIMIT_PAIRS:
        lo, hi = getattr(p, low), getattr(p, high)
        if lo == math.inf:
            raise ParameterError(low, lo, 'must be < +inf (use -inf to disable)')
        if hi == -math.inf:
            raise ParameterError(high, hi, 'must be > -inf (use +inf to disable)')
        if not lo < hi:
            raise ParameterError(high, hi, f'must be > {low} = {lo!r}')
        if not math.isfinite(hi - lo) and math.isfinite(lo) and math.isfinite(hi):
            raise ParameterError(high, hi, f'the travel span {high} - {low} must be finite '
                                 f'({low} = {lo!r})')


def invalid_rows(columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """
    Return which rows of a table of parameter sets break a rule of :func:`validate`.

    The same rules, checked column-wise with numpy (for sweeps of many sets at
    once).  It only says which rows fail: to name the parameter and the rule
    of a failing row, build its :class:`CoreXYParams` (the one source of the
    messages).

    :param columns: {every name of :data:`PARAMETER_NAMES`: float64 array of shape (N,)}
    :returns: bool array of shape (N,), True where :func:`validate` would raise
    """
    col = {name: np.asarray(columns[name], dtype=np.float64) for name in PARAMETER_NAMES}
    bad = np.zeros(np.shape(col[PARAMETER_NAMES[0]]), dtype=bool)
    for name in PARAMETER_NAMES:
        v = col[name]
        bad |= np.isnan(v)
        if name not in _MAY_BE_INFINITE:
            bad |= np.isinf(v)
    for name in _POSITIVE:
        bad |= ~(col[name] > 0.0)
    for name in _NON_NEGATIVE:
        bad |= ~(col[name] >= 0.0)
    bad |= ~(col['supply_voltage'] > 0.0)
    for static, kinetic in _FRICTION_PAIRS:
        bad |= (col[kinetic] < 0.0) | (col[kinetic] > col[static])
    with np.errstate(invalid='ignore', over='ignore'):
        for low, high in _LIMIT_PAIRS:
            lo, hi = col[low], col[high]
            bad |= (lo == math.inf) | (hi == -math.inf) | ~(lo < hi)
            bad |= ~np.isfinite(hi - lo) & np.isfinite(lo) & np.isfinite(hi)
    return bad
