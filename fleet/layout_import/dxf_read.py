"""Reading a DXF drawing into plain shapes in metres, each knowing the entity it came from.

Blocks are walked recursively with the composed transform of every insert (nested blocks, rows and
columns of a MINSERT); an entity on layer ``0`` inside a block takes the layer of the insert that
placed it, as CAD programs draw it. Arcs, bulges and the arcs of circles under a non-uniform scale
become chords whose midpoints lie at most the map's ``arc_tolerance_m`` from the curve; splines
and ellipses are flattened by ezdxf to the same distance. Circles under a uniform scale stay
circles. Nothing here decides what a shape is: :mod:`fleet.layout_import.dxf` does.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import ezdxf
from ezdxf import path as ezpath
from ezdxf.entities import DXFGraphic, Insert
from ezdxf.math import Matrix44, Vec3, bulge_to_arc

Point = tuple[float, float]


@dataclass(frozen=True)
class Source:
    """Where a shape came from: the entity and the inserts (outermost first) that placed it."""

    dxftype: str
    handle: str
    layer: str
    inserts: tuple[tuple[str, str], ...] = ()  # (block name, INSERT handle)

    @property
    def key(self) -> str:
        """The handles of the inserts and of the entity: unique in the drawing, even for the
        entities of a block inserted many times."""
        return "-".join([*(handle for _, handle in self.inserts), self.handle])

    def __str__(self) -> str:
        text = f"{self.dxftype} {self.handle} on layer {self.layer}"
        if self.inserts:
            chain = " > ".join(f"{name} (INSERT {handle})" for name, handle in self.inserts)
            text += f" in block {chain}"
        return text


@dataclass(frozen=True)
class Ring:
    """A closed outline (m), vertices in drawing order, not repeated at the end."""

    points: tuple[Point, ...]
    source: Source


@dataclass(frozen=True)
class Circle:
    center: Point
    radius: float
    source: Source


@dataclass(frozen=True)
class Line:
    """An open line (m): a LINE, ARC or open polyline; ``width`` its constant width (m) or None."""

    points: tuple[Point, ...]
    width: float | None
    source: Source


@dataclass(frozen=True)
class Mark:
    """A station candidate: an insert of a station block, or a point (heading from its angle)."""

    x: float
    y: float
    heading: float
    attribs: dict[str, str]
    source: Source


@dataclass(frozen=True)
class Label:
    text: str
    x: float
    y: float
    source: Source


@dataclass
class Drawing:
    """Every shape of the drawing, by effective layer (upper case); marks by station block."""

    shapes: dict[str, list[Ring | Circle | Line]] = field(default_factory=dict)
    points: dict[str, list[Mark]] = field(default_factory=dict)
    labels: dict[str, list[Label]] = field(default_factory=dict)
    marks: dict[str, list[Mark]] = field(default_factory=dict)
    #: Entities of types with no meaning here (HATCH, DIMENSION, ...): layer -> type -> count.
    skipped: dict[str, dict[str, int]] = field(default_factory=dict)


def _scale(m: Matrix44) -> tuple[float, bool]:
    """The transform's length scale in the plane and whether it is the same in every direction."""
    ux = Vec3(m.transform_direction((1, 0, 0)))
    uy = Vec3(m.transform_direction((0, 1, 0)))
    sx, sy = ux.magnitude, uy.magnitude
    uniform = math.isclose(sx, sy, rel_tol=1e-9) and abs(ux.dot(uy)) <= 1e-9 * sx * sy
    return max(sx, sy), uniform


def arc_points(
    center: Point, radius: float, start: float, sweep: float, tolerance: float
) -> list[Point]:
    """Points of an arc from angle ``start`` over ``sweep`` (rad, signed), chords within
    ``tolerance`` of the arc (same unit as ``radius``); both ends included."""
    if radius <= tolerance:
        n = 1
    else:
        step = 2.0 * math.acos(1.0 - tolerance / radius)  # the chord whose sagitta is tolerance
        n = max(1, math.ceil(abs(sweep) / step - 1e-12))
    cx, cy = center
    return [
        (
            cx + radius * math.cos(start + sweep * k / n),
            cy + radius * math.sin(start + sweep * k / n),
        )
        for k in range(n + 1)
    ]


def bulge_points(
    vertices: list[tuple[float, float, float]], closed: bool, tolerance: float
) -> list[Point]:
    """The outline of a polyline of (x, y, bulge) vertices, arcs replaced by chords."""
    out: list[Point] = []
    count = len(vertices) if closed else len(vertices) - 1
    for i in range(count):
        x0, y0, bulge = vertices[i]
        x1, y1, _ = vertices[(i + 1) % len(vertices)]
        out.append((x0, y0))
        if bulge and (x0, y0) != (x1, y1):
            center, _, _, radius = bulge_to_arc((x0, y0), (x1, y1), bulge)
            start = math.atan2(y0 - center[1], x0 - center[0])
            sweep = 4.0 * math.atan(bulge)  # signed: positive is counter-clockwise
            out.extend(arc_points((center[0], center[1]), radius, start, sweep, tolerance)[1:-1])
    if not closed and vertices:
        out.append((vertices[-1][0], vertices[-1][1]))
    return out


class _Reader:
    def __init__(self, doc: ezdxf.document.Drawing, metres: float, tolerance_m: float) -> None:
        self.doc = doc
        self.tolerance_m = tolerance_m
        self.base = Matrix44.scale(metres, metres, 1.0)
        self.station_blocks: set[str] = set()
        self.out = Drawing()

    def walk(self, station_blocks: set[str]) -> Drawing:
        self.station_blocks = station_blocks
        for entity in self.doc.modelspace():
            self._visit(entity, self.base, None, ())
        return self.out

    def _visit(
        self,
        e: DXFGraphic,
        m: Matrix44,
        parent_layer: str | None,
        inserts: tuple[tuple[str, str], ...],
    ) -> None:
        layer = str(e.dxf.get("layer", "0")).upper()
        if parent_layer is not None and layer == "0":
            layer = parent_layer
        kind = e.dxftype()
        source = Source(kind, str(e.dxf.get("handle", "?")), layer, inserts)
        if isinstance(e, Insert):
            if e.mcount > 1:  # a MINSERT: its copies have no handles of their own
                for k, one in enumerate(e.multi_insert()):
                    self._insert(one, m, layer, inserts, f"{source.handle}.{k + 1}")
            else:
                self._insert(e, m, layer, inserts, source.handle)
            return
        tolerance = self.tolerance_m / _scale(m)[0]  # in the entity's own units
        if kind == "CIRCLE":
            self._circle(e, m, source)
        elif kind in ("LWPOLYLINE", "POLYLINE", "LINE", "ARC", "SPLINE", "ELLIPSE"):
            self._curve(e, m, source, tolerance)
        elif kind == "POINT":
            p = m.transform(e.ocs().to_wcs(e.dxf.location))
            heading = self._direction(m, math.radians(float(e.dxf.get("angle", 0.0))))
            self.out.points.setdefault(layer, []).append(Mark(p.x, p.y, heading, {}, source))
        elif kind in ("TEXT", "MTEXT"):
            text = e.plain_text() if kind == "MTEXT" else e.dxf.text  # type: ignore[attr-defined]
            at = e.dxf.insert if kind == "MTEXT" else e.ocs().to_wcs(_text_anchor(e))
            p = m.transform(at)
            label = Label(" ".join(str(text).split()), p.x, p.y, source)
            self.out.labels.setdefault(layer, []).append(label)
        else:
            counts = self.out.skipped.setdefault(layer, {})
            counts[kind] = counts.get(kind, 0) + 1

    def _insert(
        self, e: Insert, m: Matrix44, layer: str, inserts: tuple[tuple[str, str], ...], handle: str
    ) -> None:
        name = str(e.dxf.name)
        total = e.matrix44() @ m
        chain = (*inserts, (name, handle))
        if name.upper() in self.station_blocks:
            p = total.transform(_block_base(e))  # the base point lands on the insert point
            heading = self._direction(total, 0.0)
            attribs = {a.dxf.tag.upper(): str(a.dxf.text) for a in e.attribs}
            source = Source("INSERT", chain[-1][1], layer, chain[:-1])
            self.out.marks.setdefault(name.upper(), []).append(
                Mark(p.x, p.y, heading, attribs, source)
            )
            return
        block = e.block()
        if block is None:
            return
        for child in block:
            self._visit(child, total, layer, chain)

    @staticmethod
    def _direction(m: Matrix44, angle: float) -> float:
        d = m.transform_direction((math.cos(angle), math.sin(angle), 0.0))
        return math.atan2(d.y, d.x)

    def _circle(self, e: DXFGraphic, m: Matrix44, source: Source) -> None:
        scale, uniform = _scale(m)
        if uniform:
            c = m.transform(e.ocs().to_wcs(e.dxf.center))
            circle = Circle((c.x, c.y), float(e.dxf.radius) * scale, source)
            self.out.shapes.setdefault(source.layer, []).append(circle)
            return
        self._curve(e, m, source, self.tolerance_m / scale)

    def _curve(self, e: DXFGraphic, m: Matrix44, source: Source, tolerance: float) -> None:
        kind = e.dxftype()
        width: float | None = None
        if kind == "LWPOLYLINE":
            verts = [(float(x), float(y), float(b)) for x, y, b in e.get_points("xyb")]  # type: ignore[attr-defined]
            closed = bool(e.closed)  # type: ignore[attr-defined]
            if closed and len(verts) > 1 and verts[0][:2] == verts[-1][:2]:
                verts = verts[:-1]
            ocs = e.ocs()
            z = float(e.dxf.get("elevation", 0.0))
            local = bulge_points(verts, closed, tolerance)
            wcs = [m.transform(ocs.to_wcs((x, y, z))) for x, y in local]
            const = float(e.dxf.get("const_width", 0.0))
            width = const * _scale(m)[0] if const > 0 else None
        elif kind == "LINE":
            closed = False
            wcs = [m.transform(e.dxf.start), m.transform(e.dxf.end)]
        elif kind == "ARC":
            closed = False
            start = math.radians(float(e.dxf.start_angle))
            sweep = (math.radians(float(e.dxf.end_angle)) - start) % (2.0 * math.pi) or 2 * math.pi
            c = e.dxf.center
            local = arc_points((c.x, c.y), float(e.dxf.radius), start, sweep, tolerance)
            ocs = e.ocs()
            wcs = [m.transform(ocs.to_wcs((x, y, c.z))) for x, y in local]
        else:  # POLYLINE (2D, with bulges), SPLINE, ELLIPSE, a circle scaled unevenly
            p = ezpath.make_path(e)
            closed = bool(e.is_closed) if kind == "POLYLINE" else p.is_closed  # type: ignore[attr-defined]
            wcs = [m.transform(v) for v in p.flattening(tolerance)]
            if kind == "CIRCLE":
                closed = True
        pts = _dedupe([(float(v.x), float(v.y)) for v in wcs])
        if closed and len(pts) > 1 and pts[0] == pts[-1]:
            pts = pts[:-1]
        if not closed and len(pts) > 2 and pts[0] == pts[-1]:
            closed, pts = True, pts[:-1]  # drawn back to its start: a closed outline
        shape: Ring | Line = Ring(tuple(pts), source) if closed else Line(tuple(pts), width, source)
        self.out.shapes.setdefault(source.layer, []).append(shape)


def _text_anchor(e: DXFGraphic) -> Vec3:
    """Where a TEXT is anchored: its alignment point unless it is left-aligned on the baseline."""
    aligned = e.dxf.get("halign", 0) or e.dxf.get("valign", 0)
    return Vec3(e.dxf.align_point if aligned and e.dxf.hasattr("align_point") else e.dxf.insert)


def _block_base(e: Insert) -> Vec3:
    """The block's base point in its own coordinates (the insert point maps it)."""
    block = e.block()
    return Vec3(block.block.dxf.base_point) if block is not None and block.block else Vec3()


def _dedupe(points: list[Point]) -> list[Point]:
    out: list[Point] = []
    for p in points:
        if not out or math.dist(out[-1], p) > 1e-12:
            out.append(p)
    return out


def read_drawing(
    doc: ezdxf.document.Drawing, metres: float, tolerance_m: float, station_blocks: set[str]
) -> Drawing:
    """Every shape of the modelspace in metres (see the module docstring).

    Parameters
    ----------
    doc : ezdxf Drawing
    metres : float
        Metres per drawing unit.
    tolerance_m : float
        Largest distance between a curve and the chords that replace it (m).
    station_blocks : set of str
        Names (upper case) of blocks whose inserts are stations, not walked into.
    """
    return _Reader(doc, metres, tolerance_m).walk({b.upper() for b in station_blocks})


def layer_names(doc: ezdxf.document.Drawing) -> set[str]:
    """The layers of the layer table and of every entity (upper case)."""
    names = {str(layer.dxf.name).upper() for layer in doc.layers}
    for e in _all_entities(doc):
        names.add(str(e.dxf.get("layer", "0")).upper())
    return names


def _all_entities(doc: ezdxf.document.Drawing) -> Iterator[DXFGraphic]:
    yield from doc.modelspace()
    for block in doc.blocks:
        yield from block
