"""Scenario configuration: one YAML (``/**: ros__parameters:``) feeds the offline simulator and
the ROS nodes alike.

``PARAMETERS`` is the single table of the shared parameters (name, default, description, unit,
range, read-only, which nodes declare it). The nodes declare their ROS parameters from it
(vtol_tracking.ros.params), the README's parameter table is made from it, and
:func:`scenario_from_parameters` turns the flat values into typed, validated configs.
Every quantity in the YAML is in REP-103 frames (world ENU-like, body FLU).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from dataclasses import fields as dataclass_fields
from pathlib import Path
from typing import Any, Mapping

import yaml

from .core.estimation import DEFAULT_MAX_GAP, DEFAULT_WINDOW
from .core.failsafe import FailsafeConfig
from .core.faults import FaultConfig
from .core.gains import Gains, Limits, Vehicle
from .core.plant import PlantParams, PlantState
from .core.supervisor import SupervisorConfig


@dataclass(frozen=True)
class ParamSpec:
    """One shared parameter. ``min``/``max`` apply to every element of array values."""

    name: str
    default: Any
    description: str
    unit: str = ''
    min: float | None = None
    max: float | None = None
    read_only: bool = False
    nodes: tuple = ()


_CTRL, _SIM, _TRAJ = 'controller', 'simulator', 'trajectory_generator'
_ALL = (_CTRL, _SIM, _TRAJ)
#: the bridges read the frames and the controller's mass and gravity from the same file
_BRIDGES = ('px4_bridge', 'mavros_bridge')
_G = Gains()
_V = Vehicle()
_P = PlantParams()
_L = Limits()
_S = SupervisorConfig()
_F = FailsafeConfig()
_EST_WINDOW, _EST_GAP = DEFAULT_WINDOW, DEFAULT_MAX_GAP


def _fault(key, default, description, unit, lo, hi) -> ParamSpec:
    """A ``faults.*`` parameter: read only, declared by the simulator (core.faults.FaultConfig)."""
    return ParamSpec('faults.' + key, default, description, unit, lo, hi, True, (_SIM,))


PARAMETERS: tuple = (
    ParamSpec(
        'scenario', 'paper', 'scenario name (used for bag names)', nodes=_ALL, read_only=True
    ),
    ParamSpec(
        'world_frame',
        'world',
        'frame_id of the world frame (REP-103, z up)',
        nodes=(*_ALL, *_BRIDGES),
        read_only=True,
    ),
    ParamSpec(
        'body_frame',
        'base_link',
        'frame_id of the body frame (FLU)',
        nodes=(*_ALL, *_BRIDGES),
        read_only=True,
    ),
    ParamSpec(
        'vehicle.mass',
        _V.mass,
        "controller's model mass m (the bridges: T = m (T/m) of cmd/attitude_target)",
        'kg',
        1e-3,
        1e4,
        True,
        (_CTRL, *_BRIDGES),
    ),
    ParamSpec(
        'vehicle.inertia',
        list(_V.inertia),
        "controller's model inertia diag(J), body FLU",
        'kg m^2',
        1e-6,
        1e4,
        True,
        (_CTRL,),
    ),
    ParamSpec(
        'vehicle.gravity',
        _V.gravity,
        "controller's gravity g",
        'm/s^2',
        0.1,
        100.0,
        True,
        (_CTRL, *_BRIDGES),
    ),
    ParamSpec('gains.k_p', _G.k_p, 'k_p of (17), (22)', '', 1e-9, 1e6, False, (_CTRL,)),
    ParamSpec('gains.k_d', _G.k_d, 'k_d of (17), (22)', '', 1e-9, 1e6, False, (_CTRL,)),
    ParamSpec('gains.lambda', _G.lam, 'lambda of (34)', '1/s', 1e-9, 1e6, False, (_CTRL,)),
    ParamSpec(
        'gains.k_theta1', _G.k_theta1, 'k_theta1 of (21)-(22)', 'm/s^2', 1e-9, 1e6, False, (_CTRL,)
    ),
    ParamSpec(
        'gains.k_theta2', _G.k_theta2, 'k_theta2 of (21)-(22)', 'm/s^2', 1e-9, 1e6, False, (_CTRL,)
    ),
    ParamSpec('gains.k_beta', _G.k_beta, 'k_beta of (35)', '', 1e-9, 1e6, False, (_CTRL,)),
    ParamSpec('gains.k_q', _G.k_q, 'k_q of (30), (32)', '', 1e-9, 1e6, False, (_CTRL,)),
    ParamSpec('gains.k_omega', _G.k_Omega, 'k_Omega of (32)', '', 1e-9, 1e6, False, (_CTRL,)),
    ParamSpec('gains.l_p', _G.L_p, 'observer gain L_p of (28)', '1/s', 1e-9, 1e6, False, (_CTRL,)),
    ParamSpec('gains.l_v', _G.L_v, 'observer gain L_v of (28)', '1/s', 1e-9, 1e6, False, (_CTRL,)),
    ParamSpec('plant.mass', _P.mass, 'simulated (true) mass', 'kg', 1e-3, 1e4, True, (_SIM,)),
    ParamSpec(
        'plant.inertia',
        list(_P.inertia),
        'simulated inertia diag(J), body FLU',
        'kg m^2',
        1e-6,
        1e4,
        True,
        (_SIM,),
    ),
    ParamSpec(
        'plant.gravity', _P.gravity, 'simulated gravity', 'm/s^2', 0.1, 100.0, True, (_SIM,)
    ),
    ParamSpec(
        'plant.max_thrust', _P.max_thrust, 'thrust limit, 0 = none', 'N', 0.0, 1e5, True, (_SIM,)
    ),
    ParamSpec(
        'plant.max_torque',
        list(_P.max_torque),
        'torque limit per body axis, 0 = none',
        'N m',
        0.0,
        1e5,
        True,
        (_SIM,),
    ),
    ParamSpec(
        'initial.position',
        [0.0, 0.0, 0.0],
        'initial position, world',
        'm',
        -1e6,
        1e6,
        True,
        (_SIM,),
    ),
    ParamSpec(
        'initial.velocity',
        [0.0, 0.0, 0.0],
        'initial velocity, world',
        'm/s',
        -1e4,
        1e4,
        True,
        (_SIM,),
    ),
    ParamSpec(
        'initial.orientation',
        [0.0, 0.0, 0.0, 1.0],
        'initial attitude (x, y, z, w), body FLU -> world',
        '',
        -1.0,
        1.0,
        True,
        (_SIM,),
    ),
    ParamSpec(
        'initial.angular_velocity',
        [0.0, 0.0, 0.0],
        'initial body rate, body FLU',
        'rad/s',
        -1e3,
        1e3,
        True,
        (_SIM,),
    ),
    ParamSpec(
        'control_rate',
        500.0,
        'control rate (the pose rate in lockstep)',
        'Hz',
        1.0,
        1e5,
        True,
        _ALL,
    ),
    ParamSpec(
        'plant_rate',
        1000.0,
        'RK4 rate of the plant (rounded up to a multiple of control_rate)',
        'Hz',
        1.0,
        1e6,
        True,
        (_SIM,),
    ),
    ParamSpec('reference_rate', 500.0, 'reference publish rate', 'Hz', 0.1, 1e5, True, (_TRAJ,)),
    ParamSpec('imu_rate', 500.0, 'IMU publish rate', 'Hz', 1.0, 1e5, True, (_SIM,)),
    # faults (vtol_tracking.core.faults.FaultConfig): all off by default
    _fault(
        'motor_time_constant',
        0.0,
        'first-order lag of the applied thrust and torque behind the command, 0 = none',
        's',
        0.0,
        10.0,
    ),
    _fault('seed', 0, 'seed of every fault source (one generator per source)', '', 0, 2**31 - 1),
    _fault('pose_position_noise', 0.0, 'pose position noise std per axis', 'm', 0.0, 100.0),
    _fault(
        'pose_attitude_noise',
        0.0,
        'pose attitude noise std per body axis (small rotation)',
        'rad',
        0.0,
        3.0,
    ),
    _fault('pose_latency', 0.0, 'pose latency, rounded to whole control periods', 's', 0.0, 10.0),
    _fault(
        'pose_rate',
        0.0,
        'pose capture rate, 0 = every control step (<= control_rate)',
        'Hz',
        0.0,
        1e5,
    ),
    _fault(
        'pose_dropout_probability',
        0.0,
        'chance per captured pose sample that a dropout burst starts',
        '',
        0.0,
        0.999999,
    ),
    _fault('pose_dropout_burst', 1, 'pose samples lost per dropout burst', 'samples', 1, 1000000),
    _fault(
        'pose_outlier_probability',
        0.0,
        'chance per delivered pose sample of an outlier',
        '',
        0.0,
        0.999999,
    ),
    _fault(
        'pose_outlier_position',
        0.0,
        "size of an outlier's position jump (random direction)",
        'm',
        0.0,
        1e4,
    ),
    _fault(
        'pose_outlier_attitude',
        0.0,
        "angle of an outlier's attitude jump (random axis)",
        'rad',
        0.0,
        math.pi,
    ),
    _fault('gyro_noise', 0.0, 'gyro white noise std per axis per sample', 'rad/s', 0.0, 100.0),
    _fault('gyro_bias', [0.0, 0.0, 0.0], 'constant gyro bias, body FLU', 'rad/s', -100.0, 100.0),
    _fault(
        'gyro_bias_random_walk',
        0.0,
        'gyro bias random walk intensity per axis',
        'rad/s/sqrt(s)',
        0.0,
        100.0,
    ),
    _fault(
        'wind_force', [0.0, 0.0, 0.0], 'constant wind force on the vehicle, world', 'N', -1e5, 1e5
    ),
    _fault(
        'wind_gust_sigma', 0.0, 'gust std per world axis (first-order Gauss-Markov)', 'N', 0.0, 1e5
    ),
    _fault('wind_gust_time_constant', 1.0, 'gust correlation time', 's', 1e-3, 1e4),
    ParamSpec(
        'duration',
        40.0,
        'simulated duration for `vtol-tracking simulate|sim`',
        's',
        0.0,
        1e7,
        True,
        (),
    ),
) + tuple(
    # the safety layer around the law (vtol_tracking.core.supervisor): the controller node and
    # the offline loop read the same values
    ParamSpec(name, default, desc, unit, lo, hi, ro, (_CTRL,))
    for name, default, desc, unit, lo, hi, ro in (
        (
            'limits.min_thrust',
            _L.min_thrust,
            'lowest thrust the controller commands',
            'N',
            0.0,
            1e5,
            True,
        ),
        (
            'limits.max_thrust',
            _L.max_thrust,
            'highest thrust the controller commands, 0 = none',
            'N',
            0.0,
            1e5,
            True,
        ),
        (
            'limits.max_torque',
            list(_L.max_torque),
            'torque limit per body axis the controller commands, 0 = none',
            'N m',
            0.0,
            1e5,
            True,
        ),
        (
            'angular_velocity_source',
            _S.angular_velocity_source,
            "'imu': body rates from the gyro (Theorem 1's setting); 'pose': estimated from "
            'successive pose quaternions (no imu subscription)',
            '',
            None,
            None,
            True,
        ),
        (
            'angular_velocity.window',
            _EST_WINDOW,
            "angular_velocity_source 'pose': samples in the least-squares rate fit (its delay is "
            '(window - 1) / 2 pose periods)',
            '',
            2,
            64,
            True,
        ),
        (
            'angular_velocity.max_gap',
            _EST_GAP,
            "angular_velocity_source 'pose': a longer pose gap restarts the rate estimate",
            's',
            1e-3,
            10.0,
            True,
        ),
        (
            'checks.max_dt',
            _S.max_dt,
            'a pose interval longer than this is not integrated (a gap); 0 = 3 control periods',
            's',
            0.0,
            10.0,
            True,
        ),
        (
            'checks.position_jump',
            _S.position_jump,
            'reject a pose farther than this (+ max_speed x dt) from the last one while tracking',
            'm',
            1e-3,
            1e6,
            True,
        ),
        (
            'checks.max_speed',
            _S.max_speed,
            'fastest plausible motion for the jump check',
            'm/s',
            1e-3,
            1e4,
            True,
        ),
        (
            'checks.reference_jump',
            _S.reference_jump,
            'reject a reference sample farther than this from the last good one (which is held)',
            'm',
            1e-3,
            1e6,
            True,
        ),
        (
            'checks.quaternion_tolerance',
            _S.quaternion_tolerance,
            'reject a pose whose |q| is outside 1 +- this (others are normalized)',
            '',
            1e-6,
            0.99,
            True,
        ),
        (
            'failsafe.pose_timeout',
            _F.pose_timeout,
            'no valid pose for this long: HOLD',
            's',
            1e-3,
            60.0,
            True,
        ),
        (
            'failsafe.imu_timeout',
            _F.imu_timeout,
            'no gyro sample for this long: HOLD (angular_velocity_source imu)',
            's',
            1e-3,
            60.0,
            True,
        ),
        (
            'failsafe.reference_timeout',
            _F.reference_timeout,
            'a reference older than this is frozen (hover at the last p_d)',
            's',
            1e-3,
            600.0,
            True,
        ),
        (
            'failsafe.hold_time',
            _F.hold_time,
            'seconds in HOLD before failsafe.action',
            's',
            0.0,
            600.0,
            True,
        ),
        (
            'failsafe.action',
            _F.action,
            "after HOLD: 'land' (thrust ramp-down) or 'cut' (zero thrust)",
            '',
            None,
            None,
            True,
        ),
        (
            'failsafe.land_duration',
            _F.land_duration,
            'LAND: hover to min_thrust in this time',
            's',
            0.1,
            600.0,
            True,
        ),
        (
            'failsafe.level_frequency',
            _F.level_frequency,
            'natural frequency of the level-attitude loop of HOLD and LAND',
            'rad/s',
            0.1,
            100.0,
            True,
        ),
        (
            'failsafe.level_damping',
            _F.level_damping,
            'damping ratio of that loop',
            '',
            0.05,
            5.0,
            True,
        ),
    )
)
PARAMETER_BY_NAME = {p.name: p for p in PARAMETERS}


def _flatten(d: Mapping, prefix: str = '') -> dict:
    out = {}
    for k, v in d.items():
        key = f'{prefix}{k}'
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + '.'))
        else:
            out[key] = v
    return out


def parameters_from_yaml(path, node_name: str | None = None) -> dict:
    """Flat dotted parameters of a ROS params file.

    ``/**`` first, then ``/<node_name>`` (or ``<node_name>``).
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise FileNotFoundError(f'config file {path} does not exist') from None
    except yaml.YAMLError as exc:
        raise ValueError(f'{path}: not valid YAML: {exc}') from None
    if not isinstance(doc, Mapping):
        raise ValueError(f"{path}: expected a mapping with a '/**: ros__parameters:' section")
    flat: dict = {}
    keys = ['/**']
    if node_name:
        keys += [node_name, '/' + node_name]
    found = False
    for key in keys:
        sect = doc.get(key)
        if sect is None:
            continue
        if not isinstance(sect, Mapping) or 'ros__parameters' not in sect:
            raise ValueError(f"{path}: section '{key}' needs a 'ros__parameters:' mapping")
        flat.update(_flatten(sect['ros__parameters'] or {}))
        found = True
    if not found:
        raise ValueError(
            f"{path}: no '/**: ros__parameters:' section (the ROS 2 params-file layout)"
        )
    return flat


@dataclass(frozen=True)
class InitialState:
    """Initial plant state in REP-103 frames: position (m, world), velocity (m/s, world),
    orientation (x, y, z, w) body FLU -> world, angular_velocity (rad/s, body FLU)."""

    position: tuple = (0.0, 0.0, 0.0)
    velocity: tuple = (0.0, 0.0, 0.0)
    orientation: tuple = (0.0, 0.0, 0.0, 1.0)
    angular_velocity: tuple = (0.0, 0.0, 0.0)

    def plant_state(self) -> PlantState:
        """The same state in paper frames (through core.frames)."""
        return PlantState.from_ros(
            self.position, self.velocity, self.orientation, self.angular_velocity
        )


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs (validated on construction)."""

    name: str = 'paper'
    world_frame: str = 'world'
    body_frame: str = 'base_link'
    vehicle: Vehicle = field(default_factory=Vehicle)
    plant: PlantParams = field(default_factory=PlantParams)
    gains: Gains = field(default_factory=Gains)
    trajectory: dict = field(
        default_factory=lambda: {'type': 'hover', 'position': [0.0, 0.0, 0.0]}
    )
    initial: InitialState = field(default_factory=InitialState)
    control_rate: float = 500.0
    plant_rate: float = 1000.0
    reference_rate: float = 500.0
    imu_rate: float = 500.0
    duration: float = 40.0
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)
    faults: FaultConfig = field(default_factory=FaultConfig)

    def __post_init__(self):
        for name in ('control_rate', 'plant_rate', 'reference_rate', 'imu_rate', 'duration'):
            spec = PARAMETER_BY_NAME[name]
            _check_range(name, getattr(self, name), spec)
        if not isinstance(self.faults, FaultConfig):
            raise TypeError('Scenario.faults must be a FaultConfig')
        if self.faults.pose_rate > self.control_rate:
            raise ValueError(
                f'faults.pose_rate: {self.faults.pose_rate:g} Hz is above control_rate '
                f'{self.control_rate:g} Hz (the pose is captured on control steps)'
            )

    def make_trajectory(self):
        from .core.trajectory import from_spec

        return from_spec(self.trajectory)


def _check_range(name: str, value, spec: ParamSpec) -> None:
    vals = value if isinstance(value, (list, tuple)) else [value]
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise ValueError(f'{name}: expected a finite number, got {value!r}')
        if spec.min is not None and v < spec.min or spec.max is not None and v > spec.max:
            raise ValueError(
                f'{name}: {value!r} is outside [{spec.min}, {spec.max}] {spec.unit}'.rstrip()
            )


def _section(flat: Mapping, prefix: str) -> dict:
    n = len(prefix) + 1
    return {k[n:]: v for k, v in flat.items() if k.startswith(prefix + '.')}


def _tuple(name: str, value, n: int) -> tuple:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ValueError(f'{name}: expected {n} numbers, got {value!r}')
    spec = PARAMETER_BY_NAME.get(name)
    if spec is not None:
        _check_range(name, list(value), spec)
    return tuple(float(x) for x in value)


def scenario_from_parameters(flat: Mapping) -> Scenario:
    """Typed Scenario from flat dotted parameters; errors name the parameter to fix.

    Missing keys take PARAMETERS defaults; ``plant.*`` defaults to the ``vehicle.*`` model.
    """
    flat = dict(flat)
    for key, value in flat.items():
        spec = PARAMETER_BY_NAME.get(key)
        if spec is not None and not isinstance(spec.default, str):
            _check_range(key, value, spec)
    vehicle = Vehicle.from_dict(_section(flat, 'vehicle'))
    plant_d = {'mass': vehicle.mass, 'inertia': vehicle.inertia, 'gravity': vehicle.gravity}
    plant_d.update(_section(flat, 'plant'))
    plant = PlantParams.from_dict(plant_d)
    gains = Gains.from_dict(_section(flat, 'gains'))
    init = _section(flat, 'initial')
    unknown = sorted(set(init) - {'position', 'velocity', 'orientation', 'angular_velocity'})
    if unknown:
        raise ValueError(f'initial.{unknown[0]}: unknown key')
    initial = InitialState(
        _tuple('initial.position', init.get('position', [0.0] * 3), 3),
        _tuple('initial.velocity', init.get('velocity', [0.0] * 3), 3),
        _tuple('initial.orientation', init.get('orientation', [0.0, 0.0, 0.0, 1.0]), 4),
        _tuple('initial.angular_velocity', init.get('angular_velocity', [0.0] * 3), 3),
    )
    faults = FaultConfig.from_dict(_section(flat, 'faults'))
    traj = _section(flat, 'trajectory')
    if 'type' not in traj:
        raise ValueError(
            'trajectory.type: missing; choose one of helix, circle, figure_eight, hover, waypoints'
        )
    from .core.trajectory import from_spec

    from_spec(traj)  # validate now so the error names the trajectory parameter
    top = {k: v for k, v in flat.items() if '.' not in k}
    scal = {}
    for name in ('control_rate', 'plant_rate', 'reference_rate', 'imu_rate', 'duration'):
        if name in top:
            scal[name] = float(top[name])
    # offline, the loop shows what the law does: the certificate is reported, not enforced
    sup = supervisor_from_parameters(
        flat, scal.get('control_rate', 500.0), require_certificate=False
    )
    return Scenario(
        supervisor=sup,
        name=str(top.get('scenario', 'scenario')),
        world_frame=str(top.get('world_frame', 'world')),
        body_frame=str(top.get('body_frame', 'base_link')),
        vehicle=vehicle,
        plant=plant,
        gains=gains,
        trajectory=traj,
        initial=initial,
        faults=faults,
        **scal,
    )


def supervisor_from_parameters(
    flat: Mapping, control_rate: float = 500.0, require_certificate: bool = True
) -> SupervisorConfig:
    """The SupervisorConfig of flat dotted parameters (limits.*, checks.*, failsafe.*,
    angular_velocity_source); missing keys take the defaults. Errors name the parameter."""
    for key, value in flat.items():
        spec = PARAMETER_BY_NAME.get(key)
        if (
            spec is not None
            and not isinstance(spec.default, str)
            and key.startswith(('limits.', 'checks.', 'failsafe.'))
        ):
            _check_range(key, value, spec)
    lim = _section(flat, 'limits')
    chk = _section(flat, 'checks')
    unknown = sorted(
        set(chk)
        - {'max_dt', 'position_jump', 'max_speed', 'reference_jump', 'quaternion_tolerance'}
    )
    if unknown:
        raise ValueError(f'checks.{unknown[0]}: unknown key')
    fsd = _section(flat, 'failsafe')
    known = {f.name for f in dataclass_fields(FailsafeConfig)}
    unknown = sorted(set(fsd) - known)
    if unknown:
        raise ValueError(f'failsafe.{unknown[0]}: unknown key; expected one of {sorted(known)}')
    return SupervisorConfig(
        control_rate=float(control_rate),
        max_dt=float(chk.get('max_dt', _S.max_dt)),
        angular_velocity_source=str(
            flat.get('angular_velocity_source', _S.angular_velocity_source)
        ),
        world_frame=str(flat.get('world_frame', '')),
        position_jump=float(chk.get('position_jump', _S.position_jump)),
        max_speed=float(chk.get('max_speed', _S.max_speed)),
        reference_jump=float(chk.get('reference_jump', _S.reference_jump)),
        quaternion_tolerance=float(chk.get('quaternion_tolerance', _S.quaternion_tolerance)),
        require_certificate=bool(require_certificate),
        limits=Limits.from_dict(lim),
        failsafe=FailsafeConfig(**fsd),
    )


def parse_cpu_list(text: str, name: str = 'cpu_affinity') -> tuple:
    """The CPUs of a taskset-style list ('1', '0,2', '2-3,5'; '' = none) as a sorted tuple of
    ints. Raises ValueError naming ``name`` (the parameter or launch argument) otherwise."""
    text = str(text).strip()
    if not text:
        return ()
    cpus = set()
    for part in text.split(','):
        lo, sep, hi = part.strip().partition('-')
        if not (lo.isdigit() and (not sep or hi.isdigit())) or (sep and int(hi) < int(lo)):
            raise ValueError(
                f"{name}: {text!r} is not a CPU list; expected e.g. '1', '0,2' or '2-3' (the "
                "syntax of taskset -c), or '' for no pinning"
            )
        cpus.update(range(int(lo), int(hi if sep else lo) + 1))
    return tuple(sorted(cpus))


def resolve_config(name) -> Path:
    """A params file as given, or a bare name (``paper``, ``mocap.yaml``) looked up in the
    installed share/vtol_tracking/config, the package's source config/ and ./config (in that
    order: an installed package answers for itself).

    The one resolver of the command line and the launch files. FileNotFoundError lists where it
    looked and what is there.
    """
    p = Path(name)
    if p.is_file():
        return p.resolve()
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory('vtol_tracking')) / 'config')
    except Exception:  # no ament index (a pip install): the other places are enough
        pass
    dirs += [Path(__file__).resolve().parent.parent / 'config', Path('config')]
    for d in dirs:
        for c in (d / p.name, d / (p.name + '.yaml')):
            if c.is_file():
                return c.resolve()
    known = sorted({f.name for d in dirs if d.is_dir() for f in d.glob('*.yaml')})
    raise FileNotFoundError(
        f"config '{name}' is neither a file nor one of {known} "
        f'(looked in {", ".join(str(d) for d in dirs)})'
    )


def load_scenario(path) -> Scenario:
    """Read a ``/**: ros__parameters:`` YAML file into a Scenario.

    Errors name the file and the parameter.
    """
    try:
        return scenario_from_parameters(parameters_from_yaml(path))
    except ValueError as exc:
        raise ValueError(f'{path}: {exc}') from None
