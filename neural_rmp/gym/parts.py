"""The simulator under a gymnasium environment from plain arguments.

Each part is given as the object itself (:class:`Vehicle`, :class:`ExpertParams` or
:class:`Expert`, :class:`PlannerParams`, :class:`LaserParams`, :class:`RolloutParams`), as a
mapping of fields laid over the default preset, as the name of a preset (conf/GROUP/NAME.yaml),
or — for the vehicle — as the path of a vehicle YAML of your own; the expert's mapping or
preset also fills the expert agent's :class:`ExpertBehaviour`. Presets are read only for
the parts given by name or mapping (one Hydra compose of the ``generate`` config, which holds
the groups and nothing else); parts given as objects need no config files at all. Defaults are
the expert that labels the training data: vehicle ``minirccar``, expert ``default``, planner
``default``, laser and rollout ``default`` (no recovery).

    kwargs = parts_from_config(compose("evaluate", ["expert=building"]))   # Hydra's way
    env = gym.make("neural_rmp/Navigate-v0", map="home_01", **kwargs)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from neural_rmp.agents.behaviour import ExpertBehaviour
from neural_rmp.config import ConfigError, compose
from neural_rmp.rmp.expert import Expert
from neural_rmp.rmp.expert_params import ExpertParams
from neural_rmp.rmp.vehicle import Vehicle
from neural_rmp.rollout import RolloutParams
from neural_rmp.sim.planning.planner import PlannerParams
from neural_rmp.sim.world.sensors import CameraParams, LaserParams

DEFAULT_PRESETS = {"vehicle": "minirccar", "expert": "default", "planner": "default",
                   "laser": "default", "rollout": "default"}
PART_TYPES: dict[str, tuple[type, ...]] = {
    "vehicle": (Vehicle,), "expert": (ExpertParams, Expert), "planner": (PlannerParams,),
    "laser": (LaserParams,), "rollout": (RolloutParams,)}


@dataclass(frozen=True)
class Parts:
    """What a scene is built from: the expert (with its vehicle), the planner's, laser's and
    rollout's parameters, and the expert agent's behaviour."""

    expert: Expert
    planner: PlannerParams
    laser: LaserParams
    rollout: RolloutParams
    behaviour: ExpertBehaviour


def _is_vehicle_file(value: Any) -> bool:
    return isinstance(value, (str, Path)) and str(value).endswith((".yaml", ".yml"))


def _preset_nodes(choices: dict[str, Any]) -> dict[str, Any]:
    """The config nodes of the parts given by preset name or mapping (a mapping lies over its
    group's default preset), from one compose of the ``generate`` config."""
    wanted = {group: value for group, value in choices.items()
              if not isinstance(value, PART_TYPES[group]) and not _is_vehicle_file(value)}
    if not wanted:
        return {}
    names = {g: (v if isinstance(v, str) else DEFAULT_PRESETS[g]) for g, v in wanted.items()}
    cfg = compose("generate", [f"{group}={name}" for group, name in names.items()])
    nodes = {}
    for group, value in wanted.items():
        node = cfg[group]
        if isinstance(value, Mapping):
            unknown = sorted(set(value) - set(node))
            if unknown:
                raise ConfigError(f"{group}: unknown keys {', '.join(map(str, unknown))} (the "
                                  f"keys are those of conf/{group}/{names[group]}.yaml)")
            node = OmegaConf.merge(node, OmegaConf.create(dict(value)))
        nodes[group] = node
    return nodes


def _vehicle(value: Any, node: Any) -> Vehicle:
    if isinstance(value, Vehicle):
        return value
    if _is_vehicle_file(value):
        path = Path(value)
        if not path.is_file():
            raise ConfigError(f"vehicle file {path} does not exist")
        loaded = OmegaConf.load(path)
        if not isinstance(loaded, DictConfig):
            raise ConfigError(f"vehicle file {path} must hold a mapping of vehicle keys")
        return Vehicle.from_config(loaded, str(path))
    return Vehicle.from_config(node)


def _params(cls: type, group: str, value: Any, node: Any) -> Any:
    """``value`` when it is already the dataclass, else the dataclass from its config node."""
    if isinstance(value, cls):
        return value
    if hasattr(cls, "from_config"):
        return cls.from_config(node)
    try:
        return cls(**OmegaConf.to_container(node, resolve=True))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{group}: {exc}") from None


def build_parts(vehicle: Any = None, expert: Any = None, planner: Any = None,
                laser: Any = None, rollout: Any = None,
                behaviour: ExpertBehaviour | None = None) -> Parts:
    """The scene's parts from plain arguments (module docstring); None takes the default.
    ``behaviour`` (the expert agent's escape, brake guard, memory): None reads it from the
    expert's preset or mapping, or takes the defaults (all off) beside an expert object."""
    choices = {"vehicle": vehicle, "expert": expert, "planner": planner, "laser": laser,
               "rollout": rollout}
    for group, value in choices.items():
        if value is not None and not isinstance(value, (str, Path, Mapping, *PART_TYPES[group])):
            kinds = ", ".join(t.__name__ for t in PART_TYPES[group])
            raise ConfigError(f"{group} must be a preset name, a mapping of its keys or a "
                              f"{kinds}; got {type(value).__name__}")
    if isinstance(expert, Expert):
        if vehicle is not None and vehicle is not expert.vehicle:
            raise ConfigError("expert is an Expert, which carries its vehicle: give vehicle "
                              "only with expert as ExpertParams, a mapping or a preset name")
        choices.pop("vehicle")
    nodes = _preset_nodes(choices)
    if isinstance(expert, Expert):
        full = expert
    else:
        car = _vehicle(vehicle, nodes.get("vehicle"))
        params = (expert if isinstance(expert, ExpertParams)
                  else ExpertParams.from_config(nodes["expert"], car.num_points))
        full = Expert(car, params)
    if behaviour is None:
        behaviour = (ExpertBehaviour.from_config(nodes["expert"]) if "expert" in nodes
                     else ExpertBehaviour())
    return Parts(full, _params(PlannerParams, "planner", planner, nodes.get("planner")),
                 _params(LaserParams, "laser", laser, nodes.get("laser")),
                 _params(RolloutParams, "rollout", rollout, nodes.get("rollout")), behaviour)


def parts_from_config(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The environment's keyword arguments ``vehicle``, ``expert``, ``behaviour``, ``planner``,
    ``laser`` and ``rollout`` from a composed config (Hydra's way to fill them)."""
    car = Vehicle.from_config(cfg["vehicle"])
    return {"vehicle": car,
            "expert": ExpertParams.from_config(cfg["expert"], car.num_points),
            "behaviour": ExpertBehaviour.from_config(cfg["expert"]),
            "planner": PlannerParams.from_config(cfg["planner"]),
            "laser": _params(LaserParams, "laser", None, cfg["laser"]),
            "rollout": RolloutParams.from_config(cfg["rollout"])}


def camera_params(camera: CameraParams | Mapping[str, Any] | None) -> CameraParams:
    """The camera from CameraParams, a mapping of its fields, or None (the default)."""
    if isinstance(camera, CameraParams):
        return camera
    fields = {f.name for f in dataclasses.fields(CameraParams)}
    unknown = sorted(set(camera or {}) - fields)
    if unknown:
        raise ConfigError(f"camera: unknown keys {', '.join(unknown)} (the keys are "
                          f"{', '.join(sorted(fields))})")
    try:
        return CameraParams(**dict(camera or {}))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"camera: {exc}") from None
