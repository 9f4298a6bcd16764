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
Real-time scheduling and the GIL hand-off of the node's process, without rclpy.

The node's opt-in parameters ``thread_priority`` and ``switch_interval`` are
applied here, the way controller_manager applies its ``thread_priority``:
SCHED_FIFO at the given priority when the process may (root, ``CAP_SYS_NICE``
or an ``rtprio`` limit in /etc/security/limits.conf), else a warning for the log
and normal scheduling.  :func:`apply_thread_priority` sets every thread the
process has at the call (the executor's, the middleware's receive threads
rclpy started with the node), and threads started afterwards inherit the
policy from the thread that starts them (glibc's default ``PTHREAD_INHERIT_SCHED``),
so the node calls it just before it starts its stepping thread.  The kernel's
real-time throttling (``/proc/sys/kernel/sched_rt_runtime_us``, 95 % of each
second by default) keeps the rest of the machine alive should a real-time
thread spin.

:func:`apply_switch_interval` sets Python's GIL switch interval
(``sys.setswitchinterval``): a thread waiting for the GIL asks the holder to
drop it after that long, 5 ms by default, longer than one 4 ms tick.
"""

import os
import resource
import sys
from typing import Dict, Iterable, List, NamedTuple, Optional

from corexy_sim.errors import SettingError

#: SCHED_FIFO priorities Linux accepts (1 lowest, 99 highest); 0 = normal scheduling.
PRIORITY_RANGE = (0, 99)


class Scheduling(NamedTuple):
    """
    What :func:`apply_thread_priority` did.

    :param policy: ``SCHED_FIFO`` when set, else ``SCHED_OTHER`` (normal scheduling)
    :param priority: the SCHED_FIFO priority set, 0 for normal scheduling
    :param threads: how many threads of the process were set
    :param warning: why a requested priority was not set ('' when it was or none was asked)
    """

    policy: str
    priority: int
    threads: int
    warning: str


def process_threads() -> List[int]:
    """Return the thread ids of this process (Linux: /proc/self/task)."""
    return sorted(int(tid) for tid in os.listdir('/proc/self/task'))


def fifo_permitted(priority: int) -> bool:
    """Return whether this process may put threads under SCHED_FIFO at ``priority`` (1-99)."""
    # root, or an rtprio limit high enough (what ros2_control's install notes set up).
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= priority


def thread_policies(pid: int) -> Dict[str, int]:
    """
    Return how many threads of a process run under each policy, as the kernel says.

    :param pid: a process id (Linux: /proc/PID/task/*/stat)
    :returns: e.g. ``{'FIFO 50': 12, 'OTHER': 1}`` (the priority given for FIFO and RR)
    """
    names = {0: 'OTHER', 1: 'FIFO', 2: 'RR', 3: 'BATCH', 5: 'IDLE', 6: 'DEADLINE'}
    counts: Dict[str, int] = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except FileNotFoundError:  # the thread ended meanwhile
            continue
        policy, priority = int(fields[38]), int(fields[37])
        key = names.get(policy, str(policy)) + (f' {priority}' if policy in (1, 2) else '')
        counts[key] = counts.get(key, 0) + 1
    return counts


def apply_thread_priority(priority: int, threads: Optional[Iterable[int]] = None
                          ) -> Scheduling:
    """
    Put the threads of this process under SCHED_FIFO at ``priority``, if permitted.

    All or none: if one thread cannot be set, those already set go back to normal
    scheduling and the result carries the warning to log.  A thread that ended
    meanwhile is skipped.

    :param priority: 1-99, or 0 to leave the scheduling alone
    :param threads: thread ids, default every thread of this process
    :raises SettingError: for a priority outside 0-99 (the node's parameter range)
    """
    low, high = PRIORITY_RANGE
    if isinstance(priority, bool) or not isinstance(priority, int) \
            or not low <= priority <= high:
        raise SettingError('thread_priority', priority,
                           f'must be an integer in [{low}, {high}] (0: normal scheduling)')
    if priority == 0:
        return Scheduling('SCHED_OTHER', 0, 0, '')
    if not hasattr(os, 'sched_setscheduler'):
        return Scheduling('SCHED_OTHER', 0, 0, f'thread_priority {priority}: this platform '
                          'has no sched_setscheduler; running with normal scheduling')
    done: List[int] = []
    for tid in (process_threads() if threads is None else list(threads)):
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        except ProcessLookupError:
            continue
        except OSError as error:
            for set_tid in done:
                try:
                    os.sched_setscheduler(set_tid, os.SCHED_OTHER, os.sched_param(0))
                except OSError:
                    pass
            return Scheduling('SCHED_OTHER', 0, 0, (
                f'thread_priority {priority}: SCHED_FIFO not permitted ({error.strerror}); '
                'running with normal scheduling (allow it with an rtprio limit in '
                '/etc/security/limits.conf, as for ros2_control, or CAP_SYS_NICE)'))
        done.append(tid)
    return Scheduling('SCHED_FIFO', priority, len(done), '')


def apply_switch_interval(seconds: float) -> float:
    """
    Set Python's GIL switch interval; return the one in force.

    :param seconds: the interval [s], or 0 to keep Python's (5 ms unless changed)
    :raises SettingError: for a negative or non-finite interval
    """
    if not 0.0 <= seconds < float('inf'):
        raise SettingError('switch_interval', seconds,
                           "must be finite and >= 0 [s] (0: keep Python's)")
    if seconds > 0.0:
        sys.setswitchinterval(seconds)
    return sys.getswitchinterval()
