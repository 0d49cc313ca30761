"""The three nodes as processes on real DDS, lockstep: the ROS loop is the offline loop."""

from __future__ import annotations

import numpy as np
import pytest

from vtol_tracking.config import load_scenario
from vtol_tracking.core.simulate import simulate
from vtol_tracking.ros import cdr

from .harness import CONFIG, Collector, run_lockstep, value_at


@pytest.fixture
def collector(in_process_ros):
    c = Collector()
    yield c
    c.close()


def test_paper_scenario_lockstep_matches_offline_simulate(ros_env, collector, tmp_path):
    """Paper scenario, 500 Hz, 10 s: |e| at t = 2.5, 5, 10 s within 2 % of core.simulate."""
    cfg = CONFIG / 'paper.yaml'
    rc, _ = run_lockstep(cfg, ros_env, tmp_path, 10.0, collector)
    assert rc == 0
    trace = simulate(load_scenario(cfg), duration=10.0)
    errors = collector.errors()
    wrenches = collector.wrenches()
    assert max(wrenches) == 5000 * 2_000_000  # every step answered, up to t = 10 s
    for t in (2.5, 5.0, 10.0):
        offline = float(np.linalg.norm(trace.e[trace.at(t)]))
        ros = value_at(errors, t)
        assert ros == pytest.approx(offline, rel=0.02), (t, ros, offline)
    # and the commands themselves: thrust and torque of the same step agree closely
    k = trace.at(10.0)
    _, (fx, fy, fz, tx, ty, tz) = cdr.unpack_wrench_stamped(wrenches[10_000_000_000])
    # (the node evaluates paper.yaml's 25 Hz reference by its Taylor polynomial between
    # samples, the offline loop exactly: bench/bench_reference_rate.py puts the torques at most
    # 4.2e-7 N m apart over 40 s, the thrusts 8.1e-10 N)
    assert fz == pytest.approx(trace.thrust[k], rel=1e-6)
    assert np.allclose([tx, ty, tz], trace.tau[k], rtol=0.0, atol=1e-6)


#: every fault source on (one seed): pose noise, latency, dropout bursts, outliers, gyro noise
#: and bias, gusting wind, motor lag
FAULTS = {
    'faults.seed': 7,
    'faults.pose_position_noise': 0.001,
    'faults.pose_attitude_noise': 0.0035,
    'faults.pose_latency': 0.004,
    'faults.pose_dropout_probability': 0.01,
    'faults.pose_dropout_burst': 3,
    'faults.pose_outlier_probability': 0.005,
    'faults.pose_outlier_position': 10.0,
    'faults.gyro_noise': 0.005,
    'faults.gyro_bias': [0.002, -0.002, 0.001],
    'faults.wind_force': [0.5, 0.0, 0.0],
    'faults.wind_gust_sigma': 0.3,
    'faults.motor_time_constant': 0.02,
}


def test_lockstep_with_every_fault_on_repeats_bit_for_bit(ros_env, in_process_ros, tmp_path):
    """Two lockstep runs of one config and one fault seed publish the identical cmd/wrench
    sequence (bit-exact); dropped poses (NaN in lockstep) and 10 m outliers were rejected and
    still answered."""
    runs, statuses = [], []
    for i in range(2):
        c = Collector()
        try:
            rc, _ = run_lockstep(
                CONFIG / 'paper.yaml',
                ros_env,
                tmp_path / f'run{i}',
                2.5,
                c,
                extra={'simulator': FAULTS},
                stamp_lag=FAULTS['faults.pose_latency'],
                # the controller's status is on a wall-clock timer: read it while it lives
                on_running=lambda: c.spin_until(
                    lambda: float(c.status().get('sim_time_s', 0) or 0) >= 2.4, 10.0
                ),
            )
            assert rc == 0
            runs.append(c.wrenches())
            assert float(c.status().get('sim_time_s', 0) or 0) >= 2.4, c.status()
            statuses.append(c.status())
        finally:
            c.close()
    for st in statuses:
        assert int(st['rejected_nonfinite']) > 0 and int(st['rejected_jump']) > 0, st
    a, b = runs
    grid = set(range(0, 2_490_000_001, 2_000_000))
    for run in runs:
        # the test's own subscriber may match the controller's writer a few samples late under
        # load (DDS discovery); after that nothing may be missing
        missing = sorted(grid - set(run))
        assert not missing or missing[-1] < 100_000_000, (
            f'{len(missing)} wrenches not received: {missing[:8]}'
        )
    common = sorted(set(a) & set(b))
    assert len(common) >= 1200, len(common)  # 2.5 s at 500 Hz = 1251 steps
    assert common[-1] >= 2_490_000_000  # the pose latency shifts the last answered stamp
    diff = [t for t in common if a[t] != b[t]]
    assert not diff, f'{len(diff)} wrenches differ, first at t = {diff[0] * 1e-9} s'


def test_two_namespaced_vehicles_fly_side_by_side_without_interference(
    ros_env, in_process_ros, tmp_path
):
    """uav1 (paper helix) and uav2 (figure eight) in one domain, each with its own /clock:
    each matches its own offline simulation, so neither saw the other's topics."""
    from vtol_tracking.launcher import stop_processes

    from .harness import start_matched

    c = Collector(namespaces=('/uav1', '/uav2'))
    cfgs = {'/uav1': CONFIG / 'paper.yaml', '/uav2': CONFIG / 'figure_eight.yaml'}
    procs = {}
    duration = 3.0
    try:
        for ns, cfg in cfgs.items():
            for name, p in start_matched(
                c, cfg, ros_env, tmp_path, ns, 'lockstep', duration
            ).items():
                procs[f'{ns}/{name}'] = p
        sims = [p for n, p in procs.items() if n.endswith('simulator')]
        c.spin_until(lambda: all(s.poll() is not None for s in sims), 240.0)
        for ns in cfgs:
            c.wait_for_end(int(duration * 1e9), ns)
    finally:
        codes = stop_processes(procs)
    for name, code in codes.items():
        assert code == 0, f'{name}: {code}\n{procs[name].log_tail(30)}'
    for ns, cfg in cfgs.items():
        trace = simulate(load_scenario(cfg), duration=duration)
        errors = c.errors(ns)
        for t in (1.0, 3.0):
            assert value_at(errors, t) == pytest.approx(
                float(np.linalg.norm(trace.e[trace.at(t)])), rel=0.02
            ), (ns, t)
        w = c.wrenches(ns)
        assert max(w) == int(duration * 1e9)
    c.close()
