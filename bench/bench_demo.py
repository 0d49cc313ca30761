#!/usr/bin/env python3
"""The recorded demo as a benchmark: `vtol-tracking sim --record` runs, each one measured.

Prints, per run and as a summary:
  * the real-time factor the launcher reports, and the wall time of the whole command;
  * CPU per process (launcher, the three nodes, the recorder), sampled from /proc over the
    middle of the run;
  * messages lost per stream: with ``--profile full`` (the default here) the bag holds every
    message the recorder got, so a stream's losses are the stamps missing from its regular grid
    (median period), from its first stamp to the end of the run. ``--profile compact`` (what
    `make demo` records) shows only losses that empty a whole rate-limit bucket.

    python bench/bench_demo.py [--runs 3] [--duration 40] [--config config/paper.yaml]
                               [--profile full|compact] [--no-dds-profile]

Asserts nothing. Each run has its own DDS domain (the launcher reserves one), localhost only.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from vtol_tracking.bag.contract import is_stream  # noqa: E402
from vtol_tracking.bag.read import read_bag  # noqa: E402

PROCESSES = ('vtol-tracking sim', 'trajectory_generator', 'controller', 'simulator', 'recorder')


def _cpu_ticks(pid: int) -> int | None:
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return int(fields[11]) + int(fields[12])  # utime + stime
    except (OSError, IndexError, ValueError):
        return None


def _processes(root_pid: int) -> dict:
    """name -> pid of the launcher and its node processes (found by command line)."""
    out = {'vtol-tracking sim': root_pid}
    for d in Path('/proc').iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
        except OSError:
            continue
        for name in PROCESSES[1:]:
            if f'vtol_tracking.nodes.{name}' in cmd or cmd.rstrip().endswith(f'/{name}'):
                out[name] = int(d.name)
    return out


def stream_losses(bag: Path, end_s: float) -> dict:
    """topic -> (messages in the bag, missing stamps on its grid up to end_s)."""
    data = read_bag(bag, topics=())
    out = {}
    for name, s in data.series.items():
        if not is_stream(name) or len(s.t_ns) < 3:
            continue
        t = np.unique(s.t_ns)
        period = int(np.median(np.diff(t)))
        expected = int(round((int(end_s * 1e9) - int(t[0])) / period)) + 1
        out[name] = (len(t), max(0, expected - len(t)))
    return out


def run_once(args, out_dir: Path) -> dict:
    bag = out_dir / 'bag'
    env = dict(os.environ)
    if args.no_dds_profile:
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(out_dir / 'none.xml')  # an empty profile
        (out_dir / 'none.xml').write_text(
            '<?xml version="1.0" encoding="UTF-8" ?>\n'
            '<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"/>\n'
        )
    exe = Path(sys.executable).parent / 'vtol-tracking'
    argv = [
        str(exe),
        'sim',
        '--config',
        args.config,
        '--duration',
        str(args.duration),
        '--record',
        str(bag),
        '--profile',
        args.profile,
        '--log-dir',
        str(out_dir / 'logs'),
    ]
    t0 = time.monotonic()
    with open(out_dir / 'launcher.log', 'w') as log:
        p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=out_dir)
        time.sleep(args.duration / 8 + 3.0)  # past start-up and discovery
        procs = _processes(p.pid)
        a = {n: _cpu_ticks(pid) for n, pid in procs.items()}
        ta = time.monotonic()
        time.sleep(args.duration / 6)
        b = {n: _cpu_ticks(pid) for n, pid in procs.items()}
        tb = time.monotonic()
        rc = p.wait(timeout=600)
    wall = time.monotonic() - t0
    hz = os.sysconf('SC_CLK_TCK')
    cpu = {
        n: 100.0 * (b[n] - a[n]) / hz / (tb - ta)
        for n in procs
        if a.get(n) is not None and b.get(n) is not None
    }
    text = (out_dir / 'launcher.log').read_text()
    rtf = float('nan')
    for line in text.splitlines():
        if line.startswith('simulated :') and 'x real time' in line:
            rtf = float(line.split('s,')[1].split('x')[0])
    res = {'rc': rc, 'wall_s': wall, 'rtf': rtf, 'cpu': cpu, 'losses': {}}
    if rc == 0 and bag.exists():
        res['losses'] = stream_losses(bag, args.duration)
    else:
        res['error'] = text[-2000:]
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--duration', type=float, default=40.0)
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument('--profile', choices=('full', 'compact'), default='full')
    ap.add_argument(
        '--no-dds-profile',
        action='store_true',
        help="Fast DDS's defaults (3 s heartbeats) instead of config/fastdds_profile.xml",
    )
    ap.add_argument('--keep', action='store_true', help='keep the bags and logs')
    args = ap.parse_args(argv)
    root = Path(tempfile.mkdtemp(prefix='bench_demo_'))
    results = []
    try:
        for k in range(args.runs):
            d = root / f'run{k}'
            d.mkdir()
            r = run_once(args, d)
            results.append(r)
            lost = {t: m for t, (_n, m) in r['losses'].items() if m}
            cpu = ', '.join(f'{n} {c:.0f} %' for n, c in r['cpu'].items())
            print(
                f'run {k}: rc {r["rc"]}, {r["rtf"]:.2f}x real time, '
                f'{r["wall_s"]:.1f} s wall; CPU: {cpu}; '
                f'lost: {sum(lost.values())} {lost if lost else ""}',
                flush=True,
            )
            if 'error' in r:
                print(r['error'])
        ok = [r for r in results if r['rc'] == 0]
        if ok:
            rtfs = [r['rtf'] for r in ok]
            lossy = sum(1 for r in ok if any(m for _n, m in r['losses'].values()))
            total = sum(n for r in ok for n, _m in r['losses'].values())
            lost = sum(m for r in ok for _n, m in r['losses'].values())
            print(
                f'{len(ok)} runs ({args.profile} profile, Fast DDS profile '
                f'{"off" if args.no_dds_profile else "on"}): '
                f'real-time factor median {statistics.median(rtfs):.2f} '
                f'(min {min(rtfs):.2f}); {lost} of {total + lost} stream messages lost; '
                f'{lossy} runs with losses; {os.cpu_count()} CPUs'
            )
    finally:
        if args.keep:
            print(f'(bags and logs in {root})')
        else:
            shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
