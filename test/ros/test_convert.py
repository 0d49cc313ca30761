"""Message <-> core conversions: paper frame <-> REP-103 messages.

Expectations are written out (docs/derivation.md §2): D = diag(1, -1, -1) on world and body
vectors, (q1, -q2, -q3, eta) for attitudes; rotations by scipy.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('geometry_msgs')
from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from vtol_tracking.core import rotation  # noqa: E402
from vtol_tracking.ros import convert  # noqa: E402


def _d(v):
    """D v, D = diag(1, -1, -1)."""
    x, y, z = v
    return (x, -y, -z)


def test_pose_roundtrip_through_paper_frame():
    rng = np.random.default_rng(1)
    for _ in range(20):
        p = rng.normal(size=3)
        Q = rotation.normalize(rng.normal(size=4))
        m = PoseStamped()
        convert.set_pose_paper(m.pose, tuple(p), tuple(Q))
        assert np.allclose([m.pose.position.x, m.pose.position.y, m.pose.position.z], _d(p))
        o = m.pose.orientation
        # body FLU -> world ENU is D R(Q)^T D; R(Q)^T is the paper's numbers read as Hamilton
        R_paper = Rotation.from_quat(Q).as_matrix()
        D = np.diag([1.0, -1.0, -1.0])
        R_ros = Rotation.from_quat([o.x, o.y, o.z, o.w]).as_matrix()
        np.testing.assert_allclose(R_ros, D @ R_paper @ D, atol=1e-12)
        p2, Q2 = convert.pose_to_paper(m.pose)
        assert np.allclose(p2, p) and np.allclose(Q2, Q)


def test_pose_message_on_literals():
    m = PoseStamped()
    convert.set_pose_paper(m.pose, (1.0, 2.0, 3.0), (0.5, 0.5, 0.5, 0.5))
    p, o = m.pose.position, m.pose.orientation
    assert (p.x, p.y, p.z) == (1.0, -2.0, -3.0)
    assert (o.x, o.y, o.z, o.w) == (0.5, -0.5, -0.5, 0.5)


def test_wrench_is_body_flu_thrust_along_z():
    m = WrenchStamped()
    convert.set_wrench(m, 29.4, (0.1, 0.2, 0.3))
    assert (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z) == (0.0, 0.0, 29.4)
    assert (m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z) == (0.1, -0.2, -0.3)
    T, tau = convert.wrench_to_paper(m)
    assert T == 29.4 and np.allclose(tau, (0.1, 0.2, 0.3))
    assert convert.wrench_values(29.4, (0.1, 0.2, 0.3)) == (0.0, 0.0, 29.4, 0.1, -0.2, -0.3)


def test_odometry_twist_is_in_the_child_frame():
    """nav_msgs/Odometry: twist in child_frame_id (body).

    Rotating it back gives the world velocity.
    """
    rng = np.random.default_rng(2)
    for _ in range(10):
        Q = tuple(rotation.normalize(rng.normal(size=4)))
        v = tuple(rng.normal(size=3))
        m = Odometry()
        convert.set_odometry_paper(m, (0.0, 0.0, 0.0), v, Q, (0.0, 0.0, 0.0))
        body = [m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z]
        v_body = Rotation.from_quat(Q).inv().apply(v)  # R(Q) v: world -> body, paper frames
        assert np.allclose(body, _d(v_body))
        assert np.allclose(convert.odometry_world_velocity(m), _d(v))


def test_grid_stamps_are_exact():
    assert [convert.grid_ns(k, 500.0) for k in (0, 1, 2500)] == [0, 2_000_000, 5_000_000_000]
    assert convert.grid_ns(3, 300.0) == 10_000_000
    assert convert.period_ns(1000.0) == 1_000_000


def test_grid_is_exact_for_wall_clock_stamps():
    k = 449_299_000_123
    assert convert.grid_ns(k, 250.0) == k * 4_000_000
    assert convert.grid_ns(k, 500.0) == k * 2_000_000
    ns = 1_797_196_703_188_926_233
    k = convert.grid_index_at_or_after(ns, 250.0)
    assert convert.grid_ns(k, 250.0) >= ns > convert.grid_ns(k - 1, 250.0)
    assert convert.grid_index_at_or_after(0, 500.0) == 0
    assert convert.grid_index_at_or_after(2_000_000, 500.0) == 1
    assert convert.grid_index_at_or_after(2_000_001, 500.0) == 2


def test_a_grid_is_due_once_per_point_at_the_first_stamp_at_or_after_it():
    g = convert.Grid(200.0)  # a point every 5 ms, polled by a 1 kHz loop
    due = [k for k in range(0, 21) if g.due(k * 1_000_000)]
    assert due == [0, 5, 10, 15, 20]
    g = convert.Grid(300.0)  # 3.333 ms: at 0, 4, 7, 10 ms of the 1 kHz loop
    assert [k for k in range(0, 11) if g.due(k * 1_000_000)] == [0, 4, 7, 10]
