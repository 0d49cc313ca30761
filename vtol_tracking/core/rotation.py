"""Unit-quaternion algebra in the paper's convention (Section 2; docs/derivation.md §1).

The only module that multiplies quaternions or rotates vectors by them. Three forms:

* **vectorized** (numpy): every function takes ``(..., 4)`` quaternions and ``(..., 3)`` vectors
  and broadcasts over the leading axes; ``(4,)`` and ``(3,)`` work as one sample.
* **scalar** (``*_scalar``, Python floats, no allocation of arrays): the control hot path.
* **component-major** (``*_many``, for :mod:`vtol_tracking.core.batch`): runs on the *last*
  axis, a quaternion (4, N), a vector (3, N), a matrix (3, 3, N), so one component of all runs
  is a contiguous row; plain products and sums in a fixed order (no einsum or BLAS), so each
  run's result does not depend on N or on its place in the batch (what makes study shards
  merge bit for bit).

A quaternion is ``Q = (q1, q2, q3, eta)``: vector part first, scalar last. ``R(Q)`` maps
inertial (world) coordinates to body coordinates. Read as a Hamilton quaternion (x, y, z, w),
the same four numbers are the body-to-world rotation ``R(Q)^T`` (geometry_msgs' meaning), and
the paper's product is the Hamilton product; so these functions serve the paper's frames and
REP-103 messages alike, each within its own frames. Frame *conversions* live in
:mod:`vtol_tracking.core.frames`, not here.
"""

from __future__ import annotations

import math

import numpy as np

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
E3 = np.array([0.0, 0.0, 1.0])


# --- vectorized form -----------------------------------------------------------------------------
def skew(x) -> np.ndarray:
    """S(x): the cross-product matrix, ``S(x) @ u == np.cross(x, u)``; (..., 3) -> (..., 3, 3)."""
    x = np.asarray(x, dtype=float)
    x1, x2, x3 = x[..., 0], x[..., 1], x[..., 2]
    S = np.zeros(x.shape + (3,))  # filled in place: a quarter of the cost of nested np.stack
    S[..., 0, 1], S[..., 0, 2] = -x3, x2
    S[..., 1, 0], S[..., 1, 2] = x3, -x1
    S[..., 2, 0], S[..., 2, 1] = -x2, x1
    return S


def cross(a, b) -> np.ndarray:
    """a x b for (..., 3) arrays that broadcast: np.cross's arithmetic, in the same order, without
    its axis handling (which costs more than the products on 3-vectors)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    c = np.empty(np.broadcast_shapes(a.shape, b.shape))
    c[..., 0] = a2 * b3 - a3 * b2
    c[..., 1] = a3 * b1 - a1 * b3
    c[..., 2] = a1 * b2 - a2 * b1
    return c


def rotation(Q) -> np.ndarray:
    """R(Q) = (eta^2 - q^T q) I + 2 q q^T - 2 eta S(q): inertial -> body (paper, Sec. 2).

    (..., 4) -> (..., 3, 3).
    """
    Q = np.asarray(Q, dtype=float)
    q, eta = Q[..., :3], Q[..., 3]
    s = eta * eta - np.einsum('...i,...i->...', q, q)
    return (
        s[..., None, None] * np.eye(3)
        + 2.0 * q[..., :, None] * q[..., None, :]
        - 2.0 * eta[..., None, None] * skew(q)
    )


def multiply(Q1, Q2) -> np.ndarray:
    """Q1 (.) Q2 = (eta1 q2 + eta2 q1 + S(q1) q2, eta1 eta2 - q1^T q2); R(Q1.Q2) = R(Q2) R(Q1).

    The Hamilton product of (x, y, z, w) quaternions; (..., 4) x (..., 4) -> (..., 4).
    """
    Q1 = np.asarray(Q1, dtype=float)
    Q2 = np.asarray(Q2, dtype=float)
    q1, e1 = Q1[..., :3], Q1[..., 3:4]
    q2, e2 = Q2[..., :3], Q2[..., 3:4]
    vec = e1 * q2 + e2 * q1 + cross(q1, q2)
    sca = e1 * e2 - np.einsum('...i,...i->...', q1, q2)[..., None]
    return np.concatenate((vec, sca), axis=-1)


def inverse(Q) -> np.ndarray:
    """Q^{-1} = (-q, eta), the conjugate of a unit quaternion; (..., 4)."""
    return np.asarray(Q, dtype=float) * np.array([-1.0, -1.0, -1.0, 1.0])


def to_body(Q, v) -> np.ndarray:
    """R(Q) v: a world vector in body coordinates; (..., 4), (..., 3) -> (..., 3)."""
    return _rotate(inverse(Q), v)


def to_world(Q, v) -> np.ndarray:
    """R(Q)^T v: a body vector in world coordinates (geometry_msgs attitude: body -> world)."""
    return _rotate(Q, v)


def _rotate(Q, v) -> np.ndarray:
    # Hamilton rotation Q (x) (v, 0) (x) Q^-1 = v + 2 eta (q x v) + 2 q x (q x v)
    Q = np.asarray(Q, dtype=float)
    v = np.asarray(v, dtype=float)
    q, eta = Q[..., :3], Q[..., 3:4]
    t = 2.0 * cross(q, v)
    return v + eta * t + cross(q, t)


def normalize(Q) -> np.ndarray:
    """Q scaled to unit norm; ValueError for a zero or non-finite quaternion. (..., 4)."""
    Q = np.asarray(Q, dtype=float)
    n = np.linalg.norm(Q, axis=-1, keepdims=True)
    if not (np.all(np.isfinite(n)) and np.all(n >= 1e-12)):
        raise ValueError(
            f'quaternion {Q.tolist()} cannot be normalized (norm {n.ravel().tolist()})'
        )
    return Q / n


def kinematics(Q, omega) -> np.ndarray:
    """dQ/dt for body rate omega (rad/s, body): q' = 1/2 (eta I + S(q)) w, eta' = -1/2 q^T w (1).

    Equal to 1/2 Q (.) (omega, 0). (..., 4), (..., 3) -> (..., 4).
    """
    Q = np.asarray(Q, dtype=float)
    w = np.asarray(omega, dtype=float)
    q, eta = Q[..., :3], Q[..., 3:4]
    return np.concatenate(
        (0.5 * (eta * w + cross(q, w)), -0.5 * np.einsum('...i,...i->...', q, w)[..., None]), -1
    )


def rate_from_derivative(Q, Q_dot) -> np.ndarray:
    """Body rate omega from Q and dQ/dt: 2 [(eta I - S(q)) q' - eta' q] (inverse of (1))."""
    Q = np.asarray(Q, dtype=float)
    Qd = np.asarray(Q_dot, dtype=float)
    q, eta = Q[..., :3], Q[..., 3:4]
    qd, etad = Qd[..., :3], Qd[..., 3:4]
    return 2.0 * (eta * qd - cross(q, qd) - etad * q)


def exp(phi) -> np.ndarray:
    """The unit quaternion (sin(|phi|/2) phi/|phi|, cos(|phi|/2)) of a rotation vector phi (rad).

    For a constant body rate omega over dt, Q(t + dt) = Q(t) (.) exp(omega dt) exactly.
    (..., 3) -> (..., 4).
    """
    phi = np.asarray(phi, dtype=float)
    a = np.linalg.norm(phi, axis=-1, keepdims=True)
    half = 0.5 * a
    # sin(a/2)/a -> 1/2 - a^2/48 as a -> 0 (no division by zero)
    with np.errstate(invalid='ignore', divide='ignore'):
        k = np.where(a > 1e-8, np.sin(half) / np.where(a > 0, a, 1.0), 0.5 - a * a / 48.0)
    return np.concatenate((k * phi, np.cos(half)), axis=-1)


def log(Q) -> np.ndarray:
    """The rotation vector phi (rad, |phi| <= pi) of a unit quaternion: the inverse of :func:`exp`.

    Q and -Q give the same phi (the shorter rotation). With Q = Q_prev^{-1} (.) Q_next it is
    the body-frame increment from Q_prev to Q_next: omega dt for a constant rate.
    (..., 4) -> (..., 3).
    """
    Q = np.asarray(Q, dtype=float)
    sign = np.where(Q[..., 3:4] < 0.0, -1.0, 1.0)
    v, s = sign * Q[..., :3], sign * Q[..., 3:4]
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    # 2 atan2(n, s) / n -> 2/s (1 - n^2 / (3 s^2)) as n -> 0
    with np.errstate(invalid='ignore', divide='ignore'):
        k = np.where(
            n > 1e-6,
            2.0 * np.arctan2(n, s) / np.where(n > 0, n, 1.0),
            2.0 / s * (1.0 - n * n / (3.0 * s * s)),
        )
    return k * v


def from_axis_angle(axis, angle: float) -> np.ndarray:
    """Q = (k sin(angle/2), cos(angle/2)): the body rotated by angle (rad) about axis k."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k, axis=-1, keepdims=True)
    return exp(k * np.asarray(angle, dtype=float)[..., None])


# --- scalar form (hot path) ----------------------------------------------------------------------
def rotation_scalar(q1: float, q2: float, q3: float, eta: float) -> tuple:
    """R(Q) row-major as 9 floats, inertial -> body (the hot path's :func:`rotation`)."""
    s = eta * eta - q1 * q1 - q2 * q2 - q3 * q3
    return (
        s + 2 * q1 * q1,
        2 * q1 * q2 + 2 * eta * q3,
        2 * q1 * q3 - 2 * eta * q2,
        2 * q2 * q1 - 2 * eta * q3,
        s + 2 * q2 * q2,
        2 * q2 * q3 + 2 * eta * q1,
        2 * q3 * q1 + 2 * eta * q2,
        2 * q3 * q2 - 2 * eta * q1,
        s + 2 * q3 * q3,
    )


def multiply_scalar(a, b) -> tuple:
    """Q1 (.) Q2 on 4-tuples of floats (the hot path's :func:`multiply`)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + bw * ax + ay * bz - az * by,
        aw * by + bw * ay + az * bx - ax * bz,
        aw * bz + bw * az + ax * by - ay * bx,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def kinematics_scalar(q1, q2, q3, eta, w1, w2, w3) -> tuple:
    """:func:`kinematics` on floats: dQ/dt (4 floats) for the body rate (w1, w2, w3) rad/s (1).

    The plant's (1) and the controller's (12) (Q~ at omega~) use exactly these expressions.
    """
    return (
        0.5 * (eta * w1 + q2 * w3 - q3 * w2),
        0.5 * (eta * w2 + q3 * w1 - q1 * w3),
        0.5 * (eta * w3 + q1 * w2 - q2 * w1),
        -0.5 * (q1 * w1 + q2 * w2 + q3 * w3),
    )


def body_z_scalar(q1, q2, q3, eta) -> tuple:
    """R(Q)^T e3 = the third row of R(Q): the body z axis in world coordinates (3 floats).

    Plain arithmetic, so it also runs elementwise on equal-shape arrays (core.batch's rows).
    """
    return (
        2.0 * (q1 * q3 + eta * q2),
        2.0 * (q2 * q3 - eta * q1),
        eta * eta - q1 * q1 - q2 * q2 + q3 * q3,
    )


def yaw_scalar(q1: float, q2: float, q3: float, eta: float) -> float:
    """Heading (rad, in (-pi, pi]) of the body x axis about world z: the Z-Y-X yaw of the
    body -> world rotation (x, y, z, w) = (q1, q2, q3, eta), as geometry_msgs reads it."""
    return math.atan2(2.0 * (eta * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))


def to_body_scalar(Q, v) -> tuple:
    """R(Q) v on floats: a world vector in body coordinates."""
    q1, q2, q3, eta = Q
    return _rotate_scalar(-q1, -q2, -q3, eta, v)


def to_world_scalar(Q, v) -> tuple:
    """R(Q)^T v on floats: a body vector in world coordinates."""
    q1, q2, q3, eta = Q
    return _rotate_scalar(q1, q2, q3, eta, v)


def _rotate_scalar(q1, q2, q3, eta, v) -> tuple:
    v1, v2, v3 = v
    t1 = 2.0 * (q2 * v3 - q3 * v2)
    t2 = 2.0 * (q3 * v1 - q1 * v3)
    t3 = 2.0 * (q1 * v2 - q2 * v1)
    return (
        v1 + eta * t1 + q2 * t3 - q3 * t2,
        v2 + eta * t2 + q3 * t1 - q1 * t3,
        v3 + eta * t3 + q1 * t2 - q2 * t1,
    )


def exp_scalar(p1: float, p2: float, p3: float) -> tuple:
    """:func:`exp` on floats: the unit quaternion of the rotation vector (p1, p2, p3) rad."""
    a = math.sqrt(p1 * p1 + p2 * p2 + p3 * p3)
    k = math.sin(0.5 * a) / a if a > 1e-8 else 0.5 - a * a / 48.0
    return (k * p1, k * p2, k * p3, math.cos(0.5 * a))


def log_scalar(q1: float, q2: float, q3: float, eta: float) -> tuple:
    """:func:`log` on floats: the rotation vector (rad) of (q1, q2, q3, eta), sign-invariant."""
    if eta < 0.0:  # the other sign: the same rotation, the shorter way
        q1, q2, q3, eta = -q1, -q2, -q3, -eta
    n = math.sqrt(q1 * q1 + q2 * q2 + q3 * q3)
    k = 2.0 * math.atan2(n, eta) / n if n > 1e-6 else 2.0 / eta * (1.0 - n * n / (3.0 * eta * eta))
    return (k * q1, k * q2, k * q3)


def relative_rotation_vector_scalar(Q_prev, Q) -> tuple:
    """log(Q_prev^{-1} (.) Q) on floats: the body-frame rotation vector (rad) from Q_prev to Q.

    Unchanged when either argument changes sign; omega dt for a constant body rate omega.
    """
    a1, a2, a3, ae = Q_prev
    return log_scalar(*multiply_scalar((-a1, -a2, -a3, ae), Q))


# --- component-major form (core.batch): runs on the last axis ------------------------------------
# numpy is call-bound on these small arrays: the sums are np.add.reduce, ndarray.sum without
# its Python wrapper (a quarter fewer instructions per call, the same additions in the same order)
_add = np.add.reduce


def cross_many(a, b) -> np.ndarray:
    """a x b for (3, ...) arrays that broadcast (e.g. (3, N) with (3, 1))."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def dot_many(a, b) -> np.ndarray:
    """a . b per run for (k, N) arrays -> (N,) (an axis-0 sum: rows added in order)."""
    return _add(a * b, 0)


def matvec_many(M, v) -> np.ndarray:
    """M v per run: M (3, 3, N), v (3, N) -> (3, N) (sum over an outer axis: terms in order)."""
    return _add(M * v[None], 1)


def matTvec_many(M, v) -> np.ndarray:
    """M^T v per run: M (3, 3, N), v (3, N) -> (3, N)."""
    return _add(M * v[:, None], 0)


def matmul_many(A, B) -> np.ndarray:
    """A B per run: (3, 3, N) x (3, 3, N) -> (3, 3, N)."""
    return _add(A[:, :, None] * B[None], 1)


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
