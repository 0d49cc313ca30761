"""`vtol-tracking montecarlo`: a seeded study converges everywhere and agrees with the
one-run simulator; shards merge into the single run; a replay reproduces its row."""

import json
import math
import shlex
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario
from vtol_tracking.core import frames
from vtol_tracking.core.controller import VelocityFreeController
from vtol_tracking.core.gains import lambda_bound
from vtol_tracking.core.metrics import norms
from vtol_tracking.core.plant import PlantState
from vtol_tracking.core.simulate import simulate
from vtol_tracking.studies import cli
from vtol_tracking.studies import montecarlo as mc

REPO = Path(__file__).resolve().parents[2]
PAPER = str(REPO / 'config' / 'paper.yaml')

# 50 runs x 28 s at 500 Hz: positions within 3 m, speeds up to 2 m/s, attitudes uniform on
# SO(3) (upside down included: the global part of the claim), rates up to 3 rad/s. Table 1's
# slow position loop settles in 21.5 s at most from there (the 1000-run study of
# docs/evidence.md takes 20 m, 5 m/s and 60 s), so 28 s leaves the 5 s hold.
SMALL = mc.StudyOptions(
    PAPER,
    n=50,
    seed=3,
    duration=28.0,
    rate=500.0,
    plant_rate=500.0,
    radius=3.0,
    speed=2.0,
    angular_rate=3.0,
)


@pytest.fixture(scope='module')
def small_study():
    # the convergence claim needs 500 Hz (the law's sampled-data limit) and 28 s
    return mc.run_study(SMALL, workers=1, progress=False)


def test_a_seeded_study_from_random_attitudes_converges_every_run(small_study, capsys):
    rows = small_study.rows
    tilts = [r['tilt0_deg'] for r in rows]
    with capsys.disabled():
        st = [r['settle_time_s'] for r in rows]
        print(
            f'\n{len(rows)} runs: settle {min(st):.1f}-{max(st):.1f} s, '
            f'initial tilt {min(tilts):.0f}-{max(tilts):.0f} deg'
        )
    assert [r['status'] for r in rows] == ['converged'] * 50
    assert max(tilts) > 150.0 and sum(t > 90.0 for t in tilts) >= 15  # upside down, often
    scen = load_scenario(PAPER)
    _, ref, *_ = mc.load(SMALL)
    lam = lambda_bound(scen.gains, scen.vehicle, float(np.max(norms(ref.a[:, :, 0]))))
    assert max(r['peak_thrust_N'] for r in rows) < lam  # (24)


@pytest.mark.parametrize('pick', ['slowest', 'most tilted'])
def test_batch_rows_equal_the_one_run_simulator(small_study, pick):
    rows = small_study.rows
    key = 'settle_time_s' if pick == 'slowest' else 'tilt0_deg'
    row = max(rows, key=lambda r: r[key])
    ic = mc.initial_conditions(SMALL, [row['run']], mc.load(SMALL)[1].p[0][:, 0])
    st = PlantState(*(tuple(ic[k][0]) for k in ('p', 'v', 'Q', 'omega')))
    ctrl = VelocityFreeController(load_scenario(PAPER).gains, fast=True)
    tr = simulate(
        load_scenario(PAPER),
        duration=SMALL.duration,
        control_rate=SMALL.rate,
        plant_rate=SMALL.plant_rate,
        initial_state=st,
        controller=ctrl,
        output_frame='paper',
        supervisor=False,  # the bare law, as the study runs it
    )
    e, qe = norms(tr.e), norms(tr.qe)
    bad = np.nonzero((e >= SMALL.e_tol) | (qe >= SMALL.q_tol))[0]
    assert tr.t[bad[-1] + 1] == pytest.approx(row['settle_time_s'], abs=1e-9)
    assert e[-1] == pytest.approx(row['final_e_m'], rel=1e-6, abs=1e-9)
    assert np.max(tr.thrust) == pytest.approx(row['peak_thrust_N'], rel=1e-9)
    assert np.max(norms(tr.tau)) == pytest.approx(row['peak_torque_Nm'], rel=1e-9)
    # the row's initial condition is the run's, in REP-103 frames
    np.testing.assert_allclose(
        [row['p0_x'], row['p0_y'], row['p0_z']], frames.vec_paper_to_ros(ic['p'][0]), atol=0
    )


def test_outputs_and_figures(small_study, tmp_path):
    summary = mc.write(small_study, tmp_path)
    assert summary['converged'] == 50 and summary['fraction_converged'] == 1.0
    assert summary['failures'] == [] and summary['thrust_within_lambda']
    assert json.loads((tmp_path / 'summary.json').read_text()) == summary
    assert len(mc.read_rows(tmp_path / 'runs.csv')) == 50
    timing = json.loads((tmp_path / 'timing.json').read_text())
    assert timing['runs'] == 50 and timing['simulated_s'] == 50 * SMALL.duration
    for name in ('settle_time_hist.png', 'settle_time_vs_initial.png', 'worst_run.png'):
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    curves = np.loadtxt(tmp_path / 'worst_run.csv', delimiter=',', skiprows=2)
    worst = max(small_study.rows, key=lambda r: r['settle_time_s'])
    assert summary['worst_run']['run'] == worst['run']
    assert curves[-1, 1] == pytest.approx(worst['final_e_m'], rel=1e-6)  # |e| at the end


# --- shards, merge, replay (a short set: 1 s, so the runs are 'not settled') -------------------
TINY = '--n 7 --seed 11 --duration 1 --hold 0.5 --rate 500 --quiet --no-plots'.split()
TINY = ['--config', PAPER, *TINY]


def _files(d):
    return (d / 'summary.json').read_text(), (d / 'runs.csv').read_text()


def test_shards_merge_into_the_single_run_exactly(tmp_path):
    # the single run uses 2 worker processes, the shards 1 each: also worker-count independence
    whole = tmp_path / 'whole'
    assert cli.main(['montecarlo', *TINY, '--workers', '2', '--out', str(whole)]) == 0
    shards = []
    for k in (1, 2, 3):
        d = tmp_path / f'shard{k}'
        assert (
            cli.main(['montecarlo', *TINY, '--workers', '1', '--shard', f'{k}/3', '--out', str(d)])
            == 0
        )
        shards.append(str(d))
    assert [len(mc.read_rows(Path(d) / 'runs.csv')) for d in shards] == [2, 2, 3]
    merged = tmp_path / 'merged'
    assert cli.main(['montecarlo', 'merge', *shards, '--out', str(merged), '--no-plots']) == 0
    assert _files(merged) == _files(whole)
    assert (merged / 'worst_run.csv').read_text() == (whole / 'worst_run.csv').read_text()
    # a shard missing, or one merged twice, is refused
    with pytest.raises(ValueError, match='missing'):
        mc.merge(shards[:2], tmp_path / 'bad', plots=False)
    with pytest.raises(ValueError, match='duplicated'):
        mc.merge(shards + shards[:1], tmp_path / 'bad', plots=False)
    # --replay K reruns run K alone and reproduces its row
    rows = {r['run']: r for r in mc.read_rows(whole / 'runs.csv')}
    rep = tmp_path / 'replay'
    assert cli.main(['montecarlo', *TINY, '--replay', '5', '--out', str(rep)]) == 0
    got = json.loads((rep / 'replay_5.json').read_text())
    want = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in rows[5].items()}
    assert got == want
    trace = np.loadtxt(rep / 'replay_5.csv', delimiter=',', skiprows=1)
    assert trace.shape[0] == 501
    assert np.linalg.norm(trace[-1, 1:4]) == pytest.approx(rows[5]['final_e_m'], rel=1e-6)


# --- failures (1 s from random attitudes, judged on the attitude alone: |e| < 100 m and
# |q~| < 0.03 held for the last 0.5 s): the runs left with the largest attitude error miss it,
# so a seeded set of 8 has both outcomes
FAILING = '--n 8 --seed 11 --duration 1 --hold 0.5 --rate 500 --e-tol 100 --q-tol 0.03'.split()
FAILING = ['--config', PAPER, *FAILING, '--quiet', '--no-plots']


def test_every_failure_carries_its_initial_condition_seed_and_a_replay_that_reruns_it(tmp_path):
    study = tmp_path / 'study'
    assert cli.main(['montecarlo', *FAILING, '--workers', '1', '--out', str(study)]) == 0
    summary = json.loads((study / 'summary.json').read_text())
    rows = {r['run']: r for r in mc.read_rows(study / 'runs.csv')}
    failed = sorted(k for k, r in rows.items() if r['status'] != 'converged')
    assert 0 < len(failed) < len(rows), [r['status'] for r in rows.values()]
    assert [f['run'] for f in summary['failures']] == failed  # every failure, and only those
    assert summary['converged'] == len(rows) - len(failed)
    # each failure's initial condition is its seed's and index's (REP-103), as in its row
    opts = mc.StudyOptions(**summary['options'])
    assert (opts.seed, opts.n, opts.q_tol) == (11, 8, 0.03)
    ic = mc.initial_conditions(opts, failed, mc.load(opts)[1].p[0][:, 0])
    for j, f in enumerate(summary['failures']):
        r, ini = rows[f['run']], f['initial']
        assert f['seed'] == 11 and f['status'] == r['status'] == 'not settled'
        assert ini['position'] == [r['p0_x'], r['p0_y'], r['p0_z']]
        assert ini['velocity'] == [r['v0_x'], r['v0_y'], r['v0_z']]
        assert ini['orientation_xyzw'] == [r['q0_x'], r['q0_y'], r['q0_z'], r['q0_w']]
        assert ini['angular_velocity'] == [r['w0_x'], r['w0_y'], r['w0_z']]
        assert ini['tilt_deg'] == r['tilt0_deg'] and f['final_qe'] == r['final_qe']
        np.testing.assert_array_equal(ini['position'], frames.vec_paper_to_ros(ic['p'][j]))
        np.testing.assert_array_equal(ini['velocity'], frames.vec_paper_to_ros(ic['v'][j]))
        np.testing.assert_array_equal(
            ini['angular_velocity'], frames.vec_paper_to_ros(ic['omega'][j])
        )
        argv = shlex.split(f['replay'])
        assert argv[:2] == ['vtol-tracking', 'montecarlo'], f['replay']
        assert argv[-2:] == ['--replay', str(f['run'])] and '--seed' in argv, f['replay']
    # the replay command of the worst failure, run as given, reruns exactly that run
    worst = max(summary['failures'], key=lambda f: f['final_qe'])
    k, rep = worst['run'], tmp_path / 'replay'
    argv = shlex.split(worst['replay'])[1:] + ['--out', str(rep), '--quiet', '--no-plots']
    assert cli.main(argv) == 0
    want = {
        key: (None if isinstance(v, float) and math.isnan(v) else v) for key, v in rows[k].items()
    }
    assert json.loads((rep / f'replay_{k}.json').read_text()) == want
    with open(rep / f'replay_{k}.csv') as fh:
        cols = fh.readline().strip().split(',')
    tr = np.loadtxt(rep / f'replay_{k}.csv', delimiter=',', skiprows=1)

    def col(*names):
        return tr[:, [cols.index(n) for n in names]]

    t = col('t')[:, 0]
    assert t[-1] == pytest.approx(1.0) and t[0] == 0.0
    np.testing.assert_allclose(
        col('p_x', 'p_y', 'p_z')[0], worst['initial']['position'], rtol=1e-8
    )
    np.testing.assert_allclose(
        col('q_x', 'q_y', 'q_z', 'q_w')[0],
        worst['initial']['orientation_xyzw'],
        rtol=1e-8,
        atol=1e-9,
    )
    qe = np.linalg.norm(col('qe_x', 'qe_y', 'qe_z'), axis=1)
    assert qe[-1] == pytest.approx(worst['final_qe'], rel=1e-6)
    assert np.linalg.norm(col('e_x', 'e_y', 'e_z')[-1]) == pytest.approx(
        worst['final_e_m'], rel=1e-6
    )
    assert np.max(col('thrust')) == pytest.approx(rows[k]['peak_thrust_N'], rel=1e-6)
    # why it failed, from its own trace: |q~| >= q_tol within the last hold window
    assert np.max(qe[t >= 1.0 - 0.5 - 1e-9]) >= 0.03


def test_initial_conditions_depend_only_on_seed_and_run():
    _, ref, *_ = mc.load(SMALL)
    p0 = ref.p[0][:, 0]
    a = mc.initial_conditions(SMALL, [4, 9], p0)
    b = mc.initial_conditions(
        mc.StudyOptions(
            PAPER, n=10, seed=3, radius=SMALL.radius, speed=SMALL.speed, controller_init='random'
        ),
        [9],
        p0,
    )
    for k in ('p', 'v', 'Q', 'omega'):
        np.testing.assert_array_equal(a[k][1], b[k][0])
    assert np.any(b['x'] != 0) and np.all(a['x'] == 0)
    big = mc.initial_conditions(mc.StudyOptions(PAPER, n=2000, seed=1), range(2000), p0)
    r = np.linalg.norm(big['p'] - p0, axis=1)
    assert r.max() <= 20.0 and np.median(r) == pytest.approx(20.0 * 0.5 ** (1 / 3), rel=0.05)
    assert np.linalg.norm(big['v'], axis=1).max() <= 5.0
    assert np.linalg.norm(big['omega'], axis=1).max() <= 3.0
    # uniform on SO(3): the body thrust axis is uniform on the sphere, cos(tilt) ~ U(-1, 1)
    c = np.cos(np.radians(mc.tilt_deg(big['Q'])))
    assert abs(np.mean(c)) < 0.05 and np.mean(c < -0.5) == pytest.approx(0.25, abs=0.03)


@pytest.mark.parametrize(
    'kw, msg',
    [
        ({'hold': 40.0}, '--hold'),
        ({'controller': 'pid'}, '--controller'),
        ({'n': 0}, '--n'),
        ({'gains': {'k_qq': 1.0}}, 'gains.k_qq'),
    ],
)
def test_bad_options_are_named(kw, msg):
    with pytest.raises(ValueError, match=msg):
        mc.StudyOptions(PAPER, **kw)


@pytest.mark.parametrize('shard', ['0/3', '4/3', 'x'])
def test_bad_shards_are_refused(shard):
    with pytest.raises(ValueError, match='--shard'):
        mc.shard_range(10, shard)


def test_a_replayed_run_writes_its_trace_and_its_figure(tmp_path):
    """`--replay K` with plots (the default): the run's CSV, JSON and one PNG of its curves."""
    pytest.importorskip('matplotlib')
    from PIL import Image

    argv = [a for a in TINY if a != '--no-plots']
    assert cli.main(['montecarlo', *argv, '--replay', '3', '--out', str(tmp_path)]) == 0
    row = json.loads((tmp_path / 'replay_3.json').read_text())
    assert row['run'] == 3 and row['status'] == 'not settled'  # 1 s: the horizon
    trace = np.loadtxt(tmp_path / 'replay_3.csv', delimiter=',', skiprows=1)
    assert trace.shape[0] == 501  # 1 s at 500 Hz, both ends
    with Image.open(tmp_path / 'replay_3.png') as im:
        assert im.size[0] > 400 and im.size[1] > 300
