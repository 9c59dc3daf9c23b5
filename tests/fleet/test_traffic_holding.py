"""Holding points on the way, on an open floor with routes planned by the route planner.

The reference answers are computed here from the planned trajectories alone: footprints placed by
hand (CG position, heading of the velocity, the vehicle rectangle grown by half the clearance on
every side) and intersected with shapely, every 5 ms — not by the traffic manager's own sampled
space-time tests.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from holding_cases import (
    CROSSING_LAYOUT,
    TRIANGLE_LAYOUT,
    crossing_scenario,
    cycle_scenario,
    load_case,
    one_part,
)
from shapely.geometry import Polygon

from fleet.dashboard.run_data import playback
from fleet.dashboard.timeline import timeline_data
from fleet.routes import RouteTable
from fleet.scenario import Scenario
from fleet.sim import run_scenario
from fleet.traffic import check_no_overlap
from planner.timing.trajectory import Trajectory

CLEARANCE_M = 0.1
SPACING_M = 0.01
#: What the reservations keep between bodies at their samples: the clearance plus the sampling
#: margin (TrafficSpec.kept_gap_m).
KEPT_GAP_M = CLEARANCE_M + SPACING_M
STEP_S = 0.1


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One route cache for the module: each route is planned once."""
    return tmp_path_factory.mktemp("cache") / "routes.sqlite"


def _bodies(
    scenario: Scenario, traj: Trajectory, start_s: float, times: np.ndarray, gap_m: float
) -> list[Polygon]:
    """The body rectangle along ``traj`` departing at ``start_s``, at absolute ``times``, grown
    by ``gap_m / 2`` on every side."""
    v = scenario.vehicles["rbk"]
    g = gap_m / 2.0
    front, rear = v.length_m - v.cg_to_rear_end_m + g, v.cg_to_rear_end_m + g
    half = v.width_m / 2.0 + g
    tau = np.clip(times - start_s, 0.0, traj.total_time)
    pos = np.asarray(traj.evaluate(tau))
    vel = np.asarray(traj.evaluate(tau, 1))
    moving = np.hypot(vel[:, 0], vel[:, 1]) > 1e-3
    heading = np.arctan2(vel[:, 1], vel[:, 0])
    # At rest (both ends) the body keeps the heading of the nearest moving sample.
    idx = np.flatnonzero(moving)
    heading = heading[idx[np.clip(np.searchsorted(idx, np.arange(len(tau))), 0, len(idx) - 1)]]
    out = []
    for (x, y), h in zip(pos, heading, strict=True):
        c, s = math.cos(h), math.sin(h)
        local = [(-rear, -half), (front, -half), (front, half), (-rear, half)]
        out.append(Polygon([(x + c * a - s * b, y + s * a + c * b) for a, b in local]))
    return out


def _meet(
    scenario: Scenario,
    a: Trajectory,
    a_start: float,
    b: Trajectory,
    b_start: float,
    gap_m: float = CLEARANCE_M,
) -> bool:
    """Whether the two trips, departing at the given times (s), ever bring the bodies closer
    than ``gap_m`` while both drive."""
    t0 = max(a_start, b_start)
    t1 = min(a_start + a.total_time, b_start + b.total_time)
    if t1 <= t0:
        return False
    times = np.arange(t0, t1 + 0.005, 0.005)
    pa = _bodies(scenario, a, a_start, times, gap_m)
    pb = _bodies(scenario, b, b_start, times, gap_m)
    return bool(shapely.intersects(np.array(pa), np.array(pb)).any())


def _trips(result: object, agv: str) -> list[tuple[str, float, float, str, str]]:
    iv = result.agv_intervals  # type: ignore[attr-defined]
    mine = iv[(iv["agv"] == agv) & iv["state"].isin(["travel_loaded", "blocked"])]
    return list(
        mine[["state", "start_s", "end_s", "from_station", "to_station"]].itertuples(index=False)
    )


def _crossing(tmp: Path, cache: Path) -> tuple[Scenario, RouteTable]:
    data = crossing_scenario(0.25)
    data["traffic"] = {
        "enabled": True,
        "clearance_m": CLEARANCE_M,
        "spacing_m": SPACING_M,
        "step_s": STEP_S,
    }
    return load_case(tmp, CROSSING_LAYOUT, data, cache)


def test_crossing_waits_at_the_holding_point_exactly_until_the_crossing_is_clear(
    tmp_path: Path, cache: Path
) -> None:
    scenario, table = _crossing(tmp_path, cache)
    # The south-north route passes over H; its two legs are routes of the table.
    assert table.holds == {("rbk", "S", "N", 100.0): ("H",)}
    to_h, from_h = table.trajectory("S", "H", 100.0), table.trajectory("H", "N", 100.0)
    direct, east = table.trajectory("S", "N", 100.0), table.trajectory("W", "E", 100.0)
    assert to_h is not None and from_h is not None and direct is not None and east is not None
    result = run_scenario(scenario, table)
    ((_, e_dep, _, _, _),) = _trips(result, "AGV1")
    legs = _trips(result, "AGV2")
    assert [(s, a, b) for s, _, _, a, b in legs] == [
        ("travel_loaded", "S", "H"),
        ("blocked", "H", "N"),
        ("travel_loaded", "H", "N"),
    ]
    s_dep, arrival, h_dep = legs[0][1], legs[1][1], legs[2][1]
    assert e_dep == pytest.approx(15.0) and s_dep == pytest.approx(15.25)
    assert arrival == pytest.approx(s_dep + to_h.total_time)
    # Why it stopped: driven through, the route would have met AGV1 at the crossing; the leg to H
    # does not.
    assert _meet(scenario, direct, s_dep, east, e_dep)
    assert not _meet(scenario, to_h, s_dep, east, e_dep)
    # The reference: the first departure from H (on the search grid from the arrival) at which
    # the bodies keep the gap the reservations keep.
    k = 0
    while _meet(scenario, from_h, arrival + k * STEP_S, east, e_dep, KEPT_GAP_M):
        k += 1
    reference = arrival + k * STEP_S
    assert k > 0  # it did have to wait
    assert h_dep == pytest.approx(reference, abs=1e-6)
    record = result.traffic
    assert record is not None and record.n_forced == 0 and record.n_holds == 1
    waits = record.waits
    assert list(waits["place"]) == ["H"] and list(waits["waits_on"]) == ["AGV1"]
    assert waits["delay_s"].iloc[0] == pytest.approx(reference - arrival, abs=1e-6)
    # The blocked interval says where AGV2 waits and for whom, as the wait record does.
    iv = result.agv_intervals
    blocked = iv[iv["state"] == "blocked"]
    assert list(zip(blocked["agv"], blocked["from_station"], blocked["waits_on"], strict=True)) == [
        ("AGV2", "H", "AGV1")
    ]
    assert (iv.loc[iv["state"] != "blocked", "waits_on"] == "").all()
    # the timeline's exact intervals (its hover when zoomed in) carry the place and the AGV
    exact = timeline_data(iv, ("blocked", "travel_empty")).exact
    (i,) = [k for k, s in enumerate(exact["state"]) if s == 0]
    names = exact["names"]
    assert names[exact["waits"][i]] == "AGV1" and names[exact["from"][i]] == "H"
    poses = {n: st.pose for n, st in scenario.layout.stations.items()}
    mid = np.array([0.5 * (arrival + h_dep)])
    frames = playback(iv, result.events, {}, poses, scenario.vehicles["rbk"], mid)
    k = frames.agvs.index("AGV2")
    assert frames.states[0, k] == "blocked" and frames.notes[0, k] == "at H, yields to AGV1"
    assert (frames.x[0, k], frames.y[0, k]) == pytest.approx(poses["H"][:2])
    report = check_no_overlap(result.agv_intervals, table, scenario, clearance_m=CLEARANCE_M)
    assert report.ok, report.summary()


def test_three_loaded_agvs_waiting_round_a_cycle_all_deliver(tmp_path: Path, cache: Path) -> None:
    scenario, table = load_case(tmp_path, TRIANGLE_LAYOUT, cycle_scenario(), cache)
    result = run_scenario(scenario, table)
    record = result.traffic
    assert record is not None and record.n_forced == 0
    # Each AGV, loaded, waits on the next one's station: the cycle is found when it closes and
    # its three legs are reserved at once.
    assert record.n_deadlocks == 1
    assert sorted(record.waits["resolution"]) == ["cycle"] * 3
    # Each blocked interval names the AGV it yields to: together they close the cycle.
    iv = result.agv_intervals
    blocked = iv[iv["state"] == "blocked"]
    yields = dict(zip(blocked["agv"], blocked["waits_on"], strict=True))
    assert len(yields) == 3 and set(yields.values()) == set(yields)
    start = next(iter(yields))
    assert yields[yields[yields[start]]] == start
    assert len(record.messages) == 1 and "a cycle of waits" in record.messages[0]
    events = result.events
    exits = events[(events["kind"] == "part") & (events["event"] == "exit")]
    assert len(exits) == 3  # every part reached its sink
    report = check_no_overlap(result.agv_intervals, table, scenario, clearance_m=CLEARANCE_M)
    assert report.ok, report.summary()


def test_a_single_agv_never_waits(tmp_path: Path, cache: Path) -> None:
    data = crossing_scenario(0.25)
    data["fleet"] = {**data["fleet"], "agvs": {"rbk": 1}, "home_stations": ["W"]}
    scenario, table = load_case(tmp_path, CROSSING_LAYOUT, data, cache)
    assert table.holds  # it could stop on the way ...
    result = run_scenario(scenario, table)
    record = result.traffic
    assert record is not None and record.n_trips == 3  # W -> E, E -> S, S -> N (over H)
    # ... but nothing is ever in its way: one leg per trip, no wait, no blocked time.
    assert record.waits.empty and record.n_holds == 0 and not record.messages
    iv = result.agv_intervals
    assert "blocked" not in set(iv["state"])
    assert "H" not in set(iv["from_station"]) | set(iv["to_station"])
    assert result.kpis["traffic_blocked_share"] == 0.0


def test_playback_shows_the_agv_standing_at_the_holding_point(tmp_path: Path, cache: Path) -> None:
    from fleet.dashboard import run_data as rd

    scenario, table = _crossing(tmp_path, cache)
    result = run_scenario(scenario, table)
    legs = _trips(result, "AGV2")
    wait_start, wait_end = legs[1][1], legs[1][2]
    routes = {}
    for r in table.routes:
        s = r.spec
        traj = table.trajectory(s.from_station, s.to_station, s.payload_kg, s.vehicle_type)
        assert traj is not None
        key = rd.route_key(s.from_station, s.to_station, s.payload_kg)
        routes[key] = rd.PlannedRoute(key, traj, scenario.vehicles["rbk"].with_payload(100.0))
    poses = {n: st.pose for n, st in scenario.layout.stations.items()}
    times = np.array([0.5 * (wait_start + wait_end), legs[0][1] + 1.0])
    pb = rd.playback(
        result.agv_intervals, result.events, routes, poses, scenario.vehicles["rbk"], times
    )
    j = pb.agvs.index("AGV2")
    # Waiting: blocked, standing at H's pose; a second earlier on the leg to H: between S and H.
    assert pb.states[0, j] == "blocked"
    assert (pb.x[0, j], pb.y[0, j]) == pytest.approx(poses["H"][:2])
    assert pb.states[1, j] == "travel_loaded" and poses["S"][1] < pb.y[1, j] < poses["H"][1]


def test_holding_points_along_a_route_need_its_path_and_heading(tmp_path: Path) -> None:
    from fleet.layout import parse_layout
    from fleet.traffic.holding import holds_along, leg_pairs
    from planner.vehicle.parameters import rbk

    data = {
        "name": "line",
        "bounds": [0, 0, 40, 20],
        "stations": [
            {"name": "A", "pose": [5.0, 10.0, 0.0], "kind": "load"},
            {"name": "B", "pose": [35.0, 10.0, 0.0], "kind": "unload"},
            {"name": "on", "pose": [20.0, 10.5, 0.0], "kind": "holding"},
            {"name": "far", "pose": [27.0, 12.0, 0.0], "kind": "holding"},  # 2 m off the path
            {"name": "against", "pose": [12.0, 10.0, math.pi], "kind": "holding"},
            {"name": "near-end", "pose": [32.0, 10.0, 0.0], "kind": "holding"},
            {"name": "wp", "pose": [15.0, 10.0, 0.0], "kind": "waypoint"},
        ],
    }
    layout = parse_layout(data, tmp_path / "line.yaml")
    traj = Trajectory.from_points([(5.0 + k, 10.0) for k in range(31)], np.full(30, 0.5))
    found = holds_along(
        traj, layout, radius_m=1.0, heading_rad=0.35, end_gap_m=4.0, max_holds=2, exclude=()
    )
    assert found == ("on",)
    assert leg_pairs("A", "B", ("on",)) == [("A", "on"), ("on", "B")]
    assert leg_pairs("A", "B", ("h1", "h2")) == [
        ("A", "h1"),
        ("h1", "h2"),
        ("h1", "B"),
        ("h2", "B"),
    ]
    # Holding points lie on the ways: never kept out of a route's world; other stations are.
    names = {o.name for o in layout.route_world("A", "B", rbk()).obstacles}
    assert "station:wp" in names
    assert not names & {"station:on", "station:far", "station:against", "station:near-end"}


def test_cycles_of_waits_of_any_length_are_found_through_the_agv_asking() -> None:
    from fleet.traffic.deadlock import find_cycle

    waiting = {"A": ("B",), "B": ("X", "C"), "C": ("D",), "D": ("A",), "X": ("Y",)}
    assert find_cycle(waiting, "A") == ("A", "B", "C", "D")
    assert find_cycle(waiting, "C") == ("C", "D", "A", "B")
    assert find_cycle(waiting, "X") == ()  # waits on the cycle, is not on it
    assert find_cycle({"A": ("B",), "B": ("A",)}, "B") == ("B", "A")
    assert find_cycle({}, "A") == ()


def test_no_stop_on_the_way_in_front_of_an_agv_standing_at_the_goal(
    tmp_path: Path, cache: Path
) -> None:
    # AGV2 stands idle at N, the goal of AGV1's trip S -> N (over H). Its leg to H would be free,
    # but the rest of the way from H meets AGV2 for good: AGV1 waits at S (not in the aisle at
    # H) until AGV2, asked to make way, leaves for the parking station P.
    layout = copy.deepcopy(CROSSING_LAYOUT)
    layout["stations"].append({"name": "P", "pose": [8.0, 42.0, 0.0], "kind": "parking"})
    data = crossing_scenario(0.0)
    data["fleet"] = {
        **data["fleet"],
        "home_stations": ["S", "N"],
        "parking_stations": ["P"],
        "idle_delay_s": 200,
    }
    data["part_types"] = {"north": one_part("S", "N", 0.0)}
    scenario, table = load_case(tmp_path, layout, data, cache)
    assert table.holds[("rbk", "S", "N", 100.0)] == ("H",)
    result = run_scenario(scenario, table)
    record = result.traffic
    assert record is not None and record.n_forced == 0 and record.n_holds == 0
    legs = _trips(result, "AGV1")
    assert [(s, a, b) for s, _, _, a, b in legs] == [
        ("blocked", "S", "N"),
        ("travel_loaded", "S", "N"),
    ]
    iv = result.agv_intervals
    parked = iv[(iv["agv"] == "AGV2") & (iv["state"] == "parking")]
    assert list(parked["from_station"]) == ["N"] and parked["start_s"].iloc[0] == legs[0][1]
    assert list(record.waits["place"]) == ["S"] and list(record.waits["waits_on"]) == ["AGV2"]
    report = check_no_overlap(result.agv_intervals, table, scenario, clearance_m=CLEARANCE_M)
    assert report.ok, report.summary()
