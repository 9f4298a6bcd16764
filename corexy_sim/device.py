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
from typing import Any, Optional

from corexy_sim.errors import InputError, ParameterError, short_repr
from corexy_sim.model.dead_zone import article_voltage_bounds
from corexy_sim.model.dynamics import check_derived, coefficients
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, DEFAULT_SOLVER, get_solver,
                                group_flags, load_compiled, NO_HISTORY, STUCK_U, STUCK_W,
                                STUCK_X, STUCK_Y)
from corexy_sim.solvers.common import coefficient_row
from corexy_sim.solvers.drive import BOOL_CODES, RECORD_CODES, STATE_ROWS, TRAJECTORY_FLOATS
import numpy as np


@dataclass(frozen=True)
class DeviceState:
    """
    A snapshot of the device after a step, SI units.

    Angles [rad] and rates [rad/s] are the motors' (theta_1, theta_2); torques
    tau_x, tau_y are the generalized input B v [N m] (Eq. 50) and force_x,
    force_y the same as the belt force the motors apply along x and y,
    (B v) / r [N] (the article multiplies every force by r); friction_x,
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
    force_x: float
    force_y: float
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


_STATE_FIELDS = tuple(f.name for f in fields(DeviceState))
_INT_FIELDS = ('step_count',)
_BOOL_FIELDS = tuple(f.name for f in fields(DeviceState) if f.type in (bool, 'bool'))
# What CoreXYDevice.run has the kernel record: every float field it computes per step
# (the rest are the commands, the time, the step count and the constant bounds) ...
_RUN_FLOATS = RECORD_CODES[:TRAJECTORY_FLOATS]
_RUN_CODES = np.arange(TRAJECTORY_FLOATS, dtype=np.int64)
# ... and every flag.
_RUN_BOOL_CODES = np.arange(len(BOOL_CODES), dtype=np.int64)
_CONSTANT_FIELDS = ('torque_bound_x', 'torque_bound_y', 'voltage_bound_sum',
                    'voltage_bound_diff')


class Trajectory:
    """
    What :meth:`CoreXYDevice.run` returns: every :class:`DeviceState` field, step by step.

    One attribute per field of :class:`DeviceState`, of the same name and unit, each a
    numpy array of shape (n,): row k is the field's value in :meth:`CoreXYDevice.snapshot`
    after the k-th of the n steps (k = 0 is the state after the first step).  dtype
    float64, except ``step_count`` (int64) and the flags ``saturated``, ``stuck_*`` and
    ``at_*`` (bool).  ``len(trajectory)`` is n; :meth:`state` gives one row as a
    :class:`DeviceState`.
    """

    __slots__ = _STATE_FIELDS

    def __init__(self, **columns: np.ndarray):
        for name in _STATE_FIELDS:
            setattr(self, name, columns[name])

    def __len__(self) -> int:
        """Return the number of steps n."""
        return len(self.t)

    def state(self, k: int) -> DeviceState:
        """Return row ``k`` as a :class:`DeviceState` of plain Python values."""
        return DeviceState(**{name: getattr(self, name)[k].item() for name in _STATE_FIELDS})

    def columns(self) -> dict:
        """Return ``{field name: array of shape (n,)}`` in :class:`DeviceState` order."""
        return {name: getattr(self, name) for name in _STATE_FIELDS}


def real_array(name: str, value: Any) -> np.ndarray:
    """
    Return ``value`` as a numpy array of real numbers, as :class:`CoreXYDevice` accepts them.

    Ints and floats pass (any shape); bools, complex numbers, strings and objects such
    as an int too large for a float are refused.

    :raises InputError: naming ``name`` for anything else
    """
    try:
        a = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise InputError(name, value, f'must be an array of real numbers ({e})') from None
    if a.dtype == object:
        # Python objects one by one, by the device's own rule (an int beyond a float,
        # a Fraction, a string ...).
        flat = a.reshape(-1).tolist()
        for k, item in enumerate(flat):
            if isinstance(item, bool) or not isinstance(item, numbers.Real):
                raise InputError(name, value, f'element {k} = {short_repr(item)} is not a '
                                 'real number (as CoreXYDevice refuses it)')
            try:
                flat[k] = float(item)
            except OverflowError:
                raise InputError(name, value, f'element {k} = {short_repr(item)} is too '
                                 'large for a float') from None
        return np.array(flat, dtype=np.float64).reshape(a.shape)
    if a.dtype.kind not in 'iuf':
        raise InputError(name, value, f'must be real numbers, got dtype {a.dtype} (bool, '
                         'complex and strings are refused, as by CoreXYDevice)')
    return a


def voltage_array(voltages: Any, shape_rule: str, ndim: int) -> np.ndarray:
    """
    Check an array of voltage commands [V] whose last axis is (v1, v2).

    :param voltages: array-like of ``ndim`` dimensions, the last of length 2
    :param shape_rule: the expected shape, for the message (e.g. ``'(n, 2)'``)
    :returns: a C-contiguous float64 copy
    :raises InputError: on a wrong shape or a non-finite entry (naming the first row)
    """
    v = real_array('voltages', voltages)
    if v.ndim != ndim or v.shape[-1] != 2:
        raise InputError('voltages.shape', v.shape,
                         f'the voltages have shape {v.shape}: expected {shape_rule}')
    v = np.array(v, dtype=np.float64, order='C')
    # One pass in the common case: a finite sum has no inf or nan among its terms (an
    # inf or nan propagates); a sum that overflows gets the entry-by-entry check.
    with np.errstate(over='ignore', invalid='ignore'):
        total = v.sum()
    if math.isfinite(total):
        return v
    bad = ~np.isfinite(v)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0][:-1])
        raise InputError(f'voltages[{", ".join(map(str, where))}]', v[where].tolist(),
                         f'must be finite numbers ({int(bad.sum())} non-finite entries); '
                         'nothing was stepped')
    return v


class CoreXYDevice:
    """
    A single simulated machine.

    :param params: physical parameters (default: Table 1)
    :param solver: a name of :data:`corexy_sim.solvers.SOLVERS` (default ``'zoh'``)
    :param x: initial collar x [m]
    :param y: initial collar y [m]
    """

    def __init__(self, params: Optional[CoreXYParams] = None, solver: str = DEFAULT_SOLVER,
                 x: float = 0.0, y: float = 0.0):
        if params is not None and not isinstance(params, CoreXYParams):
            raise InputError('params', params, 'must be a CoreXYParams (or None for Table 1)')
        self.params = params if params is not None else CoreXYParams()
        check_derived(self.params)
        self._coef = coefficients(self.params)
        self.solver = solver
        self._bounds()
        self.reset(x, y)

    # -- configuration -------------------------------------------------------------

    @property
    def solver(self) -> str:
        """
        Get the solver's name; setting a name switches solvers (their memory restarts).

        Setting raises InputError for an unknown name and ParameterError if that solver
        cannot step the current parameters stably (nothing changes then).
        """
        return self._solver_name

    @solver.setter
    def solver(self, name: str) -> None:
        self._check_solver(name, self.params)
        solver = get_solver(name)
        self._solver_def = solver
        self._step = solver.kernel
        self._prep = solver.prepare(self._coef)
        self._solver_name = name
        self._memory = NO_HISTORY

    def check_params(self, params: CoreXYParams) -> None:
        """
        Check that a parameter set can replace the current one now.

        :raises ParameterError: if what the solvers derive from it is out of range
            (:func:`corexy_sim.model.dynamics.check_derived`), its travel limits do not
            contain the collar, or the current solver cannot step it stably (its time step).
        """
        if not isinstance(params, CoreXYParams):
            raise InputError('params', params, 'must be a CoreXYParams')
        check_derived(params)
        self._check_solver(self._solver_name, params)
        for low, high, value in (('x_min', 'x_max', self.x), ('y_min', 'y_max', self.y)):
            if not getattr(params, low) <= value <= getattr(params, high):
                name = low if value < getattr(params, low) else high
                raise ParameterError(name, getattr(params, name),
                                     f'travel limits must contain the collar at '
                                     f'({self.x!r}, {self.y!r}) m')

    @staticmethod
    def _check_solver(name: str, params: CoreXYParams) -> None:
        check = get_solver(name).check
        if check is not None:
            check(params)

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
        self._prep = self._solver_def.prepare(self._coef)
        self._bounds()
        self._memory = NO_HISTORY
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

        :raises InputError: if x or y is not finite, lies outside the travel limits or
            gives motor angles beyond the float range (nothing changes then).
        """
        p = self.params
        for name, value, low, high in (('x', x, p.x_min, p.x_max), ('y', y, p.y_min, p.y_max)):
            if not _finite(value):
                raise InputError(f'initial {name}', value, 'must be a finite number')
            if not low <= value <= high:
                raise InputError(f'initial {name}', value,
                                 f'must lie in [{low!r}, {high!r}] (the travel limits)')
        r = p.pulley_radius
        theta_1, theta_2 = (float(x) + float(y)) / r, (float(x) - float(y)) / r
        if theta_1 - theta_1 != 0.0 or theta_2 - theta_2 != 0.0:
            raise InputError('initial (x, y)', (x, y), 'gives motor angles (x +- y)/r beyond '
                             'the float range')
        self.t = self._t_base = 0.0
        self.step_count = self._steps_since_base = 0
        self.x, self.y = float(x), float(y)
        self.dx = self.dy = self.ax = self.ay = 0.0
        self.theta_1, self.theta_2 = theta_1, theta_2
        self.v1_command = self.v2_command = self.v1 = self.v2 = 0.0
        self.i1 = self.i2 = 0.0
        self.tau_x = self.tau_y = 0.0
        self.friction_x = self.friction_y = 0.0
        self.saturated = False
        self.flags = group_flags(0.0, 0.0)
        self._memory = NO_HISTORY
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
        g = c.gain
        fx, fy = g * (a1 + a2), g * (a1 - a2)
        dx0, dy0 = self.dx, self.dy
        out, memory = self._step(c, self._prep, self.x, self.y, dx0, dy0, fx, fy, self._memory)
        x, y, dx, dy, sx, sy, friction_x, friction_y, flags = out
        tau = c.time_step
        ax, ay = (dx - dx0) / tau, (dy - dy0) / tau
        r = c.radius
        # Motor angles integrate the same displacement, so a stuck group's motor
        # angle stays bit-for-bit constant.
        theta_1 = self.theta_1 + (sx + sy) / r
        theta_2 = self.theta_2 + (sx - sy) / r
        ke, res = c.back_emf, c.resistance
        i1 = (a1 - ke * (dx + dy) / r) / res
        i2 = (a2 - ke * (dx - dy) / r) / res
        # Nothing non-finite leaves a step: s - s is 0.0 for a finite s and nan
        # otherwise, and a sum is finite only if every term is (or none is huge), so
        # one comparison covers the state and everything derived from it (rates,
        # motor torques); the device is unchanged if it fails.
        kt = c.torque_constant
        total = (x + y + fx + fy + ax + ay + theta_1 + theta_2 + friction_x + friction_y
                 + kt * i1 + kt * i2 + (dx + dy) / r + (dx - dy) / r)
        if total - total != 0.0:
            self._non_finite(v1, v2, x=x, y=y, dx=dx, dy=dy, i1=i1, i2=i2, tau_x=fx, tau_y=fy,
                             friction_x=friction_x, friction_y=friction_y)
        self._memory = memory
        self.saturated = a1 != v1 or a2 != v2
        self.v1_command, self.v2_command = v1, v2
        self.v1, self.v2 = a1, a2
        self.x, self.y, self.dx, self.dy, self.flags = x, y, dx, dy, flags
        self.friction_x, self.friction_y = friction_x, friction_y
        self.ax, self.ay = ax, ay
        self.theta_1, self.theta_2 = theta_1, theta_2
        self.i1, self.i2 = i1, i2
        self.tau_x, self.tau_y = fx, fy
        self.step_count += 1
        # t = t_base + n T rather than t += T, so sim time does not drift by rounding.
        self._steps_since_base += 1
        self.t = self._t_base + self._steps_since_base * tau

    def run(self, voltages: Any) -> Trajectory:
        """
        Apply n steps of voltage commands at once and return every step's state.

        Row k of the result equals, bit for bit, :meth:`snapshot` after the k-th of n
        calls ``step(v[k, 0], v[k, 1])``, and the device ends in the same state as
        after those calls (saturation as in :meth:`step`).

        :param voltages: commands [V], array-like of shape (n, 2): column 0 is v1,
            column 1 is v2
        :returns: a :class:`Trajectory` of n rows
        :raises InputError: on a wrong shape or a non-finite command, before any step
            (nothing changes); or if the step of row k would leave a non-finite state:
            the error names row k, and the device is left as after row k - 1 (the last
            good step; rows before k are applied, the trajectory is not returned)
        """
        v = voltage_array(voltages, '(n, 2)', 2)
        compiled = load_compiled()
        if compiled is None or not len(v):
            return self._run_interpreted(v)
        n = v.shape[0]
        c = self._coef
        state = np.array([self.x, self.y, self.dx, self.dy, self.theta_1, self.theta_2, self.v1,
                          self.v2, self.friction_x, self.friction_y]).reshape(-1, 1)
        flags = np.array([self.flags], dtype=np.int64)
        saturated = np.array([self.saturated])
        hist = np.array([self._memory], dtype=np.float64)
        # Every float and bool column of the Trajectory, written by the kernel in one pass.
        # (The rows of 2-d blocks: iterating one yields its rows as views, cheaply.)
        floats = np.empty((len(_RUN_FLOATS), n))
        bools = np.empty((len(BOOL_CODES), n), dtype=bool)
        rec = floats.reshape(-1, n, 1)
        bad = compiled.SERIAL[self._solver_def.index](
            np.array(coefficient_row(c, self._prep)), v.reshape(n, 1, 2), 0, state, flags,
            saturated, hist, rec, _RUN_CODES, bools.reshape(-1, n, 1), _RUN_BOOL_CODES)
        done = n if bad < 0 else bad
        start = self._steps_since_base
        first_count = self.step_count + 1
        if done:
            self._take_last(done, state[:, 0], rec[:, done - 1, 0], v[done - 1], flags,
                            saturated, hist)
        if bad >= 0:
            raise InputError(f'voltages[{done}]', tuple(v[done].tolist()),
                             f'the step would leave a non-finite state at t = {self.t!r} s: '
                             'the voltages, or the state they act on, are too large for these '
                             f'parameters (row {done} of {n}; the device is left after row '
                             f'{done - 1})')
        out = dict(zip(_RUN_FLOATS, floats))
        out.update(zip(BOOL_CODES, bools))
        # t_base + k T as step() computes it (k < 2^53 is exact as a float), in place.
        t = np.arange(start + 1, start + n + 1, dtype=np.float64)
        t *= c.time_step
        t += self._t_base
        out['t'] = t
        out['step_count'] = np.arange(first_count, first_count + n, dtype=np.int64)
        out['v1_command'], out['v2_command'] = v[:, 0], v[:, 1]
        # Constant over a run: each one value seen n times (read-only, stride 0, no
        # memory; np.ndarray on a buffer costs a tenth of np.broadcast_to).
        constants = np.array([getattr(self, name) for name in _CONSTANT_FIELDS])
        constants.flags.writeable = False
        for k, name in enumerate(_CONSTANT_FIELDS):
            out[name] = np.ndarray((n,), np.float64, constants, 8 * k, (0,))
        return Trajectory(**out)

    def _take_last(self, steps: int, state: np.ndarray, last: np.ndarray, command: np.ndarray,
                   flags: np.ndarray, saturated: np.ndarray, hist: np.ndarray) -> None:
        # The device takes the state after the last good one of ``steps`` steps of a
        # run, as step() leaves it: the kernel's state rows, the last recorded row for
        # the rest.
        for name, value in zip(STATE_ROWS, state.tolist()):
            setattr(self, name, value)
        values = dict(zip(_RUN_FLOATS, last.tolist()))
        for name in ('i1', 'i2', 'ax', 'ay', 'tau_x', 'tau_y'):
            setattr(self, name, values[name])
        self.v1_command, self.v2_command = command.tolist()
        self.saturated = bool(saturated[0])
        self.flags = int(flags[0])
        self._memory = tuple(hist[0].tolist())
        self.step_count += steps
        self._steps_since_base += steps
        self.t = self._t_base + self._steps_since_base * self._coef.time_step

    def _run_interpreted(self, v: np.ndarray) -> Trajectory:
        # The reference: step() and the state after it, row by row.
        n = v.shape[0]
        cols = {name: np.empty(n, dtype=np.int64 if name in _INT_FIELDS else
                               (bool if name in _BOOL_FIELDS else np.float64))
                for name in _STATE_FIELDS}
        rows = v.tolist()
        for k in range(n):
            v1, v2 = rows[k]
            try:
                self.step(v1, v2)
            except InputError as e:
                raise InputError(f'voltages[{k}]', (v1, v2), f'{e.rule} (row {k} of {n}; '
                                 f'the device is left after row {k - 1})') from None
            for name in _STATE_FIELDS:
                cols[name][k] = getattr(self, name)
        return Trajectory(**cols)

    def _non_finite(self, v1: float, v2: float, **values: float) -> None:
        bad = ', '.join(f'{k} = {v!r}' for k, v in values.items() if not math.isfinite(v))
        raise InputError('voltage command', (v1, v2),
                         f'the step would leave a non-finite state ({bad or "overflow"}) '
                         f'at t = {self.t!r} s: the voltages, or the state they act on, are '
                         'too large for these parameters; nothing changed')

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
    def force_x(self) -> float:
        """Belt force the motors apply along x, tau_x / r [N] (the axis' effort)."""
        return self.tau_x / self._coef.radius

    @property
    def force_y(self) -> float:
        """Belt force the motors apply along y, tau_y / r [N] (the axis' effort)."""
        return self.tau_y / self._coef.radius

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


def _finite(value) -> bool:
    # Fast path for plain floats: the numbers.Real check costs an ABC lookup per call,
    # which is a fifth of a step's time in a tight loop.
    if type(value) is float:
        return math.isfinite(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int too large for a float
        return False
