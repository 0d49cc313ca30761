"""Rigid-body VTOL plant, the paper's model (1), integrated with RK4.

State (paper frames): p (m, world z down), v (m/s, world), Q = (q, eta) with R(Q) inertial->body,
omega (rad/s, body). Inputs: thrust T (N, along -e3b) and torque tau (N m, body). Saturation
limits belong to the plant (the truth), not to the controller's model, so they can differ.
Written on floats: RK4 at 1 kHz is on the offline simulator's hot path.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from . import frames
from .gains import GRAVITY, Limits
from .rotation import body_z_scalar, kinematics_scalar, to_body_scalar
from .validate import finite_positive, vec3


@dataclass(frozen=True)
class PlantParams:
    """Truth parameters: mass (kg), diagonal inertia (kg m^2, body), gravity (m/s^2),
    max_thrust (N, 0 = unlimited), max_torque (N m per body axis, 0 = unlimited on that axis).
    Thrust is always clipped at 0 from below: rotors cannot pull."""

    mass: float = 3.0
    inertia: tuple = (0.13, 0.13, 0.04)
    gravity: float = GRAVITY
    max_thrust: float = 0.0
    max_torque: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, 'mass', finite_positive('mass', self.mass, 'plant'))
        object.__setattr__(self, 'gravity', finite_positive('gravity', self.gravity, 'plant'))
        object.__setattr__(self, 'inertia', vec3('inertia', self.inertia, 'plant', positive=True))
        mt = float(self.max_thrust)
        if not (math.isfinite(mt) and mt >= 0.0):
            raise ValueError(
                f'plant.max_thrust: must be >= 0 (0 disables the limit), got {self.max_thrust!r}'
            )
        object.__setattr__(self, 'max_thrust', mt)
        object.__setattr__(
            self, 'max_torque', vec3('max_torque', self.max_torque, 'plant', nonneg=True)
        )

    @classmethod
    def from_dict(cls, d: Mapping, where: str = 'plant') -> 'PlantParams':
        allowed = {'mass', 'inertia', 'gravity', 'max_thrust', 'max_torque'}
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise ValueError(
                f'{where}.{unknown[0]}: unknown key; expected one of {sorted(allowed)}'
            )
        return cls(**dict(d))

    @functools.cached_property
    def limits(self) -> Limits:
        """The truth's actuator limits (thrust in [0, max_thrust], |tau_i| <= max_torque_i)."""
        return Limits(0.0, self.max_thrust, self.max_torque)  # built once: saturate runs per step

    def saturate(self, thrust: float, tau) -> tuple:
        """(thrust, tau, saturated?) after the plant's actuator limits."""
        return self.limits.saturate(thrust, tau)


@dataclass
class PlantState:
    """Plant state in paper frames, as float tuples.

    p (m), v (m/s), Q (q, eta), omega (rad/s body).
    """

    p: tuple = (0.0, 0.0, 0.0)
    v: tuple = (0.0, 0.0, 0.0)
    Q: tuple = (0.0, 0.0, 0.0, 1.0)
    omega: tuple = (0.0, 0.0, 0.0)

    @classmethod
    def from_ros(cls, position, velocity, orientation_xyzw, angular_velocity) -> 'PlantState':
        """From REP-103 world (ENU-like) / body FLU values.

        The quaternion is ordered as in geometry_msgs: (x, y, z, w).
        """
        Q = frames.quat_ros_to_paper(orientation_xyzw)
        n = float(np.linalg.norm(Q))
        if not (n > 1e-9 and math.isfinite(n)):
            raise ValueError(
                f'initial.orientation: {list(orientation_xyzw)} is not a rotation quaternion'
            )
        return cls(
            tuple(frames.vec_ros_to_paper(position).tolist()),
            tuple(frames.vec_ros_to_paper(velocity).tolist()),
            tuple((Q / n).tolist()),
            tuple(frames.vec_ros_to_paper(angular_velocity).tolist()),
        )

    def to_ros(self) -> tuple:
        """(position, velocity, orientation_xyzw, angular_velocity) in REP-103 frames as arrays."""
        return (
            frames.vec_paper_to_ros(self.p),
            frames.vec_paper_to_ros(self.v),
            frames.quat_paper_to_ros(self.Q),
            frames.vec_paper_to_ros(self.omega),
        )


def _deriv(s, T_m, t1, t2, t3, g, J1, J2, J3):
    """Right side of (1) on the flat state (p, v, Q, omega)."""
    _, _, _, v1, v2, v3, q1, q2, q3, eta, w1, w2, w3 = s
    r1, r2, r3 = body_z_scalar(q1, q2, q3, eta)  # R(Q)^T e3
    return (
        v1,
        v2,
        v3,
        -T_m * r1,
        -T_m * r2,
        g - T_m * r3,
        *kinematics_scalar(q1, q2, q3, eta, w1, w2, w3),
        (t1 - (w2 * J3 * w3 - w3 * J2 * w2)) / J1,
        (t2 - (w3 * J1 * w1 - w1 * J3 * w3)) / J2,
        (t3 - (w1 * J2 * w2 - w2 * J1 * w1)) / J3,
    )


class RigidBodyPlant:
    """The model (1) with actuator limits; ``step`` advances by RK4 and renormalizes Q."""

    def __init__(self, params: PlantParams | None = None, state: PlantState | None = None):
        self.params = params or PlantParams()
        s = state or PlantState()
        self._s = tuple(float(x) for x in (*s.p, *s.v, *s.Q, *s.omega))
        self.last_input = (0.0, (0.0, 0.0, 0.0))
        self.last_force = None  # N, paper world: the external force of the last step (None: none)
        self.saturation_count = 0

    @property
    def flat(self) -> tuple:
        """The state as one tuple of 13 floats: p (0:3), v (3:6), Q (6:10), omega (10:13)."""
        return self._s

    @property
    def state(self) -> PlantState:
        s = self._s
        return PlantState(s[0:3], s[3:6], s[6:10], s[10:13])

    @state.setter
    def state(self, st: PlantState) -> None:
        self._s = tuple(float(x) for x in (*st.p, *st.v, *st.Q, *st.omega))

    def derivative(self, thrust: float, tau) -> tuple:
        """d/dt of (p, v, Q, omega) at the current state for (already limited) inputs."""
        P = self.params
        return _deriv(self._s, thrust / P.mass, *tau, P.gravity, *P.inertia)

    def step(self, thrust: float, tau, dt: float, substeps: int = 1, force=None) -> bool:
        """Hold (thrust N, tau N m body) for dt s, in ``substeps`` RK4 steps.

        force : optional (3,) N, an external world force (paper world frame, e.g. wind) held over
            dt: v' gains force / mass. None or zero keeps the unforced (cheaper) path.
        Returns True if limited.
        """
        P = self.params
        T, tq, sat = P.saturate(thrust, tau)
        self.saturation_count += sat
        self.last_input = (T, tq)
        T_m, g = T / P.mass, P.gravity
        J1, J2, J3 = P.inertia
        t1, t2, t3 = tq
        h = dt / substeps
        s = self._s
        f = _deriv
        if force is not None:
            a1, a2, a3 = (float(x) / P.mass for x in force)
            self.last_force = (float(force[0]), float(force[1]), float(force[2]))
            if a1 or a2 or a3:

                def f(s, T_m, t1, t2, t3, g, J1, J2, J3):
                    d = _deriv(s, T_m, t1, t2, t3, g, J1, J2, J3)
                    return (*d[0:3], d[3] + a1, d[4] + a2, d[5] + a3, *d[6:])
        elif self.last_force is not None:
            self.last_force = None
        for _ in range(substeps):
            k1 = f(s, T_m, t1, t2, t3, g, J1, J2, J3)
            # list comprehensions: half the cost of tuple(generator) on this hot path
            k2 = f([a + 0.5 * h * b for a, b in zip(s, k1)], T_m, t1, t2, t3, g, J1, J2, J3)
            k3 = f([a + 0.5 * h * b for a, b in zip(s, k2)], T_m, t1, t2, t3, g, J1, J2, J3)
            k4 = f([a + h * b for a, b in zip(s, k3)], T_m, t1, t2, t3, g, J1, J2, J3)
            h6 = h / 6.0
            s = [a + h6 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4)]
            n = 1.0 / math.sqrt(s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9])
            s[6] *= n
            s[7] *= n
            s[8] *= n
            s[9] *= n
            s = tuple(s)
        self._s = s
        return sat

    def specific_force_body(self) -> tuple:
        """Accelerometer reading R(Q)(v_dot - g e3) = -(T/m) e3b + R(Q) F_ext / m, m/s^2,
        paper body.

        From the last input and external force, at the current attitude.
        """
        m = self.params.mass
        if self.last_force is None:
            return (0.0, 0.0, -self.last_input[0] / m)
        fb = to_body_scalar(self._s[6:10], self.last_force)
        return (fb[0] / m, fb[1] / m, fb[2] / m - self.last_input[0] / m)

    def kinetic_energy(self) -> float:
        """Rotational plus translational kinetic energy, J."""
        s, P = self._s, self.params
        J1, J2, J3 = P.inertia
        return 0.5 * (J1 * s[10] ** 2 + J2 * s[11] ** 2 + J3 * s[12] ** 2) + 0.5 * P.mass * (
            s[3] ** 2 + s[4] ** 2 + s[5] ** 2
        )
