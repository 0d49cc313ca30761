"""`vtol-tracking replay`: a recorded flight through the controller, offline.

    vtol-tracking replay BAG [--config CFG] [-p gains.k_q:=60 ...] [--out DIR]
                             [--what-if gains.k_q:=20 ...] [--timing auto|stamp|receive]
                             [--pose-topic T] [--imu-topic T] [--reference-prefix P]
                             [--wrench-topic T] [--namespace /uav1] [--json] [--strict]

The bag's ``pose``, ``imu`` and ``reference/*`` messages go through the controller node's own
computation (:class:`vtol_tracking.ros.pipeline.ControlPipeline`, built by the function the node
calls, from the same flat parameters), without DDS; the replayed ``cmd/wrench`` is packed as the
node packs it (:class:`vtol_tracking.ros.cdr.StampedPacker`) and compared, stamp by stamp, with
the recorded one.

**Parameters.** The controller latches every parameter it runs with on
``controller/parameters`` (rcl_interfaces/ParameterEvent). Replay takes the last event stamped
at or before the first pose; a later one is a gain change in flight and is applied from the
first pose stamped after it (gains the user fixed with --config or -p stay fixed). ``--config``
(a params file) and ``-p NAME:=VALUE`` override the bag's values; a bag without the topic needs
``--config``. Values are validated as the node validates them
(:func:`vtol_tracking.ros.params.check_values`).

**Timing.** ``stamp`` (the default for a ``mode: lockstep`` run) is the lockstep node exactly:
each pose is stepped, in the order recorded, once the imu and reference samples of its stamp are
in (imu samples stamped at or before it, reference samples up to the first one after it, as the
trajectory generator's lookahead delivers them); the clock is the stamp. ``receive`` (the
default for ``mode: realtime``) feeds every message in log-time order, with the log time (the
recorder's receive time) standing in for the controller's clock, the freshest gyro sample, and
the realtime watchdog's commands when no pose came for a while (the node's schedule,
:class:`vtol_tracking.core.failsafe.Watchdog`).

**Bit-identical** means the replayed cmd/wrench CDR bytes equal the recorded ones at every
stamp. It holds for a lockstep run recorded whole (recorder profile ``replay`` or ``full``)
and replayed with its own parameters. It cannot hold, and the summary says why
(``approximate``), when the recorder thinned the inputs (profile ``compact``: the poses are
decimated relative to ``control_rate``), for a realtime run (the controller's clock and arrival
order are not in the bag), or without the bag's parameters. With other parameters the replay is
a what-if: what this controller would have commanded on the recorded flight - open loop, the
vehicle's motion is the recorded one.

Any bag with a PoseStamped and an Imu topic replays (a mocap flight recorded with ``ros2 bag
record``): topic names are options; without reference topics the reference is the config's
``trajectory.*`` from the first pose (``reference_source: internal``).
"""

from __future__ import annotations

import bisect
import json
import math
import operator
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.failsafe import Watchdog
from ..errors import BagReadError, CdrError, ParameterError, ReplayError
from ..exit_codes import EXIT_BAG, EXIT_OK, EXIT_USAGE
from ..ros import cdr, convert, io, topics
from ..ros.sync import ACCEL, JERK, POSE, SNAP

TIMINGS = ('auto', 'stamp', 'receive')
_REF_SLOTS = (('pose', POSE, 7), ('accel', ACCEL, 3), ('jerk', JERK, 3), ('snap', SNAP, 3))
#: The reference topics the controller reads, by part (``<reference_prefix>/<part>``).
_REF_TOPICS = {
    'pose': topics.REFERENCE_POSE,
    'accel': topics.REFERENCE_ACCEL,
    'jerk': topics.REFERENCE_JERK,
    'snap': topics.REFERENCE_SNAP,
}
#: 'reference', the table's prefix of those topics
_REF_PREFIX = topics.REFERENCE_POSE.name.rpartition('/')[0]
#: stamps beyond this (s) are wall-clock time: times are then shown from the first pose
_WALL_CLOCK_S = 1e8


# --- topics --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ReplayTopics:
    """Where the controller's inputs and outputs are in a bag. Relative names match
    ``/<name>`` or ``<ns>/<name>`` (:meth:`vtol_tracking.bag.read.TopicNames.resolve`).

    ``reference_prefix``: the four reference topics are ``<prefix>/pose``, ``/accel``,
    ``/jerk``, ``/snap`` (``reference/twist`` is not read: the controller never reads it).
    """

    pose: str = topics.POSE.name
    imu: str = topics.IMU.name
    reference_prefix: str = _REF_PREFIX
    wrench: str = topics.CMD_WRENCH.name
    parameters: str = topics.CONTROLLER_PARAMETERS.name
    odom: str = topics.GROUND_TRUTH_ODOM.name
    namespace: str = ''

    def __post_init__(self):
        for k in ('pose', 'imu', 'reference_prefix', 'wrench', 'parameters', 'odom'):
            v = getattr(self, k)
            if not isinstance(v, str) or not v.strip('/'):
                raise ValueError(f'topic name for {k} must be a non-empty ROS name, got {v!r}')
        if self.namespace and not self.namespace.startswith('/'):
            raise ValueError(f'namespace must be absolute (start with /), got {self.namespace!r}')

    def reference(self, part: str) -> str:
        return f'{self.reference_prefix.rstrip("/")}/{part}'

    def resolve(self, name: str, available) -> str | None:
        from .read import TopicNames

        return TopicNames(namespace=self.namespace).resolve(name, available)


# --- reading -------------------------------------------------------------------------------------
@dataclass
class BagInputs:
    """The controller's inputs and outputs of a bag, decoded as the node decodes them.

    poses: (log ns, stamp ns, (x, y, z, qx, qy, qz, qw), frame_id) in bag order; imus: (log ns,
    stamp ns, (wx, wy, wz)); refs: (log ns, stamp ns, slot, values); wrenches: (log ns, stamp
    ns, CDR bytes, (fx, fy, fz, tx, ty, tz)); parameters: (log ns, stamp ns, {name: value});
    odom: (stamp ns (N,), world velocity (N, 3) m/s) or None. REP-103 throughout.
    """

    path: Path
    names: dict  # role -> bag topic (None: absent)
    poses: list = field(default_factory=list)
    imus: list = field(default_factory=list)
    refs: list = field(default_factory=list)
    wrenches: list = field(default_factory=list)
    parameters: list = field(default_factory=list)
    odom: tuple | None = None
    custom_data: dict = field(default_factory=dict)


def _fallback_decoder(reader, msgtype: str, n: int, frame: bool):
    """The same values through rosbags' deserializer (bytes that are not little-endian XCDR1)."""
    fields, _ = io.LAYOUTS[msgtype]
    get = operator.attrgetter(*fields[:n])

    def decode(data):
        m = reader.deserialize(data, msgtype)
        st = m.header.stamp
        return st.sec * 1_000_000_000 + st.nanosec, get(m), m.header.frame_id if frame else None

    return decode


def _decoder(reader, msgtype: str, n: int, frame: bool = False):
    raw = io.raw_decoder(msgtype, n, frame)
    slow = _fallback_decoder(reader, msgtype, n, frame)

    def decode(data):
        try:
            return raw(data)
        except CdrError:
            return slow(data)

    return decode


def parameter_values(msg) -> dict:
    """{name: value} of an rcl_interfaces/ParameterEvent's new and changed parameters (plain
    Python values; parameters without a value, type NOT_SET, are left out)."""
    out = {}
    for p in list(msg.new_parameters) + list(msg.changed_parameters):
        v = p.value
        kind = int(v.type)
        if kind == 1:
            out[p.name] = bool(v.bool_value)
        elif kind == 2:
            out[p.name] = int(v.integer_value)
        elif kind == 3:
            out[p.name] = float(v.double_value)
        elif kind == 4:
            out[p.name] = str(v.string_value)
        elif kind == 5:
            out[p.name] = bytes(np.asarray(v.byte_array_value, dtype=np.uint8))
        elif kind == 6:
            out[p.name] = [bool(x) for x in v.bool_array_value]
        elif kind == 7:
            out[p.name] = [int(x) for x in v.integer_array_value]
        elif kind == 8:
            out[p.name] = [float(x) for x in v.double_array_value]
        elif kind == 9:
            out[p.name] = [str(x) for x in v.string_array_value]
    return out


def read_inputs(bag, names: ReplayTopics | None = None) -> BagInputs:
    """Read the controller's inputs (pose, imu, reference/*), its commands (cmd/wrench), its
    parameters (controller/parameters) and the ground-truth velocity of ``bag``.

    Raises ReplayError when the pose topic is missing or a topic has another type than the
    controller reads, BagReadError when the bag cannot be read.
    """
    from .read import open_reader

    names = names or ReplayTopics()
    path = Path(bag)
    reader = open_reader(path)
    try:
        types = {c.topic: c.msgtype for c in reader.connections}
        avail = list(types)
        roles = {
            'pose': names.pose,
            'imu': names.imu,
            **{f'reference_{part}': names.reference(part) for part, _, _ in _REF_SLOTS},
            'wrench': names.wrench,
            'parameters': names.parameters,
            'odom': names.odom,
        }
        found = {role: names.resolve(n, avail) for role, n in roles.items()}
        if found['pose'] is None:
            raise ReplayError(
                f"{path}: no pose topic '{names.pose}' (topics: {', '.join(sorted(avail))}); "
                'give --pose-topic'
            )
        want = {
            'pose': topics.POSE.msgtype,
            'imu': topics.IMU.msgtype,
            'wrench': topics.CMD_WRENCH.msgtype,
            'parameters': topics.CONTROLLER_PARAMETERS.msgtype,
            'odom': topics.GROUND_TRUTH_ODOM.msgtype,
            **{f'reference_{part}': t.msgtype for part, t in _REF_TOPICS.items()},
        }
        for role, topic in found.items():
            if topic is not None and types[topic] != want[role]:
                raise ReplayError(
                    f'{path}: topic {topic} is {types[topic]}; the controller reads '
                    f'{want[role]} there (give another topic name)'
                )
        refs_found = [found[f'reference_{p}'] for p, _, _ in _REF_SLOTS]
        if any(refs_found) and not all(refs_found):
            missing = [names.reference(p) for p, _, _ in _REF_SLOTS if not found[f'reference_{p}']]
            raise ReplayError(
                f'{path}: reference topics incomplete (missing {", ".join(missing)}); the '
                'controller needs pose, accel, jerk and snap of one prefix (--reference-prefix)'
            )
        out = BagInputs(path, found)
        by_topic = {}
        by_topic[found['pose']] = ('pose', _decoder(reader, want['pose'], 7, frame=True))
        if found['imu']:
            by_topic[found['imu']] = ('imu', _decoder(reader, want['imu'], 3))
        for part, slot, n in _REF_SLOTS:
            t = found[f'reference_{part}']
            if t:
                by_topic[t] = (slot, _decoder(reader, want[f'reference_{part}'], n))
        if found['wrench']:
            by_topic[found['wrench']] = ('wrench', _decoder(reader, want['wrench'], 6))
        if found['parameters']:
            by_topic[found['parameters']] = ('parameters', None)
        odom_t, odom_v = [], []
        if found['odom']:
            by_topic[found['odom']] = ('odom', None)
        conns = [c for c in reader.connections if c.topic in by_topic]
        for conn, log_ns, data in reader.messages(connections=conns):
            kind, dec = by_topic[conn.topic]
            if kind == 'pose':
                ns, vals, frame = dec(data)
                out.poses.append((log_ns, ns, vals, frame))
            elif kind == 'imu':
                ns, vals, _ = dec(data)
                out.imus.append((log_ns, ns, vals))
            elif kind == 'wrench':
                ns, vals, _ = dec(data)
                out.wrenches.append((log_ns, ns, bytes(data), vals))
            elif kind == 'parameters':
                m = reader.deserialize(data, conn.msgtype)
                st = m.stamp.sec * 1_000_000_000 + m.stamp.nanosec
                out.parameters.append((log_ns, st, parameter_values(m)))
            elif kind == 'odom':
                m = reader.deserialize(data, conn.msgtype)
                st = m.header.stamp
                q, vb = m.pose.pose.orientation, m.twist.twist.linear
                odom_t.append(st.sec * 1_000_000_000 + st.nanosec)
                odom_v.append(((q.x, q.y, q.z, q.w), (vb.x, vb.y, vb.z)))
            else:
                ns, vals, _ = dec(data)
                out.refs.append((log_ns, ns, kind, vals))
        if odom_t:
            from ..core import rotation

            qs = np.array([a for a, _ in odom_v], dtype=float)
            vb = np.array([b for _, b in odom_v], dtype=float)
            # nav_msgs/Odometry: the twist is in the child (body) frame
            out.odom = (np.asarray(odom_t, dtype=np.int64), rotation.to_world(qs, vb))
        for rd in getattr(reader, 'readers', []):
            meta = getattr(getattr(rd, 'storage', None), 'metadata', None)
            out.custom_data = dict(getattr(meta, 'custom', None) or {})
    finally:
        reader.close()
    if not out.poses:
        raise ReplayError(f'{path}: the pose topic {found["pose"]} holds no message')
    return out


# --- parameters ----------------------------------------------------------------------------------
def parse_assignments(items) -> dict:
    """``['gains.k_q:=60', ...]`` -> {'gains.k_q': 60} (values parsed as YAML, as ``ros2 run
    --ros-args -p`` does). Raises ValueError naming a malformed entry."""
    import re

    import yaml

    out = {}
    for item in items or ():
        # 'a:=1,b:=[1, 2]': split at commas that start a new NAME:= only
        for part in re.split(r',(?=\s*[A-Za-z_][\w.]*:=)', str(item)):
            name, sep, text = part.partition(':=')
            if not sep or not name.strip():
                raise ValueError(f"-p {part!r}: expected NAME:=VALUE, e.g. 'gains.k_q:=60'")
            try:
                out[name.strip()] = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                raise ValueError(f'-p {part!r}: the value is not valid YAML ({exc})') from None
    return out


def _check(flat: dict) -> dict:
    from ..ros import params

    _, values, _ = params.check_values(params.CONTROLLER, flat, trajectory='optional')
    return values


@dataclass
class Parameters:
    """The controller's parameters for a replay.

    values: validated flat values; raw: the unvalidated ones (with ROS's own, e.g.
    use_sim_time); source: 'bag', 'config' or 'bag + config'; recorded: the bag's own
    (validated) values or None; fixed: names the user set (--config, -p); changes: (stamp ns,
    log ns, {gain name: value}) of later events, in bag order.
    """

    values: dict
    raw: dict
    source: str
    recorded: dict | None
    fixed: set
    changes: list


def resolve_parameters(inputs: BagInputs, config=None, overrides: dict | None = None):
    """The controller's parameters: the bag's latched event (the last one stamped at or before
    the first pose), then ``config`` (a params file, its /** and controller sections), then
    ``overrides``. Raises ReplayError when the bag has no parameters and no config is given,
    ParameterError for a bad value."""
    overrides = dict(overrides or {})
    events = [e for e in inputs.parameters if e[2]]  # an empty event says nothing
    first_pose = min(ns for _, ns, _, _ in inputs.poses)
    base, recorded, changes = {}, None, []
    if events:
        # the controller publishes them at configure: before its first answer
        idx = [i for i, (_, st, _) in enumerate(events) if st <= first_pose]
        i0 = idx[-1] if idx else 0
        base = dict(events[i0][2])
        recorded = _check(base)
        prev = dict(base)
        for log_ns, st, vals in events[i0 + 1 :]:
            changed = {
                k[len('gains.') :]: v
                for k, v in vals.items()
                if k.startswith('gains.') and prev.get(k) != v
            }
            prev.update(vals)
            if changed:
                changes.append((st, log_ns, changed))
    elif config is None:
        raise ReplayError(
            f'{inputs.path}: no controller/parameters in the bag (recorded by another tool, or '
            'before the controller latched its parameters): give the controller parameters '
            'with --config (e.g. --config config/paper.yaml)'
        )
    flat = dict(base)
    fixed = set(overrides)
    if config is not None:
        from ..config import parameters_from_yaml, resolve_config

        cfg = parameters_from_yaml(resolve_config(config), 'controller')
        flat.update(cfg)
        fixed |= set(cfg)
    flat.update(overrides)
    values = _check(flat)
    source = ('bag + config' if config is not None else 'bag') if events else 'config'
    fixed_gains = {k[len('gains.') :] for k in fixed if k.startswith('gains.')}
    changes = [
        (st, log, {k: v for k, v in ch.items() if k not in fixed_gains}) for st, log, ch in changes
    ]
    return Parameters(values, flat, source, recorded, fixed, [c for c in changes if c[2]])


# --- the replay ----------------------------------------------------------------------------------
@dataclass
class ReplayResult:
    """What a replay computed (REP-103 frames; one row per replayed command).

    stamp_ns (N,) int64; source (N,) 'pose' or 'tick' (the realtime watchdog); wrench (N, 6)
    (fx, fy, fz, tx, ty, tz) N, N m body FLU; mode (N,); saturated (N,); p (N, 3) m and q
    (N, 4) x y z w the pose answered; omega (N, 3) rad/s the gyro sample used; e, vhat (m,
    m/s, world), omega_d (rad/s, body), q_d (x y z w), qe (vector part of Q~): the law's, NaN
    where the law did not run. comparison: see :func:`compare`.
    """

    bag: Path
    parameters: Parameters
    overrides: dict
    timing: str
    stamp_ns: np.ndarray
    source: np.ndarray
    wrench: np.ndarray
    packed: list
    mode: np.ndarray
    saturated: np.ndarray
    p: np.ndarray
    q: np.ndarray
    omega: np.ndarray
    e: np.ndarray
    vhat: np.ndarray
    omega_d: np.ndarray
    q_d: np.ndarray
    qe: np.ndarray
    t0_ns: int
    counts: dict
    approximate: list
    own_parameters: bool
    supervisor: dict
    transitions: list
    gain_changes: list
    warnings: list
    comparison: dict = field(default_factory=dict)
    #: stamp ns -> (identical, recorded (fx..tz)) at the compared stamps (see :func:`compare`)
    per_stamp: dict = field(default_factory=dict, repr=False)

    @property
    def t(self) -> np.ndarray:
        """Command stamps in s since ``t0_ns`` (0 for sim-time bags, else the first pose)."""
        return (self.stamp_ns - self.t0_ns) / 1e9

    @property
    def thrust(self) -> np.ndarray:
        return self.wrench[:, 2]

    @property
    def tau(self) -> np.ndarray:
        return self.wrench[:, 3:6]

    @property
    def verdict(self) -> str:
        """'bit-identical', 'what-if' (other parameters than the recorded run's), 'approximate'
        (the reasons: the inputs or the timing are not what the controller had), or 'DIFFERS'
        (a lockstep bag replayed whole with its own parameters that does not reproduce: a
        different controller version, or a bug)."""
        c = self.comparison
        if not c.get('compared'):
            return 'nothing to compare (no recorded cmd/wrench at the replayed stamps)'
        if c['bit_identical']:
            return 'bit-identical' + ('' if c['complete'] else ' where both have a command')
        if self.parameters.recorded is not None and not self.own_parameters:
            return 'what-if: other parameters than the recorded run (open loop)'
        if self.approximate:
            return 'approximate (see the reasons)'
        return 'DIFFERS from the recorded commands'


def _decimation(inputs: BagInputs, values: dict, pose_source: bool, internal: bool) -> list:
    """Why the bag's inputs are not what the controller received (recorder rate limits)."""
    from . import contract

    out = []
    rate = float(values['control_rate'])
    stamps = np.unique(np.array([ns for _, ns, _, _ in inputs.poses], dtype=np.int64))
    if stamps.size >= 3:
        h = float(np.median(np.diff(stamps))) * 1e-9
        if h > 1.5 / rate:
            out.append(
                f'the poses are decimated relative to control_rate ({1.0 / h:.4g} Hz in the '
                f'bag, control_rate {rate:g} Hz: a compact recorder profile?): the controller '
                'got poses the bag does not hold, so the comparison is approximate'
            )
    if not pose_source and inputs.imus and stamps.size >= 3:
        im = np.unique(np.array([ns for _, ns, _ in inputs.imus], dtype=np.int64))
        if im.size >= 3 and np.median(np.diff(im)) > 1.5 * np.median(np.diff(stamps)):
            out.append('the imu is thinned relative to the poses')
    rates = str(inputs.custom_data.get('vtol_tracking.max_rates', '') or '')
    if rates and rates != 'none':
        try:
            table = contract.parse_rates([r for r in rates.split(',') if r])
        except ValueError:
            table = ()
        names = {topics.IMU.name: inputs.names.get('imu')} if not pose_source else {}
        if not internal:
            names.update(
                {t.name: inputs.names.get(f'reference_{p}') for p, t in _REF_TOPICS.items()}
            )
        thinned = [
            f'{rel}={hz:g} Hz'
            for rel, full in names.items()
            if full and 0.0 < (hz := contract.max_rate(table, rel, full)) < rate
        ]
        if thinned:
            out.append('the recorder thinned the inputs (' + ', '.join(thinned) + ')')
    return out


class _Recorder:
    """Rows of the replay (one per command)."""

    def __init__(self, body_frame: str):
        self.pack = cdr.StampedPacker(body_frame, 6).pack
        self.rows = []
        self.packed = []

    def add(self, ns, source, cmd, pose_vals, omega_paper):
        vals = convert.wrench_values(cmd.thrust, cmd.tau)
        self.packed.append(self.pack(ns, *vals))
        nan3 = (math.nan,) * 3
        out = cmd.out
        if out is not None:
            d = out.diag
            e = convert.vec_p2r(d.e)
            vhat = convert.vec_p2r(d.v_hat)
            wd = convert.vec_p2r(d.omega_d)
            qd = convert.quat_p2r(d.Q_d)
            qe = convert.vec_p2r(d.Q_tilde[:3])
        else:
            e = vhat = wd = qe = nan3
            qd = (math.nan,) * 4
        w = convert.vec_p2r(omega_paper) if omega_paper is not None else nan3
        p, q = (
            (pose_vals[0:3], pose_vals[3:7]) if pose_vals is not None else (nan3, (math.nan,) * 4)
        )
        self.rows.append((ns, source, vals, cmd.mode, cmd.saturated, p, q, w, e, vhat, wd, qd, qe))


def replay(
    bag,
    config=None,
    overrides: dict | None = None,
    names: ReplayTopics | None = None,
    timing: str = 'auto',
    inputs: BagInputs | None = None,
) -> ReplayResult:
    """Replay ``bag`` through the controller (see the module docstring) and compare.

    config : a params file (path or bare name as ``--config``) overriding the bag's parameters;
        required when the bag has none. overrides : {name: value} over both (``-p``).
    names : where the topics are. timing : 'auto', 'stamp' or 'receive'.
    inputs : the bag already read by :func:`read_inputs` (several replays of one bag).
    Raises ReplayError, ParameterError, BagReadError.
    """
    from ..core.gains import Gains
    from ..ros.pipeline import build_control

    if timing not in TIMINGS:
        raise ValueError(f'timing must be one of {TIMINGS}, got {timing!r}')
    overrides = dict(overrides or {})
    inputs = inputs or read_inputs(bag, names)
    prm = resolve_parameters(inputs, config, overrides)
    values = dict(prm.values)
    warnings = []
    has_refs = bool(inputs.refs) or inputs.names.get('reference_pose') is not None
    if values['reference_source'] == 'topics' and not has_refs:
        if 'trajectory.type' not in values:
            raise ReplayError(
                f'{inputs.path}: no reference topics ({ReplayTopics().reference("*")}) and no '
                'trajectory.* parameters: give --reference-prefix, or a --config with a trajectory'
            )
        values['reference_source'] = 'internal'
        warnings.append(
            'no reference topics in the bag: the reference is the trajectory.* parameters from '
            'the first pose (reference_source: internal)'
        )
    lockstep = values['mode'] == 'lockstep'
    if timing == 'auto':
        timing = 'stamp' if lockstep else 'receive'
    first_pose = min(ns for _, ns, _, _ in inputs.poses)
    # the internal reference starts where the node's did: 0 under sim time, else (its clock at
    # configure being unknown) at the first pose
    sim_time = prm.raw.get('use_sim_time') is True
    ctl = build_control(values, 0 if sim_time else first_pose)
    warnings += ctl.warnings
    cert = ctl.certificate()
    if not cert.ok:
        warnings.append(
            'the gain certificate is not valid for these parameters ('
            + ', '.join(cert.errors + cert.warnings)
            + ')'
            + (
                '; the node would refuse them (require_certificate)'
                if ctl.require_certificate
                else ''
            )
        )
    if not ctl.pose_source and not inputs.imus:
        raise ReplayError(
            f'{inputs.path}: no imu messages ({inputs.names.get("imu") or "imu topic absent"}); '
            'give --imu-topic, or -p angular_velocity_source:=pose'
        )
    own = prm.recorded is not None and _same(prm.recorded, prm.values)
    approximate = _decimation(inputs, values, ctl.pose_source, ctl.internal)
    if timing == 'receive' or not lockstep:
        approximate.append(
            'a realtime run: the controller clock and the arrival order are not in the bag '
            '(replayed on the recorder receive times)'
            if not lockstep
            else 'replayed on receive times, not stamps'
        )
    if prm.recorded is None:
        approximate.append('the parameters come from --config, not from the bag')
    if timing == 'stamp' and not lockstep:
        approximate.append('stamp timing for a realtime run')

    rec = _Recorder(values['body_frame'])
    counts = dict(poses=0, resent=0, stale=0, sync_timeouts=0, ticks=0)
    gain_changes = []
    changes = list(prm.changes)

    def apply_changes(upto_ns: int, by_log: bool):
        while changes and (changes[0][1] if by_log else changes[0][0]) < upto_ns:
            st, log_ns, ch = changes.pop(0)
            gains = Gains.from_dict({**ctl.gains.to_dict(), **ch})
            ctl.set_gains(gains)
            gain_changes.append((st, ch))

    ref_handlers = {slot: ctl.reference_handler(slot) for _, slot, _ in _REF_SLOTS}
    last_wrench = [False]
    ctl.activate(first_pose * 1e-9 if timing == 'stamp' else inputs.poses[0][0] * 1e-9)

    def omega_used(ns):
        if ctl.pose_source:
            return None
        s = ctl.imu.lookup(ns) if ctl.lockstep else ctl.imu.latest()
        return s[1] if s is not None else None

    if timing == 'stamp':
        refs = sorted(inputs.refs, key=lambda r: (r[1], r[2]))
        ref_stamps = sorted({r[1] for r in refs})
        imus = sorted(inputs.imus, key=lambda r: r[1])
        ri = ii = 0
        for _, ns, vals, frame in inputs.poses:
            if ns == ctl.last_ns and last_wrench[0]:
                counts['resent'] += 1  # the node sends the same answer again
                continue
            counts['poses'] += 1
            apply_changes(ns, by_log=False)
            # the reference up to the first sample after ns (the generator publishes ahead)
            j = bisect.bisect_right(ref_stamps, ns)
            upto = ref_stamps[j] if j < len(ref_stamps) else math.inf
            while ri < len(refs) and refs[ri][1] <= upto:
                _, rns, slot, rv = refs[ri]
                ref_handlers[slot](rns, rv)
                ri += 1
            while ii < len(imus) and imus[ii][1] <= ns:
                _, ins, w = imus[ii]
                ctl.imu_sample(ins, w, ins * 1e-9)
                ii += 1
            if not ctl.ready(ns):
                counts['sync_timeouts'] += 1  # the node steps it after sync_timeout
            cmd = ctl.step(ns, ctl.pose_input(vals, frame), ns * 1e-9)
            if cmd is None:
                counts['stale'] += 1
                continue
            last_wrench[0] = True
            rec.add(ns, 'pose', cmd, vals, omega_used(ns))
    else:
        events = [(log, 0, i) for i, (log, _, _, _) in enumerate(inputs.refs)]
        events += [(log, 1, i) for i, (log, _, _) in enumerate(inputs.imus)]
        events += [(log, 2, i) for i, (log, _, _, _) in enumerate(inputs.poses)]
        events.sort()
        # the node's watchdog, on the log clock (the node's is its own: approximate)
        wd = Watchdog(1.0 / ctl.control_rate, events[0][0] * 1e-9 if events else 0.0)
        watchdog = not lockstep
        for log_ns, kind, i in events:
            now = log_ns * 1e-9
            apply_changes(log_ns, by_log=True)
            while watchdog and now >= wd.deadline:
                tick = wd.deadline
                cmd = ctl.sup.tick(tick)
                tns = int(round(tick * 1e9))
                rec.add(tns, 'tick', cmd, None, None)
                counts['ticks'] += 1
                wd.fired(tick)
            if kind == 0:
                _, rns, slot, rv = inputs.refs[i]
                ref_handlers[slot](rns, rv)
            elif kind == 1:
                _, ins, w = inputs.imus[i]
                ctl.imu_sample(ins, w, now)
            else:
                _, ns, vals, frame = inputs.poses[i]
                if ns == ctl.last_ns and last_wrench[0]:
                    counts['resent'] += 1
                    continue
                counts['poses'] += 1
                cmd = ctl.step(ns, ctl.pose_input(vals, frame), now)
                if cmd is None:
                    counts['stale'] += 1
                    continue
                last_wrench[0] = True
                rec.add(ns, 'pose', cmd, vals, omega_used(ns))
                wd.command(now)

    rows = rec.rows
    n = len(rows)

    def col(i, width=None, dtype=float):
        if width is None:
            return np.array([r[i] for r in rows], dtype=dtype)
        return np.array([r[i] for r in rows], dtype=dtype).reshape(n, width)

    t0 = first_pose if first_pose > _WALL_CLOCK_S * 1e9 else 0
    st = ctl.sup.status()
    res = ReplayResult(
        bag=inputs.path,
        parameters=prm,
        overrides=overrides,
        timing=timing,
        stamp_ns=col(0, dtype=np.int64),
        source=col(1, dtype=object),
        wrench=col(2, 6),
        packed=rec.packed,
        mode=col(3, dtype=object),
        saturated=col(4, dtype=bool),
        p=col(5, 3),
        q=col(6, 4),
        omega=col(7, 3),
        e=col(8, 3),
        vhat=col(9, 3),
        omega_d=col(10, 3),
        q_d=col(11, 4),
        qe=col(12, 3),
        t0_ns=t0,
        counts=counts,
        approximate=approximate,
        own_parameters=own,
        supervisor=st,
        transitions=[tuple(x) for x in ctl.sup.failsafe.transitions],
        gain_changes=gain_changes,
        warnings=warnings,
    )
    res.comparison = compare(res, inputs, ctl.vehicle, ctl.limits)
    return res


def _same(a: dict, b: dict) -> bool:
    return all(a.get(k) == v for k, v in b.items()) and set(a) == set(b)


def compare(res: ReplayResult, inputs: BagInputs, vehicle=None, limits=None) -> dict:
    """The replayed cmd/wrench against the recorded one, stamp by stamp (the realtime
    watchdog's commands are not compared: their stamps are the node's clock).

    Returns: compared (stamps both have), identical (of those, stamps where every recorded
    message's CDR bytes equal the replayed), bit_identical, complete (every recorded stamp
    replayed and vice versa), recorded (messages), duplicates (recorded resends), final_command
    (the node's last zero or hover command, left out), recorded_only, replayed_only,
    max_abs_thrust_N, max_abs_torque_Nm, rms_thrust_N, rms_torque_Nm (replayed - recorded, at
    the compared stamps; 0 when identical), first_difference_s.
    """
    recorded = list(inputs.wrenches)
    final = 0
    if recorded and vehicle is not None:
        # the node's last word (deactivate, SIGINT): zero or hover thrust, zero torque
        log_ns, ns, data, v = recorded[-1]
        hover = vehicle.mass * vehicle.gravity
        if limits is not None and limits.max_thrust > 0.0:
            hover = min(hover, limits.max_thrust)
        last_pose = int(res.stamp_ns.max()) if res.stamp_ns.size else 0
        is_final = v[:2] == (0.0, 0.0) and v[3:] == (0.0, 0.0, 0.0) and v[2] in (0.0, hover)
        replayed_at = {
            int(s): b for s, b, src in zip(res.stamp_ns, res.packed, res.source) if src == 'pose'
        }
        if is_final and ns >= last_pose and replayed_at.get(ns) != bytes(data):
            recorded.pop()
            final = 1
    by_stamp: dict = {}
    for _, ns, data, v in recorded:
        by_stamp.setdefault(ns, []).append((data, v))
    rep = {}
    for s, b, src, w in zip(res.stamp_ns, res.packed, res.source, res.wrench):
        if src == 'pose':
            rep[int(s)] = (b, w)
    common = sorted(set(rep) & set(by_stamp))
    identical = 0
    dT, dtau = [], []
    first_diff = None
    res.per_stamp = {}
    for s in common:
        b, w = rep[s]
        msgs = by_stamp[s]
        v = msgs[0][1]
        same = all(m[0] == b for m in msgs)
        res.per_stamp[s] = (same, v)
        if same:
            identical += 1
        elif first_diff is None:
            first_diff = (s - res.t0_ns) / 1e9
        dT.append(w[2] - v[2])
        dtau.append(np.asarray(w[3:6]) - np.asarray(v[3:6]))
    dT = np.asarray(dT, dtype=float)
    dtau = np.asarray(dtau, dtype=float).reshape(-1, 3)
    tn = np.linalg.norm(dtau, axis=1) if dtau.size else np.zeros(0)
    n = len(common)
    return {
        'recorded': len(inputs.wrenches),
        'duplicates': sum(len(m) - 1 for m in by_stamp.values()),
        'final_command': final,
        'compared': n,
        'identical': identical,
        'bit_identical': bool(n) and identical == n,
        'complete': bool(n) and n == len(rep) == len(by_stamp),
        'recorded_only': len(set(by_stamp) - set(rep)),
        'replayed_only': len(set(rep) - set(by_stamp)),
        'max_abs_thrust_N': float(np.max(np.abs(dT))) if n else None,
        'max_abs_torque_Nm': float(np.max(tn)) if n else None,
        'rms_thrust_N': float(np.sqrt(np.mean(dT**2))) if n else None,
        'rms_torque_Nm': float(np.sqrt(np.mean(tn**2))) if n else None,
        'first_difference_s': first_diff,
    }


def recorded_series(inputs: BagInputs, t0_ns: int = 0) -> dict:
    """The recorded cmd/wrench as arrays: t (s since t0_ns), thrust (N,), tau (N, 3); one row
    per stamp (the first message at it)."""
    seen, rows = set(), []
    for _, ns, _, v in inputs.wrenches:
        if ns not in seen:
            seen.add(ns)
            rows.append((ns, v))
    rows.sort(key=lambda r: r[0])
    t = np.array([(ns - t0_ns) / 1e9 for ns, _ in rows], dtype=float)
    w = np.array([v for _, v in rows], dtype=float).reshape(-1, 6)
    return {'t': t, 'thrust': w[:, 2], 'tau': w[:, 3:6]}


# --- outputs ----------------------------------------------------------------------------------
#: the CSV: Trace.CSV_COLUMNS (vtol_tracking.core.simulate), then the replay's own columns
CSV_EXTRA = (
    'stamp_ns',
    'source',
    'mode',
    'saturated',
    'rec_thrust',
    'rec_tau_x',
    'rec_tau_y',
    'rec_tau_z',
    'identical',
    'qd_x',
    'qd_y',
    'qd_z',
    'qd_w',
)


def series(res: ReplayResult, inputs: BagInputs | None = None) -> dict:
    """The replay as plot/trace series (keys of ``Trace.series()``, REP-103): t, p, p_d, e, qe,
    omega, omega_d, vhat, q, q_d, thrust, tau; v and ev from the bag's ground truth when it has
    one (interpolated onto the command stamps)."""
    s = {
        't': res.t,
        'p': res.p,
        'p_d': res.p - res.e,
        'e': res.e,
        'qe': res.qe,
        'omega': res.omega,
        'omega_d': res.omega_d,
        'vhat': res.vhat,
        'q': res.q,
        'q_d': res.q_d,
        'thrust': res.thrust,
        'tau': res.tau,
    }
    if inputs is not None and inputs.odom is not None and res.stamp_ns.size:
        ot, ov = inputs.odom
        order = np.argsort(ot)
        ot, ov = ot[order], ov[order]
        t = res.stamp_ns.astype(float)
        v = np.column_stack([np.interp(t, ot.astype(float), ov[:, i]) for i in range(3)])
        v[(t < ot[0]) | (t > ot[-1])] = np.nan
        s['v'] = v
        # ev = v - v_d needs v_d, which the controller estimates; v_hat - v is what we can show
    return s


def write_csv(res: ReplayResult, inputs: BagInputs, path) -> Path:
    """One row per replayed command: the columns of ``Trace.CSV_COLUMNS`` (REP-103; ev is NaN:
    v_d is the controller's own estimate), then :data:`CSV_EXTRA` (rec_*: the recorded
    cmd/wrench at the stamp, NaN where none; identical: 1 where its CDR bytes equal the
    replayed). Floats are written with repr, so they read back exactly."""
    from ..core.simulate import Trace

    s = series(res, inputs)
    n = res.stamp_ns.size
    nan3 = np.full((n, 3), np.nan)
    rec = np.full((n, 4), np.nan)
    same = np.zeros(n, dtype=int)
    for i, (ns, src) in enumerate(zip(res.stamp_ns, res.source)):
        m = res.per_stamp.get(int(ns))
        if m is not None and src == 'pose':
            rec[i] = (m[1][2], *m[1][3:6])
            same[i] = int(m[0])
    data = np.column_stack(
        (
            res.t,
            res.e,
            nan3,
            res.qe,
            res.thrust,
            res.tau,
            res.vhat,
            res.p,
            s['p_d'],
            res.omega,
            res.omega_d,
            res.q,
        )
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'w') as fh:
        fh.write(','.join(Trace.CSV_COLUMNS + CSV_EXTRA) + '\n')
        for i in range(n):
            row = [repr(float(x)) for x in data[i]]
            row += [
                str(int(res.stamp_ns[i])),
                str(res.source[i]),
                str(res.mode[i]),
                str(int(res.saturated[i])),
                *(repr(float(x)) for x in rec[i]),
                str(same[i]),
                *(repr(float(x)) for x in res.q_d[i]),
            ]
            fh.write(','.join(row) + '\n')
    return path


def summary(res: ReplayResult) -> dict:
    """The replay's summary (JSON-ready)."""
    prm = res.parameters
    return {
        'bag': str(res.bag),
        'timing': res.timing,
        'mode': prm.values['mode'],
        'parameters': prm.source,
        'own_parameters': res.own_parameters,
        'overrides': {k: v for k, v in res.overrides.items()},
        'gain_changes': [{'stamp_s': st * 1e-9, 'gains': ch} for st, ch in res.gain_changes],
        'counts': dict(res.counts, commands=int(res.stamp_ns.size)),
        'comparison': res.comparison,
        'verdict': res.verdict,
        'approximate': res.approximate,
        'warnings': res.warnings,
        'supervisor': res.supervisor,
        'transitions': [
            {'t_s': float(now), 'from': a, 'to': b, 'why': why}
            for now, a, b, why in res.transitions
        ],
    }


def format_summary(res: ReplayResult) -> str:
    s = summary(res)
    c, n = s['comparison'], s['counts']
    lines = [
        f'replay    : {s["bag"]} ({s["mode"]}, {s["timing"]} timing), parameters from '
        f'{s["parameters"]}'
        + (
            '; overrides ' + ', '.join(f'{k}={v}' for k, v in s['overrides'].items())
            if s['overrides']
            else ''
        ),
        f'commands  : {n["commands"]} replayed ({n["poses"]} poses'
        + (f', {n["ticks"]} watchdog ticks' if n['ticks'] else '')
        + (f', {n["resent"]} resent poses skipped' if n['resent'] else '')
        + (
            f', {n["sync_timeouts"]} without their imu/reference sample'
            if n['sync_timeouts']
            else ''
        )
        + f'); final mode {s["supervisor"]["mode"]}, {s["supervisor"]["saturated"]} saturated',
    ]
    if c['compared']:
        lines.append(
            f'compared  : {c["compared"]} cmd/wrench stamps with the recorded '
            f'({c["recorded"]} messages): {c["identical"]} bit-identical (CDR bytes)'
            + (
                ''
                if c['bit_identical']
                else f'; max |dT| {c["max_abs_thrust_N"]:.4g} N, max |dtau| '
                f'{c["max_abs_torque_Nm"]:.4g} N m, rms {c["rms_thrust_N"]:.3g} N / '
                f'{c["rms_torque_Nm"]:.3g} N m'
            )
            + (
                f'; {c["replayed_only"]} replayed stamps not in the bag'
                if c['replayed_only']
                else ''
            )
            + (
                f'; {c["recorded_only"]} recorded stamps not replayed'
                if c['recorded_only']
                else ''
            )
        )
    lines.append(f'verdict   : {res.verdict}')
    for st, ch in res.gain_changes:
        lines.append(
            f'gains     : changed at {st * 1e-9:.6f} s: '
            + ', '.join(f'{k}={v}' for k, v in ch.items())
        )
    for w in res.warnings:
        lines.append(f'warning   : {w}')
    for a in res.approximate:
        lines.append(f'{"note" if c.get("bit_identical") else "approx.":<10}: {a}')
    return '\n'.join(lines)


def write_outputs(
    res: ReplayResult, inputs: BagInputs, out_dir, frame: str = 'ros', what_ifs=()
) -> list[Path]:
    """DIR/replay.csv, DIR/summary.json, the paper's figures of the replayed run in
    DIR/figures/, and DIR/replay_wrench.png (recorded vs replayed thrust and torque, with the
    ``what_ifs`` replays: (label, ReplayResult))."""
    from .plot import plot_series, wrench_comparison

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_csv(res, inputs, out / 'replay.csv')]
    doc = summary(res)
    doc['what_ifs'] = [dict(summary(w), label=label) for label, w in what_ifs]
    (out / 'summary.json').write_text(json.dumps(doc, indent=2, default=str) + '\n')
    paths.append(out / 'summary.json')
    title = f'{Path(res.bag).name}: replayed'
    paths += plot_series(series(res, inputs), out / 'figures', frame=frame, title=title)
    runs = [(_label(res), res.t, res.thrust, res.tau)]
    runs += [(label, w.t, w.thrust, w.tau) for label, w in what_ifs]
    paths.append(
        wrench_comparison(
            recorded_series(inputs, res.t0_ns),
            runs,
            out / 'replay_wrench.png',
            frame=frame,
            title=f'{Path(res.bag).name}: recorded vs replayed cmd/wrench',
        )
    )
    return paths


def _label(res: ReplayResult) -> str:
    if res.overrides:
        return 'replayed, ' + ', '.join(f'{k}={v}' for k, v in res.overrides.items())
    return 'replayed, ' + (
        "the bag's parameters" if res.parameters.recorded is not None else 'the config'
    )


# --- command line --------------------------------------------------------------------------------
def cmd_replay(a) -> int:
    from .plot import PlotUnavailable

    try:
        names = ReplayTopics(
            pose=a.pose_topic,
            imu=a.imu_topic,
            reference_prefix=a.reference_prefix,
            wrench=a.wrench_topic,
            parameters=a.parameters_topic,
            odom=a.odom_topic,
            namespace=a.namespace,
        )
        overrides = parse_assignments(a.param)
        what_if = [parse_assignments([w]) for w in a.what_if or ()]
    except ValueError as exc:
        print(f'vtol-tracking replay: {exc}', file=sys.stderr)
        return EXIT_USAGE
    try:
        inputs = read_inputs(a.bag, names)
        res = replay(a.bag, a.config, overrides, names, a.timing, inputs)
        extra = [
            (
                ', '.join(f'{k}={v}' for k, v in w.items()),
                replay(a.bag, a.config, {**overrides, **w}, names, a.timing, inputs),
            )
            for w in what_if
        ]
    except (ReplayError, ParameterError, FileNotFoundError) as exc:
        print(f'vtol-tracking replay: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except BagReadError as exc:
        print(f'vtol-tracking replay: {exc}', file=sys.stderr)
        return EXIT_BAG
    if a.out:
        try:
            write_outputs(res, inputs, a.out, a.frame, extra)
        except PlotUnavailable as exc:
            print(f'vtol-tracking replay: {exc}', file=sys.stderr)
            return EXIT_USAGE
    if a.json:
        doc = summary(res)
        doc['what_ifs'] = [dict(summary(w), label=label) for label, w in extra]
        print(json.dumps(doc, indent=2, default=str))
    else:
        print(format_summary(res))
        for label, w in extra:
            c = w.comparison
            if c['compared']:
                print(
                    f'what-if   : {label}: max |dT| {c["max_abs_thrust_N"]:.4g} N, max |dtau| '
                    f'{c["max_abs_torque_Nm"]:.4g} N m against the recorded'
                )
            for msg in w.warnings:
                if msg not in res.warnings:
                    print(f'warning   : {label}: {msg}')
        if a.out:
            print(f'out       : {a.out} (replay.csv, summary.json, figures/, replay_wrench.png)')
    if a.strict and not res.comparison.get('bit_identical'):
        return EXIT_BAG
    return EXIT_OK


def register(subparsers) -> None:
    """Add ``replay`` to the `vtol-tracking` command line."""
    d = ReplayTopics()
    p = subparsers.add_parser(
        'replay',
        help="a bag's pose, imu and reference through the controller, offline; compares "
        'cmd/wrench with the recorded one',
        description="The bag's pose, imu and reference/* through the controller node's own "
        'computation (vtol_tracking.ros.pipeline), in stamp order (lockstep runs) or receive '
        "order (realtime), with the bag's controller/parameters or the given ones; compares "
        'the replayed cmd/wrench with the recorded one, CDR byte for byte. See docs/replay.md.',
    )
    p.add_argument('bag', help='rosbag2 directory (or .mcap file)')
    p.add_argument(
        '--config', help="params file over the bag's parameters (required without them)"
    )
    p.add_argument(
        '-p',
        '--param',
        action='append',
        metavar='NAME:=VALUE',
        help="a controller parameter over the bag's and the config's, e.g. gains.k_q:=60",
    )
    p.add_argument(
        '--what-if',
        action='append',
        metavar='NAME:=VALUE[,NAME:=VALUE]',
        help='also replay with these parameters (repeat for several sets); drawn in '
        'replay_wrench.png and summarized',
    )
    p.add_argument('--out', help='write replay.csv, summary.json, figures/ and replay_wrench.png')
    p.add_argument(
        '--timing',
        choices=TIMINGS,
        default='auto',
        help="'stamp' (lockstep: exact), 'receive' (log times as the clock: realtime runs); "
        "default: by the run's mode",
    )
    p.add_argument('--frame', choices=('ros', 'paper'), default='ros', help='frame of the figures')
    p.add_argument('--json', action='store_true', help='print the summary as JSON')
    p.add_argument(
        '--strict', action='store_true', help='exit 1 unless the replay is bit-identical'
    )
    g = p.add_argument_group('topics', 'relative names match /<name> or <ns>/<name>')
    g.add_argument('--pose-topic', default=d.pose, metavar='TOPIC', help='PoseStamped')
    g.add_argument('--imu-topic', default=d.imu, metavar='TOPIC', help='sensor_msgs/Imu')
    g.add_argument(
        '--reference-prefix',
        default=d.reference_prefix,
        metavar='PREFIX',
        help='PREFIX/pose, /accel, /jerk, /snap (default: %(default)s)',
    )
    g.add_argument('--wrench-topic', default=d.wrench, metavar='TOPIC', help='WrenchStamped')
    g.add_argument(
        '--parameters-topic', default=d.parameters, metavar='TOPIC', help='ParameterEvent'
    )
    g.add_argument('--odom-topic', default=d.odom, metavar='TOPIC', help='ground truth Odometry')
    g.add_argument('--namespace', default='', help='vehicle namespace, e.g. /uav1')
    p.set_defaults(func=cmd_replay)


__all__ = [
    'ReplayTopics',
    'BagInputs',
    'ReplayResult',
    'Parameters',
    'read_inputs',
    'resolve_parameters',
    'replay',
    'compare',
    'series',
    'write_csv',
    'write_outputs',
    'summary',
    'parse_assignments',
    'parameter_values',
    'register',
]
