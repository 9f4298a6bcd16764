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
Device state -> ROS 2 message contents, without rclpy.

The same code fills the node's messages (rclpy message objects) and the offline
runner's bag messages (``rosbags`` dataclasses): both kinds are plain objects
with the fields of the ``.msg`` definitions, so :class:`MessageSet` sets their
attributes in place.  A *backend* supplies empty messages and float arrays:
:func:`rosbags_backend` here, the node its rclpy one.

Any object with the attribute names of :class:`corexy_sim.device.DeviceState`
can be published: a :class:`~corexy_sim.device.CoreXYDevice` itself (no copy per
step) or a snapshot.
"""

import math
from typing import Any, Callable, Iterable, Mapping, NamedTuple, Sequence, Tuple


class Topic(NamedTuple):
    """A published topic: relative name, message type, rate and contents."""

    name: str
    msg_type: str
    rate: str
    description: str


POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
TWIST_TYPE = 'geometry_msgs/msg/TwistStamped'
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
MARKERS_TYPE = 'visualization_msgs/msg/MarkerArray'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'

#: Joint names of the two motors in JointState and the labeled arrays.
MOTOR_NAMES = ('motor_1', 'motor_2')

#: Entries of the dead-zone status array, in order (also CSV columns).  Booleans
#: are 1.0 / 0.0.  stuck_x and stuck_y are the axes (groups x and y: dx, dy == 0);
#: stuck_u and stuck_w the belt groups (motor 1: dx + dy == 0, motor 2:
#: dx - dy == 0).  tau_x, tau_y: the generalized input B v [N m] (Eq. 50);
#: torque_bound_x/y: the article's b_s1, b_s2 [N m]; voltage_bound_sum/diff:
#: the article's bounds on |v1 + v2|, |v1 - v2| [V] (Eq. 58); friction_x/y: the
#: generalized friction of the step [N m]; v1, v2: applied voltages [V].
DEAD_ZONE_FIELDS = ('stuck_x', 'stuck_y', 'stuck_u', 'stuck_w', 'tau_x', 'tau_y',
                    'torque_bound_x', 'torque_bound_y', 'voltage_bound_sum',
                    'voltage_bound_diff', 'friction_x', 'friction_y', 'saturated', 'v1', 'v2')

#: Every topic the node publishes (names relative to its namespace).
TOPICS = (
    Topic('collar/pose', POSE_TYPE, 'every step', 'collar position (x, y, 0) [m] in frame_id'),
    Topic('collar/twist', TWIST_TYPE, 'every step', 'collar velocity (dx, dy, 0) [m/s]'),
    Topic('joint_states', JOINT_STATE_TYPE, 'every step',
          'motor_1, motor_2: angle [rad], rate [rad/s], torque Kt i [N m]'),
    Topic('motor_currents', ARRAY_TYPE, 'every step',
          'armature currents [i1, i2] [A]; layout.dim[0].label "motor_1,motor_2"'),
    Topic('dead_zone', ARRAY_TYPE, 'every step',
          'dead-zone status; layout.dim[0].label lists the entries: '
          + ','.join(DEAD_ZONE_FIELDS)),
    Topic('/diagnostics', DIAGNOSTICS_TYPE, '~1 Hz', 'step rate, dropped steps, saturation, '
          'watchdog, rejected commands, dead-zone state'),
    Topic('markers', MARKERS_TYPE, '~30 Hz', 'frame, gantry, collar and both belts for RViz'),
    Topic('/clock', CLOCK_TYPE, 'every step', 'sim time (only with publish_clock)'),
)

NS_PER_S = 1_000_000_000


def stamp_ns(t: float) -> int:
    """Return sim time ``t`` [s] as whole nanoseconds."""
    return int(round(t * NS_PER_S))


def set_stamp(stamp: Any, ns: int) -> None:
    """Set a builtin_interfaces/Time from nanoseconds (sec int32, nanosec uint32)."""
    sec, nsec = divmod(ns, NS_PER_S)
    stamp.sec = sec
    stamp.nanosec = nsec


def dead_zone_values(state: Any) -> Tuple[float, ...]:
    """Return the :data:`DEAD_ZONE_FIELDS` of a state as floats (booleans as 1.0 / 0.0)."""
    return tuple(float(getattr(state, name)) for name in DEAD_ZONE_FIELDS)


class Backend(NamedTuple):
    """
    How to make messages for one ROS client.

    ``new(type_name)`` returns a default-valued message of a ``pkg/msg/Name``
    type; ``float_array(n)`` a float64 sequence of length n that the message
    accepts and that can be written in place; ``byte(k)`` the value of a ``byte``
    field (rclpy wants ``bytes`` of length 1, rosbags an int).
    """

    new: Callable[[str], Any]
    float_array: Callable[[int], Any]
    byte: Callable[[int], Any] = int


def rosbags_backend(typestore: Any) -> Backend:
    """
    Return a :class:`Backend` making ``rosbags`` messages of a typestore.

    :param typestore: e.g. ``rosbags.typesys.get_typestore(Stores.ROS2_JAZZY)``
    """
    import numpy as np

    def new(name: str) -> Any:
        return _rosbags_default(typestore, name)

    return Backend(new, lambda n: np.zeros(n, dtype=np.float64))


_BASE_DEFAULTS = {'bool': False, 'string': '', 'float32': 0.0, 'float64': 0.0}


def _rosbags_default(typestore: Any, name: str) -> Any:
    import numpy as np
    cls = typestore.types[name]
    _, fields = typestore.fielddefs[name]
    values = {}
    for field, (kind, spec) in fields:
        kind = int(kind)
        if kind == 1:  # BASE
            base = spec[0]
            values[field] = _BASE_DEFAULTS.get(base, 0)
        elif kind == 2:  # NAME: a nested message
            values[field] = _rosbags_default(typestore, spec)
        else:  # ARRAY (3) or SEQUENCE (4)
            (sub_kind, sub_spec), length = spec
            if int(sub_kind) == 1 and sub_spec[0] not in ('string', 'bool'):
                size = length if kind == 3 else 0
                values[field] = np.zeros(size, dtype=_NUMPY_TYPES[sub_spec[0]])
            elif int(sub_kind) == 1:
                fill = _BASE_DEFAULTS[sub_spec[0]]
                values[field] = [fill] * (length if kind == 3 else 0)
            else:
                values[field] = [_rosbags_default(typestore, sub_spec)
                                 for _ in range(length if kind == 3 else 0)]
    return cls(**values)


_NUMPY_TYPES = {'float64': 'float64', 'float32': 'float32', 'int8': 'int8', 'uint8': 'uint8',
                'int16': 'int16', 'uint16': 'uint16', 'int32': 'int32', 'uint32': 'uint32',
                'int64': 'int64', 'uint64': 'uint64', 'byte': 'uint8', 'char': 'uint8',
                'octet': 'uint8'}


def _label_array(backend: Backend, labels: Sequence[str]) -> Any:
    msg = backend.new(ARRAY_TYPE)
    dim = backend.new('std_msgs/msg/MultiArrayDimension')
    dim.label = ','.join(labels)
    dim.size = len(labels)
    dim.stride = len(labels)
    msg.layout.dim = [dim]
    msg.layout.data_offset = 0
    msg.data = backend.float_array(len(labels))
    return msg


class MessageSet:
    """
    The per-step messages of one device, allocated once and updated in place.

    :param backend: makes empty messages (rclpy or rosbags)
    :param frame_id: frame of the pose, twist and markers (the machine's base)
    """

    def __init__(self, backend: Backend, frame_id: str = 'corexy_base'):
        self.backend = backend
        self.frame_id = frame_id
        new = backend.new
        self.pose = new(POSE_TYPE)
        self.pose.header.frame_id = frame_id
        self.pose.pose.orientation.w = 1.0
        self.twist = new(TWIST_TYPE)
        self.twist.header.frame_id = frame_id
        self.joint_states = new(JOINT_STATE_TYPE)
        self.joint_states.name = list(MOTOR_NAMES)
        self.joint_states.position = backend.float_array(2)
        self.joint_states.velocity = backend.float_array(2)
        self.joint_states.effort = backend.float_array(2)
        self.motor_currents = _label_array(backend, MOTOR_NAMES)
        self.dead_zone = _label_array(backend, DEAD_ZONE_FIELDS)
        self.clock = new(CLOCK_TYPE)

    def update(self, state: Any) -> int:
        """
        Write a state into every per-step message; return its stamp [ns].

        :param state: a device or :class:`~corexy_sim.device.DeviceState`
        """
        ns = stamp_ns(state.t)
        pose, twist, joints = self.pose, self.twist, self.joint_states
        set_stamp(pose.header.stamp, ns)
        pose.pose.position.x = state.x
        pose.pose.position.y = state.y
        set_stamp(twist.header.stamp, ns)
        twist.twist.linear.x = state.dx
        twist.twist.linear.y = state.dy
        set_stamp(joints.header.stamp, ns)
        joints.position[0] = state.theta_1
        joints.position[1] = state.theta_2
        joints.velocity[0] = state.omega_1
        joints.velocity[1] = state.omega_2
        joints.effort[0] = state.motor_torque_1
        joints.effort[1] = state.motor_torque_2
        currents = self.motor_currents.data
        currents[0] = state.i1
        currents[1] = state.i2
        data = self.dead_zone.data
        for k, name in enumerate(DEAD_ZONE_FIELDS):
            data[k] = float(getattr(state, name))
        set_stamp(self.clock.clock, ns)
        return ns

    def per_step(self) -> Tuple[Tuple[str, Any], ...]:
        """Return (topic, message) of every per-step topic except /clock."""
        return (('collar/pose', self.pose), ('collar/twist', self.twist),
                ('joint_states', self.joint_states), ('motor_currents', self.motor_currents),
                ('dead_zone', self.dead_zone))


# -- diagnostics -------------------------------------------------------------------

#: diagnostic_msgs/DiagnosticStatus levels.
DIAG_OK, DIAG_WARN, DIAG_ERROR = 0, 1, 2


def diagnostic_status(state: Any, stats: Mapping[str, Any]) -> Tuple[int, str,
                                                                     Tuple[Tuple[str, str], ...]]:
    """
    Summarize the device and its loop for /diagnostics.

    :param state: a device or snapshot
    :param stats: loop statistics, e.g. ``step_rate`` [steps/s], ``dropped_steps``,
        ``rejected_commands``, ``watchdog`` (bool: timed out), ``paused`` (bool)
    :returns: (level, message, key/value pairs as strings)
    """
    level, problems = DIAG_OK, []
    if state.saturated:
        level, problems = DIAG_WARN, problems + ['voltage saturated']
    if stats.get('watchdog'):
        level, problems = DIAG_WARN, problems + ['command timeout: voltages zeroed']
    if stats.get('dropped_steps_recent'):
        level, problems = DIAG_WARN, problems + ['dropped steps']
    if any(getattr(state, n) for n in ('at_x_min', 'at_x_max', 'at_y_min', 'at_y_max')):
        problems = problems + ['at travel limit']
    message = '; '.join(problems) if problems else 'ok'
    values = [(key, _fmt(value)) for key, value in stats.items()]
    values += [('sim_time', _fmt(state.t)), ('x', _fmt(state.x)), ('y', _fmt(state.y)),
               ('v1', _fmt(state.v1)), ('v2', _fmt(state.v2)),
               ('saturated', _fmt(state.saturated))]
    values += [(name, _fmt(getattr(state, name))) for name in
               ('stuck_x', 'stuck_y', 'stuck_u', 'stuck_w', 'at_x_min', 'at_x_max',
                'at_y_min', 'at_y_max', 'torque_bound_x', 'torque_bound_y')]
    return level, message, tuple(values)


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def fill_diagnostics(backend: Backend, state: Any, stats: Mapping[str, Any],
                     name: str = 'corexy_sim: device', hardware_id: str = 'corexy_sim') -> Any:
    """Return a new diagnostic_msgs/DiagnosticArray for the state and loop stats."""
    level, message, values = diagnostic_status(state, stats)
    array = backend.new(DIAGNOSTICS_TYPE)
    set_stamp(array.header.stamp, stamp_ns(state.t))
    status = backend.new('diagnostic_msgs/msg/DiagnosticStatus')
    status.level = backend.byte(level)
    status.name = name
    status.message = message
    status.hardware_id = hardware_id
    pairs = []
    for key, value in values:
        kv = backend.new('diagnostic_msgs/msg/KeyValue')
        kv.key, kv.value = key, value
        pairs.append(kv)
    status.values = pairs
    array.status = [status]
    return array


# -- markers -----------------------------------------------------------------------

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
