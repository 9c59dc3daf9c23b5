"""The conflicting departure offsets of a pair of routes, worked out once (fleet.traffic.offsets).

References: the hand-computed crossing of two straight lines, the exact sampled test run at every
offset (:func:`first_conflict`, which does not use the offsets), and shapely polygons at the
conflict times reported.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from fleet.traffic.conflicts import conflict_free, first_conflict
from fleet.traffic.offsets import PairOffsets
from fleet.traffic.spacetime import Motion, Placed, grown_footprint
from planner.timing.feasibility import check_feasibility
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import rbk

VEH = rbk()
SPEED = 2.0
SPACING = 0.05


def straight(start: tuple[float, float], heading: float, t_end: float = 20.0) -> Motion:
    """Constant-speed straight motion at SPEED m/s (a hand-made motion, not a planned one)."""
    t = np.linspace(0.0, t_end, 2001)
    x = start[0] + SPEED * math.cos(heading) * t
    y = start[1] + SPEED * math.sin(heading) * t
    return Motion(grown_footprint(VEH, 0.0), t, x, y, np.full_like(t, heading))


def planned(points: list[list[float]], durations: list[float], clearance: float) -> Motion:
    traj = Trajectory.from_points(points, durations)
    assert check_feasibility(traj, VEH).feasible
    return Motion.from_trajectory(traj, VEH, clearance, spacing_m=SPACING)


def _held_tau(a: Motion, b: Motion) -> float | None:
    """The last sample time of ``b`` meeting ``a``'s goal (by shapely, not the code under test)."""
    goal = shapely.Polygon(a.footprint.corners(*a.end_pose)[0])
    hits = [
        t
        for t, x, y, q in zip(b.t, b.x, b.y, b.psi, strict=True)
        if shapely.Polygon(b.footprint.corners(x, y, q)[0]).intersects(goal)
    ]
    return max(hits) if hits else None


def _meet_at(a: Motion, dep: float, b: Motion, start: float, t: float) -> bool:
    """Shapely: do the two footprints (a held at its goal after arriving) meet at time ``t``?"""
    pa = a.poses_at(np.array([min(t - dep, a.duration)]))[0]
    pb = b.poses_at(np.array([t - start]))[0]
    poly_a = shapely.Polygon(a.footprint.corners(*pa)[0])
    return bool(poly_a.intersects(shapely.Polygon(b.footprint.corners(*pb)[0])))


def test_crossing_straight_lines_hand_computed() -> None:
    # A east along y = 0, B north along x = 0, both at 2 m/s from 20 m away: they meet iff A
    # departs less than (length + width) / 2 = 1.945 s after B, or before it by less than that.
    a = straight((-20.0, 0.0), 0.0)
    b = straight((0.0, -20.0), math.pi / 2)
    bound = (VEH.length_m + VEH.width_m) / 2.0
    pair = PairOffsets.of(a, b, None, SPACING)
    band = 0.4  # s: a coarse sample (0.2 m at 2 m/s) and its reach, on each side
    for d in np.arange(-6.0, 6.0, 0.01):
        verdict = pair.conflict(float(d), 0.0)
        if abs(d) < bound - band:
            assert verdict is not None and verdict is not False, d
            assert _meet_at(a, float(d), b, 0.0, float(verdict)), d
        elif abs(d) > bound + band:
            assert verdict is None, d
        elif abs(d) > bound + 1e-6:
            assert verdict is None or verdict is False, d  # free or left to the exact test


@pytest.mark.parametrize(("hold_goal", "seed"), [(False, 1), (True, 2), (True, 3)])
def test_verdicts_agree_with_the_exact_test_at_every_offset(hold_goal: bool, seed: int) -> None:
    rng = np.random.default_rng(seed)
    mid_a, mid_b = rng.uniform(-1.0, 1.0, 2)
    a = planned([[0.0, 10.0], [10.0, 10.0 + mid_a], [20.0, 10.0]], [5.0, 5.0], 0.15)
    # B crosses A's lane: half-way, or (with hold_goal) over A's goal.
    x = 20.0 if hold_goal else 10.0
    b = planned([[x + mid_b, 0.0], [x, 10.0], [x + 0.5, 20.0]], [5.0, 5.0], 0.15)
    held = _held_tau(a, b) if hold_goal else None
    pair = PairOffsets.of(a, b, held, SPACING)
    counts = {"free": 0, "sure": 0, "unknown": 0}
    for d in np.arange(-15.0, 15.0, 0.05) + rng.uniform(0.0, 0.05):
        exact = first_conflict(
            Placed(a, float(d), "A"), [Placed(b, 0.0, "B")], hold_goal=hold_goal, spacing_m=SPACING
        )
        verdict = pair.conflict(float(d), 0.0)
        if exact is not None and not hold_goal:
            # The earliest conflict lies in the candidate's times left to the exact test.
            tau = exact.time_s - float(d)
            assert any(lo <= tau <= hi for lo, hi in pair.moving_windows(float(d))), d
        if verdict is None:
            counts["free"] += 1
            assert exact is None, d
        elif verdict is False:
            counts["unknown"] += 1
        else:
            counts["sure"] += 1
            assert exact is not None, d
            assert _meet_at(a, float(d), b, 0.0, float(verdict)), d
    assert counts["free"] > 0 and counts["sure"] > 0
    assert counts["unknown"] <= 0.2 * sum(counts.values())


def test_conflict_free_keeps_its_answers() -> None:
    # The existence test (which uses the offsets) and the earliest-conflict test (which does
    # not) agree at every offset, brief contacts at the edges included.
    a = straight((-20.0, 0.0), 0.0)
    b = straight((0.0, -20.0), math.pi / 2)
    for d in np.arange(-2.5, 2.5, 0.013):
        placed = Placed(a, float(d), "A")
        other = [Placed(b, 0.0, "B")]
        free = conflict_free(placed, other, hold_goal=False, spacing_m=SPACING)
        assert free == (first_conflict(placed, other, hold_goal=False, spacing_m=SPACING) is None)


def test_the_other_way_round_from_the_negated_sets() -> None:
    # The sets of (b, a) come from those of (a, b): the maybe set equals the one worked out
    # directly, and the verdicts agree with the exact test at every offset.
    from fleet.traffic.offsets import _PairSets

    a = planned([[0.0, 10.0], [10.0, 10.3], [20.0, 10.0]], [5.0, 5.0], 0.15)
    b = planned([[10.4, 0.0], [10.0, 10.0], [10.5, 20.0]], [5.0, 5.0], 0.15)
    PairOffsets.of(a, b, None, SPACING)
    back = PairOffsets.of(b, a, None, SPACING)
    direct = _PairSets.of(b, a, SPACING)
    assert back.maybe_lo == direct.maybe_lo and back.maybe_hi == direct.maybe_hi
    counts = {"free": 0, "sure": 0}
    for d in np.arange(-15.0, 15.0, 0.05):
        exact = first_conflict(
            Placed(b, float(d), "B"), [Placed(a, 0.0, "A")], hold_goal=False, spacing_m=SPACING
        )
        verdict = back.conflict(float(d), 0.0)
        if verdict is None:
            counts["free"] += 1
            assert exact is None, d
        elif verdict is not False:
            counts["sure"] += 1
            assert exact is not None, d
            assert _meet_at(b, float(d), a, 0.0, float(verdict)), d
        if exact is not None:
            tau = exact.time_s - float(d)
            assert any(lo <= tau <= hi for lo, hi in back.moving_windows(float(d))), d
    assert counts["free"] > 0 and counts["sure"] > 0
