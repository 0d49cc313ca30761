"""``vtol-tracking inspect``: the report of a bag - topic table and tracking metrics, from the
bag alone.

:func:`bag_report` returns a JSON-ready dict: the topic table (type, count, mean rate, gaps),
the duration and the metrics (settle time of |e| below ``tol``, RMS and max after settling,
final values, thrust/torque ranges, saturation counts, pose gaps, late/missing commands),
computed from the signals :func:`vtol_tracking.bag.series.tracking_series` puts on the pose
stamps. Every metric that cannot be computed is ``None`` and ``absent[name]`` says why. The
metric names that also exist in the offline summary of a simulation
(``vtol_tracking.core.simulate.summarize``) mean the same thing (settle_time_s, final_e_m,
final_ev_mps, final_qe, final_vhat_err_mps, peak_thrust_N, peak_torque_Nm, saturated_steps),
so a recorded run and its offline simulation compare key by key.

:func:`format_report` is the text of one report; :func:`side_by_side` and
:func:`format_side_by_side` put the metrics of several bags in columns (``inspect A B``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core import metrics as core_metrics
from . import series
from .read import BagData, BagReadError, TopicNames


@dataclass(frozen=True)
class ReportOptions:
    """Options of :func:`bag_report` (units in the names).

    tol_m: settle tolerance on |e|. max_thrust_N / max_torque_Nm: actuator limits for counting
    saturated commands (None: use counters from controller/simulator status if any).
    late_after_s: a command arriving later than this after its pose is late (None: one median
    pose period). odom_twist_frame: frame of ground_truth/odom's twist, 'body' (nav_msgs
    convention) or 'world'.
    """

    tol_m: float = 0.05
    names: TopicNames = TopicNames()
    max_thrust_N: float | None = None
    max_torque_Nm: tuple | None = None
    late_after_s: float | None = None
    odom_twist_frame: str = 'body'

    def __post_init__(self):
        if not (self.tol_m > 0 and math.isfinite(self.tol_m)):
            raise ValueError(f'tol must be a positive distance in m, got {self.tol_m}')
        if self.max_thrust_N is not None and not self.max_thrust_N > 0:
            raise ValueError(f'max thrust must be > 0 N, got {self.max_thrust_N}')
        if self.max_torque_Nm is not None:
            if len(self.max_torque_Nm) not in (1, 3) or not all(x > 0 for x in self.max_torque_Nm):
                raise ValueError(
                    f'max torque must be one or three values > 0 N m, got {self.max_torque_Nm}'
                )
        if self.late_after_s is not None and not self.late_after_s > 0:
            raise ValueError(f'late-after must be > 0 s, got {self.late_after_s}')
        if self.odom_twist_frame not in ('body', 'world'):
            raise ValueError(
                f"odom twist frame must be 'body' or 'world', got {self.odom_twist_frame!r}"
            )


def _f(x) -> float | None:
    """A finite float or None (JSON has no NaN)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _final(t, x) -> float | None:
    m = series.finite_rows(x)
    return _f(core_metrics.norms(np.asarray(x)[m])[-1]) if np.any(m) else None


def _after(t, x, t_from, fn) -> float | None:
    m = series.finite_rows(x)
    if not np.any(m) or t_from is None:
        return None
    return _f(fn(np.asarray(t)[m], np.asarray(x)[m], t_from))


def _topic_table(data: BagData) -> list:
    rows = []
    for name in sorted(data.topics):
        info = data.topics[name]
        s = data.series.get(name)
        row = {'name': name, 'type': info.msgtype, 'count': info.count}
        if s is not None and len(s):
            g = series.gaps(s.rel_log(data.start_ns))
            row.update(
                {
                    'rate_hz': _f(g.rate_hz),
                    'median_period_s': _f(g.median_period_s),
                    'largest_gap_s': _f(g.largest_gap_s),
                    'gaps_over_2x_median': g.gaps_over_2x_median,
                    'first_s': _f(s.t_log_ns.min() * 1e-9),
                    'last_s': _f(s.t_log_ns.max() * 1e-9),
                }
            )
        else:
            span = max(1e-9, data.duration_s)
            row.update(
                {
                    'rate_hz': _f((info.count - 1) / span) if info.count > 1 else None,
                    'median_period_s': None,
                    'largest_gap_s': None,
                    'gaps_over_2x_median': None,
                    'first_s': None,
                    'last_s': None,
                }
            )
        rows.append(row)
    return rows


def _status_saturation(data: BagData, roles: dict) -> dict:
    """Counters whose key mentions saturation, from the last controller/simulator status."""
    found = {}
    for role in ('status', 'simulator_status'):
        s = data.series.get(roles.get(role) or '')
        if s is None:
            continue
        for msg in s.extra.get('statuses', [])[-1:]:
            for st_name, values in msg.items():
                for k, v in values.items():
                    if 'satur' in k.lower():
                        try:
                            found[f'{st_name}/{k}'] = int(float(v))
                        except ValueError:
                            pass
    return found


def bag_report(bag, opts: ReportOptions | None = None, **kw) -> dict:
    """Topic table and tracking metrics of ``bag`` (see the module docstring).

    Keyword arguments are :class:`ReportOptions` fields (``tol_m=0.02``, ...), or ``tol`` as a
    short name for ``tol_m``; ``names`` may also be given as a dict of TopicNames fields.
    """
    if 'tol' in kw:
        kw['tol_m'] = kw.pop('tol')
    if isinstance(kw.get('names'), dict):
        kw['names'] = TopicNames(**kw['names'])
    opts = opts or ReportOptions(**kw)
    data, roles = series.load(bag, opts.names)
    absent: dict = {}
    M: dict = {'settle_tol_m': opts.tol_m}
    out = {
        'bag': str(data.path),
        'duration_s': data.duration_s,
        'start_s': data.start_ns * 1e-9,
        'end_s': data.end_ns * 1e-9,
        'message_count': data.message_count,
        'ros_distro': data.ros_distro,
        'custom_data': data.custom_data,
        'topics': _topic_table(data),
        'signals': roles,
        'metrics': M,
        'absent': absent,
    }

    def mark(keys, reason):
        for k in keys:
            M[k] = None
            absent[k] = reason

    E_KEYS = (
        'settle_time_s',
        'initial_e_m',
        'final_e_m',
        'rms_e_after_settle_m',
        'max_e_after_settle_m',
    )
    try:
        s = series.tracking_series(data, roles, opts.odom_twist_frame)
    except BagReadError as exc:
        s = None
        mark(E_KEYS, str(exc))
    M['t0_s'] = s['t0'] if s else None
    t = s['t'] if s else None
    ts = None
    if s is not None and 'e' in s:
        en = core_metrics.norms(s['e'])
        ok = np.isfinite(en)
        if not np.any(ok):
            mark(E_KEYS, 'the reference does not overlap the pose stamps')
        else:
            M['initial_e_m'] = _f(en[ok][0])
            M['final_e_m'] = _f(en[ok][-1])
            ts = core_metrics.settle_time(t[ok], s['e'][ok], opts.tol_m)
            if math.isfinite(ts):
                M['settle_time_s'] = ts
                M['rms_e_after_settle_m'] = _after(t, s['e'], ts, core_metrics.rms_after)
                M['max_e_after_settle_m'] = _after(t, s['e'], ts, core_metrics.max_after)
            else:
                ts = None
                mark(
                    ('settle_time_s', 'rms_e_after_settle_m', 'max_e_after_settle_m'),
                    f'|e| never stays below {opts.tol_m:g} m until the end of the bag',
                )
            M['max_e_m'] = _f(np.nanmax(en))
    elif s is not None:
        mark(
            E_KEYS + ('max_e_m',),
            f'no reference position ({roles.get("reference_pose") or opts.names.reference_pose}'
            ' or a time-stamped reference/path) in the bag',
        )

    # velocity error v~ = v - v_d (ground truth vs reference)
    V_KEYS = ('final_ev_mps', 'rms_ev_after_settle_mps', 'max_ev_after_settle_mps')
    if s is not None and 'ev' in s:
        M['final_ev_mps'] = _final(t, s['ev'])
        M['max_ev_mps'] = (
            _f(np.nanmax(core_metrics.norms(s['ev'])))
            if np.any(series.finite_rows(s['ev']))
            else None
        )
        if ts is not None:
            M['rms_ev_after_settle_mps'] = _after(t, s['ev'], ts, core_metrics.rms_after)
            M['max_ev_after_settle_mps'] = _after(t, s['ev'], ts, core_metrics.max_after)
        else:
            mark(V_KEYS[1:], 'no settle time (see settle_time_s)')
    else:
        why = (
            'no ground truth (ground_truth/odom) in the bag'
            if s is None or 'v' not in s
            else 'no reference velocity (reference/twist) in the bag'
        )
        mark(V_KEYS + ('max_ev_mps',), why)

    # velocity estimate error v_hat - v
    H_KEYS = ('final_vhat_err_mps', 'rms_vhat_err_after_settle_mps', 'max_vhat_err_mps')
    if s is not None and 'vhat' in s and 'v' in s:
        d = s['vhat'] - s['v']
        M['final_vhat_err_mps'] = _final(t, d)
        M['max_vhat_err_mps'] = (
            _f(np.nanmax(core_metrics.norms(d))) if np.any(series.finite_rows(d)) else None
        )
        M['rms_vhat_err_after_settle_mps'] = (
            _after(t, d, ts, core_metrics.rms_after) if ts is not None else None
        )
        if ts is None:
            absent['rms_vhat_err_after_settle_mps'] = 'no settle time (see settle_time_s)'
    else:
        why = (
            'no controller/velocity_estimate in the bag'
            if s is None or 'vhat' not in s
            else 'no ground truth (ground_truth/odom) to compare the estimate with'
        )
        mark(H_KEYS, why)

    # attitude error |q~|
    Q_KEYS = ('final_qe', 'max_qe_after_settle')
    if s is not None and 'qe' in s:
        M['final_qe'] = _final(t, s['qe'])
        M['max_qe'] = (
            _f(np.nanmax(core_metrics.norms(s['qe'])))
            if np.any(series.finite_rows(s['qe']))
            else None
        )
        M['max_qe_after_settle'] = (
            _after(t, s['qe'], ts, core_metrics.max_after) if ts is not None else None
        )
        if ts is None:
            absent['max_qe_after_settle'] = 'no settle time (see settle_time_s)'
    else:
        mark(
            Q_KEYS + ('max_qe',),
            'no controller/attitude_setpoint (or no pose orientation) in the bag',
        )

    # thrust and torque ranges
    w = data.series.get(roles.get('wrench') or '')
    if w is not None and len(w) and 'force' in w:
        T = w['force'][:, 2]
        tau = w['torque']
        M.update(
            {
                'thrust_min_N': _f(T.min()),
                'thrust_max_N': _f(T.max()),
                'peak_thrust_N': _f(T.max()),
                'torque_min_Nm': [_f(x) for x in tau.min(axis=0)],
                'torque_max_Nm': [_f(x) for x in tau.max(axis=0)],
                'peak_torque_Nm': _f(core_metrics.norms(tau).max()),
            }
        )
        if opts.max_thrust_N is not None or opts.max_torque_Nm is not None:
            sat = np.zeros(T.size, dtype=bool)
            if opts.max_thrust_N is not None:
                sat |= T >= opts.max_thrust_N * (1 - 1e-9)
            if opts.max_torque_Nm is not None:
                lim = np.broadcast_to(np.asarray(opts.max_torque_Nm, dtype=float), (3,))
                sat |= np.any(np.abs(tau) >= lim * (1 - 1e-9), axis=1)
            M['saturated_steps'] = int(np.count_nonzero(sat))
            M['saturation_source'] = 'limits'
        else:
            counters = _status_saturation(data, roles)
            if counters:
                M['saturated_steps'] = max(counters.values())
                M['saturation_source'] = 'status: ' + ', '.join(
                    f'{k}={v}' for k, v in counters.items()
                )
            else:
                mark(
                    ('saturated_steps',),
                    'no actuator limits given (--max-thrust/--max-torque) and no '
                    'saturation counter in controller/simulator status',
                )
                M['saturation_source'] = None
    else:
        mark(
            (
                'thrust_min_N',
                'thrust_max_N',
                'peak_thrust_N',
                'torque_min_Nm',
                'torque_max_Nm',
                'peak_torque_Nm',
                'saturated_steps',
            ),
            'no cmd/wrench in the bag',
        )
        M['saturation_source'] = None

    # pose gaps (header stamps) and commands answering poses
    pose = data.series.get(roles.get('pose') or '')
    if pose is not None and len(pose) > 1:
        g = series.gaps(pose.rel(data.start_ns))
        M['pose_rate_hz'] = _f(g.rate_hz)
        M['pose_median_period_s'] = _f(g.median_period_s)
        M['pose_largest_gap_s'] = _f(g.largest_gap_s)
        M['pose_gaps_over_2x_median'] = g.gaps_over_2x_median
    else:
        mark(
            (
                'pose_rate_hz',
                'pose_median_period_s',
                'pose_largest_gap_s',
                'pose_gaps_over_2x_median',
            ),
            'fewer than two pose messages',
        )
    C_KEYS = (
        'commands_missing',
        'commands_late',
        'command_latency_median_s',
        'command_latency_max_s',
    )
    if pose is not None and len(pose) > 1 and w is not None and len(w) > 1:
        t0 = data.start_ns
        gp, gw = series.gaps(pose.rel(t0)), series.gaps(w.rel(t0))
        if gw.median_period_s > gp.median_period_s * 1.01:
            mark(
                C_KEYS,
                f'cmd/wrench is recorded at a lower rate ({gw.rate_hz:.4g} Hz) than pose '
                f'({gp.rate_hz:.4g} Hz), e.g. rate-limited: poses cannot all be matched',
            )
        else:
            cm = series.match_commands(pose.rel(t0), pose.rel_log(t0), w.rel(t0), w.rel_log(t0))
            M['commands_matched'] = cm.matched
            M['commands_missing'] = cm.missing
            src = data.custom_data.get('vtol_tracking.timestamp_source')
            header_time = src == 'header' or (
                src is None
                and np.array_equal(pose.t_log_ns, pose.t_ns)
                and np.array_equal(w.t_log_ns, w.t_ns)
            )
            if header_time:
                mark(
                    C_KEYS[1:],
                    'bag timestamps are header stamps (timestamp_source: header): '
                    'no receive times',
                )
            elif cm.latencies_s.size:
                late_after = opts.late_after_s or gp.median_period_s
                M['late_after_s'] = late_after
                M['commands_late'] = int(np.count_nonzero(cm.latencies_s > late_after))
                M['command_latency_median_s'] = _f(np.median(cm.latencies_s))
                M['command_latency_max_s'] = _f(cm.latencies_s.max())
            else:
                mark(C_KEYS[1:], 'no command carries the stamp of a pose')
    else:
        mark(C_KEYS, 'needs at least two pose and two cmd/wrench messages')
    return out


def format_report(summary: dict) -> str:
    """The text of a :func:`bag_report` dict (what ``vtol-tracking inspect BAG`` prints)."""
    lines = [
        f'bag       : {summary["bag"]}',
        f'duration  : {summary["duration_s"]:.3f} s, {summary["message_count"]} messages'
        f' (start {summary["start_s"]:.6f} s)',
    ]
    lines.append('')
    w = max([len(r['name']) for r in summary['topics']] + [5])
    lines.append(
        f'{"topic":<{w}}  {"type":<38} {"count":>7} {"rate Hz":>9} '
        f'{"max gap s":>10} {"gaps>2x":>7}'
    )
    for r in summary['topics']:
        rate = f'{r["rate_hz"]:.2f}' if r.get('rate_hz') is not None else '-'
        gap = f'{r["largest_gap_s"]:.4f}' if r.get('largest_gap_s') is not None else '-'
        ng = r.get('gaps_over_2x_median')
        lines.append(
            f'{r["name"]:<{w}}  {r["type"]:<38} {r["count"]:>7} {rate:>9} {gap:>10} '
            f'{"-" if ng is None else ng:>7}'
        )
    lines.append('')
    M, A = summary['metrics'], summary['absent']

    def val(k, unit='', fmt='.4g'):
        v = M.get(k)
        if v is None:
            return f'n/a ({A.get(k, "not computed")})'
        if isinstance(v, list):
            return (
                '[' + ', '.join(f'{x:{fmt}}' if x is not None else 'n/a' for x in v) + f']{unit}'
            )
        return f'{v:{fmt}}{unit}' if isinstance(v, float) else f'{v}{unit}'

    tol = M['settle_tol_m']
    lines += [
        f'settle    : |e| < {tol:g} m for good after {val("settle_time_s", " s")}',
        f'|e|       : initial {val("initial_e_m", " m")}, final {val("final_e_m", " m")}, '
        f'after settling RMS {val("rms_e_after_settle_m", " m")}, '
        f'max {val("max_e_after_settle_m", " m")}',
        f'|v~|      : final {val("final_ev_mps", " m/s")}, '
        f'after settling RMS {val("rms_ev_after_settle_mps", " m/s")},'
        f' max {val("max_ev_after_settle_mps", " m/s")}',
        f'|v^ - v|  : final {val("final_vhat_err_mps", " m/s")}, '
        f'max {val("max_vhat_err_mps", " m/s")}',
        f'|q~|      : final {val("final_qe")}, max after settling {val("max_qe_after_settle")}',
        f'thrust    : {val("thrust_min_N", " N")} .. {val("thrust_max_N", " N")}',
        f'torque    : min {val("torque_min_Nm", " N m")}, max {val("torque_max_Nm", " N m")}, '
        f'peak |tau| {val("peak_torque_Nm", " N m")}',
        f'saturated : {val("saturated_steps")}'
        + (f' ({M["saturation_source"]})' if M.get('saturation_source') else ''),
        f'pose      : {val("pose_rate_hz", " Hz")}, '
        f'largest gap {val("pose_largest_gap_s", " s")}, '
        f'{val("pose_gaps_over_2x_median")} gaps > 2x median',
        f'commands  : missing {val("commands_missing")}, late {val("commands_late")}'
        + (f' (> {M["late_after_s"]:.3g} s)' if M.get('late_after_s') else '')
        + f', latency median {val("command_latency_median_s", " s")}, '
        f'max {val("command_latency_max_s", " s")}',
    ]
    return '\n'.join(lines)


# --- several bags --------------------------------------------------------------------------------
#: Where the side-by-side table starts (the order of :func:`format_report`); every other metric
#: any of the reports has follows, in the order the reports give them.
SIDE_BY_SIDE_FIRST = (
    'duration_s',
    'message_count',
    'settle_tol_m',
    'settle_time_s',
    'initial_e_m',
    'final_e_m',
    'rms_e_after_settle_m',
    'max_e_after_settle_m',
    'final_ev_mps',
    'rms_ev_after_settle_mps',
    'max_ev_after_settle_mps',
    'final_vhat_err_mps',
    'max_vhat_err_mps',
    'final_qe',
    'max_qe_after_settle',
    'thrust_min_N',
    'thrust_max_N',
    'torque_min_Nm',
    'torque_max_Nm',
    'peak_torque_Nm',
    'saturated_steps',
    'pose_rate_hz',
    'pose_largest_gap_s',
    'pose_gaps_over_2x_median',
    'commands_missing',
    'commands_late',
    'command_latency_median_s',
    'command_latency_max_s',
)


def side_by_side(reports) -> dict:
    """The metrics of several :func:`bag_report` dicts in columns (JSON-ready).

    Returns ``bags`` (their paths), ``metrics`` {name: [value of each bag]} (``duration_s``
    and ``message_count`` included; None where a bag has no value), ``absent`` {name: [reason
    or None of each bag]} for the metrics some bag lacks, ``topics`` {topic: [message count of
    each bag or None]} and ``reports`` (the dicts themselves).
    """
    reports = list(reports)
    keys = list(SIDE_BY_SIDE_FIRST)
    for r in reports:
        keys += [k for k in r['metrics'] if k not in keys]

    def value(r, k):
        return r.get(k) if k in ('duration_s', 'message_count') else r['metrics'].get(k)

    metrics = {k: [value(r, k) for r in reports] for k in keys}
    metrics = {
        k: v
        for k, v in metrics.items()
        if any(x is not None for x in v) or any(k in r['absent'] for r in reports)
    }
    absent = {
        k: [r['absent'].get(k) for r in reports]
        for k in metrics
        if any(k in r['absent'] for r in reports)
    }
    names = sorted({t['name'] for r in reports for t in r['topics']})
    counts = [{t['name']: t['count'] for t in r['topics']} for r in reports]
    return {
        'bags': [r['bag'] for r in reports],
        'metrics': metrics,
        'absent': absent,
        'topics': {n: [c.get(n) for c in counts] for n in names},
        'reports': reports,
    }


def _cell(v) -> str:
    if v is None:
        return 'n/a'
    if isinstance(v, list):
        return '[' + ', '.join(_cell(x) for x in v) + ']'
    if isinstance(v, float):
        return f'{v:.3f}' if abs(v) >= 1e5 else f'{v:.4g}'  # epoch times keep their ms
    return str(v)


def format_side_by_side(table: dict) -> str:
    """The text of :func:`side_by_side` (what ``vtol-tracking inspect A B`` prints): one column
    per bag, a metric per row (n/a: absent, the reasons below), then message counts per topic
    ('-': not in that bag)."""
    bags = table['bags']
    short = [Path(b).name or str(b) for b in bags]
    heads = short if len(set(short)) == len(short) else [str(b) for b in bags]
    rows = [(k, [_cell(x) for x in v]) for k, v in table['metrics'].items()]
    topic_rows = [
        (n, ['-' if x is None else str(x) for x in v]) for n, v in table['topics'].items()
    ]
    w0 = max([len(k) for k, _ in rows + topic_rows] + [6])
    ws = [
        max([len(h)] + [len(cells[i]) for _, cells in rows + topic_rows])
        for i, h in enumerate(heads)
    ]

    def line(first, cells):
        return f'{first:<{w0}}  ' + '  '.join(f'{c:>{w}}' for c, w in zip(cells, ws))

    out = [f'bag {i + 1}: {b}' for i, b in enumerate(bags)]
    out += ['', line('metric', heads)]
    out += [line(k, cells) for k, cells in rows]
    out += ['', line('topic', heads)]
    out += [line(n, cells) for n, cells in topic_rows]
    notes = [
        f'  {k} ({heads[i]}): {why}'
        for k, whys in table['absent'].items()
        for i, why in enumerate(whys)
        if why
    ]
    if notes:
        out += ['', 'n/a:'] + notes
    return '\n'.join(out)


__all__ = [
    'bag_report',
    'format_report',
    'side_by_side',
    'format_side_by_side',
    'ReportOptions',
]
