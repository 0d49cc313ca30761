"""The law and the plant over many runs at once: the third form of Theorem 1's law.

:func:`law` is :func:`vtol_tracking.core.controller.law_reference` line by line, with every
quantity carrying one more axis for the runs: one numpy call per operation for all runs.
:class:`BatchPlant` is :class:`vtol_tracking.core.plant.RigidBodyPlant` ((1), RK4,
quaternion renormalization, actuator limits) over the same runs. :func:`run` closes the loop
exactly as :func:`vtol_tracking.core.simulate.simulate` does (zero-order hold, states by
forward Euler over the measured interval, RK4 sub-steps).

Layout. Public arrays are (runs, 3) and (runs, 4), as a user holds them. Inside, runs lie on
the last axis, (3, N) (see the ``*_many`` functions of :mod:`vtol_tracking.core.rotation`),
so one component of all runs is a contiguous row: on 3-vectors numpy is call-bound, and this
keeps each call one pass over contiguous memory.

Determinism. Every operation is elementwise or a fixed-order sum, so a run's numbers do not
depend on how many runs share the batch, or where it sits: splitting a study across workers
or shards gives the same bits. ``test/core/test_batch.py`` pins :func:`law` and
:class:`BatchPlant` to ``law_reference`` and ``RigidBodyPlant`` run by run, to 1e-10.

Runs that fail (non-finite state, condition (8) broken) are masked: they keep computing on
harmless numbers, their results are not used, and ``diverged_at`` records when they failed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .gains import Gains, Vehicle
from .plant import PlantParams
from .rotation import (
    body_z_scalar,
    cross_many,
    dot_many,
    inverse_many,
    kinematics_many,
    matmul_many,
    matTvec_many,
    matvec_many,
    multiply_many,
    rotation_many,
)
from .simulate import DIVERGENCE_LIMIT

#: Names and order of the 15 controller states (ControllerState.as_vector).
STATE_SLICES = {
    'theta': slice(0, 3),
    'theta_dot': slice(3, 6),
    'psi': slice(6, 9),
    'xi_hat': slice(9, 12),
    'upsilon': slice(12, 15),
}


def _cols(x, n: int | None = None) -> np.ndarray:
    """(runs, k) or (k,) -> (k, runs) or (k, 1), float, contiguous rows."""
    a = np.asarray(x, dtype=float)
    return np.ascontiguousarray(a.T) if a.ndim == 2 else a.reshape(-1, 1)


# --- Lemma 1 and the Appendix, per run -----------------------------------------------------------
def extract_thrust_attitude(F, mass: float, g: float):
    """T (N, (6)), Q_d ((7), (4, N)) and ok (N,) for F (3, N) m/s^2.

    ok is False where F violates (8); there T and Q_d are computed from a harmless F.
    """
    mu1, mu2, mu3 = F[0], F[1], F[2]
    gm = g - mu3
    gamma1 = np.sqrt(mu1 * mu1 + mu2 * mu2 + gm * gm)  # T/m, (6)
    arg = 0.5 + 0.5 * gm / gamma1  # callers run under np.errstate(all='ignore')
    ok = (gamma1 > 1e-12) & (arg > 1e-15)
    if not ok.all():
        gamma1, arg = np.where(ok, gamma1, 1.0), np.where(ok, arg, 1.0)
    T = mass * gamma1  # (6)
    eta_d = np.sqrt(arg)  # (7)
    c = mass / (2.0 * T * eta_d)
    Q_d = np.empty((4,) + c.shape)
    Q_d[0], Q_d[1], Q_d[2], Q_d[3] = c * mu2, -c * mu1, 0.0, eta_d  # (7)
    return T, Q_d, ok


def _N_matrix(mu1, mu2, g1, g2) -> np.ndarray:
    z = np.zeros_like(g1)
    return np.array(
        (
            (-mu1 * mu2, -mu2 * mu2 + g1 * g2, mu2 * g2),
            (mu1 * mu1 - g1 * g2, mu1 * mu2, -mu1 * g2),
            (mu2 * g1, -mu1 * g1, z),
        )
    )


def Xi(F, g: float) -> np.ndarray:
    """Xi(F) of (10) per run: (3, N) -> (3, 3, N); omega_d = Xi(F) F_dot (9)."""
    mu1, mu2, mu3 = F[0], F[1], F[2]
    g1 = np.sqrt(mu1 * mu1 + mu2 * mu2 + (g - mu3) ** 2)
    g2 = g1 + g - mu3
    return _N_matrix(mu1, mu2, g1, g2) / (g1 * g1 * g2)


def Xi_dot(F, F_dot, g: float) -> np.ndarray:
    """d/dt Xi(F) along F_dot per run (derivation §3.6), (3, 3, N)."""
    mu1, mu2, mu3 = F[0], F[1], F[2]
    d1, d2, d3 = F_dot[0], F_dot[1], F_dot[2]
    g1 = np.sqrt(mu1 * mu1 + mu2 * mu2 + (g - mu3) ** 2)
    g2 = g1 + g - mu3
    g1d = (mu1 * d1 + mu2 * d2 - (g - mu3) * d3) / g1
    g2d = g1d - d3
    N = _N_matrix(mu1, mu2, g1, g2)
    z = np.zeros_like(g1)
    Nd = np.array(
        (
            (-(d1 * mu2 + mu1 * d2), -2 * mu2 * d2 + g1d * g2 + g1 * g2d, d2 * g2 + mu2 * g2d),
            (2 * mu1 * d1 - g1d * g2 - g1 * g2d, d1 * mu2 + mu1 * d2, -d1 * g2 - mu1 * g2d),
            (d2 * g1 + mu2 * g1d, -d1 * g1 - mu1 * g1d, z),
        )
    )
    den = g1 * g1 * g2
    return Nd / den - N * ((2.0 * g1d / g1 + g2d / g2) / den)


def Xi_dot_times(F, F_dot, v, g: float) -> np.ndarray:
    """Xi_dot(F, F_dot) v per run, without forming the matrix (the first term of (A.2)).

    With a = mu1 v1 + mu2 v2 - gamma2 v3 and G = gamma1 gamma2, N(F) v = (-mu2 a + G v2,
    mu1 a - G v1, gamma1 (mu2 v1 - mu1 v2)); Xi = N / den, den = gamma1^2 gamma2, so
    Xi_dot v = (N_dot v - N v (2 gamma1'/gamma1 + gamma2'/gamma2)) / den.
    """
    mu1, mu2, mu3 = F[0], F[1], F[2]
    d1, d2, d3 = F_dot[0], F_dot[1], F_dot[2]
    v1, v2, v3 = v[0], v[1], v[2]
    gm = g - mu3
    g1 = np.sqrt(mu1 * mu1 + mu2 * mu2 + gm * gm)
    g2 = g1 + gm
    g1d = (mu1 * d1 + mu2 * d2 - gm * d3) / g1
    g2d = g1d - d3
    G, Gd = g1 * g2, g1d * g2 + g1 * g2d
    a = mu1 * v1 + mu2 * v2 - g2 * v3
    ad = d1 * v1 + d2 * v2 - g2d * v3
    w = mu2 * v1 - mu1 * v2
    wd = d2 * v1 - d1 * v2
    k = 2.0 * g1d / g1 + g2d / g2
    out = np.empty((3,) + np.shape(a))
    out[0] = (-d2 * a - mu2 * ad + Gd * v2) - k * (-mu2 * a + G * v2)
    out[1] = (d1 * a + mu1 * ad - Gd * v1) - k * (mu1 * a - G * v1)
    out[2] = (g1d * w + g1 * wd) - k * (g1 * w)
    return out / (g1 * g1 * g2)


def q_bar(Q_tilde) -> np.ndarray:
    """q_bar = (q~2, -q~1, -eta~) of (14), (3, N)."""
    return np.array((Q_tilde[1], -Q_tilde[0], -Q_tilde[3]))


# --- the law, per run ----------------------------------------------------------------------------
@dataclass
class BatchOutput:
    """One step of the law for N runs (paper frames; runs on the last axis).

    thrust (N,) N; tau (3, N) N m body; ok (N,) False where condition (8) broke;
    x_dot (15, N) the controller-state derivative; and the diagnostics the studies read:
    e (3, N) m, Q_d (4, N), omega_d (3, N) rad/s, Q_tilde (4, N), v_hat (3, N) m/s,
    F (3, N) m/s^2, omega_tilde (3, N) rad/s; aux: law-specific extras (dict) or None.
    """

    thrust: np.ndarray
    tau: np.ndarray
    ok: np.ndarray
    x_dot: np.ndarray
    e: np.ndarray
    Q_d: np.ndarray
    omega_d: np.ndarray
    Q_tilde: np.ndarray
    v_hat: np.ndarray
    F: np.ndarray
    omega_tilde: np.ndarray | None = None
    aux: dict | None = None


def _law(G: Gains, vehicle: Vehicle, x, p, Q, omega, p_d, p_dot_d, p_ddot_d, p3_d, p4_d):
    """law_reference over runs: every argument (k, N) or (k, 1); returns a BatchOutput.

    Three rewrites against law_reference, all exact identities, to save numpy calls:
    tanh and h(.) are taken once over (theta, theta_dot); R(Q~) is formed from Q~ (as
    _fastlaw does); beta_dot gathers its q_bar x (.) terms into one cross product.
    """
    m, g = vehicle.mass, vehicle.gravity
    J = np.asarray(vehicle.inertia, dtype=float).reshape(3, 1)
    k1, k2, kp, kd = G.k_theta1, G.k_theta2, G.k_p, G.k_d
    theta, theta_dot, psi = x[0:3], x[3:6], x[6:9]
    xi_hat, upsilon = x[9:12], x[12:15]

    e = p - p_d  # (2)
    xi = e - theta  # (15)
    tanh_both = np.tanh(x[0:6])  # tanh(theta), tanh(theta_dot)
    h_both = 1.0 - tanh_both * tanh_both  # h(.) diagonals (Appendix)
    tanh_th, tanh_thd, h_th, h_thd = tanh_both[0:3], tanh_both[3:6], h_both[0:3], h_both[3:6]
    sat = -k1 * tanh_th - k2 * tanh_thd
    theta_ddot = sat + kp * xi + kd * (xi - psi)  # (22)
    F = p_ddot_d + sat  # (21)
    T, Q_d, ok = extract_thrust_attitude(F, m, g)  # (6)-(7)
    h_th_theta_dot = h_th * theta_dot
    h_thd_theta_ddot = h_thd * theta_ddot
    F_dot = p3_d - k1 * h_th_theta_dot - k2 * h_thd_theta_ddot  # (A.1)
    Xi_F = Xi(F, g)
    omega_d = matvec_many(Xi_F, F_dot)  # (9)

    Q_tilde = multiply_many(inverse_many(Q_d), Q)  # (11)
    q_t = Q_tilde[:3]
    R_Q = rotation_many(Q)
    R_t = rotation_many(Q_tilde)  # R(Q~) = R(Q) R(Q_d)^T
    R_t_omega_d = matvec_many(R_t, omega_d)
    omega_tilde = omega - R_t_omega_d  # (13)
    qb = q_bar(Q_tilde)
    f = 2.0 * matTvec_many(R_Q, cross_many(qb, q_t))  # (14)

    xi_tilde = xi_hat - xi  # (28)
    z_hat = upsilon - G.L_p * xi_tilde  # (28)
    u = matvec_many(R_Q, upsilon)  # R(Q) upsilon
    qb_x_u = cross_many(qb, u)
    c = 2.0 / (G.k_q * m)
    beta = -G.k_beta * q_t - (c * T) * qb_x_u  # (35); S(a)^T b = -(a x b)
    Omega = omega_tilde - beta  # (26)

    # (25), (A.2)-(A.3): omega_d_dot = Psi1 - Psi2 z, with z the only velocity term.
    psi_dot = G.lam * (xi - psi)  # (34)
    theta_dddot_0 = -k1 * h_th_theta_dot - k2 * h_thd_theta_ddot - kd * psi_dot
    hbar_th = -2.0 * theta_dot * h_th * tanh_th  # h_bar(theta, theta_dot) diagonal
    hbar_thd = -2.0 * theta_ddot * h_thd * tanh_thd  # h_bar(theta_dot, theta_ddot) diagonal
    F_ddot_0 = (
        p4_d
        - k1 * (hbar_th * theta_dot + h_th * theta_ddot)
        - k2 * (hbar_thd * theta_ddot + h_thd * theta_dddot_0)
    )
    Psi1 = Xi_dot_times(F, F_dot, F_dot, g) + matvec_many(Xi_F, F_ddot_0)  # (A.2)
    Psi2 = (k2 * (kp + kd)) * Xi_F * h_thd[None]  # (A.3): Xi_F @ diag(h)

    # (27); S(w~) R~ w_d = w~ x (R~ w_d);  omega x J omega and omega x u (for R_Q_dot) together
    w_x = cross_many(omega[:, None], np.stack((J * omega, u), axis=1))
    H = w_x[:, 0] - J * cross_many(omega_tilde, R_t_omega_d) + J * matvec_many(R_t, Psi1)
    Gamma = J[:, None] * matmul_many(R_t, Psi2)  # (27)
    Phi = F - theta_ddot - p_ddot_d - (T / m) * f  # (28): Phi = z_dot
    upsilon_dot = Phi + matTvec_many(Gamma, Omega) - G.L_v**2 * xi_tilde  # (28)

    # beta_dot: (35) differentiated; every factor is known without velocity (derivation §3.7).
    Q_t_dot = kinematics_many(Q_tilde, omega_tilde)  # (12)
    q_t_dot, eta_t_dot = Q_t_dot[:3], Q_t_dot[3]
    qb_dot = np.array((q_t_dot[1], -q_t_dot[0], -eta_t_dot))
    R_Q_dot_upsilon = -w_x[:, 1]  # R_Q_dot = -S(omega) R_Q
    T_dot = m * (F[0] * F_dot[0] + F[1] * F_dot[1] - (g - F[2]) * F_dot[2]) / (T / m)
    # c [T_dot qb x u + T qb_dot x u + T qb x (R_Q_dot upsilon) + T qb x (R_Q upsilon_dot)]
    beta_dot = -G.k_beta * q_t_dot - c * (
        T_dot * qb_x_u
        + T * cross_many(qb_dot, u)
        + T * cross_many(qb, R_Q_dot_upsilon + matvec_many(R_Q, upsilon_dot))
    )

    tau = (
        H
        + J * beta_dot
        - G.k_q * q_t
        - G.k_Omega * Omega
        - matvec_many(Gamma, z_hat + G.L_v * xi_tilde)
    )  # (32)

    v_hat = z_hat + theta_dot + p_dot_d
    x_dot = np.concatenate((theta_dot, theta_ddot, psi_dot, z_hat, upsilon_dot))
    return BatchOutput(T, tau, ok, x_dot, e, Q_d, omega_d, Q_tilde, v_hat, F, omega_tilde)


def law(gains: Gains, vehicle: Vehicle, x, p, Q, omega, p_d, p_dot_d, p_ddot_d, p3_d, p4_d):
    """Theorem 1's law for N runs at once (paper frames), as law_reference for one.

    Parameters
    ----------
    gains, vehicle : Gains, Vehicle
    x : (N, 15) controller states (ControllerState.as_vector order)
    p : (N, 3) m, paper world;  Q : (N, 4) (q, eta), unit;  omega : (N, 3) rad/s, paper body
    p_d, p_dot_d, p_ddot_d, p3_d, p4_d : (N, 3) or (3,) reference and its derivatives

    Returns
    -------
    thrust (N,) N, tau (N, 3) N m body, x_dot (N, 15), ok (N,) (False: condition (8) broke)
    """
    out = _law(
        gains,
        vehicle,
        *(_cols(a) for a in (x, p, Q, omega)),
        *(_cols(a) for a in (p_d, p_dot_d, p_ddot_d, p3_d, p4_d)),
    )
    return out.thrust, out.tau.T, out.x_dot.T, out.ok


def first_sign_negative(Q) -> np.ndarray:
    """Per run (Q (4, N)): True when Q is negated to start on eta > 0 (ties: first nonzero > 0).

    The vectorized :func:`vtol_tracking.core.controller._first_sign_negative`.
    """
    out = np.zeros(Q.shape[1], dtype=bool)
    decided = np.zeros(Q.shape[1], dtype=bool)
    for c in (Q[3], Q[0], Q[1], Q[2]):
        now = ~decided & (c != 0.0)
        out |= now & (c < 0.0)
        decided |= now
    return out


class BatchVelocityFree:
    """VelocityFreeController for N runs: the 15 states per run, stepped on pose samples.

    Same contract as :class:`vtol_tracking.core.controller.VelocityFreeController`: ``step``
    first integrates the states over t - t_prev by forward Euler (derivatives held from the
    previous sample), then evaluates the law; each Q is taken in the hemisphere of the run's
    previous sample (the first with eta >= 0), so commands are the same for Q and -Q.

    Parameters
    ----------
    gains, vehicle : Gains, Vehicle (shared by all runs)
    n : int, number of runs
    state : (N, 15) initial controller states (default zeros, as Table 1)
    """

    needs_velocity = False

    def __init__(self, gains: Gains, vehicle: Vehicle, n: int, state=None):
        self.gains, self.vehicle, self.n = gains, vehicle, int(n)
        x0 = np.zeros((self.n, 15)) if state is None else np.asarray(state, dtype=float)
        if x0.shape != (self.n, 15):
            raise ValueError(f'state: expected shape ({self.n}, 15), got {x0.shape}')
        self._x = np.ascontiguousarray(x0.T)
        self._x_dot = None
        self._t_prev = None
        self._Q_prev = None

    @property
    def state(self) -> np.ndarray:
        """(N, 15) controller states."""
        return self._x.T.copy()

    def step_cols(self, t: float, p, Q, omega, ref) -> BatchOutput:
        """:meth:`step` on (k, N) arrays; ref is a tuple (p_d, p_dot_d, p_ddot_d, p3_d, p4_d)."""
        t = float(t)
        if self._t_prev is not None:
            dt = t - self._t_prev
            if not dt >= 0.0:
                raise ValueError(f'sample time {t} is before the previous sample {self._t_prev}')
            if dt > 0.0:
                self._x = self._x + dt * self._x_dot
        Qn = Q / np.sqrt(dot_many(Q, Q))
        # Q and -Q are one attitude but the law is not even in Q: follow the continuous lift.
        if self._Q_prev is None:
            flip = first_sign_negative(Qn)
        else:
            flip = dot_many(Qn, self._Q_prev) < 0.0
        Qn = np.where(flip, -Qn, Qn)
        self._Q_prev = Qn
        out = _law(self.gains, self.vehicle, self._x, p, Qn, omega, *ref)
        self._x_dot = out.x_dot
        self._t_prev = t
        return out

    def step(self, t: float, p, Q, omega, ref):
        """One control step for all runs; p (N, 3), Q (N, 4), omega (N, 3); ref (p, v, a, j, s)
        each (N, 3) or (3,). Returns (thrust (N,), tau (N, 3), ok (N,))."""
        out = self.step_cols(t, _cols(p), _cols(Q), _cols(omega), tuple(_cols(r) for r in ref))
        return out.thrust, out.tau.T, out.ok


_ROLL1, _ROLL2 = np.array([1, 2, 0]), np.array([2, 0, 1])


# --- the plant, per run --------------------------------------------------------------------------
class BatchPlant:
    """The rigid body (1) for N runs: RK4, quaternion renormalization, actuator limits.

    State per run (paper frames): p (m), v (m/s), Q (q, eta), omega (rad/s body), held as a
    (13, N) array; ``p``, ``v``, ``Q``, ``omega`` return (N, k) views. Inputs as
    RigidBodyPlant.step: thrust (N,) N along -e3b, tau (N, 3) N m body, limited by ``params``.
    """

    def __init__(self, params: PlantParams, p, v, Q, omega):
        self.params = params
        cols = [_cols(a) for a in (p, v, Q, omega)]
        n = max(c.shape[1] for c in cols)
        self.s = np.ascontiguousarray(
            np.concatenate([np.broadcast_to(c, (len(c), n)) for c in cols])
        )
        self.n = n
        self.last_thrust = np.zeros(n)
        self.saturation_count = np.zeros(n, dtype=np.int64)
        J1, J2, J3 = params.inertia
        self._Jc = np.array([J3 - J2, J1 - J3, J2 - J1]).reshape(3, 1)
        self._Jinv = 1.0 / np.asarray(params.inertia, dtype=float).reshape(3, 1)

    p = property(lambda self: self.s[0:3].T, doc='(N, 3) position, m, paper world')
    v = property(lambda self: self.s[3:6].T, doc='(N, 3) velocity, m/s, paper world')
    Q = property(lambda self: self.s[6:10].T, doc='(N, 4) attitude (q, eta)')
    omega = property(lambda self: self.s[10:13].T, doc='(N, 3) body rate, rad/s, paper body')

    def saturate(self, thrust, tau):
        """(thrust (N,), tau (3, N), saturated (N,)) after the plant's limits (RigidBodyPlant)."""
        P = self.params
        T = np.maximum(0.0, thrust)
        sat = T != thrust
        if P.max_thrust > 0.0:
            over = T > P.max_thrust
            T = np.where(over, P.max_thrust, T)
            sat = sat | over
        t = tau
        for i, lim in enumerate(P.max_torque):
            if lim > 0.0:
                over = np.abs(t[i]) > lim
                if over.any():
                    t = t.copy() if t is tau else t
                    t[i] = np.where(over, np.copysign(lim, t[i]), t[i])
                    sat = sat | over
        return T, t, sat

    def _deriv(self, s, T_m, tau, neg_T_m=None):
        """Right side of (1) on the (13, N) state (neg_T_m: -T_m, given once per step)."""
        if neg_T_m is None:
            neg_T_m = -T_m
        q1, q2, q3, eta = s[6], s[7], s[8], s[9]
        w = s[10:13]
        d = np.empty_like(s)
        d[0:3] = s[3:6]
        # v' = g e3 - (T/m) R(Q)^T e3
        r1, r2, r3 = body_z_scalar(q1, q2, q3, eta)
        d[3] = neg_T_m * r1
        d[4] = neg_T_m * r2
        d[5] = self.params.gravity - T_m * r3
        d[6:10] = kinematics_many(s[6:10], w)  # Q' (1)
        # J w' = tau - w x J w, w x J w = ((J3 - J2) w2 w3, (J1 - J3) w3 w1, (J2 - J1) w1 w2)
        d[10:13] = (tau - self._Jc * w[_ROLL1] * w[_ROLL2]) * self._Jinv
        return d

    def step_cols(self, thrust, tau, dt: float, substeps: int = 1) -> np.ndarray:
        """Hold thrust (N,), tau (3, N) for dt s in ``substeps`` RK4 steps; returns saturated."""
        T, tq, sat = self.saturate(thrust, tau)
        self.saturation_count += sat
        self.last_thrust = T
        T_m = T / self.params.mass
        nT = -T_m
        h = dt / substeps
        h2, h6 = 0.5 * h, h / 6.0
        f = self._deriv
        s = self.s
        for _ in range(substeps):
            k1 = f(s, T_m, tq, nT)
            k2 = f(s + h2 * k1, T_m, tq, nT)
            k3 = f(s + h2 * k2, T_m, tq, nT)
            k4 = f(s + h * k3, T_m, tq, nT)
            s = s + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            s[6:10] *= 1.0 / np.sqrt(dot_many(s[6:10], s[6:10]))
        self.s = s
        return sat

    def step(self, thrust, tau, dt: float, substeps: int = 1) -> np.ndarray:
        """Hold thrust (N,) N and tau (N, 3) N m body for dt s. Returns saturated (N,)."""
        return self.step_cols(np.asarray(thrust, float), _cols(tau), dt, substeps)


# --- the closed loop -----------------------------------------------------------------------------
@dataclass
class BatchReference:
    """Reference samples on the control grid, paper world frame: p, v, a, j, s each
    (steps, 3, 1) (one reference for all runs) or (steps, 3, N) (one per run)."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray
    s: np.ndarray

    @classmethod
    def from_trajectories(cls, trajectories, times, to_paper: Callable = None) -> 'BatchReference':
        """Sample each trajectory at ``times`` (s); several trajectories give one column each.

        to_paper maps the trajectory's world vectors to the paper frame (e.g.
        frames.vec_ros_to_paper for REP-103 specs); None means they already are.
        """
        if not isinstance(trajectories, (list, tuple)):
            trajectories = [trajectories]
        conv = to_paper or (lambda a: np.asarray(a, float))
        cols = {k: [] for k in 'pvajs'}
        for traj in trajectories:
            R = traj.sample_many(np.asarray(times, float))
            for k in 'pvajs':
                cols[k].append(conv(R[k]))
        return cls(*(np.ascontiguousarray(np.stack(cols[k], axis=2)) for k in 'pvajs'))

    def at(self, k: int) -> tuple:
        return self.p[k], self.v[k], self.a[k], self.j[k], self.s[k]


def run(
    controller,
    plant: BatchPlant,
    ref: BatchReference,
    n_steps: int,
    h: float,
    substeps: int = 1,
    measure: Callable | None = None,
    monitor: Callable | None = None,
    progress: Callable | None = None,
) -> np.ndarray:
    """Close the loop for N runs, as :func:`vtol_tracking.core.simulate.simulate` does one.

    At step k (t = k h): measure the plant (exact pose and gyro, or ``measure``), step the
    controller, hold its command for h with ``substeps`` RK4 steps.

    Parameters
    ----------
    controller : BatchVelocityFree or a baseline with ``step_cols`` (baselines.BatchGeometric);
        if it has ``needs_velocity`` it receives the true velocity as ``v=``
    plant : BatchPlant
    ref : BatchReference with at least n_steps samples
    n_steps : int, control steps (the simulator's n = round(T rate) + 1)
    h : float, control period, s
    measure : measure(k, t, p, Q, omega) -> (p, Q, omega), all (k, N): sensor model (noise)
    monitor : monitor(k, t, out, plant, alive) called after each control step, before the
        plant moves (out is the BatchOutput-like result; alive (N,) bool)
    progress : progress(k, n_steps) called about 100 times

    Returns
    -------
    diverged_at (N,) s: when a run's state left DIVERGENCE_LIMIT, went non-finite or broke
    condition (8); nan for runs that did not fail.
    """
    n = plant.n
    diverged_at = np.full(n, np.nan)
    alive = np.ones(n, dtype=bool)
    every = max(1, n_steps // 100)
    needs_v = getattr(controller, 'needs_velocity', False)
    safe = None
    with np.errstate(all='ignore'):
        for k in range(n_steps):
            t = k * h
            s = plant.s
            bad = ~(np.abs(s.sum(axis=0)) < DIVERGENCE_LIMIT)  # also catches nan
            if bad.any():
                alive, diverged_at, safe = _retire(plant, bad & alive, alive, diverged_at, t, safe)
                s = plant.s
                if not alive.any():
                    break  # every run has failed: nothing left to compute
            p, Q, w = s[0:3], s[6:10], s[10:13]
            if measure is not None:
                p, Q, w = measure(k, t, p, Q, w)
            r = ref.at(k)
            if needs_v:
                out = controller.step_cols(t, p, Q, w, r, v=s[3:6])
            else:
                out = controller.step_cols(t, p, Q, w, r)
            broken = alive & ~out.ok
            if broken.any():  # condition (8): the run has diverged (simulate stops there)
                alive, diverged_at, safe = _retire(plant, broken, alive, diverged_at, t, safe)
                if not alive.any():
                    break
            if monitor is not None:
                monitor(k, t, out, plant, alive)
            plant.step_cols(out.thrust, out.tau, h, substeps)
            if progress is not None and k % every == 0:
                progress(k, n_steps)
    if progress is not None:
        progress(n_steps, n_steps)
    return diverged_at


def _retire(plant: BatchPlant, which, alive, diverged_at, t, safe):
    """Mark runs failed at t and park them on a finite state so they cannot poison numpy."""
    diverged_at = np.where(which & np.isnan(diverged_at), t, diverged_at)
    alive = alive & ~which
    if safe is None:
        safe = np.zeros(13)
        safe[9] = 1.0  # at rest at the origin, level
    plant.s[:, ~alive] = safe[:, None]
    return alive, diverged_at, safe


def substeps_for(control_rate: float, plant_rate: float) -> int:
    """RK4 sub-steps per control period, as simulate: ceil(plant_rate / control_rate) >= 1."""
    return max(1, int(math.ceil(plant_rate / control_rate - 1e-9)))


class TraceRecorder:
    """A ``monitor`` for :func:`run` that keeps every step of one run, for a Trace.

    ``which`` is the run's column. After the loop, :meth:`trace` returns a
    :class:`vtol_tracking.core.simulate.Trace` (the columns simulate() records).
    """

    def __init__(self, which: int = 0):
        self.which = int(which)
        self.rows = []

    def __call__(self, k, t, out, plant, alive):
        i = self.which
        if not alive[i]:
            return
        T, tau, sat = plant.saturate(out.thrust, out.tau)
        self.rows.append(
            np.concatenate(
                (
                    [t],
                    plant.s[:, i],
                    [out.thrust[i], T[i], float(sat[i])],
                    out.tau[:, i],
                    out.Q_d[:, i],
                    out.Q_tilde[:3, i],
                    out.omega_d[:, i],
                    out.v_hat[:, i],
                    out.F[:, i],
                )
            )
        )

    def trace(self, ref: BatchReference, output_frame: str = 'ros', diverged_at=None):
        """The recorded steps as a Trace in REP-103 ('ros') or paper frames."""
        from . import frames
        from .simulate import Trace

        A = np.array(self.rows).reshape(len(self.rows), -1)
        n, i = len(A), self.which
        col = min(i, ref.p.shape[2] - 1)
        p_d, v_d = ref.p[:n, :, col], ref.v[:n, :, col]
        p, v, Q, w = A[:, 1:4], A[:, 4:7], A[:, 7:11], A[:, 11:14]
        thrust, applied, sat = A[:, 14], A[:, 15], A[:, 16].astype(bool)
        tau, Q_d, qt = A[:, 17:20], A[:, 20:24], A[:, 24:27]
        w_d, vhat, F = A[:, 27:30], A[:, 30:33], A[:, 33:36]
        if output_frame == 'ros':
            vec, quat = frames.vec_paper_to_ros, frames.quat_paper_to_ros
            qe = quat(np.column_stack((qt, np.zeros(n))))[:, :3]
        else:
            vec, quat, qe = (lambda x: x), (lambda x: x), qt
        return Trace(
            frame=output_frame,
            t=A[:, 0],
            p=vec(p),
            p_d=vec(p_d),
            v=vec(v),
            v_d=vec(v_d),
            e=vec(p - p_d),
            ev=vec(v - v_d),
            q=quat(Q),
            q_d=quat(Q_d),
            qe=qe,
            omega=vec(w),
            omega_d=vec(w_d),
            thrust=thrust,
            thrust_applied=applied,
            tau=vec(tau),
            vhat=vec(vhat),
            F=vec(F),
            saturated=sat,
            diverged_at=None
            if diverged_at is None or diverged_at != diverged_at
            else float(diverged_at),
        )
