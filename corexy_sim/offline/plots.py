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
The article's figures (Section 4, Figs. 4-10) and a comparison, drawn with matplotlib.

Every ``fig*`` function takes its data from :mod:`corexy_sim.offline.analysis`,
writes one PNG into ``out_dir`` and returns that data plus the PNG's ``path``
(trajectories are :class:`corexy_sim.offline.runner.Trajectory`).  Resolution and
duration are parameters so tests can make them small.  The dead-zone bands
drawn are the article's (b_s1, b_s2 and the voltage bounds of Eq. 58) and the
exact holding octagon (:func:`corexy_sim.model.dead_zone.holding_octagon`).

Needs matplotlib (the ``offline`` extra); the Agg backend is used.
"""

import os
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from corexy_sim.errors import require
from corexy_sim.model.dynamics import input_gain
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import analysis, runner
from corexy_sim.offline.analysis import ALPHAS, ARMS, FIG10B_VOLTAGES, octagon, rectangle
from corexy_sim.offline.experiments import CIRCLE_FREQUENCY, FIGURE_EXPERIMENTS
import numpy as np

_SOLVER_STYLE = {'exact': '-', 'article': '--'}


def _plt():
    matplotlib = require('matplotlib', 'drawing figures')
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, out_dir: str, name: str, dpi: int) -> str:
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=dpi)
    _plt().close(fig)
    return path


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

def fig4(out_dir: str, duration: Optional[float] = None, dpi: int = 100) -> Dict:
    """
    Fig. 4: piecewise rectangular voltages outside the dead zone (P1 = P2 = 1 N).

    :returns: {'params', 'signal', 'exact', 'article'} (trajectories per solver), 'path'
    """
    return _single('fig4_rectangular', duration, out_dir, dpi)


def fig5(out_dir: str, duration: Optional[float] = None, dpi: int = 100) -> Dict:
    """
    Fig. 5: v1 a ramp, v2 = 0 (P1 = P2 = 1 N).

    :returns: {'params', 'signal', 'exact', 'article', 'start'} with 'start' the
        first time [s] each solver's collar moves (None if never), 'path'
    """
    return _single('fig5_ramp', duration, out_dir, dpi)


def _single(name: str, duration: Optional[float], out_dir: str, dpi: int) -> Dict:
    data = analysis.experiment_runs(name, duration)
    params = data['params']
    plt = _plt()
    trajs = {s: data[s] for s in analysis.FIGURE_SOLVERS}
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
    starts = data['start']
    fig.suptitle(FIGURE_EXPERIMENTS[name].description
                 + ' -- solid: exact solver, dashed: article solver; first motion: '
                 + ', '.join(f'{s} {v:.3f} s' if v is not None else f'{s} never'
                             for s, v in starts.items()))
    fig.tight_layout()
    data['path'] = _save(fig, out_dir, name + '.png', dpi)
    return data


# -- Figs. 6-7 -----------------------------------------------------------------------------

def circle_experiment(out_dir: str, name: str, title: str, duration: Optional[float] = None,
                      arms: Sequence[float] = ARMS, dpi: int = 100) -> Dict:
    """
    Plot a circle experiment for every friction arm and both solvers, one column per arm.

    :param name: the experiment, e.g. ``'fig6_circle'`` (also the PNG's name)
    :returns: :func:`corexy_sim.offline.analysis.circle_runs`'s data and 'path'
    """
    plt = _plt()
    data = analysis.circle_runs(name, duration, arms)
    runs, plist, moved = data['runs'], data['params'], data['moved']
    exp = data['experiment']
    fig, axs = plt.subplots(3, len(arms), figsize=(6.5 * len(arms), 12), squeeze=False)
    for j, arm in enumerate(arms):
        p = plist[arm]
        b1, b2 = rectangle(p)
        for solver in analysis.FIGURE_SOLVERS:
            tr = runs[(arm, solver)]
            mx, my = moved[(arm, solver)]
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
    fig.suptitle(f'{title}: circle input v0 = {exp.signal.amplitude:g} V, '
                 f'f = {CIRCLE_FREQUENCY:g} Hz, P1 = P2 = {exp.belt_tension_1:g} N')
    fig.tight_layout()
    data['path'] = _save(fig, out_dir, name + '.png', dpi)
    return data


def _moved_text(mx: bool, my: bool) -> str:
    if mx and my:
        return 'moves in x and y'
    if mx or my:
        return 'moves in ' + ('x' if mx else 'y') + ' only'
    return 'does not move'


def fig6(out_dir: str, duration: Optional[float] = None, dpi: int = 100) -> Dict:
    """Fig. 6: circle input v0 = 2 V, P1 = P2 = 1 N (see :func:`circle_experiment`)."""
    return circle_experiment(out_dir, 'fig6_circle', 'Fig. 6', duration, dpi=dpi)


def fig7a(out_dir: str, duration: Optional[float] = None, dpi: int = 100) -> Dict:
    """Fig. 7a: circle input v0 = 1 V, P1 = P2 = 2 N (see :func:`circle_experiment`)."""
    return circle_experiment(out_dir, 'fig7a_circle', 'Fig. 7a', duration, dpi=dpi)


def fig7b(out_dir: str, duration: Optional[float] = None, dpi: int = 100) -> Dict:
    """Fig. 7b: circle input v0 = 1 V, P1 = P2 = 3 N (see :func:`circle_experiment`)."""
    return circle_experiment(out_dir, 'fig7b_circle', 'Fig. 7b', duration, dpi=dpi)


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
    data = analysis.tension_family(tensions, alphas)
    for k, alpha in enumerate(alphas):
        (p1, p2), (b1, b2), oc = (data['tensions'][k], data['rectangles'][k],
                                  data['octagons'][k])
        color = cmap(k / max(1, len(alphas) - 1))
        closed = np.vstack([oc, oc[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color=color, lw=1.5,
                label=f'alpha = {alpha:g}: P1 = {p1:g} N, P2 = {p2:g} N')
        ax.add_patch(plt.Rectangle((-b1, -b2), 2 * b1, 2 * b2, fill=False, ls=':',
                                   color=color))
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
    return tension_family(out_dir, 'fig8a_tension_p1.png', analysis.TENSION_FAMILIES['fig8a'],
                          'Fig. 8a: dead zone for P1 = alpha P2, P2 = 2 N', alphas, dpi)


def fig8b(out_dir: str, alphas: Sequence[float] = ALPHAS, dpi: int = 100) -> Dict:
    """Fig. 8b: P2 = alpha P1, P1 = 2 N (see :func:`tension_family`)."""
    return tension_family(out_dir, 'fig8b_tension_p2.png', analysis.TENSION_FAMILIES['fig8b'],
                          'Fig. 8b: dead zone for P2 = alpha P1, P1 = 2 N', alphas, dpi)


def fig9(out_dir: str, alphas: Sequence[float] = ALPHAS, dpi: int = 100) -> Dict:
    """Fig. 9: P1 = P2 = 2 alpha (see :func:`tension_family`)."""
    return tension_family(out_dir, 'fig9_tension_both.png', analysis.TENSION_FAMILIES['fig9'],
                          'Fig. 9: dead zone for P1 = P2 = 2 alpha', alphas, dpi)


# -- Fig. 10 --------------------------------------------------------------------------------

def fig10a(out_dir: str, n: int = 161, v_max: float = 4.0, dpi: int = 100) -> Dict:
    """
    Fig. 10a: |acceleration| from rest over the (v1, v2) plane, P1 = P2 = 1 N.

    :returns: {'exact': map, 'article': map (see :func:`acceleration_map`), 'params', 'path'}
    """
    plt = _plt()
    p = CoreXYParams()
    maps = {s: analysis.acceleration_map(p, v_max, n, s) for s in analysis.FIGURE_SOLVERS}
    gain = input_gain(p)
    b1, b2 = rectangle(p)
    ov = analysis.octagon_in_voltages(p)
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


def fig10b(out_dir: str, n: int = 121, p_max: float = 6.0,
           voltages: Sequence[Tuple[float, float]] = FIG10B_VOLTAGES, dpi: int = 100) -> Dict:
    """
    Fig. 10b: |acceleration| from rest against the tension P1 = P2 = P, a few voltages.

    :returns: {'tension': shape (n,) [N], 'voltages', 'exact', 'article': {(v1, v2):
        shape (n,) [m/s^2]}, 'path'}
    """
    plt = _plt()
    data = analysis.acceleration_against_tension(n, p_max, voltages)
    tension = data['tension']
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for k, (v1, v2) in enumerate(voltages):
        for solver in analysis.FIGURE_SOLVERS:
            mags = data[solver][(v1, v2)]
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
    data = analysis.comparison(duration)
    fx, fy = data['push']
    fig, axs = plt.subplots(1, 2, figsize=(13, 6))
    for ((p1, p2), zone), color in zip(data['sets'].items(), ('tab:red', 'tab:blue')):
        _draw_zone(axs[0], zone['params'], label=False, color=color)
        axs[0].plot([], [], color=color, label=f'P1 = {p1:g} N, P2 = {p2:g} N: octagon '
                    '(filled), rectangle (dashed)')
    axs[0].plot([fx], [fy], 'k*', ms=12, label=f'F = ({fx:g}, {fy:g}) N m')
    axs[0].set(xlabel='v_x [N m]', ylabel='v_y [N m]',
               title="article's rectangle vs exact holding octagon")
    axs[0].set_aspect('equal', adjustable='datalim')
    axs[0].legend(fontsize=7, loc='lower left')
    v1, v2 = data['voltages']
    for solver in analysis.FIGURE_SOLVERS:
        tr = data[solver]
        axs[1].plot(tr['x'], tr['y'], _SOLVER_STYLE[solver], lw=2 if solver == 'exact' else 1,
                    label=f'{solver} solver: ends at ({tr["x"][-1]:.3f}, {tr["y"][-1]:.3f}) m')
    axs[1].plot([0], [0], 'go')
    axs[1].set(xlabel='x [m]', ylabel='y [m]',
               title=f'collar path for v = B^-1 F = ({v1:.3g}, {v2:.3g}) V, {duration:g} s, '
                     'P1 = P2 = 1 N')
    axs[1].set_aspect('equal', adjustable='datalim')
    axs[1].legend(fontsize=8)
    fig.tight_layout()
    data['path'] = _save(fig, out_dir, 'comparison_rectangle_octagon.png', dpi)
    return data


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
