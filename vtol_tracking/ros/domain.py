"""Pick an isolated DDS domain: a ROS_DOMAIN_ID reserved by a lock file, localhost-only discovery.

No rclpy import: the launcher and the tests use this before any ROS process starts.
Reservation is an advisory ``flock`` on ``$TMPDIR/vtol_tracking_domains/<id>.lock``, so
parallel runs on one machine (tests, two demos, CI) never share a domain.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from dataclasses import dataclass
from pathlib import Path

#: Fast DDS accepts domain ids 0..232, but on Linux ids above 101 put the participants' ports
#: (7400 + 250 x id + ...) into the ephemeral range (32768..60999), where they can collide with
#: any outgoing connection: the safe range is 0..101. Stay clear of 0 (everyone's default).
DOMAIN_MIN, DOMAIN_MAX = 1, 101


def isolated_env(
    domain_id: int, base: dict | None = None, network: bool = False, dds_profile: bool = True
) -> dict:
    """A copy of ``base`` (default os.environ) for nodes of one run: its own domain, discovery on
    localhost (the subnet with ``network``), and the package's Fast DDS profile unless the user
    has one (:func:`vtol_tracking.ros.dds.profile_env`)."""
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET' if network else 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy; the range above replaces it
    if dds_profile:
        from .dds import profile_env

        env.update(profile_env(env))
    return env


@dataclass
class DomainLease:
    """A reserved domain id; keep the object alive while the domain is in use."""

    domain_id: int
    _fd: int

    def env(self, base: dict | None = None, dds_profile: bool = True) -> dict:
        """:func:`isolated_env` of this domain, localhost only."""
        return isolated_env(self.domain_id, base, dds_profile=dds_profile)

    def release(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> 'DomainLease':
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def reserve_domain(preferred: int | None = None, seed: int | None = None) -> DomainLease:
    """Reserve a free domain id (``preferred`` first, then random order) and return its lease."""
    lock_dir = Path(tempfile.gettempdir()) / 'vtol_tracking_domains'
    lock_dir.mkdir(parents=True, exist_ok=True)
    ids = list(range(DOMAIN_MIN, DOMAIN_MAX + 1))
    random.Random(seed).shuffle(ids)
    if preferred is not None:
        ids.insert(0, int(preferred))
    for domain_id in ids:
        fd = os.open(lock_dir / f'{domain_id}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return DomainLease(domain_id, fd)
    raise RuntimeError(
        f'no free ROS domain id in {DOMAIN_MIN}..{DOMAIN_MAX} (locks in {lock_dir})'
    )
