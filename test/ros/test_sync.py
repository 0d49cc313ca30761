"""Stamp-keyed assembly of the reference topics and imu samples (no ROS)."""

from __future__ import annotations

import numpy as np
import pytest

from vtol_tracking.core import frames
from vtol_tracking.core.trajectory import from_spec
from vtol_tracking.ros.sync import ACCEL, JERK, POSE, SNAP, ImuBuffer, ReferenceAssembler

MS = 1_000_000
HELIX = from_spec({'type': 'helix'})


def _feed(asm, ns, order=(POSE, ACCEL, JERK, SNAP), traj=HELIX):
    r = traj.sample(ns * 1e-9)
    vals = {POSE: tuple(r.p), ACCEL: tuple(r.a), JERK: tuple(r.j), SNAP: tuple(r.s)}
    done = [asm.add(ns, slot, vals[slot], r.yaw) for slot in order]
    return done


def test_a_sample_completes_when_its_four_topics_arrived_in_any_order():
    asm = ReferenceAssembler()
    assert _feed(asm, 0, (SNAP, POSE, JERK, ACCEL)) == [False, False, False, True]
    assert asm.last_ns == 0 and asm.ready(0) and not asm.ready(1)
    ns, ref = asm.lookup(0)
    r = HELIX.sample(0.0)
    assert ns == 0
    assert np.allclose(ref.p, frames.vec_ros_to_paper(r.p)) and np.allclose(
        ref.s, frames.vec_ros_to_paper(r.s)
    )
    assert np.allclose(ref.v, 0.0)  # first sample: no velocity estimate yet


def test_interleaved_topics_of_consecutive_ticks():
    asm = ReferenceAssembler()
    r0, r1 = HELIX.sample(0.0), HELIX.sample(0.002)
    asm.add(0, POSE, tuple(r0.p))
    asm.add(2 * MS, POSE, tuple(r1.p))
    for slot, a, b in ((ACCEL, r0.a, r1.a), (JERK, r0.j, r1.j)):
        asm.add(0, slot, tuple(a))
        asm.add(2 * MS, slot, tuple(b))
    assert asm.add(0, SNAP, tuple(r0.s)) and asm.add(2 * MS, SNAP, tuple(r1.s))
    assert asm.completed == 2


def test_velocity_is_estimated_from_samples_not_read():
    asm = ReferenceAssembler()
    for k in range(3):
        _feed(asm, 2 * k * MS)
    _, ref = asm.lookup(4 * MS)
    v_true = frames.vec_ros_to_paper(HELIX.sample(0.004).v)
    assert np.allclose(ref.v, v_true, atol=1e-9)


def test_lookup_uses_latest_sample_at_or_before_the_stamp_and_extrapolates():
    asm = ReferenceAssembler()
    for k in range(0, 11):
        _feed(asm, 10 * k * MS)  # a 100 Hz reference
    ns, ref = asm.lookup(25 * MS)  # between ticks 20 and 30 ms
    assert ns == 20 * MS
    exact = frames.vec_ros_to_paper(HELIX.sample(0.025).p)
    assert np.allclose(ref.p, exact, atol=1e-9) and ref.t == pytest.approx(0.025)
    ns, ref = asm.lookup(30 * MS)
    assert ns == 30 * MS and ref.t == pytest.approx(0.03)
    with pytest.raises(AssertionError):
        assert asm.lookup(10 * MS)[0] == 10 * MS  # older samples were dropped: stamps only grow


def test_duplicates_and_lost_components():
    asm = ReferenceAssembler()
    _feed(asm, 0)
    assert _feed(asm, 0) == [False] * 4  # a transient-local replay of a completed stamp
    asm.add(2 * MS, POSE, (0.0, 0.0, 0.0))  # this tick loses its other components
    _feed(asm, 4 * MS)
    assert asm.dropped == 1 and asm.last_ns == 4 * MS


def test_imu_buffer():
    b = ImuBuffer()
    assert b.lookup(0) is None and not b.ready(0)
    b.add(0, (0.0, 0.0, 1.0))
    b.add(2 * MS, (0.0, 0.0, 2.0))
    assert not b.add(1 * MS, (9.0, 9.0, 9.0))  # older than the newest: ignored
    assert b.ready(2 * MS) and not b.ready(3 * MS)
    assert b.lookup(1 * MS) == (0, (0.0, 0.0, 1.0))
    assert b.lookup(3 * MS) == (2 * MS, (0.0, 0.0, 2.0))


def test_imu_latest_ignores_stamps():
    b = ImuBuffer()
    assert b.latest() is None
    b.add(10 * MS, (0.0, 0.0, 1.0))
    b.add(12 * MS, (0.0, 0.0, 2.0))
    assert b.latest() == (12 * MS, (0.0, 0.0, 2.0))
