"""What a head is: :class:`HeadSpec`, one object per head.

A head names what the network predicts for each frame, how that label is made from the
expert's decision on the stored frame, how a prediction (in label units) becomes the command
[v̇ m/s², ψ̇ rad/s], which loss components it logs (with their weights), which picture shows
it and how its fit is summarised. Everything else in the package reads these fields and never
branches on a head's name. numpy only: the car's runtime imports it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

METRIC_MODES = ("raw", "psd")  # per-point RMP heads' predicted metrics: as they are | PSD-projected
# how viz draws a label: per-point RMPs (P, 5), ranges over bearings (beams,), a bar per component
FIGURES = ("point_rmps", "ranges", "bars")


@dataclass(frozen=True)
class Component:
    """A loss component: entries ``start:stop`` of the label's last axis, weighted by
    ``weight`` in the loss (1: the paper's plain sum of squared errors)."""

    name: str
    start: int
    stop: int | None
    weight: float = 1.0

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)


@dataclass(frozen=True)
class LabelInputs:
    """What a head's label is made from, for a batch of B stored frames.

    ``batch``: the frame arrays (``scan`` (B, beams) m, ``steering``, ``yaw_rate``,
    ``local_velocity``, ``waypoint``, robot frame; ``extra_obstacles`` (B, K, 2) m when the
    recording expert had points beyond the scan); ``decision``: the expert's output on them
    (``accel`` (B, P, 2), ``metric`` (B, P, 2, 2), ``controls`` (B, 2)); ``expert``: that expert;
    ``obstacles`` (B, M, 2) m and ``mask`` (B, M) or None: the points it decided from;
    ``mount`` (x, y) m: the laser's; ``rear_beams``: how many of the extra points are the rear
    beams cast into the laser's blind sector (0: none labelled)."""

    batch: Mapping[str, np.ndarray]
    decision: Any
    expert: Any
    obstacles: np.ndarray
    mask: np.ndarray | None
    mount: np.ndarray
    rear_beams: int = 0


@dataclass(frozen=True)
class CommandInputs:
    """What a prediction is solved with, for B cars: ``expert`` (its vehicle, solve and extra
    RMPs), odometry (``steering`` (B,) rad, ``yaw_rate`` (B,) rad/s, ``local_velocity`` (B, 2)
    m/s), ``waypoint`` (B, 2) m (robot frame), ``laser`` = (cos, sin of the head's bearings,
    mount (x, y) m), ``metric``: ``raw`` (predicted metrics as they are) | ``psd`` (each
    projected onto the positive semi-definite cone first; heads with per-point RMPs).
    ``obstacles`` (B, M, 2) m (robot frame) with ``obstacle_mask`` (B, M) or None, and
    ``obstacle_weight`` w > 0: the points the car senses, whose obstacle RMPs (the expert's,
    scaled by w) a per-point RMP head's prediction is combined with before the solve (w = 0:
    the prediction alone, the paper's protocol)."""

    expert: Any
    steering: np.ndarray
    yaw_rate: np.ndarray
    local_velocity: np.ndarray
    waypoint: np.ndarray
    laser: tuple[np.ndarray, np.ndarray, np.ndarray]
    metric: str = "raw"
    obstacles: np.ndarray | None = None
    obstacle_mask: np.ndarray | None = None
    obstacle_weight: float = 0.0


@dataclass(frozen=True)
class HeadSpec:
    """One head. ``name``: its registry key, its label's key in a batch and what configs call
    it (``model.net.head``); ``agent``: the ``evaluate.py agent=`` that drives it (several
    heads may share one, e.g. the structured rmp head drives as ``agent=rmp``).

    ``label_shape(points, beams)`` and ``branch_sizes(points, beams)``: the label's shape per
    frame and the sizes of the network's two output branches (their concatenation, reshaped,
    is the label); ``point_rmps``: the label is per-point RMPs (P, 5) = (ẍ, ÿ, m11, m12, m22),
    so the metric parametrisations (raw, cholesky, log) and ``metric=psd`` apply;
    ``uses_laser``: the command is solved from ranges over the laser's bearings (the laser the
    network was trained with must be the one it drives with); ``rear_beams``: the label goes
    on past the laser's beams with the expert's rear beams (its bearings continue through the
    blind sector). ``make_label(LabelInputs) → (B, *label_shape)``; ``command(CommandInputs,
    predicted (B, *label_shape)) → (B, 2)``; ``components``: the loss components;
    ``figure``: one of :data:`FIGURES`; ``fit_names``: names of the label's last-axis entries
    for the R² report (None: one value over every entry, named after the head);
    ``combines_obstacles``: ``command`` combines the sensed obstacles' RMPs of
    :class:`CommandInputs` (``obstacle_weight``) with the prediction."""

    name: str
    agent: str
    label_shape: Callable[[int, int], tuple[int, ...]]
    branch_sizes: Callable[[int, int], tuple[int, int]]
    make_label: Callable[[LabelInputs], np.ndarray]
    command: Callable[[CommandInputs, np.ndarray], np.ndarray]
    components: tuple[Component, ...]
    figure: str
    fit_names: tuple[str, ...] | None = None
    point_rmps: bool = False
    uses_laser: bool = False
    rear_beams: bool = False
    combines_obstacles: bool = False
    description: str = ""

    def __post_init__(self) -> None:
        if self.figure not in FIGURES:
            raise ValueError(f"head {self.name}: figure must be one of {', '.join(FIGURES)}; "
                             f"got {self.figure!r}")
        if not self.components:
            raise ValueError(f"head {self.name}: no loss component")

    def component_weights(self, width: int) -> np.ndarray:
        """(width,) loss weight of each entry of the label's last axis (0 where no component
        covers it)."""
        weights = np.zeros(width)
        for c in self.components:
            weights[c.slice] = c.weight
        return weights

    def fit_summary(self, r2: np.ndarray, laser_beams: int) -> dict[str, float]:
        """R² per named entry (the mean over points), or over every entry; a head with rear
        beams also gives its laser's beams (``laser``) and the rear ones (``rear``) apart."""
        with np.errstate(all="ignore"):
            if self.fit_names is not None:
                per = np.asarray(r2).reshape(-1, len(self.fit_names))
                return {n: float(np.nanmean(per[:, k])) for k, n in enumerate(self.fit_names)}
            flat = np.asarray(r2).reshape(-1)
            out = {self.name: float(np.nanmean(flat))}
            if self.rear_beams:
                out.update(laser=float(np.nanmean(flat[:laser_beams])),
                           rear=float(np.nanmean(flat[laser_beams:])))
            return out
