"""Pure numpy helpers for bag series: resampling, quaternion algebra, gaps, command matching.

Quaternions are (x, y, z, w) arrays of shape (N, 4) (geometry_msgs order, Hamilton product;
it is the same algebra as the paper's product, see vtol_tracking.core.rotation). Nothing here
converts between frame conventions (that is vtol_tracking.core.frames); rotating a body
vector into the world frame *by the vehicle's attitude* is kinematics, done here.
Times are seconds (float64), increasing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import rotation


# --- quaternions ---------------------------------------------------------------------------------
def attitude_error(q, q_d) -> np.ndarray:
    """Q~ = Q_d^-1 (x) Q per sample (xyzw), the paper's (11); its vector part is q~."""
    return rotation.multiply(rotation.inverse(q_d), q)


# --- resampling ----------------------------------------------------------------------------------
def _clean(t_src, x_src):
    t_src = np.asarray(t_src, dtype=float)
    x_src = np.asarray(x_src, dtype=float)
    if t_src.size and np.any(np.diff(t_src) < 0):
        order = np.argsort(t_src, kind='stable')
        t_src, x_src = t_src[order], x_src[order]
    return t_src, x_src


def interp(t_src, x_src, t, tol: float = 1e-9) -> np.ndarray:
    """Linear interpolation of x_src (N,) or (N, k) onto t; NaN outside [t_src[0], t_src[-1]]."""
    t_src, x_src = _clean(t_src, x_src)
    t = np.asarray(t, dtype=float)
    one = x_src.ndim == 1
    x2 = x_src[:, None] if one else x_src
    out = np.full((t.size, x2.shape[1]), np.nan)
    if t_src.size == 0:
        return out[:, 0] if one else out
    if t_src.size == 1:
        hit = np.abs(t - t_src[0]) <= tol
        out[hit] = x2[0]
    else:
        inside = (t >= t_src[0] - tol) & (t <= t_src[-1] + tol)
        for j in range(x2.shape[1]):
            out[inside, j] = np.interp(t[inside], t_src, x2[:, j])
    return out[:, 0] if one else out


def hold(t_src, x_src, t) -> np.ndarray:
    """Zero-order hold (last sample at or before t) of x_src onto t; NaN before the first one."""
    t_src, x_src = _clean(t_src, x_src)
    t = np.asarray(t, dtype=float)
    idx = np.searchsorted(t_src, t + 1e-12, side='right') - 1
    shape = (t.size,) + x_src.shape[1:]
    out = np.full(shape, np.nan)
    ok = idx >= 0
    out[ok] = x_src[idx[ok]]
    return out


def interp_quat(t_src, q_src, t) -> np.ndarray:
    """Normalized linear interpolation of unit quaternions (hemisphere-aligned) onto t."""
    t_src, q_src = _clean(t_src, q_src)
    q = q_src.copy()
    if q.shape[0] > 1:
        # flip signs so neighbours are on the same hemisphere (q and -q are one attitude)
        dots = np.einsum('ij,ij->i', q[1:], q[:-1])
        flips = np.cumprod(np.where(dots < 0, -1.0, 1.0))
        q[1:] *= flips[:, None]
    out = interp(t_src, q, t)
    n = np.linalg.norm(out, axis=1, keepdims=True)
    with np.errstate(invalid='ignore', divide='ignore'):
        return out / n


# --- timing --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Gaps:
    """Inter-message timing of one topic (s)."""

    count: int
    rate_hz: float | None  # mean rate over the topic's span
    median_period_s: float | None
    largest_gap_s: float | None
    largest_gap_at_s: float | None
    gaps_over_2x_median: int


def gaps(t) -> Gaps:
    """Mean rate, median period, largest gap and the number of gaps longer than 2x the median."""
    t = np.sort(np.asarray(t, dtype=float))
    n = int(t.size)
    if n < 2:
        return Gaps(n, None, None, None, None, 0)
    dt = np.diff(t)
    span = float(t[-1] - t[0])
    med = float(np.median(dt))
    i = int(np.argmax(dt))
    over = int(np.count_nonzero(dt > 2.0 * med)) if med > 0 else 0
    return Gaps(n, (n - 1) / span if span > 0 else None, med, float(dt[i]), float(t[i]), over)


@dataclass(frozen=True)
class CommandMatch:
    """How the commands (wrench) answered the poses they are stamped with.

    missing: poses (except the last) with no command of the same stamp; latencies: receive
    time of the command minus receive time of its pose (s), for the matched ones.
    """

    poses: int
    matched: int
    missing: int
    latencies_s: np.ndarray


def match_commands(pose_stamp, pose_recv, cmd_stamp, cmd_recv, tol: float = 1e-6) -> CommandMatch:
    """Pair each pose with the command carrying its stamp (within tol s)."""
    ps = np.asarray(pose_stamp, dtype=float)
    pr = np.asarray(pose_recv, dtype=float)
    cs = np.asarray(cmd_stamp, dtype=float)
    cr = np.asarray(cmd_recv, dtype=float)
    order = np.argsort(cs, kind='stable')
    cs, cr = cs[order], cr[order]
    n = ps.size
    if n == 0:
        return CommandMatch(0, 0, 0, np.zeros(0))
    if cs.size == 0:
        return CommandMatch(n, 0, max(0, n - 1), np.zeros(0))
    j = np.clip(np.searchsorted(cs, ps), 0, cs.size - 1)
    jm = np.clip(j - 1, 0, cs.size - 1)
    best = np.where(np.abs(cs[jm] - ps) < np.abs(cs[j] - ps), jm, j)
    hit = np.abs(cs[best] - ps) <= tol
    considered = np.ones(n, dtype=bool)
    considered[np.argmax(ps)] = (
        False  # the last pose's answer may come after the recording stopped
    )
    missing = int(np.count_nonzero(considered & ~hit))
    lat = cr[best[hit]] - pr[hit]
    return CommandMatch(n, int(np.count_nonzero(hit)), missing, lat)


def finite_rows(x) -> np.ndarray:
    """Boolean mask of rows with no NaN."""
    x = np.asarray(x, dtype=float)
    return np.isfinite(x) if x.ndim == 1 else np.all(np.isfinite(x), axis=1)


__all__ = [
    'attitude_error',
    'interp',
    'hold',
    'interp_quat',
    'gaps',
    'Gaps',
    'match_commands',
    'CommandMatch',
    'finite_rows',
]
