"""The one conventions module: round trips, and the paper <-> REP-103 map as a symmetry."""

import math

import numpy as np
import pytest

from vtol_tracking.core import frames
from vtol_tracking.core import rotation as rot


@pytest.fixture
def rng():
    return np.random.default_rng(3)


def hamilton_matrix(q_xyzw):
    """Body-to-world matrix of a Hamilton (x, y, z, w) quaternion (independent formula)."""
    x, y, z, w = q_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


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
        np.testing.assert_allclose(hamilton_matrix(Q), rot.rotation(Q).T, atol=1e-12)


def test_ros_quaternion_is_D_conjugated_paper_attitude(rng):
    D = frames.D
    for _ in range(10):
        Q = rot.normalize(rng.normal(size=4))
        R_ros = hamilton_matrix(frames.quat_paper_to_ros(Q))  # body FLU -> world ENU
        np.testing.assert_allclose(R_ros, D @ rot.rotation(Q).T @ D, atol=1e-12)


def test_ned_frd_quaternion_matches_matrix_composition(rng):
    for _ in range(10):
        q = rot.normalize(rng.normal(size=4))
        R = frames.ENU_TO_NED @ hamilton_matrix(q) @ frames.FLU_TO_FRD.T
        np.testing.assert_allclose(
            hamilton_matrix(frames.quat_enu_flu_to_ned_frd(q)), R, atol=1e-12
        )


def test_ned_is_not_the_paper_frame():
    v = np.array([1.0, 2.0, 3.0])
    assert not np.allclose(frames.enu_to_ned(v), frames.vec_ros_to_paper(v))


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
    R = hamilton_matrix(frames.wxyz_to_xyzw((1.0, 0.0, 0.0, 0.0)))
    np.testing.assert_allclose(R @ frames.flu_to_frd([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0])
