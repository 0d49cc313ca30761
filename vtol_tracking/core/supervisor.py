"""The safety layer around the law: input checks, failsafe modes, limits, measured-rate check.

:class:`Supervisor` is what the controller node (and the offline loop, and replay) calls; it is
ROS-free and deterministic given its inputs, so every fault case is testable offline. One
control step:

1. **checks** on the pose sample: finite, |Q| within ``1 +- quaternion_tolerance`` (else
   rejected; otherwise normalized), stamps increasing, frame_id equal to ``world_frame`` (when
   set), a position jump beyond ``position_jump + max_speed dt`` (rejected while the track is
   fresh: a 10 m mocap glitch); the reference: a jump of p_d beyond ``reference_jump`` from the
   last good reference extrapolated to t, or a NaN/inf in it (:meth:`Supervisor.reject_reference`;
   rejected, the last good reference is held);
2. **the measured rate**: the median pose period against the certificate
   (:func:`vtol_tracking.core.gains.sampling_periods`): longer than the certified period ->
   WARN; longer than where the sampled loop is unstable, or WARN for ``rate_error_after`` s ->
   ERROR, and with ``require_certificate`` the controller goes to HOLD;
3. **the mode** (:class:`vtol_tracking.core.failsafe.Failsafe`): WAITING / TRACKING / HOLD /
   LAND / CUT from the inputs' age (``now`` minus the time each last arrived);
4. **the command**: the law in TRACKING (re-initialized from the current pose when TRACKING
   resumes after HOLD/LAND/CUT); for a TRACKING sample the law skips (rejected, or missed
   before pose_timeout) the last thrust and the law's last attitude held on the gyro; the safe
   command otherwise; then the limits (``Limits``).

Each rejection, gap and saturated step is counted (:attr:`counts`), each mode change is kept
with its reason (:attr:`Failsafe.transitions`). Paper frames throughout; times in s.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple

from . import _fastlaw
from . import failsafe as fs
from .gains import Limits, Vehicle, sampling_periods
from .law_types import DIAGNOSTIC_FIELDS, ControlOutput
from .rotation import exp_scalar, multiply_scalar
from .trajectory import Reference, extrapolate
from .validate import finite_nonneg, finite_positive, require

ANGULAR_VELOCITY_SOURCES = ('imu', 'pose')


@dataclass(frozen=True)
class SupervisorConfig:
    """What the supervisor enforces (units in the names; validated).

    control_rate : Hz, the nominal pose rate (max_dt defaults to 3 periods of it).
    max_dt : s; a pose interval longer than this is not integrated (0 = 3 / control_rate).
    angular_velocity_source : 'imu' (the gyro; Theorem 1's setting) or 'pose' (estimated from
        successive pose quaternions).
    world_frame : the pose's expected frame_id; '' accepts any.
    position_jump, max_speed : m, m/s; a pose farther than position_jump + max_speed dt from the
        last accepted one is rejected while the track is fresh.
    reference_jump : m; a reference sample farther than this from the last good one
        (extrapolated) is rejected.
    quaternion_tolerance : |Q| outside [1 - tol, 1 + tol] is rejected (else normalized).
    require_certificate : the measured-rate ERROR sends the controller to HOLD.
    rate_window : pose intervals whose median is the measured period.
    rate_error_after : s a WARN may last before it counts as ERROR.
    """

    control_rate: float = 500.0
    max_dt: float = 0.0
    angular_velocity_source: str = 'imu'
    world_frame: str = ''
    position_jump: float = 1.0
    max_speed: float = 20.0
    reference_jump: float = 1.0
    quaternion_tolerance: float = 0.1
    require_certificate: bool = True
    rate_window: int = 32
    rate_error_after: float = 1.0
    limits: Limits = field(default_factory=Limits)
    failsafe: fs.FailsafeConfig = field(default_factory=fs.FailsafeConfig)

    def __post_init__(self):
        w = 'supervisor'
        require(
            isinstance(self.rate_window, int) and self.rate_window >= 3,
            f'{w}.rate_window',
            f'must be an integer >= 3, got {self.rate_window!r}',
        )
        for name in ('control_rate', 'position_jump', 'max_speed', 'reference_jump'):
            object.__setattr__(self, name, finite_positive(name, getattr(self, name), w))
        for name in ('max_dt', 'rate_error_after'):
            object.__setattr__(self, name, finite_nonneg(name, getattr(self, name), w))
        tol = finite_positive('quaternion_tolerance', self.quaternion_tolerance, w)
        require(tol < 1.0, f'{w}.quaternion_tolerance', f'must be < 1, got {tol}')
        require(
            self.angular_velocity_source in ANGULAR_VELOCITY_SOURCES,
            'angular_velocity_source',
            f'must be one of {ANGULAR_VELOCITY_SOURCES}, got {self.angular_velocity_source!r}',
        )
        require(isinstance(self.limits, Limits), 'limits', 'must be a Limits')
        require(
            isinstance(self.failsafe, fs.FailsafeConfig), 'failsafe', 'must be a FailsafeConfig'
        )

    @property
    def gap(self) -> float:
        """The largest integrated pose interval (s)."""
        return self.max_dt if self.max_dt > 0.0 else 3.0 / self.control_rate


def _attitude_goal(out, Q) -> tuple:
    """The law's desired attitude Q_d (q, eta) of a step, or Q if its diagnostics lack one."""
    try:
        q = out.diag.raw_values()[_Q_D]
        return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
    except (AttributeError, IndexError, TypeError):
        return tuple(Q)


_Q_D = [n for n, _ in DIAGNOSTIC_FIELDS].index('Q_d')


def _distance_to_taylor(p, ref, d: float) -> float:
    """|p - p_d(t)| with p_d(t) the 4th-order Taylor expansion of ``ref`` by d s (floats;
    compiled where the law is: ``_claw.distance_to_taylor``, the same double)."""
    claw = _fastlaw._claw
    if claw is not None:
        return claw.distance_to_taylor(p, d, ref.p, ref.v, ref.a, ref.j, ref.s)
    d2, d3, d4 = d * d / 2.0, d * d * d / 6.0, d**4 / 24.0
    rp, rv, ra, rj, rs = ref.p, ref.v, ref.a, ref.j, ref.s
    # unrolled (the hot path); the sum in the loop's order, (e1^2 + e2^2) + e3^2
    e1 = float(p[0]) - (rp[0] + d * rv[0] + d2 * ra[0] + d3 * rj[0] + d4 * rs[0])
    e2 = float(p[1]) - (rp[1] + d * rv[1] + d2 * ra[1] + d3 * rj[1] + d4 * rs[1])
    e3 = float(p[2]) - (rp[2] + d * rv[2] + d2 * ra[2] + d3 * rj[2] + d4 * rs[2])
    return math.sqrt(e1 * e1 + e2 * e2 + e3 * e3)


class Command(NamedTuple):
    """One command: stamp t (s), thrust (N, after limits), tau (N m, paper body, after limits),
    mode, saturated (the limits clipped it), out (the law's ControlOutput in TRACKING, else
    None)."""

    t: float
    thrust: float
    tau: tuple
    mode: str
    saturated: bool
    out: ControlOutput | None


COUNTERS = (
    'steps',
    'rejected_nonfinite',
    'rejected_quaternion',
    'rejected_stale',
    'repeated',
    'rejected_frame',
    'rejected_jump',
    'rejected_imu',
    'rejected_reference',
    'reference_held',
    'gaps',
    'saturated',
    'law_errors',
    'failsafe_steps',
    'reinitialized',
)


class RateMonitor:
    """The measured pose period against the sampled-data bound of the certificate.

    The period is the median of the last ``window`` pose intervals: a dropout (one long interval)
    does not move it, a lower pose rate does. Intervals longer than ``gap`` (the pose timeout)
    are outages, not the rate. level: 'OK', 'WARN' (longer than ``certified_period``, the
    longest the sampling check passes) or 'ERROR' (longer than ``divergent_period``, where the
    linearized zero-order-hold loop is unstable, or WARN for ``error_after`` s). See
    :func:`vtol_tracking.core.gains.sampling_periods`.
    """

    def __init__(
        self,
        certified_period: float,
        divergent_period: float,
        window: int = 32,
        error_after: float = 1.0,
        every: int = 8,
    ):
        self.certified_period = float(certified_period)
        self.divergent_period = float(divergent_period)
        self.window = int(window)
        self.error_after = error_after
        self.every = every
        self.reset()

    def reset(self) -> None:
        self.period = None
        self.level = 'OK'
        self._dts: deque = deque(maxlen=self.window)
        self._n = 0
        self._warn_since = None
        self._t_prev = None

    @property
    def rate(self) -> float | None:
        """Measured pose rate (Hz)."""
        return None if not self.period else 1.0 / self.period

    @property
    def certified_rate(self) -> float:
        """The lowest pose rate the certificate accepts (Hz)."""
        return 1.0 / self.certified_period

    def sample(self, t: float, gap: float) -> str:
        """A pose stamp (s)."""
        prev, self._t_prev = self._t_prev, t
        if prev is None or not t > prev or t - prev > gap:
            return self.level
        self._dts.append(t - prev)
        self._n += 1
        if self._n < self.window // 2 or (self.period is not None and self._n % self.every):
            return self.level  # no verdict from a handful of intervals
        d = sorted(self._dts)
        self.period = h = d[len(d) // 2]
        if h > self.divergent_period:
            self.level = 'ERROR'
        elif h > self.certified_period:
            if self._warn_since is None:
                self._warn_since = t
            self.level = 'ERROR' if t - self._warn_since >= self.error_after else 'WARN'
        else:
            self._warn_since = None
            self.level = 'OK'
        return self.level


class Supervisor:
    """Input checks, failsafe modes and limits around a law (see the module docstring).

    law : an object with ``step(t, p, Q, omega, ref) -> ControlOutput``, ``reinitialize(t, p,
        ref)`` and ``reset()`` (VelocityFreeController, or a baseline).
    vehicle : the controller's model (mass and inertia for hover thrust and the level loop).
    config : :class:`SupervisorConfig`.
    periods : (certified, divergent) pose periods in s for the measured-rate check (default:
        :func:`vtol_tracking.core.gains.sampling_periods` of the law's gains and the source).
    rate_estimator : with angular_velocity_source 'pose', an object with ``update(t, Q) ->
        omega or None`` and ``reset()``.
    """

    def __init__(
        self,
        law,
        vehicle: Vehicle,
        config: SupervisorConfig | None = None,
        periods: tuple | None = None,
        rate_estimator=None,
    ):
        self.law = law
        self.vehicle = vehicle
        self.config = cfg = config or SupervisorConfig()
        law.max_dt = cfg.gap  # a longer pose interval is not integrated (counted by the law)
        self.rate_estimator = rate_estimator
        if periods is None:
            periods = self._periods(law.gains)
        self.rate = RateMonitor(*periods, cfg.rate_window, cfg.rate_error_after)
        self.failsafe = fs.Failsafe(cfg.failsafe)
        self.pose_source = cfg.angular_velocity_source == 'pose'
        if self.pose_source and rate_estimator is None:
            raise ValueError("angular_velocity_source 'pose' needs a rate_estimator")
        self.k_R, self.k_w = fs.level_gains(vehicle.inertia, cfg.failsafe)
        self.hover = vehicle.mass * vehicle.gravity
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.last_error = ''
        self.peak_thrust = 0.0
        self.peak_torque = 0.0
        self.last_command: Command | None = None
        self.refused: str | None = None  # set by the node: e.g. 'two publishers on pose'
        self._reset_track()

    # --- state ---------------------------------------------------------------------------------
    def _reset_track(self) -> None:
        self.last_pose = None  # (t, p, Q) of the last accepted pose
        self.pose_now = None  # now when it arrived
        self.imu_now = None  # now of the last accepted gyro sample
        self.imu_t = None  # its stamp
        self.omega = None  # last gyro sample (paper body)
        self.Q_hat = None  # attitude for the safe loops (pose, then gyro-propagated)
        self.Q_hold = None  # attitude held while the law skips a sample (its last Q_d)
        self.Q_hat_t = None
        self.good_ref = None  # last accepted reference (paper Reference)
        self.ref_now = None
        self.need_reinit = False
        self._entered_at = None

    def reset(self, now: float, reason: str = 'reset') -> None:
        """Forget every input and go back to WAITING (lifecycle deactivate, a restart)."""
        self._reset_track()
        self.law.reset()
        self.rate.reset()
        if self.rate_estimator is not None:
            self.rate_estimator.reset()
        self.failsafe.start_waiting(now, reason)

    @property
    def mode(self) -> str:
        return self.failsafe.mode

    def _periods(self, gains) -> tuple:
        est = self.rate_estimator
        return sampling_periods(
            gains,
            self.vehicle,
            self.config.angular_velocity_source,
            getattr(est, 'window', None),
        )

    def set_gains(self, gains) -> None:
        """New gains for the law between two steps (checked by the caller) and for the rate
        check."""
        self.law.set_gains(gains)
        r = self.rate
        r.certified_period, r.divergent_period = self._periods(gains)

    def safe_attitude(self) -> tuple:
        """Q_d of the safe loops (level, with the heading of the attitude they use), paper
        frames; identity before any pose."""
        Q = self.Q_hat
        if Q is None:
            return (0.0, 0.0, 0.0, 1.0)
        return fs.level_attitude(Q)

    # --- inputs --------------------------------------------------------------------------------
    def _reject(self, counter: str, message: str) -> None:
        self.counts[counter] += 1
        self.last_error = message

    def imu(self, t: float, now: float, omega) -> bool:
        """A gyro sample (stamp s, body rate rad/s paper body). False if rejected."""
        w1, w2, w3 = omega
        s = w1 + w2 + w3
        if s - s != 0.0:
            self._reject('rejected_imu', f'rejected a non-finite gyro sample at {t:.6f} s')
            return False
        if self.imu_t is not None and not t > self.imu_t:
            return False
        if self._Q_hat is not None and self.omega is not None and t > self.Q_hat_t:
            # propagate the safe loops' attitude with the previous rate (zero-order hold), when
            # it is read: in tracking the next pose replaces it first (see Q_hat)
            self._Q_steps.append((self.omega, min(t - self.Q_hat_t, 0.1)))
            if len(self._Q_steps) >= 64:  # applied now and then: no growth in a long outage
                self._propagate()
            self.Q_hat_t = t
        self.imu_t, self.imu_now, self.omega = t, now, (w1, w2, w3)
        return True

    @property
    def Q_hat(self):
        """The safe loops' attitude (q, eta), paper frames: the last pose's, propagated by the
        gyro samples since (each rate held over its interval); None before any pose."""
        if self._Q_steps:
            self._propagate()
        return self._Q_hat

    @Q_hat.setter
    def Q_hat(self, Q) -> None:
        self._Q_hat, self._Q_steps = Q, []

    def _propagate(self) -> None:
        Q = self._Q_hat
        for w, dt in self._Q_steps:
            Q = multiply_scalar(Q, exp_scalar(w[0] * dt, w[1] * dt, w[2] * dt))
        self._Q_hat, self._Q_steps = Q, []

    def reject_reference(self, t: float, what: str = 'sample') -> None:
        """A reference sample (stamp t, s) refused before it reached the supervisor: a NaN or
        inf in ``what``. Counted with the reference jumps; the last good reference is held."""
        self._reject(
            'rejected_reference',
            f'rejected a non-finite reference {what} at {t:.6f} s; holding the last one',
        )

    def _check_pose(self, t: float, p, Q, frame_id):
        """(p, Q normalized) or None (rejected and counted)."""
        x, y, z = p
        q1, q2, q3, eta = Q
        s = x + y + z + q1 + q2 + q3 + eta
        if s - s != 0.0:
            self._reject('rejected_nonfinite', f'rejected a non-finite pose at {t:.6f} s')
            return None
        n = math.sqrt(q1 * q1 + q2 * q2 + q3 * q3 + eta * eta)
        tol = self.config.quaternion_tolerance
        if not (1.0 - tol <= n <= 1.0 + tol):
            self._reject(
                'rejected_quaternion',
                f'rejected a pose at {t:.6f} s: |q| = {n:.4g} is outside '
                f'[{1 - tol:g}, {1 + tol:g}]',
            )
            return None
        wf = self.config.world_frame
        if wf and frame_id is not None and frame_id != wf:
            self._reject(
                'rejected_frame',
                f"rejected a pose in frame '{frame_id}': world_frame is '{wf}'",
            )
            return None
        last = self.last_pose
        if last is not None:
            if t == last[0]:
                self.counts['repeated'] += 1
                return None
            if t < last[0]:
                self._reject(
                    'rejected_stale', f'rejected a pose stamped {t:.6f} s before {last[0]:.6f} s'
                )
                return None
            if self.mode == fs.TRACKING:
                lp = last[1]
                d = math.sqrt((x - lp[0]) ** 2 + (y - lp[1]) ** 2 + (z - lp[2]) ** 2)
                if d > self.config.position_jump + self.config.max_speed * (t - last[0]):
                    self._reject(
                        'rejected_jump',
                        f'rejected a pose at {t:.6f} s that jumped {d:.3f} m '
                        f'in {t - last[0]:.4f} s',
                    )
                    return None
        return (x, y, z), (q1 / n, q2 / n, q3 / n, eta / n)

    def _check_reference(self, t: float, now: float, ref, ref_t):
        """The reference to use at t (paper Reference): ``ref`` if it passes, else the held one."""
        cfg = self.config
        good = self.good_ref
        if ref is not None:
            fresh = ref_t is None or t - ref_t <= cfg.failsafe.reference_timeout
            if good is not None and fresh:
                d = _distance_to_taylor(ref.p, good, t - good.t)
                if d > cfg.reference_jump:
                    self._reject(
                        'rejected_reference',
                        f'rejected a reference at {t:.6f} s that jumped {d:.3f} m; '
                        'holding the last one',
                    )
                    ref = None
            elif not fresh:
                ref = None
            if ref is not None:
                self.good_ref, self.ref_now = ref, now
                return ref
        if good is None:
            return None
        self.counts['reference_held'] += 1
        if t - good.t <= cfg.failsafe.reference_timeout:
            return extrapolate(good, t)
        # frozen: hover where the reference was when it went stale
        end = extrapolate(good, good.t + cfg.failsafe.reference_timeout)
        z = (0.0, 0.0, 0.0)
        return Reference(t, end.p, z, z, z, z, end.yaw)

    def _stale(self, now: float) -> str | None:
        """Why the law cannot run now (None: it can)."""
        f = self.config.failsafe
        if self.refused:
            return self.refused
        if self.pose_now is None:
            return 'no valid pose yet'
        if now - self.pose_now > f.pose_timeout:
            return f'no valid pose for {now - self.pose_now:.3f} s'
        if not self.pose_source:
            if self.imu_now is None:
                return 'no gyro sample yet'
            if now - self.imu_now > f.imu_timeout:
                return f'no gyro sample for {now - self.imu_now:.3f} s'
        if self.good_ref is None:
            return 'no reference yet'
        if self.config.require_certificate and self.rate.level == 'ERROR':
            return (
                f'pose rate {self.rate.rate:.1f} Hz voids the certificate '
                f'(needs {self.rate.certified_rate:.0f} Hz)'
            )
        return None

    # --- steps ----------------------------------------------------------------------------------
    def pose(
        self,
        t: float,
        now: float,
        p,
        Q,
        omega=None,
        ref=None,
        ref_t: float | None = None,
        frame_id: str | None = None,
        answer: bool = False,
    ) -> Command | None:
        """One pose sample: a command stamped t, or None.

        t : stamp (s); now : the caller's clock (s) at arrival; p (m, paper world); Q (q, eta);
        omega : the gyro sample for this stamp (paper body, rad/s; ignored with the 'pose'
            source); ref : the paper-frame Reference at t (None: none yet); ref_t : stamp of the
            reference sample it came from (for the reference's age); frame_id : the pose's.
        answer : a rejected sample still gets a command (the last one, or the safe one): lockstep
            keeps one answer per stamp.
        """
        checked = self._check_pose(t, p, Q, frame_id)
        if checked is None:
            return self._safe(t, now) if answer else None
        p, Q = checked
        self.last_pose = (t, p, Q)
        self.pose_now = now
        self.Q_hat, self.Q_hat_t = Q, t
        self.rate.sample(t, self.config.failsafe.pose_timeout)
        if self.pose_source:
            omega = self.rate_estimator.update(t, Q)
        elif omega is not None:
            w = omega
            s = w[0] + w[1] + w[2]
            if s - s != 0.0:
                omega = None
        ref = self._check_reference(t, now, ref, ref_t)
        mode = self.failsafe.update(now, self._stale(now))
        if mode != fs.TRACKING or omega is None or ref is None:
            return self._safe(t, now, mode)
        law = self.law
        if self.need_reinit:
            # back from HOLD/LAND/CUT: the states restart from the current pose (no jump from the
            # stale observer and auxiliary states)
            law.reinitialize(t, p, ref)
            self.counts['reinitialized'] += 1
            self.need_reinit = False
        try:
            out = law.step(t, p, Q, omega, ref)
        except ValueError as exc:  # (8) violated or a degenerate attitude: the safe command
            self._reject('law_errors', f'control law failed at t = {t:.6f} s: {exc}')
            return self._safe(t, now, fs.HOLD)
        T, tau, sat = self.config.limits.saturate(out.thrust, out.tau)
        self.Q_hold = _attitude_goal(out, Q)
        return self._emit(Command(t, T, tau, mode, sat, out))

    def tick(self, now: float) -> Command:
        """The timer path, when no pose has been answered for a while: the command for ``now``.

        In TRACKING (a pose arrived less than pose_timeout ago) it is the last thrust with the
        torque that holds the law's last attitude (:meth:`_hold_torque`); otherwise the mode's
        safe command.
        """
        return self._safe(now, now)

    def _safe(self, t: float, now: float, mode: str | None = None) -> Command:
        """The command of the current mode when the law does not run at t."""
        if mode is None:
            mode = self.failsafe.update(now, self._stale(now))
        last = self.last_command
        if mode == fs.TRACKING:
            # a sample without its command (rejected, missed, or no gyro/reference/rate estimate
            # for it): hold the last thrust - none from the law yet: still the waiting command
            if last is not None and last.mode != fs.WAITING:
                T, tau, sat = self.config.limits.saturate(last.thrust, self._hold_torque(now))
                return self._emit(Command(t, T, tau, mode, sat, None))
            return self._emit(Command(t, 0.0, (0.0, 0.0, 0.0), fs.WAITING, False, None))
        self.need_reinit = self.law.t_prev is not None or self.need_reinit
        self.Q_hold = None  # the law's last goal is stale now
        self.counts['failsafe_steps'] += 1
        if mode in (fs.WAITING, fs.CUT):
            return self._emit(Command(t, 0.0, (0.0, 0.0, 0.0), mode, False, None))
        f = self.config.failsafe
        if mode == fs.HOLD:
            T = self.hover
        else:
            since = self.failsafe.since if self.failsafe.since is not None else now
            T = fs.land_thrust(
                self.hover, self.config.limits.min_thrust, now - since, f.land_duration
            )
        tau = (0.0, 0.0, 0.0)
        Q, w = self._attitude(now)
        if Q is not None and w is not None:
            tau = fs.level_torque(Q, w, self.vehicle.inertia, self.k_R, self.k_w)
        T, tau, sat = self.config.limits.saturate(T, tau)
        return self._emit(Command(t, T, tau, mode, sat, None))

    def _hold_torque(self, now: float) -> tuple:
        """Torque (N m, paper body) while the law skips a sample in TRACKING: hold the attitude
        the law last asked for (its Q_d), the body rate damped, on the
        gyro-propagated attitude; level (as HOLD) right after a failsafe mode. The law's last
        torque held instead integrates its sensor noise into body rate: 0.1-0.3 N m for 0.1 s
        spun a 1.5 kg quadrotor up to 1-2 rad/s (docs/realistic.md). Zero torque without a
        usable rate."""
        Q, w = self._attitude(now)
        if Q is None or w is None:
            return (0.0, 0.0, 0.0)
        Q_d = self.Q_hold if self.Q_hold is not None else fs.level_attitude(Q)
        return fs.hold_torque(Q, w, Q_d, self.vehicle.inertia, self.k_R, self.k_w)

    def _attitude(self, now: float):
        """(Q, omega) for the safe loops: the gyro-propagated attitude while the gyro lives; the
        pose's attitude and estimated rate with the 'pose' source; else (None, None)."""
        f = self.config.failsafe
        if (
            self.omega is not None
            and self.imu_now is not None
            and now - self.imu_now <= f.imu_timeout
        ):
            return self.Q_hat, self.omega
        if (
            self.pose_source
            and self.pose_now is not None
            and now - self.pose_now <= f.pose_timeout
        ):
            w = self.rate_estimator.latest() if hasattr(self.rate_estimator, 'latest') else None
            return self.Q_hat, w
        return None, None

    def _emit(self, cmd: Command) -> Command:
        c = self.counts
        c['steps'] += 1
        if cmd.saturated:
            c['saturated'] += 1
        if cmd.thrust > self.peak_thrust:
            self.peak_thrust = cmd.thrust
        t1, t2, t3 = cmd.tau
        n = math.sqrt(t1 * t1 + t2 * t2 + t3 * t3)
        if n > self.peak_torque:
            self.peak_torque = n
        self.last_command = cmd
        return cmd

    # --- status -------------------------------------------------------------------------------
    def status(self) -> dict:
        """Mode, reason, rate check and counters (values as plain Python types)."""
        self.counts['gaps'] = getattr(self.law, 'gaps', 0)
        r = self.rate
        out = {
            'mode': self.mode,
            'mode_reason': self.failsafe.reason,
            'measured_pose_rate_hz': r.rate,
            'certified_pose_rate_hz': r.certified_rate,
            'rate_check': r.level,
            'peak_thrust_N': self.peak_thrust,
            'peak_torque_Nm': self.peak_torque,
        }
        out.update(self.counts)
        return out
