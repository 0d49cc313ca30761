"""mavros_bridge: the controller -> MAVROS setpoint_raw/attitude (mavros_msgs/AttitudeTarget),
a lifecycle node.

* subscribes ``cmd/attitude_target`` (sensor_msgs/Imu from the controller with
  ``publish_attitude_target: true``: orientation = Q_d body FLU -> world ENU, angular_velocity
  = omega_d body FLU, linear_acceleration = (0, 0, T/m); one per pose, stamped with the pose
  stamp) and ``mavros.state`` (for its status);
* publishes, while active, one ``mavros.attitude_target`` per command, stamped with the same
  stamp: orientation = Q_d, body_rate = omega_d (``body_rates``: type_mask 0; else 7),
  thrust = T / actuators.max_thrust in [0, 1] (:func:`vtol_tracking.core.setpoints.
  attitude_target`; clipped values are counted). MAVROS converts orientation and rates to
  NED/FRD itself; its ``setpoint_raw`` plugin drops a frame with thrust unless its parameter
  ``thrust_scaling`` is set (set it to 1.0: the thrust is already normalized).
* The setpoint stream is PX4's proof of life over MAVLink (every SET_ATTITUDE_TARGET counts as
  an OffboardControlMode); deactivating sends a last safe setpoint (level at the last heading,
  ``final_setpoint`` thrust) and stops it. Arming and the mode are MAVROS's own services
  (``mavros/cmd/arming``, ``mavros/set_mode``): the bridge never arms.
"""

from __future__ import annotations

import sys

from ..core import setpoints as sp
from ..errors import InterfacesMissing
from ..ros import px4_cdr, status, topics
from ..ros.runtime import EXIT_BAD_PARAMETER, run
from .bridge_base import BridgeNode


def _mavros():
    from .. import interfaces

    return interfaces.import_msgs('mavros_msgs')


class MavrosBridgeNode(BridgeNode):
    NODE_NAME = 'mavros_bridge'
    NODE_KIND = 'mavros_bridge'
    STATUS_TOPIC = topics.MAVROS_BRIDGE_STATUS

    def make_interfaces(self) -> None:
        from sensor_msgs.msg import Imu

        v = self.values
        msgs = _mavros()
        self.body_rates = bool(v['body_rates'])
        self.packer = px4_cdr.AttitudeTargetPacker(self.body_frame)
        self._last_qd = None
        self.mavros_state = {}
        self.subs = [
            self.create_subscription(
                Imu,
                topics.ATTITUDE_TARGET.name,
                self._on_target,
                topics.ATTITUDE_TARGET.sub_qos.profile(),
                raw=True,
            ),
            self.create_subscription(
                msgs.State, v['mavros.state'], self._on_state, topics.MAVROS_STATE.qos.profile()
            ),
        ]
        self.p_target = self.create_publisher(
            msgs.AttitudeTarget,
            v['mavros.attitude_target'],
            topics.MAVROS_ATTITUDE_TARGET.qos.profile(),
        )

    def describe(self) -> str:
        return f'AttitudeTarget on {self.values["mavros.attitude_target"]}, body rates ' + (
            'used (type_mask 0)' if self.body_rates else 'ignored (type_mask 7)'
        )

    def drop_interfaces(self) -> None:
        for s in getattr(self, 'subs', ()):
            self.destroy_subscription(s)
        if getattr(self, 'p_target', None) is not None:
            self.destroy_publisher(self.p_target)
        self.subs, self.p_target = [], None

    def _on_state(self, msg) -> None:
        self.mavros_state = {
            'mavros_connected': bool(msg.connected),
            'mavros_armed': bool(msg.armed),
            'mavros_mode': msg.mode,
        }

    def _on_target(self, buf) -> None:
        if not self.active:
            return
        ns, q_d, w_d, a = px4_cdr.unpack_imu(buf)
        T = self.mass * a[2]  # linear_acceleration = (0, 0, T/m)
        if not sp.finite(*q_d, *w_d, T):
            self.counts['rejected_nonfinite'] += 1
            return
        mask, q, w, thrust, clipped = sp.attitude_target(q_d, w_d, T, self.model, self.body_rates)
        self.p_target.publish(self.packer.pack(ns, mask, q, w, thrust))
        self._last_qd = q_d
        self.counts['commands'] += 1
        self.counts['setpoints'] += 1
        self.win.add('commands')
        if clipped:
            self.counts['clipped'] += 1
            self.win.add('clipped')

    def final_setpoint(self, thrust: float) -> str:
        from rclpy.duration import Duration

        level = sp.hover_attitude(self._last_qd or (0.0, 0.0, 0.0, 1.0))
        mask, q, w, t, _ = sp.attitude_target(level, (0.0, 0.0, 0.0), thrust, self.model, True)
        self.p_target.publish(self.packer.pack(self.now_ns(), mask, q, w, t))
        try:
            self.p_target.wait_for_all_acked(Duration(nanoseconds=300_000_000))
        except Exception:  # noqa: BLE001 - best effort
            pass
        return f'level attitude, thrust {thrust:.4g} N ({t:.3f} normalized)'

    def tasks(self) -> list:
        vals = self.base_values()
        vals.update(self.mavros_state)
        level, msg = status.OK, 'streaming AttitudeTarget'
        if not self.active:
            level, msg = status.WARN, f'{self.lifecycle_state}: no setpoints'
        elif self.counts['commands'] == 0:
            level, msg = status.WARN, 'active, no command from the controller yet'
        elif self.mavros_state and self.mavros_state.get('mavros_mode') != 'OFFBOARD':
            level, msg = status.WARN, f'MAVROS reports mode {self.mavros_state["mavros_mode"]}'
        if self.win.n.get('clipped'):
            level = max(level, status.WARN)
            msg += f'; {self.win.n["clipped"]} thrust values clipped to [0, 1]'
        return [status.Task('bridge', level, msg, vals)]


def main(args=None) -> int:
    try:
        _mavros()
    except InterfacesMissing as exc:
        print(f'[mavros_bridge] error: {exc}', file=sys.stderr, flush=True)
        return EXIT_BAD_PARAMETER
    return run(MavrosBridgeNode, args)


if __name__ == '__main__':
    sys.exit(main())
