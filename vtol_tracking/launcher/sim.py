"""`vtol-tracking sim`: run the ROS nodes as separate OS processes, watch them, summarize.

    vtol-tracking sim --config config/paper.yaml --duration 40 [--namespace uav1]
                      [--mode lockstep|realtime] [--record [DIR]] [--domain-id N]

* Each node is its own process, started as ``ros2 run`` would start it
  (:mod:`vtol_tracking.launcher.processes`).
* The run gets a DDS domain of its own (:func:`vtol_tracking.ros.domain.reserve_domain`) and
  localhost-only discovery, unless ``--domain-id`` is given (then that domain is used as is, so
  two runs can share it: ``--namespace uav1`` and ``--namespace uav2`` side by side). With a
  namespace, ``/clock`` is remapped to ``/<ns>/clock``: each vehicle has its own simulated time.
* The plant starts only once the launcher's monitor (:mod:`vtol_tracking.launcher.monitor`),
  and with ``--record`` the recorder, have matched every publisher they need.
* Progress (sim time, |e|, real-time factor) is one updating line; the summary
  (:mod:`vtol_tracking.launcher.report`) gives final |e|, |v~| = |v_hat - v| against ground
  truth, peak thrust and torque, the real-time factor, and with ``--record`` the bag path and
  size. A figure that cannot be computed says why.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

from ..bag.record import default_bag_dir
from . import report
from .monitor import Monitor
from .processes import RECORDER, normalize_namespace, start_vehicle, stop_processes

#: Longest wait for the monitor and recorder to match before starting anyway (s).
GATE_TIMEOUT = 30.0


def _recorder_available() -> bool:
    import importlib.util

    return importlib.util.find_spec('vtol_tracking.nodes.recorder') is not None


class _Interrupted:
    def __init__(self):
        self.hit = 0

    def __call__(self, *_):
        self.hit += 1


def cmd_sim(args) -> int:
    from ..config import load_scenario, parameters_from_yaml, resolve_config
    from ..ros.domain import isolated_env, reserve_domain

    cfg = resolve_config(args.config)
    # validates the file before any process starts (errors name the parameter)
    scen = load_scenario(cfg)
    flat = parameters_from_yaml(cfg)
    duration = float(
        args.duration if args.duration is not None else flat.get('duration', scen.duration)
    )
    if not duration > 0:
        print('vtol-tracking sim: --duration must be > 0', file=sys.stderr)
        return 2
    ns = normalize_namespace(args.namespace)
    record = None
    if args.record is not None:
        if not _recorder_available():
            print(
                'vtol-tracking sim: --record needs vtol_tracking.nodes.recorder, '
                'which is not installed',
                file=sys.stderr,
            )
            return 2
        record = str(
            Path(args.record if args.record else default_bag_dir(scen.name, ns)).resolve()
        )

    lease = None
    if args.domain_id is not None:
        domain_id = int(args.domain_id)
    else:
        lease = reserve_domain()
        domain_id = lease.domain_id
    env = isolated_env(domain_id, network=args.network)  # with fast heartbeats for the streams
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    log_dir = (
        Path(args.log_dir) if args.log_dir else Path(tempfile.mkdtemp(prefix='vtol_tracking_sim_'))
    )
    extra = {'*': {}}
    if args.executor:
        extra['*']['executor'] = args.executor
    mode = args.mode
    print(
        f'vtol-tracking sim: {cfg.name} ({scen.trajectory.get("type")}), {duration:g} s, '
        f'mode {mode or "from config"}, namespace {ns or "/"}, domain {domain_id}'
        f'{" (localhost)" if not args.network else ""}; logs in {log_dir}',
        file=sys.stderr,
    )

    stop = _Interrupted()
    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    procs = {}
    monitor = None
    rc = 0
    wall0 = time.monotonic()
    tty = sys.stderr.isatty()
    try:
        procs = start_vehicle(
            cfg,
            env,
            log_dir,
            ns or None,
            mode,
            duration,
            extra,
            record=record,
            record_profile=args.profile,
            gate=True,
        )
        monitor = Monitor(ns, domain_id)
        sim = procs['simulator']
        last_draw = 0.0
        # the plant starts once the monitor (what the summary needs) and the recorder have
        # matched their publishers: nothing from t = 0 on is lost to them
        gate_deadline = time.monotonic() + GATE_TIMEOUT
        while not stop.hit:
            monitor.spin(0.05)
            if gate_deadline is not None:
                waiting = monitor.matched()
                if record is not None and not monitor.recorder_ready():
                    waiting.append('the recorder')
                if not waiting or time.monotonic() > gate_deadline:
                    if waiting:
                        print(
                            f'vtol-tracking sim: after {GATE_TIMEOUT:g} s the launcher has not '
                            f'matched {", ".join(waiting)}; starting anyway (the summary may '
                            'lack figures)',
                            file=sys.stderr,
                        )
                    monitor.open_gate()
                    gate_deadline = None
            dead = [p for p in procs.values() if p.poll() is not None]
            if sim.poll() is not None:
                break
            if dead:
                p = dead[0]
                report.clear(tty)
                print(
                    f'vtol-tracking sim: {p.name} exited with code {p.poll()}:\n{p.log_tail()}',
                    file=sys.stderr,
                )
                rc = 1
                break
            now = time.monotonic()
            if now - last_draw > (0.25 if tty else 5.0):
                last_draw = now
                report.progress(monitor, duration, tty)
        if stop.hit:
            report.clear(tty)
            print('vtol-tracking sim: interrupted, stopping the nodes', file=sys.stderr)
        elif rc == 0:
            src = sim.poll()
            report.clear(tty)
            if src != 0:
                print(
                    f'vtol-tracking sim: the simulator stopped with code {src}:\n{sim.log_tail()}',
                    file=sys.stderr,
                )
                rc = src or 1
            else:
                # let the controller's next status (final peaks) and the last samples arrive
                end = time.monotonic() + 2.5
                while time.monotonic() < end and not stop.hit:
                    monitor.spin(0.1)
                    try:
                        if float(monitor.ctrl_status.get('sim_time_s', 'nan')) >= duration - 1e-6:
                            break
                    except ValueError:
                        pass
    finally:
        if record is not None and RECORDER in procs and monitor is not None:
            # the simulator has stopped, so the vehicle is idle: let the recorder drain what is
            # still on its way while the publishers live (their writers hold it), then stop the
            # vehicle
            if not stop.hit:
                behind = drain_recorder(
                    monitor, procs[RECORDER], duration if procs['simulator'].poll() == 0 else None
                )
                if behind:
                    print(
                        'vtol-tracking sim: the recorder never got the end of '
                        + ', '.join(f'{t} (last {s:.3f} s)' for t, s in sorted(behind.items()))
                        + ': lost in transport',
                        file=sys.stderr,
                    )
            codes = stop_processes({k: v for k, v in procs.items() if k != RECORDER})
            codes.update(stop_processes({RECORDER: procs[RECORDER]}))
        else:
            codes = stop_processes(procs) if procs else {}
        summary = (
            report.summary_text(monitor, duration, time.monotonic() - wall0, scen)
            if monitor
            else None
        )
        if monitor is not None:
            monitor.close()
        for s, h in old.items():
            signal.signal(s, h)
        if lease is not None:
            lease.release()
    bad = {n: c for n, c in codes.items() if c not in (0, None) and n != 'simulator'}
    for n, c in bad.items():
        print(
            f'vtol-tracking sim: {n} exited with code {c}:\n{procs[n].log_tail()}', file=sys.stderr
        )
    if summary:
        print(summary)
    if record is not None:
        path = Path(record)
        if path.exists():
            print(f'bag       : {path} ({report.human(report.dir_size(path))})')
            if not args.no_report:
                report.report_bag(path, args.settle_tol)
        else:
            print(f'bag       : {path} was not written (see {procs[RECORDER].log_path})')
    if stop.hit:  # Ctrl-C is how a long run ends: 0 if every node stopped cleanly
        return 1 if bad else 0
    return rc or (1 if bad else 0)


def drain_recorder(
    monitor: Monitor, proc, end_s: float | None, timeout: float = 10.0, exact_s: float = 4.0
) -> dict:
    """Wait until the recorder holds the end of the run; return the topics still short of it.

    With ``end_s`` (the simulator reached its stop time): until no stream topic has a sample
    due at or before it (:func:`streams_behind`). A reliable sample lost on the way is resent
    only at its writer's next heartbeat (Fast DDS: every 3 s) and holds back every later one, so
    counts can stand still for seconds before the tail arrives. A best-effort sample lost is
    never resent: after ``exact_s`` a stream within 0.1 s of the end is taken as complete.
    Without ``end_s``: until counts stop growing.
    """
    t0 = time.monotonic()
    end = t0 + timeout
    last, seen, stable = -1, monitor.rec_updates, 0
    behind: dict = {}
    while time.monotonic() < end and proc.poll() is None:
        monitor.spin(0.05)
        if monitor.rec_updates == seen:
            continue
        seen = monitor.rec_updates
        if end_s is not None:
            end_ns = int(round(end_s * 1e9))
            behind = monitor.recorder_behind(end_ns)
            if behind and time.monotonic() - t0 > exact_s:
                behind = monitor.recorder_behind(end_ns, slack_ns=100_000_000)
            if not behind:
                return {}
        else:
            n = monitor.recorded_count()
            stable = stable + 1 if n == last else 0
            last = n
            if stable >= 2:
                return {}
    return behind


def register(subparsers) -> None:
    """Add ``sim`` to the `vtol-tracking` command line (``func`` returns the exit code)."""
    s = subparsers.add_parser(
        'sim',
        help='run the ROS nodes (trajectory generator, controller, simulator) '
        'as processes and summarize',
    )
    s.add_argument(
        '--config', default='config/paper.yaml', help='ROS params YAML (default: %(default)s)'
    )
    s.add_argument(
        '--duration', type=float, help="simulated seconds (default: the config's duration)"
    )
    s.add_argument(
        '--namespace', help='ROS namespace of the vehicle, e.g. uav1 (also remaps /clock)'
    )
    s.add_argument(
        '--mode', choices=('lockstep', 'realtime'), help="default: the config's mode (lockstep)"
    )
    s.add_argument(
        '--record',
        nargs='?',
        const='',
        metavar='DIR',
        help='also run the recorder; DIR defaults to bags/<scenario>-<UTC time>; then inspect '
        "the bag and write the paper's figures into DIR/figures",
    )
    s.add_argument(
        '--profile',
        choices=('compact', 'replay', 'full'),
        default='compact',
        help='recorder rate profile (compact: a 40 s paper run in a few MB; replay: the '
        "controller's inputs and commands whole, for `vtol-tracking replay`)",
    )
    s.add_argument(
        '--no-report', action='store_true', help='with --record: skip inspect and figures'
    )
    s.add_argument(
        '--settle-tol', type=float, default=0.05, help='settle tolerance on |e| for the report, m'
    )
    s.add_argument(
        '--domain-id', type=int, help='ROS_DOMAIN_ID to use as is (default: reserve a free one)'
    )
    s.add_argument(
        '--network',
        action='store_true',
        help='discover beyond localhost (default: localhost only)',
    )
    s.add_argument('--executor', choices=('events', 'single'), help='rclpy executor of the nodes')
    s.add_argument('--log-dir', help='where the node logs go (default: a new temp dir)')
    s.set_defaults(func=cmd_sim)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='vtol-tracking')
    sub = ap.add_subparsers(dest='command')
    register(sub)
    args = ap.parse_args(['sim'] + list(sys.argv[1:] if argv is None else argv))
    return args.func(args)


if __name__ == '__main__':
    sys.exit(main())
