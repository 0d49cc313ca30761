"""`inspect` on a paper run recorded from the ROS nodes agrees with the offline simulation."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.bag.report import bag_report
from vtol_tracking.config import load_scenario
from vtol_tracking.core.metrics import settle_time
from vtol_tracking.core.simulate import simulate

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / 'config' / 'paper.yaml'
DURATION = 6.0  # s of the paper scenario, recorded through the nodes


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    bag = tmp_path_factory.mktemp('run') / 'paper'
    exe = Path(sys.executable).parent / 'vtol-tracking'
    p = subprocess.run(
        [
            str(exe),
            'sim',
            '--config',
            str(PAPER),
            '--duration',
            str(DURATION),
            '--record',
            str(bag),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert f'bag       : {bag}' in p.stdout and 'figures' in p.stdout
    return bag, p.stdout + p.stderr


def test_recorded_run_metrics_agree_with_offline_simulation(recorded):
    """Every signal inspect computes, at every stamp the bag holds, equals the offline run of the
    same config; and so do the summary metrics that do not depend on which samples were kept."""
    from vtol_tracking.bag.series import load, tracking_series

    bag, _ = recorded
    # |e| < 2 m from 3.73 s on (the 5 cm settle of 16.3 s needs a longer run: test_lockstep)
    m = bag_report(bag, tol_m=2.0)['metrics']
    off = simulate(load_scenario(PAPER), duration=DURATION, control_rate=500.0)
    assert m['settle_time_s'] == pytest.approx(settle_time(off.t, off.e, 2.0), abs=0.05)
    assert 3.0 < m['settle_time_s'] < DURATION - 1.0
    assert m['peak_thrust_N'] == pytest.approx(float(np.max(off.thrust)), rel=0.005)
    s = tracking_series(*load(bag))
    # e and ev interpolate the 25 Hz reference of the compact bag onto pose stamps
    # (error ~ a dt^2/8),
    # and q~ interpolates the pose where a best-effort pose sample was dropped;
    # v_hat needs p_dot_d, which the controller estimates from two reference samples: skip t = 0
    for key, ref, t_from, atol in (
        ('e', off.e, 0.0, 1e-4),
        ('ev', off.ev, 0.0, 1e-4),
        ('qe', off.qe, 0.0, 1e-4),
        ('vhat', off.vhat, 0.01, 1e-4),
    ):  # p_dot_d estimated from samples
        ok = np.all(np.isfinite(s[key]), axis=1) & (s['t'] >= t_from)
        assert ok.sum() > 500, f'{key}: only {ok.sum()} samples in the bag'
        idx = [off.at(t) for t in s['t'][ok]]
        np.testing.assert_allclose(s[key][ok], ref[idx], rtol=0, atol=atol, err_msg=key)


def test_demo_recording_writes_the_papers_figures_beside_the_bag(recorded):
    bag, out = recorded
    figs = sorted(p.name for p in (bag / 'figures').glob('*.png'))
    assert len(figs) == 7 and 'fig2_position_error.png' in figs and 'fig6_trajectory.png' in figs
    assert 'inspect   : settle' in out


def test_the_bag_holds_every_stream_to_the_end_of_the_run(recorded):
    """The launcher stops the nodes only once the recorder has the last samples of every stream
    (the tail of a reliable stream can arrive seconds late after a lost datagram)."""
    from vtol_tracking.bag.contract import is_stream
    from vtol_tracking.bag.read import read_bag

    bag, out = recorded
    d = read_bag(bag)
    streams = {k: s for k, s in d.series.items() if is_stream(k)}
    assert {
        '/pose',
        '/imu',
        '/cmd/wrench',
        '/controller/position_error',
        '/ground_truth/odom',
        '/reference/snap',
        '/clock',
    } <= set(streams)
    ends = {k: float(s.t[-1]) for k, s in streams.items()}
    # the generator previews the reference lookahead seconds beyond the clock
    import yaml

    v = yaml.safe_load(PAPER.read_text())['/**']['ros__parameters']
    period_ns = round(1e9 / v['reference_rate'])  # the last grid stamp within the preview
    preview = (round((DURATION + v['lookahead']) * 1e9) // period_ns * period_ns) * 1e-9
    want = {k: preview if k.startswith('/reference/') else DURATION for k in ends}
    short = {k: t for k, t in ends.items() if t != pytest.approx(want[k], abs=1e-9)}
    assert not short, short
    assert 'never got the end' not in out


def test_the_recorded_bag_is_in_log_time_order(recorded):
    """The launcher records header stamps, which arrive out of order across topics (the
    reference runs ahead, a resent sample comes late); the file holds them in log-time order,
    as rosbag2 writes it (read with the mcap library, CRCs checked)."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    bag, _ = recorded
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        logs = [
            r.log_time
            for r in StreamReader(f, validate_crcs=True).records
            if isinstance(r, Message)
        ]
    assert len(logs) > 900 * DURATION  # the compact profile: ~940 messages a second
    late = sum(1 for a, b in zip(logs, logs[1:]) if b < a)
    assert late == 0, f'{late} messages out of log-time order'
