"""Settings of the minimum-time solve (:func:`planner.timing.min_time.solve_min_time`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.errors import PlannerError
from planner.timing.min_time_model import SolverSpec
from planner.vehicle.parameters import Vehicle


@dataclass(frozen=True)
class PlannerSettings:
    """Options of :func:`solve_min_time`.

    Attributes
    ----------
    samples_per_interval : int
        Constraint samples per interval (≥ 10; where the dense check fails, knots are inserted
        on the spline, so the failing stretch gets more intervals and samples).
    creep_speed_mps : float
        Below this speed (m/s) only the start-up and the stop may be; the lateral limits
        hold everywhere between (docs/model.md).
    feasibility_tolerance : float
        The dense check must pass with uses ≤ 1 + this (the contract's check uses 0.01).
    spacing_m : float
        Travel between samples of the dense check (m).
    heading_tolerance_rad : float
        Accepted error of the start and goal headings in the dense check (rad).
    max_refinements : int
        How often knots may be inserted where the dense check fails and the problem solved again
        from the last optimum.
    max_iterations : int
        SQP iterations per SQP run.
    iteration_budget : int
        SQP iterations of one solve over its restarts: once used, the best feasible iterate so
        far is the solve's result (the dense check still decides).
    solver_tolerance : float
        Primal tolerance of the SQP (constraints scaled by their limits: 1e-6 of a limit, far
        inside the dense check's tolerance, which decides). A run also ends when its step in
        log-times falls below it (a stall at the optimum, where BFGS steps stop improving the
        merit function: without this, two thirds of the iterations were failed line searches
        at the optimum).
    dual_tolerance : float
        Dual (optimality) tolerance of the SQP; the objective is the total time over the starting
        total and the variables are log interval times, so 1e-4 leaves well under 0.1 % on the
        table.
    hessian : str
        "exact" (convexified) or "limited-memory" (BFGS).
    min_interval_time_s, max_interval_time_s : float
        Bounds of every interval time (s).
    guess_scale : float
        The default initial guess is the trapezoidal-profile time times this.
    critical_speed_fraction : float
        Share of the critical (oversteer) speed the speed is kept below.
    active_tolerance : float
        A limit whose worst use is within this share of 1 is reported as active.
    """

    samples_per_interval: int = 12
    creep_speed_mps: float = 0.2
    feasibility_tolerance: float = 0.005
    spacing_m: float = 0.01
    heading_tolerance_rad: float = 1e-3
    max_refinements: int = 4
    max_iterations: int = 60
    iteration_budget: int = 120
    solver_tolerance: float = 1e-6
    dual_tolerance: float = 1e-4
    hessian: str = "limited-memory"
    min_interval_time_s: float = 0.05
    max_interval_time_s: float = 3600.0
    guess_scale: float = 1.3
    critical_speed_fraction: float = 0.95
    active_tolerance: float = 0.01

    def __post_init__(self) -> None:
        if not isinstance(self.samples_per_interval, int) or self.samples_per_interval < 10:
            raise PlannerError(
                f"samples_per_interval: must be an integer ≥ 10, got {self.samples_per_interval!r}"
            )
        for name in ("max_refinements", "max_iterations", "iteration_budget"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < (0 if name == "max_refinements" else 1):
                raise PlannerError(f"{name}: must be a non-negative integer, got {value!r}")
        positive = (
            "creep_speed_mps",
            "spacing_m",
            "heading_tolerance_rad",
            "solver_tolerance",
            "dual_tolerance",
            "min_interval_time_s",
            "max_interval_time_s",
            "guess_scale",
            "critical_speed_fraction",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise PlannerError(f"{name}: must be a positive number, got {value!r}")
        for name in ("feasibility_tolerance", "active_tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise PlannerError(f"{name}: must be a non-negative number, got {value!r}")
        if self.hessian not in ("exact", "limited-memory"):
            raise PlannerError(
                f"hessian: must be 'exact' or 'limited-memory', got {self.hessian!r}"
            )
        if self.min_interval_time_s >= self.max_interval_time_s:
            raise PlannerError("min_interval_time_s must be below max_interval_time_s")
        if self.critical_speed_fraction > 1.0:
            raise PlannerError("critical_speed_fraction: must be at most 1")

    def solver_spec(self) -> SolverSpec:
        """The hashable SQP options (cache key of the built solver)."""
        return SolverSpec(
            max_iter=self.max_iterations,
            tol_pr=self.solver_tolerance,
            tol_du=self.dual_tolerance,
            min_step_size=self.solver_tolerance,
            hessian=self.hessian,
        )


def speed_limit(vehicle: Vehicle, settings: PlannerSettings) -> float:
    """The speed the planner keeps below (m/s): v_max, or less near the critical speed."""
    return min(vehicle.max_speed_mps, settings.critical_speed_fraction * vehicle.critical_speed_mps)
