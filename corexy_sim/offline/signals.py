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
Input signals for offline runs: motor voltages as functions of time.

Every signal is a callable ``signal(t) -> (v1, v2)`` [V] of the time t [s], and
also samples many times at once: ``signal.sample(times)`` takes an array of
shape (n,) [s] and returns an array of shape (n, 2) [V] (columns v1, v2).

The shapes are the article's Section 4 inputs (piecewise rectangular, ramp and
the harmonic "circle"), a constant, and a table read from CSV (zero-order hold).
Only numpy and the standard library are used.
"""

import codecs
import csv
import math
import os
from typing import Iterable, Sequence, Tuple, Union

from corexy_sim.errors import CoreXYError, short_repr
import numpy as np

PathLike = Union[str, os.PathLike]


class SignalError(CoreXYError):
    """A signal definition is invalid; the message says what and where."""


class Signal:
    """Base class: ``signal(t)`` and ``signal.sample(times)``."""

    def __call__(self, t: float) -> Tuple[float, float]:
        """
        Return the voltages (v1, v2) [V] at time t [s].

        :param t: time [s]
        """
        v = self.sample(np.array([float(t)]))
        return float(v[0, 0]), float(v[0, 1])

    def discontinuities(self, t_end: float) -> Tuple[float, ...]:
        """
        Return the times in (0, t_end) [s] where the voltages jump, ascending.

        :param t_end: end of the interval [s]
        """
        return ()

    def peak(self, t_end: float) -> Tuple[float, float]:
        """
        Return (t, |v|): the largest voltage magnitude over [0, t_end] [s] and when.

        The default samples the interval's ends and every discontinuity; shapes
        whose extremum lies elsewhere override it.

        :param t_end: end of the interval [s]
        """
        times = np.array((0.0, *self.discontinuities(t_end), t_end))
        with np.errstate(over='ignore', invalid='ignore'):
            mags = np.abs(np.asarray(self.sample(times), dtype=float)).max(axis=1)
        # nan counts as the largest (a non-finite voltage is what the caller looks for).
        mags = np.where(np.isnan(mags), np.inf, mags)
        k = int(np.argmax(mags))
        return float(times[k]), float(mags[k])

    def sample(self, times: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """
        Return the voltages at many times.

        :param times: shape (n,) [s]
        :returns: shape (n, 2) [V], columns v1, v2
        """
        raise NotImplementedError


class Constant(Signal):
    """
    Constant voltages.

    :param v1: motor 1 voltage [V]
    :param v2: motor 2 voltage [V]
    """

    def __init__(self, v1: float, v2: float):
        self.v1, self.v2 = _finite('v1', v1), _finite('v2', v2)

    def __call__(self, t: float) -> Tuple[float, float]:
        """Return (v1, v2) [V]; the same at every time t [s]."""
        return self.v1, self.v2

    def sample(self, times: np.ndarray) -> np.ndarray:
        """Return shape (n, 2) [V]: (v1, v2) in every row."""
        out = np.empty((len(times), 2))
        out[:, 0], out[:, 1] = self.v1, self.v2
        return out


class ZeroOrderHold(Signal):
    """
    A table of (t, v1, v2) rows held from each time until the next.

    Before the first row's time the voltages are zero; after the last row its
    values are held for ever.  This is the CSV input and the piecewise
    rectangular shape.

    :param times: shape (n,) [s], strictly increasing
    :param values: shape (n, 2) [V], columns v1, v2
    """

    def __init__(self, times: Sequence[float], values: Sequence[Sequence[float]]):
        t = np.asarray(times, dtype=float).reshape(-1)
        v = np.asarray(values, dtype=float).reshape(-1, 2)
        if len(t) == 0:
            raise SignalError('needs at least one row')
        if len(t) != len(v):
            raise SignalError(f'{len(t)} times but {len(v)} voltage pairs')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise SignalError('times and voltages must be finite numbers')
        bad = np.nonzero(np.diff(t) <= 0.0)[0]
        if len(bad):
            k = int(bad[0]) + 1
            raise SignalError(f'times must increase strictly: row {k + 1} has t = '
                              f'{float(t[k])!r} after t = {float(t[k - 1])!r}')
        self.times = t
        # Row 0 of the lookup table is the zero before the first time.
        self._table = np.vstack([np.zeros((1, 2)), v])

    def discontinuities(self, t_end: float) -> Tuple[float, ...]:
        """Return the row times in (0, t_end) [s] (where a value may change)."""
        return tuple(float(t) for t in self.times if 0.0 < t < t_end)

    def peak(self, t_end: float) -> Tuple[float, float]:
        """Return (t, |v|) of the largest row held within [0, t_end] [s]."""
        # Row j of the table holds from starts[j] until ends[j].
        starts = np.concatenate([[-np.inf], self.times])
        ends = np.concatenate([self.times, [np.inf]])
        mags = np.abs(self._table).max(axis=1)
        mags = np.where((starts <= t_end) & (ends > 0.0), mags, -1.0)
        j = int(np.argmax(mags))
        return max(float(starts[j]), 0.0), float(mags[j])

    def sample(self, times: np.ndarray) -> np.ndarray:
        """Return shape (n, 2) [V]: the last row at or before each time."""
        idx = np.searchsorted(self.times, np.asarray(times, dtype=float), side='right')
        return self._table[idx]


class Ramp(Signal):
    """
    Voltages rising linearly from ``start``: v_k = offset_k + rate_k (t - start) for t >= start.

    Before ``start`` the voltages are the offsets.

    :param rate: (rate_1, rate_2) [V/s]
    :param start: time the ramp begins [s]
    :param offset: (v1, v2) [V] before and at ``start``
    """

    def __init__(self, rate: Sequence[float], start: float = 0.0,
                 offset: Sequence[float] = (0.0, 0.0)):
        self.rate = _pair('rate', rate)
        self.start = _finite('start', start)
        self.offset = _pair('offset', offset)

    def sample(self, times: np.ndarray) -> np.ndarray:
        """Return shape (n, 2) [V]."""
        dt = np.maximum(np.asarray(times, dtype=float) - self.start, 0.0)
        return np.asarray(self.offset) + dt[:, None] * np.asarray(self.rate)


class Circle(Signal):
    """
    The article's harmonic input: v1 = v0 cos(2 pi f t + phase), v2 = v0 sin(2 pi f t + phase).

    The voltage vector runs round a circle of radius v0, so the generalized
    torques B v trace a tilted ellipse (the article's Figs. 6-7).

    :param amplitude: v0 [V], >= 0
    :param frequency: f [Hz]
    :param phase: [rad]
    """

    def __init__(self, amplitude: float, frequency: float, phase: float = 0.0):
        self.amplitude = _finite('amplitude', amplitude)
        if self.amplitude < 0.0:
            raise SignalError(f'amplitude = {amplitude!r} must be >= 0')
        self.frequency = _finite('frequency', frequency)
        self.phase = _finite('phase', phase)

    def __call__(self, t: float) -> Tuple[float, float]:
        """Return (v1, v2) [V] at time t [s]."""
        a = 2.0 * math.pi * self.frequency * t + self.phase
        return self.amplitude * math.cos(a), self.amplitude * math.sin(a)

    def peak(self, t_end: float) -> Tuple[float, float]:
        """Return (0, v0): the amplitude, reached (or approached) on every turn."""
        return 0.0, self.amplitude

    def sample(self, times: np.ndarray) -> np.ndarray:
        """Return shape (n, 2) [V]."""
        a = 2.0 * np.pi * self.frequency * np.asarray(times, dtype=float) + self.phase
        return self.amplitude * np.stack([np.cos(a), np.sin(a)], axis=1)


def constant(v1: float, v2: float) -> Constant:
    """
    Return constant voltages v1, v2 [V].

    :param v1: motor 1 voltage [V]
    :param v2: motor 2 voltage [V]
    """
    return Constant(v1, v2)


def rectangular(steps: Iterable[Sequence[float]]) -> ZeroOrderHold:
    """
    Return piecewise constant ("rectangular") voltages.

    :param steps: rows (t_start [s], v1 [V], v2 [V]), t_start strictly
        increasing; each pair holds from t_start to the next row's t_start, the
        last one for ever; before the first t_start the voltages are 0 V
    """
    rows = [tuple(row) for row in steps]
    for k, row in enumerate(rows):
        if len(row) != 3:
            raise SignalError(f'step {k + 1} must be [t_start, v1, v2], got {list(row)!r}')
    return ZeroOrderHold([r[0] for r in rows], [r[1:] for r in rows])


def ramp(rate: Sequence[float], start: float = 0.0,
         offset: Sequence[float] = (0.0, 0.0)) -> Ramp:
    """
    Return linearly rising voltages (the article's Fig. 5 uses rate = (r, 0)).

    :param rate: (rate_1, rate_2) [V/s]
    :param start: time the ramp begins [s]
    :param offset: (v1, v2) [V] until ``start``
    """
    return Ramp(rate, start, offset)


def circle(amplitude: float, frequency: float, phase: float = 0.0) -> Circle:
    """
    Return the article's harmonic input v1 = v0 cos(2 pi f t + phase), v2 = v0 sin(...).

    :param amplitude: v0 [V]
    :param frequency: f [Hz]
    :param phase: [rad]
    """
    return Circle(amplitude, frequency, phase)


def from_csv(path: PathLike) -> ZeroOrderHold:
    """
    Read a zero-order-hold table from a CSV file with columns t, v1, v2.

    The first line may be the header ``t,v1,v2``; blank lines and lines
    starting with ``#`` are skipped.  A UTF-8 byte order mark (as spreadsheet
    programs write) is ignored.

    :param path: the file; t [s] strictly increasing, v1, v2 [V]
    :raises OSError: if the file cannot be read
    :raises SignalError: naming the line of a malformed row
    """
    times, values = [], []
    lineno = 0
    try:
        with open(path, newline='', encoding='utf-8-sig') as f:
            reader = csv.reader(f)
            for row in reader:
                lineno = reader.line_num
                cells = [c.strip() for c in row]
                if not cells or not any(cells) or cells[0].startswith('#'):
                    continue
                if not times and [c.lower() for c in cells] == ['t', 'v1', 'v2']:
                    continue
                if len(cells) != 3:
                    raise SignalError(f'{path}, line {lineno}: expected 3 columns t,v1,v2, '
                                      f'got {len(cells)}')
                try:
                    t, v1, v2 = (float(c) for c in cells)
                except ValueError:
                    raise SignalError(f'{path}, line {lineno}: not numbers: '
                                      f'{short_repr(row)}') from None
                if not (math.isfinite(t) and math.isfinite(v1) and math.isfinite(v2)):
                    raise SignalError(f'{path}, line {lineno}: t, v1, v2 = {t!r}, {v1!r}, '
                                      f'{v2!r} must be finite numbers')
                times.append(t)
                values.append((v1, v2))
    except UnicodeDecodeError:
        raise SignalError(f'{path}: not UTF-8 text (line {_bad_utf8_line(path)})') from None
    except csv.Error as e:
        # e.g. a field over csv.field_size_limit() or a NUL byte
        raise SignalError(f'{path}, line {lineno + 1}: not a valid CSV row: {e}') from None
    if not times:
        raise SignalError(f'{path}: no data rows (columns t,v1,v2)')
    try:
        return ZeroOrderHold(times, values)
    except SignalError as e:
        raise SignalError(f'{path}: {e}') from None


def _bad_utf8_line(path: PathLike) -> int:
    # The text decoder reads ahead of the csv reader, so its line count is not
    # where the bad byte is: decode again in chunks, counting newlines.
    decoder = codecs.getincrementaldecoder('utf-8')()
    line = 1
    with open(path, 'rb') as f:
        for chunk in iter(lambda: f.read(1 << 16), b''):
            try:
                decoder.decode(chunk)
            except UnicodeDecodeError as e:
                return line + chunk[:e.start].count(b'\n')
            line += chunk.count(b'\n')
    return line


def _finite(name: str, value: float) -> float:
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value)):
        raise SignalError(f'{name} = {value!r} must be a finite number')
    return float(value)


def _pair(name: str, value: Sequence[float]) -> Tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise SignalError(f'{name} = {value!r} must be a pair [v1, v2]') from None
    return _finite(name + '[0]', a), _finite(name + '[1]', b)
