"""Bag subcommands of ``vtol-tracking``: inspect, plot, replay, bag {info, repair, record}.

``vtol_tracking.cli`` calls :func:`register` with its subparsers; every parser sets ``func``
to a callable taking the argparse Namespace and returning the exit code:

  0 ok, 1 the bag is damaged or unreadable (message says what to run), 2 bad usage or a
  missing optional dependency (the message says what to install).

``inspect A B`` prints the metrics of several bags side by side (one column each).

    vtol-tracking inspect BAG [BAG ...] [--json] [--tol 0.05] [--pose-topic T] [--namespace /uav1]
    vtol-tracking plot BAG -o DIR [--frame ros|paper]
    vtol-tracking bag info BAG [--json]
    vtol-tracking bag repair BAG [--keep-original] [--force] [--json]
    vtol-tracking bag record [-o DIR] [--scenario NAME] [--profile compact] [--sim-time]
                             [TOPIC ...]
    vtol-tracking replay BAG [--config CFG] [-p NAME:=VALUE ...] [--out DIR]
                             (vtol_tracking.bag.replay)
"""

from __future__ import annotations

import argparse
import json
import sys

from ..exit_codes import EXIT_BAG, EXIT_OK, EXIT_USAGE

#: --<option> -> TopicNames field (the signals inspect/plot look for).
_TOPIC_OPTIONS = {
    'pose-topic': 'pose',
    'imu-topic': 'imu',
    'reference-topic': 'reference_pose',
    'reference-twist-topic': 'reference_twist',
    'path-topic': 'reference_path',
    'wrench-topic': 'wrench',
    'velocity-estimate-topic': 'velocity_estimate',
    'attitude-setpoint-topic': 'attitude_setpoint',
    'rate-setpoint-topic': 'angular_velocity_setpoint',
    'odom-topic': 'odom',
    'status-topic': 'status',
}


def _topic_args(p: argparse.ArgumentParser) -> None:
    from .read import TopicNames

    d = TopicNames()
    g = p.add_argument_group(
        'topics', 'where the signals are (relative names match /<name> or <ns>/<name>)'
    )
    for opt, fld in _TOPIC_OPTIONS.items():
        g.add_argument(
            f'--{opt}',
            dest=f'topic_{fld}',
            default=getattr(d, fld),
            metavar='TOPIC',
            help=f'default: {getattr(d, fld)}',
        )
    g.add_argument(
        '--namespace', default='', help='vehicle namespace in a multi-vehicle bag, e.g. /uav1'
    )
    g.add_argument(
        '--odom-twist-frame',
        choices=('body', 'world'),
        default='body',
        help="frame of the odometry twist (nav_msgs: 'body', the child frame)",
    )


def _names(a):
    from .read import TopicNames

    return TopicNames(
        namespace=a.namespace,
        **{fld: getattr(a, f'topic_{fld}') for fld in _TOPIC_OPTIONS.values()},
    )


def _fail(exc: Exception, code: int = EXIT_BAG) -> int:
    print(f'vtol-tracking: {exc}', file=sys.stderr)
    return code


def cmd_inspect(a) -> int:
    from .read import BagReadError
    from .report import (
        ReportOptions,
        bag_report,
        format_report,
        format_side_by_side,
        side_by_side,
    )

    try:
        torque = tuple(a.max_torque) if a.max_torque else None
        opts = ReportOptions(
            tol_m=a.tol,
            names=_names(a),
            max_thrust_N=a.max_thrust,
            max_torque_Nm=torque,
            late_after_s=a.late_after,
            odom_twist_frame=a.odom_twist_frame,
        )
    except ValueError as exc:
        return _fail(exc, EXIT_USAGE)
    try:
        reports = [bag_report(bag, opts) for bag in a.bag]
    except BagReadError as exc:
        return _fail(exc)
    if len(reports) == 1:
        print(json.dumps(reports[0], indent=2) if a.json else format_report(reports[0]))
    else:
        table = side_by_side(reports)
        print(json.dumps(table, indent=2) if a.json else format_side_by_side(table))
    return EXIT_OK


def cmd_plot(a) -> int:
    from .plot import PlotUnavailable, plot_bag
    from .read import BagReadError

    try:
        names = _names(a)
    except ValueError as exc:
        return _fail(exc, EXIT_USAGE)
    try:
        paths = plot_bag(
            a.bag,
            a.out,
            frame=a.frame,
            names=names,
            prefix=a.prefix,
            odom_twist_frame=a.odom_twist_frame,
        )
    except PlotUnavailable as exc:
        return _fail(exc, EXIT_USAGE)
    except BagReadError as exc:
        return _fail(exc)
    for p in paths:
        print(p)
    return EXIT_OK


def cmd_info(a) -> int:
    from pathlib import Path

    from .read import BagReadError, open_reader

    try:
        r = open_reader(Path(a.bag))
    except BagReadError as exc:
        return _fail(exc)
    try:
        topics = []
        for c in sorted(r.connections, key=lambda c: c.topic):
            qos = [q._asdict() for q in getattr(c.ext, 'offered_qos_profiles', [])]
            topics.append(
                {
                    'name': c.topic,
                    'type': c.msgtype,
                    'count': c.msgcount,
                    'type_hash': c.digest,
                    'definition_format': c.msgdef.format.name.lower(),
                    'offered_qos': [
                        {
                            k: (
                                v.name.lower()
                                if hasattr(v, 'name')
                                else (list(v) if isinstance(v, tuple) else v)
                            )
                            for k, v in q.items()
                        }
                        for q in qos
                    ],
                }
            )
        info = {
            'bag': a.bag,
            'duration_s': r.duration * 1e-9,
            'start_ns': r.start_time,
            'end_ns': r.end_time,
            'message_count': r.message_count,
            'topics': topics,
        }
    finally:
        r.close()
    if a.json:
        print(json.dumps(info, indent=2, default=str))
        return EXIT_OK
    print(
        f'bag      : {info["bag"]}\n'
        f'duration : {info["duration_s"]:.3f} s\n'
        f'messages : {info["message_count"]}'
    )
    w = max([len(t['name']) for t in topics] + [5])
    for t in topics:
        rel = ','.join(sorted({q['reliability'] for q in t['offered_qos']})) or '-'
        dur = ','.join(sorted({q['durability'] for q in t['offered_qos']})) or '-'
        print(f'  {t["name"]:<{w}}  {t["type"]:<40} {t["count"]:>8}  {rel}/{dur}')
    return EXIT_OK


def cmd_repair(a) -> int:
    from .repair import RepairError, repair

    try:
        rep = repair(a.bag, keep_original=a.keep_original, force=a.force)
    except RepairError as exc:
        return _fail(exc)
    print(json.dumps(rep.as_dict(), indent=2) if a.json else rep.text())
    return EXIT_OK


def cmd_record(a) -> int:
    """Run the recorder node as a child process (as ``ros2 run`` would); SIGINT and SIGTERM
    reach it, it closes the bag, and its exit code is returned."""
    import signal
    import subprocess

    from .record import command

    argv = command(
        output=a.output,
        scenario=a.scenario,
        profile=a.profile,
        use_sim_time=a.sim_time,
        topics=a.topics or None,
        extra=a.param or (),
    )
    child = subprocess.Popen(argv)

    def forward(signum, _frame):
        if child.poll() is None:
            child.send_signal(signum)

    old = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return child.wait()
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def register(subparsers) -> None:
    """Add the inspect, plot and bag subcommands to ``vtol-tracking``'s subparsers."""
    p = subparsers.add_parser(
        'inspect',
        help='topic table and tracking metrics of a bag (several: side by side)',
        description='Topic table (type, count, rate, gaps) and tracking metrics '
        '(settle time, RMS/max errors, thrust/torque, saturation, '
        'late commands) computed from the bag alone. With several bags: their metrics '
        'and topic counts side by side, one column per bag.',
    )
    p.add_argument('bag', nargs='+', help='rosbag2 directory (or .mcap file); several to compare')
    p.add_argument(
        '--json',
        action='store_true',
        help='print the summary as JSON (absent metrics: null + reason)',
    )
    p.add_argument(
        '--tol', type=float, default=0.05, help='settle tolerance on |e|, m (default: %(default)s)'
    )
    p.add_argument(
        '--max-thrust', type=float, help='thrust limit, N: count commands at or above it'
    )
    p.add_argument(
        '--max-torque',
        type=float,
        nargs='+',
        metavar='NM',
        help='torque limit(s), N m (one for all axes or three)',
    )
    p.add_argument(
        '--late-after',
        type=float,
        help='a command later than this after its pose is late, s (default: one pose period)',
    )
    _topic_args(p)
    p.set_defaults(func=cmd_inspect)

    p = subparsers.add_parser(
        'plot',
        help="the paper's figures (PNG) from a bag (needs matplotlib: the 'plot' extra)",
    )
    p.add_argument('bag', help='rosbag2 directory (or .mcap file)')
    p.add_argument('-o', '--out', required=True, help='output directory for the PNGs')
    p.add_argument(
        '--frame',
        choices=('ros', 'paper'),
        default='ros',
        help="'ros' (REP-103, z up) or 'paper' (the article's z-down frame)",
    )
    p.add_argument('--prefix', default='', help='file name prefix')
    _topic_args(p)
    p.set_defaults(func=cmd_plot)

    b = subparsers.add_parser('bag', help='bag maintenance: info, repair, record')
    verbs = b.add_subparsers(dest='bag_command', metavar='VERB')
    verbs.required = True
    v = verbs.add_parser('info', help='topics, counts, types, hashes and offered QoS of a bag')
    v.add_argument('bag')
    v.add_argument('--json', action='store_true')
    v.set_defaults(func=cmd_info)
    v = verbs.add_parser(
        'repair', help='rebuild index, summary and metadata.yaml after a crash (SIGKILL)'
    )
    v.add_argument('bag', help='the bag directory')
    v.add_argument(
        '--keep-original', action='store_true', help='keep the damaged file as <name>.mcap.orig'
    )
    v.add_argument('--force', action='store_true', help='rewrite even a bag that looks finalized')
    v.add_argument('--json', action='store_true')
    v.set_defaults(func=cmd_repair)
    v = verbs.add_parser(
        'record', help='run the recorder node here (like ros2 run vtol_tracking recorder)'
    )
    v.add_argument('topics', nargs='*', help='topics (default: the recorded topics of the table)')
    v.add_argument(
        '-o', '--output', default='', help='bag directory (default: bags/<scenario>-<UTC time>)'
    )
    v.add_argument('--scenario', default='run', help='name used in the default directory')
    v.add_argument(
        '--profile',
        choices=('full', 'compact', 'replay'),
        default='full',
        help='rate-limit profile',
    )
    v.add_argument(
        '--sim-time', action='store_true', help='use_sim_time: receive times are /clock time'
    )
    v.add_argument(
        '-p',
        '--param',
        action='append',
        metavar='NAME:=VALUE',
        help='any other recorder parameter',
    )
    v.set_defaults(func=cmd_record)

    from . import replay

    replay.register(subparsers)


def main(argv=None) -> int:
    """Stand-alone entry (``python -m vtol_tracking.bag.cli``), same subcommands."""
    ap = argparse.ArgumentParser(prog='vtol-tracking')
    sub = ap.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    register(sub)
    a = ap.parse_args(argv)
    return a.func(a)


if __name__ == '__main__':
    sys.exit(main())
