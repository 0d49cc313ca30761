"""Fault sources: each fault does what it says (statistics at fixed seeds); runs repeat bitwise."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario, parameters_from_yaml, scenario_from_parameters
from vtol_tracking.core import rotation as rot
from vtol_tracking.core.faults import (
    FaultConfig,
    FaultSources,
    GyroSensor,
    PoseOutage,
    PoseSensor,
    Wind,
)
from vtol_tracking.core.simulate import simulate

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / 'config' / 'paper.yaml'
Q_TRUE = tuple(rot.normalize([0.1, -0.3, 0.2, 0.9]).tolist())
P_TRUE = (1.0, -2.0, 3.0)


def stream(cfg, n, rate=200.0, moving=False):
    """Feed n steps of a (possibly moving) true pose; returns (sensor, outputs, truths)."""
    s = PoseSensor(cfg, rate)
    outs, truth = [], []
    for k in range(n):
        t = k / rate
        p = (P_TRUE[0] + t, P_TRUE[1], P_TRUE[2]) if moving else P_TRUE
        truth.append(p)
        outs.append(s.measure(t, p, Q_TRUE))
    return s, outs, truth


def runs_of_none(outs):
    runs, r = [], 0
    for o in outs:
        if o is None:
            r += 1
        elif r:
            runs.append(r)
            r = 0
    return runs


def test_everything_is_off_by_default_and_the_pose_passes_through():
    cfg = FaultConfig()
    assert not cfg.enabled and not cfg.pose_faulty and not cfg.gyro_faulty and not cfg.windy
    _, outs, _ = stream(cfg, 50)
    assert all(o is not None and o.p == P_TRUE and o.Q == Q_TRUE for o in outs)
    src = FaultSources.from_config(cfg, 200.0)
    assert src.pose is None and src.gyro is None and src.wind is None


def test_position_and_attitude_noise_have_the_configured_std():
    cfg = FaultConfig(seed=1, pose_position_noise=0.002, pose_attitude_noise=math.radians(0.5))
    n = 6000  # a sample std's relative error is ~1/sqrt(2n) = 0.9 %: rtol 0.04 is 4.4 sigma
    _, outs, _ = stream(cfg, n)
    dp = np.array([o.p for o in outs]) - P_TRUE
    dphi = rot.log(rot.multiply(rot.inverse(Q_TRUE), [o.Q for o in outs]))  # all at once
    np.testing.assert_allclose(dp.std(axis=0), 0.002, rtol=0.04)
    np.testing.assert_allclose(dphi.std(axis=0), math.radians(0.5), rtol=0.04)
    assert np.all(np.abs(dp.mean(axis=0)) < 4 * 0.002 / math.sqrt(n))
    assert np.all(np.abs(dphi.mean(axis=0)) < 4 * math.radians(0.5) / math.sqrt(n))


@pytest.mark.parametrize(
    'latency,rate,steps', [(0.015, 200.0, 3), (0.0124, 200.0, 2), (0.005, 500.0, 3)]
)
def test_latency_delays_by_whole_control_periods_rounded_half_up(latency, rate, steps):
    s, outs, truth = stream(FaultConfig(pose_latency=latency), 40, rate, moving=True)
    assert s.delay_steps == steps and s.latency == pytest.approx(steps / rate)
    assert outs[:steps] == [None] * steps
    for k in range(steps, 40):
        assert outs[k].k == k - steps and outs[k].t == pytest.approx((k - steps) / rate)
        assert outs[k].p == truth[k - steps]


def test_pose_rate_decimates_to_the_configured_rate():
    s, outs, _ = stream(FaultConfig(pose_rate=100.0), 1000, 500.0)
    got = [k for k, o in enumerate(outs) if o is not None]
    assert got == list(range(0, 1000, 5))
    _, outs, _ = stream(
        FaultConfig(pose_rate=200.0), 1000, 500.0
    )  # 2.5 steps apart: 2, 3, 2, 3, ...
    got = [k for k, o in enumerate(outs) if o is not None]
    assert len(got) == 400 and set(np.diff(got)) == {2, 3}
    assert got[:5] == [0, 3, 5, 8, 10]  # the first control step at or after each 5 ms instant
    with pytest.raises(ValueError, match='faults.pose_rate'):
        PoseSensor(FaultConfig(pose_rate=600.0), 500.0)


@pytest.mark.parametrize('burst', [1, 5])
def test_dropouts_come_in_bursts_of_the_configured_length_and_probability(burst):
    p = 0.02
    s, outs, _ = stream(
        FaultConfig(seed=3, pose_dropout_probability=p, pose_dropout_burst=burst), 100000
    )
    runs = runs_of_none(outs)
    assert all(r % burst == 0 for r in runs)  # bursts are whole (back-to-back ones add up)
    n_bursts = sum(r // burst for r in runs)
    eligible = len(outs) - n_bursts * (burst - 1)  # samples where a burst could start
    assert n_bursts / eligible == pytest.approx(p, rel=0.06)
    dropped = sum(o is None for o in outs)
    assert dropped / len(outs) == pytest.approx(p * burst / (1 - p + p * burst), rel=0.06)
    assert s.counts['dropped'] == dropped and s.status in ('ok', 'dropped')


def test_outliers_have_the_configured_size_and_rate():
    cfg = FaultConfig(
        seed=4, pose_outlier_probability=0.05, pose_outlier_position=0.5, pose_outlier_attitude=0.3
    )
    s, outs, _ = stream(cfg, 20000)
    jumps = np.linalg.norm(np.subtract([o.p for o in outs], P_TRUE), axis=1)
    angles = np.linalg.norm(
        rot.log(rot.multiply(rot.inverse(Q_TRUE), [o.Q for o in outs])), axis=1
    )
    flagged = np.array([o.outlier for o in outs])
    np.testing.assert_allclose(jumps[flagged], 0.5, atol=1e-12)
    np.testing.assert_allclose(angles[flagged], 0.3, atol=1e-9)
    assert np.all(jumps[~flagged] == 0.0) and np.all(angles[~flagged] < 1e-12)
    assert flagged.mean() == pytest.approx(0.05, rel=0.1) and s.counts['outliers'] == flagged.sum()


def test_gyro_bias_mean_noise_std_and_random_walk_increments():
    cfg = FaultConfig(seed=5, gyro_noise=0.01, gyro_bias=(0.002, -0.001, 0.003))
    g = GyroSensor(cfg, 500.0)
    w = (0.5, -0.2, 0.1)
    err = np.array([g.measure(w) for _ in range(50000)]) - w
    np.testing.assert_allclose(
        err.mean(axis=0), (0.002, -0.001, 0.003), atol=4 * 0.01 / math.sqrt(50000)
    )
    np.testing.assert_allclose(err.std(axis=0), 0.01, rtol=0.03)
    rw = GyroSensor(FaultConfig(seed=5, gyro_bias_random_walk=0.02), 500.0)
    walk = np.array([rw.measure((0.0, 0.0, 0.0)) for _ in range(50000)])
    np.testing.assert_allclose(
        np.diff(walk, axis=0).std(axis=0), 0.02 * math.sqrt(1 / 500), rtol=0.03
    )


def test_wind_mean_gust_std_and_time_constant():
    T, sigma, rate = 0.5, 2.0, 200.0
    w = Wind(
        FaultConfig(
            seed=6, wind_force=(1.0, -3.0, 0.5), wind_gust_sigma=sigma, wind_gust_time_constant=T
        ),
        rate,
    )
    F = np.array([w.force() for _ in range(200000)])
    gust = F - (1.0, -3.0, 0.5)
    n_eff = len(F) / (2 * T * rate)  # samples per correlation time ~ independent
    np.testing.assert_allclose(F.mean(axis=0), (1.0, -3.0, 0.5), atol=4 * sigma / math.sqrt(n_eff))
    np.testing.assert_allclose(gust.std(axis=0), sigma, rtol=0.06)
    g = gust - gust.mean(axis=0)
    for lag_s in (0.05, T):
        m = int(round(lag_s * rate))
        rho = (g[:-m] * g[m:]).mean(axis=0) / g.var(axis=0)
        np.testing.assert_allclose(rho, math.exp(-lag_s / T), atol=0.04)
    m = 10
    rho = float(((g[:-m] * g[m:]).mean(axis=0) / g.var(axis=0)).mean())
    assert -m / rate / math.log(rho) == pytest.approx(T, rel=0.1)  # fitted time constant


ALL = FaultConfig(
    seed=11,
    pose_position_noise=1e-3,
    pose_attitude_noise=3e-3,
    pose_latency=0.004,
    pose_rate=250.0,
    pose_dropout_probability=0.01,
    pose_dropout_burst=3,
    pose_outlier_probability=0.002,
    pose_outlier_position=0.05,
    pose_outlier_attitude=0.02,
    gyro_noise=0.005,
    gyro_bias=(0.002, 0.002, -0.001),
    gyro_bias_random_walk=0.001,
    wind_force=(0.5, 0.0, 0.0),
    wind_gust_sigma=0.3,
    wind_gust_time_constant=0.5,
)


def test_a_run_with_every_fault_repeats_bit_for_bit_and_another_seed_differs():
    scen = load_scenario(REPO / 'config' / 'mocap_200hz.yaml')
    a, b = (simulate(scen, duration=2.0, control_rate=500.0, faults=ALL) for _ in range(2))
    c = simulate(scen, duration=2.0, control_rate=500.0, faults=dataclasses.replace(ALL, seed=12))
    assert a.diverged_at is None and a.pose_missing.any()
    for key, va in a.series().items():
        nan_ok = va.dtype.kind == 'f'
        assert np.array_equal(va, b.series()[key], equal_nan=nan_ok), key
    assert a.mode is not None and (a.mode == b.mode).all()  # supervised: mocap_200hz has limits
    assert not np.array_equal(a.e, c.e)


def test_one_source_does_not_change_another_sources_draws():
    scen = load_scenario(REPO / 'config' / 'mocap_200hz.yaml')
    gyro_only = FaultConfig(seed=2, gyro_noise=0.01)
    everything = dataclasses.replace(
        ALL,
        seed=2,
        gyro_noise=0.01,
        gyro_bias=(0.0, 0.0, 0.0),
        gyro_bias_random_walk=0.0,
        pose_rate=0.0,
        pose_dropout_probability=0.0,
        pose_latency=0.0,
    )
    a = simulate(scen, duration=1.0, control_rate=200.0, faults=gyro_only)
    b = simulate(scen, duration=1.0, control_rate=200.0, faults=everything)
    assert not np.allclose(a.omega, b.omega)  # the runs differ...
    np.testing.assert_allclose(
        a.omega_measured - a.omega, b.omega_measured - b.omega, atol=1e-12
    )  # ...not the gyro
    # within the pose source, dropouts do not shift the noise of the samples that get through
    _, x, _ = stream(FaultConfig(seed=9, pose_position_noise=0.01), 500)
    _, y, _ = stream(
        FaultConfig(seed=9, pose_position_noise=0.01, pose_dropout_probability=0.2), 500
    )
    kept = [k for k, o in enumerate(y) if o is not None]
    assert 300 < len(kept) < 480 and all(x[k].p == y[k].p for k in kept)


def test_a_dropped_pose_holds_the_last_thrust_and_the_laws_last_attitude():
    """A dropped pose is answered with the last thrust and the torque that holds the law's last
    Q_d on the gyro: tau = -k_R q~ - k_w w + w x J w with Q~ = Q_d^-1 Q, Q the last pose's
    attitude propagated by the gyro samples since (each held over its period). Written out
    here with scipy rotations, not the package's quaternions."""
    from scipy.spatial.transform import Rotation

    from vtol_tracking.core.failsafe import level_gains

    scen = load_scenario(PAPER)
    tr = simulate(
        scen,
        duration=1.0,
        control_rate=500.0,
        faults=FaultConfig(seed=1, pose_dropout_probability=0.05, pose_dropout_burst=4),
        output_frame='paper',
    )
    miss = np.flatnonzero(tr.pose_missing)
    assert len(miss) > 20 and miss[0] > 0
    assert np.all(np.isnan(tr.omega_measured[miss]))  # no rate went to the law
    h = 1.0 / 500.0
    J = np.array(scen.vehicle.inertia)
    k_R, k_w = (np.array(k) for k in level_gains(J, scen.supervisor.failsafe))
    lim = scen.supervisor.limits
    for k in miss:
        j = k - 1
        while tr.pose_missing[j]:
            j -= 1  # the last answered sample of the burst
        assert tr.thrust[k] == tr.thrust[j]
        # exact sensors: the pose and gyro samples are the true attitude and rate
        R = Rotation.from_quat(tr.q[j])
        for i in range(j, k):
            R = R * Rotation.from_rotvec(tr.omega[i] * h)
        w = tr.omega[k]
        qt = (Rotation.from_quat(tr.q_d[j]).inv() * R).as_quat()
        qt = qt if qt[3] >= 0.0 else -qt
        tau = -k_R * qt[:3] - k_w * w + np.cross(w, J * w)
        tau = np.clip(tau, -np.array(lim.max_torque), np.array(lim.max_torque))
        np.testing.assert_allclose(tr.tau[k], tau, rtol=1e-9, atol=1e-12)


def test_latency_in_the_loop_steps_the_controller_on_the_delayed_pose():
    from vtol_tracking.core.controller import VelocityFreeController
    from vtol_tracking.core.frames import reference_ros_to_paper

    scen = load_scenario(PAPER)
    L, rate = 3, 500.0
    tr = simulate(
        scen,
        duration=0.2,
        control_rate=rate,
        faults=FaultConfig(pose_latency=L / rate),
        output_frame='paper',
    )
    ctrl = VelocityFreeController(scen.gains, scen.vehicle)
    traj = scen.make_trajectory()
    for k in range(L, len(tr.t)):
        j = k - L
        out = ctrl.step(
            tr.t[j], tr.p[j], tr.q[j], tr.omega[k], reference_ros_to_paper(traj.sample(tr.t[j]))
        )
        assert out.thrust == pytest.approx(tr.thrust[k], rel=1e-9), k
    assert np.all(tr.thrust[:L] == 0.0) and tr.pose_missing[:L].all()  # nothing arrived yet


def test_wind_pushes_the_plant_with_the_configured_force():
    scen = load_scenario(PAPER)
    calm = simulate(scen, duration=0.5, control_rate=500.0, output_frame='paper')
    windy = simulate(
        scen,
        duration=0.5,
        control_rate=500.0,
        output_frame='paper',
        faults=FaultConfig(wind_force=(0.0, 0.0, 3.0)),
    )  # 3 N up (ENU) = -3 N paper z
    dz = windy.p[:, 2] - calm.p[:, 2]
    assert dz[-1] < 0.0  # pushed up: paper z decreases
    # early on the controller has hardly reacted: dz ~ -(1/2) (F/m) t^2
    i = windy.at(0.05)
    assert dz[i] == pytest.approx(-0.5 * (3.0 / 3.0) * windy.t[i] ** 2, rel=0.05)


@pytest.mark.parametrize(
    'kw,needle',
    [
        ({'pose_position_noise': -1.0}, 'faults.pose_position_noise'),
        ({'pose_dropout_probability': 1.0}, 'faults.pose_dropout_probability'),
        ({'pose_dropout_burst': 0}, 'faults.pose_dropout_burst'),
        ({'pose_dropout_burst': 2.5}, 'faults.pose_dropout_burst'),
        ({'seed': -1}, 'faults.seed'),
        ({'gyro_bias': (0.1, 0.2)}, 'faults.gyro_bias'),
        ({'wind_gust_time_constant': 0.0}, 'faults.wind_gust_time_constant'),
        ({'pose_outlier_attitude': 4.0}, 'faults.pose_outlier_attitude'),
    ],
)
def test_bad_fault_parameters_are_rejected_naming_them(kw, needle):
    with pytest.raises(ValueError, match=needle.replace('.', r'\.')):
        FaultConfig(**kw)


def test_the_yaml_faults_section_reaches_the_scenario_and_is_validated():
    flat = parameters_from_yaml(PAPER)
    flat.update(
        {
            'faults.seed': 7,
            'faults.pose_latency': 0.005,
            'faults.gyro_bias': [0.001, 0.0, 0.0],
            'faults.wind_force': [1.0, 2.0, 0.0],
        }
    )
    f = scenario_from_parameters(flat).faults
    assert (f.seed, f.pose_latency, f.gyro_bias, f.wind_force) == (
        7,
        0.005,
        (0.001, 0.0, 0.0),
        (1.0, 2.0, 0.0),
    )
    # REP-103 vectors reach the paper-frame loop through core.frames (D = diag(1, -1, -1))
    src = FaultSources.from_config(f, 500.0)
    assert src.gyro.bias == (0.001, 0.0, 0.0) and src.wind.constant == (1.0, -2.0, 0.0)
    for key, value in (
        ('faults.bogus', 1.0),
        ('faults.pose_rate', 1e4),
        ('faults.gyro_noise', -0.1),
    ):
        bad = dict(flat, **{key: value})
        with pytest.raises(ValueError, match=key.replace('.', r'\.')):
            scenario_from_parameters(bad)


# --- scheduled outages ---------------------------------------------------------------------------
def test_an_outage_loses_exactly_the_samples_captured_in_its_windows():
    rate = 200.0
    out = PoseOutage([(0.1, 0.05), (0.3, 0.1)])
    got = [out.measure(k / rate, P_TRUE, Q_TRUE) for k in range(100)]
    # captures at 20..29 (0.100 .. 0.145 s) and 60..79 (0.300 .. 0.395 s) are lost
    lost = [k for k, o in enumerate(got) if o is None]
    assert lost == list(range(20, 30)) + list(range(60, 80))
    assert all(o.k == k and o.t == k / rate and o.p == P_TRUE for k, o in enumerate(got) if o)
    assert out.counts == {'delivered': 70, 'outage': 30} and out.latency == 0.0


def test_an_outage_over_a_noisy_late_sensor_cuts_by_capture_stamp_and_keeps_the_noise():
    rate = 200.0
    cfg = FaultConfig(seed=8, pose_position_noise=0.001, pose_latency=0.015)  # 3 periods late
    plain, cut = PoseSensor(cfg, rate), PoseOutage([(0.2, 0.1)], PoseSensor(cfg, rate))
    a = [plain.measure(k / rate, P_TRUE, Q_TRUE) for k in range(120)]
    b = [cut.measure(k / rate, P_TRUE, Q_TRUE) for k in range(120)]
    # the samples captured in [0.2, 0.3) s would have arrived at 0.215 .. 0.31 s: steps 43 .. 62
    assert [k for k, o in enumerate(b) if o is None] == [0, 1, 2] + list(range(43, 63))
    for x, y in zip(a, b):
        assert y is None or y == x  # the others are the same samples, noise and all
    assert cut.counts['outage'] == 20 and cut.counts['delivered'] == 117 - 20
    assert cut.latency == pytest.approx(0.015)


@pytest.mark.parametrize(
    'windows,needle',
    [
        ([(-0.1, 1.0)], r'outage\.windows\[0\]: start'),
        ([(0.0, 0.0)], r'outage\.windows\[0\]: duration'),
        ([(1.0, math.inf)], r'outage\.windows\[0\]: duration'),
        ([(0.0, 1.0), (0.5, 1.0)], r'outage\.windows\[1\]: starts at 0\.5 s'),
        ([(1.0,)], r'outage\.windows\[0\]: expected'),
    ],
)
def test_bad_outage_windows_are_refused_naming_them(windows, needle):
    with pytest.raises(ValueError, match=needle):
        PoseOutage(windows)
