"""Nothing lost, nothing stale: results folders, leftovers of killed runs, resumed studies whose
inputs changed, unfinished study folders, closed pipes, and route keys that ignore labels.

The scenarios are tiny (two stations, the constant-speed model, an hour); references are fresh
runs of the same inputs in another folder, or hand-made folders.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml
from sim_cases import PAIR_LAYOUT, PAIR_SCENARIO

from fleet.cli import main
from fleet.files import MARKER, OutputError
from fleet.study.engine import Backend
from fleet.study.experiment import load_experiment
from fleet.study.runner import run_study


def _case(folder: Path, layout: dict[str, Any] | None = None, **changes: Any) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    data = copy.deepcopy(PAIR_SCENARIO)
    data.update(horizon_s=3600, warmup_s=0, **changes)
    (folder / "layout.yaml").write_text(yaml.safe_dump(layout or PAIR_LAYOUT, sort_keys=False))
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _run(path: Path, out: Path, *extra: str) -> int:
    cache = str(out.parent / "c.db")
    fixed = ["--out", str(out), "--quiet", "--no-dashboard", "--cache", cache]
    return main(["run", str(path), *fixed, *extra])


def _dead_pid() -> int:
    """The id of a process that has ended."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_run_replaces_only_its_own_folder(tmp_path: Path, capsys) -> None:
    path = _case(tmp_path / "in")
    out = tmp_path / "results" / "pair"
    assert _run(path, out) == 0
    assert (out / MARKER).read_text().splitlines()[0] == "run"
    first = (out / "kpis.csv").read_bytes()
    assert _run(path, out) == 0  # a results folder of a run is replaced by the next run
    assert (out / "kpis.csv").read_bytes() == first
    # a study may not take a run's folder, nor a run a study's
    (out.parent / "st.yaml").write_text(
        yaml.safe_dump({"study": {"name": "pair", "scenario": str(path), "replications": 1}})
    )
    with pytest.raises(OutputError, match="holds the results of a run, not of a study"):
        run_study(load_experiment(out.parent / "st.yaml"), Backend("serial"), out.parent)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [MARKER, "agv_intervals.parquet", "events.parquet", "kpis.csv", "route_table.csv",
         "routes.json", "run.json"]
    )  # fmt: skip


def test_a_dashboard_written_later_leaves_the_folder_a_runs(tmp_path: Path) -> None:
    """``fleet dashboard`` adds the page and the plotly.js it loads; the next run may still
    replace the folder."""
    path = _case(tmp_path / "in")
    out = tmp_path / "results" / "pair"
    assert _run(path, out) == 0
    assert main(["dashboard", str(out)]) == 0
    assert {"dashboard.html", "plotly.min.js"} <= {p.name for p in out.iterdir()}
    assert _run(path, out) == 0
    assert not {"dashboard.html", "plotly.min.js"} & {p.name for p in out.iterdir()}


def test_files_a_user_added_to_a_results_folder_are_never_removed(tmp_path: Path, capsys) -> None:
    path = _case(tmp_path / "in")
    out = tmp_path / "results" / "pair"
    assert _run(path, out) == 0
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert _run(path, out) == 2
    assert "pair: holds files fleet did not write (notes.txt)" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"
    # a study clears its runs/ on a new go: a user's file there stops it
    study = _study_files(tmp_path / "st")
    root = tmp_path / "st-results"
    run_study(load_experiment(study), Backend("serial"), root, cache_path=root / "c.db")
    (root / "pair-study" / "runs" / "my-run.json").write_text("{}")
    with pytest.raises(OutputError, match=r"holds files fleet did not write \(runs/my-run.json\)"):
        run_study(load_experiment(study), Backend("serial"), root, cache_path=root / "c.db")
    assert (root / "pair-study" / "runs" / "my-run.json").read_text() == "{}"


def test_folders_written_before_the_marker_are_still_ours(tmp_path: Path) -> None:
    path = _case(tmp_path / "in")
    out = tmp_path / "results" / "pair"
    assert _run(path, out) == 0
    (out / MARKER).unlink()  # as an older version wrote it: only its own files
    assert _run(path, out) == 0 and (out / MARKER).is_file()
    (out / MARKER).unlink()
    (out / "notes.txt").write_text("mine")
    assert _run(path, out) == 2 and (out / "notes.txt").read_text() == "mine"
    study = _study_files(tmp_path / "st")
    root = tmp_path / "st-results"
    run_study(load_experiment(study), Backend("serial"), root, cache_path=root / "c.db")
    (root / "pair-study" / MARKER).unlink()
    again = run_study(load_experiment(study), Backend("serial"), root, cache_path=root / "c.db")
    assert again.executed == 4 and (root / "pair-study" / MARKER).is_file()


def test_the_python_api_refuses_a_folder_it_did_not_write(tmp_path: Path) -> None:
    from fleet.commands.run import write_results

    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "data.csv").write_text("1,2\n")
    with pytest.raises(OutputError, match="not a results folder of fleet"):
        write_results(tmp_path / "mine", None, None, None, None)  # type: ignore[arg-type]
    assert (tmp_path / "mine" / "data.csv").read_text() == "1,2\n"


def test_leftovers_of_killed_runs_are_removed_by_the_next_run(tmp_path: Path) -> None:
    root = tmp_path / "results"
    dead, alive = _dead_pid(), os.getppid()
    for name in (f".pair.tmp-{dead}", f".other.old-{dead}", f".pair.tmp-{alive}"):
        (root / name / "sub").mkdir(parents=True)  # as a killed run leaves it: marked
        (root / name / MARKER).write_text("run\n")
    (root / f".empty.tmp-{dead}").mkdir()  # killed before it wrote its marker
    (root / f".notes.tmp-{dead}").mkdir()  # a user's folder of such a name: not ours, kept
    (root / f".notes.tmp-{dead}" / "draft.txt").write_text("mine")
    (root / ".hidden-notes").mkdir()  # not a name the commands write: kept
    assert _run(_case(tmp_path / "in"), root / "pair") == 0
    left = sorted(p.name for p in root.iterdir() if not p.name.startswith("c.db"))
    assert left == [".hidden-notes", f".notes.tmp-{dead}", f".pair.tmp-{alive}", "pair"]
    assert (root / f".notes.tmp-{dead}" / "draft.txt").read_text() == "mine"


def _study_files(folder: Path, replications: int = 2) -> Path:
    """A CSV-released pair scenario swept over two fleet sizes (``study.yaml`` in ``folder``)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "rel.csv").write_text("time_s\n" + "".join(f"{t}\n" for t in range(60, 3600, 240)))
    release = {"kind": "csv", "file": "rel.csv"}
    _case(folder, part_types={"box": {**PAIR_SCENARIO["part_types"]["box"], "release": release}})
    study = {
        "name": "pair-study",
        "scenario": "scenario.yaml",
        "sweep": {"fleet.agvs.rbk": [1, 2]},
        "replications": replications,
    }
    path = folder / "study.yaml"
    path.write_text(yaml.safe_dump({"study": study}, sort_keys=False))
    return path


def _fresh(path: Path, root: Path) -> pd.DataFrame:
    return run_study(load_experiment(path), Backend("serial"), root, cache_path=root / "c.db").runs


@pytest.mark.parametrize("edit", ["release-csv", "station-pose"])
def test_resume_never_keeps_runs_of_changed_input_files(tmp_path: Path, edit: str) -> None:
    path = _study_files(tmp_path / "in")
    root = tmp_path / "results"
    exp = load_experiment(path)
    first = run_study(exp, Backend("serial"), root, cache_path=root / "c.db")
    assert first.executed == 4
    if edit == "release-csv":  # the same file name, other release times
        (tmp_path / "in" / "rel.csv").write_text("time_s\n10\n20\n30\n")
    else:  # station B moved 5 m towards A
        layout = copy.deepcopy(PAIR_LAYOUT)
        layout["stations"][1]["pose"] = [30.0, 5.0, 0.0]
        (tmp_path / "in" / "layout.yaml").write_text(yaml.safe_dump(layout, sort_keys=False))
    again = run_study(
        load_experiment(path), Backend("serial"), root, resume=True, cache_path=root / "c.db"
    )
    assert (again.resumed, again.executed) == (0, 4)
    reference = _fresh(path, tmp_path / "fresh")
    pd.testing.assert_frame_equal(again.runs, reference)
    assert not again.runs.equals(first.runs)  # the kept runs would have been stale


def test_a_changed_study_killed_after_one_run_is_not_finished(tmp_path: Path, capsys) -> None:
    path = _study_files(tmp_path / "in")
    root = tmp_path / "results"
    run_study(load_experiment(path), Backend("serial"), root, cache_path=root / "c.db")
    folder = root / "pair-study"
    assert main(["compare", str(folder)]) == 0
    # the study changes (three replications), and its next go is stopped after one run
    study = yaml.safe_load(path.read_text())
    study["study"]["replications"] = 3
    path.write_text(yaml.safe_dump(study))

    def stop(record: Any) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(
            load_experiment(path), Backend("serial"), root, cache_path=root / "c.db", on_record=stop
        )
    left = sorted(p.name for p in folder.iterdir())
    assert left == [MARKER, "configs", "runs"]  # no table of the old go is left looking complete
    assert len(list((folder / "runs").glob("*.json"))) == 1
    capsys.readouterr()
    for command in ("compare", "dashboard"):
        assert main([command, str(folder)]) == 2
        err = capsys.readouterr().err.strip()
        assert err == (
            f"fleet {command}: error: {folder}: not a finished study (no study.json; 1 run files "
            "in runs/): run `fleet study FILE --resume` to finish it"
        )


def test_a_rejected_configuration_leaves_a_finished_study_finished(tmp_path: Path) -> None:
    from fleet.errors import InputFileError

    path = _study_files(tmp_path / "in")
    root = tmp_path / "results"
    run_study(load_experiment(path), Backend("serial"), root, cache_path=root / "c.db")
    folder = root / "pair-study"
    before = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    study = yaml.safe_load(path.read_text())
    study["study"]["sweep"]["fleet.agvs.rbk"] = [1, 2, 5000]  # 5000 AGVs: beyond the bound
    path.write_text(yaml.safe_dump(study))
    with pytest.raises(InputFileError, match=r"fleet.agvs.rbk=5000.*less than or equal to 1000"):
        run_study(load_experiment(path), Backend("serial"), root, cache_path=root / "c.db")
    after = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    assert after == before
    assert main(["compare", str(folder)]) == 0
    # a bad first go leaves no folder behind
    study["study"]["name"] = "other"
    path.write_text(yaml.safe_dump(study))
    with pytest.raises(InputFileError):
        run_study(load_experiment(path), Backend("serial"), root, cache_path=root / "c.db")
    assert not (root / "other").exists()


def test_compare_refuses_tables_that_do_not_match_their_runs(tmp_path: Path, capsys) -> None:
    path = _study_files(tmp_path / "in")
    root = tmp_path / "results"
    run_study(load_experiment(path), Backend("serial"), root, cache_path=root / "c.db")
    folder = root / "pair-study"
    record = json.loads((folder / "study.json").read_text())
    assert record["runs"] == sorted(p.name for p in (folder / "runs").glob("*.json"))
    (folder / "runs" / "c001-r001.json").unlink()
    assert main(["compare", str(folder)]) == 2
    assert "1 run files of its tables are missing (runs/c001-r001.json)" in capsys.readouterr().err
    run_study(load_experiment(path), Backend("serial"), root, cache_path=root / "c.db")
    runs = pd.read_parquet(folder / "runs.parquet")
    runs.loc[0, "throughput_per_h"] += 1.0  # a table edited by hand
    runs.to_parquet(folder / "runs.parquet", index=False)
    assert main(["compare", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "runs.parquet is not the table the study wrote" in err


def _fleet(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``fleet ARGS`` in a subprocess whose standard output is closed before it writes."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "fleet.cli", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # as `| head -0` does
    err = proc.stderr.read()
    return subprocess.CompletedProcess(proc.args, proc.wait(), "", err)


def test_a_closed_pipe_is_quiet_and_loses_nothing(tmp_path: Path) -> None:
    path = _study_files(tmp_path / "in", replications=1)
    done = _fleet("study", str(path), "--serial", "--no-progress", "--cache", "c.db", cwd=tmp_path)
    assert (done.returncode, done.stderr) == (0, "")
    assert (tmp_path / "results" / "pair-study" / "dashboard.html").is_file()
    assert (tmp_path / "results" / "pair-study" / "study.json").is_file()
    done = _fleet("run", str(path.with_name("scenario.yaml")), "--quiet", "--cache", "c.db",
                  cwd=tmp_path)  # fmt: skip
    assert (done.returncode, done.stderr) == (0, "")
    assert (tmp_path / "results" / "pair" / "dashboard.html").is_file()


SPARE = {"name": "spare", "pose": [12.0, 8.5, 0.0], "kind": "buffer"}
PRESS = {"name": "press-1", "kind": "machine", "polygon": [[18, 0.5], [22, 0.5], [22, 2], [18, 2]]}
OBSTACLE_LAYOUT: dict[str, Any] = {
    **PAIR_LAYOUT,
    "stations": [*PAIR_LAYOUT["stations"], SPARE],
    "obstacles": [PRESS],
}


def _route_keys(folder: Path, layout: dict[str, Any]) -> set[str]:
    from fleet.routes import route_tasks
    from fleet.scenario import load_scenario

    scenario = load_scenario(_case(folder, layout))
    tasks = route_tasks(scenario)
    assert all(len(t["world"].obstacles) == 2 for t in tasks.values())  # press and spare dock
    return set(tasks)


def test_labels_stay_out_of_the_route_keys(tmp_path: Path) -> None:
    keys = _route_keys(tmp_path / "a", OBSTACLE_LAYOUT)
    assert len(keys) == 2
    relabelled = copy.deepcopy(OBSTACLE_LAYOUT)
    relabelled["obstacles"][0].update(name="press-7", kind="fixture")
    relabelled["description"] = "the same floor, other labels"
    assert _route_keys(tmp_path / "b", relabelled) == keys
    relabelled["stations"][2]["name"] = "spare-9"  # kept out of the routes A-B under its name
    assert _route_keys(tmp_path / "b2", relabelled) == keys
    moved = copy.deepcopy(OBSTACLE_LAYOUT)
    moved["obstacles"][0]["polygon"] = [[18.01, 0.5], [22, 0.5], [22, 2], [18.01, 2]]
    assert not _route_keys(tmp_path / "c", moved) & keys  # 1 cm of geometry is a new route
