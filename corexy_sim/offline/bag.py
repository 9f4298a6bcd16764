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
rosbag2 output of an offline run: the node's topics, types and stamps, in MCAP.

:class:`BagRecorder` is an observer for :func:`corexy_sim.offline.runner.run`: after
every step it fills the messages with the same mapping layer the node uses
(:class:`corexy_sim.ros.messages.MessageSet` with
:func:`~corexy_sim.ros.messages.rosbags_backend`),
serializes them as CDR with the ROS 2 Jazzy typestore and writes them with the
message stamp (sim time) as the bag time.  Per-step topics, /clock every step,
/diagnostics about once a second and markers about 30 times a second; each
topic's offered QoS is the node's (:data:`corexy_sim.ros.topics.TOPICS`).

Needs the ``rosbags`` library (the ``offline`` extra).
"""

from typing import Any, Dict, Mapping, Optional

from corexy_sim.errors import require
from corexy_sim.model.params import CoreXYParams
from corexy_sim.ros.diagnostics import fill_diagnostics
from corexy_sim.ros.markers import fill_markers, MachineGeometry
from corexy_sim.ros.messages import MessageSet, rosbags_backend
from corexy_sim.ros.node_params import NODE_PARAMETERS
from corexy_sim.ros.topics import CLOCK, DIAGNOSTICS, full_name, MARKERS, PUBLISHED, Qos

#: rosbag2 metadata version (Jazzy writes and reads version 9).
BAG_VERSION = 9
#: Publication periods [s] of the slower topics: the node's defaults.
DIAGNOSTICS_PERIOD = NODE_PARAMETERS['diagnostics_period'].default
MARKERS_PERIOD = NODE_PARAMETERS['marker_period'].default


def require_rosbags() -> None:
    """
    Check that the rosbags library is there.

    :raises corexy_sim.errors.MissingExtra: with the install hint, if it is not
    """
    require('rosbags.rosbag2', 'writing bags')


def _rosbags():
    require_rosbags()
    from rosbags.interfaces import Qos as RosbagsQos
    from rosbags.interfaces import (QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    zero = QosTime(sec=0, nsec=0)

    def offered(qos: Qos) -> Any:
        return RosbagsQos(
            history=QosHistory[qos.history.upper()], depth=qos.depth,
            reliability=QosReliability[qos.reliability.upper()],
            durability=QosDurability[qos.durability.upper()], deadline=zero, lifespan=zero,
            liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False)
    return Writer, StoragePlugin, get_typestore(Stores.ROS2_JAZZY), offered


def every_n_steps(period: float, time_step: float) -> int:
    """
    Return how many steps of ``time_step`` [s] make up ``period`` [s], at least 1.

    :param period: publication period [s]
    :param time_step: T [s]
    """
    return max(1, int(round(period / time_step)))


class BagRecorder:
    """
    Write a device's topics into a new rosbag2 (MCAP storage) as it steps.

    Use as a context manager and pass it to :func:`corexy_sim.offline.runner.run` as an
    observer.

    :param path: the bag directory to create (must not exist)
    :param params: the run's parameters (time step, travel limits for the markers)
    :param namespace: node namespace the relative topic names live in
    :param frame_id: frame of the pose, twist and markers
    :param stats: extra key/values for /diagnostics
    """

    def __init__(self, path: str, params: CoreXYParams, namespace: str = '',
                 frame_id: str = 'corexy_base', stats: Optional[Mapping[str, Any]] = None):
        writer_cls, storage, self.typestore, self._offered_qos = _rosbags()
        self.path = path
        self.writer = writer_cls(path, version=BAG_VERSION, storage_plugin=storage.MCAP)
        self.backend = rosbags_backend(self.typestore)
        self.messages = MessageSet(self.backend, frame_id=frame_id)
        self.frame_id = frame_id
        self.geometry = MachineGeometry.from_limits(params.x_min, params.x_max,
                                                    params.y_min, params.y_max)
        self.diag_every = every_n_steps(DIAGNOSTICS_PERIOD, params.time_step)
        self.markers_every = every_n_steps(MARKERS_PERIOD, params.time_step)
        self.stats: Dict[str, Any] = {'step_rate': 1.0 / params.time_step, 'dropped_steps': 0,
                                      'rejected_commands': 0, 'watchdog': False,
                                      'mode': 'offline'}
        self.stats.update(stats or {})
        self.namespace = namespace
        #: The full name the node would have (the /diagnostics status name).
        self.node_name = full_name('corexy_sim', namespace)
        self.connections = {}
        self.counts: Dict[str, int] = {}
        self._open = False

    def start(self) -> 'BagRecorder':
        """Create the bag and register every topic the node publishes, with its QoS."""
        self.writer.open()
        self._open = True
        for topic in PUBLISHED:
            full = full_name(topic.name, self.namespace)
            self.connections[topic.name] = (
                self.writer.add_connection(
                    full, topic.msg_type, typestore=self.typestore,
                    offered_qos_profiles=[self._offered_qos(topic.qos)]),
                topic.msg_type)
            self.counts[full] = 0
        return self

    def close(self) -> None:
        """Finish the bag (writes metadata.yaml)."""
        if self._open:
            self.writer.close()
            self._open = False

    def __enter__(self) -> 'BagRecorder':
        """Open the bag."""
        return self.start()

    def __exit__(self, *exc) -> None:
        """Close the bag."""
        self.close()

    def _write(self, name: str, msg: Any, ns: int) -> None:
        conn, msg_type = self.connections[name]
        self.writer.write(conn, ns, self.typestore.serialize_cdr(msg, msg_type))
        self.counts[conn.topic] += 1

    def __call__(self, device: Any) -> None:
        """
        Record the device's state after a step.

        :param device: a :class:`~corexy_sim.device.CoreXYDevice` (or a state with
            its attributes and ``step_count``)
        """
        ns = self.messages.update(device)
        for name, msg in self.messages.per_step():
            self._write(name, msg, ns)
        self._write(CLOCK.name, getattr(self.messages, CLOCK.attribute), ns)
        k = device.step_count - 1
        if k % self.markers_every == 0:
            self._write(MARKERS.name, fill_markers(self.backend, device, self.geometry,
                                                   frame_id=self.frame_id), ns)
        if k % self.diag_every == 0:
            self._write(DIAGNOSTICS.name, fill_diagnostics(self.backend, device, self.stats,
                                                           name=self.node_name,
                                                           hardware_id=self.node_name), ns)
