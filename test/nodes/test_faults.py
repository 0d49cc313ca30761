"""Fault injection: bad inputs are rejected, not propagated; lockstep never hangs."""

from __future__ import annotations

import math

import pytest

from vtol_tracking.launcher import node_command, start_node, stop_processes
from vtol_tracking.ros import cdr, topics

from .harness import CONFIG, Collector


class FakeSensors:
    """The test process in the simulator's place: publishes pose and imu, reads cmd/wrench
    (the latest per stamp) and cmd/attitude_target (every copy per stamp, as CDR bytes)."""

    def __init__(self, collector: Collector):
        from geometry_msgs.msg import PoseStamped, WrenchStamped
        from sensor_msgs.msg import Imu

        self.c = collector
        n = collector.node
        self.p_pose = n.create_publisher(PoseStamped, 'pose', topics.POSE.qos.profile())
        self.p_imu = n.create_publisher(Imu, 'imu', topics.POSE.qos.profile())
        from rosgraph_msgs.msg import Clock

        self.p_clock = n.create_publisher(Clock, '/clock', topics.CLOCK.qos.profile())
        self.k_clock = cdr.ClockPacker()
        self.k_pose = cdr.StampedPacker('world', 7)
        self.k_imu = cdr.ImuPacker('base_link')
        self.wrench = {}
        n.create_subscription(
            WrenchStamped,
            'cmd/wrench',
            lambda b: self.wrench.__setitem__(*cdr.unpack_wrench_stamped(b)),
            topics.STREAM.profile(),
            raw=True,
        )
        self.targets = {}
        n.create_subscription(
            Imu,
            'cmd/attitude_target',
            lambda b: self.targets.setdefault(cdr.header(b)[0], []).append(bytes(b)),
            topics.STREAM.profile(),
            raw=True,
        )

    def send(
        self,
        ns: int,
        pose=(-2.0, -5.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        gyro=(0.0, 0.0, 0.0),
        imu: bool = True,
    ) -> None:
        if imu:
            self.p_imu.publish(self.k_imu.pack(ns, pose[3:], gyro, (0.0, 0.0, 9.8)))
        self.p_pose.publish(self.k_pose.pack(ns, *pose))
        self.p_clock.publish(self.k_clock.pack(ns))  # the trajectory generator follows /clock

    def answered(self, ns: int, timeout: float = 10.0, resend=None) -> bool:
        """Wait for the wrench stamped ns, re-sending the sample as the lockstep simulator does."""
        for _ in range(int(timeout / 0.2)):
            if self.c.spin_until(lambda: ns in self.wrench, 0.2):
                return True
            if resend:
                resend()
        return ns in self.wrench


@pytest.fixture
def controller_alone(ros_env, in_process_ros, tmp_path):
    """controller + trajectory_generator (lockstep, sim time); the test plays the simulator.
    The reference is sampled on the pose grid (500 Hz), so no step extrapolates it."""
    procs = {
        n: start_node(
            n,
            node_command(
                n,
                CONFIG / 'paper.yaml',
                params={
                    'reference_rate': 500.0,
                    **({'lookahead': 0.05} if n[0] == 't' else {'publish_attitude_target': True}),
                },
            ),
            ros_env,
            tmp_path,
        )
        for n in ('trajectory_generator', 'controller')
    }
    c = Collector(topics=('controller/status',))
    fake = FakeSensors(c)
    assert c.spin_until(
        lambda: (
            fake.p_pose.get_subscription_count()
            and fake.p_imu.get_subscription_count()
            and fake.p_clock.get_subscription_count() >= 2  # controller, trajectory_generator
            and c.node.count_publishers('reference/snap')
        ),
        30.0,
    )
    try:
        yield fake
    finally:
        c.close()
        codes = stop_processes(procs)
        assert all(v == 0 for v in codes.values()), {n: procs[n].log_tail() for n in codes}


def test_nan_pose_is_rejected_and_backward_stamps_ignored(controller_alone):
    fake = controller_alone
    ms = 1_000_000
    assert fake.answered(0, resend=lambda: fake.send(0))
    nan = float('nan')
    fake.send(2 * ms, pose=(nan, -5.0, 1.0, 0.0, 0.0, 0.0, 1.0))  # NaN position
    fake.send(4 * ms, pose=(-2.0, -5.0, 1.0, 0.0, 0.0, 0.0, 0.0))  # zero quaternion
    fake.send(
        6 * ms, pose=(-2.0, -5.0, 1.0, 0.0, 0.0, 0.0, 1.0), gyro=(math.inf, 0.0, 0.0)
    )  # bad gyro
    fake.send(8 * ms)
    assert fake.answered(8 * ms)
    fake.send(7 * ms)  # backwards: ignored
    fake.send(10 * ms)
    assert fake.answered(10 * ms)
    fake.c.spin_until(lambda: len(fake.wrench) >= 6, 5.0)
    # lockstep answers every new stamp: 2 ms (NaN) and 4 ms (degenerate) got the thrust of 0
    # held, with the torque that holds the law's attitude goal of 0 (the vehicle still, the
    # gyro zero: the same for both); 6 ms waited for an imu sample at or after its stamp (its
    # own was dropped) and was computed with the last good gyro (4 ms); 7 ms got nothing
    assert sorted(fake.wrench) == [0, 2 * ms, 4 * ms, 6 * ms, 8 * ms, 10 * ms]
    assert fake.wrench[2 * ms] == fake.wrench[4 * ms]
    assert fake.wrench[2 * ms][:3] == fake.wrench[0][:3]
    for vals in fake.wrench.values():
        assert all(math.isfinite(v) for v in vals)
    assert fake.c.spin_until(lambda: fake.c.status().get('rejected_stale') == '1', 5.0), (
        fake.c.status()
    )
    st = fake.c.status()
    assert st['rejected_nonfinite'] == '1' and st['rejected_quaternion'] == '1', st
    assert st['rejected_imu'] == '1' and st['mode'] == 'TRACKING', st


def test_simulator_stops_when_no_wrench_answers_in_lockstep(ros_env, in_process_ros, tmp_path):
    """A controller that matches but never answers: the simulator reports it and exits 3."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from sensor_msgs.msg import Imu

    c = Collector(topics=())
    n = c.node
    n.create_subscription(PoseStamped, 'pose', lambda m: None, topics.SENSOR_IN.profile())
    n.create_subscription(Imu, 'imu', lambda m: None, topics.SENSOR_IN.profile())
    mute = n.create_publisher(WrenchStamped, 'cmd/wrench', topics.STREAM.profile())
    argv = node_command(
        'simulator',
        CONFIG / 'paper.yaml',
        params={'wrench_timeout': 1.0, 'wait_for_reference': False, 'start_timeout': 30.0},
    )
    sim = start_node('simulator', argv, ros_env, tmp_path)
    try:
        assert c.spin_until(lambda: sim.poll() is not None, 60.0)
    finally:
        stop_processes({'simulator': sim})
        c.close()
        del mute
    assert sim.poll() == 3
    log = sim.log_text()
    assert 'no cmd/wrench answered the pose at t = 0.000000 s' in log
    assert 'Traceback' not in log


def test_simulator_rejects_a_nan_wrench_and_keeps_its_state_finite(
    ros_env, in_process_ros, tmp_path
):
    """The test answers each pose; one answer is NaN. The plant holds the last input instead."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from sensor_msgs.msg import Imu

    c = Collector(topics=())
    n = c.node
    k_w = cdr.StampedPacker('base_link', 6)
    pub = n.create_publisher(WrenchStamped, 'cmd/wrench', topics.STREAM.profile())
    poses = []

    def on_pose(buf):
        ns, vals = cdr.unpack_pose_stamped(buf)
        if poses and poses[-1][0] == ns:
            return
        poses.append((ns, vals))
        T = float('nan') if len(poses) == 3 else 29.4
        pub.publish(k_w.pack(ns, 0.0, 0.0, T, 0.0, 0.0, 0.0))

    n.create_subscription(PoseStamped, 'pose', on_pose, topics.SENSOR_IN.profile(), raw=True)
    n.create_subscription(Imu, 'imu', lambda m: None, topics.SENSOR_IN.profile())
    argv = node_command(
        'simulator',
        CONFIG / 'paper.yaml',
        params={'stop_time': 0.05, 'wait_for_reference': False, 'wrench_timeout': 10.0},
    )
    sim = start_node('simulator', argv, ros_env, tmp_path)
    try:
        assert c.spin_until(lambda: sim.poll() is not None, 60.0), sim.log_tail()
    finally:
        stop_processes({'simulator': sim})
        c.close()
    assert sim.poll() == 0, sim.log_tail()
    assert len(poses) == 26 and poses[-1][0] == 50_000_000
    for _, vals in poses:
        assert all(math.isfinite(v) for v in vals)
    assert 'rejected a non-finite wrench at stamp 0.004000 s' in sim.log_text()


def test_a_resent_pose_gets_the_same_wrench_and_attitude_target_again(controller_alone):
    """A lockstep resend is answered again on every output a chain may wait on: the wrench,
    and the attitude target that a bridge flies (a first target lost in discovery would
    otherwise stall the bridge's loop for good)."""
    fake = controller_alone
    assert fake.answered(0, resend=lambda: fake.send(0))
    assert fake.c.spin_until(lambda: fake.targets.get(0), 5.0)
    first, sent = fake.wrench.pop(0), len(fake.targets[0])
    fake.send(0)  # the lockstep simulator re-publishes an unanswered sample: same stamp
    assert fake.answered(0)
    assert fake.wrench[0] == first
    assert fake.c.spin_until(lambda: len(fake.targets[0]) > sent, 5.0)
    assert all(b == fake.targets[0][0] for b in fake.targets[0])  # the same answer
    assert fake.c.spin_until(lambda: fake.c.status().get('resent') not in (None, '0'), 5.0)


def test_a_pose_without_its_imu_sample_is_stepped_after_sync_timeout(controller_alone):
    fake = controller_alone
    assert fake.answered(0, resend=lambda: fake.send(0))
    fake.send(2_000_000, imu=False)  # no gyro for this stamp, ever
    # the controller waits for it (lockstep) up to sync_timeout (2 s), then uses the latest
    assert fake.answered(2_000_000, timeout=20.0)
    assert fake.c.spin_until(lambda: fake.c.status().get('sync_timeouts') == '1', 5.0), (
        fake.c.status()
    )


def test_an_accepted_gain_change_changes_the_commands_as_the_offline_law(controller_alone):
    """The node's torque after `ros2 param set gains.k_q` equals the offline law's with the
    new gain (and differs from the old gain's)."""
    import dataclasses

    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from vtol_tracking.config import load_scenario
    from vtol_tracking.core import frames
    from vtol_tracking.core.controller import VelocityFreeController

    fake = controller_alone
    ms = 1_000_000
    pose = (-2.0, -5.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    assert fake.answered(0, resend=lambda: fake.send(0, pose))
    for k in range(1, 4):
        fake.send(2 * k * ms, pose)
        assert fake.answered(2 * k * ms)
    events = []  # controller/parameters: latched at configure, published again on a change
    P = topics.CONTROLLER_PARAMETERS
    fake.c.node.create_subscription(P.msg_class(), P.name, events.append, P.qos.profile())

    def k_q(event):
        return next(p.value.double_value for p in event.new_parameters if p.name == 'gains.k_q')

    assert fake.c.spin_until(lambda: events and k_q(events[-1]) == 40.0, 10.0)
    client = fake.c.node.create_client(SetParameters, '/controller/set_parameters')
    req = SetParameters.Request(parameters=[Parameter('gains.k_q', value=60.0).to_parameter_msg()])
    assert fake.c.call(client, req).results[0].successful
    # what a bag records of the change, and `vtol-tracking replay` applies at its stamp
    assert fake.c.spin_until(lambda: k_q(events[-1]) == 60.0, 10.0)
    fake.send(8 * ms, pose)
    assert fake.answered(8 * ms)

    scen = load_scenario(CONFIG / 'paper.yaml')
    traj = scen.make_trajectory()

    def offline(gains_after):
        law = VelocityFreeController(scen.gains, scen.vehicle)
        p, Q = frames.vec_ros_to_paper(pose[:3]), frames.quat_ros_to_paper(pose[3:])
        for k in range(5):
            if k == 4:
                law.set_gains(gains_after)
            t = 2 * k * 1e-3
            out = law.step(t, p, Q, (0.0, 0.0, 0.0), frames.reference_ros_to_paper(traj.sample(t)))
        _, tau, _ = scen.supervisor.limits.saturate(out.thrust, out.tau)  # the node's limits
        return frames.vec_paper_to_ros(tau)

    node_tau = fake.wrench[8 * ms][3:]
    new = offline(dataclasses.replace(scen.gains, k_q=60.0))
    old = offline(scen.gains)
    assert node_tau == pytest.approx(tuple(new), rel=1e-9, abs=1e-12)
    assert not node_tau == pytest.approx(tuple(old), rel=1e-6)
