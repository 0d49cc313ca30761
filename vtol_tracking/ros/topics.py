"""THE topic table of a vtol_tracking run: name, type, QoS, frame, rate, who publishes.

Every node creates its publishers and subscriptions from these entries; the recorder's default
list (:mod:`vtol_tracking.bag.contract`), the launcher's monitor, the load generator, the tests
and the README's topic table read it too (test/test_readme.py's
``test_readme_tables_are_the_parameter_and_topic_tables`` keeps the README equal to
:func:`markdown_table`).

Names are relative (``pose``), so ``__ns:=/uav1`` and remaps apply, except the ROS-wide
``/clock`` and ``/diagnostics``. Frames are REP-103: world ENU-like (z up), body FLU.

No rclpy import at module level: the bag tools and the launcher read the table before (or
without) ROS. :meth:`Qos.profile` builds the rclpy ``QoSProfile`` when a node needs it.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Publisher history of the streams (2 s at 500 Hz). A reliable sample lost on the way (a
#: starved reader's full shared-memory port) is resent when the writer's next heartbeat brings
#: the reader's NACK: every 100 ms with config/fastdds_profile.xml, which the launcher and
#: sim.launch.py use; with Fast DDS's default 3 s a 500 Hz stream can lose it from this history.
#: Deeper costs speed: 2500 made lockstep 10 % slower.
STREAM_DEPTH = 1000

RECORD_KINDS = ('sensor', 'reliable', 'latched')


@dataclass(frozen=True)
class Qos:
    """A QoS profile, written without rclpy: keep-last ``depth`` messages, reliable or best
    effort, volatile or transient local."""

    reliable: bool
    depth: int
    transient_local: bool = False

    def __post_init__(self):
        if not (isinstance(self.depth, int) and self.depth >= 1):
            raise ValueError(f'Qos.depth: must be an integer >= 1, got {self.depth!r}')

    def profile(self):
        """The rclpy ``QoSProfile``."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self.depth,
            reliability=ReliabilityPolicy.RELIABLE
            if self.reliable
            else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL
            if self.transient_local
            else DurabilityPolicy.VOLATILE,
        )

    def describe(self) -> str:
        """'reliable, depth 1000, transient local' (for tables and logs)."""
        rel = 'reliable' if self.reliable else 'best effort'
        dur = ', transient local' if self.transient_local else ''
        return f'{rel}, depth {self.depth}{dur}'


#: pose / imu subscriptions of the controller: best effort matches best-effort and reliable
#: publishers (a mocap or MAVROS driver, the simulator).
SENSOR_IN = Qos(reliable=False, depth=5)
#: The same in ``mode: realtime``: the newest sample only, so a controller that falls behind
#: answers the latest pose (and sheds the rest) instead of working through a queue of stale ones.
SENSOR_LATEST = Qos(reliable=False, depth=1)
#: cmd/wrench and cmd/attitude_target as the bridges read them: the newest command, best effort.
#: A reliable reader makes the controller's writer keep, heartbeat and resend every command
#: (1.4 % of a core more for the controller at 500 Hz on C), and a late command is of no use to
#: a flight controller. The simulator reads cmd/wrench reliable: lockstep answers every pose.
COMMAND_LATEST = Qos(reliable=False, depth=1)
#: Streams (pose and imu of the simulator, cmd/wrench, controller/*, ground truth, /clock).
STREAM = Qos(reliable=True, depth=STREAM_DEPTH)
#: reference/*: a late joiner still gets the last samples.
REFERENCE = Qos(reliable=True, depth=STREAM_DEPTH, transient_local=True)
#: reference/* subscriptions for a plain volatile third-party reference source.
REFERENCE_VOLATILE = Qos(reliable=True, depth=10)
#: reference/path: the whole trajectory, latched.
LATCHED = Qos(reliable=True, depth=1, transient_local=True)
#: */status and /diagnostics: reliable, shallow.
STATUS = Qos(reliable=True, depth=10)
#: visualization/markers, controller/markers: reliable, shallow (RViz asks reliable, depth 5).
VISUALIZATION = Qos(reliable=True, depth=10)
#: /tf: what tf2_ros' TransformBroadcaster offers (DynamicBroadcasterQoS).
TF_QOS = Qos(reliable=True, depth=100)
#: PX4's uXRCE-DDS topics as PX4 publishes /fmu/out and subscribes /fmu/in: best effort,
#: volatile, shallow. The bridges subscribe /fmu/out so.
PX4_OUT = Qos(reliable=False, depth=5)
#: What the bridges publish on /fmu/in (PX4's ROS 2 examples: reliable, depth 10; PX4's
#: agent-side readers are best effort, which matches).
PX4_IN = Qos(reliable=True, depth=10)


@dataclass(frozen=True)
class Topic:
    """One topic of the run.

    name: ROS name (relative unless it starts with '/'); msgtype: 'pkg/msg/Type'; qos: what the
    publisher offers; subscribe: what subscribers in this package ask for, when it differs;
    frame, rate, publisher, what: prose for the README table; record: how the recorder
    subscribes before discovery ('sensor': at the first publisher, with what it offers;
    'reliable'; 'latched'), None = not recorded by default; stream: one message per (decimated)
    step, so a whole run has its last sample at the run's end.
    """

    name: str
    msgtype: str
    qos: Qos
    frame: str
    rate: str
    publisher: str
    what: str
    subscribe: Qos | None = None
    record: str | None = 'reliable'
    stream: bool = True

    def __post_init__(self):
        if not self.name or self.name.endswith('/') or ' ' in self.name:
            raise ValueError(f'topic name {self.name!r} is not a valid ROS topic name')
        if self.msgtype.count('/') != 2:
            raise ValueError(
                f"topic {self.name}: type {self.msgtype!r} must look like 'pkg/msg/Type'"
            )
        if self.record is not None and self.record not in RECORD_KINDS:
            raise ValueError(f'topic {self.name}: record must be one of {RECORD_KINDS} or None')

    @property
    def body_frame_header(self) -> bool:
        """The header's frame_id is ``body_frame`` (imu, cmd/wrench, ...), not ``world_frame``."""
        return self.frame.startswith(_B_NAME)

    @property
    def sub_qos(self) -> Qos:
        """What a subscriber in this package asks for."""
        return self.subscribe or self.qos

    def msg_class(self):
        """The rclpy message class (ImportError names the missing package)."""
        import importlib

        pkg, sub, name = self.msgtype.split('/')
        try:
            return getattr(importlib.import_module(f'{pkg}.{sub}'), name)
        except (ImportError, AttributeError) as exc:
            raise ImportError(f'message type {self.msgtype} is not installed ({exc})') from None


_B_NAME = '`body_frame`'
_W, _B = '`world_frame`', f'{_B_NAME} (FLU)'
_CR = 'control_rate (500 Hz in paper.yaml)'
_DEC = 'control_rate / diagnostics_decimation (100 Hz)'
_REF_RATE = (
    'reference_rate (25 Hz in paper.yaml, 100 Hz in the other configs), up to now + lookahead'
)

POSE = Topic(
    name='pose',
    msgtype='geometry_msgs/msg/PoseStamped',
    qos=STREAM,
    frame=f'{_W} (pose of `body_frame`)',
    rate=_CR,
    publisher='simulator, or a mocap / MAVROS / px4_bridge pose',
    what='measured pose',
    subscribe=SENSOR_IN,
    record='sensor',
)
IMU = Topic(
    name='imu',
    msgtype='sensor_msgs/msg/Imu',
    qos=STREAM,
    frame=_B,
    rate='imu_rate (500 Hz)',
    publisher='simulator, or a flight controller driver',
    what='gyro (the controller reads angular_velocity; linear_acceleration is specific force)',
    subscribe=SENSOR_IN,
    record='sensor',
)
REFERENCE_POSE = Topic(
    name='reference/pose',
    msgtype='geometry_msgs/msg/PoseStamped',
    qos=REFERENCE,
    frame=_W,
    rate=_REF_RATE,
    publisher='trajectory_generator',
    what='p_d (and the heading)',
)
REFERENCE_TWIST = Topic(
    name='reference/twist',
    msgtype='geometry_msgs/msg/TwistStamped',
    qos=REFERENCE,
    frame=_W,
    rate=_REF_RATE,
    publisher='trajectory_generator',
    what='p_dot_d (bags and RViz; the controller does not read it)',
)
REFERENCE_ACCEL = Topic(
    name='reference/accel',
    msgtype='geometry_msgs/msg/AccelStamped',
    qos=REFERENCE,
    frame=_W,
    rate=_REF_RATE,
    publisher='trajectory_generator',
    what='p_ddot_d',
)
REFERENCE_JERK = Topic(
    name='reference/jerk',
    msgtype='geometry_msgs/msg/Vector3Stamped',
    qos=REFERENCE,
    frame=_W,
    rate=_REF_RATE,
    publisher='trajectory_generator',
    what='p_d^(3)',
)
REFERENCE_SNAP = Topic(
    name='reference/snap',
    msgtype='geometry_msgs/msg/Vector3Stamped',
    qos=REFERENCE,
    frame=_W,
    rate=_REF_RATE,
    publisher='trajectory_generator',
    what='p_d^(4)',
)
REFERENCE_PATH = Topic(
    name='reference/path',
    msgtype='nav_msgs/msg/Path',
    qos=LATCHED,
    frame=_W,
    rate='once',
    publisher='trajectory_generator',
    what='the whole reference path',
    record='latched',
    stream=False,
)
CMD_WRENCH = Topic(
    name='cmd/wrench',
    msgtype='geometry_msgs/msg/WrenchStamped',
    qos=STREAM,
    frame=_B,
    rate='one per pose',
    publisher='controller',
    what=(
        'force.z = thrust (N), torque (N m); stamp = the pose it answers. The simulator '
        'subscribes reliable, depth 1000 (lockstep answers every pose)'
    ),
    subscribe=COMMAND_LATEST,
)
VELOCITY_ESTIMATE = Topic(
    name='controller/velocity_estimate',
    msgtype='geometry_msgs/msg/TwistStamped',
    qos=STREAM,
    frame=_W,
    rate=_DEC,
    publisher='controller',
    what="the observer's v_hat",
)
ATTITUDE_SETPOINT = Topic(
    name='controller/attitude_setpoint',
    msgtype='geometry_msgs/msg/QuaternionStamped',
    qos=STREAM,
    frame=_W,
    rate=_DEC,
    publisher='controller',
    what='Q_d',
)
ANGULAR_VELOCITY_SETPOINT = Topic(
    name='controller/angular_velocity_setpoint',
    msgtype='geometry_msgs/msg/Vector3Stamped',
    qos=STREAM,
    frame=_B,
    rate=_DEC,
    publisher='controller',
    what='omega_d',
)
POSITION_ERROR = Topic(
    name='controller/position_error',
    msgtype='geometry_msgs/msg/Vector3Stamped',
    qos=STREAM,
    frame=_W,
    rate=_DEC,
    publisher='controller',
    what='e = p - p_d',
)
CONTROLLER_PARAMETERS = Topic(
    name='controller/parameters',
    msgtype='rcl_interfaces/msg/ParameterEvent',
    qos=LATCHED,
    frame='-',
    rate='at configure and at every accepted change',
    publisher='controller',
    what='every parameter the controller runs with (what `vtol-tracking replay` reads back)',
    record='latched',
    stream=False,
)
CONTROLLER_STATUS = Topic(
    name='controller/status',
    msgtype='diagnostic_msgs/msg/DiagnosticArray',
    qos=STREAM,
    frame='-',
    rate='status_period (2 Hz)',
    publisher='controller',
    what='mode, input rates, step time, certificate margins, counters',
    stream=False,
)
SIMULATOR_STATUS = Topic(
    name='simulator/status',
    msgtype='diagnostic_msgs/msg/DiagnosticArray',
    qos=STREAM,
    frame='-',
    rate='status_period (2 Hz)',
    publisher='simulator',
    what='state, real-time factor, latency, counters',
    stream=False,
)
TRAJECTORY_GENERATOR_STATUS = Topic(
    name='trajectory_generator/status',
    msgtype='diagnostic_msgs/msg/DiagnosticArray',
    qos=STATUS,
    frame='-',
    rate='status_period (2 Hz)',
    publisher='trajectory_generator',
    what='running or held, samples published',
    stream=False,
)
RECORDER_STATUS = Topic(
    name='recorder/status',
    msgtype='diagnostic_msgs/msg/DiagnosticArray',
    qos=STREAM,
    frame='-',
    rate='status_period (1 Hz)',
    publisher='recorder',
    what='per-topic counts, matched publishers, last stamps',
    record=None,
    stream=False,
)
GROUND_TRUTH_ODOM = Topic(
    name='ground_truth/odom',
    msgtype='nav_msgs/msg/Odometry',
    qos=STREAM,
    frame=f'{_W} -> `body_frame`',
    rate='ground_truth_rate (100 Hz)',
    publisher='simulator',
    what='true state (twist in the child = body frame, as Odometry specifies); for evaluation',
)
ATTITUDE_TARGET = Topic(
    name='cmd/attitude_target',
    msgtype='sensor_msgs/msg/Imu',
    qos=STREAM,
    frame=_B,
    rate='one per pose (with publish_attitude_target)',
    publisher='controller',
    what=(
        'what the bridges fly in attitude mode: orientation = Q_d (body -> world), '
        'angular_velocity = omega_d, linear_acceleration = (0, 0, T/m) (the specific force asked '
        'for); stamp = the pose it answers'
    ),
    subscribe=COMMAND_LATEST,
)
DIAGNOSTICS = Topic(
    name='/diagnostics',
    msgtype='diagnostic_msgs/msg/DiagnosticArray',
    qos=STATUS,
    frame='-',
    rate='diagnostics_period (1 Hz)',
    publisher='every node',
    what="'<node>: <task>' statuses for rqt_robot_monitor and the diagnostic aggregator",
    record=None,
    stream=False,
)
MARKERS = Topic(
    name='visualization/markers',
    msgtype='visualization_msgs/msg/MarkerArray',
    qos=VISUALIZATION,
    frame='`world_frame`',
    rate='visualization_rate (25 Hz, sim time), sent only while subscribed',
    publisher='simulator',
    what=(
        'the vehicle (X frame, front rotors orange), its thrust arrow (length T/(m g) x 0.5 m), '
        'the trail flown, the reference path; needs no TF (vtol_tracking/ros/markers.py)'
    ),
    record=None,
    stream=False,
)
CONTROLLER_MARKERS = Topic(
    name='controller/markers',
    msgtype='visualization_msgs/msg/MarkerArray',
    qos=VISUALIZATION,
    frame='`world_frame`',
    rate='visualization_rate (25 Hz, sim time), sent only while subscribed',
    publisher='controller',
    what='p_d (sphere), the error line p_d -> p, Q_d as a translucent ghost body at p, a label',
    record=None,
    stream=False,
)
TF = Topic(
    name='/tf',
    msgtype='tf2_msgs/msg/TFMessage',
    qos=TF_QOS,
    frame='`world_frame` -> `body_frame`',
    rate='visualization_rate (25 Hz, sim time)',
    publisher='simulator, where tf2_msgs is importable (`make interfaces`)',
    what="the true pose as tf2_ros' TransformBroadcaster sends it; RViz needs it for body-frame "
    'messages (imu, cmd/wrench)',
    record=None,
    stream=False,
)
CLOCK = Topic(
    name='/clock',
    msgtype='rosgraph_msgs/msg/Clock',
    qos=STREAM,
    frame='-',
    rate='every clock_decimation control steps',
    publisher='simulator',
    what='simulated time',
    record='sensor',
)

# --- the bridges and the simulated autopilot (default names: the bridges take them as
# parameters, px4.* and mavros.*; PX4 1.16 topic names, see interfaces/README.md) -------------
_PX4 = 'simulator (autopilot: px4), or PX4 through the uXRCE-DDS agent'
_FRD = 'NED world, body FRD'
VEHICLE_ODOMETRY = Topic(
    name='/fmu/out/vehicle_odometry',
    msgtype='px4_msgs/msg/VehicleOdometry',
    qos=PX4_OUT,
    frame=f'{_FRD}; q (w, x, y, z) body -> world',
    rate="EKF2's, at most 100 Hz with PX4's default dds_topics.yaml; the simulator: control_rate",
    publisher=_PX4,
    what='position, attitude (and velocity, which the bridge ignores); px4_bridge turns it into '
    'pose',
    record=None,
)
VEHICLE_ANGULAR_VELOCITY = Topic(
    name='/fmu/out/vehicle_angular_velocity',
    msgtype='px4_msgs/msg/VehicleAngularVelocity',
    qos=PX4_OUT,
    frame='body FRD',
    rate="not in PX4's default dds_topics.yaml (add it); the simulator: imu_rate",
    publisher=_PX4,
    what='bias-corrected gyro; px4_bridge turns it into imu',
    record=None,
)
VEHICLE_STATUS = Topic(
    name='/fmu/out/vehicle_status_v1',
    msgtype='px4_msgs/msg/VehicleStatus',
    qos=PX4_OUT,
    frame='-',
    rate='5 Hz and on change',
    publisher=_PX4,
    what='arming_state, nav_state, failsafe (px4_bridge/status shows them)',
    record=None,
    stream=False,
)
VEHICLE_COMMAND_ACK = Topic(
    name='/fmu/out/vehicle_command_ack',
    msgtype='px4_msgs/msg/VehicleCommandAck',
    qos=PX4_OUT,
    frame='-',
    rate='one per command',
    publisher=_PX4,
    what="the answer to px4_bridge's arm, disarm and offboard commands",
    record=None,
    stream=False,
)
VEHICLE_THRUST_SETPOINT = Topic(
    name='/fmu/in/vehicle_thrust_setpoint',
    msgtype='px4_msgs/msg/VehicleThrustSetpoint',
    qos=PX4_IN,
    frame='body FRD, normalized',
    rate='one per cmd/wrench (output_mode thrust_torque)',
    publisher='px4_bridge',
    what='(0, 0, -T / actuators.max_thrust) in [-1, 1]; timestamp_sample = the pose it answers',
    subscribe=PX4_OUT,
    record=None,
)
VEHICLE_TORQUE_SETPOINT = Topic(
    name='/fmu/in/vehicle_torque_setpoint',
    msgtype='px4_msgs/msg/VehicleTorqueSetpoint',
    qos=PX4_IN,
    frame='body FRD, normalized',
    rate='one per cmd/wrench (output_mode thrust_torque)',
    publisher='px4_bridge',
    what='tau_i / actuators.max_torque_i in [-1, 1]; timestamp_sample = the pose it answers',
    subscribe=PX4_OUT,
    record=None,
)
VEHICLE_ATTITUDE_SETPOINT = Topic(
    name='/fmu/in/vehicle_attitude_setpoint',
    msgtype='px4_msgs/msg/VehicleAttitudeSetpoint',
    qos=PX4_IN,
    frame=f'{_FRD}; q_d (w, x, y, z) body -> world',
    rate='one per cmd/attitude_target (output_mode attitude)',
    publisher='px4_bridge',
    what='q_d = Q_d, thrust_body = (0, 0, -T / max_thrust), yaw_sp_move_rate from omega_d',
    subscribe=PX4_OUT,
    record=None,
)
OFFBOARD_CONTROL_MODE = Topic(
    name='/fmu/in/offboard_control_mode',
    msgtype='px4_msgs/msg/OffboardControlMode',
    qos=PX4_IN,
    frame='-',
    rate='offboard_rate (20 Hz) of the node clock, with the setpoints, while active',
    publisher='px4_bridge',
    what='thrust_and_torque or attitude: the proof of life PX4 needs to stay in Offboard',
    subscribe=PX4_OUT,
    record=None,
    stream=False,
)
VEHICLE_COMMAND = Topic(
    name='/fmu/in/vehicle_command',
    msgtype='px4_msgs/msg/VehicleCommand',
    qos=PX4_IN,
    frame='-',
    rate='on ~/arm, ~/disarm, ~/offboard',
    publisher='px4_bridge',
    what='VEHICLE_CMD_COMPONENT_ARM_DISARM (400), VEHICLE_CMD_DO_SET_MODE (176) to Offboard',
    subscribe=PX4_OUT,
    record=None,
    stream=False,
)
MAVROS_ATTITUDE_TARGET = Topic(
    name='mavros/setpoint_raw/attitude',
    msgtype='mavros_msgs/msg/AttitudeTarget',
    qos=PX4_IN,
    frame='body FLU -> world ENU (MAVROS converts to NED/FRD)',
    rate='one per cmd/attitude_target',
    publisher='mavros_bridge',
    what='orientation = Q_d, body_rate = omega_d, thrust = T / max_thrust in [0, 1], '
    'type_mask 0 (rates used); stamp = the pose it answers',
    record=None,
)
MAVROS_STATE = Topic(
    name='mavros/state',
    msgtype='mavros_msgs/msg/State',
    qos=STATUS,
    frame='-',
    rate='1 Hz and on change',
    publisher='MAVROS, or the simulator (autopilot: mavros)',
    what='armed, mode (OFFBOARD, POSCTL, AUTO.LAND, ...); mavros_bridge/status shows them',
    record=None,
    stream=False,
)
PX4_BRIDGE_STATUS = Topic(
    name='px4_bridge/status',
    msgtype='diagnostic_msgs/msg/DiagnosticArray',
    qos=STREAM,
    frame='-',
    rate='status_period (2 Hz)',
    publisher='px4_bridge',
    what='lifecycle, output mode, PX4 arming and nav_state, last command result, rates, '
    'clipped setpoints',
    record=None,
    stream=False,
)
MAVROS_BRIDGE_STATUS = Topic(
    name='mavros_bridge/status',
    msgtype='diagnostic_msgs/msg/DiagnosticArray',
    qos=STREAM,
    frame='-',
    rate='status_period (2 Hz)',
    publisher='mavros_bridge',
    what='lifecycle, MAVROS armed and mode, rates, clipped thrust',
    record=None,
    stream=False,
)

#: Every topic, in recording order.
TOPICS: tuple[Topic, ...] = (
    POSE,
    IMU,
    REFERENCE_POSE,
    REFERENCE_TWIST,
    REFERENCE_ACCEL,
    REFERENCE_JERK,
    REFERENCE_SNAP,
    REFERENCE_PATH,
    CMD_WRENCH,
    ATTITUDE_TARGET,
    VELOCITY_ESTIMATE,
    ATTITUDE_SETPOINT,
    ANGULAR_VELOCITY_SETPOINT,
    POSITION_ERROR,
    CONTROLLER_PARAMETERS,
    CONTROLLER_STATUS,
    SIMULATOR_STATUS,
    TRAJECTORY_GENERATOR_STATUS,
    GROUND_TRUTH_ODOM,
    CLOCK,
    RECORDER_STATUS,
    DIAGNOSTICS,
    MARKERS,
    CONTROLLER_MARKERS,
    TF,
    VEHICLE_ODOMETRY,
    VEHICLE_ANGULAR_VELOCITY,
    VEHICLE_STATUS,
    VEHICLE_COMMAND_ACK,
    VEHICLE_THRUST_SETPOINT,
    VEHICLE_TORQUE_SETPOINT,
    VEHICLE_ATTITUDE_SETPOINT,
    OFFBOARD_CONTROL_MODE,
    VEHICLE_COMMAND,
    MAVROS_ATTITUDE_TARGET,
    MAVROS_STATE,
    PX4_BRIDGE_STATUS,
    MAVROS_BRIDGE_STATUS,
)
BY_NAME: dict[str, Topic] = {t.name: t for t in TOPICS}


def lookup(name: str) -> Topic | None:
    """The entry for ``name``: relative as in the table, or resolved (ending in /<name>)."""
    if name in BY_NAME:
        return BY_NAME[name]
    for t in TOPICS:
        if not t.name.startswith('/') and name.endswith('/' + t.name):
            return t
    return None


def markdown_table(topics=TOPICS) -> str:
    """The README's topic table (name, type, QoS, frame, rate, publisher: what)."""
    out = [
        '| topic | type | QoS | frame | rate | published by: what |',
        '|---|---|---|---|---|---|',
    ]
    for t in topics:
        q = t.qos.describe()
        if t.subscribe is not None:
            q += f'; subscribed {t.subscribe.describe()}'
            if t.subscribe is SENSOR_IN:
                q += f' (mode realtime: depth {SENSOR_LATEST.depth})'
            elif t.subscribe is COMMAND_LATEST:
                q += ' by the bridges'
        out.append(
            f'| `{t.name}` | {t.msgtype.replace("/msg/", "/")} | {q} | {t.frame} | {t.rate} '
            f'| {t.publisher}: {t.what} |'
        )
    return '\n'.join(out)
