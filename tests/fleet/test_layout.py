"""Layout YAML: the shipped layouts load, and every kind of mistake names the file and the item."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from fleet.errors import InputFileError
from fleet.layout import STATION_KINDS, Layout, load_layout, parse_layout
from fleet.scenario import load_scenario
from planner.geometry.collision import Footprint, pose_obstacles
from planner.geometry.world import CircleObstacle, PolygonObstacle, World
from planner.vehicle.parameters import Vehicle

ROOT = Path(__file__).resolve().parents[2]
LAYOUTS = ROOT / "layouts"
BASE: dict[str, Any] = {
    "name": "t",
    "bounds": [0, 0, 20, 10],
    "obstacles": [
        {"name": "m1", "kind": "machine", "polygon": [[8, 4], [12, 4], [12, 6], [8, 6]]},
        {"name": "p1", "kind": "pillar", "circle": {"center": [16, 2], "radius": 0.3}},
    ],
    "stations": [{"name": "s1", "pose": [4, 8, 0.0], "kind": "parking"}],
}


def _with(**changes: Any) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    data.update(changes)
    return data


@pytest.mark.parametrize(
    "name", ["fmc-cell", "fmc-cell-b", "fmc-cell-holding", "paper-site", "warehouse"]
)
def test_shipped_layouts_load_and_every_station_is_free(name: str) -> None:
    layout = load_layout(LAYOUTS / f"{name}.yaml")
    assert layout.name == name
    world = layout.world()
    assert isinstance(world, World)
    for st in layout.stations.values():
        assert st.kind in STATION_KINDS
        assert pose_obstacles(world, Vehicle(), st.pose) == []


@pytest.mark.parametrize("name", ["fmc-cell", "fmc-cell-b", "fmc-cell-holding", "warehouse"])
def test_shipped_layouts_zones_hold_their_docks_and_no_other_stations_keep_out(name: str) -> None:
    # every dock station's docked footprint is in a zone, and every station's footprint grown
    # by the clearance (its keep-out for the other routes) touches the same zones as the
    # footprint itself: no docked AGV's keep-out reaches into a zone of another station (the
    # routes past other docks are the test below)
    layout = load_layout(LAYOUTS / f"{name}.yaml")
    zones = layout.world().zone_map
    assert zones
    fp = Footprint.of(Vehicle())

    def touched(pose: tuple[float, float, float], grow_m: float = 0.0) -> set[str]:
        _, j = zones.contacts(fp, np.array([pose]), grow_m)
        return {zones.zones[int(k)].name for k in j}

    for st in layout.stations.values():
        if st.kind in ("machine-input", "machine-output", "load", "unload"):
            assert touched(st.pose), st.name
        assert touched(st.pose, layout.clearance_m) == touched(st.pose), st.name


def test_a_scenario_without_its_layouts_speed_zones() -> None:
    with_zones = load_scenario(ROOT / "experiments" / "default.yaml")
    without = load_scenario(ROOT / "experiments" / "no-zones.yaml")
    a, b = with_zones.layout, without.layout
    assert a.zones and not b.zones
    assert a.world().obstacles == b.world().obstacles and a.stations == b.stations
    # the zones change the route cache's key (routes through them differ)
    assert a.content_hash() != b.content_hash()


def test_fmc_cell_has_the_stations_a_cell_needs() -> None:
    layout = load_layout(LAYOUTS / "fmc-cell.yaml")
    machines = [n for n, k in layout.obstacle_kinds.items() if k == "machine"]
    assert len(machines) >= 6
    for m in machines:
        kinds = {s.kind for s in layout.stations.values() if s.machine == m}
        assert kinds == {"machine-input", "machine-output"}
    for kind in ("load", "unload", "parking", "charging"):
        assert layout.stations_of_kind(kind)
    assert any(isinstance(o, CircleObstacle) for o in layout.obstacles)


def test_paper_site_holds_the_example_points() -> None:
    layout = load_layout(LAYOUTS / "paper-site.yaml")
    assert layout.bounds == (0.0, 0.0, 90.0, 80.0)
    assert layout.stations["ex1-start"].pose[:2] == (81.5, 21.7)
    assert layout.stations["ex1-goal"].pose[:2] == (70.0, 64.4)
    assert layout.stations["ex2-goal"].pose[:2] == (63.5, 73.0)
    assert layout.stations["ex3-start"].pose == (12.0, 75.0, 4.71)


def _error(data: Any, tmp_path: Path) -> InputFileError:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(InputFileError) as info:
        load_layout(path)
    assert str(path) in str(info.value)
    return info.value


def test_unknown_keys_are_errors(tmp_path: Path) -> None:
    assert "colour" in str(_error(_with(colour="red"), tmp_path))
    data = _with()
    data["stations"][0]["heading"] = 1.0
    err = _error(data, tmp_path)
    assert "stations[0] (s1)" in err.key and "heading" in str(err)


def test_self_intersecting_polygon(tmp_path: Path) -> None:
    data = _with()
    data["obstacles"][0]["polygon"] = [[8, 4], [12, 6], [12, 4], [8, 6]]  # a bow tie
    err = _error(data, tmp_path)
    assert "obstacles[0] (m1)" in err.key and "intersects itself" in err.reason


def test_duplicate_names(tmp_path: Path) -> None:
    data = _with()
    data["obstacles"][1]["name"] = "m1"
    assert "duplicate obstacle name 'm1'" in str(_error(data, tmp_path))
    data = _with()
    data["stations"].append({"name": "s1", "pose": [4, 2, 0.0], "kind": "parking"})
    err = _error(data, tmp_path)
    assert "stations[1] (s1)" in err.key and "duplicate station" in err.reason


def test_station_whose_docked_footprint_hits_an_obstacle_or_leaves_the_floor(
    tmp_path: Path,
) -> None:
    data = _with()
    # The body reaches 1.605 m ahead of the CG: at x = 6.5 heading east it enters m1 (x >= 8).
    data["stations"][0]["pose"] = [6.5, 5.0, 0.0]
    err = _error(data, tmp_path)
    assert "stations[0] (s1)" in err.key and "hits 'm1'" in err.reason
    data["stations"][0]["pose"] = [4.0, 9.5, 0.0]  # half-width 0.615 m: beyond y = 10
    assert "leaves the floor" in _error(data, tmp_path).reason
    data["stations"][0]["pose"] = [16.0, 3.0, 1.5708]  # over the pillar
    assert "hits 'p1'" in _error(data, tmp_path).reason


def test_bad_values_name_the_key(tmp_path: Path) -> None:
    data = _with()
    data["stations"][0]["kind"] = "garage"
    assert _error(data, tmp_path).key == "stations[0] (s1).kind"
    data = _with()
    data["obstacles"][1]["circle"]["radius"] = -1
    assert _error(data, tmp_path).key == "obstacles[1] (p1).circle.radius"
    data = _with()
    data["obstacles"][0]["circle"] = {"center": [1, 1], "radius": 1}
    assert "exactly one" in _error(data, tmp_path).reason
    assert "bounds" in str(_error(_with(bounds=[0, 0, -5, 10]), tmp_path))


def test_world_and_content_hash() -> None:
    layout = parse_layout(_with(), "a.yaml")
    world = layout.world()
    assert isinstance(world.obstacles[0], PolygonObstacle)
    assert world.clearance_m == pytest.approx(0.1)
    # The hash ignores the order of the obstacles and the file name, not the geometry.
    data = _with()
    data["obstacles"].reverse()
    same: Layout = parse_layout(data, "b.yaml")
    assert same.content_hash() == layout.content_hash()
    assert same.world().content_hash() == world.content_hash()
    moved = _with()
    moved["obstacles"][1]["circle"]["center"] = [16, 2.5]
    assert parse_layout(moved).content_hash() != layout.content_hash()
    assert len(layout.content_hash()) == 64


def test_resolve_station_or_coordinates() -> None:
    layout = parse_layout(_with())
    assert layout.resolve("s1") == (4.0, 8.0, 0.0)
    assert layout.resolve("3,4,1.5") == (3.0, 4.0, 1.5)
    assert layout.resolve("3,4", heading_optional=True) == (3.0, 4.0, None)
    with pytest.raises(InputFileError, match="stations: s1"):
        layout.resolve("nowhere")
    with pytest.raises(InputFileError):
        layout.resolve("3,4")


ZONES = [
    {"name": "dock", "max_speed_mps": 1.0, "polygon": [[2, 6], [7, 6], [7, 10], [2, 10]]},
    {"name": "walk", "max_speed_mps": 1.5, "circle": {"center": [15, 8], "radius": 1.5}},
]


def test_zones_load_into_the_world() -> None:
    layout = parse_layout(_with(zones=copy.deepcopy(ZONES)), "z.yaml")
    world = layout.world()
    assert [z.name for z in world.zones] == ["dock", "walk"]
    assert [z.kind for z in world.zones] == ["polygon", "circle"]
    assert world.zones[1].max_speed_mps == 1.5
    # every trip's world holds the zones too
    assert layout.route_world("s1", "s1", Vehicle()).zones == world.zones


@pytest.mark.parametrize(
    ("change", "key", "reason"),
    [
        ({"max_speed_mps": 0}, "zones[0] (dock).max_speed_mps", "greater than 0"),
        ({"max_speed_mps": -2.0}, "zones[0] (dock).max_speed_mps", "greater than 0"),
        ({"max_speed_mps": 0.1}, "zones[0] (dock).max_speed_mps", "creep speed"),
        ({"limit": 1.0}, "zones[0] (dock)", "limit"),
        ({"polygon": [[2, 6], [7, 10], [7, 6], [2, 10]]}, "zones[0] (dock)", "intersects itself"),
        ({"circle": {"center": [1, 1], "radius": 1}}, "zones[0] (dock)", "exactly one"),
        ({"name": "walk"}, "zones[1] (walk)", "duplicate zone name"),
    ],
)
def test_bad_zones_name_the_zone(
    tmp_path: Path, change: dict[str, Any], key: str, reason: str
) -> None:
    zones = copy.deepcopy(ZONES)
    zones[0].update(change)
    err = _error(_with(zones=zones), tmp_path)
    assert err.key.startswith(key), err
    assert reason in str(err), err


def test_a_zone_limit_above_every_vehicle_speed_is_fine() -> None:
    zones = copy.deepcopy(ZONES)
    zones[0]["max_speed_mps"] = 50.0
    assert parse_layout(_with(zones=zones)).zones[0].max_speed_mps == 50.0


def test_route_cache_key_changes_with_a_zone_not_with_its_name() -> None:
    from fleet.routes import geometry_hash

    def world(zones: list[dict[str, Any]]) -> World:
        return parse_layout(_with(zones=zones)).world()

    base = geometry_hash(world(copy.deepcopy(ZONES)))
    assert geometry_hash(world([])) != base
    for path, value in (
        (("max_speed_mps",), 0.8),
        (("polygon",), [[2, 6], [7.5, 6], [7, 10], [2, 10]]),
    ):
        zones = copy.deepcopy(ZONES)
        zones[0][path[0]] = value
        assert geometry_hash(world(zones)) != base, path
    zones = copy.deepcopy(ZONES)
    zones[1]["circle"]["radius"] = 1.2
    assert geometry_hash(world(zones)) != base
    renamed = copy.deepcopy(ZONES)
    renamed[0]["name"] = "dock-7"
    assert geometry_hash(world(renamed)) == base
    assert geometry_hash(world(list(reversed(copy.deepcopy(ZONES))))) == base


@pytest.mark.parametrize(
    ("a", "b"), [("M4-out", "M5-in"), ("M6-out", "unload"), ("M1-out", "unload")]
)
def test_cell_routes_past_other_docks_keep_out_of_their_zones(a: str, b: str) -> None:
    # routes that pass other machines' docks (and turn round their machines' corners) meet
    # only the zones of their own two stations: the dock boxes lie inside the keep-outs of the
    # docked AGVs, where no other route goes
    from planner.search.route import plan_route
    from planner.timing.feasibility import check_feasibility
    from planner.timing.zone_caps import zones_met
    from planner.vehicle.parameters import rbk

    layout = load_layout(LAYOUTS / "fmc-cell.yaml")
    vehicle = rbk()
    world = layout.route_world(a, b, vehicle)
    start, goal = layout.stations[a].pose, layout.stations[b].pose
    traj = plan_route(world, vehicle, start, goal, base_world=layout.world()).require()
    feas = check_feasibility(
        traj, vehicle, start_heading=start[2], goal_heading=goal[2], zones=world.zone_map
    )
    assert feas.feasible, feas.violated()
    own = {"unload": "conveyor-out-dock"}
    expected = [f"{a}-dock", own.get(b, f"{b}-dock")]
    assert zones_met(traj, vehicle, world.zone_map) == expected
