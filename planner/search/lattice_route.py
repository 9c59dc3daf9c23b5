"""Lattice paths for the route pipeline: the docking check, the searches of the radii in
turn, straight leads at the docks, shortcuts.

:func:`plan_with_straight_leads` gives the lattice path that leaves and arrives along short
straights (a rest-to-rest cubic starts and stops with zero curvature). Where the spline cuts a
corner into an obstacle, the pipeline adds the lattice path's position nearest the first
colliding configuration (:func:`planner.search.passing_points.insert_arc`: the paper's
insertion idea, with the collision-free lattice path as the only candidate).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError, SearchLimitError, UnreachableGoalError
from planner.geometry.dubins import Pose3
from planner.search.eased_path import eased_path, turns_near_ends
from planner.search.lattice import LatticePath, LatticePlanner, NoLatticePathError
from planner.search.lattice_shortcut import shortcut_path

if TYPE_CHECKING:
    from planner.search.pipeline import PipelineSettings

Goal = tuple[float, float, float | None]


def plan_with_straight_leads(
    planner: LatticePlanner,
    start: Pose3,
    goal: tuple[float, float, float | None],
    lead_m: float,
    fallback: bool = True,
    ends: tuple[bool, bool] = (True, True),
) -> tuple[LatticePath | None, bool]:
    """The lattice path with straight lead-out and lead-in of ``2 lead_m`` (m), if they are free.

    The clamped rest-to-rest spline leaves along its first acceleration, which depends on every
    knot velocity; with the first two passing points on the start heading's line the heading holds
    nearly at any interval times, so the solver need not distort the times (and so the path) to
    meet it; the same at a given goal heading. ``ends`` says which of the two straights to use
    (lead-out, lead-in). Returns (path, whether leads were used); without free straights or
    when the coarse lattice finds no way between the straights' ends, the direct pose-to-pose
    path (None without ``fallback``); when the middle search finds none, the direct path too
    (without ``fallback``, its error is raised).
    """
    if lead_m <= 0.0 or not any(ends):
        return (planner.plan(start, goal) if fallback else None), False
    step = planner.settings.check_step_m
    out = _straight(start, 2.0 * lead_m, step) if ends[0] else None
    into = None
    if goal[2] is not None and ends[1]:
        gth = float(goal[2])
        back = (goal[0] - 2.0 * lead_m * math.cos(gth), goal[1] - 2.0 * lead_m * math.sin(gth), gth)
        into = _straight(back, 2.0 * lead_m, step)
    if out is None and into is None:
        return (planner.plan(start, goal) if fallback else None), False
    # Close pairs too (beyond one lead length): next to a fixture, a spline that meets the goal
    # heading only at the stop swings the body into it (warehouse dock-out -> dock-in, 4.4 m).
    gap = math.hypot(goal[0] - start[0], goal[1] - start[1])
    clear = planner.world.clearance_m
    free = gap > 2.0 * lead_m
    for straight in (out, into):
        if straight is not None:
            free = free and not planner.any_collides(straight, np.zeros(len(straight)), clear)
    mid_start = start if out is None else (float(out[-1, 0]), float(out[-1, 1]), float(start[2]))
    mid_goal = goal if into is None else (float(into[0, 0]), float(into[0, 1]), float(into[0, 2]))
    if free and mid_goal[2] is not None:
        # A lead-in pose the coarse lattice cannot reach (a dock with room for its approach arc
        # but not for a straight before it) would cost the middle search its whole budget.
        free = planner.coarsely_joined(mid_start, (mid_goal[0], mid_goal[1], float(mid_goal[2])))
    if not free:
        return (planner.plan(start, goal) if fallback else None), False
    # The middle search leaves mid_start and arrives at mid_goal on this radius's arcs: the
    # straights' ends, or the station pose itself at an end without a straight.
    in_start = None
    if mid_goal[2] is not None:
        in_start = (mid_goal[0], mid_goal[1], float(mid_goal[2]))
    if not _leads_reachable(planner, mid_start, in_start):
        if fallback:
            return planner.plan(start, goal), False
        raise NoLatticePathError("the straight leads' ends cannot be reached on this radius")
    try:
        mid = planner.plan(mid_start, mid_goal)
    except UnreachableGoalError:
        raise
    except PlannerError:
        if not fallback:
            raise
        return planner.plan(start, goal), False
    parts = [mid.poses] if out is None else [out[:-1], mid.poses]
    curv = [mid.curvature] if out is None else [np.zeros(len(out) - 1), mid.curvature]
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


def _leads_reachable(
    planner: LatticePlanner,
    out_end: Pose3,
    in_start: Pose3 | None,
    reach_m: float = 5.0,
) -> bool:
    """Whether the footprint can drive on from ``out_end`` (the lead-out's end, or the start
    pose) and come to ``in_start`` (the lead-in's start, or the goal pose; None: a free arrival
    heading) over ``reach_m`` on a straight, an arc of the search's radius, or a straight and
    such an arc in either order (a quick test that a straight lead leaves no room for this
    radius's turn before a wall; over every ordered pair of the shipped layouts it fails only
    where the middle search then finds no way, spending its whole budget)."""
    radius = planner.radius_m
    if not _drives_on(planner, out_end, 1.0, reach_m, radius):
        return False
    return in_start is None or _drives_on(planner, in_start, -1.0, reach_m, radius)


def _drives_on(
    planner: LatticePlanner,
    pose: Pose3,
    sign: float,
    length_m: float,
    radius_m: float,
    step_m: float | None = 0.5,
) -> bool:
    """Whether the footprint can move ``length_m`` forward (sign +1) or backward (−1) from
    ``pose`` without a hit: on a straight or an arc of ``radius_m`` either way, or else on a
    straight and such an arc in either order (the straight a multiple of ``step_m``; None: not
    those)."""
    n = max(8, math.ceil(8.0 * length_m))
    h = length_m / n
    mids = (np.arange(n) + 0.5) * h  # the middle of each step of travel
    k = 1.0 / radius_m

    def mixed() -> list[NDArray[np.float64]]:
        out = []
        for split in np.arange(step_m, length_m - 1e-9, step_m) if step_m else ():
            before = mids < split
            for turn in (k, -k):
                out += [np.where(before, 0.0, turn), np.where(before, turn, 0.0)]
        return out

    # the common case, a free straight or arc, first; the mixed ways only when all are hit
    for make in (lambda: [np.zeros(n), np.full(n, k), np.full(n, -k)], mixed):
        ways = make()
        if not ways:
            continue
        kappa = np.vstack(ways)  # (ways, n): the curvature over each step
        turned = sign * kappa * h
        th = pose[2] + np.cumsum(turned, axis=1)  # heading at each step's end
        mid_th = th - 0.5 * turned  # a step's chord runs along its middle heading
        chord = h * np.sinc(turned / (2.0 * np.pi))  # of an arc turning by `turned`: exact
        x = pose[0] + sign * np.cumsum(chord * np.cos(mid_th), axis=1)
        y = pose[1] + sign * np.cumsum(chord * np.sin(mid_th), axis=1)
        poses = np.column_stack([x.ravel(), y.ravel(), th.ravel()])
        psi = poses[:, 2] - np.arctan(planner._lb * kappa.ravel())
        group = np.repeat(np.arange(len(ways)), n)
        hit = planner._collides_at(poses, psi, planner.world.clearance_m, group, len(ways))
        if not hit.all():
            return True
    return False


def _straight(pose: Pose3, length_m: float, step_m: float) -> NDArray[np.float64]:
    """Poses (n, 3) from ``pose`` straight ahead over ``length_m``, at most ``step_m`` apart."""
    n = max(2, math.ceil(length_m / step_m) + 1)
    s = np.linspace(0.0, length_m, n)
    c, sn = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + s * c, pose[1] + s * sn, np.full(n, float(pose[2]))])


def straight_lead_path(
    planner: LatticePlanner,
    start: Pose3,
    goal: Goal,
    settings: PipelineSettings,
    wider: bool = False,
) -> LatticePath:
    """The lattice path leaving and arriving along a straight of ``straight_m``, where it is free.

    A rest-to-rest cubic leaves and arrives with zero curvature at best (the lead fix makes it
    so), so the path should not turn within its first and last metres. Where those straights
    are not free (or the stations are closer than two of them), straights of half the length;
    where neither fits, or the middle search between them finds no way within its smaller
    budget, the direct pose-to-pose path. For a ``wider`` radius than the last, that direct
    search gets a sixteenth of the budget after two failed middle searches: where the wider
    arcs reach the dock at all, they do so within a few dozen expansions (paper site, 1-37),
    and where they do not, the tighter radius is tried next; where the footprint cannot drive
    5 m on from the start pose or up to the goal pose on this radius's arcs
    (:func:`_leads_reachable`), the wider radius is refused without a direct search.
    """
    direct: LatticePath | None = None
    if goal[2] is None:
        # A free arrival heading: the direct path's own, approached along a straight if one
        # fits (else the direct path, which may arrive turning).
        direct = planner.plan(start, goal)
        goal = (goal[0], goal[1], float(direct.poses[-1, 2]))
    middle = replace(planner.settings, max_expansions=max(1, settings.max_expansions // 4))
    narrowed = copy.copy(planner)
    narrowed.settings = middle
    # Both straights, shorter ones, then the one that fits (a dock with no room for a straight
    # approach is entered on its arc, and the route still leaves along a straight). A middle
    # search that fails spends a quarter of the budget: after two, the direct path.
    full, half = settings.straight_m, 0.5 * settings.straight_m
    failures = 0
    for straight, ends in (
        (full, (True, True)),
        (half, (True, True)),
        (full, (True, False)),
        (full, (False, True)),
    ):
        try:
            path, _ = plan_with_straight_leads(
                narrowed, start, goal, 0.5 * straight, fallback=False, ends=ends
            )
        except (NoLatticePathError, SearchLimitError):
            failures += 1
            if failures >= 2:
                break
            continue
        if path is not None:
            return path
    if direct is not None:
        return direct
    # (goal has its heading here: a free one returned the direct path above)
    assert goal[2] is not None
    if wider and not _leads_reachable(planner, start, (goal[0], goal[1], goal[2])):
        raise NoLatticePathError("this radius's arcs cannot leave or enter the station poses")
    if wider and failures >= 2:
        narrowed.settings = replace(
            planner.settings, max_expansions=max(1, settings.max_expansions // 16)
        )
        return narrowed.plan(start, goal)
    return planner.plan(start, goal)


def check_docking(planner: LatticePlanner, start: Pose3, goal: Goal) -> None:
    """Raise :class:`NoLatticePathError` if the start cannot be left, or the goal pose entered,
    driving forward: every straight and tightest arc of 1 m from there hits something.

    A forward-only vehicle leaves a pose ahead of it and reaches one from behind it; this is the
    quick proof that a dock faces the wrong way, before any search.
    """
    if not _drives_on(planner, start, 1.0, 1.0, planner.min_radius_m, step_m=None):
        raise NoLatticePathError(
            "the start pose cannot be left driving forward: every way out of its first metre "
            "ahead hits an obstacle"
        )
    goal_pose = (goal[0], goal[1], float(goal[2])) if goal[2] is not None else None
    if goal_pose is not None and not _drives_on(
        planner, goal_pose, -1.0, 1.0, planner.min_radius_m, step_m=None
    ):
        raise NoLatticePathError(
            "the goal pose cannot be entered driving forward: every way into it over its last "
            "metre hits an obstacle"
        )


def prepare_goals(planner: LatticePlanner, goals: list[Pose3], settings: PipelineSettings) -> int:
    """The per-layout stage of the route pipeline: the heuristics of the searches that routes
    to ``goals`` (station poses) start with, computed once (:meth:`LatticePlanner.prepare_goals`):
    at the widest radius, to the start of the full straight lead-in of each goal, where the
    middle search between the straights arrives (:func:`straight_lead_path`), of the kind a
    search asks for first; then, for every goal, the fields a search asks for next where that
    one does not join its start or its straights do not fit (the optimistic field there, the
    field to the half lead-in's start, and the one to the pose itself, where the direct search
    arrives); for the goals the widest radius's arcs cannot enter, every field of both kinds at
    the widest radius and the next; and the coarse lattices of those fields at every radius and
    of both kinds, from which the fields other searches ask for are one Dijkstra each.
    Returns how many fields were prepared."""
    first = planner.settings.heading_field_snug
    kinds = (True, False) if first else (False,)
    if planner.settings.heading_field_weight > 0.0:
        for factor in settings.radius_factors:
            for snug in kinds:
                planner.with_radius_factor(factor).heading_graph(snug)
    search = planner.with_radius_factor(settings.radius_factors[0])

    def lead_in(goal: Pose3, length_m: float) -> Pose3:
        gx, gy, gth = goal
        return (gx - length_m * math.cos(gth), gy - length_m * math.sin(gth), gth)

    full, half = settings.straight_m, 0.5 * settings.straight_m
    requests = [(lead_in(g, full), first) for g in goals]
    for g in goals:
        if first:
            requests.append((lead_in(g, full), False))
        requests.append((lead_in(g, half), first))
    # the pose itself, where the direct search arrives (the straights do not fit)
    requests.extend((g, first) for g in goals)
    # The goals this radius's arcs cannot enter (the wider radius is refused there after its
    # searches, :func:`straight_lead_path`): every field its searches ask for, at this radius
    # and the next (on the paper site 8 fields were computed inside routes, about 40 ms each,
    # as often as a process first asked for them).
    refused = [g for g in goals if not _drives_on(search, g, -1.0, 5.0, search.radius_m)]
    every = [
        (p, snug)
        for g in refused
        for p in (lead_in(g, full), lead_in(g, half), g)
        for snug in kinds
    ]
    requests.extend(r for r in every if r not in requests)
    done = search.prepare_goals(requests)
    if len(settings.radius_factors) > 1 and every:
        done += planner.with_radius_factor(settings.radius_factors[1]).prepare_goals(every)
    return done


def lattice_paths(
    planner: LatticePlanner,
    start: Pose3,
    goal: Goal,
    settings: PipelineSettings,
    deadline: float | None = None,
) -> Iterator[LatticePath]:
    """The lattice paths of the radii in turn, widest first, each searched only when asked for
    (raises the last search's error if none is found); with ``settings.shortcuts``, each
    radius's path with its shortcuts first, then as the search found it. Every search stops at
    ``deadline`` (a ``time.perf_counter()`` value), the route's wall-time safety net."""
    check_docking(planner, start, goal)
    error: PlannerError | None = None
    found = False
    for i, factor in enumerate(settings.radius_factors):
        search = planner.with_radius_factor(factor)
        # A wider radius than the last gets a quarter of the budget for its direct search (the
        # searches between straights get that at every radius): where it finds no way (a dock
        # whose approach needs a tighter arc) it would otherwise spend all of it.
        last = i == len(settings.radius_factors) - 1
        search.settings = replace(
            search.settings,
            max_expansions=settings.max_expansions
            if last
            else max(1, settings.max_expansions // 4),
            time_limit_s=settings.time_limit_s,
            heuristic_weight=settings.heuristic_weight,
        )
        search.deadline = deadline
        try:
            path = straight_lead_path(search, start, goal, settings, wider=not last)
        except (NoLatticePathError, SearchLimitError) as exc:
            error = exc
            continue
        found = True
        yield from _candidates(search, path, settings)
    if not found:
        assert error is not None, "radius_factors must not be empty"
        raise error


def _candidates(
    search: LatticePlanner, path: LatticePath, settings: PipelineSettings
) -> Iterator[LatticePath]:
    """The paths of one radius's search to time, in turn, each made only when asked for.

    With ``settings.shortcuts`` the shortcut path first; where its timing fails (a Dubins
    junction of opposite arcs the spline cannot follow), the search's own path. Where neither
    is timed (a bend the spline overshoots beyond the steering limit), a curvature-continuous
    copy that starts and stops straight (before a tighter radius, which bends tighter still);
    that copy first where the path turns at a dock (no room for a straight approach): a spline
    that must start and stop straight cannot follow an arc into the dock.
    """
    short = shortcut_path(search, path, keep_m=settings.straight_m) if settings.shortcuts else path

    def eased() -> LatticePath | None:
        if settings.eased_share <= 0.0:
            return None
        vehicle = search.vehicle
        kappa = settings.eased_share * vehicle.max_steering_angle_rad / vehicle.wheelbase_m
        clear = search.world.clearance_m
        return eased_path(short, kappa, lambda p, k: search.any_collides(p, k, clear))

    # (the spline's leads span twice the lead spacing: a turn within it is a turn at the dock)
    first = turns_near_ends(short, 2.0 * settings.lead_m)
    smooth = eased() if first else None
    if smooth is not None:
        yield smooth
    if short is not path:
        yield short
    yield path
    if not first:
        smooth = eased()
        if smooth is not None:
            yield smooth
