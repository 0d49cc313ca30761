"""imu vs pose angular-velocity source on the paper scenario (issue 7 section 1b). Prints a table.

One row per source x control rate x gains x noise: |e| at 10, 20 and 40 s, settle time
(|e| < 5 cm for good), torque RMS over the run and over 20-40 s, and the certificate's
sampling verdict for that source. Offline (no ROS), deterministic (seeded faults).

"section 6 noise": pose 1 mm / 0.2 deg (std per axis) with 5 ms latency, gyro 0.005 rad/s
white noise and a 0.002 rad/s bias per axis. The pose arrives at the control rate (at 200 Hz
that is the 200 Hz mocap of section 6; at 500 Hz a 500 Hz mocap with the same noise).

    python bench/bench_pose_rate.py [--duration 40] [--window 4] [--markdown]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from vtol_tracking.config import load_scenario
from vtol_tracking.core.estimation import AngularRateEstimator, estimator_delay
from vtol_tracking.core.faults import FaultConfig
from vtol_tracking.core.gains import check_sampling
from vtol_tracking.core.metrics import norms, rms_after, settle_time, value_at
from vtol_tracking.core.simulate import simulate

REPO = Path(__file__).resolve().parents[1]

NOISE6 = FaultConfig(
    seed=6,
    pose_position_noise=1e-3,
    pose_attitude_noise=math.radians(0.2),
    pose_latency=5e-3,
    gyro_noise=5e-3,
    gyro_bias=(2e-3, 2e-3, 2e-3),
)


def run(scen, gains_name, gains, rate, source, noisy, window, duration) -> dict:
    sc = dataclasses.replace(scen, gains=gains)
    faults = NOISE6 if noisy else FaultConfig()
    est = AngularRateEstimator(window) if source == 'pose' else None
    lat = faults.pose_latency if source == 'pose' else 0.0
    chk = check_sampling(gains, scen.vehicle, rate, source, window, lat)
    t0 = time.perf_counter()
    tr = simulate(
        sc,
        duration=duration,
        control_rate=rate,
        plant_rate=1000.0,
        faults=faults,
        angular_velocity_source=source,
        rate_estimator=est,
    )
    wall = time.perf_counter() - t0
    div = tr.diverged_at
    e = {t: (value_at(tr.t, tr.e, t) if div is None else math.nan) for t in (10.0, 20.0, 40.0)}
    row = dict(
        source=source,
        rate=rate,
        gains=gains_name,
        noise='section 6' if noisy else 'none',
        check='pass' if chk.ok else 'WARN',
        e10=e[10.0],
        e20=e[20.0],
        e40=e[40.0],
        settle=settle_time(tr.t, tr.e, 0.05) if div is None else math.nan,
        tau_rms=rms_after(tr.t, tr.tau, 0.0) if div is None else math.nan,
        tau_rms_late=rms_after(tr.t, tr.tau, 20.0) if div is None else math.nan,
        diverged=div,
        wall=wall,
    )
    if source == 'pose' and div is None:
        ok = ~tr.pose_missing & (tr.t > 1.0)
        row['omega_err_rms'] = float(
            np.sqrt(np.mean(norms(tr.omega_measured[ok] - tr.omega[ok]) ** 2))
        )
    return row


def fmt(x, spec='.3g') -> str:
    return '-' if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument('--duration', type=float, default=40.0)
    ap.add_argument(
        '--window', type=int, default=4, help='least-squares window of the pose rate estimate'
    )
    ap.add_argument('--markdown', action='store_true', help='print a Markdown table')
    args = ap.parse_args()
    paper = load_scenario(REPO / 'config' / 'paper.yaml')
    g200 = load_scenario(REPO / 'config' / 'mocap_200hz.yaml').gains
    cases = [
        (500.0, 'Table 1', paper.gains),
        (200.0, 'Table 1', paper.gains),
        (200.0, 'mocap_200hz', g200),
    ]
    rows = []
    for rate, name, gains in cases:
        for noisy in (False, True):
            for source in ('imu', 'pose'):
                rows.append(
                    run(paper, name, gains, rate, source, noisy, args.window, args.duration)
                )
    print(
        f'paper scenario, {args.duration:g} s; pose rate estimate: least-squares window '
        f'{args.window} (delay {1e3 * estimator_delay(args.window, 1 / 500):.1f} ms at 500 Hz, '
        f'{1e3 * estimator_delay(args.window, 1 / 200):.1f} ms at 200 Hz); '
        'rough wall times, shared machine'
    )
    head = [
        'source',
        'rate Hz',
        'gains',
        'noise',
        'check',
        '|e| 10 s m',
        '|e| 20 s m',
        '|e| 40 s m',
        'settle s',
        'tau RMS N m',
        'tau RMS 20-40 s',
        'omega_hat err RMS rad/s',
        'wall s',
    ]
    lines = []
    for r in rows:
        div = f'diverged at {r["diverged"]:.2f} s' if r['diverged'] is not None else None
        cells = [
            r['source'],
            f'{r["rate"]:g}',
            r['gains'],
            r['noise'],
            r['check'],
            div or fmt(r['e10']),
            '' if div else fmt(r['e20']),
            '' if div else fmt(r['e40']),
            '' if div else fmt(r['settle'], '.1f'),
            '' if div else fmt(r['tau_rms']),
            '' if div else fmt(r['tau_rms_late']),
            fmt(r.get('omega_err_rms')),
            f'{r["wall"]:.1f}',
        ]
        lines.append(cells)
    if args.markdown:
        print('| ' + ' | '.join(h.replace('|', '\\|') for h in head) + ' |')
        print('|' + '---|' * len(head))
        for c in lines:
            print('| ' + ' | '.join(c) + ' |')
    else:
        w = [max(len(h), *(len(c[i]) for c in lines)) for i, h in enumerate(head)]
        print('  '.join(h.ljust(w[i]) for i, h in enumerate(head)))
        for c in lines:
            print('  '.join(x.ljust(w[i]) for i, x in enumerate(c)))


if __name__ == '__main__':
    main()
