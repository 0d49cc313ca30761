#!/usr/bin/env python3
"""What a reference rate below the control rate costs in tracking accuracy (offline, no ROS).

The controller node reads the reference topics through
:class:`vtol_tracking.ros.sync.ReferenceAssembler`: for each pose stamp it takes the latest
reference sample at or before the stamp, estimates p_dot_d from consecutive samples and
extrapolates to the stamp by the 4th-order Taylor polynomial (snap held). This runs that same
assembler in the offline closed loop (paper scenario: exact pose and gyro, RK4 plant) with the
reference published on the grid k / reference_rate, a lookahead of one reference period (so a
sample at or after every pose stamp has always arrived, as lockstep needs), and compares it
with the exact reference evaluated at every step (what ``vtol-tracking simulate`` does).

Errors are the true ones: |e| = |p - p_d(t)| and |v~| = |v - p_dot_d(t)| with the exact p_d.

    python bench/bench_reference_rate.py [--config config/paper.yaml] [--duration 40]
        [--rate 500] [--reference-rates 500,100,50] [--supervised]

``--supervised`` steps through :class:`vtol_tracking.core.supervisor.Supervisor` (input checks,
failsafe, the config's limits) as the node does; by default the bare law, as the paper.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from vtol_tracking.config import load_scenario  # noqa: E402
from vtol_tracking.core import frames  # noqa: E402
from vtol_tracking.core.controller import VelocityFreeController  # noqa: E402
from vtol_tracking.core.law_types import DIAGNOSTIC_FIELDS  # noqa: E402
from vtol_tracking.core.plant import RigidBodyPlant  # noqa: E402
from vtol_tracking.core.supervisor import Supervisor  # noqa: E402
from vtol_tracking.ros.convert import grid_ns  # noqa: E402
from vtol_tracking.ros.sync import ACCEL, JERK, POSE, SNAP, ReferenceAssembler  # noqa: E402

_I_QT = [n for n, _ in DIAGNOSTIC_FIELDS].index('Q_tilde')
TIMES = (10.0, 20.0, 40.0)


def run(scen, duration: float, rate: float, reference_rate: float | None, supervised: bool):
    """One closed loop; reference_rate None = the exact reference at every step.

    Returns (t, p, v, qt, thrust, tau) arrays (paper frames), one row per control step.
    """
    traj = scen.make_trajectory()  # REP-103 world, as the generator publishes it
    plant = RigidBodyPlant(scen.plant, scen.initial.plant_state())
    law = VelocityFreeController(scen.gains, scen.vehicle)
    sup = Supervisor(law, scen.vehicle, scen.supervisor) if supervised else None
    if sup is not None:
        sup.reset(0.0, 'start')
    substeps = max(1, int(math.ceil(scen.plant_rate / rate - 1e-9)))
    h = 1.0 / rate
    n = int(round(duration * rate)) + 1
    asm = ReferenceAssembler()
    j = 0
    ahead = grid_ns(1, reference_rate) if reference_rate else 0  # one reference period
    rows = []
    for k in range(n):
        ns = grid_ns(k, rate)
        t = ns * 1e-9
        if reference_rate:
            while grid_ns(j, reference_rate) <= ns + ahead:
                rns = grid_ns(j, reference_rate)
                r = traj.sample(rns * 1e-9)
                asm.add(rns, POSE, tuple(r.p.tolist()), r.yaw)
                asm.add(rns, ACCEL, tuple(r.a.tolist()))
                asm.add(rns, JERK, tuple(r.j.tolist()))
                asm.add(rns, SNAP, tuple(r.s.tolist()))
                j += 1
            sns, ref = asm.lookup(ns)
            ref_t = sns * 1e-9
        else:
            ref, ref_t = frames.reference_ros_to_paper(traj.sample(t)), t
        s = plant.flat
        p, Q, w = s[0:3], s[6:10], s[10:13]
        if sup is not None:
            sup.imu(t, t, w)
            cmd = sup.pose(t, t, p, Q, w, ref, ref_t)
            T, tau, out = cmd.thrust, cmd.tau, cmd.out
        else:
            out = law.step(t, p, Q, w, ref)
            T, tau = out.thrust, out.tau
        qt = out.diag.raw_values()[_I_QT][:3] if out is not None else (math.nan,) * 3
        rows.append((t, *p, *s[3:6], *qt, T, *tau))
        plant.step(T, tau, h, substeps)
    a = np.array(rows)
    return a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10], a[:, 10], a[:, 11:14]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument('--duration', type=float, default=40.0)
    ap.add_argument('--rate', type=float, default=500.0, help='control (pose) rate, Hz')
    ap.add_argument('--reference-rates', default='500,100,50')
    ap.add_argument('--supervised', action='store_true')
    args = ap.parse_args(argv)
    scen = load_scenario(args.config)
    traj = scen.make_trajectory()
    cases = [('exact', None)] + [
        (f'{float(x):g} Hz', float(x)) for x in args.reference_rates.split(',') if x
    ]
    results = []
    for name, rr in cases:
        w0 = time.perf_counter()
        t, p, v, qt, T, tau = run(scen, args.duration, args.rate, rr, args.supervised)
        R = traj.sample_many(t)
        e = np.linalg.norm(p - frames.vec_ros_to_paper(R['p']), axis=1)
        ev = np.linalg.norm(v - frames.vec_ros_to_paper(R['v']), axis=1)
        results.append((name, t, p, e, ev, np.linalg.norm(qt, axis=1), T, tau))
        print(f'  {name}: {time.perf_counter() - w0:.1f} s wall', file=sys.stderr, flush=True)
    _, t0, p0, _, _, _, T0, tau0 = results[0]
    times = [x for x in TIMES if x <= args.duration + 1e-9]
    print(
        f'{"bare law" if not args.supervised else "supervisor + limits"}, control '
        f'{args.rate:g} Hz, {Path(args.config).name}; reference lookahead one period; '
        'errors against the exact reference'
    )
    head = ['reference'] + [f'|e| {x:g} s' for x in times]
    head += [f'|v~| {times[-1]:g} s', f'|q~| {times[-1]:g} s']
    head += ['max|p - p_exact| m', 'max|dT| N', 'max|dtau| N m']
    print(' | '.join(head))
    print(' | '.join('---' for _ in head))
    for name, t, p, e, ev, q, T, tau in results:
        idx = [int(np.argmin(np.abs(t - x))) for x in times]
        m = min(len(T), len(T0))
        cells = [name] + [f'{e[i]:.3g} m' for i in idx]
        cells += [f'{ev[idx[-1]]:.3g} m/s', f'{q[idx[-1]]:.3g}']
        cells += [
            f'{np.max(np.linalg.norm(p[:m] - p0[:m], axis=1)):.3g}',
            f'{np.max(np.abs(T[:m] - T0[:m])):.3g}',
            f'{np.max(np.linalg.norm(tau[:m] - tau0[:m], axis=1)):.3g}',
        ]
        print(' | '.join(cells))
    print(
        f'(exact run: peak thrust {np.max(T0):.4g} N, peak |tau| '
        f'{np.max(np.linalg.norm(tau0, axis=1)):.4g} N m)'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
