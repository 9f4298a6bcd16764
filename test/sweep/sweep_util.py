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

"""Shared pieces of the sweep tests: specs, bitwise table comparison, a direct batch run."""

import math
import os
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]

#: A small sweep with every kind of axis: 4 x 2 grid points x 3 draws = 24 runs, of
#: which mu_rail_x_kinetic = 0.5 (> its static 0.4) makes 12 invalid.
SPEC = {
    'scenario': {'duration': 0.3, 'input': {'circle': {'amplitude': 2.5, 'frequency': 1.0}}},
    'axes': {
        'belt_tension_1': {'linspace': [0.5, 3.0, 4]},
        'mu_rail_x_kinetic': {'values': [0.1, 0.5]},
        'mu_belt_1_static': {'uniform': [0.3, 0.6]},
    },
    'combine': 'grid',
    'samples': 3,
    'seed': 11,
    'metrics': ['final_x', 'final_y', 'path_length', 'breakaway_time', 'stuck_fraction_u',
                'limits_hit'],
}


def write_spec(folder, spec) -> str:
    """Write a spec as YAML into folder/spec.yaml and return the path."""
    import yaml
    path = os.path.join(str(folder), 'spec.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump(spec, f, sort_keys=False)
    return path


def run_alone(folder, spec) -> tuple:
    """
    Run a spec undisturbed, in this process without Dask (the reference of a test).

    :returns: (the spec file written into ``folder``, the path of its results.parquet)
    """
    from corexy_sim.cli import main
    path = write_spec(folder, spec)
    out = pathlib.Path(folder) / 'out'
    assert main(['sweep', path, '--out', str(out), '--workers', '0', '-q',
                 '--no-heatmaps']) == 0
    return path, out / 'results.parquet'


def read(path):
    """Return a Parquet file as a pyarrow table."""
    import pyarrow.parquet as pq
    return pq.read_table(str(path))


def bits(table) -> dict:
    """Return {column: comparable bits}: floats as their int64 patterns, nulls as None."""
    out = {}
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        if str(col.type) == 'double':
            arr = col.to_numpy(zero_copy_only=False).astype(np.float64)
            out[name] = arr.view(np.int64).tolist()
        else:
            out[name] = col.to_pylist()
    return out


def assert_same_bits(a, b) -> None:
    """Assert two result tables are equal bit for bit (NaN patterns included)."""
    assert a.schema.equals(b.schema), (a.schema, b.schema)
    ba, bb = bits(a), bits(b)
    for name in ba:
        assert ba[name] == bb[name], f'column {name} differs'


def direct_batch(table, spec) -> dict:
    """
    Run the ok rows of a result table in one BatchDevices call, without the sweep code.

    :returns: {'run', 'final_x', 'final_y', 'path_length'} of those runs
    """
    from corexy_sim.batch import BatchDevices
    from corexy_sim.model.params import CoreXYParams
    rows = table.to_pylist()
    ok = [r for r in rows if r['status'] == 'ok']
    axes = list(spec['axes'])
    params = [CoreXYParams(**{a: r[a] for a in axes}) for r in ok]
    batch = BatchDevices(params)
    circle = spec['scenario']['input']['circle']
    tau = params[0].time_step
    steps = int(math.ceil(spec['scenario']['duration'] / tau - 1e-9))
    # The same sampling as the signal's (circle: v0 cos(2 pi f t), v0 sin(2 pi f t)).
    a = 2.0 * np.pi * circle['frequency'] * (tau * np.arange(steps)) + 0.0
    volts = circle['amplitude'] * np.stack([np.cos(a), np.sin(a)], axis=1)
    # One call for all the steps, keeping the positions to sum the path in time order.
    rec = batch.run(np.repeat(volts[:, None, :], len(ok), axis=1), record=('x', 'y'))
    path = np.zeros(len(ok))
    x, y = np.zeros(len(ok)), np.zeros(len(ok))
    for k in range(steps):
        path += np.hypot(rec['x'][k] - x, rec['y'][k] - y)
        x, y = rec['x'][k], rec['y'][k]
    return {'run': [r['run'] for r in ok], 'final_x': batch.x, 'final_y': batch.y,
            'path_length': path}


def cli(*args, timeout=120, **kw):
    """Run ``corexy-sim`` in a subprocess with this worktree first on the path."""
    import subprocess
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, '-m', 'corexy_sim.cli', *map(str, args)],
                          cwd=str(ROOT), env=env, capture_output=True, text=True,
                          timeout=timeout, **kw)


def interrupted_outcome(returncode: int, err: str, out, whole) -> int:
    """
    Check a sweep that got SIGINT after its first part; return the parts it kept.

    Usually it stopped with its parts kept and says ``--resume``.  If every chunk and
    the merge were done before the signal was handled, DIR must be whole (results.parquet
    equal to ``whole``, no parts left) and the message must say so: then 0 is returned.
    """
    out = pathlib.Path(out)
    assert returncode == 130, err
    if (out / 'results.parquet').exists():
        assert 'the sweep was complete' in err, err
        assert not (out / 'parts').exists()
        assert_same_bits(whole, read(out / 'results.parquet'))
        return 0
    assert '--resume' in err, err
    kept = [p for p in (out / 'parts').iterdir() if p.suffix == '.parquet']
    assert kept
    return len(kept)
