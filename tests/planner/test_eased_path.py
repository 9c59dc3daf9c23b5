"""The curvature-continuous copy of a lattice path (planner.search.eased_path) and the route it
makes possible: a dock 5 m from a wall, facing away from it, entered on an arc.

References: the closed-form circle for the integration, central finite differences for its
derivatives, a straight-arc-straight path built by hand for the fit, and the dense feasibility
and collision checks for the route.
"""

import math

import numpy as np
import pytest

from planner import rbk
from planner.geometry import World, check_trajectory
from planner.search.eased_path import _Fit, eased_path, turns_near_ends
from planner.search.lattice_types import LatticePath
from planner.search.pipeline import PipelineSettings, route_through_lattice
from planner.search.route import lattice_planner_for
from planner.timing import check_feasibility
from planner.timing.settings import PlannerSettings


def test_a_constant_curvature_integrates_to_the_circle() -> None:
    start = np.array([1.0, 2.0, 0.3])
    radius = 2.0
    fit = _Fit(start, 12, 5)
    poses, kappa = fit.poses(np.full(13, 1.0 / radius), math.pi * radius)  # half a circle
    # half a circle ends one diameter to the left of the start, heading back
    left = np.array([-math.sin(0.3), math.cos(0.3)])
    assert np.allclose(poses[-1, :2], start[:2] + 2.0 * radius * left, atol=1e-3)
    assert poses[-1, 2] == pytest.approx(0.3 + math.pi, abs=1e-12)
    assert np.allclose(kappa, 0.5)
    # every pose lies on the circle
    centre = start[:2] + radius * left
    assert np.allclose(np.hypot(*(poses[:, :2] - centre).T), radius, atol=1e-3)


def test_the_fit_derivatives_match_central_differences() -> None:
    rng = np.random.default_rng(7)
    n = 10
    fit = _Fit(np.array([0.0, 0.0, 0.4]), n, 5)
    kappa = np.concatenate([[0.0], rng.normal(0.0, 0.2, n - 1), [0.0]])
    length = 6.0
    dx, dy, dth = fit.jacobian(kappa, length)
    eps = 1e-6
    for col in range(n + 2):
        k_hi, k_lo, l_hi, l_lo = kappa.copy(), kappa.copy(), length, length
        if col <= n:
            k_hi[col] += eps
            k_lo[col] -= eps
        else:
            l_hi, l_lo = length + eps, length - eps
        num = (fit.poses(k_hi, l_hi)[0] - fit.poses(k_lo, l_lo)[0]) / (2.0 * eps)
        at_knots = num[5::5]  # sub-steps 5, 10, ..., the end: knots 1 .. n
        assert np.allclose(at_knots[:, 0], dx[:, col], atol=1e-7)
        assert np.allclose(at_knots[:, 1], dy[:, col], atol=1e-7)
        assert num[-1, 2] == pytest.approx(dth[col], abs=1e-7)


def _straight_arc_straight(radius: float = 4.0, straight: float = 5.0) -> LatticePath:
    """5 m east, a quarter circle to the left, 5 m north: sampled every 5 cm."""
    s = np.arange(0.0, 2.0 * straight + 0.5 * math.pi * radius + 1e-9, 0.05)
    a1, a2 = straight, straight + 0.5 * math.pi * radius
    poses = np.empty((s.size, 3))
    kappa = np.zeros(s.size)
    for i, si in enumerate(s):
        if si <= a1:
            poses[i] = (si, 0.0, 0.0)
        elif si <= a2:
            th = (si - a1) / radius
            poses[i] = (a1 + radius * math.sin(th), radius * (1.0 - math.cos(th)), th)
            kappa[i] = 1.0 / radius
        else:
            poses[i] = (a1 + radius, radius + si - a2, 0.5 * math.pi)
    return LatticePath(poses=poses, curvature=kappa, arc_m=s, expansions=0, compute_time_s=0.0)


def test_the_eased_path_keeps_the_end_poses_and_bends_continuously_within_the_bound() -> None:
    path = _straight_arc_straight()
    bound = 0.3
    eased = eased_path(path, bound)
    assert eased is not None and eased.eased
    assert np.allclose(eased.poses[0], path.poses[0])
    assert np.allclose(eased.poses[-1], path.poses[-1])
    k = eased.curvature
    assert k[0] == 0.0 and k[-1] == 0.0  # starts and stops straight
    assert np.max(np.abs(k)) <= bound
    # continuous: the lattice path jumps by 1/R = 0.25 at both ends of its arc
    steps = np.abs(np.diff(k)) / np.diff(eased.arc_m)
    assert np.max(steps) < 0.25  # 1/m per m: a ramp over more than a metre
    # the heading is the integral of the curvature (the poses are consistent)
    th = eased.poses[0, 2] + np.concatenate(
        [[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * np.diff(eased.arc_m))]
    )
    assert np.allclose(th, eased.poses[:, 2], atol=2e-3)
    # near the lattice path (which is collision-free) everywhere
    gap = [np.min(np.hypot(*(path.poses[:, :2] - p[:2]).T)) for p in eased.poses]
    assert max(gap) < 0.5
    assert turns_near_ends(path, 6.0) and not turns_near_ends(path, 4.0)


def test_an_eased_path_that_collides_is_not_returned() -> None:
    path = _straight_arc_straight()
    assert eased_path(path, 0.3, collides=lambda p, k: True) is None


def test_a_dock_facing_away_from_a_near_wall_is_reached_on_the_eased_path() -> None:
    """A dock 5 m below the floor's north edge whose heading points south: the vehicle must
    turn into it with room for neither a straight approach nor the search's arc (the spline
    that stops straight overshoots the arc beyond the steering limit). The eased path makes it
    a route that passes the dense checks; without it, no path's timing is feasible."""
    world = World((0.0, 0.0, 40.0, 14.0), (), clearance_m=0.1)
    vehicle = rbk()
    start, goal = (30.0, 4.0, math.pi), (10.0, 9.0, -0.5 * math.pi)
    planner = lattice_planner_for(world, vehicle)
    # budgets decide, not the wall time (the way in needs 13 expansions)
    cfg = PipelineSettings(max_expansions=2000, time_limit_s=3600.0)
    route = route_through_lattice(planner, world, vehicle, start, goal, PlannerSettings(), cfg)
    assert route.ok, route.message
    assert route.path is not None and route.path.eased
    assert route.min_time is not None and route.min_time.trajectory is not None
    traj = route.min_time.trajectory
    feas = check_feasibility(traj, vehicle, start_heading=start[2], goal_heading=goal[2])
    assert feas.feasible, feas.violated()
    assert feas.worst["creep"] <= 1.0
    assert not check_trajectory(world, vehicle, traj).collides
    off = PipelineSettings(max_expansions=2000, time_limit_s=3600.0, eased_share=0.0)
    plain = route_through_lattice(planner, world, vehicle, start, goal, PlannerSettings(), off)
    assert not plain.ok


def test_a_long_path_is_eased_at_its_ends_and_keeps_its_middle() -> None:
    """Arcs at both ends joined by an 80 m straight: the eased path is the lattice path itself
    from 25 m after the start to 25 m before the goal, and curvature-continuous across the joins
    (zero there) and at its ends, within the bound; the whole path fitted at once (window 0)
    meets the same end poses."""
    radius, bound = 4.0, 0.3
    arc = 0.5 * math.pi * radius
    s = np.arange(0.0, 2.0 * arc + 80.0 + 1e-9, 0.05)
    kappa = np.where((s <= arc) | (s >= arc + 80.0), 1.0 / radius, 0.0)
    th = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s))])
    mid = 0.5 * (th[1:] + th[:-1])
    x = np.concatenate([[0.0], np.cumsum(np.cos(mid) * np.diff(s))])
    y = np.concatenate([[0.0], np.cumsum(np.sin(mid) * np.diff(s))])
    path = LatticePath(np.column_stack([x, y, th]), kappa, s, 0, 0.0)
    eased = eased_path(path, bound)
    assert eased is not None and eased.eased
    assert np.allclose(eased.poses[[0, -1]], path.poses[[0, -1]])
    k = eased.curvature
    assert k[0] == 0.0 and k[-1] == 0.0 and np.max(np.abs(k)) <= bound
    # no jump anywhere: the lattice path's 0.25 within one 5 cm step would be 5 (1/m per m)
    assert np.max(np.abs(np.diff(k)) / np.diff(eased.arc_m)) < 1.0
    # the middle is the lattice path's own samples, exactly
    inner = (s >= 25.0 + 1.0) & (s <= s[-1] - 25.0 - 1.0)
    kept = {tuple(p) for p in eased.poses}
    assert all(tuple(p) in kept for p in path.poses[inner])
    whole = eased_path(path, bound, window_m=0.0)
    assert whole is not None
    assert np.allclose(whole.poses[[0, -1]], path.poses[[0, -1]])
    assert whole.poses.shape[0] != eased.poses.shape[0]
