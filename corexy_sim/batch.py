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
N independent CoreXY machines stepped at once with numpy, for sweeps.

Each device has its own parameters and inputs.  The physics is the same as the
single device's (:mod:`corexy_sim.solvers`): the same coefficients, the same
candidates of the exact solver in the same order, the same AB2 mode logic, so a
batch of one reproduces :class:`~corexy_sim.device.CoreXYDevice` to the last bit.
No Python loop runs over devices.
"""

import numbers
from typing import Dict, Optional, Sequence, Union

from corexy_sim.device import real_array as _real_array, voltage_array
from corexy_sim.errors import InputError
from corexy_sim.model.dynamics import batch_coefficients
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, DEFAULT_SOLVER, get_solver,
                                group_flags)
import numpy as np

#: The attributes :meth:`BatchDevices.run` can record after every step.
RECORDABLE = ('x', 'y', 'dx', 'dy', 'theta_1', 'theta_2', 'v1', 'v2', 'i1', 'i2', 'friction_x',
              'friction_y', 'saturated', 'flags', 't')
_RECORD_DTYPE = {'saturated': bool, 'flags': np.int64}

#: Most devices one batch takes (memory: about 1 KB per device while stepping).
MAX_DEVICES = 10**8


def _first(mask: np.ndarray, limit: int = 10) -> str:
    idx = np.flatnonzero(mask)
    more = f' and {len(idx) - limit} more' if len(idx) > limit else ''
    return str(idx[:limit].tolist()) + more


class BatchDevices:
    """
    N machines, each with its own parameters, stepped together.

    :param params: one parameter set for all, or a sequence of N
    :param n: number of devices when ``params`` is a single set
    :param solver: a name of :data:`corexy_sim.solvers.SOLVERS` (default ``'zoh'``),
        for all devices
    :param x: initial x [m], scalar or shape (N,)
    :param y: initial y [m], scalar or shape (N,)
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
        self._c = batch_coefficients(params)
        if solver_def.check is not None:
            for p in self._c.distinct:
                solver_def.check(p)
        self._step = solver_def.batch_step
        self.params = params
        self.n = len(params)
        self.solver = solver
        self.reset(x, y)

    def reset(self, x: Union[float, np.ndarray] = 0.0,
              y: Union[float, np.ndarray] = 0.0) -> None:
        """
        Put every collar at rest at (x, y) [m].

        :raises InputError: as :meth:`CoreXYDevice.reset`: a non-real, non-finite or
            out-of-limits position, or a shape other than () or (N,) (nothing changes)
        """
        n = self.n
        c = self._c
        pos = {}
        for name, value, low, high in (('x', x, c.x_min, c.x_max), ('y', y, c.y_min, c.y_max)):
            a = _real_array(f'initial {name}', value)
            if a.shape not in ((), (n,)):
                raise InputError(f'initial {name}.shape', a.shape, f'must be () or ({n},)')
            a = np.broadcast_to(a, (n,)).astype(np.float64)
            bad = ~np.isfinite(a) | (a < low) | (a > high)
            if bad.any():
                raise InputError(f'initial {name} of devices {_first(bad)}', a[bad][:10].tolist(),
                                 'must be finite and within the travel limits')
            pos[name] = a
        with np.errstate(over='ignore'):
            theta_1 = (pos['x'] + pos['y']) / c.radius
            theta_2 = (pos['x'] - pos['y']) / c.radius
        bad = ~(np.isfinite(theta_1) & np.isfinite(theta_2))
        if bad.any():
            raise InputError(f'initial (x, y) of devices {_first(bad)}',
                             np.stack([pos['x'], pos['y']], axis=1)[bad][:10].tolist(),
                             'gives motor angles (x +- y)/r beyond the float range')
        self.x, self.y = pos['x'], pos['y']
        self.dx = np.zeros(n)
        self.dy = np.zeros(n)
        self.theta_1, self.theta_2 = theta_1, theta_2
        self.v1 = np.zeros(n)
        self.v2 = np.zeros(n)
        self.friction_x = np.zeros(n)
        self.friction_y = np.zeros(n)
        self.saturated = np.zeros(n, dtype=bool)
        self._limits = ((self.x <= c.x_min) * AT_X_MIN | (self.x >= c.x_max) * AT_X_MAX
                        | (self.y <= c.y_min) * AT_Y_MIN | (self.y >= c.y_max) * AT_Y_MAX)
        self.step_count = 0
        self._memory = None

    @property
    def t(self) -> np.ndarray:
        """Sim time of each device [s], shape (N,)."""
        return self.step_count * self._c.time_step

    def step(self, voltages: np.ndarray) -> None:
        """
        Apply one step of motor voltages to every device.

        :param voltages: [V], shape (N, 2): column 0 is v1, column 1 is v2
        :raises InputError: on a wrong shape or a non-finite voltage (nothing changes)
        """
        v = _real_array('voltages', voltages)
        if v.shape != (self.n, 2):
            raise InputError('voltages.shape', v.shape,
                             f'the voltages have shape {v.shape}: expected ({self.n}, 2)')
        v = v.astype(np.float64)
        bad = ~np.isfinite(v).all(axis=1)
        if bad.any():
            raise InputError(f'voltages of devices {_first(bad)}', v[bad][:10].tolist(),
                             'must be finite numbers')
        c = self._c
        lim = c.supply
        a1 = np.clip(v[:, 0], -lim, lim)
        a2 = np.clip(v[:, 1], -lim, lim)
        # The article's history dict is updated in place: give it a copy, so that a
        # rejected step leaves the batch unchanged (zoh's memory is an immutable tuple).
        memory = dict(self._memory) if isinstance(self._memory, dict) else self._memory
        with np.errstate(over='ignore', invalid='ignore'):
            fx, fy = c.gain * (a1 + a2), c.gain * (a1 - a2)
            out, memory = self._step(c, self.x, self.y, self.dx, self.dy, fx, fy, memory)
            x, y, dx, dy, sx, sy, friction_x, friction_y, limits = out
            r = c.radius
            theta_1 = self.theta_1 + (sx + sy) / r
            theta_2 = self.theta_2 + (sx - sy) / r
            # As CoreXYDevice.step: the state and everything derived when read (rates,
            # currents, motor torques) must be finite, or the step is refused.
            i1 = (a1 - c.back_emf * (dx + dy) / r) / c.resistance
            i2 = (a2 - c.back_emf * (dx - dy) / r) / c.resistance
            total = (x + y + fx + fy + theta_1 + theta_2 + friction_x + friction_y
                     + c.torque_constant * i1 + c.torque_constant * i2 + (dx + dy) / r
                     + (dx - dy) / r + (dx - self.dx) / c.time_step
                     + (dy - self.dy) / c.time_step)
            bad = ~np.isfinite(total)
        if bad.any():
            raise InputError(f'voltages of devices {_first(bad)}', v[bad][:10].tolist(),
                             'the step would leave a non-finite state: the voltages, or the '
                             'state they act on, are too large for these parameters; '
                             'nothing changed')
        self._memory = memory
        self.saturated = (a1 != v[:, 0]) | (a2 != v[:, 1])
        self.x, self.y, self.dx, self.dy = x, y, dx, dy
        self.friction_x, self.friction_y, self._limits = friction_x, friction_y, limits
        self.theta_1, self.theta_2 = theta_1, theta_2
        self.v1, self.v2 = a1, a2
        self.step_count += 1

    def run(self, voltages: np.ndarray, record: Sequence[str] = ()) -> Dict[str, np.ndarray]:
        """
        Advance every device ``steps`` steps; optionally keep some state arrays per step.

        Equal, bit for bit, to ``steps`` calls of :meth:`step` with ``voltages[k]``;
        the batch's attributes hold the final state afterwards.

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
        out = {name: np.empty((steps, self.n), dtype=_RECORD_DTYPE.get(name, np.float64))
               for name in record}
        for k in range(steps):
            try:
                self.step(v[k])
            except InputError as e:
                raise InputError(f'voltages[{k}]', e.value, f'{e.rule} (at step {k} of {steps} '
                                 f'for {e.name}; the batch is left after step {k - 1})') from None
            for name in record:
                out[name][k] = getattr(self, name)
        return out

    # Derived from the state when read, not every step (a sweep reads them rarely).

    @property
    def flags(self) -> np.ndarray:
        """STUCK_* and AT_* bits of every device, shape (N,) (as ``CoreXYDevice.flags``)."""
        return group_flags(self.dx, self.dy) | self._limits

    @property
    def i1(self) -> np.ndarray:
        """Motor 1 current [A], shape (N,) (Eq. 32)."""
        c = self._c
        return (self.v1 - c.back_emf * (self.dx + self.dy) / c.radius) / c.resistance

    @property
    def i2(self) -> np.ndarray:
        """Motor 2 current [A], shape (N,) (Eq. 33)."""
        c = self._c
        return (self.v2 - c.back_emf * (self.dx - self.dy) / c.radius) / c.resistance
