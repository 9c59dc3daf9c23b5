"""Studies: sweep expansion, seeds, confidence intervals, execution backends, resume, bad input."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from scipy import stats
from study_cases import line_study

from fleet.errors import InputFileError
from fleet.study.compare import compare_configurations
from fleet.study.experiment import load_experiment, replication_seed
from fleet.study.stats import mean_ci, paired_difference_ci, welch_difference_ci

# --- confidence intervals ---------------------------------------------------------------------


def test_mean_ci_covers_known_mean_about_95_percent() -> None:
    # 2000 seeded repetitions of n = 5 normal samples of known mean 7: the t interval is exact
    # for normal data, so the hit count is Binomial(2000, 0.95); accept a 4-sigma band.
    rng = np.random.default_rng(12345)
    reps, n = 2000, 5
    normal_hits = sum(mean_ci(rng.normal(7.0, 2.0, n)).contains(7.0) for _ in range(reps))
    sigma = np.sqrt(0.95 * 0.05 / reps)
    assert abs(normal_hits / reps - 0.95) < 4 * sigma
    # A second, independent reference: the interval equals scipy's t.interval.
    x = rng.normal(0.0, 1.0, 8)
    lo, hi = stats.t.interval(0.95, 7, loc=x.mean(), scale=stats.sem(x))
    ci = mean_ci(x)
    assert ci.low == pytest.approx(lo) and ci.high == pytest.approx(hi)


def test_paired_ci_uses_common_random_numbers() -> None:
    # b = a + 1 + small noise: the paired interval is narrow and excludes zero while the
    # unpaired Welch interval (dominated by the spread of a) does not.
    rng = np.random.default_rng(7)
    a = rng.normal(100.0, 10.0, 10)
    b = a + 1.0 + rng.normal(0.0, 0.1, 10)
    paired = paired_difference_ci(b, a)
    welch = welch_difference_ci(b, a)
    assert paired.contains(1.0) and paired.excludes_zero()
    assert welch.contains(0.0)
    # Welch's dof lies between min(n) - 1 and n_a + n_b - 2.
    assert 9 <= welch.dof <= 18


def test_ci_edge_cases() -> None:
    assert np.isnan(mean_ci([3.0]).low)
    ci = mean_ci([2.0, 2.0, 2.0])
    assert (ci.low, ci.high) == (2.0, 2.0)
    assert mean_ci([1.0, np.nan, 3.0]).n == 2


# --- study files -------------------------------------------------------------------------------


def _scenario(layout: str = "line.yaml") -> dict[str, Any]:
    return {
        "name": "line",
        "layout": layout,
        "fleet": {"agvs": {"rbk": 1}, "home_stations": ["A"], "load_time_s": 5, "unload_time_s": 5},
        "part_types": {
            "box": {
                "mass_kg": 50,
                "source": "A",
                "sink": "B",
                "release": {"kind": "poisson", "rate_per_h": 30},
            },
        },
        "dispatching": "nearest_vehicle",
        "horizon_s": 3600,
        "warmup_s": 0,
        "travel_model": "constant_speed",
    }


def _write_study(tmp: Path, study: dict[str, Any], name: str = "s.yaml") -> Path:
    (tmp / "base.yaml").write_text(yaml.safe_dump(_scenario()))
    path = tmp / name
    path.write_text(yaml.safe_dump({"study": {"scenario": "base.yaml", **study}}, sort_keys=False))
    return path


def test_grid_expansion_and_common_random_numbers(tmp_path: Path) -> None:
    path = _write_study(
        tmp_path,
        {
            "sweep": {
                "fleet.agvs.rbk": [1, 2, 3],
                "part_types.box.release.rate_per_h": [10.0, 20.0],
                "layout": ["line.yaml", "other/line-b.yaml"],
            },
            "set": {"constant_speed.speed_mps": 1.0},
            "replications": 4,
            "seed": 99,
            "horizon_s": 1800,
        },
    )
    exp = load_experiment(path)
    assert len(exp.configurations) == 12 and exp.n_runs == 48
    # Last key fastest, every combination once.
    combos = [tuple(v for _, v in c.values) for c in exp.configurations]
    assert len(set(combos)) == 12
    assert combos[0] == (1, 10.0, "line.yaml") and combos[1] == (1, 10.0, "other/line-b.yaml")
    c5 = exp.configurations[7]  # 7 = 1·4 + 1·2 + 1
    assert c5.data["fleet"]["agvs"]["rbk"] == 2
    assert c5.data["part_types"]["box"]["release"]["rate_per_h"] == 20.0
    assert c5.data["layout"] == str((tmp_path / "other/line-b.yaml").resolve())
    assert c5.data["horizon_s"] == 1800 and c5.data["constant_speed"]["speed_mps"] == 1.0
    # Seeds: one per replication, the same for every configuration, from (seed, r) only.
    seeds = exp.seeds()
    assert len(set(seeds)) == 4
    ref = [
        int(np.random.SeedSequence(99).spawn(4)[r].generate_state(1, np.uint64)[0]) >> 1
        for r in range(4)
    ]
    assert seeds == ref == [replication_seed(99, r) for r in range(4)]


def test_portable_study_loads_elsewhere_to_the_same_configurations(tmp_path: Path) -> None:
    from fleet.study.experiment import portable_study

    sweep = {"fleet.agvs.rbk": [1, 2], "layout": ["line.yaml", "other/line-b.yaml"]}
    by_file = _write_study(tmp_path, {"sweep": sweep, "replications": 2})
    inline = tmp_path / "inline.yaml"
    inline.write_text(
        yaml.safe_dump({"study": {"scenario": _scenario(), "sweep": sweep, "replications": 2}})
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for path in (by_file, inline):
        copy = elsewhere / "copy.yaml"
        copy.write_text(yaml.safe_dump(portable_study(path), sort_keys=False))
        original, moved = load_experiment(path), load_experiment(copy)
        assert moved.name == original.name == path.stem
        assert [c.data for c in moved.configurations] == [c.data for c in original.configurations]
        assert moved.configurations[1].data["layout"] == str(tmp_path / "other" / "line-b.yaml")


@pytest.mark.parametrize(
    ("study", "key", "reason"),
    [
        (
            {"sweep": {"fleet.agvs.kuka": [1, 2]}, "replications": 2},
            "sweep.fleet.agvs.kuka",
            "no such key in the scenario",
        ),
        (
            {"sweep": {"dispatch.rule": ["random"]}, "replications": 2},
            "sweep.dispatch.rule",
            "no such key in the scenario",
        ),
        ({"sweep": {"fleet.agvs.rbk": []}, "replications": 2}, "sweep.fleet.agvs.rbk", "empty"),
        (
            {"sweep": {"fleet.agvs.rbk": [1]}, "replications": 0},
            "study.replications",
            "greater than or equal to 1",
        ),
        ({"sweep": {"fleet.agvs.rbk": [1]}, "replication": 3}, "study.replication", "unknown key"),
    ],
)
def test_bad_study_files(tmp_path: Path, study: dict[str, Any], key: str, reason: str) -> None:
    path = _write_study(tmp_path, study)
    with pytest.raises(InputFileError) as info:
        load_experiment(path)
    assert info.value.key == key and reason in info.value.reason
    assert info.value.path == str(path)


def test_compare_separates_only_real_differences() -> None:
    import pandas as pd

    # Three configurations sharing replication noise (CRN): B = A + 2, C = A + noise of mean 0.
    rng = np.random.default_rng(3)
    base = rng.normal(50.0, 5.0, 6)
    rows = []
    for config, label, values in (
        (0, "A", base),
        (1, "B", base + 2.0 + rng.normal(0, 0.2, 6)),
        (2, "C", base + rng.normal(0, 0.2, 6)),
    ):
        rows += [
            {"configuration": config, "label": label, "replication": r, "seed": r, "kpi": v}
            for r, v in enumerate(values)
        ]
    comps = {(c.a, c.b): c for c in compare_configurations(pd.DataFrame(rows), ["kpi"])}
    assert comps[(0, 1)].separated and comps[(0, 1)].overlap  # paired test resolves it
    assert comps[(0, 1)].difference.contains(-2.0)
    assert not comps[(0, 2)].separated
    assert comps[(1, 2)].separated


# --- execution: backends and resume -------------------------------------------------------------


@pytest.fixture(scope="module")
def serial_study(tmp_path_factory: pytest.TempPathFactory) -> Any:
    from fleet.study.engine import Backend
    from fleet.study.runner import run_study

    tmp = tmp_path_factory.mktemp("serial")
    exp = load_experiment(line_study(tmp))
    return exp, run_study(exp, Backend("serial"), tmp / "results", cache_path=tmp / "c.sqlite")


def _frames_equal(a: Any, b: Any) -> None:
    import pandas as pd

    pd.testing.assert_frame_equal(a.runs, b.runs)
    pd.testing.assert_frame_equal(a.summary, b.summary)


def test_serial_study_tables(serial_study: Any) -> None:
    import pandas as pd

    _, res = serial_study
    runs = res.runs
    assert len(runs) == 12 and runs["configuration"].nunique() == 4
    assert list(runs.columns[:6]) == [
        "configuration",
        "label",
        "replication",
        "seed",
        "fleet.agvs.rbk",
        "dispatching",
    ]
    # Common random numbers: replication r has the same seed in every configuration.
    assert (runs.groupby("replication")["seed"].nunique() == 1).all()
    # Files on disk equal the returned tables; the summary is a second computation of the CI.
    pd.testing.assert_frame_equal(pd.read_parquet(res.out_dir / "runs.parquet"), runs)
    assert (res.out_dir / "summary.csv").exists() and (res.out_dir / "analytic.csv").exists()
    assert len(list((res.out_dir / "runs").glob("c*-r*.json"))) == 12
    row = res.summary[(res.summary["configuration"] == 2) & (res.summary["kpi"] == "wait_mean_s")]
    x = runs.loc[runs["configuration"] == 2, "wait_mean_s"].to_numpy()
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert float(row["ci_low"].iloc[0]) == pytest.approx(lo)
    assert float(row["ci_high"].iloc[0]) == pytest.approx(hi)
    # The CRN seeds make a 1-AGV and a 2-AGV configuration see the same part releases.
    released = runs.pivot_table(
        index="replication", columns="configuration", values="parts_released"
    )
    assert (released.nunique(axis=1) == 1).all()


@pytest.mark.slow
def test_processes_and_local_cluster_match_serial(serial_study: Any, tmp_path: Path) -> None:
    from fleet.study.engine import Backend
    from fleet.study.runner import run_study

    exp, reference = serial_study
    for i, backend in enumerate(
        (Backend("processes", workers=2), Backend("dask", address="local"))
    ):
        res = run_study(exp, backend, tmp_path / f"r{i}", cache_path=tmp_path / "c.sqlite")
        assert res.executed == 12
        _frames_equal(res, reference)


def test_interrupted_study_resumes_to_identical_results(serial_study: Any, tmp_path: Path) -> None:
    from fleet.study.engine import Backend
    from fleet.study.runner import run_study

    exp, reference = serial_study
    seen: list[Any] = []

    def stop_after_five(record: Any) -> None:
        seen.append(record)
        if len(seen) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(
            exp,
            Backend("serial"),
            tmp_path,
            cache_path=tmp_path / "c.sqlite",
            on_record=stop_after_five,
        )
    out = tmp_path / exp.name
    assert len(list((out / "runs").glob("*.json"))) == 5
    assert not (out / "runs.parquet").exists()
    res = run_study(exp, Backend("serial"), tmp_path, resume=True, cache_path=tmp_path / "c.sqlite")
    assert (res.resumed, res.executed) == (5, 7)
    _frames_equal(res, reference)
    # Resuming a finished study runs nothing; a fresh start (no --resume) runs everything again.
    again = run_study(
        exp, Backend("serial"), tmp_path, resume=True, cache_path=tmp_path / "c.sqlite"
    )
    assert (again.resumed, again.executed) == (12, 0)
    _frames_equal(again, reference)


def test_resume_reruns_runs_of_a_changed_configuration(tmp_path: Path) -> None:
    from fleet.study.engine import Backend
    from fleet.study.runner import run_study

    path = line_study(tmp_path, replications=2)
    first = run_study(
        load_experiment(path), Backend("serial"), tmp_path / "res", cache_path=tmp_path / "c.sqlite"
    )
    data = yaml.safe_load(path.read_text())
    data["study"]["sweep"]["fleet.agvs.rbk"] = [1, 3]  # configurations 2, 3 change
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    res = run_study(
        load_experiment(path),
        Backend("serial"),
        tmp_path / "res",
        resume=True,
        cache_path=tmp_path / "c.sqlite",
    )
    assert (res.resumed, res.executed) == (4, 4)
    kept = first.runs[first.runs["configuration"] < 2].reset_index(drop=True)
    import pandas as pd

    pd.testing.assert_frame_equal(
        res.runs[res.runs["configuration"] < 2].reset_index(drop=True), kept
    )


def test_a_sweep_value_the_scenario_rejects_names_the_study(tmp_path: Path) -> None:
    from fleet.study.engine import Backend
    from fleet.study.runner import run_study

    path = line_study(tmp_path, replications=1)
    data = yaml.safe_load(path.read_text())
    data["study"]["sweep"] = {"part_types.box.release.rate_per_h": [10, -5]}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(InputFileError) as info:
        run_study(load_experiment(path), Backend("serial"), tmp_path / "res")
    assert info.value.path == str(path)
    assert "rate_per_h=-5" in info.value.key
    assert "part_types.box.release.rate_per_h" in info.value.reason


def test_erlang_c_against_closed_forms() -> None:
    from fleet.study.curve import erlang_c_wait_s

    # M/M/1: Wq = rho / (mu - lambda); M/M/2: Wq = rho^2 / (mu (1 - rho^2)) with rho = lambda/(2 mu)
    lam_h, s = 30.0, 60.0  # 30 per hour, 60 s service: rho = 0.5
    lam, mu = lam_h / 3600.0, 1.0 / s
    assert erlang_c_wait_s(lam_h, s, 1) == pytest.approx((lam / mu) / (mu - lam))
    rho = lam / (2 * mu)
    assert erlang_c_wait_s(lam_h, s, 2) == pytest.approx(rho**2 / (mu * (1 - rho**2)))
    assert erlang_c_wait_s(120.0, s, 2) == float("inf")


def test_public_api() -> None:
    import importlib
    import subprocess
    import sys

    import fleet.study

    assert sorted(fleet.study.__all__) == fleet.study.__all__ == sorted(fleet.study._WHERE)
    for name in fleet.study.__all__:
        module = importlib.import_module(f"fleet.study.{fleet.study._WHERE[name]}")
        assert getattr(fleet.study, name) is getattr(module, name)
    with pytest.raises(AttributeError):
        _ = fleet.study.no_such_name
    # Names load on first use: a worker importing the task module does not import SciPy's
    # statistics or YAML with the package.
    probe = (
        "import sys, fleet.study.tasks; print('scipy.stats' in sys.modules, 'yaml' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_inline_scenario_paths_are_relative_to_the_study_file(tmp_path: Path) -> None:
    path = tmp_path / "inline.yaml"
    study = {"study": {"scenario": _scenario("layouts/line.yaml"), "replications": 1}}
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    exp = load_experiment(path)
    assert exp.name == "inline" and len(exp.configurations) == 1
    assert exp.configurations[0].label == "base"
    assert exp.configurations[0].data["layout"] == str((tmp_path / "layouts/line.yaml").resolve())
    assert exp.seed == 0  # the scenario's default seed


def test_study_and_compare_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from fleet.cli import main

    path = line_study(tmp_path, replications=2)
    results = tmp_path / "results"
    args = ["--results", str(results)]
    assert main(["study", str(path), "--serial", "--no-progress", *args]) == 0
    folder = results / "line-study"
    assert (folder / "dashboard.html").exists()
    assert main(["compare", str(path), "--kpi", "wait_mean_s", *args]) == 0
    out = capsys.readouterr().out
    assert "pairs separated at 95%" in out and "fleet-size curve (fleet.agvs.rbk)" in out
    assert (folder / "comparison.csv").exists() and (folder / "fleet_curve.csv").exists()
    # the steady-state warning, in the study's and compare's output, for exactly the
    # configurations whose waiting requests grow (Student t over the replications, by hand)
    import pandas as pd

    runs = pd.read_parquet(folder / "runs.parquet")
    for label, group in runs.groupby("label"):
        growth = group["requests_waiting_growth_per_h"].to_numpy(float)
        half = stats.t.ppf(0.975, len(growth) - 1) * growth.std(ddof=1) / np.sqrt(len(growth))
        flagged = growth.mean() >= 1.0 and growth.mean() - half > 0
        assert out.count(f"warning: {label}: no steady state") == (2 if flagged else 0), label
    # User errors: one line and exit code 2.
    assert main(["compare", str(folder), "--kpi", "no_such_kpi"]) == 2
    bad = _write_study(tmp_path, {"sweep": {"fleet.agvs.kuka": [1]}, "replications": 1}, "b.yaml")
    assert main(["study", str(bad), "--serial", *args]) == 2
    assert "sweep.fleet.agvs.kuka: no such key in the scenario" in capsys.readouterr().err


@pytest.mark.slow
def test_interrupted_parallel_study_resumes_serially(serial_study: Any, tmp_path: Path) -> None:
    from fleet.study.engine import Backend
    from fleet.study.runner import run_study

    exp, reference = serial_study
    count = [0]

    def stop_after_three(record: Any) -> None:
        count[0] += 1
        if count[0] == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(exp, Backend("processes", workers=2), tmp_path, on_record=stop_after_three)
    finished = len(list((tmp_path / exp.name / "runs").glob("*.json")))
    assert finished == 3  # results that arrived after the interruption were not written
    res = run_study(exp, Backend("serial"), tmp_path, resume=True)
    assert (res.resumed, res.executed) == (3, 9)
    _frames_equal(res, reference)
