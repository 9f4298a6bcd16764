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
The offline run's background threads: the same bytes as the main thread alone, errors kept.

The CSV formatted and written in background threads (chunks in order, a chunk
in two halves at once) against the same sink in the main thread and against
Python's ``%`` (the interpreted path); the bag's records built in place
(:class:`~corexy_sim.offline.bag.StepRecords`) against the per-topic codec rows;
whole runs with the threads on and off (``COREXY_SIM_OFFLINE_THREADS=0``) and
with numba switched off (``COREXY_SIM_JIT=0``), byte for byte; a full disk
(``/dev/full``) seen by a background write raised in the caller.
"""

import os
import pathlib
import subprocess
import sys
import threading
import time
import types

from corexy_sim.offline import background, csvformat, runner
from corexy_sim.offline.background import BackgroundFile, OrderedWorker
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
HOSTILE = [0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, 1.7976931348623157e308, 0.5, 2.5,
           1e-5, 9.999999999995e-5, 999999999999.5, 1e12, 123456789012.5, 1 / 3, 1e-33, 1e55]


def test_worker_runs_jobs_in_order_in_another_thread():
    worker = OrderedWorker(depth=2)
    seen = []
    for k in range(50):
        worker.submit(lambda k=k: seen.append((k, threading.get_ident())))
    worker.close()
    assert [k for k, _ in seen] == list(range(50))
    assert {ident for _, ident in seen} != {threading.get_ident()}


def test_worker_raises_the_first_error_and_skips_the_rest():
    worker = OrderedWorker(depth=1)
    ran = []

    def fail():
        raise OSError(28, 'No space left on device')
    worker.submit(lambda: ran.append(1))
    worker.submit(fail)
    worker.submit(lambda: ran.append(3))
    with pytest.raises(OSError, match='No space'):
        worker.close()
    assert ran == [1]
    with pytest.raises(OSError):   # still raised: nothing after it was written
        worker.close()


def test_worker_abort_drops_queued_jobs_and_waits_for_the_running_one():
    worker = OrderedWorker(depth=8)
    started, ran = threading.Event(), []

    def slow():
        started.set()
        time.sleep(0.2)
        ran.append('slow')
    worker.submit(slow)
    for k in range(5):
        worker.submit(lambda k=k: ran.append(k))
    assert started.wait(10)
    worker.abort()
    assert ran == ['slow']   # finished before abort returned; the queued ones dropped
    with pytest.raises(ValueError):
        worker.submit(lambda: None)


def test_background_file_writes_the_same_bytes_and_counts_them(tmp_path):
    rng = np.random.default_rng(3)
    parts = [rng.integers(0, 256, int(size), dtype=np.uint8).tobytes()
             for size in rng.integers(0, 300000, 60)]
    with open(tmp_path / 'direct', 'wb') as f:
        for part in parts:
            f.write(part)
    raw = open(tmp_path / 'background', 'wb')
    raw.write(b'head')
    out = BackgroundFile(raw, 4, batch_bytes=100000, depth=2)
    expected = 4
    for k, part in enumerate(parts):
        if k % 3 == 0:
            out.write_owned(part)
        else:
            out.write(memoryview(part))
        expected += len(part)
        assert out.tell() == expected
    out.close()
    assert (tmp_path / 'background').read_bytes() == b'head' + (tmp_path / 'direct').read_bytes()


@pytest.mark.skipif(not os.path.exists('/dev/full'), reason='needs /dev/full (Linux)')
def test_a_full_disk_seen_by_the_background_thread_is_raised_at_close():
    out = BackgroundFile(open('/dev/full', 'wb', buffering=0), batch_bytes=10)
    out.write(b'x' * 100)
    with pytest.raises(OSError) as err:
        out.close()
    assert err.value.errno == 28
    assert out.raw.closed


def test_the_threads_variable_switches_them_on_and_off(monkeypatch):
    for value, expected in (('0', False), ('1', True), (' 1 ', True)):
        monkeypatch.setenv(background.THREADS_VARIABLE, value)
        assert background.background_enabled() is expected
    monkeypatch.setenv(background.THREADS_VARIABLE, 'auto')
    assert background.background_enabled() is (background.usable_cores() >= 2)
    monkeypatch.setattr(background, 'usable_cores', lambda: 1)
    assert background.background_enabled() is False   # no core to spare
    monkeypatch.setattr(background, 'usable_cores', lambda: 2)
    assert background.background_enabled() is True


def _chunks(seed):
    # Chunks of the CSV's columns: hostile and random floats, constant columns, bools.
    rng = np.random.default_rng(seed)
    for n in (1, 3000, 2049, 2500):
        cols = {}
        for j, name in enumerate(runner.COLUMNS):
            if name in runner.BOOL_COLUMNS:
                cols[name] = rng.random(n) < 0.5
            elif name.startswith('torque_bound') or name.startswith('voltage_bound'):
                cols[name] = np.full(n, 1.25 * (j + 1))   # constant within the chunk
            else:
                x = rng.normal(size=n) * 10.0 ** rng.integers(-40, 60, n)
                x[:min(n, len(HOSTILE))] = HOSTILE[:n]
                cols[name] = rng.permutation(x)
        yield cols


def _csv(path, **kwargs):
    sink = runner.CsvSink(str(path), **kwargs)
    start = 0
    for cols in _chunks(seed=5):
        sink(start, cols)
        start += len(cols['t'])
    sink.close()
    return path.read_bytes()


def test_csv_in_background_threads_is_the_main_threads_and_percents_text(tmp_path):
    if not csvformat.compiled_available():
        pytest.skip('numba is not installed (or COREXY_SIM_JIT=0): no compiled formatter')
    threaded = _csv(tmp_path / 'threaded.csv', background=True)
    inline = _csv(tmp_path / 'inline.csv', background=False)
    percent = _csv(tmp_path / 'percent.csv', compiled=False)
    assert threaded == inline == percent
    assert threaded.count(b'\n') == 1 + 1 + 3000 + 2049 + 2500


def test_csv_sink_raises_a_full_disk_of_its_background_thread():
    if not csvformat.compiled_available():
        pytest.skip('numba is not installed (or COREXY_SIM_JIT=0): no compiled formatter')
    with pytest.raises(OSError) as err:
        with runner.CsvSink('/dev/full', background=True) as sink:
            for k, cols in enumerate(_chunks(seed=6)):
                sink(k, cols)
    assert err.value.errno == 28


def test_step_records_are_the_codec_rows_in_mcap_records():
    pytest.importorskip('rosbags')
    from corexy_sim.offline import bag
    from corexy_sim.ros.codecs import stamps_ns, topic_codecs
    codecs = list(topic_codecs('frame_ü').values())

    connections = [types.SimpleNamespace(id=cid) for cid in (3, 1, 7, 2, 5, 4)]
    assert len(connections) == len(codecs)
    rng = np.random.default_rng(9)
    n = 700
    cols = {'t': np.sort(rng.uniform(0.0, 2.0e9, n))}
    for codec in codecs:
        for name in codec.fields:
            if name.startswith('stuck') or name == 'saturated':
                cols[name] = rng.random(n) < 0.5
            else:
                x = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, n)
                x[:len(HOSTILE)] = HOSTILE
                cols[name] = x
    stamps = stamps_ns(cols['t'])
    rows = [codec.encode_states(cols, stamps) for codec in codecs]
    expected, offsets = bag._records(connections, stamps, rows)
    records = bag.StepRecords(connections, codecs)
    block = records.encode(cols, stamps)
    assert records.offsets == offsets and block.shape == expected.shape
    assert block.tobytes() == expected.tobytes()
    for got, want in zip(records.rows(block), rows):
        assert got.tobytes() == want.tobytes()


SCENARIO = """\
duration: 6.0
input:
  circle: {amplitude: 3.0, frequency: 0.5}
"""

#: A run of SCENARIO on the compiled path (the runner's threshold forced), into argv[1].
FORCED = """
import sys
from corexy_sim.offline import run_to_folder, runner, scenario
runner.COMPILED_MIN_STEPS = run_to_folder.COMPILED_MIN_STEPS = 0
run_to_folder.run_to_folder(scenario.load(sys.argv[2]), sys.argv[1], bag=True, chunk=2500)
"""


def _forced_run(tmp_path, out, **env):
    path = tmp_path / 's.yaml'
    path.write_text(SCENARIO)
    done = subprocess.run([sys.executable, '-W', 'ignore', '-c', FORCED, str(out), str(path)],
                          cwd=ROOT, env=dict(os.environ, **env), capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return ((out / 'trajectory.csv').read_bytes(), (out / 'bag' / 'bag.mcap').read_bytes(),
            (out / 'bag' / 'metadata.yaml').read_bytes())


def test_runs_with_threads_without_and_without_numba_write_the_same_bytes(tmp_path):
    pytest.importorskip('rosbags')
    # 6000 steps in chunks of 2500: the CSV's second chunk is formatted in halves,
    # the bag spans several MCAP chunks.
    threaded = _forced_run(tmp_path, tmp_path / 'threaded', **{background.THREADS_VARIABLE: '1'})
    main_only = _forced_run(tmp_path, tmp_path / 'main', **{background.THREADS_VARIABLE: '0'})
    interpreted = _forced_run(tmp_path, tmp_path / 'interpreted', COREXY_SIM_JIT='0')
    assert threaded == main_only == interpreted
    assert threaded[0].count(b'\n') == 6001 and len(threaded[1]) > 3 * 2 ** 20
