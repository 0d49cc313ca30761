"""A bag's signals as numpy series on one time grid, and the helpers that put them there.

:func:`tracking_series` puts a run's signals on the pose stamps (s, from the first pose, or
from 0 for sim-time bags) with the same keys as the offline simulation's ``Trace.series()``
(REP-103 frames):

  t, p, q (pose), p_d (reference/pose interpolated onto t), e = p - p_d, v (ground-truth world
  velocity), v_d (reference/twist), ev = v - v_d, vhat (controller/velocity_estimate), q_d
  (controller/attitude_setpoint), qe (vector part of Q~ = Q_d^-1 Q), omega (imu), omega_d
  (controller/angular_velocity_setpoint), thrust (cmd/wrench force z, N, held), tau (N m,
  body, held). Keys whose topic is absent are missing from the dict.

:func:`load` reads the topics this needs (:func:`resolve_roles` finds them by
:class:`~vtol_tracking.bag.read.TopicNames`). The helpers below are pure numpy: resampling
(:func:`interp`, :func:`hold`, :func:`interp_quat`), the attitude error, inter-message timing
(:func:`gaps`) and matching commands to the poses they answer (:func:`match_commands`).

Quaternions are (x, y, z, w) arrays of shape (N, 4) (geometry_msgs order; the algebra is
vtol_tracking.core.rotation's). Nothing here converts between frame conventions (that is
vtol_tracking.core.frames); rotating a body vector into the world frame *by the vehicle's
attitude* is kinematics, done here. Times are seconds (float64), increasing.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core import rotation
from .read import BagData, BagReadError, TopicNames, read_bag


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


# --- a bag's tracking signals ---------------------------------------------------------------
#: Wall-clock bags (stamps since 1970) get their time origin at the first pose; sim-time bags
#: (stamps from 0) keep 0 so times match the offline simulation.
_WALL_CLOCK_S = 1e8


#: Roles whose messages the summary reads field by field.
_DESERIALIZED = {
    'pose',
    'imu',
    'reference_pose',
    'reference_twist',
    'reference_path',
    'wrench',
    'velocity_estimate',
    'attitude_setpoint',
    'angular_velocity_setpoint',
    'status',
    'simulator_status',
    'odom',
}


def _roles(names: TopicNames) -> dict:
    return {k: getattr(names, k) for k in names.__dataclass_fields__ if k != 'namespace'}


def resolve_roles(data_topics, names: TopicNames) -> dict:
    """role -> bag topic (or None) for every signal of :class:`TopicNames`."""
    return {role: names.resolve(name, data_topics) for role, name in _roles(names).items()}


#: The last few bags :func:`load` read, by path, names and the files' sizes and times: the
#: demo's report and ``inspect`` then ``plot`` read one bag twice.
_LOADED: OrderedDict = OrderedDict()
_LOADED_MAX = 4


def _files_stamp(path: Path):
    """(name, mtime ns, size) of the bag's files: what changes when it is written again."""
    files = sorted(path.iterdir()) if path.is_dir() else [path]
    return tuple((f.name, f.stat().st_mtime_ns, f.stat().st_size) for f in files if f.is_file())


def load(bag, names: TopicNames | None = None) -> tuple[BagData, dict]:
    """Read the topics a tracking summary needs; returns the bag data and role -> topic.

    A bag read again unchanged (same files, sizes and modification times) is not read twice:
    the same BagData comes back, so callers must not modify it.
    """
    names = names or TopicNames()
    try:
        key = (str(bag), names, _files_stamp(Path(bag)))
    except OSError:  # read_bag says what is wrong with the path
        key = None
    if key is not None and key in _LOADED:
        _LOADED.move_to_end(key)
        data, roles = _LOADED[key]
        return data, dict(roles)
    roles: dict = {}

    def wanted(available):
        roles.update(resolve_roles(available, names))
        # deserialize only what the metrics use; the other topics still get their times
        return [t for r, t in roles.items() if t and r in _DESERIALIZED]

    data = read_bag(bag, topics=wanted)
    if key is not None:
        _LOADED[key] = (data, dict(roles))
        while len(_LOADED) > _LOADED_MAX:
            _LOADED.popitem(last=False)
    return data, roles


def time_origin_ns(data: BagData, roles: dict) -> int:
    """0 for sim-time bags (stamps from 0), else the first pose stamp (ns)."""
    pose = data.series.get(roles.get('pose') or '')
    first = int(pose.t_ns.min()) if pose is not None and len(pose) else int(data.start_ns)
    return first if first > _WALL_CLOCK_S * 1e9 else 0


def tracking_series(
    data: BagData, roles: dict, odom_twist_frame: str = 'body', t0_ns: int | None = None
) -> dict:
    """The run's signals on the pose stamps (see the module docstring); raises without a pose.

    ``t`` is in s since ``t0`` (:func:`time_origin_ns` unless given; ``t0`` in the dict, s).
    """
    S = data.series
    pose = S.get(roles.get('pose') or '')
    if pose is None or not len(pose) or 'position' not in pose:
        raise BagReadError(
            f'no pose topic ({roles.get("pose") or "pose"}) with positions in {data.path}'
        )
    if t0_ns is None:
        t0_ns = time_origin_ns(data, roles)
    order = np.argsort(pose.t_ns, kind='stable')
    stamps = pose.t_ns[order]
    keep = np.concatenate(([True], np.diff(stamps) > 0))  # duplicate stamps: keep the first
    idx = order[keep]
    t_abs = pose.rel(t0_ns)[idx]  # "abs" = the grid everything is resampled onto
    out: dict = {'t': t_abs, 't0': t0_ns * 1e-9, 'p': pose['position'][idx]}
    if 'orientation' in pose:
        out['q'] = pose['orientation'][idx]

    def get(role, key):
        s = S.get(roles.get(role) or '')
        if s is None or not len(s) or key not in s:
            return None
        return s

    def rel(s):
        return s.rel(t0_ns)

    ref = get('reference_pose', 'position')
    if ref is not None:
        out['p_d'] = interp(rel(ref), ref['position'], t_abs)
    else:
        path = get('reference_path', 'path_position')
        if (
            path is not None
            and path['path_t_ns'].size > 1
            and np.all(np.diff(path['path_t_ns']) > 0)
        ):
            out['p_d'] = interp((path['path_t_ns'] - t0_ns) / 1e9, path['path_position'], t_abs)
    if 'p_d' in out:
        out['e'] = out['p'] - out['p_d']

    def resample(key, role, fld):
        """out[key] = the role's field at the pose stamps (linear interpolation), if recorded."""
        x = get(role, fld)
        if x is not None:
            out[key] = interp(rel(x), x[fld], t_abs)

    resample('v_d', 'reference_twist', 'linear')
    od = get('odom', 'linear')
    if od is not None:
        v = od['linear']
        if odom_twist_frame == 'body':
            v = rotation.to_world(
                od['orientation'], v
            )  # nav_msgs/Odometry: twist in the child frame
        out['v'] = interp(rel(od), v, t_abs)
        if 'v_d' in out:
            out['ev'] = out['v'] - out['v_d']
    resample('vhat', 'velocity_estimate', 'linear')
    att = get('attitude_setpoint', 'orientation')
    if att is not None:
        out['q_d'] = interp_quat(rel(att), att['orientation'], t_abs)
        if 'q' in out:
            out['qe'] = attitude_error(out['q'], out['q_d'])[:, :3]
    resample('omega', 'imu', 'angular_velocity')
    resample('omega_d', 'angular_velocity_setpoint', 'vector')
    w = get('wrench', 'force')
    if w is not None:
        out['thrust'] = hold(rel(w), w['force'][:, 2], t_abs)
        out['tau'] = hold(rel(w), w['torque'], t_abs)
    return out


__all__ = [
    'load',
    'resolve_roles',
    'time_origin_ns',
    'tracking_series',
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
