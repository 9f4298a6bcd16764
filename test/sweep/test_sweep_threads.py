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
The default in-process LocalCluster: worker threads of the sweep's own process.

Its tables must be those of the chunks run in this process without Dask
(``--workers 0``), byte for byte, for any number of worker threads (more than
the cores too) and chunk size; under numba's workqueue threading layer (not
thread-safe) one thread steps the chunks; Ctrl-C then ``--resume`` works as on
a cluster.
"""

import copy
import os
import signal
import subprocess
import sys
import time

from corexy_sim.cli import main
import pytest
from sweep_util import assert_same_bits, interrupted_outcome, read, ROOT, run_alone, SPEC

pytest.importorskip('distributed', reason='the sweep extra (dask[distributed]) is missing')
pytest.importorskip('pyarrow', reason='the sweep extra (pyarrow) is missing')


@pytest.fixture(scope='module')
def alone(tmp_path_factory):
    """Run SPEC in this process without Dask; return (spec path, results.parquet bytes)."""
    spec, results = run_alone(tmp_path_factory.mktemp('alone'), SPEC)
    return spec, results.read_bytes()


@pytest.mark.parametrize('workers,chunk', [(1, None), (2, 5), (3, 1), (None, None)])
def test_worker_threads_give_the_table_of_one_process(alone, tmp_path, workers, chunk):
    spec, want = alone
    args = ['sweep', spec, '--out', str(tmp_path / 'out'), '-q', '--no-heatmaps']
    args += ['--workers', str(workers)] if workers else []
    args += ['--chunk-size', str(chunk)] if chunk else []
    assert main(args) == 0
    assert (tmp_path / 'out' / 'results.parquet').read_bytes() == want
    summary = (tmp_path / 'out' / 'summary.md').read_text()
    threads = workers or os.cpu_count() or 1
    assert f'in-process LocalCluster with {threads} worker thread(s)' in summary


def test_workqueue_layer_steps_the_chunks_from_one_thread(alone, tmp_path):
    # numba's workqueue layer aborts the process on two parallel launches at once:
    # the sweep must notice and step from one thread (each chunk over every core).
    spec, want = alone
    out = tmp_path / 'out'
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_THREADING_LAYER='workqueue')
    done = subprocess.run([sys.executable, '-m', 'corexy_sim.cli', 'sweep', spec, '--out',
                           str(out), '--workers', '2', '-q', '--no-heatmaps'], cwd=str(ROOT),
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (out / 'results.parquet').read_bytes() == want
    cores = os.cpu_count() or 1
    assert (f'in-process LocalCluster with 1 worker thread(s) of {cores} numba thread(s)'
            in (out / 'summary.md').read_text())


def test_ctrl_c_then_resume_on_the_in_process_cluster(tmp_path, capsys):
    slow = copy.deepcopy(SPEC)
    slow['scenario']['duration'] = 2.0
    spec, results = run_alone(tmp_path, slow)
    whole = read(results)
    cut = tmp_path / 'cut'
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, '-m', 'corexy_sim.cli', 'sweep', spec, '--out',
                             str(cut), '--chunk-size', '1', '--no-heatmaps'],
                            cwd=str(ROOT), env=env, stderr=subprocess.PIPE, text=True)
    try:
        parts = cut / 'parts'
        end = time.monotonic() + 120
        while not (parts.is_dir() and any(p.suffix == '.parquet' for p in parts.iterdir())):
            assert time.monotonic() < end and proc.poll() is None, 'no part written'
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    kept = interrupted_outcome(proc.returncode, err, cut, whole)
    if not kept:
        return
    assert kept <= 24
    assert main(['sweep', spec, '--out', str(cut), '--resume', '--no-heatmaps']) == 0
    assert f'{24 - kept} to run' in capsys.readouterr().err
    assert_same_bits(whole, read(cut / 'results.parquet'))
