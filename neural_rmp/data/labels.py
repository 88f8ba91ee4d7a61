"""Labels computed by the expert at load time (docs/reference.md, "Data, labels, networks and
training"), vectorised over a batch.

From the stored scan, the expert's extra obstacle points, the (augmented) odometry and the
(augmented) waypoint, the expert gives the three heads' targets:

- ``rmp`` (B, P, 5): per control point the combined acceleration (ẍ, ÿ) m/s² and the metric's
  upper triangle (m11, m12, m22), robot frame — the paper's RMP head;
- ``depth`` (B, beams): the scan, m;
- ``controls`` (B, 2): the expert's command [v̇ m/s², ψ̇ rad/s] (ψ̇ clipped to the limit);
- ``rmp_obstacle`` (B, P, 5), on request: the obstacle RMPs alone in the same layout (their
  resolved accelerations and metrics), the part of the expert's decision that needs vision;
- ``depth_all`` (B, beams + K), on request: the scan followed by the ranges (m, from the laser
  mount) of the K rear beams an expert with ``rear_sensing=map`` cast into the laser's blind
  sector when the frame was recorded (stored as its first K extra obstacle points).
"""

from __future__ import annotations

import numpy as np

from neural_rmp.geometry2d import beam_end_points
from neural_rmp.rmp.expert import Expert, ExpertOutput
from neural_rmp.rmp.packed import pack_rmp


class Labeller:
    """The expert applied to stored frames. ``angles`` (beams,) rad and ``mount`` (x, y) m are
    the laser geometry the scans were taken with; ``rear_beams``: K of ``depth_all`` (0: not
    labelled)."""

    def __init__(self, expert: Expert, angles: np.ndarray, mount: np.ndarray,
                 obstacle_rmps: bool = False, rear_beams: int = 0) -> None:
        self.expert = expert
        self.obstacle_rmps = obstacle_rmps
        self.rear_beams = int(rear_beams)
        self.angles = np.asarray(angles, dtype=float)
        self.mount = np.asarray(mount, dtype=float)
        self._cos, self._sin = np.cos(self.angles), np.sin(self.angles)
        self.scan_in_view = expert.params.scan_in_view(self.angles)  # None: every beam

    def obstacles(self, batch: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray | None]:
        """The expert's obstacle points (B, M, 2) and validity mask (None when all valid)."""
        points = beam_end_points(batch["scan"], self._cos, self._sin, self.mount)
        if "extra_obstacles" not in batch:  # the scan alone (rear_sensing=none)
            return points, None
        extra, valid = batch["extra_obstacles"], batch["extra_valid"]
        if extra.shape[1] == 0:
            return points, None
        points = np.concatenate((points, extra), axis=1)
        if valid.all() and self.scan_in_view is None:
            return points, None
        scan_valid = np.broadcast_to(True if self.scan_in_view is None else self.scan_in_view,
                                     batch["scan"].shape)
        return points, np.concatenate((scan_valid, valid), axis=1)

    def decide(self, batch: dict[str, np.ndarray]) -> ExpertOutput:
        obstacles, mask = self.obstacles(batch)
        return self.expert.solve(batch["steering"], batch["yaw_rate"], batch["local_velocity"],
                                 obstacles, batch["waypoint"], mask)

    def __call__(self, batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = self.decide(batch)
        labels = {"rmp": pack_rmp(out.accel, out.metric), "depth": batch["scan"].copy(),
                  "controls": out.controls}
        if self.obstacle_rmps:
            obstacles, mask = self.obstacles(batch)
            labels["rmp_obstacle"] = pack_rmp(*self.expert.obstacle_rmps(
                batch["yaw_rate"], batch["local_velocity"], obstacles, mask))
        if self.rear_beams:
            rear = batch["extra_obstacles"][:, :self.rear_beams] - self.mount
            labels["depth_all"] = np.concatenate((batch["scan"], np.hypot(rear[..., 0],
                                                                          rear[..., 1])), 1)
        return labels
