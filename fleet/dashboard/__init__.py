"""Dashboards: HTML pages (loading plotly.js beside them) of a run's or a study's results.

``write_run_dashboard(results_dir)`` (also ``fleet dashboard RESULTS_DIR`` and ``fleet run``) and
``write_study_dashboard(study_dir)``; :mod:`fleet.dashboard.run_data` prepares what the run
figures draw (time per state, queues, traffic, playback poses).
"""

from fleet.dashboard.run_dashboard import read_run_folder, write_route_pages, write_run_dashboard
from fleet.dashboard.run_data import PlaybackSettings
from fleet.dashboard.study_dashboard import study_dashboard_html, write_study_dashboard

__all__ = [
    "PlaybackSettings",
    "read_run_folder",
    "study_dashboard_html",
    "write_route_pages",
    "write_run_dashboard",
    "write_study_dashboard",
]
