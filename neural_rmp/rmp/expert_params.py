"""The expert's car-independent parameters (``conf/expert/*.yaml``), validated: one
ConfigError naming the key and the file for a bad value, extra leaf RMPs instantiated."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

import neural_rmp.rmp.algebra as algebra
from neural_rmp.config import Checker, group_file, human
from neural_rmp.rmp.ackermann import JACOBIAN_MODES, JacobianMode
from neural_rmp.rmp.leaves import ExtraRMP

BACKENDS = ("numba", "numpy", "fused")
REAR_SENSING = ("none", "map", "memory", "seen")
OBSTACLE_SURFACES = ("points", "scan")
# keys newer than some saved configs (checkpoints, exported models): the value before them
ADDED_KEYS = {"obstacle_closing_floor": 1.0, "obstacle_closing_speed": 0.3,
              "obstacle_surface": "points", "obstacle_surface_jump": 0.15,
              "obstacle_surface_length": 0.03}


@dataclass(frozen=True)
class ExpertParams:
    """Car-independent expert parameters (``conf/expert/*.yaml``); per-car gains live in Vehicle.

    jacobian: ``reference`` (the authors', without 1/L, no velocity terms) or ``exact``.
    goal_attraction_gain α (m/s²), goal_damping β (1/s), goal_epsilon (m);
    obstacle_damping η (s/m), obstacle_offset γ, obstacle_epsilon (m);
    obstacle metric w(d) = scale · exp(−decay (d − offset)), decay in 1/m, offset in m;
    obstacle_cutoff (m or None): obstacle points further from a control point are left out;
    obstacle_closing_floor s₀ ∈ [0, 1] and obstacle_closing_speed v_s (m/s): each obstacle
    point's metric is scaled by s₀ + (1 − s₀) clip(u·ẋ / v_s, 0, 1), u·ẋ the control point's
    speed toward it (1: the paper's metric of distance alone; below 1, obstacles the car is not
    closing on weigh less, so it creeps through gaps it would stop before);
    obstacle_surface: ``points`` (each obstacle point on its own, the paper) or ``scan`` (the
    points, in beam order, read as surfaces: weighed by the length of surface each stands for
    over obstacle_surface_length m, closing measured along the surface normal; neighbours
    further apart than obstacle_surface_jump m are on different surfaces;
    ``rmp.scan_surfaces``; needs rear_sensing ``none`` or ``map``);
    rcond: relative pseudo-inverse cut-off; backend: ``fused`` (the whole decision compiled per
    car, ``rmp.decision``; with extra_rmps, Python leaves, it falls back to ``numba``), ``numba``
    (array form, compiled obstacle sums) or ``numpy`` (all arrays): equal to rounding;
    extra_rmps: leaves added from
    config. Improvements over the authors' expert (off in ``reference``): rear_sensing
    ``none`` | ``map`` (rear_beams more beams cast on the known map fill the laser's blind
    sector) | ``memory`` (scan points of the last few seconds, carried in the world frame) |
    ``seen`` (the realizable-label expert: the scan's beams inside the camera's seen_fov
    degrees, and along every other bearing the first place no such beam has swept free this
    episode: ``agents.seen_space``); all_points_avoid gives every control point obstacle RMPs
    (those the vehicle table leaves without get rear_obstacle_gain as their obstacle
    acceleration gain);
    head_damping (s m/rad) replaces the vehicle's heading-RMP damping D when not None;
    reverse_speed_limit (m/s or None): the commanded v̇ is raised where needed so that the speed
    ``reverse_limit_time`` s later (the control period, rollout.dt) is no faster backwards
    (:func:`limit_reverse_speed`; every head's command passes through it);
    forward_turn (deg or None): a waypoint further round than this from straight ahead, with
    less than forward_turn_clearance m free straight behind the car, is replaced by a point
    ahead on its side — the car turns round forwards instead of reversing into what it has
    not seen (the realizable-label expert's start manoeuvre).

    What the expert agent does around the decision — the memory's and seen space's extent,
    the deadlock escape, the brake guard — is :class:`neural_rmp.agents.behaviour.
    ExpertBehaviour`, read from the same config node.
    """

    name: str = "reference"
    jacobian: JacobianMode = "reference"
    goal_attraction_gain: float = 0.18
    goal_damping: float = 0.2
    goal_epsilon: float = 0.01
    obstacle_damping: float = 0.2
    obstacle_offset: float = 0.1
    obstacle_epsilon: float = 0.001
    obstacle_metric_scale: float = 1.0 / 16.0
    obstacle_metric_decay: float = 9.0
    obstacle_metric_offset: float = 0.49
    obstacle_cutoff: float | None = None
    obstacle_closing_floor: float = 1.0
    obstacle_closing_speed: float = 0.3
    obstacle_surface: str = "points"
    obstacle_surface_jump: float = 0.15
    obstacle_surface_length: float = 0.03
    rcond: float = algebra.DEFAULT_RCOND
    backend: str = "fused"
    rear_sensing: str = "none"
    rear_beams: int = 25
    seen_fov: float = 118.6
    all_points_avoid: bool = False
    rear_obstacle_gain: float = 1.0
    head_damping: float | None = None
    reverse_speed_limit: float | None = None
    reverse_limit_time: float = 0.1
    forward_turn: float | None = None
    forward_turn_clearance: float = 1.0
    extra_rmps: tuple[tuple[str, ExtraRMP], ...] = ()

    def scan_in_view(self, angles: np.ndarray) -> np.ndarray | None:
        """(beams,) bool: which laser beams at ``angles`` (rad, robot frame) the expert trusts —
        those inside the camera's field of view with ``rear_sensing=seen``, else None (all)."""
        if self.rear_sensing != "seen":
            return None
        return np.abs(np.asarray(angles, dtype=float)) <= np.deg2rad(self.seen_fov) / 2

    @classmethod
    def from_config(
        cls, cfg: Mapping[str, Any], num_points: int | None = None, origin: str | None = None
    ) -> ExpertParams:
        """Validate an ``expert`` config node (and instantiate its extra RMPs)."""
        name = str(cfg.get("name", "?"))
        check = Checker(cfg, "expert", origin or group_file("expert", name), added=ADDED_KEYS)
        pos = {"positive": True}
        nonneg = {"nonnegative": True}
        decay = check.number("obstacle_metric_decay", **nonneg)
        offset = check.number("obstacle_metric_offset")
        if decay * offset > 700.0:  # the weight constant scale · e^(decay · offset) overflows
            raise check.fail("obstacle_metric_offset", f"times obstacle_metric_decay must be at "
                             f"most 700 (the metric weight e^(decay · offset) overflows), got "
                             f"{human(offset)} × {human(decay)}")
        if check.number("obstacle_closing_floor", nonnegative=True) > 1.0:
            raise check.fail("obstacle_closing_floor", "must be at most 1 (1: the metric of "
                             f"distance alone), got {human(check.get('obstacle_closing_floor'))}")
        surface = check.choice("obstacle_surface", OBSTACLE_SURFACES)
        if surface == "scan" and check.get("rear_sensing") in ("memory", "seen"):
            raise check.fail("obstacle_surface", "scan needs the obstacle points in beam order: "
                             "rear_sensing none or map, got rear_sensing "
                             f"{check.get('rear_sensing')}")
        return cls(
            name=name,
            jacobian=check.choice("jacobian", JACOBIAN_MODES),  # type: ignore[arg-type]
            goal_attraction_gain=check.number("goal_attraction_gain", **nonneg),
            goal_damping=check.number("goal_damping", **nonneg),
            goal_epsilon=check.number("goal_epsilon", **pos),
            obstacle_damping=check.number("obstacle_damping", **nonneg),
            obstacle_offset=check.number("obstacle_offset", **nonneg),
            obstacle_epsilon=check.number("obstacle_epsilon", **pos),
            obstacle_metric_scale=check.number("obstacle_metric_scale", **nonneg),
            obstacle_metric_decay=check.number("obstacle_metric_decay", **nonneg),
            obstacle_metric_offset=check.number("obstacle_metric_offset"),
            obstacle_cutoff=check.optional_number("obstacle_cutoff", positive=True),
            obstacle_closing_floor=check.number("obstacle_closing_floor", nonnegative=True),
            obstacle_closing_speed=check.number("obstacle_closing_speed", positive=True),
            obstacle_surface=surface,
            obstacle_surface_jump=check.number("obstacle_surface_jump", positive=True),
            obstacle_surface_length=check.number("obstacle_surface_length", positive=True),
            rcond=check.number("rcond", **pos),
            backend=check.choice("backend", BACKENDS),
            rear_sensing=check.choice("rear_sensing", REAR_SENSING),
            rear_beams=int(check.number("rear_beams", positive=True)),
            seen_fov=check.number("seen_fov", positive=True),
            all_points_avoid=bool(check.get("all_points_avoid")),
            rear_obstacle_gain=check.number("rear_obstacle_gain", nonnegative=True),
            head_damping=check.optional_number("head_damping", positive=True),
            reverse_speed_limit=check.optional_number("reverse_speed_limit", positive=True),
            reverse_limit_time=check.number("reverse_limit_time", positive=True),
            forward_turn=check.optional_number("forward_turn", positive=True),
            forward_turn_clearance=check.number("forward_turn_clearance", nonnegative=True),
            extra_rmps=_extra_rmps(check, num_points),
        )


def _extra_rmps(check: Checker, num_points: int | None) -> tuple[tuple[str, ExtraRMP], ...]:
    """Instantiate ``expert.extra_rmps.NAME`` entries (``_target_`` nodes, as Hydra writes
    them; built here with importlib, so the car's runtime needs no Hydra)."""
    node = check.get("extra_rmps")
    if node is None:
        return ()
    if not isinstance(node, Mapping):
        raise check.fail("extra_rmps", "must be a mapping NAME -> {_target_: ..., points: [...]}")
    leaves = []
    for key, spec in node.items():
        where = f"extra_rmps.{key}"
        if not isinstance(spec, Mapping) or "_target_" not in spec:
            raise check.fail(where, "needs a _target_ naming an ExtraRMP class")
        try:
            leaf = _build_leaf(spec)
        except Exception as exc:  # import, argument and validation errors of the leaf class
            raise check.fail(where, f"could not be built: {type(exc).__name__}: {exc}"
                             ) from exc
        if not isinstance(leaf, ExtraRMP):
            raise check.fail(where, f"{spec['_target_']} is not an ExtraRMP")
        if num_points is not None and (leaf.points.min() < 0 or leaf.points.max() >= num_points):
            raise check.fail(where + ".points", f"must be indices in [0, {num_points})")
        leaves.append((str(key), leaf))
    return tuple(leaves)


def _build_leaf(spec: Mapping[str, Any]) -> Any:
    """``_target_`` (a dotted class path) called with the node's other keys."""
    module, _, name = str(spec["_target_"]).rpartition(".")
    target = getattr(importlib.import_module(module), name)
    return target(**{str(k): v for k, v in spec.items() if k != "_target_"})
