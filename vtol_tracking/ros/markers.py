"""The scene of a run as visualization_msgs/MarkerArray, for RViz and Foxglove (no TF needed).

:class:`SceneMarkers` builds every marker once and then only moves them: each :meth:`update`
writes the new poses into the pre-built messages and returns the one MarkerArray holding the
markers that changed. Every marker is in the world frame (``world_frame``, REP-103: ENU-like,
z up), so RViz and Foxglove draw the scene without any transform. Namespaces and ids are
fixed; the first array starts with a DELETEALL (no stale markers from an earlier run).

Parts (``parts``), namespace: what it draws (what :meth:`update` needs):

* ``body``, ``vehicle``: the X quadrotor of :mod:`vtol_tracking.core.shape` (position, attitude);
* ``thrust``, ``thrust``: an arrow along body +z, ``thrust_length * T / (m g)`` long (position,
  attitude, thrust);
* ``trail``, ``trail``: the path flown, the last ``trail_length`` positions at least
  ``trail_spacing`` apart (position), as LINE_STRIPs of :data:`TRAIL_CHUNK` segments: only the
  newest strip is re-sent, and the oldest is reused when the trail is full;
* ``path``, ``reference_path``: the reference path, a LINE_STRIP (:meth:`set_path`), sent with
  the first array after it is set and again every ``path_every`` arrays for viewers that join
  late;
* ``p_d``, ``p_d``: a sphere at the reference position now (p_d);
* ``ghost``, ``q_d_ghost``: the vehicle again, translucent, at the vehicle's position with the
  desired attitude Q_d (position, Q_d): the gap between the two bodies is the attitude error;
* ``error``, ``position_error``: a line from p_d to the vehicle, e = p - p_d (position, p_d);
* ``label``, ``label``: a text above the vehicle (position, text).

:data:`SIMULATOR_PARTS` is what the simulator knows (its state, the wrench it applies, the
reference path); :data:`CONTROLLER_PARTS` what only the controller knows (p_d, Q_d). Colours
follow the paper's Fig. 6: vehicle blue, reference red.

No rclpy import at module level (the message classes are imported when a scene is built).
"""

from __future__ import annotations

import math

from ..core import shape as shape_mod
from ..core.gains import GRAVITY
from . import topics

SIMULATOR_PARTS = ('body', 'thrust', 'trail', 'path')
CONTROLLER_PARTS = ('ghost', 'p_d', 'error', 'label')
PARTS = SIMULATOR_PARTS + CONTROLLER_PARTS

#: namespace of each part
NAMESPACES = {
    'body': 'vehicle',
    'thrust': 'thrust',
    'trail': 'trail',
    'path': 'reference_path',
    'p_d': 'p_d',
    'ghost': 'q_d_ghost',
    'error': 'position_error',
    'label': 'label',
}

#: RGBA colours (0..1), shared with the matplotlib renderer (vtol_tracking.bag.scene)
COLORS = shape_mod.COLORS

# visualization_msgs/Marker constants (stable since ROS 1)
ARROW, CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST, TEXT_VIEW_FACING = 0, 1, 2, 3, 4, 5, 9
ADD, DELETEALL = 0, 3
#: segments per trail LINE_STRIP (the cost of an update does not grow with the trail)
TRAIL_CHUNK = 25
_KIND = {'cube': CUBE, 'cylinder': CYLINDER}


class SceneMarkers:
    """The MarkerArray of a run's scene, pre-built, updated in place (see the module).

    frame_id : world frame of every marker (REP-103); parts : which parts to draw (see
    :data:`PARTS`); shape : :class:`~vtol_tracking.core.shape.VehicleShape`; mass (kg) and
    gravity (m/s^2) scale the thrust arrow (T = m g gives ``shape.thrust_length``);
    trail_length : points kept in the trail; trail_spacing : least distance between trail
    points (m); path_every : re-send the reference path every this many arrays.
    """

    def __init__(
        self,
        frame_id: str = 'world',
        parts=SIMULATOR_PARTS,
        shape: shape_mod.VehicleShape = shape_mod.VehicleShape(),
        mass: float = 3.0,
        gravity: float = GRAVITY,
        trail_length: int = 2000,
        trail_spacing: float = 0.05,
        path_every: int = 50,
    ):
        from geometry_msgs.msg import Point
        from visualization_msgs.msg import Marker, MarkerArray

        unknown = [p for p in parts if p not in PARTS]
        if unknown:
            raise ValueError(f'SceneMarkers.parts: unknown {unknown}; known: {PARTS}')
        if not (mass > 0 and gravity > 0):
            raise ValueError(f'SceneMarkers: mass and gravity must be > 0, got {mass}, {gravity}')
        if not (isinstance(trail_length, int) and trail_length >= 2):
            raise ValueError(f'SceneMarkers.trail_length: must be an int >= 2, got {trail_length}')
        if not (isinstance(path_every, int) and path_every >= 1):
            raise ValueError(f'SceneMarkers.path_every: must be an int >= 1, got {path_every}')
        self._Point = Point
        self.frame_id = frame_id
        self.parts = tuple(parts)
        self.shape = shape
        self.mass, self.gravity = float(mass), float(gravity)
        self.body_parts = shape_mod.parts(shape)
        self.trail_spacing = float(trail_spacing)
        self.path_every = path_every
        self.array = MarkerArray()
        self._n = 0  # arrays returned so far
        self._path_sent_at = None  # array index of the last path sent
        self._path_set = False

        def new(part: str, i: int, typ: int, color, scale=(1.0, 1.0, 1.0)) -> Marker:
            m = Marker()
            m.header.frame_id = frame_id
            m.ns = NAMESPACES[part]
            m.id = i
            m.type = typ
            m.action = ADD
            m.pose.orientation.w = 1.0
            m.scale.x, m.scale.y, m.scale.z = (float(s) for s in scale)
            m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in color)
            return m

        self.m_body = [
            new('body', i, _KIND[p.kind], shape_mod.part_color(p), p.size)
            for i, p in enumerate(self.body_parts)
        ]
        self.m_ghost = [
            new('ghost', i, _KIND[p.kind], COLORS['ghost'], p.size)
            for i, p in enumerate(self.body_parts)
        ]
        w = shape.length(shape.arm_width)
        self.m_thrust = new('thrust', 0, ARROW, COLORS['thrust'], (1e-3, 1.5 * w, 1.5 * w))
        n_chunks = -(-trail_length // TRAIL_CHUNK)
        self.m_trail = [
            new('trail', i, LINE_STRIP, COLORS['trail'], (0.5 * w, 1.0, 1.0))
            for i in range(n_chunks)
        ]
        self._chunk = 0  # the strip being extended
        self._last_trail = None  # the last trail point (m)
        self.m_path = new('path', 0, LINE_STRIP, COLORS['path'], (0.5 * w, 1.0, 1.0))
        d = shape.length(2.0 * shape.hub_size)
        self.m_p_d = new('p_d', 0, SPHERE, COLORS['p_d'], (d, d, d))
        self.m_error = new('error', 0, LINE_LIST, COLORS['error'], (0.5 * w, 1.0, 1.0))
        self.m_error.points = [Point(), Point()]
        self.m_label = new(
            'label', 0, TEXT_VIEW_FACING, COLORS['label'], (1.0, 1.0, shape.length(0.15))
        )
        self._delete_all = Marker(action=DELETEALL)
        self._delete_all.header.frame_id = frame_id
        self._resend_trail = False

    # --- inputs ------------------------------------------------------------------------------
    def set_path(self, points) -> None:
        """The reference path: (N, 3) world positions (m), N >= 2. Sent with the next array."""
        pts = [tuple(float(c) for c in p) for p in points]
        if len(pts) < 2 or any(len(p) != 3 for p in pts):
            raise ValueError('SceneMarkers.set_path: needs (N, 3) points with N >= 2')
        self.m_path.points = [self._Point(x=x, y=y, z=z) for x, y, z in pts]
        self._path_set = True
        self._path_sent_at = None

    def set_path_from_message(self, msg) -> None:
        """The reference path from a nav_msgs/Path (its poses' positions); a path of fewer than
        two poses (a hover) draws no line."""
        pts = [(q.pose.position.x, q.pose.position.y, q.pose.position.z) for q in msg.poses]
        if len(pts) >= 2:
            self.set_path(pts)

    def restart(self) -> None:
        """The next array is a whole scene again, for a viewer that missed the ones before it:
        a DELETEALL, then every part with its inputs, the path and every trail strip."""
        self._n = 0
        self._path_sent_at = None
        self._resend_trail = True

    # --- the array ---------------------------------------------------------------------------
    def update(
        self,
        stamp_ns: int,
        position=None,
        attitude=None,
        thrust: float | None = None,
        p_d=None,
        Q_d=None,
        text: str | None = None,
    ):
        """The MarkerArray for ``stamp_ns`` (ns): the parts whose inputs are given, moved.

        position : vehicle position, world (m); attitude : (x, y, z, w) body -> world;
        thrust : T (N) along body +z; p_d : reference position, world (m); Q_d : desired
        attitude (x, y, z, w) body -> world; text : the label. Parts without their inputs are
        left where they are (markers last until replaced). Returns the same MarkerArray object
        each call (publish it before the next call).
        """
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        out = []
        if self._n == 0:
            out.append(self._delete_all)
        want = self.parts
        has_pose = position is not None and attitude is not None
        if has_pose:
            position = tuple(float(c) for c in position)
            attitude = tuple(float(c) for c in attitude)
        if 'body' in want and has_pose:
            self._place_body(self.m_body, position, attitude, out)
        if 'ghost' in want and position is not None and Q_d is not None:
            self._place_body(
                self.m_ghost, tuple(float(c) for c in position), tuple(float(c) for c in Q_d), out
            )
        if 'thrust' in want and has_pose and thrust is not None:
            m = self.m_thrust
            n = shape_mod.thrust_length(float(thrust), self.mass, self.gravity, self.shape)
            m.scale.x = max(abs(n), 1e-3)  # RViz rejects a zero scale
            rot = (
                shape_mod.ARROW_TO_BODY_Z if n >= 0 else (0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5))
            )
            p, q = shape_mod.place(position, attitude, (0.0, 0.0, 0.0), rot)
            self._set_pose(m, p, q)
            out.append(m)
        if 'trail' in want and position is not None:
            self._extend_trail(tuple(float(c) for c in position), out)
        if self._resend_trail:
            self._resend_trail = False
            if 'trail' in want:
                out.extend(m for m in self.m_trail if len(m.points) >= 2 and m not in out)
        if 'path' in want and self._path_set:
            if self._path_sent_at is None or self._n - self._path_sent_at >= self.path_every:
                self._path_sent_at = self._n
                out.append(self.m_path)
        if 'p_d' in want and p_d is not None:
            self._set_pose(self.m_p_d, tuple(float(c) for c in p_d), (0.0, 0.0, 0.0, 1.0))
            out.append(self.m_p_d)
        if 'error' in want and position is not None and p_d is not None:
            a, b = self.m_error.points
            a.x, a.y, a.z = (float(c) for c in p_d)
            b.x, b.y, b.z = (float(c) for c in position)
            out.append(self.m_error)
        if 'label' in want and position is not None and text is not None:
            m = self.m_label
            x, y, z = (float(c) for c in position)
            self._set_pose(m, (x, y, z + self.shape.length(0.45)), (0.0, 0.0, 0.0, 1.0))
            m.text = text
            out.append(m)
        for m in out:
            m.header.stamp.sec = sec
            m.header.stamp.nanosec = nsec
        self._n += 1
        self.array.markers = out
        return self.array

    def record(self, position=None) -> None:
        """What :meth:`update` keeps of an array nobody receives: the trail point at
        ``position`` (world, m). The other parts are placed anew by the next update."""
        if 'trail' in self.parts and position is not None:
            self._extend_trail(tuple(float(c) for c in position), [])

    def delete_all(self):
        """A MarkerArray that removes every marker of this topic from the viewers."""
        from visualization_msgs.msg import MarkerArray

        return MarkerArray(markers=[self._delete_all])

    # --- helpers -----------------------------------------------------------------------------
    @staticmethod
    def _set_pose(m, p, q) -> None:
        pos, o = m.pose.position, m.pose.orientation
        pos.x, pos.y, pos.z = p
        o.x, o.y, o.z, o.w = q

    def _extend_trail(self, p, out) -> None:
        last = self._last_trail
        if last is not None and math.dist(last, p) < self.trail_spacing:
            return
        self._last_trail = p
        m = self.m_trail[self._chunk]
        if len(m.points) > TRAIL_CHUNK:  # full: continue in the next (oldest) strip
            self._chunk = (self._chunk + 1) % len(self.m_trail)
            prev = m.points[-1]
            m = self.m_trail[self._chunk]
            m.points = [self._Point(x=prev.x, y=prev.y, z=prev.z)]
        m.points.append(self._Point(x=p[0], y=p[1], z=p[2]))
        if len(m.points) >= 2:
            out.append(m)

    def _place_body(self, markers, position, attitude, out) -> None:
        for m, part in zip(markers, self.body_parts):
            p, q = shape_mod.place(position, attitude, part.offset, part.rotation)
            self._set_pose(m, p, q)
            out.append(m)


class ScenePublisher:
    """Publishes a :class:`SceneMarkers` on its topic at ``rate`` Hz of the caller's stamps,
    and, with ``tf_frames=(parent, child)``, the vehicle's pose on /tf where tf2_msgs is
    importable (:mod:`vtol_tracking.ros.tf`; skipped, with one log line, where it is not).

    node : the rclpy node; scene : the SceneMarkers; topic : its
    :class:`~vtol_tracking.ros.topics.Topic` (:data:`~vtol_tracking.ros.topics.MARKERS` or
    :data:`~vtol_tracking.ros.topics.CONTROLLER_MARKERS`); rate : Hz of the stamps passed to
    :meth:`due` (sim time in a simulation), > 0; reference_path : also subscribe to
    ``reference/path`` (latched) and draw it.
    """

    def __init__(
        self,
        node,
        scene: SceneMarkers,
        topic: topics.Topic = topics.MARKERS,
        rate: float = 25.0,
        tf_frames: tuple | None = None,
        reference_path: bool = False,
    ):
        from visualization_msgs.msg import MarkerArray

        if not (rate > 0 and math.isfinite(rate)):
            raise ValueError(f'ScenePublisher.rate: must be > 0 Hz, got {rate}')
        self.node = node
        self.scene = scene
        from .convert import Grid

        self.rate = float(rate)
        self.grid = Grid(self.rate)
        self.publisher = node.create_publisher(MarkerArray, topic.name, topic.qos.profile())
        self._unsent = False  # an array went unsent (no subscriber) since the last one sent
        self.tf = None
        if tf_frames is not None:
            from . import tf

            if tf.available():
                self.tf = tf.TransformPublisher(node, *tf_frames)
            else:
                node.get_logger().info(
                    'tf2_msgs is not importable: no /tf (markers and poses need none); '
                    '`make interfaces` builds it'
                )
        self.s_path = None
        if reference_path:
            from nav_msgs.msg import Path

            t = topics.REFERENCE_PATH
            self.s_path = node.create_subscription(
                Path, t.name, scene.set_path_from_message, t.sub_qos.profile()
            )

    def due(self, stamp_ns: int) -> bool:
        """True once per grid point k / rate (exact ns): at the first stamp at or after it."""
        return self.grid.due(stamp_ns)

    def publish(self, stamp_ns: int, **inputs) -> None:
        """Publish the scene for ``stamp_ns`` (inputs as :meth:`SceneMarkers.update`) and, with
        TF on, the transform parent -> child at ``position`` / ``attitude``.

        With no subscriber on the topic only the trail grows (:meth:`SceneMarkers.record`):
        building a MarkerArray costs about 80 us of CPU and sending it 0.7 ms on a slow core, on
        a vehicle that nobody watches. The first array a new viewer gets is the whole scene
        (:meth:`SceneMarkers.restart`).
        """
        viewers = self.publisher.get_subscription_count() > 0
        if viewers and self._unsent:
            self.scene.restart()
            self._unsent = False
        if viewers:
            self.publisher.publish(self.scene.update(stamp_ns, **inputs))
        else:
            self.scene.record(inputs.get('position'))
            self._unsent = True
        pos, att = inputs.get('position'), inputs.get('attitude')
        if self.tf is not None and pos is not None and att is not None:
            self.tf.publish(stamp_ns, pos, att)

    def destroy(self) -> None:
        if self.tf is not None:
            self.tf.destroy()
        if self.s_path is not None:
            self.node.destroy_subscription(self.s_path)
        self.node.destroy_publisher(self.publisher)
