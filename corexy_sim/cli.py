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

    corexy-sim run SCENARIO.yaml --out DIR [--bag] [--plot] [--force]
    corexy-sim dead-zone [--params FILE] [--set NAME=VALUE ...] [--format json|text]
    corexy-sim figures --out DIR [--dpi N] [--force]
    corexy-sim sweep SPEC.yaml --out DIR [--scheduler ADDRESS | --workers N] [--resume]
    corexy-sim identify RECORDING... --params PRIOR.yaml --out DIR [--free NAME,...]
    corexy-sim excite --out DIR [--duration S] [--seed N] [--params FILE]

Exit status (:data:`EXIT_STATUS`): 0 on success; 1 if an optional library (the
``offline`` extra) is missing; 2 for any bad input (command line, scenario,
parameter, file, output folder), with one line naming the field, the value and
the rule; 128 + N when signal N ends the run (129 SIGHUP, 130 SIGINT / Ctrl-C,
143 SIGTERM), after removing the temporary folder.  Outputs are written into a
temporary folder next to DIR, which replaces DIR whole only when complete; DIR
must be missing or empty unless ``--force``.  The work itself is done by
:func:`corexy_sim.offline.run_to_folder.run_to_folder` (a Python API); this module
only parses, prints and maps errors to exit codes.
"""

import argparse
import json
import math
import os
import sys
import threading
import time
from typing import List, Optional, Sequence

from corexy_sim.errors import (CoreXYError, MissingExtra, OFFLINE_EXTRA, ParameterError,
                               ParamsFileError)
from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES, PARAMETER_UNITS
from corexy_sim.offline.output import terminate_on_signals, Terminated, written_outputs
from corexy_sim.offline.run_to_folder import run_to_folder
from corexy_sim.ros import params_file

EXIT_OK, EXIT_MISSING, EXIT_USAGE = 0, 1, 2
#: Every exit status and its meaning (the README's "Exit status" paragraph).
EXIT_STATUS = {
    0: 'success',
    1: f'an optional library is missing (the message says {OFFLINE_EXTRA})',
    2: 'bad input: command line, scenario, parameter, file or output folder; one line '
       'names the field, the value and the rule; nothing is written',
    129: 'ended by SIGHUP (128 + 1); the temporary folder is removed, DIR untouched',
    130: 'ended by SIGINT / Ctrl-C (128 + 2); likewise',
    141: 'the reader of standard output went away (SIGPIPE, 128 + 13, e.g. | head): '
         'stopped quietly; a run in progress is discarded as on a signal',
    143: 'ended by SIGTERM (128 + 15); likewise',
}
EXIT_BROKEN_PIPE = 141
#: The node whose entries of a ROS params file ``dead-zone --params`` takes by default.
DEFAULT_NODE = '/corexy_sim'
#: The resolutions ``figures --dpi`` accepts.
DPI_RANGE = (10, 1000)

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
  corexy-sim sweep study.yaml --out runs/study
      a family of runs over parameter grids and random draws, on Dask:
      DIR/results.parquet (one row per run), summary.md, heatmaps

Units are SI throughout (m, s, V, A, N, N m).  Run 'corexy-sim COMMAND --help'
for each command's options.
"""

_RUN_HELP = """\
Simulate one scenario file.  A scenario (YAML) has: duration [s], solver
(zoh (default) | exact | article), parameters (CoreXYParams names, SI), initial {x, y} [m] and
input: one of csv: FILE (columns t,v1,v2, zero-order hold), constant {v1, v2},
rectangular {steps: [[t_start, v1, v2], ...]}, ramp {rate: [r1, r2], start,
offset} or circle {amplitude, frequency, phase}.  Examples ship in the
package's scenarios/ folder.

Writes DIR/trajectory.csv (columns t,x,y,vx,vy,v1,v2,i1,i2 then the dead-zone
status), DIR/scenario.yaml (the scenario with every parameter spelled out),
with --bag DIR/bag/ (rosbag2, MCAP storage, ROS 2 Jazzy types) and with --plot
DIR/trajectory.png.
"""


class CliError(CoreXYError):
    """A bad command line or ``--params`` file: printed without a traceback, exit status 2."""


def _progress_printer(label: str, stream=None, every: float = 2.0):
    # Called after every chunk (the CSV rows of it written); prints at most every
    # ``every`` seconds, on a terminal in place, and always at the end.
    stream = stream or sys.stderr
    start = time.perf_counter()
    tty = stream.isatty()
    last = [-math.inf]

    def report(done: int, total: int) -> None:
        now = time.perf_counter()
        if done < total and now - last[0] < every:
            return
        last[0] = now
        pct = 100.0 * done / total if total else 100.0
        msg = f'{label}: {done}/{total} steps ({pct:3.0f}%), {now - start:.1f} s'
        if tty:
            stream.write('\r' + msg + ('\n' if done >= total else ''))
        else:
            stream.write(msg + '\n')
        stream.flush()
    return report


# -- run ------------------------------------------------------------------------------

def cmd_run(args) -> int:
    """Run a scenario file into an output folder."""
    from corexy_sim.offline import runner
    from corexy_sim.offline import scenario
    scen = scenario.load(args.scenario)
    n = runner.step_count(scen.duration, scen.params.time_step)
    progress = None

    def log(msg):
        if not args.quiet:
            print(f'run {os.path.basename(args.scenario)}: {msg}', file=sys.stderr, flush=True)
    if not args.quiet and (n >= 20000 or args.bag):
        progress = _progress_printer(f'run {os.path.basename(args.scenario)}')
    result = run_to_folder(scen, args.out, bag=args.bag, plot=args.plot, force=args.force,
                           progress=progress, log=log)
    if not args.quiet:
        print(f'wrote {result.steps} steps to {os.path.join(args.out, "trajectory.csv")}'
              + (f' and {os.path.join(args.out, "bag")}' if args.bag else ''), file=sys.stderr)
    return EXIT_OK


# -- dead zone --------------------------------------------------------------------------

def load_params_file(path: str, note=None, node: str = DEFAULT_NODE) -> dict:
    """
    Read physical parameters from YAML: a flat mapping or a ROS params file.

    A ROS params file (``NODE: {ros__parameters: {...}}``) gives what the node
    ``node`` would get from it, by rcl's rule
    (:func:`corexy_sim.ros.params_file.parameters_for_node`: the full name, ``/**``,
    ``*`` and ``**``, later entries winning); a file with no entry for that node
    is an error.  The node's own parameters (``solver``, ``timer_period``, ...,
    ``use_sim_time``) are skipped with a note; anything else unknown is an
    error (a typo).

    :param path: the file
    :param note: called with a line about what was skipped (default: stderr)
    :param node: the node's full name, e.g. ``'/machine_1/corexy_sim'``
    :raises CliError: if it cannot be read or has another shape
    """
    from corexy_sim.offline.scenario import read_yaml
    from corexy_sim.ros.node_params import NODE_PARAMETERS
    try:
        data = read_yaml(path, '--params file')
    except OSError as e:
        raise CliError(f'--params {path}: cannot read: {e.strerror}') from None
    except ValueError as e:
        raise CliError(f'--params {path}: {e}') from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise CliError(f'--params {path}: must be a mapping of parameter names to numbers')
    if params_file.is_params_file(data):
        data = _node_entry(path, data, node)
    skipped = [k for k in data if isinstance(k, str) and k not in PARAMETER_NAMES
               and (k in NODE_PARAMETERS or k in _ROS_PARAMETERS or k.startswith('qos_'))]
    if skipped:
        (note or (lambda msg: print(msg, file=sys.stderr)))(
            f'note: --params {path}: skipped the node parameters {", ".join(skipped)} '
            '(not physical)')
    return {k: v for k, v in data.items() if k not in skipped}


#: Parameters every ROS 2 node has (not corexy_sim's own).
_ROS_PARAMETERS = ('use_sim_time', 'start_type_description_service', 'qos_overrides')


def _node_entry(path: str, data: dict, node: str) -> dict:
    # The parameters the node gets from a ROS params file, by rcl's rule.
    flat = [str(k) for k, v in data.items() if not isinstance(v, dict)]
    if flat:
        # Either shape, not both: the flat names would be dropped without a word.
        raise CliError(f'--params {path}: mixes flat parameters ({", ".join(flat)}) with '
                       'ROS node entries (NODE: {ros__parameters: ...}); use one shape')
    namespace, _, name = node.rpartition('/')
    try:
        # Read again with its values typed as rcl types them (1e3 a double, ~ text).
        data = params_file.load_document(path)
        if not params_file.keys_for_node(data, name, namespace):
            keys = ', '.join(key for key, _ in params_file.entries(data))
            full = params_file.full_name(name, namespace)
            raise CliError(f'--params {path}: none of its node entries ({keys}) reaches the '
                           f'node {full} by the rule of rcl; key an entry /** or {full}, or '
                           'give --node /NS/NAME')
        return params_file.parameters_for_node(data, name, namespace)
    except (OSError, ParamsFileError) as e:
        raise CliError(f'--params {path}: {e}') from None


def parse_sets(items: Sequence[str]) -> dict:
    """
    Parse ``NAME=VALUE`` overrides.

    :raises CliError: on a malformed item
    """
    out = {}
    for item in items or ():
        name, sep, value = item.partition('=')
        value = value.strip()
        if not sep or not name.strip():
            raise CliError(f'--set {item!r}: expected NAME=VALUE, e.g. belt_tension_1=2.0')
        out[name.strip()] = value.strip()
    return out


def params_from_args(args) -> CoreXYParams:
    """Build parameters from ``--params`` and ``--set``."""
    if args.params is not None and not args.params.strip():
        # An unset shell variable ('--params "$FILE"') must not mean Table 1 silently.
        raise CliError(f'--params {args.params!r}: must name a file (it is empty)')
    node = getattr(args, 'node', DEFAULT_NODE)
    values = load_params_file(args.params, node=node) if args.params else {}
    values.update(parse_sets(args.set))
    try:
        return CoreXYParams.from_dict(values)
    except ParameterError as e:
        where = f'--params {args.params}: ' if args.params else ''
        raise CliError(where + str(e)) from None


def _node_name(text: str) -> str:
    # argparse type of --node: a full node name, '/ns/name' (a leading '/' optional).
    namespace, _, name = text.strip().rpartition('/')
    try:
        return params_file.full_name(name, namespace)
    except ParamsFileError as e:
        raise argparse.ArgumentTypeError(f'{text!r}: {e.rule}') from None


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


def dead_zone_notes(p: CoreXYParams, s: dict) -> List[str]:
    """
    Say in words what the extreme values of a dead-zone summary mean.

    :param p: the parameters
    :param s: :func:`corexy_sim.model.dead_zone.summary` of them
    :returns: sentences (empty for an ordinary machine)
    """
    notes = []
    if not any(s['group_capacities'].values()):
        notes.append('no static friction (every capacity is 0): the dead zone is the single '
                     'point v = 0, any nonzero voltage moves the collar; the bounds are 0')
    supply = p.supply_voltage
    if math.isinf(supply):
        notes.append('supply_voltage is infinite: the voltages never saturate, so every '
                     'bound can be reached')
    else:
        for key, motor in (('v1', 'motor 1'), ('v2', 'motor 2')):
            if s['motor_bounds'][key] >= supply:
                notes.append(f'{motor} alone cannot leave the dead zone: its bound '
                             f'{s["motor_bounds"][key]:.6g} V is at or above supply_voltage '
                             f'= {supply:g} V')
        if s['voltage_bounds']['sum'] >= 2.0 * supply:
            notes.append("the article's |v1 + v2| bound is at or above 2 supply_voltage: its "
                         'x axis never breaks away')
        if s['voltage_bounds']['diff'] >= 2.0 * supply:
            notes.append("the article's |v1 - v2| bound is at or above 2 supply_voltage: its "
                         'y axis never breaks away')
    return notes


def cmd_dead_zone(args) -> int:
    """Print the dead zone of a parameter set."""
    from corexy_sim.model.dead_zone import summary
    p = params_from_args(args)
    s = summary(p)
    s['notes'] = dead_zone_notes(p, s)
    if args.format == 'json':
        # Strict JSON: a non-finite number is a bug here, never 'Infinity' in the output.
        _emit(json.dumps(s, indent=2, allow_nan=False))
    else:
        _emit('\n'.join([format_dead_zone_text(p, s)] + ['note: ' + n for n in s['notes']]))
    return EXIT_OK


def _emit(text: str) -> None:
    # Standard output is an output too: a full disk is a one-line error, not a
    # traceback (a closed pipe is handled in main()).
    try:
        sys.stdout.write(text + '\n')
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as e:
        raise CliError(f'cannot write to standard output: {e.strerror}') from None


# -- figures ----------------------------------------------------------------------------

def cmd_figures(args) -> int:
    """Make every figure of the article."""
    from corexy_sim.errors import require
    from corexy_sim.offline.output import check_out, StagedFolder
    low, high = DPI_RANGE
    if not low <= args.dpi <= high:
        raise CliError(f'--dpi = {args.dpi} is invalid: must be between {low} and {high}')
    require('matplotlib', 'figures')
    real = check_out(args.out, force=args.force)
    from corexy_sim.offline import plots
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    with StagedFolder(real) as tmp:
        made = plots.make_all(tmp, dpi=args.dpi, log=log)
    if not args.quiet:
        _emit('\n'.join(os.path.join(args.out, name) for name in made))
    return EXIT_OK


# -- sweep ------------------------------------------------------------------------------

def cmd_sweep(args) -> int:
    """Run a sweep spec on Dask into an output folder (:mod:`corexy_sim.sweep`)."""
    from corexy_sim.sweep import load, run_sweep
    plan = load(args.spec)
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    # A signal or Ctrl-C is reported by main (_after_signal): the finished chunks stay.
    run_sweep(plan, args.out, scheduler=args.scheduler, workers=args.workers,
              resume=args.resume, chunk_size=args.chunk_size,
              connect_timeout=args.connect_timeout, log=log, heatmaps=not args.no_heatmaps)
    return EXIT_OK


def _add_sweep_parser(sub) -> None:
    from corexy_sim.sweep.engine import CONNECT_TIMEOUT
    sw = sub.add_parser(
        'sweep', help='run a family of runs (parameter grids, random draws) on Dask',
        description='Run every run of a sweep spec (a base scenario, axes over parameters, '
                    'the initial position and the input, combined as a grid or zipped) on '
                    'Dask: an in-process LocalCluster by default, or a running scheduler. '
                    'Writes DIR/results.parquet (one row per run: every axis, every metric, '
                    'status and error), DIR/spec.yaml (expanded), DIR/summary.md and, for a '
                    '2-D grid, DIR/heatmap_METRIC.png.  See the README section "Sweeps".')
    sw.add_argument('spec', metavar='SPEC.yaml', help='the sweep spec')
    sw.add_argument('--out', required=True, metavar='DIR',
                    help='output folder (missing or empty; with --resume the interrupted one)')
    where = sw.add_mutually_exclusive_group()
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='a running Dask scheduler, e.g. tcp://HOST:8786')
    where.add_argument('--workers', type=int, metavar='N',
                       help='worker threads of the in-process cluster (default: one per '
                            'core; 0: run in this process without Dask)')
    sw.add_argument('--resume', action='store_true',
                    help='finish the sweep in DIR: run only the chunks it lacks')
    sw.add_argument('--chunk-size', type=int, metavar='RUNS',
                    help='runs per task (default: 2 or more tasks per worker, at most 8192 runs '
                         'each); '
                         'the results do not depend on it')
    sw.add_argument('--connect-timeout', type=float, default=CONNECT_TIMEOUT, metavar='S',
                    help=f'seconds to wait for --scheduler (default {CONNECT_TIMEOUT:g})')
    sw.add_argument('--no-heatmaps', action='store_true',
                    help='skip the heatmap PNGs of a 2-D grid')
    sw.add_argument('--quiet', '-q', action='store_true', help='no progress output')
    sw.set_defaults(func=cmd_sweep)


# -- identification (issue 17): the logic is corexy_sim.identify.workflow ---------------

_IDENTIFY_HELP = """\
Fit the model's parameters to recordings of one machine and write DIR/params.yaml
(the node's params file: ros2 run corexy_sim sim_node --ros-args --params-file
DIR/params.yaml), report.json, report.md and fit.png.  A RECORDING is a rosbag2
folder (MCAP or sqlite3, as ros2 bag record writes it; joint_states and/or
collar/pose, found by type and joint names wherever remapped) or a CSV file (the
corexy-sim run table).  The parameters not free keep the prior's values.
"""

_EXCITE_HELP = """\
Design an input that identifies every default free parameter (sliding in every
group direction, slow breakaway ramps for the static coefficients, rests) for the
machine of --params, and write DIR/scenario.yaml (for corexy-sim run),
DIR/excitation.csv (t, v1, v2) and DIR/bag/ (a rosbag2 of command messages for
ros2 bag play, which drives sim_node or a real machine).
"""


def cmd_identify(args) -> int:
    """Fit parameters to recordings into an output folder."""
    from corexy_sim.identify.readers import Topics
    from corexy_sim.identify.workflow import identify_to_folder, parse_delay, parse_free
    free = parse_free(args.free)
    delay = parse_delay(args.delay)
    prior = params_from_args(args)
    topics = Topics(args.joint_states_topic, args.pose_topic, args.command_topic)

    def say(line: str) -> None:
        # The warnings are printed once, at the end, also with --quiet.
        if not args.quiet and not line.startswith('warning:'):
            print(f'identify: {line}', file=sys.stderr, flush=True)
    result = identify_to_folder(args.recording, prior, args.out, free, delay=delay,
                                holdout=args.holdout, topics=topics, force=args.force,
                                progress=say, prior_file=args.params)
    for line in result.warnings:
        print(f'identify: warning: {line}', file=sys.stderr)
    for k, fit in enumerate(result.fit_percent):
        source = result.sources[k] if k < len(result.sources) else f'recording {k}'
        # A part that did not move along an axis has no fit (None, named in a warning).
        _emit(f'{source}: ' + ', '.join(
            f'{part} ' + ', '.join(f'{a} not defined' if v[a] is None else f'{a} {v[a]:.2f} %'
                                   for a in 'xy')
            for part, v in fit.items()))
    _emit(os.path.join(args.out, 'params.yaml'))
    return EXIT_OK


def cmd_excite(args) -> int:
    """Write the identification input as a scenario and a command bag."""
    from corexy_sim.identify.workflow import excite_to_folder
    params = params_from_args(args)
    info = excite_to_folder(args.out, params, duration=args.duration, seed=args.seed,
                            kind=args.command, namespace=args.namespace, force=args.force,
                            params_file=args.params, refine=args.refine)
    if not args.quiet:
        print(f'excite: {info["duration"]:g} s, {info["messages"]} messages on {info["topic"]}'
              f' in {os.path.join(args.out, "bag")}', file=sys.stderr)
    _emit(os.path.join(args.out, 'scenario.yaml'))
    return EXIT_OK


def _add_identify_parsers(sub) -> None:
    from corexy_sim.identify.commands import COMMAND_KINDS
    from corexy_sim.identify.workflow import DEFAULT_DURATION
    fmt = argparse.RawDescriptionHelpFormatter
    ident = sub.add_parser('identify', help='fit the parameters to recorded runs',
                           description=_IDENTIFY_HELP, formatter_class=fmt)
    ident.add_argument('recording', nargs='+', metavar='RECORDING',
                       help='rosbag2 folder or CSV file (several: one machine)')
    ident.add_argument('--params', required=True, metavar='PRIOR.yaml',
                       help='the prior: a ROS params file or a flat mapping')
    ident.add_argument('--node', default=DEFAULT_NODE, type=_node_name, metavar='/NS/NAME',
                       help=f'the node whose entries of the params file apply (default '
                            f'{DEFAULT_NODE})')
    ident.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                       help='override one prior parameter (repeatable)')
    ident.add_argument('--out', required=True, metavar='DIR', help='output folder')
    ident.add_argument('--free', metavar='NAME,...',
                       help='the parameters to fit (default: rotor_inertia, pulley_inertia, '
                            'back_emf_constant and the eight friction coefficients)')
    ident.add_argument('--delay', default='0', metavar='auto|S',
                       help='transport delay from command to motion [s], or auto (default 0)')
    ident.add_argument('--holdout', type=float, default=0.25, metavar='F',
                       help='share of each recording, at its end, kept out of the fit '
                            '(default 0.25, at most 0.5)')
    ident.add_argument('--joint-states-topic', metavar='TOPIC',
                       help='JointState topic with the motor angles (default: found)')
    ident.add_argument('--pose-topic', metavar='TOPIC',
                       help='PoseStamped collar pose topic (default: found)')
    ident.add_argument('--command-topic', metavar='TOPIC',
                       help='take the voltages from this command topic (JointState effort '
                            "or Float64MultiArray [v1, v2]) instead of the states' effort")
    ident.add_argument('--force', action='store_true',
                       help='replace an existing non-empty DIR whole (never merged)')
    ident.add_argument('--quiet', '-q', action='store_true', help='no progress output')
    ident.set_defaults(func=cmd_identify)

    exc = sub.add_parser('excite', help='write an identification input (scenario and bag)',
                         description=_EXCITE_HELP, formatter_class=fmt)
    exc.add_argument('--out', required=True, metavar='DIR', help='output folder')
    exc.add_argument('--duration', type=float, default=DEFAULT_DURATION, metavar='S',
                     help=f'length [s] (default {DEFAULT_DURATION:g}; the breakaway ramps '
                          'need about 20 s at least)')
    exc.add_argument('--seed', type=int, default=0, metavar='N',
                     help='seed of the random level sequence (default 0)')
    exc.add_argument('--params', metavar='FILE',
                     help='the machine it is designed for (default: Table 1)')
    exc.add_argument('--node', default=DEFAULT_NODE, type=_node_name, metavar='/NS/NAME',
                     help='the node whose entries of the params file apply')
    exc.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                     help='override one parameter (repeatable)')
    exc.add_argument('--command', choices=tuple(COMMAND_KINDS), default='joint_commands',
                     help="the bag's command topic: joint_commands (JointState effort), "
                          'motor_voltages or effort_controller (effort_controller/commands, '
                          'with the control stack) (default joint_commands)')
    exc.add_argument('--namespace', default='', metavar='NS',
                     help='namespace of the node the bag drives (default none)')
    exc.add_argument('--refine', metavar='FIT',
                     help='a second pass: fine breakaway ramps across the facet brackets of '
                          'a first fit (FIT: its report.json or folder; give its params.yaml '
                          'as --params)')
    exc.add_argument('--force', action='store_true',
                     help='replace an existing non-empty DIR whole (never merged)')
    exc.add_argument('--quiet', '-q', action='store_true', help='no progress output')
    exc.set_defaults(func=cmd_excite)


# -- entry point ------------------------------------------------------------------------

#: The commands, in the order of ``corexy-sim --help``.
COMMANDS = ('run', 'dead-zone', 'figures', 'sweep', 'identify', 'excite')


def build_parser(only: Optional[str] = None) -> argparse.ArgumentParser:
    """
    Return the argument parser of ``corexy-sim``.

    :param only: build that command's parser alone (what ``corexy-sim ONLY ...``
        parses, the same way): the sweep and identify parsers import their
        packages for their defaults, which ``run`` need not pay (about 0.04 s)
    """
    parser = argparse.ArgumentParser(
        prog='corexy-sim', description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')

    if only in (None, 'run'):
        _add_run_parser(sub)
    if only in (None, 'dead-zone'):
        _add_dead_zone_parser(sub)
    if only in (None, 'figures'):
        _add_figures_parser(sub)
    if only in (None, 'sweep'):
        _add_sweep_parser(sub)
    if only in (None, 'identify', 'excite'):
        _add_identify_parsers(sub)
    return parser


def _add_run_parser(sub) -> None:
    run = sub.add_parser('run', help='simulate a scenario file', description=_RUN_HELP,
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument('scenario', metavar='SCENARIO.yaml', help='the scenario file')
    run.add_argument('--out', required=True, metavar='DIR', help='output folder')
    run.add_argument('--bag', action='store_true',
                     help='also write a rosbag2 (MCAP) of the node topics to DIR/bag')
    run.add_argument('--plot', action='store_true', help='also write DIR/trajectory.png')
    run.add_argument('--force', action='store_true',
                     help='replace an existing non-empty DIR whole (never merged)')
    run.add_argument('--quiet', '-q', action='store_true', help='no progress output')
    run.set_defaults(func=cmd_run)


def _add_dead_zone_parser(sub) -> None:
    names = ', '.join(f'{n} [{PARAMETER_UNITS[n]}]' for n in PARAMETER_NAMES)
    dz = sub.add_parser(
        'dead-zone', help='print the dead zone of a parameter set',
        description="Print the friction group capacities, the article's torque and voltage "
                    'bounds, the exact per-motor bounds and the holding octagon (SI units). '
                    'Parameters: ' + names + '.')
    dz.add_argument('--params', metavar='FILE',
                    help='YAML parameters: a flat mapping or a ROS params file '
                         '(corexy_sim: {ros__parameters: {...}})')
    dz.add_argument('--node', default=DEFAULT_NODE, type=_node_name, metavar='/NS/NAME',
                    help='the node whose entries of a ROS params file apply, by the rule of rcl '
                         f'(default {DEFAULT_NODE})')
    dz.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='override one parameter (repeatable), e.g. --set belt_tension_1=2')
    dz.add_argument('--format', choices=('json', 'text'), default='text',
                    help='json (machine-readable) or text (a table; default)')
    dz.set_defaults(func=cmd_dead_zone)


def _add_figures_parser(sub) -> None:
    fig = sub.add_parser('figures', help="make the article's figures (Figs. 4-10) as PNGs",
                         description="Run every experiment the article's Figs. 4-10 describe "
                                     'and write one PNG each into DIR (takes about a minute).')
    fig.add_argument('--out', required=True, metavar='DIR', help='output folder')
    fig.add_argument('--dpi', type=int, default=100,
                     help=f'resolution, {DPI_RANGE[0]} to {DPI_RANGE[1]} (default 100)')
    fig.add_argument('--force', action='store_true',
                     help='replace an existing non-empty DIR whole (never merged)')
    fig.add_argument('--quiet', '-q', action='store_true', help='no progress output')
    fig.set_defaults(func=cmd_figures)


def main(argv: Optional[List[str]] = None) -> int:
    """
    Run ``corexy-sim``.

    :param argv: arguments without the program name (default: ``sys.argv[1:]``)
    :returns: the exit status (see :data:`EXIT_STATUS`)
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    # A known command builds its own parser alone (its parsing is the same).
    parser = build_parser(only=argv[0]) if argv and argv[0] in COMMANDS else build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    name = f'corexy-sim {args.command}'
    try:
        if threading.current_thread() is threading.main_thread():
            with terminate_on_signals():
                return args.func(args)
        return args.func(args)
    except MissingExtra as e:
        print(f'{name}: error: {e}', file=sys.stderr)
        return EXIT_MISSING
    except CoreXYError as e:
        # Every rejection of the package is one (corexy_sim.errors): one line, no
        # traceback; anything else is a bug and shows one.
        print(f'{name}: error: {_one_line(e)}', file=sys.stderr)
        return EXIT_USAGE
    except Terminated as e:
        print(f'{name}: {e}; {_after_signal(args)}', file=sys.stderr)
        return e.exit_status
    except KeyboardInterrupt:
        print(f'{name}: interrupted; {_after_signal(args)}', file=sys.stderr)
        return 130
    except BrokenPipeError:
        # '| head' closed the pipe: stop quietly, as a C tool ended by SIGPIPE would.
        # Later writes (and the flush at exit) go nowhere instead of raising again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        for stream in (sys.stdout, sys.stderr):
            try:
                os.dup2(devnull, stream.fileno())
            except (OSError, ValueError):
                pass
        return EXIT_BROKEN_PIPE


def _after_signal(args) -> str:
    # What a signal left: it may land after the outputs were committed, before the
    # command returned; a sweep keeps its finished chunks either way.
    done = written_outputs()
    if args.command == 'sweep':
        if done:
            return f'the sweep was complete: {args.out} is whole'
        return (f'the finished chunks are kept in {args.out}: run again with --resume to '
                f'finish only what is missing')
    if not done:
        return 'nothing was written'
    return ', '.join(done) + (' is' if len(done) == 1 else ' are') + ' complete'


def _one_line(error: BaseException) -> str:
    return ' '.join(str(error).split())


if __name__ == '__main__':
    sys.exit(main())
