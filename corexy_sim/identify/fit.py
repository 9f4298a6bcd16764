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
Fit the model's parameters to recorded runs: :func:`identify` (README, Identification).

The method, in four stages, none of which needs a good starting guess:

1. **A start from the data alone.**  On exact positions, the zoh recurrence of
   the sliding equation (:func:`~corexy_sim.identify.recurrence.recurrence_fit`:
   the hidden velocity eliminated between two steps, linear least squares, no
   differentiation) gives the masses, the damping and the four kinetic
   capacities to rounding; on noisy ones the window fit
   (:func:`~corexy_sim.identify.recurrence.window_fit`, the zoh solution over
   sliding windows of 40-320 steps with each window's start projected out) from an
   equation-error start (Eq. 34 integrated over windows, velocities from a
   local polynomial).
2. **Breakaway brackets** for the static capacities: every step the collar
   spends at rest under a held push F = B v proves F inside the holding octagon
   (a lower bound on each facet's support S_d), every breakaway from rest along
   the line of a group d that stays stuck proves |n_d . F| > S_d (an upper
   bound).  The four supports give the four static capacities (a 4x4 solve).
3. **Output error** (scipy.optimize.least_squares, trust region, bounded): the
   zoh simulation of every recording from its recorded voltages against the
   measured positions, over the smooth parameters (inertias, back-EMF, kinetic
   coefficients, and whatever else is free), the start position projected out
   in closed form at every evaluation.  After an exact (or windowed) first stage
   whose combinations the free parameters reproduce, the smooth parameters stay
   and only their Jacobian is taken.
4. **Static refinement**: each facet support is searched along its own
   direction on the output-error cost (piecewise constant: breakaway instants
   move by whole steps), inside its bracket; the set of supports whose cost is
   within the 95 % profile-likelihood threshold is the reported interval.

Free sets are checked first (:func:`~corexy_sim.identify.structure.check_free_set`).
"""

from dataclasses import dataclass, field
import math
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError, require
from corexy_sim.identify.recording import Recording
from corexy_sim.identify.recurrence import recurrence_fit, window_fit
from corexy_sim.identify.structure import (_combinations_dict, _relax_pairs, check_free_set,
                                           STATIC_NAMES)
from corexy_sim.model.dynamics import input_gain
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np

__all__ = ['DEFAULT_FREE', 'IdentificationResult', 'check_free_set', 'identify']

#: The parameters fitted unless told otherwise (the issue's default set).
DEFAULT_FREE = ('rotor_inertia', 'pulley_inertia', 'back_emf_constant',
                'mu_belt_1_static', 'mu_belt_1_kinetic', 'mu_belt_2_static', 'mu_belt_2_kinetic',
                'mu_rail_x_static', 'mu_rail_x_kinetic', 'mu_rail_y_static', 'mu_rail_y_kinetic')

#: Group directions (x, y, u, w) and the facet normals n_d perpendicular to each.
_DIRS = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]])
_NORMALS = np.array([[0.0, 1.0], [-1.0, 0.0], [-1.0, 1.0], [1.0, 1.0]])
#: Facet supports S = A c (c the static capacities x, y, u, w): S_d = sum_e c_e |n_d . e|.
_FACETS = np.abs(_NORMALS @ _DIRS.T)
#: chi-square(1) 95 % quantile: the profile-likelihood threshold of one parameter.
_CHI2_95 = 3.841458820694124


@dataclass
class IdentificationResult:
    """
    What :func:`identify` found.  Dicts are keyed by free parameter name, SI units.

    :ivar estimates: fitted values
    :ivar std_errors: standard errors (from the output-error Jacobian for the smooth
        parameters; from the profile interval for the static ones)
    :ivar ci95: 95 % intervals (low, high)
    :ivar prior_values: the prior's values
    :ivar correlations: pairs (a, b, r) of free parameters with |r| > 0.95
    :ivar fit_percent: per recording, ``{'fit': {'x': %, 'y': %}, 'holdout': {...}}``
        (None where a part did not move along that axis, with a warning):
        100 (1 - |q - q_sim| / |q - mean q|), MATLAB ``compare``'s NRMSE fit
    :ivar rms_residual_mm: per recording, ``{'x': mm, 'y': mm}`` over the whole recording
    :ivar warnings: one line per problem (unexcited parameters, wide intervals)
    :ivar params: the fitted parameter set (prior with the estimates)
    :ivar prior: the prior parameter set
    :ivar delay: the transport delay used [s]
    :ivar start: per recording the estimated start position (x, y) [m]
    :ivar times: per recording the sample times [s], shape (n,)
    :ivar measured: per recording the measured positions [m], shape (n, 2)
    :ivar simulated: per recording the fitted model's positions [m], shape (n, 2)
    :ivar split: per recording the first held-out sample index
    :ivar sources: per recording its source
    :ivar info: numbers about the run (simulations, seconds, method stages)
    """

    estimates: Dict[str, float]
    std_errors: Dict[str, float]
    ci95: Dict[str, Tuple[float, float]]
    prior_values: Dict[str, float]
    correlations: List[Tuple[str, str, float]]
    fit_percent: List[Dict[str, Dict[str, float]]]
    rms_residual_mm: List[Dict[str, float]]
    warnings: List[str]
    params: CoreXYParams
    prior: CoreXYParams
    delay: float
    start: List[Tuple[float, float]]
    times: List[np.ndarray] = field(repr=False)
    measured: List[np.ndarray] = field(repr=False)
    simulated: List[np.ndarray] = field(repr=False)
    split: List[int] = field(repr=False)
    sources: List[str] = field(default_factory=list)
    info: Dict[str, object] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Return the report as plain data (what ``report.json`` holds)."""
        from corexy_sim.identify.report import result_to_dict
        return result_to_dict(self)

    def write(self, out_dir: str, force: bool = True) -> List[str]:
        """
        Write ``params.yaml``, ``report.json``, ``report.md`` and ``fit.png`` into a folder.

        Atomic as ``corexy-sim run``: written into a temporary folder beside
        ``out_dir`` and renamed into place; on any failure nothing is left.

        :param out_dir: the output folder (replaced whole if it exists)
        :param force: replace an existing folder (False: refuse, as ``run`` does)
        :returns: the file names written
        """
        from corexy_sim.identify.report import write_result
        return write_result(self, out_dir, force=force)


# -- recordings on the simulation grid ------------------------------------------------


class _Prepared:
    """One recording on the simulation grid (step T): voltages, samples, the split."""

    def __init__(self, rec: Recording, index: int, holdout: float, r: float):
        name = f'recordings[{index}] ({rec.source})'
        if not isinstance(rec, Recording):
            raise InputError(f'recordings[{index}]', rec, 'must be a Recording')
        t = np.asarray(rec.t, dtype=np.float64)
        if t.ndim != 1 or len(t) < 3:
            raise InputError(f'{name}.t', t.shape, 'needs at least 3 samples')
        arrays = {'t': t, 'v1': rec.v1, 'v2': rec.v2}
        if rec.theta_1 is not None and rec.theta_2 is not None:
            th1 = np.asarray(rec.theta_1, dtype=np.float64)
            th2 = np.asarray(rec.theta_2, dtype=np.float64)
            arrays.update(theta_1=th1, theta_2=th2)
            q = np.stack([r * (th1 + th2) / 2.0, r * (th1 - th2) / 2.0], axis=1)
        elif rec.x is not None and rec.y is not None:
            arrays.update(x=rec.x, y=rec.y)
            q = np.stack([np.asarray(rec.x, dtype=np.float64),
                          np.asarray(rec.y, dtype=np.float64)], axis=1)
        else:
            raise InputError(f'{name}', 'no positions', 'has neither motor angles (theta_1, '
                             'theta_2) nor collar positions (x, y)')
        for key, a in arrays.items():
            a = np.asarray(a, dtype=np.float64)
            if a.shape != t.shape:
                raise InputError(f'{name}.{key}.shape', a.shape, f'must be {t.shape} like t')
            bad = ~np.isfinite(a)
            if bad.any():
                k = int(np.argmax(bad))
                raise InputError(f'{name}.{key}[{k}]', a[k], 'must be finite (NaN or Inf)')
        dt = np.diff(t)
        if not (dt > 0.0).all():
            k = int(np.argmax(~(dt > 0.0)))
            raise InputError(f'{name}.t[{k + 1}]', t[k + 1],
                             f'stamps must increase strictly (t[{k}] = {t[k]!r})')
        if t[-1] - t[0] < 1.0:
            raise InputError(f'{name} duration', t[-1] - t[0], 'must be at least 1 s')
        if np.ptp(q[:, 0]) == 0.0 and np.ptp(q[:, 1]) == 0.0:
            raise InputError(f'{name}', 'positions', 'nothing moved: every position sample is '
                             'the same, so no parameter can be fitted')
        self.source = rec.source
        self.t = t
        self.q = q
        self.v = np.stack([np.asarray(rec.v1, dtype=np.float64),
                           np.asarray(rec.v2, dtype=np.float64)], axis=1)
        self.step = float(np.median(dt))
        # Samples are compared with the simulation at (t - t0) / T grid steps.
        self.u = (t - t[0]) / self.step
        self.n_grid = int(math.ceil(self.u[-1] - 1e-6))
        self.split = int(np.searchsorted(t, t[0] + (1.0 - holdout) * (t[-1] - t[0])))
        self.split = min(max(self.split, 2), len(t))
        self.n_fit_grid = int(math.ceil(self.u[self.split - 1] - 1e-6))
        self.voltages(0)

    def voltages(self, delay_steps: int) -> None:
        """Set the grid voltages [V] (n_grid, 2): the recorded ones, held, delayed."""
        # In grid units, so that the float rounding of t0 + j T cannot shift a sample.
        grid_u = np.arange(self.n_grid, dtype=np.float64) - delay_steps
        k = np.searchsorted(self.u, grid_u + 1e-6, side='right') - 1
        self.grid_v = self.v[np.clip(k, 0, len(self.t) - 1)]
        self.delay_steps = delay_steps

    def grid_positions(self) -> np.ndarray:
        """Measured positions interpolated onto the grid [m], shape (n_grid + 1, 2)."""
        g = np.arange(self.n_grid + 1, dtype=np.float64)
        return np.stack([np.interp(g, self.u, self.q[:, 0]),
                         np.interp(g, self.u, self.q[:, 1])], axis=1)


def _simulate(p: CoreXYParams, volts: np.ndarray, x0: float, y0: float,
              dev: Optional[CoreXYDevice] = None) -> np.ndarray:
    """
    Simulate from rest at (x0, y0) under held voltages; return positions (n + 1, 2) [m].

    Uses the device's compiled ``run`` (one call costs about 0.15 ms plus 0.4 us a
    step, measured: bench/identify_fit.py's profile; an interpreted step is about
    20 us), so even a stretch of a few steps is one call; ``dev`` (a device with
    the parameters ``p``) is reused when given, which saves building one a stretch.
    """
    if not len(volts):
        return np.array([[x0, y0]], dtype=np.float64)
    if dev is None:
        dev = CoreXYDevice(p, x=x0, y=y0)
    else:
        dev.reset(x0, y0)
    traj = dev.run(volts)
    out = np.empty((len(volts) + 1, 2))
    out[0] = x0, y0
    out[1:, 0] = traj.x
    out[1:, 1] = traj.y
    return out


def _at_samples(grid_q: np.ndarray, u: np.ndarray) -> np.ndarray:
    g = np.arange(len(grid_q), dtype=np.float64)
    return np.stack([np.interp(u, g, grid_q[:, 0]), np.interp(u, g, grid_q[:, 1])], axis=1)


# -- parameter vectors ----------------------------------------------------------------


class _Space:
    """The free parameters as a vector scaled by their prior (unit ~ 1)."""

    def __init__(self, prior: CoreXYParams, free: Sequence[str]):
        self.prior = prior
        self.free = list(free)
        self.scale = np.array([abs(getattr(prior, n)) or 1.0 for n in free])

    def params(self, values: Dict[str, float], time_step: float) -> CoreXYParams:
        """Return the prior with ``values`` (kinetic coefficients above static lifted)."""
        d = self.prior.to_dict()
        d.update(values)
        for name in list(values):
            if name.endswith('_kinetic') and d[name] > d[name[:-7] + 'static']:
                if name[:-7] + 'static' in values:
                    d[name[:-7] + 'static'] = d[name]
                else:
                    d[name] = d[name[:-7] + 'static']
        d['time_step'] = time_step
        return CoreXYParams(**d)


def _static_caps(values: Dict[str, float], prior: CoreXYParams) -> np.ndarray:
    d = prior.to_dict()
    d.update(values)
    g = d['torque_constant'] / d['motor_resistance']
    return _combinations_dict(d)[7:11] * g


# -- stage 1: equation error ----------------------------------------------------------


def _noise_level(q: np.ndarray) -> float:
    # The third difference of a smooth motion sampled at 1 kHz is tiny next to white
    # noise's (std sigma sqrt(20)); its median absolute value is robust to the kinks.
    d3 = np.diff(q, n=3, axis=0)
    sigma = float(1.4826 * np.median(np.abs(d3)) / math.sqrt(20.0))
    # A clean simulated recording still shows its jerk there (about 1e-9 m at 1 kHz):
    # below 0.1 um the positions are taken as exact, so rests are exact constancy.
    return sigma if sigma > _EXACT_BELOW else 0.0


#: Position noise [m] below which a recording is treated as exact (see _noise_level).
_EXACT_BELOW = 1e-7


def _velocity(qg: np.ndarray, step: float, window: int) -> np.ndarray:
    signal = require('scipy.signal', 'identification')
    w = min(window, (len(qg) // 2) * 2 - 1)
    return signal.savgol_filter(qg, w, 3, deriv=1, delta=step, axis=0)


def _equation_error(preps: List[_Prepared], gain: float, prior_theta: np.ndarray,
                    noise: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Least-squares masses, damping and kinetic capacities from sliding windows.

    :returns: (theta = [M_11, M_22, |C|, k_x, k_y, k_u, k_w] [SI, torque units],
        the number of sliding windows per group x, y, u, w)
    """
    rows, rhs = [], []
    counts = np.zeros(4)
    for pr in preps:
        qg = pr.grid_positions()[:pr.n_fit_grid + 1]
        tau = pr.step
        window = 7 if noise < 1e-9 else 41
        h = 20
        if len(qg) < max(window, h) + 2:
            continue
        vel = _velocity(qg, tau, window)
        speed = np.abs(vel @ _DIRS.T)                   # (n, 4) group rates
        thresh = max(1e-6, 30.0 * noise / (tau * window ** 1.5))
        moving = speed > thresh                             # (n, 4) per group
        signs = np.sign(vel @ _DIRS.T)
        f = gain * np.stack([pr.grid_v[:, 0] + pr.grid_v[:, 1],
                             pr.grid_v[:, 0] - pr.grid_v[:, 1]], axis=1)[:pr.n_fit_grid]
        rate = np.abs(np.diff(qg, axis=0) @ _DIRS.T)      # (n - 1, 4) per step
        still = rate <= 1e-12 + 8.0 * noise
        half = window // 2
        # The velocity fit is biased next to a voltage step (the acceleration jumps):
        # window ends keep half a filter window away from every change of the input.
        # A ramp's or a sweep's small steps (under 2 % of the push) bias it little and
        # are where a machine with a dead zone far beyond the prior's slides at all.
        jump = np.abs(np.diff(f, axis=0)).max(axis=1)
        big = jump > 0.02 * np.maximum(np.abs(f[1:]).max(axis=1), 0.05)
        change = np.concatenate([[0], np.cumsum(big)])
        for k in range(half, len(qg) - h - half - 1, h // 2):
            seg = slice(k, k + h + 1)
            if change[min(k + h + half, len(change) - 1)] != change[max(k - half, 0)]:
                continue
            slides = moving[seg].all(axis=0)
            stuck = still[k:k + h].all(axis=0)
            if slides.all():
                held = None
            elif stuck.sum() == 1 and slides[~stuck].all():
                held = int(np.argmax(stuck))     # one group stuck: the collar on its line
            else:
                continue
            s = signs[k].copy()
            free_groups = slides if held is None else ~stuck
            if not (signs[seg][:, free_groups] == s[free_groups]).all():
                continue
            if held is not None:
                s[held] = 0.0                    # its force is the unknown holding force
            dv = vel[k + h] - vel[k]
            dq = qg[k + h] - qg[k]
            impulse = f[k:k + h].sum(axis=0) * tau
            dur = h * tau
            # x row: M_11 dv_x + |C| dq_x + dur (k_x s_x + k_u s_u + k_w s_w) = impulse_x
            xrow = np.array([dv[0], 0.0, dq[0], dur * s[0], 0.0, dur * s[2], dur * s[3]])
            yrow = np.array([0.0, dv[1], dq[1], 0.0, dur * s[1], dur * s[2], -dur * s[3]])
            if held is None:
                rows += [xrow, yrow]
                rhs += [impulse[0], impulse[1]]
                counts += 1
            else:
                # Along the line (perpendicular to the stuck group's direction) the
                # holding force does no work: the projected equation is exact.
                e = _NORMALS[held] / np.linalg.norm(_NORMALS[held])
                rows.append(e[0] * xrow + e[1] * yrow)
                rhs.append(float(e @ impulse))
                counts += free_groups
    a = np.array(rows).reshape(-1, 7)
    b = np.array(rhs)
    # A weak pull to the prior (relative 1e-3 of the data's weight per row) keeps a
    # column the data never excite at its prior value instead of at an arbitrary one.
    scale = np.abs(prior_theta)
    weight = 1e-3 * math.sqrt(max(len(b), 1)) * (np.abs(a).max() if len(b) else 1.0)
    a_reg = np.vstack([a * scale, weight * np.eye(7)]) if len(b) else weight * np.eye(7)
    b_reg = np.concatenate([b, weight * np.ones(7)]) if len(b) else weight * np.ones(7)
    z, *_ = np.linalg.lstsq(a_reg, b_reg, rcond=None)
    theta = np.maximum(z, 1e-6) * scale
    return theta, counts


def _first_stage(preps: List[_Prepared], gain: float, prior_theta: np.ndarray,
                 noise: float, say) -> Tuple[np.ndarray, np.ndarray, Dict[str, object]]:
    """
    Masses, damping and kinetic capacities [torque units] from the data alone.

    On exact positions sampled once per step, the zoh recurrence
    (:func:`~corexy_sim.identify.recurrence.recurrence_fit`) gives them to
    rounding.  On noisy ones, the equation error on smoothed velocities
    (:func:`_equation_error`) starts the window fit
    (:func:`~corexy_sim.identify.recurrence.window_fit`: the zoh solution over
    short sliding windows, each window's start state projected out), which is
    unbiased under white position noise and says how well it knows them.
    Irregular stamps or too few sliding steps leave the equation error alone.

    :returns: (theta = [M_11, M_22, |C|, k_x, k_y, k_u, k_w], rows per group x, y,
        u, w, {'kind': 'exact' | 'windows' | 'equation', and for 'windows' 'jac'
        (the window residuals' Jacobian in the seven combinations over g) and
        'sigma2' [m^2]})
    """
    regular = all(np.allclose(np.diff(pr.u), 1.0, rtol=0.0, atol=1e-6) for pr in preps)
    stretches = [(pr.q[:pr.n_fit_grid + 1], pr.grid_v[:pr.n_fit_grid]) for pr in preps]
    if noise == 0.0 and regular:
        theta, counts, info = recurrence_fit(stretches, preps[0].step, prior_theta / gain)
        exact = bool(info['relative'] < 1e-6 and info['rank'] == 7 and (counts > 0).all())
        say(f'recurrence: {info["rows"]} step pairs, residual {info["rms_m"]:.3g} m '
            f'({info["relative"]:.3g} of the second differences): '
            + ('exact' if exact else 'not exact, the equation error instead'))
        if exact:
            return theta * gain, counts, {'kind': 'exact'}
    theta, counts = _equation_error(preps, gain, prior_theta, noise)
    if noise > 0.0 and regular:
        got, wcounts, info = window_fit(stretches, preps[0].step, theta / gain, noise)
        ok = info['rank'] == 7 and (wcounts > 0).all() and np.all(got > 0.0)
        verdict = 'used' if ok else 'not determined, the equation error instead'
        say(f'windows: {info["windows"]} sliding windows, residual {info["rms_m"]:.3g} m '
            f'against noise {noise:.3g} m: {verdict}')
        if ok:
            return got * gain, wcounts, {'kind': 'windows', 'jac': info['jac'],
                                         'sigma2': info['sigma2']}
    return theta, counts, {'kind': 'equation'}


# -- stage 2: breakaway brackets ------------------------------------------------------


def _brackets(preps: List[_Prepared], gain: float, noise: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Bound each facet support S_d [N m] from rest steps (below) and breakaways (above).

    A step held at rest under a push F proves F inside the holding octagon:
    |n_d . F| <= S_d for every facet d (the lower bounds).  A breakaway from rest
    proves F outside it, |n_d . F| > S_d for *some* d, which bounds one facet only
    when every other facet e is excluded by a proved lower bound (|n_e . F| <=
    S_e): then d is the facet crossed and S_d < |n_d . F| for certain.  The
    direction the collar then moves does not tell the facet (the slide that
    follows is decided with the kinetic capacities), so it is not used.

    :returns: (lower (4,), upper (4,)); 0 or inf where the data give no bound
    """
    lower = np.zeros(4)
    upper = np.full(4, np.inf)
    events = []
    for pr in preps:
        q = pr.q[:pr.split]
        if len(q) < 4:
            continue
        f = gain * np.stack([pr.grid_v[:, 0] + pr.grid_v[:, 1],
                             pr.grid_v[:, 0] - pr.grid_v[:, 1]], axis=1)
        idx = np.clip(np.round(pr.u[:pr.split]).astype(int), 0, len(f) - 1)
        f = f[idx]                                          # push held from each sample
        if noise > 0.0:
            lo_, ev_ = _noisy_rests(q, np.abs(f @ _NORMALS.T), noise)
            lower = np.maximum(lower, lo_)
            events += ev_
            continue
        tol = 1e-12 + 6.0 * noise
        step = np.abs(np.diff(q, axis=0)).max(axis=1)       # (n - 1,)
        still = step <= tol
        # At rest at sample k: still over the interval before k and the one after.
        rest_before = np.concatenate([[True], still[:-1]])  # interval k-1 -> k still
        held = still & rest_before                          # k-1 -> k -> k+1 all still
        proj = np.abs(f[:-1] @ _NORMALS.T)                  # (n - 1, 4)
        if held.any():
            lower = np.maximum(lower, proj[held].max(axis=0))
        for k in np.nonzero(~still & rest_before)[0]:
            ahead = min(k + 6, len(q) - 1)
            if np.abs(q[ahead] - q[k]).max() > 10.0 * tol:
                events.append(proj[k])
    for pk in events:
        crossed = pk > lower
        if crossed.sum() == 1:
            d = int(np.argmax(crossed))
            upper[d] = min(upper[d], pk[d])
    return lower, upper


def _noisy_rests(q: np.ndarray, proj: np.ndarray, noise: float,
                 w: int = 50) -> Tuple[np.ndarray, List[np.ndarray]]:
    """
    Return (lower bounds (4,), breakaway pushes) from noisy positions.

    One step of a slowly creeping collar is within the noise, so rest is read over
    windows of ``w`` samples (spread within 8 noise levels, as for the stretches'
    rests): a sample is held if every window holding it is still, and only the
    samples well before a rest's end give lower bounds (a slow breakaway
    stays inside the band for a while: 4 w).  A breakaway (the collar leaves the band
    for good) proves the push outside the octagon at some sample within ``w`` of the
    rest's end: the facet-wise largest projection over them is a certain upper
    bound for the facet the others' lower bounds leave open.  ``proj`` is (n, 4),
    the push's |n_d . F| per sample.
    """
    n = len(q)
    if n < 3 * w:
        return np.zeros(4), []
    tol = 1e-12 + 8.0 * noise
    # Measured on the bench's noisy cases: with w samples of margin a slow breakaway
    # still lifted a lower bound 0.5 % above the truth; 4 w did not.
    margin = 4 * w
    win = np.lib.stride_tricks.sliding_window_view(q, w, axis=0)     # (n - w + 1, 2, w)
    still = (win.max(axis=2) - win.min(axis=2)).max(axis=1) <= tol
    bad = np.concatenate([[0], np.cumsum(~still)])
    k = np.arange(n)
    first = np.clip(k - w + 1, 0, len(still))
    last = np.clip(k + 1, 0, len(still))
    held = (bad[last] - bad[first] == 0) & (last > first)
    # A slip inside the noise band hides when the push drops right after it (a ramp
    # piece's top): a push counts only if none of the next ``w`` is weaker.
    size = np.abs(proj).max(axis=1)
    ahead_min = np.full(n, -np.inf)
    if n > w:
        ahead_min[:n - w] = np.lib.stride_tricks.sliding_window_view(
            size[1:], w).min(axis=1)[:n - w]
    steady = ahead_min >= size * (1.0 - 1e-12)
    lower = np.zeros(4)
    events = []
    j = 0
    while j < n:
        if not held[j]:
            j += 1
            continue
        e = j
        while e + 1 < n and held[e + 1]:
            e += 1
        if e - j >= margin:
            ks = np.arange(j, e - margin + 1)
            ks = ks[steady[ks]]
            if len(ks):
                lower = np.maximum(lower, proj[ks].max(axis=0))
        ahead = min(e + 3 * w, n - 1)
        if e + w < n and np.abs(q[ahead] - q[e]).max() > 3.0 * tol:
            events.append(proj[max(e - w, 0):e + w + 1].max(axis=0))
        j = e + 1
    return lower, events


def _line_brackets(preps: List[_Prepared], gain: float, kinetic: np.ndarray,
                   noise: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Bound the static capacities c_x and c_y [N m] from slides along the other axis.

    While the collar slides along y with the x group stuck, that group holds
    |s (k_u - k_w) - F_x| (s the sign of the y motion; the zoh solver's line
    mode, independent of the speed), so every step that keeps x stuck bounds
    c_x from below and the step where x breaks free bounds it from above; the
    same for y during slides along x.  Needs the kinetic capacities; exact
    positions only (noise-free recordings), else no bound.

    :returns: (lower (2,), upper (2,)) for (c_x, c_y)
    """
    lower = np.zeros(2)
    upper = np.full(2, np.inf)
    if noise > 1e-9:
        return lower, upper
    ku_kw = kinetic[2] - kinetic[3]
    for pr in preps:
        q = pr.q[:pr.split]
        if len(q) < 4:
            continue
        idx = np.clip(np.round(pr.u[:pr.split]).astype(int), 0, len(pr.grid_v) - 1)
        v = pr.grid_v[idx]
        f = gain * np.stack([v[:, 0] + v[:, 1], v[:, 0] - v[:, 1]], axis=1)[:-1]
        dq = np.diff(q, axis=0)
        tol = 1e-12
        for a in (0, 1):                     # a: the stuck axis (group x or y)
            o = 1 - a
            stuck = np.abs(dq[:, a]) <= tol
            moving = np.abs(dq[:, o]) > tol
            # In the line mode at the step's start: the step before was a slide along o.
            prev = np.concatenate([[False], stuck[:-1] & moving[:-1]])
            sign = np.sign(np.concatenate([[0.0], dq[:-1, o]]))
            hold = np.abs(sign * ku_kw - f[:, a])
            keep = prev & stuck & moving & (sign == np.sign(dq[:, o]))
            if keep.any():
                lower[a] = max(lower[a], hold[keep].max())
            free = prev & ~stuck & moving & (sign == np.sign(dq[:, o]))
            if free.any():
                upper[a] = min(upper[a], hold[free].min())
    return lower, upper


# -- the fit --------------------------------------------------------------------------


def _rest_starts(q: np.ndarray, noise: float) -> np.ndarray:
    """
    Sample indices where the measured collar comes to rest (the start of each rest run).

    A run is at least ``m`` samples whose positions stay within the noise band (exactly
    constant for noise-free data); the collar is at rest from its first sample on.
    """
    w = 2 if noise < 1e-9 else 25
    tol = 1e-12 + 8.0 * noise
    if len(q) < w + 1:
        return np.zeros(0, dtype=int)
    lib = np.lib.stride_tricks.sliding_window_view(q, w, axis=0)   # (n - w + 1, 2, w)
    spread = (lib.max(axis=2) - lib.min(axis=2)).max(axis=1)
    still = spread <= tol
    m = 3 if noise < 1e-9 else 1
    starts = []
    k = 0
    n = len(still)
    while k < n:
        if still[k]:
            j = k
            while j < n and still[j]:
                j += 1
            if j - k >= m:
                starts.append(k)
            k = j
        else:
            k += 1
    return np.array(starts, dtype=int)


class _Problem:
    """
    The output-error problem: recordings cut where the collar rests, the free space.

    Where the measured collar is at rest, its future depends only on its position
    and the voltages from then on, so the fit simulates each stretch from one rest
    to the next from the measured rest position (multiple shooting at rests):
    an error in one stretch does not carry into the next, which keeps the cost
    close to quadratic far from the optimum.  The report's fit is the free run.
    """

    def __init__(self, preps: List[_Prepared], space: _Space, time_step: float, noise: float):
        self.preps = preps
        self.space = space
        self.time_step = time_step
        self.noise = noise
        self.sims = 0
        self.start = [tuple(pr.q[0]) for pr in preps]
        self.segments = []
        for pr in preps:
            starts = _rest_starts(pr.q[:pr.split], noise)
            cuts = sorted(set([0] + [int(a) for a in starts if a > 0]))
            segs = []
            for i, a in enumerate(cuts):
                b = cuts[i + 1] if i + 1 < len(cuts) else pr.split
                if b - a < 2:
                    continue
                # The rest position: the mean over the rest run (noise averages out).
                if a > 0:
                    w = 2 if noise < 1e-9 else 25
                    x0, y0 = pr.q[a:a + w].mean(axis=0)
                else:
                    x0, y0 = pr.q[0]
                segs.append((a, b, float(x0), float(y0)))
            self.segments.append(segs)

    def predict_segments(self, values: Dict[str, float]) -> List[np.ndarray]:
        """Positions at the fit samples, each stretch simulated from its measured rest."""
        p = self.space.params(values, self.time_step)
        dev = CoreXYDevice(p)
        out = []
        for pr, segs in zip(self.preps, self.segments):
            sim = np.empty((pr.split, 2))
            for a, b, x0, y0 in segs:
                ja = int(round(pr.u[a]))
                jb = int(math.ceil(pr.u[b - 1] - 1e-6))
                grid = _simulate(p, pr.grid_v[ja:jb], x0, y0, dev)
                sim[a:b] = _at_samples(grid, pr.u[a:b] - ja)
            # The first stretch starts at an unknown position: its mean offset.
            if segs and segs[0][0] == 0 and math.isinf(p.x_max - p.x_min) \
                    and math.isinf(p.y_max - p.y_min):
                a, b = segs[0][0], segs[0][1]
                sim[a:b] += (pr.q[a:b] - sim[a:b]).mean(axis=0)
            self.sims += 1
            out.append(sim)
        return out

    def predict(self, values: Dict[str, float], full: bool = False) -> List[np.ndarray]:
        """Positions at the samples (fit part, or all) of the free run, start projected."""
        p = self.space.params(values, self.time_step)
        out = []
        for i, pr in enumerate(self.preps):
            n = pr.n_grid if full else pr.n_fit_grid
            m = len(pr.t) if full else pr.split
            x0, y0 = self.start[i]
            grid = _simulate(p, pr.grid_v[:n], x0, y0)
            self.sims += 1
            sim = _at_samples(grid, pr.u[:m])
            # The motion is the same from any start (no travel limit is reached), so the
            # best start is the mean offset on the fitting part: projected out exactly.
            off = (pr.q[:pr.split] - sim[:pr.split]).mean(axis=0)
            if math.isinf(p.x_max - p.x_min) and math.isinf(p.y_max - p.y_min):
                sim = sim + off
                self.start[i] = (x0 + off[0], y0 + off[1])
            out.append(sim)
        return out

    def residuals(self, values: Dict[str, float]) -> np.ndarray:
        """Stacked measured minus simulated positions on the fitting parts [m]."""
        sims = self.predict_segments(values)
        return np.concatenate([(pr.q[:pr.split] - s).ravel() for pr, s in zip(self.preps, sims)])


def _fit_smooth(problem: _Problem, values: Dict[str, float], names: List[str],
                max_sims: int, progress: Callable[[str], None]):
    optimize = require('scipy.optimize', 'identification')
    if not names:
        return values, None
    space = problem.space
    scale = np.array([space.scale[space.free.index(n)] for n in names])
    z0 = np.array([values[n] for n in names]) / scale
    base = dict(values)

    def fun(z):
        trial = dict(base)
        trial.update({n: float(v) for n, v in zip(names, z * scale)})
        return problem.residuals(trial)

    # Bounded away from 0 by a thousandth of the prior: at 0 a finite-difference
    # step would not move the simulation, and the parameter would stay there.
    lower = np.full(len(names), 1e-3)
    z = np.maximum(z0, 2e-3)
    budget = max(3, max_sims // (len(names) + 1))
    # A stretch whose breakaway falls a step off (a static coefficient still inside its
    # bracket) is an outlier: a robust loss keeps it from biasing the rest.  Far from
    # the optimum everything would be an outlier, so the loss's scale comes down in
    # two passes: 0.1 mm first, then the noise level.
    for loss, f_scale, share in (('soft_l1', 1e-4, 0.4), ('cauchy',
                                                          max(3.0 * problem.noise, 1e-7), 0.6)):
        res = optimize.least_squares(fun, z, jac='2-point', bounds=(lower, np.inf),
                                     method='trf', x_scale='jac', diff_step=1e-7, ftol=1e-12,
                                     xtol=1e-12, gtol=1e-12, loss=loss, f_scale=f_scale,
                                     max_nfev=max(3, int(share * budget)))
        z = res.x
    out = dict(base)
    out.update({n: float(v) for n, v in zip(names, res.x * scale)})
    progress(f'output error: cost {2 * res.cost:.6g} m^2 after {res.nfev} evaluations')
    return out, (res, scale)


def _window_jacobian(space: _Space, values: Dict[str, float], names: List[str],
                     stage: Dict[str, object]):
    """
    Return (an object with ``jac`` and ``sigma2``, the scale) from the window fit.

    The window residuals' Jacobian in the seven combinations times the combinations'
    Jacobian in the scaled free parameters (central differences: they are rational
    in every parameter), so the standard errors are the window fit's.
    """
    if not names:
        return None
    scale = np.array([space.scale[space.free.index(n)] for n in names])
    d = space.prior.to_dict()
    d.update(values)
    dmap = np.zeros((7, len(names)))
    for j, n in enumerate(names):
        h = 1e-6 * max(abs(values[n]), 1e-3 * scale[j])
        up, down = dict(d), dict(d)
        up[n], down[n] = d[n] + h, d[n] - h
        dmap[:, j] = ((_combinations_dict(up) - _combinations_dict(down))[:7]
                      / (2.0 * h) * scale[j])

    class _Jac:
        pass
    out = _Jac()
    out.jac = np.asarray(stage['jac']) @ dmap
    out.sigma2 = float(stage['sigma2'])
    return out, scale


#: Relative standard error floor of the smooth parameters from the exact recurrence.
_EXACT_FLOOR = 1e-9


def _jacobian_at(problem: _Problem, values: Dict[str, float], names: List[str]):
    """
    Return (an object with ``jac``, the scale) as :func:`_fit_smooth` does, at ``values``.

    Forward differences of the segmented residuals in the scaled parameters (step
    1e-7 relative, as the fit's own), for the standard errors; no step is taken.
    """
    if not names:
        return None
    space = problem.space
    scale = np.array([space.scale[space.free.index(n)] for n in names])
    base = problem.residuals(values)
    jac = np.empty((len(base), len(names)))
    for j, n in enumerate(names):
        h = 1e-7 * max(abs(values[n]), 1e-3 * scale[j])
        trial = dict(values)
        trial[n] = values[n] + h
        jac[:, j] = (problem.residuals(trial) - base) / (h / scale[j])

    class _Jac:
        pass
    out = _Jac()
    out.jac = jac
    out.floor = _EXACT_FLOOR
    return out, scale


def identify(recordings: Sequence[Recording], prior: CoreXYParams,
             free: Sequence[str] = DEFAULT_FREE, *, delay: Union[float, str] = 0.0,
             holdout: float = 0.25, progress: Optional[Callable[[str], None]] = None,
             max_simulations: int = 400) -> IdentificationResult:
    """
    Fit the free parameters to recordings of one machine (the module's four stages).

    The start state of each recording is estimated (at rest at an unknown
    position); the parameters not free keep the prior's values.

    :param recordings: one or more :class:`~corexy_sim.identify.recording.Recording`
    :param prior: the parameters the fit starts from (Table 1 will do)
    :param free: names of the parameters to fit (default :data:`DEFAULT_FREE`)
    :param delay: the transport delay from command to motion [s], >= 0, or
        ``'auto'`` to estimate it (in whole time steps, up to 0.1 s)
    :param holdout: share of each recording, at its end, kept out of the fit to
        judge it (0 <= holdout <= 0.5)
    :param progress: called with a line per stage (default: nothing)
    :param max_simulations: bound on the simulations of the output-error stage
    :raises InputError: on a bad recording, a bad option or an unidentifiable free set
    """
    import time
    clock = time.perf_counter()
    say = progress or (lambda line: None)
    if not isinstance(prior, CoreXYParams):
        raise InputError('prior', prior, 'must be a CoreXYParams')
    free = list(free)
    check_free_set(free, prior)
    if isinstance(recordings, Recording) or not isinstance(recordings, Sequence) \
            or not recordings:
        raise InputError('recordings', recordings, 'must be a non-empty sequence of Recording')
    if isinstance(holdout, bool) or not isinstance(holdout, (int, float)) \
            or not 0.0 <= holdout <= 0.5:
        raise InputError('holdout', holdout, 'must be a number in [0, 0.5]')
    if not (delay == 'auto' or (isinstance(delay, (int, float)) and not isinstance(delay, bool)
                                and math.isfinite(delay) and delay >= 0.0)):
        raise InputError('delay', delay, "must be a number >= 0 [s] or 'auto'")
    preps = [_Prepared(rec, i, float(holdout), prior.pulley_radius)
             for i, rec in enumerate(recordings)]
    step = preps[0].step
    for pr in preps[1:]:
        if abs(pr.step - step) > 1e-6 * step:
            raise InputError('recordings', pr.source, f'sample interval {pr.step!r} s differs '
                             f"from the first recording's {step!r} s")
    noise = float(np.median([_noise_level(pr.q) for pr in preps]))
    gain = input_gain(prior)
    space = _Space(prior, free)
    prior_combo = _combinations_dict(prior.to_dict()) * gain
    say(f'{len(preps)} recording(s), time step {step * 1e3:.6g} ms, position noise about '
        f'{noise * 1e6:.3g} um')

    # Transport delay: whole steps, chosen by the equation error's residual.
    if delay == 'auto':
        # Candidates on a coarse ladder, then the neighbours of the best: each judged by
        # the output error of the data-only start (stages 1 and 2) at that delay.
        cache: Dict[int, float] = {}

        def judge(d: int) -> float:
            if d not in cache:
                for pr in preps:
                    pr.voltages(d)
                th, cn = _equation_error(preps, gain, prior_combo[:7], noise)
                lo_, up_ = _brackets(preps, gain, noise)
                start = _start_from_combinations(space, th, lo_, up_, cn, gain)
                r = _Problem(preps, space, step, noise).residuals(start)
                cache[d] = float(r @ r)
            return cache[d]

        top = int(round(0.1 / step))
        ladder = sorted({min(top, int(round(x))) for x in
                         [0, 1, 2, 3, 5, 8, 12, 18, 27, 40, 60, 100] if x <= top})
        best_d = min(ladder, key=judge)
        for d in range(max(best_d - 6, 0), min(best_d + 7, top + 1)):
            judge(d)
        delay_steps = min(cache, key=cache.get)
        say(f'transport delay: {delay_steps} steps ({delay_steps * step * 1e3:.4g} ms)')
    else:
        delay_steps = int(round(float(delay) / step))
    for pr in preps:
        pr.voltages(delay_steps)

    # Stage 1 and 2: a start from the data alone.
    theta, counts, stage = _first_stage(preps, gain, prior_combo[:7], noise, say)
    lower, upper = _brackets(preps, gain, noise)
    say(f'first stage: {int(counts[0])} sliding windows; masses {theta[0]:.5g}, '
        f'{theta[1]:.5g} kg m, damping {theta[2]:.5g} N s')
    start_values = _start_from_combinations(space, theta, lower, upper, counts, gain)
    exact = stage['kind'] != 'equation' and _reproduces(prior, start_values, theta, gain, say)
    problem = _Problem(preps, space, step, noise)
    smooth = [n for n in free if n not in STATIC_NAMES]
    statics = [n for n in free if n in STATIC_NAMES]
    values, fit, rows, bounds, notes = _output_error(problem, start_values, smooth, statics,
                                                     lower, upper, exact, max_simulations,
                                                     say, stage)
    hard = int(sum(1 for d in range(4) if lower[d] > 0.0 and math.isfinite(upper[d])
                   and upper[d] >= lower[d]))
    if noise > 0.0:
        # Under noise the output-error searches' sets are not 95 % intervals (measured on
        # the bench's noisy cases: 0.01-0.1 % wide and 2-25 % off the truth, the cost
        # being piecewise constant and carrying every other event's misfit); the
        # breakaway brackets, the one-sided ones included, are certain: the interval
        # is theirs alone.
        rows, bounds, hard = _certain_rows(lower, upper)
    static_ci = _static_intervals(problem, values, statics, rows, bounds, hard, notes)
    return _finish(problem, values, fit, smooth, statics, static_ci, notes, counts,
                   lower, upper, delay_steps * step, time.perf_counter() - clock, say)


def _reproduces(prior: CoreXYParams, values: Dict[str, float], theta: np.ndarray,
                gain: float, say) -> bool:
    """
    Return whether the start reproduces the exact first stage's seven combinations.

    With the fixed parameters at the prior's values; a fixed parameter that is not
    the machine's leaves a compromise, which the output error must settle.
    """
    d = prior.to_dict()
    d.update(values)
    got = _combinations_dict(d)[:7] * gain
    gap = float(np.max(np.abs(got - theta) / np.abs(theta)))
    if gap >= 1e-7:
        say(f'first stage: the free parameters miss the combinations by {gap:.3g} '
            '(relative): the output error decides')
    return gap < 1e-7


def _output_error(problem: _Problem, start: Dict[str, float], smooth: List[str],
                  statics: List[str], lower: np.ndarray, upper: np.ndarray, exact: bool,
                  max_simulations: int, say, stage: Optional[Dict[str, object]] = None):
    """
    Stages 3 and 4: the statics placed in their intervals, the smooth ones fitted.

    With ``exact`` (the first stage's combinations reproduced by the free
    parameters) the smooth parameters stay; their uncertainty comes from the
    output error's Jacobian (exact recurrence) or from the window fit's own
    (``stage['kind'] == 'windows'``: its Jacobian and residual variance).

    :returns: (values, the fit's (result, scale) for the Jacobian, the statics'
        constraint rows, their intervals, notes)
    """
    sigma2 = max(problem.noise, 1e-9) ** 2
    if exact:
        # The smooth parameters are exact already (rounding): an output-error fit could
        # only walk away from them (the stretches whose breakaway falls a step off while
        # the statics are inside their brackets pull on it; measured on bench case 0:
        # from 1e-12 to 4e-8 relative in 27 evaluations), so it gives only their
        # Jacobian, for the standard errors.
        values, rows, bounds, notes = _refine_statics(problem, start, statics, lower,
                                                      upper, sigma2, say, search_loose=True)
        if stage is not None and stage['kind'] == 'windows':
            say('output error: the smooth parameters kept from the window fit')
            fit = _window_jacobian(problem.space, values, smooth, stage)
        else:
            say('output error: the smooth parameters kept from the exact first stage')
            fit = _jacobian_at(problem, values, smooth)
        return values, fit, rows, bounds, notes
    values, rows, bounds, notes = _refine_statics(problem, start, statics, lower, upper,
                                                  sigma2, say)
    values, fit = _fit_smooth(problem, values, smooth, max_simulations, say)
    if statics and smooth:
        # The line brackets and any search used the start's kinetic values: again.
        values, rows, bounds, notes = _refine_statics(problem, values, statics, lower, upper,
                                                      sigma2, say, search_loose=True)
        values, fit = _fit_smooth(problem, values, smooth, max_simulations // 4, say)
    return values, fit, rows, bounds, notes


def _caps_from_brackets(kin: np.ndarray, guess: np.ndarray, lower: np.ndarray,
                        upper: np.ndarray) -> np.ndarray:
    """
    Return static capacities (x, y, u, w) [N m] through the bracketed facets' middles.

    The bracketed supports are met (heavily weighted rows); the directions they leave
    open (a facet without a breakaway) take the capacities of ``guess`` (the kinetic
    ones times the prior's static-to-kinetic ratio): a guess of a capacity, not of a
    support, since inverting a guessed support through the 4x4 map would spread its
    error over every capacity.  Capacities stay >= the kinetic ones.
    """
    optimize = require('scipy.optimize', 'identification')
    rows, rhs = [], []
    scale = max(float(np.max(guess)), 1e-12)
    for d in range(4):
        lo, hi = lower[d], upper[d]
        if math.isfinite(hi) and lo > 0.0:
            rows.append(1e3 * _FACETS[d] / scale)
            rhs.append(1e3 * 0.5 * (lo + hi) / scale)
    rows += list(np.eye(4) / scale)
    rhs += list(guess / scale)
    hi_bound = np.maximum(np.full(4, np.inf), kin)
    res = optimize.lsq_linear(np.array(rows), np.array(rhs), bounds=(kin, hi_bound + 1e-300))
    caps = np.maximum(res.x, kin)
    # A facet known from below only: its support at least that bound.
    for d in range(4):
        if lower[d] > 0.0 and not math.isfinite(upper[d]) and _FACETS[d] @ caps < lower[d]:
            caps = caps * (1.001 * lower[d] / max(_FACETS[d] @ caps, 1e-300))
    return caps


def _start_from_combinations(space: _Space, theta: np.ndarray, lower: np.ndarray,
                             upper: np.ndarray, counts: np.ndarray,
                             gain: float) -> Dict[str, float]:
    """Map the estimated combinations back to the free parameters (a small fit)."""
    optimize = require('scipy.optimize', 'identification')
    prior = space.prior
    prior_combo = _combinations_dict(prior.to_dict()) * gain
    kin = theta[3:7]
    # Static supports: the bracket's middle, or where only one side is known, the
    # prior's static-to-kinetic ratio applied to the fitted kinetic capacities.
    ratio = np.where(prior_combo[3:7] > 0, prior_combo[7:11] / np.maximum(prior_combo[3:7],
                                                                          1e-300), 2.0)
    caps_static = _caps_from_brackets(kin, kin * ratio, lower, upper)
    target = np.concatenate([theta, caps_static])
    free = space.free
    # Two small fits: the smooth parameters to the seven smooth combinations, then the
    # static coefficients to the static capacities with the smooth ones fixed (kept at
    # or above their kinetic partners).  One joint fit would let a poorly bracketed
    # static capacity drag its kinetic partner through the static >= kinetic rule.
    d = prior.to_dict()
    w = np.ones(11)
    w[3:7] = np.where(counts > 0, 1.0, 1e-3)
    for names, rows in (([n for n in free if n not in STATIC_NAMES], slice(0, 7)),
                        ([n for n in free if n in STATIC_NAMES], slice(7, 11))):
        if not names:
            continue
        sc = np.array([space.scale[free.index(n)] for n in names])
        x0 = np.array([getattr(prior, n) for n in names]) / sc
        base = dict(d)
        lower = np.zeros(len(names))
        if rows.start == 7:
            lower = np.array([base[n[:-6] + 'kinetic'] for n in names]) / sc

        def fun(z, names=names, sc=sc, base=base, rows=rows, x0=x0):
            trial = dict(base)
            trial.update({n: float(v) for n, v in zip(names, z * sc)})
            c = _combinations_dict(trial) * trial['torque_constant'] / trial['motor_resistance']
            res = ((c - target) / np.maximum(np.abs(target), 1e-12) * w)[rows]
            # Combinations without data (a group that never slid) pull weakly to the prior.
            return np.concatenate([res, 1e-9 * (z - x0)])

        z0 = np.maximum(x0, lower)
        res = optimize.least_squares(fun, z0, bounds=(lower, np.inf), method='trf',
                                     xtol=1e-15, ftol=1e-15, gtol=1e-15)
        # A value driven to its bound (a small share of a combination that the others'
        # errors swallow) would start the output error where its derivative vanishes:
        # start it at the prior instead.
        z = res.x if rows.start == 7 else np.where(res.x < 0.02, 1.0, res.x)
        d.update({n: float(v) for n, v in zip(names, z * sc)})
    for n in free:
        _relax_pairs(d, n)
    return {n: d[n] for n in free}


class _Statics:
    """The free static coefficients seen through the four facet supports S_d [N m]."""

    def __init__(self, problem: _Problem, values: Dict[str, float], statics: List[str]):
        self.problem = problem
        self.statics = statics
        prior = problem.space.prior
        base = _static_caps(values, prior)
        # Capacities are linear in the static coefficients: d S / d mu_s, exactly.
        jac = np.zeros((4, len(statics)))
        for j, n in enumerate(statics):
            trial = dict(values)
            h = 1e-3 * problem.space.scale[problem.space.free.index(n)]
            trial[n] = values[n] + h
            jac[:, j] = (_static_caps(trial, prior) - base) / h
        self.dsupport = _FACETS @ jac
        self.pinv = np.linalg.pinv(self.dsupport)
        # Supports the free statics can move (a fixed coefficient's facet may not move).
        self.movable = np.abs(self.dsupport).max(axis=1) > 1e-12 if statics else np.zeros(4, bool)

    def supports(self, values: Dict[str, float]) -> np.ndarray:
        """Return the four supports S_d [N m] of a value set."""
        return _FACETS @ _static_caps(values, self.problem.space.prior)

    def with_supports(self, values: Dict[str, float], target: np.ndarray) -> Dict[str, float]:
        """Return ``values`` with the statics moved (least squares) to give ``target``."""
        out = dict(values)
        delta = self.pinv @ (target - self.supports(values))
        for j, n in enumerate(self.statics):
            out[n] = max(values[n] + float(delta[j]), 0.0)
            kin = n[:-6] + 'kinetic'
            out[n] = max(out[n], out.get(kin, getattr(self.problem.space.prior, kin)))
        return out


def _profile(problem: _Problem, make: Callable[[float], Dict[str, float]], lo: float,
             hi: float, sigma2: float, geometric: bool = True) -> Tuple[float, float, float]:
    """
    Search a scalar on the output-error cost inside [lo, hi]: ``make(t)`` gives the values.

    The cost is piecewise constant in a static coefficient (breakaways move by whole
    steps), so this is a grid followed by a bracketing search, not a derivative method.

    :returns: (best t, low and high end of the set within the 95 % threshold)
    """
    cache: Dict[float, float] = {}

    def cost(x):
        if x not in cache:
            r = problem.residuals(make(x))
            cache[x] = float(r @ r)
        return cache[x]

    grid = list(np.geomspace(lo, hi, 9) if geometric else np.linspace(lo, hi, 9))
    costs = [cost(x) for x in grid]
    k = int(np.argmin(costs))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    # Golden-section on the bracket around the best grid point.
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(10):
        c1 = b - ratio * (b - a)
        c2 = a + ratio * (b - a)
        if cost(c1) <= cost(c2):
            b = c2
        else:
            a = c1
    best = min(cache, key=cache.get)
    limit = cache[best] * (1.0 + 1e-9) + _CHI2_95 * sigma2
    inside = sorted(x for x, c in cache.items() if c <= limit)
    # The set's ends: bisect toward the nearest points known to be outside.
    ends = []
    for edge, sign in ((inside[0], -1), (inside[-1], 1)):
        outs = [x for x, c in cache.items() if c > limit and (x - edge) * sign > 0]
        if not outs:
            ends.append(lo if sign < 0 else hi)
            continue
        inner, outer = edge, min(outs, key=lambda x: abs(x - edge))
        for _ in range(6):
            mid = 0.5 * (inner + outer)
            if cost(mid) <= limit:
                inner = mid
            else:
                outer = mid
        ends.append(0.5 * (inner + outer))
    mid = 0.5 * (ends[0] + ends[1])
    if cost(mid) > limit:
        mid = best
    return mid, ends[0], ends[1]


def _refine_statics(problem: _Problem, values: Dict[str, float], statics: List[str],
                    lower: np.ndarray, upper: np.ndarray, sigma2: float,
                    say, search_loose: bool = False
                    ) -> Tuple[Dict[str, float], np.ndarray, np.ndarray, Dict[str, str]]:
    """
    Place the static capacities inside every interval the data give.

    Intervals on the facet supports (breakaways from rest), on c_x and c_y
    (slides along one axis, with the current kinetic capacities) and, for a
    facet without a bracket, the 95 % set of an output-error search of its
    support; the statics are the weighted least-squares centre of them all.

    :returns: (values, constraint rows (m, 4) on the capacities, their intervals
        (m, 2), {static name: note})
    """
    notes: Dict[str, str] = {}
    if not statics:
        return values, np.zeros((0, 4)), np.zeros((0, 2)), notes
    st = _Statics(problem, values, statics)
    p = problem.space.params(values, problem.time_step)
    kin = np.array(group_capacities(p, kinetic=True))
    line_lo, line_hi = _line_brackets(problem.preps, input_gain(p), kin, problem.noise)
    rows, bounds = _interval_rows(lower, upper, line_lo, line_hi)
    # d S / d mu, then the capacities' own Jacobian.
    capjac = np.linalg.solve(_FACETS, st.dsupport)
    values = _search_unbracketed(problem, st, values, capjac, rows, bounds, lower, upper,
                                 sigma2, notes, say)
    r = np.array(rows).reshape(-1, 4)
    bnd = np.array(bounds).reshape(-1, 2)
    if len(r):
        base_caps = _static_caps(values, problem.space.prior)
        delta = _centre(r @ capjac, bnd - (r @ base_caps)[:, None])
        values = _move_statics(problem, values, statics, delta)
    if len(r) and search_loose:
        values = _search_loosest(problem, values, statics, capjac, r, bnd, sigma2, say)
    fmt = '; '.join(f'[{lo:.6g}, {hi:.6g}]' for lo, hi in bnd)
    say(f'static: {len(r)} intervals on the capacities: {fmt} N m')
    return values, r, bnd, notes


def _interval_rows(lower: np.ndarray, upper: np.ndarray, line_lo: np.ndarray,
                   line_hi: np.ndarray) -> Tuple[List[np.ndarray], List[Tuple[float, float]]]:
    """Return the rows on the capacities (facets first, then c_x, c_y) and their intervals."""
    rows, bounds = [], []
    for d in range(4):
        if lower[d] > 0.0 and math.isfinite(upper[d]) and upper[d] >= lower[d]:
            rows.append(_FACETS[d])
            bounds.append((lower[d], upper[d]))
    for a in range(2):
        if line_lo[a] > 0.0 and math.isfinite(line_hi[a]) and line_hi[a] >= line_lo[a]:
            e = np.zeros(4)
            e[a] = 1.0
            rows.append(e)
            bounds.append((line_lo[a], line_hi[a]))
    return rows, bounds


def _certain_rows(lower: np.ndarray, upper: np.ndarray) -> Tuple[np.ndarray, np.ndarray, int]:
    """
    Return (rows (m, 4), bounds (m, 2), m): every facet bound proved by the data.

    A facet with a breakaway bracket gives (lower, upper), one with held steps
    only gives (lower, inf) [N m]; nothing fitted enters them.
    """
    rows, bounds = [], []
    for d in range(4):
        if lower[d] > 0.0 and (not math.isfinite(upper[d]) or upper[d] >= lower[d]):
            rows.append(_FACETS[d])
            bounds.append((lower[d], upper[d]))
    return (np.array(rows).reshape(-1, 4), np.array(bounds, dtype=np.float64).reshape(-1, 2),
            len(rows))


def _search_unbracketed(problem: _Problem, st: '_Statics', values: Dict[str, float],
                        capjac: np.ndarray, rows: list, bounds: list, lower: np.ndarray,
                        upper: np.ndarray, sigma2: float, notes: Dict[str, str],
                        say) -> Dict[str, float]:
    """Search, on the output error, each facet the rows leave undetermined (appends rows)."""
    def rank_of(rs):
        if not rs:
            return 0
        return int(np.linalg.matrix_rank(np.array(rs) @ capjac, tol=1e-9))

    need = int(np.linalg.matrix_rank(capjac, tol=1e-12))
    for d in range(4):
        if rank_of(rows) >= need:
            break
        if not st.movable[d] or rank_of(rows + [_FACETS[d]]) == rank_of(rows):
            continue
        supports = st.supports(values)
        lo = lower[d] if lower[d] > 0.0 else supports[d] / 4.0
        hi = upper[d] if math.isfinite(upper[d]) else max(supports[d], lo) * 4.0

        def make(x, values=values, supports=supports, d=d):
            return st.with_supports(values, np.where(np.arange(4) == d, x, supports))

        best, low, high = _profile(problem, make, lo, hi, sigma2)
        values = make(best)
        rows.append(_FACETS[d])
        bounds.append((low, high))
        say(f'static: facet {"xyuw"[d]} had no breakaway bracket; an output-error search '
            f'puts S_{"xyuw"[d]} in [{low:.6g}, {high:.6g}] N m')
        for j, n in enumerate(st.statics):
            if abs(st.dsupport[d, j]) > 1e-12:
                notes[n] = (f'no breakaway from rest through facet {"xyuw"[d]} bounds it; an '
                            'output-error search does, less sharply')
    return values


def _search_loosest(problem: _Problem, values: Dict[str, float], statics: List[str],
                    capjac: np.ndarray, r: np.ndarray, bnd: np.ndarray, sigma2: float,
                    say) -> Dict[str, float]:
    """Search the loosest combination the intervals leave on the output error."""
    # (e.g. a facet bracketed only coarsely): every other event informs the cost.
    base_caps = _static_caps(values, problem.space.prior)
    a_mat = (r @ capjac) / np.maximum(0.5 * (bnd[:, 1] - bnd[:, 0]), 1e-15)[:, None]
    _, sv, vt = np.linalg.svd(a_mat)
    direction = vt[-1] / np.abs(vt[-1]).max()
    proj = r @ capjac @ direction
    now = r @ base_caps
    t_lo, t_hi = -np.inf, np.inf
    for i in range(len(r)):
        if abs(proj[i]) > 1e-15:
            ta, tb = sorted(((bnd[i, 0] - now[i]) / proj[i], (bnd[i, 1] - now[i]) / proj[i]))
            t_lo, t_hi = max(t_lo, ta), min(t_hi, tb)
    scale_now = np.array([max(abs(values[n]), 1e-12) for n in statics])
    if not (math.isfinite(t_lo) and math.isfinite(t_hi) and t_hi > t_lo and
            np.max(np.abs(direction) * (t_hi - t_lo) / scale_now) > 1e-3):
        return values

    def make(t, values=values):
        return _move_statics(problem, values, statics, t * direction)

    best, low, high = _profile(problem, make, t_lo, t_hi, sigma2, geometric=False)
    # The interval stays the brackets': the search's set is a slice through
    # them, not their projection, so it would claim more than the data show.
    say(f'static: searched the loosest combination on the output error: '
        f'{(high - low) / max(t_hi - t_lo, 1e-300) * 100:.3g} % of its bracket fits')
    return make(best)


def _move_statics(problem: _Problem, values: Dict[str, float], statics: List[str],
                  delta: np.ndarray) -> Dict[str, float]:
    out = dict(values)
    for j, n in enumerate(statics):
        out[n] = max(values[n] + float(delta[j]), 0.0)
        kname = n[:-6] + 'kinetic'
        out[n] = max(out[n], out.get(kname, getattr(problem.space.prior, kname)))
    return out


def _centre(a: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """
    Return x with every a_i . x inside bounds_i, as deep inside as possible.

    Maximizes t with lo_i + t h_i <= a_i . x <= hi_i - t h_i (h_i the half width): the
    point furthest from every interval's ends in units of its width, so that every
    event the intervals come from is reproduced.  Least squares to the middles if the
    linear program fails.
    """
    optimize = require('scipy.optimize', 'identification')
    lo, hi = bounds[:, 0], bounds[:, 1]
    half = np.maximum(0.5 * (hi - lo), 1e-15)
    m, n = a.shape
    scale = np.maximum(np.abs(a).max(axis=0), 1e-300)
    an = a / scale
    # Variables (x, t); minimize -t.
    c = np.zeros(n + 1)
    c[-1] = -1.0
    upper = np.hstack([an, half[:, None]])
    lower = np.hstack([-an, half[:, None]])
    res = optimize.linprog(c, A_ub=np.vstack([upper, lower]), b_ub=np.concatenate([hi, -lo]),
                           bounds=[(None, None)] * n + [(None, 1.0)], method='highs')
    if res.status == 0:
        return res.x[:n] / scale
    x, *_ = np.linalg.lstsq(a / half[:, None], 0.5 * (lo + hi) / half, rcond=None)
    return x


def _static_intervals(problem: _Problem, values: Dict[str, float], statics: List[str],
                      rows: np.ndarray, bounds: np.ndarray, hard: int = 0,
                      notes: Optional[Dict[str, str]] = None
                      ) -> Dict[str, Tuple[float, float]]:
    """
    Return each static coefficient's range over every value set inside all the intervals.

    The facet brackets (the first ``hard`` rows) are certain bounds (each comes
    from one breakaway or one held step, with nothing fitted in them), so the set
    of static coefficients consistent with them is a polytope; each coefficient's
    interval is the polytope's extent along it (two linear programs).  The other
    rows (c_x, c_y from slides, which use the fitted kinetic capacities; searches
    on the output error) narrow it; if together they leave no consistent set, the
    interval is the hard rows' alone, and if even those conflict (the data are not
    what the model makes: noise, a wrong fixed parameter) the side is unbounded and
    the coefficient is named in ``notes``.  An unbounded side is inf.
    """
    out = {}
    if not len(rows):
        return {n: (0.0, math.inf) for n in statics}
    st = _Statics(problem, values, statics)
    capjac = np.linalg.solve(_FACETS, st.dsupport)
    floor = []
    for n_ in statics:
        kname = n_[:-6] + 'kinetic'
        floor.append(max(values.get(kname, getattr(problem.space.prior, kname)), 0.0)
                     - values[n_])
    caps_now = _static_caps(values, problem.space.prior)
    for use in (len(rows), hard):
        if use == 0:
            break
        shifted = bounds[:use] - (rows[:use] @ caps_now)[:, None]
        ends = _polytope_extent(rows[:use] @ capjac, shifted, floor)
        if ends is not None:
            return {n: (max(values[n] + lo, 0.0), values[n] + hi)
                    for n, (lo, hi) in zip(statics, ends)}
    for n in statics:
        out[n] = (0.0, math.inf)
        if notes is not None and n not in notes:
            notes[n] = ('the breakaways through facet x, facet y, facet u and facet w contradict '
                        "each other (noise, or a fixed parameter that is not the machine's)")
    return out


def _polytope_extent(a: np.ndarray, bounds: np.ndarray,
                     floor: Sequence[float]) -> Optional[List[Tuple[float, float]]]:
    """
    Return the extent (low, high) of {x : bounds_i0 <= a_i . x <= bounds_i1, x >= floor}.

    Along each axis (two linear programs each); None if the set is empty.
    """
    optimize = require('scipy.optimize', 'identification')
    a_ub = np.vstack([a, -a])
    b_ub = np.concatenate([bounds[:, 1], -bounds[:, 0]])
    # A side without a bound (a facet known from below only) is no constraint.
    keep = np.isfinite(b_ub)
    a_ub, b_ub = a_ub[keep], b_ub[keep]
    box = [(f, None) for f in floor]
    out = []
    for j in range(a.shape[1]):
        ends = []
        for sign in (1.0, -1.0):
            c = np.zeros(a.shape[1])
            c[j] = sign
            res = optimize.linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=box, method='highs')
            if res.status == 2:
                return None
            if res.status == 0:
                ends.append(float(res.x[j]))
            else:
                ends.append(-math.inf * sign)
        out.append((min(ends), max(ends)))
    return out


#: The static coefficient whose breakaway each group's holding facet shows (x, y, u, w).
STATIC_BY_GROUP = ('mu_rail_x_static', 'mu_rail_y_static', 'mu_belt_1_static',
                   'mu_belt_2_static')
#: Relative half-width of a static coefficient's 95 % interval beyond which it is named.
STATIC_PRECISION = 0.02
_BREAKAWAY_HINT = {
    'x': 'a slow ramp of v1 - v2 from rest (push along y, the x group holding)',
    'y': 'a slow ramp of v1 + v2 from rest (push along x, the y group holding)',
    'u': 'a slow ramp of motor 2 alone from rest (the u group holding)',
    'w': 'a slow ramp of motor 1 alone from rest (the w group holding)',
}


def _smooth_uncertainty(fit, smooth: List[str], estimates: Dict[str, float], sigma2: float):
    """Return (std, ci95, correlations, warnings) of the smooth parameters (Jacobian)."""
    std: Dict[str, float] = {}
    ci: Dict[str, Tuple[float, float]] = {}
    correlations: List[Tuple[str, str, float]] = []
    warnings: List[str] = []
    if fit is None:
        return std, ci, correlations, warnings
    res, scale = fit
    jac = res.jac * 1.0
    jtj = jac.T @ jac
    try:
        cov_z = np.linalg.pinv(jtj) * sigma2
    except np.linalg.LinAlgError:
        cov_z = np.full(jtj.shape, np.inf)
    cov = cov_z * np.outer(scale, scale)
    for j, n in enumerate(smooth):
        # An exact first stage's values carry its rounding (measured: up to 2e-10
        # relative over the bench's 20 cases): a standard error no smaller.
        sd = max(math.sqrt(max(cov[j, j], 0.0)),
                 getattr(res, 'floor', 0.0) * abs(estimates[n]))
        std[n] = sd
        ci[n] = (estimates[n] - 1.96 * sd, estimates[n] + 1.96 * sd)
    sd = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    corr = cov / np.outer(sd, sd)
    for a in range(len(smooth)):
        for b in range(a + 1, len(smooth)):
            if abs(corr[a, b]) > 0.95:
                correlations.append((smooth[a], smooth[b], float(corr[a, b])))
    # A column the data do not move: the parameter was not excited.
    colnorm = np.linalg.norm(jac, axis=0)
    for j, n in enumerate(smooth):
        if colnorm[j] <= 1e-9 * max(colnorm.max(), 1e-300):
            warnings.append(f'{n}: the recording did not excite it (the simulated '
                            'positions do not change with it); its value is the start value')
    return std, ci, correlations, warnings


def _static_report(statics: List[str], static_ci, static_note: Dict[str, str],
                   estimates: Dict[str, float], std: Dict[str, float],
                   ci: Dict[str, Tuple[float, float]], certain: bool = False) -> List[str]:
    """
    Fill the statics' intervals and std errors; return their warnings.

    ``certain``: the intervals are the breakaway brackets' alone (noisy recordings),
    not the output-error searches' (which still place the value).
    """
    warnings = []
    for n in statics:
        lo, hi = static_ci[n]
        ci[n] = (lo, hi)
        std[n] = (hi - lo) / (2 * 1.96)
        if n in static_note:
            tail = ('its 95 % interval is what the breakaway brackets leave (the search '
                    'only places the value)' if certain else
                    'the value is the prior ratio to the kinetic one, its interval a guess')
            warnings.append(f'{n}: not pinned by the recording ({static_note[n]}); {tail}; '
                            'excite it with ' + '; '.join(
                                _BREAKAWAY_HINT[g] for g in 'xyuw' if f'facet {g}' in
                                static_note[n]))
    # A static coefficient pinned only loosely (its bracket wider than STATIC_PRECISION
    # either side) is named with the excitation that would pin it, never left as a bare
    # number: the user cannot tell a 2 % value from a 40 % one otherwise.
    for g, name in zip('xyuw', STATIC_BY_GROUP):
        if name in statics and name not in static_note:
            lo, hi = static_ci[name]
            value, half = estimates[name], (hi - lo) / 2.0
            if value > 0.0 and half > STATIC_PRECISION * value:
                warnings.append(f'{name}: the recording brackets it only to '
                                f'+-{100.0 * half / value:.1f} % (95 % interval '
                                f'[{lo:.4g}, {hi:.4g}]); to pin it, add '
                                f'{_BREAKAWAY_HINT[g]}, slower or longer')
    return warnings


def _other_warnings(free: List[str], smooth: List[str], counts, estimates: Dict[str, float],
                    std: Dict[str, float]) -> List[str]:
    """Return the warnings on groups that never slid and on poorly determined values."""
    warnings = []
    for g, name in zip('xyuw', ('mu_rail_x_kinetic', 'mu_rail_y_kinetic', 'mu_belt_1_kinetic',
                                'mu_belt_2_kinetic')):
        if name in smooth and counts['xyuw'.index(g)] == 0:
            warnings.append(f'{name}: friction group {g} never slid together with the others '
                            'in the recording; the kinetic coefficient rests on the output '
                            'error alone')
    for n in free:
        v = estimates[n]
        if n in std and v != 0.0 and std[n] > 0.5 * abs(v):
            warnings.append(f'{n}: poorly determined (std error {std[n]:.3g} against a value '
                            f'of {v:.3g}); the recording hardly excites it')
    return warnings


def _fit_figures(preps: List[_Prepared], sims: List[np.ndarray], noise: float = 0.0):
    """
    Return per recording the fit in percent (fitting, held out), the RMS in mm, warnings.

    A part whose measured axis did not move (its spread within the rest band, 8 noise
    levels, or exactly constant) has no fit percent (NRMSE divides by the motion): it
    is None, and a warning says why, never a bare NaN.
    """
    fit_percent, rms, warnings = [], [], []
    tol = 1e-12 + 8.0 * noise
    for i, (pr, s) in enumerate(zip(preps, sims)):
        entry = {}
        for part, sl in (('fit', slice(0, pr.split)), ('holdout', slice(pr.split, None))):
            entry[part] = {}
            for a, axis in enumerate('xy'):
                meas = pr.q[sl, a]
                why = None
                if len(meas) < 2:
                    why = f'it has {len(meas)} sample(s)'
                elif np.ptp(meas) <= tol:
                    why = (f'the collar did not move along {axis} in it (spread '
                           f'{np.ptp(meas) * 1e6:.3g} um, within the noise band '
                           f'{tol * 1e6:.3g} um)')
                if why is not None:
                    entry[part][axis] = None
                    label = 'fitting' if part == 'fit' else 'held-out'
                    warnings.append(f'fit of recordings[{i}] ({pr.source}), {label} part, '
                                    f'axis {axis}: not defined, {why}')
                    continue
                den = np.linalg.norm(meas - meas.mean())
                num = np.linalg.norm(meas - s[sl, a])
                entry[part][axis] = float(100.0 * (1.0 - num / den))
        fit_percent.append(entry)
        rms.append({axis: float(np.sqrt(np.mean((pr.q[:, a] - s[:, a]) ** 2)) * 1e3)
                    for a, axis in enumerate('xy')})
    return fit_percent, rms, warnings


def _finish(problem: _Problem, values, fit, smooth, statics, static_ci, static_note, counts,
            lower, upper, delay, seconds, say) -> IdentificationResult:
    space = problem.space
    prior = space.prior
    preps = problem.preps
    sims = problem.predict(values, full=True)
    resid = np.concatenate([(pr.q[:pr.split] - s[:pr.split]).ravel()
                            for pr, s in zip(preps, sims)])
    # The fit's robust loss sets aside stretches whose breakaway falls a step off; the
    # noise level is that of the rest (the segmented residuals, as fitted).
    seg = problem.residuals(values)
    scale = max(3.0 * problem.noise, 1e-7)
    inl = seg[np.abs(seg) <= 3.0 * scale]
    n_par = len(smooth) + 2 * len(preps)
    sigma2 = float(inl @ inl) / max(len(inl) - n_par, 1)
    problem.inlier_share = len(inl) / max(len(seg), 1)
    del resid
    estimates = {n: float(values[n]) for n in space.free}
    # The window fit's own residual variance goes with its Jacobian.
    own = getattr(fit[0], 'sigma2', None) if fit is not None else None
    std, ci, correlations, warnings = _smooth_uncertainty(
        fit, smooth, estimates, sigma2 if own is None else own)
    warnings += _static_report(statics, static_ci, static_note, estimates, std, ci,
                               certain=problem.noise > 0.0)
    warnings += _other_warnings(space.free, smooth, counts, estimates, std)
    fit_percent, rms, fit_warnings = _fit_figures(preps, sims, problem.noise)
    warnings += fit_warnings
    params = space.params(estimates, prior.time_step)
    for w in warnings:
        say('warning: ' + w)
    start = [tuple(float(c) for c in s[0]) for s in sims]
    info = {'simulations': problem.sims, 'inlier_share': problem.inlier_share,
            'seconds': seconds, 'noise_m': problem.noise,
            'sigma_m': math.sqrt(sigma2), 'sliding_windows': [int(c) for c in counts],
            'support_brackets_Nm': {g: [float(a), float(b)] for g, a, b in
                                    zip('xyuw', lower, upper)},
            'static_capacities_Nm': dict(zip('xyuw', group_capacities(params))),
            'kinetic_capacities_Nm': dict(zip('xyuw', group_capacities(params, kinetic=True)))}
    return IdentificationResult(
        estimates=estimates, std_errors=std, ci95=ci,
        prior_values={n: float(getattr(prior, n)) for n in space.free},
        correlations=correlations, fit_percent=fit_percent, rms_residual_mm=rms,
        warnings=warnings, params=params, prior=prior, delay=delay, start=start,
        times=[pr.t for pr in preps], measured=[pr.q for pr in preps], simulated=sims,
        split=[pr.split for pr in preps], sources=[pr.source for pr in preps], info=info)
