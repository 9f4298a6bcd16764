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

from typing import Optional, Sequence, Union

from corexy_sim.errors import InputError
from corexy_sim.model.dynamics import batch_coefficients
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, DEFAULT_SOLVER, get_solver,
                                group_flags)
import numpy as np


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
        self._step = get_solver(solver).batch_step
        if params is None or isinstance(params, CoreXYParams):
            if n is None or n < 1:
                raise ValueError(f'n = {n!r} is invalid: give n >= 1 with a single parameter set')
            params = [params or CoreXYParams()] * n
        params = list(params)
        if not params:
            raise ValueError('params is empty: need at least one device')
        check = get_solver(solver).check
        if check is not None:
            for p in set(params):
                check(p)
        self.params = params
        self.n = len(params)
        self.solver = solver
        self._c = batch_coefficients(params)
        self.reset(x, y)

    def reset(self, x: Union[float, np.ndarray] = 0.0,
              y: Union[float, np.ndarray] = 0.0) -> None:
        """Put every collar at rest at (x, y) [m]."""
        n = self.n
        self.x = np.broadcast_to(np.asarray(x, dtype=np.float64), (n,)).copy()
        self.y = np.broadcast_to(np.asarray(y, dtype=np.float64), (n,)).copy()
        c = self._c
        for name, value, low, high in (('x', self.x, c.x_min, c.x_max),
                                       ('y', self.y, c.y_min, c.y_max)):
            bad = ~np.isfinite(value) | (value < low) | (value > high)
            if bad.any():
                raise InputError(f'initial {name} of devices {np.flatnonzero(bad).tolist()}',
                                 value[bad].tolist(),
                                 'must be finite and within the travel limits')
        self.dx = np.zeros(n)
        self.dy = np.zeros(n)
        self.theta_1 = (self.x + self.y) / c.radius
        self.theta_2 = (self.x - self.y) / c.radius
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
        v = np.asarray(voltages, dtype=np.float64)
        if v.shape != (self.n, 2):
            raise InputError('voltages.shape', v.shape,
                             f'the voltages have shape {v.shape}: expected ({self.n}, 2)')
        bad = ~np.isfinite(v).all(axis=1)
        if bad.any():
            raise InputError(f'voltages of devices {np.flatnonzero(bad).tolist()}',
                             v[bad].tolist(), 'must be finite numbers')
        c = self._c
        lim = c.supply
        a1 = np.clip(v[:, 0], -lim, lim)
        a2 = np.clip(v[:, 1], -lim, lim)
        self.saturated = (a1 != v[:, 0]) | (a2 != v[:, 1])
        fx, fy = c.gain * (a1 + a2), c.gain * (a1 - a2)
        out, self._memory = self._step(c, self.x, self.y, self.dx, self.dy, fx, fy, self._memory)
        self.x, self.y, dx, dy, sx, sy, self.friction_x, self.friction_y, self._limits = out
        self.dx, self.dy = dx, dy
        r = c.radius
        self.theta_1 = self.theta_1 + (sx + sy) / r
        self.theta_2 = self.theta_2 + (sx - sy) / r
        self.v1, self.v2 = a1, a2
        self.step_count += 1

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
