"""Bad inputs to every command: exit code 2, one line naming what is wrong, nothing on disk changed.

Each case writes a tiny scenario (a two-station floor, the constant-speed model, an hour) into a
fresh folder, breaks one thing, runs the command in this process and checks: the exit code, that
standard error is exactly one line holding the expected words (no traceback), and that every file
and folder under the case's folder is as it was before the command ran. ``docs/bad-inputs.md``
lists these cases by their id (a test keeps the two in step).
"""

from __future__ import annotations

import copy
import hashlib
import re
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from sim_cases import PAIR_LAYOUT, PAIR_SCENARIO

from fleet.cli import main

DOC = Path(__file__).resolve().parents[2] / "docs" / "bad-inputs.md"


def _scenario(**changes: Any) -> dict[str, Any]:
    """The pair scenario for an hour, with ``changes`` (``a__b`` for a nested key)."""
    data = copy.deepcopy(PAIR_SCENARIO)
    data.update(horizon_s=3600, warmup_s=0)
    for key, value in changes.items():
        *parents, last = key.split("__")
        node = data
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    return data


def _write(folder: Path, scenario: dict[str, Any], layout: dict[str, Any] | None = None) -> Path:
    (folder / "layout.yaml").write_text(yaml.safe_dump(layout or PAIR_LAYOUT, sort_keys=False))
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return path


def _run(**changes: Any) -> Callable[[Path], list[str]]:
    """A ``fleet run`` case of a changed scenario."""

    def setup(tmp: Path) -> list[str]:
        return ["run", str(_write(tmp, _scenario(**changes))), "--quiet", "--no-dashboard"]

    return setup


def _run_text(edit: Callable[[str], str], layout: dict[str, Any] | None = None):
    """A ``fleet run`` case whose scenario text is edited (for what YAML dumping cannot write)."""

    def setup(tmp: Path) -> list[str]:
        path = _write(tmp, _scenario(), layout)
        path.write_text(edit(path.read_text()))
        return ["run", str(path), "--quiet", "--no-dashboard"]

    return setup


def _bench_traffic(*args: str, **changes: Any) -> Callable[[Path], list[str]]:
    """A ``fleet bench traffic`` case of a changed scenario."""

    def setup(tmp: Path) -> list[str]:
        scenario = str(_write(tmp, _scenario(**changes)))
        return ["bench", "traffic", "--scenario", scenario, "--cache", f"{tmp}/c.db", *args]

    return setup


def _run_args(*args: str, before: Callable[[Path], None] | None = None):
    """A ``fleet run`` case of the good scenario with bad options (``{tmp}`` is the folder)."""

    def setup(tmp: Path) -> list[str]:
        if before is not None:
            before(tmp)
        path = _write(tmp, _scenario())
        return ["run", str(path), "--quiet", "--no-dashboard", *(a.format(tmp=tmp) for a in args)]

    return setup


def _user_folder(tmp: Path) -> None:
    (tmp / "victim" / "sub").mkdir(parents=True)
    (tmp / "victim" / "thesis.txt").write_text("three years of work")


def _user_file(tmp: Path) -> None:
    (tmp / "notes.txt").write_text("keep me")


def _csv(content: str) -> Callable[[Path], list[str]]:
    def setup(tmp: Path) -> list[str]:
        (tmp / "rel.csv").write_text(content)
        data = _scenario(part_types__box__release={"kind": "csv", "file": "rel.csv"})
        return ["run", str(_write(tmp, data)), "--quiet", "--no-dashboard"]

    return setup


def _layout(**station_a: Any) -> Callable[[Path], list[str]]:
    def setup(tmp: Path) -> list[str]:
        layout = copy.deepcopy(PAIR_LAYOUT)
        layout["stations"][0].update(station_a)
        return ["run", str(_write(tmp, _scenario(), layout)), "--quiet", "--no-dashboard"]

    return setup


def _vehicles(text: str) -> Callable[[Path], list[str]]:
    def setup(tmp: Path) -> list[str]:
        (tmp / "vehicles.yaml").write_text(text)
        data = _scenario(fleet__vehicles_file="vehicles.yaml")
        return ["run", str(_write(tmp, data)), "--quiet", "--no-dashboard"]

    return setup


def _study(*args: str, before: Callable[[Path], None] | None = None, **changes: Any):
    """A ``fleet study`` case: two fleet sizes × 2 replications of the pair scenario."""

    def setup(tmp: Path) -> list[str]:
        if before is not None:
            before(tmp)
        _write(tmp, _scenario())
        study: dict[str, Any] = {
            "name": "pair-study",
            "scenario": "scenario.yaml",
            "sweep": {"fleet.agvs.rbk": [1, 2]},
            "replications": 2,
        }
        study.update(changes)
        path = tmp / "study.yaml"
        path.write_text(yaml.safe_dump({"study": study}, sort_keys=False))
        where = [] if "--workers" in args else ["--serial"]
        fixed = [*where, "--no-progress", "--no-dashboard", "--results", str(tmp / "results")]
        return ["study", str(path), *fixed, *(a.format(tmp=tmp) for a in args)]

    return setup


def _plan(*args: str, before: Callable[[Path], None] | None = None):
    def setup(tmp: Path) -> list[str]:
        if before is not None:
            before(tmp)
        (tmp / "layout.yaml").write_text(yaml.safe_dump(PAIR_LAYOUT, sort_keys=False))
        return ["plan", *(a.format(tmp=tmp) for a in args)]

    return setup


def _corrupt_intervals(tmp: Path) -> list[str]:
    path = _write(tmp, _scenario(travel_model="dynamic"))
    (tmp / "run").mkdir()
    (tmp / "run" / "agv_intervals.parquet").write_bytes(b"not parquet at all")
    return ["check-traffic", str(path), "--results", str(tmp / "run")]


def _unfinished_study(command: str) -> Callable[[Path], list[str]]:
    """A study folder with run files and tables but no record of a finished go."""

    def setup(tmp: Path) -> list[str]:
        folder = tmp / "results" / "half"
        (folder / "runs").mkdir(parents=True)
        (folder / ".fleet-results").write_text("study\n")
        (folder / "runs" / "c000-r000.json").write_text("{}")
        (folder / "runs.parquet").write_bytes(b"old")
        (folder / "summary.parquet").write_bytes(b"old")
        return [command, str(folder)]

    return setup


@dataclass(frozen=True)
class Case:
    id: str
    setup: Callable[[Path], list[str]]
    expect: str  # words the one-line message must hold (a regular expression)


CASES = [
    # -- data loss: output folders and paths --------------------------------------------------
    Case("out-user-folder", _run_args("--out", "{tmp}/victim", before=_user_folder),
         r"victim: not empty and not a results folder of fleet \(holds sub, thesis.txt"),
    Case("out-file", _run_args("--out", "{tmp}/notes.txt", before=_user_file),
         r"notes.txt: exists and is not a folder"),
    Case("out-working-folder", _run_args("--out", "."), r"--out \.: is the working folder"),
    Case("out-under-file", _run_args("--out", "{tmp}/notes.txt/run", before=_user_file),
         r"notes.txt is a file, not a folder"),
    Case("cache-folder", _run_args("--cache", "{tmp}", before=None), r"--cache .*: is a folder"),
    Case("cache-under-file", _run_args("--cache", "{tmp}/notes.txt/c.db", before=_user_file),
         r"--cache .*notes.txt is a file, not a folder"),
    Case("name-dot", _run(name="."), r"name: .*single folder name"),
    Case("name-up", _run(name="../../x"), r"name: .*single folder name"),
    Case("study-name-up", _study(name="../../x"), r"study.name: .*single folder name"),
    Case("study-results-under-file", _study("--results", "{tmp}/notes.txt", before=_user_file),
         r"study folder .*notes.txt is a file, not a folder"),
    Case("study-into-user-folder", _study(before=lambda t: _user_folder(t / "results"),
                                          name="victim"),
         r"study folder .*victim: not empty and not a results folder"),
    Case("read-only-out", _run_args("--out", "/sys/fleet-results"),
         r"--out /sys/fleet-results: cannot write into /sys"),
    Case("read-only-cache", _run_args("--cache", "/sys/routes.sqlite"),
         r"--cache /sys/routes.sqlite: cannot write into /sys"),
    Case("read-only-results", _study("--results", "/sys"), r"study folder /sys/pair-study: cannot"),
    Case("read-only-json", _plan("--start", "1,2,0", "--goal", "10,2", "--json", "/sys/p.json"),
         r"--json /sys/p.json: cannot write into /sys"),
    Case("plan-json-under-file",
         _plan("--start", "1,2,0", "--goal", "10,2", "--json", "{tmp}/notes.txt/p.json",
               before=_user_file), r"--json .*notes.txt is a file, not a folder"),
    Case("plan-html-folder",
         _plan("--start", "1,2,0", "--goal", "10,2", "--json", "{tmp}/p.json", "--html", "{tmp}"),
         r"--html .*: is a folder"),
    # -- hangs and nonsense ----------------------------------------------------------------------
    Case("horizon-inf", _run(horizon_s=float("inf")), r"horizon_s: input should be a finite"),
    Case("horizon-1e12", _run(horizon_s=1e12),
         r"horizon_s: input should be less than or equal to 31536000 \(a year"),
    Case("rate-inf", _run(part_types__box__release={"kind": "poisson", "rate_per_h": float("inf")}),
         r"rate_per_h: input should be a finite number"),
    Case("interval-1e-6",
         _run(part_types__box__release={"kind": "interval", "interval_s": 1e-6}),
         r"interval_s: input should be greater than or equal to 1"),
    Case("too-many-parts",
         _run(horizon_s=3e7, part_types__box__release={"kind": "poisson", "rate_per_h": 3000}),
         r"ask for about 2.5e\+07 parts; at most 1,000,000 per run"),
    Case("warmup-horizon", _run(horizon_s=7200, warmup_s=7200),
         r"warmup_s: must be shorter than the horizon \(horizon_s: 7200 s\)"),
    Case("bench-hours-warmup", _bench_traffic("--hours", "2", horizon_s=86400, warmup_s=7200),
         r"scenario.yaml: warmup_s: must be shorter than the horizon \(--hours 2: 7200 s\)"),
    Case("load-time-inf", _run(fleet__load_time_s=float("inf")),
         r"fleet.load_time_s: input should be a finite number"),
    Case("traffic-step-1e-9", _run(travel_model="dynamic", traffic={"step_s": 1e-9}),
         r"traffic.step_s: input should be greater than or equal to 0.01"),
    Case("time-limit-negative", _run(route_settings={"time_limit_s": -1}),
         r"route_settings.time_limit_s: must lie in \[0.001, 3600\], got -1"),
    Case("uptime-1e-6",
         _run(machines={"M1": {"input_station": "B", "breakdowns": {
             "uptime": {"dist": "exponential", "mean_s": 1e-6},
             "repair": {"dist": "exponential", "mean_s": 60}}}}),
         r"machines.M1.breakdowns: uptime must have a mean of at least 1 s \(got 1e-06 s\)"),
    Case("study-replications-1e9", _study(replications=10**9),
         r"study.replications: input should be less than or equal to 10000"),
    Case("study-replications-float", _study(replications=2.0),
         r"study.replications: input should be a valid integer"),
    # -- one line instead of a traceback --------------------------------------------------------
    Case("seed-negative-option", _run_args("--seed", "-1"), r"--seed: must be an integer from 0"),
    Case("seed-negative-yaml", _run(seed=-3), r"seed: input should be greater than or equal to 0"),
    Case("study-seed-negative", _study(seed=-4), r"study.seed: input should be greater than or"),
    Case("pose-nan", _layout(pose=[5.0, float("nan"), 0.0]),
         r"stations\[0\] \(A\).pose\[1\]: input should be a finite number"),
    Case("workers-zero", _run_args("--workers", "0"), r"--workers must be >= 1, got 0"),
    Case("study-workers-zero", _study("--workers", "0"), r"--workers must be >= 1, got 0"),
    Case("check-traffic-corrupt", _corrupt_intervals,
         r"agv_intervals.parquet: not a readable Parquet file of AGV intervals"),
    Case("compare-unfinished", _unfinished_study("compare"),
         r"half: not a finished study \(no study.json; 1 run files in runs/\)"),
    Case("dashboard-unfinished", _unfinished_study("dashboard"), r"half: not a finished study"),
    # -- silent surprises -------------------------------------------------------------------------
    Case("horizon-bool", _run(horizon_s=True), r"horizon_s: must be a number, not true/false"),
    Case("agvs-bool", _run(fleet__agvs={"rbk": True}),
         r"fleet.agvs.rbk: must be a number, not true/false"),
    Case("rate-string",
         _run(part_types__box__release={"kind": "poisson", "rate_per_h": "22"}),
         r"rate_per_h: must be a number, not a string"),
    Case("csv-empty", _csv(""), r"release.file: .*rel.csv holds no release times"),
    Case("csv-inf", _csv("time_s\n10\ninf\n"), r"rel.csv row 2: time inf is not a finite time"),
    Case("duplicate-top-key", _run_text(lambda t: t + "horizon_s: 7200\n"),
         r"horizon_s: duplicate key on line \d+ \(first on line \d+\)"),
    Case("duplicate-part-type",
         _run_text(lambda t: t.replace("part_types:\n", "part_types:\n  box: {}\n", 1)),
         r"box: duplicate key on line \d+ \(first on line \d+\)"),
    Case("duplicate-machine",
         _run_text(lambda t: t + "machines:\n  M1: {input_station: A}\n  M1: {input_station: B}\n"),
         r"M1: duplicate key on line"),
    Case("duplicate-vehicle-type", _vehicles("vehicles:\n  rbk: {}\n  rbk: {mass_kg: 1}\n"),
         r"vehicles.yaml: rbk: duplicate key on line 3 \(first on line 2\)"),
    Case("plan-layout-with-start",
         _plan("--layout", "{tmp}/layout.yaml", "--from", "A", "--to", "B", "--start", "1,2,0",
               "--json", "{tmp}/p.json"), r"--start: free-form options"),
    Case("plan-free-with-from",
         _plan("--start", "1,2,0", "--goal", "10,2", "--from", "A", "--json", "{tmp}/p.json"),
         r"--from: layout-form options; they need --layout"),
]  # fmt: skip


def _writable(folder: Path) -> bool:
    try:
        with tempfile.NamedTemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def _snapshot(root: Path) -> dict[str, str]:
    """Every path under ``root`` with its content hash ("dir" for folders)."""
    out = {}
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root).as_posix()
        out[rel] = "dir" if path.is_dir() else hashlib.sha256(path.read_bytes()).hexdigest()
    return out


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, monkeypatch, capsys) -> None:
    if case.id.startswith("read-only") and (not Path("/sys").is_dir() or _writable(Path("/sys"))):
        pytest.skip("needs a folder this user cannot write: /sys (Linux), not writable")
    monkeypatch.chdir(tmp_path)
    argv = case.setup(tmp_path)
    (tmp_path / ".cache").mkdir(exist_ok=True)  # the default cache's folder, made beforehand
    before = _snapshot(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"fleet {argv[0]}: error: "), lines[0]
    assert re.search(case.expect, lines[0]), lines[0]
    assert _snapshot(tmp_path) == before  # nothing written, nothing removed


def test_the_docs_list_every_case() -> None:
    listed = set(re.findall(r"^\| `([a-z0-9-]+)` \|", DOC.read_text(encoding="utf-8"), re.M))
    assert listed == {c.id for c in CASES}
