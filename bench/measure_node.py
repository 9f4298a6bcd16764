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
Measure the running sim_node: steps per sim second, dropped steps, CPU share.

Starts ``ros2 run corexy_sim sim_node`` with a timer period, lets it warm up,
then for ``--seconds`` reads the node's CPU time from /proc/PID/stat and its
/diagnostics counters.  A command outside the dead zone keeps the physics busy.
Needs a sourced ROS 2 environment with the package built::

    python3 bench/measure_node.py --timer-period 0.004 --seconds 60
    python3 bench/measure_node.py --fast --publish-clock --seconds 20   # as fast as possible

With ``--fast`` the node runs with ``as_fast_as_possible:=true``; the real-time
factor it reaches is sim seconds over wall seconds.
"""

import argparse
import os
import signal
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from std_msgs.msg import Float64MultiArray


def cpu_seconds(pid: int) -> float:
    """Return user + system CPU time [s] of a process and its threads."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    ticks = os.sysconf('SC_CLK_TCK')
    return (int(fields[11]) + int(fields[12])) / ticks


def node_pid(launcher: subprocess.Popen) -> int:
    """Return the pid of the python process running sim_node (ros2 run execs or forks)."""
    out = subprocess.run(['pgrep', '-P', str(launcher.pid)], capture_output=True, text=True)
    children = [int(p) for p in out.stdout.split()]
    return children[0] if children else launcher.pid


def main() -> None:
    """Run one measurement and print the numbers."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--timer-period', type=float, default=0.004)
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--warmup', type=float, default=5.0)
    parser.add_argument('--fast', action='store_true', help='as_fast_as_possible:=true')
    parser.add_argument('--publish-clock', action='store_true', help='publish_clock:=true')
    args = parser.parse_args()
    sim = subprocess.Popen(['ros2', 'run', 'corexy_sim', 'sim_node', '--ros-args',
                            '-p', f'timer_period:={args.timer_period}',
                            '-p', 'command_timeout:=0.0',
                            '-p', f'as_fast_as_possible:={str(args.fast).lower()}',
                            '-p', f'publish_clock:={str(args.publish_clock).lower()}'])
    rclpy.init()
    node = rclpy.create_node('corexy_sim_bench')
    diag = {}

    def on_diag(array):
        for status in array.status:
            if status.name == '/corexy_sim':  # the node's full name
                diag.update({kv.key: kv.value for kv in status.values})

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    pub = node.create_publisher(Float64MultiArray, 'motor_voltages', 10)
    try:
        deadline = time.monotonic() + args.warmup
        while time.monotonic() < deadline or 'steps' not in diag:
            pub.publish(Float64MultiArray(data=[2.0, 1.2]))
            rclpy.spin_once(node, timeout_sec=0.1)
        pid = node_pid(sim)
        diag.clear()
        while 'steps' not in diag:
            rclpy.spin_once(node, timeout_sec=0.05)
        steps0, dropped0 = int(diag['steps']), int(diag['dropped_steps'])
        sim0 = float(diag['sim_time'])
        cpu0, wall0 = cpu_seconds(pid), time.monotonic()
        deadline = wall0 + args.seconds
        while time.monotonic() < deadline:
            pub.publish(Float64MultiArray(data=[2.0, 1.2]))
            rclpy.spin_once(node, timeout_sec=0.1)
        cpu1, wall1 = cpu_seconds(pid), time.monotonic()
        diag.clear()
        while 'steps' not in diag:
            rclpy.spin_once(node, timeout_sec=0.05)
        steps = int(diag['steps']) - steps0
        sim_span = float(diag['sim_time']) - sim0
        mode = 'as fast as possible' if args.fast else 'real time'
        print(f'timer_period {args.timer_period} s, {mode}, publish_clock '
              f'{args.publish_clock}, over {wall1 - wall0:.1f} s wall:')
        print(f'  steps {steps}, sim time {sim_span:.3f} s -> '
              f'{steps / sim_span:.1f} steps per sim second; '
              f"step_rate {diag['step_rate']} steps per wall second (last window)")
        print(f'  real-time factor reached {sim_span / (wall1 - wall0):.2f} '
              '(sim seconds per wall second)')
        print(f"  dropped steps {int(diag['dropped_steps']) - dropped0}, "
              f"max steps per tick {diag['max_steps_per_tick']}")
        print(f'  CPU {100.0 * (cpu1 - cpu0) / (wall1 - wall0):.1f} % of one core '
              f'(pid {pid})')
    finally:
        # `ros2 run` does not pass SIGTERM on to its child: stop the node itself.
        for pid in {node_pid(sim), sim.pid}:
            try:
                os.kill(pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        sim.wait(timeout=10)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
