"""``fleet layout import|show|export-lif``: layouts from drawings, checked by eye, stations to LIF.

``import SOURCE --out FILE`` writes a layout YAML from a DXF drawing and its ``--map`` file (or
from a layout YAML), with the stations of a LIF file when ``--stations`` is given; nothing is
written unless the whole import is valid, and it never replaces a file it did not write.
``show FILE`` writes the layout map with every docked footprint as a self-contained HTML page;
exit code 1 when a station's footprint is not free. ``export-lif FILE --out F.lif.json`` writes
the layout's stations as VDMA LIF.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "layout",
        help="import a layout from a DXF drawing or LIF file, show it, export its stations",
        description="Layouts from DXF floor plans and VDMA LIF files (docs/import.md).",
    )
    sub = parser.add_subparsers(dest="layout_command", required=True, metavar="ACTION")
    imp = sub.add_parser(
        "import",
        help="write a layout YAML from a DXF drawing (and a LIF file's stations)",
        description="Import a layout from a DXF drawing and its map file, or from a layout "
        "YAML, optionally with the stations of a LIF file.",
    )
    imp.add_argument("source", type=Path, help="DXF drawing, or a layout YAML with --stations")
    imp.add_argument("--map", type=Path, default=None, help="map file (required for a DXF)")
    imp.add_argument("--stations", type=Path, default=None, help="LIF file of the stations")
    imp.add_argument("--out", type=Path, required=True, help="layout YAML to write")
    imp.add_argument("--vehicle", default=None, help="vehicle whose footprint stations must fit")
    imp.set_defaults(handler=import_command, command="layout import")

    show = sub.add_parser(
        "show",
        help="the layout map with every docked footprint as an HTML page",
        description="Write the layout map, the docked footprint at every station and the "
        "stations whose footprint is not free, as a self-contained HTML page.",
    )
    show.add_argument("layout", type=Path, help="layout YAML")
    show.add_argument(
        "--out", type=Path, default=None, help="HTML file (default results/layout-<name>.html)"
    )
    show.add_argument("--vehicle", default=None, help="vehicle type FILE:NAME or NAME (rbk)")
    show.set_defaults(handler=show_command, command="layout show")

    lif = sub.add_parser(
        "export-lif",
        help="write a layout's stations as a VDMA LIF file",
        description="Write every station of a layout (position, heading) as a LIF 1.0 file.",
    )
    lif.add_argument("layout", type=Path, help="layout YAML")
    lif.add_argument("--out", type=Path, required=True, help="LIF JSON file to write")
    lif.add_argument(
        "--vehicle-type", default="rbk", help="vehicleTypeId of the node headings (rbk)"
    )
    lif.set_defaults(handler=export_lif_command, command="layout export-lif")


def import_command(args: argparse.Namespace) -> int:
    from fleet.layout_import import import_layout, layout_text
    from fleet.layout_import.yaml_out import check_import_target, write_text_atomically
    from fleet.vehicles import load_vehicle

    check_import_target(args.out)
    vehicle = load_vehicle(args.vehicle)
    result = import_layout(
        args.source, map_path=args.map, stations_lif=args.stations, vehicle=vehicle
    )
    origin = str(args.source) + (f" with {args.map}" if args.map else "")
    origin += f" and the stations of {args.stations}" if args.stations else ""
    write_text_atomically(args.out, layout_text(result.data, origin))
    for warning in result.warnings:
        print(f"fleet layout import: warning: {warning}")
    counts = result.counts
    print(
        f"wrote {args.out}: {counts['obstacles']} obstacles, {counts['stations']} stations, "
        f"floor {_bounds(result.layout.bounds)}"
    )
    return 0


def _bounds(bounds: tuple[float, float, float, float]) -> str:
    x0, y0, x1, y1 = bounds
    return f"{x1 - x0:g} m x {y1 - y0:g} m"


def show_command(args: argparse.Namespace) -> int:
    from fleet.dashboard.layout_page import station_problems, write_layout_page
    from fleet.files import check_output_file
    from fleet.layout import load_layout
    from fleet.vehicles import load_vehicle

    vehicle = load_vehicle(args.vehicle)
    layout = load_layout(args.layout, vehicle, check_stations=False)
    out = args.out if args.out is not None else Path("results") / f"layout-{layout.name}.html"
    check_output_file(out, "--out")
    problems = station_problems(layout, vehicle)
    path = write_layout_page(layout, vehicle, out, problems)
    print(f"wrote {path}: {len(layout.obstacles)} obstacles, {len(layout.stations)} stations")
    for name, why in problems.items():
        print(f"  station {name}: docked footprint not free: {why}")
    return 1 if problems else 0


def export_lif_command(args: argparse.Namespace) -> int:
    import json

    from fleet.files import check_output_file
    from fleet.layout import load_layout
    from fleet.layout_import import lif_document
    from fleet.layout_import.yaml_out import write_text_atomically

    check_output_file(args.out, "--out")
    layout = load_layout(args.layout)
    document = lif_document(layout, vehicle_type_id=args.vehicle_type)
    write_text_atomically(args.out, json.dumps(document, indent=2) + "\n")
    version = document["metaInformation"]["lifVersion"]
    print(f"wrote {args.out}: {len(layout.stations)} stations (LIF {version})")
    return 0
