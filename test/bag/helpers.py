"""Helpers of the bag tests: recorder and load-generator processes, a status watcher, and
conversion of messages to plain values for comparisons.

Processes run on real DDS in the test's private domain (``ros_env``). Timeouts only keep a
broken run from hanging; nothing asserts on wall-clock time.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from vtol_tracking.launcher import forkserver
from vtol_tracking.ros.private import PrivateNode

REPO = Path(__file__).resolve().parents[2]


class Proc:
    """A child process with its output in a log file (so a full pipe never blocks it)."""

    def __init__(self, name: str, argv: list, env: dict, log_dir: Path):
        self.name = name
        self.log = Path(log_dir) / f'{name}.log'
        self._fh = open(self.log, 'w')
        # ``python -m <module>``: forked from the preloaded server when the suite says so
        # (VTOL_TRACKING_SPAWN=fork, test/conftest.py), as the nodes of start_node are
        forked = None
        if argv[:2] == [sys.executable, '-m']:
            forked = forkserver.spawn(argv[2], argv[3:], env, self.log, cwd=log_dir)
        self.popen = forked or subprocess.Popen(
            argv, env=env, stdout=self._fh, stderr=subprocess.STDOUT, cwd=str(log_dir)
        )

    def poll(self):
        return self.popen.poll()

    def wait(self, timeout: float) -> int:
        try:
            return self.popen.wait(timeout=timeout)
        finally:
            self._fh.flush()

    def signal(self, sig) -> None:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)

    def text(self) -> str:
        self._fh.flush()
        return self.log.read_text(errors='replace')

    def kill(self) -> None:
        """Make sure it is gone (finally blocks)."""
        if self.popen.poll() is None:
            self.popen.kill()
            try:
                self.popen.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        self._fh.close()


def start_recorder(
    env,
    log_dir,
    output,
    params: dict | None = None,
    namespace: str = '',
    name: str = 'recorder',
    params_file=None,
) -> Proc:
    """The recorder node as a process.

    ``python -m vtol_tracking.nodes.recorder --ros-args ...``
    """
    argv = [sys.executable, '-m', 'vtol_tracking.nodes.recorder', '--ros-args']
    if namespace:
        argv += ['-r', f'__ns:={namespace}']
    if params_file:
        argv += ['--params-file', str(params_file)]
    p = {'discovery_period': 0.1, 'status_period': 0.2}
    if output:
        p['output'] = str(output)
    p.update(params or {})
    for k, v in p.items():
        if isinstance(v, bool):
            v = 'true' if v else 'false'
        elif isinstance(v, (list, tuple)):
            v = '[' + ','.join(f"'{x}'" for x in v) + ']'
        argv += ['-p', f'{k}:={v}']
    return Proc(name, argv, env, Path(log_dir))


def start_loadgen(env, log_dir, *args: str, name: str = 'loadgen') -> Proc:
    return Proc(
        name, [sys.executable, '-m', 'vtol_tracking.bag.loadgen', *args], env, Path(log_dir)
    )


def loadgen_topics(args) -> list:
    """The topics a loadgen argument list publishes (contract names)."""
    from vtol_tracking.bag.loadgen import TOPICS

    args = list(args)
    if '--topics' in args:
        v = args[args.index('--topics') + 1]
        if v != 'all':
            return [t.strip() for t in v.split(',') if t.strip()]
    return list(TOPICS)


class HeldLoadgen:
    """A load generator that matches its subscriber, then waits for :meth:`release`."""

    def __init__(self, env, log_dir, args, namespace: str = ''):
        self.go = Path(log_dir) / f'go-{time.monotonic_ns()}'
        ns = ['--namespace', namespace] if namespace else []
        self.proc = start_loadgen(env, log_dir, *args, *ns, '--go-file', str(self.go))
        self.want = [
            t if t.startswith('/') else f'{namespace.rstrip("/")}/{t}'
            for t in loadgen_topics(args)
        ]

    def release(self, watcher, recorder, timeout: float = 120.0) -> Proc:
        """Let it publish once the recorder has matched every one of its publishers
        (discovery is not symmetric: messages sent before that would be lost)."""
        ok = watcher.spin_until(
            lambda: all(watcher.publishers().get(t, 0) >= 1 for t in self.want),
            timeout,
            [recorder, self.proc],
        )
        if not ok:
            self.proc.kill()
            raise AssertionError(
                f'recorder never matched {self.want}: {watcher.publishers()}\n'
                f'{recorder.text()[-3000:]}'
            )
        self.go.touch()
        return self.proc


def start_matched_loadgen(
    env, log_dir, watcher, recorder, args, namespace: str = '', timeout: float = 120.0
) -> Proc:
    """Start the load generator for a running recorder and release it once matched."""
    return HeldLoadgen(env, log_dir, args, namespace).release(watcher, recorder, timeout)


def loadgen_result(proc: Proc) -> dict:
    """The JSON line the load generator prints at its end."""
    for line in reversed(proc.text().splitlines()):
        line = line.strip()
        if line.startswith('{'):
            return json.loads(line)
    raise AssertionError(f'loadgen printed no result:\n{proc.text()[-3000:]}')


class StatusWatcher(PrivateNode):
    """Reads recorder/status (per-topic counts) in the test process, in its own rclpy context."""

    def __init__(self, namespace: str = ''):
        from diagnostic_msgs.msg import DiagnosticArray

        super().__init__('test_status_watcher')
        self.last: dict = {}
        topic = (namespace.rstrip('/') + '/recorder/status') if namespace else 'recorder/status'
        self.node.create_subscription(DiagnosticArray, topic, self._on, 10)

    def _on(self, msg) -> None:
        if msg.status:
            self.last = {kv.key: kv.value for kv in msg.status[0].values}

    def counts(self) -> dict:
        """Messages received per topic (recorded + dropped by a rate limit)."""
        out: dict = {}
        for k, v in self.last.items():
            kind, _, topic = k.partition(':')
            if kind in ('count', 'rate_limited'):
                out[topic] = out.get(topic, 0) + int(v)
        return out

    def publishers(self) -> dict:
        """Publishers the recorder has matched, per topic."""
        return {
            k.split(':', 1)[1]: int(v) for k, v in self.last.items() if k.startswith('publishers:')
        }

    def spin_until(self, predicate, timeout: float, procs=()) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            if any(p.poll() is not None for p in procs):
                return predicate()
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()


def plain(obj):
    """rosbags or rclpy message -> nested dict/list of Python scalars (for == comparisons)."""
    if isinstance(obj, (bool, int, str)) or obj is None:
        return obj
    if isinstance(obj, float):
        return obj
    if isinstance(obj, bytes):  # rclpy 'byte' fields (DiagnosticStatus.level); rosbags: int
        return obj[0] if len(obj) == 1 else list(obj)
    if isinstance(obj, np.ndarray):
        return [plain(x) for x in obj.tolist()]
    if isinstance(obj, (list, tuple)) or type(obj).__name__ == 'array':
        return [plain(x) for x in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if hasattr(obj, '__dataclass_fields__'):  # rosbags message
        import dataclasses

        return {
            f.name: plain(getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if not f.name.startswith('_') and not f.name.isupper()
        }  # constants are UPPER_CASE
    if hasattr(obj, 'get_fields_and_field_types'):  # rclpy message
        return {k: plain(getattr(obj, k)) for k in obj.get_fields_and_field_types()}
    if hasattr(type(obj), '__slots__'):  # mcap_ros2 (Foxglove's decoder) message
        return {k: plain(getattr(obj, k)) for k in type(obj).__slots__}
    raise TypeError(f'cannot flatten {type(obj)}')


def close_enough(a, b, path='') -> list:
    """Differences between two plain structures (floats compared exactly but NaN == NaN)."""
    out = []
    if isinstance(a, dict) and isinstance(b, dict):
        for k in set(a) | set(b):
            out += close_enough(a.get(k), b.get(k), f'{path}.{k}')
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f'{path}: length {len(a)} != {len(b)}']
        for i, (x, y) in enumerate(zip(a, b)):
            out += close_enough(x, y, f'{path}[{i}]')
    elif isinstance(a, float) and isinstance(b, float):
        if not (a == b or (math.isnan(a) and math.isnan(b))):
            out.append(f'{path}: {a!r} != {b!r}')
    elif a != b:
        out.append(f'{path}: {a!r} != {b!r}')
    return out


def dir_size(path) -> int:
    return sum(f.stat().st_size for f in Path(path).iterdir() if f.is_file())


def run_cli(*args, env=None, cwd=None, timeout=120) -> subprocess.CompletedProcess:
    """``python -m vtol_tracking.bag.cli ...`` (the same register() the main CLI uses)."""
    return subprocess.run(
        [sys.executable, '-m', 'vtol_tracking.bag.cli', *args],
        capture_output=True,
        text=True,
        env=env or dict(os.environ),
        cwd=cwd,
        timeout=timeout,
    )


def run_cli_here(capsys, *args) -> subprocess.CompletedProcess:
    """What :func:`run_cli` gives, from ``vtol_tracking.bag.cli.main`` in this process (no
    interpreter start and imports per call); ``capsys`` is pytest's fixture."""
    from vtol_tracking.bag.cli import main

    capsys.readouterr()  # what the test printed before is not the command's
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:  # argparse: usage errors
        code = exc.code if isinstance(exc.code, int) else 2
    out = capsys.readouterr()
    return subprocess.CompletedProcess(list(args), code, out.out, out.err)


def stop(proc: Proc, sig=signal.SIGINT, timeout: float = 30.0) -> int:
    proc.signal(sig)
    return proc.wait(timeout)
