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
The baseline: a naive numpy implementation of the article's Eq. 45 (AB2).

What one writes first from the article: the state and the matrices of Eqs.
36-38 as numpy arrays, and per step ``ddq = M^-1 (C dq + b + B v)`` with 2x2
matrix products, the friction vector b of Eq. 39 from the four group directions
(kinetic against the rate, static against the trial acceleration at rest), the
per-axis stick test of Eqs. 52-53 and the AB2 update of Eqs. 40-45 (an Euler
step after a mode change).  It is the article solver's method, written the
straightforward way; the benchmarks use it as the cost baseline.
"""

from corexy_sim.model.dynamics import damping_matrix, input_matrix, mass_matrix
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np

#: Group directions x, y, u, w as rows.
D = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]])


class NaiveAB2:
    """
    One machine stepped with numpy arrays (Eq. 45).

    :param params: parameter set (travel limits and saturation are not modelled)
    """

    def __init__(self, params: CoreXYParams = None):
        p = params or CoreXYParams()
        self.T = p.time_step
        self.M = mass_matrix(p)
        self.Minv = np.linalg.inv(self.M)
        self.C = damping_matrix(p)
        self.B = input_matrix(p)
        self.cs = np.array(group_capacities(p))
        self.ck = np.array(group_capacities(p, kinetic=True))
        self.q = np.zeros(2)
        self.dq = np.zeros(2)
        self.prev = None   # (dq, ddq, mode) of the previous step

    def step(self, v1: float, v2: float) -> None:
        """Advance one step with motor voltages v1, v2 [V]."""
        v = np.array([v1, v2])
        dq = self.dq
        bv = self.B @ v
        rates = D @ dq
        moving = rates != 0.0
        b = -D.T @ (self.ck * np.sign(rates) * moving)
        base = self.C @ dq + bv
        resting = ~moving
        bs = np.zeros(2)
        if resting.any():
            trial = self.Minv @ (base + b)
            bs = -D.T @ (self.cs * np.sign(D @ trial) * resting)
        ddq = self.Minv @ (base + b + bs)
        hold = (dq == 0.0) & (np.abs(bv) <= np.abs(bs))
        ddq = np.where(hold, 0.0, ddq)
        mode = int(hold[0]) | 2 * int(hold[1])
        tau = self.T
        if self.prev is None or self.prev[2] != mode:
            dq_new = dq + tau * ddq
            step = tau * dq
        else:
            dq_prev, ddq_prev, _ = self.prev
            dq_new = dq + tau * (1.5 * ddq - 0.5 * ddq_prev)
            step = tau * (1.5 * dq - 0.5 * dq_prev)
        dq_new = np.where(hold, 0.0, dq_new)
        step = np.where(hold, 0.0, step)
        clamp = (dq != 0.0) & (dq_new * dq <= 0.0)
        dq_new = np.where(clamp, 0.0, dq_new)
        self.prev = None if clamp.any() else (dq, ddq, mode)
        self.q = self.q + step
        self.dq = dq_new
