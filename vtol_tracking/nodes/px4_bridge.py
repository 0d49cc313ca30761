"""px4_bridge: the controller <-> PX4 over uXRCE-DDS (px4_msgs release/1.16), a lifecycle node.

Measurements (whenever configured):

* ``px4.vehicle_odometry`` (VehicleOdometry: NED / body FRD, q w-first, us, best effort) ->
  ``pose`` (PoseStamped, REP-103 world ENU-like, body FLU), unless ``pose_source: external``
  (the controller then takes pose from mocap directly). An invalid odometry (NaN, as PX4 marks
  it) is published as a NaN pose with its stamp: the controller rejects it, counts it, and (in
  lockstep) still answers it.
* ``px4.vehicle_angular_velocity`` (``imu_source: angular_velocity``) or the odometry's
  angular_velocity (``imu_source: odometry``) -> ``imu`` (angular_velocity only, body FLU;
  orientation from the last odometry, linear_acceleration NaN: not measured here).
* Stamps (``measurement_stamp``): PX4's timestamp_sample, or the node's clock at receipt.

Setpoints (while active), one per command:

* ``output_mode: thrust_torque`` (default): ``cmd/wrench`` -> VehicleThrustSetpoint (0, 0,
  -T / max_thrust) and VehicleTorqueSetpoint (tau / max_torque), body FRD, through
  ``actuators.*`` (:meth:`vtol_tracking.core.actuators.ActuatorModel.to_px4_fast`); components
  outside [-1, 1] are clipped and counted.
* ``output_mode: attitude``: ``cmd/attitude_target`` (Q_d, omega_d, T/m; the controller's
  ``publish_attitude_target``) -> VehicleAttitudeSetpoint (q_d, thrust_body, yaw_sp_move_rate;
  :func:`vtol_tracking.core.setpoints.attitude_setpoint`).
* OffboardControlMode (thrust_and_torque, or attitude) goes out with the setpoints every
  1 / ``offboard_rate`` of the node's clock: when commands stop, the stream stops, and PX4's
  offboard-loss failsafe takes over (COM_OF_LOSS_T, then COM_OBL_RC_ACT).
* Timestamps (``setpoint_timestamp``): the node's clock in us, as PX4's ROS 2 examples
  (``clock``), or the command's stamp (``command``: exact in lockstep). ``timestamp_sample`` of
  the thrust and torque setpoints is always the command's stamp, i.e. the pose it answers.

Services (std_srvs/Trigger): ``~/arm``, ``~/disarm``, ``~/offboard`` send VehicleCommand
(400 with param1 1 / 0, 176 with param1 1, param2 6); the reply says the command was sent, and
PX4's answer (vehicle_command_ack) shows in ``px4_bridge/status`` (``last_command``). The
bridge never arms by itself. Deactivating sends a last safe setpoint (``final_setpoint``) and
stops the stream.
"""

from __future__ import annotations

import math
import sys

from ..core import setpoints as sp
from ..errors import InterfacesMissing
from ..exit_codes import EXIT_BAD_PARAMETER
from ..ros import io, px4_cdr, status, topics
from ..ros.runtime import run
from .bridge_base import BridgeNode

_NAN3 = (math.nan,) * 3
_NAN4 = (math.nan,) * 4
_NAV_NAMES = {
    0: 'manual',
    1: 'altitude',
    2: 'position',
    3: 'mission',
    4: 'hold',
    5: 'return',
    12: 'descend',
    13: 'termination',
    14: 'offboard',
    15: 'stabilized',
    17: 'takeoff',
    18: 'land',
}


def _px4():
    from .. import interfaces

    return interfaces.import_msgs('px4_msgs')


class Px4BridgeNode(BridgeNode):
    NODE_NAME = 'px4_bridge'
    NODE_KIND = 'px4_bridge'
    STATUS_TOPIC = topics.PX4_BRIDGE_STATUS

    def make_interfaces(self) -> None:
        from std_srvs.srv import Trigger

        v = self.values
        msgs = self.msgs = _px4()
        self.thrust_torque = v['output_mode'] == 'thrust_torque'
        self.pose_out = v['pose_source'] == 'odometry'
        self.imu_from_odometry = v['imu_source'] == 'odometry'
        self.sample_stamp = v['measurement_stamp'] == 'sample'
        self.command_stamp = v['setpoint_timestamp'] == 'command'
        self.ocm_period_ns = int(round(1e9 / float(v['offboard_rate'])))
        self.system_id = int(v['px4.system_id'])
        self._last_ocm_ns = None
        self._last_q = None  # REP-103 attitude of the last odometry (imu.orientation, heading)
        self._last_cmd_ns = None
        self._last_qd = None
        self.px4_state = {}
        self.last_command = 'none sent'
        out, inn = topics.PX4_OUT.profile(), topics.PX4_IN.profile()
        r, wf, bf = self.raw, self.world_frame, self.body_frame

        self.subs, self.pubs = [], []
        if self.pose_out or self.imu_from_odometry:
            self.subs.append(
                self.create_subscription(
                    msgs.VehicleOdometry,
                    v['px4.vehicle_odometry'],
                    self._on_odometry,
                    out,
                    raw=True,
                )
            )
        if not self.imu_from_odometry:
            self.subs.append(
                self.create_subscription(
                    msgs.VehicleAngularVelocity,
                    v['px4.vehicle_angular_velocity'],
                    self._on_angular_velocity,
                    out,
                    raw=True,
                )
            )
        self.subs.append(
            self.create_subscription(
                msgs.VehicleStatus, v['px4.vehicle_status'], self._on_status, out
            )
        )
        self.subs.append(
            self.create_subscription(
                msgs.VehicleCommandAck, v['px4.vehicle_command_ack'], self._on_ack, out
            )
        )
        self.o_pose = io.Output(self, topics.POSE, wf, r) if self.pose_out else None
        self.o_imu = io.Output(self, topics.IMU, bf, r)
        if self.thrust_torque:
            self.i_cmd = io.Input(self, topics.CMD_WRENCH, self._on_wrench, r)
            self.p_thrust = self.create_publisher(
                msgs.VehicleThrustSetpoint, v['px4.vehicle_thrust_setpoint'], inn
            )
            self.p_torque = self.create_publisher(
                msgs.VehicleTorqueSetpoint, v['px4.vehicle_torque_setpoint'], inn
            )
            self.pubs += [self.p_thrust, self.p_torque]
            self.ocm_kind = 'thrust_and_torque'
        else:
            from sensor_msgs.msg import Imu

            self.i_cmd = None
            self.subs.append(
                self.create_subscription(
                    Imu,
                    topics.ATTITUDE_TARGET.name,
                    self._on_target,
                    topics.ATTITUDE_TARGET.sub_qos.profile(),
                    raw=True,
                )
            )
            self.p_att = self.create_publisher(
                msgs.VehicleAttitudeSetpoint, v['px4.vehicle_attitude_setpoint'], inn
            )
            self.pubs.append(self.p_att)
            self.ocm_kind = 'attitude'
        self.p_ocm = self.create_publisher(
            msgs.OffboardControlMode, v['px4.offboard_control_mode'], inn
        )
        self.p_cmd = self.create_publisher(msgs.VehicleCommand, v['px4.vehicle_command'], inn)
        self.pubs += [self.p_ocm, self.p_cmd]
        self.srvs = [
            self.create_service(Trigger, '~/arm', self._srv_arm),
            self.create_service(Trigger, '~/disarm', self._srv_disarm),
            self.create_service(Trigger, '~/offboard', self._srv_offboard),
        ]
        self.counts.update(
            odometry=0, angular_velocity=0, invalid_odometry=0, rejected_frame=0, ocm=0, resent=0
        )
        self._last_sent = []  # (publisher, bytes) of the last command's setpoints

    def describe(self) -> str:
        v = self.values
        return (
            f'output {v["output_mode"]}, pose {v["pose_source"]}, imu {v["imu_source"]}, '
            f'timestamps {v["setpoint_timestamp"]}, OffboardControlMode at '
            f'{float(v["offboard_rate"]):g} Hz'
        )

    def drop_interfaces(self) -> None:
        for s in getattr(self, 'subs', ()):
            self.destroy_subscription(s)
        if getattr(self, 'i_cmd', None) is not None:
            self.destroy_subscription(self.i_cmd.sub)
        for o in (getattr(self, 'o_pose', None), getattr(self, 'o_imu', None)):
            if o is not None:
                self.destroy_publisher(o.pub)
        for p in getattr(self, 'pubs', ()):
            self.destroy_publisher(p)
        for s in getattr(self, 'srvs', ()):
            self.destroy_service(s)
        self.subs, self.pubs, self.srvs, self.i_cmd, self.o_pose, self.o_imu = (
            [],
            [],
            [],
            None,
            None,
            None,
        )

    # --- measurements --------------------------------------------------------------------------
    def _stamp(self, ts: int, tss: int) -> int:
        return sp.us_to_ns(tss or ts) if self.sample_stamp else self.now_ns()

    def _on_odometry(self, buf) -> None:
        ts, tss, frame, pos, q, w = px4_cdr.unpack_odometry(buf)
        self.counts['odometry'] += 1
        self.win.add('odometry')
        ns = self._stamp(ts, tss)
        pose = None
        if frame in (sp.POSE_FRAME_NED, sp.POSE_FRAME_FRD):
            pose = sp.odometry_to_pose(pos, q)
        else:
            self.counts['rejected_frame'] += 1
        if pose is None:
            self.counts['invalid_odometry'] += 1
        else:
            self._last_q = pose[3:]
        if self.active and ns == self._last_cmd_ns and self._last_sent:
            # the same sample again (a lockstep resend, after a setpoint was lost on the way to
            # a best-effort reader): the answer is the one already sent
            self.counts['resent'] += 1
            for pub, b in self._last_sent:
                pub.publish(b)
        if self.imu_from_odometry:
            # imu first: a realtime controller steps on the pose with the latest gyro
            self._publish_imu(ns, w)
        if self.o_pose is not None:
            # an invalid sample still goes out, as NaN with its stamp: every stamp is answered
            self.o_pose.publish(ns, *(pose or (*_NAN3, *_NAN4)))

    def _on_angular_velocity(self, buf) -> None:
        ts, tss, xyz = px4_cdr.unpack_angular_velocity(buf)
        self.counts['angular_velocity'] += 1
        self.win.add('angular_velocity')
        self._publish_imu(self._stamp(ts, tss), xyz)

    def _publish_imu(self, ns: int, w_frd) -> None:
        w = sp.angular_velocity_to_flu(w_frd) or _NAN3
        self.o_imu.publish_imu(ns, self._last_q or _NAN4, w, _NAN3)

    def _on_status(self, msg) -> None:
        self.px4_state = {
            'px4_armed': msg.arming_state == sp.ARMING_STATE_ARMED,
            'px4_nav_state': _NAV_NAMES.get(msg.nav_state, str(msg.nav_state)),
            'px4_failsafe': bool(msg.failsafe),
        }

    def _on_ack(self, msg) -> None:
        res = sp.ACK_RESULTS.get(msg.result, str(msg.result))
        self.last_command = f'{msg.command}: {res}'
        if msg.result == 0:  # rclpy wants one severity per call site
            self.get_logger().info(f'PX4 answered command {msg.command}: {res}')
        else:
            self.get_logger().warning(f'PX4 answered command {msg.command}: {res}')

    # --- setpoints -----------------------------------------------------------------------------
    def _times(self, ns: int) -> tuple:
        """(timestamp us, now ns of the stream) for a command stamped ns."""
        now = ns if self.command_stamp else self.now_ns()
        return sp.ns_to_us(now), now

    def _offboard(self, ts_us: int, now_ns: int) -> None:
        last = self._last_ocm_ns
        if last is not None and 0 <= now_ns - last < self.ocm_period_ns:
            return
        self._last_ocm_ns = now_ns
        self.counts['ocm'] += 1
        self.p_ocm.publish(px4_cdr.pack_offboard_control_mode(ts_us, **{self.ocm_kind: True}))

    def _on_wrench(self, ns: int, vals, _frame) -> None:
        if not self.active:
            return
        _, _, T, tx, ty, tz = vals
        try:
            thrust, torque, clipped = self.model.to_px4_fast(T, tx, ty, tz)
        except ValueError:
            self.counts['rejected_nonfinite'] += 1
            return
        ts, now = self._times(ns)
        self._offboard(ts, now)
        sample = sp.ns_to_us(ns)
        b_t = px4_cdr.pack_setpoint(ts, sample, thrust)
        b_q = px4_cdr.pack_setpoint(ts, sample, torque)
        self.p_thrust.publish(b_t)
        self.p_torque.publish(b_q)
        self._last_sent = [(self.p_thrust, b_t), (self.p_torque, b_q)]
        self._sent(ns, clipped)

    def _on_target(self, buf) -> None:
        if not self.active:
            return
        ns, q_d, w_d, a = px4_cdr.unpack_imu(buf)
        T = self.mass * a[2]  # linear_acceleration = (0, 0, T/m)
        try:
            q, thrust_body, yaw_rate, clipped = sp.attitude_setpoint(q_d, w_d, T, self.model)
        except ValueError:
            self.counts['rejected_nonfinite'] += 1
            return
        if not sp.finite(*q, yaw_rate):
            self.counts['rejected_nonfinite'] += 1
            return
        ts, now = self._times(ns)
        self._offboard(ts, now)
        b = px4_cdr.pack_attitude_setpoint(ts, yaw_rate, q, thrust_body)
        self.p_att.publish(b)
        self._last_sent = [(self.p_att, b)]
        self._last_qd = q_d
        self._sent(ns, clipped)

    def _sent(self, ns: int, clipped: int) -> None:
        self._last_cmd_ns = ns
        self.counts['commands'] += 1
        self.counts['setpoints'] += 1
        self.win.add('commands')
        if clipped:
            self.counts['clipped'] += clipped
            self.win.add('clipped', clipped)

    def final_setpoint(self, thrust: float) -> str:
        from rclpy.duration import Duration

        ns = self.now_ns()
        ts = sp.ns_to_us(ns)
        self.p_ocm.publish(px4_cdr.pack_offboard_control_mode(ts, **{self.ocm_kind: True}))
        if self.thrust_torque:
            t, q, _ = self.model.to_px4_fast(thrust, 0.0, 0.0, 0.0)
            self.p_thrust.publish(px4_cdr.pack_setpoint(ts, ts, t))
            self.p_torque.publish(px4_cdr.pack_setpoint(ts, ts, q))
            what = f'thrust {thrust:.4g} N, zero torque'
        else:
            heading = self._last_q or self._last_qd or (0.0, 0.0, 0.0, 1.0)
            level = sp.hover_attitude(heading)
            q, t, _, _ = sp.attitude_setpoint(level, (0.0, 0.0, 0.0), thrust, self.model)
            self.p_att.publish(px4_cdr.pack_attitude_setpoint(ts, 0.0, q, t))
            what = f'level attitude, thrust {thrust:.4g} N'
        for p in self.pubs:
            try:
                p.wait_for_all_acked(Duration(nanoseconds=300_000_000))
            except Exception:  # noqa: BLE001 - no reliable reader, or the context is going
                pass
        return what

    # --- commands ------------------------------------------------------------------------------
    def _command(self, command: int, p1: float, p2: float, p3: float) -> None:
        m = self.msgs.VehicleCommand()
        m.timestamp = sp.ns_to_us(self.now_ns())
        m.command = command
        m.param1, m.param2, m.param3 = float(p1), float(p2), float(p3)
        m.target_system = self.system_id
        m.target_component = 1
        m.source_system = 1
        m.source_component = 1
        m.from_external = True
        self.p_cmd.publish(m)

    def _srv_arm(self, _req, res):
        self._command(*sp.arm_command(True))
        res.success, res.message = True, self._sent_text('arm (VehicleCommand 400, param1 1)')
        self.get_logger().info(res.message)
        return res

    def _srv_disarm(self, _req, res):
        self._command(*sp.arm_command(False))
        res.success, res.message = True, self._sent_text('disarm (VehicleCommand 400, param1 0)')
        self.get_logger().info(res.message)
        return res

    def _srv_offboard(self, _req, res):
        if not self.active or self._last_cmd_ns is None:
            res.success = False
            res.message = (
                'not sent: no setpoints are streaming (the bridge is '
                f'{self.lifecycle_state}, commands {self.counts["commands"]}); PX4 refuses '
                'Offboard without an OffboardControlMode stream'
            )
            self.get_logger().warning(res.message)
            return res
        self._command(*sp.offboard_command())
        res.success = True
        res.message = self._sent_text('Offboard (VehicleCommand 176, param1 1, param2 6)')
        self.get_logger().info(res.message)
        return res

    def _sent_text(self, what: str) -> str:
        return f'sent {what}; PX4 answers on vehicle_command_ack (px4_bridge/status: last_command)'

    # --- status --------------------------------------------------------------------------------
    def tasks(self) -> list:
        vals = self.base_values()
        vals.update(
            output_mode=self.values['output_mode'],
            last_command=self.last_command,
            **self.px4_state,
        )
        level, msg = status.OK, f'{self.values["output_mode"]}: streaming'
        if not self.active:
            level, msg = status.WARN, f'{self.lifecycle_state}: no setpoints'
        elif self.counts['commands'] == 0:
            level, msg = status.WARN, 'active, no command from the controller yet'
        elif self.px4_state and self.px4_state.get('px4_nav_state') != 'offboard':
            level, msg = status.WARN, f'PX4 in {self.px4_state["px4_nav_state"]}, not Offboard'
        if self.win.n.get('clipped'):
            level = max(level, status.WARN)
            msg += f'; {self.win.n["clipped"]} setpoint components clipped to [-1, 1]'
        if self.counts['invalid_odometry']:
            msg += f'; {self.counts["invalid_odometry"]} invalid odometry samples'
        return [status.Task('bridge', level, msg, vals)]


def main(args=None) -> int:
    try:
        _px4()
    except InterfacesMissing as exc:
        print(f'[px4_bridge] error: {exc}', file=sys.stderr, flush=True)
        return EXIT_BAD_PARAMETER
    return run(Px4BridgeNode, args)


if __name__ == '__main__':
    sys.exit(main())
