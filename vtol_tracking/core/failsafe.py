"""Failsafe modes of the controller and their safe commands (numpy-free floats; no ROS).

Modes
-----
``WAITING``   no valid input yet: zero thrust, zero torque.
``TRACKING``  the paper's law on fresh inputs.
``HOLD``      inputs stale (or the measured pose rate voids the certificate): level attitude and
              hover thrust m g; the attitude is propagated from the gyro while the gyro lives.
``LAND``      stale for longer (``hold_time`` in HOLD) with ``action: land``: the thrust ramps
              from hover to ``min_thrust`` over ``land_duration``, attitude kept level.
``CUT``       the same with ``action: cut``: zero thrust, zero torque.

Back to TRACKING as soon as the inputs are fresh again; the caller re-initializes the law's
states from the current pose (:meth:`VelocityFreeController.reinitialize`).

Times (timeouts, durations) are seconds of the clock the caller passes as ``now``: the node's
ROS clock in realtime, the stamps of the inputs in lockstep. Paper frames (world and body z down;
Q = (q, eta) with R(Q) inertial -> body), as the rest of the core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .rotation import multiply_scalar, yaw_scalar
from .validate import finite_nonneg, finite_positive, require

WAITING, TRACKING, HOLD, LAND, CUT = 'WAITING', 'TRACKING', 'HOLD', 'LAND', 'CUT'
MODES = (WAITING, TRACKING, HOLD, LAND, CUT)
ACTIONS = ('land', 'cut')


@dataclass(frozen=True)
class FailsafeConfig:
    """Timeouts (s) and the safe behaviour.

    pose_timeout, imu_timeout : an input older than this is stale -> HOLD (imu only matters with
        angular_velocity_source 'imu').
    reference_timeout : a reference older than this is frozen where it was (hover at the last
        p_d); a stale reference alone does not leave TRACKING.
    hold_time : seconds in HOLD before ``action``.
    action : 'land' (thrust ramp-down) or 'cut' (zero thrust).
    land_duration : s from hover thrust to min_thrust in LAND.
    level_frequency, level_damping : natural frequency (rad/s) and damping ratio of the level
        attitude loop of HOLD and LAND (per axis: J theta'' = -k_R theta/2 - k_w theta').
    """

    pose_timeout: float = 0.1
    imu_timeout: float = 0.1
    reference_timeout: float = 0.5
    hold_time: float = 1.0
    action: str = 'land'
    land_duration: float = 5.0
    level_frequency: float = 6.0
    level_damping: float = 0.8

    def __post_init__(self):
        for name in (
            'pose_timeout',
            'imu_timeout',
            'reference_timeout',
            'land_duration',
            'level_frequency',
            'level_damping',
        ):
            object.__setattr__(self, name, finite_positive(name, getattr(self, name), 'failsafe'))
        object.__setattr__(
            self, 'hold_time', finite_nonneg('hold_time', self.hold_time, 'failsafe')
        )
        require(
            self.action in ACTIONS,
            'failsafe.action',
            f'must be one of {ACTIONS}, got {self.action!r}',
        )


class Failsafe:
    """The mode machine. Call :meth:`update` with the inputs' freshness at every step and tick.

    ``mode`` is the current mode; ``reason`` says why it was entered; ``transitions`` lists
    (now, from, to, reason) of every change (the node logs and publishes them).
    """

    def __init__(self, config: FailsafeConfig | None = None):
        self.config = config or FailsafeConfig()
        self.mode = WAITING
        self.reason = 'no valid input yet'
        self.since = None  # now (s) when the mode was entered
        self.transitions: list = []

    def _enter(self, mode: str, now: float, reason: str) -> None:
        if mode != self.mode:
            self.transitions.append((now, self.mode, mode, reason))
            if len(self.transitions) > 256:
                del self.transitions[:128]
        self.mode, self.since, self.reason = mode, now, reason

    def update(self, now: float, stale: str | None) -> str:
        """The mode at ``now``.

        stale : None when every input the law needs is fresh and valid; else the reason in
            words ('no pose for 0.120 s', 'pose rate below the certified rate', ...).
        Returns the mode. From WAITING, TRACKING starts at the first fresh set of inputs.
        """
        mode = self.mode
        if stale is None:
            if mode != TRACKING:
                self._enter(TRACKING, now, 'inputs fresh' if mode == WAITING else 'inputs back')
            return self.mode
        if mode == WAITING:
            self.reason = stale
            return mode
        if mode == TRACKING:
            self._enter(HOLD, now, stale)
        elif mode == HOLD and now - self.since >= self.config.hold_time:
            action = LAND if self.config.action == 'land' else CUT
            self._enter(action, now, f'{stale} (in HOLD for {now - self.since:.3f} s)')
        return self.mode

    def start_waiting(self, now: float, reason: str) -> None:
        """Back to WAITING (lifecycle deactivate/activate, a reset)."""
        self._enter(WAITING, now, reason)


# --- safe commands -------------------------------------------------------------------------------
def level_gains(inertia, config: FailsafeConfig) -> tuple:
    """(k_R, k_w) per body axis for the level loop: k_R = 2 J w_n^2, k_w = 2 zeta w_n J.

    Near level, q~ ~ theta/2, so J theta'' = -k_R theta/2 - k_w theta' has natural frequency w_n
    and damping zeta.
    """
    wn, z = config.level_frequency, config.level_damping
    return (tuple(2.0 * J * wn * wn for J in inertia), tuple(2.0 * z * wn * J for J in inertia))


def level_attitude(Q) -> tuple:
    """The level attitude with Q's heading (yaw about world z), paper convention."""
    # heading of Q (rotation about world z of the body-to-world map, Hamilton reading of Q)
    yaw = yaw_scalar(*Q)
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def level_torque(Q, omega, inertia, k_R, k_w) -> tuple:
    """Torque (N m, paper body) that levels the body and keeps its heading:
    :func:`hold_torque` towards the yaw-only attitude with Q's heading."""
    return hold_torque(Q, omega, level_attitude(Q), inertia, k_R, k_w)


def hold_torque(Q, omega, Q_d, inertia, k_R, k_w) -> tuple:
    """Torque (N m, paper body) that brings the attitude Q to Q_d and the body rate to zero.

    Q~ = Q_d^-1 (.) Q as in (11), the shortest rotation taken (eta~ >= 0);
    tau = -k_R q~ - k_w omega + omega x J omega. Q, Q_d : (q, eta); omega : rad/s, paper body;
    inertia : (3,) kg m^2; k_R (N m), k_w (N m s) per body axis (:func:`level_gains`).
    """
    x, y, z, w = Q_d
    t1, t2, t3, te = multiply_scalar((-x, -y, -z, w), tuple(Q))
    if te < 0.0:
        t1, t2, t3 = -t1, -t2, -t3
    w1, w2, w3 = omega
    J1, J2, J3 = inertia
    gyro = (w2 * J3 * w3 - w3 * J2 * w2, w3 * J1 * w1 - w1 * J3 * w3, w1 * J2 * w2 - w2 * J1 * w1)
    return (
        -k_R[0] * t1 - k_w[0] * w1 + gyro[0],
        -k_R[1] * t2 - k_w[1] * w2 + gyro[1],
        -k_R[2] * t3 - k_w[2] * w3 + gyro[2],
    )


def land_thrust(hover: float, min_thrust: float, elapsed: float, duration: float) -> float:
    """LAND's thrust (N): a linear ramp from hover to min_thrust over duration (s)."""
    f = min(1.0, max(0.0, elapsed / duration))
    return hover + (min_thrust - hover) * f


class Watchdog:
    """When the realtime controller's watchdog fills in a command: one schedule for the node's
    timer and for the replay of a realtime bag.

    A command re-arms the watchdog only when fewer than ``MARGIN`` periods are left to its
    deadline, and then for ``HORIZON`` periods. Re-arming an rclpy timer wakes the executor's
    timer thread; with a pose every period this re-arms every fourth step instead of every step.
    So the first fill-in comes 1.5 to 5 periods after the last command. During an outage it
    ticks every period, and the next pose's command re-arms it for ``HORIZON`` periods.

    period : the control period (s). now : the caller's clock at creation (s).
    deadline : when it fires next (s, that clock). fast : ticking every period (an outage).
    """

    HORIZON = 5.0  # periods from a re-arm to the deadline
    MARGIN = 1.5  # periods: a command with less left than this re-arms

    def __init__(self, period: float, now: float):
        self.period = finite_positive('period', period, 'Watchdog')
        self.fast = False
        self.deadline = now + self.HORIZON * period
        self.rearm_at = self.deadline - self.MARGIN * period  # (s) a command from here re-arms

    def command(self, now: float) -> bool:
        """A command (of a pose) went out at ``now`` (s). True: re-arm the timer now, for
        ``HORIZON`` periods (and set its period back to that after an outage)."""
        if now < self.rearm_at:
            return False
        self.fast = False
        self.deadline = now + self.HORIZON * self.period
        self.rearm_at = self.deadline - self.MARGIN * self.period
        return True

    def fired(self, now: float) -> bool:
        """The timer fired at ``now`` (s) and filled in a command. True when that starts an
        outage: tick every period from now on."""
        start = not self.fast
        self.fast = True
        self.deadline = now + self.period
        self.rearm_at = -math.inf  # the next command re-arms
        return start
