"""Draw a layout as a DXF floor plan with the map file that imports it back.

``python -m fleet.layout_import.draw_dxf layouts/fmc-cell.yaml layouts/dxf/fmc-cell`` writes
``fmc-cell.dxf`` and ``fmc-cell.map.yaml``: the floor as a closed outline on layer ``FLOOR``,
every obstacle on a layer of its kind (``MACHINES``, ``PILLARS``, ...) with its name as a TEXT
inside it on layer ``NAMES``, and every station as an insert of block ``STATION`` (an arrow
along +x, rotated to the heading) with attributes ``NAME``, ``KIND`` and ``MACHINE``. The drawing
is in millimetres, as CAD floor plans usually are, so the import's unit scaling is exercised.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from fleet.layout import Layout, load_layout

#: Layer of each obstacle kind.
KIND_LAYERS = {
    "machine": "MACHINES",
    "pillar": "PILLARS",
    "wall": "WALLS",
    "rack": "RACKS",
    "building": "BUILDINGS",
    "fixture": "FIXTURES",
    "obstacle": "OBSTACLES",
}
UNITS_PER_M = 1000.0  # millimetres
_INSUNITS_MM = 4


def draw_layout(layout: Layout) -> Any:
    """An ezdxf drawing of ``layout`` (see the module docstring)."""
    import ezdxf
    from ezdxf.enums import TextEntityAlignment
    from shapely.geometry import Polygon

    doc = ezdxf.new("R2010", setup=False)
    doc.header["$INSUNITS"] = _INSUNITS_MM
    k = UNITS_PER_M
    for name, color in [
        ("FLOOR", 8),
        ("NAMES", 7),
        ("STATIONS", 5),
        *[(layer, 1 + i) for i, layer in enumerate(KIND_LAYERS.values())],
    ]:
        doc.layers.add(name, color=color)
    block = doc.blocks.new("STATION")
    block.add_lwpolyline([(-300, -200), (400, 0), (-300, 200)], close=True)  # an arrow along +x
    for i, tag in enumerate(("NAME", "KIND", "MACHINE")):
        block.add_attdef(tag, (0, -350 - 250 * i), dxfattribs={"height": 200})
    msp = doc.modelspace()
    x0, y0, x1, y1 = (v * k for v in layout.bounds)
    msp.add_lwpolyline(
        [(x0, y0), (x1, y0), (x1, y1), (x0, y1)], close=True, dxfattribs={"layer": "FLOOR"}
    )
    for obstacle in layout.obstacles:
        layer = KIND_LAYERS[layout.obstacle_kinds.get(obstacle.name, "obstacle")]
        if hasattr(obstacle, "vertices"):
            verts = [(x * k, y * k) for x, y in obstacle.vertices]
            msp.add_lwpolyline(verts, close=True, dxfattribs={"layer": layer})
            at = Polygon(obstacle.vertices).representative_point()
            where = (at.x * k, at.y * k)
        else:
            cx, cy = obstacle.center
            msp.add_circle((cx * k, cy * k), obstacle.radius * k, dxfattribs={"layer": layer})
            where = (cx * k, cy * k)
        text = msp.add_text(obstacle.name, height=250, dxfattribs={"layer": "NAMES"})
        text.set_placement(where, align=TextEntityAlignment.MIDDLE_CENTER)
    for station in layout.stations.values():
        x, y, heading = station.pose
        ref = msp.add_blockref(
            "STATION",
            (x * k, y * k),
            dxfattribs={"layer": "STATIONS", "rotation": math.degrees(heading)},
        )
        values = {"NAME": station.name, "KIND": station.kind, "MACHINE": station.machine or ""}
        ref.add_auto_attribs({tag: value for tag, value in values.items() if value})
    return doc


def save_dxf(doc: Any, path: Path) -> None:
    """Save ``doc`` with fixed dates and ids in the header: the same layout, the same file."""
    import ezdxf

    before = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        doc.saveas(path)
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = before


def map_text(layout: Layout) -> str:
    """The map file that imports :func:`draw_layout`'s drawing back."""
    kinds = list(dict.fromkeys(layout.obstacle_kinds.values()))  # in the order of the file
    lines = [
        f"# Map of the DXF drawing of layouts/{layout.name}.yaml (python -m "
        "fleet.layout_import.draw_dxf): which layers and blocks are what.",
        "unit: mm",
        "arc_tolerance_m: 0.005",
        "layout:",
        f"  name: {layout.name}-dxf",
        f"  description: {layout.name} imported from its DXF floor plan",
        f"  clearance_m: {layout.clearance_m:g}",
    ]
    if not layout.keep_out:
        lines.append("  station_keep_out: {enabled: false}")
    lines += ["floor: {layer: FLOOR}", "labels: {layer: NAMES}", "obstacles:"]
    lines += [f"  - {{layer: {KIND_LAYERS[kind]}, kind: {kind}}}" for kind in kinds]
    lines += ["stations:", "  - {block: STATION}"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("layout", type=Path, help="layout YAML")
    parser.add_argument("out", type=Path, help="output path without suffix (.dxf, .map.yaml)")
    args = parser.parse_args(argv)
    layout = load_layout(args.layout)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_dxf(draw_layout(layout), args.out.with_suffix(".dxf"))
    args.out.with_suffix(".map.yaml").write_text(map_text(layout), encoding="utf-8")
    print(f"wrote {args.out.with_suffix('.dxf')} and {args.out.with_suffix('.map.yaml')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
