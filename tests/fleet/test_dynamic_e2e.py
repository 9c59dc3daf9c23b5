"""End to end with the dynamic planner: a two-station loop planned, cached and simulated.

Stations A (10, 10) heading east and B (50, 30) heading west on an empty 60 m x 40 m floor; one AGV
carries 100 kg parts from A to B and returns empty. Two routes: A -> B loaded, B -> A empty.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_cases import PAIR_SCENARIO, write_case

from fleet.routes import build_route_table
from fleet.scenario import load_scenario
from fleet.sim import run_scenario
from planner.search.lower_bound import lower_bound
from planner.timing.feasibility import check_feasibility

LOOP_LAYOUT = {
    "name": "loop",
    "bounds": [0, 0, 60, 40],
    "stations": [
        {"name": "A", "pose": [10.0, 10.0, 0.0], "kind": "load"},
        {"name": "B", "pose": [50.0, 30.0, math.pi], "kind": "unload"},
    ],
}


def _dynamic_case(folder, time_limit_s: float):
    return write_case(
        folder,
        PAIR_SCENARIO,
        LOOP_LAYOUT,
        travel_model="dynamic",
        route_settings={"time_limit_s": time_limit_s},
        horizon_s=7200.0,
        warmup_s=600.0,
    )


@pytest.mark.slow
def test_dynamic_routes_planned_cached_and_simulated(tmp_path):
    # a generous search limit: the 2-core machine is shared while the suite runs
    path = _dynamic_case(tmp_path, 90)
    sc = load_scenario(path)
    cache = tmp_path / "routes.sqlite"
    table = build_route_table(sc, cache_path=cache, workers=1)
    assert (table.planned, table.cache_hits) == (2, 0)
    frame = table.frame().set_index(["from_station", "to_station", "payload_kg"])
    assert set(frame.index) == {("A", "B", 100.0), ("B", "A", 0.0)}
    world = sc.layout.world()
    for (a, b, payload), row in frame.iterrows():
        vehicle = sc.vehicles["rbk"].with_payload(payload)
        traj = table.trajectory(a, b, payload)
        assert traj is not None and traj.total_time == pytest.approx(row["time_s"])
        start, goal = sc.layout.stations[a].pose, sc.layout.stations[b].pose
        report = check_feasibility(traj, vehicle, start_heading=start[2], goal_heading=goal[2])
        assert report.feasible, report.violated()
        np.testing.assert_allclose(traj.points[0], start[:2], atol=1e-9)
        np.testing.assert_allclose(traj.points[-1], goal[:2], atol=1e-9)
        bound = lower_bound(world, vehicle, start[:2], goal[:2])
        assert row["time_s"] >= bound.time_s - 1e-9
        assert row["distance_m"] >= bound.distance_m - 1e-6
        assert math.isfinite(row["energy_j"]) and row["energy_j"] > 0
        assert row["status"] == "ok"

    again = build_route_table(sc, cache_path=cache, workers=1)
    assert (again.planned, again.cache_hits) == (0, 2)
    assert again.frame()["time_s"].tolist() == table.frame()["time_s"].tolist()
    # A longer search limit (what the "no route" error suggests) reuses the routes planned.
    longer = _dynamic_case(tmp_path / "longer", 180)
    relaxed = build_route_table(load_scenario(longer), cache_path=cache, workers=1)
    assert (relaxed.planned, relaxed.cache_hits) == (0, 2)
    assert relaxed.frame()["time_s"].tolist() == table.frame()["time_s"].tolist()

    result = run_scenario(sc, table, 1)
    iv = result.agv_intervals
    closed = iv[iv["end_s"] < sc.spec.horizon_s]
    loaded = closed[closed["state"] == "travel_loaded"]
    assert len(loaded) > 10
    np.testing.assert_allclose(
        loaded["end_s"] - loaded["start_s"], frame.loc[("A", "B", 100.0), "time_s"], rtol=1e-12
    )
    assert result.kpis["throughput_per_h"] > 0
    # traction power: the route energies of the trips started after warm-up, per hour
    trips = iv[iv["state"].isin(["travel_empty", "travel_loaded", "parking"])]
    trips = trips[(trips["start_s"] >= 600.0) & (trips["from_station"] != trips["to_station"])]
    joules = sum(
        frame.loc[(a, b, p), "energy_j"]
        for a, b, p in trips[["from_station", "to_station", "payload_kg"]].itertuples(index=False)
    )
    assert result.kpis["traction_power_mean_kw"] == pytest.approx(joules / (6600 / 3600) / 3.6e6)
