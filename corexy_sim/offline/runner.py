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
The offline run loop: step a device through an input signal, collect a trajectory.

The loop is lean: the input is sampled for every step at once, each step reads
a few floats off the device into a preallocated list, and the columns are built
with numpy at the end.  Optional observers (the bag writer) see the device after
every step.
"""

import math
import operator
from typing import Callable, Dict, Optional, Sequence

from corexy_sim.device import CoreXYDevice
from corexy_sim.ros.messages import DEAD_ZONE_FIELDS
from corexy_sim.solvers import STUCK_U, STUCK_W, STUCK_X, STUCK_Y
import numpy as np

#: The leading trajectory columns: time [s], position [m], velocity [m/s],
#: applied (saturated) voltages [V] and armature currents [A].
STATE_COLUMNS = ('t', 'x', 'y', 'vx', 'vy', 'v1', 'v2', 'i1', 'i2')
#: Every trajectory (and CSV) column: :data:`STATE_COLUMNS`, then the dead-zone
#: status of :data:`corexy_sim.ros.messages.DEAD_ZONE_FIELDS` (without the v1, v2
#: that already lead).  Booleans are 1 / 0.
COLUMNS = STATE_COLUMNS + tuple(f for f in DEAD_ZONE_FIELDS if f not in STATE_COLUMNS)
#: Columns holding booleans (written as 0 / 1).
BOOL_COLUMNS = ('stuck_x', 'stuck_y', 'stuck_u', 'stuck_w', 'saturated')

#: Fields read off the device every step (flags decode into the stuck_* columns).
_PER_STEP = ('t', 'x', 'y', 'dx', 'dy', 'v1', 'v2', 'i1', 'i2', 'flags', 'tau_x', 'tau_y',
             'friction_x', 'friction_y', 'saturated')
#: Constant within a run (they change only with the parameters).
_PER_RUN = ('torque_bound_x', 'torque_bound_y', 'voltage_bound_sum', 'voltage_bound_diff')
_FLAG_BITS = {'stuck_x': STUCK_X, 'stuck_y': STUCK_Y, 'stuck_u': STUCK_U, 'stuck_w': STUCK_W}
_RENAME = {'dx': 'vx', 'dy': 'vy'}

Signal = Callable[[float], Sequence[float]]
Progress = Callable[[int, int], None]
Observer = Callable[[CoreXYDevice], None]


class Trajectory:
    """
    A run's rows, one per step, as named columns.

    ``traj['x']`` is a numpy array of shape (n,); ``traj.data`` the array of
    shape (n, len(columns)) in :data:`COLUMNS` order.  Row k is the state after
    step k + 1, at t = (k + 1) T, with the voltages applied during that step.
    """

    def __init__(self, columns: Dict[str, np.ndarray]):
        self.columns = tuple(COLUMNS)
        self._cols = {name: np.asarray(columns[name]) for name in COLUMNS}

    def __getitem__(self, name: str) -> np.ndarray:
        """Return column ``name``, shape (n,)."""
        return self._cols[name]

    def __len__(self) -> int:
        """Return the number of rows (steps)."""
        return len(self._cols['t'])

    @property
    def data(self) -> np.ndarray:
        """All columns as floats, shape (n, len(COLUMNS))."""
        return np.column_stack([self._cols[c].astype(float) for c in COLUMNS])

    def write_csv(self, path: str, digits: int = 12) -> None:
        """
        Write the rows as CSV with a header line of :data:`COLUMNS`.

        :param path: the file to write
        :param digits: significant digits of the float columns
        """
        n = len(self)
        fmt = f'%.{digits}g'
        cells = []
        for name in COLUMNS:
            col = self._cols[name]
            if name in BOOL_COLUMNS:
                strings = np.where(col, '1', '0').tolist()
            elif n and np.all(col == col[0]):
                strings = [fmt % col[0]] * n
            else:
                strings = [fmt % v for v in col.tolist()]
            cells.append(strings)
        with open(path, 'w', newline='') as f:
            f.write(','.join(COLUMNS))
            f.write('\n')
            if n:
                f.write('\n'.join(map(','.join, zip(*cells))))
                f.write('\n')


def step_count(duration: float, time_step: float) -> int:
    """
    Return the number of steps that cover ``duration`` [s] with steps of ``time_step`` [s].

    A duration that is a whole number of steps up to rounding gives exactly that number.
    """
    return max(0, int(math.ceil(duration / time_step - 1e-9)))


def run(device: CoreXYDevice, signal, duration: float,
        progress: Optional[Progress] = None,
        observers: Sequence[Observer] = (), chunk: int = 5000) -> Trajectory:
    """
    Step ``device`` through ``signal`` for ``duration`` seconds.

    Step k (k = 0, 1, ...) applies the voltages ``signal`` gives at the start
    of the step, t = t0 + k T (zero-order hold).

    :param device: the machine, in its initial state (it is stepped in place)
    :param signal: ``signal.sample(times)`` -> shape (n, 2) [V], or a callable
        ``t -> (v1, v2)`` [V]
    :param duration: simulated time [s]
    :param progress: called as ``progress(steps_done, steps_total)`` every
        ``chunk`` steps
    :param observers: each called with the device after every step
    :param chunk: steps between progress calls
    :returns: one row per step
    """
    tau = device.params.time_step
    n = step_count(duration, tau)
    times = device.t + tau * np.arange(n)
    if hasattr(signal, 'sample'):
        volts = np.asarray(signal.sample(times), dtype=float).reshape(n, 2).tolist()
    else:
        volts = [tuple(signal(t)) for t in times.tolist()]
    rows = [None] * n
    dev = device
    step = dev.step
    # One C call reads the whole row in _PER_STEP order.
    read_row = operator.attrgetter(*_PER_STEP)
    observers = tuple(observers)
    done = 0
    while done < n:
        end = min(n, done + chunk)
        for k in range(done, end):
            v1, v2 = volts[k]
            step(v1, v2)
            for obs in observers:
                obs(dev)
            rows[k] = read_row(dev)
        done = end
        if progress is not None:
            progress(done, n)
    return _columns(rows, dev)


def _columns(rows, dev) -> Trajectory:
    n = len(rows)
    if n:
        table = np.array(rows, dtype=float)
    else:
        table = np.zeros((0, len(_PER_STEP)))
    cols = {}
    for j, name in enumerate(_PER_STEP):
        cols[_RENAME.get(name, name)] = table[:, j]
    flags = cols.pop('flags').astype(np.int64)
    for name, bit in _FLAG_BITS.items():
        cols[name] = (flags & bit) != 0
    cols['saturated'] = cols['saturated'] != 0.0
    for name in _PER_RUN:
        cols[name] = np.full(n, float(getattr(dev, name)))
    return Trajectory(cols)
