"""`vtol-tracking montecarlo`: the global-convergence study, from random initial conditions.

Every run starts from its own random initial condition, drawn from a generator seeded by
(seed, run index) alone, so run k is the same whatever the run count per worker or shard:

* position uniform in the ball of radius ``radius`` (m) around p_d(0);
* velocity uniform in the ball of radius ``speed`` (m/s);
* attitude uniform on SO(3) (a normalized 4-D Gaussian: upside-down attitudes included);
* body rate uniform in the ball of radius ``angular_rate`` (rad/s);
* controller states zero (Table 1), or with ``controller_init='random'`` theta, psi, xi_hat
  uniform in the ball of radius ``radius`` (m) and theta_dot, upsilon in the ball of
  radius ``speed`` (m/s).

A run *converged* when |e| < e_tol (m) and |q~| < q_tol held over the last ``hold`` s; its
settle time is the first time after which both hold to the end. The runs go through the
batched law and plant (:mod:`vtol_tracking.core.batch`), split across worker processes.

Outputs (``write``): summary.json (deterministic: options, counts, settle-time statistics,
peak thrust against Lambda of (24), peak torque, every failure with its initial condition
and the command that replays it), runs.csv (one row per run, exact floats), timing.json
(wall time, machine), worst_run.csv, and the PNGs.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import os
import platform
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..bag.plot import pyplot
from ..core import batch, frames
from ..core.gains import Gains, lambda_bound
from ..core.rotation import dot_many
from ._common import CONTROLLERS, Progress, make_controller, run_parallel, split, tilt_deg

#: Columns of runs.csv. Initial conditions are in REP-103 frames (world ENU-like, body FLU,
#: quaternion x y z w body -> world), as the YAML configs; distance0 is |p(0) - p_d(0)|.
COLUMNS = (
    'run',
    'status',
    'converged',
    'settle_time_s',
    'diverged_at_s',
    'final_e_m',
    'final_qe',
    'peak_thrust_N',
    'peak_torque_Nm',
    'distance0_m',
    'tilt0_deg',
    'speed0_mps',
    'rate0_radps',
    'p0_x',
    'p0_y',
    'p0_z',
    'v0_x',
    'v0_y',
    'v0_z',
    'q0_x',
    'q0_y',
    'q0_z',
    'q0_w',
    'w0_x',
    'w0_y',
    'w0_z',
)
_INT, _STR = {'run', 'converged'}, {'status'}
STATUSES = ('converged', 'not settled', 'diverged')
#: Samples per second kept of every run for the worst run's curves (window maxima for peaks).
CURVE_RATE = 20.0


@dataclass(frozen=True)
class StudyOptions:
    """What a study runs; equal options give equal results.

    config : path of the scenario YAML (its trajectory, vehicle, plant and gains are used)
    n : runs;  seed : int;  duration : s;  rate : control rate, Hz;  plant_rate : RK4 rate,
    Hz (None: max(rate, the config's plant_rate));  radius : m;  speed : m/s;
    angular_rate : rad/s;  controller_init : 'zero' | 'random';  controller : one of
    CONTROLLERS;  e_tol : m;  q_tol : |q~|;  hold : s;  gains : overrides of the config's
    velocity-free gains by YAML key (e.g. {'k_q': 80.0}); the baselines are matched to the
    gains in use (baselines.GeometricGains.matched).
    """

    config: str
    n: int = 1000
    seed: int = 1
    duration: float = 30.0
    rate: float = 1000.0
    plant_rate: float | None = None
    radius: float = 20.0
    speed: float = 5.0
    angular_rate: float = 3.0
    controller_init: str = 'zero'
    controller: str = 'velocity-free'
    e_tol: float = 0.05
    q_tol: float = 0.01
    hold: float = 5.0
    gains: dict | None = None

    def __post_init__(self):
        if not (isinstance(self.n, int) and self.n >= 1):
            raise ValueError(f'--n: must be an integer >= 1, got {self.n!r}')
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f'--seed: must be an integer >= 0, got {self.seed!r}')
        for name in ('duration', 'rate', 'e_tol', 'q_tol', 'hold'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f'--{name.replace("_", "-")}: must be > 0, got {v!r}')
            object.__setattr__(self, name, float(v))
        for name in ('radius', 'speed', 'angular_rate'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f'--{name.replace("_", "-")}: must be >= 0, got {v!r}')
            object.__setattr__(self, name, float(v))
        if self.plant_rate is not None:
            if not (math.isfinite(self.plant_rate) and self.plant_rate > 0):
                raise ValueError(f'--plant-rate: must be > 0 Hz, got {self.plant_rate!r}')
            object.__setattr__(self, 'plant_rate', float(self.plant_rate))
        if self.hold >= self.duration:
            raise ValueError(
                f'--hold: the hold window ({self.hold:g} s) must be shorter than --duration '
                f'({self.duration:g} s)'
            )
        if self.controller_init not in ('zero', 'random'):
            raise ValueError(
                f"--controller-init: expected 'zero' or 'random', got {self.controller_init!r}"
            )
        if self.gains is not None:
            from ..core.gains import Gains

            Gains.from_dict(self.gains)  # unknown keys and bad values fail here, named
            object.__setattr__(self, 'gains', {k: float(v) for k, v in sorted(self.gains.items())})
        if self.controller not in CONTROLLERS:
            raise ValueError(
                f'--controller: expected one of {CONTROLLERS}, got {self.controller!r}'
            )

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# --- the seeded initial conditions ---------------------------------------------------------------
def _ball(rng, radius: float) -> np.ndarray:
    d = rng.normal(size=3)
    return d / np.linalg.norm(d) * radius * rng.uniform() ** (1.0 / 3.0)


def initial_conditions(opts: StudyOptions, runs, p_d0) -> dict:
    """The seeded initial conditions of the given run indices, paper frames.

    Returns arrays p, v (m, m/s), Q (q, eta), omega (rad/s), x (controller states), each
    (len(runs), k). Run k draws from numpy's default_rng((seed, k)), in a fixed order, so
    its plant state does not depend on controller_init or on the other runs.
    """
    out = {k: [] for k in ('p', 'v', 'Q', 'omega', 'x')}
    for k in runs:
        rng = np.random.default_rng((opts.seed, int(k)))
        out['p'].append(np.asarray(p_d0, float) + _ball(rng, opts.radius))
        out['v'].append(_ball(rng, opts.speed))
        Q = rng.normal(size=4)
        out['Q'].append(Q / np.linalg.norm(Q))  # uniform on SO(3)
        out['omega'].append(_ball(rng, opts.angular_rate))
        if opts.controller_init == 'random':
            R, V = opts.radius, opts.speed
            out['x'].append(np.concatenate([_ball(rng, r) for r in (R, V, R, R, V)]))
        else:
            out['x'].append(np.zeros(15))
    return {k: np.array(v).reshape(len(runs), -1) for k, v in out.items()}


# --- one block of runs -------------------------------------------------------------------------
def load(opts: StudyOptions):
    """(scenario, reference on the control grid, n_steps, h, substeps) for the options."""
    from ..config import load_scenario

    scen = load_scenario(opts.config)
    if opts.gains:
        merged = {**scen.gains.to_dict(), **opts.gains}
        scen = dataclasses.replace(scen, gains=Gains.from_dict(merged))
    h = 1.0 / opts.rate
    n_steps = int(round(opts.duration * opts.rate)) + 1
    prate = max(opts.rate, scen.plant_rate) if opts.plant_rate is None else opts.plant_rate
    ref = batch.BatchReference.from_trajectories(
        scen.make_trajectory(), np.arange(n_steps) * h, frames.vec_ros_to_paper
    )
    return scen, ref, n_steps, h, batch.substeps_for(opts.rate, prate)


class _Metrics:
    """run() monitor: settle bookkeeping, peaks, final errors, coarse curves for every run."""

    def __init__(self, n: int, n_steps: int, h: float, e_tol: float, q_tol: float):
        self.e2, self.q2 = e_tol * e_tol, q_tol * q_tol
        self.last_bad = np.full(n, -1, dtype=np.int64)
        self.peak_T = np.zeros(n)
        self.peak_tau2 = np.zeros(n)
        self.final_e2 = np.full(n, np.nan)
        self.final_q2 = np.full(n, np.nan)
        self.every = max(1, int(round(1.0 / (CURVE_RATE * h))))
        n_curve = (n_steps - 1) // self.every + 1
        self.curves = np.full((n_curve, 5, n), np.nan)  # t, |e|, |q~|, max T, max |tau|
        self._win_T = np.zeros(n)
        self._win_tau2 = np.zeros(n)

    def __call__(self, k, t, out, plant, alive):
        e2 = dot_many(out.e, out.e)
        qt = out.Q_tilde[:3]
        q2 = dot_many(qt, qt)
        self.last_bad = np.where((e2 >= self.e2) | (q2 >= self.q2), k, self.last_bad)
        tau2 = dot_many(out.tau, out.tau)
        T = out.thrust
        if not alive.all():  # failed runs keep computing on parked states: mask them
            T, tau2 = np.where(alive, T, 0.0), np.where(alive, tau2, 0.0)
        np.maximum(self.peak_T, T, out=self.peak_T)
        np.maximum(self.peak_tau2, tau2, out=self.peak_tau2)
        np.maximum(self._win_T, T, out=self._win_T)
        np.maximum(self._win_tau2, tau2, out=self._win_tau2)
        self.final_e2, self.final_q2 = e2, q2  # the last call's are the final values
        if k % self.every == 0:
            c = self.curves[k // self.every]
            c[0] = t
            c[1] = np.where(alive, np.sqrt(e2), np.nan)
            c[2] = np.where(alive, np.sqrt(q2), np.nan)
            c[3], c[4] = self._win_T, np.sqrt(self._win_tau2)
            self._win_T = np.zeros_like(self._win_T)
            self._win_tau2 = np.zeros_like(self._win_tau2)


def run_block(opts: StudyOptions, lo: int, hi: int, progress=None, keep_curves: bool = True):
    """Runs lo .. hi-1 in one batch. Returns (rows: list of dicts, worst curves or None)."""
    scen, ref, n_steps, h, substeps = load(opts)
    runs = list(range(lo, hi))
    ic = initial_conditions(opts, runs, ref.p[0][:, 0])
    n = len(runs)
    ctrl = make_controller(opts.controller, scen.gains, scen.vehicle, n, ic['x'])
    plant = batch.BatchPlant(scen.plant, ic['p'], ic['v'], ic['Q'], ic['omega'])
    mon = _Metrics(n, n_steps, h, opts.e_tol, opts.q_tol)
    diverged_at = batch.run(ctrl, plant, ref, n_steps, h, substeps, monitor=mon, progress=progress)
    rows = _rows(opts, runs, ic, ref.p[0][:, 0], mon, diverged_at, n_steps, h)
    curves = None
    if keep_curves:
        i = worst_index(rows)
        curves = {'run': rows[i]['run'], 'curves': mon.curves[:, :, i].copy()}
    return rows, curves


def _rows(opts, runs, ic, p_d0, mon: _Metrics, diverged_at, n_steps, h) -> list:
    ros_p = frames.vec_paper_to_ros(ic['p'])
    ros_v = frames.vec_paper_to_ros(ic['v'])
    ros_q = frames.quat_paper_to_ros(ic['Q'])
    ros_w = frames.vec_paper_to_ros(ic['omega'])
    dist = np.linalg.norm(ic['p'] - p_d0, axis=1)
    tilt = tilt_deg(ic['Q'])
    rows = []
    for j, k in enumerate(runs):
        div = float(diverged_at[j])
        lb = int(mon.last_bad[j])
        settle = math.nan if (div == div or lb >= n_steps - 1) else (lb + 1) * h
        if div == div:
            status = 'diverged'
        elif settle == settle and settle <= opts.duration - opts.hold + 1e-9:
            status = 'converged'
        else:
            status = 'not settled'
        row = {
            'run': int(k),
            'status': status,
            'converged': int(status == 'converged'),
            'settle_time_s': float(settle),
            'diverged_at_s': div,
            'final_e_m': float(np.sqrt(mon.final_e2[j])) if div != div else math.nan,
            'final_qe': float(np.sqrt(mon.final_q2[j])) if div != div else math.nan,
            'peak_thrust_N': float(mon.peak_T[j]),
            'peak_torque_Nm': float(np.sqrt(mon.peak_tau2[j])),
            'distance0_m': float(dist[j]),
            'tilt0_deg': float(tilt[j]),
            'speed0_mps': float(np.linalg.norm(ic['v'][j])),
            'rate0_radps': float(np.linalg.norm(ic['omega'][j])),
        }
        for name, arr, comps in (
            ('p0', ros_p, 'xyz'),
            ('v0', ros_v, 'xyz'),
            ('q0', ros_q, 'xyzw'),
            ('w0', ros_w, 'xyz'),
        ):
            for c, val in zip(comps, arr[j]):
                row[f'{name}_{c}'] = float(val)
        rows.append(row)
    return rows


def worst_index(rows: list) -> int:
    """Index (into rows) of the worst run: diverged, then not settled (largest final |e|),
    then the longest settle time; ties go to the lowest run number."""

    def key(r):
        rank = STATUSES.index(r['status'])
        if r['status'] == 'diverged':
            sub = -r['diverged_at_s']  # earliest blow-up first
        elif r['status'] == 'not settled':
            sub = r['final_e_m'] if r['final_e_m'] == r['final_e_m'] else math.inf
        else:
            sub = r['settle_time_s']
        return (rank, sub, -r['run'])

    return max(range(len(rows)), key=lambda i: key(rows[i]))


# --- a whole study -----------------------------------------------------------------------------
@dataclass
class Study:
    """A study's results: options, its run range, rows (dicts, COLUMNS), worst run's curves."""

    options: StudyOptions
    lo: int
    hi: int
    rows: list
    worst_curves: dict | None
    wall_s: float
    workers: int
    shard: str | None = None


def shard_range(n: int, shard: str | None) -> tuple:
    """The run range [lo, hi) of shard 'K/N' (K = 1 .. N) of n runs; the whole range if None."""
    if shard is None:
        return 0, n
    try:
        k, m = (int(x) for x in str(shard).split('/'))
    except ValueError:
        raise ValueError(f'--shard: expected K/N (e.g. 2/8), got {shard!r}') from None
    if not (m >= 1 and 1 <= k <= m):
        raise ValueError(f'--shard: need 1 <= K <= N, got {shard!r}')
    return split(n, m)[k - 1]


def run_study(
    opts: StudyOptions, workers: int = 2, shard: str | None = None, progress: bool = True
) -> Study:
    """Run the study (or one shard of it), split into ``workers`` processes."""
    lo, hi = shard_range(opts.n, shard)
    if hi <= lo:
        raise ValueError(f'--shard {shard}: this shard of {opts.n} runs is empty')
    workers = max(1, min(int(workers), hi - lo))
    blocks = [(lo + a, lo + b) for a, b in split(hi - lo, workers)]
    bar = Progress(f'{hi - lo} runs x {opts.duration:g} s', enabled=progress)
    t0 = time.perf_counter()
    parts = run_parallel(
        run_block, [(opts, a, b) for a, b in blocks], [b - a for a, b in blocks], bar
    )
    wall = time.perf_counter() - t0
    bar.close()
    rows = [r for part, _ in parts for r in part]
    worst = worst_index(rows)
    curves = next(c for _, c in parts if c['run'] == rows[worst]['run'])
    return Study(opts, lo, hi, rows, curves, wall, workers, shard)


# --- summary ----------------------------------------------------------------------------------
def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def scenario_meta(opts: StudyOptions) -> dict:
    """The config's identity and the a priori thrust bound Lambda of (24) for its reference."""
    scen, ref, n_steps, h, _ = load(opts)
    delta_d = float(np.max(np.linalg.norm(ref.a[:, :, 0], axis=1)))
    data = Path(opts.config).read_bytes()
    return {
        'scenario': scen.name,
        'config_sha256': hashlib.sha256(data).hexdigest(),
        'delta_d_mps2': delta_d,
        'lambda_bound_N': lambda_bound(scen.gains, scen.vehicle, delta_d),
    }


def replay_command(opts: StudyOptions, run: int) -> str:
    o, d = opts, StudyOptions(opts.config)
    parts = [f'vtol-tracking montecarlo --config {o.config} --n {o.n} --seed {o.seed}']
    for name in (
        'duration',
        'rate',
        'plant_rate',
        'radius',
        'speed',
        'angular_rate',
        'controller_init',
        'controller',
        'e_tol',
        'q_tol',
        'hold',
    ):
        v = getattr(o, name)
        if v != getattr(d, name):
            parts.append(
                f'--{name.replace("_", "-")} {v:g}'
                if isinstance(v, float)
                else f'--{name.replace("_", "-")} {v}'
            )
    if o.gains:
        parts.append('--gains ' + ','.join(f'{k}={v:g}' for k, v in o.gains.items()))
    parts.append(f'--replay {run}')
    return ' '.join(parts)


def summarize_study(
    opts: StudyOptions,
    rows: list,
    meta: dict,
    shard: str | None = None,
    lo: int = 0,
    hi: int | None = None,
) -> dict:
    """The study's summary (a pure function of options, meta and rows)."""
    hi = opts.n if hi is None else hi
    n = len(rows)
    conv = [r for r in rows if r['status'] == 'converged']
    settle = np.array([r['settle_time_s'] for r in conv], dtype=float)
    peak_T = max(r['peak_thrust_N'] for r in rows)
    peak_tau = np.array([r['peak_torque_Nm'] for r in rows], dtype=float)
    lam = meta['lambda_bound_N']
    stats = None
    if settle.size:
        q = np.percentile(settle, [10, 50, 90, 99])
        stats = {
            'min': float(settle.min()),
            'p10': float(q[0]),
            'median': float(q[1]),
            'mean': float(settle.mean()),
            'p90': float(q[2]),
            'p99': float(q[3]),
            'max': float(settle.max()),
        }
    failures = []
    for r in rows:
        if r['status'] == 'converged':
            continue
        failures.append(
            {
                'run': r['run'],
                'seed': opts.seed,
                'status': r['status'],
                'settle_time_s': _num(r['settle_time_s']),
                'diverged_at_s': _num(r['diverged_at_s']),
                'final_e_m': _num(r['final_e_m']),
                'final_qe': _num(r['final_qe']),
                'initial': {
                    'position': [r['p0_x'], r['p0_y'], r['p0_z']],
                    'velocity': [r['v0_x'], r['v0_y'], r['v0_z']],
                    'orientation_xyzw': [r['q0_x'], r['q0_y'], r['q0_z'], r['q0_w']],
                    'angular_velocity': [r['w0_x'], r['w0_y'], r['w0_z']],
                    'distance_m': r['distance0_m'],
                    'tilt_deg': r['tilt0_deg'],
                },
                'replay': replay_command(opts, r['run']),
            }
        )
    worst = rows[worst_index(rows)]
    return {
        'study': 'montecarlo',
        'options': opts.to_dict(),
        **meta,
        'frames': 'initial conditions in REP-103 (world ENU-like, body FLU, quaternion x y z w)',
        'convergence': (
            f'|e| < {opts.e_tol:g} m and |q~| < {opts.q_tol:g} held for the last {opts.hold:g} s'
        ),
        'shard': shard,
        'run_range': [lo, hi],
        'runs': n,
        'converged': len(conv),
        'fraction_converged': len(conv) / n if n else None,
        'not_settled': sum(r['status'] == 'not settled' for r in rows),
        'diverged': sum(r['status'] == 'diverged' for r in rows),
        'settle_time_s': stats,
        'peak_thrust_N': peak_T,
        'peak_thrust_over_lambda': peak_T / lam,
        'thrust_within_lambda': bool(peak_T <= lam),
        'peak_torque_Nm': {
            'max': float(peak_tau.max()),
            'median': float(np.median(peak_tau)),
            'p90': float(np.percentile(peak_tau, 90)),
        },
        'worst_run': {
            'run': worst['run'],
            'status': worst['status'],
            'settle_time_s': _num(worst['settle_time_s']),
            'replay': replay_command(opts, worst['run']),
        },
        'failures': failures,
    }


# --- files ------------------------------------------------------------------------------------
def write_rows(path, rows: list) -> None:
    """runs.csv: COLUMNS, floats as repr (they read back exactly)."""
    with open(path, 'w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r[c] if c in _INT or c in _STR else repr(float(r[c])) for c in COLUMNS])


def read_rows(path) -> list:
    """The rows of a runs.csv, as write_rows wrote them."""
    with open(path, newline='') as fh:
        rd = csv.reader(fh)
        header = next(rd)
        if tuple(header) != COLUMNS:
            raise ValueError(f'{path}: not a montecarlo runs.csv (columns differ)')
        out = []
        for line in rd:
            out.append(
                {
                    c: int(v) if c in _INT else v if c in _STR else float(v)
                    for c, v in zip(COLUMNS, line)
                }
            )
    return out


def machine() -> dict:
    """CPU model, core count, Python and numpy versions (for timing.json)."""
    model = platform.processor() or ''
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return {
        'cpu': model,
        'cores': os.cpu_count(),
        'python': platform.python_version(),
        'numpy': np.__version__,
        'platform': platform.platform(),
    }


def write(study: Study, out_dir, plots: bool = True) -> dict:
    """Write summary.json, runs.csv, timing.json, worst_run.csv and the PNGs into out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(out / 'runs.csv', study.rows)
    rows = read_rows(out / 'runs.csv')  # the summary is made from what the file holds
    opts = study.options
    summary = summarize_study(opts, rows, scenario_meta(opts), study.shard, study.lo, study.hi)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    sim = len(rows) * opts.duration
    timing = {
        'wall_s': study.wall_s,
        'workers': study.workers,
        'runs': len(rows),
        'simulated_s': sim,
        'aggregate_realtime_factor': sim / study.wall_s,
        'steps_per_run': int(round(opts.duration * opts.rate)) + 1,
        'machine': machine(),
        'date': time.strftime('%Y-%m-%d %H:%M:%S %Z'),
    }
    (out / 'timing.json').write_text(json.dumps(timing, indent=2) + '\n')
    if study.worst_curves is not None:
        _write_curves(out / 'worst_run.csv', study.worst_curves)
    if plots:
        figures(out, summary, rows)
    return summary


def _write_curves(path, wc: dict) -> None:
    with open(path, 'w') as fh:
        fh.write(
            f'# run {wc["run"]}: samples every {1.0 / CURVE_RATE:g} s; peaks are window maxima\n'
        )
        fh.write('t,e_norm_m,qe_norm,max_thrust_N,max_torque_Nm\n')
        np.savetxt(fh, wc['curves'], delimiter=',', fmt='%.9g')


def _read_curves(path) -> dict:
    first = Path(path).read_text().splitlines()[0]
    run = int(first.split()[2].rstrip(':'))
    return {'run': run, 'curves': np.loadtxt(path, delimiter=',', skiprows=2, ndmin=2)}


# --- figures ----------------------------------------------------------------------------------
def figures(out_dir, summary: dict, rows: list) -> list:
    """settle_time_hist.png, settle_time_vs_initial.png and worst_run.png (if worst_run.csv)."""
    plt = pyplot()
    out = Path(out_dir)
    opts = summary['options']
    conv = [r for r in rows if r['status'] == 'converged']
    fail = [r for r in rows if r['status'] != 'converged']
    title = (
        f'{summary["scenario"]}, {opts["controller"]}: {summary["converged"]}/'
        f'{summary["runs"]} converged'
    )
    paths = []

    fig, ax = plt.subplots(figsize=(7, 4))
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.14, top=0.9)
    ax.hist([r['settle_time_s'] for r in conv], bins=40, color='tab:blue')
    ax.set_xlabel(f'settle time (s): |e| < {opts["e_tol"]:g} m and |q~| < {opts["q_tol"]:g}')
    ax.set_ylabel('runs')
    ax.set_title(title + (f', {len(fail)} failed' if fail else ''))
    ax.grid(True, alpha=0.3)
    paths.append(out / 'settle_time_hist.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.9, wspace=0.08)
    top = opts['duration']
    for ax, key, label in (
        (axes[0], 'tilt0_deg', 'initial tilt (deg; 180 = upside down)'),
        (axes[1], 'distance0_m', '|p(0) - p_d(0)| (m)'),
    ):
        ax.scatter([r[key] for r in conv], [r['settle_time_s'] for r in conv], s=6, alpha=0.6)
        if fail:
            ax.scatter(
                [r[key] for r in fail],
                [top] * len(fail),
                marker='x',
                color='tab:red',
                label='not converged (plotted at the duration)',
            )
            ax.legend(loc='lower right', fontsize=8)
        ax.set_xlabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel('settle time (s)')
    fig.suptitle(title)
    paths.append(out / 'settle_time_vs_initial.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    if (out / 'worst_run.csv').exists():
        wc = _read_curves(out / 'worst_run.csv')
        c = wc['curves']
        fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.09, top=0.92, wspace=0.22)
        axes[0, 0].semilogy(c[:, 0], c[:, 1])
        axes[0, 0].axhline(opts['e_tol'], color='k', ls=':', lw=1)
        axes[0, 0].set_ylabel('|e| (m)')
        axes[0, 1].semilogy(c[:, 0], c[:, 2])
        axes[0, 1].axhline(opts['q_tol'], color='k', ls=':', lw=1)
        axes[0, 1].set_ylabel('|q~|')
        axes[1, 0].plot(c[:, 0], c[:, 3], label='thrust (window max)')
        axes[1, 0].axhline(
            summary['lambda_bound_N'], color='tab:red', ls='--', label='Lambda of (24)'
        )
        axes[1, 0].set_ylabel('T (N)')
        axes[1, 0].legend(fontsize=8)
        axes[1, 1].semilogy(c[:, 0], np.maximum(c[:, 4], 1e-12))
        axes[1, 1].set_ylabel('|tau| (N m, window max)')
        for ax in axes.flat:
            ax.grid(True, alpha=0.3)
        for ax in axes[1]:
            ax.set_xlabel('t (s)')
        st = summary['worst_run']
        fig.suptitle(f'worst run {wc["run"]} ({st["status"]}); replay: {st["replay"]}', fontsize=8)
        paths.append(out / 'worst_run.png')
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


# --- replay and merge -------------------------------------------------------------------------
def replay(opts: StudyOptions, run: int, out_dir=None, plots: bool = True):
    """Run ``run`` alone; returns (its row, its Trace). With out_dir, writes replay_<run>.csv
    (the trace, REP-103 frames, simulate's columns), replay_<run>.json (the row) and .png."""
    if not (0 <= run < opts.n):
        raise ValueError(f'--replay: run {run} is outside 0 .. {opts.n - 1}')
    scen, ref, n_steps, h, substeps = load(opts)
    ic = initial_conditions(opts, [run], ref.p[0][:, 0])
    ctrl = make_controller(opts.controller, scen.gains, scen.vehicle, 1, ic['x'])
    plant = batch.BatchPlant(scen.plant, ic['p'], ic['v'], ic['Q'], ic['omega'])
    mon = _Metrics(1, n_steps, h, opts.e_tol, opts.q_tol)
    rec = batch.TraceRecorder(0)

    def both(*a):
        mon(*a)
        rec(*a)

    diverged_at = batch.run(ctrl, plant, ref, n_steps, h, substeps, monitor=both)
    row = _rows(opts, [run], ic, ref.p[0][:, 0], mon, diverged_at, n_steps, h)[0]
    trace = rec.trace(ref, 'ros', diverged_at[0])
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        trace.to_csv(out / f'replay_{run}.csv')
        (out / f'replay_{run}.json').write_text(
            json.dumps(
                {k: (_num(v) if isinstance(v, float) else v) for k, v in row.items()}, indent=2
            )
            + '\n'
        )
        if plots:
            from ..bag.plot import paper_figure

            paper_figure(
                trace.series(),
                out / f'replay_{run}.png',
                title=f'montecarlo run {run} (seed {opts.seed}): {row["status"]}',
            )
    return row, trace


def merge(dirs, out_dir, plots: bool = True) -> dict:
    """Combine shard outputs into the summary of the whole set (equal to a single run's)."""
    dirs = [Path(d) for d in dirs]
    if not dirs:
        raise ValueError('montecarlo merge: give the shard directories to merge')
    sums, rows, timing = [], [], []
    for d in dirs:
        for name in ('summary.json', 'runs.csv'):
            if not (d / name).exists():
                raise FileNotFoundError(f'{d}: no {name} (is it a montecarlo --out directory?)')
        sums.append(json.loads((d / 'summary.json').read_text()))
        rows.extend(read_rows(d / 'runs.csv'))
        if (d / 'timing.json').exists():
            timing.append(json.loads((d / 'timing.json').read_text()))
    ref = sums[0]
    for d, s in zip(dirs, sums):
        for key in ('options', 'config_sha256', 'lambda_bound_N'):
            if s[key] != ref[key]:
                raise ValueError(f'{d}: {key} differs from {dirs[0]}; shards of one study only')
    opts = StudyOptions(**ref['options'])
    rows.sort(key=lambda r: r['run'])
    got = [r['run'] for r in rows]
    if got != list(range(opts.n)):
        missing = sorted(set(range(opts.n)) - set(got))
        dup = sorted({k for k in got if got.count(k) > 1})
        raise ValueError(
            f'montecarlo merge: runs missing {missing[:10]}{"..." if len(missing) > 10 else ""}'
            f' duplicated {dup[:10]}; merge every shard of the study exactly once'
        )
    meta = {k: ref[k] for k in ('scenario', 'config_sha256', 'delta_d_mps2', 'lambda_bound_N')}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(out / 'runs.csv', rows)
    rows = read_rows(out / 'runs.csv')
    summary = summarize_study(opts, rows, meta)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    worst = summary['worst_run']['run']
    for d, s in zip(dirs, sums):
        lo, hi = s['run_range']
        if lo <= worst < hi and (d / 'worst_run.csv').exists():
            shutil.copyfile(d / 'worst_run.csv', out / 'worst_run.csv')
    if timing:
        wall = sum(t['wall_s'] for t in timing)
        sim = len(rows) * opts.duration
        (out / 'timing.json').write_text(
            json.dumps(
                {
                    'wall_s': wall,
                    'note': "sum of the shards' wall times",
                    'shards': len(dirs),
                    'runs': len(rows),
                    'simulated_s': sim,
                    'aggregate_realtime_factor': sim / wall,
                    'machines': [t.get('machine') for t in timing],
                },
                indent=2,
            )
            + '\n'
        )
    if plots:
        figures(out, summary, rows)
    return summary


def format_summary(s: dict, timing: dict | None = None) -> str:
    """A few human lines of a summary."""
    st = s['settle_time_s']
    lines = [
        f'{s["scenario"]} / {s["options"]["controller"]}: {s["converged"]}/{s["runs"]} runs '
        f'converged ({100 * s["fraction_converged"]:.1f} %), {s["not_settled"]} not settled, '
        f'{s["diverged"]} diverged   [{s["convergence"]}]',
    ]
    if st:
        lines.append(
            f'settle time: median {st["median"]:.2f} s, p90 {st["p90"]:.2f} s, '
            f'max {st["max"]:.2f} s (min {st["min"]:.2f} s)'
        )
    lines.append(
        f'peak thrust {s["peak_thrust_N"]:.2f} N = {s["peak_thrust_over_lambda"]:.3f} x Lambda '
        f'({s["lambda_bound_N"]:.2f} N, (24)); '
        f'peak |tau| max {s["peak_torque_Nm"]["max"]:.2f} N m, '
        f'median {s["peak_torque_Nm"]["median"]:.2f} N m'
    )
    for f in s['failures'][:10]:
        lines.append(f'  not converged: run {f["run"]} ({f["status"]}): {f["replay"]}')
    if len(s['failures']) > 10:
        lines.append(f'  ... {len(s["failures"]) - 10} more in summary.json')
    if timing:
        lines.append(
            f'time: {timing["wall_s"]:.1f} s wall for {timing["simulated_s"]:g} simulated s '
            f'({timing["aggregate_realtime_factor"]:.0f}x real time, {timing.get("workers", "?")} '
            'workers)'
        )
    return '\n'.join(lines)
