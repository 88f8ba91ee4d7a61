"""The RMP mathematics of the paper's section III: no simulator, no torch."""

from neural_rmp.rmp.ackermann import CarState, integrate, point_jacobians, slip_angle, yaw_rate
from neural_rmp.rmp.algebra import combine, pullback, resolve
from neural_rmp.rmp.expert import Expert, ExpertOutput, ExpertParams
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
