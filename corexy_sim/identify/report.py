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
The outputs of an identification: params.yaml, report.json, report.md and fit.png.

``params.yaml`` is in the node's params-file format (``/**: ros__parameters:``)
with every physical parameter that has a finite value, so sim_node, the launch
files and ``corexy-sim run --params`` load it as it is.
"""

import json
import math
import os
from typing import Any, List

from corexy_sim.errors import require
from corexy_sim.model.dead_zone import holding_octagon
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import PARAMETER_NAMES, PARAMETER_UNITS


def _clean(value: Any) -> Any:
    # JSON has no NaN or Infinity: write null.
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def result_to_dict(result) -> dict:
    """Return what ``report.json`` holds for an :class:`IdentificationResult`."""
    params = {}
    for name, value in result.estimates.items():
        params[name] = {'value': value, 'std_error': result.std_errors.get(name),
                        'ci95': list(result.ci95.get(name, (None, None))),
                        'prior': result.prior_values[name], 'unit': PARAMETER_UNITS[name]}
    recordings = []
    for i, source in enumerate(result.sources):
        recordings.append({'source': source, 'fit_percent': result.fit_percent[i],
                           'rms_residual_mm': result.rms_residual_mm[i],
                           'start_m': list(result.start[i]),
                           'samples': int(len(result.times[i])),
                           'holdout_from_s': float(result.times[i][min(result.split[i],
                                                                       len(result.times[i]) - 1)]
                                                   - result.times[i][0])})
    return _clean({
        'free': params,
        'correlations_above_0.95': [{'a': a, 'b': b, 'r': r} for a, b, r in result.correlations],
        'recordings': recordings,
        'delay_s': result.delay,
        'warnings': list(result.warnings),
        'info': result.info,
    })


def params_yaml_text(result) -> str:
    """Return the fitted parameters as a node params file (``/**: ros__parameters:``)."""
    lines = ['# Fitted by corexy_sim.identify; load with --ros-args --params-file THIS',
             '/**:', '  ros__parameters:']
    for name in PARAMETER_NAMES:
        value = getattr(result.params, name)
        if math.isfinite(value):
            lines.append(f'    {name}: {float(value)!r}')
    return '\n'.join(lines) + '\n'


def _percent(value) -> str:
    # A part that did not move along an axis has no fit (see the warnings).
    if value is None or not math.isfinite(value):
        return 'not defined (no motion)'
    return f'{value:.3f}'


def markdown(result) -> str:
    """Return ``report.md``: the report for people."""
    out = ['# Identification report', '']
    out.append('| parameter | estimate | std error | 95 % interval | prior | unit |')
    out.append('|---|---|---|---|---|---|')
    for name, value in result.estimates.items():
        lo, hi = result.ci95.get(name, (math.nan, math.nan))
        out.append(f'| {name} | {value:.6g} | {result.std_errors.get(name, math.nan):.3g} | '
                   f'[{lo:.6g}, {hi:.6g}] | {result.prior_values[name]:.6g} | '
                   f'{PARAMETER_UNITS[name]} |')
    out += ['', '## Fit (NRMSE, percent; 100 is perfect)', '',
            '| recording | x fit | y fit | x held out | y held out | RMS x [mm] | RMS y [mm] |',
            '|---|---|---|---|---|---|---|']
    for i, source in enumerate(result.sources):
        f = result.fit_percent[i]
        r = result.rms_residual_mm[i]
        cells = [_percent(f[part][axis]) for part in ('fit', 'holdout') for axis in 'xy']
        out.append(f'| {source} | ' + ' | '.join(cells) + f' | {r["x"]:.4g} | {r["y"]:.4g} |')
    noise = result.info.get('noise_m')
    if noise is not None:
        out += ['', f'Position noise estimated from the data: {noise * 1e3:.4g} mm '
                f'(residual sigma {result.info.get("sigma_m", math.nan) * 1e3:.4g} mm).']
    out += ['', f'Transport delay: {result.delay * 1e3:.4g} ms.', '']
    if result.correlations:
        out += ['## Correlations above 0.95', '']
        out += [f'- {a} / {b}: {r:+.4f}' for a, b, r in result.correlations]
        out.append('')
    out += ['## Warnings', '']
    out += [f'- {w}' for w in result.warnings] or ['- none']
    return '\n'.join(out) + '\n'


def plot(result, path: str) -> None:
    """Write ``fit.png``: measured and simulated x and y, residuals, the dead zones."""
    mpl = require('matplotlib', 'the identification plot')
    mpl.use('Agg')
    plt = require('matplotlib.pyplot', 'the identification plot')
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for i, (t, q, s) in enumerate(zip(result.times, result.measured, result.simulated)):
        t = t - t[0]
        for a, axis in enumerate('xy'):
            ax = axes[0, a]
            ax.plot(t, q[:, a] * 1e3, lw=1.0, label=f'measured {i}')
            ax.plot(t, s[:, a] * 1e3, lw=0.8, ls='--', label=f'simulated {i}')
            ax.axvline(t[min(result.split[i], len(t) - 1)], color='grey', lw=0.5)
            ax.set_title(f'{axis} [mm] (grey: held-out part begins)')
            ax.set_xlabel('t [s]')
            axes[1, 0].plot(t, (q[:, a] - s[:, a]) * 1e3, lw=0.6, label=f'{axis} {i}')
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].set_title('residual measured - simulated [mm]')
    axes[1, 0].set_xlabel('t [s]')
    axes[1, 0].legend(fontsize=7)
    ax = axes[1, 1]
    for label, p, style in (('prior', result.prior, '--'), ('fitted', result.params, '-')):
        poly = holding_octagon(group_capacities(p))
        xs = [v[0] for v in poly] + [poly[0][0]]
        ys = [v[1] for v in poly] + [poly[0][1]]
        ax.plot(xs, ys, style, label=label)
    ax.set_title('dead zone (holding octagon) [N m]')
    ax.set_xlabel('v_x = (B v)_1')
    ax.set_ylabel('v_y = (B v)_2')
    ax.set_aspect('equal', adjustable='datalim')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_result(result, out_dir: str, force: bool = True) -> List[str]:
    """
    Write the four files into ``out_dir``, atomically (nothing is left on failure).

    :param force: replace an existing folder
    :raises OutputError: if the folder exists and not ``force``, or writing fails
    """
    from corexy_sim.offline.output import check_out, StagedFolder
    real = check_out(out_dir, force=force)
    names = ['params.yaml', 'report.json', 'report.md', 'fit.png']
    with StagedFolder(real) as tmp:
        with open(os.path.join(tmp, 'params.yaml'), 'w', encoding='utf-8') as f:
            f.write(params_yaml_text(result))
        with open(os.path.join(tmp, 'report.json'), 'w', encoding='utf-8') as f:
            json.dump(result_to_dict(result), f, indent=2)
            f.write('\n')
        with open(os.path.join(tmp, 'report.md'), 'w', encoding='utf-8') as f:
            f.write(markdown(result))
        plot(result, os.path.join(tmp, 'fit.png'))
    return names
