"""The RMP mathematics of the paper's section III: no simulator, no torch.

Each formula of the paper and the function that computes it (``docs/reference.md`` states
every one as implemented, with its parameters):

=============================================  ================================================
paper (section III)                            function
=============================================  ================================================
Eq. (1)–(2): least-squares combination of        :func:`algebra.combine` (per point:
RMPs under their metrics                         ẍ = (Σ Aᵢ)⁺ Σ Aᵢ fᵢ), :func:`algebra.solve_sym2`
Eq. (3)–(4): pull-back through the task-map      :func:`algebra.pullback`, :func:`algebra.resolve`
Jacobians and the pseudo-inverse solution
Eq. (5): the same with the Ackermann Jacobian    :meth:`expert.Expert.controls_from_rmps`,
J [v̇, ξ̇]ᵀ (velocity term dropped)              :func:`ackermann.point_jacobians`
                                                 (``reference`` and ``exact`` modes),
                                                 :func:`ackermann.velocity_bias` (exact mode)
Goal RMP α (g − x)/(‖g − x‖ + ε) − β ẋ, metric I  :func:`leaves.goal_rmp`
Obstacle RMP f_o and its metric w(d) h hᵀ        :func:`leaves.obstacle_rmp` (the plain formula);
                                                 fast forms in :mod:`obstacle_sums`
Head RMP damping angular oscillation            :func:`leaves.heading_rmp`
Scaled-up front-corner accelerations            ``Vehicle.accel_gain``, applied in
                                                 :meth:`expert.Expert.point_rmps`
Kinematic model (Fig. 3): β = atan(tan ξ / 2),   :func:`ackermann.slip_angle`,
ω = v sin 2β / L, integration                    :func:`ackermann.yaw_rate`,
                                                 :func:`ackermann.integrate`
The whole expert decision for a batch of cars    :meth:`expert.Expert.solve`; one compiled loop per
                                                 car in :mod:`decision` (``expert.backend=fused``)
=============================================  ================================================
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
