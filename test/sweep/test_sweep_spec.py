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

"""Sweep specs: bad ones exit 2 with one line naming the field; expansion and draws."""

import copy
import itertools
import math
import socket
import time

from corexy_sim.cli import main
from corexy_sim.sweep import from_dict, SpecError
from corexy_sim.sweep.spec import DRAW_BLOCK
import numpy as np
import pytest
from sweep_util import SPEC, write_spec


def _spec(**changes):
    spec = copy.deepcopy(SPEC)
    for key, value in changes.items():
        if value is None:
            spec.pop(key, None)
        else:
            spec[key] = value
    return spec


def _axes(**axes):
    spec = copy.deepcopy(SPEC)
    spec['axes'] = axes
    spec.pop('samples')
    spec.pop('seed')
    return spec


BAD = [
    ('unknown parameter', _axes(belt_tension_9={'values': [1.0]}), 'axes.belt_tension_9',
     'unknown parameter or axis'),
    ('unknown input axis', _axes(**{'input.constant.v1': {'values': [1.0]}}),
     'axes.input.constant.v1', 'unknown input axis'),
    ('time step', _axes(time_step={'values': [1e-3]}), 'axes.time_step', 'cannot be swept'),
    ('unknown key', _spec(axis={}), 'axis', 'unknown key'),
    ('unknown axis key', _axes(belt_tension_1={'linspace': [1, 2, 3], 'step': 1}),
     'axes.belt_tension_1.step', 'unknown key'),
    ('empty values', _axes(belt_tension_1={'values': []}), 'axes.belt_tension_1.values',
     'is empty'),
    ('empty linspace', _axes(belt_tension_1={'linspace': [0.5, 3.0, 0]}),
     'axes.belt_tension_1.linspace[2]', 'is empty'),
    ('no axes', _spec(axes={}), 'axes', 'non-empty'),
    ('uniform bounds', _spec(axes={'mu_belt_1_static': {'uniform': [0.6, 0.3]}}),
     'axes.mu_belt_1_static.uniform', 'impossible bounds'),
    ('normal bounds', _spec(axes={'belt_tension_1': {'normal': [1.0, 0.01],
                                                     'bounds': [5.0, 6.0]}}),
     'axes.belt_tension_1.bounds', 'impossible bounds'),
    ('normal bounds reversed', _spec(axes={'belt_tension_1': {'normal': [1.0, 0.1],
                                                              'bounds': [2.0, 1.0]}}),
     'axes.belt_tension_1.bounds', 'impossible bounds'),
    ('lognormal bounds', _spec(axes={'belt_tension_1': {'lognormal': [0.0, 0.1],
                                                        'bounds': [-2.0, -1.0]}}),
     'axes.belt_tension_1.bounds', 'impossible bounds'),
    ('bounds on uniform', _spec(axes={'belt_tension_1': {'uniform': [1.0, 2.0],
                                                         'bounds': [1.0, 2.0]}}),
     'axes.belt_tension_1.bounds', 'normal and lognormal only'),
    ('max_runs', _spec(max_runs=23), 'max_runs', '24 runs, more than max_runs = 23'),
    ('random without samples', _spec(samples=None), 'samples', 'is required'),
    ('random without seed', _spec(seed=None), 'seed', 'is required'),
    ('samples without random', dict(_axes(belt_tension_1={'values': [1.0]}), samples=3),
     'samples', 'needs a random axis'),
    ('zip of unequal axes', dict(_axes(belt_tension_1={'values': [1.0, 2.0]},
                                       belt_tension_2={'values': [1.0]}), combine='zip'),
     'combine', 'one length'),
    ('unknown metric', _spec(metrics=['final_z']), 'metrics[0]', 'is unknown'),
    ('bad scenario', _spec(scenario={'duration': -1.0, 'input': {'constant': {'v1': 0,
                                                                              'v2': 0}}}),
     'scenario.duration', 'must be > 0'),
    ('string value', _axes(belt_tension_1={'values': ['1e-3']}),
     'axes.belt_tension_1.values[0]', 'must be a number'),
]


@pytest.mark.parametrize('spec,field,words', [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_spec_exits_2_with_one_line_naming_the_field(spec, field, words, tmp_path,
                                                         capsys):
    path = write_spec(tmp_path, spec)
    assert main(['sweep', path, '--out', str(tmp_path / 'out'), '--workers', '0']) == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err, err
    assert f"field '{field}'" in err and words in err, err
    assert not (tmp_path / 'out').exists()


def test_unreachable_scheduler_exits_2_with_the_address_after_a_bounded_wait(tmp_path,
                                                                             capsys):
    pytest.importorskip('distributed', reason='the sweep extra (dask[distributed]) is missing')
    with socket.socket() as s:      # a free port: nothing listens there afterwards
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    address = f'tcp://127.0.0.1:{port}'
    path = write_spec(tmp_path, SPEC)
    t0 = time.monotonic()
    code = main(['sweep', path, '--out', str(tmp_path / 'out'), '--scheduler', address,
                 '--connect-timeout', '2'])
    elapsed = time.monotonic() - t0
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert "field '--scheduler'" in err[-1] and address in err[-1] and 'after 2 s' in err[-1]
    assert elapsed < 60


def test_out_must_be_empty_unless_resume(tmp_path, capsys):
    path = write_spec(tmp_path, SPEC)
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'x').write_text('')
    assert main(['sweep', path, '--out', str(out), '--workers', '0']) == 2
    assert "field '--out'" in capsys.readouterr().err
    assert main(['sweep', path, '--out', str(tmp_path / 'none'), '--workers', '0',
                 '--resume']) == 2
    assert "field '--resume'" in capsys.readouterr().err


def test_grid_is_the_product_in_spec_order_with_samples_fastest():
    plan = from_dict(_spec())
    assert plan.runs == 4 * 2 * 3
    v = plan.values(0, plan.runs)
    grid = list(itertools.product(np.linspace(0.5, 3.0, 4), [0.1, 0.5]))
    for i in range(plan.runs):
        assert (v['belt_tension_1'][i], v['mu_rail_x_kinetic'][i]) == grid[i // 3]
    assert 0.3 <= v['mu_belt_1_static'].min() and v['mu_belt_1_static'].max() < 0.6
    assert len(set(v['mu_belt_1_static'].tolist())) == plan.runs


def test_logspace_gives_geometric_end_values_and_zip_pairs_axes():
    plan = from_dict(dict(_axes(belt_tension_1={'logspace': [0.1, 10.0, 3]},
                                belt_tension_2={'values': [1.0, 2.0, 3.0]}), combine='zip'))
    v = plan.values(0, plan.runs)
    assert plan.runs == 3
    np.testing.assert_allclose(v['belt_tension_1'], [0.1, 1.0, 10.0], rtol=1e-15)
    assert v['belt_tension_2'].tolist() == [1.0, 2.0, 3.0]


def test_draws_depend_on_the_run_index_only():
    # Any split into ranges, and any total count, gives each run the same value.
    small = from_dict(_spec(axes={'belt_tension_1': {'normal': [1.0, 0.2]}}, samples=50))
    large = from_dict(_spec(axes={'belt_tension_1': {'normal': [1.0, 0.2]}},
                            samples=3 * DRAW_BLOCK + 7))
    whole = large.values(0, large.runs)['belt_tension_1']
    cuts = [0, 1, 5, DRAW_BLOCK - 1, DRAW_BLOCK + 3, 2 * DRAW_BLOCK, large.runs]
    pieces = np.concatenate([large.values(a, b)['belt_tension_1']
                             for a, b in zip(cuts, cuts[1:])])
    assert pieces.view(np.int64).tolist() == whole.view(np.int64).tolist()
    assert small.values(0, 50)['belt_tension_1'].tolist() == whole[:50].tolist()
    other = from_dict(_spec(axes={'belt_tension_1': {'normal': [1.0, 0.2]}}, samples=50,
                            seed=12))
    assert other.values(0, 50)['belt_tension_1'].tolist() != whole[:50].tolist()


def _phi(z):
    return math.exp(-z * z / 2.0) / math.sqrt(2.0 * math.pi)


def _cdf(z):
    return 0.5 * math.erfc(-z / math.sqrt(2.0))


@pytest.mark.parametrize('body,mean,std', [
    ({'uniform': [0.3, 0.6]}, 0.45, 0.3 / math.sqrt(12.0)),
    ({'normal': [1.0, 0.5]}, 1.0, 0.5),
    ({'normal': [1.0, 0.5], 'bounds': [0.8, 2.5]}, None, None),
    ({'normal': [0.0, 1.0], 'bounds': [3.0, 4.0]}, None, None),     # the far upper tail
    ({'lognormal': [0.0, 0.25]}, math.exp(0.25 ** 2 / 2.0),
     math.sqrt((math.exp(0.25 ** 2) - 1.0) * math.exp(0.25 ** 2))),
])
def test_draws_follow_the_distribution(body, mean, std):
    n = 20000
    plan = from_dict(_spec(axes={'belt_tension_1': body}, samples=n))
    x = plan.values(0, n)['belt_tension_1']
    if mean is None:
        # The truncated normal's mean and variance (Johnson, Kotz & Balakrishnan).
        mu, s = body['normal']
        a, b = ((v - mu) / s for v in body['bounds'])
        z = _cdf(b) - _cdf(a)
        if a > 0:
            z = _cdf(-a) - _cdf(-b)
        mean = mu + s * (_phi(a) - _phi(b)) / z
        var = s * s * (1 + (a * _phi(a) - b * _phi(b)) / z - ((_phi(a) - _phi(b)) / z) ** 2)
        std = math.sqrt(var)
        assert body['bounds'][0] <= x.min() and x.max() <= body['bounds'][1]
    assert abs(x.mean() - mean) < 5 * std / math.sqrt(n), (x.mean(), mean)
    assert abs(x.std() - std) < 0.05 * std


def test_expanded_spec_reads_back_as_the_same_plan():
    import yaml
    plan = from_dict(_spec())
    again = from_dict(yaml.safe_load(yaml.safe_dump(plan.to_dict(), sort_keys=False)))
    assert again.to_dict() == plan.to_dict()
    assert again.values(0, again.runs)['mu_belt_1_static'].tolist() == \
        plan.values(0, plan.runs)['mu_belt_1_static'].tolist()


def test_spec_error_is_in_the_error_family():
    with pytest.raises(SpecError) as e:
        from_dict({'axes': {}})
    assert isinstance(e.value, ValueError) and e.value.field == 'scenario'


@pytest.mark.parametrize('option,value', [('--chunk-size', '0'), ('--workers', '-1')])
def test_bad_engine_options_exit_2_naming_the_option(option, value, tmp_path, capsys):
    path = write_spec(tmp_path, SPEC)
    assert main(['sweep', path, '--out', str(tmp_path / 'out'), option, value]) == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and f"field '{option}'" in err, err


def test_the_readme_documents_every_metric_and_spec_key():
    from corexy_sim.sweep.metrics import METRICS
    from corexy_sim.sweep.spec import KEYS
    from sweep_util import ROOT
    text = (ROOT / 'docs' / 'readme' / 'sweep.md').read_text(encoding='utf-8')
    missing = [m for m in METRICS if f'`{m}`' not in text]
    missing += [k for k in KEYS if f'| `{k}` |' not in text]
    assert not missing, missing
