"""The page of ``fleet layout show``: a layout's map with every docked footprint, and which
stations are not free and why.

Free means what loading a layout checks (:meth:`fleet.layout.Layout.check_stations`): the docked
footprint keeps the clearance from every obstacle and the floor edge, and the clearance plus the
keep-out margin from every other station's footprint. Here every station is looked at, not only
the first that fails, so one look shows all that an import got wrong.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
from numpy.typing import NDArray

from fleet.figures.html import PageSection, html_table, write_page
from fleet.figures.layout_check import layout_check_figure
from fleet.layout import Layout
from planner.geometry.collision import pose_obstacles
from planner.vehicle.parameters import Vehicle


def station_problems(layout: Layout, vehicle: Vehicle) -> dict[str, str]:
    """Why each station whose docked footprint of ``vehicle`` is not free is not (name -> why)."""
    world = layout.world()
    problems: dict[str, list[str]] = {}
    for name, station in layout.stations.items():
        hits = pose_obstacles(world, vehicle, station.pose)
        if hits:
            hit = ["leaves the floor" if h == "floor edge" else f"hits '{h}'" for h in hits]
            problems.setdefault(name, []).extend(hit)
    margin = layout.keep_out_margin_m if layout.keep_out else 0.0
    need = layout.clearance_m + margin
    names = list(layout.stations)
    polys = [layout.docked_footprint(n, vehicle) for n in names]
    tree = shapely.STRtree(polys)
    near_a, near_b = tree.query(polys, predicate="dwithin", distance=need)
    for i, j in sorted(zip(near_a.tolist(), near_b.tolist(), strict=True)):
        if i == j:
            continue
        gap = float(polys[i].distance(polys[j]))
        if gap < need:
            what = "overlaps" if gap == 0.0 else f"is {gap:.2f} m from"
            problems.setdefault(names[i], []).append(
                f"{what} station '{names[j]}' (needs {need:g} m)"
            )
    return {n: "; ".join(why) for n, why in problems.items()}


def docked_footprints(layout: Layout, vehicle: Vehicle) -> dict[str, NDArray[np.float64]]:
    """The docked footprint corners (4, 2) (m) of ``vehicle`` at every station."""
    out = {}
    for name in layout.stations:
        ring = np.asarray(layout.docked_footprint(name, vehicle).exterior.coords, dtype=float)
        out[name] = ring[:-1]
    return out


def write_layout_page(
    layout: Layout, vehicle: Vehicle, out: Path, problems: dict[str, str] | None = None
) -> Path:
    """Write the self-contained page of ``layout`` (plotly.js inlined) to ``out``."""
    if problems is None:
        problems = station_problems(layout, vehicle)
    figure = layout_check_figure(
        layout, docked_footprints(layout, vehicle), problems, title=f"Layout {layout.name}"
    )
    rows = [[n, problems[n]] for n in layout.stations if n in problems]
    note = (
        f"{len(layout.obstacles)} obstacles, {len(layout.stations)} stations; the docked "
        f"footprint of vehicle '{vehicle.name}' at every station, clearance "
        f"{layout.clearance_m:g} m"
    )
    sections = [
        PageSection("map", "Floor, obstacles and docked footprints", figure=figure, note=note),
        PageSection(
            "stations",
            "Stations whose footprint is not free",
            note="none" if not rows else f"{len(rows)} of {len(layout.stations)}",
            html=html_table(rows, ["station", "why"]) if rows else "",
        ),
    ]
    return write_page(out, f"Layout {layout.name}", sections, subtitle=layout.path)
