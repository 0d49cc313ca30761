"""bag repair on files cut the ways a crash cuts them (written in-process, no ROS)."""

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
    w = BagWriter(path, WriterOptions(compression=compression, chunk_size=chunk_size))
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
