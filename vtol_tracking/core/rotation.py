"""Unit-quaternion algebra in the paper's convention (Section 2; docs/derivation.md §1).

The only module that multiplies quaternions or rotates vectors by them. Two forms:

* **vectorized** (numpy): every function takes ``(..., 4)`` quaternions and ``(..., 3)`` vectors
  and broadcasts over the leading axes; ``(4,)`` and ``(3,)`` work as one sample.
* **scalar** (``*_scalar``, Python floats, no allocation of arrays): the control hot path.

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
    z = np.zeros_like(x[..., 0])
    x1, x2, x3 = x[..., 0], x[..., 1], x[..., 2]
    return np.stack(
        (np.stack((z, -x3, x2), -1), np.stack((x3, z, -x1), -1), np.stack((-x2, x1, z), -1)), -2
    )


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
    vec = e1 * q2 + e2 * q1 + np.cross(q1, q2)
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
    t = 2.0 * np.cross(q, v)
    return v + eta * t + np.cross(q, t)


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
        (0.5 * (eta * w + np.cross(q, w)), -0.5 * np.einsum('...i,...i->...', q, w)[..., None]), -1
    )


def rate_from_derivative(Q, Q_dot) -> np.ndarray:
    """Body rate omega from Q and dQ/dt: 2 [(eta I - S(q)) q' - eta' q] (inverse of (1))."""
    Q = np.asarray(Q, dtype=float)
    Qd = np.asarray(Q_dot, dtype=float)
    q, eta = Q[..., :3], Q[..., 3:4]
    qd, etad = Qd[..., :3], Qd[..., 3:4]
    return 2.0 * (eta * qd - np.cross(q, qd) - etad * q)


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
