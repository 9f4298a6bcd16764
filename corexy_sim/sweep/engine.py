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
Running a sweep on Dask: chunks as tasks, parts written as they finish, resume.

:func:`run_sweep` splits the runs that DIR does not hold yet into chunks of
``chunk_size`` runs, submits each as a task of
:func:`corexy_sim.sweep.tasks.run_chunk` (a bounded number in flight, so the
client's memory does not grow with the sweep), writes each result as a Parquet
part when it arrives, and merges the parts into ``results.parquet`` at the end.
The cluster is an in-process :class:`distributed.LocalCluster` (one worker
thread per core in this process, the compiled kernels loaded once) unless
``scheduler`` names a running one; ``workers=0`` runs the chunks in this process
without Dask (for debugging and small sweeps).  On a cluster, a worker process
that dies loses only its running tasks, which Dask runs again elsewhere; an
interrupted client leaves DIR resumable.
"""

import importlib.util
import logging
import math
import os
import sys
import time
from typing import Callable, Optional
import uuid

from corexy_sim.batch import concurrent_runs_safe
from corexy_sim.errors import MissingExtra
from corexy_sim.offline.output import raise_if_terminated
from corexy_sim.sweep import store
from corexy_sim.sweep.metrics import REFERENCE_METRICS
from corexy_sim.sweep.report import Summary, SUMMARY_FILE
from corexy_sim.sweep.spec import Plan, SpecError
from corexy_sim.sweep.tasks import reference_path, run_chunk

#: Largest default chunk [runs]: one BatchDevices of this many devices per task
#: (about 1 KB each while stepping).
MAX_CHUNK = 8192
#: Seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT = 10.0
#: Environment for ``dask worker`` processes (README, On a cluster).  Dask's
#: statistical profiler samples every worker thread's stack each 10 ms; against a
#: chunk (one long compiled call) it made a worker about 1.5x slower than the same
#: chunk in a plain process (bench/sweep_throughput.py, 2026-12-17), so it is off;
#: the dashboard's profile page stays empty.
WORKER_ENV = {'DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED': 'False'}
#: The same, as Dask configuration, for the in-process LocalCluster's workers.
WORKER_CONFIG = {'distributed.worker.profile.enabled': False}


class SweepResult:
    """
    What a sweep wrote.

    :ivar out: the folder
    :ivar runs: rows of results.parquet
    :ivar status: {status: count}
    :ivar ran: runs simulated by this call (fewer when resuming)
    :ivar files: file names written into the folder
    :ivar wall: wall time of this call [s]
    """

    def __init__(self, out, runs, status, ran, files, wall):
        self.out, self.runs, self.status, self.ran = out, runs, status, ran
        self.files, self.wall = files, wall


def default_chunk(runs: int, workers: int) -> int:
    """
    Return the default chunk size [runs per task].

    At least two tasks per worker, at most :data:`MAX_CHUNK` runs each, and a
    number of tasks that is a multiple of the workers, so that no worker idles
    through the last round.

    :param runs: runs of the sweep
    :param workers: workers (threads or processes) that run tasks
    """
    workers = max(1, workers)
    tasks = max(2 * workers, math.ceil(runs / MAX_CHUNK))
    tasks = math.ceil(tasks / workers) * workers
    return max(1, math.ceil(runs / tasks))


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _prepare_out(out: str, plan: Plan, resume: bool) -> None:
    if resume:
        if not os.path.isdir(out):
            raise SpecError('--resume', f'{out} does not exist: nothing to resume')
        store.check_resume(out, plan)
        return
    if os.path.exists(out) and (not os.path.isdir(out) or os.listdir(out)):
        raise SpecError('--out', f'{out} exists and is not an empty folder (use --resume to '
                        'finish the sweep it holds, or another folder)')
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as e:
        raise SpecError('--out', f'{out}: cannot create the folder: {e.strerror}') from None
    store.write_spec(out, plan)


def _connect(scheduler: Optional[str], workers: Optional[int], timeout: float):
    # Returns (client, the LocalCluster or None, numba threads per chunk or None).
    try:
        import distributed
    except ImportError:
        raise MissingExtra('distributed', 'corexy-sim sweep on Dask', store.SWEEP_EXTRA) \
            from None
    if scheduler:
        try:
            client = distributed.Client(scheduler, timeout=timeout, set_as_default=False)
        except (OSError, ValueError, TypeError) as e:
            raise SpecError('--scheduler', f'{scheduler} is unreachable after {timeout:g} s '
                            f'({" ".join(str(e).split())[:200]})') from None
        return client, None, None
    cores = os.cpu_count() or 1
    n = workers or cores
    # Worker threads of this process, not worker processes: the compiled kernels are
    # loaded once, here (a worker process paid numba's import and the kernels' load,
    # 0.5 to 1 s, plus its own start: about 4.7 s of a 10 s sweep of 10^8
    # device-steps), and a chunk's stepping releases the GIL (nogil kernels), so the
    # threads step on all the cores at once.  Each gets its share of the cores as
    # numba threads (numba's count is per calling thread).  numba's workqueue layer
    # aborts on two parallel launches at once: there, one thread steps the chunks,
    # each over every core.
    threads = max(1, cores // n)
    if n > 1 and not concurrent_runs_safe():
        n, threads = 1, cores
    import dask
    with dask.config.set(WORKER_CONFIG):
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=False,
                                           dashboard_address=':0', silence_logs=logging.ERROR)
    client = distributed.Client(cluster, set_as_default=False)
    return client, cluster, threads


def _dashboard(client) -> str:
    try:
        services = client.scheduler_info().get('services', {})
    except (OSError, KeyError):
        services = {}
    if 'dashboard' not in services:
        return 'not available (the scheduler runs without one)'
    if importlib.util.find_spec('bokeh') is None:
        # distributed serves the page only with bokeh (on the scheduler's machine).
        return f'{client.dashboard_link} (its plots need bokeh>=3.1 where the scheduler runs)'
    return client.dashboard_link


def run_sweep(plan: Plan, out: str, scheduler: Optional[str] = None,
              workers: Optional[int] = None, resume: bool = False,
              chunk_size: Optional[int] = None, connect_timeout: float = CONNECT_TIMEOUT,
              log: Optional[Callable[[str], None]] = _stderr,
              progress_every: float = 2.0, heatmaps: bool = True) -> SweepResult:
    """
    Run a sweep into a folder: results.parquet, spec.yaml, summary.md, heatmaps.

    :param plan: the sweep (:func:`corexy_sim.sweep.spec.load`)
    :param out: the folder; missing or empty, or with ``resume`` one this spec started
    :param scheduler: address of a running Dask scheduler (``tcp://HOST:8786``), or None
        for an in-process LocalCluster
    :param workers: worker threads of the in-process LocalCluster (default: one per
        core), each stepping its chunks on cores // workers numba threads (one thread
        over every core where numba's threading layer is workqueue, which is not
        thread-safe); 0 runs the chunks in this process without Dask
    :param resume: finish the sweep in ``out``, running only the runs it lacks
    :param chunk_size: runs per task (default :func:`default_chunk`); the table
        does not depend on it
    :param connect_timeout: seconds to wait for ``scheduler``
    :param log: called with each progress and status line (None: silent)
    :param progress_every: seconds between progress lines
    :param heatmaps: draw the heatmaps of a 2-D grid (matplotlib; a second or so each)
    :raises SpecError: on a bad folder, chunk size or an unreachable scheduler
    """
    t0 = time.perf_counter()
    log = log or (lambda msg: None)
    if workers is not None and (isinstance(workers, bool) or not 0 <= workers <= 4096):
        raise SpecError('--workers', f'= {workers!r} must be between 0 and 4096')
    if chunk_size is not None and (isinstance(chunk_size, bool) or not 1 <= chunk_size
                                   <= store.ROW_GROUP * 16):
        raise SpecError('--chunk-size', f'= {chunk_size!r} must be between 1 and '
                        f'{store.ROW_GROUP * 16}')
    store.pyarrow()
    _prepare_out(out, plan, resume)
    if resume and os.path.exists(os.path.join(out, store.RESULTS_FILE)):
        log(f'sweep: {out} is complete already ({plan.runs} runs)')
        return SweepResult(out, plan.runs, {}, 0, [store.RESULTS_FILE], 0.0)
    todo = store.missing_ranges(store.done_ranges(out, plan.runs), plan.runs)
    remaining = sum(b - a for a, b in todo)
    client = cluster = threads = None
    where = 'this process (no Dask)'
    try:
        if workers != 0 and remaining:
            client, cluster, threads = _connect(scheduler, workers, connect_timeout)
            n_workers = len(client.scheduler_info().get('workers', {})) or (workers or 1)
            where = (f'the Dask scheduler {scheduler} with {n_workers} worker(s)' if scheduler
                     else f'an in-process LocalCluster with {n_workers} worker thread(s) of '
                     f'{threads} numba thread(s)')
            log(f'sweep: dashboard {_dashboard(client)}')
        else:
            n_workers = 1
        size = chunk_size or default_chunk(plan.runs, n_workers)
        chunks = [(s, min(s + size, b)) for a, b in todo for s in range(a, b, size)]
        log(f'sweep: {plan.runs} runs of {plan.steps} steps; {remaining} to run in '
            f'{len(chunks)} chunks of up to {size} on {where}')
        _run_chunks(plan, out, chunks, client, n_workers, threads, remaining, log,
                    progress_every)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    # A signal that the cluster's close (or a finalizer) swallowed ends the sweep here,
    # the parts kept for --resume, rather than after the merge.
    raise_if_terminated()
    summary = Summary(plan)
    files = [store.RESULTS_FILE, store.SPEC_FILE, SUMMARY_FILE]
    wall = 0.0

    def report():
        # Before results.parquet appears: its presence means nothing is left to do.
        nonlocal wall
        wall = time.perf_counter() - t0
        with open(os.path.join(out, SUMMARY_FILE), 'w', encoding='utf-8') as f:
            f.write(summary.markdown(wall, where))
        if heatmaps:
            files.extend(summary.heatmaps(out))

    store.merge(out, plan, visit=summary.visit, before_commit=report)
    if os.path.exists(os.path.join(out, store.TRAJECTORIES_FILE)):
        files.append(store.TRAJECTORIES_FILE)
    status = dict(summary.status)
    log(f'sweep: wrote {os.path.join(out, store.RESULTS_FILE)}: {plan.runs} runs ('
        + ', '.join(f'{k} {v}' for k, v in sorted(status.items())) + f') in {wall:.1f} s')
    return SweepResult(out, plan.runs, status, remaining, files, wall)


def _run_chunks(plan, out, chunks, client, n_workers, threads, total, log, every) -> None:
    done = 0
    start = time.perf_counter()
    last = [start]

    def progress(final=False):
        now = time.perf_counter()
        if not final and now - last[0] < every:
            return
        last[0] = now
        rate = done / (now - start) if now > start else 0.0
        eta = (total - done) / rate if rate > 0 else math.inf
        log(f'sweep: {done}/{total} runs ({100.0 * done / max(total, 1):.0f}%), '
            f'{rate:.3g} runs/s, ETA {eta:.0f} s')

    need_ref = bool(set(plan.metrics) & set(REFERENCE_METRICS))
    if client is None:
        ref = reference_path(plan) if need_ref and chunks else None
        for a, b in chunks:
            store.write_part(out, plan, a, b, run_chunk(plan, a, b, ref))
            raise_if_terminated()
            done += b - a
            progress()
        progress(final=True)
        return
    from distributed import as_completed
    token = uuid.uuid4().hex[:12]
    ref = client.submit(reference_path, plan, key=f'corexy-ref-{token}') if need_ref else None
    # Enough in flight to keep every worker busy, few enough that the client holds
    # only a handful of results.
    limit = 2 * max(1, n_workers) + 2
    pending = iter(chunks)
    ranges = {}

    def submit(ac=None):
        item = next(pending, None)
        if item is None:
            return None
        a, b = item
        fut = client.submit(run_chunk, plan, a, b, ref, threads,
                            key=f'corexy-chunk-{token}-{a}-{b}')
        ranges[fut.key] = item
        if ac is not None:
            ac.add(fut)
        return fut

    first = [f for f in (submit() for _ in range(limit)) if f is not None]
    futures = as_completed(first, loop=client.loop)
    for fut in futures:
        a, b = ranges.pop(fut.key)
        cols = fut.result()
        fut.release()
        store.write_part(out, plan, a, b, cols)
        raise_if_terminated()
        done += b - a
        progress()
        submit(futures)
    progress(final=True)
