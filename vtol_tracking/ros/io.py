"""One table-driven path for the nodes' hot topics: raw CDR bytes or rclpy messages, same values.

Every hot-path message here is a ``std_msgs/Header`` followed by float64 fields. The table
:data:`LAYOUTS` gives, per type, the message fields in CDR order; :class:`Input` hands a
handler ``(stamp ns, values, frame_id)`` whether the subscription is raw (``raw_io: true``:
:mod:`vtol_tracking.ros.cdr` reads the bytes with one struct call) or not (the same fields read
from the rclpy message), and :class:`Output` publishes ``(stamp ns, *values)`` either way.
Values are in the message's own frame (REP-103); conversions to the paper's frames are
:mod:`vtol_tracking.ros.convert`'s.
"""

from __future__ import annotations

import operator
import struct

from . import cdr
from .topics import Topic


def _v(prefix: str) -> tuple:
    return (f'{prefix}.x', f'{prefix}.y', f'{prefix}.z')


#: msgtype -> (fields in CDR order after the header, doubles to skip before them in raw reads)
LAYOUTS: dict = {
    'geometry_msgs/msg/PoseStamped': (
        (*_v('pose.position'), *_v('pose.orientation'), 'pose.orientation.w'),
        0,
    ),
    'geometry_msgs/msg/Vector3Stamped': (_v('vector'), 0),
    'geometry_msgs/msg/AccelStamped': ((*_v('accel.linear'), *_v('accel.angular')), 0),
    'geometry_msgs/msg/TwistStamped': ((*_v('twist.linear'), *_v('twist.angular')), 0),
    'geometry_msgs/msg/WrenchStamped': ((*_v('wrench.force'), *_v('wrench.torque')), 0),
    'geometry_msgs/msg/QuaternionStamped': ((*_v('quaternion'), 'quaternion.w'), 0),
    # Imu: orientation (4) and its covariance (9) come first
    'sensor_msgs/msg/Imu': (_v('angular_velocity'), 13),
}


def raw_decoder(msgtype: str, n: int | None = None, frame: bool = False):
    """``decode(buf) -> (stamp ns, values, frame_id or None)`` of CDR bytes of ``msgtype``
    (a :data:`LAYOUTS` type): the first ``n`` fields (default all) with one struct call. What a
    raw :class:`Input` hands its handler, and what ``vtol-tracking replay`` reads a bag with.
    Raises :class:`vtol_tracking.errors.CdrError` on bytes that are not little-endian XCDR1."""
    fields, skip = LAYOUTS[msgtype]
    n = len(fields) if n is None else n
    unpack = struct.Struct(f'<{n}d').unpack_from
    off = 8 * skip
    header, frame_id = cdr.header, cdr.frame_id

    def decode(buf):
        ns, o = header(buf)
        return ns, unpack(buf, o + off), frame_id(buf) if frame else None

    return decode


class Input:
    """A subscription that calls ``handler(ns, values, frame_id)``.

    ``n``: how many of the layout's fields to read (e.g. 3: the linear part of an
    AccelStamped). ``frame``: also pass the header's frame_id (else None). ``qos``: a
    :class:`~vtol_tracking.ros.topics.Qos` (default: the topic's subscriber QoS).
    """

    def __init__(
        self,
        node,
        topic: Topic,
        handler,
        raw: bool,
        n: int | None = None,
        frame: bool = False,
        qos=None,
        event_callbacks=None,
        name: str | None = None,
    ):
        fields, _ = LAYOUTS[topic.msgtype]
        n = len(fields) if n is None else n
        self.topic = topic
        if raw:
            decode = raw_decoder(topic.msgtype, n, frame)

            def callback(buf):
                handler(*decode(buf))
        else:
            get = operator.attrgetter(*fields[:n])

            def callback(msg):
                st = msg.header.stamp
                handler(
                    st.sec * 1_000_000_000 + st.nanosec,
                    get(msg),
                    msg.header.frame_id if frame else None,
                )

        kw = {'raw': raw}
        if event_callbacks is not None:
            kw['event_callbacks'] = event_callbacks
        self.sub = node.create_subscription(
            topic.msg_class(), name or topic.name, callback, (qos or topic.sub_qos).profile(), **kw
        )

    def publisher_count(self) -> int:
        return self.sub.get_publisher_count()


class Output:
    """A publisher of ``(ns, *values)`` with a fixed frame_id (raw CDR or rclpy message)."""

    def __init__(
        self,
        node,
        topic: Topic,
        frame_id: str,
        raw: bool,
        qos=None,
        name: str | None = None,
        publisher=None,
    ):
        fields, skip = LAYOUTS[topic.msgtype]
        self.topic = topic
        self.pub = publisher or node.create_publisher(
            topic.msg_class(), name or topic.name, (qos or topic.qos).profile()
        )
        if topic.msgtype == 'sensor_msgs/msg/Imu':
            self._imu = cdr.ImuPacker(frame_id) if raw else None
        elif raw:
            self._pack = cdr.StampedPacker(frame_id, len(fields)).pack
        if raw:
            # rclpy's Publisher.publish checks the type and enters the handle for every call;
            # bytes go straight to the rcl publisher (nodes publish from their executor thread)
            self._publish_raw = self.pub.handle.publish_raw
        self.raw = raw
        if not raw:
            self.msg = topic.msg_class()
            self.msg.header.frame_id = frame_id
            self._setters = [_setter(f) for f in fields]

    def publish(self, ns: int, *values) -> None:
        """Values in the layout's field order (Imu: orientation 4, angular velocity 3, linear
        acceleration 3)."""
        if self.topic.msgtype == 'sensor_msgs/msg/Imu':
            self.publish_imu(ns, values[0:4], values[4:7], values[7:10])
            return
        if self.raw:
            self._publish_raw(self._pack(ns, *values))
            return
        m = self.msg
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        for s, v in zip(self._setters, values):
            s(m, v)
        self.pub.publish(m)

    def publish_imu(self, ns: int, q, w, a) -> None:
        if self._imu is not None:
            self._publish_raw(self._imu.pack(ns, q, w, a))
            return
        m = self.msg
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        o = m.orientation
        o.x, o.y, o.z, o.w = q
        av, la = m.angular_velocity, m.linear_acceleration
        av.x, av.y, av.z = w
        la.x, la.y, la.z = a
        self.pub.publish(m)

    def subscription_count(self) -> int:
        return self.pub.get_subscription_count()


def _setter(path: str):
    parent, _, attr = path.rpartition('.')
    get = operator.attrgetter(parent)

    def set_(msg, v):
        setattr(get(msg), attr, float(v))

    return set_
