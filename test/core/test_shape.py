"""The drawn vehicle: parts where an X frame has them, placed in the world as scipy places them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vtol_tracking.core import shape

Rotation = pytest.importorskip('scipy.spatial.transform').Rotation


def _random_attitudes(n: int, seed: int = 3) -> np.ndarray:
    return Rotation.random(n, random_state=seed).as_quat()  # (x, y, z, w)


def test_an_x_frame_has_its_rotors_at_45_degrees_and_the_front_ones_forward():
    s = shape.VehicleShape(arm_length=0.3, scale=2.0)
    parts = {p.name: p for p in shape.parts(s)}
    assert list(parts) == [
        'hub',
        'arm_a',
        'arm_b',
        'rotor_fl',
        'rotor_fr',
        'rotor_rl',
        'rotor_rr',
    ]
    c = 0.6 / math.sqrt(2.0)  # scaled arm length 0.6 m at 45 deg
    for name, (x, y) in {
        'rotor_fl': (c, c),
        'rotor_fr': (c, -c),
        'rotor_rl': (-c, c),
        'rotor_rr': (-c, -c),
    }.items():
        p = parts[name]
        assert p.offset[:2] == pytest.approx((x, y), abs=1e-12)
        assert p.offset[2] > 0.0  # on top of the bars
        assert p.front == (x > 0)
        assert p.size == pytest.approx((0.4, 0.4, 0.03))  # 2 r, 2 r, h, all scaled by 2
    # each bar joins two opposite rotors: its own +x, rotated into the body, points at one
    for bar, rotor in (('arm_a', 'rotor_fl'), ('arm_b', 'rotor_fr')):
        axis = Rotation.from_quat(parts[bar].rotation).apply([1.0, 0.0, 0.0])
        tip = np.asarray(parts[rotor].offset[:2])
        assert axis[:2] == pytest.approx(tip / np.linalg.norm(tip), abs=1e-12)
        assert parts[bar].size[0] == pytest.approx(1.2)  # 2 x 0.6 m


def test_place_agrees_with_scipy_for_random_attitudes():
    rng = np.random.default_rng(5)
    for q, q_part in zip(_random_attitudes(20), _random_attitudes(20, seed=11)):
        p = rng.normal(size=3) * 10.0
        offset = rng.normal(size=3)
        pos, quat = shape.place(p, q, offset, q_part)
        r = Rotation.from_quat(q)
        assert pos == pytest.approx(p + r.apply(offset), abs=1e-12)
        want = (r * Rotation.from_quat(q_part)).as_quat()
        got = np.asarray(quat)
        assert min(np.abs(got - want).max(), np.abs(got + want).max()) < 1e-12


def test_the_arrow_rotation_turns_x_onto_body_z():
    assert Rotation.from_quat(shape.ARROW_TO_BODY_Z).apply([1.0, 0.0, 0.0]) == pytest.approx(
        [0.0, 0.0, 1.0], abs=1e-15
    )


def test_the_thrust_arrow_is_half_a_metre_at_hover_and_follows_body_z():
    s = shape.VehicleShape()
    m, g = 3.0, 9.8
    assert shape.thrust_length(m * g, m, g, s) == pytest.approx(0.5)
    assert shape.thrust_length(2 * m * g, m, g, shape.VehicleShape(scale=3.0)) == pytest.approx(
        3.0
    )
    # rolled +90 deg about world x: body +z points along world -y
    roll = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))
    tip = shape.thrust_tip((1.0, 2.0, 3.0), roll, m * g, m, g, s)
    assert tip == pytest.approx((1.0, 1.5, 3.0), abs=1e-12)


@pytest.mark.parametrize('field', ['arm_length', 'rotor_radius', 'thrust_length', 'scale'])
def test_a_bad_size_names_the_field(field):
    with pytest.raises(ValueError, match=f'VehicleShape.{field}: must be a finite number > 0'):
        shape.VehicleShape(**{field: 0.0})
    with pytest.raises(ValueError, match=field):
        shape.VehicleShape(**{field: float('nan')})
