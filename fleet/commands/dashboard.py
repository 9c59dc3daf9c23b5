"""``fleet dashboard RESULTS_DIR``: (re)write the run dashboard of a results folder."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "dashboard",
        help="write the HTML dashboard of a results folder",
        description="Write dashboard.html of a run's results folder (events.parquet, "
        "agv_intervals.parquet, kpis.csv, route_table.csv, routes.json), or of a study's "
        "folder (runs and summary tables).",
    )
    parser.add_argument("results_dir", type=Path, help="the results folder")
    parser.add_argument(
        "--layout", type=Path, default=None, help="layout YAML (default: from run.json)"
    )
    parser.add_argument("--out", type=Path, default=None, help="HTML file to write")
    parser.add_argument(
        "--playback-start",
        type=float,
        default=None,
        help="start of the floor playback (simulated s; default: the middle of the run)",
    )
    parser.add_argument(
        "--playback-window", type=float, default=1800.0, help="playback length (simulated s)"
    )
    parser.add_argument(
        "--playback-step", type=float, default=3.0, help="simulated s between playback frames"
    )
    parser.add_argument(
        "--route-pages",
        action="store_true",
        help="also write a page with the figures of every planned route (routes/) and link them",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from fleet.dashboard.run_dashboard import write_run_dashboard
    from fleet.dashboard.run_data import PlaybackSettings
    from fleet.errors import FleetError
    from fleet.files import check_output_file, folder_kind

    try:
        settings = PlaybackSettings(
            window_s=args.playback_window, step_s=args.playback_step, start_s=args.playback_start
        )
    except ValueError as exc:
        raise FleetError(f"playback: {exc}") from None
    results_dir: Path = args.results_dir
    if not results_dir.is_dir():
        raise FleetError(f"{results_dir}: no such results folder")
    if folder_kind(results_dir) == "study" or any(
        (results_dir / name).is_file() for name in ("summary.csv", "summary.parquet")
    ):
        from fleet.dashboard.study_dashboard import write_study_dashboard
        from fleet.study.results import check_finished

        check_finished(results_dir)  # an unfinished go's tables are never shown as results
        if args.out is not None:
            check_output_file(args.out, "--out")
        path = write_study_dashboard(results_dir, out=args.out)
    else:
        check_output_file(args.out or results_dir / "dashboard.html", "--out")
        path = write_run_dashboard(
            results_dir,
            layout=args.layout,
            out=args.out,
            playback=settings,
            route_pages=args.route_pages,
        )
    size_mb = path.stat().st_size / 1e6
    print(f"wrote {path} ({size_mb:.1f} MB)")
    return 0
