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
Benchmark: building a BatchDevices of 1e6 devices, against one step of it.

Run ``python3 bench/batch_build.py [N]``.  Times the construction with one
shared parameter set (``BatchDevices(params, n=N)``), with a list of N
references to that set, with N equal but distinct objects (1000 distinct
objects, each repeated) and with 1000 different sets, next to one exact step of
the same batch as the baseline.  The coefficients are computed once per distinct
set, so construction costs about as much as a few steps.  Not a test.
"""

import sys

from bench_util import best_of, machine, machine_line
from corexy_sim.batch import BatchDevices
from corexy_sim.model.params import CoreXYParams
import numpy as np


def main() -> None:
    """Time the constructions and one step; print them with the machine."""
    n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 10**6
    p = CoreXYParams()
    refs = [p] * n
    equal = [CoreXYParams() for _ in range(1000)] * (n // 1000)
    different = [CoreXYParams(belt_tension_1=1.0 + k / 1000) for k in range(1000)] * (n // 1000)
    batch = BatchDevices(p, n=n)
    volts = np.tile([3.0, 0.5], (n, 1))   # both groups sliding: the first-sector path
    for _ in range(20):   # into motion: the common step, not the breakaway from rest
        batch.step(volts)
    t_step = best_of(lambda: batch.step(volts))
    print(f'N = {n}: one exact step of moving devices {t_step:.3f} s (baseline)')
    for label, make in (('one set, n=N', lambda: BatchDevices(p, n=n)),
                        ('N references to one set', lambda: BatchDevices(refs)),
                        ('1000 equal objects, repeated', lambda: BatchDevices(equal)),
                        ('1000 different sets, repeated', lambda: BatchDevices(different))):
        t = best_of(make)
        print(f'  build, {label:32s} {t:.3f} s ({t / t_step:.1f} steps)')
    print('machine: ' + machine_line(machine()))


if __name__ == '__main__':
    main()
