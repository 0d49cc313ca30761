"""The controller node's sensor subscriptions, built in this process: realtime keeps the newest
pose and imu sample only (a controller that falls behind answers the latest pose), lockstep the
topic's depth (nothing may be shed); both best effort, so reliable and best-effort drivers
match."""

from __future__ import annotations

import pytest

from .harness import CONFIG


@pytest.mark.parametrize(
    'config,mode,depth',
    [('mocap.yaml', 'realtime', 1), ('paper.yaml', 'lockstep', 5), ('paper.yaml', 'realtime', 1)],
)
def test_sensor_inputs_keep_the_newest_sample_in_realtime_only(
    config, mode, depth, in_process_ros
):
    import rclpy
    from rclpy.qos import ReliabilityPolicy

    from vtol_tracking.nodes.controller import ControllerNode

    rclpy.init(
        args=[
            '--ros-args',
            '--params-file',
            str(CONFIG / config),
            '-p',
            'autostart:=true',
            '-p',
            f'mode:={mode}',
        ]
    )
    try:
        node = ControllerNode()
        try:
            node.start()
            subs = {i.topic.name: i.sub.qos_profile for i in node.inputs}
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()
    for name in ('pose', 'imu'):
        assert subs[name].depth == depth, (name, subs[name])
        assert subs[name].reliability == ReliabilityPolicy.BEST_EFFORT
    # the reference stream is never shed: reliable, deep
    assert subs['reference/pose'].depth == 1000
    assert subs['reference/pose'].reliability == ReliabilityPolicy.RELIABLE
