"""The realistic run of issue 7 section 6, offline: config/mocap_200hz.yaml (a 1.5 kg quadrotor,
its limits, gains certified at 200 Hz) with a 200 Hz pose of 1 mm / 0.2 deg noise and 5 ms
latency, a gyro with 0.005 rad/s noise and a 0.002 rad/s bias, a 10 % mass error, and a 500 ms
pose dropout, through core.simulate and the supervisor (bench/bench_realistic.py prints the
figures). Each figure is held against a closed form or an independent linear model:

* the position error floor: the attitude noise tilts the vehicle (it levels the *measured*
  attitude), and the linearized position loop filters g times that tilt;
* the torque noise: the linearized sampled attitude loop driven by the pose and gyro noise;
* a mass error: the law has no integral action, its steady offset solves (21), (22), (34);
* a dropout: HOLD after failsafe.pose_timeout; until then the last thrust is held and the
  attitude the law last asked for, with the body rate damped on the gyro.

The position loop is slow (slowest mode 0.23 1/s), so four runs last 22-25 s: at 200 Hz that
is 5000 steps, with one RK4 step each (about a second).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario
from vtol_tracking.core.faults import FaultConfig, FaultSources, PoseOutage
from vtol_tracking.core.gains import Limits
from vtol_tracking.core.metrics import norms, settle_time
from vtol_tracking.core.simulate import simulate

linalg = pytest.importorskip('scipy.linalg')

CFG = Path(__file__).resolve().parents[2] / 'config' / 'mocap_200hz.yaml'
SCEN = load_scenario(CFG)
RATE = SCEN.control_rate
H = 1.0 / RATE
G = SCEN.gains
SIGMA_P, SIGMA_A, LATENCY = 1e-3, math.radians(0.2), 5e-3  # m, rad, s
SIGMA_G, BIAS = 5e-3, 2e-3  # rad/s
SENSORS = FaultConfig(
    seed=6,
    pose_position_noise=SIGMA_P,
    pose_attitude_noise=SIGMA_A,
    pose_latency=LATENCY,
    gyro_noise=SIGMA_G,
    gyro_bias=(BIAS, BIAS, BIAS),
)
HOVER = {'type': 'hover', 'position': [0.0, 0.0, 1.2]}  # the figure eight's centre (ROS, m)
K_Q = G.k_q + G.k_Omega * G.k_beta  # attitude stiffness of the linearized loop, per q~
# one RK4 step per control period (the config's 1 kHz takes 5): the torque is held over the
# period, so the plant's ODE is smooth there and RK4 at h = 5 ms is exact to ~(h w_n)^5 / 120
PLANT_RATE = RATE


def k_w(J: float) -> float:
    """Rate damping of the linearized attitude loop on an axis of inertia J (kg m^2)."""
    return 0.5 * J * G.k_beta + G.k_Omega


def sources(faults, outage=None) -> FaultSources:
    src = FaultSources.from_config(faults, RATE) if faults is not None else FaultSources()
    if outage is not None:
        src.pose = PoseOutage([outage], src.pose)
    return src


DURATION = 25.0  # s of the noisy runs; their statistics are taken over t >= WINDOW
WINDOW = 10.0


@pytest.fixture(scope='module')
def noisy_run():
    """The figure eight of the config with the section 6 sensors (true mass)."""
    return simulate(SCEN, duration=DURATION, plant_rate=PLANT_RATE, faults=sources(SENSORS))


@pytest.fixture(scope='module')
def late_run():
    """The same with the pose latency alone: the deterministic part of the noisy run (the figure
    eight's start from rest, and the first 5 ms without a pose, at zero thrust)."""
    late = FaultConfig(pose_latency=LATENCY)
    return simulate(SCEN, duration=DURATION, plant_rate=PLANT_RATE, faults=sources(late))


def position_floor() -> float:
    """Predicted RMS |e| (m) of the steady noisy run: attitude noise plus gyro bias.

    Near hover the vehicle levels its measured attitude, so below the attitude loop's
    bandwidth (45 rad/s) its true tilt is minus the attitude noise: per horizontal axis a white
    acceleration g n of two-sided density g^2 sigma_a^2 h. The position loop, linearized
    (e'' = F + d with F of (21), theta of (22), psi of (34); x = (e, e', theta, theta', psi)),
    turns it into var(e) from the Lyapunov equation. The gyro bias b tilts the vehicle by
    2 K_w b / K_q at rest (torque balance), a static error d (1/k_p + 1/k_theta1) per axis with
    d = g 2 K_w b / K_q. Gyro noise and position noise add < 1 % of the variance.
    """
    kp, kd, lam, k1, k2 = G.k_p, G.k_d, G.lam, G.k_theta1, G.k_theta2
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, -k1, -k2, 0.0],
            [0.0, 0.0, 0.0, 1.0, 0.0],
            [kp + kd, 0.0, -k1 - kp - kd, -k2, -kd],
            [lam, 0.0, -lam, 0.0, -lam],
        ]
    )
    B = np.array([[0.0], [1.0], [0.0], [0.0], [0.0]])
    g = SCEN.plant.gravity
    P = linalg.solve_continuous_lyapunov(A, -((g * SIGMA_A) ** 2) * H * (B @ B.T))
    J = SCEN.plant.inertia[0]
    e_bias = g * 2.0 * k_w(J) * BIAS / K_Q * (1.0 / kp + 1.0 / k1)
    return math.sqrt(2.0 * P[0, 0] + 2.0 * e_bias**2)


def test_the_noisy_run_settles_and_its_error_is_the_floor_the_attitude_noise_sets(
    noisy_run, late_run
):
    tr = noisy_run
    assert tr.diverged_at is None and set(np.unique(tr.mode)) <= {'WAITING', 'TRACKING'}
    # the exact run settles at 9 s (the figure eight starts from rest); ~1 cm of noise and the
    # first 5 ms without a pose (latency) add little
    assert settle_time(tr.t, tr.e, 0.05) < 15.0
    late = tr.t >= WINDOW
    noise = tr.e - late_run.e  # the noise-driven part (the loop is near-linear about the track)
    rms = math.sqrt(np.mean(norms(noise[late]) ** 2))
    floor = position_floor()
    assert floor == pytest.approx(9.6e-3, rel=0.02)  # the arithmetic of the docstring
    # 15 s hold ~3 correlation times of the slowest mode: an RMS within a factor 2 (seeds 1-6
    # give 0.7 - 1.5)
    assert 0.5 * floor < rms < 2.0 * floor, (rms, floor)
    # and it is the floor: about 1 cm, against 1 mm of position noise
    assert math.sqrt(np.mean(norms(tr.e[late]) ** 2)) > 5.0 * SIGMA_P


def torque_std_linear(J: float) -> float:
    """Std (N m) of the torque on one axis from the linearized sampled attitude loop.

    Per axis: angle phi, rate w; tau_k = -(K_q / 2)(phi_{k-1} + n_{k-1}) - K_w (w_k + v_k)
    (q~ = phi / 2; the pose one period late, the gyro fresh); tau held over h (zero-order
    hold): w' = tau / J. n, v white with std sigma_a, sigma_g. Discrete Lyapunov equation on
    x = (phi_k, w_k, phi_{k-1}, n_{k-1}).
    """
    a, kw, c = K_Q / 2.0, k_w(J), H * H / (2.0 * J)
    C = np.array([0.0, -kw, -a, -a])  # tau = C x + D nu, nu = (n_k, v_k)
    D = np.array([0.0, -kw])
    A = np.array([[1.0, H, 0, 0], [0, 1.0, 0, 0], [1.0, 0, 0, 0], [0, 0, 0, 0]])
    A[0] += c * C
    A[1] += (H / J) * C
    Bn = np.zeros((4, 2))
    Bn[3, 0] = 1.0
    Bn[0] += c * D
    Bn[1] += (H / J) * D
    S = np.diag([SIGMA_A**2, SIGMA_G**2])
    P = linalg.solve_discrete_lyapunov(A, Bn @ S @ Bn.T)
    return math.sqrt(C @ P @ C + D @ S @ D)


def test_the_torque_noise_is_what_the_linearized_attitude_loop_predicts(noisy_run):
    tr = noisy_run
    late = tr.t >= WINDOW
    std = tr.tau[late].std(axis=0)
    pred = np.array([torque_std_linear(J) for J in SCEN.plant.inertia])
    # no torque can be quieter than its share of the current attitude noise, K_q sigma_a / 2
    assert np.all(std > K_Q * SIGMA_A / 2.0)
    np.testing.assert_allclose(std, pred, rtol=0.1)
    assert float(np.sqrt(np.mean(norms(tr.tau[late]) ** 2))) == pytest.approx(
        float(np.linalg.norm(pred)), rel=0.1
    )


def test_the_saturated_fraction_is_the_share_of_commands_on_a_limit():
    tight = Limits(min_thrust=0.5, max_thrust=30.0, max_torque=(0.15, 0.15, 0.15))
    sc = dataclasses.replace(SCEN, supervisor=dataclasses.replace(SCEN.supervisor, limits=tight))
    tr = simulate(sc, duration=3.0, faults=sources(SENSORS))
    s = tr.supervisor
    frac = s['saturated'] / s['steps']
    # an independent count: rows whose command sits exactly on a limit (the clip sets it there)
    lim = np.array(tight.max_torque)
    on_limit = (
        (tr.thrust == tight.min_thrust)
        | (tr.thrust == tight.max_thrust)
        | np.any(np.abs(tr.tau) == lim, axis=1)
    )
    assert s['steps'] == tr.t.size
    assert 0.0 < frac < 1.0 and s['saturated'] == int(on_limit.sum())
    assert np.all(np.abs(tr.tau) <= lim) and tr.thrust.max() <= tight.max_thrust
    # the noise torque has std ~0.12 N m per axis: a 0.15 N m limit clips a fair share
    assert 0.2 < frac < 0.9


@pytest.mark.parametrize('ratio', [1.1, 0.9])
def test_a_mass_error_leaves_the_closed_form_offset_the_law_has_no_integral_action(ratio):
    """Plant mass = ratio x the model's. At rest F = -D e3 (paper frame, z down) with
    D = g (m / m_hat - 1); (21) gives tanh(theta_3) = D / k_theta1, (22) with psi = xi (34)
    gives xi_3 = D / k_p, and e_3 = xi_3 + theta_3 (15): a heavier vehicle hangs below."""
    sc = dataclasses.replace(
        SCEN,
        trajectory=HOVER,
        plant=dataclasses.replace(SCEN.plant, mass=ratio * SCEN.vehicle.mass),
    )
    # the law's property: the bare law
    tr = simulate(sc, duration=22.0, plant_rate=PLANT_RATE, supervisor=False)
    D = SCEN.plant.gravity * (ratio - 1.0)
    e_z = -(D / G.k_p + math.atanh(D / G.k_theta1))  # ROS z up
    assert abs(e_z) == pytest.approx(4.05, abs=0.01)  # 10 % of m g costs metres at k_p = 0.3
    # 5 % off at 10 s; the slowest mode (0.23 1/s) takes that below 0.5 % by 21 s
    last = tr.t >= 21.0
    assert np.mean(tr.e[last, 2]) == pytest.approx(e_z, rel=0.02)
    assert np.sign(tr.e[-1, 2]) == -np.sign(ratio - 1.0)
    assert np.max(np.abs(tr.e[last, :2])) < 1e-3
    # the thrust is the true weight: m_hat |g e3 - F| = m_hat (g + D) = m g (settling as e_z)
    assert np.mean(tr.thrust[last]) == pytest.approx(sc.plant.mass * sc.plant.gravity, rel=5e-3)


T_D, DROP = 2.0, 0.5  # s: the outage of the captures in [T_D, T_D + DROP)


@pytest.fixture(scope='module')
def dropout_run():
    sc = dataclasses.replace(SCEN, trajectory=HOVER)
    return simulate(
        sc, duration=T_D + DROP + 11.0, plant_rate=PLANT_RATE, faults=sources(SENSORS, (T_D, DROP))
    )


def test_a_500_ms_dropout_holds_at_pose_timeout_and_tracks_again_when_the_pose_is_back(
    dropout_run,
):
    tr = dropout_run
    f = SCEN.supervisor.failsafe
    ch = np.nonzero(tr.mode[1:] != tr.mode[:-1])[0] + 1
    changes = [(tr.t[i], tr.mode[i]) for i in ch if tr.t[i] > 0.5]
    assert [m for _, m in changes] == ['HOLD', 'TRACKING']  # 0.5 s < pose_timeout + hold_time
    last_pose = T_D - H + LATENCY  # the last capture before the outage, delivered late
    assert changes[0][0] == pytest.approx(last_pose + f.pose_timeout, abs=1.5 * H)
    assert changes[1][0] == pytest.approx(T_D + DROP + LATENCY, abs=1.5 * H)
    assert tr.supervisor['reinitialized'] == 1
    lim = SCEN.supervisor.limits
    ok = tr.mode != 'WAITING'
    assert np.all(np.isfinite(tr.thrust)) and np.all(np.isfinite(tr.tau))
    assert np.all((tr.thrust[ok] >= lim.min_thrust) & (tr.thrust[ok] <= lim.max_thrust))
    assert np.all(np.abs(tr.tau) <= np.array(lim.max_torque))
    n = norms(tr.e)
    back = changes[1][0]
    before = n[(tr.t > T_D - 1.0) & (tr.t < T_D)].max()
    # hovering, the vehicle coasts through the outage on a held or level attitude: the 0.2 deg
    # attitude noise tilts it by ~4 mm in 0.5 s (g tan(0.2 deg) t^2 / 2); 3 cm is a wide bound
    # (holding the law's last torque instead spun it up and cost ~1 m)
    peak = n[tr.t >= T_D].max()
    assert peak < before + 0.03, (peak, before)
    # ... and the loop takes it back to its noise floor (~1 cm; slowest mode 0.23 1/s)
    end = n[tr.t >= back + 10.0]
    assert end.max() < 0.05, end.max()


def test_until_hold_the_thrust_is_held_and_the_body_rate_damped(dropout_run):
    """Between the last pose and HOLD the timer path holds the last thrust and the law's last
    desired attitude on the gyro, the body rate damped: the rate does not run away. Holding
    the last torque (noise of ~0.1 N m) instead would change it by tau n h / J (~0.8 rad/s)."""
    tr = dropout_run
    i_last = int(np.nonzero(~tr.pose_missing & (tr.t < T_D + DROP))[0][-1])
    i_hold = int(np.nonzero(tr.mode == 'HOLD')[0][0])
    n_held = i_hold - i_last
    f = SCEN.supervisor.failsafe
    assert n_held == pytest.approx(f.pose_timeout * RATE, abs=1)
    assert np.all(tr.thrust[i_last:i_hold] == tr.thrust[i_last])
    assert not np.all(tr.tau[i_last + 1 : i_hold] == tr.tau[i_last])
    held_torque_dw = np.linalg.norm(tr.tau[i_last] * n_held * H / np.array(SCEN.plant.inertia))
    assert held_torque_dw > 0.1  # rad/s: what the held torque would have done
    w = np.linalg.norm(tr.omega[i_last:i_hold], axis=1)
    assert w.max() < w[0] + 0.25 * held_torque_dw, (w.max(), w[0], held_torque_dw)
