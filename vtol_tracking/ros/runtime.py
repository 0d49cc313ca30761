"""Process lifetime of a node: init, executor choice, spin, clean shutdown (like ros2/demos).

* Ctrl-C (SIGINT) and SIGTERM end the spin loop through a flag set by a Python signal handler
  (rclpy's own handlers are not installed): no exception is raised inside a callback, so no
  traceback; the node's ``finish()`` runs (the controller publishes its final safe command
  there) and the process exits 0. A context shut down from elsewhere
  (ExternalShutdownException) also exits 0.
* A :class:`~vtol_tracking.errors.ParameterError` while the node sets up is printed as one line
  naming the parameter, and the process exits 2.
* The executor is a parameter (``executor``): ``events`` = rclpy.experimental.EventsExecutor
  (callbacks dispatched from C++; several times less overhead per message) or ``single`` =
  SingleThreadedExecutor. Both are driven by ``spin_once(timeout)`` so the loop can notice
  signals and the node's own ``done`` flag.
* ``realtime_priority`` (controller, bridges): once the executor holds the node, every thread
  of the process runs SCHED_FIFO at that priority (:func:`set_realtime_priority`); refused, the
  node warns once and runs on the normal scheduler.
* ``cpu_affinity`` (controller, bridges): at the same moment every thread is pinned to those
  CPUs (:func:`set_cpu_affinity`); a CPU the process may not use: one warning, unpinned.

Two kinds of node:

* :class:`RuntimeNode` (trajectory generator, simulator, recorder): ``setup()`` declares its
  parameters and starts it.
* :class:`ManagedNode` (the controller: a node that actuates a vehicle): a ROS 2 lifecycle
  node. ``configure()`` reads parameters and creates its interfaces, ``activate()`` arms it,
  ``deactivate()`` disarms it, ``cleanup()`` drops what configure made. With the ``autostart``
  parameter true, :func:`run` configures and activates it at once (a configure failure exits
  2); otherwise it waits, unconfigured, for ``ros2 lifecycle set <node> configure`` etc.
"""

from __future__ import annotations

import os
import signal
import sys
import time
import traceback

from rclpy.node import Node

from ..config import parse_cpu_list
from ..errors import ParameterError
from ..exit_codes import EXIT_BAD_PARAMETER, EXIT_ERROR, EXIT_OK


class RuntimeNode(Node):
    """Base of the package's plain nodes: named ``NODE_NAME``, with the attributes :func:`run`
    reads.

    Subclasses declare parameters in ``setup()`` (called by run(), so a ParameterError exits 2)
    and may define ``finish()`` (called once before the node is destroyed).
    """

    NODE_NAME = ''

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.done = False  # run() stops spinning once True
        self.exit_code = EXIT_OK
        self.executor_kind = 'events'  # setup() sets it from the ``executor`` parameter

    def start(self) -> None:
        self.setup()


class Throttle:
    """True at most once per ``period`` seconds of ``clock`` (monotonic by default): the guard of
    a warning on a per-message path.

    rclpy's ``throttle_duration_sec`` decides only after it has looked up the caller's source
    line, about 1 ms of CPU per call on a slow core: a bad message at 500 Hz would cost half a
    core in suppressed warnings. This decides first, for a few hundred nanoseconds.
    """

    __slots__ = ('period', '_clock', '_next')

    def __init__(self, period: float, clock=time.monotonic):
        self.period = float(period)
        self._clock = clock
        self._next = float('-inf')

    def __call__(self) -> bool:
        now = self._clock()
        if now < self._next:
            return False
        self._next = now + self.period
        return True


def _thread_ids(pid: int | None) -> list:
    """The thread ids of process ``pid`` (default: this one), from /proc."""
    try:
        return sorted(int(t) for t in os.listdir(f'/proc/{pid or os.getpid()}/task'))
    except OSError:
        return [pid or 0]  # no /proc: the calling thread only


def set_realtime_priority(priority: int, pid: int | None = None) -> str | None:
    """SCHED_FIFO at ``priority`` (1-99) for every thread of process ``pid`` (default: this
    one), as ``chrt -a -f -p`` sets it; threads started later inherit it from their creator.

    Returns None when done, or why not, in words: no privilege (neither CAP_SYS_NICE nor an
    rtprio limit of at least ``priority``), or no SCHED_FIFO on this system. 0 changes nothing.
    """
    if priority <= 0:
        return None
    if not hasattr(os, 'sched_setscheduler'):
        return 'this system has no SCHED_FIFO (Linux only)'
    tids = _thread_ids(pid)
    param = os.sched_param(priority)
    moved = []
    for tid in tids:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            moved.append(tid)
        except ProcessLookupError:  # a thread that has ended
            continue
        except OSError as exc:
            for t in moved:  # all or none: back to the normal scheduler
                try:
                    os.sched_setscheduler(t, os.SCHED_OTHER, os.sched_param(0))
                except OSError:
                    pass
            return (
                f'SCHED_FIFO {priority} refused ({exc.strerror}): allow it with CAP_SYS_NICE or '
                f'an rtprio limit >= {priority} (`ulimit -r`, /etc/security/limits.conf)'
            )
    return None


def set_cpu_affinity(cpus, pid: int | None = None) -> str | None:
    """Pin every thread of process ``pid`` (default: this one) to ``cpus`` (ints), as
    ``taskset -a -c -p`` does; threads started later inherit the mask from their creator.

    Returns None when done (or for no CPUs), or why not, in words: a CPU this process may not
    use (absent, or outside its cpuset), or no affinity call on this system. All or none: every
    thread keeps its mask then.
    """
    cpus = set(cpus)
    if not cpus:
        return None
    if not hasattr(os, 'sched_setaffinity'):
        return 'this system cannot pin threads (Linux only)'
    tids = _thread_ids(pid)
    before = {}
    why = None
    for tid in tids:
        try:
            before[tid] = os.sched_getaffinity(tid)
            os.sched_setaffinity(tid, cpus)
            got = os.sched_getaffinity(tid)  # the kernel drops CPUs outside the cpuset
        except ProcessLookupError:  # a thread that has ended
            before.pop(tid, None)
            continue
        except (OSError, ValueError, OverflowError):  # EINVAL, or no CPU number at all
            got = set()
        if got != cpus:
            missing = ', '.join(str(c) for c in sorted(cpus - got))
            why = f'CPU {missing} not available to this process'
            break
    if why is not None:
        for tid, mask in before.items():
            try:
                os.sched_setaffinity(tid, mask)
            except OSError:
                pass
    return why


def _report(node, why: str | None, done: str, what: str, instead: str) -> None:
    """Log once what a scheduling parameter did: ``done``, or ``what: why; instead``."""
    if why:
        node.get_logger().warning(f'{what}: {why}; {instead}')
    else:
        node.get_logger().info(done)


def _lifecycle_base():
    from rclpy.lifecycle import LifecycleNode

    return LifecycleNode


class ManagedNode(_lifecycle_base()):
    """Base of the lifecycle nodes (see the module docstring).

    Subclasses implement ``configure()`` (raise ParameterError on a bad parameter),
    ``activate()``, ``deactivate()``, ``cleanup()`` and ``finish()``; :meth:`process_parameters`
    returns the values of ``executor`` and ``autostart``, declared before configure.
    """

    NODE_NAME = ''

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.done = False
        self.exit_code = EXIT_OK
        self.configure_error: ParameterError | None = None
        self.executor_kind, self.autostart = self.process_parameters()
        self.realtime_priority = int(getattr(self, 'values', {}).get('realtime_priority', 0))
        try:
            self.cpu_affinity = parse_cpu_list(getattr(self, 'values', {}).get('cpu_affinity', ''))
        except ValueError as exc:
            raise ParameterError('cpu_affinity', str(exc).partition(': ')[2]) from None

    def process_parameters(self) -> tuple:
        """(executor kind, autostart), declared at construction (before configure)."""
        return 'events', True

    # --- lifecycle callbacks -------------------------------------------------------------------
    def on_configure(self, state):
        from rclpy.lifecycle import TransitionCallbackReturn

        self.configure_error = None
        try:
            self.configure()
        except (ParameterError, ValueError, FileNotFoundError) as exc:
            self.configure_error = (
                exc if isinstance(exc, ParameterError) else ParameterError('configure', str(exc))
            )
            self.get_logger().error(f'configure failed: {exc}')
            self._safe_cleanup()
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:  # a bug: report it whole, leave the node unconfigured
            self.configure_error = exc
            self.get_logger().error('configure failed:\n' + traceback.format_exc())
            self._safe_cleanup()
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        from rclpy.lifecycle import TransitionCallbackReturn

        self.activate()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state):
        from rclpy.lifecycle import TransitionCallbackReturn

        self.deactivate()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state):
        from rclpy.lifecycle import TransitionCallbackReturn

        self._safe_cleanup()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        from rclpy.lifecycle import TransitionCallbackReturn

        self.finish()
        self._safe_cleanup()
        self.done = True
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        from rclpy.lifecycle import TransitionCallbackReturn

        self.get_logger().error('lifecycle error: cleaning up')
        self._safe_cleanup()
        return TransitionCallbackReturn.SUCCESS

    def _safe_cleanup(self) -> None:
        try:
            self.cleanup()
        except Exception:  # noqa: BLE001 - a half-configured node still cleans up the rest
            self.get_logger().error('cleanup failed:\n' + traceback.format_exc())

    @property
    def lifecycle_state(self) -> str:
        """'unconfigured', 'inactive', 'active', 'finalized', ..."""
        return self._state_machine.current_state[1]

    def start(self) -> None:
        if not self.autostart:
            name = self.get_fully_qualified_name()
            self.get_logger().info(
                f'autostart is false: waiting for `ros2 lifecycle set {name} configure`, '
                'then activate'
            )
            return
        self.trigger_configure()
        if self.configure_error is not None:
            raise self.configure_error
        self.trigger_activate()

    # subclasses
    def configure(self) -> None:
        raise NotImplementedError

    def activate(self) -> None:
        pass

    def deactivate(self) -> None:
        pass

    def cleanup(self) -> None:
        pass

    def finish(self) -> None:
        pass


def make_executor(kind: str, context=None):
    """'events' -> EventsExecutor, 'single' -> SingleThreadedExecutor."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == 'single':
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor must be 'events' or 'single', got {kind!r}")


class _Stop:
    def __init__(self):
        self.signal = None

    def __call__(self, signum, _frame):
        self.signal = signum


def run(node_cls, args=None, name: str | None = None) -> int:
    """Create ``node_cls()``, start it, spin until a signal or ``node.done``; return the exit code.

    The node class may define ``done`` (bool), ``exit_code`` (int), ``executor_kind`` (str) and
    ``finish()`` (called once before the node is destroyed).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    label = name or getattr(node_cls, 'NODE_NAME', node_cls.__name__)
    stop = _Stop()
    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    rc = EXIT_OK
    node = executor = None
    try:
        try:
            rclpy.init(
                args=sys.argv if args is None else args,
                signal_handler_options=SignalHandlerOptions.NO,
            )
        except Exception as exc:  # rcl refuses the arguments: a malformed --params-file
            msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else repr(exc)
            print(
                f'[{label}] error: the ROS arguments or the params file cannot be parsed: {msg}',
                file=sys.stderr,
                flush=True,
            )
            return EXIT_BAD_PARAMETER
        try:
            node = node_cls()
            node.start()
        except (ParameterError, ValueError, FileNotFoundError) as exc:
            print(f'[{label}] error: {exc}', file=sys.stderr, flush=True)
            rc = EXIT_BAD_PARAMETER
            return rc
        kind = getattr(node, 'executor_kind', 'events')
        executor = make_executor(kind)
        executor.add_node(node)
        priority = int(getattr(node, 'realtime_priority', 0))
        if priority:  # now: DDS's and the executor's threads exist
            _report(
                node,
                set_realtime_priority(priority),
                f'realtime_priority: every thread at SCHED_FIFO {priority}',
                f'realtime_priority {priority}',
                'running at normal priority',
            )
        cpus = tuple(getattr(node, 'cpu_affinity', ()))
        if cpus:  # likewise: the threads that exist now, and those they start later
            listed = ','.join(str(c) for c in cpus)
            _report(
                node,
                set_cpu_affinity(cpus),
                f'cpu_affinity: every thread on CPU {listed}',
                f'cpu_affinity {listed}',
                'running unpinned',
            )
        ok = rclpy.ok
        if kind == 'events':
            # stay in the C++ event loop for up to 0.1 s per call (a future that never
            # completes): no return to Python per message; signals and node.done are seen
            # within 0.1 s
            from rclpy.task import Future

            never = Future()
            spin = executor.spin_until_future_complete
            while stop.signal is None and not getattr(node, 'done', False) and ok():
                spin(never, timeout_sec=0.1)
        else:
            spin_once = executor.spin_once
            while stop.signal is None and not getattr(node, 'done', False) and ok():
                spin_once(timeout_sec=0.1)
        rc = int(getattr(node, 'exit_code', EXIT_OK))
    except (KeyboardInterrupt, ExternalShutdownException):
        rc = EXIT_OK
    except Exception:  # a bug: show it, exit non-zero
        traceback.print_exc()
        rc = EXIT_ERROR
    finally:
        if node is not None:
            try:
                hook = getattr(node, 'finish', None)
                if hook is not None:
                    hook()
            except Exception:
                traceback.print_exc()
        # rclpy 7.1's EventsExecutor can deadlock in teardown; the node's work is done and
        # flushed by now, so a watchdog ends the process with its exit code if teardown hangs
        watchdog = _exit_watchdog(rc, TEARDOWN_TIMEOUT_S)
        if executor is not None:
            try:
                executor.shutdown(timeout_sec=1.0)
            except Exception:
                pass
        if node is not None:
            try:
                node.destroy_node()
            except Exception:
                pass
        try:
            rclpy.try_shutdown()
        except Exception:
            pass
        watchdog.cancel()
        for s, h in old.items():
            signal.signal(s, h)
    return rc


#: Longest wait for executor/node/context teardown before the process is ended anyway (s).
TEARDOWN_TIMEOUT_S = 3.0


def _exit_watchdog(rc: int, seconds: float):
    import os
    import threading

    def force_exit():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)

    timer = threading.Timer(seconds, force_exit)
    timer.daemon = True
    timer.start()
    return timer
