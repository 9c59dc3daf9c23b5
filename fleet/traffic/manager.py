"""Traffic management in the SimPy model: every trip is reserved in space and time before it starts.

When an AGV starts a trip, :meth:`TrafficManager.drive` looks for the earliest departure at which
its planned trajectory (footprint over time, plus the clearance) meets neither the trajectories
other AGVs have committed nor the footprints of AGVs standing still, and the AGV waits at its start
(state ``blocked``) until then. The trip also holds its goal from its arrival on, so a trip waits
while its goal station is taken, or will be when it arrives.

Routes between stations keep clear of every other station's docked footprint
(:meth:`fleet.layout.Layout.route_world`), and an AGV that stands still (parked, loading,
unloading, idle, blocked) always stands at a station: a standing AGV is in the way of a trip only
at that trip's own start or goal. So a wait ends when the AGVs it waits on drive away: a moving
AGV's trip ends, a standing AGV commits its next trip. The waiting AGV searches again whenever one
of the AGVs it waits on commits a trip or starts waiting itself, or after ``retry_s``.

What could keep a wait from ending is handled at once:

- first come, first served at each station: a trip to a station that other AGVs already wait
  to drive to waits behind the first of them (nearer AGVs cannot keep a far one waiting);
- an idle AGV standing at the goal of a trip is sent to a free parking station;
- a cycle of waits (A waits for B's station, B for A's, possibly through more AGVs): an empty
  AGV of the cycle first drives to a free parking station and continues from there (so does an
  empty AGV that has waited ``max_wait_s``); in a cycle of two, when one can go first and the
  other then leave its station (on the trip it waits to drive, clear of the first one's new
  trajectory) before the first one arrives there, both trips are reserved at once.

The checks go from cheap to exact: the held poses a route meets at all (cached per route and
pose); an AGV held at the trip's goal, or arriving there to stay, blocks without a search;
committed motions by time window and swept box (:mod:`fleet.traffic.prefilter`); one exact test
(:func:`fleet.traffic.spacetime.first_conflict`) of leaving now; the search for the earliest
conflict-free departure (:func:`fleet.traffic.spacetime.earliest_conflict_free_departure`) only when
that fails. Motions and their cached pair tests are shared by every run of a route table.

An AGV that still finds no slot after ``max_wait_s`` departs anyway: the run records this as a
forced departure naming the chain of AGVs it waited on (and :func:`fleet.traffic.check_no_overlap`
will report the overlap), so a traffic jam is never hidden.

Every wait is recorded (which AGV, which trip, how long, on which AGVs, how it ended).
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from fleet.errors import FleetError
from fleet.traffic.prefilter import SweptBoxes, may_meet
from fleet.traffic.reservations import ReservationTable
from fleet.traffic.spacetime import (
    Motion,
    Placed,
    Standing,
    earliest_conflict_free_departure,
    first_conflict,
    footprints_intersect,
    grown_footprint,
)

if TYPE_CHECKING:
    import pandas as pd
    import simpy

    from fleet.routes import RouteTable
    from fleet.scenario import Scenario
    from fleet.sim.agvs import Agv
    from fleet.sim.model import CellModel
    from fleet.traffic.spec import TrafficSpec
    from planner.geometry.collision import Footprint

WAIT_COLUMNS = (
    "agv",
    "from_station",
    "to_station",
    "payload_kg",
    "request_s",
    "departure_s",
    "delay_s",
    "waits_on",
    "resolution",
)
"""Columns of the wait records: ``waits_on`` joins the AGV names with commas; ``resolution`` is
``departed`` (a conflict-free slot), ``detour`` (drove to a parking station first), ``cycle`` (went
first out of a cycle of waits) or ``forced``."""

TRAVEL_STATES = ("travel_empty", "travel_loaded", "parking")


@dataclass(frozen=True)
class TrafficRecord:
    """What traffic management did in one run.

    Attributes
    ----------
    waits : DataFrame
        One row per delayed trip, columns :data:`WAIT_COLUMNS`.
    messages : tuple of str
        Forced departures and AGVs that started on top of each other, in words.
    n_trips : int
        Trips reserved (delayed or not).
    clearance_m : float
        The clearance kept (m).
    """

    waits: pd.DataFrame
    messages: tuple[str, ...]
    n_trips: int
    clearance_m: float

    @property
    def n_forced(self) -> int:
        return int((self.waits["resolution"] == "forced").sum()) if len(self.waits) else 0


class TrafficManager:
    """Space-time reservations of one run, and the waiting policy (see the module docstring).

    Parameters
    ----------
    model : CellModel
        The SimPy model (its environment, recorder and parking claims are used).
    scenario : Scenario
        For the vehicle types and station poses.
    route_table : RouteTable
        The planned trajectories of the trips (dynamic travel model).
    spec : TrafficSpec
        Clearance, search step and wait limits.
    """

    def __init__(
        self, model: CellModel, scenario: Scenario, route_table: RouteTable, spec: TrafficSpec
    ) -> None:
        if route_table.travel_model != "dynamic":
            raise FleetError(
                "traffic management needs planned trajectories: use travel_model: dynamic, or "
                "switch traffic off (traffic: {enabled: false})"
            )
        self.model = model
        self.env: simpy.Environment = model.env
        self.spec = spec
        self.routes = route_table
        self.stations = scenario.layout.stations
        self.vehicles = scenario.vehicles
        self.table = ReservationTable()
        self.footprints: dict[str, Footprint] = {
            vt: grown_footprint(v, spec.clearance_m) for vt, v in scenario.vehicles.items()
        }
        # Motions and what is derived from them (pair tests cached on the motions) are shared
        # by every run of the route table in this process: pure functions of the routes.
        memo = route_table.memo.setdefault(
            ("traffic", spec.clearance_m, spec.spacing_m), ({}, {}, {})
        )
        self._motions: dict[tuple[str, str, str, float], Motion] = memo[0]
        self._swept: dict[int, SweptBoxes] = memo[1]  # by id of a motion of self._motions
        self._meets_cache: dict[tuple[Any, ...], bool] = memo[2]
        self._pending: dict[str, Motion] = {}  # the trip each blocked AGV waits to drive
        self._trips: dict[str, tuple[str, str]] = {}  # its origin and destination
        self._granted: dict[str, float] = {}  # departures reserved for it by a cycle partner
        self._queues: dict[str, list[str]] = {}  # AGVs waiting to drive to each station, in order
        # Triggered when that AGV commits a trip or starts waiting on other AGVs.
        self._changed: dict[str, simpy.Event] = {}
        self.waiting: dict[str, tuple[str, ...]] = {}
        self.station_of: dict[str, str] = {}  # where each AGV stands, or its trip ends
        self._ghosts: dict[str, set[str]] = {}
        self._waits: list[tuple[Any, ...]] = []
        self.messages: list[str] = []
        self.n_trips = 0

    # --- set-up --------------------------------------------------------------------------------
    def place(self, agv: str, vehicle_type: str, station: str, time_s: float = 0.0) -> None:
        """``agv`` stands at ``station`` from ``time_s`` (s) (the start of the run)."""
        fp = self.footprints[vehicle_type]
        pose = self.stations[station].pose
        self.table.stand(agv, fp, (pose[0], pose[1], pose[2]), time_s)
        self.station_of[agv] = station
        mine = self.table.open_standing(agv)
        assert mine is not None
        _, standing = self.table.others(agv, time_s)
        for s in standing:
            if s.polygon.intersects(mine.polygon):
                self._ghosts.setdefault(agv, set()).add(s.owner)
                self._ghosts.setdefault(s.owner, set()).add(agv)
                self.messages.append(
                    f"t={time_s:.1f} s: {agv} starts on top of {s.owner} at {station}: the two "
                    "ignore each other until one of them leaves"
                )

    def motion(self, vehicle_type: str, origin: str, destination: str, payload_kg: float) -> Motion:
        """The sampled footprint motion of a trip (built once per route table and process)."""
        key = (vehicle_type, origin, destination, float(payload_kg))
        m = self._motions.get(key)
        if m is None:
            traj = self.routes.trajectory(origin, destination, payload_kg, vehicle_type)
            if traj is None:
                raise FleetError(f"no planned trajectory for {origin} -> {destination}")
            vehicle = self.vehicles[vehicle_type].with_payload(payload_kg)
            m = Motion.from_trajectory(
                traj, vehicle, self.spec.clearance_m, spacing_m=self.spec.spacing_m
            )
            self._motions[key] = m
            self._swept[id(m)] = SweptBoxes.of(m)
        return m

    def _near(self, motion: Motion, moving: list[Placed], now: float) -> list[Placed]:
        """The committed motions a trip departing at ``now`` or later may meet (prefilter)."""
        mine = self._swept[id(motion)]
        out = []
        for p in moving:
            other = self._swept.get(id(p.motion))
            if other is None or may_meet(mine, other, p, now):
                out.append(p)
        return out

    # --- the hook the AGV process calls -----------------------------------------------------------
    def drive(
        self,
        agv: Agv,
        origin: str,
        destination: str,
        payload_kg: float,
        state: str,
        fields: dict[str, Any],
        *,
        detour: bool = True,
    ) -> Generator[simpy.Event, Any, None]:
        """Reserve the trip, wait (``blocked``) until its departure, then drive it.

        Records the travel ``state`` (``travel_empty``, ``travel_loaded`` or ``parking``) at the
        departure, as the plain simulator does at the trip's start; ``fields`` are the
        recorder's ``request_id``, ``part_id`` and ``part_type``.
        """
        env, rec, spec = self.env, self.model.rec, self.spec
        name = agv.name
        t_request = env.now
        motion = self.motion(agv.vehicle_type, origin, destination, payload_kg)
        waits_on: dict[str, None] = {}
        blocked = False
        resolution = "departed"
        # An AGV waiting at a parking station still occupies it: keep the station claimed until
        # the departure, so that no idle AGV is sent to park on top of it.
        claims = self.model.parking_claims
        if origin in self.model.parking_set and claims.get(origin) in (None, agv):
            claims[origin] = agv
        granted = False
        while True:
            now = env.now
            if name in self._granted:  # the other AGV of a two-AGV cycle reserved this trip
                departure, resolution, granted = self._granted.pop(name), "cycle", True
                break
            queue = self._queues.setdefault(destination, [])
            ahead = queue[0] if queue and queue[0] != name else None
            moving, standing = self.table.others(name, now, frozenset(self._ghosts.get(name, ())))
            # Prefilters: the held poses the trip meets at all (exact, cached: with routes that
            # keep clear of other stations, only those at its start or goal), and the committed
            # motions it may meet by time window and swept box.
            standing = [s for s in standing if self._meets(motion, s)]
            # Held for good: met already (the trip cannot get past it), or at the trip's goal
            # when the trip would arrive (it stays there longer than the trip's goal is free).
            held = tuple(
                s.owner
                for s in standing
                if math.isinf(s.end_s) and (s.start_s <= now or self._at_goal(motion, s))
            )
            latest = now + spec.lookahead_s
            if ahead is not None:
                # First come, first served at a station: an AGV that started waiting for it
                # earlier goes first (else the nearer AGVs could keep a far one waiting for ever).
                blockers: tuple[str, ...] = (ahead,)
            elif held:
                # Standing in the way for good (at the goal, say): every departure meets it
                # until its AGV commits a trip. No search then.
                blockers = held
            else:
                near = self._near(motion, moving, now)
                placed = Placed(motion, now, name)
                if not (near or standing) or (
                    first_conflict(placed, near, standing, spacing_m=spec.spacing_m) is None
                ):
                    departure = now  # most trips: at most one exact test
                    break
                dep = earliest_conflict_free_departure(
                    motion,
                    near,
                    standing,
                    now,
                    latest,
                    spec.step_s,
                    spacing_m=spec.spacing_m,
                    coarse_m=spec.coarse_m,
                )
                if dep.found:
                    waits_on.update(dict.fromkeys(dep.blockers))
                    departure = float(dep.departure_s)  # type: ignore[arg-type]
                    break
                blockers = dep.blockers
            waits_on.update(dict.fromkeys(blockers))
            if name not in queue:
                queue.append(name)
            self._pending[name] = motion
            self._trips[name] = (origin, destination)
            if self.waiting.get(name) != blockers:
                self.waiting[name] = blockers
                self._notify(name)  # the AGVs waiting on this one look for a cycle again
            self._make_way(blockers)
            if not blocked:
                self._record_blocked(agv, origin, destination, payload_kg, fields)
                blocked = True
            waited = now - t_request
            cycle = self._cycle(name)
            if (
                detour
                and payload_kg == 0.0
                and state != "parking"
                and (waited >= spec.max_wait_s or cycle)
            ):
                park = self._free_parking(agv, origin, destination)
                if park is not None:
                    self.waiting.pop(name, None)
                    self._pending.pop(name, None)
                    self._leave_queue(name, destination)
                    self._record_wait(
                        name, origin, destination, payload_kg, t_request, now, waits_on, "detour"
                    )
                    self.model.claim_parking(agv, park)
                    yield from self.drive(agv, origin, park, 0.0, "parking", {}, detour=False)
                    if self.model.parking_claims.get(park) is agv:
                        del self.model.parking_claims[park]
                    yield from self.drive(agv, park, destination, 0.0, state, fields, detour=False)
                    return
            if len(cycle) == 1:
                other = next(iter(cycle))
                swap = self._swap_departure(name, motion, other, now)
                if swap is not None:
                    # Both trips are reserved at once, so no third AGV can take the other's way
                    # out (or its goal) between the two decisions.
                    departure, resolution = swap[0], "cycle"
                    o_origin, o_destination = self._trips[other]
                    self._commit(other, self._pending[other], swap[1], o_destination)
                    self._granted[other] = swap[1]
                    self.messages.append(
                        f"t={now:.1f} s: {name} ({origin} -> {destination}) and {other} "
                        f"({o_origin} -> {o_destination}) wait on each other (a cycle): both "
                        f"reserved at once, {name} departing at {departure:.1f} s, {other} at "
                        f"{swap[1]:.1f} s (out of the way before {name} arrives)"
                    )
                    break
            if waited >= spec.max_wait_s:
                departure = now
                resolution = "forced"
                self.messages.append(
                    f"t={now:.1f} s: {name} ({origin} -> {destination}) found no conflict-free "
                    f"departure in {waited:.0f} s; {self.describe_waits(name)}; it departed "
                    "anyway (forced departure: footprints may overlap)"
                )
                break
            # Only a change of an AGV in the way can free it (it commits a trip, ending its
            # standing, or starts waiting itself, which may close a cycle); or time passing.
            events = [self._change_event(b) for b in blockers]
            yield env.any_of([*events, env.timeout(spec.retry_s)])
        self.waiting.pop(name, None)
        self._pending.pop(name, None)
        self._trips.pop(name, None)
        if claims.get(origin) is agv and origin != destination:
            del claims[origin]
        if not granted:
            self._commit(name, motion, departure, destination)
        if departure > env.now:
            if not blocked:
                self._record_blocked(agv, origin, destination, payload_kg, fields)
                blocked = True
            yield env.timeout(departure - env.now)
        if blocked or departure > t_request:
            self._record_wait(
                name, origin, destination, payload_kg, t_request, departure, waits_on, resolution
            )
        rec.agv_state(
            env.now,
            name,
            state,
            origin,
            from_station=origin,
            to_station=destination,
            payload_kg=payload_kg,
            **fields,
        )
        agv.depart(origin, destination, payload_kg)
        yield env.timeout(agv.travel_time(origin, destination, payload_kg))

    # --- helpers ---------------------------------------------------------------------------------
    def _at_goal(self, motion: Motion, s: Standing) -> bool:
        """Whether the footprint ``motion`` holds at its goal meets the pose ``s`` holds."""
        key = ("goal", id(motion), s.pose, s.footprint)
        hit = self._meets_cache.get(key)
        if hit is None:
            goal = motion.goal
            found = footprints_intersect(
                goal.footprint, np.array([goal.pose]), s.footprint, np.array([s.pose])
            )
            hit = self._meets_cache[key] = bool(found[0])
        return hit

    def _leave_queue(self, name: str, station: str) -> None:
        queue = self._queues.get(station)
        if queue and name in queue:
            queue.remove(name)  # the next one waits on this AGV: its commit wakes it

    def _meets(self, motion: Motion, s: Standing) -> bool:
        """Whether ``motion`` (or its goal held after it) ever meets the pose ``s`` holds."""
        key = (id(motion), s.pose, s.footprint)
        hit = self._meets_cache.get(key)
        if hit is None:
            probe = Standing(s.footprint, s.pose, 0.0, math.inf, s.owner)
            found = first_conflict(Placed(motion, 0.0), (), [probe], spacing_m=self.spec.spacing_m)
            hit = self._meets_cache[key] = found is not None
        return hit

    def _commit(self, name: str, motion: Motion, departure: float, destination: str) -> None:
        """Reserve ``name``'s trip departing at ``departure`` (s) and tell those waiting on it."""
        self._ghosts.pop(name, None)
        for partners in self._ghosts.values():
            partners.discard(name)
        placed = Placed(motion, departure, name)
        self.table.commit(placed)
        self._leave_queue(name, destination)
        self.station_of[name] = destination
        self.n_trips += 1
        if self.n_trips % 200 == 0:
            self.table.prune(self.env.now - 1.0)
        self._notify(name)

    def _record_blocked(
        self, agv: Agv, origin: str, destination: str, payload_kg: float, fields: dict[str, Any]
    ) -> None:
        self.model.rec.agv_state(
            self.env.now,
            agv.name,
            "blocked",
            origin,
            from_station=origin,
            to_station=destination,
            payload_kg=payload_kg,
            **fields,
        )

    def _record_wait(
        self,
        agv: str,
        origin: str,
        destination: str,
        payload_kg: float,
        t_request: float,
        departure: float,
        waits_on: dict[str, None],
        resolution: str,
    ) -> None:
        self._waits.append(
            (
                agv,
                origin,
                destination,
                payload_kg,
                t_request,
                departure,
                departure - t_request,
                ",".join(waits_on),
                resolution,
            )
        )

    def _swap_departure(
        self, name: str, motion: Motion, other: str, now: float
    ) -> tuple[float, float] | None:
        """Departures for ``name`` and ``other`` out of a two-AGV cycle, or None.

        ``name`` departs at its earliest time free of everything but the pose ``other`` holds,
        and only if ``other`` can then leave that pose (on the trip it waits to drive, clear of
        ``name``'s new trajectory) before ``name`` reaches it.
        """
        spec = self.spec
        theirs, held = self._pending.get(other), self.table.open_standing(other)
        mine = self.table.open_standing(name)
        if theirs is None or held is None or mine is None:
            return None
        moving, standing = self.table.others(name, now, frozenset(self._ghosts.get(name, ())))
        standing = [x for x in standing if x is not held]
        dep = earliest_conflict_free_departure(
            motion,
            moving,
            standing,
            now,
            now + spec.lookahead_s,
            spec.step_s,
            spacing_m=spec.spacing_m,
            coarse_m=spec.coarse_m,
        )
        if dep.departure_s is None:
            return None
        placed = Placed(motion, dep.departure_s, name)
        touch = first_conflict(placed, (), [held], spacing_m=spec.spacing_m)
        if touch is None:
            return None  # not blocked by the held pose after all: wait normally
        moving_o, standing_o = self.table.others(other, now, frozenset(self._ghosts.get(other, ())))
        standing_o = [x.until(dep.departure_s) if x is mine else x for x in standing_o]
        latest = touch.time_s - spec.step_s
        if latest < now:
            return None
        theirs_dep = earliest_conflict_free_departure(
            theirs,
            [*moving_o, placed],
            standing_o,
            now,
            latest,
            spec.step_s,
            spacing_m=spec.spacing_m,
            coarse_m=spec.coarse_m,
        )
        if not theirs_dep.found:
            return None
        return float(dep.departure_s), float(theirs_dep.departure_s)  # type: ignore[arg-type]

    def _make_way(self, blockers: tuple[str, ...]) -> None:
        """Idle AGVs in the way (away from parking) drive to a parking station now."""
        for agv in getattr(self.model, "agvs", ()):
            if agv.name in blockers and agv.name not in self.waiting:
                agv.make_way()

    def _change_event(self, agv: str) -> simpy.Event:
        event = self._changed.get(agv)
        if event is None:
            event = self._changed[agv] = self.env.event()
        return event

    def _notify(self, agv: str) -> None:
        event = self._changed.pop(agv, None)
        if event is not None:
            event.succeed()

    def describe_waits(self, start: str) -> str:
        """Who waits on whom from ``start`` on, in words (``A waits on B, B waits on C``)."""
        parts: list[str] = []
        seen = {start}
        todo = [start]
        while todo:
            a = todo.pop(0)
            blockers = self.waiting.get(a, ())
            if not blockers:
                continue
            where = self.station_of.get
            on = ", ".join(f"{b} (at or bound for {where(b, '?')})" for b in blockers)
            parts.append(f"{a} waits on {on}")
            for b in blockers:
                if b not in seen:
                    seen.add(b)
                    todo.append(b)
        return "; ".join(parts) or f"{start} waits on no AGV"

    def _cycle(self, start: str) -> frozenset[str]:
        """The other AGVs on a cycle of waits through ``start`` (empty if there is none)."""
        path: list[str] = []
        seen: set[str] = set()

        def visit(a: str) -> bool:
            for b in self.waiting.get(a, ()):
                if b == start:
                    return True
                if b in seen:
                    continue
                seen.add(b)
                path.append(b)
                if visit(b):
                    return True
                path.pop()
            return False

        return frozenset(path) if visit(start) else frozenset()

    def _free_parking(self, agv: Agv, origin: str, destination: str) -> str | None:
        """A free parking station reachable from ``origin`` and leading on to ``destination``.

        Free: not claimed, and no other AGV stands there or is bound for it (an AGV waiting to
        leave it after giving up its claim, say).
        """
        best: tuple[float, str] | None = None
        taken = {s for o, s in self.station_of.items() if o != agv.name}
        for station in self.model.parking:
            if station in self.model.parking_claims or station in (origin, destination):
                continue
            if station in taken:
                continue
            legs = ((origin, station, 0.0), (station, destination, 0.0))
            if not all(leg in agv.travel for leg in legs):
                continue
            t = agv.travel[legs[0]] + agv.travel[legs[1]]
            if best is None or (t, station) < best:
                best = (t, station)
        return None if best is None else best[1]

    def record(self) -> TrafficRecord:
        """The waits and messages of the run so far."""
        import pandas as pd

        waits = pd.DataFrame.from_records(self._waits, columns=list(WAIT_COLUMNS))
        waits = waits.astype(
            {"payload_kg": float, "request_s": float, "departure_s": float, "delay_s": float}
        )
        return TrafficRecord(waits, tuple(self.messages), self.n_trips, self.spec.clearance_m)
