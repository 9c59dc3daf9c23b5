"""Machine breakdowns: clock-time up/down cycles, preempt-resume operations, the down KPI.

References that the simulator does not produce: with constant up and repair times the down
periods are known in closed form; every operation's span is its processing time plus the down
time inside it (recomputed from the raw log); a saturated machine's throughput is A / p with the
availability A = uptime / (uptime + repair) (an alternating renewal process: the long-run share
of time up is the mean up time over the mean cycle, whatever the distributions).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_cases import LINE_LAYOUT, LINE_SCENARIO, write_case

from fleet.errors import InputFileError
from fleet.routes import build_route_table
from fleet.scenario import load_scenario
from fleet.sim import run_scenario

PROCESS_S = 60.0


def _saturated(tmp_path, breakdowns, horizon_s: float, warmup_s: float, release_s: float = 30.0):
    """One machine M1 fed faster than it works (a part every ``release_s``, 60 s per part)."""
    scenario = {
        **LINE_SCENARIO,
        "fleet": {**LINE_SCENARIO["fleet"], "agvs": {"rbk": 3}, "home_stations": ["P1", "P2"]},
        "machines": {
            "M1": {
                "input_station": "M1-in",
                "output_station": "M1-out",
                "input_buffer": 4,
                "output_buffer": 4,
                "breakdowns": breakdowns,
            }
        },
        "part_types": {
            "gear": {
                "mass_kg": 80,
                "source": "load",
                "sink": "unload",
                "release": {"kind": "interval", "interval_s": release_s},
                "routing": [{"station": "M1", "time": PROCESS_S}],
            }
        },
        "horizon_s": horizon_s,
        "warmup_s": warmup_s,
    }
    scenario["fleet"]["home_stations"] = ["P1", "P2", "P1"]
    scenario["fleet"]["parking_stations"] = ["P1", "P2"]
    path = write_case(tmp_path, scenario, LINE_LAYOUT)
    sc = load_scenario(path)
    return sc, build_route_table(sc)


def _machine_rows(events, name: str):
    rows = events[(events["kind"] == "machine") & (events["state"] == name)]
    return rows["time_s"].to_numpy(dtype=float), rows["event"].to_numpy(dtype=object)


def test_constant_cycles_down_share_and_preempt_resume(tmp_path) -> None:
    up, repair = 1000.0, 250.0
    cycle = up + repair
    sc, table = _saturated(
        tmp_path,
        {"uptime": up, "repair": repair},
        horizon_s=2 * cycle + 40 * cycle,
        warmup_s=2 * cycle,
    )
    result = run_scenario(sc, table, 5)
    ev = result.events
    t, kind = _machine_rows(ev, "M1")
    # down at k * cycle + up, up again at (k + 1) * cycle, exactly
    n = len(t) // 2
    assert n >= 41 and list(kind[: 2 * n]) == ["down", "up"] * n
    k = np.arange(n)
    np.testing.assert_allclose(t[0::2][:n], k * cycle + up, rtol=0, atol=1e-9)
    np.testing.assert_allclose(t[1::2][:n], (k + 1) * cycle, rtol=0, atol=1e-9)
    assert (ev[ev["kind"] == "machine"]["station"] == "M1-in").all()

    # the window holds 40 whole cycles: the down share is repair / cycle exactly
    assert result.kpis["machine_down.M1"] == pytest.approx(repair / cycle, abs=1e-12)

    # each operation lasts the processing time plus the down time inside it; none starts down
    parts = ev[(ev["kind"] == "part") & (ev["station"] == "M1-in")]
    start = parts[parts["event"] == "start"].set_index("part_id")["time_s"]
    finish = parts[parts["event"] == "finish"].set_index("part_id")["time_s"]
    done = finish.index
    s0, f0 = start.loc[done].to_numpy(), finish.loc[done].to_numpy()
    downs, ups = t[0::2][:n], t[1::2][:n]
    inside = np.clip(np.minimum(f0[:, None], ups) - np.maximum(s0[:, None], downs), 0, None)
    np.testing.assert_allclose(f0 - s0, PROCESS_S + inside.sum(axis=1), rtol=0, atol=1e-9)
    assert (inside.sum(axis=1) > 0).sum() >= 30  # most failures hit an operation
    starts_all = start.to_numpy()
    assert not ((starts_all[:, None] > downs) & (starts_all[:, None] < ups)).any()

    # saturated: up all the time it is not down, so it works A = up / cycle of the time
    k_ = result.kpis
    assert k_["machine_utilisation.M1"] == pytest.approx(up / cycle, abs=0.01)
    total = k_["machine_utilisation.M1"] + k_["machine_blocked.M1"] + k_["machine_down.M1"]
    assert total <= 1.0 + 1e-9
    assert k_["throughput_per_h"] == pytest.approx(up / cycle * 3600.0 / PROCESS_S, rel=0.02)


def test_exponential_breakdowns_match_the_availability(tmp_path) -> None:
    mtbf, mttr = 600.0, 200.0
    availability = mtbf / (mtbf + mttr)
    sc, table = _saturated(
        tmp_path,
        {
            "uptime": {"dist": "exponential", "mean_s": mtbf},
            "repair": {"dist": "exponential", "mean_s": mttr},
        },
        horizon_s=3600.0 + 100 * 3600.0,
        warmup_s=3600.0,
        release_s=72.0,  # 50 parts/h against a capacity of 45/h: the input never runs dry
    )
    result = run_scenario(sc, table, 2)
    k = result.kpis
    # Over 100 h (450 cycles) the down share's standard deviation is about 0.0125.
    assert k["machine_down.M1"] == pytest.approx(1.0 - availability, abs=0.04)
    # Saturated, the machine works whenever it is up: throughput and utilisation follow the
    # realised up time (and, on average, the availability).
    up_share = 1.0 - k["machine_down.M1"]
    assert k["machine_utilisation.M1"] == pytest.approx(up_share, abs=0.01)
    assert k["throughput_per_h"] == pytest.approx(up_share * 3600.0 / PROCESS_S, rel=0.01)
    assert k["throughput_per_h"] == pytest.approx(availability * 3600.0 / PROCESS_S, rel=0.06)
    # and the KPI is the log's own down time (a second computation)
    t, _ = _machine_rows(result.events, "M1")
    ends = np.append(t[1::2], [math.inf] * (len(t[0::2]) - len(t[1::2])))
    lo, hi = sc.spec.warmup_s, sc.spec.horizon_s
    down = np.clip(np.minimum(ends, hi) - np.maximum(t[0::2], lo), 0, None).sum()
    assert k["machine_down.M1"] == pytest.approx(down / (hi - lo), rel=1e-9)


def test_breakdowns_on_one_machine_change_no_other_random_draw(tmp_path) -> None:
    plain = load_scenario(write_case(tmp_path / "plain", LINE_SCENARIO, LINE_LAYOUT))
    machines = {
        **LINE_SCENARIO["machines"],
        "M2": {
            "input_station": "M2-in",
            "output_station": "M2-out",
            "breakdowns": {"uptime": {"dist": "exponential", "mean_s": 900}, "repair": 120},
        },
    }
    broken = load_scenario(
        write_case(tmp_path / "broken", LINE_SCENARIO, LINE_LAYOUT, machines=machines)
    )
    a = run_scenario(plain, build_route_table(plain), 4)
    b = run_scenario(broken, build_route_table(broken), 4)
    assert not (a.events["kind"] == "machine").any()
    assert a.kpis["machine_down.M1"] == a.kpis["machine_down.M2"] == 0.0
    assert b.kpis["machine_down.M2"] > 0.0 and b.kpis["machine_down.M1"] == 0.0

    def releases(r):
        ev = r.events
        return ev[(ev["kind"] == "part") & (ev["event"] == "release")]["time_s"].tolist()

    assert releases(a) == releases(b)


@pytest.mark.parametrize(
    ("breakdowns", "key", "reason"),
    [
        ({"uptime": 0, "repair": 60}, "machines.M1.breakdowns", "positive mean"),
        ({"uptime": 600, "repair": 60, "mtbf": 3}, "machines.M1.breakdowns.mtbf", "unknown key"),
        ({"uptime": 600}, "machines.M1.breakdowns.repair", "missing"),
    ],
)
def test_bad_breakdowns_name_the_key(tmp_path, breakdowns, key, reason) -> None:
    machines = {**LINE_SCENARIO["machines"]}
    machines["M1"] = {**machines["M1"], "breakdowns": breakdowns}
    path = write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT, machines=machines)
    with pytest.raises(InputFileError) as info:
        load_scenario(path)
    assert info.value.key == key and reason in info.value.reason
    assert str(path) in str(info.value)


def test_run_dashboard_shows_the_machine_states_of_the_kpis(tmp_path) -> None:
    import pandas as pd

    from fleet.cli import main
    from fleet.dashboard import run_data as rd
    from fleet.figures.run import machine_states_figure

    up, repair = 1000.0, 250.0
    sc, _ = _saturated(
        tmp_path, {"uptime": up, "repair": repair}, horizon_s=12 * 1250.0, warmup_s=2 * 1250.0
    )
    out = tmp_path / "results"
    assert main(["run", str(sc.path), "--out", str(out)]) == 0
    kpis = pd.read_csv(out / "kpis.csv")
    value = dict(zip(kpis["kpi"], kpis["value"], strict=True))
    assert value["machine_down.M1"] == pytest.approx(repair / (up + repair), abs=1e-12)
    shares = rd.machine_state_shares(kpis).set_index(["machine", "state"])["share"]
    assert shares[("M1", "down")] == value["machine_down.M1"]
    assert shares[("M1", "processing")] == value["machine_utilisation.M1"]
    assert shares[("M1", "blocked")] == value["machine_blocked.M1"]
    assert shares.loc["M1"].sum() == pytest.approx(1.0)
    fig = machine_states_figure(rd.machine_state_shares(kpis))
    bars = {trace.name: trace.y[0] for trace in fig.data}
    assert bars["down"] == pytest.approx(100.0 * value["machine_down.M1"])
    html = (out / "dashboard.html").read_text(encoding="utf-8")
    assert 'id="fig-machines"' in html and "Machine states" in html


def test_a_study_sweeps_the_repair_time_of_a_machine_its_set_breaks_down(tmp_path, capsys) -> None:
    import yaml
    from study_cases import line_study

    from fleet.cli import main
    from fleet.study.experiment import load_experiment

    line_study(tmp_path)  # writes line.yaml and base.yaml (machine M1)
    study = {
        "study": {
            "name": "repairs",
            "scenario": "base.yaml",
            "set": {
                "machines.M1.breakdowns": {
                    "uptime": 900,
                    "repair": {"dist": "constant", "value_s": 60},
                }
            },
            "sweep": {"machines.M1.breakdowns.repair.value_s": [300, 1200]},
            "replications": 1,
        }
    }
    path = tmp_path / "repairs.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    exp = load_experiment(path)
    repairs = [c.data["machines"]["M1"]["breakdowns"]["repair"] for c in exp.configurations]
    assert [r["value_s"] for r in repairs] == [300, 1200]
    args = ["--serial", "--no-progress", "--no-dashboard", "--results", str(tmp_path / "out")]
    assert main(["study", str(path), *args]) == 0
    printed = capsys.readouterr().out
    # whole labels: a cut label would show 1200 as 120
    assert "machines.M1.breakdowns.repair.value_s=1200 " in printed
    compare = ["compare", str(path), "--kpi", "machine_down.M1", "--results", str(tmp_path / "out")]
    assert main(compare) == 0
    assert "machines.M1.breakdowns.repair.value_s=1200 " in capsys.readouterr().out
    import pandas as pd

    summary = pd.read_csv(tmp_path / "out" / "repairs" / "summary.csv")
    down = summary[summary["kpi"] == "machine_down.M1"].sort_values("configuration")["mean"]
    # constant cycles of 900 s up: repair / (900 + repair) of the window, about
    assert list(down) == sorted(down) and down.iloc[1] > 0.4

    bad = dict(study["study"], set={"machines.M1.breakdowns": {"uptime": 0, "repair": 60}})
    path.write_text(yaml.safe_dump({"study": bad}, sort_keys=False))
    with pytest.raises(InputFileError) as info:
        load_experiment(path)
    assert info.value.key == "set" and "positive mean" in info.value.reason


def test_wear_failures_count_processing_time_only(tmp_path) -> None:
    # 600 s of processing between failures, 100 s repairs, 60 s per part, never starved: every
    # tenth operation ends in a repair, so 10 parts take 700 s (51.43 parts/h) instead of 600 s.
    up, repair = 600.0, 100.0
    spec = {"uptime": up, "repair": repair, "counts": "processing"}
    sc, table = _saturated(tmp_path, spec, horizon_s=7 * 3600.0, warmup_s=3600.0)
    result = run_scenario(sc, table, 1)
    ev = result.events
    t, kind = _machine_rows(ev, "M1")
    assert list(kind[:6]) == ["down", "up"] * 3
    np.testing.assert_allclose(t[1::2] - t[0::2][: len(t[1::2])], repair, rtol=0, atol=1e-9)
    # processing (start -> finish, minus down time) between consecutive failures is 600 s
    parts = ev[(ev["kind"] == "part") & (ev["station"] == "M1-in")]
    start = parts[parts["event"] == "start"].set_index("part_id")["time_s"]
    finish = parts[parts["event"] == "finish"].set_index("part_id")["time_s"]
    spans = finish - start.loc[finish.index]
    # every tenth operation holds a repair (the failure falls due at its end), the others none
    held = np.sort(spans.to_numpy())
    assert np.allclose(held[held < PROCESS_S + 1.0], PROCESS_S)
    assert np.allclose(held[held > PROCESS_S + 1.0], PROCESS_S + repair)
    repaired_before_last_finish = int((t[1::2] <= finish.max()).sum())
    assert len(held[held > PROCESS_S + 1.0]) == repaired_before_last_finish >= 30
    k = result.kpis
    assert k["throughput_per_h"] == pytest.approx(10 * 3600.0 / (up + repair), rel=0.01)
    assert k["machine_down.M1"] == pytest.approx(repair / (up + repair), abs=0.01)
    assert k["machine_utilisation.M1"] == pytest.approx(up / (up + repair), abs=0.01)
