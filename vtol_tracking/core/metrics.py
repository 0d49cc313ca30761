"""Tracking metrics from sampled series (an offline Trace or a bag): settle time, RMS, peaks.

All functions take a time vector ``t`` (s, increasing) and a series of shape (N,) or (N, 3);
for (N, 3) the Euclidean norm per sample is used.
"""

from __future__ import annotations

import numpy as np


def norms(x) -> np.ndarray:
    """Per-sample Euclidean norm of an (N, 3) series; an (N,) series is returned as |x|."""
    x = np.asarray(x, dtype=float)
    return np.abs(x) if x.ndim == 1 else np.linalg.norm(x, axis=1)


def settle_time(t, x, tol: float) -> float:
    """First time after which |x| stays below ``tol`` for good; nan if it never settles.

    0.0 when it is below tol from the first sample on.
    """
    t = np.asarray(t, dtype=float)
    n = norms(x)
    if n.size == 0:
        return float('nan')
    above = np.nonzero(~(n < tol))[0]
    if above.size == 0:
        return float(t[0])
    last = above[-1]
    if last == n.size - 1:
        return float('nan')
    return float(t[last + 1])


def rms_after(t, x, t0: float) -> float:
    """RMS of |x| over samples with t >= t0 (nan when there are none)."""
    t = np.asarray(t, dtype=float)
    n = norms(x)[t >= t0]
    return float(np.sqrt(np.mean(n * n))) if n.size else float('nan')


def max_after(t, x, t0: float) -> float:
    """Max of |x| over samples with t >= t0 (nan when there are none)."""
    t = np.asarray(t, dtype=float)
    n = norms(x)[t >= t0]
    return float(n.max()) if n.size else float('nan')


def value_at(t, x, t_query: float) -> float:
    """|x| at the sample nearest to t_query (nan when empty)."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return float('nan')
    i = int(np.argmin(np.abs(t - t_query)))
    return float(norms(x)[i])
