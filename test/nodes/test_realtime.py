"""Realtime mode: paced by the wall clock, latest wrench held. Only outcomes that hold on a
machine several times slower are asserted (the loop closes, the plant never runs ahead of the
wall clock, nothing rejected); the timing figures are bench/bench_ros.py's job."""

from __future__ import annotations

import re

import numpy as np
import pytest

from .harness import Collector, light_realtime_config, run_lockstep

# the closed loop on the wall clock runs alone (conftest); the offline test may share
DURATION = 6.0


def _offline_errors(config, pose_latency):
    """|e| (m) over [0, DURATION] of the offline loop with a pose latency (s): the realtime
    loop's late wrenches act as such a delay. With a pose latency of 40 ms (the p99 of a
    starved one-core run) it still converges: the test below."""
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
    config = light_realtime_config(tmp_path / 'realtime.yaml')
    for latency in (0.0, 0.02, 0.04):
        _assert_converging(*_offline_errors(config, latency), f'pose latency {latency} s')
    # and the margin is finite: the shape assertion does fail on a loop that diverges
    t, e = _offline_errors(config, 0.08)
    assert e.max() > 1.5 * e[0]


@pytest.mark.wallclock
def test_realtime_mode_tracks(ros_env, in_process_ros, tmp_path):
    config = light_realtime_config(tmp_path / 'realtime.yaml')
    c = Collector(topics=('controller/position_error', 'controller/status'))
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
        st = c.status()
        assert st['law_errors'] == '0' and st['rejected_nonfinite'] == '0', st
        # the simulator's last word: every step taken, never ahead of the wall clock (a slow
        # machine only makes it slower)
        log = procs['simulator'].log_text()
        m = re.search(
            r'stop_time reached: t = ([0-9.]+) s after (\d+) steps, ([0-9.]+)x real', log
        )
        assert m, log[-2000:]
        assert int(m[2]) == round(DURATION * 100.0) and float(m[1]) == DURATION, m[0]
        assert float(m[3]) <= 1.02, m[0]
        assert 'latency p50' in log
        print(log.strip().splitlines()[-1])  # the figures, recorded (-s shows them)
    finally:
        c.close()
