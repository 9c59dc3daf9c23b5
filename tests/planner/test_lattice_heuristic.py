"""The heading-aware lattice heuristic and the straight station leads, against independent
references.

- :class:`planner.search.lattice_heuristic.HeadingField` in an empty world against the Euclidean
distance
  (straight behind the goal) and the closed-form Dubins length (just ahead of it: a full loop);
  a goal walled in is out of reach (inf), the same goal behind a door is not.
- The lattice search into a dock-like slot 0.3 m wider than the body on each side: few expansions
  and every pose free by a shapely check of a footprint built here (the goal footprint turned by
  the sideslip angle of the tightest arc would hit the dock, the bug of a rounding-error final
  arc), and a full route to that dock passes the dense feasibility and collision checks.
- :meth:`planner.geometry.dubins.DubinsPath.sample` gives curvature 0 on a straight whose words
carry
  rounding-error arcs.
- :func:`planner.search.lattice_route.plan_with_straight_leads` leaves and meets the headings along
  straights of ``2 lead_m``, and :func:`planner.search.lattice_seed.seed_points` puts the lead
  points there.
- A dock 5 m from a wall, entered on the search's arc with no room for a straight before it: the
  path still leaves along its straight, within half the expansion budget (dimensions checked).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon, box

from fleet.layout import load_layout
from planner.errors import SearchLimitError
from planner.geometry.collision import check_trajectory
from planner.geometry.dubins import DubinsPath, Pose3, dubins_paths
from planner.geometry.world import PolygonObstacle, World
from planner.search.lattice import (
    LatticePath,
    LatticePlanner,
    LatticeSettings,
    NoLatticePathError,
)
from planner.search.lattice_heuristic import HeadingField, HeadingGraph, _state_index
from planner.search.lattice_route import (
    _leads_reachable,
    plan_with_straight_leads,
    straight_lead_path,
)
from planner.search.lattice_seed import seed_points
from planner.search.pipeline import PipelineSettings
from planner.search.route import plan_route
from planner.timing.feasibility import check_feasibility
from planner.vehicle.parameters import Vehicle

V = Vehicle()
R_MIN = V.wheelbase_m / math.tan(V.max_steering_angle_rad)  # L / tan(δ_max), m
# The arc radii the lattice searches with: LatticeSettings' default and the route pipeline's.
FACTORS = (1.3, 1.6, 2.0)
CELL = 0.5  # LatticeSettings.heading_field_cell_m
BINS = 36  # LatticeSettings.heading_field_bins
CLEAR = 0.1
NEED = V.width_m / 2.0 + CLEAR  # what the planner passes as need_m
FLOOR = (0.0, 0.0, 40.0, 30.0)
GOAL_XY = (20.25, 15.25)  # a cell centre of the coarse grid


def _rect(name: str, x0: float, y0: float, x1: float, y1: float) -> PolygonObstacle:
    return PolygonObstacle(name, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def _free_distance(
    world: World,
) -> Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]:
    """Exact distance (m) from points to the polygons and the floor edge (shapely, not the grid)."""
    x0, y0, x1, y1 = world.bounds
    union = shapely.union_all([Polygon(o.vertices) for o in world.polygons])

    def distance(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        edge = np.minimum(np.minimum(x - x0, x1 - x), np.minimum(y - y0, y1 - y))
        if union.is_empty:
            return np.asarray(edge, dtype=float)
        return np.asarray(np.minimum(edge, shapely.distance(shapely.points(x, y), union)))

    return distance


def _field(world: World, factor: float, goal: tuple[float, float, float]) -> HeadingField:
    return HeadingField(
        world.bounds,
        _free_distance(world),
        NEED,
        factor * R_MIN,
        goal,
        cell_m=CELL,
        n_headings=BINS,
    )


# --- HeadingField -------------------------------------------------------------------------------


@pytest.mark.parametrize("factor", FACTORS)
@pytest.mark.parametrize("heading_deg", [0, 90, 180, 270])
def test_heading_field_straight_behind_the_goal_is_about_the_euclidean_distance(
    factor: float, heading_deg: int
) -> None:
    """On the goal heading's line, a distance the coarse straight moves span exactly."""
    gth = math.radians(heading_deg)
    hf = _field(World(FLOOR, (), CLEAR), factor, (*GOAL_XY, gth))
    step_cells = round(factor * R_MIN * 2.0 * math.pi / BINS / CELL)  # cells per straight move
    d = math.ceil(6.0 / (step_cells * CELL)) * step_cells * CELL  # about 6 m
    got = hf.distance(GOAL_XY[0] - d * math.cos(gth), GOAL_XY[1] - d * math.sin(gth), gth)
    assert abs(got - d) <= 2.0 * CELL + 0.25 * d, (d, got)


def test_heading_field_straight_behind_the_goal_at_every_distance() -> None:
    """Every distance from 1 to 12 m on the goal heading's line, also at 45 degrees (with 10
    degree bins the snapped diagonal moves reach the goal cell)."""
    world = World(FLOOR, (), CLEAR)
    bad = []
    for factor in FACTORS:
        for heading_deg in (0, 90, 45):
            gth = math.radians(heading_deg)
            hf = _field(world, factor, (*GOAL_XY, gth))
            for d in np.arange(1.0, 12.01, CELL):
                x, y = GOAL_XY[0] - d * math.cos(gth), GOAL_XY[1] - d * math.sin(gth)
                got = hf.distance(x, y, gth)
                if not abs(got - d) <= 2.0 * CELL + 0.25 * d:
                    bad.append((factor, heading_deg, float(d), round(got, 2)))
    assert not bad, f"(radius factor, heading deg, d, field) far from d: {bad}"


@pytest.mark.parametrize("factor", FACTORS)
@pytest.mark.parametrize("heading_deg", [0, 90, 210])
def test_heading_field_just_ahead_of_the_goal_loops_round(factor: float, heading_deg: int) -> None:
    """1.5 m ahead facing the goal heading: a forward path turns a full circle (Dubins)."""
    gth = math.radians(heading_deg)
    goal = (*GOAL_XY, gth)
    hf = _field(World(FLOOR, (), CLEAR), factor, goal)
    radius = factor * R_MIN
    pose = (GOAL_XY[0] + 1.5 * math.cos(gth), GOAL_XY[1] + 1.5 * math.sin(gth), gth)
    dubins = dubins_paths(pose, goal, radius)[0].length_m
    assert dubins >= 2.0 * math.pi * radius - 1e-9  # the reference itself loops round
    got = hf.distance(*pose)
    assert got >= 0.9 * 2.0 * math.pi * radius, (got, 2.0 * math.pi * radius)
    assert abs(got - dubins) <= 0.25 * dubins, (got, dubins)


def _ring(door: bool) -> tuple[PolygonObstacle, ...]:
    """Walls 0.5 m thick round x in [12, 28], y in [8, 22]; with a 4 m door in the west wall."""
    walls = [
        _rect("south", 11.5, 7.5, 28.5, 8.0),
        _rect("north", 11.5, 22.0, 28.5, 22.5),
        _rect("east", 28.0, 8.0, 28.5, 22.0),
    ]
    if door:
        walls += [_rect("west-a", 11.5, 8.0, 12.0, 13.0), _rect("west-b", 11.5, 17.0, 12.0, 22.0)]
    else:
        walls.append(_rect("west", 11.5, 8.0, 12.0, 22.0))
    return tuple(walls)


@pytest.mark.parametrize("factor", [1.3, 1.6])
def test_heading_field_walled_in_goal_is_unreachable_but_not_behind_a_door(factor: float) -> None:
    goal = (*GOAL_XY, 0.0)
    outside = [(5.0, 15.0, 0.0), (5.0, 15.0, math.pi), (35.0, 4.0, math.pi / 2), (20.0, 26.0, 1.0)]
    closed = _field(World(FLOOR, _ring(door=False), CLEAR), factor, goal)
    assert all(closed.distance(*p) == math.inf for p in outside)
    assert math.isfinite(closed.distance(GOAL_XY[0] - 3.0, GOAL_XY[1], 0.0))  # inside: reachable
    open_ = _field(World(FLOOR, _ring(door=True), CLEAR), factor, goal)
    for p in outside:
        got = open_.distance(*p)
        assert math.isfinite(got)
        # Through the door at x = 12 m: at least the way to the door and on to the goal.
        via_door = math.hypot(p[0] - 12.0, p[1] - 15.0) + (GOAL_XY[0] - 12.0)
        assert got >= 0.75 * via_door, (p, got, via_door)


def _body_graph(world: World, offsets: tuple[float, ...]) -> HeadingGraph:
    return HeadingGraph(
        world.bounds, _free_distance(world), NEED, 1.6 * R_MIN, CELL, BINS, offsets_m=offsets
    )


def _state(graph: HeadingGraph, x: float, y: float, th: float) -> tuple[int, int, int]:
    _, nx, nh = graph.shape
    i = _state_index(graph.bounds, graph.shape, graph.cell_m, x, y, th)
    k = i % nh
    iy, ix = divmod(i // nh, nx)
    return iy, ix, k


def test_coarse_state_of_every_free_pose_is_free() -> None:
    """Optimistic: a coarse state that some free footprint pose lies in is free (poses drawn at
    random among pillars and walls, freedom by a shapely test of the body built here)."""
    world = World(
        FLOOR,
        (
            _rect("wall", 10.0, 0.0, 11.0, 18.0),
            _rect("block", 20.0, 8.0, 26.0, 12.0),
            _rect("pillar", 30.0, 20.0, 30.6, 20.6),
        ),
        CLEAR,
    )
    graph = _body_graph(world, LatticePlanner(world, V)._axis_offsets)
    rng = np.random.default_rng(5)
    checked = 0
    for x, y, th in zip(
        rng.uniform(0, 40, 3000), rng.uniform(0, 30, 3000), rng.uniform(-4, 4, 3000), strict=True
    ):
        if _is_free(world, float(x), float(y), float(th)):
            checked += 1
            assert graph.free_states[_state(graph, float(x), float(y), float(th))], (x, y, th)
    assert checked > 1500


def test_coarse_state_knows_the_body_length() -> None:
    """CG 1.2 m before a wall, facing it: the nose (1.6 m ahead of the CG) is in the wall, so the
    state is blocked by the discs along the body; a disc at the CG alone calls it free, and so
    does the state facing away."""
    world = World(FLOOR, (_rect("wall", 20.0, 0.0, 21.0, 30.0),), CLEAR)
    pose_x, pose_y = 20.0 - 1.2, 15.25
    assert not _is_free(world, pose_x, pose_y, 0.0) and _is_free(world, pose_x, pose_y, math.pi)
    body = _body_graph(world, LatticePlanner(world, V)._axis_offsets)
    cg_only = _body_graph(world, (0.0,))
    assert not body.free_states[_state(body, pose_x, pose_y, 0.0)]
    assert body.free_states[_state(body, pose_x, pose_y, math.pi)]
    assert cg_only.free_states[_state(cg_only, pose_x, pose_y, 0.0)]


# --- the lattice search into a dock ---------------------------------------------------------------

FRONT, REAR, HALF_W = V.length_m - V.cg_to_rear_end_m, V.cg_to_rear_end_m, V.width_m / 2.0
DOCK_GOAL = (24.0, 10.0, 0.0)  # docked pose, facing east into the slot
GAP = 0.3  # between the docked footprint's sides (and front) and the dock


def _dock_world() -> World:
    gx, gy, _ = DOCK_GOAL
    x0, x1 = gx - 2.5, gx + FRONT + GAP + 1.0
    return World(
        (0.0, 0.0, 30.0, 20.0),
        (
            _rect("dock-n", x0, gy + HALF_W + GAP, x1, gy + HALF_W + GAP + 1.5),
            _rect("dock-s", x0, gy - HALF_W - GAP - 1.5, x1, gy - HALF_W - GAP),
            _rect("dock-back", gx + FRONT + GAP, gy - HALF_W - GAP, x1, gy + HALF_W + GAP),
        ),
        CLEAR,
    )


def _body(x: float, y: float, psi: float) -> Polygon:
    """The body rectangle from the vehicle's dimensions (independent of
    planner.geometry.collision)."""
    c, s = math.cos(psi), math.sin(psi)
    local = [(-REAR, -HALF_W), (FRONT, -HALF_W), (FRONT, HALF_W), (-REAR, HALF_W)]
    return Polygon([(x + c * u - s * v, y + s * u + c * v) for u, v in local])


def _is_free(world: World, x: float, y: float, psi: float) -> bool:
    body = _body(x, y, psi)
    inner = box(*world.bounds).buffer(-world.clearance_m, join_style="mitre")
    if not inner.covers(body):
        return False
    return all(
        Polygon(o.vertices).distance(body) >= world.clearance_m - 1e-9 for o in world.polygons
    )


def test_dock_is_tight_enough_to_catch_a_turned_goal_footprint() -> None:
    """The scenario's premise: docked along the slot it is free, turned by the sideslip angle of
    the search's arc (what a nonzero final curvature gives) it is not."""
    world = _dock_world()
    gx, gy, gth = DOCK_GOAL
    beta = math.atan(V.cg_to_rear_axle_m / (LatticeSettings().radius_factor * R_MIN))
    assert _is_free(world, gx, gy, gth)
    assert not _is_free(world, gx, gy, gth + beta)
    assert not _is_free(world, gx, gy, gth - beta)


@pytest.mark.parametrize(
    "start",
    [
        (12.0, 17.0, 0.0),
        (15.0, 4.0, math.pi / 2),
        (10.0, 10.0, math.pi),
        (18.0, 10.0, -math.pi / 2),
    ],
)
def test_lattice_search_into_the_dock_is_quick_and_free(start: tuple[float, float, float]) -> None:
    world = _dock_world()
    lp = LatticePlanner(world, V)
    path = lp.plan(start, DOCK_GOAL)
    assert path.expansions < 300
    p, k = path.poses, path.curvature
    assert np.allclose(p[0], start)
    assert np.allclose(p[-1, :2], DOCK_GOAL[:2], atol=1e-9)
    steps = np.hypot(*np.diff(p[:, :2], axis=0).T)
    assert steps.max() <= LatticeSettings().check_step_m + 1e-9  # dense enough to check
    assert np.all(np.abs(k) <= 1.0 / (LatticeSettings().radius_factor * R_MIN) + 1e-9)
    psi = p[:, 2] - np.arctan(V.cg_to_rear_axle_m * k)
    # At rest at the goal the body lies along the goal heading.
    assert math.cos(psi[-1] - DOCK_GOAL[2]) == pytest.approx(1.0, abs=1e-12)
    blocked = [i for i in range(len(p)) if not _is_free(world, p[i, 0], p[i, 1], psi[i])]
    assert not blocked, p[blocked]


def test_heading_field_is_what_makes_the_dock_search_quick() -> None:
    """Across the dock mouth: the 2-D field and Dubins lengths alone flood the headings."""
    world = _dock_world()
    start = (18.0, 10.0, -math.pi / 2)
    with_field = LatticePlanner(world, V).plan(start, DOCK_GOAL).expansions
    off = LatticeSettings(heading_field_weight=0.0)
    without = LatticePlanner(world, V, off).plan(start, DOCK_GOAL).expansions
    assert with_field < 300 and without > 2 * with_field, (with_field, without)


def test_route_into_the_dock_is_feasible_and_collision_free() -> None:
    world = _dock_world()
    start = (12.0, 17.0, 0.0)
    r = plan_route(world, V, start, DOCK_GOAL)
    assert r.ok, r.message
    traj = r.require()
    assert np.allclose(traj.points[0], start[:2]) and np.allclose(traj.points[-1], DOCK_GOAL[:2])
    feas = check_feasibility(traj, V, start_heading=start[2], goal_heading=DOCK_GOAL[2])
    assert feas.feasible, feas.violated()
    assert feas.worst["goal_heading"] < 0.01 and feas.worst["start_heading"] < 0.01
    assert not check_trajectory(world, V, traj).collides
    # A route takes at least the straight distance at the top speed.
    assert traj.total_time >= math.dist(start[:2], DOCK_GOAL[:2]) / V.max_speed_mps


# --- Dubins samples on a straight ---------------------------------------------------------------


def test_dubins_sample_on_a_straight_with_rounding_error_arcs_has_zero_curvature() -> None:
    radius = 1.3 * R_MIN
    tiny = []
    for th in np.linspace(-3.0, 3.0, 31):
        for d in (3.0, 5.0, 7.3):
            s = (1.0, 2.0, float(th))
            g = (1.0 + d * math.cos(th), 2.0 + d * math.sin(th), float(th))
            path = dubins_paths(s, g, radius)[0]
            arcs = [m for w, m in zip(path.word, path.segments_m, strict=True) if w != "S"]
            if any(0.0 < m < 1e-6 for m in arcs):
                tiny.append((path, g))
    assert tiny  # the premise: some shortest words carry rounding-error arcs
    # And one built by hand: a 5e-7 m final left arc.
    hand = DubinsPath((0.0, 0.0, 0.4), "LSL", (0.0, 4.0, 5e-7), radius)
    tiny.append((hand, (4.0 * math.cos(0.4), 4.0 * math.sin(0.4), 0.4)))
    for path, g in tiny:
        poses, curv = path.sample(0.25)
        assert np.all(curv == 0.0), (path, curv)
        assert np.allclose(poses[-1, :2], g[:2], atol=1e-6)
        # Every sample on the line, at the start heading.
        x0, y0, th = path.start
        off = -(poses[:, 0] - x0) * math.sin(th) + (poses[:, 1] - y0) * math.cos(th)
        assert np.allclose(off, 0.0, atol=1e-6)
        assert np.allclose(poses[:, 2], th, atol=1e-6)


# --- straight leads and their seed points -------------------------------------------------------

LEAD = 1.0
LEAD_CASES = [
    ((5.0, 5.0, 0.0), (33.0, 24.0, math.pi / 2)),
    ((6.0, 20.0, -math.pi / 2), (30.0, 8.0, math.pi)),
    ((8.0, 8.0, 0.7), (30.0, 20.0, -2.5)),
]


def _on_straight(path: LatticePath, sel: NDArray[np.bool_], x: float, y: float, th: float) -> None:
    """The selected poses lie on the line through (x, y) along th, facing th, curvature 0."""
    p = path.poses[sel]
    off = -(p[:, 0] - x) * math.sin(th) + (p[:, 1] - y) * math.cos(th)
    assert np.allclose(off, 0.0, atol=1e-9)
    assert np.allclose(np.cos(p[:, 2] - th), 1.0, atol=1e-12)


@pytest.mark.parametrize(("start", "goal"), LEAD_CASES)
def test_straight_leads_leave_and_meet_the_headings_along_straights(
    start: tuple[float, float, float], goal: tuple[float, float, float]
) -> None:
    world = World(FLOOR, (), CLEAR)
    path, used = plan_with_straight_leads(LatticePlanner(world, V), start, goal, LEAD)
    assert used
    arc, total = path.arc_m, path.length_m
    assert np.allclose(path.poses[0], start) and np.allclose(path.poses[-1, :2], goal[:2])
    assert math.cos(path.poses[-1, 2] - goal[2]) == pytest.approx(1.0, abs=1e-12)
    assert total >= math.dist(start[:2], goal[:2])
    head = arc <= 2.0 * LEAD + 1e-9
    tail = arc >= total - 2.0 * LEAD - 1e-9
    _on_straight(path, head, *start)
    _on_straight(path, tail, *goal)
    # The straights span 2 lead_m: their poses reach that far along the lines.
    assert path.poses[head][-1, :2] == pytest.approx(
        [start[0] + 2.0 * LEAD * math.cos(start[2]), start[1] + 2.0 * LEAD * math.sin(start[2])]
    )
    assert path.poses[tail][0, :2] == pytest.approx(
        [goal[0] - 2.0 * LEAD * math.cos(goal[2]), goal[1] - 2.0 * LEAD * math.sin(goal[2])]
    )
    # Inside the straights the curvature is 0 (the joints may carry the middle path's).
    inner = (arc < 2.0 * LEAD - 1e-9) | (arc > total - 2.0 * LEAD + 1e-9)
    assert np.all(path.curvature[inner] == 0.0)
    steps = np.diff(arc)
    assert steps.min() > 0.0 and steps.max() <= LatticeSettings().check_step_m + 1e-9
    assert np.allclose(
        arc, np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(path.poses[:, :2], axis=0).T))))
    )


def test_seed_points_put_lead_points_one_and_two_lead_m_from_each_end() -> None:
    world = World(FLOOR, (), CLEAR)
    lp = LatticePlanner(world, V)
    bad = []
    cases = [*LEAD_CASES, *(((10.0, 10.0, th), (30.0, 20.0, -th)) for th in (0.3, 1.2, 2.6))]
    for start, goal in cases:
        path, used = plan_with_straight_leads(lp, start, goal, LEAD)
        assert used
        pts = seed_points(path, 4.0, 0.5, LEAD, leads=2)
        us = np.array([math.cos(start[2]), math.sin(start[2])])
        ug = np.array([math.cos(goal[2]), math.sin(goal[2])])
        s, g = np.array(start[:2]), np.array(goal[:2])
        expected = [s, s + LEAD * us, s + 2 * LEAD * us, g - 2 * LEAD * ug, g - LEAD * ug, g]
        got = [pts[0], pts[1], pts[2], pts[-3], pts[-2], pts[-1]]
        err = [float(np.hypot(*(a - b))) for a, b in zip(expected, got, strict=True)]
        if max(err) > 1e-6:
            bad.append((start[2], goal[2], [round(e, 3) for e in err]))
    assert not bad, f"(start heading, goal heading, errors of the 6 end points in m): {bad}"


# --- a dock with room for its approach arc, not for a straight before it ------------------------

WALL_X = 13.0  # the wall east of a dock entered heading west at x = 8


class _CountingPlanner(LatticePlanner):
    """Counts the expansions of every search (shared by the copies the route stage makes)."""

    spent: list[int]

    def plan(self, start: Pose3, goal: tuple[float, float, float | None]) -> LatticePath:
        try:
            path = super().plan(start, goal)
        except SearchLimitError:
            self.spent.append(self.settings.max_expansions)
            raise
        self.spent.append(path.expansions)
        return path


def test_a_dock_without_room_for_a_straight_approach_still_leaves_along_one() -> None:
    """Entered heading west 5 m from a wall: the tightest search arc (radius 1.3 R_min) fits
    between them, a straight of 1 or 2 m before the dock does not (its arc would reach past
    x = 8 + lead + 1.3 R_min + half the width > WALL_X). The route still leaves along its straight
    and the failed variants cost at most half the budget."""
    world = World((0.0, 0.0, 40.0, 30.0), (_rect("wall", WALL_X, 3.0, 15.0, 27.0),), CLEAR)
    goal = (8.0, 15.0, math.pi)
    reach = 1.3 * R_MIN + V.width_m / 2.0 + CLEAR
    assert goal[0] + reach < WALL_X < goal[0] + 1.0 + reach  # the premise, from the dimensions
    planner = _CountingPlanner(world, V)
    planner.spent = []
    settings = PipelineSettings()
    start = (4.0, 3.0, 0.0)
    path = straight_lead_path(planner, start, goal, settings)
    lead = settings.straight_m
    head = path.arc_m <= lead + 1e-9
    _on_straight(path, head, *start)
    assert np.allclose(path.poses[-1, :2], goal[:2], atol=1e-9)
    assert math.cos(path.poses[-1, 2] - goal[2]) == pytest.approx(1.0, abs=1e-12)
    psi = path.poses[:, 2] - np.arctan(V.cg_to_rear_axle_m * path.curvature)
    blocked = [i for i in range(len(path.poses)) if not _is_free(world, *path.poses[i, :2], psi[i])]
    assert not blocked
    assert sum(planner.spent) <= settings.max_expansions // 2 + path.expansions, planner.spent


@pytest.mark.parametrize(("wall_x", "free"), [(13.0, False), (18.0, True)])
def test_lead_end_reach_against_a_wall_ahead(wall_x: float, free: bool) -> None:
    """From (10, 15) heading east, 5 m on any path of curvature at most 1/R: the heading stays
    within 5/R rad of east, so the CG gains at least 5·cos(5/R) in x and the nose, FRONT ahead,
    FRONT·cos(5/R) more. A wall nearer than that is hit on every way; one beyond the straight's
    nose (10 + 5 + FRONT) plus the clearance is not hit on the straight."""
    radius = 1.6 * R_MIN
    world = World(FLOOR, (_rect("wall", wall_x, 0.0, wall_x + 1.0, 30.0),), CLEAR)
    planner = LatticePlanner(world, V).with_radius_factor(1.6)
    least_nose = 10.0 + (5.0 + FRONT) * math.cos(5.0 / radius)
    if free:
        assert 10.0 + 5.0 + FRONT + CLEAR < wall_x
    else:
        assert least_nose > wall_x - CLEAR  # the premise, from the dimensions
    assert _leads_reachable(planner, (10.0, 15.0, 0.0), None) is free


def test_a_station_pose_the_radius_cannot_enter_costs_no_search() -> None:
    """A goal pose facing west with a wall behind it: coming into it means driving its last 5 m
    from the east, and backward from it (heading within 5/R of west) the rear end gains at
    least (5 + REAR)·cos(5/R) in x, into the wall. The variant without a straight before the
    goal is refused before any search."""
    radius = 1.6 * R_MIN
    goal = (18.0, 15.0, math.pi)
    wall_x = goal[0] + (5.0 + REAR) * math.cos(5.0 / radius)
    world = World(FLOOR, (_rect("wall", wall_x, 0.0, wall_x + 1.0, 30.0),), CLEAR)
    assert _is_free(world, *goal)
    planner = _CountingPlanner(world, V).with_radius_factor(1.6)
    planner.spent = []
    assert not _leads_reachable(planner, (7.0, 15.0, 0.0), goal)
    try:
        path, _ = plan_with_straight_leads(
            planner, (5.0, 15.0, 0.0), goal, 1.0, fallback=False, ends=(True, False)
        )
    except NoLatticePathError:
        path = None
    assert path is None and planner.spent == []


def test_a_wider_radius_that_cannot_enter_the_goal_pose_is_refused_before_its_direct_search() -> (
    None
):
    """The same goal and wall: at the wider radius every variant with straights is refused
    before its search, and the direct pose-to-pose search, the wider radius's last try, would
    spend its whole budget (it cannot reach the goal pose): it is refused by the reach test too,
    and the next radius is tried."""
    radius = 1.6 * R_MIN
    goal = (18.0, 15.0, math.pi)
    wall_x = goal[0] + (5.0 + REAR) * math.cos(5.0 / radius)
    world = World(FLOOR, (_rect("wall", wall_x, 0.0, wall_x + 1.0, 30.0),), CLEAR)
    planner = _CountingPlanner(world, V).with_radius_factor(1.6)
    planner.spent = []
    with pytest.raises(NoLatticePathError, match="station poses"):
        straight_lead_path(planner, (5.0, 15.0, 0.0), goal, PipelineSettings(), wider=True)
    assert planner.spent == []


# --- the snug field ------------------------------------------------------------------------------

PAPER_SITE = Path(__file__).resolve().parents[2] / "layouts" / "paper-site.yaml"


def test_the_snug_field_shuts_a_gap_the_search_cannot_thread() -> None:
    """Paper site: 2 m between the laboratory's east wall (x = 88) and the floor edge: the body
    (1.23 m) with the search's clearance (0.2 m a side) leaves 0.37 m of play. To ex1-start,
    the optimistic field leads down that gap (its states heading south there are finite); the
    snug one (the search's own clearance, a quarter cell of slack) has no way through it and
    reads the way round, west of the laboratory: longer from ex2-goal."""
    layout = load_layout(PAPER_SITE)
    planner = LatticePlanner(layout.world(), V).with_radius_factor(1.6)
    gx, gy, gth = layout.stations["ex1-start"].pose
    loose = planner._heading_field(gx, gy, gth, snug=False)
    snug = planner._heading_field(gx, gy, gth, snug=True)
    assert loose is not None and snug is not None
    in_gap = [(x, 40.0, 1.5 * math.pi) for x in (88.75, 89.25)]
    assert all(math.isfinite(loose.distance(*p)) for p in in_gap)
    assert not any(math.isfinite(snug.distance(*p)) for p in in_gap)
    sx, sy, sth = layout.stations["ex2-goal"].pose
    assert snug.distance(sx, sy, sth) > loose.distance(sx, sy, sth)


def test_a_search_is_not_drawn_into_a_gap_it_cannot_thread() -> None:
    """Paper site ex2-goal -> ex1-start: guided by the optimistic field alone, the search floods
    the poses before that gap (over 7,000 expansions for the direct search); with the snug field
    first, about 200 (budgets in expansions, not time). Both paths go west of the laboratory and
    are free."""
    layout = load_layout(PAPER_SITE)
    start, goal = layout.stations["ex2-goal"].pose, layout.stations["ex1-start"].pose
    paths = {}
    for snug in (True, False):
        settings = LatticeSettings(radius_factor=1.6, time_limit_s=3600.0, heading_field_snug=snug)
        planner = LatticePlanner(layout.world(), V, settings)
        paths[snug] = path = planner.plan(start, goal)
        assert not planner.collides(path.poses, path.curvature, layout.world().clearance_m).any()
        assert np.max(path.poses[:, 0]) < 88.0  # not through the gap
    assert paths[True].expansions <= 600, paths[True].expansions
    assert paths[False].expansions >= 4 * paths[True].expansions, paths[False].expansions
