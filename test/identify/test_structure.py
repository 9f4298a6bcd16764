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


"""Identifiability: the eleven combinations, and free sets refused with one line."""

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.identify.fit import check_free_set, DEFAULT_FREE
from corexy_sim.identify.structure import combinations
from corexy_sim.model.dynamics import damping_coefficient, input_gain, mass_diagonal
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np
import pytest


def test_combinations_are_the_models_masses_damping_and_capacities_over_the_gain():
    p = CoreXYParams(belt_tension_1=1.7, mu_rail_y_static=0.5)
    g = input_gain(p)
    expect = ([m / g for m in mass_diagonal(p)] + [-damping_coefficient(p) / g]
              + [c / g for c in group_capacities(p, kinetic=True)]
              + [c / g for c in group_capacities(p)])
    assert np.allclose(combinations(p), expect, rtol=1e-15)


def _trajectory(p, volts):
    dev = CoreXYDevice(p)
    out = []
    for a, b in volts:
        dev.step(a, b)
        out.append((dev.x, dev.y))
    return np.array(out)


def test_a_null_direction_the_check_names_really_leaves_the_motion_unchanged():
    # Scaling P1 up and belt 1's coefficients down by the same factor is the null
    # direction the check refuses: the simulated motion is the same to rounding.
    p = CoreXYParams()
    q = p.replace(belt_tension_1=2.0, mu_belt_1_static=0.2, mu_belt_1_kinetic=0.1)
    volts = [(2.0, 0.3)] * 300 + [(0.0, 0.0)] * 100 + [(-1.0, 1.6)] * 300
    assert np.allclose(_trajectory(p, volts), _trajectory(q, volts), atol=1e-12)
    with pytest.raises(InputError) as e:
        check_free_set(['belt_tension_1', 'mu_belt_1_static', 'mu_belt_1_kinetic'], p)
    msg = str(e.value)
    assert 'unidentifiable' in msg and 'belt_tension_1' in msg and '\n' not in msg


def test_the_default_set_and_other_full_rank_sets_pass():
    p = CoreXYParams()
    check_free_set(list(DEFAULT_FREE), p)
    check_free_set(['torque_constant', 'belt_tension_1', 'mu_rail_y_kinetic'], p)
    check_free_set(['collar_mass', 'gantry_mass', 'back_emf_constant'], p)


@pytest.mark.parametrize('free, words', [
    (['torque_constant', 'motor_resistance'], 'ratio'),
    (['belt_tension_2', 'mu_belt_2_static', 'mu_belt_2_kinetic', 'rotor_inertia'],
     'belt_tension_2'),
    (['friction_arm', 'belt_tension_1', 'belt_tension_2'], 'unidentifiable'),
    (['gravity', 'mu_rail_y_static', 'mu_rail_y_kinetic', 'mu_rail_x_static',
      'mu_rail_x_kinetic', 'collar_mass', 'gantry_mass', 'rotor_inertia', 'pulley_inertia'],
     'unidentifiable'),
    (['no_such_thing'], 'not a parameter'),
    (['rotor_inertia', 'rotor_inertia'], 'twice'),
    (['time_step'], 'cannot be fitted'),
    (['x_max'], 'cannot be fitted'),
    ([], 'empty'),
])
def test_bad_free_sets_are_refused_with_one_line(free, words):
    with pytest.raises(InputError) as e:
        check_free_set(free, CoreXYParams())
    assert words in str(e.value)
    assert '\n' not in str(e.value)


def test_masses_seen_only_through_the_two_diagonal_masses_are_refused():
    # Without gravity the collar mass loads no rail: J, J' and m enter only M_11, M_22.
    flat = CoreXYParams(gravity=0.0)
    check_free_set(['rotor_inertia', 'pulley_inertia'], flat)
    with pytest.raises(InputError, match='unidentifiable'):
        check_free_set(['rotor_inertia', 'pulley_inertia', 'collar_mass'], flat)
    # With gravity the rails' normal forces tell the collar mass apart.
    check_free_set(['rotor_inertia', 'pulley_inertia', 'collar_mass'], CoreXYParams())


def test_a_parameter_that_does_not_enter_at_the_prior_is_refused():
    # With belt 1 slack (P1 = 0) its coefficients act on nothing.
    with pytest.raises(InputError, match='does not change the motion'):
        check_free_set(['mu_belt_1_kinetic'], CoreXYParams(belt_tension_1=0.0))
