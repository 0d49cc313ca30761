"""The launcher's own small node: the vehicle's status and decimated outputs, and the start gate.

No rclpy import until a Monitor is made (the launcher imports this before it knows ROS is
needed).
"""

from __future__ import annotations

import collections
import math
import time

from ..ros import topics
from ..ros.private import PrivateNode
from .processes import START_GATE, normalize_namespace


def streams_behind(rec_status: dict, end_ns: int, slack_ns: int | None = None) -> dict:
    """Stream topics (:func:`vtol_tracking.bag.contract.is_stream`) of a recorder status that
    have not reached end_ns: {topic: latest header stamp, s}.

    Without ``slack_ns`` a topic is behind while its next sample (latest stamp + the interval
    between its last two) is due at or before end_ns: exact on a fixed grid, whatever the
    topic's rate or decimation. With it: while its latest stamp is before end_ns - slack_ns.
    """
    from ..bag.contract import is_stream

    out = {}
    for key, v in rec_status.items():
        if not key.startswith('last_stamp:'):
            continue
        topic = key.split(':', 1)[1]
        if not is_stream(topic) or not v.isdigit():
            continue
        last = int(v)
        interval = rec_status.get(f'last_interval:{topic}', '')
        if slack_ns is None and interval.isdigit():
            short = last + int(interval) <= end_ns
        else:
            short = last < end_ns - (slack_ns or 0)
        if short:
            out[topic] = last * 1e-9
    return out


class Monitor(PrivateNode):
    """A small rclpy node in the launcher: reads the vehicle's status and decimated outputs."""

    def __init__(self, namespace: str, domain_id: int):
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
        self.rec_status: dict = {}
        self.rec_updates = 0
        n = self.node
        self.subs = {}
        for topic, cb, raw in (
            (topics.CONTROLLER_STATUS, self._on_ctrl, False),
            (topics.SIMULATOR_STATUS, self._on_sim, False),
            (topics.POSITION_ERROR, self._on_err, True),
            (topics.VELOCITY_ESTIMATE, self._on_vhat, True),
            (topics.GROUND_TRUTH_ODOM, self._on_odom, True),
            (topics.RECORDER_STATUS, self._on_rec, False),
        ):
            self.subs[topic.name] = n.create_subscription(
                topic.msg_class(), topic.name, cb, topic.sub_qos.profile(), raw=raw
            )

    #: what the summary needs from the vehicle (the recorder's status is not needed)
    SUMMARY_TOPICS = (
        topics.CONTROLLER_STATUS.name,
        topics.SIMULATOR_STATUS.name,
        topics.POSITION_ERROR.name,
        topics.VELOCITY_ESTIMATE.name,
        topics.GROUND_TRUTH_ODOM.name,
    )

    def matched(self) -> list:
        """The summary's topics whose publisher this monitor has not matched yet."""
        return [t for t in self.SUMMARY_TOPICS if self.subs[t].get_publisher_count() < 1]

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
            self._gate = self.node.create_subscription(Empty, START_GATE, lambda _m: None, 1)

    def recorder_behind(self, end_ns: int, slack_ns: int | None = None) -> dict:
        return streams_behind(self.rec_status, end_ns, slack_ns)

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
        self.last_wall = time.monotonic()
        if self.first_wall is None:
            self.first_wall, self.first_t = self.last_wall, self.t

    def _on_vhat(self, buf):
        self._vhat.append(buf)

    def _on_odom(self, buf):
        self._odom.append(buf)

    @property
    def t(self) -> float:
        """Sim time (s) of the latest controller/position_error."""
        from ..ros import cdr

        return cdr.header(self._err)[0] * 1e-9 if self._err is not None else 0.0

    @property
    def e(self) -> float | None:
        """|e| (m) of the latest controller/position_error (None: none yet)."""
        from ..ros import cdr

        if self._err is None:
            return None
        return math.sqrt(sum(x * x for x in cdr.unpack_vector3_stamped(self._err)[1]))

    @property
    def vhat(self) -> dict:
        """stamp ns -> v_hat (world, m/s) of the latest controller/velocity_estimate samples."""
        from ..ros import cdr

        return dict(cdr.unpack_vector3_stamped(b) for b in list(self._vhat))

    @property
    def vtrue(self) -> dict:
        """stamp ns -> true world velocity (m/s) of the latest ground_truth/odom samples."""
        from nav_msgs.msg import Odometry
        from rclpy.serialization import deserialize_message

        from ..ros.convert import odometry_world_velocity, stamp_ns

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

    def rtf(self) -> float | None:
        """Simulated s per wall s since the first controller output (None: not yet known)."""
        if self.first_wall is None:
            return None
        wall = self.last_wall - self.first_wall  # up to the latest output: not the idle tail
        return (self.t - self.first_t) / wall if wall > 0.2 else None

    def velocity_error(self):
        """(stamp s, |v_hat - v|) at the newest stamp both topics have, or None."""
        vhat, vtrue = self.vhat, self.vtrue
        common = set(vhat) & set(vtrue)
        if not common:
            return None
        k = max(common)
        a, b = vhat[k], vtrue[k]
        return k * 1e-9, math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))
