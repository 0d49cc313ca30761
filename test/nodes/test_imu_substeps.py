"""The simulator's imu sub-step branch (imu_rate > control_rate), without DDS.

A constant torque about a principal axis from rest spins the body up as omega_z(t) = tau t / J_z
(no gyroscopic term; RK4 is exact on it), so each imu sample must carry the rate of the plant at
its own stamp, a sub-step one included, not the rate of the control step around it.
"""

from __future__ import annotations

import pytest

from vtol_tracking.core.plant import PlantParams, RigidBodyPlant
from vtol_tracking.nodes.simulator import advance_plant
from vtol_tracking.ros import convert

CONTROL_RATE = 500.0
TAU_Z = 0.02  # N m
J = (0.03, 0.03, 0.05)


def _run(imu_rate: float, plant_rate: float, steps: int = 10):
    """The simulator's loop: at each control stamp the imu if due (its tick), then one period
    through advance_plant. Returns [(ns, omega)] and the control stamps."""
    substeps = max(1, int(round(plant_rate / CONTROL_RATE)))
    P = PlantParams(inertia=J)
    plant = RigidBodyPlant(P)
    grid = convert.Grid(imu_rate)
    samples = []

    def publish_imu(ns):
        samples.append((ns, plant.flat[10:13]))

    h = 1.0 / CONTROL_RATE
    ticks = []
    for k in range(steps):
        t0, t1 = convert.grid_ns(k, CONTROL_RATE), convert.grid_ns(k + 1, CONTROL_RATE)
        ticks.append(t0)
        if grid.due(t0):
            publish_imu(t0)
        advance_plant(plant, 0.0, (0.0, 0.0, TAU_Z), h, t0, t1, substeps, grid, publish_imu)
    return samples, ticks


def test_an_imu_at_twice_the_control_rate_samples_the_plant_at_each_sub_step():
    samples, ticks = _run(imu_rate=2 * CONTROL_RATE, plant_rate=2 * CONTROL_RATE)
    stamps = [ns for ns, _ in samples]
    assert stamps == [k * 1_000_000 for k in range(20)]  # every 1 ms: 10 ticks, 10 sub-steps
    assert set(ticks) < set(stamps)
    for ns, (wx, wy, wz) in samples:
        assert (wx, wy) == (0.0, 0.0)
        assert wz == pytest.approx(TAU_Z * ns * 1e-9 / J[2], rel=1e-12, abs=1e-15)


def test_an_imu_at_four_times_the_control_rate_gets_three_samples_inside_each_period():
    samples, _ = _run(imu_rate=4 * CONTROL_RATE, plant_rate=4 * CONTROL_RATE, steps=5)
    assert [ns for ns, _ in samples] == [k * 500_000 for k in range(20)]
    for ns, w in samples:
        assert w[2] == pytest.approx(TAU_Z * ns * 1e-9 / J[2], rel=1e-12, abs=1e-15)


def test_an_imu_at_the_control_rate_is_published_only_on_the_ticks():
    # a faster plant (4 sub-steps) but no imu point inside a period: the one-call branch
    samples, ticks = _run(imu_rate=CONTROL_RATE, plant_rate=4 * CONTROL_RATE)
    assert [ns for ns, _ in samples] == ticks
    for ns, w in samples:
        assert w[2] == pytest.approx(TAU_Z * ns * 1e-9 / J[2], rel=1e-12, abs=1e-15)
