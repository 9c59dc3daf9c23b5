"""``fleet bench sim``: the simulator's speed on the shipped cell.

Warm: 24 simulated hours of ``experiments/default.yaml`` with 10 AGVs (at least 5,000 transport
requests), the route table already in the cache; wall time of the simulation (model, records and
KPIs) and events per second, median over repeats. Cold: planning the cell's whole route table
into an empty cache (target ≤ 60 s on the 2-core machine).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fleet.scenario import Scenario

DEFAULT_SCENARIO = Path(__file__).resolve().parents[2] / "experiments" / "default.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="scenario YAML")
    parser.add_argument("--agvs", type=int, default=10, help="AGVs (default 10)")
    parser.add_argument("--hours", type=float, default=24.0, help="simulated hours (default 24)")
    parser.add_argument("--repeats", type=int, default=5, help="warm repeats (median reported)")
    parser.add_argument(
        "--cache", type=Path, default=Path(".cache") / "routes.sqlite", help="warm route cache"
    )
    parser.add_argument("--cold", action="store_true", help="also plan the table into a new cache")
    parser.add_argument("--workers", type=int, default=None, help="planning processes (cold)")
    parser.add_argument(
        "--travel-model",
        choices=("dynamic", "constant_speed"),
        default=None,
        help="override the scenario's travel model",
    )


def _scenario(path: Path, agvs: int, hours: float, travel_model: str | None) -> Scenario:
    from dataclasses import replace

    from fleet.scenario import load_scenario
    from fleet.scenario_checks import check_warmup

    sc = load_scenario(path)
    spec = sc.spec
    vtype = next(iter(spec.fleet.agvs))
    fleet = spec.fleet.model_copy(update={"agvs": {vtype: agvs}})
    check_warmup(path, spec.warmup_s, hours * 3600.0, f"--hours {hours:g}")
    update: dict[str, object] = {"fleet": fleet, "horizon_s": hours * 3600.0}
    if travel_model is not None:
        update["travel_model"] = travel_model
    spec = spec.model_copy(update=update)
    return replace(sc, spec=spec)


def run(args: argparse.Namespace) -> int:
    import statistics
    import tempfile
    import time

    from fleet.routes import build_route_table
    from fleet.sim import run_scenario

    scenario = _scenario(args.scenario, args.agvs, args.hours, args.travel_model)
    rows: list[tuple[str, str]] = []
    if args.cold:
        from planner.route_cache import RouteCache

        with tempfile.TemporaryDirectory() as tmp:
            cold_cache = Path(tmp) / "routes.sqlite"
            started = time.perf_counter()
            table = build_route_table(scenario, cache_path=cold_cache, workers=args.workers)
            cold = time.perf_counter() - started
            # Keep what was planned: the warm stage (and later runs) read it from --cache.
            source = RouteCache(cold_cache)
            Path(args.cache).parent.mkdir(parents=True, exist_ok=True)
            RouteCache(args.cache).put_many(source.get_many(source.keys()))
        rows.append(
            ("cold route table", f"{cold:.1f} s for {table.planned} routes (target ≤ 60 s)")
        )
    started = time.perf_counter()
    table = build_route_table(scenario, cache_path=args.cache, workers=args.workers)
    rows.append(
        (
            "route table (cache)",
            f"{time.perf_counter() - started:.2f} s, {len(table.routes)} routes "
            f"({table.cache_hits} hits, {table.planned} planned)",
        )
    )
    walls, sims, cpus = [], [], []
    result = None
    for _ in range(max(1, args.repeats)):
        started, cpu = time.perf_counter(), time.process_time()
        result = run_scenario(scenario, table)
        walls.append(time.perf_counter() - started)
        cpus.append(time.process_time() - cpu)
        sims.append(result.wall_time_s)
    assert result is not None
    wall = statistics.median(walls)
    sim = statistics.median(sims)
    rows += [
        (
            "scenario",
            f"{scenario.name}, {args.agvs} AGVs, {args.hours:g} h, {scenario.spec.travel_model}",
        ),
        ("transport requests", f"{result.n_requests}"),
        ("event-log rows", f"{result.n_events}"),
        ("wall time (run_scenario)", f"{wall:.2f} s median of {len(walls)} (target ≤ 5 s)"),
        ("  of which simulation", f"{sim:.2f} s (records and KPIs: {wall - sim:.2f} s)"),
        ("CPU time (run_scenario)", f"{statistics.median(cpus):.2f} s median"),
        (
            "events per second",
            f"{result.n_events / wall:,.0f} (simulation only: {result.n_events / sim:,.0f})",
        ),
        ("throughput", f"{result.kpis['throughput_per_h']:.1f} parts/h"),
    ]
    width = max(len(k) for k, _ in rows)
    print("fleet bench sim")
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")
    return 0
