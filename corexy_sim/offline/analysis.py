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
The data behind the article's figures (Section 4, Figs. 4-10), without drawing.

Every function here runs the model or evaluates the dead zone and returns plain
data (numpy arrays, :class:`corexy_sim.offline.runner.Trajectory` objects,
dicts); :mod:`corexy_sim.offline.plots` draws them with matplotlib.  The
experiments' inputs come from :mod:`corexy_sim.offline.experiments`, the one
definition shared with the scenario files and the benchmarks.
"""

from typing import Callable, Dict, Optional, Sequence, Tuple

from corexy_sim.device import CoreXYDevice
from corexy_sim.model import dead_zone
from corexy_sim.model.dynamics import coefficients, input_gain
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import runner, signals
from corexy_sim.offline.experiments import FIGURE_EXPERIMENTS
from corexy_sim.solvers import get_solver
import numpy as np

#: The solvers each figure compares: the default and the article's.
FIGURE_SOLVERS = ('exact', 'article')
#: The friction arms [m] of Figs. 6-7: the literal reading and one in [0.25, 0.37).
ARMS = (1.0, 0.3)
#: Tension ratios alpha of Figs. 8-9.
ALPHAS = (1.0, 1.5, 2.0, 2.5, 3.0)
#: Fig. 10b's voltage pairs [V].
FIG10B_VOLTAGES = ((2.0, 0.0), (2.0, 1.0), (3.0, 0.5), (4.0, 0.0))
#: The example push [N m] of the comparison: inside the rectangle, outside the octagon.
EXAMPLE_PUSH = (5.0, 3.0)


def simulate(params: CoreXYParams, signal: signals.Signal, duration: float,
             solver: str = 'exact', x0: float = 0.0, y0: float = 0.0) -> runner.Trajectory:
    """
    Run one experiment from rest at (x0, y0) [m].

    :param params: the parameters
    :param signal: a :mod:`corexy_sim.offline.signals` signal
    :param duration: [s]
    :param solver: a name of :data:`corexy_sim.solvers.SOLVERS`
    """
    return runner.run(CoreXYDevice(params, solver=solver, x=x0, y=y0), signal, duration)


def rectangle(params: CoreXYParams) -> Tuple[float, float]:
    """Return the article's torque bounds (b_s1, b_s2) [N m] of a parameter set."""
    return dead_zone.article_torque_bounds(group_capacities(params))


def octagon(params: CoreXYParams) -> np.ndarray:
    """Return the exact holding octagon [N m] of a parameter set, shape (k, 2), CCW."""
    return np.array(dead_zone.holding_octagon(group_capacities(params)))


def first_motion(traj: runner.Trajectory) -> Optional[float]:
    """Return the first time [s] the collar moves in a run, or None if it never does."""
    moving = (traj['vx'] != 0.0) | (traj['vy'] != 0.0)
    return float(traj['t'][np.argmax(moving)]) if moving.any() else None


def experiment_runs(name: str, duration: Optional[float] = None) -> Dict:
    """
    Run one of :data:`~corexy_sim.offline.experiments.FIGURE_EXPERIMENTS` with every figure solver.

    :param name: ``'fig4_rectangular'`` or ``'fig5_ramp'`` (any experiment name works)
    :param duration: [s], default the experiment's own
    :returns: {solver: trajectory, 'params', 'signal', 'start': {solver: first motion [s]}}
    """
    exp = FIGURE_EXPERIMENTS[name]
    params = exp.params()
    duration = exp.duration if duration is None else duration
    trajs = {s: simulate(params, exp.signal, duration, s) for s in FIGURE_SOLVERS}
    starts = {s: first_motion(tr) for s, tr in trajs.items()}
    return dict(trajs, params=params, signal=exp.signal, start=starts)


def circle_runs(name: str, duration: Optional[float] = None,
                arms: Sequence[float] = ARMS) -> Dict:
    """
    Run a circle experiment for every friction arm and every figure solver.

    :param name: ``'fig6_circle'``, ``'fig7a_circle'`` or ``'fig7b_circle'``
    :param duration: [s], default the experiment's own
    :param arms: friction arms [m]
    :returns: {'runs': {(arm [m], solver): trajectory}, 'params': {arm: params},
        'moved': {(arm, solver): (x moved, y moved)}, 'signal', 'experiment'}
    """
    exp = FIGURE_EXPERIMENTS[name]
    duration = exp.duration if duration is None else duration
    runs, plist, moved = {}, {}, {}
    for arm in arms:
        p = exp.params(friction_arm=arm)
        plist[arm] = p
        for solver in FIGURE_SOLVERS:
            tr = simulate(p, exp.signal, duration, solver)
            runs[(arm, solver)] = tr
            moved[(arm, solver)] = (bool(np.any(tr['x'] != 0.0)), bool(np.any(tr['y'] != 0.0)))
    return {'runs': runs, 'params': plist, 'moved': moved, 'signal': exp.signal,
            'experiment': exp}


def tension_family(tensions: Callable[[float], Tuple[float, float]],
                   alphas: Sequence[float] = ALPHAS) -> Dict:
    """
    Return the dead zone in the torque plane for a family of tensions (Figs. 8-9).

    :param tensions: alpha -> (P1, P2) [N]
    :returns: {'alpha', 'tensions': [(P1, P2)], 'octagons': [array (k, 2) N m],
        'rectangles': [(b_s1, b_s2) N m]}
    """
    data = {'alpha': list(alphas), 'tensions': [], 'octagons': [], 'rectangles': []}
    for alpha in alphas:
        p1, p2 = tensions(alpha)
        p = CoreXYParams(belt_tension_1=p1, belt_tension_2=p2)
        data['tensions'].append((p1, p2))
        data['octagons'].append(octagon(p))
        data['rectangles'].append(rectangle(p))
    return data


#: The tension families of Figs. 8a, 8b and 9: alpha -> (P1, P2) [N].
TENSION_FAMILIES = {
    'fig8a': lambda a: (2.0 * a, 2.0),
    'fig8b': lambda a: (2.0, 2.0 * a),
    'fig9': lambda a: (2.0 * a, 2.0 * a),
}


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
    Return the acceleration from rest over a grid of (v1, v2) (Fig. 10a).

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


def octagon_in_voltages(params: CoreXYParams) -> np.ndarray:
    """Return the holding octagon in the (v1, v2) plane [V], closed, shape (k + 1, 2)."""
    oc = octagon(params)
    gain = input_gain(params)
    # v = B^-1 F, B^-1 = 1 / (2 gain) [[1, 1], [1, -1]].
    ov = np.column_stack([oc[:, 0] + oc[:, 1], oc[:, 0] - oc[:, 1]]) / (2.0 * gain)
    return np.vstack([ov, ov[:1]])


def acceleration_against_tension(n: int = 121, p_max: float = 6.0,
                                 voltages: Sequence[Tuple[float, float]] = FIG10B_VOLTAGES
                                 ) -> Dict:
    """
    Return |acceleration| from rest against the tension P1 = P2 = P (Fig. 10b).

    :param n: number of tensions in [0, p_max] [N]
    :returns: {'tension': shape (n,) [N], 'voltages', and per figure solver
        {(v1, v2): shape (n,) [m/s^2]}}
    """
    tension = np.linspace(0.0, p_max, n)
    data = {'tension': tension, 'voltages': list(voltages)}
    for solver in FIGURE_SOLVERS:
        data[solver] = {}
        for v1, v2 in voltages:
            mags = [float(np.hypot(*acceleration_from_rest(
                CoreXYParams(belt_tension_1=p, belt_tension_2=p), v1, v2, solver)))
                for p in tension.tolist()]
            data[solver][(v1, v2)] = np.array(mags)
    return data


def comparison(duration: float = 1.0) -> Dict:
    """
    Where the article's rectangle and the exact octagon differ.

    Both sets at P1 = P2 = 1 N and at P1 = 2 N, P2 = 1 N, with the push
    F = :data:`EXAMPLE_PUSH`, and the runs under the constant voltages v = B^-1 F
    for ``duration`` seconds with each figure solver.

    :returns: {'push', 'voltages', 'sets': {(P1, P2): {'rectangle', 'octagon',
        'in_rectangle', 'in_octagon', 'params'}}, solver: trajectory}
    """
    fx, fy = EXAMPLE_PUSH
    sets = {}
    for p1, p2 in ((1.0, 1.0), (2.0, 1.0)):
        p = CoreXYParams(belt_tension_1=p1, belt_tension_2=p2)
        b1, b2 = rectangle(p)
        sets[(p1, p2)] = {'rectangle': (b1, b2), 'octagon': octagon(p), 'params': p,
                          'in_rectangle': abs(fx) <= b1 and abs(fy) <= b2,
                          'in_octagon': dead_zone.in_holding_set(group_capacities(p), fx, fy)}
    p = CoreXYParams()
    gain = input_gain(p)
    v1, v2 = (fx + fy) / (2 * gain), (fx - fy) / (2 * gain)
    trajs = {s: simulate(p, signals.constant(v1, v2), duration, s) for s in FIGURE_SOLVERS}
    return dict(trajs, push=EXAMPLE_PUSH, voltages=(v1, v2), sets=sets)
