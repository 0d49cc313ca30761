"""Body angular velocity from pose alone (issue 7 section 1b), for setups without a gyro stream.

Theorem 1 assumes a *measured* omega. With ``angular_velocity_source: pose`` the controller is fed
an estimate instead, which is delayed and noisy; :func:`vtol_tracking.core.gains.check_sampling`
accounts for the delay (``angular_velocity_source='pose'``). Nothing here is covered by the
theorem's proof.

Method (paper frames: Q = (q, eta), R(Q) inertial -> body, omega in the paper body frame).
The kinematics (1), q' = 1/2 (eta I + S(q)) omega and eta' = -1/2 q^T omega, are
Q' = 1/2 Q (.) (omega, 0), so a body rate held over dt gives Q_k = Q_{k-1} (.) exp(omega dt / 2)
and

    phi_k = 2 log(Q_{k-1}^{-1} (.) Q_k) = omega dt      (exact for a constant rate)

(:func:`~vtol_tracking.core.rotation.relative_rotation_vector_scalar`; for small angles this is the
familiar omega ~ 2 Im(Q_{k-1}^{-1} (.) Q_k) / dt). The increments are summed into an unwrapped
body angle Phi_k = Phi_{k-1} + phi_k, and the estimate is the slope of the least-squares line
through the last ``window`` samples (t_i, Phi_i), per axis, on the samples' own stamps.

The filter (an FIR least-squares differentiator):

* **delay**: the slope of the line is the rate at the mean stamp of the window, so a rate ramp
  is reported late by ``t_k - mean(t_i)``; with uniform sampling ``(window - 1) h / 2``.
  Default ``window = 4``: 1.5 h = **3.0 ms at 500 Hz, 7.5 ms at 200 Hz**
  (window 2, the plain two-sample difference: 1.0 ms at 500 Hz, 2.5 ms at 200 Hz).
* **noise**: white attitude noise of sigma rad per axis gives a rate noise of
  sigma sqrt(12 / (N (N^2 - 1))) / h per axis (N = window): 0.447 sigma / h for N = 4, e.g.
  0.2 deg at 200 Hz -> 0.31 rad/s.
* **gaps**: uneven stamps enter the fit as they are; a gap longer than ``max_gap`` (default 0.05 s)
  restarts the estimator (the window refills; a rate of omega over a gap of dt is ambiguous once
  |omega| dt > pi, i.e. 63 rad/s at 0.05 s).
* **sign**: each increment takes the shorter of Q and -Q, so sign flips of the pose stream do not
  disturb it.

Until a window holds two samples (at start and after a restart) there is no estimate:
:meth:`AngularRateEstimator.update` returns None and :attr:`~AngularRateEstimator.ready` is False.
The interface (``update(t, Q) -> omega or None``, ``latest()``, ``reset()``) is the one
:class:`vtol_tracking.core.supervisor.Supervisor` takes as ``rate_estimator``.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .rotation import relative_rotation_vector_scalar

#: Default least-squares window (samples) and restart gap (s).
DEFAULT_WINDOW = 4
DEFAULT_MAX_GAP = 0.05


def lsq_slope_weights(window: int, h: float = 1.0) -> np.ndarray:
    """FIR weights c_j with slope = sum_j c_j Phi_{k-j}, j = 0 (newest) .. window-1, period h (s).

    The least-squares slope through ``window`` uniformly spaced samples; sum c_j = 0 and
    sum c_j (-j h) = 1 (a ramp's slope is exact).
    """
    n = _window(window)
    tau = -np.arange(n) * float(h)
    d = tau - tau.mean()
    return d / float(d @ d)


def estimator_delay(window: int, h: float) -> float:
    """Delay (s) of the least-squares rate estimate at uniform period h (s): (window - 1) h / 2."""
    return 0.5 * (_window(window) - 1) * float(h)


def rate_noise_gain(window: int) -> float:
    """Rate noise std per unit of attitude noise std, times h: sqrt(12 / (N (N^2 - 1)))."""
    n = _window(window)
    return math.sqrt(12.0 / (n * (n * n - 1)))


def _window(window) -> int:
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 2:
        raise ValueError(
            f'angular_velocity.window: must be an integer >= 2 samples, got {window!r}'
        )
    return int(window)


class AngularRateEstimator:
    """Body rate omega (rad/s, paper body) from successive attitude samples (see the module).

    Parameters
    ----------
    window : int
        Samples in the least-squares line (>= 2). Delay (window - 1) h / 2 at period h.
    max_gap : float
        s; a sample further than this after the previous one restarts the estimator.

    ``update(t, Q)`` takes the stamp (s, increasing) and the attitude (q, eta) of one sample and
    returns the estimate as a tuple of 3 floats (None until the window holds two samples).
    """

    def __init__(self, window: int = DEFAULT_WINDOW, max_gap: float = DEFAULT_MAX_GAP):
        self.window = _window(window)
        mg = float(max_gap)
        if not (math.isfinite(mg) and mg > 0.0):
            raise ValueError(
                f'angular_velocity.max_gap: must be a finite number > 0 s, got {max_gap!r}'
            )
        self.max_gap = mg
        self.restarts = 0
        self.reset()

    def reset(self) -> None:
        """Forget every sample (the next one starts a new window)."""
        self._t = deque(maxlen=self.window)
        self._Phi = deque(maxlen=self.window)
        self._Q_prev = None
        self._omega = None
        self._delay = 0.0

    @property
    def ready(self) -> bool:
        """True once the window holds two samples (before that there is no estimate)."""
        return len(self._t) >= 2

    def latest(self) -> tuple | None:
        """The latest estimate (rad/s, paper body), or None before the window holds two samples."""
        return self._omega

    @property
    def delay(self) -> float:
        """s: t_newest - mean(t_i) of the current window, the lag of the latest estimate."""
        return self._delay

    def delay_at(self, h: float) -> float:
        """Delay (s) at a uniform period h (s) once the window is full: (window - 1) h / 2."""
        return estimator_delay(self.window, h)

    def update(self, t: float, Q) -> tuple | None:
        """Add the attitude sample Q = (q, eta) stamped t (s); return omega_hat (rad/s, body)
        or None while the window holds fewer than two samples.

        A repeated stamp is ignored (the previous estimate is returned); a stamp earlier than
        the previous one raises ValueError.
        """
        t = float(t)
        Q = (float(Q[0]), float(Q[1]), float(Q[2]), float(Q[3]))
        ts = self._t
        if ts:
            dt = t - ts[-1]
            if not dt >= 0.0:
                raise ValueError(
                    f'attitude sample at t = {t} s is before the previous one ({ts[-1]} s)'
                )
            if dt == 0.0:
                return self._omega
            if dt > self.max_gap:
                self.reset()
                self.restarts += 1
                ts = self._t
        if not ts:
            self._t.append(t)
            self._Phi.append((0.0, 0.0, 0.0))
            self._Q_prev = Q
            return self._omega
        p1, p2, p3 = relative_rotation_vector_scalar(self._Q_prev, Q)
        P1, P2, P3 = self._Phi[-1]
        # keep the unwrapped angle small (the slope ignores offsets)
        if abs(P1) + abs(P2) + abs(P3) > 1e3:
            self._Phi = deque(
                ((a - P1, b - P2, c - P3) for a, b, c in self._Phi), maxlen=self.window
            )
            P1 = P2 = P3 = 0.0
        self._t.append(t)
        self._Phi.append((P1 + p1, P2 + p2, P3 + p3))
        self._Q_prev = Q
        # least-squares slope per axis on stamps relative to the newest (well conditioned)
        n = len(self._t)
        tm = sum(self._t) / n - t
        s_tt = s_t1 = s_t2 = s_t3 = 0.0
        for ti, (a, b, c) in zip(self._t, self._Phi):
            d = ti - t - tm
            s_tt += d * d
            s_t1 += d * a
            s_t2 += d * b
            s_t3 += d * c
        self._omega = (s_t1 / s_tt, s_t2 / s_tt, s_t3 / s_tt)
        self._delay = -tm
        return self._omega
