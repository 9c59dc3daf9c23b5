"""Single-track (bicycle) dynamics along a trajectory, in the sign convention of docs/model.md.

Every quantity is derived from the path's time derivatives. With θ = atan2(ẏ, ẋ) the direction of
the velocity, V its magnitude and ψ = θ − β the body heading:

- ω = (ẋÿ − ẏẍ)/V² (the paper neglects β̇, so ω = θ̇), ω̇ = (ẋ y⃛ − ẏ x⃛)/V² − 2 ω A_t / V
- A_t = ẍ cos θ + ÿ sin θ, A_n = −ẍ sin θ + ÿ cos θ
- α_F = δ − β − L_a ω/V, α_R = −β + L_b ω/V, F_yF = C α_F, F_yR = C α_R
- F_yF + F_yR = m (A_n + A_t β) and L_a F_yF − L_b F_yR = I_z ω̇: linear in (β, δ), solved in
  closed form at every sample
- A_x = ẍ cos ψ + ÿ sin ψ; F_zF = m/L (L_b g − A_x h), F_zR = m/L (L_a g + A_x h)
- F_rF = μ_r F_zF, F_rR = μ_r F_zR; accelerating (A_x > 0): F_xF = 0, F_xR = m A_x + F_rR + F_rF;
  braking: F_xF = s m A_x + F_rF, F_xR = (1 − s) m A_x + F_rR with s = brake_share_front
- friction-circle use √(F_x² + F_y²)/(μ_t F_z) per axle; wheel torques F_x · wheel radius

m and I_z are the vehicle's total mass and yaw inertia (payload included).

**Creep speed.** The lateral quantities divide by V, and a rest-to-rest cubic has unbounded
curvature in its first and last centimetres, so below the creep speed (default 0.2 m/s) β, δ, the
slip angles and F_y are set to 0 and ``lateral_valid`` is False; ψ = θ there. The longitudinal
quantities are computed everywhere. At rest (V = 0) θ is the limit of the direction of motion: the
direction of the acceleration at t = 0, and its opposite at a later stop (arrival).

**Oversteer.** With L_a > L_b and equal tires the linear model oversteers: above the critical speed
√(L² C / (m (L_a − L_b))) its steady-state steering gain is infinite and the straight-line motion is
unstable, so the model is meaningless there. Any sample at or above the critical speed raises a
:class:`PlannerError`. Note that the inverse problem solved here (the path is given, find β and δ)
has the determinant C (C L + m L_a A_t), which does not depend on V; it vanishes only under a very
hard deceleration A_t = −C L/(m L_a). That case also raises (the determinant reaching ≤ 5 % of its
value at A_t = 0, or changing sign).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle

if TYPE_CHECKING:
    from planner.timing.trajectory import Trajectory

#: Default speed (m/s) below which lateral quantities are not computed.
DEFAULT_CREEP_SPEED_MPS = 0.2

# Speeds below this (m/s) count as rest: θ comes from the acceleration, ω and ω̇ are 0.
_REST_SPEED_MPS = 1e-9

# The 2x2 (β, δ) system is declared singular when its determinant falls to this share of C² L.
_DET_FLOOR = 0.05


@dataclass(frozen=True, eq=False)
class DynamicsSamples:
    """Every quantity of the single-track model at n sample times; each field has shape (n,).

    Units: t (s); x, y (m); speed (m/s); theta, beta, psi, delta, slip_front, slip_rear (rad);
    omega (rad/s); omega_dot (rad/s²); a_t, a_n, a_x (m/s²); fz_*, fx_*, fy_*, rolling_*,
    drive_limit (N); friction_use_* (1 = at the friction limit; inf if the axle load is ≤ 0);
    torque_* (N m); lateral_valid (bool, speed ≥ creep speed).
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    speed: NDArray[np.float64]
    theta: NDArray[np.float64]
    omega: NDArray[np.float64]
    omega_dot: NDArray[np.float64]
    beta: NDArray[np.float64]
    psi: NDArray[np.float64]
    delta: NDArray[np.float64]
    slip_front: NDArray[np.float64]
    slip_rear: NDArray[np.float64]
    a_t: NDArray[np.float64]
    a_n: NDArray[np.float64]
    a_x: NDArray[np.float64]
    fz_front: NDArray[np.float64]
    fz_rear: NDArray[np.float64]
    fx_front: NDArray[np.float64]
    fx_rear: NDArray[np.float64]
    fy_front: NDArray[np.float64]
    fy_rear: NDArray[np.float64]
    rolling_front: NDArray[np.float64]
    rolling_rear: NDArray[np.float64]
    drive_limit: NDArray[np.float64]
    friction_use_front: NDArray[np.float64]
    friction_use_rear: NDArray[np.float64]
    torque_front: NDArray[np.float64]
    torque_rear: NDArray[np.float64]
    lateral_valid: NDArray[np.bool_]

    def to_dict(self) -> dict[str, list[Any]]:
        """Every field as a plain list (for JSON or a data frame)."""
        return {f.name: getattr(self, f.name).tolist() for f in fields(self)}


def dynamics_from_derivatives(
    t: npt.ArrayLike,
    position: npt.ArrayLike,
    velocity: npt.ArrayLike,
    acceleration: npt.ArrayLike,
    jerk: npt.ArrayLike,
    vehicle: Vehicle,
    creep_speed_mps: float = DEFAULT_CREEP_SPEED_MPS,
) -> DynamicsSamples:
    """The single-track model from the path's derivatives at n samples.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times (s); only used to tell the start (t ≤ 0) from a later stop at rest.
    position, velocity, acceleration, jerk : array_like, shape (n, 2)
        (x, y) and its first three time derivatives (m, m/s, m/s², m/s³).
    vehicle : Vehicle
        Parameters; total mass and total yaw inertia are used.
    creep_speed_mps : float
        Lateral quantities are computed only where the speed is at least this (m/s).

    Raises
    ------
    PlannerError
        A sample at or above the vehicle's critical (oversteer) speed, or a singular (β, δ) system.
    """
    tt = np.asarray(t, dtype=float).ravel()
    p0, p1, p2, p3 = (
        np.asarray(a, dtype=float).reshape(-1, 2) for a in (position, velocity, acceleration, jerk)
    )
    n = tt.size
    if not (np.isfinite(creep_speed_mps) and creep_speed_mps >= 0.0):
        raise PlannerError(f"creep_speed_mps must be a non-negative number, got {creep_speed_mps}")
    if not (p0.shape[0] == p1.shape[0] == p2.shape[0] == p3.shape[0] == n):
        raise PlannerError("dynamics: t and the derivative arrays must have the same length")
    m = vehicle.total_mass_kg
    iz = vehicle.total_yaw_inertia_kgm2
    la, lb, wb = vehicle.cg_to_front_axle_m, vehicle.cg_to_rear_axle_m, vehicle.wheelbase_m
    c = vehicle.cornering_stiffness_n_per_rad
    h = vehicle.cg_height_m
    g = GRAVITY_MPS2

    xd, yd = p1[:, 0], p1[:, 1]
    xdd, ydd = p2[:, 0], p2[:, 1]
    xddd, yddd = p3[:, 0], p3[:, 1]
    speed = np.hypot(xd, yd)

    critical = vehicle.critical_speed_mps
    if n and float(speed.max()) >= critical:
        k = int(np.argmax(speed))
        raise PlannerError(
            f"the trajectory reaches {speed[k]:.2f} m/s at t = {tt[k]:.3f} s, at or above the "
            f"critical speed {critical:.2f} m/s of the oversteering vehicle '{vehicle.name}' "
            "(its linear single-track model is unstable there)"
        )

    moving = speed >= _REST_SPEED_MPS
    # Direction of motion: the velocity; at rest the acceleration (start) or its opposite (stop),
    # or the jerk if the acceleration vanishes too.
    sign = np.where(tt <= 0.0, 1.0, -1.0)
    dir_x = np.where(moving, xd, sign * xdd)
    dir_y = np.where(moving, yd, sign * ydd)
    no_dir = np.hypot(dir_x, dir_y) == 0.0
    dir_x = np.where(no_dir, xddd, dir_x)
    dir_y = np.where(no_dir, yddd, dir_y)
    theta = np.arctan2(dir_y, dir_x)
    cos_t, sin_t = np.cos(theta), np.sin(theta)

    a_t = xdd * cos_t + ydd * sin_t
    a_n = -xdd * sin_t + ydd * cos_t
    v_safe = np.where(moving, speed, 1.0)
    omega = np.where(moving, (xd * ydd - yd * xdd) / v_safe**2, 0.0)
    omega_dot = np.where(
        moving, (xd * yddd - yd * xddd) / v_safe**2 - 2.0 * omega * a_t / v_safe, 0.0
    )

    lateral = speed >= creep_speed_mps
    # (β, δ) from  C δ − (2C + m A_t) β = m A_n + C (L_a − L_b) ω/V
    #              L_a C δ + (L_b − L_a) C β = I_z ω̇ + C (L_a² + L_b²) ω/V
    v_lat = np.where(lateral, speed, 1.0)
    w_v = omega / v_lat
    a11, a12 = c, -(2.0 * c + m * a_t)
    a21, a22 = la * c, (lb - la) * c
    r1 = m * a_n + c * (la - lb) * w_v
    r2 = iz * omega_dot + c * (la**2 + lb**2) * w_v
    det = a11 * a22 - a12 * a21  # = C (C L + m L_a A_t)
    det_scale = c * c * wb
    bad = lateral & (det <= _DET_FLOOR * det_scale)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise PlannerError(
            f"the steering system of the single-track model is singular at t = {tt[k]:.3f} s "
            f"(tangential acceleration {a_t[k]:.2f} m/s² is too hard a braking for cornering "
            f"stiffness {c} N/rad)"
        )
    det_safe = np.where(lateral, det, det_scale)
    delta = np.where(lateral, (r1 * a22 - a12 * r2) / det_safe, 0.0)
    beta = np.where(lateral, (a11 * r2 - a21 * r1) / det_safe, 0.0)
    slip_front = np.where(lateral, delta - beta - la * w_v, 0.0)
    slip_rear = np.where(lateral, -beta + lb * w_v, 0.0)
    fy_front = c * slip_front
    fy_rear = c * slip_rear

    psi = theta - beta
    a_x = xdd * np.cos(psi) + ydd * np.sin(psi)
    fz_front = m / wb * (lb * g - a_x * h)
    fz_rear = m / wb * (la * g + a_x * h)
    mu_r = vehicle.rolling_resistance_coefficient
    rolling_front = mu_r * fz_front
    rolling_rear = mu_r * fz_rear
    accelerating = a_x > 0.0
    share = vehicle.brake_share_front
    fx_front = np.where(accelerating, 0.0, share * m * a_x + rolling_front)
    fx_rear = np.where(
        accelerating,
        m * a_x + rolling_rear + rolling_front,
        (1.0 - share) * m * a_x + rolling_rear,
    )
    drive_limit = vehicle.max_drive_force(speed)
    mu = vehicle.friction_coefficient
    friction_use_front = _friction_use(fx_front, fy_front, fz_front, mu)
    friction_use_rear = _friction_use(fx_rear, fy_rear, fz_rear, mu)
    r = vehicle.wheel_radius_m

    return DynamicsSamples(
        t=tt,
        x=p0[:, 0].copy(),
        y=p0[:, 1].copy(),
        speed=speed,
        theta=theta,
        omega=omega,
        omega_dot=omega_dot,
        beta=beta,
        psi=psi,
        delta=delta,
        slip_front=slip_front,
        slip_rear=slip_rear,
        a_t=a_t,
        a_n=a_n,
        a_x=a_x,
        fz_front=fz_front,
        fz_rear=fz_rear,
        fx_front=fx_front,
        fx_rear=fx_rear,
        fy_front=fy_front,
        fy_rear=fy_rear,
        rolling_front=rolling_front,
        rolling_rear=rolling_rear,
        drive_limit=drive_limit,
        friction_use_front=friction_use_front,
        friction_use_rear=friction_use_rear,
        torque_front=fx_front * r,
        torque_rear=fx_rear * r,
        lateral_valid=lateral,
    )


def _friction_use(
    fx: NDArray[np.float64], fy: NDArray[np.float64], fz: NDArray[np.float64], mu: float
) -> NDArray[np.float64]:
    """√(F_x² + F_y²)/(μ F_z); inf where the axle carries no load (a lifted wheel)."""
    loaded = fz > 0.0
    use: NDArray[np.float64] = np.where(
        loaded, np.hypot(fx, fy) / (mu * np.where(loaded, fz, 1.0)), np.inf
    )
    return use


def evaluate_dynamics(
    traj: Trajectory,
    vehicle: Vehicle,
    t: npt.ArrayLike,
    creep_speed_mps: float = DEFAULT_CREEP_SPEED_MPS,
) -> DynamicsSamples:
    """The single-track model along ``traj`` at global times ``t`` (shape (n,), s).

    See :func:`dynamics_from_derivatives` for the model, the creep speed and the errors.
    """
    tt = np.atleast_1d(np.asarray(t, dtype=float)).ravel()
    pos, vel, acc, jerk = traj.derivatives(tt)
    return dynamics_from_derivatives(tt, pos, vel, acc, jerk, vehicle, creep_speed_mps)


def traction_energy_j(traj: Trajectory, vehicle: Vehicle, spacing_m: float = 0.01) -> float:
    """Energy the drive delivers (J): ∫ max(F_xR, 0) · V dt, by the trapezoidal rule.

    The integrand is sampled at ``traj.dense_times(spacing_m)`` (every interval end included).
    """
    t = traj.dense_times(spacing_m)
    s = evaluate_dynamics(traj, vehicle, t)
    power = np.maximum(s.fx_rear, 0.0) * s.speed
    return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))
