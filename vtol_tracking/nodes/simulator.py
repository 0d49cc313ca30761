"""simulator: the rigid-body plant (1), integrated with RK4; it owns simulated time.

Subscribes cmd/wrench (WrenchStamped, body FLU: force.z = thrust, torque). Publishes
  pose               geometry_msgs/PoseStamped at control_rate (world frame)
  imu                sensor_msgs/Imu at imu_rate: orientation, angular_velocity (body FLU) and
                     linear_acceleration = specific force (body FLU; +T/m along z in flight)
  ground_truth/odom  nav_msgs/Odometry at ground_truth_rate: pose in world_frame, twist in the
                     child frame body_frame (nav_msgs/Odometry convention: linear = body-frame
                     velocity R^T v, angular = body rate)
  /clock             rosgraph_msgs/Clock (every clock_decimation control steps)
  simulator/status   diagnostic_msgs/DiagnosticArray every status_period wall seconds
The vehicle parameters are its own (plant.*, defaulting to vehicle.* when not given), so the
truth may differ from the controller's model.

Modes (``mode``):
  lockstep  the plant advances one control period only after it received the wrench whose
            stamp answers the latest pose; deterministic; as fast as DDS allows. Without an
            answer for wrench_timeout wall seconds it reports it and stops (exit code 3).
  realtime  paced by the wall clock; the latest wrench is held (ZOH). Latency pose -> wrench
            and the fraction of late periods (no answer before the next step) are measured.
At start it waits (start_timeout) until the controller has matched pose, imu and cmd/wrench
(and, with wait_for_reference, a reference/snap publisher exists). With stop_time > 0 it exits
(code 0) when simulated time reaches it.
"""

from __future__ import annotations

import math
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu

from ..core.plant import PlantParams, PlantState, RigidBodyPlant
from ..ros import cdr, convert, params, qos
from ..ros.runtime import RuntimeNode, run

EXIT_TIMEOUT = 3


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
        try:
            self.plant_params = PlantParams.from_dict(params.section(v, 'plant'))
            init = PlantState.from_ros(
                v['initial.position'],
                v['initial.velocity'],
                v['initial.orientation'],
                v['initial.angular_velocity'],
            )
        except ValueError as exc:
            name, _, msg = str(exc).partition(':')
            raise params.ParameterError(name, msg.strip()) from None
        self.plant = RigidBodyPlant(self.plant_params, init)
        rate = self.control_rate = float(v['control_rate'])
        self.h = 1.0 / rate
        self.substeps = max(1, int(math.ceil(float(v['plant_rate']) / rate - 1e-9)))
        self.h_sub = self.h / self.substeps
        self.imu_rate = float(v['imu_rate'])
        if self.imu_rate > rate * self.substeps * (1 + 1e-9):
            raise params.ParameterError(
                'imu_rate',
                f'{self.imu_rate:g} Hz is above the plant step rate '
                f'{rate * self.substeps:g} Hz (raise plant_rate)',
            )
        if self.lockstep:
            n = self.imu_rate / rate
            if n < 1.0 - 1e-9 or abs(n - round(n)) > 1e-9:
                raise params.ParameterError(
                    'imu_rate',
                    f'{self.imu_rate:g} Hz: lockstep needs an imu sample at every control step '
                    f'(imu_rate = n x control_rate = n x {rate:g} Hz, n = 1, 2, ...)',
                )
        self.gt_rate = float(v['ground_truth_rate'])
        self.clock_every = int(v['clock_decimation'])
        self.stop_ns = int(round(float(v['stop_time']) * 1e9))
        self.wrench_timeout = float(v['wrench_timeout'])
        self.start_timeout = float(v['start_timeout'])
        self.resend_period = float(v['resend_period'])
        self.wait_for_reference = bool(v['wait_for_reference'])
        self.wait_for = []
        for entry in (e.strip() for e in v['wait_for'].split(',')):
            if not entry:
                continue
            topic, _, n = entry.partition('=')
            try:
                self.wait_for.append((topic.strip(), int(n) if n else 1))
            except ValueError:
                raise params.ParameterError(
                    'wait_for', f"entry {entry!r} is not 'topic' or 'topic=N'"
                ) from None

        # the simulator is the clock: it does not listen to its own /clock
        if self.get_parameter('use_sim_time').value:
            self.set_parameters([Parameter('use_sim_time', value=False)])

        self.m_pose = PoseStamped()
        self.m_pose.header.frame_id = self.world_frame
        self.m_imu = Imu()
        self.m_imu.header.frame_id = self.body_frame
        self.m_odom = Odometry()
        self.m_odom.header.frame_id = self.world_frame
        self.m_odom.child_frame_id = self.body_frame
        self.m_clock = ClockMsg()
        self.p_pose = self.create_publisher(PoseStamped, 'pose', qos.SENSOR_OUT)
        self.p_imu = self.create_publisher(Imu, 'imu', qos.SENSOR_OUT)
        self.p_odom = self.create_publisher(Odometry, 'ground_truth/odom', qos.RELIABLE)
        self.p_clock = self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
        self.p_status = self.create_publisher(DiagnosticArray, 'simulator/status', qos.RELIABLE)
        self.raw = bool(v['raw_io'])
        self.s_wrench = self.create_subscription(
            WrenchStamped,
            'cmd/wrench',
            self._on_wrench_raw if self.raw else self._on_wrench_msg,
            qos.RELIABLE,
            raw=self.raw,
        )
        self.k_pose = cdr.StampedPacker(self.world_frame, 7)
        self.k_imu = cdr.ImuPacker(self.body_frame)
        self.k_clock = cdr.ClockPacker()
        self._last_pose = None

        # state of the loop
        self.k = 0  # control step index; the plant is at t_k
        self.t_ns = 0  # = grid_ns(k, control_rate)
        self.imu_j = 0  # next imu grid index
        self.gt_j = 0  # next ground-truth grid index
        self.wrench = (0.0, (0.0, 0.0, 0.0))
        self.wrench_ns = -1  # stamp of the latest applied/received wrench
        self.state = 'waiting'
        self.counts = dict(
            wrenches=0, rejected_nonfinite=0, stale=0, resends=0, late=0, overruns=0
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

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.02, self._watchdog, clock=steady)
        self.create_timer(float(v['status_period']), self._publish_status, clock=steady)
        self.get_logger().info(
            f'{self.mode} at {rate:g} Hz (plant RK4 {rate * self.substeps:g} Hz, '
            f'imu {self.imu_rate:g} Hz, ground truth {self.gt_rate:g} Hz), '
            f'executor {self.executor_kind}; waiting for the controller'
        )

    # --- publishing ------------------------------------------------------------------------------
    def _publish_imu(self, ns: int) -> None:
        s = self.plant._s
        if self.raw:
            self.p_imu.publish(
                self.k_imu.pack(
                    ns,
                    convert.quat_p2r(s[6:10]),
                    convert.vec_p2r(s[10:13]),
                    convert.vec_p2r(self.plant.specific_force_body()),
                )
            )
            return
        m = self.m_imu
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        o = m.orientation
        o.x, o.y, o.z, o.w = convert._quat_p2r(s[6], s[7], s[8], s[9])
        convert.set_vector3_paper(m.angular_velocity, s[10:13])
        convert.set_vector3_paper(m.linear_acceleration, self.plant.specific_force_body())
        self.p_imu.publish(m)

    def _publish_tick(self) -> None:
        """Publish what belongs to the current stamp t_k: imu (on its grid), pose, clock, odom."""
        ns = self.t_ns
        s = self.plant._s
        if ns >= convert.grid_ns(self.imu_j, self.imu_rate):
            self._publish_imu(ns)
            self.imu_j = int(math.floor(ns * 1e-9 * self.imu_rate + 1e-6)) + 1
        if self.raw:
            m = self.k_pose.pack(ns, *convert.vec_p2r(s[0:3]), *convert.quat_p2r(s[6:10]))
        else:
            m = self.m_pose
            convert.set_stamp(m.header.stamp, ns)
            convert.set_pose_paper(m.pose, s[0:3], s[6:10])
        self.p_pose.publish(m)
        self._last_pose = m
        self._last_send = time.monotonic()
        if not self.lockstep:
            self._pub_wall[ns] = self._last_send
        if self.k % self.clock_every == 0:
            if self.raw:
                self.p_clock.publish(self.k_clock.pack(ns))
            else:
                convert.set_stamp(self.m_clock.clock, ns)
                self.p_clock.publish(self.m_clock)
        if self.gt_rate > 0.0 and ns >= convert.grid_ns(self.gt_j, self.gt_rate):
            o = self.m_odom
            convert.set_stamp(o.header.stamp, ns)
            convert.set_odometry_paper(o, s[0:3], s[3:6], s[6:10], s[10:13])
            self.p_odom.publish(o)
            self.gt_j = int(math.floor(ns * 1e-9 * self.gt_rate + 1e-6)) + 1

    def _advance(self, thrust: float, tau) -> None:
        """Hold (thrust, tau) for one control period; publish intermediate imu samples."""
        plant = self.plant
        t0 = self.t_ns
        t1 = convert.grid_ns(self.k + 1, self.control_rate)
        next_imu = convert.grid_ns(self.imu_j, self.imu_rate)
        if self.substeps == 1 or next_imu >= t1:
            plant.step(thrust, tau, self.h, self.substeps)
        else:  # imu samples fall between control steps: step sub-step by sub-step
            for i in range(1, self.substeps + 1):
                plant.step(thrust, tau, self.h_sub, 1)
                ns = t0 + int(round(i * (t1 - t0) / self.substeps))
                if i < self.substeps and ns >= next_imu:
                    self._publish_imu(ns)
                    self.imu_j = int(math.floor(ns * 1e-9 * self.imu_rate + 1e-6)) + 1
                    next_imu = convert.grid_ns(self.imu_j, self.imu_rate)
        self.k += 1
        self.t_ns = t1

    # --- start -----------------------------------------------------------------------------------
    def _controller_ready(self) -> bool:
        ok = (
            self.p_pose.get_subscription_count() >= 1
            and self.p_imu.get_subscription_count() >= 1
            and self.s_wrench.get_publisher_count() >= 1
        )
        if ok and self.wait_for_reference:
            ok = self.count_publishers('reference/snap') >= 1
        return ok and all(self.count_subscribers(t) >= n for t, n in self.wait_for)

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
        (self.get_logger().info if code == 0 else self.get_logger().error)(message)
        if code != 0:
            print(f'[simulator] error: {message}', file=sys.stderr, flush=True)
        self.done = True

    def _watchdog(self) -> None:
        now = time.monotonic()
        if self.state == 'waiting':
            if self._controller_ready():
                self._start()
            elif self.start_timeout > 0 and now - self.t_wait0 > self.start_timeout:
                missing = []
                if self.p_pose.get_subscription_count() < 1:
                    missing.append('a pose subscriber')
                if self.p_imu.get_subscription_count() < 1:
                    missing.append('an imu subscriber')
                if self.s_wrench.get_publisher_count() < 1:
                    missing.append('a cmd/wrench publisher')
                if self.wait_for_reference and self.count_publishers('reference/snap') < 1:
                    missing.append('a reference/snap publisher')
                missing += [
                    f'{n} subscribers of {t}'
                    for t, n in self.wait_for
                    if self.count_subscribers(t) < n
                ]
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
        self._publish_imu(self.t_ns)
        if self._last_pose is not None:
            self.p_pose.publish(self._last_pose)
        self._last_send = time.monotonic()

    # --- lockstep -------------------------------------------------------------------------------
    def _on_wrench_raw(self, buf) -> None:
        ns, vals = cdr.unpack_wrench_stamped(buf)
        self._on_wrench(ns, vals)

    def _on_wrench_msg(self, msg: WrenchStamped) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        self._on_wrench(convert.stamp_ns(msg.header.stamp), (f.x, f.y, f.z, t.x, t.y, t.z))

    def _on_wrench(self, ns: int, vals) -> None:
        u = convert.wrench_values_to_paper(vals)
        now = time.monotonic()
        if u is None:
            self.counts['rejected_nonfinite'] += 1
            self.last_error = (
                f'rejected a non-finite wrench at stamp {ns * 1e-9:.6f} s (holding the last one)'
            )
            self.get_logger().warning(self.last_error, throttle_duration_sec=1.0)
            if not self.lockstep or ns != self.t_ns:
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
        if self.state != 'running' or ns != self.t_ns:
            self.counts['stale'] += 1
            return
        self.wrench, self.wrench_ns = u, ns
        self.t_progress = now
        if self.stop_ns and self.t_ns >= self.stop_ns:
            self._finish(0, self._summary())
            return
        self._advance(u[0], u[1])
        self._publish_tick()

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
                if uns != self.t_ns:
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
            'realtime_factor': f'{t / wall:.3f}' if wall > 0 else 'nan',
            'steps_per_wall_s': f'{self.k / wall:.1f}' if wall > 0 else 'nan',
        }
        if not self.lockstep and self.k:
            lat = sorted(self.lat)
            n = len(lat)
            out['latency_p50_ms'] = f'{1e3 * lat[n // 2]:.3f}' if n else 'nan'
            out['latency_p99_ms'] = f'{1e3 * lat[min(n - 1, int(0.99 * n))]:.3f}' if n else 'nan'
            out['latency_max_ms'] = f'{1e3 * lat[-1]:.3f}' if n else 'nan'
            out['late_fraction'] = f'{self.counts["late"] / max(1, self.k):.5f}'
        out.update({k: str(n) for k, n in self.counts.items()})
        return out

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

    def _publish_status(self) -> None:
        st = DiagnosticStatus(name=self.get_fully_qualified_name(), hardware_id='vtol_tracking')
        st.level = DiagnosticStatus.OK
        if self.state == 'waiting':
            st.level, st.message = DiagnosticStatus.WARN, 'waiting for the controller'
        elif self.counts['rejected_nonfinite'] or self.exit_code:
            st.level, st.message = DiagnosticStatus.WARN, self.last_error
        else:
            st.message = f'{self.mode}: {self.state}'
        st.values = [KeyValue(key=k, value=v) for k, v in self.stats().items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp.sec, arr.header.stamp.nanosec = divmod(self.t_ns, 1_000_000_000)
        self.p_status.publish(arr)

    def finish(self) -> None:
        if not hasattr(self, 'state'):
            return
        if self.state == 'running':
            self.state = 'done'
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if getattr(self, 'k', 0):
            try:
                self._publish_status()
            except Exception:
                pass


def main(args=None) -> int:
    return run(SimulatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
