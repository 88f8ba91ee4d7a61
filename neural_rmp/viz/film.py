"""Films and RMP pictures of evaluated episodes (the paper's Fig. 10 and its video).

:class:`EpisodeFilm` watches a rollout (a RolloutObserver) and keeps, for the filmed episodes,
each step's camera image, pose, waypoint, scan end points and RMPs: the network's prediction
(``rmp`` agents) and the expert's own RMPs for the same state (an ExpertAgent of its own, so
obstacle memory and escapes are the expert's). :func:`write_film` writes an MP4 (OpenCV): the
camera view with the RMP accelerations projected into it, the top-down map with the path so
far, and the RMPs top-down in the robot frame (lines: accelerations; ellipses: metrics).
:func:`rmp_figure` draws a few steps of one episode as a still (Fig. 10).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from neural_rmp.io import atomic_path
from neural_rmp.rmp.packed import unpack_rmp
from neural_rmp.rollout import Observation
from neural_rmp.sim.world.sensors import CameraParams

PREDICTED, EXPERT = "tab:blue", "tab:red"


@dataclass
class FilmFrame:
    """One step of a filmed car: image (H, W, 3) uint8; pose (x, y, θ) world; waypoint (2,),
    obstacles (M, 2) robot frame; RMPs as (accel (P, 2), metric (P, 2, 2)) or None;
    controls [v̇, ψ̇]; speed m/s; the laser's ranges (beams,) m; steering rad; yaw rate
    rad/s."""

    image: np.ndarray
    pose: np.ndarray
    waypoint: np.ndarray
    obstacles: np.ndarray
    predicted: tuple[np.ndarray, np.ndarray] | None
    expert: tuple[np.ndarray, np.ndarray] | None
    controls: np.ndarray
    speed: float
    ranges: np.ndarray | None = None
    steering: float = 0.0
    yaw_rate: float = 0.0


def _subset(obs: Observation, rows: np.ndarray) -> Observation:
    return Observation(obs.state.select(rows), obs.ranges[rows], obs.obstacles[rows],
                       obs.waypoint[rows], None if obs.images is None else obs.images[rows],
                       obs.car_index[rows])


class EpisodeFilm:
    """Records the episodes ``filmed`` (indices into the rollout's episode list)."""

    def __init__(self, agent, filmed: Sequence[int], expert_agent=None) -> None:
        self.agent = agent
        self.filmed = np.asarray(sorted(set(int(k) for k in filmed)), dtype=np.int64)
        self.expert_agent = expert_agent
        self.frames: dict[int, list[FilmFrame]] = {int(k): [] for k in self.filmed}
        self.outcomes: dict[int, str] = {}
        if expert_agent is not None:
            expert_agent.reset(0)

    def step(self, step: int, obs: Observation, controls: np.ndarray,
             planned: np.ndarray | None = None) -> None:
        rows = np.flatnonzero(np.isin(obs.car_index, self.filmed))
        if rows.size == 0 or obs.images is None:
            return
        predicted = getattr(self.agent, "last_prediction", None)
        spec = getattr(self.agent, "spec", None)
        rmp_head = bool(spec is not None and spec.point_rmps)
        expert = None
        if self.expert_agent is not None:
            sub = _subset(obs, rows)
            inputs = self.expert_agent.inputs(sub)
            expert = self.expert_agent.expert.solve_state(sub.state, inputs.obstacles,
                                                          inputs.waypoint, inputs.mask)
        s = obs.state
        for j, row in enumerate(rows):
            mine = None
            if rmp_head and predicted is not None:
                mine = unpack_rmp(predicted[row])
            theirs = None if expert is None else (expert.accel[j], expert.metric[j])
            self.frames[int(obs.car_index[row])].append(FilmFrame(
                obs.images[row].copy(), np.array([s.x[row], s.y[row], s.theta[row]]),
                obs.waypoint[row].copy(), obs.obstacles[row].copy(), mine, theirs,
                np.asarray(controls[row], float).copy(), float(s.speed[row]),
                obs.ranges[row].copy(), float(s.steering[row]), float(s.yaw_rate[row])))

    def finish(self, episodes: np.ndarray, outcomes: list[str]) -> None:
        for k, outcome in zip(episodes, outcomes, strict=True):
            if int(k) in self.frames:
                self.outcomes[int(k)] = outcome


def _draw_camera(ax: plt.Axes, frame: FilmFrame, points: np.ndarray, camera: CameraParams,
                 horizon: float) -> None:
    """The camera image with each control point's acceleration drawn as the floor point it
    would reach in ``horizon`` s² (x + a t²) — where the RMPs push the car."""
    ax.imshow(frame.image, extent=(0, camera.width, camera.height, 0))
    for rmp, colour in ((frame.expert, EXPERT), (frame.predicted, PREDICTED)):
        if rmp is None:
            continue
        ahead = points + horizon * rmp[0]
        start, ok0 = camera.project(points)
        end, ok1 = camera.project(ahead)
        for k in np.flatnonzero(ok1):
            a = start[k] if ok0[k] else end[k]
            ax.plot([a[0], end[k, 0]], [a[1], end[k, 1]], color=colour, lw=1.2)
            ax.plot(*end[k], "o", color=colour, ms=2.5)
    ax.set_xlim(0, camera.width)
    ax.set_ylim(camera.height, 0)
    ax.axis("off")


def _draw_rmps(ax: plt.Axes, frame: FilmFrame, points: np.ndarray) -> None:
    from neural_rmp.viz.rmp import draw_rmps, draw_scene

    draw_scene(ax, points, frame.obstacles, frame.waypoint)
    if frame.expert is not None:
        draw_rmps(ax, points, *frame.expert, EXPERT, label="expert")
    if frame.predicted is not None:
        draw_rmps(ax, points, *frame.predicted, PREDICTED, label="predicted")
    if frame.expert is not None or frame.predicted is not None:
        ax.legend(loc="lower right", fontsize=7)


def _draw_map(ax: plt.Axes, floorplan, frames: Sequence[FilmFrame], upto: int, goal,
              points: np.ndarray) -> None:
    from neural_rmp.sim.maps.atlas import draw_floorplan
    from neural_rmp.viz.trajectories import draw_run

    draw_floorplan(ax, floorplan)
    poses = np.array([f.pose for f in frames[:upto + 1]])
    draw_run(ax, poses, points, np.asarray(goal), "running", every=10**9)
    x, y, _ = poses[-1]
    ax.set_xlim(x - 4, x + 4)
    ax.set_ylim(y - 4, y + 4)
    ax.set_xticks([])
    ax.set_yticks([])


def _canvas(fig: plt.Figure) -> np.ndarray:
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return rgba[..., :3].copy()


def write_film(path: str | Path, frames: Sequence[FilmFrame], floorplan, goal,
               points: np.ndarray, camera: CameraParams, title: str, dt: float = 0.1,
               horizon: float = 1.0, show_progress: bool = False) -> Path:
    """An H.264 MP4 (yuv420p, fast start: plays in browsers and on GitHub) of one episode in
    real time (a frame per ``dt`` s), written atomically; three panels per frame. The encoder
    is the ffmpeg that imageio-ffmpeg ships in its wheel."""
    import imageio_ffmpeg
    from tqdm import tqdm

    path = Path(path)
    if not frames:
        raise ValueError(f"{path}: no frames to film")
    encoder = None
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.2), dpi=80)
    try:
        with atomic_path(path, suffix=".mp4") as tmp:  # ffmpeg picks the container by suffix
            for k in tqdm(range(len(frames)), desc=path.name, unit="frame",
                          disable=not show_progress):
                for ax in axes:
                    ax.clear()
                frame = frames[k]
                _draw_camera(axes[0], frame, points, camera, horizon)
                _draw_map(axes[1], floorplan, frames, k, goal, points)
                _draw_rmps(axes[2], frame, points)
                fig.suptitle(f"{title} — t {k * dt:4.1f} s, speed {frame.speed:+.2f} m/s, "
                             f"v̇ {frame.controls[0]:+.2f}, ψ̇ {frame.controls[1]:+.2f}",
                             fontsize=9)
                rgb = _canvas(fig)
                if encoder is None:
                    size = (rgb.shape[1] // 2 * 2, rgb.shape[0] // 2 * 2)  # yuv420p: even
                    encoder = imageio_ffmpeg.write_frames(
                        str(tmp), size, fps=1.0 / dt, codec="libx264", pix_fmt_in="rgb24",
                        pix_fmt_out="yuv420p", macro_block_size=2, quality=None,
                        output_params=["-crf", "23", "-preset", "veryfast",
                                       "-movflags", "+faststart"], ffmpeg_log_level="error")
                    encoder.send(None)
                encoder.send(np.ascontiguousarray(rgb[:size[1], :size[0]]))
            encoder.close()
            encoder = None
    finally:
        plt.close(fig)
        if encoder is not None:
            encoder.close()
    return path


def rmp_figure(frames: Sequence[FilmFrame], points: np.ndarray, camera: CameraParams,
               title: str, count: int = 4, horizon: float = 1.0, dt: float = 0.1
               ) -> plt.Figure:
    """The paper's Fig. 10: ``count`` steps of an episode, each the camera view with the
    projected RMP accelerations over a top-down view of the per-point RMPs."""
    picks = np.unique(np.linspace(0, len(frames) - 1, count).round().astype(int))
    fig, axes = plt.subplots(2, len(picks), figsize=(3.0 * len(picks), 6.0), squeeze=False)
    for j, k in enumerate(picks):
        _draw_camera(axes[0, j], frames[k], points, camera, horizon)
        axes[0, j].set_title(f"t = {k * dt:.1f} s", fontsize=9)
        _draw_rmps(axes[1, j], frames[k], points)
    legend = ("predicted (blue) and expert (red) RMPs" if any(f.predicted is not None
                                                               for f in frames)
              else "the expert's RMPs (red)")
    fig.suptitle(f"{title}: {legend}", fontsize=10)
    fig.tight_layout()
    return fig
