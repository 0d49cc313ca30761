"""The raw CDR shortcut writes and reads exactly what rclpy's serialization does."""

from __future__ import annotations

import math

import pytest

rclpy_serialization = pytest.importorskip('rclpy.serialization')
from geometry_msgs.msg import (  # noqa: E402
    AccelStamped,
    PoseStamped,
    QuaternionStamped,
    TwistStamped,
    Vector3Stamped,
    WrenchStamped,
)
from nav_msgs.msg import Odometry  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from vtol_tracking.ros import cdr  # noqa: E402

serialize = rclpy_serialization.serialize_message
deserialize = rclpy_serialization.deserialize_message
FRAMES = ['', 'a', 'world', 'base_link', 'uav1/base_link', 'x' * 8, 'x' * 13]
NS = 12 * 1_000_000_000 + 345_678_901


def _stamp(m, frame):
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(NS, 1_000_000_000)
    m.header.frame_id = frame


@pytest.mark.parametrize('frame', FRAMES)
def test_packers_produce_what_rclpy_deserializes(frame):
    vals = (1.5, -2.25, 3.0, 0.1, -0.2, 0.3, 0.927)
    m = deserialize(cdr.StampedPacker(frame, 7).pack(NS, *vals), PoseStamped)
    assert m.header.frame_id == frame and (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(
        NS, 10**9
    )
    p, o = m.pose.position, m.pose.orientation
    assert (p.x, p.y, p.z, o.x, o.y, o.z, o.w) == vals
    w = deserialize(
        cdr.StampedPacker(frame, 6).pack(NS, 0.0, 0.0, 29.4, 0.1, 0.2, -0.3), WrenchStamped
    )
    assert (w.wrench.force.z, w.wrench.torque.x, w.wrench.torque.z) == (29.4, 0.1, -0.3)
    t = deserialize(
        cdr.StampedPacker(frame, 6).pack(NS, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0), TwistStamped
    )
    assert (t.twist.linear.y, t.twist.angular.z) == (2.0, 6.0)
    a = deserialize(
        cdr.StampedPacker(frame, 6).pack(NS, 1.0, 2.0, 3.0, 0.0, 0.0, 0.0), AccelStamped
    )
    assert a.accel.linear.z == 3.0
    q = deserialize(cdr.StampedPacker(frame, 4).pack(NS, 0.0, 0.0, 0.6, 0.8), QuaternionStamped)
    assert (q.quaternion.z, q.quaternion.w) == (0.6, 0.8)
    v = deserialize(cdr.StampedPacker(frame, 3).pack(NS, 7.0, 8.0, 9.0), Vector3Stamped)
    assert (v.vector.x, v.vector.y, v.vector.z) == (7.0, 8.0, 9.0)
    i = deserialize(
        cdr.ImuPacker(frame).pack(NS, (0.1, 0.2, 0.3, 0.9), (1.0, 2.0, 3.0), (4.0, 5.0, 6.0)), Imu
    )
    assert i.header.frame_id == frame
    assert (i.orientation.w, i.angular_velocity.y, i.linear_acceleration.z) == (0.9, 2.0, 6.0)
    assert list(i.angular_velocity_covariance) == [0.0] * 9


@pytest.mark.parametrize('frame', FRAMES)
def test_unpackers_read_what_rclpy_serializes(frame):
    m = PoseStamped()
    _stamp(m, frame)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = 1.0, 2.0, 3.0
    m.pose.orientation.z, m.pose.orientation.w = 0.6, 0.8
    assert cdr.unpack_pose_stamped(serialize(m)) == (NS, (1.0, 2.0, 3.0, 0.0, 0.0, 0.6, 0.8))
    i = Imu()
    _stamp(i, frame)
    i.orientation.w = 1.0
    i.orientation_covariance[0] = -1.0
    i.angular_velocity.x, i.angular_velocity.z = 0.5, -0.25
    assert cdr.unpack_imu_angular_velocity(serialize(i)) == (NS, (0.5, 0.0, -0.25))
    w = WrenchStamped()
    _stamp(w, frame)
    w.wrench.force.z, w.wrench.torque.y = 30.0, -1.0
    assert cdr.unpack_wrench_stamped(serialize(w)) == (NS, (0.0, 0.0, 30.0, 0.0, -1.0, 0.0))
    a = AccelStamped()
    _stamp(a, frame)
    a.accel.linear.y = 4.0
    assert cdr.unpack_vector3_stamped(serialize(a)) == (NS, (0.0, 4.0, 0.0))
    c = Clock()
    c.clock.sec, c.clock.nanosec = divmod(NS, 10**9)
    assert cdr.unpack_clock(serialize(c)) == NS
    assert cdr.unpack_clock(cdr.ClockPacker().pack(NS)) == NS
    assert deserialize(cdr.ClockPacker().pack(NS), Clock).clock.nanosec == NS % 10**9


@pytest.mark.parametrize('frame', FRAMES)
@pytest.mark.parametrize('child', ['', 'base_link', 'x' * 6])
def test_odometry_packs_and_unpacks_as_rclpy_serializes_it(frame, child):
    """Odometry has a second string (child_frame_id) before its float64s: both alignments."""
    pose7, twist6 = (1.0, 2.0, 3.0, 0.0, 0.0, 0.6, 0.8), (0.1, 0.2, 0.3, -1.0, -2.0, -3.0)
    m = deserialize(cdr.OdometryPacker(frame, child).pack(NS, pose7, twist6), Odometry)
    assert (m.header.frame_id, m.child_frame_id) == (frame, child)
    p, o, v, w = (
        m.pose.pose.position,
        m.pose.pose.orientation,
        m.twist.twist.linear,
        m.twist.twist.angular,
    )
    assert (p.x, p.y, p.z, o.x, o.y, o.z, o.w) == pose7
    assert (v.x, v.y, v.z, w.x, w.y, w.z) == twist6
    assert list(m.pose.covariance) == [0.0] * 36
    r = Odometry()
    _stamp(r, frame)
    r.child_frame_id = child
    r.pose.pose.position.y, r.twist.twist.angular.z = 5.0, -0.5
    ns, x = cdr.StampedUnpacker(49, strings=1).unpack(serialize(r))
    assert ns == NS and x[1] == 5.0 and x[48] == -0.5 and x[6] == 1.0  # w of the identity


def test_packed_bytes_equal_rclpy_bytes_up_to_padding():
    """Same length and same bytes except the header's alignment padding (rclpy leaves it unset)."""
    m = WrenchStamped()
    _stamp(m, 'world')
    m.wrench.force.z = 29.4
    ours = cdr.StampedPacker('world', 6).pack(NS, 0.0, 0.0, 29.4, 0.0, 0.0, 0.0)
    theirs = serialize(m)
    assert len(ours) == len(theirs)
    pad = range(4 + 12 + 6, 4 + 24)  # after 'world\0' up to the 8-byte boundary
    assert [b for k, b in enumerate(ours) if k not in pad] == [
        b for k, b in enumerate(theirs) if k not in pad
    ]


def test_big_endian_or_garbage_is_refused():
    with pytest.raises(cdr.CdrError):
        cdr.header(b'\x00\x00\x00\x00' + bytes(40))
    with pytest.raises(cdr.CdrError):
        cdr.StampedUnpacker(3).unpack(b'\x00\x00\x00\x00' + bytes(40))
    assert math.isnan(
        cdr.unpack_vector3_stamped(cdr.StampedPacker('w', 3).pack(0, math.nan, 0.0, 0.0))[1][0]
    )
