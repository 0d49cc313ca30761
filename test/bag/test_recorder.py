"""The recorder as a process: what it writes equals what was published, in rosbag2 Jazzy format.

Every test runs a publisher process (vtol_tracking.bag.loadgen) and the recorder process in a
private DDS domain (ros_env), waits for the recorder's own status to show every message,
stops it with a signal and reads the bag back with rosbags and with the mcap library.
"""

from __future__ import annotations

import signal

import pytest
import yaml

from vtol_tracking.bag import contract

from .helpers import (
    HeldLoadgen,
    StatusWatcher,
    close_enough,
    loadgen_result,
    plain,
    start_matched_loadgen,
    start_recorder,
    stop,
)

TIMEOUT = 120.0


def _full(topic: str, ns: str = '') -> str:
    return topic if topic.startswith('/') else f'{ns.rstrip("/")}/{topic}'


def record(
    ros_env,
    tmp_path,
    loadgen_args,
    rec_params=None,
    namespace='',
    stop_signal=signal.SIGINT,
    recorder_first=True,
    params_file=None,
    out='bag',
    before_stop=None,
):
    """Run recorder + loadgen; return (bag path, loadgen result, recorder log).

    ``before_stop(watcher)`` runs once every message has arrived, while the recorder lives."""
    out = tmp_path / out if out else None
    watcher = StatusWatcher(namespace)
    rec = gen = None
    try:
        if recorder_first:
            rec = start_recorder(
                ros_env, tmp_path, out, rec_params, namespace, params_file=params_file
            )
            gen = start_matched_loadgen(ros_env, tmp_path, watcher, rec, loadgen_args, namespace)
        else:  # publishers already up when the recorder starts (it adapts to their QoS)
            held = HeldLoadgen(ros_env, tmp_path, loadgen_args, namespace)
            gen = held.proc
            rec = start_recorder(ros_env, tmp_path, out, rec_params, namespace)
            held.release(watcher, rec)
        assert gen.wait(TIMEOUT) == 0, gen.text()[-3000:]
        res = loadgen_result(gen)
        want = {_full(t, namespace): n for t, n in res['published'].items()}
        got = watcher.spin_until(
            lambda: all(watcher.counts().get(t, 0) >= n for t, n in want.items()), TIMEOUT, [rec]
        )
        assert got, (
            f'recorder counts {watcher.counts()} never reached {want}:\n{rec.text()[-3000:]}'
        )
        if before_stop is not None:
            before_stop(watcher)
        assert stop(rec, stop_signal) == 0, rec.text()[-3000:]
        return out, res, rec.text()
    finally:
        watcher.close()
        for p in (gen, rec):
            if p is not None:
                p.kill()


def test_recorded_messages_equal_what_was_published(ros_env, in_process_ros, tmp_path):
    """Round trip: every contract type, read back with rosbags' Reader + Jazzy typestore."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from vtol_tracking.bag.loadgen import make_message

    bag, res, _ = record(ros_env, tmp_path, ['--rate', '50', '--count', '25', '--content', 'full'])
    ts = get_typestore(Stores.ROS2_JAZZY)
    by_full = {_full(t): t for t in res['published']}
    seen = {t: set() for t in res['published']}
    with Reader(bag) as r:
        assert {c.topic for c in r.connections} == set(by_full)
        for conn, _t, raw in r.messages():
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            stamp = {
                'rosgraph_msgs/msg/Clock': lambda m: m.clock,
                'rcl_interfaces/msg/ParameterEvent': lambda m: m.stamp,
            }.get(conn.msgtype, lambda m: m.header.stamp)(msg)
            ns = stamp.sec * 1_000_000_000 + stamp.nanosec
            k, rem = divmod(ns - res['start_ns'], res['period_ns'])
            assert rem == 0
            topic = by_full[conn.topic]
            expected = make_message(topic, k, ns)
            assert close_enough(plain(msg), plain(expected)) == [], conn.topic
            assert k not in seen[topic], f'{conn.topic}: message {k} twice'
            seen[topic].add(k)
    for topic, n in res['published'].items():
        assert seen[topic] == set(range(n)), topic


def test_bag_matches_rosbag2_jazzy_layout(ros_env, in_process_ros, tmp_path):
    """mcap reads it with CRC checks; its statistics agree with metadata.yaml; definitions,
    hashes and offered QoS are those of the Jazzy typestore and the publishers."""
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from rosbags.typesys import Stores, get_typestore

    bag, res, _ = record(
        ros_env, tmp_path, ['--rate', '100', '--count', '50', '--content', 'template']
    )
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    files = list(bag.glob('*.mcap'))
    assert [f.name for f in files] == meta['relative_file_paths']
    ts = get_typestore(Stores.ROS2_JAZZY)
    with open(files[0], 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        n_read = sum(1 for _ in reader.iter_messages())
    with open(files[0], 'rb') as f:
        records = list(StreamReader(f, validate_crcs=True).records)  # validates chunk + data CRCs
    assert sum(1 for r in records if type(r).__name__ == 'Message') == n_read
    with open(files[0], 'rb') as f:
        raw = list(StreamReader(f, emit_chunks=True).records)
    # the CRCs are really there (0 would mean "not computed" and validate nothing)
    assert all(r.uncompressed_crc for r in raw if type(r).__name__ == 'Chunk')
    assert next(r for r in raw if type(r).__name__ == 'DataEnd').data_section_crc
    stats = summary.statistics
    assert n_read == stats.message_count == meta['message_count'] == sum(res['published'].values())
    counts = {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()}
    assert counts == {
        t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']
    }
    assert counts == {_full(t): n for t, n in res['published'].items()}
    for t in meta['topics_with_message_count']:
        tm = t['topic_metadata']
        ch = next(c for c in summary.channels.values() if c.topic == tm['name'])
        sch = summary.schemas[ch.schema_id]
        msgdef, _ = ts.generate_msgdef(tm['type'], ros_version=2)
        assert sch.name == tm['type'] and sch.encoding == 'ros2msg' and sch.data.decode() == msgdef
        assert (
            tm['type_description_hash']
            == ts.hash_rihs01(tm['type'])
            == ch.metadata['topic_type_hash']
        )
        assert ch.message_encoding == tm['serialization_format'] == 'cdr'
        offered = tm['offered_qos_profiles']
        assert offered and yaml.safe_load(ch.metadata['offered_qos_profiles']) == offered
    by = {
        t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles'][0]
        for t in meta['topics_with_message_count']
    }
    assert by['/pose']['reliability'] == 'reliable'  # what the publisher offered
    assert by['/reference/path']['durability'] == 'transient_local'
    assert by['/reference/pose']['durability'] == 'transient_local'
    assert by['/cmd/wrench']['durability'] == 'volatile'


def test_best_effort_and_reliable_sensor_publishers_are_both_recorded(
    ros_env, in_process_ros, tmp_path
):
    """pose/imu are subscribed best effort, which matches best-effort publishers too."""
    bag, res, _ = record(
        ros_env,
        tmp_path,
        [
            '--rate',
            '100',
            '--count',
            '40',
            '--content',
            'template',
            '--topics',
            'pose,imu,cmd/wrench',
            '--best-effort-sensors',
        ],
    )
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    by = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert by['/pose']['message_count'] == by['/imu']['message_count'] == 40
    assert by['/pose']['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert (
        by['/cmd/wrench']['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'reliable'
    )


def _recorder_reliability(watcher, topic: str) -> set:
    """Reliability of the recorder's live subscriptions on a topic, from the ROS graph."""
    infos = watcher.node.get_subscriptions_info_by_topic(topic)
    return {i.qos_profile.reliability.name for i in infos if i.node_name == 'recorder'}


@pytest.mark.parametrize('best_effort', [False, True], ids=['reliable', 'best_effort'])
def test_recorder_started_first_takes_the_sensor_qos_the_publishers_offer(
    ros_env, in_process_ros, tmp_path, best_effort
):
    """pose is subscribed best effort until a publisher shows; a reliable one upgrades it
    (nothing was received yet, so nothing is lost), and the status waits for the new match."""
    seen = {}
    record(
        ros_env,
        tmp_path,
        ['--rate', '100', '--count', '40', '--content', 'template', '--topics', 'pose,imu']
        + (['--best-effort-sensors'] if best_effort else []),
        before_stop=lambda w: seen.update(
            pose=_recorder_reliability(w, '/pose'), imu=_recorder_reliability(w, '/imu')
        ),
    )
    want = {'BEST_EFFORT'} if best_effort else {'RELIABLE'}
    assert seen == {'pose': want, 'imu': want}


def test_recorder_started_after_the_publishers_adapts_to_their_qos(
    ros_env, in_process_ros, tmp_path
):
    """Publishers first (transient-local references, reliable sensors), recorder second."""
    bag, res, log = record(
        ros_env,
        tmp_path,
        [
            '--rate',
            '100',
            '--count',
            '30',
            '--content',
            'template',
            '--topics',
            'pose,reference/pose,reference/path,/clock',
        ],
        recorder_first=False,
    )
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {
        t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']
    }
    assert counts == {'/pose': 30, '/reference/pose': 30, '/reference/path': 30, '/clock': 30}


def test_namespace_and_extra_topic_of_discovered_type(ros_env, in_process_ros, tmp_path):
    """Relative names follow __ns; a topic given without a type gets it from the graph."""
    from rosbags.rosbag2 import Reader

    bag, res, _ = record(
        ros_env,
        tmp_path,
        ['--rate', '100', '--count', '20', '--content', 'template', '--topics', 'pose,cmd/wrench'],
        rec_params={
            'topics': ['pose'],
            'extra_topics': ['cmd/wrench:geometry_msgs/msg/WrenchStamped'],
        },
        namespace='/uav7',
    )
    with Reader(bag) as r:
        assert {(c.topic, c.msgcount) for c in r.connections} == {
            ('/uav7/pose', 20),
            ('/uav7/cmd/wrench', 20),
        }


def test_sigterm_finalizes_the_bag(ros_env, in_process_ros, tmp_path):
    from mcap.reader import make_reader

    bag, res, log = record(
        ros_env,
        tmp_path,
        ['--rate', '100', '--count', '20', '--content', 'template', '--topics', 'pose,imu'],
        stop_signal=signal.SIGTERM,
    )
    assert (bag / 'metadata.yaml').exists()
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        data = f.read()
    assert data.endswith(b'\x89MCAP0\r\n') and data[-8 - 29] == 0x02  # footer, then magic
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        assert make_reader(f, validate_crcs=True).get_summary().statistics.message_count == 40
    assert 'closed' in log


def test_rate_limits_keep_the_same_instants_on_every_topic(ros_env, in_process_ros, tmp_path):
    """compact profile: pose and cmd/wrench (both 100 Hz) keep the same stamps of a 500 Hz run."""
    from vtol_tracking.bag.read import read_bag

    bag, res, _ = record(
        ros_env,
        tmp_path,
        [
            '--rate',
            '500',
            '--count',
            '250',
            '--content',
            'template',
            '--topics',
            'pose,cmd/wrench,reference/pose',
        ],
        rec_params={'profile': 'compact'},
    )
    # wait condition above is on *received* counts; rate-limited ones are counted separately
    d = read_bag(bag)
    pose, w, ref = d.series['/pose'], d.series['/cmd/wrench'], d.series['/reference/pose']
    assert len(pose) == len(w) == 50 and len(ref) == 25
    assert list(pose.t) == list(w.t)
    assert abs(pose.t[1] - pose.t[0] - 0.01) < 1e-9


@pytest.mark.parametrize('kind', ['events', 'single'])
def test_both_executors_record_everything(ros_env, in_process_ros, tmp_path, kind):
    bag, res, _ = record(
        ros_env,
        tmp_path,
        [
            '--rate',
            '200',
            '--count',
            '100',
            '--content',
            'template',
            '--topics',
            'pose,imu,cmd/wrench',
        ],
        rec_params={'executor': kind},
    )
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == 300


def test_contract_list_is_the_default_topic_list():
    from vtol_tracking.bag.record import RecorderConfig

    cfg = RecorderConfig()
    assert [t.name for t in cfg.topics] == [s.name for s in contract.CONTRACT]
    assert all(t.msgtype for t in cfg.topics)


def test_receive_time_is_sim_time_under_use_sim_time(ros_env, in_process_ros, tmp_path):
    """Log times follow /clock, not the wall.

    The loadgen's clock is its stamps: 1 s + k * 20 ms.
    """
    import numpy as np

    from vtol_tracking.bag.read import read_bag

    bag, res, _ = record(
        ros_env,
        tmp_path,
        ['--rate', '50', '--count', '60', '--content', 'template', '--topics', 'pose,/clock'],
        rec_params={'use_sim_time': True},
    )
    pose = read_bag(bag).series['/pose']
    last_clock = res['start_ns'] + 59 * res['period_ns']
    assert pose.t_log_ns.max() <= last_clock  # never ahead of the simulated clock
    # sim time takes only the values /clock carried (0 before the first one), however late a
    # starved recorder takes the poses: never the wall's
    on_clock = np.isin(pose.t_log_ns, res['start_ns'] + res['period_ns'] * np.arange(60))
    assert np.all(on_clock | (pose.t_log_ns == 0))
    assert np.all(np.diff(pose.t_log_ns) >= 0)
    assert np.count_nonzero(on_clock) >= 0.9 * len(pose)


def test_header_timestamps_when_asked(ros_env, in_process_ros, tmp_path):
    from vtol_tracking.bag.read import read_bag

    bag, res, _ = record(
        ros_env,
        tmp_path,
        [
            '--rate',
            '100',
            '--count',
            '30',
            '--content',
            'template',
            '--topics',
            'pose,/clock,controller/status',
        ],
        rec_params={'timestamp_source': 'header'},
    )
    d = read_bag(bag)
    for s in d.series.values():
        assert list(s.t_log_ns) == list(s.t_ns) and len(s) == 30
    assert d.custom_data['vtol_tracking.timestamp_source'] == 'header'


def test_a_scenario_params_file_names_the_default_bag_directory(ros_env, in_process_ros, tmp_path):
    """Started with config/paper.yaml (as the launcher does): bags/paper-<UTC time>/, scenario in
    custom_data, and the file's run 'duration' does not stop the recorder."""
    import re

    from vtol_tracking.bag.read import read_bag

    from .helpers import REPO

    _, res, log = record(
        ros_env,
        tmp_path,
        ['--rate', '100', '--count', '20', '--content', 'template', '--topics', 'pose'],
        params_file=REPO / 'config' / 'paper.yaml',
        out='',
    )
    bags = list((tmp_path / 'bags').iterdir())
    assert len(bags) == 1 and re.fullmatch(r'paper-\d{8}T\d{6}Z', bags[0].name), bags
    d = read_bag(bags[0])
    assert d.custom_data['vtol_tracking.scenario'] == 'paper' and len(d.series['/pose']) == 20


def test_messages_no_executor_announced_are_polled_into_the_bag(in_process_ros, tmp_path):
    """The recorder's poll takes what waits in its reader queues: here nothing ever spins, so
    every message reaches the bag only through the poll (and the one before closing)."""
    import time

    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rosbags.rosbag2 import Reader

    from vtol_tracking.nodes.recorder import Recorder
    from vtol_tracking.ros import topics

    out = tmp_path / 'bag'
    rclpy.init(
        args=[
            'test',
            '--ros-args',
            '-p',
            f'output:={out}',
            '-p',
            "topics:=['pose:geometry_msgs/msg/PoseStamped']",
        ]
    )
    try:
        rec = Recorder()
        rec.setup()
        pub_node = rclpy.create_node('test_poll_publisher')
        pub = pub_node.create_publisher(PoseStamped, 'pose', topics.POSE.qos.profile())
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            rec.discover()  # pose is subscribed once its publisher shows
            time.sleep(0.05)
        assert pub.get_subscription_count() >= 1
        msg = PoseStamped()
        for k in range(60):
            msg.header.stamp.nanosec = k * 1_000_000
            pub.publish(msg)
        polled = 0
        while polled < 40 and time.monotonic() < deadline:
            polled += rec.poll()
            time.sleep(0.02)
        rec.finish()  # takes the rest, then closes the bag
        assert rec.topics['pose'].polled == 60
        pub_node.destroy_node()
        rec.destroy_node()
    finally:
        rclpy.try_shutdown()
    with Reader(out) as r:
        stamps = [int.from_bytes(raw[8:12], 'little') for _c, _t, raw in r.messages()]
    assert stamps == [k * 1_000_000 for k in range(60)]


def test_the_load_generator_alone_waits_until_the_recorder_has_matched_it(
    ros_env, in_process_ros, tmp_path
):
    """Without --go-file the load generator itself reads recorder/status and publishes only
    once every one of its publishers is matched there: nothing is lost to discovery."""
    from .helpers import start_loadgen

    watcher = StatusWatcher()
    rec = gen = None
    try:
        rec = start_recorder(ros_env, tmp_path, tmp_path / 'bag')
        gen = start_loadgen(
            ros_env,
            tmp_path,
            *['--rate', '100', '--count', '30', '--content', 'template', '--topics', 'pose,imu'],
        )
        assert gen.wait(TIMEOUT) == 0, gen.text()[-3000:]
        res = loadgen_result(gen)
        assert res['published'] == {'pose': 30, 'imu': 30}
        assert watcher.spin_until(
            lambda: (
                watcher.counts().get('/pose', 0) >= 30 and watcher.counts().get('/imu', 0) >= 30
            ),
            TIMEOUT,
            [rec],
        ), f'{watcher.counts()}\n{rec.text()[-3000:]}'
        assert stop(rec) == 0
    finally:
        watcher.close()
        for p in (gen, rec):
            if p is not None:
                p.kill()
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    counts = {
        t['topic_metadata']['name']: t['message_count']
        for t in meta['rosbag2_bagfile_information']['topics_with_message_count']
    }
    assert counts == {'/pose': 30, '/imu': 30}
