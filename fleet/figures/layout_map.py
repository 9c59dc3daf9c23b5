"""The layout map: floor, obstacles, stations, routes, passing positions and vehicle footprints.

The functions draw what they are given. Footprint polygons are computed elsewhere (from the body
heading and the vehicle's dimensions, see :func:`fleet.dashboard.geometry.footprint_polygons`) and
passed in as arrays of corner coordinates, so the drawn footprints are exactly the ones checked.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import plotly.graph_objects as go
from numpy.typing import NDArray

from fleet.figures.style import (
    FLOOR_LINE,
    OBSTACLE_FILL,
    OBSTACLE_LINE,
    PALETTE,
    ZONE_FILL,
    ZONE_LINE,
    base_layout,
)

# Vertices used to draw a circular obstacle (display only; the collision checks use the circle).
CIRCLE_DRAW_VERTICES = 48

_KIND_COLORS = {
    "machine-input": "#0072B2",
    "machine-output": "#D55E00",
    "load": "#009E73",
    "unload": "#CC79A7",
    "load-unload": "#009E73",
    "parking": "#777777",
    "charging": "#E69F00",
}


class StationLike(Protocol):
    """A docking station: ``name``, ``pose`` (x m, y m, heading rad) and ``kind``."""

    @property
    def name(self) -> str: ...
    @property
    def pose(self) -> Sequence[float]: ...
    @property
    def kind(self) -> str: ...


class LayoutLike(Protocol):
    """What the map needs of a layout (``fleet.layout.Layout`` provides it)."""

    @property
    def bounds(self) -> Sequence[float]: ...
    @property
    def obstacles(self) -> Sequence[Any]: ...
    @property
    def stations(self) -> Mapping[str, Any]: ...


@dataclass(frozen=True)
class MapPath:
    """A path to draw on the map.

    Parameters
    ----------
    name : str
        Legend and hover label.
    xy : ndarray, shape (n, 2)
        Points of the path (m), dense enough to look smooth.
    passing_points : ndarray, shape (k, 2), optional
        Passing positions of the trajectory (m), drawn as open circles.
    width : float
        Line width (px).
    color : str, optional
        Line colour; by default taken from the palette in order.
    legend_group : str, optional
        Paths of a group share one legend entry.
    hover : sequence of str, optional
        A hover text per point of ``xy`` (several routes drawn as one path, split by NaN rows).
    """

    name: str
    xy: NDArray[np.float64]
    passing_points: NDArray[np.float64] | None = None
    width: float = 2.0
    color: str | None = None
    legend_group: str | None = None
    hover: Sequence[str] | None = None


def _rings_trace_xy(
    rings: Iterable[NDArray[np.float64]],
) -> tuple[list[float | None], list[float | None]]:
    """Concatenate closed rings into one x/y list separated by None (one trace, many shapes)."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    for ring in rings:
        ring = np.asarray(ring, dtype=float)
        if len(ring) == 0:
            continue
        if not np.array_equal(ring[0], ring[-1]):
            ring = np.vstack([ring, ring[:1]])
        xs.extend(ring[:, 0].tolist())
        ys.extend(ring[:, 1].tolist())
        xs.append(None)
        ys.append(None)
    return xs, ys


def _labelled_rings(
    rings: Sequence[tuple[NDArray[np.float64], str]],
) -> tuple[list[float | None], list[float | None], list[str | None]]:
    """:func:`_rings_trace_xy` of the rings, and each ring's label at each of its points."""
    labels: list[str | None] = []
    for ring, label in rings:
        closed = 0 if np.array_equal(ring[0], ring[-1]) else 1
        labels.extend([label] * (len(ring) + closed) + [None])
    xs, ys = _rings_trace_xy(ring for ring, _ in rings)
    return xs, ys, labels


def obstacle_ring(obstacle: Any) -> NDArray[np.float64]:
    """Outline of an obstacle or a zone as an (k, 2) array: a polygon's vertices or a circle's
    outline (a circle has a ``center``; a polygon zone's is None)."""
    if getattr(obstacle, "center", None) is None:
        return np.asarray(obstacle.vertices, dtype=float)
    cx, cy = obstacle.center
    angle = np.linspace(0.0, 2.0 * math.pi, CIRCLE_DRAW_VERTICES + 1)
    return np.column_stack(
        [cx + obstacle.radius * np.cos(angle), cy + obstacle.radius * np.sin(angle)]
    )


def add_zones(fig: go.Figure, zones: Sequence[Any], **subplot: Any) -> None:
    """Add the speed zones (polygons with ``vertices`` or circles with ``center`` and
    ``radius``, each with ``name`` and ``max_speed_mps``) as one shaded trace; none: nothing."""
    if not zones:
        return
    xs, ys, labels = _labelled_rings(
        [(obstacle_ring(zone), f"{zone.name}: {zone.max_speed_mps:g} m/s") for zone in zones]
    )
    fig.add_trace(
        go.Scatter(
            x=xs,
            y=ys,
            mode="lines",
            fill="toself",
            fillcolor=ZONE_FILL,
            line={"color": ZONE_LINE, "width": 1, "dash": "dot"},
            name="speed zones",
            text=labels,
            hoveron="fills+points",
            hovertemplate="%{text}<extra></extra>",
        ),
        **subplot,
    )


def add_floor(
    fig: go.Figure,
    layout: LayoutLike,
    *,
    station_labels: bool = True,
    arrow_length_m: float = 1.2,
    **subplot: Any,
) -> None:
    """Add the floor edge, the speed zones, the obstacles and the stations to ``fig``.

    Parameters
    ----------
    fig : plotly.graph_objects.Figure
        Figure to draw into.
    layout : LayoutLike
        ``bounds`` (x_min, y_min, x_max, y_max) (m), ``obstacles`` (polygons with ``vertices`` or
        circles with ``center`` and ``radius``), ``stations`` (name -> station with ``pose``).
    station_labels : bool
        Write each station's name beside its marker.
    arrow_length_m : float
        Length of the heading arrow drawn from each station (m).
    **subplot
        ``row=``/``col=`` when drawing into a subplot.
    """
    x0, y0, x1, y1 = (float(v) for v in layout.bounds)
    fig.add_trace(
        go.Scatter(
            x=[x0, x1, x1, x0, x0],
            y=[y0, y0, y1, y1, y0],
            mode="lines",
            name="floor",
            line={"color": FLOOR_LINE, "width": 2},
            hoverinfo="skip",
            showlegend=False,
        ),
        **subplot,
    )
    add_zones(fig, getattr(layout, "zones", ()), **subplot)
    xs, ys, names = _labelled_rings([(obstacle_ring(o), o.name) for o in layout.obstacles])
    fig.add_trace(
        go.Scatter(
            x=xs,
            y=ys,
            mode="lines",
            fill="toself",
            fillcolor=OBSTACLE_FILL,
            line={"color": OBSTACLE_LINE, "width": 1},
            name="obstacles",
            text=names,
            hoveron="fills+points",
            hovertemplate="%{text}<extra></extra>",
        ),
        **subplot,
    )
    stations = list(layout.stations.values())
    if not stations:
        return
    by_kind: dict[str, list[Any]] = {}
    for station in stations:
        by_kind.setdefault(str(station.kind), []).append(station)
    for index, (kind, group) in enumerate(sorted(by_kind.items())):
        color = _KIND_COLORS.get(kind, PALETTE[index % len(PALETTE)])
        px = np.array([float(s.pose[0]) for s in group])
        py = np.array([float(s.pose[1]) for s in group])
        heading = np.array([float(s.pose[2]) for s in group])
        tip_x = px + arrow_length_m * np.cos(heading)
        tip_y = py + arrow_length_m * np.sin(heading)
        arrow_x: list[float | None] = []
        arrow_y: list[float | None] = []
        for a, b, c, d in zip(px, py, tip_x, tip_y, strict=True):
            arrow_x.extend([float(a), float(c), None])
            arrow_y.extend([float(b), float(d), None])
        fig.add_trace(
            go.Scatter(
                x=arrow_x,
                y=arrow_y,
                mode="lines",
                line={"color": color, "width": 2},
                hoverinfo="skip",
                showlegend=False,
                legendgroup=f"kind-{kind}",
            ),
            **subplot,
        )
        fig.add_trace(
            go.Scatter(
                x=tip_x,
                y=tip_y,
                mode="markers",
                marker={
                    "symbol": "triangle-up",
                    "size": 9,
                    "color": color,
                    # marker angles are clockwise from north (degrees)
                    "angle": (90.0 - np.degrees(heading)).tolist(),
                },
                hoverinfo="skip",
                showlegend=False,
                legendgroup=f"kind-{kind}",
            ),
            **subplot,
        )
        fig.add_trace(
            go.Scatter(
                x=px,
                y=py,
                mode="markers+text" if station_labels else "markers",
                name=f"station: {kind}",
                legendgroup=f"kind-{kind}",
                text=[s.name for s in group],
                textposition=label_positions(group, stations),
                textfont={"size": 10, "color": "#333"},
                marker={"size": 9, "color": color, "line": {"color": "white", "width": 1}},
                customdata=np.column_stack([heading]),
                hovertemplate="%{text}<br>(%{x:.2f}, %{y:.2f}) m, heading %{customdata[0]:.2f} rad"
                f"<br>{kind}<extra></extra>",
            ),
            **subplot,
        )


def label_positions(
    group: Sequence[Any], stations: Sequence[Any], *, crowd_m: float = 3.0
) -> list[str]:
    """Where each station's label goes: below its marker, or alternately above and below along a
    row of stations closer than ``crowd_m`` (m) to a neighbour (so ``park-1 park-2`` do not run
    into each other)."""
    out = []
    for station in group:
        x, y = float(station.pose[0]), float(station.pose[1])
        row = sorted(float(o.pose[0]) for o in stations if abs(float(o.pose[1]) - y) < 0.5)
        crowded = any(0 < abs(other - x) < crowd_m for other in row)
        if not crowded:
            out.append("bottom center")
            continue
        rank = sum(1 for other in row if other < x - 1e-9)
        out.append("top center" if rank % 2 else "bottom center")
    return out


def add_paths(fig: go.Figure, paths: Sequence[MapPath], **subplot: Any) -> None:
    """Add routes (lines) and their passing positions (open circles) to ``fig``.

    Paths sharing a ``legend_group`` get one legend entry (named after the group) that toggles
    them together.
    """
    seen_groups: set[str] = set()
    for index, path in enumerate(paths):
        color = path.color or PALETTE[index % len(PALETTE)]
        xy = np.asarray(path.xy, dtype=float)
        group = path.legend_group or f"path-{index}"
        first = group not in seen_groups
        seen_groups.add(group)
        fig.add_trace(
            go.Scatter(
                x=xy[:, 0],
                y=xy[:, 1],
                mode="lines",
                name=path.legend_group or path.name,
                legendgroup=group,
                showlegend=first,
                line={"color": color, "width": path.width},
                text=None if path.hover is None else list(path.hover),
                hovertemplate=(f"{path.name}" if path.hover is None else "%{text}")
                + "<br>(%{x:.2f}, %{y:.2f}) m<extra></extra>",
            ),
            **subplot,
        )
        if path.passing_points is not None and len(path.passing_points):
            pts = np.asarray(path.passing_points, dtype=float)
            fig.add_trace(
                go.Scatter(
                    x=pts[:, 0],
                    y=pts[:, 1],
                    mode="markers",
                    name=f"{path.name}: passing positions",
                    legendgroup=group,
                    showlegend=False,
                    marker={
                        "symbol": "circle-open",
                        "size": 9,
                        "color": color,
                        "line": {"width": 2},
                    },
                    hovertemplate="passing position (%{x:.2f}, %{y:.2f}) m<extra></extra>",
                ),
                **subplot,
            )


def footprint_trace(
    polygons: Sequence[NDArray[np.float64]] | NDArray[np.float64],
    *,
    name: str = "footprints",
    color: str = "rgba(0, 114, 178, 0.9)",
    fill: str = "rgba(0, 114, 178, 0.12)",
    hover: Sequence[str] | None = None,
) -> go.Scatter:
    """One trace holding many footprint polygons (each an (k, 2) ring of corners, m), to scale."""
    xs, ys = _rings_trace_xy(polygons)
    text: list[str | None] | None = None
    if hover is not None:
        text = []
        for poly, label in zip(polygons, hover, strict=True):
            n = len(poly) + (0 if np.array_equal(poly[0], poly[-1]) else 1)
            text.extend([label] * n + [None])
    return go.Scatter(
        x=xs,
        y=ys,
        mode="lines",
        fill="toself",
        fillcolor=fill,
        line={"color": color, "width": 1},
        name=name,
        text=text,
        hoverinfo="text" if text is not None else "skip",
    )


def equal_aspect(
    fig: go.Figure, bounds: Sequence[float], margin_m: float = 1.0, **subplot: Any
) -> None:
    """Fix the axes to the floor (plus a margin) with one metre the same length on both axes."""
    x0, y0, x1, y1 = (float(v) for v in bounds)
    fig.update_xaxes(
        title_text="x (m)", range=[x0 - margin_m, x1 + margin_m], constrain="domain", **subplot
    )
    fig.update_yaxes(
        title_text="y (m)",
        range=[y0 - margin_m, y1 + margin_m],
        scaleanchor="x",
        scaleratio=1,
        constrain="domain",
        **subplot,
    )


def layout_map_figure(
    layout: LayoutLike,
    *,
    paths: Sequence[MapPath] = (),
    footprints: Sequence[NDArray[np.float64]] | NDArray[np.float64] = (),
    title: str = "Layout",
    height: int = 620,
) -> go.Figure:
    """The layout map: floor, obstacles, stations, routes, passing positions, footprints.

    Parameters
    ----------
    layout : LayoutLike
        The plant layout (see :func:`add_floor`).
    paths : sequence of MapPath
        Routes to draw.
    footprints : sequence of ndarray, shape (k, 2) each, or ndarray, shape (n, k, 2)
        Vehicle footprint polygons (m) along the routes, drawn to scale.
    title : str
        Figure title.
    height : int
        Figure height (px).
    """
    fig = go.Figure()
    fig.update_layout(**base_layout(title, height=height))
    add_floor(fig, layout)
    if len(footprints):
        fig.add_trace(footprint_trace(footprints))
    add_paths(fig, paths)
    equal_aspect(fig, layout.bounds)
    return fig
