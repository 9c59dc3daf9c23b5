"""The SimPy model: determinism, buffer and blocking semantics, parking policy, part flow."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sim_cases import LINE_LAYOUT, LINE_SCENARIO, write_case

from fleet.routes import build_route_table
from fleet.scenario import load_scenario
from fleet.sim import AGV_STATES, EVENT_COLUMNS, INTERVAL_COLUMNS, run_scenario


def _t(d: float) -> float:
    """Constant-speed trip time (s) over d metres at 1.5 m/s and 0.5 m/s² (d > 4.5 m)."""
    return d / 1.5 + 1.5 / 0.5


def _run(path, seed=None):
    sc = load_scenario(path)
    return sc, run_scenario(sc, build_route_table(sc), seed)


def test_same_seed_same_results_and_contract_columns(tmp_path):
    path = write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT)
    _sc, a = _run(path, 4)
    _, b = _run(path, 4)
    _, c = _run(path, 5)
    assert tuple(a.events.columns) == EVENT_COLUMNS
    assert tuple(a.agv_intervals.columns) == INTERVAL_COLUMNS
    pd.testing.assert_frame_equal(a.events, b.events)
    pd.testing.assert_frame_equal(a.agv_intervals, b.agv_intervals)
    np.testing.assert_equal(a.kpis, b.kpis)  # NaN-aware (energy KPIs are nan at constant speed)
    assert np.isnan(a.kpis["traction_power_mean_kw"])
    assert not a.events["time_s"].equals(c.events["time_s"])
    assert set(a.agv_intervals["state"]) <= set(AGV_STATES)
    table = a.kpi_table()
    assert list(table.columns) == ["kpi", "value", "unit", "label"]
    assert table.set_index("kpi").loc["throughput_per_h", "unit"] == "parts/h"


def test_a_run_leaves_the_garbage_collector_as_it_found_it(tmp_path):
    # the run freezes what exists before it (so full collections skip it) and unfreezes it
    import gc

    path = write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT)
    assert gc.get_freeze_count() == 0
    _run(path, 4)
    assert gc.get_freeze_count() == 0 and gc.isenabled()


def test_intervals_tile_the_horizon_per_agv(tmp_path):
    sc, r = _run(write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT))
    for _, g in r.agv_intervals.groupby("agv"):
        assert g["start_s"].iloc[0] == 0.0
        assert g["end_s"].iloc[-1] == sc.spec.horizon_s
        np.testing.assert_array_equal(g["start_s"].to_numpy()[1:], g["end_s"].to_numpy()[:-1])
        assert (g["end_s"] >= g["start_s"]).all()


def _buffer_levels(
    events: pd.DataFrame, station: str, plus: str, minus: str, minus_delay_s: float = 0.0
) -> np.ndarray:
    """Buffer content after every change at a station, from the raw event log: parts added by
    ``plus`` events, removed ``minus_delay_s`` after ``minus`` events (removals first on ties)."""
    ev = events[(events["kind"] == "part") & (events["station"] == station)]
    t_in = ev.loc[ev["event"] == plus, "time_s"].to_numpy()
    t_out = ev.loc[ev["event"] == minus, "time_s"].to_numpy() + minus_delay_s
    times = np.concatenate([t_in, t_out])
    steps = np.concatenate([np.ones(len(t_in)), -np.ones(len(t_out))])
    order = np.lexsort((steps, times))
    return np.cumsum(steps[order])


@pytest.mark.parametrize("reserve", [True, False])
def test_buffers_never_overflow_and_machines_block(tmp_path, reserve):
    # Parts every 30 s, a 10 s machine with one-slot buffers, one AGV: the AGV is the bottleneck.
    path = write_case(
        tmp_path,
        LINE_SCENARIO,
        LINE_LAYOUT,
        fleet__agvs={"rbk": 1},
        fleet__reserve_dropoff=reserve,
        machines={
            "M1": {
                "input_station": "M1-in",
                "output_station": "M1-out",
                "input_buffer": 1,
                "output_buffer": 1,
            }
        },
        part_types={
            "gear": {
                "mass_kg": 80,
                "source": "load",
                "sink": "unload",
                "release": {"kind": "interval", "interval_s": 30},
                "routing": [{"station": "M1", "time": 10}],
            }
        },
    )
    _sc, r = _run(path)
    ev = r.events
    # input buffer: parts delivered and not yet started; output buffer: output and not picked up
    assert _buffer_levels(ev, "M1-in", "deliver", "start").max() <= 1
    # a part leaves the output buffer when loading ends (pickup + 10 s of loading)
    levels = _buffer_levels(ev, "M1-out", "output", "pickup", minus_delay_s=10.0)
    assert levels.max() <= 1 and levels.min() >= 0
    assert r.kpis["machine_blocked.M1"] > 0.0
    states = set(r.agv_intervals["state"])
    # Without reservations the AGV waits at the full input (state blocked); with them, never.
    assert ("blocked" in states) == (not reserve)
    # A finished part only waits on the machine while the output buffer holds a part (loaded
    # parts leave it when loading ends, 10 s after the pickup event).
    parts = ev[ev["kind"] == "part"]
    fin = parts[parts["event"] == "finish"].set_index("part_id")["time_s"]
    out = parts[parts["event"] == "output"].set_index("part_id")["time_s"]
    blocked = out.index[(out - fin.reindex(out.index)) > 1e-9]
    assert len(blocked) > 0
    picks = parts[(parts["event"] == "pickup") & (parts["station"] == "M1-out")]
    outs = parts[parts["event"] == "output"]
    for pid in blocked[:20]:
        t = fin[pid]
        n_in = (outs["time_s"] <= t).sum() - (picks["time_s"] + 10.0 <= t).sum()
        assert n_in == 1


def test_parts_follow_their_routing(tmp_path):
    _sc, r = _run(write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT))
    parts = r.events[r.events["kind"] == "part"]
    exited = parts.loc[parts["event"] == "exit", "part_id"]
    assert len(exited) > 10
    visit = ["request", "pickup", "deliver"]
    machine = ["start", "finish", "output"]
    expected = {
        "gear": ["release", *visit, *machine, *visit, *machine, *visit, "exit"],
        "plate": ["release", *visit, *machine, *visit, "exit"],
    }
    stations = {
        "gear": ["load", "M1-in", "M1-out", "M2-in", "M2-out", "unload"],
        "plate": ["load", "M2-in", "M2-out", "unload"],
    }
    for _pid, g in parts[parts["part_id"].isin(exited)].groupby("part_id"):
        ptype = g["part_type"].iloc[0]
        assert list(g["event"]) == expected[ptype]
        assert (np.diff(g["time_s"].to_numpy()) >= 0).all()
        delivered = g.loc[g["event"] == "deliver", "station"].tolist()
        assert delivered == [s for s in stations[ptype] if s.endswith("-in") or s == "unload"]


def test_idle_agv_parks_at_nearest_free_station(tmp_path):
    # One part released at t = 0 from load straight to unload; the AGV then parks.
    (tmp_path / "one.csv").write_text("time_s\n0\n", encoding="utf-8")
    part = {
        "mass_kg": 80,
        "source": "load",
        "sink": "unload",
        "release": {"kind": "csv", "file": "one.csv"},
    }
    common = dict(machines={}, part_types={"gear": part}, horizon_s=600.0, warmup_s=0.0)
    path = write_case(tmp_path / "a", LINE_SCENARIO, LINE_LAYOUT, fleet__agvs={"rbk": 1}, **common)
    (tmp_path / "a" / "one.csv").write_text("time_s\n0\n", encoding="utf-8")
    _, r = _run(path)
    iv = r.agv_intervals
    t_empty = _t(np.hypot(6.0, 6.0))  # P1 (10, 16) -> load (4, 10)
    t_loaded = _t(52.0)
    done = t_empty + 10 + t_loaded + 10
    expected = [
        ("travel_empty", 0.0, t_empty),
        ("loading", t_empty, t_empty + 10),
        ("travel_loaded", t_empty + 10, t_empty + 10 + t_loaded),
        ("unloading", t_empty + 10 + t_loaded, done),
        ("idle", done, done + 30),  # idle delay
        ("parking", done + 30, done + 30 + _t(np.hypot(16.0, 6.0))),  # to P2 (40, 16), nearer
        ("idle", done + 30 + _t(np.hypot(16.0, 6.0)), 600.0),
    ]
    got = [(s, a, b) for s, a, b in iv[["state", "start_s", "end_s"]].itertuples(index=False)]
    got = [g for g in got if g[2] > g[1]]  # drop the zero-length idle at t = 0
    assert [g[0] for g in got] == [e[0] for e in expected]
    np.testing.assert_allclose([g[1:] for g in got], [e[1:] for e in expected], atol=1e-9)
    assert iv["to_station"][iv["state"] == "parking"].tolist() == ["P2"]

    # With P2 taken by a second AGV parked there, the first one drives to P1.
    path = write_case(tmp_path / "b", LINE_SCENARIO, LINE_LAYOUT, fleet__agvs={"rbk": 2}, **common)
    (tmp_path / "b" / "one.csv").write_text("time_s\n0\n", encoding="utf-8")
    _, r = _run(path)
    iv = r.agv_intervals
    parking = iv[iv["state"] == "parking"]
    assert parking["agv"].tolist() == ["AGV1"] and parking["to_station"].tolist() == ["P1"]


def test_littles_law_links_the_waiting_kpis(tmp_path):
    # L = λ W: the time-average number of waiting requests equals the request rate times the
    # mean wait (two computations: one over time, one over requests), up to edge effects.
    path = write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT, horizon_s=72000.0)
    sc, r = _run(path, 8)
    k = r.kpis
    span = sc.spec.horizon_s - sc.spec.warmup_s
    assert k["requests_unserved"] <= 3
    assert k["requests_waiting_mean"] == pytest.approx(
        k["requests"] / span * k["wait_mean_s"], rel=0.02
    )
