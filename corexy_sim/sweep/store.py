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
A sweep's folder: the expanded spec, one Parquet part per finished chunk, the table.

Layout of DIR while a sweep runs::

    spec.yaml                      the expanded spec (written first)
    parts/runs-START-STOP.parquet  one per finished chunk, written atomically

When every run has a part, the parts are merged in run order into
``results.parquet`` (row groups of :data:`ROW_GROUP` rows, so the file does not
depend on the chunk size) and removed.  ``--resume`` reads the parts present and
runs only the missing ranges.  Nothing here holds more than one part in memory.
"""

import os
import re
from typing import Dict, Iterator, List, Tuple

from corexy_sim.errors import require
from corexy_sim.offline.output import record_written, signals_held
from corexy_sim.sweep.spec import Plan, SpecError
import numpy as np

#: Rows per row group of results.parquet.
ROW_GROUP = 65536
SPEC_FILE, RESULTS_FILE, PARTS_DIR = 'spec.yaml', 'results.parquet', 'parts'
TRAJECTORIES_FILE = 'trajectories.parquet'
_PART = re.compile(r'^runs-(\d{12})-(\d{12})\.parquet$')
SWEEP_EXTRA = 'pip install ".[sweep]" in the corexy_sim source folder'


def pyarrow():
    """Return ``(pyarrow, pyarrow.parquet)`` or raise MissingExtra."""
    from corexy_sim.errors import MissingExtra
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise MissingExtra('pyarrow', 'corexy-sim sweep (Parquet results)', SWEEP_EXTRA) \
            from None
    return pa, pq


def schema(plan: Plan):
    """Return the result table's Arrow schema: run, axes, metrics, status, error."""
    pa, _ = pyarrow()
    fields = [pa.field('run', pa.int64(), nullable=False)]
    fields += [pa.field(a, pa.float64(), nullable=False) for a in plan.axis_names]
    fields += [pa.field(m, pa.bool_() if m == 'limits_hit' else pa.float64())
               for m in plan.metrics]
    fields += [pa.field('status', pa.string(), nullable=False),
               pa.field('error', pa.string(), nullable=False)]
    return pa.schema(fields)


def to_table(plan: Plan, cols: Dict[str, object]):
    """Return a chunk's columns (:func:`corexy_sim.sweep.tasks.run_chunk`) as a table."""
    pa, _ = pyarrow()
    sch = schema(plan)
    arrays = []
    for f in sch:
        value = cols[f.name]
        if f.name == 'limits_hit':
            ok = np.array([s == 'ok' for s in cols['status']])
            arrays.append(pa.array(np.asarray(value, dtype=bool), mask=~ok, type=f.type))
        elif f.name in ('status', 'error'):
            arrays.append(pa.array(value, type=f.type))
        else:
            arrays.append(pa.array(np.asarray(value), type=f.type))
    return pa.Table.from_arrays(arrays, schema=sch)


def write_spec(out: str, plan: Plan) -> None:
    """Write DIR/spec.yaml (the expanded spec), atomically."""
    yaml = require('yaml', 'writing spec.yaml')
    text = yaml.safe_dump(plan.to_dict(), sort_keys=False, default_flow_style=None, width=99)
    _atomic_write(os.path.join(out, SPEC_FILE), text.encode('utf-8'))


def check_resume(out: str, plan: Plan) -> None:
    """
    Check that DIR holds a sweep of this very spec.

    :raises SpecError: naming ``--resume`` if spec.yaml is missing or differs
    """
    from corexy_sim.offline.scenario import read_yaml
    path = os.path.join(out, SPEC_FILE)
    try:
        stored = read_yaml(path, 'spec.yaml')
    except (OSError, ValueError) as e:
        raise SpecError('--resume', f'{path} cannot be read ({e}): DIR holds no sweep to '
                        'resume') from None
    yaml = require('yaml', 'reading spec.yaml')
    # Compare through the same YAML round trip as the stored file, in order (the
    # axes' order is the grid's order and the columns').
    now = yaml.safe_load(yaml.safe_dump(plan.to_dict(), sort_keys=False))
    if yaml.safe_dump(stored, sort_keys=False) != yaml.safe_dump(now, sort_keys=False):
        keys = [k for k in now if stored.get(k) != now.get(k)] if isinstance(stored, dict) \
            else ['(top level)']
        keys = keys or ['the order of the axes']
        raise SpecError('--resume', f'{path} is another sweep (differs in: '
                        f'{", ".join(keys)}); resume with the spec it was started with')


def _atomic_write(path: str, data: bytes) -> None:
    tmp = f'{path}.tmp-{os.getpid()}'
    with open(tmp, 'wb') as f:
        f.write(data)
    os.replace(tmp, path)


def part_name(start: int, stop: int) -> str:
    """Return the file name of the part holding runs start .. stop - 1."""
    return f'runs-{start:012d}-{stop:012d}.parquet'


def write_part(out: str, plan: Plan, start: int, stop: int, cols: Dict[str, object]) -> None:
    """Write one finished chunk as DIR/parts/runs-START-STOP.parquet, atomically."""
    _, pq = pyarrow()
    folder = os.path.join(out, PARTS_DIR)
    os.makedirs(folder, exist_ok=True)
    if 'trajectories' in cols:
        # Before the runs' part: a part present means its trajectories are complete.
        path = os.path.join(folder, 'traj-' + part_name(start, stop))
        tmp = f'{path}.tmp-{os.getpid()}'
        pq.write_table(_track_table(cols['trajectories']), tmp)
        os.replace(tmp, path)
    path = os.path.join(folder, part_name(start, stop))
    tmp = f'{path}.tmp-{os.getpid()}'
    pq.write_table(to_table(plan, cols), tmp)
    os.replace(tmp, path)


def _track_table(cols):
    pa, _ = pyarrow()
    arrays = [pa.array(np.asarray(cols['run'], dtype=np.int64))]
    arrays += [pa.array(np.asarray(cols[k], dtype=float)) for k in ('t', 'x', 'y', 'vx', 'vy')]
    return pa.Table.from_arrays(arrays, names=['run', 't', 'x', 'y', 'vx', 'vy'])


def done_ranges(out: str, runs: int) -> List[Tuple[int, int]]:
    """
    Return the (start, stop) run ranges DIR/parts holds, sorted.

    :raises SpecError: naming ``--resume`` if parts overlap or lie beyond the sweep
    """
    folder = os.path.join(out, PARTS_DIR)
    ranges = []
    if os.path.isdir(folder):
        for name in os.listdir(folder):
            m = _PART.match(name)
            if m:
                ranges.append((int(m.group(1)), int(m.group(2))))
    ranges.sort()
    end = 0
    for a, b in ranges:
        if a < end or not a < b <= runs:
            raise SpecError('--resume', f'{folder} holds part {part_name(a, b)} that overlaps '
                            f"another or lies beyond the {runs} runs: not this sweep's parts")
        end = b
    return ranges


def missing_ranges(done: List[Tuple[int, int]], runs: int) -> List[Tuple[int, int]]:
    """Return the run ranges not in ``done`` (sorted, disjoint), covering 0 .. runs - 1."""
    out, pos = [], 0
    for a, b in done:
        if a > pos:
            out.append((pos, a))
        pos = b
    if pos < runs:
        out.append((pos, runs))
    return out


def iter_parts(out: str, runs: int) -> Iterator:
    """Yield each part's table in run order (one in memory at a time)."""
    _, pq = pyarrow()
    for a, b in done_ranges(out, runs):
        yield pq.read_table(os.path.join(out, PARTS_DIR, part_name(a, b)))


def merge(out: str, plan: Plan, visit=None, before_commit=None) -> None:
    """
    Merge the parts in run order into DIR/results.parquet, then remove them.

    results.parquet is put in place last, with the terminating signals held off
    until the parts are gone: its presence means DIR is complete.  Anything that
    stops the merge earlier leaves the parts for ``--resume``.

    :param visit: called with each table in run order (for the summary), or None
    :param before_commit: called once the merged table and the trajectories are
        written, before results.parquet appears (the summary, the heatmaps), or None
    :raises RuntimeError: if a run has no part (a bug: the caller ran them all)
    """
    if missing_ranges(done_ranges(out, plan.runs), plan.runs):
        raise RuntimeError('merge called with runs missing')
    path = os.path.join(out, RESULTS_FILE)
    tmp = f'{path}.tmp-{os.getpid()}'
    try:
        _merge_parts(out, plan, tmp, visit)
        if plan.trajectory_runs:
            _merge_tracks(out, plan)
        if before_commit is not None:
            before_commit()
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    with signals_held():
        os.replace(tmp, path)
        _remove_parts(out, plan)
        record_written(out)


def _merge_parts(out: str, plan: Plan, tmp: str, visit) -> None:
    pa, pq = pyarrow()
    pending = []
    count = 0
    with pq.ParquetWriter(tmp, schema(plan)) as writer:
        for table in iter_parts(out, plan.runs):
            if visit is not None:
                visit(table)
            pending.append(table)
            count += table.num_rows
            while count >= ROW_GROUP:
                whole = pa.concat_tables(pending).combine_chunks()
                writer.write_table(whole.slice(0, ROW_GROUP), row_group_size=ROW_GROUP)
                rest = whole.slice(ROW_GROUP)
                pending, count = [rest], rest.num_rows
        if count:
            writer.write_table(pa.concat_tables(pending).combine_chunks(),
                               row_group_size=ROW_GROUP)
    # The merge's buffers go back to the system (pyarrow's pool would keep them).
    pa.default_memory_pool().release_unused()


def _remove_parts(out: str, plan: Plan) -> None:
    folder = os.path.join(out, PARTS_DIR)
    for a, b in done_ranges(out, plan.runs):
        os.remove(os.path.join(folder, part_name(a, b)))
        track = os.path.join(folder, 'traj-' + part_name(a, b))
        if os.path.exists(track):
            os.remove(track)
    for name in os.listdir(folder):   # stale temporaries of an interrupted write
        if '.tmp-' in name:
            os.remove(os.path.join(folder, name))
    os.rmdir(folder)


def _merge_tracks(out: str, plan: Plan) -> None:
    # DIR/trajectories.parquet: the kept runs' rows in run order, then time.
    _, pq = pyarrow()
    folder = os.path.join(out, PARTS_DIR)
    path = os.path.join(out, TRAJECTORIES_FILE)
    tmp = f'{path}.tmp-{os.getpid()}'
    writer = None
    try:
        for a, b in done_ranges(out, plan.runs):
            track = os.path.join(folder, 'traj-' + part_name(a, b))
            if not os.path.exists(track):
                continue
            table = pq.read_table(track)
            if writer is None:
                writer = pq.ParquetWriter(tmp, table.schema)
            writer.write_table(table)
    finally:
        if writer is not None:
            writer.close()
    if writer is not None:
        os.replace(tmp, path)
