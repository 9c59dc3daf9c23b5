"""Stage 7 on its own: the moving SQP moves each interior position across the path only."""

from __future__ import annotations

import math

import numpy as np

from planner import rbk
from planner.timing import check_feasibility
from planner.timing.knots import bucket_size, padded_to
from planner.timing.min_time import solve_min_time
from planner.timing.move_points import move_points
from planner.timing.settings import PlannerSettings
from planner.timing.trajectory import Trajectory

ROOM_M = 0.3


def test_positions_move_along_their_normals_within_the_room_and_the_route_gets_faster() -> None:
    """A quarter circle of 8 m radius through sparse positions (its spline bends tighter than
    the circle between them): moved, every interior position has gone along the normal of the
    fixed spline there (no component along the path), by at most the room, the trajectory passes
    the dense check and is faster than the fixed one."""
    vehicle = rbk()
    settings = PlannerSettings()
    straight = np.column_stack([np.linspace(-6.0, 0.0, 4), np.zeros(4)])
    angles = np.linspace(0.0, 0.5 * math.pi, 5)[1:]
    arc = np.column_stack([8.0 * np.sin(angles), 8.0 - 8.0 * np.cos(angles)])
    exit_ = np.column_stack([np.full(3, 8.0), 8.0 + np.linspace(2.0, 6.0, 3)])
    points = np.vstack([straight, arc, exit_])
    fixed = solve_min_time(
        points, vehicle, start_heading=0.0, goal_heading=0.5 * math.pi, settings=settings
    )
    assert fixed.ok and fixed.trajectory is not None
    moved = move_points(
        fixed,
        vehicle,
        start_heading=0.0,
        goal_heading=0.5 * math.pi,
        settings=settings,
        room_m=lambda poses: np.full(len(poses), ROOM_M),
    )
    assert moved is not None and moved.trajectory is not None
    traj = fixed.trajectory
    padded, durations = padded_to(traj.points, traj.durations, bucket_size(traj.durations.size))
    assert moved.trajectory.points.shape == padded.shape  # the moving solve's own positions
    shift = moved.trajectory.points - padded
    m = durations.size
    vel = Trajectory.from_points(padded, durations).evaluate(np.cumsum(durations)[:-1], 1)
    tangent = vel / np.hypot(vel[:, 0], vel[:, 1])[:, None]
    assert np.all(np.abs(np.sum(shift[1:m] * tangent, axis=1)) < 1e-9)
    assert np.all(np.hypot(shift[:, 0], shift[:, 1]) <= ROOM_M + 1e-9)
    assert np.max(np.hypot(shift[:, 0], shift[:, 1])) > 0.01  # they did move
    assert np.all(shift[[0, -1]] == 0.0)
    feas = check_feasibility(
        moved.trajectory, vehicle, start_heading=0.0, goal_heading=0.5 * math.pi
    )
    assert feas.feasible, feas.violated()
    assert moved.total_time < fixed.total_time
