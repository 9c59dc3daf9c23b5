"""Every dispatching rule of the scheduler drives the model; the public API of fleet.sim."""

from __future__ import annotations

import pytest
from sim_cases import LINE_LAYOUT, LINE_SCENARIO, write_case

import fleet.sim
from fleet.routes import build_route_table
from fleet.scenario import load_scenario
from fleet.sim import run_scenario
from scheduler import DISPATCH_RULES


def test_public_api():
    assert sorted(fleet.sim.__all__) == [
        "AGV_STATES",
        "BATTERY_COLUMNS",
        "EVENT_COLUMNS",
        "INTERVAL_COLUMNS",
        "PART_EVENTS",
        "RunResult",
        "run_scenario",
    ]


@pytest.mark.parametrize("rule", sorted(DISPATCH_RULES))
def test_every_rule_keeps_up_with_the_releases(tmp_path, rule):
    path = write_case(
        tmp_path, LINE_SCENARIO, LINE_LAYOUT, dispatching=rule, horizon_s=36000.0, warmup_s=3600.0
    )
    sc = load_scenario(path)
    result = run_scenario(sc, build_route_table(sc), 2)
    parts = result.events[result.events["kind"] == "part"]
    released = set(parts.loc[parts["event"] == "release", "part_id"])
    exited = set(parts.loc[parts["event"] == "exit", "part_id"])
    assert exited <= released
    # every request raised is picked up, except those still waiting at the end
    req = set(parts.loc[parts["event"] == "request", "request_id"])
    picked = set(parts.loc[parts["event"] == "pickup", "request_id"])
    assert picked <= req and len(req - picked) <= 6
    # two AGVs at well under full load keep up: throughput close to the release rate (29/h)
    assert result.kpis["throughput_per_h"] == pytest.approx(20 + 3600 / 400, rel=0.15)
    assert 0.0 < result.kpis["agv_utilisation"] < 0.8
