"""Bags decode with a second, independent reader: Foxglove's mcap-ros2-support, which parses the
message definitions embedded in the MCAP file (no ROS install, no rosbags typestore), as
Foxglove and other MCAP tools do. Every field must equal what rosbags reads."""

from __future__ import annotations

from pathlib import Path

import pytest

from vtol_tracking.bag.write import WriterOptions, jazzy_typestore

from .helpers import close_enough, plain
from .test_write_format import write

mcap_ros2 = pytest.importorskip('mcap_ros2.decoder', reason='make test installs mcap-ros2-support')

SAMPLE = Path(__file__).resolve().parents[2] / 'bags' / 'sample'


#: (start, stop) log-time windows, ns; None: the whole bag
Windows = tuple | None


def _decoded_by_foxglove(mcap_file: Path, windows: Windows = None) -> list:
    from mcap.reader import make_reader

    with open(mcap_file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[mcap_ros2.DecoderFactory()], validate_crcs=True)
        return [
            (ch.topic, msg.log_time, schema.name, plain(dec))
            for start, stop in windows or ((None, None),)
            for schema, ch, msg, dec in reader.iter_decoded_messages(
                start_time=start, end_time=stop, log_time_order=False
            )
        ]


def _decoded_by_rosbags(bag: Path, windows: Windows = None) -> list:
    from rosbags.rosbag2 import Reader

    ts = jazzy_typestore()
    with Reader(bag) as r:
        return [
            (c.topic, t, c.msgtype, plain(ts.deserialize_cdr(raw, c.msgtype)))
            for start, stop in windows or ((None, None),)
            for c, t, raw in r.messages(start=start, stop=stop)
        ]


def _compare(bag: Path, windows: Windows = None) -> set:
    """(topics, message types) of the bag, once every message (in ``windows``) has been
    checked."""
    ours = sorted(_decoded_by_rosbags(bag, windows), key=lambda m: (m[1], m[0]))
    mcap_file = next(bag.glob('*.mcap'))
    theirs = sorted(_decoded_by_foxglove(mcap_file, windows), key=lambda m: (m[1], m[0]))
    assert len(ours) == len(theirs)
    for a, b in zip(ours, theirs):
        assert a[:3] == b[:3]
        diff = close_enough(a[3], b[3])
        assert not diff, (a[0], a[1], diff[:5])
    return {m[0] for m in ours}, {m[2] for m in ours}


def test_every_contract_type_decodes_identically_from_the_embedded_definitions(tmp_path):
    write(tmp_path / 'b', WriterOptions(chunk_size=4096))
    from vtol_tracking.bag import contract

    _topics, types = _compare(tmp_path / 'b')
    assert types == {s.msgtype for s in contract.CONTRACT}


def test_the_committed_sample_bag_decodes_identically():
    """Its first and last second, every topic in them (the types are the contract's, checked
    above message by message; the whole file's CRCs and order: the test below)."""
    from rosbags.rosbag2 import Reader

    with Reader(SAMPLE) as r:
        every_topic = {c.topic for c in r.connections}
        end = r.end_time
    topics, _types = _compare(SAMPLE, ((0, 10**9), (end - 10**9, end + 1)))
    assert topics == every_topic
    assert len(topics) == 19 and '/controller/parameters' in topics


def test_the_committed_sample_bag_is_in_log_time_order():
    """What `mcap info` checks: in file order, no message's log time is below one before it
    (read with the mcap library, CRCs checked); the sample is the paper's first 20 s, recorded
    with the replay profile (the 100 Hz reference runs 20 ms ahead of the poses)."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    with open(SAMPLE / 'sample.mcap', 'rb') as f:
        logs = [
            r.log_time
            for r in StreamReader(f, validate_crcs=True).records
            if isinstance(r, Message)
        ]
    assert len(logs) == 50318
    assert all(a <= b for a, b in zip(logs, logs[1:]))
    assert logs[0] == 0 and logs[-1] == 20 * 10**9 + 2 * 10**7
