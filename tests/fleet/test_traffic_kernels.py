"""The compiled kernels of the conflict tests (fleet.traffic.kernels).

References: the numpy exact test over the whole motions (``_moving_conflict``, which the band
test of a pair of routes must agree with offset by offset, time included), ``np.interp``,
``np.cos`` and ``np.sin`` on the same inputs, and a brute-force loop over the departure grid
for the search's candidates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleet.traffic.conflicts import _band_args, _moving_conflict, _offsets, _pairs
from fleet.traffic.kernels import _pose_at, band_conflict, grid_candidates
from fleet.traffic.spacetime import Motion, Placed
from planner.timing.feasibility import check_feasibility
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import rbk

VEH = rbk()
SPACING = 0.02


def planned(points: list[list[float]], durations: list[float]) -> Motion:
    traj = Trajectory.from_points(points, durations)
    assert check_feasibility(traj, VEH).feasible
    return Motion.from_trajectory(traj, VEH, 0.1, spacing_m=SPACING)


def test_poses_between_samples_as_numpy_interpolates_them() -> None:
    rng = np.random.default_rng(4)
    t = np.concatenate(([0.0], np.cumsum(rng.uniform(1e-3, 0.2, 300))))
    x, y, q = rng.normal(size=(3, t.size))
    # Inside, outside, and exactly on the samples.
    v = np.concatenate((rng.uniform(-1.0, t[-1] + 1.0, 2000), t, [t[-1], -0.0]))
    got = np.array([_pose_at(float(u), t, x, y, q) for u in v])
    want = np.column_stack((np.interp(v, t, x), np.interp(v, t, y), np.interp(v, t, q)))
    assert np.array_equal(got, want)


@pytest.mark.parametrize("seed", [5, 6, 7])
def test_band_test_finds_the_exact_tests_first_conflict(seed: int) -> None:
    # At every offset the pair's sets leave to the exact test, the kernel's answer is the one
    # of the numpy exact test over the whole motions, to the bit: its samples are the exact
    # test's samples inside the windows outside which no conflict can be.
    rng = np.random.default_rng(seed)
    mid_a, mid_b = rng.uniform(-1.0, 1.0, 2)
    a = planned([[0.0, 10.0], [10.0, 10.0 + mid_a], [20.0, 10.0]], [5.0, 5.0])
    b = planned([[10.0 + mid_b, 0.0], [10.0, 10.0], [10.5, 20.0]], [5.0, 5.0])
    offsets = _offsets(a, b, False, SPACING)
    args = _band_args(a, b, False, SPACING, offsets)
    band, hits = 0, 0
    for d in np.arange(-12.0, 12.0, 0.01) + rng.uniform(0.0, 0.01):
        dep, start = 100.0 + float(d), 100.0
        if offsets.conflict(dep, start) is not False:
            continue
        band += 1
        other = Placed(b, start, "B")
        exact = _moving_conflict(a, dep, _pairs(a, other, False), SPACING)
        got = band_conflict(dep, start, *args)
        if exact is None:
            assert math.isnan(got), d
        else:
            hits += 1
            assert got == exact, d
    assert band > 20 and 0 < hits < band


def test_band_test_with_the_goal_held() -> None:
    # B drives over A's goal: with the goal held, a conflict is found whenever the exact test
    # finds one (and none when it finds none), at the exact test's time when B is still moving
    # through A's way.
    a = planned([[0.0, 10.0], [10.0, 10.3], [20.0, 10.0]], [5.0, 5.0])
    b = planned([[20.4, 0.0], [20.0, 10.0], [20.5, 20.0]], [5.0, 5.0])
    offsets = _offsets(a, b, True, SPACING)
    args = _band_args(a, b, True, SPACING, offsets)
    band = 0
    for d in np.arange(-15.0, 15.0, 0.01):
        dep, start = float(d), 0.0
        if offsets.conflict(dep, start) is not False:
            continue
        band += 1
        exact = _moving_conflict(a, dep, _pairs(a, Placed(b, start, "B"), True), SPACING)
        got = band_conflict(dep, start, *args)
        assert math.isnan(got) == (exact is None), d
        if exact is not None:
            assert got >= exact, d  # the earliest, or a later one found first
    assert band > 20


def _brute_force(
    deps: np.ndarray,
    moving: list[np.ndarray],
    starts: list[float],
    standing: list[np.ndarray],
    edge: float,
) -> tuple[list[int], list[int]]:
    """The departures to check and each reservation's first departure inside its superset, by
    looping over the grid (the definitions, not the kernel's search)."""
    n = deps.size
    shifted = [m + s for m, s in zip(moving, starts, strict=True)]
    every = sorted((float(lo), float(hi)) for m in shifted for lo, hi in m)
    union: list[list[float]] = []
    for lo, hi in every:  # components of the union of open intervals
        if union and lo < union[-1][1]:
            union[-1][1] = max(union[-1][1], hi)
        else:
            union.append([lo, hi])
    todo = []
    for k, d in enumerate(deps):
        deep = any(lo + edge < d < hi - edge for lo, hi in union)
        held = any(lo < d < hi for s in standing for lo, hi in s)
        if not (deep or held):
            todo.append(k)
    firsts = []
    for rows in [*shifted, *standing]:
        inside = [k for k, d in enumerate(deps) if any(lo < d < hi for lo, hi in rows)]
        firsts.append(inside[0] if inside else n)
    return todo, firsts


@pytest.mark.parametrize("seed", range(8))
def test_search_grid_against_a_loop_over_the_departures(seed: int) -> None:
    rng = np.random.default_rng(seed)
    earliest, step, n, edge = float(rng.uniform(0.0, 50.0)), 0.5, 120, 1.0
    deps = earliest + step * np.arange(n, dtype=float)
    moving, starts = [], []
    for _ in range(int(rng.integers(1, 4))):
        cuts = np.sort(rng.uniform(-30.0, 30.0, 2 * int(rng.integers(1, 4))))
        moving.append(cuts.reshape(-1, 2))
        starts.append(float(earliest + rng.uniform(-5.0, 40.0)))
    # Standing ones as the search builds them: the candidate's sample times meeting the pose.
    taus, sizes, windows, standing = [], [], [], []
    margin, duration = 0.05, 20.0
    for i in range(int(rng.integers(0, 3))):
        tau = np.sort(rng.uniform(0.0, duration, int(rng.integers(0, 6))))
        start = float(earliest + rng.uniform(-10.0, 50.0))
        end = math.inf if i == 0 else start + float(rng.uniform(0.0, 20.0))
        goal_hit = bool(rng.integers(0, 2))
        taus.append(tau)
        sizes.append(tau.size)
        windows.append((start, end, float(goal_hit)))
        if math.isinf(end) and tau.size:
            lo = -math.inf if goal_hit else start - float(tau[-1]) - margin
            rows = [(lo, math.inf)]
        else:
            rows = [(start - t - margin, end - t + margin) for t in tau]
            rows += [(-math.inf, end - duration)] if goal_hit else []
        standing.append(np.array(rows).reshape(-1, 2))
    todo, got_deps, firsts = grid_candidates(
        earliest,
        step,
        n,
        edge,
        np.concatenate(moving),
        np.array([m.shape[0] for m in moving], dtype=np.int64),
        np.array(starts),
        np.concatenate(taus) if taus else np.zeros(0),
        np.array(sizes, dtype=np.int64),
        np.array(windows).reshape(-1, 3),
        margin,
        duration,
        True,
    )
    want_todo, want_firsts = _brute_force(deps, moving, starts, standing, edge)
    assert np.array_equal(got_deps, deps)
    assert todo.tolist() == want_todo
    assert firsts.tolist() == want_firsts
