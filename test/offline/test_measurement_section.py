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

"""The scenario's ``measurement:`` section: parsing, and the sensor model on a run's rows."""

import math

from corexy_sim.device import CoreXYDevice
from corexy_sim.model.measurement import ColumnSensor, MeasuredState, MeasurementParams
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import runner, scenario, signals
import numpy as np
import pytest

BASE = {'duration': 1.0, 'input': {'circle': {'amplitude': 3.0, 'frequency': 1.0}}}


def _scen(measurement):
    return scenario.from_dict(dict(BASE, measurement=measurement))


def test_the_section_takes_the_node_parameters_by_name():
    s = _scen({'encoder_counts': 4096, 'position_noise': 2.0e-5, 'velocity_noise': 1.0e-3,
               'current_noise': 0.01, 'noise_seed': 7})
    assert s.measurement == MeasurementParams(4096, 2.0e-5, 1.0e-3, 0.01, 7)
    # It survives scenario.yaml (to_dict), and an absent section is the ideal sensor.
    again = scenario.from_dict(s.to_dict())
    assert again.measurement == s.measurement
    assert scenario.from_dict(BASE).measurement.ideal
    assert 'measurement' not in scenario.from_dict(BASE).to_dict()


@pytest.mark.parametrize('section, field, words', [
    ({'encoder': 10}, 'measurement.encoder', 'unknown key'),
    ({'encoder_counts': -1}, 'measurement.encoder_counts', 'must lie in'),
    ({'encoder_counts': 4096.0}, 'measurement.encoder_counts', 'must be a int'),
    ({'position_noise': math.nan}, 'measurement.position_noise', 'NaN'),
    ({'position_noise': 2.0}, 'measurement.position_noise', 'must lie in [0.0, 1.0]'),
    ({'noise_seed': True}, 'measurement.noise_seed', 'must be a int'),
    ([1, 2], 'measurement', 'must be a mapping'),
])
def test_bad_sections_name_the_field(section, field, words):
    with pytest.raises(scenario.ScenarioError) as info:
        _scen(section)
    assert info.value.field == field
    assert words in str(info.value)


def test_the_column_sensor_is_the_node_sensor_without_noise():
    # Encoder only: no random draws, so the chunked model must give what the node's
    # step-by-step MeasuredState gives, sample for sample.
    p = CoreXYParams()
    sensor = MeasurementParams(encoder_counts=1000)
    dev = CoreXYDevice(p)
    node_view = MeasuredState(dev, sensor)
    volts = signals.circle(3.0, 1.0).sample(p.time_step * np.arange(500))
    expected = []
    for v1, v2 in volts:
        dev.step(v1, v2)
        node_view.update()
        expected.append((node_view.x, node_view.y, node_view.theta_1, node_view.theta_2))
    cols = runner.run(CoreXYDevice(p), signals.circle(3.0, 1.0), 0.5)
    raw = {name: cols[name] for name in ('x', 'y', 'vx', 'vy', 'i1', 'i2')}
    measured = ColumnSensor(sensor, p.pulley_radius, p.torque_constant)(raw)
    expected = np.array(expected)
    assert np.allclose(measured['x'], expected[:, 0], rtol=0, atol=1e-15)
    assert np.allclose(measured['y'], expected[:, 1], rtol=0, atol=1e-15)
    assert np.array_equal(raw['x'], cols['x'])      # the input columns are untouched


def test_the_noise_has_the_asked_spread_and_is_reproducible():
    p = CoreXYParams()
    sensor = MeasurementParams(position_noise=1e-4, velocity_noise=1e-3, current_noise=0.02,
                               noise_seed=3)
    n = 20000
    cols = {k: np.zeros(n) for k in ('x', 'y', 'vx', 'vy', 'i1', 'i2')}
    a = ColumnSensor(sensor, p.pulley_radius, p.torque_constant)(cols)
    b = ColumnSensor(sensor, p.pulley_radius, p.torque_constant)(cols)
    for key, sigma in (('x', 1e-4), ('y', 1e-4), ('vx', 1e-3), ('i2', 0.02)):
        assert abs(np.std(a[key]) / sigma - 1.0) < 0.03
        assert np.array_equal(a[key], b[key])
