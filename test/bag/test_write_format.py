"""BagWriter (rosbags + the durable MCAP storage) writes what rosbag2 Jazzy and mcap
readers expect."""

from __future__ import annotations

import struct
import zlib

import pytest
import yaml

from vtol_tracking.bag import contract
from vtol_tracking.bag.write import (
    BagWriteError,
    BagWriter,
    WriterOptions,
    jazzy_typestore,
    make_qos,
)


def _tiny_trace(n=40):
    """A trace in REP-103 frames, n steps 10 ms apart."""
    import numpy as np

    class T:
        frame = 'ros'
        t = np.arange(n) * 0.01
        p = np.c_[t, 2 * t, -t]
        p_d = p + 0.1
        v = np.tile([1.0, 2.0, -1.0], (n, 1))
        v_d = v.copy()
        e = p - p_d
        q = np.tile([0.0, 0.0, np.sin(0.1), np.cos(0.1)], (n, 1))
        q_d = q.copy()
        omega = np.c_[t, -t, 0 * t]
        omega_d = omega.copy()
        thrust = 29.4 + t
        tau = np.c_[0.1 * t, 0 * t, -0.1 * t]
        vhat = v + 0.01
        saturated = np.zeros(n, dtype=bool)

    return T()


def _messages(ts, n=40):
    """n messages of every contract type (rosbags objects), stamped 10 ms apart."""
    from vtol_tracking.bag.trace import trace_messages

    return list(trace_messages(_tiny_trace(n)))


def test_trace_payloads_are_the_bytes_rosbags_serializes_from_trace_messages():
    """write_trace_bag packs the CDR itself: every message, in order, with its times, is what
    rosbags serializes from the objects trace_messages builds (frames, parameters included)."""
    from vtol_tracking.bag.trace import trace_messages, trace_payloads

    ts = jazzy_typestore()
    kw = dict(world_frame='map', body_frame='fc', parameters={'gains.k_q': 60.0, 'mode': 'x'})
    want = [
        (topic, log, stamp, bytes(ts.serialize_cdr(m, type(m).__msgtype__)))
        for topic, log, stamp, m in trace_messages(_tiny_trace(), **kw)
    ]
    got = list(trace_payloads(_tiny_trace(), **kw))
    assert len({w[0] for w in want}) == 17  # every topic a controller run records
    assert [g[:3] for g in got] == [w[:3] for w in want]
    for g, w in zip(got, want):
        assert g[3] == w[3], g[0]
    # a rate limit's keep() drops a message before it is built
    kept = list(trace_payloads(_tiny_trace(), keep=lambda topic, stamp: topic == 'pose'))
    assert [k[0] for k in kept] == ['pose'] * 40
    assert [k[3] for k in kept] == [w[3] for w in trace_payloads(_tiny_trace()) if w[0] == 'pose']


def write(path, options=None, n=40):
    ts = jazzy_typestore()
    specs = {s.name: s for s in contract.CONTRACT}
    with BagWriter(path, options) as w:
        conns = {}
        msgs = _messages(ts, n)
        for topic, log, _stamp, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_topic(
                    '/' + topic.lstrip('/'), specs[topic].msgtype, [make_qos()]
                )
            w.write(conns[topic], log, bytes(ts.serialize_cdr(msg, type(msg).__msgtype__)))
    return msgs


@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_rosbags_reads_back_every_message_unchanged(tmp_path, compression):
    from rosbags.rosbag2 import Reader

    ts = jazzy_typestore()
    msgs = write(tmp_path / 'b', WriterOptions(compression=compression, chunk_size=8192))
    with Reader(tmp_path / 'b') as r:
        got = [(c.topic, t, bytes(raw)) for c, t, raw in r.messages()]
    want = [
        ('/' + tp.lstrip('/'), log, bytes(ts.serialize_cdr(m, type(m).__msgtype__)))
        for tp, log, _s, m in msgs
    ]
    assert sorted(got, key=lambda x: (x[1], x[0])) == sorted(want, key=lambda x: (x[1], x[0]))


def test_definitions_hashes_and_qos_are_jazzy_typestore_ones(tmp_path):
    from rosbags.rosbag2 import Reader

    ts = jazzy_typestore()
    write(tmp_path / 'b')
    with Reader(tmp_path / 'b') as r:
        for c in r.connections:
            msgdef, _ = ts.generate_msgdef(c.msgtype, ros_version=2)
            assert c.msgdef.data == msgdef and c.msgdef.format.name == 'MSG'
            assert c.digest == ts.hash_rihs01(c.msgtype)
            assert c.ext.offered_qos_profiles == [make_qos()]
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information'
    ]
    assert meta['version'] == 9 and meta['ros_distro'] == 'jazzy'
    q = meta['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles'][0]
    assert q['deadline'] == {
        'sec': 9223372036,
        'nsec': 854775807,
    }  # rmw's "infinite", as Jazzy writes it


def test_mcap_statistics_match_metadata_and_every_crc_checks_out(tmp_path):
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader

    write(tmp_path / 'b', WriterOptions(chunk_size=4096))
    f = tmp_path / 'b' / 'b.mcap'
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information'
    ]
    with open(f, 'rb') as fh:
        rd = make_reader(fh, validate_crcs=True)
        s = rd.get_summary()
        assert sum(1 for _ in rd.iter_messages()) == meta['message_count']
    counts = {s.channels[c].topic: n for c, n in s.statistics.channel_message_counts.items()}
    assert counts == {
        t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']
    }
    assert s.statistics.chunk_count > 3
    with open(f, 'rb') as fh:
        recs = list(StreamReader(fh, validate_crcs=True).records)
    assert recs[-1].__class__.__name__ == 'Footer'
    data = f.read_bytes()
    _op, _len, summary_start, _sos, crc = struct.unpack('<BQQQI', data[-8 - 29 : -8])
    assert crc and crc == zlib.crc32(data[summary_start : len(data) - 8 - 4])


def test_the_mcap_metadata_record_says_what_metadata_yaml_says(tmp_path):
    """rosbag2 embeds metadata.yaml in a 'rosbag2' Metadata record; ours names the Jazzy distro."""
    from mcap.reader import make_reader

    write(tmp_path / 'b')
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information'
    ]
    with open(tmp_path / 'b' / 'b.mcap', 'rb') as fh:
        recs = {m.name: m.metadata for m in make_reader(fh, validate_crcs=True).iter_metadata()}
    embedded = yaml.safe_load(recs['rosbag2']['serialized_metadata'])
    assert embedded['ros_distro'] == meta['ros_distro'] == 'jazzy'
    assert embedded['message_count'] == meta['message_count']


def test_a_corrupted_chunk_fails_crc_validation(tmp_path):
    from mcap.stream_reader import CRCValidationError, StreamReader

    write(tmp_path / 'b', WriterOptions(compression='none', chunk_size=4096))
    f = tmp_path / 'b' / 'b.mcap'
    data = bytearray(f.read_bytes())
    i = data.index(b'world', 2000)  # inside a message of some chunk
    data[i] ^= 0xFF
    f.write_bytes(bytes(data))
    with open(f, 'rb') as fh, pytest.raises(CRCValidationError):
        list(StreamReader(fh, validate_crcs=True).records)


def test_schema_and_channel_records_are_flushed_before_any_message(tmp_path):
    """A bag cut right after add_topic still declares the topic (nothing waits in the chunk)."""
    from vtol_tracking.bag.repair import scan

    w = BagWriter(tmp_path / 'b')
    w.add_topic('/pose', 'geometry_msgs/msg/PoseStamped', [make_qos()])
    size = (tmp_path / 'b' / 'b.mcap').stat().st_size
    r = scan(tmp_path / 'b' / 'b.mcap')
    assert [c.topic for c in r.channels.values()] == ['/pose'] and r.good_bytes == size
    w.abort()


def test_writer_refuses_existing_directories_and_unknown_types(tmp_path):
    (tmp_path / 'x').mkdir()
    with pytest.raises(BagWriteError, match='exists already'):
        BagWriter(tmp_path / 'x')
    with (
        BagWriter(tmp_path / 'y') as w,
        pytest.raises(BagWriteError, match='not in the ROS 2 Jazzy typestore'),
    ):
        w.add_topic('/a', 'my_msgs/msg/Thing')
    with pytest.raises(ValueError, match='compression'):
        WriterOptions(compression='lz4')


def _pose_bytes(ts, k):
    T = ts.types
    return bytes(
        ts.serialize_cdr(
            T['geometry_msgs/msg/PoseStamped'](
                T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](0, k), 'world'),
                T['geometry_msgs/msg/Pose'](
                    T['geometry_msgs/msg/Point'](float(k), 0.0, 0.0),
                    T['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0),
                ),
            ),
            'geometry_msgs/msg/PoseStamped',
        )
    )


def _file_log_times(mcap_file) -> list:
    """Log times of the messages in file order, read with the mcap library (CRCs checked)."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    with open(mcap_file, 'rb') as fh:
        return [
            r.log_time
            for r in StreamReader(fh, validate_crcs=True).records
            if isinstance(r, Message)
        ]


def _header_stamped_arrivals(n=3000):
    """(topic, log time ns) in arrival order, as header stamps arrive at a recorder: the
    reference 10 ms ahead, the commands 0.3 ms behind the pose, and every 500th pose resent
    150 ms late (a reliable sample recovered after a heartbeat)."""
    out, late = [], []
    for k in range(n):
        t = 10**9 + k * 2_000_000
        if late and late[0][1] <= t - 150_000_000:
            out.append(late.pop(0))
        out.append(('/reference/pose', t + 10_000_000))
        if k % 500 == 250:
            late.append(('/pose', t))
        else:
            out.append(('/pose', t))
        out.append(('/cmd/wrench', t + 300_000))
    return out + late


@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_header_stamps_arriving_out_of_order_are_written_in_log_time_order(tmp_path, compression):
    """Across chunks too (rosbag2's file layout): `mcap info` finds nothing out of order."""
    from rosbags.rosbag2 import Reader

    ts = jazzy_typestore()
    arrivals = _header_stamped_arrivals()
    assert any(b[1] < a[1] for a, b in zip(arrivals, arrivals[1:]))  # the input is unordered
    with BagWriter(tmp_path / 'b', WriterOptions(compression=compression, chunk_size=8192)) as w:
        conns = {}
        for topic, t in arrivals:
            if topic not in conns:
                conns[topic] = w.add_topic(topic, 'geometry_msgs/msg/PoseStamped', [make_qos()])
            w.write(conns[topic], t, _pose_bytes(ts, t % 10**9))
            if len(conns) == 3 and t % 97 == 0:
                w.flush_if_older(0.0)  # the recorder's age flush, at random points
    logs = _file_log_times(tmp_path / 'b' / 'b.mcap')
    assert w.late_messages == 0 and len(logs) == len(arrivals)
    assert logs == sorted(logs)
    with Reader(tmp_path / 'b') as r:
        got = sorted((c.topic, t) for c, t, _ in r.messages())
    assert got == sorted(arrivals)


def test_a_message_later_than_the_reorder_window_is_counted(tmp_path):
    ts = jazzy_typestore()
    opts = WriterOptions(compression='none', chunk_size=1024, reorder_window=0.05)
    with BagWriter(tmp_path / 'b', opts) as w:
        c = w.add_topic('/pose', 'geometry_msgs/msg/PoseStamped', [make_qos()])
        for k in range(100):
            w.write(c, 10**9 + k * 10_000_000, _pose_bytes(ts, k))
        w.write(c, 10**9, _pose_bytes(ts, 0))  # a second late: its chunk is long gone
    logs = _file_log_times(tmp_path / 'b' / 'b.mcap')
    assert len(logs) == 101 and w.late_messages == 1
    assert sum(1 for a, b in zip(logs, logs[1:]) if b < a) == 1


def test_held_back_messages_are_written_once_nothing_newer_comes(tmp_path):
    """The age flush keeps the newest messages (within the reorder window) while late ones may
    still come, and writes them at the next flush if nothing arrived meanwhile."""
    ts = jazzy_typestore()
    w = BagWriter(tmp_path / 'b', WriterOptions(compression='none', reorder_window=0.05))
    c = w.add_topic('/pose', 'geometry_msgs/msg/PoseStamped', [make_qos()])
    for k in range(0, 100, 2):
        w.write(c, 10**9 + k * 1_000_000, _pose_bytes(ts, k))
        w.write(c, 10**9 + (k + 1) * 1_000_000 - 3_000_000, _pose_bytes(ts, k + 1))  # 3 ms late
    size = w.storage.pending_bytes()
    assert w.flush_if_older(0.0)
    assert 0.4 * size < w.storage.pending_bytes() < 0.6 * size  # the newest 50 ms of 100 ms
    assert w.flush_if_older(0.0) and w.storage.pending_bytes() == 0
    w.abort()  # what a SIGKILL now leaves has every message
    from vtol_tracking.bag.repair import scan

    logs = [m[1] for m in scan(tmp_path / 'b' / 'b.mcap').messages]
    assert len(logs) == 100 and logs == sorted(logs)


def test_messages_in_order_are_never_held_back(tmp_path):
    """Receive times (the recorder's default) arrive in order: the age flush writes them all,
    so SIGKILL still loses at most flush_interval."""
    ts = jazzy_typestore()
    w = BagWriter(tmp_path / 'b', WriterOptions(compression='none'))
    c = w.add_topic('/pose', 'geometry_msgs/msg/PoseStamped', [make_qos()])
    for k in range(50):
        w.write(c, k * 1_000_000, _pose_bytes(ts, k))
    assert w.flush_if_older(0.0) and w.storage.pending_bytes() == 0
    w.close()
