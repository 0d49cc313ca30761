"""The supervisor: input checks, failsafe modes and timings, limits, the measured-rate check.

The closed loop here is the realtime setting without ROS: a control tick every 1/control_rate
s; a pose (and gyro) sample arrives at most ticks; a tick without a pose runs the timer path.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from vtol_tracking.core import failsafe as fs
from vtol_tracking.core import frames
from vtol_tracking.core.controller import VelocityFreeController
from vtol_tracking.core.estimation import AngularRateEstimator
from vtol_tracking.core.gains import Gains, Limits, Vehicle
from vtol_tracking.core.plant import PlantParams, PlantState, RigidBodyPlant
from vtol_tracking.core.supervisor import RateMonitor, Supervisor, SupervisorConfig
from vtol_tracking.core.trajectory import from_spec

V = Vehicle()
HOVER_PAPER = (0.0, 0.0, -2.0)  # 2 m up (paper world is z down)
RATE = 500.0


#: omega from the pose: Table 1 with k_Omega = 0.5 (config/mocap_200hz.yaml's gains). Table 1's
#: k_Omega = 30 needs >= 998 Hz with the estimator's delay; these pass down to 73 Hz on V.
POSE_GAINS = dataclasses.replace(Gains(), k_Omega=0.5)
SOURCES = ('imu', 'pose')


def make(limits=Limits(), source='imu', **cfg):
    f = cfg.pop('failsafe', fs.FailsafeConfig())
    conf = SupervisorConfig(
        control_rate=RATE, limits=limits, failsafe=f, angular_velocity_source=source, **cfg
    )
    if source == 'pose':
        law = VelocityFreeController(POSE_GAINS, V)
        return Supervisor(law, V, conf, rate_estimator=AngularRateEstimator())
    return Supervisor(VelocityFreeController(Gains(), V), V, conf)


HOVER = from_spec({'type': 'hover', 'position': [0.0, 0.0, 2.0]})


def hover_ref(t):
    return frames.reference_ros_to_paper_fast(HOVER.sample_fast(t))  # floats, as the node's


HOVER_P = hover_ref(0.0).p  # the hover point, the same at every t: what |e| is measured to


class Loop:
    """Plant + supervisor at RATE; ``skip(k)`` says which ticks get no pose."""

    def __init__(self, sup, state=None, plant=None):
        self.sup = sup
        self.plant = RigidBodyPlant(plant or PlantParams(), state or PlantState(p=HOVER_PAPER))
        self.cmd = (0.0, (0.0, 0.0, 0.0))
        self.log = []  # (t, mode, thrust, tau, |e|)

    def run(
        self,
        duration,
        skip=lambda k, t: False,
        pose_of=None,
        gyro=True,
        ref_of=hover_ref,
        jitter=None,
    ):
        """``duration`` s of ticks every 1/RATE s (``jitter(k)``: an offset of tick k, s)."""
        h = 1.0 / RATE
        k0 = int(round(self.log[-1][0] * RATE)) + 1 if self.log else 0
        for k in range(k0, k0 + int(round(duration * RATE))):
            t = k * h + (jitter(k) if jitter else 0.0)
            t_next = (k + 1) * h + (jitter(k + 1) if jitter else 0.0)
            s = self.plant.flat
            p, Q, w = s[0:3], s[6:10], s[10:13]
            if gyro:
                self.sup.imu(t, t, w)
            if skip(k, t):
                c = self.sup.tick(t)
            else:
                if pose_of is not None:
                    p, Q = pose_of(k, t, p, Q)
                ref = ref_of(t)
                c = self.sup.pose(t, t, p, Q, w, ref, ref_t=t, answer=True)
            assert c is not None
            assert all(math.isfinite(x) for x in (c.thrust, *c.tau)), c
            self.cmd = (c.thrust, c.tau)
            e = math.dist(self.plant.flat[0:3], HOVER_P)
            self.log.append((t, c.mode, c.thrust, c.tau, e))
            self.plant.step(c.thrust, c.tau, t_next - t, 2)
        return self

    def modes(self):
        """[(t, mode)] at every change."""
        out, last = [], None
        for t, m, *_ in self.log:
            if m != last:
                out.append((round(t, 3), m))
                last = m
        return out

    def final_error(self):
        return self.log[-1][4]


# --- input checks --------------------------------------------------------------------------------
def test_a_non_finite_pose_is_rejected_counted_and_still_answered():
    sup = make()
    loop = Loop(sup).run(0.2)
    c = sup.pose(
        0.202, 0.202, (math.nan, 0.0, -2.0), (0, 0, 0, 1), (0, 0, 0), hover_ref(0.202), answer=True
    )
    assert sup.counts['rejected_nonfinite'] == 1
    assert c.thrust == loop.cmd[0] and c.tau == loop.cmd[1]  # the last command, held
    assert sup.pose(0.204, 0.204, (0, 0, -2.0), (0, 0, 0, math.inf), (0, 0, 0), None) is None
    assert sup.counts['rejected_nonfinite'] == 2


def test_quaternions_outside_the_norm_tolerance_are_rejected_and_others_normalized():
    a, b = make(), make()
    ref = hover_ref(0.0)
    ca = a.pose(0.0, 0.0, HOVER_PAPER, (0.0, 0.0, 0.0, 1.05), (0, 0, 0), ref)
    cb = b.pose(0.0, 0.0, HOVER_PAPER, (0.0, 0.0, 0.0, 1.0), (0, 0, 0), ref)
    assert ca.thrust == cb.thrust and ca.tau == cb.tau
    for bad in ((0.0, 0.0, 0.0, 1.2), (0.0, 0.0, 0.0, 0.85), (0.0, 0.0, 0.0, 0.0)):
        assert a.pose(0.002, 0.002, HOVER_PAPER, bad, (0, 0, 0), ref) is None
    assert a.counts['rejected_quaternion'] == 3


def test_stamps_that_do_not_increase_are_rejected_and_repeats_counted():
    sup = make()
    ref = hover_ref(0.0)
    assert sup.pose(0.01, 0.01, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), ref) is not None
    assert sup.pose(0.01, 0.011, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), ref) is None
    assert sup.pose(0.005, 0.012, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), ref) is None
    assert sup.counts['repeated'] == 1 and sup.counts['rejected_stale'] == 1


def test_a_pose_in_another_frame_is_rejected_unless_world_frame_is_empty():
    strict, lax = make(world_frame='world'), make(world_frame='')
    ref = hover_ref(0.0)
    assert strict.pose(0.0, 0.0, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), ref, frame_id='map') is None
    assert strict.counts['rejected_frame'] == 1
    assert 'map' in strict.last_error and 'world' in strict.last_error
    assert strict.pose(0.0, 0.0, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), ref, frame_id='world')
    assert lax.pose(0.0, 0.0, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), ref, frame_id='map')


def test_a_10_m_pose_jump_is_rejected_then_the_track_is_reacquired_through_hold():
    sup = make()
    loop = Loop(sup).run(1.0)
    jump_from = 1.0 + 1 / RATE

    def jumped(k, t, p, Q):
        return ((p[0] + 10.0, p[1], p[2]) if t >= jump_from else p), Q

    loop.run(1.0, pose_of=jumped)
    assert sup.counts['rejected_jump'] >= int(0.1 * RATE) - 1  # rejected for pose_timeout
    modes = loop.modes()
    assert (fs.HOLD in [m for _, m in modes]) and modes[-1][1] == fs.TRACKING
    assert sup.counts['reinitialized'] == 1


# --- failsafe timings ----------------------------------------------------------------------------
_CLEAN_START = {}


def clean_start(lim, source, t0):
    """Loop(make(lim, source)) flown t0 s with every pose: the common start of the dropout runs,
    flown once and copied for each (the loop is deterministic: a copy goes on as the original)."""
    key = (lim, source, t0)
    if key not in _CLEAN_START:
        _CLEAN_START[key] = Loop(make(lim, source)).run(t0, gyro=source == 'imu')
    return copy.deepcopy(_CLEAN_START[key])


@pytest.mark.parametrize('source', SOURCES)
@pytest.mark.parametrize('dropout_ms, settle_s', [(50, 3), (200, 3), (500, 3), (2000, 18)])
def test_pose_dropouts_go_through_hold_and_land_at_the_documented_times_and_recover(
    dropout_ms, settle_s, source
):
    """HOLD after pose_timeout, LAND after hold_time more, TRACKING when the poses return; after
    2 s the vehicle has sunk during LAND and Table 1's gentle position loop takes ~15 s back.
    With omega from the pose there is no gyro: the safe loops have no rate during the outage
    (zero torque), and the estimator restarts on the first pose back (one sample without an
    estimate: the held command). The same bounds hold for both sources. Measured, last 2 s /
    whole run: imu 0.0 / 0.0 m up to 500 ms, 0.059 / 1.31 m at 2000 ms; pose 0.029-0.033 /
    0.034 m up to 500 ms, 0.060 / 1.34 m at 2000 ms. Pose's 3 cm is its start, not the dropout:
    its first sample has no estimate (the waiting command, zero thrust for one period) and the
    slow position loop takes ~5 s to remove that sag."""
    lim = Limits(min_thrust=2.0, max_thrust=60.0, max_torque=(4.0, 4.0, 1.0))
    t0, d = 2.0, dropout_ms / 1000.0
    loop = clean_start(lim, source, t0).run(
        d + settle_s, skip=lambda k, t: t0 <= t < t0 + d, gyro=source == 'imu'
    )
    sup = loop.sup
    f = sup.config.failsafe
    expected = []
    if d > f.pose_timeout:
        expected.append((t0 - 1 / RATE + f.pose_timeout, fs.HOLD))
    if d > f.pose_timeout + f.hold_time:
        expected.append((t0 - 1 / RATE + f.pose_timeout + f.hold_time, fs.LAND))
    if expected:
        expected.append((t0 + d, fs.TRACKING))
    changes = [(t, m) for t, m in loop.modes() if t > 1.0]  # (the start: pose needs 2 samples)
    assert [m for _, m in changes] == [m for _, m in expected]
    for (t, _), (te, _) in zip(changes, expected):
        assert t == pytest.approx(te, abs=1.5 / RATE)
    for _, m, T, tau, _ in loop.log:  # every command within the limits (WAITING: zero)
        assert lim.min_thrust <= T <= lim.max_thrust or (m == fs.WAITING and T == 0.0)
        assert all(abs(x) <= m for x, m in zip(tau, lim.max_torque))
    last_2s = [e for t, *_, e in loop.log if t >= loop.log[-1][0] - 2.0]
    assert max(last_2s) < 0.08, 'the vehicle recovers after the dropout'
    assert max(e for *_, e in loop.log) < 2.0


def test_cut_gives_zero_thrust_after_hold():
    sup = make(failsafe=fs.FailsafeConfig(action='cut', hold_time=0.5))
    loop = Loop(sup).run(3.0, skip=lambda k, t: t >= 1.0)
    cut = [(T, tau) for t, m, T, tau, _ in loop.log if m == fs.CUT]
    assert cut and all(T == 0.0 and tau == (0.0, 0.0, 0.0) for T, tau in cut)
    t_cut = next(t for t, m in loop.modes() if m == fs.CUT)
    assert t_cut == pytest.approx(1.0 - 1 / RATE + 0.1 + 0.5, abs=1.5 / RATE)


def test_hold_levels_a_tilted_vehicle_with_the_gyro_while_pose_is_lost():
    sup = make(failsafe=fs.FailsafeConfig(hold_time=10.0))
    tilt = (math.sin(0.25), 0.0, 0.0, math.cos(0.25))  # 28.6 deg roll
    # a few TRACKING steps, then the poses stop: HOLD has only the gyro-propagated attitude
    loop = Loop(sup, state=PlantState(p=HOVER_PAPER, Q=tilt)).run(3.0, skip=lambda k, t: k > 3)
    q = loop.plant.flat[6:10]
    tilt_after = 2.0 * math.degrees(math.asin(min(1.0, math.hypot(q[0], q[1]))))
    assert loop.log[-1][1] == fs.HOLD
    assert tilt_after < 1.0, f'still {tilt_after:.2f} deg from level'


def test_waiting_publishes_zero_thrust_until_every_input_arrived():
    sup = make()
    c = sup.tick(0.0)
    assert c.mode == fs.WAITING and c.thrust == 0.0 and c.tau == (0.0, 0.0, 0.0)
    c = sup.pose(0.002, 0.002, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), None, answer=True)
    assert c.mode == fs.WAITING and sup.failsafe.reason == 'no gyro sample yet'
    sup.imu(0.003, 0.003, (0.0, 0.0, 0.0))
    c = sup.pose(0.003, 0.003, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), None, answer=True)
    assert c.mode == fs.WAITING and sup.failsafe.reason == 'no reference yet'
    sup.imu(0.004, 0.004, (0.0, 0.0, 0.0))
    c = sup.pose(0.004, 0.004, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), hover_ref(0.004))
    assert c.mode == fs.TRACKING and c.thrust > 0.0


def test_every_transition_is_kept_with_its_reason():
    sup = make()
    Loop(sup).run(1.5, skip=lambda k, t: 0.5 <= t < 0.8)
    reasons = [(a, b, r) for _, a, b, r in sup.failsafe.transitions]
    assert reasons[0][:2] == (fs.WAITING, fs.TRACKING)
    assert reasons[1][:2] == (fs.TRACKING, fs.HOLD) and 'no valid pose for 0.1' in reasons[1][2]
    assert reasons[2][:2] == (fs.HOLD, fs.TRACKING)


# --- reference -----------------------------------------------------------------------------------
def test_a_reference_jump_is_rejected_and_the_last_good_reference_held():
    sup = make()
    loop = Loop(sup).run(1.0)

    def jumpy(t):
        r = hover_ref(t)
        if 1.2 <= t < 1.3:
            return type(r)(r.t, r.p + np.array([5.0, 0.0, 0.0]), r.v, r.a, r.j, r.s, r.yaw)
        return r

    loop.run(2.0, ref_of=jumpy)
    assert sup.counts['rejected_reference'] == int(0.1 * RATE)
    assert max(e for t, *_, e in loop.log if t > 1.0) < 0.05  # never chased the jump


def test_a_lost_reference_is_held_then_frozen_without_leaving_tracking():
    sup = make()
    loop = Loop(sup).run(1.0)
    old = hover_ref(1.0)
    loop.run(2.0, ref_of=lambda t: None)
    assert {m for t, m, *_ in loop.log if t > 1.0} == {fs.TRACKING}
    assert sup.counts['reference_held'] == int(2.0 * RATE)
    assert loop.final_error() < 0.05 and math.dist(old.p, hover_ref(3.0).p) == 0.0


# --- limits, gaps, rate --------------------------------------------------------------------------
def test_commands_are_clipped_to_the_limits_and_counted():
    lim = Limits(min_thrust=1.0, max_thrust=35.0, max_torque=(0.5, 0.5, 0.2))
    sup = make(lim)
    tilted = PlantState(p=(1.0, -1.0, -0.5), v=(0.5, 0, 0), Q=(0.1305, 0.0, 0.0, 0.9914))
    loop = Loop(sup, state=tilted, plant=PlantParams(max_thrust=35.0, max_torque=(0.5, 0.5, 0.2)))
    loop.run(1.0)
    assert sup.counts['saturated'] > 0
    for _, _, T, tau, _ in loop.log:
        assert (
            1.0 <= T <= 35.0 and abs(tau[0]) <= 0.5 and abs(tau[1]) <= 0.5 and abs(tau[2]) <= 0.2
        )
    assert sup.peak_torque <= math.sqrt(0.5**2 + 0.5**2 + 0.2**2) + 1e-12


def test_a_gap_longer_than_max_dt_is_not_integrated():
    sup = make()
    Loop(sup).run(0.5)
    x0 = list(sup.law._x)
    t = 0.5 + 0.02  # 10 periods later: a gap
    sup.imu(t, t, (0.0, 0.0, 0.0))
    sup.pose(t, t, HOVER_PAPER, (0, 0, 0, 1), (0, 0, 0), hover_ref(t))
    assert sup.law.gaps == 1 and sup.law._x == x0
    assert sup.status()['gaps'] == 1


def test_a_pose_rate_below_the_certified_one_sends_the_controller_to_hold():
    # Table 1 needs h lambda_max <= 1.6, i.e. >= 468 Hz; poses at 250 Hz void it
    strict = make(failsafe=fs.FailsafeConfig(hold_time=60.0))
    lax = make(require_certificate=False, failsafe=fs.FailsafeConfig(hold_time=60.0))
    for sup in (strict, lax):
        Loop(sup).run(0.5).run(1.5, skip=lambda k, t: k % 2 == 1)
    assert strict.rate.level == 'ERROR' and strict.mode == fs.HOLD
    assert 'voids the certificate' in strict.failsafe.reason
    assert strict.rate.rate == pytest.approx(250.0, rel=0.01)
    assert lax.rate.level == 'ERROR' and lax.mode == fs.TRACKING


def test_the_rate_check_warns_between_the_bounds_and_errors_after_rate_error_after():
    """A measured period between the certified one and the divergent one is WARN; held for
    error_after s it is ERROR; back under the certified period it is OK (and the WARN clock
    restarts). A period past the divergent one is ERROR at once."""
    h = 1.0 / 350.0  # between 1/400 (certified) and 1/300 (divergent)
    mon = RateMonitor(1.0 / 400.0, 1.0 / 300.0, window=8, error_after=1.0, every=1)
    levels = [(k * h, mon.sample(k * h, gap=0.1)) for k in range(1000)]
    first_warn = next(t for t, lv in levels if lv == 'WARN')
    first_error = next(t for t, lv in levels if lv == 'ERROR')
    assert {lv for t, lv in levels if t < first_warn} == {'OK'}  # no verdict before 4 intervals
    assert first_warn == pytest.approx(4 * h)
    assert {lv for t, lv in levels if first_warn <= t < first_error} == {'WARN'}
    assert first_error - first_warn == pytest.approx(1.0, abs=1.5 * h)  # the next sample
    assert {lv for t, lv in levels if t >= first_error} == {'ERROR'}
    assert mon.rate == pytest.approx(350.0)
    # back at 500 Hz: OK once the median is; then 350 Hz again warns for a full error_after
    t = levels[-1][0]
    for _ in range(8):
        t += 0.002
        lv = mon.sample(t, 0.1)
    assert lv == 'OK'
    t_back = t
    while lv != 'ERROR':
        t += h
        lv = mon.sample(t, 0.1)
    assert t - t_back > 1.0
    # past the divergent period: ERROR with the first verdict
    fast = RateMonitor(1.0 / 400.0, 1.0 / 300.0, window=8, error_after=1.0, every=1)
    assert [fast.sample(k / 250.0, 0.1) for k in range(6)][-1] == 'ERROR'


@pytest.mark.parametrize('require', [True, False])
def test_a_rate_warn_keeps_tracking_and_its_error_after_rate_error_after_holds(require):
    """Through the supervisor: poses at 500 Hz against a certificate that wants 600 Hz (and
    diverges below 300 Hz): the status says WARN and the law keeps flying; rate_error_after
    (1 s) later it is ERROR, and with require_certificate the controller holds."""
    conf = SupervisorConfig(
        control_rate=RATE,
        require_certificate=require,
        rate_error_after=1.0,
        failsafe=fs.FailsafeConfig(hold_time=60.0),
    )
    sup = Supervisor(VelocityFreeController(Gains(), V), V, conf, periods=(1 / 600, 1 / 300))
    loop = Loop(sup).run(0.8)
    st = sup.status()
    assert st['rate_check'] == 'WARN' and st['mode'] == fs.TRACKING
    assert st['measured_pose_rate_hz'] == pytest.approx(RATE)
    assert st['certified_pose_rate_hz'] == pytest.approx(600.0)
    loop.run(0.4)  # t = 1.2 s: more than 1 s after the first verdict (~0.03 s)
    assert sup.status()['rate_check'] == 'ERROR'
    if require:
        assert sup.mode == fs.HOLD and 'voids the certificate' in sup.failsafe.reason
        t_hold = next(t for t, m in loop.modes() if m == fs.HOLD)
        assert 1.0 < t_hold < 1.1
    else:
        assert {m for _, m in loop.modes()} == {fs.TRACKING}


@pytest.mark.parametrize('source', SOURCES)
def test_pose_period_jitter_of_50_percent_tracks_as_the_regular_loop(source):
    """The law integrates over the stamps' intervals and the rate estimate fits a line to the
    attitudes against their stamps, so irregular periods cost nothing in either mode."""
    offsets = np.random.default_rng(3).uniform(-0.25, 0.25, 4000) / RATE  # periods 0.5-1.5 h
    start = PlantState(p=(0.5, -0.5, -1.5))
    sup = make(source=source)
    gyro = source == 'imu'
    jittered = Loop(sup, state=start).run(
        6.0, jitter=lambda k: offsets[k] if k else 0.0, gyro=gyro
    )
    regular = Loop(make(source=source), state=start).run(6.0, gyro=gyro)
    assert sup.rate.level == 'OK' and sup.law.gaps == 0
    for (t, _, _, _, e), (_, _, _, _, e0) in zip(jittered.log[500::500], regular.log[500::500]):
        assert e == pytest.approx(e0, rel=0.05, abs=2e-3), t


def test_recovery_reinitializes_the_states_from_the_current_pose():
    sup = make()
    loop = Loop(sup).run(1.0).run(0.3, skip=lambda k, t: True)
    assert sup.mode == fs.HOLD
    t = 1.3 + 1 / RATE
    p = tuple(loop.plant.flat[0:3])
    sup.imu(t, t, (0.0, 0.0, 0.0))
    sup.pose(t, t, p, loop.plant.flat[6:10], (0, 0, 0), hover_ref(t))
    e = [p[i] - hover_ref(t).p[i] for i in range(3)]
    x = sup.law._x
    assert x[0:6] == [0.0] * 6 and x[12:15] == [0.0] * 3
    np.testing.assert_allclose(x[6:9], e, atol=1e-15)
    np.testing.assert_allclose(x[9:12], e, atol=1e-15)
