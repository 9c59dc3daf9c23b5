"""Corner widening of the passing positions (planner.search.corner_widening): closed cases of
the least squares, its bounds, and a route that it makes faster, checked densely."""

import math
from pathlib import Path

import numpy as np
import pytest

from fleet.layout import load_layout
from planner import rbk
from planner.geometry import check_trajectory
from planner.search.corner_widening import widened_corners
from planner.search.lattice import LatticePath, LatticePlanner
from planner.search.pipeline import PipelineSettings, route_through_lattice
from planner.timing import check_feasibility
from planner.timing.settings import PlannerSettings

CELL = Path(__file__).resolve().parents[2] / "layouts" / "fmc-cell.yaml"


def _path(pieces: list[tuple[float, float]], step: float = 0.05) -> LatticePath:
    """A path from (0, 0) heading east, of pieces (length m, curvature 1/m), sampled."""
    x = y = th = s = 0.0
    poses, kappa, arcs = [(x, y, th)], [pieces[0][1]], [0.0]
    for length, k in pieces:
        n = max(1, round(length / step))
        for _ in range(n):
            ds = length / n
            if abs(k) < 1e-12:
                x, y = x + ds * math.cos(th), y + ds * math.sin(th)
            else:
                x += (math.sin(th + k * ds) - math.sin(th)) / k
                y -= (math.cos(th + k * ds) - math.cos(th)) / k
            th += k * ds
            s += ds
            poses.append((x, y, th))
            kappa.append(k)
            arcs.append(s)
    return LatticePath(np.array(poses), np.array(kappa), np.array(arcs), 0, 0.0)


def _positions(path: LatticePath, arcs: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [
            np.interp(arcs, path.arc_m, path.poses[:, 0]),
            np.interp(arcs, path.arc_m, path.poses[:, 1]),
        ]
    )


R = 4.0
# a bump that comes back onto its line: left 0.5 rad, right 1 rad, left 0.5 rad on radius R
BUMP = [(5.0, 0.0), (0.5 * R, 1 / R), (1.0 * R, -1 / R), (0.5 * R, 1 / R), (5.0, 0.0)]


def test_with_room_enough_a_bump_is_flattened_to_the_least_squares_of_its_slope_changes() -> None:
    """Both ends lie on y = 0, the room is unbounded: the result is the minimiser of the slope
    changes squared (each over the root of the mean spacing) plus the pull back to the path,
    here from its normal equations (an independent computation), and the bump shrinks to a
    fifth."""
    from planner.search.corner_widening import PULL_WEIGHT

    path = _path(BUMP)
    arcs = np.linspace(0.0, path.length_m, 12)
    pts = _positions(path, arcs)
    height = 2.0 * R * (1.0 - math.cos(0.5))
    assert np.max(path.poses[:, 1]) == pytest.approx(height, rel=1e-3)
    out = widened_corners(path, arcs, pts, lambda p: np.full(len(p), 50.0), fixed_end_m=1.5)
    n, h = len(arcs), np.diff(arcs)
    rows = []
    for i in range(1, n - 1):
        row = np.zeros(n)
        w = 1.0 / math.sqrt(0.5 * (h[i - 1] + h[i]))
        row[i - 1], row[i], row[i + 1] = w / h[i - 1], -w / h[i - 1] - w / h[i], w / h[i]
        rows.append(row)
    d = np.array(rows)
    free = np.arange(1, n - 1)  # arcs 0 and the length are the only ones within 1.5 m
    for c in range(2):
        a = d[:, free]
        rhs = -d @ pts[:, c]
        lhs = a.T @ a + PULL_WEIGHT * np.eye(free.size)
        expected = pts[free, c] + np.linalg.solve(lhs, a.T @ rhs)
        assert np.allclose(out[free, c], expected, atol=1e-9)
    assert np.max(np.abs(out[:, 1])) < 0.2 * height
    assert np.array_equal(out[[0, -1]], pts[[0, -1]])


def test_positions_on_a_straight_stay_where_they_are() -> None:
    """A straight line already has zero second differences, whatever the spacing."""
    path = _path([(20.0, 0.0)])
    arcs = np.array([0.0, 0.6, 1.2, 3.0, 4.1, 8.0, 13.5, 18.8, 19.4, 20.0])
    pts = _positions(path, arcs)
    out = widened_corners(path, arcs, pts, lambda p: np.full(len(p), 1.0), fixed_end_m=1.5)
    assert np.allclose(out, pts, atol=1e-9)


def test_moves_stay_in_the_box_of_the_room_and_zero_room_moves_nothing() -> None:
    path = _path([(3.0, 0.0), (0.5 * math.pi * R, 1 / R), (3.0, 0.0)])
    arcs = np.linspace(0.0, path.length_m, 9)
    pts = _positions(path, arcs)
    assert np.array_equal(
        widened_corners(path, arcs, pts, lambda p: np.zeros(len(p)), fixed_end_m=1.5), pts
    )
    room = 0.3
    out = widened_corners(path, arcs, pts, lambda p: np.full(len(p), room), fixed_end_m=1.5)
    move = np.abs(out - pts)
    assert np.all(move <= room / math.sqrt(2.0) + 1e-12)
    # the corner's middle position moves away from where the two straights meet, (3 + R, 0):
    # a wider arc tangent to both
    mid = len(arcs) // 2
    meet = np.array([3.0 + R, 0.0])
    assert np.hypot(*(out[mid] - meet)) > np.hypot(*(pts[mid] - meet)) + 0.1


def test_widened_corners_make_a_cell_route_faster_and_it_passes_the_dense_checks() -> None:
    """The same pair timed on the path's own positions and on widened ones: the widened route
    passes the dense feasibility check (creep rule) and the dense polygon collision check, and
    is faster by more than noise. Positions 4 m apart, as on a long route (this 28 m route's
    own spacing is denser, and its denser spline already follows the arcs about as fast)."""
    layout = load_layout(CELL).without_zones()  # the bends' speed, not the zones', decides
    vehicle = rbk()
    a, b = "M3-out", "M6-out"
    world = layout.route_world(a, b, vehicle)
    start, goal = layout.stations[a].pose, layout.stations[b].pose
    planner = LatticePlanner(world, vehicle)
    times = {}
    for share in (0.0, 0.5):
        r = route_through_lattice(
            planner,
            world,
            vehicle,
            start,
            goal,
            PlannerSettings(),
            PipelineSettings(widen_share=share, straight_intervals=1.0),
        )
        assert r.ok, r.message
        assert r.min_time is not None and r.min_time.trajectory is not None
        traj = r.min_time.trajectory
        feas = check_feasibility(traj, vehicle, start_heading=start[2], goal_heading=goal[2])
        assert feas.feasible, feas.violated()
        assert feas.worst["creep"] <= 1.0
        assert not check_trajectory(world, vehicle, traj).collides
        times[share] = traj.total_time
    assert times[0.5] < 0.98 * times[0.0]
