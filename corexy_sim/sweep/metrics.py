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
Per-run metrics of a sweep, accumulated step by step where the runs are stepped.

No trajectory is kept: each metric is a running sum, extremum or first time
over arrays of shape (N,), updated after every step of a
:class:`~corexy_sim.batch.BatchDevices`.  Step k (k = 0 .. steps - 1) ends at
t = (k + 1) T.  Only the metrics asked for are computed.
"""

from typing import Dict, Optional, Sequence

from corexy_sim.solvers import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, STUCK_U, STUCK_W,
                                STUCK_X, STUCK_Y)
import numpy as np

#: Every metric: name -> (unit, meaning).  ``final_x`` / ``final_y`` are the collar
#: position at the end.
METRICS = {
    'final_x': ('m', 'collar x at the end'),
    'final_y': ('m', 'collar y at the end'),
    'final_vx': ('m/s', 'collar x velocity at the end'),
    'final_vy': ('m/s', 'collar y velocity at the end'),
    'path_length': ('m', 'sum over the steps of the distance moved in each step'),
    'breakaway_time': ('s', 'end of the first step at which the collar is off its initial '
                            'position (time to first motion); NaN if it never moves'),
    'stuck_fraction_x': ('1', 'fraction of the steps ending with the x group stuck '
                              '(rate dx exactly 0)'),
    'stuck_fraction_y': ('1', 'likewise for the y group (dy = 0)'),
    'stuck_fraction_u': ('1', 'likewise for the u group, motor 1 (dx + dy = 0)'),
    'stuck_fraction_w': ('1', 'likewise for the w group, motor 2 (dx - dy = 0)'),
    'max_error': ('m', 'largest distance to the reference path at the step ends'),
    'rms_error': ('m', 'root mean square distance to the reference path over the step ends'),
    'friction_energy': ('J', 'energy taken by friction and end stops: sum over the steps of '
                             "-(friction_x dx_step + friction_y dy_step) / r (each step's "
                             'mean friction times its displacement)'),
    'limits_hit': ('bool', 'whether a travel limit was reached at any step end'),
}
#: Metrics of a spec without ``metrics`` (the reference-path ones need a reference run).
DEFAULT_METRICS = ('final_x', 'final_y', 'path_length', 'breakaway_time', 'stuck_fraction_x',
                   'stuck_fraction_y', 'stuck_fraction_u', 'stuck_fraction_w',
                   'friction_energy', 'limits_hit')
#: Metrics that compare against the reference path.
REFERENCE_METRICS = ('max_error', 'rms_error')
_STUCK = {'stuck_fraction_x': STUCK_X, 'stuck_fraction_y': STUCK_Y,
          'stuck_fraction_u': STUCK_U, 'stuck_fraction_w': STUCK_W}
_LIMITS = AT_X_MIN | AT_X_MAX | AT_Y_MIN | AT_Y_MAX


class Accumulator:
    """
    Running metrics of N runs stepped together.

    :param metrics: names of :data:`METRICS`
    :param x0: initial x of each run [m], shape (N,)
    :param y0: initial y [m], shape (N,)
    :param radius: pulley radius of each run [m], shape (N,)
    :param time_step: T [s]
    :param reference: reference path at the step ends [m], shape (steps, 2), for
        :data:`REFERENCE_METRICS`
    """

    def __init__(self, metrics: Sequence[str], x0: np.ndarray, y0: np.ndarray,
                 radius: np.ndarray, time_step: float,
                 reference: Optional[np.ndarray] = None):
        self.metrics = tuple(metrics)
        want = set(metrics)
        n = len(x0)
        self.x0, self.y0 = np.array(x0, dtype=float), np.array(y0, dtype=float)
        self.radius = np.asarray(radius, dtype=float)
        self.time_step = time_step
        self.reference = reference
        self.steps = 0
        self._path = np.zeros(n) if 'path_length' in want else None
        self._energy = np.zeros(n) if 'friction_energy' in want else None
        self._first = np.full(n, -1, dtype=np.int64) if 'breakaway_time' in want else None
        self._stuck = {m: np.zeros(n, dtype=np.int64) for m in _STUCK if m in want}
        self._limits = np.zeros(n, dtype=bool) if 'limits_hit' in want else None
        self._err = want & set(REFERENCE_METRICS)
        if self._err:
            self._max2 = np.zeros(n)
            self._sum2 = np.zeros(n)
        self._x, self._y = self.x0, self.y0
        self._dx = self._dy = np.zeros(n)

    def needs(self) -> tuple:
        """Return the per-step attributes :meth:`update_block` reads (BatchDevices.RECORDABLE)."""
        names = []
        if (self._path is not None or self._energy is not None or self._first is not None
                or self._err):
            names += ['x', 'y']
        if self._energy is not None:
            names += ['friction_x', 'friction_y']
        if self._stuck or self._limits is not None:
            names.append('flags')
        return tuple(names)

    def update_block(self, rec, batch) -> None:
        """
        Take the states after the next steps, recorded by :meth:`BatchDevices.run`.

        Sums run step by step in time order (``np.add.accumulate``), so the result
        does not depend on how the steps are cut into blocks.

        :param rec: {name: array of shape (steps, N)} for the names of :meth:`needs`
        :param batch: the batch after those steps (its final velocity is read)
        """
        k0 = self.steps
        if 'x' not in rec:
            # Only the final state and flag counts are asked for: nothing per step.
            steps = len(rec['flags']) if 'flags' in rec else rec['steps']
            self._count_flags(rec)
            self._x, self._y = np.array(batch.x), np.array(batch.y)
            self._dx, self._dy = np.array(batch.dx), np.array(batch.dy)
            self.steps = k0 + steps
            return
        x, y = rec['x'], rec['y']
        steps = len(x)
        if not steps:
            return
        prev_x = np.concatenate([self._x[None], x[:-1]])
        prev_y = np.concatenate([self._y[None], y[:-1]])
        sx, sy = x - prev_x, y - prev_y
        if self._path is not None:
            self._path = _running_sum(self._path, np.hypot(sx, sy))
        if self._energy is not None:
            radius = self.radius[None]
            self._energy = _running_sum(self._energy, (rec['friction_x'] * sx + rec[
                'friction_y'] * sy) / radius, negate=True)
        if self._first is not None:
            moved = (x != self.x0[None]) | (y != self.y0[None])
            fresh = (self._first < 0) & moved.any(axis=0)
            self._first[fresh] = k0 + 1 + np.argmax(moved[:, fresh], axis=0)
        self._count_flags(rec)
        if self._err:
            ref = self.reference[k0:k0 + steps]
            d2 = (x - ref[:, :1]) ** 2 + (y - ref[:, 1:]) ** 2
            np.maximum(self._max2, d2.max(axis=0), out=self._max2)
            self._sum2 = _running_sum(self._sum2, d2)
        self._x, self._y = np.array(x[-1]), np.array(y[-1])
        self._dx, self._dy = np.array(batch.dx), np.array(batch.dy)
        self.steps = k0 + steps

    def _count_flags(self, rec) -> None:
        if self._stuck or self._limits is not None:
            flags = rec['flags']
            for m, bit in _STUCK.items():
                if m in self._stuck:
                    self._stuck[m] += ((flags & bit) != 0).sum(axis=0)
            if self._limits is not None:
                self._limits |= ((flags & _LIMITS) != 0).any(axis=0)

    def result(self) -> Dict[str, np.ndarray]:
        """Return {metric: values, shape (N,)} (float64; ``limits_hit`` bool)."""
        out = {}
        steps = max(self.steps, 1)
        for m in self.metrics:
            if m == 'final_x':
                out[m] = np.array(self._x, dtype=float)
            elif m == 'final_y':
                out[m] = np.array(self._y, dtype=float)
            elif m == 'final_vx':
                out[m] = np.array(self._dx, dtype=float)
            elif m == 'final_vy':
                out[m] = np.array(self._dy, dtype=float)
            elif m == 'path_length':
                out[m] = self._path
            elif m == 'friction_energy':
                out[m] = self._energy
            elif m == 'breakaway_time':
                out[m] = np.where(self._first > 0, self._first * self.time_step, np.nan)
            elif m in _STUCK:
                out[m] = self._stuck[m] / steps
            elif m == 'limits_hit':
                out[m] = self._limits
            elif m == 'max_error':
                out[m] = np.sqrt(self._max2)
            elif m == 'rms_error':
                out[m] = np.sqrt(self._sum2 / steps)
        return out


def _running_sum(total: np.ndarray, terms: np.ndarray, negate: bool = False) -> np.ndarray:
    # total + terms[0] + terms[1] + ... in that order (or minus each), per column:
    # the sum a step-by-step loop gives, whatever the block length.
    stacked = np.concatenate([total[None], -terms if negate else terms])
    return np.add.accumulate(stacked, axis=0)[-1]
