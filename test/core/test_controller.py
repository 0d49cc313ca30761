"""The paper's law: Lemma 1, derived quantities against numerical differentiation, the two
forms against each other, and invariances."""

import inspect
import math

import numpy as np
import pytest

from vtol_tracking.core import frames
from vtol_tracking.core import rotation as rot
from vtol_tracking.core.controller import (
    ControllerState,
    ExtractionError,
    VelocityFreeController,
    Xi,
    Xi_dot,
    extract_thrust_attitude,
    law_reference,
    q_bar,
)
from vtol_tracking.core.gains import Gains, Vehicle
from vtol_tracking.core.plant import PlantParams, PlantState, RigidBodyPlant
from vtol_tracking.core.trajectory import from_spec

G, V = Gains(), Vehicle()
PAPER_HELIX = {
    'type': 'helix',
    'center': [0.0, 0.0, 0.0],
    'radius': [10.0, -10.0],
    'omega': [0.1, 0.1],
    'phase': [2.0, 2.4],
    'climb_rate': -1.0,
}


def paper_ref(t, traj=from_spec(PAPER_HELIX)):
    return frames.reference_ros_to_paper(traj.sample(t))


@pytest.fixture
def rng():
    return np.random.default_rng(11)


# --- Lemma 1 -------------------------------------------------------------------------------------
def test_extracted_thrust_and_attitude_reproduce_F_through_eq5(rng):
    for _ in range(200):
        F = rng.normal(scale=8.0, size=3)
        T, Qd = extract_thrust_attitude(F, V.mass, V.gravity)
        assert T > 0 and abs(np.linalg.norm(Qd) - 1) < 1e-12 and Qd[2] == 0.0
        F_back = V.gravity * rot.E3 - (T / V.mass) * rot.rotation(Qd).T @ rot.E3  # (5)
        np.testing.assert_allclose(F_back, F, atol=1e-10)


@pytest.mark.parametrize('x', [9.8, 12.0, 100.0])
def test_F_violating_condition8_raises_a_clear_error(x):
    with pytest.raises(ExtractionError, match=r'condition \(8\)'):
        extract_thrust_attitude([0.0, 0.0, x], V.mass, V.gravity)


# --- (14): q_bar ---------------------------------------------------------------------------------
def test_q_bar_turns_f_of_eq4_into_eq14(rng):
    """(I - R(Q~)) e3 = 2 S(q_bar) q~ with q_bar = (q~2, -q~1, -eta~), so (4) equals (14);
    and |R(Q)^T S(q_bar)| <= 1, the bound used in (39) (derivation §3.1)."""
    for _ in range(200):
        Q, Qd = rot.normalize(rng.normal(size=4)), rot.normalize(rng.normal(size=4))
        Qt = rot.multiply(rot.inverse(Qd), Q)
        S = rot.skew(q_bar(Qt))
        lhs = (np.eye(3) - rot.rotation(Qt)) @ rot.E3
        np.testing.assert_allclose(lhs, 2 * S @ Qt[:3], atol=1e-14)
        f4 = (rot.rotation(Q).T - rot.rotation(Qd).T) @ rot.E3  # (4)
        np.testing.assert_allclose(2 * rot.rotation(Q).T @ S @ Qt[:3], f4, atol=1e-14)  # (14)
        assert np.linalg.norm(rot.rotation(Q).T @ S, 2) <= 1 + 1e-12


# --- derivatives along the closed-loop flow (exact FD: no discretization error) ----------------
def random_point(rng):
    t = float(rng.uniform(0, 30))
    Q = rot.normalize(rng.normal(size=4))
    ref = paper_ref(t)
    ps = PlantState(
        tuple(ref.p + rng.normal(scale=2.0, size=3)),
        tuple(rng.normal(scale=1.0, size=3)),
        tuple(Q),
        tuple(rng.normal(scale=0.5, size=3)),
    )
    cs = ControllerState(*(rng.normal(scale=s, size=3) for s in (0.5, 0.5, 0.5, 1.0, 1.0)))
    return t, ps, cs


def evaluate(t, ps, cs):
    ref = paper_ref(t)
    return law_reference(
        G,
        V,
        cs,
        np.array(ps.p),
        np.array(ps.Q),
        np.array(ps.omega),
        ref.p,
        ref.v,
        ref.a,
        ref.j,
        ref.s,
    )


def flow(t, ps, cs, eps):
    """The closed-loop state moved by eps along its vector field.

    The state is the plant's (1) and the controller's.
    """
    out, x_dot = evaluate(t, ps, cs)
    plant = RigidBodyPlant(PlantParams(V.mass, V.inertia, V.gravity), ps)
    d = plant.derivative(out.thrust, out.tau)
    s = np.array([*ps.p, *ps.v, *ps.Q, *ps.omega]) + eps * np.array(d)
    ps2 = PlantState(tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:10]), tuple(s[10:13]))
    cs2 = ControllerState.from_vector(cs.as_vector() + eps * x_dot)
    return t + eps, ps2, cs2


def flow_derivative(t, ps, cs, getter, eps=1e-6):
    plus = evaluate(*flow(t, ps, cs, eps))[0].diag
    minus = evaluate(*flow(t, ps, cs, -eps))[0].diag
    return (getter(plus) - getter(minus)) / (2 * eps)


def test_Xi_F_dot_equals_rate_of_finite_differenced_Q_d(rng):
    for _ in range(20):
        t, ps, cs = random_point(rng)
        d = evaluate(t, ps, cs)[0].diag
        Qd_dot = flow_derivative(t, ps, cs, lambda dg: dg.Q_d)
        np.testing.assert_allclose(
            rot.rate_from_derivative(d.Q_d, Qd_dot), d.omega_d, rtol=1e-6, atol=1e-8
        )


def test_Xi_dot_matches_finite_difference_of_Xi(rng):
    for _ in range(20):
        F, Fd = rng.normal(scale=3, size=3), rng.normal(size=3)
        F[2] = min(F[2], 5.0)
        eps = 1e-6
        fd = (Xi(F + eps * Fd, V.gravity) - Xi(F - eps * Fd, V.gravity)) / (2 * eps)
        np.testing.assert_allclose(Xi_dot(F, Fd, V.gravity), fd, rtol=1e-6, atol=1e-8)


def test_Psi1_minus_Psi2_z_equals_finite_differenced_omega_d(rng):
    for _ in range(20):
        t, ps, cs = random_point(rng)
        d = evaluate(t, ps, cs)[0].diag
        z = np.array(ps.v) - paper_ref(t).v - cs.theta_dot  # (15): z = v~ - theta_dot (truth)
        np.testing.assert_allclose(
            d.Psi1 - d.Psi2 @ z,
            flow_derivative(t, ps, cs, lambda dg: dg.omega_d),
            rtol=1e-5,
            atol=1e-7,
        )


def test_beta_dot_equals_finite_differenced_beta(rng):
    for _ in range(20):
        t, ps, cs = random_point(rng)
        d = evaluate(t, ps, cs)[0].diag
        np.testing.assert_allclose(
            d.beta_dot, flow_derivative(t, ps, cs, lambda dg: dg.beta), rtol=1e-5, atol=1e-7
        )


def test_observer_z_hat_error_obeys_eq29(rng):
    """z~ = z_hat - z evolves as (29): -L_p z~ - L_v^2 xi~ + Gamma^T Omega.

    Phi = z_dot exactly.
    """
    for _ in range(10):
        t, ps, cs = random_point(rng)
        out, _ = evaluate(t, ps, cs)
        d = out.diag

        def z_tilde(dg, t_, ps_, cs_):
            return dg.z_hat - (np.array(ps_.v) - paper_ref(t_).v - cs_.theta_dot)

        eps = 1e-6
        fp, fm = flow(t, ps, cs, eps), flow(t, ps, cs, -eps)
        fd = (z_tilde(evaluate(*fp)[0].diag, *fp) - z_tilde(evaluate(*fm)[0].diag, *fm)) / (
            2 * eps
        )
        xi = np.array(ps.p) - paper_ref(t).p - cs.theta
        xi_t = cs.xi_hat - xi
        R_Qt = rot.rotation(d.Q_tilde)
        Gamma = V.J @ R_Qt @ d.Psi2
        rhs = -G.L_p * z_tilde(d, t, ps, cs) - G.L_v**2 * xi_t + Gamma.T @ d.Omega
        np.testing.assert_allclose(rhs, fd, rtol=1e-5, atol=1e-7)


def lyapunov(t, ps, cs):
    """V = V_t + V_a of (17), (30), (37), with the true z (for the check only)."""
    d = evaluate(t, ps, cs)[0].diag
    ref = paper_ref(t)
    xi = np.array(ps.p) - ref.p - cs.theta
    z = np.array(ps.v) - ref.v - cs.theta_dot
    xi_t = cs.xi_hat - xi
    z_t = d.z_hat - z
    a = z_t + G.L_v * xi_t
    Vt = 0.5 * (z @ z + G.k_p * xi @ xi + G.k_d * (xi - cs.psi) @ (xi - cs.psi))
    Va = (
        0.5 * a @ a
        + 0.5 * G.L_v * G.L_p * xi_t @ xi_t
        + 2 * G.k_q * (1 - d.Q_tilde[3])
        + 0.5 * d.Omega @ V.J @ d.Omega
    )
    return Vt + Va, d, xi, z_t, xi_t


def test_lyapunov_derivative_along_the_closed_loop_is_eq38(rng):
    """The whole design at once (derivation §4.1): along the closed-loop flow, dV/dt is (38)."""
    for _ in range(20):
        t, ps, cs = random_point(rng)
        _, d, xi, z_t, xi_t = lyapunov(t, ps, cs)
        eps = 1e-6
        fd = (lyapunov(*flow(t, ps, cs, eps))[0] - lyapunov(*flow(t, ps, cs, -eps))[0]) / (2 * eps)
        q_t = d.Q_tilde[:3]
        S = rot.skew(q_bar(d.Q_tilde))
        rhs = (
            -G.k_d * G.lam * (xi - cs.psi) @ (xi - cs.psi)
            - (G.L_p - G.L_v) * z_t @ z_t
            - G.L_v**3 * xi_t @ xi_t
            - G.k_Omega * d.Omega @ d.Omega
            - G.k_q * G.k_beta * q_t @ q_t
            + (2 * d.thrust / V.mass) * q_t @ S.T @ rot.rotation(ps.Q) @ (z_t + G.L_p * xi_t)
        )  # (38)
        np.testing.assert_allclose(fd, rhs, rtol=1e-5, atol=1e-6)


# --- the two forms -------------------------------------------------------------------------------
def closed_loop(fast, n=3000, rate=1000.0, sign_flips=None, p0=(-2.0, 5.0, -1.0)):
    ctrl = VelocityFreeController(G, V, fast=fast)
    plant = RigidBodyPlant(PlantParams(), PlantState(p=p0))
    outs = []
    for k in range(n):
        t = k / rate
        s = plant.state
        Q = np.array(s.Q)
        if sign_flips is not None and sign_flips[k]:
            Q = -Q
        out = ctrl.step(t, s.p, Q, s.omega, paper_ref(t))
        outs.append((out.thrust, *out.tau, *out.diag.v_hat))
        plant.step(out.thrust, out.tau, 1.0 / rate)
    return np.array(outs)


_FAST_RUN = []


def fast_run():
    """closed_loop(True), run once for the tests that read it (or its first steps)."""
    if not _FAST_RUN:
        _FAST_RUN.append(closed_loop(True))
    return _FAST_RUN[0]


def test_fast_form_equals_reference_form():
    np.testing.assert_allclose(fast_run(), closed_loop(False), rtol=0, atol=1e-10)


def test_fast_form_diagnostics_equal_reference_form(rng):
    for _ in range(10):
        t, ps, cs = random_point(rng)
        ref = paper_ref(t)
        slow = law_reference(
            G,
            V,
            cs,
            np.array(ps.p),
            np.array(ps.Q),
            np.array(ps.omega),
            ref.p,
            ref.v,
            ref.a,
            ref.j,
            ref.s,
        )
        from vtol_tracking.core import _fastlaw

        fast = _fastlaw.law(
            G, V, cs.as_vector().tolist(), ps.p, ps.Q, ps.omega, ref.p, ref.v, ref.a, ref.j, ref.s
        )
        np.testing.assert_allclose(fast[1], slow[1], atol=1e-10)
        for name, a in slow[0].diag._asdict().items():
            np.testing.assert_allclose(getattr(fast[0].diag, name), a, atol=1e-10, err_msg=name)


# --- invariances and interface -------------------------------------------------------------------
def test_commands_are_identical_for_Q_and_minus_Q(rng):
    base = fast_run()[:1500]  # = closed_loop(True, n=1500): the same steps, run longer
    np.testing.assert_array_equal(closed_loop(True, n=1500, sign_flips=np.ones(1500, bool)), base)
    np.testing.assert_array_equal(
        closed_loop(True, n=1500, sign_flips=rng.random(1500) < 0.5), base
    )


def test_controller_never_accepts_a_linear_velocity():
    params = list(inspect.signature(VelocityFreeController.step).parameters)
    assert params == ['self', 't', 'p', 'Q', 'omega', 'ref']
    # The reference's p_dot_d only feeds the v_hat diagnostic: commands ignore it.
    ctrl_a, ctrl_b = VelocityFreeController(G, V), VelocityFreeController(G, V)
    ref = paper_ref(1.0)
    bogus = frames.reference_ros_to_paper(from_spec(PAPER_HELIX).sample(1.0))
    import dataclasses

    bogus = dataclasses.replace(bogus, v=np.array([1e3, -1e3, 1e3]))
    a = ctrl_a.step(1.0, [0, 0, 0], [0, 0, 0, 1], [0, 0, 0], ref)
    b = ctrl_b.step(1.0, [0, 0, 0], [0, 0, 0, 1], [0, 0, 0], bogus)
    assert a.thrust == b.thrust and a.tau == b.tau


def test_hover_at_the_reference_commands_weight_and_zero_torque():
    ctrl = VelocityFreeController(G, V)
    hover = frames.reference_ros_to_paper(
        from_spec({'type': 'hover', 'position': [1.0, 2.0, 3.0]}).sample(0.0)
    )
    out = ctrl.step(0.0, hover.p, [0, 0, 0, 1], [0, 0, 0], hover)
    assert out.thrust == pytest.approx(V.mass * V.gravity, rel=1e-12)
    np.testing.assert_allclose(out.tau, 0.0, atol=1e-12)


def test_states_integrate_over_the_measured_interval():
    ref = paper_ref(0.0)
    a, b = VelocityFreeController(G, V), VelocityFreeController(G, V)
    a.step(0.0, [1, 0, 0], [0, 0, 0, 1], [0, 0, 0], ref)
    b.step(0.0, [1, 0, 0], [0, 0, 0, 1], [0, 0, 0], ref)
    a.step(0.004, [1, 0, 0], [0, 0, 0, 1], [0, 0, 0], ref)
    b.step(0.002, [1, 0, 0], [0, 0, 0, 1], [0, 0, 0], ref)
    # one Euler step of 4 ms moves xi_hat twice as far as one of 2 ms
    np.testing.assert_allclose(a.state.xi_hat, 2 * b.state.xi_hat, rtol=1e-12)


def test_time_going_backwards_is_rejected():
    ctrl = VelocityFreeController(G, V)
    ctrl.step(1.0, [0, 0, 0], [0, 0, 0, 1], [0, 0, 0], paper_ref(1.0))
    with pytest.raises(ValueError, match='before the previous sample'):
        ctrl.step(0.5, [0, 0, 0], [0, 0, 0, 1], [0, 0, 0], paper_ref(0.5))


@pytest.mark.parametrize('Q', [[0, 0, 0, 0], [math.nan, 0, 0, 1]])
def test_invalid_attitude_is_rejected(Q):
    with pytest.raises(ValueError, match='not a valid rotation'):
        VelocityFreeController(G, V).step(0.0, [0, 0, 0], Q, [0, 0, 0], paper_ref(0.0))


# --- the same derivatives along a sampled closed-loop run ----------------------------------------
def closed_loop_derivative_errors(rate, duration=1.5):
    ctrl = VelocityFreeController(G, V)
    plant = RigidBodyPlant(PlantParams(), PlantState(p=(-2.0, 5.0, -1.0)))
    W, P, B, BD = [], [], [], []
    for k in range(int(duration * rate)):
        t = k / rate
        s = plant.state
        ref = paper_ref(t)
        out = ctrl.step(t, s.p, s.Q, s.omega, ref)
        d = out.diag
        z = np.array(s.v) - ref.v - d.theta_dot  # truth, for the check only
        W.append(d.omega_d)
        P.append(d.Psi1 - d.Psi2 @ z)
        B.append(d.beta)
        BD.append(d.beta_dot)
        plant.step(out.thrust, out.tau, 1.0 / rate)
    W, P, B, BD = map(np.array, (W, P, B, BD))
    h = 1.0 / rate
    err_w = np.abs((W[2:] - W[:-2]) / (2 * h) - P[1:-1])[10:].max() / np.abs(P).max()
    err_b = np.abs((B[2:] - B[:-2]) / (2 * h) - BD[1:-1])[10:].max() / np.abs(BD).max()
    return err_w, err_b


def test_closed_loop_run_derivatives_match_finite_differences_and_converge_with_the_step():
    """Along the paper run, Psi1 - Psi2 z = d omega_d/dt and beta_dot = d beta/dt; the residual is
    the O(h) of the sampled loop, so it halves when the rate doubles."""
    w2, b2 = closed_loop_derivative_errors(2000.0)
    w4, b4 = closed_loop_derivative_errors(4000.0)
    assert w2 < 1e-3 and b2 < 3e-3
    assert 0.35 < w4 / w2 < 0.65 and 0.3 < b4 / b2 < 0.7
