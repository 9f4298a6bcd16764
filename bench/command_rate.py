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
What JointState commands at a control rate cost the node, against a bare rclpy subscriber.

Publishes stamped sensor_msgs/JointState commands on ``joint_commands`` from
an absolute-deadline loop at each ``--rates`` value and reads the CPU time of
the receiving process (/proc/PID/stat, all threads) over ``--seconds``:

``node``
    ``ros2 run corexy_sim sim_node`` (stepping at 1 kHz, publishing every step)
``bare``
    a Python process with one rclpy node and nothing but a JointState
    subscription (the baseline: rclpy's own cost of receiving the messages)

Needs a sourced ROS 2 Jazzy with the package built::

    python3 bench/command_rate.py --rates 10 250 --seconds 30
"""

import argparse
import os
import signal
import subprocess
import sys
import time

import rclpy
from sensor_msgs.msg import JointState

BARE = """
import rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('bare_joint_state_subscriber', start_parameter_services=False)
node.create_subscription(JointState, 'joint_commands', lambda msg: None, 5)
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
"""


def cpu_seconds(pid: int) -> float:
    """Return user + system CPU time [s] of a process and its threads."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def receiver(kind: str) -> subprocess.Popen:
    """Start the receiving process in its own process group."""
    if kind == 'node':
        cmd = ['ros2', 'run', 'corexy_sim', 'sim_node', '--ros-args', '-p',
               'command_timeout:=0.0']
    else:
        cmd = [sys.executable, '-c', BARE]
    return subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def receiver_pid(process: subprocess.Popen) -> int:
    """Return the pid doing the work (``ros2 run`` starts the node as its child)."""
    out = subprocess.run(['pgrep', '-P', str(process.pid)], capture_output=True, text=True)
    children = [int(p) for p in out.stdout.split()]
    return children[0] if children else process.pid


def measure(node, kind: str, rate: float, seconds: float, warmup: float) -> float:
    """Return the receiver's CPU share [% of one core] at a command rate [Hz]."""
    process = receiver(kind)
    publisher = node.create_publisher(JointState, 'joint_commands', 1)
    try:
        time.sleep(warmup)
        pid = receiver_pid(process)
        msg = JointState(name=['motor_1', 'motor_2'], effort=[2.0, 1.2])
        cpu0, start = cpu_seconds(pid), time.monotonic()
        deadline = start
        while time.monotonic() < start + seconds:
            deadline += 1.0 / rate
            delay = deadline - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            msg.header.stamp = node.get_clock().now().to_msg()
            publisher.publish(msg)
        return 100.0 * (cpu_seconds(pid) - cpu0) / (time.monotonic() - start)
    finally:
        node.destroy_publisher(publisher)
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)


def main() -> int:
    """Measure every receiver at every rate and print one line each."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[10.0, 250.0])
    parser.add_argument('--seconds', type=float, default=30.0)
    parser.add_argument('--warmup', type=float, default=5.0)
    parser.add_argument('--receivers', nargs='+', default=['node', 'bare'],
                        choices=['node', 'bare'])
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('command_rate_bench')
    try:
        for kind in args.receivers:
            for rate in args.rates:
                share = measure(node, kind, rate, args.seconds, args.warmup)
                print(f'{kind:4s} {rate:6.0f} JointState commands/s: {share:5.1f} % of one core',
                      flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
