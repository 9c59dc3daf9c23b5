"""A traffic study of the corridor cell (:mod:`traffic_cases`) that ``fleet study`` can run.

The study sweeps the fleet size and ``traffic.enabled: [true, false]``. Its routes are the
corridor's hand-built trajectories (``corridor_route_table``), put into a route cache under the
keys the study looks up (:func:`fleet.routes.route_tasks`), so ``fleet study`` finds every route
there and plans none: the run is the real study pipeline (runs, tables, dashboard, compare)
without seconds of planning per route.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from traffic_cases import CORRIDOR_SCENARIO, corridor_route_table, write_scenario

from fleet.routes import route_tasks
from fleet.scenario import load_scenario
from planner.route_cache import RouteCache
from planner.vehicle.dynamics import traction_energy_j

SATURATED = {
    "east": {
        **CORRIDOR_SCENARIO["part_types"]["east"],
        "release": {"kind": "poisson", "rate_per_h": 90},
    }
}


def seed_route_cache(scenario_path: Path, cache_path: Path) -> int:
    """Store the corridor trajectories of every route of the scenario; return how many."""
    scenario = load_scenario(scenario_path)
    table = corridor_route_table(scenario)
    values: dict[str, dict[str, Any]] = {}
    for key, task in route_tasks(scenario).items():
        spec = task["route"]
        route = next(r for r in table.routes if r.spec == spec)
        traj = table.trajectory(spec.from_station, spec.to_station, spec.payload_kg)
        assert traj is not None and route.document is not None
        doc = dict(route.document)
        doc.update(
            distance_m=float(traj.length()),
            energy_j=float(traction_energy_j(traj, task["vehicle"])),
            compute_time=0.0,
        )
        values[key] = doc
    RouteCache(cache_path).put_many(values)
    return len(values)


def write_corridor_study(
    folder: Path,
    *,
    sizes: tuple[int, ...] = (1, 2, 4),
    replications: int = 3,
    horizon_s: float = 3000.0,
    warmup_s: float = 600.0,
    name: str = "corridor-traffic",
) -> tuple[Path, Path]:
    """Write the corridor scenario, its study file and a seeded route cache into ``folder``.

    Returns
    -------
    (Path, Path)
        The study file and the route cache file.
    """
    scenario = write_scenario(folder, part_types=SATURATED)
    cache = folder / "routes.sqlite"
    seed_route_cache(scenario, cache)
    study = {
        "study": {
            "name": name,
            "scenario": scenario.name,
            "sweep": {"fleet.agvs.rbk": list(sizes), "traffic.enabled": [True, False]},
            "replications": replications,
            "seed": 11,
            "warmup_s": warmup_s,
            "horizon_s": horizon_s,
        }
    }
    path = folder / "study.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False), encoding="utf-8")
    return path, cache
