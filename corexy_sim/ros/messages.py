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
Device state -> the per-step ROS 2 messages, without rclpy.

The same code fills the node's messages (rclpy message objects) and the offline
runner's bag messages (``rosbags`` dataclasses): both kinds are plain objects
with the fields of the ``.msg`` definitions, so :class:`MessageSet` sets their
attributes in place.  A *backend* supplies empty messages and float arrays:
:func:`rosbags_backend` here, the node its rclpy one.

The slow outputs have their own modules: :mod:`corexy_sim.ros.diagnostics` and
:mod:`corexy_sim.ros.markers`; the topic names, types and QoS are
:mod:`corexy_sim.ros.topics`.

Any object with the attribute names of :class:`corexy_sim.device.DeviceState`
can be published: a :class:`~corexy_sim.device.CoreXYDevice` itself (no copy per
step) or a snapshot.
"""

from typing import Any, Callable, NamedTuple, Sequence, Tuple

from corexy_sim.ros.joints import JOINT_NAMES, MOTOR_JOINTS
from corexy_sim.ros.topics import (ARRAY_TYPE, CLOCK_TYPE, JOINT_STATE_TYPE, PER_STEP, POSE_TYPE,
                                   TWIST_TYPE)


#: Joint names of the two motors in JointState and the labeled arrays.
MOTOR_NAMES = MOTOR_JOINTS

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

NS_PER_S = 1_000_000_000


def stamp_ns(t: float) -> int:
    """Return sim time ``t`` [s] as whole nanoseconds."""
    return int(round(t * NS_PER_S))


def set_stamp(stamp: Any, ns: int) -> None:
    """Set a builtin_interfaces/Time from nanoseconds (sec int32, nanosec uint32)."""
    sec, nsec = divmod(ns, NS_PER_S)
    stamp.sec = sec
    stamp.nanosec = nsec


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
        # Motors and the prismatic axes (corexy_sim.ros.joints): robot_state_publisher
        # builds TF from them, JointStateTopicSystem reads them by name.
        self.joint_states.name = list(JOINT_NAMES)
        self.joint_states.position = backend.float_array(len(JOINT_NAMES))
        self.joint_states.velocity = backend.float_array(len(JOINT_NAMES))
        self.joint_states.effort = backend.float_array(len(JOINT_NAMES))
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
        # The order of corexy_sim.ros.joints.joint_state_values (a test checks it).
        position, velocity, effort = joints.position, joints.velocity, joints.effort
        position[0] = state.theta_1
        position[1] = state.theta_2
        position[2] = state.y
        position[3] = state.x
        velocity[0] = state.omega_1
        velocity[1] = state.omega_2
        velocity[2] = state.dy
        velocity[3] = state.dx
        # The applied (saturated) voltage: the effort state of the effort command
        # interface must mean what the command means; the torque Kt i follows from
        # motor_currents.
        effort[0] = state.v1
        effort[1] = state.v2
        # The axes: the motors' belt force along them [N] (a state interface only).
        effort[2] = state.force_y
        effort[3] = state.force_x
        currents = self.motor_currents.data
        currents[0] = state.i1
        currents[1] = state.i2
        data = self.dead_zone.data
        for k, name in enumerate(DEAD_ZONE_FIELDS):
            data[k] = float(getattr(state, name))
        set_stamp(self.clock.clock, ns)
        return ns

    def per_step(self) -> Tuple[Tuple[str, Any], ...]:
        """
        Return (topic name, message) of every unconditional per-step topic.

        The list is :data:`corexy_sim.ros.topics.PER_STEP` (so not /clock, which
        only some runs publish), each paired with its message attribute here.
        """
        return tuple((t.name, getattr(self, t.attribute)) for t in PER_STEP)
