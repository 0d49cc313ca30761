"""Start node processes by forking one interpreter that has already imported the nodes.

Before a node process does anything it spends about a second of CPU on a 2 GHz class core
importing Python, numpy, rclpy, the message types and this package. A fork server pays that
once: it imports them, then forks one child per node. Each child is set up as
:func:`~vtol_tracking.launcher.processes.start_node`'s exec'd process is (its own session,
SIGTERM when its parent dies, stdin from /dev/null, stdout and stderr to the node's log, the
given environment, argv and working directory) and runs the node module's ``main()``. The
children are separate processes with their own DDS participants, exactly as before.

It is used when the environment says ``VTOL_TRACKING_SPAWN=fork`` (the test suite sets it: it
starts about 140 node processes). The default is ``exec``, what ``ros2 run`` does. A
request still goes to exec when

* the node is an installed console script (``executable``), or its module is not one of
  :data:`PRELOADED`;
* :data:`MAX_SERVERS` servers run already: there is one per start-up environment, what the
  interpreter and the dynamic loader only read when a process starts (``PYTHON*``, ``LD_*``,
  thread-pool sizes, ``RMW_IMPLEMENTATION``; the bridges' vehicles carry their vendored
  messages' paths in it);
* the server could not start.

Protocol: one JSON line per request on the server's stdin (``{"id", "module", "argv", "env",
"cwd", "log"}``); on its stdout one JSON line per answer (``{"id", "pid"}`` or
``{"id", "error"}``) and per exit of a child (``{"exit": pid, "rc": returncode}``, negative
for a signal, as :class:`subprocess.Popen`). When its stdin closes (the client exited), the
server sends SIGTERM to the children still running and exits.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import threading
import time

#: The environment variable that selects how nodes start: 'exec' (default) or 'fork'.
SPAWN_ENV = 'VTOL_TRACKING_SPAWN'
SPAWN_MODES = ('exec', 'fork')
#: The modules the server imports and runs the ``main()`` of: the nodes, and the bag tests'
#: load generator. The bridges and the simulated autopilot need the vendored messages' paths
#: at start-up: they are always exec'd.
PRELOADED = (
    'vtol_tracking.nodes.trajectory_generator',
    'vtol_tracking.nodes.controller',
    'vtol_tracking.nodes.simulator',
    'vtol_tracking.nodes.recorder',
    'vtol_tracking.bag.loadgen',
)
#: Variables read only when a process starts (interpreter, loader, thread pools, rmw choice).
_STARTUP_PREFIXES = ('PYTHON', 'LD_', 'OPENBLAS_', 'OMP_', 'MKL_', 'GLIBC_', 'MALLOC_')
_STARTUP_NAMES = ('RMW_IMPLEMENTATION',)
#: Per-process, not read at start-up by anything the server imported.
_STARTUP_EXEMPT = ('PYTHONUNBUFFERED',)
#: Longest wait for the server to import the nodes, or to answer a request (s).
READY_TIMEOUT_S = 120.0


def spawn_mode(env) -> str:
    """'exec' or 'fork', from ``env[SPAWN_ENV]`` (unset: 'exec')."""
    mode = (env.get(SPAWN_ENV) or 'exec').strip().lower()
    if mode not in SPAWN_MODES:
        raise ValueError(f'{SPAWN_ENV}={mode!r}: set it to one of {SPAWN_MODES} (or unset it)')
    return mode


def startup_environment(env) -> dict:
    """The part of ``env`` that a process reads only when it starts."""
    return {
        k: v
        for k, v in env.items()
        if (k.startswith(_STARTUP_PREFIXES) or k in _STARTUP_NAMES) and k not in _STARTUP_EXEMPT
    }


# --- client -----------------------------------------------------------------------------------
class ForkedProcess:
    """A forked node process: the part of :class:`subprocess.Popen` the launcher uses."""

    def __init__(self, server: ForkServer, pid: int, args: list):
        self._server = server
        self.pid = pid
        self.args = args
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            self.returncode = self._server.returncode(self.pid, 0.0)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            rc = self._server.returncode(self.pid, timeout)
            if rc is None:
                raise subprocess.TimeoutExpired(self.args, timeout)
            self.returncode = rc
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:  # as Popen: never signal a pid that may have been reused
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class ForkServer:
    """The client side: starts the server process and asks it for children."""

    def __init__(self, env: dict):
        senv = dict(env)
        senv.setdefault('PYTHONUNBUFFERED', '1')
        # what vtol_tracking.nodes sets in every node process (before numpy starts its pool)
        senv.setdefault('OPENBLAS_NUM_THREADS', '1')
        safe = ['-P'] if sys.version_info >= (3, 11) else []
        self._proc = subprocess.Popen(
            [sys.executable, *safe, '-c', _SERVE],
            env=senv,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            # no PDEATHSIG: it fires when the *thread* that started the server ends. The server
            # sees its stdin close when this process ends, however it ends, and stops then.
            start_new_session=True,
        )
        self._lock = threading.Lock()
        self._buf = b''
        self._next_id = 0
        self._answers: dict = {}
        self._started: set = set()
        self._exits: dict = {}
        with self._lock:
            self._read_until(lambda: 'ready' in self._answers, READY_TIMEOUT_S)
        ready = self._answers.get('ready')
        if ready is None or 'threads' in ready:  # not ready, or it refused to fork
            self.close()
            raise RuntimeError(f'the fork server did not get ready ({ready})')

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    def spawn(self, module: str, argv: list, env: dict, cwd: str, log_path) -> ForkedProcess:
        """Fork ``python -m module *argv`` (a :data:`PRELOADED` module) in ``cwd``, with ``env``,
        its output to ``log_path``."""
        req = {'module': module, 'argv': argv, 'env': dict(env), 'cwd': cwd}
        req['log'] = str(log_path)
        with self._lock:
            self._next_id += 1
            rid = req['id'] = self._next_id
            self._proc.stdin.write(json.dumps(req).encode() + b'\n')
            self._proc.stdin.flush()
            self._read_until(lambda: rid in self._answers, READY_TIMEOUT_S)
            ans = self._answers.pop(rid, {'error': 'no answer'})
        if 'error' in ans:
            raise RuntimeError(f'the fork server could not start {module}: {ans["error"]}')
        return ForkedProcess(self, ans['pid'], argv)

    def returncode(self, pid: int, timeout: float | None) -> int | None:
        """The child's return code, waiting up to ``timeout`` s (None: for ever); None if it
        still runs."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            with self._lock:
                # short slices: other threads may be waiting for their own children
                left = 0.05 if deadline is None else min(0.05, deadline - time.monotonic())
                self._read_until(lambda: pid in self._exits, max(0.0, left))
                if pid in self._exits or (deadline is not None and time.monotonic() >= deadline):
                    return self._exits.get(pid)

    def _read_until(self, done, timeout: float) -> None:
        """Read the server's lines until ``done()`` or ``timeout`` s (called with the lock)."""
        out = self._proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        while not done():
            r, _, _ = select.select([out], [], [], max(0.0, deadline - time.monotonic()))
            if not r:
                return
            data = os.read(out, 65536)
            if not data:  # the server is gone, and its children got SIGTERM (pdeathsig)
                for pid in self._started - set(self._exits):
                    self._exits[pid] = -signal.SIGTERM
                return
            self._buf += data
            *lines, self._buf = self._buf.split(b'\n')
            for line in lines:
                msg = json.loads(line)
                if 'exit' in msg:
                    self._exits[msg['exit']] = msg['rc']
                elif 'ready' in msg:
                    self._answers['ready'] = msg
                else:
                    self._answers[msg['id']] = msg
                    if 'pid' in msg:  # a reused pid: the exit on record is its predecessor's
                        self._started.add(msg['pid'])
                        self._exits.pop(msg['pid'], None)

    def close(self) -> None:
        """Close the server's stdin: it stops the children still running and exits."""
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()


#: One server per start-up environment (the bridges' vehicles have their own), at most this
#: many; a request beyond them is exec'd.
MAX_SERVERS = 4
_servers: dict = {}
_servers_lock = threading.Lock()


def spawn(module: str, args: list, env: dict, log_path, cwd=None) -> ForkedProcess | None:
    """Fork ``python -m module *args`` from the server of ``env``'s start-up environment when
    ``env`` asks for it and it can (``cwd``: default this process's); None: exec it."""
    if module not in PRELOADED or spawn_mode(env) != 'fork':
        return None
    key = tuple(sorted(startup_environment(env).items()))
    with _servers_lock:
        server = _servers.get(key)
        if server is not None and not server.alive:
            del _servers[key]
            server = None
        if server is None:
            if len(_servers) >= MAX_SERVERS:
                return None
            try:
                server = _servers[key] = ForkServer(env)
            except (OSError, RuntimeError):
                return None
            import atexit

            atexit.register(server.close)
    try:
        return server.spawn(module, args, env, str(cwd or os.getcwd()), log_path)
    except (OSError, RuntimeError, ValueError):
        return None


# --- server -----------------------------------------------------------------------------------
def _preload() -> int:
    """Import the nodes, rclpy and the message type support; return the number of threads
    that may run at a fork (this one, and LTTng-UST's listeners when its fork hooks are set)."""
    import importlib

    import vtol_tracking.nodes  # noqa: F401  (one OpenBLAS thread: before numpy)

    before = _threads()
    import rclpy.impl.implementation_singleton  # noqa: F401  (loads rcl, rmw, Fast DDS)

    # ros2_tracing's LTTng-UST starts its listener threads when it is loaded; its fork hooks
    # hold its locks across the fork and restart the listeners in the child
    lttng = _threads() - before
    if lttng and not _lttng_fork_hooks():
        return before
    for module in PRELOADED:
        importlib.import_module(module)
    import rclpy.executors  # noqa: F401
    import rclpy.experimental  # noqa: F401
    import rclpy.task  # noqa: F401

    from ..ros.topics import TOPICS

    for topic in TOPICS:  # the C type support too: loading it is part of every node's start
        try:
            topic.msg_class().__class__.__import_type_support__()
        except ImportError:  # the vendored messages: their nodes are exec'd
            pass
    return before + lttng


def _lttng_fork_hooks() -> bool:
    """Register LTTng-UST's own fork hooks (what its liblttng-ust-fork.so wrapper calls)."""
    import ctypes

    with open('/proc/self/maps') as fh:
        paths = {line.split()[-1] for line in fh if 'liblttng-ust' in line}
    for path in sorted(paths):
        lib = ctypes.CDLL(path)
        try:
            before, parent, child = (
                lib.ust_before_fork,
                lib.ust_after_fork_parent,
                lib.ust_after_fork_child,
            )
        except AttributeError:
            continue
        sigset = ctypes.create_string_buffer(128)  # sigset_t: the signals blocked meanwhile
        os.register_at_fork(
            before=lambda: before(sigset),
            after_in_parent=lambda: parent(sigset),
            after_in_child=lambda: child(sigset),
        )
        return True
    return False


def _threads() -> int:
    try:
        return len(os.listdir('/proc/self/task'))
    except OSError:
        return threading.active_count()


def _child(req: dict, close: list, server: int) -> None:
    """In the forked child of ``server`` (its pid): become the node process that
    ``start_node`` would exec; never returns."""
    import importlib
    import io
    import traceback

    code = 1
    try:
        for fd in close:
            os.close(fd)
        os.setsid()
        from .processes import _pdeathsig

        _pdeathsig()
        if os.getppid() != server:  # the server died before PDEATHSIG was set
            os._exit(1)
        null = os.open(os.devnull, os.O_RDONLY)
        log = os.open(req['log'], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(null, 0)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(null)
        os.close(log)
        os.chdir(req['cwd'])
        os.environ.clear()
        os.environ.update(req['env'])

        def stream(fd):
            raw = io.FileIO(fd, 'w', closefd=False)
            return io.TextIOWrapper(raw, errors='backslashreplace', write_through=True)

        sys.stdout, sys.stderr = stream(1), stream(2)
        sys.stdin = open(0, closefd=False)  # noqa: SIM115
        module = importlib.import_module(req['module'])
        sys.argv = [module.__file__, *req['argv']]  # as python -m sets it
        main = module.main
        try:
            code = main()
        except SystemExit as exc:
            code = exc.code
        code = 0 if code is None else code if isinstance(code, int) else 1
    except KeyboardInterrupt:  # before the node took SIGINT over: die of it, as python does
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
    except BaseException:
        traceback.print_exc()
        code = 1
    finally:
        try:
            import atexit

            atexit._run_exitfuncs()
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def serve() -> int:
    allowed = _preload()
    if _threads() != allowed or threading.active_count() != 1:
        # another thread could hold a lock at the fork, held for ever in the child: refuse
        os.write(1, json.dumps({'ready': os.getpid(), 'threads': _threads()}).encode() + b'\n')
        return 1
    reqs = os.fdopen(0, 'rb', buffering=0)
    out = 1

    def send(msg):
        os.write(out, json.dumps(msg).encode() + b'\n')

    server = os.getpid()
    send({'ready': server})
    children: dict = {}  # pidfd -> pid
    buf = b''
    while True:
        ready, _, _ = select.select([0, *children], [], [])
        for fd in ready:
            if fd != 0:
                pid = children.pop(fd)
                os.close(fd)
                _, status = os.waitpid(pid, 0)
                send({'exit': pid, 'rc': os.waitstatus_to_exitcode(status)})
                continue
            data = reqs.read(65536)
            if not data:  # the client is gone
                for pid in children.values():
                    try:
                        os.kill(pid, signal.SIGTERM)
                    except ProcessLookupError:
                        pass
                return 0
            buf += data
            *lines, buf = buf.split(b'\n')
            for line in filter(None, lines):
                req = json.loads(line)
                try:
                    pid = os.fork()
                except OSError as exc:
                    send({'id': req['id'], 'error': str(exc)})
                    continue
                if pid == 0:
                    _child(req, list(children), server)
                children[os.pidfd_open(pid)] = pid
                send({'id': req['id'], 'pid': pid})


#: The server's entry (-c: this module is imported by the launcher package, so -m would warn).
_SERVE = 'import sys; from vtol_tracking.launcher.forkserver import serve; sys.exit(serve())'
