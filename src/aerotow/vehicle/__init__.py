"""Vehicle layer: quadrotor parameters, the paper's attitude/thrust model, force -> attitude mapping."""

from aerotow.vehicle.mapping import (
    force_to_attitude,
    force_to_attitude_paper,
    inputs_from_attitude,
    thrust_vector,
)
from aerotow.vehicle.params import QuadrotorParams, load_quadrotor

__all__ = [
    "QuadrotorParams",
    "force_to_attitude",
    "force_to_attitude_paper",
    "inputs_from_attitude",
    "load_quadrotor",
    "thrust_vector",
]
