"""The traffic factor of a study (throughput with traffic over without) in the study dashboard
and in ``fleet compare``: hand-made runs tables against scipy's t interval, a corridor study."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from traffic_study_cases import write_corridor_study

from fleet.cli import main
from fleet.dashboard.study_dashboard import (
    _traffic_sections,
    study_dashboard_html,
    write_study_dashboard,
)
from fleet.figures.study import traffic_factor_figure
from fleet.study.results import summary_table
from fleet.study.traffic_factor import traffic_factor_table

FLEET = "fleet.agvs.rbk"
TRAFFIC = "traffic.enabled"
# throughput (parts/h) per (fleet size, traffic on) and seed 0..3, chosen by hand
THROUGHPUT = {
    (2, True): [30.0, 28.0, 33.0, 31.0],
    (2, False): [30.0, 29.0, 33.0, 32.0],
    (4, True): [50.0, 47.0, 55.0, 52.0],
    (4, False): [60.0, 52.0, 61.0, 58.0],
    (6, True): [58.0, 52.0, 60.0, 55.0],
    (6, False): [75.0, 66.0, 78.0, 70.0],
}


def _runs(extra: dict[str, list[object]] | None = None, scale: float = 1.0) -> pd.DataFrame:
    """A runs table of the sweep fleet size x traffic (x the ``extra`` keys), seeds 0..3."""
    extra = extra or {}
    keys = [FLEET, TRAFFIC, *extra]
    rows = []
    grid = itertools.product((2, 4, 6), (True, False), *extra.values())
    for config, values in enumerate(grid):
        size, on = int(str(values[0])), bool(values[1])
        factor = scale if "assignment" in values[2:] else 1.0
        for seed, tp in enumerate(THROUGHPUT[(size, on)]):
            rows.append(
                {
                    "configuration": config,
                    "label": ", ".join(f"{k}={v}" for k, v in zip(keys, values, strict=True)),
                    "replication": seed,
                    "seed": 100 + seed,
                    **dict(zip(keys, values, strict=True)),
                    "throughput_per_h": tp * factor,
                    "wait_mean_s": 600.0 / size + seed,
                }
            )
    return pd.DataFrame(rows)


def _reference(size: int) -> tuple[float, float, float]:
    """Mean ratio and scipy's 95% t interval of the paired per-seed ratios."""
    with_t = np.array(THROUGHPUT[(size, True)])
    without = np.array(THROUGHPUT[(size, False)])
    factor = with_t.mean() / without.mean()
    ratios = with_t / without
    low, high = stats.t.interval(0.95, len(ratios) - 1, loc=factor, scale=stats.sem(ratios))
    return factor, low, high


def test_traffic_factor_figure_shows_the_paired_ratio_and_its_t_interval() -> None:
    runs = _runs()
    sections = _traffic_sections(runs, [FLEET, TRAFFIC])
    assert [s.key for s in sections] == ["traffic-factor"]
    assert sections[0].heading == "Traffic factor against fleet size"
    fig = sections[0].figure
    assert fig is not None
    (trace,) = fig.data
    assert list(trace.x) == [2.0, 4.0, 6.0]
    for i, size in enumerate((2, 4, 6)):
        factor, low, high = _reference(size)
        assert trace.y[i] == pytest.approx(factor, rel=1e-12)
        assert trace.y[i] - trace.error_y.arrayminus[i] == pytest.approx(low, rel=1e-12)
        assert trace.y[i] + trace.error_y.array[i] == pytest.approx(high, rel=1e-12)
        assert trace.customdata[i][2] == 4  # paired seeds
    # the reference line at 1.0, and the known ordering: congestion costs more with more AGVs
    assert [(s.y0, s.y1) for s in fig.layout.shapes] == [(1.0, 1.0)]
    assert trace.y[0] > trace.y[1] > trace.y[2]


def test_other_swept_keys_get_a_curve_each_paired_within_the_group() -> None:
    # the second rule scales every throughput by 0.5: its ratios, hence its factors, are the same
    runs = _runs({"dispatching": ["nearest_vehicle", "assignment"]}, scale=0.5)
    keys = [FLEET, TRAFFIC, "dispatching"]
    table = traffic_factor_table(runs, keys, FLEET)
    assert table is not None
    fig = traffic_factor_figure(table, FLEET, group_column="others")
    names = sorted(t.name for t in fig.data)
    assert names == [
        "traffic factor dispatching=assignment, mean and 95% CI",
        "traffic factor dispatching=nearest_vehicle, mean and 95% CI",
    ]
    for trace in fig.data:
        for i, size in enumerate((2, 4, 6)):
            factor, low, high = _reference(size)
            assert trace.y[i] == pytest.approx(factor, rel=1e-12)
            assert trace.y[i] - trace.error_y.arrayminus[i] == pytest.approx(low, rel=1e-12)
            assert trace.y[i] + trace.error_y.array[i] == pytest.approx(high, rel=1e-12)
    # the group's mean throughputs with and without traffic, as drawn in the hover
    half = next(t for t in fig.data if "assignment" in t.name)
    assert half.customdata[1][3] == pytest.approx(0.5 * np.mean(THROUGHPUT[(4, True)]))
    assert half.customdata[1][4] == pytest.approx(0.5 * np.mean(THROUGHPUT[(4, False)]))


@pytest.mark.parametrize(
    ("case", "expected"),
    [("fleet and traffic", True), ("fleet only", False), ("traffic only", False),
     ("traffic always on", False), ("no runs table", False)],
)  # fmt: skip
def test_dashboard_has_the_traffic_factor_only_for_a_traffic_and_fleet_sweep(
    case: str, expected: bool
) -> None:
    runs = _runs()
    keys = [FLEET, TRAFFIC]
    if case == "fleet only":
        runs = runs[runs[TRAFFIC]].drop(columns=TRAFFIC)
        keys = [FLEET]
    elif case == "traffic only":
        runs = runs[runs[FLEET] == 4].drop(columns=FLEET)
        keys = [TRAFFIC]
    elif case == "traffic always on":
        runs = runs[runs[TRAFFIC]]
    summary = summary_table(runs, keys)
    html = study_dashboard_html(summary, None if case == "no runs table" else runs, title="t")
    assert ('id="fig-traffic-factor"' in html) is expected
    assert ("Traffic factor against fleet size" in html) is expected


def test_dashboard_of_a_csv_only_study_folder_has_the_traffic_factor(tmp_path: Path) -> None:
    runs = _runs()
    runs.to_csv(tmp_path / "runs.csv", index=False)
    summary_table(runs, [FLEET, TRAFFIC]).to_csv(tmp_path / "summary.csv", index=False)
    html = write_study_dashboard(tmp_path).read_text(encoding="utf-8")
    assert 'id="fig-traffic-factor"' in html


def test_corridor_traffic_study_end_to_end(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # every exit counted from the start (docs/model.md: a warm-up cut can move an exit across it)
    study, cache = write_corridor_study(
        tmp_path, sizes=(1, 3), replications=2, horizon_s=2400, warmup_s=0.0
    )
    results = tmp_path / "results"
    args = ["study", str(study), "--serial", "--no-progress", "--results", str(results)]
    assert main([*args, "--cache", str(cache)]) == 0
    out = results / "corridor-traffic"
    capsys.readouterr()
    html = (out / "dashboard.html").read_text(encoding="utf-8")
    assert 'id="fig-traffic-factor"' in html
    assert main(["compare", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "traffic factor (fleet.agvs.rbk)" in printed
    curve_rows = printed.split("fleet-size curve")[1].split("wrote")[0].splitlines()[2:]
    assert [r.rsplit("  ", 1)[1] for r in curve_rows] == [
        f"traffic.enabled={on}" for _ in (1, 3) for on in (True, False)
    ]
    written = pd.read_csv(out / "traffic_factor.csv").set_index("fleet_size")
    runs = pd.read_parquet(out / "runs.parquet")
    for size in (1, 3):
        mine = runs[runs[FLEET] == size]
        on = mine[mine[TRAFFIC]].set_index("seed")["throughput_per_h"]
        off = mine[~mine[TRAFFIC]].set_index("seed")["throughput_per_h"]
        assert sorted(on.index) == sorted(off.index) and len(on) == 2
        assert written.loc[size, "traffic_factor"] == pytest.approx(
            on.mean() / off.loc[on.index].mean(), rel=1e-12
        )
        # traffic management only delays trips: never more parts than the twin without it
        assert (on <= off.loc[on.index]).all(), (size, on.to_dict(), off.to_dict())
    # a lone AGV has nobody to wait for: the same run with and without traffic management
    assert written.loc[1, "traffic_factor"] == 1.0
    assert written.loc[1, "traffic_factor_low"] == written.loc[1, "traffic_factor_high"] == 1.0


def test_shipped_traffic_study_sweeps_traffic_with_the_fleet_size(tmp_path: Path) -> None:
    from fleet.study.experiment import load_experiment
    from fleet.study.runner import load_scenarios
    from fleet.study.traffic_factor import traffic_sweep_keys

    path = Path(__file__).resolve().parents[2] / "experiments" / "traffic.yaml"
    experiment = load_experiment(path)
    assert traffic_sweep_keys(experiment.sweep_keys) == [FLEET]
    scenarios = load_scenarios(experiment, tmp_path)  # every configuration validates
    assert len(scenarios) == 10 and experiment.replications >= 2
    seen = {(s.spec.traffic.enabled, sum(s.spec.fleet.agvs.values())) for s in scenarios}
    assert seen == set(itertools.product((True, False), (2, 4, 6, 8, 10)))
    assert {s.spec.travel_model for s in scenarios} == {"dynamic"}
