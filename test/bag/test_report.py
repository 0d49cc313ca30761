"""inspect's metrics on bags whose answers are known: a synthetic run, an offline paper run
written as a bag (must agree with the offline summary), and a plain pose + reference bag."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from vtol_tracking.bag.read import TopicNames
from vtol_tracking.bag.report import ReportOptions, bag_report

from . import synth
from .helpers import dir_size, run_cli_here


@pytest.fixture(scope='module')
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp('synth') / 'run'
    return path, synth.write_synthetic(path)


def _paper_trace(duration: float):
    from vtol_tracking.config import load_scenario
    from vtol_tracking.core.simulate import simulate

    from .helpers import REPO

    scen = load_scenario(REPO / 'config' / 'paper.yaml')
    return simulate(scen, duration=duration, control_rate=500.0, plant_rate=1000.0)


@pytest.fixture(scope='module')
def paper_trace():
    """The paper's 40 s at 500 Hz, offline."""
    return _paper_trace(40.0)


def _first(trace, duration: float):
    """The first ``duration`` s of an offline trace: the run is causal, so these are the
    samples a run of that duration gives (without its end-of-run supervisor status)."""
    n = int(np.searchsorted(trace.t, duration + 1e-9, side='right'))
    cut = {
        f.name: getattr(trace, f.name)[:n]
        for f in dataclasses.fields(trace)
        if isinstance(getattr(trace, f.name), np.ndarray)
        and getattr(trace, f.name).shape[:1] == trace.t.shape
    }
    return dataclasses.replace(trace, **cut, supervisor=None)


@pytest.fixture(scope='module')
def paper_full_bag(tmp_path_factory, paper_trace):
    """The paper's first 20 s (it settles at 16.3 s) as a full bag (every contract topic at
    500 Hz), its metrics and the trace (the 40 s run's first 20 s)."""
    from vtol_tracking.bag.trace import write_trace_bag

    trace = _first(paper_trace, 20.0)
    assert trace.t.size == 10001 and trace.t[-1] == 20.0
    bag = write_trace_bag(trace, tmp_path_factory.mktemp('full') / 'paper')
    return bag, bag_report(bag)['metrics'], trace


def test_metrics_of_a_synthetic_run_are_the_known_ones(synthetic):
    bag, s = synthetic
    out = bag_report(bag, tol=0.05, max_thrust_N=30.9)
    M, A = out['metrics'], out['absent']
    keep = np.ones(synth.N, dtype=bool)
    keep[list(synth.GAP)] = False
    t, en = s['t'][keep], np.linalg.norm(s['e'][keep], axis=1)
    assert M['t0_s'] == synth.T0_NS / 1e9  # wall-clock bag: from the first pose
    assert M['settle_time_s'] == pytest.approx(2.31, abs=1e-9)  # 0.5 e^-t < 0.05 from t = ln 10 on
    after = t >= 2.31
    assert M['initial_e_m'] == pytest.approx(0.5, rel=1e-12)
    assert M['final_e_m'] == pytest.approx(en[-1], rel=1e-9)
    assert M['rms_e_after_settle_m'] == pytest.approx(np.sqrt(np.mean(en[after] ** 2)), rel=1e-9)
    assert M['max_e_after_settle_m'] == pytest.approx(en[after].max(), rel=1e-9)
    assert M['final_ev_mps'] == pytest.approx(
        en[-1] / synth.TAU, rel=1e-6
    )  # v~ = de/dt = -e / tau
    assert M['final_vhat_err_mps'] == pytest.approx(0.01, rel=1e-9)
    assert M['final_qe'] == pytest.approx(math.sin(s['alpha'][-1] / 2), rel=1e-6)
    assert M['max_qe_after_settle'] == pytest.approx(math.sin(0.1 * math.exp(-2.31)), rel=1e-6)
    assert (
        M['thrust_min_N'] == pytest.approx(s['thrust'][keep].min()) and M['peak_thrust_N'] <= 31.0
    )
    assert M['peak_torque_Nm'] == pytest.approx(
        np.linalg.norm(s['tau'][keep], axis=1).max(), rel=1e-12
    )
    sent = keep.copy()
    sent[synth.MISSING] = False
    assert (
        M['saturated_steps'] == int(np.count_nonzero(s['thrust'][sent] >= 30.9))
        and M['saturation_source'] == 'limits'
    )
    assert M['pose_gaps_over_2x_median'] == 1 and M['pose_largest_gap_s'] == pytest.approx(
        0.06, abs=1e-9
    )
    assert M['commands_missing'] == 1 and M['commands_late'] == 1
    assert M['command_latency_median_s'] == pytest.approx(synth.LATENCY_S, abs=1e-9)
    assert M['command_latency_max_s'] == pytest.approx(synth.LATE_S, abs=1e-9)
    assert A == {}
    rows = {r['name']: r for r in out['topics']}
    assert (
        rows['/pose']['count'] == synth.N - len(synth.GAP)
        and rows['/pose']['gaps_over_2x_median'] == 1
    )
    assert rows['/reference/pose']['rate_hz'] == pytest.approx(100.0)


def test_a_plain_pose_and_reference_bag_gives_what_it_can_and_says_why_not_the_rest(tmp_path):
    from .test_read import jazzy_like_bag

    bag = jazzy_like_bag(tmp_path / 'other', n=300)
    names = TopicNames(pose='/mocap/uav/pose', reference_pose='/planner/setpoint')
    out = bag_report(bag, ReportOptions(names=names))
    M, A = out['metrics'], out['absent']
    assert M['initial_e_m'] == pytest.approx(0.5)
    assert M['settle_time_s'] == pytest.approx(2.32, abs=1e-9)  # 0.5 e^-t on a 20 ms grid
    for k in (
        'final_ev_mps',
        'final_vhat_err_mps',
        'final_qe',
        'peak_thrust_N',
        'saturated_steps',
        'commands_missing',
        'command_latency_median_s',
    ):
        assert M[k] is None and A[k], k
    assert 'ground_truth/odom' in A['final_ev_mps'] and 'cmd/wrench' in A['peak_thrust_N']
    assert out['signals']['pose'] == '/mocap/uav/pose' and out['signals']['odom'] is None


def test_inspect_on_an_offline_paper_run_agrees_with_the_offline_summary(
    paper_full_bag,
):
    from vtol_tracking.core.simulate import summarize as offline

    _, M, trace = paper_full_bag
    off = offline(trace)
    assert M['settle_time_s'] == pytest.approx(off['settle_time_s'], abs=1e-9)
    for k in ('final_e_m', 'final_ev_mps', 'peak_thrust_N', 'peak_torque_Nm'):
        assert M[k] == pytest.approx(off[k], rel=1e-9, abs=1e-12), k
    for k in ('final_qe', 'final_vhat_err_mps'):
        assert M[k] == pytest.approx(off[k], rel=1e-6, abs=1e-12), k
    assert M['saturated_steps'] == off['saturated_steps']
    assert M['initial_e_m'] == pytest.approx(
        math.sqrt(2.161**2 + 1.755**2 + 1), abs=2e-3
    )  # paper: e(0)


def test_compact_profile_keeps_a_40s_paper_run_under_5_MB(tmp_path, paper_trace, paper_full_bag):
    """Every contract topic at 500 Hz for 40 s, rate-limited as by the compact profile: under
    5 MB, where the full profile's first 20 s already take more."""
    from vtol_tracking.bag.trace import write_trace_bag
    from vtol_tracking.core.simulate import summarize as offline

    full = paper_full_bag[0]
    compact = write_trace_bag(paper_trace, tmp_path / 'compact', profile='compact')
    assert dir_size(compact) <= 5e6 < dir_size(full)
    b, off = bag_report(compact)['metrics'], offline(paper_trace)
    assert b['settle_time_s'] == pytest.approx(off['settle_time_s'], abs=0.01)  # a 100 Hz sample
    assert b['final_e_m'] == pytest.approx(off['final_e_m'], rel=1e-9)
    assert b['commands_missing'] == 0  # pose and wrench kept the same stamps


def test_inspect_cli_json_marks_absent_metrics_null_with_a_reason(synthetic, tmp_path, capsys):
    bag, _ = synthetic
    p = run_cli_here(
        capsys, 'inspect', str(bag), '--json', '--tol', '0.01', '--reference-twist-topic', '/nope'
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out['metrics']['settle_time_s'] == pytest.approx(
        3.92, abs=1e-9
    )  # 0.5 e^-t < 0.01: t > ln 50
    assert (
        out['metrics']['final_ev_mps'] is None
        and 'reference/twist' in out['absent']['final_ev_mps']
    )
    p = run_cli_here(capsys, 'inspect', str(bag))
    assert p.returncode == 0 and 'settle    : |e| < 0.05 m for good after 2.31 s' in p.stdout
    p = run_cli_here(capsys, 'inspect', str(tmp_path / 'missing'))
    assert p.returncode == 1 and 'does not exist' in p.stderr
    p = run_cli_here(capsys, 'inspect', str(bag), '--tol', '-1')
    assert p.returncode == 2 and 'tol' in p.stderr


def test_inspect_two_bags_prints_their_metrics_side_by_side(synthetic, tmp_path, capsys):
    """`inspect A B`: one column per bag, the values each bag's own report gives, n/a with the
    reason where a bag cannot give one; --json carries the same table."""
    full, _ = synthetic
    plain = tmp_path / 'plain'
    synth.write_synthetic(plain, with_controller=False)
    a, b = bag_report(full), bag_report(plain)
    assert a['metrics']['final_vhat_err_mps'] is not None
    assert b['metrics']['final_vhat_err_mps'] is None

    p = run_cli_here(capsys, 'inspect', str(full), str(plain), '--json')
    assert p.returncode == 0, p.stderr
    table = json.loads(p.stdout)
    assert table['bags'] == [str(full), str(plain)]
    M = table['metrics']
    assert M['settle_time_s'] == [pytest.approx(2.31, abs=1e-9), pytest.approx(2.31, abs=1e-9)]
    assert M['final_vhat_err_mps'] == [pytest.approx(0.01, rel=1e-9), None]
    assert M['message_count'] == [a['message_count'], b['message_count']]
    assert table['absent']['final_vhat_err_mps'][0] is None
    assert 'velocity_estimate' in table['absent']['final_vhat_err_mps'][1]
    assert table['topics']['/controller/velocity_estimate'] == [synth.N - len(synth.GAP) - 1, None]
    assert table['topics']['/pose'] == [synth.N - len(synth.GAP)] * 2

    p = run_cli_here(capsys, 'inspect', str(full), str(plain))
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    head = next(line for line in lines if line.startswith('metric'))
    assert head.split() == ['metric', 'run', 'plain']
    row = next(line for line in lines if line.startswith('final_vhat_err_mps '))
    assert row.split() == ['final_vhat_err_mps', '0.01', 'n/a']
    row = next(line for line in lines if line.startswith('settle_time_s '))
    assert row.split() == ['settle_time_s', '2.31', '2.31']
    assert any(line.startswith('  final_vhat_err_mps (plain): no controller') for line in lines)
    p = run_cli_here(capsys, 'inspect', str(full), str(tmp_path / 'missing'))
    assert p.returncode == 1 and 'does not exist' in p.stderr
