"""The gymnasium environments' reward: a weighted sum of named measures of one step.

Each term is a function of a :class:`StepRecord` that returns one value per car. Built in:

- ``progress``: the decrease of the distance to the goal along the planned path this step, m;
- ``step``: 1 every step;
- ``collision``, ``reached``: 1 on the step the episode ends so;
- ``clearance``: the shortest laser range after the step, m (the car's nearness to obstacles);
- ``accel``, ``steer_rate``: the magnitudes of the commanded v̇ (m/s²) and ψ̇ (rad/s).

``reward={"progress": 1.0, "clearance": 0.1}`` weighs built-in terms (the defaults below are
kept for the terms not named); a term of your own is ``{"name": (weight, function)}`` or is
registered once with :func:`register_term`. Each step's info carries every weighted term's
value under ``reward_terms``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from neural_rmp.config import ConfigError
from neural_rmp.rollout import Observation


@dataclass(frozen=True)
class StepRecord:
    """One step of ``B`` cars: path distances to the goal before and after (B,) m, how each
    episode ended ('' while it goes on), the commands (B, 2) [v̇ m/s², ψ̇ rad/s] and what the
    cars sense after the step."""

    distance_before: np.ndarray
    distance_after: np.ndarray
    outcome: np.ndarray
    controls: np.ndarray
    observation: Observation


RewardTerm = Callable[[StepRecord], np.ndarray]

TERMS: dict[str, RewardTerm] = {
    "progress": lambda r: r.distance_before - r.distance_after,
    "step": lambda r: np.ones(len(r.outcome)),
    "collision": lambda r: (r.outcome == "collision").astype(float),
    "reached": lambda r: (r.outcome == "reached").astype(float),
    "clearance": lambda r: np.min(r.observation.ranges, axis=-1),
    "accel": lambda r: np.abs(r.controls[:, 0]),
    "steer_rate": lambda r: np.abs(r.controls[:, 1]),
}
DEFAULT_WEIGHTS = {"progress": 1.0, "step": 0.0, "collision": -10.0, "reached": 10.0}


def register_term(name: str, term: RewardTerm) -> None:
    """Make ``term`` available by ``name`` to every environment made afterwards."""
    if name in TERMS:
        raise ConfigError(f"reward term {name!r} is already registered")
    TERMS[name] = term


class Reward:
    """The weighted sum of reward terms (module docstring)."""

    def __init__(self, spec: Mapping[str, float | tuple[float, RewardTerm]] | None) -> None:
        weights: dict[str, float] = dict(DEFAULT_WEIGHTS)
        self.terms: dict[str, RewardTerm] = {k: TERMS[k] for k in weights}
        for name, value in (spec or {}).items():
            if isinstance(value, tuple):
                weight, term = value
                if not callable(term):
                    raise ConfigError(f"reward term {name!r}: (weight, function) needs a "
                                      f"function, got {type(term).__name__}")
            elif name in TERMS:
                weight, term = value, TERMS[name]
            else:
                raise ConfigError(f"reward term {name!r} is not one of {', '.join(TERMS)}; "
                                  "give (weight, function) or register_term it")
            try:
                weights[name] = float(weight)
            except (TypeError, ValueError):
                raise ConfigError(f"reward term {name!r}: the weight must be a number, got "
                                  f"{weight!r}") from None
            self.terms[name] = term
        self.weights = weights

    def __call__(self, record: StepRecord) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(B,) rewards and each term's (B,) values (terms of weight 0 are not computed)."""
        values = {name: np.asarray(self.terms[name](record), dtype=float)
                  for name, weight in self.weights.items() if weight != 0.0}
        total = np.zeros(len(record.outcome))
        for name, value in values.items():
            total = total + self.weights[name] * value
        return total, values
