"""Recovery when a car makes no progress, as Nav2's recovery behaviours do it: back up a little,
then re-plan from where the car is with the place where it got stuck costed, so the next path
goes another way if there is one; each further attempt costs one more place. Used by the
rollout with ``rollout.recovery=backup_replan`` (backing up straight) or ``backup_turn``
(backing up with the wheels turned away from the waypoint, the reversing leg of a three-point
turn: the nose swings toward where the car must go, so an Ackermann car that stands before a
turn too tight for it takes the turn on the next try) or ``maneuver`` (a manoeuvre planned for
the car — a three-point turn or more legs, ``sim.planning.maneuver`` — to a pose on its path a
little further on, headed along it; where none is found, ``backup_replan``'s backing up);
``none`` keeps the paper's rule (no progress for ``stuck_time`` ends the episode as stuck).
With ``backup_replan``, ``recovery_direction=away`` moves a car whose waypoint lies behind it
forwards instead (straight): it got stuck reversing toward that waypoint, so backing up would
push it further into what stopped it. World frame, metres, seconds, radians."""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from neural_rmp.rmp.ackermann import CarState
from neural_rmp.rmp.vehicle import Vehicle
from neural_rmp.sim.planning.maneuver import (
    ManeuverPlanner,
    path_pose_ahead,
    speed_steering_controls,
)
from neural_rmp.sim.planning.planner import NoPathError, Planner

RECOVERY_KINDS = ("none", "backup_replan", "backup_turn", "maneuver")
TURN_ROUND_KINDS = ("none", "maneuver")  # rollout.turn_round: never | a planned manoeuvre
TURN_ROUND_TOWARD = ("waypoint", "path")  # rollout.turn_round_toward: what must lie off the nose
RECOVERY_DIRECTIONS = ("back", "away")  # always backwards | forwards when the waypoint is behind
PATH_SEARCH_SPAN = 3.0  # m of path from the car's progress point searched for its nearest point


def turn_round_states(waypoint: np.ndarray, speed: np.ndarray, angle: float,
                      slower_than: float = math.inf) -> np.ndarray:
    """(B,) bool: cars (or frames) whose waypoint (B, 2, robot frame, m) lies more than
    ``angle`` rad off the nose at a speed (B,) m/s below ``slower_than`` (any speed: inf)."""
    bearing = np.abs(np.arctan2(waypoint[:, 1], waypoint[:, 0]))
    return (bearing > angle) & (np.abs(speed) < slower_than)


def backup_controls(cars: CarState, speed: np.ndarray | float, steering_rate_limit: float,
                    dt: float, accel_limit: float = 2.0, steering: np.ndarray | float = 0.0
                    ) -> np.ndarray:
    """[v̇ m/s², ψ̇ rad/s] (B, 2) that drive the cars backwards at ``speed`` m/s (scalar or
    (B,); negative: forwards): the speed toward −speed within ``accel_limit``, the steering
    angle toward ``steering`` rad (scalar or (B,); 0: straight) within
    ``steering_rate_limit``."""
    return speed_steering_controls(cars, -np.asarray(speed, dtype=float), steering,
                                   steering_rate_limit, dt, accel_limit)


def turning_backup_steering(waypoints: np.ndarray, steering_limit: float,
                            straight_within: float) -> np.ndarray:
    """Steering angle (B,) rad to back up with so that the nose turns toward ``waypoints``
    (B, 2, robot frame, m): full lock away from the waypoint's side (reversing, the heading
    turns toward the side the wheels point away from), straight back when the waypoint lies
    within ``straight_within`` rad of dead ahead."""
    bearing = np.arctan2(waypoints[:, 1], waypoints[:, 0])
    side = np.where(np.abs(bearing) <= straight_within, 0.0, np.sign(bearing))
    return -side * steering_limit


def nearest_passable(planner: Planner, xy: np.ndarray, reach: float = 1.0) -> np.ndarray | None:
    """The centre of the passable cell nearest to ``xy`` within ``reach`` m (None: none)."""
    plan = planner.floorplan
    here = plan.world_to_cell(np.asarray(xy, dtype=float))
    span = int(np.ceil(reach / plan.resolution))
    r0, c0 = max(here[0] - span, 0), max(here[1] - span, 0)
    window = np.isfinite(planner.cost[r0:here[0] + span + 1, c0:here[1] + span + 1])
    cells = np.argwhere(window) + np.array([r0, c0])
    if len(cells) == 0:
        return None
    best = cells[np.argmin(np.hypot(*(cells - here).T))]
    return plan.cell_to_world(best)


def replan_avoiding(planner: Planner, start: np.ndarray, goal: np.ndarray,
                    avoid: list[np.ndarray], radius: float, penalty: float
                    ) -> np.ndarray | None:
    """A path (N, 2) from ``start`` (or the nearest passable cell) to ``goal`` whose cells
    within ``radius`` m of each point in ``avoid`` cost ``penalty`` more per step (still
    passable: the only way stays open); None when there is no path."""
    start = np.asarray(start, dtype=float)
    if not planner.passable(start):
        start = nearest_passable(planner, start)
        if start is None:
            return None
    plan = planner.floorplan
    cost = planner.cost.copy()
    span = int(np.ceil(radius / plan.resolution))
    for spot in avoid:
        r, c = plan.world_to_cell(np.asarray(spot, dtype=float))
        rows = np.arange(max(r - span, 0), min(r + span + 1, cost.shape[0]))
        cols = np.arange(max(c - span, 0), min(c + span + 1, cost.shape[1]))
        near = np.hypot(*np.meshgrid(rows - r, cols - c, indexing="ij")) <= span
        cost[np.ix_(rows, cols)] += np.where(near, penalty, 0.0)
    try:
        return planner.plan(start, np.asarray(goal, dtype=float), cost=cost)
    except NoPathError:
        return None


class RecoveryParams(Protocol):
    """The rollout settings recovery reads (``neural_rmp.rollout.RolloutParams``)."""

    recovery: str
    recovery_attempts: int
    recovery_direction: str  # back | away
    backup_time: float       # s
    backup_speed: float      # m/s
    backup_turn_within: float  # deg
    maneuver_hold_check: bool  # planned steps also checked with their controls held
    dt: float                # s


class StepProgress(Protocol):
    """The progress record of the rollout's stuck rule: per episode the step it last improved
    and the furthest path point it reached (index)."""

    last_improved: np.ndarray
    best_path_index: np.ndarray


class RecoveryState:
    """The recovery state of one run's episodes (``rollout.recovery=backup_replan``,
    ``backup_turn`` or ``maneuver``): attempts made, steps of backing up left, the steering
    angle to back up with (rad; 0 for ``backup_replan``), the speed (m/s, positive backwards;
    negative for a car that pulls forwards with ``recovery_direction=away``), the planned
    manoeuvre's controls and the step reached in them (``maneuver``, with its planner), the
    places each avoids, and who needs a new plan."""

    def __init__(self, n: int, params: RecoveryParams,
                 maneuvers: ManeuverPlanner | None = None) -> None:
        if params.recovery == "maneuver" and maneuvers is None:
            raise ValueError("rollout.recovery=maneuver needs a ManeuverPlanner")
        self.params = params
        self.maneuvers = maneuvers
        self.plans: list[np.ndarray | None] = [None] * n
        self.plan_step = np.zeros(n, dtype=int)
        self.count = np.zeros(n, dtype=int)
        self.backing = np.zeros(n, dtype=int)
        self.steering = np.zeros(n)
        self.speed = np.full(n, float(params.backup_speed))
        self.due = np.zeros(n, dtype=bool)
        self.avoid: list[list[np.ndarray]] = [[] for _ in range(n)]
        self.turns = np.zeros(n, dtype=int)  # turn-rounds tried (``turn_round``)
        self.planned = np.zeros(n, dtype=bool)  # this step's command is a plan's
        self.planned_command = np.zeros((n, 2))  # label_turn_rounds: a fresh plan's first command
        self.labelled = np.zeros(n, dtype=bool)  # this step's label is planned_command

    def _path_target(self, cars: CarState, k: int, path: np.ndarray,
                     progress_index: int) -> np.ndarray:
        """(x, y, heading) world frame: where a manoeuvre of car ``k`` of ``cars`` onto
        ``path`` (N, 2) ends, ``ahead`` m past its nearest point (sought within
        PATH_SEARCH_SPAN m of path point ``progress_index``), headed along the path."""
        return path_pose_ahead(path, cars.position[k], self.maneuvers.params.ahead,
                               near_index=progress_index, within=PATH_SEARCH_SPAN)

    def _plan_onto_path(self, cars: CarState, k: int, path: np.ndarray,
                        progress_index: int) -> np.ndarray | None:
        """Controls (T, 2) of a manoeuvre that takes car ``k`` of ``cars`` onto ``path`` at
        :meth:`_path_target`; None when the search finds none."""
        target = self._path_target(cars, k, path, progress_index)
        return self.maneuvers.plan(cars.select(np.array([k])), target)

    def turn_round(self, idx: np.ndarray, cars: CarState, waypoints: np.ndarray,
                   paths: list[np.ndarray], prog: StepProgress, step: int, angle: float,
                   speed: float, attempts: int, toward: str = "waypoint") -> np.ndarray:
        """Cars of episodes ``idx`` (at ``cars``, waypoints (B, 2) robot frame m) that are in a
        turn-round state — not recovering, slower than ``speed`` m/s, their waypoint (``toward``
        ``waypoint``) or the end of the manoeuvre onto their path (``path``: the path pose
        ``ahead`` m past the car, which stays ahead where the waypoint is the car's own place)
        more than ``angle`` rad off the nose — start a manoeuvre planned to their path
        ``ahead`` m on (``rollout.turn_round=maneuver``), at most ``attempts`` tries an episode
        (a try whose search finds nothing drives on as before). Returns which started (B,)."""
        slow = (self.backing[idx] == 0) & (np.abs(cars.speed) < speed) \
            & (self.turns[idx] < attempts)
        reference = np.array(waypoints, dtype=float, copy=True)
        if toward == "path":
            for k in np.flatnonzero(slow):
                end = self._path_target(cars, k, paths[idx[k]], prog.best_path_index[idx[k]])
                reference[k] = cars.select(np.array([k])).to_robot_frame(end[None, None, :2])[0, 0]
        due = slow & turn_round_states(reference, cars.speed, angle)
        started = np.zeros(len(idx), dtype=bool)
        for k in np.flatnonzero(due):
            i = idx[k]
            self.turns[i] += 1
            plan = self._plan_onto_path(cars, k, paths[i], prog.best_path_index[i])
            if plan is None:
                continue
            self.plans[i], self.plan_step[i] = plan, 0
            self.backing[i] = len(plan) + 1
            self.steering[i] = 0.0
            prog.last_improved[i] = step
            started[k] = True
        return started

    def label_turn_rounds(self, idx: np.ndarray, cars: CarState, waypoints: np.ndarray,
                          paths: list[np.ndarray], prog: StepProgress, angle: float) -> None:
        """For cars of episodes ``idx`` whose waypoint lies more than ``angle`` rad off the nose
        (at any speed) and that are not recovering, a manoeuvre planned from where they are
        onto their path, as :meth:`turn_round` plans it, but not driven: its first command is
        this step's label (``planned_command``, flagged ``planned``; the agent drives on).
        DAgger rounds with ``rollout.turn_round_drive=false``: the learner's own turn-rounds,
        each state labelled by a plan from it."""
        facing_away = turn_round_states(waypoints, cars.speed, angle)
        for k in np.flatnonzero((self.backing[idx] == 0) & facing_away):
            i = idx[k]
            plan = self._plan_onto_path(cars, k, paths[i], prog.best_path_index[i])
            if plan is not None:
                self.planned_command[i] = plan[0]
                self.labelled[i] = True

    def start(self, idx: np.ndarray, stuck: np.ndarray, cars: CarState,
              waypoints: np.ndarray, vehicle: Vehicle, prog: StepProgress, step: int,
              paths: list[np.ndarray] | None = None) -> np.ndarray:
        """Stuck cars (``stuck`` (B,) of episodes ``idx``, now at ``cars``) with attempts left
        start a recovery (back up, then re-plan); with ``backup_turn`` they back up turning the
        nose toward their waypoint (``waypoints`` (B, 2), robot frame, m); with ``maneuver``
        they drive a manoeuvre planned to their path (``paths``, per episode) ``ahead`` m on,
        backing up as ``backup_replan`` does where none is found; with ``backup_replan`` (or
        ``maneuver``) and ``recovery_direction=away`` those whose waypoint is behind them pull
        forwards, straight. Returns which of ``stuck`` stay stuck."""
        p = self.params
        out = stuck.copy()
        if p.recovery == "maneuver" and paths is None:
            raise ValueError("rollout.recovery=maneuver needs the cars' paths")
        if p.recovery == "backup_turn":
            steering = turning_backup_steering(waypoints, vehicle.steering_limit,
                                               math.radians(p.backup_turn_within))
        else:
            steering = np.zeros(len(stuck))
        if p.recovery in ("backup_replan", "maneuver") and p.recovery_direction == "away":
            forwards = np.asarray(waypoints)[:, 0] < 0.0
        else:  # backup_turn reverses toward the turn: the reversing leg of a three-point turn
            forwards = np.zeros(len(stuck), dtype=bool)
        for k in np.flatnonzero(stuck):
            i = idx[k]
            if self.count[i] >= p.recovery_attempts:
                continue
            self.count[i] += 1
            prog.last_improved[i] = step
            out[k] = False
            if p.recovery == "maneuver":
                plan = self._plan_onto_path(cars, k, paths[i], prog.best_path_index[i])
                if plan is not None:  # drive it, then brake to rest and re-plan from there
                    self.plans[i], self.plan_step[i] = plan, 0
                    self.backing[i] = len(plan) + 1
                    self.steering[i] = 0.0
                    continue
            self.avoid[i].append(cars.position[k].copy())
            self.backing[i] = max(round(p.backup_time / p.dt), 1)
            self.steering[i] = steering[k]
            self.speed[i] = -p.backup_speed if forwards[k] else p.backup_speed
        return out

    def override(self, idx: np.ndarray, cars: CarState, controls: np.ndarray,
                 vehicle: Vehicle, blocked) -> np.ndarray:
        """The agent's controls (B, 2), replaced by backing up (or pulling forwards) for cars
        that are recovering; a car stops where ``blocked(cars, controls)`` says the motion
        (held a few steps) would touch an obstacle (turning first, then straight), a planned
        manoeuvre without ``maneuver_hold_check`` only where ``blocked(cars, controls, 1)``
        says its next step would; the last step brakes it to rest, and then it is due for a
        new plan."""
        self.planned[idx] = False
        rows = np.flatnonzero(self.backing[idx] > 0)
        if rows.size == 0:
            return controls
        controls = np.array(controls, dtype=float, copy=True)
        recovering = cars.select(rows)
        speed = self.speed[idx[rows]]
        back = backup_controls(recovering, speed, vehicle.steering_rate_limit, self.params.dt,
                               steering=self.steering[idx[rows]])
        planned = np.array([self.plans[i] is not None for i in idx[rows]], dtype=bool)
        self.planned[idx[rows[planned]]] = True
        for k in np.flatnonzero(planned):  # the manoeuvre's controls, step by step
            i = idx[rows[k]]
            back[k] = self.plans[i][min(self.plan_step[i], len(self.plans[i]) - 1)]
            self.plan_step[i] += 1
        held = ~planned | self.params.maneuver_hold_check  # a plan's steps were checked
        stop = np.zeros(rows.size, dtype=bool)
        if held.any():
            stop[held] = blocked(recovering.select(np.flatnonzero(held)), back[held])
        if not held.all():
            stop[~held] = blocked(recovering.select(np.flatnonzero(~held)), back[~held], 1)
        turning = stop & (self.steering[idx[rows]] != 0.0) & ~planned
        if turning.any():  # no room to back up turning: straight back, if there is room
            straight = backup_controls(recovering.select(np.flatnonzero(turning)),
                                       speed[turning], vehicle.steering_rate_limit,
                                       self.params.dt)
            back[turning] = straight
            stop[turning] = blocked(recovering.select(np.flatnonzero(turning)), straight)
        self.backing[idx[rows[stop]]] = 1  # no room behind: stop here and re-plan
        last = self.backing[idx[rows]] == 1
        if last.any():  # the last step of a recovery brings the car to rest
            back[last] = np.stack((-recovering.speed[last] / self.params.dt,
                                   np.zeros(int(last.sum()))), -1)
        controls[rows] = back
        self.backing[idx[rows]] -= 1
        self.due[idx[rows]] |= self.backing[idx[rows]] == 0
        for i in idx[rows[self.backing[idx[rows]] == 0]]:
            self.plans[i] = None
        return controls
