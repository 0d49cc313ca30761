"""The recorded topics are the topic table's (vtol_tracking.ros.topics) and which of them are
streams; the rate profiles' syntax is in test_cli_and_config.py."""

from __future__ import annotations

import fnmatch

import pytest

from vtol_tracking.bag import contract


def test_the_contract_is_every_topic_of_a_run_but_the_recorders_own_status():
    assert [t.name for t in contract.CONTRACT] == [
        'pose',
        'imu',
        'reference/pose',
        'reference/twist',
        'reference/accel',
        'reference/jerk',
        'reference/snap',
        'reference/path',
        'cmd/wrench',
        'cmd/attitude_target',
        'controller/velocity_estimate',
        'controller/attitude_setpoint',
        'controller/angular_velocity_setpoint',
        'controller/position_error',
        'controller/parameters',
        'controller/status',
        'simulator/status',
        'trajectory_generator/status',
        'ground_truth/odom',
        '/clock',
    ]
    kinds = {t.name: t.record for t in contract.CONTRACT}
    assert {n for n, k in kinds.items() if k == 'sensor'} == {'pose', 'imu', '/clock'}
    assert {n for n, k in kinds.items() if k == 'latched'} == {
        'reference/path',
        'controller/parameters',
    }


@pytest.mark.parametrize(
    'name, stream',
    [
        ('pose', True),
        ('/uav1/pose', True),
        ('/clock', True),
        ('/uav1/controller/position_error', True),
        ('controller/status', False),
        ('/uav1/simulator/status', False),
        ('/reference/path', False),
        ('/uav1/recorder/status', False),
        ('/battery', False),  # not in the table: nothing is known of its rate
    ],
)
def test_streams_have_their_last_sample_at_the_end_of_a_run(name, stream):
    assert contract.is_stream(name) is stream


def test_lookup_finds_namespaced_names_and_only_whole_name_parts():
    assert contract.lookup('/uav1/cmd/wrench').msgtype == 'geometry_msgs/msg/WrenchStamped'
    assert contract.lookup('imu').msgtype == 'sensor_msgs/msg/Imu'
    assert contract.lookup('/my_pose') is None


@pytest.mark.parametrize('profile', sorted(contract.RATE_PROFILES))
def test_every_rate_profile_glob_matches_a_recorded_topic(profile):
    names = [t.name for t in contract.CONTRACT]
    for glob, _ in contract.parse_rates({}, profile):
        assert any(fnmatch.fnmatchcase(n, glob) for n in names), f'{profile}: {glob}'


@pytest.mark.parametrize(
    'name, compact, replay',
    [
        ('pose', 100.0, 0.0),
        ('imu', 100.0, 0.0),
        ('reference/accel', 50.0, 0.0),
        ('cmd/wrench', 100.0, 0.0),
        ('controller/status', 100.0, 100.0),
        ('ground_truth/odom', 100.0, 100.0),
        ('/clock', 10.0, 10.0),
    ],
)
def test_replay_profile_keeps_the_controllers_inputs_and_command_whole(name, compact, replay):
    assert contract.max_rate(contract.parse_rates({}, 'compact'), name) == compact
    assert contract.max_rate(contract.parse_rates({}, 'replay'), name) == replay
