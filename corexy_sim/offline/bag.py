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

from typing import Any, Callable, Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple

from corexy_sim.device import DeviceState
from corexy_sim.errors import require
from corexy_sim.model.params import CoreXYParams
from corexy_sim.offline.background import background_enabled, BackgroundFile
from corexy_sim.ros.codecs import stamps_ns, topic_codecs
from corexy_sim.ros.diagnostics import fill_diagnostics
from corexy_sim.ros.markers import fill_markers, MachineGeometry
from corexy_sim.ros.messages import _BASE_DEFAULTS, _NUMPY_TYPES, Backend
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

    from corexy_sim.offline.jazzy_types import jazzy_typestore
    zero = QosTime(sec=0, nsec=0)

    def offered(qos: Qos) -> Any:
        return RosbagsQos(
            history=QosHistory[qos.history.upper()], depth=qos.depth,
            reliability=QosReliability[qos.reliability.upper()],
            durability=QosDurability[qos.durability.upper()], deadline=zero, lifespan=zero,
            liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False)
    # A store of the published types alone, the same definitions as rosbags' Jazzy
    # store (whose import builds every message class of five releases).
    return _bulk_classes()[0], StoragePlugin, jazzy_typestore(), offered


#: Bytes before a message's data in an MCAP Message record: opcode (1), record
#: length (8), channel id (2), sequence (4), log time (8), publish time (8).
MCAP_MESSAGE_HEAD = 31
#: Where a Message record's log time and publish time (uint64 each) start in it [bytes].
MCAP_LOG_TIME_AT, MCAP_PUBLISH_TIME_AT = 15, 23
#: A pending MCAP chunk is closed once it exceeds this size [bytes] (rosbags' rule).
MCAP_CHUNK_BYTES = 2 ** 20
_CLASSES: List[Any] = []


def _bulk_classes():
    # Built on first use: rosbags is an optional dependency.
    if _CLASSES:
        return _CLASSES
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionMode
    from rosbags.rosbag2.storage_mcap import McapWriter

    class BulkMcapWriter(McapWriter):
        """rosbags' MCAP storage writer, plus runs of pre-encoded message records."""

        def write_records(self, data: Sequence[Any], index: Mapping[int, List[Any]],
                          count: Mapping[int, int], lo: int, hi: int) -> None:
            """
            Append message records to the pending chunk.

            :param data: the records, buffers written one after the other
            :param index: per channel, its (log time, offset from the first
                record) entries, arrays of shape (m, 2) or (time, offset) pairs
            :param count: records per channel
            :param lo: earliest log time [ns]
            :param hi: latest log time [ns]
            """
            chunk = self.chunk
            self.message_start_time = min(lo, self.message_start_time)
            self.message_end_time = max(hi, self.message_end_time)
            chunk.message_start_time = min(lo, chunk.message_start_time)
            chunk.message_end_time = max(hi, chunk.message_end_time)
            base = chunk.bio.tell()
            for cid, entries in index.items():
                self.channel_stats[cid] += count[cid]
                for entry in entries:
                    if isinstance(entry, tuple):
                        chunk.msgs[cid].append((entry[0], base + entry[1]))
                    else:
                        entry[:, 1] += np.uint64(base)
                        chunk.msgs[cid].append(entry)
            for part in data:
                chunk.bio.write(part)

        def __init__(self, *args: Any, **kwargs: Any):
            super().__init__(*args, **kwargs)
            # The file's writes in a background thread (they release the GIL): the
            # main thread goes on encoding the next steps meanwhile.
            if background_enabled():
                self.bio = BackgroundFile(self.bio, self.bio.tell())

        def close_chunk(self) -> None:
            """Close the pending chunk: McapWriter's records, the same bytes."""
            _close_chunk(self)

    class BulkWriter(Writer):
        """rosbags' rosbag2 Writer whose MCAP storage also takes blocks of records."""

        STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: BulkMcapWriter}

        def write_steps(self, connections: Sequence[Any], stamps: np.ndarray,
                        rows: Sequence[np.ndarray],
                        extras: Sequence[Tuple[int, Any, bytes]] = (),
                        block: Optional[np.ndarray] = None) -> None:
            """
            Write n steps of messages in the node's order.

            Step j writes ``rows[k][j]`` on ``connections[k]`` for every k, then
            the ``extras`` of step j, all at time ``stamps[j]``.

            :param connections: one per per-step topic, in a step's order
            :param stamps: bag time of step j [ns], non-decreasing, shape (n,)
            :param rows: per connection, the n encoded messages, (n, size) uint8
            :param extras: (step j, connection, serialized message) written after
                step j's per-step messages, in step order
            :param block: the steps' MCAP Message records as :func:`_records`
                builds them from ``rows`` (e.g. :class:`StepRecords`), if built already
            """
            storage = self.storage
            if not isinstance(storage, BulkMcapWriter) or (
                    self.compression_mode != CompressionMode.NONE):
                _write_each(self, connections, stamps, rows, extras)
                return
            if not len(stamps):
                return
            _write_blocks(storage, connections, stamps, rows, extras, block)
            for conn in connections:
                self.counts[conn.id] += len(stamps)
            for _, conn, _ in extras:
                self.counts[conn.id] += 1
            self.min_timestamp = min(int(stamps[0]), self.min_timestamp)
            self.max_timestamp = max(int(stamps[-1]), self.max_timestamp)

    _CLASSES.extend([BulkWriter, BulkMcapWriter])
    return _CLASSES


def _close_chunk(self: Any) -> None:
    # BulkMcapWriter.close_chunk: the Chunk record written as its fields, then the
    # chunk's buffer itself (not copied into a record first); the message index
    # from the (log time, offset) arrays.  The same bytes as rosbags' McapWriter.
    from io import BytesIO

    from rosbags.rosbag2.storage_mcap import (PendingChunk, write_record, write_string,
                                              write_uint16, write_uint32, write_uint64)
    chunk = self.chunk
    size = chunk.bio.tell()
    compressed = (self.compressor(chunk.bio.getvalue()) if self.compression
                  else chunk.bio.getbuffer())
    name = self.compression.encode()
    head = BytesIO()
    write_uint64(head, chunk.message_start_time)
    write_uint64(head, chunk.message_end_time)
    write_uint64(head, size)
    write_uint32(head, 0)
    write_uint32(head, len(name))
    head.write(name)
    write_uint64(head, len(compressed))
    chunk_start = self.bio.tell()
    self.bio.write(b'\x06' + (head.tell() + len(compressed)).to_bytes(8, 'little'))
    self.bio.write(head.getbuffer())
    if isinstance(self.bio, BackgroundFile):
        self.bio.write_owned(compressed)   # never written again: a new chunk follows
    else:
        self.bio.write(compressed)
    chunk_end = self.bio.tell()
    offsets = []
    for cid, msgs in chunk.msgs.items():
        offsets.append((cid, self.bio.tell()))
        index = np.concatenate([np.asarray(m, dtype=np.uint64).reshape(-1, 2)
                                for m in msgs])
        rec = BytesIO()
        write_uint16(rec, cid)
        write_uint32(rec, len(index) * 16)
        rec.write(index.astype('<u8').tobytes())
        write_record(self.bio, 0x07, rec)
    rec = BytesIO()
    write_uint64(rec, chunk.message_start_time)
    write_uint64(rec, chunk.message_end_time)
    write_uint64(rec, chunk_start)
    write_uint64(rec, chunk_end - chunk_start)
    write_uint32(rec, len(offsets) * 10)
    for cid, offset in offsets:
        write_uint16(rec, cid)
        write_uint64(rec, offset)
    write_uint64(rec, self.bio.tell() - chunk_end)
    write_string(rec, self.compression)
    write_uint64(rec, len(compressed))
    write_uint64(rec, size)
    self.chunks.append(rec)
    self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), type(chunk.msgs)(list))


def _write_each(writer: Any, connections: Sequence[Any], stamps: np.ndarray,
                rows: Sequence[np.ndarray], extras: Sequence[Tuple[int, Any, bytes]]) -> None:
    # BulkWriter.write_steps one message at a time (another storage, or compression).
    pending = list(extras)
    for j, stamp in enumerate(stamps.tolist()):
        for conn, data in zip(connections, rows):
            writer.write(conn, stamp, data[j].tobytes())
        while pending and pending[0][0] == j:
            writer.write(pending[0][1], stamp, pending.pop(0)[2])


def _write_blocks(storage: Any, connections: Sequence[Any], stamps: np.ndarray,
                  rows: Sequence[np.ndarray], extras: Sequence[Tuple[int, Any, bytes]],
                  block: Optional[np.ndarray] = None) -> None:
    # BulkWriter.write_steps into a BulkMcapWriter: blocks of steps that keep the
    # pending chunk near rosbags' 1 MiB, each closed as rosbags would.
    n = len(stamps)
    if block is None:
        block, offsets = _records(connections, stamps, rows)
    else:
        offsets = _record_starts([r.shape[1] for r in rows])[:-1]
    stride = block.shape[1]
    extra_steps = np.array([e[0] for e in extras], dtype=np.int64)
    done = e = 0
    while done < n:
        room = MCAP_CHUNK_BYTES - storage.chunk.bio.tell()
        end = min(n, done + max(1, room // stride + 1))
        stop = int(np.searchsorted(extra_steps, end, 'left'))
        data, index, count = _block_records(block, stamps, done, end, extras[e:stop],
                                            connections, offsets)
        storage.write_records(data, index, count, int(stamps[done]), int(stamps[end - 1]))
        if storage.chunk.bio.tell() > MCAP_CHUNK_BYTES:
            storage.close_chunk()
        e, done = stop, end


def _block_records(block: np.ndarray, stamps: np.ndarray, done: int, end: int,
                   extras: Sequence[Tuple[int, Any, bytes]], connections: Sequence[Any],
                   offsets: Sequence[int]) -> Tuple[List[Any], Dict[int, List[Any]],
                                                    Dict[int, int]]:
    # The records of steps [done, end) (rows of block) with the slow topics' records
    # after their steps; each channel's (log time, offset) index and record count.
    stride = block.shape[1]
    data, index, count = [], {}, {}
    # Extra bytes before each step of [done, end): the slow records.
    shift = np.zeros(end - done, dtype=np.uint64)
    prev, pos = done, 0
    for j, conn, msg in extras:
        data.append(block[prev:j + 1].data)
        pos += (j + 1 - prev) * stride
        prev = j + 1
        ts = int(stamps[j])
        rec = _message_record(conn.id, ts, msg)
        index.setdefault(conn.id, []).append((ts, pos))
        count[conn.id] = count.get(conn.id, 0) + 1
        data.append(rec)
        pos += len(rec)
        shift[j + 1 - done:] += np.uint64(len(rec))
    data.append(block[prev:end].data)
    steps = np.arange(end - done, dtype=np.uint64) * np.uint64(stride) + shift
    times = stamps[done:end].astype(np.uint64)
    for conn, off in zip(connections, offsets):
        index.setdefault(conn.id, []).append(np.stack([times, steps + np.uint64(off)], axis=1))
        count[conn.id] = count.get(conn.id, 0) + end - done
    return data, index, count


def fast_rosbags_backend(typestore: Any) -> Backend:
    """
    Return :func:`~corexy_sim.ros.messages.rosbags_backend`'s messages, made faster.

    The same default-valued rosbags messages, from a constructor per type
    worked out once (the markers build about ten messages 30 times a simulated
    second; walking the type definitions each time was most of the bag's cost).

    :param typestore: e.g. ``rosbags.typesys.get_typestore(Stores.ROS2_JAZZY)``
    """
    makers: Dict[str, Callable[[], Any]] = {}

    def maker(name: str) -> Callable[[], Any]:
        made = makers.get(name)
        if made is None:
            made = makers[name] = _constructor(typestore, name, maker)
        return made

    def new(name: str) -> Any:
        return maker(name)()

    return Backend(new, lambda n: np.zeros(n, dtype=np.float64))


def _constructor(typestore: Any, name: str, maker) -> Callable[[], Any]:
    # The field values of messages._rosbags_default, as a list of factories.
    cls = typestore.types[name]
    _, fielddefs = typestore.fielddefs[name]
    consts, makes = {}, []
    for field, (kind, spec) in fielddefs:
        kind = int(kind)
        if kind == 1:  # BASE: immutable
            consts[field] = _BASE_DEFAULTS.get(spec[0], 0)
        elif kind == 2:  # NAME: a nested message
            makes.append((field, (lambda sub: lambda: maker(sub)())(spec)))
        else:  # ARRAY (3) or SEQUENCE (4)
            (sub_kind, sub_spec), length = spec
            size = length if kind == 3 else 0
            if int(sub_kind) == 1 and sub_spec[0] not in ('string', 'bool'):
                dtype = _NUMPY_TYPES[sub_spec[0]]
                makes.append((field, (lambda n, d: lambda: np.zeros(n, dtype=d))(size, dtype)))
            elif int(sub_kind) == 1:
                fill = _BASE_DEFAULTS[sub_spec[0]]
                makes.append((field, (lambda n, v: lambda: [v] * n)(size, fill)))
            else:
                makes.append((field, (lambda n, sub: lambda: [maker(sub)() for _ in range(n)])(
                    size, sub_spec)))

    def construct() -> Any:
        values = dict(consts)
        for field, make in makes:
            values[field] = make()
        return cls(**values)
    return construct


def _message_record(channel: int, stamp: int, data: bytes) -> bytes:
    # An MCAP Message record, log and publish time the stamp, sequence 0 (as rosbags).
    return (b'\x05' + (MCAP_MESSAGE_HEAD - 9 + len(data)).to_bytes(8, 'little')
            + channel.to_bytes(2, 'little') + b'\x00' * 4 + stamp.to_bytes(8, 'little') * 2
            + bytes(data))


def _records(connections: Sequence[Any], stamps: np.ndarray,
             rows: Sequence[np.ndarray]) -> Tuple[np.ndarray, List[int]]:
    # Row j: step j's MCAP Message records, one per connection; and where each starts.
    n = len(stamps)
    head, starts = _record_heads(connections, [r.shape[1] for r in rows])
    block = np.empty((n, starts[-1]), dtype=np.uint8)
    block[:] = head
    le = stamps.astype('<u8').view(np.uint8).reshape(n, 8)
    for data, off in zip(rows, starts):
        for at in (MCAP_LOG_TIME_AT, MCAP_PUBLISH_TIME_AT):
            block[:, off + at:off + at + 8] = le
        block[:, off + MCAP_MESSAGE_HEAD:off + MCAP_MESSAGE_HEAD + data.shape[1]] = data
    return block, starts[:-1]


def _record_starts(sizes: Sequence[int]) -> List[int]:
    # Where each message record of a step starts in its row, and the row's length.
    return np.cumsum([0] + [MCAP_MESSAGE_HEAD + size for size in sizes]).tolist()


def _record_heads(connections: Sequence[Any],
                  sizes: Sequence[int]) -> Tuple[np.ndarray, List[int]]:
    # One step's row with each Message record's head (stamps 0, bodies 0), and
    # _record_starts of it.
    starts = _record_starts(sizes)
    head = np.zeros(starts[-1], dtype=np.uint8)
    for conn, size, off in zip(connections, sizes, starts):
        head[off:off + MCAP_MESSAGE_HEAD] = np.frombuffer(
            _message_record(conn.id, 0, b'\x00' * size)[:MCAP_MESSAGE_HEAD], dtype=np.uint8)
    return head, starts


class StepRecords:
    """
    A step's MCAP Message records of the per-step topics, encoded for a chunk in one array.

    What :func:`_records` builds from the codecs' rows, written in place: one
    row of the template (each record's head, each codec's
    :attr:`~corexy_sim.ros.codecs.Codec.template`) copied to every step, then the
    stamps (log and publish time, each message's ``sec`` / ``nanosec``) and the
    changing values through one structured view of the whole row (no per-topic
    rows, no copy of them).  The same bytes.

    :param connections: one per topic, in a step's order (their ``id``)
    :param codecs: the topics' :class:`~corexy_sim.ros.codecs.Codec`, same order
    """

    def __init__(self, connections: Sequence[Any], codecs: Sequence[Any]):
        self.codecs = tuple(codecs)
        sizes = [c.size for c in self.codecs]
        head, starts = _record_heads(connections, sizes)
        #: Bytes of one step's records.
        self.stride = starts[-1]
        #: Where each topic's record starts in a step's row.
        self.offsets = starts[:-1]
        self.sizes = sizes
        names, formats, places = [], [], []
        self._columns: List[Tuple[str, Any]] = []   # (view field, what goes there)
        for i, (codec, off) in enumerate(zip(self.codecs, self.offsets)):
            body = off + MCAP_MESSAGE_HEAD
            head[body:body + codec.size] = np.frombuffer(codec.template, dtype=np.uint8)
            for kind, place in (('log', off + MCAP_LOG_TIME_AT),
                                ('publish', off + MCAP_PUBLISH_TIME_AT)):
                names.append(f'{kind}{i}')
                formats.append('<u8')
                places.append(place)
                self._columns.append((names[-1], 'stamp'))
            row = codec.row_dtype
            for name in row.names:
                dtype, place = row.fields[name][:2]
                names.append(f'{name}_{i}')
                formats.append(dtype)
                places.append(body + place)
                if name.startswith('sec'):
                    self._columns.append((names[-1], 'sec'))
                elif name.startswith('nanosec'):
                    self._columns.append((names[-1], 'nanosec'))
                else:
                    self._columns.append((names[-1], codec.fields[int(name[1:])]))
        self._head = head
        self._dtype = np.dtype({'names': names, 'formats': formats, 'offsets': places,
                                'itemsize': self.stride})

    def encode(self, columns: Mapping[str, np.ndarray], stamps: np.ndarray) -> np.ndarray:
        """
        Return the records of n steps, shape (n, :attr:`stride`) uint8.

        :param columns: the codecs' fields, (n,) arrays (booleans become 1.0 / 0.0)
        :param stamps: sim time of each step [ns], int64, shape (n,), within int32
            seconds (:func:`~corexy_sim.ros.codecs.stamps_ns` checks it)
        """
        n = len(stamps)
        block = np.empty((n, self.stride), dtype=np.uint8)
        block[:] = self._head
        view = block.view(self._dtype).reshape(n)
        sec, nanosec = np.divmod(stamps, 10 ** 9)
        values = {'stamp': stamps, 'sec': sec, 'nanosec': nanosec}
        for field, source in self._columns:
            view[field] = values[source] if source in values else columns[source]
        return block

    def rows(self, block: np.ndarray) -> List[np.ndarray]:
        """Return each topic's messages in ``block``, views of shape (n, size)."""
        return [block[:, off + MCAP_MESSAGE_HEAD:off + MCAP_MESSAGE_HEAD + size]
                for off, size in zip(self.offsets, self.sizes)]


class ProbedEncoder:
    """
    A fixed-layout message whose bytes depend on (t, x, y) only, as a template.

    ``make(t, x, y) -> bytes`` (e.g. the markers, serialized by rosbags) is
    called for two probe states with distinctive values; every place the probe's
    stamp (int32 sec, uint32 nanosec) or x, y (float64) appears is a slot, the
    rest is the template.  The template is then checked against ``make`` of
    other states (x == y included); if the layout is not fixed, :attr:`ok` is
    False and the caller serializes one message at a time.

    :param make: the serializer, ``make(t [s], x [m], y [m]) -> bytes``
    """

    _PROBES = ((1234567.891011121, 0.1234567890123457, -0.09876543219876543),
               (7654321.123456789, -0.3141592653589793, 0.2718281828459045))
    _CHECKS = ((0.001, 0.0, 0.0), (2.5, 0.05, 0.05), (3599.999, -0.2, 1e-9))

    def __init__(self, make: Callable[[float, float, float], bytes]):
        t, x, y = self._PROBES[0]
        self.template = bytearray(make(t, x, y))
        self.size = len(self.template)
        self.slots: Dict[str, List[int]] = {name: self._find(_pack_value(name, v))
                                            for name, v in (('stamp', _stamp_bytes(t)),
                                                            ('x', x), ('y', y))}
        for offsets in self.slots.values():
            for off in offsets:
                self.template[off:off + 8] = b'\x00' * 8
        self.ok = all(self.slots.values()) and all(
            self.encode(np.array([stamps_ns(np.array([t]))[0]]), np.array([x]),
                        np.array([y]))[0].tobytes() == bytes(make(t, x, y))
            for t, x, y in self._PROBES[1:] + self._CHECKS)

    def _find(self, needle: bytes) -> List[int]:
        found, at = [], self.template.find(needle)
        while at >= 0:
            found.append(at)
            at = self.template.find(needle, at + 1)
        return found

    def encode(self, stamps: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """
        Return m messages, shape (m, size) uint8.

        :param stamps: [ns], shape (m,)
        :param x: collar x [m], shape (m,)
        :param y: collar y [m], shape (m,)
        """
        m = len(stamps)
        rows = np.empty((m, self.size), dtype=np.uint8)
        rows[:] = np.frombuffer(bytes(self.template), dtype=np.uint8)
        sec, nsec = np.divmod(np.asarray(stamps, dtype=np.int64), 10 ** 9)
        stamp = np.empty((m, 2), dtype='<u4')
        stamp[:, 0] = sec.astype('<i4').view('<u4')
        stamp[:, 1] = nsec
        values = {'stamp': stamp.view(np.uint8).reshape(m, 8),
                  'x': np.asarray(x, dtype='<f8').view(np.uint8).reshape(m, 8),
                  'y': np.asarray(y, dtype='<f8').view(np.uint8).reshape(m, 8)}
        for name, offsets in self.slots.items():
            for off in offsets:
                rows[:, off:off + 8] = values[name]
        return rows


def _stamp_bytes(t: float) -> bytes:
    sec, nsec = divmod(int(stamps_ns(np.array([t]))[0]), 10 ** 9)
    return sec.to_bytes(4, 'little', signed=True) + nsec.to_bytes(4, 'little')


def _pack_value(name: str, value: Any) -> bytes:
    return value if name == 'stamp' else np.float64(value).astype('<f8').tobytes()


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
        self.backend = fast_rosbags_backend(self.typestore)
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
        # The markers depend on (t, x, y) only: a template, checked on probes.
        self._markers = ProbedEncoder(self._marker_bytes)
        self._records: Optional[StepRecords] = None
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

    def _marker_bytes(self, t: float, x: float, y: float) -> bytes:
        state = _XY(t, x, y)
        msg = fill_markers(self.backend, state, self.geometry, frame_id=self.frame_id)
        return bytes(self.typestore.serialize_cdr(msg, MARKERS.msg_type))

    def _write(self, name: str, msg: Any, ns: int) -> None:
        conn, msg_type = self.connections[name]
        self.writer.write(conn, ns, self.typestore.serialize_cdr(msg, msg_type))
        self.counts[conn.topic] += 1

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
        conns = [self.connections[name][0] for name in self._step_topics]
        if self._records is None:
            self._records = StepRecords(conns, [self.codecs[name] for name in self._step_topics])
        block = self._records.encode(cols, stamps)
        rows = self._records.rows(block)
        k = np.asarray(cols['step_count'], dtype=np.int64) - 1
        extras = []
        markers, markers_type = self.connections[MARKERS.name]
        diagnostics, diagnostics_type = self.connections[DIAGNOSTICS.name]
        at_markers = k % self.markers_every == 0
        marker_rows = iter(())
        if self._markers.ok:
            pick = np.flatnonzero(at_markers)
            marker_rows = iter(self._markers.encode(stamps[pick], cols['x'][pick],
                                                    cols['y'][pick]))
        for j in np.flatnonzero(at_markers | (k % self.diag_every == 0)).tolist():
            if at_markers[j]:
                if self._markers.ok:
                    data = next(marker_rows).tobytes()
                else:
                    data = self._marker_bytes(cols['t'][j].item(), cols['x'][j].item(),
                                              cols['y'][j].item())
                extras.append((j, markers, data))
            if k[j] % self.diag_every == 0:
                state = DeviceState(**{f: cols[f][j].item() for f in _STATE_NAMES})
                msg = fill_diagnostics(self.backend, state, self.stats, name=self.node_name,
                                       hardware_id=self.node_name)
                extras.append((j, diagnostics,
                               self.typestore.serialize_cdr(msg, diagnostics_type)))
        self.writer.write_steps(conns, stamps, rows, extras, block=block)
        for conn in conns:
            self.counts[conn.topic] += n
        for _, conn, _ in extras:
            self.counts[conn.topic] += 1


_STATE_NAMES = tuple(DeviceState.__dataclass_fields__)


class _XY(NamedTuple):
    # What fill_markers reads of a state.
    t: float
    x: float
    y: float
