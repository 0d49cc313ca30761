#!/usr/bin/env python3
"""Realtime bench shaped like a vehicle: mocap pose source -> controller -> bridge, wall clock.

Four processes in a private localhost DDS domain, none on sim time:

1. **pose + imu source** (this file, ``--role source``): what a mocap driver (vrpn_mocap,
   mocap4ros2) and a flight controller's gyro driver (MAVROS imu/data) deliver. A thread
   publishes ``imu`` then ``pose`` every 1/rate s of the monotonic clock, stamped with the send
   time on the ROS (system) clock, whatever the controller does: it never waits for an
   answer. The state is a rigid body (:class:`vtol_tracking.core.plant.RigidBodyPlant`, RK4,
   ``plant.*`` of the config) driven by the latest wrench the sink has received (zero-order
   hold, integrated over the real interval between stamps), so the controller closes the loop
   as in flight and its inputs look like flight data (a kinematic replay would hand it a pose
   that ignores its commands). The body stays at its initial state until the first wrench
   with positive thrust arrives (on its stand until the controller tracks). QoS: reliable,
   depth 10 (vrpn_mocap's ``create_publisher(.., 10)``, the simulator's reliability) or, with
   ``--best-effort``, the sensor-data profile (best effort, depth 5) of MAVROS
   ``local_position/pose`` and vrpn_mocap's ``sensor_data_qos``.
   The controller subscribes best effort either way.
2. **controller** (``config/paper.yaml``, ``mode: realtime``, ``use_sim_time: false``).
3. **trajectory_generator** (unless ``--reference-source internal``), on its wall-clock timer.
4. **wrench sink** (``--role sink``): a bridge. It timestamps each ``cmd/wrench`` on arrival
   (``time.monotonic``, the clock the source timestamps its sends with) and hands the latest
   wrench to the source through a 64-byte shared-memory seqlock (bridge -> autopilot ->
   vehicle), so no second DDS reader sits on ``cmd/wrench``. It subscribes as the package's
   bridges do (best effort, depth 1: ``topics.CMD_WRENCH.sub_qos``), or reliable, depth 10,
   with ``--sink-reliable`` (the controller's writer then keeps and acknowledges every
   command: about 1.4 % of a core more at 500 Hz on C).

Figures over a window that starts ``--warmup`` s after the first wrench reached the sink:

* pose -> wrench latency p50 / p99 / max: sink receive time minus source publish time of the
  pose with the same stamp (the wrench's stamp is the pose it answers);
* late: the wrench arrived after the next pose was published (more than one period);
  unanswered: no wrench carries that stamp;
* CPU of each process (utime + stime from /proc/<pid>/stat over the window), % of one core;
* |e|: the controller's last position error (its log at exit; not with diagnostics off).

    python bench/bench_realtime.py [--seconds 20] [--rate 500] [--reference-rate HZ]
        [--lookahead S] [--reference-source topics|internal] [--diagnostics-decimation N]
        [--best-effort] [--sink-reliable] [--chrt PRIORITY] [--controller-cpus CPUS]
        [--set NAME=VALUE] [--matrix]

``--matrix`` runs the options matrix of issue 12 (reference 500 / 100 Hz, internal reference,
diagnostics decimation 5 / 25 / off) one case after the other and prints one table.
"""

from __future__ import annotations

import argparse
import json
import math
import mmap
import os
import re
import struct
import sys
import tempfile
import threading
import time
from array import array
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

#: shared wrench slot: seq (even when consistent), stamp ns, fx fy fz tx ty tz (body FLU)
_SEQ = struct.Struct('<Q')
_DATA = struct.Struct('<q6d')
SLOT_BYTES = _SEQ.size + _DATA.size
#: diagnostics_decimation that publishes no controller/* topic in any realistic run
DECIMATION_OFF = 1000000


# --- the shared wrench slot ----------------------------------------------------------------------
class WrenchSlot:
    """Latest wrench, written by the sink and read by the source (a seqlock in a small file)."""

    def __init__(self, path: str, create: bool = False):
        if create:
            with open(path, 'wb') as fh:
                fh.write(b'\0' * SLOT_BYTES)
        self._fh = open(path, 'r+b')
        self._mm = mmap.mmap(self._fh.fileno(), SLOT_BYTES)
        self._seq = _SEQ.unpack_from(self._mm, 0)[0]

    def write(self, ns: int, vals) -> None:
        mm = self._mm
        self._seq += 1
        _SEQ.pack_into(mm, 0, self._seq)  # odd: being written
        _DATA.pack_into(mm, _SEQ.size, ns, *vals)
        self._seq += 1
        _SEQ.pack_into(mm, 0, self._seq)

    def read(self):
        """(count of wrenches written, stamp ns, 6 values) or None if never written / torn."""
        mm = self._mm
        for _ in range(3):
            s1 = _SEQ.unpack_from(mm, 0)[0]
            if s1 == 0:
                return None
            ns, *vals = _DATA.unpack_from(mm, _SEQ.size)
            if s1 == _SEQ.unpack_from(mm, 0)[0] and not s1 & 1:
                return s1 // 2, ns, vals
        return None

    def close(self) -> None:
        self._mm.close()
        self._fh.close()


# --- role: the pose + imu source ----------------------------------------------------------------
def source_main(argv) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--config', required=True)
    ap.add_argument('--rate', type=float, required=True)
    ap.add_argument('--best-effort', action='store_true')
    ap.add_argument('--slot', required=True)
    ap.add_argument('--out', required=True)
    a = ap.parse_args(argv)

    from vtol_tracking.config import load_scenario
    from vtol_tracking.core.plant import RigidBodyPlant
    from vtol_tracking.ros import cdr, convert, topics
    from vtol_tracking.ros.runtime import RuntimeNode, run

    class Source(RuntimeNode):
        NODE_NAME = 'bench_pose_source'

        def setup(self) -> None:
            scen = load_scenario(a.config)
            self.plant = RigidBodyPlant(scen.plant, scen.initial.plant_state())
            self.h = 1.0 / a.rate
            self.plant_rate = max(float(scen.plant_rate), a.rate)
            q = topics.Qos(reliable=False, depth=5) if a.best_effort else topics.Qos(True, 10)
            self.p_pose = self.create_publisher(
                topics.POSE.msg_class(), topics.POSE.name, q.profile()
            )
            self.p_imu = self.create_publisher(
                topics.IMU.msg_class(), topics.IMU.name, q.profile()
            )
            self.k_pose = cdr.StampedPacker(scen.world_frame, 7)
            self.k_imu = cdr.ImuPacker('base_link')
            self.convert = convert
            self.slot = WrenchSlot(a.slot)
            self.stamps = array('q')
            self.sent = array('d')  # monotonic time just before pose.publish
            self.overruns = 0
            self.armed = False
            self.running = True
            self.thread = threading.Thread(target=self._loop, name='mocap', daemon=True)
            self.thread.start()
            self.get_logger().info(
                f'pose + imu at {a.rate:g} Hz on the wall clock, '
                f'{"best effort (sensor data)" if a.best_effort else "reliable, depth 10"}'
            )

        def _loop(self) -> None:
            cv = self.convert
            plant, h, prate = self.plant, self.h, self.plant_rate
            u = (0.0, (0.0, 0.0, 0.0))
            nxt = time.monotonic()
            mono, wall_ns = time.monotonic, time.time_ns
            prev_ns = None
            while self.running:
                d = nxt - mono()
                if d > 0:
                    time.sleep(d)
                elif d < -h:
                    self.overruns += 1  # descheduled: re-anchor rather than burst
                    nxt = mono()
                nxt += h
                w = self.slot.read()
                if w is not None:
                    got = cv.wrench_values_to_paper(w[2])
                    if got is not None:
                        u = got
                        self.armed = self.armed or u[0] > 0.0
                ns = wall_ns()
                if self.armed and prev_ns is not None:
                    # the body moves in real time: integrate over the interval between stamps
                    dt = min((ns - prev_ns) * 1e-9, 0.1)
                    plant.step(u[0], u[1], dt, max(1, int(math.ceil(dt * prate - 1e-6))))
                prev_ns = ns
                s = plant.flat
                self.p_imu.publish(
                    self.k_imu.pack(
                        ns,
                        cv.quat_p2r(s[6:10]),
                        cv.vec_p2r(s[10:13]),
                        cv.vec_p2r(plant.specific_force_body()),
                    )
                )
                m = self.k_pose.pack(ns, *cv.vec_p2r(s[0:3]), *cv.quat_p2r(s[6:10]))
                self.stamps.append(ns)
                self.sent.append(mono())
                self.p_pose.publish(m)

        def finish(self) -> None:
            self.running = False
            self.thread.join(timeout=1.0)
            _save(a.out, stamps=self.stamps, times=self.sent, overruns=[self.overruns])

    return run(Source, [sys.argv[0]])


# --- role: the wrench sink -----------------------------------------------------------------------
def sink_main(argv) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--slot', required=True)
    ap.add_argument('--out', required=True)
    ap.add_argument('--reliable', action='store_true')
    a = ap.parse_args(argv)

    from vtol_tracking.ros import cdr, topics
    from vtol_tracking.ros.runtime import RuntimeNode, run

    class Sink(RuntimeNode):
        NODE_NAME = 'bench_wrench_sink'

        def setup(self) -> None:
            self.slot = WrenchSlot(a.slot)
            self.stamps = array('q')
            self.recv = array('d')
            unpack, mono = cdr.unpack_wrench_stamped, time.monotonic
            st, rv, write = self.stamps, self.recv, self.slot.write

            def on_wrench(buf):
                t = mono()
                ns, vals = unpack(buf)
                st.append(ns)
                rv.append(t)
                write(ns, vals)

            self.create_subscription(
                topics.CMD_WRENCH.msg_class(),
                topics.CMD_WRENCH.name,
                on_wrench,
                (topics.Qos(True, 10) if a.reliable else topics.CMD_WRENCH.sub_qos).profile(),
                raw=True,
            )

        def finish(self) -> None:
            _save(a.out, stamps=self.stamps, times=self.recv)

    return run(Sink, [sys.argv[0]])


def _save(path: str, **arrays) -> None:
    import numpy as np

    tmp = path + '.tmp.npz'
    np.savez(tmp, **{k: np.asarray(v) for k, v in arrays.items()})
    os.replace(tmp, path)


# --- the orchestrator ---------------------------------------------------------------------------
def _settings(config, reference_rate, lookahead, decimation) -> tuple:
    """(reference_rate Hz, lookahead s, diagnostics_decimation) of a case: the ones given, else
    the config file's, else the parameters' defaults."""
    from vtol_tracking.config import parameters_from_yaml
    from vtol_tracking.ros import params

    if reference_rate is not None and lookahead is None:
        lookahead = max(0.01, 2.0 / reference_rate)
    gen = parameters_from_yaml(config, 'trajectory_generator')
    ctl = parameters_from_yaml(config, 'controller')

    def default(values, name):
        return values[name] if name in values else params.SPEC_BY_NAME[name].default

    if reference_rate is None:
        reference_rate = float(default(gen, 'reference_rate'))
    if lookahead is None:
        lookahead = float(default(gen, 'lookahead'))
    if decimation is None:
        decimation = int(default(ctl, 'diagnostics_decimation'))
    return reference_rate, lookahead, decimation


LAST_STEP = re.compile(
    r'(\d+) steps; last t = [-\d.naife]+ s, \|e\| = ([-\d.naife+]+) m, mode (\w+)'
)


def run_case(
    config,
    rate: float = 500.0,
    reference_rate: float | None = None,
    lookahead: float | None = None,
    reference_source: str = 'topics',
    decimation: int | None = None,
    seconds: float = 20.0,
    warmup: float = 3.0,
    best_effort: bool = False,
    sink_reliable: bool = False,
    rt_priority: int | None = None,
    controller_params: dict | None = None,
    executor: str = 'events',
    log_root: Path | None = None,
    during=None,
    controller_argv=None,
    start_timeout: float = 90.0,
) -> dict:
    """One run; returns the latency, late/unanswered fractions and CPU per process.

    ``reference_rate``, ``lookahead`` and ``decimation`` (the controller's
    diagnostics_decimation) default to what the config file gives (else the parameters'
    defaults); a ``reference_rate`` given without ``lookahead`` gets max(0.01 s, 2 reference
    periods). ``rt_priority``: run all four
    processes SCHED_FIFO at that priority (``chrt -f``; root or CAP_SYS_NICE), as a vehicle's
    companion computer would run its control chain. ``during(procs, seconds)`` is
    called at the start of the measured window and must return after about ``seconds`` (a
    profiler attaches there); ``controller_argv(argv) -> argv`` may wrap the controller's
    command (cProfile).
    """
    import numpy as np

    from vtol_tracking.launcher import node_command, start_node, stop_processes
    from vtol_tracking.ros.domain import reserve_domain

    reference_rate, lookahead, decimation = _settings(
        config, reference_rate, lookahead, decimation
    )
    log_root = Path(log_root or tempfile.mkdtemp(prefix='bench_realtime_'))
    log_dir = Path(tempfile.mkdtemp(prefix='case_', dir=log_root))
    slot_dir = '/dev/shm' if os.path.isdir('/dev/shm') else str(log_dir)
    slot_path = os.path.join(slot_dir, f'vtol_bench_{os.getpid()}_{log_dir.name}.wrench')
    slot = WrenchSlot(slot_path, create=True)
    src_out, sink_out = str(log_dir / 'source.npz'), str(log_dir / 'sink.npz')
    common = {'executor': executor}
    ctrl_params = {
        **common,
        'mode': 'realtime',
        'control_rate': float(rate),
        'reference_source': reference_source,
        'diagnostics_decimation': int(decimation),
        **(controller_params or {}),
    }
    gen_params = {**common, 'reference_rate': float(reference_rate), 'lookahead': lookahead}
    me = [sys.executable, str(Path(__file__).resolve())]
    pre = ['chrt', '-f', str(int(rt_priority))] if rt_priority else []
    out = {
        'rate_hz': rate,
        'reference_rate_hz': reference_rate if reference_source == 'topics' else None,
        'lookahead_s': lookahead if reference_source == 'topics' else None,
        'reference_source': reference_source,
        'decimation': decimation,
        'best_effort': best_effort,
        'sink_reliable': sink_reliable,
        'rt_priority': rt_priority,
        'controller_params': controller_params or {},
        'logs': str(log_dir),
    }
    try:
        with reserve_domain() as lease:
            env = lease.env()
            procs = {}
            if reference_source == 'topics':
                argv = node_command(
                    'trajectory_generator', config, params=gen_params, use_sim_time=False
                )
                procs['generator'] = start_node('trajectory_generator', pre + argv, env, log_dir)
            argv = node_command('controller', config, params=ctrl_params, use_sim_time=False)
            if controller_argv is not None:
                argv = controller_argv(argv)
            procs['controller'] = start_node('controller', pre + argv, env, log_dir)
            sink = me + ['--role', 'sink', '--slot', slot_path, '--out', sink_out]
            sink += ['--reliable'] if sink_reliable else []
            procs['sink'] = start_node('sink', pre + sink, env, log_dir)
            procs['source'] = start_node(
                'source',
                pre
                + me
                + ['--role', 'source', '--config', str(config), '--rate', str(rate)]
                + ['--slot', slot_path, '--out', src_out]
                + (['--best-effort'] if best_effort else []),
                env,
                log_dir,
            )
            try:
                t0 = time.monotonic()
                while slot.read() is None:
                    dead = [n for n, p in procs.items() if p.poll() is not None]
                    if dead or time.monotonic() - t0 > start_timeout:
                        why = f'{", ".join(dead)} exited' if dead else 'no wrench in time'
                        tails = '\n'.join(f'--- {n}:\n{p.log_tail(8)}' for n, p in procs.items())
                        out['error'] = f'{why}\n{tails}'
                        return out
                    time.sleep(0.1)
                out['startup_s'] = round(time.monotonic() - t0, 2)
                time.sleep(warmup)
                cpu_a = {n: p.cpu_seconds() for n, p in procs.items()}
                t_a = time.monotonic()
                if during is not None:
                    during(procs, seconds)
                    left = seconds - (time.monotonic() - t_a)
                    if left > 0:
                        time.sleep(left)
                else:
                    time.sleep(seconds)
                t_b = time.monotonic()
                cpu_b = {n: p.cpu_seconds() for n, p in procs.items()}
                time.sleep(0.3)  # answers to the last poses of the window
            finally:
                codes = stop_processes(procs)
            out['exit_codes'] = codes
            out['cpu_percent'] = {
                n: round(100.0 * (cpu_b[n] - cpu_a[n]) / (t_b - t_a), 1)
                for n in procs
                if cpu_a.get(n) is not None and cpu_b.get(n) is not None
            }
            m = LAST_STEP.search(procs['controller'].log_text())
            if m:
                out['controller_steps'] = int(m.group(1))
                out['final_e_m'] = float(m.group(2))
                out['final_mode'] = m.group(3)
    finally:
        slot.close()
        try:
            os.unlink(slot_path)
        except OSError:
            pass
    try:
        src, snk = np.load(src_out), np.load(sink_out)
    except OSError as exc:
        out['error'] = f'no record from the source or the sink: {exc}'
        return out
    out.update(analyze(src['stamps'], src['times'], snk['stamps'], snk['times'], t_a, t_b))
    out['source_overruns'] = int(src['overruns'][0])
    return out


def analyze(pose_ns, pose_t, wrench_ns, wrench_t, t_a: float, t_b: float) -> dict:
    """Latency and lateness of the poses published in [t_a, t_b) (monotonic s)."""
    import numpy as np

    pose_ns, pose_t = np.asarray(pose_ns), np.asarray(pose_t)
    first = {}
    for ns, t in zip(np.asarray(wrench_ns).tolist(), np.asarray(wrench_t).tolist()):
        if ns not in first:
            first[ns] = t
    idx = np.nonzero((pose_t >= t_a) & (pose_t < t_b))[0]
    idx = idx[idx + 1 < pose_t.size]  # every measured pose has a successor
    lat, late, unanswered = [], 0, 0
    for i in idx.tolist():
        r = first.get(int(pose_ns[i]))
        if r is None:
            unanswered += 1
            continue
        lat.append(r - pose_t[i])
        if r > pose_t[i + 1]:
            late += 1
    n = idx.size
    lat = np.sort(np.array(lat)) if lat else np.array([math.nan])
    periods = np.diff(pose_t[idx]) if n > 1 else np.array([math.nan])
    pose_stamps = set(pose_ns.tolist())
    return {
        'poses': int(n),
        'pose_rate_hz': float((n - 1) / (pose_t[idx[-1]] - pose_t[idx[0]])) if n > 1 else 0.0,
        'pose_period_p99_ms': float(1e3 * np.percentile(periods, 99)) if n > 1 else math.nan,
        'latency_p50_ms': float(1e3 * np.percentile(lat, 50)),
        'latency_p99_ms': float(1e3 * np.percentile(lat, 99)),
        'latency_max_ms': float(1e3 * lat[-1]),
        'late_fraction': late / n if n else math.nan,
        'unanswered_fraction': unanswered / n if n else math.nan,
        'other_wrenches': sum(1 for ns in first if ns not in pose_stamps),
    }


# --- printing ------------------------------------------------------------------------------------
COLUMNS = (
    ('case', 16),
    ('ref Hz', 7),
    ('decim', 7),
    ('poses', 6),
    ('p50 ms', 7),
    ('p99 ms', 7),
    ('max ms', 7),
    ('late %', 7),
    ('unans %', 8),
    ('ctrl %', 7),
    ('gen %', 6),
    ('src %', 6),
    ('sink %', 7),
    ('|e| m', 8),
    ('mode', 8),
)


def _row(name: str, r: dict) -> str:
    if 'error' in r:
        return f'{name:<16} FAILED: {r["error"]}'
    cpu = r.get('cpu_percent', {})
    dec = r['decimation']
    cells = (
        name,
        'int' if r['reference_source'] == 'internal' else f'{r["reference_rate_hz"]:g}',
        'off' if dec >= DECIMATION_OFF else str(dec),
        str(r['poses']),
        f'{r["latency_p50_ms"]:.2f}',
        f'{r["latency_p99_ms"]:.2f}',
        f'{r["latency_max_ms"]:.1f}',
        f'{100 * r["late_fraction"]:.2f}',
        f'{100 * r["unanswered_fraction"]:.2f}',
        f'{cpu.get("controller", math.nan):.0f}',
        f'{cpu.get("generator", math.nan):.0f}' if 'generator' in cpu else '-',
        f'{cpu.get("source", math.nan):.0f}',
        f'{cpu.get("sink", math.nan):.0f}',
        f'{r.get("final_e_m", math.nan):.3g}' if dec < DECIMATION_OFF else '-',
        r.get('final_mode', '?'),
    )
    return ' '.join(f'{c:<{w}}' for c, (_, w) in zip(cells, COLUMNS))


def print_table(rows, file=sys.stdout) -> None:
    print(' '.join(f'{h:<{w}}' for h, w in COLUMNS), file=file)
    for name, r in rows:
        print(_row(name, r), file=file)
    file.flush()


def matrix_cases(args) -> list:
    """The options matrix of issue 12: (name, run_case keyword arguments)."""
    base = dict(
        rate=args.rate,
        seconds=args.seconds,
        warmup=args.warmup,
        best_effort=args.best_effort,
        sink_reliable=args.sink_reliable,
        rt_priority=args.chrt,
        controller_params=args.controller_params,
    )
    return [
        ('ref 500, dec 5', dict(base, reference_rate=500.0, decimation=5)),
        ('ref 100, dec 5', dict(base, reference_rate=100.0, lookahead=0.02, decimation=5)),
        ('internal, dec 5', dict(base, reference_source='internal', decimation=5)),
        ('ref 100, dec 25', dict(base, reference_rate=100.0, lookahead=0.02, decimation=25)),
        (
            'ref 100, dec off',
            dict(base, reference_rate=100.0, lookahead=0.02, decimation=DECIMATION_OFF),
        ),
        ('internal, dec off', dict(base, reference_source='internal', decimation=DECIMATION_OFF)),
    ]


def _param(text: str) -> tuple:
    """'name=value' -> (name, value as bool, int, float or str)."""
    name, sep, value = text.partition('=')
    if not sep:
        raise SystemExit(f'--set {text!r}: expected NAME=VALUE')
    low = value.lower()
    if low in ('true', 'false'):
        return name, low == 'true'
    for kind in (int, float):
        try:
            return name, kind(value)
        except ValueError:
            pass
    return name, value


def machine() -> str:
    """The CPU model, its count and the load average at start (printed with every bench)."""
    cpu = 'unknown cpu'
    try:
        with open('/proc/cpuinfo') as fh:
            for line in fh:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, 'getloadavg') else math.nan
    return f'{cpu}, {os.cpu_count()} CPUs, load average {load:.2f} at start'


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:2] == ['--role', 'source']:
        return source_main(argv[2:])
    if argv[:2] == ['--role', 'sink']:
        return sink_main(argv[2:])
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument('--seconds', type=float, default=20.0, help='measured window (s)')
    ap.add_argument('--warmup', type=float, default=3.0, help='s after the first wrench')
    ap.add_argument('--rate', type=float, default=500.0, help='pose rate = control_rate (Hz)')
    ap.add_argument(
        '--reference-rate', type=float, default=None, help="Hz (default: the config's)"
    )
    ap.add_argument(
        '--lookahead',
        type=float,
        default=None,
        help="s (default: the config's; with --reference-rate, 2 reference periods, >= 0.01)",
    )
    ap.add_argument('--reference-source', choices=('topics', 'internal'), default='topics')
    ap.add_argument(
        '--diagnostics-decimation', type=int, default=None, help="default: the config's"
    )
    ap.add_argument('--best-effort', action='store_true', help='sensor-data QoS on pose and imu')
    ap.add_argument(
        '--sink-reliable',
        action='store_true',
        help='the sink reads cmd/wrench reliable, depth 10 (default: as the bridges, best effort)',
    )
    ap.add_argument(
        '--chrt', type=int, default=None, metavar='PRIORITY', help='SCHED_FIFO for all four'
    )
    ap.add_argument(
        '--controller-cpus',
        default=None,
        metavar='CPUS',
        help="the controller's cpu_affinity: all its threads on these cores (e.g. '1'), as "
        'the launch argument controller_cpus (the same as --set cpu_affinity=CPUS)',
    )
    ap.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='NAME=VALUE',
        help='a controller parameter, e.g. visualization_rate=0 (repeatable)',
    )
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--matrix', action='store_true', help='run the options matrix')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    args.controller_params = dict(_param(x) for x in args.set)
    if args.controller_cpus:
        args.controller_params['cpu_affinity'] = args.controller_cpus
    log_root = Path(tempfile.mkdtemp(prefix='bench_realtime_'))
    print(f'machine: {machine()}', flush=True)
    if args.matrix:
        cases = matrix_cases(args)
    else:
        cases = [
            (
                'this run',
                dict(
                    rate=args.rate,
                    reference_rate=args.reference_rate,
                    lookahead=args.lookahead,
                    reference_source=args.reference_source,
                    decimation=args.diagnostics_decimation,
                    seconds=args.seconds,
                    warmup=args.warmup,
                    best_effort=args.best_effort,
                    sink_reliable=args.sink_reliable,
                    rt_priority=args.chrt,
                    controller_params=args.controller_params,
                ),
            )
        ]
    rows = []
    for name, kw in cases:
        r = run_case(args.config, executor=args.executor, log_root=log_root, **kw)
        rows.append((name, r))
        print(f'  {_row(name, r)}', file=sys.stderr, flush=True)
    print(
        f'realtime {args.rate:g} Hz, {args.seconds:g} s window after {args.warmup:g} s warm-up, '
        f'pose/imu {"best effort" if args.best_effort else "reliable"}, cmd/wrench read '
        f'{"reliable" if args.sink_reliable else "best effort (as the bridges)"}'
        f'{f", SCHED_FIFO {args.chrt}" if args.chrt else ""}'
        f'{"".join(f", {k}={v}" for k, v in args.controller_params.items())}'
        '; CPU in % of one core'
    )
    print_table(rows)
    if args.json:
        print(json.dumps([dict(r, case=n) for n, r in rows], indent=2, default=str))
    print(f'(logs in {log_root})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
