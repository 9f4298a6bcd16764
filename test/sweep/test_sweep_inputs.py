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
Sweeps over the ramp's and the rectangular input's numbers, and a params_file as the base.

Each run is checked against one :class:`CoreXYDevice` stepped with a signal built
from that run's values by :mod:`corexy_sim.offline.signals` directly.
"""

import math

from corexy_sim.device import CoreXYDevice
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import signals
from corexy_sim.sweep import from_dict, run_sweep, SpecError
import numpy as np
import pytest
from sweep_util import read

pytest.importorskip('pyarrow', reason='the sweep extra (pyarrow) is missing')


def _final(params, signal, duration):
    # The collar at the end, stepped by one device from a Python loop.
    steps = int(math.ceil(duration / params.time_step - 1e-9))
    volts = signal.sample(params.time_step * np.arange(steps))
    dev = CoreXYDevice(params)
    for v1, v2 in volts.tolist():
        dev.step(v1, v2)
    return dev.x, dev.y


def _rows(plan, tmp_path):
    result = run_sweep(plan, str(tmp_path / 'out'), workers=0, log=None, heatmaps=False)
    return result, read(tmp_path / 'out' / 'results.parquet').to_pylist()


def test_ramp_rate_offset_and_start_are_axes(tmp_path):
    plan = from_dict({
        'scenario': {'duration': 0.12, 'input': {'ramp': {'rate': [20.0, 0.0], 'start': 0.02}}},
        'axes': {'input.ramp.rate.1': {'values': [60.0, 150.0]},
                 'input.ramp.offset.2': {'values': [0.0, 4.0]},
                 'input.ramp.start': {'uniform': [0.0, 0.05]}},
        'samples': 2, 'seed': 3, 'metrics': ['final_x', 'final_y']})
    result, rows = _rows(plan, tmp_path)
    assert result.status == {'ok': 8}
    for r in rows:
        sig = signals.ramp([r['input.ramp.rate.1'], 0.0], r['input.ramp.start'],
                           [0.0, r['input.ramp.offset.2']])
        assert (r['final_x'], r['final_y']) == _final(CoreXYParams(), sig, 0.12)
    assert len({r['final_x'] for r in rows}) == 8


def test_rectangular_step_numbers_are_axes_and_a_step_out_of_order_is_invalid(tmp_path):
    steps = [[0.0, 3.0, 0.0], [0.05, 0.0, 3.0], [0.08, -2.0, 0.0]]
    plan = from_dict({
        'scenario': {'duration': 0.1, 'input': {'rectangular': {'steps': steps}}},
        'axes': {'input.rectangular.steps.2.t': {'values': [0.03, 0.09]},
                 'input.rectangular.steps.1.v1': {'values': [2.0, 4.0]}},
        'metrics': ['final_x', 'final_y']})
    result, rows = _rows(plan, tmp_path)
    assert result.status == {'ok': 2, 'invalid': 2}
    for r in rows:
        table = [list(s) for s in steps]
        table[1][0] = r['input.rectangular.steps.2.t']
        table[0][1] = r['input.rectangular.steps.1.v1']
        if r['input.rectangular.steps.2.t'] > steps[2][0]:
            assert r['status'] == 'invalid'
            with pytest.raises(signals.SignalError) as info:
                signals.rectangular(table)
            assert r['error'] == ' '.join(str(info.value).split())
            continue
        assert (r['final_x'], r['final_y']) == _final(CoreXYParams(),
                                                      signals.rectangular(table), 0.1)


@pytest.mark.parametrize('axis, shape, needle', [
    ('input.csv', 'csv', 'no numbers in the spec'),
    ('input.ramp.rate', 'ramp', 'input.ramp.rate.1'),
    ('input.rectangular.steps.4.t', 'rectangular', 'input.rectangular.steps.3.v2'),
    ('time_step', 'circle', 'one sweep per time step'),
])
def test_what_cannot_be_swept_is_refused_with_the_reason(tmp_path, axis, shape, needle):
    csv = tmp_path / 'in.csv'
    csv.write_text('t,v1,v2\n0.0,1.0,0.0\n')
    inputs = {'csv': str(csv), 'ramp': {'rate': [1.0, 0.0]},
              'rectangular': {'steps': [[0.0, 1.0, 0.0], [0.1, 0.0, 0.0], [0.2, 1.0, 1.0]]},
              'circle': {'amplitude': 1.0, 'frequency': 1.0}}
    with pytest.raises(SpecError) as info:
        from_dict({'scenario': {'duration': 0.1, 'input': {shape: inputs[shape]}},
                   'axes': {axis: {'values': [0.001]}}})
    assert info.value.field == f'axes.{axis}'
    assert needle in info.value.rule


def _params_file(path, text):
    path.write_text(text)
    return str(path)


def test_params_file_is_the_base_the_scenario_and_the_axes_override(tmp_path):
    _params_file(tmp_path / 'machine.yaml', (
        '/**:\n  ros__parameters:\n    belt_tension_2: 2.5\n    mu_rail_y_kinetic: 0.1\n'
        '    collar_mass: 0.7\n    solver: zoh\n    timer_period: 0.001\n'
        'other_node:\n  ros__parameters:\n    collar_mass: 9.0\n'))
    spec = {'params_file': 'machine.yaml',
            'scenario': {'duration': 0.05, 'parameters': {'collar_mass': 0.6},
                         'input': {'constant': {'v1': 3.0, 'v2': 1.0}}},
            'axes': {'belt_tension_2': {'values': [0.5, 1.5]}},
            'metrics': ['final_x', 'final_y']}
    plan = from_dict(spec, base_dir=str(tmp_path))
    base = plan.scenario.params
    assert (base.belt_tension_2, base.mu_rail_y_kinetic, base.collar_mass) == (2.5, 0.1, 0.6)
    _result, rows = _rows(plan, tmp_path)
    for r in rows:
        p = CoreXYParams(mu_rail_y_kinetic=0.1, collar_mass=0.6,
                         belt_tension_2=r['belt_tension_2'])
        assert (r['final_x'], r['final_y']) == _final(p, signals.constant(3.0, 1.0), 0.05)
    other = from_dict(dict(spec, params_file={'path': 'machine.yaml', 'node': '/other_node'},
                           scenario=dict(spec['scenario'], parameters={})),
                      base_dir=str(tmp_path))
    # /** reaches every node; the later entry, the node's own, wins (rcl's rule).
    assert other.scenario.params.collar_mass == 9.0
    assert other.scenario.params.belt_tension_2 == 2.5


@pytest.mark.parametrize('text, field, needle', [
    ('/**:\n  ros__parameters:\n    belt_tension_9: 1.0\n', 'scenario.parameters.belt_tension_9',
     'unknown'),
    ('belt_tension_1: 2.0\n', 'params_file', 'not a ROS 2 parameters file'),
    ('/xy/corexy_sim:\n  ros__parameters:\n    belt_tension_1: 2.0\n', 'params_file',
     'none of its entries reaches the node /corexy_sim'),
    (None, 'params_file', 'cannot read'),
])
def test_a_bad_params_file_names_the_field(tmp_path, text, field, needle):
    if text is not None:
        _params_file(tmp_path / 'machine.yaml', text)
    with pytest.raises(SpecError) as info:
        from_dict({'params_file': 'machine.yaml',
                   'scenario': {'duration': 0.05, 'input': {'constant': {'v1': 1.0, 'v2': 0.0}}},
                   'axes': {'belt_tension_1': {'values': [1.0]}}}, base_dir=str(tmp_path))
    assert info.value.field == field
    assert needle in str(info.value)


def test_a_derived_coefficient_out_of_range_is_an_invalid_run_with_its_rule(tmp_path):
    # 1/r = 1e70 passes CoreXYParams' own rules but not the derived range
    # (dynamics.check_derived): the run is invalid with that rule, the others run.
    plan = from_dict({
        'scenario': {'duration': 0.02, 'input': {'constant': {'v1': 3.0, 'v2': 0.0}}},
        'axes': {'pulley_radius': {'values': [0.05, 1e-70, 0.04]}},
        'metrics': ['final_x']})
    result, rows = _rows(plan, tmp_path)
    assert result.status == {'ok': 2, 'invalid': 1}
    from corexy_sim.batch import BatchDevices
    from corexy_sim.errors import ParameterError
    with pytest.raises(ParameterError) as info:
        BatchDevices([CoreXYParams(pulley_radius=1e-70)])
    assert rows[1]['status'] == 'invalid'
    assert rows[1]['error'] == ' '.join(str(info.value).split())
    assert rows[2]['final_x'] == _final(CoreXYParams(pulley_radius=0.04),
                                        signals.constant(3.0, 0.0), 0.02)[0]
