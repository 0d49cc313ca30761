"""Helpers of the node integration tests: start the node processes, collect what they publish.

The processes run on real DDS in the test's private domain (``ros_env`` / ``in_process_ros``
fixtures). The collector is an rclpy node in the test process with raw (bytes) subscriptions,
so keeping every cmd/wrench of a run costs almost nothing and comparisons are bit-exact.
Timeouts here only keep a broken run from hanging; no test asserts on wall-clock time.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from vtol_tracking.launcher import start_vehicle, stop_processes
from vtol_tracking.ros import cdr
from vtol_tracking.ros import topics as vtol_topics
from vtol_tracking.ros.private import PrivateNode

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config'


class Collector(PrivateNode):
    """Raw subscriptions to a vehicle's outputs, keyed by (namespace, topic)."""

    #: stream topics kept as raw CDR bytes (their stamps are read with cdr.header)
    RAW = ('cmd/wrench', 'controller/position_error')

    def __init__(
        self,
        namespaces=('',),
        topics=('cmd/wrench', 'controller/position_error', 'controller/status'),
    ):
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        super().__init__('test_collector')
        self.data: dict = {}
        self.subs = {}
        self._settled: set = set()
        # a deep reader queue: the DDS thread keeps acknowledging while Python lags behind, so a
        # slow test process never makes the (depth 10, keep-last) writers drop samples for it
        deep = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        for ns in namespaces:
            for topic in topics:
                typ = vtol_topics.BY_NAME[topic].msg_class()  # the one topic table
                full = (ns.rstrip('/') + '/' + topic) if ns else topic
                key = (ns, topic)
                self.data[key] = []
                raw = topic in self.RAW
                self.subs[key] = self.node.create_subscription(
                    typ, full, (lambda m, k=key: self.data[k].append(m)), deep, raw=raw
                )

    def wait_for(self, namespace: str = '') -> str:
        """The simulator's ``wait_for`` (relative topics of its namespace) so that it starts only
        once this collector is in the graph."""
        out = []
        for ns, topic in self.subs:
            if topic.endswith('status') or ns != namespace:
                continue
            n = 2 if topic == 'cmd/wrench' else 1  # the simulator listens to cmd/wrench too
            out.append(f'{topic}={n}')
        return ','.join(out)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def spin_until(self, predicate, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def call(self, client, request, timeout: float = 30.0, idempotent: bool = True):
        """Call a service and return its response.

        Fast DDS drops a reply when the server has not matched the client's reply reader within
        100 ms of the request (ros2/rmw_fastrtps#390, #467), which a loaded machine can hit just
        after ``service_is_ready()``. An idempotent request is re-sent when its reply is lost;
        any other is sent once, after :meth:`_settle` has seen the server match this client.
        """
        end = time.monotonic() + timeout
        assert self.spin_until(client.service_is_ready, timeout), (
            f'service {client.srv_name} not available'
        )
        if not idempotent and id(client) not in self._settled:
            self._settle(client, max(0.0, end - time.monotonic()))
        self._settled.add(id(client))
        while True:
            fut = client.call_async(request)
            left = max(0.0, end - time.monotonic())
            if self.spin_until(fut.done, min(3.0, left) if idempotent else left):
                return fut.result()
            client.remove_pending_request(fut)
            assert idempotent and time.monotonic() < end, (
                f'no reply from {client.srv_name} within {timeout} s'
            )

    def _server_node(self, srv_name: str):
        """(name, namespace) of the node that offers ``srv_name``, or None."""
        for name, ns in self.node.get_node_names_and_namespaces():
            try:
                services = self.node.get_service_names_and_types_by_node(name, ns)
            except Exception:  # the node left the graph meanwhile
                continue
            if any(s == srv_name for s, _ in services):
                return name, ns
        return None

    def _settle(self, client, timeout: float) -> None:
        """Wait until the server's participant has matched ``client``'s reply reader.

        A reply to a probe client created after ``client`` proves it: the server's participant
        learns this participant's readers in creation order (reliable, ordered discovery), and
        matching a reader matches it with every local writer, ``client``'s reply writer too.
        The probe is an idempotent ListParameters of the same node, so it may be re-sent.
        """
        from rcl_interfaces.srv import ListParameters

        server = None

        def offered() -> bool:
            nonlocal server
            server = self._server_node(client.srv_name)
            return server is not None

        assert self.spin_until(offered, timeout), f'no node offers {client.srv_name}'
        name, ns = server
        probe = self.node.create_client(
            ListParameters, (ns.rstrip('/') + '/' + name) + '/list_parameters'
        )
        try:
            self.call(probe, ListParameters.Request(), timeout=timeout)
        finally:
            self.node.destroy_client(probe)

    def wait_for_end(self, end_ns: int, namespace: str = '', timeout: float = 10.0) -> bool:
        """Spin until no stream topic of ``namespace`` (cmd/wrench, controller/*) has a sample
        still due at or before ``end_ns``: its latest stamp plus the interval between its last
        two is past the end (decimated topics end short of it) - the run's tail. Stamps that
        lag the clock (a pose latency) need an earlier ``end_ns``."""
        keys = [k for k in self.data if k[0] == namespace and k[1] in self.RAW]

        def complete(k) -> bool:
            stamps = sorted(cdr.header(b)[0] for b in self.data[k][-5:])
            if len(stamps) < 2:
                return False
            return stamps[-1] >= end_ns or stamps[-1] + (stamps[-1] - stamps[-2]) > end_ns

        return self.spin_until(lambda: all(complete(k) for k in keys), timeout)

    def wrenches(self, ns: str = '') -> dict:
        """stamp ns -> raw CDR bytes of the cmd/wrench answering it."""
        out = {}
        for b in self.data[(ns, 'cmd/wrench')]:
            out[cdr.header(b)[0]] = bytes(b)
        return out

    def errors(self, ns: str = '') -> dict:
        """stamp ns -> |e| (m) from controller/position_error."""
        out = {}
        for b in self.data[(ns, 'controller/position_error')]:
            t, (x, y, z) = cdr.unpack_vector3_stamped(b)
            out[t] = math.sqrt(x * x + y * y + z * z)
        return out

    def status(self, ns: str = '', topic: str = 'controller/status') -> dict:
        msgs = self.data[(ns, topic)]
        if not msgs:
            return {}
        return {kv.key: kv.value for kv in msgs[-1].status[0].values}


def start_matched(
    collector: Collector,
    config,
    env,
    log_dir,
    namespace: str = '',
    mode: str = 'lockstep',
    duration: float = 0.0,
    extra: dict | None = None,
    executables: dict | None = None,
    timeout: float = 60.0,
) -> dict:
    """Start trajectory_generator and controller, wait until the collector is matched with the
    controller's outputs, then start the simulator (so nothing from t = 0 on is missed)."""
    extra = {k: dict(v) for k, v in (extra or {}).items()}
    sim_extra = extra.setdefault('simulator', {})
    sim_extra.setdefault('wait_for', collector.wait_for(namespace or ''))
    sim_extra.setdefault('wrench_timeout', 20.0)
    log_dir = Path(log_dir)
    procs = start_vehicle(
        config,
        env,
        log_dir,
        namespace or None,
        mode,
        duration,
        extra,
        executables=executables,
        nodes=('trajectory_generator', 'controller'),
    )
    subs = [
        sub
        for (ns, topic), sub in collector.subs.items()
        if ns == (namespace or '')
        and topic in ('cmd/wrench', 'controller/position_error', 'controller/status')
    ]
    ok = collector.spin_until(
        lambda: (
            all(s.get_publisher_count() >= 1 for s in subs)
            or any(p.poll() is not None for p in procs.values())
        ),
        timeout,
    )
    if not ok or any(p.poll() is not None for p in procs.values()):
        stop_processes(procs)
        raise AssertionError('controller did not come up:\n' + procs['controller'].log_tail(30))
    procs.update(
        start_vehicle(
            config,
            env,
            log_dir,
            namespace or None,
            mode,
            duration,
            extra,
            executables=executables,
            nodes=('simulator',),
        )
    )
    return procs


def run_lockstep(
    config,
    env,
    log_dir,
    duration: float,
    collector: Collector,
    namespace: str = '',
    extra: dict | None = None,
    timeout: float = 240.0,
    mode: str = 'lockstep',
    executables: dict | None = None,
    on_running=None,
    stamp_lag: float = 0.0,
):
    """Start one vehicle, wait for its simulator to reach ``duration`` and exit; stop the rest.

    ``on_running()`` is called once the run is over, while the other nodes still live (to read
    the graph). ``stamp_lag`` (s): how far the last command's stamp lags the clock (the
    simulator's pose latency). Returns (simulator exit code, processes). The processes are
    always stopped.
    """
    procs = start_matched(
        collector, config, env, log_dir, namespace, mode, duration, extra, executables
    )
    try:
        sim = procs['simulator']
        collector.spin_until(lambda: sim.poll() is not None, timeout)
        rc = sim.poll()
        if rc == 0 and duration > 0:  # the last messages in flight
            collector.wait_for_end(int(round((duration - stamp_lag) * 1e9)), namespace)
        if on_running is not None:
            on_running()
    finally:
        codes = stop_processes(procs)
    for name, code in codes.items():
        assert code == 0, f'{name} exited with {code}:\n{procs[name].log_tail(30)}'
    return rc, procs


def derived_config(base: str, path: Path, edit) -> Path:
    """Write (to ``path``) the shipped ``config/<base>`` with ``edit(params)`` applied to its
    ``/**: ros__parameters`` mapping in place; returns ``path``. The YAML is written without
    aliases (rcl's parameter parser does not take them), so ``edit`` may share lists."""
    import yaml

    class _NoAliases(yaml.SafeDumper):
        def ignore_aliases(self, data):
            return True

    doc = yaml.safe_load((CONFIG / base).read_text())
    edit(doc['/**']['ros__parameters'])
    path.write_text(yaml.dump(doc, Dumper=_NoAliases))
    return path


def light_realtime_config(path: Path) -> Path:
    """Write (to ``path``) mocap.yaml at 100 Hz, hovering at (0, 0, 1.2) from (0.6, -0.6, 0.8),
    with px4_thrust_torque.yaml's gains (certified at 100 Hz, h lambda_max = 0.90): a realtime
    loop a slow core sustains (mocap.yaml's 250 Hz needs ~60 % of one for the controller alone,
    paper.yaml's 500 Hz more than a core for the three nodes). Returns ``path``."""

    def edit(p):
        p['gains']['k_omega'] = 2.0
        p['control_rate'] = p['imu_rate'] = p['reference_rate'] = 100.0
        p['trajectory'] = {'type': 'hover', 'position': [0.0, 0.0, 1.2]}
        p['initial']['position'] = [0.6, -0.6, 0.8]

    return derived_config('mocap.yaml', path, edit)


def value_at(series: dict, t: float) -> float:
    """Value of a stamp-keyed series at the stamp nearest t (s)."""
    k = min(series, key=lambda s: abs(s * 1e-9 - t))
    assert abs(k * 1e-9 - t) < 0.05, f'no sample near t = {t} s'
    return series[k]
