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
``run_to_folder``: one scenario run into an output folder, complete or not at all.

The Python API under ``corexy-sim run``: it checks the folder
(:func:`corexy_sim.offline.output.check_out`), streams the run
(:func:`corexy_sim.offline.runner.stream`) into a
:class:`~corexy_sim.offline.output.StagedFolder` and swaps it in when complete.
"""

import os
from typing import Callable, Optional, Sequence

from corexy_sim.errors import require
from corexy_sim.offline.output import check_out, raise_if_terminated, StagedFolder
from corexy_sim.offline.runner import (CHUNK, Collector, COMPILED_MIN_STEPS, CsvSink,
                                       MIN_CSV_ROW_BYTES, PLOT_ROWS, Progress, step_count,
                                       stream)
from corexy_sim.offline.scenario import Scenario


def _checked(progress: Optional[Progress]) -> Progress:
    # After every chunk: a signal whose exception a finalizer swallowed stops the run
    # there (output.raise_if_terminated), not only at the commit.
    def report(done: int, total: int) -> None:
        raise_if_terminated()
        if progress is not None:
            progress(done, total)
    return report


class RunResult:
    """
    What :func:`run_to_folder` wrote.

    :ivar out: the output folder (real path)
    :ivar steps: rows in ``trajectory.csv``
    :ivar files: the names written into ``out``
    """

    def __init__(self, out: str, steps: int, files: Sequence[str]):
        self.out, self.steps, self.files = out, steps, tuple(files)


def run_to_folder(scen: Scenario, out: str, bag: bool = False, plot: bool = False,
                  force: bool = False, progress: Optional[Progress] = None,
                  log: Optional[Callable[[str], None]] = None, chunk: int = 0,
                  dpi: int = 100) -> RunResult:
    """
    Run a scenario and write its outputs into ``out``, complete or not at all.

    Writes ``trajectory.csv`` (streamed as the run goes), ``scenario.yaml`` (every
    parameter spelled out), with ``bag`` a rosbag2 in ``bag/`` and with ``plot``
    ``trajectory.png`` (from at most :data:`~corexy_sim.offline.runner.PLOT_ROWS`
    evenly spaced rows).  The folder is checked before the run
    (:func:`~corexy_sim.offline.output.check_out`);
    everything goes into a temporary folder next to it, which replaces ``out``
    whole only at the end; any error or :class:`~corexy_sim.offline.output.Terminated`
    signal removes it and leaves ``out`` untouched.  Memory does not grow with
    the duration (:func:`corexy_sim.offline.runner.stream`).

    :param scen: a :class:`corexy_sim.offline.scenario.Scenario`
    :param out: the output folder; must be missing or empty unless ``force``
    :param force: replace an existing ``out`` whole (never merge into it)
    :param progress: called as ``progress(steps_done, steps_total)`` after every chunk
    :param log: called with a line for each phase after the steps (bag, plot, commit)
    :param chunk: steps per chunk (0: :data:`corexy_sim.offline.runner.CHUNK`)
    :param dpi: resolution of the plot
    :raises OutputError: if ``out`` cannot be used (before anything runs)
    :raises corexy_sim.offline.runner.RunError: if the input gives a non-finite voltage part-way
    :raises MissingExtra: if PyYAML, rosbags or matplotlib is needed and missing
    """
    yaml = require('yaml', 'writing scenario.yaml')
    if bag:
        from corexy_sim.offline.bag import BagRecorder, require_rosbags
        require_rosbags()
    if plot:
        require('matplotlib', 'plotting the run')
    n = step_count(scen.duration, scen.params.time_step)
    inputs = [p for p in (scen.source, scen.input_spec.get('csv')) if p]
    real = check_out(out, force=force, inputs=inputs, need_bytes=n * MIN_CSV_ROW_BYTES)
    log = log or (lambda msg: None)
    files = ['scenario.yaml', 'trajectory.csv']
    with StagedFolder(real) as tmp:
        with open(os.path.join(tmp, 'scenario.yaml'), 'w', encoding='utf-8') as f:
            yaml.safe_dump(scen.to_dict(), f, sort_keys=False)
        sinks = []
        recorder = None
        if bag:
            recorder = BagRecorder(os.path.join(tmp, 'bag'), scen.params).start()
            sinks.append(recorder)
            files.append('bag')
        plot_rows = None
        if plot:
            plot_rows = Collector(stride=max(1, n // PLOT_ROWS), last=n - 1)
            sinks.append(plot_rows)
        try:
            # With the bag, the main thread is busy: the CSV in one thread, not two.
            with CsvSink(os.path.join(tmp, 'trajectory.csv'),
                         compiled=n >= COMPILED_MIN_STEPS, split=not bag) as csv_sink:
                sinks.insert(0, csv_sink)
                chunk = chunk or CHUNK
                stream(scen.device(), scen.signal, scen.duration, sinks=sinks,
                       progress=_checked(progress), chunk=chunk,
                       measurement=scen.measurement)
        except BaseException:
            if recorder is not None:
                recorder.close()
            raise
        if recorder is not None:
            log('closing the bag')
            recorder.close()
        if plot:
            from corexy_sim.offline import plots
            log('plotting trajectory.png')
            plots.plot_run(plot_rows.trajectory(), scen.params,
                           os.path.join(tmp, 'trajectory.png'),
                           title=scen.description or os.path.basename(scen.source or ''),
                           dpi=dpi)
            files.append('trajectory.png')
        log(f'moving the outputs into {real}')
    return RunResult(real, n, files)
