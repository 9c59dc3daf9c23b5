"""Speed zones: the footprint rule, the minimum-time solve against a closed form, the dense
check, monotonicity and the route search."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from shapely.geometry import Polygon

from planner.errors import WorldError
from planner.geometry.collision import Footprint
from planner.geometry.world import World
from planner.geometry.zones import SpeedZone, ZoneMap
from planner.search.passing_points import with_zone_edges
from planner.search.route import plan_route
from planner.timing.feasibility import check_feasibility
from planner.timing.guess import base_samples
from planner.timing.min_time import dense_check, solve_min_time
from planner.timing.profile import speed_profile
from planner.timing.settings import PlannerSettings
from planner.timing.sqp import slowed_where_failing
from planner.timing.trajectory import Trajectory
from planner.timing.zone_caps import (
    CAP_MARGIN_M,
    _range_mins,
    graded,
    path_at_zone_edges,
    sample_caps,
    zone_caps_at,
    zone_guess,
)
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle, rbk


def _box(name: str, limit: float, x0: float, y0: float, x1: float, y1: float) -> SpeedZone:
    return SpeedZone(name, limit, vertices=((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


# --- the footprint rule ---------------------------------------------------------------------
def test_caps_follow_the_footprint_against_shapely() -> None:
    vehicle = rbk()
    fp = Footprint.of(vehicle)
    zones = ZoneMap(
        (
            _box("slow", 1.0, 10, 0, 14, 3),
            _box("slower-inside", 0.5, 11, 0, 12, 1),
            SpeedZone("round", 1.5, center=(20.0, 5.0), radius=1.0),
        )
    )
    rng = np.random.default_rng(3)
    poses = np.column_stack(
        [rng.uniform(5, 25, 400), rng.uniform(-3, 8, 400), rng.uniform(-math.pi, math.pi, 400)]
    )
    caps = zones.caps(fp, poses)
    shapes = [(z.geometry(quad_segs=256), z.max_speed_mps) for z in zones.zones]
    for pose, cap in zip(poses, caps, strict=True):
        body = Polygon(fp.corners(*pose)[0])
        expected = min([v for shape, v in shapes if body.intersects(shape)], default=math.inf)
        # (the 256-segment circle lies inside the true one: a pose touching only the rim differs)
        assert cap == expected or body.distance(shapes[2][0]) < 1e-3


def test_any_part_of_the_footprint_counts() -> None:
    vehicle = rbk()
    fp = Footprint.of(vehicle)
    zones = ZoneMap((_box("dock", 1.0, 10, -5, 12, 5),))
    front = fp.front_m
    # heading east: the front reaches the zone's west edge when the CG is front_m before it
    caps = zones.caps(fp, np.array([[10 - front - 0.01, 0, 0], [10 - front + 0.01, 0, 0]]))
    assert caps.tolist() == [math.inf, 1.0]
    # the rear keeps the limit until it has left the east edge
    caps = zones.caps(fp, np.array([[12 + fp.rear_m - 0.01, 0, 0], [12 + fp.rear_m + 0.01, 0, 0]]))
    assert caps.tolist() == [1.0, math.inf]


@pytest.mark.parametrize(
    ("kwargs", "reason"),
    [
        ({"max_speed_mps": 0.0, "vertices": ((0, 0), (1, 0), (0, 1))}, "positive"),
        ({"max_speed_mps": -1.0, "center": (0, 0), "radius": 1.0}, "positive"),
        ({"max_speed_mps": 1.0, "vertices": ((0, 0), (1, 1), (1, 0), (0, 1))}, "intersects"),
        ({"max_speed_mps": 1.0, "center": (0, 0), "radius": 0.0}, "radius"),
        ({"max_speed_mps": 1.0}, "exactly one"),
    ],
)
def test_bad_zones_name_the_zone(kwargs: dict[str, object], reason: str) -> None:
    with pytest.raises(WorldError, match=f"zone 'z'.*{reason}"):
        SpeedZone("z", **kwargs)  # type: ignore[arg-type]


def test_duplicate_zone_names() -> None:
    with pytest.raises(WorldError, match="zone 'a': duplicate"):
        World((0, 0, 10, 10), zones=(_box("a", 1, 0, 0, 1, 1), _box("a", 2, 2, 2, 3, 3)))


# --- a straight route through one zone against the closed form --------------------------------
def _drive_and_brake(vehicle: Vehicle):
    """The straight-line closed forms: ``accelerate(v0, v1)`` -> (distance m, time s) under full
    drive (1361 N, then 3.3 kW, less the rolling resistance), and the full braking deceleration
    (m/s², the front axle's friction limit with load transfer)."""
    g, m = GRAVITY_MPS2, vehicle.total_mass_kg
    drag = vehicle.rolling_resistance_coefficient * m * g
    force, power = vehicle.max_drive_force_n, vehicle.drive_power_w
    mu = vehicle.friction_coefficient + vehicle.rolling_resistance_coefficient
    wb, h = vehicle.wheelbase_m, vehicle.cg_height_m
    share = vehicle.brake_share_front
    dec = min(
        mu * vehicle.cg_to_rear_axle_m * g / wb / (share - mu * h / wb),
        mu * vehicle.cg_to_front_axle_m * g / wb / ((1 - share) + mu * h / wb),
    )
    acc0, v_base, c = (force - drag) / m, power / force, power / drag

    def accelerate(v0: float, v1: float) -> tuple[float, float]:
        s = t = 0.0
        if v0 < v_base:
            w = min(v1, v_base)
            s, t, v0 = (w * w - v0 * v0) / (2 * acc0), (w - v0) / acc0, w
        if v1 > v0:  # m v dv/dt = P − R v
            i1 = lambda x: -x - c * math.log(c - x)  # noqa: E731
            i2 = lambda x: -x * x / 2 - c * x - c * c * math.log(c - x)  # noqa: E731
            t += m / drag * (i1(v1) - i1(v0))
            s += m / drag * (i2(v1) - i2(v0))
        return s, t

    return accelerate, dec


def _peak(vehicle: Vehicle, dist: float, va: float, vb: float) -> float:
    """Peak speed (m/s) of full drive from ``va`` then full braking to ``vb`` over ``dist``."""
    accelerate, dec = _drive_and_brake(vehicle)
    return brentq(
        lambda p: accelerate(va, p)[0] + (p * p - vb * vb) / (2 * dec) - dist,
        max(va, vb),
        vehicle.max_speed_mps,
    )


def _straight_closed_form(vehicle: Vehicle, length: float, e0: float, e1: float, limit: float):
    """Rest-to-rest time (s) on a straight line of ``length`` (m) whose speed is at most
    ``limit`` for CG positions in [e0, e1]: full drive up to where full braking reaches the
    limit at e0, the limit held to e1, full drive again and full braking to rest."""
    accelerate, dec = _drive_and_brake(vehicle)

    def leg(dist: float, va: float, vb: float) -> float:
        peak = _peak(vehicle, dist, va, vb)
        return accelerate(va, peak)[1] + (peak - vb) / dec

    return leg(e0, 0.0, limit) + (e1 - e0) / limit + leg(length - e1, limit, 0.0)


def test_straight_route_through_a_zone_matches_the_closed_form() -> None:
    vehicle = rbk()
    fp = Footprint.of(vehicle)
    zones = ZoneMap((_box("walkway", 1.0, 12, -3, 18, 3),))
    e0, e1 = 12 - fp.front_m, 18 + fp.rear_m  # CG positions where the footprint meets the zone
    # passing positions every metre, and denser where the speed changes at the zone's edges
    xs = sorted(
        {*np.linspace(0.0, 30.0, 31).tolist(), 9.0, 9.5, 9.75, 10.0, 10.2, 19.3, 19.6, 20.5}
    )
    points = np.column_stack([xs, np.zeros(len(xs))])
    res = solve_min_time(points, vehicle, start_heading=0.0, goal_heading=0.0, zones=zones)
    assert res.ok, res.message
    closed = _straight_closed_form(vehicle, 30.0, e0, e1, 1.0)
    # no trajectory beats the closed form; the spline (continuous acceleration) comes close
    assert closed * (1 - 1e-3) <= res.total_time <= 1.03 * closed
    traj = res.trajectory
    assert traj is not None
    t = np.linspace(0.0, traj.total_time, 20001)
    x = traj.evaluate(t)[:, 0]
    speed = np.hypot(*traj.evaluate(t, 1).T)
    inside = (x >= e0) & (x <= e1)
    tol = PlannerSettings().feasibility_tolerance
    assert speed[inside].max() <= 1.0 + tol  # slowed before the zone, not inside it
    assert t[inside][-1] - t[inside][0] >= (e1 - e0) / (1.0 + tol)
    assert speed.max() > 4.0  # and fast outside it


# --- the dense check ----------------------------------------------------------------------------
def _straight(vehicle: Vehicle) -> Trajectory:
    points = np.column_stack([np.linspace(0.0, 20.0, 6), np.zeros(6)])
    res = solve_min_time(points, vehicle, start_heading=0.0, goal_heading=0.0)
    assert res.ok and res.trajectory is not None
    return res.trajectory


def test_dense_check_fails_a_trajectory_one_percent_over_a_zone_limit() -> None:
    vehicle = rbk()
    traj = _straight(vehicle)
    t = np.linspace(0.0, traj.total_time, 5001)
    x = traj.evaluate(t)[:, 0]
    speed = np.hypot(*traj.evaluate(t, 1).T)
    fp = Footprint.of(vehicle)
    # a zone from x = 10 to 10.5: the footprint meets it for CG positions in [10 − front,
    # 10.5 + rear]; the fastest speed there
    inside = (x >= 10.0 - fp.front_m) & (x <= 10.5 + fp.rear_m)
    top = float(speed[inside].max())
    cfg = PlannerSettings()
    for limit, ok in ((top / 1.01, False), (top, True)):
        zone = ZoneMap((_box("z", limit, 10, -3, 10.5, 3),))
        report = dense_check(traj, vehicle, 0.0, 0.0, cfg, zone)
        assert report.feasible is ok
        assert report.worst["speed"] == pytest.approx(top / limit, rel=2e-3)
        assert ("speed" in report.violated()) is not ok
    # without zones the same trajectory is feasible, and a zone beside the path changes nothing
    far = ZoneMap((_box("beside", 0.5, 0, 0.7, 20, 3),))
    assert check_feasibility(traj, vehicle, zones=far).feasible
    assert not check_feasibility(
        traj, vehicle, zones=ZoneMap((_box("b", 0.5, 0, 0.6, 20, 3),))
    ).feasible


def test_overlapping_zones_take_the_lowest_limit() -> None:
    fp = Footprint.of(rbk())
    both = ZoneMap((_box("wide", 2.0, 0, -5, 20, 5), _box("dock", 1.0, 8, -5, 10, 5)))
    poses = np.column_stack([np.linspace(0, 20, 81), np.zeros(81), np.zeros(81)])
    caps = both.caps(fp, poses)
    dock_only = ZoneMap((_box("dock", 1.0, 8, -5, 10, 5),)).caps(fp, poses)
    assert np.all(caps == np.minimum(dock_only, 2.0))


# --- monotone -----------------------------------------------------------------------------------
def test_adding_a_zone_or_lowering_its_limit_never_makes_a_route_faster() -> None:
    vehicle = rbk()
    points = np.column_stack([np.linspace(0.0, 24.0, 13), np.zeros(13)])
    times = []
    for zones in (
        None,
        ZoneMap((_box("a", 3.0, 10, -2, 14, 2),)),
        ZoneMap((_box("a", 1.5, 10, -2, 14, 2),)),
        ZoneMap((_box("a", 1.5, 10, -2, 14, 2), _box("b", 2.0, 4, -2, 6, 2))),
    ):
        res = solve_min_time(points, vehicle, start_heading=0.0, goal_heading=0.0, zones=zones)
        assert res.ok, res.message
        times.append(res.total_time)
    assert times == sorted(times)
    assert times[1] > times[0] and times[2] > times[1]


# --- the route search ---------------------------------------------------------------------------
def test_route_search_keeps_the_zone_limit() -> None:
    vehicle = rbk()
    base = World((0, 0, 40, 12))
    zoned = World((0, 0, 40, 12), zones=(_box("crossing", 1.5, 18, 0, 21, 12),))
    start, goal = (3.0, 6.0, 0.0), (37.0, 6.0, 0.0)
    free = plan_route(base, vehicle, start, goal)
    slow = plan_route(zoned, vehicle, start, goal)
    assert free.ok and slow.ok, (free.message, slow.message)
    assert slow.trajectory is not None
    report = check_feasibility(slow.trajectory, vehicle, zones=zoned.zone_map)
    assert report.feasible, report.violated()
    assert slow.total_time > free.total_time + 1.0


# --- the time guess and the samples' limits ----------------------------------------------------
def test_zone_guess_slows_by_the_capped_profile_graded_per_interval() -> None:
    # hand-computed: the capped profile is 4× slower in the middle interval; with a grade of 2
    # its neighbours are slowed 2×, the next ones not at all
    free = np.array([1.0, 0.5, 2.0, 0.5, 1.0])
    capped = np.array([1.0, 0.5, 8.0, 0.5, 1.0])
    assert zone_guess(free, capped, ratio=2.0).tolist() == [1.0, 1.0, 8.0, 1.0, 1.0]
    # a grade of 1.25 spreads it: 4 / 1.25^k, never below the free times
    expected = free * np.maximum(4.0 / 1.25 ** np.abs(np.arange(5) - 2), 1.0)
    np.testing.assert_allclose(zone_guess(free, capped), expected)
    assert graded(np.array([0.5, 3.0, 0.2]), 3.0).tolist() == [1.0, 3.0, 1.0]


def test_passing_positions_where_the_zone_bends_the_speed_profile() -> None:
    # a straight 30 m path with a 1.0 m/s zone for CG positions in [e0, e1]: the closed forms
    # put the bends at the braking start s_b, at e0 and e1, and where full drive from the zone
    # meets the final braking to rest (s_a); each gets a position 0.6 m before and after too
    vehicle = rbk()
    accelerate, _ = _drive_and_brake(vehicle)
    e0, e1, length = 12.0, 18.0, 30.0
    s = np.linspace(0.0, length, 601)
    caps = np.where((s >= e0) & (s <= e1), 1.0, math.inf)
    free = speed_profile(s, np.zeros_like(s), vehicle)
    capped = speed_profile(s, np.zeros_like(s), vehicle, None, caps)
    s_b = accelerate(0.0, _peak(vehicle, e0, 0.0, 1.0))[0]
    s_a = e1 + accelerate(1.0, _peak(vehicle, length - e1, 1.0, 0.0))[0]
    bends = [s_b, e0, e1, s_a]
    ramps = sorted(b + d for b in bends for d in (-0.6, 0.0, 0.6))
    arcs = with_zone_edges(np.array([0.0, length]), free, capped, tangent_m=0.0)
    np.testing.assert_allclose(arcs, [0.0, *ramps, length], atol=0.1)
    # a passing position within 0.8 m of a bend is moved onto it
    moved = with_zone_edges(np.array([0.0, e0 + 0.5, length]), free, capped, tangent_m=0.0)
    np.testing.assert_allclose(moved, arcs, atol=1e-9)
    # none within the leads (and 0.8 m beyond them)
    near = with_zone_edges(np.array([0.0, e0 + 0.5, length]), free, capped, e1 - 1.0)
    assert near.tolist() == [0.0, e0 + 0.5, length]
    # a profile the zones do not shape gets none
    assert with_zone_edges(np.array([0.0, length]), free, free, 0.0).tolist() == [0.0, length]


class _AccelerationRows:
    """Sampled rows of a hand-made problem: one row (c_j / t_j)² − 1 per interval (a use that
    falls with the square of the time, like an acceleration) and one creep row that slowing
    breaks, which the local slowing leaves alone."""

    def __init__(self, c: list[float]) -> None:
        self.c = np.array(c)
        m = self.c.size
        self.lbg = np.full(m + 1, -np.inf)
        self.row_kinds = ["drive"] * m + ["creep"]
        self.row_interval = np.concatenate([np.arange(m), [0]])

    def constraints(self, t: np.ndarray, par: np.ndarray) -> np.ndarray:
        return np.concatenate([(self.c / t) ** 2 - 1.0, [1.0]])


def test_slowed_where_failing_by_the_factor_asked_graded_over_the_neighbours() -> None:
    # hand-computed: interval 2 asks for 2×; at most 1.5× per round and 1.25 per interval:
    # round 1 gives [1, 1.2, 1.5, 1.2, 1], round 2 asks (2 / 1.5) = 4/3 of interval 2
    # (neighbours 4/3 / 1.25 = 16/15), round 3 finds nothing failing
    rows = _AccelerationRows([1.0, 1.0, 2.0, 1.0, 1.0])
    out = slowed_where_failing(rows, np.zeros(0), np.ones(5), PlannerSettings())  # type: ignore[arg-type]
    assert out is not None
    np.testing.assert_allclose(out, [1.0, 1.28, 2.0, 1.28, 1.0])
    assert slowed_where_failing(rows, np.zeros(0), out, PlannerSettings()) is None  # type: ignore[arg-type]


def test_range_minima_of_the_samples_limits_are_those_of_each_range() -> None:
    """The sparse table's minimum over every range (the samples' zone limits take the lowest
    limit between neighbouring samples) against numpy's minimum of each slice, on random
    limits with inf outside the zones, empty ranges included."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        n = int(rng.integers(1, 400))
        values = rng.choice([math.inf, 1.0, 1.5, 0.5], size=n) + rng.random(n)
        lo = np.sort(rng.integers(0, n, size=60))
        hi = np.minimum(lo + rng.integers(0, 40, size=60), n)
        expected = [values[a:b].min() if b > a else math.inf for a, b in zip(lo, hi, strict=True)]
        assert np.array_equal(_range_mins(values, lo, hi), np.array(expected))


def test_samples_hold_a_zones_limit_from_their_neighbour_at_the_edge_and_not_before() -> None:
    """On a straight line east into a zone, closed form: the footprint (grown by the margin)
    meets the zone once the CG passes e0 = edge − front − margin. A sample must hold the limit
    if its next neighbour is past e0 (the speed is monotone in between), and must not if its
    neighbour is 1 cm or more short of e0: braking earlier costs time. Edges 2-4 cm beyond a
    sample's neighbour, where poses 5 cm apart would cap it."""
    vehicle = rbk()
    fp = Footprint.of(vehicle)
    xs = np.linspace(0.0, 20.0, 11)
    traj = Trajectory.from_points(np.column_stack([xs, np.zeros(xs.size)]), np.ones(10))
    samples = base_samples(10, 12)
    at = (traj.knot_times[:10, None] + samples * traj.durations[:, None]).ravel()
    order = np.argsort(at, kind="stable")
    x = traj.evaluate(at[order])[:, 0]
    nxt = np.append(x[1:], x[-1])
    for start in (6.0, 9.0, 11.0, 14.0):
        j = int(np.searchsorted(x, start))
        for gap in (0.02, 0.03, 0.04):
            e0 = x[j + 1] + gap
            edge = e0 + fp.front_m + CAP_MARGIN_M
            zones = ZoneMap((_box("dock", 1.0, edge, -5.0, 100.0, 5.0),))
            caps = sample_caps(traj, samples, vehicle, zones, 8.0).ravel()[order]
            assert np.all(caps[nxt >= e0] == 1.0)  # every sample next to the zone holds it
            assert np.all(caps[nxt < e0 - 0.01] == 8.0)  # none 1 cm or more before
            assert caps[j] == 8.0 and caps[j + 1] == 1.0


def test_a_path_profile_keeps_a_zone_between_the_paths_samples() -> None:
    """A straight path east through a zone, sampled 0.25 m apart like a lattice path, its
    zone edges between samples. The profile with the zone's limits at the path's samples only
    reaches the limit at the first sample inside and is faster than the closed form (no
    trajectory that keeps the limit can be); with the edges sampled 1 cm apart it keeps the
    limit wherever the footprint is in the zone (to within one step of the edges, like the
    dense check) and matches the closed form."""
    vehicle = rbk()
    fp = Footprint.of(vehicle)
    zones = ZoneMap((_box("walkway", 1.0, 12.13, -3, 18.07, 3),))
    e0, e1 = 12.13 - fp.front_m, 18.07 + fp.rear_m
    arc = np.arange(0.0, 30.0 + 1e-9, 0.25)
    poses = np.column_stack([arc, np.zeros(arc.size), np.zeros(arc.size)])
    closed = _straight_closed_form(vehicle, 30.0, e0, e1, 1.0)
    coarse = speed_profile(
        arc, np.zeros(arc.size), vehicle, None, zone_caps_at(zones, vehicle, poses)
    )
    assert coarse.total_time_s < closed * (1 - 1e-3)
    fine_arc, curvature, caps = path_at_zone_edges(
        arc, poses, np.zeros(arc.size), vehicle, zones, 0.0
    )
    assert np.all(np.diff(fine_arc) > 0) and np.all(curvature == 0.0)
    assert np.all(np.isin(arc, fine_arc))  # the path's own samples kept
    fine = speed_profile(fine_arc, curvature, vehicle, None, caps)
    inside = (fine_arc >= e0) & (fine_arc <= e1)
    assert np.all(caps[inside] == 1.0) and np.all(fine.speed_mps[inside] <= 1.0 + 1e-12)
    # between the samples too (constant acceleration), from one step inside the edges
    s = np.linspace(e0 + 0.01, e1 - 0.01, 2001)
    assert np.all(np.sqrt(np.interp(s, fine_arc, fine.speed_mps**2)) <= 1.0 + 1e-9)
    assert fine.total_time_s == pytest.approx(closed, rel=2e-3)
