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
The node under the ros2_control stack: measurements and a recorded trajectory run.

Starts ``ros2 launch corexy_sim control.launch.py`` (sim_node at 1 kHz, the
controller manager at 250 Hz), waits for the controllers and then:

``measure``
    drives ``effort_controller/commands`` with a new voltage every 0.1 s (outside
    the dead zone, alternating in sign) for ``--seconds`` and reports the CPU
    share of the sim_node process (/proc/PID/stat, all threads), its dropped
    steps and the command-to-motion latency, all from the node's /diagnostics:
    ``command_latency_*`` is the time from the stamp JointStateTopicSystem puts
    on each JointState command (in its ``write()``, every control cycle) to the
    first tick of the node that steps with it.
``track``
    switches to joint_trajectory_controller, sends FollowJointTrajectory goals
    and records its ``controller_state`` (reference, feedback, error, output) and
    the node's ``dead_zone`` status to a CSV for ``docs/readme/make_control.py``.

Needs a sourced ROS 2 Jazzy with the ros2_control packages and the package
built (see .ci/ros_tests.sh)::

    python3 bench/control_stack.py measure --seconds 60
    python3 bench/control_stack.py track --out docs/figures/control_tracking.csv
"""

import argparse
import csv
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from typing import Dict, List

from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTrajectoryControllerState
from controller_manager_msgs.srv import ListControllers
from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.action import ActionClient
from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectoryPoint

NS_PER_S = 1_000_000_000


def stamp_s(stamp) -> float:
    """Return a builtin_interfaces/Time as seconds."""
    return stamp.sec + stamp.nanosec / NS_PER_S


def cpu_seconds(pid: int) -> float:
    """Return user + system CPU time [s] of a process and its threads."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def child_pid(parent: int, needle: str) -> int:
    """Return the pid of the descendant of ``parent`` whose command line holds ``needle``."""
    todo, seen = [parent], set()
    while todo:
        pid = todo.pop()
        out = subprocess.run(['pgrep', '-P', str(pid)], capture_output=True, text=True)
        for child in (int(p) for p in out.stdout.split()):
            if child in seen:
                continue
            seen.add(child)
            with open(f'/proc/{child}/cmdline', 'rb') as f:
                if needle.encode() in f.read():
                    return child
            todo.append(child)
    raise RuntimeError(f'no process {needle!r} under pid {parent}')


class Stack:
    """``ros2 launch corexy_sim control.launch.py`` in its own process group."""

    def __init__(self, *arguments: str):
        self.process = subprocess.Popen(['ros2', 'launch', 'corexy_sim', 'control.launch.py',
                                         *arguments], start_new_session=True,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def stop(self) -> None:
        """SIGINT to the launch's process group (ours), SIGKILL after 15 s."""
        try:
            os.killpg(self.process.pid, signal.SIGINT)
            self.process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


class Client:
    """The bench's node: subscriptions, service calls and spinning."""

    def __init__(self):
        rclpy.init()
        self.node = rclpy.create_node('corexy_control_bench')
        self.diagnostics: Dict[str, str] = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 10)

    def _diag(self, array) -> None:
        for status in array.status:
            if status.name.endswith('corexy_sim'):
                self.diagnostics.update({kv.key: kv.value for kv in status.values})

    def spin_until(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.01)
        return predicate()

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def call(self, srv_type, name: str, request, timeout: float = 30.0):
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise RuntimeError(f'no service {name}')
            future = client.call_async(request)
            if not self.spin_until(future.done, timeout):
                raise RuntimeError(f'no response from {name}')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def wait_for_controllers(self, expected: Dict[str, str], timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                states = {c.name: c.state for c in self.call(
                    ListControllers, '/controller_manager/list_controllers',
                    ListControllers.Request(), timeout=10.0).controller}
            except RuntimeError:
                states = {}
            if all(states.get(k) == v for k, v in expected.items()):
                return
            self.spin_for(0.5)
        raise RuntimeError(f'controllers not {expected}')

    def fresh_diagnostics(self) -> Dict[str, str]:
        self.diagnostics.clear()
        if not self.spin_until(lambda: 'steps' in self.diagnostics, 5.0):
            raise RuntimeError('no /diagnostics from the node')
        return dict(self.diagnostics)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown()


def measure(args) -> dict:
    """Run the stack with the effort controller; return CPU, drops and latency."""
    stack = Stack('active_controller:=effort_controller')
    bench = Client()
    windows: List[Dict[str, str]] = []   # one /diagnostics status per second
    bench.node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda a: windows.extend({kv.key: kv.value for kv in s.values} for s in a.status
                                 if s.name.endswith('corexy_sim')), 10)
    pub = bench.node.create_publisher(Float64MultiArray, 'effort_controller/commands', 10)
    try:
        bench.wait_for_controllers({'joint_state_broadcaster': 'active',
                                    'effort_controller': 'active'})
        bench.spin_for(args.warmup)
        pid = child_pid(stack.process.pid, 'sim_node')
        d0 = bench.fresh_diagnostics()
        windows.clear()
        cpu0, wall0 = cpu_seconds(pid), time.monotonic()
        k = 0
        while time.monotonic() < wall0 + args.seconds:
            # A new voltage every 0.1 s, alternating in sign, outside the dead zone
            # (|v1 + v2| > 2.80 V): the physics keeps sliding both ways.
            k += 1
            v = 3.0 * (1 if (k // 5) % 2 else -1)
            pub.publish(Float64MultiArray(data=[v, v]))
            bench.spin_for(0.1)
        cpu1, wall1 = cpu_seconds(pid), time.monotonic()
        d1 = bench.fresh_diagnostics()
    finally:
        bench.close()
        stack.stop()
    counted = [w for w in windows if int(w.get('command_latency_count', '0')) > 0]
    count = sum(int(w['command_latency_count']) for w in counted)
    mean = sum(float(w['command_latency_mean']) * int(w['command_latency_count'])
               for w in counted) / count
    maxima = sorted(float(w['command_latency_max']) for w in counted)
    span = wall1 - wall0
    return {
        'wall_s': span,
        'cpu_percent_of_one_core': 100.0 * (cpu1 - cpu0) / span,
        'steps': int(d1['steps']) - int(d0['steps']),
        'sim_s': float(d1['sim_time']) - float(d0['sim_time']),
        'dropped_steps': int(d1['dropped_steps']) - int(d0['dropped_steps']),
        'max_steps_per_tick': int(d1['max_steps_per_tick']),
        'rejected_commands': int(d1['rejected_commands']) - int(d0['rejected_commands']),
        'accepted_commands': int(d1['accepted_commands']) - int(d0['accepted_commands']),
        # The node's own measurement: JointState stamp -> first tick stepping with it.
        'command_latency': {'commands': count, 'mean_ms': 1e3 * mean,
                            'median_of_1s_maxima_ms': 1e3 * statistics.median(maxima),
                            'max_ms': 1e3 * maxima[-1]},
        'machine': f'{os.cpu_count()} CPUs, {_cpu_model()}, load average at the end '
                   f'{os.getloadavg()[0]:.1f}',
    }


def _cpu_model() -> str:
    with open('/proc/cpuinfo') as f:
        for line in f:
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    return 'unknown CPU'


def track(args) -> None:
    """Run trajectory goals through the stack and write the controller state to a CSV."""
    extra = [f'controllers_file:={args.controllers_file}'] if args.controllers_file else []
    stack = Stack('active_controller:=joint_trajectory_controller', *extra)
    bench = Client()
    rows: List[list] = []
    dead_zone: Dict[str, float] = {}
    # The goal in force: target motor angles [rad] and the end of its trajectory (stamp
    # [s]).  After a goal succeeds JTC holds where the joints are, so its own error is 0
    # from then on; the plot measures the residual against the target instead.
    active = {'goal': [float('nan')] * 2, 'end': float('nan')}

    def on_state(msg) -> None:
        # output is empty on the cycles where the controller writes no command.
        output = list(msg.output.effort) or [float('nan')] * 2
        rows.append([stamp_s(msg.header.stamp), *msg.reference.positions,
                     *msg.feedback.positions, *msg.error.positions, *output, *active['goal'],
                     active['end']])

    def on_dead_zone(msg) -> None:
        labels = msg.layout.dim[0].label.split(',')
        dead_zone.update(zip(labels, msg.data))

    bench.node.create_subscription(JointTrajectoryControllerState,
                                   'joint_trajectory_controller/controller_state', on_state,
                                   1000)
    bench.node.create_subscription(Float64MultiArray, 'dead_zone', on_dead_zone, 10)
    latest: Dict[str, JointState] = {}
    bench.node.create_subscription(JointState, 'joint_states',
                                   lambda m: latest.update(joints=m), 10)
    try:
        bench.wait_for_controllers({'joint_state_broadcaster': 'active',
                                    'joint_trajectory_controller': 'active'})
        bench.spin_until(lambda: 'voltage_bound_sum' in dead_zone and 'joints' in latest, 10.0)
        client = ActionClient(bench.node, FollowJointTrajectory,
                              'joint_trajectory_controller/follow_joint_trajectory')
        client.wait_for_server(timeout_sec=10.0)
        rows.clear()
        results = []
        r = args.pulley_radius
        for dx, dy, duration, hold in ((0.05, 0.02, 1.5, 2.5), (0.002, -0.001, 0.5, 2.5)):
            joints = latest['joints']
            names = list(joints.name)
            now = [joints.position[names.index(n)] for n in ('motor_1', 'motor_2')]
            goal = FollowJointTrajectory.Goal()
            goal.trajectory.joint_names = ['motor_1', 'motor_2']
            target = [now[0] + (dx + dy) / r, now[1] + (dx - dy) / r]
            goal.trajectory.points = [JointTrajectoryPoint(
                positions=target, velocities=[0.0, 0.0],
                time_from_start=Duration(seconds=duration).to_msg())]
            active.update(goal=target, end=time.time() + duration)
            sent = client.send_goal_async(goal)
            bench.spin_until(sent.done, 10.0)
            result = sent.result().get_result_async()
            bench.spin_until(result.done, duration + 10.0)
            results.append((dx, dy, result.result().result.error_code))
            bench.spin_for(hold)
    finally:
        bench.close()
        stack.stop()
    with open(args.out, 'w', newline='') as f:
        f.write(f'# corexy_sim control.launch.py, joint_trajectory_controller goals '
                f'(dx, dy [m], error_code): {results}; '
                f"voltage_bound_sum {dead_zone['voltage_bound_sum']!r} V, "
                f"voltage_bound_diff {dead_zone['voltage_bound_diff']!r} V\n")
        writer = csv.writer(f)
        writer.writerow(['t', 'ref_1', 'ref_2', 'pos_1', 'pos_2', 'err_1', 'err_2', 'u_1',
                         'u_2', 'goal_1', 'goal_2', 'goal_end'])
        # Stamps to the microsecond, the rest to 7 significant digits (far below the noise).
        writer.writerows([f'{row[0]:.6f}'] + [f'{v:.7g}' for v in row[1:]] for row in rows)
    print(f'{len(rows)} controller states -> {args.out}; goals {results}')


def main() -> int:
    """Parse the command line and run one mode."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='mode', required=True)
    m = sub.add_parser('measure', help='CPU, dropped steps and latency under the stack')
    m.add_argument('--seconds', type=float, default=60.0)
    m.add_argument('--warmup', type=float, default=5.0)
    m.add_argument('--json', help='also write the numbers to this file')
    t = sub.add_parser('track', help='record trajectory goals to a CSV')
    t.add_argument('--out', default='docs/figures/control_tracking.csv')
    t.add_argument('--pulley-radius', type=float, default=0.05)
    t.add_argument('--controllers-file', help='instead of the installed config/controllers.yaml')
    args = parser.parse_args()
    if args.mode == 'measure':
        numbers = measure(args)
        print(json.dumps(numbers, indent=2))
        if args.json:
            with open(args.json, 'w') as f:
                json.dump(numbers, f, indent=2)
    else:
        track(args)
    return 0


if __name__ == '__main__':
    sys.exit(main())
