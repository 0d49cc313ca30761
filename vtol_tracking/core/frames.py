"""The one module that owns frame and quaternion conventions. Nothing else converts frames.

Frames
------
* **paper**: world z down (gravity +g e3), body x-forward z-down; quaternion (q, eta) with
  R(Q) inertial->body (see :mod:`vtol_tracking.core.rotation`).
* **ros**: REP-103, world ENU-like (z up), body FLU; quaternions are geometry_msgs (x, y, z, w),
  body-to-world.
* **ned/frd**: PX4's world north-east-down and body forward-right-down.

paper <-> ros is the proper rotation D = diag(1, -1, -1) (pi about x) applied to both world
and body frames (docs/derivation.md §2). It is an exact symmetry of the dynamics, so norms of
errors are unchanged. ENU/FLU <-> NED/FRD is a different map (swap x/y, flip z; FLU->FRD flips
y and z); do not confuse the two.
"""

from __future__ import annotations

import math

import numpy as np

from .rotation import multiply

#: pi about x: world and body map between the paper's z-down frames and REP-103 z-up frames.
D = np.diag([1.0, -1.0, -1.0])
#: ENU -> NED for world vectors (swap x/y, flip z).
ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: FLU -> FRD for body vectors (pi about x).
FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


# --- paper <-> REP-103 ------------------------------------------------------------------------
def vec_paper_to_ros(v) -> np.ndarray:
    """World or body vector, paper frame -> REP-103 (ENU world / FLU body): D v."""
    v = np.asarray(v, dtype=float)
    return v * np.array([1.0, -1.0, -1.0])


#: D is its own inverse.
vec_ros_to_paper = vec_paper_to_ros


def quat_paper_to_ros(Q) -> np.ndarray:
    """Paper attitude (q1, q2, q3, eta) -> geometry_msgs (x, y, z, w) body(FLU)-to-world(ENU).

    The paper's four numbers, read as Hamilton (x, y, z, w), rotate paper-body to paper-world;
    conjugating by D gives (q1, -q2, -q3, eta). Works on (4,) or (N, 4) arrays.
    """
    Q = np.asarray(Q, dtype=float)
    return Q * np.array([1.0, -1.0, -1.0, 1.0])


#: The map is an involution.
quat_ros_to_paper = quat_paper_to_ros


def quat_paper_to_ros_fast(q1: float, q2: float, q3: float, eta: float) -> tuple:
    """Scalar form of :func:`quat_paper_to_ros` for the control hot path (no allocation)."""
    return (q1, -q2, -q3, eta)


def vec_paper_to_ros_fast(x: float, y: float, z: float) -> tuple:
    """Scalar form of :func:`vec_paper_to_ros` for the control hot path."""
    return (x, -y, -z)


quat_ros_to_paper_fast = quat_paper_to_ros_fast
vec_ros_to_paper_fast = vec_paper_to_ros_fast


# --- REP-103 <-> PX4 ----------------------------------------------------------------------------
def enu_to_ned(v) -> np.ndarray:
    """World vector ENU -> NED: (x, y, z) -> (y, x, -z). Its own inverse."""
    v = np.asarray(v, dtype=float)
    return v @ ENU_TO_NED.T


ned_to_enu = enu_to_ned


def flu_to_frd(v) -> np.ndarray:
    """Body vector FLU -> FRD: (x, y, z) -> (x, -y, -z). Its own inverse."""
    v = np.asarray(v, dtype=float)
    return v @ FLU_TO_FRD.T


frd_to_flu = flu_to_frd


# Quaternion (x, y, z, w) of the world map ENU->NED, and of the body map FLU->FRD (pi about x).
_Q_NED_FROM_ENU = np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0])
_Q_FLU_FROM_FRD = np.array([1.0, 0.0, 0.0, 0.0])


def quat_enu_flu_to_ned_frd(q_xyzw) -> np.ndarray:
    """Attitude body(FLU)->world(ENU) as (x, y, z, w) -> body(FRD)->world(NED), as PX4 uses.

    R_ned_frd = R_ned_enu R_enu_flu R_flu_frd.
    """
    return multiply(multiply(_Q_NED_FROM_ENU, np.asarray(q_xyzw, dtype=float)), _Q_FLU_FROM_FRD)


def quat_ned_frd_to_enu_flu(q_xyzw) -> np.ndarray:
    """Inverse of :func:`quat_enu_flu_to_ned_frd`."""
    inv = np.array([-1.0, -1.0, -1.0, 1.0])
    return multiply(
        multiply(_Q_NED_FROM_ENU * inv, np.asarray(q_xyzw, dtype=float)), _Q_FLU_FROM_FRD * inv
    )


# Scalar forms of the REP-103 <-> PX4 maps for the bridges' hot path (floats, no arrays).
_C = math.sqrt(0.5)


def enu_to_ned_fast(x: float, y: float, z: float) -> tuple:
    """Scalar form of :func:`enu_to_ned` (its own inverse)."""
    return (y, x, -z)


ned_to_enu_fast = enu_to_ned_fast


def flu_to_frd_fast(x: float, y: float, z: float) -> tuple:
    """Scalar form of :func:`flu_to_frd` (its own inverse)."""
    return (x, -y, -z)


frd_to_flu_fast = flu_to_frd_fast


def quat_enu_flu_to_ned_frd_wxyz_fast(x: float, y: float, z: float, w: float) -> tuple:
    """Attitude body(FLU)->world(ENU) as geometry_msgs (x, y, z, w) -> body(FRD)->world(NED)
    as PX4's (w, x, y, z): :func:`quat_enu_flu_to_ned_frd` then :func:`xyzw_to_wxyz`, on floats.

    The product q_ned_enu (x) q (x) q_flu_frd in closed form; the sign is chosen so that a level
    vehicle facing east (identity in ENU/FLU) gives w > 0.
    """
    c = _C
    return (c * (w + z), c * (x + y), c * (x - y), c * (w - z))


def quat_ned_frd_wxyz_to_enu_flu_fast(w: float, x: float, y: float, z: float) -> tuple:
    """Inverse of :func:`quat_enu_flu_to_ned_frd_wxyz_fast`: PX4's (w, x, y, z) body FRD ->
    world NED to geometry_msgs (x, y, z, w) body FLU -> world ENU."""
    c = _C
    return (c * (x + y), c * (x - y), c * (w - z), c * (w + z))


# --- quaternion component order ------------------------------------------------------------------
def xyzw_to_wxyz(q) -> np.ndarray:
    """(x, y, z, w) -> (w, x, y, z). Works on (4,) or (N, 4)."""
    q = np.asarray(q, dtype=float)
    return q[..., [3, 0, 1, 2]]


def wxyz_to_xyzw(q) -> np.ndarray:
    """(w, x, y, z) -> (x, y, z, w). Works on (4,) or (N, 4)."""
    q = np.asarray(q, dtype=float)
    return q[..., [1, 2, 3, 0]]


# --- composite objects ---------------------------------------------------------------------------
def reference_ros_to_paper(ref):
    """A trajectory Reference with every vector mapped REP-103 world -> paper world (D x).

    yaw is measured about world z, which D flips: yaw_paper = -yaw_ros.
    """
    import dataclasses

    return dataclasses.replace(
        ref,
        p=vec_ros_to_paper(ref.p),
        v=vec_ros_to_paper(ref.v),
        a=vec_ros_to_paper(ref.a),
        j=vec_ros_to_paper(ref.j),
        s=vec_ros_to_paper(ref.s),
        yaw=-ref.yaw,
    )


reference_paper_to_ros = reference_ros_to_paper


def reference_values_ros_to_paper(t: float, p, v, a, j, s, yaw: float = 0.0):
    """A REP-103 world reference sample (3-tuples of floats; t s, yaw rad about world z) -> the
    paper-frame Reference holding float tuples: :func:`reference_ros_to_paper` for the hot path
    (no numpy). D maps the heading as the z component of a world rotation vector: -yaw."""
    from .trajectory import Reference

    f = vec_ros_to_paper_fast
    return Reference(t, f(*p), f(*v), f(*a), f(*j), f(*s), f(0.0, 0.0, yaw)[2])


def reference_ros_to_paper_fast(ref):
    """:func:`reference_ros_to_paper` on floats (a Reference of tuples out), e.g. for
    ``ReferenceClock.sample_fast`` (the controller's ``reference_source: internal``)."""

    def f3(x):
        return (float(x[0]), float(x[1]), float(x[2]))

    return reference_values_ros_to_paper(
        ref.t, f3(ref.p), f3(ref.v), f3(ref.a), f3(ref.j), f3(ref.s), float(ref.yaw)
    )
