"""plot draws the paper's figures from a bag or from plain series, in ROS or paper frames: the
lines hold the series (checked through the matplotlib figures), the PNGs have their size and
something drawn in every panel, and a missing matplotlib names the extra to install."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from vtol_tracking.bag.plot import paper_figure, plot_bag, plot_series, to_frame
from vtol_tracking.core import frames

from . import synth
from .helpers import run_cli_here

matplotlib = pytest.importorskip('matplotlib', reason='make test installs matplotlib')

#: figure -> (width, height) in pixels: its figsize (in) times the default 110 dpi
SIZES = {
    'fig2_position_error': (880, 462),
    'fig3_velocity_error': (880, 462),
    'fig4_attitude_error': (880, 462),
    'fig5_angular_velocity': (880, 770),
    'fig6_trajectory': (1100, 990),
    'velocity_estimate': (880, 770),
    'thrust_torque': (880, 660),
}
#: z up -> z down: the paper frame is the ROS one turned by pi about x (D = diag(1, -1, -1))
D = np.array([1.0, -1.0, -1.0])


def _drawn(png, expect_panels: int = 1) -> None:
    """The PNG is not blank: many pixels are neither white nor one flat colour, and each
    horizontal band of panels has ink."""
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    ink = np.any(img < 0.9, axis=2)
    assert ink.mean() > 0.02, f'{png.name}: only {ink.mean():.3%} of the pixels are drawn'
    colours = {tuple(c) for c in (img[ink] * 255).astype(int)[::7]}
    assert len(colours) > 20, f'{png.name}: {len(colours)} colours'
    for band in np.array_split(ink, expect_panels, axis=0):
        assert band.mean() > 0.01


@pytest.fixture(scope='module')
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp('synth') / 'run'
    return path, synth.write_synthetic(path)


def _every_figure_written(png_dir) -> None:
    import matplotlib.image as mpimg

    for name, (w, h) in SIZES.items():
        png = png_dir / f'{name}.png'
        assert mpimg.imread(png).shape[:2] == (h, w), name
        _drawn(png, 3 if name in ('fig5_angular_velocity', 'velocity_estimate') else 1)


def test_plot_cli_writes_every_figure_of_a_full_bag(synthetic, tmp_path, capsys):
    """The command line, in the frame that is not the default (the ROS frame's PNGs: the test
    below, which draws the lines of both frames)."""
    bag, _ = synthetic
    p = run_cli_here(capsys, 'plot', str(bag), '-o', str(tmp_path / 'png'), '--frame', 'paper')
    assert p.returncode == 0, p.stderr
    written = {line.strip() for line in p.stdout.splitlines()}
    assert {f'{tmp_path}/png/{n}.png' for n in SIZES} == written
    _every_figure_written(tmp_path / 'png')


@pytest.mark.parametrize('frame', ['ros', 'paper'])
def test_the_lines_of_a_bags_figures_are_its_signals(synthetic, tmp_path, frame):
    """e, p, omega, v_hat and thrust as drawn equal the synthetic run's known signals at the
    poses the bag holds (the paper frame flips y and z); the ROS frame's PNGs are written (the
    paper frame's: the command line test above, the same plot_bag)."""
    import matplotlib.pyplot as plt

    bag, s = synthetic
    keep = np.ones(synth.N, dtype=bool)
    keep[list(synth.GAP)] = False
    flip = D if frame == 'paper' else np.ones(3)
    figs: dict = {}
    written = plot_bag(bag, tmp_path if frame == 'ros' else None, frame=frame, figures=figs)
    try:
        assert sorted(figs) == sorted(SIZES)
        if frame == 'ros':
            assert sorted(p.name for p in written) == sorted(f'{n}.png' for n in SIZES)
            _every_figure_written(tmp_path)
        else:
            assert written == [] and not list(tmp_path.glob('*.png'))
        t = s['t'][keep]
        lines = figs['fig2_position_error'].axes[0].lines
        for i in range(3):
            np.testing.assert_allclose(lines[i].get_xdata(), t, atol=1e-9)
            np.testing.assert_allclose(lines[i].get_ydata(), flip[i] * s['e'][keep, i], atol=1e-9)
        np.testing.assert_allclose(
            lines[3].get_ydata(), np.linalg.norm(s['e'][keep], axis=1), atol=1e-9
        )
        x, y, z = figs['fig6_trajectory'].axes[0].lines[0].get_data_3d()
        np.testing.assert_allclose(np.c_[x, y, z], s['p'][keep] * flip, atol=1e-9)
        for i, ax in enumerate(figs['fig5_angular_velocity'].axes):
            np.testing.assert_allclose(ax.lines[0].get_ydata(), flip[i] * s['omega'][keep, i])
        sent = keep.copy()
        sent[synth.MISSING] = False  # no controller output answers this pose
        at_missing = list(np.flatnonzero(keep)).index(synth.MISSING)
        for i, ax in enumerate(figs['velocity_estimate'].axes):  # truth solid, estimate dashed
            np.testing.assert_allclose(ax.lines[0].get_ydata(), flip[i] * s['v'][keep, i])
            vhat = ax.lines[1].get_ydata()
            np.testing.assert_allclose(vhat[sent[keep]], flip[i] * s['vhat'][sent, i])
            neighbours = s['vhat'][[synth.MISSING - 1, synth.MISSING + 1], i]
            assert vhat[at_missing] == pytest.approx(flip[i] * neighbours.mean())  # interpolated
        thrust = figs['thrust_torque'].axes[0].lines[0].get_ydata()
        np.testing.assert_allclose(thrust[sent[keep]], s['thrust'][sent])
        assert thrust[at_missing] == s['thrust'][synth.MISSING - 1]  # the command is held
    finally:
        for f in figs.values():
            plt.close(f)


def test_plot_series_takes_plain_arrays_and_skips_what_is_missing(tmp_path):
    t = np.linspace(0, 1, 50)
    e = np.c_[np.exp(-t), 0 * t, -np.exp(-t)]
    paths = plot_series(
        {'t': t, 'e': e, 'p': e, 'p_d': 0 * e, 'thrust': 29 + t}, tmp_path, prefix='x_'
    )
    assert sorted(p.name for p in paths) == [
        'x_fig2_position_error.png',
        'x_fig6_trajectory.png',
        'x_thrust_torque.png',
    ]
    with pytest.raises(ValueError, match="time vector 't'"):
        plot_series({'e': e}, tmp_path)


def test_paper_figure_puts_every_panel_in_one_png(tmp_path):
    """`vtol-tracking simulate --plot`: 16 x 13 in at 80 dpi, e drawn in the chosen frame."""
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    t = np.linspace(0, 2, 200)
    e = np.c_[np.exp(-t), 0.5 * np.exp(-2 * t), 0.2 * np.sin(t)]
    w = np.c_[np.sin(t), np.cos(t), 0 * t]
    s = dict(t=t, e=e, ev=-e, qe=0.1 * e, omega=w, omega_d=0.9 * w, p=e, p_d=0 * e)
    s.update(vhat=e + 0.01, v=e, thrust=29.4 + t)
    figs: dict = {}
    png = paper_figure(s, tmp_path / 'run.png', frame='paper', figures=figs)
    try:
        assert mpimg.imread(png).shape[:2] == (1040, 1280)
        _drawn(png, 4)
        ax = figs['paper_figure'].axes[0]
        for i in range(3):
            np.testing.assert_allclose(ax.lines[i].get_ydata(), D[i] * e[:, i])
    finally:
        plt.close(figs['paper_figure'])


def test_paper_frame_goes_through_core_frames():
    s = {
        't': np.zeros(2),
        'e': np.array([[1.0, 2.0, 3.0], [0, 0, 1]]),
        'q': np.array([[0.1, 0.2, 0.3, 0.9]] * 2),
        'thrust': np.array([29.0, 30.0]),
    }
    p = to_frame(s, 'paper')
    assert np.array_equal(p['e'], s['e'] * D) and p['e'][1, 2] == -1.0  # z up -> z down
    assert np.array_equal(p['e'], frames.vec_ros_to_paper(s['e']))
    assert np.array_equal(p['q'], frames.quat_ros_to_paper(s['q']))
    assert np.array_equal(p['thrust'], s['thrust'])
    back = to_frame(p, 'ros', series_frame='paper')
    assert np.array_equal(back['e'], s['e'])
    with pytest.raises(ValueError, match='frames must be one of'):
        to_frame(s, 'ned')


def test_plot_without_matplotlib_says_which_extra_to_install(synthetic, tmp_path):
    """A plain `pip install .` has no matplotlib: one line naming the extra, exit 2."""
    bag, _ = synthetic
    code = (
        'import sys; sys.modules["matplotlib"] = None\n'  # import matplotlib -> ImportError
        'from vtol_tracking.cli import main\n'
        'sys.exit(main(sys.argv[1:]))\n'
    )
    p = subprocess.run(
        [sys.executable, '-c', code, 'plot', str(bag), '-o', str(tmp_path / 'png')],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2, p.stdout + p.stderr
    assert "pip install 'vtol_tracking[plot]'" in p.stderr
    assert 'Traceback' not in p.stderr and not (tmp_path / 'png').exists()
