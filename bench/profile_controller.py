#!/usr/bin/env python3
"""Profile the controller process while bench/bench_realtime.py drives it; print the top entries.

The vehicle-like realtime bench (pose + imu source, controller, trajectory generator, wrench
sink) runs once; over its measured window (after start-up and warm-up) the controller is
profiled with

* ``--profiler py-spy`` (default when ``py-spy`` is on PATH or next to this Python;
  ``pip install py-spy``): a sampling profiler attached to the running process from outside
  (``--nonblocking``: the process is not paused), so the figures are those of the unprofiled
  controller. Busy samples only (py-spy leaves out threads that wait). With ``--native`` the
  C/C++ frames (rclpy, rmw, Fast DDS) show too, but py-spy then pauses the process for each
  sample, which slows it: use it for where the time goes, not for the bench's figures. Each
  entry is given as its share of the busy samples, for the time spent in the function itself
  (self) and in it and what it calls (total), and as ~% of one core (the share times the
  controller's CPU over the window, from /proc).
* ``--profiler cprofile``: the controller runs under cProfile (started and stopped by SIGUSR1 /
  SIGUSR2 at the window's ends). Deterministic call counts, but cProfile slows small Python
  functions several-fold, so its times overstate pure-Python code against C calls.

Prints the top ``--top`` (25) entries by total (cumulative) and by self time.

    python bench/profile_controller.py [--seconds 15] [--profiler py-spy|cprofile] [--native]
        [--reference-rate HZ] [--reference-source topics|internal]
        [--diagnostics-decimation N] [--best-effort]
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
for p in (str(REPO), str(HERE)):
    if p not in sys.path:
        sys.path.insert(0, p)


# --- role: the controller under cProfile ------------------------------------------------------
def cprofile_controller(argv) -> int:
    """``--out FILE -- <controller ros args>``: run the controller node, profiled between
    SIGUSR1 (enable) and SIGUSR2 (disable and write FILE)."""
    import cProfile

    out = argv[argv.index('--out') + 1]
    rest = argv[argv.index('--') + 1 :]
    prof = cProfile.Profile()

    def start(*_):
        prof.enable()

    def stop(*_):
        prof.disable()
        prof.dump_stats(out + '.tmp')
        os.replace(out + '.tmp', out)

    signal.signal(signal.SIGUSR1, start)
    signal.signal(signal.SIGUSR2, stop)
    from vtol_tracking.nodes import controller

    sys.argv = ['controller', *rest]
    return controller.main()


# --- py-spy --------------------------------------------------------------------------------------
def find_py_spy() -> str | None:
    cand = Path(sys.executable).with_name('py-spy')
    if cand.exists():
        return str(cand)
    return shutil.which('py-spy')


_FRAME = re.compile(r'^(.*) \((.*)\)$')


def _short(frame: str) -> str:
    """'name (path:line)' -> 'name (short path)': repo-relative, site-packages-relative."""
    m = _FRAME.match(frame)
    if not m:
        return frame
    name, where = m.groups()
    where = re.sub(r':\d+$', '', where)
    for root in (str(REPO) + '/', 'site-packages/', 'lib/python3.'):
        i = where.find(root)
        if i >= 0:
            where = where[i + len(root) :]
            if root.startswith('lib/'):
                where = where.split('/', 1)[-1]
            break
    return f'{name} ({where})'


def read_collapsed(path: str):
    """py-spy raw (collapsed) stacks -> (self counts, total counts, samples)."""
    own, total = collections.Counter(), collections.Counter()
    samples = 0
    with open(path) as fh:
        for line in fh:
            line = line.rstrip('\n')
            if not line:
                continue
            stack, _, n = line.rpartition(' ')
            n = int(n)
            frames = [_short(f) for f in stack.split(';') if f]
            if not frames:
                continue
            samples += n
            own[frames[-1]] += n
            for f in set(frames):
                total[f] += n
    return own, total, samples


def print_collapsed(path: str, top: int, cpu_percent: float | None) -> None:
    """Top entries as shares of the busy samples, and as % of one core: share x the
    controller's CPU from /proc over the same window (py-spy also counts a thread that is
    runnable but waiting for a core as busy, so its own sample rate overstates CPU on a loaded
    machine)."""
    own, total, samples = read_collapsed(path)
    scale = (cpu_percent or math.nan) / 100.0
    print(
        f'py-spy: {samples} busy samples; controller CPU over the window {cpu_percent} % '
        'of one core (from /proc)'
    )
    for title, counter in (('total (cumulative)', total), ('self', own)):
        print(f'\ntop {top} by {title} time (share of busy samples; ~ % of one core):')
        print(f'{"total":>7} {"self":>6} {"~core":>6} {"~core":>6}  function')
        print(f'{"share%":>7} {"share%":>6} {"total":>6} {"self":>6}')
        for f, _ in counter.most_common(top):
            a, b = 100.0 * total[f] / samples, 100.0 * own[f] / samples
            print(f'{a:7.2f} {b:6.2f} {a * scale:6.2f} {b * scale:6.2f}  {f}')


def print_pstats(path: str, top: int) -> None:
    import pstats

    for key in ('cumulative', 'tottime'):
        print(f'\ntop {top} by {key}:')
        st = pstats.Stats(path)
        st.strip_dirs().sort_stats(key).print_stats(top)


# --- main ----------------------------------------------------------------------------------------
def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:2] == ['--role', 'cprofile-controller']:
        return cprofile_controller(argv[2:])
    import bench_realtime as br

    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument('--seconds', type=float, default=15.0, help='profiled window (s)')
    ap.add_argument('--warmup', type=float, default=3.0)
    ap.add_argument('--rate', type=float, default=500.0)
    ap.add_argument(
        '--reference-rate', type=float, default=None, help="Hz (default: the config's)"
    )
    ap.add_argument('--lookahead', type=float, default=None)
    ap.add_argument('--reference-source', choices=('topics', 'internal'), default='topics')
    ap.add_argument(
        '--diagnostics-decimation', type=int, default=None, help="default: the config's"
    )
    ap.add_argument('--best-effort', action='store_true')
    ap.add_argument('--profiler', choices=('py-spy', 'cprofile'), default=None)
    ap.add_argument('--native', action='store_true', help='py-spy: C/C++ frames too')
    ap.add_argument('--sample-rate', type=float, default=250.0, help='py-spy samples per s')
    ap.add_argument('--top', type=int, default=25)
    ap.add_argument('--out', default=None, help='keep the profile here')
    args = ap.parse_args(argv)
    py_spy = find_py_spy()
    profiler = args.profiler or ('py-spy' if py_spy else 'cprofile')
    if profiler == 'py-spy' and not py_spy:
        print('py-spy not found (pip install py-spy); use --profiler cprofile', file=sys.stderr)
        return 2
    work = Path(tempfile.mkdtemp(prefix='profile_controller_'))
    prof_path = args.out or str(
        work / ('controller.pyspy.txt' if profiler == 'py-spy' else 'controller.prof')
    )
    kw = dict(
        rate=args.rate,
        reference_rate=args.reference_rate,
        lookahead=args.lookahead,
        reference_source=args.reference_source,
        decimation=args.diagnostics_decimation,
        seconds=args.seconds,
        warmup=args.warmup,
        best_effort=args.best_effort,
        log_root=work,
    )
    if profiler == 'py-spy':

        def during(procs, seconds):
            cmd = [
                py_spy, 'record', '--pid', str(procs['controller'].pid),
                '--duration', str(int(round(seconds))), '--rate', str(int(args.sample_rate)),
                '--format', 'raw', '--function', '--output', prof_path,
            ]  # fmt: skip
            # py-spy reads native stacks only with the process paused for each sample
            cmd += ['--native'] if args.native else ['--nonblocking']
            res = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if res.returncode:
                print(f'py-spy failed:\n{res.stdout}{res.stderr}', file=sys.stderr)

        r = br.run_case(args.config, during=during, **kw)
    else:

        def wrap(argv):
            i = argv.index('--ros-args')
            return [
                sys.executable,
                str(Path(__file__).resolve()),
                '--role',
                'cprofile-controller',
                '--out',
                prof_path,
                '--',
                *argv[i:],
            ]

        def during(procs, seconds):
            pid = procs['controller'].pid
            os.kill(pid, signal.SIGUSR1)
            time.sleep(seconds)
            os.kill(pid, signal.SIGUSR2)
            t0 = time.monotonic()
            while not os.path.exists(prof_path) and time.monotonic() - t0 < 10.0:
                time.sleep(0.1)

        r = br.run_case(args.config, during=during, controller_argv=wrap, **kw)
    print(f'machine: {br.machine()}')
    print(f'profiler {profiler}; realtime {args.rate:g} Hz; the bench during the profile:')
    br.print_table([('profiled', r)])
    if not os.path.exists(prof_path):
        print(f'no profile written ({prof_path}); logs in {work}', file=sys.stderr)
        return 1
    if profiler == 'py-spy':
        print_collapsed(prof_path, args.top, r.get('cpu_percent', {}).get('controller'))
    else:
        print_pstats(prof_path, args.top)
    print(f'\n(profile {prof_path}; logs in {work})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
