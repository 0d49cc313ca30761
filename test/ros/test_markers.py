"""The scene's MarkerArray: what RViz and Foxglove will draw, checked field by field."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip('visualization_msgs.msg')
Rotation = pytest.importorskip('scipy.spatial.transform').Rotation

from vtol_tracking.core.shape import VehicleShape  # noqa: E402
from vtol_tracking.ros import markers, topics  # noqa: E402

M, G = 3.0, 9.8
Q_ROLL = (math.sin(math.pi / 8), 0.0, 0.0, math.cos(math.pi / 8))  # 45 deg about world x


def _key(m):
    return (m.ns, m.id)


def _pos(m):
    return np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z])


def _rot(m):
    o = m.pose.orientation
    return Rotation.from_quat([o.x, o.y, o.z, o.w])


def test_the_first_array_clears_the_viewer_and_later_ones_do_not():
    s = markers.SceneMarkers(parts=markers.PARTS, mass=M, gravity=G)
    first = s.update(0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), M * G, (1.0, 0.0, 1.0))
    head = first.markers[0]
    assert head.action == 3 and head.ns == '' and head.header.frame_id == 'world'
    assert all(m.action == 0 for m in first.markers[1:])
    second = s.update(1, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), M * G, (1.0, 0.0, 1.0))
    assert all(m.action == 0 for m in second.markers)


def test_namespaces_and_ids_are_stable_and_unique():
    s = markers.SceneMarkers(parts=markers.PARTS)
    kw = dict(thrust=30.0, p_d=(0.0, 0.0, 0.0), Q_d=(0.0, 0.0, 0.0, 1.0), text='t = 0 s')
    keys = []
    for k in range(3):
        arr = s.update(k * 40_000_000, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), **kw)
        ks = [_key(m) for m in arr.markers if m.action == 0]
        assert len(ks) == len(set(ks))
        keys.append(ks)
    assert keys[1] == keys[2]
    assert {ns for ns, _ in keys[1]} == {
        'vehicle',
        'thrust',
        'q_d_ghost',
        'p_d',
        'position_error',
        'label',
    }
    assert [i for ns, i in keys[1] if ns == 'vehicle'] == list(range(7))


def test_the_body_is_where_scipy_puts_it_and_every_marker_is_in_the_world_frame():
    shp = VehicleShape(scale=2.0)
    s = markers.SceneMarkers(frame_id='map', parts=('body',), shape=shp)
    p = np.array([3.0, -4.0, 5.0])
    arr = s.update(7_500_000_000, p, Q_ROLL)
    body = [m for m in arr.markers if m.ns == 'vehicle']
    assert [m.type for m in body] == [1, 1, 1, 3, 3, 3, 3]  # hub, 2 bars, 4 rotor cylinders
    r = Rotation.from_quat(Q_ROLL)
    c = 0.5 / math.sqrt(2.0)  # arm 0.25 m x 2 at 45 deg
    fl = body[3]
    assert _pos(fl)[:3] - p == pytest.approx(r.apply([c, c, fl_offset_z(shp)]), abs=1e-12)
    # the rotor disc's axis is body z
    assert _rot(fl).apply([0.0, 0.0, 1.0]) == pytest.approx(r.apply([0, 0, 1]), abs=1e-12)
    assert (fl.scale.x, fl.scale.y) == pytest.approx((0.4, 0.4))
    for m in arr.markers:
        assert m.header.frame_id == 'map'
        assert (m.header.stamp.sec, m.header.stamp.nanosec) in ((7, 500_000_000), (0, 0))
        q = m.pose.orientation
        assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, rel_tol=1e-12)


def fl_offset_z(shp: VehicleShape) -> float:
    return 0.5 * (shp.arm_width + shp.rotor_height) * shp.scale


def test_the_thrust_arrow_points_along_body_z_and_scales_with_t_over_mg():
    s = markers.SceneMarkers(parts=('thrust',), mass=M, gravity=G)
    for T, length in ((M * G, 0.5), (2.0 * M * G, 1.0), (0.0, 1e-3)):
        (m,) = [x for x in s.update(0, (1.0, 2.0, 3.0), Q_ROLL, T).markers if x.action == 0]
        assert m.type == 0 and m.ns == 'thrust'
        assert m.scale.x == pytest.approx(length)
        assert _pos(m) == pytest.approx([1.0, 2.0, 3.0])
        assert _rot(m).apply([1.0, 0.0, 0.0]) == pytest.approx(
            Rotation.from_quat(Q_ROLL).apply([0.0, 0.0, 1.0]), abs=1e-12
        )


def test_the_ghost_shows_q_d_at_the_vehicle_and_the_error_line_joins_p_d_to_p():
    s = markers.SceneMarkers(parts=markers.CONTROLLER_PARTS)
    p, p_d = (1.0, 1.0, 1.0), (0.0, 2.0, -1.0)
    arr = s.update(0, p, None, None, p_d, Q_ROLL, '|e| = 2.45 m')
    by = {}
    for m in arr.markers:
        by.setdefault(m.ns, []).append(m)
    assert set(by) == {'', 'q_d_ghost', 'p_d', 'position_error', 'label'}
    hub = by['q_d_ghost'][0]
    assert _pos(hub) == pytest.approx(p) and hub.color.a < 0.5
    assert _rot(hub).as_quat() == pytest.approx(np.array(Q_ROLL), abs=1e-12)
    assert _pos(by['p_d'][0]) == pytest.approx(p_d)
    line = by['position_error'][0]
    assert line.type == 5
    assert [(q.x, q.y, q.z) for q in line.points] == [p_d, p]
    assert by['label'][0].text == '|e| = 2.45 m' and _pos(by['label'][0])[2] > p[2]


def test_parts_without_their_inputs_stay_out_of_the_array():
    s = markers.SceneMarkers(parts=markers.PARTS)
    s.update(0)  # only the DELETEALL
    arr = s.update(1, p_d=(0.0, 0.0, 0.0))
    assert [m.ns for m in arr.markers] == ['p_d']
    arr = s.update(2, position=(0.0, 0.0, 0.0))  # no attitude: no body, no thrust, no ghost
    assert {m.ns for m in arr.markers} <= {'trail'}


def test_the_path_is_sent_first_then_every_path_every_arrays():
    s = markers.SceneMarkers(parts=('path',), path_every=4)
    s.update(0)
    pts = [(math.cos(a), math.sin(a), -a) for a in np.linspace(0.0, 6.0, 50)]
    s.set_path(pts)
    sent = [k for k in range(1, 12) if any(m.ns == 'reference_path' for m in s.update(k).markers)]
    assert sent == [1, 5, 9]
    m = s.m_path
    assert m.type == 4 and m.ns == 'reference_path'
    assert np.array([(q.x, q.y, q.z) for q in m.points]) == pytest.approx(np.array(pts))
    with pytest.raises(ValueError, match='N >= 2'):
        s.set_path([(0.0, 0.0, 0.0)])


def test_the_trail_is_a_bounded_chain_of_strips_only_the_newest_resent():
    s = markers.SceneMarkers(parts=('trail',), trail_length=60, trail_spacing=0.1)
    chunk = markers.TRAIL_CHUNK
    n_strips = math.ceil(60 / chunk)
    sent = []
    for k in range(400):
        x = 0.05 * k  # every other call moves far enough
        arr = s.update(k, position=(x, 0.0, 0.0))
        trail = [m for m in arr.markers if m.ns == 'trail']
        assert len(trail) <= 1
        if trail:
            sent.append((trail[0].id, len(trail[0].points)))
    ids = [i for i, _ in sent]
    assert set(ids) == set(range(n_strips))  # the ids wrap around: the oldest strip is reused
    assert max(n for _, n in sent) == chunk + 1
    # consecutive strips share their joint point
    strips = s.m_trail
    for a, b in zip(strips, strips[1:]):
        if len(a.points) == chunk + 1 and b.points and b.points[0].x > a.points[0].x:
            assert (b.points[0].x, b.points[0].y) == (a.points[-1].x, a.points[-1].y)
    xs = [q.x for q in strips[ids[-1]].points]
    assert np.all(np.diff(xs) >= 0.1 - 1e-12)


def test_an_array_round_trips_through_rclpy_serialization():
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    s = markers.SceneMarkers(parts=markers.PARTS)
    s.set_path([(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)])
    arr = s.update(123, (0.0, 0.0, 1.0), Q_ROLL, 30.0, (0.5, 0.0, 1.0), Q_ROLL, 'x')
    raw = serialize_message(arr)
    back = deserialize_message(raw, MarkerArray)
    # colours are float32 on the wire: after one trip the message is stable (compare messages,
    # not bytes: rclpy's serializer leaves CDR padding bytes uninitialized)
    assert deserialize_message(serialize_message(back), MarkerArray) == back
    assert [_key(m) for m in back.markers] == [_key(m) for m in arr.markers]
    for a, b in zip(back.markers, arr.markers):
        assert (a.type, a.action, a.header.frame_id, a.text) == (
            b.type,
            b.action,
            b.header.frame_id,
            b.text,
        )
        assert _pos(a) == pytest.approx(_pos(b)) and a.color.a == pytest.approx(b.color.a)
        assert [(q.x, q.y, q.z) for q in a.points] == [(q.x, q.y, q.z) for q in b.points]


def test_a_restart_sends_the_whole_scene_again_after_a_clear():
    s = markers.SceneMarkers(parts=markers.PARTS, trail_length=100, trail_spacing=0.1)
    s.set_path([(0.0, 0.0, 0.0), (5.0, 0.0, 0.0)])
    kw = dict(attitude=(0.0, 0.0, 0.0, 1.0), thrust=30.0, p_d=(0.0, 0.0, 0.0))
    kw.update(Q_d=(0.0, 0.0, 0.0, 1.0), text='x')
    for k in range(120):
        s.update(k, position=(0.2 * k, 0.0, 0.0), **kw)
    strips = [m for m in s.m_trail if len(m.points) >= 2]
    assert len(strips) >= 3  # the trail spans several strips
    usual = s.update(120, position=(24.0, 0.0, 0.0), **kw).markers
    assert usual[0].action == 0 and sum(m.ns == 'trail' for m in usual) == 1
    assert not any(m.ns == 'reference_path' for m in usual)
    s.restart()
    whole = s.update(121, position=(24.2, 0.0, 0.0), **kw).markers
    assert whole[0].action == 3  # DELETEALL first
    keys = [_key(m) for m in whole[1:]]
    assert len(keys) == len(set(keys))
    assert {m.ns for m in whole[1:]} == set(markers.NAMESPACES.values())
    assert {m.id for m in whole if m.ns == 'trail'} == {m.id for m in strips}
    after = s.update(122, position=(24.4, 0.0, 0.0), **kw).markers
    assert after[0].action == 0 and sum(m.ns == 'trail' for m in after) == 1


class _CountingPublisher:
    def __init__(self):
        self.subscribers, self.sent = 0, []

    def get_subscription_count(self):
        return self.subscribers

    def publish(self, array):
        self.sent.append([(m.action, m.ns) for m in array.markers])


class _Node:
    def create_publisher(self, *_args):
        self.publisher = _CountingPublisher()
        return self.publisher


def test_the_publisher_sends_nothing_without_a_subscriber_and_a_new_one_gets_the_whole_scene():
    node = _Node()
    scene = markers.SceneMarkers(parts=('body', 'trail'), trail_spacing=0.1)
    sp = markers.ScenePublisher(node, scene, topics.MARKERS, rate=25.0)
    pub = node.publisher
    for k in range(60):  # nobody listens: the trail still grows
        sp.publish(k, position=(0.2 * k, 0.0, 0.0), attitude=(0.0, 0.0, 0.0, 1.0))
    assert pub.sent == [] and sum(len(m.points) >= 2 for m in scene.m_trail) >= 2
    pub.subscribers = 1
    for k in range(60, 63):
        sp.publish(k, position=(0.2 * k, 0.0, 0.0), attitude=(0.0, 0.0, 0.0, 1.0))
    first, *rest = pub.sent
    assert first[0] == (3, '') and sum(ns == 'trail' for _, ns in first) >= 2
    assert all(a == 0 for r in rest for a, _ in r)
    pub.subscribers = 0
    sp.publish(63, position=(12.6, 0.0, 0.0), attitude=(0.0, 0.0, 0.0, 1.0))
    assert len(pub.sent) == 3


def test_bad_arguments_name_what_to_fix():
    with pytest.raises(ValueError, match='unknown'):
        markers.SceneMarkers(parts=('body', 'wings'))
    with pytest.raises(ValueError, match='trail_length'):
        markers.SceneMarkers(trail_length=1)


def test_the_publisher_is_due_once_per_period_of_the_stamps_and_viewers_receive_it(
    in_process_ros,
):
    from visualization_msgs.msg import MarkerArray

    from vtol_tracking.ros.private import PrivateNode

    pub_node = PrivateNode('scene_test_pub')
    sub_node = PrivateNode('scene_test_sub')
    try:
        sp = markers.ScenePublisher(
            pub_node.node, markers.SceneMarkers(parts=('body',)), topics.MARKERS, rate=25.0
        )
        due = [k * 2_000_000 for k in range(501) if sp.due(k * 2_000_000)]  # 1 s at 500 Hz
        assert due == [k * 40_000_000 for k in range(26)]
        got = []
        t = topics.MARKERS
        sub_node.node.create_subscription(MarkerArray, t.name, got.append, t.qos.profile())
        for _ in range(500):
            sp.publish(0, position=(0.0, 0.0, 0.0), attitude=(0.0, 0.0, 0.0, 1.0))
            pub_node.executor.spin_once(timeout_sec=0.01)
            sub_node.executor.spin_once(timeout_sec=0.01)
            if got:
                break
        assert got and {m.ns for m in got[0].markers} <= {'', 'vehicle'}
        sp.destroy()
    finally:
        sub_node.close()
        pub_node.close()


def test_an_unwatched_scene_keeps_the_same_trail_and_a_new_viewer_gets_all_of_it():
    kw = dict(attitude=(0.0, 0.0, 0.0, 1.0), thrust=30.0, p_d=(0.0, 0.0, 0.0))
    watched, unwatched = (
        markers.SceneMarkers(parts=markers.PARTS, trail_length=100, trail_spacing=0.1)
        for _ in range(2)
    )
    for k in range(240):  # 0.05 m apart: every other one is a trail point
        watched.update(k, position=(0.05 * k, 0.0, 0.0), **kw)
        unwatched.record((0.05 * k, 0.0, 0.0))
    assert sum(len(m.points) >= 2 for m in unwatched.m_trail) >= 3
    assert [[(q.x, q.y, q.z) for q in m.points] for m in unwatched.m_trail] == [
        [(q.x, q.y, q.z) for q in m.points] for m in watched.m_trail
    ]
    unwatched.restart()  # what ScenePublisher does when a viewer appears
    whole = unwatched.update(240, position=(12.0, 0.0, 0.0), **kw).markers
    assert whole[0].action == 3
    assert sum(m.ns == 'trail' for m in whole) == sum(len(m.points) >= 2 for m in watched.m_trail)
    # a scene without a trail keeps nothing
    ghost = markers.SceneMarkers(parts=markers.CONTROLLER_PARTS)
    ghost.record((1.0, 2.0, 3.0))
    assert all(not m.points for m in ghost.m_trail)


def test_a_one_pose_path_of_a_hover_draws_no_line_and_raises_nothing():
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    s = markers.SceneMarkers(parts=markers.PARTS)
    path = Path(poses=[PoseStamped()])
    s.set_path_from_message(path)
    assert not s.m_path.points
