"""`vtol-tracking sim`: nodes as processes, progress, summary, clean Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from .harness import CONFIG, REPO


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


def test_sim_runs_the_nodes_and_prints_a_summary(tmp_path):
    p = _sim(
        ['--config', str(CONFIG / 'hover.yaml'), '--duration', '2', '--namespace', 'uav3'],
        tmp_path,
    )
    out, err = p.communicate(timeout=180)
    assert p.returncode == 0, err
    assert (
        'summary' in out and 'final     : |e| =' in out and '|v - v_d|' in out and 'peaks' in out
    ), out
    assert '|v_hat - v| = ' in out, out
    assert 'real time' in out
    assert 'namespace /uav3' in err
    assert 'Traceback' not in err
    assert {f.name for f in (tmp_path / 'logs').glob('*.log')} >= {
        'uav3.controller.log',
        'uav3.simulator.log',
        'uav3.trajectory_generator.log',
    }
    _no_tracebacks(tmp_path)


def test_ctrl_c_stops_everything_cleanly(tmp_path):
    p = _sim(['--config', str(CONFIG / 'paper.yaml'), '--duration', '600'], tmp_path)
    try:
        deadline = time.monotonic() + 60
        ctrl_log = tmp_path / 'logs' / 'controller.log'
        while time.monotonic() < deadline:
            if ctrl_log.exists() and 'certificate valid' in ctrl_log.read_text():
                break
            time.sleep(0.2)
        time.sleep(1.5)  # let it fly a little
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert 'interrupted' in err and 'Traceback' not in err, err
    assert 'summary' in out
    _no_tracebacks(tmp_path)


def test_record_starts_the_recorder(tmp_path):
    import importlib.util

    if importlib.util.find_spec('vtol_tracking.nodes.recorder') is None:
        pytest.skip('vtol_tracking.nodes.recorder is not there yet')
    bag = tmp_path / 'bag'
    p = _sim(
        ['--config', str(CONFIG / 'hover.yaml'), '--duration', '1', '--record', str(bag)], tmp_path
    )
    out, err = p.communicate(timeout=180)
    assert p.returncode == 0, err
    assert f'bag       : {bag}' in out, out
    assert bag.exists()


def test_the_drain_waits_for_every_stream_topic_to_reach_the_end():
    """The end of the run is in the bag once every stream's latest stamp is within 0.1 s of it;
    status topics and the latched path do not count."""
    from vtol_tracking.launcher import streams_behind

    end = 39_900_000_000
    status = {
        'count:/pose': '4001',
        'last_stamp:/pose': '40000000000',
        'last_stamp:/controller/position_error': '37760000000',
        'last_stamp:/controller/status': '39000000000',
        'last_stamp:/reference/path': '0',
        'last_stamp:/uav1/simulator/status': '1',
        'publishers:/pose': '1',
    }
    assert streams_behind(status, end) == {'/controller/position_error': pytest.approx(37.76)}
    status['last_stamp:/controller/position_error'] = '39990000000'
    assert streams_behind(status, end) == {}
