"""An incompatible-QoS event on a controller input names the fix, in the log and the status.

The controller's reference/* subscriptions are reliable and transient local (the default
``reference_durability``): a plain volatile publisher, or a best-effort one, never matches them.
The test process is that third-party reference source.
"""

from __future__ import annotations

from vtol_tracking.launcher import node_command, start_node, stop_processes
from vtol_tracking.ros import topics

from .harness import CONFIG, Collector

VOLATILE_FIX = 'set reference_durability: volatile, or publish transient local'
RELIABLE_FIX = 'a best-effort publisher cannot serve a reliable subscription: publish reliable'


def test_incompatible_reference_publishers_are_reported_with_the_fix(
    ros_env, in_process_ros, tmp_path
):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    params = {'autostart': True, 'status_period': 0.1}
    cfg = CONFIG / 'mocap.yaml'  # reference_durability: transient_local
    procs = {
        'controller': start_node(
            'controller',
            node_command('controller', cfg, params=params, use_sim_time=False),
            ros_env,
            tmp_path,
        )
    }
    c = Collector(topics=('controller/status',))
    try:
        n = c.node
        assert c.spin_until(lambda: n.count_subscribers('reference/pose') >= 1, 30.0), procs[
            'controller'
        ].log_tail()
        # reliable but volatile (rclpy's default profile): durability is incompatible
        n.create_publisher(
            topics.REFERENCE_POSE.msg_class(), 'reference/pose', QoSProfile(depth=10)
        )
        # transient local but best effort: reliability is incompatible
        n.create_publisher(
            topics.REFERENCE_ACCEL.msg_class(),
            'reference/accel',
            QoSProfile(
                depth=10,
                reliability=ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
        )
        log = procs['controller'].log_text

        def reported() -> bool:
            text = log()
            return VOLATILE_FIX in text and RELIABLE_FIX in text

        assert c.spin_until(reported, 30.0), log()
        text = log()
        assert 'reference/pose: a publisher offers a QoS incompatible' in text, text
        assert 'policy DURABILITY' in text and 'policy RELIABILITY' in text, text
        assert 'reference/accel: a publisher offers a QoS incompatible' in text, text

        def in_status() -> bool:
            msgs = c.data[('', 'controller/status')]
            if not msgs:
                return False
            st = msgs[-1].status[0]
            return VOLATILE_FIX in st.message and RELIABLE_FIX in st.message

        assert c.spin_until(in_status, 30.0), c.data[('', 'controller/status')][-1:]
        values = c.status()
        assert values.get('qos_incompatible:reference/pose') == 'true', values
        assert values.get('qos_incompatible:reference/accel') == 'true', values
    finally:
        c.close()
        codes = stop_processes(procs)
    assert codes['controller'] == 0, procs['controller'].log_tail()
