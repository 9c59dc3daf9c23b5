"""The notebook API: the README's example runs, and changed scenarios are validated like files."""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml

import fleet
from fleet.cli import main
from fleet.errors import InputFileError

ROOT = Path(__file__).resolve().parents[2]


def readme_python() -> str:
    """The README's Python example (its one ```python block)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)
    assert len(blocks) == 1, "the README holds one Python example"
    return blocks[0]


@pytest.fixture
def repo_copy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The shipped experiments, layouts and vehicles in a fresh folder, made the working dir."""
    for name in ("experiments", "layouts", "vehicles"):
        shutil.copytree(ROOT / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_readme_example_runs(repo_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    space: dict[str, Any] = {}
    exec(compile(readme_python(), "README.md", "exec"), space)
    run, summary = space["run"], space["summary"]
    # throughput: the exits after warm-up in the event log over the KPI window (hand count)
    spec = run.scenario.spec
    assert spec.fleet.agvs == {"rbk": 4} and spec.horizon_s == 4 * 3600
    events = run.events
    exits = events[(events["event"] == "exit") & (events["time_s"] >= spec.warmup_s)]
    expected = len(exits) / ((spec.horizon_s - spec.warmup_s) / 3600.0)
    assert space["throughput"] == pytest.approx(expected, rel=1e-12)
    # the state hours add up to the AGVs times the simulated time
    assert space["hours"].sum() == pytest.approx(
        (run.intervals["end_s"] - run.intervals["start_s"]).sum() / 3600.0
    )
    saved = pd.read_csv(space["folder"] / "kpis.csv").set_index("kpi")
    assert saved.loc["throughput_per_h", "value"] == pytest.approx(expected, rel=1e-12)
    assert (space["folder"] / "dashboard.html").is_file()
    assert "throughput" in capsys.readouterr().out
    # the study: two configurations, two replications, its summary from its runs table
    runs = space["result"].runs
    assert sorted(runs["fleet.agvs.rbk"].unique()) == [3, 4] and len(runs) == 4
    means = runs.groupby("configuration")["throughput_per_h"].mean()
    rows = summary[summary["kpi"] == "throughput_per_h"].set_index("configuration")
    assert rows["mean"].tolist() == pytest.approx(means.tolist(), rel=1e-12)
    assert (repo_copy / "results" / "fleet-size-quick" / "summary.csv").is_file()


def test_changes_equal_the_same_edit_of_the_file(repo_copy: Path) -> None:
    base = fleet.load_scenario("experiments/default.yaml")
    changed = base.with_changes({"fleet.agvs.rbk": 8, "machines.M1.input_buffer": 4})
    raw = yaml.safe_load(Path("experiments/default.yaml").read_text(encoding="utf-8"))
    raw["fleet"]["agvs"]["rbk"] = 8
    raw["machines"]["M1"]["input_buffer"] = 4
    Path("experiments/edited.yaml").write_text(yaml.safe_dump(raw), encoding="utf-8")
    edited = fleet.load_scenario("experiments/edited.yaml")
    assert changed.spec.model_dump() == edited.spec.model_dump()
    assert changed.name == base.name == "fmc-default"
    assert len(changed.agvs()) == 8 and len(base.agvs()) == 6  # the original is unchanged
    # from a mapping: the same scenario as from its file
    mapping = fleet.load_scenario(raw, folder="experiments")
    assert mapping.spec.model_dump() == edited.spec.model_dump()


@pytest.mark.parametrize(
    ("changes", "key", "reason"),
    [
        ({"fleet.agvz.rbk": 3}, "fleet.agvz.rbk", "no such key"),
        ({"fleet.agvs.rbk": -1}, "fleet.agvs.rbk", "greater than or equal to 0"),
        ({"travel_model": "teleport"}, "travel_model", "constant_speed"),
        ({"machines.M1.input_station": "nowhere"}, "machines.M1.input_station", "nowhere"),
    ],
)
def test_changes_are_validated_like_the_file(
    repo_copy: Path, changes: dict[str, Any], key: str, reason: str
) -> None:
    base = fleet.load_scenario("experiments/default.yaml")
    with pytest.raises(InputFileError) as caught:
        base.with_changes(changes)
    assert caught.value.key == key and reason in caught.value.reason
    assert "experiments/default.yaml" in str(caught.value)


def test_study_changes_are_validated(repo_copy: Path) -> None:
    study = fleet.load_study("experiments/fleet-size.yaml")
    assert study.configurations["fleet.agvs.rbk"].tolist() == [2, 3, 4, 6]
    two = study.with_changes({"sweep": {"dispatching": ["nearest_vehicle", "assignment"]}})
    assert two.configurations["label"].tolist() == [
        "dispatching=nearest_vehicle",
        "dispatching=assignment",
    ]
    with pytest.raises(InputFileError) as caught:
        study.with_changes({"sweep": {"fleet.agvz.rbk": [1]}})
    assert caught.value.key == "sweep.fleet.agvz.rbk"
    inline = fleet.load_study(
        {"scenario": "default.yaml", "replications": 1, "sweep": {"fleet.agvs.rbk": [1]}},
        folder="experiments",
    )
    assert inline.experiment.n_runs == 1


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    from importlib.metadata import version

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"fleet {version('agv-fleet-sim')}"
