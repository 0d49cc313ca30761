"""/diagnostics read as the diagnostic aggregator reads it: names, hardware ids, levels, reasons.

The controller and the trajectory generator run as processes; the test plays the simulator
(pose, imu and /clock, as test_faults.py does) with the controller in realtime mode, so that a
pose stream that stops sends it to HOLD, then LAND, on its own timer; deactivated, its status is
STALE. A second test reads the simulator's diagnostics (a real simulator, namespaced). The
subscription is the aggregator's (diagnostic_aggregator: /diagnostics, reliable, volatile, keep
last 1000).
"""

from __future__ import annotations

import re
import time

import pytest

from vtol_tracking.launcher import node_command, start_node, start_vehicle, stop_processes
from vtol_tracking.ros import cdr, topics

from .harness import CONFIG, Collector, light_realtime_config

NODES = ('trajectory_generator', 'controller')
#: the controller's tasks (vtol_tracking/nodes/controller.py, StatusPublisher)
CONTROLLER_TASKS = {'mode', 'inputs', 'certificate', 'command'}
LEVELS = {b'\x00': 'OK', b'\x01': 'WARN', b'\x02': 'ERROR', b'\x03': 'STALE'}
NAME = re.compile(r'^(?P<node>[A-Za-z0-9_/]+): (?P<task>[A-Za-z0-9_ ]+)$')
MS = 1_000_000


class Aggregator:
    """Keeps every /diagnostics array with its arrival time (monotonic s)."""

    def __init__(self, collector: Collector):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.c = collector
        self.arrays = []
        profile = QoSProfile(
            depth=1000,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.sub = collector.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on, profile
        )

    def _on(self, msg) -> None:
        self.arrays.append((time.monotonic(), msg))

    def statuses(self, node: str = 'controller'):
        """(arrival, {task: DiagnosticStatus}) of each array that node published."""
        out = []
        for t, arr in self.arrays:
            tasks = {}
            for st in arr.status:
                m = NAME.match(st.name)
                if m and m['node'] == node:
                    tasks[m['task']] = st
            if tasks:
                out.append((t, tasks))
        return out

    def mode(self):
        """The latest 'controller: mode' status, or None."""
        return self.latest('controller', 'mode')

    def latest(self, node: str, task: str):
        """The latest '<node>: <task>' status, or None."""
        s = [tasks[task] for _, tasks in self.statuses(node) if task in tasks]
        return s[-1] if s else None


class Sensors:
    """The simulator's part: /clock, imu and pose at one stamp (clock first: realtime mode)."""

    def __init__(self, collector: Collector):
        from geometry_msgs.msg import PoseStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Imu

        n = collector.node
        self.p_clock = n.create_publisher(Clock, '/clock', topics.CLOCK.qos.profile())
        self.p_imu = n.create_publisher(Imu, 'imu', topics.POSE.qos.profile())
        self.p_pose = n.create_publisher(PoseStamped, 'pose', topics.POSE.qos.profile())
        self.k_clock = cdr.ClockPacker()
        self.k_imu = cdr.ImuPacker('base_link')
        self.k_pose = cdr.StampedPacker('world', 7)

    def send(self, ns: int, pose: bool = True) -> None:
        self.p_clock.publish(self.k_clock.pack(ns))
        self.p_imu.publish(self.k_imu.pack(ns, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0, 0, 9.8)))
        if pose:
            self.p_pose.publish(self.k_pose.pack(ns, -2.0, -5.0, 1.0, 0.0, 0.0, 0.0, 1.0))


@pytest.fixture
def controller_with_aggregator(ros_env, in_process_ros, tmp_path):
    """trajectory_generator + realtime controller on sim time; the test owns /clock."""
    params = {'trajectory_generator': {}, 'controller': {'mode': 'realtime'}}
    procs = {
        n: start_node(
            n, node_command(n, CONFIG / 'paper.yaml', params=params[n]), ros_env, tmp_path
        )
        for n in NODES
    }
    c = Collector(topics=())
    agg = Aggregator(c)
    sensors = Sensors(c)
    try:
        assert c.spin_until(
            lambda: (
                sensors.p_pose.get_subscription_count()
                and sensors.p_imu.get_subscription_count()
                and sensors.p_clock.get_subscription_count() >= 2
                and c.node.count_publishers('reference/snap')
                and agg.sub.get_publisher_count() >= 1
            ),
            60.0,
        ), {n: procs[n].log_tail() for n in procs}
        yield c, agg, sensors, procs
    finally:
        c.close()
        codes = stop_processes(procs)
        assert all(v == 0 for v in codes.values()), {n: procs[n].log_tail() for n in codes}


def _level(st) -> str:
    return LEVELS[bytes(st.level)]


def test_diagnostics_follow_the_mode_from_waiting_to_tracking_to_hold_land_and_stale(
    controller_with_aggregator,
):
    c, agg, sensors, procs = controller_with_aggregator

    def died() -> bool:  # fail at once, not at a timeout, when a node exits
        return any(p.poll() is not None for p in procs.values())

    def log():
        return [(_level(s), s.name, s.message) for _, a in agg.arrays[-3:] for s in a.status]

    # no pose yet: WAITING is a warning, with the reason
    assert c.spin_until(lambda: agg.mode() is not None or died(), 20.0), log()
    assert not died(), log()
    st = agg.mode()
    # the reason is the mode's last transition ('WAITING: activated' before any /clock)
    assert _level(st) == 'WARN' and re.match(r'WAITING: \S', st.message), st.message

    # the commands, by stamp: to know that the controller has taken the last pose
    from geometry_msgs.msg import WrenchStamped

    answered = set()
    c.node.create_subscription(
        WrenchStamped,
        'cmd/wrench',
        lambda m: answered.add(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
        topics.CMD_WRENCH.qos.profile(),
    )

    # poses at the control rate (2 ms of sim time apart): TRACKING is OK
    k = 0

    def tracking() -> bool:
        m = agg.mode()
        return m is not None and _level(m) == 'OK'

    end = time.monotonic() + 60.0
    while not tracking() and not died() and time.monotonic() < end:
        sensors.send(k * 2 * MS)
        k += 1
        c.executor.spin_once(timeout_sec=0.001)
    assert tracking(), log()
    st = agg.mode()
    assert 'tracking' in st.message and '|e|' in st.message, st.message
    values = {kv.key: kv.value for kv in st.values}
    assert values['mode'] == 'TRACKING' and values['lifecycle'] == 'active'

    # the last pose answered before the clock runs on without poses: in realtime the
    # controller ages a pose from its arrival, so a pose taken after the clock had run on
    # would be fresh, and with the clock standing still it would stay so
    last_pose = k * 2 * MS
    assert c.spin_until(lambda: last_pose - 2 * MS in answered or died(), 30.0), log()

    def without_pose_until(steps, mode: str):
        # clock and gyro go on without a pose, then stand still; wait for the mode's status
        for j in steps:
            sensors.send(last_pose + j * 2 * MS, pose=False)
            c.executor.spin_once(timeout_sec=0.001)

        def reached() -> bool:
            m = agg.mode()
            return m is not None and m.message.startswith(mode)

        assert c.spin_until(lambda: reached() or died(), 20.0) and not died(), log()
        return agg.mode()

    # the poses stop (0.3 s of sim time): HOLD
    st = without_pose_until(range(1, 151), 'HOLD')
    assert _level(st) == 'WARN' and 'no valid pose' in st.message, st.message

    # still no pose, for longer than failsafe.hold_time (1 s) of the clock: LAND is an error
    st = without_pose_until(range(151, 801), 'LAND')
    assert _level(st) == 'ERROR' and re.match(r'LAND: \S', st.message), st.message
    assert {kv.key: kv.value for kv in st.values}['mode'] == 'LAND'

    # deactivated (lifecycle): no commands, the status is STALE with the lifecycle state
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    change = c.node.create_client(ChangeState, '/controller/change_state')
    req = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE))
    assert c.call(change, req, idempotent=False).success

    def stale() -> bool:
        m = agg.mode()
        return m is not None and _level(m) == 'STALE'

    assert c.spin_until(lambda: stale() or died(), 20.0) and not died(), log()
    st = agg.mode()
    assert st.message == 'inactive: no commands', st.message
    assert {kv.key: kv.value for kv in st.values}['lifecycle'] == 'inactive'
    seen = [_level(tasks['mode']) for _, tasks in agg.statuses()]
    assert {'OK', 'WARN', 'ERROR', 'STALE'} <= set(seen), seen

    # the aggregator's view: every status is '<node>: <task>' with a hardware id and a level
    started = {n for n in NODES}
    for _, arr in agg.arrays:
        for s in arr.status:
            m = NAME.match(s.name)
            assert m, f'{s.name!r} is not "<node>: <task>"'
            assert m['node'] in started, s.name
            assert s.hardware_id, f'{s.name}: no hardware_id'
            assert bytes(s.level) in LEVELS, (s.name, s.level)
            if bytes(s.level) != b'\x00':
                assert s.message, f'{s.name}: a non-OK level needs its reason in the message'
    ctrl = agg.statuses()
    assert all(set(tasks) == CONTROLLER_TASKS for _, tasks in ctrl), [set(t) for _, t in ctrl]
    # about once a second: the first two arrays came less than 5 s apart
    assert len(ctrl) >= 2 and ctrl[1][0] - ctrl[0][0] < 5.0, [t for t, _ in ctrl]


@pytest.mark.wallclock
def test_the_simulators_diagnostics_read_as_an_aggregator(ros_env, in_process_ros, tmp_path):
    """A namespaced vehicle (/uav3): the simulator, started first, warns that it waits for the
    controller and names what is missing; with the controller up it is OK and running, its
    arrays stamped with sim time. Every status of the vehicle is '<ns>/<node>: <task>' with
    the namespace as hardware_id."""
    c = Collector(topics=())
    agg = Aggregator(c)
    procs = {}

    def died() -> bool:
        return any(p.poll() is not None for p in procs.values())

    def plant():
        return agg.latest('uav3/simulator', 'plant')

    # a realtime loop one slow core sustains: paper.yaml's 500 Hz takes more than a core on
    # a slow machine, where the controller then rightly holds (its certificate void at the
    # pose rate it measures)
    config = light_realtime_config(tmp_path / 'realtime.yaml')

    def start(*nodes):
        procs.update(
            start_vehicle(
                config,
                ros_env,
                tmp_path,
                '/uav3',
                'realtime',
                600.0,
                {'*': {'autostart': True}},
                nodes=nodes,
            )
        )

    try:
        start('simulator')
        assert c.spin_until(lambda: plant() is not None or died(), 30.0), procs
        st = plant()
        assert _level(st) == 'WARN', (st.message, procs['simulator'].log_tail())
        assert st.message.startswith('waiting for the controller: missing a pose subscriber')
        assert 'a cmd/wrench publisher' in st.message, st.message
        start('trajectory_generator', 'controller')

        def running() -> bool:
            m = plant()
            # 'arming' (OK) until the pose at t = 0 is answered, then 'running'
            return m is not None and m.message == 'realtime: running'

        assert c.spin_until(lambda: running() or died(), 60.0) and not died(), {
            n: p.log_tail() for n, p in procs.items()
        }
        assert _level(plant()) == 'OK', plant().message
        # a second array while running: its sim time moves on
        n = len(agg.statuses('uav3/simulator'))
        assert c.spin_until(lambda: len(agg.statuses('uav3/simulator')) > n + 1 or died(), 30.0)
        values = {kv.key: kv.value for kv in plant().values}
        assert values['state'] == 'running' and float(values['sim_time_s']) > 0.0, values
        ctrl = agg.latest('uav3/controller', 'mode')
        assert ctrl is not None and _level(ctrl) == 'OK', ctrl
    finally:
        c.close()
        codes = stop_processes(procs)
    assert all(v == 0 for v in codes.values()), {n: procs[n].log_tail() for n in codes}

    sim_arrays = [
        a for _, a in agg.arrays if any(x.name.startswith('uav3/simulator:') for x in a.status)
    ]
    stamps = [a.header.stamp.sec * 10**9 + a.header.stamp.nanosec for a in sim_arrays]
    assert stamps == sorted(stamps) and stamps[-1] > 0, stamps  # sim time, never backwards
    nodes = set()
    for _, arr in agg.arrays:
        for x in arr.status:
            m = NAME.match(x.name)
            assert m, f'{x.name!r} is not "<node>: <task>"'
            assert m['node'].startswith('uav3/'), x.name
            nodes.add(m['node'])
            assert x.hardware_id == 'uav3', (x.name, x.hardware_id)
            if bytes(x.level) != b'\x00':
                assert x.message, f'{x.name}: a non-OK level needs its reason in the message'
    assert {'uav3/simulator', 'uav3/controller', 'uav3/trajectory_generator'} <= nodes, nodes
