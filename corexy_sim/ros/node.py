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

The node is thin: :class:`corexy_sim.ros.realtime.RealTimeStepper` decides how many
fixed steps each timer tick advances and guards the command,
:class:`corexy_sim.ros.messages.MessageSet` fills the preallocated messages, and
this module wires both to rclpy (parameters, timers, topics, services).
"""

import array
from dataclasses import fields
import functools
import math
import operator
import threading
import time
from typing import Any, Dict, List, Optional

from corexy_sim.device import CoreXYDevice
from corexy_sim.errors import InputError
from corexy_sim.errors import ParameterError
from corexy_sim.model.measurement import MeasuredState, MeasurementParams
from corexy_sim.model.params import CoreXYParams, PARAMETER_NAMES
from corexy_sim.ros.diagnostics import fill_diagnostics
from corexy_sim.ros.markers import fill_markers, MachineGeometry
from corexy_sim.ros.messages import Backend, MessageSet
from corexy_sim.ros.node_params import (CORE_RANGES, describe_core, is_float, NODE_PARAMETERS,
                                        NodeParameter, READ_ONLY_CORE, validate)
from corexy_sim.ros.realtime import RealTimeStepper
from corexy_sim.ros.topics import (CLOCK, COMMAND, DIAGNOSTICS, JOINT_COMMAND, MARKERS,
                                   PER_STEP, Qos, Topic)
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosidl_runtime_py.utilities import get_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

NODE_NAME = 'corexy_sim'
COMMAND_TOPIC = COMMAND.name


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
        self.stepper = RealTimeStepper(
            self.device, params.time_step, clock=time.monotonic,
            real_time_factor=get('real_time_factor'),
            max_catch_up_steps=get('max_catch_up_steps'),
            command_timeout=get('command_timeout'), lockstep=get('lockstep'))
        sensor = MeasurementParams(**{f.name: get(f.name) for f in fields(MeasurementParams)})
        # What the topics carry: the device itself, or the device seen through the
        # sensor model (quantized encoders, seeded noise); the physics never changes.
        self.measured = None if sensor.ideal else MeasuredState(self.device, sensor)
        self.backend = rclpy_backend()
        self.frame_id = get('frame_id')
        self.messages = MessageSet(self.backend, self.frame_id)
        self._create_publishers()
        self.create_subscription(Float64MultiArray, COMMAND.name, self._on_command,
                                 qos_profile(COMMAND.qos))
        # ros2_control's JointStateTopicSystem: the same validation and watchdog.
        self.joint_commands_topic = self._topic_name(JOINT_COMMAND)
        self.create_subscription(JointState, self.joint_commands_topic,
                                 self._on_joint_command, qos_profile(JOINT_COMMAND.qos))
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/set_paused', self._on_set_paused)
        self.create_service(Trigger, '~/step', self._on_step)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        # The stepping loop runs in its own thread on the steady clock rather than
        # as executor timers: each executor wake-up rebuilds the wait set of every
        # entity in Python, which at 250 Hz cost more CPU than stepping and
        # publishing together.  The executor then wakes only for commands,
        # services and parameters; the lock keeps those off a tick in progress.
        self.timer_period = get('timer_period')
        self._diagnostics_period = get('diagnostics_period')
        self._marker_period = get('marker_period')
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='corexy_sim_stepping',
                                        daemon=True)
        self.get_logger().info(
            f'stepping T = {params.time_step} s every {self.timer_period} s, '
            f"solver {solver}, real_time_factor {get('real_time_factor')}, "
            f"lockstep {get('lockstep')}")
        self.stepper.resync()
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
        # Bound methods and messages paired once, so a step only calls them.
        self._per_step = tuple((self._publisher(t).publish, getattr(self.messages, t.attribute))
                               for t in PER_STEP)
        self._diagnostics_pub = self._publisher(DIAGNOSTICS)
        self._markers_pub = self._publisher(MARKERS)
        self._clock_pub = None
        self.set_publish_clock(self._value('publish_clock'))

    def _enable_clock(self) -> None:
        if self._clock_pub is None:
            self._clock_pub = self._publisher(CLOCK)
        self._clock_publish = self._clock_pub.publish
        self._clock_msg = getattr(self.messages, CLOCK.attribute)
        self._publish_clock = True

    # -- the hot path ----------------------------------------------------------------

    def _run(self) -> None:
        period = self.timer_period
        wake = time.monotonic()
        next_diagnostics = wake + self._diagnostics_period
        next_markers = wake + self._marker_period if self._marker_period > 0.0 else math.inf
        stop = self._stop
        while not stop.is_set():
            now = time.monotonic()
            if now < wake:
                stop.wait(wake - now)
                continue
            # The next wake-up keeps its phase; after a stall it restarts from now
            # (the stepper catches the due steps up, within its cap).
            wake = wake + period if wake + period > now else now + period
            try:
                with self._lock:
                    self._on_tick()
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

    def _on_tick(self) -> None:
        self.stepper.tick(self._publish_step)

    def destroy_node(self) -> None:
        """Stop the stepping thread, then destroy the node."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        super().destroy_node()

    def _publish_step(self) -> None:
        measured = self.measured
        self.messages.update(self.device if measured is None else measured.update())
        for publish, msg in self._per_step:
            publish(msg)
        if self._publish_clock:
            self._clock_publish(self._clock_msg)

    _publish_clock = False

    def _on_joint_command(self, msg: JointState) -> None:
        with self._lock:
            reason = self.stepper.joint_command(msg)
        if reason is not None:
            self.get_logger().warning(
                f'rejected command on {self.joint_commands_topic} '
                f'({self.stepper.rejected_commands} so far): {reason}',
                throttle_duration_sec=1.0)

    def _on_command(self, msg: Float64MultiArray) -> None:
        with self._lock:
            reason = self.stepper.command(msg.data)
        if reason is not None:
            self.get_logger().warning(
                f'rejected command on {COMMAND_TOPIC} '
                f'({self.stepper.rejected_commands} so far): {reason}',
                throttle_duration_sec=1.0)

    # -- slow outputs ---------------------------------------------------------------

    def stats(self) -> Dict[str, Any]:
        """Return the loop statistics published on /diagnostics."""
        stats = self.stepper.stats()
        stats['timer_period'] = self.timer_period
        stats['time_step'] = self.stepper.time_step
        stats['solver'] = self.device.solver
        return stats

    def _publish_diagnostics(self) -> None:
        self._diagnostics_pub.publish(
            fill_diagnostics(self.backend, self.device, self.stats(),
                             name=self.get_fully_qualified_name(),
                             hardware_id=self.get_fully_qualified_name()))

    def _publish_markers(self) -> None:
        p = self.device.params
        geometry = MachineGeometry.from_limits(p.x_min, p.x_max, p.y_min, p.y_max)
        self._markers_pub.publish(fill_markers(self.backend, self.device, geometry,
                                               self.frame_id))

    # -- services ------------------------------------------------------------------------

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        with self._lock:
            return self._reset(response)

    def _reset(self, response: Trigger.Response) -> Trigger.Response:
        x, y = self._value('initial_x'), self._value('initial_y')
        try:
            self.device.solver = self._value('solver')
            self.device.reset(x, y)
        except InputError as error:
            response.success, response.message = False, str(error)
            return response
        self.stepper.restart()
        self.messages.update(self.device)
        response.success = True
        response.message = f'reset to ({x}, {y}) m, solver {self.device.solver}'
        return response

    def _on_set_paused(self, request: SetBool.Request, response: SetBool.Response
                       ) -> SetBool.Response:
        with self._lock:
            self.stepper.set_paused(request.data)
        response.success = True
        response.message = 'paused' if request.data else 'running'
        return response

    def _on_step(self, request: Trigger.Request, response: Trigger.Response
                 ) -> Trigger.Response:
        with self._lock:
            return self._step(response)

    def _step(self, response: Trigger.Response) -> Trigger.Response:
        if not self.stepper.lockstep:
            response.success = False
            response.message = 'not in lockstep mode (set the lockstep parameter to true)'
            return response
        if self.stepper.paused:
            response.success = False
            response.message = 'paused (call ~/set_paused false)'
            return response
        self.stepper.request_steps(self._value('lockstep_steps'))
        # Step now, so the response follows the published state; a request beyond
        # max_catch_up_steps finishes on the next timer ticks.
        done = self.stepper.tick(self._publish_step)
        response.success = True
        response.message = (f'advanced {done} steps to t = {self.device.t!r} s; '
                            f'{self.stepper.pending_steps} pending')
        return response

    # -- parameters -------------------------------------------------------------------

    def _validate_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        try:
            self._check(parameters)
        except (ParameterError, ValueError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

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
            if spec is not None and spec.apply:
                # The spec names the setter ('stepper.set_lockstep', ...); the others
                # are read when needed (on ~/reset, per ~/step call, or at start).
                operator.attrgetter(spec.apply)(self)(validate(p.name, p.value))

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
    rclpy.init(args=args)
    node = None
    try:
        node = CoreXYSimNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, ParameterException, InputError) as error:
        get_logger(NODE_NAME).fatal(f'cannot start: {error}')
        raise SystemExit(1)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
