"""Trajectory: clamped spline against scipy, continuity, sampling, length, JSON, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import CubicSpline

from planner.errors import TrajectoryInputError
from planner.timing.feasibility import check_feasibility
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import rbk


def random_case(rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray]:
    points = rng.uniform([0.0, 0.0], [90.0, 80.0], size=(m + 1, 2))
    durations = rng.uniform(0.5, 12.0, size=m)
    return points, durations


@pytest.mark.parametrize("m", [1, 2, 3, 5, 8, 12])
def test_matches_scipy_clamped_spline(m: int) -> None:
    rng = np.random.default_rng(100 + m)
    for _ in range(3):
        points, durations = random_case(rng, m)
        traj = Trajectory.from_points(points, durations)
        knots = np.concatenate(([0.0], np.cumsum(durations)))
        ref = CubicSpline(knots, points, bc_type="clamped")
        t = np.sort(rng.uniform(0.0, knots[-1], size=400))
        scale = np.abs(points).max()
        for k in range(4):
            got = traj.evaluate(t, derivative=k)
            want = ref(t, k)
            assert got.shape == (t.size, 2)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * scale)
        # at the knots themselves (both use the later interval; jerk jumps there)
        for k in range(3):
            np.testing.assert_allclose(traj.evaluate(knots, k), ref(knots, k), atol=1e-9 * scale)


def test_long_spline_matches_scipy() -> None:
    rng = np.random.default_rng(7)
    points, durations = random_case(rng, 400)
    traj = Trajectory.from_points(points, durations)
    ref = CubicSpline(traj.knot_times, points, bc_type="clamped")
    t = rng.uniform(0.0, traj.total_time, 2000)
    np.testing.assert_allclose(traj.evaluate(t, 1), ref(t, 1), atol=1e-8)


def poly_at(c: np.ndarray, tau: float, k: int) -> float:
    """k-th derivative of a + b τ + d τ² + e τ³ straight from the coefficients c = [a, b, d, e]."""
    a, b, d, e = (float(v) for v in c)
    return [
        a + b * tau + d * tau**2 + e * tau**3,
        b + 2 * d * tau + 3 * e * tau**2,
        2 * d + 6 * e * tau,
    ][k]


@pytest.mark.parametrize("m", [1, 4, 12])
def test_c2_at_knots_rest_at_ends_and_passes_points(m: int) -> None:
    rng = np.random.default_rng(m)
    points, durations = random_case(rng, m)
    traj = Trajectory.from_points(points, durations)
    cx, cy = traj.coeffs_x, traj.coeffs_y
    for j in range(m):
        start = [poly_at(cx[j], 0.0, 0), poly_at(cy[j], 0.0, 0)]
        end = [poly_at(cx[j], durations[j], 0), poly_at(cy[j], durations[j], 0)]
        np.testing.assert_allclose(start, points[j], atol=1e-12)
        np.testing.assert_allclose(end, points[j + 1], atol=1e-9)
    for j in range(m - 1):
        for k in (0, 1, 2):
            left = np.array([poly_at(c[j], durations[j], k) for c in (cx, cy)])
            right = np.array([poly_at(c[j + 1], 0.0, k) for c in (cx, cy)])
            np.testing.assert_allclose(left, right, atol=1e-9 * (1 + np.abs(left).max()))
    ends = [(cx[0], 0.0), (cx[-1], durations[-1]), (cy[0], 0.0), (cy[-1], durations[-1])]
    for c, tau in ends:
        assert poly_at(c, tau, 1) == pytest.approx(0.0, abs=1e-12)
    v = traj.evaluate(np.array([0.0, traj.total_time]), 1)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)


def test_knot_times_and_total_time() -> None:
    traj = Trajectory.from_points([[0, 0], [3, 4], [3, 10]], [2.0, 3.5])
    np.testing.assert_allclose(traj.knot_times, [0.0, 2.0, 5.5])
    assert traj.total_time == pytest.approx(5.5)
    assert traj.n_intervals == 2


def test_length_of_straight_interval_and_against_quadrature() -> None:
    traj = Trajectory.from_points([[1.0, 2.0], [4.0, 6.0]], [3.0])
    assert traj.length() == pytest.approx(5.0, rel=1e-12)
    rng = np.random.default_rng(3)
    points, durations = random_case(rng, 6)
    traj = Trajectory.from_points(points, durations)
    ref = CubicSpline(traj.knot_times, points, bc_type="clamped")
    total = sum(
        quad(lambda t: float(np.hypot(*ref(t, 1))), a, b, epsabs=1e-10, limit=200)[0]
        for a, b in zip(traj.knot_times[:-1], traj.knot_times[1:], strict=True)
    )
    assert traj.length() == pytest.approx(total, rel=1e-7)


@pytest.mark.parametrize("spacing", [0.05, 0.2])
def test_dense_times_spacing_and_knots(spacing: float) -> None:
    rng = np.random.default_rng(11)
    points, durations = random_case(rng, 5)
    traj = Trajectory.from_points(points, durations)
    t = traj.dense_times(spacing)
    assert t[0] == 0.0 and t[-1] == pytest.approx(traj.total_time, abs=1e-12)
    assert np.all(np.diff(t) > 0)
    for knot in traj.knot_times:
        assert np.min(np.abs(t - knot)) < 1e-9
    # travel between consecutive samples, measured on a 20x finer independent grid (scipy)
    ref = CubicSpline(traj.knot_times, points, bc_type="clamped")
    fine = (t[:-1, None] + np.diff(t)[:, None] * np.linspace(0, 1, 21)[None, :]).ravel()
    xy = ref(fine).reshape(t.size - 1, 21, 2)
    travel = np.hypot(*np.diff(xy, axis=1).transpose(2, 0, 1)).sum(axis=1)
    assert travel.max() <= spacing * (1 + 1e-9)
    assert travel.sum() == pytest.approx(traj.length(), rel=1e-4)
    # not wastefully dense: under 3x the minimum number of samples
    assert t.size < 3 * traj.length() / spacing


def test_max_interval_speed_against_fine_grid() -> None:
    rng = np.random.default_rng(5)
    points, durations = random_case(rng, 7)
    traj = Trajectory.from_points(points, durations)
    vmax = traj.max_interval_speeds()
    for j in range(traj.n_intervals):
        t = np.linspace(traj.knot_times[j], traj.knot_times[j + 1], 20001)
        speed = np.hypot(*traj.evaluate(t, 1).T)
        assert vmax[j] == pytest.approx(speed.max(), rel=1e-6)


def test_max_interval_speed_of_lower_degree_motions() -> None:
    # coefficients given directly: uniform motion (speed 1.5), then x = τ² (speed 2τ)
    traj = Trajectory(
        points=np.array([[0.0, 0.0], [3.0, 0.0], [7.0, 0.0]]),
        durations=np.array([2.0, 2.0]),
        coeffs_x=np.array([[0.0, 1.5, 0.0, 0.0], [3.0, 0.0, 1.0, 0.0]]),
        coeffs_y=np.zeros((2, 4)),
    )
    np.testing.assert_allclose(traj.max_interval_speeds(), [1.5, 4.0])
    t = traj.dense_times(0.1)
    assert np.hypot(*np.diff(traj.evaluate(t), axis=0).T).max() <= 0.1 + 1e-12


def test_json_round_trip() -> None:
    rng = np.random.default_rng(9)
    points, durations = random_case(rng, 4)
    traj = Trajectory.from_points(points, durations)
    intervals = traj.to_json_intervals()
    assert len(intervals) == 4
    assert set(intervals[0]) == {"duration", "x", "y"}
    assert all(isinstance(c, float) for c in intervals[2]["x"])
    back = Trajectory.from_json_intervals(points.tolist(), intervals)
    t = np.linspace(0.0, traj.total_time, 333)
    for k in range(4):
        np.testing.assert_array_equal(back.evaluate(t, k), traj.evaluate(t, k))


def test_json_intervals_must_meet_the_points() -> None:
    traj = Trajectory.from_points([[0, 0], [5, 0], [5, 5]], [2.0, 2.0])
    intervals = traj.to_json_intervals()
    intervals[1]["x"][0] += 0.5
    with pytest.raises(TrajectoryInputError, match="passing point 1"):
        Trajectory.from_json_intervals([[0, 0], [5, 0], [5, 5]], intervals)
    with pytest.raises(TrajectoryInputError, match="expected a list of 2 intervals"):
        Trajectory.from_json_intervals([[0, 0], [5, 0], [5, 5]], intervals[:1])
    with pytest.raises(TrajectoryInputError, match="duration"):
        Trajectory.from_json_intervals([[0, 0], [5, 0], [5, 5]], [{"x": [0] * 4}, {}])


@pytest.mark.parametrize(
    ("points", "durations", "message"),
    [
        ([[0, 0], [1, 1], [10.0, 5.0], [10.0, 5.0]], [1, 1, 1], r"passing points 2 and 3 coincide"),
        ([[0, 0], [1, math.nan]], [1], r"passing point 1 is not finite"),
        ([[0, 0], [math.inf, 1], [2, 2]], [1, 1], r"passing point 1 is not finite"),
        ([[0, 0]], [], r"at least 2"),
        ([[0, 0, 0], [1, 1, 1]], [1], r"shape \(m\+1, 2\)"),
        ([[0, 0], [1, 1], [2, 0]], [1.0], r"expected shape \(2,\)"),
        ([[0, 0], [1, 1], [2, 0]], [1.0, 0.0], r"interval time 1 must be a positive"),
        ([[0, 0], [1, 1]], [-2.0], r"interval time 0 must be a positive"),
        ([[0, 0], [1, 1]], [math.nan], r"interval time 0"),
        ([["a", 0], [1, 1]], [1.0], r"not an array of numbers"),
    ],
)
def test_bad_input_names_the_problem(points: object, durations: object, message: str) -> None:
    with pytest.raises(TrajectoryInputError, match=message):
        Trajectory.from_points(points, durations)  # type: ignore[arg-type]


def test_coincident_message_gives_the_place() -> None:
    with pytest.raises(TrajectoryInputError) as info:
        Trajectory.from_points(np.array([[0, 0], [1, 1], [10.0, 5.0], [10.0, 5.0]]), [1, 1, 1])
    assert str(info.value) == "passing points 2 and 3 coincide at (10.0, 5.0)"


def test_bad_evaluation_requests() -> None:
    traj = Trajectory.from_points([[0, 0], [1, 1]], [2.0])
    with pytest.raises(TrajectoryInputError, match="must lie in"):
        traj.evaluate([2.5])
    with pytest.raises(TrajectoryInputError, match="derivative"):
        traj.evaluate([1.0], derivative=4)
    with pytest.raises(TrajectoryInputError, match="spacing_m"):
        traj.dense_times(0.0)


def test_arrays_are_read_only() -> None:
    traj = Trajectory.from_points([[0, 0], [1, 1]], [2.0])
    with pytest.raises(ValueError, match="read-only"):
        traj.coeffs_x[0, 0] = 3.0


def test_slow_random_spline_is_dense_feasible() -> None:
    # a gentle route through nearby points at walking pace: every limit far from binding
    points = np.array([[0.0, 0.0], [8.0, 1.0], [16.0, -1.0], [24.0, 0.0]])
    traj = Trajectory.from_points(points, [12.0, 12.0, 12.0])
    report = check_feasibility(traj, rbk())
    assert report.feasible, report.worst
    assert report.n_samples >= traj.length() / 0.01
