"""Offline closed loop, no ROS: controller at a chosen rate with zero-order hold, plant RK4
sub-steps at a chosen rate. The ROS nodes run the same controller and plant objects.

Scenario numbers are REP-103 (``input_frame='ros'``, the YAML convention) or the paper's own
(``input_frame='paper'``); the loop itself always runs in the paper's frames, and the Trace is
reported in REP-103 frames (world ENU-like, body FLU) unless ``output_frame='paper'``.

Without faults the controller sees the exact pose and body rate. With ``faults`` (a
:class:`~vtol_tracking.core.faults.FaultConfig`, by default ``scenario.faults``) it sees what
the pose and gyro sensors deliver and the plant feels the wind; with
``angular_velocity_source='pose'`` the body rate comes from
:class:`~vtol_tracking.core.estimation.AngularRateEstimator` on the pose samples.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from dataclasses import dataclass, fields
from itertools import chain
from typing import Callable

import numpy as np

from . import frames
from .actuators import MotorLag
from .controller import ControllerState, VelocityFreeController
from .estimation import AngularRateEstimator
from .faults import FaultConfig, FaultSources, PoseSample
from .law_types import ControlOutput
from .plant import PlantState, RigidBodyPlant
from .supervisor import Supervisor, SupervisorConfig

#: A state whose components sum beyond this (or to nan) counts as diverged.
DIVERGENCE_LIMIT = 1e9


class _Ref:
    """Minimal reference sample for the hot loop (attributes as Reference; paper frame)."""

    __slots__ = ('t', 'p', 'v', 'a', 'j', 's', 'yaw')

    def __init__(self, t, p, v, a, j, s, yaw=0.0):
        self.t, self.p, self.v, self.a, self.j, self.s, self.yaw = t, p, v, a, j, s, yaw


@dataclass
class Trace:
    """Every signal of a run, one row per control step (arrays; frame given by ``frame``).

    t (s); p, p_d (m, world); v (true), v_d (m/s, world); e = p - p_d; ev = v - v_d (m/s);
    q (attitude, x y z w); q_d (desired attitude, x y z w); qe (vector part of Q~);
    omega, omega_d (rad/s, body); thrust (N, commanded), thrust_applied (N, after limits);
    tau (N m, body, commanded); vhat (observer's velocity estimate, m/s, world);
    F (m/s^2, world); saturated (bool).
    With faults or the pose angular-velocity source also: omega_measured (rad/s, body, the rate
    the controller was given; nan where no pose sample came) and pose_missing (bool, no new pose
    sample at that step: the command was held). Both are None on the fault-free imu path.
    """

    frame: str
    t: np.ndarray
    p: np.ndarray
    p_d: np.ndarray
    v: np.ndarray
    v_d: np.ndarray
    e: np.ndarray
    ev: np.ndarray
    q: np.ndarray
    q_d: np.ndarray
    qe: np.ndarray
    omega: np.ndarray
    omega_d: np.ndarray
    thrust: np.ndarray
    thrust_applied: np.ndarray
    tau: np.ndarray
    vhat: np.ndarray
    F: np.ndarray
    saturated: np.ndarray
    wall_time: float = 0.0
    diverged_at: float | None = None  # s; the run stopped there (non-finite state or (8) broken)
    omega_measured: np.ndarray | None = None
    pose_missing: np.ndarray | None = None
    mode: np.ndarray | None = None  # failsafe mode per step (supervised runs)
    supervisor: dict | None = None  # the supervisor's final status and counters

    def series(self) -> dict:
        """The arrays as a dict (the same keys the bag reader produces)."""
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        }

    def at(self, t_query: float) -> int:
        """Index of the sample nearest to t_query."""
        return int(np.argmin(np.abs(self.t - t_query)))

    CSV_COLUMNS = (
        't',
        'e_x',
        'e_y',
        'e_z',
        'ev_x',
        'ev_y',
        'ev_z',
        'qe_x',
        'qe_y',
        'qe_z',
        'thrust',
        'tau_x',
        'tau_y',
        'tau_z',
        'vhat_x',
        'vhat_y',
        'vhat_z',
        'p_x',
        'p_y',
        'p_z',
        'pd_x',
        'pd_y',
        'pd_z',
        'omega_x',
        'omega_y',
        'omega_z',
        'omegad_x',
        'omegad_y',
        'omegad_z',
        'q_x',
        'q_y',
        'q_z',
        'q_w',
    )

    def to_csv(self, path) -> None:
        """Write the CSV in ``self.frame``: one header line (CSV_COLUMNS), then a row per
        control step."""
        data = np.column_stack(
            (
                self.t,
                self.e,
                self.ev,
                self.qe,
                self.thrust,
                self.tau,
                self.vhat,
                self.p,
                self.p_d,
                self.omega,
                self.omega_d,
                self.q,
            )
        )
        with open(path, 'w') as fh:
            fh.write(','.join(self.CSV_COLUMNS) + '\n')
            np.savetxt(fh, data, delimiter=',', fmt='%.9g')


def on_missing_pose(last: ControlOutput | None, t: float) -> tuple:
    """The command (thrust N, tau N m paper body) when no new pose sample is available at t (s).

    For now a zero-order hold of the last command (zero thrust and torque before the first one,
    as a simulator that has not yet received a wrench). The one place to put the controller's
    failsafe instead.
    """
    if last is None:
        return 0.0, (0.0, 0.0, 0.0)
    return last.thrust, last.tau


def simulate(
    scenario,
    duration: float | None = None,
    control_rate: float | None = None,
    plant_rate: float | None = None,
    input_frame: str = 'ros',
    output_frame: str = 'ros',
    controller: VelocityFreeController | None = None,
    initial_state: PlantState | None = None,
    progress: Callable[[float, float], None] | None = None,
    fast: bool = True,
    faults: FaultConfig | FaultSources | None = None,
    angular_velocity_source: str = 'imu',
    rate_estimator: AngularRateEstimator | None = None,
    actuator: Callable | None = None,
    supervisor: SupervisorConfig | bool | None = None,
) -> Trace:
    """Run the closed loop and return its Trace.

    scenario : vtol_tracking.config.Scenario (vehicle, plant, gains, trajectory, initial, faults)
    duration, control_rate, plant_rate : override the scenario's (s, Hz, Hz). The plant takes
        ceil(plant_rate / control_rate) RK4 sub-steps per control period (at least one).
    input_frame : 'ros' (scenario numbers in REP-103, as the YAML) or 'paper' (the paper's own)
    initial_state : plant state in paper frames (overrides scenario.initial)
    controller : any object with VelocityFreeController's ``step``; one whose
        ``needs_velocity`` is True (the full-state baseline, core.baselines) also gets the
        true velocity as ``step(..., v=)``. The velocity-free controller never does.
    progress : called as progress(t, duration) about 100 times
    faults : a FaultConfig (in the scenario's frame; default: ``scenario.faults``) or ready
        FaultSources (paper frames, stepped at the control rate). A pose sample is stepped at
        its own stamp with the reference of that stamp; the gyro reads the current rate (the
        freshest, as a realtime controller takes it). With no new pose sample the command is
        :func:`on_missing_pose`.
    angular_velocity_source : 'imu' (the gyro, exact or faulted) or 'pose' (omega from the pose
        samples by ``rate_estimator``, default AngularRateEstimator(); zero until it has two).
    actuator : optional hook, called as ``actuator(thrust, tau, h) -> (thrust, tau)`` once per
        control period between the command and the plant (e.g. a motor lag).
    supervisor : the safety layer of the controller node (:mod:`vtol_tracking.core.supervisor`:
        input checks, failsafe modes, limits) between the law and the plant: a SupervisorConfig,
        True (``scenario.supervisor``), False (the bare law), or None (default: the scenario's
        when it sets limits, so configs with actuator limits fly offline as through the node).
        The Trace then has ``mode`` (the failsafe mode of every step).
    """
    if input_frame not in ('ros', 'paper') or output_frame not in ('ros', 'paper'):
        raise ValueError("input_frame and output_frame must be 'ros' or 'paper'")
    if angular_velocity_source not in ('imu', 'pose'):
        raise ValueError(
            f"angular_velocity_source must be 'imu' or 'pose', got {angular_velocity_source!r}"
        )
    T_end = float(scenario.duration if duration is None else duration)
    rate = float(scenario.control_rate if control_rate is None else control_rate)
    prate = float(scenario.plant_rate if plant_rate is None else plant_rate)
    if not (rate > 0 and prate > 0 and T_end >= 0):
        raise ValueError('duration must be >= 0 and rates > 0')
    h = 1.0 / rate
    substeps = max(1, int(math.ceil(prate / rate - 1e-9)))
    n = int(round(T_end * rate)) + 1

    traj = scenario.make_trajectory()
    ts = np.arange(n) * h
    R = traj.sample_many(ts)
    conv = frames.vec_ros_to_paper if input_frame == 'ros' else (lambda x: np.asarray(x, float))
    Pd, Vd, Ad, Jd, Sd = (conv(R[k]).tolist() for k in ('p', 'v', 'a', 'j', 's'))

    if initial_state is None:
        ini = scenario.initial
        if input_frame == 'ros':
            initial_state = ini.plant_state()
        else:
            initial_state = PlantState(
                tuple(ini.position),
                tuple(ini.velocity),
                tuple(ini.orientation),
                tuple(ini.angular_velocity),
            )
    plant = RigidBodyPlant(scenario.plant, initial_state)
    ctrl = controller or VelocityFreeController(
        scenario.gains, scenario.vehicle, ControllerState.zeros(), fast=fast
    )

    if supervisor is None:
        sc = getattr(scenario, 'supervisor', None)
        supervisor = sc if sc is not None and not sc.limits.unlimited else None
    elif supervisor is True:
        supervisor = scenario.supervisor
    elif supervisor is False:
        supervisor = None
    if faults is None:
        faults = getattr(scenario, 'faults', None)
    if isinstance(faults, FaultConfig) and faults.lagged and actuator is None:
        # the vehicle starts in the air: the motors start at the hover thrust of the truth
        hover = scenario.plant.mass * scenario.plant.gravity
        lag = MotorLag(faults.motor_time_constant, faults.motor_time_constant, thrust0=hover)

        def actuator(thrust, tau, dt, lag=lag):
            return lag.step_values(thrust, tau, dt)

    if isinstance(faults, FaultConfig):
        faults = FaultSources.from_config(faults, rate, input_frame) if faults.enabled else None
    if faults is not None and faults.pose is None and faults.gyro is None and faults.wind is None:
        faults = None
    if (
        faults is not None
        or angular_velocity_source == 'pose'
        or actuator is not None
        or supervisor is not None
    ):
        est = None
        if angular_velocity_source == 'pose':
            est = rate_estimator or AngularRateEstimator()
        sup = None
        if supervisor is not None and getattr(ctrl, 'needs_velocity', False):
            raise ValueError(
                'a controller that needs the true velocity (the full-state baseline) runs on '
                'the bare path: simulate(..., supervisor=False)'
            )
        if supervisor is not None:
            sup = Supervisor(
                ctrl,
                scenario.vehicle,
                dataclasses.replace(
                    supervisor, control_rate=rate, angular_velocity_source=angular_velocity_source
                ),
                rate_estimator=est,
            )
        return _simulate_faulty(
            scenario,
            plant,
            sup or ctrl,
            faults or FaultSources(),
            est,
            actuator,
            n,
            h,
            substeps,
            ts,
            Pd,
            Vd,
            Ad,
            Jd,
            Sd,
            T_end,
            output_frame,
            progress,
        )

    kw = {}
    needs_v = getattr(ctrl, 'needs_velocity', False)
    rows_x, rows_u, rows_d = [], [], []
    every = max(1, n // 100)
    wall0 = time.perf_counter()
    diverged_at = None
    for k in range(n):
        t = k * h
        s = plant.flat  # flat (p, v, Q, omega): the measurement is exact pose + gyro
        if not abs(sum(s)) < DIVERGENCE_LIMIT:  # also catches nan
            diverged_at = t
            break
        try:
            if needs_v:
                kw['v'] = s[3:6]
            out = ctrl.step(
                t, s[0:3], s[6:10], s[10:13], _Ref(t, Pd[k], Vd[k], Ad[k], Jd[k], Sd[k]), **kw
            )
        except ValueError:  # condition (8) broken or attitude lost: the run has diverged
            diverged_at = t
            break
        d = out.diag.raw_values()
        rows_x.append(s)
        rows_d.append((*d[3], *d[5][:3], *d[4], *d[15], *d[1]))  # Q_d, q~, omega_d, v_hat, F
        sat = plant.step(out.thrust, out.tau, h, substeps)
        rows_u.append((out.thrust, *out.tau, plant.last_input[0], sat))  # commanded, applied
        if progress is not None and k % every == 0:
            progress(t, T_end)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(T_end, T_end)
    return _trace(rows_x, rows_u, rows_d, ts, Pd, Vd, output_frame, wall, diverged_at)


def _simulate_faulty(
    scenario,
    plant,
    ctrl,
    src: FaultSources,
    est,
    actuator,
    n,
    h,
    substeps,
    ts,
    Pd,
    Vd,
    Ad,
    Jd,
    Sd,
    T_end,
    output_frame,
    progress,
) -> Trace:
    """The loop of :func:`simulate` with fault sources, the pose rate source, an actuator or the
    supervisor (``ctrl`` is then a Supervisor around the law)."""
    pose, gyro, wind = src.pose, src.gyro, src.wind
    sup = ctrl if isinstance(ctrl, Supervisor) else None
    modes = []
    rows_x, rows_u, rows_d, rows_w, missing = [], [], [], [], []
    every = max(1, n // 100)
    nan3, zero3 = (math.nan,) * 3, (0.0, 0.0, 0.0)
    d_row = (math.nan,) * 16
    last = None
    wall0 = time.perf_counter()
    diverged_at = None
    for k in range(n):
        t = k * h
        s = plant.flat
        if not abs(sum(s)) < DIVERGENCE_LIMIT:  # also catches nan
            diverged_at = t
            break
        meas = (
            pose.measure(t, s[0:3], s[6:10])
            if pose is not None
            else PoseSample(k, t, s[0:3], s[6:10])
        )
        gyro_now = gyro.measure(s[10:13]) if gyro is not None else s[10:13]
        if sup is not None:
            # the node's path: every input through the supervisor, the timer path on a dropout
            sup.imu(t, t, gyro_now)
            if meas is None:
                cmd = sup.tick(t)
                omega = nan3
            else:
                km = meas.k
                omega = gyro_now
                cmd = sup.pose(
                    meas.t,
                    t,
                    meas.p,
                    meas.Q,
                    gyro_now,
                    _Ref(meas.t, Pd[km], Vd[km], Ad[km], Jd[km], Sd[km]),
                    ref_t=meas.t,
                    answer=True,
                )
            thrust, tau = cmd.thrust, cmd.tau
            modes.append(cmd.mode)
            if cmd.out is not None:
                d = cmd.out.diag.raw_values()
                d_row = (*d[3], *d[5][:3], *d[4], *d[15], *d[1])
            if est is not None and cmd.out is not None:
                omega = sup.rate_estimator.latest() or zero3
        elif meas is None:
            thrust, tau = on_missing_pose(last, t)
            omega = nan3
        else:
            if est is not None:  # no estimate yet (first sample, restart): zero rate
                omega = est.update(meas.t, meas.Q) or zero3
            else:
                omega = gyro_now
            km = meas.k
            kw = {'v': s[3:6]} if getattr(ctrl, 'needs_velocity', False) else {}
            try:
                last = ctrl.step(
                    meas.t,
                    meas.p,
                    meas.Q,
                    omega,
                    _Ref(meas.t, Pd[km], Vd[km], Ad[km], Jd[km], Sd[km]),
                    **kw,
                )
            except ValueError:  # condition (8) broken or attitude lost: the run has diverged
                diverged_at = t
                break
            thrust, tau = last.thrust, last.tau
            d = last.diag.raw_values()
            d_row = (*d[3], *d[5][:3], *d[4], *d[15], *d[1])  # Q_d, q~, omega_d, v_hat, F
        rows_x.append(s)
        rows_d.append(d_row)
        rows_w.append(omega)
        missing.append(meas is None)
        commanded = (thrust, *tau)
        if actuator is not None:
            thrust, tau = actuator(thrust, tau, h)
        sat = plant.step(thrust, tau, h, substeps, wind.force() if wind is not None else None)
        rows_u.append((*commanded, plant.last_input[0], sat))  # commanded, applied
        if progress is not None and k % every == 0:
            progress(t, T_end)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(T_end, T_end)
    tr = _trace(rows_x, rows_u, rows_d, ts, Pd, Vd, output_frame, wall, diverged_at)
    w = _rows_array(rows_w, 3)
    tr.omega_measured = frames.vec_paper_to_ros(w) if output_frame == 'ros' else w
    tr.pose_missing = np.array(missing, dtype=bool)
    if sup is not None:
        tr.mode = np.array(modes[: len(rows_x)])
        tr.supervisor = sup.status()
    return tr


def _rows_array(rows, width: int) -> np.ndarray:
    """Rows of ``width`` numbers as an (n, width) float array: np.fromiter over the flattened
    rows, a fraction of np.array's cost on a list of tuples (no shape and type discovery)."""
    n = len(rows)
    return np.fromiter(chain.from_iterable(rows), float, n * width).reshape(n, width)


def _trace(rows_x, rows_u, rows_d, ts, Pd, Vd, output_frame, wall, diverged_at) -> Trace:
    n = len(rows_x)
    ts = ts[:n]
    Pd, Vd = Pd[:n], Vd[:n]
    X, U, Dg = _rows_array(rows_x, 13), _rows_array(rows_u, 6), _rows_array(rows_d, 16)
    p, v, Q, w = X[:, 0:3], X[:, 3:6], X[:, 6:10], X[:, 10:13]
    p_d, v_d = _rows_array(Pd, 3), _rows_array(Vd, 3)
    Q_d, qt, w_d, vhat, F = Dg[:, 0:4], Dg[:, 4:7], Dg[:, 7:10], Dg[:, 10:13], Dg[:, 13:16]
    tau = U[:, 1:4]
    if output_frame == 'ros':
        vec, quat = frames.vec_paper_to_ros, frames.quat_paper_to_ros
        qe = quat(np.column_stack((qt, np.zeros(len(qt)))))[:, :3]
    else:
        vec, quat = (lambda x: x), (lambda x: x)
        qe = qt
    return Trace(
        frame=output_frame,
        t=ts,
        p=vec(p),
        p_d=vec(p_d),
        v=vec(v),
        v_d=vec(v_d),
        e=vec(p - p_d),
        ev=vec(v - v_d),
        q=quat(Q),
        q_d=quat(Q_d),
        qe=qe,
        omega=vec(w),
        omega_d=vec(w_d),
        thrust=U[:, 0],
        thrust_applied=U[:, 4],
        tau=vec(tau),
        vhat=vec(vhat),
        F=vec(F),
        saturated=U[:, 5].astype(bool),
        wall_time=wall,
        diverged_at=diverged_at,
    )


def summarize(trace: Trace, settle_tol: float = 0.05) -> dict:
    """Settle time of |e| (m), final |e|, |ev|, |qe|, peak thrust (N) and |tau| (N m),
    sim speed."""
    from .metrics import norms, settle_time

    ts = settle_time(trace.t, trace.e, settle_tol)
    dur = float(trace.t[-1] - trace.t[0]) if trace.t.size else 0.0
    sup = trace.supervisor
    return {
        'duration_s': dur,
        'settle_tol_m': settle_tol,
        'settle_time_s': ts,
        'final_e_m': float(norms(trace.e)[-1]),
        'final_ev_mps': float(norms(trace.ev)[-1]),
        'final_qe': float(norms(trace.qe)[-1]),
        'final_vhat_err_mps': float(norms(trace.vhat - trace.v)[-1]),
        'peak_thrust_N': float(np.max(trace.thrust)),
        'peak_torque_Nm': float(np.max(norms(trace.tau))),
        'saturated_steps': int(np.count_nonzero(trace.saturated)),
        'diverged_at_s': trace.diverged_at,
        'realtime_factor': dur / trace.wall_time if trace.wall_time > 0 else math.inf,
        # supervised runs: what the controller's own limits and checks did
        'controller_saturated_steps': sup['saturated'] if sup else None,
        'rate_check': sup['rate_check'] if sup else None,
        'failsafe_steps': sup['failsafe_steps'] if sup else None,
    }


def print_progress(t: float, total: float, stream=sys.stderr) -> None:
    """A one-line progress bar (sim time / duration)."""
    frac = 1.0 if total <= 0 else min(1.0, t / total)
    tty = getattr(stream, 'isatty', lambda: False)()
    if not tty and round(100 * frac) % 10:
        return  # logs get a line per 10 %, terminals a live bar
    bar = '#' * int(30 * frac)
    end = '\n' if frac >= 1.0 or not tty else ''
    lead = '\r' if tty else ''
    stream.write(f'{lead}[{bar:<30}] {100 * frac:5.1f} %  t = {t:7.2f} / {total:.2f} s{end}')
    stream.flush()
