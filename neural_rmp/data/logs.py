"""Recorded driving logs (what a real car records) → expert-labelled shards for fine-tuning.

Log format (HDF5, one file per drive; units SI, robot frame x forward, y left):

- ``images`` uint8 (T, H, W, 3): camera frames, RGB;
- ``scan`` float32 (T, beams): laser ranges, m; ``laser/angles`` (beams,) rad with attribute
  ``mount`` (x, y) m of the laser in the robot frame;
- ``speed`` (T,) m/s, ``steering`` (T,) rad, ``yaw_rate`` (T,) rad/s: odometry;
- ``waypoint`` (T, 2) m: the local goal the car was driving to, robot frame;
- optional ``pose`` (T, 3) (x, y, θ) world odometry (the default expert's obstacle memory uses
  it; without it the pose is dead-reckoned from speed and yaw rate), optional ``episode`` (T,)
  int (segments of one drive);
- attribute ``dt``: seconds between frames.

``python -m neural_rmp.data.logs import LOG.h5 [LOG2.h5 ...] --out data/finetune`` drives the
configured expert over each log (its obstacle memory and escape logic see the frames in order;
an expert configured with ``rear_sensing=map`` uses ``memory`` instead: a log has no map),
stores what its labels need and writes shards in the usual format and manifest
(data/README.md); ``train.py experiment=finetune init_from=CKPT data.dir=data/finetune``
fine-tunes a checkpoint on them. ``record`` drives the expert in a simulated space, optionally
in another visual style, and writes such a log (tests, or a stand-in for a real car).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import h5py
import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from neural_rmp.agents.behaviour import ExpertBehaviour
from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.config import one_line
from neural_rmp.data.recorder import EpisodeRecorder
from neural_rmp.data.shards import (
    ShardRecord,
    ShardWriter,
    add_to_manifest,
    declared_shapes,
    shard_name,
)
from neural_rmp.geometry2d import beam_end_points
from neural_rmp.io import atomic_path
from neural_rmp.limits import InputTooLarge, check_declared
from neural_rmp.rmp import CarState, Expert
from neural_rmp.rollout import Observation
from neural_rmp.sim.planning.episodes import EpisodeSpec

REQUIRED = {"images": 4, "scan": 2, "speed": 1, "steering": 1, "yaw_rate": 1, "waypoint": 2}


class LogError(ValueError):
    """A log that cannot be imported; the message names the file and the dataset."""


def write_log(path: str | Path, frames: dict[str, np.ndarray], angles: np.ndarray,
              mount, dt: float) -> Path:
    """Write a log file atomically (``frames``: the datasets of the format)."""
    path = Path(path)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for name, values in frames.items():
            values = np.asarray(values)
            chunks = (1, *values.shape[1:]) if name == "images" else None
            f.create_dataset(name, data=values, chunks=chunks)
        laser = f.create_dataset("laser/angles", data=np.asarray(angles, float))
        laser.attrs["mount"] = np.asarray(mount, float)
        f.attrs["dt"] = float(dt)
    return path


def check_log_shapes(f: h5py.File, path: Path) -> None:
    """LogError when the log's declared shapes disagree (frames, dimensions) or claim more
    than the file can hold; read from the headers, before any dataset is read."""
    frames = f["images"].shape[0] if f["images"].ndim else -1
    for name, ndim in {**REQUIRED, "pose": 2, "episode": 1}.items():
        if name not in f:
            continue
        shape = f[name].shape
        if len(shape) != ndim or shape[0] != frames:
            raise LogError(f"{path}: dataset {name} has shape {shape}; expected {ndim} "
                           f"dimensions and {frames} frames (those of images)")
    try:
        check_declared(declared_shapes(f), frames, path.stat().st_size, str(path))
    except InputTooLarge as exc:
        raise LogError(str(exc)) from None


def read_log(path: str | Path) -> dict:
    """The arrays of a log, checked: every required dataset, equal lengths, finite values."""
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: log does not exist")
    try:
        with h5py.File(path, "r") as f:
            missing = [n for n in (*REQUIRED, "laser/angles") if n not in f]
            if missing:
                raise LogError(f"{path}: missing dataset(s) {', '.join(missing)}")
            check_log_shapes(f, path)
            out = {name: f[name][()] for name in (*REQUIRED, "pose", "episode") if name in f}
            out["angles"] = f["laser/angles"][()]
            out["mount"] = np.asarray(f["laser/angles"].attrs.get("mount", (0.0, 0.0)), float)
            if "dt" not in f.attrs:
                raise LogError(f"{path}: missing attribute dt (seconds between frames)")
            out["dt"] = float(f.attrs["dt"])
    except OSError as exc:
        raise LogError(f"{path}: not a readable HDF5 log ({exc})") from None
    length = len(out["images"])
    for name, ndim in REQUIRED.items():
        if out[name].ndim != ndim or len(out[name]) != length:
            raise LogError(f"{path}: dataset {name} has shape {out[name].shape}; expected "
                           f"{ndim} dimensions and {length} frames")
        if name != "images" and not np.isfinite(out[name]).all():
            raise LogError(f"{path}: dataset {name} holds NaN or infinite values")
    if out["scan"].shape[1] != len(out["angles"]):
        raise LogError(f"{path}: scan has {out['scan'].shape[1]} beams, laser/angles "
                       f"{len(out['angles'])}")
    if out["images"].shape[-1] != 3 or out["images"].dtype != np.uint8:
        raise LogError(f"{path}: images must be uint8 (T, H, W, 3) RGB")
    if length == 0:
        raise LogError(f"{path}: the log holds no frames")
    return out


def dead_reckon(speed: np.ndarray, yaw_rate: np.ndarray, dt: float) -> np.ndarray:
    """Poses (T, 3) from speed m/s and yaw rate rad/s, starting at the origin."""
    theta = np.concatenate(([0.0], np.cumsum(yaw_rate[:-1] * dt)))
    step = speed * dt
    x = np.concatenate(([0.0], np.cumsum((step * np.cos(theta))[:-1])))
    y = np.concatenate(([0.0], np.cumsum((step * np.sin(theta))[:-1])))
    return np.stack((x, y, theta), -1)


def import_log(log: str | Path, cfg: DictConfig, out_dir: str | Path) -> ShardRecord:
    """Label a log with the configured expert and write it as a shard of ``out_dir``."""
    from neural_rmp.data.shards import code_version, sha256

    log = Path(log)
    data = read_log(log)
    if str(cfg.expert.get("rear_sensing", "none")) == "map":
        # a recorded drive has no map of its space: the rear blind sector is covered by the
        # expert's obstacle memory of the laser scans instead
        cfg = cfg.copy()
        with open_dict(cfg):
            cfg.expert.rear_sensing = "memory"
    expert = Expert.from_config(cfg)
    if not np.allclose(data["mount"], expert.vehicle.laser_mount):
        raise LogError(f"{log}: laser mount {data['mount'].tolist()} differs from the vehicle "
                       f"config's {list(expert.vehicle.laser_mount)}")
    angles = data["angles"]
    step = float(np.median(np.diff(angles)))
    agent = ExpertAgent(expert, None, data["dt"], float(np.degrees(angles[0])),
                        float(np.degrees(step)), len(angles),
                        ExpertBehaviour.from_config(cfg.expert))
    poses = data.get("pose")
    if poses is None:
        poses = dead_reckon(data["speed"], data["yaw_rate"], data["dt"])
    episode = data.get("episode", np.zeros(len(poses), dtype=np.int64))
    cuts = np.flatnonzero(np.diff(episode) != 0) + 1
    segments = np.split(np.arange(len(poses)), cuts)
    specs = [EpisodeSpec(tuple(poses[s[0]]), tuple(poses[s[-1], :2]), poses[s][:, :2])
             for s in segments]
    out_dir = Path(out_dir)
    name = shard_name(f"log-{log.stem}", 0, 0, 1)
    h, w = data["images"].shape[1:3]
    cos, sin = np.cos(angles), np.sin(angles)
    with atomic_path(out_dir / name) as tmp:
        writer = ShardWriter(tmp, (h, w, 3), len(angles), agent.extra_points(len(angles)), None)

        def keep(k: int, frames: dict, outcome: str) -> None:
            writer.append_episode(frames, specs[k].start, specs[k].goal, outcome)

        recorder = EpisodeRecorder(agent, specs, 0, (), keep)
        for k, rows in enumerate(segments):
            agent.reset(k + 1)  # fresh memory and timers; segment k drives as car k
            for t in rows:
                state = CarState(*(np.array([v]) for v in (
                    poses[t, 0], poses[t, 1], poses[t, 2], data["speed"][t],
                    data["steering"][t], data["yaw_rate"][t])))
                scan = data["scan"][t][None].astype(float)
                obs = Observation(state, scan, beam_end_points(scan, cos, sin, data["mount"]),
                                  data["waypoint"][t][None].astype(float),
                                  data["images"][t][None], np.array([k]))
                controls = agent.act(obs)
                recorder.step(int(t), obs, controls)
            recorder.finish(np.array([k]), ["recorded"])
        used = OmegaConf.masked_copy(cfg, ["vehicle", "expert", "laser"])
        frames = writer.frames
        writer.close({"config": OmegaConf.to_yaml(used, resolve=True), "seed": 0,
                      "round": 0, "worker": 0, "workers": 1, "space": f"log-{log.stem}",
                      "code_version": code_version(), "dt": data["dt"],
                      "source_log": str(log.resolve()), "expert": str(cfg.expert.name),
                      "vehicle": str(cfg.vehicle.name)},
                     angles, tuple(data["mount"]))
        size, checksum = tmp.stat().st_size, sha256(tmp)
    record = ShardRecord(name, f"log-{log.stem}", 0, 0, 1, frames, len(specs), 0, size,
                         checksum)
    add_to_manifest(out_dir, record)
    return record


def check_imported(cfg: DictConfig) -> None:
    """``data.source=logs``: the shards must already be there (they are never generated)."""
    from neural_rmp.data.shards import ShardError, read_manifest

    directory = Path(str(cfg.data.dir))
    if not read_manifest(directory):
        raise ShardError(f"{directory}: no imported logs (run python -m neural_rmp.data.logs "
                         f"import LOG.h5 --out {directory} first)")


def record_log(space_name: str, cfg: DictConfig, path: str | Path, episodes: int,
               seed: int = 0, style: str | None = None, max_steps: int = 400) -> Path:
    """Drive the configured expert in a simulated space (``style``: another visual style of it)
    and write what a car would record as a log file."""
    from neural_rmp.scene import Scene
    from neural_rmp.sim.spaces import map_conditioning, resolve_spaces
    from neural_rmp.sim.world.sensors import CameraParams

    space = resolve_spaces([space_name], map_conditioning(cfg.get("map_conditioning")))[0]
    scene = Scene.from_config(cfg, space, max_steps=max_steps)
    specs = scene.episodes(episodes, seed)
    frames: list[dict] = []
    with scene.open(style, CameraParams(**cfg.data.camera)) as world:
        agent = world.expert_agent()
        recorder = EpisodeRecorder(agent, specs, 1, (), lambda k, f, o: frames.append(f))
        world.rollout.run(agent, specs, observer=recorder)
    laser_params, params, expert = scene.laser_params, scene.rollout_params, scene.expert
    log = {name: np.concatenate([f[name] for f in frames])
           for name in ("images", "scan", "speed", "steering", "yaw_rate", "pose")}
    log["waypoint"] = np.concatenate([f["path_waypoint"] for f in frames])
    log["episode"] = np.concatenate([np.full(len(f["speed"]), k) for k, f in enumerate(frames)])
    log["scan"] = log["scan"].astype(np.float32)
    return write_log(path, log, laser_params.angles, expert.vehicle.laser_mount, params.dt)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    imp = sub.add_parser("import", help="label logs with the expert into shards")
    imp.add_argument("logs", nargs="+", type=Path)
    imp.add_argument("--out", type=Path, required=True, help="shard directory")
    rec = sub.add_parser("record", help="record a log of the expert in a simulated space")
    rec.add_argument("space")
    rec.add_argument("--out", type=Path, required=True, help="log file to write")
    rec.add_argument("--episodes", type=int, default=10)
    rec.add_argument("--seed", type=int, default=0)
    rec.add_argument("--style", default=None, help="another visual style of the space")
    for p in (imp, rec):
        p.add_argument("overrides", nargs="*", default=[], help="Hydra overrides (train config)")
    args = parser.parse_args(argv)

    def run(cfg: DictConfig) -> None:
        if args.command == "record":
            path = record_log(args.space, cfg, args.out, args.episodes, args.seed, args.style)
            print(f"log: {path}")
        else:
            for log in args.logs:
                r = import_log(log, cfg, args.out)
                print(f"{r.file}: {r.episodes} segments, {r.frames} frames")
            print(f"shards and manifest: {args.out / 'manifest.json'}")

    return with_train_config(args.overrides, run)


def with_train_config(overrides: list[str], run) -> int:
    """``run(cfg)`` on the train config with ``overrides``, range-checked; a LogError or
    ConfigError is one line on stderr and exit status 2."""
    from neural_rmp.config import ConfigError, compose
    from neural_rmp.ranges import check_ranges

    try:
        cfg = compose("train", list(overrides))
        check_ranges(cfg, "train")
        run(cfg)
    except (LogError, ConfigError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
