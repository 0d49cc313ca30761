"""Realtime mode: paced by the wall clock, latest wrench held. Only outcomes are asserted
(tracking improves, nothing rejected); the timing figures are bench/bench_ros.py's job."""

from __future__ import annotations

import pytest

from .harness import CONFIG, Collector, run_lockstep, value_at


def test_realtime_mode_tracks(ros_env, in_process_ros, tmp_path):
    # mocap.yaml: gains certified at 250 Hz with a wide sampling margin (h lambda_max = 0.72),
    # so scheduling hiccups on a loaded CI machine cannot destabilize the loop
    c = Collector(
        topics=('controller/position_error', 'controller/status', 'simulator/status', 'cmd/wrench')
    )
    try:
        rc, procs = run_lockstep(
            CONFIG / 'mocap.yaml',
            ros_env,
            tmp_path,
            4.0,
            c,
            mode='realtime',
            extra={
                'simulator': {'initial.position': [0.6, -0.6, 0.8]},
                'trajectory_generator': {'autostart': True},
                'controller': {'autostart': True},
            },
        )
        assert rc == 0, procs['simulator'].log_tail()
        errors = c.errors()
        assert errors, 'no controller/position_error received'
        first = errors[min(errors)]
        assert first > 0.5
        # controller/* every diagnostics_decimation steps (10 Hz): the last sample near the end
        t_last = max(errors) * 1e-9
        assert t_last >= 3.85, t_last
        # Table-1-like k_p: slow but steady; a loaded 2-core machine measured 0.95 of the start,
        # where the margin of 0.9 failed (the wall-clock loop holds late wrenches)
        assert value_at(errors, t_last) < 0.97 * first
        # close to the offline loop (realtime holds a late wrench for a period now and then)
        import dataclasses

        import numpy as np

        from vtol_tracking.config import InitialState, load_scenario
        from vtol_tracking.core.simulate import simulate

        scen = load_scenario(CONFIG / 'mocap.yaml')
        scen = dataclasses.replace(scen, initial=InitialState(position=(0.6, -0.6, 0.8)))
        trace = simulate(scen, duration=4.0)
        offline = float(np.linalg.norm(trace.e[trace.at(t_last)]))
        assert value_at(errors, t_last) == pytest.approx(offline, rel=0.1)
        st = c.status()
        assert st['law_errors'] == '0' and st['rejected_nonfinite'] == '0', st
        assert 'stop_time reached' in procs['simulator'].log_text()
        assert 'latency p50' in procs['simulator'].log_text()
    finally:
        c.close()
