"""KPIs and the analytic fleet estimate on a deterministic case worked out by hand.

One AGV (home P1, which is a parking station, so it never parks), one part every 1000 s from
``load`` (x = 4) through machine M1 (in at x = 14, out at x = 20, 100 s) to ``unload`` (x = 56),
all stations on the line y = 10; constant-speed trips d / 1.5 + 3 s; load and unload 10 s each;
idle delay long enough that the AGV never parks. Each cycle after the first: empty unload -> load
(52 m), load, loaded to M1-in (10 m), unload, 100 s of processing with the AGV idle at M1-in,
empty to M1-out (6 m), load, loaded to unload (36 m), unload.
"""

from __future__ import annotations

import pytest
from sim_cases import LINE_LAYOUT, LINE_SCENARIO, write_case

from fleet.analytic import estimate_fleet
from fleet.routes import build_route_table
from fleet.scenario import load_scenario
from fleet.sim import run_scenario


def t(d: float) -> float:
    return d / 1.5 + 3.0


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    folder = tmp_path_factory.mktemp("metrics")
    path = write_case(
        folder,
        LINE_SCENARIO,
        LINE_LAYOUT,
        fleet__agvs={"rbk": 1},
        fleet__idle_delay_s=1e7,
        machines={"M1": {"input_station": "M1-in", "output_station": "M1-out"}},
        part_types={
            "gear": {
                "mass_kg": 80,
                "source": "load",
                "sink": "unload",
                "release": {"kind": "interval", "interval_s": 1000},
                "routing": [{"station": "M1", "time": 100}],
            }
        },
        horizon_s=20000.0,
        warmup_s=2000.0,
    )
    sc = load_scenario(path)
    table = build_route_table(sc)
    return sc, table, run_scenario(sc, table, 0)


def test_kpis_match_the_hand_computation(case):
    _sc, _, r = case
    k = r.kpis
    span_s = 18000.0
    e_load, loaded_1, e_out, loaded_2 = t(52), t(10), t(6), t(36)
    lead = e_load + 10 + loaded_1 + 10 + 100 + e_out + 10 + loaded_2 + 10
    # parts released at 2000, 3000, ..., 19000 exit in the window (18 parts)
    assert k["parts_exited"] == 18
    assert k["throughput_per_h"] == pytest.approx(18 / 5.0)
    assert k["lead_time_mean_s"] == pytest.approx(lead)
    assert k["requests"] == 36
    assert k["wait_mean_s"] == pytest.approx((e_load + e_out) / 2)
    assert k["wait_max_s"] == pytest.approx(e_load)
    assert k["requests_waiting_mean"] == pytest.approx(18 * (e_load + e_out) / span_s)
    assert k["machine_utilisation.M1"] == pytest.approx(18 * 100 / span_s)
    assert k["machine_blocked.M1"] == 0.0
    assert k["input_queue_mean.M1"] == 0.0
    assert k["output_queue_mean.M1"] == pytest.approx(18 * e_out / span_s)
    busy = e_load + e_out + 20 + loaded_1 + loaded_2 + 20
    assert k["agv_utilisation"] == pytest.approx(18 * busy / span_s)
    assert k["agv_state_share.travel_empty"] == pytest.approx(18 * (e_load + e_out) / span_s)
    assert k["agv_state_share.loading"] == pytest.approx(18 * 20 / span_s)
    assert k["agv_state_share.parking"] == 0.0
    assert k["empty_travel_share"] == pytest.approx(
        (e_load + e_out) / (e_load + e_out + loaded_1 + loaded_2)
    )
    shares = sum(v for name, v in k.items() if name.startswith("agv_state_share."))
    assert shares == pytest.approx(1.0)


def test_analytic_estimate_by_hand(case):
    sc, table, r = case
    est = estimate_fleet(sc, table)
    rate = 3.6  # parts per hour
    assert est.trips_per_h == pytest.approx(2 * rate)
    assert est.loaded_travel_s_per_h == pytest.approx(rate * (t(10) + t(36)))
    assert est.handling_s_per_h == pytest.approx(2 * rate * 20)
    # Empty trips from {M1-in, unload} to {load, M1-out}, each flow 3.6/h. The balanced
    # transportation problem picks M1-in -> load (10 m) and unload -> M1-out (36 m) ...
    assert est.empty_travel_min_s_per_h == pytest.approx(rate * (t(10) + t(36)), rel=1e-6)
    # ... random assignment: each drop-off to each pickup half the time.
    random = rate * 0.5 * (t(10) + t(6) + t(52) + t(36))
    assert est.empty_travel_random_s_per_h == pytest.approx(random)
    work_min = est.loaded_travel_s_per_h + est.handling_s_per_h + est.empty_travel_min_s_per_h
    assert est.vehicles_min == pytest.approx(work_min / 3600)
    # The simulated single AGV follows the part (FIFO): its empty travel lies between the bounds.
    sim_empty_per_h = r.kpis["agv_state_share.travel_empty"] * 3600
    assert est.empty_travel_min_s_per_h <= sim_empty_per_h * (1 + 1e-9)


def test_kpis_refuse_an_empty_window(case):
    # A spec changed without its validation (model_copy) may end its warm-up at the horizon:
    # the KPIs are rates over the window between the two, so that is an error, not a division.
    from dataclasses import replace

    from fleet.errors import FleetError
    from fleet.metrics import compute_kpis

    sc, _, r = case
    spec = sc.spec.model_copy(update={"warmup_s": sc.spec.horizon_s})
    with pytest.raises(FleetError, match=r"warmup_s .* must be shorter than horizon_s"):
        compute_kpis(replace(sc, spec=spec), r.events, r.agv_intervals)
