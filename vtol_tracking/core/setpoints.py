"""What the bridges send and receive, as numbers: PX4 and MAVROS fields <-> REP-103 quantities.

Pure functions on Python floats (the bridges' control path), no ROS. Frame and quaternion-order
changes go through :mod:`vtol_tracking.core.frames`, normalization through
:class:`vtol_tracking.core.actuators.ActuatorModel`. The message layouts are those of the
vendored px4_msgs (release/1.16) and mavros_msgs (ros2, 2.12) in interfaces/.

PX4 (uXRCE-DDS, /fmu/out and /fmu/in):

* VehicleOdometry: position in NED (pose_frame 1) or a world-fixed FRD frame of arbitrary
  heading (2), q = body FRD -> that frame as (w, x, y, z), timestamps in us; "NaN if invalid".
  -> :func:`odometry_to_pose`: REP-103 world (ENU-like: x, y swapped, z up) and body FLU.
* VehicleAngularVelocity.xyz and VehicleOdometry.angular_velocity: body FRD rad/s ->
  :func:`angular_velocity_to_flu`.
* VehicleThrustSetpoint / VehicleTorqueSetpoint: normalized body FRD (ActuatorModel.to_px4).
* VehicleAttitudeSetpoint: q_d body FRD -> NED (w, x, y, z), thrust_body normalized FRD,
  yaw_sp_move_rate (rad/s about NED down, a feed-forward; PX4 takes no roll/pitch rates here)
  -> :func:`attitude_setpoint`.
* VehicleCommand: arm/disarm and the Offboard mode -> :func:`arm_command`,
  :func:`offboard_command`.

MAVROS (mavros_msgs/AttitudeTarget on setpoint_raw/attitude): orientation body FLU -> world ENU
as geometry_msgs (x, y, z, w) and body_rate in FLU - MAVROS itself converts both to NED/FRD -
thrust in [0, 1], type_mask bits IGNORE_* -> :func:`attitude_target`.
"""

from __future__ import annotations

import math

from .actuators import ActuatorModel
from .frames import (
    enu_to_ned_fast,
    flu_to_frd_fast,
    frd_to_flu_fast,
    ned_to_enu_fast,
    quat_enu_flu_to_ned_frd_wxyz_fast,
    quat_ned_frd_wxyz_to_enu_flu_fast,
)
from .rotation import to_body_scalar, to_world_scalar, yaw_scalar

# --- PX4 constants (px4_msgs release/1.16, PX4 commander) ---------------------------------------
VEHICLE_CMD_COMPONENT_ARM_DISARM = 400
VEHICLE_CMD_DO_SET_MODE = 176
#: DO_SET_MODE param1: MAV_MODE_FLAG_CUSTOM_MODE_ENABLED; param2: PX4_CUSTOM_MAIN_MODE_OFFBOARD
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6
#: VehicleCommandAck.result names
ACK_RESULTS = {
    0: 'accepted',
    1: 'temporarily rejected',
    2: 'denied',
    3: 'unsupported',
    4: 'failed',
    5: 'in progress',
    6: 'cancelled',
}
#: VehicleOdometry.pose_frame values the bridge accepts (NED; FRD world of arbitrary heading)
POSE_FRAME_NED, POSE_FRAME_FRD = 1, 2
#: VehicleStatus.arming_state
ARMING_STATE_DISARMED, ARMING_STATE_ARMED = 1, 2

# --- MAVROS AttitudeTarget.type_mask -------------------------------------------------------------
IGNORE_ROLL_RATE, IGNORE_PITCH_RATE, IGNORE_YAW_RATE = 1, 2, 4
IGNORE_THRUST, IGNORE_ATTITUDE = 64, 128
IGNORE_BODY_RATES = IGNORE_ROLL_RATE | IGNORE_PITCH_RATE | IGNORE_YAW_RATE


def finite(*vals) -> bool:
    """True if every value is finite (one sum: NaN and inf propagate)."""
    s = sum(vals)
    return s - s == 0.0


# --- PX4 -> REP-103 ------------------------------------------------------------------------------
def odometry_to_pose(position, q) -> tuple | None:
    """VehicleOdometry position (NED, m) and q (body FRD -> NED, (w, x, y, z)) -> REP-103 pose
    values (x, y, z, qx, qy, qz, qw): world ENU-like, body FLU -> world.

    Returns None when PX4 marks the pose invalid (a NaN position or q[0]).
    """
    x, y, z = position
    w, qx, qy, qz = q
    if not finite(x, y, z, w, qx, qy, qz):
        return None
    return (*ned_to_enu_fast(x, y, z), *quat_ned_frd_wxyz_to_enu_flu_fast(w, qx, qy, qz))


def angular_velocity_to_flu(xyz_frd) -> tuple | None:
    """Body rate FRD (rad/s) -> FLU (rad/s); None if not finite (PX4's 'invalid')."""
    x, y, z = xyz_frd
    if not finite(x, y, z):
        return None
    return frd_to_flu_fast(x, y, z)


def us_to_ns(us: int) -> int:
    """A PX4 timestamp (us) as a ROS stamp (ns)."""
    return int(us) * 1000


def ns_to_us(ns: int) -> int:
    """A ROS stamp (ns) as a PX4 timestamp (us), to the nearest us."""
    return (int(ns) + 500) // 1000


# --- REP-103 -> PX4 (the simulated autopilot's outputs) ------------------------------------------
def pose_to_odometry(p_enu, q_xyzw) -> tuple:
    """REP-103 position (m) and attitude (body FLU -> world ENU, x y z w) -> VehicleOdometry
    (position NED, q body FRD -> NED as (w, x, y, z))."""
    return enu_to_ned_fast(*p_enu), quat_enu_flu_to_ned_frd_wxyz_fast(*q_xyzw)


def velocity_to_ned(v_enu) -> tuple:
    """World velocity ENU -> NED (m/s)."""
    return enu_to_ned_fast(*v_enu)


def angular_velocity_to_frd(w_flu) -> tuple:
    """Body rate FLU -> FRD (rad/s)."""
    return flu_to_frd_fast(*w_flu)


# --- attitude setpoints --------------------------------------------------------------------------
def attitude_setpoint(q_d, omega_d, thrust: float, model: ActuatorModel) -> tuple:
    """A controller's (Q_d, omega_d, T) -> VehicleAttitudeSetpoint fields.

    q_d : (x, y, z, w) desired attitude, body FLU -> world ENU; omega_d : (3,) rad/s, desired
    body rate (FLU, in the desired body frame); thrust : N along body +z.

    Returns ``(q_d_wxyz, thrust_body, yaw_sp_move_rate, clipped)``: q_d body FRD -> NED as PX4's
    (w, x, y, z); thrust_body = (0, 0, -T / max_thrust) clipped to [-1, 1]; the rate about NED
    down of omega_d (the yaw feed-forward PX4 applies; it takes no roll or pitch rates here);
    clipped = 1 if the thrust was clipped.
    """
    thrust_frd, _, clipped = model.to_px4_fast(thrust, 0.0, 0.0, 0.0)
    up = to_world_scalar(q_d, omega_d)[2]  # about world ENU z (up)
    yaw_rate = enu_to_ned_fast(0.0, 0.0, up)[2]
    return quat_enu_flu_to_ned_frd_wxyz_fast(*q_d), thrust_frd, yaw_rate, clipped


def attitude_setpoint_to_target(q_d_wxyz, thrust_body, yaw_rate: float, model: ActuatorModel):
    """VehicleAttitudeSetpoint fields -> (q_d (x, y, z, w) body FLU -> world ENU, thrust N,
    yaw rate about world ENU z (rad/s), clipped): what a simulated PX4 flies."""
    thrust, _, clipped = model.from_px4_fast(thrust_body, (0.0, 0.0, 0.0))
    yaw = float(yaw_rate) if finite(yaw_rate) else 0.0  # NaN: no feed-forward
    return (
        quat_ned_frd_wxyz_to_enu_flu_fast(*q_d_wxyz),
        thrust,
        ned_to_enu_fast(0.0, 0.0, yaw)[2],
        clipped,
    )


def attitude_target(
    q_d, omega_d, thrust: float, model: ActuatorModel, body_rates: bool = True
) -> tuple:
    """A controller's (Q_d, omega_d, T) -> mavros_msgs/AttitudeTarget fields.

    Returns ``(type_mask, orientation (x, y, z, w), body_rate (3,), thrust, clipped)``:
    orientation = Q_d (body FLU -> world ENU) and body_rate = omega_d (FLU), as MAVROS takes
    them; thrust = T / max_thrust clipped to [0, 1]; type_mask = 0 (attitude, body rates and
    thrust all used) with ``body_rates``, else IGNORE_ROLL_RATE | IGNORE_PITCH_RATE |
    IGNORE_YAW_RATE (= 7).
    """
    t, clipped = model.to_attitude_target_thrust(thrust)
    mask = 0 if body_rates else IGNORE_BODY_RATES
    return mask, tuple(q_d), tuple(omega_d), t, clipped


def attitude_target_decode(type_mask: int, orientation, body_rate, thrust, model: ActuatorModel):
    """AttitudeTarget fields -> (q_d (x, y, z, w) or None, body rates FLU (3,) with ignored axes
    0, thrust N or None, clipped): what a simulated autopilot flies (None: ignored)."""
    q = None if type_mask & IGNORE_ATTITUDE else tuple(orientation)
    w = tuple(
        0.0 if type_mask & bit else float(v)
        for bit, v in zip((IGNORE_ROLL_RATE, IGNORE_PITCH_RATE, IGNORE_YAW_RATE), body_rate)
    )
    if type_mask & IGNORE_THRUST:
        return q, w, None, False
    T, clipped = model.from_attitude_target_thrust(thrust)
    return q, w, T, clipped


def yaw_rate_up(q_xyzw, omega_flu) -> float:
    """The rate (rad/s) about world ENU z of a body rate omega_flu at attitude q_xyzw."""
    return to_world_scalar(q_xyzw, omega_flu)[2]


def body_rate_of_yaw(q_xyzw, yaw_rate_up: float) -> tuple:
    """The body rate (FLU) of a rotation about world ENU z at yaw_rate_up, at attitude q_xyzw:
    how PX4 applies a yaw feed-forward (mc_att_control projects it on the body axes)."""
    return to_body_scalar(q_xyzw, (0.0, 0.0, yaw_rate_up))


# --- commands ------------------------------------------------------------------------------------
def arm_command(arm: bool) -> tuple:
    """(command, param1, param2, param3) of VehicleCommand to arm (param1 = 1) or disarm (0).

    Not forced (param2 = 0): PX4 refuses to disarm in the air, as it should from a bridge.
    """
    return VEHICLE_CMD_COMPONENT_ARM_DISARM, 1.0 if arm else 0.0, 0.0, 0.0


def offboard_command() -> tuple:
    """(command, param1, param2, param3) of VehicleCommand DO_SET_MODE to Offboard, as PX4's
    ROS 2 offboard example sends it (param1 = 1 custom mode, param2 = 6 Offboard)."""
    return (
        VEHICLE_CMD_DO_SET_MODE,
        float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
        float(PX4_CUSTOM_MAIN_MODE_OFFBOARD),
        0.0,
    )


def hover_attitude(q_xyzw) -> tuple:
    """The level attitude with the heading of q_xyzw (body FLU -> world ENU, x y z w): a
    bridge's last safe attitude setpoint."""
    yaw = yaw_scalar(*q_xyzw)
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
