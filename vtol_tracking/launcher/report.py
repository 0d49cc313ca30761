"""What `vtol-tracking sim` prints: the progress line, the summary, and the bag's report.

A figure that cannot be computed says why, in words (never ``nan``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path


def _f(d: dict, k: str) -> float | None:
    try:
        v = float(d.get(k, 'nan'))
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def dir_size(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.rglob('*') if p.is_file())


def human(n: float) -> str:
    for unit in ('B', 'kB', 'MB', 'GB'):
        if n < 1024 or unit == 'GB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{int(n)} B'
        n /= 1024.0
    return f'{n:.1f} GB'


def clear(tty: bool) -> None:
    if tty:
        sys.stderr.write('\r\033[K')
        sys.stderr.flush()


def progress(m, duration: float, tty: bool) -> None:
    """One line: sim time, a bar, |e| and the real-time factor."""
    t = m.t
    frac = min(1.0, t / duration) if duration > 0 else 0.0
    e, rtf = m.e, m.rtf()
    line = (
        f't = {t:7.2f} / {duration:g} s [{"#" * int(20 * frac):<20}] '
        + (f'|e| = {e:.4f} m  ' if e is not None else '|e| not yet  ')
        + (f'{rtf:.2f}x real time' if rtf is not None else 'starting')
    )
    if tty:
        sys.stderr.write('\r\033[K' + line)
    else:
        sys.stderr.write(line + '\n')
    sys.stderr.flush()


def summary_text(m, duration: float, wall: float, scen=None) -> str:
    """The run's summary from the monitor (controller and simulator status, outputs)."""
    cs = m.ctrl_status
    t_end = _f(cs, 'sim_time_s')
    if t_end is None:
        t_end = m.t
    e_final = _f(cs, 'position_error_m')
    if e_final is None:
        e_final = m.e
    rtf = m.rtf()
    ve = m.velocity_error()
    track = ''
    vtrue = m.vtrue
    if vtrue and scen is not None:
        k = max(vtrue)
        vd = scen.make_trajectory().sample(k * 1e-9).v
        dv = math.sqrt(sum((a - b) ** 2 for a, b in zip(vtrue[k], vd)))
        track = f', |v - v_d| = {dv:.4e} m/s'
    speed = (
        f'{rtf:.2f}x real time'
        if rtf is not None
        else 'real-time factor unknown (no controller output reached the launcher)'
    )
    final = (
        f'|e| = {e_final:.4e} m{track} (ground truth)'
        if e_final is not None
        else 'unknown: no controller/position_error reached the launcher'
    )
    obs = (
        f'|v_hat - v| = {ve[1]:.4e} m/s at t = {ve[0]:.2f} s (v_hat: '
        'controller/velocity_estimate, v: ground_truth/odom)'
        if ve
        else 'unknown: no stamp with both controller/velocity_estimate and ground_truth/odom '
        'reached the launcher'
    )
    pt, pq = _f(cs, 'peak_thrust_N'), _f(cs, 'peak_torque_Nm')
    peaks = (
        f'thrust {pt:.4f} N, |tau| {pq:.4f} N m'
        if pt is not None and pq is not None
        else 'unknown: no controller/status reached the launcher'
    )
    lines = [
        'summary',
        f'simulated : {t_end:.3f} s of {duration:g} s, {speed} '
        f'({wall:.1f} s wall in all, with start and stop)',
        f'final     : {final}',
        f'observer  : {obs}',
        f'peaks     : {peaks}',
    ]
    if cs.get('mode'):
        lines.append(
            f'mode      : {cs["mode"]} ({cs.get("mode_reason", "")}), '
            f'{cs.get("saturated", "0")} steps clipped to the limits'
        )
    ss = m.sim_status
    if ss.get('latency_p50_ms'):
        lines.append(
            f'realtime  : pose->wrench latency p50 {ss["latency_p50_ms"]} ms, '
            f'p99 {ss.get("latency_p99_ms")} ms, late periods {ss.get("late_fraction")}'
        )
    counts = {
        k: cs[k]
        for k in (
            'rejected_nonfinite',
            'rejected_quaternion',
            'rejected_stale',
            'rejected_jump',
            'sync_timeouts',
            'law_errors',
        )
        if cs.get(k, '0') != '0'
    }
    if counts:
        lines.append('controller: ' + ', '.join(f'{k} {v}' for k, v in counts.items()))
    return '\n'.join(lines)


def report_bag(path: Path, settle_tol: float) -> None:
    """The demo's tail: `vtol-tracking inspect` metrics of the bag and the paper's figures."""
    try:
        from ..bag.plot import plot_bag
        from ..bag.report import bag_report as summarize
    except ImportError as exc:  # bag tools need mcap and rosbags
        print(f'report    : skipped ({exc})')
        return
    try:
        m = summarize(path, tol_m=settle_tol)['metrics']

        def fmt(key, unit):
            v = m.get(key)
            return 'absent' if v is None else f'{v:.4g} {unit}'.rstrip()

        print(
            f'inspect   : settle {fmt("settle_time_s", "s")}, final |e| {fmt("final_e_m", "m")}, '
            f'|v~| {fmt("final_ev_mps", "m/s")}, |v_hat - v| {fmt("final_vhat_err_mps", "m/s")}, '
            f'peak thrust {fmt("peak_thrust_N", "N")}'
        )
        figs = plot_bag(path, path / 'figures', frame='paper')
        print(f'figures   : {path / "figures"} ({len(figs)} PNGs, paper frame)')
    except Exception as exc:  # a report failure must not hide the run's result
        print(f'report    : failed: {exc}')
