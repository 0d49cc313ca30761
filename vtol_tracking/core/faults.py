"""The simulator's fault sources (issue 7 section 4): pose, gyro and wind faults, numpy only.

* :class:`FaultConfig` - every fault's parameters, all off by default, validated (errors name
  ``faults.<field>``). Vectors are in REP-103 frames like the rest of the YAML (world ENU,
  body FLU); :meth:`FaultSources.from_config` maps them to the paper frames of the loop.
* :class:`PoseSensor` - turns the true pose at each control step into the measurement available
  at that step: rate decimation, latency (a delay line of whole control periods), dropouts in
  bursts, outliers, position and attitude noise. ``None`` means no new sample at this step.
* :class:`GyroSensor` - white noise, a constant bias and an optional random-walk bias.
* :class:`Wind` - a constant world force plus a first-order Gauss-Markov gust.
* :class:`PoseOutage` - scheduled pose outages (a marker occluded from t0 for d s) over a
  :class:`PoseSensor` or the exact pose: the deterministic dropout of a recovery figure.

Plant-controller mismatch in mass and inertia needs no fault: give ``plant.*`` other values than
``vehicle.*``. First-order motor lag is :class:`vtol_tracking.core.actuators.MotorLag` (separate
module); :func:`vtol_tracking.core.simulate.simulate` takes it as ``actuator=``.

Determinism: each source draws from its own ``numpy.random.Generator``, seeded from
``FaultConfig.seed`` and the source's index (``SeedSequence(seed, spawn_key=(i,))``), and draws a
fixed number of variates per sample whatever is enabled. A run with one seed therefore repeats bit
for bit, and no source's realization depends on how often another one draws, nor on which other
faults of the same source are on.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields
from typing import Mapping, NamedTuple

import numpy as np

from . import frames
from .rotation import exp_scalar, multiply_scalar
from .validate import finite_nonneg, finite_positive, require, vec3

#: spawn_key index of each source's generator.
SOURCE_INDEX = {'pose': 0, 'gyro': 1, 'wind': 2}
_CHUNK = 256  # variates are drawn this many samples at a time (same stream either way)


def source_rng(seed: int, source: str) -> np.random.Generator:
    """The generator of one fault source ('pose', 'gyro', 'wind') for ``seed``."""
    return np.random.default_rng(
        np.random.SeedSequence(int(seed), spawn_key=(SOURCE_INDEX[source],))
    )


def _nonneg(name, value, hi=math.inf, hi_open=False, unit='') -> float:
    """faults.<name> as a finite float in [0, hi] (or [0, hi))."""
    require(not isinstance(value, bool), f'faults.{name}', f'expected a number, got {value!r}')
    v = finite_nonneg(name, value, 'faults')
    ok = v < hi if hi_open else v <= hi
    require(
        ok, f'faults.{name}', f'must be {"<" if hi_open else "<="} {hi:g} {unit}, got {value!r}'
    )
    return v


def _int(name, value, lo, hi) -> int:
    """faults.<name> as an integer in [lo, hi] (an integral float is accepted)."""
    integral = isinstance(value, (int, np.integer)) or (
        isinstance(value, float) and value.is_integer()
    )
    require(
        integral and not isinstance(value, bool),
        f'faults.{name}',
        f'expected an integer, got {value!r}',
    )
    v = int(value)
    require(lo <= v <= hi, f'faults.{name}', f'must be an integer in [{lo}, {hi}], got {value!r}')
    return v


@dataclass(frozen=True)
class FaultConfig:
    """Fault parameters of one simulated run; every field off (zero) by default.

    Pose (the mocap stream):
      pose_position_noise : m, std of white noise per world axis.
      pose_attitude_noise : rad, std per body axis of a small random rotation Q (.) exp(n / 2).
      pose_latency : s, age of a sample when it becomes available; rounded (half up) to whole
        control periods (:attr:`PoseSensor.delay_steps`).
      pose_rate : Hz, capture rate (0 = every control step); captured on the control step at or
        after each capture instant, so a non-integer ratio gives uneven gaps.
      pose_dropout_probability : chance per captured sample that a dropout burst starts.
      pose_dropout_burst : samples lost per burst (>= 1); a burst is never cut short.
      pose_outlier_probability : chance per delivered sample of an outlier.
      pose_outlier_position : m, size of an outlier's position jump (random direction).
      pose_outlier_attitude : rad, angle of an outlier's attitude jump (random axis).
    Gyro:
      gyro_noise : rad/s, std of white noise per body axis per sample.
      gyro_bias : rad/s, constant bias, body FLU (3).
      gyro_bias_random_walk : rad/s/sqrt(s), bias random walk (Wiener) intensity per axis.
    Actuators:
      motor_time_constant : s, first-order lag of the applied thrust and torque behind the
        command (:class:`vtol_tracking.core.actuators.MotorLag`); 0 = none.
    Wind (a world force on the plant, held over each control period):
      wind_force : N, constant, world ENU (3).
      wind_gust_sigma : N, stationary std per world axis of the gust.
      wind_gust_time_constant : s, correlation time of the first-order Gauss-Markov gust
        g' = -g / T + sigma sqrt(2 / T) w (autocorrelation sigma^2 exp(-|lag| / T)).
    seed : int, seeds every source (see the module).
    """

    seed: int = 0
    pose_position_noise: float = 0.0
    pose_attitude_noise: float = 0.0
    pose_latency: float = 0.0
    pose_rate: float = 0.0
    pose_dropout_probability: float = 0.0
    pose_dropout_burst: int = 1
    pose_outlier_probability: float = 0.0
    pose_outlier_position: float = 0.0
    pose_outlier_attitude: float = 0.0
    gyro_noise: float = 0.0
    gyro_bias: tuple = (0.0, 0.0, 0.0)
    gyro_bias_random_walk: float = 0.0
    wind_force: tuple = (0.0, 0.0, 0.0)
    wind_gust_sigma: float = 0.0
    wind_gust_time_constant: float = 1.0
    motor_time_constant: float = 0.0

    #: Units for tables and messages.
    UNITS = {
        'seed': '',
        'pose_position_noise': 'm',
        'pose_attitude_noise': 'rad',
        'pose_latency': 's',
        'pose_rate': 'Hz',
        'pose_dropout_probability': '',
        'pose_dropout_burst': 'samples',
        'pose_outlier_probability': '',
        'pose_outlier_position': 'm',
        'pose_outlier_attitude': 'rad',
        'gyro_noise': 'rad/s',
        'gyro_bias': 'rad/s',
        'gyro_bias_random_walk': 'rad/s/sqrt(s)',
        'wind_force': 'N',
        'wind_gust_sigma': 'N',
        'wind_gust_time_constant': 's',
        'motor_time_constant': 's',
    }

    def __post_init__(self):
        s = object.__setattr__
        s(self, 'seed', _int('seed', self.seed, 0, 2**63 - 1))
        for name in (
            'pose_position_noise',
            'pose_attitude_noise',
            'pose_latency',
            'pose_rate',
            'pose_outlier_position',
            'gyro_noise',
            'gyro_bias_random_walk',
            'wind_gust_sigma',
            'motor_time_constant',
        ):
            s(self, name, _nonneg(name, getattr(self, name)))
        s(
            self,
            'pose_outlier_attitude',
            _nonneg('pose_outlier_attitude', self.pose_outlier_attitude, math.pi, unit='rad'),
        )
        for name in ('pose_dropout_probability', 'pose_outlier_probability'):
            s(self, name, _nonneg(name, getattr(self, name), 1.0, hi_open=True))
        s(
            self,
            'pose_dropout_burst',
            _int('pose_dropout_burst', self.pose_dropout_burst, 1, 10**6),
        )
        s(
            self,
            'wind_gust_time_constant',
            finite_positive('wind_gust_time_constant', self.wind_gust_time_constant, 'faults'),
        )
        s(self, 'gyro_bias', vec3('gyro_bias', self.gyro_bias, 'faults'))
        s(self, 'wind_force', vec3('wind_force', self.wind_force, 'faults'))

    @classmethod
    def from_dict(cls, d: Mapping) -> 'FaultConfig':
        """From the YAML keys under ``faults.`` (the field names); unknown keys are errors."""
        allowed = [f.name for f in fields(cls)]
        unknown = sorted(set(d) - set(allowed))
        if unknown:
            raise ValueError(f'faults.{unknown[0]}: unknown key; expected one of {allowed}')
        return cls(**dict(d))

    def to_dict(self) -> dict:
        return {
            f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
            for f in fields(self)
        }

    @property
    def pose_faulty(self) -> bool:
        """True if any pose fault is on."""
        return bool(
            self.pose_position_noise
            or self.pose_attitude_noise
            or self.pose_latency
            or self.pose_rate
            or self.pose_dropout_probability
            or self.pose_outlier_probability
        )

    @property
    def gyro_faulty(self) -> bool:
        return bool(self.gyro_noise or any(self.gyro_bias) or self.gyro_bias_random_walk)

    @property
    def windy(self) -> bool:
        return bool(any(self.wind_force) or self.wind_gust_sigma)

    @property
    def lagged(self) -> bool:
        return bool(self.motor_time_constant)

    @property
    def enabled(self) -> bool:
        """True if any fault is on."""
        return self.pose_faulty or self.gyro_faulty or self.windy or self.lagged


class PoseSample(NamedTuple):
    """One delivered pose sample: capture step k, its stamp t (s), p (m, world), Q (q, eta)."""

    k: int
    t: float
    p: tuple
    Q: tuple
    outlier: bool = False


class PoseSensor:
    """The pose stream as the controller sees it, one :meth:`measure` call per control step.

    Parameters
    ----------
    config : FaultConfig
    control_rate : float
        Hz, the rate of the calls (the loop's control rate); latency and pose_rate refer to it.

    Attributes: ``delay_steps`` (latency in control periods), ``counts`` (captured, dropped,
    outliers, delivered), ``status`` of the last call: 'ok', 'dropped' (the sample due now was
    lost) or 'none' (no sample due: between captures, or the latency line still filling).
    """

    def __init__(self, config: FaultConfig, control_rate: float):
        c = config
        rate = float(control_rate)
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f'control_rate: must be > 0 Hz, got {control_rate!r}')
        if c.pose_rate > rate * (1.0 + 1e-9):
            raise ValueError(
                f'faults.pose_rate: {c.pose_rate:g} Hz is above the control rate {rate:g} Hz'
            )
        self.config = c
        self.h = 1.0 / rate
        self.delay_steps = int(math.floor(c.pose_latency * rate + 0.5 + 1e-9))  # half up
        self._ratio = c.pose_rate / rate if c.pose_rate > 0.0 else 1.0  # captures per control step
        self._rng = source_rng(c.seed, 'pose')
        self._u = self._n = None
        self._i = _CHUNK
        self._k = 0
        self._burst_left = 0
        self._line = deque()  # (release step, PoseSample or None for a dropped one)
        self.counts = {'captured': 0, 'dropped': 0, 'outliers': 0, 'delivered': 0}
        self.status = 'none'

    @property
    def latency(self) -> float:
        """s: the latency actually applied (whole control periods)."""
        return self.delay_steps * self.h

    def _draws(self):
        # per capture: 2 uniforms (dropout, outlier), 12 normals (outlier direction, axis; noise)
        if self._i == _CHUNK:
            self._u = self._rng.random((_CHUNK, 2)).tolist()
            self._n = self._rng.standard_normal((_CHUNK, 12)).tolist()
            self._i = 0
        i = self._i
        self._i += 1
        return self._u[i], self._n[i]

    def _captures(self, k: int) -> bool:
        if self._ratio == 1.0:
            return True
        # capture instants j / pose_rate, taken on the first control step at or after each
        return k == 0 or math.floor(k * self._ratio + 1e-9) > math.floor(
            (k - 1) * self._ratio + 1e-9
        )

    def _capture(self, k: int, t: float, p, Q):
        c = self.config
        u, n = self._draws()
        self.counts['captured'] += 1
        if self._burst_left > 0:
            self._burst_left -= 1
            return None
        if u[0] < c.pose_dropout_probability:
            self._burst_left = c.pose_dropout_burst - 1
            return None
        outlier = u[1] < c.pose_outlier_probability
        # on floats (one capture per control step: numpy per sample cost more than the loop)
        p1, p2, p3 = map(float, p[0:3])
        Q = tuple(map(float, Q[0:4]))
        if outlier:
            if c.pose_outlier_position:
                a, (n1, n2, n3) = c.pose_outlier_position, n[0:3]
                r = math.sqrt(n1 * n1 + n2 * n2 + n3 * n3)
                p1, p2, p3 = p1 + a * n1 / r, p2 + a * n2 / r, p3 + a * n3 / r
            if c.pose_outlier_attitude:
                a, (n1, n2, n3) = c.pose_outlier_attitude, n[3:6]
                r = math.sqrt(n1 * n1 + n2 * n2 + n3 * n3)
                Q = multiply_scalar(Q, exp_scalar(a * n1 / r, a * n2 / r, a * n3 / r))
        s = c.pose_position_noise
        if s:
            p1, p2, p3 = p1 + s * n[6], p2 + s * n[7], p3 + s * n[8]
        s = c.pose_attitude_noise
        if s:
            Q = multiply_scalar(Q, exp_scalar(s * n[9], s * n[10], s * n[11]))
        return PoseSample(k, t, (p1, p2, p3), Q, outlier)

    def measure(self, t: float, p, Q) -> PoseSample | None:
        """The true pose (p m world, Q (q, eta)) at this step's time t (s) -> the sample
        available now (captured delay_steps earlier), or None."""
        k = self._k
        self._k += 1
        if self._captures(k):
            self._line.append((k + self.delay_steps, self._capture(k, t, p, Q)))
        if self._line and self._line[0][0] <= k:
            sample = self._line.popleft()[1]
            if sample is None:
                self.counts['dropped'] += 1
                self.status = 'dropped'
                return None
            self.counts['delivered'] += 1
            self.counts['outliers'] += sample.outlier
            self.status = 'ok'
            return sample
        self.status = 'none'
        return None


class GyroSensor:
    """Body-rate measurement omega + b + b_rw + n (rad/s), one :meth:`measure` call per sample.

    Parameters
    ----------
    config : FaultConfig
    rate : float
        Hz, rate of the calls (sets the random walk's increment per sample).
    bias : (3,) rad/s or None
        The constant bias in the frame of the omegas passed in (default: config.gyro_bias as is).
    """

    def __init__(self, config: FaultConfig, rate: float, bias=None):
        self.config = config
        self.h = 1.0 / float(rate)
        self.bias = tuple(float(b) for b in (config.gyro_bias if bias is None else bias))
        self.walk = [0.0, 0.0, 0.0]  # rad/s, the random-walk part of the bias
        self._rng = source_rng(config.seed, 'gyro')
        self._n = None
        self._i = _CHUNK
        self._sw = config.gyro_bias_random_walk * math.sqrt(self.h)

    def measure(self, omega) -> tuple:
        """The true rate omega (rad/s, 3) -> the gyro's reading (rad/s, same frame)."""
        if self._i == _CHUNK:
            self._n = self._rng.standard_normal((_CHUNK, 6)).tolist()
            self._i = 0
        n = self._n[self._i]
        self._i += 1
        sig, w, b = self.config.gyro_noise, self.walk, self.bias
        out = tuple(float(omega[i]) + b[i] + w[i] + sig * n[i] for i in range(3))
        if self._sw:
            for i in range(3):
                w[i] += self._sw * n[3 + i]
        return out


class Wind:
    """World force (N) on the plant: constant plus gust, one :meth:`force` call per control period.

    The gust is the exact discretization of the Gauss-Markov process of :class:`FaultConfig`:
    g_{k+1} = a g_k + sigma sqrt(1 - a^2) n_k with a = exp(-h / T), started from its stationary
    law (g_0 ~ N(0, sigma^2)), so its std is sigma and its autocorrelation sigma^2 a^|lag|.

    Parameters
    ----------
    config : FaultConfig
    rate : float
        Hz, rate of the calls.
    force : (3,) N or None
        The constant force in the loop's world frame (default: config.wind_force as is).
    """

    def __init__(self, config: FaultConfig, rate: float, force=None):
        self.config = config
        self.h = 1.0 / float(rate)
        self.constant = tuple(float(f) for f in (config.wind_force if force is None else force))
        sig = config.wind_gust_sigma
        self._a = math.exp(-self.h / config.wind_gust_time_constant)
        self._b = sig * math.sqrt(1.0 - self._a * self._a)
        self._rng = source_rng(config.seed, 'wind')
        self._n = None
        self._i = _CHUNK
        g0 = self._rng.standard_normal(3)
        self.gust = [sig * float(x) for x in g0]

    def force(self) -> tuple:
        """The world force (N) to hold over the next control period; advances the gust."""
        g = self.gust
        out = (self.constant[0] + g[0], self.constant[1] + g[1], self.constant[2] + g[2])
        if self._i == _CHUNK:
            self._n = self._rng.standard_normal((_CHUNK, 3)).tolist()
            self._i = 0
        n = self._n[self._i]
        self._i += 1
        a, b = self._a, self._b
        for i in range(3):
            g[i] = a * g[i] + b * n[i]
        return out


class PoseOutage:
    """The pose stream with scheduled outages: a sample *captured* in any window
    [start, start + duration) is lost; the others come through as from ``sensor``.

    Parameters
    ----------
    windows : sequence of (start, duration)
        s; start >= 0, duration > 0, windows in increasing order and not overlapping.
    sensor : PoseSensor or None
        The stream to cut (its noise, latency and rate stay as they are; it is stepped at every
        call, so its random draws do not depend on the outages). None: the exact pose at every
        control step.

    Same interface as :class:`PoseSensor` (``measure``, ``status``, ``counts``, ``latency``), so
    it goes into :class:`FaultSources` as ``pose``. ``counts['outage']`` counts the samples the
    windows removed. The outage is on the capture stamp: with a capture every control step, the
    last sample before it arrives ``latency`` s after ``start - 1/control_rate``, and the first
    one after it ``latency`` s after ``start + duration``.
    """

    #: s; a stamp this close to a window's edge counts as on it (float sums of grid times).
    EDGE_TOLERANCE = 1e-9

    def __init__(self, windows, sensor: PoseSensor | None = None):
        w = []
        for i, item in enumerate(windows):
            try:
                start, duration = (float(x) for x in item)
            except (TypeError, ValueError):
                raise ValueError(
                    f'outage.windows[{i}]: expected (start s, duration s), got {item!r}'
                ) from None
            require(
                math.isfinite(start) and start >= 0.0,
                f'outage.windows[{i}]',
                f'start must be a finite number >= 0 s, got {start!r}',
            )
            require(
                math.isfinite(duration) and duration > 0.0,
                f'outage.windows[{i}]',
                f'duration must be a finite number > 0 s, got {duration!r}',
            )
            if w and start < w[-1][1]:
                raise ValueError(
                    f'outage.windows[{i}]: starts at {start:g} s, before the previous window '
                    f'ends ({w[-1][1]:g} s)'
                )
            w.append((start, start + duration))
        self.windows = tuple(w)  # (start, end) s
        self.sensor = sensor
        self._k = 0
        self._outage = 0
        self.counts = {'delivered': 0, 'outage': 0}
        if sensor is not None:
            self.counts = {**sensor.counts, 'outage': 0}
        self.status = 'none'

    @property
    def latency(self) -> float:
        """s: the latency of the underlying stream (0 for the exact pose)."""
        return self.sensor.latency if self.sensor is not None else 0.0

    def lost(self, t: float) -> bool:
        """True if a sample captured at t (s) falls in an outage window (edges to within
        EDGE_TOLERANCE, so that start + duration on a grid of control periods is exact)."""
        eps = self.EDGE_TOLERANCE
        return any(a - eps <= t < b - eps for a, b in self.windows)

    def measure(self, t: float, p, Q) -> PoseSample | None:
        """As :meth:`PoseSensor.measure`: the sample available at this step, or None."""
        if self.sensor is not None:
            sample = self.sensor.measure(t, p, Q)
            base, status = self.sensor.counts, self.sensor.status
        else:
            sample = PoseSample(self._k, t, tuple(p[0:3]), tuple(Q[0:4]))
            base, status = {'delivered': self._k + 1}, 'ok'
        self._k += 1
        lost = sample is not None and self.lost(sample.t)
        self._outage += lost
        self.counts = {**base, 'delivered': base['delivered'] - self._outage}
        self.counts['outage'] = self._outage
        if lost:
            self.status = 'dropped'
            return None
        self.status = status
        return sample


@dataclass
class FaultSources:
    """The three sources of one run, built for the loop's frames (None where a source is off)."""

    pose: PoseSensor | PoseOutage | None = None
    gyro: GyroSensor | None = None
    wind: Wind | None = None

    @classmethod
    def from_config(
        cls, config: FaultConfig, control_rate: float, input_frame: str = 'ros'
    ) -> 'FaultSources':
        """Sources for a loop in paper frames stepped at control_rate (Hz).

        input_frame : the frame of the config's vectors: 'ros' (REP-103, as the YAML: gyro_bias
            body FLU, wind_force world ENU; mapped through :mod:`vtol_tracking.core.frames`) or
            'paper' (kept). Noise, gusts and outlier directions are isotropic.
        """
        if input_frame not in ('paper', 'ros'):
            raise ValueError("input_frame must be 'ros' or 'paper'")
        conv = (
            frames.vec_ros_to_paper if input_frame == 'ros' else (lambda v: np.asarray(v, float))
        )
        return cls(
            pose=PoseSensor(config, control_rate) if config.pose_faulty else None,
            gyro=GyroSensor(config, control_rate, conv(config.gyro_bias).tolist())
            if config.gyro_faulty
            else None,
            wind=Wind(config, control_rate, conv(config.wind_force).tolist())
            if config.windy
            else None,
        )
