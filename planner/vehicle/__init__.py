"""The vehicle: its parameters and the single-track dynamics evaluated along a trajectory."""

from planner.vehicle.dynamics import (
    DynamicsSamples,
    dynamics_from_derivatives,
    evaluate_dynamics,
    traction_energy_j,
)
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle, rbk

__all__ = [
    "GRAVITY_MPS2",
    "DynamicsSamples",
    "Vehicle",
    "dynamics_from_derivatives",
    "evaluate_dynamics",
    "rbk",
    "traction_energy_j",
]
