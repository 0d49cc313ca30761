"""The batched law and plant (core/batch.py) against the one-run forms, run by run."""

import math
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario
from vtol_tracking.core import batch, frames
from vtol_tracking.core import rotation as rot
from vtol_tracking.core.controller import (
    ControllerState,
    VelocityFreeController,
    Xi,
    Xi_dot,
    _first_sign_negative,
    law_reference,
)
from vtol_tracking.core.gains import Gains, Vehicle
from vtol_tracking.core.plant import PlantParams, PlantState, RigidBodyPlant
from vtol_tracking.core.simulate import _Ref, simulate
from vtol_tracking.core.trajectory import from_spec

REPO = Path(__file__).resolve().parents[2]
PAPER = load_scenario(REPO / 'config' / 'paper.yaml')
G, V = Gains(), Vehicle()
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


def random_runs(rng, n, t):
    """n random (state, measurement, reference) points of the paper scenario at times t."""
    refs = [frames.reference_ros_to_paper(HELIX.sample(float(ti))) for ti in t]
    R = {k: np.array([getattr(r, k) for r in refs]) for k in 'pvajs'}
    P = R['p'] + rng.normal(scale=3.0, size=(n, 3))
    Q = rng.normal(size=(n, 4))
    Q /= np.linalg.norm(Q, axis=1)[:, None]
    W = rng.normal(scale=1.0, size=(n, 3))
    X = rng.normal(scale=0.7, size=(n, 15))
    return X, P, Q, W, R


def test_batch_law_equals_law_reference_run_by_run():
    rng = np.random.default_rng(4)
    n = 40
    X, P, Q, W, R = random_runs(rng, n, rng.uniform(0, 40, n))
    T, tau, x_dot, ok = batch.law(G, V, X, P, Q, W, *(R[k] for k in 'pvajs'))
    assert ok.all()
    for i in range(n):
        out, xd = law_reference(
            G, V, ControllerState.from_vector(X[i]), P[i], Q[i], W[i], *(R[k][i] for k in 'pvajs')
        )
        assert T[i] == pytest.approx(out.thrust, rel=1e-12)
        np.testing.assert_allclose(tau[i], out.tau, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(x_dot[i], xd, rtol=1e-10, atol=1e-10)


def test_Xi_and_its_derivative_equal_the_one_run_forms():
    rng = np.random.default_rng(5)
    F, Fd, v = (rng.normal(scale=4.0, size=(3, 20)) for _ in range(3))
    Xb, Xdb, Xdv = batch.Xi(F, 9.8), batch.Xi_dot(F, Fd, 9.8), batch.Xi_dot_times(F, Fd, v, 9.8)
    for i in range(20):
        np.testing.assert_allclose(Xb[:, :, i], Xi(F[:, i], 9.8), atol=1e-14)
        np.testing.assert_allclose(Xdb[:, :, i], Xi_dot(F[:, i], Fd[:, i], 9.8), atol=1e-13)
        np.testing.assert_allclose(Xdv[:, i], Xi_dot(F[:, i], Fd[:, i], 9.8) @ v[:, i], atol=1e-13)


def initial_states(rng, n, p0):
    Q = rng.normal(size=(n, 4))
    Q /= np.linalg.norm(Q, axis=1)[:, None]
    return (
        p0 + rng.normal(scale=4.0, size=(n, 3)),
        rng.normal(scale=2.0, size=(n, 3)),
        Q,
        rng.normal(scale=1.5, size=(n, 3)),
        rng.normal(scale=0.5, size=(n, 15)),
    )


def test_batch_closed_loop_equals_reference_form_and_plant_at_every_step():
    # N runs batched vs the same N runs one by one with law_reference and RigidBodyPlant:
    # thrust, tau, plant and controller states agree to 1e-10 at every step.
    rate, steps, substeps, n = 500.0, 150, 2, 5
    h = 1.0 / rate
    rng = np.random.default_rng(6)
    ref = batch.BatchReference.from_trajectories(
        PAPER.make_trajectory(), np.arange(steps) * h, frames.vec_ros_to_paper
    )
    P, Vv, Q, W, X = initial_states(rng, n, ref.p[0][:, 0])
    ctrl = batch.BatchVelocityFree(PAPER.gains, PAPER.vehicle, n, X)
    plant = batch.BatchPlant(PAPER.plant, P, Vv, Q, W)
    rec = []

    def monitor(k, t, out, pl, alive):
        rec.append((out.thrust.copy(), out.tau.copy(), pl.s.copy(), ctrl.state.T))

    div = batch.run(ctrl, plant, ref, steps, h, substeps, monitor=monitor)
    assert np.isnan(div).all()
    worst = 0.0
    for i in range(n):
        c = VelocityFreeController(
            PAPER.gains, PAPER.vehicle, ControllerState.from_vector(X[i]), fast=False
        )
        pl = RigidBodyPlant(
            PAPER.plant, PlantState(tuple(P[i]), tuple(Vv[i]), tuple(Q[i]), tuple(W[i]))
        )
        for k in range(steps):
            t, s = k * h, pl.flat
            out = c.step(t, s[0:3], s[6:10], s[10:13], _Ref(t, *(r[:, 0] for r in ref.at(k))))
            T, tau, S, Xc = rec[k]
            worst = max(
                worst,
                abs(out.thrust - T[i]),
                np.abs(np.subtract(out.tau, tau[:, i])).max(),
                np.abs(np.subtract(s, S[:, i])).max(),
                np.abs(np.subtract(c.state.as_vector(), Xc[:, i])).max(),
            )
            pl.step(out.thrust, out.tau, h, substeps)
    assert worst < 1e-10


def test_commands_are_identical_for_Q_and_minus_Q_and_random_sign_flips():
    rate, steps, n = 500.0, 60, 4
    h = 1.0 / rate
    rng = np.random.default_rng(7)
    ref = batch.BatchReference.from_trajectories(
        PAPER.make_trajectory(), np.arange(steps) * h, frames.vec_ros_to_paper
    )
    P, Vv, Q, W, X = initial_states(rng, n, ref.p[0][:, 0])
    flips = rng.uniform(size=(steps, n)) < 0.5

    def run(flip):
        ctrl = batch.BatchVelocityFree(PAPER.gains, PAPER.vehicle, n, X)
        plant = batch.BatchPlant(PAPER.plant, P, Vv, Q, W)
        outs = []

        def measure(k, t, p, Qm, w):
            return p, np.where(flips[k] if flip else False, -Qm, Qm), w

        batch.run(
            ctrl,
            plant,
            ref,
            steps,
            h,
            1,
            measure=measure,
            monitor=lambda k, t, out, pl, alive: outs.append((out.thrust, out.tau)),
        )
        return outs

    for (T1, tau1), (T2, tau2) in zip(run(False), run(True)):
        np.testing.assert_array_equal(T1, T2)
        np.testing.assert_array_equal(tau1, tau2)


@pytest.mark.parametrize(
    'Q', [(0, 0, 0, -1), (0.6, 0, 0.8, 0), (-0.6, 0, 0.8, 0), (0, 0, -1, 0), (0, 0.6, -0.8, 0)]
)
def test_first_sample_sign_rule_equals_the_controllers(Q):
    Q = np.array(Q, dtype=float)
    assert batch.first_sign_negative(Q.reshape(4, 1))[0] == _first_sign_negative(Q)


def test_batch_plant_equals_rigid_body_plant_with_limits():
    rng = np.random.default_rng(8)
    n = 12
    params = PlantParams(
        mass=2.0,
        inertia=(0.1, 0.12, 0.05),
        gravity=9.81,
        max_thrust=30.0,
        max_torque=(1.0, 0.5, 0.0),
    )
    P, Vv, Q, W, _ = initial_states(rng, n, np.zeros(3))
    bp = batch.BatchPlant(params, P, Vv, Q, W)
    singles = [
        RigidBodyPlant(params, PlantState(tuple(P[i]), tuple(Vv[i]), tuple(Q[i]), tuple(W[i])))
        for i in range(n)
    ]
    for _ in range(20):
        T = rng.uniform(-5, 40, n)  # some below 0, some above the limit
        tau = rng.normal(scale=1.0, size=(n, 3))
        sat = bp.step(T, tau, 0.004, 3)
        for i, sp in enumerate(singles):
            assert sp.step(T[i], tau[i], 0.004, 3) == bool(sat[i])
            np.testing.assert_allclose(bp.s[:, i], sp.flat, rtol=1e-12, atol=1e-12)
    assert [sp.saturation_count for sp in singles] == bp.saturation_count.tolist()


def test_a_run_does_not_depend_on_batch_size_or_position():
    # the property that makes workers and shards give the same bits
    rate, steps = 500.0, 80
    h = 1.0 / rate
    rng = np.random.default_rng(9)
    ref = batch.BatchReference.from_trajectories(
        PAPER.make_trajectory(), np.arange(steps) * h, frames.vec_ros_to_paper
    )
    P, Vv, Q, W, X = initial_states(rng, 7, ref.p[0][:, 0])

    def final(idx):
        ctrl = batch.BatchVelocityFree(PAPER.gains, PAPER.vehicle, len(idx), X[idx])
        plant = batch.BatchPlant(PAPER.plant, P[idx], Vv[idx], Q[idx], W[idx])
        batch.run(ctrl, plant, ref, steps, h, 2)
        return plant.s, ctrl.state.T

    s_all, x_all = final(np.arange(7))
    s_sub, x_sub = final(np.array([5, 2]))
    np.testing.assert_array_equal(s_sub, s_all[:, [5, 2]])
    np.testing.assert_array_equal(x_sub, x_all[:, [5, 2]])
    s_one, _ = final(np.array([3]))
    np.testing.assert_array_equal(s_one[:, 0], s_all[:, 3])


def test_a_diverging_run_is_retired_at_the_single_run_time_and_the_others_go_on():
    # 200 Hz: Table 1's gains diverge (docs/derivation.md §6, h lambda_max = 3.75 > 2); the
    # batch reports the time simulate does.
    single = simulate(PAPER, duration=0.5, control_rate=200.0, plant_rate=1000.0, supervisor=False)
    assert single.diverged_at is not None
    h, steps = 1.0 / 200.0, 101
    ref = batch.BatchReference.from_trajectories(
        PAPER.make_trajectory(), np.arange(steps) * h, frames.vec_ros_to_paper
    )
    ini = PAPER.initial.plant_state()
    plant = batch.BatchPlant(PAPER.plant, [ini.p] * 2, [ini.v] * 2, [ini.Q] * 2, [ini.omega] * 2)
    ctrl = batch.BatchVelocityFree(PAPER.gains, PAPER.vehicle, 2)
    div = batch.run(ctrl, plant, ref, steps, h, 5)
    assert div.tolist() == pytest.approx([single.diverged_at] * 2)
    # and a run poisoned by a nan pose fails alone, leaving its neighbour bit-identical
    steps = 50
    ref = batch.BatchReference.from_trajectories(
        PAPER.make_trajectory(), np.arange(steps) * 2e-3, frames.vec_ros_to_paper
    )

    def go(poison):
        plant = batch.BatchPlant(
            PAPER.plant, [ini.p] * 2, [ini.v] * 2, [ini.Q] * 2, [ini.omega] * 2
        )
        ctrl = batch.BatchVelocityFree(PAPER.gains, PAPER.vehicle, 2)

        def measure(k, t, p, Q, w):
            if poison and k == 10:
                p = p.copy()
                p[0, 1] = math.nan
            return p, Q, w

        return batch.run(ctrl, plant, ref, steps, 2e-3, 2, measure=measure), plant.s

    (d0, s0), (d1, s1) = go(False), go(True)
    assert np.isnan(d0).all() and np.isnan(d1[0]) and d1[1] == pytest.approx(11 * 2e-3)
    np.testing.assert_array_equal(s0[:, 0], s1[:, 0])


def test_vectorized_rotation_forms_equal_the_one_run_forms():
    rng = np.random.default_rng(10)
    Q = rng.normal(size=(4, 30))
    Q /= np.linalg.norm(Q, axis=0)
    Q[:, 0], Q[:, 1] = (1.0, 0, 0, 0), (0, 0, 1.0, 0)  # eta = 0: Shepperd's other branches
    P, w = rng.normal(size=(4, 30)), rng.normal(size=(3, 30))
    R = rot.rotation_many(Q)
    back = rot.from_rotation_many(R)
    for i in range(30):
        np.testing.assert_allclose(R[:, :, i], rot.rotation(Q[:, i]), atol=1e-15)
        np.testing.assert_allclose(
            rot.multiply_many(Q, P)[:, i], rot.multiply(Q[:, i], P[:, i]), atol=1e-15
        )
        np.testing.assert_allclose(
            rot.kinematics_many(Q, w)[:, i], rot.kinematics(Q[:, i], w[:, i]), atol=1e-15
        )
        sign = 1.0 if Q[3, i] >= 0 else -1.0
        np.testing.assert_allclose(back[:, i], sign * Q[:, i], atol=1e-14)
