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
The offline run loop: step a device through an input signal, stream or collect the rows.

:func:`stream` is the loop: the input is sampled one chunk of steps at a time,
each step reads a few floats off the device, and the device advances one
chunk per call (``CoreXYDevice.run(voltages)`` where the device has it, else a loop
over ``step()`` giving the same bits) and every chunk goes to the sinks as named
columns, so memory does not grow with the duration.  :func:`run`
collects the rows into a :class:`Trajectory` (in memory);
:func:`corexy_sim.offline.run_to_folder.run_to_folder` streams a scenario's outputs
(CSV, scenario.yaml, optional bag and plot) into a folder that is either
complete or untouched.  A sink that sets ``needs_states = True`` (the bag
writer) also gets every :class:`~corexy_sim.device.DeviceState` field of the
chunk.  Optional observers see the device after every step (they force the
step-by-step loop).
"""

from dataclasses import fields as _dataclass_fields
from itertools import chain
import math
import operator
import os
import re
from typing import Any, Callable, Dict, List, Optional, Sequence

from corexy_sim.device import CoreXYDevice, DeviceState
from corexy_sim.errors import CoreXYError, InputError
from corexy_sim.model.measurement import ColumnSensor, MeasurementParams
from corexy_sim.ros.messages import DEAD_ZONE_FIELDS
from corexy_sim.solvers import (AT_X_MAX, AT_X_MIN, AT_Y_MAX, AT_Y_MIN, STUCK_U, STUCK_W,
                                STUCK_X, STUCK_Y)
import numpy as np

#: The leading trajectory columns: time [s], position [m], velocity [m/s],
#: applied (saturated) voltages [V] and armature currents [A].
STATE_COLUMNS = ('t', 'x', 'y', 'vx', 'vy', 'v1', 'v2', 'i1', 'i2')
#: Every trajectory (and CSV) column: :data:`STATE_COLUMNS`, then the dead-zone
#: status of :data:`corexy_sim.ros.messages.DEAD_ZONE_FIELDS` (without the v1, v2
#: that already lead).  Booleans are 1 / 0.
COLUMNS = STATE_COLUMNS + tuple(f for f in DEAD_ZONE_FIELDS if f not in STATE_COLUMNS)
#: Columns holding booleans (written as 0 / 1).
BOOL_COLUMNS = ('stuck_x', 'stuck_y', 'stuck_u', 'stuck_w', 'saturated')
#: Most steps a run may have: beyond 2**53 the step index k of t = k T is no
#: longer exact in float arithmetic.
MAX_STEPS = 2 ** 53
#: The shortest CSV row (every field one digit) [bytes], for the free-space check.
MIN_CSV_ROW_BYTES = 2 * len(COLUMNS)
#: Rows kept for ``--plot`` at most (evenly spaced), whatever the duration.
PLOT_ROWS = 20000
#: Steps per chunk of a streamed run: the rows of one chunk (tuples, columns and
#: CSV strings, about 2 KB per step) are all the memory a run adds.
CHUNK = 4096
#: Memory a collected trajectory takes per step [bytes] (the row tuple, then columns).
COLLECT_BYTES_PER_STEP = 400
#: Runs of at least this many steps step with ``CoreXYDevice.run`` (compiled) and
#: write the CSV with the compiled formatter; shorter ones step in a Python loop
#: and format with ``%``.  Both give the same bits and the same text; loading numba
#: and the cached kernels costs about as much CPU as 80 000 interpreted steps, CSV only
#: or with the bag (where whole runs of either kind cross, ``bench/offline_run.py
#: --threshold``), and a short run never compiles anything.
COMPILED_MIN_STEPS = 80_000

#: A chunk of at least twice this many rows is formatted in two halves at once.
SPLIT_MIN_ROWS = 1024

#: Fields read off the device every step (flags decode into the stuck_* columns).
_PER_STEP = ('t', 'x', 'y', 'dx', 'dy', 'v1', 'v2', 'i1', 'i2', 'flags', 'tau_x', 'tau_y',
             'friction_x', 'friction_y', 'saturated')
#: Constant within a run (they change only with the parameters).
_PER_RUN = ('torque_bound_x', 'torque_bound_y', 'voltage_bound_sum', 'voltage_bound_diff')
_FLAG_BITS = {'stuck_x': STUCK_X, 'stuck_y': STUCK_Y, 'stuck_u': STUCK_U, 'stuck_w': STUCK_W}
_LIMIT_BITS = {'at_x_min': AT_X_MIN, 'at_x_max': AT_X_MAX, 'at_y_min': AT_Y_MIN,
               'at_y_max': AT_Y_MAX}
#: Every field of a :class:`~corexy_sim.device.DeviceState`, in its order.
STATE_FIELDS = tuple(f.name for f in _dataclass_fields(DeviceState))
#: Fields read off the device every step when a sink needs whole states (flags
#: decode into stuck_* and at_*; the bounds are per run).
#: Derived fields of a whole state, computed for the chunk at once from the fields
#: read (the device's properties, the same operations on the same floats).
_DERIVED = ('omega_1', 'omega_2', 'motor_torque_1', 'motor_torque_2', 'force_x', 'force_y')
_PER_STEP_FULL = tuple(f for f in STATE_FIELDS if f not in _FLAG_BITS and f not in _LIMIT_BITS
                       and f not in _PER_RUN and f not in _DERIVED) + ('flags',)
_RENAME = {'dx': 'vx', 'dy': 'vy'}

Signal = Callable[[float], Sequence[float]]
Progress = Callable[[int, int], None]
Observer = Callable[[CoreXYDevice], None]
#: A sink takes (index of the chunk's first step, {column: array of the chunk}).
Sink = Callable[[int, Dict[str, np.ndarray]], None]


class RunError(CoreXYError):
    """
    A run stopped on bad input part-way; the message names the field and the time.

    ``name`` is the field and ``rule`` the message.

    :param field: ``'input'`` (the signal) or ``'duration'``
    :param message: what is wrong
    """

    def __init__(self, field: str, message: str):
        self.field = self.name = field
        self.rule = message
        super().__init__(f'field {field!r}: {message}')


class Trajectory:
    """
    A run's rows, one per step, as named columns.

    ``traj['x']`` is a numpy array of shape (n,); ``traj.data`` the array of
    shape (n, len(columns)) in :data:`COLUMNS` order.  Row k is the state after
    step k + 1, at t = (k + 1) T, with the voltages applied during that step.
    """

    def __init__(self, columns: Dict[str, np.ndarray]):
        self.columns = tuple(COLUMNS)
        self._cols = {name: np.asarray(columns[name]) for name in COLUMNS}

    def __getitem__(self, name: str) -> np.ndarray:
        """Return column ``name``, shape (n,)."""
        return self._cols[name]

    def __len__(self) -> int:
        """Return the number of rows (steps)."""
        return len(self._cols['t'])

    @property
    def data(self) -> np.ndarray:
        """All columns as floats, shape (n, len(COLUMNS))."""
        return np.column_stack([self._cols[c].astype(float) for c in COLUMNS])


class CsvSink:
    """
    Write chunks of rows to a CSV file as they come (header line of :data:`COLUMNS`).

    Floats are ``'%.{digits}g' % value``; a column whose values all compare
    equal within a chunk is its first value repeated (so -0.0 after 0.0 prints
    ``0``), booleans ``1`` / ``0``.  A chunk is formatted at once by
    :func:`corexy_sim.offline.csvformat.format_rows` (compiled with numba, the
    same text; for 12 digits) or by one ``%`` over a row template.

    With the compiled formatter, a chunk's cells are copied at the call and
    formatted and written by a background thread
    (:class:`corexy_sim.offline.background.OrderedWorker`, chunks in order, at
    most :data:`~corexy_sim.offline.background.DEPTH` waiting), the rows of a
    chunk split over two threads where the process may use two cores (``split``): the
    formatter releases the GIL, so this overlaps the stepping and the bag.  An
    error of that thread (a full disk) is raised by a later call or by
    :meth:`close`; leaving the ``with`` block by an exception drops what was not
    written yet.  The text is the same either way.

    :param path: the file to create
    :param digits: significant digits of the float columns
    :param compiled: use the compiled formatter (where numba is there)
    :param background: format and write in background threads (None: with the
        compiled formatter, where :func:`~corexy_sim.offline.background.background_enabled`)
    :param split: format a chunk's two halves at once (where two cores are there);
        off where the main thread has work of its own (the bag): a third thread
        taking the GIL back twice a chunk would slow it more than it helps
    """

    def __init__(self, path: str, digits: int = 12, compiled: bool = True,
                 background: Optional[bool] = None, split: bool = True):
        self.fmt = f'%.{digits}g'
        self.digits = digits
        self.compiled = compiled
        from corexy_sim.offline.background import background_enabled, usable_cores
        if background is None:
            background = background_enabled()
        self.background = background
        # The halves at once only where two cores can take them (the CPU mask, once).
        self.split = split and usable_cores() >= 2
        self.rows = 0
        self._worker: Any = None
        self._helper: Any = None
        # Binary: the compiled formatter's bytes go out as they are.
        self._file = open(path, 'wb')
        self._file.write((','.join(COLUMNS) + '\n').encode('ascii'))

    def __call__(self, start: int, cols: Dict[str, np.ndarray]) -> None:
        """Append one chunk of rows (columns of equal length)."""
        n = len(cols['t'])
        if not n:
            return
        from corexy_sim.offline import csvformat
        fmt = self.fmt
        cells, kinds = [], []
        for name in COLUMNS:
            col = cols[name]
            if name in BOOL_COLUMNS:
                cells.append(col)
                kinds.append('bool')
            elif np.all(col == col[0]):
                cells.append(fmt % col[0])
                kinds.append('const')
            else:
                cells.append(col)
                kinds.append('float')
        if self.digits == csvformat.DIGITS and self.compiled and csvformat.compiled_available():
            prep = csvformat.prepare(cells, kinds, n)
            if self.background:
                self._submit(prep, n)
            else:
                self._file.write(csvformat.format_prepared(prep, 0, n))
        else:
            self._file.write(csvformat.format_percent(cells, kinds, self.fmt).encode('utf-8'))
        self.rows += n

    def _submit(self, prep: Any, n: int) -> None:
        from corexy_sim.offline.background import BackgroundFile, OrderedWorker
        from corexy_sim.offline.csvformat import format_prepared
        first = self._worker is None
        if first:
            # Formatting in one thread, the writes in another: chunk k + 1 is formatted
            # while chunk k is written.
            self._file = BackgroundFile(self._file, self._file.tell())
            self._worker = OrderedWorker(name='corexy-sim-csv')
        # Called by the formatting thread only (after this thread's header).
        write = self._file.write_owned
        half = n // 2
        if first or not self.split or half < SPLIT_MIN_ROWS:
            # The first chunk alone: numba loads the formatter's cached code once.
            self._worker.submit(lambda: write(format_prepared(prep, 0, n)))
            return
        if self._helper is None:
            from concurrent.futures import ThreadPoolExecutor
            self._helper = ThreadPoolExecutor(1, thread_name_prefix='corexy-sim-csv-half')
        helper = self._helper

        def both_halves() -> None:
            second = helper.submit(format_prepared, prep, half, n)
            write(format_prepared(prep, 0, half))
            write(second.result())
        self._worker.submit(both_halves)

    def close(self) -> None:
        """Write what is left, flush and close the file; raise a background error."""
        try:
            if self._worker is not None:
                self._worker.close()
        except BaseException:
            self.abort()
            raise
        self._stop_helper()
        self._file.close()

    def abort(self) -> None:
        """Drop what was not written yet, close the file."""
        if self._worker is not None:
            self._worker.abort()
        self._stop_helper()
        getattr(self._file, 'abort', self._file.close)()

    def _stop_helper(self) -> None:
        if self._helper is not None:
            self._helper.shutdown(wait=True, cancel_futures=True)
            self._helper = None

    def __enter__(self) -> 'CsvSink':
        """Return the sink."""
        return self

    def __exit__(self, kind, value, traceback) -> None:
        """Close the file; on an exception, drop what was not written yet."""
        if kind is None:
            self.close()
        else:
            self.abort()


class Collector:
    """
    Keep rows in memory: every one, or every ``stride``-th and the last (for a plot).

    :param stride: keep the rows whose step index is a multiple of it (1: all)
    :param last: index of the final step, always kept (None: not known)
    """

    def __init__(self, stride: int = 1, last: Optional[int] = None):
        self.stride, self.last = max(1, int(stride)), last
        self._chunks: List[Dict[str, np.ndarray]] = []

    def __call__(self, start: int, cols: Dict[str, np.ndarray]) -> None:
        """Keep the chunk's selected rows."""
        n = len(cols['t'])
        if self.stride == 1:
            keep = slice(None)
        else:
            idx = np.arange(start, start + n)
            keep = (idx % self.stride == 0) | (idx == self.last)
        self._chunks.append({k: np.asarray(cols[k])[keep] for k in COLUMNS})

    def trajectory(self) -> Trajectory:
        """Return the kept rows as a :class:`Trajectory`."""
        if not self._chunks:
            return Trajectory(_columns([], None))
        return Trajectory({name: np.concatenate([c[name] for c in self._chunks])
                           for name in COLUMNS})


def step_count(duration: float, time_step: float) -> int:
    """
    Return the number of steps that cover ``duration`` [s] with steps of ``time_step`` [s].

    A duration that is a whole number of steps up to rounding gives exactly that number;
    any positive duration gives at least one step.

    :raises InputError: if that number exceeds :data:`MAX_STEPS` (or is not finite)
    """
    steps = duration / time_step - 1e-9
    if not steps <= MAX_STEPS:
        raise InputError('duration', duration, f'gives {steps:.3g} steps of {time_step!r} s: '
                         f'at most {MAX_STEPS} (2**53) steps can be run')
    # Any positive duration covers at least one step (the 1e-9 allowance for
    # rounding must not round a tiny duration down to no step at all).
    return max(1 if duration > 0.0 else 0, int(math.ceil(steps)))


def stream(device: CoreXYDevice, signal: Signal, duration: float, sinks: Sequence[Sink] = (),
           progress: Optional[Progress] = None, observers: Sequence[Observer] = (),
           chunk: int = 5000, measurement: Optional[MeasurementParams] = None) -> int:
    """
    Step ``device`` through ``signal`` for ``duration`` seconds, handing rows to ``sinks``.

    Step k (k = 0, 1, ...) applies the voltages ``signal`` gives at the start
    of the step, t = t0 + k T (zero-order hold).  The signal is sampled once per
    chunk and the device advances a chunk per call (:func:`step_chunk`).
    Memory is one chunk of rows.

    :param device: the machine, in its initial state (it is stepped in place)
    :param signal: ``signal.sample(times)`` -> shape (n, 2) [V], or a callable
        ``t -> (v1, v2)`` [V]
    :param duration: simulated time [s]
    :param sinks: each called as ``sink(first_step, columns)`` after every chunk:
        the :data:`COLUMNS`, and with every :class:`~corexy_sim.device.DeviceState`
        field too if any sink has ``needs_states = True``
    :param progress: called as ``progress(steps_done, steps_total)`` after every chunk
    :param observers: each called with the device after every step (this makes
        the run step by step)
    :param chunk: steps per chunk
    :param measurement: a sensor model: the sinks get the measured rows
        (:class:`~corexy_sim.model.measurement.ColumnSensor`: quantized angles,
        noisy position, velocity and current; the applied voltages and the
        dead-zone status stay exact); None or ideal: the exact rows
    :returns: the number of steps run
    :raises RunError: if the signal gives a non-finite voltage, or a step would
        leave a non-finite state (the sinks have the chunks before it)
    """
    tau = device.params.time_step
    n = step_count(duration, tau)
    t0 = device.t
    observers = tuple(observers)
    states = any(getattr(sink, 'needs_states', False) for sink in sinks)
    compiled = n >= COMPILED_MIN_STEPS
    # The one place the sensor model enters: every sink sees the measured chunk.
    sensor = None
    if measurement is not None and not measurement.ideal:
        sensor = ColumnSensor(measurement, device.params.pulley_radius,
                              device.params.torque_constant)
    chunk = max(1, int(chunk))
    done = 0
    while done < n:
        end = min(n, done + chunk)
        times = t0 + tau * np.arange(done, end)
        volts = _sample(signal, times)
        cols = step_chunk(device, volts, states=states, observers=observers, times=times,
                          compiled=compiled)
        if sensor is not None:
            cols = sensor(cols)
        for sink in sinks:
            sink(done, cols)
        done = end
        if progress is not None:
            progress(done, n)
    return n


def step_chunk(device: CoreXYDevice, volts: np.ndarray, states: bool = False,
               observers: Sequence[Observer] = (),
               times: Optional[np.ndarray] = None,
               compiled: bool = True) -> Dict[str, np.ndarray]:
    """
    Advance ``device`` by one step per row of ``volts``; return the rows as columns.

    Uses ``device.run(volts)`` (one compiled call) where the device has it, no
    observer needs to see every step and ``compiled`` is set; else a loop over
    ``device.step``.  Both give the same bits.

    :param device: the machine (stepped in place)
    :param volts: finite voltage commands [V], shape (n, 2)
    :param states: also return every :class:`~corexy_sim.device.DeviceState` field
    :param observers: each called with the device after every step
    :param times: the start time of each step [s], shape (n,), for error messages
    :param compiled: use ``device.run`` where there is one
    :returns: {column: array (n,)}: the :data:`COLUMNS` (``vx``, ``vy`` are ``dx``,
        ``dy``), and with ``states`` the state fields
    :raises RunError: if a step would leave a non-finite state
    """
    volts = np.asarray(volts, dtype=float).reshape(-1, 2)
    run = getattr(device, 'run', None)
    if run is not None and compiled and not observers:
        try:
            traj = run(volts)
        except InputError as e:
            # run() names the row (voltages[k]) of the step that failed.
            row = re.fullmatch(r'voltages\[(\d+)\]', str(e.name))
            at = f'at t = {times[int(row.group(1))]!r} s: ' if row and times is not None else ''
            raise RunError('input', f'{at}{e}') from None
        return _trajectory_columns(traj, states)
    return _loop_columns(device, volts, states, observers, times)


def _loop_columns(device, volts, states, observers, times) -> Dict[str, np.ndarray]:
    names = _PER_STEP_FULL if states else _PER_STEP
    # One C call reads the whole row.
    read_row = operator.attrgetter(*names)
    step = device.step
    rows = [None] * len(volts)
    for j, (v1, v2) in enumerate(volts.tolist()):
        try:
            step(v1, v2)
        except InputError as e:
            at = f'at t = {times[j]!r} s: ' if times is not None else ''
            raise RunError('input', f'{at}{e}') from None
        for obs in observers:
            obs(device)
        rows[j] = read_row(device)
    return _columns(rows, device, names)


#: The state fields the CSV columns come from (a Trajectory has one array per field).
_CSV_STATE_FIELDS = ('t', 'x', 'y', 'dx', 'dy', 'v1', 'v2', 'i1', 'i2') + tuple(
    f for f in DEAD_ZONE_FIELDS if f not in ('v1', 'v2'))


def _trajectory_columns(traj: Any, states: bool) -> Dict[str, np.ndarray]:
    # A Trajectory of CoreXYDevice.run: one (n,) array per DeviceState field.
    cols = {name: np.asarray(getattr(traj, name))
            for name in (STATE_FIELDS if states else _CSV_STATE_FIELDS)}
    cols['vx'], cols['vy'] = cols['dx'], cols['dy']
    return cols


def _sample(signal, times: np.ndarray) -> np.ndarray:
    if hasattr(signal, 'sample'):
        with np.errstate(over='ignore', invalid='ignore'):
            volts = np.asarray(signal.sample(times), dtype=float).reshape(len(times), 2)
    else:
        volts = np.array([tuple(signal(t)) for t in times.tolist()], dtype=float)
        volts = volts.reshape(len(times), 2)
    bad = ~np.isfinite(volts).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise RunError('input', f'at t = {times[k]!r} s the signal gives (v1, v2) = '
                       f'{tuple(volts[k].tolist())!r} V: must be finite')
    return volts


def run(device: CoreXYDevice, signal: Signal, duration: float,
        progress: Optional[Progress] = None,
        observers: Sequence[Observer] = (), chunk: int = 5000) -> Trajectory:
    """
    Step ``device`` through ``signal`` for ``duration`` seconds, keep every row in memory.

    As :func:`stream` (same arguments); for long runs write to a folder with
    :func:`corexy_sim.offline.run_to_folder.run_to_folder` instead, whose memory does not grow
    with the duration.

    :returns: one row per step
    :raises InputError: naming ``duration`` if the rows would not fit in memory
    """
    n = step_count(duration, device.params.time_step)
    need = n * COLLECT_BYTES_PER_STEP
    available = _available_memory()
    if available is not None and need > available:
        raise InputError('duration', duration, f'gives {n} steps, about {need / 1e9:.3g} GB '
                         f'in memory, more than the {available / 1e9:.3g} GB available: '
                         'stream the run to a folder (offline.run_to_folder, corexy-sim run)')
    collect = Collector()
    stream(device, signal, duration, sinks=(collect,), progress=progress,
           observers=observers, chunk=chunk)
    return collect.trajectory()


def _available_memory() -> Optional[int]:
    try:
        return os.sysconf('SC_AVPHYS_PAGES') * os.sysconf('SC_PAGE_SIZE')
    except (AttributeError, OSError, ValueError):
        return None


def _columns(rows, dev, names=_PER_STEP) -> Dict[str, np.ndarray]:
    n = len(rows)
    # One pass over the flattened rows: half the time of np.array(rows).
    table = np.fromiter(chain.from_iterable(rows), dtype=float,
                        count=n * len(names)).reshape(n, len(names))
    cols = {}
    for j, name in enumerate(names):
        cols[_RENAME.get(name, name)] = table[:, j]
    flags = cols.pop('flags').astype(np.int64)
    for name, bit in _FLAG_BITS.items():
        cols[name] = (flags & bit) != 0
    cols['saturated'] = cols['saturated'] != 0.0
    for name in _PER_RUN:
        cols[name] = np.full(n, float(getattr(dev, name)) if dev is not None else 0.0)
    if 'step_count' in cols:
        # Whole states: the DeviceState names and types as well.
        for name, bit in _LIMIT_BITS.items():
            cols[name] = (flags & bit) != 0
        cols['step_count'] = cols['step_count'].astype(np.int64)
        cols['dx'], cols['dy'] = cols['vx'], cols['vy']
        cols.update(_derived(cols, dev))
    return cols


def _derived(cols: Dict[str, np.ndarray], dev: Any) -> Dict[str, np.ndarray]:
    # CoreXYDevice's properties (omega_1 = (dx + dy) / r, ...), for a chunk at once.
    r = dev.params.pulley_radius if dev is not None else 1.0
    kt = dev.params.torque_constant if dev is not None else 1.0
    return {'omega_1': (cols['dx'] + cols['dy']) / r, 'omega_2': (cols['dx'] - cols['dy']) / r,
            'motor_torque_1': kt * cols['i1'], 'motor_torque_2': kt * cols['i2'],
            'force_x': cols['tau_x'] / r, 'force_y': cols['tau_y'] / r}
