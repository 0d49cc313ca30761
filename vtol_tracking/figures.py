"""The paper's figures (Figs. 2-6) from a series dict, shared by the offline trace and bags.

Series keys (arrays; REP-103 frames unless noted): t, e, ev, qe, omega, omega_d, p, p_d,
and optionally vhat, v, thrust, tau. ``frame='paper'`` redraws in the paper's z-down frames
through core.frames, so the panels can be laid beside the article's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .bag.plot import to_frame  # the one series frame map (through core.frames)


def paper_figure(series: dict, path, frame: str = 'ros', title: str = '') -> Path:
    """One PNG with e (Fig. 2), v~ (Fig. 3), q~ (Fig. 4), omega vs omega_d (Fig. 5), the 3-D path
    with plane projections (Fig. 6), v_hat vs v, thrust and torque."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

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
    plt.close(fig)
    return path
