"""Episode sampling (docs/reference.md, "Episodes, planner and outcomes"): start and goal are
distinct reachable cells at least
``min_path_length`` m apart along the planned path; the heading is uniform in [0, 2π)
(``heading="uniform"``, the paper's protocol), along the path's first 0.5 m (``"path"``) or
facing away from it, within ±45° of the reverse direction (``"behind"``: the manoeuvre the
learned agents fail most, for DAgger). The three draw the same random numbers, so a seed gives
the same starts and goals whatever the heading rule."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neural_rmp.config import human
from neural_rmp.sim.maps.generator import stable_seed
from neural_rmp.sim.planning.planner import NoPathError, Planner

HEADINGS = ("uniform", "path", "behind")


@dataclass(frozen=True)
class EpisodeSpec:
    """Start pose (x, y, θ), goal (x, y) and the planned path (N, 2), world frame."""

    start: tuple[float, float, float]
    goal: tuple[float, float]
    path: np.ndarray

    @property
    def path_length(self) -> float:
        return float(np.hypot(*np.diff(self.path, axis=0).T).sum())


def sample_episodes(name: str, planner: Planner, count: int, seed: int, clearance: float,
                    min_path_length: float = 3.0, heading: str = "uniform") -> list[EpisodeSpec]:
    """``count`` episodes in space ``name``, the same for the same (name, seed).

    Starts and goals lie on cells at least ``clearance`` m from any obstacle, so the car fits
    there at any heading; the path must exist and be at least ``min_path_length`` m long.
    """
    if heading not in HEADINGS:
        raise ValueError(f"heading must be one of {HEADINGS}, got {heading!r}")
    rng = np.random.default_rng([seed, stable_seed(name) % 2**32])
    plan = planner.floorplan
    where = getattr(plan, "source", None) or name  # a map's file, else the space's name
    cells = np.argwhere(planner.clearance >= clearance)
    if len(cells) < 2:
        raise NoPathError(f"{where}: no free cell has {human(clearance)} m of clearance for a "
                          "start (nothing drivable for this car at this resolution)")
    episodes: list[EpisodeSpec] = []
    attempts = 0
    while len(episodes) < count:
        attempts += 1
        if attempts > 100 * count + 100:
            raise NoPathError(f"{where}: found only {len(episodes)} of {count} start/goal "
                              f"pairs at least {human(min_path_length)} m apart along a path")
        a, b = rng.integers(len(cells), size=2)
        if a == b:
            continue
        start, goal = plan.cell_to_world(cells[a]), plan.cell_to_world(cells[b])
        theta = float(rng.uniform(0.0, 2 * np.pi))
        try:
            path = planner.plan(start, goal)
        except NoPathError:
            continue
        if heading != "uniform":
            ahead = path[min(10, len(path) - 1)] - path[0]
            along = float(np.arctan2(ahead[1], ahead[0]))
            # behind: the uniform draw mapped to a jitter in [-45°, 45°) about the reverse
            jitter = (theta / (2 * np.pi) - 0.5) * (np.pi / 2)
            theta = along if heading == "path" else float(
                np.mod(along + np.pi + jitter, 2 * np.pi))
        spec = EpisodeSpec((float(start[0]), float(start[1]), theta),
                           (float(goal[0]), float(goal[1])), path)
        if spec.path_length >= min_path_length:
            episodes.append(spec)
    return episodes
