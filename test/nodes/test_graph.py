"""What the running nodes subscribe to and publish, read from the ROS graph."""

from __future__ import annotations

import re
import time

import pytest

from vtol_tracking.launcher import start_vehicle, stop_processes

from .harness import CONFIG, Collector

VELOCITY_TYPES = re.compile(
    r'Twist|Odometry|AccelWithCovariance|Velocity|MultiDOFJointTrajectory|JointState',
    re.IGNORECASE,
)
VELOCITY_NAMES = re.compile(r'velocity|twist|odom', re.IGNORECASE)


def _wait_graph(node, getter, name, ns, want, timeout=30.0):
    end = time.monotonic() + timeout
    got = []
    while time.monotonic() < end:
        try:
            got = getter(name, ns)
        except Exception:  # node not discovered yet
            got = []
        if want <= {t for t, _ in got}:
            return got
        time.sleep(0.1)
    pytest.fail(f'{ns}/{name}: expected {sorted(want)} in the graph, got {got}')


@pytest.fixture(scope='module', params=['velocity_free', 'geometric'])
def running(request, tmp_path_factory):
    """The three nodes of namespace /uav7, realtime (light on CPU), shared by the module's tests
    (which only read the graph) and stopped after them: once with the paper's law, once with
    ``controller_type: geometric`` (which differentiates the pose)."""
    from vtol_tracking.ros.domain import reserve_domain

    kind = request.param
    with reserve_domain() as lease, pytest.MonkeyPatch.context() as mp:
        env = lease.env()
        for k, v in env.items():  # the test process's own node (the Collector) too
            if k.startswith('ROS_') or k.startswith('FASTRTPS_'):
                mp.setenv(k, v)
        mp.delenv('ROS_LOCALHOST_ONLY', raising=False)
        procs = start_vehicle(
            CONFIG / 'paper.yaml',
            env,
            tmp_path_factory.mktemp(f'graph_{kind}'),
            '/uav7',
            'realtime',
            600.0,
            {'controller': {'controller_type': kind}},
        )
        c = Collector(namespaces=('/uav7',), topics=('cmd/wrench',))
        try:
            assert c.spin_until(lambda: len(c.wrenches('/uav7')) > 50, 60.0), procs[
                'simulator'
            ].log_tail()
            c.controller_type, c.procs = kind, procs
            yield c
        finally:
            c.close()
            codes = stop_processes(procs)
            assert all(v == 0 for v in codes.values()), codes


def test_controller_subscribes_to_no_linear_velocity(running):
    """Both controller types (issue 8: the geometric mode differentiates the pose through the
    node) read pose, imu and the reference, and no velocity, though the simulator offers its
    true one on ground_truth/odom."""
    node = running.node
    # the parameter took effect: the node says which law it flies, and it is flying
    log = running.procs['controller'].log_text()
    assert f'{running.controller_type} realtime control' in log, log[-2000:]
    n = len(running.wrenches('/uav7'))
    assert running.spin_until(lambda: len(running.wrenches('/uav7')) > n + 50, 30.0)
    assert node.count_publishers('/uav7/ground_truth/odom') >= 1  # a velocity there to take
    subs = _wait_graph(
        node,
        node.get_subscriber_names_and_types_by_node,
        'controller',
        '/uav7',
        {'/uav7/pose', '/uav7/imu', '/uav7/reference/pose'},
    )
    topics = {t: types for t, types in subs}
    for topic, types in topics.items():
        assert not VELOCITY_NAMES.search(topic), f'controller subscribes to {topic}'
        for typ in types:
            assert not VELOCITY_TYPES.search(typ), (
                f'controller subscribes to {topic} of type {typ}'
            )
    expected = {
        '/uav7/pose': 'geometry_msgs/msg/PoseStamped',
        '/uav7/imu': 'sensor_msgs/msg/Imu',
        '/uav7/reference/pose': 'geometry_msgs/msg/PoseStamped',
        '/uav7/reference/accel': 'geometry_msgs/msg/AccelStamped',
        '/uav7/reference/jerk': 'geometry_msgs/msg/Vector3Stamped',
        '/uav7/reference/snap': 'geometry_msgs/msg/Vector3Stamped',
    }
    for topic, typ in expected.items():
        assert topics.get(topic) == [typ], (topic, topics.get(topic))
    # the rest is ROS plumbing: sim time (remapped per vehicle) and parameter events
    assert set(topics) - set(expected) <= {'/uav7/clock', '/parameter_events'}, sorted(topics)
    assert '/uav7/reference/twist' not in topics and '/uav7/ground_truth/odom' not in topics


def test_topics_types_and_namespaces(running):
    node = running.node
    pubs = dict(
        _wait_graph(
            node,
            node.get_publisher_names_and_types_by_node,
            'controller',
            '/uav7',
            {'/uav7/cmd/wrench'},
        )
    )
    assert pubs['/uav7/cmd/wrench'] == ['geometry_msgs/msg/WrenchStamped']
    for t, typ in (
        ('velocity_estimate', 'TwistStamped'),
        ('attitude_setpoint', 'QuaternionStamped'),
        ('angular_velocity_setpoint', 'Vector3Stamped'),
        ('position_error', 'Vector3Stamped'),
    ):
        assert pubs[f'/uav7/controller/{t}'] == [f'geometry_msgs/msg/{typ}']
    assert pubs['/uav7/controller/status'] == ['diagnostic_msgs/msg/DiagnosticArray']
    sim = dict(
        _wait_graph(
            node,
            node.get_publisher_names_and_types_by_node,
            'simulator',
            '/uav7',
            {'/uav7/pose', '/uav7/imu', '/uav7/ground_truth/odom', '/uav7/clock'},
        )
    )
    assert sim['/uav7/ground_truth/odom'] == ['nav_msgs/msg/Odometry']
    assert sim['/uav7/clock'] == ['rosgraph_msgs/msg/Clock']  # /clock remapped per vehicle
    traj = dict(
        _wait_graph(
            node,
            node.get_publisher_names_and_types_by_node,
            'trajectory_generator',
            '/uav7',
            {'/uav7/reference/pose', '/uav7/reference/path'},
        )
    )
    for t, typ in (
        ('pose', 'PoseStamped'),
        ('twist', 'TwistStamped'),
        ('accel', 'AccelStamped'),
        ('jerk', 'Vector3Stamped'),
        ('snap', 'Vector3Stamped'),
    ):
        assert traj[f'/uav7/reference/{t}'] == [f'geometry_msgs/msg/{typ}']
    assert traj['/uav7/reference/path'] == ['nav_msgs/msg/Path']
    srvs = dict(
        _wait_graph(
            node,
            node.get_service_names_and_types_by_node,
            'trajectory_generator',
            '/uav7',
            {'/uav7/trajectory_generator/start', '/uav7/trajectory_generator/hold'},
        )
    )
    assert srvs['/uav7/trajectory_generator/hold'] == ['std_srvs/srv/Trigger']


def test_pose_and_imu_subscriptions_match_best_effort_and_reliable_publishers(running):
    from rclpy.qos import ReliabilityPolicy

    node = running.node
    _wait_graph(
        node, node.get_subscriber_names_and_types_by_node, 'controller', '/uav7', {'/uav7/pose'}
    )
    for topic in ('/uav7/pose', '/uav7/imu'):
        infos = [
            i for i in node.get_subscriptions_info_by_topic(topic) if i.node_name == 'controller'
        ]
        assert infos and all(
            i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos
        ), topic
