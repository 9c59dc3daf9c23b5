"""The SimPy model of a cell: part releases, machines, AGVs and dispatching through the scheduler.

Dispatching happens whenever a request is raised, an AGV becomes free or a machine input slot
frees up: the model builds a :class:`scheduler.Snapshot` of the free AGVs and the dispatchable
requests and carries out the rule's assignments. The travel-time oracle the rule sees is the route
table of each AGV's own vehicle type (in a fleet of one type, the views carry no type and the
oracle answers with that type's table).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from typing import TYPE_CHECKING, Any

import numpy as np
import simpy

from fleet.errors import FleetError
from fleet.sim.agvs import Agv, TravelTable
from fleet.sim.battery import Battery
from fleet.sim.machines import Breakdowns, Machine, Part, Request
from fleet.sim.records import Recorder
from scheduler import Snapshot, TransportRequest, VehicleView, get_rule

if TYPE_CHECKING:
    from fleet.routes import RouteTable
    from fleet.scenario import Scenario
    from fleet.traffic import TrafficManager


class CellModel:
    """One run's model: build it, then :meth:`run` to the horizon.

    Parameters
    ----------
    scenario : Scenario
        The loaded scenario.
    route_table : RouteTable
        Travel times (s) of every route the scenario needs.
    seed : int
        Seed of this run; every random stream (releases per part type, processing per machine,
        dispatching, breakdowns per machine) is derived from it, so the same seed gives the same
        run.
    """

    def __init__(self, scenario: Scenario, route_table: RouteTable, seed: int) -> None:
        spec = scenario.spec
        self.scenario = scenario
        self.env = simpy.Environment()
        self.rec = Recorder()
        self.load_time_s = float(spec.fleet.load_time_s)
        self.unload_time_s = float(spec.fleet.unload_time_s)
        self.idle_delay_s = float(spec.fleet.idle_delay_s)
        self.reserve = bool(spec.fleet.reserve_dropoff)
        self.rule = get_rule(spec.dispatching)
        part_names = sorted(spec.part_types)
        machine_names = sorted(spec.machines)
        streams = np.random.SeedSequence(seed).spawn(len(part_names) + len(machine_names) + 1)
        self.dispatch_rng = np.random.default_rng(streams[-1])
        release_rng = {
            n: np.random.default_rng(s) for n, s in zip(part_names, streams, strict=False)
        }
        machine_rng = {
            n: np.random.default_rng(s)
            for n, s in zip(machine_names, streams[len(part_names) :], strict=False)
        }
        self.machines: dict[str, Machine] = {}
        for i, name in enumerate(machine_names):
            m = spec.machines[name]
            breakdowns = None
            if m.breakdowns is not None:
                # Its own stream, beside the spawned ones: adding breakdowns to one machine
                # changes no other random draw of the run.
                rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(10_000 + i,)))
                breakdowns = Breakdowns(
                    m.breakdowns.uptime.sampler(),
                    m.breakdowns.repair.sampler(),
                    rng,
                    m.breakdowns.counts == "processing",
                )
            self.machines[name] = Machine(
                self.env,
                name,
                m.input_station,
                m.pickup_station,
                m.input_buffer,
                m.output_buffer,
                machine_rng[name],
                self.rec,
                self._on_output,
                self._on_input_slot,
                breakdowns,
            )
        tables = {vt: route_table.travel_table(vt) for vt in scenario.vehicles}
        self._tables = tables
        self._oracle_table: TravelTable = tables[next(iter(scenario.vehicles))]
        self._mixed = len(tables) > 1
        self.agvs: list[Agv] = []
        self.parking = tuple(spec.fleet.parking_stations)
        self.parking_set = frozenset(self.parking)
        self.parking_claims: dict[str, Agv] = {}
        self.traffic: TrafficManager | None = None
        if spec.traffic.enabled and spec.travel_model == "dynamic":
            from fleet.traffic import TrafficManager

            self.traffic = TrafficManager(self, scenario, route_table, spec.traffic)
        battery = spec.fleet.battery
        self.chargers = tuple(battery.charging_stations) if battery is not None else ()
        self.charger_waiters: list[simpy.Event] = []
        energies = {vt: route_table.energy_table(vt) for vt in scenario.vehicles} if battery else {}
        for vt, energy in energies.items():
            bad = sorted(k for k, e in energy.items() if not math.isfinite(e))
            if bad:
                raise FleetError(
                    f"{scenario.path}: fleet.battery needs each trip's traction energy, but the "
                    f"route {bad[0][0]} -> {bad[0][1]} ({bad[0][2]:g} kg, vehicle type {vt!r}) "
                    "has none (a constant-speed route table?)"
                )
        for a in scenario.agvs():
            vehicle = scenario.vehicles[a.vehicle_type]
            agv = Agv(
                self,
                a.name,
                a.vehicle_type,
                a.home,
                tables[a.vehicle_type],
                vehicle.max_payload_kg,
                Battery(battery) if battery is not None else None,
                energies.get(a.vehicle_type),
            )
            if agv.battery is not None:
                self.rec.battery_soc(0.0, agv.name, agv.battery.soc)
            if a.home in self.parking_set and a.home not in self.parking_claims:
                self.parking_claims[a.home] = agv
            if self.traffic is not None:
                self.traffic.place(a.name, a.vehicle_type, a.home)
            self.agvs.append(agv)
        self.waiting: dict[str, Request] = {}
        self._views: dict[str, TransportRequest] = {}
        self.outgoing: dict[str, int] = {}
        self.last_dispatch: dict[str, float] = {}
        self.requests: list[Request] = []
        self._n_parts = 0
        self._released: dict[str, int] = {}
        for name in part_names:
            self.env.process(self._release(name, release_rng[name]))

    # --- releases ------------------------------------------------------------------------------
    def _release(self, ptype: str, rng: np.random.Generator) -> Generator[simpy.Event, Any, None]:
        env, spec = self.env, self.scenario.spec.part_types[ptype]
        rel = spec.release
        stops = self.scenario.operation_stations(ptype)
        machines: list[str | None] = [None, *(s.station for s in spec.routing), None]
        samplers = [None, *(s.time.sampler() for s in spec.routing), None]
        mass = float(spec.mass_kg)
        if rel.kind == "csv":
            times = iter(self.scenario.release_times[ptype].tolist())
        while True:
            if rel.kind == "poisson":
                assert rel.rate_per_h is not None
                yield env.timeout(float(rng.exponential(3600.0 / rel.rate_per_h)))
            elif rel.kind == "interval":
                assert rel.interval_s is not None
                n = self._released.get(ptype, 0)
                yield env.timeout(max(0.0, rel.offset_s + n * rel.interval_s - env.now))
            else:
                t = next(times, None)
                if t is None:
                    return
                yield env.timeout(max(0.0, t - env.now))
            self._released[ptype] = self._released.get(ptype, 0) + 1
            self._n_parts += 1
            part = Part(f"P{self._n_parts}", ptype, mass, env.now, stops, machines, samplers)
            self.rec.part_event(env.now, "release", part.id, ptype, part.stops[0][1])
            self._raise_request(part, None)

    # --- requests ------------------------------------------------------------------------------
    def _raise_request(self, part: Part, source: Machine | None) -> None:
        nxt = part.stop + 1
        pickup, dropoff = part.stops[part.stop][1], part.stops[nxt][0]
        target_name = part.machines[nxt]
        target = self.machines[target_name] if target_name is not None else None
        now = self.env.now
        req = Request(f"R{len(self.requests) + 1}", part, pickup, dropoff, now, source, target)
        self.requests.append(req)
        self.rec.part_event(
            now,
            "request",
            part.id,
            part.part_type,
            pickup,
            request_id=req.id,
            from_station=pickup,
            to_station=dropoff,
            payload_kg=part.mass_kg,
        )
        self.waiting[req.id] = req
        self._views[req.id] = TransportRequest(req.id, pickup, dropoff, now, part.mass_kg, part.id)
        self.outgoing[pickup] = self.outgoing.get(pickup, 0) + 1
        self.dispatch()

    def _on_output(self, part: Part, machine: Machine) -> None:
        self._raise_request(part, machine)

    def _on_input_slot(self, machine: Machine) -> None:
        if self.waiting:
            self.dispatch()

    def on_loaded(self, req: Request) -> None:
        """The AGV has the part: the pickup station's queue shrinks, a machine slot frees."""
        self.outgoing[req.pickup] -= 1
        if req.source_machine is not None:
            req.source_machine.take_output()

    def on_delivered(self, req: Request) -> None:
        """The part is at its drop-off: into the machine's input buffer, or out of the cell."""
        part = req.part
        part.stop += 1
        now = self.env.now
        self.rec.part_event(
            now,
            "deliver",
            part.id,
            part.part_type,
            req.dropoff,
            request_id=req.id,
            agv=req.agv,
            from_station=req.pickup,
            to_station=req.dropoff,
            payload_kg=part.mass_kg,
        )
        if req.target_machine is not None:
            req.target_machine.put(part)
        else:
            self.rec.part_event(now, "exit", part.id, part.part_type, req.dropoff)

    # --- dispatching ---------------------------------------------------------------------------
    def _dispatchable(self, req: Request) -> bool:
        return not self.reserve or req.target_machine is None or req.target_machine.input_free() > 0

    def _oracle(
        self, origin: str, destination: str, payload_kg: float, vehicle_type: str = ""
    ) -> float:
        if origin == destination:
            return 0.0
        table = self._tables[vehicle_type] if vehicle_type else self._oracle_table
        return table.get((origin, destination, payload_kg), math.inf)

    def dispatch(self) -> None:
        """Ask the rule to match free AGVs with dispatchable requests, and carry it out."""
        while self.waiting:
            free = [a for a in self.agvs if a.available]
            if not free:
                return
            ready = [r for r in self.waiting.values() if self._dispatchable(r)]
            if not ready:
                return
            now = self.env.now
            views = tuple(
                VehicleView(
                    a.name,
                    a.station,
                    a.available_at_s,
                    a.idle_since_s,
                    a.busy_time_s,
                    0.0,
                    a.max_payload_kg,
                    a.vehicle_type if self._mixed else "",
                )
                for a in free
            )
            snapshot = Snapshot(
                now,
                views,
                tuple(self._views[r.id] for r in ready),
                self.outgoing,
                self.last_dispatch,
            )
            by_name = {a.name: a for a in free}
            skipped = False
            done = 0
            for choice in self.rule(snapshot, self._oracle, self.dispatch_rng):
                req = self.waiting.get(choice.request_id)
                agv = by_name.pop(choice.vehicle_id, None)
                if req is None or agv is None:
                    raise FleetError(
                        f"dispatching rule {self.scenario.spec.dispatching!r} returned an invalid "
                        f"assignment {choice.vehicle_id} -> {choice.request_id}"
                    )
                if self.reserve and req.target_machine is not None:
                    if req.target_machine.input_free() <= 0:
                        skipped = True  # an earlier choice of this batch took the last slot
                        by_name[agv.name] = agv
                        continue
                    req.target_machine.reserved_inputs += 1
                    req.reserved = True
                del self.waiting[req.id]
                del self._views[req.id]
                req.agv = agv.name
                self.last_dispatch[req.pickup] = now
                agv.assign(req)
                done += 1
            if not (skipped and done):
                return

    # --- parking -------------------------------------------------------------------------------
    def wants_parking(self, agv: Agv) -> bool:
        """Whether an idle AGV should drive to a parking station after the idle delay (also from
        a charging station that another AGV waits for)."""
        if agv.station in self.chargers and self.charger_waiters:
            return True
        return bool(self.parking) and agv.station not in self.parking_set

    def nearest_free_parking(self, agv: Agv) -> str | None:
        """The free parking station this AGV reaches first (ties by name), or None; with
        batteries, charging stations are kept for charging."""
        best: tuple[float, str] | None = None
        for station in self.parking:
            if station in self.parking_claims or station in self.chargers:
                continue
            t = agv.travel_time(agv.station, station, 0.0)
            if best is None or (t, station) < best:
                best = (t, station)
        return None if best is None else best[1]

    def wait_for_charger(self, agv: Agv) -> simpy.Event:
        """An event that fires when a charging station is released; idle AGVs standing at a
        charging station are asked to make room (they drive to a parking station)."""
        ev = self.env.event()
        self.charger_waiters.append(ev)
        for other in self.agvs:
            if other is not agv and other.station in self.chargers:
                other.make_room()
        return ev

    def nearest_free_charger(self, agv: Agv) -> str | None:
        """The free charging station this AGV reaches first (ties by name), or None."""
        free = [c for c in self.chargers if c not in self.parking_claims or c == agv.station]
        if not free:
            return None
        return min(free, key=lambda c: (agv.travel_time(agv.station, c, 0.0), c))

    def claim_parking(self, agv: Agv, station: str) -> None:
        self.parking_claims[station] = agv

    def release_parking(self, agv: Agv) -> None:
        if self.parking_claims.get(agv.station) is agv:
            del self.parking_claims[agv.station]
            if agv.station in self.chargers and self.charger_waiters:
                self.charger_waiters.pop(0).succeed()

    def run(self, until_s: float, progress: Callable[[float], None] | None = None) -> Recorder:
        """Simulate to ``until_s`` (s) and close the AGV intervals there.

        ``progress(now_s)`` is called at 50 evenly spaced times when given.
        """
        if progress is None:
            self.env.run(until=until_s)
        else:
            for i in range(1, 51):
                t = until_s * i / 50
                self.env.run(until=t)
                progress(t)
        for agv in self.agvs:
            if agv.battery is not None:
                agv.battery.drain(float(until_s))
                self.rec.battery_soc(float(until_s), agv.name, agv.battery.soc)
        self.rec.close(float(until_s))
        return self.rec
