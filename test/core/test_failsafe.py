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


def _rearms(period: float, times) -> list:
    wd = fs.Watchdog(period, 0.0)
    return [t for t in times if wd.command(t)]


def test_the_watchdog_is_re_armed_every_fourth_command_while_poses_come_every_period():
    P = 0.002
    times = [P * (k + 1) for k in range(40)]
    rearmed = _rearms(P, times)
    # created at 0: deadline 5P, re-armed by the first command with less than 1.5P left (4P)
    assert rearmed == pytest.approx([P * k for k in range(4, 41, 4)])
    # every deadline stays at least 1.5 periods ahead of the last command: it never fires
    wd = fs.Watchdog(P, 0.0)
    for t in times:
        wd.command(t)
        assert wd.deadline - t >= 1.5 * P - 1e-12


def test_the_watchdog_fills_in_an_outage_every_period_and_the_next_command_re_arms_it():
    P = 0.004
    wd = fs.Watchdog(P, 0.0)
    assert wd.command(0.0186) and wd.deadline == pytest.approx(0.0186 + 5 * P)
    assert not wd.command(0.0226)  # 4P left
    last = 0.0266
    assert not wd.command(last)  # 3P left: the outage starts after this command
    first = wd.deadline
    assert 1.5 * P <= first - last <= 5 * P
    assert wd.fired(first) and wd.fast and wd.deadline == pytest.approx(first + P)
    assert not wd.fired(first + P) and wd.deadline == pytest.approx(first + 2 * P)
    # the poses are back: the first command re-arms at once, for the full horizon
    assert wd.command(first + 1.2 * P) and not wd.fast
    assert wd.deadline == pytest.approx(first + 6.2 * P)


def test_a_watchdog_needs_a_positive_period():
    with pytest.raises(ValueError, match=r'Watchdog\.period'):
        fs.Watchdog(0.0, 0.0)
