"""Typed gains/vehicle validation and the three certificate checks."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario
from vtol_tracking.core import rotation as rot
from vtol_tracking.core.estimation import AngularRateEstimator
from vtol_tracking.core.gains import (
    Gains,
    Vehicle,
    attitude_gain_margins,
    attitude_loop_discrete,
    attitude_loop_rates,
    certificate,
    check_assumption1,
    check_condition36,
    check_sampling,
    lambda_bound,
)
from vtol_tracking.core.metrics import norms
from vtol_tracking.core.simulate import simulate
from vtol_tracking.core.trajectory import from_spec

REPO = Path(__file__).resolve().parents[2]
PAPER_HELIX = {
    'type': 'helix',
    'center': [0.0, 0.0, 0.0],
    'radius': [10.0, -10.0],
    'omega': [0.1, 0.1],
    'phase': [2.0, 2.4],
    'climb_rate': -1.0,
}


def test_configs_are_frozen_and_validated_with_the_field_named():
    g = Gains()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.k_p = 1.0
    with pytest.raises(ValueError, match=r'gains\.k_omega: must be a finite number > 0'):
        Gains(k_Omega=-1.0)
    with pytest.raises(ValueError, match=r'vehicle\.inertia'):
        Vehicle(inertia=(0.1, 0.0, 0.1))
    with pytest.raises(ValueError, match=r'gains\.k_x: unknown gain'):
        Gains.from_dict({'k_x': 1.0})
    assert Gains.from_dict(Gains().to_dict()) == Gains()


def test_table1_bound_lambda_per_mass_is_15_096():
    # derivation §5.4: Lambda/m = g + delta_d + sqrt3 (k_theta1 + k_theta2) = 15.096
    # with delta_d = 0.1
    assert lambda_bound(Gains(), Vehicle(), 0.1) / 3.0 == pytest.approx(15.096, abs=1e-3)


def test_condition36_holds_for_table1_at_sigma_069_05_or_better():
    r = check_condition36(Gains(), Vehicle(), delta_d=0.1)
    assert r.ok
    # derivation §5.4: sigma1 = 0.69, sigma2 = 0.5 need 1355.8; our search must do at least as well
    assert 1600 - r.margin <= 1355.8


def test_condition36_fails_when_observer_gains_break_it():
    assert not check_condition36(Gains(L_p=0.8, L_v=0.8), Vehicle(), 0.1).ok
    assert not check_condition36(Gains(k_beta=5.0), Vehicle(), 0.1).ok


def test_assumption1_case_c_holds_for_the_paper_helix_and_fails_for_strong_gains():
    traj = from_spec(PAPER_HELIX)
    r = check_assumption1(Gains(), Vehicle(), traj, horizon=100.0)
    assert r.ok and any('case (c) holds' in ln for ln in r.lines)
    bad = check_assumption1(Gains(k_theta1=6.0, k_theta2=6.0), Vehicle(), traj, horizon=100.0)
    assert not bad.ok


def test_sampling_check_flags_200hz_and_passes_500hz_for_table1():
    assert not check_sampling(Gains(), Vehicle(), 200.0).ok
    assert check_sampling(Gains(), Vehicle(), 500.0).ok
    assert check_sampling(Gains(), Vehicle(), 1000.0).ok


def test_sampling_rule_follows_the_fastest_time_constant():
    # halving the yaw inertia doubles its fastest rate: 500 Hz is then too slow
    fast_yaw = Vehicle(inertia=(0.13, 0.13, 0.02))
    assert (
        attitude_loop_rates(Gains(), fast_yaw).max()
        > 1.9 * attitude_loop_rates(Gains(), Vehicle()).max()
    )
    assert not check_sampling(Gains(), fast_yaw, 500.0).ok
    # softer angular gains let 200 Hz pass
    assert check_sampling(Gains(k_Omega=5.0), Vehicle(), 200.0).ok


def test_certificate_text_names_every_check_and_verdict():
    cert = certificate(
        Gains(), Vehicle(), from_spec(PAPER_HELIX), control_rate=200.0, horizon=50.0
    )
    txt = cert.text()
    assert not cert.ok and cert.warnings == ['sampling'] and cert.errors == []
    for needle in ('Assumption 1', 'Condition (36)', 'Sampled-data', '[WARN]', 'NOT valid'):
        assert needle in txt
    assert certificate(
        Gains(), Vehicle(), from_spec(PAPER_HELIX), control_rate=500.0, horizon=50.0
    ).ok


# --- the sampling check with omega estimated from pose ------------------------------------
def test_imu_gain_margin_is_the_first_order_closed_form_and_the_imu_rule_is_unchanged():
    # Table 1 yaw rate mode: z = 1 - g h K_w / J reaches -1 at g = 2 J / (h K_w)
    h, J = 1 / 500, 0.04
    Kw = J * 40.0 / 2 + 30.0
    assert attitude_gain_margins(Gains(), Vehicle(), 500.0)[2] == pytest.approx(
        2 * J / (h * Kw), rel=0.01
    )
    r = check_sampling(Gains(), Vehicle(), 500.0, 'imu', rate_window=2, pose_latency=0.01)
    assert (
        r.ok
        and r.margin == pytest.approx(1.6 - 1.499, abs=1e-3)
        and 'h*lambda_max = 1.499' in r.lines[1]
    )


def single_axis_growth(J, Kq, Kw, h, window, latency_steps, steps=1500):
    """Per-step growth of a one-axis rigid rotation under the linear law, with the estimator
    on the sampled quaternions and exact ZOH integration (independent of gains.py)."""
    est = AngularRateEstimator(window=window)
    theta0 = 1e-100  # tiny: unstable modes take many steps to leave the linear range
    theta, w = theta0, 0.0
    hist, amp = [], []
    for k in range(steps):
        hist.append(theta)
        th_m = hist[max(0, k - latency_steps)]
        w_hat = (est.update(k * h, rot.from_axis_angle([0.0, 0.0, 1.0], th_m)) or (0.0,) * 3)[2]
        tau = -Kq * math.sin(th_m / 2) - Kw * w_hat
        theta, w = theta + w * h + tau * h * h / (2 * J), w + tau * h / J
        amp.append(abs(theta))
        if not 1e-9 * theta0 < abs(theta) < 1e-5:  # stop before the sine bends or round-off shows
            break
    a = np.array(amp)
    n = len(a) // 3  # envelope over the middle and the last thirds (10+ steps each)
    mid, late = a[n : 2 * n].max(), a[2 * n : 3 * n].max()
    return (late / mid) ** (1.0 / n)


@pytest.mark.parametrize(
    'rate,window,latency',
    [(500.0, 2, 0), (500.0, 3, 0), (500.0, 4, 0), (1000.0, 2, 1), (200.0, 2, 0)],
)
def test_discrete_loop_model_predicts_the_growth_of_a_sampled_rotation(rate, window, latency):
    g, V = Gains(), Vehicle()
    J = V.inertia[2]
    rho = max(
        abs(np.linalg.eigvals(attitude_loop_discrete(g, V, rate, 'pose', window, latency)[2]))
    )
    Kq, Kw = g.k_q + g.k_Omega * g.k_beta, J * g.k_beta / 2 + g.k_Omega
    assert single_axis_growth(J, Kq, Kw, 1 / rate, window, latency) == pytest.approx(rho, rel=0.01)


def test_pose_check_passes_where_the_pose_loop_converges_and_fails_where_it_diverges():
    scen = load_scenario(REPO / 'config' / 'paper.yaml')
    # passes: Table 1 at 1 kHz with the two-sample difference (0.5 ms delay)
    ok = check_sampling(Gains(), Vehicle(), 1000.0, 'pose', rate_window=2)
    assert ok.ok and ok.margin > 1.0
    imu = simulate(scen, duration=2.0, control_rate=1000.0)
    pose = simulate(
        scen,
        duration=2.0,
        control_rate=1000.0,
        angular_velocity_source='pose',
        rate_estimator=AngularRateEstimator(window=2),
    )
    assert pose.diverged_at is None
    assert abs(norms(pose.e)[-1] - norms(imu.e)[-1]) < 0.01 * norms(imu.e)[-1]
    assert norms(pose.qe)[-200:].max() < 0.05
    # fails clearly (yaw unstable as it is): Table 1 at 500 Hz with a 3-sample fit (2 ms delay)
    bad = check_sampling(Gains(), Vehicle(), 500.0, 'pose', rate_window=3)
    assert (
        not bad.ok
        and bad.margin == pytest.approx(-1.25)
        and 'needs control_rate >=' in bad.lines[-1]
    )
    div = simulate(
        scen,
        duration=2.0,
        control_rate=500.0,
        angular_velocity_source='pose',
        rate_estimator=AngularRateEstimator(window=3),
        supervisor=False,  # the law alone: with limits the yaw mode saturates instead
    )
    assert div.diverged_at is not None and div.diverged_at < 1.0
    # Table 1 with a gyro at 500 Hz passes; from pose it is flagged with the default window
    assert certificate(Gains(), Vehicle(), from_spec(PAPER_HELIX), 500.0, horizon=50.0).ok
    cert = certificate(
        Gains(),
        Vehicle(),
        from_spec(PAPER_HELIX),
        500.0,
        horizon=50.0,
        angular_velocity_source='pose',
    )
    assert cert.warnings == ['sampling'] and 'Theorem 1 assumes it measured' in cert.text()


def test_pose_check_rejects_an_unknown_source_and_a_negative_latency():
    with pytest.raises(ValueError, match='angular_velocity_source'):
        check_sampling(Gains(), Vehicle(), 500.0, 'mocap')
    with pytest.raises(ValueError, match='pose_latency'):
        check_sampling(Gains(), Vehicle(), 500.0, 'pose', pose_latency=-1.0)


# --- shipped gains for 200 Hz -----------------------------------------------------------
MOCAP_200 = REPO / 'config' / 'mocap_200hz.yaml'


@pytest.mark.parametrize('source', ['imu', 'pose'])
def test_mocap_200hz_gains_pass_the_certificate_at_200hz_for_both_sources(source):
    scen = load_scenario(MOCAP_200)
    assert scen.control_rate == 200.0
    assert certificate(
        scen.gains,
        scen.vehicle,
        scen.make_trajectory(),
        200.0,
        horizon=60.0,
        angular_velocity_source=source,
    ).ok
    # with 5 ms of pose latency, and on the Table 1 airframe with the paper's helix too
    for vehicle, traj in (
        (scen.vehicle, scen.make_trajectory()),
        (Vehicle(), from_spec(PAPER_HELIX)),
    ):
        assert certificate(
            scen.gains,
            vehicle,
            traj,
            200.0,
            horizon=60.0,
            angular_velocity_source=source,
            pose_latency=0.005,
        ).ok
    # Table 1 does not pass at 200 Hz with either source
    assert not certificate(
        Gains(),
        Vehicle(),
        from_spec(PAPER_HELIX),
        200.0,
        horizon=60.0,
        angular_velocity_source=source,
    ).ok


@pytest.mark.parametrize('source', ['imu', 'pose'])
def test_paper_scenario_converges_at_200hz_with_the_mocap_200hz_gains(source):
    paper = load_scenario(REPO / 'config' / 'paper.yaml')
    scen = dataclasses.replace(paper, gains=load_scenario(MOCAP_200).gains)
    tr = simulate(scen, duration=40.0, control_rate=200.0, angular_velocity_source=source)
    assert tr.diverged_at is None
    i = tr.at(40.0)
    assert norms(tr.e)[i] < 1e-3 and norms(tr.ev)[i] < 1e-3 and norms(tr.qe)[i] < 1e-4
    assert norms(tr.e)[tr.at(20.0)] < 0.05
