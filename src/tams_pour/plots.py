"""Figures of the motion analysis (thesis figs. 6.7, 6.8, 7.1, 7.5-7.9, table 7.1), matplotlib.

Every function returns the figure and the number of motion lines drawn, so a caller (or a
test) can check what the figure holds. Views are in the glass frame, metres: a side view
(y, z: the scale is on the +y side) and a top view (x, y), with the glass drawn.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from .files import atomic_path  # noqa: E402
from .motion import colours as colormaps  # noqa: E402
from .motion.motion import Motion  # noqa: E402
from .motion.smoothing import SmoothingResult  # noqa: E402

__all__ = ['GlassDrawing', 'motions_figure', 'smoothing_figures', 'table_figure', 'save']


@dataclass(frozen=True)
class GlassDrawing:
    outer_radius: float = 0.037
    height: float = 0.115
    bottom: float = 0.008


def _draw_glass(side, top, glass: GlassDrawing) -> None:
    r, h, b = glass.outer_radius, glass.height, glass.bottom
    side.add_patch(Rectangle((-r, -b), 2 * r, h, fill=True, alpha=0.25, color='tab:blue',
                             label='glass'))
    top.add_patch(Circle((0, 0), r, fill=True, alpha=0.25, color='tab:blue'))


def motions_figure(motions: Sequence[Motion], title: str, color: str = 'time',
                   glass: GlassDrawing = GlassDrawing(), amount_range=None,
                   out_of_range: Sequence[np.ndarray] | None = None):
    """Side and top view of ``motions`` with a colour bar in units; returns (figure, lines
    drawn). ``amount_range`` (kg): default the selection's own (colormaps.amount_range)."""
    if amount_range is None:
        amount_range = colormaps.amount_range(motions, color)
    fig, (side, top) = plt.subplots(1, 2, figsize=(12, 5.2))
    _draw_glass(side, top, glass)
    lines = 0
    for k, m in enumerate(motions):
        if len(m) < 2:
            continue
        rgba = colormaps.motion_colors(m, color, out_of_range[k] if out_of_range else None,
                                       amount_range)
        seg_colors = rgba[:-1]
        for ax, (i, j) in ((side, (1, 2)), (top, (0, 1))):
            points = m.position[:, [i, j]]
            segments = np.stack([points[:-1], points[1:]], axis=1)
            ax.add_collection(LineCollection(segments, colors=seg_colors, linewidths=0.9))
        lines += 1
    for ax, (xl, yl) in ((side, ('y (m)', 'z (m)')), (top, ('x (m)', 'y (m)'))):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.autoscale()
        ax.set_aspect('equal', adjustable='datalim')
        ax.grid(alpha=0.3)
    side.set_title('side view (glass frame)')
    top.set_title('top view (glass frame)')
    legend = {'time': 'colour: time, red -> green -> blue',
              'tilt': 'colour: tilt, blue (upright) -> pink (tilted)',
              'direction': 'colour: towards the glass blue, away red',
              'initial': f'colour: initial amount {amount_range[0] * 1000:.0f} g yellow -> '
                         f'{amount_range[1] * 1000:.0f} g red',
              'poured': f'colour: poured amount {amount_range[0] * 1000:.0f} g yellow -> '
                        f'{amount_range[1] * 1000:.0f} g red'}[color]
    fig.suptitle(f'{title} ({lines} motions; {legend}; failed black, out of area red)',
                 fontsize=10)
    fig.tight_layout()
    _colour_key(fig, (side, top), color, amount_range)
    return fig, lines


def _colour_key(fig, axes, color: str, amount_range) -> None:
    """A colour bar in the colour map's units (a legend for the two-colour direction map)."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import ListedColormap, Normalize
    from matplotlib.lines import Line2D
    if color == 'direction':
        axes[1].legend(handles=[Line2D([], [], color=colormaps.BLUE, label='towards the glass'),
                                Line2D([], [], color=colormaps.RED, label='away from it'),
                                Line2D([], [], color=colormaps.BLACK, label='failed motion')],
                       loc='upper right', fontsize=8)
        return
    s = np.linspace(0.0, 1.0, 256)
    if color == 'time':
        rgba, span, label = colormaps.heat(s), (0.0, 100.0), 'time (% of each motion)'
    elif color == 'tilt':
        rgba = colormaps.tilt_colors(s * np.pi * 0.75)
        span, label = (0.0, 135.0), 'tilt of the bottle axis (deg)'
    else:
        rgba = np.array([colormaps.amount_colors(1, x, 0.0, 1.0)[0] for x in s])
        span = (amount_range[0] * 1000, amount_range[1] * 1000)
        label = f'{color} amount (g)'
    mappable = ScalarMappable(Normalize(*span), ListedColormap(rgba))
    fig.colorbar(mappable, ax=list(axes), fraction=0.025, pad=0.02, label=label)


def smoothing_figures(original: Motion, result: SmoothingResult, kernels: int):
    """Fig. 6.7 (x over time with the kernel curves) and fig. 6.8 (xyz original vs smoothed,
    kernel weights per axis); returns ((fig_6_7, fig_6_8), lines drawn in fig 6.7)."""
    t = original.time
    fig7, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    a.plot(t, original.position[:, 0], color='tab:blue', lw=1)
    a.set_title('original x')
    curves = result.kernel_curves(0)
    for k in range(curves.shape[1]):
        b.plot(t, curves[:, k], color='0.7', lw=0.8)
    b.plot(t, original.position[:, 0], color='tab:blue', lw=0.8, alpha=0.6)
    b.plot(t, result.motion.position[:, 0], color='tab:red', lw=1.5)
    b.set_title(f'kernel-based x ({kernels} kernels, red; grey: the weighted kernels; blue: '
                f'original)', fontsize=9)
    for ax in (a, b):
        ax.set_xlabel('time (s)')
        ax.grid(alpha=0.3)
    a.set_ylabel('x (m)')
    fig7.tight_layout()
    lines7 = 2 + curves.shape[1]
    fig8 = plt.figure(figsize=(12, 4.8))
    ax3 = fig8.add_subplot(1, 2, 1, projection='3d')
    ax3.plot(*original.position.T, color='tab:blue', lw=0.8, label='original')
    ax3.plot(*result.motion.position.T, color='tab:red', lw=1.2, label='smoothed')
    ax3.set_xlabel('x (m)')
    ax3.set_ylabel('y (m)')
    ax3.set_zlabel('z (m)')
    ax3.legend()
    ax3.set_title(f'(a) motion and its {kernels}-kernel fit')
    bars = fig8.add_subplot(1, 2, 2)
    index = np.arange(kernels)
    weights = result.weights_
    assert weights is not None, 'a smoothing result without its weights'
    for j, (name, c) in enumerate((('x', 'tab:red'), ('y', 'tab:green'), ('z', 'tab:blue'))):
        bars.bar(index + (j - 1) * 0.27, weights[:, j], width=0.27, color=c, label=name)
    bars.set_xlabel('kernel')
    bars.set_ylabel('weight (m: the position near the kernel centre)')
    bars.legend()
    bars.set_title('(b) kernel weights')
    fig8.tight_layout()
    return (fig7, fig8), lines7


def table_figure(header: Sequence[str], rows: Sequence[Sequence[str]], title: str,
                 best: int | None = None):
    fig, ax = plt.subplots(figsize=(10, 0.45 * (len(rows) + 2) + 0.6))
    ax.axis('off')
    table = ax.table(cellText=[list(r) for r in rows], colLabels=list(header), loc='center',
                     cellLoc='center')
    table.auto_set_font_size(False)
    table.set_fontsize(9)
    table.scale(1, 1.3)
    if best is not None:
        for col in range(len(header)):
            table[best + 1, col].set_facecolor('#cfe2ff')
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig, len(rows)


def save(fig, path: str) -> str:
    """Save a figure as PNG atomically; returns the path."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format='png', dpi=110)
    plt.close(fig)
    return path


def pour_figures(plan, kin, tool2mouth, tool: str, limits, title: str):
    """Figs. 7.13 (bottle speed human vs robot), 7.14 (joint speeds and accelerations) and
    7.16 (the human vs the robot timeline per axis) of a planned pour; returns the figures."""
    pour = plan.pour
    human_t = plan.human_time - plan.human_time[0]
    human_v = np.linalg.norm(np.gradient(plan.human_mouth, human_t, axis=0), axis=1)
    robot_mouth = (kin.fk(pour.q, tool) @ tool2mouth)[:, :3, 3]
    robot_v = np.linalg.norm(np.gradient(robot_mouth, pour.t, axis=0), axis=1)
    f13, ax = plt.subplots(figsize=(10, 4))
    ax.plot(human_t, human_v, label='human (recorded time)', color='tab:blue')
    ax.plot(pour.t, robot_v, label='robot (its own time)', color='tab:red')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('bottle mouth speed (m/s)')
    ax.legend()
    ax.grid(alpha=0.3)
    ax.set_title(f'{title}: bottle speed (fig. 7.13); duration ratio '
                 f'{plan.fidelity.duration_ratio:.2f}', fontsize=10)
    f13.tight_layout()
    whole = plan.trajectory
    f14, (a, b) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    for j in range(6):
        a.plot(whole.t, whole.qd[:, j], label=kin.joint_names[j].replace('ur5_', ''))
        b.plot(whole.t, whole.qdd[:, j])
    for ax_, lim, unit in ((a, limits.velocity, 'rad/s'), (b, limits.acceleration, 'rad/s^2')):
        ax_.axhline(lim.min(), color='k', ls='--', lw=0.8)
        ax_.axhline(-lim.min(), color='k', ls='--', lw=0.8)
        ax_.set_ylabel(unit)
        ax_.grid(alpha=0.3)
        for edge in (plan.pour_start, plan.pour_start + pour.duration):
            ax_.axvline(edge, color='0.5', lw=0.8)
    a.legend(ncol=3, fontsize=8)
    a.set_title(f'{title}: joint speeds and accelerations (fig. 7.14); dashed: limits, '
                'grey: the pour', fontsize=10)
    b.set_xlabel('time (s)')
    f14.tight_layout()
    f16, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    robot_at_human = plan.robot_mouth
    for k, (ax_, name) in enumerate(zip(axes, 'xyz')):
        ax_.plot(human_t, plan.human_mouth[:, k], label=f'{name} human', color='tab:blue')
        ax_.plot(human_t, robot_at_human[:, k], label=f'{name} robot at the same time',
                 color='tab:red', ls='--')
        ax_.set_ylabel(f'{name} (m, base frame)')
        ax_.legend(fontsize=8)
        ax_.grid(alpha=0.3)
    axes[0].set_title(f'{title}: human vs robot timeline (fig. 7.16); synchronised deviation '
                      f'median {plan.fidelity.deviation_median * 1000:.1f} mm', fontsize=10)
    axes[-1].set_xlabel('human time (s)')
    f16.tight_layout()
    return f13, f14, f16
