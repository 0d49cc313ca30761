"""Failsafe mode machine and safe commands: closed forms and validation."""

from __future__ import annotations

import math

import pytest

from vtol_tracking.core import failsafe as fs


def test_level_gains_give_the_configured_frequency_and_damping():
    k_R, k_w = fs.level_gains(
        (0.13, 0.13, 0.04), fs.FailsafeConfig(level_frequency=5.0, level_damping=0.7)
    )
    # J theta'' + k_w theta' + (k_R / 2) theta = 0  ->  w_n^2 = k_R / (2 J), 2 zeta w_n = k_w / J
    assert k_R == pytest.approx((6.5, 6.5, 2.0))
    assert k_w == pytest.approx((0.91, 0.91, 0.28))


def test_level_torque_is_zero_when_level_and_still_and_opposes_a_roll():
    k = ((1.0, 1.0, 1.0), (0.1, 0.1, 0.1))
    yawed = (0.0, 0.0, math.sin(0.6), math.cos(0.6))  # level, any heading
    assert fs.level_torque(yawed, (0.0, 0.0, 0.0), (0.1, 0.1, 0.1), *k) == pytest.approx((0, 0, 0))
    a = 0.2
    rolled = (math.sin(a / 2), 0.0, 0.0, math.cos(a / 2))
    tau = fs.level_torque(rolled, (0.0, 0.0, 0.0), (0.1, 0.1, 0.1), *k)
    assert tau == pytest.approx((-math.sin(a / 2), 0.0, 0.0), abs=1e-12)
    # the same attitude written as -Q: the same torque (shortest rotation)
    neg = tuple(-x for x in rolled)
    assert fs.level_torque(neg, (0.0, 0.0, 0.0), (0.1, 0.1, 0.1), *k) == pytest.approx(tau)
    # a roll rate is damped
    tau = fs.level_torque(yawed, (0.5, 0.0, 0.0), (0.1, 0.1, 0.1), *k)
    assert tau[0] == pytest.approx(-0.05)


def test_land_thrust_ramps_linearly_from_hover_to_min():
    assert fs.land_thrust(30.0, 2.0, 0.0, 4.0) == 30.0
    assert fs.land_thrust(30.0, 2.0, 1.0, 4.0) == pytest.approx(23.0)
    assert fs.land_thrust(30.0, 2.0, 9.0, 4.0) == 2.0


def test_the_mode_machine_follows_the_documented_sequence():
    f = fs.Failsafe(fs.FailsafeConfig(hold_time=1.0, action='cut'))
    assert f.update(0.0, 'no valid pose yet') == fs.WAITING
    assert f.update(0.1, None) == fs.TRACKING
    assert f.update(0.5, 'no valid pose for 0.1 s') == fs.HOLD
    assert f.update(1.49, 'no valid pose for 1.09 s') == fs.HOLD
    assert f.update(1.5, 'no valid pose for 1.1 s') == fs.CUT
    assert f.update(2.0, None) == fs.TRACKING
    assert [(a, b) for _, a, b, _ in f.transitions] == [
        (fs.WAITING, fs.TRACKING),
        (fs.TRACKING, fs.HOLD),
        (fs.HOLD, fs.CUT),
        (fs.CUT, fs.TRACKING),
    ]


@pytest.mark.parametrize(
    'field, value, message',
    [
        ('pose_timeout', 0.0, 'failsafe.pose_timeout: must be a finite number > 0'),
        ('hold_time', -1.0, 'failsafe.hold_time: must be a finite number >= 0'),
        ('action', 'drop', "failsafe.action: must be one of ('land', 'cut')"),
    ],
)
def test_bad_failsafe_settings_are_refused_naming_the_field(field, value, message):
    with pytest.raises(ValueError, match=message.replace('(', r'\(').replace(')', r'\)')):
        fs.FailsafeConfig(**{field: value})
