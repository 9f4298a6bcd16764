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
Work an offline run hands to a background thread: the CSV's formatting, the bag's writes.

A run's main thread steps the device and encodes the bag; the CSV's compiled
formatter (numba, ``nogil``) and the file writes (system calls) release the GIL,
so on a machine with two cores they can go on beside it.  :class:`OrderedWorker`
runs jobs one after the other in one thread, in the order they were submitted,
with a bounded queue (memory stays a few chunks); :class:`BackgroundFile` is a
write-only binary file whose writes that thread does, in order, with
``tell()`` counting what was handed to it.

Errors: the first exception a job raises (``OSError`` of a full disk, ...) is
raised again in the caller's thread at the next :meth:`~OrderedWorker.submit`
or at :meth:`~OrderedWorker.close`; later jobs are skipped.  Signals: Python
runs its handlers in the main thread only, and every wait here (a full queue,
the join) can be interrupted by them, so a :class:`~corexy_sim.offline.output.Terminated`
raised there ends the run as before; :meth:`~OrderedWorker.abort` then drops the
queued jobs and waits for the running one (a chunk: milliseconds), so that
nothing writes into a folder being removed.
"""

import os
import queue
import threading
from typing import Any, Callable, List, Optional

#: Jobs waiting at most (a submit blocks beyond): the memory of a few chunks.
DEPTH = 4
#: ``COREXY_SIM_OFFLINE_THREADS``: ``0`` keeps the CSV's formatting and the bag's writes
#: in the main thread, ``1`` always uses the background threads, unset (or ``auto``)
#: uses them where a core is free (:func:`background_enabled`).  The same bytes.
THREADS_VARIABLE = 'COREXY_SIM_OFFLINE_THREADS'
_STOP = object()


def background_enabled() -> bool:
    """
    Whether a run uses background threads (:data:`THREADS_VARIABLE`).

    By default wherever the process may run on two cores or more (its CPU mask, a
    container's limit): deterministic, whatever the machine's load is at the start.
    Measured (2-core VM, load about 1 from the benchmark itself): 600 s with the
    bag 2.95 s wall against 3.72 s without the threads, CSV only 1.84 against 1.97 s;
    on a machine whose cores are all busy the threads cost CPU (0.4-0.7 s in
    600 s) for little or no gain in wall time, and ``COREXY_SIM_OFFLINE_THREADS=0``
    turns them off.
    """
    value = os.environ.get(THREADS_VARIABLE, 'auto').strip().lower()
    if value in ('0', '1'):
        return value == '1'
    return usable_cores() >= 2


def usable_cores() -> int:
    """Return the cores this process may run on (a CPU mask or a container may give fewer)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


class OrderedWorker:
    """
    Run callables in one background thread, one after the other, in submission order.

    :param depth: jobs that may wait in the queue (a submit blocks beyond)
    :param name: the thread's name
    """

    def __init__(self, depth: int = DEPTH, name: str = 'corexy-sim-worker'):
        self._queue: 'queue.Queue[Any]' = queue.Queue(maxsize=max(1, int(depth)))
        self._error: Optional[BaseException] = None
        self._closed = False
        self._dropping = False
        # A daemon: a process that dies of an error elsewhere never hangs on it
        # (close and abort, always called by the sinks, join it).
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            job = self._queue.get()
            if job is _STOP:
                return
            if self._error is None and not self._dropping:
                try:
                    job()
                except BaseException as e:  # handed to the caller's thread
                    self._error = e

    def raise_error(self) -> None:
        """Raise the first exception a job raised, if any (the later jobs were skipped)."""
        if self._error is not None:
            raise self._error

    def submit(self, job: Callable[[], Any]) -> None:
        """
        Queue ``job()`` (waits while :data:`DEPTH` jobs are queued).

        :raises BaseException: the first error of an earlier job
        """
        if self._closed:
            raise ValueError('submit to a closed OrderedWorker')
        self.raise_error()
        self._queue.put(job)

    def close(self) -> None:
        """
        Run every queued job, stop the thread; raise the first error of a job.

        :raises BaseException: the first error of a job
        """
        if not self._closed:
            self._queue.put(_STOP)
            self._closed = True
        self._thread.join()
        self.raise_error()

    def abort(self) -> None:
        """Drop the queued jobs, wait for the running one, stop the thread (no error)."""
        # Also after a close() that a signal interrupted: its queued jobs are dropped too.
        self._closed = self._dropping = True
        while True:
            try:
                self._queue.get_nowait()
            except queue.Empty:
                break
        if self._thread.is_alive():
            self._queue.put(_STOP)
            self._thread.join()


class BackgroundFile:
    """
    A write-only binary file whose writes a background thread does, in order.

    Writes gather into batches of about ``batch_bytes``, each written by one
    ``os.writev`` call in the thread (one release of the GIL per batch, not per
    buffer: a thread that takes the GIL back often slows the main thread);
    small writes are copied, :meth:`write_owned` keeps a reference (the caller
    never changes the buffer again).  :meth:`tell` is the position after
    everything written so far.

    :param raw: the open file (binary; its buffered bytes are flushed first, then
        the batches go to its descriptor at its current position)
    :param position: its current position [bytes]
    :param batch_bytes: hand a batch over once this many bytes have gathered
    :param depth: batches waiting at most (:class:`OrderedWorker`)
    """

    def __init__(self, raw: Any, position: int = 0, batch_bytes: int = 4 << 20,
                 depth: int = 4):
        raw.flush()
        self.raw = raw
        self._fd = raw.fileno()
        self._pos = int(position)
        self._small = bytearray()
        self._batch: List[Any] = []
        self._batch_size = 0
        self._batch_bytes = int(batch_bytes)
        self._worker = OrderedWorker(depth, name='corexy-sim-file')
        self.closed = False

    def write(self, data: Any) -> int:
        """Append ``data`` (bytes-like, copied); return its length."""
        size = memoryview(data).nbytes
        self._small += data
        self._pos += size
        if len(self._small) >= _SMALL_BYTES:
            self._keep_small()
            self._maybe_hand_over()
        return size

    def write_owned(self, data: Any) -> int:
        """Append ``data`` without copying it; the caller must never change it again."""
        view = memoryview(data).cast('B')
        self._keep_small()
        if view.nbytes:
            self._batch.append(view)
            self._batch_size += view.nbytes
            self._pos += view.nbytes
        self._maybe_hand_over()
        return view.nbytes

    def _keep_small(self) -> None:
        if self._small:
            self._batch.append(self._small)
            self._batch_size += len(self._small)
            self._small = bytearray()

    def _maybe_hand_over(self, force: bool = False) -> None:
        if self._batch and (force or self._batch_size >= self._batch_bytes):
            batch, fd = self._batch, self._fd
            self._batch, self._batch_size = [], 0
            self._worker.submit(lambda: write_all(fd, batch))

    def tell(self) -> int:
        """Return the position after everything written [bytes]."""
        return self._pos

    def flush(self) -> None:
        """Hand everything gathered over (it reaches the file in the background)."""
        self._keep_small()
        self._maybe_hand_over(force=True)

    def close(self) -> None:
        """Write everything, close the file; raise the first error of a write."""
        if self.closed:
            return
        self.closed = True
        try:
            self.flush()
            self._worker.close()
        except BaseException:
            self._worker.abort()
            raise
        finally:
            self.raw.close()

    def abort(self) -> None:
        """Drop what was not written yet, close the file (no error)."""
        if not self.closed:
            self.closed = True
            self._worker.abort()
            try:
                self.raw.close()
            except OSError:   # the write that failed already said so
                pass


#: Small writes are copied together up to this size before joining a batch [bytes].
_SMALL_BYTES = 1 << 16
_IOV_MAX = 1024


def write_all(fd: int, buffers: List[Any]) -> None:
    """
    Write ``buffers`` one after the other to the file descriptor ``fd``, whole.

    ``os.writev`` of up to 1024 buffers a call (partial writes continued).

    :param fd: an open file descriptor
    :param buffers: bytes-like objects, C-contiguous
    :raises OSError: as the system call
    """
    views = [memoryview(b).cast('B') for b in buffers]
    views = [v for v in views if v.nbytes]
    while views:
        done = os.writev(fd, views[:_IOV_MAX])
        k = 0
        while k < len(views) and done >= views[k].nbytes:
            done -= views[k].nbytes
            k += 1
        views = views[k:]
        if done:
            views[0] = views[0][done:]
