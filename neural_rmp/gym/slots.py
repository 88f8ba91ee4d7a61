"""Cars in one world stepped one control period at a time, each in its own episode: the engine
under the gymnasium environments. Sensing and the end rules are the rollout's own
(:meth:`Rollout.sense`, :meth:`Rollout.judge`), so an episode driven here ends exactly as in
``Rollout.run``. World frame: metres, radians, seconds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neural_rmp.rmp.ackermann import CarState, integrate
from neural_rmp.rollout import Observation, Progress, Rollout
from neural_rmp.sim.planning.episodes import EpisodeSpec


@dataclass
class StepOutcome:
    """Per slot after a step: how its episode ended ('' while it goes on), the path
    distance to the goal before and after (m), and whether the car collided."""

    outcome: np.ndarray        # (N,) object: '', reached, collision, stuck, timeout
    distance_before: np.ndarray
    distance_after: np.ndarray


def _path_distance(path: np.ndarray, remaining: np.ndarray, position: np.ndarray) -> float:
    """Distance to the goal along ``path`` (K, 2) from ``position``: the straight line to the
    nearest path point plus the path's length from there (``remaining`` (K,) m)."""
    gaps = np.hypot(*(path - position).T)
    k = int(np.argmin(gaps))
    return float(gaps[k] + remaining[k])


class CarSlots:
    """``n`` cars in one rollout's world; slot i drives the episode last given to
    :meth:`start`; a slot whose episode ended waits (its car is not stepped) until started
    again."""

    def __init__(self, rollout: Rollout, n: int) -> None:
        self.rollout = rollout
        self.n = int(n)
        self.episodes: list[EpisodeSpec | None] = [None] * self.n
        self.state = CarState.at_rest(np.zeros(self.n), np.zeros(self.n), np.zeros(self.n))
        self.steps = np.zeros(self.n, dtype=int)
        self.wp_index = np.zeros(self.n, dtype=np.int64)
        self.goals = np.zeros((self.n, 2))
        self.running = np.zeros(self.n, dtype=bool)
        self.progress = Progress(np.zeros(self.n), np.zeros(self.n, dtype=np.int64),
                                 np.zeros(self.n, dtype=int))
        self.step_count = 0   # steps of the world (the stuck rule's clock)
        self._packed = None
        self._remaining: list[np.ndarray] = [np.zeros(1)] * self.n
        self.last: Observation | None = None

    def start(self, slot: int, episode: EpisodeSpec) -> None:
        """Put slot ``slot``'s car at rest at the episode's start."""
        x, y, theta = (float(v) for v in episode.start)
        self.state = self.state.scatter(slot, CarState.at_rest(x, y, theta))
        self.episodes[slot] = episode
        self.goals[slot] = episode.goal
        self.steps[slot] = 0
        self.wp_index[slot] = 0
        self.running[slot] = True
        p = self.progress
        p.best_goal_distance[slot] = float(np.hypot(x - episode.goal[0], y - episode.goal[1]))
        p.best_path_index[slot] = 0
        p.last_improved[slot] = self.step_count
        path = np.asarray(episode.path, dtype=float)
        seg = np.hypot(*np.diff(path, axis=0).T)
        self._remaining[slot] = np.concatenate((np.cumsum(seg[::-1])[::-1], [0.0]))
        paths = [np.asarray(e.path if e is not None else episode.path, dtype=float)
                 for e in self.episodes]
        self._packed = self.rollout.planner.pack(paths)

    def observe(self, render: bool) -> Observation:
        """What every slot's car sees now (images with ``render``)."""
        idx = np.arange(self.n)
        self.last, self.wp_index = self.rollout.sense(self.state, self._packed, idx,
                                                      self.wp_index, render)
        return self.last

    def distance_to_goal(self) -> np.ndarray:
        """(N,) m along each slot's path from its car."""
        position = self.state.position
        return np.array([_path_distance(np.asarray(e.path, dtype=float), self._remaining[i],
                                        position[i]) if e is not None else 0.0
                         for i, e in enumerate(self.episodes)])

    def advance(self, controls: np.ndarray, hold: np.ndarray | None = None) -> StepOutcome:
        """Step the running cars by controls (N, 2) = [v̇ m/s², ψ̇ rad/s] (rows of waiting slots
        and of slots in ``hold`` (N,) bool are ignored); episodes that end stop their slot."""
        if self._packed is None:
            raise RuntimeError("start an episode in every slot first")
        before = self.distance_to_goal()
        moving = self.running if hold is None else self.running & ~np.asarray(hold, bool)
        idx = np.flatnonzero(moving)
        outcome = np.array([""] * self.n, dtype=object)
        if idx.size:
            cars = self.state.select(idx)
            moved = integrate(cars, np.asarray(controls, dtype=float)[idx],
                              self.rollout.vehicle, self.rollout.params.dt)
            self.state = self.state.scatter(idx, moved)
            self.steps[idx] += 1
            hit, reached, stuck = self.rollout.judge(moved, self.goals[idx], self.progress, idx,
                                                     self._packed, self.step_count)
            timeout = ~(hit | reached | stuck) & (self.steps[idx] >= self.rollout.params.max_steps)
            for mask, name in ((hit, "collision"), (reached, "reached"), (stuck, "stuck"),
                               (timeout, "timeout")):
                outcome[idx[mask]] = name
            self.running[idx[hit | reached | stuck | timeout]] = False
        self.step_count += 1
        return StepOutcome(outcome, before, self.distance_to_goal())
