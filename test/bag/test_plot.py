"""plot writes the paper's figures from a bag or from plain series, in ROS or paper frames."""

from __future__ import annotations

import numpy as np
import pytest

from vtol_tracking.bag.plot import plot_series, to_frame
from vtol_tracking.core import frames

from . import synth
from .helpers import run_cli

ALL = {
    'fig2_position_error',
    'fig3_velocity_error',
    'fig4_attitude_error',
    'fig5_angular_velocity',
    'fig6_trajectory',
    'velocity_estimate',
    'thrust_torque',
}


def _is_png(p) -> bool:
    return p.stat().st_size > 5000 and p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('frame', ['ros', 'paper'])
def test_plot_cli_writes_every_figure_of_a_full_bag(tmp_path, frame):
    synth.write_synthetic(tmp_path / 'run')
    p = run_cli('plot', str(tmp_path / 'run'), '-o', str(tmp_path / 'png'), '--frame', frame)
    assert p.returncode == 0, p.stderr
    written = {line.strip() for line in p.stdout.splitlines()}
    assert {f'{tmp_path}/png/{n}.png' for n in ALL} == written
    assert all(_is_png(tmp_path / 'png' / f'{n}.png') for n in ALL)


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


def test_paper_frame_goes_through_core_frames():
    s = {
        't': np.zeros(2),
        'e': np.array([[1.0, 2.0, 3.0], [0, 0, 1]]),
        'q': np.array([[0.1, 0.2, 0.3, 0.9]] * 2),
        'thrust': np.array([29.0, 30.0]),
    }
    p = to_frame(s, 'paper')
    assert (
        np.array_equal(p['e'], frames.vec_ros_to_paper(s['e'])) and p['e'][1, 2] == -1.0
    )  # z up -> z down
    assert np.array_equal(p['q'], frames.quat_ros_to_paper(s['q']))
    assert np.array_equal(p['thrust'], s['thrust'])
    back = to_frame(p, 'ros', series_frame='paper')
    assert np.array_equal(back['e'], s['e'])
    with pytest.raises(ValueError, match='frames must be one of'):
        to_frame(s, 'ned')
