"""Default starting interval times and sample layouts for the minimum-time solver."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle

# Sample positions (share of the sampled stretch) packed next to a creep-speed crossing, where the
# start-up steering demand peaks and falls off like 1/τ.
_CROSSING_CLUSTER = (0.0, 0.004, 0.012, 0.03)


def base_samples(m: int, k: int) -> NDArray[np.float64]:
    """Normalised sample positions, shape (m, k), for m intervals and k samples per interval.

    Middle intervals: k uniform positions from the start knot (0) up to, not including, the end
    knot (the next interval samples it). First interval: a cluster next to the creep crossing
    (position 0) then uniform. Last interval: the start knot, uniform, then a cluster next to the
    creep crossing before the stop (position 1). With one interval both clusters.
    """
    cluster = np.array(_CROSSING_CLUSTER)
    nc = cluster.size
    if k < 2 * nc + 2:
        raise ValueError(f"need at least {2 * nc + 2} samples per interval, got {k}")
    c_end = 0.06
    out = np.empty((m, k))
    for j in range(m):
        if m == 1:
            mid = np.linspace(c_end, 1.0 - c_end, k - 2 * nc)
            mid[mid.size // 2] = 0.5  # the speed peak of a straight interval
            out[j] = np.concatenate([cluster, np.sort(mid), 1.0 - cluster[::-1]])
        elif j == 0:
            out[j] = np.concatenate([cluster, np.linspace(c_end, 1.0, k - nc, endpoint=False)])
        elif j == m - 1:
            out[j] = np.concatenate(
                [np.linspace(0.0, 1.0 - c_end, k - nc, endpoint=False), 1.0 - cluster[::-1]]
            )
        else:
            out[j] = np.arange(k) / k
    return out


def _segment_time(
    length: float, v_a: float, v_b: float, acc: float, dec: float, top: float
) -> float:
    """Time (s) to drive ``length`` from speed v_a to v_b with a trapezoidal profile."""
    peak = math.sqrt((2.0 * acc * dec * length + dec * v_a**2 + acc * v_b**2) / (acc + dec))
    peak = max(min(peak, top), v_a, v_b, 1e-6)
    d_acc = (peak**2 - v_a**2) / (2.0 * acc)
    d_dec = (peak**2 - v_b**2) / (2.0 * dec)
    cruise = max(length - d_acc - d_dec, 0.0)
    return (peak - v_a) / acc + (peak - v_b) / dec + cruise / peak


def trapezoid_durations(
    points: NDArray[np.float64], vehicle: Vehicle, speed_limit_mps: float, scale: float
) -> NDArray[np.float64]:
    """Interval times (m,) from a 1-D trapezoidal profile on the chords, times ``scale``.

    Acceleration at most (F_max − μ_r m g)/m, deceleration at most half the braking friction
    μ_t g/2, speed at most ``speed_limit_mps``, and at every interior passing point a speed cap
    √(a_lat R) with a_lat = μ_t g / 2 and R the radius of the circle through the chord ends.
    """
    g = GRAVITY_MPS2
    mass = vehicle.total_mass_kg
    acc = max(
        (vehicle.max_drive_force_n - vehicle.rolling_resistance_coefficient * mass * g) / mass, 0.05
    )
    dec = 0.5 * vehicle.friction_coefficient * g
    a_lat = 0.5 * vehicle.friction_coefficient * g
    seg = np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    m = lengths.size
    cap = np.full(m + 1, speed_limit_mps)
    cap[0] = cap[-1] = 0.0
    for i in range(1, m):
        u, w = seg[i - 1], seg[i]
        cross = abs(u[0] * w[1] - u[1] * w[0])
        dot = float(u @ w)
        turn = math.atan2(cross, dot)  # turning angle in [0, π]
        chord = min(lengths[i - 1], lengths[i])
        radius = chord / max(2.0 * math.sin(0.5 * turn), 1e-9)
        cap[i] = min(cap[i], math.sqrt(a_lat * radius), speed_limit_mps)
    v = cap.copy()
    for i in range(m):
        v[i + 1] = min(v[i + 1], math.sqrt(v[i] ** 2 + 2.0 * acc * lengths[i]))
    for i in range(m - 1, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * dec * lengths[i]))
    times = np.array(
        [_segment_time(lengths[i], v[i], v[i + 1], acc, dec, speed_limit_mps) for i in range(m)]
    )
    return scale * times
