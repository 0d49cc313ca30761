"""The numpy helpers that put a bag's signals on one grid (vtol_tracking.bag.series), against
hand-computed values; tracking_series on whole bags is checked in test_report.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vtol_tracking.bag import series

NAN = float('nan')


def test_interp_is_linear_inside_and_nan_outside_even_for_unsorted_input():
    t_src = np.array([2.0, 0.0, 1.0])  # arrival order, not time order
    x = np.array([[20.0, -2.0], [0.0, 0.0], [10.0, -1.0]])
    got = series.interp(t_src, x, [-0.5, 0.0, 0.25, 1.5, 2.0, 2.5])
    want = [[NAN, NAN], [0, 0], [2.5, -0.25], [15, -1.5], [20, -2], [NAN, NAN]]
    np.testing.assert_array_equal(got, np.array(want))
    np.testing.assert_array_equal(series.interp([3.0], [7.0], [3.0, 3.1]), [7.0, NAN])


def test_hold_keeps_the_last_sample_at_or_before_each_time():
    got = series.hold([0.0, 1.0, 2.0], np.array([0.0, 10.0, 20.0]), [-1, 0, 0.5, 1.0, 1.9, 5])
    np.testing.assert_array_equal(got, [NAN, 0, 0, 10, 10, 20])


def test_interp_quat_treats_q_and_minus_q_as_one_attitude():
    """Identity to 90 deg about z, the second sample given as -q: half way is 45 deg about z."""
    s45 = math.sin(math.pi / 4)
    q = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, -s45, -s45]])
    got = series.interp_quat([0.0, 1.0], q, [0.5])
    np.testing.assert_allclose(
        got, [[0.0, 0.0, math.sin(math.pi / 8), math.cos(math.pi / 8)]], atol=1e-15
    )


def test_attitude_error_is_the_rotation_from_the_set_point_to_the_attitude():
    """Q~ = Q_d^-1 Q: with Q_d = 90 deg about z and Q = Q_d then 30 deg about x (body), 30 deg
    about x."""
    s45 = math.sin(math.pi / 4)
    q_d = np.array([[0.0, 0.0, s45, s45]])
    half = math.pi / 12
    # Q_d (x) (sin 15 deg, 0, 0, cos 15 deg), multiplied out by hand (x y z w)
    q = np.array(
        [[s45 * math.sin(half), s45 * math.sin(half), s45 * math.cos(half), s45 * math.cos(half)]]
    )
    np.testing.assert_allclose(
        series.attitude_error(q, q_d), [[math.sin(half), 0.0, 0.0, math.cos(half)]], atol=1e-15
    )


def test_gaps_give_rate_median_period_and_the_largest_gap():
    g = series.gaps([0.0, 0.01, 0.02, 0.03, 0.09, 0.10])
    assert g.count == 6 and g.rate_hz == pytest.approx(50.0)
    assert g.median_period_s == pytest.approx(0.01) and g.largest_gap_s == pytest.approx(0.06)
    assert g.largest_gap_at_s == pytest.approx(0.03) and g.gaps_over_2x_median == 1
    assert series.gaps([1.0]) == series.Gaps(1, None, None, None, None, 0)


def test_commands_are_matched_to_the_pose_they_carry_the_stamp_of():
    """Poses 0..4 s; commands answer 0, 1 and 3 (2 is missing; the last pose's answer may come
    after the recording stopped, so 4 does not count)."""
    ps = np.arange(5.0)
    pr = ps + 0.001
    cs = np.array([3.0, 0.0, 1.0])  # arrival order
    cr = np.array([3.010, 0.003, 1.004])
    m = series.match_commands(ps, pr, cs, cr)
    assert (m.poses, m.matched, m.missing) == (5, 3, 1)
    np.testing.assert_allclose(np.sort(m.latencies_s), [0.002, 0.003, 0.009], atol=1e-12)


def test_finite_rows_masks_rows_with_a_nan():
    x = np.array([[1.0, 2.0], [NAN, 0.0], [3.0, 4.0]])
    assert list(series.finite_rows(x)) == [True, False, True]
    assert list(series.finite_rows([1.0, NAN])) == [True, False]


def test_a_bag_loaded_again_unchanged_is_read_once_and_a_rewritten_one_again(tmp_path):
    """inspect then plot of one bag read it once; a bag written again is read again."""
    import os

    pytest.importorskip('rosbags')
    from vtol_tracking.bag.read import TopicNames

    from . import synth

    bag = tmp_path / 'run'
    synth.write_synthetic(bag)
    data, roles = series.load(bag)
    again, roles_again = series.load(bag)
    assert again is data and roles_again == roles and roles_again is not roles
    assert series.load(bag, TopicNames(pose='/reference/pose'))[0] is not data  # other names
    mcap = next(bag.glob('*.mcap'))
    st = mcap.stat()
    os.utime(mcap, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    fresh, _ = series.load(bag)
    assert fresh is not data and len(fresh.series['/pose']) == len(data.series['/pose'])
