"""Lattice paths for the route pipeline: straight leads at the docks, repair positions.

:func:`plan_with_straight_leads` gives the lattice path that leaves and arrives along short
straights (a rest-to-rest cubic starts and stops with zero curvature). Where the spline cuts a
corner into an obstacle, :func:`repair_points` adds the lattice path's position nearest the first
colliding configuration (the paper's insertion idea, with the collision-free lattice path as the
only candidate).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError, UnreachableGoalError
from planner.geometry.dubins import Pose3
from planner.search.lattice import (
    LatticePath,
    LatticePlanner,
    arc_positions,
    insert_nearest,
)


def plan_with_straight_leads(
    planner: LatticePlanner,
    start: Pose3,
    goal: tuple[float, float, float | None],
    lead_m: float,
    fallback: bool = True,
) -> tuple[LatticePath | None, bool]:
    """The lattice path with straight lead-out and lead-in of ``2 lead_m`` (m), if they are free.

    The clamped rest-to-rest spline leaves along its first acceleration, which depends on every
    knot velocity; with the first two passing points on the start heading's line the heading holds
    nearly at any interval times, so the solver need not distort the times (and so the path) to
    meet it; the same at a given goal heading. Returns (path, whether leads were used); without
    free straights or when the lead poses leave no path, the direct pose-to-pose path (None
    without ``fallback``).
    """
    if lead_m <= 0.0:
        return (planner.plan(start, goal) if fallback else None), False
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
        return (planner.plan(start, goal) if fallback else None), False
    mid_start = (float(out[-1, 0]), float(out[-1, 1]), float(start[2]))
    mid_goal = goal if into is None else (float(into[0, 0]), float(into[0, 1]), float(into[0, 2]))
    try:
        mid = planner.plan(mid_start, mid_goal)
    except UnreachableGoalError:
        raise
    except PlannerError:
        return (planner.plan(start, goal) if fallback else None), False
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
