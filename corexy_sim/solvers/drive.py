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
value ``codes[j]`` of :data:`RECORD_CODES` in ``rec[j, k, i]``; ``brec``
(len(bcodes), steps, N) bool likewise the flag ``bcodes[j]`` of :data:`BOOL_CODES`.
Recording in the loop, every value of a :class:`corexy_sim.device.Trajectory` in
one pass, is what makes ``CoreXYDevice.run`` cheap: numpy passes over the
finished columns would cost a third of the stepping again.
"""

from corexy_sim.solvers.common import kernel, row_coefficients

#: Rows of the batch state array.
STATE_ROWS = ('x', 'y', 'dx', 'dy', 'theta_1', 'theta_2', 'v1', 'v2', 'friction_x', 'friction_y')
#: What :func:`advance_device` can record after each step, by code (its index here):
#: the state rows, motor currents i1, i2 [A], the accelerations ax, ay [m/s^2], the
#: generalized input tau_x, tau_y [N m], the motor rates omega_1, omega_2 [rad/s],
#: the motor torques Kt i [N m] and the belt forces tau / r [N] (the expressions of
#: CoreXYDevice's properties): the first :data:`TRAJECTORY_FLOATS`, every float a
#: :class:`corexy_sim.device.Trajectory` gets from the kernel; then flags and
#: saturated (as floats).
RECORD_CODES = STATE_ROWS + ('i1', 'i2', 'ax', 'ay', 'tau_x', 'tau_y', 'omega_1', 'omega_2',
                             'motor_torque_1', 'motor_torque_2', 'force_x', 'force_y',
                             'flags', 'saturated')
TRAJECTORY_FLOATS = 22
#: What :func:`advance_device` can record after each step as bools, by code: code 0
#: is ``saturated``, code j > 0 the flag bit 2^(j - 1) (STUCK_X = 1 ... AT_Y_MAX = 128).
BOOL_CODES = ('saturated', 'stuck_x', 'stuck_y', 'stuck_u', 'stuck_w', 'at_x_min', 'at_x_max',
              'at_y_min', 'at_y_max')


@kernel
def _records_trajectory(codes, bcodes) -> bool:
    # Whether the codes ask for what a Trajectory holds: the first TRAJECTORY_FLOATS
    # float codes and every flag, in order (stored by constant index, the fast path).
    if codes.shape[0] != TRAJECTORY_FLOATS or bcodes.shape[0] != len(BOOL_CODES):
        return False
    for j in range(codes.shape[0]):
        if codes[j] != j:
            return False
    for j in range(bcodes.shape[0]):
        if bcodes[j] != j:
            return False
    return True


@kernel
def advance_device(step, row, volts, i: int, state, flags, saturated, hist, rec, codes, brec,
                   bcodes) -> int:
    """
    Advance device ``i`` by every step of ``volts[:, i]`` with the solver kernel ``step``.

    :param step: a solver's ``step_kernel``
    :param row: the device's :func:`corexy_sim.solvers.common.coefficient_row`
    :param volts: commands [V], shape (steps, N, 2)
    :param i: the device's column
    :param rec: float64 (len(codes), steps, N): what to record (``codes``, int64, of
        :data:`RECORD_CODES`)
    :param brec: bool (len(bcodes), steps, N): the flags to record (``bcodes``, int64,
        of :data:`BOOL_CODES`)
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
    n_codes, n_bcodes = codes.shape[0], bcodes.shape[0]
    everything = _records_trajectory(codes, bcodes)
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
        if everything:
            # What a Trajectory holds, by constant index (a look-up per store costs
            # more than the store).
            rec[0, k, i], rec[1, k, i], rec[2, k, i], rec[3, k, i] = x, y, dx, dy
            rec[4, k, i], rec[5, k, i], rec[6, k, i], rec[7, k, i] = theta_1, theta_2, a1, a2
            rec[8, k, i], rec[9, k, i], rec[10, k, i], rec[11, k, i] = nfx, nfy, i1, i2
            rec[12, k, i], rec[13, k, i], rec[14, k, i], rec[15, k, i] = ax, ay, fx, fy
            rec[16, k, i], rec[17, k, i] = (dx + dy) / r, (dx - dy) / r
            rec[18, k, i], rec[19, k, i] = kt * i1, kt * i2
            rec[20, k, i], rec[21, k, i] = fx / r, fy / r
            brec[0, k, i], brec[1, k, i], brec[2, k, i] = sat, (fl & 1) != 0, (fl & 2) != 0
            brec[3, k, i], brec[4, k, i] = (fl & 4) != 0, (fl & 8) != 0
            brec[5, k, i], brec[6, k, i] = (fl & 16) != 0, (fl & 32) != 0
            brec[7, k, i], brec[8, k, i] = (fl & 64) != 0, (fl & 128) != 0
        elif n_codes or n_bcodes:
            values = (x, y, dx, dy, theta_1, theta_2, a1, a2, friction_x, friction_y,
                      i1, i2, ax, ay, fx, fy, (dx + dy) / r, (dx - dy) / r, kt * i1, kt * i2,
                      fx / r, fy / r, float(fl), 1.0 if sat else 0.0)
            for j in range(n_codes):
                rec[j, k, i] = values[codes[j]]
            word = fl * 2 + (1 if sat else 0)
            for j in range(n_bcodes):
                brec[j, k, i] = (word >> bcodes[j]) & 1 != 0
    state[0, i], state[1, i], state[2, i], state[3, i] = x, y, dx, dy
    state[4, i], state[5, i], state[6, i], state[7, i] = theta_1, theta_2, a1, a2
    state[8, i], state[9, i] = friction_x, friction_y
    flags[i], saturated[i] = fl, sat
    hist[i, 0], hist[i, 1], hist[i, 2], hist[i, 3], hist[i, 4] = h
    return bad


def run_interpreted(step, table, index, volts, state, flags, saturated, hist, rec, codes,
                    brec, bcodes, bad) -> None:
    """
    Advance every device, interpreted: the compiled drivers' loop without numba.

    Arguments as the drivers of :mod:`corexy_sim.solvers.compiled`: ``table`` the
    coefficient rows (D, ROW_SIZE), ``index`` device -> row (N,), ``bad`` (N,)
    receives each device's :func:`advance_device` result.
    """
    rows = table.tolist()       # Python floats, as CoreXYDevice steps on
    for i in range(index.shape[0]):
        bad[i] = advance_device(step, rows[index[i]], volts, i, state, flags, saturated, hist,
                                rec, codes, brec, bcodes)
