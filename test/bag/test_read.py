"""The reader opens bags it did not write: a Jazzy-style bag written with the mcap library
(as rosbag2's MCAP plugin lays it out), custom types known only from the bag, bare .mcap files."""

from __future__ import annotations

import numpy as np
import pytest

from vtol_tracking.bag.read import BagReadError, TopicNames, read_bag
from vtol_tracking.bag.write import jazzy_typestore

POSE_DEF = """# A Pose with reference coordinate frame and timestamp

std_msgs/Header header
Pose pose

================================================================================
MSG: geometry_msgs/Pose
# A representation of pose in free space, composed of position and orientation.

Point position
Quaternion orientation

================================================================================
MSG: geometry_msgs/Point
# This contains the position of a point in free space
float64 x
float64 y
float64 z

================================================================================
MSG: geometry_msgs/Quaternion
# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1

================================================================================
MSG: std_msgs/Header
# Standard metadata for higher-level stamped data types.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id

================================================================================
MSG: builtin_interfaces/Time
# This message communicates ROS Time.
int32 sec
uint32 nanosec
"""

BATTERY_DEF = '# not in any typestore\nfloat32 voltage\nfloat32 current\nstring cell_id\n'

QOS = """- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""


def jazzy_like_bag(path, n=50, t0_ns=1_700_000_000 * 10**9):
    """A bag laid out as `ros2 bag record -s mcap` (Jazzy) writes it: <name>_0.mcap, no chunk
    CRCs, no compression, ros2msg schemas with comments, channel metadata with QoS and type
    hash, publish time != log time, ros_distro jazzy."""
    from mcap.writer import CompressionType, Writer

    ts = jazzy_typestore()
    T = ts.types
    path.mkdir()
    f = path / f'{path.name}_0.mcap'
    with open(f, 'wb') as fh:
        w = Writer(fh, chunk_size=768 * 1024, compression=CompressionType.NONE, enable_crcs=False)
        w.start(profile='ros2', library='libmcap 1.4.1')
        s_pose = w.register_schema('geometry_msgs/msg/PoseStamped', 'ros2msg', POSE_DEF.encode())
        s_bat = w.register_schema('my_msgs/msg/Battery', 'ros2msg', BATTERY_DEF.encode())
        h = ts.hash_rihs01('geometry_msgs/msg/PoseStamped')
        c_pose = w.register_channel(
            '/mocap/uav/pose', 'cdr', s_pose, {'offered_qos_profiles': QOS, 'topic_type_hash': h}
        )
        c_ref = w.register_channel(
            '/planner/setpoint', 'cdr', s_pose, {'offered_qos_profiles': QOS, 'topic_type_hash': h}
        )
        c_bat = w.register_channel(
            '/battery', 'cdr', s_bat, {'offered_qos_profiles': QOS, 'topic_type_hash': ''}
        )
        for k in range(n):
            st = t0_ns + k * 20_000_000
            sec, ns = divmod(st, 10**9)
            tt = k * 0.02
            ref = (np.cos(tt), np.sin(tt), 1.0)
            err = 0.5 * np.exp(-tt)
            for ch, p in ((c_pose, (ref[0] + err, ref[1], ref[2])), (c_ref, ref)):
                msg = T['geometry_msgs/msg/PoseStamped'](
                    T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](sec, ns), 'map'),
                    T['geometry_msgs/msg/Pose'](
                        T['geometry_msgs/msg/Point'](*map(float, p)),
                        T['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0),
                    ),
                )
                w.add_message(
                    ch,
                    st + 300_000,
                    bytes(ts.serialize_cdr(msg, 'geometry_msgs/msg/PoseStamped')),
                    publish_time=st + 100_000,
                    sequence=k,
                )
            # Battery: float32, float32, string (CDR LE) - hand-serialized, as the type is
            # unknown to rosbags
            import struct

            cell = b'c1\x00'
            w.add_message(
                c_bat,
                st + 300_000,
                b'\x00\x01\x00\x00' + struct.pack('<ffI', 12.0 - 0.01 * k, 3.5, len(cell)) + cell,
                publish_time=st,
                sequence=k,
            )
        w.add_metadata('rosbag2', {'serialized_metadata': 'version: 9\n'})
        w.finish()
    dur = (n - 1) * 20_000_000
    start = t0_ns + 300_000
    topics = ''.join(
        f"""  - topic_metadata:
      name: {name}
      type: {typ}
      serialization_format: cdr
      offered_qos_profiles:
{chr(10).join('        ' + line for line in QOS.splitlines())}
      type_description_hash: {hh}
    message_count: {n}
"""
        for name, typ, hh in (
            ('/mocap/uav/pose', 'geometry_msgs/msg/PoseStamped', h),
            ('/planner/setpoint', 'geometry_msgs/msg/PoseStamped', h),
            ('/battery', 'my_msgs/msg/Battery', '""'),
        )
    )
    (path / 'metadata.yaml').write_text(f"""rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: {dur}
  starting_time:
    nanoseconds_since_epoch: {start}
  message_count: {3 * n}
  topics_with_message_count:
{topics}  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - {f.name}
  files:
    - path: {f.name}
      starting_time:
        nanoseconds_since_epoch: {start}
      duration:
        nanoseconds: {dur}
      message_count: {3 * n}
  custom_data: ~
  ros_distro: jazzy
""")
    return path


T0_NS = 1_700_000_000 * 10**9


def _written(n=50):
    """What jazzy_like_bag wrote: stamps (ns) and the pose / setpoint positions (m)."""
    k = np.arange(n)
    tt = k * 0.02
    ref = np.c_[np.cos(tt), np.sin(tt), np.ones(n)]
    pose = ref + np.c_[0.5 * np.exp(-tt), 0 * tt, 0 * tt]
    return T0_NS + k * 20_000_000, pose, ref


def test_reads_a_bag_laid_out_like_ros2_bag_record_mcap(tmp_path):
    d = read_bag(jazzy_like_bag(tmp_path / 'jazzy'))
    assert d.ros_distro == 'jazzy' and d.message_count == 150
    stamps, pose_xyz, ref_xyz = _written()
    pose, ref = d.series['/mocap/uav/pose'], d.series['/planner/setpoint']
    assert list(pose.t_ns) == list(stamps) and list(ref.t_ns) == list(stamps)
    assert list(pose.t_log_ns) == list(stamps + 300_000)  # log time is the receive time
    np.testing.assert_array_equal(pose['position'], pose_xyz)  # float64 survives exactly
    np.testing.assert_array_equal(ref['position'], ref_xyz)
    np.testing.assert_array_equal(pose['orientation'], np.tile([0.0, 0.0, 0.0, 1.0], (50, 1)))
    assert d.start_ns == T0_NS + 300_000 and d.duration_s == pytest.approx(0.98)
    assert d.topics['/mocap/uav/pose'].offered_qos[0].depth == 10


def test_types_known_only_from_the_bag_are_read_through_its_definitions(tmp_path):
    """my_msgs/Battery is in no typestore: the reader decodes it from the bag's definition."""
    from vtol_tracking.bag.read import open_reader

    bag = jazzy_like_bag(tmp_path / 'jazzy')
    d = read_bag(bag)
    bat = d.series['/battery']
    assert len(bat) == 50 and not bat.has_stamp
    assert list(bat.t_ns) == list(_written()[0] + 300_000)  # no stamp: the log time
    assert d.topics['/battery'].msgtype == 'my_msgs/msg/Battery'
    r = open_reader(bag)
    try:
        got = [
            r.deserialize(raw, c.msgtype) for c, _t, raw in r.messages() if c.topic == '/battery'
        ]
    finally:
        r.close()
    assert [m.voltage for m in got] == [
        float(np.float32(12.0 - 0.01 * k)) for k in range(50)
    ]  # float32, as written
    assert {m.current for m in got} == {3.5} and {m.cell_id for m in got} == {'c1'}


def test_a_bare_mcap_file_opens_too(tmp_path):
    bag = jazzy_like_bag(tmp_path / 'jazzy')
    d = read_bag(bag / 'jazzy_0.mcap', topics=['/mocap/uav/pose'])
    stamps, pose_xyz, _ = _written()
    pose = d.series['/mocap/uav/pose']
    assert list(pose.t_ns) == list(stamps) and '/battery' in d.topics
    np.testing.assert_array_equal(pose['position'], pose_xyz)
    # not deserialized: times only, from the CDR header stamp
    ref = d.series['/planner/setpoint']
    assert list(ref.t_ns) == list(stamps) and 'position' not in ref


def test_topic_names_resolve_relative_absolute_and_namespaced():
    avail = ['/uav1/pose', '/uav2/pose', '/uav1/cmd/wrench', '/clock', '/ref']
    n = TopicNames()
    with pytest.raises(BagReadError, match='ambiguous'):
        n.resolve('pose', avail)
    assert TopicNames(namespace='/uav2').resolve('pose', avail) == '/uav2/pose'
    assert n.resolve('cmd/wrench', avail) == '/uav1/cmd/wrench'
    assert n.resolve('/clock', avail) == '/clock' and n.resolve('/nope', avail) is None
    with pytest.raises(ValueError, match='namespace must be absolute'):
        TopicNames(namespace='uav1')


def test_a_killed_recording_asks_for_repair(tmp_path):
    (tmp_path / 'b').mkdir()
    (tmp_path / 'b' / 'b.mcap').write_bytes(b'\x89MCAP0\r\n')
    with pytest.raises(BagReadError, match='vtol-tracking bag repair'):
        read_bag(tmp_path / 'b')
    with pytest.raises(BagReadError, match='does not exist'):
        read_bag(tmp_path / 'missing')


def _random_message(ts, msgtype, rng):
    """A rosbags message of ``msgtype`` with random values in every field (strings of random
    lengths, so every alignment of the float64s after them occurs)."""
    from rosbags.typesys.store import Nodetype

    def value(node):
        kind, detail = node
        if kind == Nodetype.NAME:
            return build(detail)
        if kind == Nodetype.BASE:
            base = detail[0]
            if base == 'string':
                return 'f' * int(rng.integers(0, 12))
            if base == 'int32':
                return int(rng.integers(0, 2**31))
            if base == 'uint32':
                return int(rng.integers(0, 10**9))
            return float(rng.normal())
        if kind == Nodetype.ARRAY:
            return rng.normal(size=detail[1])
        raise AssertionError(f'{msgtype}: no generator for {node}')

    def build(name):
        return ts.types[name](*(value(node) for _, node in ts.fielddefs[name][1]))

    return build(msgtype)


def test_fields_read_from_the_cdr_bytes_are_rosbags_ones(tmp_path):
    """Every type read_bag reads field by field, with random values and frame ids, little- and
    big-endian: the arrays and stamps equal those of rosbags' deserializer."""
    from vtol_tracking.bag.read import _EXTRACT
    from vtol_tracking.bag.write import BagWriter, make_qos

    ts = jazzy_typestore()
    rng = np.random.default_rng(7)
    with BagWriter(tmp_path / 'b') as w:
        for i, msgtype in enumerate(sorted(_EXTRACT)):
            for endian in ('le', 'be'):
                c = w.add_topic(f'/{endian}/t{i}', msgtype, [make_qos()])
                for k in range(20):
                    msg = _random_message(ts, msgtype, rng)
                    data = ts.serialize_cdr(msg, msgtype, little_endian=endian == 'le')
                    w.write(c, 10**9 + k * 10**6, bytes(data))
    fast, ref = read_bag(tmp_path / 'b'), read_bag(tmp_path / 'b', via_rosbags=True)
    assert len(fast.series) == 2 * len(_EXTRACT) == 24
    for topic, s in ref.series.items():
        f = fast.series[topic]
        assert len(s) == 20 and s.has_stamp and f.has_stamp, topic
        assert np.array_equal(f.t_ns, s.t_ns), topic
        assert np.array_equal(f.t_log_ns, s.t_log_ns), topic
        assert sorted(f.fields) == sorted(s.fields), topic
        for k in s.fields:
            assert np.array_equal(f[k], s[k]) and np.all(s[k] != 0), (topic, k)
