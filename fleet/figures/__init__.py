"""Plotly figures of finished results (trajectories, layouts, runs, studies), and HTML pages.

Figure functions take finished results and return ``plotly.graph_objects.Figure``; they never
simulate, plan or aggregate (that is :mod:`fleet.dashboard`'s data preparation).
"""

from fleet.figures.html import PageSection, html_table, render_page, write_page, write_plotlyjs
from fleet.figures.layout_map import MapPath, add_floor, add_paths, layout_map_figure
from fleet.figures.run import (
    floor_figure,
    queue_heatmap_figure,
    route_table_html,
    route_times_figure,
    throughput_wip_figure,
    utilisation_figure,
)
from fleet.figures.study import (
    comparison_figure,
    fleet_size_figure,
    kpi_ci_figure,
    traffic_factor_figure,
)
from fleet.figures.timeline import timeline_figure
from fleet.figures.trajectory import trajectory_figures, trajectory_page

__all__ = [
    "MapPath",
    "PageSection",
    "add_floor",
    "add_paths",
    "comparison_figure",
    "fleet_size_figure",
    "floor_figure",
    "html_table",
    "kpi_ci_figure",
    "layout_map_figure",
    "queue_heatmap_figure",
    "render_page",
    "route_table_html",
    "route_times_figure",
    "throughput_wip_figure",
    "timeline_figure",
    "traffic_factor_figure",
    "trajectory_figures",
    "trajectory_page",
    "utilisation_figure",
    "write_page",
    "write_plotlyjs",
]
