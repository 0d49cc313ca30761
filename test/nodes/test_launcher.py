"""`vtol-tracking sim`: nodes as processes, progress, summary, clean Ctrl-C, exit codes."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from .harness import CONFIG, REPO

NUMBER = r'[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?'


def _sim(args, tmp_path, **kw):
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)  # the launcher reserves a domain of its own
    argv = [
        sys.executable,
        '-m',
        'vtol_tracking.cli',
        'sim',
        *args,
        '--log-dir',
        str(tmp_path / 'logs'),
    ]
    return subprocess.Popen(
        argv,
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        **kw,
    )


def _no_tracebacks(tmp_path):
    for log in (tmp_path / 'logs').glob('*.log'):
        text = log.read_text()
        assert 'Traceback' not in text, f'{log.name}:\n{text[-2000:]}'


def _orphans(tag: str) -> list:
    """Node processes still alive whose command line carries ``tag`` (e.g. the log dir)."""
    out = []
    for d in Path('/proc').iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if 'vtol_tracking.nodes.' in cmd and tag in cmd:
            out.append(cmd)
    return out


def _figure(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    assert m, f'{pattern!r} not in:\n{text}'
    return float(m.group(1))


def test_sim_runs_the_nodes_records_and_prints_a_summary_with_every_figure(tmp_path):
    """One run for two behaviours (each `sim` run starts four processes): the summary, and
    --record (--no-report: the report itself is test/bag/test_recorded_run's)."""
    bag = tmp_path / 'bag'
    p = _sim(
        [
            *('--config', str(CONFIG / 'hover.yaml'), '--duration', '2', '--namespace', 'uav3'),
            *('--record', str(bag), '--no-report'),
        ],
        tmp_path,
    )
    out, err = p.communicate(timeout=180)
    assert p.returncode == 0, err
    assert f'bag       : {bag}' in out, out
    assert (bag / 'metadata.yaml').is_file() and list(bag.glob('*.mcap'))
    assert 'inspect   :' not in out, out  # --no-report
    assert 'nan' not in out and 'unknown' not in out, out
    assert 'exited with code' not in err and 'Traceback' not in err, err
    assert _figure(rf'simulated : ({NUMBER}) s of 2 s', out) == pytest.approx(2.0, abs=1e-3)
    assert _figure(rf'({NUMBER})x real time', out) > 0.0
    e = _figure(rf'final     : \|e\| = ({NUMBER}) m', out)
    assert 0.0 < e < 3.0  # hover.yaml starts 1.7 m away
    assert _figure(rf'\|v - v_d\| = ({NUMBER}) m/s', out) >= 0.0
    assert _figure(rf'\|v_hat - v\| = ({NUMBER}) m/s at t = ({NUMBER}) s', out) >= 0.0
    assert _figure(rf'thrust ({NUMBER}) N', out) > 20.0  # about m g = 29.4 N
    assert 'mode      : TRACKING' in out
    assert 'namespace /uav3' in err
    assert {f.name for f in (tmp_path / 'logs').glob('*.log')} >= {
        'uav3.controller.log',
        'uav3.simulator.log',
        'uav3.trajectory_generator.log',
    }
    _no_tracebacks(tmp_path)
    assert not _orphans(str(tmp_path / 'logs')), _orphans(str(tmp_path / 'logs'))


def test_ctrl_c_stops_everything_cleanly_and_exits_0(tmp_path):
    p = _sim(['--config', str(CONFIG / 'paper.yaml'), '--duration', '600'], tmp_path)
    try:
        # the progress line shows |e| once the loop is flying: then interrupt
        for line in p.stderr:
            if re.search(rf'\|e\| = {NUMBER} m', line):
                break
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert 'interrupted' in err and 'Traceback' not in err and 'exited with code' not in err, err
    assert 'summary' in out and _figure(rf'simulated : ({NUMBER}) s', out) > 0.0
    _no_tracebacks(tmp_path)
    assert not _orphans(str(tmp_path / 'logs')), _orphans(str(tmp_path / 'logs'))
    ctrl = (tmp_path / 'logs' / 'controller.log').read_text()
    assert 'final command thrust 0 N' in ctrl  # the controller's last safe command


def test_a_missing_config_exits_2_naming_it(tmp_path):
    p = _sim(['--config', 'no_such_config', '--duration', '1'], tmp_path)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2, (out, err)
    assert "config 'no_such_config' is neither a file nor one of" in err
    assert 'paper.yaml' in err  # it lists what there is


def test_the_drain_waits_for_every_stream_topic_to_reach_the_end():
    """A stream is complete once its next sample (latest stamp + its last interval) would be
    past the end; without an interval, or with a slack, once its latest stamp is within the
    slack. Status topics and the latched path do not count."""
    from vtol_tracking.launcher.monitor import streams_behind

    end = 40_000_000_000
    status = {
        'count:/pose': '4001',
        'last_stamp:/pose': '40000000000',
        'last_interval:/pose': '2000000',
        # 100 Hz, one sample short of the end
        'last_stamp:/controller/position_error': '39990000000',
        'last_interval:/controller/position_error': '10000000',
        # 8 Hz decimation: the next sample (40.005 s) would be past the end
        'last_stamp:/controller/v_hat': '39880000000',
        'last_interval:/controller/v_hat': '125000000',
        'last_stamp:/reference/snap': '40020000000',  # the preview runs ahead
        'last_interval:/reference/snap': '10000000',
        'last_stamp:/controller/status': '39000000000',
        'last_stamp:/reference/path': '0',
        'last_stamp:/uav1/simulator/status': '1',
        'publishers:/pose': '1',
    }
    assert streams_behind(status, end) == {'/controller/position_error': pytest.approx(39.99)}
    assert streams_behind(status, end, slack_ns=100_000_000) == {}
    status['last_stamp:/controller/position_error'] = '40000000000'
    assert streams_behind(status, end) == {}
    del status['last_interval:/pose']
    status['last_stamp:/pose'] = '39000000000'  # no interval yet: the slack rule (0 by default)
    assert streams_behind(status, end) == {'/pose': pytest.approx(39.0)}
