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
Bad input never gets past ``corexy-sim``, through the real CLI (README: Exit status).

A table of hostile and careless command lines grouped by the rule they check
(:data:`RULES`; a case's id is ``rule/case``), each run as a
``python -m corexy_sim.cli`` subprocess: the exit
status, the one-line message naming the field, the output folder untouched or
complete, and no temporary folder left.  Termination signals are sent to a real
run mid-way.  A hypothesis property drives random parameter sets and inputs
through ``corexy-sim run --bag`` and checks that nothing non-finite is written.
"""

import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

from corexy_sim import cli
from corexy_sim.errors import OFFLINE_EXTRA
from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES
from corexy_sim.offline import runner
from corexy_sim.solvers import SOLVERS
from helpers import signal_self
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config' / 'corexy_sim.yaml'
HUGE = '1' + '0' * 400
INPUT = 'input:\n  constant: {v1: 3.0, v2: 0.0}\n'
OK = 'duration: 0.05\n' + INPUT
# Nine levels of nine aliases: 9**9 numbers if expanded (the repr of it never ends).
ALIAS_BOMB = ('description: [' + ', '.join(
    ['&l0 [1, 1, 1, 1, 1, 1, 1, 1, 1]']
    + [f'&l{k} [' + ', '.join([f'*l{k - 1}'] * 9) + ']' for k in range(1, 9)])
    + ']\nduration: *l8\n' + INPUT)


def scenario(duration='0.05', parameters='', extra='', input_=INPUT):
    """Return scenario text."""
    text = f'duration: {duration}\n'
    if parameters:
        text += f'parameters: {{{parameters}}}\n'
    return text + extra + input_


def corexy_sim(argv, cwd, timeout=120):
    """
    Run the CLI of this worktree as a subprocess; return (exit status, stderr).

    A last argument ``>FILE`` sends standard output to FILE (e.g. ``/dev/full``).
    """
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    stdout = subprocess.PIPE
    if argv and argv[-1].startswith('>'):
        stdout = open(argv[-1][1:], 'wb')
        argv = argv[:-1]
    try:
        res = subprocess.run([sys.executable, '-m', 'corexy_sim.cli', *argv], cwd=cwd,
                             env=env, stdout=stdout, stderr=subprocess.PIPE, timeout=timeout)
    finally:
        if stdout is not subprocess.PIPE:
            stdout.close()
    res.stdout = res.stdout or b''
    return res.returncode, res.stderr.decode('utf-8', 'replace'), res.stdout.decode()


def leftovers(folder):
    """Return every temporary folder of a staged output below ``folder``."""
    return [str(p) for p in pathlib.Path(folder).rglob('*') if '.tmp-' in p.name
            or '.old-' in p.name]


def tree(folder):
    """Return {relative path: bytes} of everything below ``folder``."""
    folder = pathlib.Path(folder)
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob('*'))
            if p.is_file()}


#: The rules the table checks: (rule id, the rule, [(case, files, argv, exit status,
#: text the message must contain, state of 'out' afterwards: 'absent', 'untouched'
#: (the files it had), 'complete' or 'one row' (a CSV of a single step))]).
RULES = [
    ('refused-before-overflow',
     'A parameter set or input that would overflow a step is refused before the run, '
     'naming the field.',
     [
      ('time-step-beyond-the-exact-solver-limit',
       {'s.yaml': scenario(parameters='time_step: 0.2', extra='solver: exact\n')},
       ['run', 's.yaml', '--out', 'out'], 2, "'parameters.time_step'", 'absent'),
      ('time-step-beyond-the-article-solver-limit',
       {'s.yaml': scenario(parameters='time_step: 0.08', extra='solver: article\n')},
       ['run', 's.yaml', '--out', 'out'], 2, "'parameters.time_step'", 'absent'),
      ('mass-of-1e308', {'s.yaml': scenario(parameters='collar_mass: 1.0e+308')},
       ['run', 's.yaml', '--out', 'out'], 2, "'parameters.collar_mass'", 'absent'),
      ('subnormal-pulley-radius', {'s.yaml': scenario(parameters='pulley_radius: 1.0e-320')},
       ['run', 's.yaml', '--out', 'out'], 2, "'parameters.pulley_radius'", 'absent'),
      ('torque-gain-overflows',
       {'s.yaml': scenario(parameters='torque_constant: 1.0e+200, motor_resistance: 1.0e-200')},
       ['run', 's.yaml', '--out', 'out'], 2, "'parameters.torque_constant'", 'absent'),
      ('unsaturated-1e308-volts',
       {'s.yaml': scenario(parameters='supply_voltage: .inf',
                           input_='input:\n  constant: {v1: 1.0e+308, v2: 0.0}\n')},
       ['run', 's.yaml', '--out', 'out', '--bag'], 2, "'input.constant'", 'absent'),
      ('dead-zone-of-a-subnormal-radius', {},
       ['dead-zone', '--set', 'pulley_radius=1e-320', '--format', 'json'], 2, "'pulley_radius'",
       'absent'),
      ('ramp-overflows-part-way',
       {'s.yaml': scenario(duration='4.0', input_='input:\n  ramp: {rate: [1.0e+308, 0.0]}\n')},
       ['run', 's.yaml', '--out', 'out', '--bag'], 2, "'input.ramp'", 'absent'),
     ]),
    ('number-beyond-a-float',
     'A number no float holds is refused with its field named, never a traceback.',
     [
      ('duration', {'s.yaml': scenario(duration=HUGE)},
       ['run', 's.yaml', '--out', 'out'], 2, "'duration'", 'absent'),
      ('parameter', {'s.yaml': scenario(parameters=f'gravity: {HUGE}')},
       ['run', 's.yaml', '--out', 'out'], 2, "'parameters.gravity'", 'absent'),
      ('initial-position', {'s.yaml': scenario(extra=f'initial: {{x: {HUGE}}}\n')},
       ['run', 's.yaml', '--out', 'out'], 2, "'initial.x'", 'absent'),
      ('params-file-value', {'p.yaml': f'belt_tension_2: {HUGE}\n'},
       ['dead-zone', '--params', 'p.yaml'], 2, "'belt_tension_2'", 'absent'),
      ('int-beyond-4300-digits', {'s.yaml': scenario(duration='1' + '0' * 5000)},
       ['run', 's.yaml', '--out', 'out'], 2, 'too large', 'absent'),
      ('hex-int-beyond-4300-digits', {'s.yaml': scenario(parameters='gravity: 0x' + 'f' * 4000)},
       ['run', 's.yaml', '--out', 'out'], 2, "'parameters.gravity'", 'absent'),
     ]),
    ('duration',
     'The duration gives a number of steps that fits in memory and on the disk.',
     [
      ('too-many-steps', {'s.yaml': scenario(duration='1.0e+300')},
       ['run', 's.yaml', '--out', 'out'], 2, "'duration'", 'absent'),
      ('outputs-too-big-for-the-disk', {'s.yaml': scenario(duration='1.0e+12')},
       ['run', 's.yaml', '--out', 'out'], 2, 'GB', 'absent'),
      ('below-the-rounding-allowance-is-one-step', {'s.yaml': scenario(duration='1.0e-13')},
       ['run', 's.yaml', '--out', 'out', '-q'], 0, '', 'one row'),
     ]),
    ('yaml-read-safely',
     'A YAML file is read safely: UTF-8, bounded in size and depth, string keys given '
     'once, no alias bomb.',
     [
      ('scenario-not-utf8', {'s.yaml': b'duration: 0.05\ndescription: "\xff\xfe"\n' +
                             INPUT.encode()},
       ['run', 's.yaml', '--out', 'out'], 2, "'file'", 'absent'),
      ('params-file-not-utf8', {'p.yaml': b'belt_tension_1: 1.0 # \xff\n'},
       ['dead-zone', '--params', 'p.yaml'], 2, '--params', 'absent'),
      ('non-string-parameter-key', {'s.yaml': scenario(parameters='7: 1.0')},
       ['run', 's.yaml', '--out', 'out'], 2, "'parameters.7'", 'absent'),
      ('non-string-top-key', {'s.yaml': OK + '3: 4\n'},
       ['run', 's.yaml', '--out', 'out'], 2, "field '3'", 'absent'),
      ('key-given-twice', {'s.yaml': 'duration: 0.05\nduration: 1.0e+6\n' + INPUT},
       ['run', 's.yaml', '--out', 'out'], 2, "key 'duration' twice", 'absent'),
      ('params-key-given-twice', {'p.yaml': 'belt_tension_1: 1.0\nbelt_tension_1: 5.0\n'},
       ['dead-zone', '--params', 'p.yaml'], 2, "'belt_tension_1' twice", 'absent'),
      ('alias-bomb', {'s.yaml': ALIAS_BOMB}, ['run', 's.yaml', '--out', 'out'], 2,
       "'duration'", 'absent'),
      ('nested-too-deeply', {'s.yaml': 'duration: ' + '[' * 100000 + ']' * 100000 + '\n'},
       ['run', 's.yaml', '--out', 'out'], 2, 'nested too deeply', 'absent'),
      ('endless-file', {}, ['run', '/dev/zero', '--out', 'out'], 2, 'larger than',
       'absent'),
     ]),
    ('csv-input',
     'A CSV input is UTF-8 rows t,v1,v2 of finite numbers, times increasing; a bad row '
     'is named by its line.',
     [
      ('not-utf8', {'s.yaml': scenario(input_='input:\n  csv: in.csv\n'),
                    'in.csv': b't,v1,v2\n0.0,1.0,\xe9\n'},
       ['run', 's.yaml', '--out', 'out'], 2, "'input.csv'", 'absent'),
      ('not-utf8-names-the-line',
       {'s.yaml': scenario(input_='input:\n  csv: in.csv\n'),
        'in.csv': b't,v1,v2\n0.0,1.0,0.0\n0.01,1.0,0.0\n0.02,1.0,\xe9\n'},
       ['run', 's.yaml', '--out', 'out'], 2, 'line 4', 'absent'),
      ('field-beyond-the-csv-limit', {'s.yaml': scenario(input_='input:\n  csv: in.csv\n'),
                                      'in.csv': 't,v1,v2\n0.0,' + '1' * 200000 + ',0\n'},
       ['run', 's.yaml', '--out', 'out'], 2, "'input.csv'", 'absent'),
      ('infinite-value-names-the-line', {'s.yaml': scenario(input_='input:\n  csv: in.csv\n'),
                                         'in.csv': 't,v1,v2\n0.0,1e400,0\n'},
       ['run', 's.yaml', '--out', 'out'], 2, 'line 2', 'absent'),
      ('times-not-increasing', {'s.yaml': scenario(input_='input:\n  csv: in.csv\n'),
                                'in.csv': '0.0,1,1\n0.02,1,1\n0.01,1,1\n'},
       ['run', 's.yaml', '--out', 'out'], 2, 'row 3 has t = 0.01 after t = 0.02', 'absent'),
      ('byte-order-mark-and-crlf-accepted', {'s.yaml': scenario(input_='input:\n  csv: in.csv\n'),
                                             'in.csv': b'\xef\xbb\xbft,v1,v2\r\n0.0,3.0,0.0\r\n'},
       ['run', 's.yaml', '--out', 'out', '-q'], 0, '', 'complete'),
     ]),
    ('output-folder',
     'An output folder is checked before the run, never half-written, never replaced '
     'by surprise.',
     [
      ('empty-name', {'s.yaml': OK}, ['run', 's.yaml', '--out', ''], 2, '--out',
       'absent'),
      ('under-a-file', {'s.yaml': OK, 'afile': 'x'},
       ['run', 's.yaml', '--out', 'afile/out'], 2, '--out', 'absent'),
      ('unwritable', {'s.yaml': OK}, ['run', 's.yaml', '--out', '/proc/1/corexy_out'], 2,
       '--out', 'absent'),
      ('dangling-link', {'s.yaml': OK, '@out': '/nonexistent/target'},
       ['run', 's.yaml', '--out', 'out'], 2, 'dangling', 'absent'),
      ('not-empty-without-force',
       {'s.yaml': OK, 'out/keep.txt': 'mine', 'out/bag/old.mcap': 'old'},
       ['run', 's.yaml', '--out', 'out'], 2, '--force', 'untouched'),
      ('figures-not-empty-without-force', {'out/keep.txt': 'mine'}, ['figures', '--out', 'out'], 2,
       '--force', 'untouched'),
      ('force-replaces-whole', {'s.yaml': OK, 'out/keep.txt': 'mine', 'out/bag/x': 'old'},
       ['run', 's.yaml', '--out', 'out', '--force', '-q'], 0, '', 'complete'),
      ('holds-the-scenario', {'out/s.yaml': OK, 'out/trajectory.csv': 't,v1,v2\n'},
       ['run', 'out/s.yaml', '--out', 'out', '--force'], 2, 'input of the run', 'untouched'),
      ('holds-the-input-csv', {'s.yaml': scenario(input_='input:\n  csv: out/in.csv\n'),
                               'out/in.csv': 't,v1,v2\n0.0,1.0,0.0\n'},
       ['run', 's.yaml', '--out', 'out', '--force'], 2, 'input of the run', 'untouched'),
      ('is-the-current-folder', {'s.yaml': OK}, ['run', 's.yaml', '--out', '.', '--force'], 2,
       'current folder', 'absent'),
      ('name-of-250-bytes-accepted', {'s.yaml': OK},
       ['run', 's.yaml', '--out', 'd' * 250, '-q'], 0, '', 'absent'),
      ('path-too-long', {'s.yaml': OK}, ['run', 's.yaml', '--out', 'a/' * 3000], 2,
       'too long', 'absent'),
      ('too-deep', {'s.yaml': OK}, ['run', 's.yaml', '--out', 'a/' * 1500], 2,
       '--out', 'absent'),
     ]),
    ('params-file',
     '--params takes a flat mapping or what rcl gives the --node from a ROS params '
     'file; anything else is named.',
     [
      ('shipped-config-accepted', {}, ['dead-zone', '--params', str(CONFIG)], 0,
       'skipped the node parameters solver', 'absent'),
      ('wildcard-entry-accepted', {'p.yaml': '/**:\n  ros__parameters:\n    belt_tension_1: 2.0\n'
                                   '    solver: article\n    use_sim_time: true\n'},
       ['dead-zone', '--params', 'p.yaml'], 0, 'skipped', 'absent'),
      ('full-name-entry-with-node',
       {'p.yaml': 'controller_manager:\n  ros__parameters:\n    update_rate: 100\n'
                  '/machine_1/corexy_sim:\n  ros__parameters:\n    belt_tension_1: 2.0\n'},
       ['dead-zone', '--params', 'p.yaml', '--node', '/machine_1/corexy_sim'], 0, '', 'absent'),
      ('no-entry-for-the-node',
       {'p.yaml': 'controller_manager:\n  ros__parameters:\n    update_rate: 100\n'
                  '/machine_1/corexy_sim:\n  ros__parameters:\n    belt_tension_1: 2.0\n'},
       ['dead-zone', '--params', 'p.yaml'], 2, 'reaches the node /corexy_sim', 'absent'),
      ('unknown-parameter',
       {'p.yaml': 'corexy_sim:\n  ros__parameters:\n    belt_tensoin_1: 2.0\n'},
       ['dead-zone', '--params', 'p.yaml'], 2, "'belt_tensoin_1'", 'absent'),
      ('flat-and-ros-shapes-mixed',
       {'p.yaml': 'belt_tension_1: 5.0\ncorexy_sim:\n  ros__parameters:\n    gravity: 9.8\n'},
       ['dead-zone', '--params', 'p.yaml'], 2, 'belt_tension_1', 'absent'),
      ('empty-file-name', {}, ['dead-zone', '--params', ''], 2, "--params ''",
       'absent'),
     ]),
    ('command-line',
     'A bad command-line value is refused with the option named; a full standard '
     'output is an error, not a traceback.',
     [
      ('dpi-of-0', {}, ['figures', '--out', 'out', '--dpi', '0'], 2, '--dpi', 'absent'),
      ('set-not-a-number', {}, ['dead-zone', '--set', 'belt_tension_1=abc'], 2, "'belt_tension_1'",
       'absent'),
      ('standard-output-full', {}, ['dead-zone', '>/dev/full'], 2, 'standard output',
       'absent'),
     ]),
]
CASES = [(f'{rule}/{case[0]}',) + case[1:] for rule, _, cases in RULES for case in cases]


def _write_files(folder, files):
    for name, content in files.items():
        if name.startswith('@'):
            os.symlink(content, folder / name[1:])
            continue
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding='utf-8')


@pytest.mark.parametrize('case, files, argv, status, text, out_state', CASES,
                         ids=[c[0] for c in CASES])
def test_each_rule_of_the_cli_table(tmp_path, case, files, argv, status, text, out_state):
    _write_files(tmp_path, files)
    out = tmp_path / 'out'
    before = tree(out) if out.is_dir() else None
    code, err, stdout = corexy_sim(argv, tmp_path)
    assert code == status, err
    assert 'Traceback' not in err, err
    assert text in err, err
    errors = [line for line in err.splitlines() if ': error: ' in line]
    if status == 2:
        # One line names the field, the value and the rule; nothing else is said.
        assert len(errors) == 1 and err.strip() == errors[0], err
    else:
        assert not errors, err
    if out_state == 'absent':
        assert not os.path.lexists(out) or os.path.islink(out)
        if status == 0 and '--out' in argv:
            # The run went to a folder of another name: it is complete.
            done = tmp_path / argv[argv.index('--out') + 1]
            assert sorted(os.listdir(done)) == ['scenario.yaml', 'trajectory.csv']
    elif out_state == 'untouched':
        assert tree(out) == before
    elif out_state == 'one row':
        data = np.atleast_1d(np.genfromtxt(out / 'trajectory.csv', delimiter=',', names=True))
        assert len(data) == 1
    else:
        assert sorted(os.listdir(out)) == ['scenario.yaml', 'trajectory.csv']
        data = np.genfromtxt(out / 'trajectory.csv', delimiter=',', names=True)
        assert len(data) == 50 and np.all(np.isfinite(data.view((float, len(data.dtype)))))
    assert not leftovers(tmp_path)


def test_dead_zone_json_is_strict_and_says_what_extremes_mean(tmp_path):
    # No friction at all: every bound is 0, which the notes say in words.
    code, err, out = corexy_sim(['dead-zone', '--format', 'json', '--set', 'belt_tension_1=0',
                                 '--set', 'belt_tension_2=0', '--set', 'gravity=0',
                                 '--set', 'supply_voltage=inf'], tmp_path)
    assert code == 0, err
    data = json.loads(out, parse_constant=lambda name: pytest.fail(f'non-JSON {name}'))
    assert data['voltage_bounds'] == {'sum': 0.0, 'diff': 0.0}
    assert any('no static friction' in n for n in data['notes'])
    assert any('supply_voltage is infinite' in n for n in data['notes'])
    # A supply below the single-motor bound can never move the collar alone.
    code, err, out = corexy_sim(['dead-zone', '--set', 'supply_voltage=1.0'], tmp_path)
    assert code == 0 and 'motor 1 alone cannot leave the dead zone' in out


def test_shipped_params_file_gives_the_table_1_dead_zone(tmp_path):
    code, err, out = corexy_sim(['dead-zone', '--params', str(CONFIG), '--format', 'json'],
                                tmp_path)
    assert code == 0, err
    code2, _, default = corexy_sim(['dead-zone', '--format', 'json'], tmp_path)
    assert json.loads(out) == json.loads(default)


def test_missing_extra_exits_1_with_the_hint_once(tmp_path):
    # A folder named yaml on the path hides PyYAML: the import fails as if it were missing.
    (tmp_path / 'yaml').mkdir()
    (tmp_path / 'yaml' / '__init__.py').write_text('raise ImportError("hidden")\n')
    (tmp_path / 's.yaml').write_text(OK)
    env = dict(os.environ, PYTHONPATH=f'{tmp_path}{os.pathsep}{ROOT}')
    res = subprocess.run([sys.executable, '-m', 'corexy_sim.cli', 'run', 's.yaml',
                          '--out', 'out'], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 1, res.stderr
    assert res.stderr.count(OFFLINE_EXTRA) == 1, res.stderr
    assert 'Traceback' not in res.stderr and not (tmp_path / 'out').exists()


def test_short_repr_looks_at_a_bounded_part_of_any_value():
    # An alias bomb shares one list 9**9 times; a message shows a few items of it, so
    # only a few of the leaves are ever looked at (a full repr would look at them all).
    from corexy_sim.errors import short_repr
    seen = []

    class Leaf:

        def __repr__(self):
            seen.append(1)
            return 'leaf'

    bomb = [Leaf()] * 9
    for _ in range(8):
        bomb = [bomb] * 9
    text = short_repr(bomb)
    assert len(text) < 100 and len(seen) < 1000, (text, len(seen))
    # Integers Python will not print in decimal (over 4300 digits) are described, not raised.
    assert 'digits' in short_repr(int('f' * 4000, 16))
    assert 'digits' in short_repr([-10 ** 5000])


def test_closed_pipe_exits_141_quietly(tmp_path):
    # 'corexy-sim dead-zone --format json | head -1': the reader is gone before the write.
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, '-m', 'corexy_sim.cli', 'dead-zone',
                             '--format', 'json'], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert err == '', err


def test_help_names_every_solver():
    # 'corexy-sim run --help' lists the solvers a scenario may name, the default first.
    from corexy_sim.solvers import DEFAULT_SOLVER, SOLVERS
    text = cli.build_parser()._subparsers._group_actions[0].choices['run'].format_help()
    text = ' '.join(text.split())
    assert f'{DEFAULT_SOLVER} (default)' in text
    assert all(name in text for name in SOLVERS)


def test_readme_exit_status_table_lists_every_code():
    # The codes the README documents are the codes main() returns (each exercised above).
    text = (ROOT / 'README.md').read_text(encoding='utf-8')
    section = text.split('**Exit status**', 1)[1].split('\n\n', 2)[1]
    codes = set()
    for line in section.splitlines():
        cell = line.split('|')[1].strip() if line.startswith('|') else ''
        codes.update(int(c) for c in cell.replace(',', ' ').split() if c.isdigit())
    assert codes == set(cli.EXIT_STATUS)


LONG = 'duration: 300.0\ninput:\n  circle: {amplitude: 2.0, frequency: 0.5}\n'


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGINT, signal.SIGHUP],
                         ids=['SIGTERM', 'SIGINT', 'SIGHUP'])
@pytest.mark.parametrize('existing', [False, True], ids=['new', 'force'])
def test_signal_mid_run_cleans_up(tmp_path, signum, existing):
    (tmp_path / 's.yaml').write_text(LONG)
    out = tmp_path / 'out'
    argv = ['run', 's.yaml', '--out', 'out', '--bag']
    if existing:
        out.mkdir()
        (out / 'keep.txt').write_text('mine')
        argv.append('--force')
    # The background threads on whatever the load (they are on by default where a core
    # is free): a signal must end the run cleanly with them too.
    env = dict(os.environ, PYTHONPATH=str(ROOT), COREXY_SIM_OFFLINE_THREADS='1')
    proc = subprocess.Popen([sys.executable, '-m', 'corexy_sim.cli', *argv],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        # Mid-run: the temporary folder exists and the bag is being written.
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            tmp = [p for p in tmp_path.iterdir() if '.tmp-' in p.name]
            if tmp and (tmp[0] / 'bag').exists() and any((tmp[0] / 'bag').iterdir()):
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        else:
            pytest.fail('the run never started writing')
        time.sleep(0.3)
        proc.send_signal(signum)
        stdout, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signum, err
    assert 'Traceback' not in err, err
    assert f'terminated by {signal.Signals(signum).name}' in err
    assert not leftovers(tmp_path), leftovers(tmp_path)
    if existing:
        assert sorted(os.listdir(out)) == ['keep.txt']
    else:
        assert not out.exists()


# -- property: random parameters and inputs through corexy-sim run --bag ---------------

EXTREMES = (0.0, 1e-320, 1e-300, 1e-61, 1e-30, 1e30, 1e61, 1e200, 1e300, 1.7976931348623157e308)


def _extreme():
    return st.one_of(st.sampled_from(EXTREMES + tuple(-x for x in EXTREMES)),
                     st.floats(allow_nan=False, allow_infinity=False), st.floats(1e-3, 1e3))


def _finite_fields(msg, path='msg'):
    # Every number in a deserialized message (dataclasses, lists, numpy arrays).
    if isinstance(msg, float):
        assert math.isfinite(msg), path
    elif isinstance(msg, np.ndarray):
        if msg.dtype.kind == 'f':
            assert np.all(np.isfinite(msg)), path
    elif isinstance(msg, (list, tuple)):
        for k, item in enumerate(msg):
            _finite_fields(item, f'{path}[{k}]')
    elif hasattr(msg, '__dataclass_fields__'):
        for name in msg.__dataclass_fields__:
            _finite_fields(getattr(msg, name), f'{path}.{name}')


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(changes=st.dictionaries(st.sampled_from(PARAMETER_NAMES), _extreme(), min_size=1,
                               max_size=3),
       shape=st.sampled_from(('constant', 'ramp')), v=st.tuples(_extreme(), _extreme()),
       solver=st.sampled_from(tuple(SOLVERS)))
def test_cli_run_property(tmp_path_factory, changes, shape, v, solver):
    import yaml
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    folder = tmp_path_factory.mktemp('prop')
    spec = ({'constant': {'v1': v[0], 'v2': v[1]}} if shape == 'constant'
            else {'ramp': {'rate': list(v)}})
    (folder / 's.yaml').write_text(yaml.safe_dump(
        {'duration': 0.02, 'solver': solver, 'parameters': changes, 'input': spec}))
    out = folder / 'out'
    code = cli.main(['run', str(folder / 's.yaml'), '--out', str(out), '--bag', '-q'])
    assert code in (0, 2)
    assert not leftovers(folder)
    if code == 2:
        assert not out.exists()
        return
    data = np.atleast_1d(np.genfromtxt(out / 'trajectory.csv', delimiter=',', names=True))
    # 0.02 s of steps: 20 at the default T = 1 ms, fewer where the example changes T.
    time_step = float(changes.get('time_step', CoreXYParams().time_step))
    assert len(data) == runner.step_count(0.02, time_step)
    assert np.all(np.isfinite(data.view((float, len(data.dtype)))))
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(out / 'bag') as reader:
        for conn, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            _finite_fields(msg, conn.topic)


def test_cli_run_property_names_the_culprit(tmp_path, capsys):
    # The property above accepts exit 2; here the message of some of its failures.
    for params, field in (({'time_step': 0.5}, 'parameters.time_step'),
                          ({'gantry_mass': 1e300}, 'parameters.gantry_mass'),
                          ({'x_min': -1e308, 'x_max': 1e308}, 'parameters.x_max')):
        import yaml
        # (solver 'exact': the 'zoh' default has no time step limit)
        (tmp_path / 's.yaml').write_text(yaml.safe_dump(
            {'duration': 0.02, 'parameters': params, 'solver': 'exact',
             'input': {'constant': {'v1': 1.0, 'v2': 0.0}}}))
        assert cli.main(['run', str(tmp_path / 's.yaml'), '--out', str(tmp_path / 'o')]) == 2
        assert repr(field) in capsys.readouterr().err


def test_run_to_folder_stops_cleanly_on_a_bad_input_part_way(tmp_path):
    # A Python signal (no analytic peak) that overflows the unsaturated torque at t = 10 ms:
    # the run stops there with RunError naming the input and the time; nothing is written.
    from corexy_sim.offline import run_to_folder, runner, scenario
    scen = scenario.from_dict({'duration': 0.05, 'parameters': {'supply_voltage': math.inf},
                               'input': {'constant': {'v1': 1.0, 'v2': 0.0}}})
    scen.signal = lambda t: (1e308 if t >= 0.01 else 1.0, 1e308 if t >= 0.01 else 0.0)
    out = tmp_path / 'out'
    with pytest.raises(runner.RunError) as err:
        run_to_folder.run_to_folder(scen, str(out), bag=True)
    assert err.value.field == 'input' and 't = 0.01' in str(err.value)
    assert not out.exists() and not leftovers(tmp_path)
    # The in-memory API gives the same error.
    with pytest.raises(runner.RunError):
        runner.run(scen.device(), scen.signal, scen.duration)


class _SignalsInFinalizer:
    """An object whose finalizer sends this process ``signum`` and keeps running Python."""

    def __init__(self, signum):
        self.signum = signum

    def __del__(self):
        # The handler's exception is printed and dropped here (as when llvmlite's
        # ObjectRef.__del__ runs).
        signal_self(self.signum)


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGHUP], ids=['SIGTERM', 'SIGHUP'])
def test_a_signal_swallowed_by_a_finalizer_still_ends_the_run(tmp_path, signum, monkeypatch):
    # CI saw it: SIGHUP's Terminated raised inside a garbage-collected llvmlite object's
    # __del__, dropped there, and the run went on to commit its outputs with status 0.
    from corexy_sim.offline.output import StagedFolder, terminate_on_signals, Terminated
    out = tmp_path / 'out'
    dropped = []   # what Python printed as 'Exception ignored in ...'
    monkeypatch.setattr(sys, 'unraisablehook', lambda u: dropped.append(u.exc_value))
    with pytest.raises(Terminated) as caught:
        with terminate_on_signals():
            with StagedFolder(str(out)) as tmp:
                (tmp_path / 'marker').write_text(tmp)
                pathlib.Path(tmp, 'trajectory.csv').write_text('t\n0\n')
                _SignalsInFinalizer(signum)   # dropped at once: __del__ runs here
                assert [type(e) for e in dropped] == [Terminated]   # swallowed there
    assert caught.value.signum == signum
    assert not out.exists(), 'outputs committed after a terminating signal'
    assert not pathlib.Path((tmp_path / 'marker').read_text()).exists()
    assert signal.getsignal(signum) not in (signal.SIG_IGN,), 'handlers not restored'


def test_a_signal_during_the_commit_names_the_complete_output(tmp_path, capsys, monkeypatch):
    # The commit holds the signals off; one sent meanwhile is raised just after it,
    # when the folder is in place: the message must not say 'nothing was written'.
    from corexy_sim.offline.output import StagedFolder
    (tmp_path / 's.yaml').write_text(OK)
    out = tmp_path / 'out'
    swap = StagedFolder._swap

    def interrupted(self):
        signal_self(signal.SIGTERM)   # a signal not held off would be raised here
        swap(self)

    monkeypatch.setattr(StagedFolder, '_swap', interrupted)
    status = cli.main(['run', str(tmp_path / 's.yaml'), '--out', str(out), '-q'])
    err = capsys.readouterr().err
    assert status == 143, err
    assert f'terminated by SIGTERM; {out} is complete' in err, err
    assert (out / 'trajectory.csv').read_text().count('\n') == 51   # header + 50 steps
    assert not leftovers(tmp_path)
    assert signal.getsignal(signal.SIGTERM) not in (signal.SIG_IGN,)
