"""Reference trajectories: closed-form derivatives, waypoint splines, spec validation."""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.core.trajectory import (
    TRAJECTORY_TYPES,
    Reference,
    ReferenceClock,
    TrajectorySpecError,
    _snap_system,
    extrapolate,
    extrapolate_fast,
    from_spec,
    parameter_specs,
    velocity_from_samples,
    velocity_from_samples_fast,
)

REPO = Path(__file__).resolve().parents[2]
PAPER_HELIX = {
    'type': 'helix',
    'center': [0, 0, 0],
    'radius': [10, -10],
    'omega': [0.1, 0.1],
    'phase': [2.0, 2.4],
    'climb_rate': -1,
}
WP_POINTS = [0, 0, 1, 2, 0, 1.5, 2, 2, 1, -1, 1, 2, 0, 0, 1]
WP_TIMES = [1.0, 4.0, 6.5, 10.0, 13.0]
SPECS = {
    'helix_paper': PAPER_HELIX,
    'helix_general': {
        'type': 'helix',
        'center': [1, -2, 3],
        'radius': [1.5, 0.7],
        'omega': [0.8, -1.3],
        'phase': [0.3, -1.0],
        'climb_rate': 0.4,
        'start_time': 2.5,
    },
    'circle': {
        'type': 'circle',
        'center': [1, 2, 3],
        'radius': 2.0,
        'omega': 0.9,
        'phase': 0.4,
        'start_time': -1.0,
    },
    'figure_eight': {
        'type': 'figure_eight',
        'center': [0, 1, 2],
        'amplitude': [3, 2],
        'omega': 0.7,
    },
    'hover': {'type': 'hover', 'position': [1, 2, 3]},
    'waypoints_snap': {
        'type': 'waypoints',
        'points': WP_POINTS,
        'times': WP_TIMES,
        'start_time': 0.5,
    },
    'waypoints_stop': {
        'type': 'waypoints',
        'points': WP_POINTS,
        'times': WP_TIMES,
        'continuity': 'stop',
    },
}
FIELDS = ('p', 'v', 'a', 'j', 's')


def _waypoints(spec):
    P = np.array(spec['points'], float).reshape(-1, 3)
    return P, np.array(spec['times'], float) + spec.get('start_time', 0.0)


def _test_times(name):
    """Times away from waypoint knots (derivatives above snap jump there)."""
    spec = SPECS[name]
    if spec['type'] != 'waypoints':
        return np.linspace(-3.0, 40.0, 37)
    _, kt = _waypoints(spec)
    inner = [a + f * (b - a) for a, b in zip(kt[:-1], kt[1:]) for f in (0.13, 0.5, 0.81)]
    return np.array([kt[0] - 2.0, *inner, kt[-1] + 2.0])


# --- derivatives -----------------------------------------------------------------------------
@pytest.mark.parametrize('name', SPECS)
def test_each_derivative_matches_finite_difference_of_the_previous(name):
    tr = from_spec(SPECS[name])
    h = 1e-3
    for t in _test_times(name):
        refs = [tr.sample(t + k * h) for k in (-2, -1, 1, 2)]
        mid = tr.sample(t)
        for lo, hi in zip(FIELDS[:-1], FIELDS[1:]):
            f = [getattr(r, lo) for r in refs]
            fd = (f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * h)  # 4th-order central
            scale = 1.0 + np.abs(getattr(mid, lo)).max() + np.abs(getattr(mid, hi)).max()
            np.testing.assert_allclose(
                getattr(mid, hi),
                fd,
                rtol=0,
                atol=1e-7 * scale,
                err_msg=f'{name}: d{lo}/dt vs {hi} at t={t}',
            )


def test_helix_reproduces_the_paper_reference_in_ros_frame():
    """Paper p_d = (10cos(.1t+2), 10sin(.1t+2.4), t), z down -> (.., -10sin(..), -t) REP-103."""
    tr = from_spec(PAPER_HELIX)
    t = np.linspace(0.0, 100.0, 41)
    x, y = 0.1 * t + 2.0, 0.1 * t + 2.4
    z0 = np.zeros_like(t)
    expect = {
        'p': (10 * np.cos(x), -10 * np.sin(y), -t),
        'v': (-np.sin(x), -np.cos(y), -1.0 + z0),
        'a': (-0.1 * np.cos(x), 0.1 * np.sin(y), z0),
        'j': (0.01 * np.sin(x), 0.01 * np.cos(y), z0),
        's': (0.001 * np.cos(x), -0.001 * np.sin(y), z0),
    }
    for k, tk in enumerate(t):
        ref = tr.sample(tk)
        assert ref.t == tk and ref.yaw == 0.0
        for f, cols in expect.items():
            np.testing.assert_allclose(getattr(ref, f), [c[k] for c in cols], rtol=0, atol=1e-12)
    # the paper's p(0) = (-2, 5, -1) in ROS is (-2, -5, 1): e(0) = D (2.161, -1.755, -1)
    e0 = np.array([-2.0, -5.0, 1.0]) - tr.sample(0.0).p
    np.testing.assert_allclose(e0, [2.161, 1.755, 1.0], atol=1e-3)


def test_helix_defaults_are_the_paper_reference():
    a, b = from_spec({'type': 'helix'}), from_spec(PAPER_HELIX)
    for t in (0.0, 7.3, 55.0):
        np.testing.assert_array_equal(a.sample(t).p, b.sample(t).p)


def test_paper_config_trajectory_block_is_a_valid_spec():
    yaml = pytest.importorskip('yaml')
    path = REPO / 'config' / 'paper.yaml'
    if not path.exists():
        pytest.skip('config/paper.yaml not present')
    doc = yaml.safe_load(path.read_text())
    try:
        spec = doc['/**']['ros__parameters']['trajectory']
    except (KeyError, TypeError):
        pytest.skip('config/paper.yaml has no /**.ros__parameters.trajectory block')
    tr, paper = from_spec(spec), from_spec(PAPER_HELIX)
    for t in (0.0, 12.0, 60.0):
        np.testing.assert_allclose(tr.sample(t).p, paper.sample(t).p, atol=1e-12)


def test_circle_and_figure_eight_follow_their_closed_forms():
    c = from_spec(SPECS['circle'])
    f = from_spec(SPECS['figure_eight'])
    for t in np.linspace(0.0, 20.0, 9):
        th = 0.9 * (t + 1.0) + 0.4
        np.testing.assert_allclose(
            c.sample(t).p, [1 + 2 * math.cos(th), 2 + 2 * math.sin(th), 3], atol=1e-12
        )
        s, co = math.sin(0.7 * t), math.cos(0.7 * t)
        np.testing.assert_allclose(f.sample(t).p, [3 * s, 1 + 2 * s * co, 2], atol=1e-12)


def test_hover_is_at_rest():
    ref = from_spec(SPECS['hover']).sample(12.0)
    np.testing.assert_array_equal(ref.p, [1, 2, 3])
    for f in FIELDS[1:]:
        np.testing.assert_array_equal(getattr(ref, f), 0.0)


# --- waypoints -------------------------------------------------------------------------------
@pytest.mark.parametrize('name', ['waypoints_snap', 'waypoints_stop'])
def test_waypoints_pass_through_every_point_at_its_time(name):
    tr = from_spec(SPECS[name])
    P, kt = _waypoints(SPECS[name])
    for p, t in zip(P, kt):
        np.testing.assert_allclose(tr.sample(t).p, p, rtol=0, atol=1e-12)


@pytest.mark.parametrize('name', ['waypoints_snap', 'waypoints_stop'])
def test_waypoints_are_c4_at_interior_knots(name):
    tr = from_spec(SPECS[name])
    _, kt = _waypoints(SPECS[name])
    d = 1e-9
    dense = tr.sample_many(np.linspace(kt[0], kt[-1], 4001))
    for t in kt[1:-1]:
        left, right = tr.sample(t - d), tr.sample(t + d)
        for f in FIELDS:
            scale = 1.0 + np.abs(dense[f]).max()
            np.testing.assert_allclose(
                getattr(left, f),
                getattr(right, f),
                rtol=0,
                atol=1e-6 * scale,
                err_msg=f'{f} jumps at t={t}',
            )


def test_snap_waypoints_are_in_fact_c8_at_interior_knots():
    """The closure of the 'snap' system: derivatives 5..8 continuous too (minimum crackle)."""
    tr = from_spec(SPECS['waypoints_snap'])
    coef, h = tr._coef, tr._h  # coefficients of s^k, s in [-1, 1] per segment; durations

    def deriv(i, r, x):
        return (
            sum(math.perm(k, r) * coef[i, k] * x ** (k - r) for k in range(r, 10))
            * (2.0 / h[i]) ** r
        )

    for i in range(1, h.size):
        for r in range(9):
            left, right = deriv(i - 1, r, 1.0), deriv(i, r, -1.0)
            np.testing.assert_allclose(left, right, rtol=0, atol=1e-9 * (1 + abs(left).max()))


def _exact_snap_spline(points, times):
    """Independent reference: the same conditions in exact rational arithmetic, basis u in [0, 1].

    Returns a function (t, r) -> r-th derivative (float, all axes) at a Fraction t.
    """
    P = [[Fraction(x) for x in points[3 * i : 3 * i + 3]] for i in range(len(times))]
    T = [Fraction(t) for t in times]
    h = [b - a for a, b in zip(T[:-1], T[1:])]
    m = len(h)
    n = 10 * m
    rows = []  # (dict col -> coeff, rhs per axis)

    def d_at(i, r, u):  # r-th tau-derivative of segment i at u: coefficients on its unknowns
        return {
            10 * i + k: Fraction(math.perm(k, r)) * u ** (k - r) / h[i] ** r for k in range(r, 10)
        }

    zero = [Fraction(0)] * 3
    for r in range(5):
        rows.append((d_at(0, r, Fraction(0)), P[0] if r == 0 else zero))
        rows.append((d_at(m - 1, r, Fraction(1)), P[-1] if r == 0 else zero))
    for i in range(1, m):
        rows.append((d_at(i - 1, 0, Fraction(1)), P[i]))
        rows.append((d_at(i, 0, Fraction(0)), P[i]))
        for r in range(1, 9):
            row = d_at(i - 1, r, Fraction(1))
            for c, v in d_at(i, r, Fraction(0)).items():
                row[c] = row.get(c, 0) - v
            rows.append((row, zero))
    assert len(rows) == n
    M = [[row.get(c, Fraction(0)) for c in range(n)] + list(rhs) for row, rhs in rows]
    for c in range(n):  # Gauss-Jordan, exact
        piv = next(r for r in range(c, n) if M[r][c] != 0)
        M[c], M[piv] = M[piv], M[c]
        pv = M[c][c]
        M[c] = [v / pv for v in M[c]]
        for r in range(n):
            if r != c and M[r][c] != 0:
                f = M[r][c]
                M[r] = [a - f * b for a, b in zip(M[r], M[c])]
    X = [M[r][n:] for r in range(n)]

    def ev(t, r):
        i = max(k for k in range(m) if T[k] <= t) if t < T[-1] else m - 1
        u = (t - T[i]) / h[i]
        return [
            float(
                sum(math.perm(k, r) * X[10 * i + k][a] * u ** (k - r) for k in range(r, 10))
                / h[i] ** r
            )
            for a in range(3)
        ]

    return ev


def test_snap_spline_matches_exact_rational_solution():
    points = [0, 0, 1, 2, 0, 1.5, 2, 2, 1, -1, 1, 2]
    times = [0, 1.5, 4, Fraction(11, 2)]  # uneven durations 1.5, 2.5, 1.5
    ev = _exact_snap_spline(points, times)
    tr = from_spec({'type': 'waypoints', 'points': points, 'times': [float(t) for t in times]})
    grid = [Fraction(k, 8) for k in range(0, 45)]  # 0 .. 5.5 s
    got = tr.sample_many([float(g) for g in grid])
    for r, f in enumerate(FIELDS):
        exact = np.array([ev(g, r) for g in grid])
        np.testing.assert_allclose(
            got[f], exact, rtol=0, atol=1e-12 * (1 + np.abs(exact).max()), err_msg=f
        )


def test_snap_waypoints_rest_only_at_the_first_and_last_point():
    tr = from_spec(SPECS['waypoints_snap'])
    _, kt = _waypoints(SPECS['waypoints_snap'])
    for t in (kt[0], kt[-1]):
        ref = tr.sample(t)
        for f in FIELDS[1:]:
            np.testing.assert_allclose(getattr(ref, f), 0.0, atol=1e-9)
    assert np.linalg.norm(tr.sample(kt[1]).v) > 0.1  # it flies through interior points


def test_stop_waypoints_rest_at_every_point():
    tr = from_spec(SPECS['waypoints_stop'])
    _, kt = _waypoints(SPECS['waypoints_stop'])
    for t in kt:
        for ref in (tr.sample(t), tr.sample(t - 1e-9)):
            for f in FIELDS[1:]:
                np.testing.assert_allclose(getattr(ref, f), 0.0, atol=1e-6, err_msg=f'{f} at {t}')


@pytest.mark.parametrize('name', ['waypoints_snap', 'waypoints_stop'])
def test_waypoints_hold_first_point_before_and_last_point_after(name):
    tr = from_spec(SPECS[name])
    P, kt = _waypoints(SPECS[name])
    cases = ((kt[0] - 5.0, P[0]), (kt[0] - 1e-9, P[0]), (kt[-1], P[-1]), (kt[-1] + 100, P[-1]))
    for t, p in cases:
        ref = tr.sample(t)
        np.testing.assert_allclose(ref.p, p, rtol=0, atol=1e-12)
        for f in FIELDS[1:]:
            np.testing.assert_allclose(getattr(ref, f), 0.0, atol=1e-7)
    assert tr.duration() == kt[-1]


def test_snap_spline_reproduces_a_degree9_polynomial_sampled_at_the_knots():
    """Points on one rest-to-rest degree-9 polynomial: that polynomial is the unique solution."""
    T, p0, dp = 8.0, np.array([1.0, -2.0, 0.5]), np.array([3.0, 1.0, -2.0])
    sig = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
    times = np.array([0.0, 1.0, 2.5, 3.0, 5.5, 8.0])
    pts = p0 + sig(times / T)[:, None] * dp
    tr = from_spec({'type': 'waypoints', 'points': pts.ravel().tolist(), 'times': times.tolist()})
    ts = np.linspace(0.0, T, 97)
    got = tr.sample_many(ts)
    for r, f in enumerate(FIELDS):
        exact = sig.deriv(r)(ts / T)[:, None] * dp / T**r if r else p0 + sig(ts / T)[:, None] * dp
        np.testing.assert_allclose(got[f], exact, rtol=0, atol=1e-9)


def test_two_point_snap_equals_stop():
    spec = {'type': 'waypoints', 'points': [0, 0, 0, 1, 2, 3], 'times': [0, 2]}
    a, b = from_spec(spec), from_spec({**spec, 'continuity': 'stop'})
    ts = np.linspace(-1, 3, 41)
    da, db = a.sample_many(ts), b.sample_many(ts)
    for f in FIELDS:
        np.testing.assert_allclose(da[f], db[f], atol=1e-12 * (1 + np.abs(db[f]).max()))


def test_snap_system_is_well_conditioned_with_time_normalized_per_segment():
    def cond(h):
        return np.linalg.cond(_snap_system(np.asarray(h, float), np.zeros((len(h) + 1, 3)))[0])

    for m in (1, 4, 8):
        conds = [cond(np.full(m, scale)) for scale in (0.01, 1.0, 100.0)]
        assert max(conds) < 1e5
        np.testing.assert_allclose(conds, conds[0], rtol=1e-6)  # independent of the time unit
    assert cond([1.0, 2.0, 1.0, 2.0, 1.5]) < 1e6


def test_waypoint_times_are_relative_to_start_time():
    spec = {'type': 'waypoints', 'points': WP_POINTS, 'times': WP_TIMES}
    a, b = from_spec(spec), from_spec({**spec, 'start_time': 3.0})
    for t in (0.0, 2.0, 5.0, 9.9, 20.0):
        np.testing.assert_array_equal(a.sample(t).p, b.sample(t + 3.0).p)
    assert b.duration() == 3.0 + WP_TIMES[-1]


def test_unbounded_families_have_no_duration():
    for name in ('helix_paper', 'circle', 'figure_eight', 'hover'):
        assert from_spec(SPECS[name]).duration() is None


# --- sample_many -----------------------------------------------------------------------------
@pytest.mark.parametrize('name', SPECS)
def test_sample_many_equals_sample_elementwise(name):
    tr = from_spec(SPECS[name])
    ts = np.concatenate([_test_times(name), np.linspace(-5.0, 30.0, 71)])
    if SPECS[name]['type'] == 'waypoints':
        ts = np.concatenate([ts, _waypoints(SPECS[name])[1]])
    many = tr.sample_many(ts)
    assert set(many) == {'t', *FIELDS}
    assert many['t'].shape == ts.shape
    np.testing.assert_array_equal(many['t'], ts)
    for f in FIELDS:
        assert many[f].shape == (ts.size, 3)
        one = np.array([getattr(tr.sample(t), f) for t in ts])
        np.testing.assert_allclose(many[f], one, rtol=1e-12, atol=1e-12 * (1 + np.abs(one).max()))


def test_sample_many_accepts_lists_and_scalars():
    tr = from_spec(SPECS['circle'])
    assert tr.sample_many(1.5)['p'].shape == (1, 3)
    np.testing.assert_allclose(tr.sample_many([1.5, 2.0])['p'][1], tr.sample(2.0).p, atol=1e-14)


# --- extrapolation and velocity-free estimate -----------------------------------------------
def _quartic(c, t):
    """p = sum c_k t^k (k = 0..4), derivatives 0..4 at t."""
    out = []
    for r in range(5):
        out.append(sum(math.perm(k, r) * c[k] * t ** (k - r) for k in range(r, 5)))
    return out


QUARTIC = np.array(
    [[1.0, -2.0, 0.5], [0.3, 0.1, -1.0], [-0.7, 0.4, 0.2], [0.05, -0.3, 0.1], [0.02, 0.01, -0.04]]
)


def test_extrapolate_is_exact_for_a_quartic():
    ref = Reference(0.7, *_quartic(QUARTIC, 0.7), yaw=0.25)
    for t in (0.7, 0.701, 1.9, -3.0):
        got = extrapolate(ref, t)
        assert got.t == t and got.yaw == 0.25
        for f, e in zip(FIELDS, _quartic(QUARTIC, t)):
            np.testing.assert_allclose(getattr(got, f), e, rtol=1e-12, atol=1e-12)


def test_velocity_from_samples_is_exact_for_a_quartic_and_ignores_v():
    prev = Reference(1.0, *_quartic(QUARTIC, 1.0))
    cur = Reference(1.3, *_quartic(QUARTIC, 1.3))
    nan = np.full(3, np.nan)
    prev, cur = dataclasses.replace(prev, v=nan), dataclasses.replace(cur, v=nan)
    np.testing.assert_allclose(
        velocity_from_samples(prev, cur), _quartic(QUARTIC, 1.3)[1], rtol=1e-12, atol=1e-12
    )


def test_velocity_from_samples_on_the_paper_helix_at_500hz():
    tr = from_spec(PAPER_HELIX)
    D = 1.0 / 500.0
    for t in np.linspace(D, 100.0, 57):
        est = velocity_from_samples(tr.sample(t - D), tr.sample(t))
        assert np.abs(est - tr.sample(t).v).max() < 1e-9


def test_velocity_from_samples_needs_increasing_time():
    r = from_spec(SPECS['circle']).sample(1.0)
    with pytest.raises(ValueError):
        velocity_from_samples(r, r)


# --- float forms (the control hot path) ----------------------------------------------------------
def _assert_same_reference(got, want, tol=1e-12):
    assert got.t == want.t and got.yaw == want.yaw
    for f in FIELDS:
        g = getattr(got, f)
        assert isinstance(g, tuple) and all(type(x) is float for x in g), f
        np.testing.assert_allclose(g, getattr(want, f), rtol=tol, atol=tol)


def test_extrapolate_fast_equals_extrapolate():
    rng = np.random.default_rng(12)
    for _ in range(200):
        t0 = float(rng.uniform(-100.0, 1e4))
        vecs = rng.normal(scale=10.0, size=(5, 3))
        ref = Reference(t0, *vecs, yaw=float(rng.uniform(-3, 3)))
        for d in (0.0, 0.002, 0.0199, -0.01, float(rng.uniform(-1, 1))):
            _assert_same_reference(extrapolate_fast(ref, t0 + d), extrapolate(ref, t0 + d))
    # tuple inputs (what the fast forms themselves return) give the same
    ref = Reference(3.0, *(tuple(v) for v in QUARTIC.tolist()), yaw=0.5)
    _assert_same_reference(extrapolate_fast(ref, 3.013), extrapolate(ref, 3.013))


def test_extrapolate_fast_is_exact_for_a_quartic():
    ref = Reference(0.7, *_quartic(QUARTIC, 0.7), yaw=0.25)
    for t in (0.7, 0.701, 1.9, -3.0):
        got = extrapolate_fast(ref, t)
        for f, e in zip(FIELDS, _quartic(QUARTIC, t)):
            np.testing.assert_allclose(getattr(got, f), e, rtol=1e-12, atol=1e-12)


def test_velocity_from_samples_fast_equals_velocity_from_samples():
    rng = np.random.default_rng(5)
    for _ in range(200):
        t0, D = float(rng.uniform(-10.0, 1e4)), float(rng.uniform(1e-4, 0.1))
        prev = Reference(t0, *rng.normal(size=(5, 3)))
        cur = Reference(t0 + D, *rng.normal(scale=3.0, size=(5, 3)))
        got = velocity_from_samples_fast(
            prev.t, tuple(prev.p), cur.t, tuple(cur.p), tuple(cur.a), tuple(cur.j), tuple(cur.s)
        )
        np.testing.assert_allclose(got, velocity_from_samples(prev, cur), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match='need cur.t > prev.t'):
        velocity_from_samples_fast(1.0, (0, 0, 0), 1.0, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))


@pytest.mark.parametrize('name', SPECS)
def test_sample_fast_equals_sample(name):
    tr = from_spec(SPECS[name])
    for t in _test_times(name):
        got, want = tr.sample_fast(float(t)), tr.sample(float(t))
        assert got.t == want.t and got.yaw == want.yaw
        for f in FIELDS:
            np.testing.assert_allclose(getattr(got, f), getattr(want, f), rtol=1e-12, atol=1e-12)


def test_reference_clock_sample_fast_equals_sample_running_and_held():
    clock = ReferenceClock(from_spec(PAPER_HELIX), start_s=100.0)
    for stamp in (100.0, 100.002, 137.5):
        got, want = clock.sample_fast(stamp), clock.sample(stamp)
        assert got.t == want.t == stamp
        for f in FIELDS:
            np.testing.assert_allclose(getattr(got, f), getattr(want, f), rtol=1e-12, atol=1e-12)
    clock.hold(140.0)
    got, want = clock.sample_fast(150.0), clock.sample(150.0)
    np.testing.assert_array_equal(got.p, want.p)
    np.testing.assert_array_equal(got.v, np.zeros(3))


# --- specs -----------------------------------------------------------------------------------
BAD_SPECS = [
    ({'type': 'spiral'}, 'trajectory.type'),
    ({}, 'trajectory.type'),
    ({'type': 3}, 'trajectory.type'),
    ({'type': 'circle', 'radiuz': 1.0}, 'trajectory.radiuz'),
    ({'type': 'circle', 'climb_rate': 1.0}, 'trajectory.climb_rate'),  # a helix key
    ({'type': 'helix', 'radius': [1, 2, 3]}, 'trajectory.radius: expected 2 numbers, got 3'),
    ({'type': 'helix', 'center': [0, 0]}, 'trajectory.center: expected 3 numbers, got 2'),
    ({'type': 'helix', 'center': 1.0}, 'trajectory.center'),
    ({'type': 'circle', 'radius': [1.0]}, 'trajectory.radius'),
    ({'type': 'circle', 'radius': 'one'}, 'trajectory.radius'),
    ({'type': 'circle', 'radius': True}, 'trajectory.radius'),
    ({'type': 'circle', 'center': [0, float('nan'), 1]}, 'trajectory.center'),
    ({'type': 'circle', 'omega': float('nan')}, 'trajectory.omega'),
    ({'type': 'hover', 'start_time': float('inf')}, 'trajectory.start_time'),
    ({'type': 'waypoints', 'points': [0, 0, 0, 1, 1, 1], 'times': [0, 0]}, 'trajectory.times'),
    ({'type': 'waypoints', 'points': [0, 0, 0, 1, 1, 1], 'times': [2, 1]}, 'trajectory.times'),
    ({'type': 'waypoints', 'points': [0, 0, 0, 1, 1, 1], 'times': [0, 1, 2]}, 'trajectory.times'),
    ({'type': 'waypoints', 'points': [0, 0, 0, 1, 1], 'times': [0, 1]}, 'trajectory.points'),
    ({'type': 'waypoints', 'points': [0, 0, 0], 'times': [0]}, 'trajectory.points'),
    (
        {'type': 'waypoints', 'points': [[0, 0, 0], [1, 1, 1]], 'times': [0, 1]},
        'trajectory.points',
    ),
    (
        {'type': 'waypoints', 'points': [0, 0, 0, 1, float('nan'), 1], 'times': [0, 1]},
        'trajectory.points',
    ),
    (
        {'type': 'waypoints', 'points': [0, 0, 0, 1, 1, 1], 'times': [0, 1], 'continuity': 'jerk'},
        'trajectory.continuity',
    ),
    (
        {'type': 'waypoints', 'points': [0.0] * 3 * 201, 'times': list(range(201))},
        'trajectory.points',
    ),
]


@pytest.mark.parametrize('spec,key', BAD_SPECS)
def test_bad_spec_raises_naming_the_key(spec, key):
    with pytest.raises(TrajectorySpecError) as err:
        from_spec(spec)
    assert str(err.value).startswith(key)
    assert isinstance(err.value, ValueError)


def test_non_mapping_spec_is_rejected():
    with pytest.raises(TrajectorySpecError):
        from_spec(['helix'])


def test_stop_accepts_many_waypoints():
    n = 300
    tr = from_spec(
        {
            'type': 'waypoints',
            'points': [float(i % 7) for i in range(3 * n)],
            'times': [float(i) for i in range(n)],
            'continuity': 'stop',
        }
    )
    assert tr.duration() == n - 1.0


@pytest.mark.parametrize('type_name', TRAJECTORY_TYPES)
def test_parameter_specs_list_exactly_the_accepted_keys(type_name):
    specs = parameter_specs(type_name)
    tr = from_spec({'type': type_name})
    assert set(tr.spec) == set(specs) | {'type'}
    assert 'type' not in specs and 'start_time' in specs
    for key in specs:  # each accepted alone, with its default
        from_spec({'type': type_name, key: specs[key][0]})
    with pytest.raises(TrajectorySpecError, match='trajectory.not_a_key'):
        from_spec({'type': type_name, 'not_a_key': 1.0})


@pytest.mark.parametrize('type_name', TRAJECTORY_TYPES)
def test_parameter_defaults_are_ros_typed_and_described(type_name):
    for key, (default, desc) in parameter_specs(type_name).items():
        ok = type(default) in (float, str, bool) or (
            type(default) is list and default and all(type(x) is float for x in default)
        )
        assert ok, f'{type_name}.{key}: {default!r}'
        assert isinstance(desc, str) and desc
    with pytest.raises(TrajectorySpecError, match='trajectory.type'):
        parameter_specs('spiral')


@pytest.mark.parametrize('name', SPECS)
def test_spec_is_normalized_and_round_trips(name):
    tr = from_spec(SPECS[name])
    spec = tr.spec
    assert spec['type'] == tr.type_name == SPECS[name]['type']
    for k, v in spec.items():
        assert type(v) in (float, str) or (type(v) is list and all(type(x) is float for x in v)), k
    spec['start_time'] = 99.0  # a copy: the trajectory is unchanged
    assert tr.spec['start_time'] == SPECS[name].get('start_time', 0.0)
    again = from_spec(tr.spec)
    for t in (0.0, 3.3, 11.0):
        np.testing.assert_array_equal(again.sample(t).p, tr.sample(t).p)


def test_ints_and_numpy_values_are_accepted_as_floats():
    tr = from_spec(
        {
            'type': 'circle',
            'center': np.array([1, 2, 3]),
            'radius': np.int64(2),
            'omega': 1,
            'phase': np.float32(0.5),
        }
    )
    assert tr.spec['center'] == [1.0, 2.0, 3.0] and tr.spec['radius'] == 2.0


def test_reference_is_frozen():
    ref = from_spec(SPECS['hover']).sample(0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ref.p = np.zeros(3)
