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
Sweep runs in this process (``workers=0``): metrics, invalid runs, chunking, resume.

The metrics are checked against one :class:`CoreXYDevice` per run stepped from a
Python loop (the scalar code path, which the batch reproduces to the bit).
"""

import copy
import math
import os

from corexy_sim.cli import main
from corexy_sim.device import CoreXYDevice
from corexy_sim.model.params import CoreXYParams
from corexy_sim.solvers import AT_X_MAX
from corexy_sim.sweep import from_dict, run_sweep
import numpy as np
import pytest
from sweep_util import assert_same_bits, read, SPEC, write_spec

pytest.importorskip('pyarrow', reason='the sweep extra (pyarrow) is missing')

#: Constant voltages from inside the dead zone (0.5 V: no motion) to well outside,
#: with a travel limit at x = 0.05 m that the fastest runs reach.
METRIC_SPEC = {
    'scenario': {'duration': 0.25, 'parameters': {'x_max': 0.05},
                 'input': {'constant': {'v1': 1.0, 'v2': 0.0}}},
    'axes': {'input.constant.v1': {'values': [0.5, 1.6, 3.0, 6.0]},
             'belt_tension_1': {'values': [0.8, 1.5]}},
    'metrics': ['final_x', 'final_y', 'final_vx', 'path_length', 'breakaway_time',
                'stuck_fraction_u', 'stuck_fraction_w', 'max_error', 'rms_error',
                'friction_energy', 'limits_hit'],
}


def _device_metrics(params, v1, v2, steps, reference=None):
    dev = CoreXYDevice(params)
    m = {'path_length': 0.0, 'friction_energy': 0.0, 'breakaway_time': math.nan,
         'stuck_fraction_u': 0, 'stuck_fraction_w': 0, 'limits_hit': False,
         'max_error': 0.0, 'sum2': 0.0}
    path = []
    x, y = dev.x, dev.y
    for k in range(steps):
        dev.step(v1, v2)
        s = dev.snapshot()
        m['path_length'] += math.hypot(s.x - x, s.y - y)
        m['friction_energy'] -= (s.friction_x * (s.x - x) + s.friction_y * (s.y - y)) / \
            params.pulley_radius
        if math.isnan(m['breakaway_time']) and (s.x != 0.0 or s.y != 0.0):
            m['breakaway_time'] = s.t
        m['stuck_fraction_u'] += s.stuck_u
        m['stuck_fraction_w'] += s.stuck_w
        m['limits_hit'] |= bool(dev.flags & AT_X_MAX)
        if reference is not None:
            d2 = (s.x - reference[k][0]) ** 2 + (s.y - reference[k][1]) ** 2
            m['max_error'] = max(m['max_error'], d2)
            m['sum2'] += d2
        path.append((s.x, s.y))
        x, y = s.x, s.y
    m.update(final_x=x, final_y=y, final_vx=dev.dx)
    m['stuck_fraction_u'] /= steps
    m['stuck_fraction_w'] /= steps
    m['max_error'] = math.sqrt(m['max_error'])
    m['rms_error'] = math.sqrt(m.pop('sum2') / steps)
    return m, path


def test_metrics_equal_a_device_loop_per_run(tmp_path):
    plan = from_dict(METRIC_SPEC)
    run_sweep(plan, str(tmp_path / 'out'), workers=0, chunk_size=3, log=None)
    rows = read(tmp_path / 'out' / 'results.parquet').to_pylist()
    assert [r['status'] for r in rows] == ['ok'] * 8
    base = CoreXYParams(x_max=0.05)
    _, reference = _device_metrics(base, 1.0, 0.0, plan.steps)
    for r in rows:
        params = base.replace(belt_tension_1=r['belt_tension_1'])
        want, _ = _device_metrics(params, r['input.constant.v1'], 0.0, plan.steps, reference)
        for name, value in want.items():
            got = r[name]
            if isinstance(value, float) and math.isnan(value):
                assert math.isnan(got), (r, name)
            elif name in ('final_x', 'final_y', 'path_length', 'breakaway_time'):
                assert got == value, (r, name, got, value)   # the same bits
            else:
                assert got == pytest.approx(value, rel=1e-12, abs=1e-15), (r, name)
    by_v = {(r['input.constant.v1'], r['belt_tension_1']): r for r in rows}
    # 0.5 V is inside the dead zone: no motion, no breakaway, no dissipation.
    assert by_v[(0.5, 0.8)]['path_length'] == 0.0
    assert math.isnan(by_v[(0.5, 0.8)]['breakaway_time'])
    assert by_v[(6.0, 0.8)]['limits_hit'] and by_v[(6.0, 0.8)]['final_x'] == 0.05
    assert all(r['friction_energy'] >= 0.0 for r in rows)


def test_invalid_and_failed_runs_are_reported_per_run_and_counted(tmp_path):
    spec = copy.deepcopy(METRIC_SPEC)
    spec['scenario']['parameters'] = {'x_max': 0.05, 'supply_voltage': math.inf}
    spec['axes'] = {
        # 1e307 V unsaturated: the first step would leave a non-finite state.
        'input.constant.v1': {'values': [1.6, 1e307, 3.0]},
        'mu_belt_1_kinetic': {'values': [0.2, 0.45]},     # 0.45 > its static 0.4
        'initial.x': {'values': [0.0, 0.01, 0.2]},          # 0.2 is beyond x_max
    }
    spec['metrics'] = ['final_x', 'path_length']
    plan = from_dict(spec)
    out = tmp_path / 'out'
    run_sweep(plan, str(out), workers=0, chunk_size=5, log=None, heatmaps=False)
    rows = read(out / 'results.parquet').to_pylist()
    assert len(rows) == 18
    for r in rows:
        if r['mu_belt_1_kinetic'] == 0.45:
            assert r['status'] == 'invalid'
            assert "'mu_belt_1_kinetic'" in r['error'] and 'mu_belt_1_static' in r['error']
        elif r['initial.x'] == 0.2:
            assert r['status'] == 'invalid' and 'initial.x' in r['error'] \
                and 'travel limits' in r['error']
        elif r['input.constant.v1'] == 1e307:
            assert r['status'] == 'failed' and 'non-finite' in r['error']
        else:
            assert r['status'] == 'ok' and r['error'] == '' and r['final_x'] > 0.0
        if r['status'] != 'ok':
            assert math.isnan(r['final_x'])
    # The good runs are the numbers of a sweep that never had the bad ones.
    clean = copy.deepcopy(spec)
    clean['axes'] = {'input.constant.v1': {'values': [1.6, 3.0]},
                     'mu_belt_1_kinetic': {'values': [0.2]},
                     'initial.x': {'values': [0.0, 0.01]}}
    run_sweep(from_dict(clean), str(tmp_path / 'clean'), workers=0, log=None, heatmaps=False)
    good = {(r['input.constant.v1'], r['initial.x']): (r['final_x'], r['path_length'])
            for r in read(tmp_path / 'clean' / 'results.parquet').to_pylist()}
    for r in rows:
        if r['status'] == 'ok':
            want = good[(r['input.constant.v1'], r['initial.x'])]
            assert (r['final_x'], r['path_length']) == want
    summary = (out / 'summary.md').read_text()
    assert 'ok 4, invalid 12, failed 2' in summary
    assert "| 9 | parameter 'mu_belt_1_kinetic' = # is invalid" in summary
    assert '| 3 | initial.x = # is invalid' in summary
    assert '| 2 |' in summary and 'non-finite' in summary


def test_the_table_does_not_depend_on_the_chunk_size(tmp_path):
    plan = from_dict(SPEC)
    files = []
    for size in (1, 7, None):
        out = tmp_path / f'chunk{size}'
        run_sweep(plan, str(out), workers=0, chunk_size=size, log=None, heatmaps=size == 1)
        files.append((out / 'results.parquet').read_bytes())
    assert files[0] == files[1] == files[2]
    names = sorted(os.listdir(tmp_path / 'chunk1'))
    # A 2-D grid (belt_tension_1 x mu_rail_x_kinetic; the samples are averaged).
    assert names == sorted(['results.parquet', 'spec.yaml', 'summary.md'] + [
        f'heatmap_{m}.png' for m in SPEC['metrics']])
    table = read(tmp_path / 'chunk1' / 'results.parquet')
    assert table.column_names == ['run', 'belt_tension_1', 'mu_rail_x_kinetic',
                                  'mu_belt_1_static'] + SPEC['metrics'] + ['status', 'error']


def test_interrupted_sweep_resumes_to_the_same_table(tmp_path, capsys):
    path = write_spec(tmp_path, SPEC)
    whole = tmp_path / 'whole'
    assert main(['sweep', path, '--out', str(whole), '--workers', '0', '-q',
                 '--no-heatmaps']) == 0
    plan = from_dict(SPEC)
    cut = tmp_path / 'cut'
    seen = []

    def stop_after_two_chunks(msg):
        seen.append(msg)
        if len([m for m in seen if '/24 runs' in m]) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(plan, str(cut), workers=0, chunk_size=4, log=stop_after_two_chunks,
                  progress_every=0.0, heatmaps=False)
    assert len(os.listdir(cut / 'parts')) == 2
    # Another spec cannot resume this folder.
    (tmp_path / 'other').mkdir()
    other = write_spec(tmp_path / 'other', dict(SPEC, seed=12))
    assert main(['sweep', other, '--out', str(cut), '--workers', '0', '--resume']) == 2
    assert "field '--resume'" in capsys.readouterr().err
    assert main(['sweep', path, '--out', str(cut), '--workers', '0', '--resume',
                 '--chunk-size', '5', '--no-heatmaps']) == 0
    assert '16 to run' in capsys.readouterr().err
    assert_same_bits(read(whole / 'results.parquet'), read(cut / 'results.parquet'))
    assert not (cut / 'parts').exists()
    assert main(['sweep', path, '--out', str(cut), '--workers', '0', '--resume']) == 0
    assert 'complete already' in capsys.readouterr().err


def test_a_one_run_sweep_ends_where_corexy_sim_run_ends(tmp_path):
    from corexy_sim.offline import runner, scenario
    spec = {'scenario': {'duration': 0.4, 'solver': 'exact',
                         'input': {'circle': {'amplitude': 2.5, 'frequency': 1.0}}},
            'axes': {'belt_tension_2': {'values': [1.7]}}, 'metrics': ['final_x', 'final_y']}
    run_sweep(from_dict(spec), str(tmp_path / 'out'), workers=0, log=None)
    row = read(tmp_path / 'out' / 'results.parquet').to_pylist()[0]
    scen = scenario.from_dict(dict(spec['scenario'], parameters={'belt_tension_2': 1.7}))
    traj = runner.run(scen.device(), scen.signal, scen.duration)
    assert (row['final_x'], row['final_y']) == (traj['x'][-1], traj['y'][-1])
    assert np.isfinite(row['final_x']) and row['final_x'] != 0.0


def test_trajectories_of_chosen_runs_are_kept_decimated(tmp_path):
    spec = copy.deepcopy(METRIC_SPEC)
    spec['trajectories'] = {'runs': [6, 1, 3], 'every': 10}
    plan = from_dict(spec)
    run_sweep(plan, str(tmp_path / 'out'), workers=0, chunk_size=3, log=None)
    rows = read(tmp_path / 'out' / 'results.parquet').to_pylist()
    tracks = read(tmp_path / 'out' / 'trajectories.parquet').to_pylist()
    assert sorted({t['run'] for t in tracks}) == [1, 3, 6]
    base = CoreXYParams(x_max=0.05)
    for run in (1, 3, 6):
        r = rows[run]
        mine = [t for t in tracks if t['run'] == run]
        dev = CoreXYDevice(base.replace(belt_tension_1=r['belt_tension_1']))
        want = []
        for k in range(plan.steps):
            dev.step(r['input.constant.v1'], 0.0)
            if (k + 1) % 10 == 0 or k + 1 == plan.steps:
                want.append((dev.t, dev.x, dev.y, dev.dx, dev.dy))
        assert [(t['t'], t['x'], t['y'], t['vx'], t['vy']) for t in mine] == want
        assert mine[-1]['x'] == r['final_x']


def test_a_large_grid_is_drawn_from_block_means_over_its_runs():
    # The heatmap of a grid larger than MESH_CELLS shows, per image cell, the mean
    # over every run of a block of cells: sums of the cells' totals and counts,
    # checked against a loop over the blocks (the last ones take the cells left).
    from corexy_sim.sweep.report import _merge_blocks
    rng = np.random.default_rng(5)
    shape, block = (7, 11), (3, 4)
    total = rng.normal(size=shape[0] * shape[1])
    got = _merge_blocks(total, shape, block)
    grid = total.reshape(shape)
    assert got.shape == (3, 3)
    for i in range(3):
        for j in range(3):
            want = grid[3 * i:3 * i + 3, 4 * j:4 * j + 4].sum()
            assert got[i, j] == pytest.approx(want, rel=1e-12)
    assert _merge_blocks(total, shape, (1, 1)).tolist() == grid.tolist()
