"""The state a dispatching rule sees: frozen snapshots of vehicles and transport requests.

A rule never sees the simulator. The simulator builds a :class:`Snapshot` whenever a vehicle becomes
idle or a request is raised, calls the rule, and carries out the returned :class:`Assignment` s.
Travel times come from a :data:`TravelTime` oracle (planned route times between stations).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol

import numpy as np

from scheduler.errors import SchedulerError

TravelTime = Callable[..., float]
"""Planned travel time (s) from one station to another carrying a payload (kg); ``inf`` if none.

Called as ``travel_time(origin, destination, payload_kg)``, or with the vehicle type as a fourth
argument for a vehicle whose :attr:`VehicleView.vehicle_type` is set (a mixed fleet, where each
type has its own route times)."""


def _check_finite(owner: str, name: str, value: float, *, non_negative: bool = False) -> None:
    if not math.isfinite(value):
        raise SchedulerError(f"{owner}: {name} must be finite, got {value!r}")
    if non_negative and value < 0.0:
        raise SchedulerError(f"{owner}: {name} must be >= 0, got {value!r}")


@dataclass(frozen=True)
class TransportRequest:
    """A part waiting at a station to be carried to another station.

    Parameters
    ----------
    id : str
        Unique request identifier.
    pickup_station, dropoff_station : str
        Station names where the part is picked up and where it is delivered.
    created_at_s : float
        Simulation time (s) at which the request was raised.
    payload_kg : float
        Mass of the part (kg), carried on the loaded trip.
    part_id : str
        Identifier of the part being moved.
    """

    id: str
    pickup_station: str
    dropoff_station: str
    created_at_s: float
    payload_kg: float = 0.0
    part_id: str = ""

    def __post_init__(self) -> None:
        owner = f"request {self.id!r}"
        _check_finite(owner, "created_at_s", self.created_at_s)
        _check_finite(owner, "payload_kg", self.payload_kg, non_negative=True)


@dataclass(frozen=True)
class VehicleView:
    """What a rule knows about one AGV that can take a new job.

    Parameters
    ----------
    id : str
        Unique vehicle identifier.
    station : str
        Station where the vehicle is, or where it will be when it becomes free; empty travel
        starts here.
    available_at_s : float
        Time (s) at which the vehicle can start a new job (<= snapshot time when idle now).
    idle_since_s : float
        Time (s) since which the vehicle has been idle (the order of becoming idle).
    busy_time_s : float
        Time (s) spent on jobs so far (travelling, loading, unloading).
    in_service_since_s : float
        Time (s) at which the vehicle entered service; utilisation is measured from here.
    max_payload_kg : float
        Heaviest part the vehicle may carry (kg); requests heavier than this are never assigned
        to it.
    vehicle_type : str
        The vehicle's type, passed to the travel-time oracle; empty: the oracle's only type.
    """

    id: str
    station: str
    available_at_s: float
    idle_since_s: float
    busy_time_s: float = 0.0
    in_service_since_s: float = 0.0
    max_payload_kg: float = math.inf
    vehicle_type: str = ""

    def __post_init__(self) -> None:
        owner = f"vehicle {self.id!r}"
        _check_finite(owner, "available_at_s", self.available_at_s)
        _check_finite(owner, "idle_since_s", self.idle_since_s)
        _check_finite(owner, "busy_time_s", self.busy_time_s, non_negative=True)
        _check_finite(owner, "in_service_since_s", self.in_service_since_s)
        if not self.max_payload_kg >= 0.0:
            raise SchedulerError(f"{owner}: max_payload_kg must be >= 0, got {self.max_payload_kg}")

    def utilisation(self, time_s: float) -> float:
        """Share of time in service spent busy, in [0, 1] (0 before any time has passed)."""
        elapsed = time_s - self.in_service_since_s
        if elapsed <= 0.0:
            return 0.0
        return min(1.0, self.busy_time_s / elapsed)

    def can_carry(self, request: TransportRequest) -> bool:
        """Whether the request's payload is within this vehicle's maximum payload."""
        return request.payload_kg <= self.max_payload_kg


def _frozen_mapping(values: Mapping[str, float] | Mapping[str, int]) -> Mapping[str, float]:
    return MappingProxyType(dict(values))


@dataclass(frozen=True)
class Snapshot:
    """The state of the cell at one dispatching decision.

    Parameters
    ----------
    time_s : float
        Current simulation time (s).
    vehicles : tuple of VehicleView
        Vehicles that may be given a job now (idle, or about to be free).
    requests : tuple of TransportRequest
        Requests waiting for a vehicle (not yet assigned).
    outgoing_queue : Mapping[str, int]
        Number of parts in each station's outgoing queue (waiting to be picked up); stations not
        listed count as the number of waiting requests whose pickup is there.
    last_dispatch_s : Mapping[str, float]
        Time (s) a vehicle was last dispatched to pick up at each station (for the modified
        first-come-first-served rule); stations not listed were never served.
    """

    time_s: float
    vehicles: tuple[VehicleView, ...] = ()
    requests: tuple[TransportRequest, ...] = ()
    outgoing_queue: Mapping[str, int] = field(default_factory=dict)
    last_dispatch_s: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_finite("snapshot", "time_s", self.time_s)
        object.__setattr__(self, "vehicles", tuple(self.vehicles))
        object.__setattr__(self, "requests", tuple(self.requests))
        object.__setattr__(self, "outgoing_queue", _frozen_mapping(self.outgoing_queue))
        object.__setattr__(self, "last_dispatch_s", _frozen_mapping(self.last_dispatch_s))
        for kind, ids in (
            ("vehicle", [v.id for v in self.vehicles]),
            ("request", [r.id for r in self.requests]),
        ):
            if len(set(ids)) != len(ids):
                dup = sorted({i for i in ids if ids.count(i) > 1})
                raise SchedulerError(f"snapshot: duplicate {kind} ids {dup}")
        for station, n in self.outgoing_queue.items():
            if n < 0:
                raise SchedulerError(f"snapshot: outgoing_queue[{station!r}] = {n} is negative")

    def queue_length(self, station: str) -> int:
        """Outgoing queue length at ``station`` (falls back to the waiting requests there)."""
        if station in self.outgoing_queue:
            return int(self.outgoing_queue[station])
        return sum(1 for r in self.requests if r.pickup_station == station)


@dataclass(frozen=True)
class Assignment:
    """One decision: ``vehicle_id`` serves ``request_id``.

    Parameters
    ----------
    vehicle_id, request_id : str
        The vehicle and the request it serves.
    empty_travel_s : float
        Planned empty travel time (s) from the vehicle's station to the pickup station.
    pickup_at_s : float
        Planned arrival time (s) at the pickup station: ``max(now, available_at_s)`` plus the
        empty travel.
    """

    vehicle_id: str
    request_id: str
    empty_travel_s: float
    pickup_at_s: float


class Rule(Protocol):
    """A dispatching rule: a pure function of snapshot, travel-time oracle and generator."""

    def __call__(
        self, snapshot: Snapshot, travel_time: TravelTime, rng: np.random.Generator
    ) -> tuple[Assignment, ...]: ...
