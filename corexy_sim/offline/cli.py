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
``corexy-sim``: offline runs, rosbag2 output, the dead zone and the article's figures.

Commands::

    corexy-sim run SCENARIO.yaml --out DIR [--bag] [--plot]
    corexy-sim dead-zone [--params FILE] [--set NAME=VALUE ...] [--format json|text]
    corexy-sim figures --out DIR

Exit status: 0 on success, 2 for a bad command line, scenario, parameter or
file, 1 if a needed optional library (the ``offline`` extra) is missing.
Outputs are written into a temporary folder next to DIR and moved into DIR
only when complete.
"""

import argparse
import contextlib
import json
import os
import shutil
import sys
import tempfile
import time
from typing import List, Optional, Sequence

from corexy_sim.errors import ParameterError
from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES, PARAMETER_UNITS

OFFLINE_HINT = 'pip install "corexy_sim[offline]"'
EXIT_OK, EXIT_MISSING, EXIT_USAGE = 0, 1, 2

_DESCRIPTION = """\
A virtual CoreXY machine (belt-pulley XY stage) with dry friction and the coupled
dead zone, run offline without ROS.

  corexy-sim run scenarios/fig6_circle.yaml --out runs/fig6 --plot --bag
      simulate a scenario: DIR/trajectory.csv (one row per step), with --bag a
      rosbag2 (MCAP) of the node's topics in DIR/bag, with --plot PNGs
  corexy-sim dead-zone --set belt_tension_1=2 --format text
      the dead zone of a parameter set (article's bounds and the exact octagon)
  corexy-sim figures --out figures
      every experiment of the article's Figs. 4-10 as PNGs

Units are SI throughout (m, s, V, A, N, N m).  Run 'corexy-sim COMMAND --help'
for each command's options.
"""

_RUN_HELP = """\
Simulate one scenario file.  A scenario (YAML) has: duration [s], solver
(exact | article), parameters (CoreXYParams names, SI), initial {x, y} [m] and
input: one of csv: FILE (columns t,v1,v2, zero-order hold), constant {v1, v2},
rectangular {steps: [[t_start, v1, v2], ...]}, ramp {rate: [r1, r2], start,
offset} or circle {amplitude, frequency, phase}.  Examples ship in the
package's scenarios/ folder.

Writes DIR/trajectory.csv (columns t,x,y,vx,vy,v1,v2,i1,i2 then the dead-zone
status), DIR/scenario.yaml (the scenario with every parameter spelled out),
with --bag DIR/bag/ (rosbag2, MCAP storage, ROS 2 Jazzy types) and with --plot
DIR/trajectory.png.
"""


class CliError(Exception):
    """A user error: printed without a traceback, exit status 2."""


class MissingExtra(Exception):
    """An optional library is missing: printed with the install hint, exit status 1."""


def _progress_printer(label: str, stream=None):
    stream = stream or sys.stderr
    start = time.perf_counter()
    tty = stream.isatty()

    def report(done: int, total: int) -> None:
        pct = 100.0 * done / total if total else 100.0
        msg = f'{label}: {done}/{total} steps ({pct:3.0f}%), {time.perf_counter() - start:.1f} s'
        if tty:
            stream.write('\r' + msg + ('\n' if done >= total else ''))
        else:
            stream.write(msg + '\n')
        stream.flush()
    return report


@contextlib.contextmanager
def staged_output(out: str):
    """
    Yield a temporary folder next to ``out``; on success move its contents into ``out``.

    On an exception the temporary folder is removed and ``out`` is untouched.

    :param out: the output folder (created if missing; same-named entries are replaced)
    """
    out = os.path.abspath(out)
    parent = os.path.dirname(out)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix='.' + os.path.basename(out) + '.tmp-', dir=parent)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)
    done = False
    try:
        yield tmp
        done = True
    finally:
        if not done:
            shutil.rmtree(tmp, ignore_errors=True)
    if not os.path.exists(out):
        os.rename(tmp, out)
        return
    if not os.path.isdir(out):
        shutil.rmtree(tmp, ignore_errors=True)
        raise CliError(f'--out {out}: exists and is not a folder')
    for name in sorted(os.listdir(tmp)):
        target = os.path.join(out, name)
        if os.path.isdir(target) and not os.path.islink(target):
            shutil.rmtree(target)
        os.replace(os.path.join(tmp, name), target)
    os.rmdir(tmp)


# -- run ------------------------------------------------------------------------------

def cmd_run(args) -> int:
    """Run a scenario file into an output folder."""
    from corexy_sim.offline import runner
    from corexy_sim.offline import scenario
    try:
        scen = scenario.load(args.scenario)
    except ImportError as e:
        raise MissingExtra(str(e)) from None
    except scenario.ScenarioError as e:
        raise CliError(str(e)) from None
    yaml = scenario.require_yaml()
    n = runner.step_count(scen.duration, scen.params.time_step)
    progress = None
    if not args.quiet and (n >= 20000 or args.bag):
        progress = _progress_printer(f'run {os.path.basename(args.scenario)}')
    with staged_output(args.out) as tmp:
        observers = []
        recorder = None
        if args.bag:
            try:
                from corexy_sim.offline.bag import BagRecorder
                recorder = BagRecorder(os.path.join(tmp, 'bag'), scen.params).start()
            except ImportError as e:
                raise MissingExtra(str(e)) from None
            observers.append(recorder)
        try:
            traj = runner.run(scen.device(), scen.signal, scen.duration, progress=progress,
                              observers=observers, chunk=max(1000, n // 20))
        finally:
            if recorder is not None:
                recorder.close()
        traj.write_csv(os.path.join(tmp, 'trajectory.csv'))
        with open(os.path.join(tmp, 'scenario.yaml'), 'w') as f:
            yaml.safe_dump(scen.to_dict(), f, sort_keys=False)
        if args.plot:
            try:
                from corexy_sim.offline import plots
            except ImportError as e:
                raise MissingExtra(str(e)) from None
            plots.plot_run(traj, scen.params, os.path.join(tmp, 'trajectory.png'),
                           title=scen.description or os.path.basename(args.scenario))
    if not args.quiet:
        print(f'wrote {len(traj)} steps to {os.path.join(args.out, "trajectory.csv")}'
              + (f' and {os.path.join(args.out, "bag")}' if args.bag else ''), file=sys.stderr)
    return EXIT_OK


# -- dead zone --------------------------------------------------------------------------

def load_params_file(path: str) -> dict:
    """
    Read parameters from YAML: a flat mapping or the ROS params-file shape.

    The ROS shape is ``NODE: {ros__parameters: {...}}`` (e.g. ``corexy_sim``,
    or ``/**``); a single node entry is accepted.

    :param path: the file
    :raises CliError: if it cannot be read or has another shape
    """
    try:
        from corexy_sim.offline.scenario import require_yaml
        yaml = require_yaml()
    except ImportError as e:
        raise MissingExtra(str(e)) from None
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except OSError as e:
        raise CliError(f'--params {path}: cannot read: {e.strerror}') from None
    except yaml.YAMLError as e:
        raise CliError(f'--params {path}: not valid YAML: {e}') from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise CliError(f'--params {path}: must be a mapping of parameter names to numbers')
    nodes = [v for v in data.values() if isinstance(v, dict) and 'ros__parameters' in v]
    if nodes:
        if len(nodes) != 1 or len(data) != 1:
            raise CliError(f'--params {path}: expected one node entry with ros__parameters')
        data = nodes[0]['ros__parameters'] or {}
        if not isinstance(data, dict):
            raise CliError(f'--params {path}: ros__parameters must be a mapping')
    return data


def parse_sets(items: Sequence[str]) -> dict:
    """
    Parse ``NAME=VALUE`` overrides.

    :raises CliError: on a malformed item
    """
    out = {}
    for item in items or ():
        name, sep, value = item.partition('=')
        if not sep or not name.strip():
            raise CliError(f'--set {item!r}: expected NAME=VALUE, e.g. belt_tension_1=2.0')
        out[name.strip()] = value.strip()
    return out


def params_from_args(args) -> CoreXYParams:
    """Build parameters from ``--params`` and ``--set``."""
    values = load_params_file(args.params) if args.params else {}
    values.update(parse_sets(args.set))
    try:
        return CoreXYParams.from_dict(values)
    except ParameterError as e:
        raise CliError(str(e)) from None


def format_dead_zone_text(p: CoreXYParams, s: dict) -> str:
    """Return the dead-zone summary as a readable table."""
    lines = [f'Dead zone at P1 = {p.belt_tension_1:g} N, P2 = {p.belt_tension_2:g} N, '
             f'friction arm {p.friction_arm:g} m (SI units)', '']
    caps = s['group_capacities']
    kin = s.get('group_capacities_kinetic', {})
    lines.append('friction group capacities [N m]     static    kinetic')
    for g, label in (('x', 'x  (axis x: dx)'), ('y', 'y  (axis y: dy)'),
                     ('u', 'u  (motor 1: dx + dy)'), ('w', 'w  (motor 2: dx - dy)')):
        lines.append(f'  {label:<32s} {caps[g]:9.4f}  {kin.get(g, float("nan")):9.4f}')
    tb, vb, mb = s['torque_bounds'], s['voltage_bounds'], s['motor_bounds']
    lines += ['', "article's bounds (Eqs. 52-58)",
              f'  torque  |v_x| <= b_s1             {tb["x"]:9.4f} N m',
              f'  torque  |v_y| <= b_s2             {tb["y"]:9.4f} N m',
              f'  voltage |v1 + v2| <=              {vb["sum"]:9.4f} V',
              f'  voltage |v1 - v2| <=              {vb["diff"]:9.4f} V',
              '', 'exact holding set',
              f'  motor 1 alone |v1| <=             {mb["v1"]:9.4f} V',
              f'  motor 2 alone |v2| <=             {mb["v2"]:9.4f} V',
              '  octagon vertices [v_x, v_y] [N m], counter-clockwise:']
    for vx, vy in s['octagon']:
        lines.append(f'    ({vx:9.4f}, {vy:9.4f})')
    return '\n'.join(lines)


def cmd_dead_zone(args) -> int:
    """Print the dead zone of a parameter set."""
    from corexy_sim.model.dead_zone import summary
    p = params_from_args(args)
    s = summary(p)
    if args.format == 'json':
        print(json.dumps(s, indent=2))
    else:
        print(format_dead_zone_text(p, s))
    return EXIT_OK


# -- figures ----------------------------------------------------------------------------

def cmd_figures(args) -> int:
    """Make every figure of the article."""
    try:
        from corexy_sim.offline import plots
    except ImportError as e:
        raise MissingExtra(str(e)) from None
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    with staged_output(args.out) as tmp:
        made = plots.make_all(tmp, dpi=args.dpi, log=log)
    if not args.quiet:
        for name in made:
            print(os.path.join(args.out, name))
    return EXIT_OK


# -- entry point ------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``corexy-sim``."""
    parser = argparse.ArgumentParser(
        prog='corexy-sim', description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')

    run = sub.add_parser('run', help='simulate a scenario file', description=_RUN_HELP,
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument('scenario', metavar='SCENARIO.yaml', help='the scenario file')
    run.add_argument('--out', required=True, metavar='DIR', help='output folder')
    run.add_argument('--bag', action='store_true',
                     help='also write a rosbag2 (MCAP) of the node topics to DIR/bag')
    run.add_argument('--plot', action='store_true', help='also write DIR/trajectory.png')
    run.add_argument('--quiet', '-q', action='store_true', help='no progress output')
    run.set_defaults(func=cmd_run)

    names = ', '.join(f'{n} [{PARAMETER_UNITS[n]}]' for n in PARAMETER_NAMES)
    dz = sub.add_parser(
        'dead-zone', help='print the dead zone of a parameter set',
        description="Print the friction group capacities, the article's torque and voltage "
                    'bounds, the exact per-motor bounds and the holding octagon (SI units). '
                    'Parameters: ' + names + '.')
    dz.add_argument('--params', metavar='FILE',
                    help='YAML parameters: a flat mapping or a ROS params file '
                         '(corexy_sim: {ros__parameters: {...}})')
    dz.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='override one parameter (repeatable), e.g. --set belt_tension_1=2')
    dz.add_argument('--format', choices=('json', 'text'), default='text',
                    help='json (machine-readable) or text (a table; default)')
    dz.set_defaults(func=cmd_dead_zone)

    fig = sub.add_parser('figures', help="make the article's figures (Figs. 4-10) as PNGs",
                         description="Run every experiment the article's Figs. 4-10 describe "
                                     'and write one PNG each into DIR (takes about a minute).')
    fig.add_argument('--out', required=True, metavar='DIR', help='output folder')
    fig.add_argument('--dpi', type=int, default=100, help='resolution (default 100)')
    fig.add_argument('--quiet', '-q', action='store_true', help='no progress output')
    fig.set_defaults(func=cmd_figures)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    """
    Run ``corexy-sim``.

    :param argv: arguments without the program name (default: ``sys.argv[1:]``)
    :returns: the exit status
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return args.func(args)
    except CliError as e:
        print(f'corexy-sim {args.command}: error: {e}', file=sys.stderr)
        return EXIT_USAGE
    except (MissingExtra, ImportError) as e:
        print(f'corexy-sim {args.command}: error: {e}\n  {OFFLINE_HINT}', file=sys.stderr)
        return EXIT_MISSING


if __name__ == '__main__':
    sys.exit(main())
