"""``fleet check-traffic SCENARIO.yaml [--results DIR]``: no two AGV footprints ever overlap.

Reads ``agv_intervals.parquet`` of a results folder written by ``fleet run`` (default
``results/<scenario name>/``), rebuilds every AGV's motion from the scenario's route table (through
the route cache) and checks densely in time that no two footprints come closer than the
clearance (by default the scenario's ``traffic.clearance_m``). Exit code 0 when none
do, 1 when some do (each listed), 2 on a user error.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "check-traffic",
        help="check a run's results: no two AGV footprints overlap at any time",
        description="Rebuild every AGV's footprint over time from a results folder and check, "
        "densely in time, that no two overlap.",
    )
    parser.add_argument("scenario", type=Path, help="the scenario YAML the run simulated")
    parser.add_argument(
        "--results", type=Path, default=None, help="results folder (default results/<name>)"
    )
    parser.add_argument(
        "--clearance",
        type=float,
        default=None,
        help="required gap between bodies (m, default: the scenario's traffic.clearance_m)",
    )
    parser.add_argument(
        "--cache", type=Path, default=Path(".cache") / "routes.sqlite", help="route cache file"
    )
    parser.add_argument("--workers", type=int, default=None, help="route planning processes")
    parser.add_argument("--limit", type=int, default=20, help="overlaps listed (default 20)")
    parser.set_defaults(handler=check_command)


def check_command(args: argparse.Namespace) -> int:
    from fleet.errors import InputFileError
    from fleet.files import read_parquet
    from fleet.routes import build_route_table
    from fleet.scenario import load_scenario
    from fleet.traffic import check_no_overlap

    scenario = load_scenario(args.scenario)
    folder = Path(args.results) if args.results is not None else Path("results") / scenario.name
    path = folder / "agv_intervals.parquet"
    if not path.is_file():
        raise InputFileError(path, "", "no such file (run `fleet run` first, or pass --results)")
    clearance = scenario.spec.traffic.clearance_m if args.clearance is None else args.clearance
    if not 0.0 <= clearance <= 10.0:  # also nan and inf
        raise InputFileError(args.scenario, "--clearance", "must be a number from 0 to 10 (m)")
    if args.limit < 0:
        raise InputFileError(args.scenario, "--limit", "must be >= 0")
    intervals = read_parquet(path, "AGV intervals")
    from fleet.sim import INTERVAL_COLUMNS

    missing = [c for c in INTERVAL_COLUMNS if c not in intervals.columns]
    if missing:
        raise InputFileError(path, missing[0], "column missing: not the AGV intervals of a run")
    table = build_route_table(scenario, cache_path=args.cache, workers=args.workers)
    report = check_no_overlap(intervals, table, scenario, clearance_m=clearance)
    print(f"fleet check-traffic: {report.summary(0) if report.ok else ''}".rstrip())
    if report.ok:
        return 0
    print(f"  {len(report.overlaps)} overlaps in {report.n_trips} trips:")
    for o in report.overlaps[: args.limit]:
        print(f"  {o}")
    if len(report.overlaps) > args.limit:
        print(f"  ... and {len(report.overlaps) - args.limit} more")
    return 1
