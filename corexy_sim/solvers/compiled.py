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
The solvers compiled: numba drivers around the same scalar steps (the one numba import).

Loaded on first use by :func:`corexy_sim.solvers.load_compiled` (never by the
device's step, so the ROS node never imports numba). Every function marked
:func:`corexy_sim.solvers.common.kernel` is registered with
``numba.extending.register_jitable``: interpreted callers keep the Python function,
compiled ones get it compiled (nopython, no fastmath). Per solver, a serial driver
(``one_<solver>``, ``njit(cache=True)``) runs
:func:`corexy_sim.solvers.drive.advance_device` for one device, and a parallel
one (``run_<solver>``, ``parallel=True``) calls it for every device of a batch in
a ``prange`` loop.  Each is cached on disk, keyed by numba on this file's
contents, and by :class:`_KernelSourcesLocator` on every kernel source besides
(an edited solver never loads a stale cache).
"""

import contextlib
import hashlib
import pathlib
import sys
from typing import Iterator, Optional

from corexy_sim.solvers import article, common, drive, exact, zoh
import numpy as np


@contextlib.contextmanager
def unimportable(*names: str) -> Iterator[None]:
    """
    Make the modules ``names`` that are not imported yet unimportable, for the block only.

    A ``None`` entry in :data:`sys.modules` makes ``import name`` (and of any submodule)
    raise :class:`ModuleNotFoundError`; on leaving, the entries put there are removed
    again, so a later import of those modules works as usual.  A module already
    imported is left alone.

    :param names: dotted module names
    """
    added = [name for name in names if name not in sys.modules]
    for name in added:
        sys.modules[name] = None
    try:
        yield
    finally:
        for name in added:
            if name in sys.modules and sys.modules[name] is None:
                del sys.modules[name]


#: Modules numba imports for optional features the kernels never use, made
#: unimportable while numba loads (unless the process imported them already).  CPU
#: they cost a first call (bench/offline_run.py --bounds):
#:
#: * ``scipy``: numba.np.arraymath's module-level ``_check_blas()`` imports
#:   ``scipy.linalg.cython_blas`` when the first kernel is compiled or loaded from the
#:   cache, and with it all of scipy.linalg, scipy's array API layer and numpy.f2py
#:   (about 0.3 s).  Blocked, numba records that there is no BLAS: njit code of this
#:   process cannot use np.dot, ``@`` or np.linalg (a typing error says so); these
#:   kernels use none.  A process that imported scipy.linalg first (identification)
#:   keeps numba's BLAS; one that imports scipy later uses it as usual.
#: * ``coverage``: numba.misc.coverage_support imports it at ``import numba`` only to
#:   report compiled lines to a running measurement (about 0.08 s); under
#:   ``coverage run`` it is imported already, so never blocked there.
#: * ``cffi``: numba.core.typing.cffi_utils imports it (and pycparser) when the first
#:   kernel loads, for calling cffi functions from njit code (about 0.06 s); these
#:   kernels call none.
NUMBA_EXTRAS_UNUSED = ('scipy', 'scipy.linalg', 'coverage', 'cffi')

with unimportable(*NUMBA_EXTRAS_UNUSED):
    import numba
    # numba's target context imports these two when the first kernel is compiled or
    # loaded; imported now, their optional imports happen inside this block.
    import numba.core.typing.cffi_utils  # noqa: F401
    from numba.extending import register_jitable
    import numba.np.arraymath  # noqa: F401

for _function in common.KERNELS:
    register_jitable(_function)

_SOURCES = tuple(pathlib.Path(module.__file__) for module in (common, drive, zoh, exact, article))


def _sources_digest() -> bytes:
    digest = hashlib.sha256()
    for path in _SOURCES:
        digest.update(path.read_bytes())
    return digest.digest()


def _install_locator() -> None:
    # numba keys a cache on the source file of the compiled function only; the
    # drivers' code also comes from the solver modules, so their contents join the
    # stamp.  Best effort: numba's internal caching module is not a public API.
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover
        return
    base = getattr(caching, '_CacheLocator', None)
    inner_classes = [getattr(caching, name, None) for name in (
        'UserProvidedCacheLocator', 'InTreeCacheLocator', 'UserWideCacheLocator')]
    impl = getattr(caching, 'CacheImpl', None)
    if base is None or impl is None or None in inner_classes:  # pragma: no cover
        return
    here = str(pathlib.Path(__file__).resolve())

    class _KernelSourcesLocator(base):
        """numba's own locators (user dir, in-tree, user-wide), stamped by every kernel source."""

        def __init__(self, inner):
            self._inner = inner

        def ensure_cache_path(self):
            self._inner.ensure_cache_path()

        def get_cache_path(self):
            return self._inner.get_cache_path()

        def get_source_stamp(self):
            return (self._inner.get_source_stamp(), _sources_digest())

        def get_disambiguator(self):
            return self._inner.get_disambiguator()

        @classmethod
        def from_function(cls, py_func, py_file):
            if str(pathlib.Path(py_file).resolve()) != here:
                return None
            for inner_class in inner_classes:
                inner = inner_class.from_function(py_func, py_file)
                if inner is not None:
                    return cls(inner)
            return None

    if not any(getattr(c, '__name__', '') == '_KernelSourcesLocator'
               for c in impl._locator_classes):
        impl._locator_classes.insert(0, _KernelSourcesLocator)


_install_locator()

_advance = drive.advance_device
_zoh, _exact, _article = zoh.step_kernel, exact.step_kernel, article.step_kernel

# A serial driver per solver advances one device (CoreXYDevice.run, a batch of one);
# the parallel one spreads a batch over the cores and calls the serial one per device.
# Apart, each compiles only when it is called: a device's run never pays for the
# parallel lowering, and the batch reuses the serial driver's compiled code (numba
# links a called dispatcher's library rather than compiling its body a second time, as
# long as the types agree: prange's index is a uint64, hence np.int64(i)).
_SERIAL = {'cache': True, 'nogil': True}
_PARALLEL = {'cache': True, 'nogil': True, 'parallel': True}


@numba.njit(**_SERIAL)
def one_zoh(row, volts, i, state, flags, saturated, hist, rec, codes, brec, bcodes):
    """Advance device ``i`` with zoh (:func:`corexy_sim.solvers.drive.advance_device`)."""
    return _advance(_zoh, row, volts, i, state, flags, saturated, hist, rec, codes, brec,
                    bcodes)


@numba.njit(**_SERIAL)
def one_exact(row, volts, i, state, flags, saturated, hist, rec, codes, brec, bcodes):
    """Advance device ``i`` with exact (:func:`corexy_sim.solvers.drive.advance_device`)."""
    return _advance(_exact, row, volts, i, state, flags, saturated, hist, rec, codes, brec,
                    bcodes)


@numba.njit(**_SERIAL)
def one_article(row, volts, i, state, flags, saturated, hist, rec, codes, brec, bcodes):
    """Advance device ``i`` with article (:func:`corexy_sim.solvers.drive.advance_device`)."""
    return _advance(_article, row, volts, i, state, flags, saturated, hist, rec, codes, brec,
                    bcodes)


@numba.njit(**_PARALLEL)
def run_zoh(table, index, volts, state, flags, saturated, hist, rec, codes, brec, bcodes, bad):
    """Advance every device with zoh, in parallel (``bad[i]``: :func:`one_zoh`'s result)."""
    for i in numba.prange(index.shape[0]):
        bad[i] = one_zoh(table[index[i]], volts, np.int64(i), state, flags, saturated, hist,
                         rec, codes, brec, bcodes)


@numba.njit(**_PARALLEL)
def run_exact(table, index, volts, state, flags, saturated, hist, rec, codes, brec, bcodes,
              bad):
    """Advance every device with exact, in parallel (``bad[i]``: :func:`one_exact`'s result)."""
    for i in numba.prange(index.shape[0]):
        bad[i] = one_exact(table[index[i]], volts, np.int64(i), state, flags, saturated, hist,
                           rec, codes, brec, bcodes)


@numba.njit(**_PARALLEL)
def run_article(table, index, volts, state, flags, saturated, hist, rec, codes, brec, bcodes,
                bad):
    """Advance every device with article, in parallel (:func:`one_article` per device)."""
    for i in numba.prange(index.shape[0]):
        bad[i] = one_article(table[index[i]], volts, np.int64(i), state, flags, saturated, hist,
                             rec, codes, brec, bcodes)


#: The serial driver of each solver (one device), by its registry index.
SERIAL = (one_zoh, one_exact, one_article)
#: The parallel driver of each solver (a batch), by its registry index.
DRIVERS = (run_zoh, run_exact, run_article)


def set_threads(n: int) -> int:
    """
    Set numba's thread count for the calling thread, capped at the threads it started.

    :param n: threads, >= 1 (checked by the caller)
    :returns: the count now in effect for this thread
    """
    numba.set_num_threads(min(int(n), numba.config.NUMBA_NUM_THREADS))
    return numba.get_num_threads()


def threading_layer() -> Optional[str]:
    """Return the threading layer numba chose (``tbb``, ``omp``, ``workqueue``); None before."""
    try:
        return numba.threading_layer()
    except ValueError:
        return None
