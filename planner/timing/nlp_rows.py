"""The symbolic pieces of the minimum-time NLP (:mod:`planner.timing.min_time_model`).

The clamped cubic spline of the passing positions as CasADi SX expressions of the interval times
(Thomas algorithm on the knot velocities), the creep-speed crossing times, and the scaled
constraint rows of one sample: speed, drive force and power, the two friction circles (with
load transfer and the conservative accelerating/braking blend), steering and the creep row, in
docs/model.md's sign convention.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle

#: Names of the per-sample constraint kinds, in row order within a lateral sample.
LATERAL_KINDS = (
    "speed",
    "drive",
    "drive_power",
    "friction_rear",
    "friction_front",
    "steering",
    "creep",
)
# Kinds that depend on the jerk, sampled on both sides of every interior knot: through ω̇ the
# sideslip β jumps at a knot, and with it δ, the lateral forces and A_x = a_t cos β − a_n sin β
# (so the drive force and power: 5.7 % over the motor curve just before a knot on the paper site's
# tight arc into ex3-start at 500 kg, where only the right limit was sampled).
JERK_KINDS = ("drive", "drive_power", "friction_rear", "friction_front", "steering")
#: Constraint kinds at a sample below the creep speed (no lateral force, no steering limit).
CREEP_KINDS = ("speed", "drive", "drive_power", "friction_rear", "friction_front")

# Layout of the vehicle parameter vector.
_VEHICLE_KEYS = (
    "mass",
    "yaw_inertia",
    "stiffness",
    "cg_front",
    "cg_rear",
    "cg_height",
    "friction",
    "rolling",
    "steer_max",
    "speed_limit",
    "force_max",
    "power",
    "brake_front",
)
N_VEHICLE = len(_VEHICLE_KEYS)
SPEED_LIMIT_INDEX = _VEHICLE_KEYS.index("speed_limit")

_EPS_V = 1e-6  # m/s: regularises V = sqrt(V² + ε²) where it is only used away from V = 0
_EPS_D = 1e-4  # m/s²: regularises the norms of the accelerations at rest
# m/s²: regularises |d| in the heading rows; far below any real start-up acceleration, so that
# slowing a route down (which shrinks d like 1/k²) keeps the rows' values
EPS_H = 1e-9
_BLEND_AX = 0.02  # m/s²: ε of the accelerating/braking blend of the tire forces
_NEWTON_STEPS = 6  # Newton steps for the creep-speed crossing times
_CREEP_ROW = 0.9  # share of the creep speed the lateral samples must keep
CROSSING_CAP = 0.45  # the crossing stays within this share of the interval


def vehicle_vector(vehicle: Vehicle, speed_limit_mps: float) -> NDArray[np.float64]:
    """The vehicle's parameters in the order the NLP expects, shape (N_VEHICLE,)."""
    return np.array(
        [
            vehicle.total_mass_kg,
            vehicle.total_yaw_inertia_kgm2,
            vehicle.cornering_stiffness_n_per_rad,
            vehicle.cg_to_front_axle_m,
            vehicle.cg_to_rear_axle_m,
            vehicle.cg_height_m,
            vehicle.friction_coefficient,
            vehicle.rolling_resistance_coefficient,
            vehicle.max_steering_angle_rad,
            speed_limit_mps,
            vehicle.max_drive_force_n,
            vehicle.drive_power_w,
            vehicle.brake_share_front,
        ]
    )


def _smoothstep(x: Any) -> Any:
    """C² step: 0 for x ≤ 0, 1 for x ≥ 1 (smootherstep 6x⁵ − 15x⁴ + 10x³ between)."""
    u = ca.fmin(ca.fmax(x, 0.0), 1.0)
    return u**3 * (10.0 + u * (-15.0 + 6.0 * u))


def spline_coefficients(p: Any, t: Any, m: int) -> tuple[list[Any], list[Any]]:
    """Coefficients (b, d, e) of each interval for x and y: lists of m (3, 2) SX rows."""
    inv = [1.0 / t[j] for j in range(m)]
    delta = [p[j + 1, :] - p[j, :] for j in range(m)]
    # Knot velocities v_1..v_{m-1} (v_0 = v_m = 0): for i = 1..m-1
    #   v_{i-1}/h_{i-1} + 2 (1/h_{i-1} + 1/h_i) v_i + v_{i+1}/h_i = 3 (Δ_{i-1}/h²_{i-1} + Δ_i/h²_i)
    n = m - 1
    vel: list[Any] = [ca.SX.zeros(1, 2) for _ in range(m + 1)]
    if n > 0:
        sub = [inv[i - 1] for i in range(1, m)]
        diag = [2.0 * (inv[i - 1] + inv[i]) for i in range(1, m)]
        sup = [inv[i] for i in range(1, m)]
        rhs = [3.0 * (delta[i - 1] * inv[i - 1] ** 2 + delta[i] * inv[i] ** 2) for i in range(1, m)]
        cp: list[Any] = [None] * n
        dp: list[Any] = [None] * n
        cp[0] = sup[0] / diag[0]
        dp[0] = rhs[0] / diag[0]
        for k in range(1, n):
            den = diag[k] - sub[k] * cp[k - 1]
            cp[k] = sup[k] / den
            dp[k] = (rhs[k] - sub[k] * dp[k - 1]) / den
        sol: list[Any] = [None] * n
        sol[n - 1] = dp[n - 1]
        for k in range(n - 2, -1, -1):
            sol[k] = dp[k] - cp[k] * sol[k + 1]
        for k in range(n):
            vel[k + 1] = sol[k]
    bs, ds, es = [], [], []
    for j in range(m):
        slope = delta[j] * inv[j]
        bs.append(vel[j])
        ds.append((3.0 * slope - 2.0 * vel[j] - vel[j + 1]) * inv[j])
        es.append((vel[j] + vel[j + 1] - 2.0 * slope) * inv[j] ** 2)
    return [bs, ds], es


def creep_crossing(acc0: Any, jerk_half: Any, creep: Any, cap: Any) -> Any:
    """Time σ > 0 where |σ (A + B σ)| = creep, by Newton from σ = creep/|A|, capped at ``cap``.

    The velocity near a rest point is ±σ (A + B σ) with A the acceleration at rest and B = 3 e.
    """
    a_norm = ca.sqrt(ca.sumsqr(acc0) + _EPS_D**2)
    b_norm = ca.sqrt(ca.sumsqr(jerk_half) + _EPS_D**2)
    # Start where σ (|A| + |B| σ) = creep (a lower bound of the crossing), then Newton.
    s = 2.0 * creep / (a_norm + ca.sqrt(a_norm**2 + 4.0 * b_norm * creep))
    s = ca.fmin(s, cap)
    for _ in range(_NEWTON_STEPS):
        w = acc0 + jerk_half * s
        g = ca.sumsqr(w)
        f = s**2 * g - creep**2
        df = 2.0 * s * g + 2.0 * s**2 * ca.dot(w, jerk_half)
        s = s - f / ca.fmax(df, 1e-9)
        s = ca.fmin(ca.fmax(s, 1e-6 * cap), cap)
    return s


def sample_rows(
    vel: Any,
    acc: Any,
    jerk: Any,
    veh: dict[str, Any],
    lateral: bool,
    rest_dir: Any = None,
    cap: Any = None,
) -> list[Any]:
    """Scaled constraint rows (each an SX column over the samples) for the given derivatives.

    ``vel``, ``acc``, ``jerk`` are (n, 2) SX. If ``rest_dir`` (n, 2) is given the samples are at
    rest and that is the direction of motion (θ); only the longitudinal rows are then meaningful.
    ``cap`` (n, 1) is each sample's speed limit (m/s; a speed zone's), else the vehicle's.
    """
    g = GRAVITY_MPS2
    m, mu, mur = veh["mass"], veh["friction"], veh["rolling"]
    la, lb, h = veh["cg_front"], veh["cg_rear"], veh["cg_height"]
    wb = la + lb
    vx, vy = vel[:, 0], vel[:, 1]
    ax, ay = acc[:, 0], acc[:, 1]
    v2 = vx**2 + vy**2
    speed = ca.sqrt(v2 + _EPS_V**2)
    if rest_dir is not None:
        nrm = ca.sqrt(rest_dir[:, 0] ** 2 + rest_dir[:, 1] ** 2 + _EPS_D**2)
        cos_t, sin_t = rest_dir[:, 0] / nrm, rest_dir[:, 1] / nrm
    else:
        cos_t, sin_t = vx / speed, vy / speed
    a_t = ax * cos_t + ay * sin_t
    a_n = -ax * sin_t + ay * cos_t
    if lateral:
        c, iz = veh["stiffness"], veh["yaw_inertia"]
        jx, jy = jerk[:, 0], jerk[:, 1]
        v2e = v2 + _EPS_V**2
        omega = (vx * ay - vy * ax) / v2e
        omega_dot = (vx * jy - vy * jx) / v2e - 2.0 * omega * a_t / speed
        w_v = omega / speed
        a12 = -(2.0 * c + m * a_t)
        a22 = (lb - la) * c
        r1 = m * a_n + c * (la - lb) * w_v
        r2 = iz * omega_dot + c * (la**2 + lb**2) * w_v
        det = c * (c * wb + m * la * a_t)
        delta = (r1 * a22 - a12 * r2) / det
        beta = (c * r2 - la * c * r1) / det
        fy_f = c * (delta - beta - la * w_v)
        fy_r = c * (-beta + lb * w_v)
        a_x = a_t * ca.cos(beta) - a_n * ca.sin(beta)
    else:
        a_x = a_t
    fz_f = m / wb * (lb * g - a_x * h)
    fz_r = m / wb * (la * g + a_x * h)
    share = veh["brake_front"]
    drive = m * a_x + mur * m * g
    # Conservative blend of the accelerating/braking branches (see the module docstring).
    rear_acc = _smoothstep((a_x + 2.0 * _BLEND_AX) / (2.0 * _BLEND_AX))
    front_brake = 1.0 - _smoothstep(a_x / (2.0 * _BLEND_AX))
    fx_r = rear_acc * drive + (1.0 - rear_acc) * ((1.0 - share) * m * a_x + mur * fz_r)
    fx_f = front_brake * (share * m * a_x + mur * fz_f)
    fric_scale = (mu * m * g) ** 2
    fr = fx_r**2 - (mu * fz_r) ** 2
    ff = fx_f**2 - (mu * fz_f) ** 2
    if lateral:
        fr = fr + fy_r**2
        ff = ff + fy_f**2
    rows = [
        v2 / (veh["speed_limit"] if cap is None else cap) ** 2 - 1.0,
        drive / veh["force_max"] - 1.0,
        drive * speed / veh["power"] - 1.0,
        fr / fric_scale,
        ff / fric_scale,
    ]
    if lateral:
        # Every lateral sample lies between the creep crossings after the start and before the
        # stop, where the vehicle must not crawl (docs/model.md): V ≥ creep, and every lateral limit
        # holds at whatever speed, so slowing down is never a way through a tight bend.
        rows.append(delta**2 / veh["steer_max"] ** 2 - 1.0)
        # (0.9 creep: the first and last sampled stretches start at the creep crossing, capped
        # at a share of their interval, and the dense check tests the crawl rule itself)
        rows.append(_CREEP_ROW**2 - v2 / veh["creep"] ** 2)
    return rows


def interval_derivatives(b: Any, d: Any, e: Any, tau: Any) -> tuple[Any, Any, Any]:
    """Velocity, acceleration, jerk (n, 2) of one interval at local times ``tau`` (n, 1)."""
    n = tau.shape[0]
    ones = ca.SX.ones(n, 1)
    vel = ones @ b + 2.0 * tau @ d + 3.0 * (tau**2) @ e
    acc = 2.0 * ones @ d + 6.0 * tau @ e
    jerk = 6.0 * ones @ e
    return vel, acc, jerk


def vehicle_dict(veh: Any) -> dict[str, Any]:
    out = {key: veh[i] for i, key in enumerate(_VEHICLE_KEYS)}
    out["creep"] = veh[N_VEHICLE]
    return out
