"""LIF export and import of a layout's stations, and the page of ``fleet layout show``."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest
import yaml

from fleet.cli import main
from fleet.dashboard.layout_page import station_problems
from fleet.errors import InputFileError
from fleet.layout import load_layout, parse_layout
from fleet.layout_import import import_layout, lif_document, read_lif_stations
from fleet.layout_import.mapping import LifMap
from planner.vehicle.parameters import Vehicle

ROOT = Path(__file__).resolve().parents[2]
CELL = ROOT / "layouts" / "fmc-cell.yaml"
PAPER = ROOT / "layouts" / "paper-site.yaml"

#: The keys the LIF 1.0 schema requires, by object (read off the schema, not off lif.py).
REQUIRED = {
    "collection": {"metaInformation", "layouts"},
    "meta": {"projectIdentification", "creator", "exportTimestamp", "lifVersion"},
    "layout": {"layoutId", "layoutVersion", "nodes", "edges", "stations"},
    "node": {"nodeId", "nodePosition", "vehicleTypeNodeProperties"},
    "station": {"stationId", "interactionNodeIds"},
}


def test_export_holds_every_station_pose_in_the_lif_schema(tmp_path: Path, capsys) -> None:
    out = tmp_path / "cell.lif.json"
    assert main(["layout", "export-lif", str(CELL), "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert REQUIRED["collection"] <= set(doc)
    assert REQUIRED["meta"] <= set(doc["metaInformation"])
    assert doc["metaInformation"]["lifVersion"] == "1.0.0"
    (lay,) = doc["layouts"]
    assert REQUIRED["layout"] <= set(lay) and lay["edges"] == []
    cell = yaml.safe_load(CELL.read_text())
    assert [s["stationId"] for s in lay["stations"]] == [s["name"] for s in cell["stations"]]
    nodes = {n["nodeId"]: n for n in lay["nodes"]}
    for st, want in zip(lay["stations"], cell["stations"], strict=True):
        assert REQUIRED["station"] <= set(st)
        x, y, theta = want["pose"]
        assert st["stationPosition"] == {"x": x, "y": y, "theta": theta}
        node = nodes[st["interactionNodeIds"][0]]
        assert REQUIRED["node"] <= set(node)
        assert node["nodePosition"] == {"x": x, "y": y}
        assert node["vehicleTypeNodeProperties"] == [{"vehicleTypeId": "rbk", "theta": theta}]
        assert st["stationDescription"] == want["kind"]


def test_headings_leave_in_lifs_range() -> None:
    paper = load_layout(PAPER)  # ex3-start heads 4.71 rad
    stations = lif_document(paper)["layouts"][0]["stations"]
    theta = {s["stationId"]: s["stationPosition"]["theta"] for s in stations}
    assert all(-math.pi <= t <= math.pi for t in theta.values())
    assert theta["ex3-start"] == pytest.approx(4.71 - 2 * math.pi)


def test_export_then_import_gives_the_same_stations(tmp_path: Path) -> None:
    lif = tmp_path / "cell.lif.json"
    lif.write_text(json.dumps(lif_document(load_layout(CELL))))
    result = import_layout(CELL, stations_lif=lif)
    cell = load_layout(CELL)
    assert list(result.layout.stations) == list(cell.stations)
    for name, st in cell.stations.items():
        got = result.layout.stations[name]
        assert got.kind == st.kind and got.pose == pytest.approx(st.pose, abs=1e-6)
    assert result.layout.obstacles == cell.obstacles


def _lif_file(tmp: Path, stations: list[dict], nodes: list[dict], layouts: int = 1) -> Path:
    doc = {
        "metaInformation": {"projectIdentification": "p", "creator": "c",
                            "exportTimestamp": "2026-01-01T00:00:00Z", "lifVersion": "1.0.2"},
        "layouts": [{"layoutId": f"L{i}", "layoutVersion": "1", "nodes": nodes, "edges": [],
                     "stations": stations} for i in range(layouts)],
    }  # fmt: skip
    path = tmp / "s.lif.json"
    path.write_text(json.dumps(doc))
    return path


def test_a_station_without_position_takes_its_nodes_pose_and_kinds_come_from_the_map(
    tmp_path: Path,
) -> None:
    nodes = [
        {"nodeId": "n1", "nodePosition": {"x": 3.0, "y": 4.0},
         "vehicleTypeNodeProperties": [{"vehicleTypeId": "other", "theta": 0.5},
                                       {"vehicleTypeId": "rbk", "theta": -1.0}]},
    ]  # fmt: skip
    stations = [{"stationId": "park-A", "interactionNodeIds": ["n1"]},
                {"stationId": "dock", "interactionNodeIds": ["n1"],
                 "stationPosition": {"x": 9.0, "y": 8.0, "theta": 2.0}}]  # fmt: skip
    path = _lif_file(tmp_path, stations, nodes)
    spec = LifMap(vehicle_type_id="rbk", kinds={"park-*": "parking"}, default_kind="waypoint")
    got = read_lif_stations(path, spec)
    assert got == [
        {"name": "park-A", "kind": "parking", "pose": [3, 4, -1]},
        {"name": "dock", "kind": "waypoint", "pose": [9, 8, 2]},
    ]
    # without a vehicle type: the first node heading given
    assert read_lif_stations(path, LifMap(default_kind="buffer"))[0]["pose"] == [3, 4, 0.5]


def test_a_file_of_several_layouts_needs_the_layout_id(tmp_path: Path) -> None:
    nodes = [{"nodeId": "n", "nodePosition": {"x": 1.0, "y": 1.0},
              "vehicleTypeNodeProperties": [{"vehicleTypeId": "rbk", "theta": 0.0}]}]  # fmt: skip
    path = _lif_file(tmp_path, [{"stationId": "s", "interactionNodeIds": ["n"]}], nodes, 2)
    with pytest.raises(InputFileError, match=r"holds 2 layouts \(L0, L1\): choose one"):
        read_lif_stations(path, LifMap(default_kind="buffer"))
    got = read_lif_stations(path, LifMap(layout_id="L1", default_kind="buffer"))
    assert got[0]["name"] == "s"


def _crowded_layout() -> dict:
    data = yaml.safe_load(CELL.read_text())
    data = copy.deepcopy(data)
    # M1-in moved next to M1 (its footprint hits the machine), park-2 onto park-1
    data["stations"][0]["pose"] = [15.275, 22.9, 3.14159]
    next(s for s in data["stations"] if s["name"] == "park-2")["pose"] = [50.5, 29.0, -1.5708]
    return data


def test_station_problems_finds_all_that_loading_refuses() -> None:
    data = _crowded_layout()
    with pytest.raises(InputFileError, match=r"stations\[0\] \(M1-in\).*hits 'M1'"):
        parse_layout(data, "crowded.yaml")
    layout = parse_layout(data, "crowded.yaml", check_stations=False)
    problems = station_problems(layout, Vehicle())
    assert set(problems) == {"M1-in", "park-1", "park-2"}
    assert "hits 'M1'" in problems["M1-in"]
    assert "overlaps station 'park-2'" in problems["park-1"]
    assert station_problems(load_layout(CELL), Vehicle()) == {}


def test_show_writes_the_page_and_marks_the_stations_not_free(tmp_path: Path, capsys) -> None:
    path = tmp_path / "crowded.yaml"
    path.write_text(yaml.safe_dump(_crowded_layout(), sort_keys=False))
    out = tmp_path / "crowded.html"
    assert main(["layout", "show", str(path), "--out", str(out)]) == 1
    printed = capsys.readouterr().out
    assert "station M1-in: docked footprint not free: hits 'M1'" in printed
    page = out.read_text(encoding="utf-8")
    assert '<script type="text/javascript" src=' not in page  # plotly.js inlined
    assert "station not free" in page and "footprint not free" in page
    assert "M1-in: hits" in page  # the hover text of the marked footprint
    good = tmp_path / "cell.html"
    assert main(["layout", "show", str(CELL), "--out", str(good)]) == 0
    assert "station not free" not in good.read_text(encoding="utf-8")


def test_obstacles_from_a_drawing_and_stations_from_lif(tmp_path: Path, capsys) -> None:
    lif = tmp_path / "cell.lif.json"
    assert main(["layout", "export-lif", str(CELL), "--out", str(lif)]) == 0
    dxf, map_path = (
        ROOT / "layouts" / "dxf" / "fmc-cell.dxf",
        ROOT / "layouts/dxf/fmc-cell.map.yaml",
    )
    out = tmp_path / "plant.yaml"
    argv = ["layout", "import", str(dxf), "--map", str(map_path), "--stations", str(lif)]
    assert main([*argv, "--out", str(out)]) == 0
    plant, cell = load_layout(out), load_layout(CELL)
    assert {o.name for o in plant.obstacles} == {o.name for o in cell.obstacles}
    assert {n: (s.kind, s.pose) for n, s in plant.stations.items()} == {
        n: (s.kind, s.pose) for n, s in cell.stations.items()
    }
    assert all(s.machine is None for s in plant.stations.values())  # LIF has no machines
    assert "the stations of" in out.read_text().splitlines()[0]
