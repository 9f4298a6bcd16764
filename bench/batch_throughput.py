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
Batch throughput: device-steps per second of BatchDevices against mujoco.rollout.

Every device gets a circle input of its own amplitude (0.5-3 V) and phase, so at
each step some devices stick and some slide. BatchDevices advances all the steps in
one ``run`` call (the compiled kernels, a ``prange`` over devices);
``batch_zoh_step`` is the same with one ``step`` call per time step (the per-call
cost at small N). A warm-up call loads the compiled code first. ``mujoco.rollout``
runs the same machine (:mod:`mujoco_model`, static frictionloss, noslip on) from the
same initial state with the same controls, with one ``MjData`` per CPU (nthread =
nproc) and a persistent thread pool; its output arrays are allocated outside the
timing.
"""

import os

from bench_util import fleet_voltages, interleaved_timings, standalone_main
from corexy_sim.batch import BatchDevices
from corexy_sim.model.params import CoreXYParams
import mujoco_model
import numpy as np

NOSLIP = 10
#: Fleet sizes and steps per timed run (full mode).
SIZES = {1: 20000, 100: 5000, 10000: 200}
QUICK_SIZES = {1: 200, 100: 20, 10000: 2}


def _batch_run(n, solver, voltages):
    batch = BatchDevices(CoreXYParams(), n=n, solver=solver)
    batch.run(voltages[:2])                 # warm-up: load (or compile) the kernel

    def run():
        batch.reset()
        batch.run(voltages)
        return n * voltages.shape[0]
    return run


def _batch_steps(n, solver, voltages):
    batch = BatchDevices(CoreXYParams(), n=n, solver=solver)
    batch.step(voltages[0])

    def run():
        batch.reset()
        step = batch.step
        for v in voltages:
            step(v)
        return n * voltages.shape[0]
    return run


def _rollout_run(n, voltages, nthread):
    mujoco = mujoco_model.mujoco
    from mujoco import rollout
    model = mujoco_model.build(CoreXYParams(), 'static', NOSLIP)
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    nstate = mujoco.mj_stateSize(model, spec)
    state0 = np.zeros(nstate)
    mujoco.mj_getState(model, datas[0], state0, spec)
    initial = np.tile(state0, (n, 1))
    control = np.ascontiguousarray(np.transpose(voltages, (1, 0, 2)))   # (n, steps, 2)
    nstep = control.shape[1]
    state_out = np.empty((n, nstep, nstate))
    sensor_out = np.empty((n, nstep, model.nsensordata))

    def run():
        rollout.rollout(model, datas, initial, control, state=state_out,
                        sensordata=sensor_out, persistent_pool=True)
        return n * nstep
    return run, state_out


def run(quick: bool = False) -> dict:
    """
    Measure device-steps per second at each fleet size.

    :param quick: tiny step counts, one repeat
    :returns: {'sizes': {n: {contender: timing}}, 'nthread': ...}
    """
    sizes = QUICK_SIZES if quick else SIZES
    repeats = 1 if quick else 3
    nthread = os.cpu_count() or 1
    out = {}
    have_mujoco = mujoco_model.available()
    for n, steps in sizes.items():
        voltages = fleet_voltages(n, steps)
        runs = {'batch_zoh': _batch_run(n, 'zoh', voltages),
                'batch_exact': _batch_run(n, 'exact', voltages),
                'batch_article': _batch_run(n, 'article', voltages),
                'batch_zoh_step': _batch_steps(n, 'zoh', voltages[:max(2, steps // 10)])}
        rollout_state = None
        if have_mujoco:
            runs['mujoco_rollout'], rollout_state = _rollout_run(n, voltages, nthread)
        res = interleaved_timings(runs, repeats)
        res['steps'] = steps
        if rollout_state is not None:
            # Sanity: the rollout did move the fleet (its last state is not the first).
            res['rollout_moved'] = bool(np.any(rollout_state[:, -1, 1:3] != 0.0))
        out[str(n)] = res
    if have_mujoco:
        from mujoco import rollout
        if hasattr(rollout, 'shutdown_persistent_pool'):
            rollout.shutdown_persistent_pool()
    return {'sizes': out, 'nthread': nthread, 'noslip_iterations': NOSLIP, 'repeats': repeats,
            'mujoco': have_mujoco}


def main() -> None:
    """Run the benchmark and print its results as JSON."""
    standalone_main(__doc__, 'batch', run)


if __name__ == '__main__':
    main()
