"""Which footprint rectangles touch which polygon zones, as one compiled loop (numba).

The speed limits along a trajectory test the footprint at every centimetre of travel against
every polygon zone near it (:meth:`planner.geometry.zones.ZoneMap.contacts`). With shapely that
is a rectangle polygon built per pose and an STRtree query: about 11 % of a route's compute in a
cell whose machine docks are zones, most of it building the rectangles (measured). Here the
closed test of a convex quadrilateral against a simple polygon: they touch (boundaries
included, as shapely's ``intersects``) when an edge of one meets an edge of the other, or,
where no edges meet, when one lies inside the other (one vertex tells).

Compiled once per machine (``cache=True`` keeps the machine code beside this file).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True, nogil=True)
def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)  # pragma: no cover - compiled


@njit(cache=True, nogil=True)
def _on_segment(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> bool:
    """Whether p, collinear with a and b, lies within their bounding box."""
    return (  # pragma: no cover - compiled
        min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)
    )


@njit(cache=True, nogil=True)
def _segments_meet(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float
) -> bool:  # pragma: no cover - compiled
    """Whether segments ab and cd share a point (touching included)."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if ((o1 > 0.0 and o2 < 0.0) or (o1 < 0.0 and o2 > 0.0)) and (
        (o3 > 0.0 and o4 < 0.0) or (o3 < 0.0 and o4 > 0.0)
    ):
        return True
    if o1 == 0.0 and _on_segment(ax, ay, bx, by, cx, cy):
        return True
    if o2 == 0.0 and _on_segment(ax, ay, bx, by, dx, dy):
        return True
    if o3 == 0.0 and _on_segment(cx, cy, dx, dy, ax, ay):
        return True
    return o4 == 0.0 and _on_segment(cx, cy, dx, dy, bx, by)


@njit(cache=True, nogil=True)
def _inside_polygon(
    px: float, py: float, verts: NDArray[np.float64], lo: int, hi: int
) -> bool:  # pragma: no cover - compiled
    """Even-odd test of p against the polygon verts[lo:hi] (its boundary is left to the edges)."""
    inside = False
    j = hi - 1
    for i in range(lo, hi):
        xi, yi = verts[i, 0], verts[i, 1]
        xj, yj = verts[j, 0], verts[j, 1]
        if (yi > py) != (yj > py):
            x_cross = xi + (py - yi) * (xj - xi) / (yj - yi)
            if px < x_cross:
                inside = not inside
        j = i
    return inside


@njit(cache=True, nogil=True)
def _inside_quad(px: float, py: float, quad: NDArray[np.float64]) -> bool:  # pragma: no cover
    """Whether p lies in the convex quadrilateral ``quad`` (4, 2), counter-clockwise."""
    for i in range(4):
        j = (i + 1) % 4
        if _orient(quad[i, 0], quad[i, 1], quad[j, 0], quad[j, 1], px, py) < 0.0:
            return False
    return True


@njit(cache=True, nogil=True)
def quads_touch_polygons(
    quads: NDArray[np.float64],
    verts: NDArray[np.float64],
    starts: NDArray[np.intp],
    boxes: NDArray[np.float64],
) -> NDArray[np.bool_]:  # pragma: no cover - compiled
    """Whether each counter-clockwise convex quadrilateral touches each polygon: (n, k).

    ``quads`` (n, 4, 2); the polygons are ``verts[starts[j]:starts[j + 1]]`` (k + 1 starts, no
    closing vertex), with bounding boxes ``boxes`` (k, 4: x_min, y_min, x_max, y_max).
    """
    n, k = quads.shape[0], boxes.shape[0]
    out = np.zeros((n, k), dtype=np.bool_)
    for q in range(n):
        quad = quads[q]
        qx0, qx1 = quad[:, 0].min(), quad[:, 0].max()
        qy0, qy1 = quad[:, 1].min(), quad[:, 1].max()
        for z in range(k):
            if qx1 < boxes[z, 0] or qx0 > boxes[z, 2] or qy1 < boxes[z, 1] or qy0 > boxes[z, 3]:
                continue
            lo, hi = starts[z], starts[z + 1]
            touch = False
            for e in range(4):
                f = (e + 1) % 4
                m = hi - 1
                for i in range(lo, hi):
                    if _segments_meet(
                        quad[e, 0],
                        quad[e, 1],
                        quad[f, 0],
                        quad[f, 1],
                        verts[m, 0],
                        verts[m, 1],
                        verts[i, 0],
                        verts[i, 1],
                    ):
                        touch = True
                        break
                    m = i
                if touch:
                    break
            if not touch:
                touch = _inside_polygon(quad[0, 0], quad[0, 1], verts, lo, hi) or _inside_quad(
                    verts[lo, 0], verts[lo, 1], quad
                )
            out[q, z] = touch
    return out
