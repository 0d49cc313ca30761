"""Rebuild a bag whose recorder was killed: MCAP summary, footer and metadata.yaml.

A recorder killed with SIGKILL (or a power cut) leaves an MCAP file without Summary and
Footer and no metadata.yaml: rosbag2 readers refuse it. :func:`scan` reads such a file
sequentially (like ``mcap recover``), keeping every complete record, checking chunk CRCs,
and salvaging the messages of a chunk that was being written when the process died.
:func:`repair` writes the recovered messages into a fresh bag through
:class:`~vtol_tracking.bag.write.BagWriter`, in log-time order, and swaps it in, so the
result is an ordinary finalized rosbag2 bag. A finalized bag whose messages are out of
log-time order (written by an older recorder with header stamps) is rewritten in order too.

Records are read with the mcap library (``StreamReader``, ``breakup_chunk`` with CRC
validation, ``Chunk.read``). Hand code is left only for what the library cannot do: find
where a torn or unreadable record starts (to report it and read on after it), and decode the
complete blocks of a chunk cut short by the end of the file.

What cannot come back: the chunk the recorder still held in memory (at most ``chunk_size``
bytes or ``flush_interval`` seconds of data) and the trailing bytes of a torn record. The
:class:`RepairReport` says how many bytes were cut and what was salvaged.
"""

from __future__ import annotations

import os
import shutil
import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import yaml
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.rosbag2.metadata import parse_qos

from ..errors import RepairError
from .write import BagWriter, WriterOptions, jazzy_typestore

MAGIC = b'\x89MCAP0\r\n'
_KNOWN_OPS = set(range(0x01, 0x10))
_U64 = struct.Struct('<Q')


@dataclass
class ScannedChannel:
    id: int
    schema_id: int
    topic: str
    encoding: str
    metadata: dict


@dataclass
class ScannedSchema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class ScanResult:
    """What a sequential read of an MCAP file found.

    messages: (channel id, log time ns, publish time ns, data) in file order.
    good_bytes: the file's length up to the end of the last complete record.
    """

    path: Path
    size: int
    schemas: dict[int, ScannedSchema] = field(default_factory=dict)
    channels: dict[int, ScannedChannel] = field(default_factory=dict)
    messages: list[tuple[int, int, int, bytes]] = field(default_factory=list)
    chunks: int = 0
    good_bytes: int = 0
    finalized: bool = False  # DataEnd and Footer present
    torn_record: str | None = None  # description of the record cut by the end of file
    salvaged: int = 0  # messages recovered from a torn chunk
    bad_chunks: int = 0  # complete chunks whose CRC or decompression failed
    problems: list[str] = field(default_factory=list)
    rosbag2_metadata: str | None = None
    compressions: set = field(default_factory=set)

    @property
    def lost_bytes(self) -> int:
        return self.size - self.good_bytes

    @property
    def out_of_order(self) -> int:
        """Messages whose log time is earlier than that of a message before them in the file
        (what mcap tools warn about; rosbag2 writes none)."""
        n, newest = 0, -1
        for m in self.messages:
            if m[1] < newest:
                n += 1
            else:
                newest = m[1]
        return n


def _zstd():
    """The zstd module rosbags uses (compression.zstd on 3.14+, backports.zstd before)."""
    from rosbags.rosbag2.storage_mcap import zstd

    return zstd


def _decompress_partial(data: bytes, compression: str) -> bytes:
    """As much of a truncated compressed stream as decodes (zstd: whole blocks of <= 128 KiB;
    lz4 frames: whole blocks). The mcap library decompresses whole chunks only."""
    if compression == '':
        return data
    try:
        if compression == 'zstd':
            return _zstd().ZstdDecompressor().decompress(data)
        if compression == 'lz4':
            import lz4.frame

            return lz4.frame.LZ4FrameDecompressor().decompress(data)
    except Exception:  # noqa: BLE001 - a torn stream may fail anywhere: nothing to salvage
        return b''
    return b''


class _Scanner:
    def __init__(self, path: Path):
        self.res = ScanResult(path=path, size=path.stat().st_size)

    def record(self, rec, offset: int) -> None:
        r = self.res
        if isinstance(rec, Message):
            r.messages.append((rec.channel_id, rec.log_time, rec.publish_time, bytes(rec.data)))
        elif isinstance(rec, Chunk):
            self.chunk(rec, offset)
        elif isinstance(rec, Schema):
            r.schemas[rec.id] = ScannedSchema(rec.id, rec.name, rec.encoding, bytes(rec.data))
        elif isinstance(rec, Channel):
            r.channels[rec.id] = ScannedChannel(
                rec.id, rec.schema_id, rec.topic, rec.message_encoding, dict(rec.metadata)
            )
        elif isinstance(rec, Metadata):
            if rec.name == 'rosbag2':
                r.rosbag2_metadata = rec.metadata.get('serialized_metadata')
        elif isinstance(rec, Footer):
            r.finalized = True

    def chunk(self, chunk: Chunk, offset: int) -> None:
        r = self.res
        r.compressions.add(chunk.compression)
        try:
            inner = breakup_chunk(chunk, validate_crc=True)
        except Exception as exc:  # noqa: BLE001 - CRC mismatch, bad compression: skip it
            r.bad_chunks += 1
            r.problems.append(f'chunk at byte {offset}: {exc}; its messages are skipped')
            return
        for rec in inner:
            self.record(rec, offset)
        r.chunks += 1

    def salvage(self, body: bytes) -> int:
        """Messages of a chunk record cut by the end of the file (hand code: the library reads
        only whole chunks). ``body`` is what the file holds after the record's opcode+length."""
        try:
            chunk = Chunk.read(ReadDataStream(BytesIO(body)))  # its data is cut short
        except Exception:  # noqa: BLE001 - not even the chunk header: nothing to salvage
            return 0
        self.res.compressions.add(chunk.compression)
        raw = _decompress_partial(chunk.data, chunk.compression)
        before = len(self.res.messages)
        try:  # the records that are whole, up to the cut
            for rec in StreamReader(BytesIO(raw), skip_magic=True).records:
                self.record(rec, 0)
        except Exception:  # noqa: BLE001 - the cut: stop there
            pass
        return len(self.res.messages) - before

    def run(self) -> ScanResult:
        r = self.res
        if r.size < 8:
            raise RepairError(
                f'{r.path} is {r.size} bytes long: not even an MCAP magic; nothing to recover'
            )
        with open(r.path, 'rb') as f:
            magic = f.read(8)
            if magic != MAGIC:
                raise RepairError(f'{r.path} is not an MCAP file (bad magic {magic!r})')
            self._run(f)
        return r

    def _run(self, f) -> None:
        r = self.res
        pos = r.good_bytes = 8
        while pos < r.size:
            f.seek(pos)
            reader = StreamReader(f, skip_magic=True, emit_chunks=True, record_size_limit=r.size)
            try:
                for rec in reader.records:
                    start, pos = pos, f.tell()
                    self.record(rec, start)
                    r.good_bytes = pos
            except Exception as exc:  # noqa: BLE001 - a torn or unreadable record at pos
                if r.finalized:
                    break  # the footer is read: only its closing magic is damaged
                f.seek(pos)
                head = f.read(9)
                if not head:
                    break  # the file ends on a record boundary (a killed recorder)
                if len(head) < 9:
                    r.torn_record = f'record header cut at byte {pos}'
                    break
                op, (length,) = head[0], _U64.unpack_from(head, 1)
                if op not in _KNOWN_OPS:
                    r.torn_record = (
                        f'unknown opcode 0x{op:02x} at byte {pos} (garbage from here on)'
                    )
                    break
                end = pos + 9 + length
                if end > r.size:
                    if op == 0x06:
                        r.salvaged = self.salvage(f.read(r.size - pos - 9))
                        r.torn_record = (
                            f'chunk at byte {pos} cut after {r.size - pos} of {9 + length} '
                            f'bytes; {r.salvaged} messages salvaged from it'
                        )
                    else:
                        r.torn_record = (
                            f'record 0x{op:02x} at byte {pos} cut after {r.size - pos} '
                            f'of {9 + length} bytes'
                        )
                    break
                # complete but unreadable: say so, read on after it
                r.problems.append(f'record 0x{op:02x} at byte {pos}: {exc}')
                pos = r.good_bytes = end
            else:  # the footer and its closing magic
                r.good_bytes = f.tell()
                break


def scan(path) -> ScanResult:
    """Read an MCAP file sequentially, tolerating a missing summary and a torn tail."""
    return _Scanner(Path(path)).run()


@dataclass(frozen=True)
class RepairReport:
    """Outcome of :func:`repair` (printed by ``vtol-tracking bag repair``)."""

    bag: Path
    mcap: Path
    was_finalized: bool
    had_metadata: bool
    messages: int
    per_topic: dict
    start_ns: int | None
    end_ns: int | None
    lost_bytes: int
    torn_record: str | None
    salvaged: int
    bad_chunks: int
    problems: tuple
    backup: Path | None
    changed: bool
    out_of_order: int = 0  # messages the file held out of log-time order (rewritten in order)

    def text(self) -> str:
        lines = [f'bag      : {self.bag}', f'file     : {self.mcap.name}']
        if not self.changed:
            lines.append('state    : finalized and metadata.yaml present - nothing to repair')
        else:
            if not self.was_finalized:
                state = 'unfinalized (no summary/footer): index and metadata rebuilt'
            elif self.had_metadata:
                state = 'finalized, rewritten'
            else:
                state = 'finalized, metadata.yaml rebuilt'
            lines.append(f'state    : {state}')
        lines.append(f'messages : {self.messages} recovered')
        if self.out_of_order:
            lines.append(
                f'order    : {self.out_of_order} messages were out of log-time order'
                + ('; written in order' if self.changed else '')
            )
        for topic, n in sorted(self.per_topic.items()):
            lines.append(f'  {n:8d}  {topic}')
        if self.start_ns is not None:
            lines.append(
                f'span     : {self.start_ns * 1e-9:.6f} .. {self.end_ns * 1e-9:.6f} s '
                f'({(self.end_ns - self.start_ns) * 1e-9:.3f} s)'
            )
        lost = []
        if self.lost_bytes:
            lost.append(f'{self.lost_bytes} trailing bytes cut ({self.torn_record})')
        if self.bad_chunks:
            lost.append(f'{self.bad_chunks} damaged chunk(s) skipped')
        if not self.was_finalized:
            lost.append(
                'messages the recorder still held in memory (its pending chunk) were never '
                'written; how many is not knowable from the file'
            )
        lines.append('lost     : ' + ('; '.join(lost) if lost else 'nothing'))
        for p in self.problems:
            lines.append(f'problem  : {p}')
        if self.backup:
            lines.append(f'original : kept as {self.backup}')
        return '\n'.join(lines)

    def as_dict(self) -> dict:
        return {
            'bag': str(self.bag),
            'mcap': str(self.mcap),
            'was_finalized': self.was_finalized,
            'had_metadata': self.had_metadata,
            'changed': self.changed,
            'messages': self.messages,
            'per_topic': dict(self.per_topic),
            'start_ns': self.start_ns,
            'end_ns': self.end_ns,
            'lost_bytes': self.lost_bytes,
            'torn_record': self.torn_record,
            'salvaged': self.salvaged,
            'bad_chunks': self.bad_chunks,
            'problems': list(self.problems),
            'backup': str(self.backup) if self.backup else None,
            'out_of_order': self.out_of_order,
        }


def _find_mcap(bag: Path) -> Path:
    if bag.is_file():
        raise RepairError(
            f'{bag} is a file; give the bag directory (the one that holds the .mcap)'
        )
    if not bag.is_dir():
        raise RepairError(f'{bag} does not exist')
    files = sorted(p for p in bag.iterdir() if p.suffix == '.mcap')
    if not files:
        raise RepairError(f'{bag} holds no .mcap file')
    if len(files) > 1:
        raise RepairError(
            f'{bag} holds {len(files)} .mcap files ({", ".join(p.name for p in files)}); '
            'split bags are not supported by repair'
        )
    return files[0]


def repair(
    bag, *, keep_original: bool = False, force: bool = False, options: WriterOptions | None = None
) -> RepairReport:
    """Make ``bag`` (a rosbag2 directory) readable again; see the module docstring.

    A finalized file with a metadata.yaml whose messages are in log-time order is left alone
    unless ``force``. The rewritten file holds the messages sorted by log time (stable), the
    original metadata's ``custom_data`` (from metadata.yaml, else from the file's embedded
    rosbag2 record) plus ``vtol_tracking.repaired_from``. ``keep_original`` keeps the damaged
    file as ``<name>.mcap.orig``.
    """
    bag = Path(bag)
    src = _find_mcap(bag)
    meta_path = bag / 'metadata.yaml'
    had_meta = meta_path.exists()
    res = scan(src)
    per_topic: dict[str, int] = {}
    for cid, *_ in res.messages:
        ch = res.channels.get(cid)
        key = ch.topic if ch else f'<unknown channel {cid}>'
        per_topic[key] = per_topic.get(key, 0) + 1
    stamps = [m[1] for m in res.messages]
    common = dict(
        bag=bag,
        mcap=src,
        was_finalized=res.finalized,
        had_metadata=had_meta,
        messages=len(res.messages),
        per_topic=per_topic,
        start_ns=min(stamps) if stamps else None,
        end_ns=max(stamps) if stamps else None,
        lost_bytes=res.lost_bytes,
        torn_record=res.torn_record,
        salvaged=res.salvaged,
        bad_chunks=res.bad_chunks,
        problems=tuple(res.problems),
        out_of_order=res.out_of_order,
    )
    if res.finalized and had_meta and not force and not res.problems and not res.out_of_order:
        return RepairReport(**common, backup=None, changed=False)

    orphans = {cid for cid, *_ in res.messages if cid not in res.channels}
    problems = list(res.problems)
    if orphans:
        problems.append(
            f'{sum(1 for m in res.messages if m[0] in orphans)} messages on undeclared '
            f'channels {sorted(orphans)} dropped'
        )
    tmp = bag / '.repair'
    if tmp.exists():
        shutil.rmtree(tmp)
    opts = options or _options_like(res)
    ts = jazzy_typestore()
    custom = _custom_data(meta_path if had_meta else None, res.rosbag2_metadata)
    custom.update(
        {
            'vtol_tracking.repaired_from': src.name,
            'vtol_tracking.repair_lost_bytes': str(res.lost_bytes),
        }
    )
    with BagWriter(tmp, opts, custom) as w:
        conns = {}
        for cid, ch in sorted(res.channels.items()):
            sc = res.schemas.get(ch.schema_id)
            msgtype = sc.name if sc else None
            if msgtype is None:
                problems.append(
                    f'channel {ch.topic}: schema {ch.schema_id} missing; topic dropped'
                )
                continue
            msgdef = sc.data.decode() if sc and sc.data else None
            digest = ch.metadata.get('topic_type_hash') or None
            if msgdef is None or digest is None:
                if msgtype in ts.fielddefs:
                    msgdef, _ = (
                        ts.generate_msgdef(msgtype, ros_version=2)
                        if msgdef is None
                        else (msgdef, None)
                    )
                    digest = digest or ts.hash_rihs01(msgtype)
                else:
                    problems.append(
                        f'channel {ch.topic}: type {msgtype} unknown and not self-described; '
                        'dropped'
                    )
                    continue
            try:
                qos = parse_qos(ch.metadata.get('offered_qos_profiles', '') or [])
            except Exception:  # noqa: BLE001 - unreadable QoS: keep the data
                qos = []
            conns[cid] = w.add_topic(ch.topic, msgtype, qos, msgdef=msgdef, rihs01=digest)
        for cid, log, _pub, data in sorted(res.messages, key=lambda m: m[1]):
            c = conns.get(cid)
            if c is not None:
                w.write(c, log, data)
    new_mcap = tmp / f'{tmp.name}.mcap'
    backup = None
    if keep_original:
        backup = src.with_name(src.name + '.orig')
        os.replace(src, backup)
    final = src
    os.replace(new_mcap, final)
    meta = (tmp / 'metadata.yaml').read_text().replace(f'{tmp.name}.mcap', final.name)
    (bag / 'metadata.yaml.tmp').write_text(meta)
    os.replace(bag / 'metadata.yaml.tmp', meta_path)
    shutil.rmtree(tmp)
    common['problems'] = tuple(problems)
    common['mcap'] = final
    return RepairReport(**common, backup=backup, changed=True)


def _custom_data(meta_path: Path | None, embedded: str | None) -> dict:
    """custom_data of the original bag: its metadata.yaml, else the MCAP's rosbag2 record."""
    for text in (meta_path.read_text() if meta_path else None, embedded):
        if not text:
            continue
        try:
            doc = yaml.safe_load(text) or {}
        except yaml.YAMLError:
            continue
        info = doc.get('rosbag2_bagfile_information', doc)
        custom = info.get('custom_data') if isinstance(info, dict) else None
        if isinstance(custom, dict):
            return {str(k): str(v) for k, v in custom.items()}
    return {}


def _options_like(res: ScanResult) -> WriterOptions:
    """Keep the damaged file's compression (zstd if any chunk was compressed, or no chunk was)."""
    plain = res.compressions and res.compressions <= {''}
    return WriterOptions(compression='none' if plain else 'zstd')


__all__ = ['scan', 'repair', 'ScanResult', 'RepairReport', 'RepairError']
