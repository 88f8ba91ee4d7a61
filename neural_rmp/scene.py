"""One door to the simulator: a space, its planner and episodes, and the pybullet world with the
car's laser, camera and the rollout engine, all built from one composed config.

    scene = Scene.from_config(cfg, space)                  # expert, planner (once per space)
    episodes = scene.episodes(200, seed=0)                 # start/goal pairs, protocol rules
    with scene.open(camera=CameraParams()) as world:       # one world (one look of the space)
        results = world.rollout.run(world.expert_agent(), episodes)

Evaluation, data generation (one world per look), DAgger collection and the log recorder all
drive through this class. World frame: metres, radians; ``cfg`` needs the ``vehicle``,
``expert``, ``planner``, ``rollout`` and ``laser`` nodes.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from omegaconf import DictConfig

from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.config import ConfigError, group_file
from neural_rmp.rmp.expert import Expert
from neural_rmp.rollout import Rollout, RolloutParams
from neural_rmp.sim.episodes import EpisodeSpec, sample_episodes
from neural_rmp.sim.planner import Planner, PlannerParams
from neural_rmp.sim.sensors import Camera, CameraParams, Laser, LaserParams
from neural_rmp.sim.spaces import Space
from neural_rmp.sim.world import World

START_MARGIN = 0.05  # m beyond the car's radius that starts and goals keep from obstacles


@dataclass
class OpenWorld:
    """A space built into a pybullet world, with the car's sensors and the rollout engine."""

    world: World
    laser: Laser
    camera: Camera | None
    rollout: Rollout
    expert: Expert
    laser_params: LaserParams

    def expert_agent(self) -> ExpertAgent:
        """The expert driving in this world (its map serves ``expert.rear_sensing=map``)."""
        p = self.laser_params
        return ExpertAgent(self.expert, self.world, self.rollout.params.dt, p.fov_min,
                           p.fov_step, p.beams)


@dataclass
class Scene:
    """One space ready to drive: the expert of the config, the planner on the space's
    floorplan, the laser and rollout parameters."""

    space: Space
    expert: Expert
    planner: Planner
    laser_params: LaserParams
    rollout_params: RolloutParams

    @classmethod
    def from_config(cls, cfg: DictConfig, space: Space, expert: Expert | None = None,
                    **rollout_overrides) -> Scene:
        """From a composed config; ``rollout_overrides`` replace ``rollout`` keys
        (e.g. ``max_steps``, ``record``)."""
        expert = Expert.from_config(cfg) if expert is None else expert
        planner = Planner(space.floorplan, PlannerParams.from_config(cfg.planner))
        try:
            laser = LaserParams(**cfg.laser)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"config group laser: {exc} (in {group_file('laser', 'default')}"
                              " or its overrides)") from None
        return cls(space, expert, planner, laser,
                   RolloutParams.from_config(cfg.rollout, **rollout_overrides))

    def episodes(self, count: int, seed: int, min_path_length: float = 3.0,
                 heading: str = "uniform", clearance: float | None = None) -> list[EpisodeSpec]:
        """``count`` start/goal pairs of this space, the same for the same (space, seed);
        ``clearance`` m from obstacles (None: the car's radius + 5 cm)."""
        if clearance is None:
            clearance = self.expert.vehicle.radius + START_MARGIN
        return sample_episodes(self.space.name, self.planner, count, seed, clearance,
                               min_path_length, heading)

    @contextmanager
    def open(self, style: str | None = None, camera: CameraParams | None = None,
             laser_rng: np.random.Generator | None = None) -> Iterator[OpenWorld]:
        """The space as a pybullet world in look ``style`` (None: its own) with a camera
        (``camera`` None: none) and a laser whose noise draws from ``laser_rng``; closed on
        exit."""
        with World.from_space(self.space, style) as world:
            laser = Laser(world, self.expert.vehicle.laser_mount, self.laser_params,
                          rng=laser_rng)
            cam = None if camera is None else Camera(world, camera)
            rollout = Rollout(world, self.planner, self.expert.vehicle, laser,
                              self.rollout_params, cam)
            yield OpenWorld(world, laser, cam, rollout, self.expert, self.laser_params)
