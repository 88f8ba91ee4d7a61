"""The closed loop shared by evaluation, data generation and DAgger.

A batch of cars drives side by side in one world (cars do not see or touch each other): each
step the laser scans, the planner picks each car's waypoint, the agent turns the observation
into controls [v̇, ψ̇], the Ackermann model integrates them, and each car's episode ends when it
reaches its goal (within 1.5 r), touches an obstacle (first contact stops it), makes no progress
for ``stuck_time`` seconds, or runs out of time. World frame: metres, radians, seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from neural_rmp.rmp.ackermann import CarState, integrate
from neural_rmp.rmp.vehicle import Vehicle
from neural_rmp.rollout_params import RolloutParams
from neural_rmp.sim.planning.episodes import EpisodeSpec
from neural_rmp.sim.planning.maneuver import (
    KnownFreeTest,
    ManeuverParams,
    ManeuverPlanner,
    grown_outline,
)
from neural_rmp.sim.planning.planner import Planner
from neural_rmp.sim.planning.recovery import PATH_SEARCH_SPAN, RecoveryState, replan_avoiding
from neural_rmp.sim.world.collision import FootprintChecker
from neural_rmp.sim.world.sensors import Camera, Laser
from neural_rmp.threads import compiled_threads

__all__ = ["OUTCOMES", "Agent", "EpisodeResult", "Observation", "Rollout", "RolloutObserver",
           "RolloutParams"]

# unreachable and unmapped: never ended so by the rollout; an evaluation marks a start/goal pair
# drawn in the building that a SLAM map's planner cannot join (neural_rmp.scene.Scene.
# building_episodes) unmapped when its start or goal lies where the map shows nothing (the
# mapping robot never saw it: Scene.off_map), else unreachable
OUTCOMES = ("reached", "collision", "stuck", "timeout", "unreachable", "unmapped")


@dataclass(frozen=True)
class Observation:
    """What the agents see for the B active cars. Robot frame unless stated.

    state: the cars' CarState (pose in the world frame); ranges (B, beams) m; obstacles
    (B, beams, 2) laser end points; waypoint (B, 2); images (B, H, W, 3) uint8 or None.
    """

    state: CarState
    ranges: np.ndarray
    obstacles: np.ndarray
    waypoint: np.ndarray
    images: np.ndarray | None
    car_index: np.ndarray


class Agent(Protocol):
    """Turns observations into controls (B, 2) = [v̇ m/s², ψ̇ rad/s]."""

    needs_images: bool

    def reset(self, cars: int) -> None: ...

    def act(self, obs: Observation) -> np.ndarray: ...


class RolloutObserver(Protocol):
    """Sees every step of a rollout (data generation, DAgger): ``step`` after the agent acted
    (the controls (B, 2) the cars ``obs.car_index`` drive with; ``planned`` (B,) bool: those
    that are a planned manoeuvre's, or with ``turn_round_drive=false`` a plan's label for the
    state, None without recovery or turn-rounds), ``finish`` when episodes end (their indices
    into the episode list and their outcomes)."""

    def step(self, step: int, obs: Observation, controls: np.ndarray,
             planned: np.ndarray | None = None) -> None: ...

    def finish(self, episodes: np.ndarray, outcomes: list[str]) -> None: ...


@dataclass
class EpisodeResult:
    """How one episode ended, its trajectory (T + 1, 3) and distances in m."""

    spec: EpisodeSpec
    outcome: str
    steps: int
    travelled: float
    poses: np.ndarray
    collision_at: tuple[float, float] | None = None
    min_speed: float = 0.0
    guarded_steps: int = 0  # steps a learned agent gave the safe command (agents.failsafe)
    recoveries: int = 0     # recovery attempts (rollout.recovery other than none)

    @property
    def spl(self) -> float:
        """Success weighted by (planned) path length (Anderson et al. 2018)."""
        if self.outcome != "reached":
            return 0.0
        length = self.spec.path_length
        return length / max(length, self.travelled, 1e-9)

    def row(self, dt: float) -> dict:
        return {"outcome": self.outcome, "time_s": round(self.steps * dt, 2),
                "path_length_m": round(self.spec.path_length, 3),
                "travelled_m": round(self.travelled, 3), "spl": round(self.spl, 4),
                "start": [round(v, 3) for v in self.spec.start],
                "goal": [round(v, 3) for v in self.spec.goal],
                "collision_at": None if self.collision_at is None else
                [round(v, 3) for v in self.collision_at],
                "min_speed": round(self.min_speed, 3), "guarded_steps": self.guarded_steps,
                "recoveries": self.recoveries}


@dataclass
class Progress:
    """Per episode: the closest it came to its goal (m), the furthest point of its path it
    reached (index) and the step it last improved either (the stuck rule)."""

    best_goal_distance: np.ndarray
    best_path_index: np.ndarray
    last_improved: np.ndarray


class Rollout:
    """Runs batches of episodes of one vehicle in one world with one planner."""

    def __init__(self, world, planner: Planner, vehicle: Vehicle, laser: Laser,
                 params: RolloutParams | None = None, camera: Camera | None = None) -> None:
        self.world = world
        self.planner = planner
        self.vehicle = vehicle
        self.laser = laser
        self.camera = camera
        self.params = params or RolloutParams()
        self.collision = FootprintChecker(world.shapes, vehicle.points,
                                          self.params.collision_margin, world.floorplan)
        self._maneuvers: ManeuverPlanner | None = None

    def run(self, agent: Agent, episodes: list[EpisodeSpec], progress=None,
            observer: RolloutObserver | None = None, lights: list | None = None,
            max_active: int | None = None) -> list[EpisodeResult]:
        """Drive the episodes side by side; ``progress`` (a tqdm bar) counts finished episodes,
        ``observer`` sees each step, ``lights`` (one sensors.Lighting per episode) light the
        camera images. With ``max_active`` at most that many cars drive at once, the next
        episode starting as soon as one ends (the results do not depend on it)."""
        with compiled_threads(self.params.threads):
            return self._run(agent, episodes, progress, observer, lights, max_active)

    def _run(self, agent: Agent, episodes: list[EpisodeSpec], progress,
             observer: RolloutObserver | None, lights: list | None,
             max_active: int | None) -> list[EpisodeResult]:
        p = self.params
        n = len(episodes)
        starts = np.array([e.start for e in episodes], dtype=float).reshape(n, 3)
        goals = np.array([e.goal for e in episodes], dtype=float).reshape(n, 2)
        paths = [e.path for e in episodes]
        packed = self.planner.pack(paths)
        state = CarState.at_rest(starts[:, 0], starts[:, 1], starts[:, 2])
        outcome = np.array(["timeout"] * n, dtype=object)
        steps = np.zeros(n, dtype=int)
        travelled = np.zeros(n)
        min_speed = np.zeros(n)
        collision_at: list[tuple[float, float] | None] = [None] * n
        poses = [[starts[i].copy()] for i in range(n)] if p.record else None
        wp_index = np.zeros(n, dtype=np.int64)
        prog = Progress(np.hypot(*(starts[:, :2] - goals).T), np.zeros(n, dtype=np.int64),
                         np.zeros(n, dtype=int))
        limit = n if max_active is None else max(int(max_active), 1)
        active = np.zeros(n, dtype=bool)
        active[:limit] = True
        waiting = limit  # the next episode to start
        agent.reset(n)
        recovery = RecoveryState(n, p, self.maneuver_planner()) \
            if p.recovery != "none" or p.turn_round != "none" else None
        step = -1
        while True:
            step += 1
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            if recovery is not None and recovery.due.any():  # backed up: a new plan
                for i in np.flatnonzero(recovery.due):
                    path = replan_avoiding(self.planner, state.position[i], goals[i],
                                           recovery.avoid[i], p.replan_radius, p.replan_penalty)
                    recovery.due[i] = False
                    if path is not None:
                        paths[i] = path
                        wp_index[i] = 0
                        prog.best_path_index[i] = 0
                        prog.last_improved[i] = step
                packed = self.planner.pack(paths)
            everyone = idx.size == n  # all cars drive: idx is 0 .. n-1
            cars = state if everyone else state.select(idx)
            render = agent.needs_images or (observer is not None and self.camera is not None)
            obs, wp_index[idx] = self.sense(cars, packed, idx, wp_index[idx], render,
                                            None if lights is None else [lights[i] for i in idx])
            controls = agent.act(obs)
            if not np.all(np.isfinite(controls)):
                bad = idx[~np.all(np.isfinite(controls), axis=-1)]
                raise FloatingPointError(f"agent returned non-finite controls for cars "
                                         f"{bad[:10].tolist()} at step {step}")
            if p.turn_round != "none" and p.turn_round_drive:
                recovery.turn_round(idx, cars, obs.waypoint, paths, prog, step,
                                    math.radians(p.turn_round_angle), p.turn_round_speed,
                                    p.turn_round_attempts, p.turn_round_toward)
            elif p.turn_round != "none":
                recovery.labelled[idx] = False
                recovery.label_turn_rounds(idx, cars, obs.waypoint, paths, prog,
                                           math.radians(p.turn_round_angle))
            if recovery is not None:
                controls = recovery.override(idx, cars, controls, self.vehicle,
                                             self._backing_blocked)
            if observer is not None:
                self._observe(observer, step, obs, controls, recovery, idx)
            moved = integrate(cars, np.asarray(controls, dtype=float), self.vehicle, p.dt)
            travelled[idx] += np.hypot(moved.x - cars.x, moved.y - cars.y)
            min_speed[idx] = np.minimum(min_speed[idx], moved.speed)
            state = moved if everyone else state.scatter(idx, moved)
            steps[idx] += 1
            if p.record:
                for k, i in enumerate(idx):
                    poses[i].append(np.array([moved.x[k], moved.y[k], moved.theta[k]]))
            hit, reached, stuck = self.judge(moved, goals[idx], prog, idx, packed, step)
            if p.recovery != "none" and stuck.any():
                stuck = recovery.start(idx, stuck, moved, obs.waypoint, self.vehicle,
                                       prog, step, paths)
            for k in np.flatnonzero(hit):
                outcome[idx[k]] = "collision"
                collision_at[idx[k]] = (float(moved.x[k]), float(moved.y[k]))
            outcome[idx[reached]] = "reached"
            outcome[idx[stuck]] = "stuck"
            done = hit | reached | stuck | (steps[idx] >= p.max_steps)  # else "timeout"
            finished = int(np.count_nonzero(done))
            if not finished:
                continue
            active[idx[done]] = False
            if observer is not None:
                observer.finish(idx[done], [str(outcome[i]) for i in idx[done]])
            if progress is not None:
                progress.update(finished)
            start = np.arange(waiting, min(waiting + finished, n))
            if start.size:  # the next episodes take the free places
                active[start] = True
                prog.last_improved[start] = step + 1
                waiting += start.size
        return [EpisodeResult(episodes[i], str(outcome[i]), int(steps[i]), float(travelled[i]),
                              np.array(poses[i]) if p.record else starts[i][None],
                              collision_at[i], float(min_speed[i]),
                              recoveries=0 if recovery is None else int(recovery.count[i]))
                for i in range(n)]

    @staticmethod
    def _observe(observer: RolloutObserver, step: int, obs: Observation, controls: np.ndarray,
                 recovery: RecoveryState | None, idx: np.ndarray) -> None:
        """Hand the step to the observer: where a plan labels a state the agent drives
        (``turn_round_drive=false``), the plan's command stands in for the controls."""
        if recovery is None:  # observers written before ``planned`` existed still work
            observer.step(step, obs, controls)
            return
        labelled = recovery.labelled[idx]
        if labelled.any():
            controls = np.where(labelled[:, None], recovery.planned_command[idx], controls)
        observer.step(step, obs, controls, recovery.planned[idx] | labelled)

    def sense(self, cars: CarState, packed, paths: np.ndarray, wp_index: np.ndarray,
              render: bool, lights: list | None = None) -> tuple[Observation, np.ndarray]:
        """What the cars see: laser ranges and end points, each car's waypoint on its path
        ``paths`` (B,) of ``packed`` (robot frame; the planner's progress index ``wp_index``
        (B,) updated and returned) and, with ``render``, the camera images."""
        ranges = self.laser.ranges(cars)
        obstacles = self.laser.points(ranges)
        waypoints, wp_index = self.planner.waypoints_packed(cars.position, packed, paths,
                                                            wp_index)
        waypoint = cars.to_robot_frame(waypoints[:, None, :])[:, 0]
        images = self.camera.render_batch(cars, lights) if render else None
        return Observation(cars, ranges, obstacles, waypoint, images, paths), wp_index

    def judge(self, moved: CarState, goals: np.ndarray, prog: Progress, paths: np.ndarray,
              packed, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(collided, reached, stuck) (B,) bool for cars that just moved to ``moved`` (goals
        (B, 2) world m); at most one is true per car; updates the progress record."""
        p = self.params
        hit = self.collision.collides(moved)
        here = moved.position
        reached = ~hit & (np.hypot(here[:, 0] - goals[:, 0], here[:, 1] - goals[:, 1])
                          < p.goal_tolerance * self.vehicle.radius)
        stuck = ~(hit | reached) & self._no_progress(prog, paths, here, goals, packed, step,
                                                     round(p.stuck_time / p.dt))
        return hit, reached, stuck

    def maneuver_planner(self) -> ManeuverPlanner | None:
        """The planner of ``rollout.recovery=maneuver`` (None for the other kinds), built once
        per rollout: manoeuvres keep ``maneuver_margin`` m from obstacles and the whole outline
        on known free cells of the planner's map."""
        p = self.params
        if "maneuver" not in (p.recovery, p.turn_round):
            return None
        if self._maneuvers is None:
            outline = grown_outline(self.vehicle.points, p.collision_margin + p.maneuver_margin)
            checker = FootprintChecker(self.world.shapes, outline, 0.0, self.world.floorplan)
            off_free = KnownFreeTest(self.planner.floorplan, outline)

            def blocked(cars: CarState) -> np.ndarray:
                return checker.collides(cars) | off_free(cars)

            self._maneuvers = ManeuverPlanner(blocked, self.vehicle, p.dt, ManeuverParams(
                speed=p.backup_speed, ahead=p.maneuver_ahead,
                max_expansions=p.maneuver_expansions))
        return self._maneuvers

    def _backing_blocked(self, cars: CarState, controls: np.ndarray,
                         horizon: int = 4) -> np.ndarray:
        """(B,) bool: cars whose footprint would touch an obstacle within ``horizon`` steps
        of these controls (held); 1 step is the move itself."""
        ahead = cars
        blocked = np.zeros(len(np.atleast_1d(cars.x)), dtype=bool)
        for _ in range(horizon):
            ahead = integrate(ahead, controls, self.vehicle, self.params.dt)
            blocked |= self.collision.collides(ahead)
        return blocked

    def _no_progress(self, prog: Progress, idx, here, goals, packed, step, window) -> np.ndarray:
        """Update the progress record; True where nothing improved for ``window`` steps.

        Progress is getting closer to the goal or further along the planned path (the nearest
        path point within ``PATH_SEARCH_SPAN`` m of path ahead), each by more than
        ``progress_step``.
        """
        resolution = self.planner.floorplan.resolution
        step_cells = max(self.params.progress_step / resolution, 1.0)
        dist = np.hypot(here[:, 0] - goals[:, 0], here[:, 1] - goals[:, 1])
        improved = dist < prog.best_goal_distance[idx] - self.params.progress_step
        prog.best_goal_distance[idx] = np.minimum(prog.best_goal_distance[idx], dist)
        ahead = round(PATH_SEARCH_SPAN / resolution)
        nearest = packed.nearest_ahead(idx, here, prog.best_path_index[idx], ahead)
        moved_on = nearest >= prog.best_path_index[idx] + step_cells
        prog.best_path_index[idx] = np.where(moved_on, nearest, prog.best_path_index[idx])
        improved |= moved_on
        prog.last_improved[idx[improved]] = step
        return step - prog.last_improved[idx] >= window

