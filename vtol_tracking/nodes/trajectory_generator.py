"""trajectory_generator: publishes the reference p_d and its derivatives up to snap.

On each tick of the grid t_k = k / reference_rate (integer-ns stamps, deterministic) it
publishes, all with the identical header.stamp t_k (QoS reliable, depth 10, transient local):
  reference/pose   geometry_msgs/PoseStamped    p_d, heading (yaw about world z)
  reference/twist  geometry_msgs/TwistStamped   p_dot_d
  reference/accel  geometry_msgs/AccelStamped   p_ddot_d
  reference/jerk   geometry_msgs/Vector3Stamped p_d^(3)
  reference/snap   geometry_msgs/Vector3Stamped p_d^(4)
and once, latched: reference/path (nav_msgs/Path, path_samples poses over path_duration).

Samples are published up to now + ``lookahead`` (a preview: the trajectory is known ahead of
time, and this takes the generator off the critical path of the lockstep loop). With
use_sim_time the ticks follow /clock (subscribed reliable, so none is missed); otherwise a
steady timer at reference_rate drives them and trajectory time 0 is the node's start.

The family and its parameters come from trajectory.* (declared per type, read only).
Services: ~/hold (std_srvs/Trigger) freezes the reference at the next unpublished stamp (zero
derivatives); ~/start starts (autostart: false) or resumes from where it was held.
"""

from __future__ import annotations

import math
import sys

from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, Vector3Stamped
from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from ..core.trajectory import from_spec
from ..ros import cdr, convert, params, qos
from ..ros.runtime import RuntimeNode, run

MAX_AUTO_PATH = 600.0  # s


class TrajectoryGeneratorNode(RuntimeNode):
    NODE_NAME = 'trajectory_generator'

    def setup(self) -> None:
        v = params.declare(self, params.TRAJECTORY_GENERATOR, trajectory='required')
        self.values = v
        self.executor_kind = v['executor']
        self.world_frame = v['world_frame']
        self.spec = params.trajectory_from_values(v)
        self.traj = from_spec(self.spec)
        self.rate = float(v['reference_rate'])
        self.lookahead_ns = int(round(float(v['lookahead']) * 1e9))
        self.sim_time = bool(self.get_parameter('use_sim_time').value)

        self.msgs = (
            PoseStamped(),
            TwistStamped(),
            AccelStamped(),
            Vector3Stamped(),
            Vector3Stamped(),
        )
        for m in self.msgs:
            m.header.frame_id = self.world_frame
        self.pubs = tuple(
            self.create_publisher(t, n, qos.REFERENCE)
            for t, n in (
                (PoseStamped, 'reference/pose'),
                (TwistStamped, 'reference/twist'),
                (AccelStamped, 'reference/accel'),
                (Vector3Stamped, 'reference/jerk'),
                (Vector3Stamped, 'reference/snap'),
            )
        )
        self.p_path = self.create_publisher(Path, 'reference/path', qos.LATCHED)
        self.raw = bool(v['raw_io'])
        f = self.world_frame
        self.packers = (
            cdr.StampedPacker(f, 7),
            cdr.StampedPacker(f, 6),
            cdr.StampedPacker(f, 6),
            cdr.StampedPacker(f, 3),
            cdr.StampedPacker(f, 3),
        )
        self.create_service(Trigger, '~/start', self._srv_start)
        self.create_service(Trigger, '~/hold', self._srv_hold)

        self.next_k = None  # next grid index to publish
        self.shift = 0.0  # trajectory time = stamp - shift (s)
        self.held = None  # None or (trajectory time, Reference) being held
        self.published = 0
        if self.sim_time:
            self.create_subscription(
                ClockMsg,
                '/clock',
                self._on_clock_raw if self.raw else self._on_clock,
                qos.CLOCK,
                raw=self.raw,
            )
            base_ns = 0
        else:
            base_ns = self.get_clock().now().nanoseconds
            self.create_timer(
                1.0 / self.rate, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        k0 = convert.grid_index_at_or_after(base_ns, self.rate)
        self.next_k = k0
        self.shift = convert.grid_ns(k0, self.rate) * 1e-9  # trajectory time 0 at the first tick
        if not v['autostart']:
            self._hold_at(0.0)
        self._publish_path(
            convert.grid_ns(k0, self.rate), float(v['path_duration']), int(v['path_samples'])
        )
        # with sim time, only the first sample now (kept for late joiners by the transient-local
        # history); the preview follows from the first /clock, when the loop is up
        self._publish_until(base_ns if self.sim_time else base_ns + self.lookahead_ns)
        self.get_logger().info(
            f'{self.spec["type"]} at {self.rate:g} Hz '
            f'({"/clock" if self.sim_time else "wall clock"}), '
            f'lookahead {self.lookahead_ns * 1e-9:g} s'
            f'{", held until ~/start" if self.held else ""}'
        )

    # --- publishing ------------------------------------------------------------------------------
    def _sample(self, stamp_s: float):
        if self.held is not None:
            return self.held[1]
        return self.traj.sample(stamp_s - self.shift)

    def _publish_until(self, until_ns: int) -> None:
        rate = self.rate
        pose, twist, accel, jerk, snap = self.msgs
        pp, pt, pa, pj, ps = self.pubs
        while True:
            ns = convert.grid_ns(self.next_k, rate)
            if ns > until_ns:
                break
            r = self._sample(ns * 1e-9)
            if self.raw:
                kp, kt, ka, kj, ks = self.packers
                p, v, a, j, s = (
                    r.p.tolist(),
                    r.v.tolist(),
                    r.a.tolist(),
                    r.j.tolist(),
                    r.s.tolist(),
                )
                hz, hw = math.sin(0.5 * r.yaw), math.cos(0.5 * r.yaw)
                pt.publish(kt.pack(ns, *v, 0.0, 0.0, 0.0))
                pa.publish(ka.pack(ns, *a, 0.0, 0.0, 0.0))
                pj.publish(kj.pack(ns, *j))
                ps.publish(ks.pack(ns, *s))
                pp.publish(kp.pack(ns, *p, 0.0, 0.0, hz, hw))
                self.next_k += 1
                self.published += 1
                continue
            sec, nsec = divmod(ns, 1_000_000_000)
            for m in self.msgs:
                m.header.stamp.sec = sec
                m.header.stamp.nanosec = nsec
            convert.set_vector3_np(pose.pose.position, r.p)
            convert.set_heading(pose.pose.orientation, r.yaw)
            convert.set_vector3_np(twist.twist.linear, r.v)
            convert.set_vector3_np(accel.accel.linear, r.a)
            convert.set_vector3_np(jerk.vector, r.j)
            convert.set_vector3_np(snap.vector, r.s)
            # pose last: the controller completes a sample on whichever arrives last anyway
            pt.publish(twist)
            pa.publish(accel)
            pj.publish(jerk)
            ps.publish(snap)
            pp.publish(pose)
            self.next_k += 1
            self.published += 1

    def _on_clock_raw(self, buf) -> None:
        self._on_clock_ns(cdr.unpack_clock(buf))

    def _on_clock(self, msg: ClockMsg) -> None:
        self._on_clock_ns(convert.stamp_ns(msg.clock))

    def _on_clock_ns(self, now: int) -> None:
        k_now = int(now * self.rate / 1e9 + 1e-9)
        if k_now > self.next_k + 1 + int(self.lookahead_ns * self.rate / 1e9):
            self.next_k = k_now  # (re)joined late: do not replay the past
        self._publish_until(now + self.lookahead_ns)

    def _on_timer(self) -> None:
        self._publish_until(self.get_clock().now().nanoseconds + self.lookahead_ns)

    def _publish_path(self, start_ns: int, duration: float, n: int) -> None:
        if duration <= 0.0:
            duration = self._auto_path_duration()
        import numpy as np

        ts = np.linspace(0.0, duration, n) if duration > 0 else np.zeros(1)
        S = self.traj.sample_many(ts)
        path = Path()
        path.header.frame_id = self.world_frame
        convert.set_stamp(path.header.stamp, start_ns)
        poses = []
        for i, t in enumerate(ts):
            ps = PoseStamped()
            ps.header.frame_id = self.world_frame
            convert.set_stamp(ps.header.stamp, start_ns + int(round(t * 1e9)))
            convert.set_vector3_np(ps.pose.position, S['p'][i])
            ps.pose.orientation.w = 1.0
            poses.append(ps)
        path.poses = poses
        self.p_path.publish(path)

    def _auto_path_duration(self) -> float:
        d = self.traj.duration()
        if d is not None:
            return min(MAX_AUTO_PATH, max(0.0, d - float(self.spec.get('start_time', 0.0))))
        om = self.spec.get('omega')
        if om is None:
            return 0.0  # hover
        om = [
            abs(float(x))
            for x in (om if isinstance(om, (list, tuple)) else [om])
            if abs(float(x)) > 0
        ]
        return min(MAX_AUTO_PATH, 2 * math.pi / min(om)) if om else 0.0

    # --- services --------------------------------------------------------------------------------
    def _hold_at(self, traj_t: float) -> None:
        r = self.traj.sample(traj_t)
        import numpy as np

        z = np.zeros(3)
        from ..core.trajectory import Reference

        self.held = (traj_t, Reference(r.t, r.p.copy(), z, z, z, z, r.yaw))

    def _srv_hold(self, _req, res):
        if self.held is not None:
            res.success, res.message = (
                False,
                f'already holding at trajectory time {self.held[0]:.3f} s',
            )
            return res
        ns = convert.grid_ns(self.next_k, self.rate)
        t = ns * 1e-9 - self.shift
        self._hold_at(t)
        p = self.held[1].p
        res.success = True
        res.message = (
            f'holding from stamp {ns * 1e-9:.3f} s at trajectory time {t:.3f} s, '
            f'p_d = ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m'
        )
        self.get_logger().info(res.message)
        return res

    def _srv_start(self, _req, res):
        if self.held is None:
            res.success, res.message = False, 'already running'
            return res
        ns = convert.grid_ns(self.next_k, self.rate)
        t_held = self.held[0]
        self.shift = ns * 1e-9 - t_held
        self.held = None
        res.success = True
        res.message = f'running from stamp {ns * 1e-9:.3f} s at trajectory time {t_held:.3f} s'
        self.get_logger().info(res.message)
        return res


def main(args=None) -> int:
    return run(TrajectoryGeneratorNode, args)


if __name__ == '__main__':
    sys.exit(main())
