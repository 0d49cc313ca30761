#!/usr/bin/env python3
"""The realistic run of issue 7 section 6, offline (no ROS): a 1.5 kg quadrotor on a 200 Hz mocap.

config/mocap_200hz.yaml (its vehicle, limits, figure eight, and the gains certified at 200 Hz)
through :func:`vtol_tracking.core.simulate.simulate`, which steps the law through the node's
supervisor (input checks, failsafe modes, the controller's limits). The section 6 faults:

* pose at 200 Hz (the control rate) with 1 mm position and 0.2 deg attitude noise (std per
  axis) and 5 ms latency;
* gyro with 0.005 rad/s white noise and a 0.002 rad/s bias per axis;
* the vehicle 10 % heavier than the controller's model (plant.mass = 1.1 vehicle.mass: a
  payload the controller was not told about).

Four runs (ideal; sensors only; mass only; all of section 6), seeded, and the same table for
each: settle time, RMS position error after settling, RMS torque and thrust, the fraction of
saturated steps, peaks against the limits, the supervisor's modes. The paper's law has no
integral action, so a mass error leaves a steady offset; it is predicted in closed form
(``e_ss``) and "settled" means within 5 cm of it for good. Then the certificate at 200 Hz, and
a 500 ms pose dropout (an outage of the captures in [t_d, t_d + 0.5 s)) at a settled instant,
through the failsafe modes, with what-ifs. ``--figure PATH`` writes the dropout-recovery figure.

    python bench/bench_realistic.py [--duration 60] [--dropout-at 30] [--seed 6]
        [--figure docs/dropout_recovery.png]

Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from vtol_tracking.config import load_scenario  # noqa: E402
from vtol_tracking.core.faults import FaultConfig, FaultSources, PoseOutage  # noqa: E402
from vtol_tracking.core.gains import (  # noqa: E402
    attitude_gain_margins,
    attitude_loop_rates,
    certificate,
    lambda_bound,
    latency_in_periods,
)
from vtol_tracking.core.metrics import norms, rms_after, settle_time  # noqa: E402
from vtol_tracking.core.simulate import simulate  # noqa: E402

CONFIG = REPO / 'config' / 'mocap_200hz.yaml'
MASS_RATIO = 1.1  # plant.mass / vehicle.mass
SETTLE_TOL = 0.05  # m
DROPOUT = 0.5  # s


def sensors(seed: int) -> FaultConfig:
    """The section 6 sensor faults."""
    return FaultConfig(
        seed=seed,
        pose_position_noise=1e-3,
        pose_attitude_noise=math.radians(0.2),
        pose_latency=5e-3,
        gyro_noise=5e-3,
        gyro_bias=(2e-3, 2e-3, 2e-3),
    )


def scenario(mass_ratio: float = 1.0, pose_timeout: float | None = None):
    """mocap_200hz.yaml with plant.mass = mass_ratio * vehicle.mass (and a pose_timeout, s)."""
    sc = load_scenario(CONFIG)
    sc = dataclasses.replace(
        sc, plant=dataclasses.replace(sc.plant, mass=mass_ratio * sc.vehicle.mass)
    )
    if pose_timeout is not None:
        sup = sc.supervisor
        fs = dataclasses.replace(sup.failsafe, pose_timeout=pose_timeout)
        sc = dataclasses.replace(sc, supervisor=dataclasses.replace(sup, failsafe=fs))
    return sc


def steady_offset(sc) -> np.ndarray | None:
    """Closed-form hover offset e_ss (m, ROS world) that a mass error leaves; None: no rest.

    The law asks for (T/m_hat) R_d^T e3 = g_hat e3 - F (paper frame, z down); the plant of mass
    m then accelerates by g e3 - (m_hat/m)(g_hat e3 - F). At rest F = -D e3 with
    D = g m/m_hat - g_hat. F = -k_theta1 tanh(theta) (21), theta_ddot = 0 in (22) and
    psi = xi (34) give tanh(theta_3) = D/k_theta1 and xi_3 = D/k_p, so
    e_3 = xi_3 + theta_3 (15) in the paper frame (down for D > 0): (0, 0, -e_3) in ROS.
    No equilibrium when |D| >= k_theta1 (F saturates first).
    """
    g = sc.gains
    D = sc.plant.gravity * sc.plant.mass / sc.vehicle.mass - sc.vehicle.gravity
    if abs(D) >= g.k_theta1:
        return None
    return np.array([0.0, 0.0, 0.0 - (D / g.k_p + math.atanh(D / g.k_theta1))])  # no -0.0


def sources(faults: FaultConfig | None, rate: float, outage=None) -> FaultSources:
    src = FaultSources.from_config(faults, rate) if faults is not None else FaultSources()
    if outage is not None:
        src.pose = PoseOutage([outage], src.pose)
    return src


def run(sc, duration: float, faults: FaultConfig | None, outage=None):
    t0 = time.perf_counter()
    tr = simulate(sc, duration=duration, faults=sources(faults, sc.control_rate, outage))
    return tr, time.perf_counter() - t0


def tilt_deg(q) -> np.ndarray:
    """Angle (deg) between the body z axis and the world vertical, from (x, y, z, w) rows."""
    s = np.clip(np.hypot(q[:, 0], q[:, 1]), 0.0, 1.0)
    return np.degrees(2.0 * np.arcsin(s))


def saturated_fraction(tr) -> float:
    """The controller's saturated steps over its steps (supervisor counters)."""
    s = tr.supervisor
    return s['saturated'] / s['steps'] if s and s['steps'] else math.nan


def run_metrics(sc, tr, wall: float) -> dict:
    """Figures of one run; RMS, std and means over its second half (every run settles in the
    first; ``late_settle`` says when one does not)."""
    e_ss = steady_offset(sc)
    off = e_ss if e_ss is not None else np.zeros(3)
    ts = settle_time(tr.t, tr.e - off, SETTLE_TOL)
    t_w = 0.5 * float(tr.t[-1])
    after = tr.t >= t_w
    lim = sc.supervisor.limits
    modes, counts = np.unique(tr.mode, return_counts=True)
    return dict(
        e_ss=None if e_ss is None else float(e_ss[2]),
        e_z_mean=float(tr.e[after, 2].mean()),
        settle=ts,
        late_settle=not ts <= t_w,
        window=t_w,
        e_rms=rms_after(tr.t[after], tr.e[after], -math.inf),
        e_rms_ss=rms_after(tr.t[after], (tr.e - off)[after], -math.inf),
        tau_rms=rms_after(tr.t[after], tr.tau[after], -math.inf),
        tau_std=tr.tau[after].std(axis=0),
        T_rms=float(np.sqrt(np.mean(tr.thrust[after] ** 2))),
        T_std=float(tr.thrust[after].std()),
        sat=saturated_fraction(tr),
        sat_plant=float(np.mean(tr.saturated)),
        T_peak=float(tr.thrust.max()),
        T_max=lim.max_thrust,
        tau_peak=np.abs(tr.tau).max(axis=0),
        tau_max=np.array(lim.max_torque),
        modes=', '.join(f'{m} {c}' for m, c in zip(modes, counts)),
        rate_check=f'{tr.supervisor["measured_pose_rate_hz"]:.0f} Hz '
        f'{tr.supervisor["rate_check"]} (needs {tr.supervisor["certified_pose_rate_hz"]:.0f})',
        diverged=tr.diverged_at,
        wall=wall,
    )


def fmt(x, spec='.3g') -> str:
    return '-' if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def table(head, rows, markdown: bool) -> str:
    if markdown:
        out = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
        out += ['| ' + ' | '.join(r) + ' |' for r in rows]
        return '\n'.join(out)
    w = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    out = ['  '.join(h.ljust(w[i]) for i, h in enumerate(head))]
    out += ['  '.join(x.ljust(w[i]) for i, x in enumerate(r)) for r in rows]
    return '\n'.join(out)


def print_runs(results, markdown: bool) -> None:
    head = [
        'run',
        'settle s',
        'e_ss z m (closed form)',
        'mean e_z m',
        'RMS |e| m',
        'RMS |e - e_ss| m',
        'RMS |tau| N m',
        'std tau x,y,z N m',
        'RMS T N',
        'std T N',
        'saturated',
        'peak T / max N',
        'peak |tau_i| / max N m',
        'modes (steps)',
        'measured pose rate',
        'wall s',
    ]
    rows = []
    for name, m in results:
        if m['diverged'] is not None:
            rows.append([name, f'diverged at {m["diverged"]:.2f} s'] + [''] * (len(head) - 2))
            continue
        rows.append(
            [
                name,
                fmt(m['settle'], '.1f') if not m['late_settle'] else 'not within 5 cm',
                fmt(m['e_ss'], '.4f') if m['e_ss'] is not None else 'no rest',
                fmt(m['e_z_mean'], '.4f'),
                fmt(m['e_rms'], '.3g'),
                fmt(m['e_rms_ss'], '.3g'),
                fmt(m['tau_rms'], '.3g'),
                '/'.join(format(x, '.3f') for x in m['tau_std']),
                fmt(m['T_rms'], '.2f'),
                fmt(m['T_std'], '.3f'),
                f'{100 * m["sat"]:.2f} % (plant {100 * m["sat_plant"]:.2f} %)',
                f'{m["T_peak"]:.1f} / {m["T_max"]:g}',
                '/'.join(format(x, '.2f') for x in m['tau_peak'])
                + ' / '
                + '/'.join(format(x, 'g') for x in m['tau_max']),
                m['modes'],
                m['rate_check'],
                f'{m["wall"]:.1f}',
            ]
        )
    print(table(head, rows, markdown))
    t_w = results[0][1]['window']
    if any(m['late_settle'] for _, m in results):
        print(
            "(not within 5 cm: by the window's start, |e - e_ss| had not stayed below 5 cm; with "
            'the mass error the thrust scale m_hat/m also scales the feedforward p_ddot_d of '
            'the figure eight, and the position loop makes up the missing (m/m_hat - 1) '
            'p_ddot_d only through a tracking error)'
        )
    print(
        f'(settle: |e - e_ss| < {SETTLE_TOL * 100:g} cm for good; RMS, std and mean over '
        f't >= {t_w:g} s, after every run has settled; saturated: steps the controller clipped '
        "/ its steps (the plant's own clipping in brackets); tau body FLU)"
    )


def print_certificate(sc, faults: FaultConfig) -> None:
    rate = sc.control_rate
    cert = certificate(sc.gains, sc.vehicle, sc.make_trajectory(), control_rate=rate)
    print(f'certificate at {rate:g} Hz (vehicle model {sc.vehicle.mass:g} kg, gyro source):')
    print(cert.text())
    lam = attitude_loop_rates(sc.gains, sc.vehicle).max()
    L = latency_in_periods(faults.pose_latency, rate)
    gm0 = attitude_gain_margins(sc.gains, sc.vehicle, rate, 'imu')
    gmL = attitude_gain_margins(sc.gains, sc.vehicle, rate, 'imu', None, L)
    delta_d = float(np.max(norms(sc.make_trajectory().sample_many(np.arange(0, 200, 0.01))['a'])))
    Lam = lambda_bound(sc.gains, sc.vehicle, delta_d)
    print(
        f'  h*lambda_max = {lam / rate:.3f} (limit 1.6); gain margin of the sampled attitude '
        f'loop per axis: {", ".join(f"{g:.2f}" for g in gm0)} without latency, '
        f'{", ".join(f"{g:.2f}" for g in gmL)} with the {1e3 * faults.pose_latency:g} ms pose '
        f'latency ({L} period(s); not part of the imu rule)'
    )
    print(
        f'  thrust bound Lambda of (24) = {Lam:.1f} N against limits.max_thrust = '
        f'{sc.supervisor.limits.max_thrust:g} N; Theorem 1 assumes the model mass: the 10 % '
        f'error (plant {MASS_RATIO * sc.vehicle.mass:.3g} kg) is outside it'
    )


def dropout_metrics(tr, t_d: float, d: float, e_ss=None) -> dict:
    """Modes through the outage, the error |e - e_ss| before and after, the recovery times."""
    err = tr.e - (e_ss if e_ss is not None else 0.0)
    n = norms(err)
    pre = (tr.t >= t_d - 5.0) & (tr.t < t_d)
    e_pre = float(np.sqrt(np.mean(n[pre] ** 2)))
    ch = np.nonzero(tr.mode[1:] != tr.mode[:-1])[0] + 1
    changes = [(float(tr.t[i]), str(tr.mode[i])) for i in ch if tr.t[i] > t_d - 1.0]
    hold = next((t for t, m in changes if m == 'HOLD'), math.nan)
    back = next((t for t, m in changes if m == 'TRACKING' and t > hold), math.nan)
    post = tr.t >= t_d
    i_peak = int(np.argmax(np.where(post, n, -1.0)))
    t_peak = float(tr.t[i_peak])
    below = np.nonzero((tr.t > t_peak) & (n <= 2.0 * e_pre))[0]
    t_2x = float(tr.t[below[0]]) if below.size else math.nan
    seg = tr.t >= back if math.isfinite(back) else post
    t5 = settle_time(tr.t[seg], err[seg], SETTLE_TOL)
    win = (tr.t >= t_d) & (tr.t <= (back if math.isfinite(back) else t_d + d) + 1.0)
    return dict(
        e_pre=e_pre,
        changes=changes,
        hold=hold,
        back=back,
        peak=float(n[i_peak]),
        t_peak=t_peak,
        t_2x=t_2x,
        t_5cm=t5,
        tilt=float(tilt_deg(tr.q[win]).max()),
        tau_peak=float(norms(tr.tau[win]).max()),
        sat=int(tr.supervisor['saturated']),
        reinit=int(tr.supervisor['reinitialized']),
    )


def print_dropouts(cases, t_d: float, markdown: bool) -> None:
    head = [
        'case',
        'modes after t_d (s from t_d)',
        'RMS |e - e_ss| 5 s before m',
        'peak |e - e_ss| m (s from t_d)',
        'peak tilt deg',
        'peak |tau| N m',
        'within 2x pre s',
        'within 5 cm for good s',
        'saturated steps (run)',
    ]
    rows = []
    for name, m in cases:
        rows.append(
            [
                name,
                ', '.join(f'{md} {t - t_d:+.3f}' for t, md in m['changes']),
                fmt(m['e_pre'], '.3g'),
                f'{m["peak"]:.3g} ({m["t_peak"] - t_d:+.2f})',
                f'{m["tilt"]:.1f}',
                f'{m["tau_peak"]:.2f}',
                fmt(m['t_2x'] - t_d, '+.2f'),
                fmt(m['t_5cm'] - t_d, '+.2f'),
                str(m['sat']),
            ]
        )
    print(table(head, rows, markdown))


def _hold_spans(tr):
    """(start, end) s of each HOLD stretch of a run."""
    m = np.r_[0, (tr.mode == 'HOLD').astype(int), 0]
    idx = np.nonzero(np.diff(m))[0]
    return [(float(tr.t[a]), float(tr.t[b - 1])) for a, b in zip(idx[::2], idx[1::2])]


def figure(path, runs, t_d: float, sc, after: float = 15.0) -> None:
    """|e| through the recovery (log scale), and tilt, thrust, torque zoomed on the outage.

    runs : [(label, Trace, dropout_metrics)], the first one is the main (blue) run;
    after : s shown after the dropout's start.
    """
    from vtol_tracking.bag.plot import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(
        4, 1, figsize=(11, 11), gridspec_kw={'height_ratios': (1.6, 1, 1, 1)}, layout='constrained'
    )
    ax_e, zoom = axes[0], axes[1:]
    colors = ('tab:blue', 'tab:green', 'k')
    lstyles = ('-', '-', '--')
    main_label, main, mm = runs[0]
    lost = dict(color='0.6', alpha=0.35, hatch='//', lw=0, zorder=0)
    hold = dict(color='tab:orange', alpha=0.22, lw=0, zorder=0)

    # the whole recovery
    t_lo, t_hi = -2.0, after
    for (label, tr, _), c, ls in zip(runs, colors, lstyles):
        sel = (tr.t - t_d >= t_lo) & (tr.t - t_d <= t_hi)
        ax_e.semilogy(tr.t[sel] - t_d, norms(tr.e[sel]), color=c, ls=ls, lw=1.3, label=label)
    ax_e.axvspan(0.0, DROPOUT, label=f'poses lost (captured in 0 - {DROPOUT:g} s)', **lost)
    for k, (a, b) in enumerate(_hold_spans(main)):
        ax_e.axvspan(a - t_d, b - t_d, label='HOLD (blue run)' if k == 0 else None, **hold)
    e2 = 2.0 * mm['e_pre']
    ax_e.axhline(e2, color='tab:red', lw=0.9, ls=':', label='2 x RMS |e| of the 5 s before')
    ax_e.axhline(SETTLE_TOL, color='0.3', lw=0.8, ls='-.', label=f'{100 * SETTLE_TOL:g} cm')
    ax_e.set_xlim(t_lo, t_hi)
    ax_e.set_ylabel('position error |e| (m)')
    ax_e.set_xlabel('s from the start of the dropout')
    ax_e.grid(True, which='major', alpha=0.35)
    ax_e.grid(True, which='minor', alpha=0.12)
    ax_e.legend(loc='upper center', bbox_to_anchor=(0.5, -0.2), ncol=4, fontsize=8)
    ax_e.set_title(
        f'the recovery: peak |e| {mm["peak"]:.2f} m at +{mm["t_peak"] - t_d:.1f} s, back within '
        f'2x the pre-dropout error at +{mm["t_2x"] - t_d:.1f} s (blue run)',
        fontsize=9,
    )

    # zoom on the outage
    z_lo, z_hi = -0.15, DROPOUT + 0.6
    for (label, tr, _), c, ls in zip(runs, colors, lstyles):
        sel = (tr.t - t_d >= z_lo) & (tr.t - t_d <= z_hi)
        zoom[0].plot(tr.t[sel] - t_d, tilt_deg(tr.q[sel]), color=c, ls=ls, lw=1.2, label=label)
    zoom[0].set_ylabel('tilt from level (deg)')
    zoom[0].legend(loc='upper right', fontsize=8)
    zoom[0].set_title(
        "zoom: from the last pose until HOLD (pose_timeout) the last thrust and the law's last "
        'attitude are held on the gyro; HOLD levels the vehicle',
        fontsize=9,
    )
    sel = (main.t - t_d >= z_lo) & (main.t - t_d <= z_hi)
    tz = main.t[sel] - t_d
    hover = sc.vehicle.mass * sc.vehicle.gravity
    zoom[1].plot(tz, main.thrust[sel], color='tab:blue', lw=1.3, label='commanded thrust (blue)')
    zoom[1].axhline(hover, color='0.4', lw=0.8, ls='--', label=f'HOLD: model m g = {hover:.2f} N')
    zoom[1].set_ylabel('thrust T (N)')
    zoom[1].ticklabel_format(axis='y', useOffset=False)
    zoom[1].legend(loc='lower right', fontsize=8)
    lim = sc.supervisor.limits
    for k, (c, ax_name) in enumerate(zip(('tab:red', 'tab:purple', 'tab:brown'), 'xyz')):
        zoom[2].plot(tz, main.tau[sel, k], color=c, lw=1.0, label=f'tau_{ax_name} (blue run)')
    for k, ls in zip(range(3), ('--', '--', ':')):
        for sign in (1, -1):
            zoom[2].axhline(sign * lim.max_torque[k], color='0.45', lw=0.7, ls=ls)
    zoom[2].set_ylabel('torque (N m, body FLU)')
    zoom[2].set_xlabel('s from the start of the dropout')
    zoom[2].legend(
        loc='lower left',
        fontsize=8,
        ncol=3,
        title=f'limits: +-{lim.max_torque[0]:g} on x, y (dashed), +-{lim.max_torque[2]:g} on z '
        '(dotted)',
        title_fontsize=8,
    )
    for ax in zoom:
        ax.axvspan(0.0, DROPOUT, **lost)
        for a, b in _hold_spans(main):
            ax.axvspan(a - t_d, b - t_d, **hold)
        ax.grid(True, alpha=0.35)
        ax.set_xlim(z_lo, z_hi)
    y_top = zoom[1].get_ylim()[1]  # the thrust panel's top is free
    for t, name in ((mm['hold'], 'HOLD'), (mm['back'], 'TRACKING')):
        for ax in zoom:
            ax.axvline(t - t_d, color='tab:orange', lw=0.9)
        zoom[1].annotate(
            f'{name} +{1e3 * (t - t_d):.0f} ms',
            (t - t_d, y_top),
            xytext=(3, -12),
            textcoords='offset points',
            fontsize=8,
            color='tab:orange',
        )
    fig.suptitle(
        f'500 ms pose dropout at t = {t_d:g} s of the settled figure eight: '
        f'config/mocap_200hz.yaml at {sc.control_rate:g} Hz, section 6 sensors\n'
        '(pose 1 mm / 0.2 deg / 5 ms, gyro '
        '0.005 rad/s + 0.002 rad/s bias), failsafe.pose_timeout '
        f'{sc.supervisor.failsafe.pose_timeout:g} s unless stated',
        fontsize=10,
    )
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument('--duration', type=float, default=60.0, help='s of each run')
    ap.add_argument('--dropout-at', type=float, default=30.0, help='s; start of the outage')
    ap.add_argument('--after', type=float, default=15.0, help='s simulated after the dropout')
    ap.add_argument('--seed', type=int, default=6)
    ap.add_argument('--figure', help='write the dropout-recovery figure here (PNG)')
    ap.add_argument('--markdown', action='store_true', help='print Markdown tables')
    args = ap.parse_args()

    faults = sensors(args.seed)
    ideal, heavy = scenario(), scenario(MASS_RATIO)
    lim = ideal.supervisor.limits
    print(
        f'config/mocap_200hz.yaml: {ideal.control_rate:g} Hz, vehicle model '
        f'{ideal.vehicle.mass:g} kg, limits T in [{lim.min_thrust:g}, {lim.max_thrust:g}] N, '
        f'|tau| <= {lim.max_torque} N m; {ideal.trajectory["type"]}; {args.duration:g} s per '
        f'run; seed {args.seed}; '
        'rough wall times, shared machine'
    )
    print(
        'sensors: pose 1 mm / 0.2 deg std per axis, 5 ms latency, every control step; gyro '
        '0.005 rad/s noise, 0.002 rad/s bias per axis. mass: plant '
        f'{heavy.plant.mass:.3g} kg against the model {heavy.vehicle.mass:g} kg\n'
    )
    results = []
    for name, sc, f in (
        ('ideal', ideal, None),
        ('sensors', ideal, faults),
        ('mass +10 %', heavy, None),
        ('section 6 (sensors + mass)', heavy, faults),
    ):
        tr, wall = run(sc, args.duration, f)
        results.append((name, run_metrics(sc, tr, wall)))
    print_runs(results, args.markdown)
    print()
    print_certificate(ideal, faults)
    print()

    t_d, d = args.dropout_at, DROPOUT
    dur = t_d + args.after
    outage = (t_d, d)
    print(
        f'pose dropout: captures in [{t_d:g}, {t_d + d:g}) s lost; failsafe.pose_timeout '
        f'{ideal.supervisor.failsafe.pose_timeout:g} s, hold_time '
        f'{ideal.supervisor.failsafe.hold_time:g} s, then {ideal.supervisor.failsafe.action}; '
        f'the last pose arrives at {t_d - 1 / ideal.control_rate + faults.pose_latency:.3f} s '
        '(capture + latency)'
    )
    drop = []
    for name, sc, f in (
        ('sensors', ideal, faults),
        ('sensors, pose_timeout 0.02 s', scenario(pose_timeout=0.02), faults),
        ('ideal sensors', ideal, None),
        ('section 6 (sensors + mass)', heavy, faults),
    ):
        tr, _ = run(sc, dur, f, outage)
        drop.append((name, tr, dropout_metrics(tr, t_d, d, steady_offset(sc))))
    print_dropouts([(n, m) for n, _, m in drop], t_d, args.markdown)
    print(
        '(e_ss: the closed-form offset of the mass error, 0 without it; tilt and |tau| from t_d '
        'to 1 s after TRACKING resumes; within 2x: first time after the peak)'
    )
    if args.figure:
        figure(args.figure, drop[:3], t_d, ideal, args.after)
        print(f'\nwrote {args.figure}')


if __name__ == '__main__':
    main()
