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
The markers' CDR encoder against rosbags' Jazzy typestore, field by field and byte for byte.

Independent references: rosbags' serializer of the message :func:`fill_markers`
builds (the same bytes), and rosbags' deserializer (every field of every marker
against the drawing the markers promise: frame, gantry at the collar's y, collar
at (x, y), both belts through the collar).
"""

import math
import struct
import types

from corexy_sim.errors import InputError, ParameterError
from corexy_sim.ros.markers import belt_paths, fill_markers, MachineGeometry, markers_codec
from corexy_sim.ros.messages import rosbags_backend, stamp_ns
import numpy as np
import pytest

typesys = pytest.importorskip('rosbags.typesys', reason='rosbags (pip install .[test])')
STORE = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
from test_codecs import FRAMES, hostile_states  # noqa: E402, I100

#: Finite limits, the infinite default (drawn around the origin), an asymmetric box.
GEOMETRIES = [MachineGeometry.from_limits(-0.15, 0.15, -0.1, 0.1),
              MachineGeometry.from_limits(-math.inf, math.inf, -math.inf, math.inf),
              MachineGeometry.from_limits(-0.02, 0.31, 0.005, 0.4)]


def f32(value: float) -> float:
    """Return the float32 a ColorRGBA field holds."""
    return struct.unpack('<f', struct.pack('<f', value))[0]


def bits(value: float) -> bytes:
    """Return the float64 bit pattern (nan payloads and -0.0 kept)."""
    return struct.pack('<d', float(value))


@pytest.mark.parametrize('geometry', GEOMETRIES)
@pytest.mark.parametrize('frame_id', FRAMES)
def test_markers_bytes_are_rosbags_serialization_of_fill_markers(geometry, frame_id):
    codec = markers_codec(geometry, frame_id)
    backend = rosbags_backend(STORE)
    for state in hostile_states(12, seed=5):
        data = codec.encode_state(state)
        assert len(data) == codec.size
        want = STORE.serialize_cdr(fill_markers(backend, state, geometry, frame_id),
                                   codec.msg_type)
        assert data == bytes(want)


def test_markers_decode_to_the_drawing_field_by_field():
    geometry = GEOMETRIES[2]
    codec = markers_codec(geometry, 'm2/base_link', 'machine_2')
    g, margin = geometry, 0.02
    frame = [(g.x_min - margin, g.y_min - margin), (g.x_max + margin, g.y_min - margin),
             (g.x_max + margin, g.y_max + margin), (g.x_min - margin, g.y_max + margin),
             (g.x_min - margin, g.y_min - margin)]
    for state in hostile_states(20, seed=9):
        msg = STORE.deserialize_cdr(codec.encode_state(state), codec.msg_type)
        sec, nsec = divmod(stamp_ns(state.t), 10 ** 9)
        assert [m.id for m in msg.markers] == [0, 1, 2, 3, 4]
        assert [m.type for m in msg.markers] == [4, 1, 1, 4, 4]  # LINE_STRIP, CUBE
        belt_1, belt_2 = belt_paths(geometry, state.x, state.y)
        points = [frame, [], [], belt_1, belt_2]
        for m, pts in zip(msg.markers, points):
            assert (m.header.stamp.sec, m.header.stamp.nanosec) == (sec, nsec)
            assert m.header.frame_id == 'm2/base_link' and m.ns == 'machine_2'
            assert m.action == 0 and m.frame_locked and m.color.a == 1.0
            assert (m.lifetime.sec, m.lifetime.nanosec) == (0, 0)
            o = m.pose.orientation
            assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 1.0)
            assert [(bits(p.x), bits(p.y), p.z) for p in m.points] == [
                (bits(x), bits(y), 0.0) for x, y in pts]
            assert len(m.colors) == 0 and len(m.uv_coordinates) == 0
            assert m.texture_resource == '' and m.mesh_resource == ''
            assert len(m.texture.data) == 0 and len(m.mesh_file.data) == 0
            assert not m.mesh_use_embedded_materials
        gantry, collar = msg.markers[1], msg.markers[2]
        assert bits(gantry.pose.position.x) == bits((g.x_min + g.x_max) / 2)
        assert bits(gantry.pose.position.y) == bits(state.y)
        assert (bits(collar.pose.position.x), bits(collar.pose.position.y)) == (
            bits(state.x), bits(state.y))
        assert (gantry.text, collar.text) == ('gantry', 'collar')
        assert gantry.scale.x == pytest.approx(g.x_max - g.x_min + 2 * margin, rel=1e-15)
        assert (collar.scale.x, collar.scale.y, collar.scale.z) == (0.03, 0.03, 0.02)
        assert msg.markers[0].scale.x == 0.004
        assert (msg.markers[3].color.r, msg.markers[4].color.b) == (f32(0.9), f32(0.9))


def test_marker_chunk_rows_are_the_one_message_bytes():
    codec = markers_codec(GEOMETRIES[0])
    states = hostile_states(30, seed=2)
    cols = {name: np.array([getattr(s, name) for s in states]) for name in ('t', 'x', 'y')}
    rows = codec.encode_states(cols)
    assert rows.shape == (30, codec.size)
    for row, state in zip(rows, states):
        assert row.tobytes() == codec.encode_state(state)


def test_bad_frame_or_namespace_is_refused():
    for bad in ('a\x00b', '\ud800', 3):
        with pytest.raises(ParameterError):
            markers_codec(GEOMETRIES[0], bad)
        with pytest.raises(ParameterError):
            markers_codec(GEOMETRIES[0], 'base', bad)
    state = types.SimpleNamespace(t=2.0 ** 31, x=0.0, y=0.0)
    with pytest.raises(InputError, match='int32 seconds'):
        markers_codec(GEOMETRIES[0]).encode_state(state)
