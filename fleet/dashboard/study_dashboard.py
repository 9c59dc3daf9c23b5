"""The study dashboard: one HTML file (and the plotly.js it loads) from a study's results folder.

Reads ``summary.parquet`` (or ``summary.csv``), ``runs.parquet`` (or ``runs.csv``) and, when
present, ``analytic.csv`` (:mod:`fleet.study.results`, :mod:`fleet.study.curve`), and writes
``dashboard.html`` beside them with: a table of the configurations with their main KPIs; each main
KPI per configuration with its 95% confidence interval and the replications; fleet-size curves
(when a ``fleet.agvs.*`` key is swept) with the analytic estimate beside them; the traffic factor
against the fleet size (when ``traffic.enabled`` is swept, true and false, with a fleet-size key;
:mod:`fleet.study.traffic_factor`); and comparisons along every other swept key (layouts,
dispatching rules). Configurations whose queues grow without bound are named in a warning at the
top and marked in the table (:mod:`fleet.study.stability`). Values are written by
:mod:`fleet.kpi_registry` (shares in %, durations in s or min); plotly.js is loaded from
``plotly.min.js`` beside the page (written with it).
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from fleet.errors import InputFileError
from fleet.figures import study as study_figs
from fleet.figures.html import PageSection, html_table, render_page, write_plotlyjs
from fleet.kpi_registry import display_unit, format_interval, kpi_info, kpi_label
from fleet.study.stability import Unstable, unstable_configurations

MAIN_KPIS = (
    "throughput_per_h",
    "lead_time_mean_s",
    "wait_mean_s",
    "agv_utilisation",
    "empty_travel_share",
)
"""KPIs drawn per configuration (those the summary holds)."""

# KPI -> the analytic column estimating it (fleet.study.curve)
ANALYTIC_OF = {"throughput_per_h": "throughput_analytic_per_h", "wait_mean_s": "wait_analytic_s"}
FLEET_KEY_PREFIX = "fleet.agvs."
DASHBOARD_FILE = "dashboard.html"
PLOTLYJS_FILE = "plotly.min.js"


def _table(folder: Path, stem: str, required: bool = True) -> pd.DataFrame | None:
    for suffix, reader in ((".parquet", pd.read_parquet), (".csv", pd.read_csv)):
        path = folder / f"{stem}{suffix}"
        if path.is_file():
            try:
                return reader(path)
            except (OSError, ValueError) as exc:
                raise InputFileError(path, "", f"cannot be read ({exc})") from None
    if required:
        raise InputFileError(folder / f"{stem}.parquet", "", "missing from the study folder")
    return None


def sweep_keys(summary: pd.DataFrame) -> list[str]:
    """The swept keys of a summary table: its columns between ``label`` and ``kpi``."""
    cols = list(summary.columns)
    for needed in ("configuration", "label", "kpi", "mean", "ci_low", "ci_high"):
        if needed not in cols:
            raise InputFileError("summary", needed, "missing column of the summary table")
    return cols[cols.index("label") + 1 : cols.index("kpi")]


def _unit(kpi: str) -> str:
    """The unit the figures draw a KPI in (shares in %, everything else as stored)."""
    return "%" if kpi_info(kpi).kind == "share" else kpi_info(kpi).unit


def _drawn(table: pd.DataFrame | None, kpis: Sequence[str]) -> pd.DataFrame | None:
    """A copy of a summary or runs table with the share KPIs in percent (as drawn)."""
    if table is None:
        return None
    out = table.copy()
    shares = [k for k in kpis if kpi_info(k).kind == "share"]
    if "kpi" in out.columns:  # summary: one row per configuration and KPI
        rows = out["kpi"].isin(shares)
        for column in ("mean", "std", "ci_low", "ci_high", "half_width"):
            if column in out.columns:
                out.loc[rows, column] = out.loc[rows, column].astype(float) * 100.0
    else:  # runs: a column per KPI
        for kpi in shares:
            if kpi in out.columns:
                out[kpi] = out[kpi].astype(float) * 100.0
    return out


def _overview(
    summary: pd.DataFrame, keys: Sequence[str], kpis: Sequence[str], unstable: Sequence[Unstable]
) -> str:
    flagged = {u.configuration for u in unstable}
    means = summary.set_index(["configuration", "kpi"])["mean"].astype(float)
    header = ["configuration", *keys]
    for kpi in kpis:
        unit = display_unit(kpi, float(means.xs(kpi, level="kpi").median()))
        header.append(f"{kpi_label(kpi)} ({unit})")
    header.append("steady state")
    rows = []
    for config, group in summary.groupby("configuration", sort=True):
        by_kpi = group.set_index("kpi")[["mean", "ci_low", "ci_high"]].astype(float)
        cells: list[object] = [group["label"].iloc[0], *(group[k].iloc[0] for k in keys)]
        for kpi, title in zip(kpis, header[1 + len(keys) :], strict=False):
            mean, low, high = (float(v) for v in by_kpi.loc[kpi].to_numpy(dtype=float))
            unit = title.rsplit("(", 1)[1].rstrip(")")
            half = (high - low) / 2.0
            cells.append(format_interval(kpi, mean, half, unit=False, written_in=unit))
        cells.append("no: queues grow" if int(str(config)) in flagged else "yes")
        rows.append(cells)
    return html_table(rows, header)


def study_dashboard_html(
    summary: pd.DataFrame,
    runs: pd.DataFrame | None = None,
    analytic: pd.DataFrame | None = None,
    *,
    title: str = "Study",
    kpis: Sequence[str] = MAIN_KPIS,
) -> str:
    """The study dashboard as an HTML document (loading plotly.js from ``plotly.min.js``).

    Parameters
    ----------
    summary : DataFrame
        The summary table: ``configuration, label, <swept keys>, kpi, n, mean, std, ci_low,
        ci_high, ...``.
    runs : DataFrame, optional
        The runs table (one row per replication), for the replication points.
    analytic : DataFrame, optional
        ``analytic.csv`` (one row per configuration), for the fleet-size curves.
    title : str
        Page title.
    kpis : sequence of str
        KPIs drawn (those present in the summary).
    """
    from fleet.study.curve import fleet_size_curve

    keys = sweep_keys(summary)
    present = set(summary["kpi"])
    shown = [k for k in kpis if k in present]
    n_configs = summary["configuration"].nunique()
    unstable = unstable_configurations(summary)
    sections = []
    if unstable:
        items = "".join(f"<li>{html.escape(u.message())}</li>" for u in unstable)
        sections.append(
            PageSection(
                "warnings",
                "Warning: configurations without a steady state",
                note="Their waiting requests grow along every run (requests_waiting_growth_per_h "
                "above zero at 95%): the cell cannot keep up, and a longer run gives longer waits.",
                html=f'<ul class="warning" id="unstable">{items}</ul>',
            )
        )
    sections.append(
        PageSection(
            "configurations",
            "Configurations",
            note="Mean ± half-width of the 95% confidence interval (Student t over replications).",
            html=_overview(summary, keys, shown, unstable),
        )
    )
    drawn_summary = _drawn(summary, shown)
    drawn_runs = _drawn(runs, shown)
    assert drawn_summary is not None
    for kpi in shown:
        sections.append(
            PageSection(
                f"kpi-{kpi.replace('.', '-').replace('_', '-')}",
                f"{kpi_label(kpi)} per configuration ({kpi})",
                study_figs.kpi_ci_figure(drawn_summary, kpi, runs=drawn_runs, unit=_unit(kpi)),
            )
        )
    fleet_keys = [k for k in keys if k.startswith(FLEET_KEY_PREFIX)]
    for key in fleet_keys:
        curve_kpis = [
            k for k in ("throughput_per_h", "wait_mean_s", "agv_utilisation") if k in present
        ]
        curve = fleet_size_curve(drawn_summary, analytic, key, curve_kpis)
        others = [k for k in keys if k != key]
        group_column = None
        if others:
            first = summary.drop_duplicates("configuration").set_index("configuration")
            curve["others"] = [
                ", ".join(f"{o}={first.loc[c, o]}" for o in others) for c in curve["configuration"]
            ]
            group_column = "others"
        for kpi in curve_kpis:
            analytic_column = ANALYTIC_OF.get(kpi)
            sections.append(
                PageSection(
                    f"curve-{kpi.replace('_', '-')}",
                    f"Fleet size: {kpi_label(kpi)} ({kpi})",
                    study_figs.fleet_size_figure(
                        curve,
                        key,
                        kpi,
                        analytic_column=analytic_column,
                        unit=_unit(kpi),
                        group_column=group_column,
                    ),
                    note="Simulated mean with its 95% interval; dashed: the analytic estimate "
                    "(fleet.study.curve) where one exists; vertical lines: AGVs needed with "
                    "minimal and with random empty travel.",
                )
            )
    if runs is not None:
        sections.extend(_traffic_sections(runs, keys))
    for key in keys:
        if key in fleet_keys:
            continue
        sections.append(
            PageSection(
                f"compare-{key.replace('.', '-').replace('_', '-')}",
                f"Compared by {key}",
                study_figs.comparison_figure(
                    drawn_summary, key, shown, units={k: _unit(k) for k in shown}
                ),
            )
        )
    subtitle = f"{n_configs} configurations, swept: {', '.join(keys) or 'nothing'}"
    if runs is not None:
        subtitle += f", {len(runs)} runs"
    return render_page(title, sections, subtitle=subtitle, plotlyjs_src=PLOTLYJS_FILE)


def _traffic_sections(runs: pd.DataFrame, keys: Sequence[str]) -> list[PageSection]:
    """The traffic factor against each fleet-size key, when ``traffic.enabled`` is swept too."""
    from fleet.study.traffic_factor import traffic_factor_table, traffic_sweep_keys

    fleet_keys = traffic_sweep_keys(keys)
    if "throughput_per_h" not in runs.columns:
        return []
    sections = []
    for key in fleet_keys:
        table = traffic_factor_table(runs, keys, key)
        if table is None:
            continue
        grouped = table["others"].nunique() > 1 or bool(table["others"].iloc[0])
        suffix = "" if len(fleet_keys) == 1 else "-" + key.replace(".", "-").replace("_", "-")
        sections.append(
            PageSection(
                f"traffic-factor{suffix}",
                "Traffic factor against fleet size",
                study_figs.traffic_factor_figure(
                    table, key, group_column="others" if grouped else None
                ),
                note="Throughput with traffic management over throughput without it, on the "
                "same seeds: mean ratio with the 95% interval of the paired per-seed ratios "
                "(Student t; fleet.traffic.traffic_factor_curve). Below 1.0: what congestion "
                "costs.",
            )
        )
    return sections


def write_study_dashboard(
    study_dir: Path, *, out: Path | None = None, title: str | None = None
) -> Path:
    """Write ``dashboard.html`` of a study folder (see the module docstring); return its path."""
    folder = Path(study_dir)
    summary = _table(folder, "summary")
    assert summary is not None
    runs = _table(folder, "runs", required=False)
    analytic = None
    if (folder / "analytic.csv").is_file():
        analytic = pd.read_csv(folder / "analytic.csv")
    page = study_dashboard_html(summary, runs, analytic, title=title or f"Study: {folder.name}")
    path = Path(out) if out is not None else folder / DASHBOARD_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    write_plotlyjs(path.parent, PLOTLYJS_FILE)
    path.write_text(page, encoding="utf-8")
    return path
