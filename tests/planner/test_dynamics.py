"""Single-track dynamics against closed forms: straight lines, steady circles, load sums, energy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from planner.errors import PlannerError
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import dynamics_from_derivatives, evaluate_dynamics, traction_energy_j
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle, rbk

LATERAL = ("beta", "delta", "omega", "omega_dot", "slip_front", "slip_rear", "fy_front", "fy_rear")


Derivs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def circle(radius: float, speed: float, t: np.ndarray, ccw: bool = True) -> Derivs:
    """Exact position and derivatives 1..3 of uniform motion on a circle about the origin."""
    w = speed / radius * (1.0 if ccw else -1.0)
    ph = w * t + 0.3
    c, s = np.cos(ph), np.sin(ph)
    pos = radius * np.c_[c, s]
    vel = radius * w * np.c_[-s, c]
    acc = -radius * w**2 * np.c_[c, s]
    jerk = radius * w**3 * np.c_[s, -c]
    return pos, vel, acc, jerk


def steady_state(vehicle: Vehicle, radius: float, speed: float) -> tuple[float, float]:
    """Textbook steady cornering of the linear bicycle model: (δ, β) for equal axle stiffness C.

    δ = L/R + K a_y with the understeer gradient K = m (L_b − L_a) / (L C), and the sideslip of the
    velocity against the body β = L_b/R − m L_a V² / (L C R).
    """
    m, c = vehicle.total_mass_kg, vehicle.cornering_stiffness_n_per_rad
    la, lb, wb = vehicle.cg_to_front_axle_m, vehicle.cg_to_rear_axle_m, vehicle.wheelbase_m
    k = m * (lb - la) / (wb * c)
    delta = wb / radius + k * speed**2 / radius
    beta = lb / radius - m * la * speed**2 / (wb * c * radius)
    return delta, beta


def straight_traj(direction: float, length: float, duration: float) -> Trajectory:
    end = length * np.array([math.cos(direction), math.sin(direction)])
    start = np.array([2.0, -1.0])
    return Trajectory.from_points(np.array([start, start + end]), [duration])


@pytest.mark.parametrize("direction", [0.0, 0.7, math.pi / 2, 2.5, -2.0])
def test_straight_line_has_no_lateral_quantity(direction: float) -> None:
    # three collinear, evenly spaced points with equal times: the motion stays on the line
    u = np.array([math.cos(direction), math.sin(direction)])
    p0 = np.array([1.0, 1.0])
    traj = Trajectory.from_points(np.array([p0, p0 + 10 * u, p0 + 20 * u]), [4, 4])
    t = traj.dense_times(0.05)
    s = evaluate_dynamics(traj, rbk(), t)
    for name in LATERAL:
        np.testing.assert_allclose(getattr(s, name), 0.0, atol=1e-9, err_msg=name)
    assert s.lateral_valid.any()
    # heading along the line everywhere, including both ends at rest
    np.testing.assert_allclose(np.cos(s.theta - direction), 1.0, atol=1e-12)
    np.testing.assert_allclose(s.psi, s.theta)
    np.testing.assert_allclose(s.a_x, s.a_t, atol=1e-12)
    np.testing.assert_allclose(s.a_n, 0.0, atol=1e-9)


@pytest.mark.parametrize("speed", [0.3, 1.0, 4.0, 8.0])
@pytest.mark.parametrize("ccw", [True, False])
def test_steady_circle_matches_textbook(speed: float, ccw: bool) -> None:
    vehicle = rbk().with_payload(150.0)
    radius = 15.0
    t = np.linspace(0.0, 20.0, 9)
    s = dynamics_from_derivatives(t, *circle(radius, speed, t, ccw), vehicle)
    sign = 1.0 if ccw else -1.0
    delta, beta = steady_state(vehicle, radius, speed)
    np.testing.assert_allclose(s.delta, sign * delta, rtol=1e-10)
    np.testing.assert_allclose(s.beta, sign * beta, rtol=1e-10)
    np.testing.assert_allclose(s.omega, sign * speed / radius, rtol=1e-12)
    np.testing.assert_allclose(s.omega_dot, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.a_t, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.a_n, sign * speed**2 / radius, rtol=1e-12)
    m = vehicle.total_mass_kg
    # lateral balance F_yF + F_yR = m V²/R, and no yaw moment on a steady circle
    np.testing.assert_allclose(s.fy_front + s.fy_rear, sign * m * speed**2 / radius, rtol=1e-9)
    la, lb = vehicle.cg_to_front_axle_m, vehicle.cg_to_rear_axle_m
    np.testing.assert_allclose(la * s.fy_front - lb * s.fy_rear, 0.0, atol=1e-8)
    np.testing.assert_allclose(s.fz_front + s.fz_rear, m * GRAVITY_MPS2, rtol=1e-12)


@pytest.mark.parametrize("radius", [3.0, 10.0, 50.0])
def test_slow_circle_steers_wheelbase_over_radius(radius: float) -> None:
    vehicle = rbk()
    t = np.linspace(0.0, 5.0, 5)
    s = dynamics_from_derivatives(t, *circle(radius, 0.25, t), vehicle)
    np.testing.assert_allclose(s.delta, vehicle.wheelbase_m / radius, rtol=2e-3)


def test_spline_through_circle_points_steers_like_the_circle() -> None:
    vehicle = rbk()
    radius, speed = 10.0, 1.0
    ang = np.linspace(0.0, math.pi, 37)
    points = radius * np.c_[np.cos(ang), np.sin(ang)]
    chord = np.hypot(*np.diff(points, axis=0).T)
    traj = Trajectory.from_points(points, chord / speed)
    t = traj.dense_times(0.05)
    s = evaluate_dynamics(traj, vehicle, t)
    mid = (t > 0.3 * traj.total_time) & (t < 0.7 * traj.total_time)
    delta, _ = steady_state(vehicle, radius, speed)
    np.testing.assert_allclose(s.delta[mid], delta, rtol=0.02)
    np.testing.assert_allclose(s.speed[mid], speed, rtol=0.02)
    m = vehicle.total_mass_kg
    np.testing.assert_allclose((s.fy_front + s.fy_rear)[mid], m * speed**2 / radius, rtol=0.03)


def random_traj(seed: int, m: int = 5) -> Trajectory:
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, 60.0, size=(m + 1, 2))
    durations = rng.uniform(8.0, 16.0, size=m)
    return Trajectory.from_points(points, durations)


@pytest.mark.parametrize("payload", [0.0, 320.0])
def test_axle_loads_sum_to_weight_and_forces_balance(payload: float) -> None:
    vehicle = rbk().with_payload(payload)
    traj = random_traj(1)
    t = traj.dense_times(0.05)
    s = evaluate_dynamics(traj, vehicle, t)
    m = vehicle.total_mass_kg
    np.testing.assert_allclose(s.fz_front + s.fz_rear, m * GRAVITY_MPS2, rtol=1e-12)
    # in both the driving and the braking branch the tires deliver m A_x plus rolling resistance
    mu_r = vehicle.rolling_resistance_coefficient
    np.testing.assert_allclose(
        s.fx_front + s.fx_rear, m * s.a_x + mu_r * m * GRAVITY_MPS2, rtol=1e-9, atol=1e-9
    )
    braking = s.a_x <= 0
    np.testing.assert_allclose(s.fx_front[~braking], 0.0)
    np.testing.assert_allclose(
        (s.fx_front - s.rolling_front)[braking],
        vehicle.brake_share_front * m * s.a_x[braking],
        atol=1e-9,
    )
    # load transfer: the rear axle gains h/L * m A_x over its static share
    la, wb, h = vehicle.cg_to_front_axle_m, vehicle.wheelbase_m, vehicle.cg_height_m
    np.testing.assert_allclose(s.fz_rear, m * (la * GRAVITY_MPS2 + s.a_x * h) / wb)
    with np.errstate(divide="ignore"):
        np.testing.assert_allclose(s.drive_limit, np.minimum(1361.0, 3300.0 / s.speed))
    use = np.hypot(s.fx_rear, s.fy_rear) / (vehicle.friction_coefficient * s.fz_rear)
    np.testing.assert_allclose(s.friction_use_rear, use)
    np.testing.assert_allclose(s.torque_rear, s.fx_rear * vehicle.wheel_radius_m)
    np.testing.assert_allclose(s.psi, s.theta - s.beta)


def test_kinematics_against_finite_differences() -> None:
    traj = random_traj(2)
    vehicle = rbk()
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0.5, traj.total_time - 0.5, 500))
    knots = traj.knot_times
    t = t[np.min(np.abs(t[:, None] - knots[None, :]), axis=1) > 1e-3]  # the jerk jumps at knots
    eps = 1e-5
    s = evaluate_dynamics(traj, vehicle, t)
    hi = evaluate_dynamics(traj, vehicle, t + eps)
    lo = evaluate_dynamics(traj, vehicle, t - eps)

    def central(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return (a - b) / (2 * eps)

    dtheta = np.angle(np.exp(1j * (hi.theta - lo.theta))) / (2 * eps)
    np.testing.assert_allclose(s.omega, dtheta, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(s.a_t, central(hi.speed, lo.speed), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(s.omega_dot, central(hi.omega, lo.omega), rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(s.a_n, s.speed * s.omega, rtol=1e-12, atol=1e-12)


def test_heavier_payload_raises_loads_and_drive_force() -> None:
    traj = random_traj(3)
    t = traj.dense_times(0.05)
    light = evaluate_dynamics(traj, rbk(), t)
    heavy = evaluate_dynamics(traj, rbk().with_payload(400.0), t)
    assert np.all(heavy.fz_front + heavy.fz_rear > light.fz_front + light.fz_rear)
    np.testing.assert_allclose(heavy.a_x, light.a_x, atol=0.05)  # β changes ψ only a little
    driving = (light.a_x > 0.05) & (heavy.a_x > 0.05)
    assert driving.sum() > 100
    assert np.all(heavy.fx_rear[driving] > light.fx_rear[driving])


def test_below_creep_lateral_quantities_are_zero_and_ends_are_finite() -> None:
    traj = random_traj(4)
    t = traj.dense_times(0.01)
    s = evaluate_dynamics(traj, rbk(), t, creep_speed_mps=0.5)
    slow = s.speed < 0.5
    assert slow[0] and slow[-1]
    np.testing.assert_array_equal(s.lateral_valid, ~slow)
    for name in ("beta", "delta", "slip_front", "slip_rear", "fy_front", "fy_rear"):
        assert np.all(getattr(s, name)[slow] == 0.0), name
    for name, values in s.to_dict().items():
        assert np.all(np.isfinite(np.asarray(values, dtype=float))), name
    # at rest the heading is the direction the vehicle starts (ends) moving in
    acc0 = traj.evaluate([0.0], 2)[0]
    acc1 = traj.evaluate([traj.total_time], 2)[0]
    assert s.theta[0] == pytest.approx(math.atan2(acc0[1], acc0[0]))
    assert s.theta[-1] == pytest.approx(math.atan2(-acc1[1], -acc1[0]))
    assert s.a_x[0] > 0 and s.a_x[-1] < 0


def test_oversteer_critical_speed_raises() -> None:
    soft = Vehicle(name="soft", cornering_stiffness_n_per_rad=2000.0)
    critical = math.sqrt(1.65**2 * 2000.0 / (690.0 * (1.10 - 0.55)))
    assert soft.critical_speed_mps == pytest.approx(critical)
    assert critical < soft.max_speed_mps
    t = np.linspace(0.0, 2.0, 5)
    below = dynamics_from_derivatives(t, *circle(30.0, 0.9 * critical, t), soft)
    assert np.all(np.isfinite(below.delta))
    with pytest.raises(PlannerError, match="critical speed"):
        dynamics_from_derivatives(t, *circle(30.0, 1.05 * critical, t), soft)
    # and along a trajectory: 100 m in 20 s peaks at 7.5 m/s
    with pytest.raises(PlannerError, match=r"critical speed .* 'soft'"):
        evaluate_dynamics(straight_traj(0.0, 100.0, 20.0), soft, np.linspace(0, 20, 50))


def test_singular_steering_system_raises() -> None:
    # (β, δ) determinant C (C L + m L_a A_t) vanishes under braking A_t = −C L / (m L_a)
    soft = Vehicle(name="soft", cornering_stiffness_n_per_rad=1000.0)
    a_sing = -1000.0 * 1.65 / (690.0 * 1.10)
    t = np.array([0.1, 0.2])
    pos = np.zeros((2, 2))
    vel = np.array([[1.0, 0.0], [1.0, 0.0]])
    jerk = np.zeros((2, 2))
    ok = dynamics_from_derivatives(t, pos, vel, np.array([[0.5 * a_sing, 0.0]] * 2), jerk, soft)
    assert np.all(ok.delta == 0.0)
    with pytest.raises(PlannerError, match="singular"):
        dynamics_from_derivatives(t, pos, vel, np.array([[a_sing, 0.1]] * 2), jerk, soft)


def test_traction_energy_of_a_straight_interval_closed_form() -> None:
    vehicle = rbk().with_payload(100.0)
    length, duration = 20.0, 12.0
    traj = straight_traj(1.1, length, duration)
    m, g = vehicle.total_mass_kg, GRAVITY_MPS2
    mu_r, la, wb, h = (
        vehicle.rolling_resistance_coefficient,
        vehicle.cg_to_front_axle_m,
        vehicle.wheelbase_m,
        vehicle.cg_height_m,
    )

    def power(tau: float) -> float:
        # x = D (3 s² − 2 s³): V = 6 D s (1 − s) / T, A = 6 D (1 − 2 s) / T²
        s = tau / duration
        v = 6 * length * s * (1 - s) / duration
        a = 6 * length * (1 - 2 * s) / duration**2
        if a > 0:
            f = m * a + mu_r * m * g
        else:
            f = (1 - vehicle.brake_share_front) * m * a + mu_r * m * (la * g + a * h) / wb
        return max(f, 0.0) * v

    want = quad(power, 0.0, duration, points=[duration / 2], limit=200)[0]
    assert traction_energy_j(traj, vehicle) == pytest.approx(want, rel=1e-4)
    heavier = traction_energy_j(traj, vehicle.with_payload(400.0))
    assert heavier > want


def test_to_dict_has_every_field() -> None:
    traj = random_traj(6, m=2)
    s = evaluate_dynamics(traj, rbk(), np.array([0.0, 1.0, traj.total_time]))
    d = s.to_dict()
    assert len(d["speed"]) == 3
    assert {"lateral_valid", "psi", "torque_front", "drive_limit"} <= set(d)


def test_bad_creep_speed_is_an_error() -> None:
    traj = random_traj(6, m=2)
    with pytest.raises(PlannerError, match="creep_speed_mps"):
        evaluate_dynamics(traj, rbk(), np.array([0.0, 1.0]), creep_speed_mps=-0.1)
