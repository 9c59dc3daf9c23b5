"""``fleet compare STUDY``: configurations of a finished study side by side, with 95% intervals.

Prints, for the chosen KPIs, each configuration's mean ± half-width, then every pair: whether the
intervals of the means overlap and whether the paired (common random numbers) interval of the
difference excludes zero. With ``--curve KEY`` (default: a swept ``fleet.agvs.*`` key, when there is
one) also the fleet-size curve with the analytic estimate, and when the study sweeps
``traffic.enabled`` with a fleet size, the traffic factor per fleet size (throughput with traffic
over without, paired-seed 95% interval). Writes ``comparison.csv`` (``fleet_curve.csv``,
``traffic_factor.csv``) into the study's results folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

DEFAULT_KPIS = ("throughput_per_h", "wait_mean_s", "lead_time_mean_s", "agv_utilisation")


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare the configurations of a finished study (intervals, paired differences)",
        description="Compare the configurations (layouts, rules, fleet sizes) of a finished study.",
    )
    parser.add_argument(
        "study", type=Path, help="the study's results folder, or its study YAML file"
    )
    parser.add_argument(
        "--kpi",
        action="append",
        default=None,
        help=f"KPI to compare (repeatable; default: {', '.join(DEFAULT_KPIS)})",
    )
    parser.add_argument("--curve", default=None, help="swept key for the fleet-size curve")
    parser.add_argument("--results", type=Path, default=Path("results"), help="results root")
    parser.set_defaults(handler=run)


def study_folder(target: Path, results_root: Path) -> Path:
    """The results folder of a study given as a folder or as its study file."""
    from fleet.errors import FleetError

    if target.is_dir():
        folder = target
    else:
        from fleet.study.experiment import load_experiment

        folder = results_root / load_experiment(target).name
    if not folder.is_dir():
        raise FleetError(f"{folder}: no such study folder (run `fleet study` first)")
    from fleet.study.results import check_finished

    check_finished(folder)  # tables of an unfinished or changed go are never compared
    return folder


def run(args: argparse.Namespace) -> int:
    import pandas as pd

    from fleet.errors import FleetError
    from fleet.files import read_parquet
    from fleet.study.compare import compare_configurations, comparison_frame, verdict
    from fleet.study.curve import fleet_size_curve
    from fleet.study.results import ID_COLUMNS

    folder = study_folder(args.study, args.results)
    runs = read_parquet(folder / "runs.parquet", "the runs table")
    summary = read_parquet(folder / "summary.parquet", "the summary table")
    sweep_keys = [
        c
        for c in summary.columns
        if c
        not in (
            *ID_COLUMNS,
            "kpi",
            "n",
            "mean",
            "std",
            "ci_low",
            "ci_high",
            "half_width",
            "confidence",
        )
    ]
    kpis = args.kpi or [k for k in DEFAULT_KPIS if k in runs.columns]
    unknown = [k for k in kpis if k not in runs.columns]
    if unknown:
        raise FleetError(
            f"unknown KPI {unknown[0]!r} (known: {', '.join(sorted(set(summary['kpi'])))})"
        )

    print(
        f"{folder.name}: {runs['configuration'].nunique()} configurations, "
        f"{runs['replication'].nunique()} replications (common random numbers)"
    )
    _print_means(summary, kpis)
    comparisons = compare_configurations(runs, kpis)
    print("\npairs (difference a - b, paired over replications):")
    for c in comparisons:
        print(f"  {c.kpi:<22} {c.label_a}  vs  {c.label_b}: {verdict(c)}")
    n_sep = sum(c.separated for c in comparisons)
    print(f"{n_sep} of {len(comparisons)} pairs separated at 95%")
    comparison_frame(comparisons).to_csv(folder / "comparison.csv", index=False)
    print(f"wrote {folder / 'comparison.csv'}")

    key = args.curve or next((k for k in sweep_keys if k.startswith("fleet.agvs.")), None)
    if key is not None:
        analytic_path = folder / "analytic.csv"
        analytic = pd.read_csv(analytic_path) if analytic_path.exists() else None
        try:
            curve = fleet_size_curve(summary, analytic, key)
        except KeyError as exc:
            raise FleetError(str(exc.args[0])) from None
        _print_curve(curve, key)
        curve.to_csv(folder / "fleet_curve.csv", index=False)
        print(f"wrote {folder / 'fleet_curve.csv'}")
    _traffic_factor(runs, sweep_keys, folder)
    return 0


def _traffic_factor(runs: Any, sweep_keys: list[str], folder: Path) -> None:
    """Print and write ``traffic_factor.csv`` when the study sweeps traffic with a fleet size."""
    import pandas as pd

    from fleet.study.traffic_factor import traffic_factor_table, traffic_sweep_keys

    tables = []
    for key in traffic_sweep_keys(sweep_keys):
        table = traffic_factor_table(runs, sweep_keys, key)
        if table is None:
            continue
        print(f"\ntraffic factor ({key}): throughput with traffic / without, paired seeds")
        print(f"{'AGVs':>5} {'factor (95% CI)':>26} {'pairs':>6} {'with /h':>9} {'without /h':>11}")
        for _, r in table.iterrows():
            ci = f"{r['traffic_factor']:.3f} [{r['traffic_factor_low']:.3f}, "
            ci += f"{r['traffic_factor_high']:.3f}]"
            others = f"  {r['others']}" if r["others"] else ""
            print(
                f"{r[key]!s:>5} {ci:>26} {r['n']:>6} {r['throughput_per_h_with']:>9.2f} "
                f"{r['throughput_per_h_without']:>11.2f}{others}"
            )
        tables.append(table.assign(fleet_key=key).rename(columns={key: "fleet_size"}))
    if tables:
        pd.concat(tables, ignore_index=True).to_csv(folder / "traffic_factor.csv", index=False)
        print(f"wrote {folder / 'traffic_factor.csv'}")


def _print_means(summary: Any, kpis: list[str]) -> None:
    from fleet.commands.study import label_width
    from fleet.kpi_registry import format_interval
    from fleet.study.stability import unstable_configurations

    width = label_width(summary)
    print(f"\n{'configuration':<{width}}" + "".join(f"{k:>28}" for k in kpis))
    for _, group in summary.groupby("configuration", sort=True):
        rows = group.set_index("kpi")
        cells = "".join(
            f"{format_interval(k, rows.loc[k, 'mean'], rows.loc[k, 'half_width']):>28}"
            for k in kpis
        )
        label = str(group["label"].iloc[0])
        print(f"{label:<{width}}{cells}")
    for unstable in unstable_configurations(summary):
        print(f"warning: {unstable.message()}")


def _print_curve(curve: Any, key: str) -> None:
    print(f"\nfleet-size curve ({key}); analytic: M/M/c and workload estimates (fleet.analytic)")
    print(
        f"{'AGVs':>5} {'throughput/h (95% CI)':>26} {'analytic':>9} "
        f"{'wait s (95% CI)':>24} {'analytic':>9} {'AGVs needed':>12}"
    )
    for _, r in curve.iterrows():
        tp = _with_ci(r, "throughput_per_h", ".2f")
        wt = _with_ci(r, "wait_mean_s", ".1f")
        tp_a = f"{r['throughput_analytic_per_h']:.2f}" if "throughput_analytic_per_h" in r else "-"
        wt_a = f"{r['wait_analytic_s']:.1f}" if "wait_analytic_s" in r else "-"
        need = f"{r['vehicles_min']:.2f}-{r['vehicles_random']:.2f}" if "vehicles_min" in r else "-"
        # other swept keys (traffic on/off, rules) tell rows of the same fleet size apart
        parts = str(r.get("label", "")).split(", ")
        label = ", ".join(p for p in parts if not p.startswith(f"{key}=") and p != "base")
        label = f"  {label}" if label else ""
        print(f"{r[key]!s:>5} {tp:>26} {tp_a:>9} {wt:>24} {wt_a:>9} {need:>12}{label}")


def _with_ci(row: Any, kpi: str, fmt: str) -> str:
    if kpi not in row:
        return "-"
    return f"{row[kpi]:{fmt}} [{row[kpi + '_low']:{fmt}}, {row[kpi + '_high']:{fmt}}]"
