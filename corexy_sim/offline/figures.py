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
The article's experiments (Section 4, Figs. 4-10) as plots, plus a comparison.

Every ``fig*`` function runs the model, writes one PNG into ``out_dir`` and
returns the data it plotted (a dict; trajectories are
:class:`corexy_sim.offline.runner.Trajectory`), so tests can check the figures against
the model.  Resolution and duration are parameters so tests can make them small.

The article gives no frequency for the circle input nor the shapes' timing;
this module's choices are the defaults below.  The dead-zone bands drawn are
the article's (b_s1, b_s2 and the voltage bounds of Eq. 58) and the exact
holding octagon (:func:`corexy_sim.model.dead_zone.holding_octagon`).

Needs matplotlib (the ``offline`` extra); the Agg backend is used.
"""

import os
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import require
from corexy_sim.model import dead_zone
from corexy_sim.model.dynamics import coefficients, input_gain
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import runner
from corexy_sim.offline import signals
from corexy_sim.solvers import get_solver
import numpy as np


#: Frequency of the article's circle input [Hz] (not given in the article).
CIRCLE_FREQUENCY = 0.5
#: Duration of the circle runs [s]: two periods.
CIRCLE_DURATION = 4.0
#: The friction arms [m] of Figs. 6-7: the literal reading and one in [0.25, 0.37).
ARMS = (1.0, 0.3)
#: Fig. 4's pieces: [t_start [s], v1 [V], v2 [V]].
FIG4_STEPS = ((0.0, 3.0, 0.5), (1.0, 0.5, 3.0), (2.0, -3.0, -0.5), (3.0, -0.5, -3.0),
              (4.0, 0.0, 0.0))
#: Fig. 5's ramp rate on motor 1 [V/s].
FIG5_RATE = 1.0
#: Tension ratios alpha of Figs. 8-9.
ALPHAS = (1.0, 1.5, 2.0, 2.5, 3.0)

_SOLVER_STYLE = {'exact': '-', 'article': '--'}


def _plt():
    matplotlib = require('matplotlib', 'figures')
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, out_dir: str, name: str, dpi: int) -> str:
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=dpi)
    _plt().close(fig)
    return path


def simulate(params: CoreXYParams, signal, duration: float, solver: str = 'exact',
             x0: float = 0.0, y0: float = 0.0) -> runner.Trajectory:
    """
    Run one experiment from rest at (x0, y0) [m].

    :param params: the parameters
    :param signal: a :mod:`corexy_sim.offline.signals` signal
    :param duration: [s]
    :param solver: ``'exact'`` or ``'article'``
    """
    return runner.run(CoreXYDevice(params, solver=solver, x=x0, y=y0), signal, duration)


def rectangle(params: CoreXYParams) -> Tuple[float, float]:
    """Return the article's torque bounds (b_s1, b_s2) [N m] of a parameter set."""
    return dead_zone.article_torque_bounds(group_capacities(params))


def octagon(params: CoreXYParams) -> np.ndarray:
    """Return the exact holding octagon [N m] of a parameter set, shape (k, 2), CCW."""
    return np.array(dead_zone.holding_octagon(group_capacities(params)))


def _draw_zone(ax, params: CoreXYParams, label: bool = True, color: str = 'tab:red') -> None:
    b1, b2 = rectangle(params)
    ax.add_patch(_plt().Rectangle((-b1, -b2), 2 * b1, 2 * b2, fill=False, ls='--', color=color,
                                  label="article's rectangle" if label else None))
    oc = octagon(params)
    closed = np.vstack([oc, oc[:1]])
    ax.fill(closed[:, 0], closed[:, 1], color=color, alpha=0.15,
            label='exact octagon' if label else None)
    ax.plot(closed[:, 0], closed[:, 1], color=color, lw=1)


def _bands(ax, bound: float, color: str) -> None:
    ax.axhspan(-bound, bound, color=color, alpha=0.12)


def plot_run(traj: runner.Trajectory, params: CoreXYParams, path: str, title: str = '',
             dpi: int = 100) -> str:
    """
    Plot one run: positions, velocities, voltages, torques with bands, path, torque plane.

    :param traj: the run
    :param params: its parameters (for the dead-zone bands)
    :param path: PNG file to write
    """
    plt = _plt()
    fig, axs = plt.subplots(2, 3, figsize=(14, 7.5))
    _run_panels(axs, traj, params)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _run_panels(axs, traj, params) -> None:
    t = traj['t']
    gain = input_gain(params)
    b1, b2 = rectangle(params)
    vs, vd = b1 / gain, b2 / gain
    a = axs[0, 0]
    a.plot(t, traj['x'], label='x')
    a.plot(t, traj['y'], label='y')
    a.set(xlabel='t [s]', ylabel='position [m]', title='collar position')
    a.legend()
    a = axs[0, 1]
    a.plot(t, traj['vx'], label='dx/dt')
    a.plot(t, traj['vy'], label='dy/dt')
    a.set(xlabel='t [s]', ylabel='velocity [m/s]', title='collar velocity')
    a.legend()
    a = axs[0, 2]
    a.plot(t, traj['v1'] + traj['v2'], color='tab:blue', label='v1 + v2')
    a.plot(t, traj['v1'] - traj['v2'], color='tab:orange', label='v1 - v2')
    a.plot(t, traj['v1'], color='k', lw=0.8, label='v1')
    a.plot(t, traj['v2'], color='grey', lw=0.8, label='v2')
    _bands(a, vs, 'tab:blue')
    _bands(a, vd, 'tab:orange')
    a.set(xlabel='t [s]', ylabel='voltage [V]',
          title=f'voltages; bands |v1+v2|<={vs:.3g}, |v1-v2|<={vd:.3g} V')
    a.legend(fontsize=7)
    a = axs[1, 0]
    a.plot(t, traj['tau_x'], color='tab:blue', label='v_x')
    a.plot(t, traj['tau_y'], color='tab:orange', label='v_y')
    _bands(a, b1, 'tab:blue')
    _bands(a, b2, 'tab:orange')
    a.set(xlabel='t [s]', ylabel='torque [N m]',
          title=f'torques B v; bands b_s1={b1:.3g}, b_s2={b2:.3g} N m')
    a.legend(fontsize=7)
    a = axs[1, 1]
    a.plot(traj['x'], traj['y'])
    a.plot(traj['x'][:1], traj['y'][:1], 'go')
    a.set(xlabel='x [m]', ylabel='y [m]', title='path in the XY plane')
    a.set_aspect('equal', adjustable='datalim')
    a = axs[1, 2]
    _draw_zone(a, params)
    a.plot(traj['tau_x'], traj['tau_y'], color='k', lw=1, label='(v_x, v_y)')
    a.set(xlabel='v_x [N m]', ylabel='v_y [N m]', title='torque plane')
    a.set_aspect('equal', adjustable='datalim')
    a.legend(fontsize=7, loc='upper right')


# -- Figs. 4-5 -----------------------------------------------------------------------------

def fig4(out_dir: str, duration: float = 5.0, dpi: int = 100) -> Dict:
    """
    Fig. 4: piecewise rectangular voltages outside the dead zone (P1 = P2 = 1 N).

    :returns: {'params', 'signal', 'exact', 'article'} (trajectories per solver), 'path'
    """
    return _single('fig4_rectangular.png', CoreXYParams(), signals.rectangular(FIG4_STEPS),
                   duration, 'Fig. 4: piecewise rectangular input, P1 = P2 = 1 N', out_dir,
                   dpi)


def fig5(out_dir: str, duration: float = 4.0, dpi: int = 100) -> Dict:
    """
    Fig. 5: v1 a ramp of FIG5_RATE V/s, v2 = 0 (P1 = P2 = 1 N).

    :returns: {'params', 'signal', 'exact', 'article', 'start'} with 'start' the
        first time [s] each solver's collar moves (None if never), 'path'
    """
    data = _single('fig5_ramp.png', CoreXYParams(), signals.ramp((FIG5_RATE, 0.0)), duration,
                   f'Fig. 5: ramp v1 = {FIG5_RATE:g} V/s * t, v2 = 0, P1 = P2 = 1 N', out_dir,
                   dpi)
    return data


def _first_motion(traj) -> Optional[float]:
    moving = (traj['vx'] != 0.0) | (traj['vy'] != 0.0)
    return float(traj['t'][np.argmax(moving)]) if moving.any() else None


def _single(name, params, signal, duration, title, out_dir, dpi) -> Dict:
    plt = _plt()
    trajs = {s: simulate(params, signal, duration, s) for s in ('exact', 'article')}
    fig, axs = plt.subplots(2, 3, figsize=(14, 7.5))
    _run_panels(axs, trajs['exact'], params)
    art = trajs['article']
    axs[0, 0].plot(art['t'], art['x'], 'C0--', lw=1, label='x (article solver)')
    axs[0, 0].plot(art['t'], art['y'], 'C1--', lw=1, label='y (article solver)')
    axs[0, 0].legend(fontsize=7)
    axs[0, 1].plot(art['t'], art['vx'], 'C0--', lw=1)
    axs[0, 1].plot(art['t'], art['vy'], 'C1--', lw=1)
    axs[1, 1].plot(art['x'], art['y'], 'C1--', lw=1, label='article solver')
    axs[1, 1].legend(['exact solver', 'start', 'article solver'], fontsize=7)
    starts = {s: _first_motion(tr) for s, tr in trajs.items()}
    fig.suptitle(title + ' -- solid: exact solver, dashed: article solver; first motion: '
                 + ', '.join(f'{s} {v:.3f} s' if v is not None else f'{s} never'
                             for s, v in starts.items()))
    fig.tight_layout()
    path = _save(fig, out_dir, name, dpi)
    return dict(trajs, params=params, signal=signal, start=starts, path=path)


# -- Figs. 6-7 -----------------------------------------------------------------------------

def circle_experiment(out_dir: str, name: str, tension: float, v0: float, title: str,
                      duration: float = CIRCLE_DURATION, arms: Sequence[float] = ARMS,
                      dpi: int = 100) -> Dict:
    """
    Run the harmonic input for every friction arm and both solvers, plot one column per arm.

    :param tension: P1 = P2 [N]
    :param v0: amplitude [V]
    :returns: {'runs': {(arm [m], solver): trajectory}, 'params': {arm: params},
        'moved': {(arm, solver): (x moved, y moved)}, 'path'}
    """
    plt = _plt()
    signal = signals.circle(v0, CIRCLE_FREQUENCY)
    runs, plist, moved = {}, {}, {}
    fig, axs = plt.subplots(3, len(arms), figsize=(6.5 * len(arms), 12), squeeze=False)
    for j, arm in enumerate(arms):
        p = CoreXYParams(belt_tension_1=tension, belt_tension_2=tension, friction_arm=arm)
        plist[arm] = p
        b1, b2 = rectangle(p)
        for solver in ('exact', 'article'):
            tr = simulate(p, signal, duration, solver)
            runs[(arm, solver)] = tr
            mx, my = bool(np.any(tr['x'] != 0.0)), bool(np.any(tr['y'] != 0.0))
            moved[(arm, solver)] = (mx, my)
            ls = _SOLVER_STYLE[solver]
            axs[0, j].plot(tr['t'], tr['x'], 'C0' + ls, label=f'x, {solver}')
            axs[0, j].plot(tr['t'], tr['y'], 'C1' + ls, label=f'y, {solver}')
            axs[1, j].plot(tr['x'], tr['y'], 'k' + ls, lw=1,
                           label=f'{solver}: ' + _moved_text(mx, my))
        tr = runs[(arm, 'exact')]
        axs[0, j].set(xlabel='t [s]', ylabel='position [m]',
                      title=f'friction arm {arm:g} m'
                      + (' (literal reading)' if arm == 1.0 else ''))
        axs[0, j].legend(fontsize=7)
        axs[1, j].set(xlabel='x [m]', ylabel='y [m]', title='path (solid exact, dashed article)')
        axs[1, j].legend(fontsize=7)
        _draw_zone(axs[2, j], p)
        axs[2, j].plot(tr['tau_x'], tr['tau_y'], 'k', lw=1, label='(v_x, v_y) = B v')
        axs[2, j].set(xlabel='v_x [N m]', ylabel='v_y [N m]',
                      title=f'torque plane: b_s1 = {b1:.3g}, b_s2 = {b2:.3g} N m')
        axs[2, j].set_aspect('equal', adjustable='datalim')
        axs[2, j].legend(fontsize=7, loc='upper right')
    fig.suptitle(f'{title}: circle input v0 = {v0:g} V, f = {CIRCLE_FREQUENCY:g} Hz, '
                 f'P1 = P2 = {tension:g} N')
    fig.tight_layout()
    path = _save(fig, out_dir, name, dpi)
    return {'runs': runs, 'params': plist, 'moved': moved, 'signal': signal, 'path': path}


def _moved_text(mx: bool, my: bool) -> str:
    if mx and my:
        return 'moves in x and y'
    if mx or my:
        return 'moves in ' + ('x' if mx else 'y') + ' only'
    return 'does not move'


def fig6(out_dir: str, duration: float = CIRCLE_DURATION, dpi: int = 100) -> Dict:
    """Fig. 6: circle input v0 = 2 V, P1 = P2 = 1 N (see :func:`circle_experiment`)."""
    return circle_experiment(out_dir, 'fig6_circle.png', 1.0, 2.0, 'Fig. 6', duration, dpi=dpi)


def fig7a(out_dir: str, duration: float = CIRCLE_DURATION, dpi: int = 100) -> Dict:
    """Fig. 7a: circle input v0 = 1 V, P1 = P2 = 2 N (see :func:`circle_experiment`)."""
    return circle_experiment(out_dir, 'fig7a_circle.png', 2.0, 1.0, 'Fig. 7a', duration,
                             dpi=dpi)


def fig7b(out_dir: str, duration: float = CIRCLE_DURATION, dpi: int = 100) -> Dict:
    """Fig. 7b: circle input v0 = 1 V, P1 = P2 = 3 N (see :func:`circle_experiment`)."""
    return circle_experiment(out_dir, 'fig7b_circle.png', 3.0, 1.0, 'Fig. 7b', duration,
                             dpi=dpi)


# -- Figs. 8-9 -----------------------------------------------------------------------------

def tension_family(out_dir: str, name: str, tensions: Callable[[float], Tuple[float, float]],
                   title: str, alphas: Sequence[float] = ALPHAS, dpi: int = 100) -> Dict:
    """
    Draw the dead zone in the torque plane for a family of tensions.

    :param tensions: alpha -> (P1, P2) [N]
    :returns: {'alpha', 'tensions': [(P1, P2)], 'octagons': [array (k, 2) N m],
        'rectangles': [(b_s1, b_s2) N m], 'path'}
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 7))
    cmap = plt.get_cmap('viridis')
    data = {'alpha': list(alphas), 'tensions': [], 'octagons': [], 'rectangles': []}
    for k, alpha in enumerate(alphas):
        p1, p2 = tensions(alpha)
        p = CoreXYParams(belt_tension_1=p1, belt_tension_2=p2)
        color = cmap(k / max(1, len(alphas) - 1))
        b1, b2 = rectangle(p)
        oc = octagon(p)
        closed = np.vstack([oc, oc[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color=color, lw=1.5,
                label=f'alpha = {alpha:g}: P1 = {p1:g} N, P2 = {p2:g} N')
        ax.add_patch(plt.Rectangle((-b1, -b2), 2 * b1, 2 * b2, fill=False, ls=':',
                                   color=color))
        data['tensions'].append((p1, p2))
        data['octagons'].append(oc)
        data['rectangles'].append((b1, b2))
    ax.set(xlabel='v_x [N m]', ylabel='v_y [N m]',
           title=title + "\nsolid: exact holding octagon, dotted: article's rectangle")
    ax.set_aspect('equal', adjustable='datalim')
    ax.axhline(0, color='grey', lw=0.5)
    ax.axvline(0, color='grey', lw=0.5)
    ax.legend(fontsize=8, loc='upper right')
    fig.tight_layout()
    data['path'] = _save(fig, out_dir, name, dpi)
    return data


def fig8a(out_dir: str, alphas: Sequence[float] = ALPHAS, dpi: int = 100) -> Dict:
    """Fig. 8a: P1 = alpha P2, P2 = 2 N (see :func:`tension_family`)."""
    return tension_family(out_dir, 'fig8a_tension_p1.png', lambda a: (2.0 * a, 2.0),
                          'Fig. 8a: dead zone for P1 = alpha P2, P2 = 2 N', alphas, dpi)


def fig8b(out_dir: str, alphas: Sequence[float] = ALPHAS, dpi: int = 100) -> Dict:
    """Fig. 8b: P2 = alpha P1, P1 = 2 N (see :func:`tension_family`)."""
    return tension_family(out_dir, 'fig8b_tension_p2.png', lambda a: (2.0, 2.0 * a),
                          'Fig. 8b: dead zone for P2 = alpha P1, P1 = 2 N', alphas, dpi)


def fig9(out_dir: str, alphas: Sequence[float] = ALPHAS, dpi: int = 100) -> Dict:
    """Fig. 9: P1 = P2 = 2 alpha (see :func:`tension_family`)."""
    return tension_family(out_dir, 'fig9_tension_both.png', lambda a: (2.0 * a, 2.0 * a),
                          'Fig. 9: dead zone for P1 = P2 = 2 alpha', alphas, dpi)


# -- Fig. 10 --------------------------------------------------------------------------------

def acceleration_from_rest(params: CoreXYParams, v1: float, v2: float,
                           solver: str = 'exact') -> Tuple[float, float]:
    """
    Return the collar acceleration [m/s^2] from rest under voltages (v1, v2) [V].

    The velocity after one step from rest, over T, for any solver: zero exactly
    inside the holding set for the exact solver; for the article's AB2, whose
    first step is Euler, Eq. 43 with the Section 3 mode logic at zero velocity.
    """
    c = coefficients(params)
    fx, fy = c.gain * (v1 + v2), c.gain * (v1 - v2)
    out, _ = get_solver(solver).step(c, 0.0, 0.0, 0.0, 0.0, fx, fy, None)
    return out[2] / c.time_step, out[3] / c.time_step


def acceleration_map(params: CoreXYParams, v_max: float = 4.0, n: int = 161,
                     solver: str = 'exact') -> Dict:
    """
    Return the acceleration from rest over a grid of (v1, v2).

    :param v_max: the grid spans [-v_max, v_max] [V] in v1 and v2
    :param n: points per side
    :returns: {'v1', 'v2': shape (n,) [V]; 'ax', 'ay': shape (n, n) [m/s^2]
        indexed [i2, i1]; 'inside': shape (n, n), the exact holding-set test}
    """
    c = coefficients(params)
    v = np.linspace(-v_max, v_max, n)
    ax = np.zeros((n, n))
    ay = np.zeros((n, n))
    inside = np.zeros((n, n), dtype=bool)
    for i2, b in enumerate(v.tolist()):
        for i1, a in enumerate(v.tolist()):
            ax[i2, i1], ay[i2, i1] = acceleration_from_rest(params, a, b, solver)
            inside[i2, i1] = dead_zone.in_holding_set(c.static, c.gain * (a + b),
                                                      c.gain * (a - b))
    return {'v1': v, 'v2': v, 'ax': ax, 'ay': ay, 'inside': inside}


def fig10a(out_dir: str, n: int = 161, v_max: float = 4.0, dpi: int = 100) -> Dict:
    """
    Fig. 10a: |acceleration| from rest over the (v1, v2) plane, P1 = P2 = 1 N.

    :returns: {'exact': map, 'article': map (see :func:`acceleration_map`), 'params', 'path'}
    """
    plt = _plt()
    p = CoreXYParams()
    maps = {s: acceleration_map(p, v_max, n, s) for s in ('exact', 'article')}
    gain = input_gain(p)
    b1, b2 = rectangle(p)
    oc = octagon(p)
    # The octagon in voltages: v = B^-1 F, B^-1 = 1 / (2 gain) [[1, 1], [1, -1]].
    ov = np.column_stack([oc[:, 0] + oc[:, 1], oc[:, 0] - oc[:, 1]]) / (2.0 * gain)
    ov = np.vstack([ov, ov[:1]])
    fig, axs = plt.subplots(1, 2, figsize=(13, 6))
    for a, (solver, m) in zip(axs, maps.items()):
        mag = np.hypot(m['ax'], m['ay'])
        im = a.pcolormesh(m['v1'], m['v2'], mag, shading='nearest', cmap='magma')
        fig.colorbar(im, ax=a, label='|acceleration| from rest [m/s^2]')
        a.contour(m['v1'], m['v2'], (mag > 0).astype(float), levels=[0.5], colors='w',
                  linewidths=0.8)
        line = np.array([-v_max, v_max])
        for s in (1, -1):
            a.plot(line, s * b1 / gain - line, 'c--', lw=1)
            a.plot(line, line - s * b2 / gain, 'y--', lw=1)
        a.plot(ov[:, 0], ov[:, 1], 'lime', lw=1.2, label='exact holding octagon')
        a.plot([], [], 'c--', label=f'|v1 + v2| = {b1 / gain:.3f} V (x holds inside)')
        a.plot([], [], 'y--', label=f'|v1 - v2| = {b2 / gain:.3f} V (y holds inside)')
        a.set(xlim=(-v_max, v_max), ylim=(-v_max, v_max), xlabel='v1 [V]', ylabel='v2 [V]',
              title=f'{solver} solver (white: edge of zero acceleration)')
        a.set_aspect('equal')
        a.legend(fontsize=7, loc='lower right')
    fig.suptitle('Fig. 10a: acceleration from rest for motor voltages (v1, v2), '
                 'P1 = P2 = 1 N, friction arm 1 m')
    fig.tight_layout()
    path = _save(fig, out_dir, 'fig10a_acceleration_voltage.png', dpi)
    return dict(maps, params=p, path=path)


#: Fig. 10b's voltage pairs [V].
FIG10B_VOLTAGES = ((2.0, 0.0), (2.0, 1.0), (3.0, 0.5), (4.0, 0.0))


def fig10b(out_dir: str, n: int = 121, p_max: float = 6.0,
           voltages: Sequence[Tuple[float, float]] = FIG10B_VOLTAGES, dpi: int = 100) -> Dict:
    """
    Fig. 10b: |acceleration| from rest against the tension P1 = P2 = P, a few voltages.

    :returns: {'tension': shape (n,) [N], 'voltages', 'exact', 'article': {(v1, v2):
        shape (n,) [m/s^2]}, 'path'}
    """
    plt = _plt()
    tension = np.linspace(0.0, p_max, n)
    data = {'tension': tension, 'voltages': list(voltages), 'exact': {}, 'article': {}}
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for k, (v1, v2) in enumerate(voltages):
        for solver in ('exact', 'article'):
            mags = []
            for ptens in tension.tolist():
                p = CoreXYParams(belt_tension_1=ptens, belt_tension_2=ptens)
                mags.append(float(np.hypot(*acceleration_from_rest(p, v1, v2, solver))))
            data[solver][(v1, v2)] = np.array(mags)
            ax.plot(tension, mags, color=f'C{k}', ls=_SOLVER_STYLE[solver],
                    label=f'v = ({v1:g}, {v2:g}) V, {solver}')
    ax.set(xlabel='belt tension P1 = P2 [N]', ylabel='|acceleration| from rest [m/s^2]',
           title='Fig. 10b: acceleration from rest against tension (friction arm 1 m)\n'
                 'solid: exact solver, dashed: article solver')
    ax.legend(fontsize=7)
    fig.tight_layout()
    data['path'] = _save(fig, out_dir, 'fig10b_acceleration_tension.png', dpi)
    return data


# -- comparison -------------------------------------------------------------------------------

#: The example push of MODEL.md [N m]: inside the rectangle, outside the octagon.
EXAMPLE_PUSH = (5.0, 3.0)


def comparison(out_dir: str, duration: float = 1.0, dpi: int = 100) -> Dict:
    """
    Where the article's rectangle and the exact octagon differ.

    Left: both sets at P1 = P2 = 1 N and at P1 = 2 N, P2 = 1 N, with the push
    F = (5, 3) N m.  Right: the collar path under the constant voltages
    v = B^-1 F for ``duration`` seconds with each solver.

    :returns: {'push', 'voltages', 'sets': {(P1, P2): {'rectangle', 'octagon',
        'in_rectangle', 'in_octagon'}}, 'exact', 'article': trajectories, 'path'}
    """
    plt = _plt()
    fx, fy = EXAMPLE_PUSH
    fig, axs = plt.subplots(1, 2, figsize=(13, 6))
    sets = {}
    for (p1, p2), color in (((1.0, 1.0), 'tab:red'), ((2.0, 1.0), 'tab:blue')):
        p = CoreXYParams(belt_tension_1=p1, belt_tension_2=p2)
        b1, b2 = rectangle(p)
        caps = group_capacities(p)
        sets[(p1, p2)] = {'rectangle': (b1, b2), 'octagon': octagon(p),
                          'in_rectangle': abs(fx) <= b1 and abs(fy) <= b2,
                          'in_octagon': dead_zone.in_holding_set(caps, fx, fy)}
        _draw_zone(axs[0], p, label=False, color=color)
        axs[0].plot([], [], color=color, label=f'P1 = {p1:g} N, P2 = {p2:g} N: octagon '
                    '(filled), rectangle (dashed)')
    axs[0].plot([fx], [fy], 'k*', ms=12, label=f'F = ({fx:g}, {fy:g}) N m')
    axs[0].set(xlabel='v_x [N m]', ylabel='v_y [N m]',
               title="article's rectangle vs exact holding octagon")
    axs[0].set_aspect('equal', adjustable='datalim')
    axs[0].legend(fontsize=7, loc='lower left')
    p = CoreXYParams()
    gain = input_gain(p)
    v1, v2 = (fx + fy) / (2 * gain), (fx - fy) / (2 * gain)
    trajs = {}
    for solver in ('exact', 'article'):
        tr = simulate(p, signals.constant(v1, v2), duration, solver)
        trajs[solver] = tr
        axs[1].plot(tr['x'], tr['y'], _SOLVER_STYLE[solver], lw=2 if solver == 'exact' else 1,
                    label=f'{solver} solver: ends at ({tr["x"][-1]:.3f}, {tr["y"][-1]:.3f}) m')
    axs[1].plot([0], [0], 'go')
    axs[1].set(xlabel='x [m]', ylabel='y [m]',
               title=f'collar path for v = B^-1 F = ({v1:.3g}, {v2:.3g}) V, {duration:g} s, '
                     'P1 = P2 = 1 N')
    axs[1].set_aspect('equal', adjustable='datalim')
    axs[1].legend(fontsize=8)
    fig.tight_layout()
    path = _save(fig, out_dir, 'comparison_rectangle_octagon.png', dpi)
    return dict(trajs, push=EXAMPLE_PUSH, voltages=(v1, v2), sets=sets, path=path)


#: Every figure function, in the article's order.
FIGURES = (fig4, fig5, fig6, fig7a, fig7b, fig8a, fig8b, fig9, fig10a, fig10b, comparison)


def make_all(out_dir: str, dpi: int = 100,
             log: Optional[Callable[[str], None]] = None) -> List[str]:
    """
    Make every figure into ``out_dir``.

    :param dpi: resolution of the PNGs
    :param log: called with a line of progress per figure
    :returns: the PNG file names (relative to out_dir)
    """
    names = []
    for k, func in enumerate(FIGURES, start=1):
        if log:
            log(f'figures: [{k}/{len(FIGURES)}] {func.__name__}')
        data = func(out_dir, dpi=dpi)
        names.append(os.path.basename(data['path']))
    return names
