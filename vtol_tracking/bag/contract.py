"""The topics a vtol_tracking run publishes (the recorder's default list) and how to subscribe.

Names are relative, so a recorder started in a namespace (``__ns:=/uav1``) records that
vehicle. Frames on every topic are REP-103: world ENU-like (z up), body FLU.

``qos`` is how the recorder subscribes before any publisher has been discovered (afterwards it
adapts to what the publishers offer, see :func:`vtol_tracking.nodes.recorder`):

* ``sensor``: not at all - pose, imu and /clock may come best effort or reliable, so they are
  subscribed at their first publisher, with what it offers.
* ``reliable``: reliable, volatile - matches reliable publishers of any durability.
* ``latched``: reliable, transient local - gets the last sample a transient-local publisher
  holds (reference/path is published once).
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass

QOS_KINDS = ('sensor', 'reliable', 'latched')


@dataclass(frozen=True)
class TopicSpec:
    """One recorded topic: ROS name (relative or absolute), message type, fallback QoS kind."""

    name: str
    msgtype: str
    qos: str = 'reliable'

    def __post_init__(self):
        if not self.name or self.name.endswith('/') or ' ' in self.name:
            raise ValueError(f'topic name {self.name!r} is not a valid ROS topic name')
        if self.msgtype.count('/') != 2:
            raise ValueError(
                f'message type {self.msgtype!r} of topic {self.name!r} must look like '
                "'pkg/msg/Type'"
            )
        if self.qos not in QOS_KINDS:
            raise ValueError(
                f'qos of topic {self.name!r} must be one of {QOS_KINDS}, got {self.qos!r}'
            )


#: The contract of a run (nodes of vtol_tracking and the simulator), in recording order.
CONTRACT: tuple[TopicSpec, ...] = (
    TopicSpec('pose', 'geometry_msgs/msg/PoseStamped', 'sensor'),
    TopicSpec('imu', 'sensor_msgs/msg/Imu', 'sensor'),
    TopicSpec('reference/pose', 'geometry_msgs/msg/PoseStamped'),
    TopicSpec('reference/twist', 'geometry_msgs/msg/TwistStamped'),
    TopicSpec('reference/accel', 'geometry_msgs/msg/AccelStamped'),
    TopicSpec('reference/jerk', 'geometry_msgs/msg/Vector3Stamped'),
    TopicSpec('reference/snap', 'geometry_msgs/msg/Vector3Stamped'),
    TopicSpec('reference/path', 'nav_msgs/msg/Path', 'latched'),
    TopicSpec('cmd/wrench', 'geometry_msgs/msg/WrenchStamped'),
    TopicSpec('controller/velocity_estimate', 'geometry_msgs/msg/TwistStamped'),
    TopicSpec('controller/attitude_setpoint', 'geometry_msgs/msg/QuaternionStamped'),
    TopicSpec('controller/angular_velocity_setpoint', 'geometry_msgs/msg/Vector3Stamped'),
    TopicSpec('controller/position_error', 'geometry_msgs/msg/Vector3Stamped'),
    TopicSpec('controller/status', 'diagnostic_msgs/msg/DiagnosticArray'),
    TopicSpec('simulator/status', 'diagnostic_msgs/msg/DiagnosticArray'),
    TopicSpec('ground_truth/odom', 'nav_msgs/msg/Odometry'),
    TopicSpec('/clock', 'rosgraph_msgs/msg/Clock', 'sensor'),
)

CONTRACT_BY_NAME = {s.name: s for s in CONTRACT}


def is_stream(name: str) -> bool:
    """A topic with one message per step or decimated step of a run (not a status, not the
    latched reference/path): a whole run has its last sample at the run's end."""
    return not any(name == n or name.endswith('/' + n) for n in ('status', 'reference/path'))


#: Rate limits (Hz, by topic glob) of the ``compact`` profile: a 40 s paper run at 500 Hz fits
#: in a few MB (measured in test/bag/test_size.py) and still shows the fast attitude transient.
RATE_PROFILES: dict[str, dict[str, float]] = {
    'full': {},
    'compact': {
        'pose': 100.0,
        'imu': 100.0,
        'cmd/wrench': 100.0,
        'ground_truth/odom': 100.0,
        'controller/*': 100.0,
        'reference/*': 50.0,
        '/clock': 10.0,
    },
}


def lookup(name: str) -> TopicSpec | None:
    """The contract entry for ``name`` (relative as in the contract, or ending in /<name>)."""
    if name in CONTRACT_BY_NAME:
        return CONTRACT_BY_NAME[name]
    for spec in CONTRACT:
        if not spec.name.startswith('/') and name.endswith('/' + spec.name):
            return spec
    return None


def parse_rates(entries, profile: str = 'full') -> tuple[tuple[str, float], ...]:
    """(glob, Hz) pairs: the ``glob=Hz`` entries first (in order), then the profile's table.

    Lookups take the first matching glob (:func:`max_rate`), so an entry overrides the profile
    even where the profile has a broader glob (``reference/path=0`` beats ``reference/*``).
    ``entries`` may also be a mapping glob -> Hz.
    """
    if profile not in RATE_PROFILES:
        raise ValueError(f'profile must be one of {sorted(RATE_PROFILES)}, got {profile!r}')
    if isinstance(entries, dict):
        entries = [f'{g}={hz}' for g, hz in entries.items()]
    user: list[tuple[str, float]] = []
    for entry in entries or ():
        glob, sep, hz = str(entry).partition('=')
        try:
            rate = float(hz)
        except ValueError:
            rate = float('nan')
        if not sep or not glob.strip() or not (rate >= 0.0) or math.isinf(rate):
            raise ValueError(
                f"max_rates entry {entry!r}: expected 'topic_glob=Hz' with Hz >= 0 "
                "(0 = unlimited), e.g. 'reference/*=50'"
            )
        user.append((glob.strip(), rate))
    given = {g for g, _ in user}
    return tuple(user) + tuple(
        (g, hz) for g, hz in RATE_PROFILES[profile].items() if g not in given
    )


def max_rate(table, *names: str) -> float:
    """Rate limit (Hz, 0 = none) for a topic known by any of ``names``: the first matching glob."""
    for glob, hz in table:
        if any(fnmatch.fnmatchcase(n, glob) for n in names):
            return hz
    return 0.0
