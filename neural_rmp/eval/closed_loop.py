"""Closed-loop evaluation of an agent on a set of spaces: metrics.json, Table 1, Fig. 8."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from joblib import Parallel, delayed
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from neural_rmp import heads
from neural_rmp.agents.learned import LearnedAgent
from neural_rmp.config import ConfigError
from neural_rmp.eval.metrics import aggregate_runs, mean_over_spaces, summarise, table1_markdown
from neural_rmp.eval.tensorboard import log_evaluation, run_tensorboard_dir
from neural_rmp.eval.trajectories import save_results
from neural_rmp.io import save_figure, write_json, write_text
from neural_rmp.models.checkpoint import CheckpointError
from neural_rmp.models.driver import DriverNetwork, learned_driver, open_network
from neural_rmp.ranges import check_ranges
from neural_rmp.rmp import Expert
from neural_rmp.rollout import EpisodeResult
from neural_rmp.runtime.model_file import ExportError
from neural_rmp.scene import OpenWorld, Scene
from neural_rmp.sim.planning.episodes import HEADINGS, EpisodeSpec
from neural_rmp.sim.spaces import Space, map_conditioning, resolve_spaces
from neural_rmp.sim.world.sensors import CameraParams, LaserParams
from neural_rmp.threads import job_count

ANY_HEAD = "learned"  # agent=learned: whichever head the checkpoint or file holds


def agent_names() -> list[str]:
    """What ``agent=`` may name: the expert, the agents of the registered heads, ``learned``."""
    return ["expert", *heads.agents(), ANY_HEAD]


def is_learned(agent: str) -> bool:
    return str(agent) != "expert"


def checkpoint_list(cfg: DictConfig) -> list[str]:
    """``ckpt``: one path or a list (e.g. one per training seed); required for learned agents."""
    value = cfg.get("ckpt")
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    return [str(v) for v in value]


def load_learned(cfg: DictConfig, source: str) -> DriverNetwork:
    """The network of a checkpoint or an exported ``.onnx`` file, checked against ``agent``
    (its head) and the laser."""
    try:
        network = open_network(source, device=str(cfg.device), threads=int(cfg.torch_threads))
    except (CheckpointError, ExportError) as exc:
        raise ConfigError(f"config key ckpt: {exc}") from None
    spec = network.spec
    if str(cfg.agent) not in (ANY_HEAD, spec.agent, spec.name):
        raise ConfigError(f"config key agent={cfg.agent}, but {source} holds the {spec.name} "
                          f"head (agent={spec.agent} or agent={ANY_HEAD} drives it)")
    trained = LaserParams(**network.cfg.laser)
    if spec.uses_laser and not np.allclose(trained.angles, LaserParams(**cfg.laser).angles):
        raise ConfigError(f"config group laser: its beams differ from those {source} was "
                          "trained on")
    return network


def learned_agent(cfg: DictConfig, world: OpenWorld, network: DriverNetwork) -> LearnedAgent:
    """``network`` driving in ``world`` (with the expert's escape when ``learned_escape``, the
    brake guard of ``learned_brake_guard`` m/s², the sensed obstacles' RMPs at weight
    ``learned_obstacle_rmps``, sensed as the expert senses them)."""
    guard = cfg.get("learned_brake_guard")
    try:
        weight = heads.check_obstacle_weight(network.spec, cfg.get("learned_obstacle_rmps"))
    except ValueError as exc:
        raise ConfigError(f"config key learned_obstacle_rmps: {exc}") from None
    return learned_driver(network, world.expert, world.rollout.params.dt,
                          metric=str(cfg.rmp_metric),
                          escape=world.expert_agent() if bool(cfg.learned_escape) else None,
                          brake_guard=None if guard is None else float(guard),
                          obstacle_rmps=weight,
                          sensor=world.expert_agent() if weight is not None else None)


def check_agent(cfg: DictConfig) -> None:
    """``agent`` names the expert, a registered head's agent or ``learned``."""
    if cfg.agent not in agent_names():
        raise ConfigError(f"config key agent must be one of {', '.join(agent_names())}; "
                          f"got {cfg.agent!r}")


def evaluate_space(space: Space, cfg: DictConfig, out_dir: Path | None, show_progress: bool,
                   ckpt: str | None = None):
    """Run cfg.episodes episodes of the agent (learned: from ``ckpt``) in one space; returns
    its summary and writes its trajectory figure into ``out_dir``."""
    scene = Scene.from_config(cfg, space)
    expert = scene.expert
    loaded = load_learned(cfg, ckpt) if is_learned(cfg.agent) else None
    if loaded is not None:
        torch.set_num_threads(int(cfg.torch_threads))  # also onnxruntime's (load_learned)
    if cfg.start_heading not in HEADINGS:
        raise ConfigError(f"config key start_heading must be one of {', '.join(HEADINGS)}; "
                          f"got {cfg.start_heading!r}")
    pairs = evaluation_episodes(cfg, space, scene)
    episodes = [spec for spec, joined in pairs if joined]
    params = scene.rollout_params
    record = recording(cfg)
    wanted = int(cfg.video_episodes) or (1 if "mcap" in record else 0)
    filmed = min(wanted, len(episodes)) if out_dir is not None else 0
    camera_params = (CameraParams(**loaded.cfg.data.camera) if loaded is not None
                     else CameraParams())  # the camera the network was trained with
    needs_camera = loaded is not None or filmed
    with scene.open(camera=camera_params if needs_camera else None) as world:
        agent = (world.expert_agent() if loaded is None
                 else learned_agent(cfg, world, loaded))
        film = None
        if filmed:
            from neural_rmp.viz.film import EpisodeFilm

            film = EpisodeFilm(agent, range(filmed), world.expert_agent())
        bar = tqdm(total=len(episodes), desc=space.name, unit="episode", disable=not show_progress)
        driven = world.rollout.run(agent, episodes, progress=bar, observer=film)
        bar.close()
        for result, guarded in zip(driven, getattr(agent, "guarded", ()), strict=False):
            result.guarded_steps = int(guarded)
    results = with_unreachable(pairs, driven, scene.off_map)
    if film is not None and "mp4" in record:  # the film numbers the driven episodes
        write_films(film, space, driven, expert, camera_params, params.dt, out_dir,
                    str(cfg.agent))
    if film is not None and "mcap" in record:
        write_bags(film, space, driven, expert, camera_params, scene.laser_params, params.dt,
                   out_dir)
    summary = summarise(results, params.dt)
    if out_dir is not None and cfg.plot_episodes > 0:
        from neural_rmp.viz.trajectories import episodes_figure

        title = (f"{cfg.agent} ({expert.params.name} expert) in {space.name}" if loaded is None
                 else f"{cfg.agent} agent in {space.name}")
        figure = episodes_figure(space.floorplan, results, expert.vehicle.points, title,
                                 int(cfg.plot_episodes))
        save_figure(figure, out_dir / f"trajectories_{space.name}.png")
        save_results(out_dir / f"trajectories_{space.name}.npz",
                     results[:int(cfg.plot_episodes)])
    return summary


SLAM_EPISODES = ("building", "map")


def evaluation_episodes(cfg: DictConfig, space: Space, scene: Scene
                        ) -> list[tuple[EpisodeSpec, bool]]:
    """The protocol's start/goal pairs in ``space`` with whether its planner joins them: on a
    SLAM map with ``slam_episodes=building`` drawn in the building it was made of
    (:meth:`Scene.building_episodes`), else on the space itself (all joined)."""
    clearance = None if cfg.start_clearance is None else float(cfg.start_clearance)
    where = str(cfg.get("slam_episodes", "building"))
    if where not in SLAM_EPISODES:
        raise ConfigError(f"config key slam_episodes must be one of {', '.join(SLAM_EPISODES)}"
                          f"; got {where!r}")
    args = (int(cfg.episodes), int(cfg.seed), float(cfg.min_path_length),
            str(cfg.start_heading), clearance)
    if space.slam_of is not None and where == "building":
        return scene.building_episodes(Scene.from_config(cfg, space.slam_of), *args)
    return [(spec, True) for spec in scene.episodes(*args)]


def with_unreachable(pairs: list[tuple[EpisodeSpec, bool]], driven: list[EpisodeResult],
                     off_map: Callable[[EpisodeSpec], bool] | None = None
                     ) -> list[EpisodeResult]:
    """The results of all ``pairs`` in order: ``driven`` for those joined, a result with no
    step driven for the others — ``unmapped`` where ``off_map`` says the pair has an end where
    the map shows nothing, else ``unreachable``."""
    rest = iter(driven)
    out = []
    for spec, joined in pairs:
        if joined:
            out.append(next(rest))
            continue
        outcome = "unmapped" if off_map is not None and off_map(spec) else "unreachable"
        out.append(EpisodeResult(spec, outcome, 0, 0.0, np.array([spec.start], dtype=float)))
    return out


def write_films(film, space: Space, results, expert: Expert, camera: CameraParams, dt: float,
                out_dir: Path, agent: str) -> None:
    """film_SPACE_K.mp4 per filmed episode and rmps_SPACE.png (Fig. 10) of the first."""
    from neural_rmp.viz.film import rmp_figure, write_film

    points = expert.vehicle.points
    for k, frames in film.frames.items():
        if not frames:
            continue
        title = f"{agent} in {space.name}, episode {k} ({results[k].outcome})"
        write_film(out_dir / f"film_{space.name}_{k}.mp4", frames, space.floorplan,
                   results[k].spec.goal, points, camera, title, dt)
        if k == min(film.frames):
            save_figure(rmp_figure(frames, points, camera, title, dt=dt),
                        out_dir / f"rmps_{space.name}.png")


RECORD = {"mp4": ("mp4",), "mcap": ("mcap",), "both": ("mp4", "mcap")}


def recording(cfg: DictConfig) -> tuple[str, ...]:
    """The formats ``record`` asks for the recorded episodes."""
    value = str(cfg.get("record", "mp4"))
    if value not in RECORD:
        raise ConfigError(f"config key record must be one of {', '.join(RECORD)}; got {value!r}")
    return RECORD[value]


def write_bags(film, space: Space, results, expert: Expert, camera: CameraParams,
               laser: LaserParams, dt: float, out_dir: Path) -> None:
    """episode_SPACE_K/: each recorded episode as a ROS 2 bag in MCAP storage
    (:mod:`neural_rmp.viz.mcap_episode`)."""
    from neural_rmp.viz.mcap_episode import write_episode_mcap

    for k, frames in film.frames.items():
        if frames:
            write_episode_mcap(out_dir / f"episode_{space.name}_{k}", frames, space.floorplan,
                               results[k].spec.path, dt, laser.angles, laser.max_range,
                               expert.vehicle.laser_mount, (camera.mount_x, 0.0),
                               expert.vehicle.points)


def evaluate_one(cfg: DictConfig, spaces: list[Space], out_dir: Path,
                 ckpt: str | None = None) -> dict:
    """One agent (one checkpoint) on all spaces: metrics.json, table.md, figures in out_dir."""
    try:
        jobs = min(job_count(cfg.n_jobs), len(spaces))
    except (TypeError, ValueError):
        raise ConfigError(f"config key n_jobs must be auto or an integer >= 1, got "
                          f"{cfg.n_jobs!r}") from None
    if jobs == 1:
        summaries = [evaluate_space(s, cfg, out_dir, True, ckpt) for s in spaces]
    else:
        done = Parallel(n_jobs=jobs, return_as="generator")(
            delayed(evaluate_space)(s, cfg, out_dir, False, ckpt) for s in spaces)
        summaries = list(tqdm(done, total=len(spaces), desc="spaces", unit="space"))
    per_space = {s.name: m for s, m in zip(spaces, summaries, strict=True)}
    metrics = {"agent": cfg.agent, "expert": cfg.expert.name, "planner": cfg.planner.name,
               "jacobian": cfg.expert.jacobian, "vehicle": cfg.vehicle.name,
               "recovery": str(cfg.rollout.recovery), "seed": int(cfg.seed),
               "spaces": per_space, "mean": mean_over_spaces(per_space)}
    if is_learned(cfg.agent):
        metrics["rmp_metric"] = str(cfg.rmp_metric)
    if ckpt is not None:
        metrics["ckpt"] = str(Path(ckpt).resolve())
    write_json(out_dir / "metrics.json", metrics)
    label = (f"{cfg.agent} ({cfg.expert.name}, planner {cfg.planner.name}, "
             f"recovery {cfg.rollout.recovery})" if cfg.agent == "expert" else str(cfg.agent))
    table = table1_markdown({label: metrics})
    write_text(out_dir / "table.md", table)
    if ckpt is not None and bool(cfg.get("log_to_run", False)):
        log_evaluation(ckpt, metrics, table, evaluation_label(cfg, spaces))
    return metrics


def evaluation_label(cfg: DictConfig, spaces: list[Space]) -> str:
    """The evaluation's name in TensorBoard: its spaces (or selection), episodes and seed."""
    where = cfg.spaces if isinstance(cfg.spaces, str) else "+".join(s.name for s in spaces)
    return f"{str(where)[:60]}_{int(cfg.episodes)}ep_seed{int(cfg.seed)}"


def evaluate(cfg: DictConfig) -> dict:
    """Evaluate; writes metrics.json, table.md and one trajectory figure per space. With
    several checkpoints each gets its own ``ckpt_K/`` directory and the top-level metrics.json
    holds their mean ± std (see :func:`neural_rmp.eval.metrics.aggregate_runs`)."""
    check_ranges(cfg, "evaluate")
    out_dir = Path(cfg.output_dir)
    spaces = resolve_spaces(OmegaConf.to_object(cfg.spaces) if not isinstance(cfg.spaces, str)
                            else cfg.spaces, map_conditioning(cfg.get("map_conditioning")))
    Expert.from_config(cfg)  # fail on a bad config before any work
    recording(cfg)
    if str(cfg.rmp_metric) not in heads.METRIC_MODES:
        raise ConfigError(f"config key rmp_metric must be raw or psd; got {cfg.rmp_metric!r}")
    check_agent(cfg)
    ckpts = checkpoint_list(cfg)
    if cfg.agent == "expert":
        if ckpts:
            raise ConfigError("config key ckpt is for the learned agents (agent="
                              f"{'|'.join(agent_names()[1:])}), not agent=expert")
        return evaluate_one(cfg, spaces, out_dir)
    if not ckpts:
        raise ConfigError(f"config key agent={cfg.agent} needs ckpt=PATH (a checkpoint of "
                          "train.py, e.g. runs/cpu_rmp/TIME/checkpoints/last.ckpt) or a list")
    for ckpt in ckpts:  # every checkpoint is checked before any episode runs
        load_learned(cfg, ckpt)
        if bool(cfg.get("log_to_run", False)):
            run_tensorboard_dir(ckpt)
    if len(ckpts) == 1:
        return evaluate_one(cfg, spaces, out_dir, ckpts[0])
    runs = [evaluate_one(cfg, spaces, out_dir / f"ckpt_{k}", c) for k, c in enumerate(ckpts)]
    metrics = aggregate_runs(runs)
    write_json(out_dir / "metrics.json", metrics)
    write_text(out_dir / "table.md", table1_markdown({str(cfg.agent): metrics}))
    return metrics
