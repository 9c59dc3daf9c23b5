"""Forward-backward speed profile along a path: the fastest quasi-steady drive under the limits.

Along a path given by arc length s and signed curvature κ, the vehicle's speed is bounded point by
point (v_max, the cornering speed at which an axle's friction circle is used up by the lateral
force alone) and its tangential acceleration a by the limits of docs/model.md in quasi-steady form:

- lateral axle forces of a steady turn, F_yF = m a_n L_b / L and F_yR = m a_n L_a / L with
  a_n = V² κ (yaw balance L_a F_yF = L_b F_yR; ω̇ and the sideslip β are neglected);
- axle loads with longitudinal load transfer, F_zF = m/L (L_b g − a h), F_zR = m/L (L_a g + a h);
- accelerating (rear-wheel drive): F_xR = m a + μ_r m g ≤ F_max(V) = min(F, P/V) and
  F_xR² + F_yR² ≤ (μ_t F_zR)², F_yF² ≤ (μ_t F_zF)²;
- braking: F_xF = share · m a + μ_r F_zF, F_xR = (1 − share) · m a + μ_r F_zR, each axle inside
  its friction circle.

Each acceleration bound is the root of a quadratic in a (the friction circle with the load
transfer), so the profile is closed-form step by step: a forward pass from rest with the largest
acceleration, a backward pass from rest with the largest deceleration, the lower of the two and of
the cornering cap at every point. Between samples the acceleration is constant, so the time of a
step is 2 Δs / (v_i + v_{i+1}).

This is the timing the planner starts its minimum-time solve from, and the path-velocity
baseline the route benchmark compares the planned routes with. The passes run as compiled loops
(numba, once per machine), with the arithmetic in the order written here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle


@dataclass(frozen=True)
class SpeedProfile:
    """A rest-to-rest speed profile along a path.

    Attributes
    ----------
    arc_m : ndarray, shape (n,)
        Arc length of the samples (m), increasing from 0.
    speed_mps : ndarray, shape (n,)
        Speed at every sample (m/s); 0 at both ends.
    time_s : ndarray, shape (n,)
        Time at which each sample is reached (s), from 0.
    cap_mps : ndarray, shape (n,)
        Pointwise speed cap (v_max, the cornering speed or a speed zone's limit, m/s).
    """

    arc_m: NDArray[np.float64]
    speed_mps: NDArray[np.float64]
    time_s: NDArray[np.float64]
    cap_mps: NDArray[np.float64]

    @property
    def total_time_s(self) -> float:
        return float(self.time_s[-1])

    def time_at(self, arc_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Time (s) at which the profile reaches the given arc lengths (m), shape as ``arc_m``."""
        return np.asarray(np.interp(arc_m, self.arc_m, self.time_s), dtype=float)


# The vehicle's quasi-steady limits per unit mass (so the mass cancels): the parameter vector
# of the compiled loops below, in this order.
_M, _G, _MU, _MUR, _LA, _LB, _WB, _H, _SHARE, _FORCE, _POWER, _VLIM = range(12)


def _limit_vector(vehicle: Vehicle, speed_limit_mps: float) -> NDArray[np.float64]:
    return np.array(
        [
            vehicle.total_mass_kg,
            GRAVITY_MPS2,
            vehicle.friction_coefficient,
            vehicle.rolling_resistance_coefficient,
            vehicle.cg_to_front_axle_m,
            vehicle.cg_to_rear_axle_m,
            vehicle.wheelbase_m,
            vehicle.cg_height_m,
            vehicle.brake_share_front,
            vehicle.max_drive_force_n,
            vehicle.drive_power_w,
            speed_limit_mps,
        ]
    )


@njit(cache=True, nogil=True)
def _quadratic_max_root(qa: float, qb: float, qc: float) -> float:  # pragma: no cover
    """Largest x with qa x² + qb x + qc ≤ 0 (qa > 0), or -inf if there is none."""
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return -math.inf
    return (-qb + math.sqrt(disc)) / (2.0 * qa)


@njit(cache=True, nogil=True)
def _cornering_speed(p: NDArray[np.float64], kappa: float) -> float:  # pragma: no cover
    """Highest speed on curvature κ at a = 0 inside both friction circles (m/s)."""
    k = abs(kappa)
    if k < 1e-12:
        return math.inf
    # Rear: (μ_r g)² + (a_n L_a/L)² ≤ (μ g L_a/L)²; front: a_n L_b/L ≤ μ g L_b/L (a = 0).
    zr = p[_G] * p[_LA] / p[_WB]
    rear = (p[_MU] * zr) ** 2 - (p[_MUR] * p[_G]) ** 2
    an_rear = math.sqrt(max(rear, 0.0)) * p[_WB] / p[_LA]
    an_front = p[_MU] * p[_G]
    return math.sqrt(min(an_rear, an_front) / k)


@njit(cache=True, nogil=True)
def _cornering_caps(
    p: NDArray[np.float64], kappa: NDArray[np.float64]
) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """The speed limit and the cornering speed, the lower at every sample (m/s)."""
    out = np.empty(kappa.size)
    for i in range(kappa.size):
        out[i] = min(p[_VLIM], _cornering_speed(p, kappa[i]))
    return out


@njit(cache=True, nogil=True)
def _max_acceleration(p: NDArray[np.float64], v: float, kappa: float) -> float:  # pragma: no cover
    """Largest tangential acceleration (m/s², ≥ 0 or 0 if none) at speed v on curvature κ."""
    an = v * v * abs(kappa)
    fy_r = an * p[_LA] / p[_WB]  # per unit mass
    fy_f = an * p[_LB] / p[_WB]
    r0 = p[_MUR] * p[_G]
    drive = min(p[_FORCE], p[_POWER] / v if v > 0.0 else math.inf) / p[_M] - r0
    # Rear: (a + r0)² + fy_r² ≤ μ² ((L_a g + a h)/L)²
    c = p[_MU] / p[_WB]
    qa = 1.0 - (c * p[_H]) ** 2
    qb = 2.0 * r0 - 2.0 * c * c * p[_LA] * p[_G] * p[_H]
    qc = r0 * r0 + fy_r * fy_r - (c * p[_LA] * p[_G]) ** 2
    rear = _quadratic_max_root(qa, qb, qc) if qa > 0.0 else math.inf
    # Front: fy_f ≤ μ (L_b g − a h)/L
    front = (p[_LB] * p[_G] - fy_f / c) / p[_H] if p[_H] > 0.0 else math.inf
    return max(min(drive, rear, front), 0.0)


@njit(cache=True, nogil=True)
def _max_deceleration(p: NDArray[np.float64], v: float, kappa: float) -> float:  # pragma: no cover
    """Largest deceleration magnitude d (m/s², ≥ 0) at speed v on curvature κ."""
    an = v * v * abs(kappa)
    c = p[_MU] / p[_WB]
    out = math.inf
    # Front: F_xF = −share d + μ_r (L_b g + d h)/L, F_zF = (L_b g + d h)/L (per unit mass).
    # Rear:  F_xR = −(1 − share) d + μ_r (L_a g − d h)/L, F_zR = (L_a g − d h)/L.
    for axle in range(2):
        if axle == 0:
            share, z0, dz, fy = p[_SHARE], p[_LB] * p[_G], p[_H], an * p[_LB] / p[_WB]
        else:
            share, z0, dz, fy = 1.0 - p[_SHARE], p[_LA] * p[_G], -p[_H], an * p[_LA] / p[_WB]
        # (−share d + μ_r (z0 + dz d)/L)² + fy² ≤ μ² ((z0 + dz d)/L)²
        kx = -share + p[_MUR] * dz / p[_WB]  # F_x = kx d + x0
        x0 = p[_MUR] * z0 / p[_WB]
        kz = c * dz  # μ F_z = kz d + z1
        z1 = c * z0
        qa = kx * kx - kz * kz
        qb = 2.0 * (kx * x0 - kz * z1)
        qc = x0 * x0 + fy * fy - z1 * z1
        if abs(qa) < 1e-12:
            root = -qc / qb if qb < 0.0 else math.inf
        elif qa > 0.0:
            root = _quadratic_max_root(qa, qb, qc)
        else:  # the circle grows faster than the force: bounded only where it shrinks
            root = math.inf
        out = min(out, root)
    return max(out, 0.0)


@njit(cache=True, nogil=True)
def _forward_backward(
    p: NDArray[np.float64],
    ds: NDArray[np.float64],
    kappa: NDArray[np.float64],
    cap: NDArray[np.float64],
) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """The speeds (n,): forward from rest with the largest acceleration, backward from rest
    with the largest deceleration, each under ``cap``."""
    n = kappa.size
    v = np.empty(n)
    v[0] = 0.0
    for i in range(n - 1):
        # The bound of the step's start point holds over the step (Euler in v²).
        a = _max_acceleration(p, v[i], max(abs(kappa[i]), abs(kappa[i + 1])))
        v[i + 1] = min(cap[i + 1], math.sqrt(v[i] ** 2 + 2.0 * a * ds[i]))
    for i in range(n - 2, -1, -1):
        d = _max_deceleration(p, v[i + 1], max(abs(kappa[i]), abs(kappa[i + 1])))
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * d * ds[i]))
    return v


def speed_profile(
    arc_m: NDArray[np.float64],
    curvature: NDArray[np.float64],
    vehicle: Vehicle,
    speed_limit_mps: float | None = None,
    cap_mps: NDArray[np.float64] | None = None,
) -> SpeedProfile:
    """Fastest rest-to-rest quasi-steady speed profile along a path (see the module docstring).

    Parameters
    ----------
    arc_m : ndarray, shape (n,)
        Arc length of the path samples (m), strictly increasing from 0 (n ≥ 2).
    curvature : ndarray, shape (n,)
        Signed curvature at every sample (1/m).
    vehicle : Vehicle
        The vehicle, payload included.
    speed_limit_mps : float, optional
        Speed cap (default the vehicle's v_max).
    cap_mps : ndarray, shape (n,), optional
        A further speed cap at every sample (m/s; speed zones, ``inf`` where there is none).
    """
    s = np.asarray(arc_m, dtype=float)
    kappa = np.asarray(curvature, dtype=float)
    if s.ndim != 1 or s.size < 2 or kappa.shape != s.shape:
        raise ValueError("arc_m and curvature must be 1-D of the same length ≥ 2")
    ds = np.diff(s)
    if not np.all(ds > 0.0):
        raise ValueError("arc_m must be strictly increasing")
    p = _limit_vector(
        vehicle, vehicle.max_speed_mps if speed_limit_mps is None else speed_limit_mps
    )
    cap = _cornering_caps(p, kappa)
    if cap_mps is not None:
        extra = np.asarray(cap_mps, dtype=float)
        if extra.shape != s.shape or np.any(~(extra > 0.0)):
            raise ValueError("cap_mps must be positive, one per sample")
        cap = np.minimum(cap, extra)
    cap[0] = cap[-1] = 0.0
    v = _forward_backward(p, ds, kappa, cap)
    mean = v[:-1] + v[1:]
    dt = np.where(mean > 0.0, 2.0 * ds / np.maximum(mean, 1e-300), math.inf)
    times = np.concatenate([[0.0], np.cumsum(dt)])
    return SpeedProfile(arc_m=s, speed_mps=v, time_s=times, cap_mps=cap)


def straight_profile(length_m: float, vehicle: Vehicle, step_m: float = 0.05) -> SpeedProfile:
    """The profile of a straight line of ``length_m`` (m), sampled every ``step_m``."""
    n = max(2, math.ceil(length_m / step_m) + 1)
    s = np.linspace(0.0, length_m, n)
    return speed_profile(s, np.zeros(n), vehicle)
