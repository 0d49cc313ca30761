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


class _StillVehicle:
    """The simulator's part for a vehicle standing still at P (REP-103): /clock, imu and pose at
    one stamp, one pose at a time as lockstep does; p_d = P - e from controller/position_error."""

    P = (-2.0, -5.0, 1.0)

    def __init__(self, c: Collector):
        from geometry_msgs.msg import PoseStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Imu

        from vtol_tracking.ros import topics

        n = c.node
        self.c = c
        self.p_clock = n.create_publisher(Clock, '/clock', topics.CLOCK.qos.profile())
        self.p_imu = n.create_publisher(Imu, 'imu', topics.POSE.qos.profile())
        self.p_pose = n.create_publisher(PoseStamped, 'pose', topics.POSE.qos.profile())
        self.k_clock, self.k_imu = cdr.ClockPacker(), cdr.ImuPacker('base_link')
        self.k_pose = cdr.StampedPacker('world', 7)

    def matched(self) -> bool:
        return bool(
            self.p_pose.get_subscription_count()
            and self.p_imu.get_subscription_count()
            and self.p_clock.get_subscription_count()
            and all(s.get_publisher_count() for s in self.c.subs.values())
        )

    def step(self, ns: int) -> None:
        """Send the stamp, and re-send it (best effort) until its cmd/wrench is back."""
        out = self.c.data[('', 'cmd/wrench')]
        for _ in range(30):
            self.p_clock.publish(self.k_clock.pack(ns))
            self.p_imu.publish(self.k_imu.pack(ns, (0.0, 0.0, 0.0, 1.0), (0.0,) * 3, (0, 0, 9.8)))
            self.p_pose.publish(self.k_pose.pack(ns, *self.P, 0.0, 0.0, 0.0, 1.0))
            if self.c.spin_until(lambda: out and cdr.header(out[-1])[0] >= ns, 1.0):
                return
        raise AssertionError(f'no cmd/wrench for the pose at {ns * 1e-9:.3f} s')

    def references(self) -> dict:
        """stamp ns -> p_d (REP-103) the controller used: P - e."""
        out = {}
        for b in self.c.data[('', 'controller/position_error')]:
            t, e = cdr.unpack_vector3_stamped(b)
            out[t] = np.subtract(self.P, e)
        return out


def test_internal_reference_waits_for_start_then_runs_and_holds_as_the_generator(
    ros_env, in_process_ros, tmp_path
):
    """reference_source: internal with autostart false: the controller's ~/start and ~/hold
    keep the generator's semantics (test_trajectory_generator.py): p_d(0) held until ~/start,
    the trajectory from its start at the next pose stamp, ~/hold freezes p_d where it is,
    ~/start resumes from there; a second start or hold is refused."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from std_srvs.srv import Trigger

    from vtol_tracking.launcher import node_command, start_node, stop_processes

    MS = 1_000_000
    period = 2 * MS  # paper.yaml's control_rate: 500 Hz
    params = {'reference_source': 'internal', 'autostart': False, 'diagnostics_decimation': 1}
    proc = start_node(
        'controller',
        node_command('controller', CONFIG / 'paper.yaml', params=params),
        ros_env,
        tmp_path,
    )
    c = Collector(topics=('cmd/wrench', 'controller/position_error'))
    try:
        change = c.node.create_client(ChangeState, '/controller/change_state')
        for tid in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
            req = ChangeState.Request(transition=Transition(id=tid))
            assert c.call(change, req, idempotent=False).success, proc.log_tail()
        vehicle = _StillVehicle(c)
        assert c.spin_until(vehicle.matched, 60.0), proc.log_tail()
        clients = {s: c.node.create_client(Trigger, f'/controller/{s}') for s in ('start', 'hold')}

        def call(srv):
            r = c.call(clients[srv], Trigger.Request(), idempotent=False)  # never twice
            return r.success, r.message

        k = 0

        def fly(n):
            nonlocal k
            for _ in range(n):
                vehicle.step(k * period)
                k += 1
            return (k - 1) * period  # the last stamp sent

        fly(100)  # 0 .. 0.198 s: not started
        ok, msg = call('start')
        t_start = k * period  # the next pose stamp on the grid
        assert ok and msg.startswith(f'running from stamp {t_start * 1e-9:.3f} s'), msg
        assert call('start') == (False, 'already running')
        fly(150)
        ok, msg = call('hold')
        t_hold = k * period
        assert ok and msg.startswith(f'holding from stamp {t_hold * 1e-9:.3f} s'), msg
        assert call('hold')[0] is False
        fly(100)
        ok, msg = call('start')
        t_resume = k * period
        held = (t_hold - t_start) * 1e-9  # trajectory time where it stood
        assert ok and f'at trajectory time {held:.3f} s' in msg, msg
        t_end = fly(50)
        errs = c.data[('', 'controller/position_error')]  # its last one, after the wrench
        assert c.spin_until(lambda: errs and cdr.header(errs[-1])[0] >= t_end, 10.0)
        refs = vehicle.references()
    finally:
        c.close()
        codes = stop_processes({'controller': proc})
    assert codes['controller'] == 0, proc.log_tail()

    trajectory = load_scenario(CONFIG / 'paper.yaml').make_trajectory()

    def p_d(traj_t):
        return trajectory.sample(traj_t).p

    stamps = sorted(refs)
    assert stamps[0] <= 10 * period and stamps[-1] == t_end, (stamps[0], stamps[-1])
    phases = {
        'before start': [s for s in stamps if s < t_start],
        'running': [s for s in stamps if t_start <= s < t_hold],
        'held': [s for s in stamps if t_hold <= s < t_resume],
        'resumed': [s for s in stamps if s >= t_resume],
    }
    assert [len(v) for v in phases.values()] >= [80, 140, 90, 45], {
        n: len(v) for n, v in phases.items()
    }
    for s in phases['before start']:  # p_d(0), the start point
        np.testing.assert_allclose(refs[s], p_d(0.0), rtol=0, atol=1e-9, err_msg=str(s))
    for s in phases['running']:  # from trajectory time 0 at t_start
        np.testing.assert_allclose(refs[s], p_d((s - t_start) * 1e-9), rtol=0, atol=1e-9)
    for s in phases['held']:
        np.testing.assert_allclose(refs[s], p_d(held), rtol=0, atol=1e-9, err_msg=str(s))
    for s in phases['resumed']:  # on from where it was held
        np.testing.assert_allclose(
            refs[s], p_d(held + (s - t_resume) * 1e-9), rtol=0, atol=1e-9, err_msg=str(s)
        )
    # it did move: 0.3 s along the helix at about 1.4 m/s
    assert np.linalg.norm(p_d(held) - p_d(0.0)) > 0.3
