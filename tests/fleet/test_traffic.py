"""Traffic management: head-on in a warehouse aisle, whole runs without overlap, KPIs, factor."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pandas as pd
import pytest
import shapely
import simpy
import yaml
from traffic_cases import CORRIDOR_SCENARIO, corridor_route_table, load_corridor, write_scenario

from fleet.errors import InputFileError
from fleet.layout import load_layout
from fleet.routes import Route, RouteSpec, RouteTable
from fleet.scenario import load_scenario
from fleet.sim import run_scenario
from fleet.sim.records import Recorder
from fleet.traffic import (
    WAIT_COLUMNS,
    TrafficManager,
    TrafficRecord,
    TrafficSpec,
    check_no_overlap,
    traffic_factor_curve,
    traffic_kpis,
)
from planner.geometry.collision import check_trajectory
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import evaluate_dynamics
from planner.vehicle.parameters import Vehicle, rbk

ROOT = Path(__file__).resolve().parents[2]
VEH = rbk()


# --- an independent dense check (shapely polygons rebuilt from the dynamics) ----------------
def _bodies(traj: Trajectory, start: float, grid: np.ndarray, vehicle: Vehicle) -> list[Any]:
    """Body rectangles at absolute times ``grid``; held at the ends outside the trip."""
    d = evaluate_dynamics(traj, vehicle, np.clip(grid - start, 0.0, traj.total_time))
    psi = np.where(np.isfinite(d.psi), d.psi, d.theta)
    rear, front, half = (
        vehicle.cg_to_rear_end_m,
        vehicle.length_m - vehicle.cg_to_rear_end_m,
        (vehicle.width_m / 2),
    )
    local = np.array([[-rear, -half], [front, -half], [front, half], [-rear, half]])
    out = []
    for x, y, p in zip(d.x, d.y, psi, strict=True):
        rot = np.array([[math.cos(p), -math.sin(p)], [math.sin(p), math.cos(p)]])
        out.append(shapely.Polygon(local @ rot.T + [x, y]))
    return out


def _min_gap(ta: Trajectory, sa: float, tb: Trajectory, sb: float, t_end: float) -> float:
    """Smallest body gap (m) over [0, t_end] on a 5 ms grid, each AGV held before and after."""
    grid = np.arange(0.0, t_end, 0.005)
    ra, rb = _bodies(ta, sa, grid, VEH), _bodies(tb, sb, grid, VEH)
    return float(min(a.distance(b) for a, b in zip(ra, rb, strict=True)))


# --- head-on in a narrow aisle of the warehouse ------------------------------------------------
def _path(segments: list[tuple[Any, ...]], step: float = 0.5) -> Trajectory:
    """Lines and arcs (radius 3 m) sampled every ``step`` m, driven at about 1.5 m/s."""
    pts: list[np.ndarray] = []
    for seg in segments:
        if seg[0] == "line":
            a, b = np.array(seg[1], float), np.array(seg[2], float)
            n = max(1, math.ceil(np.linalg.norm(b - a) / step))
            pts += [a + (b - a) * k / n for k in range(n)]
        else:
            _, c, r, t0, t1 = seg
            n = max(2, math.ceil(abs(t1 - t0) * r / step))
            pts += [
                np.array(c) + r * np.array([math.cos(t), math.sin(t)])
                for t in np.linspace(t0, t1, n, endpoint=False)
            ]
    pts.append(np.array(segments[-1][2], float))
    p = np.array(pts)
    durations = np.hypot(*np.diff(p, axis=0).T) / 1.5
    durations[0] = durations[-1] = 0.8  # slow enough to start and stop, short enough not to back up
    return Trajectory.from_points(p, durations)


def _aisle_routes() -> dict[tuple[str, str], Trajectory]:
    """Through aisle A1 (x 1.2-4.2 m, 3.0 m wide) of layouts/warehouse.yaml, in both directions."""
    r, pi = 3.0, math.pi
    north = _path(
        [
            ("line", (8, 3.5), (5.7, 3.5)),
            ("arc", (5.7, 6.5), r, -pi / 2, -pi),
            ("line", (2.7, 6.5), (2.7, 20.5)),
            ("arc", (5.7, 20.5), r, pi, pi / 2),
            ("line", (5.7, 23.5), (8, 23.5)),
        ]
    )
    south = _path(
        [
            ("line", (14, 21.5), (5.7, 21.5)),
            ("arc", (5.7, 18.5), r, pi / 2, pi),
            ("line", (2.7, 18.5), (2.7, 8.5)),
            ("arc", (5.7, 8.5), r, pi, 1.5 * pi),
            ("line", (5.7, 5.5), (14, 5.5)),
        ]
    )
    return {("S1", "N1"): north, ("N2", "S2"): south}


class _Model:
    """The parts of the cell model the traffic manager uses."""

    def __init__(self) -> None:
        self.env = simpy.Environment()
        self.rec = Recorder()
        self.parking: tuple[str, ...] = ()
        self.parking_set: frozenset[str] = frozenset()
        self.parking_claims: dict[str, Any] = {}

    def claim_parking(self, agv: Any, station: str) -> None:
        self.parking_claims[station] = agv


def _table(
    routes: dict[tuple[str, str], Trajectory], payloads: tuple[float, ...] = (0.0,)
) -> RouteTable:
    out = []
    for ((a, b), traj), payload in itertools.product(routes.items(), payloads):
        doc = {"passing_points": traj.points.tolist(), "intervals": traj.to_json_intervals()}
        out.append(
            Route(
                RouteSpec("rbk", a, b, payload),
                traj.total_time,
                traj.length(),
                math.nan,
                traj.total_time,
                "ok",
                0.0,
                doc,
            )
        )
    return RouteTable(tuple(out), "dynamic")


def test_head_on_in_warehouse_aisle_is_resolved_by_waiting() -> None:
    world = load_layout(ROOT / "layouts" / "warehouse.yaml").world()
    routes = _aisle_routes()
    for traj in routes.values():  # both routes really fit the 3.0 m aisle
        assert not check_trajectory(world, VEH, traj).collides
    north, south = routes[("S1", "N1")], routes[("N2", "S2")]
    # Released at the same moment without traffic management they collide in the aisle.
    assert _min_gap(north, 0.0, south, 0.0, 60.0) == 0.0

    stations = {
        "S1": SimpleNamespace(pose=(8.0, 3.5, math.pi), kind="load"),
        "N2": SimpleNamespace(pose=(14.0, 21.5, math.pi), kind="unload"),
    }
    scenario = SimpleNamespace(layout=SimpleNamespace(stations=stations), vehicles={"rbk": VEH})
    model = _Model()
    spec = TrafficSpec(clearance_m=0.1)
    manager = TrafficManager(model, scenario, _table(routes), spec)  # type: ignore[arg-type]
    travel = {(a, b, 0.0): t.total_time for (a, b), t in routes.items()}
    agvs = [
        SimpleNamespace(
            name=n,
            vehicle_type="rbk",
            travel=travel,
            travel_time=lambda o, d, p: travel[(o, d, p)],
            depart=lambda o, d, p: None,
        )
        for n in ("A", "B")
    ]
    manager.place("A", "rbk", "S1")
    manager.place("B", "rbk", "N2")
    env = model.env
    env.process(manager.drive(agvs[0], "S1", "N1", 0.0, "travel_empty", {}))  # type: ignore[arg-type]
    env.process(manager.drive(agvs[1], "N2", "S2", 0.0, "travel_empty", {}))  # type: ignore[arg-type]
    env.run(until=200.0)
    model.rec.close(200.0)
    _, intervals = model.rec.frames()
    record = manager.record()
    # A goes at once; B waits at its start (state "blocked"), on A, and then drives: no deadlock.
    assert list(record.waits["agv"]) == ["B"] and list(record.waits["waits_on"]) == ["A"]
    assert list(record.waits["resolution"]) == ["departed"] and not record.messages
    wait = float(record.waits["delay_s"].iloc[0])
    assert 0.0 < wait < 60.0
    blocked = intervals[(intervals["agv"] == "B") & (intervals["state"] == "blocked")]
    assert len(blocked) == 1 and math.isclose(float(blocked["end_s"].iloc[0]), wait)
    assert blocked["to_station"].iloc[0] == "S2"
    # The independent dense check: with B departing after its wait the bodies keep the clearance.
    assert _min_gap(north, 0.0, south, wait, 80.0) >= spec.clearance_m - 0.01
    # And the wait is not longer than needed by more than the step: earlier departures collide.
    assert _min_gap(north, 0.0, south, wait - 2 * spec.step_s, 80.0) < spec.clearance_m


# --- crossing routes, and a cycle of waits resolved by a detour -------------------------------
def _manager(
    routes: dict[tuple[str, str], Trajectory],
    stations: dict[str, tuple[float, float, float]],
    parking: tuple[str, ...] = (),
) -> tuple[TrafficManager, _Model, dict[str, Any]]:
    """A traffic manager over hand-built routes, with AGVs that know every route's time."""
    model = _Model()
    model.parking, model.parking_set = parking, frozenset(parking)
    layout = SimpleNamespace(
        stations={n: SimpleNamespace(pose=p, kind="parking") for n, p in stations.items()}
    )
    scenario = SimpleNamespace(layout=layout, vehicles={"rbk": VEH})
    table = _table(routes, (0.0, 100.0))
    manager = TrafficManager(model, scenario, table, TrafficSpec())  # type: ignore[arg-type]
    travel = {(a, b, 0.0): t.total_time for (a, b), t in routes.items()}
    travel |= {(a, b, 100.0): t.total_time for (a, b), t in routes.items()}
    agvs = {
        n: SimpleNamespace(
            name=n,
            vehicle_type="rbk",
            travel=travel,
            travel_time=lambda o, d, p, tr=travel: tr[(o, d, p)],
            depart=lambda o, d, p: None,
            make_way=lambda: False,
        )
        for n in ("A", "B")
    }
    return manager, model, agvs


def test_crossing_routes_released_together_never_overlap() -> None:
    # Two straight routes crossing at right angles, both 20 m, released at the same moment: the
    # bodies would meet at the crossing; with traffic management the second one waits.
    east = _path([("line", (10, 20), (30, 20))])
    north = _path([("line", (20, 10), (20, 30))])
    assert _min_gap(east, 0.0, north, 0.0, 30.0) == 0.0
    stations = {"W": (10.0, 20.0, 0.0), "E": (30.0, 20.0, 0.0)}
    stations |= {"S": (20.0, 10.0, math.pi / 2), "N": (20.0, 30.0, math.pi / 2)}
    manager, model, agvs = _manager({("W", "E"): east, ("S", "N"): north}, stations)
    manager.place("A", "rbk", "W")
    manager.place("B", "rbk", "S")
    env = model.env
    env.process(manager.drive(agvs["A"], "W", "E", 0.0, "travel_empty", {}))  # type: ignore[arg-type]
    env.process(manager.drive(agvs["B"], "S", "N", 0.0, "travel_empty", {}))  # type: ignore[arg-type]
    env.run(until=100.0)
    waits = manager.record().waits
    assert list(waits["agv"]) == ["B"] and list(waits["resolution"]) == ["departed"]
    delay = float(waits["delay_s"].iloc[0])
    # Dense, independent: the bodies keep the clearance at every 5 ms, each held at its ends.
    assert _min_gap(east, 0.0, north, delay, 60.0) >= TrafficSpec().clearance_m - 0.01
    assert _min_gap(east, 0.0, north, delay - 2 * TrafficSpec().step_s, 60.0) < 0.1


@pytest.mark.parametrize("first", ["A", "B"])
def test_cycle_of_waits_on_each_other_station_ends_by_a_detour(first: str) -> None:
    # A (loaded) at P waits to drive to D, where B (empty) stands waiting to drive to P: each
    # waits for the other's station, on one lane (neither can go first). B drives to the free
    # parking station K first and on to P from there, at once, whichever started waiting first.
    stations = {"P": (10.0, 10.0, 0.0), "D": (30.0, 10.0, 0.0), "K": (20.0, 25.0, math.pi / 2)}
    routes = {
        ("P", "D"): _path([("line", (10, 10), (30, 10))]),
        ("D", "P"): _path([("line", (30, 10), (10, 10))]),
        ("D", "K"): _path([("line", (30, 10), (20, 25))]),
        ("K", "P"): _path([("line", (20, 25), (10, 10))]),
    }
    manager, model, agvs = _manager(routes, stations, parking=("K",))
    manager.place("A", "rbk", "P")
    manager.place("B", "rbk", "D")
    env = model.env
    trips = {
        "A": manager.drive(agvs["A"], "P", "D", 100.0, "travel_loaded", {}),  # type: ignore[arg-type]
        "B": manager.drive(agvs["B"], "D", "P", 0.0, "travel_empty", {}),  # type: ignore[arg-type]
    }
    env.process(trips[first])
    env.process(trips["B" if first == "A" else "A"])
    env.run(until=300.0)
    model.rec.close(300.0)
    record = manager.record()
    waits = record.waits.set_index("agv")
    assert record.n_forced == 0 and record.n_deadlocks == 1
    assert record.messages == (
        "t=0.0 s: a cycle of waits (B -> A -> B): B (empty, at D) drives to K first",
    )
    assert waits.loc["B", "resolution"] == "detour" and waits.loc["B", "departure_s"] == 0.0
    assert waits.loc["A", "waits_on"] == "B" and waits.loc["A", "resolution"] == "departed"
    # A leaves P once B has cleared D; B reaches P after A has left it.
    _, intervals = model.rec.frames()
    trips_b = intervals[(intervals["agv"] == "B") & (intervals["state"] != "blocked")]
    assert list(zip(trips_b["from_station"], trips_b["to_station"], strict=True)) == [
        ("D", "K"),
        ("K", "P"),
    ]
    assert float(waits.loc["A", "departure_s"]) < routes[("D", "K")].total_time + 10.0
    agv_specs = [
        SimpleNamespace(name=n, vehicle_type="rbk", home=h) for n, h in (("A", "P"), ("B", "D"))
    ]
    scenario = SimpleNamespace(
        agvs=lambda: agv_specs,
        vehicles={"rbk": VEH},
        layout=SimpleNamespace(
            stations={n: SimpleNamespace(pose=p, kind="parking") for n, p in stations.items()}
        ),
    )
    report = check_no_overlap(intervals, _table(routes, (0.0, 100.0)), scenario)  # type: ignore[arg-type]
    assert report.ok and report.n_trips == 3, report.summary()


def test_first_come_first_served_at_a_station() -> None:
    # A waits to drive to G, where C stands. When C leaves, B (which has not waited) asks for
    # G in the same instant, before A is woken: B waits behind A, and A goes first.
    stations = {"A0": (5.0, 10.0, 0.0), "B0": (25.0, 20.0, -math.pi / 2), "G": (25.0, 10.0, 0.0)}
    stations["X"] = (45.0, 10.0, 0.0)
    routes = {
        ("A0", "G"): _path([("line", (5, 10), (25, 10))]),
        ("B0", "G"): _path([("line", (25, 20), (25, 10))]),
        ("G", "X"): _path([("line", (25, 10), (45, 10))]),
    }
    manager, model, agvs = _manager(routes, stations)
    agvs["C"] = SimpleNamespace(**{**vars(agvs["A"]), "name": "C"})
    for name, home in (("A", "A0"), ("B", "B0"), ("C", "G")):
        manager.place(name, "rbk", home)
    env = model.env

    def later(delay: float, trip: Any) -> Any:
        yield env.timeout(delay)
        yield from trip

    env.process(later(10.0, manager.drive(agvs["C"], "G", "X", 0.0, "travel_empty", {})))  # type: ignore[arg-type]
    env.process(later(10.0, manager.drive(agvs["B"], "B0", "G", 0.0, "travel_empty", {})))  # type: ignore[arg-type]
    env.process(manager.drive(agvs["A"], "A0", "G", 0.0, "travel_empty", {}))  # type: ignore[arg-type]
    env.run(until=200.0)
    waits = manager.record().waits.set_index("agv")
    assert waits.loc["A", "waits_on"] == "C" and waits.loc["A", "departure_s"] == 10.0
    # B may go once A has left G again, which A never does here: B still waits on A.
    assert list(waits.index) == ["A"] and manager.waiting == {"B": ("A",)}


def test_describe_waits_names_the_chain() -> None:
    manager, _, _ = _manager({}, {"P": (10.0, 10.0, 0.0)})
    manager.waiting = {"A": ("B",), "B": ("C",)}
    manager.station_of = {"A": "P", "B": "D", "C": "E"}
    text = manager.describe_waits("A")
    assert text == "A waits on B (at or bound for D); B waits on C (at or bound for E)"


# --- whole runs in the corridor cell ---------------------------------------------------------
def _fleet(n: int) -> dict[str, Any]:
    return {**CORRIDOR_SCENARIO["fleet"], "agvs": {"rbk": n}}


def test_corridor_run_waits_end_and_no_footprints_overlap(tmp_path: Path) -> None:
    scenario, table = load_corridor(tmp_path, fleet=_fleet(4), horizon_s=3600)
    result = run_scenario(scenario, table, 5)
    record = result.traffic
    assert record is not None and record.n_trips > 100
    # Every wait ended with a departure (none forced), and the run names who waited on whom.
    assert record.n_forced == 0 and all("a cycle" in m for m in record.messages)
    waits = record.waits
    assert len(waits) > 0 and (waits["departure_s"] >= waits["request_s"]).all()
    assert waits["waits_on"].str.len().gt(0).all()
    assert (waits["delay_s"] < TrafficSpec().max_wait_s).all()
    report = check_no_overlap(result.agv_intervals, table, scenario)
    assert report.ok, report.summary()
    # The traffic waits are in agv_intervals as state "blocked" with the trip they wait for.
    blocked = result.agv_intervals[result.agv_intervals["state"] == "blocked"]
    assert len(blocked) >= (waits["delay_s"] > 0).sum() and (blocked["to_station"] != "").all()
    k = result.kpis
    assert 0.0 < k["traffic_delayed_share"] < 1.0 and k["traffic_delay_mean_s"] > 0.0
    assert k["traffic_forced"] == 0.0 and k["traffic_blocked_s.AGV1"] >= 0.0


def test_overlap_check_finds_what_an_independent_check_finds(tmp_path: Path) -> None:
    scenario, table = load_corridor(
        tmp_path, fleet=_fleet(2), horizon_s=900, traffic={"enabled": False}
    )
    result = run_scenario(scenario, table, 5)
    assert result.traffic is None
    report = check_no_overlap(result.agv_intervals, table, scenario)
    assert not report.ok  # without traffic management the AGVs drive through each other
    first = report.overlaps[0]
    # Rebuild both AGVs' positions at the reported time from the intervals, independently.
    iv = result.agv_intervals
    t = first.time_s

    def body(agv: str) -> Any:
        rows = iv[(iv["agv"] == agv) & (iv["start_s"] <= t)].sort_values("start_s")
        trips = rows[rows["state"].isin(["travel_empty", "travel_loaded", "parking"])]
        last = trips.iloc[-1]
        traj = table.trajectory(last["from_station"], last["to_station"], last["payload_kg"])
        assert traj is not None
        return _bodies(traj, float(last["start_s"]), np.array([t]), VEH)[0]

    assert body(first.agv).intersects(body(first.other))


def test_throughput_with_traffic_never_above_without(tmp_path: Path) -> None:
    # A saturated corridor (parts released faster than four AGVs can move them).
    parts = {**CORRIDOR_SCENARIO["part_types"]}
    parts["east"] = {**parts["east"], "release": {"kind": "poisson", "rate_per_h": 120}}
    for seed in (1, 2, 3):
        out = {}
        for on in (True, False):
            scenario, table = load_corridor(
                tmp_path,
                fleet=_fleet(4),
                horizon_s=2400,
                part_types=parts,
                traffic={"enabled": on},
            )
            out[on] = run_scenario(scenario, table, seed).kpis["throughput_per_h"]
        assert out[True] <= out[False], (seed, out)


def test_swap_of_two_agvs_without_parking_is_resolved(tmp_path: Path) -> None:
    # Two stations on either side of a two-lane corridor and no parking: AGV1 waits at A to
    # carry a part to B where AGV2 stands, AGV2 is sent empty to A: each waits on the other's
    # pose. One goes first when the other can leave before it arrives (they pass on two lanes).
    layout = {
        "name": "swap",
        "bounds": [0, 0, 64, 20],
        "stations": [
            {"name": "A", "pose": [10.0, 5.0, -math.pi / 2], "kind": "load"},
            {"name": "B", "pose": [40.0, 15.0, math.pi / 2], "kind": "unload"},
        ],
    }
    fleet = {
        "agvs": {"rbk": 2},
        "home_stations": ["A", "B"],
        "load_time_s": 10,
        "unload_time_s": 10,
    }
    parts = {
        "box": {
            "mass_kg": 50,
            "source": "A",
            "sink": "B",
            "release": {"kind": "poisson", "rate_per_h": 40},
        }
    }
    path = write_scenario(tmp_path, layout, fleet=fleet, machines={}, part_types=parts)
    scenario = load_scenario(path)
    table = corridor_route_table(scenario, {("A", "B"): 8.5, ("B", "A"): 11.5})
    result = run_scenario(scenario, table, 3)
    record = result.traffic
    assert record is not None and record.n_forced == 0
    assert (record.waits["resolution"] == "cycle").sum() > 0
    assert any("a cycle" in m for m in record.messages)
    assert result.kpis["traffic_cycles"] > 0 and result.kpis["traffic_forced"] == 0.0
    assert check_no_overlap(result.agv_intervals, table, scenario).ok
    # The cell keeps up with the releases (no AGV stays stuck).
    assert result.kpis["throughput_per_h"] > 30.0


# --- KPIs and the traffic factor, on hand-made records ---------------------------------------
def test_traffic_kpis_hand_case() -> None:
    waits = pd.DataFrame(
        [
            ("A", "x", "y", 0.0, 100.0, 110.0, 10.0, "B", "departed", "x", 2),
            ("B", "y", "x", 0.0, 200.0, 230.0, 30.0, "A", "departed", "y", 3),
            ("A", "x", "y", 0.0, 10.0, 20.0, 10.0, "B", "departed", "x", 1),  # before warm-up
        ],
        columns=list(WAIT_COLUMNS),
    )
    record = TrafficRecord(waits, (), 5, 0.1)
    intervals = pd.DataFrame(
        {
            "agv": ["A", "A", "B", "B", "A"],
            "state": ["travel_empty", "travel_loaded", "travel_empty", "parking", "idle"],
            "start_s": [110.0, 150.0, 230.0, 300.0, 400.0],
        }
    )
    k = traffic_kpis(record, intervals, ["A", "B", "C"], warmup_s=50.0, horizon_s=1050.0)
    assert k["traffic_trips"] == 4.0
    assert k["traffic_delayed_share"] == pytest.approx(2 / 4)
    assert k["traffic_delay_mean_s"] == pytest.approx(20.0)
    assert k["traffic_blocked_s.A"] == 10.0 and k["traffic_blocked_s.B"] == 30.0
    assert k["traffic_blocked_s.C"] == 0.0
    assert k["traffic_blocked_share"] == pytest.approx((10 + 30 + 0) / 3 / 1000.0)
    assert k["traffic_forced"] == 0.0 and k["traffic_cycles"] == 0.0


def test_traffic_factor_curve_pairs_seeds() -> None:
    runs = pd.DataFrame(
        {
            "fleet.agvs.rbk": [2, 2, 2, 2, 4, 4, 4, 4],
            "traffic.enabled": [True, True, False, False, "true", "true", "false", "false"],
            "seed": [1, 2, 1, 2, 1, 2, 1, 2],
            "throughput_per_h": [9.0, 11.0, 10.0, 10.0, 15.0, 17.0, 20.0, 20.0],
        }
    )
    curve = traffic_factor_curve(runs, "fleet.agvs.rbk")
    assert list(curve["fleet.agvs.rbk"]) == [2, 4]
    assert curve["traffic_factor"].tolist() == pytest.approx([1.0, 0.8])
    # Paired ratios 0.75 and 0.85 at 4 AGVs: mean 0.8 +- t(0.975, 1) * 0.0707 / sqrt(2).
    half = 12.706204736 * np.std([0.75, 0.85], ddof=1) / math.sqrt(2)
    assert curve["traffic_factor_low"].iloc[1] == pytest.approx(0.8 - half)
    assert curve["n"].tolist() == [2, 2]


# --- scenario keys ---------------------------------------------------------------------------
def test_scenario_traffic_keys(tmp_path: Path) -> None:
    on = load_scenario(write_scenario(tmp_path))
    assert on.spec.traffic.enabled and on.spec.traffic.clearance_m == 0.1
    with pytest.raises(InputFileError, match=r"traffic\.clearance_m"):
        load_scenario(write_scenario(tmp_path, traffic={"clearance_m": -1}))
    with pytest.raises(InputFileError, match="traffic"):
        load_scenario(write_scenario(tmp_path, traffic={"enabld": True}))
    with pytest.raises(InputFileError, match="constant_speed"):
        load_scenario(write_scenario(tmp_path, travel_model="constant_speed"))
    # Without a traffic key a constant-speed scenario loads: traffic stays on by default and
    # applies to the dynamic model only (the constant-speed model has no trajectories).
    data = {k: v for k, v in CORRIDOR_SCENARIO.items() if k != "traffic"}
    data["travel_model"] = "constant_speed"
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump(data), encoding="utf-8")
    assert load_scenario(plain).spec.traffic.enabled


# --- the command -----------------------------------------------------------------------------
def test_check_traffic_command(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import fleet.routes
    from fleet.cli import main

    codes = {}
    for on in (True, False):
        folder = tmp_path / f"run-{on}"
        folder.mkdir()
        scenario, table = load_corridor(
            folder, fleet=_fleet(3), horizon_s=1200, traffic={"enabled": on}
        )
        monkeypatch.setattr(fleet.routes, "build_route_table", lambda *a, t=table, **k: t)
        run_scenario(scenario, table, 5).agv_intervals.to_parquet(folder / "agv_intervals.parquet")
        codes[on] = main(["check-traffic", str(scenario.path), "--results", str(folder)])
        out = capsys.readouterr().out
        assert ("no overlap" in out) == on and ("overlaps" in out) != on
    assert codes == {True: 0, False: 1}
    assert main(["check-traffic", str(scenario.path), "--results", str(tmp_path / "none")]) == 2


def test_traffic_kpi_units_registered() -> None:
    from fleet.metrics import kpi_unit
    from fleet.traffic import TRAFFIC_KPI_UNITS

    for name, unit in TRAFFIC_KPI_UNITS.items():
        assert kpi_unit(name) == unit
    assert kpi_unit("traffic_blocked_s.AGV3") == "s"
