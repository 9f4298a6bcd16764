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
What the two-pass excitation's breakaways alone pin of the static coefficients (issue 17).

Cheap next to bench/identify_fit.py (no fit: a few seconds a case), so it runs
the issue's 20 cases and more.  For each hidden set (bench/identify_fit.py's
draws): the shipped 60 s excitation (designed from Table 1) is simulated, its
facet brackets read from the recording (``fit._brackets``, nothing fitted);
a second pass is designed (``design_excitation(first, --refine-duration,
brackets=refinement_brackets(...))``) from a stand-in for the first fit: the
hidden set with every static coefficient 2 % high (``--first-error``: the dead
zone's scale off, its shape as the first pass's facet brackets pin it: a first
fit's c_u - c_w is (S_w - S_u) / 2 to the 0.5 % of those brackets, while a
facet without a breakaway leaves the scale to an output-error search, a few per
cent off in the runs seen); simulated, bracketed again over both recordings.  Each
static coefficient's interval is then the extent of the set of static
coefficients consistent with the hard facet brackets (two linear programs each,
the kinetic coefficients and tensions at their true values: the smooth fit
recovers those to 1e-4 or better), its estimate the middle.  Reported: the
relative half width, the error of the middle, and whether the interval holds
the truth.

Usage: ``python3 bench/identify_brackets.py [--cases N] [--refine-duration S]
[--first-error E] [--json F]``
"""

import argparse
import json
import sys

import bench_util  # noqa: F401  (puts the working tree first on sys.path)
from bench_util import machine, machine_line
from corexy_sim.device import CoreXYDevice
from corexy_sim.identify.excitation import design_excitation, refinement_brackets
from corexy_sim.identify.fit import _brackets, _FACETS, _Prepared
from corexy_sim.identify.recording import Recording
from corexy_sim.model.dynamics import input_gain
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
from identify_fit import hidden_set
import numpy as np
from scipy import optimize

STATICS = ('mu_belt_1_static', 'mu_belt_2_static', 'mu_rail_x_static', 'mu_rail_y_static')


def _record(truth: CoreXYParams, volts: np.ndarray) -> Recording:
    traj = CoreXYDevice(truth).run(volts)
    t = np.arange(len(volts) + 1) * truth.time_step
    v = np.vstack([volts, volts[-1:]])
    return Recording('hidden', t, v[:, 0], v[:, 1], x=np.concatenate([[0.0], traj.x]),
                     y=np.concatenate([[0.0], traj.y]))


def coefficient_intervals(truth: CoreXYParams, lower: np.ndarray, upper: np.ndarray):
    """Return {static name: (low, high)} consistent with the facet brackets."""
    base = np.array(group_capacities(truth))
    jac = np.zeros((4, 4))
    for j, n in enumerate(STATICS):
        h = 1e-3
        jac[:, j] = (np.array(group_capacities(truth.replace(**{n: getattr(truth, n) + h})))
                     - base) / h
    known = [d for d in range(4) if lower[d] > 0.0 and np.isfinite(upper[d])]
    a = _FACETS[known] @ jac
    now = _FACETS[known] @ base
    a_ub = np.vstack([a, -a])
    b_ub = np.concatenate([upper[known] - now, -(lower[known] - now)])
    box = [(getattr(truth, n[:-6] + 'kinetic') - getattr(truth, n), None) for n in STATICS]
    out = {}
    for j, n in enumerate(STATICS):
        ends = []
        for sign in (1.0, -1.0):
            c = np.zeros(4)
            c[j] = sign
            res = optimize.linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=box, method='highs')
            ends.append(getattr(truth, n) + res.x[j] if res.status == 0 else
                        (np.inf * -sign if res.status == 3 else np.nan))
        out[n] = (min(ends), max(ends))
    return out


def main() -> int:
    """Run the cases; print one line each and a summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--cases', type=int, default=20)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--refine-duration', type=float, default=80.0)
    ap.add_argument('--first-error', type=float, default=0.02)
    ap.add_argument('--json')
    args = ap.parse_args()
    print(machine_line(machine()))
    prior = CoreXYParams()
    volts = design_excitation(prior, 60.0, 1)
    rng = np.random.default_rng(args.seed)
    gain = input_gain(prior)
    rows = []
    for case in range(args.cases):
        truth = hidden_set(rng, 'issue')
        rec = _record(truth, volts)
        lo1, hi1 = _brackets([_Prepared(rec, 0, 0.25, prior.pulley_radius)], gain, 0.0)
        # Every static coefficient off by the same share: the dead zone's scale off
        # (the direction the first pass leaves open when a short facet had no
        # breakaway), its shape as the first pass's brackets pin it.
        first = truth.replace(**{n: getattr(truth, n) * (1.0 + args.first_error)
                                 for n in STATICS})
        volts2 = design_excitation(first, args.refine_duration, 2,
                                   brackets=refinement_brackets(first, lo1, hi1))
        rec2 = _record(truth, volts2)
        lo, hi = _brackets([_Prepared(r, i, 0.25, prior.pulley_radius)
                            for i, r in enumerate((rec, rec2))], gain, 0.0)
        one = coefficient_intervals(truth, lo1, hi1)
        two = coefficient_intervals(truth, lo, hi)
        row = {'case': case, 'first_pass': {}, 'two_pass': {}}
        for key, iv in (('first_pass', one), ('two_pass', two)):
            for n in STATICS:
                t = getattr(truth, n)
                a, b = iv[n]
                row[key][n] = {'half_width': (b - a) / 2.0 / t,
                               'middle_error': ((a + b) / 2.0 - t) / t,
                               'covers': bool(a <= t <= b)}
        rows.append(row)
        print(f'case {case}: two-pass half widths ' + ', '.join(
            f'{n[3:-7]} {row["two_pass"][n]["half_width"]:.1e}'
            f'{"" if row["two_pass"][n]["covers"] else " (outside)"}' for n in STATICS)
            + '; first pass alone ' + ', '.join(
            f'{row["first_pass"][n]["half_width"]:.1e}' for n in STATICS), flush=True)
    two = [v for r in rows for v in r['two_pass'].values()]
    one = [v for r in rows for v in r['first_pass'].values()]
    summary = {
        'cases': args.cases, 'refine_duration_s': args.refine_duration,
        'first_error': args.first_error,
        'two_pass_half_width_max': max(v['half_width'] for v in two),
        'two_pass_middle_error_max': max(abs(v['middle_error']) for v in two),
        'two_pass_within_0.5%': float(np.mean([abs(v['middle_error']) <= 5e-3 for v in two])),
        'two_pass_coverage': float(np.mean([v['covers'] for v in two])),
        'first_pass_within_0.5%': float(np.mean([abs(v['middle_error']) <= 5e-3
                                                 for v in one])),
        'first_pass_coverage': float(np.mean([v['covers'] for v in one])),
    }
    print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump({'summary': summary, 'rows': rows}, f, indent=1,
                      default=lambda o: None)
    return 0


if __name__ == '__main__':
    sys.exit(main())
