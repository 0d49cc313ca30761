"""The live scene of a recorded run, drawn with matplotlib: what RViz and Foxglove show.

A bag holds what the markers are built from (pose, cmd/wrench, controller/attitude_setpoint,
reference/path, reference/pose), so the scene is rebuilt from it with the same geometry as
visualization/markers and controller/markers (:mod:`vtol_tracking.core.shape`: the X frame, its
front rotors orange; the thrust arrow along body +z, 0.5 m x T / (m g); the Q_d ghost at the
vehicle; p_d; the reference path; the path flown) and drawn in 3-D. No viewer is needed::

    python -m vtol_tracking.bag.scene bags/sample -o docs/scene.png

Left: the layouts' default camera on the whole run at one instant (reference path, trail,
the vehicle drawn ``scale`` times its 0.5 m so that it shows in a 40 m scene, thrust, p_d);
right: the follow view at true size with the Q_d ghost. Frames are the bag's (REP-103:
world z up). Needs matplotlib and the bag readers (mcap, rosbags).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..core import rotation
from ..core import shape as shape_mod
from ..core.gains import Vehicle
from ..ros import topics
from .read import BagReadError, TopicNames, open_reader, read_bag

#: unit circle of a rotor disc (its own x-y plane)
_CIRCLE = np.stack(
    [np.cos(np.linspace(0, 2 * np.pi, 17)), np.sin(np.linspace(0, 2 * np.pi, 17))], axis=1
)
#: the faces of a unit cube (corner indices)
_CUBE_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))
_CUBE_CORNERS = np.array(
    [[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], dtype=float
)


def part_polygons(part: shape_mod.Part, position, attitude) -> list:
    """World polygons (each (k, 3), m) of one drawn part of the vehicle at ``position`` (world,
    m) and ``attitude`` (x, y, z, w body -> world): the six faces of a cube, or the disc of a
    cylinder (rotor) in the part's own x-y plane."""
    p, q = shape_mod.place(position, attitude, part.offset, part.rotation)
    q = np.asarray(q)
    if part.kind == 'cube':
        local = _CUBE_CORNERS * np.asarray(part.size)
        corners = np.asarray(p) + rotation.to_world(q, local)
        return [corners[list(f)] for f in _CUBE_FACES]
    r = 0.5 * part.size[0]
    local = np.column_stack([r * _CIRCLE, np.zeros(len(_CIRCLE))])
    return [np.asarray(p) + rotation.to_world(q, local)]


def body_polygons(position, attitude, shape: shape_mod.VehicleShape) -> list:
    """[(polygon, rgba)] of the whole vehicle (see :func:`part_polygons`)."""
    out = []
    for part in shape_mod.parts(shape):
        color = shape_mod.part_color(part)
        out.extend((poly, color) for poly in part_polygons(part, position, attitude))
    return out


def _series(bag, names: TopicNames):
    roles = {
        'pose': names.pose,
        'path': names.reference_path,
        'ref': names.reference_pose,
        'wrench': names.wrench,
        'att': names.attitude_setpoint,
    }
    found: dict = {}

    def wanted(available):
        found.update({k: names.resolve(v, available) for k, v in roles.items()})
        if found['pose'] is None:
            raise BagReadError(f'{bag}: no {names.pose} topic: nothing to draw')
        return [t for t in found.values() if t]

    data = read_bag(bag, topics=wanted)
    return {k: (data.series.get(t) if t else None) for k, t in found.items()}


def _recorded_vehicle(bag, names: TopicNames) -> dict:
    """{'mass': kg, 'gravity': m/s^2} of the run, as far as its controller/parameters say."""
    from .replay import parameter_values

    keys = {'vehicle.mass': 'mass', 'vehicle.gravity': 'gravity'}
    out: dict = {}
    reader = open_reader(Path(bag))
    try:
        available = [c.topic for c in reader.connections]
        topic = names.resolve(topics.CONTROLLER_PARAMETERS.name, available)
        conns = [c for c in reader.connections if c.topic == topic]
        if conns:
            for conn, _, data in reader.messages(connections=conns):
                vals = parameter_values(reader.deserialize(data, conn.msgtype))
                out.update({k: float(vals[p]) for p, k in keys.items() if p in vals})
    finally:
        reader.close()
    return out


def _at(series, key: str, t_ns: int):
    """The sample of ``series[key]`` at or before t_ns (None before the first)."""
    if series is None or not len(series) or key not in series:
        return None
    i = int(np.searchsorted(series.t_ns, t_ns, side='right')) - 1
    return None if i < 0 else series[key][i]


def render_scene(
    bag,
    out=None,
    t: float = 6.0,
    scale: float = 6.0,
    follow_size: float = 0.8,
    mass: float | None = None,
    gravity: float | None = None,
    names: TopicNames | None = None,
    title: str | None = None,
):
    """Draw the scene of ``bag`` at ``t`` s after its first pose, as the layouts show it live;
    save it to ``out`` (PNG) if given.

    Left, the layouts' default camera on the whole run: the reference path over the run, the
    trail flown up to ``t``, the vehicle (drawn ``scale`` times its size), thrust, p_d and the
    error line. Right, the follow view (RViz's saved 'Follow the vehicle'): the vehicle at its
    true size with the Q_d ghost, in a box ``follow_size`` m around it and p_d.
    mass (kg), gravity (m/s^2) : scale the thrust arrow (T = m g draws 0.5 m, times the
    drawn size); None: the run's (its controller/parameters), else the Vehicle defaults;
    names : topic names (:class:`~vtol_tracking.bag.read.TopicNames`).
    Returns the matplotlib Figure.
    """
    import matplotlib

    if out is not None:
        matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    names = names or TopicNames()
    S = _series(bag, names)
    if mass is None or gravity is None:
        run = _recorded_vehicle(bag, names)
        mass = run.get('mass', Vehicle.mass) if mass is None else mass
        gravity = run.get('gravity', Vehicle.gravity) if gravity is None else gravity
    pose = S['pose']
    t0 = int(pose.t_ns.min())
    t_end = int(pose.t_ns.max())
    t_ns = min(t_end, t0 + int(round(t * 1e9)))
    C = shape_mod.COLORS
    pos = _at(pose, 'position', t_ns)
    att = _at(pose, 'orientation', t_ns)
    q_d = _at(S['att'], 'orientation', t_ns)
    force = _at(S['wrench'], 'force', t_ns)
    p_d = _at(S['ref'], 'position', t_ns)
    trail = pose['position'][(pose.t_ns >= t0) & (pose.t_ns <= t_ns)]
    path = None
    if S['path'] is not None and len(S['path']) and 'path_position' in S['path']:
        path = S['path']['path_position']
        pt = S['path']['path_t_ns']
        if pt.size == path.shape[0] and np.all(np.diff(pt) > 0):
            keep = (pt >= t0 - 1e9) & (pt <= t_end + 1e9)
            path = path[keep] if np.count_nonzero(keep) > 1 else path

    def clip(xyz, lo, hi):  # matplotlib does not clip 3-D lines to the axes box
        out = np.array(xyz, dtype=float)
        out[~np.all((out >= lo) & (out <= hi), axis=1)] = np.nan
        return out

    def draw(ax, vscale, ghost: bool, lo, hi):
        shp = shape_mod.VehicleShape(scale=vscale)
        if path is not None:
            ax.plot(*clip(path, lo, hi).T, color=C['path'][:3], lw=1.4, label='reference path')
        ax.plot(*clip(trail, lo, hi).T, color=C['trail'][:3], lw=1.4, label='trail flown (pose)')
        polys = body_polygons(pos, att, shp)
        ax.add_collection3d(
            Poly3DCollection(
                [q for q, _ in polys],
                facecolors=[c for _, c in polys],
                edgecolors=(0, 0, 0, 0.3),
                linewidths=0.3,
            )
        )
        if ghost and q_d is not None:
            g = [q for q, _ in body_polygons(pos, q_d, shp)]
            ax.add_collection3d(Poly3DCollection(g, facecolors=[C['ghost']], edgecolors='none'))
        if force is not None:
            tip = shape_mod.thrust_tip(pos, att, float(force[2]), mass, gravity, shp)
            d = np.asarray(tip) - pos
            ax.quiver(*pos, *d, color=C['thrust'][:3], lw=2.0, arrow_length_ratio=0.2)
        if p_d is not None:
            ax.scatter(*p_d, color=C['p_d'][:3], s=30, depthshade=False, label='p_d now')
            ax.plot(*np.stack([p_d, pos]).T, color=C['error'][:3], lw=1.0, label='e = p - p_d')

    def box(ax, lo, hi):  # equal axes: the vehicle is not distorted
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(tuple(np.maximum(hi - lo, 1e-3)))
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
        ax.set_zlabel('z (m)')

    fig = plt.figure(figsize=(14, 8.0), dpi=110)
    grid = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.5))
    ax1 = fig.add_subplot(grid[0], projection='3d')
    pts = np.concatenate([pose['position']] + ([path] if path is not None else []))
    lo, hi = pts.min(axis=0) - 0.6 * scale, pts.max(axis=0) + 0.6 * scale
    draw(ax1, scale, False, lo, hi)
    box(ax1, lo, hi)
    ax1.view_init(elev=18, azim=-55)
    ax1.legend(loc='upper left', fontsize=8)
    ax1.set_title(f'scene camera (vehicle drawn {scale:g}x)', fontsize=10)
    ax2 = fig.add_subplot(grid[1], projection='3d')
    near = np.stack([pos] + ([p_d] if p_d is not None else []))
    half = 0.5 * (float(np.max(np.ptp(near, axis=0))) + follow_size)
    mid = 0.5 * (near.min(axis=0) + near.max(axis=0))
    draw(ax2, 1.0, True, mid - half, mid + half)
    box(ax2, mid - half, mid + half)
    ax2.view_init(elev=20, azim=-35)
    ax2.set_title('follow view (true size): Q_d ghost, thrust, p_d', fontsize=10)
    e = float(np.linalg.norm(pos - p_d)) if p_d is not None else float('nan')
    T = float(force[2]) if force is not None else float('nan')
    fig.suptitle(
        title
        or f'{Path(bag).name} at t = {(t_ns - t0) * 1e-9:.2f} s: |e| = {e:.2f} m, T = {T:.1f} N'
    )
    fig.text(
        0.5,
        0.015,
        'as visualization/markers and controller/markers draw it: red, the reference path and '
        'p_d now; blue, the trail flown;\nthe X frame with its front rotors orange; yellow, the '
        'thrust along body z (0.5 m x T/(m g)); green, the Q_d ghost; magenta, e = p - p_d',
        ha='center',
        fontsize=9,
    )
    fig.tight_layout(rect=(0, 0.05, 1, 0.97))
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out)
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='python -m vtol_tracking.bag.scene', description=__doc__.split('\n')[0]
    )
    ap.add_argument('bag', help='bag directory or .mcap file')
    ap.add_argument('-o', '--out', default='scene.png', help='PNG to write (default scene.png)')
    ap.add_argument('-t', '--time', type=float, default=6.0, help='s after the first pose')
    ap.add_argument('--scale', type=float, default=6.0, help='drawn size in the scene camera')
    ap.add_argument(
        '--mass', type=float, default=None, help="kg, for the thrust arrow (default: the run's)"
    )
    ap.add_argument('--namespace', default='', help='vehicle namespace in the bag (/uav1)')
    a = ap.parse_args(argv)
    try:
        render_scene(
            a.bag,
            a.out,
            t=a.time,
            scale=a.scale,
            mass=a.mass,
            names=TopicNames(namespace=a.namespace),
        )
    except (BagReadError, ValueError) as exc:
        print(f'error: {exc}')
        return 2
    print(a.out)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
