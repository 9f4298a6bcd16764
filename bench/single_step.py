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
Single-device step cost on the article's experiments.

Contenders, each stepping one machine from a Python loop with the same
voltages: :class:`corexy_sim.device.CoreXYDevice` with the exact and the
article solver, the naive numpy Eq. 45 baseline (:mod:`naive_numpy`) and
MuJoCo's ``mj_step`` on the same machine (:mod:`mujoco_model`, static
frictionloss, with and without noslip).  Ratios are against the naive numpy
baseline and against ``mj_step`` measured in the same run.
"""


from bench_util import experiment_voltages, EXPERIMENTS, interleaved_timings, standalone_main
from corexy_sim.device import CoreXYDevice
import mujoco_model
from naive_numpy import NaiveAB2

NOSLIP = 10


def _device_run(params, solver, voltages):
    device = CoreXYDevice(params, solver=solver)

    def run():
        device.reset()
        step = device.step
        for v1, v2 in voltages:
            step(v1, v2)
        return len(voltages)
    return run


def _naive_run(params, voltages):
    def run():
        model = NaiveAB2(params)
        step = model.step
        for v1, v2 in voltages:
            step(v1, v2)
        return len(voltages)
    return run


def _mujoco_run(params, voltages, noslip):
    mujoco = mujoco_model.mujoco
    model = mujoco_model.build(params, 'static', noslip)
    data = mujoco.MjData(model)

    def run():
        mujoco.mj_resetData(model, data)
        ctrl = data.ctrl
        mj_step = mujoco.mj_step
        for v1, v2 in voltages:
            ctrl[0] = v1
            ctrl[1] = v2
            mj_step(model, data)
        return len(voltages)
    return run


def run(quick: bool = False) -> dict:
    """
    Measure every contender on every experiment.

    :param quick: a few hundred steps, one repeat (seconds in all)
    :returns: {'experiments': {name: {contender: timing}}, 'verification': ...}
    """
    repeats = 3 if quick else 7
    have_mujoco = mujoco_model.available()
    results = {}
    for name, duration in EXPERIMENTS.items():
        steps = 100 if quick else int(round(duration * 1000))
        voltages, params = experiment_voltages(name, steps)
        runs = {'zoh': _device_run(params, 'zoh', voltages),
                'exact': _device_run(params, 'exact', voltages),
                'article': _device_run(params, 'article', voltages),
                'naive_numpy': _naive_run(params, voltages)}
        if have_mujoco:
            runs['mj_step'] = _mujoco_run(params, voltages, 0)
            runs[f'mj_step_noslip{NOSLIP}'] = _mujoco_run(params, voltages, NOSLIP)
        results[name] = interleaved_timings(runs, repeats)
        results[name]['steps'] = steps
    verification = (mujoco_model.verify(quick, NOSLIP) if have_mujoco
                    else 'mujoco not installed')
    return {'experiments': results, 'verification': verification, 'noslip_iterations': NOSLIP,
            'repeats': repeats, 'mujoco': have_mujoco}


def main() -> None:
    """Run the benchmark and print its results as JSON."""
    standalone_main(__doc__, 'single_step', run)


if __name__ == '__main__':
    main()
