"""The recorder's ROS-free half: what it records, where, at which rates, and the write path.

:mod:`vtol_tracking.nodes.recorder` (the node) subscribes, scans the graph for publishers,
adapts QoS and hands each message's CDR bytes to the callback built here. Everything else is in
this module and is tested without DDS (test/bag/test_record.py):

* :class:`TopicRequest`, :class:`RecorderConfig` and :func:`config_from_parameters`: the
  configuration (the node declares its parameters through :mod:`vtol_tracking.ros.params`,
  node kind ``recorder``);
* :func:`default_bag_dir`: THE default bag name, ``bags/<scenario>[_<ns>]-<UTC time>`` (the
  launcher's ``--record`` uses it too);
* :class:`TopicState` and :class:`Recording`: per-topic counters, the rate-limit buckets, the
  hot write path (:meth:`Recording.callback`), the ``recorder/status`` values and the closing
  summary;
* :func:`ros_args` / :func:`command`: the argv of a recorder process.

Rate limits keep the first message of each 1/rate bucket of its header stamp (receive time
for types without one), so topics stamped alike keep the same instants: pose k and the
wrench answering it survive together.
"""

from __future__ import annotations

import fnmatch
import sys
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Mapping

from ..ros import topics
from . import contract
from .contract import parse_rates
from .write import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_REORDER_WINDOW,
    BagWriter,
    WriterOptions,
    header_stamp_ns,
    starts_with_stamp,
)

NODE_NAME = 'recorder'
STATUS_TOPIC = topics.RECORDER_STATUS.name
TIMESTAMP_SOURCES = ('receive', 'header')
EXECUTORS = ('events', 'single')
#: Never recorded with all_topics (ros2 bag record -a skips them too unless asked).
SKIP_ALWAYS = ('/rosout', '/parameter_events')


def default_bag_dir(
    scenario: str, namespace: str = '', now: datetime | None = None, root='bags'
) -> Path:
    """``<root>/<scenario>[_<ns>]-<UTC YYYYmmddTHHMMSSZ>``, made unique with ``-1``, ``-2`` ...

    ``namespace`` ('/uav1', 'uav1/a' or '' / '/') adds the vehicle, its '/' as '_', so two
    vehicles recorded in the same second get two bags. The one default bag name of the
    package: the recorder and ``vtol-tracking sim --record`` both use it.
    """
    stamp = (now or datetime.now(timezone.utc)).strftime('%Y%m%dT%H%M%SZ')
    ns = (namespace or '').strip('/').replace('/', '_')
    base = Path(root) / f'{scenario}{"_" + ns if ns else ""}-{stamp}'
    out, k = base, 1
    while out.exists():
        out, k = base.with_name(f'{base.name}-{k}'), k + 1
    return out


@dataclass(frozen=True)
class TopicRequest:
    """A topic to record: name as configured (relative or absolute) and type if known."""

    name: str
    msgtype: str | None = None

    @staticmethod
    def parse(entry: str) -> 'TopicRequest':
        """'pose', '/clock' or 'name:pkg/msg/Type'; the topic table supplies known types."""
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

    output: bag directory ('' = :func:`default_bag_dir`); rates: (topic glob, max Hz) with
    0 = unlimited, the first matching glob wins
    (see :func:`vtol_tracking.bag.contract.parse_rates`);
    flush_interval_s: longest a received message waits in memory before its chunk is written
    (bounds what SIGKILL can lose; with header stamps, messages within the writer's reorder
    window of the newest may wait one interval more); queue_depth: subscription history
    (messages) that absorbs scheduling hiccups; discovery_period_s, status_period_s: graph scan
    and ``recorder/status`` periods (steady clock); duration_s: ROS time after which the
    recorder stops (0 = until a signal).
    """

    topics: tuple[TopicRequest, ...] = tuple(
        TopicRequest(t.name, t.msgtype) for t in contract.CONTRACT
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

    def output_dir(self, now: datetime | None = None, namespace: str = '') -> Path:
        """The bag directory: ``output``, or :func:`default_bag_dir` of the scenario and the
        recorder's namespace."""
        if self.output:
            return Path(self.output)
        return default_bag_dir(self.scenario, namespace, now)


def config_from_parameters(v: Mapping) -> RecorderConfig:
    """The recorder's config from its parameter values (names as in
    ``vtol_tracking.ros.params.RECORDER_PARAMETERS``; a missing one takes its default)."""
    entries = list(v.get('topics') or []) + list(v.get('extra_topics') or [])
    if 'topics' not in v:
        entries = [t.name for t in contract.CONTRACT] + entries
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
            chunk_size=int(v.get('chunk_size', DEFAULT_CHUNK_SIZE)),
            fsync=bool(v.get('fsync', False)),
            reorder_window=float(v.get('reorder_window', DEFAULT_REORDER_WINDOW)),
        ),
        flush_interval_s=float(v.get('flush_interval', 1.0)),
        queue_depth=int(v.get('queue_depth', 1000)),
        discovery_period_s=float(v.get('discovery_period', 0.5)),
        status_period_s=float(v.get('status_period', 1.0)),
        duration_s=float(v.get('max_duration', 0.0)),
        executor=str(v.get('executor', 'events')),
    )


def custom_data(cfg: RecorderConfig, use_sim_time: bool, node_name: str) -> dict:
    """metadata.yaml ``custom_data`` of a recording (the inspect tools read it back)."""
    return {
        'vtol_tracking.scenario': cfg.scenario,
        'vtol_tracking.timestamp_source': cfg.timestamp_source,
        'vtol_tracking.use_sim_time': str(bool(use_sim_time)).lower(),
        'vtol_tracking.max_rates': ','.join(f'{g}={hz:g}' for g, hz in cfg.rates) or 'none',
        'vtol_tracking.recorder_node': node_name,
    }


class TopicState:
    """Recording state of one topic (kept small: the callback touches it per message).

    ``request``, ``resolved`` (full ROS name), ``msgtype``, ``kind`` (``Topic.record``: how to
    subscribe before discovery) describe it; ``conn`` is its bag connection (None until its
    first message); ``count`` messages written, ``skipped`` dropped by the rate limit
    (``period_ns``, ``bucket``), ``polled`` taken by the node's poll, ``last_stamp`` the header
    stamp (ns) of the latest one, ``last_interval`` its distance to the one before (ns; 0 until
    two stamps have risen). ``msg_cls``, ``sub``, ``qos``, ``adapted``, ``callback``
    belong to the node (class, subscription, its QoS, whether that QoS follows the publishers).
    """

    __slots__ = (
        'request',
        'resolved',
        'msgtype',
        'kind',
        'conn',
        'count',
        'skipped',
        'period_ns',
        'bucket',
        'stamped',
        'use_header',
        'polled',
        'last_stamp',
        'last_interval',
        'msg_cls',
        'sub',
        'qos',
        'adapted',
        'callback',
    )

    def __init__(self, request: TopicRequest, msgtype: str, resolved: str, kind: str):
        self.request = request
        self.resolved = resolved
        self.msgtype = msgtype
        self.kind = kind
        self.conn = None
        self.count = 0
        self.skipped = 0
        self.period_ns = 0
        self.bucket = None
        self.stamped = starts_with_stamp(msgtype)
        self.use_header = False
        self.polled = 0
        self.last_stamp = 0
        self.last_interval = 0
        self.msg_cls = None
        self.sub = None
        self.qos = None
        self.adapted = False
        self.callback = None


class Recording:
    """A bag being recorded: the writer, the topics' states, the status and the summary.

    ``out`` must not exist yet; ``started_ns`` is the ROS time the recording started (for
    ``duration_s``).
    """

    def __init__(
        self, cfg: RecorderConfig, out, custom: Mapping[str, str] | None = None, started_ns=0
    ):
        self.cfg = cfg
        self.out = Path(out)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.writer = BagWriter(self.out, cfg.writer, custom)
        self.topics: dict[str, TopicState] = {}  # by configured name
        self.started_ns = int(started_ns)

    def add(self, req: TopicRequest, msgtype: str, resolved: str) -> TopicState:
        """The state of a newly recorded topic, with its rate limit and timestamp choice."""
        spec = contract.lookup(req.name)
        st = TopicState(
            req, msgtype, resolved, spec.record if spec and spec.record else 'reliable'
        )
        hz = self.cfg.max_rate(req.name, resolved)
        if hz > 0:
            st.period_ns = int(round(1e9 / hz))
        st.use_header = self.cfg.timestamp_source == 'header' and st.stamped
        self.topics[req.name] = st
        return st

    def callback(
        self, st: TopicState, now: Callable[[], int], connect: Callable[[TopicState], object]
    ):
        """The per-message function of ``st``: takes the CDR bytes, stamps, rate-limits, writes.

        ``now()`` is the receive time (ROS time, ns); ``connect(st)`` declares the topic in the
        bag at its first message (the node passes the publishers' offered QoS to
        :meth:`declare`).
        """
        write = self.writer.write
        period = st.period_ns
        use_header = st.use_header
        stamped = st.stamped
        stamp = header_stamp_ns

        # The hot path: timestamp, optional rate limit, append to the pending chunk (a few us).
        def on_message(data) -> None:
            hs = stamp(data) if stamped else 0
            t = hs if use_header else now()
            if hs > st.last_stamp:  # a late resent sample leaves the tail as it is
                if st.last_stamp:
                    st.last_interval = hs - st.last_stamp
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
                conn = connect(st)
            write(conn, t, data)
            st.count += 1

        return on_message

    def declare(self, st: TopicState, offered_qos) -> object:
        """Declare ``st``'s topic in the bag with its publishers' offered QoS (rosbags Qos)."""
        st.conn = self.writer.add_topic(st.resolved, st.msgtype, list(offered_qos))
        return st.conn

    def flush(self) -> None:
        """Write the pending chunk once it is ``flush_interval_s`` old (wall clock)."""
        if not self.writer.closed:
            self.writer.flush_if_older(self.cfg.flush_interval_s)

    def expired(self, now_ns: int) -> bool:
        """True once ``duration_s`` of ROS time has passed since the start (if set)."""
        return bool(self.cfg.duration_s) and now_ns - self.started_ns >= self.cfg.duration_s * 1e9

    def status_values(self, publishers: Mapping[str, int], waiting=()) -> dict:
        """The key/values of ``recorder/status``: output, messages, bytes, pending_bytes,
        late_messages, waiting_for_type, then per topic ``count:``, ``rate_limited:``,
        ``polled:``, ``last_stamp:`` (highest header stamp, ns), ``last_interval:`` (ns from
        the one before) and ``publishers:`` (what the node
        reports as matched, by resolved name; 0 until its QoS is settled)."""
        w = self.writer
        vals = {
            'output': str(self.out),
            'messages': str(w.message_count),
            'bytes': str(w.bytes_written),
            'pending_bytes': str(w.storage.pending_bytes() if w.storage else 0),
            'late_messages': str(w.late_messages),
            'waiting_for_type': ','.join(waiting),
        }
        for st in self.topics.values():
            vals[f'count:{st.resolved}'] = str(st.count)
            if st.skipped:
                vals[f'rate_limited:{st.resolved}'] = str(st.skipped)
            if st.polled:
                vals[f'polled:{st.resolved}'] = str(st.polled)
            if st.stamped and (st.count or st.skipped):
                vals[f'last_stamp:{st.resolved}'] = str(st.last_stamp)
                if st.last_interval:
                    vals[f'last_interval:{st.resolved}'] = str(st.last_interval)
            vals[f'publishers:{st.resolved}'] = str(int(publishers.get(st.resolved, 0)))
        return vals

    @property
    def closed(self) -> bool:
        return self.writer.closed

    def close(self) -> str:
        """Finish the bag (summary, footer, metadata.yaml); returns the closing report."""
        self.writer.close()
        size = sum(p.stat().st_size for p in self.out.iterdir() if p.is_file())
        lines = [
            f'[recorder] closed {self.out}: {self.writer.message_count} messages, '
            f'{size / 1e6:.2f} MB'
            + (
                f', {self.writer.late_messages} out of log-time order'
                if self.writer.late_messages
                else ''
            )
        ]
        for st in self.topics.values():
            extra = f' ({st.skipped} rate-limited)' if st.skipped else ''
            if st.polled:
                extra += f' ({st.polled} taken by polling)'
            lines.append(f'[recorder]   {st.count:8d}  {st.resolved}{extra}')
        return '\n'.join(lines)


def ros_args(
    output: str = '',
    scenario: str | None = None,
    profile: str | None = None,
    use_sim_time: bool = False,
    topics=None,
    extra=(),
    namespace: str = '',
) -> list[str]:
    """``--ros-args ...`` for a recorder process (what ``vtol-tracking bag record`` runs).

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
    """argv of a recorder process: ``[python, -m, vtol_tracking.nodes.recorder, --ros-args, ...]``
    (keywords as :func:`ros_args`)."""
    return [sys.executable, '-m', 'vtol_tracking.nodes.recorder'] + ros_args(**kw)


__all__ = [
    'default_bag_dir',
    'TopicRequest',
    'RecorderConfig',
    'config_from_parameters',
    'custom_data',
    'TopicState',
    'Recording',
    'ros_args',
    'command',
    'parse_rates',
]
