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
A chunk-written run folder against a step-by-step reference, every message and every cell.

The reference is a second device stepped with ``step()`` one call at a time,
its :meth:`~corexy_sim.device.CoreXYDevice.snapshot` after every step.  Every
message of the bag is read back with rosbags' Reader, compared byte for byte
with rosbags' serializer of the message :class:`~corexy_sim.ros.messages.MessageSet`
fills from the reference state, and decoded field by field (rosbags'
deserializer) against that state; every CSV cell is ``'%.12g'`` of the
reference value (booleans 1 / 0).
"""

import csv
import math
import struct

from corexy_sim.offline import bag, run_to_folder as folder, runner, scenario
from corexy_sim.ros.markers import fill_markers, MachineGeometry
from corexy_sim.ros.messages import MessageSet, rosbags_backend, stamp_ns
from corexy_sim.ros.topics import PER_STEP
import numpy as np
import pytest

rosbag2 = pytest.importorskip('rosbags.rosbag2', reason='rosbags (pip install .[test])')
from test_codecs import expected_fields, STORE  # noqa: E402, I100

#: Steps of the run: more than one MCAP chunk (about 1150 steps of records each),
#: two /diagnostics (every 1000 steps) and markers every 33 steps.
STEPS = 1300


def volts(t: float):
    """Return a hostile input: held in the dead zone, saturated, reversed, at rest."""
    k = int(round(t * 1000.0))
    if k < 200:
        return (1.0, 0.5)      # inside the holding set: stuck
    if k < 500:
        return (40.0, -3.0)    # beyond the 24 V supply: saturated
    if k < 900:
        return (-6.0 * math.cos(k / 40.0), 6.0 * math.sin(k / 40.0))
    return (0.0, 0.0)


class _Untemplated(bag.ProbedEncoder):
    # The markers serialized one at a time (the fallback when no template fits).
    def __init__(self, make):
        super().__init__(make)
        self.ok = False


@pytest.mark.parametrize('chunk, templated, compiled', [(7, True, True), (4096, True, False),
                                                        (500, False, True)])
def test_bag_and_csv_of_a_chunked_run_equal_the_step_loop(tmp_path, monkeypatch, chunk,
                                                          templated, compiled):
    if not templated:
        monkeypatch.setattr(bag, 'ProbedEncoder', _Untemplated)
    # compiled: device.run and the compiled CSV formatter, as for a long run.
    least = 0 if compiled else 10 ** 9
    monkeypatch.setattr(runner, 'COMPILED_MIN_STEPS', least)
    monkeypatch.setattr(folder, 'COMPILED_MIN_STEPS', least)
    scen = scenario.from_dict({'duration': STEPS * 1e-3, 'solver': 'zoh',
                               'input': {'constant': {'v1': 1.0, 'v2': 0.0}}})
    scen.signal = volts
    out = tmp_path / 'out'
    result = folder.run_to_folder(scen, str(out), bag=True, chunk=chunk)
    assert result.steps == STEPS
    ref = scen.device()
    states = []
    for k in range(STEPS):
        ref.step(*map(float, volts(k * 1e-3)))
        states.append(ref.snapshot())
    assert any(s.saturated for s in states) and any(s.stuck_x for s in states)

    # The CSV, cell by cell.
    with open(out / 'trajectory.csv', newline='', encoding='utf-8') as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(runner.COLUMNS)
    assert len(rows) == STEPS + 1
    names = {'vx': 'dx', 'vy': 'dy'}
    for row, state in zip(rows[1:], states):
        for name, cell in zip(runner.COLUMNS, row):
            value = getattr(state, names.get(name, name))
            want = ('1' if value else '0') if name in runner.BOOL_COLUMNS else '%.12g' % value
            assert cell == want, (name, state.t)

    # The bag, message by message.
    messages = MessageSet(rosbags_backend(STORE))
    objects = dict(messages.per_step())
    objects['/clock'] = messages.clock
    by_stamp = {stamp_ns(s.t): s for s in states}
    geometry = MachineGeometry.from_limits(scen.params.x_min, scen.params.x_max,
                                           scen.params.y_min, scen.params.y_max)
    seen = {}
    order = []
    with rosbag2.Reader(out / 'bag') as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        for conn, ts, raw in reader.messages():
            topic = conn.topic.lstrip('/') if conn.topic != '/clock' else '/clock'
            state = by_stamp[ts]
            seen[topic] = seen.get(topic, 0) + 1
            order.append((ts, topic))
            if topic in objects:
                messages.update(state)
                assert bytes(raw) == bytes(STORE.serialize_cdr(objects[topic], conn.msgtype))
                msg = STORE.deserialize_cdr(bytes(raw), conn.msgtype)
                for got, want in expected_fields(topic, msg, state, 'corexy_base'):
                    assert got == want, (topic, ts)
            elif topic == 'markers':
                want = fill_markers(rosbags_backend(STORE), state, geometry,
                                    frame_id='corexy_base')
                assert bytes(raw) == bytes(STORE.serialize_cdr(want, conn.msgtype))
            else:
                msg = STORE.deserialize_cdr(bytes(raw), conn.msgtype)
                status = {v.key: v.value for v in msg.status[0].values}
                assert float(status['x']) == pytest.approx(state.x, rel=1e-9, abs=1e-15)
    per_step = [t.name for t in PER_STEP] + ['/clock']
    for topic in per_step:
        assert seen[topic] == STEPS
    assert seen['markers'] == len(range(0, STEPS, 33))
    assert seen['diagnostics'] == 2
    assert counts == {('/' + t if t != '/clock' else t): n for t, n in seen.items()}
    # The node's order within a step: the per-step topics, /clock, then the slow ones.
    first = [topic for ts, topic in order if ts == order[0][0]]
    assert first == per_step + ['markers', 'diagnostics']
    assert [ts for ts, _ in order] == sorted(ts for ts, _ in order)
    assert np.all(np.diff([ts for ts, t in order if t == '/clock']) > 0)


def test_a_layout_that_moves_is_not_templated():
    # The length of a string depends on x: no fixed template, so not ok.
    def make(t, x, y):
        text = repr(x).encode()
        return len(text).to_bytes(4, 'little') + text + struct.pack('<d', y)
    assert not bag.ProbedEncoder(make).ok

    def fixed(t, x, y):
        return struct.pack('<4xiIdd', *divmod(stamp_ns(t), 10 ** 9), x, y * 1.0)
    enc = bag.ProbedEncoder(fixed)
    assert enc.ok
    stamps = np.array([stamp_ns(0.25), stamp_ns(7.0)])
    rows = enc.encode(stamps, np.array([-0.0, math.nan]), np.array([1e-300, 3.0]))
    assert rows[0].tobytes() == fixed(0.25, -0.0, 1e-300)
    assert rows[1].tobytes() == fixed(7.0, math.nan, 3.0)
