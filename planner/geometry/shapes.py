"""Validation of the shapes of obstacles and zones: simple polygons and discs."""

from __future__ import annotations

import math
from collections.abc import Sequence

from shapely.geometry import Polygon

from planner.errors import WorldError


def simple_polygon(
    what: str, vertices: Sequence[Sequence[float]]
) -> tuple[tuple[float, float], ...]:
    """``vertices`` as floats without a repeated closing vertex, or a :class:`WorldError`
    naming ``what`` (fewer than 3 vertices, not finite, self-intersecting, zero area)."""
    verts = tuple((float(x), float(y)) for x, y in vertices)
    if len(verts) >= 2 and verts[0] == verts[-1]:
        verts = verts[:-1]
    if len(verts) < 3:
        raise WorldError(f"{what}: a polygon needs at least 3 vertices")
    if not all(math.isfinite(c) for v in verts for c in v):
        raise WorldError(f"{what}: vertices must be finite numbers")
    poly = Polygon(verts)
    if not poly.exterior.is_simple:
        raise WorldError(f"{what}: the polygon intersects itself")
    if poly.area <= 0.0:
        raise WorldError(f"{what}: the polygon has zero area")
    return verts


def disc(what: str, center: Sequence[float], radius: float) -> tuple[tuple[float, float], float]:
    """(centre, radius) as floats, or a :class:`WorldError` naming ``what`` (not finite, or
    a radius that is not positive)."""
    cx, cy = (float(c) for c in center)
    r = float(radius)
    if not all(math.isfinite(v) for v in (cx, cy, r)):
        raise WorldError(f"{what}: centre and radius must be finite numbers")
    if r <= 0.0:
        raise WorldError(f"{what}: radius must be positive")
    return (cx, cy), r
