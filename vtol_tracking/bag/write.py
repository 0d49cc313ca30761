"""Write rosbag2 bags (MCAP storage, metadata version 9) through rosbags, crash-tolerant.

:class:`BagWriter` is ``rosbags.rosbag2.Writer`` (which owns metadata.yaml, connections,
message definitions, RIHS01 hashes and the QoS YAML) with its MCAP storage replaced by
:class:`DurableMcapStorage`, a small subclass of rosbags' own ``McapWriter``. The subclass
changes only what a recorder that may be killed needs, keeping the file format rosbags and
rosbag2 (Jazzy) write:

* Schema and Channel records go to the data section at once (not into the pending chunk), so
  a bag cut short still declares every topic that has messages after that point.
* Each chunk is flushed to the OS as soon as it is closed; chunks close by size
  (``chunk_size``) or, via :meth:`BagWriter.flush_if_older`, by age. After SIGKILL at most the
  pending chunk (in memory) is lost; ``vtol-tracking bag repair`` rebuilds the rest.
* Chunk CRCs, the data-section CRC and the summary CRC are computed (rosbags writes 0, which
  the MCAP spec reads as "not computed"), so readers with CRC validation check the bytes and
  ``bag repair`` can tell a torn chunk from a good one.
* Messages are written in non-decreasing log time, as rosbag2 writes them. Receive times
  arrive in order; header stamps (``timestamp_source: header``) do not: topics interleave
  (the reference is published ahead, a resent sample comes late). A chunk is sorted by log time
  when it closes, and once a late message has been seen, the newest messages (those within
  ``WriterOptions.reorder_window`` of log time of the newest) stay in the pending chunk so that
  stragglers still fit in before them. The default window, 2 s, is the history the publishers
  keep at 500 Hz: a sample later than that is lost anyway. A message later than the window is
  written in its own chunk, sorted there, and counted (:attr:`BagWriter.late_messages`).
* ``ros_distro`` is ``jazzy`` in metadata.yaml and in the MCAP metadata record (rosbags
  writes ``rosbags``).
* Channels carry ``topic_type_hash`` beside ``offered_qos_profiles`` in their metadata, as
  rosbag2 Jazzy's MCAP plugin writes them.

Timestamps are ROS time in integer nanoseconds (receive time or header stamp, as chosen by
the recorder); message bytes are CDR exactly as received.
"""

from __future__ import annotations

import bisect
import os
import re
import struct
import time
import zlib
from collections import defaultdict
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Mapping, Sequence

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.rosbag2.storage_mcap import (
    Channel,
    McapWriter,
    PendingChunk,
    Schema,
    write_channel,
    write_record,
    write_schema,
    write_string,
    write_uint16,
    write_uint32,
    write_uint64,
)
from rosbags.typesys import Stores, get_typestore

from ..errors import BagWriteError

#: rosbag2's bag format version written (Jazzy writes 9).
BAG_VERSION = 9
#: metadata ``ros_distro``: rosbag2 writes $ROS_DISTRO; every definition here is Jazzy's
#: (rosbags would write 'rosbags').
ROS_DISTRO = 'jazzy'
_DISTRO_LINE = re.compile(r'^(\s*ros_distro:) rosbags$', re.M)
COMPRESSIONS = ('none', 'zstd')
#: Chunk size of rosbag2's MCAP writer (mcap::McapWriterOptions default, 768 KiB).
DEFAULT_CHUNK_SIZE = 768 * 1024
#: Longest span of log time (s) held back in memory to write late messages in order.
DEFAULT_REORDER_WINDOW = 2.0


def _with_distro(metadata_yaml: str) -> str:
    """rosbags' metadata YAML with ``ros_distro: jazzy`` in place of ``rosbags``."""
    return _DISTRO_LINE.sub(rf'\1 {ROS_DISTRO}', metadata_yaml, count=1)


_typestore = None


def jazzy_typestore():
    """rosbags' ROS 2 Jazzy typestore (message definitions and RIHS01 hashes); cached."""
    global _typestore
    if _typestore is None:
        _typestore = get_typestore(Stores.ROS2_JAZZY)
    return _typestore


@dataclass(frozen=True)
class WriterOptions:
    """How the MCAP file is laid out.

    compression: 'zstd' (chunk compression; ros2 bag, Foxglove and PlotJuggler read it) or
    'none' (rosbag2's default). chunk_size: bytes of uncompressed messages per chunk.
    fsync: also fsync each chunk (power-loss safety; SIGKILL safety needs only the flush).
    reorder_window: longest span of log time (s) the writer holds back to put late messages
    in log-time order (see the module docstring); 0 = sort within each chunk only.
    """

    compression: str = 'zstd'
    chunk_size: int = DEFAULT_CHUNK_SIZE
    fsync: bool = False
    reorder_window: float = DEFAULT_REORDER_WINDOW

    def __post_init__(self):
        if self.compression not in COMPRESSIONS:
            raise ValueError(
                f'compression must be one of {COMPRESSIONS}, got {self.compression!r}'
            )
        if not 1024 <= int(self.chunk_size) <= 1 << 30:
            raise ValueError(f'chunk_size must be 1 KiB .. 1 GiB, got {self.chunk_size}')
        if not 0.0 <= self.reorder_window <= 3600.0:
            raise ValueError(f'reorder_window must be 0 .. 3600 s, got {self.reorder_window}')


# --- stamps in CDR bytes ------------------------------------------------------------------------
_STAMP_LE = struct.Struct('<iI').unpack_from
_STAMP_BE = struct.Struct('>iI').unpack_from


def header_stamp_ns(data) -> int:
    """Stamp (ns) of CDR bytes whose first field is a builtin_interfaces/Time (a Header's stamp).

    After the 4-byte encapsulation header (byte 1: 1 = little endian) come int32 sec, uint32 ns.
    """
    sec, nsec = (_STAMP_LE if data[1] & 1 else _STAMP_BE)(data, 4)
    return sec * 1_000_000_000 + nsec


def starts_with_stamp(msgtype: str) -> bool:
    """True when the type's first field is std_msgs/Header or builtin_interfaces/Time."""
    defs = jazzy_typestore().fielddefs.get(msgtype)
    if not defs or not defs[1]:
        return False
    first = defs[1][0][1]
    return first[1] in ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time')


# --- QoS -----------------------------------------------------------------------------------------
_INFINITE_NS = (1 << 63) - 1


def _qos_time(duration) -> QosTime:
    """rclpy Duration / int ns / None -> rosbags QosTime (rmw's infinite stays INT64_MAX ns)."""
    ns = _INFINITE_NS if duration is None else int(getattr(duration, 'nanoseconds', duration))
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def qos_from_rclpy(profile) -> Qos:
    """An rclpy ``QoSProfile`` (e.g. a publisher's offered profile from the graph) -> rosbags Qos.

    The rmw enums and rosbags' enums share their integer values (SYSTEM_DEFAULT=0, ...).
    Duck-typed so this module does not import rclpy.
    """
    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def make_qos(reliable: bool = True, transient_local: bool = False, depth: int = 10) -> Qos:
    """A plain keep-last Qos (for bags written without a ROS graph, e.g. tests and repair)."""
    inf = _qos_time(None)
    return Qos(
        QosHistory.KEEP_LAST,
        depth,
        QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        inf,
        inf,
        QosLiveliness.AUTOMATIC,
        inf,
        False,
    )


# --- storage ------------------------------------------------------------------------------------
class _CrcFile:
    """Write-through wrapper that keeps the running CRC32 and the CRC before every record.

    rosbags writes each top-level record's opcode with a 1-byte ``write``; remembering the CRC
    at those offsets gives the data-section CRC (all bytes before DataEnd) after the fact.
    """

    def __init__(self, raw, offset: int, crc: int):
        self.raw = raw
        self.offset = offset
        self.crc = crc
        self.marks: dict[int, int] = {}

    def write(self, data) -> int:
        if len(data) == 1:
            self.marks[self.offset] = self.crc
        self.crc = zlib.crc32(data, self.crc)
        self.offset += len(data)
        return self.raw.write(data)

    def tell(self) -> int:
        return self.offset

    def flush(self) -> None:
        self.raw.flush()

    def fileno(self) -> int:
        return self.raw.fileno()

    def close(self) -> None:
        self.raw.close()


class DurableMcapStorage(McapWriter):
    """rosbags' MCAP storage writer, changed only where a killed recorder needs it (see module)."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)
        self.chunk_size = DEFAULT_CHUNK_SIZE
        self.fsync = False
        self.chunk_opened = 0.0  # time.monotonic() of the pending chunk's first message
        self.chunks_written = 0
        self.bytes_flushed = 0
        self.bio.flush()
        head = self.path.read_bytes()  # magic + Header record written by rosbags
        self.bio = _CrcFile(self.bio, len(head), zlib.crc32(head))
        self.type_hashes: dict[int, str] = {}
        # log-time order (see the module docstring)
        self.reorder_ns = int(DEFAULT_REORDER_WINDOW * 1e9)
        self.max_lag_ns = 0  # worst lateness seen (ns): the newest log time minus a late one
        self.unordered = False  # the pending chunk holds a message older than an earlier one
        self.fresh = 0  # messages added since the pending chunk was last cut
        self.close_at = DEFAULT_CHUNK_SIZE  # pending bytes that close the chunk
        self.written_end = -1  # newest log time in the chunks written so far
        self.late_messages = 0  # written behind a newer message of an earlier chunk

    # Schema/Channel: straight into the data section, flushed, so a cut bag still declares them.
    def add_msgtype(self, connection) -> None:
        fmt = 'ros2msg' if connection.msgdef.format.name == 'MSG' else 'ros2idl'
        self.schemas.append(
            Schema(len(self.schemas) + 1, connection.msgtype, fmt, connection.msgdef.data)
        )
        write_schema(self.bio, self.schemas[-1])
        self._flush()

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        meta = BytesIO()
        write_string(meta, 'offered_qos_profiles')
        write_string(meta, offered_qos_profiles)
        write_string(meta, 'topic_type_hash')
        write_string(meta, connection.digest)
        self.channels.append(
            Channel(
                connection.id,
                connection.msgtype,
                connection.topic,
                connection.ext.serialization_format,
                meta.getvalue(),
            )
        )
        self.channel_stats[connection.id] = 0
        write_channel(self.bio, self.channels[-1], self.schemas)
        self._flush()

    def write(self, connection, timestamp: int, data) -> None:
        chunk = self.chunk
        if timestamp < self.message_start_time:
            self.message_start_time = timestamp
        if timestamp > self.message_end_time:
            self.message_end_time = timestamp
        elif timestamp < self.message_end_time:
            # late (header stamps of interleaved topics): sorted in when the chunk closes
            self.unordered = True
            if self.message_end_time - timestamp > self.max_lag_ns:
                self.max_lag_ns = self.message_end_time - timestamp
        self.channel_stats[connection.id] += 1
        if timestamp < chunk.message_start_time:
            chunk.message_start_time = timestamp
        if timestamp > chunk.message_end_time:
            chunk.message_end_time = timestamp
        bio = chunk.bio
        pos = bio.tell()
        if not pos:
            self.chunk_opened = time.monotonic()
        chunk.msgs[connection.id].append((timestamp, pos))
        # Message record: opcode, length, channel id, sequence, log time, publish time, data.
        bio.write(_MSG_HEAD.pack(0x05, 22 + len(data), connection.id, 0, timestamp, timestamp))
        bio.write(data)
        self.fresh += 1
        if bio.tell() >= self.close_at:
            self.close_chunk(final=False)

    def hold_ns(self) -> int:
        """Log time (ns) held back at the newest end of a chunk cut before the end: none while
        every message has come in order, the whole reorder window once one came late."""
        return self.reorder_ns if self.max_lag_ns else 0

    def close_chunk(self, final: bool = True) -> None:
        """Write the pending chunk (with CRC) and its message indexes, then flush to the OS.

        In log-time order: an unordered chunk is sorted first. Unless ``final`` (or nothing
        arrived since the last cut), the messages within :meth:`hold_ns` of the newest one stay
        pending, so that late ones still go in before them.
        """
        if not self.chunk.bio.tell():
            return
        hold = 0 if final or not self.fresh else self.hold_ns()
        if self.unordered or hold:
            chunk, rest = self._split(hold)
        else:
            chunk, rest = self.chunk, None
        if chunk is not None:
            self._write_chunk(chunk)
        self.chunk = rest or PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
        self.unordered = False  # what stays pending is sorted
        self.fresh = 0
        self.close_at = self.chunk.bio.tell() + self.chunk_size
        if rest is not None:
            self.chunk_opened = time.monotonic()

    def _split(self, hold: int):
        """The pending chunk sorted by log time (stable) and cut ``hold`` ns before its newest
        message: (chunk to write or None, chunk that stays pending or None)."""
        src = self.chunk.bio.getbuffer()
        entries = sorted(
            (ts, off, cid) for cid, msgs in self.chunk.msgs.items() for ts, off in msgs
        )
        cut = len(entries)
        if hold:
            limit = entries[-1][0] - hold
            cut = bisect.bisect_right(entries, (limit, 1 << 64))
            if cut == 0 and len(src) >= max(_MAX_HELD, 32 * self.chunk_size):
                cut = len(entries)  # log time hardly advances: write rather than grow
        parts = []
        for lo, hi in ((0, cut), (cut, len(entries))):
            if lo == hi:
                parts.append(None)
                continue
            bio = BytesIO()
            msgs: dict = defaultdict(list)
            for ts, off, cid in entries[lo:hi]:
                (n,) = _U64.unpack_from(src, off + 1)
                msgs[cid].append((ts, bio.tell()))
                bio.write(src[off : off + 9 + n])
            parts.append(PendingChunk(entries[lo][0], entries[hi - 1][0], bio, msgs))
        del src
        return parts[0], parts[1]

    def _write_chunk(self, chunk: PendingChunk) -> None:
        if chunk.message_start_time < self.written_end:
            self.late_messages += sum(
                1 for msgs in chunk.msgs.values() for ts, _ in msgs if ts < self.written_end
            )
        self.written_end = max(self.written_end, chunk.message_end_time)
        raw = chunk.bio.getbuffer()
        crc = zlib.crc32(raw)
        compressed = self.compressor(raw)
        rec = BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, len(raw))
        write_uint32(rec, crc)
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        rec.write(compressed)
        del raw
        chunk_start = self.bio.tell()
        write_record(self.bio, 0x06, rec)
        chunk_end = self.bio.tell()

        offsets: list[tuple[int, int]] = []
        for cid, msgs in chunk.msgs.items():
            offsets.append((cid, self.bio.tell()))
            rec = BytesIO()
            write_uint16(rec, cid)
            write_uint32(rec, len(msgs) * 16)
            for ts, offset in msgs:
                rec.write(_U64X2.pack(ts, offset))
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
        write_uint64(rec, chunk.bio.tell())
        self.chunks.append(rec)
        self.chunks_written += 1
        self._flush()

    def pending_bytes(self) -> int:
        return self.chunk.bio.tell()

    def _flush(self) -> None:
        self.bio.flush()
        if self.fsync:
            os.fsync(self.bio.fileno())
        self.bytes_flushed = self.bio.offset

    def close(self, version: int, metadata: str) -> None:
        """rosbags' summary + footer, then the data-section and summary CRCs patched in."""
        bio = self.bio
        super().close(version, _with_distro(metadata))
        _patch_crcs(self.path, bio.marks)


_MSG_HEAD = struct.Struct('<BQHIQQ')
_U64X2 = struct.Struct('<QQ')
_U64 = struct.Struct('<Q')
#: Pending bytes beyond which a chunk is written even if all of it is within the hold window.
_MAX_HELD = 32 << 20
_FOOTER = struct.Struct('<BQQQI')  # opcode, length, summary_start, summary_offset_start, crc
_DATA_END_LEN = 1 + 8 + 4


def _patch_crcs(path: Path, marks: Mapping[int, int]) -> None:
    """Fill DataEnd.data_section_crc and Footer.summary_crc of a finished MCAP file in place."""
    with open(path, 'r+b') as f:
        size = f.seek(0, os.SEEK_END)
        f.seek(size - 8 - _FOOTER.size)
        op, _, summary_start, _, _ = _FOOTER.unpack(f.read(_FOOTER.size))
        if op != 0x02 or not summary_start:
            return
        data_end = summary_start - _DATA_END_LEN
        if data_end in marks:
            f.seek(data_end + 9)
            f.write(struct.pack('<I', marks[data_end]))
        f.seek(summary_start)
        summary = f.read(size - 8 - 4 - summary_start)  # through Footer.summary_offset_start
        f.seek(size - 8 - 4)
        f.write(struct.pack('<I', zlib.crc32(summary)))
        f.flush()
        os.fsync(f.fileno())


class _Rosbag2Writer(Writer):
    STORAGE_PLUGINS = {StoragePlugin.MCAP: DurableMcapStorage}


@dataclass
class TopicCount:
    """Messages written per topic (for the recorder's status and the final report)."""

    topic: str
    msgtype: str
    count: int = 0


class BagWriter:
    """A rosbag2 bag directory (metadata.yaml + one MCAP file) being written.

    Use as a context manager or call :meth:`close` (which writes the MCAP summary and footer and
    metadata.yaml). ``path`` must not exist yet. ``custom_data`` (str -> str) lands in
    metadata.yaml's ``custom_data``.
    """

    def __init__(
        self,
        path,
        options: WriterOptions | None = None,
        custom_data: Mapping[str, str] | None = None,
        typestore=None,
    ):
        self.path = Path(path)
        self.options = options or WriterOptions()
        self.typestore = typestore or jazzy_typestore()
        if self.path.exists():
            raise BagWriteError(
                f'{self.path} exists already; give a new output directory '
                '(bags are never overwritten)'
            )
        self._w = _Rosbag2Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        if self.options.compression == 'zstd':
            self._w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for k, v in (custom_data or {}).items():
            self._w.set_custom_data(str(k), str(v))
        self._w.open()
        self.storage: DurableMcapStorage = self._w.storage  # type: ignore[assignment]
        self.storage.chunk_size = int(self.options.chunk_size)
        self.storage.close_at = self.storage.chunk_size
        self.storage.fsync = bool(self.options.fsync)
        self.storage.reorder_ns = int(round(self.options.reorder_window * 1e9))
        self._late = 0
        self._ours: set = set()  # id() of the connections add_topic returned
        self.closed = False

    @property
    def mcap_path(self) -> Path:
        return (
            self.storage.path if self.storage is not None else self.path / f'{self.path.name}.mcap'
        )

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        offered_qos: Sequence[Qos] = (),
        msgdef: str | None = None,
        rihs01: str | None = None,
    ):
        """Declare a topic; returns the connection to :meth:`write` to.

        The message definition (ros2msg text) and RIHS01 hash come from the Jazzy typestore
        unless given (repair passes what the damaged file declared).
        """
        if msgdef is None or rihs01 is None:
            if msgtype not in self.typestore.fielddefs:
                raise BagWriteError(
                    f'message type {msgtype!r} (topic {topic}) is not in the ROS 2 Jazzy '
                    'typestore; pass its msgdef and rihs01'
                )
        c = self._w.add_connection(
            topic,
            msgtype,
            typestore=self.typestore,
            msgdef=msgdef,
            rihs01=rihs01,
            serialization_format='cdr',
            offered_qos_profiles=list(offered_qos),
        )
        self._ours.add(id(c))
        return c

    def write(self, connection, timestamp_ns: int, data) -> None:
        """Append one serialized (CDR) message stamped ``timestamp_ns`` (ROS time, ns)."""
        # what rosbags' Writer.write does, with the connection known by identity (rosbags
        # compares it with every connection field by field: most of a message's cost)
        st = self.storage
        if self.closed or st is None or id(connection) not in self._ours:
            self._w.write(connection, timestamp_ns, data)  # rosbags' checks and errors
            return
        st.write(connection, timestamp_ns, data)
        w = self._w
        w.counts[connection.id] += 1
        if timestamp_ns < w.min_timestamp:
            w.min_timestamp = timestamp_ns
        if timestamp_ns > w.max_timestamp:
            w.max_timestamp = timestamp_ns

    def flush_if_older(self, seconds: float) -> bool:
        """Close the pending chunk if its first message is older than ``seconds`` (wall clock).

        The newest messages may stay pending to keep log-time order (see the module docstring);
        they are written at the next call if nothing newer has come meanwhile.
        """
        st = self.storage
        if st is not None and st.pending_bytes() and time.monotonic() - st.chunk_opened >= seconds:
            st.close_chunk(final=False)
            return True
        return False

    @property
    def late_messages(self) -> int:
        """Messages written behind a newer one of an earlier chunk: they arrived later than the
        reorder window allowed (0 when every message is in log-time order)."""
        return self.storage.late_messages if self.storage is not None else self._late

    def counts(self) -> list[TopicCount]:
        return [TopicCount(c.topic, c.msgtype, self._w.counts[c.id]) for c in self._w.connections]

    @property
    def message_count(self) -> int:
        return sum(self._w.counts.values())

    @property
    def bytes_written(self) -> int:
        """Bytes handed to the OS so far (the pending chunk is not counted)."""
        st = self.storage
        return st.bytes_flushed if st is not None else self.mcap_path.stat().st_size

    def close(self) -> None:
        """Finish the bag: last chunk, MCAP summary and footer, metadata.yaml (idempotent)."""
        if self.closed:
            return
        self.closed = True
        st = self.storage
        self._w.close()
        self._late = st.late_messages
        self.storage = None  # type: ignore[assignment]
        meta = self._w.metapath
        tmp = meta.with_suffix('.yaml.tmp')
        tmp.write_text(_with_distro(meta.read_text()))
        os.replace(tmp, meta)

    def abort(self) -> None:
        """Close the file without summary or metadata.yaml (what a crash leaves; for tests)."""
        if not self.closed:
            self.closed = True
            self._w.abort()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


__all__ = [
    'header_stamp_ns',
    'starts_with_stamp',
    'BagWriter',
    'BagWriteError',
    'WriterOptions',
    'DurableMcapStorage',
    'qos_from_rclpy',
    'make_qos',
    'jazzy_typestore',
    'BAG_VERSION',
]
