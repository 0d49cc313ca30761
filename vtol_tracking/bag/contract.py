"""What a run records: the recorded topics of :data:`vtol_tracking.ros.topics.TOPICS` and the
rate-limit profiles.

Names are relative, so a recorder started in a namespace (``__ns:=/uav1``) records that
vehicle. Frames on every topic are REP-103: world ENU-like (z up), body FLU.

``Topic.record`` says how the recorder subscribes before any publisher has been discovered
(afterwards it adapts to what the publishers offer, see :mod:`vtol_tracking.nodes.recorder`):

* ``sensor``: not at all - pose, imu and /clock may come best effort or reliable, so they are
  subscribed at their first publisher, with what it offers.
* ``reliable``: reliable, volatile - matches reliable publishers of any durability.
* ``latched``: reliable, transient local - gets the last sample a transient-local publisher
  holds (reference/path is published once).

No rclpy, no rosbags: the launcher and the tests read this before (or without) ROS.
"""

from __future__ import annotations

import fnmatch
import math

from ..ros import topics
from ..ros.topics import RECORD_KINDS, Topic

#: How the recorder subscribes to a topic before discovery (``Topic.record``).
QOS_KINDS = RECORD_KINDS

#: The contract of a run: the topics recorded by default, in recording order.
CONTRACT: tuple[Topic, ...] = tuple(t for t in topics.TOPICS if t.record is not None)


def lookup(name: str) -> Topic | None:
    """The table's entry for ``name`` (relative as in the table, or ending in /<name>)."""
    return topics.lookup(name)


def is_stream(name: str) -> bool:
    """A topic with one message per step or decimated step of a run (``Topic.stream``: not a
    status, not the latched reference/path): a whole run has its last sample at its end.
    Topics the table does not know are not streams (nothing is known of their rate)."""
    t = topics.lookup(name)
    return bool(t is not None and t.stream)


def _siblings(topic: Topic) -> str:
    """The glob of ``topic`` and its siblings: 'controller/*' for controller/status."""
    return topic.name.rpartition('/')[0] + '/*'


_CONTROLLER_ALL = _siblings(topics.VELOCITY_ESTIMATE)
_REFERENCE_ALL = _siblings(topics.REFERENCE_POSE)

#: Rate limits (Hz, by topic glob) of the ``compact`` profile: a 40 s paper run at 500 Hz fits
#: in a few MB (test/bag/test_report.py checks it) and still shows the fast attitude transient.
RATE_PROFILES: dict[str, dict[str, float]] = {
    'full': {},
    'compact': {
        topics.POSE.name: 100.0,
        topics.IMU.name: 100.0,
        topics.CMD_WRENCH.name: 100.0,
        topics.GROUND_TRUTH_ODOM.name: 100.0,
        _CONTROLLER_ALL: 100.0,
        _REFERENCE_ALL: 50.0,
        topics.CLOCK.name: 10.0,
    },
    # the controller's inputs (pose, imu, reference/*) and its command whole, so that
    # `vtol-tracking replay` reproduces every cmd/wrench of a lockstep run bit for bit; the
    # outputs that are only looked at thinned as in compact
    'replay': {
        topics.GROUND_TRUTH_ODOM.name: 100.0,
        _CONTROLLER_ALL: 100.0,
        topics.CLOCK.name: 10.0,
    },
}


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
