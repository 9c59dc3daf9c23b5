"""Dense feasibility check against hand-derived straight-line and circle cases, and headings.

A single rest-to-rest interval of length D and time T is x = D (3 s² − 2 s³) with s = τ/T: its peak
acceleration 6 D / T² sits at both ends (accelerating at the start, braking at the end) and its
peak speed 1.5 D / T in the middle. The limits' worst uses follow in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import PlannerError
from planner.timing.feasibility import SAMPLED_LIMITS, check_feasibility
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle, rbk

G = GRAVITY_MPS2


def straight(length: float, duration: float, direction: float = 0.0) -> Trajectory:
    start = np.array([5.0, 7.0])
    end = start + length * np.array([math.cos(direction), math.sin(direction)])
    return Trajectory.from_points(np.array([start, end]), [duration])


def start_uses(vehicle: Vehicle, acc: float) -> tuple[float, float]:
    """Drive use (at rest, limit max_drive_force_n) and rear friction use at the start."""
    m, mu_r = vehicle.total_mass_kg, vehicle.rolling_resistance_coefficient
    la, wb, h = vehicle.cg_to_front_axle_m, vehicle.wheelbase_m, vehicle.cg_height_m
    fx = m * acc + mu_r * m * G
    fz = m * (la * G + acc * h) / wb
    return fx / vehicle.max_drive_force_n, fx / (vehicle.friction_coefficient * fz)


def end_front_friction_use(vehicle: Vehicle, acc: float) -> float:
    """Front friction use at the end, braking at −acc with the front's brake share."""
    m, mu_r = vehicle.total_mass_kg, vehicle.rolling_resistance_coefficient
    lb, wb, h = vehicle.cg_to_rear_axle_m, vehicle.wheelbase_m, vehicle.cg_height_m
    fz = m * (lb * G + acc * h) / wb
    fx = -vehicle.brake_share_front * m * acc + mu_r * fz
    return abs(fx) / (vehicle.friction_coefficient * fz)


@pytest.mark.parametrize("payload", [0.0, 300.0])
def test_slow_straight_line_is_feasible_with_closed_form_uses(payload: float) -> None:
    vehicle = rbk().with_payload(payload)
    length, duration = 5.0, 6.0
    acc, vpeak = 6 * length / duration**2, 1.5 * length / duration
    report = check_feasibility(straight(length, duration, 0.4), vehicle, start_heading=0.4)
    assert report.feasible, report.violated()
    assert report.violated() == []
    drive, rear = start_uses(vehicle, acc)
    assert report.worst["drive"] == pytest.approx(drive, rel=1e-9)
    assert report.worst_time["drive"] == 0.0
    assert report.worst["friction_rear"] == pytest.approx(rear, rel=1e-9)
    assert report.worst["friction_front"] == pytest.approx(
        end_front_friction_use(vehicle, acc), rel=1e-6
    )
    assert report.worst_time["friction_front"] == pytest.approx(duration)
    assert report.worst["speed"] == pytest.approx(vpeak / vehicle.max_speed_mps, rel=1e-5)
    assert report.worst["steering"] == pytest.approx(0.0, abs=1e-9)
    # axle load: the front unloads by A h / (L_b g) at the start
    assert report.worst["axle_load"] == pytest.approx(
        acc * vehicle.cg_height_m / (vehicle.cg_to_rear_axle_m * G), rel=1e-9
    )
    assert set(SAMPLED_LIMITS) <= set(report.worst)
    assert report.n_samples >= length / 0.01
    assert report.violation_times.size == 0


def test_fast_straight_line_fails_on_the_drive() -> None:
    vehicle = rbk()
    length, duration = 5.0, 3.2  # peak speed 2.34 m/s: still on the constant-force motor curve
    acc = 6 * length / duration**2
    report = check_feasibility(straight(length, duration), vehicle, start_heading=0.0)
    assert not report.feasible
    assert report.violated() == ["drive"]
    drive, _ = start_uses(vehicle, acc)
    assert drive > 1.5
    assert report.worst["drive"] == pytest.approx(drive, rel=1e-9)
    assert report.violation_times.size > 0
    assert np.all(report.violation_times < duration / 2)
    assert report.to_dict()["violated"] == ["drive"]


def test_tolerance_decides_a_use_just_over_the_limit() -> None:
    vehicle = rbk()
    length = 5.0
    # pick T so that the drive use at the start is exactly 1.005
    m, mu_r = vehicle.total_mass_kg, vehicle.rolling_resistance_coefficient
    acc = (1.005 * vehicle.max_drive_force_n - mu_r * m * G) / m
    duration = math.sqrt(6 * length / acc)
    traj = straight(length, duration)
    loose = check_feasibility(traj, vehicle, tolerance=0.01)
    strict = check_feasibility(traj, vehicle, tolerance=0.0)
    assert loose.worst["drive"] == pytest.approx(1.005, rel=1e-9)
    assert loose.feasible
    assert strict.violated() == ["drive"]


def test_braking_and_traction_friction_with_a_strong_motor() -> None:
    vehicle = Vehicle(name="slippery", friction_coefficient=0.3, max_drive_force_n=3000.0)
    length, duration = 5.0, 3.5
    acc = 6 * length / duration**2
    report = check_feasibility(straight(length, duration), vehicle)
    _, rear = start_uses(vehicle, acc)
    front = end_front_friction_use(vehicle, acc)
    assert rear > 1.1 and front > 1.1
    assert report.violated() == ["friction_front", "friction_rear"]
    assert report.worst["friction_rear"] == pytest.approx(rear, rel=1e-9)
    assert report.worst["friction_front"] == pytest.approx(front, rel=1e-6)
    # the same route twice as slow is fine
    assert check_feasibility(straight(length, 2 * duration), vehicle).feasible


def test_too_fast_for_the_top_speed() -> None:
    vehicle = rbk()
    length, duration = 300.0, 45.0  # peak 10 m/s, drive and power curve not binding
    report = check_feasibility(straight(length, duration), vehicle)
    assert report.violated() == ["speed"]
    assert report.worst["speed"] == pytest.approx(10.0 / vehicle.max_speed_mps, rel=1e-6)
    assert report.worst_time["speed"] == pytest.approx(duration / 2, abs=0.01)


def test_lifting_a_wheel_is_infeasible() -> None:
    tall = Vehicle(name="tall", cg_height_m=1.5, max_drive_force_n=6000.0, drive_power_w=30000.0)
    length, duration = 5.0, 2.8
    acc = 6 * length / duration**2
    lift = acc * tall.cg_height_m / (tall.cg_to_rear_axle_m * G)
    assert lift > 1.0
    report = check_feasibility(straight(length, duration), tall)
    assert "axle_load" in report.violated()
    assert "friction_front" in report.violated()  # no load on the front axle: use is infinite
    assert report.worst["axle_load"] == pytest.approx(lift, rel=1e-9)
    assert report.worst["friction_front"] == math.inf


def arc(radius: float, speed: float, sweep: float = math.pi, ramp: int = 8) -> Trajectory:
    """Points every 5° on a circle; interval speeds ramp up (and down) over ``ramp`` intervals."""
    ang = np.linspace(0.0, sweep, round(sweep / math.radians(5)) + 1)
    points = radius * np.c_[np.cos(ang), np.sin(ang)]
    chord = np.hypot(*np.diff(points, axis=0).T)
    j = np.arange(chord.size)
    factor = np.minimum(1.0, np.minimum(j + 1, chord.size - j) / ramp)
    return Trajectory.from_points(points, chord / (speed * factor))


def test_tight_circle_fails_on_steering_above_creep_and_on_creep_below() -> None:
    vehicle = rbk()
    radius = 2.0  # L/R = 0.825 rad > 0.52 rad
    fast = check_feasibility(arc(radius, 0.5), vehicle)
    # (the ramp's first intervals run at 1/8 of the speed, below creep beyond the first 0.3 m)
    assert fast.violated() == ["steering", "creep"]
    # about L/R (the spline bends a little more where its speed ramps)
    assert fast.worst["steering"] == pytest.approx(
        vehicle.wheelbase_m / radius / vehicle.max_steering_angle_rad, rel=0.1
    )
    # Below the creep speed the steering angle is not evaluated, but crawling is allowed only in
    # the first and last 0.3 m of travel (docs/model.md): crawling through the bend is no way past
    # it.
    creeping = check_feasibility(arc(radius, 0.1), vehicle)
    assert creeping.worst["steering"] == 0.0
    assert creeping.violated() == ["creep"]
    # at most half the creep speed on the arc (0.1 m/s), slower still on the ramp
    assert creeping.worst["creep"] >= 0.2 / 0.1
    # a lower creep speed brings the steering back into the check
    low = check_feasibility(arc(radius, 0.1), vehicle, creep_speed_mps=0.05)
    assert "steering" in low.violated()


def test_creep_speed_allowed_only_near_the_ends() -> None:
    """A straight rest-to-rest cubic passes 0.2 m/s within its first and last 0.3 m only if it
    accelerates hard enough; a slow one is below creep farther out and fails on ``creep``."""
    vehicle = rbk()
    # x(τ) = L (3 u² − 2 u³), u = τ/T: speed 6 L u (1 − u)/T. Distance covered when the speed
    # first reaches v: solve 6 L u (1 − u)/T = v for u, then L (3u² − 2u³).
    for length, duration in ((10.0, 8.0), (2.0, 30.0), (4.0, 40.0), (6.0, 40.0)):
        disc = 1.0 - 4.0 * 0.2 * duration / (6.0 * length)
        u = (1.0 - math.sqrt(disc)) / 2.0 if disc >= 0.0 else math.inf
        reach = length * (3.0 * u**2 - 2.0 * u**3) if disc >= 0.0 else math.inf
        report = check_feasibility(straight(length, duration), vehicle)
        assert ("creep" in report.violated()) == (reach > 0.3 + 0.01), (length, reach)


def test_below_creep_speed_the_first_0_3_m_may_turn_a_quarter() -> None:
    """docs/model.md's creep rule exempts the lateral limits below 0.2 m/s within the first and
    last 0.3 m of travel: a route that leaves east, turns north within its first 0.3 m at about
    creep speed and drives on north passes the dense check, though at the turning radius
    (δ_max / L: 3.2 m) a quarter turn needs 5 m of arc. Why the lower bound ignores the
    stations' headings: a bound from the turning radius is not a bound of this model. The same
    turn 1 m farther out, after the creep zone, fails on the steering limit."""
    from planner.timing.leads import meet_headings

    vehicle = rbk()
    for shift, feasible in ((0.0, True), (1.0, False)):
        straight_out = [[0.0, 0.0]] + ([[0.5 * shift, 0.0]] if shift else [])
        bend = [[0.04 + shift, 0.0], [0.08 + shift, 0.06], [0.09 + shift, 0.16]]
        north = [[0.09 + shift, y] for y in (1.5, 5.0, 9.0, 12.0)]
        points = np.array(straight_out + bend + north)
        durations = np.full(points.shape[0] - 1, 1.0)
        durations[-4:] = (3.0, 2.5, 1.6, 2.2)
        points = meet_headings(points, durations, 0.0, math.pi / 2, flat=False)
        traj = Trajectory.from_points(points, durations)
        report = check_feasibility(traj, vehicle, start_heading=0.0, goal_heading=math.pi / 2)
        assert report.feasible == feasible, report.worst
        if feasible:  # heading north after 0.3 m of travel
            t = traj.dense_times(0.01)
            pos, vel = traj.evaluate(t, 0), traj.evaluate(t, 1)
            travelled = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pos, axis=0).T))]
            at = int(np.searchsorted(travelled, 0.3))
            assert math.atan2(vel[at, 1], vel[at, 0]) == pytest.approx(math.pi / 2, abs=0.02)
        else:
            assert "steering" in report.violated()


def test_wide_circle_is_feasible() -> None:
    report = check_feasibility(arc(10.0, 1.5), rbk())
    assert report.feasible, report.worst
    assert 0.1 < report.worst["steering"] < 1.0


@pytest.mark.parametrize("direction", [0.0, math.pi / 2, math.pi, 3 * math.pi / 2, 4.71])
def test_start_and_goal_heading_in_direction_form(direction: float) -> None:
    traj = straight(8.0, 8.0, direction)
    ok = check_feasibility(traj, rbk(), start_heading=direction, goal_heading=direction)
    assert ok.feasible, ok.worst
    assert ok.worst["start_heading"] == pytest.approx(0.0, abs=1e-9)
    assert ok.worst["goal_heading"] == pytest.approx(0.0, abs=1e-9)
    # the same path started backwards: the heading error is π
    back = check_feasibility(traj, rbk(), start_heading=direction + math.pi)
    assert back.violated() == ["start_heading"]
    assert back.worst["start_heading"] == pytest.approx(math.pi, abs=1e-9)
    arrive_back = check_feasibility(traj, rbk(), goal_heading=direction + math.pi)
    assert arrive_back.violated() == ["goal_heading"]
    side = check_feasibility(traj, rbk(), start_heading=direction + math.pi / 2)
    assert side.worst["start_heading"] == pytest.approx(math.pi / 2, abs=1e-9)
    slightly = check_feasibility(traj, rbk(), start_heading=direction + 0.01)
    assert slightly.violated() == ["start_heading"]
    assert check_feasibility(
        traj, rbk(), start_heading=direction + 0.01, heading_tolerance_rad=0.02
    ).feasible


def test_heading_of_a_curved_start_follows_the_first_acceleration() -> None:
    traj = Trajectory.from_points([[0.0, 0.0], [4.0, 3.0], [8.0, 0.0]], [4.0, 4.0])
    d = np.array([traj.coeffs_x[0, 2], traj.coeffs_y[0, 2]])
    heading = math.atan2(d[1], d[0])
    # independent: the direction of the first small displacement
    p = traj.evaluate([1e-4])[0]
    assert math.atan2(p[1], p[0]) == pytest.approx(heading, abs=1e-4)
    assert check_feasibility(traj, rbk(), start_heading=heading).worst["start_heading"] < 1e-9
    end = traj.evaluate([traj.total_time - 1e-4, traj.total_time])
    arrival = math.atan2(*(end[1] - end[0])[::-1])
    report = check_feasibility(traj, rbk(), goal_heading=arrival)
    assert report.worst["goal_heading"] < 1e-3
    assert "goal_heading" not in report.violated()


def test_above_the_critical_speed_is_an_error() -> None:
    soft = Vehicle(name="soft", cornering_stiffness_n_per_rad=2000.0)  # critical 2.9 m/s
    with pytest.raises(PlannerError, match="critical speed"):
        check_feasibility(straight(30.0, 10.0), soft)


def test_dense_sampling_holds_on_a_route() -> None:
    rng = np.random.default_rng(4)
    points = np.cumsum(rng.uniform(5.0, 15.0, size=(7, 2)), axis=0)
    traj = Trajectory.from_points(points, np.full(6, 9.0))
    report = check_feasibility(traj, rbk(), spacing_m=0.01)
    assert report.n_samples >= traj.length() / 0.01
    t = traj.dense_times(0.01)
    assert report.n_samples == t.size
    xy = traj.evaluate(t)
    assert np.hypot(*np.diff(xy, axis=0).T).max() <= 0.01
