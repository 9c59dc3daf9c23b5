"""Plant layouts: the layout YAML of ARCHITECTURE.md, loaded, validated and turned into a world.

A layout file holds the floor ``bounds``, named ``obstacles`` (a ``polygon`` or a ``circle``
each), named speed ``zones`` (a ``polygon`` or a ``circle`` and a ``max_speed_mps`` each; see
:mod:`planner.geometry.zones`) and named ``stations`` (a docked ``pose`` and a ``kind``).
Every mistake is an :class:`InputFileError` naming the file and the item: unknown keys, wrong
types, a self-intersecting polygon, duplicate names, a zone limit below 0.3 m/s, a station whose
docked footprint hits an obstacle or leaves the floor, two stations whose docked footprints come
closer than the clearance (plus the keep-out margin) so that an AGV docked at one blocks the
other.

Routes keep clear of other stations (``station_keep_out``, on by default): a trip from station A
to station B is planned in :meth:`Layout.route_world`, the layout's obstacles plus the docked
footprint of every other station (the vehicle rectangle at the station pose, grown by
``margin_m`` on every side; the planner adds the clearance), so an AGV standing at any station
is never in the way of a trip that neither starts nor ends there::

    station_keep_out: {enabled: true, margin_m: 0.05}   # the default; enabled: false plans
                                                        # among the static obstacles only
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import shapely
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from shapely.geometry import Polygon

from fleet.errors import InputFileError
from fleet.limits import error_reason
from fleet.vehicles import read_yaml
from planner.errors import WorldError
from planner.geometry.collision import Footprint, pose_obstacles
from planner.geometry.world import Bounds, CircleObstacle, Obstacle, PolygonObstacle, World
from planner.geometry.zones import SpeedZone
from planner.vehicle.parameters import Vehicle

StationKind = Literal[
    "machine-input",  # an AGV drops a part at a machine
    "machine-output",  # an AGV picks a finished part up at a machine
    "load",  # parts enter the cell here (raw material)
    "unload",  # parts leave the cell here (finished goods)
    "load-unload",  # one station that does both
    "buffer",  # intermediate storage between machines
    "storage",  # rack location of a warehouse
    "parking",  # where idle AGVs wait
    "charging",  # a charger
    "waypoint",  # a named pose with no process (site examples, tests)
    "holding",  # a holding point on the way: AGVs stop here for traffic (never kept out)
]
STATION_KINDS: tuple[str, ...] = get_args(StationKind)
ObstacleKind = Literal["machine", "pillar", "wall", "rack", "building", "fixture", "obstacle"]

Pose = tuple[float, float, float]
#: Obstacles of :meth:`Layout.route_world` that keep routes off a station are named like this.
KEEP_OUT_PREFIX = "station:"


@dataclass(frozen=True)
class Station:
    """A named docking pose.

    Attributes
    ----------
    name : str
    pose : (x, y, theta)
        CG position (m) and heading when docked (rad).
    kind : str
        One of :data:`STATION_KINDS`.
    machine : str | None
        The obstacle (machine) this station serves, if any.
    """

    name: str
    pose: Pose
    kind: str
    machine: str | None = None


def _docked(
    pose: Pose, front_m: float, rear_m: float, half_width_m: float, grow_m: float
) -> Polygon:
    grown = Footprint(front_m + grow_m, rear_m + grow_m, half_width_m + grow_m)
    return grown.polygon(*pose)


@lru_cache(maxsize=4096)
def _keep_out(name: str, pose: Pose, dims: tuple[float, float, float, float]) -> PolygonObstacle:
    """The keep-out obstacle of a station (cached: every route world of a layout repeats it)."""
    poly = _docked(pose, *dims)
    verts = tuple((float(x), float(y)) for x, y in list(poly.exterior.coords)[:-1])
    return PolygonObstacle(KEEP_OUT_PREFIX + name, verts)


@dataclass(frozen=True)
class Layout:
    """A validated plant layout (see the module docstring)."""

    name: str
    bounds: Bounds
    obstacles: tuple[Obstacle, ...]
    stations: dict[str, Station]
    clearance_m: float
    obstacle_kinds: dict[str, str]
    path: str = ""
    keep_out: bool = True
    keep_out_margin_m: float = 0.05
    zones: tuple[SpeedZone, ...] = ()

    def world(self) -> World:
        """The planner's world: floor, obstacles, the safety clearance and the speed zones."""
        return World(self.bounds, self.obstacles, self.clearance_m, self.zones)

    def docked_footprint(self, station: str, vehicle: Vehicle, grow_m: float = 0.0) -> Polygon:
        """The rectangle of ``vehicle`` docked at ``station``, grown by ``grow_m`` (m) per side."""
        fp = Footprint.of(vehicle)
        return _docked(self.stations[station].pose, fp.front_m, fp.rear_m, fp.half_width_m, grow_m)

    def keep_out_obstacles(
        self, vehicle: Vehicle, *, exclude: tuple[str, ...] = ()
    ) -> tuple[PolygonObstacle, ...]:
        """Docked footprints (grown by the margin) of every station not in ``exclude``.

        Each is named ``station:<name>``; empty when the layout switches the keep-out off. Holding
        points (kind ``holding``) are never kept out: they lie on the ways routes take, and an
        AGV stands at one only while its traffic manager holds that place for it.
        """
        if not self.keep_out:
            return ()
        fp = Footprint.of(vehicle)
        dims = (fp.front_m, fp.rear_m, fp.half_width_m, self.keep_out_margin_m)
        return tuple(
            _keep_out(name, station.pose, dims)
            for name, station in self.stations.items()
            if name not in exclude and station.kind != "holding"
        )

    def route_world(
        self, from_station: str | None, to_station: str | None, vehicle: Vehicle
    ) -> World:
        """The world of a trip between two stations: obstacles plus every other station.

        Parameters
        ----------
        from_station, to_station : str or None
            The stations the trip leaves and reaches. A route from or to a free pose (None)
            is planned in :meth:`world` (a pose is not known to keep clear of the stations).
        vehicle : Vehicle
            Its rectangle is the docked footprint kept out (payload irrelevant).

        Returns
        -------
        World
            With a ``station:<name>`` polygon obstacle per other station; :meth:`world` when the
            layout's ``station_keep_out`` is off. The same world both ways (A to B, B to A).
        """
        if from_station is None or to_station is None or not self.keep_out:
            return self.world()
        for name in (from_station, to_station):
            if name not in self.stations:
                raise KeyError(name)
        extra = self.keep_out_obstacles(vehicle, exclude=(from_station, to_station))
        return World(self.bounds, (*self.obstacles, *extra), self.clearance_m, self.zones)

    def content_hash(self) -> str:
        """Stable SHA-256 of the geometry (floor, obstacles, clearance), the station poses and
        the keep-out setting."""
        stations = sorted([s.name, [round(v, 9) for v in s.pose]] for s in self.stations.values())
        data: dict[str, Any] = {"world": self.world().content_hash(), "stations": stations}
        if self.keep_out:
            data["keep_out_margin_m"] = round(self.keep_out_margin_m, 9)
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()

    def without_zones(self) -> Layout:
        """The layout with no speed zones (another route cache key where it had some)."""
        return replace(self, zones=())

    def stations_of_kind(self, *kinds: str) -> list[Station]:
        return [s for s in self.stations.values() if s.kind in kinds]

    def check_stations(self, vehicle: Vehicle) -> None:
        """Raise :class:`InputFileError` if a docked footprint of ``vehicle`` is not free.

        Free means: clear of the obstacles and the floor edge by the clearance, and clear of
        every other station's docked footprint by the clearance plus the keep-out margin (an AGV
        docked at one station would otherwise block the other, and no route could leave it).
        """
        world = self.world()
        names = list(self.stations)
        for i, st in enumerate(self.stations.values()):
            hits = pose_obstacles(world, vehicle, st.pose)
            if hits:
                raise InputFileError(
                    self.path,
                    f"stations[{i}] ({st.name})",
                    f"the docked footprint of vehicle '{vehicle.name}' "
                    + ("leaves the floor" if hits[0] == "floor edge" else f"hits '{hits[0]}'")
                    + f" (clearance {self.clearance_m} m)",
                )
        margin = self.keep_out_margin_m if self.keep_out else 0.0
        need = self.clearance_m + margin
        polys = [self.docked_footprint(n, vehicle) for n in names]
        tree = shapely.STRtree(polys)
        near_a, near_b = tree.query(polys, predicate="dwithin", distance=need)
        for i, j in sorted(zip(near_a.tolist(), near_b.tolist(), strict=True)):
            if i >= j:
                continue
            gap = float(polys[i].distance(polys[j]))
            if gap < need:
                what = "overlap" if gap == 0.0 else f"are {gap:.2f} m apart"
                raise InputFileError(
                    self.path,
                    f"stations[{i}] ({names[i]}) and stations[{j}] ({names[j]})",
                    f"the docked footprints of vehicle '{vehicle.name}' at stations "
                    f"'{names[i]}' and '{names[j]}' {what}; they must keep {need:g} m "
                    f"(clearance {self.clearance_m:g} m"
                    + (f" + keep-out margin {margin:g} m)" if margin else ")")
                    + ", or an AGV docked at one blocks the other",
                )

    def resolve(
        self, spec: str, *, heading_optional: bool = False
    ) -> tuple[float, float, float | None]:
        """A pose from ``STATION`` or ``X,Y,THETA`` (``X,Y`` too when ``heading_optional``)."""
        if spec in self.stations:
            return self.stations[spec].pose
        return parse_pose(
            spec, heading_optional=heading_optional, stations=self.stations, source=self.path
        )


def parse_pose(
    spec: str,
    *,
    heading_optional: bool = False,
    stations: dict[str, Station] | None = None,
    source: str = "",
) -> tuple[float, float, float | None]:
    """Parse ``X,Y,THETA`` (or ``X,Y`` when ``heading_optional``); errors name the text.

    ``source`` is the layout file whose stations were looked up (named in the error).
    """
    where = source or "pose"
    parts = [p.strip() for p in spec.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        known = f" (stations: {', '.join(sorted(stations))})" if stations else ""
        raise InputFileError(where, spec, f"not a station name nor X,Y,THETA{known}") from None
    if len(values) == 3 and all(math.isfinite(v) for v in values):
        return values[0], values[1], values[2]
    if heading_optional and len(values) == 2 and all(math.isfinite(v) for v in values):
        return values[0], values[1], None
    expected = "expected X,Y,THETA" + (" or X,Y" if heading_optional else "")
    raise InputFileError(where, spec, expected)


# --- the file schema (pydantic) ----------------------------------------------------------------
class _Strict(BaseModel):
    # strict numbers (no bool or string), all finite; the lists of YAML may fill tuples
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


_Point = Annotated[tuple[float, float], Field(strict=False)]


class _CircleSpec(_Strict):
    center: _Point
    radius: float = Field(gt=0)


class _ObstacleSpec(_Strict):
    name: str = Field(min_length=1)
    kind: ObstacleKind = "obstacle"
    polygon: list[_Point] | None = None
    circle: _CircleSpec | None = None

    @model_validator(mode="after")
    def _one_shape(self) -> _ObstacleSpec:
        if (self.polygon is None) == (self.circle is None):
            raise ValueError("give exactly one of 'polygon' or 'circle'")
        return self


#: The lowest zone limit (m/s): a route keeps above the planner's creep speed (0.2 m/s)
#: between its ends, with a margin for its spline.
MIN_ZONE_SPEED_MPS = 0.3


class _ZoneSpec(_Strict):
    name: str = Field(min_length=1)
    max_speed_mps: float = Field(gt=0)
    description: str = ""
    polygon: list[_Point] | None = None
    circle: _CircleSpec | None = None

    @model_validator(mode="after")
    def _one_shape(self) -> _ZoneSpec:
        if (self.polygon is None) == (self.circle is None):
            raise ValueError("give exactly one of 'polygon' or 'circle'")
        return self


class _StationSpec(_Strict):
    name: str = Field(min_length=1)
    pose: tuple[float, float, float] = Field(strict=False)
    kind: StationKind
    machine: str | None = None


class _KeepOutSpec(_Strict):
    enabled: bool = True
    margin_m: float = Field(default=0.05, ge=0, le=1.0)


class _LayoutSpec(_Strict):
    name: str = Field(min_length=1)
    description: str = ""
    bounds: tuple[float, float, float, float] = Field(strict=False)
    clearance_m: float = Field(default=0.1, ge=0, le=10.0)
    station_keep_out: _KeepOutSpec = _KeepOutSpec()
    obstacles: list[_ObstacleSpec] = []
    zones: list[_ZoneSpec] = []
    stations: list[_StationSpec] = []


def _loc(loc: tuple[Any, ...], data: Any) -> str:
    """``stations[3] (M1-in).pose`` from a pydantic error location."""
    out = ""
    node = data
    for part in loc:
        if isinstance(part, int):
            item = node[part] if isinstance(node, list) and 0 <= part < len(node) else None
            name = item.get("name") if isinstance(item, dict) else None
            out += f"[{part}]" + (f" ({name})" if name else "")
            node = item
        else:
            out += ("." if out else "") + str(part)
            node = node.get(part) if isinstance(node, dict) else None
    return out


def parse_layout(
    data: Any,
    path: str | Path = "<layout>",
    vehicle: Vehicle | None = None,
    *,
    check_stations: bool = True,
) -> Layout:
    """Validate a parsed layout mapping; see :func:`load_layout`."""
    path = str(path)
    if not isinstance(data, dict):
        raise InputFileError(path, "", "a layout file must hold a mapping (name, bounds, ...)")
    try:
        spec = _LayoutSpec.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise InputFileError(path, _loc(tuple(err["loc"]), data), error_reason(err)) from None

    obstacles: list[Obstacle] = []
    kinds: dict[str, str] = {}
    for i, o in enumerate(spec.obstacles):
        key = f"obstacles[{i}] ({o.name})"
        if o.name in kinds:
            raise InputFileError(path, key, f"duplicate obstacle name '{o.name}'")
        if o.name.startswith(KEEP_OUT_PREFIX):
            raise InputFileError(
                path, key, f"obstacle names starting with '{KEEP_OUT_PREFIX}' are reserved"
            )
        try:
            if o.polygon is not None:
                obstacles.append(PolygonObstacle(o.name, tuple(o.polygon)))
            else:
                assert o.circle is not None
                obstacles.append(CircleObstacle(o.name, o.circle.center, o.circle.radius))
        except WorldError as exc:
            raise InputFileError(path, key, str(exc)) from None
        kinds[o.name] = o.kind
    zones = _zones(spec, path)
    try:
        World(spec.bounds, tuple(obstacles), spec.clearance_m)
    except WorldError as exc:
        raise InputFileError(path, "bounds", str(exc)) from None

    stations: dict[str, Station] = {}
    for i, s in enumerate(spec.stations):
        key = f"stations[{i}] ({s.name})"
        if s.name in stations:
            raise InputFileError(path, key, f"duplicate station name '{s.name}'")
        if s.machine is not None and s.machine not in kinds:
            raise InputFileError(path, key + ".machine", f"no obstacle named '{s.machine}'")
        stations[s.name] = Station(s.name, s.pose, s.kind, s.machine)

    layout = Layout(
        name=spec.name,
        bounds=spec.bounds,
        obstacles=tuple(obstacles),
        stations=stations,
        clearance_m=spec.clearance_m,
        obstacle_kinds=kinds,
        path=path,
        keep_out=spec.station_keep_out.enabled,
        keep_out_margin_m=spec.station_keep_out.margin_m,
        zones=zones,
    )
    if check_stations:
        layout.check_stations(vehicle if vehicle is not None else Vehicle())
    return layout


def _zones(spec: _LayoutSpec, path: str) -> tuple[SpeedZone, ...]:
    """The speed zones of a layout, each checked (an error names the zone)."""
    out: list[SpeedZone] = []
    names: set[str] = set()
    for i, z in enumerate(spec.zones):
        key = f"zones[{i}] ({z.name})"
        if z.name in names:
            raise InputFileError(path, key, f"duplicate zone name '{z.name}'")
        names.add(z.name)
        if z.max_speed_mps < MIN_ZONE_SPEED_MPS:
            raise InputFileError(
                path,
                key + ".max_speed_mps",
                f"{z.max_speed_mps:g} m/s is below {MIN_ZONE_SPEED_MPS:g} m/s: routes keep above "
                "the planner's creep speed (0.2 m/s) between their ends",
            )
        try:
            if z.polygon is not None:
                out.append(SpeedZone(z.name, z.max_speed_mps, vertices=tuple(z.polygon)))
            else:
                assert z.circle is not None
                out.append(
                    SpeedZone(
                        z.name, z.max_speed_mps, center=z.circle.center, radius=z.circle.radius
                    )
                )
        except WorldError as exc:
            raise InputFileError(path, key, str(exc)) from None
    return tuple(out)


def load_layout(
    path: str | Path, vehicle: Vehicle | None = None, *, check_stations: bool = True
) -> Layout:
    """Load and validate a layout YAML file.

    Parameters
    ----------
    path : str or Path
        The layout file.
    vehicle : Vehicle, optional
        Vehicle whose docked footprint every station must fit (default: the RBK robot).
    check_stations : bool
        Check the docked footprints (:meth:`Layout.check_stations`); off only to show a layout
        whose stations are not all free (``fleet layout show``).

    Raises
    ------
    InputFileError
        Naming the file, the item and the reason.
    """
    return parse_layout(read_yaml(Path(path)), path, vehicle, check_stations=check_stations)
