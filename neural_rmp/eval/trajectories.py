"""Stored trajectories of evaluated episodes (``trajectories_SPACE.npz`` in a run directory), so
a report can draw agents side by side without driving them again. World frame, metres, rad."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from neural_rmp.io import atomic_path
from neural_rmp.rollout import EpisodeResult
from neural_rmp.sim.planning.episodes import EpisodeSpec


def save_results(path: str | Path, results: Sequence[EpisodeResult]) -> Path:
    """Write episodes (their poses, plans, goals, outcomes, collision points) atomically."""
    path = Path(path)
    results = list(results)
    poses = [np.asarray(r.poses, float).reshape(-1, 3) for r in results]
    paths = [np.asarray(r.spec.path, float).reshape(-1, 2) for r in results]
    arrays = {
        "poses": np.concatenate(poses) if poses else np.zeros((0, 3)),
        "pose_counts": np.array([len(p) for p in poses], dtype=np.int64),
        "paths": np.concatenate(paths) if paths else np.zeros((0, 2)),
        "path_counts": np.array([len(p) for p in paths], dtype=np.int64),
        "starts": np.array([r.spec.start for r in results], float).reshape(-1, 3),
        "goals": np.array([r.spec.goal for r in results], float).reshape(-1, 2),
        "outcomes": np.array([r.outcome for r in results], dtype="U16"),
        "steps": np.array([r.steps for r in results], dtype=np.int64),
        "travelled": np.array([r.travelled for r in results], float),
        "collision_at": np.array([(np.nan, np.nan) if r.collision_at is None
                                  else r.collision_at for r in results], float).reshape(-1, 2),
    }
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)
    return path


def load_results(path: str | Path) -> list[EpisodeResult]:
    """Episodes written by :func:`save_results`; a damaged file is a ValueError naming it."""
    path = Path(path)
    try:
        with np.load(path) as data:
            a = {k: data[k] for k in data.files}
        pose_split = np.cumsum(a["pose_counts"])[:-1]
        path_split = np.cumsum(a["path_counts"])[:-1]
        poses = np.split(a["poses"], pose_split)
        paths = np.split(a["paths"], path_split)
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: not a trajectories file ({exc})") from None
    out = []
    for k in range(len(a["outcomes"])):
        hit = a["collision_at"][k]
        spec = EpisodeSpec(tuple(a["starts"][k]), tuple(a["goals"][k]), paths[k])
        out.append(EpisodeResult(spec, str(a["outcomes"][k]), int(a["steps"][k]),
                                 float(a["travelled"][k]), poses[k],
                                 None if np.isnan(hit).any() else tuple(hit)))
    return out
