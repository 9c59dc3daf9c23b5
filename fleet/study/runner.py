"""Running a study: scenarios, route tables, runs (each written as it finishes), final tables.

Layout of ``results/<study name>/``:

- ``configs/cNNN.yaml``: the full scenario of each configuration (paths absolute), as simulated;
- ``runs/cNNN-rRRR.json``: one file per finished run (its task, the configuration's content hash
  and every KPI), written atomically the moment the run finishes;
- ``runs.parquet``, ``runs.csv``, ``summary.parquet``, ``summary.csv``, ``analytic.csv``:
  assembled from the per-run files at the end (:mod:`fleet.study.results`);
- ``study.json``: written last, the record that the tables belong to a finished go.

The folder must be absent, empty or a study's (:func:`fleet.files.claim_folder`), checked before
any work; a go starts by removing the tables and the record of the previous one.

With ``resume=True`` a run whose file exists and matches the current study (same configuration
content, same contents of the files it refers to, replication and seed) is not run again; a file
that does not match (the study or one of its files changed) is run again. Without ``resume`` the
``runs/`` folder is cleared first.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from fleet.errors import InputFileError
from fleet.study.engine import Backend, Engine
from fleet.study.experiment import Experiment
from fleet.study.results import (
    forget_finished,
    runs_table,
    summary_table,
    write_finished,
    write_tables,
)
from fleet.study.routing import DEFAULT_CACHE
from fleet.study.tasks import RunContext, RunRecord, RunTask, run_replication

ProgressFactory = Callable[[int, int, str], Any]


@dataclass(frozen=True)
class StudyResult:
    """What a finished study produced.

    Attributes
    ----------
    experiment : Experiment
    out_dir : Path
        ``results/<name>/``.
    runs : DataFrame
        The tidy runs table.
    summary : DataFrame
        The summary table (mean and 95% CI per configuration and KPI).
    resumed : int
        Runs taken from earlier per-run files instead of being run.
    executed : int
        Runs executed now.
    wall_s : float
        Wall time of the whole study (s).
    route_wall_s : float
        Wall time of the route-planning phase (s).
    """

    experiment: Experiment
    out_dir: Path
    runs: pd.DataFrame
    summary: pd.DataFrame
    resumed: int
    executed: int
    wall_s: float
    route_wall_s: float
    files: list[Path] = field(default_factory=list)


def study_dir(experiment: Experiment, results_root: Path) -> Path:
    """``results_root / experiment.name``."""
    return Path(results_root) / experiment.name


def load_scenarios(experiment: Experiment, out_dir: Path) -> list[Any]:
    """Write each configuration's scenario to ``configs/`` and load it (validating it).

    A configuration that the scenario rules reject is an :class:`InputFileError` naming the study
    file, the configuration and the scenario key.
    """
    from fleet.scenario import load_scenario

    configs = out_dir / "configs"
    configs.mkdir(parents=True, exist_ok=True)
    scenarios = []
    for config in experiment.configurations:
        path = configs / f"c{config.index:03d}.yaml"
        path.write_text(yaml.safe_dump(config.data, sort_keys=False), encoding="utf-8")
        try:
            scenarios.append(load_scenario(path))
        except InputFileError as exc:
            where = "sweep" if config.values else "scenario"
            raise InputFileError(
                experiment.path,
                f"{where} ({config.label})",
                f"{exc.key}: {exc.reason}" if exc.key else exc.reason,
            ) from None
    return scenarios


def run_file(out_dir: Path, configuration: int, replication: int) -> Path:
    """The per-run file of one (configuration, replication)."""
    return out_dir / "runs" / f"c{configuration:03d}-r{replication:03d}.json"


def write_run(out_dir: Path, record: RunRecord, digest: str) -> Path:
    """Write one run's record atomically (temporary file, then rename)."""
    path = run_file(out_dir, record.configuration, record.replication)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"format": "fleet-study-run/1", "config_digest": digest, **record.to_json()}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data), encoding="utf-8")
    tmp.replace(path)
    return path


def read_run(path: Path, digest: str, seed: int) -> RunRecord | None:
    """A per-run file's record if it belongs to the current study, else None."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("config_digest") != digest or int(data["seed"]) != seed:
            return None
        return RunRecord.from_json(data)
    except (OSError, ValueError, KeyError, TypeError):
        return None


def run_digest(config: Any, scenario: Any) -> str:
    """What a run file must match to be kept: the configuration's scenario and the contents of
    every file it refers to (layout, vehicle types, release CSVs)."""
    import hashlib

    text = f"{config.digest()}:{scenario.sources_digest()}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def all_tasks(experiment: Experiment) -> list[RunTask]:
    """Every run, replication-major (all configurations of replication 0 first)."""
    seeds = experiment.seeds()
    return [
        RunTask(c.index, r, seeds[r])
        for r in range(experiment.replications)
        for c in experiment.configurations
    ]


def _expected_cost(scenario: Any) -> float:
    """A run's relative cost: events grow with the simulated time and the number of AGVs."""
    return float(scenario.spec.horizon_s) * (1 + sum(scenario.spec.fleet.agvs.values()))


def execute_runs(
    experiment: Experiment,
    context: RunContext,
    engine: Engine,
    out_dir: Path,
    *,
    resume: bool = False,
    progress: ProgressFactory | None = None,
    on_record: Callable[[RunRecord], None] | None = None,
) -> tuple[list[RunRecord], int, int]:
    """Run every task not already finished; write each record as it arrives.

    Returns
    -------
    records : list of RunRecord
        All records of the study (earlier ones and new ones).
    resumed, executed : int
        How many came from earlier files, how many ran now.
    """
    runs_dir = out_dir / "runs"
    if not resume and runs_dir.exists():
        shutil.rmtree(runs_dir)
    runs_dir.mkdir(parents=True, exist_ok=True)
    digests = [run_digest(c, context.scenarios[c.index]) for c in experiment.configurations]
    done: list[RunRecord] = []
    todo: list[RunTask] = []
    for task in all_tasks(experiment):
        path = run_file(out_dir, task.configuration, task.replication)
        record = read_run(path, digests[task.configuration], task.seed) if resume else None
        if record is None:
            todo.append(task)
        else:
            done.append(record)
    resumed = len(done)
    # Longest first: runs with the largest fleets and horizons start first, so no worker is
    # left with one long run at the end while the others idle (the tables do not depend on the
    # order: records are keyed by configuration and replication).
    todo.sort(key=lambda task: -_expected_cost(context.scenarios[task.configuration]))
    bar = progress(len(todo), resumed, "runs") if progress is not None and todo else None
    try:
        with contextlib.closing(engine.map(run_replication, todo, context)) as results:
            for task, record in results:
                write_run(out_dir, record, digests[task.configuration])
                done.append(record)
                if bar is not None:
                    bar.update(1)
                if on_record is not None:
                    on_record(record)
    finally:
        if bar is not None:
            bar.close()
    return done, resumed, len(todo)


def run_study(
    experiment: Experiment,
    backend: Backend,
    results_root: Path,
    *,
    resume: bool = False,
    cache_path: Path | None = None,
    progress: ProgressFactory | None = None,
    on_record: Callable[[RunRecord], None] | None = None,
    engine: Engine | None = None,
) -> StudyResult:
    """Plan the routes of every configuration, run every replication, write the tables.

    Parameters
    ----------
    experiment : Experiment
        From :func:`fleet.study.experiment.load_experiment`.
    backend : Backend
        Where to run (both phases).
    results_root : Path
        The study writes into ``results_root / experiment.name``.
    resume : bool
        Keep the finished runs of an earlier, interrupted execution of the same study.
    cache_path : Path | None
        The route cache (default: the simulator's default cache).
    progress : callable, optional
        ``progress(total, initial, what)`` returning a bar with ``update(n)`` and ``close()``.
    on_record : callable, optional
        Called with each new record after its file is written.
    engine : Engine, optional
        An already open engine for ``backend`` (kept open); by default one is opened and closed.
    """
    from fleet.files import check_output_file, claim_folder, mark_folder, remove_leftovers
    from fleet.study.routing import plan_route_tables

    start = time.perf_counter()
    out_dir = study_dir(experiment, results_root)
    # Checked before any work: the folder is ours to write, and every output can be written.
    claim_folder(out_dir, "study", "study folder")
    check_output_file(Path(cache_path) if cache_path is not None else DEFAULT_CACHE, "--cache")
    remove_leftovers(Path(results_root))
    for folder in (out_dir, out_dir / "runs"):
        remove_leftovers(folder, ours=True)
    created = not out_dir.exists()
    mark_folder(out_dir, "study")
    scenarios = _replace_configs(experiment, out_dir, created)
    with contextlib.nullcontext(engine) if engine is not None else Engine(backend) as engine:
        route_start = time.perf_counter()
        tables, table_of = plan_route_tables(scenarios, engine, cache_path, progress=progress)
        route_wall = time.perf_counter() - route_start
        context = RunContext(tuple(scenarios), tuple(tables), tuple(table_of))
        records, resumed, executed = execute_runs(
            experiment,
            context,
            engine,
            out_dir,
            resume=resume,
            progress=progress,
            on_record=on_record,
        )
    runs = runs_table(experiment, records)
    summary = summary_table(runs, experiment.sweep_keys)
    files = write_tables(out_dir, runs, summary)
    files.append(write_analytic(experiment, context, out_dir))
    run_files = [run_file(out_dir, r.configuration, r.replication) for r in records]
    files.append(write_finished(out_dir, files, run_files))
    return StudyResult(
        experiment,
        out_dir,
        runs,
        summary,
        resumed,
        executed,
        time.perf_counter() - start,
        route_wall,
        files,
    )


def _replace_configs(experiment: Experiment, out_dir: Path, created: bool) -> list[Any]:
    """Validate every configuration (staged beside ``configs/``), then start the go: forget the
    previous go's tables and put the new ``configs/`` in place of the old.

    A configuration the scenario rules reject leaves the folder as it was (a folder made for
    this go is removed again), so a finished study stays finished.
    """
    import dataclasses

    staging = out_dir / f".configs.{os.getpid()}.tmp"
    try:
        scenarios = load_scenarios(experiment, staging)
    except BaseException:
        shutil.rmtree(out_dir if created else staging, ignore_errors=True)
        raise
    forget_finished(out_dir)  # until this go's tables are written, the folder is not finished
    shutil.rmtree(out_dir / "configs", ignore_errors=True)  # a smaller grid leaves none stale
    (staging / "configs").rename(out_dir / "configs")
    staging.rmdir()
    return [dataclasses.replace(s, path=out_dir / "configs" / s.path.name) for s in scenarios]


def write_analytic(experiment: Experiment, context: RunContext, out_dir: Path) -> Path:
    """``analytic.csv``: the analytic fleet estimate of each configuration (fleet.study.curve)."""
    from fleet.study.curve import analytic_row

    rows = []
    for config in experiment.configurations:
        table = context.route_tables[context.table_of[config.index]]
        row: dict[str, Any] = {"configuration": config.index, "label": config.label}
        row.update(dict(config.values))
        row.update(analytic_row(context.scenarios[config.index], table))
        rows.append(row)
    path = out_dir / "analytic.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def tqdm_progress(total: int, initial: int, what: str) -> Any:
    """A tqdm bar over ``what`` (rate and ETA), starting at ``initial`` of ``total + initial``."""
    from tqdm import tqdm

    unit = what.removesuffix("s") or what
    return tqdm(total=total + initial, initial=initial, desc=what, unit=unit, smoothing=0.1)
