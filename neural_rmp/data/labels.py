"""Labels computed by the expert at load time (docs/reference.md, "Data, labels, networks and
training"), vectorised over a batch.

From the stored scan, the expert's extra obstacle points, the (augmented) odometry and the
(augmented) waypoint, the expert decides once per batch; each requested head
(:mod:`neural_rmp.heads`) makes its label from that decision, keyed by the head's name. Every
batch carries the labels of :data:`neural_rmp.heads.ALWAYS_LABELLED` (inspection and pictures
read them) and those of the heads asked for (the one a network trains).

Frames a planned turn-round manoeuvre drove (``planned``, ``data.turn_round``) are labelled
with the command that drove, u*: the decision's controls are u*, and its per-point RMPs are
the accelerations u* gives each point with unit metrics (a_i = J_i u* (+ the velocity terms
in ``exact`` mode), M_i = I), which the pull-back solve turns back into u* wherever the car
moves (at rest the steering rate does not move any point, and the solve gives 0 for it).
"""

from __future__ import annotations

import numpy as np

from neural_rmp import heads
from neural_rmp.geometry2d import beam_end_points
from neural_rmp.rmp.ackermann import point_jacobians, velocity_bias
from neural_rmp.rmp.expert import Expert, ExpertOutput


def planned_decision(expert: Expert, decision: ExpertOutput, batch: dict[str, np.ndarray]
                     ) -> ExpertOutput:
    """``decision`` with the frames flagged ``planned`` (B,) relabelled by their stored command
    u* = ``controls`` (B, 2) [v̇ m/s², ψ̇ rad/s]: controls u*, per-point accelerations J_i u*
    (plus the velocity terms under ``expert.jacobian=exact``), robot frame m/s², unit metrics."""
    planned = np.asarray(batch["planned"], dtype=bool)
    u = np.asarray(batch["controls"], dtype=float)[planned]
    v = expert.vehicle
    lv = np.asarray(batch["local_velocity"], dtype=float)[planned]
    jac = point_jacobians(v.points, lv[:, 0], np.asarray(batch["steering"])[planned],
                          v.wheelbase, expert.params.jacobian)
    accel_planned = np.einsum("bpij,bj->bpi", jac, u)
    if expert.params.jacobian == "exact":
        accel_planned += velocity_bias(v.points, lv, np.asarray(batch["yaw_rate"])[planned])
    accel, metric = decision.accel.copy(), decision.metric.copy()
    controls, raw = decision.controls.copy(), decision.controls_unclipped.copy()
    accel[planned] = accel_planned
    metric[planned] = np.eye(2)
    controls[planned] = u
    raw[planned] = u
    return ExpertOutput(accel, metric, controls, raw)


class Labeller:
    """The expert applied to stored frames. ``angles`` (beams,) rad and ``mount`` (x, y) m are
    the laser geometry the scans were taken with; ``extra``: heads labelled beyond
    :data:`~neural_rmp.heads.ALWAYS_LABELLED`; ``rear_beams``: how many of the stored extra
    obstacle points are the expert's rear beams (a head with rear beams needs them)."""

    def __init__(self, expert: Expert, angles: np.ndarray, mount: np.ndarray,
                 extra: tuple[str, ...] = (), rear_beams: int = 0) -> None:
        self.expert = expert
        self.heads = tuple(dict.fromkeys((*heads.ALWAYS_LABELLED, *extra)))
        self.specs = [heads.get(name) for name in self.heads]
        self.rear_beams = int(rear_beams)
        needing = [s.name for s in self.specs if s.rear_beams]
        if needing and not self.rear_beams:
            raise ValueError(f"the {needing[0]} label needs the expert's rear beams "
                             "(rear_beams > 0)")
        self.angles = np.asarray(angles, dtype=float)
        self.mount = np.asarray(mount, dtype=float)
        self._cos, self._sin = np.cos(self.angles), np.sin(self.angles)
        self.scan_in_view = expert.params.scan_in_view(self.angles)  # None: every beam

    def obstacles(self, batch: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray | None]:
        """The expert's obstacle points (B, M, 2) and validity mask (None when all valid)."""
        points = beam_end_points(batch["scan"], self._cos, self._sin, self.mount)
        if "extra_obstacles" not in batch:  # the scan alone (rear_sensing=none)
            return points, None
        extra, valid = batch["extra_obstacles"], batch["extra_valid"]
        if extra.shape[1] == 0:
            return points, None
        points = np.concatenate((points, extra), axis=1)
        if valid.all() and self.scan_in_view is None:
            return points, None
        scan_valid = np.broadcast_to(True if self.scan_in_view is None else self.scan_in_view,
                                     batch["scan"].shape)
        return points, np.concatenate((scan_valid, valid), axis=1)

    def __call__(self, batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        obstacles, mask = self.obstacles(batch)
        decision = self.expert.solve(batch["steering"], batch["yaw_rate"],
                                     batch["local_velocity"], obstacles, batch["waypoint"], mask)
        if "planned" in batch and np.any(batch["planned"]):
            decision = planned_decision(self.expert, decision, batch)
        inputs = heads.LabelInputs(batch, decision, self.expert, obstacles, mask, self.mount,
                                   self.rear_beams)
        return {spec.name: spec.make_label(inputs) for spec in self.specs}
