"""The fault matrix of issue 7, offline: every fault through the supervisor, in both
angular-velocity modes (imu and pose), on the 200 Hz configuration certified for both.

In every case the commanded wrench stays finite and within the limits and no exception escapes;
where the loop can recover, it does. Process-level behaviour (timers, lifecycle, signals, a
rogue publisher, a restart) is in test/nodes/test_failsafe.py.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario, parameters_from_yaml
from vtol_tracking.core import failsafe as fs
from vtol_tracking.core import frames
from vtol_tracking.core.controller import VelocityFreeController
from vtol_tracking.core.estimation import AngularRateEstimator
from vtol_tracking.core.plant import RigidBodyPlant
from vtol_tracking.core.supervisor import Supervisor
from vtol_tracking.ros import convert, params
from vtol_tracking.ros.pipeline import build_control
from vtol_tracking.ros.sync import ACCEL, JERK, POSE, SNAP

CFG = Path(__file__).resolve().parents[2] / 'config' / 'mocap_200hz.yaml'
SCEN = load_scenario(CFG)
RATE = SCEN.control_rate
LIM = SCEN.supervisor.limits
TRAJ = SCEN.make_trajectory()
SOURCES = ('imu', 'pose')


def make(source: str) -> Supervisor:
    cfg = dataclasses.replace(
        SCEN.supervisor,
        angular_velocity_source=source,
        require_certificate=True,
        world_frame='world',
    )
    est = AngularRateEstimator() if source == 'pose' else None
    return Supervisor(
        VelocityFreeController(SCEN.gains, SCEN.vehicle), SCEN.vehicle, cfg, rate_estimator=est
    )


def ref_at(t):
    return frames.reference_ros_to_paper(TRAJ.sample(t))


def fly(sup, seconds, pose_fault=None, imu_fault=None, ref_fault=None, t0=0.0, plant=None):
    """Close the loop at RATE for ``seconds``. ``pose_fault(k, t, p, Q) -> list of (stamp, p,
    Q, frame)`` delivered at tick k (empty: none); imu_fault(k, t, w) -> w; ref_fault(t, ref)
    -> ref or None. Returns (plant, log of (t, mode, thrust, tau))."""
    plant = plant or RigidBodyPlant(SCEN.plant, SCEN.initial.plant_state())
    h = 1.0 / RATE
    log = []
    k0 = int(round(t0 * RATE))
    for k in range(k0, k0 + int(round(seconds * RATE))):
        t = k * h
        s = plant.flat
        w = s[10:13] if imu_fault is None else imu_fault(k, t, s[10:13])
        sup.imu(t, t, w)
        samples = (
            [(t, s[0:3], s[6:10], 'world')]
            if pose_fault is None
            else pose_fault(k, t, s[0:3], s[6:10])
        )
        cmd = None
        for stamp, p, Q, frame in samples:
            ref = ref_at(stamp)
            if ref_fault is not None:
                ref = ref_fault(stamp, ref)
            c = sup.pose(stamp, t, p, Q, w, ref, ref_t=stamp, frame_id=frame)
            cmd = c or cmd
        if cmd is None:
            cmd = sup.tick(t)
        T, tau = cmd.thrust, cmd.tau
        assert all(math.isfinite(x) for x in (T, *tau)), (t, cmd)
        assert LIM.min_thrust <= T <= LIM.max_thrust or cmd.mode in (fs.WAITING, fs.CUT), cmd
        assert all(abs(x) <= m + 1e-12 for x, m in zip(tau, LIM.max_torque)), cmd
        log.append((t, cmd.mode, T, tau))
        plant.step(T, tau, h, 5)
    return plant, log


def error(plant, t):
    return math.dist(frames.vec_paper_to_ros(plant.flat[0:3]), TRAJ.sample(t).p)


_CLEAN = {}
CLEAN_AT = (4.0, 5.0, 6.0)  # s: where the faulted runs below end


def clean_run(source: str) -> tuple:
    """The unfaulted run of ``source``, flown once to 6 s in legs (a leg goes on from the last,
    as one run would): (log, {t: |e| at t for t in CLEAN_AT})."""
    if source not in _CLEAN:
        sup, plant, log, errors, t = make(source), None, [], {}, 0.0
        for t_end in CLEAN_AT:
            plant, leg = fly(sup, t_end - t, t0=t, plant=plant)
            log += leg
            errors[t_end], t = error(plant, t_end), t_end
        _CLEAN[source] = (log, errors)
    return _CLEAN[source]


def clean_error(source: str, t: float) -> float:
    """|e| of the unfaulted run at t: Table 1's position loop is slow (it settles in ~16 s), so
    a faulted run is held against this, not against zero."""
    return clean_run(source)[1][t]


def tracks_as_unfaulted(plant, source, t, tol=0.01):
    return abs(error(plant, t) - clean_error(source, t)) < tol


@pytest.mark.parametrize('source', SOURCES)
def test_the_unfaulted_loop_tracks_in_both_modes(source):
    log, errors = clean_run(source)
    assert {m for _, m, *_ in log[5:]} == {fs.TRACKING} and len(log) == int(6.0 * RATE)
    e0 = math.dist(SCEN.initial.position, TRAJ.sample(0.0).p) + 1e-9
    assert errors[6.0] < e0 or errors[6.0] < 0.1


@pytest.mark.parametrize('source', SOURCES)
@pytest.mark.parametrize('delay_ms', [20, 100])
def test_delayed_poses_keep_the_command_finite_and_bounded(source, delay_ms):
    """A pose delivered delay_ms late (stamped when it was taken). 20 ms passes the pose
    timeout; 100 ms is the timeout itself: the controller holds."""
    d = int(round(delay_ms / 1000.0 * RATE))
    past = {}

    def delayed(k, t, p, Q):
        past[k] = (t, p, Q, 'world')
        return [past.pop(k - d)] if k - d in past else []

    sup = make(source)
    _, log = fly(sup, 3.0, pose_fault=delayed)
    modes = {m for _, m, *_ in log}
    assert fs.TRACKING in modes or delay_ms >= 100


@pytest.mark.parametrize('source', SOURCES)
def test_out_of_order_and_duplicate_stamps_are_rejected_and_the_loop_tracks(source):
    def shuffled(k, t, p, Q):
        if k % 50 == 10:  # the previous sample twice (duplicates), an older one, then this one
            h = 1.0 / RATE
            prev, old = (k - 1) * h, (k - 5) * h
            return [
                (prev, p, Q, 'world'),
                (prev, p, Q, 'world'),
                (old, p, Q, 'world'),
                (t, p, Q, 'world'),
            ]
        return [(t, p, Q, 'world')]

    sup = make(source)
    plant, log = fly(sup, 4.0, pose_fault=shuffled)
    events = 4 * RATE // 50
    assert sup.counts['repeated'] == 2 * events and sup.counts['rejected_stale'] == events
    assert {m for _, m, *_ in log[5:]} == {fs.TRACKING} and tracks_as_unfaulted(plant, source, 4.0)


POSE_FIELDS = ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize('field', range(7), ids=POSE_FIELDS)
def test_a_non_finite_value_in_any_pose_field_is_rejected(field, bad):
    sup = make('imu')
    fly(sup, 0.2)
    t = 0.2
    vals = [0.0, 0.0, -1.2, 0.0, 0.0, 0.0, 1.0]
    vals[field] = bad
    assert sup.pose(t, t, vals[0:3], vals[3:7], (0.0, 0.0, 0.0), ref_at(t), ref_t=t) is None
    assert sup.counts['rejected_nonfinite'] == 1 and sup.mode == fs.TRACKING


@pytest.mark.parametrize('bad', [math.nan, math.inf])
@pytest.mark.parametrize('field', range(3), ids=('wx', 'wy', 'wz'))
def test_a_non_finite_gyro_field_is_rejected_and_hold_levels_on_the_last_good_one(field, bad):
    def broken(k, t, w):
        if t < 1.0:
            return w
        w = list(w)
        w[field] = bad
        return tuple(w)

    sup = make('imu')
    _, log = fly(sup, 2.0, imu_fault=broken)
    assert sup.counts['rejected_imu'] == int(1.0 * RATE)
    # no good gyro for imu_timeout: HOLD, and the commands stay finite (checked in fly)
    assert log[-1][1] in (fs.HOLD, fs.LAND)


@pytest.mark.parametrize('source', SOURCES)
@pytest.mark.parametrize('norm', [0.0, 0.5, 1.2, 1e6])
def test_non_unit_and_zero_quaternions_are_rejected_and_the_track_is_kept(source, norm):
    def scaled(k, t, p, Q):
        if k % 40 == 20:
            return [(t, p, tuple(norm * q for q in Q), 'world')]
        return [(t, p, Q, 'world')]

    sup = make(source)
    plant, log = fly(sup, 4.0, pose_fault=scaled)
    assert sup.counts['rejected_quaternion'] == 4 * RATE // 40
    assert {m for _, m, *_ in log[5:]} == {fs.TRACKING} and tracks_as_unfaulted(plant, source, 4.0)


def test_a_nearly_unit_quaternion_is_normalized_not_rejected():
    sup = make('imu')
    _, log = fly(
        sup, 1.0, pose_fault=lambda k, t, p, Q: [(t, p, tuple(1.05 * q for q in Q), 'world')]
    )
    assert sup.counts['rejected_quaternion'] == 0 and log[-1][1] == fs.TRACKING


@pytest.mark.parametrize('source', SOURCES)
def test_a_10_m_pose_jump_is_rejected_and_the_vehicle_recovers_through_hold(source):
    def jump(k, t, p, Q):
        if 1.0 <= t < 1.05:
            return [(t, (p[0] + 10.0, p[1], p[2]), Q, 'world')]
        return [(t, p, Q, 'world')]

    sup = make(source)
    plant, log = fly(sup, 5.0, pose_fault=jump)
    assert sup.counts['rejected_jump'] == int(0.05 * RATE)
    assert log[-1][1] == fs.TRACKING and tracks_as_unfaulted(plant, source, 5.0, tol=0.05)


@pytest.mark.parametrize('source', SOURCES)
def test_a_wrong_frame_id_is_rejected_and_sends_the_controller_to_hold(source):
    def other_frame(k, t, p, Q):
        return [(t, p, Q, 'map' if t >= 1.0 else 'world')]

    sup = make(source)
    _, log = fly(sup, 1.5, pose_fault=other_frame)
    assert sup.counts['rejected_frame'] == int(0.5 * RATE)
    assert log[-1][1] == fs.HOLD and 'map' in sup.last_error


@pytest.mark.parametrize('source', SOURCES)
def test_reference_loss_and_a_reference_jump_hold_the_last_good_reference(source):
    def lost_then_jumped(t, ref):
        if 1.0 <= t < 1.5:
            return None
        if 2.0 <= t < 2.2:
            return dataclasses.replace(ref, p=tuple(x + 3.0 for x in ref.p))
        return ref

    sup = make(source)
    plant, log = fly(sup, 4.0, ref_fault=lost_then_jumped)
    assert sup.counts['rejected_reference'] == int(0.2 * RATE)
    assert {m for _, m, *_ in log[5:]} == {fs.TRACKING} and tracks_as_unfaulted(plant, source, 4.0)


@pytest.mark.parametrize('source', SOURCES)
def test_a_pose_rate_below_the_certified_one_sends_the_controller_to_hold(source):
    cert = 1.0 / make(source).rate.certified_period
    every = int(math.ceil(RATE / (0.8 * cert)))  # poses at < 80 % of the certified rate

    def slow(k, t, p, Q):
        return [(t, p, Q, 'world')] if k % every == 0 or t < 0.5 else []

    sup = make(source)
    _, log = fly(sup, 3.0, pose_fault=slow)
    assert sup.rate.level == 'ERROR' and log[-1][1] in (fs.HOLD, fs.LAND)
    assert 'voids the certificate' in sup.failsafe.reason or 'no valid pose' in (
        sup.failsafe.reason
    )
    np.testing.assert_allclose(sup.rate.rate, RATE / every, rtol=0.02)


# --- through the controller's pipeline (message values, as the node and replay take them) -----
MS = 1_000_000
REF_FIELDS = (
    [(POSE, i, n) for i, n in enumerate(('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw'))]
    + [(ACCEL, i, f'a{n}') for i, n in enumerate('xyz')]
    + [(JERK, i, f'j{n}') for i, n in enumerate('xyz')]
    + [(SNAP, i, f's{n}') for i, n in enumerate('xyz')]
)


def pipeline(source: str):
    flat = parameters_from_yaml(CFG, 'controller')
    flat.update(angular_velocity_source=source, world_frame='world')
    ctl = build_control(params.check_values(params.CONTROLLER, flat, trajectory='optional')[1])
    ctl.activate(0.0)
    return ctl


def fly_pipeline(ctl, seconds, ref_fault=None):
    """The closed loop through ControlPipeline: the reference topics' values at every pose
    stamp (``ref_fault(k, slot, values) -> values``), the gyro and the pose in REP-103. Returns
    (plant, log of (k, cmd, stamp ns of the reference sample the step used))."""
    plant = RigidBodyPlant(SCEN.plant, SCEN.initial.plant_state())
    handlers = {s: ctl.reference_handler(s) for s in (POSE, ACCEL, JERK, SNAP)}
    h_ns = int(round(1e9 / RATE))
    log = []
    for k in range(int(round(seconds * RATE))):
        ns = k * h_ns
        t = ns * 1e-9
        r = TRAJ.sample(t)
        ref = {  # Python floats, as a message's fields are
            POSE: (*map(float, r.p), 0.0, 0.0, math.sin(r.yaw / 2.0), math.cos(r.yaw / 2.0)),
            ACCEL: tuple(map(float, r.a)),
            JERK: tuple(map(float, r.j)),
            SNAP: tuple(map(float, r.s)),
        }
        for slot, vals in ref.items():
            handlers[slot](ns, vals if ref_fault is None else ref_fault(k, slot, vals))
        s = plant.flat
        ctl.imu_sample(ns, tuple(map(float, frames.vec_paper_to_ros(s[10:13]))), t)
        pose = tuple(
            map(float, (*frames.vec_paper_to_ros(s[0:3]), *frames.quat_paper_to_ros(s[6:10])))
        )
        cmd = ctl.step(ns, ctl.pose_input(pose, 'world'), t) or ctl.sup.tick(t)
        assert all(math.isfinite(x) for x in (cmd.thrust, *cmd.tau)), (t, cmd)
        assert LIM.min_thrust <= cmd.thrust <= LIM.max_thrust or cmd.mode == fs.WAITING, cmd
        assert all(abs(x) <= m + 1e-12 for x, m in zip(cmd.tau, LIM.max_torque)), cmd
        log.append((k, cmd, ctl.refs.lookup(ns)[0]))  # the lookup the step made, again
        plant.step(cmd.thrust, cmd.tau, 1.0 / RATE, 5)
    return plant, log


_CLEAN_PIPE = {}


@pytest.mark.parametrize('source', SOURCES)
def test_a_non_finite_reference_sample_is_rejected_counted_and_the_last_good_one_is_used(source):
    """NaN, NaN, +inf, -inf in each field of each reference message in turn (4 samples of 5 ms,
    one field every 50 ms from t = 1 s): each sample is refused and counted
    (rejected_reference, shown in the controller status), the law keeps running on the last
    good reference extrapolated, and the run tracks as the unfaulted one."""
    first, every, bads = (
        int(1.0 * RATE),
        int(0.05 * RATE),
        (math.nan, math.nan, math.inf, -math.inf),
    )
    windows = {first + every * i: f for i, f in enumerate(REF_FIELDS)}

    def broken(k, s, vals):
        k0 = k - (k - first) % every
        slot, field, _ = windows.get(k0, (None, None, None))
        if s != slot or k - k0 >= len(bads):
            return vals
        vals = list(vals)
        vals[field] = bads[k - k0]
        return tuple(vals)

    ctl = pipeline(source)
    plant, log = fly_pipeline(ctl, 2.5, ref_fault=broken)
    st = ctl.sup.status()
    assert st['rejected_reference'] == len(REF_FIELDS) * len(bads), st
    assert 'non-finite reference' in ctl.sup.last_error
    assert {c.mode for _, c, _ in log[5:]} == {fs.TRACKING}
    for k0, (_, _, name) in windows.items():
        # each faulted stamp still got the law's command, from the last good sample
        last_good = log[k0 - 1][2]
        faulted = log[k0 : k0 + len(bads)]
        assert all(c.out is not None and used == last_good for _, c, used in faulted), name
        assert log[k0 + len(bads)][2] > last_good, name  # and the next good one is used again
    clean, _ = fly_pipeline(pipeline(source), 2.5)
    assert abs(error(plant, 2.5) - error(clean, 2.5)) < 0.01


@pytest.mark.parametrize(
    ('final', 'max_thrust', 'expected'),
    [
        ('zero', None, 0.0),
        ('hover', None, SCEN.vehicle.mass * SCEN.vehicle.gravity),
        ('hover', 10.0, 10.0),  # below m g: the limit wins
    ],
)
def test_the_final_command_is_zero_or_hover_thrust_within_the_limits(final, max_thrust, expected):
    """What deactivate, SIGINT and SIGTERM send once (final_command), after a flight: 'zero'
    switches the motors off (not min_thrust), 'hover' gives m g clipped to max_thrust; no
    torque either way, and the wrench carries it on body +z."""
    flat = parameters_from_yaml(CFG, 'controller')
    flat['final_command'] = final
    if max_thrust is not None:
        flat['limits.max_thrust'] = max_thrust
    ctl = build_control(params.check_values(params.CONTROLLER, flat, trajectory='optional')[1])
    ctl.activate(0.0)
    fly_pipeline(ctl, 0.5)
    T, tau = ctl.final_command()
    assert T == pytest.approx(expected, rel=1e-12) and tau == (0.0, 0.0, 0.0)
    fx, fy, fz, *torque = convert.wrench_values(T, tau)
    assert (fx, fy, fz) == (0.0, 0.0, T) and torque == [0.0, 0.0, 0.0]
