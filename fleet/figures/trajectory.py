"""The paper's figures for one trajectory (its figures 6-8 and 12-18), and the route page.

Every function takes finished results: a :class:`planner.timing.trajectory.Trajectory`, the
:class:`planner.vehicle.dynamics.DynamicsSamples` evaluated along it, and the
:class:`planner.vehicle.parameters.Vehicle` they were computed for. Nothing here evaluates the
model.
Lateral quantities (steering, slip and sideslip angles) are drawn only where the samples mark them
valid (speed at or above the creep speed, ``samples.lateral_valid``); elsewhere the lateral
constraints are not enforced and a rest-to-rest spline's curvature is unbounded.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import plotly.graph_objects as go
from numpy.typing import NDArray
from plotly.subplots import make_subplots

from fleet.figures.html import PageSection, render_page
from fleet.figures.style import LIMIT_LINE, PALETTE, base_layout

if TYPE_CHECKING:
    from fleet.figures.layout_map import LayoutLike
    from planner.timing.trajectory import Trajectory
    from planner.vehicle.dynamics import DynamicsSamples
    from planner.vehicle.parameters import Vehicle


def _lateral(samples: DynamicsSamples, values: NDArray[np.float64]) -> NDArray[np.float64]:
    """The values where lateral quantities are valid, NaN (a gap in the line) elsewhere."""
    return np.where(np.asarray(samples.lateral_valid, dtype=bool), values, np.nan)


def _time_figure(title: str, y_title: str, height: int = 340) -> go.Figure:
    fig = go.Figure()
    fig.update_layout(**base_layout(title, height=height))
    fig.update_xaxes(title_text="time t (s)")
    fig.update_yaxes(title_text=y_title)
    return fig


def _limit(fig: go.Figure, t: NDArray[np.float64], value: float, name: str, **kw: Any) -> None:
    """A dashed horizontal limit line over the time range."""
    fig.add_trace(
        go.Scatter(
            x=[float(t[0]), float(t[-1])],
            y=[value, value],
            mode="lines",
            name=name,
            line=LIMIT_LINE,
            hoverinfo="name+y",
            **kw,
        )
    )


def path_figure(trajectory: Trajectory, samples: DynamicsSamples) -> go.Figure:
    """The path in the floor plane (equal aspect) with its passing positions (paper fig. 6, 12).

    Parameters
    ----------
    trajectory : Trajectory
        Gives the passing positions, shape (m+1, 2) (m).
    samples : DynamicsSamples
        Dense samples along the trajectory; ``x``, ``y`` (m) and ``speed`` (m/s) are drawn.
    """
    points = np.asarray(trajectory.points, dtype=float)
    fig = go.Figure()
    fig.update_layout(**base_layout("Path", height=520))
    fig.add_trace(
        go.Scatter(
            x=samples.x,
            y=samples.y,
            mode="lines",
            name="centre of gravity",
            line={"color": PALETTE[0], "width": 2.5},
            customdata=np.column_stack([samples.t, samples.speed]),
            hovertemplate="x %{x:.2f} m, y %{y:.2f} m<br>t %{customdata[0]:.2f} s, "
            "V %{customdata[1]:.2f} m/s<extra></extra>",
        )
    )
    knot_times = np.asarray(trajectory.knot_times, dtype=float)
    fig.add_trace(
        go.Scatter(
            x=points[:, 0],
            y=points[:, 1],
            mode="markers+text",
            name="passing positions",
            text=[f"p{j}" for j in range(len(points))],
            textposition="top right",
            marker={"color": "#222", "size": 9, "symbol": "circle-open", "line": {"width": 2}},
            customdata=knot_times,
            hovertemplate="%{text}: (%{x:.2f}, %{y:.2f}) m at t %{customdata:.2f} s<extra></extra>",
        )
    )
    for idx, (label, symbol) in ((0, ("start", "square")), (-1, ("goal", "star"))):
        fig.add_trace(
            go.Scatter(
                x=[points[idx, 0]],
                y=[points[idx, 1]],
                mode="markers",
                name=label,
                marker={"size": 13, "symbol": symbol, "color": PALETTE[3 if idx else 2]},
            )
        )
    fig.update_xaxes(title_text="x (m)")
    fig.update_yaxes(title_text="y (m)", scaleanchor="x", scaleratio=1)
    return fig


def speed_figure(
    samples: DynamicsSamples,
    vehicle: Vehicle,
    knot_times: NDArray[np.float64] | None = None,
    zone_limit_mps: NDArray[np.float64] | None = None,
) -> go.Figure:
    """Speed V(t) against the speed limit (paper fig. 7, 10, 15a, 16).

    Parameters
    ----------
    samples : DynamicsSamples
        ``t`` (s) and ``speed`` (m/s), shape (n,).
    vehicle : Vehicle
        Gives ``max_speed_mps``.
    knot_times : ndarray, shape (m+1,), optional
        Times of the passing positions (s), drawn as dotted vertical lines.
    zone_limit_mps : ndarray, shape (n,), optional
        The speed zones' limit at every sample (m/s, ``inf`` outside them), drawn as the speed
        limit along the path where it is below v_max.
    """
    fig = _time_figure("Speed", "speed V (m/s)")
    fig.add_trace(
        go.Scatter(x=samples.t, y=samples.speed, mode="lines", name="V", line={"color": PALETTE[0]})
    )
    _limit(fig, samples.t, vehicle.max_speed_mps, "v_max")
    if zone_limit_mps is not None and np.any(np.isfinite(zone_limit_mps)):
        limit = np.minimum(np.asarray(zone_limit_mps, dtype=float), vehicle.max_speed_mps)
        fig.add_trace(
            go.Scatter(
                x=samples.t,
                y=limit,
                mode="lines",
                name="zone limit",
                line={"color": "#dc8c00", "width": 1.5, "shape": "hv"},
                hoverinfo="name+y",
            )
        )
    if knot_times is not None:
        for tk in np.asarray(knot_times, dtype=float)[1:-1]:
            fig.add_vline(x=float(tk), line={"color": "#bbb", "dash": "dot", "width": 1})
    return fig


def torque_figure(samples: DynamicsSamples) -> go.Figure:
    """Rear (drive and brake) and front (brake) wheel torques (paper fig. 8, 11, 18).

    Parameters
    ----------
    samples : DynamicsSamples
        ``t`` (s), ``torque_rear`` and ``torque_front`` (N m), shape (n,).
    """
    fig = _time_figure("Wheel torques", "torque (N m)")
    fig.add_trace(
        go.Scatter(
            x=samples.t,
            y=samples.torque_rear,
            mode="lines",
            name="rear",
            line={"color": PALETTE[0]},
        )
    )
    fig.add_trace(
        go.Scatter(
            x=samples.t,
            y=samples.torque_front,
            mode="lines",
            name="front",
            line={"color": PALETTE[1], "dash": "dash"},
        )
    )
    return fig


def steering_figure(samples: DynamicsSamples, vehicle: Vehicle) -> go.Figure:
    """Steering angle δ(t) against ±δ_max (paper fig. 13b).

    Parameters
    ----------
    samples : DynamicsSamples
        ``t`` (s), ``delta`` (rad), ``lateral_valid`` (bool), shape (n,).
    vehicle : Vehicle
        Gives ``max_steering_angle_rad``.
    """
    fig = _time_figure("Steering angle", "steering angle δ (rad)")
    fig.add_trace(
        go.Scatter(
            x=samples.t,
            y=_lateral(samples, samples.delta),
            mode="lines",
            name="δ",
            line={"color": PALETTE[0]},
        )
    )
    limit = vehicle.max_steering_angle_rad
    _limit(fig, samples.t, limit, "+δ_max")
    _limit(fig, samples.t, -limit, "−δ_max", showlegend=False)
    return fig


def friction_figure(samples: DynamicsSamples) -> go.Figure:
    """Friction-circle use √(Fx² + Fy²) / (μ Fz) per axle against its limit 1 (paper fig. 14, 17).

    Parameters
    ----------
    samples : DynamicsSamples
        ``t`` (s), ``friction_use_front`` and ``friction_use_rear`` (-), shape (n,).
    """
    fig = make_subplots(
        rows=1, cols=2, subplot_titles=("front axle", "rear axle"), shared_yaxes=True
    )
    fig.update_layout(**base_layout("Friction-circle use", height=360))
    fig.update_layout(legend={"y": 1.1}, margin={"t": 80})
    for col, (name, values) in enumerate(
        (("front", samples.friction_use_front), ("rear", samples.friction_use_rear)), start=1
    ):
        fig.add_trace(
            go.Scatter(
                x=samples.t, y=values, mode="lines", name=name, line={"color": PALETTE[col - 1]}
            ),
            row=1,
            col=col,
        )
        fig.add_trace(
            go.Scatter(
                x=[float(samples.t[0]), float(samples.t[-1])],
                y=[1.0, 1.0],
                mode="lines",
                name="limit μ F_z",
                line=LIMIT_LINE,
                showlegend=col == 1,
            ),
            row=1,
            col=col,
        )
        fig.update_xaxes(title_text="time t (s)", row=1, col=col)
    fig.update_yaxes(title_text="√(Fx² + Fy²) / (μ Fz)", row=1, col=1)
    return fig


def slip_figure(samples: DynamicsSamples) -> go.Figure:
    """Tire slip angles α_F, α_R and the body sideslip β (paper fig. 15b).

    Parameters
    ----------
    samples : DynamicsSamples
        ``t`` (s), ``slip_front``, ``slip_rear`` and ``beta`` (rad), ``lateral_valid``, shape (n,).
    """
    fig = _time_figure("Slip and sideslip angles", "angle (rad)")
    for name, values, color, dash in (
        ("α_F front slip", samples.slip_front, PALETTE[0], "longdash"),
        ("α_R rear slip", samples.slip_rear, PALETTE[1], "dash"),
        ("β sideslip", samples.beta, PALETTE[2], "solid"),
    ):
        fig.add_trace(
            go.Scatter(
                x=samples.t,
                y=_lateral(samples, values),
                mode="lines",
                name=name,
                line={"color": color, "dash": dash},
            )
        )
    return fig


def drive_force_figure(samples: DynamicsSamples, vehicle: Vehicle, n_curve: int = 200) -> go.Figure:
    """Rear longitudinal force F_xR against the motor curve F_max(V) (paper fig. 13a).

    Left: F_xR(t) and the available F_max(V(t)); right: the operating points in the (V, F) plane
    with the motor curve F_max(V) = min(F_drive, P / V) over 0 … v_max.

    Parameters
    ----------
    samples : DynamicsSamples
        ``t`` (s), ``speed`` (m/s), ``fx_rear`` and ``drive_limit`` (N), shape (n,).
    vehicle : Vehicle
        Gives the motor curve (:meth:`Vehicle.max_drive_force`) and ``max_speed_mps``.
    n_curve : int
        Points on the drawn motor curve.
    """
    fig = make_subplots(
        rows=1,
        cols=2,
        subplot_titles=("over time", "against speed (motor curve)"),
        column_widths=[0.6, 0.4],
    )
    fig.update_layout(**base_layout("Drive force", height=380))
    fig.update_layout(legend={"y": 1.1}, margin={"t": 80})
    fig.add_trace(
        go.Scatter(
            x=samples.t, y=samples.fx_rear, mode="lines", name="F_xR", line={"color": PALETTE[0]}
        ),
        row=1,
        col=1,
    )
    fig.add_trace(
        go.Scatter(
            x=samples.t, y=samples.drive_limit, mode="lines", name="F_max(V)", line=LIMIT_LINE
        ),
        row=1,
        col=1,
    )
    v_curve = np.linspace(0.0, vehicle.max_speed_mps, n_curve)
    fig.add_trace(
        go.Scatter(
            x=v_curve,
            y=vehicle.max_drive_force(v_curve),
            mode="lines",
            name="motor curve",
            line=LIMIT_LINE,
            showlegend=False,
        ),
        row=1,
        col=2,
    )
    fig.add_trace(
        go.Scatter(
            x=samples.speed,
            y=samples.fx_rear,
            mode="markers",
            name="operating points",
            marker={"size": 3, "color": samples.t, "colorscale": "Viridis", "showscale": False},
            hovertemplate="V %{x:.2f} m/s, F %{y:.0f} N<extra></extra>",
        ),
        row=1,
        col=2,
    )
    fig.update_xaxes(title_text="time t (s)", row=1, col=1)
    fig.update_xaxes(title_text="speed V (m/s)", row=1, col=2)
    fig.update_yaxes(title_text="force (N)", row=1, col=1)
    return fig


def trajectory_figures(
    trajectory: Trajectory,
    samples: DynamicsSamples,
    vehicle: Vehicle,
    zone_limit_mps: NDArray[np.float64] | None = None,
) -> list[tuple[str, str, go.Figure]]:
    """All figures of one trajectory as (key, heading, figure), in the page's order."""
    speed = speed_figure(samples, vehicle, trajectory.knot_times, zone_limit_mps)
    return [
        ("path", "Path and passing positions", path_figure(trajectory, samples)),
        ("speed", "Speed", speed),
        ("torque", "Wheel torques", torque_figure(samples)),
        ("steering", "Steering angle", steering_figure(samples, vehicle)),
        ("friction", "Friction-circle use per axle", friction_figure(samples)),
        ("slip", "Slip and sideslip angles", slip_figure(samples)),
        ("drive", "Drive force and motor curve", drive_force_figure(samples, vehicle)),
    ]


def trajectory_page(
    trajectory: Trajectory,
    samples: DynamicsSamples,
    vehicle: Vehicle,
    *,
    title: str,
    layout: LayoutLike | None = None,
    footprint_spacing_m: float = 3.0,
    subtitle: str = "",
    plotlyjs_src: str | None = None,
    zone_limit_mps: NDArray[np.float64] | None = None,
) -> str:
    """The route page of ``fleet plan``: the paper's figures for one trajectory, as HTML.

    Parameters
    ----------
    trajectory : Trajectory
        The planned trajectory.
    samples : DynamicsSamples
        Dense samples of every model quantity along it (for example every 5 cm of travel).
    vehicle : Vehicle
        The vehicle (payload included) the samples were computed for.
    title : str
        Page title.
    layout : LayoutLike, optional
        The plant layout; when given, the page opens with the layout map: obstacles, stations,
        the route, its passing positions and the footprint every ``footprint_spacing_m`` of travel.
    footprint_spacing_m : float
        Travel between footprints drawn on the layout map (m).
    subtitle : str
        A line under the title; by default the total time, length and payload.
    plotlyjs_src : str, optional
        Load plotly.js from this URL instead of inlining it (see :func:`render_page`).
    zone_limit_mps : ndarray, shape (n,), optional
        The speed zones' limit at every sample (m/s, ``inf`` outside), for the speed figure.

    Returns
    -------
    str
        A self-contained HTML document (plotly.js inlined once).
    """
    from fleet.dashboard.geometry import footprints_along
    from fleet.figures.layout_map import MapPath, layout_map_figure

    sections: list[PageSection] = []
    if layout is not None:
        path = MapPath(
            name="route",
            xy=np.column_stack([samples.x, samples.y]),
            passing_points=np.asarray(trajectory.points, dtype=float),
            width=2.5,
        )
        fig = layout_map_figure(
            layout,
            paths=[path],
            footprints=footprints_along(samples, vehicle, footprint_spacing_m),
            title="Layout map",
        )
        sections.append(
            PageSection(
                "layout",
                "Layout map",
                fig,
                note=f"Footprints ({vehicle.length_m} m × {vehicle.width_m} m) to scale, about "
                f"every {footprint_spacing_m:g} m of travel.",
            )
        )
    for key, heading, fig in trajectory_figures(trajectory, samples, vehicle, zone_limit_mps):
        sections.append(PageSection(key, heading, fig))
    if not subtitle:
        subtitle = (
            f"total time {trajectory.total_time:.2f} s, length {trajectory.length():.2f} m, "
            f"{trajectory.n_intervals} intervals, vehicle {vehicle.name}, "
            f"payload {vehicle.payload_kg:g} kg"
        )
    return render_page(title, sections, subtitle=subtitle, plotlyjs_src=plotlyjs_src)
