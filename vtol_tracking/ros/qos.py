"""QoS profiles of every topic the nodes use (one place, so publishers and subscribers agree).

Compatibility rules that matter here (DDS request/offer):

* A BEST_EFFORT subscription matches both BEST_EFFORT and RELIABLE publishers, so inputs that
  may come from a sensor driver or a motion-capture bridge (``pose``, ``imu``) are subscribed
  best effort (:data:`SENSOR_IN`, like ``rclpy.qos.qos_profile_sensor_data``).
* A TRANSIENT_LOCAL subscription needs a TRANSIENT_LOCAL publisher. The references are
  published transient local (:data:`REFERENCE`) so a controller that joins late still gets the
  last samples; volatile subscribers match them too.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: pose / imu subscriptions: best effort matches best-effort and reliable publishers.
SENSOR_IN = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

#: Publisher history of the streams (2 s at 500 Hz). A reliable sample lost on the way (a
#: starved reader's full shared-memory port) is resent when the writer's next heartbeat brings
#: the reader's NACK: every 100 ms with config/fastdds_profile.xml, which the launcher and
#: sim.launch.py use; with Fast DDS's default 3 s a 500 Hz stream can lose it from this history.
#: Deeper costs speed: 2500 made lockstep 10 % slower.
STREAM_DEPTH = 1000

#: pose / imu publishers of the simulator: reliable, STREAM_DEPTH deep.
SENSOR_OUT = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: reference/{pose,twist,accel,jerk,snap}: reliable, STREAM_DEPTH deep, transient local.
REFERENCE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: The same, volatile: for a controller listening to a volatile third-party reference source.
REFERENCE_VOLATILE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: reference/path: the whole trajectory, latched.
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: cmd/wrench, controller/*, ground_truth/odom, status: reliable, STREAM_DEPTH deep.
RELIABLE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: /clock as published by the simulator (rclpy's TimeSource subscribes best effort, depth 1,
#: which matches; the trajectory generator subscribes reliable so it never misses a tick).
CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def describe(qos: QoSProfile) -> str:
    """'reliable, depth 10, transient local' - for the README topic table and status."""
    rel = 'reliable' if qos.reliability == ReliabilityPolicy.RELIABLE else 'best effort'
    dur = 'transient local' if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else 'volatile'
    return f'{rel}, depth {qos.depth}, {dur}'
