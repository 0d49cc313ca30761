"""bag repair on files cut the ways a crash cuts them, damaged chunks, another writer's lz4
chunks, and bags out of log-time order (all written in-process, no ROS)."""

from __future__ import annotations

import os

import pytest

from vtol_tracking.bag.read import BagReadError, read_bag
from vtol_tracking.bag.repair import RepairError, repair, scan
from vtol_tracking.bag.write import BagWriter, WriterOptions, jazzy_typestore, make_qos


def _pose(ts, k):
    T = ts.types
    return bytes(
        ts.serialize_cdr(
            T['geometry_msgs/msg/PoseStamped'](
                T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](k, 0), 'world'),
                T['geometry_msgs/msg/Pose'](
                    T['geometry_msgs/msg/Point'](k * 0.5, 1.0, 2.0),
                    T['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0),
                ),
            ),
            'geometry_msgs/msg/PoseStamped',
        )
    )


def crashed_bag(path, n, compression='none', chunk_size=2048, close=False):
    """A bag whose writer died (abort = the file as the OS has it; the pending chunk is gone)."""
    ts = jazzy_typestore()
    w = BagWriter(
        path,
        WriterOptions(compression=compression, chunk_size=chunk_size),
        {'vtol_tracking.scenario': 'crash-test'},
    )
    c = w.add_topic('/pose', 'geometry_msgs/msg/PoseStamped', [make_qos(reliable=False)])
    for k in range(n):
        w.write(c, k * 1_000_000_000, _pose(ts, k))
    if close:
        w.close()
    else:
        w.abort()
    return path / f'{path.name}.mcap'


def test_unfinalized_bag_is_refused_with_a_hint_then_repaired(tmp_path):
    f = crashed_bag(tmp_path / 'b', 100)
    with pytest.raises(BagReadError, match='bag repair'):
        read_bag(tmp_path / 'b')
    rep = repair(tmp_path / 'b')
    assert rep.changed and not rep.was_finalized and rep.lost_bytes == 0
    s = read_bag(tmp_path / 'b').series['/pose']
    assert (
        len(s) == rep.messages and 0 < rep.messages < 100
    )  # the pending chunk never reached the file
    assert list(s.t) == [float(k) for k in range(rep.messages)]
    assert f.exists() and (tmp_path / 'b' / 'metadata.yaml').exists()
    assert 'pending chunk' in rep.text()


@pytest.mark.parametrize(
    'compression, chunk_size, n',
    [
        ('none', 8192, 200),
        # zstd decodes whole 128 KiB blocks only: a torn chunk gives back its complete blocks
        ('zstd', 768 * 1024, 16000),
    ],
)
def test_torn_last_chunk_is_salvaged_as_far_as_it_goes(tmp_path, compression, chunk_size, n):
    f = crashed_bag(tmp_path / 'b', n, compression=compression, chunk_size=chunk_size)
    before = scan(f)
    data = f.read_bytes()
    off, last = 8, None  # walk the records to the last chunk
    while off < len(data):
        ln = int.from_bytes(data[off + 1 : off + 9], 'little')
        if data[off] == 0x06:
            last = (off, ln)
        off += 9 + ln
    cut = last[0] + 9 + (3 * last[1]) // 4
    os.truncate(f, cut)
    r = scan(f)
    assert r.torn_record and 'chunk' in r.torn_record
    assert r.lost_bytes == cut - last[0]
    assert r.salvaged > 0 and len(r.messages) < len(before.messages)
    rep = repair(tmp_path / 'b', keep_original=True)
    assert rep.salvaged == r.salvaged and rep.lost_bytes == cut - last[0]
    assert (tmp_path / 'b' / 'b.mcap.orig').exists()
    s = read_bag(tmp_path / 'b').series['/pose']
    assert len(s) == len(r.messages)
    assert list(s.t) == [float(k) for k in range(len(s))]  # a clean prefix, nothing garbled
    assert 'trailing bytes cut' in rep.text()


def test_garbage_after_the_last_record_is_cut_off(tmp_path):
    f = crashed_bag(tmp_path / 'b', 50)
    good = scan(f)
    with open(f, 'ab') as fh:
        fh.write(b'\xee' * 100)
    r = scan(f)
    assert len(r.messages) == len(good.messages) and r.lost_bytes == 100
    assert repair(tmp_path / 'b').messages == len(good.messages)


def test_finalized_bag_is_left_alone_and_missing_metadata_is_rebuilt(tmp_path):
    crashed_bag(tmp_path / 'b', 30, close=True)
    rep = repair(tmp_path / 'b')
    assert not rep.changed and rep.was_finalized and rep.messages == 30
    (tmp_path / 'b' / 'metadata.yaml').unlink()
    rep = repair(tmp_path / 'b')
    assert rep.changed and rep.was_finalized
    assert len(read_bag(tmp_path / 'b').series['/pose']) == 30


def test_repair_explains_what_it_cannot_work_on(tmp_path):
    with pytest.raises(RepairError, match='does not exist'):
        repair(tmp_path / 'nope')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(RepairError, match='no .mcap'):
        repair(tmp_path / 'empty')
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'junk.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(RepairError, match='not an MCAP file'):
        repair(tmp_path / 'junk')


def _lz4_bag(path, n, chunk_size=2048, finish=False):
    """A bag written by another MCAP writer (the mcap library) with lz4 chunks; without
    ``finish`` it stops as a killed writer does (no summary, no footer, no metadata.yaml)."""
    from mcap.writer import CompressionType, Writer

    ts = jazzy_typestore()
    msgdef, _ = ts.generate_msgdef('geometry_msgs/msg/PoseStamped', ros_version=2)
    path.mkdir()
    f = path / f'{path.name}.mcap'
    with open(f, 'wb') as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=CompressionType.LZ4)
        w.start(profile='ros2', library='mcap-python')
        sid = w.register_schema('geometry_msgs/msg/PoseStamped', 'ros2msg', msgdef.encode())
        cid = w.register_channel(
            '/pose',
            'cdr',
            sid,
            {'topic_type_hash': ts.hash_rihs01('geometry_msgs/msg/PoseStamped')},
        )
        for k in range(n):
            w.add_message(cid, k * 1_000_000_000, _pose(ts, k), k * 1_000_000_000, sequence=k)
        if finish:
            w.finish()
    return f


def test_lz4_chunks_of_another_writer_are_repaired(tmp_path):
    f = _lz4_bag(tmp_path / 'b', 200)
    r = scan(f)
    assert r.compressions == {'lz4'} and r.chunks > 5 and not r.finalized and not r.problems
    rep = repair(tmp_path / 'b')
    assert rep.changed and rep.messages == len(r.messages) and 0 < rep.messages < 200
    s = read_bag(tmp_path / 'b').series['/pose']
    assert list(s.t) == [float(k) for k in range(rep.messages)]
    assert list(s['position'][:, 0]) == [0.5 * k for k in range(rep.messages)]


def test_a_torn_lz4_chunk_gives_back_its_whole_blocks(tmp_path):
    """lz4 frames decode block by block (64 KiB): a chunk cut at 3/4 still has messages."""
    f = _lz4_bag(tmp_path / 'b', 6000, chunk_size=768 * 1024, finish=True)
    data = f.read_bytes()
    off = 8
    while data[off] != 0x06:
        off += 9 + int.from_bytes(data[off + 1 : off + 9], 'little')
    chunk_at = off
    length = int.from_bytes(data[chunk_at + 1 : chunk_at + 9], 'little')
    os.truncate(f, chunk_at + 9 + (3 * length) // 4)
    r = scan(f)
    assert 'chunk' in r.torn_record and r.salvaged == len(r.messages) > 0
    assert [m[1] for m in r.messages] == [k * 1_000_000_000 for k in range(r.salvaged)]
    assert repair(tmp_path / 'b').salvaged == r.salvaged


def test_a_chunk_whose_crc_does_not_match_is_skipped_and_the_rest_kept(tmp_path):
    f = crashed_bag(tmp_path / 'b', 100)
    good = scan(f)
    data = bytearray(f.read_bytes())
    chunks = []
    off = 8
    while off < len(data):
        ln = int.from_bytes(data[off + 1 : off + 9], 'little')
        if data[off] == 0x06:
            chunks.append(off)
        off += 9 + ln
    i = data.index(b'world', chunks[1])  # a frame_id inside a message of the second chunk
    data[i] ^= 0xFF
    f.write_bytes(bytes(data))
    r = scan(f)
    assert r.bad_chunks == 1 and r.chunks == good.chunks - 1
    assert 'crc' in r.problems[0].lower() and f'byte {chunks[1]}' in r.problems[0]
    lost = {m[1] for m in good.messages} - {m[1] for m in r.messages}
    first = min(m[1] for m in good.messages if m[1] not in {x[1] for x in r.messages})
    assert lost and sorted(lost) == list(range(first, first + len(lost) * 10**9, 10**9))
    rep = repair(tmp_path / 'b')
    assert rep.bad_chunks == 1 and 'damaged chunk' in rep.text()
    s = read_bag(tmp_path / 'b').series['/pose']
    assert sorted(int(x) for x in s.t_ns) == sorted(m[1] for m in r.messages)


def test_a_finalized_bag_out_of_log_time_order_is_rewritten_in_order(tmp_path):
    """An older recorder wrote header-stamped topics in arrival order; repair sorts them and
    keeps the bag's custom_data."""
    from mcap.stream_reader import StreamReader

    ts = jazzy_typestore()
    path = tmp_path / 'b'
    # reorder_window 0 and tiny chunks: late messages cross chunk boundaries, as they did
    w = BagWriter(
        path,
        WriterOptions(compression='none', chunk_size=1024, reorder_window=0.0),
        {'vtol_tracking.timestamp_source': 'header'},
    )
    a = w.add_topic('/pose', 'geometry_msgs/msg/PoseStamped', [make_qos()])
    b = w.add_topic('/reference/pose', 'geometry_msgs/msg/PoseStamped', [make_qos()])
    for k in range(60):
        w.write(b, (k + 3) * 10**9, _pose(ts, k + 3))  # the reference runs 3 s ahead
        w.write(a, k * 10**9, _pose(ts, k))
    w.close()
    assert w.late_messages > 0
    r = scan(path / 'b.mcap')
    assert r.out_of_order == w.late_messages and r.finalized
    rep = repair(path)
    assert rep.changed and rep.out_of_order == r.out_of_order
    assert 'written in order' in rep.text()
    with open(path / 'b.mcap', 'rb') as fh:
        logs = [
            m.log_time
            for m in StreamReader(fh, validate_crcs=True).records
            if hasattr(m, 'log_time')
        ]
    assert logs == sorted(logs) and len(logs) == 120
    d = read_bag(path)
    assert d.custom_data['vtol_tracking.timestamp_source'] == 'header'
    assert d.custom_data['vtol_tracking.repaired_from'] == 'b.mcap'
    assert list(d.series['/reference/pose'].t) == [float(k + 3) for k in range(60)]
    assert not repair(path).changed  # in order now: nothing to do


def test_custom_data_survives_a_lost_metadata_yaml(tmp_path):
    crashed_bag(tmp_path / 'b', 30, close=True)
    meta = tmp_path / 'b' / 'metadata.yaml'
    assert 'vtol_tracking.repaired_from' not in meta.read_text()
    meta.unlink()
    repair(tmp_path / 'b')
    assert read_bag(tmp_path / 'b').custom_data['vtol_tracking.scenario'] == 'crash-test'
