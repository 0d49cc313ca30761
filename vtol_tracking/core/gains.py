"""Typed gains and vehicle model, and the certificate checks of the paper's theorem.

Checks (all numpy, no ROS):

* :func:`check_assumption1` - Assumption 1 (a)-(d) for a trajectory over a horizon; any one
  case makes condition (8) hold, so the extraction (6)-(7) never divides by zero.
* :func:`check_condition36` - (36) with the bound Lambda of (24), searching sigma1, sigma2.
* :func:`check_sampling` - the theorem is continuous-time; a zero-order-hold loop needs a
  control period short against the loop's fastest time constant (docs/derivation.md §6).
  With the body rate estimated from pose (``angular_velocity_source='pose'``) the estimate's
  delay is in the loop too: the check is then an exact discrete-time stability analysis of
  the linearized attitude loop with the estimator (:func:`attitude_gain_margins`).

:func:`certificate` runs all three and renders a readable report.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, fields
from typing import Mapping

import numpy as np

from .validate import finite_nonneg, finite_positive, require, vec3

#: g (m/s^2), Table 1's: the default of the controller's model (:class:`Vehicle`), of the
#: simulated plant (``plant.PlantParams``) and of whatever draws or derives with g when a run
#: does not say its own.
GRAVITY = 9.8


@dataclass(frozen=True)
class Gains:
    """Controller and observer gains of Theorem 1 (all strictly positive, dimensionless in SI).

    k_p, k_d: (17), (22); lam: lambda of (34); k_theta1, k_theta2: (21)-(22);
    k_beta: (35); k_q: (30), (32); k_Omega: (32); L_p, L_v: observer (28).
    """

    k_p: float = 0.3
    k_d: float = 0.5
    lam: float = 1.0
    k_theta1: float = 1.5
    k_theta2: float = 1.5
    k_beta: float = 40.0
    k_q: float = 40.0
    k_Omega: float = 30.0
    L_p: float = 1.5
    L_v: float = 0.8

    #: YAML / ROS parameter key (under ``gains.``) for each field.
    PARAM_KEYS = {
        'k_p': 'k_p',
        'k_d': 'k_d',
        'lam': 'lambda',
        'k_theta1': 'k_theta1',
        'k_theta2': 'k_theta2',
        'k_beta': 'k_beta',
        'k_q': 'k_q',
        'k_Omega': 'k_omega',
        'L_p': 'l_p',
        'L_v': 'l_v',
    }

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(
                self,
                f.name,
                finite_positive(self.PARAM_KEYS[f.name], getattr(self, f.name), 'gains'),
            )

    @classmethod
    def from_dict(cls, d: Mapping) -> 'Gains':
        """Build from YAML keys.

        k_p, k_d, lambda, k_theta1, k_theta2, k_beta, k_q, k_omega, l_p, l_v.
        """
        by_key = {v: k for k, v in cls.PARAM_KEYS.items()}
        unknown = sorted(set(d) - set(by_key))
        if unknown:
            raise ValueError(f'gains.{unknown[0]}: unknown gain; expected one of {sorted(by_key)}')
        return cls(**{by_key[k]: v for k, v in d.items()})

    def to_dict(self) -> dict:
        return {self.PARAM_KEYS[f.name]: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Vehicle:
    """The controller's rigid-body model.

    mass m (kg), diagonal inertia J (kg m^2, body), gravity g (m/s^2).
    """

    mass: float = 3.0
    inertia: tuple = (0.13, 0.13, 0.04)
    gravity: float = GRAVITY

    def __post_init__(self):
        object.__setattr__(self, 'mass', finite_positive('mass', self.mass, 'vehicle'))
        object.__setattr__(self, 'gravity', finite_positive('gravity', self.gravity, 'vehicle'))
        object.__setattr__(
            self, 'inertia', vec3('inertia', self.inertia, 'vehicle', positive=True)
        )

    @classmethod
    def from_dict(cls, d: Mapping, where: str = 'vehicle') -> 'Vehicle':
        allowed = {'mass', 'inertia', 'gravity'}
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise ValueError(
                f'{where}.{unknown[0]}: unknown key; expected one of {sorted(allowed)}'
            )
        return cls(**dict(d))

    @property
    def J(self) -> np.ndarray:
        """Inertia matrix diag(inertia), kg m^2, body frame."""
        return np.diag(self.inertia)


@dataclass(frozen=True)
class Limits:
    """What the vehicle's actuators can give; the controller clips its command to it.

    min_thrust, max_thrust : N along the body thrust axis (paper -e3b, FLU +z); max_thrust = 0
        means no upper limit. Thrust is never below min_thrust (>= 0: rotors cannot pull).
    max_torque : N m per body axis, |tau_i| <= max_torque_i (the same magnitudes in paper and
        FLU axes); 0 means no limit on that axis.

    Theorem 1 assumes no saturation. The a-priori bound Lambda of (24) (:func:`lambda_bound`) is
    the thrust the law can ask for, so max_thrust >= Lambda keeps thrust saturation away.
    """

    min_thrust: float = 0.0
    max_thrust: float = 0.0
    max_torque: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        lo = finite_nonneg('min_thrust', self.min_thrust, 'limits')
        hi = finite_nonneg('max_thrust', self.max_thrust, 'limits')
        if hi > 0.0 and lo > hi:
            raise ValueError(f'limits.min_thrust: {lo:g} N is above limits.max_thrust = {hi:g} N')
        object.__setattr__(self, 'min_thrust', lo)
        object.__setattr__(self, 'max_thrust', hi)
        object.__setattr__(
            self, 'max_torque', vec3('max_torque', self.max_torque, 'limits', nonneg=True)
        )

    @classmethod
    def from_dict(cls, d: Mapping, where: str = 'limits') -> 'Limits':
        allowed = {'min_thrust', 'max_thrust', 'max_torque'}
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise ValueError(
                f'{where}.{unknown[0]}: unknown key; expected one of {sorted(allowed)}'
            )
        return cls(**dict(d))

    @property
    def unlimited(self) -> bool:
        return self.min_thrust == 0.0 and self.max_thrust == 0.0 and not any(self.max_torque)

    def saturate(self, thrust: float, tau) -> tuple:
        """(thrust N, tau (3,) N m, saturated?) clipped to the limits (any body frame)."""
        T = float(thrust)
        sat = False
        if T < self.min_thrust:
            T, sat = self.min_thrust, True
        if self.max_thrust > 0.0 and T > self.max_thrust:
            T, sat = self.max_thrust, True
        t0, t1, t2 = tau
        t0, t1, t2 = float(t0), float(t1), float(t2)
        l0, l1, l2 = self.max_torque
        if l0 > 0.0 and abs(t0) > l0:
            t0, sat = math.copysign(l0, t0), True
        if l1 > 0.0 and abs(t1) > l1:
            t1, sat = math.copysign(l1, t1), True
        if l2 > 0.0 and abs(t2) > l2:
            t2, sat = math.copysign(l2, t2), True
        return T, (t0, t1, t2), sat


# --- certificate checks --------------------------------------------------------------------------
@dataclass(frozen=True)
class CheckResult:
    """One check: ``ok``, a signed ``margin`` (>= 0 passes), and lines for the report."""

    name: str
    ok: bool
    margin: float
    lines: tuple = ()
    warning: bool = False  # a failed warning-level check does not void the theorem


def _acceleration_samples(trajectory, horizon: float, dt: float) -> np.ndarray:
    ts = np.arange(0.0, horizon + 0.5 * dt, dt)
    return np.asarray(trajectory.sample_many(ts)['a'], dtype=float)


def check_assumption1(
    gains: Gains, vehicle: Vehicle, trajectory, horizon: float = 200.0, dt: float = 0.01
) -> CheckResult:
    """Assumption 1 (a)-(d) on the sampled reference acceleration over [0, horizon] s.

    Uses |p_ddot_d| components, which are the same in the paper and REP-103 frames.
    Margins are in m/s^2; the check passes when any case has margin >= 0 (strictly > 0 where
    the paper's inequality is strict).
    """
    a = _acceleration_samples(trajectory, horizon, dt)
    g = vehicle.gravity
    ksum = gains.k_theta1 + gains.k_theta2
    min_a1, min_a2 = float(np.min(np.abs(a[:, 0]))), float(np.min(np.abs(a[:, 1])))
    alpha = float(np.max(np.abs(a[:, 2])))
    delta = float(np.max(np.linalg.norm(a, axis=1)))
    cases = {
        'a': (
            min_a1 - ksum,
            min_a1 - ksum > 0,
            f'k_theta1+k_theta2 = {ksum:.4g} < min|a_1| = {min_a1:.4g}',
        ),
        'b': (
            min_a2 - ksum,
            min_a2 - ksum > 0,
            f'k_theta1+k_theta2 = {ksum:.4g} < min|a_2| = {min_a2:.4g}',
        ),
        # alpha > 0 is required: with a_3 == 0, any small alpha works iff ksum < g.
        'c': (
            g - alpha - ksum,
            (g - alpha - ksum > 0) if alpha == 0.0 else (g - alpha - ksum >= 0),
            f'max|a_3| = alpha = {alpha:.4g}, k_theta1+k_theta2 = {ksum:.4g} '
            f'<= g - alpha = {g - alpha:.4g}',
        ),
        'd': (
            (g - delta) / math.sqrt(3.0) - ksum,
            delta < g and (g - delta) / math.sqrt(3.0) - ksum >= 0,
            f'max||a|| = delta = {delta:.4g}, k_theta1+k_theta2 = {ksum:.4g} '
            f'<= (g-delta)/sqrt3 = {(g - delta) / math.sqrt(3):.4g}',
        ),
    }
    held = [k for k, (_, ok, _) in cases.items() if ok]
    best = max(cases, key=lambda k: cases[k][0])
    lines = [
        f'case ({k}) {"holds" if ok else "fails"}: {txt} (margin {m:+.4g} m/s^2)'
        for k, (m, ok, txt) in cases.items()
    ]
    lines.append(f'sampled over [0, {horizon:g}] s every {dt:g} s')
    return CheckResult(
        'assumption1',
        bool(held),
        float(cases[held[0]][0] if held else cases[best][0]),
        tuple(lines),
    )


def lambda_bound(gains: Gains, vehicle: Vehicle, delta_d: float) -> float:
    """Lambda of (24): m (g + delta_d + sqrt(3) (k_theta1 + k_theta2)), in N; T <= Lambda."""
    return vehicle.mass * (
        vehicle.gravity + delta_d + math.sqrt(3.0) * (gains.k_theta1 + gains.k_theta2)
    )


def check_condition36(
    gains: Gains, vehicle: Vehicle, delta_d: float, grid: int = 200
) -> CheckResult:
    """Condition (36), searching sigma1 in (0, L_p - L_v) and sigma2 in (0, L_v^3).

    The margin is k_q k_beta - (Lambda/m)^2 (1/sigma1 + L_p^2/sigma2) at the best pair found
    on an open grid (the right side decreases in both sigmas, so the best pair sits near the
    upper ends). delta_d = sup ||p_ddot_d|| (m/s^2).
    """
    Lam_m = lambda_bound(gains, vehicle, delta_d) / vehicle.mass
    s1_max, s2_max = gains.L_p - gains.L_v, gains.L_v**3
    kqkb = gains.k_q * gains.k_beta
    if s1_max <= 0:
        return CheckResult(
            'condition36',
            False,
            -math.inf,
            (f'L_p - L_v = {s1_max:.4g} must be > 0 for any sigma1 > 0',),
        )
    frac = np.arange(1, grid + 1) / (grid + 1.0)
    s1, s2 = np.meshgrid(frac * s1_max, frac * s2_max, indexing='ij')
    need = Lam_m**2 * (1.0 / s1 + gains.L_p**2 / s2)
    i, j = np.unravel_index(int(np.argmin(need)), need.shape)
    best_need = float(need[i, j])
    margin = kqkb - best_need
    sup_need = Lam_m**2 * (1.0 / s1_max + gains.L_p**2 / s2_max)
    lines = (
        f'Lambda/m = g + delta_d + sqrt3 (k_theta1+k_theta2) = {Lam_m:.4f} m/s^2 '
        f'(delta_d = {delta_d:.4g})',
        f'L_p - L_v = {s1_max:.4g} > sigma1 = {s1[i, j]:.4g};  '
        f'L_v^3 = {s2_max:.4g} > sigma2 = {s2[i, j]:.4g}',
        f'k_q k_beta = {kqkb:.6g} > (Lambda/m)^2 (1/sigma1 + L_p^2/sigma2) = {best_need:.6g} '
        f'(margin {margin:+.6g}; infimum {sup_need:.6g})',
    )
    return CheckResult('condition36', margin > 0, float(margin), lines)


#: A ZOH loop with a first-order mode of rate lambda diverges when h*lambda > 2; we demand
#: h*lambda <= 1.6 so the fastest sampled mode keeps |z| = |1 - h*lambda| <= 0.6 (well damped).
SAMPLING_LIMIT = 1.6


def attitude_loop_rates(gains: Gains, vehicle: Vehicle) -> np.ndarray:
    """Continuous-time decay rates (1/s) of the linearized attitude loop, per body axis.

    Near Q_tilde = identity: q_tilde' = 1/2 omega_tilde, and (32) with beta = -k_beta q_tilde gives
    J_i omega_tilde' = -(k_q + k_Omega k_beta) q_tilde - (J_i k_beta / 2 + k_Omega) omega_tilde.
    Returns the (3, 2) array of |eigenvalues|.
    """
    rates = []
    for Ji in vehicle.inertia:
        A = np.array(
            [
                [0.0, 0.5],
                [
                    -(gains.k_q + gains.k_Omega * gains.k_beta) / Ji,
                    -(0.5 * Ji * gains.k_beta + gains.k_Omega) / Ji,
                ],
            ]
        )
        rates.append(np.sort(np.abs(np.linalg.eigvals(A).real)))
    return np.array(rates)


#: Angular-velocity sources of the controller: the gyro ('imu') or an estimate from 'pose'.
ANGULAR_VELOCITY_SOURCES = ('imu', 'pose')

#: Gain margin the pose-source rule demands: the same 2 / SAMPLING_LIMIT = 1.25 as the imu rule
#: (a sampled first-order mode with h*lambda = 1.6 tolerates its gain times 2/1.6 before |z| = 1).
SAMPLING_GAIN_MARGIN = 2.0 / SAMPLING_LIMIT


def attitude_loop_discrete(
    gains: Gains,
    vehicle: Vehicle,
    control_rate: float,
    angular_velocity_source: str = 'imu',
    rate_window: int | None = None,
    latency_steps: int = 0,
    scale: float = 1.0,
) -> list:
    """Closed-loop matrices A (one per body axis) of the sampled, linearized attitude loop.

    Per axis, near Q_tilde = identity (as :func:`attitude_loop_rates`): q~' = omega~ / 2,
    J_i omega~' = tau, tau = -K_q q~_m - K_w omega_m, with K_q = k_q + k_Omega k_beta and
    K_w = J_i k_beta / 2 + k_Omega (both multiplied by ``scale``). tau is held over each
    period h = 1/control_rate (exact zero-order-hold discretization). The attitude is measured
    ``latency_steps`` samples late (q~_m = q~_{k-L}); omega_m is the gyro (omega~_k, 'imu') or,
    for 'pose', the least-squares estimator of :mod:`vtol_tracking.core.estimation`:
    omega_m = sum_j c_j 2 q~_{k-L-j} (Phi = 2 q~ near identity).
    State: (omega~_k, q~_k, q~_{k-1}, ..., q~_{k-M}). The loop is stable iff every eigenvalue
    of every A has modulus < 1.
    """
    setup = _loop_setup(control_rate, angular_velocity_source, rate_window, latency_steps)
    return [_axis_loop(gains, Ji, scale, *setup) for Ji in vehicle.inertia]


def _loop_setup(control_rate, angular_velocity_source, rate_window, latency_steps) -> tuple:
    """(h, L, pose, c, M) of :func:`attitude_loop_discrete`, shared by its axes and scales."""
    from .estimation import DEFAULT_WINDOW, lsq_slope_weights

    if angular_velocity_source not in ANGULAR_VELOCITY_SOURCES:
        raise ValueError(
            f'angular_velocity_source: expected one of {ANGULAR_VELOCITY_SOURCES}, '
            f'got {angular_velocity_source!r}'
        )
    h = 1.0 / finite_positive('control_rate', control_rate, 'sampling')
    L = int(latency_steps)
    pose = angular_velocity_source == 'pose'
    c = (
        lsq_slope_weights(DEFAULT_WINDOW if rate_window is None else rate_window, h)
        if pose
        else None
    )
    M = L + (len(c) - 1 if pose else 0)
    return h, L, pose, c, M


def _axis_loop(gains, Ji, scale, h, L, pose, c, M) -> np.ndarray:
    """The closed-loop matrix A of one body axis (inertia Ji) of :func:`attitude_loop_discrete`."""
    Kq = scale * (gains.k_q + gains.k_Omega * gains.k_beta)
    Kw = scale * (0.5 * Ji * gains.k_beta + gains.k_Omega)
    tau = np.zeros(2 + M)  # tau_k as a row on the state
    tau[1 + L] -= Kq
    if pose:
        tau[1 + L : 1 + L + len(c)] -= Kw * 2.0 * c
    else:
        tau[0] -= Kw
    A = np.zeros((2 + M, 2 + M))
    A[0, 0] = 1.0
    A[0] += (h / Ji) * tau  # omega~_{k+1} = omega~_k + h tau / J
    A[1, 0] += 0.5 * h
    A[1, 1] += 1.0
    A[1] += (h * h / (4.0 * Ji)) * tau  # q~_{k+1} = q~_k + h omega~/2 + h^2 tau/(4J)
    for i in range(M):
        A[2 + i, 1 + i] = 1.0  # shift register of past q~
    return A


def _spectral_radius(A) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _memoized(fn):
    """``fn`` (a pure function of hashable, frozen arguments) cached per process; unhashable
    arguments (a duck-typed gains object) are computed each time. The pose-source bisections
    below take ~1 s per Supervisor, and tests and tools build many for the same gains."""
    cached = functools.lru_cache(maxsize=512)(fn)

    @functools.wraps(fn)
    def call(*args, **kwargs):
        try:
            return cached(*args, **kwargs)
        except TypeError as exc:
            if 'unhashable' not in str(exc):
                raise
            return fn(*args, **kwargs)

    call.cache_clear = cached.cache_clear
    return call


def attitude_gain_margins(
    gains: Gains,
    vehicle: Vehicle,
    control_rate: float,
    angular_velocity_source: str = 'imu',
    rate_window: int | None = None,
    latency_steps: int = 0,
    upper: float = 100.0,
) -> np.ndarray:
    """Per-axis gain margin of the sampled attitude loop of :func:`attitude_loop_discrete`.

    The factor by which (K_q, K_w) can grow together before an eigenvalue reaches |z| = 1
    (bisection to 1e-4; ``upper`` if none does below it; 0 if the loop is unstable as it is).
    With the imu source and no latency this is close to 2 / (h lambda_max) for fast modes.
    """
    return np.array(
        _gain_margins(
            gains,
            vehicle,
            control_rate,
            angular_velocity_source,
            rate_window,
            latency_steps,
            upper,
        )
    )


@_memoized
def _gain_margins(
    gains, vehicle, control_rate, angular_velocity_source, rate_window, latency_steps, upper
) -> tuple:
    setup = _loop_setup(control_rate, angular_velocity_source, rate_window, latency_steps)

    def rho(axis, s):  # only the axis asked for: the bisection calls this ~100 times per axis
        return _spectral_radius(_axis_loop(gains, vehicle.inertia[axis], s, *setup))

    out = []
    for axis in range(3):
        same = [j for j in range(axis) if vehicle.inertia[j] == vehicle.inertia[axis]]
        if same:  # the same axis again (roll and pitch, often): the same margin
            out.append(out[same[0]])
            continue
        if rho(axis, 1.0) >= 1.0:
            out.append(0.0)
            continue
        lo, hi = 1.0, 1.02
        while hi < upper and rho(axis, hi) < 1.0:
            lo, hi = hi, hi * 1.02
        if hi >= upper and rho(axis, upper) < 1.0:
            out.append(float(upper))
            continue
        while hi - lo > 1e-4:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if rho(axis, mid) < 1.0 else (lo, mid)
        out.append(lo)
    return tuple(out)


def check_sampling(
    gains: Gains,
    vehicle: Vehicle,
    control_rate: float,
    angular_velocity_source: str = 'imu',
    rate_window: int | None = None,
    pose_latency: float = 0.0,
) -> CheckResult:
    """Warn when the control period h = 1/control_rate is long against the fastest time constant.

    Rule for the imu source: h * lambda_max <= SAMPLING_LIMIT, lambda_max from
    :func:`attitude_loop_rates` (Table 1: lambda_max ~ 749 1/s on the yaw axis, so 500 Hz passes
    and 200 Hz is flagged).

    Rule for the pose source (omega estimated from pose, :mod:`vtol_tracking.core.estimation`,
    least-squares window ``rate_window``, default 4): the sampled attitude loop *with the
    estimator* must keep a gain margin >= SAMPLING_GAIN_MARGIN = 1.25 (the imu rule's margin) on
    every axis, from :func:`attitude_gain_margins`. ``pose_latency`` (s, rounded to whole
    control periods) delays the attitude samples too; it is used by the pose rule only.
    """
    if angular_velocity_source == 'pose':
        return _check_sampling_pose(gains, vehicle, control_rate, rate_window, pose_latency)
    if angular_velocity_source != 'imu':
        raise ValueError(
            f'angular_velocity_source: expected one of {ANGULAR_VELOCITY_SOURCES}, '
            f'got {angular_velocity_source!r}'
        )
    rate = finite_positive('control_rate', control_rate, 'sampling')
    h = 1.0 / rate
    lam_max = float(attitude_loop_rates(gains, vehicle).max())
    ratio = h * lam_max
    min_rate = lam_max / SAMPLING_LIMIT
    ok = ratio <= SAMPLING_LIMIT
    lines = (
        f'fastest attitude-loop rate lambda_max = {lam_max:.1f} 1/s '
        f'(time constant {1e3 / lam_max:.3f} ms)',
        f'control period h = {1e3 * h:.3f} ms: h*lambda_max = {ratio:.3f} '
        f'({"<=" if ok else ">"} {SAMPLING_LIMIT}); needs control_rate >= {min_rate:.0f} Hz',
    )
    return CheckResult('sampling', ok, float(SAMPLING_LIMIT - ratio), lines, warning=True)


def latency_in_periods(latency: float, control_rate: float) -> int:
    """A latency (s) in whole control periods, rounded half up (as core.faults.PoseSensor does)."""
    return int(math.floor(latency * control_rate + 0.5 + 1e-9))


def _check_sampling_pose(gains, vehicle, control_rate, rate_window, pose_latency) -> CheckResult:
    from .estimation import DEFAULT_WINDOW, estimator_delay

    rate = finite_positive('control_rate', control_rate, 'sampling')
    window = DEFAULT_WINDOW if rate_window is None else rate_window
    lat = float(pose_latency)
    require(
        math.isfinite(lat) and lat >= 0.0,
        'sampling.pose_latency',
        f'must be >= 0 s, got {pose_latency!r}',
    )
    h = 1.0 / rate
    L = latency_in_periods(lat, rate)
    gm = attitude_gain_margins(gains, vehicle, rate, 'pose', window, L)
    worst = int(np.argmin(gm))
    ok = bool(gm[worst] >= SAMPLING_GAIN_MARGIN)
    lam_max = float(attitude_loop_rates(gains, vehicle).max())
    delay = estimator_delay(window, h)

    def passes(r):
        return bool(
            np.min(
                attitude_gain_margins(
                    gains,
                    vehicle,
                    r,
                    'pose',
                    window,
                    latency_in_periods(lat, r),
                    upper=2.0 * SAMPLING_GAIN_MARGIN,
                )
            )
            >= SAMPLING_GAIN_MARGIN
        )

    need = ''
    if not ok:  # the lowest rate up to 10x that passes with this window (the delay shrinks with h)
        r_max = 10.0 * rate
        lo, r = rate, rate
        while r <= r_max and not passes(r):
            lo, r = r, r * 1.25
        for _ in range(12 if r <= r_max else 0):  # refine to ~0.01 %
            mid = 0.5 * (lo + r)
            lo, r = (lo, mid) if passes(mid) else (mid, r)
        need = (
            f'; needs control_rate >= {r:.0f} Hz with this window'
            if r <= r_max
            else f'; no control rate up to {r_max:g} Hz passes with this window'
            + (' (the pose latency alone may be too long for these gains)' if L else '')
        )
    axes = ', '.join(f'{g:.4g}' for g in gm)
    lines = (
        f'angular velocity from pose (Theorem 1 assumes it measured): '
        f'least-squares window {window}, delay {1e3 * delay:.3f} ms'
        + (f', pose latency {L} period(s) = {1e3 * L * h:.3f} ms' if L else ''),
        f'fastest attitude-loop rate lambda_max = {lam_max:.1f} 1/s '
        f'(h*lambda_max = {h * lam_max:.3f} at {1e3 * h:.3f} ms)',
        f'gain margin of the sampled loop with the estimator, per axis: {axes} '
        f'({">=" if ok else "<"} {SAMPLING_GAIN_MARGIN:g} on axis {worst + 1})' + need,
    )
    return CheckResult(
        'sampling', ok, float(gm[worst] - SAMPLING_GAIN_MARGIN), lines, warning=True
    )


@_memoized
def sampling_periods(
    gains: Gains,
    vehicle: Vehicle,
    angular_velocity_source: str = 'imu',
    rate_window: int | None = None,
    pose_latency: float = 0.0,
) -> tuple:
    """(certified, divergent) control periods in s: the longest period the sampling check
    passes, and the period beyond which the linearized sampled loop is unstable.

    imu: SAMPLING_LIMIT / lambda_max and 2 / lambda_max. pose: where the smallest gain margin of
    :func:`attitude_gain_margins` with the estimator falls below SAMPLING_GAIN_MARGIN and below
    1, found by bisection in the rate (1 Hz .. 100 kHz). The measured-rate check of the
    supervisor compares the measured pose period with these.
    """
    lam_max = float(attitude_loop_rates(gains, vehicle).max())
    if angular_velocity_source == 'imu':
        return SAMPLING_LIMIT / lam_max, 2.0 / lam_max
    from .estimation import DEFAULT_WINDOW

    window = DEFAULT_WINDOW if rate_window is None else rate_window

    def margin(rate):
        return float(
            np.min(
                attitude_gain_margins(
                    gains,
                    vehicle,
                    rate,
                    'pose',
                    window,
                    latency_in_periods(pose_latency, rate),
                    upper=2.0 * SAMPLING_GAIN_MARGIN,
                )
            )
        )

    def lowest_rate(need):
        lo, hi = 1.0, 1e5
        if margin(hi) < need:
            return hi
        if margin(lo) >= need:
            return lo
        for _ in range(30):  # geometric bisection: ~1e-4 relative
            mid = math.sqrt(lo * hi)
            lo, hi = (lo, mid) if margin(mid) >= need else (mid, hi)
        return hi

    return 1.0 / lowest_rate(SAMPLING_GAIN_MARGIN), 1.0 / lowest_rate(1.0 + 1e-6)


@dataclass(frozen=True)
class Certificate:
    """The three checks together.

    ``ok`` is False if (36) or Assumption 1 fails, or sampling is flagged.
    """

    checks: tuple = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    @property
    def margins(self) -> dict:
        return {c.name: c.margin for c in self.checks}

    @property
    def errors(self) -> list:
        return [c.name for c in self.checks if not c.ok and not c.warning]

    @property
    def warnings(self) -> list:
        return [c.name for c in self.checks if not c.ok and c.warning]

    def text(self) -> str:
        out = []
        titles = {
            'assumption1': 'Assumption 1 (condition (8) holds, (6)-(7) well defined)',
            'condition36': 'Condition (36) (Theorem 1 gain condition)',
            'sampling': 'Sampled-data check (zero-order-hold control)',
        }
        for c in self.checks:
            verdict = 'PASS' if c.ok else ('WARN' if c.warning else 'FAIL')
            out.append(f'[{verdict}] {titles.get(c.name, c.name)}: margin {c.margin:+.4g}')
            out.extend('       ' + ln for ln in c.lines)
        out.append(
            'certificate: '
            + (
                'valid'
                if self.ok
                else 'NOT valid (' + ', '.join(self.errors + self.warnings) + ')'
            )
        )
        return '\n'.join(out)


def certificate(
    gains: Gains,
    vehicle: Vehicle,
    trajectory=None,
    control_rate: float | None = None,
    horizon: float = 200.0,
    dt: float = 0.01,
    delta_d: float | None = None,
    angular_velocity_source: str = 'imu',
    rate_window: int | None = None,
    pose_latency: float = 0.0,
) -> Certificate:
    """Run Assumption 1 (given a trajectory), (36) and the sampling check (given a rate).

    delta_d defaults to the sampled sup ||p_ddot_d|| of the trajectory (0 without one).
    angular_velocity_source, rate_window, pose_latency: passed to :func:`check_sampling`.
    """
    checks = []
    if trajectory is not None:
        checks.append(check_assumption1(gains, vehicle, trajectory, horizon, dt))
        if delta_d is None:
            delta_d = float(
                np.max(np.linalg.norm(_acceleration_samples(trajectory, horizon, dt), axis=1))
            )
    checks.append(check_condition36(gains, vehicle, 0.0 if delta_d is None else delta_d))
    if control_rate is not None:
        checks.append(
            check_sampling(
                gains, vehicle, control_rate, angular_velocity_source, rate_window, pose_latency
            )
        )
    return Certificate(tuple(checks))
