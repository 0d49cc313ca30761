"""`vtol-tracking compare`: the velocity-free law against the geometric baselines.

For each pose rate, gain set and controller, one batch holds every (scenario, noise level)
pair; each pair sees the same noise samples whatever the controller. Controllers:

* ``velocity-free``: the paper's law (pose and gyro only);
* ``full-state``: the geometric SE(3) controller with the true velocity (the upper bound a
  velocity sensor buys);
* ``differentiated``: the same, with velocity from the backward-differenced pose through a
  first-order low-pass filter (what a motion-capture user does), tau_v documented in
  :mod:`vtol_tracking.core.baselines`.

Gain sets: ``table1`` (the config's gains, Table 1) and ``retuned`` (RETUNED: a slower
attitude loop that passes the certificate down to ~32 Hz). The baselines are matched to the
set in use: identical linearized attitude loop and the same -3 dB bandwidth of the
linearized position loop (:meth:`GeometricGains.matched`).

Sensors: pose noise (position sigma in m per axis; attitude: a body-frame rotation of
sigma rad per axis), sampled at the control rate; the gyro is exact, the plant integrates
at max(rate, the config's plant_rate).

Per run: settle time (|e| < e_tol for good), and over the steady window (the last
``window`` s): RMS |e|, RMS |tau| (noise amplification, what wears motors), plus peak
thrust and peak |tau| over the whole run. A run *fails* when it diverges or has not settled
before the window. The Monte Carlo set (montecarlo's initial conditions, paper scenario)
gives each controller's fraction converged.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..bag.plot import pyplot
from ..core import batch, frames
from ..core.baselines import DEFAULT_TAU_V, DEFAULT_TAU_V_WHY, ZETA, GeometricGains
from ..core.gains import Gains, certificate
from ..core.metrics import settle_time
from ..core.rotation import multiply_many, normalize_many
from . import montecarlo as mc
from ._common import CONTROLLERS, Progress, make_controller, run_parallel

#: The retuned velocity-free gains (YAML keys), applied over the config's: the attitude loop
#: is ~15x slower (lambda_max 50 1/s instead of 749), so the sampled-data check passes down
#: to ~31 Hz; condition (36) keeps a margin of 216-284 on the three scenarios.
RETUNED = {'k_beta': 20.0, 'k_q': 80.0, 'k_omega': 3.0}
GAIN_SETS = ('table1', 'retuned')
DEFAULT_CONFIGS = ('config/paper.yaml', 'config/figure_eight.yaml', 'config/hover.yaml')


def parse_noise(text: str) -> tuple:
    """'0,1/0.2,5/1' -> ((0, 0), (0.001, 0.2 deg), (0.005, 1 deg)): position mm / attitude deg."""
    levels = []
    for item in str(text).split(','):
        item = item.strip()
        if not item:
            continue
        pos, _, att = item.partition('/')
        try:
            p_mm, a_deg = float(pos), float(att or 0.0)
        except ValueError:
            raise ValueError(f"--noise: expected levels like '0,1/0.2,5/1' (mm/deg), got {item!r}")
        if not (p_mm >= 0 and a_deg >= 0 and math.isfinite(p_mm + a_deg)):
            raise ValueError(f'--noise: levels must be >= 0, got {item!r}')
        levels.append((p_mm * 1e-3, math.radians(a_deg)))
    if not levels:
        raise ValueError('--noise: give at least one level')
    return tuple(levels)


def parse_rates(text: str) -> tuple:
    """'100,250,500,1000' -> (100.0, 250.0, 500.0, 1000.0) Hz."""
    try:
        rates = tuple(float(r) for r in str(text).split(',') if r.strip())
    except ValueError:
        raise ValueError(f"--rates: expected Hz like '100,250,500,1000', got {text!r}") from None
    if not rates or not all(r > 0 and math.isfinite(r) for r in rates):
        raise ValueError(f'--rates: need rates > 0 Hz, got {text!r}')
    return rates


def noise_label(level) -> str:
    p, a = level
    return 'none' if p == 0 and a == 0 else f'{1e3 * p:g} mm / {math.degrees(a):g} deg'


@dataclass(frozen=True)
class CompareOptions:
    """configs (YAML paths); noise ((pos m, att rad), ...); rates (Hz); duration, window (s);
    gain_sets (of GAIN_SETS); controllers (of CONTROLLERS); seed; e_tol (m); tau_v (s);
    mc_runs, mc_duration (s), mc_rate (Hz): the Monte Carlo set (0 runs: skipped);
    plant_rate (Hz): RK4 rate, None = max(rate, the config's plant_rate)."""

    configs: tuple = DEFAULT_CONFIGS
    noise: tuple = (
        (0.0, 0.0),
        (0.005, 0.0),
        (0.001, math.radians(0.2)),
        (0.005, math.radians(1.0)),
    )
    rates: tuple = (100.0, 250.0, 500.0, 1000.0)
    duration: float = 30.0
    window: float = 10.0
    gain_sets: tuple = GAIN_SETS
    controllers: tuple = CONTROLLERS
    seed: int = 1
    e_tol: float = 0.05
    tau_v: float = DEFAULT_TAU_V
    mc_runs: int = 100
    mc_duration: float = 60.0
    mc_rate: float = 500.0
    mc_options: dict = field(default_factory=dict)
    plant_rate: float | None = None

    def __post_init__(self):
        if not self.configs:
            raise ValueError('--config: give at least one scenario')
        for g in self.gain_sets:
            if g not in GAIN_SETS:
                raise ValueError(f'--gains: expected some of {GAIN_SETS}, got {g!r}')
        for c in self.controllers:
            if c not in CONTROLLERS:
                raise ValueError(f'--controllers: expected some of {CONTROLLERS}, got {c!r}')
        if not (self.duration > self.window > 0):
            raise ValueError(
                f'--window: must be > 0 and shorter than --duration ({self.duration:g} s), '
                f'got {self.window!r}'
            )
        if not (isinstance(self.mc_runs, int) and self.mc_runs >= 0):
            raise ValueError(f'--mc-runs: must be an integer >= 0, got {self.mc_runs!r}')


def gains_for(scen, gain_set: str) -> Gains:
    """The velocity-free gains of a set for a scenario."""
    if gain_set == 'table1':
        return scen.gains
    return Gains.from_dict({**scen.gains.to_dict(), **RETUNED})


def _groups(scens: list) -> list:
    """Scenario indices grouped by (vehicle, plant): one batch per group."""
    out = {}
    for i, s in enumerate(scens):
        out.setdefault((s.vehicle, s.plant, s.gains), []).append(i)
    return list(out.values())


def run_rate_job(
    opts: CompareOptions, rate: float, gain_set: str, controller: str, progress=None
) -> list:
    """Every (scenario, noise) run of one controller at one rate. Returns result dicts."""
    from ..config import load_scenario

    scens = [load_scenario(c) for c in opts.configs]
    h = 1.0 / rate
    n_steps = int(round(opts.duration * rate)) + 1
    ts = np.arange(n_steps) * h
    results = []
    groups = _groups(scens)
    for gi, group in enumerate(groups):
        scen = scens[group[0]]
        gains = gains_for(scen, gain_set)
        cols = [(i, j) for i in group for j in range(len(opts.noise))]
        n = len(cols)
        ref = batch.BatchReference.from_trajectories(
            [scens[i].make_trajectory() for i, _ in cols], ts, frames.vec_ros_to_paper
        )
        ini = [scens[i].initial.plant_state() for i, _ in cols]
        plant = batch.BatchPlant(
            scen.plant,
            [s.p for s in ini],
            [s.v for s in ini],
            [s.Q for s in ini],
            [s.omega for s in ini],
        )
        gg = GeometricGains.matched(gains, scen.vehicle, tau_v=opts.tau_v)
        ctrl = make_controller(controller, gains, scen.vehicle, n, geometric=gg)
        sig_p = np.array([opts.noise[j][0] for _, j in cols])
        sig_a = np.array([opts.noise[j][1] for _, j in cols])
        # the same noise for every controller: one stream per (scenario, level, rate)
        noise = np.stack(
            [
                np.random.default_rng((opts.seed, int(round(rate)), i, j)).standard_normal(
                    (n_steps, 6)
                )
                for i, j in cols
            ],
            axis=2,
        )
        rec = {
            'e2': np.full((n_steps, n), np.nan),
            'tau2': np.full((n_steps, n), np.nan),
            'T': np.full((n_steps, n), np.nan),
        }

        def measure(k, t, p, Q, w, noise=noise, sig_p=sig_p, sig_a=sig_a):
            nk = noise[k]
            dq = np.concatenate((0.5 * sig_a * nk[3:6], np.ones((1, nk.shape[1]))))
            return p + sig_p * nk[0:3], multiply_many(Q, normalize_many(dq)), w

        def monitor(k, t, out, pl, alive, rec=rec):
            rec['e2'][k] = np.where(alive, (out.e * out.e).sum(0), np.nan)
            rec['tau2'][k] = np.where(alive, (out.tau * out.tau).sum(0), np.nan)
            rec['T'][k] = np.where(alive, out.thrust, np.nan)

        def prog(k, total, gi=gi):
            if progress is not None:
                progress((gi + k / total) / len(groups), 1.0)

        div = batch.run(
            ctrl,
            plant,
            ref,
            n_steps,
            h,
            batch.substeps_for(rate, max(rate, opts.plant_rate or scen.plant_rate)),
            measure=measure,
            monitor=monitor,
            progress=prog,
        )
        cert = certificate(gains, scen.vehicle, scen.make_trajectory(), control_rate=rate)
        for c, (i, j) in enumerate(cols):
            results.append(
                _metrics(
                    opts, scens[i].name, gain_set, controller, j, rate, ts, rec, c, div[c], cert.ok
                )
            )
    return results


def _metrics(opts, scenario, gain_set, controller, j, rate, ts, rec, c, div, cert_ok) -> dict:
    e = np.sqrt(rec['e2'][:, c])
    tau = np.sqrt(rec['tau2'][:, c])
    T = rec['T'][:, c]
    w0 = opts.duration - opts.window
    win = ts >= w0 - 1e-9
    r = {
        'scenario': scenario,
        'gains': gain_set,
        'controller': controller,
        'noise': noise_label(opts.noise[j]),
        'noise_pos_m': opts.noise[j][0],
        'noise_att_deg': math.degrees(opts.noise[j][1]),
        'rate_hz': rate,
        'certificate_valid': bool(cert_ok) if controller == 'velocity-free' else None,
    }
    if div == div:
        r.update(
            status='diverged',
            diverged_at_s=float(div),
            settle_time_s=None,
            rms_e_m=None,
            rms_torque_Nm=None,
            peak_thrust_N=None,
            peak_torque_Nm=None,
        )
        return r
    st = settle_time(ts, e, opts.e_tol)
    ok = st == st and st <= w0 + 1e-9
    r.update(
        status='settled' if ok else 'not settled',
        diverged_at_s=None,
        settle_time_s=float(st) if st == st else None,
        rms_e_m=float(np.sqrt(np.mean(e[win] ** 2))),
        rms_torque_Nm=float(np.sqrt(np.mean(tau[win] ** 2))),
        peak_thrust_N=float(np.max(T)),
        peak_torque_Nm=float(np.max(tau)),
    )
    return r


def run_mc_job(opts: CompareOptions, gain_set: str, controller: str, progress=None) -> dict:
    """The Monte Carlo set for one controller: its montecarlo summary (compact)."""
    so = _mc_options(opts, gain_set, controller)
    rows, _ = mc.run_block(so, 0, so.n, progress=progress, keep_curves=False)
    counts = {s: sum(r['status'] == s for r in rows) for s in mc.STATUSES}
    settle = [r['settle_time_s'] for r in rows if r['status'] == 'converged']
    return {
        'gains': gain_set,
        'controller': controller,
        'runs': so.n,
        'converged': counts['converged'],
        'not_settled': counts['not settled'],
        'diverged': counts['diverged'],
        'fraction_converged': counts['converged'] / so.n,
        'settle_time_median_s': float(np.median(settle)) if settle else None,
        'settle_time_max_s': float(np.max(settle)) if settle else None,
        'peak_torque_median_Nm': float(np.median([r['peak_torque_Nm'] for r in rows])),
        'peak_thrust_max_N': float(max(r['peak_thrust_N'] for r in rows)),
        'lambda_bound_N': mc.scenario_meta(so)['lambda_bound_N'],
        'failed_runs': [r['run'] for r in rows if r['status'] != 'converged'],
        'options': so.to_dict(),
    }


def _mc_options(opts: CompareOptions, gain_set: str, controller: str) -> mc.StudyOptions:
    base = {
        'config': opts.configs[0],
        'n': opts.mc_runs,
        'seed': opts.seed,
        'duration': opts.mc_duration,
        'rate': opts.mc_rate,
        'controller': controller,
        'gains': dict(RETUNED) if gain_set == 'retuned' else None,
        'plant_rate': opts.plant_rate,
    }
    base.update(opts.mc_options)
    return mc.StudyOptions(**base)


#: Rough cost of one control step (law) and of one RK4 sub-step, in the same unit (the
#: batch is call-bound: nearly independent of the number of runs).
_LAW_COST, _RK4_COST = 1.0, 0.35


def _job_cost(opts: CompareOptions, job) -> float:
    """Estimated wall time of a job (arbitrary unit), for balancing the workers."""
    plant = opts.plant_rate or 1000.0
    if job[0] == 'rate':
        rate, gain_set = job[1], job[2]
        steps = opts.duration * rate
        # Table 1 below its sampled-data limit diverges within ~0.1 s and stops early
        if gain_set == 'table1' and rate < TABLE1_MIN_RATE:
            steps = 0.1 * rate
        return steps * (_LAW_COST + _RK4_COST * math.ceil(max(rate, plant) / rate - 1e-9))
    steps = opts.mc_duration * opts.mc_rate
    subs = math.ceil(max(opts.mc_rate, plant) / opts.mc_rate - 1e-9)
    return steps * (_LAW_COST + _RK4_COST * subs) * (1.0 + opts.mc_runs / 300.0)


#: Table 1's sampled-data limit (gains.check_sampling: lambda_max / 1.6), Hz.
TABLE1_MIN_RATE = 470.0


def _run_jobs(opts: CompareOptions, jobs: list, progress=None) -> list:
    """Run a list of jobs in order in this process (one worker's share)."""
    costs = [_job_cost(opts, j) for j in jobs]
    total, done, out = sum(costs) or 1.0, 0.0, []
    for job, cost in zip(jobs, costs):

        def cb(k, n, done=done, cost=cost):
            if progress is not None:
                progress(done + cost * (k / n if n else 1.0), total)

        if job[0] == 'rate':
            out.append(('rate', run_rate_job(opts, *job[1:], progress=cb)))
        else:
            out.append(('mc', run_mc_job(opts, *job[1:], progress=cb)))
        done += cost
    return out


def run_compare(opts: CompareOptions, workers: int = 2, progress: bool = True) -> dict:
    """Run every job, balanced over ``workers`` processes. Returns the results dict."""
    jobs = [
        ('rate', r, g, c) for r in opts.rates for g in opts.gain_sets for c in opts.controllers
    ]
    if opts.mc_runs:
        jobs += [('mc', g, c) for g in opts.gain_sets for c in opts.controllers]
    # longest job first onto the least loaded worker
    workers = max(1, min(int(workers), len(jobs)))
    shares, loads = [[] for _ in range(workers)], [0.0] * workers
    for job in sorted(jobs, key=lambda j: -_job_cost(opts, j)):
        k = loads.index(min(loads))
        shares[k].append(job)
        loads[k] += _job_cost(opts, job)
    bar = Progress(f'compare: {len(jobs)} jobs', enabled=progress)
    t0 = time.perf_counter()
    parts = run_parallel(_run_jobs, [(opts, s) for s in shares], loads, bar)
    wall = time.perf_counter() - t0
    bar.close()
    runs, mcs = [], []
    for part in parts:
        for kind, value in part:
            (runs.extend if kind == 'rate' else mcs.append)(value)
    order = {
        (g, c): i
        for i, (g, c) in enumerate((g, c) for g in opts.gain_sets for c in opts.controllers)
    }
    runs.sort(
        key=lambda r: (
            r['scenario'],
            order[(r['gains'], r['controller'])],
            r['noise_pos_m'],
            r['noise_att_deg'],
            r['rate_hz'],
        )
    )
    mcs.sort(key=lambda m: order[(m['gains'], m['controller'])])
    return {
        'study': 'compare',
        'options': _opts_dict(opts),
        'gains': _gain_table(opts),
        'runs': runs,
        'montecarlo': mcs,
        'wall_s': wall,
        'machine': mc.machine(),
    }


def _opts_dict(opts: CompareOptions) -> dict:
    d = {k: getattr(opts, k) for k in opts.__dataclass_fields__}
    d['noise'] = [noise_label(n) for n in opts.noise]
    d['configs'], d['rates'] = list(opts.configs), list(opts.rates)
    d['gain_sets'], d['controllers'] = list(opts.gain_sets), list(opts.controllers)
    return d


def _gain_table(opts: CompareOptions) -> dict:
    """Every gain in use, and how the baselines' were chosen."""
    from ..config import load_scenario

    scen = load_scenario(opts.configs[0])
    out = {
        'how': (
            'geometric gains matched to each velocity-free set: identical linearized attitude '
            'loop (k_R = (k_q + k_Omega k_beta)/2, k_Omega_geo,i = J_i k_beta/2 + k_Omega) and '
            'the same '
            f'-3 dB bandwidth of the linearized position loop with damping ratio {ZETA:.3f}; '
            + DEFAULT_TAU_V_WHY
        )
    }
    for g in opts.gain_sets:
        gains = gains_for(scen, g)
        out[g] = {
            'velocity_free': gains.to_dict(),
            'geometric': GeometricGains.matched(gains, scen.vehicle, tau_v=opts.tau_v).to_dict(),
        }
    return out


# --- output --------------------------------------------------------------------------------------
CSV_COLUMNS = (
    'scenario',
    'gains',
    'controller',
    'noise',
    'rate_hz',
    'status',
    'settle_time_s',
    'rms_e_m',
    'peak_thrust_N',
    'peak_torque_Nm',
    'rms_torque_Nm',
    'diverged_at_s',
    'certificate_valid',
)


def label(r: dict) -> str:
    return r['controller'] + (' (retuned)' if r['gains'] == 'retuned' else '')


def format_table(res: dict) -> str:
    """Markdown: per scenario, rows (controller, noise, rate) with the metrics, then the MC set."""
    lines = []
    for scen in dict.fromkeys(r['scenario'] for r in res['runs']):
        lines += [
            f'\n### {scen}',
            '',
            '| controller | pose noise | rate | settle | RMS \\|e\\| | peak T | '
            'peak \\|tau\\| | RMS \\|tau\\| |',
            '|---|---|---|---|---|---|---|---|',
        ]
        for r in res['runs']:
            if r['scenario'] != scen:
                continue
            if r['status'] == 'diverged':
                cells = [f'**diverged** at {r["diverged_at_s"]:.2f} s', '', '', '', '']
            else:
                st = '' if r['status'] == 'settled' else ' (not settled)'
                cells = [
                    (f'{r["settle_time_s"]:.1f} s' if r['settle_time_s'] is not None else '-')
                    + st,
                    f'{1e3 * r["rms_e_m"]:.2f} mm',
                    f'{r["peak_thrust_N"]:.1f} N',
                    f'{r["peak_torque_Nm"]:.0f} N m',
                    f'{r["rms_torque_Nm"]:.3g} N m',
                ]
            lines.append(
                f'| {label(r)} | {r["noise"]} | {r["rate_hz"]:g} Hz | ' + ' | '.join(cells) + ' |'
            )
    if res['montecarlo']:
        m0 = res['montecarlo'][0]['options']
        lines += [
            '',
            f'### Monte Carlo set ({m0["n"]} runs, {m0["duration"]:g} s at '
            f'{m0["rate"]:g} Hz, radius {m0["radius"]:g} m, speed {m0["speed"]:g} m/s, '
            f'rate {m0["angular_rate"]:g} rad/s, attitudes uniform on SO(3))',
            '',
            '| controller | converged | not settled | diverged | median settle | '
            'median peak \\|tau\\| | max peak thrust |',
            '|---|---|---|---|---|---|---|',
        ]
        for m in res['montecarlo']:
            med = m['settle_time_median_s']
            lines.append(
                f'| {label(m)} | {m["converged"]}/{m["runs"]} '
                f'({100 * m["fraction_converged"]:.1f} %) | {m["not_settled"]} | {m["diverged"]}'
                f' | {"-" if med is None else f"{med:.1f} s"} | '
                f'{m["peak_torque_median_Nm"]:.0f} N m | {m["peak_thrust_max_N"]:.1f} N '
                f'({m["peak_thrust_max_N"] / m["lambda_bound_N"]:.2f} Lambda) |'
            )
    return '\n'.join(lines).lstrip('\n')


def write(res: dict, out_dir, plots: bool = True) -> list:
    """compare.json, compare.csv, table.md and (with matplotlib) the PNGs."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'compare.json').write_text(json.dumps(res, indent=2) + '\n')
    with open(out / 'compare.csv', 'w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for r in res['runs']:
            w.writerow(['' if r.get(c) is None else r.get(c) for c in CSV_COLUMNS])
    (out / 'table.md').write_text(format_table(res) + '\n')
    return figures(res, out) if plots else []


_METRICS = (
    ('rms_e_m', 'RMS |e| over the steady window (m)', True, 'compare_rms_error.png'),
    ('settle_time_s', 'settle time, |e| < 5 cm (s)', False, 'compare_settle_time.png'),
    ('peak_thrust_N', 'peak thrust (N)', False, 'compare_peak_thrust.png'),
    ('peak_torque_Nm', 'peak |tau| (N m)', True, 'compare_peak_torque.png'),
    ('rms_torque_Nm', 'RMS |tau| over the steady window (N m)', True, 'compare_torque_rms.png'),
)
_STYLE = {
    'velocity-free': ('tab:blue', 'o'),
    'full-state': ('tab:green', 's'),
    'differentiated': ('tab:orange', '^'),
}


def figures(res: dict, out_dir) -> list:
    """One PNG per metric (rows: scenarios, columns: rates, x: noise) and the failures map."""
    plt = pyplot()
    out = Path(out_dir)
    runs = res['runs']
    scens = list(dict.fromkeys(r['scenario'] for r in runs))
    rates = sorted({r['rate_hz'] for r in runs})
    noises = list(dict.fromkeys(r['noise'] for r in runs))
    paths = []
    for key, ylabel, log, name in _METRICS:
        fig, axes = plt.subplots(
            len(scens),
            len(rates),
            figsize=(3.2 * len(rates) + 1, 2.6 * len(scens) + 0.8),
            squeeze=False,
            sharex=True,
        )
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.1, top=0.9, wspace=0.3, hspace=0.45)
        for a, scen in enumerate(scens):
            for b, rate in enumerate(rates):
                ax = axes[a, b]
                for g in res['options']['gain_sets']:
                    for c in res['options']['controllers']:
                        sel = [
                            r
                            for r in runs
                            if r['scenario'] == scen
                            and r['rate_hz'] == rate
                            and r['gains'] == g
                            and r['controller'] == c
                        ]
                        ys = [np.nan if r[key] is None else r[key] for r in sel]
                        xs = [noises.index(r['noise']) for r in sel]
                        col, mk = _STYLE[c]
                        ax.plot(
                            xs,
                            ys,
                            marker=mk,
                            color=col,
                            ls='-' if g == 'table1' else '--',
                            mfc=col if g == 'table1' else 'none',
                            label=c + (' (retuned)' if g == 'retuned' else ''),
                        )
                        for x, r in zip(xs, sel):
                            if r['status'] == 'diverged':
                                ax.annotate(
                                    'div',
                                    (x, 0.02),
                                    xycoords=('data', 'axes fraction'),
                                    color=col,
                                    fontsize=6,
                                    ha='center',
                                )
                if log:
                    ax.set_yscale('log')
                ax.set_xticks(range(len(noises)))
                ax.set_xticklabels(noises, fontsize=6, rotation=15)
                ax.set_title(f'{scen}, {rate:g} Hz', fontsize=8)
                ax.grid(True, alpha=0.3)
                if b == 0:
                    ax.set_ylabel(ylabel, fontsize=7)
        axes[0, -1].legend(fontsize=6, loc='best')
        fig.suptitle(
            f"{ylabel}: pose noise (x) per scenario and rate; 'div': diverged", fontsize=9
        )
        paths.append(out / name)
        fig.savefig(paths[-1], dpi=100)
        plt.close(fig)
    # failures: per (controller, gains) x rate, how many of the scenario x noise runs failed
    labels = [(g, c) for g in res['options']['gain_sets'] for c in res['options']['controllers']]
    M = np.zeros((len(labels), len(rates)))
    for i, (g, c) in enumerate(labels):
        for j, rate in enumerate(rates):
            sel = [
                r
                for r in runs
                if r['gains'] == g and r['controller'] == c and r['rate_hz'] == rate
            ]
            M[i, j] = sum(r['status'] != 'settled' for r in sel) / max(1, len(sel))
    ncols = 2 if res['montecarlo'] else 1
    fig, axes = plt.subplots(
        1,
        ncols,
        figsize=(5.5 * ncols + 1, 0.5 * len(labels) + 2),
        squeeze=False,
    )
    fig.subplots_adjust(left=0.25, right=0.97, bottom=0.15, top=0.88, wspace=0.6)
    ax = axes[0, 0]
    im = ax.imshow(M, vmin=0, vmax=1, cmap='Reds', aspect='auto')
    ax.set_xticks(range(len(rates)))
    ax.set_xticklabels([f'{r:g} Hz' for r in rates])
    ax.set_yticks(range(len(labels)))
    ax.set_yticklabels(
        [c + (' (retuned)' if g == 'retuned' else '') for g, c in labels], fontsize=8
    )
    for i in range(len(labels)):
        for j in range(len(rates)):
            ax.text(
                j,
                i,
                f'{100 * M[i, j]:.0f} %',
                ha='center',
                va='center',
                fontsize=7,
                color='white' if M[i, j] > 0.6 else 'black',
            )
    ax.set_title('scenario runs failed (diverged or not settled)', fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8)
    if res['montecarlo']:
        ax = axes[0, 1]
        ms = res['montecarlo']
        names = [label(m) for m in ms]
        ax.barh(
            range(len(ms)),
            [100 * m['fraction_converged'] for m in ms],
            color=[_STYLE[m['controller']][0] for m in ms],
        )
        for i, m in enumerate(ms):
            ax.text(
                1,
                i,
                f'{m["converged"]}/{m["runs"]}, {m["diverged"]} diverged',
                va='center',
                fontsize=7,
                color='white',
            )
        ax.set_yticks(range(len(ms)))
        ax.set_yticklabels(names, fontsize=8)
        ax.set_xlim(0, 100)
        o = ms[0]['options']
        ax.set_xlabel('Monte Carlo set converged (%)')
        ax.set_title(f'{o["n"]} random ICs, {o["duration"]:g} s at {o["rate"]:g} Hz', fontsize=9)
    paths.append(out / 'compare_failures.png')
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    return paths


def with_mc(opts: CompareOptions, **kw) -> CompareOptions:
    """A copy with Monte Carlo options (montecarlo.StudyOptions fields) overridden."""
    return replace(opts, mc_options={**opts.mc_options, **kw})
