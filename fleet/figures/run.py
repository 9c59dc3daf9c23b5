"""Figures of one simulation run: the floor with playback, utilisation, throughput and WIP,
queues and the route table (the AGV timeline is :mod:`fleet.figures.timeline`).

Each function draws frames prepared by :mod:`fleet.dashboard.run_data`; nothing here simulates,
plans or aggregates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import plotly.graph_objects as go

from fleet.figures.layout_map import MapPath, add_floor, add_paths, equal_aspect
from fleet.figures.style import PALETTE, STATE_ORDER, base_layout, state_color
from fleet.figures.timeline import clock

if TYPE_CHECKING:
    from fleet.dashboard.run_data import Playback, TrafficGrid
    from fleet.figures.layout_map import LayoutLike

HOUR_S = 3600.0


def _states_in(frame: pd.DataFrame) -> list[str]:
    present = set(frame["state"].unique())
    return [s for s in STATE_ORDER if s in present] + sorted(present - set(STATE_ORDER))


def utilisation_figure(times: pd.DataFrame, *, title: str = "Time per state") -> go.Figure:
    """Share of the observation window each AGV spent in each state, stacked (and the fleet mean).

    Parameters
    ----------
    times : DataFrame
        ``agv, state, share`` (0..1) as from :func:`fleet.dashboard.run_data.state_times`, with
        a row per AGV and state; an AGV named ``"mean"`` is drawn last as the fleet mean.
    """
    agvs = sorted(a for a in times["agv"].unique() if a != "mean")
    if "mean" in set(times["agv"]):
        agvs.append("mean")
    colors = {state: state_color(state) for state in _states_in(times)}
    return _stacked_shares(times, "agv", agvs, colors, title, 360)


def _stacked_shares(
    frame: pd.DataFrame,
    by: str,
    order: list[str],
    colors: dict[str, str],
    title: str,
    height: int,
) -> go.Figure:
    """Bars of ``frame``'s ``share`` (0..1) per ``by`` value in ``order``, a trace per state,
    stacked to 100 %."""
    fig = go.Figure()
    fig.update_layout(**base_layout(title, height=height))
    for state, color in colors.items():
        rows = frame[frame["state"] == state].set_index(by).reindex(order)
        share = rows["share"].fillna(0.0).to_numpy(float)
        fig.add_trace(
            go.Bar(
                name=state,
                x=order,
                y=share * 100.0,
                marker={"color": color},
                customdata=share,
                hovertemplate="%{x} " + state + ": %{y:.1f} %<extra></extra>",
            )
        )
    fig.update_layout(barmode="stack")
    fig.update_yaxes(title_text="share of time (%)", range=[0, 100])
    return fig


def battery_figure(
    samples: pd.DataFrame, *, warmup_s: float | None = None, title: str = "State of charge"
) -> go.Figure:
    """Each AGV's state of charge over the run: a line through its ``time_s, agv, soc`` samples
    (linear between them), in percent, the time axis in hours."""
    fig = go.Figure()
    fig.update_layout(**base_layout(title, height=340))
    for i, (agv, rows) in enumerate(samples.groupby("agv", sort=True)):
        fig.add_trace(
            go.Scatter(
                name=str(agv),
                x=rows["time_s"].to_numpy(float) / 3600.0,
                y=rows["soc"].to_numpy(float) * 100.0,
                mode="lines",
                line={"color": PALETTE[i % len(PALETTE)], "width": 1.5},
                hovertemplate=f"{agv}" + " %{x:.2f} h: %{y:.1f} %<extra></extra>",
            )
        )
    if warmup_s:
        fig.add_vrect(
            x0=0.0, x1=warmup_s / 3600.0, fillcolor="#eeeeee", line_width=0, layer="below"
        )
    fig.update_xaxes(title_text="time (h)")
    fig.update_yaxes(title_text="state of charge (%)")
    return fig


MACHINE_STATE_COLORS = {
    "processing": "#009E73",
    "blocked": "#CC0000",
    "down": "#000000",
    "idle": "#c7c7c7",
}


def machine_states_figure(shares: pd.DataFrame, *, title: str = "Machine states") -> go.Figure:
    """Share of the observation window each machine spent processing, blocked, down and idle.

    Parameters
    ----------
    shares : DataFrame
        ``machine, state, share`` (0..1) as from
        :func:`fleet.dashboard.run_data.machine_state_shares`.
    """
    machines = sorted(shares["machine"].unique())
    return _stacked_shares(shares, "machine", machines, MACHINE_STATE_COLORS, title, 320)


def throughput_wip_figure(
    throughput: pd.DataFrame, wip: pd.DataFrame, *, warmup_s: float | None = None
) -> go.Figure:
    """Parts leaving per hour (bars) and work in progress (step line, right axis).

    Parameters
    ----------
    throughput : DataFrame
        ``start_s, end_s, exits, parts_per_h`` per bin.
    wip : DataFrame
        ``time_s, wip`` (step function).
    warmup_s : float, optional
        End of the warm-up (s), shaded.
    """
    fig = go.Figure()
    fig.update_layout(**base_layout("Throughput and work in progress", height=380))
    mid = 0.5 * (throughput["start_s"] + throughput["end_s"]).to_numpy(float) / HOUR_S
    width = (throughput["end_s"] - throughput["start_s"]).to_numpy(float) / HOUR_S
    fig.add_trace(
        go.Bar(
            x=mid,
            y=throughput["parts_per_h"].to_numpy(float),
            width=width * 0.9,
            name="throughput (parts/h)",
            marker={"color": PALETTE[0]},
            customdata=throughput["exits"].to_numpy(),
            hovertemplate="%{x:.2f} h: %{y:.1f} parts/h (%{customdata} parts)<extra></extra>",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=wip["time_s"].to_numpy(float) / HOUR_S,
            y=wip["wip"].to_numpy(),
            name="WIP (parts)",
            mode="lines",
            line={"color": PALETTE[1], "shape": "hv", "width": 1.5},
            yaxis="y2",
        )
    )
    fig.update_layout(
        yaxis={"title": {"text": "parts per hour"}, "rangemode": "tozero"},
        yaxis2={
            "title": {"text": "work in progress (parts)"},
            "overlaying": "y",
            "side": "right",
            "rangemode": "tozero",
            "showgrid": False,
        },
        margin={"r": 70},
    )
    fig.update_xaxes(title_text="simulated time (h)")
    if warmup_s:
        fig.add_vrect(x0=0, x1=warmup_s / HOUR_S, fillcolor="#888", opacity=0.12, line_width=0)
    return fig


def queue_heatmap_figure(queues: pd.DataFrame, *, warmup_s: float | None = None) -> go.Figure:
    """Parts waiting per station over time as a heat map: a row per station, a column per time
    bucket, the colour the bucket's time-mean queue length.

    Parameters
    ----------
    queues : DataFrame
        ``station, start_s, end_s, mean_length`` per station and bucket (as from
        :func:`fleet.dashboard.run_data.queue_buckets`).
    warmup_s : float, optional
        End of the warm-up (s), marked by a line.
    """
    stations = sorted(queues["station"].unique())
    fig = go.Figure()
    fig.update_layout(**base_layout("Queue lengths per station", height=140 + 26 * len(stations)))
    if stations:
        grid = queues.pivot(index="station", columns="start_s", values="mean_length")
        grid = grid.reindex(stations)
        starts = grid.columns.to_numpy(float)
        ends = queues.groupby("start_s")["end_s"].first().reindex(starts).to_numpy(float)
        labels = [f"{clock(a)}–{clock(b)}" for a, b in zip(starts, ends, strict=True)]
        fig.add_trace(
            go.Heatmap(
                x=0.5 * (starts + ends) / HOUR_S,
                y=stations,
                z=grid.to_numpy(float),
                customdata=np.tile(np.array(labels, dtype=object), (len(stations), 1)),
                colorscale="Blues",
                zmin=0.0,
                colorbar={"title": {"text": "parts<br>(mean)"}},
                hovertemplate="%{y}, %{customdata}: %{z:.2f} parts waiting on average"
                "<extra></extra>",
                xgap=0,
                ygap=1,
            )
        )
        ticks = [t for t in range(0, int(ends[-1] // HOUR_S) + 1, 2)] if len(ends) else []
        fig.update_xaxes(
            tickmode="array", tickvals=ticks, ticktext=[clock(t * HOUR_S)[:-3] for t in ticks]
        )
    if warmup_s:
        fig.add_vline(x=warmup_s / HOUR_S, line={"color": "#444", "dash": "dot", "width": 1})
    fig.update_xaxes(title_text="simulated time (h:mm)")
    fig.update_yaxes(autorange="reversed", title_text="")
    return fig


def _fmt(values: pd.Series, digits: int) -> list[str]:
    return ["" if pd.isna(v) else f"{v:.{digits}f}" for v in values]


def route_table_html(
    route_table: pd.DataFrame, links: Mapping[tuple[str, str, float], str] | None = None
) -> str:
    """The route table as an HTML table (scrollable): a row per route (from, to, load), the planned
    route (its time, length and traction energy) beside the constant-speed estimate (its time
    over the shortest free path, which is shorter than the planned one) and their ratio.

    An HTML table rather than a Plotly table so that its links to route pages work in a file
    opened from disk (Plotly drops ``file:`` links).

    Parameters
    ----------
    route_table : DataFrame
        ``route_table.csv``: ``from_station, to_station, payload_kg, time_s, distance_m,
        energy_j, constant_speed_time_s`` (one row per route; several vehicle types give
        several rows).
    links : mapping (from, to, payload kg) -> URL, optional
        Route pages (``fleet plan``'s figures) linked from each row.
    """
    import html as _html

    table = route_table.sort_values(["from_station", "to_station", "payload_kg"], kind="stable")
    ratio = table["time_s"] / table["constant_speed_time_s"]
    load = ["empty" if p == 0 else f"{p:g} kg" for p in table["payload_kg"]]
    columns = [
        table["from_station"].astype(str).tolist(),
        table["to_station"].astype(str).tolist(),
        load,
        _fmt(table["time_s"], 1),
        _fmt(table["distance_m"], 1),
        _fmt(table["energy_j"] / 1000.0, 2),
        _fmt(table["constant_speed_time_s"], 1),
        _fmt(ratio, 2),
    ]
    cells = [[_html.escape(v) for v in col] for col in columns]
    header = [
        ("from", 1),
        ("to", 1),
        ("load", 1),
        ("time (s)", 1),
        ("path length (m)", 1),
        ("traction energy (kJ)", 1),
        ("time (s)", 1),
        ("planned ÷ estimate", 1),
    ]
    if links:
        header.append(("route page", 1))
        rows = zip(table["from_station"], table["to_station"], table["payload_kg"], strict=True)
        cells.append(
            [
                f'<a href="{_html.escape(links[key])}">open</a>' if key in links else ""
                for key in ((str(a), str(b), round(float(p), 3)) for a, b, p in rows)
            ]
        )
    n_extra = len(header) - 8
    group = (
        '<tr><th colspan="3">route</th><th colspan="3">planned minimum-time route</th>'
        '<th colspan="1">constant-speed estimate (shortest free path)</th><th></th>'
        + ("<th></th>" * n_extra)
        + "</tr>"
    )
    head = "".join(f"<th>{_html.escape(h)}</th>" for h, _ in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{row[i]}</td>" for i in range(len(cells))) + "</tr>"
        for row in zip(*cells, strict=True)
    )
    return (
        '<div style="max-height: 640px; overflow-y: auto;">'
        f'<table class="kv" id="route-table"><thead>{group}<tr>{head}</tr></thead>'
        f"<tbody>{body}</tbody></table></div>"
    )


def route_times_figure(pairs: pd.DataFrame) -> go.Figure:
    """Planned (dynamic) route time against the constant-speed estimate, empty and loaded."""
    fig = go.Figure()
    fig.update_layout(**base_layout("Planned time against the constant-speed estimate", height=420))
    label = pairs["from_station"].astype(str) + " → " + pairs["to_station"].astype(str)
    hi = 0.0
    for index, (name, t_col, c_col) in enumerate(
        (("empty", "time_empty_s", "const_empty_s"), ("loaded", "time_loaded_s", "const_loaded_s"))
    ):
        rows = pairs[[t_col, c_col]].notna().all(axis=1)
        if not rows.any():
            continue
        c = pairs.loc[rows, c_col].to_numpy(float)
        t = pairs.loc[rows, t_col].to_numpy(float)
        hi = max(hi, float(np.max(c)), float(np.max(t)))
        fig.add_trace(
            go.Scatter(
                x=c,
                y=t,
                mode="markers",
                name=name,
                text=label[rows].tolist(),
                marker={"color": PALETTE[index], "size": 7, "opacity": 0.8},
                hovertemplate="%{text}<br>constant-speed %{x:.1f} s, planned %{y:.1f} s"
                "<extra></extra>",
            )
        )
    fig.add_trace(
        go.Scatter(
            x=[0, hi], y=[0, hi], mode="lines", name="equal", line={"color": "#999", "dash": "dot"}
        )
    )
    fig.update_xaxes(title_text="constant-speed estimate (s)", rangemode="tozero")
    fig.update_yaxes(title_text="planned minimum time (s)", rangemode="tozero")
    return fig


def floor_figure(
    layout: LayoutLike,
    *,
    traffic: TrafficGrid | None = None,
    routes: Sequence[MapPath] = (),
    playback: Playback | None = None,
    title: str = "The floor",
    height: int = 720,
) -> go.Figure:
    """The floor: obstacles, stations, the driven routes, a traffic heat map and AGV playback.

    The playback animates one trace of footprint polygons (to scale) and one of CG markers
    coloured by state; static layers are not repeated in the frames. Slider and play button
    sit under the map.

    Parameters
    ----------
    layout : LayoutLike
        Floor, obstacles and stations.
    traffic : TrafficGrid, optional
        AGV-seconds per floor cell; empty cells are transparent.
    routes : sequence of MapPath
        The routes driven (drawn thin, under the playback).
    playback : Playback, optional
        AGV poses, states and footprints at the frame times.
    """
    fig, frames = floor_figure_and_frames(
        layout, traffic=traffic, routes=routes, playback=playback, title=title, height=height
    )
    if frames:
        fig.frames = [go.Frame(**frame) for frame in frames]
    return fig


def floor_figure_and_frames(
    layout: LayoutLike,
    *,
    traffic: TrafficGrid | None = None,
    routes: Sequence[MapPath] = (),
    playback: Playback | None = None,
    title: str = "The floor",
    height: int = 720,
) -> tuple[go.Figure, list[dict[str, Any]]]:
    """:func:`floor_figure` without its frames, and the frames as plain dictionaries.

    A page writes them as they are (:class:`fleet.figures.html.PageSection`'s ``frames``):
    plotly's graph objects for the 1,800 frames of a day's playback took seconds to build and
    check, for data that this module made well-formed.
    """
    fig = go.Figure()
    fig.update_layout(**base_layout(title, height=height))
    fig.update_layout(
        legend={"orientation": "v", "x": 1.0, "xanchor": "left", "y": 1.0, "yanchor": "top"}
    )
    if traffic is not None and np.any(traffic.seconds > 0):
        z = np.where(traffic.seconds > 0, traffic.seconds / 60.0, np.nan)
        fig.add_trace(
            go.Heatmap(
                x=traffic.x_centers,
                y=traffic.y_centers,
                z=z,
                colorscale="YlOrRd",
                opacity=0.7,
                name="traffic",
                colorbar={
                    "title": {"text": "AGV-min<br>per cell"},
                    "len": 0.35,
                    "x": 1.0,
                    "xanchor": "left",
                    "y": 0.0,
                    "yanchor": "bottom",
                },
                hovertemplate="(%{x:.1f}, %{y:.1f}) m: %{z:.1f} AGV-min<extra>traffic</extra>",
                zmin=0.0,
            )
        )
    add_floor(fig, layout)
    add_paths(fig, routes)
    equal_aspect(fig, layout.bounds)
    if playback is None or len(playback.times) == 0:
        return fig, []

    def footprint_xy(k: int) -> tuple[np.ndarray, np.ndarray]:
        polys = playback.footprints[k]  # (a, 4, 2)
        closed = np.concatenate([polys, polys[:, :1], np.full((len(polys), 1, 2), np.nan)], axis=1)
        return closed[:, :, 0].ravel(), closed[:, :, 1].ravel()

    def marker_colors(k: int) -> list[str]:
        return [state_color(str(s)) for s in playback.states[k]]

    def hover(k: int) -> list[str]:
        return [f"{a}: {s}" for a, s in zip(playback.agvs, playback.states[k], strict=True)]

    fx, fy = footprint_xy(0)
    fig.add_trace(
        go.Scatter(
            x=fx,
            y=fy,
            mode="lines",
            fill="toself",
            name="AGV footprints",
            line={"color": "#111", "width": 1},
            fillcolor="rgba(20, 20, 20, 0.35)",
            hoverinfo="skip",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=playback.x[0],
            y=playback.y[0],
            mode="markers+text",
            name="AGVs",
            text=list(playback.agvs),
            textposition="top center",
            textfont={"size": 10},
            hovertext=hover(0),
            hoverinfo="text",
            marker={"size": 9, "color": marker_colors(0), "line": {"color": "#111", "width": 1}},
        )
    )
    animated = [len(fig.data) - 2, len(fig.data) - 1]
    frames = []
    for k in range(len(playback.times)):
        fx, fy = footprint_xy(k)
        frames.append(
            {
                "data": [
                    {"type": "scatter", "x": fx, "y": fy},
                    {
                        "type": "scatter",
                        "x": playback.x[k],
                        "y": playback.y[k],
                        "hovertext": hover(k),
                        "marker": {"color": marker_colors(k)},
                    },
                ],
                "name": f"frame-{k}",
                "traces": animated,
            }
        )
    for state in sorted(set(playback.states.ravel()) - {""}, key=_state_rank):
        fig.add_trace(  # legend entries for the marker colours (no data)
            go.Scatter(
                x=[None],
                y=[None],
                mode="markers",
                name=f"AGV {state}",
                legend="legend2",
                marker={"size": 9, "color": state_color(str(state)), "line": {"color": "#111"}},
                hoverinfo="skip",
            )
        )
    fig.update_layout(  # the state colours in a row above the map, apart from the layers
        legend2={
            "orientation": "h",
            "x": 0.0,
            "xanchor": "left",
            "y": 1.0,
            "yanchor": "bottom",
            "title": {"text": "AGV state (playback):"},
        }
    )
    step_s = float(playback.times[1] - playback.times[0]) if len(playback.times) > 1 else 1.0

    def play(frame_ms: int) -> dict[str, Any]:
        return {
            "frame": {"duration": frame_ms, "redraw": True},
            "transition": {"duration": 0},
            "fromcurrent": True,
            "mode": "immediate",
        }

    speeds = [
        {"label": f"▶ {speed:g}×", "method": "animate", "args": [None, play(ms)]}
        for speed, ms in ((s_, round(1000.0 * step_s / s_)) for s_ in playback_speeds(step_s))
    ]
    pause = {
        "label": "❚❚ pause",
        "method": "animate",
        "args": [
            [None],
            {
                "frame": {"duration": 0, "redraw": False},
                "mode": "immediate",
                "transition": {"duration": 0},
            },
        ],
    }
    # a slider step per frame drew hundreds of labelled ticks (seconds of drawing): at most 60
    slider_every = max(1, -(-len(playback.times) // 60))
    fig.update_layout(
        updatemenus=[
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.0,
                "y": -0.08,
                "xanchor": "left",
                "yanchor": "top",
                "showactive": False,
                "buttons": [*speeds, pause],
            }
        ],
        sliders=[
            {
                "active": 0,
                "x": 0.38,
                "len": 0.62,
                "y": -0.05,
                "yanchor": "top",
                "currentvalue": {"prefix": "simulated time "},
                "steps": [
                    {
                        "label": clock(t),
                        "method": "animate",
                        "args": [[f"frame-{k}"], play(0)],
                    }
                    for k, t in enumerate(playback.times)
                    if k % slider_every == 0
                ],
            }
        ],
        margin={"b": 130},
    )
    return fig, frames


def _state_rank(state: str) -> int:
    return STATE_ORDER.index(state) if state in STATE_ORDER else len(STATE_ORDER)


def playback_speeds(step_s: float) -> tuple[float, ...]:
    """Playback speeds offered (simulated seconds per real second): a frame every 400 ms, 100 ms
    and 40 ms, rounded to whole multiples."""
    return tuple(float(max(1, round(step_s * 1000.0 / ms))) for ms in (400, 100, 40))
