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


"""The batch path's shortcuts (no end stops, settled devices) keep it bit-identical."""

from corexy_sim.batch import BatchDevices
from corexy_sim.device import CoreXYDevice
from corexy_sim.model.params import CoreXYParams
from helpers import assert_batch_equals_singles
import numpy as np
import pytest


@pytest.mark.parametrize('solver', ['zoh', 'exact', 'article'])
def test_batch_without_travel_limits_matches_single_devices(solver):
    # No device has a finite limit, so the steps skip the end stops entirely;
    # circle-like inputs of mixed amplitude keep devices sticking, sliding on a
    # line and sliding freely at the same step.
    rng = np.random.default_rng(11)
    n, steps = 16, 1200
    params = [CoreXYParams(belt_tension_1=rng.uniform(0.0, 3.0),
                           belt_tension_2=rng.uniform(0.0, 3.0),
                           friction_arm=rng.uniform(0.2, 1.0)) for _ in range(n)]
    batch = BatchDevices(params, solver=solver)
    singles = [CoreXYDevice(p, solver=solver) for p in params]
    v0 = rng.uniform(0.3, 4.0, size=n)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=n)
    seen = set()
    for k in range(steps):
        w = 2.0 * np.pi * 1.5 * k * 1e-3 + phase
        volts = np.stack([v0 * np.cos(w), v0 * np.sin(w)], axis=1)
        batch.step(volts)
        for i, device in enumerate(singles):
            device.step(float(volts[i, 0]), float(volts[i, 1]))
        seen.update((batch.flags & 15).tolist())
    assert_batch_equals_singles(batch, singles)
    assert 15 in seen and 0 in seen and len(seen) > 2, seen
