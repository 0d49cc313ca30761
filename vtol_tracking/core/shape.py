"""The vehicle as drawn: a mesh-free X quadrotor, its parts in body FLU and their world poses.

One description of the picture serves both viewers of a run: the RViz / Foxglove markers
(:mod:`vtol_tracking.ros.markers`) and the matplotlib renderer of bags
(:mod:`vtol_tracking.bag.scene`), so a picture rendered from a bag shows what RViz shows.

Frames are REP-103 (the topics' frames, not the paper's): world ENU-like (z up), body FLU,
attitudes geometry_msgs (x, y, z, w) body -> world. Thrust acts along body +z. Rotations use
:mod:`vtol_tracking.core.rotation` (scalar forms: this runs at the markers' rate in the nodes).

Parts (``kind``: ``cube`` edges ``size``; ``cylinder`` diameters ``size[0:2]`` and height
``size[2]`` along its own z; both centred on ``offset``):

* ``hub``: a cube at the centre;
* ``arm_a``, ``arm_b``: two bars through the centre, at +45 deg and -45 deg from body +x
  (an X frame), each 2 ``arm_length`` long;
* ``rotor_fl``, ``rotor_fr``, ``rotor_rl``, ``rotor_rr``: discs at the arm tips (front left,
  front right, rear left, rear right); the front two are ``front``, drawn in another colour so
  the heading shows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import rotation

#: RGBA colours (0..1) of the drawing (the paper's Fig. 6: vehicle blue, reference red)
COLORS = {
    'hub': (0.15, 0.15, 0.18, 1.0),
    'arm': (0.25, 0.25, 0.3, 1.0),
    'rotor_front': (0.95, 0.45, 0.1, 0.9),
    'rotor_rear': (0.12, 0.47, 0.71, 0.9),
    'ghost': (0.2, 0.75, 0.3, 0.3),
    'thrust': (1.0, 0.75, 0.0, 1.0),
    'trail': (0.12, 0.47, 0.71, 0.9),
    'path': (0.84, 0.15, 0.16, 0.8),
    'p_d': (0.84, 0.15, 0.16, 1.0),
    'error': (0.85, 0.2, 0.75, 1.0),
    'label': (1.0, 1.0, 1.0, 1.0),
}

#: Turns an arrow's own +x (RViz / Foxglove ARROW markers point along +x) onto body +z:
#: -90 deg about y.
ARROW_TO_BODY_Z = (0.0, -math.sqrt(0.5), 0.0, math.sqrt(0.5))


@dataclass(frozen=True)
class VehicleShape:
    """Sizes of the drawn vehicle (m). ``scale`` multiplies every length, including the thrust
    arrow: a 0.5 m vehicle is a speck in a 40 m helix, so pictures of whole runs draw it larger.

    arm_length : hub centre to rotor centre (m); arm_width : bar width and height (m);
    rotor_radius, rotor_height : rotor disc (m); hub_size : edge of the centre cube (m);
    thrust_length : thrust arrow length at hover, T = m g (m); the arrow scales with T / (m g);
    scale : visual exaggeration (dimensionless).
    """

    arm_length: float = 0.25
    arm_width: float = 0.03
    rotor_radius: float = 0.1
    rotor_height: float = 0.015
    hub_size: float = 0.09
    thrust_length: float = 0.5
    scale: float = 1.0

    def __post_init__(self):
        for name in (
            'arm_length',
            'arm_width',
            'rotor_radius',
            'rotor_height',
            'hub_size',
            'thrust_length',
            'scale',
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f'VehicleShape.{name}: must be a finite number > 0, got {v!r}')

    def length(self, x: float) -> float:
        """A length of the shape (m) times ``scale``."""
        return x * self.scale


@dataclass(frozen=True)
class Part:
    """One drawn part: ``kind`` ('cube' | 'cylinder'), ``offset`` (body FLU, m, already
    scaled), ``rotation`` (x, y, z, w: part -> body), ``size`` (m, already scaled), ``front``
    (a front rotor)."""

    name: str
    kind: str
    offset: tuple
    rotation: tuple
    size: tuple
    front: bool = False


def _yaw(angle: float) -> tuple:
    """(x, y, z, w) of a rotation by ``angle`` (rad) about +z."""
    return (0.0, 0.0, math.sin(0.5 * angle), math.cos(0.5 * angle))


def parts(shape: VehicleShape = VehicleShape()) -> tuple:
    """The parts of ``shape`` in a fixed order (the markers' ids follow it)."""
    L = shape.length(shape.arm_length)
    w = shape.length(shape.arm_width)
    r = shape.length(shape.rotor_radius)
    h = shape.length(shape.rotor_height)
    hub = shape.length(shape.hub_size)
    c = L * math.sqrt(0.5)
    z_rotor = 0.5 * (w + h)  # the discs sit on top of the bars
    identity = (0.0, 0.0, 0.0, 1.0)
    out = [
        Part('hub', 'cube', (0.0, 0.0, 0.0), identity, (hub, hub, 0.6 * hub)),
        Part('arm_a', 'cube', (0.0, 0.0, 0.0), _yaw(math.pi / 4), (2 * L, w, w)),
        Part('arm_b', 'cube', (0.0, 0.0, 0.0), _yaw(-math.pi / 4), (2 * L, w, w)),
    ]
    for name, sx, sy in (('fl', 1, 1), ('fr', 1, -1), ('rl', -1, 1), ('rr', -1, -1)):
        out.append(
            Part(
                'rotor_' + name,
                'cylinder',
                (sx * c, sy * c, z_rotor),
                identity,
                (2 * r, 2 * r, h),
                front=sx > 0,
            )
        )
    return tuple(out)


def part_color(part: Part) -> tuple:
    """RGBA of a part in :data:`COLORS` (front rotors orange, rear ones blue)."""
    if part.name == 'hub':
        return COLORS['hub']
    if part.name.startswith('arm'):
        return COLORS['arm']
    return COLORS['rotor_front'] if part.front else COLORS['rotor_rear']


def place(position, attitude, offset, part_rotation=(0.0, 0.0, 0.0, 1.0)) -> tuple:
    """World pose of a point fixed in the body: ((x, y, z), (x, y, z, w)).

    position : the body's origin, world (m); attitude : (x, y, z, w) body -> world;
    offset : the point in body FLU (m); part_rotation : (x, y, z, w) part -> body.
    Returns position p + R offset and orientation attitude (x) part_rotation.
    """
    d = rotation.to_world_scalar(attitude, offset)
    p = (position[0] + d[0], position[1] + d[1], position[2] + d[2])
    return p, rotation.multiply_scalar(tuple(attitude), tuple(part_rotation))


def thrust_length(thrust: float, mass: float, gravity: float, shape: VehicleShape) -> float:
    """Length (m) of the thrust arrow: ``thrust_length * scale * T / (m g)``."""
    return shape.length(shape.thrust_length) * thrust / (mass * gravity)


def thrust_tip(position, attitude, thrust: float, mass: float, gravity: float, shape) -> tuple:
    """World point (m) at the head of the thrust arrow, which starts at ``position`` and
    points along body +z (T in N, m in kg, g in m/s^2)."""
    n = thrust_length(thrust, mass, gravity, shape)
    return place(position, attitude, (0.0, 0.0, n))[0]
