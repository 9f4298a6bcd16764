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
What a sensor would report: encoder quantization and seeded noise on the published state.

The physics never sees this: a :class:`MeasuredState` sits between a device and
the message mapping.  Motor angles are quantized to the encoder's counts per
revolution (a CoreXY's position comes from its motor encoders, so the collar
pose is computed back from the quantized angles, Eqs. 11-12), then zero-mean
Gaussian noise from a generator the caller seeds is added to position,
velocity and current.  Every other field is the device's own.
"""

from dataclasses import dataclass
import math
from typing import Any

import numpy as np


@dataclass(frozen=True)
class MeasurementParams:
    """
    Sensor model of the published state; all zero is an ideal sensor.

    :param encoder_counts: counts per motor revolution (0: no quantization)
    :param position_noise: standard deviation of the collar position noise [m]
    :param velocity_noise: standard deviation of the collar velocity noise [m/s]
    :param current_noise: standard deviation of the motor current noise [A]
    """

    encoder_counts: int = 0
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    current_noise: float = 0.0

    def __post_init__(self):
        if isinstance(self.encoder_counts, bool) or not isinstance(self.encoder_counts, int) \
                or self.encoder_counts < 0:
            raise ValueError(f'encoder_counts = {self.encoder_counts!r} is invalid: must be an '
                             'int >= 0 (0 disables)')
        for name in ('position_noise', 'velocity_noise', 'current_noise'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0.0:
                raise ValueError(f'{name} = {value!r} is invalid: must be a finite number >= 0')

    @property
    def ideal(self) -> bool:
        """Return True when the sensor changes nothing."""
        return (self.encoder_counts == 0 and self.position_noise == 0.0
                and self.velocity_noise == 0.0 and self.current_noise == 0.0)


def quantize_angle(theta: float, counts: int) -> float:
    """
    Return an angle [rad] as an incremental encoder with ``counts`` per revolution reads it.

    The reading is the last count passed (floor), as a counter of edges gives it.
    """
    step = 2.0 * math.pi / counts
    return math.floor(theta / step) * step


class MeasuredState:
    """
    A device seen through a sensor: the same attributes, some of them measured.

    :param device: a :class:`~corexy_sim.device.CoreXYDevice`
    :param params: the sensor model
    :param rng: the random generator for the noise (seed it for reproducible runs)
    """

    def __init__(self, device: Any, params: MeasurementParams, rng: np.random.Generator):
        self._device = device
        self.params = params
        self._rng = rng
        self.update()

    def update(self) -> 'MeasuredState':
        """Take a new measurement of the device's current state; return self."""
        d, p = self._device, self.params
        r = d.params.pulley_radius
        theta_1, theta_2 = d.theta_1, d.theta_2
        if p.encoder_counts:
            theta_1 = quantize_angle(theta_1, p.encoder_counts)
            theta_2 = quantize_angle(theta_2, p.encoder_counts)
        # The collar from the (quantized) motor angles, Eqs. 11-12.
        x, y = r * (theta_1 + theta_2) / 2.0, r * (theta_1 - theta_2) / 2.0
        dx, dy, i1, i2 = d.dx, d.dy, d.i1, d.i2
        normal = self._rng.normal
        if p.position_noise:
            x += p.position_noise * normal()
            y += p.position_noise * normal()
        if p.velocity_noise:
            dx += p.velocity_noise * normal()
            dy += p.velocity_noise * normal()
        if p.current_noise:
            i1 += p.current_noise * normal()
            i2 += p.current_noise * normal()
        self.theta_1, self.theta_2 = theta_1, theta_2
        self.x, self.y, self.dx, self.dy, self.i1, self.i2 = x, y, dx, dy, i1, i2
        kt = d.params.torque_constant
        self.omega_1, self.omega_2 = (dx + dy) / r, (dx - dy) / r
        self.motor_torque_1, self.motor_torque_2 = kt * i1, kt * i2
        return self

    def __getattr__(self, name: str) -> Any:
        # Everything not measured (time, flags, bounds, applied voltages) is the device's.
        return getattr(self._device, name)
