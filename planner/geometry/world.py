"""The planner's world: a rectangular floor and named static obstacles (polygons and circles).

The world is pure geometry (no YAML, no stations). Circles are kept exact (centre and radius) so the
collision checks can treat them analytically; :attr:`Obstacle.geometry` gives a shapely shape for
plots and for the roadmap, with the approximation chosen by the caller.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from planner.errors import WorldError
from planner.geometry.shapes import disc, simple_polygon
from planner.geometry.zones import SpeedZone, ZoneMap

Bounds = tuple[float, float, float, float]


@dataclass(frozen=True)
class PolygonObstacle:
    """A simple polygon obstacle.

    Parameters
    ----------
    name : str
        Unique name within the world.
    vertices : tuple of (x, y)
        Vertices in order (m), at least three, not repeated at the end; the ring must be simple.
    """

    name: str
    vertices: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "vertices", simple_polygon(f"obstacle '{self.name}'", self.vertices)
        )

    @property
    def kind(self) -> str:
        return "polygon"

    def geometry(self, grow_m: float = 0.0, quad_segs: int = 8, outer: bool = True) -> BaseGeometry:
        """The polygon, optionally grown by ``grow_m`` (m) with rounded corners.

        With ``outer`` the rounded corners are circumscribed (the result contains the exact grown
        shape); without, inscribed (contained in it).
        """
        poly = Polygon(self.vertices)
        if grow_m <= 0.0:
            return poly
        return poly.buffer(_buffer_radius(grow_m, quad_segs, outer), quad_segs=quad_segs)

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "polygon": [list(v) for v in self.vertices]}


@dataclass(frozen=True)
class CircleObstacle:
    """A circular obstacle (pillar, column).

    Parameters
    ----------
    name : str
        Unique name within the world.
    center : (x, y)
        Centre (m).
    radius : float
        Radius (m), positive.
    """

    name: str
    center: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        center, radius = disc(f"obstacle '{self.name}'", self.center, self.radius)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", radius)

    @property
    def kind(self) -> str:
        return "circle"

    def geometry(self, grow_m: float = 0.0, quad_segs: int = 8, outer: bool = True) -> BaseGeometry:
        """Disc grown by ``grow_m`` (m) as a polygon: circumscribed if ``outer``, else inscribed."""
        radius = self.radius + max(grow_m, 0.0)
        return Point(self.center).buffer(
            _buffer_radius(radius, quad_segs, outer), quad_segs=quad_segs
        )

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "circle": {"center": list(self.center), "radius": self.radius}}


Obstacle = PolygonObstacle | CircleObstacle


def _buffer_radius(radius: float, quad_segs: int, outer: bool) -> float:
    """Radius whose ``quad_segs`` polygon circumscribes (outer) or inscribes the true circle."""
    if not outer:
        return radius
    return radius / math.cos(math.pi / (4 * quad_segs))


@dataclass(frozen=True)
class World:
    """Floor and obstacles in which routes are planned.

    Parameters
    ----------
    bounds : (x_min, y_min, x_max, y_max)
        The floor (m); the whole footprint must stay inside it.
    obstacles : tuple of PolygonObstacle | CircleObstacle
        Static obstacles with unique names.
    clearance_m : float
        Safety clearance (m): the footprint must keep at least this distance to every obstacle and
        to the floor edge.
    zones : tuple of SpeedZone
        Areas with a lower speed limit (:mod:`planner.geometry.zones`), unique names.
    """

    bounds: Bounds
    obstacles: tuple[Obstacle, ...] = ()
    clearance_m: float = 0.1
    zones: tuple[SpeedZone, ...] = ()

    def __post_init__(self) -> None:
        b = tuple(float(v) for v in self.bounds)
        if len(b) != 4 or not all(math.isfinite(v) for v in b):
            raise WorldError("bounds: must be four finite numbers x_min, y_min, x_max, y_max")
        if b[2] <= b[0] or b[3] <= b[1]:
            raise WorldError(f"bounds: x_max > x_min and y_max > y_min required, got {list(b)}")
        object.__setattr__(self, "bounds", b)
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if not math.isfinite(self.clearance_m) or self.clearance_m < 0.0:
            raise WorldError(f"clearance_m: must be a non-negative number, got {self.clearance_m}")
        object.__setattr__(self, "zones", tuple(self.zones))
        self.zone_map  # noqa: B018 (checks the zone names)
        seen: set[str] = set()
        for obs in self.obstacles:
            if obs.name in seen:
                raise WorldError(f"obstacle '{obs.name}': duplicate name")
            seen.add(obs.name)

    # --- geometry views ---------------------------------------------------------------------
    @property
    def floor(self) -> Polygon:
        """The floor rectangle as a shapely polygon."""
        return box(*self.bounds)

    @cached_property
    def zone_map(self) -> ZoneMap:
        """The speed zones with their footprint tests."""
        return ZoneMap(self.zones)

    @cached_property
    def polygons(self) -> tuple[PolygonObstacle, ...]:
        return tuple(o for o in self.obstacles if isinstance(o, PolygonObstacle))

    @cached_property
    def circles(self) -> tuple[CircleObstacle, ...]:
        return tuple(o for o in self.obstacles if isinstance(o, CircleObstacle))

    @cached_property
    def circle_array(self) -> NDArray[np.float64]:
        """Circles as an (n, 3) array of centre x, centre y, radius (m)."""
        if not self.circles:
            return np.zeros((0, 3))
        return np.array([[c.center[0], c.center[1], c.radius] for c in self.circles])

    @cached_property
    def polygon_geometries(self) -> NDArray[np.object_]:
        """Polygon obstacles as a prepared shapely array (same order as :attr:`polygons`)."""
        geoms = np.array([Polygon(p.vertices) for p in self.polygons], dtype=object)
        shapely.prepare(geoms)
        return geoms

    @cached_property
    def polygon_tree(self) -> shapely.STRtree:
        """An STRtree over the polygon obstacles."""
        return shapely.STRtree(self.polygon_geometries)

    def obstacle(self, name: str) -> Obstacle:
        for obs in self.obstacles:
            if obs.name == name:
                return obs
        raise KeyError(name)

    def union(self, grow_m: float = 0.0, quad_segs: int = 8, outer: bool = True) -> BaseGeometry:
        """Union of all obstacles grown by ``grow_m`` (m) (see :meth:`PolygonObstacle.geometry`)."""
        shapes = [_grown(o, grow_m, quad_segs, outer) for o in self.obstacles]
        if not shapes:
            return Polygon()
        return shapely.union_all(shapes)

    def content_hash(self) -> str:
        """Stable SHA-256 of the floor, the obstacles (in name order), the clearance and the
        speed zones (when there are any)."""
        data: dict[str, object] = {
            "bounds": [round(v, 9) for v in self.bounds],
            "clearance_m": round(self.clearance_m, 9),
            "obstacles": sorted(
                json.dumps(_rounded(o.to_dict()), sort_keys=True) for o in self.obstacles
            ),
        }
        if self.zones:
            data["zones"] = sorted(
                json.dumps(_rounded(z.to_dict()), sort_keys=True) for z in self.zones
            )
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _rounded(obj: object) -> object:
    if isinstance(obj, float):
        return round(obj, 9)
    if isinstance(obj, list):
        return [_rounded(v) for v in obj]
    if isinstance(obj, dict):
        return {k: _rounded(v) for k, v in obj.items()}
    return obj


@lru_cache(maxsize=8192)
def _grown(obstacle: Obstacle, grow_m: float, quad_segs: int, outer: bool) -> BaseGeometry:
    """An obstacle's grown geometry (cached: the route worlds of one layout share most of their
    obstacles, and a route builds their union)."""
    return obstacle.geometry(grow_m, quad_segs, outer)
