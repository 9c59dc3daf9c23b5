"""Moving the passing positions once the interval times are optimal.

The paper keeps the passing positions fixed and minimises the interval times only. A spline
through fixed positions on a lattice path bends where the path bends, and often tighter (it
overshoots the arcs between sparse positions), so the friction circles cap the speed there. Here
one more SQP, warm-started at the optimum of the fixed positions, moves the interior positions
too, each along the normal of the spline there by up to the room the caller measured there (e.g.
in the free corridor of the lattice path), and minimises the same total time under the same
sampled rows. Along the normal only: a move along the path barely changes the spline's shape,
and the QP's cost grows with the square of the variables (one a position, not two). The result
is dense-checked like every other solve; the caller checks the footprint against the obstacles
(the room bounds the positions, not the spline between them).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.geometry.zones import ZoneMap
from planner.timing.guess import base_samples
from planner.timing.knots import BUCKETS, bucket_size, padded_to
from planner.timing.min_time import MinTimeResult, dense_check, solve_min_time
from planner.timing.min_time_model import LOG_TIME_UNIT, build_solver, parameter_vector
from planner.timing.nlp_rows import vehicle_vector
from planner.timing.settings import PlannerSettings, speed_limit
from planner.timing.sqp import MET, violation
from planner.timing.trajectory import Trajectory
from planner.timing.zone_caps import sample_caps
from planner.vehicle.parameters import Vehicle

#: Largest change of a log interval time in the moving solve (a trust region, as in run_sqp).
_LOG_TIME_BOUND = 0.7
#: A moved solution must be faster than the fixed one by at least this share to be kept.
_MIN_GAIN = 1e-4
#: SQP iterations of the moving solve (see :func:`move_points`).
ITERATIONS = 5


def build_move_solvers(
    settings: PlannerSettings, max_intervals: int = 64, iterations: int = ITERATIONS
) -> int:
    """Build the moving solvers of every size bucket up to ``max_intervals`` ahead, with an
    arrival heading (a process's warm-up where routes move their positions: a build takes
    0.1-0.4 s). Returns how many were built or already there."""
    spec = replace(settings.solver_spec(), max_iter=iterations)
    sizes = [m for m in BUCKETS if m <= max_intervals]
    for m in sizes:
        build_solver(m, settings.samples_per_interval, True, spec, move=True)
    return len(sizes)


def move_points(
    result: MinTimeResult,
    vehicle: Vehicle,
    *,
    start_heading: float,
    goal_heading: float | None,
    settings: PlannerSettings,
    room_m: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    fixed_end_m: float = 1.5,
    iterations: int = ITERATIONS,
    zones: ZoneMap | None = None,
) -> MinTimeResult | None:
    """The minimum-time trajectory with the interior passing positions moved, or None.

    Parameters
    ----------
    result : MinTimeResult
        A feasible solve (its trajectory passed the dense check).
    room_m : callable
        Poses (n, 3: x, y, heading of travel) → radius (m, ≥ 0) of the disc each position may
        move within.
    zones : ZoneMap, optional
        Speed zones: the moving solve keeps the samples' zone limits on the unmoved spline (the
        fixed-position solve's rows, :func:`planner.timing.zone_caps.sample_caps`), the polish
        and the dense check keep the zones (a moved spline's footprint may meet a zone its
        samples' limits do not cover: the dense check refuses it).
    fixed_end_m : float
        Positions within this distance of the start or the goal stay put: they are the lead
        positions that make the spline leave and arrive straight along the headings.
    iterations : int
        SQP iterations of the moving solve. Where it ends just outside the sampled rows, the
        fixed-position solve times the moved positions from its last iterate. BFGS starts the
        offsets at :data:`planner.timing.min_time_model.OFFSET_CURVATURE`: from there 5
        iterations save what 10 from the identity did (the paper site's 20 routes, empty:
        270.48 against 270.64 s, 284.84 s unmoved); 4 save slightly less (276.38 against
        275.58 s where only the routes slower than their path's profile move), at about the
        same median compute.

    Returns
    -------
    MinTimeResult or None
        A feasible result faster than ``result``; None when the SQP finds none (the caller keeps
        ``result``).
    """
    began = time.perf_counter()
    traj = result.trajectory
    if traj is None or traj.points.shape[0] < 3:
        return None
    points, durations = padded_to(traj.points, traj.durations, bucket_size(traj.durations.size))
    m = durations.size
    inner = points[1:m]
    near_end = (
        np.minimum(np.hypot(*(inner - points[0]).T), np.hypot(*(inner - points[-1]).T))
        < fixed_end_m
    )
    unmoved = Trajectory.from_points(points, durations)  # (the padded points: their knot times)
    vel = unmoved.evaluate(np.cumsum(durations)[:-1], 1)
    heading = np.arctan2(vel[:, 1], vel[:, 0])
    poses = np.column_stack([inner, heading])
    normals = np.column_stack([-np.sin(heading), np.cos(heading)])  # left of travel
    room = np.where(near_end, 0.0, np.maximum(np.asarray(room_m(poses), dtype=float), 0.0))
    if not np.any(room > 0.0):
        return None
    k = settings.samples_per_interval
    v_lim = speed_limit(vehicle, settings)
    spec = replace(settings.solver_spec(), max_iter=iterations)
    built = build_solver(m, k, goal_heading is not None, spec, move=True)
    samples = base_samples(m, k)
    caps = None
    if zones:
        caps = sample_caps(unmoved, samples, vehicle, zones, v_lim)
    par = parameter_vector(
        points,
        vehicle_vector(vehicle, v_lim),
        start_heading,
        goal_heading,
        settings.creep_speed_mps,
        samples,
        float(np.sum(durations)),
        caps,
        normals=normals,
    )
    lo_t = np.maximum(np.log(settings.min_interval_time_s / durations), -_LOG_TIME_BOUND)
    hi_t = np.minimum(np.log(settings.max_interval_time_s / durations), _LOG_TIME_BOUND)
    # each interior position along its normal, within the disc of radius ``room``
    sol = built.solve(
        x0=np.zeros(m + room.size),
        p=np.concatenate([par, durations]),
        lbx=np.concatenate([lo_t / LOG_TIME_UNIT, -room]),
        ubx=np.concatenate([hi_t / LOG_TIME_UNIT, room]),
        lbg=built.lbg,
        ubg=built.ubg,
    )
    try:
        used = int(built.stats().get("iter_count", 0))
    except RuntimeError:  # CasADi cannot report some failed QPs: that run failed
        return None
    x = np.array(sol["x"]).reshape(-1)
    g = np.array(sol["g"]).reshape(-1)
    if not np.all(np.isfinite(x)):
        return None
    t = durations * np.exp(LOG_TIME_UNIT * np.clip(x[:m], lo_t, hi_t))
    if np.sum(t) >= (1.0 - _MIN_GAIN) * result.total_time:
        return None
    moved = points.copy()
    moved[1:m] += np.clip(x[m:], -room, room)[:, None] * normals
    if violation(g, built) > MET:
        # Out of iterations just outside the sampled rows: the times of the moved positions
        # from there, by the fixed-position solve.
        polished = solve_min_time(
            moved,
            vehicle,
            start_heading=start_heading,
            goal_heading=goal_heading,
            settings=settings,
            initial_durations=t,
            zones=zones,
        )
        if not polished.ok or polished.total_time >= (1.0 - _MIN_GAIN) * result.total_time:
            return None
        return replace(
            polished,
            iterations=result.iterations + used + polished.iterations,
            solve_time_s=result.solve_time_s + time.perf_counter() - began,
            message=polished.message + "; passing positions moved",
        )
    new = Trajectory.from_points(moved, t)
    try:
        report = dense_check(new, vehicle, start_heading, goal_heading, settings, zones)
    except PlannerError:  # refused by the dynamics (e.g. the critical speed): keep the fixed one
        return None
    if not report.feasible:
        return None
    return replace(
        result,
        total_time=float(np.sum(t)),
        durations=t,
        iterations=result.iterations + used,
        solve_time_s=result.solve_time_s + time.perf_counter() - began,
        trajectory=new,
        feasibility=report,
        message=result.message + "; passing positions moved",
    )


def corridor_room(
    body_distance: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    clearance_m: float,
    share: float = 0.5,
    cap_m: float = 0.5,
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """Room (m) of poses: ``share`` of the body's distance to the obstacles beyond the
    clearance (the rest covers the turn of the body that a moved position brings), at most
    ``cap_m``."""

    def room(poses: NDArray[np.float64]) -> NDArray[np.float64]:
        gap = body_distance(poses) - clearance_m
        return np.asarray(np.clip(share * gap, 0.0, cap_m), dtype=float)

    return room
