"""A lower bound on any route's time (docs/model.md): shortest disc path driven with a 1-D profile.

The disc of radius width/2 centred on the CG lies inside the footprint, so every collision-free CG
path is at least as long as the disc's shortest path (computed on a roadmap whose grown obstacles
are *inscribed* polygons, so the computed length never exceeds the true one). Along that length the
vehicle accelerates at most at F_max(V)/m, brakes at most at (μ_t + μ_r)·g and never exceeds v_max;
the fastest rest-to-rest profile under those limits is integrated in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass

from scipy.optimize import brentq

from planner.geometry.world import World
from planner.search.roadmap import Roadmap
from planner.vehicle.parameters import GRAVITY_MPS2, Vehicle


@dataclass(frozen=True)
class LowerBound:
    """A lower bound on the route time.

    Attributes
    ----------
    distance_m : float
        Length of the disc's shortest path (m).
    time_s : float
        Fastest rest-to-rest time over that length (s).
    peak_speed_mps : float
        Highest speed of the 1-D profile (m/s).
    """

    distance_m: float
    time_s: float
    peak_speed_mps: float


def profile_time(distance_m: float, vehicle: Vehicle) -> tuple[float, float]:
    """Fastest rest-to-rest time (s) and peak speed (m/s) over ``distance_m`` on a straight line.

    Acceleration a(V) = F_max(V)/m (constant force up to the base speed P/F, then constant power),
    deceleration (μ_t + μ_r)·g, speed at most v_max. Closed-form phases; the peak speed of a
    profile without cruise is the root of s_acc(v) + v²/(2b) = distance.
    """
    if distance_m <= 0.0:
        return 0.0, 0.0
    m = vehicle.total_mass_kg
    force, power = vehicle.max_drive_force_n, vehicle.drive_power_w
    a0 = force / m
    vb = power / force
    b = (vehicle.friction_coefficient + vehicle.rolling_resistance_coefficient) * GRAVITY_MPS2
    vmax = vehicle.max_speed_mps

    def s_acc(v: float) -> float:
        if v <= vb:
            return v * v / (2.0 * a0)
        return vb * vb / (2.0 * a0) + m * (v**3 - vb**3) / (3.0 * power)

    def t_acc(v: float) -> float:
        if v <= vb:
            return v / a0
        return vb / a0 + m * (v * v - vb * vb) / (2.0 * power)

    def excess(v: float) -> float:
        return s_acc(v) + v * v / (2.0 * b) - distance_m

    if excess(vmax) <= 0.0:
        cruise = -excess(vmax)
        return t_acc(vmax) + cruise / vmax + vmax / b, vmax
    peak = float(brentq(excess, 0.0, vmax, xtol=1e-12, rtol=1e-12))
    return t_acc(peak) + peak / b, peak


def lower_bound(
    world: World,
    vehicle: Vehicle,
    start: tuple[float, float],
    goal: tuple[float, float],
    roadmap: Roadmap | None = None,
) -> LowerBound:
    """Lower bound on the time of any collision-free route from ``start`` to ``goal`` (CG, m).

    Parameters
    ----------
    roadmap : Roadmap, optional
        An inscribed roadmap of radius width/2 for ``world`` (built if not given; pass one to reuse
        it across many pairs).
    """
    if roadmap is None:
        roadmap = lower_bound_roadmap(world, vehicle)
    path = roadmap.shortest_path(start, goal)
    time_s, peak = profile_time(path.length_m, vehicle)
    return LowerBound(path.length_m, time_s, peak)


def lower_bound_roadmap(world: World, vehicle: Vehicle) -> Roadmap:
    """Optimistic roadmap of the disc of radius width/2 (inscribed grown shapes, no clearance).

    Three segments per quarter circle: the inscribed corners cut a path round an obstacle by
    under 2 cm more than eight would (measured on the shipped layouts), and the visibility graph
    has 2.4x fewer nodes, so it builds 7x faster (0.5 s instead of 3.5 s for the cell).
    """
    return Roadmap(world, vehicle.width_m / 2.0, quad_segs=3, outer=False)
