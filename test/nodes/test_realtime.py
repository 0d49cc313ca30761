"""Realtime mode: paced by the wall clock, latest wrench held. Only outcomes that hold on a
machine several times slower are asserted (the loop closes, the plant never runs ahead of the
wall clock, nothing rejected); the timing figures are bench/bench_ros.py's job."""

from __future__ import annotations

import numpy as np
import yaml

from .harness import CONFIG, Collector, run_lockstep

DURATION = 6.0


def _slow_machine_scenario(path):
    """mocap.yaml at 100 Hz, hovering, with px4_thrust_torque.yaml's gains (certified at
    100 Hz, h lambda_max = 0.90). With a pose latency of 40 ms (the p99 of a starved one-core
    run) the offline loop still converges: the test below. mocap.yaml's 250 Hz needs ~60 % of
    a slow core for the controller alone, and a controller that falls behind answers from its
    queue, a latency of up to its depth in periods."""
    doc = yaml.safe_load((CONFIG / 'mocap.yaml').read_text())
    p = doc['/**']['ros__parameters']
    p['gains']['k_omega'] = 2.0
    p['control_rate'] = p['imu_rate'] = p['reference_rate'] = 100.0
    p['trajectory'] = {'type': 'hover', 'position': [0.0, 0.0, 1.2]}
    p['initial']['position'] = [0.6, -0.6, 0.8]
    path.write_text(yaml.safe_dump(doc))
    return path


def _offline_errors(config, pose_latency):
    """|e| (m) over [0, DURATION] of the offline loop with a pose latency (s): the realtime
    loop's late wrenches act as such a delay."""
    from vtol_tracking.config import load_scenario
    from vtol_tracking.core.faults import FaultConfig
    from vtol_tracking.core.simulate import simulate

    trace = simulate(
        load_scenario(config), duration=DURATION, faults=FaultConfig(pose_latency=pose_latency)
    )
    return trace.t, np.linalg.norm(trace.e, axis=1)


def _assert_converging(t, e, what):
    """The shape asserted of every run: pulled in to below 0.6 of the start within the run,
    never above 1.5 of it, below 0.7 of it at the end (the observer's slow mode rings)."""
    first = e[0]
    assert e.min() < 0.6 * first, f'{what}: never below 0.6 of the start ({e.min():.3f})'
    assert e.max() < 1.5 * first, f'{what}: grew to {e.max():.3f} from {first:.3f}'
    tail = e[t >= t[-1] - 0.5]
    assert tail.max() < 0.7 * first, f'{what}: {tail.max():.3f} at the end, from {first:.3f}'


def test_offline_loop_tolerates_the_latency_a_slow_machine_adds(tmp_path):
    config = _slow_machine_scenario(tmp_path / 'realtime.yaml')
    for latency in (0.0, 0.02, 0.04):
        _assert_converging(*_offline_errors(config, latency), f'pose latency {latency} s')
    # and the margin is finite: the shape assertion does fail on a loop that diverges
    t, e = _offline_errors(config, 0.08)
    assert e.max() > 1.5 * e[0]


def test_realtime_mode_tracks(ros_env, in_process_ros, tmp_path):
    config = _slow_machine_scenario(tmp_path / 'realtime.yaml')
    c = Collector(topics=('controller/position_error', 'controller/status', 'simulator/status'))
    try:
        rc, procs = run_lockstep(
            config,
            ros_env,
            tmp_path,
            DURATION,
            c,
            mode='realtime',
            extra={
                'trajectory_generator': {'autostart': True},
                'controller': {'autostart': True},
            },
        )
        assert rc == 0, procs['simulator'].log_tail()
        errors = c.errors()
        assert errors, 'no controller/position_error received'
        stamps = sorted(errors)
        t = np.array(stamps) * 1e-9
        e = np.array([errors[s] for s in stamps])
        assert e[0] > 0.5 and t[0] < 0.1, (t[0], e[0])
        # controller/* every diagnostics_decimation steps: the last sample near the end
        assert t[-1] >= DURATION - 0.3, t[-1]
        _assert_converging(t, e, 'the realtime loop')
        sim = c.status(topic='simulator/status')
        # paced by the wall clock: a slow machine only makes it slower, never faster
        assert float(sim['realtime_factor']) <= 1.02, sim
        assert int(sim['steps']) == round(DURATION * 100.0), sim
        st = c.status()
        assert st['law_errors'] == '0' and st['rejected_nonfinite'] == '0', st
        log = procs['simulator'].log_text()
        assert 'stop_time reached' in log and 'latency p50' in log
        print(log.strip().splitlines()[-1])  # the figures, recorded (-s shows them)
    finally:
        c.close()
