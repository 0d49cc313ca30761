"""recorder: write a run's topics to a rosbag2 bag (MCAP storage) - ``ros2 bag record`` in-package.

    ros2 run vtol_tracking recorder --ros-args -p scenario:=paper [-p profile:=compact]
    python -m vtol_tracking.nodes.recorder --ros-args -r __ns:=/uav1 -p output:=bags/uav1

This node only wires ROS to :mod:`vtol_tracking.bag.record`, which holds the configuration,
the default bag name, the rate limits, the write path and the status values (tested without
DDS). What stays here: raw subscriptions (the callback gets the CDR bytes; nothing is
deserialized), graph discovery, QoS adaptation, the poll, and the status publisher. The
parameters are declared through :mod:`vtol_tracking.ros.params` (node kind ``recorder``).

Topics (parameter ``topics``, default :data:`vtol_tracking.bag.contract.CONTRACT`, relative
names so namespaces work; ``name:pkg/msg/Type`` gives a type explicitly; ``extra_topics``
adds more; ``all_topics`` records everything discovered). A topic whose type is unknown is
subscribed once the graph shows a publisher, with that publisher's type.

QoS: when publishers are already known the subscription adapts to what they offer, as
``ros2 bag record`` does (reliable only if all offer reliable, transient local only if all
offer it). Sensor topics (pose, imu, /clock), which may come best effort or reliable, are
subscribed only once a publisher shows up, with what it offers. Other topics are subscribed at
once with the contract's kind (reference/path: reliable transient local; the rest reliable);
when publishers appear, a subscription that has received nothing yet, or that they cannot match
(e.g. a best-effort cmd/wrench), is re-created with what they offer. The bag stores each
publisher's *offered* profiles (as ``ros2 bag record`` does).

Timestamps (``timestamp_source``): ``receive`` = ROS time at reception (sim time under
``use_sim_time``) or ``header`` = the message's header stamp (``/clock``: its time; types
without a leading stamp fall back to receive time).

Rate limits (``profile``: full | compact, ``max_rates``: ["glob=Hz", ...]) keep the first
message of each 1/rate bucket of its header stamp (see :mod:`vtol_tracking.bag.record`).

Polling: every 0.25 s, and once more before the bag closes, the recorder takes whatever still
waits in its subscriptions' reader queues. rclpy's EventsExecutor takes only as many messages
as the middleware announced; when Fast DDS announces fewer than arrived, the surplus would
otherwise wait for the next message, and the last ones of a run would never be written.

Output: ``output`` or :func:`vtol_tracking.bag.record.default_bag_dir`,
``bags/<scenario>[_<namespace>]-<UTC YYYYmmddTHHMMSSZ>/``. SIGINT/SIGTERM close the
bag (summary, footer, metadata.yaml). After SIGKILL, ``vtol-tracking bag repair DIR``.
The recorder publishes ``recorder/status`` (diagnostic_msgs/DiagnosticArray: per-topic
``count:<topic>``, ``rate_limited:<topic>``, ``publishers:<topic>`` = publishers matched on the
recorder's side, 0 until its QoS is settled, ``polled:<topic>`` = messages taken by
the poll below, ``last_stamp:<topic>`` = the highest header stamp (ns) received,
``last_interval:<topic>`` = its distance to the stamp before (ns),
``pending_bytes``, ``late_messages``) every ``status_period`` s; it never records that
topic.
Start a run's publishers once ``publishers:`` is >= 1 for the topics that matter: DDS discovery
is not symmetric, and what a publisher sends before the recorder has matched it is lost.
"""

from __future__ import annotations

import importlib
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.record import (
    NODE_NAME,
    SKIP_ALWAYS,
    STATUS_TOPIC,
    Recording,
    TopicRequest,
    TopicState,
    config_from_parameters,
    custom_data,
)
from ..bag.write import jazzy_typestore, qos_from_rclpy
from ..ros import params, status, topics
from ..ros.runtime import RuntimeNode, run
from ..ros.topics import Qos


# --- QoS -----------------------------------------------------------------------------------------
def message_class(msgtype: str):
    """'geometry_msgs/msg/PoseStamped' -> the rclpy message class.

    The ImportError says what is missing.
    """
    pkg, sub, name = msgtype.split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.{sub}'), name)
    except (ImportError, AttributeError) as exc:
        raise ImportError(f'message type {msgtype} is not installed ({exc})') from None


def adapted_qos(offers, depth: int) -> QoSProfile | None:
    """The subscription ``ros2 bag record`` would make for these offered profiles (None: none)."""
    if not offers:
        return None
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def fallback_qos(kind: str, depth: int) -> QoSProfile:
    """Subscription QoS of a 'reliable' or 'latched' record kind before discovery ('sensor'
    topics wait for a publisher instead; see vtol_tracking.bag.contract)."""
    return Qos(reliable=True, depth=depth, transient_local=kind == 'latched').profile()


def _incompatible(sub_qos: QoSProfile, offers) -> bool:
    """A publisher offers less than the subscription requests (so DDS will not match them)."""
    return any(
        (
            sub_qos.reliability == ReliabilityPolicy.RELIABLE
            and o.reliability != ReliabilityPolicy.RELIABLE
        )
        or (
            sub_qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and o.durability != DurabilityPolicy.TRANSIENT_LOCAL
        )
        for o in offers
    )


def _same_qos(a: QoSProfile, b: QoSProfile) -> bool:
    return a.reliability == b.reliability and a.durability == b.durability


class Recorder(RuntimeNode):
    """The recording node (see the module docstring).

    Built by :func:`vtol_tracking.ros.runtime.run`.
    """

    NODE_NAME = NODE_NAME

    def __init__(self):
        super().__init__()
        self.recording: Recording | None = None

    # runtime.run() calls setup() after construction; errors here become exit code 2.
    def setup(self) -> None:
        self.cfg = config_from_parameters(params.declare(self, params.RECORDER))
        self.executor_kind = self.cfg.executor
        self.use_sim_time = bool(self.get_parameter('use_sim_time').value)
        clock = self.get_clock()
        # Receive time is ROS time: the system clock, or /clock under use_sim_time.
        self._now = (lambda: clock.now().nanoseconds) if self.use_sim_time else time.time_ns
        self.out = self.cfg.output_dir(namespace=self.get_namespace())
        self.recording = Recording(
            self.cfg,
            self.out,
            custom_data(self.cfg, self.use_sim_time, self.get_fully_qualified_name()),
            started_ns=self._now(),
        )
        self.topics = self.recording.topics  # by configured name
        self.pending: list[TopicRequest] = []  # type unknown: wait for the graph
        self._skipped: set[str] = set()  # all_topics: names not to try again
        self.status_name = self.resolve_topic_name(STATUS_TOPIC)
        for req in self.cfg.topics:
            if req.msgtype is None:
                self.pending.append(req)
            else:
                self._start(req, req.msgtype)
        # Housekeeping runs on the steady clock: under use_sim_time a paused /clock must not
        # stop chunk flushes, discovery or the status.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.cfg.discovery_period_s, self.discover, clock=steady)
        self.create_timer(min(0.25, self.cfg.flush_interval_s / 2), self._flush, clock=steady)
        ns = self.get_namespace().strip('/')
        self.status = status.StatusPublisher(
            self,
            topics.RECORDER_STATUS,
            self._tasks,
            hardware_id=ns or 'vtol_tracking',
            status_period=self.cfg.status_period_s,
        )
        self.get_logger().info(
            f'recording {len(self.topics)} topics ({len(self.pending)} waiting for a publisher'
            f'{", all topics" if self.cfg.all_topics else ""}) to {self.out} '
            f'[{self.cfg.timestamp_source} time, {self.cfg.writer.compression}]'
        )
        print(f'[recorder] bag: {self.out}', flush=True)

    # --- subscriptions ------------------------------------------------------------------------
    def _start(self, req: TopicRequest, msgtype: str) -> bool:
        """Subscribe to one topic; False if it is excluded or its type is not installed."""
        resolved = self.resolve_topic_name(req.name)
        if self.cfg.excluded(req.name, resolved) or resolved == self.status_name:
            return False
        try:
            msg_cls = message_class(msgtype)
        except ImportError as exc:
            self.get_logger().error(f'{resolved}: {exc}; not recorded')
            return False
        st = self.recording.add(req, msgtype, resolved)
        st.msg_cls = msg_cls
        offers = self._offers(st.resolved)
        if offers or st.kind != 'sensor':
            self._subscribe(st, offers)
        # else: subscribed at the first publisher's discovery, with what it offers (a best-effort
        # guess now would have to be re-made, losing what it got meanwhile)
        return True

    def _offers(self, resolved: str):
        try:
            return [i.qos_profile for i in self.get_publishers_info_by_topic(resolved)]
        except Exception:  # noqa: BLE001 - graph query failed: treat as no publishers yet
            return []

    def _subscribe(self, st: TopicState, offers) -> None:
        qos = adapted_qos(offers, self.cfg.queue_depth)
        st.adapted = qos is not None
        if qos is None:
            qos = fallback_qos(st.kind, self.cfg.queue_depth)
        if st.sub is not None:
            self.destroy_subscription(st.sub)
        st.qos = qos
        st.callback = self.recording.callback(st, self._now, self._connect)
        st.sub = self.create_subscription(st.msg_cls, st.request.name, st.callback, qos, raw=True)

    def _connect(self, st: TopicState):
        """Declare the topic in the bag at its first message, with the offers known by then."""
        infos = []
        try:
            infos = self.get_publishers_info_by_topic(st.resolved)
        except Exception:  # noqa: BLE001
            pass
        offered = [qos_from_rclpy(i.qos_profile) for i in infos] or [qos_from_rclpy(st.qos)]
        ts = jazzy_typestore()
        if st.msgtype in ts.fielddefs:
            ours = ts.hash_rihs01(st.msgtype)
            theirs = {str(i.topic_type_hash) for i in infos} - {'', 'None'}
            if theirs and theirs != {ours}:
                self.get_logger().warn(
                    f'{st.resolved}: publisher type hash {sorted(theirs)} differs from '
                    f'the Jazzy definition {ours}; recording with the Jazzy definition'
                )
        return self.recording.declare(st, offered)

    def discover(self) -> None:
        """Graph scan: subscribe to topics whose type became known; fix QoS mismatches."""
        if self.pending or self.cfg.all_topics:
            graph = dict(self.get_topic_names_and_types())
            still = []
            for req in self.pending:
                resolved = self.resolve_topic_name(req.name)
                types = graph.get(resolved)
                if types:
                    if len(types) > 1:
                        self.get_logger().warn(
                            f'{resolved} has several types {types}; recording {types[0]}'
                        )
                    self._start(req, types[0])
                else:
                    still.append(req)
            self.pending = still
            if self.cfg.all_topics:
                known = {st.resolved for st in self.topics.values()} | self._skipped
                for name, types in graph.items():
                    hidden = any(part.startswith('_') for part in name.split('/'))
                    if (
                        name in known
                        or name in SKIP_ALWAYS
                        or name == self.status_name
                        or hidden
                        or any(self.resolve_topic_name(r.name) == name for r in self.pending)
                    ):
                        continue
                    if not self._start(TopicRequest(name, types[0]), types[0]):
                        self._skipped.add(name)  # excluded or not installed: do not retry
        for st in self.topics.values():
            if st.adapted:
                continue
            offers = self._offers(st.resolved)
            if not offers:
                continue
            if st.sub is None:
                self._subscribe(st, offers)
            elif _incompatible(st.qos, offers):
                # DDS will never match these: take what they offer (nothing was received from
                # them).
                self.get_logger().warn(
                    f'{st.resolved}: publishers offer '
                    f'{[(o.reliability.name, o.durability.name) for o in offers]}, '
                    'incompatible with the subscription; re-subscribing to match them'
                )
                self._subscribe(st, offers)
            elif (
                st.count == 0 and st.skipped == 0 and not _same_qos(st.qos, adapted_qos(offers, 1))
            ):
                # Nothing received yet: take what they offer (best effort -> reliable), as
                # `ros2 bag record` would have, at no cost. A launcher waits for the new match.
                self._subscribe(st, offers)
            else:
                # Compatible and flowing: keep it. Re-subscribing to "upgrade" now would open a
                # gap or duplicate messages while the new endpoint matches.
                st.adapted = True

    # --- housekeeping ---------------------------------------------------------------------------
    def poll(self, limit: int = 100_000) -> int:
        """Take what waits in the subscriptions' reader queues beyond their executor events.

        rclpy's EventsExecutor takes as many messages as rmw reported; when Fast DDS reports
        fewer than arrived, the rest waits in the reader until the next message (for the last
        ones of a run: forever). Polling from the executor's own thread keeps each topic's order.
        """
        n = 0
        for st in self.topics.values():
            sub, cb = st.sub, st.callback
            if sub is None or cb is None:
                continue
            with sub.handle:
                take = sub.handle.take_message
                while n < limit:
                    got = take(st.msg_cls, True)
                    if got is None:
                        break
                    cb(got[0])
                    st.polled += 1
                    n += 1
        return n

    def _flush(self) -> None:
        self.poll()
        if self.recording is not None:
            self.recording.flush()
            if self.recording.expired(self._now()):
                self.done = True

    def status_values(self) -> dict:
        """recorder/status values (see :meth:`vtol_tracking.bag.record.Recording.status_values`);
        ``publishers:`` counts the publishers matched on the recorder's side, 0 until the QoS
        is settled (adapted to the offers: the subscription may yet be re-created), so a
        launcher that waits for them loses no first message to discovery."""
        matched = {
            st.resolved: st.sub.get_publisher_count() if st.sub and st.adapted else 0
            for st in self.topics.values()
        }
        return self.recording.status_values(matched, [r.name for r in self.pending])

    def _tasks(self) -> list:
        """One task: the bag and per-topic counts (what a launcher's drain watches)."""
        return [
            status.Task('recording', status.OK, f'recording to {self.out}', self.status_values())
        ]

    def finish(self) -> None:
        """Close the bag (called by runtime.run on SIGINT/SIGTERM, duration reached, or error)."""
        if self.recording is None or self.recording.closed:
            return
        try:
            self.poll()  # what already arrived belongs in the bag
        except Exception as exc:  # noqa: BLE001 - e.g. the context is gone: close the bag anyway
            self.get_logger().warn(f'could not take the last queued messages: {exc}')
        print(self.recording.close(), flush=True)


def main(args=None) -> int:
    return run(Recorder, args=args, name=NODE_NAME)


if __name__ == '__main__':
    sys.exit(main())
