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
The breakaway brackets and the two-pass excitation (issue 17's static coefficients).

The truth each bracket is checked against is the hidden machine's facet supports
from the model (:func:`corexy_sim.model.dead_zone.facet_bounds` of its group
capacities), which the brackets never see: they come from the recorded voltages
and positions alone.
"""

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.identify.excitation import (design_excitation, refine_resolution,
                                            refinement_brackets)
from corexy_sim.identify.fit import _brackets, _Prepared
from corexy_sim.identify.recording import Recording
from corexy_sim.model.dead_zone import facet_bounds
from corexy_sim.model.dynamics import input_gain
from corexy_sim.model.friction import group_capacities
from corexy_sim.model.params import CoreXYParams
import numpy as np
import pytest

PRIOR = CoreXYParams()

#: Machines of the issue's range far from the prior: belt 1 at 2.8 N against belt
#: 2's 0.6 N (the octagon tilted so much that a push along x breaks away through
#: facet u or w while the collar then slides along x: the case that fooled the
#: bracket rule taking the facet from the direction of motion), and one with the
#: dead zone 4-6x the prior's.
MACHINES = [
    PRIOR.replace(belt_tension_1=2.8, belt_tension_2=0.6, mu_belt_1_static=0.9,
                  mu_belt_1_kinetic=0.3, mu_belt_2_static=0.3, mu_belt_2_kinetic=0.2,
                  mu_rail_x_static=0.15, mu_rail_x_kinetic=0.1, mu_rail_y_static=1.1,
                  mu_rail_y_kinetic=0.5, rotor_inertia=0.0015, pulley_inertia=0.0004),
    PRIOR.replace(belt_tension_1=2.5, belt_tension_2=2.9, mu_belt_1_static=0.8,
                  mu_belt_1_kinetic=0.45, mu_belt_2_static=0.9, mu_belt_2_kinetic=0.3,
                  mu_rail_x_static=1.0, mu_rail_x_kinetic=0.5, mu_rail_y_static=0.2,
                  mu_rail_y_kinetic=0.1, back_emf_constant=0.05),
]


def _record(truth: CoreXYParams, volts: np.ndarray) -> Recording:
    traj = CoreXYDevice(truth).run(volts)
    t = np.arange(len(volts) + 1) * truth.time_step
    v = np.vstack([volts, volts[-1:]])
    return Recording('hidden', t, v[:, 0], v[:, 1], x=np.concatenate([[0.0], traj.x]),
                     y=np.concatenate([[0.0], traj.y]))


def _bounds(recs, holdout=0.25):
    preps = [_Prepared(r, i, holdout, PRIOR.pulley_radius) for i, r in enumerate(recs)]
    return _brackets(preps, input_gain(PRIOR), 0.0)


@pytest.fixture(scope='module')
def first_pass():
    volts = design_excitation(PRIOR, 30.0, 1)
    return [(truth, _record(truth, volts)) for truth in MACHINES]


def test_first_pass_brackets_hold_the_true_supports(first_pass):
    for truth, rec in first_pass:
        supports = np.array(facet_bounds(group_capacities(truth)))
        lower, upper = _bounds([rec])
        assert (lower <= supports).all() and (supports <= upper).all(), (lower, supports, upper)
        # The shipped ramps reach 0.13x-10x of the prior's thresholds: this machine's
        # facets (up to 6x the prior's) break away, and at least two are bracketed.
        assert (lower > 0.0).all()
        assert np.isfinite(upper).sum() >= 2


def test_the_held_out_end_holds_no_ramp():
    # identify keeps the last 25 % out of the fit: it must be sliding, not ramps.
    volts = design_excitation(PRIOR, 30.0, 1)
    rec = _record(MACHINES[0], volts)
    lower_fit, upper_fit = _bounds([rec], holdout=0.25)
    lower_all, upper_all = _bounds([rec], holdout=0.0)
    assert np.array_equal(upper_fit, upper_all)


def test_a_second_pass_pins_every_facet_to_its_ramp_step(first_pass):
    for truth, rec in first_pass:
        lower, upper = _bounds([rec])
        # A first fit a few per cent off in every static coefficient.
        fitted = truth.replace(**{n: getattr(truth, n) * f for n, f in (
            ('mu_belt_1_static', 1.02), ('mu_belt_2_static', 0.98),
            ('mu_rail_x_static', 1.03), ('mu_rail_y_static', 0.97))})
        brackets = refinement_brackets(fitted, lower, upper)
        volts = design_excitation(fitted, 40.0, 2, brackets=brackets)
        lo2, hi2 = _bounds([rec, _record(truth, volts)])
        supports = np.array(facet_bounds(group_capacities(truth)))
        assert (lo2 <= supports).all() and (supports <= hi2).all()
        # Every facet now bracketed by about one step of its fine ramp.
        steps = np.array(refine_resolution(fitted, 40.0, brackets))
        assert ((hi2 - lo2) <= 1.01 * steps + 1e-12).all(), (hi2 - lo2, steps)
        assert ((hi2 - lo2) / supports < 5e-4).all()


def test_bad_brackets_are_refused():
    for bad in ([(1.0, 2.0)] * 3, [(1.0, float('nan'))] * 4, [(-1.0, 2.0)] * 4, 'abc'):
        with pytest.raises(InputError, match='brackets'):
            design_excitation(PRIOR, 20.0, 1, brackets=bad)
