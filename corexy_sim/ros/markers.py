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
RViz markers of the machine (frame, gantry, collar, both belts), without rclpy.

:func:`fill_markers` returns a visualization_msgs/MarkerArray made by a
:class:`~corexy_sim.ros.messages.Backend`; :func:`markers_codec` its CDR encoder
(the node publishes the bytes: one struct call instead of building some twenty
messages 30 times a second); :func:`belt_paths` is the schematic belt geometry
both draw.
"""

import math
from typing import Any, NamedTuple, Tuple

from corexy_sim.ros.codecs import CdrBody, check_text, Codec
from corexy_sim.ros.messages import Backend, set_stamp, stamp_ns
from corexy_sim.ros.topics import MARKERS_TYPE


#: Marker type and action constants of visualization_msgs/Marker.
_CUBE, _LINE_STRIP, _SPHERE = 1, 4, 2
_ADD = 0


class MachineGeometry(NamedTuple):
    """
    Drawing extents of the machine for RViz [m].

    With infinite travel limits the frame is drawn around the collar's start
    with ``default_half_size``.
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    @classmethod
    def from_limits(cls, x_min: float, x_max: float, y_min: float, y_max: float,
                    default_half_size: float = 0.25) -> 'MachineGeometry':
        """Use the travel limits where finite, a square of default_half_size otherwise."""
        def pick(value, fallback):
            return value if math.isfinite(value) else fallback
        return cls(pick(x_min, -default_half_size), pick(x_max, default_half_size),
                   pick(y_min, -default_half_size), pick(y_max, default_half_size))


def belt_paths(geometry: MachineGeometry, x: float, y: float
               ) -> Tuple[Tuple[Tuple[float, float], ...], Tuple[Tuple[float, float], ...]]:
    """
    Return a schematic polyline of each belt [m] for a collar at (x, y).

    Motors sit at the back corners (y_max), idlers at the front corners and on
    the gantry ends; each belt runs motor -> front idler -> gantry end -> collar
    -> other gantry end -> back idler, the CoreXY crossing pattern.
    """
    g = geometry
    margin = 0.02
    left, right = g.x_min - margin, g.x_max + margin
    front, back = g.y_min - margin, g.y_max + margin
    belt_1 = ((left, back), (left, front), (left, y), (x, y), (right, y), (right, back))
    belt_2 = ((right, back), (right, front), (right, y), (x, y), (left, y), (left, back))
    return belt_1, belt_2


class _Spec(NamedTuple):
    # One marker as drawn: a line strip (points) or a cube (center, size, text).
    marker_id: int
    kind: int
    color: Tuple[float, float, float]
    points: Tuple[Tuple[Any, Any], ...] = ()
    center: Tuple[Any, Any] = (0.0, 0.0)
    size: Tuple[float, float, float] = (0.004, 0.0, 0.0)
    text: str = ''


def _specs(geometry: MachineGeometry, x: Any, y: Any) -> Tuple[_Spec, ...]:
    # The five markers for a collar at (x, y): the one description that both
    # fill_markers and markers_codec (with x, y the names 'x', 'y') draw.
    g = geometry
    margin = 0.02
    frame = ((g.x_min - margin, g.y_min - margin), (g.x_max + margin, g.y_min - margin),
             (g.x_max + margin, g.y_max + margin), (g.x_min - margin, g.y_max + margin),
             (g.x_min - margin, g.y_min - margin))
    belt_1, belt_2 = belt_paths(geometry, x, y)
    width = g.x_max - g.x_min + 2 * margin
    return (_Spec(0, _LINE_STRIP, (0.6, 0.6, 0.6), points=frame),
            _Spec(1, _CUBE, (0.3, 0.3, 0.3), center=((g.x_min + g.x_max) / 2, y),
                  size=(width, 0.02, 0.01), text='gantry'),
            _Spec(2, _CUBE, (0.1, 0.6, 0.1), center=(x, y), size=(0.03, 0.03, 0.02),
                  text='collar'),
            _Spec(3, _LINE_STRIP, (0.9, 0.1, 0.1), points=belt_1),
            _Spec(4, _LINE_STRIP, (0.1, 0.1, 0.9), points=belt_2))


def fill_markers(backend: Backend, state: Any, geometry: MachineGeometry,
                 frame_id: str = 'corexy_base', namespace: str = 'corexy') -> Any:
    """Return a new visualization_msgs/MarkerArray: frame, gantry, collar and both belts."""
    array = backend.new(MARKERS_TYPE)
    ns = stamp_ns(state.t)
    array.markers = [_fill(backend, spec, ns, frame_id, namespace)
                     for spec in _specs(geometry, state.x, state.y)]
    return array


def markers_codec(geometry: MachineGeometry, frame_id: str = 'corexy_base',
                  namespace: str = 'corexy') -> Codec:
    """
    Return the CDR encoder of :func:`fill_markers`' MarkerArray for this geometry.

    The layout is fixed once the geometry, frame and namespace are: the changing
    values are the stamp of every marker and the collar's ``x``, ``y`` [m]
    wherever they are drawn.  ``encode_state(state)`` gives the bytes rclpy's
    (and rosbags') serialization of ``fill_markers(backend, state, geometry,
    frame_id, namespace)`` gives.

    :param geometry: the drawing extents [m]
    :param frame_id: the markers' frame
    :param namespace: the markers' ``ns``
    :raises ParameterError: a frame or namespace with a NUL or not UTF-8
    """
    frame_id = check_text('frame_id', frame_id)
    namespace = check_text('namespace', namespace)
    specs = _specs(geometry, 'x', 'y')
    body = CdrBody()
    body.uint32(len(specs))
    for spec in specs:
        body.header(frame_id)
        body.string(namespace)
        body.int32(spec.marker_id)
        body.int32(spec.kind)
        body.int32(_ADD)
        # pose: position, then the identity orientation; scale; color (float32 RGBA);
        # lifetime 0; frame_locked.
        body.float64s((_entry(spec.center[0]), _entry(spec.center[1]), 0.0,
                       0.0, 0.0, 0.0, 1.0))
        body.float64s([float(s) for s in spec.size])
        body.float32s(tuple(spec.color) + (1.0,))
        body.time(0, 0)
        body.boolean(True)
        body.uint32(len(spec.points))
        for px, py in spec.points:
            body.float64s((_entry(px), _entry(py), 0.0))
        body.uint32(0)      # colors
        body.string('')     # texture_resource
        body.time(0, 0)     # texture: sensor_msgs/CompressedImage, header stamp,
        body.string('')     # frame_id,
        body.string('')     # format,
        body.uint32(0)      # data
        body.uint32(0)      # uv_coordinates
        body.string(spec.text)
        body.string('')     # mesh_resource
        body.string('')     # mesh_file: filename,
        body.uint32(0)      # data
        body.boolean(False)  # mesh_use_embedded_materials
    return Codec(MARKERS_TYPE, body)


def _entry(value: Any) -> Any:
    # A slot name ('x', 'y') stays; a number is a float64 constant.
    return value if isinstance(value, str) else float(value)


def _fill(backend: Backend, spec: _Spec, ns: int, frame_id: str, namespace: str) -> Any:
    m = backend.new('visualization_msgs/msg/Marker')
    set_stamp(m.header.stamp, ns)
    m.header.frame_id = frame_id
    m.ns = namespace
    m.id = spec.marker_id
    m.type = spec.kind
    m.action = _ADD
    m.pose.orientation.w = 1.0
    m.color.r, m.color.g, m.color.b = (float(c) for c in spec.color)
    m.color.a = 1.0
    m.frame_locked = True
    m.scale.x, m.scale.y, m.scale.z = (float(s) for s in spec.size)
    if spec.kind == _LINE_STRIP:
        pts = []
        for px, py in spec.points:
            p = backend.new('geometry_msgs/msg/Point')
            p.x, p.y = float(px), float(py)
            pts.append(p)
        m.points = pts
    else:
        m.pose.position.x, m.pose.position.y = float(spec.center[0]), float(spec.center[1])
        m.text = spec.text
    return m
