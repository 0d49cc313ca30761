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
        np.testing.assert_allclose(
            rot.rotation(rot.multiply(Q1, Q2)), rot.rotation(Q2) @ rot.rotation(Q1), atol=1e-12
        )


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
        np.testing.assert_allclose(
            rot.rotation(Qt), rot.rotation(Q) @ rot.rotation(Qd).T, atol=1e-12
        )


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


# --- both forms against scipy (an independent implementation) ----------------------------------
# scipy.spatial.transform.Rotation reads (x, y, z, w) (scalar last) as the active body-to-world
# rotation; the paper's R(Q) (inertial -> body) is its transpose and the product is Hamilton's.
Rotation = pytest.importorskip('scipy.spatial.transform').Rotation


def _quats(rng, n):
    return rot.normalize(rng.normal(size=(n, 4)))


def test_vectorized_rotation_matrix_is_scipys_transpose(rng):
    Q = _quats(rng, 64)
    np.testing.assert_allclose(
        rot.rotation(Q), np.transpose(Rotation.from_quat(Q).as_matrix(), (0, 2, 1)), atol=1e-12
    )


def test_vectorized_product_and_rotations_equal_scipy(rng):
    A, B = _quats(rng, 64), _quats(rng, 64)
    v = rng.normal(size=(64, 3))
    ref = (Rotation.from_quat(A) * Rotation.from_quat(B)).as_quat()
    got = rot.multiply(A, B)
    # q and -q are one rotation: compare up to the sign scipy picks
    sign = np.sign(np.einsum('ij,ij->i', got, ref))[:, None]
    np.testing.assert_allclose(got, sign * ref, atol=1e-12)
    np.testing.assert_allclose(rot.to_world(A, v), Rotation.from_quat(A).apply(v), atol=1e-12)
    np.testing.assert_allclose(
        rot.to_body(A, v), Rotation.from_quat(A).apply(v, inverse=True), atol=1e-12
    )
    phi = rng.normal(size=(64, 3))
    e = rot.exp(phi)
    ref = Rotation.from_rotvec(phi).as_quat()
    np.testing.assert_allclose(
        e, np.sign(np.einsum('ij,ij->i', e, ref))[:, None] * ref, atol=1e-12
    )


def test_scalar_forms_equal_scipy(rng):
    for A, B, v, phi in zip(
        _quats(rng, 32), _quats(rng, 32), rng.normal(size=(32, 3)), rng.normal(size=(32, 3))
    ):
        a, b = tuple(A.tolist()), tuple(B.tolist())
        RA = Rotation.from_quat(A)
        np.testing.assert_allclose(
            np.reshape(rot.rotation_scalar(*a), (3, 3)), RA.as_matrix().T, atol=1e-12
        )
        prod = np.array(rot.multiply_scalar(a, b))
        ref = (RA * Rotation.from_quat(B)).as_quat()
        np.testing.assert_allclose(prod, np.sign(prod @ ref) * ref, atol=1e-12)
        np.testing.assert_allclose(rot.to_world_scalar(a, tuple(v)), RA.apply(v), atol=1e-12)
        np.testing.assert_allclose(
            rot.to_body_scalar(a, tuple(v)), RA.apply(v, inverse=True), atol=1e-12
        )
        e = np.array(rot.exp_scalar(*phi))
        ref = Rotation.from_rotvec(phi).as_quat()
        np.testing.assert_allclose(e, np.sign(e @ ref) * ref, atol=1e-12)


def test_exp_of_a_tiny_rotation_vector_is_first_order_exact():
    np.testing.assert_allclose(rot.exp([1e-12, 0.0, 0.0]), [5e-13, 0.0, 0.0, 1.0], atol=1e-20)
    assert rot.exp_scalar(0.0, 0.0, 0.0) == (0.0, 0.0, 0.0, 1.0)


def test_log_inverts_exp_ignores_signs_and_equals_scipy(rng):
    phi = rng.normal(size=(64, 3))
    phi *= rng.uniform(1e-9, 3.1, size=(64, 1)) / np.linalg.norm(phi, axis=1, keepdims=True)
    Q = rot.exp(phi)
    np.testing.assert_allclose(rot.log(Q), phi, atol=1e-12)
    np.testing.assert_allclose(rot.log(-Q), phi, atol=1e-12)
    np.testing.assert_allclose(rot.log(Q), Rotation.from_quat(Q).as_rotvec(), atol=1e-12)
    for A, p in zip(_quats(rng, 32), phi[:32]):
        B = rot.multiply(A, rot.exp(p))  # B = A rotated by p in A's body frame
        for a, b in ((A, B), (-A, B), (A, -B)):
            got = rot.relative_rotation_vector_scalar(tuple(a.tolist()), tuple(b.tolist()))
            np.testing.assert_allclose(got, p, atol=1e-12)
        np.testing.assert_allclose(rot.log_scalar(*rot.exp(p)), p, atol=1e-12)
    assert rot.log_scalar(0.0, 0.0, 0.0, 1.0) == (0.0, 0.0, 0.0)


def test_scalar_kinematics_body_z_and_yaw_equal_scipy(rng):
    dt = 1e-6
    for A, w in zip(_quats(rng, 32), rng.normal(size=(32, 3))):
        a, RA = tuple(A.tolist()), Rotation.from_quat(A)
        # dQ/dt of Q(t + h) = Q (.) exp(omega h), by a central difference
        ahead = (RA * Rotation.from_rotvec(w * dt)).as_quat()
        back = (RA * Rotation.from_rotvec(-w * dt)).as_quat()
        ahead, back = np.sign(ahead @ A) * ahead, np.sign(back @ A) * back
        np.testing.assert_allclose(
            rot.kinematics_scalar(*a, *w), (ahead - back) / (2 * dt), atol=1e-8
        )
        np.testing.assert_allclose(rot.body_z_scalar(*a), RA.apply([0.0, 0.0, 1.0]), atol=1e-12)
        assert rot.yaw_scalar(*a) == pytest.approx(RA.as_euler('ZYX')[0], abs=1e-12)


def test_scalar_forms_run_elementwise_on_rows_like_the_vectorized_ones(rng):
    Q, w = _quats(rng, 16), rng.normal(size=(16, 3))
    np.testing.assert_allclose(
        np.array(rot.kinematics_scalar(*Q.T, *w.T)).T, rot.kinematics(Q, w), atol=1e-15
    )
    np.testing.assert_allclose(
        np.array(rot.body_z_scalar(*Q.T)).T, rot.rotation(Q)[:, 2, :], atol=1e-15
    )


def test_yaw_of_a_pure_heading_is_the_heading():
    for psi in (-3.0, -1.0, 0.0, 0.5, 2.5):
        assert rot.yaw_scalar(0.0, 0.0, np.sin(psi / 2), np.cos(psi / 2)) == pytest.approx(psi)


def test_the_fast_laws_written_out_attitude_error_is_multiply_scalar(rng):
    # core/_fastlaw.py writes Q~ = Q_d^-1 (.) Q out by hand (q_d3 = 0); it must stay that product
    from vtol_tracking.core import _fastlaw
    from vtol_tracking.core.gains import Gains, Vehicle

    G, V = Gains(), Vehicle()
    for _ in range(20):
        x = (0.1 * rng.normal(size=15)).tolist()
        Q = tuple(random_quat(rng).tolist())
        ref = [rng.normal(size=3) for _ in range(5)]
        out, _ = _fastlaw.law(G, V, x, rng.normal(size=3), Q, rng.normal(size=3), *ref)
        Q_d = tuple(out.diag.Q_d.tolist())
        assert Q_d[2] == 0.0
        expected = rot.multiply_scalar(tuple(rot.inverse(Q_d).tolist()), Q)
        np.testing.assert_allclose(out.diag.Q_tilde, expected, rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            out.diag.Q_tilde, rot.multiply(rot.inverse(Q_d), Q), rtol=0, atol=1e-15
        )
