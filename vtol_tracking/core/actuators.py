"""Actuator model for autopilot bridges: N and N m <-> PX4 / MAVROS normalized setpoints.

numpy only. The controller's own saturation (thrust and torque limits it clips to) lives in
:class:`vtol_tracking.core.gains.Limits`; this module maps an already-computed command to what
an autopilot takes, and back (for a simulated autopilot), plus a first-order motor lag.

Where PX4 applies THR_MDL_FAC, and why the setpoints here are linear
---------------------------------------------------------------------
PX4 (1.14 and later; source PX4/PX4-Autopilot):

1. ``vehicle_thrust_setpoint`` / ``vehicle_torque_setpoint`` (body FRD, normalized) go to the
   control allocator. Its pseudo-inverse mix is normalized
   (``ControlAllocationPseudoInverse::updateControlAllocationMatrixScale``): collective thrust
   by the mean norm of the rotors' thrust columns, roll and pitch by one common scale, yaw by
   its own. Its output, ``actuator_motors.control[i]`` in [0, 1], is each rotor's *relative
   thrust*, linear in the setpoints.
2. The output stage applies THR_MDL_FAC: ``FunctionMotors::updateValues``
   (src/lib/mixer_module/functions/FunctionMotors.hpp) inverts
   ``rel_thrust = f x^2 + (1 - f) x`` to the motor signal ``x``.

So the curve is applied after allocation, in the output stage: the normalized thrust setpoint
must be **linear in thrust**, ``-T / max_thrust`` on FRD z, and must not be pre-curved (doing so
would apply the curve twice). :func:`motor_signal` and :func:`relative_thrust` reproduce step 2
for a simulated autopilot that models motor signals. For a symmetric X quadrotor with rotor
thrust coefficient CT (N at full thrust), arm length d (m) and moment ratio KM (m), PX4's
normalized 1 is ``4 CT`` N of thrust, ``2 CT d`` N m about x and y and ``4 CT KM`` N m about z:
set ``max_thrust`` and ``max_torque`` to those.

MAVROS AttitudeTarget.thrust (0..1, MAVLink SET_ATTITUDE_TARGET.thrust):

* PX4 (``MavlinkReceiver::fill_thrust``) writes ``thrust_body[2] = -thrust`` for multicopters,
  i.e. the same normalized collective thrust as above (linear; THR_MDL_FAC in the output stage).
* ArduPilot Copter reads it as thrust only with GUID_OPTIONS bit 3 (value 8,
  ``SetAttitudeTarget_ThrustAsThrust``); otherwise as a climb rate (0.5 = hold altitude), and
  this map does not apply. As thrust, it goes to the motors' throttle, which
  ``Thrust_Linearization::thrust_to_actuator`` (libraries/AP_Motors) linearizes with
  MOT_THST_EXPO (the same curve as THR_MDL_FAC) between MOT_SPIN_MIN and MOT_SPIN_MAX, with
  battery-voltage compensation: again linear in thrust, ``T / max_thrust``.

Frames: commands are body FLU (thrust along +z, the REP-103 convention of the package);
PX4 setpoints are body FRD. Conversions go through :mod:`vtol_tracking.core.frames` only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .frames import flu_to_frd, flu_to_frd_fast, frd_to_flu, frd_to_flu_fast
from .validate import finite_nonneg, finite_positive, require, vec3


def _finite3(where: str, value) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,):
        raise ValueError(f'{where}: expected 3 numbers, got shape {v.shape}')
    if not np.all(np.isfinite(v)):
        raise ValueError(f'{where}: must be finite, got {v.tolist()}')
    return v


def _finite(where: str, value) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f'{where}: must be finite, got {value!r}')
    return v


def _unit_interval(name: str, value, where: str) -> float:
    v = finite_nonneg(name, value, where)
    require(v <= 1.0, f'{where}.{name}', f'must be in [0, 1], got {value!r}')
    return v


def _clip(v: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, int]:
    out = np.clip(v, lo, hi)
    return out, int(np.count_nonzero(out != v))


@dataclass(frozen=True)
class Px4Setpoint:
    """PX4 normalized setpoints of one command.

    thrust_frd : (3,) VehicleThrustSetpoint.xyz, body FRD, in [-1, 1] (z = -T / max_thrust).
    torque_frd : (3,) VehicleTorqueSetpoint.xyz, body FRD, in [-1, 1] (tau_i / max_torque_i).
    clipped : number of components (of the 6) that were outside [-1, 1] and were clipped.
    """

    thrust_frd: np.ndarray
    torque_frd: np.ndarray
    clipped: int


@dataclass(frozen=True)
class Wrench:
    """Physical command decoded from normalized setpoints (what a simulated autopilot applies).

    thrust : N along body FLU +z (up for a level vehicle).
    torque_flu : (3,) N m, body FLU.
    clipped : number of normalized components that were outside their range and were clipped.
    """

    thrust: float
    torque_flu: np.ndarray
    clipped: int


@dataclass(frozen=True)
class ActuatorModel:
    """What normalized 1 means: collective thrust and body torques, and PX4's thrust curve.

    Parameters
    ----------
    max_thrust : float
        Collective thrust in N at normalized thrust 1 (PX4: the allocator's thrust scale, 4 CT
        for a quadrotor; ArduPilot: full thrust at MOT_SPIN_MAX).
    max_torque : (3,) float
        Torque in N m about body x, y, z at normalized torque 1 (the same magnitudes in FLU and
        FRD: the axes are the same lines).
    thr_mdl_fac : float
        PX4's THR_MDL_FAC in [0, 1] (ArduPilot's MOT_THST_EXPO plays the same role): the motor
        curve ``rel_thrust = f x^2 + (1 - f) x`` that the output stage inverts. It does not
        enter the setpoint maps (see the module docstring); :meth:`motor_signals` and
        :meth:`motor_thrusts` use it.
    """

    max_thrust: float
    max_torque: tuple
    thr_mdl_fac: float = 0.0

    def __post_init__(self):
        w = 'actuators'
        object.__setattr__(self, 'max_thrust', finite_positive('max_thrust', self.max_thrust, w))
        object.__setattr__(
            self, 'max_torque', vec3('max_torque', self.max_torque, w, positive=True)
        )
        object.__setattr__(self, 'thr_mdl_fac', _unit_interval('thr_mdl_fac', self.thr_mdl_fac, w))

    # --- PX4 VehicleThrustSetpoint / VehicleTorqueSetpoint --------------------------------------
    def to_px4(self, thrust: float, torque_flu) -> Px4Setpoint:
        """Normalize a command for PX4's thrust and torque setpoints (body FRD).

        Parameters
        ----------
        thrust : float
            Collective thrust, N, along body FLU +z.
        torque_flu : (3,) array_like
            Body torque, N m, FLU.

        Returns
        -------
        Px4Setpoint
            ``thrust_frd = flu_to_frd((0, 0, T)) / max_thrust``, ``torque_frd =
            flu_to_frd(tau) / max_torque``, each component clipped to [-1, 1] and the clipped
            ones counted. Linear in T: PX4 applies THR_MDL_FAC after allocation.
        """
        T = _finite('thrust', thrust)
        tau = _finite3('torque_flu', torque_flu)
        t_frd = flu_to_frd(np.array([0.0, 0.0, T])) / self.max_thrust
        q_frd = flu_to_frd(tau) / np.asarray(self.max_torque)
        t_frd, n_t = _clip(t_frd, -1.0, 1.0)
        q_frd, n_q = _clip(q_frd, -1.0, 1.0)
        return Px4Setpoint(thrust_frd=t_frd, torque_frd=q_frd, clipped=n_t + n_q)

    def from_px4(self, thrust_frd, torque_frd) -> Wrench:
        """Decode PX4's normalized setpoints to N and N m in body FLU (simulated autopilot).

        Components outside [-1, 1] are clipped first (and counted). The x and y of the thrust
        setpoint are ignored: a multirotor's thrust is along its z axis.
        """
        t = _finite3('thrust_frd', thrust_frd)
        q = _finite3('torque_frd', torque_frd)
        t, n_t = _clip(t, -1.0, 1.0)
        q, n_q = _clip(q, -1.0, 1.0)
        thrust = float(frd_to_flu(t)[2]) * self.max_thrust
        torque = frd_to_flu(q * np.asarray(self.max_torque))
        return Wrench(thrust=thrust, torque_flu=torque, clipped=n_t + n_q)

    def to_px4_fast(self, thrust: float, tx: float, ty: float, tz: float) -> tuple:
        """Scalar form of :meth:`to_px4` for a bridge's control path (Python floats in and out).

        thrust : N along body FLU +z; tx, ty, tz : body torque, N m, FLU.
        Returns ``(thrust_frd, torque_frd, clipped)``: two 3-tuples in [-1, 1] and the number
        of clipped components, equal to :meth:`to_px4`'s. Raises ValueError if not finite.
        """
        s = thrust + tx + ty + tz
        if s - s != 0.0:
            raise ValueError(f'command is not finite: thrust {thrust!r}, torque {(tx, ty, tz)!r}')
        mx, my, mz = self.max_torque
        fz = flu_to_frd_fast(0.0, 0.0, thrust)[2]  # a multirotor's thrust is along its z axis
        qx, qy, qz = flu_to_frd_fast(tx, ty, tz)
        vals = (0.0, 0.0, fz / self.max_thrust, qx / mx, qy / my, qz / mz)
        out = [min(max(v, -1.0), 1.0) for v in vals]
        clipped = sum(1 for a, b in zip(out, vals) if a != b)
        return (out[0], out[1], out[2]), (out[3], out[4], out[5]), clipped

    def from_px4_fast(self, thrust_frd, torque_frd) -> tuple:
        """Scalar form of :meth:`from_px4` (a simulated autopilot's input path).

        Returns ``(thrust N along FLU +z, (tx, ty, tz) N m FLU, clipped)``; components outside
        [-1, 1] are clipped first and counted. Raises ValueError if not finite.
        """
        vals = (*thrust_frd, *torque_frd)
        s = sum(vals)
        if s - s != 0.0:
            raise ValueError(f'setpoint is not finite: {vals!r}')
        out = [min(max(float(v), -1.0), 1.0) for v in vals]
        clipped = sum(1 for a, b in zip(out, vals) if a != b)
        mx, my, mz = self.max_torque
        thrust = frd_to_flu_fast(out[0], out[1], out[2])[2] * self.max_thrust
        return thrust, frd_to_flu_fast(out[3] * mx, out[4] * my, out[5] * mz), clipped

    # --- MAVROS AttitudeTarget.thrust -----------------------------------------------------------
    def to_attitude_target_thrust(self, thrust: float) -> tuple[float, bool]:
        """MAVROS AttitudeTarget.thrust in [0, 1] for a thrust in N (FLU +z).

        Returns ``(T / max_thrust clipped to [0, 1], clipped?)``. Linear for PX4 and for
        ArduPilot with GUID_OPTIONS bit 3 (see the module docstring).
        """
        v = _finite('thrust', thrust) / self.max_thrust
        c = min(max(v, 0.0), 1.0)
        return c, c != v

    def from_attitude_target_thrust(self, value: float) -> tuple[float, bool]:
        """Thrust in N (FLU +z) for an AttitudeTarget.thrust; ``(N, clipped?)`` with the value
        clipped to [0, 1] first."""
        v = _finite('thrust', value)
        c = min(max(v, 0.0), 1.0)
        return c * self.max_thrust, c != v

    # --- output stage (THR_MDL_FAC) -------------------------------------------------------------
    def motor_signals(self, rel_thrust) -> np.ndarray:
        """Motor signals for relative rotor thrusts (PX4's output stage): :func:`motor_signal`."""
        return motor_signal(rel_thrust, self.thr_mdl_fac)

    def motor_thrusts(self, signals) -> np.ndarray:
        """Relative rotor thrusts a motor with this curve gives: :func:`relative_thrust`."""
        return relative_thrust(signals, self.thr_mdl_fac)


def relative_thrust(signal, thr_mdl_fac: float) -> np.ndarray:
    """Relative thrust of a motor driven by ``signal`` in [0, 1]: f x^2 + (1 - f) x.

    PX4 parameter THR_MDL_FAC = f (0: thrust linear in the signal, 1: quadratic).
    """
    f = _unit_interval('thr_mdl_fac', thr_mdl_fac, 'actuators')
    x = np.asarray(signal, dtype=float)
    return f * x * x + (1.0 - f) * x


def motor_signal(rel_thrust, thr_mdl_fac: float) -> np.ndarray:
    """Motor signal for a relative thrust in [0, 1]: the inverse of :func:`relative_thrust`.

    The positive root of f x^2 + (1 - f) x = r, as PX4's FunctionMotors::updateValues computes
    it: ``x = -b / (2a) + sqrt(b^2 / (4 a^2) + r / a)`` with a = f, b = 1 - f (x = r for f = 0).
    """
    f = _unit_interval('thr_mdl_fac', thr_mdl_fac, 'actuators')
    r = np.asarray(rel_thrust, dtype=float)
    if f == 0.0:
        return r.copy()
    b = 1.0 - f
    return -b / (2.0 * f) + np.sqrt(b * b / (4.0 * f * f) + r / f)


class MotorLag:
    """First-order lag of thrust and body torque: ``tau y' = u - y``, exactly discretized.

    For an input held over a step dt (zero-order hold), ``y(t + dt) = u + (y(t) - u)
    exp(-dt / tau)``: exact for any dt, so n steps of dt equal one step of n dt. tau = 0 passes
    the input through.

    Parameters
    ----------
    tau_thrust : float
        Time constant of the thrust, s (>= 0).
    tau_torque : float
        Time constant of the torque, s (>= 0); the same for the three axes.
    thrust0 : float
        Initial thrust, N.
    torque0 : (3,) array_like, optional
        Initial torque, N m (default zero).
    """

    def __init__(self, tau_thrust: float, tau_torque: float, thrust0: float = 0.0, torque0=None):
        self.tau_thrust = finite_nonneg('tau_thrust', tau_thrust, 'motor_lag')
        self.tau_torque = finite_nonneg('tau_torque', tau_torque, 'motor_lag')
        self.reset(thrust0, torque0)

    def reset(self, thrust: float = 0.0, torque=None) -> None:
        """Set the state: thrust in N, torque (3,) in N m (default zero)."""
        self.thrust = _finite('motor_lag.thrust', thrust)
        self.torque = (0.0, 0.0, 0.0) if torque is None else torque

    @property
    def torque(self) -> np.ndarray:
        """The lagged torque, N m (3,)."""
        return np.array(self._q)

    @torque.setter
    def torque(self, value) -> None:
        self._q = tuple(_finite3('motor_lag.torque', value).tolist())

    @staticmethod
    def _decay(dt: float, tau: float) -> float:
        return 0.0 if tau == 0.0 else math.exp(-dt / tau)

    def step(self, thrust: float, torque, dt: float) -> tuple[float, np.ndarray]:
        """Advance by dt (s, >= 0) with the input held; returns (thrust N, torque (3,) N m)."""
        T, q = self.step_values(thrust, torque, dt)
        return T, np.array(q)

    def step_values(self, thrust: float, torque, dt: float) -> tuple[float, tuple]:
        """:meth:`step` on floats (the simulators' hot path): (thrust N, torque 3 floats N m)."""
        dt = finite_nonneg('dt', dt, 'motor_lag')
        u_t = _finite('thrust', thrust)
        if isinstance(torque, (tuple, list)) and len(torque) == 3:
            u1, u2, u3 = float(torque[0]), float(torque[1]), float(torque[2])
            if not (math.isfinite(u1) and math.isfinite(u2) and math.isfinite(u3)):
                _finite3('torque', torque)  # raises, with the message
        else:
            u1, u2, u3 = _finite3('torque', torque).tolist()
        a_t = self._decay(dt, self.tau_thrust)
        a_q = self._decay(dt, self.tau_torque)
        self.thrust = u_t + (self.thrust - u_t) * a_t
        y1, y2, y3 = self._q
        self._q = q = (u1 + (y1 - u1) * a_q, u2 + (y2 - u2) * a_q, u3 + (y3 - u3) * a_q)
        return self.thrust, q
