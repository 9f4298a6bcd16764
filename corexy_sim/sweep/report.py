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
DIR/summary.md and the heatmaps, from the result table read once, part by part.

:class:`Summary` sees every part in run order (:func:`corexy_sim.sweep.store.merge`)
and keeps per-metric counts, extrema and a running mean and variance (Chan's
pairwise update), the counts of every status and of every rule that made runs
invalid, and, for a 2-D grid, the sum and count per grid cell of every metric.
"""

import collections
import math
import os
import re
from typing import Dict, List

from corexy_sim.sweep.metrics import METRICS
from corexy_sim.sweep.spec import Plan
import numpy as np

SUMMARY_FILE = 'summary.md'
#: Largest grid drawn cell by cell (pcolormesh); larger ones are drawn as an image.
MESH_CELLS = 250000
#: Most cells along a side of a heatmap image: about the axes' pixels at the figure's
#: size and 100 dpi.  A larger grid is merged in blocks of whole cells first: each image
#: cell is the mean over every run of its block (as a cell is over its samples), and
#: matplotlib draws a 1000 x 1000 grid with about 90 MB more than a 500 x 500 one.
IMAGE_SIDE = 500
_NUMBER = re.compile(r'(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?')


def rule_of(error: str) -> str:
    """Return an error message with its numbers replaced by '#', to count runs by rule."""
    return _NUMBER.sub('#', error)


class Summary:
    """
    Statistics of a sweep's table, accumulated part by part.

    :param plan: the sweep
    """

    def __init__(self, plan: Plan):
        self.plan = plan
        self.status = collections.Counter()
        self.rules = collections.Counter()
        self.stats = {m: [0, 0.0, 0.0, math.inf, -math.inf] for m in plan.metrics}
        self.heat = None
        if plan.combine == 'grid' and len(plan.grid_axes) == 2:
            cells = plan.grid_shape[0] * plan.grid_shape[1]
            self.heat = {m: (np.zeros(cells), np.zeros(cells)) for m in plan.metrics}

    def visit(self, table) -> None:
        """Take one part (a pyarrow table) of the result table."""
        status = table.column('status').to_pylist()
        self.status.update(status)
        errors = table.column('error').to_pylist()
        self.rules.update(rule_of(e) for e, s in zip(errors, status) if s != 'ok')
        ok = np.array([s == 'ok' for s in status], dtype=bool)
        run = table.column('run').to_numpy()
        for m in self.plan.metrics:
            col = table.column(m).to_numpy(zero_copy_only=False)
            v = np.asarray(col, dtype=float)
            sel = ok & np.isfinite(v)
            x = v[sel]
            st = self.stats[m]
            if len(x):
                n_b, mean_b = len(x), float(x.mean())
                m2_b = float(((x - mean_b) ** 2).sum())
                n_a, mean_a, m2_a = st[0], st[1], st[2]
                n = n_a + n_b
                delta = mean_b - mean_a
                st[0], st[1] = n, mean_a + delta * n_b / n
                st[2] = m2_a + m2_b + delta * delta * n_a * n_b / n
                st[3], st[4] = min(st[3], float(x.min())), max(st[4], float(x.max()))
            if self.heat is not None and len(x):
                # A part holds consecutive runs, so consecutive cells: add into that slice.
                cell = run[sel] // self.plan.samples
                c0, c1 = int(cell[0]), int(cell[-1]) + 1
                total, count = self.heat[m]
                total[c0:c1] += np.bincount(cell - c0, weights=x, minlength=c1 - c0)
                count[c0:c1] += np.bincount(cell - c0, minlength=c1 - c0)

    def markdown(self, wall: float, workers: str) -> str:
        """
        Return summary.md.

        :param wall: wall time of this invocation [s]
        :param workers: where it ran (for the record)
        """
        plan = self.plan
        runs = plan.runs
        lines = ['# Sweep summary', '']
        if plan.description:
            lines += [plan.description, '']
        lines += [f'- runs: {runs} ({plan.combine} of ' + ', '.join(
            f'{a.name} ({len(a.values)} values)' if not a.random else f'{a.name} ({a.kind})'
            for a in plan.axes) + (f'; {plan.samples} samples, seed {plan.seed}'
                                   if any(a.random for a in plan.axes) else '') + ')',
            f'- each run: {plan.scenario.duration:g} s, {plan.steps} steps of '
            f'{plan.scenario.params.time_step:g} s, solver {plan.scenario.solver}',
            '- status: ' + ', '.join(f'{s} {self.status[s]}' for s in ('ok', 'invalid', 'failed')
                                     if s in self.status or s == 'ok'),
            f'- ran on {workers}; this invocation took {wall:.1f} s', '']
        if self.rules:
            lines += ['## Runs not simulated, by rule', '', '| runs | rule |', '|---|---|']
            for rule, count in self.rules.most_common(20):
                lines.append(f'| {count} | {rule.replace("|", "/")} |')
            if len(self.rules) > 20:
                lines.append(f'| ... | {len(self.rules) - 20} more rules |')
            lines.append('')
        lines += ['## Metrics over the ok runs', '',
                  '| metric | unit | runs | min | mean | std | max |',
                  '|---|---|---|---|---|---|---|']
        for m in plan.metrics:
            n, mean, m2, lo, hi = self.stats[m]
            unit = METRICS[m][0]
            if n:
                std = math.sqrt(m2 / (n - 1)) if n > 1 else 0.0
                lines.append(f'| {m} | {unit} | {n} | {lo:.6g} | {mean:.6g} | {std:.6g} | '
                             f'{hi:.6g} |')
            else:
                lines.append(f'| {m} | {unit} | 0 | | | | |')
        lines.append('')
        return '\n'.join(lines)

    def heatmaps(self, out: str, dpi: int = 100) -> List[str]:
        """
        Write heatmap_METRIC.png per metric for a 2-D grid (mean over the samples).

        :returns: the file names written (none unless the grid has two axes)
        """
        if self.heat is None:
            return []
        from corexy_sim.errors import require
        require('matplotlib', 'the sweep heatmaps')
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        ay, ax = self.plan.grid_axes
        names = []
        for m in self.plan.metrics:
            total, count = self.heat[m]
            shape = self.plan.grid_shape
            large = total.size > MESH_CELLS
            merged = tuple(-(-side // IMAGE_SIDE) for side in shape) if large else (1, 1)
            total, count = (_merge_blocks(a, shape, merged) for a in (total, count))
            with np.errstate(invalid='ignore', divide='ignore'):
                grid = np.where(count > 0, total / np.maximum(count, 1), np.nan)
            fig, axes = plt.subplots(figsize=(6.4, 4.8))
            if not large:
                mesh = axes.pcolormesh(_edges(ax.values), _edges(ay.values), grid,
                                       shading='flat')
            else:
                # A large grid as an image (a mesh of 10^6 quads takes ~100 MB to draw);
                # the cells are then drawn evenly spaced between the end values.
                ex, ey = _edges(ax.values), _edges(ay.values)
                mesh = axes.imshow(grid, origin='lower', aspect='auto', interpolation='nearest',
                                   extent=(ex[0], ex[-1], ey[0], ey[-1]))
            unit = METRICS[m][0]
            what = 'mean over samples of ' if self.plan.samples > 1 else ''
            fig.colorbar(mesh, ax=axes, label=f'{what}{m} [{unit}]')
            axes.set_xlabel(ax.name)
            axes.set_ylabel(ay.name)
            blocks = f', cells merged {merged[0]} x {merged[1]}' if merged != (1, 1) else ''
            axes.set_title(f'{m}: {int(count.sum())} ok runs{blocks}')
            name = f'heatmap_{m}.png'
            fig.savefig(os.path.join(out, name), dpi=dpi)
            plt.close(fig)
            names.append(name)
        return names


def _merge_blocks(flat: np.ndarray, shape, block) -> np.ndarray:
    # Sums over blocks of block[0] x block[1] cells of a (rows, cols) grid given flat;
    # the last block of a side takes the cells left.  Returns (ceil(rows / b0), ...).
    grid = flat.reshape(shape)
    if block == (1, 1):
        return grid
    rows = np.add.reduceat(grid, np.arange(0, shape[0], block[0]), axis=0)
    return np.add.reduceat(rows, np.arange(0, shape[1], block[1]), axis=1)


def _edges(values: np.ndarray) -> np.ndarray:
    # Cell edges around sorted or unsorted centres: midpoints, ends mirrored.
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2.0
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def stats_dict(summary: Summary) -> Dict[str, Dict[str, float]]:
    """Return {metric: {runs, mean, min, max}} of a :class:`Summary` (for the API)."""
    out = {}
    for m, (n, mean, _, lo, hi) in summary.stats.items():
        out[m] = {'runs': n, 'mean': mean if n else math.nan, 'min': lo if n else math.nan,
                  'max': hi if n else math.nan}
    return out
