"""`vtol-tracking montecarlo` and `vtol-tracking compare` (``register`` adds them).

    vtol-tracking montecarlo --config config/paper.yaml --n 1000 --seed 1 --duration 30 --out DIR
    vtol-tracking montecarlo ... --shard 3/8 --out DIR3      (one slice of the same seeded set)
    vtol-tracking montecarlo merge DIR1 DIR2 ... --out DIR   (= the single run over the set)
    vtol-tracking montecarlo ... --replay K --out DIR        (run K alone, with its trace)
    vtol-tracking compare --noise 0,5/0,1/0.2,5/1 --rates 100,250,500,1000 --out DIR

Also runnable alone: ``python -m vtol_tracking.studies.cli montecarlo ...``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path


def _finite_or_none(x: float):
    """JSON has no NaN or inf: a figure that does not exist (no divergence) is null."""
    return x if math.isfinite(x) else None


def _config(path: str) -> str:
    from ..config import resolve_config

    return str(resolve_config(path))


def _gains(text: str | None) -> dict | None:
    if not text:
        return None
    out = {}
    for item in text.split(','):
        key, sep, val = item.partition('=')
        if not sep:
            raise ValueError(
                f"--gains: expected key=value pairs like 'k_q=80,k_beta=20', got {item!r}"
            )
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise ValueError(f'--gains: {key.strip()} needs a number, got {val!r}') from None
    return out


def _plots_ok(no_plots: bool) -> bool:
    if no_plots:
        return False
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        from ._common import PLOT_HINT

        print(f'vtol-tracking: {PLOT_HINT}; writing JSON and CSV only', file=sys.stderr)
        return False
    return True


def cmd_montecarlo(args) -> int:
    from . import montecarlo as mc

    plots = _plots_ok(args.no_plots)
    if args.action:
        if args.action[0] != 'merge':
            raise ValueError(
                f"montecarlo: unknown action {args.action[0]!r} (only 'merge DIR...')"
            )
        if not args.out:
            raise ValueError('montecarlo merge: --out DIR is required')
        summary = mc.merge(args.action[1:], args.out, plots=plots)
        timing_path = Path(args.out) / 'timing.json'
        timing = json.loads(timing_path.read_text()) if timing_path.exists() else None
        print(json.dumps(summary, indent=2) if args.json else mc.format_summary(summary, timing))
        print(f'merged {len(args.action) - 1} shards into {args.out}', file=sys.stderr)
        return 0
    opts = mc.StudyOptions(
        config=_config(args.config),
        n=args.n,
        seed=args.seed,
        duration=args.duration,
        rate=args.rate,
        plant_rate=args.plant_rate,
        radius=args.radius,
        speed=args.speed,
        angular_rate=args.angular_rate,
        controller_init=args.controller_init,
        controller=args.controller,
        e_tol=args.e_tol,
        q_tol=args.q_tol,
        hold=args.hold,
        gains=_gains(args.gains),
    )
    if args.replay is not None:
        row, trace = mc.replay(opts, args.replay, args.out, plots=plots)
        print(
            json.dumps(
                {k: _finite_or_none(v) if isinstance(v, float) else v for k, v in row.items()},
                indent=2,
            )
        )
        if args.out:
            print(f'trace: {Path(args.out) / f"replay_{args.replay}.csv"}', file=sys.stderr)
        return 0
    out = args.out or 'montecarlo_out'
    study = mc.run_study(opts, workers=args.workers, shard=args.shard, progress=not args.quiet)
    summary = mc.write(study, out, plots=plots)
    timing = json.loads((Path(out) / 'timing.json').read_text())
    print(json.dumps(summary, indent=2) if args.json else mc.format_summary(summary, timing))
    print(
        f'wrote {out}/summary.json, runs.csv, timing.json' + (' and PNGs' if plots else ''),
        file=sys.stderr,
    )
    return 0


def cmd_compare(args) -> int:
    from . import compare as cp

    plots = _plots_ok(args.no_plots)
    opts = cp.CompareOptions(
        configs=tuple(_config(c) for c in args.config),
        noise=cp.parse_noise(args.noise),
        rates=cp.parse_rates(args.rates),
        duration=args.duration,
        window=args.window,
        gain_sets=tuple(g.strip() for g in args.gains.split(',') if g.strip()),
        controllers=tuple(c.strip() for c in args.controllers.split(',') if c.strip()),
        seed=args.seed,
        tau_v=args.tau_v,
        mc_runs=args.mc_runs,
        mc_duration=args.mc_duration,
        mc_rate=args.mc_rate,
        mc_options={'hold': args.mc_hold},
        plant_rate=args.plant_rate,
    )
    res = cp.run_compare(opts, workers=args.workers, progress=not args.quiet)
    out = args.out or 'compare_out'
    cp.write(res, out, plots=plots)
    print(cp.format_table(res))
    print(
        f'\n{res["wall_s"]:.0f} s wall; wrote {out}/compare.json, compare.csv, table.md'
        + (' and PNGs' if plots else ''),
        file=sys.stderr,
    )
    return 0


def register(sub) -> None:
    """Add ``montecarlo`` and ``compare`` to the vtol-tracking sub-command parsers."""
    from ..core.baselines import DEFAULT_TAU_V
    from ._common import CONTROLLERS

    m = sub.add_parser(
        'montecarlo',
        help='global-convergence study from random initial conditions (batched, parallel)',
    )
    m.add_argument(
        'action',
        nargs='*',
        metavar='merge DIR',
        help="'merge DIR...': combine shard outputs into --out",
    )
    m.add_argument('--config', default='config/paper.yaml', help='scenario YAML (%(default)s)')
    m.add_argument('--n', type=int, default=1000, help='runs (%(default)s)')
    m.add_argument('--seed', type=int, default=1, help='seed of the set (%(default)s)')
    m.add_argument('--duration', type=float, default=30.0, help='s per run (%(default)s)')
    m.add_argument('--rate', type=float, default=1000.0, help='control rate, Hz (%(default)s)')
    m.add_argument('--plant-rate', type=float, help='RK4 rate, Hz (default max(rate, config))')
    m.add_argument(
        '--radius',
        type=float,
        default=20.0,
        help='R: positions in the ball of radius R m around p_d(0) (%(default)s)',
    )
    m.add_argument(
        '--speed', type=float, default=5.0, help='V: velocities up to V m/s (%(default)s)'
    )
    m.add_argument(
        '--angular-rate', type=float, default=3.0, help='W: body rates up to W rad/s (%(default)s)'
    )
    m.add_argument(
        '--controller-init',
        choices=('zero', 'random'),
        default='zero',
        help='observer and auxiliary states: zero (Table 1) or random (%(default)s)',
    )
    m.add_argument(
        '--controller',
        choices=CONTROLLERS,
        default='velocity-free',
        help='the law to study (%(default)s); baselines use matched gains',
    )
    m.add_argument('--gains', help="override velocity-free gains, e.g. 'k_q=80,k_beta=20'")
    m.add_argument('--e-tol', type=float, default=0.05, help='|e| tolerance, m (%(default)s)')
    m.add_argument('--q-tol', type=float, default=0.01, help='|q~| tolerance (%(default)s)')
    m.add_argument(
        '--hold',
        type=float,
        default=5.0,
        help='converged: tolerances held over the last HOLD s (%(default)s)',
    )
    m.add_argument('--workers', type=int, default=2, help='processes (%(default)s)')
    m.add_argument('--shard', help='K/N: run only the K-th (1..N) of N slices of the set')
    m.add_argument('--replay', type=int, metavar='K', help='rerun run K alone, write its trace')
    m.add_argument('--out', help='output directory (default ./montecarlo_out)')
    m.add_argument('--no-plots', action='store_true', help='JSON and CSV only')
    m.add_argument('--quiet', action='store_true', help='no progress bar')
    m.add_argument('--json', action='store_true', help='print the summary as JSON')
    m.set_defaults(func=cmd_montecarlo)

    c = sub.add_parser(
        'compare', help='velocity-free law vs geometric baselines (full-state, differentiated)'
    )
    c.add_argument(
        '--config',
        nargs='+',
        default=['config/paper.yaml', 'config/figure_eight.yaml', 'config/hover.yaml'],
        help='scenario YAMLs (default: paper helix, figure eight, hover)',
    )
    c.add_argument(
        '--noise',
        default='0,5/0,1/0.2,5/1',
        help='pose noise levels, position mm / attitude deg (%(default)s)',
    )
    c.add_argument('--rates', default='100,250,500,1000', help='pose rates, Hz (%(default)s)')
    c.add_argument('--duration', type=float, default=30.0, help='s per run (%(default)s)')
    c.add_argument('--plant-rate', type=float, help='RK4 rate, Hz (default max(rate, config))')
    c.add_argument(
        '--window', type=float, default=10.0, help='steady window: the last WINDOW s (%(default)s)'
    )
    c.add_argument('--gains', default='table1,retuned', help='gain sets (%(default)s)')
    c.add_argument('--controllers', default=','.join(CONTROLLERS), help='(%(default)s)')
    c.add_argument('--seed', type=int, default=1, help='noise and Monte Carlo seed')
    c.add_argument(
        '--tau-v',
        type=float,
        default=DEFAULT_TAU_V,
        help='differentiated: low-pass time constant, s (%(default)s)',
    )
    c.add_argument(
        '--mc-runs',
        type=int,
        default=100,
        help='Monte Carlo runs per controller, 0 = skip (%(default)s)',
    )
    c.add_argument('--mc-duration', type=float, default=60.0, help='s (%(default)s)')
    c.add_argument('--mc-rate', type=float, default=500.0, help='Hz (%(default)s)')
    c.add_argument('--mc-hold', type=float, default=5.0, help='s (%(default)s)')
    c.add_argument('--workers', type=int, default=2, help='processes (%(default)s)')
    c.add_argument('--out', help='output directory (default ./compare_out)')
    c.add_argument('--no-plots', action='store_true', help='JSON, CSV and table only')
    c.add_argument('--quiet', action='store_true', help='no progress bar')
    c.set_defaults(func=cmd_compare)


def main(argv=None) -> int:
    """Stand-alone entry: ``python -m vtol_tracking.studies.cli {montecarlo,compare} ...``."""
    ap = argparse.ArgumentParser(prog='vtol-tracking')
    sub = ap.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    register(sub)
    args = ap.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print('interrupted', file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f'vtol-tracking: error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
