"""The failsafe where it is a process's behaviour: the realtime watchdog through a pose outage,
lifecycle deactivate/activate in flight, SIGTERM, a rogue pose publisher, and a controller
restarted mid-flight. (Every other fault case runs offline: test/core/test_fault_matrix.py.)

The test process plays a motion-capture driver on the wall clock: it publishes pose and imu
at the config's rate, stamped with its send time, and reads cmd/wrench.
"""

from __future__ import annotations

import math
import re
import signal
import time

import pytest

from vtol_tracking.launcher import node_command, start_node, stop_processes
from vtol_tracking.ros import cdr, topics

from .harness import CONFIG, Collector, start_matched

CFG = CONFIG / 'mocap.yaml'  # realtime, 250 Hz, certified there; limits of a 1.5 kg vehicle
RATE = 250.0
LIMITS = (0.5, 30.0, (1.0, 1.0, 0.5))  # min thrust, max thrust, max torque (mocap.yaml)


class Mocap:
    """Publishes pose (+ imu) on the wall clock and keeps every cmd/wrench by stamp."""

    def __init__(self, c: Collector, frame='world'):
        n = c.node
        self.c = c
        self.p_pose = n.create_publisher(
            topics.POSE.msg_class(), 'pose', topics.POSE.qos.profile()
        )
        self.p_imu = n.create_publisher(topics.IMU.msg_class(), 'imu', topics.IMU.qos.profile())
        self.k_pose = cdr.StampedPacker(frame, 7)
        self.k_imu = cdr.ImuPacker('base_link')
        self.wrench = {}  # stamp ns -> (fx..tz)
        n.create_subscription(
            topics.CMD_WRENCH.msg_class(),
            'cmd/wrench',
            self._on_wrench,
            topics.CMD_WRENCH.qos.profile(),
            raw=True,
        )
        self.sent = 0
        self.last_pose_ns = None  # stamp (wall clock) of the last pose sent

    def _on_wrench(self, buf):
        ns, vals = cdr.unpack_wrench_stamped(buf)
        self.wrench[ns] = vals

    def fly(self, seconds: float, pose: bool = True, imu: bool = True):
        """Publish at RATE for ``seconds`` of wall time (spinning between samples)."""
        end = time.monotonic() + seconds
        period = 1.0 / RATE
        nxt = time.monotonic()
        while time.monotonic() < end:
            ns = time.time_ns()
            if imu:
                self.p_imu.publish(
                    self.k_imu.pack(ns, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
                )
            if pose:
                self.p_pose.publish(self.k_pose.pack(ns, 0.0, 0.0, 1.2, 0.0, 0.0, 0.0, 1.0))
                self.sent += 1
                self.last_pose_ns = ns
            nxt += period
            # paced on this clock, as a driver is: Collector.spin_until waits up to 20 ms per
            # spin when no cmd/wrench comes, and the poses that fell due meanwhile would go out
            # back to back (the controller's depth-1 queue keeps the last of them)
            while (left := nxt - time.monotonic()) > 0.0:
                self.c.executor.spin_once(timeout_sec=left)


@pytest.fixture
def realtime(ros_env, in_process_ros, tmp_path):
    """controller + trajectory_generator on the wall clock (mocap.yaml, autostart on); the test
    is the motion-capture driver."""
    params = {'autostart': True, 'status_period': 0.1}
    procs = {
        n: start_node(
            n, node_command(n, CFG, params=params, use_sim_time=False), ros_env, tmp_path
        )
        for n in ('trajectory_generator', 'controller')
    }
    c = Collector(topics=('controller/status',))
    mocap = Mocap(c)
    assert c.spin_until(
        lambda: (
            mocap.p_pose.get_subscription_count() >= 1
            and c.node.count_publishers('reference/snap') >= 1
            and c.node.count_publishers('cmd/wrench') >= 1
        ),
        30.0,
    ), procs['controller'].log_tail()
    try:
        yield c, mocap, procs
    finally:
        c.close()
        stop_processes(procs)


def _transitions(log: str) -> list:
    """[(from, to, t)] of the controller's logged mode changes."""
    return [(a, b, float(t)) for a, b, t in re.findall(r'(\w+) -> (\w+) at t = ([0-9.]+) s', log)]


def _within_limits(vals) -> bool:
    lo, hi, tq = LIMITS
    fx, fy, fz, tx, ty, tz = vals
    return (
        all(math.isfinite(v) for v in vals)
        and (fz == 0.0 or lo <= fz <= hi)
        and all(abs(x) <= m + 1e-12 for x, m in zip((tx, ty, tz), tq))
    )


def test_a_pose_outage_goes_to_hold_and_land_on_the_watchdog_and_recovers(realtime):
    c, mocap, procs = realtime
    mocap.fly(1.0)
    t_stop = time.time_ns()
    t_last = mocap.last_pose_ns  # up to a period before t_stop
    mocap.fly(1.6, pose=False)  # the gyro lives on
    t_back = time.time_ns()
    mocap.fly(1.0)
    log = procs['controller'].log_text()
    tr = _transitions(log)[:4]  # (after the test stops publishing the controller holds again)
    kinds = [(a, b) for a, b, _ in tr]
    assert kinds == [
        ('WAITING', 'TRACKING'),
        ('TRACKING', 'HOLD'),
        ('HOLD', 'LAND'),
        ('LAND', 'TRACKING'),
    ], log
    t_hold, t_land = tr[1][2], tr[2][2]
    # failsafe.pose_timeout 0.1 s, hold_time 1.0 s (the defaults), after the last pose; a
    # transition happens at the first watchdog tick after its time (late on a loaded machine);
    # the log prints ms (rounded)
    assert 0.1 - 5e-4 <= t_hold - t_last * 1e-9 <= 0.4
    assert 1.0 <= t_land - t_hold <= 1.3
    # commands kept coming through the outage, from the watchdog, within the limits
    outage = [v for ns, v in mocap.wrench.items() if t_stop + 2e8 < ns < t_back]
    assert len(outage) >= (1.4 * RATE) / 3, len(outage)
    assert all(_within_limits(v) for v in mocap.wrench.values())


def test_lifecycle_deactivate_sends_a_final_command_then_silence_and_activate_resumes(realtime):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    c, mocap, procs = realtime
    change = c.node.create_client(ChangeState, '/controller/change_state')
    get = c.node.create_client(GetState, '/controller/get_state')
    mocap.fly(0.6)
    assert c.call(get, GetState.Request()).current_state.label == 'active'
    req = ChangeState.Request()
    req.transition.id = Transition.TRANSITION_DEACTIVATE
    assert c.call(change, req, idempotent=False).success
    t_off = time.time_ns()
    mocap.fly(0.6)
    after = sorted(ns for ns in mocap.wrench if ns > t_off)
    assert len(after) <= 1, f'{len(after)} wrenches after deactivate'
    last = mocap.wrench[max(mocap.wrench)]
    assert last[2] == 0.0 and last[3:] == (0.0, 0.0, 0.0)  # final command: zero thrust, torque
    assert c.call(get, GetState.Request()).current_state.label == 'inactive'
    req.transition.id = Transition.TRANSITION_ACTIVATE
    assert c.call(change, req, idempotent=False).success
    t_on = time.time_ns()
    # commands resume: counted, not timed (a loaded machine answers fewer poses per second)
    end = time.monotonic() + 60.0
    while sum(ns > t_on for ns in mocap.wrench) < 0.1 * RATE and time.monotonic() < end:
        mocap.fly(0.2)
    assert sum(ns > t_on for ns in mocap.wrench) >= 0.1 * RATE
    assert 'deactivated: final command thrust 0 N' in procs['controller'].log_text()


def test_sigterm_sends_the_final_command_and_exits_0(realtime):
    c, mocap, procs = realtime
    mocap.fly(0.6)
    n_before = len(mocap.wrench)
    procs['controller'].popen.send_signal(signal.SIGTERM)
    assert c.spin_until(lambda: procs['controller'].poll() is not None, 20.0)
    c.spin_until(lambda: mocap.wrench and mocap.wrench[max(mocap.wrench)][2] == 0.0, 5.0)
    assert procs['controller'].poll() == 0
    assert len(mocap.wrench) > n_before
    assert mocap.wrench[max(mocap.wrench)][2] == 0.0
    log = procs['controller'].log_text()
    assert 'shutting down: final command thrust 0 N' in log and 'Traceback' not in log


def test_a_rogue_pose_publisher_is_refused_when_asked(ros_env, in_process_ros, tmp_path):
    params = {'autostart': True, 'refuse_multiple_publishers': True}
    procs = {
        n: start_node(
            n, node_command(n, CFG, params=params, use_sim_time=False), ros_env, tmp_path
        )
        for n in ('trajectory_generator', 'controller')
    }
    c = Collector(topics=('controller/status',))
    try:
        mocap = Mocap(c)
        assert c.spin_until(lambda: mocap.p_pose.get_subscription_count() >= 1, 30.0)
        # tracking before the rogue comes (a loaded machine starts the controller late)
        end = time.monotonic() + 60.0
        while not _transitions(procs['controller'].log_text()) and time.monotonic() < end:
            mocap.fly(0.2)
        assert ('WAITING', 'TRACKING') in [
            (a, b) for a, b, _ in _transitions(procs['controller'].log_text())
        ], procs['controller'].log_text()
        rogue = c.node.create_publisher(topics.POSE.msg_class(), 'pose', topics.POSE.qos.profile())
        mocap.fly(2.5)  # the graph check runs every second
        end = time.monotonic() + 30.0
        while time.monotonic() < end and ('TRACKING', 'HOLD') not in [
            (a, b) for a, b, _ in _transitions(procs['controller'].log_text())
        ]:
            mocap.fly(0.2)
        c.node.destroy_publisher(rogue)
        log = procs['controller'].log_text()
        assert '2 publishers on pose' in log and 'refusing those inputs' in log, log
        assert ('TRACKING', 'HOLD') in [(a, b) for a, b, _ in _transitions(log)], log
    finally:
        c.close()
        stop_processes(procs)


def test_a_controller_restarted_mid_flight_takes_the_vehicle_back(
    ros_env, in_process_ros, tmp_path
):
    """Lockstep: the controller dies at t ~ 1 s; the simulator waits (and resends) until the
    new controller answers; the run completes and the vehicle converges."""
    c = Collector()
    cfg = CONFIG / 'hover.yaml'
    procs = start_matched(
        c, cfg, ros_env, tmp_path, '', 'lockstep', 4.0, {'simulator': {'wrench_timeout': 60.0}}
    )
    try:
        assert c.spin_until(lambda: c.errors() and max(c.errors()) >= 1_000_000_000, 60.0)
        procs['controller'].popen.send_signal(signal.SIGKILL)  # no goodbye
        procs['controller'].popen.wait(10)
        procs['controller2'] = start_node(
            'controller', node_command('controller', cfg), ros_env, tmp_path / 'second'
        )
        sim = procs['simulator']
        assert c.spin_until(lambda: sim.poll() is not None, 120.0), sim.log_tail()
        c.wait_for_end(4_000_000_000)
    finally:
        codes = stop_processes(procs)
    assert codes['simulator'] == 0, procs['simulator'].log_tail()
    errors = c.errors()
    assert max(errors) >= 3_990_000_000
    e_kill = errors[max(k for k in errors if k <= 1_000_000_000)]
    assert errors[max(errors)] < e_kill  # still converging after the restart
