"""The run dashboard: one HTML file (and the plotly.js it loads) from a results folder.

Reads ``events.parquet``, ``agv_intervals.parquet``, ``kpis.csv``, ``route_table.csv`` and
``routes.json`` (the "Simulation results" contract) and the plant layout, and writes
``dashboard.html`` beside them with: the key figures; the AGV timeline; the floor with the routes
driven, a traffic heat map and a playback of the AGVs (footprints to scale); time per state per
AGV; throughput and work in progress; queue lengths per station; the route table.

Size and speed: plotly.js (about 4.8 MB) is not inlined but written once beside the page
(``plotly.min.js``, shared with the route pages in ``routes/``): keep the two files together when
moving a dashboard. The AGV timeline draws state shares per time bucket and holds the exact
intervals as compact columns that its script draws when zoomed in (:mod:`fleet.dashboard.timeline`);
the queues are a heat map of bucket means; the playback is thinned by
:class:`fleet.dashboard.run_data.PlaybackSettings` (by default half an hour from the middle of the
run, a frame every 3 s). For 24 simulated hours of the shipped cell the page is about 3 MB and
draws within a few seconds (``fleet bench dashboard``).

The layout comes from the ``layout`` argument, or else from ``run.json`` in the results folder
(key ``layout``: path of the layout YAML, relative to the folder or absolute), which may also give
``warmup_s`` and ``horizon_s``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from fleet.dashboard import run_data as rd
from fleet.dashboard.timeline import timeline_data
from fleet.errors import InputFileError
from fleet.figures import run as run_figs
from fleet.figures import timeline as timeline_figs
from fleet.figures.html import PageSection, html_table, render_page, write_plotlyjs
from fleet.figures.layout_map import MapPath
from fleet.figures.style import STATE_ORDER
from fleet.kpi_registry import display_unit, format_number, kpi_label

if TYPE_CHECKING:
    from fleet.layout import Layout
    from planner.vehicle.parameters import Vehicle

RESULT_FILES = (
    "events.parquet",
    "agv_intervals.parquet",
    "kpis.csv",
    "route_table.csv",
    "routes.json",
)
META_FILE = "run.json"
DASHBOARD_FILE = "dashboard.html"
ROUTE_PAGES_DIR = "routes"
INTERRUPTED_ANIMATION_JS = """
window.addEventListener('unhandledrejection', function (event) {
  // Plotly.animate rejects, without a reason, the animation that a pause, a play at another
  // speed or a slider step interrupts; the playback's buttons do not catch it.
  if (event.reason === undefined) event.preventDefault();
});
"""
PLOTLYJS_FILE = "plotly.min.js"
"""plotly.js, written beside the dashboards that load it."""


@dataclass(frozen=True)
class RunFolder:
    """The tables of one results folder.

    Attributes
    ----------
    path : Path
        The folder.
    events, intervals, kpis, route_table : DataFrame
        ``events.parquet``, ``agv_intervals.parquet``, ``kpis.csv`` (``kpi, value, unit``),
        ``route_table.csv``.
    routes : dict RouteKey -> PlannedRoute
        The planned trajectories of ``routes.json`` (routes without one are left out).
    vehicle : Vehicle or None
        The vehicle of the first planned route, empty (gives the footprint).
    travel_model : str
        ``"dynamic"`` or ``"constant_speed"``.
    meta : dict
        ``run.json`` when present, else empty.
    battery : DataFrame or None
        ``battery.parquet`` (``time_s, agv, soc``) when the run had batteries.
    """

    path: Path
    events: pd.DataFrame
    intervals: pd.DataFrame
    kpis: pd.DataFrame
    route_table: pd.DataFrame
    routes: dict[rd.RouteKey, rd.PlannedRoute]
    vehicle: Vehicle | None
    travel_model: str
    meta: dict[str, Any]
    battery: pd.DataFrame | None = None

    def kpi(self, name: str) -> float:
        """One KPI's value from ``kpis.csv`` (nan when absent)."""
        rows = self.kpis[self.kpis["kpi"] == name]
        return float(rows["value"].iloc[0]) if len(rows) else math.nan


def _read(path: Path, reader: Any) -> Any:
    if not path.is_file():
        raise InputFileError(path, "", "missing from the results folder")
    try:
        return reader(path)
    except (OSError, ValueError) as exc:
        raise InputFileError(path, "", f"cannot be read ({exc})") from None


def _routes(path: Path) -> tuple[dict[rd.RouteKey, rd.PlannedRoute], Vehicle | None, str]:
    from planner.timing.trajectory import Trajectory
    from planner.vehicle.parameters import Vehicle

    doc = _read(path, lambda p: json.loads(p.read_text(encoding="utf-8")))
    if not isinstance(doc, dict) or not isinstance(doc.get("routes"), list):
        raise InputFileError(path, "routes", "expected a list of routes (agv-route-table/1)")
    routes: dict[rd.RouteKey, rd.PlannedRoute] = {}
    first_vehicle: Vehicle | None = None
    for index, item in enumerate(doc["routes"]):
        traj_doc = item.get("trajectory")
        if not traj_doc:
            continue
        try:
            key = rd.route_key(item["from_station"], item["to_station"], item["payload_kg"])
            traj = Trajectory.from_json_intervals(
                np.asarray(traj_doc["passing_points"], dtype=float), traj_doc["intervals"]
            )
            vehicle = Vehicle.from_dict(traj_doc["vehicle"]) if "vehicle" in traj_doc else None
        except (KeyError, TypeError, ValueError) as exc:
            raise InputFileError(path, f"routes[{index}]", f"not a valid route ({exc})") from None
        if key in routes:  # several vehicle types: the first one's trajectory is drawn
            continue
        routes[key] = rd.PlannedRoute(key, traj, vehicle)
        if first_vehicle is None and vehicle is not None:
            first_vehicle = vehicle.with_payload(0.0)
    return routes, first_vehicle, str(doc.get("travel_model", ""))


def read_run_folder(results_dir: Path) -> RunFolder:
    """Read the tables of a results folder (an :class:`InputFileError` names a missing file)."""
    folder = Path(results_dir)
    if not folder.is_dir():
        raise InputFileError(folder, "", "not a results folder (no such directory)")
    routes, vehicle, travel_model = _routes(folder / "routes.json")
    meta: dict[str, Any] = {}
    if (folder / META_FILE).is_file():
        meta = _read(folder / META_FILE, lambda p: json.loads(p.read_text(encoding="utf-8")))
    return RunFolder(
        path=folder,
        events=_read(folder / "events.parquet", pd.read_parquet),
        intervals=_read(folder / "agv_intervals.parquet", pd.read_parquet),
        kpis=_read(folder / "kpis.csv", pd.read_csv),
        route_table=_read(folder / "route_table.csv", pd.read_csv),
        routes=routes,
        vehicle=vehicle,
        travel_model=travel_model,
        meta=meta,
        battery=(
            _read(folder / "battery.parquet", pd.read_parquet)
            if (folder / "battery.parquet").is_file()
            else None
        ),
    )


def _layout_from(folder: RunFolder, layout: Layout | str | Path | None) -> Layout:
    from fleet.layout import load_layout

    if layout is not None and not isinstance(layout, str | Path):
        return layout
    spec = layout if layout is not None else folder.meta.get("layout")
    if spec is None:
        raise InputFileError(
            folder.path / META_FILE, "layout", "no layout given (pass --layout FILE)"
        )
    path = Path(spec)
    if not path.is_absolute() and layout is None:
        path = folder.path / path
    loaded = load_layout(path)
    # a run with speed_zones: false drove without the layout's zones
    return loaded if folder.meta.get("speed_zones", True) else loaded.without_zones()


def route_page_name(key: rd.RouteKey) -> str:
    """File name of a route's page: ``FROM__TO__PAYLOADkg.html`` (unsafe characters replaced)."""
    import re

    raw = f"{key[0]}__{key[1]}__{key[2]:g}kg"
    return re.sub(r"[^A-Za-z0-9_.-]", "-", raw) + ".html"


def write_route_pages(
    folder: RunFolder, layout: Layout, out_dir: Path, *, spacing_m: float = 0.1
) -> dict[rd.RouteKey, str]:
    """Write the route page of every planned route of the run into ``out_dir``.

    The pages (the figures of ``fleet plan --html``, with the layout map) load the dashboard's
    plotly.js from ``out_dir``'s parent and are sampled every ``spacing_m`` of travel.

    Returns
    -------
    dict
        Route key -> page path relative to the folder holding ``out_dir``.
    """
    from fleet.figures.trajectory import trajectory_page
    from planner.geometry.zones import ZoneMap
    from planner.timing.zone_caps import zone_limits_along
    from planner.vehicle.dynamics import evaluate_dynamics

    out_dir.mkdir(parents=True, exist_ok=True)
    write_plotlyjs(out_dir.parent, PLOTLYJS_FILE)
    links: dict[rd.RouteKey, str] = {}
    for key, route in sorted(folder.routes.items()):
        vehicle = route.vehicle
        if vehicle is None:
            if folder.vehicle is None:
                continue
            vehicle = folder.vehicle.with_payload(key[2])
        traj = route.trajectory
        samples = evaluate_dynamics(traj, vehicle, traj.dense_times(spacing_m))
        zones = getattr(layout, "zones", ())
        page = trajectory_page(
            traj,
            samples,
            vehicle,
            title=f"Route {key[0]} → {key[1]}, {key[2]:g} kg",
            layout=layout,
            plotlyjs_src=f"../{PLOTLYJS_FILE}",
            zone_limit_mps=zone_limits_along(samples, vehicle, ZoneMap(zones)) if zones else None,
        )
        name = route_page_name(key)
        (out_dir / name).write_text(page, encoding="utf-8")
        links[key] = f"{out_dir.name}/{name}"
    return links


def _kpi_rows(kpis: pd.DataFrame) -> list[list[str]]:
    """Label, value and unit as written by :mod:`fleet.kpi_registry`, and the KPI's name."""
    rows = []
    for kpi, value in zip(kpis["kpi"], kpis["value"], strict=True):
        name, number = str(kpi), float(value)
        unit = display_unit(name, number) if math.isfinite(number) else ""
        rows.append([kpi_label(name), format_number(name, number), unit, name])
    return rows


def _route_lines(
    driven: pd.DataFrame,
    routes: dict[rd.RouteKey, rd.PlannedRoute],
    paths: dict[rd.RouteKey, Any],
    *,
    classes: int = 4,
) -> list[MapPath]:
    """The routes driven as a few paths (empty and loaded, times ``classes`` line widths by trip
    count; one trace per route made the floor slow to draw), each point hovering its route."""
    top = driven.sort_values("count", ascending=False, kind="stable")
    max_count = float(top["count"].max()) if len(top) else 1.0
    merged: dict[tuple[bool, int], tuple[list[Any], list[str]]] = {}
    for key, count in zip(top["key"], top["count"], strict=True):
        route = routes.get(key)
        if route is not None:
            xy = route.trajectory.evaluate(np.linspace(0.0, route.trajectory.total_time, 80))
        elif key in paths:
            xy = np.asarray(paths[key], dtype=float)
        else:
            continue
        level = min(classes - 1, int(classes * float(count) / max_count))
        xys, texts = merged.setdefault((key[2] > 0, level), ([], []))
        xys.extend([xy, np.full((1, 2), np.nan)])
        texts.extend([f"{key[0]} → {key[1]} ({key[2]:g} kg) ×{count}"] * (len(xy) + 1))
    lines = []
    for (loaded, level), (xys, texts) in sorted(merged.items()):
        group = "routes driven loaded" if loaded else "routes driven empty"
        lines.append(
            MapPath(
                name=group,
                xy=np.concatenate(xys),
                width=0.6 + 2.4 * (level + 1) / classes,
                color="rgba(0, 114, 178, 0.4)" if loaded else "rgba(86, 180, 233, 0.4)",
                legend_group=group,
                hover=texts,
            )
        )
    return lines


def _with_mean(times: pd.DataFrame) -> pd.DataFrame:
    mean = times.groupby("state", as_index=False)[["time_s", "share"]].sum()
    n_agv = times["agv"].nunique()
    mean[["time_s", "share"]] = mean[["time_s", "share"]] / n_agv
    mean.insert(0, "agv", "mean")
    return pd.concat([times, mean], ignore_index=True)


def run_dashboard_html(
    folder: RunFolder,
    layout: Layout,
    *,
    warmup_s: float | None = None,
    horizon_s: float | None = None,
    playback: rd.PlaybackSettings | None = None,
    title: str | None = None,
    throughput_bin_s: float = 3600.0,
    route_links: dict[rd.RouteKey, str] | None = None,
) -> str:
    """The run dashboard of a read results folder, as an HTML document (loading ``plotly.min.js``).

    Parameters
    ----------
    folder : RunFolder
        From :func:`read_run_folder`.
    layout : Layout
        The layout the run used.
    warmup_s, horizon_s : float, optional
        Observation window of the KPIs (s); time per state is measured over it. Defaults:
        ``run.json``, else 0 and the end of the last interval.
    playback : PlaybackSettings, optional
        How the playback is thinned (default: :class:`PlaybackSettings`).
    title : str, optional
        Page title (default: the folder's name).
    throughput_bin_s : float
        Bin width of the throughput bars (s).
    route_links : dict, optional
        Route key -> URL of its route page (:func:`write_route_pages`), linked from the table.
    """
    playback = playback or rd.PlaybackSettings()
    events, intervals = folder.events, folder.intervals
    run_end = float(intervals["end_s"].max())
    warmup = float(warmup_s if warmup_s is not None else folder.meta.get("warmup_s", 0.0))
    horizon = float(horizon_s if horizon_s is not None else folder.meta.get("horizon_s", run_end))
    vehicle = folder.vehicle
    if vehicle is None:
        from fleet.vehicles import load_vehicle

        vehicle = load_vehicle(folder.meta.get("vehicle"))
    sections: list[PageSection] = []

    rows = _kpi_rows(folder.kpis)
    header = ["KPI", "value", "unit", "name in kpis.csv"]
    main_rows = [r for r in rows if "." not in r[3]]
    detail_rows = [r for r in rows if "." in r[3]]
    kpi_html = html_table(main_rows, header).replace('class="kv"', 'class="kv" id="kpi-table"', 1)
    if detail_rows:
        kpi_html += (
            "<details><summary>per machine, part type and state</summary>"
            + html_table(detail_rows, header)
            + "</details>"
        )
    sections.append(
        PageSection(
            "kpis",
            "Key figures",
            note=f"Measured from {run_figs.clock(warmup)} (end of warm-up) to "
            f"{run_figs.clock(horizon)} (kpis.csv; the table writes shares in %, durations in "
            "s, min or h:mm:ss).",
            html=kpi_html,
        )
    )
    times = playback.frame_times(run_end)
    present = set(intervals["state"].astype(str))
    states = tuple(x for x in STATE_ORDER if x in present) + tuple(
        sorted(present - set(STATE_ORDER))
    )
    timeline = timeline_data(intervals, states, cuts=(warmup, horizon))
    data_block, script = timeline_figs.timeline_script(timeline, "fig-timeline")
    bucket_s = float(np.max(np.diff(timeline.edges))) if len(timeline.edges) > 1 else 0.0
    sections.append(
        PageSection(
            "timeline",
            "AGV timeline",
            timeline_figs.timeline_figure(timeline, warmup_s=warmup),
            note=f"A row per AGV over the whole run; zoomed out, each {bucket_s / 60:g}-minute "
            "column is stacked by state in proportion to the time spent in it (the true shares "
            "at every zoom). Zoom into 3 hours or less (drag across the axis) for a bar per "
            "state interval, with request, part, stations and payload on hover; double-click "
            "for the whole run. Times read h:mm:ss.",
            html=data_block,
            script=script,
        )
    )
    stations = {
        name: (float(s.pose[0]), float(s.pose[1]), float(s.pose[2]))
        for name, s in layout.stations.items()
    }
    driven = rd.driven_routes(intervals)
    missing = [k for k in driven["key"] if k not in folder.routes]
    paths = rd.shortest_paths(missing, layout.world(), vehicle, stations)
    route_lines = _route_lines(driven, folder.routes, paths)
    x0, y0, x1, y1 = (float(v) for v in layout.bounds)
    traffic = rd.traffic_grid(intervals, folder.routes, (x0, y0, x1, y1), paths=paths)
    motion = rd.playback(intervals, events, folder.routes, stations, vehicle, times, paths)
    floor_note = (
        f"Routes driven (line width by trips), traffic as AGV-minutes per {traffic.cell_m:g} m "
        f"cell over the whole run, and a playback of {len(times)} frames from "
        f"{run_figs.clock(times[0])} to {run_figs.clock(times[-1])} (one frame every "
        f"{(times[1] - times[0]) if len(times) > 1 else 0:g} s; the play buttons run it at "
        "that many simulated seconds per second, the slider jumps); footprints "
        f"{vehicle.length_m} m × {vehicle.width_m} m to scale, markers coloured by state (legend "
        "'AGV state')."
    )
    if paths:
        floor_note += (
            f" {len(paths)} routes have no planned trajectory (constant-speed model): they are "
            "drawn along the shortest collision-free path of the disc of the half width (the "
            "model's distance), driven at uniform progress."
        )
    if motion.straight_line_trips:
        floor_note += (
            f" {motion.straight_line_trips} frame poses lie on trips without a planned "
            "trajectory (constant-speed model) and are drawn on the straight line between stations."
        )
    floor, frames = run_figs.floor_figure_and_frames(
        layout, traffic=traffic, routes=route_lines, playback=motion
    )
    sections.append(
        PageSection(
            "floor",
            "The floor",
            floor,
            note=floor_note,
            script=INTERRUPTED_ANIMATION_JS,
            frames=frames,
        )
    )
    state_times = _with_mean(rd.state_times(intervals, (warmup, horizon)))
    sections.append(
        PageSection(
            "utilisation",
            "Time per state",
            run_figs.utilisation_figure(state_times),
            note=f"Share of {run_figs.clock(warmup)} to {run_figs.clock(horizon)} per AGV; "
            "'mean' is the fleet mean (the agv_state_share KPIs).",
        )
    )
    if folder.battery is not None and len(folder.battery):
        sections.append(
            PageSection(
                "battery",
                "State of charge",
                run_figs.battery_figure(folder.battery, warmup_s=warmup),
                note="Each AGV's battery (battery.parquet): steps down where a trip draws its "
                "planned traction energy, slopes down with the base load, up while charging.",
            )
        )
    machine_shares = rd.machine_state_shares(folder.kpis)
    if len(machine_shares):
        sections.append(
            PageSection(
                "machines",
                "Machine states",
                run_figs.machine_states_figure(machine_shares),
                note=f"Share of {run_figs.clock(warmup)} to {run_figs.clock(horizon)} per "
                "machine: processing, blocked (a finished part waits for room in the output "
                "buffer), down (breakdowns) and idle (the rest: no part to work on); the "
                "machine_* KPIs.",
            )
        )
    sections.append(
        PageSection(
            "throughput",
            "Throughput and work in progress",
            run_figs.throughput_wip_figure(
                rd.throughput_series(events, throughput_bin_s, horizon),
                rd.wip_series(events),
                warmup_s=warmup,
            ),
            note=f"Parts leaving the cell per {throughput_bin_s / 3600:g} h bin; parts in the "
            "cell (released, not yet left) as a step line.",
        )
    )
    queue_edges = timeline.edges
    sections.append(
        PageSection(
            "queues",
            "Queue lengths",
            run_figs.queue_heatmap_figure(
                rd.queue_buckets(rd.queue_series(events), queue_edges), warmup_s=warmup
            ),
            note=f"Parts waiting at each station (machine input and output buffers, sources), "
            f"as the mean over each {bucket_s / 60:g}-minute bucket: a row that darkens along the "
            "run is a queue that grows.",
        )
    )
    pairs = rd.route_pairs(folder.route_table)
    sections.append(
        PageSection(
            "route-times",
            "Planned time against the constant-speed estimate",
            run_figs.route_times_figure(pairs),
        )
    )
    sections.append(
        PageSection(
            "routes",
            "Route table",
            html=run_figs.route_table_html(folder.route_table, route_links),
            note=f"Travel model: {folder.travel_model or 'unknown'}; {len(folder.route_table)} "
            "routes, a row each (empty trips and each part's loaded leg). The constant-speed "
            "estimate drives the shortest free path of the vehicle's disc, which is shorter than "
            "the planned route; the ratio is what the dynamics and the real path cost.",
        )
    )
    return render_page(
        title or f"Run: {folder.path.name}",
        sections,
        subtitle=f"{intervals['agv'].nunique()} AGVs, {run_end / 3600:.1f} simulated hours, "
        f"layout {layout.name}",
        plotlyjs_src=PLOTLYJS_FILE,
    )


def write_run_dashboard(
    results_dir: Path,
    *,
    layout: Layout | str | Path | None = None,
    warmup_s: float | None = None,
    horizon_s: float | None = None,
    out: Path | None = None,
    playback: rd.PlaybackSettings | None = None,
    title: str | None = None,
    route_pages: bool = False,
) -> Path:
    """Write ``dashboard.html`` of a results folder and return its path.

    Parameters
    ----------
    results_dir : Path
        The results folder (see the module docstring).
    layout : Layout or path, optional
        The layout (default: ``run.json``'s ``layout``).
    warmup_s, horizon_s : float, optional
        The KPI window (default: ``run.json``, else the whole run).
    out : Path, optional
        Where to write (default: ``results_dir / "dashboard.html"``).
    playback : PlaybackSettings, optional
        Playback thinning.
    title : str, optional
        Page title.
    route_pages : bool
        Also write the route page of every planned route into ``routes/`` beside the dashboard
        (sharing one plotly.js there) and link them from the route table.
    """
    folder = read_run_folder(Path(results_dir))
    the_layout = _layout_from(folder, layout)
    path = Path(out) if out is not None else folder.path / DASHBOARD_FILE
    links = None
    if route_pages:
        links = write_route_pages(folder, the_layout, path.parent / ROUTE_PAGES_DIR)
    html = run_dashboard_html(
        folder,
        the_layout,
        warmup_s=warmup_s,
        horizon_s=horizon_s,
        playback=playback,
        title=title,
        route_links=links,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    write_plotlyjs(path.parent, PLOTLYJS_FILE)
    path.write_text(html, encoding="utf-8")
    return path
