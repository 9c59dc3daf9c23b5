"""A check over a whole run that no two AGV footprints overlap at any time (dense in time).

Each AGV's timeline is rebuilt from the run's ``agv_intervals``: during a travel state
(``travel_empty``, ``travel_loaded``, ``parking``) it follows the planned trajectory of that trip
from the interval's start; otherwise it stands docked at the station it last reached (its home at
first). Moving footprints are compared on time-aligned samples no more than ``spacing_m`` of motion
apart (:mod:`fleet.traffic.spacetime`), after a conservative prefilter
(:func:`fleet.traffic.departures.may_conflict`); standing ones exactly.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import TYPE_CHECKING

import shapely

from fleet.errors import FleetError
from fleet.traffic.conflicts import first_conflict
from fleet.traffic.departures import may_conflict
from fleet.traffic.manager import TRAVEL_STATES
from fleet.traffic.spacetime import (
    Motion,
    Placed,
    Standing,
    grown_footprint,
)

if TYPE_CHECKING:
    import pandas as pd

    from fleet.routes import RouteTable
    from fleet.scenario import Scenario


@dataclass(frozen=True)
class Overlap:
    """Two footprints overlap: ``agv`` and ``other`` at ``time_s`` (s)."""

    time_s: float
    agv: str
    other: str
    kind: str  # "moving" (both, or agv moving past other) / "standing" (both standing)
    where: str  # the trip or the station of ``agv``

    def __str__(self) -> str:
        return (
            f"t={self.time_s:.2f} s: {self.agv} ({self.where}) overlaps {self.other} ({self.kind})"
        )


@dataclass(frozen=True)
class OverlapReport:
    """Result of :func:`check_no_overlap`.

    Attributes
    ----------
    overlaps : tuple of Overlap
        At most one per pair of items (a trip or a standing window) of two AGVs, by time.
    n_trips : int
        Trips checked.
    clearance_m : float
        Gap required between bodies (m); 0 checks for overlap proper.
    """

    overlaps: tuple[Overlap, ...]
    n_trips: int
    clearance_m: float

    @property
    def ok(self) -> bool:
        return not self.overlaps

    def summary(self, limit: int = 5) -> str:
        if self.ok:
            return f"no overlap: {self.n_trips} trips checked (clearance {self.clearance_m} m)"
        head = "; ".join(str(o) for o in self.overlaps[:limit])
        more = len(self.overlaps) - limit
        return f"{len(self.overlaps)} overlaps: {head}" + (f"; and {more} more" if more > 0 else "")


def check_no_overlap(
    intervals: pd.DataFrame,
    route_table: RouteTable,
    scenario: Scenario,
    *,
    clearance_m: float = 0.0,
    spacing_m: float = 0.02,
) -> OverlapReport:
    """Check a whole run: no two AGV footprints (grown by ``clearance_m``/2) ever intersect.

    Parameters
    ----------
    intervals : DataFrame
        The run's ``agv_intervals`` (``RunResult.agv_intervals`` or ``agv_intervals.parquet``).
    route_table : RouteTable
        The route table of the run (dynamic travel model: trajectories are needed).
    scenario : Scenario
        For the AGVs' vehicle types and homes and the station poses.
    clearance_m : float
        Required gap between bodies (m).
    spacing_m : float
        Largest motion of any footprint point between two compared samples (m).
    """
    if route_table.travel_model != "dynamic":
        raise FleetError("the overlap check needs planned trajectories (travel_model: dynamic)")
    stations = scenario.layout.stations
    motions: dict[tuple[str, str, str, float], Motion] = {}
    moving: dict[str, list[tuple[Placed, str]]] = {}
    standing: dict[str, list[tuple[Standing, str]]] = {}
    n_trips = 0
    by_agv = {name: g for name, g in intervals.sort_values("start_s").groupby("agv")}
    for spec in scenario.agvs():
        vehicle = scenario.vehicles[spec.vehicle_type]
        fp = grown_footprint(vehicle, clearance_m)
        here, since = spec.home, 0.0
        mine_m: list[tuple[Placed, str]] = []
        mine_s: list[tuple[Standing, str]] = []
        group = by_agv.get(spec.name)
        rows: list[tuple[str, float, float, str, str, float]] = (
            []
            if group is None
            else list(
                zip(
                    group["state"].astype(str).tolist(),
                    group["start_s"].astype(float).tolist(),
                    group["end_s"].astype(float).tolist(),
                    group["from_station"].astype(str).tolist(),
                    group["to_station"].astype(str).tolist(),
                    group["payload_kg"].astype(float).tolist(),
                    strict=True,
                )
            )
        )
        for state, start, end, origin, destination, payload in rows:
            if state not in TRAVEL_STATES or origin == destination:
                continue
            if start > since:
                mine_s.append((Standing(fp, stations[here].pose, since, start, spec.name), here))
            key = (spec.vehicle_type, origin, destination, payload)
            m = motions.get(key)
            if m is None:
                traj = route_table.trajectory(key[1], key[2], key[3], key[0])
                if traj is None:
                    raise FleetError(f"no trajectory for {key[1]} -> {key[2]}")
                m = Motion.from_trajectory(
                    traj, vehicle.with_payload(key[3]), clearance_m, spacing_m=spacing_m
                )
                motions[key] = m
            mine_m.append((Placed(m, start, spec.name), f"{key[1]} -> {key[2]}"))
            n_trips += 1
            here, since = key[2], max(end, start + m.duration)
        mine_s.append((Standing(fp, stations[here].pose, since, float("inf"), spec.name), here))
        moving[spec.name], standing[spec.name] = mine_m, mine_s
    return OverlapReport(
        tuple(sorted(_overlaps(moving, standing, spacing_m), key=lambda o: o.time_s)),
        n_trips,
        clearance_m,
    )


def _window(starts: list[float], ends: list[float], t0: float, t1: float) -> range:
    """Indices of the items (sorted, not overlapping one another) that overlap [t0, t1]."""
    return range(bisect.bisect_left(ends, t0), bisect.bisect_right(starts, t1))


def _overlaps(
    moving: dict[str, list[tuple[Placed, str]]],
    standing: dict[str, list[tuple[Standing, str]]],
    spacing_m: float,
) -> list[Overlap]:
    out: list[Overlap] = []
    names = sorted(moving)
    # One AGV's trips (and its standing windows) follow one another: sorted by start and by end.
    m_start = {n: [q.start_s for q, _ in moving[n]] for n in names}
    m_end = {n: [q.end_s for q, _ in moving[n]] for n in names}
    s_start = {n: [r.start_s for r, _ in standing[n]] for n in names}
    s_end = {n: [r.end_s for r, _ in standing[n]] for n in names}
    for i, a in enumerate(names):
        for p, where in moving[a]:
            t0, t1 = p.start_s, p.end_s
            for j, b in enumerate(names):
                if b == a:
                    continue
                # Moving pairs once (b after a); moving against standing for every other AGV.
                if j > i:
                    for k in _window(m_start[b], m_end[b], t0, t1):
                        q = moving[b][k][0]
                        if not may_conflict(p, q):
                            continue
                        c = first_conflict(p, [q], (), hold_goal=False, spacing_m=spacing_m)
                        if c is not None:
                            out.append(Overlap(c.time_s, a, b, "moving", where))
                for k in _window(s_start[b], s_end[b], t0, t1):
                    r = standing[b][k][0]
                    if not may_conflict(p, r):
                        continue
                    c = first_conflict(p, (), [r], hold_goal=False, spacing_m=spacing_m)
                    if c is not None:
                        out.append(Overlap(c.time_s, a, b, "moving", where))
        for b in names[i + 1 :]:
            for r, where in standing[a]:
                for k in _window(s_start[b], s_end[b], r.start_s, r.end_s):
                    other = standing[b][k][0]
                    if (
                        r.start_s < other.end_s
                        and other.start_s < r.end_s
                        and shapely.intersects(r.polygon, other.polygon)
                    ):
                        out.append(Overlap(max(r.start_s, other.start_s), a, b, "standing", where))
    return out
