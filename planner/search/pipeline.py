"""The route pipeline: lattice path → passing positions → speed profile → lead fix → NLP → checks.

Each stage does one thing, in the order of the data:

1. **Path.** The heading-aware lattice search (:mod:`planner.search.lattice`) from the start
   pose to the goal pose, with wide arcs first (the spline then stays inside the steering limit)
   and a tighter radius only if the wide one finds no way; bounded by expansions.
2. **Passing positions** along the path (:func:`planner.search.lattice_seed.seed_points`): denser in
   turns, with a lead position after the start and before the goal; the interior ones moved
   within the free corridor to widen the corners (:mod:`planner.search.corner_widening`: the
   spline through positions on an arc bends tighter than the arc).
3. **Time guess**: the forward-backward speed profile along the path under the vehicle's limits
   (:mod:`planner.timing.profile`), read at the arc positions of the passing positions.
4. **Headings**: the lead positions slide sideways until the spline of those times leaves along
   the start heading and arrives along the goal heading (:mod:`planner.timing.leads`); the times
   are not distorted.
5. **Minimum time**: :func:`planner.timing.min_time.solve_min_time` from those times (padded to a
   size bucket, refined locally where the dense check fails, see :mod:`planner.timing.knots`).
6. **Dense checks**: feasibility (inside the solve) and collision; where the spline cuts into an
   obstacle, the lattice path's position nearest the hit is inserted and the route timed again
   from stage 3.
7. **Moving the passing positions** (``move_points``), where the timed route is slower than
   the forward-backward profile along its own path (the spline through the fixed positions
   left time there; a route at or under the profile is kept as timed): from the optimum, one
   more SQP moves the interior positions within the room the distance grid leaves the body
   there (:mod:`planner.timing.move_points`); kept when faster, dense-feasible and
   collision-free.

Everything is deterministic: no stage's outcome depends on wall time or on what the process
solved before, so the same inputs give the same route in any process and any order.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError, SearchLimitError
from planner.geometry.collision import CollisionReport, PoseTest, check_trajectory
from planner.geometry.dubins import Pose3
from planner.geometry.world import World
from planner.geometry.zones import ZoneMap
from planner.search.lattice import LatticePath, LatticePlanner
from planner.search.lattice_route import Goal, lattice_paths
from planner.search.lattice_seed import seed_arcs
from planner.search.passing_points import insert_arc, path_profile_time, timed_points
from planner.timing.leads import end_directions
from planner.timing.min_time import MinTimeResult, solve_min_time
from planner.timing.move_points import corridor_room, move_points
from planner.timing.settings import PlannerSettings
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import Vehicle

Positions = NDArray[np.float64]
#: Room (m) of poses (n, 3: x, y, heading of travel), for the corner widening.
Room = Callable[[NDArray[np.float64]], NDArray[np.float64]]
#: Positions within this arc length of either end are not widened (the leads are in it).
_FIXED_END_M = 1.5
#: Share of the body's distance to the obstacles (beyond the clearance) a position may move,
#: in each moving solve of a route: the first, then again for each spline that hit something.
_MOVE_SHARES = (0.5, 0.5, 0.25)
#: Positions within this distance (m) of the moved ends of an interval that hit something stay
#: put in the next tries (a moved position is at most 0.5 m from where it was).
_HELD_RADIUS_M = 0.8


@dataclass(frozen=True)
class PipelineSettings:
    """Settings of :func:`route_through_lattice`.

    Attributes
    ----------
    radius_factors : tuple of float
        Arc radii of the lattice searches tried in turn (units of the minimum turning radius).
    spacing_m, max_turn_rad, lead_m : float
        Passing positions on straights every ``spacing_m`` at most (see
        ``straight_intervals``), sooner after a turn of ``max_turn_rad``; lead positions
        ``lead_m`` and 2 ``lead_m`` after the start and before the goal.
    straight_intervals : float
        The path's length over this is the spacing on straights, within ``dense_spacing_m``
        and ``spacing_m``: a short route gets denser positions (a cubic interval ramps its
        acceleration linearly, so fewer of them cost time where the route switches from
        driving to braking), a long one keeps its solve small (the SQP's cost grows about
        with the cube of the intervals).
    straight_m : float
        The path leaves and arrives along straights of this length where they are free (the
        spline's ends have zero curvature; its two leads lie on them, with room to spare).
    dense_spacing_m : float
        Passing positions of the second try, where the sparse ones give no feasible route
        (none where the first try's were as dense).
    max_repairs : int
        Lattice positions inserted after collisions, per try.
    max_expansions : int
        Expansion budget of each lattice search (it decides the outcome).
    time_limit_s : float
        Wall-time safety net (s) of each lattice search and of the route's solves; far above
        what the budgets take.
    heuristic_weight : float
        Weight of the lattice search's heuristic (weighted A*: the path is at most this many
        times the shortest, in practice a few per cent longer; the timing makes up for it).
    widen_share : float
        Share of the body's room beyond the clearance (from the distance grid, at most
        ``widen_cap_m``) within which the passing positions move to widen the corners before
        the timing (0 switches it off); a route whose widened spline finds no timing or hits
        something is widened into half that room, then timed on the path's own positions.
    widen_cap_m : float
        Largest move of a position by the widening (m).
    move_points : bool
        Whether the passing positions are moved within the free corridor once the times are
        optimal (:mod:`planner.timing.move_points`).
    move_above_profile : float
        Only routes slower than this share of the forward-backward profile's time along their
        lattice path are moved (0: every route).
    shortcuts : bool
        Whether stretches of the lattice path are replaced by shorter free Dubins paths
        (:mod:`planner.search.lattice_shortcut`).
    eased_share : float
        Where a radius's lattice path finds no feasible timing, its curvature-continuous copy
        (:mod:`planner.search.eased_path`) is timed, with its curvature within this share of
        the steering limit δ_max / L (0 switches it off).
    eased_lead_m, eased_max_turn_rad : float
        The lead spacing and the turn between passing positions on such a path: its ends
        turn until close to the docks, and the spline follows its bends closely.
    """

    radius_factors: tuple[float, ...] = (1.6, 1.3)
    spacing_m: float = 4.0
    straight_intervals: float = 20.0
    max_turn_rad: float = 0.5
    lead_m: float = 0.6
    straight_m: float = 2.0
    dense_spacing_m: float = 2.0
    max_repairs: int = 4
    max_expansions: int = 20000
    time_limit_s: float = 60.0
    heuristic_weight: float = 3.0
    widen_share: float = 0.5
    widen_cap_m: float = 0.5
    move_points: bool = True
    move_above_profile: float = 1.0
    shortcuts: bool = True
    eased_share: float = 0.93
    eased_lead_m: float = 0.2
    eased_max_turn_rad: float = 0.35


@dataclass(frozen=True)
class PipelineRoute:
    """Outcome of :func:`route_through_lattice`.

    Attributes
    ----------
    status : str
        ``"ok"`` (feasible and collision-free), ``"collides"``, ``"failed"`` (no feasible timing).
    path : LatticePath or None
    points : ndarray, shape (m+1, 2)
        Passing positions of the returned trajectory.
    min_time : MinTimeResult or None
    solves, repairs : int
    message : str
    """

    status: str
    path: LatticePath | None
    points: NDArray[np.float64]
    min_time: MinTimeResult | None
    solves: int
    repairs: int
    message: str

    @property
    def ok(self) -> bool:
        return self.status == "ok" and self.min_time is not None


def _heads_forward(
    points: NDArray[np.float64], durations: NDArray[np.float64], start: float, goal: float | None
) -> bool:
    """Whether the spline leaves forward along the start heading (and arrives along the goal's)."""
    d0, d1 = end_directions(points, durations)
    ok = d0[0] * math.cos(start) + d0[1] * math.sin(start) > 0.0
    if goal is not None:
        ok = ok and d1[0] * math.cos(goal) + d1[1] * math.sin(goal) > 0.0
    return ok


def _solve(
    points: NDArray[np.float64],
    durations: NDArray[np.float64],
    vehicle: Vehicle,
    start_heading: float,
    goal_heading: float | None,
    settings: PlannerSettings,
    deadline: float | None = None,
    zones: ZoneMap | None = None,
) -> MinTimeResult | str:
    try:
        return solve_min_time(
            points,
            vehicle,
            start_heading=start_heading,
            goal_heading=goal_heading,
            settings=settings,
            initial_durations=durations,
            deadline=deadline,
            zones=zones,
        )
    except SearchLimitError:
        raise
    except (np.linalg.LinAlgError, FloatingPointError, OverflowError, PlannerError) as exc:
        return f"the solver diverged ({type(exc).__name__}: {exc})"


def feasible(r: MinTimeResult) -> bool:
    """A solve whose trajectory passed the dense feasibility check (converged or not)."""
    if r.trajectory is None or not math.isfinite(r.total_time):
        return False
    return r.ok or (r.feasibility is not None and r.feasibility.feasible)


def lead_length(path: LatticePath, cfg: PipelineSettings) -> float:
    """The lead spacing (m): ``lead_m`` where the path leaves and arrives along straights of
    twice that; half of it where it turns at once (a dock that can only be reached on an arc):
    the first and last intervals of the spline are straight, on the tangent there. An eased
    path (curvature-continuous, turning until close to its ends) has ``eased_lead_m``."""
    if path.eased:
        return min(cfg.eased_lead_m, path.length_m / 7.0)
    lead = min(cfg.lead_m, path.length_m / 7.0)
    for ends in (
        path.curvature[path.arc_m <= 2.0 * lead],
        path.curvature[path.arc_m >= path.length_m - 2.0 * lead],
    ):
        if np.any(np.abs(ends[1:-1]) > 1e-9):
            return 0.5 * lead
    return lead


def _seed(
    path: LatticePath, spacing_m: float, lead: float, cfg: PipelineSettings
) -> NDArray[np.float64]:
    """Arc lengths of passing positions with two lead positions at each end (the lead fix
    moves them)."""
    spread = min(spacing_m, max(cfg.dense_spacing_m, path.length_m / cfg.straight_intervals))
    spacing = min(spread, path.length_m / 6.0)
    turn = cfg.eased_max_turn_rad if path.eased else cfg.max_turn_rad
    return seed_arcs(path, spacing, turn, lead, leads=2)


def _input_interval(traj: Trajectory, inputs: NDArray[np.float64], t: float) -> int:
    """Interval of the solve's input positions (m+1, 2) that holds time ``t`` of ``traj``."""
    knots = traj.knot_times
    # every input position is a knot of the solved trajectory, in order
    at = [0]
    for p in inputs[1:]:
        d = np.hypot(traj.points[at[-1] :, 0] - p[0], traj.points[at[-1] :, 1] - p[1])
        at.append(at[-1] + int(np.argmin(d)))
    times = knots[np.array(at)]
    return int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(inputs) - 2))


def route_through_lattice(
    planner: LatticePlanner,
    world: World,
    vehicle: Vehicle,
    start: Pose3,
    goal: Goal,
    planner_settings: PlannerSettings,
    settings: PipelineSettings | None = None,
) -> PipelineRoute:
    """A feasible, collision-free minimum-time route along the lattice path (module docstring).

    Raises
    ------
    PlannerError
        From the lattice search: a pose that is not free, an unreachable goal, no forward path or
        the expansion budget (all found before any solve).
    SearchLimitError
        Also when ``settings.time_limit_s`` of wall time runs out (checked between the solves
        and inside them, between SQP runs: a safety net that no route finished in time meets).
    """
    cfg = settings if settings is not None else PipelineSettings()
    deadline = time.perf_counter() + cfg.time_limit_s
    solves = repairs = 0
    last = "no try"
    path: LatticePath | None = None
    # A tighter radius only when the wider one's path finds no feasible timing (or no path).
    # The planner's distance grid tests the dense poses exactly, and much faster, in its world.
    own = planner.world == world
    pose_test = planner.body_collisions if own else None
    # the room of the widening, and half of it for a widened spline that hits something
    rooms: tuple[Room, ...] = ()
    if own and cfg.widen_share > 0.0:
        rooms = tuple(
            corridor_room(planner.body_distance, world.clearance_m, share, cfg.widen_cap_m)
            for share in (cfg.widen_share, 0.5 * cfg.widen_share)
        )
    for path in lattice_paths(planner, start, goal, cfg, deadline):
        route = _time_path(
            path, world, vehicle, start, goal, planner_settings, cfg, pose_test, deadline, rooms
        )
        solves += route.solves
        repairs += route.repairs
        if route.ok:
            moves = 0
            if (
                cfg.move_points
                and own
                and _leaves_time(route, path, vehicle, world, cfg, planner_settings)
            ):
                route, moves = _moved(route, planner, world, vehicle, start, goal, planner_settings)
            return replace(route, solves=solves + moves, repairs=repairs)
        last = route.message
    return PipelineRoute("failed", path, np.zeros((0, 2)), None, solves, repairs, last)


def _leaves_time(
    route: PipelineRoute,
    path: LatticePath,
    vehicle: Vehicle,
    world: World,
    cfg: PipelineSettings,
    settings: PlannerSettings,
) -> bool:
    """Whether the timed route is slower than ``cfg.move_above_profile`` of the profile along
    its path: moving the positions costs about as much compute as the route took so far, and
    wins little on a route that is already as fast as the path allows."""
    if cfg.move_above_profile <= 0.0:
        return True
    assert route.min_time is not None
    baseline = path_profile_time(path, vehicle, settings, world.zone_map)
    return route.min_time.total_time > cfg.move_above_profile * baseline


def _moved(
    route: PipelineRoute,
    planner: LatticePlanner,
    world: World,
    vehicle: Vehicle,
    start: Pose3,
    goal: Goal,
    settings: PlannerSettings,
) -> tuple[PipelineRoute, int]:
    """``route`` with its passing positions moved within the free corridor (stage 7), when
    that is faster, feasible and collision-free, and the moving solves run.

    The room bounds the positions, not the spline between them: a moved spline that hits
    something is moved again with the positions at the ends of the intervals that hit held in
    place, the others as before, and a third time with half the room (:data:`_MOVE_SHARES`;
    halving every position's room at once gave up most of the gain where one stretch hit)."""
    assert route.min_time is not None
    th1 = None if goal[2] is None else float(goal[2])
    held_near = np.zeros((0, 2))
    tries = 0
    for tries, share in enumerate(_MOVE_SHARES, start=1):
        corridor = corridor_room(planner.body_distance, world.clearance_m, share)
        moved = move_points(
            route.min_time,
            vehicle,
            start_heading=float(start[2]),
            goal_heading=th1,
            settings=settings,
            room_m=_held_near(corridor, held_near),
            zones=world.zone_map,
        )
        if moved is None or moved.trajectory is None:
            break
        traj = moved.trajectory
        hit = check_trajectory(world, vehicle, traj, pose_test=planner.body_collisions)
        if not hit.collides:
            return replace(route, points=traj.points, min_time=moved), tries
        # the positions at both ends of every interval that hit (each within its room of
        # where it was before the move, so within the radius)
        hits = planner.body_collisions(hit.poses, hit.poses[:, 2], world.clearance_m)
        at = np.searchsorted(traj.knot_times, hit.times[hits], side="right") - 1
        ends = np.unique(np.concatenate([at, at + 1]).clip(0, traj.points.shape[0] - 1))
        held_near = np.vstack([held_near, traj.points[ends]])
    return route, tries


def _held_near(room: Room, places: NDArray[np.float64]) -> Room:
    """``room``, but none for positions within :data:`_HELD_RADIUS_M` of ``places`` (n, 2)."""
    if not places.size:
        return room

    def held_room(poses: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.asarray(room(poses), dtype=float)
        gap = np.hypot(
            poses[:, None, 0] - places[None, :, 0], poses[:, None, 1] - places[None, :, 1]
        )
        return np.where(gap.min(axis=1) < _HELD_RADIUS_M, 0.0, out)

    return held_room


def _time_path(
    path: LatticePath,
    world: World,
    vehicle: Vehicle,
    start: Pose3,
    goal: Goal,
    planner_settings: PlannerSettings,
    cfg: PipelineSettings,
    pose_test: PoseTest | None = None,
    deadline: float | None = None,
    rooms: tuple[Room, ...] = (),
) -> PipelineRoute:
    """Stages 2-6 on one lattice path: sparse positions first, then dense ones.

    With ``rooms``, the positions are first widened into the first; where the widened spline
    finds no timing or hits something, into the next, and then not at all (the same positions
    timed on the path, and the route goes on from there as without the widening).
    """
    lead = lead_length(path, cfg)
    th0 = float(start[2])
    th1 = None if goal[2] is None else float(goal[2])
    # A free arrival heading is still met by the leads along the path's own arrival heading: a
    # rest-to-rest cubic whose last interval bends has unbounded curvature at the stop (the
    # steering limit fails above creep speed at any time scaling). The solve leaves it free.
    lead_th1 = th1 if th1 is not None else float(path.poses[-1, 2])
    solves = repairs = 0
    last = "no try"
    best: PipelineRoute | None = None
    zones = world.zone_map

    widen_in = list(rooms)
    widen = widen_in.pop(0) if widen_in else None

    def guess(
        arcs: NDArray[np.float64], zone_profile: bool = True
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        return timed_points(
            path,
            arcs,
            vehicle,
            th0,
            lead_th1,
            planner_settings,
            tangent_m=2.0 * lead,
            zones=zones,
            zone_profile=zone_profile,
            room_m=widen,
            fixed_end_m=max(2.0 * lead, _FIXED_END_M),
        )

    def attempt(
        arcs: NDArray[np.float64],
    ) -> tuple[MinTimeResult | str, Positions, Positions, CollisionReport | None]:
        """Guess, solve and collision check of the positions at ``arcs``: the solve (or why it
        failed), its input positions, the arcs (with the guess's inserts) and the check."""
        nonlocal solves
        fixed, durations, arcs = guess(arcs)
        if not _heads_forward(fixed, durations, th0, lead_th1):
            why = "the lead positions cannot make the spline leave and arrive forward"
            return why, fixed, arcs, None
        if widen is not None:
            # Where a widened guess's spline hits something, its optimum nearly always does
            # too (seeded cell pairs: 21 of 23 optimum hits, 1 guess hit of 120 without one):
            # the narrower widening next, without solving this one (a room is measured in the
            # planner's own world, so the grid's pose test is at hand).
            guessed = Trajectory.from_points(fixed, durations)
            if check_trajectory(world, vehicle, guessed, pose_test=pose_test).collides:
                return "the widened guess hits something", fixed, arcs, None
        res = _solve(fixed, durations, vehicle, th0, th1, planner_settings, deadline, zones)
        solves += 1
        if zones and (isinstance(res, str) or not feasible(res)):
            # the other guess of timed_points: a differently slowed spline
            other = guess(arcs, zone_profile=False)
            if _heads_forward(other[0], other[1], th0, lead_th1):
                again = _solve(
                    other[0], other[1], vehicle, th0, th1, planner_settings, deadline, zones
                )
                solves += 1
                if not isinstance(again, str) and feasible(again):
                    res, (fixed, durations, arcs) = again, other
        if isinstance(res, str) or not feasible(res):
            message = res if isinstance(res, str) else f"minimum-time solve: {res.message}"
            return message, fixed, arcs, None
        assert res.trajectory is not None
        hit = check_trajectory(world, vehicle, res.trajectory, pose_test=pose_test)
        return res, fixed, arcs, hit

    first: NDArray[np.float64] | None = None
    for spacing in (cfg.spacing_m, cfg.dense_spacing_m):
        arcs = _seed(path, spacing, lead, cfg)
        if first is not None and np.array_equal(arcs, first):
            break  # the first try's positions were as dense already
        first = arcs
        for _ in range(cfg.max_repairs + 1):
            res, fixed, tried, hit = attempt(arcs)
            while widen is not None and (isinstance(res, str) or hit is None or hit.collides):
                widen = widen_in.pop(0) if widen_in else None  # less room, then none
                res, fixed, tried, hit = attempt(arcs)
            arcs = tried
            if isinstance(res, str):
                last = res
                break
            assert res.trajectory is not None and hit is not None
            if not hit.collides or hit.first_index is None:
                route = PipelineRoute(
                    "ok", path, res.trajectory.points, res, solves, repairs, res.message
                )
                if best is None or res.total_time < best.min_time.total_time:  # type: ignore[union-attr]
                    best = route
                break
            x, y = hit.poses[hit.first_index, :2]
            last = f"the trajectory hits '{hit.first_obstacle}' at t = {hit.first_time:.2f} s"
            # The interval of the hit, counted on the solve's input positions (the solve may
            # have inserted knots of its own, which lie on the spline between them).
            j = _input_interval(res.trajectory, fixed, float(hit.first_time or 0.0))
            more = insert_arc(path, arcs, j, (float(x), float(y)))
            if more is None:
                break
            arcs = more
            repairs += 1
        if best is not None:
            return replace(best, solves=solves, repairs=repairs)
    return PipelineRoute("failed", path, np.zeros((0, 2)), None, solves, repairs, last)
