"""Closed-loop evaluation of an agent on a set of spaces: metrics.json, Table 1, Fig. 8."""

from __future__ import annotations

from pathlib import Path

from joblib import Parallel, delayed
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.config import ConfigError
from neural_rmp.eval.metrics import mean_over_spaces, summarise, table1_markdown
from neural_rmp.io import write_json, write_text
from neural_rmp.rmp import Expert
from neural_rmp.rollout import Rollout, RolloutParams
from neural_rmp.sim.episodes import HEADINGS, sample_episodes
from neural_rmp.sim.planner import Planner, PlannerParams
from neural_rmp.sim.sensors import Laser, LaserParams
from neural_rmp.sim.spaces import Space, resolve_spaces
from neural_rmp.sim.world import World

AGENTS = ("expert",)


def make_agent(cfg: DictConfig, expert: Expert, world: World):
    if cfg.agent == "expert":
        laser = cfg.laser
        return ExpertAgent(expert, world, float(cfg.rollout.dt), float(laser.fov_min),
                           float(laser.fov_step), int(laser.beams))
    if cfg.agent in ("rmp", "depth", "controls"):
        raise ConfigError(f"config key agent={cfg.agent} needs a trained checkpoint; the learned "
                          "agents are not built yet (issue 6)")
    raise ConfigError(f"config key agent must be one of {', '.join(AGENTS)}; got {cfg.agent!r}")


def planner_params(node) -> PlannerParams:
    """Planner parameters from a ``planner`` config node (its ``name`` is a label only)."""
    values = {k: v for k, v in node.items() if k != "name"}
    try:
        return PlannerParams(**values)
    except TypeError as exc:
        raise ConfigError(f"config group planner: {exc}") from None


def evaluate_space(space: Space, cfg: DictConfig, out_dir: Path | None, show_progress: bool):
    """Run cfg.episodes episodes of the agent in one space; returns (summary, results)."""
    expert = Expert.from_config(cfg)
    planner = Planner(space.floorplan, planner_params(cfg.planner))
    clearance = cfg.start_clearance
    clearance = expert.vehicle.radius + 0.05 if clearance is None else float(clearance)
    if cfg.start_heading not in HEADINGS:
        raise ConfigError(f"config key start_heading must be one of {', '.join(HEADINGS)}; "
                          f"got {cfg.start_heading!r}")
    episodes = sample_episodes(space.name, planner, int(cfg.episodes), int(cfg.seed), clearance,
                               float(cfg.min_path_length), str(cfg.start_heading))
    params = RolloutParams(**cfg.rollout)
    with World.from_space(space) as world:
        laser = Laser(world, expert.vehicle.laser_mount, LaserParams(**cfg.laser))
        rollout = Rollout(world, planner, expert.vehicle, laser, params)
        agent = make_agent(cfg, expert, world)
        bar = tqdm(total=len(episodes), desc=space.name, unit="episode", disable=not show_progress)
        results = rollout.run(agent, episodes, progress=bar)
        bar.close()
    summary = summarise(results, params.dt)
    if out_dir is not None and cfg.plot_episodes > 0:
        from neural_rmp.viz.trajectories import episodes_figure, save_figure

        title = f"{cfg.agent} ({expert.params.name} expert) in {space.name}"
        figure = episodes_figure(space.floorplan, results, expert.vehicle.points, title,
                                 int(cfg.plot_episodes))
        save_figure(figure, out_dir / f"trajectories_{space.name}.png")
    return summary


def evaluate(cfg: DictConfig) -> dict:
    """Evaluate; writes metrics.json, table.md and one trajectory figure per space."""
    out_dir = Path(cfg.output_dir)
    spaces = resolve_spaces(OmegaConf.to_object(cfg.spaces) if not isinstance(cfg.spaces, str)
                            else cfg.spaces)
    Expert.from_config(cfg)  # fail on a bad config before any work
    if cfg.agent != "expert":
        make_agent(cfg, None, None)
    jobs = int(cfg.n_jobs)
    if jobs == 1:
        summaries = [evaluate_space(s, cfg, out_dir, True) for s in spaces]
    else:
        summaries = Parallel(n_jobs=jobs)(delayed(evaluate_space)(s, cfg, out_dir, False)
                                          for s in tqdm(spaces, desc="spaces", unit="space"))
    per_space = {s.name: m for s, m in zip(spaces, summaries, strict=True)}
    metrics = {"agent": cfg.agent, "expert": cfg.expert.name, "planner": cfg.planner.name,
               "jacobian": cfg.expert.jacobian, "vehicle": cfg.vehicle.name,
               "seed": int(cfg.seed), "spaces": per_space, "mean": mean_over_spaces(per_space)}
    write_json(out_dir / "metrics.json", metrics)
    label = (f"{cfg.agent} ({cfg.expert.name}, planner {cfg.planner.name})"
             if cfg.agent == "expert" else str(cfg.agent))
    write_text(out_dir / "table.md", table1_markdown({label: metrics}))
    return metrics
