"""Unit-quaternion algebra in the paper's convention (Section 2 of the paper).

A quaternion is a length-4 array ``Q = (q1, q2, q3, eta)``: vector part first, scalar last.
``R(Q)`` maps inertial (world) coordinates to body coordinates. Read as a Hamilton
quaternion (x, y, z, w), the same four numbers give the body-to-world rotation ``R(Q)^T``.
Frame conversions live in :mod:`vtol_tracking.core.frames`, not here.

The ``*_many`` functions at the end are the vectorized form, for many runs at once
(:mod:`vtol_tracking.core.batch`): runs lie on the last axis, so a vector is (3, N), a
quaternion (4, N), a matrix (3, 3, N), and one component of all runs is a contiguous row.
They are written as plain products and sums in a fixed order, so each run's result does not
depend on N or on its place in the batch.
"""

from __future__ import annotations

import numpy as np

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
E3 = np.array([0.0, 0.0, 1.0])


def skew(x) -> np.ndarray:
    """S(x): the cross-product matrix, ``S(x) @ u == np.cross(x, u)``."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def rotation(Q) -> np.ndarray:
    """R(Q) = (eta^2 - q^T q) I + 2 q q^T - 2 eta S(q): inertial -> body (paper, Sec. 2)."""
    q = np.asarray(Q[:3], dtype=float)
    eta = float(Q[3])
    return (eta * eta - q @ q) * np.eye(3) + 2.0 * np.outer(q, q) - 2.0 * eta * skew(q)


def multiply(Q1, Q2) -> np.ndarray:
    """Q1 (.) Q2 = (eta1 q2 + eta2 q1 + S(q1) q2, eta1 eta2 - q1^T q2); R(Q1.Q2) = R(Q2) R(Q1)."""
    q1, e1 = np.asarray(Q1[:3], dtype=float), float(Q1[3])
    q2, e2 = np.asarray(Q2[:3], dtype=float), float(Q2[3])
    return np.concatenate((e1 * q2 + e2 * q1 + np.cross(q1, q2), [e1 * e2 - q1 @ q2]))


def inverse(Q) -> np.ndarray:
    """Q^{-1} = (-q, eta), the conjugate of a unit quaternion."""
    Q = np.asarray(Q, dtype=float)
    return np.array([-Q[0], -Q[1], -Q[2], Q[3]])


def normalize(Q) -> np.ndarray:
    """Scale Q to unit norm; raises ValueError for a zero or non-finite quaternion."""
    Q = np.asarray(Q, dtype=float)
    n = float(np.linalg.norm(Q))
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f'quaternion {Q.tolist()} cannot be normalized (norm {n})')
    return Q / n


def kinematics(Q, omega) -> np.ndarray:
    """dQ/dt for body rate omega (rad/s, body frame).

    q' = 1/2 (eta I + S(q)) w, eta' = -1/2 q^T w (1)
    """
    q, eta = np.asarray(Q[:3], dtype=float), float(Q[3])
    w = np.asarray(omega, dtype=float)
    return np.concatenate((0.5 * (eta * w + np.cross(q, w)), [-0.5 * q @ w]))


def rate_from_derivative(Q, Q_dot) -> np.ndarray:
    """Body rate omega from Q and dQ/dt (inverse of kinematics).

    omega = 2 [(eta I - S(q)) q' - eta' q]
    """
    q, eta = np.asarray(Q[:3], dtype=float), float(Q[3])
    qd, etad = np.asarray(Q_dot[:3], dtype=float), float(Q_dot[3])
    return 2.0 * (eta * qd - np.cross(q, qd) - etad * q)


def from_axis_angle(axis, angle: float) -> np.ndarray:
    """Q = (k sin(angle/2), cos(angle/2)) for the body rotated by angle (rad) about axis k."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    return np.concatenate((k * np.sin(0.5 * angle), [np.cos(0.5 * angle)]))


# --- vectorized form: runs on the last axis ------------------------------------------------------
def cross_many(a, b) -> np.ndarray:
    """a x b for (3, ...) arrays that broadcast (e.g. (3, N) with (3, 1))."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def dot_many(a, b) -> np.ndarray:
    """a . b per run for (k, N) arrays -> (N,) (an axis-0 sum: rows added in order)."""
    return (a * b).sum(axis=0)


def matvec_many(M, v) -> np.ndarray:
    """M v per run: M (3, 3, N), v (3, N) -> (3, N) (sum over an outer axis: terms in order)."""
    return (M * v[None]).sum(axis=1)


def matTvec_many(M, v) -> np.ndarray:
    """M^T v per run: M (3, 3, N), v (3, N) -> (3, N)."""
    return (M * v[:, None]).sum(axis=0)


def matmul_many(A, B) -> np.ndarray:
    """A B per run: (3, 3, N) x (3, 3, N) -> (3, 3, N)."""
    return (A[:, :, None] * B[None]).sum(axis=1)


def transpose_many(M) -> np.ndarray:
    """M^T per run for (3, 3, N)."""
    return M.transpose(1, 0, 2)


def rotation_many(Q) -> np.ndarray:
    """R(Q) per run (inertial -> body) for Q (4, N) -> (3, 3, N); see :func:`rotation`.

    R(Q) = (eta^2 - q^T q) I + 2 q q^T - 2 eta S(q), assembled in place (few numpy calls).
    """
    q, eta = Q[:3], Q[3]
    R = 2.0 * q[:, None] * q[None, :]
    s = eta * eta - dot_many(q, q)
    e2q = 2.0 * eta * q
    R[0, 0] += s
    R[1, 1] += s
    R[2, 2] += s
    R[0, 1] += e2q[2]
    R[0, 2] -= e2q[1]
    R[1, 0] -= e2q[2]
    R[1, 2] += e2q[0]
    R[2, 0] += e2q[1]
    R[2, 1] -= e2q[0]
    return R


def multiply_many(Q1, Q2) -> np.ndarray:
    """Q1 (.) Q2 per run for (4, N) arrays; see :func:`multiply`."""
    q1, e1, q2, e2 = Q1[:3], Q1[3], Q2[:3], Q2[3]
    return np.concatenate(
        (e1 * q2 + e2 * q1 + cross_many(q1, q2), (e1 * e2 - dot_many(q1, q2))[None])
    )


def inverse_many(Q) -> np.ndarray:
    """Q^{-1} = (-q, eta) per run for (4, N)."""
    return Q * _CONJ


_CONJ = np.array([-1.0, -1.0, -1.0, 1.0]).reshape(4, 1)


def normalize_many(Q) -> np.ndarray:
    """Q / |Q| per run for (4, N); a zero quaternion gives nan (callers mask such runs)."""
    n = np.sqrt(dot_many(Q, Q))
    with np.errstate(divide='ignore', invalid='ignore'):
        return Q / np.where(n > 1e-12, n, np.nan)


def kinematics_many(Q, omega) -> np.ndarray:
    """dQ/dt per run for Q (4, N) and body rate omega (3, N) rad/s; see :func:`kinematics`."""
    q, eta = Q[:3], Q[3]
    return np.concatenate(
        (0.5 * (eta * omega + cross_many(q, omega)), -0.5 * dot_many(q, omega)[None])
    )


def from_rotation_many(R) -> np.ndarray:
    """The unit quaternion (eta >= 0) whose R(Q) is R, per run: (3, 3, N) -> (4, N).

    Shepperd's method: the largest of 4 eta^2, 4 q_i^2 picks the well-conditioned branch.
    R is inertial -> body, as :func:`rotation_many` returns it.
    """
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    # 4 eta^2 = 1 + tr, 4 q_i^2 = 1 + 2 R_ii - tr; off-diagonal sums and differences give the rest.
    d = np.array(
        (1.0 + tr, 1.0 + 2.0 * R[0, 0] - tr, 1.0 + 2.0 * R[1, 1] - tr, 1.0 + 2.0 * R[2, 2] - tr)
    )
    k = np.argmax(d, axis=0)
    a12, a21 = R[0, 1] - R[1, 0], R[0, 1] + R[1, 0]  # R_01 - R_10 = 4 eta q3
    a20, a02 = R[2, 0] - R[0, 2], R[2, 0] + R[0, 2]
    a01, a10 = R[1, 2] - R[2, 1], R[1, 2] + R[2, 1]
    with np.errstate(divide='ignore', invalid='ignore'):
        s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(d, k[None], 0)[0], 0.0))
        cand = np.array(
            (
                (a01 / s, a20 / s, a12 / s, 0.25 * s),  # eta largest
                (0.25 * s, a21 / s, a02 / s, a01 / s),  # q1 largest
                (a21 / s, 0.25 * s, a10 / s, a20 / s),  # q2 largest
                (a02 / s, a10 / s, 0.25 * s, a12 / s),  # q3 largest
            )
        )
    Q = np.take_along_axis(cand, k[None, None], 0)[0]
    return Q * np.where(Q[3] < 0.0, -1.0, 1.0)
