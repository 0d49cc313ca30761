"""`vtol-tracking sim`: run the ROS nodes as separate OS processes, watch them, summarize.

    vtol-tracking sim --config config/paper.yaml --duration 40 [--namespace uav1]
                      [--mode lockstep|realtime] [--record [DIR]] [--domain-id N]

* Each node is its own process, started as ``ros2 run`` would start it:
  ``[python, -m, vtol_tracking.nodes.<name>, --ros-args, --params-file CFG,
  -p use_sim_time:=true, -r __ns:=/<ns>, ...]``.
* The run gets a DDS domain of its own (:func:`vtol_tracking.ros.domain.reserve_domain`) and
  localhost-only discovery, unless ``--domain-id`` is given (then that domain is used as is, so
  two runs can share it: ``--namespace uav1`` and ``--namespace uav2`` side by side). With a
  namespace, ``/clock`` is remapped to ``/<ns>/clock``: each vehicle has its own simulated time.
* Children run in their own session (a Ctrl-C in the terminal reaches the launcher only), so
  shutdown is ordered: SIGINT, wait, then SIGTERM, then SIGKILL. Their output goes to log
  files (``--log-dir``); the tail of a failing node's log is printed.
* Progress (sim time, |e|, real-time factor) is one updating line; the summary gives final
  |e|, |v~| = |v_hat - v| against ground truth, peak thrust and torque, the real-time factor,
  and with ``--record`` the bag path and size.

The functions below (``node_command``, ``start_vehicle``, ``stop_processes``) are also what the
integration tests and bench/bench_ros.py use.
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .ros.private import PrivateNode

NODE_NAMES = ('trajectory_generator', 'controller', 'simulator')
RECORDER = 'recorder'
#: The simulator waits for a subscriber here; the launcher subscribes once the recorder has
#: matched the publishers of every recorded topic (DDS discovery is one-sided for a moment).
RECORD_GATE = 'vtol_tracking_sim/record_gate'


# --- processes -----------------------------------------------------------------------------------
def node_command(
    name: str,
    config,
    namespace: str | None = None,
    params: dict | None = None,
    remaps: dict | None = None,
    executable: str | None = None,
    use_sim_time: bool = True,
) -> list:
    """The argv of one node process.

    ``executable`` is an installed console script (install/<pkg>/lib/<pkg>/<name>); without it
    the node runs as ``sys.executable -m vtol_tracking.nodes.<name>``.
    """
    # -P (3.11+): do not put the working directory on sys.path, so a stray glob.py there cannot
    # shadow the standard library inside the nodes
    safe = ['-P'] if sys.version_info >= (3, 11) else []
    argv = (
        [executable]
        if executable
        else [sys.executable, *safe, '-m', f'vtol_tracking.nodes.{name}']
    )
    argv += ['--ros-args']
    if config is not None:
        argv += ['--params-file', str(config)]
    if use_sim_time:
        argv += ['-p', 'use_sim_time:=true']
    for k, v in (params or {}).items():
        argv += ['-p', f'{k}:={_ros_value(v)}']
    ns = normalize_namespace(namespace)
    if ns:
        argv += ['-r', f'__ns:={ns}', '-r', f'/clock:={ns}/clock']
    for k, v in (remaps or {}).items():
        argv += ['-r', f'{k}:={v}']
    return argv


def _ros_value(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, (list, tuple)):
        return '[' + ','.join(_ros_value(x) for x in v) + ']'
    return str(v)


def normalize_namespace(ns: str | None) -> str:
    if not ns:
        return ''
    ns = '/' + ns.strip('/')
    return '' if ns == '/' else ns


def _pdeathsig():
    """Child side: get SIGTERM if the launcher dies (Linux), and leave the terminal's group."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:
        pass


@dataclass
class NodeProcess:
    name: str
    argv: list
    popen: subprocess.Popen
    log_path: Path
    started: float = field(default_factory=time.monotonic)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self):
        return self.popen.poll()

    def log_tail(self, n: int = 15) -> str:
        try:
            lines = self.log_path.read_text(errors='replace').splitlines()
        except OSError:
            return ''
        return '\n'.join(lines[-n:])

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors='replace')
        except OSError:
            return ''

    def cpu_seconds(self) -> float | None:
        """utime + stime of the process so far (from /proc/<pid>/stat), or None once it exited."""
        try:
            with open(f'/proc/{self.pid}/stat') as fh:
                fields = fh.read().rsplit(')', 1)[1].split()
            tck = os.sysconf('SC_CLK_TCK')
            return (int(fields[11]) + int(fields[12])) / tck
        except (OSError, IndexError, ValueError):
            return None


def start_node(name: str, argv: list, env: dict, log_dir: Path, tag: str = '') -> NodeProcess:
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f'{tag}{name}.log'
    fh = open(log_path, 'wb')
    env = dict(env)
    env.setdefault('PYTHONUNBUFFERED', '1')
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    p = subprocess.Popen(
        argv,
        env=env,
        stdout=fh,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
        preexec_fn=_pdeathsig,
    )
    fh.close()
    return NodeProcess(name, argv, p, log_path)


def start_vehicle(
    config,
    env: dict,
    log_dir: Path,
    namespace: str | None = None,
    mode: str | None = None,
    duration: float | None = None,
    extra: dict | None = None,
    executables: dict | None = None,
    nodes=NODE_NAMES,
    record: str | None = None,
    record_profile: str = 'compact',
) -> dict:
    """Start the nodes of one vehicle (trajectory generator, controller, then simulator).

    ``extra`` maps node name -> {param: value} (``'*'`` for all). ``executables`` maps node
    name -> installed console script. Returns name -> NodeProcess (in start order).
    """
    extra = extra or {}
    procs = {}
    tag = (normalize_namespace(namespace).strip('/').replace('/', '_') + '.') if namespace else ''
    names = list(nodes) + ([RECORDER] if record is not None else [])
    for name in names:
        p = dict(extra.get('*', {}))
        if mode is not None and name in ('controller', 'simulator'):
            p['mode'] = mode
        if name == 'simulator' and duration is not None:
            p['stop_time'] = float(duration)
        if name == RECORDER:
            p['output'] = record
            p.setdefault('profile', record_profile)
            # header stamps: decimation then keeps the same stamps on every topic,
            # whatever the load
            p.setdefault('timestamp_source', 'header')
            p.setdefault('status_period', 0.2)  # the drain at the end watches its counts
        if name == 'simulator' and record is not None:
            # start the plant once the recorder listens too (controller + recorder on each)
            # and once the launcher opens RECORD_GATE: the recorder has matched every publisher
            p.setdefault(
                'wait_for', f'cmd/wrench=2,pose=2,imu=2,ground_truth/odom=1,{RECORD_GATE}=1'
            )
        p.update(extra.get(name, {}))
        argv = node_command(name, config, namespace, p, executable=(executables or {}).get(name))
        procs[name] = start_node(name, argv, env, log_dir, tag)
    return procs


def stop_processes(procs, sigint_timeout: float = 8.0, sigterm_timeout: float = 3.0) -> dict:
    """SIGINT every process still running, wait; then SIGTERM, then SIGKILL. Returns name -> rc."""
    items = list(procs.items()) if isinstance(procs, dict) else [(p.name, p) for p in procs]
    for sig, timeout in (
        (signal.SIGINT, sigint_timeout),
        (signal.SIGTERM, sigterm_timeout),
        (signal.SIGKILL, 5.0),
    ):
        alive = [p for _, p in items if p.poll() is None]
        if not alive:
            break
        for p in alive:
            try:
                p.popen.send_signal(sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + timeout
        for p in alive:
            try:
                p.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    return {n: p.poll() for n, p in items}


def streams_behind(rec_status: dict, stamp_ns: int) -> dict:
    """Stream topics (:func:`vtol_tracking.bag.contract.is_stream`) of a recorder status whose
    latest header stamp is before stamp_ns: {topic: s}."""
    from .bag.contract import is_stream

    out = {}
    for key, v in rec_status.items():
        if not key.startswith('last_stamp:'):
            continue
        topic = key.split(':', 1)[1]
        if not is_stream(topic) or not v.isdigit():
            continue
        if int(v) < stamp_ns:
            out[topic] = int(v) * 1e-9
    return out


# --- monitoring ----------------------------------------------------------------------------------
class Monitor(PrivateNode):
    """A small rclpy node in the launcher: reads the vehicle's status and decimated outputs."""

    def __init__(self, namespace: str, domain_id: int):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistStamped, Vector3Stamped
        from nav_msgs.msg import Odometry

        from .ros import qos

        # EventsExecutor: its per-message cost is a fraction of SingleThreadedExecutor's, which
        # took a quarter of a core here for ~300 messages/s (the nodes need that core)
        super().__init__(
            'vtol_tracking_sim_monitor',
            namespace=normalize_namespace(namespace) or '/',
            domain_id=domain_id,
            executor='events',
        )
        self.ctrl_status: dict = {}
        self.sim_status: dict = {}
        # The 100 Hz streams are kept as CDR bytes and decoded only when shown: the launcher
        # shares the cores with the nodes, and deserializing every message cost it 30 % of one.
        self._err = None
        self._vhat = collections.deque(maxlen=200)
        self._odom = collections.deque(maxlen=200)
        self.first_wall = None
        self.first_t = None
        self.node.create_subscription(
            DiagnosticArray, 'controller/status', self._on_ctrl, qos.RELIABLE
        )
        self.node.create_subscription(
            DiagnosticArray, 'simulator/status', self._on_sim, qos.RELIABLE
        )
        self.node.create_subscription(
            Vector3Stamped, 'controller/position_error', self._on_err, qos.RELIABLE, raw=True
        )
        self.node.create_subscription(
            TwistStamped, 'controller/velocity_estimate', self._on_vhat, qos.RELIABLE, raw=True
        )
        self.node.create_subscription(
            Odometry, 'ground_truth/odom', self._on_odom, qos.RELIABLE, raw=True
        )
        self.rec_status: dict = {}
        self.rec_updates = 0
        self.node.create_subscription(
            DiagnosticArray, 'recorder/status', self._on_rec, qos.RELIABLE
        )

    def _on_rec(self, msg):
        self.rec_status = self._values(msg)
        self.rec_updates += 1

    def recorder_ready(self) -> bool:
        """The recorder reports >= 1 matched publisher on every topic that has one on the graph."""
        if not self.rec_status:
            return False
        for key, v in self.rec_status.items():
            if key.startswith('publishers:') and v == '0':
                topic = key.split(':', 1)[1]
                if self.node.count_publishers(topic) > 0:
                    return False
        return any(k.startswith('publishers:') for k in self.rec_status)

    def open_gate(self) -> None:
        from std_msgs.msg import Empty

        if getattr(self, '_gate', None) is None:
            self._gate = self.node.create_subscription(Empty, RECORD_GATE, lambda _m: None, 1)

    def recorder_behind(self, stamp_ns: int) -> dict:
        return streams_behind(self.rec_status, stamp_ns)

    def recorded_count(self) -> int:
        """Messages the recorder has written so far (sum of its count:<topic> values)."""
        return sum(
            int(v) for k, v in self.rec_status.items() if k.startswith('count:') and v.isdigit()
        )

    @staticmethod
    def _values(msg) -> dict:
        return {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}

    def _on_ctrl(self, msg):
        self.ctrl_status = self._values(msg)

    def _on_sim(self, msg):
        self.sim_status = self._values(msg)

    def _on_err(self, buf):
        self._err = buf
        if self.first_wall is None:
            self.first_wall, self.first_t = time.monotonic(), self.t

    def _on_vhat(self, buf):
        self._vhat.append(buf)

    def _on_odom(self, buf):
        self._odom.append(buf)

    @property
    def t(self) -> float:
        """Sim time (s) of the latest controller/position_error."""
        from .ros import cdr

        return cdr.header(self._err)[0] * 1e-9 if self._err is not None else 0.0

    @property
    def e(self) -> float:
        """|e| (m) of the latest controller/position_error."""
        from .ros import cdr

        if self._err is None:
            return float('nan')
        return math.sqrt(sum(x * x for x in cdr.unpack_vector3_stamped(self._err)[1]))

    @property
    def vhat(self) -> dict:
        """stamp ns -> v_hat (world, m/s) of the latest controller/velocity_estimate samples."""
        from .ros import cdr

        return dict(cdr.unpack_vector3_stamped(b) for b in list(self._vhat))

    @property
    def vtrue(self) -> dict:
        """stamp ns -> true world velocity (m/s) of the latest ground_truth/odom samples."""
        from nav_msgs.msg import Odometry
        from rclpy.serialization import deserialize_message

        from .ros.convert import odometry_world_velocity, stamp_ns

        out = {}
        for b in list(self._odom):
            msg = deserialize_message(bytes(b), Odometry)
            out[stamp_ns(msg.header.stamp)] = tuple(odometry_world_velocity(msg).tolist())
        return out

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def rtf(self) -> float:
        if self.first_wall is None:
            return float('nan')
        wall = time.monotonic() - self.first_wall
        return (self.t - self.first_t) / wall if wall > 0.2 else float('nan')

    def velocity_error(self):
        """(stamp s, |v_hat - v|) at the newest stamp both topics have, or None."""
        vhat, vtrue = self.vhat, self.vtrue
        common = set(vhat) & set(vtrue)
        if not common:
            return None
        k = max(common)
        a, b = vhat[k], vtrue[k]
        return k * 1e-9, math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


# --- the command ---------------------------------------------------------------------------------
def _resolve(config: str) -> Path:
    try:
        from .cli import _resolve_config

        return _resolve_config(config).resolve()
    except ImportError:
        return Path(config).resolve()


def _dir_size(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.rglob('*') if p.is_file())


def _human(n: float) -> str:
    for unit in ('B', 'kB', 'MB', 'GB'):
        if n < 1024 or unit == 'GB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{int(n)} B'
        n /= 1024.0
    return f'{n:.1f} GB'


def _recorder_available() -> bool:
    import importlib.util

    return importlib.util.find_spec('vtol_tracking.nodes.recorder') is not None


class _Interrupted:
    def __init__(self):
        self.hit = 0

    def __call__(self, *_):
        self.hit += 1


def cmd_sim(args) -> int:
    from .config import load_scenario, parameters_from_yaml
    from .ros.domain import isolated_env, reserve_domain

    cfg = _resolve(args.config)
    scen = load_scenario(
        cfg
    )  # validates the file before any process starts (errors name the parameter)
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
            Path(args.record if args.record else _default_bag_dir(scen.name, ns)).resolve()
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
        )
        monitor = Monitor(ns, domain_id)
        sim = procs['simulator']
        last_draw = 0.0
        gate_deadline = time.monotonic() + 20.0 if record is not None else None
        while not stop.hit:
            monitor.spin(0.05)
            if gate_deadline is not None and (
                monitor.recorder_ready() or time.monotonic() > gate_deadline
            ):
                if not monitor.recorder_ready():
                    print(
                        'vtol-tracking sim: the recorder has not matched every publisher '
                        'after 20 s; starting anyway',
                        file=sys.stderr,
                    )
                monitor.open_gate()
                gate_deadline = None
            dead = [p for p in procs.values() if p.poll() is not None]
            if sim.poll() is not None:
                break
            if dead:
                p = dead[0]
                _clear(tty)
                print(
                    f'vtol-tracking sim: {p.name} exited with code {p.poll()}:\n{p.log_tail()}',
                    file=sys.stderr,
                )
                rc = 1
                break
            now = time.monotonic()
            if now - last_draw > (0.25 if tty else 5.0):
                last_draw = now
                _progress(monitor, duration, tty)
        if stop.hit:
            _clear(tty)
            print('vtol-tracking sim: interrupted, stopping the nodes', file=sys.stderr)
        elif rc == 0:
            src = sim.poll()
            _clear(tty)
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
                behind = _drain_recorder(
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
            _summary(monitor, duration, time.monotonic() - wall0, procs, scen) if monitor else None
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
            print(f'bag       : {path} ({_human(_dir_size(path))})')
            if not args.no_report:
                _report_bag(path, args.settle_tol)
        else:
            print(f'bag       : {path} was not written (see {procs[RECORDER].log_path})')
    if stop.hit:
        return 0
    return rc or (1 if bad else 0)


def _drain_recorder(monitor: Monitor, proc, end_s: float | None, timeout: float = 10.0) -> dict:
    """Wait until the recorder holds the end of the run; return the topics still short of it.

    With ``end_s`` (the simulator reached its stop time): until every stream topic's latest
    header stamp is within 0.1 s of it. A reliable sample lost on the way is resent only at its
    writer's next heartbeat (Fast DDS: every 3 s) and holds back every later one, so counts can
    stand still for seconds before the tail arrives. Without: until counts stop growing.
    """
    end = time.monotonic() + timeout
    last, seen, stable = -1, monitor.rec_updates, 0
    behind: dict = {}
    while time.monotonic() < end and proc.poll() is None:
        monitor.spin(0.05)
        if monitor.rec_updates == seen:
            continue
        seen = monitor.rec_updates
        if end_s is not None:
            behind = monitor.recorder_behind(int(round((end_s - 0.1) * 1e9)))
            if not behind:
                return {}
        else:
            n = monitor.recorded_count()
            stable = stable + 1 if n == last else 0
            last = n
            if stable >= 2:
                return {}
    return behind


def _default_bag_dir(name: str, ns: str) -> str:
    """bags/<scenario>[_<ns>]-<UTC YYYYmmddTHHMMSSZ>, as the recorder names its own default."""
    stamp = time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())
    return str(
        Path('bags') / f'{name}{("_" + ns.strip("/").replace("/", "_")) if ns else ""}-{stamp}'
    )


def _report_bag(path: Path, settle_tol: float) -> None:
    """The demo's tail: `vtol-tracking inspect` metrics of the bag and the paper's figures
    beside it."""
    try:
        from .bag.inspect import summarize
        from .bag.plot import plot_bag
    except ImportError as exc:  # bag tools need mcap and rosbags
        print(f'report    : skipped ({exc})')
        return
    try:
        m = summarize(path, tol_m=settle_tol)['metrics']

        def fmt(key, unit):
            v = m.get(key)
            return 'absent' if v is None else f'{v:.4g} {unit}'.rstrip()

        print(
            f'inspect   : settle {fmt("settle_time_s", "s")}, final |e| {fmt("final_e_m", "m")}, '
            f'|v~| {fmt("final_ev_mps", "m/s")}, |v_hat - v| {fmt("final_vhat_err_mps", "m/s")}, '
            f'peak thrust {fmt("peak_thrust_N", "N")}'
        )
        figs = plot_bag(path, path / 'figures', frame='paper')
        print(f'figures   : {path / "figures"} ({len(figs)} PNGs, paper frame)')
    except Exception as exc:  # a report failure must not hide the run's result
        print(f'report    : failed: {exc}')


def _clear(tty: bool) -> None:
    if tty:
        sys.stderr.write('\r\033[K')
        sys.stderr.flush()


def _progress(m: Monitor, duration: float, tty: bool) -> None:
    t = m.t
    frac = min(1.0, t / duration) if duration > 0 else 0.0
    line = (
        f't = {t:7.2f} / {duration:g} s [{"#" * int(20 * frac):<20}] |e| = {m.e:.4f} m  '
        f'{m.rtf():.2f}x real time'
    )
    if tty:
        sys.stderr.write('\r\033[K' + line)
    else:
        sys.stderr.write(line + '\n')
    sys.stderr.flush()


def _f(d: dict, k: str) -> float:
    try:
        return float(d.get(k, 'nan'))
    except ValueError:
        return float('nan')


def _summary(m: Monitor, duration: float, wall: float, procs: dict, scen=None) -> str:
    cs = m.ctrl_status
    t_end = _f(cs, 'sim_time_s')
    if not t_end == t_end:
        t_end = m.t
    e_final = _f(cs, 'position_error_m')
    if not e_final == e_final:
        e_final = m.e
    ve = m.velocity_error()
    rtf = m.rtf()
    track = ''
    vtrue = m.vtrue
    if vtrue and scen is not None:
        k = max(vtrue)
        vd = scen.make_trajectory().sample(k * 1e-9).v
        dv = math.sqrt(sum((a - b) ** 2 for a, b in zip(vtrue[k], vd)))
        track = f', |v - v_d| = {dv:.4e} m/s'
    lines = [
        'summary',
        f'simulated : {t_end:.3f} s of {duration:g} s, {rtf:.2f}x real time '
        f'({wall:.1f} s wall in all, with start and stop)',
        f'final     : |e| = {e_final:.4e} m{track} (ground truth)',
        'observer  : '
        + (
            f'|v_hat - v| = {ve[1]:.4e} m/s at t = {ve[0]:.2f} s '
            '(v_hat: controller/velocity_estimate, v: ground_truth/odom)'
            if ve
            else '|v_hat - v| unavailable (no common stamp)'
        ),
        f'peaks     : thrust {_f(cs, "peak_thrust_N"):.4f} N, '
        f'|tau| {_f(cs, "peak_torque_Nm"):.4f} N m',
    ]
    if m.sim_status.get('latency_p50_ms'):
        ss = m.sim_status
        lines.append(
            f'realtime  : pose->wrench latency p50 {ss["latency_p50_ms"]} ms, '
            f'p99 {ss.get("latency_p99_ms")} ms, late periods {ss.get("late_fraction")}'
        )
    counts = {
        k: cs[k]
        for k in ('rejected_nonfinite', 'rejected_stale', 'sync_timeouts', 'law_errors')
        if cs.get(k, '0') != '0'
    }
    if counts:
        lines.append('controller: ' + ', '.join(f'{k} {v}' for k, v in counts.items()))
    return '\n'.join(lines)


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
        choices=('compact', 'full'),
        default='compact',
        help='recorder rate profile (compact: a 40 s paper run in a few MB)',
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
