"""Quaternion algebra in the paper's convention: identities and kinematics."""
import numpy as np
import pytest

from vtol_tracking.core import rotation as rot


def random_quat(rng):
    return rot.normalize(rng.normal(size=4))


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_rotation_of_product_is_reversed_product_of_rotations(rng):
    for _ in range(50):
        Q1, Q2 = random_quat(rng), random_quat(rng)
        np.testing.assert_allclose(rot.rotation(rot.multiply(Q1, Q2)),
                                   rot.rotation(Q2) @ rot.rotation(Q1), atol=1e-12)


def test_inverse_gives_identity_and_transposed_rotation(rng):
    for _ in range(20):
        Q = random_quat(rng)
        np.testing.assert_allclose(rot.multiply(Q, rot.inverse(Q)), rot.IDENTITY, atol=1e-12)
        np.testing.assert_allclose(rot.multiply(rot.inverse(Q), Q), rot.IDENTITY, atol=1e-12)
        np.testing.assert_allclose(rot.rotation(rot.inverse(Q)), rot.rotation(Q).T, atol=1e-12)


def test_rotation_is_orthonormal_and_maps_inertial_to_body():
    # body rotated +90 deg about z: the inertial x axis is seen along -y in the body frame.
    Q = rot.from_axis_angle([0, 0, 1], np.pi / 2)
    R = rot.rotation(Q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R @ [1.0, 0, 0], [0, -1.0, 0], atol=1e-12)


def test_attitude_error_rotation_is_R_Q_times_R_Qd_transposed(rng):
    for _ in range(20):
        Q, Qd = random_quat(rng), random_quat(rng)
        Qt = rot.multiply(rot.inverse(Qd), Q)
        np.testing.assert_allclose(rot.rotation(Qt), rot.rotation(Q) @ rot.rotation(Qd).T, atol=1e-12)


def test_kinematics_matches_finite_difference_of_integrated_attitude(rng):
    Q = random_quat(rng)
    w = rng.normal(size=3)
    h = 1e-6
    # exact propagation for constant body rate: Q(t+h) = Q . exp(w h / 2)
    dQ = rot.from_axis_angle(w, np.linalg.norm(w) * h)
    Q_next = rot.multiply(Q, dQ)
    np.testing.assert_allclose((Q_next - Q) / h, rot.kinematics(Q, w), atol=1e-5)
    np.testing.assert_allclose(rot.rate_from_derivative(Q, rot.kinematics(Q, w)), w, atol=1e-12)


def test_skew_is_cross_product(rng):
    a, b = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(rot.skew(a) @ b, np.cross(a, b), atol=1e-14)


def test_normalize_rejects_zero_quaternion():
    with pytest.raises(ValueError, match='cannot be normalized'):
        rot.normalize([0, 0, 0, 0])


def test_relative_rotation_vector_inverts_the_exponential_and_ignores_signs(rng):
    for _ in range(50):
        Q = random_quat(rng)
        phi = rng.normal(size=3)
        phi *= rng.uniform(1e-9, 3.0) / np.linalg.norm(phi)   # |phi| < pi
        Q2 = rot.multiply(Q, rot.from_rotation_vector(phi))
        for a, b in ((Q, Q2), (-Q, Q2), (Q, -Q2)):
            np.testing.assert_allclose(rot.relative_rotation_vector(a, b), phi, atol=1e-12, rtol=1e-10)


def test_from_rotation_vector_is_a_rotation_about_the_vector_by_its_norm():
    phi = np.array([0.3, -0.4, 1.2])
    np.testing.assert_allclose(rot.from_rotation_vector(phi), rot.from_axis_angle(phi, np.linalg.norm(phi)),
                               atol=1e-15)
    np.testing.assert_allclose(rot.from_rotation_vector([0.0, 0.0, 0.0]), rot.IDENTITY, atol=0)
    # a constant body rate: Q' = 1/2 Q (.) (omega, 0), so Q(dt) = Q (.) exp(omega dt / 2)
    Q, w = rot.normalize([0.1, 0.2, -0.3, 0.9]), np.array([1.0, -2.0, 0.5])
    eps = 1e-6
    numeric = (rot.multiply(Q, rot.from_rotation_vector(w * eps)) - rot.multiply(Q, rot.from_rotation_vector(-w * eps))) / (2 * eps)
    np.testing.assert_allclose(numeric, rot.kinematics(Q, w), atol=1e-9)
