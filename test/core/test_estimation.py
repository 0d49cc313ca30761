"""Body rate from pose alone: exact for constant rates, the stated delay, noise, signs and gaps."""

import math

import numpy as np
import pytest

from vtol_tracking.core import rotation as rot
from vtol_tracking.core.estimation import AngularRateEstimator, estimator_delay, lsq_slope_weights
from vtol_tracking.core.plant import PlantParams, PlantState, RigidBodyPlant


def rk4_attitude(Q0, omega_of_t, t_end, dt):
    """Integrate the paper's kinematics (1) for a body rate omega(t); returns (ts, Qs)."""
    n = int(round(t_end / dt))
    Q = np.array(Q0, dtype=float)
    ts, Qs = [0.0], [Q.copy()]
    for i in range(n):
        t = i * dt
        k1 = rot.kinematics(Q, omega_of_t(t))
        k2 = rot.kinematics(Q + 0.5 * dt * k1, omega_of_t(t + 0.5 * dt))
        k3 = rot.kinematics(Q + 0.5 * dt * k2, omega_of_t(t + 0.5 * dt))
        k4 = rot.kinematics(Q + dt * k3, omega_of_t(t + dt))
        Q = Q + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        Q /= np.linalg.norm(Q)
        ts.append((i + 1) * dt)
        Qs.append(Q.copy())
    return np.array(ts), np.array(Qs)


Q0 = rot.normalize([0.3, -0.2, 0.5, 0.8])


def test_constant_rate_is_recovered_from_the_integrated_kinematics():
    w = np.array([0.7, -1.3, 2.1])  # rad/s, body
    ts, Qs = rk4_attitude(Q0, lambda t: w, 0.2, 1e-4)
    est = AngularRateEstimator(window=4)
    for k in range(0, len(ts), 20):  # 500 Hz samples
        out = est.update(ts[k], Qs[k])
    assert est.ready
    np.testing.assert_allclose(out, w, atol=1e-9)


def test_constant_rate_about_a_fixed_axis_is_exact_with_uneven_stamps():
    axis, rate = np.array([1.0, 2.0, -2.0]) / 3.0, 3.0  # rad/s about a fixed body axis
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.002, 0.009, 40))
    est = AngularRateEstimator(window=5, max_gap=0.05)
    for tk in t:
        out = est.update(tk, rot.multiply(Q0, rot.from_axis_angle(axis, rate * tk)))
    np.testing.assert_allclose(out, rate * axis, atol=1e-9)
    assert est.restarts == 0


def test_a_sign_flipped_stream_gives_the_same_estimate():
    w = lambda t: np.array([2.0 * math.sin(5 * t), 1.0, -0.5 * t])  # noqa: E731
    ts, Qs = rk4_attitude(Q0, w, 0.5, 1e-3)
    flips = np.where(np.random.default_rng(2).random(len(ts)) < 0.5, -1.0, 1.0)
    a, b = AngularRateEstimator(), AngularRateEstimator()
    for k in range(0, len(ts), 2):
        wa = a.update(ts[k], Qs[k])
        wb = b.update(ts[k], flips[k] * Qs[k])
        if k == 0:  # no estimate from one sample
            assert wa is None and wb is None
            continue
        np.testing.assert_allclose(wb, wa, atol=1e-12)
    assert np.linalg.norm(wa) > 0.5


@pytest.mark.parametrize('window', [2, 3, 4, 6])
@pytest.mark.parametrize('rate_hz', [200.0, 500.0])
def test_the_stated_delay_is_the_lag_of_a_rate_ramp(window, rate_hz):
    # rotation about a fixed axis with omega = alpha t: the estimate is alpha (t - delay)
    alpha, axis, h = 4.0, np.array([0.0, 0.6, 0.8]), 1.0 / rate_hz
    est = AngularRateEstimator(window=window)
    for k in range(20):
        t = k * h
        out = np.array(
            est.update(t, rot.multiply(Q0, rot.from_axis_angle(axis, 0.5 * alpha * t * t)))
        )
    lag = t - (out @ axis) / alpha
    assert lag == pytest.approx((window - 1) * h / 2.0, abs=1e-9)
    assert est.delay == pytest.approx(lag, abs=1e-9)
    assert est.delay_at(h) == pytest.approx(lag, abs=1e-9)


def test_default_delay_figures_quoted_in_the_docs():
    est = AngularRateEstimator()
    assert est.window == 4
    assert 1e3 * est.delay_at(1 / 500) == pytest.approx(3.0)
    assert 1e3 * est.delay_at(1 / 200) == pytest.approx(7.5)
    assert 1e3 * estimator_delay(2, 1 / 200) == pytest.approx(2.5)


def test_lsq_weights_are_a_least_squares_slope():
    for n in (2, 3, 5, 8):
        tau = -np.arange(n) * 0.01
        A = np.column_stack((np.ones(n), tau))
        slope_row = np.linalg.pinv(A)[1]  # least-squares slope as a linear functional
        np.testing.assert_allclose(lsq_slope_weights(n, 0.01), slope_row, atol=1e-9)


def test_time_varying_rate_of_a_simulated_tumbling_body_is_tracked_with_the_stated_delay():
    # torque-free tumbling of an asymmetric body: omega(t) varies by Euler's equations
    plant = RigidBodyPlant(
        PlantParams(inertia=(0.13, 0.08, 0.04)), PlantState(Q=tuple(Q0), omega=(0.4, 3.0, 0.6))
    )
    h, est, D = 1 / 500, AngularRateEstimator(window=4), 1.5 / 500
    ts, W, E = [], [], []
    for k in range(1000):
        s = plant.flat
        ts.append(k * h)
        W.append(s[10:13])
        E.append(est.update(k * h, s[6:10]) or (np.nan,) * 3)  # none from one sample
        plant.step(0.0, (0.0, 0.0, 0.0), h, substeps=4)
    ts, W, E = np.array(ts), np.array(W), np.array(E)
    assert np.ptp(W, axis=0).max() > 2.0  # the rate does vary
    truth = np.column_stack([np.interp(ts - D, ts, W[:, i]) for i in range(3)])
    err = np.abs(E - truth)[10:]
    assert err.max() < 1e-4  # rad/s, on rates varying by ~6 rad/s
    assert np.abs(E - W)[10:].max() > 100 * err.max()  # compared without the delay: far worse


@pytest.mark.parametrize('window', [2, 4, 8])
def test_attitude_noise_gives_the_closed_form_rate_noise(window):
    sigma, h, w = 1e-3, 1 / 200, np.array([0.3, -0.2, 0.9])
    rng = np.random.default_rng(window)
    est = AngularRateEstimator(window=window)
    ts = np.arange(4000) * h
    Qs = rot.multiply(  # every sample at once (the same normals as 3 per sample)
        rot.multiply(Q0, rot.exp(w * ts[:, None])),
        rot.exp(sigma * rng.standard_normal((len(ts), 3))),
    )
    errs = []
    for k, (t, Q) in enumerate(zip(ts, Qs)):
        out = est.update(t, Q)
        if k >= window:
            errs.append(np.array(out) - w)
    errs = np.array(errs)
    expected = sigma * math.sqrt(12.0 / (window * (window**2 - 1))) / h  # rad/s per axis
    np.testing.assert_allclose(errs.std(axis=0), expected, rtol=0.06)
    assert np.all(np.abs(errs.mean(axis=0)) < 0.05 * expected)


def test_a_gap_longer_than_max_gap_restarts_and_a_shorter_one_does_not():
    axis, rate = np.array([0.0, 0.0, 1.0]), 2.0
    est = AngularRateEstimator(window=3, max_gap=0.05)
    q = lambda t: rot.multiply(Q0, rot.from_axis_angle(axis, rate * t))  # noqa: E731
    for t in (0.0, 0.01, 0.02, 0.06):  # a 40 ms gap: kept
        out = est.update(t, q(t))
    np.testing.assert_allclose(out, rate * axis, atol=1e-9)
    assert est.restarts == 0
    out = est.update(0.2, q(0.2))  # a 140 ms gap: restart
    assert est.restarts == 1 and not est.ready and out is None and est.latest() is None
    out = est.update(0.21, q(0.21))
    assert est.ready
    np.testing.assert_allclose(out, rate * axis, atol=1e-9)


def test_repeated_stamps_are_ignored_and_backwards_stamps_rejected():
    est = AngularRateEstimator()
    est.update(0.0, Q0)
    w1 = est.update(0.01, rot.multiply(Q0, rot.exp([0.01, 0.0, 0.0])))
    assert est.update(0.01, rot.IDENTITY) == w1
    with pytest.raises(ValueError, match='before the previous'):
        est.update(0.005, Q0)


def test_bad_settings_are_rejected_naming_them():
    with pytest.raises(ValueError, match='window'):
        AngularRateEstimator(window=1)
    with pytest.raises(ValueError, match='max_gap'):
        AngularRateEstimator(max_gap=0.0)
