"""Stamp-keyed input buffers of the controller (no ROS imports: unit-testable).

* :class:`ReferenceAssembler` joins the four reference topics of one trajectory-generator tick
  (``reference/pose``, ``reference/accel``, ``reference/jerk``, ``reference/snap``; identical
  stamps) into one paper-frame :class:`~vtol_tracking.core.trajectory.Reference`. The velocity
  p_dot_d is *estimated* from consecutive samples (``velocity_from_samples``): the controller
  never subscribes to ``reference/twist`` (it only feeds the v_hat diagnostic anyway).
* :class:`ImuBuffer` keeps the latest body rates by stamp.

Both answer "the sample for stamp t" deterministically: the latest sample with stamp <= t
(extrapolated to t with its derivatives when the stamps differ). ``ready(t)`` says whether that
answer is final - some sample with stamp >= t has arrived, and each topic is delivered in
order - which is what lockstep mode waits for instead of racing on arrival order.

Everything here runs on Python floats (no numpy; the references it returns hold tuples of 3
floats): with ``reference_rate`` below ``control_rate`` most steps extrapolate, and the numpy
forms cost ~20 us a step (test/ros/test_sync.py pins these to them).
"""

from __future__ import annotations

from collections import deque

from ..core import frames
from ..core.trajectory import Reference, extrapolate_fast, velocity_from_samples_fast

POSE, ACCEL, JERK, SNAP = range(4)
_ZERO3 = (0.0, 0.0, 0.0)


def _floats3(v) -> tuple:
    return (float(v[0]), float(v[1]), float(v[2]))


class ReferenceAssembler:
    """Assemble reference samples by stamp (int ns); keep the complete ones in stamp order."""

    def __init__(self, maxlen: int = 4096, max_partial: int = 256):
        self._partial: dict = {}  # ns -> [p, yaw, a, j, s]
        self._ready: deque = deque(maxlen=maxlen)  # (ns, paper Reference)
        self._prev = None  # (t s, p) of the previous complete sample, REP-103
        self._no_v_ns = None  # stamp of the first sample, which has no previous one for its v
        self._max_partial = max_partial
        self.last_ns = -1  # stamp of the newest finished sample (complete, or refused)
        self.completed = 0
        self.refused = 0  # finished samples with a refused component (never looked up)
        self.dropped = 0  # incomplete samples given up (a component was lost)

    def __len__(self) -> int:
        return len(self._ready)

    def add(self, ns: int, slot: int, value, yaw: float = 0.0, refused: bool = False) -> bool:
        """Add one component (tuple of 3 floats, REP-103 world) of the sample at ``ns``.

        Returns True when this completed the sample. Components of samples older than the
        newest finished one are ignored (duplicates from a transient-local replay). A
        ``refused`` component (non-finite: the caller counted it) still counts as arrived, so
        the sample finishes when its last component comes, as a complete one would, but it is
        never looked up: lockstep moves past it without waiting for ``sync_timeout``, and the
        lookup extrapolates the last good sample.
        """
        if ns <= self.last_ns:
            return False
        entry = self._partial.get(ns)
        if entry is None:
            if len(self._partial) >= self._max_partial:
                self._gc(max(self._partial))
            entry = self._partial[ns] = [None, 0.0, None, None, None, False]
        if slot == POSE:
            entry[0] = value
            entry[1] = yaw
        else:
            entry[slot + 1] = value
        entry[5] = entry[5] or refused
        if entry[0] is None or entry[2] is None or entry[3] is None or entry[4] is None:
            return False
        del self._partial[ns]
        refused = entry[5]
        if refused:
            self.refused += 1
        else:
            self._complete(ns, entry)
        self.last_ns = ns
        if self._partial:
            self._gc(ns)  # anything older that is still incomplete lost a component
        return not refused

    def _gc(self, upto_ns: int) -> None:
        for k in [k for k in self._partial if k <= upto_ns]:
            del self._partial[k]
            self.dropped += 1

    def _complete(self, ns: int, entry) -> None:
        t = ns * 1e-9
        p, yaw, a, j, s, _ = entry
        p, a, j, s = _floats3(p), _floats3(a), _floats3(j), _floats3(s)
        prev = self._prev
        if prev is not None and t > prev[0]:
            v = velocity_from_samples_fast(prev[0], prev[1], t, p, a, j, s)
        else:
            v = _ZERO3
            self._no_v_ns = ns
        self._prev = (t, p)
        self._ready.append(
            (ns, frames.reference_values_ros_to_paper(t, p, v, a, j, s, float(yaw)))
        )
        self.completed += 1

    def ready(self, ns: int) -> bool:
        """The answer of :meth:`lookup` for ``ns`` can no longer change."""
        return self.last_ns >= ns

    def lookup(self, ns: int):
        """(sample stamp ns, paper Reference at ns, vectors as 3-tuples) or None when nothing
        has arrived.

        Uses the latest sample with stamp <= ns, extrapolated to ns when the stamps differ
        (the earliest sample, extrapolated backwards, when all are newer). Samples older than
        that one are discarded: pose stamps only increase. The very first sample has no
        previous one to estimate its p_dot_d from: extrapolated, it takes the forward estimate
        from the next sample when that has arrived (in lockstep it has: ``ready``), else 0.
        """
        r = self._ready
        while len(r) >= 2 and r[1][0] <= ns:
            r.popleft()
        if not r:
            return None
        sns, ref = r[0]
        if sns == ns:
            return sns, ref
        if sns == self._no_v_ns and len(r) >= 2:
            ref = _forward_velocity(ref, r[1][1])
        return sns, extrapolate_fast(ref, ns * 1e-9)


def _forward_velocity(ref: Reference, nxt: Reference) -> Reference:
    """``ref`` with v from the forward Taylor expansion about ref.t reaching ``nxt``'s position:
    v = (p_next - p)/D - a D/2 - j D^2/6 - s D^3/24 (any frame: linear in the samples)."""
    D = nxt.t - ref.t
    c1, c2, c3 = D / 2.0, D * D / 6.0, D**3 / 24.0
    p, q, a, j, s = ref.p, nxt.p, ref.a, ref.j, ref.s
    v = tuple((q[i] - p[i]) / D - a[i] * c1 - j[i] * c2 - s[i] * c3 for i in range(3))
    return Reference(ref.t, p, v, a, j, s, ref.yaw)


class ImuBuffer:
    """Latest body rates (paper body frame) by stamp."""

    def __init__(self, maxlen: int = 256):
        self._buf: deque = deque(maxlen=maxlen)
        self.last_ns = -1

    def add(self, ns: int, omega) -> bool:
        if ns <= self.last_ns:
            return False
        self._buf.append((ns, omega))
        self.last_ns = ns
        return True

    def ready(self, ns: int) -> bool:
        return self.last_ns >= ns

    def latest(self):
        """(stamp, omega) of the newest sample, or None (realtime: the freshest gyro, whatever
        the clock of its source)."""
        return self._buf[-1] if self._buf else None

    def lookup(self, ns: int):
        """(stamp, omega) of the latest sample with stamp <= ns (else the earliest), or None."""
        b = self._buf
        while len(b) >= 2 and b[1][0] <= ns:
            b.popleft()
        return b[0] if b else None


class LockstepGate:
    """Lockstep: pose samples wait, in stamp order, until their inputs' answers are final.

    ``ready(ns)`` says whether every input the step needs has a sample with stamp >= ns (each
    topic arrives in order, so the lookup for ns can no longer change). A sample waits at most
    ``sync_timeout`` s of the caller's wall clock; then it is released anyway (the step uses the
    latest samples, extrapolated) and counted. At most ``max_pending`` samples wait; beyond
    that the oldest is dropped and counted.

    :meth:`offer` and :meth:`poll` return the samples to step now, oldest first, as
    ``(ns, payload, timed_out)``.
    """

    def __init__(self, ready, sync_timeout: float = 2.0, max_pending: int = 64):
        if not sync_timeout > 0:
            raise ValueError(f'sync_timeout: must be > 0 s, got {sync_timeout!r}')
        self.ready = ready
        self.sync_timeout = float(sync_timeout)
        self.max_pending = int(max_pending)
        self._q: deque = deque()  # (ns, payload, wall)
        self.deferred = 0
        self.sync_timeouts = 0
        self.dropped = 0

    def __len__(self) -> int:
        return len(self._q)

    @property
    def last_ns(self) -> int:
        return self._q[-1][0] if self._q else -1

    def offer(self, ns: int, payload, wall: float) -> list:
        """A new pose sample (stamps must increase; the caller drops older ones)."""
        q = self._q
        if not q and self.ready(ns):
            return [(ns, payload, False)]
        self.deferred += 1
        if len(q) >= self.max_pending:
            q.popleft()
            self.dropped += 1
        q.append((ns, payload, wall))
        return self._release()

    def poll(self, wall: float) -> list:
        """On new imu/reference samples and on a timer: what became ready or timed out."""
        out = self._release()
        q = self._q
        if q and wall - q[0][2] >= self.sync_timeout:
            ns, payload, _ = q.popleft()
            self.sync_timeouts += 1
            out.append((ns, payload, True))
            out.extend(self._release())
        return out

    def _release(self) -> list:
        q, ready = self._q, self.ready
        out = []
        while q and ready(q[0][0]):
            ns, payload, _ = q.popleft()
            out.append((ns, payload, False))
        return out

    def clear(self) -> None:
        self._q.clear()
