"""Monte Carlo speed: the batched form over both cores against the float form run by run.

python bench/bench_montecarlo.py [--n 1000] [--duration 30] [--rate 1000] [--workers 2]
                                 [--float-runs 4] [--float-duration 5] [--out DIR]

One run of the bench measures both, side by side:

* the batched study (vtol_tracking.studies.montecarlo, ``--workers`` processes) over the
  whole set: wall time and aggregate real-time factor (simulated seconds / wall second);
* the float form (core.simulate with the _fastlaw controller and the float RK4 plant), one
  run after another on one core, timed on ``--float-runs`` of the same initial conditions
  for ``--float-duration`` s each and scaled to the whole set (its cost is linear in the
  simulated time). Spread over the same number of cores, ideally, it takes 1/workers of that.

Prints the figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from vtol_tracking.config import load_scenario
from vtol_tracking.core.plant import PlantState
from vtol_tracking.core.simulate import simulate
from vtol_tracking.studies import montecarlo as mc

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument('--n', type=int, default=1000)
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--float-runs', type=int, default=4)
    ap.add_argument('--float-duration', type=float, default=5.0)
    ap.add_argument('--out', help="also write the study's outputs (summary.json, PNGs) here")
    args = ap.parse_args()

    hold = min(5.0, 0.5 * args.duration)
    opts = mc.StudyOptions(
        args.config, n=args.n, duration=args.duration, rate=args.rate, hold=hold
    )
    m = mc.machine()
    print(f'machine: {m["cpu"]}, {m["cores"]} cores, Python {m["python"]}, numpy {m["numpy"]}')
    print(
        f'set: {args.n} runs x {args.duration:g} s at {args.rate:g} Hz control, '
        f'plant RK4 at {max(args.rate, load_scenario(args.config).plant_rate):g} Hz'
    )

    # the float form, run by run (one core), on the first runs of the same set
    scen, ref, *_ = mc.load(opts)
    ic = mc.initial_conditions(opts, range(args.float_runs), ref.p[0][:, 0])
    t0 = time.perf_counter()
    for k in range(args.float_runs):
        st = PlantState(*(tuple(ic[key][k]) for key in ('p', 'v', 'Q', 'omega')))
        simulate(
            scen,
            duration=args.float_duration,
            control_rate=args.rate,
            initial_state=st,
            supervisor=False,
        )
    per_sim_s = (time.perf_counter() - t0) / (args.float_runs * args.float_duration)
    float_serial = per_sim_s * args.n * args.duration
    float_parallel = float_serial / args.workers

    study = mc.run_study(opts, workers=args.workers, progress=sys.stderr.isatty())
    sim = args.n * args.duration
    conv = sum(r['status'] == 'converged' for r in study.rows)

    print(f'runs                      : {args.n} ({conv} converged)')
    print(f'simulated                 : {sim:g} s ({args.n} x {args.duration:g} s)')
    print(
        f'batched, {study.workers} workers        : {study.wall_s:.1f} s wall, '
        f'{sim / study.wall_s:.0f}x real time in aggregate'
    )
    print(
        f'float form, run by run    : {1.0 / per_sim_s:.1f}x real time on one core '
        f'(timed on {args.float_runs} x {args.float_duration:g} s) -> {float_serial:.0f} s '
        f'for the set on one core, {float_parallel:.0f} s ideally on {args.workers}'
    )
    print(
        f'ratio                     : batched is {float_serial / study.wall_s:.1f}x the '
        f'float form on one core, {float_parallel / study.wall_s:.1f}x on {args.workers}'
    )
    if args.out:
        summary = mc.write(study, args.out)
        print(mc.format_summary(summary))


if __name__ == '__main__':
    main()
