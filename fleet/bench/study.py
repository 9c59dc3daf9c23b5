"""``fleet bench study``: a 40-run sweep of the cell: serial, local processes, Dask LocalCluster.

The study is ``experiments/fleet-size.yaml`` with its replications set so that the grid gives 40
runs, each of 24 simulated hours (``--horizon-s``; the study's own 4 h runs take tens of
milliseconds, too short to time parallel execution), optionally with another travel model. It is
written to a temporary study file (file references made absolute) and the route cache is warmed
first, so no mode plans anything.

Each mode is timed as a user pays for it: a fresh ``fleet study FILE`` command, wall clock from
launch to exit, so interpreter start, imports, worker or cluster start-up, route tables from the
cache, every run, the per-run files and the tables are all inside (the dashboard is not:
``--no-dashboard``). Modes:

- ``serial`` (``--serial``);
- ``processes`` (``--workers N``);
- ``dask LocalCluster`` (``--dask local``): the command starts and stops a 2-process cluster;
- ``dask running cluster`` (``--dask ADDRESS``): a 2-process ``LocalCluster`` the benchmark
  started before the clock, as for a user whose cluster is already up (skip with
  ``--no-running-cluster``).

The repeats interleave the modes, so that a change of machine load falls on all of them; the table
shows median wall times, speed-up = median serial wall / median wall of the mode, the time
``run_study`` reported inside the command, the sum of the runs' own wall times (the compute a mode
did; from ``runs/*.json``) and the overhead, wall - Σ run / workers (interpreter start, imports,
worker start-up, waiting for the last run, writing tables). The load average is printed before and
after. Every mode must give tables identical to serial.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

DEFAULT_STUDY = Path(__file__).resolve().parents[2] / "experiments" / "fleet-size.yaml"
_TOTAL = re.compile(r"^routes [0-9.]+ s, total ([0-9.]+) s$", re.MULTILINE)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--study", type=Path, default=DEFAULT_STUDY, help="study file to sweep")
    parser.add_argument("--runs", type=int, default=40, help="total runs (default 40)")
    parser.add_argument(
        "--horizon-s",
        type=float,
        default=86400.0,
        help="horizon of every run (s; default 24 h, so that runs outweigh start-up costs)",
    )
    parser.add_argument(
        "--travel-model",
        choices=("dynamic", "constant_speed"),
        default=None,
        help="override the study's travel model (constant_speed needs no route planning)",
    )
    parser.add_argument("--workers", type=int, default=2, help="local worker processes")
    parser.add_argument("--cache", type=Path, default=None, help="route cache (SQLite file)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats of every mode")
    parser.add_argument(
        "--no-running-cluster",
        action="store_true",
        help="skip the mode on a Dask cluster started before the clock",
    )


@dataclass(frozen=True)
class Timing:
    """One timed ``fleet study`` command.

    Attributes
    ----------
    wall_s : float
        Launch to exit (s).
    study_s : float
        ``run_study``'s own wall time, as the command printed it (s).
    runs_s : float
        Sum of the wall times of the runs, from the per-run files (s).
    out_dir : Path
        The study's results folder.
    """

    wall_s: float
    study_s: float
    runs_s: float
    out_dir: Path


def run(args: argparse.Namespace) -> int:
    import yaml

    from fleet.errors import FleetError
    from fleet.study.engine import Backend, Engine
    from fleet.study.experiment import load_experiment, portable_study
    from fleet.study.routing import plan_route_tables
    from fleet.study.runner import load_scenarios

    if args.repeats < 1:
        raise FleetError(f"--repeats must be >= 1, got {args.repeats}")
    n_configs = len(load_experiment(args.study).configurations)
    if args.runs % n_configs:
        raise FleetError(f"--runs {args.runs} is not a multiple of {n_configs} configurations")
    study = portable_study(args.study)
    spec = study["study"]
    spec["replications"] = args.runs // n_configs
    changes = {"horizon_s": args.horizon_s}
    spec["horizon_s"] = args.horizon_s
    if args.travel_model is not None:
        spec["set"] = {**(spec.get("set") or {}), "travel_model": args.travel_model}
        changes["travel_model"] = args.travel_model

    with tempfile.TemporaryDirectory(prefix="fleet-bench-study-") as tmp:
        root = Path(tmp)
        study_file = root / f"{args.study.stem}.yaml"
        study_file.write_text(yaml.safe_dump(study, sort_keys=False), encoding="utf-8")
        exp = load_experiment(study_file)
        print(
            f"study {exp.name}: {n_configs} configurations × {exp.replications} = {exp.n_runs} runs"
            f" ({', '.join(f'{k}={v}' for k, v in changes.items())})"
        )
        warm = time.perf_counter()
        with Engine(Backend("processes", workers=args.workers)) as engine:
            plan_route_tables(load_scenarios(exp, root / "warm"), engine, args.cache)
        print(f"route cache warm ({time.perf_counter() - warm:.1f} s)")

        modes: dict[str, list[str]] = {
            "serial": ["--serial"],
            f"processes ({args.workers})": ["--workers", str(args.workers)],
            "dask LocalCluster (2)": ["--dask", "local"],
        }
        parallel = {"serial": 1, f"processes ({args.workers})": args.workers}
        cluster = None if args.no_running_cluster else Engine(Backend("dask", address="local"))
        with contextlib.nullcontext() if cluster is None else cluster:
            if cluster is not None:
                modes["dask running cluster (2)"] = ["--dask", cluster.client().scheduler.address]
            parallel.update({mode: 2 for mode in modes if mode.startswith("dask")})
            load_before = os.getloadavg()
            timings: dict[str, list[Timing]] = {mode: [] for mode in modes}
            for repeat in range(args.repeats):
                for i, (mode, flags) in enumerate(modes.items()):
                    results = root / f"r{repeat}-m{i}"
                    timings[mode].append(_time_study(mode, study_file, results, args.cache, flags))
            load_after = os.getloadavg()

        _check_identical(timings)
    _print_table(timings, parallel, args.repeats)
    print(
        f"load average (1, 5, 15 min) before {_load(load_before)}, after {_load(load_after)}; "
        f"{os.cpu_count()} CPUs"
    )
    print("tables identical across modes: yes")
    return 0


def _time_study(
    mode: str, study_file: Path, results: Path, cache: Path | None, flags: list[str]
) -> Timing:
    """Run ``fleet study`` in a fresh interpreter and time it."""
    from fleet.errors import FleetError

    command = [sys.executable, "-m", "fleet.cli", "study", str(study_file), "--no-progress"]
    command += ["--no-dashboard", "--results", str(results), *flags]
    if cache is not None:
        command += ["--cache", str(cache)]
    start = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise FleetError(f"{mode}: fleet study exited with {proc.returncode}: {tail}")
    match = _TOTAL.search(proc.stdout)
    if match is None:
        raise FleetError(f"{mode}: fleet study printed no 'routes …, total … s' line")
    (out_dir,) = [p for p in results.iterdir() if p.is_dir()]
    return Timing(wall, float(match.group(1)), _sum_run_walls(out_dir), out_dir)


def _sum_run_walls(out_dir: Path) -> float:
    import json

    return sum(
        float(json.loads(p.read_text(encoding="utf-8"))["wall_s"])
        for p in (out_dir / "runs").glob("*.json")
    )


def _check_identical(timings: dict[str, list[Timing]]) -> None:
    """Every mode's runs and summary tables equal serial's (first repeat)."""
    import pandas as pd

    from fleet.errors import FleetError

    reference = next(iter(timings.values()))[0].out_dir
    for mode, runs in timings.items():
        for timing in runs:
            for table in ("runs.parquet", "summary.parquet"):
                try:
                    pd.testing.assert_frame_equal(
                        pd.read_parquet(timing.out_dir / table), pd.read_parquet(reference / table)
                    )
                except AssertionError as exc:
                    raise FleetError(f"{mode}: {table} differs from serial: {exc}") from None


def _print_table(timings: dict[str, list[Timing]], parallel: dict[str, int], repeats: int) -> None:
    """Medians per mode; overhead = wall - Σ run / workers (start-up, imports, tail, writing)."""
    serial = statistics.median(t.wall_s for t in next(iter(timings.values())))
    print(f"fleet study commands, median of {repeats} (wall: launch to exit, start-up included)")
    print(
        f"{'mode':<28}{'wall s':>8}{'min-max s':>13}{'speed-up':>10}"
        f"{'run_study s':>13}{'Σ run s':>9}{'overhead s':>12}"
    )
    for mode, runs in timings.items():
        wall = statistics.median(t.wall_s for t in runs)
        spread = f"{min(t.wall_s for t in runs):.1f}-{max(t.wall_s for t in runs):.1f}"
        overhead = statistics.median(t.wall_s - t.runs_s / parallel[mode] for t in runs)
        print(
            f"{mode:<28}{wall:>8.2f}{spread:>13}{serial / wall:>9.2f}×"
            f"{statistics.median(t.study_s for t in runs):>13.2f}"
            f"{statistics.median(t.runs_s for t in runs):>9.2f}{overhead:>12.2f}"
        )


def _load(values: Any) -> str:
    return ", ".join(f"{v:.2f}" for v in values)
