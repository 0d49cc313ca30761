"""controller: the velocity-free tracking law (Theorem 1) on measured pose and body rates.

Subscribes (all topic names relative, so namespaces and remaps apply):
  pose (geometry_msgs/PoseStamped), imu (sensor_msgs/Imu; angular_velocity only), both with a
  best-effort QoS that matches best-effort and reliable publishers;
  reference/pose, reference/accel, reference/jerk, reference/snap (one sample per stamp).
It subscribes to NO linear-velocity topic: not reference/twist, not odometry. The reference
velocity, which only feeds the v_hat diagnostic, is estimated from consecutive samples.

Each pose sample is one control step at its header stamp (never at arrival time). The
reference and imu samples used are the latest with stamp <= the pose stamp (extrapolated with
their derivatives when the stamps differ). In ``mode: lockstep`` the step waits until those
answers are final (a sample with stamp >= the pose stamp has arrived on every input),
bounded by ``sync_timeout``: a lockstep run is deterministic.

Publishes cmd/wrench (WrenchStamped, body FLU, force.z = thrust N, torque N m, stamp = the pose
stamp it answers) and, every ``diagnostics_decimation`` steps, controller/velocity_estimate,
controller/attitude_setpoint, controller/angular_velocity_setpoint, controller/position_error;
controller/status (DiagnosticArray) every ``status_period`` wall seconds.

Gains may change at run time (``ros2 param set``); a change is applied between two steps only
if the gain certificate stays valid, otherwise it is rejected with the reason.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (
    AccelStamped,
    PoseStamped,
    QuaternionStamped,
    TwistStamped,
    Vector3Stamped,
    WrenchStamped,
)
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import Imu

from ..core.controller import DIAGNOSTIC_FIELDS, VelocityFreeController
from ..core.gains import Gains, Vehicle, certificate
from ..core.trajectory import from_spec
from ..ros import cdr, convert, params, qos
from ..ros.runtime import RuntimeNode, run
from ..ros.sync import ACCEL, JERK, POSE, SNAP, ImuBuffer, ReferenceAssembler

#: Lockstep: most pose samples kept waiting for their imu/reference (normally one).
MAX_PENDING = 64

_DIAG_INDEX = {name: i for i, (name, _) in enumerate(DIAGNOSTIC_FIELDS)}
_I_E, _I_QD, _I_WD, _I_VHAT = (_DIAG_INDEX[n] for n in ('e', 'Q_d', 'omega_d', 'v_hat'))


class _Window:
    """Counts and timing over one status period."""

    def __init__(self):
        self.reset()

    def reset(self):
        self.pose = self.imu = self.ref = self.steps = 0
        self.step_sum = 0.0
        self.step_max = 0.0
        self.t_first = None
        self.t_last = None
        self.wall0 = time.monotonic()


class ControllerNode(RuntimeNode):
    NODE_NAME = 'controller'

    # --- setup -----------------------------------------------------------------------------------
    def setup(self) -> None:
        v = params.declare(self, params.CONTROLLER, trajectory='optional')
        self.values = v
        self.executor_kind = v['executor']
        self.mode = v['mode']
        self.lockstep = self.mode == 'lockstep'
        self.world_frame, self.body_frame = v['world_frame'], v['body_frame']
        self.control_rate = float(v['control_rate'])
        self.require_certificate = bool(v['require_certificate'])
        self.sync_timeout = float(v['sync_timeout'])
        self.decimation = int(v['diagnostics_decimation'])
        try:
            gains = Gains.from_dict(params.section(v, 'gains'))
            vehicle = Vehicle.from_dict(params.section(v, 'vehicle'))
        except ValueError as exc:
            name = str(exc).split(':', 1)[0]
            raise params.ParameterError(name, str(exc).split(':', 1)[-1].strip()) from None
        self.trajectory = None
        if 'trajectory.type' in v:
            self.trajectory = from_spec(params.trajectory_from_values(v))
        else:
            self.get_logger().warning(
                'no trajectory.* parameters: the gain certificate cannot check '
                'Assumption 1 and uses sup|p_ddot_d| = 0 in (36)'
            )
        self.vehicle = vehicle
        self.cert = self._certificate(gains)
        if not self.cert.ok:
            msg = 'the gain certificate is not valid:\n' + self.cert.text()
            if self.require_certificate:
                raise params.ParameterError(
                    'gains', msg + '\n(set require_certificate: false to run anyway)'
                )
            self.get_logger().warning(msg)
        self.ctrl = VelocityFreeController(gains, vehicle)

        self.refs = ReferenceAssembler()
        self.imu = ImuBuffer()
        self._last_ns = -1
        self._pending = deque()  # (ns, (p, Q), wall time) waiting for imu/reference, in order
        self._k = 0
        self.counts = dict(
            rejected_nonfinite=0,
            rejected_stale=0,
            repeated=0,
            rejected_imu=0,
            deferred=0,
            sync_timeouts=0,
            pending_dropped=0,
            no_input=0,
            law_errors=0,
        )
        self.last_error = ''
        self.peak_thrust = 0.0
        self.peak_torque = 0.0
        self.last_e = float('nan')
        self.last_t = float('nan')
        self.win = _Window()

        # messages are created once and refilled (no allocation on the control path)
        self.m_wrench = WrenchStamped()
        self.m_wrench.header.frame_id = self.body_frame
        self.m_vel = TwistStamped()
        self.m_vel.header.frame_id = self.world_frame
        self.m_att = QuaternionStamped()
        self.m_att.header.frame_id = self.world_frame
        self.m_rate = Vector3Stamped()
        self.m_rate.header.frame_id = self.body_frame
        self.m_err = Vector3Stamped()
        self.m_err.header.frame_id = self.world_frame

        self.raw = bool(v['raw_io'])
        rq = (
            qos.REFERENCE
            if v['reference_durability'] == 'transient_local'
            else qos.REFERENCE_VOLATILE
        )
        r = self.raw
        self.create_subscription(
            PoseStamped,
            'pose',
            self._on_pose_raw if r else self._on_pose_msg,
            qos.SENSOR_IN,
            raw=r,
        )
        self.create_subscription(
            Imu, 'imu', self._on_imu_raw if r else self._on_imu_msg, qos.SENSOR_IN, raw=r
        )
        self.create_subscription(
            PoseStamped,
            'reference/pose',
            self._on_ref_pose_raw if r else self._on_ref_pose,
            rq,
            raw=r,
        )
        self.create_subscription(
            AccelStamped,
            'reference/accel',
            self._on_ref_accel_raw if r else self._on_ref_accel,
            rq,
            raw=r,
        )
        self.create_subscription(
            Vector3Stamped,
            'reference/jerk',
            self._on_ref_jerk_raw if r else self._on_ref_jerk,
            rq,
            raw=r,
        )
        self.create_subscription(
            Vector3Stamped,
            'reference/snap',
            self._on_ref_snap_raw if r else self._on_ref_snap,
            rq,
            raw=r,
        )
        self.p_wrench = self.create_publisher(WrenchStamped, 'cmd/wrench', qos.RELIABLE)
        self.p_vel = self.create_publisher(
            TwistStamped, 'controller/velocity_estimate', qos.RELIABLE
        )
        self.p_att = self.create_publisher(
            QuaternionStamped, 'controller/attitude_setpoint', qos.RELIABLE
        )
        self.p_rate = self.create_publisher(
            Vector3Stamped, 'controller/angular_velocity_setpoint', qos.RELIABLE
        )
        self.p_err = self.create_publisher(
            Vector3Stamped, 'controller/position_error', qos.RELIABLE
        )
        self.p_status = self.create_publisher(DiagnosticArray, 'controller/status', qos.RELIABLE)
        self.k_wrench = cdr.StampedPacker(self.body_frame, 6)
        self.k_vel = cdr.StampedPacker(self.world_frame, 6)
        self.k_att = cdr.StampedPacker(self.world_frame, 4)
        self.k_rate = cdr.StampedPacker(self.body_frame, 3)
        self.k_err = cdr.StampedPacker(self.world_frame, 3)
        self._last_wrench = None  # what answered the last stamp (bytes or message)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(v['status_period']), self._publish_status, clock=steady)
        if self.lockstep:
            self.create_timer(
                min(0.05, self.sync_timeout / 4.0), self._check_pending, clock=steady
            )
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.get_logger().info(
            f'{self.mode} control at {self.control_rate:g} Hz, executor {self.executor_kind}; '
            f'certificate {"valid" if self.cert.ok else "NOT valid"} '
            + ', '.join(f'{k} {m:+.3g}' for k, m in self.cert.margins.items())
        )

    def _certificate(self, gains: Gains):
        return certificate(gains, self.vehicle, self.trajectory, control_rate=self.control_rate)

    # --- parameters at run time ---------------------------------------------------------------
    def _on_set_parameters(self, changed) -> SetParametersResult:
        gain_changes = {
            p.name[len('gains.') :]: p.value for p in changed if p.name.startswith('gains.')
        }
        for p in changed:
            spec = params.SPEC_BY_NAME.get(p.name)
            if spec is not None:
                try:
                    params.coerce_spec(spec, p.value)
                except params.ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        if not gain_changes:
            return SetParametersResult(successful=True)
        try:
            cur = self.ctrl.gains.to_dict()
            cur.update(gain_changes)
            gains = Gains.from_dict(cur)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        cert = self._certificate(gains)
        if not cert.ok and self.require_certificate:
            failed = ', '.join(cert.errors + cert.warnings)
            return SetParametersResult(
                successful=False,
                reason=(
                    f'rejected: the gain certificate would not be valid ({failed}):\n{cert.text()}'
                ),
            )
        self._next_gains, self._next_cert = gains, cert
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, changed) -> None:
        for p in changed:
            if p.name == 'diagnostics_decimation':
                self.decimation = int(p.value)
        if any(p.name.startswith('gains.') for p in changed) and getattr(
            self, '_next_gains', None
        ):
            self.ctrl.set_gains(self._next_gains)
            self.cert = self._next_cert
            self._next_gains = None
            self.get_logger().info(
                'gains changed: '
                + ', '.join(f'{p.name}={p.value}' for p in changed)
                + '; certificate '
                + ('valid' if self.cert.ok else 'NOT valid')
            )

    # --- inputs (raw CDR bytes, or messages with raw_io: false) -------------------------------
    def _on_imu_raw(self, buf) -> None:
        ns, w = cdr.unpack_imu_angular_velocity(buf)
        self._on_imu(ns, w)

    def _on_imu_msg(self, msg: Imu) -> None:
        w = msg.angular_velocity
        self._on_imu(convert.stamp_ns(msg.header.stamp), (w.x, w.y, w.z))

    def _on_imu(self, ns: int, w_ros) -> None:
        w = convert.values3_to_paper(*w_ros)
        if w is None:
            self.counts['rejected_imu'] += 1
            return
        if self.imu.add(ns, w):
            self.win.imu += 1
            if self._pending:
                self._try_pending()

    def _on_ref(self, ns: int, slot: int, value, yaw: float = 0.0) -> None:
        if value is None:
            self.counts['rejected_nonfinite'] += 1
            return
        if self.refs.add(ns, slot, value, yaw):
            self.win.ref += 1
            if self._pending:
                self._try_pending()

    def _on_ref_pose_raw(self, buf) -> None:
        ns, v = cdr.unpack_pose_stamped(buf)
        self._on_ref(ns, POSE, convert.finite3(v[:3]), convert.yaw_of_values(*v[3:]))

    def _on_ref_accel_raw(self, buf) -> None:
        ns, v = cdr.unpack_vector3_stamped(buf)
        self._on_ref(ns, ACCEL, convert.finite3(v))

    def _on_ref_jerk_raw(self, buf) -> None:
        ns, v = cdr.unpack_vector3_stamped(buf)
        self._on_ref(ns, JERK, convert.finite3(v))

    def _on_ref_snap_raw(self, buf) -> None:
        ns, v = cdr.unpack_vector3_stamped(buf)
        self._on_ref(ns, SNAP, convert.finite3(v))

    def _on_ref_pose(self, msg: PoseStamped) -> None:
        self._on_ref(
            convert.stamp_ns(msg.header.stamp),
            POSE,
            convert.vector3_tuple(msg.pose.position),
            convert.yaw_of(msg.pose.orientation),
        )

    def _on_ref_accel(self, msg: AccelStamped) -> None:
        self._on_ref(
            convert.stamp_ns(msg.header.stamp), ACCEL, convert.vector3_tuple(msg.accel.linear)
        )

    def _on_ref_jerk(self, msg: Vector3Stamped) -> None:
        self._on_ref(convert.stamp_ns(msg.header.stamp), JERK, convert.vector3_tuple(msg.vector))

    def _on_ref_snap(self, msg: Vector3Stamped) -> None:
        self._on_ref(convert.stamp_ns(msg.header.stamp), SNAP, convert.vector3_tuple(msg.vector))

    def _on_pose_raw(self, buf) -> None:
        ns, vals = cdr.unpack_pose_stamped(buf)
        self._on_pose(ns, vals)

    def _on_pose_msg(self, msg: PoseStamped) -> None:
        self._on_pose(convert.stamp_ns(msg.header.stamp), convert.pose_values(msg.pose))

    def _on_pose(self, ns: int, vals) -> None:
        if ns <= self._last_ns:
            if ns == self._last_ns:
                # the same sample again (a lockstep resend): the answer is the wrench already sent
                self.counts['repeated'] += 1
                if self._last_wrench is not None:
                    self.p_wrench.publish(self._last_wrench)
            else:
                self.counts['rejected_stale'] += 1  # stamps going backwards: ignored
            return
        pq = convert.pose_values_to_paper(vals)
        if pq is None:
            self.counts['rejected_nonfinite'] += 1
            self.last_error = (
                f'rejected a non-finite or degenerate pose at stamp {ns * 1e-9:.6f} s'
            )
            self.get_logger().warning(self.last_error, throttle_duration_sec=1.0)
            return
        self.win.pose += 1
        pending = self._pending
        if pending:
            last = pending[-1][0]
            if ns <= last:  # a resend of a sample still waiting, or older than one: not twice
                if ns < last:
                    self.counts['rejected_stale'] += 1
                return
        if self.lockstep and (pending or not (self.imu.last_ns >= ns and self.refs.last_ns >= ns)):
            # wait for the imu and reference answers of this stamp to be final; keep the order
            self.counts['deferred'] += 1
            if len(pending) >= MAX_PENDING:
                pending.popleft()
                self.counts['pending_dropped'] += 1
            pending.append((ns, pq, time.monotonic()))
            self._try_pending()
            return
        self._step(ns, pq)

    def _try_pending(self) -> None:
        """Compute the waiting samples, oldest first, as far as their inputs are final."""
        pending = self._pending
        while pending:
            ns = pending[0][0]
            if not (self.imu.last_ns >= ns and self.refs.last_ns >= ns):
                return
            ns, pq, _ = pending.popleft()
            self._step(ns, pq)

    def _check_pending(self) -> None:
        pending = self._pending
        if not pending or time.monotonic() - pending[0][2] < self.sync_timeout:
            return
        ns, pq, _ = pending.popleft()
        self.counts['sync_timeouts'] += 1
        missing = [n for n, b in (('imu', self.imu), ('reference', self.refs)) if b.last_ns < ns]
        self.last_error = (
            f'no {" and no ".join(missing)} sample for pose stamp {ns * 1e-9:.6f} s '
            f'within sync_timeout = {self.sync_timeout:g} s: using the latest, extrapolated'
        )
        self.get_logger().warning(self.last_error, throttle_duration_sec=1.0)
        self._step(ns, pq)
        self._try_pending()

    # --- one control step ---------------------------------------------------------------------
    def _step(self, ns: int, pq) -> None:
        c0 = time.perf_counter()
        # lockstep: the imu sample of this stamp (deterministic); realtime: the freshest one (a
        # flight controller's gyro may be stamped by another clock than the pose source)
        imu = self.imu.lookup(ns) if self.lockstep else self.imu.latest()
        ref = self.refs.lookup(ns)
        if imu is None or ref is None:
            self.counts['no_input'] += 1
            self.last_error = 'waiting for ' + ' and '.join(
                n for n, x in (('imu', imu), ('reference', ref)) if x is None
            )
            self.get_logger().warning(self.last_error, throttle_duration_sec=2.0)
            return
        p, Q = pq
        t = ns * 1e-9
        try:
            out = self.ctrl.step(t, p, Q, imu[1], ref[1])
        except ValueError as exc:  # (8) violated or a degenerate attitude: no command
            self.counts['law_errors'] += 1
            self.last_error = f'control law failed at t = {t:.6f} s: {exc}'
            self.get_logger().error(self.last_error, throttle_duration_sec=1.0)
            return
        self._last_ns = ns
        T, tau = out.thrust, out.tau
        if self.raw:
            w = self.k_wrench.pack(ns, *convert.wrench_values(T, tau))
        else:
            w = self.m_wrench
            w.header.stamp.sec, w.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            convert.set_wrench(w, T, tau)
        self.p_wrench.publish(w)
        self._last_wrench = w
        k = self._k = self._k + 1
        if T > self.peak_thrust:
            self.peak_thrust = T
        tn = math.sqrt(tau[0] * tau[0] + tau[1] * tau[1] + tau[2] * tau[2])
        if tn > self.peak_torque:
            self.peak_torque = tn
        if (k - 1) % self.decimation == 0:
            self._publish_diagnostics(ns, out.diag.raw_values())
        dt = time.perf_counter() - c0
        win = self.win
        win.steps += 1
        win.step_sum += dt
        if dt > win.step_max:
            win.step_max = dt
        if win.t_first is None:
            win.t_first = t
        win.t_last = t
        self.last_t = t

    def _publish_diagnostics(self, ns: int, d) -> None:
        e = _floats(d[_I_E])
        self.last_e = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        vhat = convert.vec_p2r(_floats(d[_I_VHAT]))
        qd = convert.quat_p2r(_floats(d[_I_QD]))
        wd = convert.vec_p2r(_floats(d[_I_WD]))
        er = convert.vec_p2r(e)
        if self.raw:
            self.p_vel.publish(self.k_vel.pack(ns, *vhat, 0.0, 0.0, 0.0))
            self.p_att.publish(self.k_att.pack(ns, *qd))
            self.p_rate.publish(self.k_rate.pack(ns, *wd))
            self.p_err.publish(self.k_err.pack(ns, *er))
            return
        for m in (self.m_vel, self.m_att, self.m_rate, self.m_err):
            convert.set_stamp(m.header.stamp, ns)
        convert.set_vector3(self.m_vel.twist.linear, vhat)
        q = self.m_att.quaternion
        q.x, q.y, q.z, q.w = qd
        convert.set_vector3(self.m_rate.vector, wd)
        convert.set_vector3(self.m_err.vector, er)
        self.p_vel.publish(self.m_vel)
        self.p_att.publish(self.m_att)
        self.p_rate.publish(self.m_rate)
        self.p_err.publish(self.m_err)

    # --- status -------------------------------------------------------------------------------
    def _publish_status(self) -> None:
        win = self.win
        wall = max(1e-9, time.monotonic() - win.wall0)
        span = (
            (win.t_last - win.t_first)
            if win.t_first is not None and win.t_last is not None
            else 0.0
        )
        st = DiagnosticStatus(
            name=f'{self.get_fully_qualified_name()}', hardware_id='vtol_tracking'
        )
        problems = []
        if not self.cert.ok:
            problems.append(
                'gain certificate not valid: ' + ', '.join(self.cert.errors + self.cert.warnings)
            )
        if self.counts['law_errors'] or self.counts['no_input']:
            problems.append(self.last_error)
        level = DiagnosticStatus.OK
        if problems:
            level = DiagnosticStatus.ERROR if self.counts['law_errors'] else DiagnosticStatus.WARN
        elif (
            self.counts['sync_timeouts']
            or self.counts['rejected_nonfinite']
            or self.counts['rejected_stale']
        ):
            level = DiagnosticStatus.WARN
            problems.append(self.last_error or 'inputs rejected (see counters)')
        st.level = level
        st.message = (
            '; '.join(problems)
            if problems
            else (
                f'{self.mode}: tracking, |e| = {self.last_e:.4g} m'
                if self._k
                else f'{self.mode}: waiting for pose'
            )
        )
        vals = {
            'mode': self.mode,
            'executor': self.executor_kind,
            'steps': self._k,
            'sim_time_s': f'{self.last_t:.6f}',
            'position_error_m': f'{self.last_e:.6g}',
            'peak_thrust_N': f'{self.peak_thrust:.6g}',
            'peak_torque_Nm': f'{self.peak_torque:.6g}',
            'pose_rate_hz_wall': f'{win.pose / wall:.1f}',
            'imu_rate_hz_wall': f'{win.imu / wall:.1f}',
            'reference_rate_hz_wall': f'{win.ref / wall:.1f}',
            'step_rate_hz_sim': f'{(win.steps - 1) / span:.1f}' if span > 0 else 'nan',
            'step_compute_mean_us': f'{1e6 * win.step_sum / win.steps:.1f}'
            if win.steps
            else 'nan',
            'step_compute_max_us': f'{1e6 * win.step_max:.1f}',
            'realtime_factor': f'{span / wall:.3f}' if span > 0 else 'nan',
        }
        for k, m in self.cert.margins.items():
            vals[f'certificate_margin_{k}'] = f'{m:+.6g}'
        vals['certificate_valid'] = str(self.cert.ok).lower()
        vals.update({k: str(n) for k, n in self.counts.items()})
        st.values = [KeyValue(key=k, value=str(x)) for k, x in vals.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.p_status.publish(arr)
        win.reset()

    def on_shutdown(self) -> None:
        if getattr(self, 'ctrl', None) is not None and self._k:
            self.get_logger().info(
                f'{self._k} steps; last t = {self.last_t:.3f} s, |e| = {self.last_e:.4g} m, '
                f'peak thrust '
                f'{self.peak_thrust:.4g} N, peak |tau| {self.peak_torque:.4g} N m; '
                + ', '.join(f'{k} {n}' for k, n in self.counts.items() if n)
            )


def _floats(v):
    if hasattr(v, 'tolist'):
        return v.tolist()
    return [float(x) for x in v]


def main(args=None) -> int:
    return run(ControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
