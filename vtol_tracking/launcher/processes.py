"""The node processes of a run: their argv (as ``ros2 run`` would start them), start and stop.

* Each node is its own process: ``[python, -P, -m, vtol_tracking.nodes.<name>, --ros-args,
  --params-file CFG, -p use_sim_time:=true, -r __ns:=/<ns>, ...]``, or an installed console
  script (install/<pkg>/lib/<pkg>/<name>).
* With ``VTOL_TRACKING_SPAWN=fork`` in the environment (the test suite sets it) a ``python -m``
  node is forked from a server that has already imported the nodes (:mod:`.forkserver`):
  the same process, without its second of imports.
* Children run in their own session (a Ctrl-C in the terminal reaches the launcher only), get
  SIGTERM if the launcher dies, and log to files; shutdown is ordered: SIGINT, wait, then
  SIGTERM, then SIGKILL.

Also what the integration tests and the benches use to start nodes.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import forkserver

NODE_NAMES = ('trajectory_generator', 'controller', 'simulator')
RECORDER = 'recorder'
#: The bridges start_vehicle can start between the controller and the simulator.
BRIDGES = ('px4_bridge', 'mavros_bridge')
#: The simulator waits for a subscriber here; the launcher subscribes once its monitor and (with
#: --record) the recorder have matched the publishers they need (discovery is one-sided for a
#: moment, and what a publisher sends before a reader matched it is lost to that reader).
START_GATE = 'vtol_tracking_sim/start_gate'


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
    module = _module_args(name, argv)
    if module is not None:  # VTOL_TRACKING_SPAWN=fork: from the preloaded fork server
        forked = forkserver.spawn(f'vtol_tracking.nodes.{name}', module, env, log_path)
        if forked is not None:
            fh.close()
            return NodeProcess(name, argv, forked, log_path)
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


def _module_args(name: str, argv: list) -> list | None:
    """The node's own arguments when ``argv`` is node_command's ``python -m`` form, else None
    (an installed console script)."""
    if argv and argv[0] == sys.executable and f'vtol_tracking.nodes.{name}' in argv:
        i = argv.index(f'vtol_tracking.nodes.{name}')
        if i > 0 and argv[i - 1] == '-m':
            return argv[i + 1 :]
    return None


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
    gate: bool = False,
    bridge: str | None = None,
) -> dict:
    """Start the nodes of one vehicle (trajectory generator, controller, then simulator).

    ``extra`` maps node name -> {param: value} (``'*'`` for all). ``executables`` maps node
    name -> installed console script. ``gate``: the simulator waits for START_GATE (the
    launcher's monitor opens it). ``bridge``: also start 'px4_bridge' or 'mavros_bridge' (after
    the controller, before the simulator; every node then gets the vendored messages' paths,
    :func:`vtol_tracking.interfaces.environment`). Returns name -> NodeProcess (in start order).
    """
    extra = extra or {}
    procs = {}
    tag = (normalize_namespace(namespace).strip('/').replace('/', '_') + '.') if namespace else ''
    names = list(nodes) + ([RECORDER] if record is not None else [])
    if bridge is not None:
        if bridge not in BRIDGES:
            raise ValueError(f'bridge must be one of {BRIDGES}, got {bridge!r}')
        from .. import interfaces

        env = interfaces.environment(env) or env  # not built: the bridge says how, exit 2
        at = names.index('simulator') if 'simulator' in names else len(names)
        names.insert(at, bridge)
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
        if name == 'simulator' and gate:
            # start the plant once the launcher opens START_GATE: its monitor (and the recorder)
            # have matched every publisher they need; with the recorder, it listens too
            rec = 'cmd/wrench=2,pose=2,imu=2,ground_truth/odom=1,' if record is not None else ''
            p.setdefault('wait_for', f'{rec}{START_GATE}=1')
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
