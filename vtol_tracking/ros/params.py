"""Declare, validate and read the nodes' ROS parameters from one source of truth.

The shared parameters come from :data:`vtol_tracking.config.PARAMETERS` (gains, vehicle, plant,
initial state, rates, frames), the trajectory parameters from
:func:`vtol_tracking.core.trajectory.parameter_specs` (declared per trajectory type), and the
node-specific ones (mode, executor, timeouts, ...) from :data:`NODE_PARAMETERS` below, written
with the same :class:`~vtol_tracking.config.ParamSpec`.

Every parameter is declared with a ``ParameterDescriptor`` (description with unit,
FloatingPointRange / IntegerRange for scalars, ``additional_constraints`` for arrays and
choices, ``read_only`` for what is unsafe to change in flight). Values are validated *before*
they are declared, so a bad params file gives one :class:`ParameterError` whose message names
the parameter; the nodes turn it into a non-zero exit code.
"""

from __future__ import annotations

import array
import math
from typing import Iterable, Mapping

from ..config import PARAMETERS, ParamSpec
from ..core import trajectory as traj_mod
from ..errors import ParameterError
from . import topics as _topics

CONTROLLER, SIMULATOR, TRAJECTORY_GENERATOR = 'controller', 'simulator', 'trajectory_generator'
PX4_BRIDGE, MAVROS_BRIDGE = 'px4_bridge', 'mavros_bridge'
NODES = (CONTROLLER, SIMULATOR, TRAJECTORY_GENERATOR, PX4_BRIDGE, MAVROS_BRIDGE)
_ALL = NODES
_BRIDGES = (PX4_BRIDGE, MAVROS_BRIDGE)


def _topic(key: str, topic: _topics.Topic, what: str, nodes: tuple) -> ParamSpec:
    """A topic-name parameter whose default is the topic table's name."""
    return ParamSpec(key, topic.name, f'topic name: {what}', read_only=True, nodes=nodes)


_PX4_SIM = (PX4_BRIDGE, SIMULATOR)
_MAVROS_SIM = (MAVROS_BRIDGE, SIMULATOR)

#: Node-specific parameters (the shared ones are vtol_tracking.config.PARAMETERS).
NODE_PARAMETERS: tuple = (
    ParamSpec(
        'mode',
        'lockstep',
        "'lockstep': the simulator advances only after the wrench answering the latest pose "
        'arrived and the controller waits (bounded by sync_timeout) for the imu and reference '
        "sample of each pose stamp - deterministic, as fast as DDS allows; 'realtime': paced "
        'by the wall clock, latest wrench held (ZOH), latest samples extrapolated',
        read_only=True,
        nodes=(CONTROLLER, SIMULATOR),
    ),
    ParamSpec(
        'executor',
        'events',
        "rclpy executor: 'events' (rclpy.experimental.EventsExecutor, faster) or 'single' "
        '(SingleThreadedExecutor)',
        read_only=True,
        nodes=_ALL,
    ),
    ParamSpec(
        'realtime_priority',
        0,
        'SCHED_FIFO priority (1-99) of every thread of the node, as `chrt -a -f` sets it (what '
        "ros2_control's thread_priority does); 0 = the normal scheduler. It needs CAP_SYS_NICE "
        'or an rtprio limit (`ulimit -r`); without them the node warns and runs normally',
        '',
        0,
        99,
        read_only=True,
        nodes=(CONTROLLER, *_BRIDGES),
    ),
    ParamSpec(
        'cpu_affinity',
        '',
        "the CPUs every thread of the node runs on, a taskset list ('1', '0,2', '2-3'), as "
        '`taskset -a -c` sets it: the executor and the DDS threads that feed it share them. '
        "'' = no pinning. A CPU the process may not use: the node warns and runs unpinned",
        read_only=True,
        nodes=(CONTROLLER, *_BRIDGES),
    ),
    ParamSpec(
        'raw_io',
        True,
        'hot-path topics are read and written as CDR bytes (raw subscriptions, publish(bytes)) '
        'instead of rclpy message objects; same bytes on the wire, several times less CPU',
        read_only=True,
        nodes=_ALL,
    ),
    # trajectory_generator
    ParamSpec(
        'lookahead',
        0.01,
        'publish reference samples stamped up to now + lookahead (a preview; keeps the '
        'reference off the critical path of the lockstep loop)',
        's',
        0.0,
        10.0,
        True,
        (TRAJECTORY_GENERATOR,),
    ),
    ParamSpec(
        'autostart',
        True,
        'controller: configure and activate at start (lifecycle; false: wait for `ros2 '
        'lifecycle set`); trajectory_generator: start the trajectory at once (false: hold the '
        'start point until ~/start); bridges: configure and activate at start',
        read_only=True,
        nodes=(CONTROLLER, TRAJECTORY_GENERATOR, *_BRIDGES),
    ),
    ParamSpec(
        'path_duration',
        0.0,
        'span of reference/path from trajectory time 0; 0 = auto (one period of periodic '
        'families, the whole of waypoints, capped at 600 s)',
        's',
        0.0,
        1e5,
        True,
        (TRAJECTORY_GENERATOR,),
    ),
    ParamSpec(
        'path_samples',
        500,
        'poses in reference/path',
        '',
        2,
        100000,
        True,
        (TRAJECTORY_GENERATOR,),
    ),
    # controller
    ParamSpec(
        'sync_timeout',
        2.0,
        'lockstep: longest wall-clock wait for the imu and reference samples of a pose stamp '
        'before computing with the latest ones (extrapolated) and reporting it',
        's',
        1e-3,
        3600.0,
        True,
        (CONTROLLER,),
    ),
    ParamSpec(
        'diagnostics_decimation',
        5,
        'publish controller/* (all but status) on every N-th control step',
        '',
        1,
        1000000,
        False,
        (CONTROLLER,),
    ),
    ParamSpec(
        'status_period',
        0.5,
        'controller/status, simulator/status and <bridge>/status period (wall clock)',
        's',
        0.05,
        3600.0,
        True,
        (CONTROLLER, SIMULATOR, *_BRIDGES),
    ),
    ParamSpec(
        'require_certificate',
        True,
        'refuse to start, and reject gain changes, when the gain certificate (Assumption 1, '
        'condition (36), sampling) is not valid, and go to HOLD when the measured pose rate '
        'voids it; false: warn only',
        read_only=True,
        nodes=(CONTROLLER,),
    ),
    ParamSpec(
        'controller_type',
        'velocity_free',
        "'velocity_free': the paper's law; 'geometric': the geometric SE(3) controller of Lee et "
        'al. (2010) on velocity differentiated from the pose (the usual mocap-only practice, '
        'for comparisons; it subscribes to no velocity either)',
        read_only=True,
        nodes=(CONTROLLER,),
    ),
    ParamSpec(
        'reference_source',
        'topics',
        "'topics': the reference/* topics of a trajectory_generator; 'internal': the "
        'controller evaluates its own trajectory.* at each pose stamp (~/start, ~/hold as the '
        "generator's)",
        read_only=True,
        nodes=(CONTROLLER,),
    ),
    ParamSpec(
        'final_command',
        'zero',
        "what the controller sends last (deactivate, SIGINT, SIGTERM): 'zero' (zero thrust "
        "and torque) or 'hover' (hover thrust m g, zero torque)",
        read_only=True,
        nodes=(CONTROLLER,),
    ),
    ParamSpec(
        'publish_attitude_target',
        False,
        'also publish cmd/attitude_target (Q_d, omega_d, T/m) at every step, for the PX4 '
        '(attitude mode) and MAVROS bridges',
        read_only=True,
        nodes=(CONTROLLER,),
    ),
    ParamSpec(
        'refuse_multiple_publishers',
        False,
        'more than one publisher on pose, imu or a reference topic: warn (false) or also '
        'refuse those inputs, which sends the controller to HOLD (true)',
        read_only=True,
        nodes=(CONTROLLER,),
    ),
    ParamSpec(
        'diagnostics_period',
        1.0,
        '/diagnostics period (wall clock)',
        's',
        0.05,
        3600.0,
        True,
        (CONTROLLER, SIMULATOR, *_BRIDGES),
    ),
    ParamSpec(
        'visualization_rate',
        25.0,
        'visualization/markers (simulator: vehicle, thrust, trail, reference path; and /tf where '
        'tf2_msgs is importable) and controller/markers (p_d, Q_d ghost, error line) rate, sim '
        'time; 0 = off',
        'Hz',
        0.0,
        1000.0,
        True,
        (CONTROLLER, SIMULATOR),
    ),
    ParamSpec(
        'reference_durability',
        'transient_local',
        "durability of the reference/* subscriptions: 'transient_local' (gets the last samples "
        'when joining late; needs a transient-local publisher such as trajectory_generator) or '
        "'volatile' (matches any reliable publisher)",
        read_only=True,
        nodes=(CONTROLLER,),
    ),
    # simulator
    ParamSpec(
        'stop_time',
        0.0,
        'stop and exit (code 0) when simulated time reaches this; 0 = run forever',
        's',
        0.0,
        1e7,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'wrench_timeout',
        10.0,
        'lockstep: stop with an error when no wrench answers the latest pose '
        'within this wall time',
        's',
        0.01,
        3600.0,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'start_timeout',
        60.0,
        'wall time to wait at start for the controller '
        '(pose/imu subscribers, cmd/wrench publisher) '
        'and, with wait_for_reference, the trajectory generator; 0 = wait for ever',
        's',
        0.0,
        3600.0,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'wait_for_reference',
        True,
        'at start, also wait for a reference/snap publisher (the trajectory generator)',
        read_only=True,
        nodes=(SIMULATOR,),
    ),
    ParamSpec(
        'wait_for_imu',
        True,
        'at start, also wait for an imu subscriber (false for a controller with '
        'angular_velocity_source: pose, which has none)',
        read_only=True,
        nodes=(SIMULATOR,),
    ),
    ParamSpec(
        'resend_period',
        0.2,
        'lockstep: re-publish the latest pose and imu (same stamps) when unanswered this long '
        '(recovers a best-effort sample lost at start)',
        's',
        0.01,
        3600.0,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'wait_for',
        '',
        "at start, also wait until these topics have subscribers: comma-separated 'topic' (>= 1) "
        "or 'topic=N' (>= N) entries, e.g. 'cmd/wrench=2' when a recorder listens too",
        read_only=True,
        nodes=(SIMULATOR,),
    ),
    ParamSpec(
        'ground_truth_rate',
        100.0,
        'ground_truth/odom rate (sim time); 0 = off',
        'Hz',
        0.0,
        1e5,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'clock_decimation',
        1,
        'publish /clock on every N-th control step (the nodes only need it for timers and '
        'the trajectory generator; lookahead must cover N control periods)',
        '',
        1,
        10000,
        True,
        (SIMULATOR,),
    ),
    # --- the bridges (vtol_tracking.nodes.px4_bridge, mavros_bridge) ---
    ParamSpec(
        'output_mode',
        'thrust_torque',
        "px4_bridge: 'thrust_torque' (cmd/wrench -> normalized VehicleThrustSetpoint and "
        "VehicleTorqueSetpoint: Theorem 1's loop, up to the actuator model) or 'attitude' "
        '(cmd/attitude_target -> VehicleAttitudeSetpoint: PX4 flies the attitude)',
        read_only=True,
        nodes=(PX4_BRIDGE,),
    ),
    ParamSpec(
        'pose_source',
        'odometry',
        "px4_bridge: 'odometry' (publish pose from vehicle_odometry) or 'external' (the "
        'controller takes pose from mocap directly; the bridge publishes imu only)',
        read_only=True,
        nodes=(PX4_BRIDGE,),
    ),
    ParamSpec(
        'imu_source',
        'angular_velocity',
        "px4_bridge: imu.angular_velocity from 'angular_velocity' (vehicle_angular_velocity, "
        "the gyro; add it to PX4's dds_topics.yaml) or 'odometry' "
        '(vehicle_odometry.angular_velocity, at the odometry rate)',
        read_only=True,
        nodes=(PX4_BRIDGE,),
    ),
    ParamSpec(
        'measurement_stamp',
        'sample',
        "px4_bridge: stamp pose and imu with PX4's timestamp_sample ('sample': the agent's "
        "clock when PX4's UXRCE_DDS_SYNCT timesync is on; exact in simulation) or with the "
        "node's clock at receipt ('receipt')",
        read_only=True,
        nodes=(PX4_BRIDGE,),
    ),
    ParamSpec(
        'setpoint_timestamp',
        'clock',
        "px4_bridge: the timestamp of every message to PX4: 'clock' (the node's clock in us, "
        "as PX4's ROS 2 examples; real vehicles) or 'command' (the stamp of the command, i.e. "
        'of the pose it answers: exact in lockstep); timestamp_sample is always the command '
        'stamp',
        read_only=True,
        nodes=(PX4_BRIDGE,),
    ),
    ParamSpec(
        'offboard_rate',
        20.0,
        'px4_bridge: OffboardControlMode rate, sent with the setpoints while active (PX4 needs '
        '> 2 Hz; COM_OF_LOSS_T after the last one it falls back)',
        'Hz',
        10.0,
        1000.0,
        True,
        (PX4_BRIDGE,),
    ),
    ParamSpec(
        'final_setpoint',
        'hover',
        'the last setpoint a bridge sends on deactivate, SIGINT or SIGTERM before it stops the '
        "stream: 'hover' (hover thrust vehicle.mass * vehicle.gravity; zero torque, or the "
        "level attitude at the last heading) or 'zero' (zero thrust)",
        read_only=True,
        nodes=_BRIDGES,
    ),
    ParamSpec(
        'body_rates',
        True,
        'mavros_bridge: send omega_d in AttitudeTarget.body_rate (type_mask 0); false: ignore '
        'the rates (type_mask 7)',
        read_only=True,
        nodes=(MAVROS_BRIDGE,),
    ),
    ParamSpec(
        'px4.system_id',
        1,
        "px4_bridge: VehicleCommand.target_system (PX4's MAV_SYS_ID)",
        '',
        1,
        255,
        True,
        (PX4_BRIDGE,),
    ),
    ParamSpec(
        'actuators.max_thrust',
        30.0,
        "collective thrust at normalized thrust 1 (PX4: the allocator's thrust scale; "
        'ArduPilot: full throttle); measure it (docs/flying.md)',
        'N',
        1e-3,
        1e5,
        True,
        (*_BRIDGES, SIMULATOR),
    ),
    ParamSpec(
        'actuators.max_torque',
        [1.0, 1.0, 0.5],
        'body torques about x, y, z at normalized torque 1; measure them (docs/flying.md)',
        'N m',
        1e-6,
        1e5,
        True,
        (*_BRIDGES, SIMULATOR),
    ),
    ParamSpec(
        'actuators.thr_mdl_fac',
        0.0,
        "PX4's THR_MDL_FAC (ArduPilot: MOT_THST_EXPO), the motors' thrust curve; PX4 applies "
        'it after allocation, so the setpoints stay linear in thrust: set it equal to the '
        "autopilot's (the status shows the motor signal it implies at hover)",
        '',
        0.0,
        1.0,
        True,
        (*_BRIDGES, SIMULATOR),
    ),
    _topic('px4.vehicle_odometry', _topics.VEHICLE_ODOMETRY, 'VehicleOdometry', _PX4_SIM),
    _topic(
        'px4.vehicle_angular_velocity',
        _topics.VEHICLE_ANGULAR_VELOCITY,
        'VehicleAngularVelocity',
        _PX4_SIM,
    ),
    _topic(
        'px4.vehicle_status',
        _topics.VEHICLE_STATUS,
        'VehicleStatus (PX4 1.16: _v1; 1.18: _v4)',
        _PX4_SIM,
    ),
    _topic('px4.vehicle_command_ack', _topics.VEHICLE_COMMAND_ACK, 'VehicleCommandAck', _PX4_SIM),
    _topic(
        'px4.vehicle_thrust_setpoint',
        _topics.VEHICLE_THRUST_SETPOINT,
        'VehicleThrustSetpoint',
        _PX4_SIM,
    ),
    _topic(
        'px4.vehicle_torque_setpoint',
        _topics.VEHICLE_TORQUE_SETPOINT,
        'VehicleTorqueSetpoint',
        _PX4_SIM,
    ),
    _topic(
        'px4.vehicle_attitude_setpoint',
        _topics.VEHICLE_ATTITUDE_SETPOINT,
        'VehicleAttitudeSetpoint (PX4 1.17+: _v1)',
        _PX4_SIM,
    ),
    _topic(
        'px4.offboard_control_mode',
        _topics.OFFBOARD_CONTROL_MODE,
        'OffboardControlMode',
        _PX4_SIM,
    ),
    _topic('px4.vehicle_command', _topics.VEHICLE_COMMAND, 'VehicleCommand', _PX4_SIM),
    _topic(
        'mavros.attitude_target',
        _topics.MAVROS_ATTITUDE_TARGET,
        'mavros_msgs/AttitudeTarget',
        _MAVROS_SIM,
    ),
    _topic('mavros.state', _topics.MAVROS_STATE, 'mavros_msgs/State', _MAVROS_SIM),
    # --- the simulated autopilot (vtol_tracking.nodes.sim_autopilot, core.autopilot) ---
    ParamSpec(
        'autopilot.type',
        'none',
        "'none' (the simulator takes cmd/wrench), 'px4' (it is PX4 behind uXRCE-DDS: "
        'vehicle_odometry and vehicle_angular_velocity out, normalized setpoints through '
        "actuators.* and OffboardControlMode in) or 'mavros' (PX4 behind MAVROS: pose and "
        'imu out, AttitudeTarget in, a simple attitude loop)',
        read_only=True,
        nodes=(SIMULATOR,),
    ),
    ParamSpec(
        'autopilot.start',
        'offboard',
        "'offboard': armed, Offboard selected (it engages once the stream is there: the "
        "vehicle starts in the air); 'disarmed': waits for the arm and Offboard commands "
        '(px4), the plant held at its initial state meanwhile',
        read_only=True,
        nodes=(SIMULATOR,),
    ),
    ParamSpec(
        'autopilot.offboard_loss_timeout',
        1.0,
        "PX4's COM_OF_LOSS_T: Offboard needs an OffboardControlMode (MAVROS: a setpoint) "
        'younger than this',
        's',
        0.01,
        60.0,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'autopilot.offboard_loss_action',
        'position',
        "PX4's COM_OBL_RC_ACT, by name: position (0), altitude (1), stabilized (2), land (4), "
        'hold (5), terminate (6), disarm (7); flown with the sticks centred',
        read_only=True,
        nodes=(SIMULATOR,),
    ),
    ParamSpec(
        'autopilot.land_speed',
        0.7,
        "PX4's MPC_LAND_SPEED (offboard_loss_action land)",
        'm/s',
        0.05,
        10.0,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'autopilot.motor_time_constant',
        0.02,
        'first-order lag of thrust and torque behind the decoded setpoints (faults.'
        'motor_time_constant must then be 0)',
        's',
        0.0,
        1.0,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'autopilot.attitude_p',
        [6.5, 6.5, 2.8],
        "attitude loop gains (PX4's MC_ROLL_P, MC_PITCH_P, MC_YAW_P): body rate setpoint per "
        'rad of attitude error (attitude mode, mavros, fallbacks)',
        '1/s',
        1e-3,
        1e3,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'autopilot.rate_bandwidth',
        [25.0, 25.0, 12.0],
        'rate loop bandwidth per body axis (torque = J k (omega_sp - omega))',
        '1/s',
        1e-3,
        1e4,
        True,
        (SIMULATOR,),
    ),
    ParamSpec(
        'autopilot.mocap_pose',
        False,
        'px4: also publish pose (REP-103, as a mocap system would), for px4_bridge '
        'pose_source: external',
        read_only=True,
        nodes=(SIMULATOR,),
    ),
)

#: Allowed values of string parameters.
CHOICES: dict = {
    'mode': ('lockstep', 'realtime'),
    'executor': ('events', 'single'),
    'reference_durability': ('transient_local', 'volatile'),
    'reference_source': ('topics', 'internal'),
    'controller_type': ('velocity_free', 'geometric'),
    'final_command': ('zero', 'hover'),
    'angular_velocity_source': ('imu', 'pose'),
    'failsafe.action': ('land', 'cut'),
    'output_mode': ('thrust_torque', 'attitude'),
    'pose_source': ('odometry', 'external'),
    'imu_source': ('angular_velocity', 'odometry'),
    'measurement_stamp': ('sample', 'receipt'),
    'setpoint_timestamp': ('clock', 'command'),
    'final_setpoint': ('hover', 'zero'),
    'autopilot.type': ('none', 'px4', 'mavros'),
    'autopilot.start': ('offboard', 'disarmed'),
    'autopilot.offboard_loss_action': (
        'position',
        'altitude',
        'stabilized',
        'land',
        'hold',
        'terminate',
        'disarm',
    ),
}

#: Key prefixes where an unknown key is almost certainly a typo: reject it.
STRICT_PREFIXES = (
    'gains.',
    'vehicle.',
    'plant.',
    'initial.',
    'trajectory.',
    'limits.',
    'checks.',
    'failsafe.',
    'faults.',
    'angular_velocity.',
    'actuators.',
    'px4.',
    'mavros.',
    'autopilot.',
)
#: Parameters rclpy declares itself, or that belong to the ROS tooling.
_BUILTIN_PREFIXES = ('qos_overrides.',)
_BUILTIN = {'use_sim_time', 'start_type_description_service', 'start_parameter_event_publisher'}

ALL_SPECS: tuple = tuple(PARAMETERS) + NODE_PARAMETERS
SPEC_BY_NAME: dict = {s.name: s for s in ALL_SPECS}

# --- the recorder ------------------------------------------------------------------------------
RECORDER = 'recorder'
_REC = (RECORDER,)
#: The recorder's parameters (vtol_tracking.bag.record.config_from_parameters reads them). It
#: declares no shared parameter: its 'scenario', 'executor' and 'status_period' are its own
#: (other defaults), so they stay out of SPEC_BY_NAME, which the control nodes look up.
RECORDER_PARAMETERS: tuple = (
    ParamSpec(
        'topics',
        [t.name for t in _topics.TOPICS if t.record is not None],
        "topics to record: 'name' (relative names follow the namespace) or 'name:pkg/msg/Type'",
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'extra_topics',
        [],
        'more topics, added to topics (same syntax)',
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'all_topics',
        False,
        'also record every topic that appears on the graph',
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec('exclude', [], 'topic globs never recorded', read_only=True, nodes=_REC),
    ParamSpec(
        'output',
        '',
        "bag directory; '' = bags/<scenario>[_<namespace>]-<UTC YYYYmmddTHHMMSSZ>",
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'scenario',
        'run',
        'scenario (config) name used in the default output directory',
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'timestamp_source',
        'receive',
        "log time of a message: 'receive' (ROS time at reception; sim time with use_sim_time) "
        "or 'header' (its header stamp)",
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'profile',
        'full',
        "rate-limit profile: 'full' (everything), 'compact' (a 40 s paper run in a few MB) or "
        "'replay' (the controller's inputs and commands whole, the rest thinned)",
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'max_rates',
        [],
        "per-topic rate limits 'glob=Hz' (0 = unlimited); override the profile",
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'compression',
        'zstd',
        "MCAP chunk compression: 'zstd' or 'none'",
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'chunk_size',
        768 * 1024,
        'MCAP chunk size, uncompressed messages',
        'bytes',
        1024,
        1 << 30,
        True,
        _REC,
    ),
    ParamSpec(
        'flush_interval',
        1.0,
        'longest a message stays in memory before its chunk is written',
        's',
        0.01,
        3600.0,
        True,
        _REC,
    ),
    ParamSpec(
        'reorder_window',
        2.0,
        'longest span of log time held back to write late messages (header stamps of '
        'interleaved topics) in log-time order; 0 = sort within each chunk only',
        's',
        0.0,
        3600.0,
        True,
        _REC,
    ),
    ParamSpec(
        'fsync',
        False,
        'fsync every chunk (power-loss safety; costs I/O)',
        read_only=True,
        nodes=_REC,
    ),
    ParamSpec(
        'queue_depth',
        1000,
        'history depth of each subscription, messages',
        '',
        1,
        1000000,
        True,
        _REC,
    ),
    ParamSpec(
        'discovery_period',
        0.5,
        'time between graph scans for new publishers and topics',
        's',
        0.01,
        60.0,
        True,
        _REC,
    ),
    ParamSpec(
        'status_period', 1.0, 'recorder/status period (wall clock)', 's', 0.05, 3600.0, True, _REC
    ),
    # not 'duration': the scenario files set that for the whole run (/** ros__parameters)
    ParamSpec(
        'max_duration',
        0.0,
        'recording time (ROS time) after which the recorder stops; 0 = until a signal',
        's',
        0.0,
        1e9,
        True,
        _REC,
    ),
    ParamSpec(
        'executor',
        'events',
        "rclpy executor: 'events' (rclpy.experimental.EventsExecutor) or 'single' "
        '(SingleThreadedExecutor)',
        read_only=True,
        nodes=_REC,
    ),
)


def specs_for(node_kind: str) -> list:
    """The ParamSpecs a node declares (shared + node-specific), in table order."""
    if node_kind == RECORDER:
        return list(RECORDER_PARAMETERS)
    if node_kind not in NODES:
        raise ValueError(f'unknown node kind {node_kind!r}')
    return [s for s in ALL_SPECS if node_kind in s.nodes]


# --- types -------------------------------------------------------------------------------------
def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


#: Parameters whose value is a list of strings (an empty default does not tell).
STRING_ARRAYS: set = set()
STRING_ARRAYS.update(('extra_topics', 'exclude', 'max_rates'))  # the recorder's
#: String parameters that YAML and ``-p name:=1`` may give as an integer (one CPU).
INTEGER_STRINGS: set = {'cpu_affinity'}


def _kind(default, name: str = '') -> str:
    if name in STRING_ARRAYS or (
        isinstance(default, (list, tuple)) and default and all(isinstance(x, str) for x in default)
    ):
        return 'strs'
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'int'
    if isinstance(default, float):
        return 'float'
    if isinstance(default, str):
        return 'str'
    if isinstance(default, (list, tuple)):
        return 'floats'
    raise TypeError(f'unsupported default {default!r}')


_ROS_TYPE_NAME = {
    'bool': 'bool',
    'int': 'integer',
    'float': 'double',
    'str': 'string',
    'floats': 'double[]',
    'strs': 'string[]',
}


def ros_type_name(default, name: str = '') -> str:
    """'double', 'double[]', 'integer', 'bool', 'string', 'string[]' - for tables."""
    return _ROS_TYPE_NAME[_kind(default, name)]


def _plain(value):
    """rclpy parameter values (array.array, numpy) -> plain Python lists."""
    if isinstance(value, array.array):
        return value.tolist()
    if hasattr(value, 'tolist') and not isinstance(value, (str, bytes)):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value


def coerce(
    name: str,
    value,
    default,
    lo=None,
    hi=None,
    choices=None,
    fixed_length: bool = True,
    unit: str = '',
):
    """Check ``value`` against the type of ``default`` and the range; return the typed value.

    Integers are accepted where doubles are expected (YAML ``3`` for ``3.0``). Raises
    ParameterError naming ``name``.
    """
    value = _plain(value)
    kind = _kind(default, name)
    unit_rng = ''
    if lo is not None or hi is not None:
        unit_rng = f' [{"-inf" if lo is None else lo}, {"inf" if hi is None else hi}]' + (
            f' {unit}' if unit else ''
        )
    if kind == 'bool':
        if not isinstance(value, bool):
            raise ParameterError(name, f'expected true or false, got {value!r}')
        return value
    if kind == 'strs':
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            raise ParameterError(name, f'expected a list of strings, got {value!r}')
        return list(value)
    if kind == 'str':
        if name in INTEGER_STRINGS and isinstance(value, int) and not isinstance(value, bool):
            value = str(value)
        if not isinstance(value, str):
            raise ParameterError(name, f'expected a string, got {value!r}')
        if choices and value not in choices:
            raise ParameterError(
                name, f'{value!r} is not one of {", ".join(repr(c) for c in choices)}'
            )
        return value
    if kind == 'int':
        if not (isinstance(value, int) and not isinstance(value, bool)):
            raise ParameterError(name, f'expected an integer, got {value!r}')
        if lo is not None and value < lo or hi is not None and value > hi:
            raise ParameterError(name, f'{value!r} is outside{unit_rng}')
        return value
    if kind == 'float':
        if not _is_num(value):
            raise ParameterError(name, f'expected a number, got {value!r}')
        v = float(value)
        if not math.isfinite(v):
            raise ParameterError(name, f'expected a finite number, got {value!r}')
        if lo is not None and v < lo or hi is not None and v > hi:
            raise ParameterError(name, f'{value!r} is outside{unit_rng}')
        return v
    # floats
    if not isinstance(value, list) or not all(_is_num(x) for x in value):
        raise ParameterError(name, f'expected a list of numbers, got {value!r}')
    if fixed_length and len(default) and len(value) != len(default):
        raise ParameterError(name, f'expected {len(default)} numbers, got {len(value)}')
    out = [float(x) for x in value]
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise ParameterError(name, f'element {i} is not finite: {value!r}')
        if lo is not None and v < lo or hi is not None and v > hi:
            raise ParameterError(name, f'element {i} = {v!r} is outside{unit_rng}')
    return out


def coerce_spec(spec: ParamSpec, value):
    return coerce(
        spec.name, value, spec.default, spec.min, spec.max, CHOICES.get(spec.name), unit=spec.unit
    )


# --- descriptors -------------------------------------------------------------------------------
def descriptor(
    name: str,
    default,
    description: str,
    unit: str = '',
    lo=None,
    hi=None,
    read_only: bool = False,
    choices=None,
):
    """A ParameterDescriptor with ranges for scalars and constraints text for arrays/choices."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.parameter import Parameter

    kind = _kind(default, name)
    ptype = {
        'bool': Parameter.Type.BOOL,
        'int': Parameter.Type.INTEGER,
        'float': Parameter.Type.DOUBLE,
        'str': Parameter.Type.STRING,
        'floats': Parameter.Type.DOUBLE_ARRAY,
        'strs': Parameter.Type.STRING_ARRAY,
    }[kind]
    desc = description + (f' [{unit}]' if unit else '')
    d = ParameterDescriptor(
        name=name, type=ptype.value, description=desc, read_only=bool(read_only)
    )
    constraints = []
    if kind == 'float' and lo is not None and hi is not None:
        d.floating_point_range = [
            FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
        ]
    elif kind == 'int' and lo is not None and hi is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    elif kind == 'floats':
        if default and isinstance(default, (list, tuple)):
            constraints.append(f'{len(default)} numbers')
        if lo is not None or hi is not None:
            constraints.append(
                f'each in [{lo if lo is not None else "-inf"}, {hi if hi is not None else "inf"}]'
            )
    if choices:
        constraints.append('one of: ' + ', '.join(choices))
    d.additional_constraints = '; '.join(constraints)
    return d


def spec_descriptor(spec: ParamSpec):
    return descriptor(
        spec.name,
        spec.default,
        spec.description,
        spec.unit,
        spec.min,
        spec.max,
        spec.read_only,
        CHOICES.get(spec.name),
    )


# --- trajectory --------------------------------------------------------------------------------
def trajectory_parameter_specs(type_name: str) -> list:
    """ParamSpecs (read only) for ``trajectory.type`` and the keys of one trajectory family."""
    out = [
        ParamSpec(
            'trajectory.type',
            type_name,
            'reference family: ' + ', '.join(traj_mod.TRAJECTORY_TYPES),
            read_only=True,
            nodes=(TRAJECTORY_GENERATOR, CONTROLLER),
        )
    ]
    for key, (default, desc) in traj_mod.parameter_specs(type_name).items():
        if isinstance(default, (list, tuple)):
            default = [float(x) for x in default]
        elif isinstance(default, int) and not isinstance(default, bool):
            default = float(default)
        out.append(
            ParamSpec(
                'trajectory.' + key,
                default,
                desc,
                read_only=True,
                nodes=(TRAJECTORY_GENERATOR, CONTROLLER),
            )
        )
    return out


def trajectory_from_values(values: Mapping) -> dict:
    """The trajectory spec dict (``type`` + keys) from flat ``trajectory.*`` values."""
    return {
        k[len('trajectory.') :]: _plain(v)
        for k, v in values.items()
        if k.startswith('trajectory.')
    }


# --- declaring on a node -----------------------------------------------------------------------
def _override_values(node) -> dict:
    """name -> plain value of the node's parameter overrides (params files, -p)."""
    ov = getattr(node, '_parameter_overrides', {}) or {}
    return {name: _plain(p.value) for name, p in ov.items()}


def check_values(
    node_kind: str,
    overrides: Mapping,
    trajectory: str = 'none',
    default_overrides: Mapping | None = None,
) -> tuple:
    """Validate a node's parameter values without ROS. Returns (specs, values, warnings).

    ``trajectory``: 'required' (the trajectory generator), 'optional' (the controller: used for
    the certificate when given) or 'none'. ``default_overrides`` replaces defaults by name
    (the simulator's ``plant.*`` default to the ``vehicle.*`` model, as in the offline path).
    Raises ParameterError naming the first bad parameter.
    """
    specs = []
    for s in specs_for(node_kind):
        if default_overrides and s.name in default_overrides:
            s = ParamSpec(
                s.name,
                default_overrides[s.name],
                s.description,
                s.unit,
                s.min,
                s.max,
                s.read_only,
                s.nodes,
            )
        specs.append(s)
    values = {}
    for s in specs:
        values[s.name] = (
            coerce_spec(s, overrides[s.name]) if s.name in overrides else _plain(s.default)
        )
    warnings = []
    traj_keys = sorted(k for k in overrides if k.startswith('trajectory.'))
    if trajectory != 'none' and (traj_keys or trajectory == 'required'):
        if 'trajectory.type' not in overrides:
            raise ParameterError(
                'trajectory.type', 'missing; choose one of ' + ', '.join(traj_mod.TRAJECTORY_TYPES)
            )
        ttype = overrides['trajectory.type']
        if not isinstance(ttype, str) or ttype not in traj_mod.TRAJECTORY_TYPES:
            raise ParameterError(
                'trajectory.type',
                f'unknown trajectory type {ttype!r}; expected one of '
                + ', '.join(traj_mod.TRAJECTORY_TYPES),
            )
        tspecs = trajectory_parameter_specs(ttype)
        known = {s.name for s in tspecs}
        for k in traj_keys:
            if k not in known:
                raise ParameterError(
                    k,
                    f'unknown key for trajectory type {ttype!r}; accepted: '
                    + ', '.join(sorted(known)),
                )
        for s in tspecs:
            if s.name in overrides:
                # lists of variable length (waypoints) keep their length; from_spec checks it
                values[s.name] = coerce(s.name, overrides[s.name], s.default, fixed_length=False)
            else:
                values[s.name] = _plain(s.default)
        try:
            traj_mod.from_spec(trajectory_from_values(values))
        except traj_mod.TrajectorySpecError as exc:
            name = exc.key or 'trajectory'
            msg = str(exc)
            raise ParameterError(
                name, msg[len(name) + 2 :] if msg.startswith(name + ': ') else msg
            ) from None
        specs = specs + tspecs
    mine = {s.name for s in specs}
    for k in sorted(overrides):
        if k in mine or k in _BUILTIN or k.startswith(_BUILTIN_PREFIXES):
            continue
        if k in SPEC_BY_NAME or k.startswith('trajectory.'):
            continue  # another node's parameter (the /** section is shared)
        if k.startswith(STRICT_PREFIXES):
            raise ParameterError(
                k,
                'unknown parameter (a typo?); known: '
                + ', '.join(s.name for s in ALL_SPECS if s.name.startswith(k.split('.')[0] + '.')),
            )
        warnings.append(f"parameter '{k}' is not used by the {node_kind} node")
    return specs, values, warnings


def declare(
    node, node_kind: str, trajectory: str = 'none', default_overrides: Mapping | None = None
) -> dict:
    """Validate the overrides, coerce ints to doubles, declare every parameter with its descriptor.

    Returns the flat dict of values (plain Python types). Raises ParameterError.
    """
    from rclpy.parameter import Parameter

    overrides = _override_values(node)
    if default_overrides:
        default_overrides = {k: v for k, v in default_overrides.items() if k not in overrides}
    specs, values, warnings = check_values(node_kind, overrides, trajectory, default_overrides)
    for w in warnings:
        node.get_logger().warning(w)
    ov = node._parameter_overrides
    unset = set()
    for s in specs:
        v = values[s.name]
        if s.name in ov:  # replace the override by the coerced value (e.g. int -> double)
            ov[s.name] = Parameter(s.name, value=v)
        if v == [] and _kind(s.default, s.name) == 'strs':
            # rclpy types an empty list as a byte array: declare the type only (unset)
            ov.pop(s.name, None)
            v = Parameter.Type.STRING_ARRAY
            unset.add(s.name)
        d = (
            spec_descriptor(s)
            if s.name in SPEC_BY_NAME
            else descriptor(
                s.name,
                s.default,
                s.description,
                s.unit,
                s.min,
                s.max,
                s.read_only,
                traj_mod.TRAJECTORY_TYPES if s.name == 'trajectory.type' else None,
            )
        )
        try:
            node.declare_parameter(s.name, v, d)
        except Exception as exc:  # rclpy's own range/type checks: report with the name
            raise ParameterError(s.name, str(exc)) from None
    return {
        s.name: [] if s.name in unset else _plain(node.get_parameter(s.name).value) for s in specs
    }


def section(values: Mapping, prefix: str) -> dict:
    """{'k_p': ..} from {'gains.k_p': ..} for prefix 'gains'."""
    n = len(prefix) + 1
    return {k[n:]: v for k, v in values.items() if k.startswith(prefix + '.')}


# --- tables for the README ----------------------------------------------------------------------
def parameter_table(node_kinds: Iterable[str] = NODES + (RECORDER,)) -> list:
    """Rows (name, type, default, unit, description, nodes, read_only) of every declared parameter
    (shared + node-specific; trajectory.* not included - see trajectory_parameter_specs)."""
    rows = []
    kinds = tuple(node_kinds)
    for s in ALL_SPECS + RECORDER_PARAMETERS:
        nodes = tuple(n for n in s.nodes if n in kinds)
        if not nodes:
            continue
        rows.append(
            (
                s.name,
                ros_type_name(s.default, s.name),
                s.default,
                s.unit,
                s.description,
                nodes,
                s.read_only,
            )
        )
    return rows


def markdown_table(rows: list) -> str:
    out = ['| name | type | default | description | nodes |', '|---|---|---|---|---|']
    for name, typ, default, unit, desc, nodes, ro in rows:
        d = desc + (f' [{unit}]' if unit else '') + (' (read only)' if ro else '')
        out.append(f'| `{name}` | {typ} | `{default}` | {d} | {", ".join(nodes)} |')
    return '\n'.join(out)
