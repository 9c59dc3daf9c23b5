"""Holding points on the way: where along a planned route an AGV can stop for traffic.

A layout's stations of kind ``holding`` are places in the aisles (typically just before a junction
or a narrow passage) where an AGV may stop and wait for the way ahead to be free. A trip whose
planned route passes over a holding point, close to it and heading its way, can also be driven as
legs between its holding points: rest-to-rest minimum-time trajectories that stop there and go on
from there. The route table plans those legs like any other route (:func:`leg_specs`).

Every stop costs time (braking to rest and pulling away again), so a trip drives its one-leg route
whenever that is free, and uses its legs only when it is not (:mod:`fleet.traffic.manager`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pathlib import Path

    from fleet.layout import Layout
    from fleet.routes import Progress, RouteTable
    from fleet.scenario import Scenario
    from planner.timing.trajectory import Trajectory

HOLDING_KIND = "holding"
"""The station kind of holding points."""

HOLD_END_GAP_M = 4.0
"""Holding points closer than this (m of path) to a route's start or end are not stops of it."""


def holds_along(
    traj: Trajectory,
    layout: Layout,
    *,
    radius_m: float,
    heading_rad: float,
    end_gap_m: float,
    max_holds: int,
    exclude: tuple[str, ...] = (),
) -> tuple[str, ...]:
    """The holding points a planned route passes over, in the order it reaches them.

    Parameters
    ----------
    traj : Trajectory
        The planned route.
    layout : Layout
        Its stations of kind ``holding`` are the candidates.
    radius_m : float
        The route's CG path must pass within this distance of the holding point (m).
    heading_rad : float
        ... with its direction of travel within this angle of the holding point's heading (rad).
    end_gap_m : float
        Holding points closer than this (m of path) to the route's start or end are left out: a
        stop there would save nothing.
    max_holds : int
        At most this many, evenly picked along the route when more qualify.
    exclude : tuple of str
        Stations left out (the route's own ends).

    Returns
    -------
    tuple of str
        Holding point names, ordered by the path length at which the route passes them.
    """
    candidates = [
        s for s in layout.stations.values() if s.kind == HOLDING_KIND and s.name not in exclude
    ]
    if not candidates or max_holds <= 0:
        return ()
    t = traj.dense_times(0.05)
    pos = np.asarray(traj.evaluate(t), dtype=float)
    vel = np.asarray(traj.evaluate(t, 1), dtype=float)
    seg = np.hypot(*np.diff(pos, axis=0).T)
    s_along = np.concatenate(([0.0], np.cumsum(seg)))
    length = float(s_along[-1])
    heading = np.arctan2(vel[:, 1], vel[:, 0])
    moving = np.hypot(vel[:, 0], vel[:, 1]) > 1e-6
    found: list[tuple[float, str]] = []
    for st in candidates:
        x, y, theta = st.pose
        d = np.hypot(pos[:, 0] - x, pos[:, 1] - y)
        turn = np.abs(np.angle(np.exp(1j * (heading - theta))))
        ok = (d <= radius_m) & moving & (turn <= heading_rad)
        if not ok.any():
            continue
        k = int(np.flatnonzero(ok)[np.argmin(d[ok])])
        at = float(s_along[k])
        if at < end_gap_m or length - at < end_gap_m:
            continue
        found.append((at, st.name))
    found.sort()
    if len(found) > max_holds:
        pick = np.linspace(0, len(found) - 1, max_holds).round().astype(int)
        found = [found[i] for i in sorted(set(pick.tolist()))]
    return tuple(name for _, name in found)


def leg_pairs(origin: str, destination: str, holds: tuple[str, ...]) -> list[tuple[str, str]]:
    """The legs (from, to) a trip with holding points ``holds`` may drive, without the trip itself.

    From every holding point the AGV can go on to the next one or straight to the destination
    (so a wait at a holding point ends in one drive-through leg when the rest of the way is free);
    from the origin to the first holding point.
    """
    points = [origin, *holds, destination]
    out: dict[tuple[str, str], None] = {}
    for i in range(len(points) - 1):
        out[(points[i], points[i + 1])] = None
        if i > 0:
            out[(points[i], destination)] = None
    out.pop((origin, destination), None)
    return list(out)


def next_legs(here: str, destination: str, holds: tuple[str, ...]) -> tuple[str | None, str | None]:
    """From ``here`` (the origin or one of ``holds``): the next holding point, and the destination.

    Returns ``(next_hold, destination)``; ``next_hold`` is None when no holding point is left.
    """
    if here in holds:
        rest = holds[holds.index(here) + 1 :]
    else:
        rest = holds
    return (rest[0] if rest else None), destination


def with_legs(
    scenario: Scenario,
    table: RouteTable,
    cache_path: Path | str | None,
    workers: int | None,
    progress: Progress | None,
) -> RouteTable:
    """``table`` with the holding points of its routes and the legs between them planned.

    Only with traffic management and its ``holding`` on, and only for layouts with holding
    points; the legs are planned (through the cache) like the trips themselves.
    """
    from fleet.routes import (
        RouteSpec,
        RouteTable,
        _cache_file,
        _cached_paths,
        _naive_time_s,
        _plan_dynamic,
    )

    spec = scenario.spec.traffic
    layout = scenario.layout
    if not (spec.enabled and spec.holding and layout.stations_of_kind(HOLDING_KIND)):
        return table
    holds: dict[tuple[str, str, str, float], tuple[str, ...]] = {}
    legs: dict[RouteSpec, None] = {}
    known = {r.spec for r in table.routes}
    for r in table.routes:
        s = r.spec
        traj = table.trajectory(s.from_station, s.to_station, s.payload_kg, s.vehicle_type)
        assert traj is not None
        found = holds_along(
            traj,
            layout,
            radius_m=spec.hold_radius_m,
            heading_rad=spec.hold_heading_rad,
            end_gap_m=HOLD_END_GAP_M,
            max_holds=spec.max_holds,
            exclude=(s.from_station, s.to_station),
        )
        if not found:
            continue
        holds[(s.vehicle_type, s.from_station, s.to_station, float(s.payload_kg))] = found
        for a, b in leg_pairs(s.from_station, s.to_station, found):
            leg = RouteSpec(s.vehicle_type, a, b, s.payload_kg)
            if leg not in known:
                legs[leg] = None
    if not holds:
        return table
    leg_list = list(legs)
    paths = _cached_paths(scenario, leg_list, _cache_file(cache_path))
    naive = {s: _naive_time_s(scenario, s, *paths[s]) for s in leg_list}
    planned = _plan_dynamic(scenario, leg_list, naive, cache_path, workers, progress)
    return RouteTable(
        (*table.routes, *planned.routes),
        "dynamic",
        table.cache_hits + planned.cache_hits,
        table.planned + planned.planned,
        holds=holds,
    )
