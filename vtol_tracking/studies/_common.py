"""Shared pieces of the studies: controllers by name, worker processes, progress, plots."""

from __future__ import annotations

import math
import multiprocessing as mp
import queue
import sys
import time
import traceback

import numpy as np

from ..core import batch
from ..core.baselines import BatchGeometric, GeometricGains

#: Controller names accepted by the studies (the velocity-free law and the two baselines).
CONTROLLERS = ('velocity-free', 'full-state', 'differentiated')

PLOT_HINT = 'plots need matplotlib: pip install vtol_tracking[plot] (or pass --no-plots)'


def make_controller(name: str, gains, vehicle, n: int, state=None, geometric=None):
    """A batch controller for n runs: 'velocity-free' (state (n, 15) or zeros) or a baseline
    ('full-state', 'differentiated') with ``geometric`` gains (default: matched to ``gains``)."""
    if name == 'velocity-free':
        return batch.BatchVelocityFree(gains, vehicle, n, state)
    if name in ('full-state', 'differentiated'):
        gg = geometric or GeometricGains.matched(gains, vehicle)
        return BatchGeometric(gg, vehicle, n, name)
    raise ValueError(f'--controller: expected one of {CONTROLLERS}, got {name!r}')


def split(n: int, parts: int) -> list:
    """Contiguous [lo, hi) blocks of range(n): part k is [k n / parts, (k + 1) n / parts)."""
    return [((k * n) // parts, ((k + 1) * n) // parts) for k in range(parts)]


class Progress:
    """A one-line progress bar on stderr: fraction done, elapsed and remaining wall time."""

    def __init__(self, label: str, enabled: bool = True, stream=None):
        self.label, self.enabled = label, enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.tty = getattr(self.stream, 'isatty', lambda: False)()
        self._last_decile = -1

    def update(self, frac: float) -> None:
        if not self.enabled:
            return
        frac = min(1.0, max(0.0, frac))
        if not self.tty:  # logs get a line per 10 %
            decile = int(10 * frac + 1e-9)
            if decile == self._last_decile:
                return
            self._last_decile = decile
        el = time.perf_counter() - self.t0
        eta = el * (1.0 - frac) / frac if frac > 0 else math.nan
        bar = '#' * int(30 * frac)
        eta_s = f'{eta:5.0f} s' if eta == eta else '    ? s'
        lead, end = ('\r', '') if self.tty else ('', '\n')
        self.stream.write(
            f'{lead}{self.label} [{bar:<30}] {100 * frac:5.1f} %  elapsed {el:5.0f} s  '
            f'left {eta_s}{end}'
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write('\n')
            self.stream.flush()


def _worker(fn, args, slot, done, results):
    """Process entry: run fn(*args, progress=...) and put (slot, result or error) on results."""
    try:

        def progress(k, total):
            done[slot] = k / total if total else 1.0

        results.put((slot, 'ok', fn(*args, progress=progress)))
    except BaseException:  # report any failure to the parent, which re-raises it
        results.put((slot, 'error', traceback.format_exc()))


def run_parallel(fn, jobs: list, weights: list, progress: Progress | None = None) -> list:
    """Run fn(*job, progress=cb) for each job, one process per job (spawn), in parallel.

    weights give each job's share of the work for the progress bar. A single job runs here,
    in this process. Results come back in job order; a failing job raises RuntimeError.
    """
    total = float(sum(weights)) or 1.0
    if len(jobs) == 1:

        def cb(k, n):
            if progress is not None:
                progress.update(k / n if n else 1.0)

        return [fn(*jobs[0], progress=cb)]
    ctx = mp.get_context('spawn')
    done = ctx.Array('d', len(jobs), lock=False)
    results = ctx.Queue()
    procs = [
        ctx.Process(target=_worker, args=(fn, job, i, done, results), daemon=True)
        for i, job in enumerate(jobs)
    ]
    for p in procs:
        p.start()
    out = [None] * len(jobs)
    pending = len(jobs)
    try:
        while pending:
            try:
                slot, status, value = results.get(timeout=0.25)
            except queue.Empty:
                if not any(p.is_alive() for p in procs):
                    raise RuntimeError('a study worker died without a result') from None
            else:
                if status == 'error':
                    raise RuntimeError(f'study worker {slot} failed:\n{value}')
                out[slot] = value
                done[slot] = 1.0
                pending -= 1
            if progress is not None:
                progress.update(sum(d * w for d, w in zip(done, weights)) / total)
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
            p.join(timeout=5)
    return out


def tilt_deg(Q) -> np.ndarray:
    """Angle (deg) between the body thrust axis and the world vertical, Q (N, 4) paper.

    cos(tilt) = e3 . R(Q)^T e3 = eta^2 - q1^2 - q2^2 + q3^2; 180 deg is upside down.
    """
    Q = np.asarray(Q, dtype=float)
    c = Q[:, 3] ** 2 - Q[:, 0] ** 2 - Q[:, 1] ** 2 + Q[:, 2] ** 2
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
