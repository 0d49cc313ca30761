"""Stamp-keyed assembly of the reference topics and imu samples (no ROS)."""

from __future__ import annotations

import numpy as np
import pytest

from vtol_tracking.core.trajectory import (
    Reference,
    extrapolate,
    from_spec,
    velocity_from_samples,
)
from vtol_tracking.ros.sync import (
    ACCEL,
    JERK,
    POSE,
    SNAP,
    ImuBuffer,
    ReferenceAssembler,
)

MS = 1_000_000
HELIX = from_spec({'type': 'helix'})


def _paper(v):
    """REP-103 world vector -> paper world: D v with D = diag(1, -1, -1) (docs/derivation.md
    §2.1), written out here so the expectations do not come from the module under test."""
    return np.asarray(v, dtype=float) * np.array([1.0, -1.0, -1.0])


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
    assert np.allclose(ref.p, _paper(r.p)) and np.allclose(ref.s, _paper(r.s))
    assert np.allclose(ref.v, 0.0)  # first sample: no velocity estimate yet


def test_a_sample_with_a_refused_component_finishes_unused_once_its_topics_arrived():
    """A NaN component (refused by the caller) counts as arrived: the sample finishes, so a
    lockstep pose after it is ready at once, but the lookup extrapolates the last good one;
    until the sample's last topic has come, readiness does not move."""
    asm = ReferenceAssembler()
    _feed(asm, 0)
    _feed(asm, 10 * MS)
    r = HELIX.sample(0.02)
    assert not asm.add(20 * MS, ACCEL, (), refused=True)
    assert not asm.add(20 * MS, POSE, tuple(r.p), r.yaw)
    assert not asm.add(20 * MS, JERK, tuple(r.j))
    assert not asm.ready(20 * MS)  # the snap of 20 ms may still come
    assert not asm.add(20 * MS, SNAP, tuple(r.s))
    assert asm.ready(20 * MS) and not asm.ready(20 * MS + 1)
    assert (asm.completed, asm.refused, asm.last_ns) == (2, 1, 20 * MS)
    ns, ref = asm.lookup(22 * MS)
    assert ns == 10 * MS  # the last good sample, extrapolated 12 ms
    assert np.allclose(ref.p, _paper(HELIX.sample(0.022).p), atol=1e-6)
    # a late duplicate of the refused stamp is ignored; the next good sample is used
    assert not asm.add(20 * MS, ACCEL, tuple(r.a))
    assert _feed(asm, 30 * MS)[-1] and asm.lookup(30 * MS)[0] == 30 * MS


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
    v_true = _paper(HELIX.sample(0.004).v)
    assert np.allclose(ref.v, v_true, atol=1e-9)


def test_lookup_uses_latest_sample_at_or_before_the_stamp_and_extrapolates():
    asm = ReferenceAssembler()
    for k in range(0, 11):
        _feed(asm, 10 * k * MS)  # a 100 Hz reference
    ns, ref = asm.lookup(25 * MS)  # between ticks 20 and 30 ms
    assert ns == 20 * MS
    exact = _paper(HELIX.sample(0.025).p)
    assert np.allclose(ref.p, exact, atol=1e-9) and ref.t == pytest.approx(0.025)
    ns, ref = asm.lookup(30 * MS)
    assert ns == 30 * MS and ref.t == pytest.approx(0.03)
    # the samples before 30 ms were dropped (pose stamps only grow): an older stamp is answered
    # from the 30 ms sample, extrapolated backwards, not from the 10 ms sample it was fed
    ns, ref = asm.lookup(10 * MS)
    assert ns == 30 * MS and ref.t == pytest.approx(0.01)
    assert np.allclose(ref.p, _paper(HELIX.sample(0.01).p), atol=1e-9)
    assert len(asm) == 8  # 30, 40, ..., 100 ms


def _numpy_lookup(samples, ns):
    """The assembler's answer for pose stamp ns from ROS-frame samples [(ns, Reference)], in the
    numpy forms: velocity_from_samples, D = diag(1, -1, -1) on every vector (yaw -> -yaw),
    extrapolate."""
    k = max(i for i, (sns, _) in enumerate(samples) if sns <= ns)
    sns, cur = samples[k]
    z = np.zeros(3)
    cur = Reference(sns * 1e-9, cur.p, z, cur.a, cur.j, cur.s, cur.yaw)
    if k > 0:
        pns, prev = samples[k - 1]
        prev = Reference(pns * 1e-9, prev.p, z, prev.a, prev.j, prev.s, prev.yaw)
        cur = Reference(
            cur.t, cur.p, velocity_from_samples(prev, cur), cur.a, cur.j, cur.s, cur.yaw
        )
    elif sns < ns and len(samples) > 1:  # the first sample: forward estimate from the next
        nns, nxt = samples[1]
        D = (nns - sns) * 1e-9
        v = (nxt.p - cur.p) / D - cur.a * D / 2 - cur.j * D**2 / 6 - cur.s * D**3 / 24
        cur = Reference(cur.t, cur.p, v, cur.a, cur.j, cur.s, cur.yaw)
    paper = Reference(
        cur.t, _paper(cur.p), _paper(cur.v), _paper(cur.a), _paper(cur.j), _paper(cur.s), -cur.yaw
    )
    return sns, (paper if sns == ns else extrapolate(paper, ns * 1e-9))


@pytest.mark.parametrize('ref_rate', [100.0, 500.0])
def test_float_lookup_equals_the_numpy_forms(ref_rate):
    # a 100 Hz reference read by a 500 Hz controller extrapolates 4 steps in 5
    traj = from_spec({'type': 'figure_eight', 'omega': 0.9, 'start_time': 0.3})
    period = int(round(1e9 / ref_rate))
    samples = []
    for k in range(40):
        ns = 1_000_000_000_000 + k * period  # wall-clock-like stamps: large t
        r = traj.sample(ns * 1e-9)
        samples.append((ns, Reference(r.t, r.p, r.v, r.a, r.j, r.s, yaw=0.1 * k - 1.0)))
    asm = ReferenceAssembler()
    for ns, r in samples[:2]:
        asm.add(ns, POSE, tuple(r.p.tolist()), r.yaw)
        for slot, v in ((ACCEL, r.a), (JERK, r.j), (SNAP, r.s)):
            asm.add(ns, slot, tuple(v.tolist()))
    fed = 2
    for k in range(samples[0][0] // 2_000_000, samples[-3][0] // 2_000_000):
        pose_ns = k * 2_000_000
        while samples[fed - 1][0] <= pose_ns + period:  # lookahead: one sample ahead
            ns, r = samples[fed]
            asm.add(ns, POSE, tuple(r.p.tolist()), r.yaw)
            for slot, v in ((ACCEL, r.a), (JERK, r.j), (SNAP, r.s)):
                asm.add(ns, slot, tuple(v.tolist()))
            fed += 1
        got_ns, got = asm.lookup(pose_ns)
        want_ns, want = _numpy_lookup(samples[:fed], pose_ns)
        assert got_ns == want_ns and got.t == want.t and got.yaw == want.yaw
        for f in ('p', 'v', 'a', 'j', 's'):
            g = getattr(got, f)
            assert isinstance(g, tuple) and all(type(x) is float for x in g)
            np.testing.assert_allclose(g, getattr(want, f), rtol=1e-12, atol=1e-12)


def test_between_the_first_two_samples_the_reference_moves_with_the_trajectory():
    # the first sample has no previous one for its p_dot_d; extrapolated, it must not stand
    # still (at 100 Hz and 1.4 m/s that would put p_d 1 cm off before the second sample)
    asm = ReferenceAssembler()
    _feed(asm, 0)
    _feed(asm, 10 * MS)
    for ns in (2 * MS, 5 * MS, 9 * MS):
        got = asm.lookup(ns)[1]
        r = HELIX.sample(ns * 1e-9)
        np.testing.assert_allclose(got.p, _paper(r.p), rtol=0, atol=1e-9)
        np.testing.assert_allclose(got.v, _paper(r.v), rtol=0, atol=1e-6)


def test_reference_ros_to_paper_flips_y_z_and_the_yaw_in_both_forms():
    from vtol_tracking.core import frames

    r = from_spec({'type': 'helix'}).sample(12.3)
    r = Reference(r.t, r.p, r.v, r.a, r.j, r.s, yaw=0.7)
    fast, numpy_form = frames.reference_ros_to_paper_fast(r), frames.reference_ros_to_paper(r)
    for got in (fast, numpy_form):
        assert got.t == r.t and got.yaw == -0.7
        for f in ('p', 'v', 'a', 'j', 's'):
            x, y, z = getattr(r, f)
            assert tuple(np.asarray(getattr(got, f)).tolist()) == (x, -y, -z)
    assert all(type(c) is float for c in fast.p)  # the hot-path form holds floats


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


# --- the lockstep gate (no DDS) ------------------------------------------------------------------
class _Inputs:
    def __init__(self):
        self.imu = -1
        self.ref = -1

    def ready(self, ns):
        return self.imu >= ns and self.ref >= ns


def test_a_pose_steps_at_once_when_its_inputs_are_there_and_waits_otherwise():
    from vtol_tracking.ros.sync import LockstepGate

    inp = _Inputs()
    gate = LockstepGate(inp.ready, sync_timeout=2.0)
    inp.imu = inp.ref = 10
    assert gate.offer(10, 'p10', wall=0.0) == [(10, 'p10', False)]
    assert gate.offer(20, 'p20', wall=0.0) == [] and gate.deferred == 1
    inp.imu = 20
    assert gate.poll(0.1) == []  # the reference of 20 is not final yet
    inp.ref = 25
    assert gate.poll(0.2) == [(20, 'p20', False)]
    assert len(gate) == 0 and gate.sync_timeouts == 0


def test_waiting_poses_keep_their_order_and_a_later_one_never_overtakes():
    from vtol_tracking.ros.sync import LockstepGate

    inp = _Inputs()
    gate = LockstepGate(inp.ready)
    assert gate.offer(1, 'a', 0.0) == [] and gate.offer(2, 'b', 0.0) == []
    inp.imu = inp.ref = 3
    # 3 is ready, but 1 and 2 are waiting: all three leave in order
    assert gate.offer(3, 'c', 0.0) == [(1, 'a', False), (2, 'b', False), (3, 'c', False)]


def test_a_pose_is_released_after_sync_timeout_and_counted():
    from vtol_tracking.ros.sync import LockstepGate

    inp = _Inputs()
    gate = LockstepGate(inp.ready, sync_timeout=0.5)
    gate.offer(1, 'a', wall=10.0)
    gate.offer(2, 'b', wall=10.1)
    assert gate.poll(10.49) == []
    assert gate.poll(10.5) == [(1, 'a', True)]
    assert gate.poll(10.59) == []
    assert gate.poll(10.6) == [(2, 'b', True)]
    assert gate.sync_timeouts == 2


def test_at_most_max_pending_poses_wait_and_the_oldest_is_dropped():
    from vtol_tracking.ros.sync import LockstepGate

    inp = _Inputs()
    gate = LockstepGate(inp.ready, max_pending=3)
    for k in range(5):
        gate.offer(k, k, 0.0)
    assert gate.dropped == 2 and len(gate) == 3
    inp.imu = inp.ref = 10
    assert [ns for ns, _, _ in gate.poll(0.0)] == [2, 3, 4]


def test_the_gate_refuses_a_non_positive_timeout():
    from vtol_tracking.ros.sync import LockstepGate

    with pytest.raises(ValueError, match='sync_timeout: must be > 0 s'):
        LockstepGate(lambda ns: True, sync_timeout=0.0)
