"""A lower bound on any route's time (docs/model.md): shortest disc path driven with a 1-D profile.

The disc of radius width/2 centred on the CG lies inside the footprint, so every collision-free CG
path is at least as long as the disc's shortest path (computed on a roadmap whose grown obstacles
are *inscribed* polygons, so the computed length never exceeds the true one). Along that length the
vehicle accelerates at most at F_max(V)/m, brakes at most at (μ_t + μ_r)·g and never exceeds v_max;
the fastest rest-to-rest profile under those limits is integrated in closed form.

With speed zones, a start (goal) pose whose disc touches a zone keeps the zone's limit over the
first (last) metres of travel until the disc can have left it: at least the distance from the
pose to the boundary of the zone grown by the disc's radius (the travelled arc is at least the
displacement). The profile then has those capped stretches at its ends
(:func:`zoned_profile_time`); zones crossed on the way can be driven round, so they are left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import shapely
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


class _Limits1D:
    """The 1-D profile's limits: acceleration F_max(V)/m (constant force up to the base speed
    P/F, then constant power), deceleration (μ_t + μ_r)·g, speed v_max; the distance and time
    to accelerate from rest to a speed in closed form."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.m = vehicle.total_mass_kg
        self.power = vehicle.drive_power_w
        self.a0 = vehicle.max_drive_force_n / self.m
        self.vb = self.power / vehicle.max_drive_force_n
        self.b = (vehicle.friction_coefficient + vehicle.rolling_resistance_coefficient) * (
            GRAVITY_MPS2
        )
        self.vmax = vehicle.max_speed_mps

    def s_acc(self, v: float) -> float:
        if v <= self.vb:
            return v * v / (2.0 * self.a0)
        return self.vb * self.vb / (2.0 * self.a0) + self.m * (v**3 - self.vb**3) / (
            3.0 * self.power
        )

    def t_acc(self, v: float) -> float:
        if v <= self.vb:
            return v / self.a0
        return self.vb / self.a0 + self.m * (v * v - self.vb * self.vb) / (2.0 * self.power)

    def speed_after(self, distance_m: float) -> float:
        """Speed reached from rest over ``distance_m`` at full acceleration (m/s)."""
        if self.s_acc(self.vmax) <= distance_m:
            return self.vmax
        return float(
            brentq(lambda v: self.s_acc(v) - distance_m, 0.0, self.vmax, xtol=1e-12, rtol=1e-12)
        )


def profile_time(
    distance_m: float, vehicle: Vehicle, v_in: float = 0.0, v_out: float = 0.0
) -> tuple[float, float]:
    """Fastest time (s) and peak speed (m/s) over ``distance_m`` on a straight line, entered
    at ``v_in`` and left at ``v_out`` (rest to rest by default; both at most v_max).

    Acceleration a(V) = F_max(V)/m (constant force up to the base speed P/F, then constant power),
    deceleration (μ_t + μ_r)·g, speed at most v_max. Closed-form phases; the peak speed of a
    profile without cruise is the root of s_acc(v) − s_acc(v_in) + (v² − v_out²)/(2b) = distance.
    Where the distance is too short to go from one end speed to the other, the time at the
    higher of the speeds the stretch can reach (a bound, not a profile).
    """
    if distance_m <= 0.0:
        return 0.0, max(v_in, v_out)
    lim = _Limits1D(vehicle)
    b, vmax = lim.b, lim.vmax

    def excess(v: float) -> float:
        return lim.s_acc(v) - lim.s_acc(v_in) + (v * v - v_out * v_out) / (2.0 * b) - distance_m

    def time_at(v: float) -> float:
        return lim.t_acc(v) - lim.t_acc(v_in) + (v - v_out) / b

    if excess(vmax) <= 0.0:
        return time_at(vmax) - excess(vmax) / vmax, vmax
    low = max(v_in, v_out)
    if excess(low) >= 0.0:
        # too short to reach both end speeds: no profile has them; the speed never exceeds
        # the higher end speed plus what full acceleration adds over the stretch
        top = min(vmax, math.sqrt(low * low + 2.0 * lim.a0 * distance_m))
        return distance_m / top, top
    peak = float(brentq(excess, low, vmax, xtol=1e-12, rtol=1e-12))
    return time_at(peak), peak


def zoned_profile_time(
    distance_m: float,
    vehicle: Vehicle,
    start_cap: tuple[float, float] = (0.0, math.inf),
    goal_cap: tuple[float, float] = (0.0, math.inf),
) -> float:
    """Fastest rest-to-rest time (s) over ``distance_m`` with the speed capped over the first
    and the last metres: ``start_cap`` = (metres, m/s) from the start, ``goal_cap`` before the
    goal (the zones the end poses are in).

    The three stretches are bounded one by one: the start's from rest at full acceleration
    under its cap, the goal's braking to rest under its cap, the middle entered and left at
    the highest speeds those two allow (every faster way through them would break a cap).
    """
    lim = _Limits1D(vehicle)
    d0, c0 = start_cap
    d1, c1 = goal_cap
    d0 = min(max(d0, 0.0), distance_m)
    d1 = min(max(d1, 0.0), distance_m - d0)
    c0, c1 = min(c0, lim.vmax), min(c1, lim.vmax)
    if d0 <= 0.0 and d1 <= 0.0:
        return profile_time(distance_m, vehicle)[0]
    # start: accelerate from rest, at most c0, over d0
    v_in = min(c0, lim.speed_after(d0))
    t0 = lim.t_acc(v_in) + (d0 - lim.s_acc(v_in)) / v_in if v_in > 0.0 else 0.0
    # goal: brake to rest, at most c1, over d1
    v_out = min(c1, math.sqrt(2.0 * lim.b * d1))
    t1 = v_out / lim.b + (d1 - v_out * v_out / (2.0 * lim.b)) / v_out if v_out > 0.0 else 0.0
    t_mid, _ = profile_time(distance_m - d0 - d1, vehicle, v_in, v_out)
    return t0 + t_mid + t1


def end_zone_cap(world: World, radius_m: float, point: tuple[float, float]) -> tuple[float, float]:
    """(metres, m/s): how far a CG at ``point`` must travel before a disc of ``radius_m`` on it
    can have left the zones of ``world`` it touches, and their limit; (0, inf) outside every
    zone. Of several zones, the one that caps the longest time (metres / limit).

    A way out crosses the boundary of the zone grown by the radius at a point where the disc
    is on the floor and clear of the obstacles: the distance is the straight one to the nearest
    such point (an aisle between racks is left at its ends, not through the racks). The shapes
    are inscribed (chords inside the grown zone, the obstacles grown by less than the radius),
    so the points kept are a superset of the true ones and the distance never too long.
    """
    best = (0.0, math.inf)
    here = shapely.Point(point)
    blocked = world.union(radius_m, quad_segs=16, outer=False)
    x0, y0, x1, y1 = world.bounds
    floor = shapely.box(x0 + radius_m, y0 + radius_m, x1 - radius_m, y1 - radius_m)
    for z in world.zone_map.zones:
        grown = z.geometry().buffer(radius_m, quad_segs=16)
        if not grown.covers(here):
            continue
        exits = grown.boundary.intersection(floor).difference(blocked)
        out = math.inf if exits.is_empty else float(exits.distance(here))
        if out / z.max_speed_mps > best[0] / best[1]:
            best = (out, z.max_speed_mps)
    return best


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
    if world.zone_map:
        r = vehicle.width_m / 2.0
        capped = zoned_profile_time(
            path.length_m,
            vehicle,
            end_zone_cap(world, r, start),
            end_zone_cap(world, r, goal),
        )
        time_s = max(time_s, capped)
    return LowerBound(path.length_m, time_s, peak)


def lower_bound_roadmap(world: World, vehicle: Vehicle) -> Roadmap:
    """Optimistic roadmap of the disc of radius width/2 (inscribed grown shapes, no clearance).

    Three segments per quarter circle: the inscribed corners cut a path round an obstacle by
    under 2 cm more than eight would (measured on the shipped layouts), and the visibility graph
    has 2.4x fewer nodes, so it builds 7x faster (0.5 s instead of 3.5 s for the cell).
    """
    return Roadmap(world, vehicle.width_m / 2.0, quad_segs=3, outer=False)
