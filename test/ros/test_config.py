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

"""The installed config/corexy_sim.yaml holds every default of the node (no ROS needed)."""

import math
import pathlib

from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES
from corexy_sim.ros.node_params import CORE_RANGES, NODE_PARAMETERS, READ_ONLY_CORE
import pytest

yaml = pytest.importorskip('yaml', reason='pyyaml is needed to read the config file')

CONFIG = pathlib.Path(__file__).resolve().parents[2] / 'config' / 'corexy_sim.yaml'


def load():
    return yaml.safe_load(CONFIG.read_text())['/**']['ros__parameters']


def test_config_has_every_parameter_and_nothing_else():
    assert set(load()) == set(PARAMETER_NAMES) | set(NODE_PARAMETERS)


def test_config_core_values_are_the_defaults():
    values = load()
    defaults = CoreXYParams()
    for name in PARAMETER_NAMES:
        assert values[name] == getattr(defaults, name), name
    assert values['x_min'] == -math.inf and values['x_max'] == math.inf


def test_config_node_values_are_the_defaults_with_their_types():
    values = load()
    for name, spec in NODE_PARAMETERS.items():
        assert values[name] == pytest.approx(spec.default), name
        assert type(values[name]) is type(spec.default), name


def test_config_builds_valid_params():
    values = load()
    CoreXYParams.from_dict({name: values[name] for name in PARAMETER_NAMES})


def test_ranges_and_read_only_name_real_parameters():
    assert set(CORE_RANGES) <= set(PARAMETER_NAMES)
    assert set(READ_ONLY_CORE) <= set(PARAMETER_NAMES)
    for spec in NODE_PARAMETERS.values():
        assert spec.effect in ('now', 'reset', 'start')
        assert spec.read_only == (spec.effect == 'start')
        if spec.limits is not None:
            low, high = spec.limits
            assert low <= spec.default <= high


def test_every_shipped_params_file_is_keyed_for_any_namespace_and_name():
    # `ros2 launch ... namespace:=xy` (or a renamed node) must not silently drop a
    # shipped file: each section is keyed with rcl's /** wildcard.
    files = sorted(CONFIG.parent.glob('*.yaml'))
    sections = 0
    for path in files:
        document = yaml.safe_load(path.read_text())
        for key, section in document.items():
            if isinstance(section, dict) and 'ros__parameters' in section:
                assert str(key).startswith('/**'), f'{path.name}: {key}'
                sections += 1
    assert sections >= 1


def test_the_node_section_reaches_the_node_under_a_namespace_and_a_new_name():
    from corexy_sim.ros.description import node_parameters
    document = yaml.safe_load(CONFIG.read_text())
    for namespace, name in (('', 'corexy_sim'), ('xy', 'corexy_sim'), ('/a/b', 'machine_1')):
        assert node_parameters(document, name, namespace) == load(), (namespace, name)
