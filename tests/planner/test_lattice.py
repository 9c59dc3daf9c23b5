"""Lattice seed paths: Dubins lengths against closed forms, collision-free paths of bounded
curvature from pose to pose (checked with independent shapely footprints), enclosed goals are a
quick clear error, and a real cell route passes the dense feasibility and collision checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from fleet.layout import load_layout
from planner.errors import UnreachableGoalError
from planner.geometry.collision import check_trajectory
from planner.geometry.dubins import dubins_paths, shortest_dubins
from planner.geometry.world import CircleObstacle, PolygonObstacle, World
from planner.search.lattice import LatticePlanner, LatticeSettings
from planner.search.lattice_seed import seed_arcs, seed_points
from planner.search.lower_bound import lower_bound
from planner.search.passing_points import insert_arc
from planner.search.pipeline import route_through_lattice
from planner.timing.feasibility import check_feasibility
from planner.timing.min_time import PlannerSettings
from planner.vehicle.parameters import Vehicle

V = Vehicle()
CELL = Path(__file__).resolve().parents[2] / "layouts" / "fmc-cell.yaml"


@pytest.mark.parametrize(
    ("goal", "radius", "length", "word"),
    [
        ((5.0, 0.0, 0.0), 2.0, 5.0, None),  # straight ahead
        ((2.0, 2.0, math.pi / 2), 2.0, math.pi, "L"),  # quarter circle left: πR/2
        ((3.0, -3.0, -math.pi / 2), 3.0, 1.5 * math.pi, "R"),  # quarter circle right
        ((2.0, 5.0, math.pi / 2), 2.0, math.pi + 3.0, "LS"),  # quarter circle, then 3 m straight
        ((0.0, 4.0, math.pi), 2.0, 2.0 * math.pi, "L"),  # U-turn: half circle, πR
    ],
)
def test_dubins_lengths_match_hand_computed_cases(goal, radius, length, word) -> None:
    p = shortest_dubins((0.0, 0.0, 0.0), goal, radius)
    assert p.length_m == pytest.approx(length, abs=1e-9)
    if word is not None:
        nonzero = "".join(c for c, s in zip(p.word, p.segments_m, strict=True) if s > 1e-9)
        assert nonzero == word
    poses, _ = p.sample(0.1)
    assert np.allclose(poses[-1, :2], goal[:2], atol=1e-9)
    assert math.cos(poses[-1, 2] - goal[2]) == pytest.approx(1.0)


def test_dubins_paths_end_at_the_goal_and_respect_the_radius() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        s, g = tuple(rng.uniform(-6, 6, 3)), tuple(rng.uniform(-6, 6, 3))
        paths = dubins_paths(s, g, 1.7)
        assert paths  # some word always connects two poses
        poses, _ = paths[0].sample(0.05)
        assert np.allclose(poses[-1, :2], g[:2], atol=1e-6)
        step = np.hypot(*np.diff(poses[:, :2], axis=0).T)
        turn = np.abs(np.diff(poses[:, 2]))
        assert np.all(turn <= 1.001 * step / 1.7 + 1e-9)  # chord slightly shorter than arc
        # Never longer than the straight-line distance plus two full circles.
        assert paths[0].length_m <= math.dist(s[:2], g[:2]) + 4 * math.pi * 1.7 + 1e-9


def _footprint(x: float, y: float, psi: float) -> Polygon:
    """The body rectangle, built here independently of planner.geometry.collision."""
    front, rear, hw = V.length_m - V.cg_to_rear_end_m, V.cg_to_rear_end_m, V.width_m / 2
    c, s = math.cos(psi), math.sin(psi)
    local = [(-rear, -hw), (front, -hw), (front, hw), (-rear, hw)]
    return Polygon([(x + c * u - s * v, y + s * u + c * v) for u, v in local])


def test_lattice_path_is_free_pose_to_pose_and_never_too_tight() -> None:
    box = PolygonObstacle("box", ((14, 4), (20, 4), (20, 16), (14, 16)))
    pillar = CircleObstacle("pillar", (26.0, 12.0), 0.5)
    world = World((0, 0, 36, 20), (box, pillar), clearance_m=0.1)
    lp = LatticePlanner(world, V)
    start, goal = (3.0, 10.0, math.pi / 2), (31.0, 10.0, -math.pi / 2)
    path = lp.plan(start, goal)
    p = path.poses
    assert np.allclose(p[0], start)
    assert np.allclose(p[-1, :2], goal[:2], atol=1e-6)
    assert math.cos(p[-1, 2] - goal[2]) == pytest.approx(1.0, abs=1e-9)
    # Curvature from the poses themselves: heading change over arc length.
    step = np.hypot(*np.diff(p[:, :2], axis=0).T)
    radius = 1.3 * V.wheelbase_m / math.tan(V.max_steering_angle_rad)
    assert np.all(np.abs(np.diff(p[:, 2])) <= 1.001 * step / radius + 1e-9)
    assert np.all(step <= 0.25 + 1e-9)
    # Independent check of the footprint at the low-speed body heading.
    floor = Polygon([(0, 0), (36, 0), (36, 20), (0, 20)])
    shapes = [Polygon(box.vertices), pillar.geometry(0.0, quad_segs=64, outer=True)]
    psi = p[:, 2] - np.arctan(V.cg_to_rear_axle_m * path.curvature)
    for (x, y, _), ps in zip(p, psi, strict=True):
        fp = _footprint(x, y, ps)
        assert floor.exterior.distance(fp) >= 0.1 - 1e-9 and floor.contains(fp)
        assert all(fp.distance(o) >= 0.1 - 1e-9 for o in shapes)
    # Seed points lie on the path, start and goal included; insertion keeps arc order.
    pts = seed_points(path, 4.0)
    assert np.allclose(pts[0], p[0, :2]) and np.allclose(pts[-1], p[-1, :2])
    arcs = seed_arcs(path, 4.0)
    k = len(p) // 3
    j = min(int(np.searchsorted(arcs, path.arc_m[k], side="right")) - 1, len(arcs) - 2)
    more = insert_arc(path, arcs, j, (float(p[k, 0]), float(p[k, 1])))
    if more is not None:
        assert np.all(np.diff(more) > 0)


def test_enclosed_goal_is_a_clear_error_without_hanging() -> None:
    walls = (
        PolygonObstacle("s", ((20, 5), (30, 5), (30, 6), (20, 6))),
        PolygonObstacle("n", ((20, 14), (30, 14), (30, 15), (20, 15))),
        PolygonObstacle("w", ((20, 6), (21, 6), (21, 14), (20, 14))),
        PolygonObstacle("e", ((29, 6), (30, 6), (30, 14), (29, 14))),
    )
    world = World((0, 0, 40, 20), walls, clearance_m=0.1)
    lp = LatticePlanner(world, V, LatticeSettings(time_limit_s=5.0))
    # found by the 2-D distance field before the search expands a single pose
    with pytest.raises(UnreachableGoalError, match="enclosed"):
        lp.plan((5.0, 10.0, 0.0), (25.0, 10.0, 0.0))


def test_cell_route_load_to_m1_in_passes_dense_checks() -> None:
    layout = load_layout(CELL)
    world = layout.world()
    start, goal = layout.stations["load"].pose, layout.stations["M1-in"].pose
    r = route_through_lattice(LatticePlanner(world, V), world, V, start, goal, PlannerSettings())
    assert r.ok, r.message
    assert r.min_time is not None and r.min_time.trajectory is not None
    traj = r.min_time.trajectory
    feas = check_feasibility(traj, V, start_heading=start[2], goal_heading=goal[2])
    assert feas.feasible, feas.violated()
    assert not check_trajectory(world, V, traj).collides
    assert np.allclose(traj.points[0], start[:2]) and np.allclose(traj.points[-1], goal[:2])
    assert traj.total_time >= lower_bound(world, V, start[:2], goal[:2]).time_s


def test_planner_derived_for_added_obstacles_decides_collisions_as_its_own() -> None:
    """with_obstacles shares the base's heuristics and patches its distance grid: every
    collision answer must equal that of a planner built on the whole world."""
    layout = load_layout(CELL)
    base = layout.world()
    world = layout.route_world("load", "M1-in", V)
    derived = LatticePlanner(base, V).with_obstacles(world)
    own = LatticePlanner(world, V)
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = world.bounds
    poses = np.column_stack(
        [rng.uniform(x0, x1, 4000), rng.uniform(y0, y1, 4000), rng.uniform(-np.pi, np.pi, 4000)]
    )
    kappa = rng.uniform(-0.3, 0.3, 4000)
    for clearance in (0.0, 0.1, 0.3):
        assert np.array_equal(
            derived.collides(poses, kappa, clearance), own.collides(poses, kappa, clearance)
        )
    # the patched grid never claims more room than there is (a lower bound of the distance)
    pts = poses[:, :2]
    exact = np.array([world.union().distance(Point(p)) for p in pts[:500]])
    edge = np.minimum(
        np.minimum(pts[:500, 0] - x0, x1 - pts[:500, 0]),
        np.minimum(pts[:500, 1] - y0, y1 - pts[:500, 1]),
    )
    assert np.all(
        derived.obstacle_distance(pts[:500, 0], pts[:500, 1]) <= np.minimum(exact, edge) + 1e-9
    )


def test_a_derived_planner_on_a_recycled_grid_is_the_planner_on_a_fresh_one() -> None:
    """A route world's planner takes the distance grid of one collected before (every value is
    rewritten): its grid and its answers are those of a planner built on the whole world,
    whichever pair's grid it took."""
    import gc

    from planner.search import clearance_grid

    layout = load_layout(CELL)
    base = LatticePlanner(layout.world(), V)
    gc.collect()  # planners left by other tests give their grids back first
    clearance_grid._SPARE_GRIDS.clear()
    first = base.with_obstacles(layout.route_world("park-1", "M6-out", V))
    first_grid = first._dist
    del first
    gc.collect()
    assert any(g is first_grid for g in clearance_grid._SPARE_GRIDS[first_grid.shape])
    world = layout.route_world("load", "M1-in", V)
    recycled = base.with_obstacles(world)
    assert recycled._dist is first_grid  # the collected planner's buffer, taken again
    own = LatticePlanner(world, V)
    clearance_grid._SPARE_GRIDS.clear()
    fresh = base.with_obstacles(world)
    assert fresh._dist is not first_grid
    assert np.array_equal(recycled._dist, fresh._dist)
    rng = np.random.default_rng(5)
    x0, y0, x1, y1 = world.bounds
    poses = np.column_stack(
        [rng.uniform(x0, x1, 3000), rng.uniform(y0, y1, 3000), rng.uniform(-np.pi, np.pi, 3000)]
    )
    kappa = rng.uniform(-0.3, 0.3, 3000)
    assert np.array_equal(recycled.collides(poses, kappa, 0.1), own.collides(poses, kappa, 0.1))


def test_distance_grid_collision_test_equals_the_polygon_test() -> None:
    """The grid-accelerated footprint test the dense route check uses gives exactly the answers
    of the shapely polygon test, on random poses and on a trajectory driven through a machine."""
    from planner.geometry.collision import pose_collisions
    from planner.timing.trajectory import Trajectory

    layout = load_layout(CELL)
    world = layout.route_world("load", "M1-in", V)
    grid = LatticePlanner(layout.world(), V).with_obstacles(world)
    rng = np.random.default_rng(11)
    x0, y0, x1, y1 = world.bounds
    poses = np.column_stack(
        [rng.uniform(x0, x1, 3000), rng.uniform(y0, y1, 3000), rng.uniform(-np.pi, np.pi, 3000)]
    )
    for clearance in (0.0, 0.05, 0.2):
        expected = pose_collisions(world, V, poses[:, 0], poses[:, 1], poses[:, 2], clearance)
        assert np.array_equal(grid.body_collisions(poses, poses[:, 2], clearance), expected)
        assert 0 < expected.sum() < expected.size  # both answers occur
        # the yes/no test over short runs of poses (free runs and hit runs both occur)
        straight = np.zeros(3)
        runs = [
            (grid.any_collides(poses[i : i + 3], straight, clearance), expected[i : i + 3].any())
            for i in range(0, 1500, 3)
        ]
        assert all(fast == slow for fast, slow in runs)
        assert {fast for fast, _ in runs} == {True, False}
    # a straight drive across the whole floor hits something; its report is the same either way
    y = 0.5 * (y0 + y1)
    traj = Trajectory.from_points(
        np.array([[x0 + 2.0, y], [0.5 * (x0 + x1), y], [x1 - 2.0, y]]), np.array([6.0, 6.0])
    )
    plain = check_trajectory(world, V, traj)
    fast = check_trajectory(world, V, traj, pose_test=grid.body_collisions)
    assert plain.collides and fast.collides
    assert (plain.first_index, plain.first_obstacle) == (fast.first_index, fast.first_obstacle)
