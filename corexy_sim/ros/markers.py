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
:class:`~corexy_sim.ros.messages.Backend`; :func:`belt_paths` is the schematic
belt geometry it draws.
"""

import math
from typing import Any, Iterable, NamedTuple, Tuple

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


def fill_markers(backend: Backend, state: Any, geometry: MachineGeometry,
                 frame_id: str = 'corexy_base', namespace: str = 'corexy') -> Any:
    """Return a new visualization_msgs/MarkerArray: frame, gantry, collar and both belts."""
    array = backend.new(MARKERS_TYPE)
    ns = stamp_ns(state.t)
    g = geometry
    margin = 0.02
    frame = ((g.x_min - margin, g.y_min - margin), (g.x_max + margin, g.y_min - margin),
             (g.x_max + margin, g.y_max + margin), (g.x_min - margin, g.y_max + margin),
             (g.x_min - margin, g.y_min - margin))
    belt_1, belt_2 = belt_paths(geometry, state.x, state.y)
    width = g.x_max - g.x_min + 2 * margin
    markers = [
        _line(backend, 0, frame, (0.6, 0.6, 0.6), ns, frame_id, namespace),
        _box(backend, 1, ((g.x_min + g.x_max) / 2, state.y), (width, 0.02, 0.01),
             (0.3, 0.3, 0.3), ns, frame_id, namespace, 'gantry'),
        _box(backend, 2, (state.x, state.y), (0.03, 0.03, 0.02), (0.1, 0.6, 0.1), ns, frame_id,
             namespace, 'collar'),
        _line(backend, 3, belt_1, (0.9, 0.1, 0.1), ns, frame_id, namespace),
        _line(backend, 4, belt_2, (0.1, 0.1, 0.9), ns, frame_id, namespace),
    ]
    array.markers = markers
    return array


def _marker(backend, marker_id, kind, color, ns, frame_id, namespace):
    m = backend.new('visualization_msgs/msg/Marker')
    set_stamp(m.header.stamp, ns)
    m.header.frame_id = frame_id
    m.ns = namespace
    m.id = marker_id
    m.type = kind
    m.action = _ADD
    m.pose.orientation.w = 1.0
    m.color.r, m.color.g, m.color.b = (float(c) for c in color)
    m.color.a = 1.0
    m.frame_locked = True
    return m


def _line(backend, marker_id, points: Iterable[Tuple[float, float]], color, ns, frame_id,
          namespace):
    m = _marker(backend, marker_id, _LINE_STRIP, color, ns, frame_id, namespace)
    m.scale.x = 0.004
    pts = []
    for px, py in points:
        p = backend.new('geometry_msgs/msg/Point')
        p.x, p.y = float(px), float(py)
        pts.append(p)
    m.points = pts
    return m


def _box(backend, marker_id, center, size, color, ns, frame_id, namespace, text):
    m = _marker(backend, marker_id, _CUBE, color, ns, frame_id, namespace)
    m.pose.position.x, m.pose.position.y = float(center[0]), float(center[1])
    m.scale.x, m.scale.y, m.scale.z = (float(s) for s in size)
    m.text = text
    return m
