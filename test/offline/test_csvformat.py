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

"""The chunk CSV formatter against Python's ``'%.12g' % value``, value for value."""

import math

from corexy_sim.offline import csvformat
import numpy as np
import pytest

#: Signed zeros, nan with either sign, infinities, subnormals, the extremes,
#: exact decimal ties at the 12th digit, the %g switch points (1e-4, 1e12), and
#: values just either side of a rounding carry (999999999999.5).
HOSTILE = [0.0, -0.0, math.nan, -math.nan, math.inf, -math.inf, 5e-324, -5e-324,
           2.2250738585072014e-308, 1.7976931348623157e308, -1.7976931348623157e308, 0.5, 1.5,
           2.5, 0.125, 1.0000000000005, 1e-5, 1e-4, 9.99999999999e-5, 9.999999999995e-5,
           999999999999.5, 999999999999.4, 999999999999.6, 1e12, 1e11, 123456789012.5, 0.1,
           1 / 3, 2 / 3, 100.0, 1e16, 1e-16, 1e-33, 1e55, 1.2e-34, 3.4e56, 2.0 ** 60]


def values(count: int, seed: int) -> np.ndarray:
    """Return hostile values, then random ones over every magnitude and near-ties."""
    rng = np.random.default_rng(seed)
    return np.concatenate([
        np.array(HOSTILE), -np.array(HOSTILE),
        rng.normal(size=count) * 10.0 ** rng.integers(-45, 65, count),
        rng.uniform(-1.0, 1.0, count),
        (rng.integers(-10 ** 12, 10 ** 12, count) + 0.5) * 10.0 ** rng.integers(-15, 3, count),
        np.round(rng.uniform(-100.0, 100.0, count), 3)])


def test_every_float_is_percent_12g():
    x = values(20000, seed=1)
    text = csvformat.format_rows([x], ['float'])
    assert text.split('\n')[:-1] == ['%.12g' % v for v in x.tolist()]


def test_rows_of_mixed_columns_equal_the_percent_template():
    x = values(5000, seed=2)
    n = len(x) // 3
    cols = [x[:n], np.arange(n) % 3 == 0, '0.25', x[n:2 * n], '-7%', x[2 * n:3 * n]]
    kinds = ['float', 'bool', 'const', 'float', 'const', 'float']
    text = csvformat.format_rows(cols, kinds)
    assert text == csvformat.format_percent(cols, kinds)
    first = text.split('\n')[0].split(',')
    assert first == ['%.12g' % x[0], '1', '0.25', '%.12g' % x[n], '-7%', '%.12g' % x[2 * n]]


def test_without_numba_the_same_text(monkeypatch):
    x = values(500, seed=3)
    compiled = csvformat.format_rows([x, x < 0], ['float', 'bool'])
    monkeypatch.setattr(csvformat, '_CACHE', [None])
    assert csvformat.format_rows([x, x < 0], ['float', 'bool']) == compiled


def test_no_array_is_an_error():
    with pytest.raises(ValueError):
        csvformat.format_rows(['1'], ['const'])
