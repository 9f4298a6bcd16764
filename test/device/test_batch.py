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


"""The batch path runs the single device's physics: same numbers, to the last bit."""

from corexy_sim.batch import BatchDevices
from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.model.params import CoreXYParams
from helpers import assert_batch_equals_singles
import numpy as np
import pytest


def _random_fleet(rng, n):
    # Tensions span "everything slides" to "everything sticks"; the limits make
    # some devices hit their end stops.
    return [CoreXYParams(belt_tension_1=rng.uniform(0.0, 3.0),
                         belt_tension_2=rng.uniform(0.0, 3.0),
                         friction_arm=rng.uniform(0.2, 1.0),
                         x_min=-0.05, y_max=0.08, supply_voltage=3.5) for _ in range(n)]


@pytest.mark.parametrize('solver', ['zoh', 'exact', 'article'])
def test_batch_matches_single_devices_bit_for_bit(solver):
    rng = np.random.default_rng(7)
    n, steps = 24, 1500
    params = _random_fleet(rng, n)
    batch = BatchDevices(params, solver=solver)
    singles = [CoreXYDevice(p, solver=solver) for p in params]
    # Piecewise-constant random voltages: holds, breakaways, reversals, saturation.
    levels = rng.uniform(-4.0, 4.0, size=(steps // 100, n, 2))
    voltages = np.repeat(levels, 100, axis=0)
    seen = set()
    for k in range(steps):
        batch.step(voltages[k])
        for i, device in enumerate(singles):
            device.step(*voltages[k, i])
        seen.update((batch.flags & 15).tolist())
    assert_batch_equals_singles(batch, singles)
    # The scenario must exercise what it claims to: sticking, sliding and the stops.
    assert 15 in seen and 0 in seen, seen
    assert any(d.at_x_min or d.at_y_max for d in singles)


def test_batch_rejects_bad_input_and_keeps_state():
    batch = BatchDevices(CoreXYParams(), n=3)
    batch.step(np.full((3, 2), 3.0))
    before = (batch.x.copy(), batch.dx.copy(), batch.step_count)
    with pytest.raises(InputError, match=r'shape \(2, 2\)'):
        batch.step(np.zeros((2, 2)))
    bad = np.zeros((3, 2))
    bad[1, 0] = np.nan
    with pytest.raises(InputError, match=r'devices \[1\]'):
        batch.step(bad)
    np.testing.assert_array_equal(batch.x, before[0])
    np.testing.assert_array_equal(batch.dx, before[1])
    assert batch.step_count == before[2]


def test_batch_constructor_errors():
    with pytest.raises(ValueError, match='solver'):
        BatchDevices(CoreXYParams(), n=2, solver='rk4')
    with pytest.raises(ValueError, match='n = None'):
        BatchDevices(CoreXYParams())
    with pytest.raises(InputError, match='initial x'):
        BatchDevices(CoreXYParams(x_min=0.0), n=2, x=np.array([0.1, -0.1]))


@pytest.mark.parametrize('name', ['x', 'dx', 'theta_2', 'v1', 'friction_y', 'saturated'])
def test_the_batch_check_sees_one_field_of_one_device_differ(name):
    # The shared check must not pass a batch whose state differs anywhere.
    params = CoreXYParams(supply_voltage=3.5)
    batch = BatchDevices([params, params])
    singles = [CoreXYDevice(params), CoreXYDevice(params)]
    for _ in range(50):
        batch.step(np.array([[4.0, 1.0], [-2.0, 3.0]]))
        singles[0].step(4.0, 1.0)
        singles[1].step(-2.0, 3.0)
    compared = assert_batch_equals_singles(batch, singles)
    assert {'t', 'step_count', 'i1', 'i2', 'flags'} <= set(compared)
    # The batch's state is read-only, so the single device is the one that differs.
    value = getattr(singles[1], name)
    setattr(singles[1], name, (not value) if isinstance(value, (bool, np.bool_))
            else float(np.nextafter(value, np.inf)))
    with pytest.raises(AssertionError, match=name):
        assert_batch_equals_singles(batch, singles)
