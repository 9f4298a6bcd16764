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
corexy_sim.ros.scheduling: SCHED_FIFO for every thread, or a warning and no change.

Each case runs in a child process (a real-time policy must not leak into the
test runner), which reports what the kernel says of its threads
(``os.sched_getscheduler`` of each /proc/self/task id, and /proc's ``policy``
field as a second, independent reading).
"""

import json
import os
import subprocess
import sys

from corexy_sim.errors import CoreXYError
from corexy_sim.ros.scheduling import apply_switch_interval, apply_thread_priority, fifo_permitted
import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith('linux'), reason='Linux scheduling')

CHILD = r"""
import json, os, sys, threading
from corexy_sim.ros.scheduling import apply_thread_priority, process_threads
if sys.argv[2] == 'unprivileged':
    # No real-time limit and no root: what a normal user without limits.conf has.
    import resource
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    if os.geteuid() == 0:
        os.setgid(65534)
        os.setuid(65534)
stop = threading.Event()
before = threading.Thread(target=stop.wait)
before.start()
existing = len(process_threads())
result = apply_thread_priority(int(sys.argv[1]))
after = threading.Thread(target=stop.wait)  # started afterwards: inherits the policy
after.start()
def proc_policy(tid):
    with open(f'/proc/self/task/{tid}/stat') as f:
        return int(f.read().rsplit(')', 1)[1].split()[38])
print(json.dumps({'result': list(result), 'existing': existing,
                  'threads': {tid: [os.sched_getscheduler(tid), proc_policy(tid),
                                    os.sched_getparam(tid).sched_priority]
                              for tid in process_threads()},
                  'fifo': os.SCHED_FIFO, 'other': os.SCHED_OTHER}))
stop.set()
"""


def _child(priority: int, mode: str = 'as-is') -> dict:
    out = subprocess.run([sys.executable, '-c', CHILD, str(priority), mode], check=True,
                         capture_output=True, text=True, timeout=60,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return json.loads(out.stdout)


@pytest.mark.skipif(not fifo_permitted(10), reason='needs root or an rtprio limit >= 10')
def test_every_thread_and_every_later_thread_runs_sched_fifo_at_the_priority():
    report = _child(10)
    policy, priority, count, warning = report['result']
    assert (policy, priority, warning) == ('SCHED_FIFO', 10, '')
    # Every thread there was at the call (main, the one started before, any a
    # library started at import), and the one started after; both readings agree.
    assert count == report['existing'] >= 2
    threads = report['threads']
    assert len(threads) == count + 1
    for kernel_policy, proc_policy, rt_priority in threads.values():
        assert kernel_policy == proc_policy == report['fifo']
        assert rt_priority == 10


def test_without_permission_nothing_changes_and_the_warning_says_why():
    report = _child(10, 'unprivileged')
    policy, priority, count, warning = report['result']
    assert (policy, priority, count) == ('SCHED_OTHER', 0, 0)
    assert 'not permitted' in warning and 'normal scheduling' in warning
    for kernel_policy, proc_policy, rt_priority in report['threads'].values():
        assert kernel_policy == proc_policy == report['other']
        assert rt_priority == 0


def test_priority_zero_leaves_the_scheduling_alone():
    report = _child(0)
    assert report['result'] == ['SCHED_OTHER', 0, 0, '']
    assert all(p[0] == report['other'] for p in report['threads'].values())


@pytest.mark.parametrize('bad', [-1, 100, 2.5, True])
def test_a_bad_priority_is_a_clear_error(bad):
    with pytest.raises(CoreXYError, match='thread_priority'):
        apply_thread_priority(bad)


def test_switch_interval_is_set_and_zero_keeps_it():
    old = sys.getswitchinterval()
    try:
        assert apply_switch_interval(0.0) == old
        assert apply_switch_interval(0.0005) == pytest.approx(0.0005)
        assert sys.getswitchinterval() == pytest.approx(0.0005)
    finally:
        sys.setswitchinterval(old)


@pytest.mark.parametrize('bad', [-0.001, float('inf'), float('nan')])
def test_a_bad_switch_interval_is_a_clear_error(bad):
    with pytest.raises(CoreXYError, match='switch_interval'):
        apply_switch_interval(bad)
