"""Routes keep clear of other stations: the route world, its use in the route table and in
``fleet plan``, and the layout check that no two docked footprints block each other.

The keep-out is checked independently: the docked footprint is a shapely rectangle built here from
the vehicle's length, width and rear overhang, and the route's body rectangles are rebuilt from
:func:`planner.vehicle.dynamics.evaluate_dynamics` samples (CG and body heading) every 2 cm of
travel.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
import yaml

from fleet.errors import InputFileError
from fleet.layout import KEEP_OUT_PREFIX, load_layout, parse_layout
from fleet.routes import plan_one, route_tasks
from fleet.scenario import load_scenario
from planner.geometry.collision import pose_obstacles
from planner.timing.feasibility import check_feasibility
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import evaluate_dynamics
from planner.vehicle.parameters import Vehicle, rbk

ROOT = Path(__file__).resolve().parents[2]
VEH = rbk()

# Three stations on one line, all heading east: C stands where the straight route A -> B runs.
THREE: dict[str, Any] = {
    "name": "three",
    "bounds": [0, 0, 40, 14],
    "stations": [
        {"name": "A", "pose": [5.0, 7.0, 0.0], "kind": "load"},
        {"name": "B", "pose": [35.0, 7.0, 0.0], "kind": "unload"},
        {"name": "C", "pose": [20.0, 7.0, 0.0], "kind": "parking"},
    ],
}


def _rectangle(vehicle: Vehicle, pose: tuple[float, float, float]) -> shapely.Polygon:
    """The body at a CG pose, from the vehicle's dimensions (not planner.geometry.collision)."""
    x, y, psi = pose
    rear, front, half = (
        vehicle.cg_to_rear_end_m,
        vehicle.length_m - vehicle.cg_to_rear_end_m,
        (vehicle.width_m / 2.0),
    )
    c, s = math.cos(psi), math.sin(psi)
    local = [(-rear, -half), (front, -half), (front, half), (-rear, half)]
    return shapely.Polygon([(x + c * u - s * v, y + s * u + c * v) for u, v in local])


def _min_gap(traj: Trajectory, vehicle: Vehicle, other: shapely.Polygon) -> float:
    """Smallest distance (m) between the body along ``traj`` (every 2 cm) and ``other``."""
    d = evaluate_dynamics(traj, vehicle, traj.dense_times(0.02))
    psi = np.where(np.isfinite(d.psi), d.psi, d.theta)
    return min(
        _rectangle(vehicle, (x, y, p)).distance(other)
        for x, y, p in zip(d.x, d.y, psi, strict=True)
    )


def _write(tmp: Path, data: dict[str, Any], name: str = "layout.yaml") -> Path:
    path = tmp / name
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


# --- the route world -------------------------------------------------------------------------
def test_route_world_keeps_out_every_other_station(tmp_path: Path) -> None:
    layout = load_layout(_write(tmp_path, THREE))
    world = layout.route_world("A", "B", VEH)
    extra = [o for o in world.obstacles if o.name.startswith(KEEP_OUT_PREFIX)]
    assert [o.name for o in extra] == ["station:C"]
    assert world.clearance_m == layout.clearance_m
    # The docked footprint grown by the margin, against a rectangle built here.
    grown = shapely.Polygon(extra[0].vertices)
    exact = _rectangle(VEH, (20.0, 7.0, 0.0))
    assert grown.contains(exact)
    margin = layout.keep_out_margin_m
    assert grown.symmetric_difference(exact.buffer(margin, join_style="mitre")).area < 1e-9
    assert grown.area == pytest.approx((VEH.length_m + 2 * margin) * (VEH.width_m + 2 * margin))
    # The same world both ways; the plain world from or to a free pose; a trip's own stations
    # are not kept out.
    assert layout.route_world("B", "A", VEH) == world
    assert layout.route_world("A", None, VEH) == layout.world()
    assert {o.name for o in layout.route_world("A", "C", VEH).obstacles} == {"station:B"}


def test_keep_out_switched_off_in_the_layout(tmp_path: Path) -> None:
    data = {**THREE, "station_keep_out": {"enabled": False}}
    layout = load_layout(_write(tmp_path, data))
    assert layout.route_world("A", "B", VEH) == layout.world()
    assert layout.content_hash() != load_layout(_write(tmp_path, THREE, "on.yaml")).content_hash()
    with pytest.raises(InputFileError, match="station_keep_out"):
        load_layout(_write(tmp_path, {**THREE, "station_keep_out": {"margin_m": -1}}, "bad.yaml"))


def test_obstacle_names_of_the_keep_out_are_reserved(tmp_path: Path) -> None:
    data = {
        **THREE,
        "obstacles": [{"name": "station:X", "circle": {"center": [20, 2], "radius": 1}}],
    }
    with pytest.raises(InputFileError, match="reserved"):
        load_layout(_write(tmp_path, data))


@pytest.mark.parametrize("name", ["fmc-cell", "fmc-cell-b", "warehouse", "paper-site"])
def test_shipped_layouts_every_station_free_in_every_route_world(name: str) -> None:
    # Every trip between two stations can start and end: neither end pose meets a kept-out
    # station (the layout check keeps docked footprints clearance + margin apart).
    layout = load_layout(ROOT / "layouts" / f"{name}.yaml")
    for a, b in itertools.combinations(layout.stations, 2):
        world = layout.route_world(a, b, VEH)
        assert pose_obstacles(world, VEH, layout.stations[a].pose) == [], (a, b)
        assert pose_obstacles(world, VEH, layout.stations[b].pose) == [], (a, b)


# --- two stations that block each other --------------------------------------------------------
def test_overlapping_docked_footprints_are_an_error_naming_both(tmp_path: Path) -> None:
    stations = [*THREE["stations"], {"name": "D", "pose": [21.5, 7.5, 0.0], "kind": "buffer"}]
    path = _write(tmp_path, {**THREE, "stations": stations})
    with pytest.raises(InputFileError) as info:
        load_layout(path)
    text = str(info.value)
    assert str(path) in text and "'C'" in text and "'D'" in text and "overlap" in text


def test_docked_footprints_closer_than_clearance_and_margin_are_an_error(tmp_path: Path) -> None:
    # Side by side, heading east: bodies 1.23 m wide. A gap of 0.12 m is below 0.1 + 0.05.
    pitch = VEH.width_m + 0.12
    stations = [
        {"name": "P1", "pose": [20.0, 4.0, 0.0], "kind": "parking"},
        {"name": "P2", "pose": [20.0, 4.0 + pitch, 0.0], "kind": "parking"},
    ]
    data = {**THREE, "stations": stations}
    with pytest.raises(InputFileError, match=r"P1.*P2.*0\.12 m apart"):
        parse_layout(data, "close.yaml")
    # Just far enough apart: loads (the gap measured independently).
    stations[1]["pose"] = [20.0, 4.0 + VEH.width_m + 0.16, 0.0]
    layout = parse_layout(data, "ok.yaml")
    gap = _rectangle(VEH, layout.stations["P1"].pose).distance(
        _rectangle(VEH, layout.stations["P2"].pose)
    )
    assert gap == pytest.approx(0.16)
    # Without the keep-out only the clearance is required.
    data_off = {**data, "station_keep_out": {"enabled": False}}
    stations[1]["pose"] = [20.0, 4.0 + pitch, 0.0]
    assert parse_layout(data_off, "off.yaml").stations["P2"]


# --- planned routes keep out ---------------------------------------------------------------------
SCENARIO: dict[str, Any] = {
    "name": "three",
    "layout": "layout.yaml",
    "fleet": {"agvs": {"rbk": 1}, "home_stations": ["C"], "load_time_s": 10, "unload_time_s": 10},
    "part_types": {
        "box": {
            "mass_kg": 100,
            "source": "A",
            "sink": "B",
            "release": {"kind": "interval", "interval_s": 120},
        }
    },
    "horizon_s": 600,
    "travel_model": "dynamic",
    "route_settings": {"time_limit_s": 90},
}


def _task(tmp: Path, layout: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The route table's cache key and planning task of the loaded trip A -> B."""
    _write(tmp, layout)
    path = tmp / "scenario.yaml"
    path.write_text(yaml.safe_dump(SCENARIO), encoding="utf-8")
    tasks = route_tasks(load_scenario(path))
    ((key, task),) = [
        (k, t)
        for k, t in tasks.items()
        if (t["route"].from_station, t["route"].to_station) == ("A", "B")
    ]
    return key, task


def test_route_table_and_fleet_plan_keep_clear_of_a_third_station(tmp_path: Path) -> None:
    from fleet.cli import main
    from planner.search.route import plan_route

    key, task = _task(tmp_path, THREE)
    layout = load_layout(tmp_path / "layout.yaml")
    assert task["world"] == layout.route_world("A", "B", VEH)
    off_key, off_task = _task(tmp_path, {**THREE, "station_keep_out": {"enabled": False}})
    assert off_task["world"] == layout.world() and off_key != key  # the cache key holds the world
    loaded = VEH.with_payload(100.0)
    docked_c = _rectangle(VEH, layout.stations["C"].pose)
    a, b = layout.stations["A"].pose, layout.stations["B"].pose
    # Among the static obstacles only, the fastest route runs straight through C's dock.
    plain = plan_route(layout.world(), loaded, a, b).require()
    assert _min_gap(plain, loaded, docked_c) == 0.0

    _write(tmp_path, THREE)
    doc = plan_one(task)
    traj = Trajectory.from_json_intervals(np.asarray(doc["passing_points"]), doc["intervals"])
    clearance = layout.clearance_m
    assert _min_gap(traj, loaded, docked_c) >= clearance - 0.005
    assert check_feasibility(traj, loaded, start_heading=a[2], goal_heading=b[2]).feasible
    assert traj.total_time > plain.total_time  # the way around C costs time

    out = tmp_path / "route.json"
    args = ["--from", "A", "--to", "B", "--payload", "100", "--json", str(out)]
    assert main(["plan", "--layout", str(tmp_path / "layout.yaml"), *args]) == 0
    planned_doc = json.loads(out.read_text())
    assert planned_doc["stations_kept_out"] == ["C"]
    planned = Trajectory.from_json_intervals(
        np.asarray(planned_doc["passing_points"]), planned_doc["intervals"]
    )
    assert _min_gap(planned, loaded, docked_c) >= clearance - 0.005
