"""Minimum-time routes seeded by a lattice path, repaired by inserting the path's own points.

The passing positions of :func:`planner.search.lattice.seed_points` go to
:func:`planner.timing.min_time.solve_min_time` with the start and arrival headings. Where the
spline cuts
a corner into an obstacle, the lattice path's position nearest the first colliding configuration is
inserted (the paper's insertion idea, with the collision-free lattice path as the only candidate)
and the interval times are solved again, a few times at most.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError, UnreachableGoalError
from planner.geometry.collision import check_trajectory
from planner.geometry.dubins import Pose3
from planner.search.lattice import (
    LatticePath,
    LatticePlanner,
    arc_positions,
    insert_nearest,
    seed_points,
)
from planner.search.lower_bound import profile_time
from planner.timing.min_time import MinTimeResult, PlannerSettings, solve_min_time
from planner.vehicle.parameters import Vehicle


@dataclass(frozen=True)
class LatticeRoute:
    """A route through lattice seed points.

    Attributes
    ----------
    status : str
        ``"ok"`` (feasible and collision-free), ``"collides"`` (repairs exhausted) or
        ``"failed"`` (no feasible solve).
    path : LatticePath
        The lattice path.
    points : ndarray, shape (m+1, 2)
        Final passing positions (m).
    min_time : MinTimeResult or None
        The last solve.
    repairs : int
        Points inserted after collisions.
    compute_time_s : float
        Wall time including the lattice search (s).
    message : str
        Why the route is not ``"ok"`` (empty if it is).
    """

    status: str
    path: LatticePath
    points: NDArray[np.float64]
    min_time: MinTimeResult | None
    repairs: int
    compute_time_s: float
    message: str

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def feasible_solve(r: MinTimeResult) -> bool:
    """A solve with a trajectory that passed the dense feasibility check (converged or not)."""
    if r.trajectory is None:
        return False
    if r.ok:
        return True
    return r.feasibility is not None and r.feasibility.feasible and math.isfinite(r.total_time)


def _solve(
    points: NDArray[np.float64],
    vehicle: Vehicle,
    start_heading: float,
    goal_heading: float | None,
    settings: PlannerSettings | None,
) -> MinTimeResult | str:
    try:
        return solve_min_time(
            points,
            vehicle,
            start_heading=start_heading,
            goal_heading=goal_heading,
            settings=settings,
        )
    except (
        np.linalg.LinAlgError,
        FloatingPointError,
        OverflowError,
        RuntimeError,
        PlannerError,
    ) as exc:
        return f"the solver diverged ({type(exc).__name__}: {exc})"


def route_on_lattice(
    planner: LatticePlanner,
    start: Pose3,
    goal: tuple[float, float, float | None],
    *,
    seeds: tuple[tuple[float, float, float], ...] = (
        (2.0, 0.5, 1.0),
        (3.0, 0.5, 1.5),
        (4.0, 0.5, 2.0),
    ),
    radius_factors: tuple[float, ...] = (1.6, 2.0, 1.3),
    good_ratio: float = 1.6,
    max_repairs: int = 4,
    settings: PlannerSettings | None = None,
    vehicle: Vehicle | None = None,
    straight_lead_m: float = 1.0,
    last_time_limit_s: float | None = None,
) -> LatticeRoute:
    """Lattice path, seed points, minimum-time solve and collision repair.

    Lattice paths are searched with each arc radius of ``radius_factors`` in turn (a wide radius
    leaves the spline room within the steering limit; a tight one reaches more poses). Each seed
    (spacing, turn, lead) of ``seeds`` gives passing positions
    (:func:`planner.search.lattice.seed_points`); they are solved and repaired in order until a
    route's
    time is within ``good_ratio`` of the fastest rest-to-rest time along the lattice path's length
    (a spline whose curvature the times cannot bring within the steering limit is otherwise driven
    at creep speed, far slower); the fastest collision-free feasible route is returned.

    Parameters
    ----------
    planner : LatticePlanner
        Planner of the world and vehicle (payload included).
    start : (x, y, theta)
        Start pose (m, m, rad), at rest.
    goal : (x, y, theta or None)
        Goal position (m) and arrival heading (rad) or None.
    radius_factors : tuple of float
        Arc radii of the lattice paths tried, in units of the minimum turning radius.
    seeds : tuple of (spacing_m, max_turn_rad, lead_m)
        Seed-point settings tried in order.
    good_ratio : float
        Stop trying seeds once a route is this close to the straight-line profile time.
    max_repairs : int
        Most insertions after collisions, per seed.
    straight_lead_m : float
        The path leaves the start and meets a given goal heading along a straight of twice this
        (m), with lead points at this and twice this, where those straights are free (see
        :func:`_plan_with_straight_leads`); 0 plans from pose to pose directly.
    last_time_limit_s : float, optional
        Wall-time limit of the lattice search with the last radius factor (the others use the
        planner's): the last, tightest radius is the one most likely to find a way at all.
    settings : PlannerSettings, optional
        Minimum-time solver settings.
    vehicle : Vehicle, optional
        The vehicle of the solves (payload included); default the planner's. Its geometry must
        be the planner's (the payload does not change the footprint).

    Raises
    ------
    PlannerError
        From :meth:`LatticePlanner.plan` (bad poses, enclosed goal, search limit).
    """
    began = time.perf_counter()
    solver_vehicle = planner.vehicle if vehicle is None else vehicle
    best: LatticeRoute | None = None
    last: LatticeRoute | None = None
    error: PlannerError | None = None
    paths: list[tuple[LatticePath, bool, float]] = []
    for i, factor in enumerate(radius_factors):
        limit = last_time_limit_s if i == len(radius_factors) - 1 else None
        try:
            path, leads = _plan_with_straight_leads(
                planner.with_radius_factor(factor, limit), start, goal, straight_lead_m
            )
        except UnreachableGoalError:
            raise
        except PlannerError as exc:
            error = exc
            continue
        paths.append((path, leads, profile_time(path.length_m, solver_vehicle)[0]))
    # Sparse seeds on every path before dense ones: a dense seed's solve costs several times a
    # sparse one's, and a sparse seed on the other path is often already good.
    for spacing, turn, lead in seeds:
        for path, leads, reference in paths:
            points = (
                seed_points(path, spacing, turn, straight_lead_m, leads=2)
                if leads
                else seed_points(path, spacing, turn, lead)
            )
            last = _repaired(
                planner, solver_vehicle, path, points, start, goal, max_repairs, settings, began
            )
            if last.ok and last.min_time is not None:
                if best is None or last.min_time.total_time < _time(best):
                    best = last
                if last.min_time.total_time <= good_ratio * reference:
                    return replace(last, compute_time_s=time.perf_counter() - began)
    out = best if best is not None else last
    if out is None:
        assert error is not None, "radius_factors must not be empty"
        raise error
    return replace(out, compute_time_s=time.perf_counter() - began)


def _plan_with_straight_leads(
    planner: LatticePlanner,
    start: Pose3,
    goal: tuple[float, float, float | None],
    lead_m: float,
) -> tuple[LatticePath, bool]:
    """The lattice path with straight lead-out and lead-in of ``2 lead_m`` (m), if they are free.

    The clamped rest-to-rest spline leaves along its first acceleration, which depends on every
    knot velocity; with the first two passing points on the start heading's line the heading holds
    nearly at any interval times, so the solver need not distort the times (and so the path) to
    meet it; the same at a given goal heading. Returns (path, whether leads were used); without
    free straights or when the lead poses leave no path, the direct pose-to-pose path.
    """
    if lead_m <= 0.0:
        return planner.plan(start, goal), False
    step = planner.settings.check_step_m
    out = _straight(start, 2.0 * lead_m, step)
    into = None
    if goal[2] is not None:
        gth = float(goal[2])
        back = (goal[0] - 2.0 * lead_m * math.cos(gth), goal[1] - 2.0 * lead_m * math.sin(gth), gth)
        into = _straight(back, 2.0 * lead_m, step)
    # Close pairs too (beyond one lead length): next to a fixture, a spline that meets the goal
    # heading only at the stop swings the body into it (warehouse dock-out -> dock-in, 4.4 m).
    gap = math.hypot(goal[0] - start[0], goal[1] - start[1])
    clear = planner.world.clearance_m
    free = gap > 2.0 * lead_m and not planner.collides(out, np.zeros(len(out)), clear).any()
    if into is not None:
        free = free and not planner.collides(into, np.zeros(len(into)), clear).any()
    if not free:
        return planner.plan(start, goal), False
    mid_start = (float(out[-1, 0]), float(out[-1, 1]), float(start[2]))
    mid_goal = goal if into is None else (float(into[0, 0]), float(into[0, 1]), float(into[0, 2]))
    try:
        mid = planner.plan(mid_start, mid_goal)
    except UnreachableGoalError:
        raise
    except PlannerError:
        return planner.plan(start, goal), False
    parts = [out[:-1], mid.poses]
    curv = [np.zeros(len(out) - 1), mid.curvature]
    if into is not None:
        tail = into[1:].copy()
        tail[:, 2] = mid.poses[-1, 2]  # the unwrapped heading the middle path arrives with
        parts.append(tail)
        curv.append(np.zeros(len(tail)))
    poses = np.vstack(parts)
    steps = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    path = LatticePath(
        poses=poses,
        curvature=np.concatenate(curv),
        arc_m=arc,
        expansions=mid.expansions,
        compute_time_s=mid.compute_time_s,
    )
    return path, True


def _straight(pose: Pose3, length_m: float, step_m: float) -> NDArray[np.float64]:
    """Poses (n, 3) from ``pose`` straight ahead over ``length_m``, at most ``step_m`` apart."""
    n = max(2, math.ceil(length_m / step_m) + 1)
    s = np.linspace(0.0, length_m, n)
    c, sn = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + s * c, pose[1] + s * sn, np.full(n, float(pose[2]))])


def _time(r: LatticeRoute) -> float:
    return r.min_time.total_time if r.min_time is not None else math.inf


def _repaired(
    planner: LatticePlanner,
    vehicle: Vehicle,
    path: LatticePath,
    points: NDArray[np.float64],
    start: Pose3,
    goal: tuple[float, float, float | None],
    max_repairs: int,
    settings: PlannerSettings | None,
    began: float,
) -> LatticeRoute:
    gh = None if goal[2] is None else float(goal[2])
    repairs = 0
    while True:
        res = _solve(points, vehicle, float(start[2]), gh, settings)
        if isinstance(res, str) or not feasible_solve(res):
            msg = res if isinstance(res, str) else f"minimum-time solve failed: {res.message}"
            best = None if isinstance(res, str) else res
            return LatticeRoute(
                "failed", path, points, best, repairs, time.perf_counter() - began, msg
            )
        assert res.trajectory is not None
        rep = check_trajectory(planner.world, vehicle, res.trajectory)
        if not rep.collides or rep.first_index is None:
            return LatticeRoute("ok", path, points, res, repairs, time.perf_counter() - began, "")
        x, y = rep.poses[rep.first_index, :2]
        more = repair_points(path, points, (float(x), float(y))) if repairs < max_repairs else None
        if more is None:
            return LatticeRoute(
                "collides",
                path,
                points,
                res,
                repairs,
                time.perf_counter() - began,
                f"the trajectory hits '{rep.first_obstacle}' at t = {rep.first_time:.2f} s",
            )
        points = more
        repairs += 1


def repair_points(
    path: LatticePath, points: NDArray[np.float64], xy: tuple[float, float], min_gap_m: float = 0.3
) -> NDArray[np.float64] | None:
    """``points`` with lattice path positions added where the spline hit an obstacle near ``xy``.

    The path position nearest ``xy`` (:func:`planner.search.lattice.insert_nearest`); when that is
    already a passing position, the path positions halfway along the two intervals next to it
    (the spline then follows the collision-free path more closely there). None when no interval
    there is longer than ``2 min_gap_m`` (m).
    """
    more = insert_nearest(path, points, xy, min_gap_m)
    if more is not None:
        return more
    pos = path.poses[:, :2]
    arcs = arc_positions(path, points)
    hit_arc = float(arc_positions(path, np.array([xy]))[0])
    j = int(np.argmin(np.abs(arcs - hit_arc)))
    halves = [
        0.5 * (arcs[i] + arcs[i + 1])
        for i in (j - 1, j)
        if 0 <= i < len(arcs) - 1 and arcs[i + 1] - arcs[i] > 2.0 * min_gap_m
    ]
    if not halves:
        return None
    added = np.column_stack(
        [np.interp(halves, path.arc_m, pos[:, 0]), np.interp(halves, path.arc_m, pos[:, 1])]
    )
    order = np.argsort(np.concatenate([arcs, halves]), kind="stable")
    return np.asarray(np.vstack([points, added])[order], dtype=float)
