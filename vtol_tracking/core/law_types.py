"""Types shared by the forms of the law (reference, float, batched) and their callers.

:class:`ControllerState` (the 15 states), :data:`DIAGNOSTIC_FIELDS` and :class:`Diagnostics`
(one step's internals), :class:`ControlOutput` (what a step returns). Both
:mod:`vtol_tracking.core.controller` and :mod:`vtol_tracking.core._fastlaw` import them from here,
so neither imports the other at run time. Paper frames throughout (world and body z down).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import ExtractionError

__all__ = [
    'ControllerState',
    'DIAGNOSTIC_FIELDS',
    'Diagnostics',
    'ControlOutput',
    'ExtractionError',
]


# --- states and outputs --------------------------------------------------------------------------
@dataclass
class ControllerState:
    """The 15 controller states (paper world frame).

    theta (m), theta_dot (m/s), psi (m), xi_hat (m), upsilon (m/s).
    """

    theta: np.ndarray
    theta_dot: np.ndarray
    psi: np.ndarray
    xi_hat: np.ndarray
    upsilon: np.ndarray

    @classmethod
    def zeros(cls) -> 'ControllerState':
        """Table 1: every state starts at zero."""
        return cls(*(np.zeros(3) for _ in range(5)))

    def as_vector(self) -> np.ndarray:
        return np.concatenate((self.theta, self.theta_dot, self.psi, self.xi_hat, self.upsilon))

    @classmethod
    def from_vector(cls, x) -> 'ControllerState':
        x = np.asarray(x, dtype=float)
        return cls(x[0:3].copy(), x[3:6].copy(), x[6:9].copy(), x[9:12].copy(), x[12:15].copy())


DIAGNOSTIC_FIELDS = (
    ('e', 'p - p_d, m, world (2)'),
    ('F', 'intermediary control, m/s^2, world (21)'),
    ('thrust', 'T, N (6)'),
    ('Q_d', 'desired attitude (q, eta) (7)'),
    ('omega_d', 'desired body rate, rad/s, body (9)'),
    ('Q_tilde', 'attitude error Q_d^-1 . Q (11)'),
    ('omega_tilde', 'rate error, rad/s, body (13)'),
    ('beta', 'rad/s, body (35)'),
    ('Omega', 'omega_tilde - beta, rad/s, body (26)'),
    ('theta', 'm, world (22)'),
    ('theta_dot', 'm/s, world (22)'),
    ('psi', 'm, world (34)'),
    ('xi_hat', 'observer state, m, world (28)'),
    ('upsilon', 'observer state, m/s, world (28)'),
    ('z_hat', 'estimate of z = xi_dot, m/s, world (28)'),
    ('v_hat', 'implied velocity estimate z_hat + theta_dot + p_dot_d, m/s, world'),
    ('Psi1', 'known part of omega_d_dot, rad/s^2, body (25), (A.2)'),
    ('Psi2', '(3, 3) factor of z in omega_d_dot (25), (A.3)'),
    ('beta_dot', 'rad/s^2, body (35) differentiated'),
)


class Diagnostics:
    """One step's internals (paper frames), see DIAGNOSTIC_FIELDS for names and units.

    Fields are stored as given (floats or tuples) and returned as numpy arrays on access, so
    the hot path pays nothing for diagnostics nobody reads.
    """

    __slots__ = ('_raw',)
    _fields = tuple(n for n, _ in DIAGNOSTIC_FIELDS)

    def __init__(self, *values):
        if len(values) != len(self._fields):
            raise TypeError(f'Diagnostics takes {len(self._fields)} values, got {len(values)}')
        self._raw = values

    from_floats = classmethod(lambda cls, *values: cls(*values))

    def raw_values(self) -> tuple:
        """The stored values in DIAGNOSTIC_FIELDS order, unconverted (floats / tuples)."""
        return self._raw

    def _asdict(self) -> dict:
        return {n: getattr(self, n) for n in self._fields}

    def __repr__(self) -> str:
        return 'Diagnostics(' + ', '.join(f'{n}={getattr(self, n)!r}' for n in self._fields) + ')'


def _diag_property(i: int, doc: str):
    def get(self):
        v = self._raw[i]
        return float(v) if isinstance(v, (float, int, np.floating)) else np.array(v, dtype=float)

    return property(get, doc=doc)


for _i, (_n, _doc) in enumerate(DIAGNOSTIC_FIELDS):
    setattr(Diagnostics, _n, _diag_property(_i, _doc))


class ControlOutput(NamedTuple):
    thrust: float  # N along the body thrust axis (paper: -e3b; ROS FLU: +z)
    tau: tuple  # (3,) floats, N m, paper body
    diag: Diagnostics
