"""The simulator's autopilot front ends (``autopilot.type: px4 | mavros``): the vehicle as a
bridge meets it, so CI flies the whole chain controller -> bridge -> autopilot -> plant.

* :class:`Px4FrontEnd` is PX4 behind the uXRCE-DDS agent: it publishes ``px4.vehicle_odometry``
  (NED / body FRD, q w-first, us, best effort; velocity and angular velocity filled as EKF2
  does) at the pose rate and ``px4.vehicle_angular_velocity`` at the imu rate, and takes
  VehicleThrustSetpoint + VehicleTorqueSetpoint (decoded through the inverse of the same
  ``actuators.*`` model, :meth:`ActuatorModel.from_px4_fast`) or VehicleAttitudeSetpoint
  (flown by :class:`vtol_tracking.core.autopilot.AttitudeLoop`, with PX4's yaw feed-forward
  only), OffboardControlMode and VehicleCommand (arm, disarm, Offboard; answered on
  vehicle_command_ack). It honours OffboardControlMode as PX4 does
  (:class:`vtol_tracking.core.autopilot.OffboardStateMachine`): no stream, no Offboard; on
  loss, the ``autopilot.offboard_loss_action`` fallback (:class:`HoldController`).
* :class:`MavrosFrontEnd` is PX4 behind MAVROS: the simulator's own ``pose`` and ``imu`` stand
  for MAVROS' local_position/pose and imu/data; it takes ``mavros.attitude_target``
  (AttitudeTarget; each one is the proof of life, as SET_ATTITUDE_TARGET is for PX4) through
  the same attitude loop (PX4 over MAVLink uses the attitude, the thrust and only the body yaw
  rate, as its yaw feed-forward) and publishes ``mavros.state``.

The motors lag the decoded command by ``autopilot.motor_time_constant`` (the simulator's
:class:`~vtol_tracking.core.actuators.MotorLag`, applied where the plant is stepped).

Time is the simulator's (PX4 with uXRCE-DDS timesync and a zero offset, as in SITL).

Lockstep: a setpoint answers the odometry sample whose stamp it carries - timestamp_sample of
the thrust and torque setpoints (always the command's stamp, so any ``setpoint_timestamp`` of the
bridge works), the timestamp of an attitude setpoint (so px4_bridge needs ``setpoint_timestamp:
command``), the header stamp of an AttitudeTarget - and steps the plant, as cmd/wrench does
without an autopilot. The plant starts once Offboard is engaged (held at its initial state
meanwhile: the vehicle on the pad); after that, a setpoint that arrives while the autopilot flies
a fallback still steps the plant, with the fallback's command. Simulated time stands still while
the plant waits, so a silent bridge is a stall (``wrench_timeout``), not an offboard loss: the
loss is a real-time behaviour, simulated in ``mode: realtime``, where the autopilot's clock
runs with the wall clock and the fallback flies every period.
"""

from __future__ import annotations

import threading
import time

from ..core import setpoints as sp
from ..core.actuators import ActuatorModel
from ..core.autopilot import (
    MAVROS_MODES,
    NAV_STATES,
    AttitudeLoop,
    AutopilotConfig,
    HoldController,
    OffboardStateMachine,
)
from ..core.frames import quat_ros_to_paper_fast, vec_ros_to_paper_fast
from ..errors import InterfacesMissing, ParameterError
from ..ros import convert, px4_cdr, status, topics

_ZERO = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def make(sim, values: dict):
    """The front end for ``autopilot.type`` (None for 'none'); ParameterError on bad values."""
    kind = values['autopilot.type']
    if kind == 'none':
        return None
    return {'px4': Px4FrontEnd, 'mavros': MavrosFrontEnd}[kind](sim, values)


def _import(pkg: str):
    from .. import interfaces

    try:
        return interfaces.import_msgs(pkg)
    except InterfacesMissing as exc:
        raise ParameterError('autopilot.type', str(exc)) from None


class FrontEnd:
    """What both front ends share: the autopilot's state, its own control, the lockstep rule."""

    #: whether the simulator publishes ``pose`` / ``imu`` itself
    publishes_pose = False
    publishes_imu = False

    def __init__(self, sim, v: dict):
        self.sim = sim
        self.v = v
        try:
            self.config = AutopilotConfig(
                offboard_loss_timeout=v['autopilot.offboard_loss_timeout'],
                offboard_loss_action=v['autopilot.offboard_loss_action'],
                land_speed=v['autopilot.land_speed'],
                attitude_p=v['autopilot.attitude_p'],
                rate_bandwidth=v['autopilot.rate_bandwidth'],
                start=v['autopilot.start'],
            )
            self.model = ActuatorModel(
                v['actuators.max_thrust'], v['actuators.max_torque'], v['actuators.thr_mdl_fac']
            )
        except ValueError as exc:
            name, _, msg = str(exc).partition(':')
            raise ParameterError(name, msg.strip()) from None
        P = sim.plant_params
        self.sm = OffboardStateMachine(self.config)
        self.loop = AttitudeLoop(self.config, P.inertia)
        self.hold = HoldController(self.config, P.mass, P.gravity)
        self.motor_time_constant = float(v['autopilot.motor_time_constant'])
        self.lock = threading.RLock()
        self.target = None  # the latest setpoint: ('wrench', T, tau_flu) | ('attitude', q, T, yaw)
        self.pending = None  # lockstep: the stamp of an answer held until Offboard engages
        self.started = False  # the plant has stepped under the autopilot
        self.nav = self.sm.nav_state
        self.counts = dict(setpoints=0, ignored=0, unmatched=0, clipped=0, stale=0)
        self._warned = set()

    # --- the autopilot's clock and mode --------------------------------------------------------
    def now_us(self) -> int:
        return self.sim.t_ns // 1000

    def update(self, ns: int | None = None) -> None:
        """Advance the state machine to ns (default: the simulator's now); act on a change."""
        with self.lock:
            nav = self.sm.update((self.sim.t_ns if ns is None else ns) // 1000)
            if nav != self.nav:
                s = self.sim.plant.flat
                self.hold.engage(nav, s[0:3])
                tr = self.sm.transitions[-1]
                text = f'autopilot: {tr.before} -> {tr.after} at t = {tr.t:.3f} s: {tr.why}'
                # rclpy wants one severity per call site
                if nav == 'offboard':
                    self.sim.get_logger().info(text)
                else:
                    self.sim.get_logger().warning(text)
                self.nav = nav
                self.state_changed()

    def command(self, target) -> tuple:
        """The wrench (FLU values) the autopilot applies now for ``target``."""
        s = self.sim.plant.flat
        p, v, Q, w = s[0:3], s[3:6], s[6:10], s[10:13]
        sm = self.sm
        if sm.offboard and target is not None:
            if target[0] == 'wrench':
                return (0.0, 0.0, target[1], *target[2])
            _, q_d, T, yaw_up = target
            # PX4 projects the yaw feed-forward (about world z) on the current body axes
            ff = sp.body_rate_of_yaw(convert.quat_p2r(Q), yaw_up)
            tau = self.loop.torque(Q, w, quat_ros_to_paper_fast(*q_d), vec_ros_to_paper_fast(*ff))
            return convert.wrench_values(T, tau)
        if sm.armed:
            T, Q_d = self.hold.command(p, v, Q)
            return convert.wrench_values(T, self.loop.torque(Q, w, Q_d))
        return _ZERO

    # --- setpoints in ----------------------------------------------------------------------------
    def answer(self, ns: int, target) -> None:
        """A setpoint for the sample stamped ns (lockstep) or the latest one (realtime)."""
        sim = self.sim
        with self.lock:
            self.counts['setpoints'] += 1
            self.target = target
            if sim.lockstep:
                if sim.state != 'running' or ns != sim.await_ns:
                    self.counts['stale'] += 1
                    return
                self.update(ns)
                if not self.started and not self.sm.offboard:
                    self.pending = ns  # on the pad until Offboard engages
                    sim.t_progress = time.monotonic()
                    return
                self.started = True
                self.pending = None
                vals = self.command(target)
            else:
                if sim.state == 'arming':
                    self.update(sim.t_ns)
                    if not self.sm.offboard:
                        sim.t_progress = time.monotonic()
                        return
                self.started = True
                vals = self.command(target)
        sim.apply_wrench(ns, vals)

    def retry(self) -> None:
        """Lockstep: an answer held on the pad, now that the mode may have changed."""
        with self.lock:
            ns, self.pending = self.pending, None
        if ns is not None:
            self.answer(ns, self.target)

    # --- simulator hooks -----------------------------------------------------------------------
    def tick(self, ns: int) -> None:
        """Every control step, before its measurements go out."""
        self.update(ns)
        sim = self.sim
        if not sim.lockstep and self.started:
            # realtime: the autopilot flies every period with the latest setpoint
            with self.lock:
                vals = self.command(self.target)
            u = convert.wrench_values_to_paper(vals)
            if u is not None:
                sim.hold_wrench(u)

    def publish_imu(self, ns: int, w_paper) -> None:
        pass

    def publish_pose(self, ns: int, p, Q) -> None:
        pass

    def resend(self) -> None:
        pass

    def missing(self) -> list:
        return []

    def state_changed(self) -> None:
        pass

    def warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.sim.get_logger().warning(text)

    def tasks(self) -> list:
        sm = self.sm
        vals = {
            'autopilot_nav_state': sm.nav_state,
            'autopilot_armed': sm.armed,
            'autopilot_failsafe': sm.failsafe,
            'autopilot_transitions': len(sm.transitions),
            **{f'autopilot_{k}': n for k, n in self.counts.items()},
        }
        if sm.transitions:
            tr = sm.transitions[-1]
            vals['autopilot_last_transition'] = f'{tr.before} -> {tr.after} at {tr.t:.3f} s'
        level = status.OK if sm.offboard else status.WARN
        msg = f'autopilot {self.v["autopilot.type"]}: {sm.nav_state}' + (
            ' (failsafe)' if sm.failsafe else ''
        )
        return [status.Task('autopilot', level, msg, vals)]


class Px4FrontEnd(FrontEnd):
    """PX4 behind uXRCE-DDS (see the module docstring)."""

    def __init__(self, sim, v: dict):
        super().__init__(sim, v)
        msgs = self.msgs = _import('px4_msgs')
        self.publishes_pose = bool(v['autopilot.mocap_pose'])
        # as PX4: /fmu/out published best effort, /fmu/in read best effort
        out = inn = topics.PX4_OUT.profile()
        mk = sim.create_publisher
        self.p_odom = mk(msgs.VehicleOdometry, v['px4.vehicle_odometry'], out)
        self.p_angvel = mk(msgs.VehicleAngularVelocity, v['px4.vehicle_angular_velocity'], out)
        self.p_status = mk(msgs.VehicleStatus, v['px4.vehicle_status'], out)
        self.p_ack = mk(msgs.VehicleCommandAck, v['px4.vehicle_command_ack'], out)
        sub = sim.create_subscription
        self.s_thrust = sub(
            msgs.VehicleThrustSetpoint,
            v['px4.vehicle_thrust_setpoint'],
            lambda b: self._half(0, b),
            inn,
            raw=True,
        )
        self.s_torque = sub(
            msgs.VehicleTorqueSetpoint,
            v['px4.vehicle_torque_setpoint'],
            lambda b: self._half(1, b),
            inn,
            raw=True,
        )
        self.s_att = sub(
            msgs.VehicleAttitudeSetpoint,
            v['px4.vehicle_attitude_setpoint'],
            self._on_attitude,
            inn,
            raw=True,
        )
        self.s_ocm = sub(
            msgs.OffboardControlMode, v['px4.offboard_control_mode'], self._on_ocm, inn, raw=True
        )
        self.s_cmd = sub(msgs.VehicleCommand, v['px4.vehicle_command'], self._on_command, inn)
        self._halves = [None, None]
        self._last_w_frd = (float('nan'),) * 3
        self._last_odom = self._last_angvel = None
        from rclpy.clock import Clock, ClockType

        self.timer = sim.create_timer(
            0.2, self.publish_status, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    # --- out ---------------------------------------------------------------------------------
    def publish_imu(self, ns: int, w_paper) -> None:
        us = ns // 1000
        self._last_w_frd = sp.angular_velocity_to_frd(convert.vec_p2r(w_paper))
        self._last_angvel = px4_cdr.pack_angular_velocity(us, us, self._last_w_frd)
        self.p_angvel.publish(self._last_angvel)

    def publish_pose(self, ns: int, p, Q) -> None:
        us = ns // 1000
        pos, q = sp.pose_to_odometry(convert.vec_p2r(p), convert.quat_p2r(Q))
        vel = sp.velocity_to_ned(convert.vec_p2r(self.sim.plant.flat[3:6]))
        self._last_odom = px4_cdr.pack_odometry(us, us, pos, q, vel, self._last_w_frd)
        self.p_odom.publish(self._last_odom)

    def resend(self) -> None:
        if self._last_angvel is not None:
            self.p_angvel.publish(self._last_angvel)
        if self._last_odom is not None:
            self.p_odom.publish(self._last_odom)

    def publish_status(self) -> None:
        sm, m = self.sm, self.msgs.VehicleStatus()
        m.timestamp = self.now_us()
        m.arming_state = sp.ARMING_STATE_ARMED if sm.armed else sp.ARMING_STATE_DISARMED
        m.nav_state = NAV_STATES.get(sm.nav_state, 0)
        m.nav_state_user_intention = NAV_STATES.get(sm.intended, 0)
        m.failsafe = sm.failsafe
        m.vehicle_type = 1  # rotary wing
        m.system_id, m.component_id = 1, 1
        m.pre_flight_checks_pass = True
        self.p_status.publish(m)

    def state_changed(self) -> None:
        self.publish_status()

    def missing(self) -> list:
        out = []
        sim = self.sim
        if self.p_odom.get_subscription_count() + self.p_angvel.get_subscription_count() < 1:
            out.append('a vehicle_odometry or vehicle_angular_velocity subscriber (px4_bridge)')
        tt = self.s_thrust.get_publisher_count() and self.s_torque.get_publisher_count()
        if not (tt or self.s_att.get_publisher_count()):
            out.append('thrust and torque, or attitude setpoint publishers (px4_bridge)')
        if self.s_ocm.get_publisher_count() < 1:
            out.append('an offboard_control_mode publisher (px4_bridge)')
        if sim.count_subscribers('pose') < 1 or sim.count_subscribers('imu') < 1:
            out.append('pose and imu subscribers (the controller)')
        return out

    # --- in ----------------------------------------------------------------------------------
    def _on_ocm(self, buf) -> None:
        ts, kind = px4_cdr.unpack_offboard_control_mode(buf)
        with self.lock:
            self.sm.offboard_control_mode(self.now_us(), ts, kind)
        self.update()
        self.retry()

    def _on_command(self, msg) -> None:
        with self.lock:
            result, text = self.sm.command(
                self.now_us(), int(msg.command), msg.param1, msg.param2, msg.param3
            )
        ack = self.msgs.VehicleCommandAck()
        ack.timestamp = self.now_us()
        ack.command = int(msg.command)
        ack.result = result
        ack.target_system = msg.source_system
        ack.target_component = msg.source_component
        self.p_ack.publish(ack)
        self.sim.get_logger().info(f'autopilot: command {msg.command}: {text}')
        self.update()
        self.publish_status()
        self.retry()

    def _half(self, i: int, buf) -> None:
        _, tss, xyz = px4_cdr.unpack_setpoint(buf)
        h = self._halves
        h[i] = (tss, xyz)
        other = h[1 - i]
        if other is None or other[0] != tss:
            return
        (_, thrust), (_, torque) = h
        h[0] = h[1] = None
        if self.sm.ocm_kind != 'thrust_and_torque':
            self.counts['ignored'] += 1  # PX4 flies what OffboardControlMode names
            return
        try:
            T, tau, clipped = self.model.from_px4_fast(thrust, torque)
        except ValueError:
            self.counts['ignored'] += 1
            return
        self.counts['clipped'] += clipped
        self.answer(tss * 1000, ('wrench', T, tau))

    def _on_attitude(self, buf) -> None:
        ts, yaw, q, thrust_body = px4_cdr.unpack_attitude_setpoint(buf)
        if self.sm.ocm_kind != 'attitude':
            self.counts['ignored'] += 1
            return
        q_d, T, yaw_up, clipped = sp.attitude_setpoint_to_target(q, thrust_body, yaw, self.model)
        self.counts['clipped'] += clipped
        ns = ts * 1000
        sim = self.sim
        if sim.lockstep and sim.state == 'running' and ns != sim.await_ns:
            self.counts['unmatched'] += 1
            self.warn_once(
                'stamp',
                'autopilot: an attitude setpoint does not carry the stamp of the odometry it '
                'answers; in lockstep px4_bridge needs setpoint_timestamp: command',
            )
            return
        self.answer(ns, ('attitude', q_d, T, yaw_up))


class MavrosFrontEnd(FrontEnd):
    """PX4 behind MAVROS (see the module docstring)."""

    publishes_pose = True
    publishes_imu = True

    def __init__(self, sim, v: dict):
        super().__init__(sim, v)
        if v['autopilot.start'] != 'offboard':
            raise ParameterError(
                'autopilot.start',
                "mavros: only 'offboard' (arming and modes are MAVROS's own services, which "
                'the simulator does not offer)',
            )
        msgs = self.msgs = _import('mavros_msgs')
        self.s_target = sim.create_subscription(
            msgs.AttitudeTarget,
            v['mavros.attitude_target'],
            self._on_target,
            topics.MAVROS_ATTITUDE_TARGET.sub_qos.profile(),
            raw=True,
        )
        self.p_state = sim.create_publisher(
            msgs.State, v['mavros.state'], topics.MAVROS_STATE.qos.profile()
        )
        from rclpy.clock import Clock, ClockType

        self.timer = sim.create_timer(
            1.0, self.publish_state, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def publish_state(self) -> None:
        sm, m = self.sm, self.msgs.State()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(self.sim.t_ns, 1_000_000_000)
        m.connected = True
        m.armed = sm.armed
        m.guided = sm.nav_state == 'offboard'
        m.mode = MAVROS_MODES.get(sm.nav_state, sm.nav_state.upper())
        m.system_status = 4  # MAV_STATE_ACTIVE
        self.p_state.publish(m)

    def state_changed(self) -> None:
        self.publish_state()

    def missing(self) -> list:
        out = []
        if self.s_target.get_publisher_count() < 1:
            out.append('an AttitudeTarget publisher (mavros_bridge)')
        sim = self.sim
        if sim.o_pose.subscription_count() < 1 or sim.o_imu.subscription_count() < 1:
            out.append('pose and imu subscribers (the controller)')
        return out

    def _on_target(self, buf) -> None:
        ns, mask, q, w, thrust = px4_cdr.unpack_attitude_target(buf)
        q_d, rates, T, clipped = sp.attitude_target_decode(mask, q, w, thrust, self.model)
        with self.lock:
            # PX4's MAVLink receiver: every SET_ATTITUDE_TARGET is an OffboardControlMode
            # stamped at receipt
            self.sm.offboard_control_mode(self.now_us(), 0, 'attitude')
        if q_d is None or T is None:
            self.counts['ignored'] += 1  # PX4 needs both here
            return
        self.counts['clipped'] += int(clipped)
        # PX4 uses only the body yaw rate, as the yaw feed-forward about world z
        self.answer(ns, ('attitude', q_d, T, rates[2]))
