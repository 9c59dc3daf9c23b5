"""Batteries: each trip draws its traction energy, the base load runs all the time, and an AGV that
ends a job below the threshold drives to a charger and charges to the target.

The reference is a second computation from the AGV intervals and the route energies alone: the
charge is replayed interval by interval, and every charging interval must last exactly the time
the replayed charge needs to reach the target at the net charge power.
"""

from __future__ import annotations

import dataclasses
import itertools

import pytest
from sim_cases import PAIR_LAYOUT, PAIR_SCENARIO, write_case

from fleet.errors import FleetError, InputFileError
from fleet.routes import RouteTable, build_route_table, required_routes
from fleet.scenario import load_scenario
from fleet.sim import run_scenario

LAYOUT = {
    **PAIR_LAYOUT,
    "bounds": [0, 0, 40, 20],
    "stations": [
        *PAIR_LAYOUT["stations"],
        {"name": "C", "pose": [20.0, 15.0, 0.0], "kind": "charging"},
    ],
}
CAPACITY_KWH, BASE_KW, CHARGE_KW = 0.1, 0.036, 0.36
BELOW, TARGET = 0.5, 0.9
TRIP_J = 36_000.0  # 0.01 kWh per trip, whatever the trip
BATTERY = {
    "capacity_kwh": CAPACITY_KWH,
    "initial_soc": 1.0,
    "charge_below_soc": BELOW,
    "charge_to_soc": TARGET,
    "charge_power_kw": CHARGE_KW,
    "base_power_kw": BASE_KW,
    "charging_stations": ["C"],
}
TRAVEL = ("travel_empty", "travel_loaded", "parking")


def _case(tmp_path, battery=BATTERY, **changes):
    fleet = {**PAIR_SCENARIO["fleet"], "parking_stations": ["A", "C"], "battery": battery}
    common = {
        "fleet": fleet,
        "part_types__box__release": {"kind": "interval", "interval_s": 400},
        "horizon_s": 6 * 3600.0,
        "warmup_s": 1800.0,
        "travel_model": "dynamic",
        "traffic": {"enabled": False},
        **changes,
    }
    return write_case(tmp_path, PAIR_SCENARIO, LAYOUT, **common)


def _table_with_energies(tmp_path) -> RouteTable:
    # The constant-speed twin gives the trips' times; the energies are set by hand.
    fleet = {**PAIR_SCENARIO["fleet"], "parking_stations": ["A", "C"]}
    twin = load_scenario(write_case(tmp_path / "twin", PAIR_SCENARIO, LAYOUT, fleet=fleet))
    table = build_route_table(twin)
    routes = tuple(dataclasses.replace(r, energy_j=TRIP_J) for r in table.routes)
    return RouteTable(routes, "dynamic")


def _replay(iv, horizon_s: float) -> tuple[list[tuple[float, bool]], float, int]:
    """Replay one AGV's charge over its intervals: (job end, below the threshold then) per job,
    the lowest state of charge, and the charges; asserts each charge's duration."""
    full = TARGET * CAPACITY_KWH
    net_kw = CHARGE_KW - BASE_KW
    charge, t_prev, lowest, charges = CAPACITY_KWH, 0.0, 1.0, 0
    after_job: list[tuple[float, bool]] = []
    for row in iv.sort_values("start_s", kind="stable").itertuples(index=False):
        charge -= BASE_KW * (row.start_s - t_prev) / 3600.0
        t_prev = row.start_s
        if row.state in TRAVEL:
            charge -= TRIP_J / 3.6e6
        lowest = min(lowest, charge / CAPACITY_KWH)
        if row.state == "unloading":
            at_end = charge - BASE_KW * (row.end_s - row.start_s) / 3600.0
            after_job.append((row.end_s, at_end < BELOW * CAPACITY_KWH))
        if row.state == "charging":
            charges += 1
            if row.end_s < horizon_s:
                needed_s = (full - charge) / net_kw * 3600.0
                assert row.end_s - row.start_s == pytest.approx(needed_s, rel=1e-9)
                charge, t_prev = full, row.end_s
    return after_job, lowest, charges


def test_charges_follow_the_replayed_energy_balance(tmp_path) -> None:
    sc = load_scenario(_case(tmp_path))
    result = run_scenario(sc, _table_with_energies(tmp_path), 0)
    iv = result.agv_intervals.sort_values("start_s", kind="stable").reset_index(drop=True)
    after_job, lowest, charges = _replay(iv, sc.spec.horizon_s)
    assert charges >= 3
    # charging exactly after the jobs that ended below the threshold: a trip to C, then charging
    for end, low in after_job:
        nxt = iv[iv["start_s"] >= end - 1e-9].iloc[:2]
        if len(nxt) < 2:
            continue
        states = list(nxt["state"])
        if low:
            assert states == ["parking", "charging"] and nxt.iloc[0]["to_station"] == "C"
        else:
            assert "charging" not in states
    k = result.kpis
    assert k["battery_soc_min"] == pytest.approx(lowest, abs=1e-9)
    assert k["battery_charges"] == float(
        ((iv["state"] == "charging") & (iv["start_s"] >= sc.spec.warmup_s)).sum()
    )
    assert k["agv_state_share.charging"] > 0.0


def test_an_agv_waits_for_the_one_charger_without_taking_jobs(tmp_path) -> None:
    layout = {
        **LAYOUT,
        "stations": [
            *LAYOUT["stations"],
            {"name": "P", "pose": [30.0, 15.0, 0.0], "kind": "parking"},
        ],
    }
    fleet = {
        **PAIR_SCENARIO["fleet"],
        "agvs": {"rbk": 2},
        "home_stations": ["A", "P"],
        "parking_stations": ["A", "C", "P"],
        "battery": BATTERY,
    }
    path = write_case(
        tmp_path / "two",
        PAIR_SCENARIO,
        layout,
        fleet=fleet,
        part_types__box__release={"kind": "interval", "interval_s": 150},
        horizon_s=6 * 3600.0,
        warmup_s=1800.0,
        travel_model="dynamic",
        traffic={"enabled": False},
    )
    sc = load_scenario(path)
    twin_fleet = {k: v for k, v in fleet.items() if k != "battery"}
    twin = load_scenario(write_case(tmp_path / "twin2", PAIR_SCENARIO, layout, fleet=twin_fleet))
    base = build_route_table(twin)
    # The battery adds trips to and from the charger, which the twin does not need: 30 s each.
    needed = {(r.from_station, r.to_station, r.payload_kg) for r in required_routes(sc)}
    have = {(r.spec.from_station, r.spec.to_station, r.spec.payload_kg) for r in base.routes}
    assert {("P", "C", 0.0), ("C", "P", 0.0), ("A", "C", 0.0)} <= needed
    template = next(r for r in base.routes if r.spec.payload_kg == 0.0)
    extra = [
        dataclasses.replace(
            template,
            spec=dataclasses.replace(template.spec, from_station=a, to_station=b),
            time_s=30.0,
        )
        for a, b, _ in sorted(needed - have)
    ]
    routes = tuple(dataclasses.replace(r, energy_j=TRIP_J) for r in (*base.routes, *extra))
    result = run_scenario(sc, RouteTable(routes, "dynamic"), 0)
    iv = result.agv_intervals
    charging = iv[iv["state"] == "charging"].sort_values("start_s")
    # one charger: charges never overlap, and both AGVs charge
    assert (charging["start_s"].to_numpy()[1:] >= charging["end_s"].to_numpy()[:-1] - 1e-9).all()
    assert set(charging["agv"]) == {"AGV1", "AGV2"}
    waited = 0
    for _, own in iv.groupby("agv"):
        own = own.sort_values("start_s", kind="stable").reset_index(drop=True)
        after_job, _, _ = _replay(own, sc.spec.horizon_s)
        for end, low in after_job:
            if not low:
                continue
            # from a low job end to its charge: no job trips, and it arrives at C to charge
            later = own[own["start_s"] >= end - 1e-9]
            upto = later[later["state"] == "charging"]
            if upto.empty:
                continue
            between = later[later["start_s"] < upto.iloc[0]["start_s"]]
            assert not between["state"].isin(["travel_empty", "travel_loaded", "loading"]).any()
            assert between.iloc[-1]["to_station"] == "C"
            waited += int((between["state"] == "idle").any())
    assert waited >= 1  # the charger was taken at least once: the AGV waited for it


def test_no_batteries_no_charging(tmp_path) -> None:
    sc = load_scenario(_case(tmp_path, battery=None))
    result = run_scenario(sc, _table_with_energies(tmp_path), 0)
    assert not (result.agv_intervals["state"] == "charging").any()
    assert result.kpis["battery_charges"] == 0.0
    assert result.kpis["agv_state_share.charging"] == 0.0


def test_batteries_need_trip_energies(tmp_path) -> None:
    sc = load_scenario(_case(tmp_path))
    fleet = {**PAIR_SCENARIO["fleet"], "parking_stations": ["A", "C"]}
    twin = load_scenario(write_case(tmp_path / "twin", PAIR_SCENARIO, LAYOUT, fleet=fleet))
    with pytest.raises(FleetError, match="traction energy"):
        run_scenario(sc, build_route_table(twin), 0)  # constant speed: no energies


@pytest.mark.parametrize(
    ("change", "key", "reason"),
    [
        ({"charge_below_soc": 0.95}, "fleet.battery", "below charge_to_soc"),
        ({"base_power_kw": 1.0}, "fleet.battery", "never charge"),
        ({"charging_stations": ["B"]}, "fleet.battery.charging_stations[0]", "parking station"),
        ({"charging_stations": ["Z"]}, "fleet.battery.charging_stations[0]", "unknown station"),
        ({"capacity_kwh": -1}, "fleet.battery.capacity_kwh", "greater than 0"),
    ],
)
def test_bad_battery_settings_name_the_key(tmp_path, change, key, reason) -> None:
    with pytest.raises(InputFileError) as info:
        load_scenario(_case(tmp_path, battery={**BATTERY, **change}))
    assert info.value.key == key and reason in info.value.reason


def test_batteries_need_the_dynamic_model(tmp_path) -> None:
    with pytest.raises(InputFileError) as info:
        load_scenario(_case(tmp_path, travel_model="constant_speed"))
    assert info.value.key == "fleet.battery" and "travel_model: dynamic" in info.value.reason


def test_state_of_charge_log_the_results_folder_and_the_dashboard(tmp_path) -> None:
    import numpy as np
    import pandas as pd

    from fleet.analytic import estimate_fleet
    from fleet.commands.run import write_results
    from fleet.dashboard.run_dashboard import read_run_folder, write_run_dashboard
    from fleet.figures.run import battery_figure

    sc = load_scenario(_case(tmp_path))
    table = _table_with_energies(tmp_path)
    result = run_scenario(sc, table, 0)
    log = result.battery
    assert log is not None and list(log.columns) == ["time_s", "agv", "soc"]
    assert log["time_s"].is_monotonic_increasing
    assert log.iloc[0]["soc"] == 1.0 and log.iloc[-1]["time_s"] == sc.spec.horizon_s
    assert log["soc"].min() == pytest.approx(result.kpis["battery_soc_min"], abs=1e-12)
    # every charge ends at the target, and the log holds each charge's start and end
    iv = result.agv_intervals
    for row in iv[(iv["state"] == "charging") & (iv["end_s"] < sc.spec.horizon_s)].itertuples():
        at_end = log[np.isclose(log["time_s"], row.end_s)]["soc"]
        assert TARGET in set(np.round(at_end, 12))
    # between two samples the base load alone: the slope is -base / capacity (per s)
    rows = log.to_numpy()
    for (t0, _, s0), (t1, _, s1) in itertools.pairwise(rows):
        if t1 > t0 and s1 < s0:
            assert (s0 - s1) / (t1 - t0) == pytest.approx(BASE_KW / CAPACITY_KWH / 3600.0, rel=1e-6)

    out = tmp_path / "results"
    write_results(out, sc, table, result, estimate_fleet(sc, table), dashboard=False)
    stored = pd.read_parquet(out / "battery.parquet")
    pd.testing.assert_frame_equal(stored, log)
    folder = read_run_folder(out)
    assert folder.battery is not None
    fig = battery_figure(folder.battery)
    assert fig.data[0].name == "AGV1"
    np.testing.assert_allclose(fig.data[0].y, log["soc"].to_numpy() * 100.0)
    html = write_run_dashboard(out, layout=sc.layout).read_text(encoding="utf-8")
    assert 'id="fig-battery"' in html and "State of charge" in html
