"""Scenario YAML: a valid file loads; every user mistake names the file, the key and the reason."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_cases import LINE_LAYOUT, LINE_SCENARIO, write_case

from fleet.distributions import Distribution
from fleet.errors import InputFileError
from fleet.scenario import load_scenario


def test_valid_scenario_loads(tmp_path):
    sc = load_scenario(write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT))
    assert sc.name == "line"
    assert [a.name for a in sc.agvs()] == ["AGV1", "AGV2"]
    assert [a.home for a in sc.agvs()] == ["P1", "P2"]
    assert sc.operation_stations("gear") == [
        ("load", "load"),
        ("M1-in", "M1-out"),
        ("M2-in", "M2-out"),
        ("unload", "unload"),
    ]
    assert sc.loaded_legs() == [
        ("load", "M1-in", 80.0),
        ("M1-out", "M2-in", 80.0),
        ("M2-out", "unload", 80.0),
        ("load", "M2-in", 300.0),
        ("M2-out", "unload", 300.0),
    ]
    assert sc.pickup_stations() == ["M1-out", "M2-out", "load"]
    assert sc.dropoff_stations() == ["M1-in", "M2-in", "unload"]


def test_the_shipped_default_experiment_loads():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "experiments" / "default.yaml"
    sc = load_scenario(path)
    assert sc.layout.name == "fmc-cell"
    assert len(sc.spec.machines) == 6


def _error(tmp_path, /, **changes) -> InputFileError:
    path = write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT, **changes)
    with pytest.raises(InputFileError) as info:
        load_scenario(path)
    assert info.value.path == str(path)
    return info.value


def test_unknown_station_in_routing(tmp_path):
    routing = [{"station": "M1", "time": 50}, {"station": "M9", "time": 50}]
    err = _error(tmp_path, part_types__gear__routing=routing)
    assert err.key == "part_types.gear.routing[1].station"
    assert "unknown station 'M9'" in err.reason


def test_unknown_layout_station(tmp_path):
    err = _error(tmp_path, machines__M2__input_station="nowhere")
    assert err.key == "machines.M2.input_station"
    assert "unknown station 'nowhere'" in err.reason
    err = _error(tmp_path, fleet__parking_stations=["P1", "P7"])
    assert err.key == "fleet.parking_stations[1]"


def test_part_heavier_than_max_payload(tmp_path):
    err = _error(tmp_path, part_types__plate__mass_kg=650)
    assert err.key == "part_types.plate.mass_kg"
    assert "650 kg exceeds the maximum payload" in err.reason and "500 kg" in err.reason


def test_negative_rate(tmp_path):
    err = _error(tmp_path, part_types__gear__release={"kind": "poisson", "rate_per_h": -3})
    assert err.key == "part_types.gear.release.rate_per_h"
    assert "greater than 0" in err.reason and "-3" in err.reason


def test_unknown_key_and_missing_key(tmp_path):
    err = _error(tmp_path, fleet__speed=3)
    assert (err.key, err.reason) == ("fleet.speed", "unknown key")
    bad = dict(LINE_SCENARIO["part_types"]["gear"])
    del bad["sink"]
    err = _error(tmp_path, part_types__gear=bad)
    assert (err.key, err.reason) == ("part_types.gear.sink", "required key missing")


def test_bad_distribution_and_rule_and_vehicle_type(tmp_path):
    routing = [{"station": "M1", "time": {"dist": "uniform", "low_s": 5}}]
    err = _error(tmp_path, part_types__gear__routing=routing)
    assert err.key == "part_types.gear.routing[0].time"
    assert "needs high_s" in err.reason
    err = _error(tmp_path, dispatching="fastest_guess")
    assert err.key == "dispatching" and "unknown rule" in err.reason
    err = _error(tmp_path, fleet__agvs={"forklift": 2})
    assert err.key == "fleet.agvs.forklift" and "unknown vehicle type" in err.reason
    err = _error(tmp_path, warmup_s=20000)
    assert err.key == "warmup_s" and "must be shorter than the horizon" in err.reason


def test_csv_release_times(tmp_path):
    (tmp_path / "rel.csv").write_text("time_s\n30\n10\n20.5\n", encoding="utf-8")
    path = write_case(
        tmp_path,
        LINE_SCENARIO,
        LINE_LAYOUT,
        part_types__gear__release={"kind": "csv", "file": "rel.csv"},
    )
    sc = load_scenario(path)
    np.testing.assert_array_equal(sc.release_times["gear"], [10.0, 20.5, 30.0])
    (tmp_path / "rel.csv").write_text("time_s\n30\n-1\n", encoding="utf-8")
    with pytest.raises(InputFileError) as info:
        load_scenario(path)
    assert info.value.key == "part_types.gear.release.file"
    assert "negative time" in info.value.reason


@pytest.mark.parametrize(
    ("spec", "mean", "var"),
    [
        ({"dist": "constant", "value_s": 7.0}, 7.0, 0.0),
        ({"dist": "exponential", "mean_s": 40.0}, 40.0, 1600.0),
        ({"dist": "uniform", "low_s": 10.0, "high_s": 30.0}, 20.0, 400.0 / 12.0),
        (
            {"dist": "triangular", "low_s": 10.0, "mode_s": 20.0, "high_s": 60.0},
            30.0,
            (100 + 400 + 3600 - 200 - 600 - 1200) / 18.0,
        ),
        ({"dist": "lognormal", "mean_s": 50.0, "std_s": 20.0}, 50.0, 400.0),
        # half-normal: N(0, 10) truncated at 0 has mean 10 sqrt(2/pi), variance 100 (1 - 2/pi)
        (
            {"dist": "normal", "mean_s": 0.001, "std_s": 10.0},
            10 * math.sqrt(2 / math.pi),
            100 * (1 - 2 / math.pi),
        ),
    ],
)
def test_distribution_moments(spec, mean, var):
    d = Distribution.model_validate(spec)
    draw = d.sampler()
    rng = np.random.default_rng(7)
    x = np.array([draw(rng) for _ in range(40000)])
    assert (x >= 0).all()
    assert d.mean() == pytest.approx(mean, rel=1e-3)
    tol = 4.0 * math.sqrt(var / len(x)) + 1e-12
    assert abs(x.mean() - mean) <= tol
    if var > 0:
        assert x.var() == pytest.approx(var, rel=0.05)


def test_normal_truncated_to_its_range():
    d = Distribution.model_validate(
        {"dist": "normal", "mean_s": 100.0, "std_s": 30.0, "low_s": 90.0, "high_s": 95.0}
    )
    draw = d.sampler()
    rng = np.random.default_rng(1)
    x = np.array([draw(rng) for _ in range(2000)])
    assert x.min() >= 90.0 and x.max() <= 95.0
    assert Distribution.model_validate(12).mean() == 12.0


@pytest.mark.parametrize(("low", "high"), [(90.0, 95.0), (0.0, math.inf), (110.0, 400.0)])
def test_truncated_normal_mean_against_scipy(low, high):
    from scipy.stats import truncnorm

    bounds = {"low_s": low} | ({"high_s": high} if math.isfinite(high) else {})  # no high: none
    d = Distribution.model_validate({"dist": "normal", "mean_s": 100.0, "std_s": 30.0, **bounds})
    ref = truncnorm.mean((low - 100.0) / 30.0, (high - 100.0) / 30.0, loc=100.0, scale=30.0)
    assert d.mean() == pytest.approx(ref, rel=1e-9)
    draw = d.sampler()
    rng = np.random.default_rng(3)
    x = np.array([draw(rng) for _ in range(20000)])
    ref_std = truncnorm.std((low - 100.0) / 30.0, (high - 100.0) / 30.0, loc=100.0, scale=30.0)
    assert abs(x.mean() - ref) <= 4 * ref_std / math.sqrt(len(x))


def test_missing_layout_and_vehicle_files(tmp_path):
    err = _error(tmp_path, layout="nowhere.yaml")
    assert err.key == "layout" and "nowhere.yaml" in err.reason
    err = _error(tmp_path, fleet__vehicles_file="fleet.yaml")
    assert err.key == "fleet.vehicles_file" and "fleet.yaml" in err.reason
