"""Typed gains/vehicle validation and the three certificate checks."""

import dataclasses

import pytest

from vtol_tracking.core.gains import (
    Gains,
    Vehicle,
    attitude_loop_rates,
    certificate,
    check_assumption1,
    check_condition36,
    check_sampling,
    lambda_bound,
)
from vtol_tracking.core.trajectory import from_spec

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
