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
:class:`ColumnSensor` applies the same model to a run's rows, a chunk of
columns at a time (the offline runner's ``measurement:``).
"""

from dataclasses import dataclass, field, fields
import math
from typing import Any, Dict, Optional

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


class ColumnSensor:
    """
    The sensor model applied to a run's rows, a chunk of columns at a time.

    The same model as :class:`MeasuredState` (angles quantized, the collar from
    them by Eqs. 11-12, then Gaussian noise on position, velocity and current),
    vectorized over the rows of a chunk; the noise comes from one generator
    seeded with ``params.noise_seed``, so a run is reproducible whatever its
    chunk size (the draws are made per column, so the noise sequence differs
    from the node's step-by-step one for the same seed).

    :param params: the sensor model
    :param pulley_radius: r [m]
    :param torque_constant: Kt [N m / A], for the motor torque columns
    """

    def __init__(self, params: MeasurementParams, pulley_radius: float,
                 torque_constant: float):
        self.params = params
        self.r, self.kt = float(pulley_radius), float(torque_constant)
        self._rng = np.random.default_rng(params.noise_seed)

    def __call__(self, cols: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
        """
        Return the chunk as measured: a new dict, the input arrays untouched.

        :param cols: {name: array (n,)} with ``x``, ``y``, ``i1``, ``i2`` and the
            velocity as ``vx``, ``vy`` and/or ``dx``, ``dy`` [SI]; ``theta_1``,
            ``theta_2``, ``omega_*`` and ``motor_torque_*`` are replaced where present
            (the angles are computed from x, y where absent)
        """
        p, r = self.params, self.r
        out = dict(cols)
        x, y = np.asarray(cols['x'], dtype=float), np.asarray(cols['y'], dtype=float)
        n = len(x)
        if 'theta_1' in cols:
            th1 = np.asarray(cols['theta_1'], dtype=float)
            th2 = np.asarray(cols['theta_2'], dtype=float)
        else:
            th1, th2 = (x + y) / r, (x - y) / r
        if p.encoder_counts:
            step = 2.0 * math.pi / p.encoder_counts
            th1, th2 = np.floor(th1 / step) * step, np.floor(th2 / step) * step
        x, y = r * (th1 + th2) / 2.0, r * (th1 - th2) / 2.0
        vel = 'vx' if 'vx' in cols else 'dx'
        dx = np.asarray(cols[vel], dtype=float)
        dy = np.asarray(cols[vel.replace('x', 'y')], dtype=float)
        i1, i2 = np.asarray(cols['i1'], dtype=float), np.asarray(cols['i2'], dtype=float)
        normal = self._rng.normal
        if p.position_noise:
            x = x + normal(0.0, p.position_noise, n)
            y = y + normal(0.0, p.position_noise, n)
        if p.velocity_noise:
            dx = dx + normal(0.0, p.velocity_noise, n)
            dy = dy + normal(0.0, p.velocity_noise, n)
        if p.current_noise:
            i1 = i1 + normal(0.0, p.current_noise, n)
            i2 = i2 + normal(0.0, p.current_noise, n)
        out['x'], out['y'], out['i1'], out['i2'] = x, y, i1, i2
        for a, b in (('vx', 'vy'), ('dx', 'dy')):
            if a in cols:
                out[a], out[b] = dx, dy
        if 'theta_1' in cols:
            out['theta_1'], out['theta_2'] = th1, th2
        if 'omega_1' in cols:
            out['omega_1'], out['omega_2'] = (dx + dy) / r, (dx - dy) / r
        if 'motor_torque_1' in cols:
            out['motor_torque_1'], out['motor_torque_2'] = self.kt * i1, self.kt * i2
        return out
