"""Rigid-body plant (1): closed-form physics and conservation laws under RK4.

Attitudes are checked with scipy's Rotation: the paper's (q1, q2, q3, eta) read as a Hamilton
(x, y, z, w) quaternion is the body-to-world rotation R(Q)^T (docs/derivation.md §1.2).
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vtol_tracking.core import rotation as rot
from vtol_tracking.core.plant import PlantParams, PlantState, RigidBodyPlant


def test_hover_thrust_keeps_the_vehicle_still():
    P = PlantParams()
    plant = RigidBodyPlant(P, PlantState(p=(1.0, 2.0, -3.0)))
    for _ in range(1000):
        plant.step(P.mass * P.gravity, (0.0, 0.0, 0.0), 0.001)
    s = plant.state
    np.testing.assert_allclose(s.p, (1.0, 2.0, -3.0), atol=1e-12)
    np.testing.assert_allclose(s.v, 0.0, atol=1e-12)


def test_free_fall_follows_half_g_t_squared_down_the_paper_z_axis():
    P = PlantParams()
    plant = RigidBodyPlant(P, PlantState(v=(1.0, 0.0, 0.0)))
    t = 2.0
    for _ in range(2000):
        plant.step(0.0, (0.0, 0.0, 0.0), t / 2000)
    np.testing.assert_allclose(plant.state.p, (1.0 * t, 0.0, 0.5 * P.gravity * t * t), rtol=1e-12)


def test_torque_free_rotation_conserves_energy_and_angular_momentum_norm():
    P = PlantParams(inertia=(0.13, 0.2, 0.04))
    plant = RigidBodyPlant(
        P, PlantState(omega=(1.0, 0.3, 2.0), Q=tuple(rot.normalize([0.1, 0.2, 0.3, 0.9])))
    )
    J = np.diag(P.inertia)
    w0 = np.array(plant.state.omega)
    E0, L0 = 0.5 * w0 @ J @ w0, np.linalg.norm(J @ w0)
    for _ in range(10000):
        plant.step(0.0, (0.0, 0.0, 0.0), 0.001)
    w = np.array(plant.state.omega)
    assert 0.5 * w @ J @ w == pytest.approx(E0, rel=1e-8)
    assert np.linalg.norm(J @ w) == pytest.approx(L0, rel=1e-8)
    # world-frame angular momentum R^T J w is conserved as a vector
    L_world0 = Rotation.from_quat([0.1, 0.2, 0.3, 0.9]).apply(J @ w0)
    L_world = Rotation.from_quat(plant.state.Q).apply(J @ w)
    np.testing.assert_allclose(L_world, L_world0, atol=1e-6)


def test_constant_body_rate_about_principal_axis_matches_closed_form_attitude():
    P = PlantParams()
    plant = RigidBodyPlant(P, PlantState(omega=(0.0, 0.0, 1.0)))
    for _ in range(1000):
        plant.step(0.0, (0.0, 0.0, 0.0), 0.001)
    # 1 rad about z: (0, 0, sin(1/2), cos(1/2))
    np.testing.assert_allclose(plant.state.Q, (0.0, 0.0, math.sin(0.5), math.cos(0.5)), atol=1e-12)
    assert np.linalg.norm(plant.state.Q) == pytest.approx(1.0, abs=1e-15)


def test_thrust_tilted_body_accelerates_along_minus_body_z():
    # nose up by 30 deg (+30 deg about body y, z down): the body z axis is (sin 30, 0, cos 30)
    # in the world, so thrust along -e3b pushes the vehicle back (world -x) and up
    h = math.radians(15.0)
    Q = (0.0, math.sin(h), 0.0, math.cos(h))
    P = PlantParams()
    plant = RigidBodyPlant(P, PlantState(Q=Q))
    T, m, g = 10.0, P.mass, P.gravity
    d = plant.derivative(T, (0.0, 0.0, 0.0))
    expected = (-T / m * 0.5, 0.0, g - T / m * math.sqrt(3.0) / 2.0)
    np.testing.assert_allclose(d[3:6], expected, atol=1e-12)


def test_thrust_acceleration_matches_scipy_for_a_general_attitude():
    # v_dot = g e3 - (T / m) R^T e3 (1), R^T e3 computed by scipy
    r = Rotation.from_rotvec([0.4, -0.7, 1.9])
    P = PlantParams()
    plant = RigidBodyPlant(P, PlantState(Q=tuple(r.as_quat())))
    T = 23.0
    d = plant.derivative(T, (0.0, 0.0, 0.0))
    expected = np.array([0.0, 0.0, P.gravity]) - T / P.mass * r.apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(d[3:6], expected, atol=1e-12)


def test_saturation_limits_thrust_and_torque_and_counts():
    P = PlantParams(max_thrust=20.0, max_torque=(1.0, 1.0, 0.5))
    T, tau, sat = P.saturate(50.0, (2.0, -0.5, -3.0))
    assert (T, tau, sat) == (20.0, (1.0, -0.5, -0.5), True)
    assert P.saturate(-1.0, (0, 0, 0))[0] == 0.0
    plant = RigidBodyPlant(P)
    assert plant.step(50.0, (0, 0, 0), 0.01) and plant.saturation_count == 1
    with pytest.raises(ValueError, match=r'plant\.max_thrust'):
        PlantParams(max_thrust=-1.0)


def test_specific_force_is_thrust_over_mass_along_minus_body_z():
    P = PlantParams()
    plant = RigidBodyPlant(P)
    plant.step(12.0, (0, 0, 0), 0.001)
    assert plant.specific_force_body() == (0.0, 0.0, -12.0 / P.mass)


def test_an_external_world_force_adds_force_over_mass_to_the_acceleration():
    P = PlantParams(mass=2.0)
    F = (1.0, -4.0, 2.0)  # N, paper world
    plant = RigidBodyPlant(P, PlantState(Q=tuple(rot.from_axis_angle([0.2, 1.0, 0.0], 0.7))))
    t = 1.5
    for _ in range(300):
        plant.step(0.0, (0.0, 0.0, 0.0), t / 300, force=F)
    a = np.array(F) / 2.0 + (0.0, 0.0, P.gravity)
    np.testing.assert_allclose(plant.state.v, a * t, rtol=1e-12)
    np.testing.assert_allclose(plant.state.p, 0.5 * a * t * t, rtol=1e-12)
    # the accelerometer sees the force in the body frame (no thrust)
    fb = Rotation.from_quat(plant.state.Q).inv().apply(np.array(F) / 2.0)
    np.testing.assert_allclose(plant.specific_force_body(), fb, atol=1e-12)


def test_no_force_and_a_zero_force_give_the_same_bits():
    a = RigidBodyPlant(PlantParams(), PlantState(omega=(0.3, -0.2, 1.0)))
    b = RigidBodyPlant(PlantParams(), PlantState(omega=(0.3, -0.2, 1.0)))
    for _ in range(50):
        a.step(25.0, (0.01, 0.02, -0.01), 0.002, 2)
        b.step(25.0, (0.01, 0.02, -0.01), 0.002, 2, force=(0.0, 0.0, 0.0))
    assert a.flat == b.flat
    assert a.specific_force_body() == b.specific_force_body()
