"""The classic single-attribute dispatching rules of Egbelu & Tanchoco (1984).

Egbelu, P. J. and Tanchoco, J. M. A. (1984), "Characterization of automatic guided vehicle
dispatching rules", International Journal of Production Research 22(3), 359-374.

*Work-centre initiated* rules serve the waiting requests in first-come-first-served order; each
request picks one of the remaining free vehicles. *Vehicle initiated* rules let the free vehicles
choose in the order in which they became idle; each vehicle picks one of the remaining requests.
A vehicle is only matched with a request it can carry and reach (finite travel time). Ties are
broken by identifiers, so a rule's decision depends on the snapshot's content, not its order.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from scheduler.errors import SchedulerError
from scheduler.model import Assignment, Snapshot, TransportRequest, TravelTime, VehicleView


class EmptyTravel:
    """Memoised empty travel times of one snapshot (vehicle station -> pickup station).

    Parameters
    ----------
    snapshot : Snapshot
        The state being decided.
    travel_time : TravelTime
        Oracle of planned travel times (s); called with payload 0 for empty trips, and with the
        vehicle's type when its view has one. A trip that starts and ends at the same station
        takes 0 s without asking the oracle.
    """

    def __init__(self, snapshot: Snapshot, travel_time: TravelTime) -> None:
        self._snapshot = snapshot
        self._travel_time = travel_time
        self._memo: dict[tuple[str, str, str], float] = {}

    def seconds(self, vehicle: VehicleView, request: TransportRequest) -> float:
        """Empty travel time (s) of ``vehicle`` to the pickup of ``request`` (``inf`` if none)."""
        a, b, kind = vehicle.station, request.pickup_station, vehicle.vehicle_type
        if a == b:
            return 0.0
        key = (a, b, kind)
        if key not in self._memo:
            value = float(
                self._travel_time(a, b, 0.0, kind) if kind else self._travel_time(a, b, 0.0)
            )
            if math.isnan(value) or value < 0.0:
                of = f" (vehicle type {kind!r})" if kind else ""
                raise SchedulerError(
                    f"travel time {a!r} -> {b!r}{of} must be >= 0 or inf, got {value!r}"
                )
            self._memo[key] = value
        return self._memo[key]

    def pickup_at_s(self, vehicle: VehicleView, request: TransportRequest) -> float:
        """Planned arrival time (s) of ``vehicle`` at the pickup of ``request``."""
        start = max(self._snapshot.time_s, vehicle.available_at_s)
        return start + self.seconds(vehicle, request)

    def feasible(self, vehicle: VehicleView, request: TransportRequest) -> bool:
        """Whether the vehicle can carry the request's part and reach its pickup station."""
        return vehicle.can_carry(request) and math.isfinite(self.seconds(vehicle, request))

    def assignment(self, vehicle: VehicleView, request: TransportRequest) -> Assignment:
        """The :class:`Assignment` of ``vehicle`` to ``request`` with its planned times."""
        return Assignment(
            vehicle_id=vehicle.id,
            request_id=request.id,
            empty_travel_s=self.seconds(vehicle, request),
            pickup_at_s=self.pickup_at_s(vehicle, request),
        )


def requests_fcfs(snapshot: Snapshot) -> list[TransportRequest]:
    """Waiting requests in first-come-first-served order (creation time, then id)."""
    return sorted(snapshot.requests, key=lambda r: (r.created_at_s, r.id))


def vehicles_by_idle_order(snapshot: Snapshot) -> list[VehicleView]:
    """Free vehicles in the order they became idle (idle since, available at, then id)."""
    return sorted(snapshot.vehicles, key=lambda v: (v.idle_since_s, v.available_at_s, v.id))


# --------------------------------------------------------------------------- work-centre initiated

VehicleChooser = Callable[
    [Snapshot, TransportRequest, Sequence[VehicleView], EmptyTravel, np.random.Generator],
    VehicleView,
]


def _work_centre_initiated(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator, choose: VehicleChooser
) -> tuple[Assignment, ...]:
    travel = EmptyTravel(snapshot, travel_time)
    free = sorted(snapshot.vehicles, key=lambda v: v.id)
    out: list[Assignment] = []
    for request in requests_fcfs(snapshot):
        if not free:
            break
        candidates = [v for v in free if travel.feasible(v, request)]
        if not candidates:
            continue
        vehicle = choose(snapshot, request, candidates, travel, rng)
        out.append(travel.assignment(vehicle, request))
        free.remove(vehicle)
    return tuple(out)


def nearest_vehicle(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
) -> tuple[Assignment, ...]:
    """Work-centre initiated: each request takes the vehicle that reaches its pickup first.

    "Nearest" is measured in planned time: ``max(now, available_at_s)`` plus the empty travel
    time, so a vehicle that is free now and 20 s away beats one that is 5 s away but busy for
    another 30 s.
    """

    def choose(
        snap: Snapshot,
        request: TransportRequest,
        candidates: Sequence[VehicleView],
        travel: EmptyTravel,
        gen: np.random.Generator,
    ) -> VehicleView:
        return min(candidates, key=lambda v: (travel.pickup_at_s(v, request), v.id))

    return _work_centre_initiated(snapshot, travel_time, rng, choose)


def longest_idle_vehicle(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
) -> tuple[Assignment, ...]:
    """Work-centre initiated: each request takes the vehicle that has been idle the longest."""

    def choose(
        snap: Snapshot,
        request: TransportRequest,
        candidates: Sequence[VehicleView],
        travel: EmptyTravel,
        gen: np.random.Generator,
    ) -> VehicleView:
        return min(candidates, key=lambda v: (v.idle_since_s, v.id))

    return _work_centre_initiated(snapshot, travel_time, rng, choose)


def least_utilised_vehicle(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
) -> tuple[Assignment, ...]:
    """Work-centre initiated: each request takes the vehicle with the lowest utilisation so far."""

    def choose(
        snap: Snapshot,
        request: TransportRequest,
        candidates: Sequence[VehicleView],
        travel: EmptyTravel,
        gen: np.random.Generator,
    ) -> VehicleView:
        return min(candidates, key=lambda v: (v.utilisation(snap.time_s), v.id))

    return _work_centre_initiated(snapshot, travel_time, rng, choose)


def random_vehicle(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
) -> tuple[Assignment, ...]:
    """Work-centre initiated: each request takes a vehicle drawn uniformly from the free ones."""

    def choose(
        snap: Snapshot,
        request: TransportRequest,
        candidates: Sequence[VehicleView],
        travel: EmptyTravel,
        gen: np.random.Generator,
    ) -> VehicleView:
        return candidates[int(gen.integers(len(candidates)))]

    return _work_centre_initiated(snapshot, travel_time, rng, choose)


# ------------------------------------------------------------------------------- vehicle initiated

RequestChooser = Callable[
    [VehicleView, Sequence[TransportRequest], EmptyTravel, np.random.Generator], TransportRequest
]


def _vehicle_initiated(
    snapshot: Snapshot,
    travel_time: TravelTime,
    rng: np.random.Generator,
    choose: RequestChooser,
    on_assign: Callable[[TransportRequest], None] | None = None,
) -> tuple[Assignment, ...]:
    travel = EmptyTravel(snapshot, travel_time)
    open_requests = requests_fcfs(snapshot)
    out: list[Assignment] = []
    for vehicle in vehicles_by_idle_order(snapshot):
        if not open_requests:
            break
        candidates = [r for r in open_requests if travel.feasible(vehicle, r)]
        if not candidates:
            continue
        request = choose(vehicle, candidates, travel, rng)
        out.append(travel.assignment(vehicle, request))
        open_requests.remove(request)
        if on_assign is not None:
            on_assign(request)
    return tuple(out)


def shortest_travel_time(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
) -> tuple[Assignment, ...]:
    """Vehicle initiated (STTF): each vehicle takes the request whose pickup it reaches soonest.

    Ties go to the older request.
    """

    def choose(
        vehicle: VehicleView,
        candidates: Sequence[TransportRequest],
        travel: EmptyTravel,
        gen: np.random.Generator,
    ) -> TransportRequest:
        return min(candidates, key=lambda r: (travel.seconds(vehicle, r), r.created_at_s, r.id))

    return _vehicle_initiated(snapshot, travel_time, rng, choose)


def maximum_outgoing_queue(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
) -> tuple[Assignment, ...]:
    """Vehicle initiated (MOQS): each vehicle serves the station with the longest outgoing queue.

    The queue of a station counts the parts still to be picked up there; a vehicle assigned in
    this decision removes one part from it for the vehicles that choose after it. Ties go to the
    nearer station, then the older request; at the chosen station the oldest request is served.
    """
    remaining: dict[str, int] = {}
    for request in snapshot.requests:
        station = request.pickup_station
        if station not in remaining:
            remaining[station] = snapshot.queue_length(station)

    def choose(
        vehicle: VehicleView,
        candidates: Sequence[TransportRequest],
        travel: EmptyTravel,
        gen: np.random.Generator,
    ) -> TransportRequest:
        return min(
            candidates,
            key=lambda r: (
                -remaining[r.pickup_station],
                travel.seconds(vehicle, r),
                r.created_at_s,
                r.id,
            ),
        )

    def on_assign(request: TransportRequest) -> None:
        remaining[request.pickup_station] -= 1

    return _vehicle_initiated(snapshot, travel_time, rng, choose, on_assign)


def modified_fcfs(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
) -> tuple[Assignment, ...]:
    """Vehicle initiated (MFCFS): first come first served, one outstanding call per station.

    Under plain FCFS a station that produced a burst of loads holds the oldest calls and draws
    every free vehicle in turn. In MFCFS each station has only one call at a time, for the oldest
    load in its outgoing queue; when a vehicle is dispatched to the station and loads remain, the
    station's next call is time-stamped with the dispatch time rather than the load's own arrival.
    So a call's time is ``max(created_at_s, last_dispatch_s[station])``; each vehicle serves the
    station with the earliest call, and a vehicle dispatched in this decision re-stamps the
    station with the snapshot time. Ties go to the older load, then the request id.

    Source: Egbelu & Tanchoco (1984), who list MFCFS among the vehicle-initiated rules (so do
    later surveys, e.g. Azimi et al. 2010, Modelling and Simulation in Engineering, Table 1). The
    paper's own wording could not be retrieved when this was written; the one-call-per-station
    re-stamping above is the module author's reading of it and should be checked against the
    paper.
    """
    last_dispatch: dict[str, float] = dict(snapshot.last_dispatch_s)

    def call_time(request: TransportRequest) -> float:
        return max(request.created_at_s, last_dispatch.get(request.pickup_station, -math.inf))

    def choose(
        vehicle: VehicleView,
        candidates: Sequence[TransportRequest],
        travel: EmptyTravel,
        gen: np.random.Generator,
    ) -> TransportRequest:
        oldest_per_station: dict[str, TransportRequest] = {}
        for request in candidates:  # candidates are in FCFS order
            oldest_per_station.setdefault(request.pickup_station, request)
        return min(oldest_per_station.values(), key=lambda r: (call_time(r), r.created_at_s, r.id))

    def on_assign(request: TransportRequest) -> None:
        last_dispatch[request.pickup_station] = snapshot.time_s

    return _vehicle_initiated(snapshot, travel_time, rng, choose, on_assign)


def random_work_centre(
    snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
) -> tuple[Assignment, ...]:
    """Vehicle initiated (random work centre): each vehicle picks a station at random.

    The station is drawn uniformly from the stations (sorted by name) that have a request this
    vehicle can serve; the oldest such request there is taken.
    """

    def choose(
        vehicle: VehicleView,
        candidates: Sequence[TransportRequest],
        travel: EmptyTravel,
        gen: np.random.Generator,
    ) -> TransportRequest:
        oldest_per_station: dict[str, TransportRequest] = {}
        for request in candidates:  # candidates are in FCFS order
            oldest_per_station.setdefault(request.pickup_station, request)
        stations = sorted(oldest_per_station)
        return oldest_per_station[stations[int(gen.integers(len(stations)))]]

    return _vehicle_initiated(snapshot, travel_time, rng, choose)
