"""Plane geometry of the import: walls from open lines, simple pieces of a polygon with holes,
coordinates rounded as the written layout has them."""

from __future__ import annotations

import math
from typing import Any

import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import linemerge, split

from fleet.errors import InputFileError
from fleet.layout_import.dxf_read import Line, Source
from fleet.layout_import.mapping import WallGaps

#: Coordinates of the written layout are rounded to this many decimals (µm).
DECIMALS = 6


def rounded(v: float) -> float:
    """``v`` rounded to µm; whole numbers as integers, as a layout written by hand has them."""
    out = round(float(v), DECIMALS) + 0.0  # + 0.0: no -0.0 in the file
    return int(out) if out.is_integer() and abs(out) < 1e12 else out


def rounded_ring(
    points: tuple[tuple[float, float], ...] | list[tuple[float, float]],
) -> list[list[float]]:
    out: list[list[float]] = []
    for x, y in points:
        p = [rounded(x), rounded(y)]
        if not out or p != out[-1]:
            out.append(p)
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def wall_polygons(
    lines: list[Line], thickness: float | None, gaps: WallGaps, where: str
) -> tuple[list[tuple[dict[str, Any], str]], list[str]]:
    """Wall polygons of open lines: ends within ``join_m`` snapped together and the lines merged
    (mitred corners), then buffered by half the width; gaps up to ``report_m`` reported."""
    join, report = gaps.join_m, gaps.report_m
    for line in lines:
        if line.width is None and thickness is None:
            raise InputFileError(
                where,
                str(line.source),
                "an open line on a wall layer without a width: give the polyline a constant "
                "width or the map's obstacles[].thickness_m",
            )
    ends = [(i, e) for i in range(len(lines)) for e in (0, -1)]
    coords = [lines[i].points[e] for i, e in ends]
    parent = list(range(len(ends)))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    tree = shapely.STRtree([Point(c) for c in coords])
    pa, pb = tree.query([Point(c) for c in coords], predicate="dwithin", distance=join)
    for a, b in zip(pa.tolist(), pb.tolist(), strict=True):
        if a < b and math.dist(coords[a], coords[b]) <= join:
            parent[find(a)] = find(b)
    groups: dict[int, list[int]] = {}
    for k in range(len(ends)):
        groups.setdefault(find(k), []).append(k)
    snapped = list(coords)
    for members in groups.values():
        cx = sum(coords[k][0] for k in members) / len(members)
        cy = sum(coords[k][1] for k in members) / len(members)
        for k in members:
            snapped[k] = (cx, cy)
    warnings: list[str] = []
    free = [k for members in groups.values() if len(members) == 1 for k in members]
    free_tree = shapely.STRtree([Point(coords[k]) for k in free])
    qa, qb = free_tree.query([Point(coords[k]) for k in free], predicate="dwithin", distance=report)
    for i, j in sorted(zip(qa.tolist(), qb.tolist(), strict=True)):
        a, b = free[i], free[j]
        gap = math.dist(coords[a], coords[b])
        same = ends[a][0] == ends[b][0]  # the two ends of one line: a gap only if it bends round
        if i < j and join < gap <= report and not (same and len(lines[ends[a][0]].points) < 3):
            x, y = coords[a]
            la, lb = lines[ends[a][0]].source, lines[ends[b][0]].source
            warnings.append(
                f"{where}: wall gap of {gap:.3g} m at ({x:.3f}, {y:.3f}) m between {la} and "
                f"{lb} left open (wider than wall_gaps.join_m = {join:g} m)"
            )
    by_width: dict[float, list[tuple[LineString, Source]]] = {}
    for i, line in enumerate(lines):
        pts = list(line.points)
        pts[0], pts[-1] = snapped[2 * i], snapped[2 * i + 1]
        width = line.width if line.width is not None else float(thickness)  # type: ignore[arg-type]
        by_width.setdefault(width, []).append((LineString(pts), line.source))
    items: list[tuple[dict[str, Any], str]] = []
    used: set[str] = set()
    for width, group in sorted(by_width.items()):
        merged = linemerge([g for g, _ in group])
        for part in getattr(merged, "geoms", [merged]):
            # named after the first of its lines (linemerge keeps no record of which)
            source = next(s for g, s in group if g.intersects(part))
            poly = part.buffer(width / 2.0, cap_style="flat", join_style="mitre")
            for j, piece in enumerate(simple_pieces(poly)):
                name = f"wall-{source.key}" + (f"-{j + 1}" if j else "")  # j: a loop cut open
                while name in used:
                    name += "-b"
                used.add(name)
                ring = list(shapely.geometry.polygon.orient(piece).exterior.coords)[:-1]
                items.append(
                    ({"name": name, "kind": "wall", "polygon": rounded_ring(ring)}, str(source))
                )
    return items, warnings


def simple_pieces(poly: Any) -> list[Polygon]:
    """Simple polygons covering ``poly`` (a wall loop around a room has a hole: cut it)."""
    out: list[Polygon] = []
    todo = list(getattr(poly, "geoms", [poly]))
    while todo:
        p = todo.pop(0)
        if p.is_empty or p.area <= 1e-12:
            continue
        if not p.interiors:
            out.append(p)
            continue
        x = p.interiors[0].centroid.x
        _, y0, _, y1 = p.bounds
        pieces = split(p, LineString([(x, y0 - 1.0), (x, y1 + 1.0)]))
        todo = [*pieces.geoms, *todo]
    return sorted(out, key=lambda q: (q.bounds[0], q.bounds[1]))
