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

from dataclasses import dataclass, field, fields
import math
from typing import Any, Optional

from corexy_sim.errors import SettingError
import numpy as np


@dataclass(frozen=True)
class MeasurementParams:
    """
    Sensor model of the published state; all zero is an ideal sensor.

    Every field is a number >= 0 (ints for counts and the seed); a new sensor
    parameter is one field here, and the ROS node declares, validates and
    documents it from its spec in :mod:`corexy_sim.ros.node_params`.

    :param encoder_counts: counts per motor revolution (0: no quantization)
    :param position_noise: standard deviation of the collar position noise [m]
    :param velocity_noise: standard deviation of the collar velocity noise [m/s]
    :param current_noise: standard deviation of the motor current noise [A]
    :param noise_seed: seed of the noise generator (the same seed, the same noise)
    """

    encoder_counts: int = 0
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    current_noise: float = 0.0
    #: Not a property of the sensor: an ideal sensor ignores it.
    noise_seed: int = field(default=0, metadata={'seed': True})

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in (int, 'int'):
                if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                    raise SettingError(f.name, value, 'must be an int >= 0' + (
                        '' if f.metadata.get('seed') else ' (0 disables)'))
            elif isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0.0:
                raise SettingError(f.name, value, 'must be a finite number >= 0')

    @property
    def ideal(self) -> bool:
        """Return True when the sensor changes nothing (every field but the seed is 0)."""
        return all(getattr(self, f.name) == 0 for f in fields(self) if not f.metadata.get('seed'))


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
    :param rng: the random generator for the noise; default: one seeded with
        ``params.noise_seed`` (reproducible runs)
    """

    def __init__(self, device: Any, params: MeasurementParams,
                 rng: Optional[np.random.Generator] = None):
        self._device = device
        self.params = params
        self._rng = np.random.default_rng(params.noise_seed) if rng is None else rng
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
