"""The paper's planner: vehicle model, trajectories, minimum-time optimisation, route search."""

from planner.errors import (
    PlannerError,
    PoseError,
    RouteError,
    SearchLimitError,
    TrajectoryInputError,
    UnreachableGoalError,
    VehicleError,
    WorldError,
)
from planner.geometry.collision import CollisionReport, Footprint, check_trajectory, pose_collisions
from planner.geometry.world import CircleObstacle, PolygonObstacle, World
from planner.memory import avoid_hugepage_stalls
from planner.search.lower_bound import LowerBound, lower_bound
from planner.search.route import RouteResult, RouteSettings, plan_route
from planner.timing.feasibility import FeasibilityReport, check_feasibility
from planner.timing.min_time import MinTimeResult, solve_min_time
from planner.timing.settings import PlannerSettings
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import (
    DynamicsSamples,
    dynamics_from_derivatives,
    evaluate_dynamics,
    traction_energy_j,
)
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle, rbk

avoid_hugepage_stalls()  # before the planner's first large array (planner.memory says why)

__all__ = [
    "GRAVITY_MPS2",
    "CircleObstacle",
    "CollisionReport",
    "DynamicsSamples",
    "FeasibilityReport",
    "Footprint",
    "LowerBound",
    "MinTimeResult",
    "PlannerError",
    "PlannerSettings",
    "PolygonObstacle",
    "PoseError",
    "RouteError",
    "RouteResult",
    "RouteSettings",
    "SearchLimitError",
    "Trajectory",
    "TrajectoryInputError",
    "UnreachableGoalError",
    "Vehicle",
    "VehicleError",
    "World",
    "WorldError",
    "check_feasibility",
    "check_trajectory",
    "dynamics_from_derivatives",
    "evaluate_dynamics",
    "lower_bound",
    "plan_route",
    "pose_collisions",
    "rbk",
    "solve_min_time",
    "traction_energy_j",
]
