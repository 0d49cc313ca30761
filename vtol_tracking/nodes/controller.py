"""controller: the velocity-free tracking law (Theorem 1), a managed (lifecycle) node.

Interfaces (entries of :mod:`vtol_tracking.ros.topics`; names relative, so namespaces and remaps
apply):

* subscribes ``pose`` (best effort: matches best-effort and reliable sources; in realtime the
  newest sample only, so a controller that falls behind answers the latest pose); ``imu``
  (angular_velocity only; not with ``angular_velocity_source: pose``); ``reference/pose``,
  ``/accel``, ``/jerk``, ``/snap`` (not with ``reference_source: internal``). It subscribes to NO
  linear-velocity topic; the reference velocity, which only feeds the v_hat diagnostic, is
  estimated from consecutive samples.
* publishes ``cmd/wrench`` (WrenchStamped, body FLU: force.z = thrust N, torque N m; stamp = the
  pose it answers), in every mode: one per pose, and in realtime a timer keeps it at
  control_rate when no pose arrives; ``controller/*`` every ``diagnostics_decimation`` steps;
  ``cmd/attitude_target`` with ``publish_attitude_target``; ``controller/status`` and
  ``/diagnostics`` (:mod:`vtol_tracking.ros.status`).
* services ``~/start`` and ``~/hold`` (std_srvs/Trigger) with ``reference_source: internal``;
  the lifecycle services (``ros2 lifecycle set /controller activate``).

Every step goes through :class:`vtol_tracking.core.supervisor.Supervisor`: input checks,
failsafe modes (WAITING / TRACKING / HOLD / LAND / CUT), limits and the measured-rate check.
In ``mode: lockstep`` a pose waits until its imu and reference samples are final
(:class:`vtol_tracking.ros.sync.LockstepGate`, bounded by sync_timeout) and every pose stamp is
answered: a lockstep run is deterministic.

Lifecycle: configure (parameters, certificate, subscriptions) -> activate (commands flow) ->
deactivate (one final safe command, then silence) -> cleanup. With ``autostart`` it configures
and activates at once. SIGINT and SIGTERM send the final safe command, then exit 0.

Gains may change at run time (``ros2 param set``); a change is applied between two steps only
if the gain certificate stays valid, otherwise it is rejected with the reason.
"""

from __future__ import annotations

import math
import sys
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from std_srvs.srv import Trigger

from ..core import failsafe as fs
from ..core.controller import DIAGNOSTIC_FIELDS
from ..core.gains import Gains
from ..errors import ParameterError
from ..ros import convert, io, markers, params, status, topics
from ..ros.pipeline import build_control
from ..ros.runtime import ManagedNode, Throttle, run
from ..ros.sync import ACCEL, JERK, POSE, SNAP, LockstepGate

_DIAG_INDEX = {name: i for i, (name, _) in enumerate(DIAGNOSTIC_FIELDS)}
_I_E, _I_QD, _I_WD, _I_VHAT = (_DIAG_INDEX[n] for n in ('e', 'Q_d', 'omega_d', 'v_hat'))
#: rejection counters that make the 'inputs' task WARN
_REJECTIONS = (
    'rejected_nonfinite',
    'rejected_quaternion',
    'rejected_stale',
    'rejected_frame',
    'rejected_jump',
    'rejected_imu',
    'rejected_reference',
)
_MODE_LEVEL = {
    fs.TRACKING: status.OK,
    fs.WAITING: status.WARN,
    fs.HOLD: status.WARN,
    fs.LAND: status.ERROR,
    fs.CUT: status.ERROR,
}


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


class ControllerNode(ManagedNode):
    NODE_NAME = 'controller'

    # --- parameters (declared at construction, read at configure) ------------------------------
    def process_parameters(self) -> tuple:
        self.values = params.declare(self, params.CONTROLLER, trajectory='optional')
        return self.values['executor'], bool(self.values['autostart'])

    def configure(self) -> None:
        v = self.values
        self.mode = v['mode']
        self._system_clock = not self.get_parameter('use_sim_time').value
        self.raw = bool(v['raw_io'])
        self.world_frame, self.body_frame = v['world_frame'], v['body_frame']
        self.period = 1.0 / float(v['control_rate'])
        self.decimation = int(v['diagnostics_decimation'])
        # law, supervisor and input buffers: the one ROS-free construction replay shares
        ctl = self.ctl = build_control(
            v, 0 if self.get_parameter('use_sim_time').value else self._now_ns()
        )
        self.lockstep, self.control_rate = ctl.lockstep, ctl.control_rate
        self.require_certificate, self.internal = ctl.require_certificate, ctl.internal
        self.pose_source, self.vehicle, self.trajectory = (
            ctl.pose_source,
            ctl.vehicle,
            ctl.trajectory,
        )
        self.sup, self.limits = ctl.sup, ctl.limits
        self.refs, self.imu, self.clock_ref = ctl.refs, ctl.imu, ctl.clock_ref
        for w in ctl.warnings:
            self.get_logger().warning(w)
        self.cert = ctl.certificate()
        if not self.cert.ok:
            msg = 'the gain certificate is not valid:\n' + self.cert.text()
            if self.require_certificate:
                raise ParameterError(
                    'gains', msg + '\n(set require_certificate: false to run anyway)'
                )
            self.get_logger().warning(msg)
        self.refuse_multiple = bool(v['refuse_multiple_publishers'])

        self.gate = LockstepGate(ctl.ready, float(v['sync_timeout'])) if self.lockstep else None
        self.qos_incompatible = {}  # topic -> what the incompatible-QoS event said
        self.inputs = []
        # realtime: depth 1 (the newest sample); lockstep: the topic's depth (nothing is shed)
        sensor = None if self.lockstep else topics.SENSOR_LATEST
        self.inputs.append(
            io.Input(
                self,
                topics.POSE,
                self._on_pose,
                self.raw,
                frame=True,
                qos=sensor,
                event_callbacks=self._qos_events(topics.POSE, sensor),
            )
        )
        if not self.pose_source:
            self.inputs.append(
                io.Input(
                    self,
                    topics.IMU,
                    self._on_imu,
                    self.raw,
                    qos=sensor,
                    event_callbacks=self._qos_events(topics.IMU, sensor),
                )
            )
        if not self.internal:
            rq = (
                topics.REFERENCE
                if v['reference_durability'] == 'transient_local'
                else topics.REFERENCE_VOLATILE
            )
            for topic, slot, n in (
                (topics.REFERENCE_POSE, POSE, 7),
                (topics.REFERENCE_ACCEL, ACCEL, 3),
                (topics.REFERENCE_JERK, JERK, 3),
                (topics.REFERENCE_SNAP, SNAP, 3),
            ):
                self.inputs.append(
                    io.Input(
                        self,
                        topic,
                        self._on_ref(slot),
                        self.raw,
                        n=n,
                        qos=rq,
                        event_callbacks=self._qos_events(topic, rq),
                    )
                )

        # outputs (created once; no allocation on the control path)
        wf, bf, r = self.world_frame, self.body_frame, self.raw
        self.o_wrench = io.Output(self, topics.CMD_WRENCH, bf, r)
        self.o_vel = io.Output(self, topics.VELOCITY_ESTIMATE, wf, r)
        self.o_att = io.Output(self, topics.ATTITUDE_SETPOINT, wf, r)
        self.o_rate = io.Output(self, topics.ANGULAR_VELOCITY_SETPOINT, bf, r)
        self.o_err = io.Output(self, topics.POSITION_ERROR, wf, r)
        self.scene = None
        if float(v['visualization_rate']) > 0.0:  # the ghost body at Q_d and p_d, for RViz
            self.scene = markers.ScenePublisher(
                self,
                markers.SceneMarkers(wf, markers.CONTROLLER_PARTS),
                topics.CONTROLLER_MARKERS,
                float(v['visualization_rate']),
            )
        self._viz_p = None
        self.o_target = (
            io.Output(self, topics.ATTITUDE_TARGET, bf, r)
            if v['publish_attitude_target']
            else None
        )

        self._k = 0
        self._last_wrench = None  # (ns, values) of the last command
        self._last_target = None  # (ns, Q_d, omega_d, accel) of the last attitude target
        self._last_pub = -math.inf  # now (s) of the last published command
        self.last_e = float('nan')
        self.last_t = float('nan')
        self.counts = dict(resent=0, deferred=0, sync_timeouts=0, pending_dropped=0)
        self._warn_timeout = Throttle(1.0)
        self.input_publishers = {}
        self.win = _Window()
        self.active = False
        self._logged_transitions = 0

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._own_timers = []
        if self.lockstep:
            self._own_timers.append(
                self.create_timer(
                    min(0.05, self.gate.sync_timeout / 4.0), self._poll_gate, clock=steady
                )
            )
        else:
            # realtime: keep cmd/wrench flowing when no pose answers (failsafe modes). A watchdog
            # that the commands re-arm (fs.Watchdog): while the poses answer it never fires (a
            # 500 Hz timer that returns at once costs ~2 % of a core in rclpy, and a re-arm at
            # every step ~1.7 %: it wakes the executor's timer thread)
            self._watchdog = fs.Watchdog(self.period, self._now())
            self._tick_timer = self.create_timer(fs.Watchdog.HORIZON * self.period, self._tick)
            self._own_timers.append(self._tick_timer)
        self._own_timers.append(self.create_timer(1.0, self._check_graph, clock=steady))
        if self.lockstep:
            self._tick_timer = None
        self._own_services = []
        if self.internal:
            self._own_services = [
                self.create_service(Trigger, '~/start', self._srv_start),
                self.create_service(Trigger, '~/hold', self._srv_hold),
            ]
        ns = self.get_namespace().strip('/')
        self.status = status.StatusPublisher(
            self,
            topics.CONTROLLER_STATUS,
            self._tasks,
            hardware_id=ns or 'vtol_tracking',
            status_period=float(v['status_period']),
            diagnostics_period=float(v['diagnostics_period']),
        )
        self.p_params = self.create_publisher(
            topics.CONTROLLER_PARAMETERS.msg_class(),
            topics.CONTROLLER_PARAMETERS.name,
            topics.CONTROLLER_PARAMETERS.qos.profile(),
        )
        self._publish_parameters()
        self._param_cb = self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._next = None
        self.get_logger().info(
            f'{v["controller_type"]} {self.mode} control at {self.control_rate:g} Hz, '
            f'executor {self.executor_kind}, '
            f'reference {"internal" if self.internal else "topics"}, omega from '
            f'{"pose" if self.pose_source else "imu"}; certificate '
            f'{"valid" if self.cert.ok else "NOT valid"} '
            + ', '.join(f'{k} {m:+.3g}' for k, m in self.cert.margins.items())
        )

    def _qos_events(self, topic, qos=None):
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import qos_policy_name_from_kind

        q = qos or topic.sub_qos

        def incompatible(info):
            try:  # rmw hands over an int, not a QoSPolicyKind
                policy = qos_policy_name_from_kind(info.last_policy_kind)
            except ValueError:
                policy = str(info.last_policy_kind)
            fix = {
                'DURABILITY': 'a volatile publisher cannot serve a transient-local subscription: '
                'set reference_durability: volatile, or publish transient local',
                'RELIABILITY': 'a best-effort publisher cannot serve a reliable subscription: '
                'publish reliable',
            }.get(policy, 'make the publisher match')
            msg = (
                f'{topic.name}: a publisher offers a QoS incompatible with the subscription '
                f'({q.describe()}; policy {policy}): {fix}'
            )
            self.qos_incompatible[topic.name] = msg  # in the status until cleanup
            self.get_logger().error(msg)

        return SubscriptionEventCallbacks(incompatible_qos=incompatible)

    # --- lifecycle -------------------------------------------------------------------------------
    def activate(self) -> None:
        self.ctl.activate(self._now())
        self.gate and self.gate.clear()
        self.active = True
        self.get_logger().info('active: commands flow')

    def deactivate(self) -> None:
        self._final_command('deactivated')
        self.active = False

    def cleanup(self) -> None:
        self.active = False
        for i in getattr(self, 'inputs', ()):
            self.destroy_subscription(i.sub)
        for o in (
            getattr(self, a, None)
            for a in ('o_wrench', 'o_vel', 'o_att', 'o_rate', 'o_err', 'o_target')
        ):
            if o is not None:
                self.destroy_publisher(o.pub)
        for t in getattr(self, '_own_timers', ()):
            self.destroy_timer(t)
        for s in getattr(self, '_own_services', ()):
            self.destroy_service(s)
        if getattr(self, 'p_params', None) is not None:
            self.destroy_publisher(self.p_params)
            self.p_params = None
        if getattr(self, 'status', None) is not None:
            self.status.destroy()
        if getattr(self, 'scene', None) is not None:
            self.scene.destroy()
            self.scene = None
        if getattr(self, '_param_cb', None) is not None:
            self.remove_on_set_parameters_callback(self._param_cb)
        self.inputs, self._own_timers, self._own_services, self.status, self._param_cb = (
            [],
            [],
            [],
            None,
            None,
        )

    def finish(self) -> None:
        if getattr(self, 'active', False):
            self._final_command('shutting down')
            self.active = False
        if getattr(self, 'sup', None) is not None and getattr(self, '_k', 0):
            s = self.sup
            self.get_logger().info(
                f'{self._k} steps; last t = {self.last_t:.3f} s, |e| = {self.last_e:.4g} m, '
                f'mode {s.mode}, peak thrust {s.peak_thrust:.4g} N, peak |tau| '
                f'{s.peak_torque:.4g} N m; '
                + ', '.join(f'{k} {n}' for k, n in {**s.counts, **self.counts}.items() if n)
            )

    def _final_command(self, why: str) -> None:
        T, tau = self.ctl.final_command()
        ns = self._now_ns()
        self.o_wrench.publish(ns, *convert.wrench_values(T, tau))
        try:
            self.o_wrench.pub.wait_for_all_acked(_duration(0.5))
        except Exception:  # noqa: BLE001 - best effort: no subscriber, or the context is going
            pass
        self.get_logger().info(f'{why}: final command thrust {T:g} N, zero torque')

    # --- time ------------------------------------------------------------------------------------
    def _now_ns(self) -> int:
        # without sim time the ROS clock is the system clock: time.time_ns() is the same clock
        # at a fifth of Clock.now()'s cost (it is read two or three times a step)
        if self._system_clock:
            return time.time_ns()
        return self.get_clock().now().nanoseconds

    def _now(self) -> float:
        return self._now_ns() * 1e-9

    # --- inputs ----------------------------------------------------------------------------------
    def _on_imu(self, ns: int, w, _frame) -> None:
        if not self.active:
            return
        if self.ctl.imu_sample(ns, w, ns * 1e-9 if self.lockstep else self._now):
            self.win.imu += 1
            if self.gate is not None and len(self.gate):
                self._run(self.gate.poll(time.monotonic()))

    def _on_ref(self, slot: int):
        add = self.ctl.reference_handler(slot)

        def handler(ns, v, _frame):
            if add(ns, v):
                self._ref_done()

        return handler

    def _ref_done(self) -> None:
        self.win.ref += 1
        if self.gate is not None and len(self.gate):
            self._run(self.gate.poll(time.monotonic()))

    def _on_pose(self, ns: int, vals, frame_id) -> None:
        if not self.active:
            return
        if ns == self.ctl.last_ns and self._last_wrench is not None:
            # the same sample again (a lockstep resend): the answer is the one already sent,
            # on every output a chain may be waiting on (a bridge flies the attitude target)
            self.counts['resent'] += 1
            self.o_wrench.publish(*self._last_wrench)
            target = self._last_target
            if self.o_target is not None and target is not None and target[0] == ns:
                self.o_target.publish_imu(*target)
            return
        self.win.pose += 1
        self._viz_p = vals[0:3]
        payload = self.ctl.pose_input(vals, frame_id)
        if self.gate is None:
            self._step(ns, payload)
            return
        if ns <= self.gate.last_ns:  # a resend of a sample still waiting: not twice
            return
        self._run(self.gate.offer(ns, payload, time.monotonic()))

    def _poll_gate(self) -> None:
        if self.active and len(self.gate):
            self._run(self.gate.poll(time.monotonic()))

    def _run(self, items) -> None:
        for ns, payload, timed_out in items:
            if timed_out and self._warn_timeout():
                self.get_logger().warning(
                    f'no imu or reference sample for pose stamp {ns * 1e-9:.6f} s within '
                    f'sync_timeout = {self.gate.sync_timeout:g} s: using the latest, extrapolated'
                )
            self._step(ns, payload)

    # --- one control step ------------------------------------------------------------------------
    def _step(self, ns: int, payload) -> None:
        c0 = time.perf_counter()
        t = ns * 1e-9
        now = t if self.lockstep else self._now()
        cmd = self.ctl.step(ns, payload, now)
        if cmd is None:
            return
        self._publish(ns, cmd, now)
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

    def _tick(self) -> None:
        """Realtime watchdog: a command when no pose has been answered for 1.5 to 5 periods
        (:class:`~vtol_tracking.core.failsafe.Watchdog`), then one every period."""
        if not self.active:
            return
        now_ns = self._now_ns()
        now = now_ns * 1e-9
        if now - self._last_pub < 0.5 * self.period:
            return
        self._publish(now_ns, self.sup.tick(now), now, from_timer=True)
        if self._watchdog.fired(now):  # the poses stopped: fill in at the control rate
            self._tick_timer.timer_period_ns = int(self.period * 1e9)
            self._tick_timer.reset()

    def _publish(self, ns: int, cmd, now: float, from_timer: bool = False) -> None:
        vals = convert.wrench_values(cmd.thrust, cmd.tau)
        self.o_wrench.publish(ns, *vals)
        self._last_wrench = (ns, *vals)
        self._last_pub = now
        if self._tick_timer is not None and not from_timer and now >= self._watchdog.rearm_at:
            self._rearm(now)
        self._log_transitions()
        out = cmd.out
        if self.o_target is not None:
            self._publish_target(ns, cmd)
        if out is None:
            return
        if self.scene is not None and self._viz_p is not None and self.scene.due(ns):
            d = out.diag.raw_values()
            e = convert.vec_p2r(d[_I_E])
            p = self._viz_p
            self.scene.publish(
                ns,
                position=p,
                p_d=(p[0] - e[0], p[1] - e[1], p[2] - e[2]),
                Q_d=convert.quat_p2r(d[_I_QD]),
                text=f'{cmd.mode} |e| = {math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2):.2f} m',
            )
        k = self._k = self._k + 1
        if (k - 1) % self.decimation == 0:
            d = out.diag.raw_values()
            e = d[_I_E]
            self.last_e = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            self.o_vel.publish(ns, *convert.vec_p2r(d[_I_VHAT]), 0.0, 0.0, 0.0)
            self.o_att.publish(ns, *convert.quat_p2r(d[_I_QD]))
            self.o_rate.publish(ns, *convert.vec_p2r(d[_I_WD]))
            self.o_err.publish(ns, *convert.vec_p2r(e))

    def _rearm(self, now: float) -> None:
        wd = self._watchdog
        if wd.fast:  # the poses are back: the watchdog waits HORIZON periods again
            self._tick_timer.timer_period_ns = int(wd.HORIZON * self.period * 1e9)
        wd.command(now)
        self._tick_timer.reset()

    def _publish_target(self, ns: int, cmd) -> None:
        if cmd.out is not None:
            d = cmd.out.diag.raw_values()
            Q_d, w_d = d[_I_QD], d[_I_WD]
        else:
            Q_d, w_d = self.sup.safe_attitude(), (0.0, 0.0, 0.0)
        a = cmd.thrust / self.vehicle.mass
        target = self._last_target = (
            ns,
            convert.quat_p2r(Q_d),
            convert.vec_p2r(w_d),
            (0.0, 0.0, a),
        )
        self.o_target.publish_imu(*target)

    def _log_transitions(self) -> None:
        tr = self.sup.failsafe.transitions
        if len(tr) == self._logged_transitions:
            return
        for now, a, b, why in tr[self._logged_transitions :]:
            # one call site per severity: rclpy refuses a severity change at one site
            text = f'{a} -> {b} at t = {now:.3f} s: {why}'
            if b == fs.TRACKING:
                self.get_logger().info(text)
            else:
                self.get_logger().warning(text)
        self._logged_transitions = len(tr)

    # --- graph checks --------------------------------------------------------------------------
    def _check_graph(self) -> None:
        counts = {i.topic.name: i.publisher_count() for i in self.inputs}
        self.input_publishers = counts
        many = [f'{n} publishers on {t}' for t, n in counts.items() if n > 1]
        if many:
            self.get_logger().warning(
                ', '.join(many)
                + (
                    '; refusing those inputs (refuse_multiple_publishers)'
                    if self.refuse_multiple
                    else ' (a rogue publisher?)'
                ),
                throttle_duration_sec=10.0,
            )
        if getattr(self, 'sup', None) is not None:
            self.sup.refused = ', '.join(many) if (many and self.refuse_multiple) else None

    # --- services (reference_source: internal) -------------------------------------------------
    def _srv_start(self, _req, res):
        res.success, res.message = self.clock_ref.start(self._next_stamp())
        self.get_logger().info(res.message)
        return res

    def _srv_hold(self, _req, res):
        res.success, res.message = self.clock_ref.hold(self._next_stamp())
        self.get_logger().info(res.message)
        return res

    def _next_stamp(self) -> float:
        """The next pose stamp on the control grid (s): where a start or hold takes effect."""
        last = self.ctl.last_ns if self.ctl.last_ns >= 0 else self._now_ns()
        return (
            convert.grid_ns(
                convert.grid_index_at_or_after(last + 1, self.control_rate), self.control_rate
            )
            * 1e-9
        )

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
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        if not gain_changes:
            return SetParametersResult(successful=True)
        try:
            cur = self.sup.law.gains.to_dict()
            cur.update(gain_changes)
            gains = Gains.from_dict(cur)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        cert = self.ctl.certificate(gains)
        if not cert.ok and self.require_certificate:
            failed = ', '.join(cert.errors + cert.warnings)
            return SetParametersResult(
                successful=False,
                reason=f'rejected: the gain certificate would not be valid ({failed}):\n'
                + cert.text(),
            )
        self._next = (gains, cert)
        return SetParametersResult(successful=True)

    def _publish_parameters(self) -> None:
        """Every parameter, latched on controller/parameters: a bag keeps what the run used."""
        msg = topics.CONTROLLER_PARAMETERS.msg_class()()
        msg.stamp = self.get_clock().now().to_msg()
        msg.node = self.get_fully_qualified_name()
        msg.new_parameters = [p.to_parameter_msg() for _, p in sorted(self._parameters.items())]
        self.p_params.publish(msg)

    def _after_set_parameters(self, changed) -> None:
        for p in changed:
            if p.name == 'diagnostics_decimation':
                self.decimation = int(p.value)
        if any(p.name.startswith('gains.') for p in changed) and self._next:
            gains, self.cert = self._next
            self.ctl.set_gains(gains)
            self._next = None
            self.get_logger().info(
                'gains changed: '
                + ', '.join(f'{p.name}={p.value}' for p in changed)
                + '; certificate '
                + ('valid' if self.cert.ok else 'NOT valid')
            )
        if getattr(self, 'p_params', None) is not None:
            self._publish_parameters()  # a bag keeps the change at its stamp (replay applies it)

    # --- status -----------------------------------------------------------------------------
    def _tasks(self) -> list:
        if getattr(self, 'sup', None) is None:
            return [status.Task('mode', status.STALE, f'{self.lifecycle_state}: not configured')]
        sup, win = self.sup, self.win
        st = sup.status()
        wall = max(1e-9, time.monotonic() - win.wall0)
        span = (win.t_last - win.t_first) if win.t_first is not None else 0.0
        mode = st['mode']
        if not self.active:
            level, msg = status.STALE, f'{self.lifecycle_state}: no commands'
        else:
            level, msg = (
                _MODE_LEVEL[mode],
                (
                    f'{mode}: {st["mode_reason"]}'
                    if mode != fs.TRACKING
                    else f'{self.mode}: tracking, |e| = {self.last_e:.4g} m'
                ),
            )
        tasks = [
            status.Task(
                'mode',
                level,
                msg,
                {
                    'mode': mode,
                    'lifecycle': self.lifecycle_state,
                    'mode_reason': st['mode_reason'],
                    'transitions': len(sup.failsafe.transitions),
                    'controller_mode': self.mode,
                    'executor': self.executor_kind,
                },
            )
        ]
        rejected = {k: st[k] for k in _REJECTIONS if st[k]}
        many = {t: n for t, n in self.input_publishers.items() if n > 1}
        qos = getattr(self, 'qos_incompatible', {})
        ilevel = (
            status.WARN if (rejected or many or qos or self.counts['sync_timeouts']) else status.OK
        )
        imsg = (
            '; '.join(
                filter(
                    None,
                    [
                        *qos.values(),
                        sup.last_error if rejected else '',
                        ', '.join(f'{n} publishers on {t}' for t, n in many.items()),
                        f'{self.counts["sync_timeouts"]} sync timeouts'
                        if self.counts['sync_timeouts']
                        else '',
                    ],
                )
            )
            or 'inputs fine'
        )
        ivals = {
            'pose_rate_hz_wall': win.pose / wall,
            'imu_rate_hz_wall': win.imu / wall,
            'reference_rate_hz_wall': win.ref / wall,
        }
        ivals.update({f'publishers:{t}': n for t, n in self.input_publishers.items()})
        ivals.update({f'qos_incompatible:{t}': True for t in qos})
        ivals.update({k: st[k] for k in _REJECTIONS + ('repeated', 'reference_held')})
        if self.gate is not None:
            self.counts.update(
                deferred=self.gate.deferred,
                sync_timeouts=self.gate.sync_timeouts,
                pending_dropped=self.gate.dropped,
            )
        ivals.update(self.counts)
        tasks.append(status.Task('inputs', ilevel, imsg, ivals))
        rl = st['rate_check']
        clevel = {'OK': status.OK, 'WARN': status.WARN, 'ERROR': status.ERROR}[rl]
        if not self.cert.ok:
            clevel = max(clevel, status.WARN)
        cmsg = (
            'certificate valid'
            if self.cert.ok
            else (
                'gain certificate not valid: ' + ', '.join(self.cert.errors + self.cert.warnings)
            )
        )
        if rl != 'OK':
            cmsg += (
                f'; measured pose rate {st["measured_pose_rate_hz"]:.1f} Hz, the certificate '
                f'needs {st["certified_pose_rate_hz"]:.0f} Hz ({rl})'
            )
        cvals = {f'certificate_margin_{k}': m for k, m in self.cert.margins.items()}
        cvals.update(
            certificate_valid=self.cert.ok,
            measured_pose_rate_hz=st['measured_pose_rate_hz'],
            certified_pose_rate_hz=st['certified_pose_rate_hz'],
            rate_check=rl,
        )
        tasks.append(status.Task('certificate', clevel, cmsg, cvals))
        lvl = status.ERROR if st['law_errors'] else status.OK
        tasks.append(
            status.Task(
                'command',
                lvl,
                sup.last_error if st['law_errors'] else f'{st["saturated"]} saturated steps',
                {
                    'steps': self._k,
                    'commands': st['steps'],
                    'sim_time_s': f'{self.last_t:.6f}',
                    'position_error_m': self.last_e,
                    'peak_thrust_N': st['peak_thrust_N'],
                    'peak_torque_Nm': st['peak_torque_Nm'],
                    'saturated': st['saturated'],
                    'gaps': st['gaps'],
                    'law_errors': st['law_errors'],
                    'failsafe_steps': st['failsafe_steps'],
                    'reinitialized': st['reinitialized'],
                    'step_rate_hz_sim': (win.steps - 1) / span if span > 0 else None,
                    'step_compute_mean_us': 1e6 * win.step_sum / win.steps if win.steps else None,
                    'step_compute_max_us': 1e6 * win.step_max,
                    'realtime_factor': span / wall if span > 0 else None,
                },
            )
        )
        return tasks

    def _tasks_and_reset(self) -> list:
        return self._tasks()


def _duration(seconds: float):
    from rclpy.duration import Duration

    return Duration(nanoseconds=int(seconds * 1e9))


def main(args=None) -> int:
    return run(ControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
