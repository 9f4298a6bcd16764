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
CSV text of a chunk of rows, ``'%.12g'`` per float, compiled where numba is there.

:func:`format_rows` returns the text :class:`corexy_sim.offline.runner.CsvSink`
writes: every float exactly as Python's ``'%.12g' % value``, booleans ``1`` /
``0``, constant cells as given.  With numba a compiled loop writes the digits:
each float is scaled by a power of ten into [1e11, 1e12) (at most two
roundings, so within 3e-4 of the exact scaled value) and rounded to its 12
digits; a value whose scaled fraction lies within 2e-3 of a half (a possible
rounding tie), or outside about [1e-33, 1e55] in magnitude, is formatted by
Python instead, so the text is identical to ``'%.12g'``.  Without numba (or
with ``COREXY_SIM_JIT=0`` in the environment, the solvers' switch) one ``%``
over a row template does it all.  numba is reached through
:func:`corexy_sim.solvers.load_compiled`, the package's one numba import.
"""

import math
from typing import Any, NamedTuple, Sequence, Union

import numpy as np

#: Significant digits of the float cells.
DIGITS = 12
#: A scaled fraction this close to a half is formatted by Python (possible tie).
TIE_MARGIN = 2e-3
_FLOAT, _BOOL, _CONST = 0, 1, 2
#: The ASCII digits of 00, 01, ..., 99, two bytes each.
_PAIRS = np.frombuffer(''.join('%02d' % q for q in range(100)).encode('ascii'), dtype=np.uint8)
#: 10.0 ** q for q = 0 ... 22, every one exact in float64.
_POW10 = np.array([10.0 ** q for q in range(23)])

Cell = Union[np.ndarray, str]


def format_rows(columns: Sequence[Cell], kinds: Sequence[str]) -> str:
    """
    Return the CSV lines (each ending in a newline) of n rows.

    :param columns: per column an array of shape (n,), or a str for a constant cell
    :param kinds: per column ``'float'`` (``'%.12g'``), ``'bool'`` (``1`` / ``0``)
        or ``'const'`` (the str as it is)
    """
    n = next((len(c) for c in columns if not isinstance(c, str)), None)
    if n is None:
        raise ValueError('at least one column must be an array')
    if _compiled() is None:
        return format_percent(columns, kinds)
    return bytes(_format_compiled(columns, kinds, n)).decode('utf-8')


def format_rows_bytes(columns: Sequence[Cell], kinds: Sequence[str]) -> Any:
    """
    Return :func:`format_rows`'s lines UTF-8 encoded, as a buffer (bytes or a uint8 array).

    :param columns: as :func:`format_rows`
    :param kinds: as :func:`format_rows`
    """
    n = next((len(c) for c in columns if not isinstance(c, str)), None)
    if n is None:
        raise ValueError('at least one column must be an array')
    if _compiled() is None:
        return format_percent(columns, kinds).encode('utf-8')
    return _format_compiled(columns, kinds, n)


def format_percent(columns: Sequence[Cell], kinds: Sequence[str],
                   fmt: str = f'%.{DIGITS}g') -> str:
    """
    Return the same lines as :func:`format_rows`, by one ``%`` over a row template.

    :param columns: as :func:`format_rows`
    :param kinds: as :func:`format_rows`
    :param fmt: the format of a float cell
    """
    n = next((len(c) for c in columns if not isinstance(c, str)), None)
    if n is None:
        raise ValueError('at least one column must be an array')
    cells, varying = [], []
    for col, kind in zip(columns, kinds):
        if kind == 'const':
            cells.append(col.replace('%', '%%'))
        else:
            cells.append('%d' if kind == 'bool' else fmt)
            varying.append(col)
    template = ','.join(cells) + '\n'
    if not varying:
        return template * n
    table = np.empty((n, len(varying)), dtype=np.float64)
    for j, col in enumerate(varying):
        table[:, j] = col
    return (template * n) % tuple(table.ravel().tolist())


def _format_compiled(columns, kinds, n) -> Any:
    return format_prepared(prepare(columns, kinds, n), 0, n)


class Prepared(NamedTuple):
    """A chunk's cells copied into the compiled formatter's arrays (:func:`prepare`)."""

    #: The float cells, shape (n, floats).
    table: np.ndarray
    #: Per column 0 float, 1 bool, 2 constant, shape (columns,).
    kind_codes: np.ndarray
    #: The constant cells' UTF-8 bytes, one after the other.
    const_bytes: np.ndarray
    #: Bytes of each column's constant (0 where not constant), shape (columns,).
    const_len: np.ndarray
    #: The bool cells as 0 / 1, shape (n, max(1, bools)).
    bool_table: np.ndarray
    #: Bytes a row takes at most.
    width: int


def prepare(columns: Sequence[Cell], kinds: Sequence[str], n: int) -> Prepared:
    """
    Copy n rows of cells into the compiled formatter's arrays.

    What :func:`format_prepared` reads is a copy: the caller may reuse its
    columns at once (the CSV sink formats in a background thread).

    :param columns: as :func:`format_rows`, arrays of shape (n,)
    :param kinds: as :func:`format_rows`
    :param n: rows
    """
    floats = [c for c, k in zip(columns, kinds) if k == 'float']
    table = np.empty((n, len(floats)), dtype=np.float64)
    for j, col in enumerate(floats):
        table[:, j] = col
    kind_codes = np.array([{'float': _FLOAT, 'bool': _BOOL, 'const': _CONST}[k]
                           for k in kinds], dtype=np.int64)
    consts = [c.encode('utf-8') if k == 'const' else b'' for c, k in zip(columns, kinds)]
    const_bytes = np.frombuffer(b''.join(consts) or b'\x00', dtype=np.uint8)
    const_len = np.array([len(c) for c in consts], dtype=np.int64)
    bools = [np.asarray(c) for c, k in zip(columns, kinds) if k == 'bool']
    bool_table = np.zeros((n, max(1, len(bools))), dtype=np.uint8)
    for j, col in enumerate(bools):
        bool_table[:, j] = col != 0
    width = 24 * len(floats) + 2 * len(kinds) + int(const_len.sum()) + 1
    return Prepared(table, kind_codes, const_bytes, const_len, bool_table, width)


def format_prepared(prep: Prepared, lo: int, hi: int) -> np.ndarray:
    """
    Return the CSV lines of rows [lo, hi) of a :func:`prepare`'d chunk, UTF-8, uint8.

    Compiled (numba must be there: :func:`compiled_available`); releases the GIL
    while it writes the digits, so two threads can format two row ranges at once.

    :param prep: the chunk
    :param lo: first row
    :param hi: the row after the last
    """
    digits_of, write_rows = _compiled()
    table = prep.table[lo:hi]
    mant, expo, special = digits_of(table)
    # The values the compiled digits cannot vouch for, formatted by Python in row order.
    flagged = table[special == 4]
    text = ''.join(f'%.{DIGITS}g' % v for v in flagged.tolist()).encode('ascii')
    lengths = np.array([len(f'%.{DIGITS}g' % v) for v in flagged.tolist()], dtype=np.int64)
    fallback = np.frombuffer(text, dtype=np.uint8) if text else np.zeros(0, np.uint8)
    return write_rows(mant, expo, special, fallback, lengths, prep.kind_codes,
                      prep.const_bytes, prep.const_len, prep.bool_table[lo:hi], prep.width)


def compiled_available() -> bool:
    """Whether the compiled formatter is there (numba, and ``COREXY_SIM_JIT`` not 0)."""
    return _compiled() is not None


_CACHE = []


def _compiled():
    # The two compiled loops, or None without numba (or with COREXY_SIM_JIT=0).
    # numba comes through the solvers' one gateway to it (load_compiled), so that
    # the package keeps a single module importing numba.
    if _CACHE:
        return _CACHE[0]
    from corexy_sim.solvers import load_compiled
    compiled = load_compiled()
    numba = getattr(compiled, 'numba', None)
    _CACHE.append(_build(numba) if numba is not None else None)
    return _CACHE[0]


def _build(numba):
    # The helpers compile where the two loops call them (numba's register_jitable:
    # the module's functions stay plain Python, nothing is compiled at import).
    for helper in _HELPERS:
        numba.extending.register_jitable(inline=_INLINE.get(helper.__name__, 'never'))(helper)
    njit = numba.njit(cache=True, nogil=True)
    digits_of = njit(_digits_of)
    write_rows = njit(_write_rows)
    return digits_of, write_rows


def _digits_of(table):
    # Per value: the 12-digit mantissa m (1e11 <= m < 1e12), the decimal exponent e
    # of m * 10**(e - 11) plus 2**20 for a negative sign bit, and a code: 0 a
    # finite nonzero value, 1 zero, 2 nan, 3 infinity, 4 for Python (tie or range).
    n, k = table.shape
    mant = np.zeros((n, k), dtype=np.int64)
    expo = np.zeros((n, k), dtype=np.int64)
    special = np.zeros((n, k), dtype=np.int8)
    for i in range(n):
        for j in range(k):
            x = table[i, j]
            if math.copysign(1.0, x) < 0.0:
                expo[i, j] = 1 << 20  # the sign, taken back out in _write_rows
            code, m, e = _value_digits(x)
            special[i, j] = code
            if code == 0:
                mant[i, j] = m
                expo[i, j] += e
    return mant, expo, special


def _value_digits(x):
    # (code, mantissa, exponent) of one value, as _digits_of describes them.
    if x != x:
        return 2, 0, 0
    a = abs(x)
    if a == 0.0:
        return 1, 0, 0
    if a == math.inf:
        return 3, 0, 0
    if a < 1e-33 or a > 1e55:
        return 4, 0, 0
    ok, scaled, e = _scale_to_digits(a)
    frac = scaled - math.floor(scaled)
    if not ok or abs(frac - 0.5) < TIE_MARGIN:
        return 4, 0, 0
    m = int(math.floor(scaled + 0.5))
    if m >= 1000000000000:
        m //= 10
        e += 1
    return 0, m, e


def _scale_to_digits(a):
    # (ok, a * 10**(11 - e), e) with the scaled value in [1e11, 1e12): e is
    # floor(log10(a)), corrected at most twice where log10 rounds across a power
    # of ten; ok is False if it still is not in range.
    e = int(math.floor(math.log10(a)))
    scaled = 0.0
    for _ in range(3):
        # _POW10[q] is 10.0 ** q, exact for q <= 22 (a table: no pow() per value).
        p = 11 - e
        if p > 22:
            scaled = a * 1e22 * _POW10[p - 22]
        elif p >= 0:
            scaled = a * _POW10[p]
        elif p >= -22:
            scaled = a / _POW10[-p]
        else:
            scaled = a / 1e22 / _POW10[-p - 22]
        if scaled < 1e11:
            e -= 1
        elif scaled >= 1e12:
            e += 1
        else:
            return True, scaled, e
    return False, scaled, e


def _write_rows(mant, expo, special, fallback, lengths, kinds, const_bytes, const_len,
                bools, width):
    n = mant.shape[0]
    out = np.empty(n * width, dtype=np.uint8)
    digits = np.empty(12, dtype=np.uint8)
    const_start = np.zeros(len(const_len) + 1, dtype=np.int64)
    for c in range(len(const_len)):
        const_start[c + 1] = const_start[c] + const_len[c]
    pos = 0
    fb = 0
    fb_pos = 0
    for i in range(n):
        f = 0
        b = 0
        for c in range(len(kinds)):
            if c:
                out[pos] = 44  # ','
                pos += 1
            kind = kinds[c]
            if kind == 2:
                pos = _put_bytes(out, pos, const_bytes, const_start[c], const_len[c])
            elif kind == 1:
                out[pos] = 49 if bools[i, b] else 48
                pos += 1
                b += 1
            elif special[i, f] == 4:
                pos = _put_bytes(out, pos, fallback, fb_pos, lengths[fb])
                fb_pos += lengths[fb]
                fb += 1
                f += 1
            else:
                pos = _put_float(out, pos, digits, special[i, f], mant[i, f], expo[i, f])
                f += 1
        out[pos] = 10  # '\n'
        pos += 1
    return out[:pos]


def _put_bytes(out, pos, source, start, length):
    # Copy source[start:start + length] to out[pos:]; return the position after it.
    for q in range(length):
        out[pos] = source[start + q]
        pos += 1
    return pos


def _put_float(out, pos, digits, code, m, e):
    # Write one float cell of _digits_of's (code, m, e); return the position after it.
    negative = e >= (1 << 19)
    if negative:
        e -= 1 << 20
        if code != 2:
            out[pos] = 45  # '-'
            pos += 1
    if code == 2:
        out[pos] = 110
        out[pos + 1] = 97
        out[pos + 2] = 110  # 'nan', unsigned as Python writes it
        return pos + 3
    if code == 3:
        out[pos] = 105
        out[pos + 1] = 110
        out[pos + 2] = 102  # 'inf'
        return pos + 3
    if code == 1:
        out[pos] = 48  # '0'
        return pos + 1
    last = _mantissa_digits(digits, abs(m))
    if e < -4 or e >= 12:
        return _put_exponential(out, pos, digits, last, e)
    return _put_fixed(out, pos, digits, last, e)


def _mantissa_digits(digits, m):
    # The 12 ASCII digits of m into digits; return the index of the last nonzero one.
    # Two digits per division (a table of '00' ... '99'): half the divisions.
    for q in range(10, -1, -2):
        r = 2 * (m % 100)
        digits[q] = _PAIRS[r]
        digits[q + 1] = _PAIRS[r + 1]
        m //= 100
    last = 11
    while last > 0 and digits[last] == 48:
        last -= 1
    return last


def _put_fixed(out, pos, digits, last, e):
    # ddd.ddd or 0.000ddd of %g (-4 <= e < 12), up to the last nonzero digit.
    if e >= 0:
        for q in range(e + 1):
            out[pos] = digits[q]
            pos += 1
        if last > e:
            out[pos] = 46  # '.'
            pos += 1
            for q in range(e + 1, last + 1):
                out[pos] = digits[q]
                pos += 1
        return pos
    out[pos] = 48
    out[pos + 1] = 46  # '0.'
    pos += 2
    for q in range(-e - 1):
        out[pos] = 48
        pos += 1
    for q in range(last + 1):
        out[pos] = digits[q]
        pos += 1
    return pos


def _put_exponential(out, pos, digits, last, e):
    # d.ddde+XX of %g: the digits up to the last nonzero one, two or three exponent digits.
    out[pos] = digits[0]
    pos += 1
    if last > 0:
        out[pos] = 46  # '.'
        pos += 1
        for q in range(1, last + 1):
            out[pos] = digits[q]
            pos += 1
    out[pos] = 101  # 'e'
    out[pos + 1] = 45 if e < 0 else 43
    pos += 2
    ae = abs(e)
    if ae >= 100:
        out[pos] = 48 + ae // 100
        pos += 1
    out[pos] = 48 + (ae // 10) % 10
    out[pos + 1] = 48 + ae % 10
    return pos + 2


#: The helpers the compiled loops call (compiled with them).
_HELPERS = (_value_digits, _scale_to_digits, _put_bytes, _put_float, _mantissa_digits,
            _put_fixed, _put_exponential)
#: Inlined into the loops (numba's IR inliner): a call per value costs a reference
#: count of each array argument, a fifth of the formatting time.
_INLINE = dict.fromkeys(('_value_digits', '_scale_to_digits', '_put_float', '_mantissa_digits',
                         '_put_fixed', '_put_exponential'), 'always')
