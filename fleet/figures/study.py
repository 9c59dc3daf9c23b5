"""Figures of a study: each KPI per configuration with its confidence interval, fleet-size curves
with the analytic estimate beside them, the traffic factor against the fleet size, and comparisons
along a categorical swept key.

Inputs are the study's tables (:mod:`fleet.study.results`): the summary (one row per
configuration and KPI with ``mean``, ``ci_low``, ``ci_high``), the runs table (one row per
replication) and, for curves, the frame of :func:`fleet.study.curve.fleet_size_curve`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
import plotly.graph_objects as go

from fleet.figures.style import LIMIT_LINE, PALETTE, base_layout


def _error_y(rows: pd.DataFrame) -> dict[str, object]:
    mean = rows["mean"].to_numpy(float)
    return {
        "type": "data",
        "symmetric": False,
        "array": rows["ci_high"].to_numpy(float) - mean,
        "arrayminus": mean - rows["ci_low"].to_numpy(float),
        "thickness": 1.5,
        "width": 5,
    }


def _ci_hover(unit: str) -> str:
    return (
        "%{x}<br>mean %{y:.4~r} " + unit + "<br>95% CI %{customdata[0]:.4~r} … "
        "%{customdata[1]:.4~r}<br>n = %{customdata[2]}<extra></extra>"
    )


def _custom(rows: pd.DataFrame) -> np.ndarray:
    return np.column_stack(
        [rows["ci_low"].to_numpy(float), rows["ci_high"].to_numpy(float), rows["n"].to_numpy()]
    )


def kpi_ci_figure(
    summary: pd.DataFrame,
    kpi: str,
    *,
    runs: pd.DataFrame | None = None,
    unit: str = "",
) -> go.Figure:
    """One KPI per configuration: mean with its 95% interval, replications as faint points.

    Parameters
    ----------
    summary : DataFrame
        The summary table (``configuration, label, kpi, n, mean, ci_low, ci_high``).
    kpi : str
        Which KPI.
    runs : DataFrame, optional
        The runs table; its column ``kpi`` gives the replications.
    unit : str
        Unit shown on the axis.
    """
    rows = summary[summary["kpi"] == kpi].sort_values("configuration", kind="stable")
    labels = rows["label"].astype(str).tolist()
    position = {c: float(i) for i, c in enumerate(rows["configuration"])}
    fig = go.Figure()
    fig.update_layout(**base_layout(kpi, height=380))
    if runs is not None and kpi in runs.columns:
        reps = runs[runs["configuration"].isin(position)]
        fig.add_trace(
            go.Scatter(
                # replications drawn just right of their configuration's mean
                x=[position[c] + 0.12 for c in reps["configuration"]],
                y=reps[kpi].to_numpy(float),
                mode="markers",
                name="replications",
                marker={"color": "#888", "size": 6, "opacity": 0.7},
                customdata=reps["replication"].to_numpy(),
                hovertemplate="replication %{customdata}: %{y:.4~r}<extra></extra>",
            )
        )
    fig.add_trace(
        go.Scatter(
            x=[position[c] for c in rows["configuration"]],
            y=rows["mean"].to_numpy(float),
            mode="markers",
            name="mean, 95% CI",
            text=labels,
            marker={"color": PALETTE[0], "size": 10, "symbol": "diamond"},
            error_y=_error_y(rows),
            customdata=_custom(rows),
            hovertemplate=_ci_hover(unit).replace("%{x}", "%{text}"),
        )
    )
    fig.update_yaxes(title_text=f"{kpi} ({unit})" if unit else kpi)
    fig.update_xaxes(
        title_text="configuration",
        tickmode="array",
        tickvals=list(position.values()),
        ticktext=labels,
        range=[-0.5, len(labels) - 0.5],
    )
    return fig


def fleet_size_figure(
    curve: pd.DataFrame,
    key: str,
    kpi: str,
    *,
    analytic_column: str | None = None,
    unit: str = "",
    group_column: str | None = None,
) -> go.Figure:
    """A KPI against the fleet size: simulated mean with its 95% band, the analytic estimate beside.

    Parameters
    ----------
    curve : DataFrame
        From :func:`fleet.study.curve.fleet_size_curve`: ``key``, ``<kpi>``, ``<kpi>_low``,
        ``<kpi>_high`` and the analytic columns (``vehicles_min``, ``vehicles_random``, …).
    key : str
        The swept fleet-size key (for example ``fleet.agvs.rbk``).
    kpi : str
        Which KPI (its mean and interval columns must be in ``curve``).
    analytic_column : str, optional
        The analytic estimate of the same KPI (for example ``throughput_analytic_per_h``).
    unit : str
        Unit shown on the axis.
    group_column : str, optional
        A column separating several curves (the other swept keys); one line each.
    """
    fig = go.Figure()
    fig.update_layout(**base_layout(f"{kpi} against the fleet size", height=420))
    groups: list[tuple[str, pd.DataFrame]] = [("", curve)]
    if group_column is not None:
        groups = [(str(name), rows) for name, rows in curve.groupby(group_column, sort=True)]
    for index, (name, rows) in enumerate(groups):
        rows = rows.sort_values(key, kind="stable")
        n = rows[key].to_numpy(float)
        color = PALETTE[index % len(PALETTE)]
        label = f"simulated {name}".strip()
        fig.add_trace(
            go.Scatter(
                x=n,
                y=rows[kpi].to_numpy(float),
                mode="lines+markers",
                name=f"{label}, mean and 95% CI",
                line={"color": color},
                error_y={
                    "type": "data",
                    "symmetric": False,
                    "array": (rows[f"{kpi}_high"] - rows[kpi]).to_numpy(float),
                    "arrayminus": (rows[kpi] - rows[f"{kpi}_low"]).to_numpy(float),
                },
                customdata=np.column_stack(
                    [rows[f"{kpi}_low"].to_numpy(float), rows[f"{kpi}_high"].to_numpy(float)]
                ),
                hovertemplate="%{x} AGVs: %{y:.4~r} " + unit + " (95% CI %{customdata[0]:.4~r} … "
                "%{customdata[1]:.4~r})<extra></extra>",
            )
        )
        if analytic_column is not None and analytic_column in rows.columns:
            values = rows[analytic_column].to_numpy(float)
            fig.add_trace(
                go.Scatter(
                    x=n,
                    y=np.where(np.isfinite(values), values, np.nan),
                    mode="lines+markers",
                    name=f"analytic estimate {name}".strip(),
                    line={"color": color, "dash": "dash"},
                    marker={"symbol": "x"},
                    hovertemplate="%{x} AGVs: analytic %{y:.4~r} " + unit + "<extra></extra>",
                )
            )
    for column, label in (("vehicles_min", "AGVs needed (min)"), ("vehicles_random", "(random)")):
        if column in curve.columns and np.isfinite(curve[column]).any():
            value = float(np.nanmax(curve[column].to_numpy(float)))
            fig.add_vline(
                x=value,
                line={**LIMIT_LINE, "color": "#888"},
                annotation_text=f"{label} {value:.2f}",
                annotation_position="top",
            )
    fig.update_xaxes(title_text=f"fleet size ({key})", dtick=1)
    fig.update_yaxes(title_text=f"{kpi} ({unit})" if unit else kpi, rangemode="tozero")
    return fig


def traffic_factor_figure(
    curve: pd.DataFrame,
    key: str,
    *,
    group_column: str | None = None,
    kpi: str = "throughput_per_h",
) -> go.Figure:
    """The traffic factor against the fleet size: mean with its 95% interval, a line at 1.0.

    Parameters
    ----------
    curve : DataFrame
        From :func:`fleet.study.traffic_factor.traffic_factor_table`: ``key``,
        ``traffic_factor``, ``traffic_factor_low``, ``traffic_factor_high``, ``n`` (paired seeds),
        ``<kpi>_with`` and ``<kpi>_without``; intervals are nan with fewer than two pairs.
    key : str
        The swept fleet-size key (for example ``fleet.agvs.rbk``).
    group_column : str, optional
        A column separating several curves (the other swept keys); one line each.
    kpi : str
        The KPI whose ratio is the factor (shown in the hover).
    """
    fig = go.Figure()
    fig.update_layout(**base_layout("Traffic factor against fleet size", height=400))
    groups: list[tuple[str, pd.DataFrame]] = [("", curve)]
    if group_column is not None:
        groups = [(str(name), rows) for name, rows in curve.groupby(group_column, sort=True)]
    for index, (name, rows) in enumerate(groups):
        rows = rows.sort_values(key, kind="stable")
        factor = rows["traffic_factor"].to_numpy(float)
        low = rows["traffic_factor_low"].to_numpy(float)
        high = rows["traffic_factor_high"].to_numpy(float)
        fig.add_trace(
            go.Scatter(
                x=rows[key].to_numpy(float),
                y=factor,
                mode="lines+markers",
                name=f"{f'traffic factor {name}'.strip()}, mean and 95% CI",
                line={"color": PALETTE[index % len(PALETTE)]},
                error_y={
                    "type": "data",
                    "symmetric": False,
                    "array": high - factor,
                    "arrayminus": factor - low,
                },
                customdata=np.column_stack(
                    [
                        low,
                        high,
                        rows["n"].to_numpy(float),
                        rows[f"{kpi}_with"].to_numpy(float),
                        rows[f"{kpi}_without"].to_numpy(float),
                    ]
                ),
                hovertemplate="%{x} AGVs: factor %{y:.4f} (95% CI %{customdata[0]:.4f} … "
                "%{customdata[1]:.4f}, %{customdata[2]} paired seeds)<br>"
                + kpi
                + " %{customdata[3]:.4~r} with traffic, %{customdata[4]:.4~r} without"
                "<extra></extra>",
            )
        )
    fig.add_hline(
        y=1.0,
        line={**LIMIT_LINE, "color": "#888"},
        annotation_text="1.0: no cost of traffic",
        annotation_position="bottom right",
    )
    fig.update_xaxes(title_text=f"fleet size ({key})", dtick=1)
    fig.update_yaxes(title_text="traffic factor (with traffic / without)")
    return fig


def comparison_figure(
    summary: pd.DataFrame,
    key: str,
    kpis: Sequence[str],
    *,
    units: dict[str, str] | None = None,
) -> go.Figure:
    """Configurations compared along one swept key (layout, rule): a bar per value, per KPI.

    Each KPI gets its own subplot row; bars are the means, error bars the 95% intervals.
    Configurations that differ in other swept keys are told apart by colour.

    Parameters
    ----------
    summary : DataFrame
        The summary table (with the column ``key``).
    key : str
        The swept key to compare along.
    kpis : sequence of str
        The KPIs shown.
    units : dict, optional
        KPI name -> unit.
    """
    from plotly.subplots import make_subplots

    from fleet.study.results import labelled_groups

    units = units or {}
    kpis = [k for k in kpis if k in set(summary["kpi"])]
    fig = make_subplots(rows=len(kpis), cols=1, shared_xaxes=True, subplot_titles=list(kpis))
    fig.update_layout(**base_layout(f"Compared by {key}", height=max(300, 230 * len(kpis))))
    others = [c for c in _sweep_columns(summary) if c != key]
    for row_index, kpi in enumerate(kpis, start=1):
        rows = summary[summary["kpi"] == kpi]
        for index, (label, part) in enumerate(labelled_groups(rows, others)):
            part = part.sort_values("configuration", kind="stable")  # the study file's order
            fig.add_trace(
                go.Bar(
                    x=part[key].astype(str).tolist(),
                    y=part["mean"].to_numpy(float),
                    name=label or "mean, 95% CI",
                    legendgroup=label,
                    showlegend=row_index == 1,
                    marker={"color": PALETTE[index % len(PALETTE)]},
                    error_y=_error_y(part),
                    customdata=_custom(part),
                    hovertemplate=_ci_hover(units.get(kpi, "")),
                ),
                row=row_index,
                col=1,
            )
        fig.update_yaxes(title_text=units.get(kpi, ""), row=row_index, col=1)
    fig.update_layout(barmode="group")
    fig.update_xaxes(type="category")
    return fig


def _sweep_columns(summary: pd.DataFrame) -> list[str]:
    """The swept-key columns of a summary table (between ``label`` and ``kpi``)."""
    cols = list(summary.columns)
    return cols[cols.index("label") + 1 : cols.index("kpi")]
