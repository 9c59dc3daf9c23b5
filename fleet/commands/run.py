"""``fleet run experiments/FILE.yaml [--out DIR]``: plan the routes, simulate, write the results.

The results folder (default ``results/<scenario name>/``) holds ``events.parquet``,
``agv_intervals.parquet``, ``kpis.csv``, ``route_table.csv``, ``routes.json``, ``run.json``,
``battery.parquet`` (with batteries),
``traffic_waits.csv`` (with traffic management) and
``dashboard.html``. It is written to a temporary folder beside it and renamed at the end, so a
failed run leaves nothing that looks complete. The folder must be absent, empty or a run's results
folder (:mod:`fleet.files`), and the cache writable: both are checked before any planning.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fleet.analytic import FleetEstimate
    from fleet.routes import RouteTable
    from fleet.scenario import Scenario
    from fleet.sim import RunResult


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "run",
        help="simulate an experiment and write its results folder",
        description="Plan every route of the scenario (through the route cache), simulate it, "
        "print the KPIs and write the results folder.",
    )
    parser.add_argument("scenario", type=Path, help="scenario YAML (e.g. experiments/default.yaml)")
    parser.add_argument(
        "--out", type=Path, default=None, help="results folder (default results/<scenario name>)"
    )
    parser.add_argument("--seed", type=int, default=None, help="seed (default: the scenario's)")
    parser.add_argument(
        "--cache",
        type=Path,
        default=Path(".cache") / "routes.sqlite",
        help="route cache file (default .cache/routes.sqlite)",
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="route planning processes (default: CPU count)"
    )
    parser.add_argument("--no-dashboard", action="store_true", help="skip dashboard.html")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.set_defaults(handler=run_command)


def run_command(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from fleet.analytic import estimate_fleet
    from fleet.files import check_output_file, claim_folder
    from fleet.limits import check_seed
    from fleet.routes import build_route_table
    from fleet.scenario import load_scenario
    from fleet.sim import run_scenario

    scenario = load_scenario(args.scenario)
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    out = Path(args.out) if args.out is not None else Path("results") / scenario.name
    # Every output checked before planning and simulating: nothing computed is lost at the end.
    claim_folder(out, "run", "--out" if args.out is not None else "results folder")
    check_output_file(Path(args.cache), "--cache")
    with tqdm(total=0, desc="routes", unit="route", disable=args.quiet, leave=False) as bar:

        def route_progress(done: int, total: int) -> None:
            bar.total = total
            bar.n = done
            bar.refresh()

        table = build_route_table(
            scenario, cache_path=args.cache, workers=args.workers, progress=route_progress
        )
    horizon = float(scenario.spec.horizon_s)
    with tqdm(
        total=round(horizon / 3600.0, 2), desc="simulate", unit="h", disable=args.quiet, leave=False
    ) as bar:

        def sim_progress(now_s: float) -> None:
            bar.n = round(now_s / 3600.0, 2)
            bar.refresh()

        result = run_scenario(scenario, table, args.seed, progress=sim_progress)
    estimate = estimate_fleet(scenario, table)
    write_results(out, scenario, table, result, estimate, dashboard=not args.no_dashboard)
    print(summary_text(scenario, table, result, estimate))
    print(f"results: {out}")
    return 0


def write_results(
    out: Path,
    scenario: Scenario,
    table: RouteTable,
    result: RunResult,
    estimate: FleetEstimate,
    *,
    dashboard: bool = True,
) -> Path:
    """Write the results folder ``out`` atomically (a temporary folder renamed at the end).

    ``out`` must be absent, empty or the results folder of a run (:func:`fleet.files.claim_folder`,
    checked here too); temporary folders that killed runs left beside it are removed.
    """
    import json
    import os
    import shutil

    from fleet.files import MARKER, claim_folder, mark_folder, remove_leftovers

    out = Path(out).absolute()
    claim_folder(out, "run", "results folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_leftovers(out.parent)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        mark_folder(tmp, "run")
        result.events.to_parquet(tmp / "events.parquet", index=False)
        result.agv_intervals.to_parquet(tmp / "agv_intervals.parquet", index=False)
        result.kpi_table().to_csv(tmp / "kpis.csv", index=False)
        table.frame().to_csv(tmp / "route_table.csv", index=False)
        if result.traffic is not None:  # who waited on whom (fleet.traffic.WAIT_COLUMNS)
            result.traffic.waits.to_csv(tmp / "traffic_waits.csv", index=False)
        if result.battery is not None:  # state of charge samples (fleet.sim.BATTERY_COLUMNS)
            result.battery.to_parquet(tmp / "battery.parquet", index=False)
        (tmp / "routes.json").write_text(json.dumps(table.routes_json()), encoding="utf-8")
        meta = {
            "format": "fleet-run/1",
            "scenario": scenario.name,
            "scenario_file": str(scenario.path.resolve()),
            "layout": str(Path(scenario.layout.path).resolve()),
            "speed_zones": scenario.spec.speed_zones,
            "seed": result.seed,
            "horizon_s": scenario.spec.horizon_s,
            "warmup_s": scenario.spec.warmup_s,
            "dispatching": scenario.spec.dispatching,
            "travel_model": scenario.spec.travel_model,
            "n_agvs": len(scenario.agvs()),
            "n_requests": result.n_requests,
            "traffic": None
            if result.traffic is None
            else {
                "clearance_m": result.traffic.clearance_m,
                "trips": result.traffic.n_trips,
                "forced": result.traffic.n_forced,
                "holds": result.traffic.n_holds,
                "deadlocks": result.traffic.n_deadlocks,
                "messages": list(result.traffic.messages),
            },
            "analytic_fleet_estimate": estimate.to_dict(),
        }
        (tmp / "run.json").write_text(json.dumps(meta, indent=1), encoding="utf-8")
        if dashboard:
            from fleet.dashboard.run_dashboard import write_run_dashboard

            write_run_dashboard(
                tmp,
                layout=scenario.layout,
                warmup_s=scenario.spec.warmup_s,
                horizon_s=scenario.spec.horizon_s,
                title=f"Run: {scenario.name}",
            )
        mark_folder(tmp, "run", [p.name for p in tmp.iterdir() if p.name != MARKER])
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        if out.exists():
            out.rename(old)
        tmp.rename(out)
        if old.exists():
            shutil.rmtree(old)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


MAIN_KPIS = (
    "throughput_per_h",
    "lead_time_mean_s",
    "lead_time_p95_s",
    "requests",
    "wait_mean_s",
    "wait_p95_s",
    "agv_utilisation",
    "empty_travel_share",
    "requests_waiting_mean",
    "traction_power_mean_kw",
    "traction_energy_per_part_kj",
)


def summary_text(
    scenario: Scenario, table: RouteTable, result: RunResult, estimate: FleetEstimate
) -> str:
    """The terminal report: main KPIs, AGV states, machines, and the analytic fleet estimate."""
    from fleet.kpi_registry import display_unit, format_kpi, format_number, kpi_label
    from fleet.sim.records import AGV_STATES

    k = result.kpis
    spec = scenario.spec
    lines = [
        f"scenario {scenario.name}: {len(scenario.agvs())} AGVs, rule {spec.dispatching}, "
        f"travel {spec.travel_model}, {spec.horizon_s / 3600:g} h "
        f"(warm-up {spec.warmup_s / 3600:g} h), seed {result.seed}",
        f"routes: {len(table.routes)} ({table.cache_hits} from cache, {table.planned} planned)",
        "",
        f"{'KPI':<34}{'value':>10}  {'unit':<10}name",
    ]
    names = [*MAIN_KPIS, *(f"throughput_per_h.{p}" for p in sorted(spec.part_types))]
    for name in names:
        value = k[name]
        lines.append(
            f"{kpi_label(name):<34}{format_number(name, value):>10}  "
            f"{display_unit(name, value):<10}{name}"
        )
    lines.append("")
    lines.append(
        "AGV time share: "
        + ", ".join(
            f"{s} {format_kpi(f'agv_state_share.{s}', k[f'agv_state_share.{s}'])}"
            for s in AGV_STATES
        )
    )
    lines.append("")
    lines.append(
        f"{'machine':<10}{'processing':>12}{'blocked':>10}{'down':>8}{'input q':>10}"
        f"{'output q':>10}"
    )
    for m in sorted(spec.machines):
        shares = (f"machine_utilisation.{m}", f"machine_blocked.{m}", f"machine_down.{m}")
        cells = [format_kpi(n, k[n]) for n in shares]
        lines.append(
            f"{m:<10}{cells[0]:>12}{cells[1]:>10}{cells[2]:>8}"
            f"{k[f'input_queue_mean.{m}']:>10.2f}{k[f'output_queue_mean.{m}']:>10.2f}"
        )
    lines.append("")
    lines.append(
        "fleet size: simulated AGV utilisation "
        f"{format_kpi('agv_utilisation', k['agv_utilisation'])} with "
        f"{estimate.fleet_size} AGVs; analytic estimate {estimate.vehicles_min:.2f} "
        f"(minimal empty travel) to {estimate.vehicles_random:.2f} (random empty travel) AGVs "
        f"needed, utilisation {format_kpi('agv_utilisation', estimate.utilisation_min)} to "
        f"{format_kpi('agv_utilisation', estimate.utilisation_random)}"
    )
    lines.append(
        f"  workload per hour: loaded travel {estimate.loaded_travel_s_per_h:.0f} s, handling "
        f"{estimate.handling_s_per_h:.0f} s, empty travel {estimate.empty_travel_min_s_per_h:.0f}"
        f"-{estimate.empty_travel_random_s_per_h:.0f} s, {estimate.trips_per_h:.1f} trips"
    )
    return "\n".join(lines)
