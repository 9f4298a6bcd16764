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
The ROS 2 device node ``corexy_sim``: the virtual CoreXY machine at 1 kHz.

The node is thin: :mod:`corexy_sim.ros.realtime` decides how many fixed steps
each tick advances (:class:`~corexy_sim.ros.realtime.StepSchedule`) and guards
the command (:class:`~corexy_sim.ros.realtime.CommandGuard`),
:mod:`corexy_sim.ros.codecs` serializes the per-step messages (published as
bytes), :mod:`corexy_sim.ros.command_cdr` decodes the commands (taken as bytes
by the stepping thread), and this module wires them to rclpy (parameters, the
stepping thread, topics, services).  Every path that steps (the stepping
loop, ``step_on_command``, ``~/step``, StepSimulation, SimulateSteps) calls
:meth:`CoreXYSimNode._step_now` with the lock held (the loop its body
``_step_held``, since it holds the publishers' handles already): it advances
the due steps, publishes each and then the hardware-interface state.  The
simulation_interfaces services
(:mod:`corexy_sim.ros.sim_control`) are offered when that package is installed;
without it the node starts all the same and logs what is off.
"""

import array
from dataclasses import fields
import functools
import math
import threading
import time
from typing import Any, Callable, Dict, List, Optional, Tuple

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.errors import ParameterError
from corexy_sim.model.measurement import MeasuredState, MeasurementParams
from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES
from corexy_sim.ros.codecs import topic_codecs
from corexy_sim.ros.diagnostics import fill_diagnostics
from corexy_sim.ros.markers import MachineGeometry, markers_codec
from corexy_sim.ros.messages import Backend, stamp_ns
from corexy_sim.ros.node_params import (CORE_RANGES, describe_core, is_float, NODE_PARAMETERS,
                                        NodeParameter, READ_ONLY_CORE, README_NODE,
                                        validate)
from corexy_sim.ros.realtime import CommandGuard, Mode, RealTimeStepper, StepSchedule
from corexy_sim.ros.scheduling import apply_switch_interval, apply_thread_priority
from corexy_sim.ros.sim_control import (ACTION_NAME, FEATURES, MAX_SERVICE_STEPS, Outcome,
                                        RESULT_OK, SERVICE_NAMES, SimulationControl,
                                        STATE_NAMES)
from corexy_sim.ros.spin import spin_node, YieldToExecutor
from corexy_sim.ros.topics import (CLOCK, COMMAND, DIAGNOSTICS, HARDWARE_STATES,
                                   JOINT_COMMAND, MARKERS, PER_STEP, Qos, Topic)
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import CallbackGroup
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosidl_runtime_py.utilities import get_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

NODE_NAME = 'corexy_sim'
COMMAND_TOPIC = COMMAND.name
#: Most commands the stepping thread takes from one subscription in one tick (a
#: bound on the tick's length under a flood; the queue holds COMMAND.qos.depth).
MAX_TAKES_PER_TICK = 2000


def qos_profile(qos: Qos) -> QoSProfile:
    """Return the rclpy profile of a :class:`corexy_sim.ros.topics.Qos`."""
    return QoSProfile(history=HistoryPolicy[qos.history.upper()], depth=qos.depth,
                      reliability=ReliabilityPolicy[qos.reliability.upper()],
                      durability=DurabilityPolicy[qos.durability.upper()])


def _descriptor_fields(spec: NodeParameter) -> Dict[str, Any]:
    if spec.limits is None:
        return {}
    low, high = spec.limits
    if isinstance(spec.default, int) and not isinstance(spec.default, bool):
        return {'integer_range': [IntegerRange(from_value=low, to_value=high, step=1)]}
    return {'floating_point_range': _range(low, high)}


def _range(low: float, high: float) -> List[FloatingPointRange]:
    return [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]


@functools.lru_cache(maxsize=None)
def _message_class(name: str) -> Any:
    return get_message(name)


def rclpy_backend() -> Backend:
    """Return the :class:`~corexy_sim.ros.messages.Backend` making rclpy messages."""
    return Backend(new=lambda name: _message_class(name)(),
                   float_array=lambda n: array.array('d', [0.0] * n),
                   byte=lambda k: bytes([k]))


class CommandIntake(CallbackGroup):
    """
    The command subscriptions' callback group: the executor takes them only on request.

    While the clock drives the steps, the stepping thread takes every waiting
    command itself at the start of each tick (:meth:`CoreXYSimNode._take_commands`),
    and this group keeps the subscriptions out of the executor's wait set: the
    executor is not woken per command (a flood costs the node the decoding only),
    and a starved executor cannot make the watchdog trip while commands wait.  In
    lockstep or paused stepping (``executor_takes()`` true), the executor takes
    them as they come, so that a ``step_on_command`` reply is not held for a tick.

    :param executor_takes: returns True while the executor is to take the commands
    """

    def __init__(self, executor_takes: Callable[[], bool]):
        super().__init__()
        self._executor_takes = executor_takes

    def can_execute(self, entity: Any) -> bool:
        """Return True while the executor takes the commands (reentrant then)."""
        return self._executor_takes()

    def beginning_execution(self, entity: Any) -> bool:
        """Return True while the executor takes the commands."""
        return self._executor_takes()

    def ending_execution(self, entity: Any) -> None:
        """Nothing to release: the group is reentrant."""


class CoreXYSimNode(Node):
    """
    The virtual CoreXY machine as a ROS 2 node.

    :param kwargs: passed to :class:`rclpy.node.Node` (e.g. ``context``,
        ``parameter_overrides``, ``namespace``)
    :raises ParameterError: if the initial physical parameters are invalid
    """

    def __init__(self, **kwargs: Any):
        super().__init__(NODE_NAME, **kwargs)
        self._declare_parameters()
        params = CoreXYParams.from_dict(
            {name: self.get_parameter(name).value for name in PARAMETER_NAMES})
        get = self._value
        solver = get('solver')
        self.device = CoreXYDevice(params, solver, get('initial_x'), get('initial_y'))
        self.timer_period = get('timer_period')
        self.schedule = StepSchedule(
            params.time_step, time.monotonic, real_time_factor=get('real_time_factor'),
            max_catch_up_steps=get('max_catch_up_steps'), lockstep=get('lockstep'),
            as_fast_as_possible=get('as_fast_as_possible'),
            lockstep_steps=get('lockstep_steps'), step_on_command=get('step_on_command'),
            # The fast mode advances one timer period's worth of steps per loop
            # pass, then lets the executor in (commands, services).
            fast_chunk=max(1, int(round(self.timer_period / params.time_step))))
        device = self.device
        self.guard = CommandGuard(time.monotonic, lambda: device.t, get('command_timeout'))
        self.stepper = RealTimeStepper(device, self.schedule, self.guard)
        self.control = SimulationControl(self.schedule, self._reset_device)
        sensor = MeasurementParams(**{f.name: get(f.name) for f in fields(MeasurementParams)})
        # What the topics carry: the device itself, or the device seen through the
        # sensor model (quantized encoders, seeded noise); the physics never changes.
        self.measured = None if sensor.ideal else MeasuredState(self.device, sensor)
        self.backend = rclpy_backend()
        self.frame_id = get('frame_id')
        # The per-step messages are published pre-serialized: one CDR encoder per
        # topic (corexy_sim.ros.codecs, shared with the offline bag), and rclpy
        # publishes the bytes as they are, with no message object to convert.
        self.codecs = topic_codecs(self.frame_id)
        self._create_publishers()
        # Commands come serialized (raw=True: the CDR bytes) and are decoded
        # without building a message (corexy_sim.ros.command_cdr), so a bad one
        # costs microseconds; see CommandIntake for who takes them when.
        intake = CommandIntake(lambda: self.schedule.mode.on_request)
        self.joint_commands_topic = self._topic_name(JOINT_COMMAND)
        self._reject_log_at = 0.0
        self._rejected_unlogged = 0
        command_sub = self.create_subscription(
            Float64MultiArray, COMMAND.name, self._on_command, qos_profile(COMMAND.qos),
            callback_group=intake, raw=True)
        # ros2_control's JointStateTopicSystem: the same validation and watchdog.
        joint_sub = self.create_subscription(
            JointState, self.joint_commands_topic, self._on_joint_command,
            qos_profile(JOINT_COMMAND.qos), callback_group=intake, raw=True)
        # (handle, type, decoder) of each, looked up once: the tick takes from both.
        self._intake = tuple((sub.handle, sub.msg_type, take) for sub, take in (
            (command_sub, self._take_command), (joint_sub, self._take_joint_command)))
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/set_paused', self._on_set_paused)
        self.create_service(Trigger, '~/step', self._on_step)
        self.simulation_interfaces = self._offer_simulation_interfaces()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        # The stepping loop runs in its own thread on the steady clock rather than
        # as executor timers: each executor wake-up rebuilds the wait set of every
        # entity in Python, which at 250 Hz cost more CPU than stepping and
        # publishing together.  The executor then wakes only for commands,
        # services and parameters; the lock keeps those off a tick in progress.
        self._diagnostics_period = get('diagnostics_period')
        self._marker_period = get('marker_period')
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='corexy_sim_stepping',
                                        daemon=True)
        self.get_logger().info(
            f'stepping T = {params.time_step} s every {self.timer_period} s, '
            f"solver {solver}, real_time_factor {get('real_time_factor')}, "
            f"lockstep {get('lockstep')}, as_fast_as_possible {get('as_fast_as_possible')}")
        # Opt-in real-time scheduling: every thread there is now (the executor's, the
        # middleware's), and the stepping thread inherits it when it starts.
        apply_switch_interval(get('switch_interval'))
        scheduling = apply_thread_priority(get('thread_priority'))
        if scheduling.warning:
            self.get_logger().warning(scheduling.warning)
        elif scheduling.threads:
            self.get_logger().info(f'SCHED_FIFO priority {scheduling.priority} on '
                                   f'{scheduling.threads} threads')
        self.schedule.resync()
        self._thread.start()

    # -- setup ------------------------------------------------------------------------

    def _declare_parameters(self) -> None:
        defaults = CoreXYParams()
        for name in PARAMETER_NAMES:
            descriptor = ParameterDescriptor(
                description=describe_core(name),
                read_only=name in READ_ONLY_CORE, dynamic_typing=True,
                floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi, step=0.0)
                                      for lo, hi in CORE_RANGES.get(name, ())])
            self.declare_parameter(name, getattr(defaults, name), descriptor)
        for name, spec in NODE_PARAMETERS.items():
            descriptor = ParameterDescriptor(description=spec.describe(),
                                             read_only=spec.read_only,
                                             dynamic_typing=is_float(spec),
                                             **_descriptor_fields(spec))
            self.declare_parameter(name, spec.default, descriptor)

    def _value(self, name: str) -> Any:
        # Validated on every read: a start-up value from a params file gets the
        # same rules as a change at run time (and a clear error naming it).
        return validate(name, self.get_parameter(name).value)

    def _topic_name(self, topic: Topic) -> str:
        # A topic with a name parameter (joint_states_topic, ...) takes its name from it.
        return self._value(topic.name_parameter) if topic.name_parameter else topic.name

    def _publisher(self, topic: Topic) -> Any:
        # No QoS event handlers on the publishers: rclpy adds two default ones to
        # each (incompatible QoS, incompatible type), and the executor rebuilds
        # its wait set with every handler on every wake-up, which cost more CPU
        # than the physics and the publishing together.  The offered QoS is the
        # most permissive (reliable, volatile), so only a transient-local
        # subscriber could be incompatible; the command subscription keeps them.
        return self.create_publisher(_message_class(topic.msg_type), self._topic_name(topic),
                                     qos_profile(topic.qos),
                                     event_callbacks=PublisherEventCallbacks(
                                         use_default_callbacks=False))

    def _create_publishers(self) -> None:
        # The per-step publishers' handles, held in use for each _step_now (see
        # there); a step calls their publish_raw with its bytes.
        self._step_handles: Tuple[Any, ...] = ()
        # Bound methods and encoders paired once, so a step only calls them.
        self._per_step = tuple((self._raw_publish(self._publisher(t)),
                                self.codecs[t.name].encode_state_fast)
                               for t in PER_STEP if t.attribute != 'joint_states')
        joint_states = next(t for t in PER_STEP if t.attribute == 'joint_states')
        # Encoded apart: the hardware-interface topic republishes its bytes.
        self._joint_publish = self._raw_publish(self._publisher(joint_states))
        self._joint_encode = self.codecs[joint_states.name].encode_state_fast
        self._diagnostics_pub = self._publisher(DIAGNOSTICS)
        self._markers_pub = self._publisher(MARKERS)
        self._markers_codec: Any = None
        self._clock_pub = None
        self.set_publish_clock(self._value('publish_clock'))
        self._hardware_pub = None
        self._last_joint, self._last_ns = b'', 0
        self._hardware_period_ns = 0
        self._hardware_next_ns = 0
        self.set_hardware_states_rate(self._value('hardware_states_rate'))

    def _raw_publish(self, publisher: Any) -> Callable[[bytes], None]:
        # publish_raw of a per-step publisher, whose handle _step_now holds.
        handle = publisher.handle
        self._step_handles += (handle,)
        return handle.publish_raw

    def _enable_clock(self) -> None:
        if self._clock_pub is None:
            self._clock_pub = self._publisher(CLOCK)
            self._clock_publish = self._raw_publish(self._clock_pub)
        self._clock_encode = self.codecs[CLOCK.name].encode
        self._publish_clock = True

    # -- the hot path ----------------------------------------------------------------

    def _run(self) -> None:
        period = self.timer_period
        wake = time.monotonic()
        next_diagnostics = wake + self._diagnostics_period
        next_markers = wake + self._marker_period if self._marker_period > 0.0 else math.inf
        stop = self._stop
        schedule = self.schedule
        # The loop holds every handle it uses in use for its whole life (as rclpy's
        # publish and take hold theirs per call), so a tick enters none: see
        # _step_now.  Handles created later (clock, hardware) join under the lock.
        held: List[Any] = []
        try:
            self._loop(period, wake, next_diagnostics, next_markers, stop, schedule, held)
        finally:
            for handle in reversed(held):
                handle.__exit__(None, None, None)

    def _loop(self, period: float, wake: float, next_diagnostics: float, next_markers: float,
              stop: threading.Event, schedule: StepSchedule, held: List[Any]) -> None:
        while not stop.is_set():
            now = time.monotonic()
            if schedule.mode is Mode.AS_FAST_AS_POSSIBLE:
                # Between chunks, give the GIL (and so the lock) to the executor.
                time.sleep(0)
            elif now < wake:
                # A plain sleep rather than stop.wait(): an Event's wait builds a
                # Condition waiter (a lock, a list) every tick, about half a point of
                # a core at 250 Hz on the 2-CPU VM; stop is still seen within one
                # timer_period (at most 0.1 s).
                time.sleep(wake - now)
                continue
            # The next wake-up keeps its phase; after a stall it restarts from now
            # (the stepper catches the due steps up, within its cap).
            wake = wake + period if wake + period > now else now + period
            try:
                with self._lock:
                    if len(held) < len(self._intake) + len(self._step_handles):
                        for handle in self._loop_handles()[len(held):]:
                            handle.__enter__()
                            held.append(handle)
                    self._take_commands()
                    self._step_held()
                    if now >= next_diagnostics:
                        next_diagnostics = now + self._diagnostics_period
                        self._publish_diagnostics()
                    if now >= next_markers:
                        next_markers = now + self._marker_period
                        self._publish_markers()
            except Exception as error:  # noqa: B902 - the loop must outlive one bad tick
                if not self.context.ok():
                    return
                self.get_logger().error(f'stepping loop: {error!r}',
                                        throttle_duration_sec=1.0)

    def destroy_node(self) -> None:
        """Stop the stepping thread, then destroy the node."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        super().destroy_node()

    def _publish_step(self) -> None:
        measured = self.measured
        state = self.device if measured is None else measured.update()
        for publish, encode in self._per_step:
            publish(encode(state))
        joint = self._joint_encode(state)
        self._joint_publish(joint)
        ns = stamp_ns(state.t)
        if self._publish_clock:
            self._clock_publish(self._clock_encode(ns))
        self._last_joint, self._last_ns = joint, ns

    _publish_clock = False

    def _step_now(self) -> int:
        """
        Advance the due steps, publishing each, then the hardware state if due; return how many.

        The one path that steps the device: the stepping loop, ``step_on_command``,
        ``~/step``, StepSimulation and SimulateSteps all call it, with the lock held.
        """
        # The publishers' handles are held in use for the whole call, as rclpy's
        # Publisher.publish holds its one for each message: a publisher destroyed
        # meanwhile is then destroyed when released, and each message costs only
        # publish_raw (no handle, type check and method layers, about 2 us each,
        # six messages a step).  Lazily created publishers (clock, hardware) join
        # the tuple under the lock.
        handles = self._step_handles
        held = 0
        try:
            for handle in handles:
                handle.__enter__()
                held += 1
            return self._step_held()
        finally:
            for handle in handles[:held]:
                handle.__exit__(None, None, None)

    def _loop_handles(self) -> Tuple[Any, ...]:
        # What the stepping loop holds: the command subscriptions', then the
        # per-step publishers' (only ever appended to, so the loop enters the tail).
        return tuple(handle for handle, _, _ in self._intake) + self._step_handles

    def _step_held(self) -> int:
        # _step_now with the publishers' handles held (by it, or by the loop).
        done = self.stepper.tick(self._publish_step)
        if not done:
            return 0
        latency = self.guard.latency
        if latency.pending:
            latency.applied(time.time_ns())
        ns = self._last_ns
        if self._hardware_period_ns and (
                ns >= self._hardware_next_ns
                or ns < self._hardware_next_ns - self._hardware_period_ns):
            # The newest state of the first tick reaching each multiple of the period
            # (the hardware interface reads it no staler than the every-step topic);
            # a reset that sets time back starts the grid afresh.
            self._hardware_next_ns = (ns // self._hardware_period_ns + 1) \
                * self._hardware_period_ns
            self._hardware_publish(self._last_joint)
        return done

    def set_hardware_states_rate(self, rate: float) -> None:
        """Publish the hardware-interface JointState at ``rate`` [Hz] of sim time; 0 stops it."""
        if rate > 0.0 and self._hardware_pub is None:
            self._hardware_pub = self._publisher(HARDWARE_STATES)
            self._hardware_publish = self._raw_publish(self._hardware_pub)
        self._hardware_next_ns = 0
        self._hardware_period_ns = max(1, int(round(1e9 / rate))) if rate > 0.0 else 0

    # -- commands ------------------------------------------------------------------------

    def _take_commands(self) -> None:
        # Called by the stepping thread, lock held, before each tick: every waiting
        # command is taken (in arrival order, the newest wins) before the watchdog
        # judges, so the watchdog measures the controller, not the executor.
        if self.schedule.mode.on_request:
            return  # the executor takes them (CommandIntake)
        # (The loop holds the subscriptions' handles.)
        for handle, msg_type, take in self._intake:
            for _ in range(MAX_TAKES_PER_TICK):
                got = handle.take_message(msg_type, True)
                if got is None:
                    break
                take(got[0])

    def _take_joint_command(self, data: bytes) -> None:
        reason = self.guard.joint_command_cdr(data)
        if reason is None:
            self._step_pending()
        else:
            self._rejected(self.joint_commands_topic, reason)

    def _take_command(self, data: bytes) -> None:
        reason = self.guard.command_cdr(data)
        if reason is None:
            self._step_pending()
        else:
            self._rejected(COMMAND_TOPIC, reason)

    def _rejected(self, topic: str, reason: str) -> None:
        # At most one line a second, with the count since the last: a flood of bad
        # commands must cost the node little more than their decoding.
        self._rejected_unlogged += 1
        now = time.monotonic()
        if now >= self._reject_log_at:
            self._reject_log_at = now + 1.0
            self.get_logger().warning(
                f'rejected command on {topic} ({self._rejected_unlogged} since the last '
                f'report, {self.guard.rejected_commands} so far): {reason}')
            self._rejected_unlogged = 0

    def _on_joint_command(self, data: bytes) -> None:
        # The executor's path (lockstep or paused stepping: CommandIntake).
        with self._lock:
            self._take_joint_command(data)

    def _on_command(self, data: bytes) -> None:
        with self._lock:
            self._take_command(data)

    def _step_pending(self) -> None:
        # With step_on_command an accepted command asked for one control period:
        # step it now, so its states are out before the next command is read.
        # (Requests the loop thread would otherwise take on its next tick.)
        if self.schedule.step_on_command and self.schedule.lockstep:
            self._run_pending()

    def _run_pending(self) -> int:
        """Run every requested step now, a tick's cap at a time (lock held); return how many."""
        schedule = self.schedule
        done = 0
        while schedule.pending_steps > 0 and schedule.mode.on_request:
            done += self._step_now()
        return done

    # -- slow outputs ---------------------------------------------------------------

    def stats(self) -> Dict[str, Any]:
        """Return the loop statistics published on /diagnostics."""
        stats = self.stepper.stats()
        stats['timer_period'] = self.timer_period
        stats['time_step'] = self.schedule.time_step
        stats['solver'] = self.device.solver
        stats.update(self.guard.latency.stats())
        return stats

    def _publish_diagnostics(self) -> None:
        self._diagnostics_pub.publish(
            fill_diagnostics(self.backend, self.device, self.stats(),
                             name=self.get_fully_qualified_name(),
                             hardware_id=self.get_fully_qualified_name()))
        self.guard.latency.reset_window()

    def _publish_markers(self) -> None:
        # Pre-serialized too (corexy_sim.ros.markers.markers_codec: the bytes of
        # fill_markers' message); the travel limits may change at run time, so the
        # codec is rebuilt when the geometry it was built for is no longer the one.
        p = self.device.params
        geometry = MachineGeometry.from_limits(p.x_min, p.x_max, p.y_min, p.y_max)
        codec = self._markers_codec
        if codec is None or codec[0] != geometry:
            codec = self._markers_codec = (geometry, markers_codec(geometry, self.frame_id))
        self._markers_pub.publish(codec[1].encode_state(self.device))

    # -- services ------------------------------------------------------------------------

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        with self._lock:
            reset_time = self._value('reset_time')
            reason = self._reset_device(True, reset_time)
        response.success = reason is None
        response.message = reason or (
            f'reset to ({self.device.x}, {self.device.y}) m, solver {self.device.solver}, '
            f"sim time {self.device.t!r} s ({'set back to 0' if reset_time else 'runs on'})")
        return response

    def _reset_device(self, state: bool, time_too: bool) -> Optional[str]:
        """
        Reset the state (collar at rest at initial_x, initial_y, solver applied) and/or time.

        Called with the lock held.  Resetting the state alone keeps sim time
        (and ``/clock``) running on; resetting time sets it back to 0.  Either
        forgets the command (the watchdog starts afresh).

        :returns: None, or why the reset was refused (nothing changed then)
        """
        t = self.device.t
        if state:
            try:
                solver = self._value('solver')
                x, y = self._value('initial_x'), self._value('initial_y')
            except ParameterError as error:
                return str(error)
            previous = self.device.solver
            try:
                self.device.solver = solver
                self.device.reset(x, y)
            except (InputError, ParameterError) as error:  # e.g. a solver unstable at this T
                self.device.solver = previous
                return str(error)
            if not time_too:
                self.device.set_time(t)
        elif time_too:
            self.device.set_time(0.0)
        self.stepper.restart()
        return None

    def _on_set_paused(self, request: SetBool.Request, response: SetBool.Response
                       ) -> SetBool.Response:
        with self._lock:
            self.control.set_paused(request.data)
        response.success = True
        response.message = 'paused' if request.data else 'running'
        return response

    def _on_step(self, request: Trigger.Request, response: Trigger.Response
                 ) -> Trigger.Response:
        with self._lock:
            return self._step(response)

    def _step(self, response: Trigger.Response) -> Trigger.Response:
        schedule = self.schedule
        if not schedule.lockstep:
            response.success = False
            response.message = 'not in lockstep mode (set the lockstep parameter to true)'
            return response
        if schedule.mode is Mode.PAUSED:
            response.success = False
            response.message = 'paused (call ~/set_paused false)'
            return response
        schedule.request_steps(schedule.lockstep_steps)
        # Step now, so the response follows the published state; a request beyond
        # max_catch_up_steps finishes on the next timer ticks.
        done = self._step_now()
        response.success = True
        response.message = (f'advanced {done} steps to t = {self.device.t!r} s; '
                            f'{schedule.pending_steps} pending')
        return response

    # -- simulation_interfaces ----------------------------------------------------------

    def _offer_simulation_interfaces(self) -> bool:
        """Create the simulation_interfaces services and action, if the package is installed."""
        try:
            from simulation_interfaces import action as sim_action
            from simulation_interfaces import msg as sim_msg
            from simulation_interfaces import srv as sim_srv
        except ImportError:
            self.get_logger().info(
                'simulation_interfaces is not installed: ' + ', '.join(
                    [n[2:] for n in SERVICE_NAMES.values()] + [ACTION_NAME[2:]])
                + ' are off (~/reset, ~/set_paused and ~/step work; install '
                'ros-jazzy-simulation-interfaces or build it to have them)')
            return False
        self._sim_msg, self._sim_action = sim_msg, sim_action
        for type_name, name in SERVICE_NAMES.items():
            handler = getattr(self, '_on_' + name[2:])
            self.create_service(getattr(sim_srv, type_name), name, handler)
        from rclpy.action import ActionServer, CancelResponse
        self._simulate_steps = ActionServer(
            self, sim_action.SimulateSteps, ACTION_NAME, self._execute_simulate_steps,
            cancel_callback=lambda goal: CancelResponse.ACCEPT)
        return True

    @staticmethod
    def _result(result: Any, outcome: Outcome) -> None:
        result.result = outcome.result
        result.error_message = '' if outcome.ok else outcome.message

    def _on_get_simulator_features(self, request: Any, response: Any) -> Any:
        response.features.features = list(FEATURES)
        response.features.spawn_formats = []
        response.features.custom_info = (
            'corexy_sim: one virtual CoreXY machine stepped at 1/time_step; the play state, '
            'reset scopes and stepping map onto lockstep, ~/set_paused and ~/reset '
            f'({README_NODE}, Services)')
        return response

    def _on_get_simulation_state(self, request: Any, response: Any) -> Any:
        with self._lock:
            response.state.state = self.control.state
        self._result(response.result, Outcome(RESULT_OK))
        return response

    def _on_set_simulation_state(self, request: Any, response: Any) -> Any:
        with self._lock:
            outcome = self.control.set_state(request.state.state)
        self._result(response.result, outcome)
        self.get_logger().info(f'set_simulation_state {STATE_NAMES.get(request.state.state)}: '
                               f'{outcome.message}')
        return response

    def _on_reset_simulation(self, request: Any, response: Any) -> Any:
        with self._lock:
            outcome = self.control.reset(request.scope)
        self._result(response.result, outcome)
        return response

    def _on_step_simulation(self, request: Any, response: Any) -> Any:
        with self._lock:
            outcome = self.control.check_steps(request.steps, MAX_SERVICE_STEPS)
        if outcome.ok:
            self._advance(request.steps)
        else:
            self.get_logger().warning(f'step_simulation refused: {outcome.message}')
        self._result(response.result, outcome)
        return response

    def _advance(self, steps: int, chunk: Optional[int] = None) -> int:
        """Step ``steps`` steps now (paused or lockstep), publishing each; return how many."""
        schedule = self.schedule
        done = 0
        while done < steps:
            with self._lock:
                if not schedule.mode.on_request:
                    break  # resumed or lockstep left meanwhile: the clock has it
                schedule.request_steps(min(steps - done, chunk or schedule.max_catch_up_steps))
                done += self._run_pending()
        return done

    async def _execute_simulate_steps(self, goal: Any) -> Any:
        # A coroutine, so that between chunks the executor serves cancel requests,
        # commands and services: each chunk hands control back with a wake-up.
        action = self._sim_action.SimulateSteps
        result = action.Result()
        steps = goal.request.steps
        with self._lock:
            outcome = self.control.check_steps(steps)
        if not outcome.ok:
            self._result(result.result, outcome)
            goal.abort()
            return result
        feedback = action.Feedback()
        done = 0
        chunk = max(1, min(self.schedule.max_catch_up_steps, 100))
        while done < steps:
            if goal.is_cancel_requested:
                self._result(result.result, Outcome(RESULT_OK, f'canceled after {done} steps'))
                goal.canceled()
                return result
            advanced = self._advance(min(chunk, steps - done), chunk)
            if advanced == 0:
                self._result(result.result, Outcome(
                    self._sim_msg.Result.RESULT_INCORRECT_STATE,
                    f'stepping stopped after {done} steps: the simulation is no longer paused'))
                goal.abort()
                return result
            done += advanced
            feedback.completed_steps, feedback.remaining_steps = done, steps - done
            goal.publish_feedback(feedback)
            await YieldToExecutor(self.executor)
        self._result(result.result, Outcome(RESULT_OK))
        goal.succeed()
        return result

    # -- parameters -------------------------------------------------------------------

    def _validate_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        try:
            self._check(parameters)
        except (ParameterError, ValueError) as error:
            self._restore_types(parameters)
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _restore_types(self, parameters: List[Parameter]) -> None:
        # rclpy sets a dynamically typed parameter's stored descriptor type to the
        # type of the value before this callback can refuse it, so that after a
        # refused `ros2 param set belt_tension_1 abc` the parameter would be
        # described as a string; give it back the type of the value it kept.
        for parameter in parameters:
            if self.has_parameter(parameter.name):
                descriptor = self.describe_parameter(parameter.name)
                if descriptor.dynamic_typing:
                    descriptor.type = self.get_parameter(parameter.name).type_.value

    def _check(self, parameters: List[Parameter]) -> None:
        core = self._core_changes(parameters)
        for name, value in core.items():
            # Dynamic typing lets any type through rclpy; only numbers are physical.
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(name, value, 'must be a number (double or integer)')
        if core:
            self.device.check_params(self.device.params.replace(**core))
        for p in parameters:
            if p.name in NODE_PARAMETERS:
                validate(p.name, p.value)

    @staticmethod
    def _core_changes(parameters: List[Parameter]) -> Dict[str, Any]:
        return {p.name: p.value for p in parameters if p.name in PARAMETER_NAMES}

    def _apply_parameters(self, parameters: List[Parameter]) -> None:
        with self._lock:
            self._apply(parameters)

    def _apply(self, parameters: List[Parameter]) -> None:
        core = self._core_changes(parameters)
        if core:
            self.device.set_params(self.device.params.replace(**core))
            self.get_logger().info(f'physical parameters changed: {core}')
        for p in parameters:
            spec = NODE_PARAMETERS.get(p.name)
            if spec is not None and spec.apply is not None:
                # The others are read when needed (on ~/reset, per ~/step call, or at start).
                spec.apply(self, validate(p.name, p.value))

    def set_publish_clock(self, enabled: bool) -> None:
        """Start or stop publishing /clock (the ``publish_clock`` parameter)."""
        if enabled:
            self._enable_clock()
        else:
            self._publish_clock = False


def main(args: Optional[List[str]] = None) -> None:
    """
    Run the node until Ctrl-C or an external shutdown.

    A bad parameter at start-up (from a params file or ``-p``) is logged with
    its name, value and rule, and the process exits with status 1.
    """
    spin_node(CoreXYSimNode, args, (ParameterError, ParameterException, InputError), NODE_NAME)


if __name__ == '__main__':
    main()
