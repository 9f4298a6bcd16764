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
The corexy_sim node in-process with real rclpy (skipped without ROS 2).

Every test gets its own rclpy Context and SingleThreadedExecutor, a sim node
and a tester node on that context; they talk over real topics and services.
"""

import math
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='needs ROS 2 Jazzy rclpy: source /opt/ros/jazzy/setup.bash (.ci/ros_tests.sh)')

from corexy_sim.errors import ParameterError  # noqa: E402, I100
from corexy_sim.model.params import PARAMETER_NAMES  # noqa: E402
from corexy_sim.ros.messages import DEAD_ZONE_FIELDS, stamp_ns  # noqa: E402
from corexy_sim.ros.node import CoreXYSimNode  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_helpers import call, spin_for, wait_for  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402


#: Outside the dead zone: |v1 + v2| = 6 V > 2.801 V (README's model section, Table 1, P = 1 N).
OUTSIDE = [3.0, 3.0]
#: Inside the exact holding set: |v1 + v2| = 1.5, |v1 - v2| = 0.5, each |v_k| < 1.4665 V.
INSIDE = [1.0, 0.5]


class Harness:
    """A context, an executor, the sim node and a tester node with its endpoints."""

    def __init__(self, namespace='', **overrides):
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        params = [Parameter(name, value=value) for name, value in overrides.items()]
        self.sim = CoreXYSimNode(context=self.context, parameter_overrides=params,
                                 namespace=namespace)
        self.tester = rclpy.create_node('tester', context=self.context, namespace=namespace)
        self.executor.add_node(self.sim)
        self.executor.add_node(self.tester)
        self.poses = []
        self.dead_zone = []
        self.tester.create_subscription(PoseStamped, 'collar/pose', self.poses.append, 1000)
        self.tester.create_subscription(Float64MultiArray, 'dead_zone',
                                        self.dead_zone.append, 1000)
        # A reliable publisher: the sim's best-effort subscription must still match.
        self.command_pub = self.tester.create_publisher(
            Float64MultiArray, 'motor_voltages',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.wait_for(lambda: self.command_pub.get_subscription_count() > 0)

    def close(self):
        self.executor.shutdown()
        self.sim.destroy_node()
        self.tester.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def wait_for(self, predicate, timeout=5.0):
        return wait_for(self.executor, predicate, timeout)

    def spin_for(self, seconds):
        spin_for(self.executor, seconds)

    def command(self, data):
        msg = Float64MultiArray()
        msg.data = [float(v) for v in data]
        self.command_pub.publish(msg)

    def call(self, srv_type, name, request):
        return call(self.executor, self.tester, srv_type, name, request, timeout=5.0)

    def accepted(self, n):
        return self.wait_for(lambda: self.sim.guard.accepted_commands >= n)


@pytest.fixture
def harness(request):
    made = []

    def make(**overrides):
        h = Harness(**overrides)
        made.append(h)
        return h

    yield make
    for h in made:
        h.close()


def test_every_core_parameter_is_declared_with_units(harness):
    h = harness()
    for name in PARAMETER_NAMES:
        descriptor = h.sim.describe_parameter(name)
        assert '[' in descriptor.description, name
    assert h.sim.describe_parameter('time_step').read_only
    assert h.sim.describe_parameter('timer_period').read_only
    assert not h.sim.describe_parameter('belt_tension_1').read_only
    assert h.sim.get_parameter('x_max').value == math.inf


def test_command_outside_the_dead_zone_moves_the_collar(harness):
    h = harness()
    h.command(OUTSIDE)
    assert h.accepted(1)
    assert h.wait_for(lambda: h.poses and h.poses[-1].pose.position.x > 1e-3)
    assert h.sim.device.x > 1e-3 and abs(h.sim.device.y) < 1e-9
    assert h.poses[-1].header.frame_id == 'corexy_base'


def test_command_inside_the_dead_zone_does_not_move_the_collar(harness):
    h = harness()
    h.command(INSIDE)
    assert h.accepted(1)
    h.spin_for(0.3)
    assert len(h.poses) > 100
    assert all(p.pose.position.x == 0.0 and p.pose.position.y == 0.0 for p in h.poses)
    stuck = DEAD_ZONE_FIELDS.index('stuck_x')
    v1 = DEAD_ZONE_FIELDS.index('v1')
    assert h.dead_zone[-1].data[stuck] == 1.0
    assert h.dead_zone[-1].data[v1] == INSIDE[0]


def test_watchdog_zeroes_the_voltages(harness):
    h = harness(command_timeout=0.1)
    h.command(OUTSIDE)
    assert h.accepted(1)
    assert h.wait_for(lambda: h.sim.device.v1 == OUTSIDE[0])
    assert h.wait_for(lambda: h.sim.guard.watchdog_tripped, timeout=2.0)
    v1, v2 = DEAD_ZONE_FIELDS.index('v1'), DEAD_ZONE_FIELDS.index('v2')
    # The states published before the trip may still be on their way on a busy
    # machine: wait for the subscriber to catch up, then every later one is 0 V.
    assert h.wait_for(lambda: (h.dead_zone[-1].data[v1], h.dead_zone[-1].data[v2])
                      == (0.0, 0.0), timeout=5.0)
    seen = len(h.dead_zone)
    h.spin_for(0.05)
    assert all((m.data[v1], m.data[v2]) == (0.0, 0.0) for m in h.dead_zone[seen:])
    assert h.sim.stats()['watchdog'] is True


def test_bad_commands_are_rejected_counted_and_the_last_good_kept(harness):
    h = harness(command_timeout=0.0)
    h.command(INSIDE)
    assert h.accepted(1)
    for bad in ([math.nan, 1.0], [1.0, 2.0, 3.0], [math.inf, 0.0], [1.0]):
        h.command(bad)
    assert h.wait_for(lambda: h.sim.guard.rejected_commands == 4)
    h.spin_for(0.05)
    assert (h.sim.device.v1, h.sim.device.v2) == tuple(INSIDE)
    assert h.sim.stats()['rejected_commands'] == 4


def test_supply_voltage_saturates_and_is_flagged(harness):
    h = harness()
    h.command([100.0, 0.0])
    assert h.accepted(1)
    assert h.wait_for(lambda: h.sim.device.saturated)
    assert h.sim.device.v1 == 24.0


def test_bad_parameter_is_rejected_good_one_applied(harness):
    h = harness()
    before = h.sim.device.params
    for name, value in (('belt_tension_1', -1.0), ('mu_belt_1_kinetic', 0.5),
                        ('supply_voltage', 0.0), ('belt_tension_2', 'two'),
                        ('time_step', 0.002), ('solver', 'euler'),
                        ('real_time_factor', -1.0)):
        result, = h.sim.set_parameters([Parameter(name, value=value)])
        assert not result.successful, name
        assert result.reason, name
    assert h.sim.device.params == before
    # A refused value leaves the type as it was (`ros2 param describe` after a bad set).
    for name in ('belt_tension_1', 'belt_tension_2', 'supply_voltage'):
        assert h.sim.describe_parameter(name).type == Parameter.Type.DOUBLE.value, name
    result, = h.sim.set_parameters([Parameter('belt_tension_1', value=2.5)])
    assert result.successful, result.reason
    assert h.sim.device.params.belt_tension_1 == 2.5
    # An integer is taken for a double (dynamic typing), as `ros2 param set ... 3` sends.
    result, = h.sim.set_parameters([Parameter('supply_voltage', value=12)])
    assert result.successful and h.sim.device.params.supply_voltage == 12.0
    result, = h.sim.set_parameters([Parameter('command_timeout', value=0.25)])
    assert result.successful and h.sim.guard.command_timeout == 0.25


def test_parameters_change_together_atomically(harness):
    h = harness()
    results = h.sim.set_parameters_atomically([
        Parameter('mu_belt_1_static', value=0.8), Parameter('mu_belt_1_kinetic', value=0.6)])
    assert results.successful, results.reason
    assert h.sim.device.params.mu_belt_1_kinetic == 0.6


def test_travel_limits_must_contain_the_collar(harness):
    h = harness()
    result, = h.sim.set_parameters([Parameter('x_min', value=0.1)])
    assert not result.successful and 'travel limits' in result.reason
    result, = h.sim.set_parameters([Parameter('x_max', value=0.2)])
    assert result.successful


def test_lockstep_steps_only_on_request(harness):
    h = harness(lockstep=True, lockstep_steps=4)
    h.command(OUTSIDE)
    assert h.accepted(1)
    h.spin_for(0.1)
    assert h.sim.device.step_count == 0
    for _ in range(25):
        response = h.call(Trigger, 'corexy_sim/step', Trigger.Request())
        assert response.success, response.message
    assert h.sim.device.step_count == 100
    assert h.wait_for(lambda: len(h.poses) == 100)
    assert h.sim.device.x > 0.0


def test_step_service_refuses_outside_lockstep(harness):
    h = harness()
    response = h.call(Trigger, 'corexy_sim/step', Trigger.Request())
    assert not response.success and 'lockstep' in response.message


def test_pause_and_reset(harness):
    h = harness(initial_x=0.01)
    h.command(OUTSIDE)
    assert h.accepted(1)
    assert h.wait_for(lambda: h.sim.device.x > 0.02)
    assert h.call(SetBool, 'corexy_sim/set_paused', SetBool.Request(data=True)).success
    count = h.sim.device.step_count
    h.spin_for(0.1)
    assert h.sim.device.step_count == count
    t = h.sim.device.t
    response = h.call(Trigger, 'corexy_sim/reset', Trigger.Request())
    assert response.success, response.message
    # The state is reset; sim time (and /clock) runs on by default (reset_time false).
    assert (h.sim.device.x, h.sim.device.t) == (0.01, t)
    assert h.sim.guard.voltages == (0.0, 0.0)
    assert h.call(SetBool, 'corexy_sim/set_paused', SetBool.Request(data=False)).success
    assert h.wait_for(lambda: h.sim.device.step_count > 10)
    assert h.sim.device.x == 0.01
    assert h.poses[-1].header.stamp.sec * 1e9 + h.poses[-1].header.stamp.nanosec > t * 1e9


def test_reset_time_sets_sim_time_back_to_zero(harness):
    h = harness(reset_time=True)
    assert h.wait_for(lambda: h.sim.device.t > 0.05)
    before = h.sim.device.t
    start = time.monotonic()
    response = h.call(Trigger, 'corexy_sim/reset', Trigger.Request())
    assert response.success and 'set back to 0' in response.message
    # At real_time_factor 1 the clock cannot run ahead of the wall: after the reset the
    # sim time is at most the wall time since the call (plus one 4 ms tick), however long
    # a loaded machine took to answer (a fixed 50 ms bound failed at 78 ms once).
    elapsed = time.monotonic() - start
    now = h.sim.device.t
    assert now <= elapsed + 0.005, (now, elapsed, before)


def test_publish_clock(harness):
    from rosgraph_msgs.msg import Clock
    h = harness(publish_clock=True)
    clocks = []
    h.tester.create_subscription(Clock, '/clock', clocks.append, 100)
    assert h.wait_for(lambda: len(clocks) > 10)
    assert clocks[-1].clock.nanosec > 0 or clocks[-1].clock.sec > 0


def test_real_time_stepping_keeps_up(harness):
    h = harness(timer_period=0.004)
    start_steps, start = h.sim.schedule.steps, time.monotonic()
    h.spin_for(2.0)
    steps = h.sim.schedule.steps - start_steps
    elapsed = time.monotonic() - start
    # A shared machine can hold the stepping thread back by up to ~0.15 s just
    # before the end of the window (it catches up on the next tick), hence 10 %.
    assert steps == pytest.approx(elapsed / 0.001, rel=0.1)
    assert h.sim.schedule.dropped_steps == 0


def test_bad_start_parameter_is_refused_with_its_name():
    context = Context()
    rclpy.init(context=context)
    try:
        # Within the descriptor's range [0, 10], but above the static coefficient.
        with pytest.raises(ParameterError, match='mu_belt_1_kinetic'):
            CoreXYSimNode(context=context,
                          parameter_overrides=[Parameter('mu_belt_1_kinetic', value=0.9)])
    finally:
        rclpy.try_shutdown(context=context)


def test_main_exits_with_status_1_on_a_bad_parameter():
    result = subprocess.run(
        [sys.executable, '-m', 'corexy_sim.ros.node', '--ros-args', '-p',
         'mu_belt_1_kinetic:=0.9'], capture_output=True, text=True, timeout=30)
    assert result.returncode == 1
    assert 'mu_belt_1_kinetic' in result.stderr + result.stdout


def test_repeated_ctrl_c_ends_the_node_quietly():
    # A Ctrl-C in a terminal reaches the node twice (the terminal's SIGINT and ros2
    # launch's); one landing in the cleanup used to end it with a KeyboardInterrupt
    # traceback out of destroy_node.  Here SIGINT comes every 2 ms until it exits.
    import signal
    import threading
    proc = subprocess.Popen([sys.executable, '-m', 'corexy_sim.ros.node'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines, started = [], threading.Event()

    def read():
        for line in proc.stdout:
            lines.append(line)
            if 'stepping T =' in line:
                started.set()
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert started.wait(30.0), ''.join(lines)
        time.sleep(0.5)
        deadline = time.monotonic() + 10.0
        while proc.poll() is None and time.monotonic() < deadline:
            proc.send_signal(signal.SIGINT)
            time.sleep(0.002)
        assert proc.wait(timeout=10.0) == 0, ''.join(lines)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(timeout=5.0)
    assert 'Traceback' not in ''.join(lines), ''.join(lines)


def test_encoder_quantizes_the_published_motor_angles_and_pose(harness):
    from sensor_msgs.msg import JointState
    counts = 1000
    h = harness(encoder_counts=counts)
    joints = []
    h.tester.create_subscription(JointState, 'joint_states', joints.append, 100)
    h.command(OUTSIDE)
    assert h.wait_for(lambda: joints and joints[-1].position[0] > 1.0)
    step = 2.0 * math.pi / counts
    r = h.sim.device.params.pulley_radius
    for msg in joints[-20:]:
        for theta in msg.position[:2]:  # the motors (the axes follow from them)
            assert abs(theta / step - round(theta / step)) < 1e-6
    # The pose is computed from the quantized angles (Eqs. 11-12): a multiple of r step / 2.
    x = h.poses[-1].pose.position.x
    assert abs(x / (r * step / 2.0) - round(x / (r * step / 2.0))) < 1e-6
    assert abs(x - h.sim.device.x) < 0.5  # and still the device's position, roughly


def test_publishers_offer_the_qos_of_the_topic_table(harness):
    from corexy_sim.ros.topics import full_name, HARDWARE_STATES, PUBLISHED
    h = harness(publish_clock=True, hardware_states_rate=250.0)
    offered = {p.topic_name: p.qos_profile for p in h.sim.publishers}
    for t in PUBLISHED + (HARDWARE_STATES,):
        qos = offered[full_name(t.name)]
        assert (qos.history.name, qos.depth, qos.reliability.name, qos.durability.name) == (
            t.qos.history.upper(), t.qos.depth, t.qos.reliability.upper(),
            t.qos.durability.upper()), t.name


def test_every_setter_of_a_spec_applies_on_the_node(harness):
    from corexy_sim.ros.node_params import NODE_PARAMETERS
    h = harness()
    for name, spec in NODE_PARAMETERS.items():
        if spec.apply is not None:
            # Each setter takes the node and its current value (a change to the same).
            with h.sim._lock:
                spec.apply(h.sim, h.sim._value(name))
        assert h.sim.describe_parameter(name).description == spec.describe(), name
    # The node's own setters, through ros2 param set's path.
    assert h.sim.set_parameters([Parameter('publish_clock', value=True)])[0].successful
    assert h.sim._publish_clock
    assert h.sim.set_parameters([Parameter('hardware_states_rate', value=500.0)])[0].successful
    assert h.sim._hardware_period_ns == 2_000_000

# -- simulation_interfaces, deterministic closed loop, fast mode, naming ------------------


def _sim_interfaces():
    return pytest.importorskip('simulation_interfaces.srv',
                               reason='simulation_interfaces is not built/installed')


def test_simulation_interfaces_constants_are_the_standards():
    _sim_interfaces()
    from corexy_sim.ros import sim_control as sc
    from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures
    from simulation_interfaces.srv import ResetSimulation, SetSimulationState
    for cls in (Result, SimulationState, SimulatorFeatures, ResetSimulation.Request,
                SetSimulationState.Response):
        for name in dir(cls):
            if name.isupper() and hasattr(sc, name):
                assert getattr(sc, name) == getattr(cls, name), name
    assert sc.STATE_PAUSED == SimulationState.STATE_PAUSED
    assert sc.SCOPE_STATE == ResetSimulation.Request.SCOPE_STATE


def test_simulation_interfaces_state_reset_and_steps(harness):
    srv = _sim_interfaces()
    from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures
    h = harness(publish_clock=True)
    from rosgraph_msgs.msg import Clock
    clocks = []
    h.tester.create_subscription(Clock, '/clock', clocks.append, 1000)
    features = h.call(srv.GetSimulatorFeatures, 'corexy_sim/get_simulator_features',
                      srv.GetSimulatorFeatures.Request()).features.features
    assert SimulatorFeatures.STEP_SIMULATION_MULTIPLE in features
    assert SimulatorFeatures.SIMULATION_RESET_SPAWNED not in features

    def state():
        return h.call(srv.GetSimulationState, 'corexy_sim/get_simulation_state',
                      srv.GetSimulationState.Request()).state.state

    def set_state(target):
        request = srv.SetSimulationState.Request()
        request.state.state = target
        return h.call(srv.SetSimulationState, 'corexy_sim/set_simulation_state',
                      request).result

    assert state() == SimulationState.STATE_PLAYING
    step = srv.StepSimulation.Request(steps=5)
    result = h.call(srv.StepSimulation, 'corexy_sim/step_simulation', step).result
    assert result.result == Result.RESULT_INCORRECT_STATE and result.error_message
    h.command(OUTSIDE)
    assert h.accepted(1)
    assert h.wait_for(lambda: h.sim.device.x > 1e-3)
    assert set_state(SimulationState.STATE_PAUSED).result == Result.RESULT_OK
    assert state() == SimulationState.STATE_PAUSED
    h.spin_for(0.05)
    count, received = h.sim.device.step_count, len(h.poses)
    h.spin_for(0.1)
    assert h.sim.device.step_count == count  # paused: nothing steps
    result = h.call(srv.StepSimulation, 'corexy_sim/step_simulation',
                    srv.StepSimulation.Request(steps=25)).result
    assert result.result == Result.RESULT_OK, result.error_message
    assert h.sim.device.step_count == count + 25
    assert h.wait_for(lambda: len(h.poses) == received + 25)
    # uint64's largest request would hold the executor for ever: refused, nothing
    # stepped, and the node keeps answering.
    result = h.call(srv.StepSimulation, 'corexy_sim/step_simulation',
                    srv.StepSimulation.Request(steps=2 ** 64 - 1)).result
    assert result.result == Result.RESULT_OPERATION_FAILED and 'SimulateSteps' in \
        result.error_message
    assert h.sim.device.step_count == count + 25 and state() == SimulationState.STATE_PAUSED
    # Reset the state only: the collar at rest at the start, sim time and /clock run on.
    t = h.sim.device.t
    request = srv.ResetSimulation.Request(scope=srv.ResetSimulation.Request.SCOPE_STATE)
    result = h.call(srv.ResetSimulation, 'corexy_sim/reset_simulation', request).result
    assert result.result == Result.RESULT_OK
    assert (h.sim.device.x, h.sim.device.t) == (0.0, t)
    # Time: back to 0, and /clock with it.
    request = srv.ResetSimulation.Request(scope=srv.ResetSimulation.Request.SCOPE_TIME)
    assert h.call(srv.ResetSimulation, 'corexy_sim/reset_simulation',
                  request).result.result == Result.RESULT_OK
    assert h.sim.device.t == 0.0
    h.call(srv.StepSimulation, 'corexy_sim/step_simulation', srv.StepSimulation.Request(steps=3))
    assert h.wait_for(lambda: clocks and clocks[-1].clock.sec == 0
                      and clocks[-1].clock.nanosec == 3_000_000)
    request = srv.ResetSimulation.Request(scope=srv.ResetSimulation.Request.SCOPE_SPAWNED)
    assert h.call(srv.ResetSimulation, 'corexy_sim/reset_simulation',
                  request).result.result == Result.RESULT_FEATURE_UNSUPPORTED
    assert set_state(SimulationState.STATE_STOPPED).result == Result.RESULT_OK
    assert state() == SimulationState.STATE_STOPPED
    assert set_state(SimulationState.STATE_STOPPED).result == \
        srv.SetSimulationState.Response.ALREADY_IN_TARGET_STATE
    assert set_state(SimulationState.STATE_PLAYING).result == Result.RESULT_OK
    assert h.wait_for(lambda: h.sim.device.step_count > 10)
    # The node's own services still work alongside.
    assert h.call(SetBool, 'corexy_sim/set_paused', SetBool.Request(data=True)).success
    assert state() == SimulationState.STATE_PAUSED


def test_simulate_steps_action_with_feedback_and_cancel(harness):
    _sim_interfaces()
    from rclpy.action import ActionClient
    from simulation_interfaces.action import SimulateSteps
    from simulation_interfaces.msg import Result
    h = harness(lockstep=True)
    client = ActionClient(h.tester, SimulateSteps, 'corexy_sim/simulate_steps')
    assert h.wait_for(client.server_is_ready)
    feedback = []
    goal = client.send_goal_async(SimulateSteps.Goal(steps=450),
                                  feedback_callback=lambda f: feedback.append(f.feedback))
    assert h.wait_for(goal.done)
    handle = goal.result()
    assert handle.accepted
    result = handle.get_result_async()
    assert h.wait_for(result.done, timeout=10.0)
    assert result.result().result.result.result == Result.RESULT_OK
    assert h.sim.device.step_count == 450
    assert h.wait_for(lambda: feedback and feedback[-1].remaining_steps == 0)
    assert feedback[-1].completed_steps == 450 and len(feedback) >= 4
    # A long goal canceled on the way stops early.
    goal = client.send_goal_async(SimulateSteps.Goal(steps=10_000_000))
    assert h.wait_for(goal.done)
    handle = goal.result()
    assert h.wait_for(lambda: h.sim.device.step_count > 1000)
    cancel = handle.cancel_goal_async()
    assert h.wait_for(cancel.done)
    result = handle.get_result_async()
    assert h.wait_for(result.done, timeout=10.0)
    assert 1000 < h.sim.device.step_count < 10_000_000
    client.destroy()


def test_the_timer_controller_acts_on_the_newest_state(harness):
    # States that came while its executor was held up (a loaded machine): the timer
    # controller's first take is the newest of them, not the oldest of a queue.
    from corexy_sim.ros.p_controller import PController
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor as Executor
    h = harness()
    # In a namespace of its own: only this test's poses reach it, not the sim's.
    controller = PController(context=h.context, namespace='lone')
    executor = Executor(context=h.context)
    executor.add_node(controller)
    pub = h.tester.create_publisher(PoseStamped, '/lone/collar/pose',
                                    QoSProfile(depth=100,
                                               reliability=ReliabilityPolicy.RELIABLE))
    try:
        assert wait_for(executor, lambda: pub.get_subscription_count() == 1, 10.0)
        for k in range(1, 21):
            msg = PoseStamped()
            msg.pose.position.x = 0.001 * k
            pub.publish(msg)
        assert pub.wait_for_all_acked(Duration(seconds=10))
        executor.spin_once(timeout_sec=5.0)
        assert controller.x == 0.02, controller.x
    finally:
        executor.remove_node(controller)
        controller.destroy_node()
        executor.shutdown()


def test_step_on_command_closed_loop_is_bit_identical(harness):
    from corexy_sim.ros.p_controller import PController
    h = harness(lockstep=True, lockstep_steps=4, step_on_command=True, command_timeout=0.0)
    runs = []
    for run in range(2):
        controller = PController(context=h.context, parameter_overrides=[
            Parameter('lockstep', value=True), Parameter('control_period', value=0.004),
            Parameter('goal_x', value=0.05), Parameter('goal_y', value=-0.03)])
        h.executor.add_node(controller)
        start = len(h.poses)
        assert h.wait_for(lambda: len(h.poses) - start >= 1200, timeout=30.0)
        h.executor.remove_node(controller)
        controller.destroy_node()
        h.spin_for(0.1)  # the last period's states
        runs.append([(p.pose.position.x, p.pose.position.y) for p in h.poses[start:]][:1200])
        assert controller.resends == 0
        response = h.call(Trigger, 'corexy_sim/reset', Trigger.Request())
        assert response.success
    assert runs[0] == runs[1]
    assert abs(runs[0][-1][0] - 0.05) < 0.01 and abs(runs[0][-1][1] + 0.03) < 0.01


def test_as_fast_as_possible_runs_ahead_of_the_clock_and_drops_nothing(harness):
    from rosgraph_msgs.msg import Clock
    h = harness(as_fast_as_possible=True, publish_clock=True, command_timeout=0.0)
    clocks = []
    h.tester.create_subscription(Clock, '/clock', clocks.append, 1000)
    h.command(OUTSIDE)
    start_steps, start = h.sim.schedule.steps, time.monotonic()
    h.spin_for(1.0)
    steps = h.sim.schedule.steps - start_steps
    elapsed = time.monotonic() - start
    t_end = h.sim.device.t
    # Ahead of the wall clock, which real-time stepping never is.  By how much depends
    # on the machine and its load, and here the test's own subscriptions share the
    # process (and the GIL) with the stepping: bench/measure_node.py --fast measures it.
    assert steps * 0.001 > 1.02 * elapsed
    assert h.sim.schedule.dropped_steps == 0
    # /clock follows the steps (the subscriber here may lag behind, not the sim).
    assert h.wait_for(lambda: clocks and clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9
                      >= t_end, timeout=10.0)
    stamps = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))  # /clock advances, step by step
    assert h.accepted(1)  # commands still get in between chunks


def test_diagnostics_status_is_named_by_the_full_node_name(harness):
    from diagnostic_msgs.msg import DiagnosticArray
    h = harness(namespace='machine_1', diagnostics_period=0.1)
    names = []
    h.tester.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda a: names.extend(s.name for s in a.status), 10)
    assert h.wait_for(lambda: names)
    assert set(names) == {'/machine_1/corexy_sim'}


_BLOCK_SIM_INTERFACES = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] == 'simulation_interfaces':
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
from corexy_sim.ros.node import main
main(sys.argv[1:])
"""


def test_node_starts_without_simulation_interfaces_and_says_what_is_off(harness):
    # The package blocked from import, as where it is not installed.
    import os
    import signal
    proc = subprocess.Popen([sys.executable, '-c', _BLOCK_SIM_INTERFACES, '--ros-args', '-r',
                             '__ns:=/no_sim_interfaces'], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=dict(os.environ))
    try:
        h = harness(namespace='no_sim_interfaces_tester')
        client = h.tester.create_client(Trigger, '/no_sim_interfaces/corexy_sim/reset')
        assert h.wait_for(client.service_is_ready, timeout=20.0)
        future = client.call_async(Trigger.Request())
        assert h.wait_for(future.done) and future.result().success
        names = [n for n, _ in h.tester.get_service_names_and_types()
                 if n.startswith('/no_sim_interfaces/')]
        assert not any('simulation' in n for n in names), names
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    assert 'simulation_interfaces is not installed' in out and 'step_simulation' in out, out
    assert proc.returncode == 0, out


# -- the JointState (ros2_control JointStateTopicSystem) protocol -------------------------

def joint_command(names, effort, position=()):
    from sensor_msgs.msg import JointState
    msg = JointState()
    msg.name = list(names)
    msg.effort = [float(v) for v in effort]
    msg.position = [float(v) for v in position]
    return msg


def joint_command_publisher(h, topic='joint_commands'):
    from sensor_msgs.msg import JointState
    # As JointStateTopicSystem publishes: rclcpp::QoS(1), reliable, volatile.
    pub = h.tester.create_publisher(JointState, topic, 1)
    assert h.wait_for(lambda: pub.get_subscription_count() > 0)
    return pub


def test_joint_state_commands_drive_the_motors_by_name(harness):
    h = harness()
    pub = joint_command_publisher(h)
    pub.publish(joint_command(['motor_2', 'motor_1'], [2.0, 3.0]))
    assert h.accepted(1)
    assert h.wait_for(lambda: (h.sim.device.v1, h.sim.device.v2) == (3.0, 2.0))
    # |v1 + v2| = 5 V > 2.80 V: the collar leaves the dead zone along +x.
    assert h.wait_for(lambda: h.poses and h.poses[-1].pose.position.x > 1e-3)
    pub.publish(joint_command(['motor_2'], [3.0]))  # motor_1 keeps its 3 V
    assert h.accepted(2)
    assert h.wait_for(lambda: (h.sim.device.v1, h.sim.device.v2) == (3.0, 3.0))


def test_bad_joint_state_commands_are_rejected_with_the_array_ones(harness):
    h = harness(command_timeout=0.0)
    pub = joint_command_publisher(h)
    pub.publish(joint_command(['motor_1', 'motor_2'], INSIDE))
    assert h.accepted(1)
    bad = (joint_command(['motor_1', 'motor_2'], [math.nan, 1.0]),
           joint_command(['motor_1', 'motor_2'], [1.0]),
           joint_command(['motor_1', 'motor_2', 'gantry_y', 'collar_x'], [1.0, 1.0]),
           joint_command(['motor_1', 'motor_2'], [1.0, 1.0], position=[0.0, 0.0]))
    for msg in bad:
        pub.publish(msg)
        h.spin_for(0.02)
    h.command([math.inf, 0.0])
    assert h.wait_for(lambda: h.sim.guard.rejected_commands == 5)
    h.spin_for(0.05)
    assert (h.sim.device.v1, h.sim.device.v2) == tuple(INSIDE)
    assert h.sim.stats()['accepted_commands'] == 1


def test_joint_states_carry_motors_and_axes_aligned(harness):
    from sensor_msgs.msg import JointState
    h = harness()
    joints = []
    h.tester.create_subscription(JointState, 'joint_states', joints.append, 100)
    h.command([3.0, 1.0])
    assert h.wait_for(lambda: joints and joints[-1].position[3] > 1e-3 and h.poses)
    msg = joints[-1]
    assert list(msg.name) == ['motor_1', 'motor_2', 'gantry_y', 'collar_x']
    assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 4
    r = h.sim.device.params.pulley_radius
    theta_1, theta_2, y, x = msg.position
    assert x == pytest.approx(r * (theta_1 + theta_2) / 2.0, rel=1e-9)
    assert y == pytest.approx(r * (theta_1 - theta_2) / 2.0, rel=1e-9)
    assert list(msg.effort[:2]) == [3.0, 1.0]
    p = h.sim.device.params
    gain = p.torque_constant / p.motor_resistance
    assert msg.effort[2] == pytest.approx(gain * (3.0 - 1.0) / r, rel=1e-12)   # gantry_y [N]
    assert msg.effort[3] == pytest.approx(gain * (3.0 + 1.0) / r, rel=1e-12)   # collar_x [N]
    # The pose of the same step may be taken by this executor after the joint states.
    assert h.wait_for(lambda: any(p.header.stamp == msg.header.stamp for p in h.poses))
    pose = next(p for p in reversed(h.poses) if p.header.stamp == msg.header.stamp)
    assert (pose.pose.position.x, pose.pose.position.y) == (x, y)


def test_joint_topic_names_are_parameters(harness):
    from sensor_msgs.msg import JointState
    h = harness(joint_commands_topic='sim/joint_commands', joint_states_topic='sim/joint_states')
    joints = []
    h.tester.create_subscription(JointState, 'sim/joint_states', joints.append, 100)
    pub = joint_command_publisher(h, 'sim/joint_commands')
    pub.publish(joint_command(['motor_1', 'motor_2'], [3.0, 3.0]))
    assert h.accepted(1)
    assert h.wait_for(lambda: joints and joints[-1].effort[0] == 3.0)

    def topics():
        return {name for name, _ in h.sim.get_publisher_names_and_types_by_node(
            'corexy_sim', '/')}
    # The graph may still hold the entry of an earlier test's /corexy_sim for a moment
    # (and discovery is slow on a loaded machine).
    assert h.wait_for(lambda: '/sim/joint_states' in topics(), timeout=20.0)
    assert '/joint_states' not in topics()


def test_stamped_joint_commands_report_their_latency(harness):
    h = harness()
    pub = joint_command_publisher(h)
    for _ in range(5):
        msg = joint_command(['motor_1', 'motor_2'], [0.5, 0.5])
        msg.header.stamp = h.tester.get_clock().now().to_msg()  # the system clock
        pub.publish(msg)
        h.spin_for(0.02)
    assert h.wait_for(lambda: h.sim.stats()['command_latency_count'] >= 3)
    stats = h.sim.stats()
    # From the stamp to the first tick stepping with it: at most a timer period plus
    # the delivery, here well under 0.1 s even on a loaded machine.
    assert 0.0 <= stats['command_latency_mean'] <= stats['command_latency_max'] < 0.1


# -- command intake under load, the hardware-interface state ------------------------------


def test_rclpy_serialized_commands_decode_field_for_field():
    # The decoder against rclpy's own serializer (the bytes a raw subscription hands over).
    from corexy_sim.ros.command_cdr import decode_float64_array, decode_joint_state
    from rclpy.serialization import serialize_message
    msg = joint_command(['motor_2', 'motor_1', 'ß'], [-0.0, 1e308, 5e-324], position=[math.nan])
    msg.velocity = [math.inf]
    msg.header.stamp.sec, msg.header.stamp.nanosec = -3, 999_999_999
    msg.header.frame_id = 'base_link'
    got = decode_joint_state(serialize_message(msg))
    assert got.stamp_ns == -3 * 1_000_000_000 + 999_999_999
    assert got.name == ('motor_2', 'motor_1', 'ß')
    assert [math.copysign(1.0, v) for v in got.effort[:1]] == [-1.0]
    assert got.effort == tuple(msg.effort) and got.velocity == (math.inf,)
    assert len(got.position) == 1 and math.isnan(got.position[0])
    array = Float64MultiArray(data=[2.5, -1.0, 7.0])
    assert decode_float64_array(serialize_message(array)) == (2.5, -1.0, 7.0)


def _paced(publish, rate, seconds):
    """Call ``publish()`` at ``rate`` [Hz] on an absolute schedule for ``seconds``; count."""
    start = time.monotonic()
    n = 0
    while True:
        due = int((time.monotonic() - start) * rate)
        if (time.monotonic() - start) >= seconds:
            return n
        while n < due:
            publish()
            n += 1
        time.sleep(0.0005)


def test_commands_are_taken_while_the_executor_is_starved(harness):
    # Nobody spins the executor here: the stepping thread takes the commands itself,
    # so a controller that keeps publishing never trips the watchdog, and one that
    # stops gives 0 V within command_timeout plus one tick.
    from sensor_msgs.msg import JointState
    timeout = 0.05
    h = harness(command_timeout=timeout)
    pub = joint_command_publisher(h)
    h.executor.remove_node(h.sim)  # the sim node's executor now never runs
    msg = JointState(name=['motor_1', 'motor_2'], effort=OUTSIDE)
    sent = _paced(lambda: pub.publish(msg), 250.0, 1.0)
    assert sent >= 240
    assert wait_for_value(lambda: h.sim.guard.accepted_commands, sent, 1.0)
    assert h.sim.guard.watchdog_trips == 0 and h.sim.guard.rejected_commands == 0
    last = h.sim.guard._command_wall
    deadline = time.monotonic() + 2.0
    while not h.sim.guard.watchdog_tripped and time.monotonic() < deadline:
        time.sleep(0.0005)
    tripped = time.monotonic()
    assert h.sim.guard.watchdog_trips == 1
    # One tick is timer_period; the slack covers this process's own scheduling.
    assert timeout <= tripped - last <= timeout + h.sim.timer_period + 0.03
    age = h.sim.stats()['watchdog_trip_age']
    assert timeout <= age <= timeout + h.sim.timer_period + 0.03
    assert h.sim.device.v1 == 0.0 or h.sim.guard.voltages == (0.0, 0.0)


def wait_for_value(get, value, timeout):
    deadline = time.monotonic() + timeout
    while get() != value and time.monotonic() < deadline:
        time.sleep(0.005)
    return get() == value


def test_a_flood_of_bad_commands_does_not_displace_the_good_ones(harness):
    # 5 kHz of bogus JointState (pre-serialized, as a cheap flooder sends them) on
    # the command topic while a controller sends 250 Hz: every good command is
    # accepted, every bogus one rejected and counted, no trip, no dropped step.
    import threading
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    h = harness(command_timeout=0.05)
    good_pub = joint_command_publisher(h)
    bogus_pub = h.tester.create_publisher(JointState, 'joint_commands', 10)
    bogus = serialize_message(JointState(name=['bogus'], effort=[1.0]))
    good = JointState(name=['motor_1', 'motor_2'], effort=INSIDE)
    h.executor.remove_node(h.sim)
    counts = {}
    s, schedule = h.sim.guard, h.sim.schedule

    def flood_between_good_commands():
        time.sleep(0.2)
        counts['bogus'] = _paced(lambda: bogus_pub.publish(bogus), 5000.0, 1.0)
    flood = threading.Thread(target=flood_between_good_commands)
    dropped0 = schedule.dropped_steps
    flood.start()
    counts['good'] = _paced(lambda: good_pub.publish(good), 250.0, 1.5)
    assert wait_for_value(lambda: s.accepted_commands, counts['good'], 0.03), (
        s.accepted_commands, counts)
    trips = s.watchdog_trips  # before the watchdog sees the controller stopped
    flood.join()
    assert counts['bogus'] > 4000
    # The bogus ones reach the node and are rejected (a few may be lost on the way at
    # a high load: best effort); the good ones above were every one accepted.
    assert wait_for_value(lambda: s.rejected_commands >= 0.95 * counts['bogus'], True, 2.0), (
        s.rejected_commands, counts)
    assert trips == 0 and schedule.dropped_steps == dropped0
    assert 'does not drive' in s.last_reject_reason


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_hardware_states_come_at_their_rate_on_the_sim_time_grid(harness):
    # Real time: at most one per 4 ms period of sim time (the newest state of the
    # tick that reaches it; one tick that catches up several periods publishes once),
    # the same state as the every-step topic at that stamp, and rate 0 stops them.
    # How many a tick publishes is checked on an exact grid in lockstep (below): in
    # real time the count depends on how often the machine lets the ticks run.
    from sensor_msgs.msg import JointState
    h = harness(hardware_states_rate=250.0, hardware_states_topic='sim/hardware')
    hardware, full = [], []
    h.tester.create_subscription(JointState, 'sim/hardware', hardware.append, 1000)
    h.tester.create_subscription(JointState, 'joint_states', full.append, 1000)
    h.command(OUTSIDE)
    assert h.wait_for(lambda: len(hardware) > 60, timeout=30.0), len(hardware)
    stamps = [_stamp_ns(m) for m in hardware]
    periods = [t // 4_000_000 for t in stamps]
    assert all(b > a for a, b in zip(periods, periods[1:])), stamps[:10]
    # Paused, so that this executor catches up with the 1 kHz topic's backlog (a
    # loaded machine); sim time then stays at `paused`.
    assert h.call(SetBool, '/corexy_sim/set_paused', SetBool.Request(data=True)).success
    with h.sim._lock:
        paused = stamp_ns(h.sim.device.t)

    def shared():
        by_stamp = {_stamp_ns(m): m for m in full}
        return [(m, by_stamp[_stamp_ns(m)]) for m in hardware if _stamp_ns(m) in by_stamp]
    assert h.wait_for(lambda: len(shared()) >= 20, timeout=30.0)
    assert all(list(a.position) == list(b.position) and list(a.effort) == list(b.effort)
               for a, b in shared())
    # Refused: a negative or NaN rate; 0 stops it.
    for bad in (-1.0, math.nan):
        result = h.sim.set_parameters([Parameter('hardware_states_rate', value=bad)])[0]
        assert not result.successful and 'hardware_states_rate' in result.reason
    assert h.sim.set_parameters([Parameter('hardware_states_rate', value=0.0)])[0].successful
    assert h.call(SetBool, '/corexy_sim/set_paused', SetBool.Request(data=False)).success
    # Judged by stamps, not by arrival: whatever was in flight at the pause carries a
    # stamp up to `paused`; 100 steps later on the every-step topic, none after it.
    assert h.wait_for(lambda: full and _stamp_ns(full[-1]) > paused + 100_000_000, 30.0)
    h.spin_for(0.1)
    assert max(_stamp_ns(m) for m in hardware) <= paused, (paused, _stamp_ns(hardware[-1]))


def test_hardware_states_in_lockstep_are_the_first_state_of_each_period(harness):
    # Ticks of 3 steps (1 ms each) against a 4 ms period: a tick publishes its last
    # state exactly when it reaches a period no tick reached before (the first tick
    # always), i.e. at 3, 6, 9, 12, 18, 21, 24, 30, 33, 36, 42 ... ms.  The steps
    # come only on request, so this is the grid whatever the machine's load.
    from sensor_msgs.msg import JointState
    h = harness(lockstep=True, lockstep_steps=3, hardware_states_rate=250.0,
                hardware_states_topic='sim/hardware')
    hardware, full = [], []
    h.tester.create_subscription(JointState, 'sim/hardware', hardware.append, 1000)
    h.tester.create_subscription(JointState, 'joint_states', full.append, 1000)
    h.command(OUTSIDE)
    assert h.accepted(1)
    ticks = 40
    for _ in range(ticks):
        response = h.call(Trigger, 'corexy_sim/step', Trigger.Request())
        assert response.success, response.message
    ends = [3_000_000 * k for k in range(1, ticks + 1)]
    expected = [t for k, t in enumerate(ends)
                if k == 0 or t // 4_000_000 > ends[k - 1] // 4_000_000]
    assert expected[:8] == [3_000_000, 6_000_000, 9_000_000, 12_000_000, 18_000_000,
                            21_000_000, 24_000_000, 30_000_000]
    # (Not asserted: too few or too many show in the comparison below.)
    h.wait_for(lambda: len(full) == 3 * ticks and len(hardware) >= len(expected), 30.0)
    h.spin_for(0.1)
    assert [_stamp_ns(m) for m in hardware] == expected
    by_stamp = {_stamp_ns(m): m for m in full}
    assert all(list(m.position) == list(by_stamp[_stamp_ns(m)].position) for m in hardware)


def test_publishers_created_at_run_time_publish_and_the_loop_lets_go(harness):
    # /clock and the hardware-interface states start off; switched on while the
    # stepping loop runs (which holds the handles it publishes on), they publish
    # every step / at their rate, and destroying the node stops the loop cleanly.
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    # At a tenth of real time: this one process both publishes and takes all six
    # per-step topics, and at load 7-10 its executor fell so far behind at 1 kHz
    # that it took one /clock in 40-140 (reliable, but KEEP_LAST: a reader that far
    # behind loses the oldest).  Every step is still a step at 100 Hz.
    h = harness(publish_clock=False, hardware_states_rate=0.0, real_time_factor=0.1)
    clocks, hardware = [], []
    h.tester.create_subscription(Clock, '/clock', clocks.append, 1000)
    h.tester.create_subscription(JointState, 'hardware_joint_states', hardware.append, 1000)
    h.spin_for(0.3)
    assert clocks == [] and hardware == []
    assert all(r.successful for r in h.sim.set_parameters(
        [Parameter('publish_clock', value=True),
         Parameter('hardware_states_rate', value=100.0)]))
    assert h.wait_for(lambda: len(clocks) > 200 and len(hardware) > 20, timeout=30.0)
    ns = [c.clock.sec * 10 ** 9 + c.clock.nanosec for c in clocks]
    gaps = [(a, b - a) for a, b in zip(ns, ns[1:]) if b - a != 1_000_000]
    assert not gaps, (len(ns), gaps[:10])  # every step, in order
    h.sim.destroy_node()
    assert not h.sim._thread.is_alive()
