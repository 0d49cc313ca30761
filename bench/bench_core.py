"""Core benchmarks: controller step time and offline simulation speed. Prints figures.

python bench/bench_core.py [--steps 20000]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from vtol_tracking.config import load_scenario
from vtol_tracking.core import _fastlaw, frames
from vtol_tracking.core.controller import VelocityFreeController
from vtol_tracking.core.simulate import simulate

REPO = Path(__file__).resolve().parents[1]


def machine() -> str:
    cpu = 'unknown cpu'
    try:
        for line in open('/proc/cpuinfo'):
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f'{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, '
        f'numpy {np.__version__}'
    )


def bench_step(fast: bool, steps: int) -> tuple:
    scen = load_scenario(REPO / 'config' / 'paper.yaml')
    traj = scen.make_trajectory()
    refs = [frames.reference_ros_to_paper(traj.sample(k * 1e-3)) for k in range(200)]
    ctrl = VelocityFreeController(scen.gains, scen.vehicle, fast=fast)
    p, Q, w = [-2.0, 5.0, -1.0], [0.01, 0.02, 0.0, 1.0], [0.1, -0.2, 0.05]
    times = []
    clock = time.perf_counter_ns
    for k in range(steps):
        r = refs[k % 200]
        t0 = clock()
        ctrl.step(k * 1e-3, p, Q, w, r)
        times.append(clock() - t0)
    times.sort()
    return statistics.median(times) / 1e3, times[int(0.99 * len(times))] / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--steps', type=int, default=20000)
    ap.add_argument('--duration', type=float, default=40.0)
    args = ap.parse_args()
    print(f'machine: {machine()}')
    # the float form in Python is the key that compares machines (issue 12's rule: B runs it in
    # 39.4 us); the compiled form (core/_claw.c, the same doubles) is what runs by default
    forms = [('float form, Python: the machine key', True, False)]
    if _fastlaw.BUILT:
        forms.insert(0, ('float form, compiled: the default', True, True))
    else:
        print('(core/_claw.c is not built: the float form runs in Python)')
    forms.append(('numpy reference form', False, False))
    was = _fastlaw.COMPILED
    for label, fast, compiled in forms:
        _fastlaw.set_compiled(compiled)
        med, p99 = bench_step(fast, args.steps if fast else args.steps // 10)
        print(f'controller step ({label}): median {med:.1f} us, p99 {p99:.1f} us')
    _fastlaw.set_compiled(was)
    scen = load_scenario(REPO / 'config' / 'paper.yaml')
    tr = simulate(scen, duration=args.duration, control_rate=1000.0, plant_rate=1000.0)
    print(
        f'offline simulation (1 kHz control, RK4 plant 1 kHz, '
        f'{args.duration:g} s paper scenario): '
        f'{args.duration / tr.wall_time:.1f} simulated s per wall s ({tr.wall_time:.2f} s wall)'
    )


if __name__ == '__main__':
    main()
