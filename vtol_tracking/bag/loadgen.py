"""Publish every recorded topic with known content: the load of recorder tests and benchmarks.

    python -m vtol_tracking.bag.loadgen --rate 500 --duration 10 [--content template] [--json]

Message k of a topic is stamped ``start + k * period`` (``/clock``: its time), so a reader can
tell exactly which messages are missing. ``--content full`` builds real messages whose fields
are deterministic functions of (topic, k) (:func:`make_message`, used by the round-trip test to
know what was published); ``--content template`` publishes pre-serialized bytes with the stamp
patched in (cheap enough for 8.5 k msg/s from one Python process). ``--rate 0`` publishes as
fast as possible (round robin over the topics) for the saturation benchmark.

Topics, types and QoS are the topic table's (:mod:`vtol_tracking.ros.topics`): what the real
nodes publish with, pose/imu reliable (or best effort with ``--best-effort-sensors``),
reference/* transient local, path latched. Publishing starts once every publisher sees a
subscriber (the recorder) and the subscriber sees the publishers too: DDS discovery is not
symmetric. With ``--go-file`` the caller confirms the second half (it watches
``recorder/status`` itself) by creating the file; without it the load generator reads
``recorder/status`` and waits until it reports every topic's publisher matched.
At the end one JSON line gives the count published per topic.
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
import time

from ..ros import topics as table
from .contract import CONTRACT

#: The recorded topics (each has a header stamp, or /clock's time, right after the CDR
#: encapsulation header).
TOPICS = tuple(t.name for t in CONTRACT)
_STAMP = struct.Struct('<iI')


def _cls(msgtype: str):
    import importlib

    pkg, sub, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{sub}'), name)


def _set_stamp(stamp, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def _v3(v, a: float) -> None:
    v.x, v.y, v.z = a + 0.125, a - 0.25, 2.0 * a


def make_message(topic: str, k: int, stamp_ns: int):
    """Message k of ``topic`` (an rclpy message; fields are deterministic in (topic, k))."""
    spec = table.BY_NAME[topic]
    msg = _cls(spec.msgtype)()
    a = float(k) + 0.001 * (TOPICS.index(topic) + 1)
    if spec.msgtype == 'rosgraph_msgs/msg/Clock':
        _set_stamp(msg.clock, stamp_ns)
        return msg
    if spec.msgtype == 'rcl_interfaces/msg/ParameterEvent':
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

        _set_stamp(msg.stamp, stamp_ns)
        msg.node = '/controller'
        msg.new_parameters = [
            Parameter(
                name='gains.k_p',
                value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=a),
            )
        ]
        return msg
    _set_stamp(msg.header.stamp, stamp_ns)
    msg.header.frame_id = 'base_link' if spec.body_frame_header else 'world'
    t = spec.msgtype.rsplit('/', 1)[1]
    if t == 'PoseStamped':
        _v3(msg.pose.position, a)
        c, s = math.cos(0.01 * k), math.sin(0.01 * k)
        msg.pose.orientation.x, msg.pose.orientation.y = 0.0, 0.0
        msg.pose.orientation.z, msg.pose.orientation.w = s, c
    elif t == 'Imu':
        msg.orientation.w = 1.0
        _v3(msg.angular_velocity, a)
        _v3(msg.linear_acceleration, -a)
        msg.orientation_covariance[0] = -1.0
        msg.angular_velocity_covariance[4] = 0.5 + a
    elif t == 'TwistStamped':
        _v3(msg.twist.linear, a)
        _v3(msg.twist.angular, -a)
    elif t == 'AccelStamped':
        _v3(msg.accel.linear, a)
        _v3(msg.accel.angular, 0.5 * a)
    elif t == 'Vector3Stamped':
        _v3(msg.vector, a)
    elif t == 'QuaternionStamped':
        msg.quaternion.x, msg.quaternion.y, msg.quaternion.z, msg.quaternion.w = (
            0.0,
            0.0,
            math.sin(a),
            math.cos(a),
        )
    elif t == 'WrenchStamped':
        _v3(msg.wrench.force, a)
        _v3(msg.wrench.torque, 0.01 * a)
    elif t == 'Odometry':
        msg.child_frame_id = 'base_link'
        _v3(msg.pose.pose.position, a)
        msg.pose.pose.orientation.w = 1.0
        _v3(msg.twist.twist.linear, 0.5 * a)
        msg.pose.covariance[0] = a
    elif t == 'Path':
        PoseStamped = _cls('geometry_msgs/msg/PoseStamped')
        for i in range(4):
            p = PoseStamped()
            _set_stamp(p.header.stamp, stamp_ns + i * 1_000_000)
            p.header.frame_id = 'world'
            _v3(p.pose.position, a + i)
            p.pose.orientation.w = 1.0
            msg.poses.append(p)
    elif t == 'DiagnosticArray':
        DiagnosticStatus = _cls('diagnostic_msgs/msg/DiagnosticStatus')
        KeyValue = _cls('diagnostic_msgs/msg/KeyValue')
        st = DiagnosticStatus(
            level=DiagnosticStatus.OK, name=topic, message=f'k={k}', hardware_id='loadgen'
        )
        st.values = [KeyValue(key='k', value=str(k)), KeyValue(key='a', value=repr(a))]
        msg.status = [st]
    return msg


def _qos_for(topic: str, best_effort_sensors: bool):
    """The publisher QoS of the topic table; pose/imu best effort (depth 5) when asked."""
    spec = table.BY_NAME[topic]
    if best_effort_sensors and spec.record == 'sensor' and spec is not table.CLOCK:
        return table.SENSOR_IN.profile()
    return spec.qos.profile()


def _recorder_matched(node, names, deadline: float) -> bool:
    """Wait until ``recorder/status`` reports a matched publisher for every full name."""
    from diagnostic_msgs.msg import DiagnosticArray

    last: dict = {}

    def on_status(msg) -> None:
        if msg.status:
            last.update({kv.key: kv.value for kv in msg.status[0].values})

    import rclpy

    sub = node.create_subscription(
        DiagnosticArray, table.RECORDER_STATUS.name, on_status, table.STATUS.profile()
    )
    try:
        while time.monotonic() < deadline:
            if all(int(last.get(f'publishers:{n}', '0') or 0) >= 1 for n in names):
                return True
            rclpy.spin_once(node, timeout_sec=0.05)
        return False
    finally:
        node.destroy_subscription(sub)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='python -m vtol_tracking.bag.loadgen', description=__doc__.split('\n\n')[0]
    )
    ap.add_argument(
        '--rate', type=float, default=500.0, help='Hz per topic; 0 = as fast as possible'
    )
    ap.add_argument('--duration', type=float, default=2.0, help='s of publishing (wall clock)')
    ap.add_argument(
        '--count',
        type=int,
        default=0,
        help='stop after this many messages per topic (0: duration)',
    )
    ap.add_argument('--topics', default='all', help="comma-separated topic names or 'all'")
    ap.add_argument('--content', choices=('full', 'template'), default='full')
    ap.add_argument(
        '--best-effort-sensors', action='store_true', help='publish pose and imu best effort'
    )
    ap.add_argument('--start-ns', type=int, default=1_000_000_000, help='stamp of message 0 (ns)')
    ap.add_argument(
        '--wait', type=float, default=30.0, help='s to wait for subscribers before giving up'
    )
    ap.add_argument(
        '--linger',
        type=float,
        default=1.0,
        help='s to keep publishers alive after the last message',
    )
    ap.add_argument('--namespace', default='', help='node namespace (topics are relative)')
    ap.add_argument(
        '--go-file',
        help='after matching, wait until this file exists before publishing '
        '(lets the caller confirm the subscriber matched us too)',
    )
    a = ap.parse_args(argv)

    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from rclpy.signals import SignalHandlerOptions

    topics = (
        TOPICS if a.topics == 'all' else tuple(t.strip() for t in a.topics.split(',') if t.strip())
    )
    unknown = [t for t in topics if t not in TOPICS]
    if unknown:
        ap.error(f'unknown topics {unknown}; known: {", ".join(TOPICS)}')
    rclpy.init(args=['loadgen'], signal_handler_options=SignalHandlerOptions.NO)
    node = Node('loadgen', namespace=a.namespace or None)
    pubs = {
        t: node.create_publisher(
            _cls(table.BY_NAME[t].msgtype), t, _qos_for(t, a.best_effort_sensors)
        )
        for t in topics
    }
    deadline = time.monotonic() + a.wait
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        if time.monotonic() > deadline:
            missing = [t for t, p in pubs.items() if p.get_subscription_count() == 0]
            print(
                json.dumps({'error': f'no subscriber on {missing} after {a.wait} s'}), flush=True
            )
            return 2
        time.sleep(0.02)
    if a.go_file:
        from pathlib import Path

        while not Path(a.go_file).exists():
            if time.monotonic() > deadline:
                print(
                    json.dumps({'error': f'{a.go_file} did not appear within {a.wait} s'}),
                    flush=True,
                )
                return 2
            time.sleep(0.01)
    else:
        full = [node.resolve_topic_name(t) for t in topics]
        if not _recorder_matched(node, full, deadline):
            print(
                json.dumps(
                    {'error': f'recorder/status never showed {full} matched in {a.wait} s'}
                ),
                flush=True,
            )
            return 2

    period = 0 if a.rate <= 0 else int(round(1e9 / a.rate))
    tmpl = {t: bytearray(serialize_message(make_message(t, 0, a.start_ns))) for t in topics}
    counts = {t: 0 for t in topics}
    step = period or 1_000_000  # saturation: stamps still advance (1 ms) so they stay unique
    publish = {t: p.publish for t, p in pubs.items()}
    t0 = time.monotonic()
    end = t0 + a.duration
    k = 0
    try:
        while True:
            now = time.monotonic()
            if now >= end or (a.count and k >= a.count):
                break
            if period:
                due = int((now - t0) * a.rate) + 1
                if a.count:
                    due = min(due, a.count)
                if k >= due:
                    time.sleep(min(0.0005, max(0.0, t0 + k / a.rate - now)))
                    continue
            stamp = a.start_ns + k * step
            for t in topics:
                if a.content == 'full':
                    publish[t](make_message(t, k, stamp))
                else:
                    b = tmpl[t]
                    _STAMP.pack_into(b, 4, *divmod(stamp, 1_000_000_000))
                    publish[t](bytes(b))
                counts[t] += 1
            k += 1
        wall = time.monotonic() - t0
        time.sleep(a.linger)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(
        json.dumps(
            {
                'published': counts,
                'wall_s': wall,
                'period_ns': step,
                'start_ns': a.start_ns,
                'rate_hz': a.rate,
            }
        ),
        flush=True,
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
