"""The matplotlib scene of a bag: the markers' geometry, drawn from the recorded topics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.core import shape

pytest.importorskip('matplotlib')
Rotation = pytest.importorskip('scipy.spatial.transform').Rotation
scene = pytest.importorskip('vtol_tracking.bag.scene')

SAMPLE = Path(__file__).resolve().parents[2] / 'bags' / 'sample'
Q_PITCH = (0.0, math.sin(math.pi / 12), 0.0, math.cos(math.pi / 12))  # 30 deg about y


def test_a_rotor_disc_is_centred_on_its_arm_tip_and_lies_across_body_z():
    shp = shape.VehicleShape()
    fl = [p for p in shape.parts(shp) if p.name == 'rotor_fl'][0]
    p = np.array([1.0, 2.0, 3.0])
    (disc,) = scene.part_polygons(fl, p, Q_PITCH)
    r = Rotation.from_quat(Q_PITCH)
    centre = p + r.apply(fl.offset)
    assert disc[:-1].mean(axis=0) == pytest.approx(centre, abs=1e-12)
    assert np.linalg.norm(disc - centre, axis=1) == pytest.approx(shp.rotor_radius)
    assert (disc - centre) @ r.apply([0.0, 0.0, 1.0]) == pytest.approx(0.0, abs=1e-12)


def test_a_bar_spans_twice_the_arm_length_along_its_diagonal():
    shp = shape.VehicleShape(arm_length=0.4)
    arm = [p for p in shape.parts(shp) if p.name == 'arm_a'][0]
    faces = scene.part_polygons(arm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    corners = np.unique(np.concatenate(faces).round(12), axis=0)
    assert len(faces) == 6 and corners.shape == (8, 3)
    diag = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)  # +45 deg from body x
    along = corners @ diag
    assert along.max() - along.min() == pytest.approx(0.8)


def test_the_sample_renders_at_the_instant_asked_for(tmp_path):
    """Reads the 2 MB sample bag once and draws it (a few seconds: the README picture path)."""
    pytest.importorskip('rosbags')
    from vtol_tracking.bag.read import read_bag

    out = tmp_path / 'scene.png'
    fig = scene.render_scene(SAMPLE, out, t=6.0)
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and out.stat().st_size > 50_000
    # the title's |e| is |p - p_d| of the samples at 6 s (the bag's stamps start at 0)
    data = read_bag(SAMPLE, topics=['/pose', '/reference/pose'])
    pose, ref = data.series['/pose'], data.series['/reference/pose']
    t = 6_000_000_000
    e = np.linalg.norm(pose['position'][pose.t_ns == t][0] - ref['position'][ref.t_ns == t][0])
    assert f'|e| = {e:.2f} m' in fig._suptitle.get_text()
    assert len(fig.axes) == 2


def test_a_bag_without_poses_is_refused(tmp_path):
    pytest.importorskip('rosbags')
    from vtol_tracking.bag.read import TopicNames

    with pytest.raises(Exception, match='nothing to draw'):
        scene.render_scene(SAMPLE, tmp_path / 'x.png', names=TopicNames(pose='/no/such/pose'))
