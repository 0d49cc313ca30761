"""The geometric SE(3) baseline (core/baselines.py): closed forms, derivatives, convergence."""

import math
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario
from vtol_tracking.core import batch, frames
from vtol_tracking.core import rotation as rot
from vtol_tracking.core.baselines import (
    BatchGeometric,
    GeometricController,
    GeometricGains,
    attitude_errors,
    geometric_law,
    translational_bandwidth,
)
from vtol_tracking.core.gains import Gains, Vehicle, attitude_loop_rates
from vtol_tracking.core.plant import PlantParams, PlantState, RigidBodyPlant
from vtol_tracking.core.simulate import simulate
from vtol_tracking.core.trajectory import Reference, from_spec

REPO = Path(__file__).resolve().parents[2]
G, V = Gains(), Vehicle()
GG = GeometricGains.matched(G, V)
HELIX = from_spec(
    {
        'type': 'helix',
        'center': [0.0, 0.0, 0.0],
        'radius': [10.0, -10.0],
        'omega': [0.1, 0.1],
        'phase': [2.0, 2.4],
        'climb_rate': -1.0,
    }
)
Z = np.zeros(3)


def hover_ref(p=(0.0, 0.0, 0.0)):
    return Reference(0.0, np.array(p, float), Z, Z, Z, Z)


@pytest.mark.parametrize('variant', ['full-state', 'differentiated'])
def test_hover_equilibrium_gives_weight_and_zero_torque(variant):
    c = GeometricController(GG, V, variant)
    for t in (0.0, 0.002, 0.004):  # the differentiated variant sees the pose at rest
        out = c.step(t, [1.0, 2.0, -3.0], [0, 0, 0, 1], Z, hover_ref((1.0, 2.0, -3.0)), v=Z)
    assert out.thrust == pytest.approx(V.mass * V.gravity, abs=1e-12)
    np.testing.assert_allclose(out.tau, 0.0, atol=1e-12)


def test_attitude_errors_equal_the_literal_small_angle_values():
    # Lee's R (body -> world) is R(Q)^T; a body rolled by a about x has e_R = (sin a, 0, 0)
    a, b = 0.01, 0.02
    Q = rot.from_axis_angle([1, 0, 0], a).reshape(4, 1)
    _, e_R, e_Om = attitude_errors(
        rot.rotation_many(Q), np.eye(3)[:, :, None], Z[:, None], Z[:, None]
    )
    np.testing.assert_allclose(e_R[:, 0], [0.009999833334166664, 0.0, 0.0], atol=1e-16)
    # yawed by b, desired rate Omega_d = e1 at R_d = I: e_Omega = Omega - R^T Omega_d
    Q = rot.from_axis_angle([0, 0, 1], b).reshape(4, 1)
    w = np.array([[0.3], [0.1], [-0.2]])
    _, e_R, e_Om = attitude_errors(
        rot.rotation_many(Q), np.eye(3)[:, :, None], w, np.array([[1.0], [0.0], [0.0]])
    )
    np.testing.assert_allclose(e_R[:, 0], [0.0, 0.0, 0.01999866669333308], atol=1e-16)
    np.testing.assert_allclose(
        e_Om[:, 0], [0.3 - 0.9998000066665778, 0.1 + 0.01999866669333308, -0.2], atol=1e-15
    )


def _state(rng, t):
    r0 = frames.reference_ros_to_paper(HELIX.sample(t))
    return PlantState(
        tuple(r0.p + rng.normal(size=3)),
        tuple(rng.normal(size=3)),
        tuple(rot.normalize(rng.normal(size=4))),
        tuple(rng.normal(size=3)),
    )


def _eval(t, ps):
    r = frames.reference_ros_to_paper(HELIX.sample(t))
    col = lambda x: np.asarray(x, float)[:, None]  # noqa: E731
    return geometric_law(
        GG,
        V,
        col(ps.p),
        col(ps.v),
        col(ps.Q),
        col(ps.omega),
        *(col(x) for x in (r.p, r.v, r.a, r.j, r.s)),
    )


def _flow(t, ps, eps):
    """Move the plant state by eps along (1) under the law's own command."""
    o = _eval(t, ps)
    d = RigidBodyPlant(PlantParams(), ps).derivative(float(o.thrust[0]), tuple(o.tau[:, 0]))
    s = np.array([*ps.p, *ps.v, *ps.Q, *ps.omega]) + eps * np.array(d)
    return t + eps, PlantState(tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:10]), tuple(s[10:13]))


def test_Omega_d_and_its_derivative_equal_finite_differences_along_the_flow():
    rng = np.random.default_rng(3)
    eps = 1e-5
    for _ in range(5):
        t = float(rng.uniform(0, 30))
        ps = _state(rng, t)
        o, op, om = _eval(t, ps), _eval(*_flow(t, ps, eps)), _eval(*_flow(t, ps, -eps))
        R_d = o.aux['R_d'][:, :, 0]
        W = R_d.T @ (op.aux['R_d'][:, :, 0] - om.aux['R_d'][:, :, 0]) / (2 * eps)
        np.testing.assert_allclose(o.omega_d[:, 0], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-7)
        fd = (op.omega_d[:, 0] - om.omega_d[:, 0]) / (2 * eps)
        np.testing.assert_allclose(o.aux['Omega_d_dot'][:, 0], fd, rtol=1e-5, atol=1e-6)


def test_matched_gains_have_the_velocity_free_linearization():
    # attitude: e_R' = e_Omega, J e_Omega' = -k_R e_R - k_Omega e_Omega has the velocity-free
    # loop's eigenvalues (gains.attitude_loop_rates, in q~ = e_R / 2)
    for i, Ji in enumerate(V.inertia):
        A = np.array([[0.0, 1.0], [-GG.k_R[i] / Ji, -GG.k_Omega[i] / Ji]])
        np.testing.assert_allclose(
            np.sort(np.abs(np.linalg.eigvals(A).real)), attitude_loop_rates(G, V)[i], rtol=1e-10
        )
    # position: Table 1's loop has a -3 dB bandwidth of 1.3266 rad/s (a dense frequency scan
    # of its closed-loop transfer function, done apart), and the PD loop matches it
    assert translational_bandwidth(G) == pytest.approx(1.32655, abs=2e-4)
    w = translational_bandwidth(G)
    s = 1j * w
    T = (GG.k_v * s + GG.k_x) / (V.mass * s * s + GG.k_v * s + GG.k_x)
    assert abs(T) == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-6)
    assert GG.k_v / (2.0 * math.sqrt(GG.k_x * V.mass)) == pytest.approx(1.0 / math.sqrt(2.0))
    assert (GG.k_x, GG.k_v) == pytest.approx((1.2462, 2.7344), abs=2e-4)


def test_full_state_converges_from_a_small_offset_in_the_offline_simulator():
    scen = load_scenario(REPO / 'config' / 'hover.yaml')
    gg = GeometricGains.matched(scen.gains, scen.vehicle)
    ctrl = GeometricController(gg, scen.vehicle, 'full-state')  # simulate passes v=
    tr = simulate(
        scen, duration=6.0, control_rate=500.0, plant_rate=500.0, controller=ctrl, supervisor=False
    )
    e = np.linalg.norm(tr.e, axis=1)
    assert tr.diverged_at is None
    assert e[-1] < 0.1 * e[0]
    assert np.linalg.norm(tr.qe[-1]) < 1e-4  # tracking its own R_d


def test_the_full_state_variant_refuses_to_run_without_the_velocity():
    with pytest.raises(ValueError, match='true velocity'):
        GeometricController(GG, V, 'full-state').step(0.0, Z, [0, 0, 0, 1], Z, hover_ref())
    assert GeometricController(GG, V, 'differentiated').needs_velocity is False


def test_differentiated_approaches_full_state_as_the_rate_grows():
    # bare backward difference (tau_v = 0): the velocity error is O(h), so is the difference
    scen = load_scenario(REPO / 'config' / 'paper.yaml')
    slow = Gains.from_dict({**scen.gains.to_dict(), 'k_beta': 20.0, 'k_q': 80.0, 'k_omega': 3.0})
    gg = GeometricGains.matched(slow, scen.vehicle, tau_v=0.0)
    ini = scen.initial.plant_state()
    diffs = []
    for rate in (250.0, 500.0, 1000.0):
        n = int(rate) // 2 + 1  # 0.5 s
        ref = batch.BatchReference.from_trajectories(
            scen.make_trajectory(), np.arange(n) / rate, frames.vec_ros_to_paper
        )
        e = {}
        for variant in ('full-state', 'differentiated'):
            plant = batch.BatchPlant(scen.plant, [ini.p], [ini.v], [ini.Q], [ini.omega])
            ctrl = BatchGeometric(gg, scen.vehicle, 1, variant)
            rec = []
            batch.run(
                ctrl,
                plant,
                ref,
                n,
                1.0 / rate,
                1,
                monitor=lambda k, t, out, pl, alive, rec=rec: rec.append(out.e[:, 0].copy()),
            )
            e[variant] = np.array(rec)
        diffs.append(np.abs(e['full-state'] - e['differentiated']).max())
    assert diffs[0] > diffs[1] > diffs[2] > 0.0
    assert diffs[0] / diffs[2] > 3.0  # ~4 for O(h)


def test_gains_are_validated_with_the_field_named():
    with pytest.raises(ValueError, match='baseline.k_x'):
        GeometricGains(-1.0, 1.0, (1, 1, 1), (1, 1, 1))
    with pytest.raises(ValueError, match='baseline.tau_v'):
        GeometricGains(1.0, 1.0, (1, 1, 1), (1, 1, 1), tau_v=-0.1)
