"""Scenario YAML (``experiments/*.yaml``): a cell, its fleet, its parts and how the run is set up.

Loading checks everything a user can get wrong and raises
:class:`~fleet.errors.InputFileError` naming the file, the key path (for example
``part_types.housing.routing[2].station``) and the reason: unknown keys, unknown stations,
machines or vehicle types, a part heavier than a vehicle's maximum payload, a negative rate, a
repeated key, a number given as true/false or as a string, a value that is not finite or beyond
its bound (:mod:`fleet.limits`).

Example::

    name: fmc-default
    layout: ../layouts/fmc-cell.yaml          # relative to this file
    fleet:
      agvs: {rbk: 4}                          # vehicle type -> count (vehicles/default.yaml)
      home_stations: [P1, P2, P3, P4]
      parking_stations: [P1, P2, P3, P4]
      load_time_s: 20
      unload_time_s: 20
      idle_delay_s: 60
    machines:
      M1: {input_station: M1-in, output_station: M1-out, input_buffer: 2, output_buffer: 2,
           breakdowns: {uptime: {dist: exponential, mean_s: 7200},   # optional: MTBF 2 h,
                        repair: {dist: exponential, mean_s: 600}}}   # MTTR 10 min
    part_types:
      housing:
        mass_kg: 120
        source: LU-in
        sink: LU-out
        release: {kind: poisson, rate_per_h: 20}
        routing:
          - {station: M1, time: {dist: triangular, low_s: 200, mode_s: 240, high_s: 300}}
    dispatching: nearest_vehicle
    horizon_s: 86400
    warmup_s: 3600
    seed: 1
    travel_model: dynamic                     # or constant_speed
    constant_speed: {speed_mps: 1.5, acceleration_mps2: 0.5}
    route_settings: {time_limit_s: 60}        # planner.search.route.RouteSettings overrides
    traffic: {enabled: true, clearance_m: 0.1}  # fleet.traffic.TrafficSpec; dynamic model only
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from fleet.distributions import Distribution
from fleet.errors import InputFileError
from fleet.files import check_name
from fleet.limits import (
    MAX_HORIZON_S,
    MAX_RATE_PER_H,
    MAX_RELEASES,
    MIN_INTERVAL_S,
    MIN_MEAN_UPTIME_S,
    Seconds,
    Seed,
)
from fleet.scenario_checks import (
    check_dispatching,
    check_route_settings,
    file_digest,
    read_release_csv,
    warmup_problem,
)
from fleet.traffic.spec import TrafficSpec
from fleet.vehicles import DEFAULT_VEHICLE_FILE, load_vehicles, read_yaml
from planner.vehicle.parameters import Vehicle

if TYPE_CHECKING:
    from fleet.layout import Layout


class _Model(BaseModel):
    # strict: no bool or string taken for a number; finite: no .inf or .nan anywhere
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class BatterySpec(_Model):
    """The AGVs' batteries (every AGV of the fleet has one), and where they charge.

    Each trip draws its planned traction energy (the route's ``energy_j``: the dynamic travel
    model) and the base load ``base_power_kw`` runs all the time. An AGV that ends a job below
    ``charge_below_soc`` drives to the nearest free charging station (a parking station) and
    charges at ``charge_power_kw`` (less the base load) up to ``charge_to_soc``; with every
    charging station taken it works on and tries again after its next job.
    """

    capacity_kwh: float = Field(gt=0, le=10_000)
    initial_soc: float = Field(1.0, ge=0, le=1)
    charge_below_soc: float = Field(ge=0, le=1)
    charge_to_soc: float = Field(1.0, gt=0, le=1)
    charge_power_kw: float = Field(gt=0, le=10_000)
    base_power_kw: float = Field(0.0, ge=0, le=10_000)
    charging_stations: list[str] = Field(min_length=1)

    @model_validator(mode="after")
    def _levels(self) -> BatterySpec:
        if not self.charge_below_soc < self.charge_to_soc:
            raise ValueError(
                f"charge_below_soc ({self.charge_below_soc}) must be below charge_to_soc "
                f"({self.charge_to_soc})"
            )
        if not self.base_power_kw < self.charge_power_kw:
            raise ValueError(
                f"base_power_kw ({self.base_power_kw}) must be below charge_power_kw "
                f"({self.charge_power_kw}): the battery would never charge"
            )
        return self


class FleetSpec(_Model):
    """The AGVs: how many of each vehicle type, where they start and park, handling times (s).

    ``idle_delay_s``: an idle AGV away from a parking station drives to the nearest free one after
    this delay. ``reserve_dropoff``: a request is only dispatched when its drop-off machine has a
    free input slot (reserved for it); with ``false`` AGVs may wait, blocked, at full inputs.
    """

    agvs: dict[str, Annotated[int, Field(ge=0, le=1000)]] = Field(min_length=1)
    vehicles_file: str | None = None
    home_stations: list[str] = Field(min_length=1)
    parking_stations: list[str] = Field(default_factory=list)
    load_time_s: Seconds
    unload_time_s: Seconds
    idle_delay_s: Seconds = 60.0
    reserve_dropoff: bool = True
    battery: BatterySpec | None = None

    @model_validator(mode="after")
    def _counts(self) -> FleetSpec:
        if sum(self.agvs.values()) < 1:
            raise ValueError("agvs: the fleet needs at least one AGV")
        return self


class BreakdownSpec(_Model):
    """Failures of a machine: up for ``uptime``, then down for ``repair``, again.

    ``counts: clock`` (default): the uptime runs in clock time, whatever the machine does;
    ``counts: processing``: only while it processes (wear by use). A failure during an operation
    interrupts it; the operation resumes with its remaining time once the machine is repaired
    (preempt-resume). A machine that is down starts no new part; its buffers still take and give
    parts.
    """

    uptime: Distribution
    repair: Distribution
    counts: Literal["clock", "processing"] = "clock"

    @model_validator(mode="after")
    def _uptime_positive(self) -> BreakdownSpec:
        if not self.uptime.mean() > 0.0:
            raise ValueError("uptime must have a positive mean (s): a machine never up never works")
        if self.uptime.mean() < MIN_MEAN_UPTIME_S:
            raise ValueError(
                f"uptime must have a mean of at least {MIN_MEAN_UPTIME_S:g} s (got "
                f"{self.uptime.mean():g} s): a machine failing more often would keep the run "
                "from ending"
            )
        return self


class MachineSpec(_Model):
    """A machine: where AGVs drop parts (input) and pick them up (output), and its buffers."""

    input_station: str
    output_station: str | None = None
    input_buffer: int = Field(2, ge=1, le=10_000)
    output_buffer: int = Field(2, ge=1, le=10_000)
    breakdowns: BreakdownSpec | None = None

    @property
    def pickup_station(self) -> str:
        return self.output_station if self.output_station is not None else self.input_station


class RoutingStep(_Model):
    """One operation: the machine that does it and its processing time."""

    station: str
    time: Distribution


class ReleaseSpec(_Model):
    """How parts enter: ``poisson`` (rate_per_h), ``interval`` (interval_s) or ``csv`` (file)."""

    kind: Literal["poisson", "interval", "csv"]
    rate_per_h: float | None = Field(None, gt=0, le=MAX_RATE_PER_H)
    interval_s: float | None = Field(None, ge=MIN_INTERVAL_S, le=MAX_HORIZON_S)
    offset_s: Seconds = 0.0
    file: str | None = None

    @model_validator(mode="after")
    def _parameters(self) -> ReleaseSpec:
        need = {"poisson": "rate_per_h", "interval": "interval_s", "csv": "file"}[self.kind]
        if getattr(self, need) is None:
            raise ValueError(f"a {self.kind} release needs {need}")
        for other in ("rate_per_h", "interval_s", "file"):
            if other != need and getattr(self, other) is not None:
                raise ValueError(f"a {self.kind} release takes no {other}")
        return self


class PartTypeSpec(_Model):
    """A part type: mass (kg), where it enters and leaves, its routing and its release process."""

    mass_kg: float = Field(ge=0, le=100_000)
    source: str
    sink: str
    release: ReleaseSpec
    routing: list[RoutingStep] = Field(default_factory=list)


class ConstantSpeedSpec(_Model):
    """The naive travel model: a trapezoidal speed profile (m/s, m/s²)."""

    speed_mps: float = Field(default=1.5, ge=0.01, le=50)
    acceleration_mps2: float = Field(default=0.5, ge=0.01, le=50)


class ScenarioSpec(_Model):
    """The validated content of a scenario YAML (paths still as written)."""

    name: str | None = None
    layout: str
    fleet: FleetSpec
    machines: dict[str, MachineSpec] = Field(default_factory=dict)
    part_types: dict[str, PartTypeSpec] = Field(min_length=1)
    dispatching: str = "nearest_vehicle"
    horizon_s: float = Field(gt=0, le=MAX_HORIZON_S)
    warmup_s: Seconds = 0.0
    seed: Seed = 0
    travel_model: Literal["dynamic", "constant_speed"] = "dynamic"
    constant_speed: ConstantSpeedSpec = ConstantSpeedSpec()
    route_method: Literal["graph", "seed"] = "graph"
    route_settings: dict[str, float | int | bool] = Field(default_factory=dict)
    traffic: TrafficSpec = TrafficSpec()
    speed_zones: bool = True

    @field_validator("name")
    @classmethod
    def _folder_name(cls, name: str | None) -> str | None:
        return None if name is None else check_name(name, "name")

    @model_validator(mode="after")
    def _releases(self) -> ScenarioSpec:
        # The parts the horizon asks for bound the run's events (and its memory).
        expected = 0.0
        for pt in self.part_types.values():
            r = pt.release
            if r.rate_per_h is not None:
                expected += r.rate_per_h * self.horizon_s / 3600.0
            elif r.interval_s is not None:
                expected += max(self.horizon_s - r.offset_s, 0.0) / r.interval_s
        if expected > MAX_RELEASES:
            raise ValueError(
                f"horizon_s ({self.horizon_s:g}) and the release rates ask for about "
                f"{expected:.3g} parts; at most {MAX_RELEASES:,} per run"
            )
        return self

    @field_validator("warmup_s")
    @classmethod
    def _warmup(cls, warmup_s: float, info: ValidationInfo) -> float:
        horizon_s = info.data.get("horizon_s")  # absent when it failed its own checks
        problem = None if horizon_s is None else warmup_problem(warmup_s, horizon_s)
        if problem is not None:
            raise ValueError(problem)
        return warmup_s

    @model_validator(mode="after")
    def _traffic(self) -> ScenarioSpec:
        # Traffic management needs trajectories; by default it applies to the dynamic model only.
        asked = "traffic" in self.model_fields_set and self.traffic.enabled
        if asked and self.travel_model == "constant_speed":
            raise ValueError(
                "traffic management needs planned trajectories: with travel_model "
                "constant_speed set traffic: {enabled: false}"
            )
        return self


@dataclass(frozen=True)
class AgvSpec:
    """One AGV of the fleet: its name, vehicle type and home station."""

    name: str
    vehicle_type: str
    home: str


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario: the spec plus the layout, the vehicle types and CSV release times.

    Attributes
    ----------
    name : str
        The scenario's name (the ``name`` key, or the file's stem).
    path : Path
        The YAML file.
    spec : ScenarioSpec
        The validated YAML content.
    layout : Layout
        The loaded layout (``fleet.layout.Layout``).
    vehicles : dict[str, Vehicle]
        The vehicle types the fleet uses, empty (no payload), by name.
    release_times : dict[str, ndarray]
        For part types released from a CSV: the release times (s), sorted, shape (n,).
    sources : tuple of (str, str)
        Every file the scenario refers to (layout, vehicle types, release CSVs) as (resolved
        path, SHA-256 of its bytes), read when loaded.
    """

    name: str
    path: Path
    spec: ScenarioSpec
    layout: Layout
    vehicles: dict[str, Vehicle]
    release_times: dict[str, npt.NDArray[np.float64]]
    sources: tuple[tuple[str, str], ...] = ()

    def sources_digest(self) -> str:
        """A hash of the contents of every file the scenario refers to (see ``sources``).

        With the scenario's own content it identifies a run's inputs: editing a release CSV or
        moving a station in the layout changes it, whatever the file names.
        """
        import hashlib

        text = "\n".join(f"{p}\t{h}" for p, h in self.sources)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def with_changes(self, changes: Mapping[str, Any]) -> Scenario:
        """A copy with dotted-key changes (``{"fleet.agvs.rbk": 8}``), validated like the file
        (:func:`fleet.notebook.scenario_with_changes`)."""
        from fleet.notebook import scenario_with_changes

        return scenario_with_changes(self, changes)

    def agvs(self) -> list[AgvSpec]:
        """The AGVs in a fixed order (``AGV1`` …), homes assigned round-robin."""
        homes = self.spec.fleet.home_stations
        out: list[AgvSpec] = []
        for vtype, count in self.spec.fleet.agvs.items():
            for _ in range(count):
                i = len(out)
                out.append(AgvSpec(f"AGV{i + 1}", vtype, homes[i % len(homes)]))
        return out

    def operation_stations(self, part_type: str) -> list[tuple[str, str]]:
        """The (drop-off, pick-up) stations of each stop of a part: source, machines, sink."""
        pt = self.spec.part_types[part_type]
        stops = [(pt.source, pt.source)]
        for step in pt.routing:
            m = self.spec.machines[step.station]
            stops.append((m.input_station, m.pickup_station))
        stops.append((pt.sink, pt.sink))
        return stops

    def loaded_legs(self) -> list[tuple[str, str, float]]:
        """Every (from, to, payload kg) trip a loaded AGV makes, in a fixed order, no duplicates."""
        legs: dict[tuple[str, str, float], None] = {}
        for name, pt in self.spec.part_types.items():
            stops = self.operation_stations(name)
            for (_, pick), (drop, _) in itertools.pairwise(stops):
                if pick != drop:
                    legs[(pick, drop, float(pt.mass_kg))] = None
        return list(legs)

    def pickup_stations(self) -> list[str]:
        """Stations where parts wait for an AGV (sources and machine outputs), sorted."""
        return sorted({pick for pick, _, _ in self.loaded_legs()})

    def dropoff_stations(self) -> list[str]:
        """Stations where AGVs deliver (machine inputs and sinks), sorted."""
        return sorted({drop for _, drop, _ in self.loaded_legs()})


def load_scenario(path: Path | str) -> Scenario:
    """Read and validate a scenario YAML, its layout, vehicle types and release CSVs."""
    path = Path(path)
    return scenario_from_data(read_yaml(path), path)


def scenario_from_data(data: Any, path: Path) -> Scenario:
    """Validate a scenario mapping as if read from ``path``: errors name ``path``, and its
    layout, vehicle and release files are found relative to ``path``'s folder."""
    from fleet.layout import load_layout

    if not isinstance(data, dict):
        raise InputFileError(path, "", "the file must hold a mapping of scenario keys")
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as exc:
        raise _input_error(path, exc) from None
    base = path.resolve().parent
    if not (base / spec.layout).is_file():
        raise InputFileError(path, "layout", f"no layout file {base / spec.layout}")
    layout = load_layout(base / spec.layout)
    if not spec.speed_zones:  # the same run without the layout's zones: what they cost
        layout = layout.without_zones()
    vehicle_file = (
        base / spec.fleet.vehicles_file if spec.fleet.vehicles_file else DEFAULT_VEHICLE_FILE
    )
    if not vehicle_file.is_file():
        raise InputFileError(path, "fleet.vehicles_file", f"no vehicle file {vehicle_file}")
    known = load_vehicles(vehicle_file)
    vehicles: dict[str, Vehicle] = {}
    for vtype in spec.fleet.agvs:
        if vtype not in known:
            raise InputFileError(
                path,
                f"fleet.agvs.{vtype}",
                f"unknown vehicle type (known in {vehicle_file}: {', '.join(sorted(known))})",
            )
        vehicles[vtype] = known[vtype]
    _check_references(path, spec, layout, vehicles)
    release_times = {
        name: read_release_csv(path, f"part_types.{name}.release.file", base / pt.release.file)
        for name, pt in spec.part_types.items()
        if pt.release.kind == "csv" and pt.release.file is not None
    }
    check_dispatching(path, spec.dispatching)
    check_route_settings(path, spec.route_settings)
    name = spec.name or path.stem
    try:
        check_name(name, "the scenario's name (the file's stem)")
    except ValueError as exc:
        raise InputFileError(path, "name", str(exc)) from None
    files = [base / spec.layout, vehicle_file]
    files += [base / pt.release.file for pt in spec.part_types.values() if pt.release.file]
    return Scenario(
        name=name,
        path=path,
        spec=spec,
        layout=layout,
        vehicles=vehicles,
        release_times=release_times,
        sources=tuple((str(f.resolve()), file_digest(path, f)) for f in files),
    )


def _check_references(
    path: Path, spec: ScenarioSpec, layout: Layout, vehicles: dict[str, Vehicle]
) -> None:
    stations = layout.stations

    def station(key: str, name: str) -> None:
        if name not in stations:
            raise InputFileError(
                path, key, f"unknown station {name!r} (not in layout {layout.name!r})"
            )

    for i, name in enumerate(spec.fleet.home_stations):
        station(f"fleet.home_stations[{i}]", name)
    for i, name in enumerate(spec.fleet.parking_stations):
        station(f"fleet.parking_stations[{i}]", name)
    battery = spec.fleet.battery
    if battery is not None:
        for i, name in enumerate(battery.charging_stations):
            key = f"fleet.battery.charging_stations[{i}]"
            station(key, name)
            if name not in spec.fleet.parking_stations:
                raise InputFileError(
                    path, key, f"charging station {name!r} must also be a parking station"
                )
        if spec.travel_model != "dynamic":
            raise InputFileError(
                path,
                "fleet.battery",
                "batteries need the trips' traction energies: set travel_model: dynamic",
            )
    for mname, m in spec.machines.items():
        station(f"machines.{mname}.input_station", m.input_station)
        if m.output_station is not None:
            station(f"machines.{mname}.output_station", m.output_station)
    for pname, pt in spec.part_types.items():
        key = f"part_types.{pname}"
        station(f"{key}.source", pt.source)
        station(f"{key}.sink", pt.sink)
        for i, step in enumerate(pt.routing):
            if step.station not in spec.machines:
                raise InputFileError(
                    path,
                    f"{key}.routing[{i}].station",
                    f"unknown station {step.station!r}: not a machine of this scenario "
                    f"(machines: {', '.join(sorted(spec.machines)) or 'none'})",
                )
        for vtype, vehicle in vehicles.items():
            if pt.mass_kg > vehicle.max_payload_kg:
                raise InputFileError(
                    path,
                    f"{key}.mass_kg",
                    f"{pt.mass_kg:g} kg exceeds the maximum payload of vehicle type "
                    f"{vtype!r} ({vehicle.max_payload_kg:g} kg)",
                )


def _input_error(path: Path, exc: ValidationError) -> InputFileError:
    """The first pydantic error as an InputFileError with a dotted key path."""
    from fleet.limits import error_reason

    err = exc.errors()[0]
    return InputFileError(path, _key_path(err["loc"]), error_reason(err))


def _key_path(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif str(part).startswith(("function-", "constrained-")):
            continue
        else:
            out += f".{part}" if out else str(part)
    return out
