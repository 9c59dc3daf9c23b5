"""A layout from a DXF floor plan and its map file (``docs/import.md``).

The drawing's shapes (:mod:`fleet.layout_import.dxf_read`) become the layout's floor, obstacles
and stations as the map says: closed shapes on an obstacle layer are obstacles of its kind, open
lines on a wall layer are walls of the layer's thickness (their ends joined where closer than
``wall_gaps.join_m``, the wider gaps up to ``report_m`` reported), inserts of a station block and
arrows or points on a station layer are stations. A TEXT on the labels layer inside an obstacle
(or within ``label_radius_m`` of a station) names it; unnamed items are named by kind and handle.
The result is validated as any layout file is, and every error names the drawing's entity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import LineString, Point, Polygon, box

from fleet.errors import InputFileError
from fleet.layout import STATION_KINDS, Layout, parse_layout
from fleet.layout_import.dxf_read import Circle, Drawing, Label, Line, Mark, Ring, Source
from fleet.layout_import.geometry import rounded, rounded_ring, simple_pieces, wall_polygons
from fleet.layout_import.mapping import INSUNITS, UNIT_METRES, ImportMap, StationSource
from planner.vehicle.parameters import Vehicle


@dataclass
class ImportResult:
    """The imported layout: its YAML mapping, the validated layout and what was reported."""

    data: dict[str, Any]
    layout: Layout
    warnings: list[str] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)


def read_dxf(path: Path) -> Any:
    """Open a DXF file; an unreadable one is an :class:`InputFileError`."""
    import ezdxf
    from ezdxf.lldxf.const import DXFError

    try:
        return ezdxf.readfile(path)
    except OSError as exc:
        if exc.strerror:  # the file system's error (missing, not permitted)
            raise InputFileError(path, "", f"cannot read file ({exc.strerror})") from None
        reason = "not a readable DXF file (ezdxf finds no DXF in it)"
        raise InputFileError(path, "", reason) from None
    except (DXFError, UnicodeDecodeError, ValueError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise InputFileError(path, "", f"not a readable DXF file ({first})") from None


def drawing_metres(
    doc: Any, spec: ImportMap, dxf_path: Path, map_path: Path
) -> tuple[float, list[str]]:
    """Metres per drawing unit (the map's ``unit``, else the drawing's $INSUNITS), and a warning
    when the two disagree (a plan in mm read as metres is a thousand times too big)."""
    code = int(doc.header.get("$INSUNITS", 0))
    if spec.unit is not None:
        header = INSUNITS.get(code)
        warnings = []
        if header is not None and header != spec.unit:
            warnings.append(
                f"{dxf_path}: the map's unit {spec.unit} is used, though the drawing's header "
                f"($INSUNITS) says {header}"
            )
        return UNIT_METRES[spec.unit], warnings
    if code in INSUNITS:
        return UNIT_METRES[INSUNITS[code]], []
    raise InputFileError(
        dxf_path,
        "$INSUNITS",
        f"the drawing's unit is not given (header $INSUNITS = {code}, not m, cm, mm, in or ft) "
        f"and the map {map_path} has no 'unit:'; add e.g. 'unit: mm' to the map",
    )


def check_layers(doc: Any, spec: ImportMap, dxf_path: Path, map_path: Path) -> None:
    """Every layer and block the map names must be in the drawing."""
    from fleet.layout_import.dxf_read import layer_names

    present = layer_names(doc)
    wanted: list[tuple[str, str]] = []
    if spec.floor is not None and spec.floor.layer is not None:
        wanted.append(("floor.layer", spec.floor.layer))
    if spec.labels is not None:
        wanted.append(("labels.layer", spec.labels.layer))
    wanted += [(f"obstacles[{i}].layer", o.layer) for i, o in enumerate(spec.obstacles)]
    wanted += [(f"stations[{i}].layer", s.layer) for i, s in enumerate(spec.stations) if s.layer]
    for key, layer in wanted:
        if layer.upper() not in present:
            shown = ", ".join(sorted(present)[:8]) + (", ..." if len(present) > 8 else "")
            raise InputFileError(
                dxf_path,
                f"layer {layer}",
                f"not in the drawing (the map {map_path} names it at "
                f"{key}; the drawing has {shown})",
            )
    blocks = {str(b.name).upper() for b in doc.blocks}
    for i, s in enumerate(spec.stations):
        if s.block is not None and s.block.upper() not in blocks:
            raise InputFileError(
                dxf_path,
                f"block {s.block}",
                f"not in the drawing (the map {map_path} names it at stations[{i}].block)",
            )


def build_layout(
    drawing: Drawing,
    spec: ImportMap,
    dxf_path: Path,
    *,
    name: str,
    vehicle: Vehicle | None = None,
    stations: list[dict[str, Any]] | None = None,
) -> ImportResult:
    """The layout of a read drawing (see the module docstring).

    ``stations`` replaces the drawing's stations (stations read from a LIF file).
    """
    where = str(dxf_path)
    warnings: list[str] = []
    labels = drawing.labels.get(spec.labels.layer.upper(), []) if spec.labels else []
    obstacles: list[tuple[dict[str, Any], str]] = []  # (YAML item, source text)
    for i, entry in enumerate(spec.obstacles):
        shapes = drawing.shapes.get(entry.layer.upper(), [])
        if not shapes:  # the layer exists (checked) but holds nothing an obstacle is made of
            warnings.append(
                f"{where}: layer {entry.layer} (the map's obstacles[{i}]) holds no closed "
                "polyline, circle or line: no obstacles from it"
            )
        for kind, count in sorted(drawing.skipped.get(entry.layer.upper(), {}).items()):
            warnings.append(
                f"{where}: layer {entry.layer}: {count} {kind} not read (obstacles are closed "
                "polylines, circles and, on a wall layer, lines and arcs)"
            )
        rings: list[Ring | Circle] = []
        lines: list[Line] = []
        for shape in shapes:
            if isinstance(shape, Line):
                if entry.kind != "wall":
                    gap = math.dist(shape.points[0], shape.points[-1])
                    raise InputFileError(
                        where,
                        str(shape.source),
                        f"an open {shape.source.dxftype} on a layer of {entry.kind}s: a "
                        f"{entry.kind} must be a closed outline (its ends are {gap:.3g} m apart)",
                    )
                lines.append(shape)
            else:
                rings.append(shape)
        for shape in rings:
            obstacles.append((_obstacle_item(shape, entry.kind, labels, where), str(shape.source)))
        if lines:
            walls, reported = wall_polygons(lines, entry.thickness_m, spec.wall_gaps, where)
            obstacles += walls
            warnings += reported

    floor_poly, bounds = _floor(drawing, spec, where)
    if floor_poly is not None:
        outside = box(*bounds).difference(floor_poly)
        parts = getattr(outside, "geoms", [outside])
        for k, part in enumerate(p for p in parts if p.area > 1e-9):
            for j, piece in enumerate(simple_pieces(part)):
                ring = list(piece.exterior.coords)[:-1]
                outside_item = {
                    "name": f"outside-floor-{k + 1}" + (f"-{j + 1}" if j else ""),
                    "kind": "wall",
                    "polygon": [[rounded(x), rounded(y)] for x, y in ring],
                }
                obstacles.append((outside_item, "the floor outline"))

    station_items: list[tuple[dict[str, Any], str]] = []
    if stations is None:
        for source in spec.stations:
            station_items += _stations(drawing, source, labels, where)
    else:
        station_items = [(s, f"station {s['name']}") for s in stations]
    x0, y0, x1, y1 = bounds
    for station, src in station_items:
        x, y = float(station["pose"][0]), float(station["pose"][1])
        inside = x0 < x < x1 and y0 < y < y1
        if not inside or (floor_poly is not None and not floor_poly.contains(Point(x, y))):
            raise InputFileError(
                where,
                src,
                f"station '{station['name']}' at ({x:g}, {y:g}) m lies outside the floor "
                + (f"[{x0:g}, {y0:g}, {x1:g}, {y1:g}]" if not inside else "outline"),
            )

    data: dict[str, Any] = {"name": name, **spec.layout}
    data["bounds"] = [rounded(v) for v in bounds]
    data["obstacles"] = [item for item, _ in obstacles]
    data["stations"] = [item for item, _ in station_items]
    sources = {"obstacles": [s for _, s in obstacles], "stations": [s for _, s in station_items]}
    layout = validated_layout(data, where, vehicle, sources)
    counts = {"obstacles": len(obstacles), "stations": len(station_items)}
    return ImportResult(data, layout, warnings, counts)


def validated_layout(
    data: dict[str, Any],
    where: str,
    vehicle: Vehicle | None,
    sources: dict[str, list[str]],
    other_keys: str = "layout.",
) -> Layout:
    """``parse_layout`` of the imported mapping; an error names the entity of the item, or the
    key (prefixed by ``other_keys``: from the map's ``layout:`` section) of any other."""
    import re

    try:
        return parse_layout(data, where, vehicle)
    except InputFileError as exc:
        found = [
            sources[group][int(index)]
            for group, index in re.findall(r"(obstacles|stations)\[(\d+)\]", exc.key)
        ]
        if not found:  # a key of the map's layout: section
            raise InputFileError(where, f"{other_keys}{exc.key}", exc.reason) from None
        key = "; ".join(dict.fromkeys(found))
        raise InputFileError(where, key, f"{exc.key}: {exc.reason}") from None


def _label_inside(geom: Any, labels: list[Label]) -> list[Label]:
    return [lab for lab in labels if geom.covers(Point(lab.x, lab.y))]


def _name(kind: str, source: Source, found: list[Label], where: str) -> str:
    texts = sorted({lab.text for lab in found if lab.text})
    if len(texts) > 1:
        raise InputFileError(
            where, str(source), f"labels {', '.join(texts)} all lie inside it; keep one"
        )
    if texts:
        return texts[0]
    return f"{kind}-{source.key}"


def _obstacle_item(
    shape: Ring | Circle, kind: str, labels: list[Label], where: str
) -> dict[str, Any]:
    if isinstance(shape, Circle):
        geom = Point(shape.center).buffer(shape.radius)
        name = _name(kind, shape.source, _label_inside(geom, labels), where)
        circle = {
            "center": [rounded(shape.center[0]), rounded(shape.center[1])],
            "radius": rounded(shape.radius),
        }
        return {"name": name, "kind": kind, "circle": circle}
    if len(shape.points) < 3:
        raise InputFileError(where, str(shape.source), "a closed outline needs at least 3 vertices")
    poly = Polygon(shape.points)
    if not poly.exterior.is_simple:
        raise InputFileError(where, str(shape.source), "the outline crosses itself")
    name = _name(kind, shape.source, _label_inside(poly, labels), where)
    verts = rounded_ring(shape.points)
    return {"name": name, "kind": kind, "polygon": verts}


def _floor(
    drawing: Drawing, spec: ImportMap, where: str
) -> tuple[Polygon | None, tuple[float, float, float, float]]:
    """The floor's outline (None for the drawing's extent) and its bounds."""
    if spec.floor is None:
        raise InputFileError(
            where,
            "floor",
            "the map gives no floor: add floor: {layer: NAME} or floor: {extent: true}",
        )
    if spec.floor.layer is not None:
        shapes = drawing.shapes.get(spec.floor.layer.upper(), [])
        closed = [s for s in shapes if isinstance(s, Ring)]
        if len(closed) != 1:
            opened = [s for s in shapes if isinstance(s, Line)]
            hint = f" ({opened[0].source} is not closed)" if opened and not closed else ""
            raise InputFileError(
                where,
                f"layer {spec.floor.layer}",
                f"the floor layer must hold exactly one closed outline, found {len(closed)}{hint}",
            )
        outline = Polygon(closed[0].points)
        if not outline.is_valid:
            raise InputFileError(where, str(closed[0].source), "the floor outline crosses itself")
        x0, y0, x1, y1 = outline.bounds
        rect = box(x0, y0, x1, y1)
        exact = rect.difference(outline).area <= 1e-9 * rect.area
        return (None if exact else outline), (rounded(x0), rounded(y0), rounded(x1), rounded(y1))
    geoms = []
    for layer in [o.layer.upper() for o in spec.obstacles]:
        for s in drawing.shapes.get(layer, []):
            if isinstance(s, Circle):
                geoms.append(Point(s.center).buffer(s.radius))
            else:
                geoms.append(LineString(s.points) if len(s.points) > 1 else Point(s.points[0]))
    for source in spec.stations:
        if source.block is not None:
            marks = drawing.marks.get(source.block.upper(), [])
        else:
            assert source.layer is not None
            marks = drawing.points.get(source.layer.upper(), [])
            arrows = drawing.shapes.get(source.layer.upper(), [])
            geoms += [Point(s.points[0]) for s in arrows if isinstance(s, Line)]
        geoms += [Point(m.x, m.y) for m in marks]
    if not geoms:
        raise InputFileError(where, "floor.extent", "the mapped layers hold nothing to measure")
    x0, y0, x1, y1 = shapely.GeometryCollection(geoms).bounds
    margin = spec.floor.margin_m
    return None, (
        rounded(x0 - margin),
        rounded(y0 - margin),
        rounded(x1 + margin),
        rounded(y1 + margin),
    )


def _stations(
    drawing: Drawing, source: StationSource, labels: list[Label], where: str
) -> list[tuple[dict[str, Any], str]]:
    marks: list[Mark] = []
    if source.block is not None:
        marks = drawing.marks.get(source.block.upper(), [])
    else:
        assert source.layer is not None
        layer = source.layer.upper()
        marks = list(drawing.points.get(layer, []))
        for shape in drawing.shapes.get(layer, []):
            if not isinstance(shape, Line):
                raise InputFileError(
                    where,
                    str(shape.source),
                    "a station layer holds arrows (open lines from the docked position along "
                    "the heading) or points, not closed shapes",
                )
            (xa, ya), (xb, yb) = shape.points[0], shape.points[-1]
            marks.append(Mark(xa, ya, math.atan2(yb - ya, xb - xa), {}, shape.source))
    items = []
    for mark in marks:
        name = mark.attribs.get(source.name_tag.upper())
        if not name:
            near = [
                lab
                for lab in labels
                if math.hypot(lab.x - mark.x, lab.y - mark.y) <= source.label_radius_m
            ]
            near.sort(key=lambda lab: (math.hypot(lab.x - mark.x, lab.y - mark.y), lab.text))
            name = near[0].text if near else f"{source.kind or 'station'}-{mark.source.key}"
        kind = mark.attribs.get(source.kind_tag.upper()) or source.kind
        if kind is None:
            raise InputFileError(
                where,
                str(mark.source),
                f"station '{name}' has no {source.kind_tag} attribute and the map's "
                "stations entry gives no kind",
            )
        if kind not in STATION_KINDS:
            raise InputFileError(
                where,
                str(mark.source),
                f"station '{name}': unknown kind '{kind}' (kinds: {', '.join(STATION_KINDS)})",
            )
        item: dict[str, Any] = {"name": name, "kind": kind}
        machine = mark.attribs.get(source.machine_tag.upper())
        if machine:
            item["machine"] = machine
        item["pose"] = [rounded(mark.x), rounded(mark.y), rounded(mark.heading)]
        items.append((item, str(mark.source)))
    return items
