"""Bad inputs to ``fleet layout``: exit code 2, one line naming the file, the layer or entity and
what is wrong, nothing written. ``docs/import.md`` lists the cases by their id."""

from __future__ import annotations

import copy
import hashlib
import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from dxf_cases import MAP, build_plan, write_case

from fleet.cli import main

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "import.md"
CELL = ROOT / "layouts" / "fmc-cell.yaml"


def _import(doc_edit: Callable[[Any], None] | None = None, map_edit=None, *extra: str):
    """A ``fleet layout import`` case of the test drawing, edited."""

    def setup(tmp: Path) -> list[str]:
        doc = build_plan()
        if doc_edit is not None:
            doc_edit(doc)
        data = copy.deepcopy(MAP)
        if map_edit is not None:
            map_edit(data)
        dxf, map_path = write_case(tmp, doc, data)
        return ["layout", "import", str(dxf), "--map", str(map_path),
                "--out", str(tmp / "plant.yaml"), *extra]  # fmt: skip

    return setup


def _station(x: float, y: float, name: str, rotation: float = 0.0) -> Callable[[Any], None]:
    def edit(doc: Any) -> None:
        ref = doc.modelspace().add_blockref(
            "STATION", (x * 100, y * 100), dxfattribs={"layer": "STATIONS", "rotation": rotation}
        )
        ref.add_auto_attribs({"NAME": name})

    return edit


def _open_machine(doc: Any) -> None:
    doc.modelspace().add_lwpolyline(
        [(2000, 2000), (2300, 2000), (2300, 2200), (2000, 2210)], dxfattribs={"layer": "MACHINES"}
    )


def _open_floor(doc: Any) -> None:
    msp = doc.modelspace()
    for e in list(msp.query("LWPOLYLINE[layer=='FLOOR']")):
        e.closed = False


def _lif(version: str = "1.0.0", **station: Any) -> Callable[[Path], list[str]]:
    def setup(tmp: Path) -> list[str]:
        st = {"stationId": "M1-in", "interactionNodeIds": ["n1"],
              "stationPosition": {"x": 15.275, "y": 22.5, "theta": 3.14159}, **station}  # fmt: skip
        node = {"nodeId": "n1", "nodePosition": {"x": 15.275, "y": 22.5},
                "vehicleTypeNodeProperties": [{"vehicleTypeId": "rbk"}]}  # fmt: skip
        doc = {
            "metaInformation": {"projectIdentification": "p", "creator": "c",
                                "exportTimestamp": "2026-01-01T00:00:00Z", "lifVersion": version},
            "layouts": [{"layoutId": "L", "layoutVersion": "1", "nodes": [node], "edges": [],
                         "stations": [st]}],
        }  # fmt: skip
        (tmp / "stations.lif.json").write_text(json.dumps(doc))
        return ["layout", "import", str(CELL), "--stations", str(tmp / "stations.lif.json"),
                "--out", str(tmp / "plant.yaml")]  # fmt: skip

    return setup


def _hand_written(tmp: Path) -> list[str]:
    (tmp / "plant.yaml").write_text("name: mine\nbounds: [0, 0, 10, 10]\n")
    return _import()(tmp)


def _garbage(tmp: Path) -> list[str]:
    argv = _import()(tmp)
    (tmp / "plan.dxf").write_text("this is no drawing\n")
    return argv


def _no_map(tmp: Path) -> list[str]:
    argv = _import()(tmp)
    return argv[:3] + argv[5:]


@dataclass(frozen=True)
class Case:
    id: str
    setup: Callable[[Path], list[str]]
    expect: str


def _drop(key: str) -> Callable[[dict[str, Any]], None]:
    return lambda m: m.pop(key)


CASES = [
    Case("missing-layer", _import(map_edit=lambda m: m["obstacles"].append(
        {"layer": "RACKS", "kind": "rack"})),
         r"plan.dxf: layer RACKS: not in the drawing \(the map .*plan.map.yaml names it at "
         r"obstacles\[3\].layer"),
    Case("open-machine", _import(_open_machine),
         r"plan.dxf: LWPOLYLINE \w+ on layer MACHINES: an open LWPOLYLINE on a layer of machines: "
         r"a machine must be a closed outline \(its ends are 2.1 m apart\)"),
    Case("station-outside", _import(_station(50, 5, "far")),
         r"plan.dxf: INSERT \w+ on layer STATIONS: station 'far' at \(50, 5\) m lies outside the "
         r"floor \[0, 0, 40, 35\]"),
    Case("station-outside-outline", _import(_station(35, 30, "corner")),
         r"plan.dxf: INSERT \w+ on layer STATIONS: station 'corner' at \(35, 30\) m lies outside "
         r"the floor outline"),
    Case("station-not-free", _import(_station(12, 12.5, "near")),
         r"plan.dxf: INSERT \w+ on layer STATIONS: stations\[\d\] \(near\): the docked footprint "
         r"of vehicle 'rbk' hits 'stadium'"),
    Case("no-unit", _import(map_edit=_drop("unit")),
         r"plan.dxf: \$INSUNITS: the drawing's unit is not given .* add e.g. 'unit: mm'"),
    Case("not-a-drawing", _garbage, r"plan.dxf: not a readable DXF file"),
    Case("no-map", _no_map, r"plan.dxf: a DXF drawing needs a map file: give --map FILE"),
    Case("floor-open", _import(_open_floor),
         r"plan.dxf: layer FLOOR: the floor layer must hold exactly one closed outline, found 0 "
         r"\(LWPOLYLINE \w+ on layer FLOOR is not closed\)"),
    Case("wall-without-width",
         _import(map_edit=lambda m: m["obstacles"][2].pop("thickness_m")),
         r"plan.dxf: LINE \w+ on layer WALLS: an open line on a wall layer without a width"),
    Case("map-unknown-key", _import(map_edit=lambda m: m.update(layers={})),
         r"plan.map.yaml: layers: unknown key"),
    Case("map-unknown-kind", _import(map_edit=lambda m: m["obstacles"][0].update(kind="robot")),
         r"plan.map.yaml: obstacles\[0\].kind: input should be 'machine'"),
    Case("lif-version", _lif("2.0.0"),
         r"stations.lif.json: metaInformation.lifVersion: LIF version '2.0.0': this reads LIF "
         r"1.0 files"),
    Case("lif-no-kind", _lif(),
         r"stations.lif.json: layouts\[L\].stations\[0\] \(M1-in\): no kind: LIF has none"),
    Case("lif-unknown-node", _lif(interactionNodeIds=["n9"], stationDescription="buffer"),
         r"interactionNodeIds\[0\]: no node with nodeId 'n9' in the layout"),
    Case("lif-missing-field", _lif(stationId=None, stationDescription="buffer"),
         r"stations.lif.json: layouts\[0\].stations\[0\].stationId: input should be a valid "
         r"string"),
    Case("out-hand-written", _hand_written,
         r"--out .*plant.yaml: exists and was not written by fleet layout import; nothing written"),
]  # fmt: skip


def _snapshot(root: Path) -> dict[str, str]:
    out = {}
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root).as_posix()
        out[rel] = "dir" if path.is_dir() else hashlib.sha256(path.read_bytes()).hexdigest()
    return out


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    argv = case.setup(tmp_path)
    before = _snapshot(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"fleet layout {argv[1]}: error: "), lines[0]
    assert re.search(case.expect, lines[0]), lines[0]
    assert _snapshot(tmp_path) == before  # nothing written


def test_the_good_drawing_imports(tmp_path: Path, capsys) -> None:
    """The cases above break one thing each of a drawing that imports."""
    argv = _import()(tmp_path)
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "warning: " in out and "wall gap of 0.3 m" in out
    assert yaml.safe_load((tmp_path / "plant.yaml").read_text())["name"] == "test-plan"


def test_the_docs_list_every_case() -> None:
    text = DOC.read_text(encoding="utf-8").split("## Bad input", 1)[1]
    listed = set(re.findall(r"^\| `([a-z0-9-]+)` \|", text, re.M))
    assert listed == {c.id for c in CASES}
