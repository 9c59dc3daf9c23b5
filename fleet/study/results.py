"""A study's tables: the tidy runs table and the per-configuration summary with 95% intervals.

Runs table (``runs.parquet`` / ``runs.csv``), one row per (configuration, replication):
``configuration`` (int), ``label`` (str, ``key=value, ...``), ``replication`` (int), ``seed`` (int),
one column per swept key named by its dotted path (the value as written in the study file), then one
column per KPI (float), in the simulator's KPI order.

Summary table (``summary.parquet`` / ``summary.csv``), long form, one row per (configuration, KPI):
``configuration``, ``label``, the swept-key columns, ``kpi`` (str), ``n`` (finite replications),
``mean``, ``std`` (ddof 1), ``ci_low``, ``ci_high``, ``half_width`` (Student t, n - 1 dof) and
``confidence`` (0.95).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from fleet.study.stats import mean_ci

if TYPE_CHECKING:
    from fleet.study.experiment import Experiment
    from fleet.study.tasks import RunRecord

ID_COLUMNS = ("configuration", "label", "replication", "seed")
#: The record of a finished study: written last, after its tables (:func:`write_finished`).
FINISHED_FILE = "study.json"
#: Files made from the run files; removed when a new go starts (they would be stale).
DERIVED_FILES = (
    FINISHED_FILE,
    "runs.parquet",
    "runs.csv",
    "summary.parquet",
    "summary.csv",
    "analytic.csv",
    "comparison.csv",
    "fleet_curve.csv",
    "traffic_factor.csv",
    "dashboard.html",
)
SUMMARY_STATS = ("n", "mean", "std", "ci_low", "ci_high", "half_width", "confidence")


def runs_table(experiment: Experiment, records: Iterable[RunRecord]) -> pd.DataFrame:
    """The tidy runs table (see the module doc), sorted by configuration and replication."""
    rows: list[dict[str, Any]] = []
    kpi_names: dict[str, None] = {}
    for rec in sorted(records, key=lambda r: (r.configuration, r.replication)):
        config = experiment.configurations[rec.configuration]
        row: dict[str, Any] = {
            "configuration": rec.configuration,
            "label": config.label,
            "replication": rec.replication,
            "seed": rec.seed,
        }
        row.update(dict(config.values))
        row.update(rec.kpis)
        kpi_names.update(dict.fromkeys(rec.kpis))
        rows.append(row)
    columns = [*ID_COLUMNS, *experiment.sweep_keys, *kpi_names]
    frame = pd.DataFrame(rows, columns=columns)
    for key in experiment.sweep_keys:
        frame[key] = _uniform_column(frame[key])
    for name in kpi_names:
        frame[name] = frame[name].astype(float)
    return frame


def kpi_columns(runs: pd.DataFrame, sweep_keys: Sequence[str]) -> list[str]:
    """The KPI columns of a runs table (everything but the id and swept-key columns)."""
    skip = set(ID_COLUMNS) | set(sweep_keys)
    return [c for c in runs.columns if c not in skip]


def summary_table(
    runs: pd.DataFrame, sweep_keys: Sequence[str], confidence: float = 0.95
) -> pd.DataFrame:
    """Mean and Student t interval of every KPI per configuration (long form, see module doc)."""
    kpis = kpi_columns(runs, sweep_keys)
    rows: list[dict[str, Any]] = []
    for config, group in runs.groupby("configuration", sort=True):
        head = group.iloc[0]
        for kpi in kpis:
            ci = mean_ci(group[kpi].to_numpy(dtype=float), confidence)
            row: dict[str, Any] = {"configuration": config, "label": head["label"]}
            row.update({key: head[key] for key in sweep_keys})
            row.update(
                kpi=kpi,
                n=ci.n,
                mean=ci.mean,
                std=ci.std,
                ci_low=ci.low,
                ci_high=ci.high,
                half_width=ci.half_width,
                confidence=confidence,
            )
            rows.append(row)
    columns = ["configuration", "label", *sweep_keys, "kpi", *SUMMARY_STATS]
    frame = pd.DataFrame(rows, columns=columns)
    for key in sweep_keys:
        frame[key] = _uniform_column(frame[key])
    return frame


def write_tables(out_dir: Path, runs: pd.DataFrame, summary: pd.DataFrame) -> list[Path]:
    """Write both tables as Parquet and CSV into ``out_dir``; return the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, frame in (("runs", runs), ("summary", summary)):
        for suffix in (".parquet", ".csv"):
            path = out_dir / f"{name}{suffix}"
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            if suffix == ".parquet":
                frame.to_parquet(tmp, index=False)
            else:
                frame.to_csv(tmp, index=False)
            tmp.replace(path)
            paths.append(path)
    return paths


def _uniform_column(column: pd.Series) -> pd.Series:
    """Swept values of mixed types (e.g. 2 and "auto") become strings, so Parquet can hold them."""
    kinds = {type(v) for v in column}
    if len(kinds) > 1 and not kinds <= {int, float}:
        return column.astype(str)
    return column


def labelled_groups(frame: pd.DataFrame, columns: Sequence[str]) -> list[tuple[str, pd.DataFrame]]:
    """``frame`` split by the values of ``columns``, each part labelled ``"a=1, b=x"``.

    With no columns, the whole frame under the label ``""``. Parts in sorted order of the values.
    """
    if not columns:
        return [("", frame)]
    groups = []
    for values, part in frame.groupby(list(columns), sort=True):
        items = values if isinstance(values, tuple) else (values,)
        label = ", ".join(f"{c}={v!s}" for c, v in zip(columns, items, strict=True))
        groups.append((label, part))
    return groups


def forget_finished(out_dir: Path) -> None:
    """Remove the record of a finished go and every table made from run files (a new go starts).

    Until the new go writes its tables and :data:`FINISHED_FILE`, the folder is not finished.
    """
    for name in DERIVED_FILES:
        (out_dir / name).unlink(missing_ok=True)


def write_finished(out_dir: Path, tables: Sequence[Path], run_files: Sequence[Path]) -> Path:
    """Write :data:`FINISHED_FILE`: the run files the tables were made from and their hashes."""
    import json

    record = {
        "format": "fleet-study/1",
        "runs": sorted(p.name for p in run_files),
        "tables": {p.name: _sha256(p) for p in tables},
    }
    path = out_dir / FINISHED_FILE
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(record, indent=1), encoding="utf-8")
    tmp.replace(path)
    return path


def check_finished(out_dir: Path) -> None:
    """Raise a :class:`~fleet.errors.FleetError` unless ``out_dir`` holds a finished study.

    Finished: :data:`FINISHED_FILE` is there, every table it lists has the content it recorded,
    and every run file the tables were made from is still in ``runs/``. The message names what
    is missing or changed.
    """
    import json

    from fleet.errors import FleetError

    record_path = out_dir / FINISHED_FILE
    n_runs = len(list((out_dir / "runs").glob("*.json")))
    if not record_path.is_file():
        raise FleetError(
            f"{out_dir}: not a finished study (no {FINISHED_FILE}; {n_runs} run files in runs/): "
            "run `fleet study FILE --resume` to finish it"
        )
    try:
        record = json.loads(record_path.read_text(encoding="utf-8"))
        tables, runs = dict(record["tables"]), list(record["runs"])
    except (OSError, ValueError, KeyError, TypeError):
        raise FleetError(f"{record_path}: damaged; run `fleet study FILE` again") from None
    for name, digest in tables.items():
        path = out_dir / name
        if not path.is_file():
            raise FleetError(f"{out_dir}: {name} is missing; run `fleet study FILE --resume`")
        if _sha256(path) != digest:
            raise FleetError(
                f"{out_dir}: {name} is not the table the study wrote (changed since); "
                "run `fleet study FILE --resume`"
            )
    missing = [name for name in runs if not (out_dir / "runs" / name).is_file()]
    if missing:
        raise FleetError(
            f"{out_dir}: {len(missing)} run files of its tables are missing (runs/{missing[0]}"
            + (", ..." if len(missing) > 1 else "")
            + "); run `fleet study FILE --resume`"
        )


def _sha256(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()
