"""``fleet run``: the results folder of the contract, the KPI table, and clean failures."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from sim_cases import LINE_LAYOUT, LINE_SCENARIO, PAIR_LAYOUT, PAIR_SCENARIO, write_case

from fleet.cli import main
from fleet.sim import EVENT_COLUMNS, INTERVAL_COLUMNS

RESULT_FILES = {
    "events.parquet",
    "agv_intervals.parquet",
    "kpis.csv",
    "route_table.csv",
    "routes.json",
    "run.json",
    "dashboard.html",
    ".fleet-results",
    "plotly.min.js",
}


def test_run_writes_the_results_folder(tmp_path, capsys):
    path = write_case(tmp_path / "case", LINE_SCENARIO, LINE_LAYOUT, horizon_s=7200.0)
    out = tmp_path / "results" / "line"
    code = main(["run", str(path), "--out", str(out), "--quiet", "--cache", str(tmp_path / "c.db")])
    assert code == 0
    assert {p.name for p in out.iterdir()} == RESULT_FILES
    assert [p.name for p in out.parent.iterdir()] == ["line"]  # no temporary folder left
    events = pd.read_parquet(out / "events.parquet")
    intervals = pd.read_parquet(out / "agv_intervals.parquet")
    assert tuple(events.columns) == EVENT_COLUMNS
    assert tuple(intervals.columns) == INTERVAL_COLUMNS
    kpis = pd.read_csv(out / "kpis.csv")
    assert list(kpis.columns) == ["kpi", "value", "unit", "label"]
    table = pd.read_csv(out / "route_table.csv")
    for col in (
        "from_station",
        "to_station",
        "payload_kg",
        "time_s",
        "distance_m",
        "energy_j",
        "constant_speed_time_s",
        "status",
    ):
        assert col in table.columns
    routes = json.loads((out / "routes.json").read_text())
    assert len(routes["routes"]) == len(table)
    meta = json.loads((out / "run.json").read_text())
    assert meta["horizon_s"] == 7200.0 and meta["seed"] == LINE_SCENARIO["seed"]
    printed = capsys.readouterr().out
    throughput = kpis.set_index("kpi").loc["throughput_per_h", "value"]
    # written with three significant digits, beside its label and unit
    line = next(x for x in printed.splitlines() if x.rstrip().endswith("throughput_per_h"))
    assert line.split()[:3] == [
        "throughput",
        f"{throughput:.{3 - len(str(int(throughput)))}f}",
        "parts/h",
    ]
    requests = kpis.set_index("kpi").loc["requests", "value"]
    assert f" {round(requests)}  " in printed  # a count as an integer
    assert "analytic estimate" in printed

    # a second run replaces the folder (same content for the same seed)
    code = main(
        [
            "run",
            str(path),
            "--out",
            str(out),
            "--quiet",
            "--no-dashboard",
            "--cache",
            str(tmp_path / "c.db"),
        ]
    )
    assert code == 0
    assert not {"dashboard.html", "plotly.min.js"} & {p.name for p in out.iterdir()}
    pd.testing.assert_frame_equal(pd.read_parquet(out / "events.parquet"), events)


@pytest.mark.parametrize(
    ("changes", "layout", "message"),
    [
        (
            {"part_types__box__routing": [{"station": "M7", "time": 30}]},
            PAIR_LAYOUT,
            "part_types.box.routing[0].station: unknown station 'M7'",
        ),
        ({"part_types__box__mass_kg": 900}, PAIR_LAYOUT, "exceeds the maximum payload"),
        (
            {"part_types__box__release": {"kind": "poisson", "rate_per_h": -5}},
            PAIR_LAYOUT,
            "part_types.box.release.rate_per_h",
        ),
        ({"part_types__box__sink": "C"}, "enclosed", "station 'C' cannot be reached"),
    ],
)
def test_bad_input_fails_cleanly(tmp_path, capsys, changes, layout, message):
    from test_routes import ENCLOSED_LAYOUT

    layout_data = ENCLOSED_LAYOUT if layout == "enclosed" else layout
    path = write_case(tmp_path / "case", PAIR_SCENARIO, layout_data, **changes)
    results = tmp_path / "results"
    code = main(
        [
            "run",
            str(path),
            "--out",
            str(results / "pair"),
            "--quiet",
            "--cache",
            str(tmp_path / "c.db"),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not results.exists() or list(results.iterdir()) == []


def test_failure_while_writing_leaves_the_previous_results(tmp_path, monkeypatch):
    from fleet.commands import run as run_module

    path = write_case(tmp_path / "case", PAIR_SCENARIO, PAIR_LAYOUT, horizon_s=7200.0)
    out = tmp_path / "results" / "pair"
    args = ["run", str(path), "--out", str(out), "--quiet", "--no-dashboard"]
    args += ["--cache", str(tmp_path / "c.db")]
    assert main(args) == 0
    before = sorted(p.name for p in out.iterdir())

    def broken(self, *a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(pd.DataFrame, "to_csv", broken)
    with pytest.raises(OSError):
        run_module.run_command(run_module_args(args))
    assert sorted(p.name for p in out.iterdir()) == before
    assert [p.name for p in out.parent.iterdir()] == ["pair"]


def run_module_args(argv):
    from fleet.cli import build_parser

    return build_parser().parse_args(argv)
