"""Minimum-time solver against a closed form, a second solver (SLSQP) and physical monotonicity.

One straight rest-to-rest interval of length D and time T is x = D (3u² − 2u³), u = τ/T: its speed
is v(u) = (6D/T)(u − u²) (peak 1.5 D/T at u = ½) and its acceleration a(u) = (6D/T²)(1 − 2u)
(peak +6D/T² at the start, −6D/T² at the end). Every limit is monotone in T, so the minimum time is
the largest of the per-limit minimum times (:func:`closed_form_time`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.optimize import brentq, minimize

from planner.errors import PlannerError, TrajectoryInputError, VehicleError
from planner.timing.feasibility import arrival_direction, check_feasibility, start_direction
from planner.timing.min_time import MinTimeResult, PlannerSettings, solve_min_time
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import dynamics_from_derivatives
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle, rbk

G = GRAVITY_MPS2
ACCURATE = PlannerSettings(feasibility_tolerance=0.002)
# One cubic, densely sampled and never refined: a refinement inserts knots, and two cubics are
# faster than the closed form of one.
ONE_CUBIC = PlannerSettings(feasibility_tolerance=0.002, samples_per_interval=60, max_refinements=0)


def dense_ok(result: MinTimeResult, vehicle: Vehicle, start: float, goal: float | None = None):
    """The returned trajectory passes the contract's dense check (default 1 % tolerance)."""
    assert result.trajectory is not None, result.message
    report = check_feasibility(result.trajectory, vehicle, start_heading=start, goal_heading=goal)
    assert report.feasible, report.violated()
    return report


def closed_form_time(vehicle: Vehicle, length: float) -> dict[str, float]:
    """Minimum T of one straight cubic interval under each limit separately (s)."""
    m, mu, mu_r = (
        vehicle.total_mass_kg,
        vehicle.friction_coefficient,
        vehicle.rolling_resistance_coefficient,
    )
    la, lb, wb, h = (
        vehicle.cg_to_front_axle_m,
        vehicle.cg_to_rear_axle_m,
        vehicle.wheelbase_m,
        vehicle.cg_height_m,
    )
    share = vehicle.brake_share_front
    rolling = mu_r * m * G
    # Peak acceleration A = 6 D / T² allowed by each limit (both ends of the interval).
    a_drive = (vehicle.max_drive_force_n - rolling) / m  # F_xR = m A + μ_r m g at the start
    a_rear_grip = (mu * la / wb - mu_r) * G / (1.0 - mu * h / wb)  # F_xR ≤ μ F_zR accelerating
    k = (mu + mu_r) / wb
    a_front_brake = k * lb * G / (share - k * h)  # |share m A − μ_r F_zF| ≤ μ F_zF at the end
    a_rear_brake = k * la * G / ((1.0 - share) + k * h)
    times = {
        "drive": math.sqrt(6.0 * length / a_drive),
        "friction_rear": math.sqrt(6.0 * length / a_rear_grip),
        "friction_front": math.sqrt(6.0 * length / a_front_brake),
        "friction_rear_braking": math.sqrt(6.0 * length / a_rear_brake),
        "speed": 1.5 * length / vehicle.max_speed_mps,
    }

    def peak_power(t: float) -> float:
        # P(u) = (A (1 − 2u) m + R) B (u − u²), A = 6D/T², B = 6D/T: a cubic in u; its maximum
        # on [0, 1] is at an end or a root of the quadratic P'(u).
        a, b = 6.0 * length / t**2, 6.0 * length / t
        c3, c2, c1 = 2.0 * m * a * b, -(3.0 * m * a + rolling) * b, (m * a + rolling) * b
        cand = [0.0, 1.0] + [
            r.real for r in np.roots([3 * c3, 2 * c2, c1]) if abs(r.imag) < 1e-12 and 0 < r.real < 1
        ]
        return max(c3 * u**3 + c2 * u**2 + c1 * u for u in cand)

    hi = 1.0
    while peak_power(hi) > vehicle.drive_power_w:
        hi *= 2.0
    times["power"] = brentq(lambda t: peak_power(t) - vehicle.drive_power_w, 1e-3, hi)
    return times


STRAIGHT_CASES = [
    ("drive", rbk(), 20.0),
    ("power", rbk(), 120.0),
    ("speed", replace(rbk(), max_speed_mps=3.0), 40.0),
    (
        "friction_front",
        replace(
            rbk(),
            max_drive_force_n=9000.0,
            drive_power_w=90000.0,
            friction_coefficient=0.3,
            brake_share_front=0.8,
        ),
        15.0,
    ),
]


@pytest.mark.parametrize(
    ("binding", "vehicle", "length"), STRAIGHT_CASES, ids=[c[0] for c in STRAIGHT_CASES]
)
def test_one_straight_interval_matches_the_closed_form(binding, vehicle, length):
    times = closed_form_time(vehicle, length)
    assert max(times, key=times.__getitem__) == binding  # the case exercises the intended limit
    heading = 0.7
    end = length * np.array([math.cos(heading), math.sin(heading)])
    result = solve_min_time(
        [[0.0, 0.0], end], vehicle, start_heading=heading, goal_heading=heading, settings=ONE_CUBIC
    )
    assert result.trajectory is not None and result.trajectory.n_intervals == 1
    assert result.ok, result.message
    dense_ok(result, vehicle, heading, heading)
    assert result.total_time == pytest.approx(max(times.values()), rel=3e-3)
    limit = "drive" if binding == "power" else binding
    assert limit in result.active_constraints


# --- a second, independent solver ---


def slsqp_min_time(
    points: NDArray[np.float64], vehicle: Vehicle, heading: float, t0: NDArray[np.float64]
) -> NDArray[np.float64]:
    """scipy SLSQP on the same problem, written from the dense check's definitions.

    Every limit's use (planner.vehicle.dynamics, numpy) at 60 uniform samples per interval plus the
    interval
    ends must be ≤ 1; the first acceleration must point along the heading (the angle between them
    is 0). Variables: log interval times.
    """
    creep = 0.2
    n = 60
    u = np.linspace(0.0, 1.0, n + 1)

    def uses(z: NDArray[np.float64]) -> NDArray[np.float64]:
        t = np.exp(z)
        traj = Trajectory.from_points(points, t)
        # Both one-sided limits at interior knots: sample each interval on its own closed range.
        j = np.repeat(np.arange(t.size), n + 1)
        tau = np.tile(u, t.size) * t[j]
        cx, cy = traj.coeffs_x[j], traj.coeffs_y[j]
        deriv = [
            np.stack(
                [
                    sum(c[:, i] * math.perm(i, k) * tau ** (i - k) for i in range(k, 4))
                    for c in (cx, cy)
                ],
                axis=1,
            )
            for k in range(4)
        ]
        s = dynamics_from_derivatives(
            traj.knot_times[j] + tau, *deriv, vehicle=vehicle, creep_speed_mps=creep
        )
        return np.concatenate(
            [
                np.where(s.lateral_valid, np.abs(s.delta) / vehicle.max_steering_angle_rad, 0.0),
                s.speed / vehicle.max_speed_mps,
                np.maximum(s.fx_rear, 0.0) / s.drive_limit,
                s.friction_use_front,
                s.friction_use_rear,
            ]
        )

    def heading_error(z: NDArray[np.float64]) -> float:
        d = start_direction(Trajectory.from_points(points, np.exp(z)))
        return math.atan2(
            d[0] * math.sin(heading) - d[1] * math.cos(heading),
            d @ [math.cos(heading), math.sin(heading)],
        )

    res = minimize(
        lambda z: float(np.sum(np.exp(z))),
        np.log(t0),
        jac=lambda z: np.exp(z),
        method="SLSQP",
        constraints=[
            {"type": "ineq", "fun": lambda z: 1.0 - uses(z)},
            {"type": "eq", "fun": heading_error},
        ],
        options={"maxiter": 200, "ftol": 1e-10},
    )
    assert res.success, res.message
    return np.exp(res.x)


SECOND_SOLVER_CASES = [
    (np.array([[0.0, 0.0], [8.0, 1.0], [15.0, 5.0]]), 0.0),
    (np.array([[0.0, 0.0], [10.0, 2.0], [18.0, 8.0], [22.0, 18.0]]), 0.05),
    (np.array([[0.0, 0.0], [12.0, -1.0], [22.0, 3.0], [30.0, 10.0], [45.0, 12.0]]), -0.15),
]


@pytest.mark.parametrize(("points", "heading"), SECOND_SOLVER_CASES)
def test_slsqp_reaches_the_same_optimum(points, heading):
    vehicle = rbk()
    result = solve_min_time(points, vehicle, start_heading=heading)
    assert result.ok, result.message
    dense_ok(result, vehicle, heading)
    rng = np.random.default_rng(7)
    start = result.durations * rng.uniform(1.02, 1.08, result.durations.size)
    t_slsqp = slsqp_min_time(points, vehicle, heading, start)
    assert np.sum(t_slsqp) == pytest.approx(result.total_time, rel=0.01)
    np.testing.assert_allclose(t_slsqp, result.durations, rtol=0.05)


@pytest.mark.parametrize(("points", "heading"), SECOND_SOLVER_CASES)
def test_a_start_short_of_the_optimum_and_a_slow_feasible_one_reach_the_same_optimum(
    points, heading
):
    """The SQP starts from the guess, which breaks sampled limits; started instead from times
    three times the optimum's (every limit met with room), it must end at the same optimum."""
    vehicle = rbk()
    fast = solve_min_time(points, vehicle, start_heading=heading)
    assert fast.ok, fast.message
    dense_ok(fast, vehicle, heading)
    slow = solve_min_time(
        points, vehicle, start_heading=heading, initial_durations=3.0 * fast.durations
    )
    assert slow.ok, slow.message
    dense_ok(slow, vehicle, heading)
    assert slow.total_time == pytest.approx(fast.total_time, rel=2e-3)


# --- physics ---


def test_heavier_payload_is_never_faster_and_slower_where_the_drive_binds():
    curve = np.array([[0.0, 0.0], [10.0, 2.0], [18.0, 8.0], [22.0, 18.0]])
    straight = np.array([[0.0, 0.0], [25.0, 0.0]])
    for points, heading in ((curve, 0.05), (straight, 0.0)):
        totals = []
        for payload in (0.0, 250.0, 500.0):
            vehicle = rbk().with_payload(payload)
            result = solve_min_time(points, vehicle, start_heading=heading, settings=ACCURATE)
            assert result.ok, result.message
            dense_ok(result, vehicle, heading)
            totals.append(result.total_time)
        assert totals[0] <= totals[1] * 1.002 and totals[1] <= totals[2] * 1.002
        if points is straight:  # drive-limited: T = sqrt(6 m D / (F − μ_r m g)) grows with m
            assert totals[0] < totals[1] < totals[2]
            m = rbk().with_payload(500.0).total_mass_kg
            expected = math.sqrt(6 * m * 25.0 / (1361.0 - 0.015 * m * G))
            assert totals[2] == pytest.approx(expected, rel=3e-3)


@pytest.mark.parametrize("theta", [0.0, math.pi / 2, math.pi, 3 * math.pi / 2])
def test_start_heading_holds_and_the_route_starts_forward(theta):
    local = np.array([[0.0, 0.0], [8.0, 1.0], [15.0, 5.0], [20.0, 12.0]])
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    points = local @ rot.T + [30.0, 40.0]
    vehicle = rbk()
    result = solve_min_time(points, vehicle, start_heading=theta)
    assert result.ok, result.message
    report = dense_ok(result, vehicle, theta)
    assert report.worst["start_heading"] < 1e-6
    traj = result.trajectory
    u = np.array([math.cos(theta), math.sin(theta)])
    assert start_direction(traj) @ u > 0.0
    moved = traj.evaluate(np.array([0.2]))[0] - points[0]
    assert moved @ u > 0.0 and abs(moved @ [-u[1], u[0]]) < 0.05 * np.linalg.norm(moved)


def test_goal_heading_holds_when_given():
    points = np.array([[0.0, 0.0], [10.0, 1.0], [18.0, 6.0], [22.0, 14.0], [22.0, 24.0]])
    goal = math.pi / 2 + 0.15
    vehicle = rbk()
    result = solve_min_time(points, vehicle, start_heading=0.0, goal_heading=goal)
    assert result.ok, result.message
    report = dense_ok(result, vehicle, 0.0, goal)
    assert report.worst["goal_heading"] < 1e-6
    arrive = arrival_direction(result.trajectory)
    assert math.atan2(arrive[1], arrive[0]) == pytest.approx(goal, abs=1e-6)
    free = solve_min_time(points, vehicle, start_heading=0.0)
    assert free.ok and free.total_time <= result.total_time * 1.002  # a constraint never helps


def test_repeat_solves_give_the_same_answer():
    points = np.array([[0.0, 0.0], [10.0, 2.0], [18.0, 8.0], [22.0, 18.0]])
    first = solve_min_time(points, rbk(), start_heading=0.05)
    solve_min_time(
        np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0], [9.0, 0.0]]), rbk(), start_heading=0.0
    )
    again = solve_min_time(points, rbk(), start_heading=0.05)
    assert first.ok and again.ok
    dense_ok(again, rbk(), 0.05)
    np.testing.assert_allclose(again.durations, first.durations, rtol=1e-6)


def test_samples_are_added_where_the_dense_check_fails():
    # 120 m straight: the power limit peaks between the samples, so the sampled optimum breaks it.
    points, vehicle = [[0.0, 0.0], [120.0, 0.0]], rbk()
    unrefined = solve_min_time(
        points, vehicle, start_heading=0.0, settings=replace(ACCURATE, max_refinements=0)
    )
    assert unrefined.status == "failed" and "drive" in unrefined.message
    assert unrefined.feasibility is not None and unrefined.feasibility.worst["drive"] > 1.01
    refined = solve_min_time(points, vehicle, start_heading=0.0, settings=ACCURATE)
    assert refined.ok and refined.refinements >= 1, refined.message
    dense_ok(refined, vehicle, 0.0)
    assert refined.total_time > unrefined.total_time


# --- bad input and impossible problems ---


def test_coincident_and_nan_points_are_named():
    with pytest.raises(TrajectoryInputError, match="coincide"):
        solve_min_time([[0, 0], [5, 5], [5, 5], [9, 9]], rbk(), start_heading=0.0)
    with pytest.raises(TrajectoryInputError, match="not finite"):
        solve_min_time([[0, 0], [math.nan, 5], [9, 9]], rbk(), start_heading=0.0)
    with pytest.raises(TrajectoryInputError, match="start_heading"):
        solve_min_time([[0, 0], [9, 9]], rbk(), start_heading=math.nan)
    with pytest.raises(TrajectoryInputError, match="initial_durations"):
        solve_min_time([[0, 0], [9, 9]], rbk(), start_heading=0.0, initial_durations=[-1.0])


def test_payload_above_the_maximum_is_named():
    with pytest.raises(VehicleError, match="payload_kg"):
        rbk().with_payload(600.0)


def test_vehicles_that_cannot_move_fail_clearly():
    weak = replace(rbk(), max_drive_force_n=80.0)  # below μ_r m g = 101.5 N
    with pytest.raises(PlannerError, match="rolling resistance"):
        solve_min_time([[0, 0], [10, 0]], weak, start_heading=0.0)
    # Critical (oversteer) speed below the creep speed: no speed the model covers is reachable.
    unstable = replace(rbk(), cornering_stiffness_n_per_rad=5.0)
    assert unstable.critical_speed_mps < 0.2
    with pytest.raises(PlannerError, match="critical"):
        solve_min_time([[0, 0], [10, 0]], unstable, start_heading=0.0)


def test_critical_speed_inside_the_speed_range_caps_the_speed():
    vehicle = replace(rbk(), cornering_stiffness_n_per_rad=3000.0)  # critical ≈ 4.6 m/s
    assert vehicle.critical_speed_mps < vehicle.max_speed_mps
    result = solve_min_time([[0, 0], [150, 0]], vehicle, start_heading=0.0)
    assert result.ok, result.message
    dense_ok(result, vehicle, 0.0)  # the dense check raises at or above the critical speed
    assert "critical_speed" in result.active_constraints
    assert result.total_time == pytest.approx(
        1.5 * 150 / (0.95 * vehicle.critical_speed_mps), rel=3e-3
    )


def test_unreachable_headings_are_infeasible_not_nonsense():
    # One interval is the straight chord: any other start heading is impossible.
    one = solve_min_time([[0, 0], [10, 0]], rbk(), start_heading=1.0)
    assert one.status == "infeasible" and "heading" in one.message and one.trajectory is None
    # Two intervals: the first acceleration ∝ (1 + 2r) Δ0 − r² Δ1 (r = t1/t2) lies between the
    # first chord and the reverse of the second, i.e. in (−π/2, 0) here; +π/2 cannot be met.
    two = solve_min_time([[0, 0], [10, 0], [10, 10]], rbk(), start_heading=math.pi / 2)
    assert two.status == "infeasible" and "start heading" in two.message
    assert math.isnan(two.total_time)


def test_settings_are_checked():
    with pytest.raises(PlannerError, match="samples_per_interval"):
        PlannerSettings(samples_per_interval=3)
    with pytest.raises(PlannerError, match="hessian"):
        PlannerSettings(hessian="newton")


def test_a_deadline_that_has_passed_stops_the_solve_with_a_search_limit_error():
    """The wall-time safety net is checked inside the solve (between SQP runs): a deadline
    already in the past stops it before the first run, whatever the machine's speed."""
    import time

    from planner.errors import SearchLimitError

    points = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    with pytest.raises(SearchLimitError, match="time_limit_s"):
        solve_min_time(points, rbk(), start_heading=0.0, deadline=time.perf_counter() - 1.0)
    # and no deadline is no limit: the same problem solves
    assert solve_min_time(points, rbk(), start_heading=0.0).trajectory is not None
