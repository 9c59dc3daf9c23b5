"""Layouts from the drawings plant designers have: DXF floor plans and VDMA LIF station files.

:func:`import_layout` turns a DXF drawing and its map file (:mod:`.mapping`), or a layout YAML,
plus optionally the stations of a LIF file (:mod:`.lif`) into an ordinary layout mapping,
validated as a layout file is; :func:`~.yaml_out.layout_text` writes it. :func:`lif_document`
writes a layout's stations as LIF. ``docs/import.md`` describes the map file and the LIF mapping.
"""

from __future__ import annotations

from pathlib import Path

from fleet.errors import InputFileError
from fleet.layout_import.dxf import ImportResult
from fleet.layout_import.lif import lif_document, read_lif_stations
from fleet.layout_import.mapping import ImportMap, load_map
from fleet.layout_import.yaml_out import layout_text
from planner.vehicle.parameters import Vehicle

__all__ = [
    "ImportMap",
    "ImportResult",
    "import_layout",
    "layout_text",
    "lif_document",
    "load_map",
    "read_lif_stations",
]


def import_layout(
    source: Path,
    *,
    map_path: Path | None = None,
    stations_lif: Path | None = None,
    vehicle: Vehicle | None = None,
) -> ImportResult:
    """Import a layout.

    Parameters
    ----------
    source : Path
        A DXF drawing (floor, obstacles and, unless ``stations_lif``, stations) or a layout YAML
        (floor and obstacles; its stations are replaced by those of ``stations_lif``).
    map_path : Path, optional
        The map file; required for a DXF drawing.
    stations_lif : Path, optional
        A LIF file whose stations become the layout's stations.
    vehicle : Vehicle, optional
        Whose docked footprint every station must fit (default: the RBK robot).

    Raises
    ------
    InputFileError
        Naming the file, the layer, entity (handle) or key, and what is wrong.
    """
    from fleet.layout_import.dxf import (
        build_layout,
        check_layers,
        drawing_metres,
        read_dxf,
        validated_layout,
    )
    from fleet.layout_import.dxf_read import read_drawing
    from fleet.layout_import.mapping import parse_map
    from fleet.vehicles import read_yaml

    source = Path(source)
    spec = load_map(map_path) if map_path is not None else parse_map({})
    stations = None
    if stations_lif is not None:
        stations = read_lif_stations(stations_lif, spec.lif, str(map_path or ""))
    if source.suffix.lower() in (".yaml", ".yml"):
        if stations is None:
            raise InputFileError(
                source,
                "",
                "a layout YAML is imported with the stations of a LIF file: give "
                "--stations FILE.lif.json (a DXF drawing needs none)",
            )
        data = read_yaml(source)
        if not isinstance(data, dict):
            raise InputFileError(
                source, "", "a layout file must hold a mapping (name, bounds, ...)"
            )
        data = {**data, "stations": stations}
        sources = {
            "obstacles": [f"obstacles of {source}"] * len(data.get("obstacles") or []),
            "stations": [f"station {s['name']} of {stations_lif}" for s in stations],
        }
        layout = validated_layout(data, str(source), vehicle, sources, other_keys="")
        counts = {"obstacles": len(layout.obstacles), "stations": len(stations)}
        return ImportResult(data, layout, [], counts)
    if map_path is None:
        raise InputFileError(source, "", "a DXF drawing needs a map file: give --map FILE")
    doc = read_dxf(source)
    metres, unit_warnings = drawing_metres(doc, spec, source, map_path)
    if stations is not None:
        spec = spec.model_copy(update={"stations": []})
    check_layers(doc, spec, source, map_path)
    blocks = {s.block for s in spec.stations if s.block is not None}
    drawing = read_drawing(doc, metres, spec.arc_tolerance_m, blocks)
    name = str(spec.layout.get("name") or source.stem)
    result = build_layout(drawing, spec, source, name=name, vehicle=vehicle, stations=stations)
    result.warnings[:0] = unit_warnings
    return result
