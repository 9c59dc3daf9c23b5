"""A corridor cell for the traffic tests, and a route table of hand-built trajectories for it.

Stations sit in bays north (y = 15) and south (y = 5) of a corridor along y = 10. Every route
leaves its bay to the corridor, follows the corridor and enters the goal's bay: AGVs meet head-on
and cross in the corridor, never in each other's bays. The trajectories are clamped cubic splines
through those corner points (``Trajectory.from_points``) at a modest speed; they are not planned
(the route planner takes seconds per route), which is all these tests need: the same route table
is used with and without traffic management.
"""

from __future__ import annotations

import copy
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from fleet.routes import Route, RouteTable, required_routes
from fleet.scenario import Scenario, load_scenario
from planner.timing.trajectory import Trajectory

CORRIDOR_Y = 10.0
SOUTH, NORTH = -math.pi / 2, math.pi / 2

CORRIDOR_LAYOUT: dict[str, Any] = {
    "name": "corridor",
    "bounds": [0, 0, 64, 20],
    "stations": [
        {"name": "load", "pose": [4.0, 5.0, SOUTH], "kind": "load"},
        {"name": "M1-in", "pose": [14.0, 5.0, SOUTH], "kind": "machine-input"},
        {"name": "M1-out", "pose": [22.0, 5.0, SOUTH], "kind": "machine-output"},
        {"name": "M2-in", "pose": [32.0, 15.0, NORTH], "kind": "machine-input"},
        {"name": "M2-out", "pose": [40.0, 15.0, NORTH], "kind": "machine-output"},
        {"name": "unload", "pose": [58.0, 5.0, SOUTH], "kind": "unload"},
        {"name": "P1", "pose": [8.0, 15.0, NORTH], "kind": "parking"},
        {"name": "P2", "pose": [18.0, 15.0, NORTH], "kind": "parking"},
        {"name": "P3", "pose": [48.0, 15.0, NORTH], "kind": "parking"},
        {"name": "P4", "pose": [56.0, 15.0, NORTH], "kind": "parking"},
        {"name": "P5", "pose": [26.0, 15.0, NORTH], "kind": "parking"},
        {"name": "P6", "pose": [44.0, 5.0, SOUTH], "kind": "parking"},
    ],
}

CORRIDOR_SCENARIO: dict[str, Any] = {
    "name": "corridor",
    "layout": "layout.yaml",
    "fleet": {
        "agvs": {"rbk": 3},
        "home_stations": ["P1", "P2", "P3", "P4", "P5", "P6"],
        "parking_stations": ["P1", "P2", "P3", "P4", "P5", "P6"],
        "load_time_s": 10,
        "unload_time_s": 10,
        "idle_delay_s": 30,
    },
    "machines": {
        "M1": {"input_station": "M1-in", "output_station": "M1-out", "input_buffer": 2},
        "M2": {"input_station": "M2-in", "output_station": "M2-out", "input_buffer": 2},
    },
    "part_types": {
        "east": {
            "mass_kg": 100,
            "source": "load",
            "sink": "unload",
            "release": {"kind": "poisson", "rate_per_h": 40},
            "routing": [
                {"station": "M1", "time": {"dist": "constant", "value_s": 40}},
                {"station": "M2", "time": {"dist": "constant", "value_s": 40}},
            ],
        },
    },
    "dispatching": "nearest_vehicle",
    "horizon_s": 7200,
    "warmup_s": 600,
    "seed": 5,
    "travel_model": "dynamic",
    "traffic": {"enabled": True, "clearance_m": 0.1},
}


def write_scenario(tmp: Path, layout: dict[str, Any] | None = None, **changes: Any) -> Path:
    """Write the corridor layout and scenario (top-level keys replaced by ``changes``)."""
    (tmp / "layout.yaml").write_text(yaml.safe_dump(layout or CORRIDOR_LAYOUT), encoding="utf-8")
    data = copy.deepcopy(CORRIDOR_SCENARIO)
    data.update(changes)
    path = tmp / "scenario.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def corridor_trajectory(
    start: tuple[float, ...], goal: tuple[float, ...], lane_y: float = CORRIDOR_Y
) -> Trajectory:
    """Out of the start bay, along the corridor, into the goal bay (about 1.5 m/s).

    Passing points every metre or less keep the spline within centimetres of the polyline.
    """
    corners = [
        (start[0], start[1]),
        (start[0], lane_y),
        (goal[0], lane_y),
        (goal[0], goal[1]),
    ]
    pts: list[tuple[float, float]] = [corners[0]]
    for a, b in itertools.pairwise(corners):
        n = math.ceil(math.dist(a, b))
        for k in range(1, n + 1):
            pts.append((a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n))
    legs = np.hypot(*np.diff(np.array(pts), axis=0).T)
    durations = legs / 1.5
    durations[0] = durations[-1] = 1.5  # start and stop without backing up
    return Trajectory.from_points(pts, durations)


def corridor_route_table(
    scenario: Scenario, lanes: dict[tuple[str, str], float] | None = None
) -> RouteTable:
    """A route table of :func:`corridor_trajectory` for every route the scenario needs.

    ``lanes`` gives some (from, to) trips their own corridor line y (m).
    """
    stations = scenario.layout.stations
    routes = []
    for spec in required_routes(scenario):
        a, b = stations[spec.from_station].pose, stations[spec.to_station].pose
        lane = (lanes or {}).get((spec.from_station, spec.to_station), CORRIDOR_Y)
        traj = corridor_trajectory(a, b, lane)
        doc = {
            "format": "agv-trajectory/1",
            "passing_points": traj.points.tolist(),
            "intervals": traj.to_json_intervals(),
            "total_time": traj.total_time,
            "status": "ok",
        }
        routes.append(
            Route(spec, traj.total_time, traj.length(), math.nan, traj.total_time, "ok", 0.0, doc)
        )
    return RouteTable(tuple(routes), "dynamic")


def load_corridor(tmp: Path, **changes: Any) -> tuple[Scenario, RouteTable]:
    scenario = load_scenario(write_scenario(tmp, **changes))
    return scenario, corridor_route_table(scenario)
