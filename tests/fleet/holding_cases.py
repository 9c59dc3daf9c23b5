"""Open-floor cases for the holding-point tests, planned by the real route planner.

Floors without obstacles, stations well in from the edges (room to turn): the planner needs
about a second per route there, so the tests plan their route tables (into a cache of their own)
instead of building trajectories by hand. Poses are CG positions and headings (m, m, rad).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import yaml

from fleet.routes import RouteTable, build_route_table
from fleet.scenario import Scenario, load_scenario

EAST, NORTH, WEST, SOUTH = 0.0, math.pi / 2, math.pi, -math.pi / 2

#: A west-east and a south-north way that cross at (30, 25), 22 m from W and 17 m from S; H holds
#: north-bound AGVs 5 m before the crossing.
CROSSING_LAYOUT: dict[str, Any] = {
    "name": "open-crossing",
    "bounds": [0, 0, 60, 50],
    "stations": [
        {"name": "W", "pose": [8.0, 25.0, EAST], "kind": "load"},
        {"name": "E", "pose": [52.0, 25.0, EAST], "kind": "unload"},
        {"name": "S", "pose": [30.0, 8.0, NORTH], "kind": "load"},
        {"name": "N", "pose": [30.0, 42.0, NORTH], "kind": "unload"},
        {"name": "H", "pose": [30.0, 22.5, NORTH], "kind": "holding"},
    ],
}


def one_part(source: str, sink: str, at_s: float, mass_kg: float = 100.0) -> dict[str, Any]:
    """A part type with a single part released at ``at_s`` (s)."""
    return {
        "mass_kg": mass_kg,
        "source": source,
        "sink": sink,
        "release": {"kind": "interval", "interval_s": 1e6, "offset_s": at_s},
    }


def crossing_scenario(delay_s: float) -> dict[str, Any]:
    """AGV1 carries a part W -> E from t = 0, AGV2 one S -> N released ``delay_s`` later."""
    return {
        "name": "open-crossing",
        "layout": "layout.yaml",
        "fleet": {
            "agvs": {"rbk": 2},
            "home_stations": ["W", "S"],
            "load_time_s": 15,
            "unload_time_s": 15,
        },
        "part_types": {"east": one_part("W", "E", 0.0), "north": one_part("S", "N", delay_s)},
        "horizon_s": 300,
        "seed": 1,
        "travel_model": "dynamic",
        "traffic": {"enabled": True, "clearance_m": 0.1},
    }


def write_case(tmp: Path, layout: dict[str, Any], scenario: dict[str, Any]) -> Path:
    (tmp / "layout.yaml").write_text(yaml.safe_dump(layout), encoding="utf-8")
    path = tmp / "scenario.yaml"
    path.write_text(yaml.safe_dump(copy.deepcopy(scenario)), encoding="utf-8")
    return path


def load_case(
    tmp: Path, layout: dict[str, Any], scenario: dict[str, Any], cache: Path
) -> tuple[Scenario, RouteTable]:
    """The scenario and its route table, planned through ``cache`` (one process)."""
    loaded = load_scenario(write_case(tmp, layout, scenario))
    return loaded, build_route_table(loaded, cache_path=cache, workers=1)


def _on_circle(angle: float, radius: float = 12.0) -> list[float]:
    """A pose on a circle round (30, 30), heading counter-clockwise along it."""
    return [30.0 + radius * math.cos(angle), 30.0 + radius * math.sin(angle), angle + math.pi / 2]


#: Three stations a third of a circle apart, each docked facing along the circle to the next one.
TRIANGLE_LAYOUT: dict[str, Any] = {
    "name": "open-triangle",
    "bounds": [0, 0, 60, 60],
    "stations": [
        {"name": "S1", "pose": _on_circle(-math.pi / 2), "kind": "load-unload"},
        {"name": "S2", "pose": _on_circle(math.pi / 6), "kind": "load-unload"},
        {"name": "S3", "pose": _on_circle(5 * math.pi / 6), "kind": "load-unload"},
    ],
}


def cycle_scenario() -> dict[str, Any]:
    """Each AGV stands at a corner and, loaded, must drive to the corner where the next stands."""
    return {
        "name": "open-triangle",
        "layout": "layout.yaml",
        "fleet": {
            "agvs": {"rbk": 3},
            "home_stations": ["S1", "S2", "S3"],
            "load_time_s": 15,
            "unload_time_s": 15,
        },
        "part_types": {
            "a": one_part("S1", "S2", 0.0),
            "b": one_part("S2", "S3", 0.0),
            "c": one_part("S3", "S1", 0.0),
        },
        "horizon_s": 300,
        "seed": 1,
        "travel_model": "dynamic",
        "traffic": {"enabled": True, "clearance_m": 0.1},
    }
