"""Synthetic bags with known answers (written with BagWriter and rosbags types, no ROS)."""

from __future__ import annotations

import numpy as np

from vtol_tracking.bag.write import BagWriter, jazzy_typestore, make_qos
from vtol_tracking.core import rotation

T0_NS = 1_700_000_000 * 10**9  # a wall-clock bag: times count from the first pose
RATE = 100.0
N = 1000  # 10 s
TAU = 1.0
E0 = np.array([0.3, -0.4, 0.0])  # |e(0)| = 0.5 m
GAP = range(500, 505)  # poses never sent: one 60 ms gap
LATE, MISSING = 700, 800  # a late command, a missing command
LATE_S, LATENCY_S = 0.05, 0.001


def signals():
    """Ground-truth arrays of the synthetic run (REP-103 frames), sample k at t = k / RATE."""
    t = np.arange(N) / RATE
    p_d = np.c_[np.cos(t), np.sin(t), 0.1 * t]
    pd_dot = np.c_[-np.sin(t), np.cos(t), 0.1 * np.ones_like(t)]
    e = E0 * np.exp(-t / TAU)[:, None]
    p = p_d + e
    v = pd_dot - e / TAU
    yaw = 0.5 * t
    q = np.c_[0 * t, 0 * t, np.sin(yaw / 2), np.cos(yaw / 2)]
    alpha = 0.2 * np.exp(-t)
    delta = np.c_[np.sin(alpha / 2), 0 * t, 0 * t, np.cos(alpha / 2)]
    q_d = rotation.multiply(q, delta)  # so Q~ = Q_d^-1 Q = delta^-1
    thrust = 30.0 + np.sin(t)
    tau = np.c_[0.1 * np.sin(t), 0.2 * np.cos(t), 0.05 * np.ones_like(t)]
    return dict(
        t=t,
        p_d=p_d,
        v_d=pd_dot,
        e=e,
        p=p,
        v=v,
        q=q,
        q_d=q_d,
        alpha=alpha,
        thrust=thrust,
        tau=tau,
        vhat=v + np.array([0.01, 0.0, 0.0]),
        omega=np.tile([0.0, 0.0, 0.5], (N, 1)),
    )


def write_synthetic(path, with_controller=True):
    ts = jazzy_typestore()
    T = ts.types
    s = signals()

    def hdr(k, frame='world'):
        sec, ns = divmod(T0_NS + k * 10_000_000, 10**9)
        return T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](sec, ns), frame)

    def v3(x):
        return T['geometry_msgs/msg/Vector3'](*map(float, x))

    def quat(x):
        return T['geometry_msgs/msg/Quaternion'](*map(float, x))

    def pose(pp, qq):
        return T['geometry_msgs/msg/Pose'](T['geometry_msgs/msg/Point'](*map(float, pp)), quat(qq))

    Twist, TwistStamped = T['geometry_msgs/msg/Twist'], T['geometry_msgs/msg/TwistStamped']
    cov = np.zeros(36)
    v_body = rotation.to_body(s['q'], s['v'])
    with BagWriter(path) as w:

        def conn(topic, typ):
            return w.add_topic(topic, typ, [make_qos()])

        c = {
            'pose': conn('/pose', 'geometry_msgs/msg/PoseStamped'),
            'ref': conn('/reference/pose', 'geometry_msgs/msg/PoseStamped'),
            'twist': conn('/reference/twist', 'geometry_msgs/msg/TwistStamped'),
        }
        if with_controller:
            c.update(
                odom=conn('/ground_truth/odom', 'nav_msgs/msg/Odometry'),
                vhat=conn('/controller/velocity_estimate', 'geometry_msgs/msg/TwistStamped'),
                att=conn('/controller/attitude_setpoint', 'geometry_msgs/msg/QuaternionStamped'),
                wd=conn(
                    '/controller/angular_velocity_setpoint', 'geometry_msgs/msg/Vector3Stamped'
                ),
                imu=conn('/imu', 'sensor_msgs/msg/Imu'),
                wrench=conn('/cmd/wrench', 'geometry_msgs/msg/WrenchStamped'),
            )

        def put(key, k, msg, delay_s=0.0):
            w.write(
                c[key],
                T0_NS + k * 10_000_000 + int(round(delay_s * 1e9)),
                bytes(ts.serialize_cdr(msg, type(msg).__msgtype__)),
            )

        ident = np.array([0.0, 0.0, 0.0, 1.0])
        for k in range(N):
            put('ref', k, T['geometry_msgs/msg/PoseStamped'](hdr(k), pose(s['p_d'][k], ident)))
            put('twist', k, TwistStamped(hdr(k), Twist(v3(s['v_d'][k]), v3((0, 0, 0)))))
            if k in GAP:
                continue
            put(
                'pose',
                k,
                T['geometry_msgs/msg/PoseStamped'](hdr(k), pose(s['p'][k], s['q'][k])),
                0.001,
            )
            if not with_controller:
                continue
            put(
                'odom',
                k,
                T['nav_msgs/msg/Odometry'](
                    hdr(k),
                    'base_link',
                    T['geometry_msgs/msg/PoseWithCovariance'](pose(s['p'][k], s['q'][k]), cov),
                    T['geometry_msgs/msg/TwistWithCovariance'](
                        Twist(v3(v_body[k]), v3(s['omega'][k])), cov
                    ),
                ),
            )
            put(
                'imu',
                k,
                T['sensor_msgs/msg/Imu'](
                    hdr(k, 'base_link'),
                    quat(s['q'][k]),
                    np.zeros(9),
                    v3(s['omega'][k]),
                    np.zeros(9),
                    v3((0, 0, 9.8)),
                    np.zeros(9),
                ),
                0.001,
            )
            if k == MISSING:
                continue
            d = 0.001 + (LATE_S if k == LATE else LATENCY_S)
            put(
                'wrench',
                k,
                T['geometry_msgs/msg/WrenchStamped'](
                    hdr(k, 'base_link'),
                    T['geometry_msgs/msg/Wrench'](v3((0, 0, s['thrust'][k])), v3(s['tau'][k])),
                ),
                d,
            )
            put('vhat', k, TwistStamped(hdr(k), Twist(v3(s['vhat'][k]), v3((0, 0, 0)))), d)
            put('att', k, T['geometry_msgs/msg/QuaternionStamped'](hdr(k), quat(s['q_d'][k])), d)
            put(
                'wd',
                k,
                T['geometry_msgs/msg/Vector3Stamped'](hdr(k, 'base_link'), v3(s['omega'][k])),
                d,
            )
    return s
