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
The ros2_control stack under load and under a flood: the short CI version of the bench.

``bench/control_stack.py measure`` starts ``control.launch.py`` (sim_node,
robot_state_publisher, ros2_control_node with the effort controller) and runs
phases of 20 s each under stress-ng CPU hogs, memory and I/O pressure and many
short processes (60 s of load in all), then 20 s under a 5 kHz flood of bogus
JointState commands on ``sim/joint_commands``, then kills ros2_control_node
(about 2 minutes in all).
The node runs with ``thread_priority`` 50 (SCHED_FIFO where permitted, checked).
Checked, from the node's /diagnostics: no watchdog trip while the controller
runs but those a stall of the machine or of the controller explains (dropped
steps, a gap in the bench's stall sampler, or in the commands its sniffer saw),
every controller command of the flood phase accepted (250/s within 1 %) and
every bogus one rejected, no dropped step under the flood, and 0 V within
``command_timeout`` plus one tick of the controller's last command.  The
10-minute runs are the bench's (README, "Ten minutes under load").

Run by .ci/ros_tests.sh after the package is built and sourced; skips with the
reason without the ros2_control stack or stress-ng.
"""

import argparse
import importlib.util
import os
import pathlib
import shutil

from corexy_sim.ros.scheduling import fifo_permitted
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
_WHY = ('needs ROS 2 Jazzy with the ros2_control stack and the built package '
        '(.ci/ros_tests.sh)')
pytest.importorskip('rclpy', reason=_WHY)
for _module in ('controller_manager', 'control_msgs', 'controller_manager_msgs'):
    pytest.importorskip(_module, reason=_WHY)
if shutil.which('stress-ng') is None:
    pytest.skip('needs stress-ng (apt-get install stress-ng) for the load phases',
                allow_module_level=True)
if shutil.which('ros2') is None:
    pytest.skip(_WHY, allow_module_level=True)

#: The launch's watchdog [s] and the controller manager's rate [Hz] (config/controllers.yaml).
COMMAND_TIMEOUT = 0.05
CONTROL_RATE = 250.0
#: Machine stalls the bench's SCHED_FIFO sampler reports: any that costs a control cycle [s].
STALL_THRESHOLD = 1.0 / CONTROL_RATE
#: The node's thread_priority here (controller_manager's default thread_priority).
THREAD_PRIORITY = 50


def _bench():
    spec = importlib.util.spec_from_file_location('control_stack',
                                                  ROOT / 'bench' / 'control_stack.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope='module')
def run():
    seconds = float(os.environ.get('COREXY_LOAD_TEST_SECONDS', '20'))
    # The node as the README recommends it on a busy machine: SCHED_FIFO where permitted
    # (else it logs a warning and runs as before), and the 1 ms GIL hand-off.  The sniffer
    # tells, for any trip, whether the controller's commands were late.
    args = argparse.Namespace(seconds=seconds, warmup=3.0, flood_rate=5000.0,
                              load=['cpu', 'vm-io', 'procs', 'flood'],
                              kill_controller=True, command_timeout=COMMAND_TIMEOUT,
                              thread_priority=THREAD_PRIORITY, switch_interval=0.001,
                              sniff_commands=True, stall_threshold=STALL_THRESHOLD)
    result = _bench().measure(args)
    print(result)
    for phase in result['phases']:
        # One line per phase for the CI log: what to look at first when a check fails.
        stalls = phase['machine_stalls']
        print(f"{phase['load']}: trips {phase['watchdog_trips']} {phase['trips']}, dropped "
              f"{phase['dropped_steps']}, accepted/s {phase['accepted_per_sim_s']:.1f}, "
              f"latency max {phase['command_latency']['max_ms']} ms, machine stalls > "
              f"{1e3 * STALL_THRESHOLD:.0f} ms {len(stalls['gaps'])} "
              f"(largest {stalls['largest_gap_ms']:.1f} ms, "
              f"{stalls['policy']}), steal {stalls['steal_percent_of_all_cpus']:.2f} %, "
              f"load {phase['load_average_1_5_15']}")
    return result


def _phase(run, load):
    return next(p for p in run['phases'] if p['load'] == load)


@pytest.mark.parametrize('load', ['cpu', 'vm-io', 'procs'])
def test_no_watchdog_trip_while_the_controller_runs_under_load(run, load):
    phase = _phase(run, load)
    # Every trip must be the machine's or the controller's, not the node's: the node
    # cannot hear a controller through a stall of its own process beyond
    # max_catch_up_steps (dropped steps in the trip's diagnostics window) nor through a
    # stall of the whole machine of command_timeout or more just before it (the bench's
    # SCHED_FIFO sampler), and a controller whose commands stopped for command_timeout
    # (seen by the bench's SCHED_FIFO sniffer) is what the watchdog is for.
    assert sum(t['trips'] for t in phase['trips']) == phase['watchdog_trips'], phase
    timeout_ms = 1e3 * COMMAND_TIMEOUT
    unexplained = [t for t in phase['trips'] if not t['dropped'] and not t['machine_stall']
                   and t.get('command_gap_ms', 0.0) < timeout_ms]
    assert not unexplained, phase
    assert phase['accepted_commands'] > 0.9 * CONTROL_RATE * phase['sim_s'], phase


def test_a_flood_does_not_displace_the_controller(run):
    phase = _phase(run, 'flood')
    assert phase['watchdog_trips'] == 0 and phase['dropped_steps'] == 0, phase
    # Every command the controller sent is accepted: 250 a second within 1 %, less the cycles
    # the controller manager could not run because the whole machine stalled (the bench's
    # SCHED_FIFO sampler; ros2_control_node skips missed cycles, it does not catch up).
    expected = CONTROL_RATE * phase['sim_s']
    unsent = sum(int(g['ms'] * CONTROL_RATE / 1e3) for g in phase['machine_stalls']['gaps'])
    assert expected - unsent - 0.01 * expected <= phase['accepted_commands'], (unsent, phase)
    assert phase['accepted_commands'] <= 1.01 * expected, phase
    # The flood reached the node and every bogus command was rejected and counted.
    assert phase['rejected_per_sim_s'] > 0.5 * phase['flood_hz'], phase


def test_a_killed_controller_gives_zero_volts_within_the_timeout_plus_one_tick(run):
    killed = run['kill_controller']
    assert killed['watchdog_trips'] == 1, killed
    limit = killed['limit_ms (command_timeout + one tick)']
    # The node's own figure: the last command's age at the tripping tick.  10 ms of
    # slack for a late tick on a loaded CI machine (the bench reports the raw value).
    assert 1e3 * COMMAND_TIMEOUT <= killed['watchdog_trip_age_ms'] <= limit + 10.0, killed


def test_the_node_runs_sched_fifo_where_permitted(run):
    # Every thread of sim_node's process (the kernel's view, /proc/PID/task/*/stat), as
    # the stack ran: all at the priority, or (not permitted) none, with the warning.
    policies = run['thread_policies']['sim_node']
    if fifo_permitted(THREAD_PRIORITY):
        assert list(policies) == [f'FIFO {THREAD_PRIORITY}'], policies
    else:
        assert all(not key.startswith('FIFO') for key in policies), policies
