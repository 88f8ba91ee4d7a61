"""Expert data generation: ``python -m neural_rmp.data.generate [data=tiny|cpu|paper]``.

Per space of ``data.spaces`` this worker writes one shard (``data.worker`` of ``data.workers``,
DAgger round ``data.round``): its share of ``data.episodes_per_space`` sampled start/goal
pairs (docs/reference.md, "Episodes, planner and outcomes"), driven by the expert in pybullet
with one random light per episode, collided and short episodes dropped. With
``data.turn_round=maneuver`` a car in a turn-round state drives a planned manoeuvre onto its
path instead (``rollout.turn_round``; those frames are flagged ``planned`` and labelled with
the plan's command). With ``data.looks`` = K > 1 the episodes are spread over K looks of the
space (its own and K − 1 other colour, texture and light styles of the same geometry, drawn
per round and worker): domain randomisation for the image. A shard already complete in the
manifest is skipped, so a re-run after an interruption finishes only what is missing (a
complete shard made with other ``data.looks``, ``data.turn_round`` or camera views is an
error, not skipped). The shards are written by ``data.n_jobs`` processes (``auto``: every
usable core), one (worker, space) shard each; a shard's bytes do not depend on the process
count. Spread one dataset over machines with Hydra: ``python -m neural_rmp.data.generate -m
data.workers=4 data.worker=0,1,2,3``.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
import numpy as np
from joblib import Parallel, delayed
from omegaconf import DictConfig, OmegaConf, open_dict
from tqdm import tqdm

from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.camera_views import camera_image_shape
from neural_rmp.config import Checker, ConfigError, config_dir, group_file, one_line
from neural_rmp.data.recorder import EpisodeRecorder
from neural_rmp.data.shards import (
    ShardError,
    ShardRecord,
    ShardWriter,
    add_to_manifest,
    code_version,
    is_complete,
    read_manifest,
    remove_stale_temporaries,
    sha256,
    shard_name,
    writing,
)
from neural_rmp.io import atomic_path
from neural_rmp.ranges import check_ranges
from neural_rmp.rmp import Expert
from neural_rmp.scene import OpenWorld, Scene
from neural_rmp.sim.maps.floorplan import FloorplanError
from neural_rmp.sim.maps.generator import stable_seed
from neural_rmp.sim.planning.episodes import HEADINGS
from neural_rmp.sim.planning.planner import NoPathError
from neural_rmp.sim.planning.recovery import TURN_ROUND_KINDS
from neural_rmp.sim.spaces import Space, map_conditioning, resolve_spaces
from neural_rmp.sim.world.sensors import CameraParams, Lighting
from neural_rmp.threads import job_count

COMPRESSIONS = (None, "lzf", "gzip")


@dataclass(frozen=True)
class GenerationParams:
    """The generation keys of a ``data`` config node, validated (see conf/data/cpu.yaml)."""

    directory: Path
    episodes_per_space: int
    workers: int
    worker: int
    round: int
    seed: int
    cars: int
    max_steps: int
    min_steps: int
    drop_outcomes: tuple[str, ...]
    min_path_length: float
    start_heading: str
    n_jobs: int
    compression: str | None
    camera: CameraParams
    randomise_lighting: bool
    ambient: tuple[float, float]
    diffuse: tuple[float, float]
    tint: float
    run: str = ""  # DAgger: the run whose learner drove (its shards are its own)
    looks: int = 1  # looks of each space a shard's episodes are spread over (1: its own)
    turn_round: str = "none"  # none | maneuver: planned turn-rounds drive (rollout.turn_round)
    turn_round_drive: bool = True  # false: plans label the driver's turn-rounds (DAgger)

    @classmethod
    def from_config(cls, node) -> GenerationParams:
        check = Checker(node, "data", group_file("data", str(node.get("name", "?"))))

        def count(key: str, minimum: int = 1) -> int:
            value = check.number(key)
            if value != int(value) or value < minimum:
                raise check.fail(key, f"must be an integer >= {minimum}, got {value!r}")
            return int(value)

        workers = count("workers")
        worker = count("worker", 0)
        if worker >= workers:
            raise check.fail("worker", f"must be in [0, data.workers={workers}), got {worker}")
        compression = check.get("compression")
        if compression not in COMPRESSIONS:
            raise check.fail("compression", f"must be null, lzf or gzip; got {compression!r}")
        heading = check.choice("start_heading", HEADINGS)
        n_jobs = job_count(check.jobs("n_jobs"))
        camera = check.get("camera")
        try:
            camera_params = CameraParams(**camera)
        except (TypeError, ValueError) as exc:
            raise check.fail("camera", f"is invalid: {exc}") from None
        light = Checker(check.get("lighting"), "data.lighting", check.origin)
        return cls(Path(str(check.get("dir"))), count("episodes_per_space"), workers, worker,
                   count("round", 0), count("seed", 0), count("cars"), count("max_steps"),
                   count("min_steps", 0), tuple(check.get("drop_outcomes") or ()),
                   check.number("min_path_length", nonnegative=True), heading, n_jobs,
                   compression, camera_params, bool(light.get("randomise")),
                   light.vector("ambient", 2), light.vector("diffuse", 2),
                   light.number("tint", nonnegative=True), str(node.get("run", "") or ""),
                   count("looks") if "looks" in node else 1,
                   check.choice("turn_round", TURN_ROUND_KINDS) if "turn_round" in node
                   else "none", bool(node.get("turn_round_drive", True)))


def check_complete_shard(path: Path, looks: int, image_shape: tuple[int, int, int],
                         wanted_turn_round: str = "none") -> None:
    """Raise ShardError when the complete shard at ``path`` was made with other looks, another
    camera or another ``data.turn_round`` (shard names carry none of them; shards from before
    data.looks and data.turn_round existed have one look and none)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            stored = int(f.attrs.get("looks", 1))
            turn_round = str(f.attrs.get("turn_round", "none"))
            images = tuple(int(n) for n in f["images"].shape[1:])
    except (OSError, KeyError) as exc:
        raise ShardError(f"{path}: cannot be opened ({exc})") from None
    if stored != looks:
        raise ShardError(f"{path}: generated with data.looks={stored}, but the config asks for "
                         f"data.looks={looks}; give such data its own data.dir")
    if turn_round != wanted_turn_round:
        raise ShardError(f"{path}: generated with data.turn_round={turn_round}, but the config "
                         f"asks for data.turn_round={wanted_turn_round}; give such data its own "
                         "data.dir")
    if images != tuple(image_shape):
        raise ShardError(f"{path}: holds images {list(images)}, but data.camera makes "
                         f"{list(image_shape)}; give such data its own data.dir")


def expert_driver(world: OpenWorld) -> ExpertAgent:
    """The default driver of generation: the expert itself."""
    return world.expert_agent()


def recorded_config(cfg: DictConfig) -> DictConfig:
    """What a shard records of its config: the nodes that shape its content, less where it
    was written and by how many processes (``data.dir``, ``data.n_jobs``), so the same data
    is the same bytes wherever and however it was generated."""
    used = OmegaConf.masked_copy(cfg, ["vehicle", "expert", "planner", "rollout", "laser",
                                       "data"])
    OmegaConf.resolve(used)
    with open_dict(used):
        for key in ("dir", "n_jobs"):
            used.data.pop(key, None)
    return used


def generate_shard(space: Space, cfg: DictConfig, show_progress: bool = True,
                   driver: Callable[[OpenWorld], Any] = expert_driver) -> ShardRecord | None:
    """Write this worker's shard of one space; None when it was already complete.

    ``driver(world)`` makes the agent that drives in an open world of the scene (DAgger: a
    mixture of learner and expert); the labels are always the expert's.
    """
    gen = GenerationParams.from_config(cfg.data)
    name = shard_name(space.name, gen.round, gen.worker, gen.workers, gen.run)

    def waiting() -> None:
        tqdm.write(f"{name}: another process is writing it; waiting for it to finish")

    with writing(gen.directory, name, waiting):
        if is_complete(gen.directory, name):
            check_complete_shard(gen.directory / name, gen.looks,
                                 camera_image_shape(cfg.data.camera), gen.turn_round)
            return None
        remove_stale_temporaries(gen.directory, name)
        return _write_shard(space, cfg, gen, name, show_progress, driver)


def _write_shard(space: Space, cfg: DictConfig, gen: GenerationParams, name: str,
                 show_progress: bool, driver: Callable[[OpenWorld], Any]) -> ShardRecord:
    """Drive this worker's episodes of ``space`` and write them as shard ``name`` (atomically),
    then list it in the manifest."""
    scene = Scene.from_config(cfg, space, max_steps=gen.max_steps, record=False,
                              turn_round=gen.turn_round, turn_round_drive=gen.turn_round_drive)
    expert, params, laser_params = scene.expert, scene.rollout_params, scene.laser_params
    seed = gen.seed + 1_000_003 * gen.round
    everything = scene.episodes(gen.episodes_per_space, seed, gen.min_path_length,
                                gen.start_heading)
    episodes = everything[gen.worker::gen.workers]
    rng = np.random.default_rng([gen.seed, gen.round, gen.worker, stable_seed(space.name) % 2**32])
    lights = ([Lighting.random(rng, gen.ambient, gen.diffuse, gen.tint) for _ in episodes]
              if gen.randomise_lighting else None)
    cam = gen.camera
    outcomes: dict[str, int] = {}
    dropped: dict[str, int] = {}
    driven: dict[str, int] = {}
    writer: ShardWriter | None = None
    bar = tqdm(total=len(episodes), desc=name, unit="episode", disable=not show_progress)
    with atomic_path(gen.directory / name) as tmp:
        for look in range(gen.looks):  # episodes look, look + looks, ... in that look
            chosen = episodes[look::gen.looks]
            style = None if look == 0 else f"r{gen.round}w{gen.worker}l{look}"
            laser_rng = np.random.default_rng([gen.seed, gen.round, gen.worker, 7]
                                              + ([look] if look else []))
            with scene.open(style, cam, laser_rng) as world:
                agent = driver(world)
                if writer is None:
                    labeller = agent if isinstance(agent, ExpertAgent) else agent.expert
                    writer = ShardWriter(tmp, cam.image_shape, laser_params.beams,
                                         labeller.extra_points(laser_params.beams),
                                         gen.compression)

                def keep(k: int, frames: dict, outcome: str, chosen=chosen,
                         writer=writer) -> None:
                    e = chosen[k]
                    writer.append_episode(frames, e.start, e.goal, outcome)

                recorder = EpisodeRecorder(agent, chosen, gen.min_steps, gen.drop_outcomes, keep)
                chosen_lights = None if lights is None else lights[look::gen.looks]
                for r in world.rollout.run(agent, chosen, bar, recorder, chosen_lights,
                                           max_active=gen.cars):
                    outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
                for who in ("learner", "expert"):  # DAgger: who drove how many car-steps
                    steps = getattr(agent, f"{who}_steps", None)
                    if steps is not None:
                        driven[who] = driven.get(who, 0) + int(steps)
                for key, value in recorder.dropped.items():
                    dropped[key] = dropped.get(key, 0) + value
        bar.close()
        used = recorded_config(cfg)
        attrs = {"config": OmegaConf.to_yaml(used, resolve=True), "seed": gen.seed,
                 "round": gen.round, "worker": gen.worker, "workers": gen.workers,
                 "space": space.name, "code_version": code_version(), "dt": params.dt,
                 "outcomes": json.dumps(outcomes), "dropped": json.dumps(dropped),
                 "expert": str(cfg.expert.name), "vehicle": str(cfg.vehicle.name),
                 "looks": gen.looks, "driven": json.dumps(driven), "turn_round": gen.turn_round}
        frames, kept = writer.frames, len(writer.episode_rows)
        writer.close(attrs, laser_params.angles, expert.vehicle.laser_mount)
        size, digest = tmp.stat().st_size, sha256(tmp)
    record = ShardRecord(name, space.name, gen.round, gen.worker, gen.workers, frames, kept,
                         sum(dropped.values()), size, digest, gen.run)
    add_to_manifest(gen.directory, record)
    return record


def training_spaces(cfg: DictConfig) -> list[Space]:
    """The configured ``data.spaces``, resolved; a reporting space is a ConfigError."""
    spaces = resolve_spaces(OmegaConf.to_object(cfg.data.spaces)
                            if not isinstance(cfg.data.spaces, str) else cfg.data.spaces,
                            map_conditioning(cfg.get("map_conditioning")))
    held = [s.name for s in spaces if s.reporting_only]
    if held:
        raise ConfigError(f"config key data.spaces: {', '.join(held)} are for reporting only "
                          "(holdout or novel spaces, or maps drawn from them): never training "
                          "data; train spaces and slam_train maps are")
    return spaces


def checked_plan(cfg: DictConfig) -> tuple[GenerationParams, list[Space]]:
    """The generation parameters and spaces of ``cfg``; a bad config fails before any work."""
    check_ranges(cfg, "generate")
    gen = GenerationParams.from_config(cfg.data)
    Expert.from_config(cfg)
    read_manifest(gen.directory)  # a malformed manifest fails here, before any process starts
    return gen, training_spaces(cfg)


def _numbered_shard(k: int, space: Space, cfg: DictConfig) -> tuple[int, ShardRecord | None]:
    return k, generate_shard(space, cfg, show_progress=False)


def write_shards(tasks: Sequence[tuple[Space, DictConfig]], n_jobs: int,
                 show_progress: bool = True) -> list[ShardRecord | None]:
    """The expert's shard of each (space, worker config), in task order (None: complete
    already), over ``n_jobs`` processes.

    A shard's bytes depend only on its space and config, never on the process that wrote it,
    so any ``n_jobs`` writes the same files. Complete shards are checked here first; one
    pending shard (or one job) is written in this process with a per-episode bar, more over
    processes with a bar of finished shards.
    """
    pending = [k for k, (s, c) in enumerate(tasks) if not complete_already(s, c)]
    jobs = min(n_jobs, len(pending))
    records: list[ShardRecord | None] = [None] * len(tasks)
    if jobs <= 1:
        for k in pending:
            records[k] = generate_shard(*tasks[k], show_progress)
        return records
    done = Parallel(n_jobs=jobs, return_as="generator_unordered")(
        delayed(_numbered_shard)(k, *tasks[k]) for k in pending)
    for k, record in tqdm(done, total=len(pending), desc=f"shards ({jobs} processes)",
                          unit="shard", disable=not show_progress):
        records[k] = record
    return records


def complete_already(space: Space, cfg: DictConfig) -> bool:
    """Whether this worker's shard of ``space`` is complete (ShardError when it was made with
    other looks or another camera); checked before any process starts."""
    gen = GenerationParams.from_config(cfg.data)
    name = shard_name(space.name, gen.round, gen.worker, gen.workers, gen.run)
    if not is_complete(gen.directory, name):
        return False
    check_complete_shard(gen.directory / name, gen.looks, camera_image_shape(cfg.data.camera),
                         gen.turn_round)
    return True


def generate(cfg: DictConfig) -> list[tuple[str, ShardRecord | None]]:
    """This worker's shards for every configured space: (space, record or None if skipped)."""
    gen, spaces = checked_plan(cfg)
    records = write_shards([(s, cfg) for s in spaces], gen.n_jobs)
    return [(s.name, r) for s, r in zip(spaces, records, strict=True)]


def ensure_shards(cfg: DictConfig) -> dict[str, ShardRecord]:
    """Generate every worker's missing shards of the configured data, all (worker, space) pairs
    spread over ``data.n_jobs`` processes; returns the manifest. ``train.py`` calls this before
    training."""
    gen, spaces = checked_plan(cfg)
    tasks = []
    for worker in range(gen.workers):
        part = cfg.copy()
        part.data.worker = worker
        tasks += [(s, part) for s in spaces]
    write_shards(tasks, gen.n_jobs)
    return read_manifest(gen.directory)


def summary_lines(results: list[tuple[str, ShardRecord | None]], directory: Path) -> list[str]:
    lines = []
    for space, record in results:
        if record is None:
            lines.append(f"{space:<12} complete already (skipped)")
        else:
            lines.append(f"{space:<12} {record.file}: {record.episodes} episodes, "
                         f"{record.frames} frames, {record.dropped_episodes} dropped, "
                         f"{record.bytes / 1e6:.1f} MB")
    lines.append(f"shards and manifest: {directory / 'manifest.json'}")
    return lines


@hydra.main(config_path=str(config_dir()), config_name="generate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        results = generate(cfg)
    except (ConfigError, FloorplanError, NoPathError, ShardError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        sys.exit(2)
    print("\n".join(summary_lines(results, Path(str(cfg.data.dir)))))


if __name__ == "__main__":
    main()
