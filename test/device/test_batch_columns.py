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

"""Parameter sets as columns: the same rules, rows and steps as one CoreXYParams each."""

import math

from corexy_sim.batch import BatchDevices, coefficient_table
from corexy_sim.errors import InputError, ParameterError
from corexy_sim.model.params import CoreXYParams, invalid_rows, PARAMETER_NAMES, validate
import numpy as np
import pytest

#: Values that sit on or beyond the rules' edges, mixed into random columns.
_EDGES = (0.0, -0.0, -1e-300, 1e-300, 1e-70, 1e70, math.inf, -math.inf, math.nan, 1e308, -1.0)


def _columns(rng, n, names, edges=0.1):
    # Random values near the defaults, a fraction replaced by edge values.
    cols = {}
    for name in names:
        default = getattr(CoreXYParams(), name)
        scale = abs(default) if math.isfinite(default) and default != 0.0 else 1.0
        v = default + scale * rng.uniform(-0.6, 0.6, n)
        if name.startswith('mu_'):
            v = rng.uniform(-0.05, 0.6, n)
        pick = rng.random(n) < edges
        v[pick] = rng.choice(_EDGES, pick.sum())
        cols[name] = v
    return cols


def _scalar(cols, k, solver):
    # The reference: one CoreXYParams and a one-device BatchDevices (its error, or its row).
    try:
        p = CoreXYParams().replace(**{a: float(v[k]) for a, v in cols.items()})
        x = min(max(0.0, p.x_min), p.x_max)      # a start within the travel limits
        return BatchDevices([p], solver=solver, x=x)._table[0]
    except ParameterError as e:
        return e


def test_invalid_rows_is_validate_row_by_row():
    rng = np.random.default_rng(3)
    n = 3000
    cols = _columns(rng, n, PARAMETER_NAMES, edges=0.02)
    bad = invalid_rows(cols)
    expected = []
    for k in range(n):
        p = object.__new__(CoreXYParams)     # the values as they are, validated alone
        for name in PARAMETER_NAMES:
            object.__setattr__(p, name, float(cols[name][k]))
        try:
            validate(p)
            expected.append(False)
        except ParameterError:
            expected.append(True)
    assert 0 < bad.sum() < n
    assert bad.tolist() == expected


@pytest.mark.parametrize('solver', ['zoh', 'exact', 'article'])
def test_coefficient_table_rows_and_errors_are_the_scalar_ones(solver):
    rng = np.random.default_rng({'zoh': 1, 'exact': 2, 'article': 3}[solver])
    n = 400
    names = ('belt_tension_1', 'mu_belt_1_static', 'mu_belt_1_kinetic', 'mu_rail_x_kinetic',
             'collar_mass', 'pulley_radius', 'back_emf_constant', 'motor_resistance',
             'time_step', 'x_min', 'supply_voltage', 'friction_arm')
    cols = _columns(rng, n, names)
    table, errors = coefficient_table(cols, solver=solver)
    assert table.shape == (n, 41)
    n_errors = 0
    for k in range(n):
        ref = _scalar(cols, k, solver)
        if isinstance(ref, ParameterError):
            n_errors += 1
            assert str(errors[k]) == str(ref)
            assert np.isnan(table[k]).all()
        else:
            assert k not in errors
            assert table[k].tobytes() == ref.tobytes(), k
    assert 0 < n_errors < n


def test_from_columns_steps_as_a_batch_of_parameter_sets():
    rng = np.random.default_rng(5)
    n, steps = 64, 400
    cols = {'belt_tension_1': rng.uniform(0.5, 3.0, n), 'mu_rail_x_kinetic':
            rng.uniform(0.1, 0.35, n), 'x_max': 0.05}
    base = CoreXYParams(supply_voltage=6.0)
    x0 = rng.uniform(-0.01, 0.01, n)
    fast = BatchDevices.from_columns(cols, base=base, x=x0)
    slow = BatchDevices([base.replace(belt_tension_1=float(cols['belt_tension_1'][k]),
                                      mu_rail_x_kinetic=float(cols['mu_rail_x_kinetic'][k]),
                                      x_max=0.05) for k in range(n)], x=x0)
    t = 1e-3 * np.arange(steps)
    volts = np.stack([3.0 * np.sin(5.0 * t), 2.0 * np.cos(3.0 * t)], axis=1)
    volts = np.broadcast_to(volts[:, None, :], (steps, n, 2))
    rf = fast.run(volts, record=('x', 'flags'))
    rs = slow.run(volts, record=('x', 'flags'))
    for name in ('x', 'flags'):
        assert rf[name].tobytes() == rs[name].tobytes()
    for name in ('x', 'y', 'dx', 'dy', 'friction_x'):
        assert getattr(fast, name).tobytes() == getattr(slow, name).tobytes()
    assert fast.params is None and fast.n == n


def test_from_columns_names_the_first_invalid_device_and_bad_columns():
    cols = {'mu_rail_x_kinetic': np.array([0.1, 0.2, 0.5, 0.9])}
    with pytest.raises(ParameterError) as info:
        BatchDevices.from_columns(cols)
    assert info.value.name == 'mu_rail_x_kinetic' and info.value.rule.endswith('(device 2)')
    with pytest.raises(InputError, match='unknown parameter'):
        coefficient_table({'belt_tension_3': [1.0]})
    with pytest.raises(InputError, match='one shape'):
        coefficient_table({'belt_tension_1': [1.0, 2.0], 'belt_tension_2': [1.0]})
    with pytest.raises(InputError, match='real numbers'):
        coefficient_table({'belt_tension_1': ['1.0']})
    with pytest.raises(InputError, match='number of devices'):
        coefficient_table({'belt_tension_1': 1.0})
    table, errors = coefficient_table({'belt_tension_1': 2.0}, n=3)
    assert not errors and table.shape == (3, 41)
    with pytest.raises(InputError, match='table'):
        BatchDevices.from_table(np.zeros((2, 5)))
