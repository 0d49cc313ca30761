#!/usr/bin/env python3
"""ROS loop benchmark: the three nodes as processes on real DDS (a private localhost domain).

Prints
  * lockstep speed (simulated s per wall s) at 500 Hz and 1 kHz, per executor;
  * realtime 500 Hz: pose -> wrench latency p50 / p99 (simulator's publish time of a pose vs
    the receive time of the wrench stamped with it) and the fraction of late control periods
    (no answer before the next plant step);
  * CPU per node (utime + stime from /proc/<pid>/stat over the steady part of each run).

Targets on 2 cores: lockstep >= 2x real time at 500 Hz; realtime <= 1 % late, p99 <= 2 ms.

    python bench/bench_ros.py [--config config/paper.yaml] [--seconds 10]
                              [--executors events,single]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from vtol_tracking.launcher import start_vehicle, stop_processes  # noqa: E402
from vtol_tracking.ros.domain import reserve_domain  # noqa: E402

SUMMARY = re.compile(
    r'stop_time reached: t = ([\d.]+) s after (\d+) steps, ([\d.]+|nan)x real time'
    r'(?:, latency p50 ([\d.]+|nan) ms p99 ([\d.]+|nan) ms, late ([\d.]+))?'
)


def run_case(
    config,
    mode: str,
    rate: float,
    seconds: float,
    executor: str,
    log_root: Path,
    extra_sim: dict | None = None,
    timeout: float = 300.0,
    dds_profile: bool = True,
    reference_rate: float | None = None,
) -> dict:
    """One run; returns speed / latency figures and CPU % per node."""
    with reserve_domain() as lease:
        env = lease.env(dds_profile=dds_profile)  # as `vtol-tracking sim` runs, by default
        log_dir = Path(tempfile.mkdtemp(prefix=f'{mode}_{int(rate)}_{executor}_', dir=log_root))
        extra = {
            '*': {
                'executor': executor,
                'control_rate': float(rate),
                # the config's reference rate (paper.yaml: 100 Hz, Taylor to each pose) unless
                # asked; it must divide the control rate
                **({} if reference_rate is None else {'reference_rate': float(reference_rate)}),
            },
            'simulator': {
                'imu_rate': float(rate),
                'plant_rate': float(max(2 * rate, 1000.0)),
                **(extra_sim or {}),
            },
        }
        procs = start_vehicle(config, env, log_dir, mode=mode, duration=seconds, extra=extra)
        sim = procs['simulator']
        t0 = time.monotonic()
        samples = []  # (wall, {name: cpu})
        try:
            while sim.poll() is None and time.monotonic() - t0 < timeout:
                cpu = {n: p.cpu_seconds() for n, p in procs.items()}
                if all(c is not None for c in cpu.values()):
                    samples.append((time.monotonic(), cpu))
                time.sleep(0.25)
        finally:
            codes = stop_processes(procs)
        text = sim.log_text()
    m = SUMMARY.search(text)
    out = {'mode': mode, 'rate_hz': rate, 'executor': executor, 'sim_rc': codes.get('simulator')}
    if m:
        out['sim_time_s'] = float(m.group(1))
        out['realtime_factor'] = float(m.group(3))
        if m.group(4):
            out['latency_p50_ms'] = float(m.group(4))
            out['latency_p99_ms'] = float(m.group(5))
            out['late_fraction'] = float(m.group(6))
    else:
        out['error'] = text[-2000:]
    # CPU over the middle of the run (skip start-up and the last sample)
    if len(samples) >= 4:
        a, b = samples[len(samples) // 4], samples[-2]
        dt = b[0] - a[0]
        out['cpu_percent'] = {n: round(100.0 * (b[1][n] - a[1][n]) / dt, 1) for n in a[1]}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument(
        '--seconds', type=float, default=10.0, help='simulated seconds per lockstep run'
    )
    ap.add_argument(
        '--realtime-seconds', type=float, default=10.0, help='seconds of the realtime run'
    )
    ap.add_argument('--executors', default='events,single')
    ap.add_argument(
        '--reference-rate',
        type=float,
        default=None,
        help="the generator's rate (Hz); default: the config's (paper.yaml: 100 Hz)",
    )
    ap.add_argument('--json', action='store_true')
    ap.add_argument(
        '--no-dds-profile',
        action='store_true',
        help="Fast DDS's defaults instead of config/fastdds_profile.xml",
    )
    args = ap.parse_args(argv)
    log_root = Path(tempfile.mkdtemp(prefix='bench_ros_'))
    results = []
    executors = [e for e in args.executors.split(',') if e]
    for ex in executors:
        for rate in (500.0, 1000.0):
            results.append(
                run_case(
                    args.config,
                    'lockstep',
                    rate,
                    args.seconds,
                    ex,
                    log_root,
                    dds_profile=not args.no_dds_profile,
                    reference_rate=args.reference_rate,
                )
            )
            _print(results[-1])
    for ex in executors:
        results.append(
            run_case(
                args.config,
                'realtime',
                500.0,
                args.realtime_seconds,
                ex,
                log_root,
                dds_profile=not args.no_dds_profile,
                reference_rate=args.reference_rate,
            )
        )
        _print(results[-1])
    if args.json:
        print(json.dumps(results, indent=2))
    print(f'(node logs in {log_root}; {os.cpu_count()} CPUs)')
    return 0


def _print(r: dict) -> None:
    head = f'{r["mode"]:8s} {r["rate_hz"]:6.0f} Hz  executor {r["executor"]:6s}'
    if 'error' in r:
        print(f'{head}  FAILED (simulator rc {r["sim_rc"]}):\n{r["error"]}')
        return
    cpu = ', '.join(f'{n} {c:.0f} %' for n, c in r.get('cpu_percent', {}).items())
    if r['mode'] == 'lockstep':
        print(
            f'{head}  {r["realtime_factor"]:.2f} simulated s per wall s   CPU: {cpu}', flush=True
        )
    else:
        print(
            f'{head}  latency p50 {r["latency_p50_ms"]:.3f} ms  p99 {r["latency_p99_ms"]:.3f} ms  '
            f'late {100 * r["late_fraction"]:.2f} %   CPU: {cpu}',
            flush=True,
        )


if __name__ == '__main__':
    sys.exit(main())
