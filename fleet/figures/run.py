"""Figures of one simulation run: the AGV timeline, the floor with playback, utilisation,
throughput and WIP, queues and the route table.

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

if TYPE_CHECKING:
    from fleet.dashboard.run_data import Playback, TrafficGrid
    from fleet.figures.layout_map import LayoutLike

HOUR_S = 3600.0


def clock(seconds: float) -> str:
    """Simulated time as ``h:mm:ss``."""
    s = round(float(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _states_in(frame: pd.DataFrame) -> list[str]:
    present = set(frame["state"].unique())
    return [s for s in STATE_ORDER if s in present] + sorted(present - set(STATE_ORDER))


def gantt_figure(
    intervals: pd.DataFrame,
    *,
    warmup_s: float | None = None,
    initial_range_s: tuple[float, float] | None = None,
) -> go.Figure:
    """AGV timeline: a row per AGV, a bar per state interval, coloured by state.

    Parameters
    ----------
    intervals : DataFrame
        ``agv_intervals``: ``agv, state, start_s, end_s, request_id, part_id, from_station,
        to_station, payload_kg`` and (optional) ``waits_on``. Time is drawn in hours; a
        ``blocked`` bar's hover names where the AGV waits and the AGVs it yields to.
    warmup_s : float, optional
        End of the warm-up (s), shaded.
    initial_range_s : (start, end), optional
        Time range shown at first (s); a bar narrower than a pixel is still drawn one pixel
        wide, so a whole day at once shows colours out of proportion. Double-click zooms out.
    """
    fig = go.Figure()
    agvs = sorted(intervals["agv"].unique())
    fig.update_layout(**base_layout("AGV timeline", height=max(260, 80 + 46 * len(agvs))))
    for state in _states_in(intervals):
        rows = intervals[intervals["state"] == state]
        waits_on = rows["waits_on"] if "waits_on" in rows else pd.Series("", index=rows.index)
        custom = np.column_stack(
            [
                rows["start_s"].to_numpy(float),
                rows["end_s"].to_numpy(float),
                rows["request_id"].astype(str).to_numpy(),
                rows["part_id"].astype(str).to_numpy(),
                rows["from_station"].astype(str).to_numpy(),
                rows["to_station"].astype(str).to_numpy(),
                rows["payload_kg"].to_numpy(float),
                waits_on.fillna("").astype(str).to_numpy(),
            ]
        )
        if state == "blocked":
            where = (
                "<br>waits at %{customdata[4]} to drive to %{customdata[5]}"
                "<br>yields to %{customdata[7]}"
            )
        else:
            where = "<br>from %{customdata[4]} to %{customdata[5]}"
        fig.add_trace(
            go.Bar(
                name=state,
                y=rows["agv"].to_numpy(),
                base=rows["start_s"].to_numpy(float) / HOUR_S,
                x=(rows["end_s"] - rows["start_s"]).to_numpy(float) / HOUR_S,
                orientation="h",
                marker={"color": state_color(state), "line": {"width": 0}},
                customdata=custom,
                hovertemplate="%{y} " + state + "<br>%{customdata[0]:.0f} s to "
                "%{customdata[1]:.0f} s<br>request %{customdata[2]}, part %{customdata[3]}"
                + where
                + "<br>payload %{customdata[6]} kg<extra></extra>",
            )
        )
    fig.update_layout(barmode="overlay", bargap=0.25)
    fig.update_xaxes(title_text="simulated time (h)")
    fig.update_yaxes(categoryorder="array", categoryarray=agvs[::-1], title_text="")
    if initial_range_s is not None:
        fig.update_xaxes(range=[initial_range_s[0] / HOUR_S, initial_range_s[1] / HOUR_S])
    if warmup_s:
        fig.add_vrect(
            x0=0,
            x1=warmup_s / HOUR_S,
            fillcolor="#888",
            opacity=0.12,
            line_width=0,
            annotation_text="warm-up",
            annotation_position="top left",
        )
    return fig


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


def queue_figure(queues: pd.DataFrame) -> go.Figure:
    """Parts waiting per station over time: one small step chart per station, shared time axis.

    Parameters
    ----------
    queues : DataFrame
        ``station, time_s, length``.
    """
    from plotly.subplots import make_subplots

    stations = sorted(queues["station"].unique()) or [""]
    fig = make_subplots(rows=len(stations), cols=1, shared_xaxes=True, vertical_spacing=0.012)
    fig.update_layout(**base_layout("Queue lengths per station", height=120 + 62 * len(stations)))
    fig.update_layout(showlegend=False)
    for index, station in enumerate(stations, start=1):
        rows = queues[queues["station"] == station]
        color = PALETTE[(index - 1) % len(PALETTE)]
        fig.add_trace(
            go.Scatter(
                x=rows["time_s"].to_numpy(float) / HOUR_S,
                y=rows["length"].to_numpy(),
                mode="lines",
                name=str(station),
                line={"shape": "hv", "width": 1, "color": color},
                fill="tozeroy",
                hovertemplate=f"{station}: %{{y}} parts at %{{x:.3f}} h<extra></extra>",
            ),
            row=index,
            col=1,
        )
        fig.update_yaxes(
            title_text=str(station),
            title_font={"size": 10},
            rangemode="tozero",
            nticks=3,
            row=index,
            col=1,
        )
    fig.update_xaxes(title_text="simulated time (h)", row=len(stations), col=1)
    return fig


def _fmt(values: pd.Series, digits: int) -> list[str]:
    return ["" if pd.isna(v) else f"{v:.{digits}f}" for v in values]


def route_table_html(
    pairs: pd.DataFrame, links: Mapping[tuple[str, str, float], str] | None = None
) -> str:
    """The route table as an HTML table (scrollable): time and energy empty and loaded per station
    pair, the constant-speed estimate beside each time.

    An HTML table rather than a Plotly table so that its links to route pages work in a file
    opened from disk (Plotly drops ``file:`` links).

    Parameters
    ----------
    pairs : DataFrame
        As from :func:`fleet.dashboard.run_data.route_pairs`.
    links : mapping (from, to, payload kg) -> URL, optional
        Route pages (``fleet plan``'s figures) linked from each row, empty and loaded.
    """
    import html as _html

    header = [
        "from",
        "to",
        "distance (m)",
        "empty: time (s)",
        "constant-speed (s)",
        "energy (kJ)",
        "payload (kg)",
        "loaded: time (s)",
        "constant-speed (s)",
        "energy (kJ)",
    ]
    columns = [
        pairs["from_station"].astype(str).tolist(),
        pairs["to_station"].astype(str).tolist(),
        _fmt(pairs["distance_m"], 1),
        _fmt(pairs["time_empty_s"], 2),
        _fmt(pairs["const_empty_s"], 2),
        _fmt(pairs["energy_empty_j"] / 1000.0, 2),
        _fmt(pairs["payload_kg"], 0),
        _fmt(pairs["time_loaded_s"], 2),
        _fmt(pairs["const_loaded_s"], 2),
        _fmt(pairs["energy_loaded_j"] / 1000.0, 2),
    ]
    cells = [[_html.escape(v) for v in col] for col in columns]
    if links:
        header.append("route pages")
        column = []
        rows = zip(pairs["from_station"], pairs["to_station"], pairs["payload_kg"], strict=True)
        for a, b, p in rows:
            wanted = [((a, b, 0.0), "empty")]
            if p > 0:
                wanted.append(((a, b, round(float(p), 3)), "loaded"))
            column.append(
                " ".join(
                    f'<a href="{_html.escape(links[key])}">{label}</a>'
                    for key, label in wanted
                    if key in links
                )
            )
        cells.append(column)
    head = "".join(f"<th>{_html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{row[i]}</td>" for i in range(len(cells))) + "</tr>"
        for row in zip(*cells, strict=True)
    )
    return (
        '<div style="max-height: 640px; overflow-y: auto;">'
        f'<table class="kv" id="route-table"><thead><tr>{head}</tr></thead>'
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
        return fig

    def footprint_xy(k: int) -> tuple[np.ndarray, np.ndarray]:
        polys = playback.footprints[k]  # (a, 4, 2)
        closed = np.concatenate([polys, polys[:, :1], np.full((len(polys), 1, 2), np.nan)], axis=1)
        return closed[:, :, 0].ravel(), closed[:, :, 1].ravel()

    def marker_colors(k: int) -> list[str]:
        return [state_color(str(s)) for s in playback.states[k]]

    def hover(k: int) -> list[str]:
        rows = zip(playback.agvs, playback.states[k], playback.notes[k], strict=True)
        return [f"{a}: {s} {n}".rstrip() for a, s, n in rows]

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
            go.Frame(
                name=f"frame-{k}",
                traces=animated,
                data=[
                    go.Scatter(x=fx, y=fy),
                    go.Scatter(
                        x=playback.x[k],
                        y=playback.y[k],
                        hovertext=hover(k),
                        marker={"color": marker_colors(k)},
                    ),
                ],
            )
        )
    fig.frames = frames
    step_ms = 200
    play: dict[str, Any] = {
        "frame": {"duration": step_ms, "redraw": True},
        "transition": {"duration": 0},
        "fromcurrent": True,
        "mode": "immediate",
    }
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
                "buttons": [
                    {"label": "▶ play", "method": "animate", "args": [None, play]},
                    {
                        "label": "❚❚ pause",
                        "method": "animate",
                        "args": [[None], {**play, "mode": "immediate", "frame": {"duration": 0}}],
                    },
                ],
            }
        ],
        sliders=[
            {
                "active": 0,
                "x": 0.2,
                "len": 0.8,
                "y": -0.05,
                "yanchor": "top",
                "currentvalue": {"prefix": "simulated time "},
                "steps": [
                    {
                        "label": clock(t),
                        "method": "animate",
                        "args": [
                            [f"frame-{k}"],
                            {**play, "frame": {"duration": 0, "redraw": True}},
                        ],
                    }
                    for k, t in enumerate(playback.times)
                ],
            }
        ],
        margin={"b": 130},
    )
    return fig
