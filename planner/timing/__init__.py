"""Timing of a path: the cubic spline through passing positions, its minimum-time interval
times (the NLP and its start point) and the dense feasibility check."""

from planner.timing.feasibility import FeasibilityReport, check_feasibility
from planner.timing.min_time import MinTimeResult, solve_min_time
from planner.timing.settings import PlannerSettings
from planner.timing.trajectory import Trajectory

__all__ = [
    "FeasibilityReport",
    "MinTimeResult",
    "PlannerSettings",
    "Trajectory",
    "check_feasibility",
    "solve_min_time",
]
