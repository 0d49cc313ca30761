"""The ROS install path: colcon build, then the installed executables, started as `ros2 run`
starts them (install/vtol_tracking/lib/vtol_tracking/<exe> --ros-args --params-file ...)."""

from __future__ import annotations

import subprocess

import pytest

from vtol_tracking.launcher import NODE_NAMES

from .harness import Collector, run_lockstep, value_at


def _installed_env(install, ros_env) -> dict:
    """What `source install/local_setup.sh` sets, on top of the test's private ROS domain."""
    out = subprocess.run(
        ['bash', '-c', f'. "{install}/local_setup.sh" && env -0'],
        capture_output=True,
        check=True,
        env=ros_env,
    )
    env = dict(line.split('=', 1) for line in out.stdout.decode().split('\0') if '=' in line)
    for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        env[k] = ros_env[k]
    return env


def test_installed_nodes_fly_from_the_share_config(
    colcon_install, ros_env, in_process_ros, tmp_path
):
    pkg = colcon_install / 'vtol_tracking'
    exes = {n: str(pkg / 'lib' / 'vtol_tracking' / n) for n in NODE_NAMES}
    cfg = pkg / 'share' / 'vtol_tracking' / 'config' / 'paper.yaml'
    assert cfg.exists()
    env = _installed_env(colcon_install, ros_env)
    assert str(pkg) in env['AMENT_PREFIX_PATH']
    c = Collector()
    try:
        rc, procs = run_lockstep(cfg, env, tmp_path, 6.0, c, executables=exes)
        assert rc == 0
        for p in procs.values():
            assert p.argv[0] == exes[p.name] and p.argv[1:4] == [
                '--ros-args',
                '--params-file',
                str(cfg),
            ], p.argv
        errors = c.errors()
        # e(0) = 2.958 m (Table 1); |e| first grows (the reference descends at 1 m/s from rest),
        # then shrinks: 2.97 m at 2 s, 1.95 m at 4 s, 1.22 m at 6 s offline
        t0 = min(errors)  # the collector may match a few samples after t = 0
        assert t0 < 100_000_000 and errors[t0] > 2.9
        e2, e4, e6 = (value_at(errors, t) for t in (2.0, 4.0, 6.0))
        assert e6 < e4 < e2
        assert e6 < 0.5 * errors[t0]
        assert e6 == pytest.approx(1.2240, rel=0.02)  # core.simulate of the same file
    finally:
        c.close()
