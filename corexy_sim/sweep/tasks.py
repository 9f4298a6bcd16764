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
One chunk of a sweep: a range of runs stepped by one BatchDevices, metrics in place.

This is what a Dask task runs (:func:`run_chunk`), and what the in-process path
calls directly; it needs numpy and corexy_sim only.  A run whose values break a
rule (a kinetic coefficient above the static one after a draw, an initial
position beyond the travel limits, an input the signal refuses) is marked
``invalid`` with the rule and left out of the batch; a run whose step would leave
a non-finite state is found by splitting the batch and marked ``failed``.
Devices never interact, so the other runs' numbers do not depend on which runs
share their batch.
"""

from typing import Dict, List, Optional

from corexy_sim.batch import BatchDevices, coefficient_table, set_run_threads
from corexy_sim.errors import InputError
from corexy_sim.model.params import PARAMETER_NAMES
from corexy_sim.offline import signals
from corexy_sim.solvers.common import COEF_INDEX
from corexy_sim.sweep.metrics import Accumulator, REFERENCE_METRICS
from corexy_sim.sweep.spec import input_arguments, Plan
import numpy as np

#: Floats one chunk holds at once for a block of steps: the voltages and the states
#: recorded for the metrics (64 MB); the block is as many steps as fit.
VOLTAGE_BUDGET = 1 << 23

STATUS_OK, STATUS_INVALID, STATUS_FAILED = 'ok', 'invalid', 'failed'
#: Columns of DIR/trajectories.parquet: run index, time [s], position [m], velocity [m/s].
TRACK_COLUMNS = ('run', 't', 'x', 'y', 'vx', 'vy')


def _input_signal(shape: str, args: dict):
    return getattr(signals, shape)(**args)


def reference_path(plan: Plan) -> np.ndarray:
    """
    Return the path of the run at the scenario's own values, shape (steps, 2) [m].

    :param plan: the sweep
    """
    scen = plan.scenario
    batch = BatchDevices([scen.params], solver=scen.solver, x=scen.x0, y=scen.y0)
    tau = scen.params.time_step
    out = np.empty((plan.steps, 2))
    block = 1 << 16
    for b0 in range(0, plan.steps, block):
        b1 = min(plan.steps, b0 + block)
        volts = scen.signal.sample(tau * np.arange(b0, b1))
        rec = batch.run(volts[:, None, :], record=('x', 'y'))
        out[b0:b1, 0] = rec['x'][:, 0]
        out[b0:b1, 1] = rec['y'][:, 0]
    return out


def run_chunk(plan: Plan, start: int, stop: int, reference: Optional[np.ndarray] = None,
              threads: Optional[int] = None) -> Dict[str, object]:
    """
    Run the sweep's runs start .. stop - 1 and return their rows as columns.

    The chunk's parameter sets are checked and turned into solver coefficients
    column-wise (:func:`corexy_sim.batch.coefficient_table`: no
    :class:`CoreXYParams` per run; an invalid run's error is the one its set
    raises), the initial positions checked column-wise, one input signal built
    per distinct set of input values.

    :param plan: the sweep
    :param start: first run index
    :param stop: one past the last
    :param reference: :func:`reference_path` when a metric needs it
    :param threads: numba threads the chunk's batch is stepped on, set for the
        calling thread (:func:`corexy_sim.batch.set_run_threads`: a pool of worker
        threads in one process gives each its share of the cores); None keeps the
        thread's count
    :returns: {``run``: int64 (n,), each axis: float64 (n,), each metric: (n,),
        ``status``: list of n str, ``error``: list of n str}
    """
    if threads is not None:
        set_run_threads(threads)
    n = stop - start
    values = plan.values(start, stop)
    scen = plan.scenario
    error = [''] * n
    param_axes = [a for a in plan.axis_names if a in PARAMETER_NAMES]
    x0 = values['initial.x'] if 'initial.x' in values else np.full(n, scen.x0)
    y0 = values['initial.y'] if 'initial.y' in values else np.full(n, scen.y0)
    table, errors = coefficient_table({a: values[a] for a in param_axes}, n=n,
                                      solver=scen.solver, base=scen.params)
    invalid = np.zeros(n, dtype=bool)
    for i, e in errors.items():
        invalid[i] = True
        error[i] = ' '.join(str(e).split())
    _check_initial(table, x0, y0, invalid, error)
    signal_list, signal_of = _signals(plan, values, invalid, error)
    status = [STATUS_INVALID if bad else STATUS_OK for bad in invalid.tolist()]
    results = {m: (np.zeros(n, dtype=bool) if m == 'limits_hit' else np.full(n, np.nan))
               for m in plan.metrics}
    good = np.flatnonzero(~invalid)
    tracks: List[Dict[str, np.ndarray]] = []
    if len(good):
        ref = reference if set(plan.metrics) & set(REFERENCE_METRICS) else None
        record = {r - start for r in plan.trajectory_runs if start <= r < stop}
        _simulate(plan, good, table, x0, y0, signal_list, signal_of, ref, results, status,
                  error, record, tracks)
    out: Dict[str, object] = {'run': np.arange(start, stop, dtype=np.int64)}
    out.update(values)
    out.update(results)
    out['status'] = status
    out['error'] = error
    if tracks:
        cols = {k: np.concatenate([t[k] for t in tracks]) for k in TRACK_COLUMNS}
        cols['run'] = cols['run'] + start
        order = np.lexsort((cols['t'], cols['run']))   # by run, then time
        out['trajectories'] = {k: v[order] for k, v in cols.items()}
    return out


def _check_initial(table, x0, y0, invalid, error) -> None:
    # Runs whose initial position lies beyond their travel limits (the first rule a
    # run breaks is its error: the parameters', then x, then y).
    for name, pos, low_name, high_name in (('initial.x', x0, 'x_min', 'x_max'),
                                           ('initial.y', y0, 'y_min', 'y_max')):
        low, high = table[:, COEF_INDEX[low_name]], table[:, COEF_INDEX[high_name]]
        outside = ~invalid & ~((low <= pos) & (pos <= high))
        for i in np.flatnonzero(outside).tolist():
            e = InputError(name, float(pos[i]), f'must be within the travel limits '
                           f'[{float(low[i])!r}, {float(high[i])!r}]')
            error[i] = ' '.join(str(e).split())
        invalid |= outside


def _signals(plan, values, invalid, error):
    # One signal per distinct combination of the input axes' values (the scenario's
    # own without input axes); returns (signals, run -> signal index (n,)).
    scen = plan.scenario
    n = len(invalid)
    input_axes = [a for a in plan.axis_names if a.startswith('input.')]
    signal_of = np.zeros(n, dtype=np.intp)
    if not input_axes:
        combos, first, inverse = [()], np.zeros(1, dtype=np.intp), np.zeros(n, dtype=np.intp)
    else:
        keys = np.ascontiguousarray(np.stack([values[a] for a in input_axes], axis=1))
        _u, first, inverse = np.unique(keys.view(np.dtype((np.void, 8 * len(input_axes)))),
                                       return_index=True, return_inverse=True)
        combos = [tuple(keys[k].tolist()) for k in first.tolist()]
        inverse = inverse.reshape(-1)
    shape = next(iter(scen.input_spec))
    signal_list = []
    slot_of = np.full(len(combos), -1, dtype=np.intp)
    for u, key in enumerate(combos):
        runs = np.flatnonzero((inverse == u) & ~invalid)
        if not len(runs):
            continue
        try:
            args = input_arguments(scen.input_spec, dict(zip(input_axes, key)))
            sig = _input_signal(shape, args) if key else scen.signal
            t_peak, peak = sig.peak(scen.duration)
            if not np.isfinite(peak):
                raise signals.SignalError(f'the input reaches |v| = {peak!r} V at t = '
                                          f'{t_peak!r} s: must stay finite')
        except (InputError, signals.SignalError) as e:
            text = ' '.join(str(e).split())
            for i in runs.tolist():
                error[i] = text
            invalid[runs] = True
            continue
        slot_of[u] = len(signal_list)
        signal_list.append(sig)
    signal_of[:] = np.maximum(slot_of[inverse], 0)
    return signal_list, signal_of


def _simulate(plan, idx, table, x0, y0, signal_list, signal_of, reference, results, status,
              error, record=frozenset(), tracks=None) -> None:
    # Step the runs idx together; on a refused step, split (devices never
    # interact, so each half reproduces its runs' numbers) down to the run at fault.
    scen = plan.scenario
    try:
        batch = BatchDevices.from_table(table[idx], solver=scen.solver, x=x0[idx], y=y0[idx])
        acc = Accumulator(plan.metrics, x0[idx], y0[idx], table[idx, COEF_INDEX['radius']],
                          scen.params.time_step, reference)
        kept = [k for k, i in enumerate(idx.tolist()) if i in record]
        rows = _step_all(plan, batch, acc, idx, signal_list, signal_of, kept)
    except InputError as e:
        if len(idx) == 1:
            i = int(idx[0])
            status[i] = STATUS_FAILED
            error[i] = ' '.join(str(e).split())
            return
        half = len(idx) // 2
        for part in (idx[:half], idx[half:]):
            _simulate(plan, part, table, x0, y0, signal_list, signal_of, reference, results,
                      status, error, record, tracks)
        return
    for m, v in acc.result().items():
        results[m][idx] = v
    if kept and tracks is not None:
        # Rows of a batch that completed only (a refused batch is split and re-run).
        runs = np.asarray(idx[kept], dtype=np.int64)      # chunk-local; run_chunk adds start
        n_rows = len(rows['t'])
        tracks.append({'run': np.tile(runs, n_rows), 't': np.repeat(rows['t'], len(kept)),
                       **{k: np.concatenate(rows[k]) for k in ('x', 'y', 'vx', 'vy')}})


def _step_all(plan, batch, acc, idx, signal_list, signal_of, kept) -> dict:
    # Steps the batch through the whole duration in blocks of BatchDevices.run (one
    # compiled call per block), the metrics reading the recorded states.  Returns the
    # decimated rows of the devices ``kept`` (every plan.trajectory_every steps and
    # the last one).
    rows = {'t': [], 'x': [], 'y': [], 'vx': [], 'vy': []}
    every = plan.trajectory_every
    tau = plan.scenario.params.time_step
    steps = plan.steps
    slots, inverse = np.unique(signal_of[idx], return_inverse=True)
    n = len(idx)
    names = acc.needs() + (('dx', 'dy') if kept else ())
    per_step = n * (2 + len(names)) + 2 * len(slots)
    block = max(1, min(steps, VOLTAGE_BUDGET // per_step))
    for b0 in range(0, steps, block):
        b1 = min(steps, b0 + block)
        times = tau * np.arange(b0, b1)
        # The same sampling as corexy-sim run (runner.stream): signal.sample(times).
        sampled = np.stack([np.asarray(signal_list[s].sample(times), dtype=float)
                            for s in slots.tolist()])        # (signals, steps, 2)
        if len(slots) == 1:
            volts = np.broadcast_to(sampled[0][:, None, :], (b1 - b0, n, 2))
        else:
            volts = sampled[inverse].transpose(1, 0, 2)
        try:
            rec = batch.run(volts, record=names)
            rec['steps'] = b1 - b0
        except InputError as e:
            raise InputError(e.name, e.value, f'{e.rule} (block from t = {times[0]!r} s)') \
                from None
        acc.update_block(rec, batch)
        if kept:
            for j in range(b0 + 1, b1 + 1):
                if j % every == 0 or j == steps:
                    k = j - b0 - 1
                    rows['t'].append(j * tau)
                    for name, key in (('x', 'x'), ('y', 'y'), ('vx', 'dx'), ('vy', 'dy')):
                        rows[name].append(rec[key][k][kept])
    rows['t'] = np.array(rows['t'])
    return rows
