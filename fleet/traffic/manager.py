"""Traffic management in the SimPy model: every leg of a trip is reserved in space and time.

A trip drives its planned route in one leg when that is free. When it is not, and the route passes
over holding points of the layout (stations of kind ``holding``, :mod:`fleet.traffic.holding`), it
may drive as legs between them: rest-to-rest trajectories that stop at a holding point and go on
from it. So an AGV waits where the conflict lies, not at its start, as a fleet manager that
allocates the path ahead a few segments at a time lets a vehicle stop before the first segment it
cannot get.

From where it stands (its start station, or a holding point) :meth:`TrafficManager.drive` offers
two legs: the rest of the way in one (drive-through), and the leg to the next holding point. A leg
is granted when its footprint over time (plus the clearance), and its goal held from its arrival
on, meet neither the legs other AGVs hold nor the poses of AGVs standing still; the AGV holds the
legs it has been granted. A moving AGV requests its next leg ``request_ahead_s`` before it reaches
the holding point and stops there only if that leg is taken; otherwise it waits (state
``blocked``) at that place until the earliest departure the search finds. First come, first served
per conflict: whoever reserves a piece of space-time first has it, and a trip to a station that
other AGVs already wait to drive to waits behind the first of them (nearer AGVs cannot keep a far
one waiting). Loaded AGVs have no priority in that order; in a deadlock, an empty AGV of the cycle
gives way first (it drives to a free parking station), so loaded AGVs are the last to be sent
away.

A waiting AGV searches again whenever one of the AGVs it waits on commits a leg or starts waiting
itself, or after ``retry_s``. What could keep a wait from ending is handled at once:

- an idle AGV standing in the way is sent to a free parking station;
- a cycle of waits of any length (A waits on B, B on C, ..., on A; loaded or empty) is detected
  when it forms (:func:`fleet.traffic.deadlock.find_cycle`): an empty AGV of the cycle waiting at
  its start drives to a free parking station and continues from there (so does an empty AGV that
  has waited ``max_wait_s``); otherwise the legs of the whole cycle are reserved at once in an
  order that lets each AGV leave its place before the one waiting on it arrives there
  (:func:`fleet.traffic.deadlock.rotation`); a cycle closed by the order at a destination
  (an AGV stopped at a holding point waits for one queued before it for the same station, whose
  way that AGV blocks) is broken by letting the AGV at the holding point go first. Each
  resolution is counted and described.

Which leg is free is decided by :class:`fleet.traffic.legs.LegTests`, from cheap to exact tests.

An AGV that still finds no slot after ``max_wait_s`` departs anyway: the run records this as a
forced departure naming the chain of AGVs it waited on (and :func:`fleet.traffic.check_no_overlap`
will report the overlap), so a traffic jam is never hidden.

Every wait is recorded (which AGV, which trip, where, how long, on which AGVs, how it ended).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING, Any

from fleet.errors import FleetError
from fleet.traffic.deadlock import Leave, describe_waits, find_cycle, free_parking, rotation
from fleet.traffic.holding import HOLDING_KIND
from fleet.traffic.legs import Leg, LegTests
from fleet.traffic.reservations import ReservationTable
from fleet.traffic.spacetime import (
    Motion,
    Placed,
    grown_footprint,
)
from fleet.traffic.waits import TRAVEL_STATES, WAIT_COLUMNS, TrafficRecord, waits_frame

if TYPE_CHECKING:
    import simpy

    from fleet.routes import RouteTable
    from fleet.scenario import Scenario
    from fleet.sim.agvs import Agv
    from fleet.sim.model import CellModel
    from fleet.traffic.spec import TrafficSpec
    from planner.geometry.collision import Footprint

__all__ = ["TRAVEL_STATES", "WAIT_COLUMNS", "TrafficManager", "TrafficRecord"]

_NO_GHOSTS: frozenset[str] = frozenset()


class TrafficManager:
    """Space-time reservations of one run, and the waiting policy (see the module docstring).

    Parameters
    ----------
    model : CellModel
        The SimPy model (its environment, recorder and parking claims are used).
    scenario : Scenario
        For the vehicle types and station poses.
    route_table : RouteTable
        The planned trajectories of the trips and of their legs (dynamic travel model).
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
        self.holding_points = tuple(n for n, s in self.stations.items() if s.kind == HOLDING_KIND)
        self.table = ReservationTable()
        self.footprints: dict[str, Footprint] = {
            vt: grown_footprint(v, spec.kept_gap_m) for vt, v in scenario.vehicles.items()
        }
        self.legs = LegTests(route_table, scenario.vehicles, spec)
        self._pending: dict[str, tuple[Motion, str]] = {}  # the leg each blocked AGV waits for
        self._trips: dict[str, tuple[str, str]] = {}  # its trip's origin and destination
        self._granted: dict[str, Leave] = {}  # legs reserved for it out of a cycle of waits
        self._queues: dict[str, list[str]] = {}  # AGVs waiting to drive to each station, in order
        # Triggered when that AGV commits a leg or starts waiting on other AGVs.
        self._changed: dict[str, simpy.Event] = {}
        self.waiting: dict[str, tuple[str, ...]] = {}
        self.station_of: dict[str, str] = {}  # where each AGV stands, or its leg ends
        self._ghosts: dict[str, set[str]] = {}
        self._waits: list[tuple[Any, ...]] = []
        self.messages: list[str] = []
        self.n_trips = 0
        self.n_holds = 0
        self.n_deadlocks = 0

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
        """Reserve the trip leg by leg, waiting (``blocked``) where a leg is taken, and drive it.

        Records the travel ``state`` (``travel_empty``, ``travel_loaded`` or ``parking``) at each
        leg's departure, from the place it leaves to the place it reaches, as the plain simulator
        does at the trip's start; ``fields`` are the recorder's ``request_id``, ``part_id`` and
        ``part_type``.
        """
        env, rec = self.env, self.model.rec
        name = agv.name
        holds: tuple[str, ...] = ()
        if self.spec.holding:
            key = (agv.vehicle_type, origin, destination, float(payload_kg))
            holds = tuple(self.routes.holds.get(key, ()))
        self._trips[name] = (origin, destination)
        self.n_trips += 1
        trip = self.n_trips
        here, ready = origin, env.now
        while True:
            leg = yield from self._next_leg(
                agv,
                here,
                ready,
                origin,
                destination,
                holds,
                payload_kg,
                state,
                fields,
                detour,
                trip,
            )
            if leg is None:  # it drove a detour through a parking station instead
                return
            goal, _, departure = leg
            if departure > env.now:
                yield env.timeout(departure - env.now)
            rec.agv_state(
                env.now,
                name,
                state,
                here,
                from_station=here,
                to_station=goal,
                payload_kg=payload_kg,
                **fields,
            )
            agv.depart(here, goal, payload_kg)
            duration = agv.travel_time(here, goal, payload_kg)
            if goal == destination:
                yield env.timeout(duration)
                return
            # Ask for the next leg a little before arriving, so that a free one is driven on
            # without waiting (the leg ends at rest: the stop itself is in the trajectories).
            arrival = env.now + duration
            yield env.timeout(max(0.0, duration - self.spec.request_ahead_s))
            here, ready = goal, arrival

    def _next_leg(
        self,
        agv: Agv,
        here: str,
        ready: float,
        origin: str,
        destination: str,
        holds: tuple[str, ...],
        payload_kg: float,
        state: str,
        fields: dict[str, Any],
        detour: bool,
        trip: int,
    ) -> Generator[simpy.Event, Any, Leg | None]:
        """Reserve the next leg from ``here``, where the AGV is (or arrives) at ``ready`` (s).

        Before ``ready`` (the AGV still drives there) one check of leaving at ``ready``; from
        ``ready`` on the search, the wait and the resolution of cycles. Returns the leg, or None
        when the trip was driven as a detour through a parking station.
        """
        env, spec = self.env, self.spec
        name = agv.name
        at_start = here == origin
        options = self.legs.options(agv.vehicle_type, here, destination, holds, payload_kg)
        waits_on: dict[str, None] = {}
        blocked = False
        resolution = "departed"
        claims = self.model.parking_claims
        if at_start and origin in self.model.parking_set and claims.get(origin) in (None, agv):
            # An AGV waiting at a parking station still occupies it: keep the station claimed
            # until the departure, so that no idle AGV is sent to park on top of it.
            claims[origin] = agv
        granted = False
        leg: Leg | None = None
        jumped: set[tuple[str, str]] = set()  # (this AGV, the one it went before)
        while True:
            now = env.now
            t0 = max(now, ready)
            if name in self._granted:  # reserved with the others of a cycle of waits
                leave = self._granted.pop(name)
                leg, resolution, granted = (leave.goal, leave.motion, leave.time_s), "cycle", True
                break
            queue = self._queues.setdefault(destination, [])
            ahead = queue[0] if queue and queue[0] != name else None
            offered = options if ahead is None else options[1:]
            moving, standing = self.table.others(name, now, self._ghosts.get(name, _NO_GHOSTS))
            found, blockers = self.legs.try_legs(name, offered, moving, standing, t0, now >= ready)
            if found is not None:
                leg = found
                if blockers:
                    waits_on.update(dict.fromkeys(blockers))
                break
            if now < ready:
                yield env.timeout(ready - now)  # taken: stop at the holding point, then search
                continue
            if ahead is not None and not (offered and blockers):
                blockers = (ahead,)  # first come, first served at the destination
            waits_on.update(dict.fromkeys(blockers))
            if name not in queue:
                queue.append(name)
            p_goal, p_motion, _ = offered[-1] if offered else options[0]
            self._pending[name] = (p_motion, p_goal)
            if self.waiting.get(name) != blockers:
                self.waiting[name] = blockers
                self._notify(name)  # the AGVs waiting on this one look for a cycle again
            self._make_way(blockers)
            if not blocked:
                self._record_blocked(agv, here, destination, payload_kg, fields)
                blocked = True
            waited = now - ready
            cycle = find_cycle(self.waiting, name)
            if cycle and not at_start and ahead is not None and blockers == (ahead,):
                if (name, ahead) not in jumped:
                    # The cycle closes through the order at the destination: this AGV, stopped
                    # at a holding point on the way in, is in the way of the one ahead of it
                    # (it cannot go back): it goes first.
                    jumped.add((name, ahead))
                    queue.remove(name)
                    queue.insert(0, name)
                    resolution = "cycle"
                    self.n_deadlocks += 1
                    self.messages.append(
                        f"t={now:.1f} s: a cycle of waits ({' -> '.join((*cycle, name))}): "
                        f"{name} (at {here}) drives to {destination} before {ahead}"
                    )
                    continue
            if (
                detour
                and at_start
                and payload_kg == 0.0
                and state != "parking"
                and (waited >= spec.max_wait_s or cycle)
            ):
                park = self._free_parking(agv, origin, destination)
                if park is not None:
                    self._drop_wait(name, destination)
                    self._record_wait(name, here, payload_kg, ready, now, waits_on, "detour", trip)
                    if cycle:
                        self.n_deadlocks += 1
                        self.messages.append(
                            f"t={now:.1f} s: a cycle of waits ({' -> '.join((*cycle, name))}): "
                            f"{name} (empty, at {origin}) drives to {park} first"
                        )
                    self.model.claim_parking(agv, park)
                    self.n_trips -= 1  # driven as the two trips of the detour
                    yield from self.drive(agv, origin, park, 0.0, "parking", {}, detour=False)
                    if self.model.parking_claims.get(park) is agv:
                        del self.model.parking_claims[park]
                    yield from self.drive(agv, park, destination, 0.0, state, fields, detour=False)
                    return None
            if cycle and not any(a in self._granted for a in cycle):
                leaves = rotation(cycle, self._pending, self.table, self._ghosts, now, spec)
                if leaves is not None:
                    leg = self._reserve_cycle(leaves, now)
                    resolution, granted = "cycle", True
                    break
            if waited >= spec.max_wait_s:
                goal, motion, _ = offered[-1] if offered else options[0]
                leg, resolution = (goal, motion, now), "forced"
                self.messages.append(
                    f"t={now:.1f} s: {name} ({origin} -> {destination}, at {here}) found no "
                    f"conflict-free departure in {waited:.0f} s; {self.describe_waits(name)}; it "
                    "departed anyway (forced departure: footprints may overlap)"
                )
                break
            # Only a change of an AGV in the way can free it (it commits a leg, ending its
            # standing, or starts waiting itself, which may close a cycle); or time passing.
            events = [self._change_event(b) for b in blockers]
            yield env.any_of([*events, env.timeout(spec.retry_s)])
        assert leg is not None
        self.waiting.pop(name, None)  # _drop_wait's, inline: every leg passes here
        self._pending.pop(name, None)
        if at_start and claims.get(origin) is agv and origin != destination:
            del claims[origin]
        goal, motion, departure = leg
        if not granted:
            self._commit(name, motion, departure, goal)
        if departure > max(env.now, ready) and not blocked:
            if env.now < ready:  # granted ahead, to leave after a wait: drive there first
                yield env.timeout(ready - env.now)
            self._record_blocked(agv, here, destination, payload_kg, fields)
            blocked = True
        if not at_start and departure > ready:
            self.n_holds += 1
        if blocked or departure > ready:
            self._record_wait(name, here, payload_kg, ready, departure, waits_on, resolution, trip)
        return leg

    def _reserve_cycle(self, leaves: list[Leave], now: float) -> Leg:
        """Commit the legs of a cycle of waits at once; the first AGV's leg is returned."""
        self.n_deadlocks += 1
        names = " -> ".join((*(lv.agv for lv in leaves), leaves[0].agv))
        order = ", ".join(f"{lv.agv} to {lv.goal} at {lv.time_s:.1f} s" for lv in leaves)
        self.messages.append(
            f"t={now:.1f} s: a cycle of waits ({names}): its legs reserved at once, each AGV out "
            f"of its place before the one waiting on it arrives ({order})"
        )
        for lv in leaves:
            self._commit(lv.agv, lv.motion, lv.time_s, lv.goal)
        for lv in leaves[1:]:
            self._granted[lv.agv] = lv
            self.waiting.pop(lv.agv, None)
            self._pending.pop(lv.agv, None)
        first = leaves[0]
        return first.goal, first.motion, first.time_s

    def _drop_wait(self, name: str, queue_of: str | None) -> None:
        """``name`` no longer waits (and leaves the queue of ``queue_of``, if given)."""
        self.waiting.pop(name, None)
        self._pending.pop(name, None)
        if queue_of is not None:
            self._leave_queue(name, queue_of)

    # --- helpers ---------------------------------------------------------------------------------
    def _leave_queue(self, name: str, station: str) -> None:
        queue = self._queues.get(station)
        if queue and name in queue:
            queue.remove(name)  # the next one waits on this AGV: its commit wakes it

    def _commit(self, name: str, motion: Motion, departure: float, destination: str) -> None:
        """Reserve ``name``'s leg to ``destination`` departing at ``departure`` (s) and tell those
        waiting on it."""
        ghosts = self._ghosts
        if ghosts:
            ghosts.pop(name, None)
            for partners in ghosts.values():
                partners.discard(name)
        # What ended over a second ago is never looked at again (the clock only moves on).
        self.table.commit(Placed(motion, departure, name), self.env.now - 1.0)
        queue = self._queues.get(destination)
        if queue and name in queue:
            queue.remove(name)  # the next one waits on this AGV: the event below wakes it
        self.station_of[name] = destination
        event = self._changed.pop(name, None)
        if event is not None:
            event.succeed()

    def _record_blocked(
        self, agv: Agv, place: str, destination: str, payload_kg: float, fields: dict[str, Any]
    ) -> None:
        """``agv`` waits at ``place`` (its start or a holding point) to drive on to
        ``destination``."""
        self.model.rec.agv_state(
            self.env.now,
            agv.name,
            "blocked",
            place,
            from_station=place,
            to_station=destination,
            payload_kg=payload_kg,
            **fields,
        )

    def _record_wait(
        self,
        agv: str,
        place: str,
        payload_kg: float,
        request_s: float,
        departure_s: float,
        waits_on: dict[str, None],
        resolution: str,
        trip: int,
    ) -> None:
        origin, destination = self._trips[agv]
        on = ",".join(waits_on)
        self.model.rec.note_waits(agv, on)
        delay = departure_s - request_s
        row = (agv, origin, destination, payload_kg, request_s, departure_s, delay, on)
        self._waits.append((*row, resolution, place, trip))  # the order of WAIT_COLUMNS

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
        return describe_waits(self.waiting, self.station_of, start)

    def _free_parking(self, agv: Agv, origin: str, destination: str) -> str | None:
        """A free parking station reachable from ``origin`` and leading on to ``destination``."""
        model = self.model
        taken = {s for o, s in self.station_of.items() if o != agv.name}
        claimed = set(model.parking_claims) | taken
        return free_parking(agv.travel, model.parking, claimed, origin, destination)

    def record(self) -> TrafficRecord:
        """The waits and messages of the run so far."""
        return TrafficRecord(
            waits_frame(self._waits),
            tuple(self.messages),
            self.n_trips,
            self.spec.clearance_m,
            self.holding_points,
            self.n_holds,
            self.n_deadlocks,
        )
