"""`vtol-tracking replay`: recorded flights through the controller, offline.

A lockstep bag recorded whole replays bit for bit with its own parameters (bags/sample and a run
recorded here through the real nodes); other gains give what a VelocityFreeController stepped
directly on the bag's samples gives; a mocap-style bag with other topic names and no parameters
replays with --config and reproduces the offline simulation that made it; thinned bags are
flagged approximate."""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rosbags')

from vtol_tracking.bag import replay as rp  # noqa: E402
from vtol_tracking.bag.read import read_bag  # noqa: E402
from vtol_tracking.config import load_scenario, parameters_from_yaml  # noqa: E402
from vtol_tracking.core import frames  # noqa: E402
from vtol_tracking.core.controller import VelocityFreeController  # noqa: E402
from vtol_tracking.core.trajectory import Reference  # noqa: E402
from vtol_tracking.errors import ReplayError  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / 'config' / 'paper.yaml'
SAMPLE = REPO / 'bags' / 'sample'
REF_TOPICS = ['/reference/pose', '/reference/accel', '/reference/jerk', '/reference/snap']


@pytest.fixture(scope='module')
def fresh(tmp_path_factory):
    """A 3 s lockstep paper run recorded through the real nodes with the replay profile (~10 s
    wall: three node processes and the recorder start and stop)."""
    bag = tmp_path_factory.mktemp('replay') / 'paper'
    # the reference on the pose grid, so the independent stepping below needs no extrapolation
    text = PAPER.read_text()
    assert 'reference_rate: 25.0 ' in text
    config = bag.parent / 'paper.yaml'
    config.write_text(text.replace('reference_rate: 25.0 ', 'reference_rate: 500.0 '))
    exe = Path(sys.executable).parent / 'vtol-tracking'
    p = subprocess.run(
        [str(exe), 'sim', '--config', str(config), '--duration', '3', '--record', str(bag)]
        + ['--profile', 'replay', '--no-report'],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    return bag


@functools.lru_cache(maxsize=None)
def _rosbags_read(bag, topics: tuple):
    """read_bag with rosbags' deserializer (not the replay's CDR path), once per bag and topic
    set: the bags are not changed after they are written."""
    return read_bag(bag, topics=list(topics), via_rosbags=True)


def _recorded_wrench(bag) -> dict:
    """stamp ns -> (fx, fy, fz, tx, ty, tz) of the first cmd/wrench at each stamp, read with
    rosbags' deserializer (not the replay's CDR path)."""
    s = _rosbags_read(bag, ('/cmd/wrench',)).series['/cmd/wrench']
    out = {}
    for ns, f, tq in zip(s.t_ns, s['force'], s['torque']):
        out.setdefault(int(ns), (*f, *tq))
    return out


def _pose_stamps(bag) -> set:
    # every topic's stamps are read, deserialized or not
    return {int(ns) for ns in _rosbags_read(bag, ('/cmd/wrench',)).series['/pose'].t_ns}


def _assert_bit_identical(bag):
    res = rp.replay(bag)
    c = res.comparison
    stamps = _pose_stamps(bag)
    assert res.parameters.source == 'bag' and res.own_parameters and res.timing == 'stamp'
    assert c['bit_identical'] and c['complete'], c
    assert c['compared'] == c['identical'] == len(stamps) == res.stamp_ns.size
    assert res.approximate == [] and res.verdict == 'bit-identical'
    # the same floats as rosbags reads them, at every pose stamp
    rec = _recorded_wrench(bag)
    assert set(rec) >= stamps
    got = np.array([rec[int(ns)] for ns in res.stamp_ns])
    assert np.array_equal(got, res.wrench)
    # and the replay holds the law's commands, not zeros (the final zero command is left out)
    assert c['final_command'] == 1 and np.all(res.thrust > 20.0)
    return res


def test_the_sample_bag_replays_bit_for_bit():
    """bags/sample: 20 s, pose and imu at 500 Hz, the reference at 100 Hz (taken to each pose
    stamp by its Taylor polynomial), recorded with the replay profile."""
    res = _assert_bit_identical(SAMPLE)
    assert res.stamp_ns.size == 10001


def test_a_freshly_recorded_lockstep_bag_replays_bit_for_bit(fresh):
    res = _assert_bit_identical(fresh)
    assert res.stamp_ns.size == 1501


# --- an independent controller on the bag's samples ----------------------------------------------
def _law_on_bag(bag, gains, changes=()):
    """thrust (N,), tau (N, 3) body FLU of a VelocityFreeController stepped on the pose, gyro
    and reference samples of every pose stamp (read by rosbags, frames by core.frames, Q
    normalized, the config's limits), with ``changes`` [(stamp ns, {gain: value})] applied from
    the first stamp after each. The reference velocity is zero: the law's commands do not use
    it (it only enters v_hat)."""
    scen = load_scenario(PAPER)
    d = _rosbags_read(bag, ('/pose', '/imu', *REF_TOPICS)).series
    pose, imu = d['/pose'], d['/imu']
    gyro = {int(ns): w for ns, w in zip(imu.t_ns, imu['angular_velocity'])}
    refs = {}
    for k, part in zip(REF_TOPICS, ('p', 'a', 'j', 's')):
        s = d[k]
        arr = s['position'] if part == 'p' else (s['linear'] if part == 'a' else s['vector'])
        for i, ns in enumerate(s.t_ns):
            refs.setdefault(int(ns), {})[part] = arr[i]
            if part == 'p':
                x, y, z, w = s['orientation'][i]
                refs[int(ns)]['yaw'] = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    law = VelocityFreeController(gains, scen.vehicle)
    law.max_dt = 3.0 / 500.0  # the supervisor's gap: 3 control periods
    pending = list(changes)
    thrust, tau = [], []
    for ns, pos, ori in zip(pose.t_ns, pose['position'], pose['orientation']):
        ns = int(ns)
        while pending and pending[0][0] < ns:
            law.set_gains(dataclasses.replace(law.gains, **pending.pop(0)[1]))
        t = ns * 1e-9
        r = refs[ns]
        ref = frames.reference_ros_to_paper(
            Reference(t, r['p'], np.zeros(3), r['a'], r['j'], r['s'], r['yaw'])
        )
        Q = frames.quat_ros_to_paper(ori)
        out = law.step(
            t,
            frames.vec_ros_to_paper(pos),
            Q / np.linalg.norm(Q),
            frames.vec_ros_to_paper(gyro[ns]),
            ref,
        )
        T, tq, _ = scen.supervisor.limits.saturate(out.thrust, out.tau)
        thrust.append(T)
        tau.append(frames.vec_paper_to_ros(np.asarray(tq)))
    return np.array(thrust), np.array(tau)


def test_a_what_if_with_another_k_q_equals_the_law_stepped_on_the_same_inputs(fresh):
    scen = load_scenario(PAPER)
    res = rp.replay(fresh, overrides={'gains.k_q': 60})
    assert not res.own_parameters and res.verdict.startswith('what-if')
    assert res.comparison['identical'] == 0 and res.comparison['max_abs_torque_Nm'] > 0.1
    T, tau = _law_on_bag(fresh, dataclasses.replace(scen.gains, k_q=60.0))
    np.testing.assert_allclose(res.thrust, T, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.tau, tau, rtol=1e-9, atol=1e-9)
    # open loop, k_q moves the torque only: the thrust is F's (21), which k_q does not enter
    rec = _recorded_wrench(fresh)
    np.testing.assert_array_equal(res.thrust, [rec[int(ns)][2] for ns in res.stamp_ns])
    # and the bag's own gains stepped the same way give the recorded torque
    _, tau0 = _law_on_bag(fresh, scen.gains)
    np.testing.assert_allclose(
        tau0, [rec[int(ns)][3:] for ns in res.stamp_ns], rtol=1e-9, atol=1e-9
    )


def _copy_with_gain_change(src, dst, at_ns: int, change: dict):
    """``src`` with one more controller/parameters event at ``at_ns``: the first one's values
    with ``change`` (as the controller publishes after an accepted ``ros2 param set``)."""
    from rosbags.rosbag2 import Reader

    from vtol_tracking.bag.trace import _parameter_event
    from vtol_tracking.bag.write import BagWriter, jazzy_typestore

    ts = jazzy_typestore()
    T = ts.types
    with Reader(src) as r, BagWriter(dst) as w:
        conns = {c.id: w.add_topic(c.topic, c.msgtype) for c in r.connections}
        pc = [c for c in r.connections if c.topic == '/controller/parameters'][0]
        first = next(raw for c, _, raw in r.messages(connections=[pc]))
        values = rp.parameter_values(ts.deserialize_cdr(first, pc.msgtype))
        values.update(change)
        sec, nsec = divmod(at_ns, 10**9)
        event = _parameter_event(ts, T['builtin_interfaces/msg/Time'](sec, nsec), values)
        done = False
        for c, t, raw in r.messages():
            if not done and t > at_ns:
                w.write(conns[pc.id], at_ns, bytes(ts.serialize_cdr(event, pc.msgtype)))
                done = True
            w.write(conns[c.id], t, raw)


def test_a_gain_change_in_flight_is_applied_from_the_first_pose_after_its_stamp(fresh, tmp_path):
    scen = load_scenario(PAPER)
    bag = tmp_path / 'changed'
    _copy_with_gain_change(fresh, bag, 1_000_000_000, {'gains.k_q': 60.0})
    inputs = rp.read_inputs(bag)  # read once, replayed twice
    res = rp.replay(bag, inputs=inputs)
    assert res.gain_changes == [(1_000_000_000, {'k_q': 60.0})]
    before = res.stamp_ns <= 1_000_000_000
    rec = _recorded_wrench(fresh)
    np.testing.assert_array_equal(
        res.wrench[before], [rec[int(ns)] for ns in res.stamp_ns[before]]
    )
    assert res.comparison['identical'] == before.sum() == 501
    T, tau = _law_on_bag(fresh, scen.gains, [(1_000_000_000, {'k_q': 60.0})])
    np.testing.assert_allclose(res.tau, tau, rtol=1e-9, atol=1e-9)
    assert (
        np.max(np.abs(res.tau[~before] - tau[~before]))
        < 1e-9
        < np.max(
            np.abs(res.tau[~before] - np.array([rec[int(ns)][3:] for ns in res.stamp_ns[~before]]))
        )
    )
    # -p pins a gain: the bag's change does not move it
    pinned = rp.replay(bag, overrides={'gains.k_q': 40.0}, inputs=inputs)
    assert pinned.gain_changes == [] and pinned.comparison['bit_identical']


# --- other bags --------------------------------------------------------------------------------
T0_NS = 1000 * 10**9  # a clock that does not start at 0 (a mocap system's own)


def _write_foreign(path, trace, frame='world', omit=()):
    """An offline trace as a motion-capture + autopilot bag: /mocap/pose and /mavros/imu/data
    only, stamped from T0_NS (the pose logged 1 us after the gyro), no controller/parameters,
    no reference; the poses of the steps in ``omit`` left out."""
    from vtol_tracking.bag.write import BagWriter, jazzy_typestore, make_qos

    ts = jazzy_typestore()
    T = ts.types
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    V3, Qt = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion']
    with BagWriter(path) as w:
        cp = w.add_topic('/mocap/pose', 'geometry_msgs/msg/PoseStamped', [make_qos(False)])
        ci = w.add_topic('/mavros/imu/data', 'sensor_msgs/msg/Imu', [make_qos(False)])
        for k in range(trace.t.size):
            ns = T0_NS + int(round(trace.t[k] * 1e9))
            h = Header(Time(*divmod(ns, 10**9)), frame)
            q = Qt(*map(float, trace.q[k]))
            point = T['geometry_msgs/msg/Point'](*map(float, trace.p[k]))
            pose = T['geometry_msgs/msg/PoseStamped'](h, T['geometry_msgs/msg/Pose'](point, q))
            z9 = np.zeros(9)
            gyro, f = V3(*map(float, trace.omega[k])), V3(0.0, 0.0, 9.8)
            imu = T['sensor_msgs/msg/Imu'](Header(h.stamp, 'base_link'), q, z9, gyro, z9, f, z9)
            w.write(ci, ns, bytes(ts.serialize_cdr(imu, imu.__msgtype__)))
            if k not in omit:
                w.write(cp, ns + 1000, bytes(ts.serialize_cdr(pose, pose.__msgtype__)))


@pytest.fixture(scope='module')
def paper_second():
    from vtol_tracking.core.simulate import simulate

    return simulate(load_scenario(PAPER), duration=1.0, control_rate=500.0)


def test_a_foreign_bag_replays_with_config_and_topic_options_as_the_offline_run(
    paper_second, tmp_path
):
    """No controller/parameters, no reference topics, other names: --config gives the
    parameters and the trajectory (from the first pose); the commands are the offline
    simulation's, which stepped the same supervisor on the same samples."""
    bag = tmp_path / 'mocap'
    _write_foreign(bag, paper_second)
    names = rp.ReplayTopics(pose='/mocap/pose', imu='/mavros/imu/data')
    inputs = rp.read_inputs(bag, names)
    with pytest.raises(ReplayError, match='--config'):
        rp.replay(bag, names=names, inputs=inputs)
    # 'pose' finds /mocap/pose (a relative name matches <ns>/pose); 'imu' finds nothing
    with pytest.raises(ReplayError, match='--imu-topic'):
        rp.replay(bag, config=PAPER)
    res = rp.replay(bag, config=PAPER, names=names, inputs=inputs)
    assert res.parameters.source == 'config' and res.stamp_ns.size == paper_second.t.size
    assert any('reference_source: internal' in w for w in res.warnings)
    assert res.comparison['compared'] == 0 and res.verdict.startswith('nothing to compare')
    np.testing.assert_allclose(res.thrust, paper_second.thrust, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.tau, paper_second.tau, rtol=1e-9, atol=1e-9)
    assert res.t[0] == pytest.approx(1000.0) and list(res.mode).count('TRACKING') == res.t.size
    # a pose frame the config does not name is refused, as the node refuses it
    other = tmp_path / 'map'
    _write_foreign(other, paper_second, frame='map')
    bad = rp.replay(other, config=PAPER, names=names)
    assert bad.supervisor['rejected_frame'] == res.stamp_ns.size and np.all(bad.thrust == 0.0)


def test_a_realtime_run_replays_on_receive_times_with_the_watchdog(paper_second, tmp_path):
    """mode: realtime replays in log-time order with the log time as the clock; a 20 ms pose
    outage gets the watchdog's commands, which hold the last thrust (TRACKING: within
    failsafe.pose_timeout) and the law's attitude, on the gyro."""
    names = rp.ReplayTopics(pose='/mocap/pose', imu='/mavros/imu/data')
    bag = tmp_path / 'mocap'
    _write_foreign(bag, paper_second)
    inputs = rp.read_inputs(bag, names)
    lock = rp.replay(bag, config=PAPER, names=names, inputs=inputs)
    rt = rp.replay(bag, config=PAPER, names=names, overrides={'mode': 'realtime'}, inputs=inputs)
    assert rt.timing == 'receive' and any('realtime run' in a for a in rt.approximate)
    assert rt.counts['ticks'] == 0  # a pose every 2 ms: the watchdog (3 ms) never fires
    # the law integrates over stamps and the freshest gyro is the stamp's: the same commands
    np.testing.assert_array_equal(rt.wrench, lock.wrench)
    gap = tmp_path / 'gap'
    _write_foreign(gap, paper_second, omit=range(200, 210))
    g = rp.replay(gap, config=PAPER, names=names, overrides={'mode': 'realtime'})
    ticks = g.source == 'tick'
    # the node's watchdog schedule (fs.Watchdog): the first tick 1.5 to 5 periods after the last
    # command (the pose logged at 398.001 ms), then one a period until the next pose (420.001 ms)
    t_ticks = g.stamp_ns[ticks] - T0_NS
    last_pose, next_pose = 199 * 2e6 + 1000, 210 * 2e6 + 1000
    assert last_pose + 3e6 - 2 <= t_ticks[0] <= last_pose + 10e6 + 2, t_ticks
    assert np.all(np.diff(t_ticks) == pytest.approx(2e6, abs=2)) and t_ticks[-1] <= next_pose + 2
    assert ticks.sum() == int((next_pose + 2 - t_ticks[0]) // 2e6) + 1
    last = g.wrench[(g.source == 'pose') & (g.stamp_ns == T0_NS + 199 * 2_000_000)][0]
    assert np.all(g.wrench[ticks][:, :3] == last[:3]) and set(g.mode[ticks]) == {'TRACKING'}
    tau = g.wrench[ticks][:, 3:]
    assert np.all(np.isfinite(tau)) and not np.all(tau == last[3:])


def _paper_parameters() -> dict:
    from vtol_tracking.ros import params

    flat = parameters_from_yaml(PAPER, 'controller')
    return params.check_values(params.CONTROLLER, flat, trajectory='optional')[1]


def test_a_compact_bag_is_flagged_approximate(paper_second, tmp_path):
    from vtol_tracking.bag.trace import write_trace_bag

    values = _paper_parameters()
    full = write_trace_bag(paper_second, tmp_path / 'full', parameters=values)
    compact = write_trace_bag(
        paper_second, tmp_path / 'compact', profile='compact', parameters=values
    )
    a, b = rp.replay(full), rp.replay(compact)
    assert a.parameters.source == b.parameters.source == 'bag' and b.own_parameters
    assert not any('decimated' in x for x in a.approximate)
    assert any('decimated relative to control_rate (100 Hz' in x for x in b.approximate)
    assert any('thinned the inputs' in x for x in b.approximate)
    assert b.verdict.startswith('approximate') and not b.comparison['bit_identical']
    assert b.stamp_ns.size == 101  # every kept pose answered


# --- the command line --------------------------------------------------------------------------
def test_the_command_writes_the_csv_the_figures_and_a_what_if(fresh, tmp_path, capsys):
    pytest.importorskip('matplotlib')
    from vtol_tracking.cli import main
    from vtol_tracking.core.simulate import Trace

    out = tmp_path / 'out'
    rc = main(['replay', str(fresh), '--out', str(out), '--strict', '--what-if', 'gains.k_q:=60'])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert 'verdict   : bit-identical' in text and 'what-if   : gains.k_q=60' in text
    with open(out / 'replay.csv') as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == Trace.CSV_COLUMNS + rp.CSV_EXTRA
    h = {k: i for i, k in enumerate(rows[0])}
    assert len(rows) - 1 == 1501
    rec = _recorded_wrench(fresh)
    for r in rows[1:]:
        ns = int(r[h['stamp_ns']])
        assert r[h['identical']] == '1' and float(r[h['thrust']]) == rec[ns][2]
        assert [float(r[h[f'tau_{a}']]) for a in 'xyz'] == list(rec[ns][3:])
    doc = json.loads((out / 'summary.json').read_text())
    assert doc['comparison']['bit_identical'] and doc['verdict'] == 'bit-identical'
    assert not doc['what_ifs'][0]['comparison']['bit_identical']
    figs = sorted(p.name for p in (out / 'figures').glob('*.png'))
    assert 'fig2_position_error.png' in figs and 'thrust_torque.png' in figs
    assert (out / 'replay_wrench.png').read_bytes()[:4] == b'\x89PNG'
    # --strict fails a replay that is not bit-identical; a bad -p is a usage error
    assert main(['replay', str(fresh), '-p', 'gains.k_q:=60', '--strict']) == 1
    assert main(['replay', str(fresh), '-p', 'gains.k_q=60']) == 2
    assert main(['replay', str(fresh), '-p', 'gains.k_q:=-1']) == 2
