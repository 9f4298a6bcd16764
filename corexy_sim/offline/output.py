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
Output folders that are never half-written nor overwritten by surprise.

:func:`check_out` decides, before any work, whether ``DIR`` may be written:
it must be a folder path (not empty, not a file, not a dangling link) whose
parent can be created and written, and either missing, empty, or replaced whole
with ``force=True``; it must not contain the inputs of the run nor the current
folder (which ``force`` would delete).  :class:`StagedFolder` then writes into a
temporary folder next to ``DIR`` and swaps it in only when complete; on any
exception, ``KeyboardInterrupt`` and :class:`Terminated` included, the temporary
folder is removed and ``DIR`` is untouched.

:func:`terminate_on_signals` turns SIGTERM, SIGHUP and SIGINT into a
:class:`Terminated` exception so that this cleanup runs (the CLI then exits with
128 + the signal number, the shell's convention).
:func:`corexy_sim.offline.run_to_folder.run_to_folder` puts the three together: a
scenario's outputs, streamed into a staged folder.
"""

import contextlib
import os
import shutil
import signal
import tempfile
from typing import Iterable, Iterator, List, Optional

from corexy_sim.errors import CoreXYError

#: The signals that end a run cleanly: exit status 128 + number (129, 130, 143).
TERMINATING_SIGNALS = tuple(s for s in (getattr(signal, 'SIGHUP', None), signal.SIGINT,
                                        signal.SIGTERM) if s is not None)


#: Linux's limits on a path and on one name in it [bytes].
_PATH_MAX, _NAME_MAX = 4096, 255


class OutputError(CoreXYError):
    """
    An output folder cannot be used; nothing was written.

    ``name`` is the option, ``value`` the path (also kept as ``option`` and ``path``).

    :param option: the option that named it, e.g. ``'--out'``
    :param path: the folder as given
    :param rule: what is wrong
    """

    def __init__(self, option: str, path: str, rule: str):
        self.option, self.path, self.rule = option, path, rule
        self.name, self.value = option, path
        super().__init__(f'{option} {path!r}: {rule}')


class Terminated(BaseException):
    """
    A terminating signal arrived (not an ``Exception``: only cleanup code sees it).

    :param signum: the signal number
    """

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f'terminated by {signal.Signals(signum).name}')

    @property
    def exit_status(self) -> int:
        """128 + the signal number (143 for SIGTERM, 129 SIGHUP, 130 SIGINT)."""
        return 128 + self.signum


#: The terminating signal caught by :func:`terminate_on_signals`' handler, if any.
_caught: List[int] = []

#: The outputs made whole since :func:`terminate_on_signals` was entered (real paths).
_written: List[str] = []


def record_written(path: str) -> None:
    """
    Note that ``path`` now holds a command's complete output.

    A signal may still arrive after that and before the command returns; its
    message then names what is whole instead of claiming nothing was written.

    :param path: the output (folder or file) just committed
    """
    _written.append(path)


def written_outputs() -> List[str]:
    """Return the outputs made whole since :func:`terminate_on_signals` was entered."""
    return list(_written)


#: How many :func:`signals_held` blocks are open (the handler then only notes the signal).
_held = [0]


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """
    Hold off the terminating signals for the block (a commit that must not stop halfway).

    Under :func:`terminate_on_signals` a signal sent meanwhile is noted and its
    :class:`Terminated` raised when the block ends: the process may have other
    threads (numba's, the background writers), any of which the kernel may pick to
    take a process-wide signal, so masking it in this thread alone would not hold
    it.  Without that handler (Python's ``KeyboardInterrupt``) only this thread's
    mask holds, which is enough where no other thread runs.
    """
    old = signal.pthread_sigmask(signal.SIG_BLOCK, set(TERMINATING_SIGNALS))
    _held[0] += 1
    try:
        yield
    finally:
        _held[0] -= 1
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
    if not _held[0]:
        raise_if_terminated()


def raise_if_terminated() -> None:
    """
    Raise :class:`Terminated` again if a terminating signal has been caught.

    The handler raises where the main thread happens to be, and that may be a
    finalizer (``__del__`` of an llvmlite object, run by the garbage collector),
    where Python prints the exception and carries on: the signal would be lost and
    the run would finish and commit.  The caught signal is kept, so a check before
    committing outputs (:class:`StagedFolder`) and at the end of
    :func:`terminate_on_signals` still ends the run as the signal asked.
    """
    if _caught:
        raise Terminated(_caught[0])


@contextlib.contextmanager
def terminate_on_signals() -> Iterator[None]:
    """
    Raise :class:`Terminated` in the main thread on SIGTERM, SIGHUP or SIGINT while active.

    After the first signal the others are ignored, so the cleanup it starts is
    not interrupted again.  The previous handlers come back on exit; a signal
    whose exception was swallowed (see :func:`raise_if_terminated`) is raised then.
    """
    def handler(signum, frame):
        for s in TERMINATING_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        _caught.append(signum)
        if not _held[0]:
            raise Terminated(signum)

    _caught.clear()
    _written.clear()
    previous = {s: signal.signal(s, handler) for s in TERMINATING_SIGNALS}
    try:
        yield
        raise_if_terminated()
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _caught.clear()


def _stage_prefix(out: str, kind: str) -> str:
    # '.DIR.tmp-' beside DIR: cut DIR's name so that the temporary name (prefix,
    # 8 random characters) fits in NAME_MAX (255) whenever DIR's own name does.
    return '.' + os.path.basename(out)[:200] + '.' + kind + '-'


def _inside(path: str, folder: str) -> bool:
    # Whether ``path`` is ``folder`` or lies below it (both absolute and real).
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def check_out(out: str, force: bool = False, inputs: Iterable[str] = (),
              option: str = '--out', need_bytes: int = 0) -> str:
    """
    Check, before any work, that ``out`` can receive a run's outputs; return its real path.

    :param out: the output folder as given
    :param force: replace an existing non-empty folder whole
    :param inputs: files the run reads (scenario, input CSV): must stay outside ``out``
    :param option: the option's name, for messages
    :param need_bytes: the least free space the outputs need [bytes] (0: no check)
    :raises OutputError: naming the option, the path and the rule
    """
    if not isinstance(out, str) or not out.strip():
        raise OutputError(option, str(out), 'must name a folder (it is empty)')
    try:
        return _check_out(out, force, inputs, option, need_bytes)
    except OSError as e:   # an unreadable folder on the way, a path too long, ...
        raise OutputError(option, out, f'cannot be used: {e.strerror}') from None


def _check_out(out: str, force: bool, inputs: Iterable[str], option: str,
               need_bytes: int) -> str:
    # In this order, so that the first problem found is the one named.
    path = os.path.abspath(out)
    _check_path_length(path, out, option)
    real = _check_target(path, out, force, option)
    _check_not_holding(real, out, inputs, option)
    _check_parent(real, out, need_bytes, option)
    return real


def _check_path_length(path: str, out: str, option: str) -> None:
    if len(os.fsencode(path)) >= _PATH_MAX:
        raise OutputError(option, out, f'is too long a path ({len(os.fsencode(path))} bytes; '
                          f'at most {_PATH_MAX - 1})')
    for part in path.split(os.sep):
        if len(os.fsencode(part)) > _NAME_MAX:
            raise OutputError(option, out, f'has a name of {len(os.fsencode(part))} bytes '
                              f'(at most {_NAME_MAX}): {part[:20]}...')


def _check_target(path: str, out: str, force: bool, option: str) -> str:
    # The folder itself: no dangling link, a folder if it exists, empty unless force.
    if os.path.islink(path):
        target = os.path.realpath(path)
        if not os.path.exists(target):
            raise OutputError(option, out, f'is a dangling symbolic link (to {target}); '
                              'remove it or give another folder')
    real = os.path.realpath(path)
    if os.path.exists(real):
        if not os.path.isdir(real):
            raise OutputError(option, out, 'exists and is not a folder')
        if os.listdir(real) and not force:
            raise OutputError(option, out, 'is a folder that is not empty; give --force to '
                              'replace it whole, or another folder')
    return real


def _check_not_holding(real: str, out: str, inputs: Iterable[str], option: str) -> None:
    # Replacing the folder must not delete the current folder, the home or an input.
    here = os.path.realpath(os.getcwd())
    if _inside(here, real) or real == os.path.realpath(os.path.expanduser('~')):
        raise OutputError(option, out, 'contains the current folder (or is your home); '
                          'give a folder of its own')
    for name in inputs:
        src = os.path.realpath(name)
        if _inside(src, real):
            raise OutputError(option, out, f'contains an input of the run ({name}); its '
                              'outputs would replace it: give a folder of its own')


def _check_parent(real: str, out: str, need_bytes: int, option: str) -> None:
    # The nearest existing ancestor: a writable folder with room for the outputs.
    parent = os.path.dirname(real)
    probe = parent
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    if not os.path.isdir(probe):
        raise OutputError(option, out, f'lies under {probe}, which is a file')
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(option, out, f'cannot be created: {probe} is not writable')
    if need_bytes > 0:
        free = shutil.disk_usage(probe).free
        if need_bytes > free:
            raise OutputError(option, out, f'the outputs need at least {need_bytes / 1e9:.3g} '
                              f'GB, only {free / 1e9:.3g} GB are free there')


class StagedFolder:
    """
    Write into a temporary folder next to ``out``; :meth:`commit` swaps it in whole.

    Use as a context manager: leaving the block by any exception (or a
    :class:`Terminated` signal) removes the temporary folder and leaves ``out``
    as it was; leaving it normally commits.  An existing ``out`` is replaced
    whole (check it with :func:`check_out` first).

    :param out: the output folder (its real path, from :func:`check_out`)
    :param option: the option that named it, for messages
    :raises OutputError: if the temporary folder cannot be created, or writing into it
        fails (e.g. the disk is full): the temporary folder is removed
    """

    def __init__(self, out: str, option: str = '--out'):
        self.out = out
        self.option = option
        self.path: Optional[str] = None

    def __enter__(self) -> str:
        """Create the temporary folder; return its path."""
        parent = os.path.dirname(self.out)
        try:
            os.makedirs(parent, exist_ok=True)
            self.path = tempfile.mkdtemp(prefix=_stage_prefix(self.out, 'tmp'), dir=parent)
        except RecursionError:  # os.makedirs of thousands of levels
            raise OutputError(self.option, self.out, 'cannot be created: too many levels of '
                              'folders') from None
        except OSError as e:
            raise OutputError(self.option, self.out,
                              f'cannot be created: {e.strerror} ({e.filename})') from None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.path, 0o777 & ~umask)
        return self.path

    def __exit__(self, kind, value, traceback) -> None:
        """Commit on success, remove the temporary folder otherwise."""
        if kind is None:
            try:
                raise_if_terminated()   # a signal a finalizer swallowed: do not commit
            except Terminated:
                self.discard()
                raise
            self.commit()
            return
        self.discard()
        if isinstance(value, OSError) and not isinstance(value, BrokenPipeError):
            raise OutputError(self.option, self.out, f'writing failed: {value.strerror} '
                              f'({value.filename})') from None

    def discard(self) -> None:
        """Remove the temporary folder and everything in it."""
        if self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            self.path = None

    def commit(self) -> None:
        """Replace ``out`` by the temporary folder (signals held off meanwhile)."""
        with signals_held():
            self._swap()

    def _swap(self) -> None:
        try:
            aside = None
            if os.path.lexists(self.out):
                aside = tempfile.mkdtemp(prefix=_stage_prefix(self.out, 'old'),
                                         dir=os.path.dirname(self.out))
                os.rmdir(aside)
                os.rename(self.out, aside)
            try:
                os.rename(self.path, self.out)
            except OSError:
                if aside is not None:
                    os.rename(aside, self.out)
                raise
            self.path = None
            record_written(self.out)
            if aside is not None:
                shutil.rmtree(aside, ignore_errors=True)
        except OSError as e:
            self.discard()
            raise OutputError(self.option, self.out, f'cannot be replaced: {e.strerror}') from None
