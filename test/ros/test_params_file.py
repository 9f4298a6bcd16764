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

r"""
corexy_sim.ros.params_file: which entries of a parameters file reach which node.

One table: each file with, per node (namespace, name), what rcl gives it.  The
expected values are worked out by hand from rcl's rule (rcl_yaml_param_parser
joins nested keys with '/', rclpy adds a leading '/' and matches the node's full
name against the key with '/*' -> '(/\w+)', entries in the order their key first
appears, a later entry winning).  Where ROS is installed, the same table is run
through rclpy itself (a node started with --params-file), so the hand-worked
answers are checked against the real parser too.
"""

import math
import os
import pathlib

from corexy_sim.errors import CoreXYError, ParamsFileError
from corexy_sim.ros import params_file
import pytest

yaml = pytest.importorskip('yaml', reason='pyyaml (the offline extra; always there under ROS)')

ROOT = pathlib.Path(__file__).resolve().parents[2]
ERROR = 'rcl refuses the file'


def _section(key, **values):
    body = ''.join(f'    {k}: {v}\n' for k, v in values.items())
    return f'{key}:\n  ros__parameters:\n{body}'


#: (label, file text, [(namespace, node name, parameters the node gets or ERROR)])
TABLE = [
    ('a full name reaches that node only', _section('/machine_1/corexy_sim', belt_tension_1=2.0),
     [('', 'corexy_sim', {}), ('machine_1', 'corexy_sim', {'belt_tension_1': 2.0}),
      ('/machine_1', 'corexy_sim', {'belt_tension_1': 2.0}),
      ('machine_1', 'other', {}), ('a/machine_1', 'corexy_sim', {})]),
    ('nested keys are a namespace and a name',
     'xy:\n  corexy_sim:\n    ros__parameters:\n      belt_tension_1: 2.0\n',
     [('xy', 'corexy_sim', {'belt_tension_1': 2.0}), ('', 'corexy_sim', {}),
      ('xy/z', 'corexy_sim', {}), ('z/xy', 'corexy_sim', {})]),
    ('a lone other node reaches only that node', _section('other_node', update_rate=100),
     [('', 'corexy_sim', {}), ('', 'other_node', {'update_rate': 100}),
      ('xy', 'other_node', {})]),
    ('a key without a leading slash counts from the root', _section('corexy_sim', x_max=0.2),
     [('', 'corexy_sim', {'x_max': 0.2}), ('xy', 'corexy_sim', {})]),
    ('/** reaches every node', _section('/**', x_max=0.2),
     [('', 'corexy_sim', {'x_max': 0.2}), ('a/b', 'machine_1', {'x_max': 0.2})]),
    ('/**/NAME: that name in any namespace, the root included',
     _section('/**/corexy_sim', x_max=0.2),
     [('', 'corexy_sim', {'x_max': 0.2}), ('a/b', 'corexy_sim', {'x_max': 0.2}),
      ('xy', 'other', {})]),
    ('/*/NAME: exactly one namespace level', _section('/*/corexy_sim', x_max=0.2),
     [('xy', 'corexy_sim', {'x_max': 0.2}), ('', 'corexy_sim', {}),
      ('a/b', 'corexy_sim', {})]),
    ('/NS/*: any node directly in NS', _section('/xy/*', x_max=0.2),
     [('xy', 'corexy_sim', {'x_max': 0.2}), ('xy', 'other', {'x_max': 0.2}),
      ('xy/z', 'corexy_sim', {}), ('', 'corexy_sim', {})]),
    ('/NS/**: NS and below, not the root', _section('/xy/**', x_max=0.2),
     [('xy', 'corexy_sim', {'x_max': 0.2}), ('xy/z', 'corexy_sim', {'x_max': 0.2}),
      ('', 'corexy_sim', {}), ('xyz', 'corexy_sim', {})]),
    ('/NS/**/NAME: NAME anywhere below NS', _section('/xy/**/corexy_sim', x_max=0.2),
     [('xy', 'corexy_sim', {'x_max': 0.2}), ('xy/b/c', 'corexy_sim', {'x_max': 0.2}),
      ('b', 'corexy_sim', {})]),
    ("'*' alone: any node in the root namespace", _section("'*'", x_max=0.2),
     [('', 'corexy_sim', {'x_max': 0.2}), ('', 'other', {'x_max': 0.2}),
      ('xy', 'corexy_sim', {})]),
    ('/**/*: every node', _section('/**/*', x_max=0.2),
     [('', 'corexy_sim', {'x_max': 0.2}), ('a/b', 'corexy_sim', {'x_max': 0.2})]),
    ('the node entry after /** wins',
     _section('/**', x_max=0.1, y_max=0.1) + _section('corexy_sim', x_max=0.3),
     [('', 'corexy_sim', {'x_max': 0.3, 'y_max': 0.1}),
      ('xy', 'corexy_sim', {'x_max': 0.1, 'y_max': 0.1})]),
    ('a later /** wins over the node entry before it',
     _section('corexy_sim', x_max=0.3) + _section('/**', x_max=0.1),
     [('', 'corexy_sim', {'x_max': 0.1})]),
    ('two spellings of one full name are two entries, in file order',
     _section('/corexy_sim', x_max=0.2) + _section('corexy_sim', x_max=0.3),
     [('', 'corexy_sim', {'x_max': 0.3})]),
    ('a key given again keeps the place it first had',
     'xy:\n  corexy_sim:\n    ros__parameters:\n      x_max: 0.1\n      y_max: 0.1\n'
     + _section('/**', x_max=0.5) + _section('xy/corexy_sim', y_max=0.2),
     [('xy', 'corexy_sim', {'x_max': 0.5, 'y_max': 0.2})]),
    ('nested parameter names are dotted; arrays stay lists',
     '/**:\n  ros__parameters:\n    qos_overrides:\n      /clock:\n        publisher:\n'
     '          depth: 5\n    gains: [1.0, 2.0]\n',
     [('', 'corexy_sim', {'qos_overrides./clock.publisher.depth': 5, 'gains': [1.0, 2.0]})]),
    ('other keys beside the node entries are namespaces, not parameters',
     _section('other_node', a=1) + 'xy:\n' + '\n'.join(
         '  ' + line for line in _section('corexy_sim', a=2).splitlines()) + '\n',
     [('xy', 'corexy_sim', {'a': 2}), ('', 'other_node', {'a': 1})]),
    ('an empty file gives nothing', '', [('', 'corexy_sim', {})]),
    ('an empty ros__parameters mapping gives nothing', '/**:\n  ros__parameters: {}\n',
     [('', 'corexy_sim', {})]),
    # What rcl refuses: the node would not start, so the reader says so.
    ('a wildcard inside a name', _section('/x*/corexy_sim', a=1), [('xy', 'corexy_sim', ERROR)]),
    ('a wildcard ending a node name', _section('/corexy_*', a=1), [('', 'corexy_sim', ERROR)]),
    ('a repeated slash', _section('//corexy_sim', a=1), [('', 'corexy_sim', ERROR)]),
    ('a trailing slash', _section('/xy/', a=1), [('xy', 'corexy_sim', ERROR)]),
    ('a name starting with a digit', _section('/xy/1corexy', a=1), [('xy', 'corexy_sim', ERROR)]),
    ('a value where a node name belongs', 'x: 1\n' + _section('/**', a=1),
     [('', 'corexy_sim', ERROR)]),
    ('a node entry without ros__parameters', '/**:\n', [('', 'corexy_sim', ERROR)]),
    ('ros__parameters without a value', '/**:\n  ros__parameters:\n',
     [('', 'corexy_sim', ERROR)]),
    ('a parameter without a value', '/**:\n  ros__parameters:\n    a:\n',
     [('', 'corexy_sim', ERROR)]),
    ('a value beside ros__parameters', '/**:\n  ros__parameters:\n    a: 1\n  other: 2\n',
     [('', 'corexy_sim', ERROR)]),
    ('ros__parameters with no node name above it', 'ros__parameters:\n  a: 1\n',
     [('', 'corexy_sim', ERROR)]),
    ('an alias', '/**:\n  ros__parameters:\n    a: &x 1\n    b: *x\n',
     [('', 'corexy_sim', ERROR)]),
]
CASES = [(label, text, ns, name, expected) for label, text, nodes in TABLE
         for ns, name, expected in nodes]
IDS = [f'{label} [{ns or "/"} {name}]' for label, _, ns, name, _ in CASES]


def _load(text, tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text(text)
    return params_file.load_document(path)


@pytest.mark.parametrize('label, text, namespace, name, expected', CASES, ids=IDS)
def test_each_node_gets_what_rcl_gives_it(label, text, namespace, name, expected, tmp_path):
    if expected == ERROR:
        with pytest.raises(ParamsFileError):
            params_file.parameters_for_node(_load(text, tmp_path), name, namespace)
    else:
        path = tmp_path / 'p.yaml'
        path.write_text(text)
        assert params_file.read_params_file(path, name, namespace) == expected


def test_a_rejection_names_the_key_and_the_rule_and_is_a_corexy_error(tmp_path):
    with pytest.raises(CoreXYError) as info:
        params_file.parameters_for_node(_load(_section('/x*/corexy_sim', a=1), tmp_path),
                                        'corexy_sim', 'xy')
    assert isinstance(info.value, ParamsFileError)
    assert info.value.name == "node key '/x*/corexy_sim'"
    assert 'ROS name' in info.value.rule


def test_later_files_win_and_an_earlier_key_keeps_its_place():
    first = {'corexy_sim': {'ros__parameters': {'x_max': 0.1}},
             '/**': {'ros__parameters': {'x_max': 0.2, 'y_max': 0.2}}}
    second = {'corexy_sim': {'ros__parameters': {'x_max': 0.3, 'y_max': 0.3}}}
    # 'corexy_sim' first appeared before '/**', so /** still wins x_max and y_max:
    # rcl merges the second file into the first one's entries.
    assert params_file.parameters_for_node([first, second], 'corexy_sim') == {
        'x_max': 0.2, 'y_max': 0.2}
    assert params_file.parameters_for_node([second, first], 'corexy_sim') == {
        'x_max': 0.2, 'y_max': 0.2}
    assert params_file.parameters_for_node([{'/**': first['/**']}, second], 'corexy_sim') == {
        'x_max': 0.3, 'y_max': 0.3}


def test_keys_for_node_lists_the_entries_that_apply_in_order():
    document = yaml.safe_load(_section('/**', a=1) + _section('other', a=2)
                              + _section('/xy/corexy_sim', a=3))
    assert params_file.keys_for_node(document, 'corexy_sim', 'xy') == ['/**', '/xy/corexy_sim']
    assert params_file.keys_for_node(document, 'other') == ['/**', 'other']


@pytest.mark.parametrize('name, namespace', [('', ''), ('1x', ''), ('a-b', ''),
                                             ('corexy_sim', 'a//b-c')])
def test_an_invalid_node_name_or_namespace_is_rejected(name, namespace):
    with pytest.raises(ParamsFileError):
        params_file.full_name(name, namespace)


WRITTEN = {'belt_tension_1': 2.0, 'tiny': 1e-05, 'third': 1 / 3, 'x_max': math.inf,
           'x_min': -math.inf, 'count': 3, 'lockstep': False, 'solver': 'zoh',
           'word': 'yes', 'number_text': '1.5', 'quote': "it's \"x\"\n", 'gains': [1.0, 2.5],
           'names': ['a', 'b'], 'qos_overrides./clock.publisher.depth': 5}


def test_the_writer_round_trips_every_bit_through_the_reader(tmp_path):
    path = tmp_path / 'fit.yaml'
    params_file.write_params_file(path, WRITTEN, header='identified from run 7\nby test')
    text = path.read_text()
    assert text.startswith('# identified from run 7\n# by test\n/**:\n  ros__parameters:\n')
    got = params_file.read_params_file(path, 'any_name', 'any/ns')
    assert got == WRITTEN
    assert [type(v) for v in got.values()] == [type(v) for v in WRITTEN.values()]
    assert oct(path.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_the_writer_replaces_a_file_whole_or_leaves_it(tmp_path):
    path = tmp_path / 'fit.yaml'
    path.write_text('old\n')
    with pytest.raises(ParamsFileError):
        params_file.write_params_file(path, {'good': 1.0, 'bad': None})
    with pytest.raises(ParamsFileError):
        params_file.write_params_file(path, {'mixed': [1, 2.0]})
    assert path.read_text() == 'old\n'
    assert os.listdir(tmp_path) == ['fit.yaml']  # no temporary file left behind
    params_file.write_params_file(path, {}, key='/xy/corexy_sim')
    assert params_file.read_params_file(path, 'corexy_sim', 'xy') == {}
    assert yaml.safe_load(path.read_text()) == {'/xy/corexy_sim': {'ros__parameters': {}}}


def test_the_shipped_config_reaches_the_node_under_any_name():
    document = params_file.load_document(ROOT / 'config' / 'corexy_sim.yaml')
    values = yaml.safe_load((ROOT / 'config' / 'corexy_sim.yaml').read_text())['/**']
    for ns, name in (('', 'corexy_sim'), ('xy', 'corexy_sim'), ('/a/b', 'machine_1')):
        assert params_file.parameters_for_node(document, name, ns) == \
            values['ros__parameters']


# -- the same table through rclpy itself (ROS only) ------------------------------------

def _rclpy_parameters(rclpy, paths, name, namespace):
    from rclpy.context import Context
    context = Context()
    args = ['--ros-args'] + [a for p in paths for a in ('--params-file', str(p))]
    try:
        rclpy.init(context=context, args=args)
    except Exception:  # noqa: B902 (rclpy raises its RCLError: the file was refused)
        return ERROR
    try:
        node = rclpy.create_node(name, namespace=namespace, context=context,
                                 automatically_declare_parameters_from_overrides=True)
        try:
            got = {k: p.value for k, p in node.get_parameters_by_prefix('').items()}
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    for builtin in ('use_sim_time', 'start_type_description_service'):
        got.pop(builtin, None)
    return {k: list(v) if isinstance(v, (list, tuple)) or hasattr(v, 'tolist') else v
            for k, v in got.items()}


def test_rclpy_gives_each_node_what_the_table_says(tmp_path):
    rclpy = pytest.importorskip('rclpy', reason='ROS 2 (rclpy) is not installed or sourced')
    wrong = []
    for label, text, namespace, name, expected in CASES:
        path = tmp_path / 'p.yaml'
        path.write_text(text)
        got = _rclpy_parameters(rclpy, [path], name, namespace)
        if got != expected:
            wrong.append(f'{label} [{namespace or "/"} {name}]: rclpy {got}, table {expected}')
    first = tmp_path / 'first.yaml'
    first.write_text(_section('corexy_sim', x_max=0.1) + _section('/**', x_max=0.2, y_max=0.2))
    second = tmp_path / 'second.yaml'
    second.write_text(_section('corexy_sim', x_max=0.3, y_max=0.3))
    got = _rclpy_parameters(rclpy, [first, second], 'corexy_sim', '')
    if got != {'x_max': 0.2, 'y_max': 0.2}:
        wrong.append(f'two files: rclpy {got}')
    written = tmp_path / 'written.yaml'
    params_file.write_params_file(written, WRITTEN)
    got = _rclpy_parameters(rclpy, [written], 'corexy_sim', 'xy')
    if got != WRITTEN:
        wrong.append(f'the written file: rclpy {got}')
    assert not wrong, '\n'.join(wrong)
