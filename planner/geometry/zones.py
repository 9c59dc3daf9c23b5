"""Speed zones: areas of the floor with a lower speed limit (shared walkways, machine docks).

A zone is a simple polygon or a circle with a limit ``max_speed_mps``. The vehicle is *in* a
zone when any part of its footprint rectangle touches or overlaps the zone (the rule a safety
standard asks for: no part of the body may move faster than the limit where people are, so the
front slows down before the body enters and the rear keeps the limit until it has left). Where
zones overlap the lowest limit applies; outside every zone the vehicle's own limits apply.

The tests are exact: circles analytically (distance from the centre to the rectangle), polygons
by the closed rectangle-polygon test of :mod:`planner.geometry.zone_kernel` (shapely's
``intersects``, compiled). The speed
limit along a trajectory therefore depends on the position and the body heading, and it is
re-evaluated wherever a trajectory is checked.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from planner.errors import WorldError
from planner.geometry.shapes import disc, simple_polygon
from planner.geometry.zone_kernel import quads_touch_polygons

if TYPE_CHECKING:  # (the collision module imports the world, which holds the zones)
    from planner.geometry.collision import Footprint


@dataclass(frozen=True)
class SpeedZone:
    """An area of the floor with a speed limit.

    Parameters
    ----------
    name : str
        Unique name within the world (a label: it does not change a route).
    max_speed_mps : float
        The limit inside (m/s), positive and finite.
    vertices : tuple of (x, y)
        A simple polygon (m), at least three vertices; empty for a circle.
    center, radius : (x, y), float
        A circle (m), when ``vertices`` is empty.
    """

    name: str
    max_speed_mps: float
    vertices: tuple[tuple[float, float], ...] = ()
    center: tuple[float, float] | None = None
    radius: float = 0.0

    def __post_init__(self) -> None:
        limit = self.max_speed_mps
        if isinstance(limit, bool) or not isinstance(limit, int | float):
            raise WorldError(f"zone '{self.name}': max_speed_mps must be a number (m/s)")
        if not (math.isfinite(limit) and limit > 0.0):
            raise WorldError(f"zone '{self.name}': max_speed_mps must be positive, got {limit}")
        object.__setattr__(self, "max_speed_mps", float(limit))
        if (len(self.vertices) == 0) == (self.center is None):
            raise WorldError(f"zone '{self.name}': give exactly one of a polygon or a circle")
        if self.center is not None:
            center, radius = disc(f"zone '{self.name}'", self.center, self.radius)
            object.__setattr__(self, "center", center)
            object.__setattr__(self, "radius", radius)
            return
        object.__setattr__(self, "vertices", simple_polygon(f"zone '{self.name}'", self.vertices))

    @property
    def kind(self) -> str:
        return "circle" if self.center is not None else "polygon"

    def geometry(self, quad_segs: int = 16) -> BaseGeometry:
        """The zone as a shapely shape (a circle as a ``quad_segs`` polygon, for plots)."""
        if self.center is not None:
            return Point(self.center).buffer(self.radius, quad_segs=quad_segs)
        return Polygon(self.vertices)

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"name": self.name, "max_speed_mps": self.max_speed_mps}
        if self.center is not None:
            out["circle"] = {"center": list(self.center), "radius": self.radius}
        else:
            out["polygon"] = [list(v) for v in self.vertices]
        return out


@dataclass(frozen=True)
class ZoneMap:
    """The speed zones of a world, with the footprint tests (see the module docstring)."""

    zones: tuple[SpeedZone, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "zones", tuple(self.zones))
        seen: set[str] = set()
        for z in self.zones:
            if z.name in seen:
                raise WorldError(f"zone '{z.name}': duplicate name")
            seen.add(z.name)

    def __bool__(self) -> bool:
        return bool(self.zones)

    @cached_property
    def _polygon_index(self) -> NDArray[np.int_]:
        """Zone indices of the polygon zones."""
        return np.array([i for i, z in enumerate(self.zones) if z.center is None], dtype=int)

    @cached_property
    def _polygon_arrays(self) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """The polygon zones' vertices, concatenated (v, 2), and where each starts (k + 1)."""
        rings = [np.array(self.zones[i].vertices, dtype=float) for i in self._polygon_index]
        starts = np.cumsum([0] + [len(r) for r in rings]).astype(np.intp)
        verts = np.concatenate(rings) if rings else np.zeros((0, 2))
        return verts, starts

    @cached_property
    def _polygon_boxes(self) -> NDArray[np.float64]:
        """Bounding boxes (k, 4: x_min, y_min, x_max, y_max) of the polygon zones (m)."""
        rows = [
            np.r_[np.min(v, axis=0), np.max(v, axis=0)]
            for v in (np.array(self.zones[i].vertices) for i in self._polygon_index)
        ]
        return np.array(rows, dtype=float).reshape(-1, 4)

    @cached_property
    def _circles(self) -> tuple[NDArray[np.int_], NDArray[np.float64]]:
        index = np.array([i for i, z in enumerate(self.zones) if z.center is not None], dtype=int)
        rows = [[*(self.zones[i].center or ()), self.zones[i].radius] for i in index]
        return index, np.array(rows, dtype=float).reshape(-1, 3)

    @cached_property
    def limits(self) -> NDArray[np.float64]:
        """Limit of every zone (m/s), in zone order."""
        return np.array([z.max_speed_mps for z in self.zones], dtype=float)

    def contacts(
        self, footprint: Footprint, poses: NDArray[np.float64], grow_m: float = 0.0
    ) -> tuple[NDArray[np.int_], NDArray[np.int_]]:
        """Pairs (pose index, zone index) where the footprint at a pose touches a zone.

        ``poses`` (n, 3) are CG x, y (m) and body heading (rad); ``grow_m`` grows the footprint
        on every side (m), for a margin.
        """
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        if not self.zones or p.shape[0] == 0:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        fp = replace(
            footprint,
            front_m=footprint.front_m + grow_m,
            rear_m=footprint.rear_m + grow_m,
            half_width_m=footprint.half_width_m + grow_m,
        )
        samples: list[NDArray[np.int_]] = []
        which: list[NDArray[np.int_]] = []
        circle_index, circles = self._circles
        if circle_index.size:
            centers = fp.centers(p[:, 0], p[:, 1], p[:, 2])
            dx = circles[None, :, 0] - centers[:, 0:1]
            dy = circles[None, :, 1] - centers[:, 1:2]
            cs, sn = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
            u = np.abs(dx * cs + dy * sn) - fp.half_length_m
            v = np.abs(-dx * sn + dy * cs) - fp.half_width_m
            gap = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0)) - circles[None, :, 2]
            i, j = np.nonzero(gap <= 0.0)
            samples.append(i)
            which.append(circle_index[j])
        poly_index = self._polygon_index
        if poly_index.size:
            # (the kernel skips a pose and zone whose bounding boxes are apart: the poses of a
            # dense check are mostly far from every zone)
            verts, starts = self._polygon_arrays
            touch = quads_touch_polygons(
                fp.corners(p[:, 0], p[:, 1], p[:, 2]), verts, starts, self._polygon_boxes
            )
            i, j = np.nonzero(touch)
            samples.append(i)
            which.append(poly_index[j])
        if not samples:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        return np.concatenate(samples), np.concatenate(which)

    def caps(
        self, footprint: Footprint, poses: NDArray[np.float64], grow_m: float = 0.0
    ) -> NDArray[np.float64]:
        """The zone speed limit at every pose (n,), m/s: the lowest of the zones the footprint
        touches, ``inf`` where it touches none."""
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        out = np.full(p.shape[0], math.inf)
        i, j = self.contacts(footprint, p, grow_m)
        if i.size:
            np.minimum.at(out, i, self.limits[j])
        return out

    def met(self, footprint: Footprint, poses: NDArray[np.float64]) -> list[str]:
        """Names of the zones the footprint touches along ``poses``, in order of first contact."""
        i, j = self.contacts(footprint, poses)
        if i.size == 0:
            return []
        order = np.lexsort((j, i))
        names: list[str] = []
        for k in j[order]:
            name = self.zones[int(k)].name
            if name not in names:
                names.append(name)
        return names

    def shape_dicts(self) -> list[dict[str, object]]:
        """The zones without their names (what a route depends on), sorted."""
        shapes = [{k: v for k, v in z.to_dict().items() if k != "name"} for z in self.zones]
        return sorted(shapes, key=lambda d: json.dumps(d, sort_keys=True))
