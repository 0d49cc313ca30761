"""`vtol-tracking`: the command line.

vtol-tracking simulate --config config/paper.yaml --duration 40 --rate 1000
                       --out run.csv --plot run.png
vtol-tracking check-gains config/paper.yaml [--rate 500] [--angular-velocity-source pose]
vtol-tracking sim ...            (ROS nodes as processes; vtol_tracking.launcher)
vtol-tracking inspect|plot|replay|bag   (rosbag2 MCAP tools; vtol_tracking.bag.cli)
"""

from __future__ import annotations

import argparse
import json
import sys


def cmd_simulate(args) -> int:
    from .config import load_scenario, resolve_config
    from .core.simulate import print_progress, simulate, summarize

    cfg = resolve_config(args.config)
    scen = load_scenario(cfg)
    duration = scen.duration if args.duration is None else args.duration
    rate = scen.control_rate if args.rate is None else args.rate
    prate = max(rate, scen.plant_rate) if args.plant_rate is None else args.plant_rate
    _warn_certificate(scen, rate)
    print(
        f'simulating {cfg} for {duration:g} s: control {rate:g} Hz (zero-order hold), '
        f'plant RK4 {prate:g} Hz',
        file=sys.stderr,
    )
    trace = simulate(
        scen,
        duration=duration,
        control_rate=rate,
        plant_rate=prate,
        progress=None if args.quiet else print_progress,
        supervisor=False if args.bare else None,
    )
    summary = summarize(trace, settle_tol=args.settle_tol)
    if args.out:
        trace.to_csv(args.out)
    if args.plot:
        from .bag.plot import paper_figure

        paper_figure(
            trace.series(),
            args.plot,
            frame=args.frame,
            title=f'{scen.name}: {cfg.name} @ {rate:g} Hz',
        )
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_summary(summary))
        if args.out:
            print(f'trace     : {args.out}')
        if args.plot:
            print(f'figure    : {args.plot}')
    return 3 if summary['diverged_at_s'] is not None else 0


def format_summary(s: dict) -> str:
    settle = s['settle_time_s']
    div = s.get('diverged_at_s')
    return '\n'.join(
        (
            [f'DIVERGED  : the loop blew up at t = {div:.3f} s (check-gains explains why)']
            if div is not None
            else []
        )
        + [
            f'settle    : |e| < {s["settle_tol_m"]:g} m for good after {settle:.2f} s'
            if settle == settle
            else f'settle    : |e| never stays below {s["settle_tol_m"]:g} m',
            f'final     : |e| = {s["final_e_m"]:.3e} m, |v~| = {s["final_ev_mps"]:.3e} m/s, '
            f'|q~| = {s["final_qe"]:.3e}, |v_hat - v| = {s["final_vhat_err_mps"]:.3e} m/s',
            f'peaks     : thrust {s["peak_thrust_N"]:.3f} N, |tau| {s["peak_torque_Nm"]:.3f} N m, '
            f'saturated steps {s["saturated_steps"]}',
            f'speed     : {s["realtime_factor"]:.1f}x real time ({s["duration_s"]:g} s simulated)',
        ]
        + (
            [
                f'controller: limits clipped {s["controller_saturated_steps"]} steps, '
                f'{s["failsafe_steps"]} failsafe steps, measured-rate check {s["rate_check"]}'
                + (' (this rate voids the certificate)' if s['rate_check'] != 'OK' else '')
            ]
            if s.get('rate_check') is not None
            else []
        )
    )


def _warn_certificate(scen, rate) -> None:
    from .core.gains import certificate

    cert = certificate(scen.gains, scen.vehicle, scen.make_trajectory(), control_rate=rate)
    if not cert.ok:
        print(
            'warning: the gain certificate is not valid for this run:\n' + cert.text(),
            file=sys.stderr,
        )


def cmd_check_gains(args) -> int:
    from .config import load_scenario, resolve_config
    from .core.gains import certificate

    cfg = resolve_config(args.config)
    scen = load_scenario(cfg)
    rate = scen.control_rate if args.rate is None else args.rate
    cert = certificate(
        scen.gains,
        scen.vehicle,
        scen.make_trajectory(),
        control_rate=rate,
        horizon=args.horizon,
        angular_velocity_source=args.angular_velocity_source,
    )
    print(
        f'gain certificate for {cfg} (trajectory {scen.trajectory.get("type")}, '
        f'control {rate:g} Hz, angular velocity from {args.angular_velocity_source})'
    )
    print(cert.text())
    return 0 if cert.ok else 1


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='vtol-tracking', description=__doc__.split('\n\n')[0])
    sub = ap.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True

    s = sub.add_parser('simulate', help='offline closed-loop simulation (no ROS)')
    s.add_argument(
        '--config', default='config/paper.yaml', help='ROS params YAML (default: %(default)s)'
    )
    s.add_argument(
        '--duration', type=float, help="simulated seconds (default: the config's duration)"
    )
    s.add_argument(
        '--rate', type=float, help="control rate in Hz (default: the config's control_rate)"
    )
    s.add_argument(
        '--plant-rate', type=float, help='plant RK4 rate in Hz (default: max(rate, plant_rate))'
    )
    s.add_argument('--out', help='write the trace as CSV here')
    s.add_argument('--plot', help='write the paper-style figure (PNG) here')
    s.add_argument('--frame', choices=('ros', 'paper'), default='ros', help='frame of the figure')
    s.add_argument('--settle-tol', type=float, default=0.05, help='settle tolerance on |e| in m')
    s.add_argument('--json', action='store_true', help='print the summary as JSON')
    s.add_argument(
        '--bare',
        action='store_true',
        help="the law alone, as the paper's theorem has it: no limits, no failsafe (default: "
        "the controller node's supervisor with the config's limits.*)",
    )
    s.add_argument('--quiet', action='store_true', help='no progress bar')
    s.set_defaults(func=cmd_simulate)

    c = sub.add_parser(
        'check-gains', help='print the gain certificate (Assumption 1, (36), sampling)'
    )
    c.add_argument('config', help='ROS params YAML')
    c.add_argument(
        '--rate', type=float, help="control rate in Hz (default: the config's control_rate)"
    )
    c.add_argument('--horizon', type=float, default=200.0, help='trajectory horizon checked, s')
    c.add_argument(
        '--angular-velocity-source',
        choices=('imu', 'pose'),
        default='imu',
        help="omega from the gyro ('imu') or estimated from pose ('pose': the sampling check "
        "includes the estimator's delay); default: %(default)s",
    )
    c.set_defaults(func=cmd_check_gains)

    for mod in (
        'vtol_tracking.launcher',
        'vtol_tracking.bag.cli',
        'vtol_tracking.studies.cli',
        'vtol_tracking.interfaces_cli',
    ):
        try:
            module = __import__(mod, fromlist=['register'])
        except ImportError as exc:  # optional parts (ROS, bags) report why when asked for
            _missing(sub, mod, exc)
            continue
        module.register(sub)
    return ap


def _missing(sub, mod: str, exc: Exception) -> None:
    names = {
        'vtol_tracking.launcher': ['sim'],
        'vtol_tracking.bag.cli': ['inspect', 'plot', 'replay', 'bag'],
        'vtol_tracking.studies.cli': ['montecarlo', 'compare'],
        'vtol_tracking.interfaces_cli': ['interfaces'],
    }[mod]
    for name in names:
        p = sub.add_parser(name, help=f'(unavailable: {exc})')
        p.add_argument('rest', nargs=argparse.REMAINDER)
        p.set_defaults(
            func=lambda _a, e=exc, m=mod: (
                print(f'vtol-tracking: {m} cannot load: {e}', file=sys.stderr),
                2,
            )[1]
        )


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print('interrupted', file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError) as exc:
        print(f'vtol-tracking: error: {exc}', file=sys.stderr)
        return 2
    except ImportError as exc:  # an optional part (matplotlib for --plot): say which extra
        print(f'vtol-tracking: error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
