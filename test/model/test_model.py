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

"""Kinematics (Eqs. 1-14), the matrices of Eq. 34 (Table 1) and the friction groups."""

import math

from corexy_sim.model import kinematics
from corexy_sim.model.dynamics import damping_matrix, input_gain, input_matrix, mass_matrix
from corexy_sim.model.friction import element_forces, friction_elements, group_capacities
from corexy_sim.model.params import CoreXYParams
from helpers import article_capacities
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

finite = st.floats(-10.0, 10.0, allow_nan=False)
R = 0.05


@settings(max_examples=50, deadline=None)
@given(finite, finite)
def test_motor_angles_round_trip(x, y):
    t1, t2 = kinematics.motor_angles(x, y, R)
    # Eqs. 1 and 6 integrated: theta_1 = (x + y) / r, theta_2 = (x - y) / r.
    assert t1 == pytest.approx((x + y) / R, abs=1e-9)
    assert t2 == pytest.approx((x - y) / R, abs=1e-9)
    bx, by = kinematics.collar_from_motors(t1, t2, R)
    assert bx == pytest.approx(x, abs=1e-12)
    assert by == pytest.approx(y, abs=1e-12)


@settings(max_examples=50, deadline=None)
@given(finite, finite)
def test_motor_rates_round_trip(dx, dy):
    w1, w2 = kinematics.motor_rates(dx, dy, R)
    # Eqs. 11-12: dx = r (w1 + w2) / 2, dy = r (w1 - w2) / 2.
    assert R * (w1 + w2) / 2 == pytest.approx(dx, abs=1e-12)
    assert R * (w1 - w2) / 2 == pytest.approx(dy, abs=1e-12)


def test_pulley_rates_follow_eqs_1_to_10():
    dx, dy = 0.3, -0.7
    rates = dict(zip(kinematics.PULLEY_NAMES, kinematics.pulley_rates(dx, dy, R)))
    expected = {'1^0': (dx + dy) / R, '1^1': -dx / R, '1^2': (dx + dy) / R,
                '1^3': (dx + dy) / R, '1^4': dx / R, '2^0': (dx - dy) / R,
                '2^1': -dx / R, '2^2': (dx - dy) / R, '2^3': (dx - dy) / R, '2^4': dx / R}
    assert rates == pytest.approx(expected, rel=1e-12)


def test_matrices_match_table_1():
    p = CoreXYParams()
    np.testing.assert_allclose(mass_matrix(p), np.diag([0.145, 0.155]), rtol=1e-12)
    np.testing.assert_allclose(damping_matrix(p), -2.0 * 2.0 * 0.03 / (0.05 * 0.9) * np.eye(2),
                               rtol=1e-12)
    assert damping_matrix(p)[0, 0] == pytest.approx(-2.6667, abs=1e-4)
    assert input_gain(p) == pytest.approx(2.2222, abs=1e-4)
    np.testing.assert_allclose(input_matrix(p), 2.0 / 0.9 * np.array([[1, 1], [1, -1]]),
                               rtol=1e-12)


def test_mass_matrix_from_eq_36_other_values():
    p = CoreXYParams(collar_mass=0.7, gantry_mass=2.0, rotor_inertia=2e-4,
                     pulley_inertia=1e-4, pulley_radius=0.02)
    r = 0.02
    expected = np.diag([0.7 * r + 8e-4 / r + 4e-4 / r, 2.7 * r + 4e-4 / r + 4e-4 / r])
    np.testing.assert_allclose(mass_matrix(p), expected, rtol=1e-12)


def test_group_capacities_table_1():
    p = CoreXYParams()
    caps = group_capacities(p)
    np.testing.assert_allclose(caps, article_capacities(p), rtol=1e-12)
    np.testing.assert_allclose(caps, (2.3608, 0.2943, 1.9314, 1.9314), atol=1e-4)
    np.testing.assert_allclose(group_capacities(p, kinetic=True), np.array(caps) / 2,
                               rtol=1e-12)


@pytest.mark.parametrize('changes', [
    {'belt_tension_1': 2.0, 'belt_tension_2': 1.0},
    {'belt_tension_1': 0.5, 'belt_tension_2': 3.0, 'friction_arm': 0.3},
    {'mu_belt_1_static': 0.6, 'mu_rail_y_kinetic': 0.1, 'gravity': 1.6},
])
def test_group_capacities_other_parameters(changes):
    p = CoreXYParams().replace(**changes)
    np.testing.assert_allclose(group_capacities(p), article_capacities(p), rtol=1e-12)
    np.testing.assert_allclose(group_capacities(p, kinetic=True),
                               article_capacities(p, kinetic=True), rtol=1e-12)


def test_twelve_elements_with_the_article_normal_forces():
    p = CoreXYParams(belt_tension_1=2.0, belt_tension_2=3.0)
    els = {e.name: e for e in friction_elements(p)}
    assert len(els) == 12
    assert els['pulley_1^0'].normal_force == pytest.approx(4.0)
    assert els['pulley_2^0'].normal_force == pytest.approx(6.0)
    assert els['pulley_1^3'].normal_force == pytest.approx(2.0 * math.sqrt(2.0))
    assert els['pulley_2^1'].normal_force == pytest.approx(3.0 * math.sqrt(2.0))
    assert els['rail_x'].normal_force == pytest.approx(0.5 * 9.81)
    assert els['rail_y'].normal_force == pytest.approx(1.5 * 9.81)


@settings(max_examples=100, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3))
def test_each_element_opposes_its_own_rate(dx, dy):
    p = CoreXYParams()
    for e, (bx, by) in zip(friction_elements(p), element_forces(p, dx, dy)):
        a, b = e.direction
        rate = a * dx + b * dy
        power = bx * dx + by * dy
        # Virtual work: the element's power is -|torque| |rate| (times 1/r for pulleys).
        assert power <= 1e-15
        if rate != 0.0:
            assert power == pytest.approx(-e.kinetic * abs(rate), rel=1e-12, abs=1e-12)
