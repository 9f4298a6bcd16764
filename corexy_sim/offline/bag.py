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

:class:`BagRecorder` is a sink of :func:`corexy_sim.offline.runner.stream`: for every
chunk of steps it encodes each per-step topic's messages at once with the CDR
encoders the node uses (:func:`corexy_sim.ros.codecs.topic_codecs`: a template per
topic, the changing fields written in place for the whole chunk) and writes them
with the message stamp (sim time) as the bag time.  Per-step topics, /clock every
step, /diagnostics about once a second and markers about 30 times a second (these
two are message objects filled by :mod:`corexy_sim.ros.diagnostics` and
:mod:`corexy_sim.ros.markers`, serialized by rosbags); each topic's offered QoS
is the node's (:data:`corexy_sim.ros.topics.TOPICS`).

The bag is written by rosbags' rosbag2 ``Writer`` (metadata.yaml, MCAP, version 9):
the pre-encoded messages of a chunk go into its MCAP storage as one block of
message records per call (:class:`BulkMcapWriter`) instead of one Python call per
message, in the same order (step by step, the per-step topics then /clock, the
slow topics after the step they belong to), with the same chunking, message
index and statistics.  That block writer reaches into rosbags' MCAP writer
(``rosbags.rosbag2.storage_mcap.McapWriter``, rosbags 0.11); a test reads every
message of such a bag back with rosbags' Reader and deserializer.

Needs the ``rosbags`` library (the ``offline`` extra).
"""

from typing import Any, Dict, List, Mapping, Optional, Sequence

from corexy_sim.device import DeviceState
from corexy_sim.errors import require
from corexy_sim.model.params import CoreXYParams
from corexy_sim.ros.codecs import stamps_ns, topic_codecs
from corexy_sim.ros.diagnostics import fill_diagnostics
from corexy_sim.ros.markers import fill_markers, MachineGeometry
from corexy_sim.ros.messages import rosbags_backend
from corexy_sim.ros.node_params import NODE_PARAMETERS
from corexy_sim.ros.topics import (CLOCK, DIAGNOSTICS, full_name, MARKERS, PER_STEP, PUBLISHED,
                                   Qos)
import numpy as np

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
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.typesys import get_typestore, Stores
    zero = QosTime(sec=0, nsec=0)

    def offered(qos: Qos) -> Any:
        return RosbagsQos(
            history=QosHistory[qos.history.upper()], depth=qos.depth,
            reliability=QosReliability[qos.reliability.upper()],
            durability=QosDurability[qos.durability.upper()], deadline=zero, lifespan=zero,
            liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False)
    return _bulk_classes()[0], StoragePlugin, get_typestore(Stores.ROS2_JAZZY), offered


#: Bytes before a message's data in an MCAP Message record: opcode (1), record
#: length (8), channel id (2), sequence (4), log time (8), publish time (8).
MCAP_MESSAGE_HEAD = 31
#: A pending MCAP chunk is closed once it exceeds this size [bytes] (rosbags' rule).
MCAP_CHUNK_BYTES = 2 ** 20
_CLASSES: List[Any] = []


def _bulk_classes():
    # Built on first use: rosbags is an optional dependency.
    if _CLASSES:
        return _CLASSES
    from io import BytesIO

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionMode
    from rosbags.rosbag2.storage_mcap import (McapWriter, PendingChunk, write_record,
                                              write_string, write_uint16, write_uint32,
                                              write_uint64)

    class BulkMcapWriter(McapWriter):
        """rosbags' MCAP storage writer, plus blocks of pre-encoded message records."""

        def write_block(self, channel_ids: Sequence[int], stamps: np.ndarray,
                        block: np.ndarray, offsets: Sequence[int]) -> None:
            """
            Append message records: row j of ``block`` holds step j's records.

            :param channel_ids: the channel of each record of a row
            :param stamps: log time of row j [ns], shape (n,)
            :param block: the records, shape (n, row bytes) uint8
            :param offsets: where each record starts in a row [bytes]
            """
            n = len(stamps)
            if not n:
                return
            lo, hi = int(stamps[0]), int(stamps[-1])
            chunk = self.chunk
            self.message_start_time = min(lo, self.message_start_time)
            self.message_end_time = max(hi, self.message_end_time)
            chunk.message_start_time = min(lo, chunk.message_start_time)
            chunk.message_end_time = max(hi, chunk.message_end_time)
            base = chunk.bio.tell()
            rows = base + block.shape[1] * np.arange(n, dtype=np.uint64)
            for cid, off in zip(channel_ids, offsets):
                self.channel_stats[cid] += n
                chunk.msgs[cid].append(np.stack([stamps.astype(np.uint64),
                                                 rows + np.uint64(off)], axis=1))
            chunk.bio.write(np.ascontiguousarray(block).data)

        def close_chunk(self) -> None:
            """Close the pending chunk (McapWriter's, its message index from arrays)."""
            rec = BytesIO()
            write_uint64(rec, self.chunk.message_start_time)
            write_uint64(rec, self.chunk.message_end_time)
            write_uint64(rec, self.chunk.bio.tell())
            write_uint32(rec, 0)
            compressed = self.compressor(self.chunk.bio.getvalue())
            write_string(rec, self.compression)
            write_uint64(rec, len(compressed))
            rec.write(compressed)
            chunk_start = self.bio.tell()
            write_record(self.bio, 0x06, rec)
            chunk_end = self.bio.tell()
            offsets = []
            for cid, msgs in self.chunk.msgs.items():
                offsets.append((cid, self.bio.tell()))
                index = np.concatenate([np.asarray(m, dtype=np.uint64).reshape(-1, 2)
                                        for m in msgs])
                rec = BytesIO()
                write_uint16(rec, cid)
                write_uint32(rec, len(index) * 16)
                rec.write(index.astype('<u8').tobytes())
                write_record(self.bio, 0x07, rec)
            rec = BytesIO()
            write_uint64(rec, self.chunk.message_start_time)
            write_uint64(rec, self.chunk.message_end_time)
            write_uint64(rec, chunk_start)
            write_uint64(rec, chunk_end - chunk_start)
            write_uint32(rec, len(offsets) * 10)
            for cid, offset in offsets:
                write_uint16(rec, cid)
                write_uint64(rec, offset)
            write_uint64(rec, self.bio.tell() - chunk_end)
            write_string(rec, self.compression)
            write_uint64(rec, len(compressed))
            write_uint64(rec, self.chunk.bio.tell())
            self.chunks.append(rec)
            self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), type(self.chunk.msgs)(list))

    class BulkWriter(Writer):
        """rosbags' rosbag2 Writer whose MCAP storage also takes blocks of records."""

        STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: BulkMcapWriter}

        def write_block(self, connections: Sequence[Any], stamps: np.ndarray,
                        rows: Sequence[np.ndarray]) -> None:
            """
            Write n steps of messages: step j gives ``rows[k][j]`` to ``connections[k]``.

            :param connections: one per topic, in the order of a step's messages
            :param stamps: bag time of step j [ns], non-decreasing, shape (n,)
            :param rows: per connection, the n encoded messages, (n, size) uint8
            """
            storage = self.storage
            if not isinstance(storage, BulkMcapWriter) or (
                    self.compression_mode != CompressionMode.NONE):
                for j, stamp in enumerate(stamps.tolist()):
                    for conn, data in zip(connections, rows):
                        self.write(conn, stamp, data[j].tobytes())
                return
            n = len(stamps)
            if not n:
                return
            sizes = [r.shape[1] for r in rows]
            offsets = np.cumsum([0] + [MCAP_MESSAGE_HEAD + size for size in sizes])
            head = np.zeros(offsets[-1], dtype=np.uint8)
            stamp_cols = []
            for conn, size, off in zip(connections, sizes, offsets.tolist()):
                fields = head[off:off + MCAP_MESSAGE_HEAD]
                fields[0] = 0x05
                fields[1:9] = np.frombuffer((MCAP_MESSAGE_HEAD - 9 + size).to_bytes(8, 'little'),
                                            dtype=np.uint8)
                fields[9:11] = np.frombuffer(conn.id.to_bytes(2, 'little'), dtype=np.uint8)
                stamp_cols += [off + 15, off + 23]
            le = stamps.astype('<u8').view(np.uint8).reshape(n, 8)
            ids = [conn.id for conn in connections]
            done = 0
            while done < n:
                # As many steps as keep the pending chunk near rosbags' 1 MiB.
                room = MCAP_CHUNK_BYTES - storage.chunk.bio.tell()
                m = min(n - done, max(1, room // int(offsets[-1]) + 1))
                block = np.empty((m, int(offsets[-1])), dtype=np.uint8)
                block[:] = head
                part = le[done:done + m]
                for col in stamp_cols:
                    block[:, col:col + 8] = part
                for data, off in zip(rows, offsets.tolist()):
                    start = off + MCAP_MESSAGE_HEAD
                    block[:, start:start + data.shape[1]] = data[done:done + m]
                storage.write_block(ids, stamps[done:done + m], block, offsets[:-1].tolist())
                if storage.chunk.bio.tell() > MCAP_CHUNK_BYTES:
                    storage.close_chunk()
                done += m
            for conn in connections:
                self.counts[conn.id] += n
            self.min_timestamp = min(int(stamps[0]), self.min_timestamp)
            self.max_timestamp = max(int(stamps[-1]), self.max_timestamp)

    _CLASSES.extend([BulkWriter, BulkMcapWriter])
    return _CLASSES


def every_n_steps(period: float, time_step: float) -> int:
    """
    Return how many steps of ``time_step`` [s] make up ``period`` [s], at least 1.

    :param period: publication period [s]
    :param time_step: T [s]
    """
    return max(1, int(round(period / time_step)))


class BagRecorder:
    """
    Write a device's topics into a new rosbag2 (MCAP storage), a chunk of steps at a time.

    Use as a context manager and pass it to :func:`corexy_sim.offline.runner.stream`
    as a sink (it needs whole states: ``needs_states``).

    :param path: the bag directory to create (must not exist)
    :param params: the run's parameters (time step, travel limits for the markers)
    :param namespace: node namespace the relative topic names live in
    :param frame_id: frame of the pose, twist and markers
    :param stats: extra key/values for /diagnostics
    """

    #: The runner hands this sink every DeviceState field.
    needs_states = True

    def __init__(self, path: str, params: CoreXYParams, namespace: str = '',
                 frame_id: str = 'corexy_base', stats: Optional[Mapping[str, Any]] = None):
        writer_cls, storage, self.typestore, self._offered_qos = _rosbags()
        self.path = path
        self.writer = writer_cls(path, version=BAG_VERSION, storage_plugin=storage.MCAP)
        self.backend = rosbags_backend(self.typestore)
        self.codecs = topic_codecs(frame_id)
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
        #: A step's messages in the node's order: the per-step topics, then /clock.
        self._step_topics = [t.name for t in PER_STEP] + [CLOCK.name]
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

    def _write_steps(self, stamps: np.ndarray, rows: List[np.ndarray]) -> None:
        conns = [self.connections[name][0] for name in self._step_topics]
        self.writer.write_block(conns, stamps, rows)
        for conn in conns:
            self.counts[conn.topic] += len(stamps)

    def __call__(self, start: int, cols: Mapping[str, np.ndarray]) -> None:
        """
        Record a chunk of steps.

        :param start: index of the chunk's first step in the run (unused: the
            ``step_count`` column places the slow topics)
        :param cols: every :class:`~corexy_sim.device.DeviceState` field, (n,) each
        """
        n = len(cols['t'])
        if not n:
            return
        stamps = stamps_ns(cols['t'])
        rows = [self.codecs[name].encode_states(cols, stamps) for name in self._step_topics]
        k = np.asarray(cols['step_count'], dtype=np.int64) - 1
        slow = np.flatnonzero((k % self.markers_every == 0) | (k % self.diag_every == 0))
        done = 0
        for j in slow.tolist():
            self._write_steps(stamps[done:j + 1], [r[done:j + 1] for r in rows])
            done = j + 1
            state = DeviceState(**{f: cols[f][j].item() for f in _STATE_NAMES})
            ns = int(stamps[j])
            if k[j] % self.markers_every == 0:
                self._write(MARKERS.name, fill_markers(self.backend, state, self.geometry,
                                                       frame_id=self.frame_id), ns)
            if k[j] % self.diag_every == 0:
                self._write(DIAGNOSTICS.name, fill_diagnostics(self.backend, state, self.stats,
                                                               name=self.node_name,
                                                               hardware_id=self.node_name), ns)
        self._write_steps(stamps[done:], [r[done:] for r in rows])


_STATE_NAMES = tuple(DeviceState.__dataclass_fields__)
