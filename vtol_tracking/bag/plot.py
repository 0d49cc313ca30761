"""The paper's figures as PNGs from plain series: a bag's, or an offline simulation's trace.

Every figure of the package is drawn here (matplotlib, the ``plot`` extra:
``pip install 'vtol_tracking[plot]'``; headless, Agg):

* :func:`plot_series` - one PNG per figure into a directory (``vtol-tracking plot BAG``,
  the figures ``vtol-tracking sim --record`` writes beside its bag);
* :func:`paper_figure` - every panel in one PNG (``vtol-tracking simulate --plot``);
* :func:`plot_bag` - read a bag (:func:`vtol_tracking.bag.series.tracking_series`), then
  :func:`plot_series`.

``plot_series(series, out_dir, frame='ros')`` takes a dict of numpy arrays with the keys of
``vtol_tracking.core.simulate.Trace.series()`` / :func:`vtol_tracking.bag.series.tracking_series`:
``t`` (s, required) and any of e, ev, qe (vector part of Q~), omega, omega_d, p, p_d, vhat, v
((N, 3) each), thrust (N,), tau (N, 3). Figures whose keys are missing are skipped:

  fig2_position_error.png    e          (Fig. 2)
  fig3_velocity_error.png    v~         (Fig. 3)
  fig4_attitude_error.png    q~         (Fig. 4)
  fig5_angular_velocity.png  omega, omega_d (Fig. 5)
  fig6_trajectory.png        p vs p_d in 3-D and its three plane projections (Fig. 6)
  velocity_estimate.png      v_hat vs v
  thrust_torque.png          thrust and tau

``series_frame`` is the frame the arrays are in and ``frame`` the one to draw: 'ros'
(REP-103: world z up, body FLU) or 'paper' (z down), mapped through vtol_tracking.core.frames.
Both plotting functions can hand back the matplotlib figures they drew (``figures``: a dict
filled by name, left open for the caller), so what a figure shows can be checked.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core import frames
from ..errors import PlotUnavailable  # importable from here too, as before

FRAMES = ('ros', 'paper')
#: What to install when matplotlib is missing.
PLOT_EXTRA = "pip install 'vtol_tracking[plot]'  (or: pip install matplotlib)"


def pyplot():
    """matplotlib.pyplot on the headless Agg backend; :class:`PlotUnavailable` without it."""
    try:
        import matplotlib
    except ImportError as exc:
        raise PlotUnavailable(
            f'plotting needs matplotlib, which is not installed ({exc}); {PLOT_EXTRA}'
        ) from None
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


_VECTOR_KEYS = ('e', 'ev', 'qe', 'omega', 'omega_d', 'p', 'p_d', 'vhat', 'v', 'v_d', 'tau')
_QUAT_KEYS = ('q', 'q_d')


def to_frame(series: dict, frame: str, series_frame: str = 'ros') -> dict:
    """A copy of ``series`` with vectors and quaternions expressed in ``frame``."""
    if frame not in FRAMES or series_frame not in FRAMES:
        raise ValueError(
            f'frames must be one of {FRAMES}, got frame={frame!r}, series_frame={series_frame!r}'
        )
    out = dict(series)
    if frame == series_frame:
        return out
    vec = frames.vec_ros_to_paper if frame == 'paper' else frames.vec_paper_to_ros
    quat = frames.quat_ros_to_paper if frame == 'paper' else frames.quat_paper_to_ros
    for k in _VECTOR_KEYS:
        if out.get(k) is not None:
            out[k] = vec(out[k])  # qe, the vector part of Q~, maps like a body vector
    for k in _QUAT_KEYS:
        if out.get(k) is not None:
            out[k] = quat(out[k])
    return out


def _have(s: dict, *keys) -> bool:
    return all(s.get(k) is not None and np.size(s[k]) for k in keys)


def plot_series(
    series: dict,
    out_dir,
    frame: str = 'ros',
    prefix: str = '',
    series_frame: str = 'ros',
    title: str = '',
    dpi: int = 110,
    figures: dict | None = None,
) -> list[Path]:
    """Write the figures of ``series`` into ``out_dir``; returns the PNG paths written.

    ``figures``: if given, a dict that receives each matplotlib Figure by file name (without
    prefix and suffix, e.g. 'fig2_position_error'), not closed; the caller closes them.
    ``out_dir=None`` with ``figures``: the figures only, no PNG rendered (returns []).
    """
    if series.get('t') is None:
        raise ValueError("series needs a time vector 't' (s)")
    plt = pyplot()
    s = to_frame(series, frame, series_frame)
    t = np.asarray(s['t'], dtype=float)
    if out_dir is None and figures is None:
        raise ValueError('plot_series: give out_dir, figures or both')
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    where = (
        'REP-103: world z up, body FLU'
        if frame == 'ros'
        else 'paper frame: world z down, body FRD'
    )
    axes_names = ('x', 'y', 'z') if frame == 'ros' else ('1', '2', '3')
    written: list[Path] = []

    def save(fig, name):
        if title:
            fig.suptitle(f'{title}  ({where})', fontsize=10)
        else:
            fig.suptitle(where, fontsize=9)
        if out is not None:
            p = out / f'{prefix}{name}.png'
            fig.savefig(p, dpi=dpi)
            written.append(p)
        if figures is None:
            plt.close(fig)
        else:
            figures[name] = fig

    def components(key, label, unit, fig_name, with_norm=True):
        if not _have(s, key):
            return
        x = np.asarray(s[key], dtype=float)
        fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
        for i in range(3):
            ax.plot(t, x[:, i], lw=1.2, label=f'{label}$_{axes_names[i]}$')
        if with_norm:
            ax.plot(t, np.linalg.norm(x, axis=1), 'k--', lw=0.9, label=f'|{label}|')
        ax.set_xlabel('t (s)')
        ax.set_ylabel(f'{label} ({unit})' if unit else label)
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
        save(fig, fig_name)

    components('e', 'e', 'm', 'fig2_position_error')
    components('ev', r'$\tilde v$', 'm/s', 'fig3_velocity_error')
    components('qe', r'$\tilde q$', '', 'fig4_attitude_error')

    def measured_vs(key, label, key_dashed, label_dashed, unit, fig_name):
        """Per axis: one signal solid, its counterpart (set point, estimate) dashed."""
        if not (_have(s, key) or _have(s, key_dashed)):
            return
        fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
        for i, ax in enumerate(axs):
            if _have(s, key):
                ax.plot(t, s[key][:, i], lw=1.2, label=label(axes_names[i]))
            if _have(s, key_dashed):
                ax.plot(t, s[key_dashed][:, i], '--', lw=1.0, label=label_dashed(axes_names[i]))
            ax.set_ylabel(unit)
            ax.grid(True, alpha=0.3)
            ax.legend(loc='upper right', fontsize=8)
        axs[-1].set_xlabel('t (s)')
        save(fig, fig_name)

    measured_vs(
        'omega',
        lambda a: rf'$\omega_{a}$',
        'omega_d',
        lambda a: rf'$\omega_{{d,{a}}}$',
        'rad/s',
        'fig5_angular_velocity',
    )

    if _have(s, 'p'):
        p = np.asarray(s['p'], dtype=float)
        pd = np.asarray(s['p_d'], dtype=float) if _have(s, 'p_d') else None
        fig = plt.figure(figsize=(10, 9), constrained_layout=True)
        ax3 = fig.add_subplot(2, 2, 1, projection='3d')
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.2, label='p')
        if pd is not None:
            ax3.plot(pd[:, 0], pd[:, 1], pd[:, 2], '--', lw=1.0, label=r'$p_d$')
        ax3.scatter(*p[0], marker='o', color='C0', s=20)
        ax3.set_xlabel(axes_names[0])
        ax3.set_ylabel(axes_names[1])
        ax3.set_zlabel(axes_names[2])
        ax3.legend(fontsize=8)
        for k, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
            ax = fig.add_subplot(2, 2, k + 2)
            ax.plot(p[:, i], p[:, j], lw=1.2, label='p')
            if pd is not None:
                ax.plot(pd[:, i], pd[:, j], '--', lw=1.0, label=r'$p_d$')
            ax.plot(p[0, i], p[0, j], 'o', color='C0', ms=4)
            ax.set_xlabel(f'{axes_names[i]} (m)')
            ax.set_ylabel(f'{axes_names[j]} (m)')
            ax.set_aspect('equal', adjustable='datalim')
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        save(fig, 'fig6_trajectory')

    measured_vs(
        'v',
        lambda a: f'v$_{a}$ (truth)',
        'vhat',
        lambda a: rf'$\hat v_{a}$ (estimate)',
        'm/s',
        'velocity_estimate',
    )

    if _have(s, 'thrust') or _have(s, 'tau'):
        fig, axs = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
        if _have(s, 'thrust'):
            axs[0].plot(t, np.asarray(s['thrust'], dtype=float), lw=1.2, label='T')
            axs[0].legend(loc='upper right', fontsize=8)
        axs[0].set_ylabel('thrust T (N)')
        axs[0].grid(True, alpha=0.3)
        if _have(s, 'tau'):
            for i in range(3):
                axs[1].plot(t, s['tau'][:, i], lw=1.0, label=rf'$\tau_{axes_names[i]}$')
            axs[1].legend(loc='upper right', fontsize=8)
        axs[1].set_ylabel(r'torque $\tau$ (N m)')
        axs[1].set_xlabel('t (s)')
        axs[1].grid(True, alpha=0.3)
        save(fig, 'thrust_torque')
    return written


def plot_bag(
    bag,
    out_dir,
    frame: str = 'ros',
    names=None,
    prefix: str = '',
    odom_twist_frame: str = 'body',
    figures: dict | None = None,
) -> list[Path]:
    """Read ``bag`` and write its figures (see :func:`plot_series`, also for ``figures`` and
    ``out_dir=None``)."""
    from .series import load, tracking_series

    pyplot()  # say what to install before reading the bag
    data, roles = load(bag, names)
    s = tracking_series(data, roles, odom_twist_frame)
    return plot_series(
        s, out_dir, frame=frame, prefix=prefix, title=Path(bag).name, figures=figures
    )


def paper_figure(
    series: dict, path, frame: str = 'ros', title: str = '', figures: dict | None = None
) -> Path:
    """One PNG with e (Fig. 2), v~ (Fig. 3), q~ (Fig. 4), omega vs omega_d (Fig. 5), the 3-D path
    with plane projections (Fig. 6), v_hat vs v, thrust and torque; returns its path.

    ``series`` holds REP-103 arrays (``Trace.series()`` keys: t, e, ev, qe, omega, omega_d, p,
    p_d, optionally vhat, v, thrust); ``frame='paper'`` draws them in the paper's z-down
    frames. ``figures``: as in :func:`plot_series` (key 'paper_figure').
    """
    plt = pyplot()
    s = to_frame(series, frame, series_frame='ros')
    t = np.asarray(s['t'])
    fig = plt.figure(figsize=(16, 13), constrained_layout=True)
    gs = fig.add_gridspec(4, 4)
    comp = ('x', 'y', 'z')

    def lines(ax, key, label, ylabel):
        if s.get(key) is None:
            ax.set_visible(False)
            return
        for i in range(3):
            ax.plot(t, s[key][:, i], label=f'{label}$^{i + 1}$')
        ax.set_xlabel('t (s)')
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)

    lines(fig.add_subplot(gs[0, 0:2]), 'e', 'e', 'position error e (m)  [Fig. 2]')
    lines(
        fig.add_subplot(gs[0, 2:4]),
        'ev',
        r'$\tilde v$',
        r'velocity error $\tilde v$ (m/s)  [Fig. 3]',
    )
    lines(fig.add_subplot(gs[1, 0:2]), 'qe', r'$\tilde q$', r'attitude error $\tilde q$  [Fig. 4]')
    ax = fig.add_subplot(gs[1, 2:4])
    for i in range(3):
        ax.plot(t, s['omega'][:, i], label=rf'$\omega^{i + 1}$')
        ax.plot(t, s['omega_d'][:, i], '--', label=rf'$\omega_d^{i + 1}$')
    ax.set_xlabel('t (s)')
    ax.set_ylabel(r'$\omega$, $\omega_d$ (rad/s)  [Fig. 5]')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper right', fontsize=7, ncol=2)

    ax3 = fig.add_subplot(gs[2:4, 0:2], projection='3d')
    p, pd = s['p'], s['p_d']
    ax3.plot(p[:, 0], p[:, 1], p[:, 2], 'b', label='vehicle')
    ax3.plot(pd[:, 0], pd[:, 1], pd[:, 2], 'r', label='desired')
    ax3.set_xlabel('x (m)')
    ax3.set_ylabel('y (m)')
    ax3.set_zlabel('z (m)')
    if frame == 'paper':
        ax3.invert_zaxis()  # z down
    ax3.set_title('3-D trajectory [Fig. 6]')
    ax3.legend()
    for k, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
        axp = fig.add_subplot(gs[2, 2 + k] if k < 2 else gs[3, 2])
        axp.plot(p[:, i], p[:, j], 'b', lw=1)
        axp.plot(pd[:, i], pd[:, j], 'r', lw=1)
        if frame == 'paper' and j == 2:
            axp.invert_yaxis()  # z down
        axp.set_xlabel(f'{comp[i]} (m)')
        axp.set_ylabel(f'{comp[j]} (m)')
        axp.grid(True, alpha=0.3)
    ax = fig.add_subplot(gs[3, 3])
    if s.get('vhat') is not None and s.get('v') is not None:
        ax.plot(t, np.linalg.norm(s['vhat'] - s['v'], axis=1), 'k', label=r'$|\hat v - v|$ (m/s)')
    if s.get('thrust') is not None:
        ax2 = ax.twinx()
        ax2.plot(t, s['thrust'], 'g', lw=1, label='thrust (N)')
        ax2.set_ylabel('thrust (N)', color='g')
    ax.set_yscale('log')
    ax.set_xlabel('t (s)')
    ax.set_title(r'velocity estimate error, thrust')
    ax.grid(True, alpha=0.3)
    fig.suptitle(title or f'vtol_tracking ({frame} frames)')
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    if figures is None:
        plt.close(fig)
    else:
        figures['paper_figure'] = fig
    return path


def wrench_comparison(
    recorded: dict,
    runs,
    path,
    frame: str = 'ros',
    title: str = '',
    window: tuple | None = None,
    figures: dict | None = None,
) -> Path:
    """Recorded vs replayed cmd/wrench (``vtol-tracking replay``): thrust and the three torques
    over time (left), and each replay minus the recorded command at the recorded stamps (right).

    recorded : {'t' (s), 'thrust' (N,), 'tau' (N, 3) N m body FLU}. runs : [(label, t, thrust,
    tau)] replays (same units and frame). window : (t0, t1) s to draw (default: all).
    ``frame='paper'`` draws the torques in the paper's body frame (FRD). ``figures``: as in
    :func:`plot_series` (key 'wrench_comparison'). Returns the PNG path.
    """
    plt = pyplot()
    if frame not in FRAMES:
        raise ValueError(f'frame must be one of {FRAMES}, got {frame!r}')
    conv = frames.vec_ros_to_paper if frame == 'paper' else (lambda x: np.asarray(x, float))
    axes_names = ('x', 'y', 'z') if frame == 'ros' else ('1', '2', '3')
    t_r = np.asarray(recorded['t'], dtype=float)
    rec = np.column_stack((recorded['thrust'], conv(np.asarray(recorded['tau']).reshape(-1, 3))))
    fig, axs = plt.subplots(
        4, 2, figsize=(13, 9), sharex=True, constrained_layout=True, squeeze=False
    )
    ylab = ['thrust T (N)'] + [rf'$\tau_{a}$ (N m)' for a in axes_names]
    dlab = [r'$\Delta T$ (N)'] + [rf'$\Delta\tau_{a}$ (N m)' for a in axes_names]
    lo, hi = window if window is not None else (-np.inf, np.inf)
    m_r = (t_r >= lo) & (t_r <= hi)
    for i in range(4):
        axs[i, 0].plot(t_r[m_r], rec[m_r, i], color='0.6', lw=3.0, label='recorded')
    styles = [dict(color='k', ls='--', lw=1.2)] + [
        dict(color=f'C{k}', lw=1.1) for k in range(len(runs))
    ]
    for k, (label, t, thrust, tau) in enumerate(runs):
        t = np.asarray(t, dtype=float)
        x = np.column_stack((thrust, conv(np.asarray(tau).reshape(-1, 3))))
        m = (t >= lo) & (t <= hi)
        st = styles[min(k, len(styles) - 1)]
        # the difference at the stamps both have (replayed stamps are a superset in lockstep)
        idx = np.searchsorted(t, t_r)
        ok = (idx < t.size) & m_r
        ok[ok] &= t[idx[ok]] == t_r[ok]
        for i in range(4):
            axs[i, 0].plot(t[m], x[m, i], label=label, **st)
            axs[i, 1].plot(t_r[ok], x[idx[ok], i] - rec[ok, i], label=label, **st)
    for i in range(4):
        axs[i, 0].set_ylabel(ylab[i])
        axs[i, 1].set_ylabel(dlab[i])
        for j in range(2):
            axs[i, j].grid(True, alpha=0.3)
    axs[0, 0].set_title('the commands', fontsize=9)
    axs[0, 1].set_title('replayed - recorded, at the recorded stamps', fontsize=9)
    axs[0, 0].legend(loc='upper right', fontsize=8)
    axs[0, 1].legend(loc='upper right', fontsize=8)
    axs[-1, 0].set_xlabel('t (s)')
    axs[-1, 1].set_xlabel('t (s)')
    where = 'body FLU' if frame == 'ros' else 'paper body frame (FRD)'
    fig.suptitle(f'{title}  ({where})' if title else where, fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    if figures is None:
        plt.close(fig)
    else:
        figures['wrench_comparison'] = fig
    return path


__all__ = [
    'wrench_comparison',
    'plot_series',
    'paper_figure',
    'plot_bag',
    'to_frame',
    'pyplot',
    'PlotUnavailable',
    'FRAMES',
]
