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
from dataclasses import dataclass, field

import numpy as np
from omegaconf import DictConfig
from scipy.spatial import cKDTree

from neural_rmp.agents.behaviour import ExpertBehaviour
from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.config import ConfigError, group_file
from neural_rmp.rmp.expert import Expert
from neural_rmp.rollout import Rollout, RolloutParams
from neural_rmp.sim.maps.floorplan import UNKNOWN
from neural_rmp.sim.planning.episodes import EpisodeSpec, sample_episodes
from neural_rmp.sim.planning.planner import NoPathError, Planner, PlannerParams
from neural_rmp.sim.spaces import Space
from neural_rmp.sim.world.sensors import Camera, CameraParams, Laser, LaserParams
from neural_rmp.sim.world.world import World

START_MARGIN = 0.05  # m beyond the car's radius that starts and goals keep from obstacles
SNAP_DISTANCE = 0.5  # m a building's start or goal may move to find room on its SLAM map


@dataclass
class OpenWorld:
    """A space built into a pybullet world, with the car's sensors and the rollout engine."""

    world: World
    laser: Laser
    camera: Camera | None
    rollout: Rollout
    expert: Expert
    laser_params: LaserParams
    behaviour: ExpertBehaviour = field(default_factory=ExpertBehaviour)

    def expert_agent(self) -> ExpertAgent:
        """The expert driving in this world (its map serves ``expert.rear_sensing=map``)."""
        p = self.laser_params
        return ExpertAgent(self.expert, self.world, self.rollout.params.dt, p.fov_min,
                           p.fov_step, p.beams, self.behaviour)


@dataclass
class Scene:
    """One space ready to drive: the expert of the config and its agent's behaviour, the
    planner on the space's floorplan, the laser and rollout parameters."""

    space: Space
    expert: Expert
    planner: Planner
    laser_params: LaserParams
    rollout_params: RolloutParams
    behaviour: ExpertBehaviour = field(default_factory=ExpertBehaviour)

    @classmethod
    def from_config(cls, cfg: DictConfig, space: Space, expert: Expert | None = None,
                    **rollout_overrides) -> Scene:
        """From a composed config; ``rollout_overrides`` replace ``rollout`` keys
        (e.g. ``max_steps``, ``record``)."""
        expert = Expert.from_config(cfg) if expert is None else expert
        try:
            laser = LaserParams(**cfg.laser)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"config group laser: {exc} (in {group_file('laser', 'default')}"
                              " or its overrides)") from None
        return cls.build(space, expert, PlannerParams.from_config(cfg.planner), laser,
                         RolloutParams.from_config(cfg.rollout, **rollout_overrides),
                         ExpertBehaviour.from_config(cfg.expert))

    @classmethod
    def build(cls, space: Space, expert: Expert, planner: PlannerParams, laser: LaserParams,
              rollout: RolloutParams, behaviour: ExpertBehaviour | None = None) -> Scene:
        """From the parts themselves; a ROS or SLAM map's conditioning adjusts ``planner``
        (its inflation follows the map's resolution and artefacts)."""
        if space.conditioning is not None and space.layout is None:  # a ROS or SLAM map
            planner = space.conditioning.planner_params(planner)
        return cls(space, expert, Planner(space.floorplan, planner), laser, rollout,
                   ExpertBehaviour() if behaviour is None else behaviour)

    def episodes(self, count: int, seed: int, min_path_length: float = 3.0,
                 heading: str = "uniform", clearance: float | None = None) -> list[EpisodeSpec]:
        """``count`` start/goal pairs of this space, the same for the same (space, seed);
        ``clearance`` m from obstacles (None: the car's radius + 5 cm)."""
        if clearance is None:
            clearance = self.expert.vehicle.radius + START_MARGIN
        return sample_episodes(self.space.name, self.planner, count, seed, clearance,
                               min_path_length, heading)

    def building_episodes(self, building: Scene, count: int, seed: int,
                          min_path_length: float = 3.0, heading: str = "uniform",
                          clearance: float | None = None, snap: float = SNAP_DISTANCE
                          ) -> list[tuple[EpisodeSpec, bool]]:
        """For a SLAM map's scene: ``count`` episodes drawn in the building it was made of
        (``building``: that space's scene, :meth:`episodes`' rules), moved into the map frame,
        start and goal each moved to the nearest map cell within ``snap`` m with the same
        clearance (the map's walls are drawn thicker and rougher than the building's), and
        planned on this map; with whether it was joined (if not — no such cell, or no path —
        the building's path moved into the map stands in for the plan). The same pairs
        whatever the map's conditioning, so settings are compared on the same episodes."""
        if clearance is None:
            clearance = self.expert.vehicle.radius + START_MARGIN
        rotate, shift = self.space.building_to_map()
        turn = float(np.arctan2(rotate[1, 0], rotate[0, 0]))
        plan = self.planner.floorplan
        roomy = np.argwhere(self.planner.clearance >= clearance)
        tree = cKDTree(plan.cell_to_world(roomy)) if len(roomy) else None
        out = []
        for spec in building.episodes(count, seed, min_path_length, heading, clearance):
            ends = np.stack([rotate @ np.asarray(spec.start[:2]) + shift,
                             rotate @ np.asarray(spec.goal) + shift])
            joined = tree is not None
            if joined:
                dist, near = tree.query(ends)
                joined = bool(np.all(dist <= snap))
                ends = np.where((dist <= snap)[:, None], tree.data[near], ends)
            start, goal = ends
            pose = (float(start[0]), float(start[1]),
                    float(np.mod(spec.start[2] + turn, 2 * np.pi)))
            path = spec.path @ rotate.T + shift
            if joined:
                try:
                    path = self.planner.plan(start, goal)
                except NoPathError:
                    joined = False
            out.append((EpisodeSpec(pose, (float(goal[0]), float(goal[1])), path), joined))
        return out

    def off_map(self, spec: EpisodeSpec) -> bool:
        """Whether the start or goal of ``spec`` (map frame, m) lies where this space's map as
        written shows nothing: an unknown cell, or off the grid."""
        plan = self.space.raw_floorplan
        cells = plan.world_to_cell(np.array([spec.start[:2], spec.goal], dtype=float))
        inside = plan.inside(cells)
        if not inside.all():
            return True
        return bool((plan.grid[cells[:, 0], cells[:, 1]] == UNKNOWN).any())

    @contextmanager
    def open(self, style: str | None = None, camera: CameraParams | None = None,
             laser_rng: np.random.Generator | None = None) -> Iterator[OpenWorld]:
        """The space as a pybullet world in look ``style`` (None: its own) with a camera
        (``camera`` None: none) and a laser whose noise draws from ``laser_rng``; closed on
        exit."""
        with World.from_space(self.space, style, self.rollout_params.view_culling) as world:
            laser = Laser(world, self.expert.vehicle.laser_mount, self.laser_params,
                          rng=laser_rng)
            cam = None if camera is None else Camera(world, camera)
            rollout = Rollout(world, self.planner, self.expert.vehicle, laser,
                              self.rollout_params, cam)
            yield OpenWorld(world, laser, cam, rollout, self.expert, self.laser_params,
                            self.behaviour)
