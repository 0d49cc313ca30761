"""The whole chain as processes over DDS: trajectory_generator -> controller -> px4_bridge or
mavros_bridge -> the simulator's autopilot (autopilot.type px4 | mavros) -> plant.

* thrust_torque through px4_bridge tracks like the direct cmd/wrench loop: the same |e| at 5,
  10 and 20 s (beside it, px4_thrust_torque.yaml's figure-eight at 100 Hz: 3 and 6 s) within
  2 % of core.simulate with the same motor lag - the reference test_lockstep holds the direct
  loop to (float32 rounding of PX4's messages included);
* the attitude mode (armed and switched to Offboard through the bridge's services) and the
  MAVROS path equal core.autopilot.fly, the same attitude path offline, within 2 %, and it
  converges (test/core/test_autopilot.py flies it for 30 s);
* losing the offboard stream (the bridge deactivated) makes the simulated PX4 fall back to
  COM_OBL_RC_ACT after COM_OF_LOSS_T, and come back to Offboard with the stream (realtime);
* a bridge refuses an actuator model that cannot hover, and a missing px4_msgs, with exit 2.

Only the paper chain runs the trajectory_generator; the others take the controller's own
reference (``reference_source: internal``, which test_modes holds to the generator's commands):
one process less where the bridge, not the reference, is under test.
No chain draws markers, and only the offboard-loss test publishes ground truth (it reads the
landing there): work nothing here asserts on.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest

from vtol_tracking import interfaces
from vtol_tracking.config import InitialState, load_scenario
from vtol_tracking.core import autopilot as ap
from vtol_tracking.core.faults import FaultConfig
from vtol_tracking.core.simulate import simulate
from vtol_tracking.launcher import node_command, start_node, start_vehicle, stop_processes

from .harness import CONFIG, Collector, derived_config, value_at

#: The Table 1 vehicle (3 kg): normalized 1 = its limits (60 N; 5, 5, 1 N m), so nothing that
#: the controller's own limits let through is clipped by the bridge.
PAPER_ACTUATORS = {'actuators.max_thrust': 60.0, 'actuators.max_torque': [5.0, 5.0, 1.0]}
LAG = 0.02  # s, the simulated autopilot's default motor time constant


@pytest.fixture(scope='module')
def built():
    """The vendored px4_msgs / mavros_msgs (`make interfaces`; built here if missing)."""
    if interfaces.find_install() is None:
        missing = interfaces.missing_build_tools()
        if missing:
            pytest.skip('cannot build the vendored messages: ' + ', '.join(missing))
        interfaces.build()
    return interfaces.find_install()


@pytest.fixture
def env(ros_env, built):
    return interfaces.environment(ros_env)


#: The controller evaluates the trajectory itself: no trajectory_generator process.
OWN_REFERENCE = {'reference_source': 'internal'}


def fly_chains(
    collector, vehicles: dict, env, log_dir, mode='lockstep', during=None, timeout=240.0
):
    """Fly vehicles side by side: ``vehicles`` maps a namespace ('' for none) to (config,
    duration, bridge, extra). Starts each one's generator (unless the controller has
    :data:`OWN_REFERENCE`), controller and bridge; once the collector sees every controller's
    outputs, the simulators. ``during(procs)`` runs while they do. Returns the processes, all
    stopped and checked to have exited 0."""
    procs, plans = {}, {}
    for ns, (config, duration, bridge, extra) in vehicles.items():
        extra = {k: dict(v) for k, v in extra.items()}
        # the vehicle configs leave the lifecycle to the operator (autostart false)
        extra.setdefault('*', {}).setdefault('autostart', True)
        ctl = extra.setdefault('controller', {})
        ctl.setdefault('visualization_rate', 0.0)  # markers: nothing here looks at them
        sim = extra.setdefault('simulator', {})
        sim.setdefault('wait_for', 'controller/position_error=1')
        sim.setdefault('wrench_timeout', 20.0)
        sim.setdefault('visualization_rate', 0.0)
        sim.setdefault('ground_truth_rate', 0.0)
        internal = ctl.get('reference_source') == 'internal'
        if internal:
            sim.setdefault('wait_for_reference', False)
        plans[ns] = (config, duration, extra)
        started = start_vehicle(
            config,
            env,
            log_dir,
            ns or None,
            mode,
            duration,
            extra,
            nodes=('controller',) if internal else ('trajectory_generator', 'controller'),
            bridge=bridge,
        )
        procs.update({f'{ns}/{n}': p for n, p in started.items()})
    try:
        subs = [collector.subs[(ns, 'controller/position_error')] for ns in vehicles]
        ok = collector.spin_until(
            lambda: (
                all(s.get_publisher_count() >= 1 for s in subs)
                or any(p.poll() is not None for p in procs.values())
            ),
            60.0,
        )
        assert ok and all(p.poll() is None for p in procs.values()), {
            n: p.log_tail(20) for n, p in procs.items()
        }
        # each bridge is up and takes the controller's commands (the simulator itself waits for
        # the bridge's outputs)
        assert collector.spin_until(
            lambda: (
                all(_bridge_wired(collector.node, ns, bridge) for ns in vehicles)
                or any(p.poll() is not None for p in procs.values())
            ),
            60.0,
        ) and all(p.poll() is None for p in procs.values()), {
            n: p.log_tail(20) for n, p in procs.items()
        }
        for ns, (config, duration, extra) in plans.items():
            started = start_vehicle(
                config, env, log_dir, ns or None, mode, duration, extra, nodes=('simulator',)
            )
            procs.update({f'{ns}/{n}': p for n, p in started.items()})
        if during is not None:
            during(procs)
        sims = [p for n, p in procs.items() if n.endswith('/simulator')]
        collector.spin_until(lambda: all(s.poll() is not None for s in sims), timeout)
        # the last messages in flight: each lockstep stream to its end, then two statuses of
        # each bridge (the second built after the bridge took the last command)
        if mode == 'lockstep' and all(s.poll() == 0 for s in sims):
            for ns, (_, duration, _) in plans.items():
                assert collector.wait_for_end(int(round(duration * 1e9)), ns, timeout=30.0), ns
        statuses = [k for k in collector.data if k[1].endswith('bridge/status')]
        seen = {k: len(collector.data[k]) for k in statuses}
        assert collector.spin_until(
            lambda: all(len(collector.data[k]) >= seen[k] + 2 for k in statuses), 30.0
        ), {k: (seen[k], len(collector.data[k])) for k in statuses}
    finally:
        codes = stop_processes(procs)
    for name, code in codes.items():
        assert code == 0, f'{name} exited with {code}:\n{procs[name].log_tail(30)}'
    return procs


def _bridge_wired(node, ns: str, bridge: str) -> bool:
    """The bridge of namespace ``ns`` subscribes to a cmd/ topic that has a publisher (the
    controller's cmd/wrench or cmd/attitude_target)."""
    prefix = ns.rstrip('/')
    try:
        subs = node.get_subscriber_names_and_types_by_node(bridge, ns or '/')
    except Exception:  # noqa: BLE001 - the node is not discovered yet
        return False
    cmd = [t for t, _ in subs if t.startswith(f'{prefix}/cmd/')]
    return bool(cmd) and all(node.count_publishers(t) >= 1 for t in cmd)


def fly_chain(
    collector, config, env, log_dir, duration, bridge, extra, mode='lockstep', during=None
):
    """One vehicle, no namespace: :func:`fly_chains`."""
    return fly_chains(
        collector, {'': (config, duration, bridge, extra)}, env, log_dir, mode, during
    )


def status_of(collector, topic, ns='') -> dict:
    return collector.status(ns, topic)


# --- thrust_torque: the whole loop, up to the actuator model ------------------------------------
#: PX4's topics of a second vehicle (UXRCE_DDS_NS_IDX-like names): the names are parameters
UAV2_TOPICS = {
    f'px4.{t}': f'/uav2/fmu/{d}/{t}{v}'
    for t, d, v in (
        ('vehicle_odometry', 'out', ''),
        ('vehicle_angular_velocity', 'out', ''),
        ('vehicle_status', 'out', '_v1'),
        ('vehicle_command_ack', 'out', ''),
        ('vehicle_thrust_setpoint', 'in', ''),
        ('vehicle_torque_setpoint', 'in', ''),
        ('vehicle_attitude_setpoint', 'in', ''),
        ('offboard_control_mode', 'in', ''),
        ('vehicle_command', 'in', ''),
    )
}


def test_thrust_torque_through_px4_bridge_tracks_like_the_direct_loop(
    env, in_process_ros, tmp_path
):
    """The paper scenario (20 s, 500 Hz) and px4_thrust_torque.yaml's figure-eight (6 s, 100 Hz,
    its own actuator model, imu from the odometry) side by side, each through its own px4_bridge
    and simulated PX4 (uav2 on its own PX4 topic names): |e| at 5, 10 and 20 s (the
    figure-eight: 3 and 6 s) within 2 % of core.simulate with the same motors - the direct
    loop's reference."""
    c = Collector(
        namespaces=('/uav1', '/uav2'),
        topics=('controller/position_error', 'simulator/status', 'px4_bridge/status'),
    )
    # config, horizon (s), checked at (s), the bridge's, simulator's and controller's parameters
    paper = {**PAPER_ACTUATORS, 'autopilot.type': 'px4'}
    runs = {
        # the whole chain; position_error at 20 Hz (every 25th step at 500 Hz): the checked
        # stamps are on its grid
        '/uav1': (
            'paper.yaml',
            20.0,
            (5.0, 10.0, 20.0),
            PAPER_ACTUATORS,
            paper,
            {'diagnostics_decimation': 25},
        ),
        # setpoint timestamps: the command's stamps (uav1: the node's clock). At 100 Hz, one
        # /clock a step, that clock now and then reaches the bridge after the odometry of its
        # step, and the OffboardControlMode cadence, kept on it, slips by a step.
        '/uav2': (
            'px4_thrust_torque.yaml',
            6.0,
            (3.0, 6.0),
            {**UAV2_TOPICS, 'setpoint_timestamp': 'command'},
            UAV2_TOPICS,
            OWN_REFERENCE,
        ),
    }
    try:
        fly_chains(
            c,
            {
                ns: (
                    CONFIG / cfg,
                    horizon,
                    'px4_bridge',
                    {
                        'px4_bridge': bridge,
                        'simulator': sim,
                        'controller': controller,
                    },
                )
                for ns, (cfg, horizon, _, bridge, sim, controller) in runs.items()
            },
            env,
            tmp_path,
        )
        for ns, (cfg, horizon, times, _, _, _) in runs.items():
            scen = load_scenario(CONFIG / cfg)
            lag = float(scen_value(cfg, 'autopilot.motor_time_constant', LAG))
            same_motors = dataclasses.replace(scen, faults=FaultConfig(motor_time_constant=lag))
            trace = simulate(same_motors, duration=horizon)
            errors = c.errors(ns)
            for t in times:
                offline = float(np.linalg.norm(trace.e[trace.at(t)]))
                assert value_at(errors, t) == pytest.approx(offline, rel=0.02), (ns, t, offline)
            # the controller stepped on the last pose (the simulator, in lockstep, waited for
            # the answer to every one)
            assert max(errors) == int(horizon * 1e9)
            bridge = c.status(ns, 'px4_bridge/status')
            assert int(bridge['commands']) >= int(horizon * scen.control_rate), bridge
            assert bridge['clipped'] == '0' and int(bridge['ocm']) >= int(horizon * 20) - 1
            sim = c.status(ns, 'simulator/status')
            assert sim['autopilot_nav_state'] == 'offboard' and sim['autopilot_transitions'] == '1'
            assert sim['autopilot_clipped'] == '0' and sim['autopilot_ignored'] == '0', sim
    finally:
        c.close()


# --- attitude paths: the position loop, with the autopilot's attitude loop inside ---------------
OFFSET = {'initial.position': [0.8, -0.6, 0.6]}  # 0.8 m off the figure-eight's start


def _offline(config, horizon, feedforward):
    scen = load_scenario(CONFIG / config)
    scen = dataclasses.replace(
        scen, initial=InitialState(position=tuple(OFFSET['initial.position']))
    )
    lag = float(scen_value(config, 'autopilot.motor_time_constant', LAG))
    return ap.fly(scen, horizon, feedforward=feedforward, motor_time_constant=lag)


def scen_value(config, key, default):
    from vtol_tracking.config import parameters_from_yaml

    return parameters_from_yaml(CONFIG / config).get(key, default)


def _assert_like_offline(errors, flight, times):
    for t in times:
        assert value_at(errors, t) == pytest.approx(flight.error(t), rel=0.02), (
            t,
            flight.error(t),
        )
    e0 = flight.error(0.0)
    assert value_at(errors, times[-1]) < 0.5 * e0  # converging (30 s offline: test_autopilot)


def test_attitude_mode_through_px4_bridge_is_armed_by_its_services_and_converges(
    env, in_process_ros, tmp_path
):
    """px4_attitude.yaml (100 Hz), the simulated PX4 disarmed: the plant waits on the pad
    until ~/offboard (refused while no setpoint streams) and ~/arm, answered on
    vehicle_command_ack; then the flight equals the offline attitude path."""
    from std_srvs.srv import Trigger

    c = Collector(topics=('controller/position_error', 'simulator/status', 'px4_bridge/status'))
    horizon, answers = 8.0, []

    def arm_and_switch(procs):
        def why():  # the bridge's status and every process's last lines, for a failure
            tails = ''.join(f'\n--- {n}:\n{p.log_tail(8)}' for n, p in procs.items())
            return f'{status_of(c, "px4_bridge/status")}{tails}'

        node = c.node
        offboard = node.create_client(Trigger, '/px4_bridge/offboard')
        arm = node.create_client(Trigger, '/px4_bridge/arm')
        # the stream must run first: the bridge refuses until it has sent a setpoint
        deadline = time.monotonic() + 60.0
        while True:
            res = c.call(offboard, Trigger.Request())
            if res.success or time.monotonic() > deadline:
                break
            c.spin(0.2)
        answers.append(res)
        assert c.spin_until(
            lambda: status_of(c, 'px4_bridge/status').get('last_command') == '176: accepted',
            30.0,
        ), why()
        answers.append(c.call(arm, Trigger.Request()))
        assert c.spin_until(
            lambda: status_of(c, 'px4_bridge/status').get('last_command') == '400: accepted',
            30.0,
        ), why()

    try:
        fly_chain(
            c,
            CONFIG / 'px4_attitude.yaml',
            env,
            tmp_path,
            horizon,
            'px4_bridge',
            {
                # in lockstep an attitude setpoint carries the stamp of the pose it answers
                'px4_bridge': {'setpoint_timestamp': 'command', 'status_period': 0.1},
                'simulator': {**OFFSET, 'autopilot.start': 'disarmed'},
                'controller': OWN_REFERENCE,
            },
            during=arm_and_switch,
        )
        assert [r.success for r in answers] == [True, True], answers
        flight = _offline('px4_attitude.yaml', horizon, 'world_yaw')
        _assert_like_offline(c.errors(), flight, (2.0, 4.0, 6.0, 8.0))
        sim = status_of(c, 'simulator/status')
        assert sim['autopilot_nav_state'] == 'offboard' and sim['autopilot_armed'] == 'true'
        assert sim['autopilot_unmatched'] == '0', sim
    finally:
        c.close()


def test_mavros_path_converges(env, in_process_ros, tmp_path):
    """mavros.yaml (100 Hz): cmd/attitude_target -> AttitudeTarget -> the simulated PX4 behind
    MAVROS (attitude, thrust, body yaw rate): equal to the offline path, converging."""
    c = Collector(topics=('controller/position_error', 'simulator/status', 'mavros_bridge/status'))
    horizon = 8.0
    try:
        fly_chain(
            c,
            CONFIG / 'mavros.yaml',
            env,
            tmp_path,
            horizon,
            'mavros_bridge',
            {
                'simulator': OFFSET,
                'controller': OWN_REFERENCE,
                'mavros_bridge': {'status_period': 0.1},
            },
        )
        flight = _offline('mavros.yaml', horizon, 'body_yaw')
        _assert_like_offline(c.errors(), flight, (2.0, 4.0, 6.0, 8.0))
        bridge = status_of(c, 'mavros_bridge/status')
        assert bridge['mavros_mode'] == 'OFFBOARD' and bridge['mavros_armed'] == 'true', bridge
        assert int(bridge['commands']) >= int(horizon * 100) and bridge['clipped'] == '0'
    finally:
        c.close()


# --- losing the stream ---------------------------------------------------------------------------
@pytest.mark.wallclock
def test_losing_the_offboard_stream_makes_the_simulated_px4_fall_back(
    env, in_process_ros, tmp_path
):
    """Realtime, px4_thrust_torque.yaml (COM_OF_LOSS_T = 0.5 s, COM_OBL_RC_ACT = 4 land): the
    bridge deactivated sends a hover setpoint and stops; COM_OF_LOSS_T after the last
    OffboardControlMode PX4 lands (descending at MPC_LAND_SPEED); activated again, the stream
    brings Offboard back (the fallback clears with its condition).

    The vehicle hovers where it starts: the state at the loss is then the same however late a
    slow machine's test loop gets to it (an approach's speed would depend on that)."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    px4 = interfaces.import_msgs('px4_msgs')
    c = Collector(topics=('controller/position_error', 'px4_bridge/status'))
    node = c.node
    be = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    rel = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    statuses, ocm, thrust, torque, odom = [], [], [], [], []
    node.create_subscription(px4.VehicleStatus, '/fmu/out/vehicle_status_v1', statuses.append, be)
    node.create_subscription(
        px4.OffboardControlMode, '/fmu/in/offboard_control_mode', ocm.append, rel
    )
    node.create_subscription(
        px4.VehicleThrustSetpoint, '/fmu/in/vehicle_thrust_setpoint', thrust.append, rel
    )
    node.create_subscription(
        px4.VehicleTorqueSetpoint, '/fmu/in/vehicle_torque_setpoint', torque.append, rel
    )
    node.create_subscription(Odometry, 'ground_truth/odom', odom.append, rel)
    change = node.create_client(ChangeState, '/px4_bridge/change_state')
    seen = {}

    def nav(s):
        return s.nav_state, bool(s.failsafe), s.timestamp

    def lose_and_regain(_procs):
        assert c.spin_until(
            lambda: (
                odom
                and odom[-1].header.stamp.sec >= 1
                and statuses
                and statuses[-1].nav_state == 14
            ),
            60.0,
        ), [nav(s) for s in statuses[-3:]]
        before = len(statuses)
        res = c.call(
            change, ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE))
        )
        assert res.success
        assert c.spin_until(lambda: statuses[-1].nav_state == 18, 10.0), [
            nav(s) for s in statuses[-3:]
        ]
        assert not any(s.failsafe for s in statuses[:before])  # no fallback before the loss
        seen['fallback'] = next(s for s in statuses[before:] if s.nav_state == 18)
        seen['last_ocm'] = ocm[-1].timestamp
        seen['last_thrust'], seen['last_torque'] = thrust[-1], torque[-1]
        # landing: ground truth 3.5 s of sim time past the fallback (the descent settles to
        # MPC_LAND_SPEED within about 1.5 s)
        t_fb = seen['fallback'].timestamp * 1e-6
        assert c.spin_until(
            lambda: odom[-1].header.stamp.sec + odom[-1].header.stamp.nanosec * 1e-9 >= t_fb + 3.5,
            30.0,
        ), 'no ground truth 3.5 s after the fallback'
        seen['odom'] = list(odom)
        res = c.call(
            change, ChangeState.Request(transition=Transition(id=Transition.TRANSITION_ACTIVATE))
        )
        assert res.success
        assert c.spin_until(lambda: statuses[-1].nav_state == 14, 10.0), [
            nav(s) for s in statuses[-3:]
        ]

    def hover_where_it_starts(p):
        p['trajectory'] = {'type': 'hover', 'position': p['initial']['position']}

    config = derived_config(
        'px4_thrust_torque.yaml', tmp_path / 'px4_thrust_torque_hover.yaml', hover_where_it_starts
    )
    try:
        fly_chain(
            c,
            config,
            env,
            tmp_path,
            7.0,
            'px4_bridge',
            # the landing is read from ground truth
            {'controller': OWN_REFERENCE, 'simulator': {'ground_truth_rate': 100.0}},
            mode='realtime',
            during=lose_and_regain,
        )
    finally:
        c.close()
    fb = seen['fallback']
    assert fb.failsafe and fb.nav_state_user_intention == 14  # the pilot's choice: Offboard
    # COM_OF_LOSS_T = 0.5 s after the last OffboardControlMode (one 10 ms tick of slack)
    assert 0.5e6 <= fb.timestamp - seen['last_ocm'] <= 0.5e6 + 20_000, (
        fb.timestamp,
        seen['last_ocm'],
    )
    # the bridge's last setpoint: hover thrust m g / max_thrust, zero torque
    assert seen['last_thrust'].xyz.tolist() == pytest.approx([0.0, 0.0, -1.5 * 9.81 / 30.0])
    assert seen['last_torque'].xyz.tolist() == [0.0, 0.0, 0.0]
    # landing: descending at MPC_LAND_SPEED = 0.7 m/s, x and y held
    t_fb = fb.timestamp * 1e-6

    def stamp(o):
        return o.header.stamp.sec + o.header.stamp.nanosec * 1e-9

    late = [o for o in seen['odom'] if stamp(o) > t_fb + 1.5]
    assert len(late) >= 5, 'no ground truth 1.5 s after the fallback'
    # Odometry's twist is in the body (child) frame: rotated into the world (scipy); the mean
    # over the tail (a loaded machine's realtime loop jitters the samples)
    from scipy.spatial.transform import Rotation

    def world_velocity(o):
        q, v = o.pose.pose.orientation, o.twist.twist.linear
        return Rotation.from_quat([q.x, q.y, q.z, q.w]).apply([v.x, v.y, v.z])

    vw = [world_velocity(o) for o in late]
    vz = sum(v[2] for v in vw) / len(vw)
    assert vz == pytest.approx(-0.7, abs=0.15), vz
    # x and y held where the fallback began
    vxy = [math.hypot(v[0], v[1]) for v in vw]
    assert max(vxy) < 0.15, vxy
    at_fb = min(seen['odom'], key=lambda o: abs(stamp(o) - t_fb))
    x0, y0 = at_fb.pose.pose.position.x, at_fb.pose.pose.position.y
    drift = [math.hypot(o.pose.pose.position.x - x0, o.pose.pose.position.y - y0) for o in late]
    assert max(drift) < 0.1, drift


# --- a mocap pose beside PX4 ---------------------------------------------------------------------
def test_with_an_external_pose_the_px4_bridge_gives_imu_only_and_disarms_on_its_service(
    env, in_process_ros, tmp_path
):
    """pose_source: external (the controller takes a mocap pose directly): the bridge offers no
    ``pose`` writer and turns each odometry sample into imu alone (the gyro in FLU, PX4's
    attitude); ``~/disarm`` sends VehicleCommand 400 with param1 0 to PX4's system id."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    from std_srvs.srv import Trigger

    px4 = interfaces.import_msgs('px4_msgs')
    argv = node_command(
        'px4_bridge',
        CONFIG / 'px4_thrust_torque.yaml',
        params={'autostart': True, 'pose_source': 'external'},
    )
    p = start_node('px4_bridge', argv, env, tmp_path)
    c = Collector(topics=('px4_bridge/status',))
    try:
        node = c.node
        imu, commands = [], []
        node.create_subscription(Imu, 'imu', imu.append, 10)
        node.create_subscription(
            px4.VehicleCommand,
            '/fmu/in/vehicle_command',
            commands.append,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
        )
        odom_pub = node.create_publisher(
            px4.VehicleOdometry,
            '/fmu/out/vehicle_odometry',
            QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT),
        )
        assert c.spin_until(
            lambda: odom_pub.get_subscription_count() >= 1 or p.poll() is not None, 60.0
        ), p.log_tail()
        assert p.poll() is None, p.log_tail()
        # the bridge's writers are discovered with its readers or soon after
        assert c.spin_until(lambda: node.count_publishers('/imu') == 1, 30.0)
        assert node.count_publishers('/pose') == 0  # the mocap's topic, not the bridge's
        m = px4.VehicleOdometry()
        m.pose_frame = px4.VehicleOdometry.POSE_FRAME_NED
        m.position = [1.0, 2.0, -3.0]
        m.q = [1.0, 0.0, 0.0, 0.0]  # w first: level, nose north
        m.angular_velocity = [0.1, 0.2, 0.3]  # body FRD
        k = 0

        def send_until_heard() -> bool:
            nonlocal k
            k += 1
            m.timestamp = m.timestamp_sample = 10_000 * k  # us
            odom_pub.publish(m)
            c.spin(0.05)
            return len(imu) >= 3

        assert c.spin_until(send_until_heard, 30.0), p.log_tail()
        w = imu[-1].angular_velocity
        assert [w.x, w.y, w.z] == pytest.approx([0.1, -0.2, -0.3])  # FRD -> FLU
        q = imu[-1].orientation  # NED/FRD level, north -> ENU/FLU yaw +90 deg
        assert [q.x, q.y, q.z, q.w] == pytest.approx([0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)])
        res = c.call(node.create_client(Trigger, '/px4_bridge/disarm'), Trigger.Request())
        assert res.success, res.message
        assert c.spin_until(lambda: commands, 10.0), 'no VehicleCommand after ~/disarm'
        cmd = commands[-1]
        assert (cmd.command, cmd.param1, cmd.target_system) == (400, 0.0, 1)
        assert cmd.from_external
        assert node.count_publishers('/pose') == 0
    finally:
        c.close()
        codes = stop_processes([p])
    assert codes['px4_bridge'] == 0, p.log_tail()


# --- refusals ------------------------------------------------------------------------------------
def test_a_bridge_refuses_an_actuator_model_that_cannot_hover(env, tmp_path):
    argv = node_command(
        'px4_bridge',
        CONFIG / 'px4_thrust_torque.yaml',
        params={'actuators.max_thrust': 10.0, 'autostart': True},
    )
    p = start_node('px4_bridge', argv, env, tmp_path)
    try:
        rc = p.popen.wait(timeout=60)
    finally:
        stop_processes([p])
    assert rc == 2, p.log_tail()
    assert "parameter 'actuators.max_thrust'" in p.log_text() and '14.7' in p.log_text()


def test_a_bridge_without_px4_msgs_says_how_to_get_them(ros_env, tmp_path):
    env = dict(ros_env)
    env['XDG_CACHE_HOME'] = str(tmp_path / 'empty-cache')  # no vendored build there
    argv = node_command(
        'px4_bridge', CONFIG / 'px4_thrust_torque.yaml', params={'autostart': True}
    )
    p = start_node('px4_bridge', argv, env, tmp_path)
    try:
        rc = p.popen.wait(timeout=60)
    finally:
        stop_processes([p])
    assert rc == 2, p.log_tail()
    assert 'vtol-tracking interfaces build' in p.log_text()
