"""The controller node's computation without ROS: parameters -> law, supervisor, buffers; a step.

:func:`build_control` turns the controller's flat parameter dict (what
:func:`vtol_tracking.ros.params.declare` returns on the node, and what
:func:`vtol_tracking.ros.params.check_values` returns offline) into a :class:`ControlPipeline`:
the law (:class:`~vtol_tracking.core.controller.VelocityFreeController`, or
:class:`~vtol_tracking.core.baselines.DifferentiatedGeometric` for ``controller_type:
geometric``), the :class:`~vtol_tracking.core.supervisor.Supervisor` around it, the input buffers
(:class:`~vtol_tracking.ros.sync.ReferenceAssembler`, :class:`~vtol_tracking.ros.sync.ImuBuffer`)
and, with ``reference_source: internal``, the reference clock. Its methods are the node's input
handlers and control step, on message values (REP-103, as :mod:`vtol_tracking.ros.io` hands them
over) rather than messages:

* :meth:`ControlPipeline.imu_sample`, :meth:`ControlPipeline.reference_handler`: one sample in;
* :meth:`ControlPipeline.ready`: lockstep's question, are the answers for a pose stamp final;
* :meth:`ControlPipeline.step`: one pose -> a :class:`~vtol_tracking.core.supervisor.Command`.

The controller node (:mod:`vtol_tracking.nodes.controller`) and ``vtol-tracking replay``
(:mod:`vtol_tracking.bag.replay`) both run this: a lockstep bag replays bit for bit. No rclpy.
"""

from __future__ import annotations

from ..config import supervisor_from_parameters
from ..core.baselines import DifferentiatedGeometric
from ..core.controller import VelocityFreeController
from ..core.estimation import AngularRateEstimator
from ..core.frames import reference_ros_to_paper_fast
from ..core.gains import Gains, Vehicle, certificate
from ..core.supervisor import Supervisor
from ..core.trajectory import ReferenceClock, from_spec
from ..errors import ParameterError
from . import convert, params
from .sync import ACCEL, JERK, POSE, SNAP, ImuBuffer, ReferenceAssembler


class ControlPipeline:
    """The controller's law, supervisor and input buffers, built by :func:`build_control`.

    Attributes: ``values`` (the flat parameters), ``lockstep``, ``control_rate`` (Hz),
    ``pose_source`` (omega estimated from the pose), ``internal`` (the reference from the
    trajectory.* parameters), ``vehicle``, ``trajectory`` (or None), ``sup`` (the Supervisor),
    ``limits``, ``refs``, ``imu``, ``clock_ref`` (internal reference only), ``last_ns`` (stamp of
    the last answered pose, ns; -1 before), ``warnings`` (what the node logs at configure).
    """

    def __init__(self, values: dict, reference_start_ns: int = 0):
        v = self.values = values
        self.lockstep = v['mode'] == 'lockstep'
        self.control_rate = float(v['control_rate'])
        self.require_certificate = bool(v['require_certificate'])
        self.internal = v['reference_source'] == 'internal'
        self.warnings: list[str] = []
        try:
            gains = Gains.from_dict(params.section(v, 'gains'))
            self.vehicle = Vehicle.from_dict(params.section(v, 'vehicle'))
            sup_cfg = supervisor_from_parameters(v, self.control_rate, self.require_certificate)
        except ValueError as exc:
            name, _, msg = str(exc).partition(':')
            raise ParameterError(name, msg.strip()) from None
        self.pose_source = sup_cfg.angular_velocity_source == 'pose'
        self.rate_window = int(v['angular_velocity.window'])
        self.trajectory = None
        if 'trajectory.type' in v:
            self.trajectory = from_spec(params.trajectory_from_values(v))
        elif self.internal:
            raise ParameterError(
                'reference_source', "'internal' needs the trajectory.* parameters"
            )
        else:
            self.warnings.append(
                'no trajectory.* parameters: the gain certificate cannot check Assumption 1 '
                'and uses sup|p_ddot_d| = 0 in (36)'
            )
        self.gains = gains
        estimator = None
        if self.pose_source:
            # Theorem 1 assumes a measured omega: this estimate and its delay are outside it
            estimator = AngularRateEstimator(
                int(v['angular_velocity.window']), float(v['angular_velocity.max_gap'])
            )
        if v['controller_type'] == 'geometric':
            law = DifferentiatedGeometric(gains, self.vehicle)  # differentiates the pose
        else:
            law = VelocityFreeController(gains, self.vehicle)
        self.sup = Supervisor(law, self.vehicle, sup_cfg, rate_estimator=estimator)
        self.limits = sup_cfg.limits
        if self.limits.unlimited:
            self.warnings.append(
                'no limits.* set: commands are not clipped to what the vehicle can give'
            )
        # inputs, in the order the step needs them
        self.refs = ReferenceAssembler()
        self.imu = ImuBuffer()
        self.clock_ref = None
        if self.internal:
            start = convert.grid_ns(
                convert.grid_index_at_or_after(reference_start_ns, self.control_rate),
                self.control_rate,
            )
            # as the generator: autostart false holds the start point until ~/start
            self.clock_ref = ReferenceClock(self.trajectory, start * 1e-9, bool(v['autostart']))
        self.last_ns = -1

    # --- configuration ---------------------------------------------------------------------------
    def certificate(self, gains: Gains | None = None):
        """The gain certificate (:func:`vtol_tracking.core.gains.certificate`) of ``gains``
        (default: the configured ones) for this vehicle, trajectory, rate and omega source."""
        return certificate(
            self.gains if gains is None else gains,
            self.vehicle,
            self.trajectory,
            control_rate=self.control_rate,
            angular_velocity_source='pose' if self.pose_source else 'imu',
            rate_window=self.rate_window,
        )

    def set_gains(self, gains: Gains) -> None:
        """New gains between two steps (the caller checked the certificate)."""
        self.gains = gains
        self.sup.set_gains(gains)

    def activate(self, now: float) -> None:
        """Forget the inputs' history in the supervisor (lifecycle activate at ``now``, s)."""
        self.sup.reset(now, 'activated')
        self.last_ns = -1

    # --- inputs ----------------------------------------------------------------------------------
    def imu_sample(self, ns: int, w, now) -> bool:
        """A gyro sample: stamp ns, ``w`` = angular_velocity (x, y, z) rad/s body FLU; ``now``
        (s) the caller's clock at arrival, or a callable giving it (read only for a new sample).
        True when it is a new sample (counted by the caller)."""
        w = convert.values3_to_paper(*w)
        if w is None:
            self.sup.imu(ns * 1e-9, 0.0, (float('nan'), 0.0, 0.0))  # counted there
            return False
        if self.imu.add(ns, w):
            self.sup.imu(ns * 1e-9, now() if callable(now) else now, w)
            return True
        return False

    def reference_handler(self, slot: int):
        """``handler(ns, values) -> bool`` for one reference topic (slot of
        :mod:`vtol_tracking.ros.sync`; values REP-103: PoseStamped's 7 for POSE, else 3); True
        when the sample at ns became complete."""
        add, reject = self.refs.add, self.sup.reject_reference
        finite, yaw_of = convert.all_finite, convert.yaw_of_values
        name = {POSE: 'pose', ACCEL: 'acceleration', JERK: 'jerk', SNAP: 'snap'}[slot]
        # a NaN/inf component is refused and counted (rejected_reference): the sample finishes
        # without being used (lockstep goes on at once), and the lookup extrapolates the last
        # good one
        if slot == POSE:

            def handler(ns, v):
                if not finite(v):  # the orientation too: it gives yaw_d
                    reject(ns * 1e-9, name)
                    return add(ns, POSE, (), 0.0, refused=True)
                return add(ns, POSE, v[:3], yaw_of(*v[3:]))
        else:

            def handler(ns, v):
                if not finite(v):
                    reject(ns * 1e-9, name)
                    return add(ns, slot, (), refused=True)
                return add(ns, slot, v)

        return handler

    def ready(self, ns: int) -> bool:
        """Lockstep: the imu and reference answers for stamp ns can no longer change."""
        return (self.pose_source or self.imu.last_ns >= ns) and (
            self.internal or self.refs.last_ns >= ns
        )

    @staticmethod
    def pose_input(vals, frame_id):
        """The payload of :meth:`step` for a pose (x, y, z, qx, qy, qz, qw) REP-103."""
        return convert.pose_values_to_paper(vals), frame_id

    # --- one control step ------------------------------------------------------------------------
    def step(self, ns: int, payload, now: float):
        """One pose (stamp ns, ``payload`` of :meth:`pose_input`) at the caller's clock ``now``
        (s; lockstep: the stamp) -> the Command (paper frames) or None (a rejected sample that
        gets no answer)."""
        (p, Q), frame_id = payload
        t = ns * 1e-9
        w = None
        if not self.pose_source:
            # lockstep: the imu sample of this stamp (deterministic); realtime: the freshest one
            # (a flight controller's gyro may be stamped by another clock than the pose source)
            s = self.imu.lookup(ns) if self.lockstep else self.imu.latest()
            w = s[1] if s is not None else None
        if self.internal:
            ref, ref_t = reference_ros_to_paper_fast(self.clock_ref.sample_fast(t)), t
        else:
            found = self.refs.lookup(ns)
            ref, ref_t = (found[1], found[0] * 1e-9) if found is not None else (None, None)
        # lockstep answers every new stamp (a rejected sample gets the held or safe command)
        answer = self.lockstep and ns > self.last_ns
        cmd = self.sup.pose(t, now, p, Q, w, ref, ref_t, frame_id, answer=answer)
        if cmd is not None:
            self.last_ns = ns
        return cmd

    def final_command(self) -> tuple:
        """(thrust N, tau N m) of the one command sent on deactivate, SIGINT and SIGTERM, by
        ``final_command``: 'zero' is zero thrust (motors off: min_thrust is for flight);
        'hover' is m g of the controller's vehicle, within limits.max_thrust. Zero torque."""
        T = 0.0
        if self.values['final_command'] == 'hover':
            T = self.vehicle.mass * self.vehicle.gravity
            if self.limits.max_thrust > 0.0:
                T = min(T, self.limits.max_thrust)
        return T, (0.0, 0.0, 0.0)

    @staticmethod
    def wrench_values(cmd) -> tuple:
        """(fx, fy, fz, tx, ty, tz) body FLU of a Command: what cmd/wrench carries."""
        return convert.wrench_values(cmd.thrust, cmd.tau)


def build_control(values: dict, reference_start_ns: int = 0) -> ControlPipeline:
    """The controller of flat parameters ``values`` (every controller parameter, as
    :func:`vtol_tracking.ros.params.declare` / ``check_values`` give them).

    reference_start_ns : with ``reference_source: internal``, the clock reading (ns) from which
        the reference starts, on the next control-grid stamp (the node: 0 under sim time, else
        its clock at configure).

    Raises ParameterError naming the parameter. The certificate is not enforced here: the caller
    decides (the node refuses an invalid one with ``require_certificate``).
    """
    return ControlPipeline(values, reference_start_ns)


__all__ = ['ControlPipeline', 'build_control']
