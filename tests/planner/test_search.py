"""Route search on small worlds: routes go around obstacles and pass both dense checks; bad
poses and enclosed goals are clear errors, fast; the lower bound against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import PoseError, SearchLimitError, UnreachableGoalError
from planner.geometry.collision import check_trajectory
from planner.geometry.world import CircleObstacle, PolygonObstacle, World
from planner.geometry.zones import SpeedZone
from planner.search.lower_bound import end_zone_cap, lower_bound, profile_time, zoned_profile_time
from planner.search.roadmap import Roadmap
from planner.search.route import RouteResult, RouteSettings, plan_route
from planner.timing.feasibility import check_feasibility
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle

V = Vehicle()
BOX = PolygonObstacle("box", ((18, 7), (22, 7), (22, 13), (18, 13)))
WORLD = World((0, 0, 40, 20), (BOX,), clearance_m=0.1)


def _assert_route_ok(world: World, r: RouteResult, start_heading: float, goal_heading) -> None:
    assert r.ok, r.message
    assert r.trajectory is not None
    feas = check_feasibility(
        r.trajectory, V, start_heading=start_heading, goal_heading=goal_heading
    )
    assert feas.feasible, feas.violated()
    assert not check_trajectory(world, V, r.trajectory).collides


@pytest.mark.parametrize("goal_heading", [None, 0.0])
def test_graph_route_goes_around_a_box_across_the_straight_line(goal_heading) -> None:
    r = plan_route(WORLD, V, (5.0, 10.0, 0.0), (35.0, 10.0, goal_heading), method="graph")
    _assert_route_ok(WORLD, r, 0.0, goal_heading)
    assert r.trajectory is not None
    # The straight line collides; the route passes above or below the box (half-height 3 m plus
    # the half-width 0.615 m and the clearance).
    ts = np.linspace(0.0, r.trajectory.total_time, 2001)
    xy = r.trajectory.evaluate(ts)
    mid = (xy[:, 0] > 18.0) & (xy[:, 0] < 22.0)
    assert np.all(np.abs(xy[mid, 1] - 10.0) > 3.0 + 0.615 + 0.1)
    # No route can beat the lower bound.
    assert r.total_time >= lower_bound(WORLD, V, (5.0, 10.0), (35.0, 10.0)).time_s


@pytest.mark.slow
def test_seed_method_goes_around_a_pillar() -> None:
    world = World((0, 0, 30, 12), (CircleObstacle("pillar", (15.0, 6.0), 0.8),), clearance_m=0.1)
    s = RouteSettings(time_limit_s=60.0)
    r = plan_route(world, V, (3.0, 6.0, 0.0), (27.0, 6.0, None), method="seed", settings=s)
    _assert_route_ok(world, r, 0.0, None)
    assert r.expansions >= 2  # the single straight interval collided first


def test_search_limit_is_a_clear_failure() -> None:
    s = RouteSettings(max_expansions=1)
    r = plan_route(WORLD, V, (5.0, 10.0, 0.0), (35.0, 10.0, None), method="seed", settings=s)
    assert r.status == "limit" and not r.ok
    assert "1 expansions" in r.message
    with pytest.raises(SearchLimitError):
        r.require()


@pytest.fixture
def no_solves(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if any minimum-time problem is solved (the error must come first)."""
    import planner.search.insertion
    import planner.search.pipeline

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a minimum-time solve ran before the error")

    for module in (planner.search.insertion, planner.search.pipeline):
        monkeypatch.setattr(module, "solve_min_time", refuse)


def test_goal_inside_an_obstacle(no_solves: None) -> None:
    with pytest.raises(PoseError, match="inside an obstacle"):
        plan_route(WORLD, V, (5.0, 10.0, 0.0), (20.0, 10.0, None))
    with pytest.raises(PoseError, match="hits obstacle 'box'"):
        plan_route(WORLD, V, (5.0, 10.0, 0.0), (17.0, 10.0, 0.0))


def test_start_outside_the_floor() -> None:
    with pytest.raises(PoseError, match="leaves the floor"):
        plan_route(WORLD, V, (0.5, 10.0, 0.0), (35.0, 10.0, None), method="seed")
    with pytest.raises(PoseError, match="leaves the floor"):
        plan_route(WORLD, V, (-3.0, 10.0, 0.0), (35.0, 10.0, None))


def test_goal_enclosed_by_walls_fails_fast_for_both_methods(no_solves: None) -> None:
    walls = (
        PolygonObstacle("w-s", ((28, 4), (38, 4), (38, 5), (28, 5))),
        PolygonObstacle("w-n", ((28, 15), (38, 15), (38, 16), (28, 16))),
        PolygonObstacle("w-w", ((28, 5), (29, 5), (29, 15), (28, 15))),
        PolygonObstacle("w-e", ((37, 5), (38, 5), (38, 15), (37, 15))),
    )
    world = World((0, 0, 40, 20), walls, clearance_m=0.1)
    for method in ("graph", "seed"):
        with pytest.raises(UnreachableGoalError, match="enclosed"):
            plan_route(world, V, (5.0, 10.0, 0.0), (33.0, 10.0, None), method=method)


def test_profile_time_closed_forms() -> None:
    a = V.max_drive_force_n / V.mass_kg
    b = (V.friction_coefficient + V.rolling_resistance_coefficient) * GRAVITY_MPS2
    # Short run: constant force up to the peak, then full braking (triangle profile).
    d = 1.0
    v = math.sqrt(2.0 * d / (1.0 / a + 1.0 / b))
    assert v < V.base_speed_mps
    t, peak = profile_time(d, V)
    assert peak == pytest.approx(v, rel=1e-9)
    assert t == pytest.approx(v / a + v / b, rel=1e-9)
    # Long run: reaches v_max and cruises; distance and time of the constant-power phase
    # integrate v dv/ds = P/(m v) and dv/dt = P/(m v).
    d = 400.0
    vb, vm, m, p = V.base_speed_mps, V.max_speed_mps, V.mass_kg, V.drive_power_w
    s_acc = vb**2 / (2 * a) + m * (vm**3 - vb**3) / (3 * p)
    t_acc = vb / a + m * (vm**2 - vb**2) / (2 * p)
    cruise = d - s_acc - vm**2 / (2 * b)
    t, peak = profile_time(d, V)
    assert peak == vm
    assert t == pytest.approx(t_acc + cruise / vm + vm / b, rel=1e-9)
    # Heavier is never faster.
    assert profile_time(50.0, V.with_payload(500.0))[0] > profile_time(50.0, V)[0]


def test_roadmap_shortest_path_around_a_square() -> None:
    # Disc of radius 1 around a 4 m square centred on the line between start and goal: the exact
    # shortest path is a tangent to the unit circle around a top corner, an arc, the 4 m top side,
    # an arc and a tangent. The inscribed roadmap is never longer than that, and close to it.
    sq = PolygonObstacle("sq", ((8, 8), (12, 8), (12, 12), (8, 12)))
    world = World((0, 0, 20, 20), (sq,), clearance_m=0.0)
    rm = Roadmap(world, 1.0, quad_segs=16, outer=False)
    path = rm.shortest_path((2.0, 10.0), (18.0, 10.0))

    # Tangent from (2, 10) to the circle of radius 1 around the corner (8, 12).
    def tangent(px: float, py: float, cx: float, cy: float) -> tuple[float, float]:
        dd = math.hypot(cx - px, cy - py)
        return math.sqrt(dd * dd - 1.0), math.atan2(cy - py, cx - px) + math.asin(1.0 / dd)

    leg, ang = tangent(2.0, 10.0, 8.0, 12.0)
    arc = ang  # the arc turns from the tangent's direction back to +x (radius 1)
    exact = 2 * leg + 2 * arc + 4.0
    assert exact * 0.995 <= path.length_m <= exact + 1e-9
    empty = Roadmap(World((0, 0, 20, 20), ()), 1.0)
    assert empty.shortest_path((2.0, 2.0), (18.0, 15.0)).length_m == pytest.approx(
        math.hypot(16.0, 13.0)
    )


def _capped_profile_by_steps(
    length: float, vehicle: Vehicle, caps: list[tuple[float, float, float]], ds: float = 1e-3
) -> float:
    """Rest-to-rest time over ``length`` with speed caps (from, to, m/s) by a fine forward-
    backward integration (acceleration F_max(V)/m, braking (μ_t + μ_r) g), for reference."""
    n = round(length / ds)
    s = np.linspace(0.0, length, n + 1)
    cap = np.full(n + 1, vehicle.max_speed_mps)
    for lo, hi, c in caps:
        cap[(s >= lo) & (s <= hi)] = np.minimum(cap[(s >= lo) & (s <= hi)], c)
    m = vehicle.total_mass_kg
    b = (vehicle.friction_coefficient + vehicle.rolling_resistance_coefficient) * GRAVITY_MPS2
    v = np.zeros(n + 1)
    for i in range(n):  # v dv = a ds with a at the step's end speed (v grows: a falls)
        guess = v[i]
        for _ in range(3):
            a = min(vehicle.max_drive_force_n, vehicle.drive_power_w / max(guess, 1e-9)) / m
            guess = min(cap[i + 1], math.sqrt(v[i] ** 2 + 2.0 * a * ds))
        v[i + 1] = guess
    v[-1] = 0.0
    for i in range(n - 1, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * b * ds))
    mean = 0.5 * (v[1:] + v[:-1])
    return float(np.sum(ds / np.maximum(mean, 1e-12)))


def test_zoned_bound_against_a_fine_integration_of_the_capped_profile() -> None:
    vehicle = V.with_payload(200.0)
    for length, start, goal in (
        (30.0, (3.0, 0.8), (0.0, math.inf)),  # slow out of a start zone
        (30.0, (0.0, math.inf), (5.0, 1.2)),  # slow into a goal zone
        (12.0, (2.0, 0.5), (4.0, 1.5)),  # both
        (4.0, (3.0, 1.0), (3.0, 0.7)),  # overlapping: the goal's cap over the last 1 m
    ):
        bound = zoned_profile_time(length, vehicle, start, goal)
        d0 = min(start[0], length)
        d1 = min(goal[0], length - d0)
        caps = [(0.0, d0, start[1]), (length - d1, length, goal[1])]
        reference = _capped_profile_by_steps(length, vehicle, caps)
        assert bound <= reference * (1 + 1e-3)  # a bound of the capped profile
        assert bound >= 0.97 * reference  # and a tight one
    # no caps: the rest-to-rest profile
    assert zoned_profile_time(20.0, vehicle) == pytest.approx(profile_time(20.0, vehicle)[0])


def test_zoned_lower_bound_holds_for_a_route_out_of_a_zone() -> None:
    zone = SpeedZone("dock", 0.8, ((2.0, 8.0), (8.0, 8.0), (8.0, 12.0), (2.0, 12.0)))
    world = World((0, 0, 40, 20), (), clearance_m=0.1, zones=(zone,))
    start, goal = (4.0, 10.0, 0.0), (34.0, 10.0, 0.0)
    plain = lower_bound(World((0, 0, 40, 20), (), clearance_m=0.1), V, start[:2], goal[:2])
    zoned = lower_bound(world, V, start[:2], goal[:2])
    # the disc (radius width/2) could leave the zone grown by it soonest to the west, north or
    # south: 2 m + width/2 (to the east, ahead, 4 m + width/2)
    d0 = 2.0 + V.width_m / 2.0
    assert zoned.time_s == pytest.approx(
        zoned_profile_time(30.0, V, (d0, 0.8), (0.0, math.inf)), rel=1e-9
    )
    assert zoned.time_s > plain.time_s + 2.0
    r = plan_route(world, V, start, goal)
    assert r.ok and r.trajectory is not None, r.message
    feas = check_feasibility(
        r.trajectory, V, start_heading=0.0, goal_heading=0.0, zones=world.zone_map
    )
    assert feas.feasible, feas.violated()
    assert r.total_time >= zoned.time_s


def test_the_way_out_of_an_aisle_zone_is_along_the_aisle() -> None:
    # an aisle 3 m wide and 10 m long between two racks, all of it a 1 m/s zone: a disc in its
    # middle leaves the zone (grown by the disc) at either end, not through the racks
    racks = (
        PolygonObstacle("west", ((-1.0, 5.0), (0.0, 5.0), (0.0, 15.0), (-1.0, 15.0))),
        PolygonObstacle("east", ((3.0, 5.0), (4.0, 5.0), (4.0, 15.0), (3.0, 15.0))),
    )
    aisle = SpeedZone("aisle", 1.0, ((0.0, 5.0), (3.0, 5.0), (3.0, 15.0), (0.0, 15.0)))
    r = V.width_m / 2.0
    world = World((-10, -10, 20, 30), racks, clearance_m=0.1, zones=(aisle,))
    out, limit = end_zone_cap(world, r, (1.5, 10.0))
    assert limit == 1.0
    assert out == pytest.approx(5.0 + r, rel=1e-9)
    # without the racks, sideways: 1.5 m + r
    open_floor = World((-10, -10, 20, 30), (), clearance_m=0.1, zones=(aisle,))
    assert end_zone_cap(open_floor, r, (1.5, 10.0))[0] == pytest.approx(1.5 + r, rel=1e-9)
    assert end_zone_cap(world, r, (10.0, 25.0)) == (0.0, math.inf)  # outside every zone
