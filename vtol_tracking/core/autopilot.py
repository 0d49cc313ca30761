"""A simulated autopilot: the parts of PX4 that a bridge meets, modelled simply (plain floats).

The simulator's ``autopilot: px4 | mavros`` modes (:mod:`vtol_tracking.nodes.sim_autopilot`)
compose these ROS-free pieces:

* :class:`OffboardStateMachine` - PX4's commander as far as offboard control goes (PX4 1.14 to
  1.16, ``src/modules/commander``): arming; Offboard only while an OffboardControlMode stream is
  fresh (``now < timestamp + COM_OF_LOSS_T``, HealthAndArmingChecks/checks/offboardCheck.cpp);
  switching to Offboard refused without the stream; on loss of the stream in Offboard the
  COM_OBL_RC_ACT fallback at once (the mode fallback of failsafe.cpp takes no COM_FAIL_ACT_T
  delay) and, when the stream returns, back to Offboard (the fallback clears with its
  condition; the user's intended mode is still Offboard).
* :class:`AttitudeLoop` - a P attitude loop on the quaternion error with a first-order rate loop
  inside, standing in for PX4's mc_att_control + mc_rate_control (and ArduPilot's). Gains are
  PX4's defaults in spirit (MC_ROLL_P = MC_PITCH_P = 6.5, MC_YAW_P = 2.8 1/s).
* :class:`HoldController` - what PX4 flies after the fallback, with the sticks centred:
  Position and Hold (hold the position where the stream was lost), Altitude (hold the altitude,
  level attitude, no horizontal control), Stabilized (level, hover thrust), Land (hold x, y,
  descend at MPC_LAND_SPEED), Terminate and Disarm (motors off).

Frames: the paper's (world and body z down, quaternion (q, eta) read as Hamilton body -> world),
the frames of :class:`vtol_tracking.core.plant.RigidBodyPlant`. The front ends convert from
PX4's and MAVROS's messages through :mod:`vtol_tracking.core.setpoints`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .rotation import exp_scalar, multiply_scalar, to_body_scalar, to_world_scalar
from .validate import finite_positive, require, vec3

#: Offboard-loss actions modelled (PX4 COM_OBL_RC_ACT value -> name); 3 (Return) is not.
LOSS_ACTIONS = {
    0: 'position',
    1: 'altitude',
    2: 'stabilized',
    4: 'land',
    5: 'hold',
    6: 'terminate',
    7: 'disarm',
}
#: PX4 nav_state names (vehicle_status.nav_state) and their numbers (VehicleStatus.msg).
NAV_STATES = {
    'manual': 0,
    'altitude': 1,
    'position': 2,
    'hold': 4,
    'stabilized': 15,
    'offboard': 14,
    'land': 18,
    'terminate': 13,
}
#: MAVROS State.mode strings of PX4's modes (mavros px4_custom_mode table).
MAVROS_MODES = {
    'manual': 'MANUAL',
    'altitude': 'ALTCTL',
    'position': 'POSCTL',
    'hold': 'AUTO.LOITER',
    'stabilized': 'STABILIZED',
    'offboard': 'OFFBOARD',
    'land': 'AUTO.LAND',
    'terminate': 'TERMINATION',
}

# VehicleCommand / VehicleCommandAck numbers (px4_msgs release/1.16)
CMD_ARM_DISARM = 400
CMD_DO_SET_MODE = 176
RESULT_ACCEPTED, RESULT_TEMPORARILY_REJECTED, RESULT_DENIED, RESULT_UNSUPPORTED = 0, 1, 2, 3
#: PX4 custom main modes (src/modules/commander/px4_custom_mode.h) and AUTO sub modes.
MAIN_MODE_POSCTL, MAIN_MODE_AUTO, MAIN_MODE_OFFBOARD = 3, 4, 6
SUB_MODE_AUTO_LOITER, SUB_MODE_AUTO_LAND = 3, 6


@dataclass(frozen=True)
class AutopilotConfig:
    """The simulated autopilot's parameters (PX4's names in brackets).

    offboard_loss_timeout : s [COM_OF_LOSS_T, default 1.0]: Offboard needs an
        OffboardControlMode younger than this.
    offboard_loss_action : one of :data:`LOSS_ACTIONS`' names [COM_OBL_RC_ACT, default 0 =
        'position'].
    land_speed : m/s [MPC_LAND_SPEED, 0.7]: descent speed of 'land'.
    attitude_p : (3,) 1/s [MC_ROLL_P, MC_PITCH_P, MC_YAW_P]: rate setpoint per rad of error.
    rate_bandwidth : (3,) 1/s: the rate loop's first-order bandwidth (torque = J k (w_sp - w)).
    max_rate : rad/s [MC_ROLLRATE_MAX, 220 deg/s]: rate setpoints are clipped to it.
    position_gain, velocity_gain : 1/s [MPC_XY_P, MPC_XY_VEL_P_ACC]: the hold loop, acceleration
        setpoint = velocity_gain (position_gain (p_sp - p) - v).
    max_tilt : rad [MPC_TILTMAX_AIR, 45 deg]: the hold loop's tilt limit.
    start : 'offboard' (armed in Position mode; the pilot switches to Offboard as soon as the
        stream is there) or 'disarmed' (waits for the arm and Offboard commands).
    """

    offboard_loss_timeout: float = 1.0
    offboard_loss_action: str = 'position'
    land_speed: float = 0.7
    attitude_p: tuple = (6.5, 6.5, 2.8)
    rate_bandwidth: tuple = (25.0, 25.0, 12.0)
    max_rate: float = math.radians(220.0)
    position_gain: float = 0.95
    velocity_gain: float = 3.0
    max_tilt: float = math.radians(45.0)
    start: str = 'offboard'

    def __post_init__(self):
        w = 'autopilot'
        set_ = object.__setattr__
        set_(
            self,
            'offboard_loss_timeout',
            finite_positive('offboard_loss_timeout', self.offboard_loss_timeout, w),
        )
        require(
            self.offboard_loss_action in LOSS_ACTIONS.values(),
            f'{w}.offboard_loss_action',
            f'must be one of {", ".join(LOSS_ACTIONS.values())} (PX4 COM_OBL_RC_ACT 0, 1, 2, '
            f'4, 5, 6, 7; 3 = Return is not modelled), got {self.offboard_loss_action!r}',
        )
        set_(self, 'land_speed', finite_positive('land_speed', self.land_speed, w))
        set_(self, 'attitude_p', vec3('attitude_p', self.attitude_p, w, positive=True))
        set_(self, 'rate_bandwidth', vec3('rate_bandwidth', self.rate_bandwidth, w, positive=True))
        set_(self, 'max_rate', finite_positive('max_rate', self.max_rate, w))
        set_(self, 'position_gain', finite_positive('position_gain', self.position_gain, w))
        set_(self, 'velocity_gain', finite_positive('velocity_gain', self.velocity_gain, w))
        set_(self, 'max_tilt', finite_positive('max_tilt', self.max_tilt, w))
        require(self.max_tilt < 0.5 * math.pi, f'{w}.max_tilt', 'must be below 90 deg')
        require(
            self.start in ('offboard', 'disarmed'),
            f'{w}.start',
            f"must be 'offboard' or 'disarmed', got {self.start!r}",
        )


# --- commander -----------------------------------------------------------------------------------
@dataclass
class Transition:
    """One change of nav_state: simulated time (s), from, to, why."""

    t: float
    before: str
    after: str
    why: str


@dataclass
class OffboardStateMachine:
    """PX4's arming and Offboard logic, driven by the simulated clock (see the module docstring).

    Times are microseconds of the autopilot's clock (the simulator's time: PX4 with uXRCE-DDS
    timesync and a zero offset). ``offboard_control_mode`` takes the message's timestamp and
    applies the uXRCE-DDS client's rule for incoming timestamps: 0 means now, a future one is
    clipped to now (ucdr deserialization, ``min(timestamp - time_offset, now)``).
    """

    config: AutopilotConfig = field(default_factory=AutopilotConfig)
    armed: bool = False
    intended: str = 'position'  # the mode the pilot selected
    nav_state: str = 'position'  # the mode that flies
    failsafe: bool = False
    ocm_us: int | None = None  # the last OffboardControlMode's timestamp (autopilot clock)
    ocm_kind: str | None = None  # 'thrust_and_torque', 'attitude', ... of the last one
    transitions: list = field(default_factory=list)
    #: start 'offboard': the pilot switches to Offboard as soon as the stream is there
    select_offboard: bool = False

    def __post_init__(self):
        if self.config.start == 'offboard':
            self.armed, self.select_offboard = True, True

    def offboard_control_mode(self, now_us: int, timestamp_us: int, kind: str | None) -> None:
        """An OffboardControlMode arrived (kind: the first flag set, None if none is)."""
        ts = now_us if timestamp_us == 0 else min(timestamp_us, now_us)
        self.ocm_us, self.ocm_kind = ts, kind
        if self.select_offboard and kind is not None:
            self.intended, self.select_offboard = 'offboard', False

    def signal_present(self, now_us: int) -> bool:
        """offboardCheck.cpp: a flag is set and ``now < timestamp + COM_OF_LOSS_T``."""
        return (
            self.ocm_us is not None
            and self.ocm_kind is not None
            and now_us < self.ocm_us + int(round(self.config.offboard_loss_timeout * 1e6))
        )

    def update(self, now_us: int) -> str:
        """The nav_state at ``now_us``, with the fallback on loss of the stream."""
        want = self.intended
        failsafe = False
        if self.armed and want == 'offboard' and not self.signal_present(now_us):
            want, failsafe = self.config.offboard_loss_action, True
            if want == 'disarm':
                self.armed = False
                self._log(now_us, 'disarmed: offboard lost (COM_OBL_RC_ACT = 7)')
        if not self.armed and want == 'offboard':
            want = 'position'  # not armed: Offboard does not fly; nothing flies
        if want != self.nav_state:
            why = (
                f'offboard lost: no OffboardControlMode for {self.config.offboard_loss_timeout:g}'
                ' s (COM_OF_LOSS_T)'
                if failsafe
                else ('offboard stream present' if want == 'offboard' else 'mode change')
            )
            self._log(now_us, why, want)
        self.failsafe = failsafe
        return self.nav_state

    def _log(self, now_us: int, why: str, new: str | None = None) -> None:
        new = self.nav_state if new is None else new
        self.transitions.append(Transition(now_us * 1e-6, self.nav_state, new, why))
        self.nav_state = new

    @property
    def offboard(self) -> bool:
        """True if offboard setpoints fly the vehicle now (armed, in Offboard)."""
        return self.armed and self.nav_state == 'offboard'

    def command(self, now_us: int, command: int, param1: float, param2: float, param3: float):
        """A VehicleCommand; returns (result, text) as VehicleCommandAck would carry it.

        ARM_DISARM (400): param1 = 1 arms (refused while the selected mode cannot run: Offboard
        without the stream), 0 disarms (PX4 also refuses in the air unless forced; this model
        has no landed state and accepts). DO_SET_MODE (176) with param1 = 1 (custom mode):
        param2 = 6 Offboard (refused without the stream), 3 Position, 4 with param3 = 3 Hold
        (AUTO.LOITER) or 6 Land.
        """
        if command == CMD_ARM_DISARM:
            if param1 >= 0.5:
                if self.armed:
                    return RESULT_ACCEPTED, 'already armed'
                if self.intended == 'offboard' and not self.signal_present(now_us):
                    return RESULT_DENIED, 'arming denied: Offboard selected but no stream'
                self.armed = True
                self.update(now_us)
                return RESULT_ACCEPTED, 'armed'
            self.armed = False
            self.update(now_us)
            return RESULT_ACCEPTED, 'disarmed'
        if command == CMD_DO_SET_MODE:
            main, sub = int(round(param2)), int(round(param3))
            mode = {
                MAIN_MODE_OFFBOARD: 'offboard',
                MAIN_MODE_POSCTL: 'position',
            }.get(main)
            if main == MAIN_MODE_AUTO:
                mode = {SUB_MODE_AUTO_LOITER: 'hold', SUB_MODE_AUTO_LAND: 'land'}.get(sub)
            if int(round(param1)) & 1 == 0 or mode is None:
                return RESULT_UNSUPPORTED, f'mode {main}/{sub} is not simulated'
            if mode == 'offboard' and not self.signal_present(now_us):
                return RESULT_TEMPORARILY_REJECTED, 'Offboard refused: no OffboardControlMode'
            self.intended = mode
            self.update(now_us)
            return RESULT_ACCEPTED, f'mode {mode}'
        return RESULT_UNSUPPORTED, f'command {command} is not simulated'


# --- attitude control ----------------------------------------------------------------------------
class AttitudeLoop:
    """P attitude control on the quaternion error, first-order rate loop inside.

    omega_sp = 2 K_att vec(Q^-1 (.) Q_d) (the shorter way) + omega_ff, clipped to max_rate;
    tau = J K_rate (omega_sp - omega) + omega x J omega. Frames: the paper's (any frame pair in
    which Q is body -> world as Hamilton and omega is in the body).

    Parameters
    ----------
    config : AutopilotConfig (attitude_p, rate_bandwidth, max_rate)
    inertia : (3,) kg m^2, the body's diagonal inertia (the autopilot's tuning knows it).
    """

    def __init__(self, config: AutopilotConfig, inertia):
        self.kp = config.attitude_p
        self.kw = config.rate_bandwidth
        self.max_rate = config.max_rate
        self.J = vec3('inertia', inertia, 'autopilot', positive=True)

    def torque(self, Q, omega, Q_d, omega_ff=(0.0, 0.0, 0.0)) -> tuple:
        """Body torque (N m) for attitude Q, body rate omega (rad/s), setpoint Q_d and body-rate
        feed-forward omega_ff (rad/s)."""
        q1, q2, q3, eta = Q
        e1, e2, e3, ee = multiply_scalar((-q1, -q2, -q3, eta), Q_d)
        s = 2.0 if ee >= 0.0 else -2.0  # the shorter rotation
        kp, kw, J, m = self.kp, self.kw, self.J, self.max_rate
        w1, w2, w3 = omega
        sp = [
            min(max(s * kp[0] * e1 + omega_ff[0], -m), m),
            min(max(s * kp[1] * e2 + omega_ff[1], -m), m),
            min(max(s * kp[2] * e3 + omega_ff[2], -m), m),
        ]
        h1, h2, h3 = J[0] * w1, J[1] * w2, J[2] * w3
        return (
            J[0] * kw[0] * (sp[0] - w1) + (w2 * h3 - w3 * h2),
            J[1] * kw[1] * (sp[1] - w2) + (w3 * h1 - w1 * h3),
            J[2] * kw[2] * (sp[2] - w3) + (w1 * h2 - w2 * h1),
        )


def yaw_rate_feedforward(Q, yaw_rate: float) -> tuple:
    """Body rate (paper body) of a rotation about world z at yaw_rate (rad/s, paper world: z
    down, so positive is clockwise seen from above, as PX4's NED yaw): R(Q) e3 yaw_rate - how
    mc_att_control applies VehicleAttitudeSetpoint.yaw_sp_move_rate."""
    return to_body_scalar(Q, (0.0, 0.0, yaw_rate))


# --- what PX4 flies after a fallback -------------------------------------------------------------
class HoldController:
    """PX4's fallback modes with the sticks centred, as thrust (N) and an attitude setpoint.

    ``engage(mode, p, Q)`` stores the set point (the position, the heading) where the mode
    starts; ``command(p, v, Q)`` returns ``(thrust, Q_d)`` for :class:`AttitudeLoop`.
    Paper frames (world z down). Parameters: config (gains, land speed, tilt limit), mass (kg),
    gravity (m/s^2).
    """

    def __init__(self, config: AutopilotConfig, mass: float, gravity: float):
        self.c = config
        self.m = finite_positive('mass', mass, 'autopilot')
        self.g = finite_positive('gravity', gravity, 'autopilot')
        self.mode = None
        self.p_sp = (0.0, 0.0, 0.0)

    def engage(self, mode: str, p) -> None:
        self.mode = mode
        self.p_sp = tuple(float(x) for x in p)

    def command(self, p, v, Q) -> tuple:
        """(thrust N, Q_d) for the engaged mode; thrust 0 for terminate, disarm and unarmed."""
        mode, c = self.mode, self.c
        if mode in (None, 'terminate', 'disarm'):
            return 0.0, tuple(Q)
        kp, kv = c.position_gain, c.velocity_gain
        a = [0.0, 0.0, 0.0]
        if mode in ('position', 'hold', 'land'):
            for i in (0, 1):
                a[i] = kv * (kp * (self.p_sp[i] - p[i]) - v[i])
        if mode in ('position', 'hold', 'altitude'):
            a[2] = kv * (kp * (self.p_sp[2] - p[2]) - v[2])
        elif mode == 'land':
            a[2] = kv * (c.land_speed - v[2])  # z down: descending is +z
        # m v' = m g e3 - T b3 (b3: body z in world): T b3 = m (g e3 - a)
        f = [-a[0], -a[1], self.g - a[2]]
        if f[2] < 0.1 * self.g:  # never ask to push down
            f[2] = 0.1 * self.g
        horiz = math.hypot(f[0], f[1])
        lim = f[2] * math.tan(c.max_tilt)
        if horiz > lim:
            f[0] *= lim / horiz
            f[1] *= lim / horiz
        n = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        T = self.m * n
        if mode == 'stabilized':
            T = self.m * self.g  # the hover thrust, altitude not held
        return T, tilt_to(Q, (f[0] / n, f[1] / n, f[2] / n))


def tilt_to(Q, b3_d) -> tuple:
    """The smallest rotation of the attitude Q that brings its body z axis (paper: down) to the
    world direction ``b3_d`` (a unit vector, paper world), so the heading is kept as far as a
    tilt allows (PX4's reduced attitude). The plant takes T b3 = m (g e3 - a): b3_d is the
    direction of g e3 - a."""
    b3 = to_world_scalar(Q, (0.0, 0.0, 1.0))
    x = b3[1] * b3_d[2] - b3[2] * b3_d[1]
    y = b3[2] * b3_d[0] - b3[0] * b3_d[2]
    z = b3[0] * b3_d[1] - b3[1] * b3_d[0]
    s = math.sqrt(x * x + y * y + z * z)
    c = b3[0] * b3_d[0] + b3[1] * b3_d[1] + b3[2] * b3_d[2]
    if s < 1e-12:
        return tuple(Q) if c > 0.0 else multiply_scalar(exp_scalar(math.pi, 0.0, 0.0), Q)
    k = math.atan2(s, c) / s
    return multiply_scalar(exp_scalar(k * x, k * y, k * z), Q)


# --- the loop offline: controller -> autopilot -> plant ------------------------------------------
@dataclass
class Flight:
    """An offline flight through the simulated autopilot: t (s), e (m, the position error p -
    p_d, REP-103 world) and thrust (N, what the controller asked) per control step."""

    t: list
    e: list
    thrust: list

    def at(self, t: float) -> int:
        """Index of the step nearest t (s)."""
        h = self.t[1] - self.t[0]
        return min(len(self.t) - 1, max(0, int(round(t / h))))

    def error(self, t: float) -> float:
        """|e| (m) at the step nearest t (s)."""
        return math.sqrt(sum(x * x for x in self.e[self.at(t)]))


def fly(
    scenario,
    duration: float,
    config: AutopilotConfig | None = None,
    feedforward: str = 'world_yaw',
    motor_time_constant: float = 0.0,
) -> Flight:
    """The attitude path offline: the controller node's (supervisor, law, cmd/attitude_target)
    Q_d, omega_d and T, flown by :class:`AttitudeLoop` on the scenario's plant, as the simulator's
    autopilot front ends fly them in lockstep (one command per control period, zero-order hold,
    the same motor lag).

    feedforward : which part of omega_d reaches the attitude loop: 'world_yaw' (PX4's
        VehicleAttitudeSetpoint: its yaw_sp_move_rate, the rate about world z), 'body_yaw' (PX4
        through MAVROS: the body z rate, read as the rate about world z), 'body' (every axis, as
        ArduPilot takes AttitudeTarget.body_rate) or 'none'.

    Exact, not float32: the process tests compare the ROS path with it to a tolerance.
    """
    import dataclasses

    from . import frames
    from .actuators import MotorLag
    from .controller import DIAGNOSTIC_FIELDS, VelocityFreeController
    from .law_types import ControllerState
    from .plant import RigidBodyPlant
    from .simulate import _Ref
    from .supervisor import Supervisor

    if feedforward not in ('world_yaw', 'body_yaw', 'body', 'none'):
        raise ValueError(f'feedforward: unknown {feedforward!r}')
    config = config or AutopilotConfig()
    idx = {n: i for i, (n, _) in enumerate(DIAGNOSTIC_FIELDS)}
    i_qd, i_wd = idx['Q_d'], idx['omega_d']
    rate = float(scenario.control_rate)
    h = 1.0 / rate
    substeps = max(1, int(math.ceil(scenario.plant_rate / rate - 1e-9)))
    n = int(round(duration * rate)) + 1
    traj = scenario.make_trajectory()
    P = scenario.plant
    plant = RigidBodyPlant(P, scenario.initial.plant_state())
    law = VelocityFreeController(scenario.gains, scenario.vehicle, ControllerState.zeros())
    sup = Supervisor(
        law,
        scenario.vehicle,
        dataclasses.replace(scenario.supervisor, control_rate=rate, require_certificate=False),
    )
    loop = AttitudeLoop(config, P.inertia)
    lag = MotorLag(motor_time_constant, motor_time_constant, thrust0=P.mass * P.gravity)
    out = Flight([], [], [])
    for k in range(n):
        t = k * h
        s = plant.flat
        ref = frames.reference_ros_to_paper_fast(traj.sample_fast(t))
        sup.imu(t, t, s[10:13])
        cmd = sup.pose(
            t, t, s[0:3], s[6:10], s[10:13], _Ref(t, ref.p, ref.v, ref.a, ref.j, ref.s), t
        )
        if cmd.out is not None:
            d = cmd.out.diag.raw_values()
            Q_d, w_d = tuple(d[i_qd]), tuple(d[i_wd])
        else:
            Q_d, w_d = sup.safe_attitude(), (0.0, 0.0, 0.0)
        Q = s[6:10]
        if feedforward == 'body':
            ff = w_d
        elif feedforward == 'none':
            ff = (0.0, 0.0, 0.0)
        else:
            # in REP-103 frames, as the messages carry them
            q_d_ros = frames.quat_paper_to_ros_fast(*Q_d)
            w_d_ros = frames.vec_paper_to_ros_fast(*w_d)
            up = to_world_scalar(q_d_ros, w_d_ros)[2] if feedforward == 'world_yaw' else w_d_ros[2]
            ff_ros = to_body_scalar(frames.quat_paper_to_ros_fast(*Q), (0.0, 0.0, up))
            ff = frames.vec_ros_to_paper_fast(*ff_ros)
        tau = loop.torque(Q, s[10:13], Q_d, ff)
        p_d = ref.p
        out.t.append(t)
        out.e.append(frames.vec_paper_to_ros_fast(*(s[i] - p_d[i] for i in range(3))))
        out.thrust.append(cmd.thrust)
        T, q = lag.step_values(cmd.thrust, tau, h)
        plant.step(T, q, h, substeps)
    return out
