"""The recorder's ROS-free half (vtol_tracking.bag.record), without DDS: the write path with its
rate limits and timestamps, the status values, the closing report, and the parameters the
node declares through vtol_tracking.ros.params."""

from __future__ import annotations

import re

import pytest

from vtol_tracking.bag.record import (
    RecorderConfig,
    Recording,
    TopicRequest,
    config_from_parameters,
    custom_data,
    parse_rates,
)
from vtol_tracking.bag.write import WriterOptions, jazzy_typestore, make_qos
from vtol_tracking.ros import params

from .helpers import REPO

POSE = 'geometry_msgs/msg/PoseStamped'
_ROW = re.compile(r'^\| `(?P<name>[^`]+)` \|.*\| (?P<nodes>[a-z_, ]+) \|$')


def _pose_cdr(stamp_ns: int, x: float) -> bytes:
    ts = jazzy_typestore()
    T = ts.types
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    msg = T['geometry_msgs/msg/PoseStamped'](
        T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](sec, nsec), 'world'),
        T['geometry_msgs/msg/Pose'](
            T['geometry_msgs/msg/Point'](x, 0.0, 0.0),
            T['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0),
        ),
    )
    return bytes(ts.serialize_cdr(msg, 'geometry_msgs/msg/PoseStamped'))


def _record(tmp_path, cfg, stamps, receive_times=None):
    """Feed PoseStamped messages with these header stamps through the write path of a
    recording of /pose; returns (recording, connect calls, bag log times and x values)."""
    from rosbags.rosbag2 import Reader

    rec = Recording(cfg, tmp_path / 'bag', {'k': 'v'})
    st = rec.add(TopicRequest('pose', POSE), POSE, '/pose')
    clock = iter(receive_times or [])
    connects = []

    def connect(s):
        connects.append(s.resolved)
        return rec.declare(s, [make_qos(reliable=False)])

    on_message = rec.callback(st, lambda: next(clock), connect)
    for k, stamp in enumerate(stamps):
        on_message(_pose_cdr(stamp, float(k)))
    report = rec.close()
    ts = jazzy_typestore()
    with Reader(tmp_path / 'bag') as r:
        got = [
            (t, ts.deserialize_cdr(raw, c.msgtype).pose.position.x) for c, t, raw in r.messages()
        ]
    return rec, st, connects, got, report


def test_header_time_and_a_rate_limit_keep_the_first_message_of_each_bucket(tmp_path):
    """500 Hz stamps, limit 100 Hz: messages 0, 5, 10 ... are kept, stamped with their headers."""
    cfg = RecorderConfig(timestamp_source='header', rates=parse_rates(['pose=100']))
    stamps = [1_000_000_000 + k * 2_000_000 for k in range(50)]
    rec, st, connects, got, report = _record(tmp_path, cfg, stamps)
    assert got == [(stamps[k], float(k)) for k in range(0, 50, 5)]
    assert (st.count, st.skipped, st.last_stamp) == (10, 40, stamps[-1])
    assert connects == ['/pose']  # declared once, at the first message
    assert '      10  /pose (40 rate-limited)' in report and '10 messages' in report


def test_receive_time_is_what_the_clock_says_and_the_bucket_still_follows_the_header(tmp_path):
    """Receive times jitter; the rate limit still keeps stamps 0, 10, 20 ms (not arrivals)."""
    cfg = RecorderConfig(rates=parse_rates(['pose=100']))
    stamps = [k * 5_000_000 for k in range(6)]  # 200 Hz
    recv = [7_000_000_000 + k * 5_000_000 + (3_000_000 if k % 2 else 0) for k in range(6)]
    _rec, st, _c, got, _r = _record(tmp_path, cfg, stamps, recv)
    assert got == [(recv[0], 0.0), (recv[2], 2.0), (recv[4], 4.0)]
    assert st.skipped == 3


def test_status_values_say_what_the_launcher_waits_for(tmp_path):
    cfg = RecorderConfig(timestamp_source='header')
    rec = Recording(cfg, tmp_path / 'bag')
    st = rec.add(TopicRequest('pose', POSE), POSE, '/uav1/pose')
    rec.add(TopicRequest('/clock', 'rosgraph_msgs/msg/Clock'), 'rosgraph_msgs/msg/Clock', '/clock')
    assert st.kind == 'sensor' and rec.topics['/clock'].kind == 'sensor'
    on_message = rec.callback(st, lambda: 0, lambda s: rec.declare(s, [make_qos()]))
    for k in range(3):
        on_message(_pose_cdr(5_000_000_000 + k, 0.0))
    v = rec.status_values({'/uav1/pose': 2}, waiting=['battery'])
    assert v['count:/uav1/pose'] == '3' and v['last_stamp:/uav1/pose'] == '5000000002'
    assert v['publishers:/uav1/pose'] == '2' and v['publishers:/clock'] == '0'
    assert v['count:/clock'] == '0' and 'last_stamp:/clock' not in v  # nothing received yet
    assert v['messages'] == '3' and v['waiting_for_type'] == 'battery'
    assert v['output'] == str(tmp_path / 'bag') and v['late_messages'] == '0'
    assert 'rate_limited:/uav1/pose' not in v
    rec.close()


def test_max_duration_counts_ros_time_from_the_start(tmp_path):
    rec = Recording(RecorderConfig(duration_s=2.0), tmp_path / 'bag', started_ns=10**9)
    assert not rec.expired(2_999_999_999) and rec.expired(3_000_000_000)
    rec.close()
    forever = Recording(RecorderConfig(), tmp_path / 'bag2', started_ns=0)
    assert not forever.expired(10**18)
    forever.close()


def test_custom_data_records_how_the_bag_was_made():
    cfg = RecorderConfig(
        scenario='paper', timestamp_source='header', rates=parse_rates([], 'compact')
    )
    c = custom_data(cfg, True, '/uav1/recorder')
    assert c['vtol_tracking.scenario'] == 'paper'
    assert c['vtol_tracking.timestamp_source'] == 'header'
    assert c['vtol_tracking.use_sim_time'] == 'true'
    assert c['vtol_tracking.max_rates'].startswith('pose=100,imu=100,')
    assert custom_data(RecorderConfig(), False, '/r')['vtol_tracking.max_rates'] == 'none'


def test_declared_defaults_make_the_default_config():
    """The parameter table's defaults (what the node declares) give RecorderConfig()."""
    _specs, values, warnings = params.check_values(params.RECORDER, {})
    assert not warnings
    assert config_from_parameters(values) == RecorderConfig()


def test_parameters_become_the_config():
    _s, values, _w = params.check_values(
        params.RECORDER,
        {
            'topics': ['pose', 'battery:my_msgs/msg/Battery'],
            'extra_topics': ['imu'],
            'profile': 'compact',
            'max_rates': ['imu=200'],
            'chunk_size': 4096,
            'compression': 'none',
            'flush_interval': 2,  # an integer where a double is expected
            'reorder_window': 0.25,
            'max_duration': 5.0,
        },
    )
    cfg = config_from_parameters(values)
    assert cfg.topics == (
        TopicRequest('pose', 'geometry_msgs/msg/PoseStamped'),
        TopicRequest('battery', 'my_msgs/msg/Battery'),
        TopicRequest('imu', 'sensor_msgs/msg/Imu'),
    )
    assert cfg.max_rate('imu') == 200.0 and cfg.max_rate('pose') == 100.0
    assert cfg.writer == WriterOptions(compression='none', chunk_size=4096, reorder_window=0.25)
    assert cfg.flush_interval_s == 2.0 and cfg.duration_s == 5.0


@pytest.mark.parametrize(
    'key, value',
    [('flush_interval', 0.0), ('chunk_size', 10), ('queue_depth', 0), ('executor', 'multi')],
)
def test_out_of_range_parameters_name_themselves(key, value):
    with pytest.raises(params.ParameterError) as exc:
        params.check_values(params.RECORDER, {key: value})
    assert exc.value.name == key


@pytest.mark.parametrize('cfg', sorted(p.name for p in (REPO / 'config').glob('*.yaml')))
def test_shipped_configs_are_valid_for_the_recorder(cfg):
    """The launcher hands every node the scenario file; the recorder takes its scenario."""
    from vtol_tracking.config import parameters_from_yaml

    flat = parameters_from_yaml(REPO / 'config' / cfg, 'recorder')
    _s, values, warnings = params.check_values(params.RECORDER, flat)
    assert not warnings, warnings
    assert values['scenario'] == flat['scenario']


def test_the_readme_parameter_table_lists_the_recorder_parameters():
    rows = {}
    for line in (REPO / 'README.md').read_text().splitlines():
        m = _ROW.match(line)
        if m:
            rows.setdefault(m['name'], []).append(m['nodes'])
    for spec in params.RECORDER_PARAMETERS:
        assert 'recorder' in rows.get(spec.name, []), spec.name


def test_the_recorder_declares_its_parameters_with_descriptors(in_process_ros):
    """Through ros.params: empty string arrays stay string arrays (rclpy would type an empty
    list as bytes and refuse a later list of strings), ranges and read-only are set."""
    import rclpy
    from rclpy.parameter import Parameter

    ctx = rclpy.Context()
    rclpy.init(
        context=ctx,
        args=['x', '--ros-args', '-p', "exclude:=['/a*']", '-p', 'chunk_size:=4096'],
    )
    try:
        node = rclpy.create_node('recorder_params_test', context=ctx)
        values = params.declare(node, params.RECORDER)
        assert values['exclude'] == ['/a*'] and values['extra_topics'] == []
        assert values['chunk_size'] == 4096 and values['topics'][0] == 'pose'
        cfg = config_from_parameters(values)
        assert cfg.exclude == ('/a*',) and cfg.writer.chunk_size == 4096
        d = node.describe_parameter('extra_topics')
        assert d.type == Parameter.Type.STRING_ARRAY.value and d.read_only
        d = node.describe_parameter('flush_interval')
        assert d.floating_point_range[0].from_value == 0.01 and '[s]' in d.description
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
