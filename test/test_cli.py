"""`vtol-tracking simulate` and `check-gains` as a user runs them (the pip entry point)."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def cli():
    exe = Path(sys.executable).parent / 'vtol-tracking'
    if not exe.exists():
        exe = shutil.which('vtol-tracking')
    if exe is None:
        pytest.fail(
            'vtol-tracking is not on PATH: `pip install -e .` must install the console script'
        )
    return [str(exe)]


def test_pip_install_puts_the_cli_on_path(capsys):
    out = subprocess.run(cli() + ['--help'], capture_output=True, text=True, check=True).stdout
    # the subcommand list is '{simulate,check-gains,...}': compare whole names, not substrings
    import re

    listed = set(re.findall(r'^    ([a-z][a-z-]+)(?:\s|$)', out, re.M))
    assert listed >= {
        'simulate',
        'check-gains',
        'sim',
        'inspect',
        'plot',
        'bag',
        'montecarlo',
        'compare',
        'interfaces',
    }, listed
    from vtol_tracking.cli import main

    # every one of them runs (its own --help), in this process: the entry point is proven above
    for verb in sorted(listed):
        with pytest.raises(SystemExit) as done:
            main([verb, '--help'])
        out, err = capsys.readouterr()
        assert done.value.code == 0 and 'usage: vtol-tracking ' + verb in out, (verb, err)


def test_simulate_writes_csv_and_figure_and_prints_a_summary(tmp_path):
    csv, png = tmp_path / 'run.csv', tmp_path / 'run.png'
    p = subprocess.run(
        cli()
        + [
            'simulate',
            '--config',
            str(REPO / 'config' / 'paper.yaml'),
            '--duration',
            '3',
            '--rate',
            '500',
            '--out',
            str(csv),
            '--plot',
            str(png),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    for needle in ('settle', 'final', 'peaks', 'thrust', 'real time'):
        assert needle in p.stdout
    assert '100.0 %' in p.stderr  # progress
    data = np.loadtxt(csv, delimiter=',', skiprows=1)
    assert data.shape[0] == 1501
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_simulate_reports_divergence_with_a_nonzero_exit(tmp_path):
    p = subprocess.run(
        cli()
        + [
            'simulate',
            '--config',
            str(REPO / 'config' / 'paper.yaml'),
            '--duration',
            '1',
            '--rate',
            '200',
            '--quiet',
            '--bare',
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert p.returncode == 3 and 'DIVERGED' in p.stdout and 'Sampled-data' in p.stderr


def test_check_gains_prints_the_certificate_and_its_verdict():
    ok = subprocess.run(
        cli() + ['check-gains', str(REPO / 'config' / 'paper.yaml')],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0 and 'certificate: valid' in ok.stdout
    assert 'Condition (36)' in ok.stdout and 'Assumption 1' in ok.stdout
    slow = subprocess.run(
        cli() + ['check-gains', str(REPO / 'config' / 'paper.yaml'), '--rate', '200'],
        capture_output=True,
        text=True,
    )
    assert slow.returncode == 1 and '[WARN] Sampled-data' in slow.stdout


def test_a_bad_config_is_an_error_message_not_a_traceback(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text((REPO / 'config' / 'paper.yaml').read_text().replace('k_q: 40.0', 'k_q: -40.0'))
    p = subprocess.run(
        cli() + ['simulate', '--config', str(bad), '--duration', '1'],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and 'gains.k_q' in p.stderr and 'Traceback' not in p.stderr


def test_check_gains_accounts_for_a_pose_derived_angular_velocity():
    p = subprocess.run(
        cli()
        + [
            'check-gains',
            str(REPO / 'config' / 'paper.yaml'),
            '--angular-velocity-source',
            'pose',
        ],
        capture_output=True,
        text=True,
    )
    assert (
        p.returncode == 1
        and 'angular velocity from pose' in p.stdout
        and 'delay 3.000 ms' in p.stdout
    )
    assert '[WARN] Sampled-data' in p.stdout and 'gain margin' in p.stdout
    for source in ('imu', 'pose'):
        ok = subprocess.run(
            cli()
            + [
                'check-gains',
                str(REPO / 'config' / 'mocap_200hz.yaml'),
                '--angular-velocity-source',
                source,
            ],
            capture_output=True,
            text=True,
        )
        assert ok.returncode == 0 and 'certificate: valid' in ok.stdout, ok.stdout
