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
One virtual CoreXY machine: state, a step for a fixed-rate loop, limits and status.

:class:`CoreXYDevice` keeps its state as plain Python floats and steps with the
solvers' float-only functions, so a 1 kHz loop allocates no numpy arrays.
"""

from dataclasses import dataclass, fields
import math
import numbers
from typing import Optional

from corexy_sim.errors import InputError, ParameterError
from corexy_sim.model.dead_zone import article_voltage_bounds
from corexy_sim.model.dynamics import coefficients
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, DEFAULT_SOLVER, get_solver,
                                group_flags, STUCK_U, STUCK_W, STUCK_X, STUCK_Y)


@dataclass(frozen=True)
class DeviceState:
    """
    A snapshot of the device after a step, SI units.

    Angles [rad] and rates [rad/s] are the motors' (theta_1, theta_2); torques
    tau_x, tau_y are the generalized input B v [N m] (Eq. 50); friction_x,
    friction_y the generalized friction (and end-stop) force [N m] of the last
    step; motor_torque_k = Kt i_k [N m].
    """

    t: float
    step_count: int
    x: float
    y: float
    dx: float
    dy: float
    ax: float
    ay: float
    theta_1: float
    theta_2: float
    omega_1: float
    omega_2: float
    v1_command: float
    v2_command: float
    v1: float
    v2: float
    i1: float
    i2: float
    motor_torque_1: float
    motor_torque_2: float
    tau_x: float
    tau_y: float
    friction_x: float
    friction_y: float
    saturated: bool
    stuck_x: bool
    stuck_y: bool
    stuck_u: bool
    stuck_w: bool
    at_x_min: bool
    at_x_max: bool
    at_y_min: bool
    at_y_max: bool
    torque_bound_x: float
    torque_bound_y: float
    voltage_bound_sum: float
    voltage_bound_diff: float


class CoreXYDevice:
    """
    A single simulated machine.

    :param params: physical parameters (default: Table 1)
    :param solver: a name of :data:`corexy_sim.solvers.SOLVERS` (default ``'exact'``)
    :param x: initial collar x [m]
    :param y: initial collar y [m]
    """

    def __init__(self, params: Optional[CoreXYParams] = None, solver: str = DEFAULT_SOLVER,
                 x: float = 0.0, y: float = 0.0):
        self.solver = solver
        self.params = params if params is not None else CoreXYParams()
        self._coef = coefficients(self.params)
        self._bounds()
        self.reset(x, y)

    # -- configuration -------------------------------------------------------------

    @property
    def solver(self) -> str:
        """Get the solver's name; setting a name switches solvers (their memory restarts)."""
        return self._solver_name

    @solver.setter
    def solver(self, name: str) -> None:
        self._step = get_solver(name).step
        self._solver_name = name
        self._memory = None

    def check_params(self, params: CoreXYParams) -> None:
        """
        Check that a parameter set can replace the current one now.

        :raises ParameterError: if its travel limits do not contain the collar.
        """
        for low, high, value in (('x_min', 'x_max', self.x), ('y_min', 'y_max', self.y)):
            if not getattr(params, low) <= value <= getattr(params, high):
                name = low if value < getattr(params, low) else high
                raise ParameterError(name, getattr(params, name),
                                     f'travel limits must contain the collar at '
                                     f'({self.x!r}, {self.y!r}) m')

    def set_params(self, params: CoreXYParams) -> None:
        """
        Replace the parameters at run time; the state carries on.

        Already validated by :class:`CoreXYParams`; the article solver restarts
        its AB2 history, which depends on the time step and the friction.

        :raises ParameterError: as :meth:`check_params` (nothing changes then).
        """
        self.check_params(params)
        self.params = params
        self._coef = coefficients(params)
        self._bounds()
        self._memory = None
        self._t_base, self._steps_since_base = self.t, 0
        self._limit_flags()

    def _bounds(self):
        c = self._coef
        self.torque_bound_x, self.torque_bound_y = c.torque_bounds
        self.voltage_bound_sum, self.voltage_bound_diff = article_voltage_bounds(c.static,
                                                                                 c.gain)

    def reset(self, x: float = 0.0, y: float = 0.0) -> None:
        """
        Put the collar at rest at (x, y) [m], time zero, voltages zero.

        :raises InputError: if x or y is not finite or lies outside the travel limits.
        """
        p = self.params
        for name, value, low, high in (('x', x, p.x_min, p.x_max), ('y', y, p.y_min, p.y_max)):
            if not _finite(value):
                raise InputError(f'initial {name}', value, 'must be a finite number')
            if not low <= value <= high:
                raise InputError(f'initial {name}', value,
                                 f'must lie in [{low!r}, {high!r}] (the travel limits)')
        self.t = self._t_base = 0.0
        self.step_count = self._steps_since_base = 0
        self.x, self.y = float(x), float(y)
        self.dx = self.dy = self.ax = self.ay = 0.0
        r = p.pulley_radius
        self.theta_1, self.theta_2 = (self.x + self.y) / r, (self.x - self.y) / r
        self.v1_command = self.v2_command = self.v1 = self.v2 = 0.0
        self.i1 = self.i2 = 0.0
        self.tau_x = self.tau_y = 0.0
        self.friction_x = self.friction_y = 0.0
        self.saturated = False
        self.flags = group_flags(0.0, 0.0)
        self._memory = None
        self._limit_flags()

    def set_time(self, t: float = 0.0) -> None:
        """
        Set the sim time [s], leaving the state as it is.

        Later steps count from ``t`` (a rebase: ``t + k T`` after k steps, no
        accumulated rounding).  The node uses it for resets whose scope is only
        the state (time runs on) or only the time.

        :raises InputError: if t is not a finite number
        """
        if not _finite(t):
            raise InputError('t', t, 'must be a finite number')
        self.t = self._t_base = float(t)
        self._steps_since_base = 0

    def _limit_flags(self):
        c = self._coef
        self.flags = (self.flags & (STUCK_X | STUCK_Y | STUCK_U | STUCK_W)
                      | (self.x <= c.x_min) * AT_X_MIN | (self.x >= c.x_max) * AT_X_MAX
                      | (self.y <= c.y_min) * AT_Y_MIN | (self.y >= c.y_max) * AT_Y_MAX)

    # -- stepping -------------------------------------------------------------------

    def step(self, v1: float, v2: float) -> None:
        """
        Apply motor voltages for one time step.

        :param v1: motor 1 voltage command [V]; beyond ``supply_voltage`` it saturates
        :param v2: motor 2 voltage command [V]
        :raises InputError: if a voltage is not a finite number (nothing changes)
        """
        # Fast path: two finite Python floats (x - x is 0.0 unless x is inf or nan).
        if not (type(v1) is float and type(v2) is float
                and v1 - v1 == 0.0 and v2 - v2 == 0.0):
            if not (_finite(v1) and _finite(v2)):
                raise InputError('voltage command', (v1, v2), 'both must be finite numbers')
            # numpy scalars would turn every later operation into numpy's (slow, and
            # bool arithmetic differs); the hot path runs on Python floats.
            v1, v2 = float(v1), float(v2)
        c = self._coef
        lim = c.supply
        a1 = lim if v1 > lim else (-lim if v1 < -lim else v1)
        a2 = lim if v2 > lim else (-lim if v2 < -lim else v2)
        self.saturated = a1 != v1 or a2 != v2
        self.v1_command, self.v2_command = v1, v2
        self.v1, self.v2 = a1, a2
        g = c.gain
        fx, fy = g * (a1 + a2), g * (a1 - a2)
        dx0, dy0 = self.dx, self.dy
        out, self._memory = self._step(c, self.x, self.y, dx0, dy0, fx, fy, self._memory)
        self.x, self.y, dx, dy, sx, sy, self.friction_x, self.friction_y, self.flags = out
        self.dx, self.dy = dx, dy
        tau = c.time_step
        self.ax, self.ay = (dx - dx0) / tau, (dy - dy0) / tau
        r = c.radius
        # Motor angles integrate the same displacement, so a stuck group's motor
        # angle stays bit-for-bit constant.
        self.theta_1 += (sx + sy) / r
        self.theta_2 += (sx - sy) / r
        ke, res = c.back_emf, c.resistance
        self.i1 = (a1 - ke * (dx + dy) / r) / res
        self.i2 = (a2 - ke * (dx - dy) / r) / res
        self.tau_x, self.tau_y = fx, fy
        self.step_count += 1
        # t = t_base + n T rather than t += T, so sim time does not drift by rounding.
        self._steps_since_base += 1
        self.t = self._t_base + self._steps_since_base * tau

    # -- status ---------------------------------------------------------------------

    @property
    def omega_1(self) -> float:
        """Motor 1 rate [rad/s]."""
        return (self.dx + self.dy) / self._coef.radius

    @property
    def omega_2(self) -> float:
        """Motor 2 rate [rad/s]."""
        return (self.dx - self.dy) / self._coef.radius

    @property
    def motor_torque_1(self) -> float:
        """Motor 1 torque Kt i_1 [N m]."""
        return self.params.torque_constant * self.i1

    @property
    def motor_torque_2(self) -> float:
        """Motor 2 torque Kt i_2 [N m]."""
        return self.params.torque_constant * self.i2

    stuck_x = property(lambda self: bool(self.flags & STUCK_X), doc='Group x (axis x) at rest.')
    stuck_y = property(lambda self: bool(self.flags & STUCK_Y), doc='Group y (axis y) at rest.')
    stuck_u = property(lambda self: bool(self.flags & STUCK_U), doc='Group u (motor 1) at rest.')
    stuck_w = property(lambda self: bool(self.flags & STUCK_W), doc='Group w (motor 2) at rest.')
    at_x_min = property(lambda self: bool(self.flags & AT_X_MIN), doc='On the x_min stop.')
    at_x_max = property(lambda self: bool(self.flags & AT_X_MAX), doc='On the x_max stop.')
    at_y_min = property(lambda self: bool(self.flags & AT_Y_MIN), doc='On the y_min stop.')
    at_y_max = property(lambda self: bool(self.flags & AT_Y_MAX), doc='On the y_max stop.')

    def stuck(self, group: str) -> bool:
        """Return whether friction group ``'x'``, ``'y'``, ``'u'`` or ``'w'`` is stuck."""
        return bool(self.flags & {'x': STUCK_X, 'y': STUCK_Y, 'u': STUCK_U, 'w': STUCK_W}[group])

    def snapshot(self) -> DeviceState:
        """Return the current state as an immutable :class:`DeviceState`."""
        return DeviceState(**{name: getattr(self, name) for name in _STATE_FIELDS})


_STATE_FIELDS = tuple(f.name for f in fields(DeviceState))


def _finite(value) -> bool:
    # Fast path for plain floats: the numbers.Real check costs an ABC lookup per call,
    # which is a fifth of a step's time in a tight loop.
    if type(value) is float:
        return math.isfinite(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    return math.isfinite(value)
