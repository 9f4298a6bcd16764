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
Benchmark: reading a recording for identification (``corexy_sim.identify.readers``).

Run ``python3 bench/read_recording.py [SECONDS]`` (default 60 s of a 1 kHz run).
Writes an offline run of that length with ``--bag`` into a temporary folder,
then times ``read_recording`` of the bag (the byte-table fast path), of the
same bag message by message through rosbags' deserializer (the baseline,
measured in the same run), with the pose too, and of the CSV.  Prints the
times, the ratio to the baseline and the machine.  Not a test: the numbers
depend on the machine and its load.
"""

import argparse
import os
import shutil
import tempfile
import time

from bench_util import machine, machine_line
from corexy_sim.identify import readers
from corexy_sim.offline import scenario
from corexy_sim.offline.run_to_folder import run_to_folder


def _time(fn, repeat: int = 2) -> float:
    best = float('inf')
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('seconds', nargs='?', type=float, default=60.0)
    args = parser.parse_args()
    work = tempfile.mkdtemp(prefix='corexy_read_bench_')
    try:
        scen = scenario.from_dict({
            'duration': args.seconds, 'input': {'circle': {'amplitude': 3.0, 'frequency': 0.5}},
            'measurement': {'encoder_counts': 4096, 'position_noise': 2.0e-5}})
        run_to_folder(scen, os.path.join(work, 'run'), bag=True)
        bag = os.path.join(work, 'run', 'bag')
        csv = os.path.join(work, 'run', 'trajectory.csv')
        fast = _time(lambda: readers.read_recording(bag))
        keep = readers._fast_joint_states, readers._fast_poses
        readers._fast_joint_states = readers._fast_poses = lambda store, data: None
        try:
            slow = _time(lambda: readers.read_recording(bag), repeat=1)
        finally:
            readers._fast_joint_states, readers._fast_poses = keep
        posed = _time(lambda: readers.read_recording(bag, readers.Topics(pose='collar/pose')))
        table = _time(lambda: readers.read_recording(csv))
        n = int(round(args.seconds / scen.params.time_step))
        print(f'reading {args.seconds:g} s of a 1 kHz run ({n} samples):')
        print(f'  bag, message by message (rosbags deserializer): {slow:7.2f} s  (baseline)')
        print(f'  bag, byte-table fast path:                      {fast:7.2f} s  '
              f'({slow / fast:.1f}x faster)')
        print(f'  bag with collar/pose too (fast path):           {posed:7.2f} s')
        print(f'  trajectory.csv:                                 {table:7.2f} s')
        print(machine_line(machine()))
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == '__main__':
    main()
