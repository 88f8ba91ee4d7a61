"""Top-down trajectory pictures in the style of the paper's Fig. 5 and Fig. 8.

Red arrow: start pose; line: path of the wheelbase midpoint; grey outlines: the car every few
steps; star: goal; cross: first collision. World frame, metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, FancyArrow, Polygon

OUTCOME_COLOURS = {"reached": "tab:green", "collision": "tab:red", "timeout": "tab:orange",
                   "stuck": "tab:orange", "unreachable": "tab:grey", "unmapped": "tab:grey"}


def draw_shapes(ax: plt.Axes, segments: np.ndarray, discs: np.ndarray) -> None:
    """Walls as black lines, discs as grey circles."""
    for (x0, y0), (x1, y1) in segments:
        ax.plot([x0, x1], [y0, y1], color="black", lw=1.5)
    for x, y, r in discs:
        ax.add_patch(Circle((x, y), r, color="0.5"))


def draw_run(ax: plt.Axes, poses: np.ndarray, outline: np.ndarray, goal: np.ndarray,
             outcome: str, collision_at: np.ndarray | None = None, every: int = 10) -> None:
    """One trajectory: poses (T, 3) world, outline (P, 2) robot frame, goal (2,)."""
    colour = OUTCOME_COLOURS.get(outcome, "tab:blue")
    ax.plot(poses[:, 0], poses[:, 1], color=colour, lw=1.5)
    for x, y, th in poses[::every]:
        c, s = np.cos(th), np.sin(th)
        world = np.stack((x + c * outline[:, 0] - s * outline[:, 1],
                          y + s * outline[:, 0] + c * outline[:, 1]), axis=-1)
        ax.add_patch(Polygon(world, closed=True, fill=False, ec="0.6", lw=0.6))
    x, y, th = poses[0]
    length = 0.4
    ax.add_patch(FancyArrow(x, y, length * np.cos(th), length * np.sin(th), width=0.04,
                            head_width=0.14, head_length=0.12, color="red",
                            length_includes_head=True))
    ax.plot(*goal, marker="*", color="gold", markersize=14, markeredgecolor="black")
    if collision_at is not None:
        ax.plot(*collision_at, marker="x", color="red", markersize=14, mew=3)


def scenario_figure(runs: Sequence, outline: np.ndarray, title: str) -> plt.Figure:
    """One panel per scripted run plus speed and steering over time."""
    n = len(runs)
    fig, axes = plt.subplots(2, n, figsize=(3.6 * n, 7.0), squeeze=False,
                             gridspec_kw={"height_ratios": [3, 1.4]})
    for i, run in enumerate(runs):
        ax = axes[0, i]
        draw_shapes(ax, run.scenario.shapes.segments, run.scenario.shapes.discs)
        draw_run(ax, run.poses, outline, run.scenario.waypoints[-1], run.outcome,
                 run.collision_at)
        wp = run.scenario.waypoints
        if len(wp) > 1:
            ax.plot(wp[:-1, 0], wp[:-1, 1], "o", color="tab:blue", ms=4)
        pad = 0.8
        xs = np.concatenate((run.poses[:, 0], wp[:, 0]))
        ys = np.concatenate((run.poses[:, 1], wp[:, 1]))
        ax.set_xlim(xs.min() - pad, xs.max() + pad)
        ax.set_ylim(ys.min() - pad, ys.max() + pad)
        ax.set_aspect("equal")
        ax.set_title(f"{run.scenario.name}: {run.outcome} ({run.duration * 0.1:.1f} s)",
                     fontsize=9)
        ax.set_xlabel("x (m)")
        t = np.arange(len(run.speed)) * 0.1
        ts = axes[1, i]
        ts.plot(t, run.speed, label="speed (m/s)")
        ts.plot(t, run.steering, label="steering (rad)")
        ts.axhline(0.0, color="0.7", lw=0.5)
        ts.set_xlabel("t (s)")
        if i == 0:
            axes[0, i].set_ylabel("y (m)")
            ts.legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def draw_episodes(ax: plt.Axes, floorplan, results: Sequence, outline: np.ndarray, title: str,
                  max_episodes: int = 12) -> None:
    """Sampled trajectories on the floorplan (one panel of Fig. 8): planned path dotted, start
    arrow, collision cross, goal star; colour by outcome; outcome counts in the title."""
    from neural_rmp.sim.maps.atlas import draw_floorplan

    draw_floorplan(ax, floorplan)
    for r in list(results)[:max_episodes]:
        ax.plot(r.spec.path[:, 0], r.spec.path[:, 1], ":", color="0.55", lw=0.8)
        draw_run(ax, r.poses, outline, np.asarray(r.spec.goal), r.outcome,
                 None if r.collision_at is None else np.asarray(r.collision_at), every=25)
    counts = {k: sum(r.outcome == k for r in results) for k in OUTCOME_COLOURS}
    ax.set_title(f"{title}\n" + ", ".join(f"{k} {v}" for k, v in counts.items() if v), fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def episodes_figure(floorplan, results: Sequence, outline: np.ndarray, title: str,
                    max_episodes: int = 12) -> plt.Figure:
    """The paper's Fig. 8 for one agent in one space."""
    fig, ax = plt.subplots(figsize=(8, 7))
    draw_episodes(ax, floorplan, results, outline, title, max_episodes)
    fig.tight_layout()
    return fig


def comparison_figure(floorplan, agents: dict[str, Sequence], outline: np.ndarray, space: str,
                      max_episodes: int = 12) -> plt.Figure:
    """Fig. 8 side by side: one panel per agent, the same episodes (same seed) in each."""
    n = len(agents)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 5.0), squeeze=False)
    for ax, (label, results) in zip(axes[0], agents.items(), strict=True):
        draw_episodes(ax, floorplan, results, outline, f"{label} in {space}", max_episodes)
    fig.tight_layout()
    return fig
