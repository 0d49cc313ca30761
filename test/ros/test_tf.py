"""/tf from the vendored tf2_msgs: a TFMessage round-trips and crosses processes over DDS.

Each check runs in a subprocess started *without* the interfaces environment, as a node is:
:mod:`vtol_tracking.ros.tf` must make the cached tf2_msgs importable by itself.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from vtol_tracking import interfaces
from vtol_tracking.ros import tf, topics


@pytest.fixture(scope='module')
def tf2_msgs():
    if not tf.available():
        pytest.skip('tf2_msgs is not importable: `make interfaces` builds it (make test does)')
    return interfaces.origin('tf2_msgs')


def test_available_says_where_tf2_msgs_comes_from(tf2_msgs):
    assert tf2_msgs in ('system', 'cache')
    assert topics.TF.msgtype == 'tf2_msgs/msg/TFMessage' and topics.TF.name == '/tf'
    # tf2_ros' TransformBroadcaster: reliable, keep last 100, volatile
    assert topics.TF.qos == topics.Qos(reliable=True, depth=100, transient_local=False)


_ROUND_TRIP = textwrap.dedent(
    """
    import json
    from rclpy.serialization import deserialize_message, serialize_message
    from vtol_tracking.ros import tf
    m = tf.tf_message(12_345_678_901, 'world', 'base_link', (1.0, -2.0, 3.5),
                      (0.0, 0.0, 0.6, 0.8))
    raw = serialize_message(m)
    back = deserialize_message(raw, type(m))
    t = back.transforms[0]
    print(json.dumps({
        'cdr': raw.hex(),
        'back': [t.header.frame_id, t.child_frame_id, t.header.stamp.sec, t.header.stamp.nanosec,
                 t.transform.translation.x, t.transform.translation.y,
                 t.transform.translation.z, t.transform.rotation.z, t.transform.rotation.w],
    }))
    """
)


def test_a_tf_message_round_trips_and_an_independent_reader_decodes_it(tf2_msgs):
    p = subprocess.run(
        [sys.executable, '-c', _ROUND_TRIP], capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out['back'] == ['world', 'base_link', 12, 345_678_901, 1.0, -2.0, 3.5, 0.6, 0.8]
    # rosbags' Jazzy typestore (its own copy of TFMessage) reads rclpy's bytes
    rosbags = pytest.importorskip('rosbags.typesys')
    store = rosbags.get_typestore(rosbags.Stores.ROS2_JAZZY)
    msg = store.deserialize_cdr(bytes.fromhex(out['cdr']), 'tf2_msgs/msg/TFMessage')
    (t,) = msg.transforms
    assert (t.header.frame_id, t.child_frame_id) == ('world', 'base_link')
    assert (t.header.stamp.sec, t.header.stamp.nanosec) == (12, 345_678_901)
    r = t.transform.rotation
    assert (r.x, r.y, r.z, r.w) == (0.0, 0.0, 0.6, 0.8)


_TALK = textwrap.dedent(
    """
    import time
    import rclpy
    from vtol_tracking.ros import markers
    rclpy.init()
    node = rclpy.create_node('tf_talker')
    # the simulator's way: the scene publisher adds /tf where tf2_msgs is importable
    pub = markers.ScenePublisher(node, markers.SceneMarkers(parts=('body',)),
                                 tf_frames=('world', 'base_link'))
    assert pub.tf is not None
    deadline = time.monotonic() + 60.0
    k = 0
    while time.monotonic() < deadline:  # until the test stops us
        pub.publish(k * 40_000_000, position=(0.25 * k, -1.0, 2.0),
                    attitude=(0.0, 0.0, 0.0, 1.0))
        rclpy.spin_once(node, timeout_sec=0.05)
        k += 1
    """
)

_LISTEN = textwrap.dedent(
    """
    import json
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage
    rclpy.init()
    node = rclpy.create_node('tf_listener')
    got = []
    # what tf2_ros' TransformListener asks for: reliable, keep last 100
    node.create_subscription(TFMessage, '/tf', got.append,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    while rclpy.ok() and not got:
        rclpy.spin_once(node, timeout_sec=0.1)
    t = got[0].transforms[0]
    s = t.header.stamp.sec * 1_000_000_000 + t.header.stamp.nanosec
    print(json.dumps([t.header.frame_id, t.child_frame_id, s, t.transform.translation.x,
                      t.transform.translation.y, t.transform.translation.z]), flush=True)
    """
)


def test_a_subscriber_in_another_process_receives_the_transform(tf2_msgs, ros_env):
    listener = subprocess.Popen(
        [sys.executable, '-c', _LISTEN],
        env=interfaces.environment(ros_env) or ros_env,  # as a tf2 user's process would be
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    talker = subprocess.Popen(
        [sys.executable, '-c', _TALK],
        env=ros_env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        out, err = listener.communicate(timeout=90)
    finally:
        talker.kill()
        talker.wait(timeout=30)
        if listener.poll() is None:
            listener.kill()
            listener.wait(timeout=30)
    assert listener.returncode == 0, err
    frame, child, stamp, x, y, z = json.loads(out.splitlines()[-1])
    assert (frame, child) == ('world', 'base_link')
    k = stamp // 40_000_000
    assert stamp == k * 40_000_000 and (x, y, z) == (0.25 * k, -1.0, 2.0)
