"""Collision-free minimum-time routes: the paper's insertion search, and a roadmap-seeded variant.

``method="seed"`` is the paper's section 3: the minimum-time trajectory of one interval first; on
the first colliding configuration, the configuration before it gives four adjacent positions
(``± step`` in x and in y) that are far enough from every obstacle; each makes an offspring with
that position inserted into the colliding interval; the offspring go into a best-first queue
ordered by total time; the fastest is taken out and checked, until one is collision-free.

``method="graph"`` starts from the shortest path of a visibility roadmap (obstacles grown by the
half-width, the clearance and a margin), with lead-out and lead-in points along the start and goal
headings and extra points on long legs; repairs a collision with the same insertion search; then
buys time: drops passing positions that are not needed and splits long intervals where one cubic
limits the speed, keeping a change only if the route stays feasible, collision-free and faster.

Both are bounded by an expansion limit and a wall-time limit; reaching one gives a result with
status ``"limit"`` (:meth:`RouteResult.require` raises :class:`SearchLimitError`). A start or goal
whose footprint is not free raises :class:`PoseError`; a goal the start cannot reach raises
:class:`UnreachableGoalError` before any search.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Point

from planner.errors import (
    PlannerError,
    PoseError,
    SearchLimitError,
    UnreachableGoalError,
)
from planner.geometry.collision import pose_obstacles
from planner.geometry.world import World
from planner.search.insertion import Search, usable
from planner.search.lattice import LatticePath, LatticePlanner, NoLatticePathError
from planner.search.lattice_route import prepare_goals as prepare_lattice_goals
from planner.search.pipeline import PipelineSettings, route_through_lattice
from planner.search.roadmap_seed import (
    add_leads,
    dedupe,
    graph_points,
    lead_points,
    turning_radius_m,
)
from planner.timing.feasibility import FeasibilityReport, check_feasibility
from planner.timing.min_time import (
    MinTimeResult,
    PlannerSettings,
)
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import Vehicle

Pose = tuple[float, float, float | None]
Method = Literal["graph", "seed"]


@dataclass(frozen=True)
class RouteSettings:
    """Settings of :func:`plan_route`.

    Attributes
    ----------
    step_m : float
        Offset of the adjacent positions from the configuration before the collision (m).
    max_expansions : int
        Most trajectories taken out of the queue and checked (each a dense collision check).
    time_limit_s : float
        Wall-time limit of one search (s).
    lattice_expansions : int
        Expansion budget of each lattice search of the graph method (it decides the outcome;
        ``time_limit_s`` is only a safety net).
    spacing_m : float
        Sample spacing of the dense collision and feasibility checks (m of travel).
    roadmap_margin_m : float
        Extra growth of the obstacles for the graph method's roadmap, beyond half-width and
        clearance (m); room for the cubic to cut corners.
    lead_m : float
        Length of the lead-out (lead-in) leg along the start (goal) heading (m).
    max_leg_m : float
        Legs of the roadmap path longer than this get intermediate passing positions (m).
    grid_m : float
        Spacing of the free grid points added to the graph method's roadmap (m; 0: corners only).
    shape_corners : bool
        Add arc tangent points around every bend of the roadmap path.
    min_spacing_m : float
        Passing positions of the graph method closer than this are merged (m).
    refine : bool
        Run the graph method's time-buying refinement.
    split_length_m : float
        Refinement tries to split intervals longer than this (m).
    move_points : bool
        Once the times of a lattice route are optimal, move its passing positions within the
        free corridor and solve again (:mod:`planner.timing.move_points`) where the route is
        slower than ``move_above_profile`` of the forward-backward profile along its lattice
        path.
    move_above_profile : float
        The share of that profile's time above which a route's positions are moved (0: every
        route's).
    planner : PlannerSettings
        Settings of every minimum-time solve.
    """

    step_m: float = 2.0
    max_expansions: int = 200
    time_limit_s: float = 20.0
    lattice_expansions: int = 20000
    spacing_m: float = 0.01
    roadmap_margin_m: float = 0.3
    lead_m: float = 2.0
    max_leg_m: float = 12.0
    grid_m: float = 3.0
    shape_corners: bool = False
    min_spacing_m: float = 1.5
    refine: bool = True
    split_length_m: float = 10.0
    move_points: bool = True
    move_above_profile: float = 1.0
    planner: PlannerSettings = field(default_factory=PlannerSettings)


@dataclass(frozen=True)
class RouteResult:
    """Outcome of :func:`plan_route`.

    Attributes
    ----------
    status : str
        ``"ok"`` (feasible and collision-free), ``"limit"`` (search limit reached) or
        ``"failed"`` (no feasible minimum-time trajectory).
    trajectory : Trajectory | None
        The route (None unless ok).
    min_time : MinTimeResult | None
        The minimum-time solve of the returned passing positions.
    compute_time_s : float
        Wall time of the whole planning (s).
    expansions : int
        Trajectories taken out of the search queue and checked for collisions.
    solves : int
        Minimum-time problems solved.
    method : str
    message : str
    feasibility : FeasibilityReport | None
        Dense feasibility check of the returned route.
    seed_path : LatticePath | None
        The lattice path the route was timed along (graph method), for comparisons such as
        the path-velocity baseline; None for routes of the roadmap or of the paper's search.
    """

    status: str
    trajectory: Trajectory | None
    min_time: MinTimeResult | None
    compute_time_s: float
    expansions: int
    solves: int
    method: str
    message: str = ""
    feasibility: FeasibilityReport | None = None
    seed_path: LatticePath | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok" and self.trajectory is not None

    @property
    def total_time(self) -> float:
        """Route time (s); nan unless ok."""
        return self.trajectory.total_time if self.trajectory is not None else math.nan

    def require(self) -> Trajectory:
        """The trajectory, or :class:`SearchLimitError` with the message."""
        if not self.ok or self.trajectory is None:
            raise SearchLimitError(self.message or f"no route ({self.status})")
        return self.trajectory


@lru_cache(maxsize=16)
def _own_lattice_planner(world: World, geometry: Vehicle) -> LatticePlanner:
    return LatticePlanner(world, geometry)


@lru_cache(maxsize=2)
def lattice_planner_for(
    world: World, geometry: Vehicle, base: World | None = None
) -> LatticePlanner:
    """Lattice planner of ``world`` for a vehicle's geometry (cached: its grids cost ~0.1 s).

    ``geometry`` should be the empty vehicle (payload 0), so every payload shares one planner.
    With ``base`` (a world with the same floor and a subset of the obstacles, e.g. a layout
    without its station keep-outs), the planner is derived from the base's
    (:meth:`LatticePlanner.with_obstacles`): its heuristics are computed once for all the worlds
    of one base.
    """
    if base is None or base == world:
        return _own_lattice_planner(world, geometry)
    return _own_lattice_planner(base, geometry).with_obstacles(world)


def prepare_goals(world: World, vehicle: Vehicle, goals: list[tuple[float, float, float]]) -> int:
    """The per-layout stage of the route pipeline: the lattice search's heuristics to every
    pose of ``goals`` (a layout's station poses) computed once, in this process, for the
    routes in ``world`` and in the route worlds derived from it (``base_world`` of
    :func:`plan_route`); a second call with the same world, vehicle geometry and goals does
    nothing. Routes are the same with or without it. Returns how many fields were prepared
    (:func:`planner.search.lattice_route.prepare_goals`)."""
    poses = tuple((float(x), float(y), float(th)) for x, y, th in goals)
    return _prepared_goals(world, replace(vehicle, payload_kg=0.0), poses)


@lru_cache(maxsize=8)
def _prepared_goals(
    world: World, geometry: Vehicle, goals: tuple[tuple[float, float, float], ...]
) -> int:
    planner = lattice_planner_for(world, geometry)
    return prepare_lattice_goals(planner, list(goals), PipelineSettings())


def _check_poses(
    world: World,
    vehicle: Vehicle,
    search: Search,
    start: tuple[float, float, float],
    goal: Pose,
) -> None:
    hits = pose_obstacles(world, vehicle, start)
    if hits:
        raise PoseError(
            f"start ({start[0]:.3f}, {start[1]:.3f}, {start[2]:.3f}): the footprint "
            + ("leaves the floor" if hits[0] == "floor edge" else f"hits obstacle '{hits[0]}'")
        )
    gx, gy, gh = goal
    if gh is not None:
        hits = pose_obstacles(world, vehicle, (gx, gy, gh))
        if hits:
            raise PoseError(
                f"goal ({gx:.3f}, {gy:.3f}, {gh:.3f}): the footprint "
                + ("leaves the floor" if hits[0] == "floor edge" else f"hits obstacle '{hits[0]}'")
            )
    elif not search.tight.is_free((gx, gy)):
        raise PoseError(
            f"goal ({gx:.3f}, {gy:.3f}) lies inside an obstacle or too close to one (or to the "
            "floor edge) for the vehicle's half-width plus clearance"
        )
    comp = search.tight.component_of((start[0], start[1]))
    if comp is None or not search.tight.is_free((gx, gy)) or not comp.covers(Point(gx, gy)):
        raise UnreachableGoalError(
            f"goal ({gx:.3f}, {gy:.3f}) cannot be reached from start ({start[0]:.3f}, "
            f"{start[1]:.3f}): it lies in a part of the floor enclosed by obstacles"
        )


def plan_route(
    world: World,
    vehicle: Vehicle,
    start: tuple[float, float, float],
    goal: Pose,
    *,
    method: Method = "graph",
    settings: RouteSettings | None = None,
    base_world: World | None = None,
) -> RouteResult:
    """A collision-free minimum-time route from ``start`` to ``goal``.

    Parameters
    ----------
    world : World
        Floor, obstacles and clearance.
    vehicle : Vehicle
        The vehicle, with the payload of the trip.
    start : (x, y, theta)
        Start pose: CG position (m) and heading (rad); the vehicle is at rest.
    goal : (x, y, theta or None)
        Goal position (m) and arrival heading (rad), or None for a free arrival heading.
    method : {"graph", "seed"}
        Roadmap-seeded search with refinement, or the paper's pure insertion search.
    settings : RouteSettings, optional
    base_world : World, optional
        The same floor with a subset of ``world``'s obstacles (a layout without its station
        keep-outs): the path search's heuristics are shared by every route of one base. The
        route depends on it, so pass the same base for every route of a layout.

    Returns
    -------
    RouteResult
        Status ``"ok"`` with a route that passes the dense feasibility and collision checks,
        or ``"limit"`` / ``"failed"`` with a message.

    Raises
    ------
    PoseError
        The start or goal footprint hits an obstacle or leaves the floor.
    UnreachableGoalError
        The goal lies in a part of the floor the start cannot reach.
    """
    s = settings if settings is not None else RouteSettings()
    if method not in ("graph", "seed"):
        raise ValueError(f"method must be 'graph' or 'seed', got {method!r}")
    start_t = (float(start[0]), float(start[1]), float(start[2]))
    goal_t: Pose = (float(goal[0]), float(goal[1]), None if goal[2] is None else float(goal[2]))
    search = Search(world, vehicle, start_t, goal_t[2], s, method)
    search.base_world = base_world
    _check_poses(world, vehicle, search, start_t, goal_t)

    if method == "graph":
        try:
            lattice = _lattice_first(search, world, vehicle, start_t, goal_t)
        except SearchLimitError as exc:
            return _result(search, "limit", None, f"search limit reached in the path stage: {exc}")
        if lattice is not None:
            # Already feasible and collision-free; the drop-a-point refinement is left to the
            # roadmap seed, whose points are not placed along a drivable path.
            return replace(_result(search, "ok", lattice[1], ""), seed_path=search.seed_path)
    try:
        return _searched(search, method, start_t, goal_t)
    except SearchLimitError as exc:
        return _result(search, "limit", None, f"search limit reached: {exc}")


def _searched(
    search: Search, method: Method, start_t: tuple[float, float, float], goal_t: Pose
) -> RouteResult:
    """The insertion search from the paper's lead points (``seed``) or the roadmap's points
    (``graph``, where the lattice pipeline found no route), refined."""
    s = search.settings
    if method == "seed":
        # One rest-to-rest cubic is a straight line: it meets the start heading only along the
        # chord, and so would every offspring whose first passing position is off the heading.
        # The seed therefore carries a lead-out point along the start heading (and a lead-in
        # point along the goal heading); it is the paper's single interval when both are aligned.
        points = lead_points(search, start_t, goal_t)
        first = search.solve(points)
        if not usable(first):
            # A heading far from the chord: the lead turns toward the goal on an arc.
            radius = 1.15 * turning_radius_m(search.vehicle)
            points = dedupe(add_leads(points[[0, -1]], start_t, goal_t, s.lead_m, radius))
            first = search.solve(points)
    else:
        cands = graph_points(search, start_t, goal_t)
        n_leads = len(cands) - 2 if len(cands) > 1 else 1
        tried: list[tuple[NDArray[np.float64], MinTimeResult]] = []
        for i, points in enumerate(cands):
            if i >= n_leads and any(usable(r) for _, r in tried):
                break
            tried.append((points, search.solve(points)))
        ok_tried = [(p, r) for p, r in tried if usable(r)]
        points, first = min(ok_tried, key=lambda pr: pr[1].total_time) if ok_tried else tried[-1]
    if not usable(first) or first.trajectory is None:
        return _result(search, "failed", None, f"minimum-time solve failed: {first.message}")
    best, message = search.insertion_search(points, first, normal=method == "graph")
    if best is None or best.trajectory is None:
        return _result(search, "limit", None, message)
    if method == "graph" and s.refine:
        pts = np.asarray(best.trajectory.points, dtype=float)
        _, best = search.refine(pts, best)
    return _result(search, "ok", best, "")


def _lattice_first(
    search: Search,
    world: World,
    vehicle: Vehicle,
    start: tuple[float, float, float],
    goal: Pose,
) -> tuple[NDArray[np.float64], MinTimeResult] | None:
    """Passing positions along a heading-aware lattice path (planner.search.lattice), solved and
    repaired.

    The roadmap ignores the start and arrival headings of a car-like vehicle; the lattice path
    does not, so its points usually let the spline meet both. None (and the roadmap seed is used)
    when no lattice route passes both dense checks within the lattice's own limits.
    """
    planner = lattice_planner_for(world, replace(vehicle, payload_kg=0.0), search.base_world)
    pipeline = PipelineSettings(
        max_expansions=search.settings.lattice_expansions,
        time_limit_s=search.settings.time_limit_s,
        move_points=search.settings.move_points,
        move_above_profile=search.settings.move_above_profile,
    )
    try:
        route = route_through_lattice(
            planner, world, vehicle, start, goal, search.settings.planner, pipeline
        )
    except (UnreachableGoalError, PoseError, NoLatticePathError, SearchLimitError):
        raise  # the pair cannot be joined at all, or the search is out of budget
    except PlannerError as exc:
        search.lattice_message = str(exc)
        return None
    search.solves += route.solves
    if not route.ok or route.min_time is None or route.min_time.trajectory is None:
        search.lattice_message = route.message
        return None
    search.seed_path = route.path
    return np.asarray(route.points, dtype=float), route.min_time


def _result(search: Search, status: str, best: MinTimeResult | None, message: str) -> RouteResult:
    traj = best.trajectory if best is not None else None
    feas = None
    if status == "ok" and traj is not None:
        feas = check_feasibility(
            traj,
            search.vehicle,
            start_heading=search.start[2],
            goal_heading=search.goal_heading,
            spacing_m=search.settings.spacing_m,
            zones=search.world.zone_map,
        )
        if not feas.feasible:
            status, message = "failed", f"dense feasibility check failed: {feas.violated()}"
            traj = None
    return RouteResult(
        status=status,
        trajectory=traj,
        min_time=best,
        compute_time_s=search.elapsed(),
        expansions=search.expansions,
        solves=search.solves,
        method=search.method,
        message=message,
        feasibility=feas,
    )
