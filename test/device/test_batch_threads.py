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


"""BatchDevices.run from several threads at once (the sweep's worker threads)."""

import os
import threading

from corexy_sim.batch import BatchDevices, concurrent_runs_safe, set_run_threads
from corexy_sim.errors import InputError
from corexy_sim.solvers import load_compiled
import numpy as np
import pytest


def _columns(n, seed=3):
    rng = np.random.default_rng(seed)
    return {'belt_tension_1': rng.uniform(0.5, 3.0, n), 'belt_tension_2': rng.uniform(0.5, 3.0, n),
            'mu_rail_x_kinetic': rng.uniform(0.1, 0.35, n)}


def _volts(steps, n):
    t = 1e-3 * np.arange(steps)
    v = np.stack([2.5 * np.sin(2 * np.pi * t), 2.5 * np.cos(2 * np.pi * t)], axis=1)
    return np.broadcast_to(v[:, None, :], (steps, n, 2))


@pytest.mark.parametrize('bad', [0, -1, 1.5, True, '2'])
def test_set_run_threads_refuses_what_is_not_a_count(bad):
    with pytest.raises(InputError, match='threads'):
        set_run_threads(bad)


def test_threads_stepping_parts_at_once_give_the_bits_of_one_batch():
    # Two threads, each with its own thread count (1), step the two halves of a set
    # of devices at the same time: the same bits as one batch of all on the
    # calling thread's threads, and the calling thread's count is untouched.
    if not concurrent_runs_safe():
        pytest.skip("numba's threading layer is workqueue here (not thread-safe): the "
                    'sweep then steps from one thread')
    n, steps = 96, 400
    cols = _columns(n)
    whole = BatchDevices.from_columns(cols)
    whole.run(_volts(steps, n), record=())
    before = set_run_threads(os.cpu_count() or 1)
    got, counts, errors = {}, {}, []

    def half(k):
        try:
            counts[k] = set_run_threads(1)
            part = BatchDevices.from_columns({a: c[k * n // 2:(k + 1) * n // 2]
                                              for a, c in cols.items()})
            rec = part.run(_volts(steps, n // 2), record=('x',))
            got[k] = (part.x.copy(), part.y.copy(), rec['x'][-1].copy())
        except Exception as e:  # noqa: B902 (reported by the main thread)
            errors.append(e)

    threads = [threading.Thread(target=half, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors, errors
    assert counts == {0: 1, 1: 1} or load_compiled() is None
    x = np.concatenate([got[0][0], got[1][0]])
    y = np.concatenate([got[0][1], got[1][1]])
    assert np.array_equal(x.view(np.int64), whole.x.view(np.int64))
    assert np.array_equal(y.view(np.int64), whole.y.view(np.int64))
    assert np.array_equal(np.concatenate([got[0][2], got[1][2]]), x)
    assert set_run_threads(os.cpu_count() or 1) == before
