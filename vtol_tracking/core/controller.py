"""The velocity-free tracking law of Abdessameud & Tayebi (2010), Theorem 1.

Everything here is in the paper's frames (world z down, body z down; quaternion (q, eta),
R(Q) inertial->body). The ROS boundary converts through :mod:`vtol_tracking.core.frames`.

Two forms of one law:

* :func:`law_reference` - numpy, written as the paper writes it, equation by equation. It is
  the source of truth and what the derivative tests check.
* :mod:`vtol_tracking.core._fastlaw` - the same arithmetic on Python floats (the hot path,
  ~10x faster than numpy on 3-vectors), run compiled (``_claw.c``, the same doubles bit for
  bit) where the extension was built. In test/core/test_controller.py,
  ``test_fast_form_equals_reference_form`` pins the two together to 1e-10 (absolute) on thrust,
  torque and v_hat along 3 s of the paper's closed loop at 1 kHz, and
  ``test_fast_form_diagnostics_equal_reference_form`` compares every diagnostic and the state
  derivative at random states to 1e-10.

The equations, their derivations and the tests that check them: docs/derivation.md.

The controller never takes a linear velocity: its inputs are time, position, attitude, body
rate and the reference (p_d, p_ddot_d, p_d^(3), p_d^(4); p_dot_d only for the v_hat estimate).
"""

from __future__ import annotations

import math

import numpy as np

from . import _fastlaw
from .gains import Gains, Vehicle
from .law_types import (  # noqa: F401  (re-exported: the law's public types)
    DIAGNOSTIC_FIELDS,
    ControllerState,
    ControlOutput,
    Diagnostics,
    ExtractionError,
)
from .rotation import cross, inverse, multiply, rotation, skew


# --- Lemma 1 -------------------------------------------------------------------------------------
def extract_thrust_attitude(F, mass: float, g: float):
    """Thrust T (N) and desired attitude Q_d from the intermediary force F (m/s^2), (6)-(7).

    Raises ExtractionError when F violates (8).
    """
    mu1, mu2, mu3 = (float(x) for x in F)
    gamma1 = math.sqrt(mu1 * mu1 + mu2 * mu2 + (g - mu3) ** 2)  # T/m, (6)
    arg = 0.5 + 0.5 * (g - mu3) / gamma1 if gamma1 > 0.0 else 0.0
    if gamma1 <= 1e-12 or arg <= 1e-15:
        raise ExtractionError(
            f'F = ({mu1:.6g}, {mu2:.6g}, {mu3:.6g}) m/s^2 violates condition (8) '
            f'(F = (0, 0, x), x >= g = {g}): '
            'thrust and attitude cannot be extracted; '
            'check Assumption 1 for the gains and trajectory'
        )
    T = mass * gamma1  # (6)
    eta_d = math.sqrt(arg)  # (7)
    c = mass / (2.0 * T * eta_d)
    return T, np.array([c * mu2, -c * mu1, 0.0, eta_d])  # (7)


def Xi(F, g: float) -> np.ndarray:
    """Xi(F) of (10): omega_d = Xi(F) F_dot (9). F in m/s^2."""
    mu1, mu2, mu3 = (float(x) for x in F)
    g1 = math.sqrt(mu1 * mu1 + mu2 * mu2 + (g - mu3) ** 2)
    g2 = g1 + g - mu3
    N = np.array(
        [
            [-mu1 * mu2, -mu2 * mu2 + g1 * g2, mu2 * g2],
            [mu1 * mu1 - g1 * g2, mu1 * mu2, -mu1 * g2],
            [mu2 * g1, -mu1 * g1, 0.0],
        ]
    )
    return N / (g1 * g1 * g2)


def Xi_dot(F, F_dot, g: float) -> np.ndarray:
    """d/dt Xi(F) along F_dot.

    docs/derivation.md §3.6: gamma1' = (mu1, mu2, -(g - mu3)) . F_dot / gamma1.
    """
    mu1, mu2, mu3 = (float(x) for x in F)
    d1, d2, d3 = (float(x) for x in F_dot)
    g1 = math.sqrt(mu1 * mu1 + mu2 * mu2 + (g - mu3) ** 2)
    g2 = g1 + g - mu3
    g1d = (mu1 * d1 + mu2 * d2 - (g - mu3) * d3) / g1
    g2d = g1d - d3
    N = np.array(
        [
            [-mu1 * mu2, -mu2 * mu2 + g1 * g2, mu2 * g2],
            [mu1 * mu1 - g1 * g2, mu1 * mu2, -mu1 * g2],
            [mu2 * g1, -mu1 * g1, 0.0],
        ]
    )
    Nd = np.array(
        [
            [-(d1 * mu2 + mu1 * d2), -2 * mu2 * d2 + g1d * g2 + g1 * g2d, d2 * g2 + mu2 * g2d],
            [2 * mu1 * d1 - g1d * g2 - g1 * g2d, d1 * mu2 + mu1 * d2, -d1 * g2 - mu1 * g2d],
            [d2 * g1 + mu2 * g1d, -d1 * g1 - mu1 * g1d, 0.0],
        ]
    )
    den = g1 * g1 * g2
    return Nd / den - N * (2.0 * g1d / g1 + g2d / g2) / den


def h(u) -> np.ndarray:
    """h(u) = diag(1 - tanh^2 u_i) (Appendix): d tanh(u)/dt = h(u) u_dot."""
    return np.diag(1.0 - np.tanh(u) ** 2)


def h_bar(u, u_dot) -> np.ndarray:
    """h_bar(u, u_dot) = d/dt h(u) = diag(-2 u_dot_i (1 - tanh^2 u_i) tanh u_i) (Appendix)."""
    th = np.tanh(u)
    return np.diag(-2.0 * np.asarray(u_dot) * (1.0 - th**2) * th)


def q_bar(Q_tilde) -> np.ndarray:
    """q_bar = (q~2, -q~1, -eta~) of (14); (I - R(Q~)) e3 = 2 S(q_bar) q~ (derivation §3.1)."""
    return np.array([Q_tilde[1], -Q_tilde[0], -Q_tilde[3]])


# --- the law, as the paper writes it -------------------------------------------------------------
def law_reference(
    gains: Gains,
    vehicle: Vehicle,
    state: ControllerState,
    p,
    Q,
    omega,
    p_d,
    p_dot_d,
    p_ddot_d,
    p3_d,
    p4_d,
):
    """One evaluation of Theorem 1's law (numpy). Returns (ControlOutput, state derivative (15,)).

    Inputs in paper frames: p (m), Q (q, eta), omega (rad/s body), reference p_d and its
    derivatives. p_dot_d is used only for the v_hat diagnostic. Order: docs/derivation.md §4.
    """
    G = gains
    m, g, J = vehicle.mass, vehicle.gravity, vehicle.J
    p, Q, omega = np.asarray(p, float), np.asarray(Q, float), np.asarray(omega, float)
    theta, theta_dot, psi = state.theta, state.theta_dot, state.psi
    xi_hat, upsilon = state.xi_hat, state.upsilon

    e = p - p_d  # (2)
    xi = e - theta  # (15)
    theta_ddot = (
        -G.k_theta1 * np.tanh(theta)
        - G.k_theta2 * np.tanh(theta_dot)
        + G.k_p * xi
        + G.k_d * (xi - psi)
    )  # (22)
    F = p_ddot_d - G.k_theta1 * np.tanh(theta) - G.k_theta2 * np.tanh(theta_dot)  # (21)
    T, Q_d = extract_thrust_attitude(F, m, g)  # (6)-(7)
    F_dot = (
        p3_d - G.k_theta1 * h(theta) @ theta_dot - G.k_theta2 * h(theta_dot) @ theta_ddot
    )  # (A.1)
    Xi_F = Xi(F, g)
    omega_d = Xi_F @ F_dot  # (9)

    Q_tilde = multiply(inverse(Q_d), Q)  # (11)
    q_t, eta_t = Q_tilde[:3], Q_tilde[3]
    R_Q = rotation(Q)
    R_t = R_Q @ rotation(Q_d).T  # R(Q~) = R(Q) R(Q_d)^T
    omega_tilde = omega - R_t @ omega_d  # (13)
    qb = q_bar(Q_tilde)
    f = 2.0 * R_Q.T @ skew(qb) @ q_t  # (14)

    xi_tilde = xi_hat - xi  # (28)
    z_hat = upsilon - G.L_p * xi_tilde  # (28)
    beta = -G.k_beta * q_t + (2.0 * T / (G.k_q * m)) * skew(qb).T @ R_Q @ upsilon  # (35)
    Omega = omega_tilde - beta  # (26)

    # (25), (A.2)-(A.3): omega_d_dot = Psi1 - Psi2 z, with z the only velocity term.
    psi_dot = G.lam * (xi - psi)  # (34)
    h_th, h_thd = h(theta), h(theta_dot)
    theta_dddot_0 = (
        -G.k_theta1 * h_th @ theta_dot - G.k_theta2 * h_thd @ theta_ddot - G.k_d * psi_dot
    )
    F_ddot_0 = (
        p4_d
        - G.k_theta1 * (h_bar(theta, theta_dot) @ theta_dot + h_th @ theta_ddot)
        - G.k_theta2 * (h_bar(theta_dot, theta_ddot) @ theta_ddot + h_thd @ theta_dddot_0)
    )
    Psi1 = Xi_dot(F, F_dot, g) @ F_dot + Xi_F @ F_ddot_0  # (A.2)
    Psi2 = G.k_theta2 * (G.k_p + G.k_d) * Xi_F @ h_thd  # (A.3)

    H = cross(omega, J @ omega) - J @ skew(omega_tilde) @ R_t @ omega_d + J @ R_t @ Psi1  # (27)
    Gamma = J @ R_t @ Psi2  # (27)
    Phi = F - theta_ddot - p_ddot_d - (T / m) * f  # (28): Phi = z_dot
    upsilon_dot = Phi + Gamma.T @ Omega - G.L_v**2 * xi_tilde  # (28)

    # beta_dot: (35) differentiated; every factor is known without velocity (derivation §3.7).
    q_t_dot = 0.5 * (eta_t * omega_tilde + cross(q_t, omega_tilde))  # (12)
    eta_t_dot = -0.5 * q_t @ omega_tilde  # (12)
    qb_dot = np.array([q_t_dot[1], -q_t_dot[0], -eta_t_dot])
    R_Q_dot = -skew(omega) @ R_Q
    g1 = T / m
    T_dot = m * (F[0] * F_dot[0] + F[1] * F_dot[1] - (g - F[2]) * F_dot[2]) / g1
    c = 2.0 / (G.k_q * m)
    beta_dot = -G.k_beta * q_t_dot + c * (
        T_dot * skew(qb).T @ R_Q @ upsilon
        + T * skew(qb_dot).T @ R_Q @ upsilon
        + T * skew(qb).T @ R_Q_dot @ upsilon
        + T * skew(qb).T @ R_Q @ upsilon_dot
    )

    tau = (
        H + J @ beta_dot - G.k_q * q_t - G.k_Omega * Omega - Gamma @ (z_hat + G.L_v * xi_tilde)
    )  # (32)

    v_hat = z_hat + theta_dot + p_dot_d
    diag = Diagnostics(
        e,
        F,
        T,
        Q_d,
        omega_d,
        Q_tilde,
        omega_tilde,
        beta,
        Omega,
        theta.copy(),
        theta_dot.copy(),
        psi.copy(),
        xi_hat.copy(),
        upsilon.copy(),
        z_hat,
        v_hat,
        Psi1,
        Psi2,
        beta_dot,
    )
    tau = tuple(tau.tolist())
    x_dot = np.concatenate((theta_dot, theta_ddot, psi_dot, z_hat, upsilon_dot))
    return ControlOutput(T, tau, diag), x_dot


# --- the stateful controller ---------------------------------------------------------------------
class VelocityFreeController:
    """Theorem 1's controller with its 15 states, stepped on pose samples (paper frames).

    Commands do not depend on the sign of Q: each sample is taken in the hemisphere of the
    previous one (the first with eta >= 0), which is the continuous lift the theorem assumes.

    ``step(t, p, Q, omega, ref)`` first integrates the states over the measured interval
    t - t_prev with forward Euler (derivatives held from the previous sample, i.e. the states
    see the same zero-order hold as the plant's inputs), then evaluates the law at t. An
    interval longer than ``max_dt`` is a gap (a dropout): its held derivatives are stale, so it
    is not integrated; the states are kept and the event is counted in :attr:`gaps`. After a
    longer outage the supervisor calls :meth:`reinitialize` instead.

    Parameters
    ----------
    gains, vehicle : Gains, Vehicle
        Table 1 by default.
    state : ControllerState, optional
        Initial states (zeros, as Table 1).
    fast : bool
        Use the float form (default) or the numpy reference form. Both compute the same law.
    max_dt : float, optional
        s; longest integrated interval (None: every interval is integrated).
    """

    def __init__(
        self,
        gains: Gains | None = None,
        vehicle: Vehicle | None = None,
        state: ControllerState | None = None,
        fast: bool = True,
        max_dt: float | None = None,
    ):
        self.gains = gains or Gains()
        self.vehicle = vehicle or Vehicle()
        self.fast = fast
        self.max_dt = max_dt
        self.gaps = 0
        self._initial = (state or ControllerState.zeros()).as_vector()
        self.reset()

    def reset(self, state: ControllerState | None = None) -> None:
        """Forget the time base and restart from ``state`` (default: the initial states)."""
        if state is not None:
            self._initial = state.as_vector()
        self._x = [float(v) for v in self._initial]
        self._x_dot = None
        self._t_prev = None
        self._Q_prev = None

    def reinitialize(self, t: float, p, ref) -> None:
        """Restart the states from the current pose (after a failsafe, docs/derivation.md §6).

        theta is kept, theta_dot = 0, psi = xi_hat = xi = e - theta (15), upsilon = 0: the
        observer error xi~ and psi_dot start at zero, so the command does not jump with stale
        states. theta is what holds a steady model error (a mass off by D/g needs
        k_theta1 tanh theta = D, (21)-(22)); restarting it at zero would make the vehicle sink
        or climb until it is rebuilt. It acts through tanh only, so it is bounded whatever its
        age. p (m) and ref (a Reference at t) in the paper world frame.
        """
        theta = [float(v) for v in self._x[0:3]]
        xi = [float(p[i]) - float(ref.p[i]) - theta[i] for i in range(3)]
        self._x = theta + [0.0, 0.0, 0.0] + xi + xi + [0.0, 0.0, 0.0]
        self._x_dot = None
        self._t_prev = None
        self._Q_prev = None

    def set_gains(self, gains: Gains) -> None:
        """Replace the gains between steps (the caller validates them against the certificate)."""
        if not isinstance(gains, Gains):
            raise TypeError('set_gains expects a Gains instance')
        self.gains = gains

    @property
    def state(self) -> ControllerState:
        return ControllerState.from_vector(self._x)

    @property
    def t_prev(self):
        """Stamp (s) of the last accepted sample, or None."""
        return self._t_prev

    def step(self, t: float, p, Q, omega, ref) -> ControlOutput:
        """Integrate the states to t and evaluate the law.

        t : float, s (monotonic; a sample with t < t_prev raises ValueError)
        p : (3,) m, paper world;  Q : (4,) (q, eta), normalized here
        omega : (3,) rad/s, paper body
        ref : a Reference (p, v, a, j, s) in the paper world frame at time t
        """
        t = float(t)
        dt, xd = 0.0, None  # the Euler step, when one is due
        if self._t_prev is not None:
            dt = t - self._t_prev
            if not dt >= 0.0:
                raise ValueError(f'sample time {t} is before the previous sample {self._t_prev}')
            if self.max_dt is not None and dt > self.max_dt:
                # a gap: the held derivatives are stale; keep the states (docs/derivation.md §6)
                self.gaps += 1
            elif dt > 0.0:
                xd = self._x_dot
        claw = _fastlaw._claw if self.fast else None
        if claw is not None:
            # compiled: the Euler step, the lift below and the law in one call, the same doubles
            r = claw.step(
                _fastlaw.constants(self.gains, self.vehicle),
                self._x, xd, dt, p, Q, self._Q_prev, omega,
                ref.p, ref.v, ref.a, ref.j, ref.s,
            )  # fmt: skip
            if r is not None:
                self._x, self._Q_prev, (T, tau, raw, x_dot) = r
                self._x_dot, self._t_prev = x_dot, t
                return ControlOutput(T, tau, Diagnostics(*raw))
            # None: a degenerate Q or (8) violated; the Python path below raises what it is
        if xd is not None:
            self._x = [a + dt * b for a, b in zip(self._x, xd)]
        Qn = _normalized(Q)
        # Q and -Q are one attitude but the law is not even in Q (its V holds 2 k_q (1 - eta~)):
        # follow the continuous lift, taking the sign nearest the previous sample
        # (first: eta >= 0).
        ref_Q = self._Q_prev
        if ref_Q is None:
            flip = _first_sign_negative(Qn)
        else:
            flip = Qn[0] * ref_Q[0] + Qn[1] * ref_Q[1] + Qn[2] * ref_Q[2] + Qn[3] * ref_Q[3] < 0.0
        if flip:
            Qn = (-Qn[0], -Qn[1], -Qn[2], -Qn[3])
        self._Q_prev = Qn
        if self.fast:
            out, x_dot = _fastlaw.law(
                self.gains, self.vehicle, self._x, p, Qn, omega, ref.p, ref.v, ref.a, ref.j, ref.s
            )
        else:
            out, xd = law_reference(
                self.gains,
                self.vehicle,
                ControllerState.from_vector(self._x),
                p,
                Qn,
                omega,
                np.asarray(ref.p, float),
                np.asarray(ref.v, float),
                np.asarray(ref.a, float),
                np.asarray(ref.j, float),
                np.asarray(ref.s, float),
            )
            x_dot = xd.tolist()
        self._x_dot = x_dot
        self._t_prev = t
        return out


def _first_sign_negative(Q) -> bool:
    """True when Q should be negated to start on eta > 0 (ties: first nonzero component > 0)."""
    for c in (Q[3], Q[0], Q[1], Q[2]):
        if c != 0.0:
            return c < 0.0
    return False


def _normalized(Q):
    q1, q2, q3, eta = Q
    q1, q2, q3, eta = float(q1), float(q2), float(q3), float(eta)
    n = math.sqrt(q1 * q1 + q2 * q2 + q3 * q3 + eta * eta)
    if not (n > 1e-9 and math.isfinite(n)):
        raise ValueError(f'attitude quaternion {list(Q)} is not a valid rotation (norm {n})')
    return (q1 / n, q2 / n, q3 / n, eta / n)
