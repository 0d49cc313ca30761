"""Messages <-> core types. Every frame change goes through :mod:`vtol_tracking.core.frames`.

Messages are REP-103 (world ENU-like z up, body FLU; quaternions geometry_msgs (x, y, z, w)
body-to-world); the core works in the paper's frames (z down). The hot-path functions take and
fill *cached* message objects and work on Python floats (``frames.*_fast``): no numpy, no new
messages per control step.

Stamps are integer nanoseconds (``stamp_ns``) so that grids like k / rate are exact and
comparisons between topics are exact.
"""

from __future__ import annotations

import fractions
import functools
import math

import numpy as np

from ..core import frames, rotation
from ..core.trajectory import Reference

_vec_r2p = frames.vec_ros_to_paper_fast
_vec_p2r = frames.vec_paper_to_ros_fast
_quat_r2p = frames.quat_ros_to_paper_fast
_quat_p2r = frames.quat_paper_to_ros_fast


# --- time ---------------------------------------------------------------------------------------
def stamp_ns(stamp) -> int:
    """builtin_interfaces/Time -> int ns."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp, ns: int) -> None:
    """Write int ns into a builtin_interfaces/Time (in place)."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    stamp.sec = sec
    stamp.nanosec = nsec


@functools.lru_cache(maxsize=64)
def _rate_fraction(rate: float) -> tuple:
    f = fractions.Fraction(rate)  # a float is a dyadic rational: exact
    return f.numerator, f.denominator


def grid_ns(k: int, rate: float) -> int:
    """Stamp of grid point k of a rate (Hz), in ns: round(k * 1e9 / rate), in exact integer
    arithmetic (also for wall-clock k ~ 1e12), so every stamp is on the grid and never drifts."""
    num, den = _rate_fraction(rate)
    q, r = divmod(k * 1_000_000_000 * den, num)
    return q + (1 if 2 * r >= num else 0)


def grid_index_at_or_after(ns: int, rate: float) -> int:
    """Smallest k with grid_ns(k, rate) >= ns (exact)."""
    num, den = _rate_fraction(rate)
    k = -(-(ns * num) // (1_000_000_000 * den))  # ceil(ns * rate / 1e9)
    while k > 0 and grid_ns(k - 1, rate) >= ns:
        k -= 1
    while grid_ns(k, rate) < ns:
        k += 1
    return k


class Grid:
    """The stamps k / rate (exact ns) of a stream decimated from a faster loop.

    ``due(ns)`` is True once per grid point: at the first loop stamp at or after it (the imu and
    ground-truth streams of the simulator, which run at their own rates).
    """

    def __init__(self, rate: float):
        self.rate = float(rate)
        self.j = 0
        self.next_ns = 0

    def due(self, ns: int) -> bool:
        if ns < self.next_ns:
            return False
        self.j = grid_index_at_or_after(ns + 1, self.rate)
        self.next_ns = grid_ns(self.j, self.rate)
        return True


def period_ns(rate: float) -> int:
    return int(round(1e9 / rate))


# --- controller inputs ---------------------------------------------------------------------------
def pose_values(msg) -> tuple:
    """geometry_msgs/Pose -> (x, y, z, qx, qy, qz, qw) floats (the raw CDR order)."""
    pos, ori = msg.position, msg.orientation
    return (pos.x, pos.y, pos.z, ori.x, ori.y, ori.z, ori.w)


def pose_to_paper(msg):
    """geometry_msgs/Pose (world ENU, body FLU) -> (p, Q) paper tuples."""
    return pose_values_to_paper(pose_values(msg))


def pose_values_to_paper(vals):
    """(x, y, z, qx, qy, qz, qw) REP-103 -> (p, Q) paper tuples (no checks: the supervisor
    rejects non-finite and degenerate poses, and counts them)."""
    x, y, z, qx, qy, qz, qw = vals
    return _vec_r2p(x, y, z), _quat_r2p(qx, qy, qz, qw)


def vector3_to_paper(v):
    """geometry_msgs/Vector3 (world or body, REP-103) -> paper tuple, or None if not finite."""
    return values3_to_paper(v.x, v.y, v.z)


def values3_to_paper(x, y, z):
    """REP-103 vector (x, y, z) -> paper tuple, or None if not finite."""
    s = x + y + z
    if s - s != 0.0:
        return None
    return _vec_r2p(x, y, z)


def finite3(v):
    """(x, y, z) unchanged if finite, else None."""
    s = v[0] + v[1] + v[2]
    return None if s - s != 0.0 else v


def all_finite(values) -> bool:
    """True unless a value is NaN or inf (their sum then is, and s - s is NaN)."""
    s = sum(values)
    return s - s == 0.0


def vector3_tuple(v):
    """geometry_msgs/Vector3 -> (x, y, z) floats in the message's frame, or None if not finite."""
    x, y, z = v.x, v.y, v.z
    s = x + y + z
    return None if s - s != 0.0 else (x, y, z)


def yaw_of(q) -> float:
    """Heading (rad, about world +z) of a geometry_msgs/Quaternion."""
    return yaw_of_values(q.x, q.y, q.z, q.w)


#: yaw_of_values(x, y, z, w): heading (rad, about world +z) of a quaternion (x, y, z, w)
yaw_of_values = rotation.yaw_scalar


def wrench_values(thrust: float, tau_paper) -> tuple:
    """(fx, fy, fz, tx, ty, tz) body FLU of a paper-frame command.

    Force (0, 0, T), torque D tau.
    """
    tx, ty, tz = _vec_p2r(*tau_paper)
    return (0.0, 0.0, float(thrust), tx, ty, tz)


def wrench_values_to_paper(vals):
    """(fx, fy, fz, tx, ty, tz) body FLU -> (thrust, tau paper), or None if not finite."""
    _, _, T, tx, ty, tz = vals
    s = T + tx + ty + tz
    if s - s != 0.0:
        return None
    return T, _vec_r2p(tx, ty, tz)


def vec_p2r(v) -> tuple:
    """Paper vector -> REP-103 tuple."""
    return _vec_p2r(v[0], v[1], v[2])


def quat_p2r(Q) -> tuple:
    """Paper attitude -> geometry_msgs (x, y, z, w) tuple."""
    return _quat_p2r(Q[0], Q[1], Q[2], Q[3])


def reference_to_paper(
    t: float, p_ros, v_ros, a_ros, j_ros, s_ros, yaw_ros: float = 0.0
) -> Reference:
    """A REP-103 reference sample (tuples) -> paper-frame Reference (through frames)."""
    b = np.array((p_ros, v_ros, a_ros, j_ros, s_ros), dtype=float)
    ref = Reference(float(t), b[0], b[1], b[2], b[3], b[4], float(yaw_ros))
    return frames.reference_ros_to_paper(ref)


# --- controller outputs --------------------------------------------------------------------------
def set_vector3(v, xyz) -> None:
    v.x, v.y, v.z = xyz


def set_wrench(msg, thrust: float, tau_paper) -> None:
    """WrenchStamped body FLU: force = (0, 0, T) (thrust along +z body), torque = D tau."""
    w = msg.wrench
    f = w.force
    f.x = 0.0
    f.y = 0.0
    f.z = float(thrust)
    tq = w.torque
    tq.x, tq.y, tq.z = _vec_p2r(*tau_paper)


def set_vector3_paper(v, xyz_paper) -> None:
    """Vector3 <- paper vector (world or body), mapped to REP-103."""
    v.x, v.y, v.z = _vec_p2r(*xyz_paper)


def set_quaternion_paper(q, Q_paper) -> None:
    """Quaternion <- paper attitude (q1, q2, q3, eta), as geometry_msgs (x, y, z, w)."""
    q.x, q.y, q.z, q.w = _quat_p2r(*Q_paper)


def wrench_to_paper(msg):
    """WrenchStamped (body FLU) -> (thrust N, tau paper body) or None if not finite.

    Thrust is force.z (the body thrust axis); force.x/y are ignored (a VTOL has one thrust axis).
    """
    f, tq = msg.wrench.force, msg.wrench.torque
    T, tx, ty, tz = f.z, tq.x, tq.y, tq.z
    s = T + tx + ty + tz
    if s - s != 0.0:
        return None
    return T, _vec_r2p(tx, ty, tz)


# --- simulator outputs ---------------------------------------------------------------------------
def set_pose_paper(pose, p_paper, Q_paper) -> None:
    """geometry_msgs/Pose <- paper position (world) and attitude."""
    pos, ori = pose.position, pose.orientation
    pos.x, pos.y, pos.z = _vec_p2r(*p_paper)
    ori.x, ori.y, ori.z, ori.w = _quat_p2r(*Q_paper)


def set_odometry_paper(msg, p, v, Q, omega) -> None:
    """nav_msgs/Odometry <- plant state (paper). Pose in the world frame; twist in the child
    (body FLU) frame, as nav_msgs/Odometry specifies: linear = body-frame velocity."""
    set_pose_paper(msg.pose.pose, p, Q)
    tw = msg.twist.twist
    tw.linear.x, tw.linear.y, tw.linear.z = _vec_p2r(*rotation.to_body_scalar(Q, v))
    tw.angular.x, tw.angular.y, tw.angular.z = _vec_p2r(*omega)


def odometry_world_velocity(msg) -> np.ndarray:
    """World-frame (REP-103) linear velocity of a nav_msgs/Odometry whose twist is in the child
    (body) frame: v_world = R_wb v_body, R_wb from the pose's quaternion."""
    q = msg.pose.pose.orientation
    vb = msg.twist.twist.linear
    return np.array(rotation.to_world_scalar((q.x, q.y, q.z, q.w), (vb.x, vb.y, vb.z)))


# --- reference outputs (trajectory generator; the trajectory is written in REP-103) --------------
def set_heading(q, yaw: float) -> None:
    """Quaternion of a pure rotation by yaw (rad) about world +z."""
    q.x = 0.0
    q.y = 0.0
    q.z = math.sin(0.5 * yaw)
    q.w = math.cos(0.5 * yaw)


def set_vector3_np(v, a) -> None:
    v.x, v.y, v.z = float(a[0]), float(a[1]), float(a[2])
