"""simulator: the rigid-body plant (1), integrated with RK4; it owns simulated time.

Interfaces (entries of :mod:`vtol_tracking.ros.topics`):

* subscribes ``cmd/wrench`` (WrenchStamped, body FLU: force.z = thrust, torque);
* publishes ``pose`` (PoseStamped at control_rate, world frame), ``imu`` (sensor_msgs/Imu at
  imu_rate: orientation, angular_velocity and linear_acceleration = specific force, body FLU),
  ``ground_truth/odom`` (nav_msgs/Odometry at ground_truth_rate: pose in world_frame, twist in
  the child frame body_frame as Odometry specifies), ``/clock`` (every clock_decimation control
  steps), ``simulator/status`` and ``/diagnostics``.

The vehicle parameters are its own (``plant.*``, defaulting to ``vehicle.*``), so the truth may
differ from the controller's model. ``faults.*`` (all off by default; vtol_tracking.core.faults)
add pose noise, latency, rate, dropouts and outliers, gyro noise and bias, wind and motor lag,
from one seed: a lockstep run with faults repeats bit for bit.

Modes (``mode``):
  lockstep  the plant advances one control period only after it received the wrench whose stamp
            answers the pose it published (with pose latency: that pose's own, older, stamp).
            A dropped pose is published as a NaN pose with its stamp (what mocap drivers send on
            lost tracking), so every published stamp gets one answer; between pose captures
            (faults.pose_rate) nothing is published and the wrench is held. Deterministic; as
            fast as DDS allows. Without an answer for wrench_timeout wall seconds it reports it
            and stops (exit code 3).
  realtime  paced by the wall clock; the latest wrench is held (zero-order hold); a dropped pose
            is not published. Latency pose -> wrench and the fraction of late periods (no
            answer before the next step) are measured.
With ``autopilot.type: px4 | mavros`` an autopilot front end (:mod:`.sim_autopilot`) stands
between a bridge and the plant: PX4's uXRCE-DDS topics or MAVROS' AttitudeTarget instead of
cmd/wrench (docs/flying.md).
At start it waits (start_timeout) until the controller has matched pose, imu and cmd/wrench
(and, with wait_for_reference, a reference/snap publisher exists). With stop_time > 0 it exits
(code 0) when simulated time reaches it.
"""

from __future__ import annotations

import math
import sys
import threading
import time

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

from ..core.actuators import MotorLag
from ..core.faults import FaultConfig, FaultSources, PoseSample
from ..core.plant import PlantParams, PlantState, RigidBodyPlant
from ..errors import ParameterError
from ..exit_codes import EXIT_TIMEOUT
from ..ros import cdr, convert, io, markers, params, status, topics
from ..ros.runtime import RuntimeNode, Throttle, run
from . import sim_autopilot

_NAN_POSE = (math.nan,) * 3, (math.nan,) * 4


def advance_plant(plant, thrust, tau, h, t0, t1, substeps, imu_grid, publish_imu, force=None):
    """Hold (thrust, tau) on ``plant`` over one control period h s, stamps t0 -> t1 ns, in
    ``substeps`` RK4 steps; ``publish_imu(ns)`` at each point of ``imu_grid`` (a convert.Grid)
    due strictly inside the period, with the plant at that sub-step (imu_rate > control_rate).
    The point at t1 is the next tick's. ROS-free, so the sub-step branch is unit-tested."""
    if substeps == 1 or imu_grid.next_ns >= t1:
        plant.step(thrust, tau, h, substeps, force)
        return
    h_sub = h / substeps  # imu samples fall between control steps: step sub-step by sub-step
    for i in range(1, substeps + 1):
        plant.step(thrust, tau, h_sub, 1, force)
        ns = t0 + int(round(i * (t1 - t0) / substeps))
        if i < substeps and imu_grid.due(ns):
            publish_imu(ns)


class SimulatorNode(RuntimeNode):
    NODE_NAME = 'simulator'

    # --- setup -----------------------------------------------------------------------------------
    def setup(self) -> None:
        ov = {n: p.value for n, p in self._parameter_overrides.items()}
        # plant.* default to the controller's model vehicle.* (as the offline simulator does)
        plant_defaults = {
            f'plant.{k}': ov[f'vehicle.{k}']
            for k in ('mass', 'inertia', 'gravity')
            if f'vehicle.{k}' in ov
        }
        v = params.declare(self, params.SIMULATOR, default_overrides=plant_defaults)
        self.values = v
        self.executor_kind = v['executor']
        self.mode = v['mode']
        self.lockstep = self.mode == 'lockstep'
        self.world_frame, self.body_frame = v['world_frame'], v['body_frame']
        rate = self.control_rate = float(v['control_rate'])
        try:
            self.plant_params = PlantParams.from_dict(params.section(v, 'plant'))
            init = PlantState.from_ros(
                v['initial.position'],
                v['initial.velocity'],
                v['initial.orientation'],
                v['initial.angular_velocity'],
            )
            self.faults = FaultConfig.from_dict(params.section(v, 'faults'))
            self.sources = FaultSources.from_config(self.faults, rate, 'ros')
        except ValueError as exc:
            name, _, msg = str(exc).partition(':')
            raise ParameterError(name, msg.strip()) from None
        self.plant = RigidBodyPlant(self.plant_params, init)
        P = self.plant_params
        # --- autopilot front end (sim_autopilot): PX4 or MAVROS between the bridge and the plant
        self.autopilot = sim_autopilot.make(self, v)
        tau_m = self.faults.motor_time_constant
        if self.autopilot is not None and self.autopilot.motor_time_constant > 0.0:
            if tau_m > 0.0:
                raise ParameterError(
                    'autopilot.motor_time_constant',
                    'set either it or faults.motor_time_constant, not both',
                )
            tau_m = self.autopilot.motor_time_constant
        # --- end autopilot
        self.lag = MotorLag(tau_m, tau_m, thrust0=P.mass * P.gravity) if tau_m > 0.0 else None
        self.h = 1.0 / rate
        self.substeps = max(1, int(math.ceil(float(v['plant_rate']) / rate - 1e-9)))
        self.imu_rate = float(v['imu_rate'])
        if self.imu_rate > rate * self.substeps * (1 + 1e-9):
            raise ParameterError(
                'imu_rate',
                f'{self.imu_rate:g} Hz is above the plant step rate '
                f'{rate * self.substeps:g} Hz (raise plant_rate)',
            )
        if self.lockstep:
            n = self.imu_rate / rate
            if n < 1.0 - 1e-9 or abs(n - round(n)) > 1e-9:
                raise ParameterError(
                    'imu_rate',
                    f'{self.imu_rate:g} Hz: lockstep needs an imu sample at every control step '
                    f'(imu_rate = n x control_rate = n x {rate:g} Hz, n = 1, 2, ...)',
                )
        self.gt_rate = float(v['ground_truth_rate'])
        self.imu_grid = convert.Grid(self.imu_rate)
        self.gt_grid = convert.Grid(self.gt_rate) if self.gt_rate > 0.0 else None
        self.scene = None
        if float(v['visualization_rate']) > 0.0:
            # the vehicle, its thrust and the path for RViz/Foxglove; world -> body on /tf where
            # tf2_msgs is importable
            self.scene = markers.ScenePublisher(
                self,
                markers.SceneMarkers(
                    self.world_frame,
                    markers.SIMULATOR_PARTS,
                    mass=self.plant_params.mass,
                    gravity=self.plant_params.gravity,
                ),
                topics.MARKERS,
                float(v['visualization_rate']),
                tf_frames=(self.world_frame, self.body_frame),
                reference_path=True,
            )
        self.clock_every = int(v['clock_decimation'])
        self.stop_ns = int(round(float(v['stop_time']) * 1e9))
        self.wrench_timeout = float(v['wrench_timeout'])
        self.start_timeout = float(v['start_timeout'])
        self.resend_period = float(v['resend_period'])
        self.wait_for_reference = bool(v['wait_for_reference'])
        self.wait_for_imu = bool(v['wait_for_imu'])
        self.wait_for = []
        for entry in (e.strip() for e in v['wait_for'].split(',')):
            if not entry:
                continue
            topic, _, n = entry.partition('=')
            try:
                self.wait_for.append((topic.strip(), int(n) if n else 1))
            except ValueError:
                raise ParameterError(
                    'wait_for', f"entry {entry!r} is not 'topic' or 'topic=N'"
                ) from None

        # the simulator is the clock: it does not listen to its own /clock
        if self.get_parameter('use_sim_time').value:
            self.set_parameters([Parameter('use_sim_time', value=False)])

        self.raw = r = bool(v['raw_io'])
        wf, bf = self.world_frame, self.body_frame
        ap = self.autopilot  # with an autopilot, it publishes the measurements the bridge reads
        self.o_pose = io.Output(self, topics.POSE, wf, r) if not ap or ap.publishes_pose else None
        self.o_imu = io.Output(self, topics.IMU, bf, r) if not ap or ap.publishes_imu else None
        self.m_odom = Odometry()
        self.m_odom.header.frame_id = wf
        self.m_odom.child_frame_id = bf
        self.p_odom = self.create_publisher(
            Odometry, topics.GROUND_TRUTH_ODOM.name, topics.GROUND_TRUTH_ODOM.qos.profile()
        )
        self.p_clock = self.create_publisher(
            ClockMsg, topics.CLOCK.name, topics.CLOCK.qos.profile()
        )
        self.k_clock = cdr.ClockPacker() if r else None
        self.m_clock = ClockMsg()
        self.i_wrench = (
            io.Input(self, topics.CMD_WRENCH, self._on_wrench, r, qos=topics.CMD_WRENCH.qos)
            if not ap
            else None
        )

        # state of the loop
        self.k = 0  # control step index; the plant is at t_k
        self.t_ns = 0  # = grid_ns(k, control_rate)
        self.await_ns = None  # lockstep: the stamp of the published pose the loop waits for
        self.wrench = (0.0, (0.0, 0.0, 0.0))
        self.wrench_ns = -1  # stamp of the latest applied/received wrench
        self.state = 'waiting'
        self._warn_nonfinite = Throttle(1.0)
        self.counts = dict(
            wrenches=0,
            rejected_nonfinite=0,
            stale=0,
            resends=0,
            late=0,
            overruns=0,
            poses_dropped=0,
            poses_between=0,
        )
        self.last_error = ''
        self.t_wait0 = time.monotonic()
        self.t_progress = None
        self.t_run0 = None
        self.lat = []  # realtime: pose -> wrench latencies (s)
        self._pub_wall = {}  # realtime: stamp ns -> wall time the pose was published
        self._lock = threading.Lock()
        self._thread = None
        self._last_send = 0.0
        self._last_pose = None  # (ns, p, Q) published last (for resends)
        self._last_imu = None  # (ns, q, w, a) published last

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.02, self._watchdog, clock=steady)
        ns = self.get_namespace().strip('/')
        self.status = status.StatusPublisher(
            self,
            topics.SIMULATOR_STATUS,
            self._tasks,
            hardware_id=ns or 'vtol_tracking',
            status_period=float(v['status_period']),
            diagnostics_period=float(v['diagnostics_period']),
            stamp_ns=lambda: self.t_ns,  # sim time, as every topic of the run (not the wall)
        )
        on = [
            k
            for k, x in self.faults.to_dict().items()
            if k != 'seed' and x and any((x if isinstance(x, list) else [x]))
        ]
        self.get_logger().info(
            f'{self.mode} at {rate:g} Hz (plant RK4 {rate * self.substeps:g} Hz, imu '
            f'{self.imu_rate:g} Hz, ground truth {self.gt_rate:g} Hz), executor '
            f'{self.executor_kind}; faults: {", ".join(on) or "none"}; waiting for the controller'
        )

    # --- publishing ------------------------------------------------------------------------------
    def _publish_imu(self, ns: int) -> None:
        s = self.plant.flat
        w = s[10:13]
        if self.sources.gyro is not None:
            w = self.sources.gyro.measure(w)
        if self.autopilot is not None:
            self.autopilot.publish_imu(ns, w)
            if self.o_imu is None:
                return
        self._last_imu = (
            ns,
            convert.quat_p2r(s[6:10]),
            convert.vec_p2r(w),
            convert.vec_p2r(self.plant.specific_force_body()),
        )
        self.o_imu.publish_imu(*self._last_imu)

    def _publish_pose(self, ns: int, p, Q) -> None:
        if self.autopilot is not None:
            self.autopilot.publish_pose(ns, p, Q)
        if self.o_pose is not None:
            self.o_pose.publish(ns, *convert.vec_p2r(p), *convert.quat_p2r(Q))
        self._last_pose = (ns, p, Q)
        self._last_send = time.monotonic()
        if not self.lockstep:
            self._pub_wall[ns] = self._last_send

    def _measure(self):
        """The pose sample of this step: (stamp ns, p, Q) to publish, or None (nothing is due,
        or realtime and the sample was dropped)."""
        ns, s = self.t_ns, self.plant.flat
        sensor = self.sources.pose
        if sensor is None:
            return ns, s[0:3], s[6:10]
        m: PoseSample | None = sensor.measure(ns * 1e-9, s[0:3], s[6:10])
        if m is not None:
            return convert.grid_ns(m.k, self.control_rate), m.p, m.Q
        if sensor.status == 'dropped':
            self.counts['poses_dropped'] += 1
            if self.lockstep:  # one answer per published stamp: a NaN pose says 'lost'
                return convert.grid_ns(self.k - sensor.delay_steps, self.control_rate), *_NAN_POSE
            return None
        self.counts['poses_between'] += 1
        return None

    def _publish_tick(self) -> None:
        """Publish what belongs to the current stamp t_k: imu (if on its grid), pose (per the
        faults), clock, odom. Sets await_ns: the stamp lockstep waits for (None: none)."""
        ns = self.t_ns
        if self.autopilot is not None:
            self.autopilot.tick(ns)
        if self.imu_grid.due(ns):
            self._publish_imu(ns)
        sample = self._measure()
        self.await_ns = None
        if sample is not None:
            self._publish_pose(*sample)
            self.await_ns = sample[0]
        if self.k % self.clock_every == 0:
            if self.k_clock is not None:
                self.p_clock.publish(self.k_clock.pack(ns))
            else:
                convert.set_stamp(self.m_clock.clock, ns)
                self.p_clock.publish(self.m_clock)
        if self.gt_grid is not None and self.gt_grid.due(ns):
            s = self.plant.flat
            o = self.m_odom
            convert.set_stamp(o.header.stamp, ns)
            convert.set_odometry_paper(o, s[0:3], s[3:6], s[6:10], s[10:13])
            self.p_odom.publish(o)
        if self.scene is not None and self.scene.due(ns):
            s = self.plant.flat
            self.scene.publish(
                ns,
                position=convert.vec_p2r(s[0:3]),
                attitude=convert.quat_p2r(s[6:10]),
                thrust=self.wrench[0],
            )

    def _advance(self, thrust: float, tau) -> None:
        """Hold (thrust, tau) for one control period; publish intermediate imu samples."""
        plant = self.plant
        if self.lag is not None:
            thrust, q = self.lag.step(thrust, tau, self.h)
            tau = tuple(q.tolist())
        wind = self.sources.wind.force() if self.sources.wind is not None else None
        t1 = convert.grid_ns(self.k + 1, self.control_rate)
        g = self.imu_grid
        advance_plant(
            plant, thrust, tau, self.h, self.t_ns, t1, self.substeps, g, self._publish_imu, wind
        )
        self.k += 1
        self.t_ns = t1

    def _step_lockstep(self, u) -> None:
        """Apply u for one period and publish the next tick; periods without a published pose
        (between captures) follow at once with u held."""
        while True:
            if self.stop_ns and self.t_ns >= self.stop_ns:
                self._finish(0, self._summary())
                return
            self._advance(u[0], u[1])
            self._publish_tick()
            if self.await_ns is not None:
                return

    # --- start -----------------------------------------------------------------------------------
    def _missing(self) -> list:
        missing = []
        if self.autopilot is not None:
            missing += self.autopilot.missing()
        else:
            if self.o_pose.subscription_count() < 1:
                missing.append('a pose subscriber')
            if self.wait_for_imu and self.o_imu.subscription_count() < 1:
                missing.append('an imu subscriber')
            if self.i_wrench.publisher_count() < 1:
                missing.append('a cmd/wrench publisher')
        if self.wait_for_reference and self.count_publishers('reference/snap') < 1:
            missing.append('a reference/snap publisher')
        missing += [
            f'{n} subscribers of {t}' for t, n in self.wait_for if self.count_subscribers(t) < n
        ]
        return missing

    def _start(self) -> None:
        self.t_run0 = self.t_progress = time.monotonic()
        if self.lockstep:
            self.state = 'running'
            self.get_logger().info('controller matched: starting the plant at t = 0')
        else:
            # realtime: arm first - the wall clock starts once the pose at t = 0 is answered, so
            # the controller's start-up (references arriving) costs no late periods
            self.state = 'arming'
            self.get_logger().info(
                'controller matched: waiting for the answer to the pose at t = 0'
            )
        self._publish_tick()
        if self.lockstep and self.await_ns is None:
            self._step_lockstep(self.wrench)

    def _run_realtime(self) -> None:
        self.state = 'running'
        self.t_run0 = time.monotonic()
        self.get_logger().info('armed: starting the plant at t = 0, paced by the wall clock')
        self._thread = threading.Thread(target=self._realtime_loop, name='plant', daemon=True)
        self._thread.start()

    def _finish(self, code: int, message: str) -> None:
        if self.state == 'done':
            return
        self.state = 'done'
        self.exit_code = code
        if code == 0:
            self.get_logger().info(message)
        else:
            self.get_logger().error(message)
            print(f'[simulator] error: {message}', file=sys.stderr, flush=True)
        self.done = True

    def _watchdog(self) -> None:
        now = time.monotonic()
        if self.state == 'waiting':
            missing = self._missing()
            if not missing:
                self._start()
            elif self.start_timeout > 0 and now - self.t_wait0 > self.start_timeout:
                self._finish(
                    EXIT_TIMEOUT,
                    f'no controller after start_timeout = {self.start_timeout:g} s '
                    f'(missing {", ".join(missing)})',
                )
            return
        if not (self.lockstep and self.state == 'running' or self.state == 'arming'):
            return
        idle = now - self.t_progress
        if idle > self.wrench_timeout:
            self._finish(
                EXIT_TIMEOUT,
                f'lockstep: no cmd/wrench answered the pose at t = {self.t_ns * 1e-9:.6f} s '
                f'within wrench_timeout = {self.wrench_timeout:g} s; stopping',
            )
        elif idle > self.resend_period and now - self._last_send > self.resend_period:
            self._resend()

    def _resend(self) -> None:
        """Lockstep: publish the current imu and pose again (same stamps; the controller answers
        a stamp once, so this only recovers a best-effort sample that was lost)."""
        self.counts['resends'] += 1
        if self._last_imu is not None and self.o_imu is not None:
            self.o_imu.publish_imu(*self._last_imu)
        if self._last_pose is not None and self.o_pose is not None:
            ns, p, Q = self._last_pose
            self.o_pose.publish(ns, *convert.vec_p2r(p), *convert.quat_p2r(Q))
        if self.autopilot is not None:
            self.autopilot.resend()
        self._last_send = time.monotonic()

    # --- commands --------------------------------------------------------------------------------
    def apply_wrench(self, ns: int, vals) -> None:
        """A command of stamp ns (cmd/wrench values, body FLU) from a front end (sim_autopilot),
        handled as one that arrived on cmd/wrench."""
        self._on_wrench(ns, vals, None)

    def hold_wrench(self, u) -> None:
        """Realtime: the (thrust, tau) paper-frame input the plant holds from its next step."""
        with self._lock:
            self.wrench = u

    def _on_wrench(self, ns: int, vals, _frame) -> None:
        u = convert.wrench_values_to_paper(vals)
        now = time.monotonic()
        if u is None:
            self.counts['rejected_nonfinite'] += 1
            self.last_error = (
                f'rejected a non-finite wrench at stamp {ns * 1e-9:.6f} s (holding the last one)'
            )
            if self._warn_nonfinite():
                self.get_logger().warning(self.last_error)
            if not self.lockstep or ns != self.await_ns:
                return
            u = self.wrench  # lockstep: the answer is there but unusable; hold the last input
        self.counts['wrenches'] += 1
        if self.state == 'arming':
            if ns == self.t_ns:
                self._pub_wall.pop(ns, None)
                self.wrench, self.wrench_ns = u, ns
                self._run_realtime()
            return
        if not self.lockstep:
            t_pub = self._pub_wall.pop(ns, None)
            if ns > self.wrench_ns:
                with self._lock:
                    self.wrench, self.wrench_ns = u, ns
            if t_pub is not None:
                self.lat.append(now - t_pub)
            return
        if self.state != 'running' or ns != self.await_ns:
            self.counts['stale'] += 1
            return
        self.wrench, self.wrench_ns = u, ns
        self.t_progress = now
        self._step_lockstep(u)

    # --- realtime -------------------------------------------------------------------------------
    def _realtime_loop(self) -> None:
        period = self.h
        t_next = time.monotonic()  # the pose at t = 0 is out and answered: step 0 -> 1 now
        try:
            while self.state == 'running':
                delay = t_next - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -0.5 * period:
                    # behind the wall clock (descheduled): re-anchor instead of stepping in a
                    # burst, which would leave the controller no time to answer
                    self.counts['overruns'] += 1
                    t_next = time.monotonic()
                t_next += period
                with self._lock:
                    u, uns = self.wrench, self.wrench_ns
                if self.await_ns is not None and uns != self.await_ns:
                    self.counts['late'] += 1
                if self.stop_ns and self.t_ns >= self.stop_ns:
                    self._finish(0, self._summary())
                    break
                self._advance(u[0], u[1])
                self._publish_tick()
                if len(self._pub_wall) > 1000:
                    for k in sorted(self._pub_wall)[:-100]:
                        self._pub_wall.pop(k, None)
        except Exception as exc:  # keep the process alive to report it
            self._finish(1, f'realtime loop failed: {exc!r}')

    # --- status -------------------------------------------------------------------------------
    def stats(self) -> dict:
        wall = (time.monotonic() - self.t_run0) if self.t_run0 else 0.0
        t = self.t_ns * 1e-9
        out = {
            'mode': self.mode,
            'state': self.state,
            'executor': self.executor_kind,
            'sim_time_s': f'{t:.6f}',
            'steps': str(self.k),
            'realtime_factor': f'{t / wall:.3f}' if wall > 0 else None,
            'steps_per_wall_s': f'{self.k / wall:.1f}' if wall > 0 else None,
        }
        if not self.lockstep and self.k:
            lat = sorted(self.lat)
            n = len(lat)
            if n:
                out['latency_p50_ms'] = f'{1e3 * lat[n // 2]:.3f}'
                out['latency_p99_ms'] = f'{1e3 * lat[min(n - 1, int(0.99 * n))]:.3f}'
                out['latency_max_ms'] = f'{1e3 * lat[-1]:.3f}'
            out['late_fraction'] = f'{self.counts["late"] / max(1, self.k):.5f}'
        out.update({k: str(n) for k, n in self.counts.items()})
        if self.sources.pose is not None:
            out.update({f'pose_{k}': str(n) for k, n in self.sources.pose.counts.items()})
        out['plant_saturated'] = str(self.plant.saturation_count)
        return out

    def _tasks(self) -> list:
        st = self.stats()
        if self.state == 'waiting':
            level, msg = (
                status.WARN,
                'waiting for the controller: missing ' + ', '.join(self._missing()),
            )
        elif self.counts['rejected_nonfinite'] or self.exit_code:
            level, msg = status.WARN, self.last_error or f'exit code {self.exit_code}'
        else:
            level, msg = status.OK, f'{self.mode}: {self.state}'
        tasks = [status.Task('plant', level, msg, st)]
        if self.autopilot is not None:
            tasks += self.autopilot.tasks()
        return tasks

    def _summary(self) -> str:
        s = self.stats()
        extra = ''
        if not self.lockstep:
            extra = (
                f', latency p50 {s.get("latency_p50_ms")} ms p99 {s.get("latency_p99_ms")} ms, '
                f'late {s.get("late_fraction")}'
            )
        return (
            f'stop_time reached: t = {s["sim_time_s"]} s after {s["steps"]} steps, '
            f'{s["realtime_factor"]}x real time{extra}'
        )

    def finish(self) -> None:
        if not hasattr(self, 'state'):
            return
        if self.state == 'running':
            self.state = 'done'
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if getattr(self, 'k', 0):
            try:
                self.status.publish_both()
            except Exception:
                pass


def main(args=None) -> int:
    return run(SimulatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
