#!/usr/bin/env python3
"""Recorder throughput: prints figures, asserts nothing.

    python bench/bench_recorder.py [--duration 10] [--saturation 5] [--executor events|single]

1. callback path (in process, no DDS): the recorder's per-message work (timestamp, rate-limit
   check, rosbags write into the pending chunk, chunk compression and flush) on PoseStamped-
   sized payloads, written directly vs. queued and written in batches.
2. demo rates: every contract topic at 500 Hz (vtol_tracking.bag.loadgen, pre-serialized
   messages) for --duration s, recorder in its own process; drops are counted exactly from
   the header stamps in the bag (message k of a topic is stamped start + k * 2 ms).
3. 20 k msg/s paced: every contract topic at 1200 Hz (20.4 k msg/s in total), drops as in 2.
4. saturation: the load generator publishes as fast as it can for --saturation s; the
   sustained rate is messages recorded over the span of their receive times.

Everything runs in a private DDS domain (vtol_tracking.ros.domain), localhost only. On a
2-core machine the publisher and the recorder share the CPU, so saturation figures are a
lower bound of the recorder alone.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def bench_callback(n: int = 200_000) -> None:
    from rclpy.serialization import serialize_message

    from vtol_tracking.bag.loadgen import make_message
    from vtol_tracking.bag.write import BagWriter, WriterOptions, header_stamp_ns, make_qos

    raw = bytes(serialize_message(make_message('pose', 0, 0)))
    print(f'== callback path, {n} PoseStamped ({len(raw)} B CDR), zstd chunks of 768 KiB')
    tmp = Path(tempfile.mkdtemp(prefix='bench_rec_'))
    try:
        for mode in ('direct', 'rate-limited', 'queued'):
            with BagWriter(tmp / mode, WriterOptions()) as w:
                conn = w.add_topic('/pose', 'geometry_msgs/msg/PoseStamped', [make_qos()])
                write, now = w.write, time.time_ns
                q: list = []
                period, bucket = 10_000_000, [None]
                t0 = time.perf_counter()
                if mode == 'direct':
                    for _ in range(n):
                        write(conn, now(), raw)
                elif mode == 'rate-limited':  # 1 of 5 kept; the stamp is parsed for each
                    for i in range(n):
                        b = (header_stamp_ns(raw) + i * 2_000_000) // period
                        if b == bucket[0]:
                            continue
                        bucket[0] = b
                        write(conn, now(), raw)
                else:
                    app = q.append
                    for i in range(n):
                        app((now(), raw))
                        if len(q) >= 256:
                            for t, d in q:
                                write(conn, t, d)
                            q.clear()
                    for t, d in q:
                        write(conn, t, d)
                dt = time.perf_counter() - t0
            size = sum(f.stat().st_size for f in (tmp / mode).iterdir())
            print(
                f'  {mode:<13} {n / dt:>10,.0f} msg/s  '
                f'{n * len(raw) / dt / 1e6:6.1f} MB/s of CDR in  '
                f'{size / 1e6:6.2f} MB on disk  ({1e6 * dt / n:.2f} us/msg)'
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


class Watcher:
    """recorder/status in this process (per-topic counts)."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node('bench_status', context=self.ctx)
        from rclpy.experimental import EventsExecutor

        self.ex = EventsExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.last: dict = {}
        self.node.create_subscription(DiagnosticArray, 'recorder/status', self._on, 10)

    def _on(self, msg):
        if msg.status:
            self.last = {kv.key: kv.value for kv in msg.status[0].values}

    def total(self) -> int:
        return int(self.last.get('messages', 0))

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)

    def close(self):
        self.ex.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def _cpu_s(pid: int) -> float:
    try:
        f = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return float('nan')


def run_recording(
    label: str, gen_args: list, env: dict, executor: str, topics_csv: str = 'all'
) -> None:
    from vtol_tracking.bag.read import read_bag

    tmp = Path(tempfile.mkdtemp(prefix='bench_rec_'))
    out = tmp / 'bag'
    rec = subprocess.Popen(
        [
            sys.executable,
            '-m',
            'vtol_tracking.nodes.recorder',
            '--ros-args',
            '-p',
            f'output:={out}',
            '-p',
            f'executor:={executor}',
            '-p',
            'status_period:=0.2',
            '-p',
            'discovery_period:=0.1',
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    watcher = Watcher()
    gen = None
    go = tmp / 'go'
    try:
        gen = subprocess.Popen(
            [
                sys.executable,
                '-m',
                'vtol_tracking.bag.loadgen',
                '--topics',
                topics_csv,
                '--content',
                'template',
                '--go-file',
                str(go),
                *gen_args,
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        # publish only once the recorder has matched every publisher (discovery is asymmetric)
        from vtol_tracking.bag.loadgen import TOPICS

        names = TOPICS if topics_csv == 'all' else topics_csv.split(',')
        want = [t if t.startswith('/') else '/' + t for t in names]
        end = time.monotonic() + 60
        while time.monotonic() < end and not all(
            int(watcher.last.get(f'publishers:{t}', 0)) >= 1 for t in want
        ):
            watcher.spin(0.05)
        go.touch()
        out_text, _ = gen.communicate(timeout=600)
        res = json.loads(out_text.strip().splitlines()[-1])
        if 'error' in res:
            print(f'  {label}: {res["error"]}')
            return
        # let the recorder drain: stop when its count no longer grows
        prev, stable = -1, 0
        while stable < 3:
            watcher.spin(0.4)
            cur = watcher.total()
            stable = stable + 1 if cur == prev else 0
            prev = cur
        cpu = _cpu_s(rec.pid)
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=60)
        d = read_bag(out)
        wall = res['wall_s']
        published = sum(res['published'].values())
        recorded = sum(len(s) for s in d.series.values())
        drops = {}
        for topic, n in res['published'].items():
            s = d.series.get(topic if topic.startswith('/') else '/' + topic)
            got = (
                set()
                if s is None
                else set(((s.t_ns - res['start_ns']) // res['period_ns']).tolist())
            )
            lost = sorted(set(range(n)) - got)
            if lost:
                drops[topic] = f'{len(lost)} (k = {lost[:3]}{"..." if len(lost) > 3 else ""})'
        size = sum(f.stat().st_size for f in out.iterdir())
        # sustained rate: messages over the span of their receive times (drain included)
        lo = min(int(s.t_log_ns.min()) for s in d.series.values() if len(s))
        hi = max(int(s.t_log_ns.max()) for s in d.series.values() if len(s))
        rate = recorded / max(1e-9, (hi - lo) / 1e9)
        print(
            f'  {label}: published {published} msgs in {wall:.2f} s '
            f'({published / wall:,.0f} msg/s, '
            f'{len(res["published"])} topics)'
        )
        print(
            f'    recorded {recorded} ({rate:,.0f} msg/s sustained over '
            f'{(hi - lo) / 1e9:.2f} s of receive times), '
            f'{size / 1e6:.2f} MB on disk ({size / wall / 1e6:.2f} MB/s), '
            f'recorder CPU {cpu:.2f} s '
            f'({1e6 * cpu / max(1, recorded):.1f} us/msg incl. DDS)'
        )
        print(
            f'    dropped {published - recorded} '
            f'({100 * (published - recorded) / max(1, published):.2f} %)'
            + (f': {drops}' if drops else '')
        )
    finally:
        watcher.close()
        if gen is not None and gen.poll() is None:
            gen.kill()
        if rec.poll() is None:
            rec.kill()
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument(
        '--duration', type=float, default=10.0, help='s at the demo rates (500 Hz per topic)'
    )
    ap.add_argument(
        '--saturation', type=float, default=5.0, help='s of publishing as fast as possible'
    )
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--skip-callback', action='store_true')
    a = ap.parse_args(argv)

    from vtol_tracking.bag.loadgen import TOPICS
    from vtol_tracking.ros.domain import reserve_domain

    print(
        f'cpus: {os.cpu_count()}, python {sys.version.split()[0]}, recorder executor: {a.executor}'
    )
    if not a.skip_callback:
        bench_callback()
    with reserve_domain() as lease:
        env = lease.env()  # with the Fast DDS profile, as `vtol-tracking sim`
        for k, v in env.items():
            if k.startswith('ROS_'):
                os.environ[k] = v
        print(
            f'== demo rates: every contract topic at 500 Hz for {a.duration:g} s '
            f'(domain {lease.domain_id})'
        )
        run_recording(
            f'500 Hz x {len(TOPICS)} topics',
            ['--rate', '500', '--duration', str(a.duration)],
            env,
            a.executor,
        )
        print(f'== 20 k msg/s paced: every contract topic at 1200 Hz for {a.duration:g} s')
        run_recording(
            f'1200 Hz x {len(TOPICS)} topics',
            ['--rate', '1200', '--duration', str(a.duration)],
            env,
            a.executor,
        )
        print(f'== saturation: publish as fast as possible for {a.saturation:g} s')
        run_recording(
            'all topics, round robin',
            ['--rate', '0', '--duration', str(a.saturation)],
            env,
            a.executor,
        )
        run_recording(
            'pose only', ['--rate', '0', '--duration', str(a.saturation)], env, a.executor, 'pose'
        )
    return 0


if __name__ == '__main__':
    sys.exit(main())
