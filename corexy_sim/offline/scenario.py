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
Scenario files: what to run offline, in YAML.

A scenario names a duration, a solver, parameters, the initial position and an
input signal::

    duration: 4.0            # [s]
    solver: exact            # exact | article
    parameters:              # any CoreXYParams names, SI units
      belt_tension_1: 1.0
      belt_tension_2: 1.0
    initial: {x: 0.0, y: 0.0}   # [m]
    measurement:             # optional: the node's sensor parameters, same names
      encoder_counts: 4096   # counts/rev (0: exact angles)
      position_noise: 2.0e-5 # [m], also velocity_noise [m/s], current_noise [A]
      noise_seed: 1
    input:                   # exactly one of:
      circle: {amplitude: 2.0, frequency: 0.5, phase: 0.0}   # [V], [Hz], [rad]
      # csv: inputs.csv              (columns t,v1,v2; relative to this file)
      # constant: {v1: 1.0, v2: 0.0}
      # rectangular: {steps: [[0.0, 3.0, 0.0], [1.0, 0.0, 3.0]]}   # [t_start, v1, v2]
      # ramp: {rate: [1.0, 0.0], start: 0.0, offset: [0.0, 0.0]}   # [V/s], [s], [V]

The ``measurement`` section applies the sensor model of
:mod:`corexy_sim.model.measurement` (the node's ``encoder_counts``,
``position_noise``, ``velocity_noise``, ``current_noise``, ``noise_seed``) to the
measured values that the CSV and the bag hold (position, velocity, current, the
motor angles); the applied voltages and the dead-zone status stay exact.

Every mistake is a :class:`ScenarioError` naming the field (``input.circle.frequency``).
PyYAML is needed only to read files (:func:`load`); :func:`from_dict` takes plain data.
"""

import dataclasses
import math
import os
import types
from typing import Any, Dict, Mapping, Optional

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import CoreXYError
from corexy_sim.errors import InputError
from corexy_sim.errors import ParameterError
from corexy_sim.errors import require
from corexy_sim.errors import short_repr
from corexy_sim.model.dynamics import DERIVED_RANGE, input_gain
from corexy_sim.model.measurement import MeasurementParams
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline import runner
from corexy_sim.offline import signals
from corexy_sim.solvers import DEFAULT_SOLVER, SOLVERS

#: Top-level keys of a scenario, and whether each is required.
KEYS = {'duration': True, 'solver': False, 'parameters': False, 'initial': False,
        'input': True, 'description': False, 'measurement': False}
#: Input shapes and their keys (required ones first); ``csv`` takes a file name.
SHAPES = {
    'csv': None,
    'constant': (('v1', 'v2'), ()),
    'rectangular': (('steps',), ()),
    'ramp': (('rate',), ('start', 'offset')),
    'circle': (('amplitude', 'frequency'), ('phase',)),
}


class ScenarioError(CoreXYError):
    """
    A scenario is invalid (``name`` is the field, ``rule`` the message).

    :param field: dotted name of the offending field, e.g. ``input.circle.amplitude``
    :param message: what is wrong with it
    :param source: the scenario file, if any
    """

    def __init__(self, field: str, message: str, source: Optional[str] = None):
        self.field = self.name = field
        self.rule = message
        self.source = source
        where = f'{source}: ' if source else ''
        super().__init__(f'{where}field {field!r}: {message}')


class Scenario:
    """
    A validated scenario, ready to run.

    :ivar duration: simulated time [s]
    :ivar solver: a name of :data:`corexy_sim.solvers.SOLVERS` (``'zoh'``, ``'exact'``,
        ``'article'``)
    :ivar params: the full :class:`~corexy_sim.model.params.CoreXYParams`
    :ivar x0: initial collar x [m]
    :ivar y0: initial collar y [m]
    :ivar signal: the input, a :class:`corexy_sim.offline.signals.Signal`
    :ivar input_spec: the ``input`` mapping as given (csv path made absolute)
    :ivar description: free text
    :ivar source: the file it came from, or None
    :ivar measurement: the sensor model of the measured outputs
        (:class:`~corexy_sim.model.measurement.MeasurementParams`; all zero: exact)
    """

    def __init__(self, duration: float, solver: str, params: CoreXYParams, x0: float,
                 y0: float, signal: signals.Signal, input_spec: Dict[str, Any],
                 description: str = '', source: Optional[str] = None,
                 measurement: MeasurementParams = MeasurementParams()):
        self.duration = duration
        self.solver = solver
        self.params = params
        self.x0, self.y0 = x0, y0
        self.signal = signal
        self.input_spec = input_spec
        self.description = description
        self.source = source
        self.measurement = measurement

    def device(self) -> CoreXYDevice:
        """Return a new device in the scenario's initial state."""
        return CoreXYDevice(self.params, solver=self.solver, x=self.x0, y=self.y0)

    def to_dict(self) -> Dict[str, Any]:
        """Return the scenario as plain data with every parameter spelled out."""
        data = {
            'description': self.description,
            'duration': self.duration,
            'solver': self.solver,
            'parameters': self.params.to_dict(),
            'initial': {'x': self.x0, 'y': self.y0},
            'input': self.input_spec,
        }
        if not self.measurement.ideal:
            data['measurement'] = dataclasses.asdict(self.measurement)
        return data


def require_yaml() -> types.ModuleType:
    """Return the ``yaml`` module, or raise :class:`~corexy_sim.errors.MissingExtra`."""
    return require('yaml', 'reading YAML files')


#: The largest YAML file read [bytes]: a scenario or parameter file is a few
#: hundred bytes; this bounds the memory a wrong file (a log, /dev/zero) takes.
MAX_YAML_BYTES = 1 << 20


def _strict_loader(yaml: types.ModuleType) -> type:
    # SafeLoader that refuses what safe_load lets through silently or with a
    # traceback: a repeated key (the last one would win), an integer Python
    # cannot convert (over 4300 digits).
    class StrictLoader(yaml.SafeLoader):

        def construct_mapping(self, node, deep=False):
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                try:
                    repeated = key in seen
                    seen.add(key)
                except TypeError:   # unhashable: the base class says so
                    break
                if repeated:
                    raise yaml.constructor.ConstructorError(
                        'while reading a mapping', node.start_mark,
                        f'found the key {short_repr(key)} twice (the first value would be '
                        'ignored)', key_node.start_mark)
            return super().construct_mapping(node, deep=deep)

        def construct_yaml_int(self, node):
            try:
                return super().construct_yaml_int(node)
            except ValueError:
                raise yaml.constructor.ConstructorError(
                    None, None, f'the integer of {len(node.value)} characters is too large '
                    '(|value| <= 1.8e308)', node.start_mark) from None

    StrictLoader.add_constructor('tag:yaml.org,2002:int', StrictLoader.construct_yaml_int)
    return StrictLoader


def read_yaml(path: str, what: str) -> Any:
    """
    Read a YAML file as UTF-8 text.

    At most :data:`MAX_YAML_BYTES` are read; a key given twice in a mapping is
    an error (YAML 1.2 requires unique keys; PyYAML would keep the last).

    :param path: the file
    :param what: what it is, for messages (``'scenario'``)
    :returns: the parsed data
    :raises OSError: if it cannot be read
    :raises CoreXYError: if it is not UTF-8 text, too large, or not valid YAML (the
        message says where)
    """
    yaml = require_yaml()
    with open(path, 'rb') as f:
        raw = f.read(MAX_YAML_BYTES + 1)
    if len(raw) > MAX_YAML_BYTES:
        raise CoreXYError(f'the {what} is larger than {MAX_YAML_BYTES >> 20} MB: not a '
                          f'{what} file')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as e:
        line = raw[:e.start].count(b'\n') + 1
        raise CoreXYError(f'the {what} is not UTF-8 text (byte {raw[e.start]:#04x} on line '
                          f'{line})') from None
    try:
        return yaml.load(text, Loader=_strict_loader(yaml))
    except yaml.YAMLError as e:
        raise CoreXYError(f'not valid YAML: {e}') from None
    except RecursionError:
        raise CoreXYError('not valid YAML here: nested too deeply') from None


def load(path: str) -> Scenario:
    """
    Read and validate a scenario file.

    :param path: a YAML file; a relative ``input.csv`` is resolved against its folder
    :raises ScenarioError: on any problem, naming the field (``file`` if unreadable)
    """
    try:
        data = read_yaml(path, 'scenario')
    except OSError as e:
        raise ScenarioError('file', f'cannot read scenario: {e.strerror}', path) from None
    except ValueError as e:
        raise ScenarioError('file', str(e), path) from None
    return from_dict(data, base_dir=os.path.dirname(os.path.abspath(path)), source=path)


def from_dict(data: Any, base_dir: str = '.', source: Optional[str] = None) -> Scenario:
    """
    Validate scenario data (the parsed YAML).

    :param data: a mapping with the :data:`KEYS`
    :param base_dir: folder that a relative csv path is resolved against
    :param source: file name for error messages
    :raises ScenarioError: naming the first invalid field
    """
    def fail(field, message):
        return ScenarioError(str(field), message, source)

    if not isinstance(data, Mapping):
        raise fail('(top level)', f'must be a mapping with keys {", ".join(KEYS)}, '
                   f'got {_kind(data)}')
    _check_keys(data, '', KEYS, [key for key, required in KEYS.items() if required], fail)
    duration = _number(data['duration'], 'duration', fail)
    if not duration > 0.0:
        raise fail('duration', f'= {duration!r} must be > 0 [s]')
    solver = _solver(data.get('solver', DEFAULT_SOLVER), fail)
    description = _description(data.get('description', ''), fail)
    params = _parameters(data.get('parameters', {}), fail)
    try:
        runner.step_count(duration, params.time_step)
    except InputError as e:
        raise fail('duration', f'= {duration!r} is invalid: {e.rule}') from None
    x0, y0 = _initial(data.get('initial', {}), fail)
    try:
        CoreXYDevice(params, solver=solver, x=x0, y=y0)
    except ParameterError as e:  # the solver's own rule (its stable time step)
        raise fail(f'parameters.{e.name}',
                   f'= {short_repr(e.value)} is invalid: {e.rule}') from None
    except InputError as e:
        field = 'initial.x' if e.name == 'initial x' else 'initial.y'
        raise fail(field, str(e)) from None
    signal, spec = _input(data['input'], base_dir, fail)
    _check_input_range(signal, spec, duration, params, fail)
    measurement = _measurement(data.get('measurement', {}), fail)
    return Scenario(duration, solver, params, x0, y0, signal, spec, description, source,
                    measurement)


def _measurement(values: Any, fail) -> MeasurementParams:
    # The node's sensor parameters, by the same names, limits and rules
    # (corexy_sim.ros.node_params), so a scenario and a params file mean the same.
    from corexy_sim.ros.node_params import validate
    if values is None:
        values = {}
    names = [f.name for f in dataclasses.fields(MeasurementParams)]
    if not isinstance(values, Mapping):
        raise fail('measurement', f'must be a mapping with keys {", ".join(names)}, '
                   f'got {_kind(values)}')
    clean = {}
    for name, value in values.items():
        if name not in names:
            raise fail(f'measurement.{name}', 'unknown key; known: ' + ', '.join(names))
        try:
            clean[name] = validate(name, value)
        except ParameterError as e:
            raise fail(f'measurement.{name}', f'= {short_repr(value)} is invalid: '
                       f'{e.rule}') from None
    return MeasurementParams(**clean)


def _check_keys(mapping: Mapping, prefix: str, known, required, fail) -> None:
    # Unknown keys first (a typo), then the missing ones; the field names the key.
    for key in mapping:
        if key not in known:
            raise fail(f'{prefix}{key}', 'unknown key; known: ' + ', '.join(known))
    for key in required:
        if key not in mapping:
            raise fail(f'{prefix}{key}', 'is required')


def _solver(solver: Any, fail) -> str:
    if not isinstance(solver, str):
        raise fail('solver', f'must be a string ({" or ".join(SOLVERS)}), got {_kind(solver)}')
    if solver not in SOLVERS:
        raise fail('solver', f'= {solver!r} is unknown; must be one of: {", ".join(SOLVERS)}')
    return solver


def _description(description: Any, fail) -> str:
    if description is None:
        return ''
    if not isinstance(description, str):
        raise fail('description', f'must be a string, got {_kind(description)}')
    return description


def _check_input_range(signal, spec, duration: float, params: CoreXYParams, fail) -> None:
    # Before the run, not part-way: the input must stay finite over the whole
    # duration, and unsaturated (supply_voltage = inf) it must not push the
    # torque B v out of the range every step is safe in.
    field = 'input.' + next(iter(spec))
    t_peak, peak = signal.peak(duration)
    if not math.isfinite(peak):
        raise fail(field, f'reaches |v| = {peak!r} V at t = {t_peak!r} s: the voltages must '
                   f'stay finite over the duration ({duration!r} s)')
    torque = 2.0 * input_gain(params) * min(peak, params.supply_voltage)
    if not torque <= DERIVED_RANGE[1]:
        raise fail(field, f'reaches |v| = {peak!r} V at t = {t_peak!r} s: the input torque '
                   f'2 (Kt/R) |v| = {torque!r} N m must be at most {DERIVED_RANGE[1]:g} so '
                   'that every step stays finite (parameters.supply_voltage = '
                   f'{params.supply_voltage!r} does not limit it)')


def _kind(value: Any) -> str:
    if value is None:
        return 'nothing (null)'
    return f'{type(value).__name__} {short_repr(value)}'


def _number(value: Any, field: str, fail) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(field, f'must be a number, got {_kind(value)}')
    try:
        number = float(value)
    except OverflowError:
        raise fail(field, f'= {short_repr(value)} is too large for a float '
                   '(|value| <= 1.8e308)') from None
    if not math.isfinite(number):
        raise fail(field, f'= {value!r} must be finite')
    return number


def _parameters(values: Any, fail) -> CoreXYParams:
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise fail('parameters', f'must be a mapping of parameter names to numbers, '
                   f'got {_kind(values)}')
    for name, value in values.items():
        # YAML reads 1e-3 (no dot) as a string; CoreXYParams would accept it, but a
        # scenario should say what it means.  Infinity is .inf in YAML.
        if isinstance(value, str):
            raise fail(f'parameters.{name}', f'must be a number, got {_kind(value)} '
                       '(YAML: write 1.0e-3, not 1e-3; .inf for infinity)')
    try:
        return CoreXYParams.from_dict(values)
    except ParameterError as e:
        raise fail(f'parameters.{e.name}',
                   f'= {short_repr(e.value)} is invalid: {e.rule}') from None


def _initial(values: Any, fail):
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise fail('initial', f'must be a mapping {{x: ..., y: ...}} [m], got {_kind(values)}')
    for key in values:
        if key not in ('x', 'y'):
            raise fail(f'initial.{key}', 'unknown key; known: x, y')
    return (_number(values.get('x', 0.0), 'initial.x', fail),
            _number(values.get('y', 0.0), 'initial.y', fail))


def _input(spec: Any, base_dir: str, fail):
    shapes = ', '.join(SHAPES)
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise fail('input', f'must be a mapping with exactly one of: {shapes}; '
                   f'got {_kind(spec)}')
    (shape, args), = spec.items()
    if shape not in SHAPES:
        raise fail(f'input.{shape}', f'unknown input shape; known: {shapes}')
    field = f'input.{shape}'
    if shape == 'csv':
        return _csv_input(args, field, base_dir, fail)
    required, optional = SHAPES[shape]
    if not isinstance(args, Mapping):
        raise fail(field, f'must be a mapping with keys {", ".join(required + optional)}, '
                   f'got {_kind(args)}')
    _check_keys(args, f'{field}.', required + optional, required, fail)
    clean = _shape_arguments(args, field, fail)
    try:
        signal = getattr(signals, shape)(**clean)
    except signals.SignalError as e:
        raise fail(field, str(e)) from None
    return signal, {shape: clean}


def _csv_input(args: Any, field: str, base_dir: str, fail):
    if not isinstance(args, str) or not args:
        raise fail(field, f'must be a file name (columns t,v1,v2), got {_kind(args)}')
    path = args if os.path.isabs(args) else os.path.join(base_dir, args)
    path = os.path.normpath(path)
    if not os.path.isfile(path):
        raise fail(field, f'file not found: {path}')
    try:
        return signals.from_csv(path), {'csv': path}
    except (OSError, signals.SignalError) as e:
        raise fail(field, str(e)) from None


def _shape_arguments(args: Mapping, field: str, fail) -> Dict[str, Any]:
    # The numbers of an input shape, each checked under its own field name.
    clean = {}
    for key, value in args.items():
        sub = f'{field}.{key}'
        if key == 'steps':
            clean[key] = _steps(value, sub, fail)
        elif key in ('rate', 'offset'):
            if not isinstance(value, (list, tuple)) or len(value) != 2:
                raise fail(sub, f'must be a pair [motor 1, motor 2], got {_kind(value)}')
            clean[key] = [_number(v, f'{sub}[{k}]', fail) for k, v in enumerate(value)]
        else:
            clean[key] = _number(value, sub, fail)
    return clean


def _steps(value: Any, field: str, fail):
    if not isinstance(value, (list, tuple)) or not value:
        raise fail(field, f'must be a non-empty list of [t_start, v1, v2], got {_kind(value)}')
    rows = []
    for k, row in enumerate(value):
        if not isinstance(row, (list, tuple)) or len(row) != 3:
            raise fail(f'{field}[{k}]', f'must be [t_start, v1, v2], got {_kind(row)}')
        rows.append([_number(v, f'{field}[{k}][{j}]', fail) for j, v in enumerate(row)])
    return rows
