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


"""The sensor model: encoder quantization and seeded noise, never in the physics."""

import math

from corexy_sim.device import CoreXYDevice
from corexy_sim.model.measurement import MeasuredState, MeasurementParams, quantize_angle
import numpy as np
import pytest


def test_quantized_angle_is_the_last_count_passed():
    counts = 4000
    step = 2.0 * math.pi / counts
    for theta in (0.0, 0.3 * step, 1.0 * step, 2.7 * step, -0.2 * step, 1234.5678):
        q = quantize_angle(theta, counts)
        k = q / step
        assert abs(k - round(k)) < 1e-9
        assert q <= theta + 1e-15 and theta - q < step


def test_ideal_sensor_reports_the_device():
    device = CoreXYDevice()
    for _ in range(300):
        device.step(3.0, 1.0)
    m = MeasuredState(device, MeasurementParams(), np.random.default_rng(0))
    assert MeasurementParams().ideal
    for name in ('theta_1', 'theta_2', 'dx', 'dy', 'i1', 'i2', 'omega_1', 'motor_torque_2',
                 't', 'stuck_w', 'v1'):
        assert getattr(m, name) == pytest.approx(getattr(device, name), abs=1e-12), name
    assert (m.x, m.y) == pytest.approx((device.x, device.y), abs=1e-12)


def test_encoder_pose_comes_from_the_quantized_motor_angles():
    device = CoreXYDevice()
    for _ in range(500):
        device.step(3.0, 1.0)
    counts = 1000
    m = MeasuredState(device, MeasurementParams(encoder_counts=counts), np.random.default_rng(0))
    r = device.params.pulley_radius
    step = 2.0 * math.pi / counts
    assert abs(m.theta_1 - device.theta_1) < step and abs(m.theta_2 - device.theta_2) < step
    assert m.x == pytest.approx(r * (m.theta_1 + m.theta_2) / 2.0)
    # The position error is bounded by the encoder resolution mapped through Eqs. 11-12.
    assert abs(m.x - device.x) <= r * step and abs(m.y - device.y) <= r * step


def test_noise_is_seeded_zero_mean_with_the_given_spread():
    device = CoreXYDevice()
    params = MeasurementParams(position_noise=1e-4, velocity_noise=2e-3, current_noise=0.05)
    samples = []
    m = MeasuredState(device, params, np.random.default_rng(42))
    for _ in range(4000):
        m.update()
        samples.append((m.x - device.x, m.dx - device.dx, m.i1 - device.i1))
    errors = np.array(samples)
    np.testing.assert_allclose(errors.std(axis=0), [1e-4, 2e-3, 0.05], rtol=0.06)
    assert np.all(np.abs(errors.mean(axis=0)) < 4 * errors.std(axis=0) / math.sqrt(4000))
    # The same seed gives the same measurements, another seed others; the device
    # itself is never touched.

    def reading(seed):
        m = MeasuredState(device, params, np.random.default_rng(seed))
        return m.x, m.dx, m.i1
    assert reading(7) == reading(7) and reading(7) != reading(8)
    assert device.x == 0.0 and device.dx == 0.0


@pytest.mark.parametrize('kwargs', [{'encoder_counts': -1}, {'encoder_counts': 2.5},
                                    {'position_noise': -1e-3}, {'current_noise': math.nan},
                                    {'velocity_noise': math.inf}])
def test_bad_sensor_parameters_are_rejected_by_name(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        MeasurementParams(**kwargs)
