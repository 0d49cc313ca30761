"""One source of truth for a node's health: ``<node>/status`` and ``/diagnostics`` from one build.

A node describes its health as :class:`Task` s (name, level, message, key/values), built by one
function. :class:`StatusPublisher` publishes them

* on ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) in the diagnostic_updater convention:
  one DiagnosticStatus per task named ``<node>: <task>`` (``<node>`` = the node's fully
  qualified name without the leading slash, so ``uav1/controller: mode``), ``hardware_id`` set,
  level OK / WARN / ERROR / STALE with the reason in the message, every ``diagnostics_period``
  (1 s by default) - what rqt_robot_monitor and the diagnostic aggregator read;
* on the node's relative ``<node>/status`` topic (bags, the launcher's monitor, the tests) as
  one DiagnosticStatus: the worst level, the non-OK messages joined, every task's values
  merged, every ``status_period``.

No rclpy import at module level: :func:`summary` and the levels are plain Python.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import topics

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


@dataclass
class Task:
    """One diagnostic task: level (OK/WARN/ERROR/STALE), message (the reason), values."""

    name: str
    level: int = OK
    message: str = ''
    values: dict = field(default_factory=dict)


def worst_of(tasks) -> Task:
    """The one status of ``<node>/status``: worst level, non-OK messages, merged values."""
    level = max((t.level for t in tasks), default=OK)
    msgs = [t.message for t in tasks if t.level != OK and t.message]
    if not msgs:
        msgs = [t.message for t in tasks[:1] if t.message]
    values = {}
    for t in tasks:
        values.update(t.values)
    return Task('summary', level, '; '.join(msgs), values)


def _format(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, float):
        return f'{v:.6g}'
    return 'none' if v is None else str(v)


class StatusPublisher:
    """Publishes a node's tasks to its status topic and to /diagnostics (see the module).

    node : the rclpy node; topic : its :class:`~vtol_tracking.ros.topics.Topic` status entry;
    build : ``() -> list[Task]``; hardware_id : e.g. the vehicle's namespace; periods in s of
    the steady clock (statuses keep coming when sim time stands still); stamp_ns : ``() -> int``,
    the header stamp in ns (default: the node's clock; the simulator, which owns the clock and
    does not listen to it, gives its sim time so its status is stamped like every other topic).
    """

    def __init__(
        self,
        node,
        topic: topics.Topic,
        build,
        hardware_id: str = 'vtol_tracking',
        status_period: float = 0.5,
        diagnostics_period: float = 1.0,
        stamp_ns=None,
    ):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.clock import Clock, ClockType

        self.node = node
        self.build = build
        self.stamp_ns = stamp_ns  # () -> ns of the header stamp; None: the node's clock
        self.hardware_id = hardware_id
        self.name = node.get_fully_qualified_name().lstrip('/')
        self.p_status = node.create_publisher(DiagnosticArray, topic.name, topic.qos.profile())
        self.p_diag = node.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, topics.DIAGNOSTICS.qos.profile()
        )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timers = [
            node.create_timer(status_period, self.publish_status, clock=steady),
            node.create_timer(diagnostics_period, self.publish_diagnostics, clock=steady),
        ]
        self.last_tasks: list = []

    def _status(self, name: str, task: Task):
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        st = DiagnosticStatus(name=name, hardware_id=self.hardware_id, message=task.message)
        st.level = bytes([task.level])
        st.values = [KeyValue(key=str(k), value=_format(v)) for k, v in task.values.items()]
        return st

    def _array(self, statuses):
        from diagnostic_msgs.msg import DiagnosticArray

        arr = DiagnosticArray(status=statuses)
        if self.stamp_ns is None:
            arr.header.stamp = self.node.get_clock().now().to_msg()
        else:
            arr.header.stamp.sec, arr.header.stamp.nanosec = divmod(int(self.stamp_ns()), 10**9)
        return arr

    def publish_status(self) -> None:
        """The merged status on ``<node>/status``."""
        tasks = self.last_tasks = self.build()
        self.p_status.publish(self._array([self._status(self.name, worst_of(tasks))]))

    def publish_diagnostics(self) -> None:
        """One status per task on /diagnostics."""
        tasks = self.build()
        self.p_diag.publish(
            self._array([self._status(f'{self.name}: {t.name}', t) for t in tasks])
        )

    def publish_both(self) -> None:
        """Both at once (a final report before shutdown)."""
        self.publish_status()
        self.publish_diagnostics()

    def destroy(self) -> None:
        for t in self.timers:
            self.node.destroy_timer(t)
        self.node.destroy_publisher(self.p_status)
        self.node.destroy_publisher(self.p_diag)
