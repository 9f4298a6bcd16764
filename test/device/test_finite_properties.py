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
Property tests: bad input never gets past the device or the batch.

Random parameter sets and inputs, extreme finite values included, give either a
ParameterError / InputError naming the culprit or a finite state after every
step, in CoreXYDevice and BatchDevices alike (the same answer from both).
"""

import dataclasses
import math

from corexy_sim.batch import BatchDevices
from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError, ParameterError
from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES
from corexy_sim.solvers import SOLVERS
from helpers import assert_batch_equals_singles
from hypothesis import example, given, HealthCheck, settings
from hypothesis import strategies as st
import numpy as np
import pytest

#: Magnitudes at the edges of the float range and of the derived-quantity range.
EXTREMES = (0.0, 5e-324, 1e-320, 1e-300, 1e-61, 1e-60, 1e-30, 1e30, 1e60, 1e61, 1e200, 1e300,
            1.7976931348623157e308)
DEFAULT = CoreXYParams()


def extreme_floats():
    """Draw finite floats: anything, the extremes above (either sign) or physical ones."""
    return st.one_of(st.floats(allow_nan=False, allow_infinity=False),
                     st.sampled_from(EXTREMES + tuple(-x for x in EXTREMES)),
                     st.floats(1e-4, 1e4))


@st.composite
def parameter_changes(draw):
    """Draw a few parameters changed to random (often extreme) finite values, or to +-inf."""
    names = draw(st.lists(st.sampled_from(PARAMETER_NAMES), min_size=1, max_size=4,
                          unique=True))
    values = {}
    for name in names:
        values[name] = draw(st.one_of(extreme_floats(), st.sampled_from((math.inf, -math.inf)),
                                      st.integers(-10**400, 10**400)))
    return values


def voltages():
    """Draw a voltage: a finite float, a huge one, an int (possibly beyond a float)."""
    return st.one_of(extreme_floats(), st.integers(-10**310, 10**310), st.floats(-30.0, 30.0))


STATE_FLOATS = tuple(f.name for f in dataclasses.fields(CoreXYDevice(None).snapshot().__class__)
                     if f.type in (float, 'float'))


def _all_finite(state) -> bool:
    return all(math.isfinite(getattr(state, name)) for name in STATE_FLOATS)


def _names_a_culprit(error, changes):
    # The error is about a parameter that was changed: it names it, or its rule names
    # it (kinetic <= static, min < max, a time step limit from the masses and gains).
    assert error.name in changes or any(name in error.rule for name in changes), \
        (error, changes)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(changes=parameter_changes(), solver=st.sampled_from(tuple(SOLVERS)),
       commands=st.lists(st.tuples(voltages(), voltages()), min_size=1, max_size=30))
# Cases that once got through: unsaturated 1e308 V overflows in one step; T = 0.2 s is unstable.
@example(changes={'supply_voltage': math.inf}, solver='exact', commands=[(1e308, 1e308)])
@example(changes={'supply_voltage': math.inf}, solver='article', commands=[(1e200, 0.0)] * 3)
@example(changes={'time_step': 0.2}, solver='exact', commands=[(3.0, 0.0)])
@example(changes={'back_emf_constant': 0.0, 'supply_voltage': math.inf}, solver='exact',
         commands=[(1e300, -1e300)] * 5)
def test_device_and_batch_finite_or_named_error(changes, solver, commands):
    try:
        params = CoreXYParams(**changes)
    except ParameterError as e:
        _names_a_culprit(e, changes)
        return
    # At rest inside the travel limits (0 if they contain it).
    x0 = min(max(0.0, params.x_min), params.x_max)
    y0 = min(max(0.0, params.y_min), params.y_max)
    try:
        dev = CoreXYDevice(params, solver, x0, y0)
    except ParameterError as e:
        # A derived quantity out of range, or the solver's stable time step.
        _names_a_culprit(e, changes)
        with pytest.raises(ParameterError):
            BatchDevices(params, n=2, solver=solver)
        return
    batch = BatchDevices([params, params], solver=solver, x=x0, y=y0)
    assert _all_finite(dev.snapshot())
    for v1, v2 in commands:
        before = dev.snapshot()
        batch_before = (batch.x.copy(), batch.dx.copy(), batch.step_count)
        try:
            dev.step(v1, v2)
        except InputError as e:
            assert e.name == 'voltage command'
            assert dev.snapshot() == before        # nothing changed
            with pytest.raises(InputError):
                batch.step([[v1, v2], [v1, v2]])
            np.testing.assert_array_equal(batch.x, batch_before[0])
            np.testing.assert_array_equal(batch.dx, batch_before[1])
            assert batch.step_count == batch_before[2]
            continue
        state = dev.snapshot()
        assert _all_finite(state), state
        batch.step(np.array([[v1, v2], [v1, v2]], dtype=float))
        for name in ('x', 'y', 'dx', 'dy', 'friction_x', 'friction_y', 'i1', 'i2',
                     'theta_1', 'theta_2', 'v1', 'v2'):
            assert np.all(np.isfinite(getattr(batch, name))), name
        # A batch reproduces the single device to the last bit (both of its devices).
        assert_batch_equals_singles(batch, [dev, dev])


@pytest.mark.parametrize('command', [
    (1.0 + 2.0j, 0.0), ('1.0', '2.0'), ('a', 'b'), (True, False), (10**400, 0), (math.nan, 0.0),
    (math.inf, 0.0), (None, 1.0), (np.float64(1.0), 1 + 0j),
])
def test_batch_rejects_what_the_device_rejects(command):
    with pytest.raises(InputError):
        CoreXYDevice().step(*command)
    batch = BatchDevices(n=1)
    for voltages in ([list(command)], np.array([command], dtype=object)):
        with pytest.raises(InputError):
            batch.step(voltages)
    assert batch.step_count == 0 and batch.x[0] == 0.0


@pytest.mark.parametrize('command', [(1, 2), (np.int64(3), 1.5), (10**20, -(10**20)),
                                     (np.float32(1.5), 0.25)])
def test_batch_accepts_what_the_device_accepts(command):
    dev = CoreXYDevice()
    dev.step(*command)
    for voltages in ([list(command)], np.array([command], dtype=object)):
        batch = BatchDevices(n=1)
        batch.step(voltages)
        assert (batch.v1[0], batch.v2[0], batch.dx[0]) == (dev.v1, dev.v2, dev.dx)


@pytest.mark.parametrize('voltages', [[[1.0]], [1.0, 2.0], 'abc', None, [[1.0, 2.0, 3.0]],
                                      [[[1.0, 2.0]]]])
def test_batch_rejects_wrong_shapes(voltages):
    batch = BatchDevices(n=1)
    with pytest.raises(InputError):
        batch.step(voltages)
    assert batch.step_count == 0


@pytest.mark.parametrize('kwargs, name', [
    ({'params': ['not params']}, 'params'),
    ({'params': 'abc'}, 'params'),
    ({'params': []}, 'params'),
    ({'n': 0}, 'n'),
    ({'n': 2.5}, 'n'),
    ({'n': True}, 'n'),
    ({'n': 3, 'x': [0.0, 1.0]}, 'initial x.shape'),
    ({'n': 2, 'x': [0.0, 1.0j]}, 'initial x'),
    ({'n': 2, 'y': ['a', 'b']}, 'initial y'),
])
def test_batch_construction_errors_are_input_errors(kwargs, name):
    with pytest.raises(InputError) as err:
        BatchDevices(**kwargs)
    assert err.value.name == name


def test_huge_ints_are_named_errors():
    with pytest.raises(ParameterError) as err:
        CoreXYDevice(CoreXYParams(collar_mass=1e308))
    assert err.value.name == 'collar_mass'
    with pytest.raises(ParameterError) as err:
        CoreXYParams(gravity=10**400)
    assert err.value.name == 'gravity' and 'digits' in str(err.value)
    with pytest.raises(ParameterError):
        CoreXYParams.from_dict({'gravity': 10**400})
    with pytest.raises(ParameterError) as err:
        CoreXYParams.from_dict({3: 1.0})
    assert 'strings' in err.value.rule
    dev = CoreXYDevice()
    with pytest.raises(InputError):
        dev.step(10**400, 0.0)
    with pytest.raises(InputError):
        dev.reset(10**400, 0.0)
    dev.step(10**20, 0)   # an int that fits: saturates at the supply like a float
    assert dev.v1 == DEFAULT.supply_voltage and dev.saturated


@pytest.mark.parametrize('solver, factor', [('exact', 2.0), ('article', 1.0)])
def test_stability_limit_is_the_damping_eigenvalue(solver, factor):
    # The back-EMF term alone, M dv/dt = C v, stepped explicitly: forward Euler grows
    # beyond T = 2 M/|C|, AB2 beyond M/|C| (its real stability interval is [-1, 0]).
    p = DEFAULT
    m_min = min(p.collar_mass * p.pulley_radius + 8 * p.pulley_inertia / p.pulley_radius
                + 2 * p.rotor_inertia / p.pulley_radius,
                (p.gantry_mass + p.collar_mass) * p.pulley_radius
                + 4 * p.pulley_inertia / p.pulley_radius + 2 * p.rotor_inertia / p.pulley_radius)
    c = 2 * p.torque_constant * p.back_emf_constant / (p.pulley_radius * p.motor_resistance)
    limit = factor * m_min / c
    CoreXYDevice(p.replace(time_step=0.99 * limit), solver)
    with pytest.raises(ParameterError) as err:
        CoreXYDevice(p.replace(time_step=1.01 * limit), solver)
    assert err.value.name == 'time_step'
    dev = CoreXYDevice(p.replace(time_step=0.5 * limit), 'exact')
    with pytest.raises(ParameterError):
        dev.set_params(p.replace(time_step=1.01 * 2.0 * m_min / c))
    # Switching to a solver that cannot step the current set is refused too.
    if solver == 'article':
        dev = CoreXYDevice(p.replace(time_step=1.5 * m_min / c), 'exact')
        with pytest.raises(ParameterError):
            dev.solver = 'article'
        assert dev.solver == 'exact'


def test_object_arrays_of_huge_integers_are_refused_with_the_library_errors():
    # numpy object arrays holding an integer Python will not print (over 4300 digits):
    # the message describes it; the error is the library's own, never a bare ValueError.
    big = int('f' * 4000, 16)
    batch = BatchDevices([CoreXYParams()] * 3)
    with pytest.raises(InputError):
        batch.step(np.array([[big, 1]] * 3, dtype=object))
    with pytest.raises(InputError):
        batch.reset(x=np.array([big] * 3, dtype=object))
    with pytest.raises(ParameterError):
        CoreXYParams(collar_mass=np.array(big, dtype=object))
