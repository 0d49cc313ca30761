"""Unit-quaternion algebra in the paper's convention (Section 2 of the paper).

A quaternion is a length-4 array ``Q = (q1, q2, q3, eta)``: vector part first, scalar last.
``R(Q)`` maps inertial (world) coordinates to body coordinates. Read as a Hamilton
quaternion (x, y, z, w), the same four numbers give the body-to-world rotation ``R(Q)^T``.
Frame conversions live in :mod:`vtol_tracking.core.frames`, not here.
"""
from __future__ import annotations

import math

import numpy as np

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
E3 = np.array([0.0, 0.0, 1.0])


def skew(x) -> np.ndarray:
    """S(x): the cross-product matrix, ``S(x) @ u == np.cross(x, u)``."""
    return np.array([[0.0, -x[2], x[1]],
                     [x[2], 0.0, -x[0]],
                     [-x[1], x[0], 0.0]])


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
        raise ValueError(f"quaternion {Q.tolist()} cannot be normalized (norm {n})")
    return Q / n


def kinematics(Q, omega) -> np.ndarray:
    """dQ/dt for body rate omega (rad/s, body frame): q' = 1/2 (eta I + S(q)) w, eta' = -1/2 q^T w (1)."""
    q, eta = np.asarray(Q[:3], dtype=float), float(Q[3])
    w = np.asarray(omega, dtype=float)
    return np.concatenate((0.5 * (eta * w + np.cross(q, w)), [-0.5 * q @ w]))


def rate_from_derivative(Q, Q_dot) -> np.ndarray:
    """Body rate omega from Q and dQ/dt: omega = 2 [(eta I - S(q)) q' - eta' q] (inverse of kinematics)."""
    q, eta = np.asarray(Q[:3], dtype=float), float(Q[3])
    qd, etad = np.asarray(Q_dot[:3], dtype=float), float(Q_dot[3])
    return 2.0 * (eta * qd - np.cross(q, qd) - etad * q)


def from_axis_angle(axis, angle: float) -> np.ndarray:
    """Q = (k sin(angle/2), cos(angle/2)) for a rotation of the body by angle (rad) about axis k."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    return np.concatenate((k * np.sin(0.5 * angle), [np.cos(0.5 * angle)]))


def from_rotation_vector(phi) -> np.ndarray:
    """Q = exp(phi / 2): the rotation by |phi| rad about phi / |phi| (identity for phi = 0).

    With Q' = 1/2 Q (.) (omega, 0) (the kinematics (1)), a constant body rate omega gives
    Q(t + dt) = Q(t) (.) from_rotation_vector(omega dt).
    """
    x, y, z = (float(c) for c in phi)
    n = math.sqrt(x * x + y * y + z * z)
    # sin(n/2)/n, with its series where n is tiny (relative error < 1e-16 below 1e-4)
    c = math.sin(0.5 * n) / n if n > 1e-4 else 0.5 - n * n / 48.0
    return np.array([c * x, c * y, c * z, math.cos(0.5 * n)])


def relative_rotation_vector(Q_prev, Q) -> tuple:
    """phi (rad, body frame of Q_prev) with Q = Q_prev (.) exp(phi / 2), the shortest (|phi| <= pi).

    Scalar form (hot path). The inverse of :func:`from_rotation_vector` applied to
    Q_prev^{-1} (.) Q; unchanged when either argument changes sign (Q and -Q are one attitude).
    For a constant body rate omega over dt it returns omega dt exactly (up to rounding).
    """
    a1, a2, a3, ae = (float(c) for c in Q_prev)
    b1, b2, b3, be = (float(c) for c in Q)
    # Q_prev^{-1} (.) Q with Q_prev^{-1} = (-a, ae): (ae b - be a - a x b, ae be + a . b)
    x = ae * b1 - be * a1 - (a2 * b3 - a3 * b2)
    y = ae * b2 - be * a2 - (a3 * b1 - a1 * b3)
    z = ae * b3 - be * a3 - (a1 * b2 - a2 * b1)
    s = ae * be + a1 * b1 + a2 * b2 + a3 * b3
    if s < 0.0:  # the other sign of the increment: the same rotation, the shorter way
        x, y, z, s = -x, -y, -z, -s
    n = math.sqrt(x * x + y * y + z * z)
    # 2 atan2(n, s) / n, with its series where n is tiny (then s ~ 1)
    c = 2.0 * math.atan2(n, s) / n if n > 1e-6 else 2.0 / s * (1.0 - n * n / (3.0 * s * s))
    return (c * x, c * y, c * z)
