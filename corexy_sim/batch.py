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
N independent CoreXY machines stepped at once, for sweeps.

Each device has its own parameters and inputs.  The physics is the single
device's: every device runs the same solver kernel (:mod:`corexy_sim.solvers`)
through :func:`corexy_sim.solvers.drive.advance_device`, compiled with numba and
spread over the cores (a ``prange`` loop over devices, each device through all
the steps of a call), so a batch reproduces
:class:`~corexy_sim.device.CoreXYDevice` to the last bit.  Without numba (or with
``COREXY_SIM_JIT=0``) the same loop runs interpreted, with a warning: the same
bits, about a hundred times slower.
"""

import numbers
import types
from typing import Dict, Mapping, Optional, Sequence, Tuple, Union
import warnings

from corexy_sim.device import real_array as _real_array, voltage_array
from corexy_sim.errors import InputError, ParameterError
from corexy_sim.model import dynamics
from corexy_sim.model.dynamics import coefficients
from corexy_sim.model.params import CoreXYParams, invalid_rows, PARAMETER_NAMES
from corexy_sim.solvers import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, DEFAULT_SOLVER, get_solver,
                                group_flags, load_compiled, NO_HISTORY, STUCK_U, STUCK_W,
                                STUCK_X, STUCK_Y)
from corexy_sim.solvers.common import COEF_INDEX, coefficient_row, ROW_SIZE
from corexy_sim.solvers.drive import BOOL_CODES, RECORD_CODES, run_interpreted, STATE_ROWS
import numpy as np

#: Most devices one batch takes (memory: about 200 bytes per device, and the inputs).
MAX_DEVICES = 10**8

#: The attributes :meth:`BatchDevices.run` can record after every step.
RECORDABLE = ('x', 'y', 'dx', 'dy', 'theta_1', 'theta_2', 'v1', 'v2', 'i1', 'i2', 'friction_x',
              'friction_y', 'saturated', 'flags', 't')
_ROW = {name: k for k, name in enumerate(STATE_ROWS)}
# saturated comes as a bool from the kernel's flag record, the rest as floats
# (flags converted to int64: exact, the bits are small integers).
_BOOL_CODE = {'saturated': BOOL_CODES.index('saturated')}
_CODE = {name: k for k, name in enumerate(RECORD_CODES) if name not in _BOOL_CODE}
_NO_CODES = np.empty(0, dtype=np.int64)

_INTERPRETED_WARNING = ('numba is not available (or COREXY_SIM_JIT=0): BatchDevices runs its '
                        'solver loop interpreted, about 100 times slower; '
                        "pip install 'corexy_sim[batch]' for the compiled kernels")


def _first(mask: np.ndarray, limit: int = 10) -> str:
    idx = np.flatnonzero(mask)
    more = f' and {len(idx) - limit} more' if len(idx) > limit else ''
    return str(idx[:limit].tolist()) + more


def _distinct(params: Sequence[CoreXYParams]):
    # Each distinct parameter set once, however many devices share it: devices holding
    # the same object are grouped by identity (no hashing per device), the distinct
    # objects by value.  Returns (the distinct sets, device -> set index (N,)).
    ids = np.fromiter(map(id, params), dtype=np.uint64, count=len(params))
    _unique, first, inverse = np.unique(ids, return_index=True, return_inverse=True)
    for k in first.tolist():
        if not isinstance(params[k], CoreXYParams):
            raise InputError('params', params[k], f'entry {k} is not a CoreXYParams')
    distinct: Dict[CoreXYParams, int] = {}
    slot = np.fromiter((distinct.setdefault(params[k], len(distinct)) for k in first.tolist()),
                       dtype=np.intp, count=len(first))
    return tuple(distinct), slot[inverse.reshape(-1)]


class BatchDevices:
    """
    N machines, each with its own parameters, stepped together.

    :param params: one parameter set for all, or a sequence of N
    :param n: number of devices when ``params`` is a single set
    :param solver: a name of :data:`corexy_sim.solvers.SOLVERS` (default ``'zoh'``),
        for all devices
    :param x: initial x [m], scalar or shape (N,)
    :param y: initial y [m], scalar or shape (N,)

    The state attributes (``x, y, dx, dy, theta_1, theta_2, v1, v2, friction_x,
    friction_y``, float64; ``saturated``, bool; ``flags``, int64; the derived
    ``i1, i2, t``) are arrays of shape (N,) in SI units, replaced (not written
    into) by every step, so an array read earlier keeps its values.
    """

    def __init__(self, params: Union[CoreXYParams, Sequence[CoreXYParams], None] = None,
                 n: Optional[int] = None, solver: str = DEFAULT_SOLVER,
                 x: Union[float, np.ndarray] = 0.0, y: Union[float, np.ndarray] = 0.0):
        solver_def = get_solver(solver)
        if params is None or isinstance(params, CoreXYParams):
            if (isinstance(n, bool) or not isinstance(n, numbers.Integral)
                    or not 1 <= n <= MAX_DEVICES):
                raise InputError('n', n, f'give an integer 1 <= n <= {MAX_DEVICES} with a '
                                 'single parameter set')
            params = [params or CoreXYParams()] * int(n)
        elif isinstance(params, (str, bytes)) or not isinstance(params, Sequence):
            raise InputError('params', params, 'must be a CoreXYParams or a sequence of them')
        params = list(params)
        if not params:
            raise InputError('params', params, 'is empty: need at least one device')
        if len(params) > MAX_DEVICES:
            raise InputError('params', f'{len(params)} sets', f'at most {MAX_DEVICES} devices')
        distinct, index = _distinct(params)
        table = np.empty((len(distinct), ROW_SIZE))
        for k, p in enumerate(distinct):
            c = coefficients(p)       # check_derived: a ParameterError names the culprit
            if solver_def.check is not None:
                solver_def.check(p)
            table[k] = coefficient_row(c, solver_def.prepare(c))
        self._solver = solver_def
        self._table, self._index = table, index
        #: The distinct parameter sets, in the order of the rows of the coefficient table.
        self.distinct = distinct
        self.params = params
        self.n = len(params)
        self.solver = solver
        self.reset(x, y)

    @classmethod
    def from_columns(cls, columns: Mapping[str, np.ndarray], n: Optional[int] = None,
                     solver: str = DEFAULT_SOLVER, x: Union[float, np.ndarray] = 0.0,
                     y: Union[float, np.ndarray] = 0.0,
                     base: Optional[CoreXYParams] = None) -> 'BatchDevices':
        """
        Build N machines from columns of parameter values, checked column-wise.

        The same devices, to the last bit, as ``BatchDevices([base.replace(**row)
        for row in rows], ...)``, without building a :class:`CoreXYParams` per
        device (:func:`coefficient_table`): for large sweeps, where that costs
        as much as stepping.  ``params`` and ``distinct`` are None on such a batch.

        :param columns: {parameter name: values, scalar or shape (N,)}
        :param n: the number of devices when every column is a scalar
        :param solver: as for the constructor
        :param x: initial x [m], scalar or shape (N,)
        :param y: initial y [m], scalar or shape (N,)
        :param base: the parameters of the names not in ``columns`` (default Table 1)
        :raises ParameterError: the error the first invalid device's parameter set
            raises, its rule ending with the device index
        :raises InputError: on an unknown name or a column of the wrong shape
        """
        table, errors = coefficient_table(columns, n, solver, base)
        if errors:
            k = min(errors)
            e = errors[k]
            raise ParameterError(e.name, e.value, f'{e.rule} (device {k})')
        return cls.from_table(table, solver, x, y)

    @classmethod
    def from_table(cls, table: np.ndarray, solver: str = DEFAULT_SOLVER,
                   x: Union[float, np.ndarray] = 0.0,
                   y: Union[float, np.ndarray] = 0.0) -> 'BatchDevices':
        """
        Build N machines from rows of :func:`coefficient_table` (one per device).

        :param table: shape (N, ROW_SIZE), the valid rows of a
            :func:`coefficient_table` of the same ``solver`` (not checked again)
        :param solver: the solver the table was computed for
        :param x: initial x [m], scalar or shape (N,)
        :param y: initial y [m], scalar or shape (N,)
        :raises InputError: on a table of the wrong shape or with a non-finite
            time step, or an initial position as for :meth:`reset`
        """
        solver_def = get_solver(solver)
        table = np.ascontiguousarray(table, dtype=np.float64)
        if table.ndim != 2 or table.shape[1] != ROW_SIZE or not 1 <= len(table) <= MAX_DEVICES:
            raise InputError('table.shape', table.shape, f'must be (N, {ROW_SIZE}) with 1 <= N '
                             f'<= {MAX_DEVICES}')
        if not np.isfinite(table[:, COEF_INDEX['time_step']]).all():
            raise InputError('table', 'a non-finite time step', 'rows must come from '
                             'coefficient_table (valid rows only)')
        self = cls.__new__(cls)
        self._solver = solver_def
        self._table, self._index = table, np.arange(len(table), dtype=np.intp)
        self.distinct = None
        self.params = None
        self.n = len(table)
        self.solver = solver
        self.reset(x, y)
        return self

    def _coef(self, name: str) -> np.ndarray:
        # One coefficient of every device, shape (N,).
        return self._table[self._index, COEF_INDEX[name]]

    def reset(self, x: Union[float, np.ndarray] = 0.0,
              y: Union[float, np.ndarray] = 0.0) -> None:
        """
        Put every collar at rest at (x, y) [m].

        :raises InputError: as :meth:`CoreXYDevice.reset`: a non-real, non-finite or
            out-of-limits position, or a shape other than () or (N,) (nothing changes)
        """
        n = self.n
        limits = {name: self._coef(name) for name in ('x_min', 'x_max', 'y_min', 'y_max')}
        pos = {}
        for name, value, low, high in (('x', x, limits['x_min'], limits['x_max']),
                                       ('y', y, limits['y_min'], limits['y_max'])):
            a = _real_array(f'initial {name}', value)
            if a.shape not in ((), (n,)):
                raise InputError(f'initial {name}.shape', a.shape, f'must be () or ({n},)')
            a = np.broadcast_to(a, (n,)).astype(np.float64)
            bad = ~np.isfinite(a) | (a < low) | (a > high)
            if bad.any():
                raise InputError(f'initial {name} of devices {_first(bad)}', a[bad][:10].tolist(),
                                 'must be finite and within the travel limits')
            pos[name] = a
        radius = self._coef('radius')
        with np.errstate(over='ignore'):
            theta_1 = (pos['x'] + pos['y']) / radius
            theta_2 = (pos['x'] - pos['y']) / radius
        bad = ~(np.isfinite(theta_1) & np.isfinite(theta_2))
        if bad.any():
            raise InputError(f'initial (x, y) of devices {_first(bad)}',
                             np.stack([pos['x'], pos['y']], axis=1)[bad][:10].tolist(),
                             'gives motor angles (x +- y)/r beyond the float range')
        state = np.zeros((len(STATE_ROWS), n))
        state[_ROW['x']], state[_ROW['y']] = pos['x'], pos['y']
        state[_ROW['theta_1']], state[_ROW['theta_2']] = theta_1, theta_2
        self._state = state
        # At rest every group is stuck (CoreXYDevice.reset: group_flags(0, 0) and the limits).
        self._flags = (group_flags(0.0, 0.0)
                       | (pos['x'] <= limits['x_min']) * AT_X_MIN
                       | (pos['x'] >= limits['x_max']) * AT_X_MAX
                       | (pos['y'] <= limits['y_min']) * AT_Y_MIN
                       | (pos['y'] >= limits['y_max']) * AT_Y_MAX).astype(np.int64)
        self._saturated = np.zeros(n, dtype=bool)
        self._hist = np.tile(np.array(NO_HISTORY), (n, 1))
        self.step_count = 0

    # -- stepping -------------------------------------------------------------------

    def step(self, voltages: np.ndarray) -> None:
        """
        Apply one step of motor voltages to every device.

        :param voltages: [V], shape (N, 2): column 0 is v1, column 1 is v2
        :raises InputError: on a wrong shape or a non-finite voltage, or if the step
            would leave a non-finite state for some device (nothing changes)
        """
        v = _real_array('voltages', voltages)
        if v.shape != (self.n, 2):
            raise InputError('voltages.shape', v.shape,
                             f'the voltages have shape {v.shape}: expected ({self.n}, 2)')
        v = np.ascontiguousarray(v, dtype=np.float64)
        bad = ~np.isfinite(v).all(axis=1)
        if bad.any():
            raise InputError(f'voltages of devices {_first(bad)}', v[bad][:10].tolist(),
                             'must be finite numbers')
        failed = self._advance(v[None], np.empty((0, 1, self.n)), _NO_CODES,
                               np.empty((0, 1, self.n), dtype=bool), _NO_CODES)
        if failed is not None:
            _k, devices = failed
            raise InputError(f'voltages of devices {_first(devices)}', v[devices][:10].tolist(),
                             'the step would leave a non-finite state: the voltages, or the '
                             'state they act on, are too large for these parameters; '
                             'nothing changed')

    def run(self, voltages: np.ndarray, record: Sequence[str] = ()) -> Dict[str, np.ndarray]:
        """
        Advance every device ``steps`` steps in one call; optionally keep values per step.

        Equal, bit for bit, to ``steps`` calls of :meth:`step` with ``voltages[k]``;
        the batch's attributes hold the final state afterwards.  Each device goes
        through all the steps of the call before the next (compiled, in parallel).

        :param voltages: [V], shape (steps, N, 2): ``voltages[k, i]`` = (v1, v2) of
            device i at step k
        :param record: names of :data:`RECORDABLE` attributes to keep after every step
        :returns: ``{name: array of shape (steps, N)}`` for each name of ``record``
            (row k = the attribute after step k); empty by default
        :raises InputError: on a wrong shape, a non-finite command or an unknown name,
            before any step (nothing changes); or if step k would leave a non-finite
            state for some device: the error names k and the devices, and the batch is
            left as after step k - 1 (every device; the result is not returned)
        """
        v = voltage_array(voltages, f'(steps, {self.n}, 2)', 3)
        if v.shape[1] != self.n:
            raise InputError('voltages.shape', v.shape,
                             f'the voltages have shape {v.shape}: expected (steps, {self.n}, 2)')
        record = tuple(record)
        unknown = [name for name in record if name not in RECORDABLE]
        if unknown:
            raise InputError('record', unknown, f'must be names of {RECORDABLE}')
        steps = v.shape[0]
        kernel_names = [name for name in record if name in _CODE]
        codes = np.array([_CODE[name] for name in kernel_names], dtype=np.int64)
        bool_names = [name for name in record if name in _BOOL_CODE]
        bcodes = np.array([_BOOL_CODE[name] for name in bool_names], dtype=np.int64)
        rec = np.empty((len(codes), steps, self.n))
        brec = np.empty((len(bcodes), steps, self.n), dtype=bool)
        start = self.step_count
        failed = self._advance(v, rec, codes, brec, bcodes)
        if failed is not None:
            k, devices = failed
            raise InputError(f'voltages[{k}]', v[k][devices][:10].tolist(),
                             f'the step would leave a non-finite state for devices '
                             f'{_first(devices)} (step {k} of {steps}): the voltages, or the '
                             'state they act on, are too large for these parameters; the '
                             f'batch is left after step {k - 1}')
        out = {}
        for name in record:
            if name in _BOOL_CODE:
                out[name] = brec[bool_names.index(name)]
            elif name in _CODE:
                col = rec[kernel_names.index(name)]
                out[name] = col.astype(np.int64) if name == 'flags' else col
            else:  # t
                counts = np.arange(start + 1, start + steps + 1)
                out[name] = counts[:, None] * self._coef('time_step')[None, :]
        return out

    def _advance(self, v: np.ndarray, rec: np.ndarray, codes: np.ndarray, brec: np.ndarray,
                 bcodes: np.ndarray):
        # Run the kernels on copies of the state (the batch's arrays are replaced, never
        # written into); on a non-finite state, rerun up to the step before it.
        # Returns None, or (the first bad step k, the devices failing at k (mask)).
        state, flags = self._state.copy(), self._flags.copy()
        saturated, hist = self._saturated.copy(), self._hist.copy()
        bad = np.full(self.n, -1, dtype=np.int64)
        _drive(self._solver, self._table, self._index, v, state, flags, saturated, hist, rec,
               codes, brec, bcodes, bad)
        failed = None
        if (bad >= 0).any():
            k = int(bad[bad >= 0].min())
            failed = (k, bad == k)
            state, flags = self._state.copy(), self._flags.copy()
            saturated, hist = self._saturated.copy(), self._hist.copy()
            if k:
                _drive(self._solver, self._table, self._index, v[:k], state, flags, saturated,
                       hist, np.empty((0, k, self.n)), _NO_CODES,
                       np.empty((0, k, self.n), dtype=bool), _NO_CODES, bad)
            steps = k
        else:
            steps = v.shape[0]
        self._state, self._flags, self._saturated, self._hist = state, flags, saturated, hist
        self.step_count += steps
        return failed

    # -- state (rows of the state array: read-only views, replaced by every step) -----

    x = property(lambda self: self._state[_ROW['x']], doc='Collar x [m], shape (N,).')
    y = property(lambda self: self._state[_ROW['y']], doc='Collar y [m], shape (N,).')
    dx = property(lambda self: self._state[_ROW['dx']], doc='Collar x velocity [m/s], (N,).')
    dy = property(lambda self: self._state[_ROW['dy']], doc='Collar y velocity [m/s], (N,).')
    theta_1 = property(lambda self: self._state[_ROW['theta_1']], doc='Motor 1 angle [rad].')
    theta_2 = property(lambda self: self._state[_ROW['theta_2']], doc='Motor 2 angle [rad].')
    v1 = property(lambda self: self._state[_ROW['v1']], doc='Motor 1 voltage applied [V].')
    v2 = property(lambda self: self._state[_ROW['v2']], doc='Motor 2 voltage applied [V].')
    friction_x = property(lambda self: self._state[_ROW['friction_x']],
                          doc='Friction (and end-stop) force x of the last step [N m].')
    friction_y = property(lambda self: self._state[_ROW['friction_y']],
                          doc='Friction (and end-stop) force y of the last step [N m].')
    saturated = property(lambda self: self._saturated,
                         doc='Whether a command of the last step saturated, shape (N,) bool.')

    @property
    def flags(self) -> np.ndarray:
        """STUCK_* and AT_* bits of every device, shape (N,) (as ``CoreXYDevice.flags``)."""
        return self._flags

    @property
    def t(self) -> np.ndarray:
        """Sim time of each device [s], shape (N,)."""
        return self.step_count * self._coef('time_step')

    @property
    def i1(self) -> np.ndarray:
        """Motor 1 current [A], shape (N,) (Eq. 32)."""
        r = self._coef('radius')
        return (self.v1 - self._coef('back_emf') * (self.dx + self.dy) / r) / self._coef(
            'resistance')

    @property
    def i2(self) -> np.ndarray:
        """Motor 2 current [A], shape (N,) (Eq. 33)."""
        r = self._coef('radius')
        return (self.v2 - self._coef('back_emf') * (self.dx - self.dy) / r) / self._coef(
            'resistance')


#: Coefficients the solvers' ``prepare`` may read in :func:`coefficient_table`'s fast
#: path: every one but the friction capacities (a sweep over friction then prepares
#: once); a prepare that reads more is called per device instead.
_PREPARE_FIELDS = ('time_step', 'radius', 'resistance', 'torque_constant', 'back_emf',
                   'mass_x', 'mass_y', 'damping', 'gain', 'supply', 'x_min', 'x_max', 'y_min',
                   'y_max')


def _derived_out_of_range(p, c) -> np.ndarray:
    # Column-wise dynamics.check_derived: True where a coefficient a step computes is
    # outside DERIVED_RANGE (the same quantities, by the same operations, as
    # dynamics.derived_quantities; flagged rows are checked again one by one).
    low, high = dynamics.DERIVED_RANGE
    r_times_r = p.pulley_radius * p.motor_resistance

    def quotient(num, den):
        safe = np.where(den == 0.0, 1.0, den)
        return np.where(den == 0.0, np.where(num == 0.0, 0.0, np.inf), num / safe)

    divisors = [p.time_step, c.mass_x, c.mass_y, c.gain, 1.0 / p.motor_resistance,
                1.0 / p.pulley_radius]
    zero_ok = [quotient(2.0 * p.torque_constant * p.back_emf_constant, r_times_r),
               quotient(p.back_emf_constant, r_times_r)]
    for name in ('x_min', 'x_max', 'y_min', 'y_max'):
        limit = getattr(p, name)
        zero_ok.append(np.where(np.isfinite(limit), np.abs(limit) / p.pulley_radius, 0.0))
    cx, cy, cu, cw = c.static
    zero_ok += [cx, cy, cu, cw, cx + cu + cw, cy + cu + cw, cx + cy + 2.0 * cu,
                cx + cy + 2.0 * cw]
    bad = np.zeros(np.shape(p.time_step), dtype=bool)
    for value in divisors:
        bad |= ~(np.isfinite(value) & (low <= np.abs(value)) & (np.abs(value) <= high))
    for value in zero_ok:
        bad |= ~(np.isfinite(value) & (np.abs(value) <= high))
    torque = 2.0 * c.gain * p.supply_voltage
    finite = np.isfinite(p.supply_voltage)
    bad |= finite & ~(np.isfinite(torque) & (low <= np.abs(torque)) & (np.abs(torque) <= high))
    return bad


def _column_coefficients(p) -> types.SimpleNamespace:
    # The fields of dynamics.Coefficients, each an array (N,), computed by the same
    # functions (plain float arithmetic, elementwise the same operations in the
    # same order, so every value is bit for bit the scalar one).
    c = types.SimpleNamespace()
    dynamics.fill_coefficients(c, p)
    return c


class _PrepareView:
    # The coefficients of one device that _PREPARE_FIELDS names (reading another one
    # raises AttributeError: the prepare then runs per device).
    __slots__ = _PREPARE_FIELDS


def _row_view(c, k: int) -> types.SimpleNamespace:
    # Every coefficient of device k, as Python floats (a Coefficients look-alike).
    view = types.SimpleNamespace()
    for name in _PREPARE_FIELDS:
        setattr(view, name, float(getattr(c, name)[k]))
    for name in ('static', 'kinetic', 'torque_bounds'):
        setattr(view, name, tuple(float(v[k]) for v in getattr(c, name)))
    return view


def _prepare_columns(solver_def, c, n: int) -> np.ndarray:
    # m of every device, shape (n, PREP_SIZE): prepare once per distinct set of the
    # coefficients it may read (by their bits), or per device if it reads more.
    keys = np.ascontiguousarray(np.stack([np.broadcast_to(getattr(c, f), (n,))
                                          for f in _PREPARE_FIELDS], axis=1))
    _u, first, inverse = np.unique(keys.view(np.dtype((np.void, keys.shape[1] * 8))),
                                   return_index=True, return_inverse=True)
    try:
        rows = []
        for k in first.tolist():
            view = _PrepareView()
            for j, f in enumerate(_PREPARE_FIELDS):
                setattr(view, f, float(keys[k, j]))
            rows.append(solver_def.prepare(view))
        return np.array(rows, dtype=np.float64).reshape(len(first), -1)[inverse.reshape(-1)]
    except AttributeError:
        return np.array([solver_def.prepare(_row_view(c, k)) for k in range(n)],
                        dtype=np.float64)


def _given_columns(columns, n):
    # The columns as float64 arrays, and N (checked).
    given = {}
    for name, values in columns.items():
        if name not in PARAMETER_NAMES:
            raise InputError(str(name), 'a column', 'unknown parameter; known: '
                             + ', '.join(PARAMETER_NAMES))
        a = np.asarray(values)
        if a.dtype.kind not in 'iuf':
            raise InputError(name, a.dtype.name, 'a column must hold real numbers')
        given[name] = a.astype(np.float64)
    shapes = {a.shape for a in given.values()} - {()}
    if len(shapes) > 1 or any(len(s) != 1 for s in shapes):
        raise InputError('columns', sorted(shapes), 'columns must be scalars or of one '
                         'shape (N,)')
    if shapes:
        count = next(iter(shapes))[0]
    elif isinstance(n, numbers.Integral) and not isinstance(n, bool):
        count = int(n)
    else:
        raise InputError('n', n, 'give the number of devices when every column is a scalar')
    if not 1 <= count <= MAX_DEVICES or (n is not None and n != count):
        raise InputError('n', n if n is not None else count,
                         f'must be 1 .. {MAX_DEVICES} and match the columns')
    return given, count


def coefficient_table(columns: Mapping[str, np.ndarray], n: Optional[int] = None,
                      solver: str = DEFAULT_SOLVER, base: Optional[CoreXYParams] = None
                      ) -> Tuple[np.ndarray, Dict[int, ParameterError]]:
    """
    Return the solver coefficient rows of N parameter sets given as columns.

    Row k is bit for bit what ``BatchDevices([p_k])`` computes for
    ``p_k = base.replace(**{name: columns[name][k]})``, but every rule
    (:func:`corexy_sim.model.params.validate`, the derived ranges of
    :func:`corexy_sim.model.dynamics.check_derived`) is checked and every
    coefficient computed column-wise with numpy; only the rows that break a
    rule (and, for solvers with a ``check``, every row) go through the
    scalar path, which gives their error.

    :param columns: {parameter name: values, scalar or shape (N,)}
    :param n: N when every column is a scalar
    :param solver: a name of :data:`corexy_sim.solvers.SOLVERS`
    :param base: the parameters of the names not in ``columns`` (default Table 1)
    :returns: (table, errors): table of shape (N, ROW_SIZE) (rows of invalid sets
        are NaN), errors {row k: the ParameterError its set raises}
    :raises InputError: on an unknown name, a non-numeric column or a column
        of a shape other than () or (N,)
    """
    solver_def = get_solver(solver)
    base = base if base is not None else CoreXYParams()
    if not isinstance(base, CoreXYParams):
        raise InputError('base', base, 'must be a CoreXYParams')
    given, count = _given_columns(columns, n)
    cols = {name: np.broadcast_to(given.get(name, getattr(base, name)), (count,))
            for name in PARAMETER_NAMES}
    p = types.SimpleNamespace(**cols)
    with np.errstate(all='ignore'):
        bad = invalid_rows(cols)
        c = _column_coefficients(p)
        bad |= _derived_out_of_range(p, c)
    slow = np.arange(count) if solver_def.check is not None else np.flatnonzero(bad)
    errors, fixed = _scalar_rows(solver_def, base, given, slow, bad)
    ok = np.ones(count, dtype=bool)
    ok[list(errors)] = False
    table = np.full((count, ROW_SIZE), np.nan)
    good = np.flatnonzero(ok & ~bad)
    if len(good):
        sub = types.SimpleNamespace(**{f: (tuple(v[good] for v in val) if isinstance(val, tuple)
                                           else np.broadcast_to(val, (count,))[good])
                                       for f, val in vars(c).items()})
        m = _prepare_columns(solver_def, sub, len(good))
        rows = coefficient_row(sub, tuple(m.T))
        table[good] = np.stack(np.broadcast_arrays(*rows), axis=1)
    for k, row in fixed.items():
        table[k] = row
    return table, errors


def _scalar_rows(solver_def, base, given, rows, bad):
    # The scalar path (CoreXYParams, coefficients, the solver's check) for ``rows``:
    # returns ({row: its ParameterError}, {row flagged in ``bad`` but valid: its row}).
    errors: Dict[int, ParameterError] = {}
    fixed = {}
    flat = {name: a.reshape(-1) for name, a in given.items()}
    for k in rows.tolist():
        try:
            pk = base.replace(**{name: float(a[k if a.size > 1 else 0])
                                 for name, a in flat.items()})
            ck = coefficients(pk)
            if solver_def.check is not None:
                solver_def.check(pk)
        except ParameterError as e:
            errors[k] = e
            continue
        if bad[k]:      # flagged column-wise but valid: the scalar path's row
            fixed[k] = coefficient_row(ck, solver_def.prepare(ck))
    return errors, fixed


_warned = []


def _drive(solver, table, index, v, state, flags, saturated, hist, rec, codes, brec, bcodes,
           bad) -> None:
    compiled = load_compiled()
    if compiled is not None:
        if index.shape[0] == 1:
            # One device: the serial driver (waking the thread pool would cost more than
            # it brings, and device.run shares this compiled code).
            bad[0] = compiled.SERIAL[solver.index](table[index[0]], v, 0, state, flags,
                                                   saturated, hist, rec, codes, brec, bcodes)
        else:
            compiled.DRIVERS[solver.index](table, index, v, state, flags, saturated, hist, rec,
                                           codes, brec, bcodes, bad)
        return
    if not _warned:
        _warned.append(True)
        warnings.warn(_INTERPRETED_WARNING, RuntimeWarning, stacklevel=4)
    run_interpreted(solver.kernel, table, index, v, state, flags, saturated, hist, rec, codes,
                    brec, bcodes, bad)


#: numba's threading layers that take parallel launches from several threads at once
#: (numba's documentation: tbb and omp are thread-safe, workqueue is not: two threads
#: launching at once abort the process).
_THREAD_SAFE_LAYERS = ('tbb', 'omp')


def set_run_threads(n: int) -> int:
    """
    Spread the calling thread's :meth:`BatchDevices.run` over at most ``n`` threads.

    numba's thread count is per calling thread, so each thread of a pool can have
    its own (a pool of k threads on c cores: c // k each); the other threads keep
    theirs.  Capped at the threads numba started (``NUMBA_NUM_THREADS``, default
    one per core).

    :param n: threads, >= 1
    :returns: the count now in effect for this thread (1 when the kernels run
        interpreted)
    :raises InputError: if ``n`` is not an integer >= 1
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise InputError('threads', n, 'must be an integer >= 1')
    compiled = load_compiled()
    if compiled is None:
        return 1
    return compiled.set_threads(n)


def concurrent_runs_safe() -> bool:
    """
    Return whether :meth:`BatchDevices.run` may run in several threads at once.

    Loads the compiled kernels and starts numba's threading layer (one run of a
    two-device batch) to learn which layer numba chose: True with ``tbb`` or
    ``omp`` (thread-safe) or without numba (the interpreted loop), False with
    ``workqueue``, which aborts the process on two parallel launches at once
    (then let one thread call :meth:`BatchDevices.run` at a time).
    """
    compiled = load_compiled()
    if compiled is None:
        return True
    BatchDevices(n=2).run(np.zeros((1, 2, 2)))
    return compiled.threading_layer() in _THREAD_SAFE_LAYERS


__all__ = ['BatchDevices', 'coefficient_table', 'concurrent_runs_safe', 'MAX_DEVICES',
           'RECORDABLE', 'set_run_threads', 'STUCK_U', 'STUCK_W', 'STUCK_X', 'STUCK_Y']
