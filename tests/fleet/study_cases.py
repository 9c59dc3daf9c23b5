"""A small study for the study tests: a constant-speed line with one machine (no route planning)."""

from __future__ import annotations

from pathlib import Path

import yaml

LINE_LAYOUT = """
name: line
bounds: [0, 0, 30, 12]
obstacles:
  - {name: M1, kind: machine, polygon: [[13, 7], [17, 7], [17, 10], [13, 10]]}
stations:
  - {name: load, kind: load, pose: [3, 3, 0.0]}
  - {name: M1-in, kind: machine-input, machine: M1, pose: [14, 5.5, 0.0]}
  - {name: M1-out, kind: machine-output, machine: M1, pose: [18.5, 5.5, 0.0]}
  - {name: unload, kind: unload, pose: [26, 3, 0.0]}
  - {name: park-1, kind: parking, pose: [5, 10, 3.14159]}
  - {name: park-2, kind: parking, pose: [9, 10, 3.14159]}
"""


def line_study(tmp: Path, replications: int = 3, horizon_s: float = 3600.0) -> Path:
    """A constant-speed study: 2 fleet sizes x 2 rules, one machine, ``horizon_s`` after 5 min.

    Writes ``line.yaml``, ``base.yaml`` and ``study.yaml`` (the study ``line-study``) into ``tmp``.
    """
    (tmp / "line.yaml").write_text(LINE_LAYOUT)
    scenario = {
        "name": "line",
        "layout": "line.yaml",
        "fleet": {
            "agvs": {"rbk": 1},
            "home_stations": ["park-1", "park-2"],
            "parking_stations": ["park-1", "park-2"],
            "load_time_s": 10,
            "unload_time_s": 10,
        },
        "machines": {"M1": {"input_station": "M1-in", "output_station": "M1-out"}},
        "part_types": {
            "box": {
                "mass_kg": 50,
                "source": "load",
                "sink": "unload",
                "release": {"kind": "poisson", "rate_per_h": 40},
                "routing": [{"station": "M1", "time": {"dist": "exponential", "mean_s": 60}}],
            },
        },
        "horizon_s": horizon_s,
        "warmup_s": 300,
        "travel_model": "constant_speed",
    }
    (tmp / "base.yaml").write_text(yaml.safe_dump(scenario, sort_keys=False))
    study = {
        "study": {
            "name": "line-study",
            "scenario": "base.yaml",
            "sweep": {
                "fleet.agvs.rbk": [1, 2],
                "dispatching": ["nearest_vehicle", "random_vehicle"],
            },
            "replications": replications,
            "seed": 11,
        }
    }
    path = tmp / "study.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    return path
