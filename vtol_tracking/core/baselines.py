"""Baselines for the velocity-free law: the geometric SE(3) tracking controller.

Lee, Leok & McClamroch, "Geometric tracking control of a quadrotor UAV on SE(3)", CDC 2010,
in two variants behind the controller's step interface:

* ``full-state``: given the true linear velocity, the upper bound a velocity sensor buys;
* ``differentiated``: velocity from the pose by a backward difference and a first-order
  low-pass filter of time constant ``tau_v``, what a user with motion capture only does.

Frames. Everything is in the paper's frames (world z down, gravity +g e3, thrust along -e3b),
which is Lee's convention too. Lee's R is body -> inertial, which is R(Q)^T here; so Lee's
R e3 (the body z axis in the world) is R(Q)^T e3 and Lee's R^T R_d is R(Q) R_d.

The law (Lee's (12)-(16); b1d = e1, a constant heading, as the paper's Q_d has q_d3 = 0)::

    u     = k_x e_x + k_v e_v + m g e3 - m x_ddot_d        (= -A in Lee's notation)
    b3d   = u / |u|,   b2d = (b3d x b1d) / |b3d x b1d|,   R_d = [b2d x b3d, b2d, b3d]
    f     = u . R e3
    e_R   = 1/2 (R_d^T R - R^T R_d)^v,   e_Omega = Omega - R^T R_d Omega_d
    M     = -k_R e_R - k_Omega e_Omega + Omega x J Omega
            - J (hat(Omega) R^T R_d Omega_d - R^T R_d Omega_d_dot)

Omega_d and Omega_d_dot are exact, in closed form: hat(Omega_d) = R_d^T R_d_dot and
Omega_d_dot = (R_d^T R_d_ddot)^v (its antisymmetric part), where R_d_dot and R_d_ddot follow
from u_dot and u_ddot. Those need e_v_dot and e_v_ddot, which come from the model (1) with
the current command and the measured attitude and gyro: v_dot = g e3 - (f/m) R e3 and
d/dt (R e3) = R (Omega x e3); the reference's jerk and snap enter as m x_d^(3), m x_d^(4).
Nothing is differentiated numerically, except the velocity of the ``differentiated`` variant.

The law is written once, over many runs (runs on the last axis, as
:mod:`vtol_tracking.core.batch`); :class:`GeometricController` is that code for one run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .batch import BatchOutput, _cols
from .controller import ControlOutput, Diagnostics
from .gains import Gains, Vehicle
from .rotation import (
    cross_many,
    dot_many,
    from_rotation_many,
    inverse_many,
    matmul_many,
    matvec_many,
    multiply_many,
    rotation_many,
    transpose_many,
)
from .validate import vec3 as _vec3

VARIANTS = ('full-state', 'differentiated')
#: Damping ratio of the matched translational loop: the usual well-damped second-order choice.
ZETA = 1.0 / math.sqrt(2.0)
#: Default low-pass time constant of the differentiated variant, s (see DEFAULT_TAU_V_WHY).
DEFAULT_TAU_V = 0.05
DEFAULT_TAU_V_WHY = (
    'tau_v = 0.05 s: cut-off 20 rad/s, 15x the matched translational bandwidth (1.33 rad/s), '
    'so the filter adds under 4 deg of phase lag there while cutting differentiated noise'
)


def _positive(name: str, value) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f'baseline.{name}: must be a finite number > 0, got {value!r}')
    return v


@dataclass(frozen=True)
class GeometricGains:
    """Gains of the geometric controller (Lee et al. 2010), per body axis where J is.

    k_x : N/m, position;  k_v : N s/m, velocity;  k_R : (3,) N m/rad, attitude (body axes);
    k_Omega : (3,) N m s/rad, body rate;  tau_v : s, low-pass time constant of the
    differentiated variant (0 = the bare backward difference).
    """

    k_x: float
    k_v: float
    k_R: tuple
    k_Omega: tuple
    tau_v: float = DEFAULT_TAU_V

    def __post_init__(self):
        object.__setattr__(self, 'k_x', _positive('k_x', self.k_x))
        object.__setattr__(self, 'k_v', _positive('k_v', self.k_v))
        object.__setattr__(self, 'k_R', _vec3('k_R', self.k_R, 'baseline', positive=True))
        object.__setattr__(
            self, 'k_Omega', _vec3('k_Omega', self.k_Omega, 'baseline', positive=True)
        )
        tv = float(self.tau_v)
        if not (math.isfinite(tv) and tv >= 0.0):
            raise ValueError(f'baseline.tau_v: must be >= 0 s, got {self.tau_v!r}')
        object.__setattr__(self, 'tau_v', tv)

    @classmethod
    def matched(
        cls, gains: Gains, vehicle: Vehicle, zeta: float = ZETA, tau_v: float = DEFAULT_TAU_V
    ) -> 'GeometricGains':
        """Gains whose linearization matches the velocity-free law's (``gains``).

        Attitude: identical linearization. Near Q~ = identity, e_R = 2 q~ and e_Omega = w~,
        and the velocity-free loop obeys J_i w~' = -(k_q + k_Omega k_beta) q~ -
        (J_i k_beta / 2 + k_Omega) w~ (gains.attitude_loop_rates). So
        k_R,i = (k_q + k_Omega k_beta) / 2 and k_Omega,i = J_i k_beta / 2 + k_Omega.

        Position: the same closed-loop -3 dB bandwidth (:func:`translational_bandwidth`)
        for m e'' = -k_x e - k_v e' with damping ratio ``zeta``.
        """
        J = np.asarray(vehicle.inertia, dtype=float)
        k_R = 0.5 * (gains.k_q + gains.k_Omega * gains.k_beta) * np.ones(3)
        k_Om = 0.5 * J * gains.k_beta + gains.k_Omega
        wn = translational_bandwidth(gains) / _second_order_bandwidth(zeta)
        m = vehicle.mass
        return cls(m * wn * wn, 2.0 * zeta * wn * m, tuple(k_R), tuple(k_Om), tau_v)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _bandwidth(num: np.polynomial.Polynomial, den: np.polynomial.Polynomial) -> float:
    """First frequency (rad/s) where |num/den (j w)| falls below 1/sqrt(2) (bisection)."""
    mag = lambda w: abs(num(1j * w) / den(1j * w))  # noqa: E731
    lo, hi = 1e-6, 1e-3
    while mag(hi) >= 1.0 / math.sqrt(2.0):
        lo, hi = hi, hi * 1.5
        if hi > 1e6:
            raise ValueError('closed loop has no -3 dB bandwidth below 1e6 rad/s')
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mag(mid) >= 1.0 / math.sqrt(2.0) else (lo, mid)
    return 0.5 * (lo + hi)


def translational_bandwidth(gains: Gains) -> float:
    """-3 dB bandwidth (rad/s) of the velocity-free law's linearized position loop, per axis.

    With attitude converged and tanh linearized, (21)-(22), (34) give e'' = -k_theta1 theta
    - k_theta2 theta', theta'' = -k_theta1 theta - k_theta2 theta' + k_p xi + k_d (xi - psi),
    psi' = lambda (xi - psi), xi = e - theta: the loop gain from e to the commanded
    acceleration is L(s) = (k_theta1 + k_theta2 s) Theta(s)/E(s) / s^2 with
    Theta/E = ((k_p + k_d) s + k_p lambda) / ((s^2 + k_theta2 s + k_theta1 + k_p + k_d)(s + lambda)
    - k_d lambda). Returns the bandwidth of L / (1 + L). Table 1: 1.33 rad/s.
    """
    P = np.polynomial.Polynomial
    s = P([0.0, 1.0])
    k1, k2, kp, kd, lam = gains.k_theta1, gains.k_theta2, gains.k_p, gains.k_d, gains.lam
    th_num = (kp + kd) * s + kp * lam
    th_den = (s * s + k2 * s + k1 + kp + kd) * (s + lam) - kd * lam
    L_num, L_den = (k1 + k2 * s) * th_num, th_den * s * s
    return _bandwidth(L_num, L_den + L_num)


def _second_order_bandwidth(zeta: float) -> float:
    """-3 dB bandwidth of (2 zeta s + 1) / (s^2 + 2 zeta s + 1) (natural frequency 1)."""
    P = np.polynomial.Polynomial
    return _bandwidth(P([1.0, 2.0 * zeta]), P([1.0, 2.0 * zeta, 1.0]))


# --- the law over runs (runs on the last axis) ---------------------------------------------------
def _unit(u, ud, udd):
    """b = u/|u| and its first two time derivatives, per run ((3, N) each)."""
    n = np.sqrt(dot_many(u, u))
    b = u / n
    nd = dot_many(b, ud)  # |u|'
    bd = (ud - b * nd) / n
    bdd = (udd - b * (dot_many(b, udd) + dot_many(bd, ud)) - 2.0 * bd * nd) / n
    return b, bd, bdd


def _vee_asym(Bl, Br):
    """vee of the antisymmetric part of [Bl]^T [Br] for column triples (b_i . b'_j)."""
    (l1, l2, l3), (r1, r2, r3) = Bl, Br
    return 0.5 * np.array(
        (
            dot_many(l3, r2) - dot_many(l2, r3),
            dot_many(l1, r3) - dot_many(l3, r1),
            dot_many(l2, r1) - dot_many(l1, r2),
        )
    )


_E1 = np.array([1.0, 0.0, 0.0]).reshape(3, 1)
_E3 = np.array([0.0, 0.0, 1.0]).reshape(3, 1)


def geometric_law(gg: GeometricGains, vehicle: Vehicle, p, v, Q, omega, p_d, v_d, a_d, j_d, s_d):
    """One evaluation of the geometric SE(3) law for N runs (paper frames, runs last).

    p (3, N) m, v (3, N) m/s (true or estimated), Q (4, N), omega (3, N) rad/s body; the
    reference p_d .. s_d (3, N) or (3, 1). Returns a BatchOutput (x_dot is None; ok is False
    where the law is singular: |u| = 0 or b3d parallel to b1d).
    """
    m, g = vehicle.mass, vehicle.gravity
    J = np.asarray(vehicle.inertia, dtype=float).reshape(3, 1)
    k_R = np.asarray(gg.k_R, dtype=float).reshape(3, 1)
    k_Om = np.asarray(gg.k_Omega, dtype=float).reshape(3, 1)

    e_x = p - p_d
    e_v = v - v_d
    u = gg.k_x * e_x + gg.k_v * e_v + m * g * _E3 - m * a_d  # -A, Lee (12)
    R_Q = rotation_many(Q)  # inertial -> body; Lee's R = R_Q^T
    b3 = R_Q[2]  # Lee's R e3 = R(Q)^T e3: the body z axis in the world
    f = dot_many(u, b3)  # Lee (15)
    # derivatives of u from the model (1): v' = g e3 - (f/m) R e3, (R e3)' = R (Omega x e3)
    e_v_dot = g * _E3 - (f / m) * b3 - a_d
    u_dot = gg.k_x * e_v + gg.k_v * e_v_dot - m * j_d
    b3_dot = matvec_many(transpose_many(R_Q), cross_many(omega, _E3))
    f_dot = dot_many(u_dot, b3) + dot_many(u, b3_dot)
    e_v_ddot = -(f_dot * b3 + f * b3_dot) / m - j_d
    u_ddot = gg.k_x * e_v_dot + gg.k_v * e_v_ddot - m * s_d

    b3d, b3d_dot, b3d_ddot = _unit(u, u_dot, u_ddot)  # Lee (13)
    c = cross_many(b3d, _E1)
    b2d, b2d_dot, b2d_ddot = _unit(c, cross_many(b3d_dot, _E1), cross_many(b3d_ddot, _E1))
    b1c = cross_many(b2d, b3d)
    b1c_dot = cross_many(b2d_dot, b3d) + cross_many(b2d, b3d_dot)
    b1c_ddot = (
        cross_many(b2d_ddot, b3d) + 2.0 * cross_many(b2d_dot, b3d_dot) + cross_many(b2d, b3d_ddot)
    )
    cols, cols_dot = (b1c, b2d, b3d), (b1c_dot, b2d_dot, b3d_dot)
    Omega_d = _vee_asym(cols, cols_dot)  # hat(Omega_d) = R_d^T R_d'
    Omega_d_dot = _vee_asym(cols, (b1c_ddot, b2d_ddot, b3d_ddot))  # (R_d^T R_d'')^v
    R_d = np.stack(cols, axis=1)  # Lee's R_d (body_d -> inertial), columns b1c, b2d, b3d

    P, e_R, e_Om = attitude_errors(R_Q, R_d, omega, Omega_d)
    P_Om_d = omega - e_Om
    M = (
        -k_R * e_R
        - k_Om * e_Om
        + cross_many(omega, J * omega)
        - J * (cross_many(omega, P_Om_d) - matvec_many(P, Omega_d_dot))
    )  # Lee (16)

    nu = np.sqrt(dot_many(u, u))
    ok = (nu > 1e-9) & (np.sqrt(dot_many(c, c)) > 1e-9) & np.isfinite(f)
    Q_d = from_rotation_many(transpose_many(R_d))  # R(Q_d) = R_d^T
    Q_tilde = multiply_many(inverse_many(Q_d), Q)  # (11): R(Q~) = R(Q) R(Q_d)^T = P
    F = g * _E3 - u / m  # the commanded acceleration, as F of (5)
    v_used = np.broadcast_to(v, e_x.shape)
    aux = {'e_R': e_R, 'e_Omega': e_Om, 'Omega_d_dot': Omega_d_dot, 'R_d': R_d}
    return BatchOutput(f, M, ok, None, e_x, Q_d, Omega_d, Q_tilde, v_used, F, e_Om, aux)


def attitude_errors(R_Q, R_d, omega, Omega_d):
    """Lee's (10)-(11) per run: (R^T R_d, e_R, e_Omega) with Lee's R = R_Q^T.

    R_Q (3, 3, N) R(Q) inertial -> body; R_d (3, 3, N) Lee's desired attitude (body_d ->
    inertial); omega, Omega_d (3, N) rad/s. e_R = 1/2 (R_d^T R - R^T R_d)^v (rad, ~ the
    rotation vector for small errors), e_Omega = Omega - R^T R_d Omega_d (rad/s).
    """
    P = matmul_many(R_Q, R_d)  # Lee's R^T R_d = R(Q) R_d = R(Q~)
    e_R = 0.5 * np.array((P[1, 2] - P[2, 1], P[2, 0] - P[0, 2], P[0, 1] - P[1, 0]))  # (10)
    e_Om = omega - matvec_many(P, Omega_d)  # (11)
    return P, e_R, e_Om


class BatchGeometric:
    """The geometric controller for N runs, with the step interface of batch.BatchVelocityFree.

    variant 'full-state': ``step_cols(t, p, Q, omega, ref, v=...)`` takes the true velocity
    (the loop passes it because ``needs_velocity`` is True). variant 'differentiated':
    v = backward difference of p over the measured interval, low-passed,
    v_f += dt / (tau_v + dt) (v_raw - v_f), from v_f = 0 at the first sample.
    """

    def __init__(self, gains: GeometricGains, vehicle: Vehicle, n: int, variant: str):
        if variant not in VARIANTS:
            raise ValueError(f'baseline variant: expected one of {VARIANTS}, got {variant!r}')
        self.gains, self.vehicle, self.n, self.variant = gains, vehicle, int(n), variant
        self.needs_velocity = variant == 'full-state'
        self._t_prev = None
        self._p_prev = None
        self.v_f = np.zeros((3, self.n))

    def step_cols(self, t: float, p, Q, omega, ref, v=None) -> BatchOutput:
        """One step on (k, N) arrays; ref = (p_d, v_d, a_d, j_d, s_d); v (3, N) for full-state."""
        t = float(t)
        if self._t_prev is not None and not t >= self._t_prev:
            raise ValueError(f'sample time {t} is before the previous sample {self._t_prev}')
        if self.needs_velocity:
            if v is None:
                raise ValueError('the full-state baseline needs the true velocity: step(..., v=)')
            v_used = v
        else:
            if self._t_prev is not None and t > self._t_prev:
                dt = t - self._t_prev
                v_raw = (p - self._p_prev) / dt
                self.v_f = self.v_f + (dt / (self.gains.tau_v + dt)) * (v_raw - self.v_f)
            self._p_prev = np.array(p, dtype=float)
            v_used = self.v_f
        self._t_prev = t
        return geometric_law(self.gains, self.vehicle, p, v_used, Q, omega, *ref)


_NAN3 = (math.nan,) * 3


class GeometricController:
    """The geometric SE(3) controller for one run, with VelocityFreeController's interface.

    ``step(t, p, Q, omega, ref, v=None) -> ControlOutput``: t s; p (3,) m, Q (4,) (q, eta),
    omega (3,) rad/s body, all paper frames; ref a Reference (p, v, a, j, s) in the paper
    world; v (3,) m/s, the true velocity, required by the 'full-state' variant (the offline
    simulator passes it when ``needs_velocity`` is True) and ignored by 'differentiated'.
    The Diagnostics carry e, F (commanded acceleration), thrust, Q_d, omega_d (Omega_d),
    Q_tilde, omega_tilde (e_Omega) and v_hat (the velocity used); the velocity-free law's own
    fields (beta, Omega, theta, ...) are nan.
    """

    def __init__(
        self, gains: GeometricGains, vehicle: Vehicle | None = None, variant: str = 'full-state'
    ):
        self.vehicle = vehicle or Vehicle()
        self._b = BatchGeometric(gains, self.vehicle, 1, variant)
        self.gains, self.variant = gains, variant
        self.needs_velocity = self._b.needs_velocity

    def step(self, t: float, p, Q, omega, ref, v=None) -> ControlOutput:
        Qn = np.asarray(Q, dtype=float).reshape(4, 1)
        n = float(np.sqrt(dot_many(Qn, Qn))[0])
        if not (n > 1e-9 and math.isfinite(n)):
            raise ValueError(f'attitude quaternion {list(Q)} is not a valid rotation (norm {n})')
        r = tuple(_cols(x) for x in (ref.p, ref.v, ref.a, ref.j, ref.s))
        out = self._b.step_cols(
            t, _cols(p), Qn / n, _cols(omega), r, v=None if v is None else _cols(v)
        )
        if not out.ok[0]:
            raise ValueError(
                'geometric law singular: desired thrust direction |u| = 0 or b3d || b1d'
            )
        col = lambda a: tuple(a[:, 0].tolist())  # noqa: E731
        diag = Diagnostics(
            col(out.e),
            col(out.F),
            float(out.thrust[0]),
            col(out.Q_d),
            col(out.omega_d),
            col(out.Q_tilde),
            col(out.omega_tilde),
            _NAN3,
            _NAN3,
            _NAN3,
            _NAN3,
            _NAN3,
            _NAN3,
            _NAN3,
            _NAN3,
            col(out.v_hat),
            _NAN3,
            (_NAN3, _NAN3, _NAN3),
            _NAN3,
        )
        return ControlOutput(float(out.thrust[0]), col(out.tau), diag)


class DifferentiatedGeometric:
    """The 'differentiated' geometric controller with the law interface the supervisor drives
    (:class:`vtol_tracking.core.supervisor.Supervisor`), for ``controller_type: geometric``.

    gains : the velocity-free law's Gains; the geometric gains are
        :meth:`GeometricGains.matched` to them (the same attitude linearization, hence the same
        sampled-data certificate periods), and follow :meth:`set_gains`.
    It takes no velocity: it differentiates the pose (backward difference, low-pass ``tau_v``).
    A gap longer than ``max_dt`` (set by the supervisor) and :meth:`reinitialize` restart the
    differentiation (the filtered velocity starts from the reference's).
    """

    needs_velocity = False

    def __init__(self, gains: Gains, vehicle: Vehicle | None = None, tau_v: float = DEFAULT_TAU_V):
        self.vehicle = vehicle or Vehicle()
        self.tau_v = tau_v
        self.max_dt = None
        self.gaps = 0
        self.set_gains(gains)

    def set_gains(self, gains: Gains) -> None:
        self.gains = gains
        gg = GeometricGains.matched(gains, self.vehicle, tau_v=self.tau_v)
        self._c = GeometricController(gg, self.vehicle, 'differentiated')

    @property
    def t_prev(self):
        return self._c._b._t_prev

    def reset(self) -> None:
        self.set_gains(self.gains)

    def reinitialize(self, t: float, p, ref) -> None:
        """Restart from the current pose: the velocity filter starts at the reference velocity."""
        self.set_gains(self.gains)
        b = self._c._b
        b._t_prev, b._p_prev = float(t), np.asarray(p, dtype=float).reshape(3, 1)
        b.v_f = np.asarray(ref.v, dtype=float).reshape(3, 1).copy()

    def step(self, t: float, p, Q, omega, ref, v=None) -> ControlOutput:
        b = self._c._b
        if self.max_dt is not None and b._t_prev is not None and t - b._t_prev > self.max_dt:
            self.gaps += 1  # a stale difference across a gap: restart it from here
            b._t_prev, b._p_prev = float(t), np.asarray(p, dtype=float).reshape(3, 1)
        return self._c.step(t, p, Q, omega, ref)
