"""A small hand-made results folder (the "Simulation results" contract) for the dashboard tests.

Two AGVs on the shipped cell layout; every trip follows a one-interval (straight, rest-to-rest)
trajectory between the two stations, whose position at local time τ over duration T is
p0 + (p1 - p0)(3 s² - 2 s³), s = τ / T: a closed form the tests compare against.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fleet.layout import load_layout
from fleet.sim.records import EVENT_COLUMNS, INTERVAL_COLUMNS
from fleet.trajectory_io import trajectory_document
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import rbk

LAYOUT = Path(__file__).resolve().parents[2] / "layouts" / "fmc-cell.yaml"
TRIP_S = 20.0  # every trip lasts 20 s
HORIZON_S = 400.0
WARMUP_S = 50.0

# per AGV: (state, start_s, end_s, from, to, payload, station where the state begins, part)
PLAN: dict[str, list[tuple[str, float, float, str, str, float, str, str]]] = {
    "AGV1": [
        ("idle", 0.0, 40.0, "", "", 0.0, "park-1", ""),
        ("travel_empty", 40.0, 60.0, "park-1", "load", 0.0, "park-1", "P1"),
        ("loading", 60.0, 75.0, "", "", 120.0, "load", "P1"),
        ("travel_loaded", 75.0, 95.0, "load", "M1-in", 120.0, "load", "P1"),
        ("unloading", 95.0, 110.0, "", "", 120.0, "M1-in", "P1"),
        ("idle", 110.0, 200.0, "", "", 0.0, "M1-in", ""),
        ("travel_empty", 200.0, 220.0, "M1-in", "M1-out", 0.0, "M1-in", "P1"),
        ("loading", 220.0, 235.0, "", "", 120.0, "M1-out", "P1"),
        ("travel_loaded", 235.0, 255.0, "M1-out", "unload", 120.0, "M1-out", "P1"),
        ("unloading", 255.0, 270.0, "", "", 120.0, "unload", "P1"),
        ("idle", 270.0, 330.0, "", "", 0.0, "unload", ""),
        ("parking", 330.0, 350.0, "unload", "park-1", 0.0, "unload", ""),
        ("idle", 350.0, HORIZON_S, "", "", 0.0, "park-1", ""),
    ],
    "AGV2": [
        ("idle", 0.0, 150.0, "", "", 0.0, "park-2", ""),
        ("travel_empty", 150.0, 170.0, "park-2", "load", 0.0, "park-2", "P2"),
        ("loading", 170.0, 185.0, "", "", 60.0, "load", "P2"),
        ("travel_loaded", 185.0, 205.0, "load", "M1-in", 60.0, "load", "P2"),
        ("blocked", 205.0, 215.0, "", "", 60.0, "M1-in", "P2"),
        ("unloading", 215.0, 230.0, "", "", 60.0, "M1-in", "P2"),
        ("idle", 230.0, HORIZON_S, "", "", 0.0, "M1-in", ""),
    ],
}

# part events: (time_s, event, part, part type, station)
PART_EVENTS = [
    (10.0, "release", "P1", "housing", "load"),
    (10.0, "request", "P1", "housing", "load"),
    (60.0, "pickup", "P1", "housing", "load"),
    (110.0, "deliver", "P1", "housing", "M1-in"),
    (110.0, "start", "P1", "housing", "M1-in"),
    (120.0, "release", "P2", "shaft", "load"),
    (120.0, "request", "P2", "shaft", "load"),
    (170.0, "pickup", "P2", "shaft", "load"),
    (190.0, "finish", "P1", "housing", "M1-in"),
    (190.0, "output", "P1", "housing", "M1-out"),
    (190.0, "request", "P1", "housing", "M1-out"),
    (220.0, "pickup", "P1", "housing", "M1-out"),
    (230.0, "deliver", "P2", "shaft", "M1-in"),
    (270.0, "deliver", "P1", "housing", "unload"),
    (270.0, "exit", "P1", "housing", "unload"),
    (300.0, "start", "P2", "shaft", "M1-in"),
]

KPIS = {"throughput_per_h": 1 / (HORIZON_S - WARMUP_S) * 3600.0, "agv_utilisation": 0.5}


@cache
def _layout() -> Any:
    return load_layout(LAYOUT)


def station_pose(name: str) -> tuple[float, float, float]:
    pose = _layout().stations[name].pose
    return (float(pose[0]), float(pose[1]), float(pose[2]))


def trip_trajectory(from_station: str, to_station: str) -> Trajectory:
    a, b = station_pose(from_station), station_pose(to_station)
    return Trajectory.from_points([a[:2], b[:2]], [TRIP_S])


def write_results(folder: Path, *, with_meta: bool = True) -> Path:
    """Write the hand-made results folder into ``folder`` and return it."""
    folder.mkdir(parents=True, exist_ok=True)
    intervals, events = [], []
    for agv, plan in PLAN.items():
        for state, start, end, a, b, payload, station, part in plan:
            request = f"R-{part}-{start:.0f}" if part else ""
            intervals.append((agv, state, start, end, request, part, a, b, payload, ""))
            events.append(
                (start, "agv", agv, state, part, "", station, request, a, b, payload, "state")
            )
    for time_s, event, part, ptype, station in PART_EVENTS:
        events.append((time_s, "part", "", "", part, ptype, station, "", "", "", 0.0, event))
    frame_i = pd.DataFrame(intervals, columns=list(INTERVAL_COLUMNS))
    frame_e = pd.DataFrame(events, columns=list(EVENT_COLUMNS)).sort_values("time_s", kind="stable")
    frame_i.to_parquet(folder / "agv_intervals.parquet", index=False)
    frame_e.to_parquet(folder / "events.parquet", index=False)
    pd.DataFrame(
        {"kpi": list(KPIS), "value": list(KPIS.values()), "unit": ["parts/h", "share"]}
    ).to_csv(folder / "kpis.csv", index=False)
    trips = sorted(
        {(a, b, p) for plan in PLAN.values() for s, _, _, a, b, p, _, _ in plan if a and b}
    )
    routes, table = [], []
    vehicle = rbk()
    for a, b, payload in trips:
        traj = trip_trajectory(a, b)
        doc = trajectory_document(
            traj,
            vehicle.with_payload(payload),
            start=station_pose(a),
            goal=station_pose(b),
            compute_time_s=0.0,
            status="ok",
        )
        distance = float(np.hypot(*np.subtract(station_pose(a)[:2], station_pose(b)[:2])))
        routes.append(
            {
                "vehicle_type": "rbk",
                "from_station": a,
                "to_station": b,
                "payload_kg": payload,
                "time_s": TRIP_S,
                "trajectory": doc,
            }
        )
        table.append(("rbk", a, b, payload, TRIP_S, distance, 1000.0 + payload, 25.0, "ok", 0.0))
    (folder / "routes.json").write_text(
        json.dumps({"format": "agv-route-table/1", "travel_model": "dynamic", "routes": routes}),
        encoding="utf-8",
    )
    pd.DataFrame(
        table,
        columns=[
            "vehicle_type",
            "from_station",
            "to_station",
            "payload_kg",
            "time_s",
            "distance_m",
            "energy_j",
            "constant_speed_time_s",
            "status",
            "compute_time_s",
        ],
    ).to_csv(folder / "route_table.csv", index=False)
    if with_meta:
        meta = {"layout": str(LAYOUT), "warmup_s": WARMUP_S, "horizon_s": HORIZON_S}
        (folder / "run.json").write_text(json.dumps(meta), encoding="utf-8")
    return folder
