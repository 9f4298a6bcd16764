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
The node's parameter spec table: validation rules and the copies derived from it (no ROS).

The node declares, validates and applies parameters from this table alone
(checked under real ROS in test_sim_node.py); here the rules themselves, the
sensor model's fields against their specs and the README table.
"""

from dataclasses import fields
import math
import pathlib
import re

from corexy_sim.errors import ParameterError
from corexy_sim.model.measurement import MeasurementParams
from corexy_sim.model.params import PARAMETER_NAMES
from corexy_sim.ros import node_params
from corexy_sim.ros.node_params import describe_core, NODE_PARAMETERS, validate
from corexy_sim.ros.realtime import CommandGuard, StepSchedule
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_every_sensor_field_has_a_spec_with_its_default():
    for f in fields(MeasurementParams):
        spec = NODE_PARAMETERS[f.name]
        assert spec.default == f.default and type(spec.default) is f.type, f.name
        assert spec.read_only and spec.effect == 'start', f.name
        # The spec's range lies inside what MeasurementParams accepts.
        low, high = spec.limits
        MeasurementParams(**{f.name: f.type(low)})
        MeasurementParams(**{f.name: f.type(high)})


def test_doubles_take_integers_and_refuse_other_types_and_nan():
    assert validate('command_timeout', 2) == 2.0 and type(validate('command_timeout', 2)) is float
    for bad in ('two', True, math.nan, None):
        with pytest.raises(ParameterError, match='command_timeout'):
            validate('command_timeout', bad)
    with pytest.raises(ParameterError, match='lockstep_steps'):
        validate('lockstep_steps', 2.0)
    with pytest.raises(ParameterError, match='lockstep'):
        validate('lockstep', 1)


@pytest.mark.parametrize('name, value', [('real_time_factor', -1.0), ('real_time_factor', 0.0),
                                         ('real_time_factor', 1e6), ('solver', 'euler'),
                                         ('initial_x', math.inf), ('max_catch_up_steps', 0),
                                         ('command_timeout', -0.1), ('noise_seed', -1)])
def test_bad_values_are_refused_with_name_and_rule(name, value):
    with pytest.raises(ParameterError, match=name) as info:
        validate(name, value)
    assert info.value.name == name and info.value.rule


def test_the_spec_rules_are_the_stepper_rules():
    # Every value the spec lets through, the stepper's own setter takes.
    for value in (0.001, 1.0, 1000.0):
        StepSchedule.check_real_time_factor(validate('real_time_factor', value))
    for value in (0.0, 0.5, 3600.0):
        CommandGuard.check_command_timeout(validate('command_timeout', value))


def test_only_run_time_parameters_have_a_setter():
    for name, spec in NODE_PARAMETERS.items():
        assert not (spec.apply is not None and spec.effect != 'now'), name
        assert spec.apply is None or callable(spec.apply), name
    # The node's own setters (publish_clock, hardware_states_rate) run under ROS
    # (test_sim_node.py).


class _Pieces:
    """What the schedule and guard setters act on: the node's two real pieces, no ROS."""

    def __init__(self):
        self.schedule = StepSchedule(0.001, lambda: 0.0)
        self.guard = CommandGuard(lambda: 0.0)


# A value other than the default for each run-time setting of the stepper, and
# where the node reads it back.
_CHANGES = {
    'real_time_factor': (2.5, lambda n: n.schedule.real_time_factor),
    'max_catch_up_steps': (7, lambda n: n.schedule.max_catch_up_steps),
    'lockstep': (True, lambda n: n.schedule.lockstep),
    'lockstep_steps': (4, lambda n: n.schedule.lockstep_steps),
    'step_on_command': (True, lambda n: n.schedule.step_on_command),
    'as_fast_as_possible': (True, lambda n: n.schedule.as_fast_as_possible),
    'command_timeout': (0.25, lambda n: n.guard.command_timeout),
}


@pytest.mark.parametrize('name', sorted(_CHANGES))
def test_each_stepper_setting_is_applied_by_its_spec(name):
    value, read = _CHANGES[name]
    pieces = _Pieces()
    assert read(pieces) == NODE_PARAMETERS[name].default != value
    NODE_PARAMETERS[name].apply(pieces, validate(name, value))
    assert read(pieces) == value


def test_every_run_time_parameter_takes_effect_somewhere():
    # A parameter changeable at run time is applied by a setter, or read when needed.
    applied = {name for name, spec in NODE_PARAMETERS.items() if spec.apply is not None}
    read_when_needed = {'solver', 'reset_time', 'initial_x', 'initial_y'}
    run_time = {name for name, spec in NODE_PARAMETERS.items() if not spec.read_only}
    assert run_time == applied | read_when_needed
    assert applied - set(_CHANGES) == {'publish_clock', 'hardware_states_rate'}


def test_descriptions_point_to_the_readme_not_to_files_a_user_lacks():
    texts = [spec.describe() for spec in NODE_PARAMETERS.values()]
    texts += [describe_core(name) for name in PARAMETER_NAMES]
    for text in texts:
        assert 'MODEL.md' not in text and not re.search(r'\bissue\b', text), text
        assert 'README' in text, text


def test_readme_node_parameter_table_is_the_generated_one():
    text = (ROOT / 'docs' / 'readme' / 'node.md').read_text(encoding='utf-8')
    block = re.search(r'<!-- BEGIN table node_parameters -->\n(.*?)'
                      r'<!-- END table node_parameters -->', text, re.S)
    assert block, 'docs/readme/node.md holds the generated node parameter table'
    assert block.group(1) == node_params.markdown_table(), 'run python3 docs/readme/assemble.py'
    names = re.findall(r'^\| `([a-z_0-9]+)` \|', block.group(1), re.M)
    assert names == list(NODE_PARAMETERS)


def test_readme_sections_named_to_ros_users_exist():
    # Parameter descriptions and GetSimulatorFeatures' custom_info send users to them.
    headings = re.findall(r'^#+ (.+)$', (ROOT / 'README.md').read_text(), re.MULTILINE)
    for pointer in (node_params.README_NODE, node_params.README_CORE):
        section = re.fullmatch(r'README, section "(.+)"', pointer).group(1)
        assert section in headings, pointer
    node = (ROOT / 'corexy_sim' / 'ros' / 'node.py').read_text()
    assert 'README, section' not in node  # named through README_NODE, not by hand
