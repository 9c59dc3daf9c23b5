"""The shipped DXF example: the cell's floor plan imports back to the cell, and runs.

``layouts/dxf/fmc-cell.dxf`` was drawn from ``layouts/fmc-cell.yaml`` by
``python -m fleet.layout_import.draw_dxf``; the reference is the hand-written YAML, not the import.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

import fleet
from fleet.cli import main
from fleet.layout import load_layout
from fleet.layout_import import import_layout, layout_text
from fleet.layout_import.draw_dxf import draw_layout, map_text, save_dxf

ROOT = Path(__file__).resolve().parents[2]
DXF = ROOT / "layouts" / "dxf" / "fmc-cell.dxf"
MAP = ROOT / "layouts" / "dxf" / "fmc-cell.map.yaml"
TOLERANCE_M = 1e-6  # the import rounds to micrometres


def _assert_same_geometry(imported, original) -> None:
    assert imported.bounds == pytest.approx(original.bounds, abs=TOLERANCE_M)
    assert imported.clearance_m == original.clearance_m
    assert imported.keep_out == original.keep_out
    got = {o.name: o for o in imported.obstacles}
    want = {o.name: o for o in original.obstacles}
    assert set(got) == set(want)
    assert imported.obstacle_kinds == original.obstacle_kinds
    for name, o in want.items():
        g = got[name]
        assert g.kind == o.kind, name
        if o.kind == "polygon":
            assert len(g.vertices) == len(o.vertices), name
            for a, b in zip(g.vertices, o.vertices, strict=True):
                assert a == pytest.approx(b, abs=TOLERANCE_M), name
        else:
            assert g.center == pytest.approx(o.center, abs=TOLERANCE_M), name
            assert g.radius == pytest.approx(o.radius, abs=TOLERANCE_M), name
    assert list(imported.stations) == list(original.stations)
    for name, st in original.stations.items():
        g = imported.stations[name]
        assert (g.kind, g.machine) == (st.kind, st.machine), name
        assert g.pose[:2] == pytest.approx(st.pose[:2], abs=TOLERANCE_M), name
        turn = math.remainder(g.pose[2] - st.pose[2], 2.0 * math.pi)
        assert abs(turn) <= TOLERANCE_M, name


def test_the_shipped_drawing_imports_back_to_the_cell() -> None:
    result = import_layout(DXF, map_path=MAP)
    assert result.warnings == []
    assert result.counts == {"obstacles": 15, "stations": 24}
    _assert_same_geometry(result.layout, load_layout(ROOT / "layouts" / "fmc-cell.yaml"))


def test_the_shipped_imported_layout_is_what_the_import_writes() -> None:
    result = import_layout(DXF, map_path=MAP)
    origin = "layouts/dxf/fmc-cell.dxf with layouts/dxf/fmc-cell.map.yaml"
    shipped = ROOT / "layouts" / "fmc-cell-dxf.yaml"
    assert shipped.read_text(encoding="utf-8") == layout_text(result.data, origin)
    # and it is an ordinary layout file
    _assert_same_geometry(load_layout(shipped), load_layout(ROOT / "layouts" / "fmc-cell.yaml"))


def test_the_drawing_script_draws_the_shipped_drawing(tmp_path: Path) -> None:
    cell = load_layout(ROOT / "layouts" / "fmc-cell.yaml")
    assert map_text(cell) == MAP.read_text(encoding="utf-8")
    save_dxf(draw_layout(cell), tmp_path / "cell.dxf")
    fresh = import_layout(tmp_path / "cell.dxf", map_path=MAP)
    assert fresh.data == import_layout(DXF, map_path=MAP).data


def test_the_dxf_experiment_is_the_default_one_on_the_imported_layout() -> None:
    default = yaml.safe_load((ROOT / "experiments" / "default.yaml").read_text(encoding="utf-8"))
    dxf = yaml.safe_load((ROOT / "experiments" / "fmc-cell-dxf.yaml").read_text(encoding="utf-8"))
    assert dxf.pop("name") == "fmc-cell-dxf" and default.pop("name") == "fmc-default"
    assert dxf.pop("layout") == "../layouts/fmc-cell-dxf.yaml"
    default.pop("layout")
    assert dxf == default


def test_fleet_run_works_on_the_imported_layout(tmp_path: Path, monkeypatch, capsys) -> None:
    """Import with the command, run a scenario on the written file with the command, and get
    the run of the same scenario on the hand-written cell (same geometry, same names)."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "plant.yaml"
    assert main(["layout", "import", str(DXF), "--map", str(MAP), "--out", str(out)]) == 0
    assert "15 obstacles, 24 stations" in capsys.readouterr().out
    scenario = yaml.safe_load((ROOT / "experiments" / "default.yaml").read_text(encoding="utf-8"))
    quick = {"horizon_s": 4 * 3600, "warmup_s": 1800, "travel_model": "constant_speed",
             "traffic": {"enabled": False}}  # fmt: skip
    scenario.update(quick, layout=str(out))
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False), encoding="utf-8")
    args = ["run", str(path), "--out", str(tmp_path / "run"), "--quiet", "--no-dashboard"]
    assert main([*args, "--cache", str(tmp_path / "routes.sqlite")]) == 0
    kpis = (tmp_path / "run" / "kpis.csv").read_text(encoding="utf-8")

    reference = fleet.load_scenario(ROOT / "experiments" / "default.yaml").with_changes(
        {
            "horizon_s": 4 * 3600,
            "warmup_s": 1800,
            "travel_model": "constant_speed",
            "traffic.enabled": False,
        }
    )
    run = fleet.run(reference, seed=scenario["seed"])
    assert run.kpi("throughput_per_h") > 0
    by_kpi = {line.split(",")[0]: line for line in kpis.splitlines()[1:]}
    assert float(by_kpi["throughput_per_h"].split(",")[1]) == pytest.approx(
        run.kpi("throughput_per_h"), rel=1e-12
    )


def test_public_api_of_the_import_package() -> None:
    import fleet.layout_import

    assert fleet.layout_import.__all__ == [
        "ImportMap",
        "ImportResult",
        "import_layout",
        "layout_text",
        "lif_document",
        "load_map",
        "read_lif_stations",
    ]


def test_the_readme_shows_the_import_in_three_commands(tmp_path: Path, monkeypatch) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("## A layout from a CAD drawing", 1)[1].split("\n## ", 1)[0]
    commands = [
        line.split("#")[0].split()[1:] for line in block.splitlines()
        if line.startswith("    .venv/bin/fleet ")
    ]  # fmt: skip
    assert [c[:2] for c in commands][:2] == [["layout", "import"], ["layout", "show"]]
    assert len(commands) == 3 and commands[2][0] == "run"
    imp, show, run = commands
    monkeypatch.chdir(ROOT)  # the paths are the repository's
    out = imp[imp.index("--out") + 1]
    assert main([*imp[:-1], str(tmp_path / "plant.yaml")]) == 0
    assert (tmp_path / "plant.yaml").read_text() == (ROOT / out).read_text()
    assert main([*show, "--out", str(tmp_path / "plant.html")]) == 0
    scenario = yaml.safe_load((ROOT / run[1]).read_text(encoding="utf-8"))
    assert (ROOT / run[1]).parent.joinpath(scenario["layout"]).resolve() == (ROOT / out).resolve()


def test_the_unit_from_the_drawings_header_and_a_map_that_contradicts_it(tmp_path: Path) -> None:
    spec = yaml.safe_load(MAP.read_text(encoding="utf-8"))
    assert spec.pop("unit") == "mm"
    (tmp_path / "no-unit.yaml").write_text(yaml.safe_dump(spec), encoding="utf-8")
    from_header = import_layout(DXF, map_path=tmp_path / "no-unit.yaml")  # $INSUNITS = 4, mm
    assert from_header.data == import_layout(DXF, map_path=MAP).data
    (tmp_path / "cm.yaml").write_text(yaml.safe_dump({**spec, "unit": "cm"}), encoding="utf-8")
    big = import_layout(DXF, map_path=tmp_path / "cm.yaml")
    assert big.layout.bounds == (0, 0, 600, 370)
    assert big.warnings == [f"{DXF}: the map's unit cm is used, though the drawing's header "
                            "($INSUNITS) says mm"]  # fmt: skip
