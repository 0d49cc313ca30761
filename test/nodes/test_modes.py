"""The controller node's other modes, each flown in lockstep against its offline twin:
``controller_type: geometric``, ``angular_velocity_source: pose`` and
``reference_source: internal``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vtol_tracking.config import InitialState, load_scenario
from vtol_tracking.core.baselines import DifferentiatedGeometric
from vtol_tracking.core.estimation import AngularRateEstimator
from vtol_tracking.core.simulate import simulate
from vtol_tracking.ros import cdr

from .harness import CONFIG, Collector, run_lockstep, value_at


@pytest.fixture
def collector(in_process_ros):
    c = Collector()
    yield c
    c.close()


def test_the_geometric_baseline_flies_through_the_node_as_offline(ros_env, collector, tmp_path):
    cfg = CONFIG / 'paper.yaml'
    rc, _ = run_lockstep(
        cfg,
        ros_env,
        tmp_path,
        3.0,
        collector,
        extra={'controller': {'controller_type': 'geometric'}},
    )
    assert rc == 0
    scen = load_scenario(cfg)
    trace = simulate(
        scen, duration=3.0, controller=DifferentiatedGeometric(scen.gains, scen.vehicle)
    )
    errors = collector.errors()
    for t in (1.0, 3.0):
        offline = float(np.linalg.norm(trace.e[trace.at(t)]))
        assert value_at(errors, t) == pytest.approx(offline, rel=0.02), t


def test_pose_only_mode_subscribes_to_no_imu_and_flies_as_offline(ros_env, collector, tmp_path):
    # mocap_200hz.yaml: gains certified at 200 Hz for the pose source (docs: its header)
    cfg = CONFIG / 'mocap_200hz.yaml'
    graph = {}

    def imu_subscribers():
        graph['imu'] = collector.node.count_subscribers('imu')

    extra = {
        'controller': {'angular_velocity_source': 'pose', 'autostart': True},
        'trajectory_generator': {'autostart': True},
        'simulator': {'initial.position': [0.3, -0.3, 1.0], 'wait_for_imu': False},
    }
    rc, procs = run_lockstep(
        cfg, ros_env, tmp_path, 3.0, collector, extra=extra, on_running=imu_subscribers
    )
    assert rc == 0
    assert graph['imu'] == 0, 'the controller must not subscribe to imu in pose mode'
    scen = load_scenario(cfg)
    scen = dataclasses.replace(scen, initial=InitialState(position=(0.3, -0.3, 1.0)))
    trace = simulate(
        scen,
        duration=3.0,
        angular_velocity_source='pose',
        rate_estimator=AngularRateEstimator(scen_window(cfg)),
    )
    errors = collector.errors()
    t_last = max(errors) * 1e-9  # controller/* every diagnostics_decimation steps (8 Hz)
    assert t_last >= 2.85, t_last
    for t in (1.0, t_last):
        offline = float(np.linalg.norm(trace.e[trace.at(t)]))
        assert value_at(errors, t) == pytest.approx(offline, rel=0.05, abs=2e-3), t
    log = procs['controller'].log_text()
    assert 'omega from pose' in log


def scen_window(cfg) -> int:
    from vtol_tracking.config import parameters_from_yaml
    from vtol_tracking.core.estimation import DEFAULT_WINDOW

    return int(parameters_from_yaml(cfg).get('angular_velocity.window', DEFAULT_WINDOW))


def test_internal_and_topic_references_give_the_same_commands(ros_env, in_process_ros, tmp_path):
    """Reference samples on the pose stamps (reference_rate = control_rate): the controller's
    own trajectory evaluation and the generator's topics give bit-identical wrenches."""
    runs = []
    on_grid = {'reference_rate': 500.0}  # paper.yaml's control_rate
    for name, extra in (
        ('topics', {'controller': on_grid}),
        ('internal', {'controller': {**on_grid, 'reference_source': 'internal'}}),
    ):
        extra.update(trajectory_generator=on_grid, simulator=on_grid)
        c = Collector()
        try:
            rc, _ = run_lockstep(
                CONFIG / 'paper.yaml', ros_env, tmp_path / name, 1.0, c, extra=extra
            )
            assert rc == 0
            runs.append(c.wrenches())
        finally:
            c.close()
    a, b = runs
    common = sorted(set(a) & set(b))
    assert len(common) >= 450 and common[-1] == 1_000_000_000
    # v_hat differs (the topics estimate p_dot_d from samples); the commands do not
    diff = [
        t for t in common if cdr.unpack_wrench_stamped(a[t]) != cdr.unpack_wrench_stamped(b[t])
    ]
    assert not diff, f'{len(diff)} of {len(common)} wrenches differ, first at {diff[0] * 1e-9} s'
