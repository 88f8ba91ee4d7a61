"""Per-control-point RMPs drawn top-down in the robot frame (the paper's Fig. 10 style).

Each control point gets its acceleration as a line (length ``accel_scale`` m per m/s²) and its
metric as an ellipse (axes along the metric's eigenvectors, half-lengths ∝ √eigenvalue, scaled
so the largest ellipse of the picture has half-length ``ellipse_size`` m). Robot frame: x
forward (drawn up), y left (drawn left), metres.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Ellipse


def _screen(xy: np.ndarray) -> np.ndarray:
    """Robot frame (x forward, y left) → plot coordinates (right, up)."""
    return np.stack((-xy[..., 1], xy[..., 0]), -1)


def draw_rmps(ax: plt.Axes, points: np.ndarray, accel: np.ndarray, metric: np.ndarray,
              colour: str = "tab:red", accel_scale: float = 1.0, ellipse_size: float = 0.1,
              label: str | None = None) -> None:
    """Accelerations (P, 2) m/s² and metrics (P, 2, 2) at control points (P, 2), robot frame."""
    eig, vec = np.linalg.eigh(0.5 * (metric + np.swapaxes(metric, -1, -2)))
    eig = np.clip(eig, 0.0, None)
    scale = ellipse_size / max(np.sqrt(eig.max(initial=0.0)), 1e-12)
    start = _screen(points)
    end = _screen(points + accel_scale * accel)
    for k in range(len(points)):
        ax.plot([start[k, 0], end[k, 0]], [start[k, 1], end[k, 1]], color=colour, lw=1.4,
                label=label if k == 0 else None)
        major = _screen(vec[k][:, 1])
        angle = np.degrees(np.arctan2(major[1], major[0]))
        width, height = 2 * scale * np.sqrt(eig[k, 1]), 2 * scale * np.sqrt(eig[k, 0])
        ax.add_patch(Ellipse(tuple(start[k]), width, height, angle=angle, fill=False,
                             color=colour, lw=0.8, alpha=0.8))


def draw_scene(ax: plt.Axes, outline: np.ndarray, obstacles: np.ndarray | None = None,
               waypoint: np.ndarray | None = None, extent: float = 1.2) -> None:
    """The car outline (P, 2), obstacle points (M, 2) and the waypoint (2,), robot frame."""
    ring = _screen(np.vstack((outline, outline[:1])))
    ax.plot(ring[:, 0], ring[:, 1], color="black", lw=1.0)
    if obstacles is not None and len(obstacles):
        pts = _screen(obstacles)
        ax.scatter(pts[:, 0], pts[:, 1], s=4, color="0.3")
    if waypoint is not None:
        w = _screen(np.clip(waypoint, -extent, extent))
        ax.scatter([w[0]], [w[1]], marker="*", s=60, color="tab:green", zorder=3)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-0.6 * extent, 1.4 * extent)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
