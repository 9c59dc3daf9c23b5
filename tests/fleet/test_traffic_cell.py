"""Traffic management in the shipped cell: on by default, and a run of the default experiment whose
footprints never overlap.

The run needs the default experiment's whole route table (200 planned routes, about ten minutes
cold on two cores), so it is a benchmark-marked test: ``pytest -m bench
tests/fleet/test_traffic_cell.py`` (fast once ``fleet run experiments/default.yaml`` has filled
the route cache ``.cache/routes.sqlite``).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from fleet.scenario import load_scenario
from fleet.study.experiment import load_experiment

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = sorted((ROOT / "experiments").glob("*.yaml"))


def test_traffic_is_on_in_every_shipped_experiment() -> None:
    names = {p.stem for p in EXPERIMENTS}
    assert {"default", "fleet-size", "layouts", "rules", "traffic"} <= names
    default = load_scenario(ROOT / "experiments" / "default.yaml")
    assert default.spec.traffic.enabled
    # Ten homes: every fleet size of the studies and benchmarks (up to ten) starts one AGV per
    # station, none on top of another.
    homes = default.spec.fleet.home_stations
    assert len(homes) == len(set(homes)) == 10
    assert set(homes) <= set(default.spec.fleet.parking_stations)
    # Every configuration of every shipped study runs with traffic management, unless the study
    # sweeps it (the traffic study: on and off).
    for path in EXPERIMENTS:
        if "study" not in yaml.safe_load(path.read_text(encoding="utf-8")):
            assert load_scenario(path).spec.traffic.enabled, path.name  # a scenario file
            continue
        for config in load_experiment(path).configurations:
            swept = dict(config.values).get("traffic.enabled")
            enabled = config.data.get("traffic", {}).get("enabled", True)
            assert enabled if swept is None else enabled == swept, (path.name, config.label)


@pytest.mark.bench
def test_default_experiment_runs_with_traffic_and_no_footprints_overlap() -> None:
    from fleet.routes import build_route_table
    from fleet.sim import run_scenario
    from fleet.traffic import check_no_overlap

    scenario = load_scenario(ROOT / "experiments" / "default.yaml")
    spec = scenario.spec.model_copy(update={"horizon_s": 3 * 3600.0, "warmup_s": 1800.0})
    scenario = replace(scenario, spec=spec)
    table = build_route_table(scenario, cache_path=ROOT / ".cache" / "routes.sqlite")
    on = run_scenario(scenario, table)
    record = on.traffic
    assert record is not None and record.n_trips > 500
    assert record.n_forced == 0, record.messages
    report = check_no_overlap(on.agv_intervals, table, scenario)
    assert report.ok, report.summary()
    k = on.kpis
    assert k["traffic_forced"] == 0.0 and 0.0 < k["traffic_delayed_share"] < 1.0
    no_traffic = spec.traffic.model_copy(update={"enabled": False})
    off = run_scenario(
        replace(scenario, spec=spec.model_copy(update={"traffic": no_traffic})), table
    )
    assert off.traffic is None
    assert not check_no_overlap(off.agv_intervals, table, scenario).ok  # it does matter
