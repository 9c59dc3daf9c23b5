"""The naive travel model with speed zones: a trapezoidal profile that keeps to the zones' limits.

The constant-speed model drives the shortest collision-free CG path (a polyline) at most at its
set speed, accelerating and braking at its set rate. Along the path the footprint (heading
along each segment) meets the layout's speed zones under the rule of
:mod:`planner.geometry.zones`; where it does, the speed is at most the zone's limit too, and the
profile brakes before the zone at the set rate. Without zones the time is the closed-form
trapezoid of :func:`fleet.routes.trapezoid_time_s`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.geometry.collision import Footprint
from planner.geometry.zones import ZoneMap
from planner.vehicle.parameters import Vehicle

#: Travel between the poses whose zone limits are looked up (m).
STEP_M = 0.02


def zone_stretches(
    points: NDArray[np.float64], vehicle: Vehicle, zones: ZoneMap, step_m: float = STEP_M
) -> list[tuple[float, float, float]]:
    """Stretches (from m, to m, limit m/s) of a polyline where the footprint is in a zone.

    ``points`` (k, 2) are the path's start, bends and goal; the body heads along each segment.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if not zones or pts.shape[0] < 2:
        return []
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    keep = lengths > 0.0
    seg, lengths, starts = seg[keep], lengths[keep], pts[:-1][keep]
    total = float(lengths.sum())
    if total <= 0.0:
        return []
    arcs = np.linspace(0.0, total, max(2, math.ceil(total / step_m) + 1))
    ends = np.cumsum(lengths)
    j = np.minimum(np.searchsorted(ends, arcs, side="left"), lengths.size - 1)
    into = arcs - (ends[j] - lengths[j])
    xy = starts[j] + seg[j] * (into / lengths[j])[:, None]
    heading = np.arctan2(seg[j, 1], seg[j, 0])
    caps = zones.caps(Footprint.of(vehicle), np.column_stack([xy, heading]))
    out: list[tuple[float, float, float]] = []
    i = 0
    while i < arcs.size:
        if not math.isfinite(caps[i]):
            i += 1
            continue
        k = i
        while k + 1 < arcs.size and caps[k + 1] == caps[i]:
            k += 1
        # the stretch reaches half a step beyond its first and last poses
        lo = max(0.0, float(arcs[i]) - 0.5 * step_m)
        hi = min(total, float(arcs[k]) + 0.5 * step_m)
        out.append((lo, hi, float(caps[i])))
        i = k + 1
    return out


def zoned_time_s(
    distance_m: float,
    stretches: list[tuple[float, float, float]],
    speed_mps: float,
    acceleration_mps2: float,
    step_m: float = STEP_M,
) -> float:
    """Rest-to-rest time (s) over ``distance_m`` at most at ``speed_mps`` and, within each
    stretch, at most at its limit, accelerating and braking at ``acceleration_mps2``.

    A forward pass (full acceleration) and a backward pass (full braking) over a grid of
    ``step_m``; between grid points the acceleration is constant.
    """
    if distance_m <= 0.0:
        return 0.0
    n = max(2, math.ceil(distance_m / step_m) + 1)
    s = np.linspace(0.0, distance_m, n)
    cap = np.full(n, float(speed_mps))
    for lo, hi, limit in stretches:
        cap[(s >= lo) & (s <= hi)] = np.minimum(cap[(s >= lo) & (s <= hi)], limit)
    # a grid interval that overlaps a stretch holds its limit at both ends
    for lo, hi, limit in stretches:
        a = max(int(np.searchsorted(s, lo, side="right")) - 1, 0)
        b = min(int(np.searchsorted(s, hi, side="left")), n - 1)
        cap[a : b + 1] = np.minimum(cap[a : b + 1], limit)
    ds = float(s[1] - s[0])
    two_a_ds = 2.0 * acceleration_mps2 * ds
    v = np.empty(n)
    v[0] = 0.0
    for i in range(n - 1):
        v[i + 1] = min(cap[i + 1], math.sqrt(v[i] ** 2 + two_a_ds))
    v[-1] = 0.0
    for i in range(n - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + two_a_ds))
    mean = v[:-1] + v[1:]
    return float(np.sum(2.0 * ds / mean))
