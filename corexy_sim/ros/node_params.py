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
The node's ROS parameters as one spec table, without rclpy.

The physical parameters are :data:`corexy_sim.model.params.PARAMETER_NAMES`
(validated together by :class:`~corexy_sim.model.params.CoreXYParams`); this
module adds the node's own in :data:`NODE_PARAMETERS`.  Each
:class:`NodeParameter` says everything the node needs: default (and so the
type), description and units, read-only or when a change takes effect, the
range, an extra rule, and the callable that applies a change at run time.  The node
declares, validates (:func:`validate`) and applies parameters from this table
alone; the shipped config/corexy_sim.yaml and the README's table
(:func:`markdown_table`) are checked against it.

The sensor parameters are the fields of
:class:`~corexy_sim.model.measurement.MeasurementParams`: adding one is a field
there, a spec here and a line in the YAML.
"""

import math
from typing import Any, Callable, Dict, NamedTuple, Optional, Tuple

from corexy_sim.errors import CoreXYError, ParameterError, SettingError
from corexy_sim.model.params import PARAMETER_NAMES, PARAMETER_UNITS
from corexy_sim.ros.realtime import CommandGuard, StepSchedule
from corexy_sim.solvers import DEFAULT_SOLVER, SOLVERS

#: Where a user reads about the parameters (``ros2 param describe`` points here).
README_NODE = 'README, section "The ROS 2 device node"'
README_CORE = 'README, section "Parameters"'


class NodeParameter(NamedTuple):
    """
    One node parameter.

    :param default: the default; its type is the parameter's (float parameters
        take integers too: ``ros2 param set ... 2``)
    :param description: what it does, for ``ros2 param describe`` and the README
    :param read_only: fixed at start
    :param limits: inclusive (low, high) of a FloatingPointRange / IntegerRange, or None
    :param effect: when a change takes effect: ``now``, ``reset`` (on ``~/reset``)
        or ``start`` (read-only)
    :param units: e.g. ``s``; '' for none
    :param check: an extra rule: called with the value, raises a
        :class:`~corexy_sim.errors.CoreXYError` whose ``rule`` says what is wrong
    :param apply: ``apply(node, value)`` applies an accepted value while
        running (called with the node's lock held, e.g. :func:`on_schedule` of
        ``StepSchedule.set_real_time_factor``); None if the node reads the value
        when it needs it (on ``~/reset``, per ``~/step`` call, or at start)
    """

    default: Any
    description: str
    read_only: bool = False
    limits: Optional[Tuple[float, float]] = None
    effect: str = 'now'
    units: str = ''
    check: Optional[Callable[[Any], None]] = None
    apply: Optional[Callable[[Any, Any], None]] = None

    def describe(self) -> str:
        """Return the ``ros2 param describe`` text: description, units and where to read on."""
        units = f' [{self.units}]' if self.units else ''
        return f'{self.description}{units} ({README_NODE})'


def describe_core(name: str) -> str:
    """Return the ``ros2 param describe`` text of a physical parameter."""
    return f'{name} [{PARAMETER_UNITS[name]}], physical parameter ({README_CORE})'


#: Core parameters fixed at start: time_step is the stepping grid of the stepper.
#: Every other physical parameter may change while running (the device takes
#: any validated set; the state carries on).
READ_ONLY_CORE = ('time_step',)

#: Ranges where a physical bound is obvious; CoreXYParams validates the rest
#: (> 0, kinetic <= static, min < max, ...) and gives the reason.
CORE_RANGES: Dict[str, Tuple[Tuple[float, float], ...]] = {
    name: ((0.0, 10.0),) for name in PARAMETER_NAMES if name.startswith('mu_')}
CORE_RANGES.update(belt_tension_1=((0.0, 1.0e4),), belt_tension_2=((0.0, 1.0e4),))


Apply = Callable[[Any, Any], None]


def on_schedule(setter: Callable[[StepSchedule, Any], None]) -> Apply:
    """Return an ``apply(node, value)`` calling a StepSchedule setter on ``node.schedule``."""
    def apply(node: Any, value: Any) -> None:
        setter(node.schedule, value)
    apply.__doc__ = f'Apply with StepSchedule.{setter.__name__} on node.schedule.'
    return apply


def on_guard(setter: Callable[[CommandGuard, Any], None]) -> Apply:
    """Return an ``apply(node, value)`` calling a CommandGuard setter on ``node.guard``."""
    def apply(node: Any, value: Any) -> None:
        setter(node.guard, value)
    apply.__doc__ = f'Apply with CommandGuard.{setter.__name__} on node.guard.'
    return apply


def _set_publish_clock(node: Any, value: bool) -> None:
    node.set_publish_clock(value)


def _set_hardware_states_rate(node: Any, value: float) -> None:
    node.set_hardware_states_rate(value)


def _check_solver(value: str) -> None:
    if value not in SOLVERS:
        raise SettingError('solver', value, f'must be one of {tuple(SOLVERS)}')


def _check_finite(value: float) -> None:
    if not math.isfinite(value):
        raise SettingError('value', value, 'must be finite')


NODE_PARAMETERS: Dict[str, NodeParameter] = {
    'solver': NodeParameter(
        DEFAULT_SOLVER, "'zoh' (each step in closed form, exact in time), 'exact' "
        "(velocity-level, exact stick) or 'article' (AB2, the article's method)",
        effect='reset', check=_check_solver),
    'timer_period': NodeParameter(
        0.004, 'period of the stepping loop; each tick advances every due step',
        read_only=True, limits=(0.0001, 0.1), effect='start', units='s'),
    'real_time_factor': NodeParameter(
        1.0, 'sim seconds per wall second', limits=(0.001, 1000.0), units='1',
        check=StepSchedule.check_real_time_factor,
        apply=on_schedule(StepSchedule.set_real_time_factor)),
    'max_catch_up_steps': NodeParameter(
        1000, 'most steps one tick advances; the excess is dropped and counted',
        limits=(1, 100000), units='steps', check=StepSchedule.check_max_catch_up_steps,
        apply=on_schedule(StepSchedule.set_max_catch_up_steps)),
    'lockstep': NodeParameter(
        False, 'advance only on ~/step requests (deterministic controller tests)',
        apply=on_schedule(StepSchedule.set_lockstep)),
    'lockstep_steps': NodeParameter(
        1, 'steps of one control period: what a ~/step call (and, with step_on_command, '
        'each command) advances', limits=(1, 100000), units='steps',
        apply=on_schedule(StepSchedule.set_lockstep_steps)),
    'step_on_command': NodeParameter(
        False, 'in lockstep, every accepted command advances lockstep_steps steps before the '
        'next command is read: a controller that answers each state gets bit-identical runs',
        apply=on_schedule(StepSchedule.set_step_on_command)),
    'as_fast_as_possible': NodeParameter(
        False, 'step as fast as the loop can, ignoring the clock and real_time_factor: '
        'nothing is dropped, sim time (and /clock with publish_clock) runs ahead of wall time',
        apply=on_schedule(StepSchedule.set_as_fast_as_possible)),
    'reset_time': NodeParameter(
        False, '~/reset also sets sim time back to 0 (/clock jumps back); false: the state is '
        'reset and sim time runs on'),
    'command_timeout': NodeParameter(
        0.5, 'command watchdog: no good command for this long gives 0 V; 0 disables; '
        'counts sim time where the clock does not drive the steps (lockstep, paused '
        'stepping, as_fast_as_possible)', limits=(0.0, 3600.0), units='s',
        check=CommandGuard.check_command_timeout,
        apply=on_guard(CommandGuard.set_command_timeout)),
    'publish_clock': NodeParameter(False, 'publish sim time on /clock every step',
                                   apply=_set_publish_clock),
    'frame_id': NodeParameter(
        'corexy_base', 'frame of pose, twist and markers', read_only=True, effect='start'),
    'joint_commands_topic': NodeParameter(
        'joint_commands', 'topic of the sensor_msgs/JointState commands (effort = motor '
        'voltage [V] by joint name; the joint_commands_topic of JointStateTopicSystem)',
        read_only=True, effect='start'),
    'joint_states_topic': NodeParameter(
        'joint_states', 'topic of the sensor_msgs/JointState output (motors and axes; '
        'the joint_states_topic of JointStateTopicSystem)', read_only=True, effect='start'),
    'hardware_states_rate': NodeParameter(
        0.0, 'rate of the hardware_states_topic JointState (the joint_states message, for '
        "a ros2_control hardware interface): set it to the controller manager's update_rate "
        'so that ros2_control_node is woken once per control cycle, not every step; the '
        'newest state of the first tick reaching each multiple of 1/rate of sim time is '
        'published; 0 disables', limits=(0.0, 100000.0), units='Hz', check=_check_finite,
        apply=_set_hardware_states_rate),
    'hardware_states_topic': NodeParameter(
        'hardware_joint_states', 'topic of the hardware_states_rate JointState (the '
        'joint_states_topic of JointStateTopicSystem under the control launch)',
        read_only=True, effect='start'),
    'initial_x': NodeParameter(0.0, 'collar x at start and after ~/reset', effect='reset',
                               units='m', check=_check_finite),
    'initial_y': NodeParameter(0.0, 'collar y at start and after ~/reset', effect='reset',
                               units='m', check=_check_finite),
    'diagnostics_period': NodeParameter(
        1.0, 'period of /diagnostics', read_only=True, limits=(0.01, 60.0), effect='start',
        units='s'),
    'marker_period': NodeParameter(
        1.0 / 30.0, 'period of the RViz markers; 0 disables', read_only=True,
        limits=(0.0, 10.0), effect='start', units='s'),
    # Scheduling (corexy_sim.ros.scheduling), applied once before the stepping thread starts.
    'thread_priority': NodeParameter(
        0, "SCHED_FIFO priority of every thread of the node's process (as controller_manager's "
        'thread_priority): the stepping thread and the middleware take commands and step on '
        'time however busy the machine; when not permitted a warning is logged and the node '
        'runs with normal scheduling; 0: normal scheduling; not with as_fast_as_possible',
        read_only=True, limits=(0, 99), effect='start'),
    'switch_interval': NodeParameter(
        0.0, "Python's GIL switch interval (sys.setswitchinterval) for the node's process: "
        'how long the stepping thread may wait for the executor thread to hand over the GIL; '
        "0: Python's (5 ms)", read_only=True, limits=(0.0, 0.1), effect='start', units='s',
        check=_check_finite),
    # The sensor model of the published state: the fields of MeasurementParams.
    'encoder_counts': NodeParameter(
        0, 'motor encoder counts per revolution: joint_states angles are quantized and the '
        'pose is computed from them; 0 disables', read_only=True, limits=(0, 10000000),
        effect='start', units='counts/rev'),
    'position_noise': NodeParameter(
        0.0, 'standard deviation of the Gaussian noise on the published collar position',
        read_only=True, limits=(0.0, 1.0), effect='start', units='m'),
    'velocity_noise': NodeParameter(
        0.0, 'standard deviation of the Gaussian noise on the published collar velocity',
        read_only=True, limits=(0.0, 10.0), effect='start', units='m/s'),
    'current_noise': NodeParameter(
        0.0, 'standard deviation of the noise on motor_currents',
        read_only=True, limits=(0.0, 100.0), effect='start', units='A'),
    'noise_seed': NodeParameter(
        0, 'seed of the noise generator: the same seed gives the same noise', read_only=True,
        limits=(0, 2147483647), effect='start'),
}


def is_float(spec: NodeParameter) -> bool:
    """Return True for a double parameter (declared with dynamic typing to take ints)."""
    return isinstance(spec.default, float)


def validate(name: str, value: Any) -> Any:
    """
    Check a node parameter's value against its spec; return it as the node uses it.

    Doubles accept integers (returned as float); NaN, a value outside the spec's
    limits and a value breaking its rule are refused.

    :param name: a key of :data:`NODE_PARAMETERS`
    :param value: the value as rclpy gives it
    :raises ParameterError: with the name, the value and the rule broken
    """
    spec = NODE_PARAMETERS[name]
    if is_float(spec):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(name, value, 'must be a number')
        value = float(value)
        if math.isnan(value):
            raise ParameterError(name, value, 'must be a number, not NaN')
    elif type(value) is not type(spec.default):
        raise ParameterError(name, value, f'must be a {type(spec.default).__name__}')
    if spec.limits is not None:
        low, high = spec.limits
        if not low <= value <= high:
            raise ParameterError(name, value, f'must lie in [{low!r}, {high!r}]')
    if spec.check is not None:
        try:
            spec.check(value)
        except CoreXYError as error:
            # Every check names its rule as a field (corexy_sim.errors); say it of this name.
            raise ParameterError(name, value, error.rule or str(error)) from None
    return value


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return f'`{value}`'
    if isinstance(value, float):
        text = f'{value:.6g}'
        return text if any(c in text for c in '.einf') else text + '.0'
    return str(value)


_EFFECT = {'now': 'at run time', 'reset': 'on `~/reset`', 'start': 'read-only'}
_TYPE = {bool: 'bool', int: 'int', float: 'double', str: 'string'}


def markdown_table() -> str:
    """Return the README's node parameter table (Markdown, one row per parameter)."""
    rows = ['| name | type | default | units | change | what |', '|---|---|---|---|---|---|']
    for name, spec in NODE_PARAMETERS.items():
        what = spec.description
        if spec.limits is not None:
            what += f'; range [{_cell(spec.limits[0])}, {_cell(spec.limits[1])}]'
        rows.append(f'| `{name}` | {_TYPE[type(spec.default)]} | {_cell(spec.default)} '
                    f'| {spec.units} | {_EFFECT[spec.effect]} | {what} |')
    return '\n'.join(rows) + '\n'
