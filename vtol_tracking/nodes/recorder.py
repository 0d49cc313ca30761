"""recorder: write a run's topics to a rosbag2 bag (MCAP storage) - ``ros2 bag record`` in-package.

    ros2 run vtol_tracking recorder --ros-args -p scenario:=paper [-p profile:=compact]
    python -m vtol_tracking.nodes.recorder --ros-args -r __ns:=/uav1 -p output:=bags/uav1

Subscriptions are raw (``raw=True``): the callback gets the CDR bytes, picks a timestamp and
hands them to :class:`vtol_tracking.bag.write.BagWriter` (rosbags). Nothing is deserialized.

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
message of each 1/rate bucket of its header stamp (receive time for types without one), so
topics stamped alike keep the same instants: pose k and the wrench answering it survive
together.

Polling: every 0.25 s, and once more before the bag closes, the recorder takes whatever still
waits in its subscriptions' reader queues. rclpy's EventsExecutor takes only as many messages
as the middleware announced; when Fast DDS announces fewer than arrived, the surplus would
otherwise wait for the next message, and the last ones of a run would never be written.

Output: ``output`` or ``bags/<scenario>-<UTC YYYYmmddTHHMMSSZ>/``. SIGINT/SIGTERM close the
bag (summary, footer, metadata.yaml). After SIGKILL, ``vtol-tracking bag repair DIR``.
The recorder publishes ``recorder/status`` (diagnostic_msgs/DiagnosticArray: per-topic
``count:<topic>``, ``rate_limited:<topic>``, ``publishers:<topic>`` = publishers matched on the
recorder's side, 0 until its QoS is settled, ``polled:<topic>`` = messages taken by
the poll below, ``last_stamp:<topic>`` = header stamp (ns) of the latest message received,
``pending_bytes``) every ``status_period`` s; it never records that topic.
Start a run's publishers once ``publishers:`` is >= 1 for the topics that matter: DDS discovery
is not symmetric, and what a publisher sends before the recorder has matched it is lost.
"""

from __future__ import annotations

import fnmatch
import importlib
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag import contract
from ..bag.contract import parse_rates  # noqa: F401  (re-exported: the config's rate syntax)
from ..bag.write import (
    BagWriter,
    WriterOptions,
    header_stamp_ns,
    jazzy_typestore,
    qos_from_rclpy,
    starts_with_stamp,
)
from ..ros.runtime import RuntimeNode, run

NODE_NAME = 'recorder'
STATUS_TOPIC = 'recorder/status'
TIMESTAMP_SOURCES = ('receive', 'header')
EXECUTORS = ('events', 'single')
#: Never recorded with all_topics (ros2 bag record -a skips them too unless asked).
_SKIP_ALWAYS = ('/rosout', '/parameter_events')


@dataclass(frozen=True)
class TopicRequest:
    """A topic to record: name as configured (relative or absolute) and type if known."""

    name: str
    msgtype: str | None = None

    @staticmethod
    def parse(entry: str) -> 'TopicRequest':
        """'pose', '/clock' or 'name:pkg/msg/Type'; the contract supplies known types."""
        entry = entry.strip()
        name, _, msgtype = entry.partition(':')
        if not name or name.endswith('/') or ' ' in name:
            raise ValueError(f"topic entry {entry!r}: expected 'name' or 'name:pkg/msg/Type'")
        if msgtype and msgtype.count('/') != 2:
            raise ValueError(f"topic entry {entry!r}: the type must look like 'pkg/msg/Type'")
        if not msgtype:
            spec = contract.lookup(name)
            msgtype = spec.msgtype if spec else None
        return TopicRequest(name, msgtype or None)


@dataclass(frozen=True)
class RecorderConfig:
    """Everything the recorder does, validated on construction (units in the names).

    output: bag directory ('' = bags/<scenario>-<UTC time>); rates: (topic glob, max Hz) with
    0 = unlimited, the first matching glob wins
    (see :func:`vtol_tracking.bag.contract.parse_rates`);
    flush_interval_s: longest a received message waits in memory before its chunk
    is written (bounds what SIGKILL can lose); queue_depth: subscription history (messages)
    that absorbs scheduling hiccups.
    """

    topics: tuple[TopicRequest, ...] = tuple(
        TopicRequest(s.name, s.msgtype) for s in contract.CONTRACT
    )
    all_topics: bool = False
    exclude: tuple[str, ...] = ()
    output: str = ''
    scenario: str = 'run'
    timestamp_source: str = 'receive'
    rates: tuple[tuple[str, float], ...] = ()
    writer: WriterOptions = field(default_factory=WriterOptions)
    flush_interval_s: float = 1.0
    queue_depth: int = 1000
    discovery_period_s: float = 0.5
    status_period_s: float = 1.0
    duration_s: float = 0.0
    executor: str = 'events'

    def __post_init__(self):
        if not self.topics and not self.all_topics:
            raise ValueError('nothing to record: give topics, extra_topics or all_topics:=true')
        if self.timestamp_source not in TIMESTAMP_SOURCES:
            raise ValueError(
                f'timestamp_source must be one of {TIMESTAMP_SOURCES}, '
                f'got {self.timestamp_source!r}'
            )
        if self.executor not in EXECUTORS:
            raise ValueError(f'executor must be one of {EXECUTORS}, got {self.executor!r}')
        if not self.scenario or '/' in self.scenario:
            raise ValueError(f'scenario {self.scenario!r} must be a non-empty name without "/"')
        if not 0.01 <= self.flush_interval_s <= 3600:
            raise ValueError(f'flush_interval must be 0.01 .. 3600 s, got {self.flush_interval_s}')
        if not 1 <= self.queue_depth <= 1_000_000:
            raise ValueError(f'queue_depth must be 1 .. 1000000, got {self.queue_depth}')
        if not 0.01 <= self.discovery_period_s <= 60:
            raise ValueError(
                f'discovery_period must be 0.01 .. 60 s, got {self.discovery_period_s}'
            )
        if not 0.05 <= self.status_period_s <= 3600:
            raise ValueError(f'status_period must be 0.05 .. 3600 s, got {self.status_period_s}')
        if not self.duration_s >= 0:
            raise ValueError(
                f'max_duration must be >= 0 s (0 = until SIGINT/SIGTERM), got {self.duration_s}'
            )
        names = [t.name for t in self.topics]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f'topics listed twice: {dup}')

    def max_rate(self, *names: str) -> float:
        """Rate limit (Hz, 0 = none) of a topic known by any of ``names`` (first matching glob)."""
        return contract.max_rate(self.rates, *names)

    def excluded(self, *names: str) -> bool:
        return any(fnmatch.fnmatchcase(n, g) for g in self.exclude for n in names)

    def output_dir(self, now: datetime | None = None) -> Path:
        """The bag directory: ``output`` or bags/<scenario>-<UTC YYYYmmddTHHMMSSZ>, made unique."""
        if self.output:
            return Path(self.output)
        stamp = (now or datetime.now(timezone.utc)).strftime('%Y%m%dT%H%M%SZ')
        base = Path('bags') / f'{self.scenario}-{stamp}'
        out, k = base, 1
        while out.exists():
            out, k = base.with_name(f'{base.name}-{k}'), k + 1
        return out


# --- parameters ----------------------------------------------------------------------------------
_PARAMS = (
    # name, default (or Parameter.Type for an unset array), description
    (
        'topics',
        [s.name for s in contract.CONTRACT],
        "topics to record: 'name' (relative names follow the namespace) or 'name:pkg/msg/Type'",
    ),
    ('extra_topics', Parameter.Type.STRING_ARRAY, 'more topics, added to topics (same syntax)'),
    ('all_topics', False, 'also record every topic that appears on the graph'),
    ('exclude', Parameter.Type.STRING_ARRAY, 'topic globs never recorded'),
    ('output', '', "bag directory; '' = bags/<scenario>-<UTC YYYYmmddTHHMMSSZ>"),
    ('scenario', 'run', 'scenario (config) name used in the default output directory'),
    (
        'timestamp_source',
        'receive',
        "'receive' (ROS time at reception; sim time with use_sim_time) or 'header'",
    ),
    (
        'profile',
        'full',
        "rate-limit profile: 'full' (everything) or 'compact' (a 40 s paper run in a few MB)",
    ),
    (
        'max_rates',
        Parameter.Type.STRING_ARRAY,
        "per-topic rate limits 'glob=Hz' (0 = unlimited); override the profile",
    ),
    ('compression', 'zstd', "MCAP chunk compression: 'zstd' or 'none'"),
    ('chunk_size', 768 * 1024, 'MCAP chunk size, bytes of uncompressed messages'),
    ('flush_interval', 1.0, 's: longest a message stays in memory before its chunk is written'),
    ('fsync', False, 'fsync every chunk (power-loss safety; costs I/O)'),
    ('queue_depth', 1000, 'history depth of each subscription, messages'),
    ('discovery_period', 0.5, 's between graph scans for new publishers and topics'),
    ('status_period', 1.0, 's between recorder/status messages'),
    # not 'duration': the scenario files set that for the whole run (/** ros__parameters)
    (
        'max_duration',
        0.0,
        's of recording (ROS time) after which the recorder stops; 0 = until a signal',
    ),
    ('executor', 'events', "'events' (rclpy.experimental.EventsExecutor) or 'single'"),
)


def _declare(node: Node) -> dict:
    values = {}
    for name, default, desc in _PARAMS:
        d = ParameterDescriptor(description=desc, read_only=True)
        p = node.declare_parameter(name, default, d)
        values[name] = p.value
    return values


def config_from_parameters(v: dict) -> RecorderConfig:
    """The recorder's config from parameter values (names as in :data:`_PARAMS`)."""
    entries = list(v.get('topics') or []) + list(v.get('extra_topics') or [])
    return RecorderConfig(
        topics=tuple(TopicRequest.parse(e) for e in entries if str(e).strip()),
        all_topics=bool(v.get('all_topics', False)),
        exclude=tuple(v.get('exclude') or ()),
        output=str(v.get('output', '')),
        scenario=str(v.get('scenario', 'run')),
        timestamp_source=str(v.get('timestamp_source', 'receive')),
        rates=parse_rates(v.get('max_rates'), str(v.get('profile', 'full'))),
        writer=WriterOptions(
            compression=str(v.get('compression', 'zstd')),
            chunk_size=int(v.get('chunk_size', 768 * 1024)),
            fsync=bool(v.get('fsync', False)),
        ),
        flush_interval_s=float(v.get('flush_interval', 1.0)),
        queue_depth=int(v.get('queue_depth', 1000)),
        discovery_period_s=float(v.get('discovery_period', 0.5)),
        status_period_s=float(v.get('status_period', 1.0)),
        duration_s=float(v.get('max_duration', 0.0)),
        executor=str(v.get('executor', 'events')),
    )


# --- helpers -------------------------------------------------------------------------------------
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
    """Subscription QoS of a 'reliable' or 'latched' contract kind before discovery ('sensor'
    topics wait for a publisher instead; see vtol_tracking.bag.contract)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if kind == 'latched'
        else DurabilityPolicy.VOLATILE,
    )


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


class _Topic:
    """Recording state of one topic (kept small: the callback touches it per message)."""

    __slots__ = (
        'request',
        'resolved',
        'msgtype',
        'msg_cls',
        'kind',
        'sub',
        'qos',
        'adapted',
        'conn',
        'count',
        'skipped',
        'period_ns',
        'bucket',
        'stamped',
        'use_header',
        'callback',
        'polled',
        'last_stamp',
    )

    def __init__(self, request: TopicRequest, msgtype: str, kind: str):
        self.request = request
        self.resolved = ''
        self.msgtype = msgtype
        self.msg_cls = message_class(msgtype)
        self.kind = kind
        self.sub = None
        self.qos: QoSProfile | None = None
        self.adapted = False
        self.conn = None
        self.count = 0
        self.skipped = 0
        self.period_ns = 0
        self.bucket = None
        self.stamped = starts_with_stamp(msgtype)
        self.use_header = False
        self.callback = None
        self.polled = 0
        self.last_stamp = 0


class Recorder(RuntimeNode):
    """The recording node (see the module docstring).

    Built by :func:`vtol_tracking.ros.runtime.run`.
    """

    NODE_NAME = NODE_NAME

    def __init__(self):
        super().__init__()
        self.writer: BagWriter | None = None

    # runtime.run() calls setup() after construction; errors here become exit code 2.
    def setup(self) -> None:
        self.cfg = config_from_parameters(_declare(self))
        self.executor_kind = self.cfg.executor
        self.use_sim_time = bool(self.get_parameter('use_sim_time').value)
        clock = self.get_clock()
        # Receive time is ROS time: the system clock, or /clock under use_sim_time.
        self._now = (lambda: clock.now().nanoseconds) if self.use_sim_time else time.time_ns
        self.out = self.cfg.output_dir()
        custom = {
            'vtol_tracking.scenario': self.cfg.scenario,
            'vtol_tracking.timestamp_source': self.cfg.timestamp_source,
            'vtol_tracking.use_sim_time': str(self.use_sim_time).lower(),
            'vtol_tracking.max_rates': ','.join(f'{g}={hz:g}' for g, hz in self.cfg.rates)
            or 'none',
            'vtol_tracking.recorder_node': self.get_fully_qualified_name(),
        }
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.writer = BagWriter(self.out, self.cfg.writer, custom)
        self._write = self.writer.write
        self.topics: dict[str, _Topic] = {}  # by configured name
        self.pending: list[TopicRequest] = []  # type unknown: wait for the graph
        self._skipped: set[str] = set()  # all_topics: names not to try again
        self.started_ns = self._now()
        self.status_name = self.resolve_topic_name(STATUS_TOPIC)
        for req in self.cfg.topics:
            if req.msgtype is None:
                self.pending.append(req)
            else:
                self._start(req, req.msgtype)
        from diagnostic_msgs.msg import DiagnosticArray

        self._status_pub = self.create_publisher(DiagnosticArray, STATUS_TOPIC, 10)
        # Housekeeping runs on the steady clock: under use_sim_time a paused /clock must not
        # stop chunk flushes, discovery or the status.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.cfg.discovery_period_s, self._discover, clock=steady)
        self.create_timer(min(0.25, self.cfg.flush_interval_s / 2), self._flush, clock=steady)
        self.create_timer(self.cfg.status_period_s, self._publish_status, clock=steady)
        self.get_logger().info(
            f'recording {len(self.topics)} topics ({len(self.pending)} waiting for a publisher'
            f'{", all topics" if self.cfg.all_topics else ""}) to {self.out} '
            f'[{self.cfg.timestamp_source} time, {self.cfg.writer.compression}]'
        )
        print(f'[recorder] bag: {self.out}', flush=True)

    # --- subscriptions ------------------------------------------------------------------------
    def _start(self, req: TopicRequest, msgtype: str) -> bool:
        """Subscribe to one topic; False if it is excluded or its type is not installed."""
        spec = contract.lookup(req.name)
        kind = spec.qos if spec else 'reliable'
        resolved = self.resolve_topic_name(req.name)
        if self.cfg.excluded(req.name, resolved) or resolved == self.status_name:
            return False
        try:
            st = _Topic(req, msgtype, kind)
        except ImportError as exc:
            self.get_logger().error(f'{resolved}: {exc}; not recorded')
            return False
        st.resolved = resolved
        hz = self.cfg.max_rate(req.name, st.resolved)
        if hz > 0:
            st.period_ns = int(round(1e9 / hz))
        st.use_header = self.cfg.timestamp_source == 'header' and st.stamped
        self.topics[req.name] = st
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

    def _subscribe(self, st: _Topic, offers) -> None:
        qos = adapted_qos(offers, self.cfg.queue_depth)
        st.adapted = qos is not None
        if qos is None:
            qos = fallback_qos(st.kind, self.cfg.queue_depth)
        if st.sub is not None:
            self.destroy_subscription(st.sub)
        st.qos = qos
        st.callback = self._callback(st)
        st.sub = self.create_subscription(st.msg_cls, st.request.name, st.callback, qos, raw=True)

    def _callback(self, st: _Topic):
        write = self._write
        now = self._now
        period = st.period_ns
        use_header = st.use_header
        stamped = st.stamped
        stamp = header_stamp_ns

        # The hot path: timestamp, optional rate limit, append to the pending chunk (a few us).
        def on_message(data) -> None:
            hs = stamp(data) if stamped else 0
            t = hs if use_header else now()
            st.last_stamp = hs
            if period:
                # Keep the first message of each period bucket of the *header stamp* (receive
                # time if there is none): topics stamped alike (pose and the wrench answering
                # it) keep the same samples, whatever the receive jitter.
                b = (hs if stamped else t) // period
                if b == st.bucket:
                    st.skipped += 1
                    return
                st.bucket = b
            conn = st.conn
            if conn is None:
                conn = self._connect(st)
            write(conn, t, data)
            st.count += 1

        return on_message

    def _connect(self, st: _Topic):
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
        st.conn = self.writer.add_topic(st.resolved, st.msgtype, offered)
        return st.conn

    def _discover(self) -> None:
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
                        or name in _SKIP_ALWAYS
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
    def _poll(self, limit: int = 100_000) -> int:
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
        self._poll()
        if self.writer is not None and not self.writer.closed:
            self.writer.flush_if_older(self.cfg.flush_interval_s)
        if self.cfg.duration_s and self._now() - self.started_ns >= self.cfg.duration_s * 1e9:
            self.done = True

    def status_values(self) -> dict:
        vals = {
            'output': str(self.out),
            'messages': str(self.writer.message_count if self.writer else 0),
            'bytes': str(self.writer.bytes_written if self.writer else 0),
            'pending_bytes': str(
                self.writer.storage.pending_bytes() if self.writer and self.writer.storage else 0
            ),
            'waiting_for_type': ','.join(r.name for r in self.pending),
        }
        for st in self.topics.values():
            vals[f'count:{st.resolved}'] = str(st.count)
            if st.skipped:
                vals[f'rate_limited:{st.resolved}'] = str(st.skipped)
            if st.polled:
                vals[f'polled:{st.resolved}'] = str(st.polled)
            if st.stamped and (st.count or st.skipped):
                vals[f'last_stamp:{st.resolved}'] = str(st.last_stamp)
            # matched publishers, seen from the recorder's side: a launcher can wait for these
            # before starting a run so that no first message is lost to discovery
            # before the QoS is settled (adapted to the offers) the count says 0: the subscription
            # may yet be re-created
            vals[f'publishers:{st.resolved}'] = str(
                st.sub.get_publisher_count() if st.sub and st.adapted else 0
            )
        return vals

    def _publish_status(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        st = DiagnosticStatus(
            name=self.get_fully_qualified_name(),
            hardware_id='vtol_tracking',
            level=DiagnosticStatus.OK,
            message=f'recording to {self.out}',
        )
        st.values = [KeyValue(key=k, value=v) for k, v in self.status_values().items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._status_pub.publish(arr)

    def finish(self) -> None:
        """Close the bag (called by runtime.run on SIGINT/SIGTERM, duration reached, or error)."""
        if self.writer is None or self.writer.closed:
            return
        try:
            self._poll()  # what already arrived belongs in the bag
        except Exception as exc:  # noqa: BLE001 - e.g. the context is gone: close the bag anyway
            self.get_logger().warn(f'could not take the last queued messages: {exc}')
        self.writer.close()
        lines = [
            f'[recorder] closed {self.out}: {self.writer.message_count} messages, '
            f'{sum(p.stat().st_size for p in self.out.iterdir()) / 1e6:.2f} MB'
        ]
        for st in self.topics.values():
            extra = f' ({st.skipped} rate-limited)' if st.skipped else ''
            if st.polled:
                extra += f' ({st.polled} taken by polling)'
            lines.append(f'[recorder]   {st.count:8d}  {st.resolved}{extra}')
        print('\n'.join(lines), flush=True)


def ros_args(
    output: str = '',
    scenario: str | None = None,
    profile: str | None = None,
    use_sim_time: bool = False,
    topics=None,
    extra=(),
    namespace: str = '',
) -> list[str]:
    """``--ros-args ...`` for a recorder process (what ``vtol-tracking sim --record`` can spawn).

    ``extra``: more 'name:=value' parameter assignments.
    """
    out = ['--ros-args']
    if namespace:
        out += ['-r', f'__ns:={namespace}']
    params = []
    if output:
        params.append(f'output:={output}')
    if scenario:
        params.append(f'scenario:={scenario}')
    if profile:
        params.append(f'profile:={profile}')
    if use_sim_time:
        params.append('use_sim_time:=true')
    if topics:
        params.append('topics:=[' + ','.join(f"'{t}'" for t in topics) + ']')
    params += list(extra)
    for p in params:
        out += ['-p', p]
    return out


def command(**kw) -> list[str]:
    """argv of a recorder process.

    ``[python, -m, vtol_tracking.nodes.recorder, --ros-args, ...]``
    """
    return [sys.executable, '-m', 'vtol_tracking.nodes.recorder'] + ros_args(**kw)


def main(args=None) -> int:
    return run(Recorder, args=args, name=NODE_NAME)


if __name__ == '__main__':
    sys.exit(main())
