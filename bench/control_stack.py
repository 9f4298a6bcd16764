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
    the dead zone, alternating in sign) for ``--seconds`` per ``--load`` phase
    (idle, stress-ng CPU hogs, memory and I/O pressure, many short processes, or
    a flood of bogus JointState commands) and reports
    the CPU share of sim_node, ros2_control_node and robot_state_publisher
    (/proc/PID/stat, all threads), the node's accepted and rejected commands per
    second, watchdog trips and dropped steps and the command-to-motion latency,
    all from the node's /diagnostics: ``command_latency_*`` is the time from the
    stamp JointStateTopicSystem puts on each JointState command (in its
    ``write()``, every control cycle) to the first tick of the node that steps
    with it.  ``--kill-controller`` then kills ros2_control_node and times the
    0 V.
``floor``
    the stack as shipped against ``hardware:=mock`` (the same joints and
    controllers on ros2_control's mock_components/GenericSystem, no sim_node),
    alternately, ``--rounds`` rounds of ``--seconds``: each process's CPU and its
    threads' split (CPU and wake-ups a second, from /proc/PID/task), the effort
    controller driven as in ``measure``.
``ab``
    the same for any ``--variant NAME:ITEMS`` (launch arguments ``a:=b`` and
    ``env:KEY=VALUE``), alternately: the A/B of a change to the stack.
``track``
    switches to joint_trajectory_controller, sends FollowJointTrajectory goals
    and records its ``controller_state`` (reference, feedback, error, output) and
    the node's ``dead_zone`` status to a CSV for ``docs/readme/make_control.py``.

Needs a sourced ROS 2 Jazzy with the ros2_control packages and the package
built (see .ci/ros_tests.sh)::

    python3 bench/control_stack.py measure --seconds 60
    python3 bench/control_stack.py measure --seconds 60 --load cpu vm-io procs --kill-controller
    python3 bench/control_stack.py measure --seconds 30 --load flood --flood-rate 5000
    python3 bench/control_stack.py track --out docs/figures/control_tracking.csv
    python3 bench/control_stack.py floor --seconds 60 --rounds 2
    python3 bench/control_stack.py ab --variant base: --variant rt0:thread_priority:=0
"""

import argparse
import csv
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Optional

from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTrajectoryControllerState
from controller_manager_msgs.srv import ListControllers
from corexy_sim.ros.scheduling import thread_policies
from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.action import ActionClient
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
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


def _scheduling_params(args) -> List[str]:
    """Return ``params_file:=`` for the node's scheduling parameters, if any is asked."""
    priority = getattr(args, 'thread_priority', 0)
    interval = getattr(args, 'switch_interval', 0.0)
    if not priority and not interval:
        return []
    path = os.path.join(tempfile.mkdtemp(prefix='corexy_bench_'), 'scheduling.yaml')
    with open(path, 'w') as f:
        # Every other parameter keeps its default (the shipped file lists the defaults).
        f.write(f'/**:\n  ros__parameters:\n    thread_priority: {int(priority)}\n'
                f'    switch_interval: {float(interval)}\n')
    return [f'params_file:={path}']


class Stack:
    """``ros2 launch corexy_sim control.launch.py`` in its own process group."""

    def __init__(self, *arguments: str, env: Optional[Dict[str, str]] = None):
        """
        Start the launch.

        :param arguments: its ``a:=b`` arguments
        :param env: variables to set for the launch and its processes (e.g. CYCLONEDDS_URI)
        """
        self.process = subprocess.Popen(['ros2', 'launch', 'corexy_sim', 'control.launch.py',
                                         *arguments], start_new_session=True,
                                        env={**os.environ, **(env or {})},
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
        # Not sys.argv: rcl would read a --variant's a:=b as a remapping rule.
        rclpy.init(args=[sys.argv[0]])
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


#: The stress of each ``--load`` phase: a stress-ng command line, or ``forks`` (a
#: loop starting and ending short processes).  Each runs for the phase only.
LOADS = {
    'idle': None,
    'cpu': ['stress-ng', '--cpu', '4'],
    'vm-io': ['stress-ng', '--vm', '2', '--vm-bytes', '256M', '--io', '2'],
    'procs': ['stress-ng', '--fork', '2', '--exec', '1'],
    'flood': None,  # the bogus-command flooder below, at --flood-rate
}

FLOODER = """
import sys, time
import rclpy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
rate, seconds, topic = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
rclpy.init()
node = rclpy.create_node('corexy_flooder', start_parameter_services=False)
# As fast a publisher as rclpy has: pre-serialized bytes, reliable depth 10.
pub = node.create_publisher(JointState, topic, 10)
data = serialize_message(JointState(name=['bogus'], effort=[1.0]))
time.sleep(1.0)  # discovery
start = time.monotonic()
n = 0
try:
    while True:
        now = time.monotonic() - start
        if now >= seconds:
            break
        # At most 0.1 s of catch-up per pass: a flooder that falls behind on a busy
        # machine still stops on time (and prints its count).
        due = min(int(now * rate), n + max(1, int(rate / 10)))
        while n < due:
            pub.publish(data)
            n += 1
        time.sleep(0.0002)
except KeyboardInterrupt:
    pass
print(n, flush=True)
"""


#: The stall detector: a separate process (SCHED_FIFO when permitted, so that the
#: other processes' CPU load does not delay it) sleeping 1 ms at a time on the
#: steady clock and printing, at the end, every gap longer than ``threshold`` [s]
#: as ``start_monotonic length steal_s``: a gap in it is a stall of the whole
#: machine (the VM not run by its host: /proc/stat steal time, or the kernel), not
#: one process starved.  ``steal_s`` is the steal time of all CPUs read around the gap
#: (from the last read before it, at most 0.1 s earlier, to right after it).
STALL_SAMPLER = """
import os, sys, time
seconds, threshold = float(sys.argv[1]), float(sys.argv[2])
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    policy = 'SCHED_FIFO'
except OSError:
    policy = 'SCHED_OTHER'
hz = os.sysconf('SC_CLK_TCK')
def steal():
    with open('/proc/stat') as f:
        return int(f.readline().split()[8]) / hz
gaps, last_steal, last_read = [], steal(), time.monotonic()
start = last = time.monotonic()
largest = 0.0
try:
    while last - start < seconds:
        time.sleep(0.001)
        now = time.monotonic()
        gap = now - last
        largest = max(largest, gap)
        if gap > threshold:
            s = steal()
            gaps.append((last, gap, s - last_steal))
            last_steal, last_read = s, now
        elif now - last_read >= 0.1:
            last_steal, last_read = steal(), now
        last = now
except KeyboardInterrupt:  # the bench stops it with SIGINT at the end of the phase
    pass
print(policy, largest, flush=True)
for g in gaps:
    print(*g, flush=True)
"""


#: The command sniffer (``--sniff-commands``): a second subscriber of the controller's
#: commands (``sim/joint_commands``, raw bytes, best effort), SCHED_FIFO when permitted,
#: printing at the end every gap longer than ``threshold`` [s] between two arrivals as
#: ``start_monotonic length``.  A watchdog trip of the node with no such gap here was
#: sent on time by the controller and reached the machine: the node did not hear it.
SNIFFER = """
import os, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
seconds, threshold, topic = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    policy = 'SCHED_FIFO'
except OSError:
    policy = 'SCHED_OTHER'
rclpy.init()  # its threads inherit the policy
node = rclpy.create_node('corexy_command_sniffer', start_parameter_services=False)
gaps, state = [], {'last': None, 'count': 0}
def on_command(data):
    now = time.monotonic()
    last = state['last']
    if last is not None and now - last > threshold:
        gaps.append((last, now - last))
    state['last'] = now
    state['count'] += 1
node.create_subscription(JointState, topic, on_command,
                         QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT),
                         raw=True)
end = time.monotonic() + seconds
try:
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
except KeyboardInterrupt:  # the bench stops it with SIGINT at the end of the phase
    pass
print(policy, state['count'], flush=True)
for g in gaps:
    print(*g, flush=True)
"""


def _sniffed(out: str, t0: float, t1: float) -> dict:
    """Parse the command sniffer's output; keep the gaps that started in [t0, t1]."""
    lines = out.split('\n')
    head = lines[0].split() if lines and lines[0].strip() else ['unknown', '0']
    gaps = [tuple(float(x) for x in line.split()) for line in lines[1:] if line.strip()]
    return {'policy': head[0], 'commands': int(head[1]),
            'gaps': [{'t': g[0], 'ms': 1e3 * g[1]} for g in gaps if t0 <= g[0] <= t1]}


def _proc_stat_cpu() -> List[int]:
    """Return the all-CPU line of /proc/stat (user nice system idle iowait irq softirq steal)."""
    with open('/proc/stat') as f:
        return [int(x) for x in f.readline().split()[1:9]]


def _stalls(out: str, t0: float, t1: float) -> dict:
    """Parse the stall sampler's output; keep the gaps that started in [t0, t1]."""
    lines = out.split('\n')
    head = lines[0].split() if lines and lines[0].strip() else ['unknown', 'nan']
    gaps = [tuple(float(x) for x in line.split()) for line in lines[1:] if line.strip()]
    gaps = [g for g in gaps if t0 <= g[0] <= t1]
    return {'policy': head[0], 'largest_gap_ms': 1e3 * float(head[1]),
            'gaps': [{'t': g[0], 'ms': 1e3 * g[1], 'steal_ms': 1e3 * g[2]} for g in gaps]}


class Background:
    """A helper process in its own process group, stopped with the group."""

    def __init__(self, cmd: List[str], capture: bool = False):
        self.process = subprocess.Popen(cmd, start_new_session=True,
                                        stdout=subprocess.PIPE if capture
                                        else subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL, text=True)

    def stop(self, finish: float = 0.0) -> str:
        """
        Stop the group; return what it printed (if captured).

        :param finish: seconds to let it end by itself first (the flooder prints its
            count when done), then SIGINT, then SIGKILL after 10 s
        """
        try:
            self.process.wait(timeout=finish)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(self.process.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
        try:
            out, _ = self.process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            out, _ = self.process.communicate()
        return out or ''


def _loaded(name: str) -> Optional[Background]:
    cmd = LOADS[name]
    if cmd is None:
        return None
    if shutil.which(cmd[0]) is None:
        raise RuntimeError(f'--load {name} needs {cmd[0]} (apt-get install stress-ng)')
    return Background(cmd)


def measure(args) -> dict:
    """
    Run the stack with the effort controller through the phases; return their figures.

    Each phase (``--load`` names, ``--seconds`` each; ``flood`` is a flood of
    bogus JointState commands at ``--flood-rate`` Hz) reports the CPU share of
    sim_node, ros2_control_node and robot_state_publisher (/proc/PID/stat, all
    threads), the node's accepted and rejected commands per second of sim time,
    watchdog trips and dropped steps (from its /diagnostics).  With
    ``--kill-controller``, ros2_control_node is then killed (SIGKILL) and the
    time until the node's applied voltage reads 0 V is reported (as the bench
    sees the motor efforts of ``sim/joint_states``, and as the node's own
    ``watchdog_trip_age``) next to ``command_timeout`` plus one tick.
    """
    # getattr: test_control_load builds its own argument namespace, without this option.
    controllers = getattr(args, 'controllers_file', None)
    extra = [f'controllers_file:={controllers}'] if controllers else []
    stack = Stack('active_controller:=effort_controller',
                  f'command_timeout:={args.command_timeout}', *_scheduling_params(args), *extra)
    bench = Client()
    windows: List[Dict[str, str]] = []   # one /diagnostics status per second

    def on_diagnostics(array) -> None:
        # Each status with the bench's steady time of arrival (to set trips against stalls).
        arrived = time.monotonic()
        windows.extend({'_t': arrived, **{kv.key: kv.value for kv in s.values}}
                       for s in array.status if s.name.endswith('corexy_sim'))

    bench.node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    applied: Dict[str, float] = {}

    def on_joint_states(msg) -> None:
        # effort of the motors = the applied voltage [V].
        if msg.effort[0] == 0.0 and msg.effort[1] == 0.0 and 'zero' not in applied:
            applied['zero'] = time.monotonic()

    pub = bench.node.create_publisher(Float64MultiArray, 'effort_controller/commands', 10)
    phases, policies = [], {}
    try:
        bench.wait_for_controllers({'joint_state_broadcaster': 'active',
                                    'effort_controller': 'active'})
        bench.spin_for(args.warmup)
        pids = {name: child_pid(stack.process.pid, name)
                for name in ('sim_node', 'ros2_control_node', 'robot_state_publisher')}
        policies = {name: thread_policies(pid) for name, pid in pids.items()}
        k = 0
        for load in args.load:
            stress = _loaded(load)
            flood = (Background([sys.executable, '-c', FLOODER, str(args.flood_rate),
                                 str(args.seconds + 2.0), 'sim/joint_commands'], capture=True)
                     if load == 'flood' else None)
            sampler = Background([sys.executable, '-c', STALL_SAMPLER,
                                  str(args.seconds + 15.0),
                                  str(getattr(args, 'stall_threshold', 0.01))],
                                 capture=True)
            sniffer = (Background([sys.executable, '-c', SNIFFER, str(args.seconds + 15.0),
                                   '0.02', 'sim/joint_commands'], capture=True)
                       # Not under the flood: 5000 bogus messages a second would make
                       # it a busy real-time process that starves the others.
                       if getattr(args, 'sniff_commands', False) and load != 'flood'
                       else None)
            try:
                # Load up; the flood and the sniffer discovered.
                bench.spin_for(2.0 if stress or flood or sniffer else 0.0)
                d0 = bench.fresh_diagnostics()
                windows.clear()
                cpu0 = {name: cpu_seconds(pid) for name, pid in pids.items()}
                stat0 = _proc_stat_cpu()
                wall0 = time.monotonic()
                while time.monotonic() < wall0 + args.seconds:
                    # A new voltage every 0.1 s, alternating in sign, outside the dead zone
                    # (|v1 + v2| > 2.80 V): the physics keeps sliding both ways.
                    k += 1
                    v = 3.0 * (1 if (k // 5) % 2 else -1)
                    pub.publish(Float64MultiArray(data=[v, v]))
                    bench.spin_for(0.1)
                cpu1 = {name: cpu_seconds(pid) for name, pid in pids.items()}
                wall1 = time.monotonic()
                stat1 = _proc_stat_cpu()
                d1 = bench.fresh_diagnostics()
                load_average = os.getloadavg()
            finally:
                if stress is not None:
                    stress.stop()
                sent = flood.stop(finish=10.0) if flood is not None else ''
                stalls = _stalls(sampler.stop(), wall0 - 1.0, time.monotonic())
                if sniffer is not None:
                    stalls['commands'] = _sniffed(sniffer.stop(), wall0 - 1.0,
                                                  time.monotonic())
            steal = [b - a for a, b in zip(stat0, stat1)]
            stalls['steal_percent_of_all_cpus'] = 100.0 * steal[7] / max(1, sum(steal))
            phases.append(_phase(load, args, d0, d1, windows, cpu0, cpu1, wall1 - wall0,
                                 load_average, sent, stalls))
        killed = {}
        if args.kill_controller:
            # The newest state only (best effort, depth 1): no backlog to wait through.
            bench.node.create_subscription(
                JointState, 'sim/joint_states', on_joint_states,
                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
            bench.spin_for(0.5)
            applied.clear()
            trips0 = int(bench.fresh_diagnostics()['watchdog_trips'])
            t_kill = time.monotonic()
            os.kill(pids['ros2_control_node'], signal.SIGKILL)
            bench.spin_until(lambda: 'zero' in applied, 5.0)
            d = bench.fresh_diagnostics()
            killed = {'kill_to_0V_ms': 1e3 * (applied['zero'] - t_kill)
                      if 'zero' in applied else None,
                      'limit_ms (command_timeout + one tick)':
                      1e3 * (args.command_timeout + float(d['timer_period'])),
                      'watchdog_trips': int(d['watchdog_trips']) - trips0,
                      # The node's own figure (absent before issue 16's watchdog work).
                      'watchdog_trip_age_ms': 1e3 * float(d.get('watchdog_trip_age', 'nan'))}
    finally:
        bench.close()
        stack.stop()
    return {'phases': phases, 'kill_controller': killed, 'thread_policies': policies,
            'node_scheduling': {'thread_priority': getattr(args, 'thread_priority', 0),
                                'switch_interval': getattr(args, 'switch_interval', 0.0)},
            'machine': f'{os.cpu_count()} CPUs, {_cpu_model()}'}


def _phase(load: str, args, d0: Dict[str, str], d1: Dict[str, str],
           windows: List[Dict[str, str]], cpu0: Dict[str, float], cpu1: Dict[str, float],
           span: float, load_average: tuple, sent: str, stalls: dict) -> dict:
    counted = [w for w in windows if int(w.get('command_latency_count', '0')) > 0]
    count = sum(int(w['command_latency_count']) for w in counted)
    maxima = sorted(float(w['command_latency_max']) for w in counted)
    sim_s = float(d1['sim_time']) - float(d0['sim_time'])
    cpu = {name: 100.0 * (cpu1[name] - cpu0[name]) / span for name in cpu0}
    delta = {key: int(d1[key]) - int(d0[key])
             for key in ('steps', 'dropped_steps', 'accepted_commands', 'rejected_commands',
                         'watchdog_trips')}
    result = {
        'load': load, 'wall_s': span, 'sim_s': sim_s,
        'cpu_percent_of_one_core': cpu,
        'cpu_percent_stack_total': sum(cpu.values()),
        **delta,
        'accepted_per_sim_s': delta['accepted_commands'] / sim_s,
        'rejected_per_sim_s': delta['rejected_commands'] / sim_s,
        'max_steps_per_tick': int(d1['max_steps_per_tick']),
        'command_latency': {
            'commands': count,
            'mean_ms': 1e3 * sum(float(w['command_latency_mean'])
                                 * int(w['command_latency_count']) for w in counted)
            / count if count else None,
            'median_of_1s_maxima_ms': 1e3 * statistics.median(maxima) if maxima else None,
            'max_ms': 1e3 * maxima[-1] if maxima else None},
        'load_average_1_5_15': [round(x, 2) for x in load_average],
    }
    result['machine_stalls'] = stalls
    result['trips'] = _trips(d0, d1, windows, stalls['gaps'], args.command_timeout,
                             stalls['commands']['gaps'] if 'commands' in stalls else None)
    if sent.strip():
        result['flood_hz'] = args.flood_rate
        result['flood_sent'] = int(sent.split()[-1])
    return result


def _trips(d0: Dict[str, str], d1: Dict[str, str], windows: List[Dict[str, str]],
           gaps: List[dict], command_timeout: float,
           sent_gaps: Optional[List[dict]] = None) -> List[dict]:
    """
    Return each diagnostics window in which the watchdog tripped, with the stalls near it.

    A window is one /diagnostics status (about 1 s of the node); ``age_ms`` is the
    node's ``watchdog_trip_age`` (of the last trip in the window), ``dropped`` the
    window's ``dropped_steps_recent``.  ``machine_stall_ms`` is the longest gap of
    the stall sampler in the 2 s before the status arrived: a trip with a machine
    stall of at least ``command_timeout`` there is the machine's, not the node's.
    With the sniffer's ``sent_gaps``, ``command_gap_ms`` is the longest gap between
    two commands it saw in those 2 s (0: none over 20 ms, the controller was on time).
    """
    trips, before, end = [], int(d0['watchdog_trips']), int(d1['watchdog_trips'])
    for w in windows:
        # The phase ends with d1: a status arriving after it is not the phase's.
        now = min(end, int(w.get('watchdog_trips', before)))
        if now > before:
            near = [g['ms'] for g in gaps if w['_t'] - 2.0 <= g['t'] <= w['_t']]
            longest = max(near, default=0.0)
            sent = [g['ms'] for g in sent_gaps or () if w['_t'] - 2.0 <= g['t'] <= w['_t']]
            trips.append({'t': w['_t'], 'trips': now - before,
                          'age_ms': 1e3 * float(w.get('watchdog_trip_age', 'nan')),
                          'dropped': int(w.get('dropped_steps_recent', 0)),
                          'latency_max_ms': 1e3 * float(w.get('command_latency_max', 'nan')),
                          'machine_stall_ms': longest,
                          'machine_stall': longest >= 1e3 * command_timeout,
                          **({'command_gap_ms': max(sent, default=0.0)}
                             if sent_gaps is not None else {})})
        before = max(before, now)
    return trips


def thread_times(pid: int) -> Dict[int, tuple]:
    """
    Return every thread of a process as ``{tid: (name, cpu_s, voluntary, involuntary, rt)}``.

    ``cpu_s`` is user + system time [s] (/proc/PID/task/TID/stat); the two counts are
    the thread's context switches (/proc/PID/task/TID/status): a voluntary one is a
    wait given up (a sleep, a blocking wait), i.e. about one wake-up.  ``rt`` is its
    real-time priority (0: normal scheduling), which tells ros2_control_node's update
    thread from its executor threads (all named after the process).  A thread that
    ends between the listing and the read is left out.
    """
    threads = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat') as f:
                head, tail = f.read().rsplit(')', 1)
            with open(f'/proc/{pid}/task/{tid}/status') as f:
                status = dict(line.split(':', 1) for line in f if ':' in line)
        except FileNotFoundError:
            continue
        fields = tail.split()
        threads[int(tid)] = (head.split('(', 1)[1],
                             (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK'),
                             int(status['voluntary_ctxt_switches']),
                             int(status['nonvoluntary_ctxt_switches']), int(fields[37]))
    return threads


def thread_split(t0: Dict[int, tuple], t1: Dict[int, tuple], span: float) -> List[dict]:
    """
    Return the threads' CPU [% of one core] and wake-ups [1/s] between two readings.

    One row per thread that used CPU or woke (the costliest first), then one
    ``(idle)`` row counting the rest; ``rt`` is the real-time priority.
    """
    rows, idle = [], 0
    for tid, (name, cpu, vol, invol, rt) in t1.items():
        if tid not in t0:
            continue
        row = {'thread': name, 'tid': tid, 'rt': rt,
               'cpu_percent': round(100.0 * (cpu - t0[tid][1]) / span, 2),
               'wakeups_per_s': round((vol - t0[tid][2]) / span, 1),
               'preempted_per_s': round((invol - t0[tid][3]) / span, 1)}
        if row['cpu_percent'] or row['wakeups_per_s'] >= 0.5:
            rows.append(row)
        else:
            idle += 1
    rows.sort(key=lambda r: (-r['cpu_percent'], -r['wakeups_per_s']))
    return rows + [{'thread': '(idle)', 'threads': idle}]


#: The processes of the stack the A/B measures (sim_node is absent with hardware:=mock).
STACK_PROCESSES = ('sim_node', 'ros2_control_node', 'robot_state_publisher')


def _variant(text: str) -> tuple:
    """
    Parse ``--variant NAME:ITEM,ITEM,...``: launch arguments ``a:=b`` and ``env:KEY=VALUE``.

    :raises argparse.ArgumentTypeError: if the text has no ``NAME:`` or an item is neither
    """
    name, sep, rest = text.partition(':')
    if not sep or not name:
        raise argparse.ArgumentTypeError(f'--variant {text!r}: expected NAME:ITEMS (ITEMS '
                                         'comma-separated a:=b launch arguments or '
                                         'env:KEY=VALUE, or empty)')
    launch, env = [], {}
    for item in filter(None, rest.split(',')):
        if item.startswith('env:') and '=' in item:
            key, value = item[4:].split('=', 1)
            env[key] = value
        elif ':=' in item:
            launch.append(item)
        else:
            raise argparse.ArgumentTypeError(f'--variant {text!r}: {item!r} is neither '
                                             'a:=b nor env:KEY=VALUE')
    return name, launch, env


def ab_round(name: str, launch: List[str], env: Dict[str, str], seconds: float,
             warmup: float) -> dict:
    """
    Run one stack variant with the effort controller driven; return its CPU figures.

    The bench drives ``effort_controller/commands`` as ``measure`` does (3 V
    alternating every 0.1 s) and reads, over ``seconds`` after ``warmup``, each
    process's CPU [% of one core] and its threads' split (:func:`thread_split`).
    """
    stack = Stack('active_controller:=effort_controller', *launch, env=env)
    bench = Client()
    try:
        bench.wait_for_controllers({'joint_state_broadcaster': 'active',
                                    'effort_controller': 'active'})
        pub = bench.node.create_publisher(Float64MultiArray, 'effort_controller/commands', 10)
        bench.spin_for(warmup)
        pids = {}
        for process in STACK_PROCESSES:
            try:
                pids[process] = child_pid(stack.process.pid, process)
            except RuntimeError:
                pass  # sim_node under hardware:=mock
        load0 = os.getloadavg()
        cpu0 = {p: cpu_seconds(pid) for p, pid in pids.items()}
        threads0 = {p: thread_times(pid) for p, pid in pids.items()}
        wall0 = time.monotonic()
        k = 0
        while time.monotonic() < wall0 + seconds:
            k += 1
            v = 3.0 * (1 if (k // 5) % 2 else -1)
            pub.publish(Float64MultiArray(data=[v, v]))
            bench.spin_for(0.1)
        span = time.monotonic() - wall0
        cpu = {p: 100.0 * (cpu_seconds(pid) - cpu0[p]) / span for p, pid in pids.items()}
        split = {p: thread_split(threads0[p], thread_times(pid), span)
                 for p, pid in pids.items()}
        load1 = os.getloadavg()
    finally:
        bench.close()
        stack.stop()
    return {'variant': name, 'launch': launch, 'env': env, 'wall_s': round(span, 2),
            'cpu_percent_of_one_core': {p: round(c, 2) for p, c in cpu.items()},
            'cpu_percent_stack_total': round(sum(cpu.values()), 2),
            'load_average_1min_start_end': [round(load0[0], 2), round(load1[0], 2)],
            'threads': split}


def ab(args) -> dict:
    """
    Alternate the ``--variant`` stacks for ``--rounds`` rounds; return every round and medians.

    ``floor`` is this with the stack as shipped against ``hardware:=mock``.
    """
    rounds = []
    for r in range(args.rounds):
        for name, launch, env in args.variant:
            result = ab_round(name, launch, env, args.seconds, args.warmup)
            result['round'] = r + 1
            rounds.append(result)
            print(json.dumps({k: result[k] for k in ('variant', 'round',
                                                     'cpu_percent_of_one_core',
                                                     'cpu_percent_stack_total',
                                                     'load_average_1min_start_end')}),
                  file=sys.stderr, flush=True)
    medians = {}
    for name, _, _ in args.variant:
        mine = [r for r in rounds if r['variant'] == name]
        processes = sorted({p for r in mine for p in r['cpu_percent_of_one_core']})
        medians[name] = {
            **{p: round(statistics.median(r['cpu_percent_of_one_core'].get(p, 0.0)
                                          for r in mine), 2) for p in processes},
            'total': round(statistics.median(r['cpu_percent_stack_total'] for r in mine), 2)}
    return {'rounds': rounds, 'medians': medians, 'nproc': os.cpu_count(),
            'machine': f'{os.cpu_count()} CPUs, {_cpu_model()}'}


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
    m.add_argument('--seconds', type=float, default=60.0, help='per phase [s]')
    m.add_argument('--warmup', type=float, default=5.0)
    m.add_argument('--load', nargs='+', default=['idle'], choices=list(LOADS),
                   help='one phase per name: idle, cpu (stress-ng --cpu 4), vm-io '
                   '(--vm 2 --io 2), procs (--fork 2 --exec 1: many short processes), '
                   'flood (bogus JointState commands on sim/joint_commands)')
    m.add_argument('--flood-rate', type=float, default=5000.0,
                   help='bogus commands per second of the flood phase')
    m.add_argument('--kill-controller', action='store_true',
                   help='after the phases, SIGKILL ros2_control_node and time the 0 V')
    m.add_argument('--command-timeout', type=float, default=0.05,
                   help="the launch's command_timeout [s]")
    m.add_argument('--thread-priority', type=int, default=0,
                   help="the node's thread_priority (SCHED_FIFO 1-99; 0: normal scheduling)")
    m.add_argument('--switch-interval', type=float, default=0.0,
                   help="the node's switch_interval [s] (the GIL hand-off; 0: Python's)")
    m.add_argument('--sniff-commands', action='store_true',
                   help='a second, SCHED_FIFO subscriber of sim/joint_commands times the '
                   "controller's commands (to tell a late controller from a deaf node)")
    m.add_argument('--stall-threshold', type=float, default=0.01,
                   help='report gaps of the stall sampler longer than this [s]')
    m.add_argument('--json', help='also write the numbers to this file')
    m.add_argument('--controllers-file', help='instead of the installed config/controllers.yaml')
    for mode, text in (('ab', 'alternate stack variants, CPU and threads of each'),
                       ('floor', 'the stack as shipped against hardware:=mock (no sim_node)')):
        a = sub.add_parser(mode, help=text)
        a.add_argument('--seconds', type=float, default=60.0, help='per round [s]')
        a.add_argument('--warmup', type=float, default=5.0)
        a.add_argument('--rounds', type=int, default=2)
        if mode == 'ab':
            a.add_argument('--variant', type=_variant, action='append', required=True,
                           help='NAME:ITEMS, ITEMS comma-separated launch arguments a:=b '
                           'and env:KEY=VALUE (e.g. "base:" "mock:hardware:=mock")')
        a.add_argument('--json', help='also write the numbers to this file')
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
    elif args.mode in ('ab', 'floor'):
        if args.mode == 'floor':
            args.variant = [_variant('shipped:'), _variant('mock:hardware:=mock')]
        numbers = ab(args)
        print(json.dumps(numbers, indent=2))
        if args.json:
            with open(args.json, 'w') as f:
                json.dump(numbers, f, indent=2)
    else:
        track(args)
    return 0


if __name__ == '__main__':
    sys.exit(main())
