"""AGVs as SimPy processes with explicit states.

States (``fleet.sim.records.AGV_STATES``): ``idle`` (waiting for a job), ``travel_empty`` (to a
pickup station), ``loading``, ``travel_loaded``, ``unloading``, ``parking`` (driving to a parking
station after ``idle_delay_s`` of idleness) and ``blocked`` (at a drop-off whose input buffer is
full; only when drop-off slots are not reserved; or, with traffic management, waiting for the
next leg of a trip to be free, at its start or at a holding point on the way). An AGV driving to
a parking station can be given a job; it takes it up when it arrives. An idle AGV that finds
every parking station taken (or promised) stays where it is until it gets a job. With batteries
(``fleet.battery``), an AGV that ends a job below the charge threshold drives to the nearest free
charging station (state ``parking``) and is ``charging`` there, not available, until it holds the
target charge.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING, Any

import simpy

if TYPE_CHECKING:
    from fleet.sim.battery import Battery
    from fleet.sim.machines import Request
    from fleet.sim.model import CellModel

TravelTable = dict[tuple[str, str, float], float]


class Agv:
    """One AGV (mutable simulation state plus its SimPy process)."""

    def __init__(
        self,
        model: CellModel,
        name: str,
        vehicle_type: str,
        home: str,
        travel: TravelTable,
        max_payload_kg: float,
        battery: Battery | None = None,
        energy: TravelTable | None = None,
    ) -> None:
        self.model = model
        self.name = name
        self.vehicle_type = vehicle_type
        self.station = home
        self.travel = travel
        self.max_payload_kg = max_payload_kg
        self.assignment: Request | None = None
        self.available = False  # may be given a job (idle, or driving to a parking station)
        self.available_at_s = 0.0
        self.idle_since_s = 0.0
        self.busy_time_s = 0.0
        self.battery = battery
        self.energy = energy if energy is not None else {}  # (from, to, payload) -> J
        self._wake: simpy.Event | None = None
        self.process = model.env.process(self._run())

    def travel_time(self, origin: str, destination: str, payload_kg: float) -> float:
        """Planned time (s) of this AGV's trip; 0 for a trip to where it is."""
        if origin == destination:
            return 0.0
        return self.travel[(origin, destination, payload_kg)]

    def assign(self, request: Request) -> None:
        """Give the AGV a job (called by the dispatcher)."""
        self.assignment = request
        self.available = False
        if self._wake is not None:
            wake, self._wake = self._wake, None
            wake.succeed()

    def make_way(self) -> bool:
        """An idle AGV standing in another's way drives to a parking station now (traffic).

        Returns whether it was asked to (it must be idle, waiting out its idle delay away from a
        parking station).
        """
        if self.assignment is None and self._wake is not None and self.model.wants_parking(self):
            wake, self._wake = self._wake, None
            wake.succeed()
            return True
        return False

    def make_room(self) -> None:
        """An idle AGV at a charging station that another AGV waits for drives to parking."""
        if self.assignment is None and self._wake is not None:
            wake, self._wake = self._wake, None
            wake.succeed()

    def _run(self) -> Generator[simpy.Event, Any, None]:
        model, env, rec = self.model, self.model.env, self.model.rec
        idle_delay = model.idle_delay_s
        while True:
            if self.assignment is None:
                now = env.now
                rec.agv_state(now, self.name, "idle", self.station)
                self.available = True
                self.idle_since_s = self.available_at_s = now
                model.dispatch()
            if self.assignment is None:
                self._wake = env.event()
                if model.wants_parking(self):
                    timer = env.timeout(idle_delay)
                    yield self._wake | timer
                    if self.assignment is None:
                        self._wake = None
                        target = model.nearest_free_parking(self)
                        if target is not None:
                            yield from self._park(target)
                            continue
                        self._wake = env.event()
                        yield self._wake
                else:
                    yield self._wake
                if self.assignment is None:
                    continue  # woken to make room at a charging station
            request = self.assignment
            assert request is not None
            yield from self._serve(request)
            self.assignment = None
            if self.battery is not None and self.battery.needs_charge(env.now):
                yield from self._charge(self.battery)

    def _charge(self, battery: Battery) -> Generator[simpy.Event, Any, None]:
        """Drive to the nearest free charging station and charge to the target level; with every
        charging station taken, wait (idle, not available) at a parking station for one."""
        model, env = self.model, self.model.env
        target = model.nearest_free_charger(self)
        while target is None:
            if self.station not in model.parking_set:
                parking = model.nearest_free_parking(self)
                if parking is not None:
                    yield from self._park(parking)
            model.rec.agv_state(env.now, self.name, "idle", self.station)
            yield model.wait_for_charger(self)
            target = model.nearest_free_charger(self)
        yield from self._park(target)
        model.rec.agv_state(env.now, self.name, "charging", target)
        self._sample_soc()
        yield env.timeout(battery.charge_time_s(env.now))
        battery.charged(env.now)
        self._sample_soc()

    def _park(self, target: str) -> Generator[simpy.Event, Any, None]:
        env = self.model.env
        self.model.release_parking(self)
        self.model.claim_parking(self, target)
        origin = self.station
        self.available_at_s = env.now + self.travel_time(origin, target, 0.0)
        self.station = target
        yield from self._drive(origin, target, 0.0, "parking")

    def _drive(
        self, origin: str, destination: str, payload_kg: float, state: str, **fields: str
    ) -> Generator[simpy.Event, Any, None]:
        """Record the travel ``state`` and drive the trip.

        With traffic management (``model.traffic``) the trip is reserved in space and time leg by
        leg, and the AGV waits, ``blocked``, where a leg is taken: at its start or at a holding
        point on the way (fleet.traffic).
        """
        env = self.model.env
        traffic = self.model.traffic
        if traffic is not None:
            yield from traffic.drive(self, origin, destination, payload_kg, state, fields)
            return
        self.model.rec.agv_state(
            env.now,
            self.name,
            state,
            origin,
            from_station=origin,
            to_station=destination,
            payload_kg=payload_kg,
            **fields,
        )
        self.depart(origin, destination, payload_kg)
        yield env.timeout(self.travel_time(origin, destination, payload_kg))

    def depart(self, origin: str, destination: str, payload_kg: float) -> None:
        """The AGV sets off on a trip now: the battery gives the trip's traction energy."""
        if self.battery is not None and origin != destination:
            now = self.model.env.now
            self._sample_soc()  # before the step down
            self.battery.use(self.energy[(origin, destination, payload_kg)], now)
            self._sample_soc()

    def _sample_soc(self) -> None:
        assert self.battery is not None
        now = self.model.env.now
        self.battery.drain(now)
        self.model.rec.battery_soc(now, self.name, self.battery.soc)

    def _serve(self, req: Request) -> Generator[simpy.Event, Any, None]:
        model, env, rec = self.model, self.model.env, self.model.rec
        name, part = self.name, req.part
        pid, ptype, mass = part.id, part.part_type, part.mass_kg
        start = env.now
        model.release_parking(self)
        if self.station != req.pickup:
            yield from self._drive(
                self.station,
                req.pickup,
                0.0,
                "travel_empty",
                request_id=req.id,
                part_id=pid,
                part_type=ptype,
            )
            self.station = req.pickup
        req.picked_s = env.now
        rec.part_event(env.now, "pickup", pid, ptype, req.pickup, request_id=req.id, agv=name)
        rec.agv_state(
            env.now,
            name,
            "loading",
            req.pickup,
            request_id=req.id,
            part_id=pid,
            part_type=ptype,
            payload_kg=mass,
        )
        yield env.timeout(model.load_time_s)
        model.on_loaded(req)
        yield from self._drive(
            req.pickup,
            req.dropoff,
            mass,
            "travel_loaded",
            request_id=req.id,
            part_id=pid,
            part_type=ptype,
        )
        self.station = req.dropoff
        target = req.target_machine
        if target is not None and not req.reserved:
            slot = target.acquire_input_slot()
            if not slot.triggered:
                rec.agv_state(
                    env.now,
                    name,
                    "blocked",
                    req.dropoff,
                    request_id=req.id,
                    part_id=pid,
                    part_type=ptype,
                    payload_kg=mass,
                )
            yield slot
            req.reserved = True
        rec.agv_state(
            env.now,
            name,
            "unloading",
            req.dropoff,
            request_id=req.id,
            part_id=pid,
            part_type=ptype,
            payload_kg=mass,
        )
        yield env.timeout(model.unload_time_s)
        model.on_delivered(req)
        self.busy_time_s += env.now - start
