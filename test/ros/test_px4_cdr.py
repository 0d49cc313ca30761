"""The bridges' CDR shortcut (vtol_tracking.ros.px4_cdr) against rclpy's serializer, on the
vendored px4_msgs and mavros_msgs: what we pack, rclpy reads field for field (float32 rounding
included) with the serialized length; what rclpy writes, we read; the bytes are rclpy's except
the alignment padding (rclpy leaves it uninitialized, we write zeros)."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

rclpy_serialization = pytest.importorskip('rclpy.serialization')

from vtol_tracking import interfaces  # noqa: E402
from vtol_tracking.ros import px4_cdr  # noqa: E402

serialize = rclpy_serialization.serialize_message
deserialize = rclpy_serialization.deserialize_message


@pytest.fixture(scope='module')
def px4():
    if interfaces.find_install() is None and not interfaces.available('px4_msgs'):
        pytest.skip('the vendored messages are not built (make interfaces)')
    return interfaces.import_msgs('px4_msgs')


@pytest.fixture(scope='module')
def mavros():
    if interfaces.find_install() is None and not interfaces.available('mavros_msgs'):
        pytest.skip('the vendored messages are not built (make interfaces)')
    return interfaces.import_msgs('mavros_msgs')


def f32(x):
    return struct.unpack('<f', struct.pack('<f', x))[0]


def test_thrust_and_torque_setpoints(px4):
    b = px4_cdr.pack_setpoint(1_234_567, 1_234_000, (0.1, -0.2, -0.7))
    for cls in (px4.VehicleThrustSetpoint, px4.VehicleTorqueSetpoint):
        m = deserialize(b, cls)
        assert (m.timestamp, m.timestamp_sample) == (1_234_567, 1_234_000)
        assert m.xyz.tolist() == [f32(0.1), f32(-0.2), f32(-0.7)]
        assert len(b) == len(serialize(m)) and b == serialize(m)  # no padding here
        ref = cls(timestamp=7, timestamp_sample=5, xyz=np.array([1, -2, 3], dtype=np.float32))
        assert px4_cdr.unpack_setpoint(serialize(ref)) == (7, 5, (1.0, -2.0, 3.0))


@pytest.mark.parametrize('flag', px4_cdr.OCM_FLAGS)
def test_offboard_control_mode(px4, flag):
    b = px4_cdr.pack_offboard_control_mode(42_000_000, **{flag: True})
    m = deserialize(b, px4.OffboardControlMode)
    assert m.timestamp == 42_000_000
    assert [getattr(m, f) for f in px4_cdr.OCM_FLAGS] == [f == flag for f in px4_cdr.OCM_FLAGS]
    assert len(b) == len(serialize(m))
    assert px4_cdr.unpack_offboard_control_mode(serialize(m)) == (42_000_000, flag)
    assert px4_cdr.unpack_offboard_control_mode(serialize(px4.OffboardControlMode())) == (0, None)
    with pytest.raises(ValueError, match='unknown'):
        px4_cdr.pack_offboard_control_mode(0, thrust=True)


def test_attitude_setpoint(px4):
    q = (0.5, 0.5, -0.5, 0.5)
    b = px4_cdr.pack_attitude_setpoint(9, -0.25, q, (0.0, 0.0, -0.6))
    m = deserialize(b, px4.VehicleAttitudeSetpoint)
    assert m.timestamp == 9 and m.yaw_sp_move_rate == -0.25
    assert m.q_d.tolist() == list(q) and m.thrust_body.tolist() == [0.0, 0.0, f32(-0.6)]
    assert not m.reset_integral and not m.fw_control_yaw_wheel
    assert len(b) == len(serialize(m))
    ts, yaw, q2, t2 = px4_cdr.unpack_attitude_setpoint(serialize(m))
    assert (ts, yaw, q2, t2) == (9, -0.25, q, (0.0, 0.0, f32(-0.6)))


def test_angular_velocity(px4):
    b = px4_cdr.pack_angular_velocity(11, 10, (0.1, 0.2, 0.3))
    m = deserialize(b, px4.VehicleAngularVelocity)
    assert (m.timestamp, m.timestamp_sample) == (11, 10)
    assert (
        m.xyz.tolist() == [f32(0.1), f32(0.2), f32(0.3)] and m.xyz_derivative.tolist() == [0] * 3
    )
    assert b == serialize(m)
    assert px4_cdr.unpack_angular_velocity(serialize(m)) == (11, 10, tuple(m.xyz.tolist()))


def test_odometry(px4):
    nan = float('nan')
    b = px4_cdr.pack_odometry(
        20, 19, (1.0, 2.0, -3.0), (0.5, 0.5, 0.5, 0.5), (0.1, 0.2, 0.3), (nan, 0.0, 1.0)
    )
    m = deserialize(b, px4.VehicleOdometry)
    assert (m.timestamp, m.timestamp_sample, m.pose_frame, m.velocity_frame) == (20, 19, 1, 1)
    assert m.position.tolist() == [1.0, 2.0, -3.0] and m.q.tolist() == [0.5] * 4
    assert m.velocity.tolist() == [f32(0.1), f32(0.2), f32(0.3)]
    assert math.isnan(m.angular_velocity[0]) and m.angular_velocity[2] == 1.0
    assert (m.reset_counter, m.quality) == (0, 0) and len(b) == len(serialize(m))
    ref = px4.VehicleOdometry(
        timestamp=5,
        timestamp_sample=4,
        pose_frame=2,
        position=np.array([1, 2, 3], dtype=np.float32),
        q=np.array([1, 0, 0, 0], dtype=np.float32),
        angular_velocity=np.array([7, 8, 9], dtype=np.float32),
        quality=-3,
    )
    got = px4_cdr.unpack_odometry(serialize(ref))
    assert got == (5, 4, 2, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0), (7.0, 8.0, 9.0))


@pytest.mark.parametrize('frame', ['', 'a', 'ab', 'base_link', 'uav1/base_link', 'x' * 13])
def test_attitude_target(mavros, frame):
    ns = 3_000_000_005
    b = px4_cdr.AttitudeTargetPacker(frame).pack(ns, 7, (0.1, 0.2, 0.3, 0.9), (0.4, 0.5, 0.6), 0.3)
    m = deserialize(b, mavros.AttitudeTarget)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (3, 5, frame)
    assert m.type_mask == 7 and m.thrust == f32(0.3)
    o, r = m.orientation, m.body_rate
    assert (o.x, o.y, o.z, o.w, r.x, r.y, r.z) == (0.1, 0.2, 0.3, 0.9, 0.4, 0.5, 0.6)
    assert len(b) == len(serialize(m))
    assert px4_cdr.unpack_attitude_target(serialize(m)) == (
        ns,
        7,
        (0.1, 0.2, 0.3, 0.9),
        (0.4, 0.5, 0.6),
        f32(0.3),
    )


@pytest.mark.parametrize('frame', ['', 'base_link', 'uav1/base_link'])
def test_whole_imu(frame):
    from sensor_msgs.msg import Imu

    from vtol_tracking.ros import cdr

    b = cdr.ImuPacker(frame).pack(7_000_000_001, (0.1, 0.2, 0.3, 0.9), (1, 2, 3), (4, 5, 6))
    assert px4_cdr.unpack_imu(b) == (7_000_000_001, (0.1, 0.2, 0.3, 0.9), (1, 2, 3), (4, 5, 6))
    m = Imu()
    m.header.frame_id = frame
    m.orientation.x, m.angular_velocity.y, m.linear_acceleration.z = 0.5, -1.0, 9.0
    _, q, w, a = px4_cdr.unpack_imu(serialize(m))
    assert q == (0.5, 0.0, 0.0, 1.0) and w == (0.0, -1.0, 0.0) and a == (0.0, 0.0, 9.0)


def test_a_foreign_encoding_is_refused(px4):
    from vtol_tracking.errors import CdrError

    b = bytearray(px4_cdr.pack_setpoint(1, 1, (0.0, 0.0, 0.0)))
    b[1] = 0  # big endian
    with pytest.raises(CdrError, match='XCDR1'):
        px4_cdr.unpack_setpoint(bytes(b))
    with pytest.raises(CdrError, match='bytes'):
        px4_cdr.unpack_odometry(px4_cdr.pack_setpoint(1, 1, (0.0, 0.0, 0.0)))
