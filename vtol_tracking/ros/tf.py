"""TF without tf2_ros: the vehicle's world -> base_link transform on /tf, where tf2_msgs exists.

RViz places body-frame messages (imu, cmd/wrench in ``body_frame``) with TF. tf2_msgs has no
PyPI wheel, but it builds with colcon from the rosidl / ament_cmake wheels:
:mod:`vtol_tracking.interfaces` vendors its TFMessage.msg and builds it once into a cache
(``make interfaces``); a ROS 2 install's own tf2_msgs wins when present. :func:`available`
says whether either is importable, so a node publishes /tf where it can and skips it cleanly
where it cannot; the markers (:mod:`vtol_tracking.ros.markers`) need no TF.

/tf has the QoS of tf2_ros' TransformBroadcaster (reliable, keep last 100, volatile):
:data:`vtol_tracking.ros.topics.TF`. Transforms are REP-103: ``parent`` = the world frame
(ENU-like), ``child`` = the body frame (FLU), rotation (x, y, z, w) body -> world, which is
the pose of the body in the world, as geometry_msgs/TransformStamped expects.

No rclpy import at module level.
"""

from __future__ import annotations

from .. import interfaces
from . import topics

PACKAGE = 'tf2_msgs'


def available() -> bool:
    """True if tf2_msgs.msg can be imported (a ROS 2 install or the built interfaces cache)."""
    return interfaces.available(PACKAGE)


def msgs():
    """The tf2_msgs.msg module (InterfacesMissing, with what to do, when there is none)."""
    return interfaces.import_msgs(PACKAGE)


def _fill(tf, stamp_ns: int, position, quaternion) -> None:
    tf.header.stamp.sec, tf.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    t, r = tf.transform.translation, tf.transform.rotation
    t.x, t.y, t.z = (float(c) for c in position)
    r.x, r.y, r.z, r.w = (float(c) for c in quaternion)


def tf_message(stamp_ns: int, parent: str, child: str, position, quaternion):
    """A tf2_msgs/TFMessage with one transform ``parent`` -> ``child``.

    stamp_ns : stamp (ns); position : the child's origin in ``parent`` (m);
    quaternion : (x, y, z, w) child -> parent (the child's attitude in ``parent``).
    """
    from geometry_msgs.msg import TransformStamped

    tf = TransformStamped(child_frame_id=child)
    tf.header.frame_id = parent
    _fill(tf, stamp_ns, position, quaternion)
    return msgs().TFMessage(transforms=[tf])


class TransformPublisher:
    """Publishes ``parent`` -> ``child`` on /tf (as tf2_ros' TransformBroadcaster would).

    node : the rclpy node; parent, child : frame ids (e.g. world_frame, body_frame). The
    message is built once; :meth:`publish` fills in stamp and pose.
    """

    def __init__(self, node, parent: str, child: str, topic: topics.Topic = topics.TF):
        self.node = node
        self.msg = tf_message(0, parent, child, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        self.publisher = node.create_publisher(type(self.msg), topic.name, topic.qos.profile())

    def publish(self, stamp_ns: int, position, quaternion) -> None:
        """Send the transform at ``stamp_ns`` (ns): child origin ``position`` (m) and attitude
        ``quaternion`` (x, y, z, w), both in the parent frame."""
        _fill(self.msg.transforms[0], stamp_ns, position, quaternion)
        self.publisher.publish(self.msg)

    def destroy(self) -> None:
        self.node.destroy_publisher(self.publisher)
