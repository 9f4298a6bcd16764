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
Kinematics of the CoreXY (the article's Eqs. 1-14).

Every rate here is a linear function of the collar velocity (dx, dy) [m/s]; the
coefficients live in :data:`PULLEY_DIRECTIONS` so that the dynamics, the
friction elements and the messages all use the same Jacobian.
"""

from typing import Tuple

#: Pulley name -> (a, b): its angular rate is (a dx + b dy) / r  (Eqs. 1-10).
#: Superscript 0 is the motor pulley of each belt.
PULLEY_DIRECTIONS = {
    '1^0': (1, 1), '1^1': (-1, 0), '1^2': (1, 1), '1^3': (1, 1), '1^4': (1, 0),
    '2^0': (1, -1), '2^1': (-1, 0), '2^2': (1, -1), '2^3': (1, -1), '2^4': (1, 0),
}

#: Pulley names in a fixed order (belt 1 then belt 2), for arrays of shape (10,).
PULLEY_NAMES = tuple(PULLEY_DIRECTIONS)


def motor_angles(x: float, y: float, pulley_radius: float) -> Tuple[float, float]:
    """
    Motor angles from the collar position (Eqs. 1, 6 integrated from the origin).

    :param x: collar x [m]
    :param y: collar y [m]
    :param pulley_radius: r [m]
    :returns: (theta_1, theta_2) [rad]
    """
    return (x + y) / pulley_radius, (x - y) / pulley_radius


def motor_rates(dx: float, dy: float, pulley_radius: float) -> Tuple[float, float]:
    """
    Motor angular rates omega_1, omega_2 [rad/s] from the collar velocity [m/s] (Eqs. 1, 6).

    The same map takes accelerations to motor angular accelerations (Eqs. 13-14).
    """
    return (dx + dy) / pulley_radius, (dx - dy) / pulley_radius


def collar_from_motors(theta_1: float, theta_2: float,
                       pulley_radius: float) -> Tuple[float, float]:
    """
    Invert :func:`motor_angles` / :func:`motor_rates` (Eqs. 11-12).

    :param theta_1: motor 1 angle [rad] (or rate [rad/s])
    :param theta_2: motor 2 angle [rad] (or rate [rad/s])
    :param pulley_radius: r [m]
    :returns: (x, y) [m] (or (dx, dy) [m/s])
    """
    return (pulley_radius * (theta_1 + theta_2) / 2.0,
            pulley_radius * (theta_1 - theta_2) / 2.0)


def pulley_rates(dx: float, dy: float, pulley_radius: float) -> Tuple[float, ...]:
    """
    Angular rates of all ten pulleys [rad/s] in :data:`PULLEY_NAMES` order (Eqs. 1-10).

    Integrated from the origin the same expression gives the pulley angles [rad]
    from the collar position [m].
    """
    return tuple((a * dx + b * dy) / pulley_radius for a, b in PULLEY_DIRECTIONS.values())
