"""trajectory_generator: one stamp per tick on all five topics, a fixed grid, the latched path,
and the ~/start and ~/hold services."""

from __future__ import annotations

import math

import pytest

from vtol_tracking.launcher import node_command, start_node, stop_processes
from vtol_tracking.ros import cdr, topics

from .harness import CONFIG, Collector


def _grid(config) -> tuple[int, int]:
    """(reference period, lookahead) of a config file, in ns."""
    import yaml

    v = yaml.safe_load(config.read_text())['/**']['ros__parameters']
    return round(1e9 / v['reference_rate']), round(v['lookahead'] * 1e9)


TOPICS = {
    'pose': 'PoseStamped',
    'twist': 'TwistStamped',
    'accel': 'AccelStamped',
    'jerk': 'Vector3Stamped',
    'snap': 'Vector3Stamped',
}


class RefListener:
    def __init__(self, c: Collector):
        import geometry_msgs.msg as g
        from nav_msgs.msg import Path

        self.c = c
        self.got = {t: {} for t in TOPICS}
        for t, typ in TOPICS.items():
            c.node.create_subscription(
                getattr(g, typ),
                f'reference/{t}',
                self._cb(t),
                topics.REFERENCE.profile(),
                raw=True,
            )
        self.path = []
        c.node.create_subscription(
            Path, 'reference/path', self.path.append, topics.LATCHED.profile()
        )
        self.clients = {}

    def _cb(self, topic):
        def cb(buf):
            ns, vals = (
                cdr.unpack_pose_stamped(buf)
                if topic == 'pose'
                else cdr.unpack_vector3_stamped(buf)
            )
            self.got[topic][ns] = vals

        return cb

    def call(self, srv: str) -> tuple:
        from std_srvs.srv import Trigger

        if srv not in self.clients:
            self.clients[srv] = self.c.node.create_client(Trigger, f'/trajectory_generator/{srv}')
        # a second start or hold answers "already ...": never re-send
        r = self.c.call(self.clients[srv], Trigger.Request(), idempotent=False)
        return r.success, r.message


def test_sim_time_ticks_follow_clock_with_identical_stamps(ros_env, in_process_ros, tmp_path):
    from rosgraph_msgs.msg import Clock

    period, lookahead = _grid(CONFIG / 'paper.yaml')

    proc = start_node(
        'trajectory_generator',
        node_command('trajectory_generator', CONFIG / 'paper.yaml'),
        ros_env,
        tmp_path,
    )
    c = Collector(topics=())
    try:
        refs = RefListener(c)
        pub = c.node.create_publisher(Clock, '/clock', topics.CLOCK.qos.profile())
        assert c.spin_until(
            lambda: all(refs.got.values()) and refs.path, 30.0
        )  # t = 0 on every topic, before /clock
        assert c.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0)
        assert sorted(refs.got['pose']) == [0]  # nothing ahead of /clock but t = 0
        for k in range(0, 51):  # 0.1 s of a 500 Hz simulator's /clock
            m = Clock()
            m.clock.sec, m.clock.nanosec = divmod(k * 2_000_000, 1_000_000_000)
            pub.publish(m)
            c.spin(0.005)
        last = (100_000_000 + lookahead) // period * period  # the grid's last within the preview
        assert c.spin_until(
            lambda: all(max(d, default=-1) >= last for d in refs.got.values()), 10.0
        )  # 0.1 s + lookahead, on every topic
    finally:
        c.close()
        codes = stop_processes({'t': proc})
    assert codes['t'] == 0, proc.log_tail()
    stamps = {t: set(d) for t, d in refs.got.items()}
    assert all(s == stamps['pose'] for s in stamps.values())  # one stamp per tick on all topics
    grid = sorted(stamps['pose'])
    assert grid[0] == 0 and all(b - a == period for a, b in zip(grid, grid[1:]))  # k / rate
    assert grid[-1] == last  # never beyond the preview
    from vtol_tracking.core.trajectory import from_spec

    helix = from_spec({'type': 'helix'})
    for ns in grid[::2]:
        r = helix.sample(ns * 1e-9)
        assert refs.got['pose'][ns][:3] == pytest.approx(tuple(r.p), abs=1e-12)
        assert refs.got['twist'][ns] == pytest.approx(tuple(r.v), abs=1e-12)
        assert refs.got['snap'][ns] == pytest.approx(tuple(r.s), abs=1e-12)
    path = refs.path[-1]
    assert path.header.frame_id == 'world' and len(path.poses) == 500
    assert path.poses[-1].header.stamp.sec == 62  # one period of the helix: 2 pi / 0.1 s


def test_wall_clock_hold_and_start(ros_env, in_process_ros, tmp_path):
    # mocap.yaml: no sim time, autostart false (held at p_d(0) until ~/start)
    proc = start_node(
        'trajectory_generator',
        node_command('trajectory_generator', CONFIG / 'mocap.yaml', use_sim_time=False),
        ros_env,
        tmp_path,
    )
    c = Collector(topics=())
    try:
        refs = RefListener(c)
        assert c.spin_until(lambda: len(refs.got['pose']) > 50, 30.0)
        held = [refs.got['pose'][k][:3] for k in sorted(refs.got['pose'])[-20:]]
        assert all(p == pytest.approx((0.0, 0.0, 1.2)) for p in held)  # the crossing point
        assert all(v == (0.0, 0.0, 0.0) for v in list(refs.got['twist'].values())[-20:])
        ok, msg = refs.call('start')
        assert ok, msg
        n0 = len(refs.got['pose'])
        assert c.spin_until(lambda: len(refs.got['pose']) > n0 + 100, 30.0)
        moving = [refs.got['twist'][k] for k in sorted(refs.got['twist'])[-10:]]
        assert all(math.hypot(*v[:2]) > 0.1 for v in moving)  # ~0.3 m/s along the eight
        assert refs.call('start') == (False, 'already running')
        ok, msg = refs.call('hold')
        assert ok and 'holding' in msg, msg
        n1 = len(refs.got['pose'])
        assert c.spin_until(lambda: len(refs.got['pose']) > n1 + 50, 30.0)
        last = [refs.got['pose'][k][:3] for k in sorted(refs.got['pose'])[-10:]]
        assert all(p == last[0] for p in last)
        assert refs.call('hold')[0] is False
        grid = sorted(refs.got['pose'])
        assert all(ns % _grid(CONFIG / 'mocap.yaml')[0] == 0 for ns in grid)  # the k / rate grid
    finally:
        c.close()
        codes = stop_processes({'t': proc})
    assert codes['t'] == 0, proc.log_tail()
