"""trajectory_generator: publishes the reference p_d and its derivatives up to snap.

On each tick of the grid t_k = k / reference_rate (integer-ns stamps, deterministic) it
publishes, all with the identical header.stamp t_k (entries of :mod:`vtol_tracking.ros.topics`:
reliable, transient local):
  reference/pose   geometry_msgs/PoseStamped    p_d, heading (yaw about world z)
  reference/twist  geometry_msgs/TwistStamped   p_dot_d
  reference/accel  geometry_msgs/AccelStamped   p_ddot_d
  reference/jerk   geometry_msgs/Vector3Stamped p_d^(3)
  reference/snap   geometry_msgs/Vector3Stamped p_d^(4)
and once, latched: reference/path (nav_msgs/Path, path_samples poses over path_duration).

Samples are published up to now + ``lookahead`` (a preview: the trajectory is known ahead of
time, and this takes the generator off the critical path of the lockstep loop). With
reference_rate below the control rate, the controller evaluates the reference between samples
by its Taylor polynomial to snap; the lookahead must then cover one reference period. With
use_sim_time the ticks follow /clock (subscribed reliable, so none is missed); otherwise a
steady timer at reference_rate drives them and trajectory time 0 is the node's start.

The family and its parameters come from trajectory.* (declared per type, read only).
Services: ~/hold (std_srvs/Trigger) freezes the reference at the next unpublished stamp (zero
derivatives); ~/start starts (autostart: false) or resumes from where it was held
(:class:`vtol_tracking.core.trajectory.ReferenceClock`, which the controller's
``reference_source: internal`` uses too).
"""

from __future__ import annotations

import math
import sys

from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from std_srvs.srv import Trigger

from ..core.trajectory import ReferenceClock, from_spec
from ..errors import ParameterError
from ..ros import cdr, convert, io, params, status, topics
from ..ros.runtime import RuntimeNode, run

MAX_AUTO_PATH = 600.0  # s

#: raw_io -> /clock's time (ns) from the raw CDR bytes or from the rclpy message
_CLOCK_NS = {True: cdr.unpack_clock, False: lambda msg: convert.stamp_ns(msg.clock)}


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
        if (
            self.lookahead_ns
            and self.lookahead_ns < convert.period_ns(self.rate)
            and (self.rate < float(v['control_rate']))
        ):
            raise ParameterError(
                'lookahead',
                f'{v["lookahead"]:g} s is shorter than one reference period '
                f'({1.0 / self.rate:g} s at reference_rate {self.rate:g} Hz): a lockstep pose '
                'would wait for the next sample',
            )
        self.sim_time = bool(self.get_parameter('use_sim_time').value)

        r, f = bool(v['raw_io']), self.world_frame
        self.outputs = tuple(
            io.Output(self, t, f, r)
            for t in (
                topics.REFERENCE_TWIST,
                topics.REFERENCE_ACCEL,
                topics.REFERENCE_JERK,
                topics.REFERENCE_SNAP,
                topics.REFERENCE_POSE,
            )
        )
        self.p_path = self.create_publisher(
            Path, topics.REFERENCE_PATH.name, topics.REFERENCE_PATH.qos.profile()
        )
        self.create_service(Trigger, '~/start', self._srv_start)
        self.create_service(Trigger, '~/hold', self._srv_hold)

        self.published = 0
        if self.sim_time:
            clock_ns, on_clock = _CLOCK_NS[r], self._on_clock
            self.create_subscription(
                topics.CLOCK.msg_class(),
                topics.CLOCK.name,
                lambda m: on_clock(clock_ns(m)),
                topics.CLOCK.qos.profile(),
                raw=r,
            )
            base_ns = 0
        else:
            base_ns = self.get_clock().now().nanoseconds
            self.create_timer(
                1.0 / self.rate, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        k0 = convert.grid_index_at_or_after(base_ns, self.rate)
        self.next_k = k0  # next grid index to publish
        # trajectory time 0 at the first tick
        self.clock = ReferenceClock(
            self.traj, convert.grid_ns(k0, self.rate) * 1e-9, bool(v['autostart'])
        )
        self._publish_path(
            convert.grid_ns(k0, self.rate), float(v['path_duration']), int(v['path_samples'])
        )
        # with sim time, only the first sample now (kept for late joiners by the transient-local
        # history); the preview follows from the first /clock, when the loop is up
        self._publish_until(base_ns if self.sim_time else base_ns + self.lookahead_ns)
        ns = self.get_namespace().strip('/')
        self.status = status.StatusPublisher(
            self,
            topics.TRAJECTORY_GENERATOR_STATUS,
            self._tasks,
            hardware_id=ns or 'vtol_tracking',
        )
        self.get_logger().info(
            f'{self.spec["type"]} at {self.rate:g} Hz '
            f'({"/clock" if self.sim_time else "wall clock"}), '
            f'lookahead {self.lookahead_ns * 1e-9:g} s'
            f'{", held until ~/start" if self.clock.held else ""}'
        )

    # --- publishing ------------------------------------------------------------------------------
    def _publish_until(self, until_ns: int) -> None:
        rate = self.rate
        ot, oa, oj, os_, op = self.outputs
        while True:
            ns = convert.grid_ns(self.next_k, rate)
            if ns > until_ns:
                break
            r = self.clock.sample(ns * 1e-9)
            p, v, a, j, s = r.p.tolist(), r.v.tolist(), r.a.tolist(), r.j.tolist(), r.s.tolist()
            ot.publish(ns, *v, 0.0, 0.0, 0.0)
            oa.publish(ns, *a, 0.0, 0.0, 0.0)
            oj.publish(ns, *j)
            os_.publish(ns, *s)
            # pose last: the controller completes a sample on whichever arrives last anyway
            op.publish(ns, *p, 0.0, 0.0, math.sin(0.5 * r.yaw), math.cos(0.5 * r.yaw))
            self.next_k += 1
            self.published += 1

    def _on_clock(self, now: int) -> None:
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
        from geometry_msgs.msg import PoseStamped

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
    def _srv_hold(self, _req, res):
        res.success, res.message = self.clock.hold(convert.grid_ns(self.next_k, self.rate) * 1e-9)
        if res.success:
            self.get_logger().info(res.message)
        return res

    def _srv_start(self, _req, res):
        res.success, res.message = self.clock.start(convert.grid_ns(self.next_k, self.rate) * 1e-9)
        if res.success:
            self.get_logger().info(res.message)
        return res

    # --- status -----------------------------------------------------------------------------
    def _tasks(self) -> list:
        held = self.clock.held
        return [
            status.Task(
                'reference',
                status.OK,
                f'held at trajectory time {held[0]:.3f} s'
                if held
                else f'{self.spec["type"]}: running',
                {
                    'published': self.published,
                    'next_stamp_s': convert.grid_ns(self.next_k, self.rate) * 1e-9,
                    'held': held is not None,
                    'type': self.spec['type'],
                },
            )
        ]


def main(args=None) -> int:
    return run(TrajectoryGeneratorNode, args)


if __name__ == '__main__':
    sys.exit(main())
