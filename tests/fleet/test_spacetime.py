"""Space-time conflicts: hand-computed crossings, standing footprints, independent dense check."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from fleet.traffic.conflicts import _first_conflicts, conflict_free, first_conflict
from fleet.traffic.departures import earliest_conflict_free_departure
from fleet.traffic.spacetime import (
    Motion,
    Placed,
    Standing,
    grown_footprint,
)
from planner.errors import PlannerError
from planner.timing.feasibility import check_feasibility
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import evaluate_dynamics
from planner.vehicle.parameters import Vehicle, rbk

VEH = rbk()
FRONT = VEH.length_m - VEH.cg_to_rear_end_m  # 1.605 m
REAR = VEH.cg_to_rear_end_m  # 1.055 m
HALF_W = VEH.width_m / 2.0  # 0.615 m
SPEED = 2.0


def straight(start: tuple[float, float], heading: float, clearance: float, t_end: float = 20.0):
    """Constant-speed straight motion at SPEED m/s (a hand-made motion, not a planned one)."""
    t = np.linspace(0.0, t_end, 2001)
    x = start[0] + SPEED * math.cos(heading) * t
    y = start[1] + SPEED * math.sin(heading) * t
    return Motion(grown_footprint(VEH, clearance), t, x, y, np.full_like(t, heading))


# --- hand-computed cases --------------------------------------------------------------------
@pytest.mark.parametrize("clearance", [0.0, 0.3])
def test_crossing_straight_lines_first_contact_time(clearance: float) -> None:
    # A drives east along y = 0 from x = -20, B north along x = 0 from y = -20, both at 2 m/s.
    # Axis-aligned rectangles first touch when A's front reaches B's left side:
    # -20 + 2 t + FRONT + c/2 = -(HALF_W + c/2)  ->  t = (20 - FRONT - HALF_W - c) / 2.
    a = straight((-20.0, 0.0), 0.0, clearance)
    b = straight((0.0, -20.0), math.pi / 2, clearance)
    expected = (20.0 - FRONT - HALF_W - clearance) / 2.0
    conflict = first_conflict(Placed(a, 0.0, "A"), [Placed(b, 0.0, "B")], hold_goal=False)
    assert conflict is not None and conflict.owner == "B" and conflict.kind == "moving"
    # Samples every 2 cm of motion at 2 m/s: the contact is found within 0.01 s after it begins.
    assert expected - 1e-9 <= conflict.time_s <= expected + 0.011


def test_crossing_straight_lines_earliest_departure() -> None:
    # B has left A's lane (its rear past y = HALF_W) at t_B = (20 + REAR + HALF_W) / 2. A, departing
    # at d, reaches B's lane (front at x = -HALF_W) at d + (20 - FRONT - HALF_W) / 2. Conflict-free
    # iff d >= t_B - (20 - FRONT - HALF_W)/2 = (length + width) / 2 = 1.945 s.
    a = straight((-20.0, 0.0), 0.0, 0.0)
    b = straight((0.0, -20.0), math.pi / 2, 0.0)
    bound = (VEH.length_m + VEH.width_m) / 2.0
    dep = earliest_conflict_free_departure(
        a, [Placed(b, 0.0, "B")], [], 0.0, 30.0, 0.05, hold_goal=False
    )
    assert dep.found and dep.blockers == ("B",)
    assert bound <= dep.departure_s < bound + 0.05  # type: ignore[operator]
    # A departing 3 s *before* B (i.e. B later): symmetric bound, found as a departure of A at 0.
    dep2 = earliest_conflict_free_departure(
        a, [Placed(b, 3.0, "B")], [], 0.0, 30.0, 0.05, hold_goal=False
    )
    assert dep2.departure_s == 0.0 and dep2.conflicts == ()


def test_the_search_takes_the_conflict_already_found_at_its_first_departure() -> None:
    # The search told the conflict at its earliest departure (as the traffic manager does after
    # its one existence test there, which stops at the first conflict it finds) answers as the
    # search that checks that departure itself; the departure is the hand-computed one of the
    # crossing above, (length + width) / 2 after B.
    a = straight((-20.0, 0.0), 0.0, 0.0)
    b = straight((0.0, -20.0), math.pi / 2, 0.0)
    bound = (VEH.length_m + VEH.width_m) / 2.0
    for start in (0.0, 0.7, 1.3):
        other = [Placed(b, start, "B")]
        found = _first_conflicts(a, 0.0, other, [], True, 0.02, stop_first=True)
        assert len(found) == 1 and found[0].owner == "B"
        known = found[0]
        told = earliest_conflict_free_departure(a, other, [], 0.0, 30.0, 0.05, at_earliest=known)
        plain = earliest_conflict_free_departure(a, other, [], 0.0, 30.0, 0.05)
        assert told == plain
        assert start + bound <= told.departure_s < start + bound + 0.05  # type: ignore[operator]


@pytest.mark.parametrize("late_s", [0.03, 0.05, 0.08, 0.12, -0.01, -0.05])
def test_a_brief_contact_is_found_by_the_existence_test(late_s: float) -> None:
    # As above, A is conflict-free iff it departs at least (length + width) / 2 after B. Departing
    # late_s earlier than that, A's front corner clips B's rear for about late_s seconds: a few
    # samples (one every 0.01 s at 2 m/s), fewer than the quick pass's stride.
    a = straight((-20.0, 0.0), 0.0, 0.0)
    b = straight((0.0, -20.0), math.pi / 2, 0.0)
    dep = (VEH.length_m + VEH.width_m) / 2.0 - late_s
    free = conflict_free(Placed(a, dep, "A"), [Placed(b, 0.0, "B")], hold_goal=False)
    assert free == (late_s < 0.0)


def test_standing_window_and_open_ended() -> None:
    # B stands across A's lane at the origin, heading north. A's footprint overlaps B's for own
    # times tau in [(20 - FRONT - HALF_W)/2, (20 + REAR + HALF_W)/2] = [8.89, 10.835].
    a = straight((-20.0, 0.0), 0.0, 0.0)
    fp = grown_footprint(VEH, 0.0)
    s = Standing(fp, (0.0, 0.0, math.pi / 2), 5.0, 15.0, "B")
    # Window [5, 15]: need d + 8.89 > 15 -> d > 6.11 (d + 10.835 < 5 is impossible for d >= 0).
    dep = earliest_conflict_free_departure(a, [], [s], 0.0, 30.0, 0.1, hold_goal=False)
    assert dep.found and math.isclose(dep.departure_s or 0.0, 6.2, abs_tol=1e-9)
    assert dep.blockers == ("B",) and dep.conflicts[0].kind == "standing"
    # Departing at 0 is fine if B only arrives at 11 (A is past by 10.835).
    late = Standing(fp, (0.0, 0.0, math.pi / 2), 11.0, math.inf, "B")
    assert earliest_conflict_free_departure(a, [], [late], 0.0, 0.0, 0.1, hold_goal=False).found
    # Open-ended from 5: no departure in the window, and B is named as the blocker.
    forever = Standing(fp, (0.0, 0.0, math.pi / 2), 5.0, math.inf, "B")
    none = earliest_conflict_free_departure(a, [], [forever], 0.0, 60.0, 0.5, hold_goal=False)
    assert not none.found and none.blockers == ("B",) and math.isinf(none.delay_s)


def test_held_goal_meets_later_traffic() -> None:
    # A drives 10 m east and then stands at (-10, 0); B crosses x = -10 northbound, passing A's
    # goal while B's footprint spans x in [-10.615, -9.385]: A's held goal overlaps it.
    a = straight((-20.0, 0.0), 0.0, 0.0, t_end=5.0)
    b = straight((-10.0, -20.0), math.pi / 2, 0.0)
    assert first_conflict(Placed(a, 0.0, "A"), [Placed(b, 0.0, "B")], hold_goal=False) is None
    c = first_conflict(Placed(a, 0.0, "A"), [Placed(b, 0.0, "B")], hold_goal=True)
    assert c is not None and c.owner == "B"
    # B's front reaches A's standing rectangle (y >= -HALF_W) at (20 - FRONT - HALF_W)/2 = 8.89 s.
    assert 8.89 - 1e-9 <= c.time_s <= 8.89 + 0.011
    # Conflict-free only if A's body reaches B's lane after B has left it: A's front reaches
    # x = -HALF_W - 10 at own time (10 - FRONT - HALF_W)/2 = 3.89 s (and A stays there), B's rear
    # clears y = HALF_W at (20 + REAR + HALF_W)/2 = 10.835 s: d >= 10.835 - 3.89 = 6.945 s.
    bound = (20.0 + REAR + HALF_W) / 2.0 - (10.0 - FRONT - HALF_W) / 2.0
    dep = earliest_conflict_free_departure(a, [Placed(b, 0.0, "B")], [], 0.0, 30.0, 0.1)
    assert dep.found and bound <= dep.departure_s < bound + 0.1  # type: ignore[operator]


def test_bad_inputs() -> None:
    fp = grown_footprint(VEH, 0.0)
    with pytest.raises(PlannerError):
        grown_footprint(VEH, -0.1)
    with pytest.raises(PlannerError):
        Motion(fp, np.array([0.0, 0.0]), np.zeros(2), np.zeros(2), np.zeros(2))
    a = straight((0.0, 0.0), 0.0, 0.0)
    with pytest.raises(PlannerError):
        earliest_conflict_free_departure(a, [], [], 5.0, 4.0, 0.5)
    with pytest.raises(PlannerError):
        earliest_conflict_free_departure(a, [], [], 0.0, 4.0, 0.0)


# --- planned trajectories against an independent dense check --------------------------------
def _independent_min_gap(
    ta: Trajectory, da: float, tb: Trajectory, db: float, vehicle: Vehicle, dt: float = 0.002
) -> float:
    """Smallest gap (m) between the two bodies on a common time grid, rebuilt from scratch.

    Poses come from the dynamics model directly, rectangles from the vehicle's dimensions with
    numpy rotation and shapely.Polygon (none of the code under test). Only the time both move
    is compared (no held poses).
    """
    t0, t1 = max(da, db), min(da + ta.total_time, db + tb.total_time)
    if t1 <= t0:
        return math.inf
    grid = np.arange(t0, t1, dt)
    local = np.array(
        [
            [-vehicle.cg_to_rear_end_m, -vehicle.width_m / 2],
            [vehicle.length_m - vehicle.cg_to_rear_end_m, -vehicle.width_m / 2],
            [vehicle.length_m - vehicle.cg_to_rear_end_m, vehicle.width_m / 2],
            [-vehicle.cg_to_rear_end_m, vehicle.width_m / 2],
        ]
    )

    def rects(traj: Trajectory, shift: float) -> list[shapely.Polygon]:
        d = evaluate_dynamics(traj, vehicle, np.clip(grid - shift, 0.0, traj.total_time))
        psi = np.where(np.isfinite(d.psi), d.psi, d.theta)
        out = []
        for x, y, p in zip(d.x, d.y, psi, strict=True):
            rot = np.array([[math.cos(p), -math.sin(p)], [math.sin(p), math.cos(p)]])
            out.append(shapely.Polygon(local @ rot.T + [x, y]))
        return out

    ra, rb = rects(ta, da), rects(tb, db)
    return float(min(pa.distance(pb) for pa, pb in zip(ra, rb, strict=True)))


def _planned(points: list[list[float]], durations: list[float]) -> Trajectory:
    traj = Trajectory.from_points(points, durations)
    report = check_feasibility(traj, VEH)
    assert report.feasible, report.violated()
    return traj


def test_crossing_planned_routes_released_together_never_overlap() -> None:
    clearance = 0.2
    ta = _planned([[0.0, 10.0], [10.0, 10.5], [20.0, 10.0]], [5.0, 5.0])
    tb = _planned([[10.0, 0.0], [10.5, 10.0], [10.0, 20.0]], [5.0, 5.0])
    a = Motion.from_trajectory(ta, VEH, clearance)
    b = Motion.from_trajectory(tb, VEH, clearance)
    # Released at the same moment they do collide (the independent check agrees).
    assert _independent_min_gap(ta, 0.0, tb, 0.0, VEH) == 0.0
    assert first_conflict(Placed(a, 0.0, "A"), [Placed(b, 0.0, "B")], hold_goal=False) is not None
    dep = earliest_conflict_free_departure(
        a, [Placed(b, 0.0, "B")], [], 0.0, 30.0, 0.25, hold_goal=False
    )
    assert dep.found and dep.departure_s > 0.0 and dep.blockers == ("B",)  # type: ignore[operator]
    gap = _independent_min_gap(ta, dep.departure_s or 0.0, tb, 0.0, VEH)
    assert gap >= clearance - 0.01  # the clearance holds, to the sampling of the independent check
    # One step earlier is not conflict-free by the independent check either (the answer is tight).
    earlier = _independent_min_gap(ta, (dep.departure_s or 0.0) - 0.25, tb, 0.0, VEH)
    assert earlier < clearance + 0.05


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_first_conflict_agrees_with_independent_check(seed: int) -> None:
    rng = np.random.default_rng(seed)
    agree = 0
    for _ in range(6):
        mid_a = rng.uniform(-1.0, 1.0)
        mid_b = rng.uniform(-1.0, 1.0)
        ta = _planned([[0.0, 10.0], [10.0, 10.0 + mid_a], [20.0, 10.0]], [5.0, 5.0])
        tb = _planned([[10.0 + mid_b, 0.0], [10.0, 10.0], [10.0, 20.0]], [5.0, 5.0])
        shift = float(rng.uniform(-6.0, 6.0))
        gap = _independent_min_gap(ta, 0.0, tb, shift, VEH)
        if 0.0 < gap < 0.03:  # too close to call at the sampling of either check
            continue
        a = Motion.from_trajectory(ta, VEH, 0.0)
        b = Motion.from_trajectory(tb, VEH, 0.0)
        c = first_conflict(Placed(a, 0.0, "A"), [Placed(b, shift, "B")], hold_goal=False)
        assert (c is not None) == (gap == 0.0), (shift, gap, c)
        free = conflict_free(Placed(a, 0.0, "A"), [Placed(b, shift, "B")], hold_goal=False)
        assert free == (gap > 0.0), (shift, gap)
        agree += 1
    assert agree >= 4


def test_footprints_intersect_matches_shapely() -> None:
    from fleet.traffic.spacetime import footprints_intersect

    rng = np.random.default_rng(7)
    fa, fb = grown_footprint(VEH, 0.0), grown_footprint(VEH, 0.4)
    pa = np.column_stack(
        (rng.uniform(-3, 3, 400), rng.uniform(-3, 3, 400), rng.uniform(-4, 4, 400))
    )
    pb = np.column_stack(
        (rng.uniform(-3, 3, 400), rng.uniform(-3, 3, 400), rng.uniform(-4, 4, 400))
    )
    got = footprints_intersect(fa, pa, fb, pb)
    ra = shapely.polygons(fa.corners(pa[:, 0], pa[:, 1], pa[:, 2]))
    rb = shapely.polygons(fb.corners(pb[:, 0], pb[:, 1], pb[:, 2]))
    want = shapely.intersects(ra, rb)
    assert 50 < want.sum() < 350  # both outcomes well represented
    assert np.array_equal(got, want)


def test_rects_intersect_matches_shapely_on_every_pair() -> None:
    from fleet.traffic.rects import Rects, rects_intersect
    from fleet.traffic.spacetime import footprints_intersect

    # Prepared once per pose, gathered per pair: shapely's answer on every pair of two pose
    # sets, and bit for bit the answer of the per-pair test.
    rng = np.random.default_rng(11)
    fa, fb = grown_footprint(VEH, 0.1), grown_footprint(VEH, 0.3)
    pa = np.column_stack((rng.uniform(-3, 3, 40), rng.uniform(-3, 3, 40), rng.uniform(-4, 4, 40)))
    pb = np.column_stack((rng.uniform(-3, 3, 30), rng.uniform(-3, 3, 30), rng.uniform(-4, 4, 30)))
    ia, ib = (g.ravel() for g in np.meshgrid(np.arange(40), np.arange(30), indexing="ij"))
    got = rects_intersect(Rects.of(fa, pa), ia, Rects.of(fb, pb), ib)
    ra = shapely.polygons(fa.corners(pa[:, 0], pa[:, 1], pa[:, 2]))
    rb = shapely.polygons(fb.corners(pb[:, 0], pb[:, 1], pb[:, 2]))
    want = shapely.intersects(ra[ia], rb[ib])
    assert 200 < want.sum() < 1000  # both outcomes well represented
    assert np.array_equal(got, want)
    assert np.array_equal(got, footprints_intersect(fa, pa[ia], fb, pb[ib]))


def test_rect_meets_one_pair_as_the_array_tests() -> None:
    from fleet.traffic.rects import Rect, rect_meets
    from fleet.traffic.spacetime import footprints_intersect

    rng = np.random.default_rng(13)
    fa, fb = grown_footprint(VEH, 0.0), grown_footprint(VEH, 0.4)
    hits = 0
    for _ in range(300):
        pa = (*rng.uniform(-3, 3, 2), rng.uniform(-4, 4))
        pb = (*rng.uniform(-3, 3, 2), rng.uniform(-4, 4))
        got = rect_meets(Rect.at(fa, pa), Rect.at(fb, pb))
        want = shapely.polygons(fa.corners(*pa)[0]).intersects(shapely.polygons(fb.corners(*pb)[0]))
        assert got == want
        assert got == bool(footprints_intersect(fa, np.array([pa]), fb, np.array([pb]))[0])
        hits += got
    assert 50 < hits < 250


def test_may_conflict_is_conservative() -> None:
    from fleet.traffic.departures import may_conflict

    # Against the exact check on the crossing case: never False where a conflict exists.
    a = straight((-20.0, 0.0), 0.0, 0.0)
    b = straight((0.0, -20.0), math.pi / 2, 0.0)
    s = Standing(grown_footprint(VEH, 0.0), (0.0, 0.0, math.pi / 2), 5.0, 15.0, "S")
    seen = {True: 0, False: 0}
    for d in np.arange(-6.0, 6.0, 0.05):
        exact = first_conflict(Placed(a, float(d), "A"), [Placed(b, 0.0, "B")], hold_goal=False)
        cheap = may_conflict(Placed(a, float(d), "A"), Placed(b, 0.0, "B"))
        assert cheap or exact is None, d
        seen[exact is None] += 1
        exact_s = first_conflict(Placed(a, float(d), "A"), [], [s], hold_goal=False)
        assert may_conflict(Placed(a, float(d), "A"), s) or exact_s is None, d
    assert seen[True] > 20 and seen[False] > 20
    # Far apart in time it is cheap and negative.
    assert not may_conflict(Placed(a, 100.0, "A"), Placed(b, 0.0, "B"))


def _reference_gaps(
    ta: Trajectory, tb: Trajectory, shift: float, vehicle: Vehicle, dt: float = 0.001
) -> tuple[float, float]:
    """Smallest gap (m) between the two bodies (b departing ``shift`` s after a) on a 1 ms grid,
    and the time (a's own, s) of it: dynamics evaluated directly, rectangles by numpy rotation,
    gaps by shapely (none of the code under test). Only times both move are compared."""
    t0, t1 = max(0.0, shift), min(ta.total_time, shift + tb.total_time)
    grid = np.arange(t0, t1, dt)
    local = np.array(
        [
            [-vehicle.cg_to_rear_end_m, -vehicle.width_m / 2],
            [vehicle.length_m - vehicle.cg_to_rear_end_m, -vehicle.width_m / 2],
            [vehicle.length_m - vehicle.cg_to_rear_end_m, vehicle.width_m / 2],
            [-vehicle.cg_to_rear_end_m, vehicle.width_m / 2],
        ]
    )
    da = evaluate_dynamics(ta, vehicle, grid)
    db = evaluate_dynamics(tb, vehicle, grid - shift)
    # Far apart centres cannot be close bodies (a body lies within its length of its CG).
    near = np.hypot(da.x - db.x, da.y - db.y) < 2.0 * vehicle.length_m + 1.0
    if not near.any():
        return math.inf, math.nan

    def rects(d: object, keep: np.ndarray) -> np.ndarray:
        x, y = d.x[keep], d.y[keep]  # type: ignore[attr-defined]
        psi = np.where(np.isfinite(d.psi), d.psi, d.theta)[keep]  # type: ignore[attr-defined]
        c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
        px = x[:, None] + local[:, 0] * c - local[:, 1] * s
        py = y[:, None] + local[:, 0] * s + local[:, 1] * c
        return shapely.polygons(np.stack((px, py), axis=-1))

    gaps = shapely.distance(rects(da, near), rects(db, near))
    k = int(np.argmin(gaps))
    return float(gaps[k]), float(grid[near][k])


def _sound_sweep(
    ta: Trajectory, tb: Trajectory, shifts: np.ndarray, clearance: float, spacing: float
) -> list[tuple[float, float, float, bool]]:
    """(shift, reference gap, b's own time of it, conflict-free) for b departing at each shift,
    asserting on the way that the exact test is sound against the reference."""
    a = Motion.from_trajectory(ta, VEH, clearance, spacing_m=spacing)
    b = Motion.from_trajectory(tb, VEH, clearance, spacing_m=spacing)
    out = []
    for shift in shifts:
        gap, when = _reference_gaps(ta, tb, float(shift), VEH)
        cand, other = Placed(a, 0.0, "A"), [Placed(b, float(shift), "B")]
        free = conflict_free(cand, other, hold_goal=False, spacing_m=spacing)
        found = first_conflict(cand, other, hold_goal=False, spacing_m=spacing)
        assert free == (found is None), shift
        # Sound: no point of either footprint moves more than `spacing` between two samples,
        # so a miss leaves at least the clearance less twice that (1 mm for the linear poses).
        if free:
            assert gap >= clearance - 2.0 * spacing - 1e-3, (shift, gap)
        else:  # not far off: grown by c / 2 with square corners, a corner reaches c / 2 · √2
            assert gap < (0.5 + 0.5 * math.sqrt(2.0)) * clearance + 1e-3, (shift, gap)
        out.append((float(shift), gap, when - float(shift), free))
    return out


def test_exact_test_is_sound_against_a_dense_reference_at_the_heading_steps() -> None:
    # ψ steps by the sideslip angle within milliseconds where the speed crosses the creep speed
    # (and at the knots of planned routes): the exact test samples those steps one by one and
    # spaces the rest by the slower interior speed. A 1 ms shapely reference judges it.
    clearance, spacing = 0.1, 0.02
    ta = _planned([[0.0, 10.0], [10.0, 10.4], [20.0, 10.0]], [5.0, 5.0])
    crossing = _planned([[10.4, 0.0], [10.0, 10.0], [10.4, 20.0]], [5.0, 5.0])
    rows = _sound_sweep(ta, crossing, np.arange(-2.0, 2.0, 0.05), clearance, spacing)
    assert 10 < sum(free for *_, free in rows) < len(rows) - 10
    # b starts with its rear a little more than the clearance from a's path and leaves as a
    # passes: the bodies come closest within centimetres of the clearance at b's heading step.
    leaving = _planned([[10.0, 8.53], [11.0, 3.53], [10.0, -1.47]], [6.0, 6.0])
    b = Motion.from_trajectory(leaving, VEH, clearance, spacing_m=spacing)
    # Its heading step at the start moves a corner farther than `spacing`: cut into pieces.
    assert np.count_nonzero(b.fast_times(spacing) < 1.0) > 2
    rows = _sound_sweep(ta, leaving, np.arange(3.7, 4.6, 0.03), clearance, spacing)
    tight = [r for r in rows if abs(r[1] - clearance) < 0.03 and 0.3 < r[2] < 0.6]
    assert len(tight) >= 3 and {free for *_, free in tight} == {True, False}, tight
