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

from corexy_sim.device import InputError
from corexy_sim.dynamics import coefficients
from corexy_sim.params import CoreXYParams
from corexy_sim.solvers import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, SOLVERS, STUCK_U,
                                STUCK_W, STUCK_X, STUCK_Y)
from corexy_sim.solvers.exact import SECTORS
import numpy as np

_SECTORS = np.array(SECTORS, dtype=np.float64)          # (8, 4)
# Lines d . z = 0 as (e_x, e_y) along them, in the scalar solver's order.
_LINES = np.array([(0.0, 1.0), (1.0, 0.0), (1.0, -1.0), (1.0, 1.0)])


def _coefficient_arrays(params: Sequence[CoreXYParams]) -> dict:
    coefs = [coefficients(p) for p in params]
    out = {name: np.array([getattr(c, name) for c in coefs], dtype=np.float64)
           for name in ('time_step', 'radius', 'resistance', 'back_emf', 'mass_x', 'mass_y',
                        'damping', 'gain', 'supply', 'x_min', 'x_max', 'y_min', 'y_max')}
    #: False when no device has a finite travel limit: the steps skip the end stops.
    out['finite_limits'] = bool(np.isfinite(np.concatenate(
        [out['x_min'], out['x_max'], out['y_min'], out['y_max']])).any())
    # Capacities per group (x, y, u, w), each its own contiguous (N,) array: numpy
    # runs faster on those than on columns of an (N, 4) array.
    out['static'] = tuple(np.array([c.static[i] for c in coefs], dtype=np.float64)
                          for i in range(4))
    out['torque_bounds'] = tuple(np.array([c.torque_bounds[i] for c in coefs],
                                          dtype=np.float64) for i in range(2))
    out['kinetic'] = tuple(np.array([c.kinetic[i] for c in coefs], dtype=np.float64)
                           for i in range(4))
    return out


def _soft(value: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    return np.where(value > threshold, value - threshold,
                    np.where(value < -threshold, value + threshold, 0.0))


def _objective(mx, my, tau, vx, vy, cx, cy, cu, cw, zx, zy):
    ex, ey = zx - vx, zy - vy
    return (0.5 * (mx * ex * ex + my * ey * ey)
            + tau * (cx * np.abs(zx) + cy * np.abs(zy) + cu * np.abs(zx + zy)
                     + cw * np.abs(zx - zy)))


def solve_velocity(mx, my, tau, vx, vy, cx, cy, cu, cw):
    """
    Vectorized :func:`corexy_sim.solvers.exact.solve_velocity`; every argument shape (N,).

    Like the scalar solver it first tries, for every device, the sector its
    free velocity lies in; only the devices that does not settle go on to the
    origin, then the lines, then the full enumeration, each on the shrinking
    subset.  Each value is computed by the same expression as there, so the
    result is the same to the last bit.

    :returns: (zx, zy) [m/s], each shape (N,)
    """
    tx, ty = tau / mx, tau / my
    sx = np.where(vx >= 0.0, 1.0, -1.0)
    sy = np.where(vy >= 0.0, 1.0, -1.0)
    su = np.where(vx + vy >= 0.0, 1.0, -1.0)
    sw = np.where(vx - vy >= 0.0, 1.0, -1.0)
    zx = vx - tx * (sx * cx + su * cu + sw * cw)
    zy = vy - ty * (sy * cy + su * cu - sw * cw)
    first = ((sx * zx >= 0.0) & (sy * zy >= 0.0) & (su * (zx + zy) >= 0.0)
             & (sw * (zx - zy) >= 0.0) & ((zx != 0.0) | (zy != 0.0)))
    if first.all():
        return zx, zy
    # The rest, on their own (smaller) arrays: the origin, the lines, then everything.
    rest = np.flatnonzero(~first)
    args = tuple(a[rest] for a in (mx, my, tau, vx, vy, cx, cy, cu, cw))
    zx[rest], zy[rest] = _solve_unsettled(*args)
    return zx, zy


def _solve_unsettled(mx, my, tau, vx, vy, cx, cy, cu, cw):
    # The scalar solver after its first sector: the origin, the lines, everything.
    px, py = mx * vx / tau, my * vy / tau
    origin = ((np.abs(py) <= cy + cu + cw) & (np.abs(px) <= cx + cu + cw)
              & (np.abs(py - px) <= cx + cy + 2.0 * cw) & (np.abs(px + py) <= cx + cy + 2.0 * cu))
    zx = np.zeros_like(vx)
    zy = np.zeros_like(vx)
    if origin.all():
        return zx, zy
    rest = np.flatnonzero(~origin)
    args = tuple(a[rest] for a in (mx, my, tau, vx, vy, cx, cy, cu, cw))
    lzx, lzy, on_line = _solve_on_lines(*args)
    zx[rest], zy[rest] = lzx, lzy
    if not on_line.all():
        left = rest[~on_line]
        zx[left], zy[left] = _solve_all_candidates(*(a[~on_line] for a in args))
    return zx, zy


# The scalar solver's line tests, in its order (w, u, x, y): the direction e along
# the line and the group direction d = (a, b) across it.
_TEST_E = np.array([(1.0, 1.0), (1.0, -1.0), (0.0, 1.0), (1.0, 0.0)])
_TEST_D = np.array([(1.0, -1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)])


def _solve_on_lines(mx, my, tau, vx, vy, cx, cy, cu, cw):
    # A group stuck while the collar slides along its line: the first line whose
    # soft threshold passes the subgradient test, as the scalar solver does it.
    thresholds = np.stack([cx + cy + 2.0 * cu, cx + cy + 2.0 * cw, cy + cu + cw,
                           cx + cu + cw], axis=1)                       # (N, 4)
    ex, ey = _TEST_E[:, 0][None, :], _TEST_E[:, 1][None, :]
    s = (_soft(mx[:, None] * ex * vx[:, None] + my[:, None] * ey * vy[:, None],
               tau[:, None] * thresholds) / (mx[:, None] * ex * ex + my[:, None] * ey * ey))
    lzx, lzy = s * ex, s * ey
    a, b = _TEST_D[:, 0][None, :], _TEST_D[:, 1][None, :]
    cxy, cuw = tau * (cx - cy), tau * (cu - cw)
    cross = np.stack([cxy, cxy, cuw, cuw], axis=1)
    cap = np.stack([2.0 * tau * cw, 2.0 * tau * cu, tau * cx, tau * cy], axis=1)
    g = (mx[:, None] * (lzx - vx[:, None]) * a + my[:, None] * (lzy - vy[:, None]) * b
         + np.where(s > 0.0, cross, -cross))
    ok = (s != 0.0) & (np.abs(g) <= cap)
    first = np.argmax(ok, axis=1)
    rows = np.arange(vx.shape[0])
    on_line = ok[rows, first]
    return (np.where(on_line, lzx[rows, first], 0.0), np.where(on_line, lzy[rows, first], 0.0),
            on_line)


def _solve_all_candidates(mx, my, tau, vx, vy, cx, cy, cu, cw):
    # Every candidate of every device at once: (N, 8) sectors and (N, 4) lines.
    tx, ty = tau / mx, tau / my
    sx, sy, su, sw = (_SECTORS[:, i][None, :] for i in range(4))        # (1, 8)
    czx = vx[:, None] - tx[:, None] * (sx * cx[:, None] + su * cu[:, None] + sw * cw[:, None])
    czy = vy[:, None] - ty[:, None] * (sy * cy[:, None] + su * cu[:, None] - sw * cw[:, None])
    consistent = ((sx * czx >= 0.0) & (sy * czy >= 0.0) & (su * (czx + czy) >= 0.0)
                  & (sw * (czx - czy) >= 0.0))                           # (N, 8)
    rows = np.arange(vx.shape[0])
    thresholds = np.stack([cy + cu + cw, cx + cu + cw, cx + cy + 2.0 * cw,
                           cx + cy + 2.0 * cu], axis=1)                  # (N, 4)
    ex, ey = _LINES[:, 0][None, :], _LINES[:, 1][None, :]
    s = (_soft(mx[:, None] * ex * vx[:, None] + my[:, None] * ey * vy[:, None],
               tau[:, None] * thresholds) / (mx[:, None] * ex * ex + my[:, None] * ey * ey))
    lzx, lzy = s * ex, s * ey
    cand_x = np.concatenate([lzx, czx], axis=1)                          # (N, 12)
    cand_y = np.concatenate([lzy, czy], axis=1)
    f = _objective(*(a[:, None] for a in (mx, my, tau, vx, vy, cx, cy, cu, cw)), cand_x, cand_y)
    valid = np.concatenate([s != 0.0, consistent], axis=1)
    f = np.where(valid, f, np.inf)
    best = np.argmin(f, axis=1)
    any_valid = valid[rows, best]
    return (np.where(any_valid, cand_x[rows, best], 0.0),
            np.where(any_valid, cand_y[rows, best], 0.0))


def _group_flags(dx, dy):
    return ((dx == 0.0) * STUCK_X | (dy == 0.0) * STUCK_Y
            | (dx + dy == 0.0) * STUCK_U | (dx - dy == 0.0) * STUCK_W)


def _travel_limits(c, x, y, dx, dy, sx, sy):
    nx, ny = x + sx, y + sy
    lo_x, hi_x = nx <= c['x_min'], nx >= c['x_max']
    hi_x &= ~lo_x
    lo_y, hi_y = ny <= c['y_min'], ny >= c['y_max']
    hi_y &= ~lo_y
    sx = np.where(lo_x, c['x_min'] - x, np.where(hi_x, c['x_max'] - x, sx))
    sy = np.where(lo_y, c['y_min'] - y, np.where(hi_y, c['y_max'] - y, sy))
    dx = np.where((lo_x & (dx < 0.0)) | (hi_x & (dx > 0.0)), 0.0, dx)
    dy = np.where((lo_y & (dy < 0.0)) | (hi_y & (dy > 0.0)), 0.0, dy)
    nx = np.where(lo_x, c['x_min'], np.where(hi_x, c['x_max'], nx))
    ny = np.where(lo_y, c['y_min'], np.where(hi_y, c['y_max'], ny))
    flags = lo_x * AT_X_MIN | hi_x * AT_X_MAX | lo_y * AT_Y_MIN | hi_y * AT_Y_MAX
    return nx, ny, dx, dy, sx, sy, flags


def exact_step(c: dict, x, y, dx, dy, fx, fy):
    """
    Vectorized :func:`corexy_sim.solvers.exact.step`; states and inputs shape (N,).

    :returns: (x, y, dx, dy, step_x, step_y, friction_x, friction_y, limits), each (N,)
        except ``limits``, the AT_* bits (shape (N,), or 0 without finite limits); the
        STUCK_* bits follow from the new velocities (:attr:`BatchDevices.flags`)
    """
    tau, mx, my = c['time_step'], c['mass_x'], c['mass_y']
    vx = dx + tau * (c['damping'] * dx + fx) / mx
    vy = dy + tau * (c['damping'] * dy + fy) / my
    cs, ck = c['static'], c['kinetic']
    cx = np.where(dx == 0.0, cs[0], ck[0])
    cy = np.where(dy == 0.0, cs[1], ck[1])
    cu = np.where(dx + dy == 0.0, cs[2], ck[2])
    cw = np.where(dx - dy == 0.0, cs[3], ck[3])
    zx, zy = solve_velocity(mx, my, tau, vx, vy, cx, cy, cu, cw)
    if not c['finite_limits']:
        # No end stops anywhere: nothing blocks, nothing is clamped (the same
        # values _travel_limits returns with infinite limits).
        sx, sy = tau * zx, tau * zy
        return (x + sx, y + sy, zx, zy, sx, sy, mx * (zx - vx) / tau, my * (zy - vy) / tau, 0)
    block_x = (((x <= c['x_min']) & (vx < 0.0) & (zx < 0.0))
               | ((x >= c['x_max']) & (vx > 0.0) & (zx > 0.0)))
    block_y = (((y <= c['y_min']) & (vy < 0.0) & (zy < 0.0))
               | ((y >= c['y_max']) & (vy > 0.0) & (zy > 0.0)))
    only_x = block_x & ~block_y
    only_y = block_y & ~block_x
    zy_x = _soft(my * vy, tau * (cy + cu + cw)) / my
    zx_y = _soft(mx * vx, tau * (cx + cu + cw)) / mx
    zx, zy = (np.where(block_x, 0.0, np.where(only_y, zx_y, zx)),
              np.where(block_y, 0.0, np.where(only_x, zy_x, zy)))
    nx, ny, zx, zy, sx, sy, limits = _travel_limits(c, x, y, zx, zy, tau * zx, tau * zy)
    friction_x = mx * (zx - vx) / tau
    friction_y = my * (zy - vy) / tau
    return nx, ny, zx, zy, sx, sy, friction_x, friction_y, limits


_GROUP_DIRS = ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0))


def article_step(c: dict, x, y, dx, dy, fx, fy, history: dict):
    """
    Vectorized :func:`corexy_sim.solvers.article.step`; states and inputs shape (N,).

    :param history: arrays ``dx, dy, ax, ay, mode`` (N,) and ``valid`` (N,) bool,
        updated in place
    :returns: (x, y, dx, dy, step_x, step_y, b_x, b_y, limits), as :func:`exact_step`
    """
    tau, mx, my = c['time_step'], c['mass_x'], c['mass_y']
    cs, ck = c['static'], c['kinetic']
    rates = (dx, dy, dx + dy, dx - dy)
    base_x = c['damping'] * dx + fx
    base_y = c['damping'] * dy + fy
    bx = np.zeros_like(dx)
    by = np.zeros_like(dx)
    for i, (a, b) in enumerate(_GROUP_DIRS):
        resting = rates[i] == 0.0
        rate = np.where(resting, a * base_x / mx + b * base_y / my, rates[i])
        s = np.where(resting, cs[i], ck[i]) * np.sign(rate)
        bx = bx - s * a
        by = by - s * b
    bound_x, bound_y = c['torque_bounds']
    hold_x = (dx == 0.0) & (np.abs(fx) <= bound_x)
    hold_y = (dy == 0.0) & (np.abs(fy) <= bound_y)
    bx = np.where(hold_x, -base_x, np.where(dx == 0.0, -bound_x * np.sign(fx), bx))
    by = np.where(hold_y, -base_y, np.where(dy == 0.0, -bound_y * np.sign(fy), by))
    ax = np.where(hold_x, 0.0, (base_x + bx) / mx)
    ay = np.where(hold_y, 0.0, (base_y + by) / my)
    mode = hold_x * 1 | hold_y * 2
    ab2 = history['valid'] & (history['mode'] == mode)
    sx = np.where(ab2, 1.5 * tau * dx - 0.5 * tau * history['dx'], tau * dx)
    sy = np.where(ab2, 1.5 * tau * dy - 0.5 * tau * history['dy'], tau * dy)
    ndx = np.where(ab2, dx + 1.5 * tau * ax - 0.5 * tau * history['ax'], dx + tau * ax)
    ndy = np.where(ab2, dy + 1.5 * tau * ay - 0.5 * tau * history['ay'], dy + tau * ay)
    sx = np.where(hold_x, 0.0, sx)
    ndx = np.where(hold_x, 0.0, ndx)
    sy = np.where(hold_y, 0.0, sy)
    ndy = np.where(hold_y, 0.0, ndy)
    clamp_x = (dx != 0.0) & (ndx * dx <= 0.0)
    clamp_y = (dy != 0.0) & (ndy * dy <= 0.0)
    ndx = np.where(clamp_x, 0.0, ndx)
    ndy = np.where(clamp_y, 0.0, ndy)
    if c['finite_limits']:
        nx, ny, ndx, ndy, sx, sy, limits = _travel_limits(c, x, y, ndx, ndy, sx, sy)
        history['valid'] = ~(clamp_x | clamp_y | (limits != 0))
    else:
        nx, ny, limits = x + sx, y + sy, 0
        history['valid'] = ~(clamp_x | clamp_y)
    history['dx'], history['dy'], history['ax'], history['ay'] = dx, dy, ax, ay
    history['mode'] = mode
    return nx, ny, ndx, ndy, sx, sy, bx, by, limits


class BatchDevices:
    """
    N machines, each with its own parameters, stepped together.

    :param params: one parameter set for all, or a sequence of N
    :param n: number of devices when ``params`` is a single set
    :param solver: ``'exact'`` (default) or ``'article'``, for all devices
    :param x: initial x [m], scalar or shape (N,)
    :param y: initial y [m], scalar or shape (N,)
    """

    def __init__(self, params: Union[CoreXYParams, Sequence[CoreXYParams], None] = None,
                 n: Optional[int] = None, solver: str = 'exact',
                 x: Union[float, np.ndarray] = 0.0, y: Union[float, np.ndarray] = 0.0):
        if solver not in SOLVERS:
            raise ValueError(f'solver {solver!r} is invalid: must be one of {SOLVERS}')
        if params is None or isinstance(params, CoreXYParams):
            if n is None or n < 1:
                raise ValueError(f'n = {n!r} is invalid: give n >= 1 with a single parameter set')
            params = [params or CoreXYParams()] * n
        params = list(params)
        if not params:
            raise ValueError('params is empty: need at least one device')
        self.params = params
        self.n = len(params)
        self.solver = solver
        self._c = _coefficient_arrays(params)
        self.reset(x, y)

    def reset(self, x: Union[float, np.ndarray] = 0.0,
              y: Union[float, np.ndarray] = 0.0) -> None:
        """Put every collar at rest at (x, y) [m]."""
        n = self.n
        self.x = np.broadcast_to(np.asarray(x, dtype=np.float64), (n,)).copy()
        self.y = np.broadcast_to(np.asarray(y, dtype=np.float64), (n,)).copy()
        c = self._c
        for name, value, low, high in (('x', self.x, c['x_min'], c['x_max']),
                                       ('y', self.y, c['y_min'], c['y_max'])):
            bad = ~np.isfinite(value) | (value < low) | (value > high)
            if bad.any():
                raise InputError(f'initial {name} of devices {np.flatnonzero(bad).tolist()} is '
                                 'invalid: must be finite and within the travel limits')
        self.dx = np.zeros(n)
        self.dy = np.zeros(n)
        self.theta_1 = (self.x + self.y) / c['radius']
        self.theta_2 = (self.x - self.y) / c['radius']
        self.v1 = np.zeros(n)
        self.v2 = np.zeros(n)
        self.friction_x = np.zeros(n)
        self.friction_y = np.zeros(n)
        self.saturated = np.zeros(n, dtype=bool)
        self._limits = ((self.x <= c['x_min']) * AT_X_MIN | (self.x >= c['x_max']) * AT_X_MAX
                        | (self.y <= c['y_min']) * AT_Y_MIN | (self.y >= c['y_max']) * AT_Y_MAX)
        self.step_count = 0
        self._history = {'dx': np.zeros(n), 'dy': np.zeros(n), 'ax': np.zeros(n),
                         'ay': np.zeros(n), 'mode': np.zeros(n, dtype=np.int64),
                         'valid': np.zeros(n, dtype=bool)}

    @property
    def t(self) -> np.ndarray:
        """Sim time of each device [s], shape (N,)."""
        return self.step_count * self._c['time_step']

    def step(self, voltages: np.ndarray) -> None:
        """
        Apply one step of motor voltages to every device.

        :param voltages: [V], shape (N, 2): column 0 is v1, column 1 is v2
        :raises InputError: on a wrong shape or a non-finite voltage (nothing changes)
        """
        v = np.asarray(voltages, dtype=np.float64)
        if v.shape != (self.n, 2):
            raise InputError(f'voltages have shape {v.shape}: expected ({self.n}, 2)')
        bad = ~np.isfinite(v).all(axis=1)
        if bad.any():
            raise InputError(f'voltages of devices {np.flatnonzero(bad).tolist()} are not '
                             'finite numbers')
        c = self._c
        lim = c['supply']
        a1 = np.clip(v[:, 0], -lim, lim)
        a2 = np.clip(v[:, 1], -lim, lim)
        self.saturated = (a1 != v[:, 0]) | (a2 != v[:, 1])
        fx, fy = c['gain'] * (a1 + a2), c['gain'] * (a1 - a2)
        if self.solver == 'exact':
            out = exact_step(c, self.x, self.y, self.dx, self.dy, fx, fy)
        else:
            out = article_step(c, self.x, self.y, self.dx, self.dy, fx, fy, self._history)
        self.x, self.y, dx, dy, sx, sy, self.friction_x, self.friction_y, self._limits = out
        self.dx, self.dy = dx, dy
        r = c['radius']
        self.theta_1 = self.theta_1 + (sx + sy) / r
        self.theta_2 = self.theta_2 + (sx - sy) / r
        self.v1, self.v2 = a1, a2
        self.step_count += 1

    # Derived from the state when read, not every step (a sweep reads them rarely).

    @property
    def flags(self) -> np.ndarray:
        """STUCK_* and AT_* bits of every device, shape (N,) (as ``CoreXYDevice.flags``)."""
        return _group_flags(self.dx, self.dy) | self._limits

    @property
    def i1(self) -> np.ndarray:
        """Motor 1 current [A], shape (N,) (Eq. 32)."""
        c = self._c
        return (self.v1 - c['back_emf'] * (self.dx + self.dy) / c['radius']) / c['resistance']

    @property
    def i2(self) -> np.ndarray:
        """Motor 2 current [A], shape (N,) (Eq. 33)."""
        c = self._c
        return (self.v2 - c['back_emf'] * (self.dx - self.dy) / c['radius']) / c['resistance']
