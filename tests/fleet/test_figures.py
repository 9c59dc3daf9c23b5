"""Figures of one trajectory, the layout map and the HTML page writer."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import plotly.graph_objects as go
import pytest
from plotly.offline import get_plotlyjs

from fleet.dashboard.geometry import footprint_polygons, footprints_along
from fleet.figures.html import PageSection, render_page
from fleet.figures.layout_map import MapPath, layout_map_figure
from fleet.figures.trajectory import trajectory_figures, trajectory_page
from fleet.layout import Station
from planner.geometry.world import CircleObstacle, PolygonObstacle
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import evaluate_dynamics
from planner.vehicle.parameters import rbk


@dataclass(frozen=True)
class _Layout:
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 40.0, 20.0)
    obstacles: tuple[object, ...] = (
        PolygonObstacle("press", ((10.0, 12.0), (14.0, 12.0), (14.0, 16.0), (10.0, 16.0))),
        CircleObstacle("pillar", (25.0, 15.0), 0.4),
    )
    stations: dict[str, Station] = field(
        default_factory=lambda: {
            "A": Station("A", (2.0, 2.0, 0.0), "parking"),
            "B": Station("B", (30.0, 5.0, math.pi / 2), "machine-input"),
        }
    )


def _straight(length_m: float = 20.0, time_s: float = 10.0) -> Trajectory:
    return Trajectory.from_points([[0.0, 0.0], [length_m, 0.0]], [time_s])


def _shoelace(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_page_inlines_plotlyjs_once_and_gives_each_figure_its_div() -> None:
    sections = [PageSection("a", "A", go.Figure(go.Scatter(y=[1, 2]))), PageSection("b", "B")]
    page = render_page("T <1>", sections)
    assert page.count(get_plotlyjs()[:400]) == 1
    assert 'id="fig-a"' in page and 'id="fig-b"' not in page
    assert "T &lt;1&gt;" in page
    with pytest.raises(ValueError, match="unique"):
        render_page("T", [PageSection("a", "A"), PageSection("a", "B")])


def test_speed_figure_of_a_straight_cubic_peaks_at_one_and_a_half_mean_speed() -> None:
    vehicle = rbk()
    traj = _straight(20.0, 10.0)
    samples = evaluate_dynamics(traj, vehicle, traj.dense_times(0.01))
    figs = {key: fig for key, _, fig in trajectory_figures(traj, samples, vehicle)}
    speed = np.asarray(figs["speed"].data[0].y, dtype=float)
    # rest-to-rest cubic over one interval: V(t) = 6 L t (T - t) / T^3, peak 1.5 L / T
    assert np.nanmax(speed) == pytest.approx(1.5 * 20.0 / 10.0, rel=1e-4)
    limit = figs["speed"].data[1]
    assert list(limit.y) == [vehicle.max_speed_mps, vehicle.max_speed_mps]


def test_steering_and_slip_are_hidden_below_creep_speed_and_limits_are_the_vehicles() -> None:
    vehicle = rbk().with_payload(200.0)
    traj = Trajectory.from_points([[0.0, 0.0], [10.0, 5.0], [20.0, 0.0]], [6.0, 6.0])
    samples = evaluate_dynamics(traj, vehicle, traj.dense_times(0.02))
    figs = {key: fig for key, _, fig in trajectory_figures(traj, samples, vehicle)}
    delta = np.asarray(figs["steering"].data[0].y, dtype=float)
    slow = samples.speed < 0.2
    assert slow.any() and np.isnan(delta[slow]).all()
    assert np.isfinite(delta[~slow]).all()
    limits = sorted(float(tr.y[0]) for tr in figs["steering"].data[1:])
    assert limits == [-vehicle.max_steering_angle_rad, vehicle.max_steering_angle_rad]
    for trace in figs["slip"].data:
        assert np.isnan(np.asarray(trace.y, dtype=float)[slow]).all()


def test_drive_figure_draws_the_motor_curve_of_the_vehicle() -> None:
    vehicle = rbk()
    traj = _straight()
    samples = evaluate_dynamics(traj, vehicle, traj.dense_times(0.05))
    figs = {key: fig for key, _, fig in trajectory_figures(traj, samples, vehicle)}
    curve = next(tr for tr in figs["drive"].data if tr.name == "motor curve")
    v, f = np.asarray(curve.x, dtype=float), np.asarray(curve.y, dtype=float)
    low = v <= vehicle.drive_power_w / vehicle.max_drive_force_n
    assert np.allclose(f[low], 1361.0)
    assert f[-1] == pytest.approx(3300.0 / 8.89)


def test_footprints_are_the_vehicle_rectangle_placed_by_the_rear_overhang() -> None:
    vehicle = rbk()
    corners = footprint_polygons(vehicle, [0.0, 5.0], [0.0, 1.0], [0.0, math.pi / 2])
    assert corners.shape == (2, 4, 2)
    for poly in corners:
        assert _shoelace(poly) == pytest.approx(vehicle.length_m * vehicle.width_m)
    xs = corners[0, :, 0]
    assert xs.min() == pytest.approx(-vehicle.cg_to_rear_end_m)
    assert xs.max() == pytest.approx(vehicle.length_m - vehicle.cg_to_rear_end_m)
    # turned by +90 degrees: the body now extends along +y from y = 1 - rear overhang
    assert corners[1, :, 1].min() == pytest.approx(1.0 - vehicle.cg_to_rear_end_m)


def test_footprints_along_a_straight_line_are_spaced_by_travel() -> None:
    vehicle = rbk()
    traj = _straight(20.0, 10.0)
    samples = evaluate_dynamics(traj, vehicle, traj.dense_times(0.01))
    polys = footprints_along(samples, vehicle, spacing_m=4.0)
    rear_x = polys[:, 0, 0] + vehicle.cg_to_rear_end_m  # rear-right corner back to the CG
    assert len(polys) == 6  # 0, 4, 8, 12, 16 m and the goal at 20 m
    assert np.allclose(np.diff(rear_x)[:-1], 4.0, atol=0.02)
    assert rear_x[-1] == pytest.approx(20.0)


def test_layout_map_draws_circles_exactly_and_station_arrows_along_the_heading() -> None:
    layout = _Layout()
    fig = layout_map_figure(layout, paths=[MapPath("r", np.array([[2.0, 2.0], [30.0, 5.0]]))])
    obstacles = next(tr for tr in fig.data if tr.name == "obstacles")
    xs = np.array([np.nan if v is None else v for v in obstacles.x], dtype=float)
    ys = np.array([np.nan if v is None else v for v in obstacles.y], dtype=float)
    names = np.array(obstacles.text, dtype=object)
    pillar = names == "pillar"
    assert np.allclose(np.hypot(xs[pillar] - 25.0, ys[pillar] - 15.0), 0.4)
    assert fig.layout.yaxis.scaleanchor == "x"
    tips = [tr for tr in fig.data if tr.marker is not None and tr.marker.symbol == "triangle-up"]
    tip_points = {
        (round(x, 6), round(y, 6)) for tr in tips for x, y in zip(tr.x, tr.y, strict=True)
    }
    assert (round(2.0 + 1.2, 6), 2.0) in tip_points
    assert (30.0, round(5.0 + 1.2, 6)) in tip_points


def test_route_page_has_the_layout_map_and_every_figure() -> None:
    vehicle = rbk().with_payload(100.0)
    traj = Trajectory.from_points([[2.0, 2.0], [15.0, 8.0], [30.0, 5.0]], [6.0, 6.0])
    samples = evaluate_dynamics(traj, vehicle, traj.dense_times(0.05))
    page = trajectory_page(traj, samples, vehicle, title="route", layout=_Layout())
    for key in ("layout", "path", "speed", "torque", "steering", "friction", "slip", "drive"):
        assert f'id="fig-{key}"' in page
    assert "payload 100 kg" in page


def test_public_api_of_figures_and_dashboards() -> None:
    import fleet.dashboard
    import fleet.figures

    assert fleet.figures.__all__ == sorted(fleet.figures.__all__)
    assert {"trajectory_page", "layout_map_figure", "timeline_figure", "floor_figure"} <= set(
        fleet.figures.__all__
    )
    assert fleet.dashboard.__all__ == [
        "PlaybackSettings",
        "read_run_folder",
        "study_dashboard_html",
        "write_route_pages",
        "write_run_dashboard",
        "write_study_dashboard",
    ]
    for module in (fleet.figures, fleet.dashboard):
        for name in module.__all__:
            assert callable(getattr(module, name))
