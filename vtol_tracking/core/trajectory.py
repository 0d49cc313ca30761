"""Reference trajectories with closed-form derivatives up to snap (p, p', p'', p''', p'''').

The paper's law needs p_d and its derivatives up to the fourth (docs/derivation.md §4).
Every family here is closed form; nothing is differentiated numerically.

Frames and units
----------------
Vectors are in whatever world frame the spec is written in (the ROS nodes use REP-103 world,
z up; see :mod:`vtol_tracking.core.frames`). Positions m, time s, angles rad, rates rad/s.

Time
----
``t`` is the caller's clock (s). Each family evaluates at trajectory time ``tau = t - start_time``.
Smooth families (helix, circle, figure_eight, hover) evaluate their closed form for any ``tau``
(also ``tau < 0``). ``waypoints`` holds the first point before its first time and the last point
after its last time, with zero derivatives.

Specs
-----
A spec is a flat mapping of ROS-parameter-typed values (float, list of float, str, bool; ints
accepted where floats are expected) with ``type`` naming the family; see :func:`from_spec` and
:func:`parameter_specs`. Errors raise :class:`TrajectorySpecError` whose message starts with
the offending key, prefixed ``trajectory.``.
"""

from __future__ import annotations

import array
import bisect
import copy
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import TrajectorySpecError
from . import _fastlaw

__all__ = [
    'Reference',
    'TrajectorySpecError',
    'Trajectory',
    'TRAJECTORY_TYPES',
    'from_spec',
    'parameter_specs',
    'extrapolate',
    'extrapolate_fast',
    'velocity_from_samples',
    'velocity_from_samples_fast',
    'ReferenceClock',
]

TRAJECTORY_TYPES: tuple[str, ...] = ('helix', 'circle', 'figure_eight', 'hover', 'waypoints')
WAYPOINT_CONTINUITY: tuple[str, ...] = ('snap', 'stop')
#: 'snap' solves a dense system of 10 (N - 1) unknowns; beyond this it gets slow and large.
MAX_SNAP_WAYPOINTS = 200
_PREFIX = 'trajectory.'


# eq=False: the fields are arrays, so the generated __eq__/__hash__ would be meaningless.
@dataclass(frozen=True, eq=False)
class Reference:
    """Reference sample at time t (s).

    Vectors are np.ndarray shape (3,), in the world frame of the spec (tuples of 3 floats when
    made by a float form: :func:`extrapolate_fast`, :meth:`Trajectory.sample_fast`).
    """

    t: float
    p: np.ndarray  # m
    v: np.ndarray  # m/s     (p_dot)
    a: np.ndarray  # m/s^2   (p_ddot)
    j: np.ndarray  # m/s^3   (p^(3))
    s: np.ndarray  # m/s^4   (p^(4))
    yaw: float = 0.0  # rad (heading; the paper's law is yaw-free)

    def __repr__(self) -> str:
        f = lambda x: np.array2string(np.asarray(x), precision=6)  # noqa: E731
        return (
            f'Reference(t={self.t!r}, p={f(self.p)}, v={f(self.v)}, a={f(self.a)}, '
            f'j={f(self.j)}, s={f(self.s)}, yaw={self.yaw!r})'
        )


def _err(key: str, msg: str) -> TrajectorySpecError:
    k = _PREFIX + key
    return TrajectorySpecError(f'{k}: {msg}', key=k)


def _ref(t: float, flat) -> Reference:
    """Reference from 15 floats (p, v, a, j, s, each xyz); one allocation."""
    b = np.array(flat, dtype=float).reshape(5, 3)
    return Reference(float(t), b[0], b[1], b[2], b[3], b[4])


def _rest(t: float, p: np.ndarray) -> Reference:
    b = np.zeros((5, 3))
    b[0] = p
    return Reference(float(t), b[0], b[1], b[2], b[3], b[4])


# --- spec parsing ----------------------------------------------------------------------------
@dataclass(frozen=True)
class _Param:
    default: object
    description: str
    kind: str  # 'number' | 'vector' (n numbers) | 'list' (any length) | 'choice'
    n: int = 0
    choices: tuple = ()


def _is_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _number(key: str, x) -> float:
    if not _is_number(x):
        raise _err(key, f'expected a number, got {type(x).__name__} {x!r}')
    f = float(x)
    if not math.isfinite(f):
        raise _err(key, f'expected a finite number, got {f!r}')
    return f


def _numbers(key: str, x, n: int = 0) -> list[float]:
    what = f'a list of {n} numbers' if n else 'a flat list of numbers'
    if isinstance(x, np.ndarray):
        if x.ndim != 1:
            raise _err(key, f'expected {what}, got an array of shape {x.shape}')
        x = x.tolist()
    elif not isinstance(x, (list, tuple, array.array)):
        raise _err(key, f'expected {what}, got {type(x).__name__} {x!r}')
    out = []
    for i, e in enumerate(x):
        if isinstance(e, (list, tuple, np.ndarray, array.array)):
            raise _err(
                key,
                f'expected a flat list of numbers (ROS parameters cannot nest), '
                f'element {i} is a {type(e).__name__}',
            )
        if not _is_number(e):
            raise _err(key, f'element {i}: expected a number, got {type(e).__name__} {e!r}')
        f = float(e)
        if not math.isfinite(f):
            raise _err(key, f'element {i}: expected a finite number, got {f!r}')
        out.append(f)
    if n and len(out) != n:
        raise _err(key, f'expected {n} numbers, got {len(out)}')
    return out


def _parse(key: str, p: _Param, x):
    if p.kind == 'number':
        return _number(key, x)
    if p.kind == 'vector':
        return _numbers(key, x, p.n)
    if p.kind == 'list':
        return _numbers(key, x)
    if p.kind == 'choice':
        if not isinstance(x, str) or x not in p.choices:
            raise _err(key, f'expected one of {", ".join(repr(c) for c in p.choices)}, got {x!r}')
        return x
    raise AssertionError(p.kind)


_START_TIME = _Param(0.0, 's; trajectory time is tau = t - start_time', 'number')


# --- base class ------------------------------------------------------------------------------
class Trajectory:
    """A reference family. Build with :func:`from_spec`; ``spec`` is the normalized spec."""

    type_name: str = ''
    _PARAMS: dict[str, _Param] = {}

    def __init__(self, spec: dict):
        self._spec = copy.deepcopy(dict(spec))
        self._t0 = float(spec['start_time'])

    @property
    def spec(self) -> dict:
        """Normalized spec: 'type' plus every key of :func:`parameter_specs` (a copy)."""
        return copy.deepcopy(self._spec)

    def sample(self, t: float) -> Reference:
        """Reference at time t (s)."""
        raise NotImplementedError

    def sample_fast(self, t: float) -> Reference:
        """:meth:`sample` for the control hot path: the same values; the smooth families give
        tuples of 3 floats instead of arrays (no numpy). Pinned to :meth:`sample` by
        ``test_sample_fast_equals_sample``."""
        return self.sample(t)

    def sample_many(self, ts) -> dict:
        """Vectorized :meth:`sample`: {'t': (N,), 'p','v','a','j','s': (N, 3)}."""
        t = np.atleast_1d(np.asarray(ts, dtype=float))
        if t.ndim != 1:
            raise ValueError(f'ts must be 1-D, got shape {t.shape}')
        d = self._many(t - self._t0)  # (5, N, 3)
        return {'t': t, 'p': d[0], 'v': d[1], 'a': d[2], 'j': d[3], 's': d[4]}

    def _many(self, tau: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def duration(self) -> float | None:
        """None: the family never ends (see Waypoints.duration for the bounded one)."""
        return None

    def __repr__(self) -> str:
        return f'{type(self).__name__}({self._spec!r})'


class _Harmonic(Trajectory):
    """Per axis k: p_k = c_k + A_k cos(th_k) + B_k sin(th_k) + r_k tau, th_k = w_k tau + ph_k.

    With P = A cos + B sin and Q = B cos - A sin, the derivatives are exactly
    p' = w Q + r, p'' = -w^2 P, p''' = -w^3 Q, p'''' = w^4 P.
    """

    def _set_axes(self, c, A, B, w, ph, r):
        self._np = [np.array(x, dtype=float) for x in (c, A, B, w, ph, r)]
        ax = []
        for ck, Ak, Bk, wk, phk, rk in zip(*(x.tolist() for x in self._np)):
            osc = Ak != 0.0 or Bk != 0.0
            ax.append((ck, Ak, Bk, wk, phk, rk, wk * wk, wk**3, wk**4, osc))
        self._ax = tuple(ax)

    def sample(self, t: float) -> Reference:
        return _ref(t, self._values(t))

    def sample_fast(self, t: float) -> Reference:
        o = self._values(t)
        return Reference(
            float(t), tuple(o[0:3]), tuple(o[3:6]), tuple(o[6:9]), tuple(o[9:12]), tuple(o[12:15])
        )

    def _values(self, t: float) -> list:
        """p, v, a, j, s at time t (s) as 15 floats."""
        tau = t - self._t0
        out = [0.0] * 15
        for k, (c, A, B, w, ph, r, w2, w3, w4, osc) in enumerate(self._ax):
            if osc:
                th = w * tau + ph
                co = math.cos(th)
                si = math.sin(th)
                P = A * co + B * si
                Q = B * co - A * si
                out[k] = c + P + r * tau
                out[3 + k] = w * Q + r
                out[6 + k] = -w2 * P
                out[9 + k] = -w3 * Q
                out[12 + k] = w4 * P
            else:
                out[k] = c + r * tau
                out[3 + k] = r
        return out

    def _many(self, tau):
        c, A, B, w, ph, r = self._np
        tt = tau[:, None]
        th = tt * w + ph
        co, si = np.cos(th), np.sin(th)
        P = A * co + B * si
        Q = B * co - A * si
        w2 = w * w
        return np.stack([c + P + r * tt, w * Q + r, -w2 * P, -w2 * w * Q, w2 * w2 * P])


# --- smooth families -------------------------------------------------------------------------
class Helix(_Harmonic):
    """x = cx + rx cos(wx tau + phx), y = cy + ry sin(wy tau + phy), z = cz + climb_rate tau.

    The paper's p_d = (10 cos(0.1t+2), 10 sin(0.1t+2.4), t) (z down) is, in REP-103 frames,
    center 0, radius [10, -10], omega [0.1, 0.1], phase [2.0, 2.4], climb_rate -1 (the defaults).
    """

    type_name = 'helix'
    _PARAMS = {
        'center': _Param(
            [0.0, 0.0, 0.0], 'm, world (x, y, z): axis point at tau = 0', 'vector', 3
        ),
        'radius': _Param(
            [10.0, -10.0],
            'm, signed (rx, ry): x = cx + rx cos(wx tau + phx), y = cy + ry sin(wy tau + phy)',
            'vector',
            2,
        ),
        'omega': _Param([0.1, 0.1], 'rad/s (wx, wy)', 'vector', 2),
        'phase': _Param([2.0, 2.4], 'rad (phx, phy)', 'vector', 2),
        'climb_rate': _Param(-1.0, 'm/s along world z: z = cz + climb_rate tau', 'number'),
    }

    def __init__(self, spec):
        super().__init__(spec)
        (rx, ry), (wx, wy), (px, py) = spec['radius'], spec['omega'], spec['phase']
        self._set_axes(
            spec['center'],
            (rx, 0.0, 0.0),
            (0.0, ry, 0.0),
            (wx, wy, 0.0),
            (px, py, 0.0),
            (0.0, 0.0, spec['climb_rate']),
        )


class Circle(_Harmonic):
    """Planar: x = cx + r cos(w tau + ph), y = cy + r sin(w tau + ph), z = cz."""

    type_name = 'circle'
    _PARAMS = {
        'center': _Param([0.0, 0.0, 1.0], 'm, world (x, y, z)', 'vector', 3),
        'radius': _Param(1.0, 'm (signed; negative = half a turn ahead)', 'number'),
        'omega': _Param(0.5, 'rad/s (positive: counter-clockwise seen from +z)', 'number'),
        'phase': _Param(0.0, 'rad, angle at tau = 0', 'number'),
    }

    def __init__(self, spec):
        super().__init__(spec)
        r, w, ph = spec['radius'], spec['omega'], spec['phase']
        self._set_axes(
            spec['center'],
            (r, 0.0, 0.0),
            (0.0, r, 0.0),
            (w, w, 0.0),
            (ph, ph, 0.0),
            (0.0, 0.0, 0.0),
        )


class FigureEight(_Harmonic):
    """Lemniscate of Gerono, planar:
    x = cx + ax sin(w tau), y = cy + ay sin(w tau) cos(w tau) = cy + (ay/2) sin(2 w tau), z = cz.

    Starts at the center (crossing point) heading +x (for ax w > 0); period 2 pi / w;
    extent |x - cx| <= |ax|, |y - cy| <= |ay|/2.
    """

    type_name = 'figure_eight'
    _PARAMS = {
        'center': _Param([0.0, 0.0, 1.0], 'm, world (x, y, z): crossing point', 'vector', 3),
        'amplitude': _Param(
            [2.0, 2.0],
            'm (ax, ay): x = cx + ax sin(w tau), y = cy + ay sin(w tau) cos(w tau)',
            'vector',
            2,
        ),
        'omega': _Param(0.3, 'rad/s; period 2 pi / omega', 'number'),
    }

    def __init__(self, spec):
        super().__init__(spec)
        (ax, ay), w = spec['amplitude'], spec['omega']
        self._set_axes(
            spec['center'],
            (0.0, 0.0, 0.0),
            (ax, 0.5 * ay, 0.0),
            (w, 2.0 * w, 0.0),
            (0.0, 0.0, 0.0),
            (0.0, 0.0, 0.0),
        )


class Hover(Trajectory):
    """Constant position; all derivatives zero."""

    type_name = 'hover'
    _PARAMS = {'position': _Param([0.0, 0.0, 1.0], 'm, world (x, y, z)', 'vector', 3)}

    def __init__(self, spec):
        super().__init__(spec)
        self._p = np.array(spec['position'], dtype=float)
        self._pt = tuple(self._p.tolist())

    def sample(self, t):
        return _rest(t, self._p)

    def sample_fast(self, t):
        z = (0.0, 0.0, 0.0)
        return Reference(float(t), self._pt, z, z, z, z)

    def _many(self, tau):
        out = np.zeros((5, tau.size, 3))
        out[0] = self._p
        return out


# --- waypoints -------------------------------------------------------------------------------
_DEG = 9
_NC = _DEG + 1  # coefficients per segment
# _FALL[r, k] = k! / (k - r)! (0 for k < r): r-th derivative of s^k is _FALL[r, k] s^(k - r).
_FALL = np.array([[math.perm(k, r) for k in range(_NC)] for r in range(_NC)], dtype=float)


def _drow(r: int, x: float) -> np.ndarray:
    """(d/ds)^r s^k / r! at s = x, k = 0..9 (x = -1 or 1)."""
    return np.array(
        [_FALL[r, k] * x ** (k - r) if k >= r else 0.0 for k in range(_NC)]
    ) / math.factorial(r)


# Per segment the polynomial is in s = 2 (tau - tau_i) / h_i - 1, in [-1, 1] (time normalized
# per segment and centred: the monomial basis is far better conditioned on [-1, 1] than [0, 1]).
_LO = [_drow(r, -1.0) for r in range(_NC)]
_HI = [_drow(r, 1.0) for r in range(_NC)]
# Rest-to-rest step on [-1, 1]: 0 -> 1, derivatives 1..4 zero at both ends ('stop' segments).
_SIGMA = (
    np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])(
        np.polynomial.Polynomial([0.5, 0.5])
    )
).coef


def _snap_matrix(h: np.ndarray) -> np.ndarray:
    """System matrix (10 (N-1) square) of the 'snap' spline for segment durations h (s).

    Unknowns: segment i's coefficients c_{i,k} of s^k, s in [-1, 1] over the segment.
    Rows, in order along the path:
      * tau_0: p = P_0 and p^(r) = 0, r = 1..4;
      * each interior knot: p = P_i from both sides, p^(r) continuous for r = 1..8;
      * tau_{N-1}: p = P_{N-1} and p^(r) = 0, r = 1..4.
    C4 interpolation leaves 4 free parameters per interior knot; closing with C5..C8 gives the
    unique degree-9 spline minimizing the integral of |p^(5)|^2 (its natural conditions), so the
    result is C8 (in particular C4) at interior knots. Derivative rows are divided by r! and
    scaled by the knot's time scale, so entries are O(1..126) whatever the time unit.
    """
    m = h.size
    n = _NC * m
    A = np.zeros((n, n))
    row = 0

    def block(i):
        return slice(_NC * i, _NC * (i + 1))

    for r in range(5):  # start: first segment at s = -1
        A[row, block(0)] = _LO[r]
        row += 1
    for i in range(1, m):
        ha, hb = h[i - 1], h[i]
        hm = math.sqrt(ha * hb)
        A[row, block(i - 1)] = _HI[0]  # left segment ends at P_i
        A[row + 1, block(i)] = _LO[0]  # right segment starts at P_i
        row += 2
        for r in range(1, _DEG):  # (2/h)^r d^r/ds^r equal, times (hm/2)^r / r!
            A[row, block(i - 1)] = (hm / ha) ** r * _HI[r]
            A[row, block(i)] = -((hm / hb) ** r) * _LO[r]
            row += 1
    for r in range(5):  # end: last segment at s = 1
        A[row, block(m - 1)] = _HI[r]
        row += 1
    assert row == n
    return A


def _snap_rhs(P: np.ndarray) -> np.ndarray:
    """Right-hand sides (one column per axis) matching :func:`_snap_matrix`'s rows."""
    N = P.shape[0]
    b = np.zeros((_NC * (N - 1), 3))
    b[0] = P[0]
    row = 5
    for i in range(1, N - 1):
        b[row] = P[i]
        b[row + 1] = P[i]
        row += 2 + (_DEG - 1)
    b[row] = P[-1]
    return b


def _snap_system(h: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 'snap' system A c = b for durations h (m,) and points P (m + 1, 3), rows scaled to
    unit 2-norm (one matrix, three right-hand sides: the axes are independent)."""
    A, b = _snap_matrix(h), _snap_rhs(P)
    d = 1.0 / np.linalg.norm(A, axis=1)
    return A * d[:, None], b * d[:, None]


class Waypoints(Trajectory):
    """Piecewise degree-9 polynomial through points P_i at trajectory times tau_i.

    continuity 'stop': each segment rests at both knots (v = a = j = s = 0).
    continuity 'snap': one spline, C4 (in fact C8) at interior knots, at rest at the first and
    last knot; see :func:`_snap_matrix`. Like any high-order interpolating spline it overshoots
    when adjacent segment durations differ a lot: keep them comparable (ratio below ~2) or use
    'stop'. Before tau_0 / after tau_{N-1} the first / last point is held, derivatives zero.
    """

    type_name = 'waypoints'
    _PARAMS = {
        'points': _Param(
            [0.0, 0.0, 1.0, 2.0, 0.0, 1.5, 2.0, 2.0, 1.0],
            'm, world; flat list x0, y0, z0, x1, y1, z1, ... (N >= 2 points)',
            'list',
        ),
        'times': _Param(
            [0.0, 5.0, 10.0],
            's, N strictly increasing trajectory times (relative to start_time), one per point',
            'list',
        ),
        'continuity': _Param(
            'snap',
            "'snap': C4 through all points, at rest only at the ends; "
            "'stop': at rest (v = a = j = s = 0) at every point",
            'choice',
            choices=WAYPOINT_CONTINUITY,
        ),
    }

    @staticmethod
    def _check(spec: dict) -> None:
        pts, times = spec['points'], spec['times']
        if len(pts) % 3 or len(pts) < 6:
            raise _err(
                'points',
                'expected a flat list of 3N numbers with N >= 2 '
                f'(x0, y0, z0, x1, ...), got {len(pts)}',
            )
        n = len(pts) // 3
        if len(times) != n:
            raise _err(
                'times',
                f'expected {n} numbers (one per point of trajectory.points), got {len(times)}',
            )
        for i in range(1, n):
            if not times[i] > times[i - 1]:
                raise _err(
                    'times',
                    f'must be strictly increasing, got times[{i}] = {times[i]!r} '
                    f'after times[{i - 1}] = {times[i - 1]!r}',
                )
        if spec['continuity'] == 'snap' and n > MAX_SNAP_WAYPOINTS:
            raise _err(
                'points',
                f"continuity 'snap' supports at most {MAX_SNAP_WAYPOINTS} "
                f"points, got {n} (use 'stop' or split the path)",
            )

    def __init__(self, spec):
        self._check(spec)
        super().__init__(spec)
        P = np.array(spec['points'], dtype=float).reshape(-1, 3)
        knots = np.array(spec['times'], dtype=float)
        h = np.diff(knots)
        m = h.size
        if spec['continuity'] == 'stop':
            coef = _SIGMA[None, :, None] * (P[1:] - P[:-1])[:, None, :]  # (m, 10, 3)
            coef[:, 0, :] += P[:-1]
        else:
            coef = np.linalg.solve(*_snap_system(h, P)).reshape(m, _NC, 3)
        self._coef = coef  # coefficients of s^k per segment, (m, 10, 3)
        self._P = P
        self._knots = knots
        self._knot_list = knots.tolist()
        self._h = h
        self._g = (2.0 / h).tolist()  # ds/dtau per segment
        # M[i, k, 3 r + c]: coefficient of s^k in d^r p_c / dtau^r on segment i (r = 0..4).
        M = np.zeros((m, _NC, 15))
        for r in range(5):
            scale = (2.0 / h) ** r
            for k in range(_NC - r):
                M[:, k, 3 * r : 3 * r + 3] = coef[:, k + r, :] * (_FALL[r, k + r] * scale)[:, None]
        self._M = M
        self._Mk = np.ascontiguousarray(M.transpose(1, 0, 2))  # (10, m, 15) for sample_many

    def duration(self) -> float | None:
        """End time on the caller's clock: start_time + times[-1] (s); constant afterwards."""
        return self._t0 + self._knot_list[-1]

    def sample(self, t):
        tau = t - self._t0
        kl = self._knot_list
        if tau < kl[0]:
            return _rest(t, self._P[0])
        if tau >= kl[-1]:
            return _rest(t, self._P[-1])
        if not tau == tau:  # nan
            return _ref(t, [math.nan] * 15)
        i = bisect.bisect_right(kl, tau) - 1
        x = (tau - kl[i]) * self._g[i] - 1.0
        S = [1.0] * _NC
        y = 1.0
        for k in range(1, _NC):
            y *= x
            S[k] = y
        b = (np.array(S) @ self._M[i]).reshape(5, 3)
        return Reference(float(t), b[0], b[1], b[2], b[3], b[4])

    def _many(self, tau):
        kn = self._knots
        i = np.clip(np.searchsorted(kn, tau, side='right') - 1, 0, kn.size - 2)
        x = ((tau - kn[i]) * (2.0 / self._h[i]) - 1.0)[:, None]
        Mk = self._Mk
        acc = Mk[_DEG][i]  # (N, 15)
        for k in range(_DEG - 1, -1, -1):  # Horner in s
            acc *= x
            acc += Mk[k][i]
        out = acc.reshape(-1, 5, 3).transpose(1, 0, 2).copy()  # (5, N, 3)
        for mask, p in ((tau < kn[0], self._P[0]), (tau >= kn[-1], self._P[-1])):
            out[:, mask] = 0.0
            out[0, mask] = p
        return out


# --- registry and public functions -----------------------------------------------------------
_FAMILIES: dict[str, type[Trajectory]] = {
    c.type_name: c for c in (Helix, Circle, FigureEight, Hover, Waypoints)
}
assert tuple(_FAMILIES) == TRAJECTORY_TYPES


def _family(type_name) -> type[Trajectory]:
    if not isinstance(type_name, str) or type_name not in _FAMILIES:
        raise _err(
            'type',
            f'unknown trajectory type {type_name!r}; expected one of '
            f'{", ".join(TRAJECTORY_TYPES)}',
        )
    return _FAMILIES[type_name]


def _params(cls: type[Trajectory]) -> dict[str, _Param]:
    return {**cls._PARAMS, 'start_time': _START_TIME}


def parameter_specs(type_name: str) -> dict[str, tuple[object, str]]:
    """key -> (default, description with unit) for one family, without 'type'.

    Defaults are ROS-parameter-typed (float, list[float], str) and together form a valid spec.
    Keys are relative: the ROS parameter is ``trajectory.<key>``.
    """
    cls = _family(type_name)
    return {k: (copy.deepcopy(p.default), p.description) for k, p in _params(cls).items()}


def from_spec(spec: Mapping) -> Trajectory:
    """Build a trajectory from a flat spec; ``spec['type']`` selects the family.

    Missing keys take the defaults of :func:`parameter_specs`. Unknown type, unknown key, wrong
    type or length, non-finite numbers, bad waypoint times or continuity raise
    :class:`TrajectorySpecError` naming the key (``trajectory.<key>``).
    """
    if not isinstance(spec, Mapping):
        raise TrajectorySpecError(
            f'trajectory: expected a mapping of parameters, got {type(spec).__name__}',
            key='trajectory',
        )
    if 'type' not in spec:
        raise _err('type', f'missing; expected one of {", ".join(TRAJECTORY_TYPES)}')
    cls = _family(spec['type'])
    params = _params(cls)
    for k in spec:
        if k != 'type' and k not in params:
            raise _err(
                str(k),
                f'unknown key for trajectory type {cls.type_name!r}; accepted: '
                f'{", ".join(["type", *params])}',
            )
    norm = {'type': cls.type_name}
    for k, p in params.items():
        norm[k] = _parse(k, p, spec[k]) if k in spec else copy.deepcopy(p.default)
    return cls(norm)


def extrapolate(ref: Reference, t: float) -> Reference:
    """4th-order Taylor expansion of ``ref`` to time t (s); snap held. Exact for quartic p."""
    d = t - ref.t
    d2, d3, d4 = d * d / 2.0, d * d * d / 6.0, d**4 / 24.0
    T = np.array(
        [
            [1.0, d, d2, d3, d4],
            [0.0, 1.0, d, d2, d3],
            [0.0, 0.0, 1.0, d, d2],
            [0.0, 0.0, 0.0, 1.0, d],
            [0.0, 0.0, 0.0, 0.0, 1.0],
        ]
    )
    b = T @ np.array((ref.p, ref.v, ref.a, ref.j, ref.s), dtype=float)
    return Reference(float(t), b[0], b[1], b[2], b[3], b[4], ref.yaw)


def velocity_from_samples(prev: Reference, cur: Reference) -> np.ndarray:
    """Estimate cur.v (m/s) from positions and cur's a, j, s; never reads a v field.

    v = (p_k - p_{k-1})/D + a_k D/2 - j_k D^2/6 + s_k D^3/24 with D = t_k - t_{k-1} > 0:
    the backward Taylor expansion of p about t_k, exact for p quartic in time; the error is
    about |p^(5)| D^4 / 120.
    """
    D = cur.t - prev.t
    if not D > 0.0:
        raise ValueError(f'velocity_from_samples: need cur.t > prev.t, got D = {D!r} s')
    return (
        (np.asarray(cur.p, dtype=float) - prev.p) / D
        + cur.a * (D / 2.0)
        - cur.j * (D * D / 6.0)
        + cur.s * (D**3 / 24.0)
    )


# --- float forms (the control hot path) ------------------------------------------------------
def _xyz(v) -> tuple:
    """A 3-vector as a tuple of Python floats (numpy scalars are slow in float arithmetic)."""
    if isinstance(v, np.ndarray):
        return tuple(v.tolist())
    return (float(v[0]), float(v[1]), float(v[2]))


def extrapolate_fast(ref: Reference, t: float) -> Reference:
    """Float form of :func:`extrapolate`: the same expansion on Python floats, no numpy.

    ``ref``'s vectors may be arrays or tuples; the result's vectors are tuples of 3 floats
    (what the law's float form reads). About 3x faster than :func:`extrapolate`;
    ``test_extrapolate_fast_equals_extrapolate`` holds the two to 1e-12. Runs compiled
    (``_claw.extrapolate``, the same doubles) where the law does.
    """
    d = t - ref.t
    claw = _fastlaw._claw
    if claw is not None:
        p, v, a, j, s = claw.extrapolate(d, ref.p, ref.v, ref.a, ref.j, ref.s)
        return Reference(float(t), p, v, a, j, s, ref.yaw)
    d2, d3, d4 = d * d / 2.0, d * d * d / 6.0, d**4 / 24.0
    p1, p2, p3 = _xyz(ref.p)
    v1, v2, v3 = _xyz(ref.v)
    a1, a2, a3 = _xyz(ref.a)
    j1, j2, j3 = _xyz(ref.j)
    s = s1, s2, s3 = _xyz(ref.s)
    return Reference(
        float(t),
        (
            p1 + d * v1 + d2 * a1 + d3 * j1 + d4 * s1,
            p2 + d * v2 + d2 * a2 + d3 * j2 + d4 * s2,
            p3 + d * v3 + d2 * a3 + d3 * j3 + d4 * s3,
        ),
        (
            v1 + d * a1 + d2 * j1 + d3 * s1,
            v2 + d * a2 + d2 * j2 + d3 * s2,
            v3 + d * a3 + d2 * j3 + d3 * s3,
        ),
        (a1 + d * j1 + d2 * s1, a2 + d * j2 + d2 * s2, a3 + d * j3 + d2 * s3),
        (j1 + d * s1, j2 + d * s2, j3 + d * s3),
        s,
        ref.yaw,
    )


def velocity_from_samples_fast(prev_t: float, prev_p, t: float, p, a, j, s) -> tuple:
    """Float form of :func:`velocity_from_samples` on plain numbers: times (s) and 3-tuples
    (positions m, a, j, s of the current sample); returns v (m/s) as a tuple of 3 floats.
    ``test_velocity_from_samples_fast_equals_velocity_from_samples`` holds the two to 1e-12.
    """
    D = t - prev_t
    if not D > 0.0:
        raise ValueError(f'velocity_from_samples: need cur.t > prev.t, got D = {D!r} s')
    c1, c2, c3 = D / 2.0, D * D / 6.0, D**3 / 24.0
    return (
        (p[0] - prev_p[0]) / D + a[0] * c1 - j[0] * c2 + s[0] * c3,
        (p[1] - prev_p[1]) / D + a[1] * c1 - j[1] * c2 + s[1] * c3,
        (p[2] - prev_p[2]) / D + a[2] * c1 - j[2] * c2 + s[2] * c3,
    )


class ReferenceClock:
    """A trajectory on a clock, with ~/start and ~/hold semantics (trajectory generator, and the
    controller's ``reference_source: internal``).

    Trajectory time is ``stamp - shift``: 0 at ``start_s`` (the first tick). :meth:`hold`
    freezes the reference where it is at a stamp (zero derivatives); :meth:`start` resumes (or
    starts, with ``autostart=False``) from where it was held. :meth:`sample` returns the
    Reference at a stamp (s), with ``t`` = the stamp, in the trajectory's own frame.
    """

    def __init__(self, trajectory: Trajectory, start_s: float = 0.0, autostart: bool = True):
        self.trajectory = trajectory
        self.shift = float(start_s)
        self.held = None  # (trajectory time, Reference) while held
        if not autostart:
            self._hold_at(0.0)

    def _hold_at(self, traj_t: float) -> None:
        r = self.trajectory.sample(traj_t)
        z = np.zeros(3)
        self.held = (traj_t, Reference(r.t, r.p.copy(), z, z, z, z, r.yaw))

    def sample(self, stamp_s: float) -> Reference:
        if self.held is not None:
            r = self.held[1]
        else:
            r = self.trajectory.sample(stamp_s - self.shift)
        return Reference(float(stamp_s), r.p, r.v, r.a, r.j, r.s, r.yaw)

    def sample_fast(self, stamp_s: float) -> Reference:
        """:meth:`sample` through :meth:`Trajectory.sample_fast` (the control hot path)."""
        if self.held is not None:
            r = self.held[1]
        else:
            r = self.trajectory.sample_fast(stamp_s - self.shift)
        return Reference(float(stamp_s), r.p, r.v, r.a, r.j, r.s, r.yaw)

    def hold(self, stamp_s: float) -> tuple[bool, str]:
        """Freeze at trajectory time ``stamp_s - shift``; (done, message)."""
        if self.held is not None:
            return False, f'already holding at trajectory time {self.held[0]:.3f} s'
        t = stamp_s - self.shift
        self._hold_at(t)
        p = self.held[1].p
        return True, (
            f'holding from stamp {stamp_s:.3f} s at trajectory time {t:.3f} s, '
            f'p_d = ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m'
        )

    def start(self, stamp_s: float) -> tuple[bool, str]:
        """Run (again) from the held trajectory time at ``stamp_s``; (done, message)."""
        if self.held is None:
            return False, 'already running'
        t_held = self.held[0]
        self.shift = stamp_s - t_held
        self.held = None
        return True, f'running from stamp {stamp_s:.3f} s at trajectory time {t_held:.3f} s'
