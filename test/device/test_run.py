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


"""device.run and BatchDevices.run: the same bits as the step loops they replace."""

import math

from corexy_sim import BatchDevices, CoreXYDevice, CoreXYParams, InputError, Trajectory
from corexy_sim.batch import RECORDABLE
from corexy_sim.device import DeviceState
import numpy as np
import pytest

SOLVERS = ('zoh', 'exact', 'article')


def _hostile(rng, steps):
    # Holds, breakaways, reversals, saturation (beyond 3.5 V), exact zeros, and
    # piecewise-constant levels mixed with a circle.
    levels = np.repeat(rng.uniform(-5.0, 5.0, size=(steps // 50, 2)), 50, axis=0)
    t = np.arange(levels.shape[0]) * 1e-3
    circle = 2.5 * np.stack([np.cos(9.0 * t), np.sin(9.0 * t)], axis=1)
    v = np.where((np.arange(levels.shape[0]) // 300 % 2 == 0)[:, None], levels, circle)
    v[rng.integers(0, len(v), 40)] = 0.0
    return v


def _params(rng):
    return CoreXYParams(belt_tension_1=rng.uniform(0.0, 3.0), belt_tension_2=rng.uniform(0.0, 3.0),
                        friction_arm=rng.uniform(0.2, 1.0), x_min=-0.05, y_max=0.08,
                        supply_voltage=3.5)


@pytest.mark.parametrize('solver', SOLVERS)
def test_run_equals_step_and_snapshot_bit_for_bit(solver):
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(3):
        p = _params(rng)
        v = _hostile(rng, 1500)
        looped = CoreXYDevice(p, solver=solver)
        rows = []
        for v1, v2 in v.tolist():
            looped.step(v1, v2)
            rows.append(looped.snapshot())
        ran = CoreXYDevice(p, solver=solver)
        traj = ran.run(v)
        assert isinstance(traj, Trajectory) and len(traj) == len(v)
        for name in DeviceState.__dataclass_fields__:
            col = getattr(traj, name)
            assert col.shape == (len(v),), name
            expected = np.array([getattr(r, name) for r in rows], dtype=col.dtype)
            # Same bits: compare the float64 patterns (nan-safe, -0.0 != 0.0).
            assert col.tobytes() == expected.tobytes(), name
        assert traj.state(len(v) - 1) == rows[-1] == ran.snapshot()
        assert traj.step_count.dtype == np.int64 and traj.stuck_u.dtype == bool
        # The device carries on from the same state: the next step agrees too.
        looped.step(1.0, -2.0)
        ran.step(1.0, -2.0)
        assert ran.snapshot() == looped.snapshot()
        seen.update((traj.stuck_x * 1 + traj.stuck_y * 2 + traj.stuck_u * 4
                     + traj.stuck_w * 8).tolist())
        assert traj.saturated.any() and (traj.at_x_min | traj.at_y_max).any()
    # The cases exercise sliding, one group stuck, and rest.
    assert {0, 15} <= seen and seen & {1, 2, 4, 8}, seen


@pytest.mark.parametrize('solver', SOLVERS)
def test_run_in_chunks_equals_one_run(solver):
    rng = np.random.default_rng(4)
    p, v = _params(rng), _hostile(rng, 900)
    whole = CoreXYDevice(p, solver=solver).run(v)
    dev = CoreXYDevice(p, solver=solver)
    parts = [dev.run(v[k:k + 250]) for k in range(0, len(v), 250)]
    for name in DeviceState.__dataclass_fields__:
        joined = np.concatenate([getattr(part, name) for part in parts])
        assert joined.tobytes() == getattr(whole, name).tobytes(), name


@pytest.mark.parametrize('bad', [np.zeros((3, 3)), np.zeros(4), np.zeros((2, 2, 2)),
                                 [[1.0, math.nan]], [[math.inf, 0.0]], [['a', 'b']],
                                 np.array([[True, False]])])
def test_run_rejects_bad_input_before_any_step(bad):
    dev = CoreXYDevice()
    dev.step(3.0, 1.0)
    before = dev.snapshot()
    with pytest.raises(InputError, match='voltages'):
        dev.run(bad)
    assert dev.snapshot() == before


def test_run_names_the_row_of_a_non_finite_state_and_stops_before_it():
    # Unsaturated, 1e308 V overflows the state in one step; the rows before it apply.
    p = CoreXYParams(supply_voltage=math.inf)
    v = np.array([[3.0, 1.0]] * 5 + [[1e308, 1e308]] + [[1.0, 1.0]] * 3)
    dev = CoreXYDevice(p)
    ref = CoreXYDevice(p)
    for v1, v2 in v[:5].tolist():
        ref.step(v1, v2)
    with pytest.raises(InputError, match=r'voltages\[5\].*non-finite'):
        dev.run(v)
    assert dev.snapshot() == ref.snapshot()
    assert dev.step_count == 5


def test_empty_run_changes_nothing():
    dev = CoreXYDevice()
    dev.step(3.0, 0.0)
    before = dev.snapshot()
    traj = dev.run(np.zeros((0, 2)))
    assert len(traj) == 0 and dev.snapshot() == before


@pytest.mark.parametrize('solver', SOLVERS)
def test_batch_run_equals_batch_steps_and_single_devices(solver):
    rng = np.random.default_rng(8)
    n, steps = 7, 1200
    params = [_params(rng) for _ in range(n)]
    v = np.stack([_hostile(rng, steps) for _ in range(n)], axis=1)      # (steps, n, 2)
    stepped = BatchDevices(params, solver=solver)
    for k in range(steps):
        stepped.step(v[k])
    ran = BatchDevices(params, solver=solver)
    rec = ran.run(v, record=RECORDABLE)
    for name in RECORDABLE:
        assert rec[name].shape == (steps, n)
        assert np.asarray(getattr(ran, name)).tobytes() == \
            np.asarray(getattr(stepped, name)).tobytes(), name
        assert rec[name][-1].tobytes() == np.asarray(getattr(ran, name)).tobytes(), name
    assert ran.step_count == steps
    # Each column is the single device's run.
    for i in (0, n - 1):
        traj = CoreXYDevice(params[i], solver=solver).run(v[:, i])
        for name in ('x', 'y', 'dx', 'dy', 'theta_1', 'theta_2', 'i1', 'i2', 'friction_x',
                     'friction_y', 'saturated', 't'):
            assert rec[name][:, i].tobytes() == getattr(traj, name).tobytes(), name
    assert ran.run(v[:3]) == {}


def test_batch_run_errors_leave_the_batch_as_it_was():
    batch = BatchDevices(CoreXYParams(supply_voltage=math.inf), n=3)
    batch.step(np.full((3, 2), 3.0))
    before = (batch.x.copy(), batch.dx.copy(), batch.step_count)
    for bad in (np.zeros((4, 2, 2)), np.zeros((3, 2)), np.full((2, 3, 2), math.nan)):
        with pytest.raises(InputError, match='voltages'):
            batch.run(bad)
    with pytest.raises(InputError, match='record'):
        batch.run(np.zeros((2, 3, 2)), record=('nope',))
    assert batch.step_count == before[2]
    np.testing.assert_array_equal(batch.x, before[0])
    # A state overflow at step 2 leaves every device after step 1.
    v = np.full((4, 3, 2), 1.0)
    v[2, 1] = 1e308
    ref = BatchDevices(CoreXYParams(supply_voltage=math.inf), n=3)
    ref.step(np.full((3, 2), 3.0))
    ref.run(v[:2])
    with pytest.raises(InputError, match=r'voltages\[2\]'):
        batch.run(v)
    assert batch.step_count == ref.step_count
    np.testing.assert_array_equal(batch.x, ref.x)
    np.testing.assert_array_equal(batch.dx, ref.dx)
