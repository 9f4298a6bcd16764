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
Sweeps on a real Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes.

They listen on 127.0.0.1 on free ports the scheduler picks (``--port 0``, the
address read from its scheduler file); every wait is bounded and every process
is killed at the end.  The sweep over the cluster must give the table of the
in-process default and of a direct BatchDevices run, bit for bit, also when a
worker is SIGKILLed mid-sweep and after a Ctrl-C and ``--resume``.
"""

import copy
import json
import os
import signal
import subprocess
import sys
import time

from corexy_sim.cli import main
import numpy as np
import pytest
from sweep_util import (assert_same_bits, direct_batch, interrupted_outcome, read, ROOT,
                        run_alone, SPEC, write_spec)

pytest.importorskip('distributed', reason='the sweep extra (dask[distributed]) is missing')
pytest.importorskip('pyarrow', reason='the sweep extra (pyarrow) is missing')

#: Longer runs for the interruption tests: 24 runs of 1 s in chunks of 2.
SLOW = copy.deepcopy(SPEC)
SLOW['scenario']['duration'] = 1.0


def _wait(predicate, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f'timed out after {timeout} s waiting for {what}')


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)


@pytest.fixture(scope='module')
def cluster(tmp_path_factory):
    """Start a dask scheduler and two workers on 127.0.0.1 (free ports); yield the address."""
    folder = tmp_path_factory.mktemp('dask')
    sched_file = folder / 'scheduler.json'
    from corexy_sim.sweep.engine import WORKER_ENV
    env = dict(os.environ, PYTHONPATH=str(ROOT), **WORKER_ENV)
    bin_dir = os.path.dirname(sys.executable)
    dask = os.path.join(bin_dir, 'dask') if os.path.exists(os.path.join(bin_dir, 'dask')) \
        else 'dask'
    procs = []
    logs = []

    def start(*args):
        log = open(folder / f'log{len(procs)}.txt', 'w')
        logs.append(log)
        procs.append(subprocess.Popen([dask, *args], env=env, cwd=str(folder), stdout=log,
                                      stderr=subprocess.STDOUT, start_new_session=True))
        return procs[-1]
    try:
        start('scheduler', '--host', '127.0.0.1', '--port', '0', '--dashboard-address', ':0',
              '--scheduler-file', str(sched_file))
        _wait(lambda: sched_file.exists() and sched_file.stat().st_size > 0, 60,
              'the scheduler file')
        address = json.loads(sched_file.read_text())['address']
        workers = [start('worker', address, '--nthreads', '1', '--no-nanny', '--host',
                         '127.0.0.1', '--dashboard-address', ':0', '--name', f'w{k}')
                   for k in range(2)]
        from distributed import Client
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield {'address': address, 'workers': workers}
    finally:
        for proc in reversed(procs):
            _stop(proc)
        for log in logs:
            log.close()


@pytest.fixture(scope='module')
def slow_table(tmp_path_factory):
    """Run the SLOW sweep undisturbed, in this process without Dask: (spec path, table)."""
    spec, results = run_alone(tmp_path_factory.mktemp('slow'), SLOW)
    return spec, read(results)


def _interrupted(spec, out, address):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, '-m', 'corexy_sim.cli', 'sweep', spec, '--out',
                             str(out), '--scheduler', address, '--chunk-size', '2',
                             '--no-heatmaps'],
                            cwd=str(ROOT), env=env, stderr=subprocess.PIPE, text=True)


def _first_part(out):
    parts = out / 'parts'
    _wait(lambda: parts.is_dir() and any(p.suffix == '.parquet' for p in parts.iterdir()),
          120, 'the first part')


def test_scheduler_equals_in_process_default_and_direct_batch(cluster, tmp_path, capsys):
    spec = write_spec(tmp_path, SPEC)
    remote, local = tmp_path / 'remote', tmp_path / 'local'
    assert main(['sweep', spec, '--out', str(remote), '--scheduler', cluster['address'],
                 '--chunk-size', '5', '--no-heatmaps']) == 0
    err = capsys.readouterr().err
    assert 'dashboard' in err and 'runs/s' in err and 'ETA' in err
    # The default: an in-process LocalCluster, one worker per core, its own chunk size.
    assert main(['sweep', spec, '--out', str(local), '-q', '--no-heatmaps']) == 0
    a, b = read(remote / 'results.parquet'), read(local / 'results.parquet')
    assert_same_bits(a, b)
    assert a.num_rows == 24
    status = a.column('status').to_pylist()
    assert status.count('invalid') == 12 and status.count('ok') == 12
    # The runs of the grid, as the spec defines them, each one run by one BatchDevices.
    direct = direct_batch(a, SPEC)
    rows = {r['run']: r for r in a.to_pylist()}
    for k, run in enumerate(direct['run']):
        for m in ('final_x', 'final_y', 'path_length'):
            got, want = rows[run][m], float(direct[m][k])
            assert np.float64(got).view(np.int64) == np.float64(want).view(np.int64), (run, m)
    assert any(rows[r]['final_x'] != 0.0 for r in direct['run'])


def test_ctrl_c_then_resume_gives_the_same_table(cluster, slow_table, tmp_path, capsys):
    spec, whole = slow_table
    cut = tmp_path / 'cut'
    proc = _interrupted(spec, cut, cluster['address'])
    try:
        _first_part(cut)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # Usually some of the 12 chunks are still to do; on an idle machine they may all have
    # finished before the signal was handled.  Either way the table must be the same.
    kept = interrupted_outcome(proc.returncode, err, cut, whole)
    if not kept:
        return
    assert kept <= 12
    assert main(['sweep', spec, '--out', str(cut), '--scheduler', cluster['address'],
                 '--resume', '--chunk-size', '3', '--no-heatmaps']) == 0
    assert f'{24 - 2 * kept} to run' in capsys.readouterr().err
    assert_same_bits(whole, read(cut / 'results.parquet'))


def test_worker_killed_mid_sweep_loses_nothing(cluster, slow_table, tmp_path):
    # Runs last: it kills one of the module's two workers.
    spec, whole = slow_table
    out = tmp_path / 'killed'
    proc = _interrupted(spec, out, cluster['address'])
    try:
        _first_part(out)
        victim = cluster['workers'][0]
        os.kill(victim.pid, signal.SIGKILL)
        victim.wait(timeout=10)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert_same_bits(whole, read(out / 'results.parquet'))
