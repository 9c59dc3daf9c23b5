"""Collision predicates on hand-computed cases, and against a brute-force shapely reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from planner.geometry.collision import (
    FLOOR,
    Footprint,
    check_trajectory,
    first_collision,
    pose_collisions,
    pose_obstacles,
)
from planner.geometry.world import CircleObstacle, PolygonObstacle, World
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import Vehicle

V = Vehicle()
FP = Footprint.of(V)
EPS = 1e-3


def test_footprint_geometry_from_vehicle() -> None:
    # Rear end 1.055 m behind the CG, front end length - 1.055 ahead, half the width each side.
    corners = FP.corners(0.0, 0.0, 0.0)[0]
    np.testing.assert_allclose(corners.min(axis=0), [-1.055, -0.615])
    np.testing.assert_allclose(corners.max(axis=0), [2.66 - 1.055, 0.615])
    # Turned by 90 degrees the body points along +y.
    turned = FP.corners(1.0, 2.0, math.pi / 2)[0]
    np.testing.assert_allclose(turned.min(axis=0), [1.0 - 0.615, 2.0 - 1.055], atol=1e-12)
    np.testing.assert_allclose(turned.max(axis=0), [1.0 + 0.615, 2.0 + 1.605], atol=1e-12)


@pytest.mark.parametrize("clearance", [0.0, 0.1])
def test_footprint_just_touching_a_circle_ahead(clearance: float) -> None:
    r = 0.5
    world = World((0, 0, 30, 10), (CircleObstacle("c", (15.0, 5.0), r),), clearance_m=clearance)
    # Front end at x + 1.605; gap to the circle = 15 - r - (x + 1.605).
    x_touch = 15.0 - r - FP.front_m - clearance
    hit = pose_collisions(world, V, [x_touch - EPS, x_touch + EPS], [5.0, 5.0], [0.0, 0.0])
    assert hit.tolist() == [False, True]


def test_circle_diagonal_to_a_corner() -> None:
    # A circle on the diagonal beyond the front-left corner: gap = |centre - corner| - r.
    r = 0.4
    corner = np.array([FP.front_m, FP.half_width_m]) + np.array([5.0, 5.0])
    for gap, expected in ((EPS, False), (-EPS, True)):
        centre = corner + (r + gap) * np.array([1.0, 1.0]) / math.sqrt(2.0)
        world = World((0, 0, 20, 20), (CircleObstacle("c", tuple(centre), r),), clearance_m=0.0)
        assert bool(pose_collisions(world, V, [5.0], [5.0], [0.0])[0]) is expected
    # The same circle is clear of the axis-aligned bounding offsets: not a bounding-box test.
    centre = corner + (r + 0.05) * np.array([1.0, 1.0]) / math.sqrt(2.0)
    world = World((0, 0, 20, 20), (CircleObstacle("c", tuple(centre), r),), clearance_m=0.0)
    assert not pose_collisions(world, V, [5.0], [5.0], [0.0])[0]


def test_polygon_vertex_cut_by_the_side_of_the_footprint() -> None:
    # A triangle whose apex points down at the left side of the body (y = 5 + 0.615).
    side = 5.0 + FP.half_width_m
    for apex_y, expected in ((side + EPS, False), (side - EPS, True)):
        tri = PolygonObstacle("tri", ((5.0, apex_y), (6.0, apex_y + 2.0), (4.0, apex_y + 2.0)))
        world = World((0, 0, 20, 20), (tri,), clearance_m=0.0)
        assert bool(pose_collisions(world, V, [5.0], [5.0], [0.0])[0]) is expected
        assert (pose_obstacles(world, V, (5.0, 5.0, 0.0)) == ["tri"]) is expected


def test_rotated_corner_cutting_a_polygon_vertex() -> None:
    # Body turned by 30 degrees; its front-left corner, computed by hand, meets a square's vertex.
    psi = math.radians(30.0)
    cx, cy = 10.0, 10.0
    fx = cx + FP.front_m * math.cos(psi) - FP.half_width_m * math.sin(psi)
    fy = cy + FP.front_m * math.sin(psi) + FP.half_width_m * math.cos(psi)
    # Square with its lower-left vertex on the corner's outward diagonal (45 degrees up-right of
    # the body's corner direction): moved 1 mm outward it is clear, 1 mm inward it collides.
    out = np.array([math.cos(psi + math.pi / 4), math.sin(psi + math.pi / 4)])
    for shift, expected in ((EPS, False), (-EPS, True)):
        vx, vy = np.array([fx, fy]) + shift * out
        sq = PolygonObstacle("sq", ((vx, vy), (vx + 2, vy), (vx + 2, vy + 2), (vx, vy + 2)))
        world = World((0, 0, 30, 30), (sq,), clearance_m=0.0)
        assert bool(pose_collisions(world, V, [cx], [cy], [psi])[0]) is expected


def test_leaving_the_floor_with_and_without_clearance() -> None:
    for clearance in (0.0, 0.25):
        world = World((0, 0, 10, 10), (), clearance_m=clearance)
        # Heading +y: the front end at y + 1.605 must stay below 10 - clearance.
        y_edge = 10.0 - FP.front_m - clearance
        hit = pose_collisions(world, V, [5.0, 5.0], [y_edge - EPS, y_edge + EPS], [math.pi / 2] * 2)
        assert hit.tolist() == [False, True]
        assert pose_obstacles(world, V, (5.0, y_edge + EPS, math.pi / 2)) == [FLOOR]


def test_rotated_footprint_in_a_gap_a_little_wider_than_its_width() -> None:
    # Two long walls parallel to the 45-degree direction, 1.23 m + 2 cm apart, the car centred.
    psi = math.pi / 4
    u = np.array([math.cos(psi), math.sin(psi)])
    n = np.array([-u[1], u[0]])
    c = np.array([20.0, 20.0])
    gap = V.width_m + 0.02

    def wall(name: str, offset: float) -> PolygonObstacle:
        a = c + offset * n - 10 * u
        b = c + offset * n + 10 * u
        d = np.sign(offset) * 1.0 * n
        return PolygonObstacle(name, (tuple(a), tuple(b), tuple(b + d), tuple(a + d)))

    world = World((0, 0, 40, 40), (wall("left", gap / 2), wall("right", -gap / 2)), 0.0)
    # The CG sits on the gap's centre line shifted back so the body's centre is at c.
    cg = c - FP.center_offset_m * u
    assert not pose_collisions(world, V, [cg[0]], [cg[1]], [psi])[0]
    # Turned by 2 degrees the diagonal no longer fits: half the body's width grows by
    # ~half-length * sin(2 deg) = 23 mm > 10 mm.
    assert pose_collisions(world, V, [cg[0]], [cg[1]], [psi + math.radians(2.0)])[0]
    # With a 2 cm clearance it does not fit even straight.
    tight = World(world.bounds, world.obstacles, clearance_m=0.02)
    assert pose_collisions(tight, V, [cg[0]], [cg[1]], [psi])[0]


def _brute_force(world: World, poses: np.ndarray) -> np.ndarray:
    """Reference: shapely polygons for every pose, exact disc distances, corner floor test."""
    out = []
    x0, y0, x1, y1 = world.bounds
    c = world.clearance_m
    for x, y, psi in poses:
        rect = FP.polygon(x, y, psi)
        bx0, by0, bx1, by1 = rect.bounds
        hit = bx0 < x0 + c or by0 < y0 + c or bx1 > x1 - c or by1 > y1 - c
        for obs in world.obstacles:
            if isinstance(obs, CircleObstacle):
                hit |= rect.distance(Point(obs.center)) - obs.radius < c
            else:
                hit |= rect.distance(Polygon(obs.vertices)) < c
        out.append(hit)
    return np.array(out)


def test_vectorised_check_matches_brute_force_on_random_poses() -> None:
    rng = np.random.default_rng(7)
    world = World(
        (0, 0, 30, 20),
        (
            PolygonObstacle("L", ((5, 5), (12, 5), (12, 7), (7, 7), (7, 12), (5, 12))),
            PolygonObstacle("tri", ((20, 3), (26, 4), (22, 9))),
            CircleObstacle("p1", (15, 14), 0.4),
            CircleObstacle("p2", (25, 15), 1.5),
        ),
        clearance_m=0.1,
    )
    poses = np.column_stack(
        (rng.uniform(0, 30, 3000), rng.uniform(0, 20, 3000), rng.uniform(-np.pi, np.pi, 3000))
    )
    fast = pose_collisions(world, V, poses[:, 0], poses[:, 1], poses[:, 2])
    ref = _brute_force(world, poses)
    assert fast.any() and (~fast).any()
    np.testing.assert_array_equal(fast, ref)
    first = first_collision(world, V, poses[:, 0], poses[:, 1], poses[:, 2], chunk=97)
    assert first == int(np.argmax(ref))


def test_dense_check_along_a_straight_trajectory_finds_the_first_contact() -> None:
    # Straight run along y = 5 towards a pillar at x = 20: the first colliding sample is where
    # the front end comes within the clearance of the pillar, x_cg = 20 - r - c - 1.605.
    r, c = 0.3, 0.1
    world = World((0, 0, 40, 10), (CircleObstacle("pillar", (20.0, 5.0), r),), clearance_m=c)
    traj = Trajectory.from_points(np.array([[2.0, 5.0], [30.0, 5.0]]), np.array([12.0]))
    rep = check_trajectory(world, V, traj)
    assert rep.collides and rep.first_obstacle == "pillar"
    assert rep.first_index is not None
    x_first = rep.poses[rep.first_index, 0]
    x_contact = 20.0 - r - c - FP.front_m
    assert x_contact <= x_first <= x_contact + 0.0101
    assert rep.poses[rep.first_index - 1, 0] < x_contact
    # Samples are at most 1 cm of travel apart.
    assert np.max(np.diff(rep.poses[:, 0])) <= 0.0100001
    # A run that stops short is free.
    short = Trajectory.from_points(np.array([[2.0, 5.0], [x_contact - 0.05, 5.0]]), np.array([8.0]))
    assert not check_trajectory(world, V, short).collides
