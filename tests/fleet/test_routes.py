"""The route table: which trips are listed, constant-speed times, unreachable stations."""

from __future__ import annotations

import math

import pytest
from sim_cases import LINE_LAYOUT, LINE_SCENARIO, PAIR_LAYOUT, PAIR_SCENARIO, write_case

from fleet.routes import RouteTableError, build_route_table, required_routes, trapezoid_time_s
from fleet.scenario import load_scenario


def test_required_routes_by_hand(tmp_path):
    sc = load_scenario(write_case(tmp_path, LINE_SCENARIO, LINE_LAYOUT))
    got = {(r.from_station, r.to_station, r.payload_kg) for r in required_routes(sc)}
    loaded = {
        ("load", "M1-in", 80.0),
        ("M1-out", "M2-in", 80.0),
        ("M2-out", "unload", 80.0),
        ("load", "M2-in", 300.0),
        ("M2-out", "unload", 300.0),
    }
    # An AGV can be free at its home, a parking station or a drop-off; it is sent to a pickup,
    # or (when not already parked) to a parking station.
    free_at = ["P1", "P2", "M1-in", "M2-in", "unload"]
    pickups = ["load", "M1-out", "M2-out"]
    empty = {(o, d, 0.0) for o in free_at for d in pickups}
    empty |= {(o, d, 0.0) for o in ["M1-in", "M2-in", "unload"] for d in ["P1", "P2"]}
    assert got == loaded | empty
    assert len(required_routes(sc)) == len(loaded | empty)


def test_trapezoid_profile():
    v, a = 2.0, 0.5
    # long: accelerate 4 s over 4 m, cruise, brake 4 s over 4 m
    assert trapezoid_time_s(28.0, v, a) == pytest.approx(4 + 10 + 4)
    # short: triangular, peak speed sqrt(a d)
    assert trapezoid_time_s(2.0, v, a) == pytest.approx(2 * math.sqrt(2.0 / a))
    # the two branches meet where the peak speed is just reached (d = v^2 / a)
    assert trapezoid_time_s(8.0, v, a) == pytest.approx(8.0)
    assert trapezoid_time_s(8.0 - 1e-9, v, a) == pytest.approx(8.0)
    assert trapezoid_time_s(0.0, v, a) == 0.0


def test_constant_speed_goes_around_an_obstacle(tmp_path):
    layout = dict(PAIR_LAYOUT, bounds=[0, 0, 40, 16])
    layout["stations"] = [
        {"name": "A", "pose": [5.0, 5.0, 0.0], "kind": "load"},
        {"name": "B", "pose": [35.0, 5.0, 0.0], "kind": "unload"},
    ]
    layout["obstacles"] = [{"name": "box", "polygon": [[18, 0], [22, 0], [22, 8], [18, 8]]}]
    sc = load_scenario(write_case(tmp_path, PAIR_SCENARIO, layout))
    table = build_route_table(sc)
    # Shortest path of a disc of radius r = width / 2 over the box: tangent from A to the circle
    # of radius r around the corner (18, 8), an arc, 4 m along the top, and the mirror image.
    r = sc.vehicles["rbk"].width_m / 2
    d = math.hypot(13.0, 3.0)
    phi = math.atan2(3.0, 13.0) + math.asin(r / d)
    exact = 2 * (math.sqrt(d * d - r * r) + r * phi) + 4.0
    frame = table.frame().set_index(["from_station", "to_station"])
    for pair in (("A", "B"), ("B", "A")):
        row = frame.loc[pair]
        assert row["distance_m"] == pytest.approx(exact, rel=2e-3)
        assert row["time_s"] == pytest.approx(trapezoid_time_s(row["distance_m"], 1.5, 0.5))
        assert row["time_s"] == row["constant_speed_time_s"]
        assert math.isnan(row["energy_j"]) and row["status"] == "ok"
    assert table.time_s("rbk", "A", "A", 0.0) == 0.0
    assert table.trajectory("A", "B", 100.0) is None


ENCLOSED_LAYOUT = {
    "name": "enclosed",
    "bounds": [0, 0, 40, 20],
    "obstacles": [  # a closed ring of walls around C
        {"name": "w-south", "kind": "wall", "polygon": [[24, 4], [36, 4], [36, 5], [24, 5]]},
        {"name": "w-north", "kind": "wall", "polygon": [[24, 15], [36, 15], [36, 16], [24, 16]]},
        {"name": "w-west", "kind": "wall", "polygon": [[24, 5], [25, 5], [25, 15], [24, 15]]},
        {"name": "w-east", "kind": "wall", "polygon": [[35, 5], [36, 5], [36, 15], [35, 15]]},
    ],
    "stations": [
        {"name": "A", "pose": [5.0, 10.0, 0.0], "kind": "load"},
        {"name": "C", "pose": [30.0, 10.0, 0.0], "kind": "unload"},
    ],
}


def test_station_no_route_can_reach_is_named(tmp_path):
    path = write_case(tmp_path, PAIR_SCENARIO, ENCLOSED_LAYOUT, part_types__box__sink="C")
    sc = load_scenario(path)
    with pytest.raises(RouteTableError) as info:
        build_route_table(sc)
    msg = str(info.value)
    assert "station 'C' cannot be reached" in msg and str(path) in msg


def test_route_settings_change_the_cache_keys_but_wall_time_limits_do_not(tmp_path):
    from fleet.errors import InputFileError
    from fleet.routes import route_tasks

    base = load_scenario(write_case(tmp_path / "a", PAIR_SCENARIO, PAIR_LAYOUT))
    finer = load_scenario(
        write_case(tmp_path / "b", PAIR_SCENARIO, PAIR_LAYOUT, route_settings={"step_m": 1.0})
    )
    keys_a, keys_b = set(route_tasks(base)), set(route_tasks(finer))
    assert len(keys_a) == len(keys_b) == 2 and not keys_a & keys_b
    # A longer search limit decides whether a route is found in time, not which route a
    # finished search returns: the routes already planned keep their keys.
    limits = {"time_limit_s": 60}
    slow = load_scenario(
        write_case(tmp_path / "c", PAIR_SCENARIO, PAIR_LAYOUT, route_settings=limits)
    )
    assert set(route_tasks(slow)) == keys_a
    assert {t["settings"].time_limit_s for t in route_tasks(slow).values()} == {60}
    with pytest.raises(InputFileError) as info:
        load_scenario(
            write_case(tmp_path / "d", PAIR_SCENARIO, PAIR_LAYOUT, route_settings={"speed": 1})
        )
    assert info.value.key == "route_settings.speed" and "unknown key" in info.value.reason


def test_a_route_at_its_search_limit_names_the_stations_and_the_setting(tmp_path):
    # The paper's pure search with a 0.05 s limit: the straight interval through the box collides
    # and the search stops at its limit before the first offspring is taken out.
    layout = dict(PAIR_LAYOUT, bounds=[0, 0, 40, 16])
    layout["stations"] = [
        {"name": "A", "pose": [5.0, 5.0, 0.0], "kind": "load"},
        {"name": "B", "pose": [35.0, 5.0, 0.0], "kind": "unload"},
    ]
    layout["obstacles"] = [{"name": "box", "polygon": [[18, 0], [22, 0], [22, 8], [18, 8]]}]
    path = write_case(
        tmp_path,
        PAIR_SCENARIO,
        layout,
        travel_model="dynamic",
        route_method="seed",
        route_settings={"time_limit_s": 0.05},
    )
    with pytest.raises(RouteTableError) as info:
        build_route_table(load_scenario(path), cache_path=tmp_path / "routes.sqlite", workers=1)
    msg = str(info.value)
    assert str(path) in msg and "station 'A'" in msg and "station 'B'" in msg
    assert "planner status limit" in msg and "route_settings.time_limit_s" in msg
