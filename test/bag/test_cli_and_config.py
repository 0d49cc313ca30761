"""The CLI wiring (register), the recorder's configuration and its process line.

The configuration is validated, and its errors say what to fix.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from datetime import datetime, timezone

import pytest

from vtol_tracking.bag.cli import register
from vtol_tracking.bag.record import (
    RecorderConfig,
    TopicRequest,
    command,
    default_bag_dir,
    parse_rates,
)


def test_register_adds_inspect_plot_and_bag_verbs():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest='command')
    register(sub)
    for argv in (
        ['inspect', 'B'],
        ['inspect', 'A', 'B', '--json'],
        ['plot', 'B', '-o', 'D'],
        ['bag', 'repair', 'B'],
        ['bag', 'info', 'B'],
        ['bag', 'record', '-o', 'D'],
    ):
        a = ap.parse_args(argv)
        assert callable(a.func), argv
    with pytest.raises(SystemExit):
        ap.parse_args(['plot', 'B'])  # -o is required


def test_main_cli_exposes_the_bag_commands():
    p = subprocess.run(
        [sys.executable, '-m', 'vtol_tracking.cli', 'bag', '--help'],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    assert 'repair' in p.stdout and 'record' in p.stdout


def test_recorder_config_rejects_bad_values_with_the_fix_in_the_message():
    with pytest.raises(ValueError, match='timestamp_source must be one of'):
        RecorderConfig(timestamp_source='wall')
    with pytest.raises(ValueError, match='profile must be one of'):
        parse_rates([], 'tiny')
    with pytest.raises(ValueError, match="expected 'topic_glob=Hz'"):
        parse_rates(['pose:100'], 'full')
    with pytest.raises(ValueError, match="expected 'topic_glob=Hz'"):
        parse_rates(['pose=-1'], 'full')
    with pytest.raises(ValueError, match='topics listed twice'):
        RecorderConfig(topics=(TopicRequest('pose'), TopicRequest('pose')))
    with pytest.raises(ValueError, match="must look like 'pkg/msg/Type'"):
        TopicRequest.parse('foo:String')
    with pytest.raises(ValueError, match='nothing to record'):
        RecorderConfig(topics=())
    with pytest.raises(ValueError, match='flush_interval'):
        RecorderConfig(flush_interval_s=0.0)


def test_rates_profiles_and_globs():
    rates = parse_rates(['reference/path=0', 'pose=250'], 'compact')
    cfg = RecorderConfig(rates=rates)
    assert cfg.max_rate('pose', '/pose') == 250.0  # the entry overrides the profile
    assert cfg.max_rate('reference/pose', '/reference/pose') == 50.0
    assert (
        cfg.max_rate('reference/path', '/reference/path') == 0.0
    )  # the entry beats the profile's glob
    assert cfg.max_rate('/clock') == 10.0
    assert cfg.max_rate('controller/status', '/controller/status') == 100.0
    assert RecorderConfig().max_rate('pose') == 0.0  # full: unlimited
    assert TopicRequest.parse('imu').msgtype == 'sensor_msgs/msg/Imu'
    assert TopicRequest.parse('/uav1/cmd/wrench').msgtype == 'geometry_msgs/msg/WrenchStamped'
    assert TopicRequest.parse('battery').msgtype is None  # type comes from the graph later


def test_default_output_is_bags_scenario_utc_time(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = RecorderConfig(scenario='paper')
    now = datetime(2026, 3, 4, 5, 6, 7, tzinfo=timezone.utc)
    assert str(cfg.output_dir(now)) == 'bags/paper-20260304T050607Z'
    (tmp_path / 'bags' / 'paper-20260304T050607Z').mkdir(parents=True)
    assert str(cfg.output_dir(now)) == 'bags/paper-20260304T050607Z-1'
    assert re.fullmatch(r'bags/run-\d{8}T\d{6}Z', str(RecorderConfig().output_dir()))
    assert str(RecorderConfig(output='x/y').output_dir(now)) == 'x/y'


def test_the_default_bag_name_carries_the_namespace():
    """One name for the recorder's default and `vtol-tracking sim --record`'s."""
    now = datetime(2026, 3, 4, 5, 6, 7, tzinfo=timezone.utc)
    assert str(default_bag_dir('paper', '/uav1', now)) == 'bags/paper_uav1-20260304T050607Z'
    assert str(default_bag_dir('paper', '/fleet/a/', now)) == 'bags/paper_fleet_a-20260304T050607Z'
    assert (
        str(default_bag_dir('hover', '/', now, root='/tmp/b')) == '/tmp/b/hover-20260304T050607Z'
    )
    cfg = RecorderConfig(scenario='paper')
    assert cfg.output_dir(now, namespace='/uav2') == default_bag_dir('paper', 'uav2', now)


def test_command_builds_a_recorder_process_line():
    argv = command(
        output='bags/x',
        scenario='paper',
        profile='compact',
        use_sim_time=True,
        namespace='/uav1',
        topics=['pose', 'imu'],
        extra=['fsync:=true'],
    )
    assert argv == [
        sys.executable,
        '-m',
        'vtol_tracking.nodes.recorder',
        '--ros-args',
        '-r',
        '__ns:=/uav1',
        '-p',
        'output:=bags/x',
        '-p',
        'scenario:=paper',
        '-p',
        'profile:=compact',
        '-p',
        'use_sim_time:=true',
        '-p',
        "topics:=['pose','imu']",
        '-p',
        'fsync:=true',
    ]


def test_recorder_process_exits_2_on_a_bad_parameter(ros_env, tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            '-m',
            'vtol_tracking.nodes.recorder',
            '--ros-args',
            '-p',
            f'output:={tmp_path}/b',
            '-p',
            'timestamp_source:=wall',
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2
    assert 'timestamp_source must be one of' in p.stderr
    assert not (tmp_path / 'b').exists()
