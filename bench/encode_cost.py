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
What one published message costs to encode: this tree's codecs against a baseline tree's.

For every per-step topic, ``encode_state`` of a stepped device, best of
``--repeat`` timings, this tree and (with ``--baseline /path/to/other/tree``) the
other tree's ``corexy_sim/ros/codecs.py`` loaded from its file, interleaved in one
run; then the markers: this tree's ``markers_codec`` against building the message
with ``fill_markers`` (rosbags' objects; rclpy's too when it imports)::

    python3 bench/encode_cost.py --baseline /work/main
"""

import argparse
import importlib.util
import sys
import timeit

from bench_util import machine, machine_line
from corexy_sim.device import CoreXYDevice
from corexy_sim.ros.codecs import topic_codecs
from corexy_sim.ros.markers import fill_markers, MachineGeometry, markers_codec


def per_call(func, number: int, repeat: int) -> float:
    """Return the best time of one call [us]."""
    return min(timeit.repeat(func, number=number, repeat=repeat)) / number * 1e6


def load_codecs(tree: str):
    """Import another tree's ros/codecs.py under a private name."""
    spec = importlib.util.spec_from_file_location('baseline_codecs',
                                                  f'{tree}/corexy_sim/ros/codecs.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--baseline', help='another checkout (e.g. main) to compare with')
    parser.add_argument('--number', type=int, default=20000)
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    print(machine_line(machine()))
    device = CoreXYDevice()
    for _ in range(200):
        device.step(3.0, 1.0)
    mine = topic_codecs()
    base = load_codecs(args.baseline).topic_codecs() if args.baseline else {}
    print('| topic | bytes | this tree [us] | baseline [us] | ratio |')
    print('|---|---|---|---|---|')
    for name, codec in mine.items():
        new = per_call(lambda: codec.encode_state(device), args.number, args.repeat)
        if name in base:
            old = per_call(lambda: base[name].encode_state(device), args.number, args.repeat)
            print(f'| {name} | {codec.size} | {new:.2f} | {old:.2f} | {new / old:.2f} |')
        else:
            print(f'| {name} | {codec.size} | {new:.2f} | | |')
    geometry = MachineGeometry.from_limits(-0.15, 0.15, -0.1, 0.1)
    codec = markers_codec(geometry)
    new = per_call(lambda: codec.encode_state(device), args.number // 10, args.repeat)
    builders = []
    try:
        from rosbags.typesys import get_typestore, Stores
        from corexy_sim.ros.messages import rosbags_backend
        builders.append(('rosbags', rosbags_backend(get_typestore(Stores.ROS2_JAZZY))))
    except ImportError:
        pass
    try:
        from corexy_sim.ros.node import rclpy_backend
        builders.append(('rclpy', rclpy_backend()))
    except ImportError:
        pass
    print(f'| markers (markers_codec) | {codec.size} | {new:.2f} | | |')
    for label, backend in builders:
        old = per_call(lambda: fill_markers(backend, device, geometry), 200, args.repeat)
        print(f'| markers: fill_markers, {label} messages (not serialized) | | | {old:.1f} '
              f'| {new / old:.3f} |')


if __name__ == '__main__':
    sys.exit(main())
