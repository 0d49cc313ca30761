"""Actuator model: closed forms of the PX4 / MAVROS normalization, FRD signs against literal
vectors, clipping counts, round trips, the THR_MDL_FAC curve and the exact first-order lag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vtol_tracking.core.actuators import (
    ActuatorModel,
    MotorLag,
    motor_signal,
    relative_thrust,
)

#: 40 N of collective thrust and (2, 2.5, 0.5) N m about x, y, z at normalized 1.
MODEL = ActuatorModel(max_thrust=40.0, max_torque=(2.0, 2.5, 0.5), thr_mdl_fac=0.3)


# --- PX4 thrust / torque setpoints ---------------------------------------------------------------
def test_thrust_normalizes_linearly_onto_frd_minus_z():
    sp = MODEL.to_px4(10.0, (0.0, 0.0, 0.0))
    assert sp.thrust_frd.tolist() == [0.0, 0.0, -0.25]
    assert sp.torque_frd.tolist() == [0.0, 0.0, 0.0]
    assert sp.clipped == 0
    assert MODEL.to_px4(20.0, (0.0, 0.0, 0.0)).thrust_frd[2] == -0.5  # half thrust


def test_thrust_is_not_pre_curved_whatever_thr_mdl_fac():
    """PX4 applies THR_MDL_FAC in its output stage, after allocation: the setpoint is linear."""
    for fac in (0.0, 0.3, 1.0):
        model = ActuatorModel(40.0, (2.0, 2.5, 0.5), thr_mdl_fac=fac)
        assert model.to_px4(10.0, (0.0, 0.0, 0.0)).thrust_frd[2] == -0.25


def test_torque_signs_in_frd():
    # FLU roll (+x, right wing down) stays +x; FLU +y (about the left axis: nose down) is FRD -y
    # (FRD +y about the right axis is nose up); FLU +z yaw (counter-clockwise seen from above)
    # is FRD -z (FRD +z is clockwise seen from above).
    sp = MODEL.to_px4(0.0, (0.5, 0.5, 0.25))
    assert sp.torque_frd.tolist() == [0.25, -0.2, -0.5]
    nose_up_flu = (0.0, -1.0, 0.0)
    assert MODEL.to_px4(0.0, nose_up_flu).torque_frd.tolist() == [0.0, 0.4, 0.0]


def test_values_outside_the_unit_range_are_clipped_and_counted():
    sp = MODEL.to_px4(60.0, (3.0, -3.0, 0.1))
    assert sp.thrust_frd.tolist() == [0.0, 0.0, -1.0]
    assert sp.torque_frd.tolist() == [1.0, 1.0, -0.2]
    assert sp.clipped == 3  # thrust z, torque x, torque y
    down = MODEL.to_px4(-50.0, (0.0, 0.0, 0.0))  # pushing down: FRD +z, clipped at +1
    assert down.thrust_frd.tolist() == [0.0, 0.0, 1.0] and down.clipped == 1


def test_decoding_px4_setpoints_gives_newtons_in_flu():
    w = MODEL.from_px4((0.0, 0.0, -0.5), (0.5, 0.4, -1.0))
    assert w.thrust == 20.0
    assert w.torque_flu.tolist() == [1.0, -1.0, 0.5]
    assert w.clipped == 0
    over = MODEL.from_px4((0.0, 0.0, -1.5), (0.0, 2.0, 0.0))
    assert over.thrust == 40.0 and over.torque_flu.tolist() == [0.0, -2.5, 0.0]
    assert over.clipped == 2


def test_normalized_to_newtons_to_normalized_is_the_identity():
    rng = np.random.default_rng(7)
    for _ in range(200):
        t = np.array([0.0, 0.0, rng.uniform(-1.0, 1.0)])
        q = rng.uniform(-1.0, 1.0, size=3)
        w = MODEL.from_px4(t, q)
        sp = MODEL.to_px4(w.thrust, w.torque_flu)
        np.testing.assert_allclose(sp.thrust_frd, t, rtol=0, atol=1e-15)
        np.testing.assert_allclose(sp.torque_frd, q, rtol=0, atol=1e-15)
        assert sp.clipped == 0 and w.clipped == 0


def test_non_finite_commands_are_refused():
    with pytest.raises(ValueError, match='thrust'):
        MODEL.to_px4(float('nan'), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='torque_flu'):
        MODEL.to_px4(1.0, (0.0, float('inf'), 0.0))
    with pytest.raises(ValueError, match='torque_flu: expected 3 numbers'):
        MODEL.to_px4(1.0, (0.0, 0.0))


# --- MAVROS AttitudeTarget.thrust ----------------------------------------------------------------
def test_attitude_target_thrust_is_thrust_over_max_thrust():
    assert MODEL.to_attitude_target_thrust(10.0) == (0.25, False)
    assert MODEL.to_attitude_target_thrust(40.0) == (1.0, False)
    assert MODEL.to_attitude_target_thrust(50.0) == (1.0, True)
    assert MODEL.to_attitude_target_thrust(-5.0) == (0.0, True)


def test_attitude_target_thrust_decodes_to_newtons():
    assert MODEL.from_attitude_target_thrust(0.625) == (25.0, False)
    assert MODEL.from_attitude_target_thrust(1.2) == (40.0, True)
    assert MODEL.from_attitude_target_thrust(-0.1) == (0.0, True)
    for v in np.linspace(0.0, 1.0, 11):
        n, _ = MODEL.from_attitude_target_thrust(v)
        assert MODEL.to_attitude_target_thrust(n)[0] == pytest.approx(v, abs=1e-15)


# --- THR_MDL_FAC (PX4's output stage) ------------------------------------------------------------
@pytest.mark.parametrize(
    'signal, fac, rel',
    [
        (0.5, 0.0, 0.5),  # linear motor
        (0.5, 1.0, 0.25),  # quadratic motor: thrust ~ signal^2
        (0.5, 0.5, 0.375),  # 0.5 * 0.25 + 0.5 * 0.5
        (0.6, 0.3, 0.528),  # 0.3 * 0.36 + 0.7 * 0.6
        (1.0, 0.7, 1.0),  # full signal, full thrust
        (0.0, 0.7, 0.0),
    ],
)
def test_thrust_curve_closed_forms(signal, fac, rel):
    assert relative_thrust(signal, fac) == pytest.approx(rel, abs=1e-15)
    assert motor_signal(rel, fac) == pytest.approx(signal, abs=1e-12)


def test_motor_signal_inverts_the_curve_on_a_grid():
    x = np.linspace(0.0, 1.0, 101)
    for fac in (0.0, 0.1, 0.3, 0.65, 1.0):
        np.testing.assert_allclose(motor_signal(relative_thrust(x, fac), fac), x, atol=1e-12)
    np.testing.assert_allclose(MODEL.motor_signals(MODEL.motor_thrusts(x)), x, atol=1e-12)


# --- validation ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    'kwargs, field',
    [
        ({'max_thrust': 0.0, 'max_torque': (1, 1, 1)}, 'actuators.max_thrust'),
        ({'max_thrust': float('inf'), 'max_torque': (1, 1, 1)}, 'actuators.max_thrust'),
        ({'max_thrust': 10.0, 'max_torque': (1, -1, 1)}, 'actuators.max_torque'),
        ({'max_thrust': 10.0, 'max_torque': (1, 1)}, 'actuators.max_torque'),
        (
            {'max_thrust': 10.0, 'max_torque': (1, 1, 1), 'thr_mdl_fac': 1.2},
            'actuators.thr_mdl_fac',
        ),
        (
            {'max_thrust': 10.0, 'max_torque': (1, 1, 1), 'thr_mdl_fac': -0.1},
            'actuators.thr_mdl_fac',
        ),
    ],
)
def test_a_bad_model_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ActuatorModel(**kwargs)


def test_the_model_is_frozen():
    with pytest.raises(AttributeError):
        MODEL.max_thrust = 1.0


# --- motor lag -----------------------------------------------------------------------------------
@pytest.mark.parametrize('t', [0.002, 0.02, 0.05, 0.1, 0.25])
def test_step_response_is_one_minus_exp(t):
    tau = 0.05
    lag = MotorLag(tau_thrust=tau, tau_torque=2 * tau)
    thrust, torque = lag.step(1.0, (1.0, -2.0, 0.5), t)
    assert thrust == pytest.approx(1.0 - math.exp(-t / tau), rel=1e-14)
    np.testing.assert_allclose(
        torque, np.array([1.0, -2.0, 0.5]) * (1.0 - math.exp(-t / (2 * tau))), rtol=1e-14
    )


def test_one_time_constant_gives_the_literal_value():
    lag = MotorLag(0.05, 0.05)
    for _ in range(50):  # 50 steps of 1 ms
        thrust, _ = lag.step(1.0, (0.0, 0.0, 0.0), 0.001)
    assert thrust == pytest.approx(0.6321205588285577, abs=1e-12)  # 1 - e^-1


def test_the_discretization_does_not_depend_on_dt():
    results = []
    for n, dt in ((1, 0.03), (10, 0.003), (30, 0.001), (7, 0.03 / 7)):
        lag = MotorLag(0.02, 0.04, thrust0=5.0, torque0=(0.1, 0.2, -0.3))
        for _ in range(n):
            out = lag.step(12.0, (1.0, -1.0, 0.5), dt)
        results.append(np.concatenate([[out[0]], out[1]]))
    for r in results[1:]:
        np.testing.assert_allclose(r, results[0], rtol=1e-12, atol=1e-12)
    # and equals the closed form from the initial state
    a = math.exp(-0.03 / 0.02)
    assert results[0][0] == pytest.approx(12.0 + (5.0 - 12.0) * a, rel=1e-13)


def test_zero_time_constant_passes_through_and_reset_sets_the_state():
    lag = MotorLag(0.0, 0.0)
    assert lag.step(7.5, (1.0, 2.0, 3.0), 0.01)[0] == 7.5
    assert lag.step(2.0, (0.0, 0.0, 1.0), 0.0)[1].tolist() == [0.0, 0.0, 1.0]
    slow = MotorLag(0.1, 0.1)
    slow.step(10.0, (1.0, 1.0, 1.0), 0.05)
    slow.reset(3.0, (0.5, 0.0, 0.0))
    assert slow.thrust == 3.0 and slow.torque.tolist() == [0.5, 0.0, 0.0]
    assert slow.step(10.0, (1.0, 1.0, 1.0), 0.0)[0] == 3.0  # dt = 0 changes nothing
    slow.reset()
    assert slow.thrust == 0.0 and slow.torque.tolist() == [0.0, 0.0, 0.0]


def test_a_bad_lag_names_the_field():
    with pytest.raises(ValueError, match='motor_lag.tau_thrust'):
        MotorLag(-0.01, 0.0)
    with pytest.raises(ValueError, match='motor_lag.dt'):
        MotorLag(0.01, 0.01).step(1.0, (0.0, 0.0, 0.0), -0.001)


# --- the scalar forms (the bridge's and the simulated autopilot's hot path) ----------------------
def test_a_level_vehicles_thrust_is_minus_z_in_frd_over_max_thrust():
    thrust, torque, clipped = MODEL.to_px4_fast(10.0, 0.0, 0.0, 0.0)
    assert thrust == (0.0, 0.0, -0.25) and torque == (0.0, 0.0, 0.0) and clipped == 0


def test_scalar_forms_equal_the_array_forms():
    rng = np.random.default_rng(11)
    for _ in range(300):
        T = rng.uniform(-10.0, 60.0)
        tau = rng.uniform(-4.0, 4.0, size=3)
        ref = MODEL.to_px4(T, tau)
        thrust, torque, clipped = MODEL.to_px4_fast(T, *tau)
        assert list(thrust) == ref.thrust_frd.tolist()
        assert list(torque) == ref.torque_frd.tolist()
        assert clipped == ref.clipped
        t = rng.uniform(-1.3, 1.3, size=3)
        q = rng.uniform(-1.3, 1.3, size=3)
        w = MODEL.from_px4(t, q)
        T2, tau2, c2 = MODEL.from_px4_fast(tuple(t), tuple(q))
        assert T2 == w.thrust and list(tau2) == w.torque_flu.tolist() and c2 == w.clipped


def test_scalar_forms_refuse_non_finite_values():
    with pytest.raises(ValueError, match='not finite'):
        MODEL.to_px4_fast(float('nan'), 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match='not finite'):
        MODEL.from_px4_fast((0.0, 0.0, -0.5), (0.0, float('inf'), 0.0))
