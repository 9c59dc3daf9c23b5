"""A DXF floor plan in centimetres with every construct the import handles, built with ezdxf.

The floor is 40 m x 35 m with its north-east corner (x > 30 m, y > 25 m) cut away. On it:

- machine ``stadium``: a closed polyline with two bulges of 1 (semicircles of 1 m) on a 4 m x 2 m
  rectangle from (10, 10) to (14, 12) m;
- a wall of 0.2 m along y = 15 m drawn as two LINEs (0-8 m and 8.01-15 m: a gap of 1 cm, closed),
  then a third from 15.3 m to 20 m (a gap of 0.3 m: reported, left open);
- an ARC wall of 0.2 m, centre (20, 5) m, radius 3 m, from 0 to 90 degrees;
- block ``PILLAR-PAIR`` (two inserts of block ``PILLAR``, a circle of 20 cm on layer 0, 5 m apart)
  inserted on layer PILLARS at (25, 20) m, rotated 90 degrees, scaled 2: pillars of 0.4 m at
  (25, 20) and (25, 30) m;
- block ``CELL`` (an insert of block ``MACHINE``, a 3 m x 2 m rectangle, its label ``M1``, and an
  insert of the station block at (1.5, -1.5) m named ``M1-in``) inserted at (10, 25) m rotated 90
  degrees: machine corners (10, 25), (10, 28), (8, 28), (8, 25) m, station at (11.5, 26.5) m
  heading north;
- an arrow (LINE) on layer PARKING from (30, 5) m eastwards, labelled ``park-1``;
- a POINT on layer CHARGERS at (35, 10) m with angle 90 degrees, labelled ``charge-1``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import ezdxf

CM = 100.0  # drawing units per metre

MAP: dict[str, Any] = {
    "unit": "cm",
    "arc_tolerance_m": 0.005,
    "layout": {"name": "test-plan", "clearance_m": 0.1},
    "floor": {"layer": "FLOOR"},
    "labels": {"layer": "NAMES"},
    "obstacles": [
        {"layer": "MACHINES", "kind": "machine"},
        {"layer": "PILLARS", "kind": "pillar"},
        {"layer": "WALLS", "kind": "wall", "thickness_m": 0.2},
    ],
    "wall_gaps": {"join_m": 0.05, "report_m": 1.0},
    "stations": [
        {"block": "STATION", "kind": "machine-input"},
        {"layer": "PARKING", "kind": "parking"},
        {"layer": "CHARGERS", "kind": "charging"},
    ],
}


def _m(*xy: float) -> tuple[float, ...]:
    return tuple(v * CM for v in xy)


def build_plan() -> Any:
    """The drawing of the module docstring (an ezdxf document; $INSUNITS left unset)."""
    doc = ezdxf.new("R2010", setup=False)
    doc.header["$INSUNITS"] = 0
    for layer in ("FLOOR", "NAMES", "MACHINES", "PILLARS", "WALLS", "PARKING", "CHARGERS"):
        doc.layers.add(layer)
    msp = doc.modelspace()
    msp.add_lwpolyline(
        [_m(0, 0), _m(40, 0), _m(40, 25), _m(30, 25), _m(30, 35), _m(0, 35)],
        close=True,
        dxfattribs={"layer": "FLOOR"},
    )
    msp.add_lwpolyline(
        [
            (*_m(10, 10), 0, 0, 0),
            (*_m(14, 10), 0, 0, 1),
            (*_m(14, 12), 0, 0, 0),
            (*_m(10, 12), 0, 0, 1),
        ],
        format="xyseb",
        close=True,
        dxfattribs={"layer": "MACHINES"},
    )
    msp.add_text("stadium", dxfattribs={"layer": "NAMES", "insert": _m(12, 11)})
    for a, b in [((0, 15), (8, 15)), ((8.01, 15), (15, 15)), ((15.3, 15), (20, 15))]:
        msp.add_line(_m(*a), _m(*b), dxfattribs={"layer": "WALLS"})
    msp.add_arc(_m(20, 5), 3 * CM, 0, 90, dxfattribs={"layer": "WALLS"})

    pillar = doc.blocks.new("PILLAR")
    pillar.add_circle((0, 0), 20)  # layer 0: takes the layer of the insert
    pair = doc.blocks.new("PILLAR-PAIR")
    pair.add_blockref("PILLAR", (0, 0))
    pair.add_blockref("PILLAR", (500, 0))
    msp.add_blockref(
        "PILLAR-PAIR",
        _m(25, 20),
        dxfattribs={"layer": "PILLARS", "rotation": 90, "xscale": 2, "yscale": 2},
    )

    station = doc.blocks.new("STATION")
    station.add_lwpolyline([(-30, -20), (40, 0), (-30, 20)], close=True)
    station.add_attdef("NAME", (0, -40))
    machine = doc.blocks.new("MACHINE")
    machine.add_lwpolyline([(0, 0), (300, 0), (300, 200), (0, 200)], close=True)
    cell = doc.blocks.new("CELL")
    cell.add_blockref("MACHINE", (0, 0))
    cell.add_text("M1", dxfattribs={"layer": "NAMES", "insert": (150, 100)})
    ref = cell.add_blockref("STATION", (150, -150), dxfattribs={"layer": "STATIONS"})
    ref.add_auto_attribs({"NAME": "M1-in"})
    msp.add_blockref("CELL", _m(10, 25), dxfattribs={"layer": "MACHINES", "rotation": 90})

    msp.add_line(_m(30, 5), _m(31, 5), dxfattribs={"layer": "PARKING"})
    msp.add_text("park-1", dxfattribs={"layer": "NAMES", "insert": _m(30, 4.5)})
    msp.add_point(_m(35, 10), dxfattribs={"layer": "CHARGERS", "angle": 90})
    msp.add_text("charge-1", dxfattribs={"layer": "NAMES", "insert": _m(35.2, 10.3)})
    return doc


def write_case(
    folder: Path, doc: Any = None, map_data: dict[str, Any] | None = None
) -> tuple[Path, Path]:
    """Write the drawing and its map into ``folder``; return both paths."""
    import yaml

    dxf = folder / "plan.dxf"
    (doc if doc is not None else build_plan()).saveas(dxf)
    path = folder / "plan.map.yaml"
    path.write_text(yaml.safe_dump(map_data if map_data is not None else MAP, sort_keys=False))
    return dxf, path
