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
One error family: every rejection corexy_sim raises is a CoreXYError with its fields.

The classes are found by importing every module of the package (not listed by
hand), so a new error class that forgets the family fails here.
"""

import importlib
import inspect
import pathlib
import pkgutil

import corexy_sim
from corexy_sim import cli
from corexy_sim.errors import (CoreXYError, InputError, MissingExtra, ParameterError,
                               ParamsFileError, SettingError)
import pytest

ROOT = pathlib.Path(corexy_sim.__file__).resolve().parent
#: Not rejections: an absent optional library (exit 1) and a signal (only cleanup sees it).
OUTSIDE_THE_FAMILY = ('corexy_sim.errors.MissingExtra', 'corexy_sim.offline.output.Terminated')
#: Modules that need rclpy or an optional library to import at all.
NEEDS_ROS = ('corexy_sim.ros.node', 'corexy_sim.ros.p_controller')


def _exception_classes():
    found = {}
    for info in pkgutil.walk_packages([str(ROOT)], 'corexy_sim.'):
        if info.name in NEEDS_ROS:
            continue
        try:
            module = importlib.import_module(info.name)
        except ImportError:  # an optional library (identify/sweep extras) is missing
            continue
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if issubclass(obj, BaseException) and obj.__module__.startswith('corexy_sim'):
                found[f'{obj.__module__}.{obj.__qualname__}'] = obj
    return found


def test_every_exception_class_of_the_package_is_a_corexy_error():
    classes = _exception_classes()
    for expected in ('corexy_sim.offline.output.OutputError', 'corexy_sim.cli.CliError',
                     'corexy_sim.offline.runner.RunError',
                     'corexy_sim.offline.scenario.ScenarioError',
                     'corexy_sim.offline.signals.SignalError'):
        assert expected in classes
    outside = sorted(name for name, cls in classes.items() if not issubclass(cls, CoreXYError))
    assert outside == sorted(OUTSIDE_THE_FAMILY)
    assert issubclass(MissingExtra, ImportError)


@pytest.mark.parametrize('cls, text', [
    (ParameterError, "parameter 'gravity' = -1.0 is invalid: must be > 0"),
    (InputError, 'gravity = -1.0 is invalid: must be > 0'),
    (SettingError, 'gravity = -1.0 is invalid: must be > 0'),
    (ParamsFileError, 'gravity = -1.0 is invalid: must be > 0'),
])
def test_a_named_rejection_keeps_name_value_and_rule_as_fields(cls, text):
    error = cls('gravity', -1.0, 'must be > 0')
    assert (error.name, error.value, error.rule, str(error)) == ('gravity', -1.0, 'must be > 0',
                                                                 text)


def test_the_offline_rejections_carry_their_fields():
    from corexy_sim.offline.output import OutputError
    from corexy_sim.offline.runner import RunError
    from corexy_sim.offline.scenario import ScenarioError
    out = OutputError('--out', '/x', 'is a file')
    assert (out.name, out.value, out.rule, str(out)) == ('--out', '/x', 'is a file',
                                                         "--out '/x': is a file")
    run = RunError('input', 'not finite at t = 0.5 s')
    assert (run.name, run.rule) == ('input', 'not finite at t = 0.5 s')
    scen = ScenarioError('input.circle.amplitude', 'must be >= 0', 's.yaml')
    assert (scen.name, scen.rule) == ('input.circle.amplitude', 'must be >= 0')
    assert str(scen) == "s.yaml: field 'input.circle.amplitude': must be >= 0"
    assert cli.CliError('x').rule is None


def test_the_cli_maps_the_whole_family_to_exit_2_in_one_place(monkeypatch, capsys):
    # Whatever member a command raises, main() prints one line and returns 2.
    from corexy_sim.offline.signals import SignalError
    for error in (SignalError('times must increase'), SettingError('a', 1, 'b'),
                  cli.CliError('bad'), CoreXYError('plain')):
        def command(args, error=error):
            raise error
        parser = cli.build_parser()
        monkeypatch.setattr(cli, 'build_parser', lambda parser=parser: parser)
        args = parser.parse_args(['dead-zone'])
        monkeypatch.setattr(parser, 'parse_args', lambda argv=None, args=args: args)
        monkeypatch.setattr(args, 'func', command)
        assert cli.main([]) == cli.EXIT_USAGE
        err = capsys.readouterr().err
        assert err.count('\n') == 1 and str(error) in err
