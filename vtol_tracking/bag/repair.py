"""Rebuild a bag whose recorder was killed: MCAP summary, footer and metadata.yaml.

A recorder killed with SIGKILL (or a power cut) leaves an MCAP file without Summary and
Footer and no metadata.yaml: rosbag2 readers refuse it. :func:`scan` reads such a file
sequentially (like ``mcap recover``), keeping every complete record, checking chunk CRCs,
and salvaging the messages of a chunk that was being written when the process died.
:func:`repair` writes the recovered messages into a fresh bag through
:class:`~vtol_tracking.bag.write.BagWriter` and swaps it in, so the result is an ordinary
finalized rosbag2 bag.

What cannot come back: the chunk the recorder still held in memory (at most ``chunk_size``
bytes or ``flush_interval`` seconds of data) and the trailing bytes of a torn record. The
:class:`RepairReport` says how many bytes were cut and what was salvaged.
"""

from __future__ import annotations

import mmap
import os
import shutil
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.rosbag2.metadata import parse_qos

from ..errors import RepairError
from .write import BagWriter, WriterOptions, jazzy_typestore

MAGIC = b'\x89MCAP0\r\n'
_KNOWN_OPS = set(range(0x01, 0x10))
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_CHUNK_HEAD = struct.Struct('<QQQI')  # start, end, uncompressed size, crc
_MSG_HEAD = struct.Struct('<HIQQ')  # channel, sequence, log time, publish time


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


def _string(buf, off: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if off + n > len(buf):
        raise ValueError('string runs past the record')
    return bytes(buf[off : off + n]).decode(), off + n


def _bytes(buf, off: int) -> tuple[bytes, int]:
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if off + n > len(buf):
        raise ValueError('bytes run past the record')
    return bytes(buf[off : off + n]), off + n


def _string_map(buf, off: int) -> tuple[dict, int]:
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    end = off + n
    out = {}
    while off < end:
        k, off = _string(buf, off)
        v, off = _string(buf, off)
        out[k] = v
    return out, end


def _zstd():
    """The zstd module rosbags uses (compression.zstd on 3.14+, backports.zstd before)."""
    from rosbags.rosbag2.storage_mcap import zstd

    return zstd


def _decompress_partial(data: bytes, compression: str) -> bytes:
    """As much of a truncated compressed stream as decodes (zstd: whole blocks of <= 128 KiB)."""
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


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        return _zstd().decompress(data)
    if compression == 'lz4':
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f'unsupported chunk compression {compression!r}')


class _Scanner:
    def __init__(self, path: Path):
        self.res = ScanResult(path=path, size=path.stat().st_size)

    def record(self, op: int, body, top: bool) -> None:
        r = self.res
        if op == 0x03:
            (sid,) = struct.unpack_from('<H', body, 0)
            name, o = _string(body, 2)
            enc, o = _string(body, o)
            data, o = _bytes(body, o)
            r.schemas[sid] = ScannedSchema(sid, name, enc, data)
        elif op == 0x04:
            cid, sid = struct.unpack_from('<HH', body, 0)
            topic, o = _string(body, 4)
            enc, o = _string(body, o)
            meta, o = _string_map(body, o)
            r.channels[cid] = ScannedChannel(cid, sid, topic, enc, meta)
        elif op == 0x05:
            cid, _, log, pub = _MSG_HEAD.unpack_from(body, 0)
            r.messages.append((cid, log, pub, bytes(body[_MSG_HEAD.size :])))
        elif op == 0x0C and top:
            name, o = _string(body, 0)
            meta, _ = _string_map(body, o)
            if name == 'rosbag2':
                r.rosbag2_metadata = meta.get('serialized_metadata')

    def records_in(self, buf, top: bool, tolerant: bool) -> int:
        """Parse records of an in-memory buffer (chunk contents); returns how many complete."""
        off, n = 0, 0
        while off + 9 <= len(buf):
            op = buf[off]
            (length,) = _U64.unpack_from(buf, off + 1)
            if op not in _KNOWN_OPS or off + 9 + length > len(buf):
                if not tolerant:
                    raise ValueError(f'bad record in chunk at {off}')
                break
            self.record(op, memoryview(buf)[off + 9 : off + 9 + length], top)
            off += 9 + length
            n += 1
        return n

    def chunk(self, body, complete: bool) -> None:
        r = self.res
        start, end, usize, crc = _CHUNK_HEAD.unpack_from(body, 0)
        comp, o = _string(body, _CHUNK_HEAD.size)
        (csize,) = _U64.unpack_from(body, o)
        o += 8
        payload = bytes(body[o : o + csize])
        r.compressions.add(comp)
        before = len(r.messages)
        if complete:
            try:
                raw = _decompress(payload, comp, usize)
                if len(raw) != usize:
                    raise ValueError(
                        f'chunk decompressed to {len(raw)} bytes, header says {usize}'
                    )
                if crc and zlib.crc32(raw) != crc:
                    raise ValueError('chunk CRC mismatch')
                self.records_in(raw, False, tolerant=False)
                r.chunks += 1
            except Exception as exc:  # noqa: BLE001 - any damage: report, keep going
                del r.messages[before:]
                r.bad_chunks += 1
                r.problems.append(f'chunk at byte {self.offset}: {exc}; its messages are skipped')
        else:
            raw = _decompress_partial(payload, comp)
            self.records_in(raw, False, tolerant=True)
            r.salvaged = len(r.messages) - before

    def run(self) -> ScanResult:
        r = self.res
        if r.size < 8:
            raise RepairError(
                f'{r.path} is {r.size} bytes long: not even an MCAP magic; nothing to recover'
            )
        with open(r.path, 'rb') as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
            return self._run(data)

    def _run(self, data) -> ScanResult:
        r = self.res
        if data[:8] != MAGIC:
            raise RepairError(f'{r.path} is not an MCAP file (bad magic {data[:8]!r})')
        off = 8
        r.good_bytes = off
        size = len(data)
        while off < size:
            self.offset = off
            if off + 9 > size:
                r.torn_record = f'record header cut at byte {off}'
                break
            op = data[off]
            (length,) = _U64.unpack_from(data, off + 1)
            if op not in _KNOWN_OPS:
                if data[off : off + 8] == MAGIC and off + 8 == size:
                    break  # trailing magic after the footer
                r.torn_record = f'unknown opcode 0x{op:02x} at byte {off} (garbage from here on)'
                break
            end = off + 9 + length
            body = memoryview(data)[off + 9 : min(end, size)]
            if end > size:
                if op == 0x06 and len(body) >= _CHUNK_HEAD.size + 4:
                    try:
                        self.chunk(body, complete=False)
                    except Exception:  # noqa: BLE001
                        pass
                    r.torn_record = (
                        f'chunk at byte {off} cut after {size - off} of {9 + length} bytes; '
                        f'{r.salvaged} messages salvaged from it'
                    )
                else:
                    r.torn_record = (
                        f'record 0x{op:02x} at byte {off} cut after {size - off} '
                        f'of {9 + length} bytes'
                    )
                break
            try:
                if op == 0x06:
                    self.chunk(body, complete=True)
                elif op == 0x0F:
                    pass
                elif op == 0x02:
                    r.finalized = True
                else:
                    self.record(op, body, True)
            except (ValueError, struct.error) as exc:
                r.problems.append(f'record 0x{op:02x} at byte {off}: {exc}')
            off = end
            r.good_bytes = off
            if op == 0x02:
                if data[off : off + 8] == MAGIC:
                    r.good_bytes = off + 8
                break
        return r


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

    def text(self) -> str:
        lines = [f'bag      : {self.bag}', f'file     : {self.mcap.name}']
        if not self.changed:
            lines.append('state    : finalized and metadata.yaml present - nothing to repair')
        else:
            lines.append(
                'state    : '
                + (
                    'finalized, metadata.yaml rebuilt'
                    if self.was_finalized
                    else 'unfinalized (no summary/footer): index and metadata rebuilt'
                )
            )
        lines.append(f'messages : {self.messages} recovered')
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

    A finalized file with a metadata.yaml is left alone unless ``force``. ``keep_original``
    keeps the damaged file as ``<name>.mcap.orig``.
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
    )
    if res.finalized and had_meta and not force and not res.problems:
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
    with BagWriter(
        tmp,
        opts,
        {
            'vtol_tracking.repaired_from': src.name,
            'vtol_tracking.repair_lost_bytes': str(res.lost_bytes),
        },
    ) as w:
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
        for cid, log, _pub, data in res.messages:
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


def _options_like(res: ScanResult) -> WriterOptions:
    """Keep the damaged file's compression (zstd if any chunk was compressed, or no chunk was)."""
    plain = res.compressions and res.compressions <= {''}
    return WriterOptions(compression='none' if plain else 'zstd')


__all__ = ['scan', 'repair', 'ScanResult', 'RepairReport', 'RepairError']
