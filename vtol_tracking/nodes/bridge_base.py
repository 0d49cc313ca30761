"""What px4_bridge and mavros_bridge share: a lifecycle node that turns the controller's commands
into an autopilot's setpoints, with a last safe setpoint on the way out.

Lifecycle (:class:`vtol_tracking.ros.runtime.ManagedNode`): configure (parameters, the actuator
model, interfaces) -> activate (setpoints flow: one per command, with the autopilot's proof of
life) -> deactivate (one last safe setpoint, then silence: the autopilot's offboard-loss
failsafe takes over after its timeout) -> cleanup. Measurements (px4_bridge: pose and imu from
PX4's odometry) flow whenever the node is configured; setpoints only while it is active. With
``autostart`` it configures and activates at start. SIGINT and SIGTERM send the last safe
setpoint too, then exit 0.

Every conversion is ROS-free (:mod:`vtol_tracking.core.setpoints`,
:class:`vtol_tracking.core.actuators.ActuatorModel`); the hot-path messages are read and written
as CDR bytes (:mod:`vtol_tracking.ros.px4_cdr`).
"""

from __future__ import annotations

import time

from ..core.actuators import ActuatorModel, motor_signal
from ..errors import ParameterError
from ..ros import params, status
from ..ros.runtime import ManagedNode


class Window:
    """Counts over one status period (wall clock)."""

    def __init__(self):
        self.reset()

    def reset(self):
        self.n = {}
        self.wall0 = time.monotonic()

    def add(self, key: str, k: int = 1) -> None:
        self.n[key] = self.n.get(key, 0) + k

    def rates(self) -> dict:
        wall = max(1e-9, time.monotonic() - self.wall0)
        return {f'{k}_rate_hz_wall': n / wall for k, n in self.n.items()}


class BridgeNode(ManagedNode):
    """Base of the bridges; subclasses set NODE_KIND and STATUS_TOPIC and implement
    ``make_interfaces()``, ``drop_interfaces()``, ``final_setpoint(thrust)`` and ``tasks()``."""

    NODE_KIND = ''
    STATUS_TOPIC = None

    def process_parameters(self) -> tuple:
        self.values = params.declare(self, self.NODE_KIND)
        return self.values['executor'], bool(self.values['autostart'])

    # --- lifecycle -----------------------------------------------------------------------------
    def configure(self) -> None:
        v = self.values
        self.raw = bool(v['raw_io'])
        self.world_frame, self.body_frame = v['world_frame'], v['body_frame']
        self.mass, self.gravity = float(v['vehicle.mass']), float(v['vehicle.gravity'])
        try:
            self.model = ActuatorModel(
                v['actuators.max_thrust'], v['actuators.max_torque'], v['actuators.thr_mdl_fac']
            )
        except ValueError as exc:
            name, _, msg = str(exc).partition(':')
            raise ParameterError(name, msg.strip()) from None
        self.hover = self.mass * self.gravity
        if self.hover > self.model.max_thrust:
            raise ParameterError(
                'actuators.max_thrust',
                f'{self.model.max_thrust:g} N is below the hover thrust vehicle.mass * '
                f'vehicle.gravity = {self.hover:g} N: the vehicle cannot fly',
            )
        self.final_hover = v['final_setpoint'] == 'hover'
        self.active = False
        self.counts = dict(commands=0, setpoints=0, clipped=0, rejected_nonfinite=0)
        self.win = Window()
        self.make_interfaces()
        ns = self.get_namespace().strip('/')
        self.status = status.StatusPublisher(
            self,
            self.STATUS_TOPIC,
            self._tasks,
            hardware_id=ns or 'vtol_tracking',
            status_period=float(v['status_period']),
            diagnostics_period=float(v['diagnostics_period']),
        )
        hover_rel = self.hover / self.model.max_thrust
        self.get_logger().info(
            f'configured: hover thrust {self.hover:.4g} N = {hover_rel:.3f} normalized (motor '
            f'signal {float(motor_signal(hover_rel, self.model.thr_mdl_fac)):.3f} with '
            f'THR_MDL_FAC {self.model.thr_mdl_fac:g}); ' + self.describe()
        )

    def activate(self) -> None:
        self.active = True
        self.get_logger().info('active: setpoints flow (the bridge never arms by itself)')

    def deactivate(self) -> None:
        self._last('deactivated')
        self.active = False

    def cleanup(self) -> None:
        self.active = False
        self.drop_interfaces()
        if getattr(self, 'status', None) is not None:
            self.status.destroy()
            self.status = None

    def finish(self) -> None:
        if getattr(self, 'active', False):
            self._last('shutting down')
            self.active = False

    def _last(self, why: str) -> None:
        T = min(self.hover, self.model.max_thrust) if self.final_hover else 0.0
        try:
            what = self.final_setpoint(T)
        except Exception as exc:  # noqa: BLE001 - best effort: the context may be going
            what = f'not sent ({exc})'
        self.get_logger().warning(
            f'{why}: last setpoint {what}; stream stopped - the autopilot falls back to its '
            'offboard-loss failsafe after its timeout (PX4: COM_OF_LOSS_T, then COM_OBL_RC_ACT)'
        )

    # --- time ----------------------------------------------------------------------------------
    def now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    # --- status --------------------------------------------------------------------------------
    def _tasks(self) -> list:
        if getattr(self, 'model', None) is None:
            return [status.Task('bridge', status.STALE, f'{self.lifecycle_state}: not configured')]
        tasks = self.tasks()
        self.win.reset()
        return tasks

    def base_values(self) -> dict:
        out = {'lifecycle': self.lifecycle_state, **self.counts, **self.win.rates()}
        out['hover_thrust_normalized'] = self.hover / self.model.max_thrust
        return out

    # subclasses
    def make_interfaces(self) -> None:
        raise NotImplementedError

    def drop_interfaces(self) -> None:
        pass

    def final_setpoint(self, thrust: float) -> str:
        raise NotImplementedError

    def describe(self) -> str:
        return ''

    def tasks(self) -> list:
        raise NotImplementedError
