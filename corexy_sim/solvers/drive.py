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
The many-steps loop around a solver's step: one device through a block of steps.

:func:`advance_device` is what :meth:`corexy_sim.device.CoreXYDevice.step` does,
step after step, for device ``i`` of a batch: saturate the commands, call the
solver's kernel, integrate the motor angles, refuse a non-finite state, and
optionally record chosen values after every step.  The compiled drivers
(:mod:`corexy_sim.solvers.compiled`) call it for every device in a parallel loop;
without numba :class:`corexy_sim.batch.BatchDevices` calls it interpreted.

The batch state, shared by both: ``state`` (:data:`STATE_ROWS`, N) float64 rows
x, y, dx, dy, theta_1, theta_2, v1, v2, friction_x, friction_y; ``flags`` (N,)
int64 (the STUCK_* and AT_* bits); ``saturated`` (N,) bool; ``hist`` (N, 5) the
solver's history.  ``rec`` (len(codes), steps, N) float64 receives, after step k,
value ``codes[j]`` of :data:`RECORD_CODES` in ``rec[j, k, i]``.
"""

from corexy_sim.solvers.common import kernel, row_coefficients

#: Rows of the batch state array.
STATE_ROWS = ('x', 'y', 'dx', 'dy', 'theta_1', 'theta_2', 'v1', 'v2', 'friction_x', 'friction_y')
#: What :func:`advance_device` can record after each step, by code (its index here):
#: the state rows, flags and saturated (as floats), motor currents i1, i2 [A], the
#: accelerations ax, ay [m/s^2] and the generalized input tau_x, tau_y [N m].
RECORD_CODES = STATE_ROWS + ('flags', 'saturated', 'i1', 'i2', 'ax', 'ay', 'tau_x', 'tau_y')


@kernel
def advance_device(step, row, volts, i: int, state, flags, saturated, hist, rec, codes) -> int:
    """
    Advance device ``i`` by every step of ``volts[:, i]`` with the solver kernel ``step``.

    :param step: a solver's ``step_kernel``
    :param row: the device's :func:`corexy_sim.solvers.common.coefficient_row`
    :param volts: commands [V], shape (steps, N, 2)
    :param i: the device's column
    :returns: -1 when every step was applied; otherwise the first step k whose state
        would not be finite: the device is left after step k - 1
    """
    c, m = row_coefficients(row)
    lim, g, tau, r = c.supply, c.gain, c.time_step, c.radius
    ke, res, kt = c.back_emf, c.resistance, c.torque_constant
    # float(), int(), bool(): plain Python values when interpreted (numpy scalars
    # would change the arithmetic's speed and bool rules), no-ops when compiled.
    x, y, dx, dy = float(state[0, i]), float(state[1, i]), float(state[2, i]), float(state[3, i])
    theta_1, theta_2 = float(state[4, i]), float(state[5, i])
    a1, a2 = float(state[6, i]), float(state[7, i])
    friction_x, friction_y = float(state[8, i]), float(state[9, i])
    fl, sat = int(flags[i]), bool(saturated[i])
    h = (float(hist[i, 0]), float(hist[i, 1]), float(hist[i, 2]), float(hist[i, 3]),
         float(hist[i, 4]))
    n_codes = codes.shape[0]
    bad = -1
    for k in range(volts.shape[0]):
        v1, v2 = float(volts[k, i, 0]), float(volts[k, i, 1])
        # As CoreXYDevice.step, expression for expression (the same bits).
        n1 = lim if v1 > lim else (-lim if v1 < -lim else v1)
        n2 = lim if v2 > lim else (-lim if v2 < -lim else v2)
        fx, fy = g * (n1 + n2), g * (n1 - n2)
        out, nh = step(c, m, x, y, dx, dy, fx, fy, h)
        nx, ny, ndx, ndy, sx, sy, nfx, nfy, nfl = out
        ax, ay = (ndx - dx) / tau, (ndy - dy) / tau
        n_theta_1 = theta_1 + (sx + sy) / r
        n_theta_2 = theta_2 + (sx - sy) / r
        i1 = (n1 - ke * (ndx + ndy) / r) / res
        i2 = (n2 - ke * (ndx - ndy) / r) / res
        total = (nx + ny + fx + fy + ax + ay + n_theta_1 + n_theta_2 + nfx + nfy
                 + kt * i1 + kt * i2 + (ndx + ndy) / r + (ndx - ndy) / r)
        if total - total != 0.0:
            bad = k
            break
        x, y, dx, dy, theta_1, theta_2 = nx, ny, ndx, ndy, n_theta_1, n_theta_2
        a1, a2, friction_x, friction_y, fl, h = n1, n2, nfx, nfy, nfl, nh
        sat = n1 != v1 or n2 != v2
        if n_codes:
            values = (x, y, dx, dy, theta_1, theta_2, a1, a2, friction_x, friction_y,
                      float(fl), 1.0 if sat else 0.0, i1, i2, ax, ay, fx, fy)
            for j in range(n_codes):
                rec[j, k, i] = values[codes[j]]
    state[0, i], state[1, i], state[2, i], state[3, i] = x, y, dx, dy
    state[4, i], state[5, i], state[6, i], state[7, i] = theta_1, theta_2, a1, a2
    state[8, i], state[9, i] = friction_x, friction_y
    flags[i], saturated[i] = fl, sat
    hist[i, 0], hist[i, 1], hist[i, 2], hist[i, 3], hist[i, 4] = h
    return bad


def run_interpreted(step, table, index, volts, state, flags, saturated, hist, rec, codes,
                    bad) -> None:
    """
    Advance every device, interpreted: the compiled drivers' loop without numba.

    Arguments as the drivers of :mod:`corexy_sim.solvers.compiled`: ``table`` the
    coefficient rows (D, ROW_SIZE), ``index`` device -> row (N,), ``bad`` (N,)
    receives each device's :func:`advance_device` result.
    """
    rows = table.tolist()       # Python floats, as CoreXYDevice steps on
    for i in range(index.shape[0]):
        bad[i] = advance_device(step, rows[index[i]], volts, i, state, flags, saturated, hist,
                                rec, codes)
