"""Write an offline simulation trace as a bag laid out like a recorded run (same topics/types).

    from vtol_tracking.bag.trace import write_trace_bag
    write_trace_bag(trace, 'bags/offline-paper', profile='compact')

Every recorded topic (vtol_tracking.bag.contract) gets one message per control step, stamped
with the sim time of the step (``/clock`` too); log times are the stamps, plus
``command_latency_s`` for the controller's outputs (they answer the pose). The trace must be
in REP-103 frames (``trace.frame == 'ros'``, what ``core.simulate`` returns). Signals the trace
does not hold are derived: reference accel/jerk/snap by finite differences of v_d, imu
linear acceleration as the specific force R(q)^T (dv/dt + g e_z) in the body frame (g: the
``gravity`` argument, the simulated plant's; :data:`DEFAULT_GRAVITY` by default),
ground_truth/odom's twist in the body (child) frame as nav_msgs specifies. QoS in the bag is
what the topic table (vtol_tracking.ros.topics) says the publishers offer.

Used by the tests (a bag whose metrics are known from the trace) and to compare recorded
runs with offline ones by the same tools (``vtol-tracking inspect``, ``plot``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core import rotation
from ..core.plant import PlantParams
from ..ros import cdr
from ..ros import topics as tp
from . import contract
from .write import BagWriter, WriterOptions, jazzy_typestore, make_qos

#: g (m/s^2) of the specific force when the caller does not give the trace's: the simulated
#: plant's default (``plant.gravity``).
DEFAULT_GRAVITY = PlantParams().gravity


def _ns(t) -> np.ndarray:
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def decimate_mask(stamps_ns, period_ns: int) -> np.ndarray:
    """The recorder's rate limit, vectorized: keep the first message of each period bucket."""
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    if not period_ns:
        return np.ones(stamps_ns.size, dtype=bool)
    b = stamps_ns // int(period_ns)
    keep = np.ones(b.size, dtype=bool)
    keep[1:] = b[1:] != b[:-1]
    return keep


def _check_frame(trace) -> None:
    if getattr(trace, 'frame', 'ros') != 'ros':
        raise ValueError(
            f"the trace is in the {trace.frame!r} frame; write bags from REP-103 traces ('ros')"
        )


def _derived(trace, gravity: float) -> dict:
    """The signals a trace does not hold (see the module docstring), with its stamps (ns)."""
    t = np.asarray(trace.t, dtype=float)
    v_d = np.asarray(trace.v_d, dtype=float)
    a_d = np.gradient(v_d, t, axis=0)
    j_d = np.gradient(a_d, t, axis=0)
    q = np.asarray(trace.q, dtype=float)
    v = np.asarray(trace.v, dtype=float)
    acc = np.gradient(v, t, axis=0) + np.array([0.0, 0.0, float(gravity)])
    return dict(
        t=t,
        ns=_ns(t),
        v_d=v_d,
        a_d=a_d,
        j_d=j_d,
        s_d=np.gradient(j_d, t, axis=0),
        q=q,
        f_body=rotation.to_body(q, acc),  # specific force in the body frame
        v_body=rotation.to_body(q, v),  # nav_msgs/Odometry twist: child frame
        sat=np.cumsum(np.asarray(getattr(trace, 'saturated', np.zeros(t.size)), dtype=int)),
    )


def trace_messages(
    trace,
    world_frame: str = 'world',
    body_frame: str = 'base_link',
    command_latency_s: float = 2e-4,
    status_period_s: float = 0.5,
    gravity: float = DEFAULT_GRAVITY,
    parameters: dict | None = None,
):
    """Yield (topic, log time ns, stamp ns, rosbags message) for each recorded topic of a trace.

    gravity: g of the plant that made the trace (m/s^2), for the imu's specific force.
    parameters: the controller's flat parameters (name -> float, int, bool, str or list of
    floats), written once on controller/parameters as the controller node latches them.
    """
    _check_frame(trace)
    ts = jazzy_typestore()
    T = ts.types
    Time = T['builtin_interfaces/msg/Time']
    Header = T['std_msgs/msg/Header']
    V3 = T['geometry_msgs/msg/Vector3']
    Pt = T['geometry_msgs/msg/Point']
    Qt = T['geometry_msgs/msg/Quaternion']
    Pose = T['geometry_msgs/msg/Pose']
    Twist = T['geometry_msgs/msg/Twist']
    Accel = T['geometry_msgs/msg/Accel']
    Wrench = T['geometry_msgs/msg/Wrench']
    PoseStamped = T['geometry_msgs/msg/PoseStamped']
    TwistStamped = T['geometry_msgs/msg/TwistStamped']
    AccelStamped = T['geometry_msgs/msg/AccelStamped']
    Vector3Stamped = T['geometry_msgs/msg/Vector3Stamped']
    QuaternionStamped = T['geometry_msgs/msg/QuaternionStamped']
    WrenchStamped = T['geometry_msgs/msg/WrenchStamped']
    Imu = T['sensor_msgs/msg/Imu']
    Odometry = T['nav_msgs/msg/Odometry']
    PoseWithCovariance = T['geometry_msgs/msg/PoseWithCovariance']
    TwistWithCovariance = T['geometry_msgs/msg/TwistWithCovariance']
    Clock = T['rosgraph_msgs/msg/Clock']

    d = _derived(trace, gravity)
    t, ns, v_d, a_d, j_d, s_d = d['t'], d['ns'], d['v_d'], d['a_d'], d['j_d'], d['s_d']
    q, f_body, v_body, sat = d['q'], d['f_body'], d['v_body'], d['sat']
    lat = int(round(command_latency_s * 1e9))
    zero3, zero9 = (0.0, 0.0, 0.0), np.zeros(9)
    zero36 = np.zeros(36)

    def hdr(k, frame):
        s, n = divmod(int(ns[k]), 1_000_000_000)
        return Header(Time(s, n), frame)

    def v3(x):
        return V3(float(x[0]), float(x[1]), float(x[2]))

    def quat(x):
        return Qt(float(x[0]), float(x[1]), float(x[2]), float(x[3]))

    def pose(k, p, qq):
        return Pose(Pt(float(p[0]), float(p[1]), float(p[2])), quat(qq))

    ident = np.array([0.0, 0.0, 0.0, 1.0])
    yield (
        tp.CONTROLLER_PARAMETERS.name,
        int(ns[0]),
        int(ns[0]),
        _parameter_event(ts, hdr(0, '').stamp, parameters or {}),
    )
    yield (
        tp.REFERENCE_PATH.name,
        int(ns[0]),
        int(ns[0]),
        _path_message(T, ns, trace.p_d, world_frame),
    )
    next_status = 0.0
    for k in range(t.size):
        st = int(ns[k])
        h_w, h_b = hdr(k, world_frame), hdr(k, body_frame)
        yield tp.CLOCK.name, st, st, Clock(h_w.stamp)
        yield tp.REFERENCE_POSE.name, st, st, PoseStamped(h_w, pose(k, trace.p_d[k], ident))
        yield tp.REFERENCE_TWIST.name, st, st, TwistStamped(h_w, Twist(v3(v_d[k]), v3(zero3)))
        yield tp.REFERENCE_ACCEL.name, st, st, AccelStamped(h_w, Accel(v3(a_d[k]), v3(zero3)))
        yield tp.REFERENCE_JERK.name, st, st, Vector3Stamped(h_w, v3(j_d[k]))
        yield tp.REFERENCE_SNAP.name, st, st, Vector3Stamped(h_w, v3(s_d[k]))
        yield tp.POSE.name, st, st, PoseStamped(h_w, pose(k, trace.p[k], q[k]))
        yield (
            tp.IMU.name,
            st,
            st,
            Imu(h_b, quat(q[k]), zero9, v3(trace.omega[k]), zero9, v3(f_body[k]), zero9),
        )
        yield (
            tp.GROUND_TRUTH_ODOM.name,
            st,
            st,
            Odometry(
                h_w,
                body_frame,
                PoseWithCovariance(pose(k, trace.p[k], q[k]), zero36),
                TwistWithCovariance(Twist(v3(v_body[k]), v3(trace.omega[k])), zero36),
            ),
        )
        yield (
            tp.CMD_WRENCH.name,
            st + lat,
            st,
            WrenchStamped(h_b, Wrench(v3((0.0, 0.0, trace.thrust[k])), v3(trace.tau[k]))),
        )
        yield (
            tp.VELOCITY_ESTIMATE.name,
            st + lat,
            st,
            TwistStamped(h_w, Twist(v3(trace.vhat[k]), v3(zero3))),
        )
        yield (
            tp.ATTITUDE_SETPOINT.name,
            st + lat,
            st,
            QuaternionStamped(h_w, quat(trace.q_d[k])),
        )
        yield (
            tp.ANGULAR_VELOCITY_SETPOINT.name,
            st + lat,
            st,
            Vector3Stamped(h_b, v3(trace.omega_d[k])),
        )
        yield tp.POSITION_ERROR.name, st + lat, st, Vector3Stamped(h_w, v3(trace.e[k]))
        if t[k] >= next_status or k == t.size - 1:
            next_status = t[k] + status_period_s
            yield tp.CONTROLLER_STATUS.name, st + lat, st, _status_message(T, h_w, k, trace, sat)


def _path_message(T, ns, p_d, world_frame: str):
    """nav_msgs/Path: up to 200 reference poses over the run (the generator's preview)."""
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    Pose, Pt, Qt = (
        T['geometry_msgs/msg/Pose'],
        T['geometry_msgs/msg/Point'],
        T['geometry_msgs/msg/Quaternion'],
    )

    def hdr(k):
        return Header(Time(*divmod(int(ns[k]), 1_000_000_000)), world_frame)

    idx = np.linspace(0, ns.size - 1, min(ns.size, 200)).astype(int)
    poses = [
        T['geometry_msgs/msg/PoseStamped'](
            hdr(i), Pose(Pt(*(float(x) for x in p_d[i][:3])), Qt(0.0, 0.0, 0.0, 1.0))
        )
        for i in idx
    ]
    return T['nav_msgs/msg/Path'](hdr(0), poses)


def _status_message(T, header, k: int, trace, sat):
    """diagnostic_msgs/DiagnosticArray: the controller's status after step k."""
    KeyValue = T['diagnostic_msgs/msg/KeyValue']
    e = float(np.linalg.norm(trace.e[k]))
    status = T['diagnostic_msgs/msg/DiagnosticStatus'](
        0,
        'controller',
        'offline trace',
        'vtol_tracking',
        [
            KeyValue('steps', str(k + 1)),
            KeyValue('position_error_m', f'{e:.6g}'),
            KeyValue('saturated_steps', str(int(sat[k]))),
        ],
    )
    return T['diagnostic_msgs/msg/DiagnosticArray'](header, [status])


def trace_payloads(
    trace,
    world_frame: str = 'world',
    body_frame: str = 'base_link',
    command_latency_s: float = 2e-4,
    status_period_s: float = 0.5,
    gravity: float = DEFAULT_GRAVITY,
    parameters: dict | None = None,
    keep=None,
):
    """The messages of :func:`trace_messages`, in the same order, as (topic, log time ns, stamp
    ns, CDR bytes): the bytes rosbags serializes from those messages, packed directly (the
    fixed layouts of vtol_tracking.ros.cdr) rather than through rosbags objects.

    keep : ``keep(topic, stamp_ns) -> bool`` called before a message is built; False skips it
    (a rate limit need not pack what it drops).
    """
    _check_frame(trace)
    ts = jazzy_typestore()
    T = ts.types
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    d = _derived(trace, gravity)
    t, ns = d['t'], d['ns']
    lat = int(round(command_latency_s * 1e9))
    keep = keep or (lambda topic, stamp: True)

    def ser(msg) -> bytes:
        return bytes(ts.serialize_cdr(msg, type(msg).__msgtype__))

    def rows(x) -> list:
        return np.asarray(x, dtype=float).tolist()

    st0 = int(ns[0])
    if keep(tp.CONTROLLER_PARAMETERS.name, st0):
        stamp = Time(*divmod(st0, 1_000_000_000))
        event = _parameter_event(ts, stamp, parameters or {})
        yield tp.CONTROLLER_PARAMETERS.name, st0, st0, ser(event)
    if keep(tp.REFERENCE_PATH.name, st0):
        yield tp.REFERENCE_PATH.name, st0, st0, ser(_path_message(T, ns, trace.p_d, world_frame))
    clock = cdr.ClockPacker().pack
    w7, w6, w4, w3 = (cdr.StampedPacker(world_frame, n).pack for n in (7, 6, 4, 3))
    b6, b3 = (cdr.StampedPacker(body_frame, n).pack for n in (6, 3))
    imu = cdr.ImuPacker(body_frame).pack
    odom = cdr.OdometryPacker(world_frame, body_frame).pack
    p, p_d, q, q_d = rows(trace.p), rows(trace.p_d), rows(d['q']), rows(trace.q_d)
    v_d, a_d, j_d, s_d = rows(d['v_d']), rows(d['a_d']), rows(d['j_d']), rows(d['s_d'])
    omega, omega_d, f_body, v_body = (
        rows(trace.omega),
        rows(trace.omega_d),
        rows(d['f_body']),
        rows(d['v_body']),
    )
    thrust, tau, vhat, e = rows(trace.thrust), rows(trace.tau), rows(trace.vhat), rows(trace.e)
    zero3 = (0.0, 0.0, 0.0)
    ident = (0.0, 0.0, 0.0, 1.0)
    steps = ns.tolist()
    # (topic, log-time offset, payload of step k and stamp s); the order of trace_messages
    per_step = (
        (tp.CLOCK.name, 0, lambda k, s: clock(s)),
        (tp.REFERENCE_POSE.name, 0, lambda k, s: w7(s, *p_d[k], *ident)),
        (tp.REFERENCE_TWIST.name, 0, lambda k, s: w6(s, *v_d[k], *zero3)),
        (tp.REFERENCE_ACCEL.name, 0, lambda k, s: w6(s, *a_d[k], *zero3)),
        (tp.REFERENCE_JERK.name, 0, lambda k, s: w3(s, *j_d[k])),
        (tp.REFERENCE_SNAP.name, 0, lambda k, s: w3(s, *s_d[k])),
        (tp.POSE.name, 0, lambda k, s: w7(s, *p[k], *q[k])),
        (tp.IMU.name, 0, lambda k, s: imu(s, q[k], omega[k], f_body[k])),
        (
            tp.GROUND_TRUTH_ODOM.name,
            0,
            lambda k, s: odom(s, (*p[k], *q[k]), (*v_body[k], *omega[k])),
        ),
        (tp.CMD_WRENCH.name, lat, lambda k, s: b6(s, 0.0, 0.0, thrust[k], *tau[k])),
        (tp.VELOCITY_ESTIMATE.name, lat, lambda k, s: w6(s, *vhat[k], *zero3)),
        (tp.ATTITUDE_SETPOINT.name, lat, lambda k, s: w4(s, *q_d[k])),
        (tp.ANGULAR_VELOCITY_SETPOINT.name, lat, lambda k, s: b3(s, *omega_d[k])),
        (tp.POSITION_ERROR.name, lat, lambda k, s: w3(s, *e[k])),
    )
    next_status = 0.0
    for k, st in enumerate(steps):
        for topic, dt, make in per_step:
            if keep(topic, st):
                yield topic, st + dt, st, make(k, st)
        if t[k] >= next_status or k == t.size - 1:
            next_status = t[k] + status_period_s
            if keep(tp.CONTROLLER_STATUS.name, st):
                h_w = Header(Time(*divmod(st, 1_000_000_000)), world_frame)
                msg = _status_message(T, h_w, k, trace, d['sat'])
                yield tp.CONTROLLER_STATUS.name, st + lat, st, ser(msg)


def write_trace_bag(
    trace,
    path,
    *,
    profile: str = 'full',
    rates: dict | None = None,
    options: WriterOptions | None = None,
    namespace: str = '',
    gravity: float = DEFAULT_GRAVITY,
    parameters: dict | None = None,
) -> Path:
    """Write ``trace`` as a bag (see the module docstring); ``profile``/``rates`` rate-limit
    topics exactly as the recorder does (on header stamps); ``gravity``: the plant's g (m/s^2);
    ``parameters``: the controller's flat parameters for controller/parameters (see
    :func:`trace_messages`). Returns the bag path."""
    table = contract.parse_rates(rates or {}, profile)
    specs = {s.name: s for s in contract.CONTRACT}
    ns = namespace.rstrip('/')

    def full(name):
        return name if name.startswith('/') else f'{ns}/{name}'

    periods = {}
    for name in specs:
        hz = contract.max_rate(table, name, full(name))
        periods[name] = int(round(1e9 / hz)) if hz else 0
    last_bucket: dict = {}
    custom = {
        'vtol_tracking.source': 'offline trace',
        'vtol_tracking.max_rates': ','.join(f'{g}={r:g}' for g, r in table) or 'none',
    }

    def keep(topic, stamp_ns) -> bool:
        per = periods[topic]
        if per:
            b = stamp_ns // per
            if last_bucket.get(topic) == b:
                return False
            last_bucket[topic] = b
        return True

    with BagWriter(path, options, custom) as w:
        conns = {}
        for topic, log_ns, _, data in trace_payloads(
            trace, gravity=gravity, parameters=parameters, keep=keep
        ):
            c = conns.get(topic)
            if c is None:
                spec = specs[topic]
                c = conns[topic] = w.add_topic(
                    full(topic),
                    spec.msgtype,
                    [
                        make_qos(
                            reliable=spec.qos.reliable,
                            transient_local=spec.qos.transient_local,
                            depth=spec.qos.depth,
                        )
                    ],
                )
            w.write(c, log_ns, data)
    return Path(path)


__all__ = ['write_trace_bag', 'trace_messages', 'trace_payloads', 'decimate_mask']


def _parameter_event(ts, stamp, parameters: dict):
    """An rcl_interfaces/ParameterEvent (rosbags) holding ``parameters`` for /controller."""
    T = ts.types
    Value, Param = T['rcl_interfaces/msg/ParameterValue'], T['rcl_interfaces/msg/Parameter']
    empty = dict(
        bool_value=False,
        integer_value=0,
        double_value=0.0,
        string_value='',
        byte_array_value=np.zeros(0, dtype=np.uint8),
        bool_array_value=np.zeros(0, dtype=bool),
        integer_array_value=np.zeros(0, dtype=np.int64),
        double_array_value=np.zeros(0, dtype=float),
        string_array_value=[],
    )

    def value(v):
        # rcl_interfaces ParameterType: 1 bool, 2 integer, 3 double, 4 string, 8 double array
        if isinstance(v, bool):
            return Value(type=1, **{**empty, 'bool_value': v})
        if isinstance(v, int):
            return Value(type=2, **{**empty, 'integer_value': v})
        if isinstance(v, float):
            return Value(type=3, **{**empty, 'double_value': v})
        if isinstance(v, str):
            return Value(type=4, **{**empty, 'string_value': v})
        return Value(type=8, **{**empty, 'double_array_value': np.asarray(v, dtype=float)})

    return T['rcl_interfaces/msg/ParameterEvent'](
        stamp=stamp,
        node='/controller',
        new_parameters=[Param(name=k, value=value(v)) for k, v in sorted(parameters.items())],
        changed_parameters=[],
        deleted_parameters=[],
    )
