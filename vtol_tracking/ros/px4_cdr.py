"""CDR bytes of the bridges' hot-path messages: PX4's, MAVROS' AttitudeTarget, a whole Imu.

The same shortcut as :mod:`vtol_tracking.ros.cdr` (one ``struct`` call instead of rclpy's
message objects; PX4's float32 arrays would otherwise become numpy arrays on every message),
for the messages a bridge and the simulated autopilot exchange at the control rate.
test/ros/test_px4_cdr.py checks every packer byte for byte against rclpy's serializer and every
reader against rclpy's deserializer, on the vendored px4_msgs and mavros_msgs.

Layouts (XCDR1 little endian; alignment counted from the end of the 4-byte encapsulation
header; no padding after the last field), from the vendored .msg files:

* VehicleThrustSetpoint, VehicleTorqueSetpoint: uint64 timestamp, uint64 timestamp_sample,
  float32[3] xyz.
* VehicleAngularVelocity: uint64 timestamp, uint64 timestamp_sample, float32[3] xyz,
  float32[3] xyz_derivative.
* OffboardControlMode: uint64 timestamp, 7 bool (position, velocity, acceleration, attitude,
  body_rate, thrust_and_torque, direct_actuator).
* VehicleAttitudeSetpoint: uint64 timestamp, float32 yaw_sp_move_rate, float32[4] q_d,
  float32[3] thrust_body, bool reset_integral, bool fw_control_yaw_wheel.
* VehicleOdometry: uint64 timestamp, uint64 timestamp_sample, uint8 pose_frame, (3 pad),
  float32[3] position, float32[4] q, uint8 velocity_frame, (3 pad), float32[3] velocity,
  float32[3] angular_velocity, float32[3] position_variance, float32[3] orientation_variance,
  float32[3] velocity_variance, uint8 reset_counter, int8 quality.
* mavros_msgs/AttitudeTarget: std_msgs/Header, uint8 type_mask, (pad to 8), float64[4]
  orientation, float64[3] body_rate, float32 thrust.
"""

from __future__ import annotations

import struct

from ..errors import CdrError
from . import cdr

_ENCAP = b'\x00\x01\x00\x00'
_SETPOINT = struct.Struct('<4sQQ3f')
_ANGVEL = struct.Struct('<4sQQ3f3f')
_OCM = struct.Struct('<4sQ7?')
_ATT_SP = struct.Struct('<4sQf4f3f??')
_ODOM = struct.Struct('<4sQQB3x3f4fB3x3f3f3f3f3fBb')
# the packers pad to a multiple of 4 (the readers accept either)
_OCM_W = struct.Struct('<4sQ7?1x')
_ATT_SP_W = struct.Struct('<4sQf4f3f??2x')
_ODOM_W = struct.Struct('<4sQQB3x3f4fB3x3f3f3f3f3fBb2x')
_D3 = struct.Struct('<3d')
_D4 = struct.Struct('<4d')

#: OffboardControlMode flags in message order.
OCM_FLAGS = (
    'position',
    'velocity',
    'acceleration',
    'attitude',
    'body_rate',
    'thrust_and_torque',
    'direct_actuator',
)


def _check(buf, s: struct.Struct, name: str) -> None:
    if bytes(buf[:4]) != _ENCAP:
        raise CdrError(f'{name}: not little-endian XCDR1 (encapsulation {bytes(buf[:4]).hex()})')
    if len(buf) < s.size:
        raise CdrError(f'{name}: {len(buf)} bytes, expected {s.size}')


# --- VehicleThrustSetpoint / VehicleTorqueSetpoint -----------------------------------------------
def pack_setpoint(timestamp: int, timestamp_sample: int, xyz) -> bytes:
    """VehicleThrustSetpoint or VehicleTorqueSetpoint (same layout)."""
    return _SETPOINT.pack(_ENCAP, timestamp, timestamp_sample, *xyz)


def unpack_setpoint(buf) -> tuple:
    """-> (timestamp us, timestamp_sample us, (x, y, z))."""
    _check(buf, _SETPOINT, 'VehicleThrust/TorqueSetpoint')
    _, ts, tss, x, y, z = _SETPOINT.unpack_from(buf)
    return ts, tss, (x, y, z)


# --- VehicleAngularVelocity ----------------------------------------------------------------------
def pack_angular_velocity(timestamp: int, timestamp_sample: int, xyz, derivative=(0.0,) * 3):
    return _ANGVEL.pack(_ENCAP, timestamp, timestamp_sample, *xyz, *derivative)


def unpack_angular_velocity(buf) -> tuple:
    """-> (timestamp us, timestamp_sample us, xyz body FRD rad/s)."""
    _check(buf, _ANGVEL, 'VehicleAngularVelocity')
    v = _ANGVEL.unpack_from(buf)
    return v[1], v[2], v[3:6]


# --- OffboardControlMode -------------------------------------------------------------------------
def pack_offboard_control_mode(timestamp: int, **flags) -> bytes:
    """Flags by name (:data:`OCM_FLAGS`), default False."""
    unknown = set(flags) - set(OCM_FLAGS)
    if unknown:
        raise ValueError(f'unknown OffboardControlMode flags {sorted(unknown)}')
    return _OCM_W.pack(_ENCAP, timestamp, *(bool(flags.get(f, False)) for f in OCM_FLAGS))


def unpack_offboard_control_mode(buf) -> tuple:
    """-> (timestamp us, the first flag set (its name) or None)."""
    _check(buf, _OCM, 'OffboardControlMode')
    v = _OCM.unpack_from(buf)
    for name, on in zip(OCM_FLAGS, v[2:]):
        if on:
            return v[1], name
    return v[1], None


# --- VehicleAttitudeSetpoint ---------------------------------------------------------------------
def pack_attitude_setpoint(timestamp: int, yaw_sp_move_rate: float, q_d, thrust_body) -> bytes:
    """reset_integral and fw_control_yaw_wheel are False."""
    return _ATT_SP_W.pack(_ENCAP, timestamp, yaw_sp_move_rate, *q_d, *thrust_body, False, False)


def unpack_attitude_setpoint(buf) -> tuple:
    """-> (timestamp us, yaw_sp_move_rate, q_d (w, x, y, z), thrust_body (3,))."""
    _check(buf, _ATT_SP, 'VehicleAttitudeSetpoint')
    v = _ATT_SP.unpack_from(buf)
    return v[1], v[2], v[3:7], v[7:10]


# --- VehicleOdometry -----------------------------------------------------------------------------
def pack_odometry(
    timestamp: int,
    timestamp_sample: int,
    position,
    q,
    velocity=(float('nan'),) * 3,
    angular_velocity=(float('nan'),) * 3,
    pose_frame: int = 1,
    velocity_frame: int = 1,
    variances=((0.0,) * 3, (0.0,) * 3, (0.0,) * 3),
    reset_counter: int = 0,
    quality: int = 0,
) -> bytes:
    """VehicleOdometry; frames default to NED (1); variances (position, orientation,
    velocity)."""
    pv, ov, vv = variances
    return _ODOM_W.pack(
        _ENCAP,
        timestamp,
        timestamp_sample,
        pose_frame,
        *position,
        *q,
        velocity_frame,
        *velocity,
        *angular_velocity,
        *pv,
        *ov,
        *vv,
        reset_counter,
        quality,
    )


def unpack_odometry(buf) -> tuple:
    """-> (timestamp us, timestamp_sample us, pose_frame, position (3,), q (w, x, y, z),
    angular_velocity (3,) body FRD)."""
    _check(buf, _ODOM, 'VehicleOdometry')
    v = _ODOM.unpack_from(buf)
    return v[1], v[2], v[3], v[4:7], v[7:11], v[15:18]


# --- mavros_msgs/AttitudeTarget ------------------------------------------------------------------
class AttitudeTargetPacker:
    """mavros_msgs/AttitudeTarget with a fixed frame_id: ``pack(ns, type_mask, q, rate, T)``."""

    def __init__(self, frame_id: str):
        name = frame_id.encode() + b'\x00'
        end = 12 + len(name) + 1  # + type_mask
        pad = ((end + 7) & ~7) - end
        self._struct = struct.Struct(f'<4siII{len(name)}sB{pad}x4d3df')
        self._name = name

    def pack(self, ns: int, type_mask: int, q, body_rate, thrust: float) -> bytes:
        sec, nsec = divmod(ns, 1_000_000_000)
        return self._struct.pack(
            _ENCAP, sec, nsec, len(self._name), self._name, type_mask, *q, *body_rate, thrust
        )


def unpack_attitude_target(buf) -> tuple:
    """-> (stamp ns, type_mask, orientation (x, y, z, w), body_rate (3,), thrust)."""
    ns, _ = cdr.header(buf)
    n = struct.unpack_from('<I', buf, 12)[0]
    o = 4 + 12 + n  # type_mask right after the frame id
    mask = buf[o]
    d = 4 + (((o - 4 + 1) + 7) & ~7)
    q = _D4.unpack_from(buf, d)
    w = _D3.unpack_from(buf, d + 32)
    (thrust,) = struct.unpack_from('<f', buf, d + 56)
    return ns, mask, q, w, thrust


# --- sensor_msgs/Imu, every vector (cmd/attitude_target) -----------------------------------------
def unpack_imu(buf) -> tuple:
    """sensor_msgs/Imu bytes -> (ns, orientation (x, y, z, w), angular_velocity (3,),
    linear_acceleration (3,)); the covariances are skipped."""
    ns, off = cdr.header(buf)
    return (
        ns,
        _D4.unpack_from(buf, off),
        _D3.unpack_from(buf, off + 13 * 8),
        _D3.unpack_from(buf, off + 25 * 8),
    )
