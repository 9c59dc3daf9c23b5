"""A mixed fleet: dispatching asks each AGV's own vehicle type for its travel times.

Two AGVs of two types wait at two parking stations; the route table gives each type its own
empty-trip times (set by hand here, so the expected choice follows from the numbers alone).
"""

from __future__ import annotations

import dataclasses

import pytest
from sim_cases import PAIR_LAYOUT, PAIR_SCENARIO, write_case

from fleet.routes import RouteTable, build_route_table
from fleet.scenario import load_scenario
from fleet.sim import run_scenario

LAYOUT = {
    **PAIR_LAYOUT,
    "bounds": [0, 0, 40, 20],
    "stations": [
        *PAIR_LAYOUT["stations"],
        {"name": "P1", "pose": [10.0, 15.0, 0.0], "kind": "parking"},
        {"name": "P2", "pose": [30.0, 15.0, 0.0], "kind": "parking"},
    ],
}


def _scenario(tmp_path):
    fleet = {
        **PAIR_SCENARIO["fleet"],
        "agvs": {"rbk": 1, "rbk-wet-floor": 1},  # AGV1 (rbk) at P1, AGV2 (wet floor) at P2
        "home_stations": ["P1", "P2"],
        "parking_stations": ["P1", "P2"],
    }
    release = {"kind": "interval", "interval_s": 3600, "offset_s": 100}
    path = write_case(
        tmp_path,
        PAIR_SCENARIO,
        LAYOUT,
        fleet=fleet,
        part_types__box__release=release,
        horizon_s=1800.0,
        warmup_s=0.0,
    )
    return load_scenario(path)


def _with_times(table: RouteTable, times: dict[tuple[str, str, str], float]) -> RouteTable:
    routes = tuple(
        dataclasses.replace(r, time_s=times[key])
        if (key := (r.spec.vehicle_type, r.spec.from_station, r.spec.to_station)) in times
        else r
        for r in table.routes
    )
    return RouteTable(routes, table.travel_model)


@pytest.mark.parametrize(
    ("times", "expected_agv"),
    [
        # rbk's table alone would send AGV1 (100 s against its 200 s from P2); AGV2's own type
        # reaches A in 5 s.
        (
            {
                ("rbk", "P1", "A"): 100.0,
                ("rbk", "P2", "A"): 200.0,
                ("rbk-wet-floor", "P2", "A"): 5.0,
            },
            "AGV2",
        ),
        # and the other way round: the wet-floor type is slow from P2.
        (
            {
                ("rbk", "P1", "A"): 100.0,
                ("rbk", "P2", "A"): 5.0,
                ("rbk-wet-floor", "P2", "A"): 300.0,
            },
            "AGV1",
        ),
    ],
)
def test_nearest_vehicle_uses_each_agvs_own_travel_times(tmp_path, times, expected_agv) -> None:
    sc = _scenario(tmp_path)
    assert [(a.name, a.vehicle_type, a.home) for a in sc.agvs()] == [
        ("AGV1", "rbk", "P1"),
        ("AGV2", "rbk-wet-floor", "P2"),
    ]
    table = _with_times(build_route_table(sc), times)
    result = run_scenario(sc, table, 0)
    iv = result.agv_intervals
    first = iv[iv["state"] == "travel_empty"].sort_values("start_s").iloc[0]
    assert first["agv"] == expected_agv and first["to_station"] == "A"
    assert first["start_s"] == pytest.approx(100.0)
    vtype = {"AGV1": "rbk", "AGV2": "rbk-wet-floor"}[expected_agv]
    # the trip takes that AGV's own planned time
    assert first["end_s"] - first["start_s"] == pytest.approx(
        times[(vtype, first["from_station"], "A")]
    )
