"""``fleet study FILE``: run a study file (sweep × replications) and write its tables.

Routes of every configuration are planned first (through the route cache, in parallel), then the
runs; each run's result is written to ``results/<study>/runs/`` as it finishes, so ``--resume``
continues an interrupted study without repeating finished runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "study",
        help="run a study: a sweep of a scenario with replications",
        description="Run every configuration of a study file's sweep for its replications "
        "(common random numbers), then write runs and summary tables (Parquet and CSV) with "
        "95% intervals.",
    )
    parser.add_argument("file", type=Path, help="study YAML (a 'study:' mapping)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: CPU count)"
    )
    where.add_argument(
        "--dask",
        metavar="ADDRESS",
        default=None,
        help="run on a Dask scheduler at ADDRESS, or 'local' for a LocalCluster of 2 processes",
    )
    where.add_argument("--serial", action="store_true", help="run in this process only")
    parser.add_argument("--resume", action="store_true", help="keep finished runs of an earlier go")
    parser.add_argument("--results", type=Path, default=Path("results"), help="results root")
    parser.add_argument("--cache", type=Path, default=None, help="route cache (SQLite file)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--no-dashboard", action="store_true", help="do not write dashboard.html")
    parser.set_defaults(handler=run)


def backend_from_args(args: argparse.Namespace) -> Any:
    """The :class:`fleet.study.engine.Backend` the options ask for."""
    import os

    from fleet.study.engine import Backend

    if getattr(args, "dask", None):
        return Backend("dask", address=args.dask)
    if getattr(args, "serial", False):
        return Backend("serial")
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        from fleet.errors import FleetError

        raise FleetError(f"--workers must be >= 1, got {workers}")
    return Backend("processes", workers=workers) if workers > 1 else Backend("serial")


def run(args: argparse.Namespace) -> int:
    from fleet.study.engine import Engine

    # Open the engine first: its workers start (and import the simulator) in the background while
    # this process imports the study code, reads the study and builds the route tables.
    with Engine(backend_from_args(args)) as engine:
        from fleet.study.experiment import load_experiment
        from fleet.study.runner import run_study, tqdm_progress

        backend = engine.backend
        experiment = load_experiment(args.file)
        where = backend.kind if backend.kind != "processes" else f"{backend.workers} processes"
        print(
            f"study {experiment.name}: {len(experiment.configurations)} configurations × "
            f"{experiment.replications} replications = {experiment.n_runs} runs ({where})"
        )
        from fleet.files import claim_folder

        claim_folder(args.results / experiment.name, "study", "study folder")  # before any word
        earlier = args.results / experiment.name / "runs"
        n_earlier = len(list(earlier.glob("*.json"))) if earlier.is_dir() else 0
        if n_earlier and not args.resume:
            print(
                f"starting afresh: {n_earlier} earlier run files in {earlier} are removed "
                "(--resume keeps them)"
            )
        result = run_study(
            experiment,
            backend,
            args.results,
            resume=args.resume,
            cache_path=args.cache,
            progress=None if args.no_progress else tqdm_progress,
            engine=engine,
        )
    if result.resumed:
        print(f"resumed: {result.resumed} runs kept from earlier, {result.executed} run now")
    _print_summary(result.summary, experiment.sweep_keys)
    print(f"routes {result.route_wall_s:.1f} s, total {result.wall_s:.1f} s")
    for path in result.files:
        print(f"wrote {path}")
    if not args.no_dashboard:
        from fleet.dashboard.study_dashboard import write_study_dashboard

        print(f"wrote {write_study_dashboard(result.out_dir)}")
    return 0


def label_width(summary: Any) -> int:
    """Width of a printed table's configuration column: the longest label and a space (a cut
    label could show 300 as 30, or two configurations alike)."""
    return max([len("configuration"), *(len(str(v)) for v in summary["label"])]) + 1


def _print_summary(summary: Any, sweep_keys: tuple[str, ...]) -> None:
    """Throughput and waiting time per configuration (mean ± 95% half-width)."""
    shown = [
        k
        for k in ("throughput_per_h", "wait_mean_s", "agv_utilisation")
        if k in set(summary["kpi"])
    ]
    groups = list(summary.groupby("configuration", sort=True))
    width = label_width(summary)
    header = f"{'configuration':<{width}}" + "".join(f"{k:>26}" for k in shown)
    print(header)
    for _, group in groups:
        rows = group.set_index("kpi")
        label = str(group["label"].iloc[0])
        cells = "".join(
            f"{_cell(k, rows.loc[k, 'mean'], rows.loc[k, 'half_width']):>26}" for k in shown
        )
        print(f"{label:<{width}}{cells}")
    from fleet.study.stability import unstable_configurations

    for unstable in unstable_configurations(summary):
        print(f"warning: {unstable.message()}")


def _cell(kpi: str, mean: float, half: float) -> str:
    from fleet.kpi_registry import format_interval

    return format_interval(kpi, mean, half)
