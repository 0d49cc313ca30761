"""The bridges' conversions, PX4 and MAVROS fields <-> REP-103: literal vectors, round trips,
PX4's invalid markers, and the commands' numbers as px4_msgs defines them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vtol_tracking.core import rotation as rot
from vtol_tracking.core import setpoints as sp
from vtol_tracking.core.actuators import ActuatorModel

C = math.sqrt(0.5)
MODEL = ActuatorModel(max_thrust=40.0, max_torque=(2.0, 2.0, 1.0))
NAN = float('nan')


def test_odometry_of_a_level_vehicle_facing_north_is_enu_facing_north():
    # PX4: 1 m north, 2 m east, 3 m down; identity attitude (nose north, FRD aligned with NED)
    pose = sp.odometry_to_pose((1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0))
    assert pose[:3] == (2.0, 1.0, -3.0)  # ENU: 2 m east, 1 m north, 3 m down
    np.testing.assert_allclose(pose[3:], (0.0, 0.0, C, C), atol=1e-15)  # yaw +90 deg in ENU


def test_odometry_marked_invalid_gives_no_pose():
    assert sp.odometry_to_pose((NAN, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)) is None
    assert sp.odometry_to_pose((0.0, 0.0, 0.0), (NAN, 0.0, 0.0, 0.0)) is None


def test_odometry_round_trip():
    rng = np.random.default_rng(5)
    for _ in range(20):
        p = tuple(rng.normal(size=3))
        q = tuple(rot.normalize(rng.normal(size=4)))
        pos, q_wxyz = sp.pose_to_odometry(p, q)
        back = sp.odometry_to_pose(pos, q_wxyz)
        np.testing.assert_allclose(back[:3], p, atol=1e-15)
        np.testing.assert_allclose(back[3:], q, atol=1e-12)


def test_body_rates_frd_to_flu():
    # FRD: roll right (+x), pitch up (+y), yaw clockwise from above (+z)
    assert sp.angular_velocity_to_flu((0.1, 0.2, 0.3)) == (0.1, -0.2, -0.3)
    assert sp.angular_velocity_to_frd((0.1, -0.2, -0.3)) == (0.1, 0.2, 0.3)
    assert sp.angular_velocity_to_flu((NAN, 0.0, 0.0)) is None


def test_velocity_enu_to_ned():
    assert sp.velocity_to_ned((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)


def test_stamps_us_and_ns():
    assert sp.us_to_ns(2_000) == 2_000_000
    assert sp.ns_to_us(2_000_000) == 2_000
    assert sp.ns_to_us(1_499) == 1 and sp.ns_to_us(1_500) == 2  # nearest us


def test_attitude_setpoint_of_a_level_hover_facing_east():
    q, thrust, yaw_rate, clipped = sp.attitude_setpoint(
        (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.5), 10.0, MODEL
    )
    np.testing.assert_allclose(q, (C, 0.0, 0.0, C), atol=1e-15)  # NED yaw +90 deg, w first
    assert thrust == (0.0, 0.0, -0.25) and clipped == 0
    # 0.5 rad/s counter-clockwise seen from above (ENU +z) is -0.5 rad/s about NED down
    assert yaw_rate == pytest.approx(-0.5, abs=1e-15)


def test_attitude_setpoint_yaw_rate_is_the_world_z_part_of_omega_d():
    # rolled 90 deg about x: body FLU +y points up, so a body rate about +y is a world yaw
    q = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))
    _, _, yaw_rate, _ = sp.attitude_setpoint(q, (0.0, 0.3, 0.0), 10.0, MODEL)
    assert yaw_rate == pytest.approx(-0.3, abs=1e-12)


def test_attitude_setpoint_clips_and_counts_the_thrust():
    _, thrust, _, clipped = sp.attitude_setpoint((0.0, 0.0, 0.0, 1.0), (0, 0, 0), 50.0, MODEL)
    assert thrust == (0.0, 0.0, -1.0) and clipped == 1


def test_attitude_setpoint_decodes_to_what_was_asked():
    rng = np.random.default_rng(9)
    for _ in range(20):
        q_d = tuple(rot.normalize(rng.normal(size=4)))
        w_d = tuple(rng.normal(size=3))
        q, thrust, yaw, _ = sp.attitude_setpoint(q_d, w_d, 17.0, MODEL)
        q_back, T, yaw_up, clipped = sp.attitude_setpoint_to_target(q, thrust, yaw, MODEL)
        assert np.allclose(q_back, q_d, atol=1e-12) or np.allclose(q_back, -np.array(q_d))
        assert T == pytest.approx(17.0, rel=1e-15) and clipped == 0
        assert yaw_up == pytest.approx(sp.yaw_rate_up(q_d, w_d), abs=1e-12)


def test_a_nan_yaw_rate_means_no_feed_forward():
    _, _, yaw_up, _ = sp.attitude_setpoint_to_target((1, 0, 0, 0), (0, 0, -0.5), NAN, MODEL)
    assert yaw_up == 0.0


def test_body_rate_of_a_yaw_rate_for_a_level_and_a_rolled_vehicle():
    np.testing.assert_allclose(sp.body_rate_of_yaw((0, 0, 0, 1), 0.4), (0.0, 0.0, 0.4))
    q = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))  # 90 deg roll
    np.testing.assert_allclose(sp.body_rate_of_yaw(q, 0.4), (0.0, 0.4, 0.0), atol=1e-12)


def test_attitude_target_fields_and_type_mask():
    mask, q, w, thrust, clipped = sp.attitude_target(
        (0.1, 0.0, 0.0, 0.995), (0.0, 0.0, 0.2), 10.0, MODEL
    )
    assert mask == 0 and q == (0.1, 0.0, 0.0, 0.995) and w == (0.0, 0.0, 0.2)
    assert thrust == 0.25 and not clipped
    mask, *_ = sp.attitude_target((0, 0, 0, 1), (0, 0, 0), 10.0, MODEL, body_rates=False)
    assert mask == 7  # IGNORE_ROLL_RATE | IGNORE_PITCH_RATE | IGNORE_YAW_RATE
    assert sp.attitude_target((0, 0, 0, 1), (0, 0, 0), 45.0, MODEL)[3:] == (1.0, True)


def test_attitude_target_decode_honours_the_ignore_bits():
    q, w, T, _ = sp.attitude_target_decode(0, (0, 0, 0, 1), (0.1, 0.2, 0.3), 0.5, MODEL)
    assert q == (0, 0, 0, 1) and w == (0.1, 0.2, 0.3) and T == 20.0
    q, w, T, _ = sp.attitude_target_decode(1 | 4, (0, 0, 0, 1), (0.1, 0.2, 0.3), 0.5, MODEL)
    assert w == (0.0, 0.2, 0.0)
    q, w, T, _ = sp.attitude_target_decode(64 | 128, (0, 0, 0, 1), (0, 0, 0), 0.5, MODEL)
    assert q is None and T is None


def test_commands_are_px4s_numbers():
    assert sp.arm_command(True) == (400, 1.0, 0.0, 0.0)
    assert sp.arm_command(False) == (400, 0.0, 0.0, 0.0)  # not forced (no 21196)
    assert sp.offboard_command() == (176, 1.0, 6.0, 0.0)


def test_the_commands_numbers_are_the_vendored_messages():
    """The constants equal px4_msgs' (read from the vendored .msg files, not from code)."""
    from vtol_tracking import interfaces

    src = interfaces.source_dir() / 'px4_msgs' / 'msg'
    cmd = (src / 'VehicleCommand.msg').read_text()
    assert 'uint16 VEHICLE_CMD_COMPONENT_ARM_DISARM = 400' in cmd
    assert 'uint16 VEHICLE_CMD_DO_SET_MODE = 176' in cmd
    status = (src / 'VehicleStatus.msg').read_text()
    assert 'uint8 ARMING_STATE_ARMED    = 2' in status
    assert 'uint8 NAVIGATION_STATE_OFFBOARD = 14' in status
    odom = (src / 'VehicleOdometry.msg').read_text()
    assert 'uint8 POSE_FRAME_NED     = 1' in odom and 'uint8 POSE_FRAME_FRD     = 2' in odom


def test_hover_attitude_keeps_the_heading():
    yaw = 0.7
    q = rot.multiply(
        rot.from_axis_angle([0, 0, 1], yaw), rot.from_axis_angle([1, 0, 0], 0.3)
    )  # yawed then rolled
    level = sp.hover_attitude(tuple(q))
    np.testing.assert_allclose(level, (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)), atol=1e-12)
