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
Identification: wall time and accuracy over random hidden parameter sets (issue 17).

For each case a hidden parameter set is drawn (inertias 0.5x-2x, friction
coefficients 0.3x-3x of Table 1, tensions 0.5-3 N, static >= kinetic), the
shipped excitation (``design_excitation`` from Table 1) is simulated with it,
optionally through the sensor model (4096-count encoder, 20 um position noise),
and :func:`corexy_sim.identify.fit.identify` fits it from the Table 1 prior with
the machine's belt tensions (not in the default free set: the user measures them).
Prints per case the relative errors, whether each 95 % interval covers the
truth, and the wall time; then a summary (JSON with ``--json``).  The baseline
measured in the same run is one free-running simulation of the recording
(``CoreXYDevice.run``), so the wall time is also given as a multiple of it.

With ``--passes 2`` each case is the two-pass workflow: the first fit's facet
brackets and parameters design a second excitation as ``corexy-sim excite --refine``
does (``design_excitation(fit, --refine-duration, brackets=refinement_brackets(...))``,
fine ramps across each bracket), the hidden
set is recorded again under it, and both recordings are fitted together from the
Table 1 prior; the wall time is then both fits'.

Usage: ``python3 bench/identify_fit.py [--cases N] [--duration S] [--noise]
[--ranges issue|design] [--passes 1|2] [--refine-duration S] [--json F]``
"""

import argparse
import json
import math
import sys
import time

import bench_util  # noqa: F401  (puts the working tree first on sys.path)
from bench_util import machine, machine_line
from corexy_sim.device import CoreXYDevice
from corexy_sim.identify.excitation import design_excitation, refinement_brackets
from corexy_sim.identify.fit import DEFAULT_FREE, identify
from corexy_sim.identify.recording import Recording
from corexy_sim.model.measurement import MeasurementParams, quantize_angle
from corexy_sim.model.params import CoreXYParams
import numpy as np


#: Ranges of the hidden sets: the issue's, and the band the shipped excitation is
#: designed for (its ramps span 0.4x-2.5x of the prior's dead zone; tensions as the prior).
RANGES = {'issue': {'friction': (0.3, 3.0), 'tension': (0.5, 3.0)},
          'design': {'friction': (0.6, 1.6), 'tension': (1.0, 1.0)}}


def hidden_set(rng: np.random.Generator, ranges: str = 'issue') -> CoreXYParams:
    """Draw a hidden parameter set (inertias 0.5x-2x, friction and tensions per ranges)."""
    p = CoreXYParams()
    fr, te = RANGES[ranges]['friction'], RANGES[ranges]['tension']
    d = {'rotor_inertia': p.rotor_inertia * rng.uniform(0.5, 2.0),
         'pulley_inertia': p.pulley_inertia * rng.uniform(0.5, 2.0),
         'back_emf_constant': p.back_emf_constant * rng.uniform(0.5, 2.0),
         'belt_tension_1': rng.uniform(*te), 'belt_tension_2': rng.uniform(*te)}
    for part in ('belt_1', 'belt_2', 'rail_x', 'rail_y'):
        a, b = (0.4 * rng.uniform(*fr), 0.2 * rng.uniform(*fr))
        d[f'mu_{part}_static'], d[f'mu_{part}_kinetic'] = max(a, b), min(a, b)
    return p.replace(**d)


def record(truth: CoreXYParams, volts: np.ndarray, noise: bool, seed: int) -> Recording:
    """Simulate the excitation with the hidden set; through the sensor model if asked."""
    dev = CoreXYDevice(truth)
    traj = dev.run(volts)
    th1 = np.concatenate([[0.0], traj.theta_1])
    th2 = np.concatenate([[0.0], traj.theta_2])
    x = np.concatenate([[0.0], traj.x])
    y = np.concatenate([[0.0], traj.y])
    t = np.arange(len(volts) + 1) * truth.time_step
    # The applied (saturated at the supply voltage) voltages, as sim_node records them
    # in the states' effort: a second-pass excitation may ask for more than the supply.
    applied = np.column_stack([traj.v1, traj.v2])
    v = np.vstack([applied, applied[-1:]])
    if not noise:
        return Recording('hidden', t, v[:, 0], v[:, 1], x=x, y=y)
    # The node's sensor model (corexy_sim.model.measurement): quantized angles, the
    # collar from them, then Gaussian position noise.
    sensor = MeasurementParams(encoder_counts=4096, position_noise=20e-6, noise_seed=seed)
    rng = np.random.default_rng(seed)
    q1 = np.array([quantize_angle(a, sensor.encoder_counts) for a in th1])
    q2 = np.array([quantize_angle(a, sensor.encoder_counts) for a in th2])
    r = truth.pulley_radius
    xm = r * (q1 + q2) / 2.0 + sensor.position_noise * rng.standard_normal(len(t))
    ym = r * (q1 - q2) / 2.0 + sensor.position_noise * rng.standard_normal(len(t))
    return Recording('hidden+sensor', t, v[:, 0], v[:, 1], x=xm, y=ym)


def main() -> int:
    """Run the benchmark; print the table and the summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--cases', type=int, default=3)
    ap.add_argument('--duration', type=float, default=60.0)
    ap.add_argument('--noise', action='store_true')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--ranges', choices=sorted(RANGES), default='issue')
    ap.add_argument('--passes', type=int, choices=(1, 2), default=1)
    ap.add_argument('--refine-duration', type=float, default=80.0)
    ap.add_argument('--first-case', type=int, default=0,
                    help='skip the cases before this one (their draws still happen)')
    ap.add_argument('--json')
    args = ap.parse_args()
    m = machine()
    print(machine_line(m))
    prior = CoreXYParams()
    volts = design_excitation(prior, args.duration, 1)
    rng = np.random.default_rng(args.seed)
    rows = []
    for case in range(args.cases):
        truth = hidden_set(rng, args.ranges)
        if case < args.first_case:
            continue
        rec = record(truth, volts, args.noise, args.seed * 1000 + case)
        t0 = time.perf_counter()
        CoreXYDevice(truth).run(volts)
        baseline = time.perf_counter() - t0
        # The default free set leaves the tensions to the user, who measures them: the
        # fit's prior is Table 1 with the machine's tensions (the excitation stays the
        # one designed from Table 1, far from this machine's dead zone).
        prior_case = prior.replace(belt_tension_1=truth.belt_tension_1,
                                   belt_tension_2=truth.belt_tension_2)
        t0 = time.perf_counter()
        res = identify([rec], prior_case)
        wall = time.perf_counter() - t0
        wall_first, sims_first = wall, res.info['simulations']
        first = None
        if args.passes == 2:
            first = {n: (res.estimates[n] - getattr(truth, n)) / getattr(truth, n)
                     for n in DEFAULT_FREE}
            # As `corexy-sim excite --refine FIT` does (workflow._fit_brackets): a facet
            # the first pass bounded from one side only gets the fitted support +-3 %.
            raw = res.info['support_brackets_Nm']
            brackets = refinement_brackets(res.params, [raw[g][0] for g in 'xyuw'],
                                           [raw[g][1] for g in 'xyuw'])
            volts2 = design_excitation(res.params, args.refine_duration, 2, brackets=brackets)
            rec2 = record(truth, volts2, args.noise, args.seed * 1000 + case + 500)
            t0 = time.perf_counter()
            res = identify([rec, rec2], prior_case)
            wall += time.perf_counter() - t0
        row = {'case': case, 'wall_s': wall, 'wall_first_pass_s': wall_first,
               'simulations_first_pass': sims_first, 'baseline_sim_s': baseline,
               'load': list(__import__('os').getloadavg()), 'errors': {}, 'covered': {},
               'warnings': len(res.warnings), 'warned': [w.split(':')[0] for w in res.warnings],
               'fit_percent': res.fit_percent[0], 'first_pass_errors': first}
        for name in DEFAULT_FREE:
            true = getattr(truth, name)
            est = res.estimates[name]
            lo, hi = res.ci95[name]
            row['errors'][name] = (est - true) / true
            row['covered'][name] = bool(lo <= true <= hi)
            # The z-score (error over the reported standard error): how honest it is.
            sd = res.std_errors.get(name, math.nan)
            row.setdefault('z', {})[name] = (est - true) / sd if sd > 0 else math.nan
        rows.append(row)
        worst_smooth = max(abs(e) for n, e in row['errors'].items() if 'static' not in n)
        worst_static = max(abs(e) for n, e in row['errors'].items() if 'static' in n)
        cover = sum(row['covered'].values())
        print(f'case {case}: {wall:6.1f} s ({wall / baseline:.0f}x one simulation; first pass '
              f'{wall_first:.1f} s, {sims_first} simulations), worst '
              f'relative error smooth {worst_smooth:.2e}, static {worst_static:.2e}, '
              f'{cover}/{len(DEFAULT_FREE)} intervals cover, {row["warnings"]} warnings',
              flush=True)
        if first is not None:
            print('   first pass alone: ' + ', '.join(f'{n} {e:+.1e}' for n, e in first.items()),
                  flush=True)
        print('   statics: ' + ', '.join(
            f'{n[3:-7]} {row["errors"][n]:+.2e}{"" if row["covered"][n] else " (outside)"}'
            f'{" (warned)" if n in row["warned"] else ""}'
            for n in DEFAULT_FREE if 'static' in n), flush=True)
    covered = [c for r in rows for c in r['covered'].values()]
    summary = {
        'machine': m, 'duration_s': args.duration, 'ranges': args.ranges, 'noise': args.noise,
        'passes': args.passes, 'refine_duration_s': args.refine_duration,
        'cases': args.cases,
        'wall_s_max': max(r['wall_s'] for r in rows),
        'wall_s_median': float(np.median([r['wall_s'] for r in rows])),
        'wall_first_pass_s_max': max(r['wall_first_pass_s'] for r in rows),
        'smooth_error_max': max(abs(e) for r in rows for n, e in r['errors'].items()
                                if 'static' not in n),
        'static_error_median': float(np.median([abs(e) for r in rows
                                                for n, e in r['errors'].items()
                                                if 'static' in n])),
        'static_error_max': max(abs(e) for r in rows for n, e in r['errors'].items()
                                if 'static' in n),
        'coverage': sum(covered) / len(covered),
        'static_coverage': float(np.mean([c for r in rows for n, c in r['covered'].items()
                                          if 'static' in n])),
        'static_within_0.5%': float(np.mean([abs(e) <= 5e-3 for r in rows
                                             for n, e in r['errors'].items()
                                             if 'static' in n])),
        'rows': rows,
    }
    print(json.dumps({k: v for k, v in summary.items() if k not in ('rows', 'machine')},
                     indent=1))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump(summary, f, indent=1, default=lambda o: None if isinstance(o, float)
                      and not math.isfinite(o) else o)
    return 0


if __name__ == '__main__':
    sys.exit(main())
