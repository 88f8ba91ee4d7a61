"""The RMP mathematics of the paper's section III: no simulator, no torch.

Each formula of the paper, the plain function that states it (``docs/reference.md`` gives every
one as implemented, with its parameters), and the code that runs it by default. The expert's
default backend is ``fused``: its decision is one compiled loop per car (:mod:`decision`), built
from blocks that tests hold to the plain functions; ``expert.backend=numpy`` runs the plain
array forms instead (``numba``: the same with the obstacle sums compiled), with equal results to
rounding. An expert with extra leaf RMPs runs the ``numba`` form.

Formula (paper, section III) — plain function — what runs by default (fused):

- Eq. (1)–(2), least-squares combination of RMPs under their metrics — :func:`algebra.combine`,
  :func:`algebra.solve_sym2` — ``decision._solve_sym2`` per point.
- Eq. (3)–(4), pull-back through the task-map Jacobians and the pseudo-inverse solution —
  :func:`algebra.pullback`, :func:`algebra.resolve` — ``decision._pullback_terms``,
  ``decision._solve_sym2``.
- Eq. (5), the Ackermann Jacobian J [v̇, ξ̇]ᵀ (``reference`` and ``exact`` modes) —
  :func:`ackermann.point_jacobians`, :func:`ackermann.velocity_bias` (exact mode) —
  ``decision._jacobian_coefficients``, ``decision._velocity_bias``.
- Goal RMP α (g − x)/(‖g − x‖ + ε) − β ẋ, metric I — :func:`leaves.goal_rmp` —
  ``decision._goal_force``.
- Obstacle RMP f_o and its metric w(d) h hᵀ — :func:`leaves.obstacle_rmp` —
  ``decision._obstacle_forms`` (through :mod:`obstacle_sums`).
- Head RMP damping angular oscillation — :func:`leaves.heading_rmp` —
  ``decision._heading_force``.
- Scaled-up front-corner accelerations — ``Vehicle.accel_gain`` in
  :meth:`expert.Expert.point_rmps` — ``decision._decide_car``.
- Kinematic model (Fig. 3): β = atan(tan ξ / 2), ω = v sin 2β / L, integration —
  :func:`ackermann.slip_angle`, :func:`ackermann.yaw_rate`, :func:`ackermann.integrate` — the
  same functions (the rollout integrates with them).
- The whole expert decision for a batch of cars — :meth:`expert.Expert.solve` —
  ``decision.decide``.
"""

from neural_rmp.rmp.ackermann import CarState, integrate, point_jacobians, slip_angle, yaw_rate
from neural_rmp.rmp.algebra import combine, pullback, resolve
from neural_rmp.rmp.expert import Expert, ExpertOutput
from neural_rmp.rmp.expert_params import ExpertParams
from neural_rmp.rmp.vehicle import Vehicle

__all__ = [
    "CarState",
    "Expert",
    "ExpertOutput",
    "ExpertParams",
    "Vehicle",
    "combine",
    "integrate",
    "point_jacobians",
    "pullback",
    "resolve",
    "slip_angle",
    "yaw_rate",
]
