"""Dense feasibility check of a trajectory against every limit of the vehicle (docs/model.md).

The trajectory is sampled at most ``spacing_m`` of travel apart (1 cm by default), every interval
end included, and the single-track model is evaluated at every sample. The worst use of each limit
is reported, 1.0 being exactly at the limit:

- ``steering``: |δ| / δ_max, only where V ≥ creep speed
- ``speed``: V / v_max, or V over the lowest limit of the speed zones the footprint touches
  (:mod:`planner.geometry.zones`, the body heading ψ of the sample) where that is lower
- ``drive``: max(F_xR, 0) / F_max(V)
- ``friction_front``, ``friction_rear``: √(F_x² + F_y²) / (μ_t F_z), F_y counted only where
  V ≥ creep speed
- ``axle_load``: 1 − F_z / F_z,static on the less loaded axle (≥ 1 means a wheel lifts)
- ``creep``: creep speed / V at the samples farther than ``creep_zone_m`` (0.3 m) of travel from
  both ends (above 1: the vehicle crawls mid-route, where the lateral limits would not be
  checked; slowing down must never be a way through a bend tighter than the turning radius)

and, in radians, the heading errors in the direction form of docs/model.md:

- ``start_heading``: the angle between the first acceleration 2·d of interval 1 and the start
  heading θ_i (π if the vehicle starts backwards)
- ``goal_heading``: the angle between the opposite of the last acceleration and the arrival heading
  (the last deceleration must point against the arrival heading)

A trajectory is feasible iff every use is ≤ 1 + tolerance, every axle stays loaded (``axle_load``
< 1, no tolerance) and each given heading error is ≤ ``heading_tolerance_rad``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.geometry.collision import Footprint
from planner.geometry.zones import ZoneMap
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import DEFAULT_CREEP_SPEED_MPS, evaluate_dynamics
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle

#: The limits measured on the samples, in report order.
SAMPLED_LIMITS = (
    "steering",
    "speed",
    "drive",
    "friction_front",
    "friction_rear",
    "axle_load",
    "creep",
)
#: Travel (m) from each end within which the vehicle may be below the creep speed.
DEFAULT_CREEP_ZONE_M = 0.3
#: Default heading tolerance (rad).
DEFAULT_HEADING_TOLERANCE_RAD = 1e-3


@dataclass(frozen=True, eq=False)
class FeasibilityReport:
    """Result of :func:`check_feasibility`.

    Attributes
    ----------
    feasible : bool
        True iff no limit is violated (see :meth:`violated`).
    worst : dict[str, float]
        Worst use of each limit of ``SAMPLED_LIMITS`` (1.0 = at the limit), plus
        ``start_heading`` / ``goal_heading`` errors (rad) when those headings were given.
    worst_time : dict[str, float]
        Time (s) where each worst value occurs (0 and total_time for the headings).
    violation_times : ndarray, shape (k,)
        Sample times (s) where at least one sampled limit is violated, increasing.
    n_samples : int
        Number of samples checked.
    tolerance : float
        Relative tolerance on the uses.
    heading_tolerance_rad : float
        Tolerance on the heading errors (rad).
    """

    feasible: bool
    worst: dict[str, float]
    worst_time: dict[str, float]
    violation_times: NDArray[np.float64]
    n_samples: int
    tolerance: float
    heading_tolerance_rad: float

    def violated(self) -> list[str]:
        """Names of the violated limits, in report order."""
        return [
            name
            for name, value in self.worst.items()
            if not _passes(name, value, self.tolerance, self.heading_tolerance_rad)
        ]

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (no arrays)."""
        return {
            "feasible": self.feasible,
            "worst": dict(self.worst),
            "worst_time": dict(self.worst_time),
            "violated": self.violated(),
            "n_violation_samples": int(self.violation_times.size),
            "n_samples": self.n_samples,
            "tolerance": self.tolerance,
            "heading_tolerance_rad": self.heading_tolerance_rad,
        }


def _passes(name: str, value: float, tolerance: float, heading_tolerance_rad: float) -> bool:
    """Whether the worst value of limit ``name`` is acceptable (NaN never is)."""
    if name in ("start_heading", "goal_heading"):
        return value <= heading_tolerance_rad
    if name == "axle_load":
        return value < 1.0
    return value <= 1.0 + tolerance


def _angle_between(u: NDArray[np.float64], heading: float) -> float:
    """Angle (rad, in [0, π]) between vector ``u`` (2,) and the unit vector at ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    dot = float(u[0] * c + u[1] * s)
    cross = float(u[0] * s - u[1] * c)
    return math.atan2(abs(cross), dot)


def start_direction(traj: Trajectory) -> NDArray[np.float64]:
    """Direction the vehicle starts moving in: 2·d of interval 1, or 6·e if d vanishes."""
    d = np.array([traj.coeffs_x[0, 2], traj.coeffs_y[0, 2]])
    if np.any(d != 0.0):
        return 2.0 * d
    return 6.0 * np.array([traj.coeffs_x[0, 3], traj.coeffs_y[0, 3]])


def arrival_direction(traj: Trajectory) -> NDArray[np.float64]:
    """Direction of arrival: minus the final acceleration, or the jerk if that vanishes."""
    h = float(traj.durations[-1])
    cx, cy = traj.coeffs_x[-1], traj.coeffs_y[-1]
    acc = np.array([2.0 * cx[2] + 6.0 * cx[3] * h, 2.0 * cy[2] + 6.0 * cy[3] * h])
    if np.any(acc != 0.0):
        return -acc
    return 6.0 * np.array([cx[3], cy[3]])


def check_feasibility(
    traj: Trajectory,
    vehicle: Vehicle,
    *,
    start_heading: float | None = None,
    goal_heading: float | None = None,
    spacing_m: float = 0.01,
    creep_speed_mps: float = DEFAULT_CREEP_SPEED_MPS,
    tolerance: float = 0.01,
    heading_tolerance_rad: float = DEFAULT_HEADING_TOLERANCE_RAD,
    creep_zone_m: float = DEFAULT_CREEP_ZONE_M,
    zones: ZoneMap | None = None,
) -> FeasibilityReport:
    """Check ``traj`` against every limit of ``vehicle`` at least every ``spacing_m`` of travel.

    Parameters
    ----------
    traj : Trajectory
        The trajectory to check.
    vehicle : Vehicle
        Parameters (payload included).
    start_heading, goal_heading : float or None
        Start and arrival headings (rad); None skips that check.
    spacing_m : float
        Maximum travel between samples (m); every interval end is sampled too.
    creep_speed_mps : float
        Steering and lateral forces are checked only where V ≥ this (m/s).
    tolerance : float
        A use up to 1 + tolerance passes.
    heading_tolerance_rad : float
        A heading error up to this passes (rad).
    creep_zone_m : float
        Below the creep speed only within this travel (m) from the start and from the goal.
    zones : ZoneMap, optional
        Speed zones: the speed limit of a sample is the lowest of v_max and the limits of the
        zones its footprint touches.

    Raises
    ------
    PlannerError
        From the dynamics: the trajectory reaches the vehicle's critical (oversteer) speed.
    """
    if not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise PlannerError(f"tolerance must be a non-negative number, got {tolerance}")
    t = traj.dense_times(spacing_m)
    s = evaluate_dynamics(traj, vehicle, t, creep_speed_mps)
    static_front = vehicle.cg_to_rear_axle_m / vehicle.wheelbase_m
    static_rear = vehicle.cg_to_front_axle_m / vehicle.wheelbase_m
    m_g = vehicle.total_mass_kg * GRAVITY_MPS2
    pos = traj.evaluate(t)
    travelled = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pos, axis=0).T))])
    middle = (travelled > creep_zone_m) & (travelled < travelled[-1] - creep_zone_m)
    top = np.full(t.size, vehicle.max_speed_mps)
    if zones:
        psi = np.where(np.isfinite(s.psi), s.psi, s.theta)
        poses = np.column_stack([s.x, s.y, psi])
        top = np.minimum(top, zones.caps(Footprint.of(vehicle), poses))
    uses = {
        "steering": np.where(
            s.lateral_valid, np.abs(s.delta) / vehicle.max_steering_angle_rad, 0.0
        ),
        "speed": s.speed / top,
        "drive": np.maximum(s.fx_rear, 0.0) / s.drive_limit,
        "friction_front": s.friction_use_front,
        "friction_rear": s.friction_use_rear,
        "axle_load": np.maximum(
            np.maximum(
                1.0 - s.fz_front / (static_front * m_g), 1.0 - s.fz_rear / (static_rear * m_g)
            ),
            0.0,
        ),
        "creep": np.where(middle, creep_speed_mps / np.maximum(s.speed, 1e-300), 0.0),
    }
    worst: dict[str, float] = {}
    worst_time: dict[str, float] = {}
    bad = np.zeros(t.size, dtype=bool)
    for name in SAMPLED_LIMITS:
        u = np.nan_to_num(uses[name], nan=np.inf, posinf=np.inf)
        k = int(np.argmax(u))
        worst[name] = float(u[k])
        worst_time[name] = float(t[k])
        if not _passes(name, worst[name], tolerance, heading_tolerance_rad):
            bad |= u >= 1.0 if name == "axle_load" else u > 1.0 + tolerance
    if start_heading is not None:
        worst["start_heading"] = _angle_between(start_direction(traj), float(start_heading))
        worst_time["start_heading"] = 0.0
    if goal_heading is not None:
        worst["goal_heading"] = _angle_between(arrival_direction(traj), float(goal_heading))
        worst_time["goal_heading"] = traj.total_time
    feasible = all(
        _passes(name, value, tolerance, heading_tolerance_rad) for name, value in worst.items()
    )
    return FeasibilityReport(
        feasible=feasible,
        worst=worst,
        worst_time=worst_time,
        violation_times=t[bad],
        n_samples=int(t.size),
        tolerance=float(tolerance),
        heading_tolerance_rad=float(heading_tolerance_rad),
    )
