"""Passing positions for the roadmap-seeded search and the paper's search.

The visibility roadmap's shortest path with lead-out and lead-in legs along the headings, split
long legs and departure and arrival arcs (:func:`graph_points`), and the paper's seed of lead
points only (:func:`lead_points`). Used by :mod:`planner.search.route` when the route pipeline
finds no feasible timing, and by ``method="seed"``.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from planner.errors import UnreachableGoalError
from planner.geometry.collision import Footprint
from planner.geometry.world import World
from planner.search.roadmap import Roadmap, turn_aware_path
from planner.vehicle.parameters import Vehicle

if TYPE_CHECKING:
    from planner.search.route import Pose, Search


@lru_cache(maxsize=32)
def roadmap_for(
    world: World, radius_m: float, grid_m: float = 0.0, max_edge_m: float = 0.0
) -> Roadmap:
    """Conservative roadmap of ``world`` for a disc of ``radius_m`` (cached by content)."""
    return Roadmap(world, radius_m, quad_segs=2, outer=True, grid_m=grid_m, max_edge_m=max_edge_m)


def turning_radius_m(vehicle: Vehicle) -> float:
    """Kinematic minimum turning radius of the CG path, L / tan(δ_max) (m)."""
    return vehicle.wheelbase_m / math.tan(vehicle.max_steering_angle_rad)


def graph_points(
    search: Search, start: tuple[float, float, float], goal: Pose
) -> list[NDArray[np.float64]]:
    """Candidate first passing positions, best first: a turn-aware roadmap path with split long
    legs and departure/arrival arcs; the same with straight leads only; the bare lead points."""
    s = search.settings
    fp = Footprint.of(search.vehicle)
    radius = 1.15 * turning_radius_m(search.vehicle)
    sxy = (start[0], start[1])
    gxy = (goal[0], goal[1])
    for margin in (s.roadmap_margin_m, 0.0):
        rm = roadmap_for(
            search.world, fp.half_width_m + search.world.clearance_m + margin, s.grid_m
        )
        try:
            path = turn_aware_path(
                rm, sxy, start[2], gxy, goal[2], radius, end_free=search.tight.free
            )
        except UnreachableGoalError:
            continue
        pts = _split_legs(dedupe(path.points, s.min_spacing_m), s.max_leg_m)
        if s.shape_corners:
            pts = _shape_corners(pts, radius, rm)
        # The spline meets a heading only for some lead offsets, and the route time is sensitive
        # to them: a few leads (length, offset scale) are tried, the fastest kept.
        leads = [
            dedupe(add_leads(pts, start, goal, lead, math.inf, scale))
            for lead, scale in ((s.lead_m, 0.6), (s.lead_m, 1.0), (2 * s.lead_m, 0.8))
        ]
        with_arcs = dedupe(add_leads(pts, start, goal, s.lead_m, radius))
        return [*leads, with_arcs, lead_points(search, start, goal)]
    return [lead_points(search, start, goal)]


def _departure_arc(
    p0: NDArray[np.float64], heading: float, target: NDArray[np.float64], radius: float
) -> list[NDArray[np.float64]]:
    """Points on the arc of ``radius`` tangent to ``heading`` at ``p0`` that turns toward
    ``target``, up to where the tangent points at it (every ≤ 45°, the tangent point included).

    Empty if the target is nearly straight ahead or inside the turning circle.
    """
    if not math.isfinite(radius):
        return []
    h = np.array([math.cos(heading), math.sin(heading)])
    d = target - p0
    dist = float(np.hypot(*d))
    if dist < 1e-9:
        return []
    cross = h[0] * d[1] - h[1] * d[0]
    if math.acos(float(np.clip(np.dot(h, d) / dist, -1.0, 1.0))) < math.radians(8.0):
        return []
    side = 1.0 if cross > 0 else -1.0  # +1: turn left (counter-clockwise)
    n_left = np.array([-h[1], h[0]])
    c = p0 + side * radius * n_left
    cp = target - c
    dc = float(np.hypot(*cp))
    if dc <= radius * 1.001:
        return []
    alpha = math.acos(radius / dc)
    a0 = math.atan2(p0[1] - c[1], p0[0] - c[0])
    ap = math.atan2(cp[1], cp[0])
    a_t = ap - side * alpha
    sweep = ((a_t - a0) * side) % (2.0 * math.pi)
    if sweep > math.radians(200.0):
        return []
    n = max(1, math.ceil(sweep / math.radians(45.0)))
    return [
        c
        + radius
        * np.array([math.cos(a0 + side * sweep * k / n), math.sin(a0 + side * sweep * k / n)])
        for k in range(1, n + 1)
    ]


def add_leads(
    pts: NDArray[np.float64],
    start: tuple[float, float, float],
    goal: Pose,
    lead: float,
    radius: float,
    scale: float = 1.0,
) -> NDArray[np.float64]:
    """Departure and arrival: a short lead along the heading, then an arc toward the next point."""
    s0 = np.asarray(pts[0], dtype=float)
    head: list[NDArray[np.float64]] = [s0]
    first = math.dist(pts[0], pts[1])
    d = min(lead, 0.3 * first)
    if d > 0.2:
        head.append(_lead(s0, start[2], np.asarray(pts[1], dtype=float), d, scale))
    head += _departure_arc(head[-1], start[2], np.asarray(pts[1], dtype=float), radius)
    g0 = np.asarray(pts[-1], dtype=float)
    tail: list[NDArray[np.float64]] = [g0]
    if goal[2] is not None:
        back = goal[2] + math.pi
        last = math.dist(pts[-2], pts[-1])
        d = min(lead, 0.3 * last)
        if d > 0.2:
            tail.append(_lead(g0, back, np.asarray(pts[-2], dtype=float), d, scale))
        tail += _departure_arc(tail[-1], back, np.asarray(pts[-2], dtype=float), radius)
    return np.array([*head, *pts[1:-1], *reversed(tail)], dtype=float)


def _shape_corners(pts: NDArray[np.float64], radius: float, rm: Roadmap) -> NDArray[np.float64]:
    """Around every bend, points where an arc of ``radius`` would meet the legs.

    The bend point itself is kept where the inside of the bend is blocked (the path hugs an
    obstacle corner); elsewhere it moves to the arc's midpoint.
    """
    out = [pts[0]]
    for i in range(1, len(pts) - 1):
        a, v, c = pts[i - 1], pts[i], pts[i + 1]
        la, lc = math.dist(a, v), math.dist(v, c)
        u, w = (v - a) / la, (c - v) / lc
        phi = math.acos(float(np.clip(np.dot(u, w), -1.0, 1.0)))
        if phi < math.radians(10.0):
            out.append(v)
            continue
        t = min(radius * math.tan(phi / 2.0), 0.4 * la, 0.4 * lc)
        r = t / math.tan(phi / 2.0)
        bis = w - u
        bis = bis / max(float(np.hypot(*bis)), 1e-12)
        m = v + r * (1.0 / math.cos(phi / 2.0) - 1.0) * bis
        mid = m if rm.is_free((float(m[0]), float(m[1]))) else v
        if t > 0.3:
            out.append(v - t * u)
        out.append(mid)
        if t > 0.3:
            out.append(v + t * w)
    out.append(pts[-1])
    return np.array(out, dtype=float)


def _lead(
    p0: NDArray[np.float64],
    heading: float,
    nxt: NDArray[np.float64],
    d: float,
    scale: float = 1.0,
) -> NDArray[np.float64]:
    """A lead point ``d`` (m) along ``heading`` from ``p0``, offset toward ``nxt``.

    With the lead exactly on the heading line the rest-to-rest spline can meet the heading only if
    the velocity at the lead point is parallel to it, which the times often cannot achieve; a
    lateral offset of d·tan(φ/2) toward the next point (φ: the angle between the heading and the
    direction to it, offset at most d/2) leaves the times room to meet the heading.
    """
    h = np.array([math.cos(heading), math.sin(heading)])
    n = np.array([-h[1], h[0]])
    rel = np.asarray(nxt, dtype=float) - p0
    phi = math.atan2(float(np.dot(rel, n)), float(np.dot(rel, h)))
    lateral = scale * d * math.tan(float(np.clip(phi / 2.0, -1.2, 1.2)))
    lateral = float(np.clip(lateral, -d / 2, d / 2))
    return p0 + d * h + lateral * n


def relead(
    points: NDArray[np.float64], start_heading: float, goal_heading: float | None, lead_m: float
) -> NDArray[np.float64]:
    """Re-place the lead points (index 1, and -2 with a goal heading) for their new neighbours."""
    pts = np.array(points, dtype=float)
    n_lead = 2 if goal_heading is not None else 1
    if len(pts) < 2 + n_lead + 1:
        return pts
    d = min(lead_m, 0.4 * math.dist(pts[0], pts[2]))
    pts[1] = _lead(pts[0], start_heading, pts[2], d)
    if goal_heading is not None:
        d = min(lead_m, 0.4 * math.dist(pts[-1], pts[-3]))
        pts[-2] = _lead(pts[-1], goal_heading + math.pi, pts[-3], d)
    return pts


def lead_points(
    search: Search, start: tuple[float, float, float], goal: Pose
) -> NDArray[np.float64]:
    """Start, two lead-out points along the start heading, two lead-in points (if a goal
    heading), goal: the lead fix (:mod:`planner.timing.leads`) slides them sideways so that the
    spline leaves and arrives along the headings with zero curvature."""
    lead = min(search.settings.lead_m, 0.15 * math.dist(start[:2], goal[:2]))
    s0, g0 = np.array(start[:2], dtype=float), np.array(goal[:2], dtype=float)
    pts = [s0, _lead(s0, start[2], g0, lead), _lead(s0, start[2], g0, 2.0 * lead)]
    if goal[2] is not None:
        back = goal[2] + math.pi
        pts += [_lead(g0, back, s0, 2.0 * lead), _lead(g0, back, s0, lead)]
    pts.append(g0)
    return dedupe(np.array(pts, dtype=float))


def dedupe(points: NDArray[np.float64], tol: float = 0.05) -> NDArray[np.float64]:
    """Drop interior points closer than ``tol`` (m) to the previous kept one or to the goal."""
    keep = [points[0]]
    for p in points[1:-1]:
        if math.dist(p, keep[-1]) > tol and math.dist(p, points[-1]) > tol:
            keep.append(p)
    keep.append(points[-1])
    return np.array(keep, dtype=float)


def _split_legs(points: NDArray[np.float64], max_leg_m: float) -> NDArray[np.float64]:
    out = [points[0]]
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(math.dist(a, b) / max_leg_m))
        for k in range(1, n):
            out.append(a + (b - a) * k / n)
        out.append(b)
    return np.array(out, dtype=float)
