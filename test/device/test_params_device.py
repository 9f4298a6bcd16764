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

"""Parameter validation, rejected inputs, travel limits and supply saturation."""

import math

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.errors import ParameterError
from corexy_sim.model.params import CoreXYParams
import pytest


@pytest.mark.parametrize('changes, name', [
    ({'collar_mass': -0.5}, 'collar_mass'),
    ({'gantry_mass': float('nan')}, 'gantry_mass'),
    ({'mu_belt_1_kinetic': 0.5}, 'mu_belt_1_kinetic'),
    ({'mu_rail_y_kinetic': 0.41}, 'mu_rail_y_kinetic'),
    ({'x_min': 1.0, 'x_max': 1.0}, 'x_max'),
    ({'y_min': 2.0, 'y_max': 1.0}, 'y_max'),
    ({'no_such_thing': 1.0}, 'no_such_thing'),
    ({'pulley_radius': 'wide'}, 'pulley_radius'),
    ({'belt_tension_1': None}, 'belt_tension_1'),
    ({'time_step': 0.0}, 'time_step'),
])
def test_bad_parameters_are_rejected_by_name(changes, name):
    with pytest.raises(ParameterError) as info:
        CoreXYParams().replace(**changes)
    assert info.value.name == name
    assert repr(name) in str(info.value)
    with pytest.raises(ParameterError):
        CoreXYParams.from_dict(changes)


def test_good_parameters_round_trip():
    p = CoreXYParams(belt_tension_1=2.5, x_min=-0.1, x_max=0.2)
    assert CoreXYParams.from_dict(p.to_dict()) == p


def _state(dev):
    return dev.snapshot()


@pytest.mark.parametrize('solver', ['zoh', 'exact', 'article'])
@pytest.mark.parametrize('bad', [float('nan'), float('inf'), -float('inf'), 'one', None, True])
def test_bad_voltages_are_rejected_with_state_unchanged(solver, bad):
    dev = CoreXYDevice(solver=solver)
    for _ in range(50):
        dev.step(3.0, 1.0)
    before = _state(dev)
    for v in ((bad, 0.0), (0.0, bad)):
        with pytest.raises(InputError):
            dev.step(*v)
        assert _state(dev) == before
    dev.step(3.0, 1.0)  # still usable
    assert dev.step_count == before.step_count + 1


@pytest.mark.parametrize('solver', ['zoh', 'exact', 'article'])
def test_travel_limit_is_an_inelastic_stop(solver):
    p = CoreXYParams(x_max=0.05)
    dev = CoreXYDevice(p, solver=solver)
    hit = None
    for k in range(1000):
        dev.step(5.0, 1.0)  # pushes +x and +y
        assert dev.x <= 0.05
        if dev.snapshot().at_x_max:
            hit = k
            break
    assert hit is not None
    assert dev.x == 0.05 and dev.dx == 0.0
    y0 = dev.y
    for _ in range(100):
        dev.step(5.0, 1.0)
        s = dev.snapshot()
        assert s.x == 0.05 and s.dx == 0.0 and s.at_x_max
    assert dev.y > y0  # sliding along the wall in y is free
    # Away from the wall: nothing holds the collar back beyond friction.
    for _ in range(100):
        dev.step(-5.0, -1.0)
    s = dev.snapshot()
    assert s.x < 0.05 and not s.at_x_max


@pytest.mark.parametrize('solver', ['zoh', 'exact', 'article'])
def test_supply_saturation_is_flagged(solver):
    p = CoreXYParams(supply_voltage=5.0)
    a, b = CoreXYDevice(p, solver=solver), CoreXYDevice(p, solver=solver)
    for _ in range(200):
        a.step(12.0, -7.0)
        b.step(5.0, -5.0)
        sa = a.snapshot()
        assert sa.saturated and (sa.v1, sa.v2) == (5.0, -5.0)
        assert (sa.v1_command, sa.v2_command) == (12.0, -7.0)
        assert (a.x, a.y, a.dx, a.dy) == (b.x, b.y, b.dx, b.dy)
    b.step(4.0, -4.0)
    assert not b.snapshot().saturated


def test_unsaturated_by_default():
    dev = CoreXYDevice()
    dev.step(24.0, -24.0)
    assert not dev.snapshot().saturated
    assert math.isinf(CoreXYParams(supply_voltage=math.inf).supply_voltage)


def test_new_travel_limits_must_contain_the_collar():
    device = CoreXYDevice()
    for _ in range(200):
        device.step(3.0, 3.0)
    before = device.params
    with pytest.raises(ParameterError, match='x_max'):
        device.set_params(before.replace(x_max=device.x / 2.0))
    assert device.params is before
    device.set_params(before.replace(x_max=device.x * 2.0))
    assert device.params.x_max == device.x * 2.0


@pytest.mark.parametrize('solver', ['exact', 'article'])
def test_set_time_rebases_time_and_leaves_the_physics_alone(solver):
    # The model is autonomous: a reset that keeps time running (set_time after
    # reset) gives bit-for-bit the trajectory of a fresh device, shifted in time.
    used = CoreXYDevice(CoreXYParams(), solver)
    for _ in range(500):
        used.step(3.0, 1.0)
    t_before = used.t
    used.reset(0.0, 0.0)
    used.set_time(t_before)
    fresh = CoreXYDevice(CoreXYParams(), solver)
    for k in range(300):
        v = (3.0, -2.0) if k < 150 else (0.5, 0.2)
        used.step(*v)
        fresh.step(*v)
        assert (used.x, used.y, used.dx, used.dy) == (fresh.x, fresh.y, fresh.dx, fresh.dy)
    assert used.t == t_before + 300 * used.params.time_step
    x = used.x
    used.set_time(0.0)
    assert (used.x, used.t) == (x, 0.0)
    with pytest.raises(InputError):
        used.set_time(math.nan)
