"""The one conventions module: literal maps, quaternion maps against scipy, round trips, and
the paper <-> REP-103 map as a symmetry.

The expectations are written out here (docs/derivation.md §2): paper <-> REP-103 is
D = diag(1, -1, -1) on world and body; ENU -> NED swaps x, y and flips z; FLU -> FRD flips y, z.
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vtol_tracking.core import frames
from vtol_tracking.core import rotation as rot

D = np.diag([1.0, -1.0, -1.0])  # paper <-> REP-103 (pi about x)
M_ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
M_FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


@pytest.fixture
def rng():
    return np.random.default_rng(3)


def body_to_world(q_xyzw) -> np.ndarray:
    """Body-to-world matrix of a unit (x, y, z, w) quaternion, by scipy."""
    return Rotation.from_quat(np.asarray(q_xyzw, dtype=float)).as_matrix()


def test_vector_maps_on_literals():
    v = [1.0, 2.0, 3.0]
    assert frames.enu_to_ned(v).tolist() == [2.0, 1.0, -3.0]
    assert frames.ned_to_enu(v).tolist() == [2.0, 1.0, -3.0]
    assert frames.flu_to_frd(v).tolist() == [1.0, -2.0, -3.0]
    assert frames.frd_to_flu(v).tolist() == [1.0, -2.0, -3.0]
    assert frames.vec_paper_to_ros(v).tolist() == [1.0, -2.0, -3.0]
    assert frames.vec_ros_to_paper(v).tolist() == [1.0, -2.0, -3.0]
    assert frames.enu_to_ned_fast(*v) == (2.0, 1.0, -3.0)
    assert frames.flu_to_frd_fast(*v) == (1.0, -2.0, -3.0)
    assert frames.vec_paper_to_ros_fast(*v) == (1.0, -2.0, -3.0)
    # (N, 3) arrays map row by row
    rows = frames.enu_to_ned([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]).tolist()
    assert rows == [[2.0, 1.0, -3.0], [5.0, 4.0, -6.0]]


def test_the_published_matrices_are_the_literal_maps():
    np.testing.assert_array_equal(frames.D, D)
    np.testing.assert_array_equal(frames.ENU_TO_NED, M_ENU_TO_NED)
    np.testing.assert_array_equal(frames.FLU_TO_FRD, M_FLU_TO_FRD)


def test_paper_to_ros_quaternion_on_literals():
    Q = [0.1, 0.2, 0.3, 0.4]  # (q1, q2, q3, eta)
    assert frames.quat_paper_to_ros(Q).tolist() == pytest.approx([0.1, -0.2, -0.3, 0.4])
    assert frames.quat_paper_to_ros_fast(*Q) == (0.1, -0.2, -0.3, 0.4)
    # 90 deg about paper z (down) is 90 deg about REP-103 z (up) the other way: -90 deg
    c = math.sqrt(0.5)
    q_ros = frames.quat_paper_to_ros([0.0, 0.0, c, c])
    np.testing.assert_allclose(Rotation.from_quat(q_ros).as_rotvec(), [0.0, 0.0, -math.pi / 2])


def test_vector_and_quaternion_maps_round_trip(rng):
    v = rng.normal(size=(10, 3))
    np.testing.assert_array_equal(frames.vec_ros_to_paper(frames.vec_paper_to_ros(v)), v)
    Q = rng.normal(size=4)
    np.testing.assert_array_equal(frames.quat_ros_to_paper(frames.quat_paper_to_ros(Q)), Q)
    np.testing.assert_array_equal(frames.enu_to_ned(frames.ned_to_enu(v)), v)
    np.testing.assert_array_equal(frames.flu_to_frd(frames.frd_to_flu(v)), v)
    q = rot.normalize(rng.normal(size=4))
    np.testing.assert_allclose(
        frames.quat_ned_frd_to_enu_flu(frames.quat_enu_flu_to_ned_frd(q)), q, atol=1e-12
    )
    np.testing.assert_array_equal(frames.wxyz_to_xyzw(frames.xyzw_to_wxyz(q)), q)
    assert frames.xyzw_to_wxyz([1, 2, 3, 4]).tolist() == [4, 1, 2, 3]


def test_paper_quaternion_read_as_hamilton_is_body_to_world(rng):
    for _ in range(10):
        Q = rot.normalize(rng.normal(size=4))
        np.testing.assert_allclose(body_to_world(Q), rot.rotation(Q).T, atol=1e-12)


def test_ros_quaternion_is_D_conjugated_paper_attitude(rng):
    for _ in range(10):
        Q = rot.normalize(rng.normal(size=4))
        R_paper = body_to_world(Q)  # the paper's numbers read as Hamilton: body -> world
        R_ros = body_to_world(frames.quat_paper_to_ros(Q))  # body FLU -> world ENU
        np.testing.assert_allclose(R_ros, D @ R_paper @ D, atol=1e-12)


def test_ned_frd_quaternion_matches_matrix_composition(rng):
    for _ in range(10):
        q = rot.normalize(rng.normal(size=4))
        R = M_ENU_TO_NED @ body_to_world(q) @ M_FLU_TO_FRD.T
        np.testing.assert_allclose(body_to_world(frames.quat_enu_flu_to_ned_frd(q)), R, atol=1e-12)
        back = frames.quat_ned_frd_to_enu_flu(Rotation.from_matrix(R).as_quat())
        np.testing.assert_allclose(body_to_world(back), body_to_world(q), atol=1e-12)
        # the scalar form (PX4's w, x, y, z) is the same attitude
        w, x, y, z = frames.quat_enu_flu_to_ned_frd_wxyz_fast(*q)
        np.testing.assert_allclose(body_to_world((x, y, z, w)), R, atol=1e-12)
        q_back = frames.quat_ned_frd_wxyz_to_enu_flu_fast(w, x, y, z)
        np.testing.assert_allclose(body_to_world(q_back), body_to_world(q), atol=1e-12)


def test_ned_is_not_the_paper_frame():
    v = np.array([1.0, 2.0, 3.0])
    assert frames.enu_to_ned(v).tolist() != frames.vec_ros_to_paper(v).tolist()


def test_gravity_points_down_in_both_world_frames():
    # paper: +g e3 (z down); REP-103: -g z
    np.testing.assert_array_equal(frames.vec_paper_to_ros([0.0, 0.0, 9.8]), [0.0, 0.0, -9.8])


def test_fast_scalar_forms_equal_array_forms(rng):
    v, Q = rng.normal(size=3), rng.normal(size=4)
    assert frames.vec_paper_to_ros_fast(*v) == tuple(frames.vec_paper_to_ros(v))
    assert frames.quat_paper_to_ros_fast(*Q) == tuple(frames.quat_paper_to_ros(Q))


# --- the scalar REP-103 <-> PX4 forms (the bridges' hot path) ------------------------------------
def test_ned_scalar_forms_equal_the_array_forms(rng):
    for _ in range(10):
        v = rng.normal(size=3)
        assert frames.enu_to_ned_fast(*v) == tuple(frames.enu_to_ned(v))
        assert frames.flu_to_frd_fast(*v) == tuple(frames.flu_to_frd(v))
        assert frames.ned_to_enu_fast(*frames.enu_to_ned_fast(*v)) == tuple(v)
        q = rot.normalize(rng.normal(size=4))
        fast = np.array(frames.quat_enu_flu_to_ned_frd_wxyz_fast(*q))
        ref = frames.xyzw_to_wxyz(frames.quat_enu_flu_to_ned_frd(q))
        assert np.allclose(fast, ref, atol=1e-12) or np.allclose(fast, -ref, atol=1e-12)
        back = frames.quat_ned_frd_wxyz_to_enu_flu_fast(*fast)
        np.testing.assert_allclose(back, q, atol=1e-12)


def test_ned_frd_quaternion_literals():
    c = math.sqrt(0.5)
    # level, facing east (ENU/FLU identity) is a 90 deg yaw in NED (east is +90 from north)
    assert frames.quat_enu_flu_to_ned_frd_wxyz_fast(0.0, 0.0, 0.0, 1.0) == pytest.approx(
        (c, 0.0, 0.0, c)
    )
    # level, facing north (90 deg yaw in ENU) is the NED identity
    q_north = (0.0, 0.0, c, c)
    np.testing.assert_allclose(
        frames.quat_enu_flu_to_ned_frd_wxyz_fast(*q_north), (1.0, 0.0, 0.0, 0.0), atol=1e-15
    )
    # and PX4's identity read back is ENU facing north
    np.testing.assert_allclose(
        frames.quat_ned_frd_wxyz_to_enu_flu_fast(1.0, 0.0, 0.0, 0.0), q_north, atol=1e-15
    )
    # the body's +x (forward) is the same line in FLU and FRD: a vehicle facing north in ENU
    # has its nose along NED +x
    R = body_to_world(frames.wxyz_to_xyzw((1.0, 0.0, 0.0, 0.0)))
    np.testing.assert_allclose(R @ frames.flu_to_frd([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0])
