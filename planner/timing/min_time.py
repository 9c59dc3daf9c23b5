"""Minimum-time trajectory through given passing points (the paper's section 2.2).

:func:`solve_min_time` minimises the total time Σ t_j over the interval times subject to the
paper's constraints (i)–(v) in the forms of docs/model.md, sampled along every interval (see
:mod:`planner.timing.min_time_model` for the formulation), with exact derivatives. Steps:

1. The start: from the given interval times (the route pipeline passes its speed-profile
   guess, whose lead positions already meet the headings) or the default guess (a trapezoidal
   speed profile on the chords), Gauss-Newton steps (minimum norm, in log-times, backtracking)
   zero what heading error is left. If the headings cannot be met: status "infeasible".
2. The SQP (:mod:`planner.timing.screened_sqp`: BFGS, DAQP as QP solver, each QP holding
   the rows near their limits and the rows its step breaks) from there (the guess is a few per cent
   short of the optimum and breaks some sampled rows, which the SQP restores); where that run
   fails or ends outside the rows, again from a feasible start: all times scaled by the
   smallest factor that meets every sampled limit but the creep rows (scaling keeps the path,
   so the headings, and slows everything down). Each run is in log-times, bounded
   to a factor of about 12 per interval and repeated with tighter bounds if it fails, within
   ``settings.iteration_budget`` iterations in all. The problem is padded to a size bucket by
   knots inserted on the spline (:mod:`planner.timing.knots`): one built solver per bucket.
3. The dense check (:func:`planner.timing.feasibility.check_feasibility`); where it fails, knots
   are inserted on the spline at the failing stretches (the trajectory is unchanged) and the
   problem is solved again from the previous optimum, up to ``settings.max_refinements`` times.
   Status "ok" means converged and dense check passed.

DAQP starts each QP afresh: no solve depends on what the process solved before (qpOASES
hot-starts every QP from the previous one inside a built solver).

Assumptions stated here, beyond docs/model.md: the speed is kept below
``critical_speed_fraction`` of the vehicle's critical (oversteer) speed when that is below its
``max_speed_mps``, since the linear model means nothing above it (and the dynamics refuse it).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from planner.errors import PlannerError, TrajectoryInputError
from planner.geometry.zones import ZoneMap
from planner.timing.feasibility import FeasibilityReport, check_feasibility
from planner.timing.guess import base_samples, trapezoid_durations
from planner.timing.knots import (
    BUCKETS,
    bucket_size,
    padded_to,
    split_at_times,
    violation_split_times,
)
from planner.timing.min_time_model import build_solver, parameter_vector
from planner.timing.nlp_rows import vehicle_vector
from planner.timing.settings import PlannerSettings, speed_limit
from planner.timing.sqp import (
    MET,
    STALL,
    STALLED,
    check_deadline,
    first_solve,
    run_sqp,
    scaled_to_feasible,
    violation,
    worst_rows,
)
from planner.timing.trajectory import Trajectory
from planner.timing.zone_caps import sample_caps, slowed_for_zones
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle

STATUSES = ("ok", "infeasible", "failed")


@dataclass(frozen=True, eq=False)
class MinTimeResult:
    """Outcome of :func:`solve_min_time`.

    Attributes
    ----------
    status : str
        "ok" (converged and the dense check passed), "infeasible" (no interval times satisfy the
        sampled constraints, e.g. a start heading the passing points cannot follow) or "failed"
        (the SQP did not converge, or the dense check still failed after the refinements).
    total_time : float
        Σ t_j (s); NaN unless a trajectory was found.
    durations : ndarray, shape (m,)
        Interval times (s) of the last iterate.
    iterations : int
        SQP iterations, summed over the refinements.
    solve_time_s : float
        Wall time of the whole call (s), dense checks included.
    active_constraints : tuple of str
        Limits within ``active_tolerance`` of their bound in the dense check ("steering",
        "speed", "drive", "friction_front", "friction_rear", "axle_load", "critical_speed").
    trajectory : Trajectory or None
        The trajectory of ``durations`` (None if no finite iterate).
    feasibility : FeasibilityReport or None
        The last dense check.
    refinements : int
        How often samples were added.
    message : str
        What happened, in words.
    converged : bool
        Whether the last SQP solve reported convergence.
    """

    status: str
    total_time: float
    durations: NDArray[np.float64]
    iterations: int
    solve_time_s: float
    active_constraints: tuple[str, ...]
    trajectory: Trajectory | None
    feasibility: FeasibilityReport | None
    refinements: int
    message: str
    converged: bool = False

    @property
    def ok(self) -> bool:
        """True iff status is "ok"."""
        return self.status == "ok"


def _check_vehicle(vehicle: Vehicle, settings: PlannerSettings) -> None:
    """Raise if no motion at all is possible for this vehicle."""
    rolling = vehicle.rolling_resistance_coefficient * vehicle.total_mass_kg * GRAVITY_MPS2
    if vehicle.max_drive_force_n <= rolling:
        raise PlannerError(
            f"vehicle '{vehicle.name}': max_drive_force_n {vehicle.max_drive_force_n} N cannot "
            f"overcome the rolling resistance {rolling:.1f} N (μ_r m g) at "
            f"{vehicle.total_mass_kg} kg: it cannot move"
        )
    grip = vehicle.friction_coefficient * vehicle.total_mass_kg * GRAVITY_MPS2
    grip *= vehicle.cg_to_front_axle_m / vehicle.wheelbase_m  # static rear axle load × μ_t
    if grip <= rolling:
        raise PlannerError(
            f"vehicle '{vehicle.name}': the rear-axle grip {grip:.1f} N cannot overcome the "
            f"rolling resistance {rolling:.1f} N: it cannot move"
        )
    if vehicle.critical_speed_mps * settings.critical_speed_fraction <= settings.creep_speed_mps:
        raise PlannerError(
            f"vehicle '{vehicle.name}': its critical (oversteer) speed "
            f"{vehicle.critical_speed_mps:.3f} m/s is below the creep speed "
            f"{settings.creep_speed_mps} m/s, so the single-track model describes no motion: "
            "no speed the route needs is reachable"
        )


def _heading(value: float | None, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise TrajectoryInputError(f"{name}: must be a number (rad), got {value!r}")
    if not math.isfinite(value):
        raise TrajectoryInputError(f"{name}: must be finite, got {value!r}")
    return float(value)


def _validated_points(points: npt.ArrayLike) -> NDArray[np.float64]:
    """Points (m+1, 2), checked by the trajectory's own validation (coincident, NaN, shape)."""
    try:
        p = np.array(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryInputError(f"passing points: not an array of numbers ({exc})") from None
    m = p.shape[0] - 1 if p.ndim == 2 else 1
    Trajectory.from_points(p, np.ones(max(m, 1)))  # raises a TrajectoryInputError naming the point
    return p


def _aligned_single_interval(p: NDArray[np.float64], start: float, goal: float | None) -> str:
    """Why one interval cannot meet the headings ('' if it can): its path is the chord."""
    chord = p[1] - p[0]
    ang = math.atan2(chord[1], chord[0])
    for name, heading in (("start", start), ("goal", goal)):
        if heading is None:
            continue
        err = abs(math.remainder(ang - heading, 2.0 * math.pi))
        if err > 1e-9:
            return (
                f"one interval is a straight line along the chord (direction {ang:.4f} rad); the "
                f"{name} heading {heading:.4f} rad differs by {err:.4f} rad: add a passing point"
            )
    return ""


def solve_min_time(
    points: npt.ArrayLike,
    vehicle: Vehicle,
    *,
    start_heading: float,
    goal_heading: float | None = None,
    settings: PlannerSettings | None = None,
    initial_durations: npt.ArrayLike | None = None,
    deadline: float | None = None,
    zones: ZoneMap | None = None,
) -> MinTimeResult:
    """Minimum-time interval times through ``points`` for ``vehicle``.

    Parameters
    ----------
    points : array_like, shape (m+1, 2)
        Passing positions (m): start first, goal last; consecutive points must differ.
    vehicle : Vehicle
        The vehicle, payload included.
    start_heading : float
        Heading at the start (rad); the vehicle starts moving forward along it.
    goal_heading : float or None
        Arrival heading (rad), or None for a free arrival heading.
    settings : PlannerSettings, optional
        Solver options (defaults if None).
    initial_durations : array_like, shape (m,), optional
        Starting interval times (s); default: a trapezoidal speed profile on the chords.
    deadline : float, optional
        A ``time.perf_counter()`` value: past it, :class:`SearchLimitError` is raised between SQP
        runs and refinements (a wall-time safety net).
    zones : ZoneMap, optional
        Speed zones: every sample's speed limit is the lowest of the zones its footprint meets
        on the trajectory of the current times (:mod:`planner.timing.zone_caps`), computed again
        before every refinement's solve; the dense check tests the exact footprint.

    Returns
    -------
    MinTimeResult

    Raises
    ------
    TrajectoryInputError
        Bad points (shape, NaN, coincident), headings or initial times.
    PlannerError
        A vehicle that cannot move at all (drive or grip below the rolling resistance, critical
        speed below the creep speed).
    """
    started = time.perf_counter()
    cfg = settings if settings is not None else PlannerSettings()
    p = _validated_points(points)
    theta0 = _heading(start_heading, "start_heading")
    assert theta0 is not None
    theta1 = _heading(goal_heading, "goal_heading")
    _check_vehicle(vehicle, cfg)
    m = p.shape[0] - 1
    v_lim = speed_limit(vehicle, cfg)
    if initial_durations is None:
        t0 = trapezoid_durations(p, vehicle, v_lim, cfg.guess_scale)
    else:
        t0 = np.array(initial_durations, dtype=float).reshape(-1)
        if t0.shape != (m,) or not np.all(np.isfinite(t0)) or np.any(t0 <= 0.0):
            raise TrajectoryInputError(
                f"initial_durations: expected {m} positive finite times (s), got {t0.tolist()}"
            )
    t0 = np.clip(t0, cfg.min_interval_time_s, cfg.max_interval_time_s)

    outcome = _Outcome(status="failed", durations=t0, message="")
    if m == 1:
        why = _aligned_single_interval(p, theta0, theta1)
        if why:
            outcome = _Outcome(status="infeasible", durations=t0, message=why)
    if not outcome.message:
        outcome = _solve_and_refine(p, vehicle, theta0, theta1, cfg, t0, v_lim, deadline, zones)
    traj = outcome.trajectory
    return MinTimeResult(
        status=outcome.status,
        total_time=float(np.sum(outcome.durations)) if traj is not None else math.nan,
        durations=np.array(outcome.durations, dtype=float),
        iterations=outcome.iterations,
        solve_time_s=time.perf_counter() - started,
        active_constraints=outcome.active,
        trajectory=traj,
        feasibility=outcome.report,
        refinements=outcome.refinements,
        message=outcome.message,
        converged=outcome.converged,
    )


@dataclass
class _Outcome:
    """What the solve loop found (mutable scratch record, turned into a MinTimeResult)."""

    status: str
    durations: NDArray[np.float64]
    message: str
    iterations: int = 0
    refinements: int = 0
    converged: bool = False
    trajectory: Trajectory | None = None
    report: FeasibilityReport | None = None
    active: tuple[str, ...] = ()
    points: NDArray[np.float64] | None = None


def build_solvers(
    settings: PlannerSettings | None = None, max_intervals: int = 64, has_goal: bool = True
) -> int:
    """Build the solvers of every size bucket up to ``max_intervals`` ahead, for problems with
    an arrival heading (``has_goal``) or without (a process's warm-up: its routes then never
    wait for a build, 0.03-0.3 s each). Returns how many were built or already there."""
    cfg = settings if settings is not None else PlannerSettings()
    spec, k = cfg.solver_spec(), cfg.samples_per_interval
    sizes = [m for m in BUCKETS if m <= max_intervals]
    for m in sizes:
        build_solver(m, k, has_goal, spec)
    return len(sizes)


def _solve_and_refine(
    p: NDArray[np.float64],
    vehicle: Vehicle,
    theta0: float,
    theta1: float | None,
    cfg: PlannerSettings,
    t0: NDArray[np.float64],
    v_lim: float,
    deadline: float | None = None,
    zones: ZoneMap | None = None,
) -> _Outcome:
    """Solve, check densely, refine where the check fails, solve again from the optimum.

    Every problem is padded to a size bucket (:func:`planner.timing.knots.bucket_size`) by knots
    inserted on the spline, and a failed dense check inserts knots at the failing stretches
    (:mod:`planner.timing.knots`): the trajectory stays the same, the next solve starts from the
    last optimum and has more times and samples exactly where it failed. The first solve starts
    from the guess with its headings met; only where that run fails is the guess brought to
    sampled feasibility and solved again (:func:`planner.timing.sqp.first_solve`).
    """
    k = cfg.samples_per_interval
    veh = vehicle_vector(vehicle, v_lim)
    spec = cfg.solver_spec()
    out = _Outcome(status="failed", durations=t0, message="")
    points, durations = p, t0
    for refinement in range(cfg.max_refinements + 1):
        check_deadline(deadline)
        out.refinements = refinement
        points, durations = padded_to(points, durations, bucket_size(points.shape[0] - 1))
        m = points.shape[0] - 1
        built = build_solver(m, k, theta1 is not None, spec)
        samples = base_samples(m, k)
        caps = None
        if zones:  # the samples' zone limits on the trajectory of these times
            now = Trajectory.from_points(points, durations)
            caps = sample_caps(now, samples, vehicle, zones, v_lim)
        par = parameter_vector(
            points, veh, theta0, theta1, cfg.creep_speed_mps, samples, float(np.sum(t0)), caps
        )
        if refinement == 0:
            if caps is not None:  # slowed where the zones need it, not everywhere
                durations = slowed_for_zones(points, durations, samples, caps)
            first = first_solve(built, par, durations, cfg, caps is not None, deadline)
            if isinstance(first, str):
                out.status, out.message = "infeasible", first
                return out
            t, g, success, status, iters = first
        else:  # from the last optimum: only the refined stretches break the sampled rows
            t, g, success, status, iters = run_sqp(built, par, durations, cfg, deadline)
        if refinement > 0 and violation(g, built) > MET:
            # The SQP could not restore the refined rows from there: start slowed down instead.
            start, why = scaled_to_feasible(built, par, durations, cfg)
            if why:
                out.status, out.message = "infeasible", why
                return out
            t, g, success, status, more = run_sqp(built, par, start, cfg, deadline)
            iters += more
        out.iterations += iters
        out.converged = success
        if not np.all(np.isfinite(t)):
            out.message = f"the SQP diverged ({status})"
            return out
        out.durations = durations = t
        out.points = points
        if violation(g, built) > MET:
            out.message = (
                f"the SQP ended outside the sampled constraints ({status}); most violated: "
                f"{', '.join(worst_rows(g, built))}"
            )
            out.trajectory = out.report = None
            return out
        traj = Trajectory.from_points(points, t)
        fast = _over_speed(traj, vehicle)
        if fast.size:  # the dense check would refuse (critical speed): refine at the peaks
            out.trajectory = traj
            out.message = "the optimum exceeds the critical speed between samples"
            points, durations = split_at_times(traj, fast, 2.0 * cfg.min_interval_time_s)
            continue
        try:
            report = dense_check(traj, vehicle, theta0, theta1, cfg, zones)
        except PlannerError as exc:  # e.g. the iterate reaches the critical speed between samples
            out.trajectory = traj
            out.message = f"the dense check rejects the optimum: {exc}"
            return out
        out.trajectory, out.report = traj, report
        if report.feasible:
            out.active = _active(report, traj, vehicle, v_lim, cfg)
            if out.converged:
                out.status = "ok"
                out.message = "converged; the dense check passed"
                if status == STALLED:
                    out.message = (
                        "converged to the acceptable level (a feasible SQP run changed the total "
                        f"time by under {100 * STALL:g} %); the dense check passed"
                    )
            else:
                out.message = (
                    f"the SQP stopped before converging ({status}); "
                    "the last iterate passes the dense check"
                )
            return out
        split = violation_split_times(traj, report.violation_times)
        points, durations = split_at_times(traj, split, 2.0 * cfg.min_interval_time_s)
    failing = out.report.violated() if out.report is not None else ["critical_speed"]
    out.message = (
        f"the dense check still fails after {cfg.max_refinements} refinements: {', '.join(failing)}"
    )
    return out


def dense_check(
    traj: Trajectory,
    vehicle: Vehicle,
    start_heading: float,
    goal_heading: float | None,
    cfg: PlannerSettings,
    zones: ZoneMap | None = None,
) -> FeasibilityReport:
    """The dense feasibility check of a solve's trajectory with the settings' spacing, creep
    speed and tolerances, and the speed zones (raises :class:`PlannerError` where the dynamics
    refuse it, e.g. at the critical speed between samples)."""
    return check_feasibility(
        traj,
        vehicle,
        start_heading=start_heading,
        goal_heading=goal_heading,
        spacing_m=cfg.spacing_m,
        creep_speed_mps=cfg.creep_speed_mps,
        tolerance=cfg.feasibility_tolerance,
        heading_tolerance_rad=cfg.heading_tolerance_rad,
        zones=zones,
    )


def _active(
    report: FeasibilityReport,
    traj: Trajectory,
    vehicle: Vehicle,
    v_lim: float,
    cfg: PlannerSettings,
) -> tuple[str, ...]:
    """Limits whose worst use in the dense check is within ``active_tolerance`` of 1."""
    names = [
        name
        for name, value in report.worst.items()
        if name not in ("start_heading", "goal_heading") and value >= 1.0 - cfg.active_tolerance
    ]
    if v_lim < vehicle.max_speed_mps:
        top = float(np.max(traj.max_interval_speeds()))
        if top >= (1.0 - cfg.active_tolerance) * v_lim:
            names.append("critical_speed")
    return tuple(names)


def _over_speed(traj: Trajectory, vehicle: Vehicle, per_interval: int = 200) -> NDArray[np.float64]:
    """Times (s) of each interval's speed peak where it reaches the critical speed (else empty)."""
    if vehicle.critical_speed_mps > 1.25 * vehicle.max_speed_mps:
        return np.zeros(0)  # out of reach: the sampled speed limit holds far closer than that
    top = traj.max_interval_speeds()
    over = np.flatnonzero(top >= vehicle.critical_speed_mps)
    times = []
    for j in over:
        tt = traj.knot_times[j] + traj.durations[j] * np.linspace(0.0, 1.0, per_interval)
        times.append(tt[int(np.argmax(np.hypot(*traj.evaluate(tt, 1).T)))])
    return np.array(times)


def _speed_report(times: NDArray[np.float64]) -> FeasibilityReport:
    """A failing report whose violations are at ``times`` (for the refinement)."""
    return FeasibilityReport(
        feasible=False,
        worst={"critical_speed": math.inf},
        worst_time={"critical_speed": float(times[0])},
        violation_times=np.sort(times),
        n_samples=int(times.size),
        tolerance=0.0,
        heading_tolerance_rad=0.0,
    )
