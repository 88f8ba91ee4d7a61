"""The expert agent's behaviour: what :class:`~neural_rmp.agents.expert_agent.ExpertAgent` does
around the RMP decision, apart from the decision's own parameters (``rmp.ExpertParams``).

Read from the same ``expert`` config node (``conf/expert/*.yaml``), so configs, checkpoints
and exported models keep one node; one ConfigError names a bad key and its file.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from neural_rmp.config import Checker, group_file

GUARD_PATHS = ("strip", "arc")


@dataclass(frozen=True)
class ExpertBehaviour:
    """memory_time (s): how long ``rear_sensing=memory`` carries the scan's points in the
    world frame; seen_range (m) and seen_margin (m): with ``rear_sensing=seen``, how far out a
    bearing the camera has not swept is taken as blocked, and the margin around the car's
    footprint that counts as seen at the start (``agents.seen_space``);
    escape_after (s of standstill: |speed| < escape_speed m/s, away from the goal; 0: off)
    starts escape_time s of driving toward a point behind the car, away from its waypoint
    (a deadlock's way out);
    brake_guard (m/s² or None): the forward speed capped at what it can shed at this
    deceleration within the free distance ahead (``rmp.brake_guard``) — a wall the map does
    not show (a closed door) stops the car instead of meeting it; brake_guard_path: ``strip``
    (straight ahead) or ``arc`` (the band the car sweeps along the circle its steering
    drives)."""

    memory_time: float = 3.0
    seen_range: float = 4.0
    seen_margin: float = 0.2
    escape_after: float = 0.0
    escape_time: float = 2.0
    escape_speed: float = 0.02
    brake_guard: float | None = None
    brake_guard_path: str = "strip"

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], origin: str | None = None) -> ExpertBehaviour:
        """Validate the behaviour keys of an ``expert`` config node."""
        name = str(cfg.get("name", "?"))
        check = Checker(cfg, "expert", origin or group_file("expert", name))
        return cls(
            memory_time=check.number("memory_time", positive=True),
            seen_range=check.number("seen_range", positive=True),
            seen_margin=check.number("seen_margin", nonnegative=True),
            escape_after=check.number("escape_after", nonnegative=True),
            escape_time=check.number("escape_time", positive=True),
            escape_speed=check.number("escape_speed", positive=True),
            brake_guard=check.optional_number("brake_guard", positive=True),
            brake_guard_path=check.choice("brake_guard_path", GUARD_PATHS),
        )
