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


"""The shipped scenario files run the article's experiments as experiments.py defines them."""

import os

from corexy_sim.errors import OFFLINE_EXTRA
from corexy_sim.offline.experiments import ACCURACY_EXPERIMENTS, FIGURE_EXPERIMENTS
import numpy as np
import pytest

pytest.importorskip('yaml', reason=f'scenario files need PyYAML: {OFFLINE_EXTRA}')

from corexy_sim.offline import scenario  # noqa: E402, I100 (after the skip)

SCENARIOS = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))), 'scenarios')

#: Scenario file -> (experiment, parameter changes the file makes on purpose).
SHIPPED = {
    'fig4_rectangular.yaml': ('fig4_rectangular', {}),
    'fig5_ramp.yaml': ('fig5_ramp', {}),
    'fig6_circle.yaml': ('fig6_circle', {}),
    'fig7a_circle.yaml': ('fig7a_circle', {}),
    'fig7a_circle_arm_0.3.yaml': ('fig7a_circle', {'friction_arm': 0.3}),
    'fig7b_circle.yaml': ('fig7b_circle', {}),
}


@pytest.mark.parametrize('filename', sorted(SHIPPED))
def test_scenario_file_is_the_experiment(filename):
    name, changes = SHIPPED[filename]
    exp = FIGURE_EXPERIMENTS[name]
    scen = scenario.load(os.path.join(SCENARIOS, filename))
    assert scen.duration == exp.duration
    assert scen.params == exp.params(**changes)
    assert (scen.x0, scen.y0) == (0.0, 0.0)
    times = np.linspace(0.0, exp.duration, 4001)
    np.testing.assert_array_equal(scen.signal.sample(times), exp.signal.sample(times))
    assert scen.signal.discontinuities(exp.duration) == exp.signal.discontinuities(exp.duration)


def test_every_article_scenario_is_listed():
    shipped = {f for f in os.listdir(SCENARIOS) if f.startswith('fig') and f.endswith('.yaml')}
    assert shipped == set(SHIPPED)


def test_accuracy_excerpts_are_short_versions_of_the_figures():
    # Same experiments, same tensions; shorter, and (circles) faster, as the module says.
    assert set(ACCURACY_EXPERIMENTS) == set(FIGURE_EXPERIMENTS)
    for name, short in ACCURACY_EXPERIMENTS.items():
        full = FIGURE_EXPERIMENTS[name]
        assert (short.belt_tension_1, short.belt_tension_2) == (
            full.belt_tension_1, full.belt_tension_2)
        assert short.duration <= full.duration
        if name.endswith('circle'):
            assert short.signal.amplitude == full.signal.amplitude
