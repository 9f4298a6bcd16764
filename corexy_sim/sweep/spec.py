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
Sweep specs: a base scenario, axes, how they combine, and what to measure.

A spec (YAML, or the same as plain data)::

    scenario: base.yaml          # or an inline mapping in the `run` format
    axes:
      belt_tension_1: {linspace: [0.5, 3.0, 26]}
      mu_rail_x_kinetic: {values: [0.1, 0.2, 0.3]}
      mu_belt_1_static: {uniform: [0.3, 0.6]}      # random: needs samples and seed
    combine: grid                # or zip
    samples: 1000
    seed: 7
    metrics: [final_x, final_y, breakaway_time, stuck_fraction_u, rms_error]
    max_runs: 1000000

:func:`load` / :func:`from_dict` check it and return a :class:`Plan`: the expanded
spec, picklable, small (no per-run arrays), that computes the swept values of any
range of runs (:meth:`Plan.values`) from the run indices alone.  Random values are
drawn per block of :data:`DRAW_BLOCK` runs from a generator seeded by
(seed, CRC-32 of the axis name, block), so they depend on the seed, the axis and
the run's index only: never on the chunking or on which worker runs them.

Every mistake is a :class:`SpecError` naming the field (``axes.belt_tension_1``).
"""

import math
import os
import statistics
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple
import zlib

from corexy_sim.errors import CoreXYError, short_repr
from corexy_sim.model.params import PARAMETER_NAMES
from corexy_sim.offline import runner
from corexy_sim.offline import scenario as scenario_mod
import numpy as np

#: Top-level keys of a spec.
KEYS = ('scenario', 'params_file', 'axes', 'combine', 'samples', 'seed', 'metrics', 'max_runs',
        'reference', 'trajectories', 'description')
#: Most runs whose trajectories one sweep keeps.
MAX_TRAJECTORIES = 10000
#: Ways to give an axis's values (exactly one per axis).
GRID_KINDS = ('values', 'linspace', 'logspace')
RANDOM_KINDS = ('uniform', 'normal', 'lognormal')
#: Most runs one sweep may have, whatever ``max_runs`` says (split larger studies).
MAX_RUNS = 10**8
#: Runs per block of random draws (the unit of seeding).
DRAW_BLOCK = 1024
#: Parameters that cannot be swept: every run of a chunk is stepped together.
FIXED_PARAMETERS = ('time_step',)
#: Input numbers that can be swept, per input shape of the scenario (``rate.1`` is
#: the first number of the pair ``rate``; a rectangular input's are per step K,
#: counted from 1: ``steps.K.t``, ``steps.K.v1``, ``steps.K.v2``).
INPUT_AXES = {'constant': ('v1', 'v2'),
              'ramp': ('start', 'rate.1', 'rate.2', 'offset.1', 'offset.2'),
              'circle': ('amplitude', 'frequency', 'phase'), 'csv': (), 'rectangular': ()}
#: The columns of a rectangular input's step, in ``steps.K.COLUMN``.
STEP_COLUMNS = ('t', 'v1', 'v2')
#: The smallest probability the bounds of a distribution may hold.
MIN_MASS = 1e-12


class SpecError(CoreXYError):
    """
    A sweep spec (or the sweep's command line) is invalid.

    ``name`` is the field and ``rule`` the message, as in the rest of the error family.

    :param field: dotted name of the offending field, e.g. ``axes.belt_tension_1``
    :param message: what is wrong with it
    """

    def __init__(self, field: str, message: str):
        self.field = self.name = field
        self.rule = message
        super().__init__(f'field {field!r}: {message}')


def _kind(value: Any) -> str:
    if value is None:
        return 'nothing (null)'
    return f'{type(value).__name__} {short_repr(value)}'


def _number(value: Any, field: str, finite: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(field, f'must be a number, got {_kind(value)} (YAML: write 1.0e-3, '
                        'not 1e-3; .inf for infinity)')
    try:
        number = float(value)
    except OverflowError:
        raise SpecError(field, f'= {short_repr(value)} is too large for a float') from None
    if math.isnan(number) or (finite and not math.isfinite(number)):
        raise SpecError(field, f'= {value!r} must be finite')
    return number


def _integer(value: Any, field: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SpecError(field, f'must be an integer, got {_kind(value)}')
    if not low <= value <= high:
        raise SpecError(field, f'= {short_repr(value)} must be between {low} and {high}')
    return int(value)


class Axis:
    """
    One swept quantity.

    :ivar name: the axis name (a parameter, ``initial.x``, ``input.circle.amplitude``)
    :ivar kind: ``values`` (a grid axis, every form expanded to its values) or a
        distribution name of :data:`RANDOM_KINDS`
    :ivar values: the grid values, shape (n,), for ``values``
    :ivar args: the distribution's numbers: uniform (low, high); normal (mean,
        std); lognormal (mean, sigma) of the logarithm
    :ivar bounds: (low, high) the draws are kept within (truncation)
    """

    def __init__(self, name: str, kind: str, values: Optional[np.ndarray] = None,
                 args: Tuple[float, ...] = (),
                 bounds: Tuple[float, float] = (-math.inf, math.inf)):
        self.name, self.kind, self.values = name, kind, values
        self.args, self.bounds = tuple(args), tuple(bounds)

    @property
    def random(self) -> bool:
        """Whether the axis draws random values."""
        return self.kind != 'values'

    def to_dict(self) -> Dict[str, Any]:
        """Return the axis as spec data (grid forms expanded to their values)."""
        if not self.random:
            return {'values': self.values.tolist()}
        out: Dict[str, Any] = {self.kind: list(self.args)}
        if self.kind != 'uniform' and self.bounds != (-math.inf, math.inf):
            out['bounds'] = list(self.bounds)
        return out

    def draw(self, seed: int, start: int, stop: int) -> np.ndarray:
        """
        Return the random values of runs start .. stop - 1, shape (stop - start,).

        Run i takes uniform number i % DRAW_BLOCK of numpy's default generator
        seeded by (seed, CRC-32 of the axis name, i // DRAW_BLOCK), mapped by the
        inverse distribution function (truncated to the bounds), so its value
        depends on the seed, the axis name and i alone.
        """
        first, last = start // DRAW_BLOCK, (stop - 1) // DRAW_BLOCK
        key = zlib.crc32(self.name.encode('utf-8'))
        blocks = [np.random.default_rng([seed, key, b]).random(DRAW_BLOCK)
                  for b in range(first, last + 1)]
        u = np.concatenate(blocks)[start - first * DRAW_BLOCK:stop - first * DRAW_BLOCK]
        # random() gives k / 2**53, k = 0 .. 2**53 - 1: shift to the open interval (0, 1).
        u = u + 2.0 ** -54
        if self.kind == 'uniform':
            low, high = self.args
            return np.minimum(low + (high - low) * u, high)
        mean, std = self.args
        lo, hi = self.bounds
        if self.kind == 'lognormal':
            lo = math.log(lo) if lo > 0.0 else -math.inf
            hi = math.log(hi) if hi < math.inf else math.inf
        z = _truncated_normal(u, (lo - mean) / std, (hi - mean) / std)
        out = mean + std * z
        if self.kind == 'lognormal':
            out = np.exp(out)
        return np.clip(out, *self.bounds)


_STD_NORMAL = statistics.NormalDist()


def _lower_cdf(z: float) -> float:
    # Phi(z), accurate in the lower tail (where it is tiny); erfc keeps the digits.
    return 0.5 * math.erfc(-z / math.sqrt(2.0))


def normal_mass(z_lo: float, z_hi: float) -> float:
    """
    Return the standard normal probability of [z_lo, z_hi], accurate in either tail.

    :param z_lo: lower bound (may be -inf)
    :param z_hi: upper bound (may be inf)
    """
    if z_lo > 0.0:   # both in the upper tail: mirror, where the cdf keeps its digits
        z_lo, z_hi = -z_hi, -z_lo
    return _lower_cdf(z_hi) - _lower_cdf(z_lo)


def _truncated_normal(u: np.ndarray, z_lo: float, z_hi: float) -> np.ndarray:
    # Inverse transform sampling of the standard normal restricted to [z_lo, z_hi]:
    # one uniform per value (so a run's value is fixed by its uniform), computed
    # in the lower tail (mirrored when the bounds lie above the mean).
    flip = z_lo > 0.0
    if flip:
        z_lo, z_hi = -z_hi, -z_lo
    p_lo, p_hi = _lower_cdf(z_lo), _lower_cdf(z_hi)
    p = p_lo + (p_hi - p_lo) * u
    inv = _STD_NORMAL.inv_cdf
    tiny = math.ulp(0.0)
    z = np.array([inv(min(max(q, tiny), 1.0 - 2.0 ** -53)) for q in p.tolist()])
    z = np.clip(z, z_lo, z_hi)
    return -z if flip else z


def _parse_axis(name: Any, body: Any, input_spec: Mapping[str, Any]) -> Axis:
    field = f'axes.{name}'
    if not isinstance(name, str):
        raise SpecError(f'axes.{short_repr(name)}', 'axis names must be strings')
    _check_axis_name(name, input_spec)
    kinds = GRID_KINDS + RANDOM_KINDS
    if not isinstance(body, Mapping):
        raise SpecError(field, f'must be a mapping with one of {", ".join(kinds)}, '
                        f'got {_kind(body)}')
    given = [k for k in body if k in kinds]
    unknown = [k for k in body if k not in kinds and k != 'bounds']
    if unknown:
        raise SpecError(f'{field}.{unknown[0]}', 'unknown key; known: ' + ', '.join(kinds)
                        + ', bounds (with normal or lognormal)')
    if len(given) != 1:
        raise SpecError(field, f'needs exactly one of {", ".join(kinds)}, got '
                        f'{", ".join(given) or "none"}')
    kind = given[0]
    if 'bounds' in body and kind not in ('normal', 'lognormal'):
        raise SpecError(f'{field}.bounds', f'is for normal and lognormal only ({kind} '
                        'has its own range)')
    if kind in GRID_KINDS:
        return Axis(name, 'values', _grid_values(kind, body[kind], f'{field}.{kind}'))
    return _distribution(name, kind, body)


def _grid_values(kind: str, arg: Any, sub: str) -> np.ndarray:
    # The values of a values / linspace / logspace axis, shape (n,).
    if kind == 'values':
        if not isinstance(arg, (list, tuple)):
            raise SpecError(sub, f'must be a list of numbers, got {_kind(arg)}')
        if not arg:
            raise SpecError(sub, 'is empty: an axis needs at least one value')
        return np.array([_number(v, f'{sub}[{k}]') for k, v in enumerate(arg)])
    if not isinstance(arg, (list, tuple)) or len(arg) != 3:
        raise SpecError(sub, f'must be [start, stop, count], got {_kind(arg)}')
    start, stop = _number(arg[0], f'{sub}[0]'), _number(arg[1], f'{sub}[1]')
    count = arg[2]
    if isinstance(count, bool) or not isinstance(count, int):
        raise SpecError(f'{sub}[2]', f'the count must be an integer, got {_kind(count)}')
    if count < 1:
        raise SpecError(f'{sub}[2]', f'= {count} is empty: an axis needs at least one '
                        'value')
    if count > MAX_RUNS:
        raise SpecError(f'{sub}[2]', f'= {short_repr(count)} is more than {MAX_RUNS}')
    if kind == 'linspace':
        return np.linspace(start, stop, count)
    if not (start > 0.0 and stop > 0.0):
        raise SpecError(sub, f'start and stop must be > 0 (they are the end values, '
                        f'as numpy.geomspace), got [{start!r}, {stop!r}]')
    return np.geomspace(start, stop, count)


def _distribution(name: str, kind: str, body: Mapping) -> Axis:
    # A random axis: uniform [low, high), normal / lognormal (mean, spread) and bounds.
    field = f'axes.{name}'
    sub = f'{field}.{kind}'
    arg = body[kind]
    if not isinstance(arg, (list, tuple)) or len(arg) != 2:
        what = {'uniform': '[low, high]', 'normal': '[mean, std]',
                'lognormal': '[mean, sigma] of the logarithm'}[kind]
        raise SpecError(sub, f'must be {what}, got {_kind(arg)}')
    a, b = _number(arg[0], f'{sub}[0]'), _number(arg[1], f'{sub}[1]')
    if kind == 'uniform':
        if not a < b:
            raise SpecError(sub, f'impossible bounds [{a!r}, {b!r}]: low must be < high')
        return Axis(name, kind, args=(a, b), bounds=(a, b))
    if not b > 0.0:
        raise SpecError(f'{sub}[1]', f'= {b!r}: the spread must be > 0')
    lo, hi = _bounds(body.get('bounds', [-math.inf, math.inf]), f'{field}.bounds')
    if kind == 'lognormal':
        if not hi > 0.0:
            raise SpecError(f'{field}.bounds', f'impossible bounds [{lo!r}, {hi!r}]: a '
                            'lognormal value is > 0')
        lo = max(lo, 0.0)
        z = ((math.log(lo) if lo > 0.0 else -math.inf) - a) / b, (math.log(hi) - a) / b
    else:
        z = (lo - a) / b, (hi - a) / b
    mass = normal_mass(*z)
    if not mass >= MIN_MASS:
        raise SpecError(f'{field}.bounds', f'impossible bounds [{lo!r}, {hi!r}]: they hold '
                        f'a probability of {mass:.3g} of {kind}({a!r}, {b!r}) (at least '
                        f'{MIN_MASS:g} needed)')
    return Axis(name, kind, args=(a, b), bounds=(lo, hi))


def _bounds(bounds: Any, field: str) -> Tuple[float, float]:
    if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
        raise SpecError(field, f'must be [low, high], got {_kind(bounds)}')
    lo = _number(bounds[0], f'{field}[0]', finite=False)
    hi = _number(bounds[1], f'{field}[1]', finite=False)
    if not lo < hi:
        raise SpecError(field, f'impossible bounds [{lo!r}, {hi!r}]: low must be < high')
    return lo, hi


def input_axes(input_spec: Mapping[str, Any]) -> Tuple[str, ...]:
    """
    Return the input axes a scenario's input has (``input.ramp.rate.1``, ...).

    :param input_spec: the scenario's ``input_spec`` ({shape: its numbers})
    """
    (shape, args), = input_spec.items()
    keys = list(INPUT_AXES.get(shape, ()))
    if shape == 'rectangular':
        keys = [f'steps.{k}.{c}' for k in range(1, len(args['steps']) + 1)
                for c in STEP_COLUMNS]
    return tuple(f'input.{shape}.{key}' for key in keys)


def input_arguments(input_spec: Mapping[str, Any], changes: Mapping[str, float]
                    ) -> Dict[str, Any]:
    """
    Return the input's arguments with some numbers replaced by swept values.

    :param input_spec: the scenario's ``input_spec`` ({shape: its numbers})
    :param changes: {input axis name (:func:`input_axes`): value}
    :returns: the keyword arguments of the ``signals`` function of the shape
    """
    (shape, base), = input_spec.items()
    args = {k: ([list(r) for r in v] if k == 'steps' else list(v)
                if isinstance(v, (list, tuple)) else v) for k, v in base.items()}
    for name, value in changes.items():
        key = name.split('.', 2)[2]
        if key.startswith('steps.'):
            _, k, column = key.split('.')
            args['steps'][int(k) - 1][STEP_COLUMNS.index(column)] = value
        elif '.' in key:
            pair, k = key.split('.')
            args.setdefault(pair, [0.0, 0.0])[int(k) - 1] = value
        else:
            args[key] = value
    return args


def _check_axis_name(name: str, input_spec: Mapping[str, Any]) -> None:
    field = f'axes.{name}'
    if name in PARAMETER_NAMES:
        if name in FIXED_PARAMETERS:
            raise SpecError(field, 'cannot be swept: the runs of a chunk are one BatchDevices '
                            'stepped with the one time_step of the scenario, and T also sets '
                            'the steps per run, the reference path of max_error / rms_error '
                            "and the trajectories' time base; run one sweep per time step")
        return
    if name in ('initial.x', 'initial.y'):
        return
    if name.startswith('input.'):
        known = input_axes(input_spec)
        if name in known:
            return
        shape = next(iter(input_spec))
        if shape == 'csv':
            raise SpecError(field, 'cannot be swept: the csv input has no numbers in the '
                            'spec (they are in its file); to compare input files, run one '
                            'sweep per file, or give the table inline as a rectangular input, '
                            'whose steps.K.t, steps.K.v1, steps.K.v2 are axes')
        raise SpecError(field, f"unknown input axis: the scenario's input is {shape}; "
                        f'its axes are: {", ".join(known) or "none"}')
    raise SpecError(field, 'unknown parameter or axis; known: the CoreXYParams names ('
                    + ', '.join(n for n in PARAMETER_NAMES if n not in FIXED_PARAMETERS)
                    + "), initial.x, initial.y and input.SHAPE.KEY of the scenario's input")


class Plan:
    """
    A checked, expanded sweep: everything a worker needs to run any range of runs.

    Runs are numbered 0 .. ``runs`` - 1.  With ``combine: grid`` run
    ``i`` is grid point ``i // samples`` (the grid axes in the spec's order,
    the first varying slowest) and sample ``i % samples`` of the random
    axes; with ``zip`` run ``i`` takes value ``i`` of every axis.

    :ivar scenario: the base scenario (:class:`corexy_sim.offline.scenario.Scenario`)
    :ivar axes: the :class:`Axis` list, in the spec's order
    :ivar combine: ``grid`` or ``zip``
    :ivar samples: draws per grid point (1 without random axes)
    :ivar seed: the seed of the random axes
    :ivar metrics: the metric names, in order
    :ivar runs: how many runs
    :ivar steps: steps per run
    """

    def __init__(self, scen, axes: List[Axis], combine: str, samples: int, seed: int,
                 metrics: Sequence[str], max_runs: int, reference: str, description: str):
        self.scenario = scen
        self.axes = axes
        self.combine, self.samples, self.seed = combine, samples, seed
        self.metrics = tuple(metrics)
        self.max_runs = max_runs
        self.reference = reference
        self.description = description
        #: Runs whose decimated trajectory is kept (sorted), and every how many steps.
        self.trajectory_runs: Tuple[int, ...] = ()
        self.trajectory_every = 1
        self.grid_axes = [a for a in axes if not a.random]
        self.steps = runner.step_count(scen.duration, scen.params.time_step)
        if combine == 'grid':
            points = 1
            for a in self.grid_axes:
                points *= len(a.values)
            self.grid_shape = tuple(len(a.values) for a in self.grid_axes)
            self.runs = points * samples
        else:
            self.grid_shape = ()
            self.runs = len(self.grid_axes[0].values) if self.grid_axes else samples

    @property
    def axis_names(self) -> Tuple[str, ...]:
        """Axis names in the spec's order (the result table's first columns)."""
        return tuple(a.name for a in self.axes)

    def values(self, start: int, stop: int) -> Dict[str, np.ndarray]:
        """
        Return every axis's value for runs start .. stop - 1.

        :param start: first run index
        :param stop: one past the last
        :returns: {axis name: array of shape (stop - start,)}
        """
        idx = np.arange(start, stop, dtype=np.int64)
        out = {}
        if self.combine == 'grid':
            point = idx // self.samples
            # Row-major unravel: the last grid axis varies fastest.
            for k in range(len(self.grid_axes) - 1, -1, -1):
                a = self.grid_axes[k]
                out[a.name] = a.values[point % len(a.values)]
                point = point // len(a.values)
        else:
            for a in self.grid_axes:
                out[a.name] = a.values[idx]
        for a in self.axes:
            if a.random and stop > start:
                out[a.name] = a.draw(self.seed, start, stop)
            elif a.random:
                out[a.name] = np.zeros(0)
        return {a.name: out[a.name] for a in self.axes}

    def to_dict(self) -> Dict[str, Any]:
        """Return the expanded spec as plain data (written as DIR/spec.yaml)."""
        scen = self.scenario.to_dict()
        if not scen.get('description'):
            scen.pop('description', None)
        out = {
            'description': self.description,
            'scenario': scen,
            'axes': {a.name: a.to_dict() for a in self.axes},
            'combine': self.combine,
            'samples': self.samples,
            'seed': self.seed,
            'metrics': list(self.metrics),
            'max_runs': self.max_runs,
            'reference': self.reference,
        }
        if self.trajectory_runs:
            out['trajectories'] = {'runs': list(self.trajectory_runs),
                                   'every': self.trajectory_every}
        out.update(runs=self.runs, steps_per_run=self.steps)
        return out


def load(path: str) -> Plan:
    """
    Read and check a spec file.

    :param path: a YAML file; a relative ``scenario`` path is resolved against its folder
    :raises SpecError: on any problem, naming the field (``file`` if unreadable)
    """
    try:
        data = scenario_mod.read_yaml(path, 'sweep spec')
    except OSError as e:
        raise SpecError('file', f'{path}: cannot read the spec: {e.strerror}') from None
    except ValueError as e:
        raise SpecError('file', f'{path}: {e}') from None
    return from_dict(data, base_dir=os.path.dirname(os.path.abspath(path)))


def from_dict(data: Any, base_dir: str = '.') -> Plan:
    """
    Check spec data (the parsed YAML) and expand it.

    :param data: a mapping with the :data:`KEYS`
    :param base_dir: folder that a relative scenario or params_file path is resolved
        against
    :raises SpecError: naming the first invalid field
    """
    _check_top_level(data)
    base_params = _params_file(data.get('params_file'), base_dir)
    scen = _scenario(data['scenario'], base_dir, base_params)
    axes_data = data['axes']
    if not isinstance(axes_data, Mapping) or not axes_data:
        raise SpecError('axes', f'must be a non-empty mapping of axis names to values or '
                        f'distributions, got {_kind(axes_data)}')
    axes = [_parse_axis(name, body, scen.input_spec) for name, body in axes_data.items()]
    combine = data.get('combine', 'grid')
    if combine not in ('grid', 'zip'):
        raise SpecError('combine', f'= {short_repr(combine)} must be grid or zip')
    samples, seed = _samples_and_seed(data, axes, combine)
    metrics = _metrics(data, axes)
    max_runs = _integer(data.get('max_runs', MAX_RUNS), 'max_runs', 1, MAX_RUNS)
    reference = data.get('reference', 'base')
    if reference != 'base':
        raise SpecError('reference', f'= {short_repr(reference)}: only base (the run at the '
                        "scenario's own values) is supported")
    description = data.get('description', '') or ''
    if not isinstance(description, str):
        raise SpecError('description', f'must be a string, got {_kind(description)}')
    plan = Plan(scen, axes, combine, samples, seed, metrics, max_runs, reference, description)
    if data.get('trajectories') is not None:
        plan.trajectory_runs, plan.trajectory_every = _trajectories(data['trajectories'],
                                                                    plan.runs)
    if plan.runs > max_runs:
        raise SpecError('max_runs', f'the spec makes {plan.runs} runs, more than max_runs = '
                        f'{max_runs}' + (' (the limit of one sweep)' if 'max_runs' not in data
                                         else ''))
    return plan


def _check_top_level(data: Any) -> None:
    if not isinstance(data, Mapping):
        raise SpecError('(top level)', f'must be a mapping with keys {", ".join(KEYS)}, got '
                        f'{_kind(data)}')
    for key in data:
        if key not in KEYS and key not in ('runs', 'steps_per_run'):
            raise SpecError(str(key), 'unknown key; known: ' + ', '.join(KEYS))
    for key in ('scenario', 'axes'):
        if key not in data:
            raise SpecError(key, 'is required')


def _samples_and_seed(data: Mapping, axes: List[Axis], combine: str) -> Tuple[int, int]:
    random_axes = [a for a in axes if a.random]
    grid_axes = [a for a in axes if not a.random]
    if 'samples' in data:
        samples = _integer(data['samples'], 'samples', 1, MAX_RUNS)
        if not random_axes and combine == 'grid':
            raise SpecError('samples', 'needs a random axis (uniform, normal, lognormal): '
                            'without one every sample would be the same run')
    elif random_axes and not (combine == 'zip' and grid_axes):
        raise SpecError('samples', f'is required with the random axis {random_axes[0].name!r}'
                        ' (how many draws)')
    else:
        samples = 1
    if random_axes and 'seed' not in data:
        raise SpecError('seed', f'is required with the random axis {random_axes[0].name!r} '
                        '(the same seed gives the same draws)')
    seed = _integer(data.get('seed', 0), 'seed', 0, 2**63 - 1)
    if combine == 'zip' and grid_axes:
        lengths = {a.name: len(a.values) for a in grid_axes}
        if len(set(lengths.values())) != 1:
            raise SpecError('combine', 'zip needs axes of one length, got ' + ', '.join(
                f'{n}: {k}' for n, k in lengths.items()))
        if 'samples' in data and samples != len(grid_axes[0].values):
            raise SpecError('samples', f"= {samples} differs from the zipped axes' length "
                            f'{len(grid_axes[0].values)} (leave it out with zip)')
    return samples, seed


def _metrics(data: Mapping, axes: List[Axis]) -> List[str]:
    from corexy_sim.sweep.metrics import DEFAULT_METRICS, METRICS
    metrics = data.get('metrics', list(DEFAULT_METRICS))
    if not isinstance(metrics, (list, tuple)) or not metrics:
        raise SpecError('metrics', f'must be a non-empty list of names, got {_kind(metrics)}')
    for k, m in enumerate(metrics):
        if m not in METRICS:
            raise SpecError(f'metrics[{k}]', f'= {short_repr(m)} is unknown; known: '
                            + ', '.join(METRICS))
    if len(set(metrics)) != len(metrics):
        raise SpecError('metrics', 'names a metric twice')
    clash = set(metrics) & {a.name for a in axes} | set(metrics) & {'run', 'status', 'error'}
    if clash:
        raise SpecError('metrics', f'{sorted(clash)[0]!r} is also an axis or column name')
    return list(metrics)


def _params_file(value: Any, base_dir: str) -> Dict[str, Any]:
    # The physical parameters a node named corexy_sim (or the given node) gets from
    # a ROS 2 parameters file, by rcl's rule (the one reader, ros/params_file.py).
    if value is None:
        return {}
    from corexy_sim.errors import ParamsFileError
    from corexy_sim.ros import params_file
    from corexy_sim.ros.node_params import NODE_PARAMETERS
    field = 'params_file'
    if isinstance(value, str):
        value = {'path': value}
    if not isinstance(value, Mapping) or not isinstance(value.get('path'), str):
        raise SpecError(field, f'must be a file name or {{path: FILE, node: /NS/NAME}}, got '
                        f'{_kind(value)}')
    for key in value:
        if key not in ('path', 'node'):
            raise SpecError(f'{field}.{key}', 'unknown key; known: path, node')
    node = value.get('node', '/corexy_sim')
    if not isinstance(node, str):
        raise SpecError(f'{field}.node', f'must be a node name /NS/NAME, got {_kind(node)}')
    path = value['path']
    path = path if os.path.isabs(path) else os.path.join(base_dir, path)
    namespace, _, name = node.strip().rpartition('/')
    try:
        document = params_file.load_document(path)
        if not params_file.is_params_file(document):
            raise SpecError(field, f'{path}: not a ROS 2 parameters file (NODE: '
                            '{ros__parameters: {...}})')
        if not params_file.keys_for_node(document, name, namespace):
            raise SpecError(field, f'{path}: none of its entries reaches the node '
                            f'{params_file.full_name(name, namespace)} by the rule of rcl '
                            '(key an entry /** or the node, or give params_file.node)')
        values = params_file.parameters_for_node(document, name, namespace)
    except OSError as e:
        raise SpecError(field, f'{path}: cannot read: {e.strerror}') from None
    except (ParamsFileError, CoreXYError) as e:
        if isinstance(e, SpecError):
            raise
        raise SpecError(field, f'{path}: {e}') from None
    # The node's own settings (solver, timer_period, ...) are not physical: skipped.
    return {k: v for k, v in values.items() if k in PARAMETER_NAMES
            or (k not in NODE_PARAMETERS and k not in ('use_sim_time', 'qos_overrides'))}


def _scenario(value: Any, base_dir: str, base_params: Mapping[str, Any]):
    # The scenario, its parameters over those of the params file (the spec wins).
    source = None
    try:
        if isinstance(value, str):
            source = value if os.path.isabs(value) else os.path.join(base_dir, value)
            try:
                value = scenario_mod.read_yaml(source, 'scenario')
            except OSError as e:
                raise scenario_mod.ScenarioError('file', f'cannot read scenario: '
                                                 f'{e.strerror}', source) from None
            except ValueError as e:
                raise scenario_mod.ScenarioError('file', str(e), source) from None
            base_dir = os.path.dirname(os.path.abspath(source))
        if isinstance(value, Mapping):
            if base_params:
                given = value.get('parameters') or {}
                if isinstance(given, Mapping):
                    value = dict(value, parameters={**base_params, **given})
            return scenario_mod.from_dict(value, base_dir=base_dir, source=source)
    except scenario_mod.ScenarioError as e:
        raise SpecError(f'scenario.{e.field}', str(e)) from None
    raise SpecError('scenario', f'must be a scenario file name or an inline mapping, got '
                    f'{_kind(value)}')


def _trajectories(value: Any, runs: int) -> Tuple[Tuple[int, ...], int]:
    field = 'trajectories'
    if not isinstance(value, Mapping):
        raise SpecError(field, f'must be a mapping {{runs: [...], every: N}}, got {_kind(value)}')
    for key in value:
        if key not in ('runs', 'every'):
            raise SpecError(f'{field}.{key}', 'unknown key; known: runs, every')
    chosen = value.get('runs')
    if not isinstance(chosen, (list, tuple)) or not chosen:
        raise SpecError(f'{field}.runs', f'must be a non-empty list of run indices, got '
                        f'{_kind(chosen)}')
    if len(chosen) > MAX_TRAJECTORIES:
        raise SpecError(f'{field}.runs', f'lists {len(chosen)} runs: at most '
                        f'{MAX_TRAJECTORIES} (the trajectories go through the client)')
    picked = sorted({_integer(r, f'{field}.runs[{k}]', 0, runs - 1)
                     for k, r in enumerate(chosen)})
    every = _integer(value.get('every', 1), f'{field}.every', 1, 2**31)
    return tuple(picked), every
