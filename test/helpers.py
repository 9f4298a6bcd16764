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
Shared helpers of the physics tests, derived from the article, not from the code.

:func:`article_capacities` recomputes the group capacities from Section 2.2's
normal forces; :func:`holding_extent_lp` finds the holding octagon's extent by
linear programming; :func:`run` drives a :class:`CoreXYDevice`;
:func:`assert_batch_equals_singles` is the one "a batch is its single devices" check;
:func:`signal_self` sends this process a signal and lets its handler run at once.
"""

import dataclasses
import math
import os
from typing import Callable, List, Sequence, Tuple

from corexy_sim.device import CoreXYDevice, DeviceState
from corexy_sim.model.params import CoreXYParams
import numpy as np
from scipy.optimize import linprog


def article_capacities(p: CoreXYParams, kinetic: bool = False) -> Tuple[float, ...]:
    """
    Return the group capacities (x, y, u, w) [N m] from the article's normal forces.

    Section 2.2: N = 2 P on the motor pulleys, sqrt(2) P on the other pulleys,
    m g on the horizontal rail and (M + m) g on the vertical rail.  Pulley torque
    mu N rho (rho the friction arm), rail torque mu N r (Eq. 39 multiplies by r).
    Group x: pulleys 1^1, 1^4, 2^1, 2^4 and the horizontal rail (Eqs. 2, 5, 7, 10);
    u: pulleys 1^0, 1^2, 1^3 (Eqs. 1, 3, 4); w: 2^0, 2^2, 2^3 (Eqs. 6, 8, 9); y: the
    vertical rail.
    """
    kind = 'kinetic' if kinetic else 'static'
    mu1 = getattr(p, f'mu_belt_1_{kind}')
    mu2 = getattr(p, f'mu_belt_2_{kind}')
    mux = getattr(p, f'mu_rail_x_{kind}')
    muy = getattr(p, f'mu_rail_y_{kind}')
    s2, rho, r, g = math.sqrt(2.0), p.friction_arm, p.pulley_radius, p.gravity
    p1, p2 = p.belt_tension_1, p.belt_tension_2
    cx = (2 * mu1 * s2 * p1 + 2 * mu2 * s2 * p2) * rho + mux * p.collar_mass * g * r
    cy = muy * (p.gantry_mass + p.collar_mass) * g * r
    cu = mu1 * (2.0 * p1 + 2 * s2 * p1) * rho
    cw = mu2 * (2.0 * p2 + 2 * s2 * p2) * rho
    return cx, cy, cu, cw


def holding_extent_lp(caps, direction) -> float:
    """
    Return the largest t with t * direction = sum_d lambda_d d, |lambda_d| <= c_d (an LP).

    Variables (t, lambda_x, lambda_y, lambda_u, lambda_w); maximize t.
    """
    dirs = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]]).T
    a_eq = np.hstack([-np.asarray(direction, dtype=float).reshape(2, 1), dirs])
    bounds = [(0, None)] + [(-c, c) for c in caps]
    res = linprog([-1.0, 0, 0, 0, 0], A_eq=a_eq, b_eq=[0.0, 0.0], bounds=bounds,
                  method='highs')
    assert res.success, res.message
    return float(res.x[0])


def gain(p: CoreXYParams) -> float:
    """Return Kt / R [N m / V] (Eq. 38)."""
    return p.torque_constant / p.motor_resistance


def voltages_for(p: CoreXYParams, fx: float, fy: float) -> Tuple[float, float]:
    """Return the voltages v with B v = (fx, fy), B^-1 = R / (2 Kt) [[1, 1], [1, -1]]."""
    k = 1.0 / (2.0 * gain(p))
    return k * (fx + fy), k * (fx - fy)


def run(p: CoreXYParams, signal: Callable[[float], Tuple[float, float]], duration: float,
        solver: str = 'exact', every: int = 1) -> dict:
    """
    Step a device from rest with v(k T) on each step; sample every ``every`` steps.

    :returns: dict of arrays ``t, x, y, dx, dy, theta_1, theta_2``
    """
    dev = CoreXYDevice(p, solver=solver)
    n = int(round(duration / p.time_step))
    rows = [(0.0, dev.x, dev.y, dev.dx, dev.dy, dev.theta_1, dev.theta_2)]
    for k in range(n):
        v1, v2 = signal(k * p.time_step)
        dev.step(v1, v2)
        if (k + 1) % every == 0:
            rows.append((dev.t, dev.x, dev.y, dev.dx, dev.dy, dev.theta_1, dev.theta_2))
    a = np.array(rows)
    return dict(zip(('t', 'x', 'y', 'dx', 'dy', 'theta_1', 'theta_2'), a.T))


def constant(v1: float, v2: float) -> Callable[[float], Tuple[float, float]]:
    """Return a constant voltage input."""
    return lambda t: (v1, v2)


#: State fields every BatchDevices has; the check fails if one of them is not compared.
BATCH_STATE_FIELDS = frozenset(('t', 'step_count', 'x', 'y', 'dx', 'dy', 'theta_1', 'theta_2',
                                'v1', 'v2', 'i1', 'i2', 'friction_x', 'friction_y',
                                'saturated'))


def assert_batch_equals_singles(batch, singles: Sequence[CoreXYDevice]) -> List[str]:
    """
    Assert that device i of a batch holds exactly the state of ``singles[i]``.

    Compared: every field of :class:`~corexy_sim.device.DeviceState` that the batch
    has (at least :data:`BATCH_STATE_FIELDS`, and any it gains later), and the
    flags (the stuck groups and the end stops), each as exact array equality.

    :param batch: a :class:`corexy_sim.batch.BatchDevices` of N devices
    :param singles: N :class:`CoreXYDevice` (the same object may repeat)
    :returns: the names compared
    """
    states = [device.snapshot() for device in singles]
    assert batch.n == len(states), (batch.n, len(states))
    compared = []
    for field in dataclasses.fields(DeviceState):
        if not hasattr(batch, field.name):
            continue
        got = np.broadcast_to(np.asarray(getattr(batch, field.name)), (len(states),))
        want = np.array([getattr(state, field.name) for state in states])
        np.testing.assert_array_equal(got, want, err_msg=field.name)
        compared.append(field.name)
    np.testing.assert_array_equal(batch.flags, np.array([d.flags for d in singles]),
                                  err_msg='flags')
    missing = BATCH_STATE_FIELDS - set(compared)
    assert not missing, f'the batch lacks {sorted(missing)}'
    return compared + ['flags']


def signal_self(signum: int) -> None:
    """
    Send this process ``signum`` and keep running Python until its handler has run.

    The Python handler runs at the next bytecode boundary, i.e. in here: an exception
    it raises comes out of this call (or is dropped, in a finalizer).
    """
    os.kill(os.getpid(), signum)
    for _ in range(10000):
        pass
