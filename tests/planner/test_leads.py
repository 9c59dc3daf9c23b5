"""The lead-position heading fix: the spline of the given times leaves and arrives along the
headings, checked with the dense check's own heading measure (the first and the reversed last
acceleration) and with the curvature next to the rest points."""

import math

import numpy as np
import pytest

from planner.timing.feasibility import arrival_direction, start_direction
from planner.timing.leads import meet_headings
from planner.timing.trajectory import Trajectory


def _angle(u: np.ndarray, heading: float) -> float:
    return math.atan2(
        abs(u[0] * math.sin(heading) - u[1] * math.cos(heading)),
        u[0] * math.cos(heading) + u[1] * math.sin(heading),
    )


@pytest.mark.parametrize("seed", range(5))
def test_moved_leads_meet_both_headings_with_flat_ends(seed: int) -> None:
    rng = np.random.default_rng(seed)
    th0, th1 = rng.uniform(-math.pi, math.pi, 2)
    # A path leaving along th0 and arriving along th1: leads 1 m and 2 m along the headings,
    # perturbed by up to 30 cm (as passing positions read off a lattice path would be).
    start, goal = np.array([0.0, 0.0]), np.array([30.0, 10.0])
    h0, h1 = np.array([math.cos(th0), math.sin(th0)]), np.array([math.cos(th1), math.sin(th1)])
    mid = [start + 6 * h0 + [3.0, 0.0], (start + goal) / 2, goal - 6 * h1 - [3.0, 0.0]]
    pts = np.array([start, start + h0, start + 2 * h0, *mid, goal - 2 * h1, goal - h1, goal])
    pts[1:-1] += rng.uniform(-0.3, 0.3, (pts.shape[0] - 2, 2))
    durations = rng.uniform(0.8, 2.0, pts.shape[0] - 1)
    fixed = meet_headings(pts, durations, th0, th1)
    traj = Trajectory.from_points(fixed, durations)
    assert _angle(start_direction(traj), th0) < 1e-9
    assert _angle(arrival_direction(traj), th1) < 1e-9
    # only the two leads at each end moved, and only across their heading
    moved = np.flatnonzero(np.hypot(*(fixed - pts).T) > 0)
    assert set(moved) <= {1, 2, len(pts) - 3, len(pts) - 2}
    for i, h in ((1, th0), (2, th0), (len(pts) - 2, th1), (len(pts) - 3, th1)):
        d = fixed[i] - pts[i]
        assert abs(d[0] * math.cos(h) + d[1] * math.sin(h)) < 1e-9
    # zero curvature at the rest points: κ(τ) = |v × a| / |v|³ stays bounded as τ → 0
    for tau in (1e-3, 1e-4):
        for t in (tau, traj.total_time - tau):
            v, a = traj.evaluate([t], 1)[0], traj.evaluate([t], 2)[0]
            kappa = abs(v[0] * a[1] - v[1] * a[0]) / np.hypot(*v) ** 3
            assert kappa < 2.0


def test_without_the_fix_the_heading_is_missed() -> None:
    pts = np.array([[0, 0], [1, 0.3], [2, 0.5], [6, 3], [10, 3], [11, 3.2], [12, 3]], float)
    durations = np.ones(6)
    traj = Trajectory.from_points(pts, durations)
    assert _angle(start_direction(traj), 0.0) > 0.05
    fixed = meet_headings(pts, durations, 0.0, 0.0)
    assert _angle(start_direction(Trajectory.from_points(fixed, durations)), 0.0) < 1e-9
