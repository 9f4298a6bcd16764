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

r"""
sim_node's CPU, one build against another, alternately in the same run.

Runs ``bench/measure_node.py`` (the node alone, every topic, 1 kHz, a command
outside the dead zone) under two colcon workspaces in turn, ``--rounds`` times
each, and prints each run's CPU share with the load average before it, then the
medians and their ratio.  On a shared machine only the ratio means much; the
absolute figures are for a quiet machine (load below 1).  Build the baseline
(e.g. main) and the candidate each into a workspace first::

    (cd /tmp/ws_main && colcon build --packages-select corexy_sim --base-paths /path/to/main)
    (cd /tmp/ws_mine && colcon build --packages-select corexy_sim --base-paths /path/to/this/tree)
    export ROS_DOMAIN_ID=61 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    python3 bench/node_cpu_ab.py --seconds 60 --rounds 2 \
        --baseline /tmp/ws_main/install/local_setup.bash \
        --candidate /tmp/ws_mine/install/local_setup.bash

Each run gets a fresh shell: ``/opt/ros/jazzy/setup.bash`` (``--ros-setup``),
then the workspace's ``local_setup.bash``; the ROS_DOMAIN_ID and discovery range
of the calling environment are passed on.
"""

import argparse
import os
import pathlib
import re
import shlex
import statistics
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_util import machine, machine_line  # noqa: E402


def run_once(ros_setup: str, workspace: str, seconds: float) -> float:
    """Run measure_node.py under one workspace; return its CPU [% of a core]."""
    script = (f'set +u; source {shlex.quote(ros_setup)}; source {shlex.quote(workspace)}; '
              f'exec python3 {shlex.quote(str(HERE / "measure_node.py"))} '
              f'--seconds {seconds}')
    out = subprocess.run(['bash', '-c', script], capture_output=True, text=True,
                         timeout=seconds + 120)
    found = re.search(r'CPU ([0-9.]+) % of one core', out.stdout)
    if not found:
        raise SystemExit(f'measure_node.py under {workspace} failed:\n{out.stdout}\n'
                         f'{out.stderr[-2000:]}')
    return float(found.group(1))


def main() -> None:
    """Alternate the two workspaces and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--baseline', required=True, help="baseline's local_setup.bash")
    parser.add_argument('--candidate', required=True, help="candidate's local_setup.bash")
    parser.add_argument('--ros-setup', default='/opt/ros/jazzy/setup.bash')
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--rounds', type=int, default=2)
    args = parser.parse_args()
    print(machine_line(machine()))
    print(f"nproc {os.cpu_count()}, ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')}")
    cpu = {'baseline': [], 'candidate': []}
    for k in range(args.rounds):
        for name in ('baseline', 'candidate'):
            load = os.getloadavg()[0]
            share = run_once(args.ros_setup, getattr(args, name), args.seconds)
            cpu[name].append(share)
            print(f'round {k + 1} {name:9s}: {share:5.1f} % of a core '
                  f'(load before {load:.2f})', flush=True)
    base, cand = (statistics.median(cpu[n]) for n in ('baseline', 'candidate'))
    print(f'median: baseline {base:.1f} %, candidate {cand:.1f} %, '
          f'ratio {cand / base:.2f} (load now {os.getloadavg()[0]:.2f})')


if __name__ == '__main__':
    main()
