"""The route table of a scenario: every trip its AGVs can drive, planned before the run.

:func:`required_routes` lists the trips (vehicle type, from station, to station, payload): every
loaded leg of every part type with that part's mass, and every empty trip an AGV can make (from
where it can become free to where it can be sent). :func:`build_route_table` plans them with
:func:`planner.search.route.plan_route` through the SQLite route cache (in parallel processes when
many
are missing), or, with ``travel_model: constant_speed``, drives the shortest collision-free path
with a trapezoidal speed profile. A station no route can reach is a :class:`RouteTableError`
naming it.

Every route between two stations is planned in the layout's route world
(:meth:`fleet.layout.Layout.route_world`): the obstacles plus the docked footprints of all the
other stations, so an AGV standing at a station is never in the way of another station's trips.
The route cache key holds that world, so switching the layout's ``station_keep_out`` (or moving a
station) plans the routes again.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from fleet.errors import FleetError

if TYPE_CHECKING:
    import pandas as pd

    from fleet.layout import Layout
    from fleet.scenario import Scenario
    from planner.geometry.world import World
    from planner.search.route import RouteSettings
    from planner.timing.trajectory import Trajectory
    from planner.vehicle.parameters import Vehicle

ROUTE_COLUMNS = (
    "vehicle_type",
    "from_station",
    "to_station",
    "payload_kg",
    "time_s",
    "distance_m",
    "energy_j",
    "constant_speed_time_s",
    "status",
    "compute_time_s",
)

Progress = Callable[[int, int], None]


class RouteTableError(FleetError):
    """A route the scenario needs cannot be planned (the message names the station)."""


class Memo(dict[Any, Any]):
    """A cache of values derived from a route table, not pickled (a new process rebuilds it)."""

    def __reduce__(self) -> tuple[type[Memo], tuple[()]]:
        return (Memo, ())


@dataclass(frozen=True)
class RouteSpec:
    """One trip to plan: vehicle type, stations and the payload carried (kg; 0 when empty)."""

    vehicle_type: str
    from_station: str
    to_station: str
    payload_kg: float


@dataclass(frozen=True)
class Route:
    """One planned trip.

    Attributes
    ----------
    spec : RouteSpec
        Which trip.
    time_s : float
        Travel time the simulation uses (s): the planned time, or the constant-speed time.
    distance_m : float
        Path length (m): of the planned trajectory, or of the shortest path (constant speed).
    energy_j : float
        Traction energy of the planned trajectory (J); nan with the constant-speed model.
    constant_speed_time_s : float
        The naive estimate (s): the shortest collision-free path at the scenario's constant
        speed and acceleration (trapezoidal profile).
    status : str
        ``"ok"`` or the planner's failure status.
    compute_time_s : float
        Planning time (s) when it was planned (also for routes now read from the cache).
    document : dict or None
        The trajectory JSON of the route (ARCHITECTURE.md) when planned.
    """

    spec: RouteSpec
    time_s: float
    distance_m: float
    energy_j: float
    constant_speed_time_s: float
    status: str
    compute_time_s: float
    document: dict[str, Any] | None = None


@dataclass(frozen=True)
class RouteTable:
    """Every route of a scenario, looked up by (vehicle type, from, to, payload).

    Attributes
    ----------
    routes : tuple of Route
        In the order of :func:`required_routes`.
    travel_model : str
        ``"dynamic"`` or ``"constant_speed"``.
    cache_hits, planned : int
        Routes read from the cache and routes planned in this build.
    """

    routes: tuple[Route, ...]
    travel_model: str
    cache_hits: int = 0
    planned: int = 0
    _index: dict[tuple[str, str, str, float], Route] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    holds: Mapping[tuple[str, str, str, float], tuple[str, ...]] = field(default_factory=dict)
    """(vehicle type, from, to, payload) -> the holding points the trip's route passes over, in
    order (:mod:`fleet.traffic.holding`); the legs between them are routes of the table."""
    memo: Memo = field(default_factory=lambda: Memo(), init=False, repr=False, compare=False)
    """Derived data that runs using this table in one process share (the footprint motions of
    traffic management); empty again when the table is pickled."""

    def __post_init__(self) -> None:
        for r in self.routes:
            s = r.spec
            self._index[(s.vehicle_type, s.from_station, s.to_station, float(s.payload_kg))] = r

    def _only_type(self) -> str:
        types = {r.spec.vehicle_type for r in self.routes}
        if len(types) != 1:
            raise FleetError(
                f"several vehicle types in the route table ({sorted(types)}): name one"
            )
        return next(iter(types))

    def route(
        self, from_station: str, to_station: str, payload_kg: float, vehicle_type: str | None = None
    ) -> Route:
        """The route of one trip; a :class:`FleetError` when it is not in the table."""
        vt = vehicle_type if vehicle_type is not None else self._only_type()
        key = (vt, from_station, to_station, float(payload_kg))
        if key not in self._index:
            raise FleetError(
                f"no route {from_station} -> {to_station} with {payload_kg:g} kg for {vt!r}"
            )
        return self._index[key]

    def time_s(
        self, vehicle_type: str, from_station: str, to_station: str, payload_kg: float
    ) -> float:
        """Travel time (s) of a trip; 0 when it starts where it ends."""
        if from_station == to_station:
            return 0.0
        return self.route(from_station, to_station, payload_kg, vehicle_type).time_s

    def travel_table(self, vehicle_type: str) -> dict[tuple[str, str, float], float]:
        """(from, to, payload kg) -> time (s) of one vehicle type, for the simulation's lookups."""
        return self._per_trip(vehicle_type, "time_s")

    def energy_table(self, vehicle_type: str) -> dict[tuple[str, str, float], float]:
        """(from, to, payload kg) -> traction energy (J) of one vehicle type (nan: none)."""
        return self._per_trip(vehicle_type, "energy_j")

    def _per_trip(self, vehicle_type: str, value: str) -> dict[tuple[str, str, float], float]:
        return {
            (s.from_station, s.to_station, float(s.payload_kg)): getattr(r, value)
            for r in self.routes
            if (s := r.spec).vehicle_type == vehicle_type
        }

    def trajectory(
        self, from_station: str, to_station: str, payload_kg: float, vehicle_type: str | None = None
    ) -> Trajectory | None:
        """The planned trajectory of a trip (None with the constant-speed model)."""
        import numpy as np

        from planner.timing.trajectory import Trajectory

        doc = self.route(from_station, to_station, payload_kg, vehicle_type).document
        if doc is None:
            return None
        return Trajectory.from_json_intervals(np.asarray(doc["passing_points"]), doc["intervals"])

    def frame(self) -> pd.DataFrame:
        """One row per route: columns :data:`ROUTE_COLUMNS`."""
        import pandas as pd

        rows = [
            (
                r.spec.vehicle_type,
                r.spec.from_station,
                r.spec.to_station,
                float(r.spec.payload_kg),
                r.time_s,
                r.distance_m,
                r.energy_j,
                r.constant_speed_time_s,
                r.status,
                r.compute_time_s,
            )
            for r in self.routes
        ]
        return pd.DataFrame.from_records(rows, columns=list(ROUTE_COLUMNS))

    def routes_json(self) -> dict[str, Any]:
        """``routes.json`` of the results folder: the trajectory JSON of every planned route."""
        return {
            "format": "agv-route-table/1",
            "travel_model": self.travel_model,
            "routes": [
                {
                    "vehicle_type": r.spec.vehicle_type,
                    "from_station": r.spec.from_station,
                    "to_station": r.spec.to_station,
                    "payload_kg": r.spec.payload_kg,
                    "time_s": r.time_s,
                    "distance_m": r.distance_m,
                    "energy_j": None if math.isnan(r.energy_j) else r.energy_j,
                    "constant_speed_time_s": r.constant_speed_time_s,
                    "status": r.status,
                    "trajectory": r.document,
                }
                for r in self.routes
            ],
        }


def required_routes(scenario: Scenario) -> list[RouteSpec]:
    """Every trip the scenario's AGVs can drive, for each vehicle type, without duplicates.

    Loaded: each leg of each part type's routing with the part's mass. Empty: from every station
    where an AGV can be free (homes, parking stations, drop-off stations) to every pickup station,
    and to every parking station from where an AGV can decide to park (not from a parking station).
    With batteries also from every such station to every charging station, and from every
    charging station to every parking station (an idle AGV makes room at a charger).
    """
    fleet = scenario.spec.fleet
    parking = list(dict.fromkeys(fleet.parking_stations))
    origins = list(dict.fromkeys([*fleet.home_stations, *parking, *scenario.dropoff_stations()]))
    pickups = scenario.pickup_stations()
    empty: dict[tuple[str, str], None] = {}
    for o in origins:
        for d in pickups:
            if o != d:
                empty[(o, d)] = None
        if o not in parking:
            for d in parking:
                if o != d:
                    empty[(o, d)] = None
    if fleet.battery is not None:
        chargers = fleet.battery.charging_stations
        empty |= {(o, c): None for o in origins for c in chargers if o != c}
        empty |= {(c, d): None for c in chargers for d in parking if c != d}
    out: list[RouteSpec] = []
    for vtype in scenario.vehicles:
        out.extend(RouteSpec(vtype, a, b, p) for a, b, p in scenario.loaded_legs())
        out.extend(RouteSpec(vtype, a, b, 0.0) for a, b in empty)
    return list(dict.fromkeys(out))


def trapezoid_time_s(distance_m: float, speed_mps: float, acceleration_mps2: float) -> float:
    """Rest-to-rest time (s) over a distance at most ``speed_mps``, accelerating and braking at
    ``acceleration_mps2`` (a trapezoidal profile; triangular when too short to reach the speed)."""
    if distance_m <= 0.0:
        return 0.0
    ramp = speed_mps * speed_mps / acceleration_mps2  # distance of speeding up plus slowing down
    if distance_m >= ramp:
        return distance_m / speed_mps + speed_mps / acceleration_mps2
    return 2.0 * math.sqrt(distance_m / acceleration_mps2)


def build_route_table(
    scenario: Scenario,
    *,
    cache_path: Path | str | None = None,
    workers: int | None = None,
    progress: Progress | None = None,
) -> RouteTable:
    """Plan (or look up) every route of the scenario.

    Parameters
    ----------
    scenario : Scenario
        The loaded scenario.
    cache_path : path, optional
        The SQLite route cache (default ``.cache/routes.sqlite`` under the working directory).
        With the constant-speed model only the shortest-path distances are cached there, and
        only when a path is given.
    workers : int, optional
        Planning processes for the cache misses (default: the CPU count; 1 plans here).
    progress : callable, optional
        ``progress(done, total)`` as routes are planned.

    Raises
    ------
    RouteTableError
        When a route cannot be planned; the message names the station that cannot be reached
        (or left).
    """
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise FleetError(f"--workers must be >= 1, got {workers}")
    specs = required_routes(scenario)
    for vehicle in scenario.vehicles.values():
        scenario.layout.check_stations(vehicle)  # every type fits its stations and their gaps
    constant = scenario.spec.travel_model == "constant_speed"
    if constant and cache_path is None:
        paths = _shortest_paths(scenario, specs, progress)
    else:
        paths = _cached_paths(scenario, specs, _cache_file(cache_path))
    distances = {s: d for s, (d, _) in paths.items()}
    naive = {s: _naive_time_s(scenario, s, *paths[s]) for s in specs}
    if constant:
        routes = tuple(
            Route(s, naive[s], distances[s], math.nan, naive[s], "ok", 0.0) for s in specs
        )
        return RouteTable(routes, "constant_speed")
    from fleet.traffic.holding import with_legs

    table = _plan_dynamic(scenario, specs, naive, cache_path, workers, progress)
    return with_legs(scenario, table, cache_path, workers, progress)


def _cache_file(cache_path: Path | str | None) -> Path:
    """The cache file, checked to be a writable file path (its folder created)."""
    from fleet.files import check_output_file

    path = Path(cache_path) if cache_path is not None else Path(".cache") / "routes.sqlite"
    check_output_file(path, "--cache")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FleetError(f"--cache {path}: cannot create its folder ({exc.strerror})") from None
    return path


def _naive_time_s(
    scenario: Scenario, spec: RouteSpec, distance_m: float, points: list[list[float]] | None
) -> float:
    """The constant-speed model's time of a trip: the trapezoid over its shortest path, slowed
    to the speed zones' limits where the footprint meets them (:mod:`fleet.constant_speed`)."""
    cs = scenario.spec.constant_speed
    world = scenario.layout.world()
    if not world.zones or points is None:
        return trapezoid_time_s(distance_m, cs.speed_mps, cs.acceleration_mps2)
    from fleet.constant_speed import zone_stretches, zoned_time_s

    a = scenario.layout.stations[spec.from_station].pose
    path = np.asarray(points, dtype=float)
    if math.dist(path[0], a[:2]) > math.dist(path[-1], a[:2]):
        path = path[::-1]  # (one path serves both directions of a pair)
    vehicle = scenario.vehicles[spec.vehicle_type]
    stretches = zone_stretches(path, vehicle, world.zone_map)
    if not stretches:
        return trapezoid_time_s(distance_m, cs.speed_mps, cs.acceleration_mps2)
    return zoned_time_s(distance_m, stretches, cs.speed_mps, cs.acceleration_mps2)


def _cached_paths(
    scenario: Scenario, specs: list[RouteSpec], cache_path: Path
) -> dict[RouteSpec, tuple[float, list[list[float]] | None]]:
    """:func:`_shortest_paths` through the route cache (keyed like the routes)."""
    from planner.route_cache import RouteCache, route_key

    world_hash = geometry_hash(scenario.layout.world())
    version = _planner_version()
    keys: dict[RouteSpec, str] = {}
    for s in specs:
        a = scenario.layout.stations[s.from_station].pose
        b = scenario.layout.stations[s.to_station].pose
        keys[s] = route_key(
            kind="disc-shortest-path",
            world=world_hash,
            radius_m=scenario.vehicles[s.vehicle_type].width_m / 2.0,
            start=tuple(sorted((tuple(a[:2]), tuple(b[:2])))),
            version=version,
        )
    cache = RouteCache(cache_path)
    found = cache.get_many(set(keys.values()))
    missing = [s for s in specs if keys[s] not in found or "points" not in found[keys[s]]]
    computed = _shortest_paths(scenario, missing) if missing else {}
    if computed:
        cache.put_many(
            {keys[s]: {"distance_m": d, "points": pts} for s, (d, pts) in computed.items()}
        )
    out: dict[RouteSpec, tuple[float, list[list[float]] | None]] = {}
    for s in specs:
        if s in computed:
            out[s] = computed[s]
        else:
            value = found[keys[s]]
            out[s] = (float(value["distance_m"]), value["points"])
    return out


def _shortest_paths(
    scenario: Scenario, specs: list[RouteSpec], progress: Progress | None = None
) -> dict[RouteSpec, tuple[float, list[list[float]] | None]]:
    """Length (m) and bend points of the shortest collision-free CG path of every trip (disc
    of the half width).

    The naive model's path: among the static obstacles only (the docked footprints of the other
    stations are not kept out; one roadmap serves every trip).
    """
    from planner.errors import PlannerError
    from planner.search.lower_bound import lower_bound_roadmap

    world = scenario.layout.world()
    roadmaps = {vt: lower_bound_roadmap(world, v) for vt, v in scenario.vehicles.items()}
    out: dict[RouteSpec, tuple[float, list[list[float]] | None]] = {}
    memo: dict[tuple[str, ...], tuple[float, list[list[float]] | None]] = {}
    n_pairs = len({(s.vehicle_type, *sorted((s.from_station, s.to_station))) for s in specs})
    for s in specs:
        # The disc's shortest path is symmetric: plan each unordered pair once.
        key = (s.vehicle_type, *sorted((s.from_station, s.to_station)))
        if key not in memo:
            a = scenario.layout.stations[s.from_station].pose
            b = scenario.layout.stations[s.to_station].pose
            try:
                path = roadmaps[s.vehicle_type].shortest_path(a[:2], b[:2])
                memo[key] = (float(path.length_m), np.asarray(path.points, dtype=float).tolist())
            except PlannerError as exc:
                _raise_unreachable(scenario, s, f"no collision-free path ({exc})")
            if progress is not None:
                progress(len(memo), n_pairs)
        out[s] = memo[key]
    return out


def _route_world(scenario: Scenario, spec: RouteSpec) -> World:
    """The world a trip is planned in: the layout's obstacles and the other stations' docks."""
    return scenario.layout.route_world(
        spec.from_station, spec.to_station, scenario.vehicles[spec.vehicle_type]
    )


def _route_task(scenario: Scenario, spec: RouteSpec) -> dict[str, Any]:
    layout: Layout = scenario.layout
    vehicle: Vehicle = scenario.vehicles[spec.vehicle_type].with_payload(spec.payload_kg)
    return {
        "world": _route_world(scenario, spec),
        "base_world": layout.world(),
        "vehicle": vehicle,
        "start": tuple(float(v) for v in layout.stations[spec.from_station].pose),
        "goal": tuple(float(v) for v in layout.stations[spec.to_station].pose),
        "method": scenario.spec.route_method,
        "settings": route_settings(scenario),
        "route": spec,
        "scenario_path": str(scenario.path),
        # the per-layout stage's goals (planner.search.route.prepare_goals): every station pose
        "station_poses": tuple(
            tuple(float(v) for v in st.pose) for _, st in sorted(layout.stations.items())
        ),
    }


def route_settings(scenario: Scenario) -> RouteSettings:
    """The planner's route settings: defaults with the scenario's ``route_settings`` overrides."""
    from planner.search.route import RouteSettings

    return RouteSettings(**scenario.spec.route_settings)  # type: ignore[arg-type]


WALL_TIME_SETTINGS = ("time_limit_s",)
"""Route settings that bound the search's wall time: they decide whether a route is found on
a given machine, not which route a finished search returns, so they stay out of the cache key
(raising a limit to plan the one pair that failed keeps every route already planned)."""


def key_settings(settings: RouteSettings) -> dict[str, Any]:
    """The route settings that enter the cache key: all but :data:`WALL_TIME_SETTINGS`."""
    out = {f.name: getattr(settings, f.name) for f in fields(settings)}
    for name in WALL_TIME_SETTINGS:
        del out[name]
    return out


def route_tasks(
    scenario: Scenario, specs: list[RouteSpec] | None = None
) -> dict[str, dict[str, Any]]:
    """Cache key -> planning task (for :func:`plan_one`) of every route of the scenario.

    ``specs`` (default :func:`required_routes`) are the routes; the legs between holding points
    are known only once the routes are planned (:func:`build_route_table` adds them).

    The key (:func:`planner.route_cache.route_key`) covers the route's world (the layout
    geometry and the other stations' docked footprints), the vehicle with its payload, the start
    and goal poses, the search method, the planner settings except its wall-time limits
    (:func:`key_settings`) and the planner version (a hash of the planner's source).
    """
    from planner.route_cache import route_key

    version = _planner_version()
    hashes: dict[World, str] = {}
    out: dict[str, dict[str, Any]] = {}
    for s in required_routes(scenario) if specs is None else specs:
        task = _route_task(scenario, s)
        world = task["world"]
        if world not in hashes:
            hashes[world] = geometry_hash(world)
        key = route_key(
            world=hashes[world],
            vehicle=task["vehicle"],
            payload_kg=s.payload_kg,
            start=task["start"],
            goal=task["goal"],
            method=task["method"],
            settings=key_settings(task["settings"]),
            version=version,
        )
        out[key] = task
    return out


def geometry_hash(world: World) -> str:
    """SHA-256 of what a route depends on in its world: floor, clearance, obstacle shapes and
    the speed zones' shapes and limits.

    Obstacle names (and the station names in the keep-out obstacles) are labels: renaming one
    changes no route, so they stay out (the shapes are sorted, so their order does not count).
    Numbers are rounded to 9 decimals, as in :meth:`planner.geometry.world.World.content_hash`.
    """
    import hashlib
    import json

    shapes = [{k: v for k, v in o.to_dict().items() if k != "name"} for o in world.obstacles]
    data: dict[str, Any] = {
        "bounds": [round(v, 9) for v in world.bounds],
        "clearance_m": round(world.clearance_m, 9),
        "obstacles": sorted(json.dumps(_round9(d), sort_keys=True) for d in shapes),
    }
    if world.zones:  # shapes and limits; the names are labels
        zones = world.zone_map.shape_dicts()
        data["zones"] = [json.dumps(_round9(d), sort_keys=True) for d in zones]
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _round9(obj: Any) -> Any:
    if isinstance(obj, float):
        return round(obj, 9)
    if isinstance(obj, list):
        return [_round9(v) for v in obj]
    if isinstance(obj, dict):
        return {k: _round9(v) for k, v in obj.items()}
    return obj


def plan_one(task: Mapping[str, Any]) -> dict[str, Any]:
    """Plan one route and return its cache value (trajectory JSON plus time, distance, energy).

    Raises
    ------
    RouteTableError
        When the planner finds no route (nothing is cached then); names the stations.
    """
    from fleet.trajectory_io import trajectory_document
    from planner.errors import PlannerError
    from planner.search.route import plan_route, prepare_goals
    from planner.vehicle.dynamics import traction_energy_j

    vehicle = task["vehicle"]
    spec: RouteSpec = task["route"]
    base, poses = task.get("base_world"), task.get("station_poses")
    if base is not None and poses and task["method"] == "graph":
        # Once per process and layout, outside the route's compute time: the search heuristics
        # to every station (the same routes without it, found sooner).
        prepare_goals(base, vehicle, list(poses))
    started = time.perf_counter()
    try:
        result = plan_route(
            task["world"],
            vehicle,
            task["start"],
            task["goal"],
            method=task["method"],
            settings=task["settings"],
            base_world=task.get("base_world"),
        )
    except PlannerError as exc:
        raise RouteTableError(_unreachable_message(task["scenario_path"], spec, str(exc))) from None
    elapsed = time.perf_counter() - started
    if not result.ok or result.trajectory is None:
        reason = f"planner status {result.status}: {result.message}"
        if result.status == "limit":
            reason += (
                "; raise route_settings.time_limit_s (the routes already planned are kept) or"
                " max_expansions"
            )
        raise RouteTableError(_no_route_message(task["scenario_path"], spec, reason))
    traj = result.trajectory
    doc = trajectory_document(
        traj,
        vehicle,
        start=task["start"],
        goal=task["goal"],
        compute_time_s=elapsed,
        status="ok",
    )
    doc["distance_m"] = float(traj.length())
    doc["energy_j"] = float(traction_energy_j(traj, vehicle))
    return doc


def _plan_dynamic(
    scenario: Scenario,
    specs: list[RouteSpec],
    naive: dict[RouteSpec, float],
    cache_path: Path | str | None,
    workers: int | None,
    progress: Progress | None,
) -> RouteTable:
    import os
    from concurrent.futures import ProcessPoolExecutor

    from planner.route_cache import RouteCache, plan_many

    cache = RouteCache(_cache_file(cache_path))
    tasks = route_tasks(scenario, specs)
    keys = {task["route"]: key for key, task in tasks.items()}
    found = cache.get_many(tasks.keys())
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    misses = len(tasks) - len(found)
    if n_workers > 1 and misses > 2:
        with ProcessPoolExecutor(max_workers=min(n_workers, misses)) as pool:
            result = plan_many(tasks, plan_one, cache, progress, executor=pool)
    else:
        result = plan_many(tasks, plan_one, cache, progress)
    routes: list[Route] = []
    for s in specs:
        value = result.values[keys[s]]
        status = str(value.get("status", "failed"))
        if status != "ok":
            _raise_unreachable(scenario, s, str(value.get("message", status)))
        routes.append(
            Route(
                s,
                float(value["total_time"]),
                float(value["distance_m"]),
                float(value["energy_j"]),
                naive[s],
                status,
                float(value.get("compute_time", math.nan)),
                value,
            )
        )
    return RouteTable(tuple(routes), "dynamic", result.hits, len(result.planned))


def _planner_version() -> str:
    """A hash of the planner's source files: any change to the planner invalidates the cache."""
    import hashlib

    import planner

    digest = hashlib.sha256()
    for source in sorted(Path(planner.__file__).parent.rglob("*.py")):
        digest.update(source.relative_to(Path(planner.__file__).parent).as_posix().encode())
        digest.update(source.read_bytes())
    return digest.hexdigest()[:16]


def _unreachable_message(where: str, failed: RouteSpec, reason: str) -> str:
    a, b = failed.from_station, failed.to_station
    return (
        f"{where}: station {b!r} cannot be reached from station {a!r} "
        f"({failed.payload_kg:g} kg, vehicle type {failed.vehicle_type!r}): {reason}"
    )


def _no_route_message(where: str, failed: RouteSpec, reason: str) -> str:
    a, b = failed.from_station, failed.to_station
    return (
        f"{where}: the planner found no route from station {a!r} to station {b!r} "
        f"({failed.payload_kg:g} kg, vehicle type {failed.vehicle_type!r}): {reason}"
    )


def _raise_unreachable(scenario: Scenario, failed: RouteSpec, reason: str) -> NoReturn:
    """Raise a RouteTableError that names the station at fault."""
    raise RouteTableError(_unreachable_message(str(scenario.path), failed, reason))
