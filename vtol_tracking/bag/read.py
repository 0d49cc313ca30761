"""Read a rosbag2 bag (MCAP or sqlite3 storage, any recorder) into numpy series.

:func:`read_bag` opens the bag with rosbags' ``AnyReader`` (definitions embedded in the bag
first, the ROS 2 Jazzy typestore otherwise), so bags of ``ros2 bag record -s mcap``, of this
package's recorder and of other systems read the same way. Each topic becomes a
:class:`Series`: time vectors and named (N, k) float arrays:

=============================================  =================================================
type                                           fields
=============================================  =================================================
PoseStamped, PoseWithCovarianceStamped         position (N,3) m, orientation (N,4) x y z w
TransformStamped                               position, orientation
Odometry                                       position, orientation, linear (N,3) m/s,
                                               angular (N,3) rad/s (twist: child/body frame)
PointStamped                                   position
TwistStamped                                   linear, angular
AccelStamped                                   linear, angular
Vector3Stamped                                 vector
QuaternionStamped                              orientation
WrenchStamped                                  force (N,3) N, torque (N,3) N m (body)
Imu                                            orientation, angular_velocity, linear_acceleration
Path                                           (last message) path_t_ns (int ns), path_position
DiagnosticArray                                statuses: list of {name: {key: value}} per message
Clock                                          clock (N,) s
=============================================  =================================================

Times: ``t`` is the header stamp (s) when the type has one, else the bag's log time;
``t_log`` is always the bag's log time (receive time for recorded bags). Frames are whatever
the bag says (REP-103 for vtol_tracking bags); nothing is converted here.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from ..errors import BagReadError, CdrError
from ..ros import cdr, topics
from .write import header_stamp_ns, jazzy_typestore, starts_with_stamp


@dataclass
class Series:
    """One topic of a bag as arrays (see the module table for the field names).

    ``t_ns`` / ``t_log_ns`` are exact int64 nanoseconds; ``t`` / ``t_log`` the same in float
    seconds (epoch stamps as float64 keep ~0.2 us; use :meth:`rel` for precise differences).
    """

    topic: str
    msgtype: str
    t_ns: np.ndarray
    t_log_ns: np.ndarray
    fields: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        return self.t_ns / 1e9

    @property
    def t_log(self) -> np.ndarray:
        return self.t_log_ns / 1e9

    def rel(self, t0_ns: int) -> np.ndarray:
        """Stamps (header, else log time) in s since ``t0_ns``."""
        return (self.t_ns - int(t0_ns)) / 1e9

    def rel_log(self, t0_ns: int) -> np.ndarray:
        """Log (receive) times in s since ``t0_ns``."""
        return (self.t_log_ns - int(t0_ns)) / 1e9

    def __getitem__(self, key: str) -> np.ndarray:
        return self.fields[key]

    def __contains__(self, key: str) -> bool:
        return key in self.fields

    def __len__(self) -> int:
        return int(self.t_log_ns.size)

    @property
    def has_stamp(self) -> bool:
        return bool(self.extra.get('has_stamp', False))


@dataclass(frozen=True)
class TopicInfo:
    """A topic as declared in the bag."""

    name: str
    msgtype: str
    count: int
    offered_qos: tuple = ()


@dataclass
class BagData:
    """A bag read into memory: topic table and the series of the topics asked for."""

    path: Path
    topics: dict  # name -> TopicInfo
    series: dict  # name -> Series
    start_ns: int
    end_ns: int
    message_count: int
    custom_data: dict
    ros_distro: str | None

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) * 1e-9


# --- topic names ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class TopicNames:
    """Where each signal lives in a bag. Relative names match ``/<name>`` or ``<ns>/<name>``.

    ``namespace`` picks one vehicle of a multi-vehicle bag; absolute names are used as given.
    Defaults are the names of the topic table (:mod:`vtol_tracking.ros.topics`).
    """

    pose: str = topics.POSE.name
    imu: str = topics.IMU.name
    reference_pose: str = topics.REFERENCE_POSE.name
    reference_twist: str = topics.REFERENCE_TWIST.name
    reference_accel: str = topics.REFERENCE_ACCEL.name
    reference_path: str = topics.REFERENCE_PATH.name
    wrench: str = topics.CMD_WRENCH.name
    velocity_estimate: str = topics.VELOCITY_ESTIMATE.name
    attitude_setpoint: str = topics.ATTITUDE_SETPOINT.name
    angular_velocity_setpoint: str = topics.ANGULAR_VELOCITY_SETPOINT.name
    position_error: str = topics.POSITION_ERROR.name
    status: str = topics.CONTROLLER_STATUS.name
    simulator_status: str = topics.SIMULATOR_STATUS.name
    odom: str = topics.GROUND_TRUTH_ODOM.name
    clock: str = topics.CLOCK.name
    namespace: str = ''

    def __post_init__(self):
        for k, v in self.__dict__.items():
            if k != 'namespace' and (not isinstance(v, str) or not v or v.endswith('/')):
                raise ValueError(f'topic name for {k} must be a non-empty ROS name, got {v!r}')
        if self.namespace and not self.namespace.startswith('/'):
            raise ValueError(f'namespace must be absolute (start with /), got {self.namespace!r}')

    def resolve(self, name: str, available: Iterable[str]) -> str | None:
        """The bag topic a configured name refers to (None: absent). Ambiguity is an error."""
        available = list(available)
        if name.startswith('/'):
            return name if name in available else None
        if self.namespace:
            full = self.namespace.rstrip('/') + '/' + name
            return full if full in available else None
        if '/' + name in available:
            return '/' + name
        hits = [a for a in available if a.endswith('/' + name)]
        if len(hits) > 1:
            raise BagReadError(
                f"topic '{name}' is ambiguous in this bag ({', '.join(sorted(hits))}); "
                'give a namespace (--namespace /uav1) or an absolute topic name'
            )
        return hits[0] if hits else None


# --- extraction ----------------------------------------------------------------------------------
def _xyz(v) -> tuple:
    return (v.x, v.y, v.z)


def _xyzw(q) -> tuple:
    return (q.x, q.y, q.z, q.w)


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


_EXTRACT = {
    'geometry_msgs/msg/PoseStamped': lambda m: {
        'position': _xyz(m.pose.position),
        'orientation': _xyzw(m.pose.orientation),
    },
    'geometry_msgs/msg/PoseWithCovarianceStamped': lambda m: {
        'position': _xyz(m.pose.pose.position),
        'orientation': _xyzw(m.pose.pose.orientation),
    },
    'geometry_msgs/msg/TransformStamped': lambda m: {
        'position': _xyz(m.transform.translation),
        'orientation': _xyzw(m.transform.rotation),
    },
    'nav_msgs/msg/Odometry': lambda m: {
        'position': _xyz(m.pose.pose.position),
        'orientation': _xyzw(m.pose.pose.orientation),
        'linear': _xyz(m.twist.twist.linear),
        'angular': _xyz(m.twist.twist.angular),
    },
    'geometry_msgs/msg/PointStamped': lambda m: {'position': _xyz(m.point)},
    'geometry_msgs/msg/TwistStamped': lambda m: {
        'linear': _xyz(m.twist.linear),
        'angular': _xyz(m.twist.angular),
    },
    'geometry_msgs/msg/AccelStamped': lambda m: {
        'linear': _xyz(m.accel.linear),
        'angular': _xyz(m.accel.angular),
    },
    'geometry_msgs/msg/Vector3Stamped': lambda m: {'vector': _xyz(m.vector)},
    'geometry_msgs/msg/QuaternionStamped': lambda m: {'orientation': _xyzw(m.quaternion)},
    'geometry_msgs/msg/WrenchStamped': lambda m: {
        'force': _xyz(m.wrench.force),
        'torque': _xyz(m.wrench.torque),
    },
    'sensor_msgs/msg/Imu': lambda m: {
        'orientation': _xyzw(m.orientation),
        'angular_velocity': _xyz(m.angular_velocity),
        'linear_acceleration': _xyz(m.linear_acceleration),
    },
    'rosgraph_msgs/msg/Clock': lambda m: {'clock': _stamp_s(m.clock)},
}


# The same fields straight from the CDR bytes (vtol_tracking.ros.cdr's layouts): every type
# below is a std_msgs/Header, then ``strings`` more strings, then float64s; rosgraph_msgs/Clock
# is one Time. One struct call instead of a tree of rosbags objects (~30 us a message); bytes
# of any other layout go through rosbags. test_read checks both give the same arrays.
#: msgtype -> (strings after the header, float64s to read, ((field, start, stop), ...))
_LAYOUTS = {
    'geometry_msgs/msg/PoseStamped': (0, 7, (('position', 0, 3), ('orientation', 3, 7))),
    'geometry_msgs/msg/PoseWithCovarianceStamped': (
        0,
        7,
        (('position', 0, 3), ('orientation', 3, 7)),
    ),
    'geometry_msgs/msg/TransformStamped': (1, 7, (('position', 0, 3), ('orientation', 3, 7))),
    # pose 7, its covariance 36, twist 6
    'nav_msgs/msg/Odometry': (
        1,
        49,
        (('position', 0, 3), ('orientation', 3, 7), ('linear', 43, 46), ('angular', 46, 49)),
    ),
    'geometry_msgs/msg/PointStamped': (0, 3, (('position', 0, 3),)),
    'geometry_msgs/msg/TwistStamped': (0, 6, (('linear', 0, 3), ('angular', 3, 6))),
    'geometry_msgs/msg/AccelStamped': (0, 6, (('linear', 0, 3), ('angular', 3, 6))),
    'geometry_msgs/msg/Vector3Stamped': (0, 3, (('vector', 0, 3),)),
    'geometry_msgs/msg/QuaternionStamped': (0, 4, (('orientation', 0, 4),)),
    'geometry_msgs/msg/WrenchStamped': (0, 6, (('force', 0, 3), ('torque', 3, 6))),
    # orientation 4, its covariance 9, angular velocity 3, covariance 9, linear acceleration 3
    'sensor_msgs/msg/Imu': (
        0,
        28,
        (('orientation', 0, 4), ('angular_velocity', 13, 16), ('linear_acceleration', 25, 28)),
    ),
}


def _raw_extractor(msgtype: str):
    """data -> (stamp ns, {field: tuple}) from CDR bytes, or None for bytes not laid out as
    expected (not little-endian XCDR1, too short); None when the type has no fixed layout."""
    if msgtype == 'rosgraph_msgs/msg/Clock':

        def clock(data):
            try:
                ns = cdr.unpack_clock(data)
            except (CdrError, struct.error):
                return None
            return ns, {'clock': ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9}

        return clock
    layout = _LAYOUTS.get(msgtype)
    if layout is None:
        return None
    strings, n, fields = layout
    unpack = cdr.StampedUnpacker(n, strings).unpack

    def extract(data):
        try:
            ns, x = unpack(data)
        except (CdrError, struct.error):
            return None
        return ns, {k: x[a:b] for k, a, b in fields}

    return extract


def _stamp_of(msg):
    """Header stamp (or /clock's time) in ns, None for types without one."""
    h = getattr(msg, 'header', None)
    if h is not None and hasattr(h, 'stamp'):
        return _stamp_ns(h.stamp)
    c = getattr(msg, 'clock', None)
    if c is not None and hasattr(c, 'sec'):
        return _stamp_ns(c)
    return None


def open_reader(path: Path):
    """An open rosbags AnyReader on ``path``; errors say what to do (e.g. repair first)."""
    from rosbags.highlevel import AnyReader

    if not path.exists():
        raise BagReadError(f'{path} does not exist')
    if path.is_dir() and not (path / 'metadata.yaml').exists():
        if any(p.suffix == '.mcap' for p in path.iterdir()):
            raise BagReadError(
                f'{path} has no metadata.yaml: the recorder was probably killed; '
                f'run `vtol-tracking bag repair {path}` first'
            )
        raise BagReadError(f'{path} is not a rosbag2 directory (no metadata.yaml)')
    try:
        reader = AnyReader([path], default_typestore=jazzy_typestore())
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several types; say what failed
        raise BagReadError(f'cannot open {path}: {exc}') from exc
    return reader


def read_bag(
    path, topics: Iterable[str] | Callable | None = None, via_rosbags: bool = False
) -> BagData:
    """Read ``path`` (bag directory or .mcap file).

    ``topics`` (bag names; None = all) are deserialized into full series; every other topic
    still gets its times (``t`` from the CDR header stamp when the type starts with one), so
    the topic table (rates, gaps) covers the whole bag at little cost. ``topics`` may also be a
    function of the bag's topic names (a list) that returns them.

    The types of the module table are read straight from their CDR bytes; ``via_rosbags``
    deserializes every message with rosbags instead (the same arrays, slower: a reference).
    """
    path = Path(path)
    reader = open_reader(path)
    try:
        infos: dict[str, TopicInfo] = {}
        for c in reader.connections:
            prev = infos.get(c.topic)
            qos = tuple(getattr(c.ext, 'offered_qos_profiles', ()) or ())
            infos[c.topic] = TopicInfo(
                c.topic,
                c.msgtype,
                (prev.count if prev else 0) + c.msgcount,
                (prev.offered_qos if prev else ()) + qos,
            )
        if callable(topics):  # chosen from the bag's own topic names, in this one opening
            topics = topics(list(infos))
        wanted = set(infos) if topics is None else {t for t in topics if t in infos}
        stamped = {t: starts_with_stamp(i.msgtype) for t, i in infos.items()}
        raw: dict[str, dict] = {
            t: {'t': [], 't_log': [], 'f': {}, 'extra': [], 'has_stamp': False} for t in infos
        }
        fast = {t: None if via_rosbags else _raw_extractor(infos[t].msgtype) for t in wanted}
        for conn, t_log, data in reader.messages():
            r = raw[conn.topic]
            r['t_log'].append(t_log)
            if conn.topic not in wanted:
                if stamped[conn.topic] and len(data) >= 12:
                    r['t'].append(header_stamp_ns(data))
                    r['has_stamp'] = True
                else:
                    r['t'].append(t_log)
                continue
            got = fast[conn.topic](data) if fast[conn.topic] is not None else None
            if got is not None:
                r['t'].append(got[0])
                r['has_stamp'] = True
                for k, v in got[1].items():
                    r['f'].setdefault(k, []).append(v)
                continue
            msg = reader.deserialize(data, conn.msgtype)
            st = _stamp_of(msg)
            r['t'].append(t_log if st is None else st)
            r['has_stamp'] = st is not None
            fn = _EXTRACT.get(conn.msgtype)
            if fn is not None:
                for k, v in fn(msg).items():
                    r['f'].setdefault(k, []).append(v)
            elif conn.msgtype == 'diagnostic_msgs/msg/DiagnosticArray':
                r['extra'].append(
                    {
                        s.name: {kv.key: kv.value for kv in s.values}
                        | {'__level__': int(s.level), '__message__': s.message}
                        for s in msg.status
                    }
                )
            elif conn.msgtype == 'nav_msgs/msg/Path':
                r['extra'].append(msg)
        series = {}
        for topic, r in raw.items():
            s = Series(
                topic,
                infos[topic].msgtype,
                np.asarray(r['t'], dtype=np.int64),
                np.asarray(r['t_log'], dtype=np.int64),
                {k: np.asarray(v, dtype=float) for k, v in r['f'].items()},
                {'has_stamp': r['has_stamp'], 'deserialized': topic in wanted},
            )
            if infos[topic].msgtype == 'diagnostic_msgs/msg/DiagnosticArray':
                s.extra['statuses'] = r['extra']
            elif infos[topic].msgtype == 'nav_msgs/msg/Path' and r['extra']:
                last = r['extra'][-1]
                s.fields['path_t_ns'] = np.asarray(
                    [_stamp_ns(p.header.stamp) for p in last.poses], dtype=np.int64
                )
                s.fields['path_position'] = np.asarray(
                    [_xyz(p.pose.position) for p in last.poses], dtype=float
                ).reshape(-1, 3)
            series[topic] = s
        custom, distro = {}, None
        for rd in getattr(reader, 'readers', []):
            meta = getattr(getattr(rd, 'storage', None), 'metadata', None)
            custom = dict(getattr(meta, 'custom', None) or {})
            distro = getattr(meta, 'ros_distro', None)
        return BagData(
            path=path,
            topics=infos,
            series=series,
            start_ns=int(reader.start_time),
            end_ns=int(reader.end_time),
            message_count=int(reader.message_count),
            custom_data=custom,
            ros_distro=distro,
        )
    finally:
        reader.close()


__all__ = [
    'read_bag',
    'open_reader',
    'BagData',
    'Series',
    'TopicInfo',
    'TopicNames',
    'BagReadError',
]
