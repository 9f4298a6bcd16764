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
device's step, so the ROS node never imports numba).  Every function marked
:func:`corexy_sim.solvers.common.kernel` is registered with
``numba.extending.register_jitable``: interpreted callers keep the Python
function, compiled ones get it compiled (nopython, no fastmath).  One driver per
solver (``njit(parallel=True, cache=True)``) runs
:func:`corexy_sim.solvers.drive.advance_device` for every device in a ``prange``
loop; a driver is cached on disk, keyed by numba on this file's contents, and by
:class:`_KernelSourcesLocator` on every kernel source besides (an edited solver
never loads a stale cache).
"""

import hashlib
import pathlib

from corexy_sim.solvers import article, common, drive, exact, zoh
import numba
from numba.extending import register_jitable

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

_OPTIONS = {'cache': True, 'parallel': True, 'nogil': True}


@numba.njit(**_OPTIONS)
def run_zoh(table, index, volts, state, flags, saturated, hist, rec, codes, bad):
    """Advance every device with zoh (see :func:`corexy_sim.solvers.drive.advance_device`)."""
    for i in numba.prange(index.shape[0]):
        bad[i] = _advance(_zoh, table[index[i]], volts, i, state, flags, saturated, hist, rec,
                          codes)


@numba.njit(**_OPTIONS)
def run_exact(table, index, volts, state, flags, saturated, hist, rec, codes, bad):
    """Advance every device with exact (see :func:`corexy_sim.solvers.drive.advance_device`)."""
    for i in numba.prange(index.shape[0]):
        bad[i] = _advance(_exact, table[index[i]], volts, i, state, flags, saturated, hist, rec,
                          codes)


@numba.njit(**_OPTIONS)
def run_article(table, index, volts, state, flags, saturated, hist, rec, codes, bad):
    """Advance every device with article (see :func:`corexy_sim.solvers.drive.advance_device`)."""
    for i in numba.prange(index.shape[0]):
        bad[i] = _advance(_article, table[index[i]], volts, i, state, flags, saturated, hist,
                          rec, codes)


#: The driver of each solver, by its registry index.
DRIVERS = (run_zoh, run_exact, run_article)
