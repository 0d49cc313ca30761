"""The simulated autopilot: PX4's Offboard rules, the attitude loop, the fallback modes, and
the attitude path offline (controller -> attitude loop -> plant)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vtol_tracking.config import load_scenario
from vtol_tracking.core import autopilot as ap
from vtol_tracking.core import rotation as rot
from vtol_tracking.core.plant import PlantParams, PlantState, RigidBodyPlant

S = 1_000_000  # us per s


def machine(**kw) -> ap.OffboardStateMachine:
    return ap.OffboardStateMachine(ap.AutopilotConfig(**kw))


# --- commander -----------------------------------------------------------------------------------
def test_no_stream_no_offboard():
    sm = machine(start='offboard')  # armed in Position; Offboard as soon as the stream is there
    assert sm.update(0) == 'position' and not sm.offboard and not sm.failsafe
    assert sm.armed and sm.intended == 'position'
    sm.offboard_control_mode(10, 10, 'thrust_and_torque')
    assert sm.update(20) == 'offboard' and sm.offboard and not sm.failsafe
    assert [(t.before, t.after) for t in sm.transitions] == [('position', 'offboard')]


def test_a_message_with_no_flag_set_is_no_stream():
    sm = machine()
    sm.offboard_control_mode(0, 0, None)
    assert sm.update(1) != 'offboard'


def test_loss_after_com_of_loss_t_falls_back_at_once_and_the_stream_brings_offboard_back():
    sm = machine(offboard_loss_timeout=0.5, offboard_loss_action='land')
    sm.offboard_control_mode(1 * S, 1 * S, 'attitude')
    assert sm.update(1 * S) == 'offboard'
    assert sm.update(int(1.5 * S) - 1) == 'offboard'  # now < timestamp + COM_OF_LOSS_T
    assert sm.update(int(1.5 * S)) == 'land' and sm.failsafe  # no COM_FAIL_ACT_T delay
    tr = sm.transitions[-1]
    assert (tr.before, tr.after, tr.t) == ('offboard', 'land', 1.5) and 'COM_OF_LOSS_T' in tr.why
    sm.offboard_control_mode(2 * S, 2 * S, 'attitude')
    assert sm.update(2 * S) == 'offboard' and not sm.failsafe  # the intention stayed Offboard


@pytest.mark.parametrize('action', ['position', 'altitude', 'stabilized', 'hold', 'terminate'])
def test_the_fallback_is_com_obl_rc_act(action):
    sm = machine(offboard_loss_action=action, offboard_loss_timeout=0.1)
    sm.offboard_control_mode(0, 0, 'thrust_and_torque')
    sm.update(0)
    assert sm.update(S) == action and sm.armed


def test_the_disarm_action_disarms():
    sm = machine(offboard_loss_action='disarm', offboard_loss_timeout=0.1)
    sm.offboard_control_mode(0, 0, 'thrust_and_torque')
    sm.update(0)
    sm.update(S)
    assert not sm.armed and not sm.offboard


def test_incoming_timestamps_follow_the_uxrce_dds_rule():
    sm = machine(offboard_loss_timeout=1.0)
    sm.offboard_control_mode(5 * S, 0, 'attitude')  # 0: now
    assert sm.ocm_us == 5 * S
    sm.offboard_control_mode(5 * S, 90 * S, 'attitude')  # from the future: clipped to now
    assert sm.ocm_us == 5 * S
    sm.offboard_control_mode(5 * S, 4 * S + S // 2, 'attitude')  # an old one stays old
    sm.update(5 * S)
    assert sm.update(5 * S + S // 2) == 'position'  # 4.5 s + 1 s has passed


def test_arming_and_offboard_commands():
    sm = machine(start='disarmed')
    assert not sm.armed and sm.intended == 'position'
    res, _ = sm.command(0, ap.CMD_DO_SET_MODE, 1.0, 6.0, 0.0)
    assert res == ap.RESULT_TEMPORARILY_REJECTED  # no stream: PX4 refuses Offboard
    sm.offboard_control_mode(0, 0, 'thrust_and_torque')
    assert sm.command(0, ap.CMD_ARM_DISARM, 1.0, 0.0, 0.0)[0] == ap.RESULT_ACCEPTED
    assert sm.armed and not sm.offboard
    assert sm.command(0, ap.CMD_DO_SET_MODE, 1.0, 6.0, 0.0)[0] == ap.RESULT_ACCEPTED
    assert sm.offboard
    assert sm.command(0, ap.CMD_DO_SET_MODE, 1.0, 4.0, 6.0)[0] == ap.RESULT_ACCEPTED
    assert sm.nav_state == 'land'
    assert sm.command(0, ap.CMD_ARM_DISARM, 0.0, 0.0, 0.0)[0] == ap.RESULT_ACCEPTED
    assert not sm.armed
    assert sm.command(0, 511, 0.0, 0.0, 0.0)[0] == ap.RESULT_UNSUPPORTED


def test_arming_in_offboard_without_the_stream_is_denied():
    sm = machine(start='disarmed')
    sm.offboard_control_mode(0, 0, 'attitude')
    sm.command(0, ap.CMD_DO_SET_MODE, 1.0, 6.0, 0.0)
    assert sm.command(3 * S, ap.CMD_ARM_DISARM, 1.0, 0.0, 0.0)[0] == ap.RESULT_DENIED


@pytest.mark.parametrize(
    'kw, field',
    [
        ({'offboard_loss_action': 'return'}, 'autopilot.offboard_loss_action'),
        ({'offboard_loss_timeout': 0.0}, 'autopilot.offboard_loss_timeout'),
        ({'attitude_p': (1.0, -1.0, 1.0)}, 'autopilot.attitude_p'),
        ({'start': 'armed'}, 'autopilot.start'),
        ({'max_tilt': 2.0}, 'autopilot.max_tilt'),
    ],
)
def test_a_bad_config_names_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        ap.AutopilotConfig(**kw)


# --- attitude loop -------------------------------------------------------------------------------
J = (0.02, 0.03, 0.04)
LOOP = ap.AttitudeLoop(
    ap.AutopilotConfig(attitude_p=(6.0, 5.0, 3.0), rate_bandwidth=(20, 20, 10)), J
)


def test_attitude_loop_closed_form_for_a_small_roll_error():
    a = 0.01  # rad about body x
    Q_d = tuple(rot.from_axis_angle([1, 0, 0], a))
    tau = LOOP.torque((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), Q_d)
    # omega_sp = 2 k_p sin(a/2) about x; tau = J k_w omega_sp
    assert tau[0] == pytest.approx(0.02 * 20 * 2 * 6.0 * math.sin(a / 2), rel=1e-12)
    assert tau[1:] == (0.0, 0.0)


def test_attitude_loop_damps_the_rate_and_cancels_the_gyroscopic_torque():
    w = (0.5, -0.2, 0.1)
    tau = LOOP.torque((0.0, 0.0, 0.0, 1.0), w, (0.0, 0.0, 0.0, 1.0))
    Jw = np.array(J) * w
    expected = -np.array(J) * np.array([20, 20, 10]) * w + np.cross(w, Jw)
    np.testing.assert_allclose(tau, expected, rtol=1e-12)


def test_attitude_loop_takes_the_shorter_way_and_the_feed_forward():
    Q_d = tuple(rot.from_axis_angle([0, 0, 1], 0.2))
    t1 = LOOP.torque((0, 0, 0, 1), (0, 0, 0), Q_d)
    t2 = LOOP.torque((0, 0, 0, 1), (0, 0, 0), tuple(-np.array(Q_d)))  # the same attitude
    np.testing.assert_allclose(t1, t2, atol=1e-15)
    ff = LOOP.torque((0, 0, 0, 1), (0, 0, 0), (0, 0, 0, 1), (0.0, 0.0, 0.3))
    assert ff == pytest.approx((0.0, 0.0, 0.04 * 10 * 0.3))


def test_attitude_loop_clips_the_rate_setpoint():
    cfg = ap.AutopilotConfig(attitude_p=(6.0, 6.0, 3.0), max_rate=1.0)
    loop = ap.AttitudeLoop(cfg, J)
    tau = loop.torque((0, 0, 0, 1), (0, 0, 0), tuple(rot.from_axis_angle([1, 0, 0], 2.0)))
    assert tau[0] == pytest.approx(0.02 * 25.0 * 1.0)


def test_attitude_loop_levels_a_tilted_body_as_the_linear_closed_form():
    """Closed loop on the rigid body from a 20 deg roll at rest: per axis theta'' + k_w theta' +
    k_w k_p theta = 0 (small angles), so theta(t) = a0 (r2 e^-r1 t - r1 e^-r2 t) / (r2 - r1)."""
    P = PlantParams(mass=1.5, inertia=J, gravity=9.81)
    a0 = math.radians(20.0)
    plant = RigidBodyPlant(P, PlantState(Q=tuple(rot.from_axis_angle([1, 0, 0], a0))))
    kp, kw = 6.0, 60.0
    loop = ap.AttitudeLoop(
        ap.AutopilotConfig(attitude_p=(kp, kp, 3.0), rate_bandwidth=(kw, kw, 30.0)), J
    )
    h = 0.001
    angle = []
    for _ in range(int(1.0 / h)):
        s = plant.flat
        plant.step(0.0, loop.torque(s[6:10], s[10:13], (0, 0, 0, 1)), h, 1)
        angle.append(np.linalg.norm(rot.log(plant.flat[6:10])))
    d = math.sqrt(kw * kw - 4.0 * kw * kp)
    r1, r2 = (kw - d) / 2.0, (kw + d) / 2.0
    for t in (0.1, 0.25, 0.5):
        closed = a0 * (r2 * math.exp(-r1 * t) - r1 * math.exp(-r2 * t)) / (r2 - r1)
        # the loop acts on 2 sin(theta / 2), 0.5 % below theta at 20 deg; ZOH at 1 kHz
        assert angle[int(round(t / h)) - 1] == pytest.approx(closed, rel=0.03), t
    assert angle[-1] < 0.01 * a0


# --- fallbacks -----------------------------------------------------------------------------------
HOLD = ap.HoldController(ap.AutopilotConfig(land_speed=0.7), mass=1.5, gravity=9.81)


def test_hold_at_its_point_at_rest_is_the_hover():
    HOLD.engage('hold', (1.0, 2.0, -3.0))
    T, Q_d = HOLD.command((1.0, 2.0, -3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    assert T == pytest.approx(1.5 * 9.81) and Q_d == pytest.approx((0.0, 0.0, 0.0, 1.0))


def test_hold_pulls_back_towards_its_point():
    HOLD.engage('position', (0.0, 0.0, 0.0))
    T, Q_d = HOLD.command((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    # paper frames: the thrust is along -b3; pulling towards -x tilts b3 towards +x
    b3 = rot.to_world(Q_d, [0.0, 0.0, 1.0])
    assert b3[0] > 0.0 and abs(b3[1]) < 1e-12 and T > 1.5 * 9.81


def test_land_descends_at_the_land_speed_and_keeps_x_y():
    HOLD.engage('land', (0.0, 0.0, 0.0))
    # descending at 0.7 m/s (paper z down: +z): no vertical acceleration asked
    T, _ = HOLD.command((0.0, 0.0, 5.0), (0.0, 0.0, 0.7), (0.0, 0.0, 0.0, 1.0))
    assert T == pytest.approx(1.5 * 9.81)
    T, _ = HOLD.command((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    assert T == pytest.approx(1.5 * (9.81 - 3.0 * 0.7))  # velocity_gain (3 1/s) x 0.7 m/s


def test_the_tilt_is_limited_and_motors_stop_on_terminate():
    HOLD.engage('hold', (0.0, 0.0, 0.0))
    _, Q_d = HOLD.command((100.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    tilt = math.acos(rot.to_world(Q_d, [0.0, 0.0, 1.0])[2])
    assert tilt == pytest.approx(math.radians(45.0), rel=1e-9)
    HOLD.engage('terminate', (0.0, 0.0, 0.0))
    assert HOLD.command((0, 0, 0), (0, 0, 0), (0, 0, 0, 1))[0] == 0.0


def test_tilt_to_keeps_the_heading():
    yawed = tuple(rot.from_axis_angle([0, 0, 1], 1.0))
    b3_d = (math.sin(0.3), 0.0, math.cos(0.3))
    Q_d = ap.tilt_to(yawed, b3_d)
    np.testing.assert_allclose(rot.to_world(Q_d, [0, 0, 1]), b3_d, atol=1e-12)
    # the body x axis stays in the vertical plane it was in, turned by the tilt only
    x = rot.to_world(Q_d, [1, 0, 0])
    assert math.atan2(x[1], x[0]) == pytest.approx(1.0, abs=0.05)


# --- the attitude path offline -------------------------------------------------------------------
def test_the_paper_scenario_converges_in_attitude_mode():
    """Controller -> Q_d, omega_d, T -> the PX4-like attitude loop -> plant: the position loop
    still converges (Theorem 1 no longer covers it: the inner loop is not the paper's)."""
    from pathlib import Path

    scen = load_scenario(Path(__file__).resolve().parents[2] / 'config' / 'paper.yaml')
    f = ap.fly(scen, 30.0, feedforward='world_yaw', motor_time_constant=0.02)
    e0 = f.error(0.0)
    assert e0 == pytest.approx(2.958, abs=1e-3)
    assert f.error(20.0) < 0.1 * e0
    assert f.error(30.0) < 0.02 * e0
    body = ap.fly(scen, 20.0, feedforward='body', motor_time_constant=0.02)
    assert body.error(20.0) < f.error(20.0)  # the full omega_d feed-forward helps
