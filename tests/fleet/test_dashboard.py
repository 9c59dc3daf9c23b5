"""Run and study dashboards: the series they draw, against hand-worked values."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from dashboard_cases import HORIZON_S, PLAN, TRIP_S, WARMUP_S, station_pose, write_results
from scipy import stats

from fleet.cli import main
from fleet.dashboard import run_data as rd
from fleet.dashboard.run_dashboard import read_run_folder, write_run_dashboard
from fleet.dashboard.study_dashboard import study_dashboard_html
from fleet.errors import InputFileError
from fleet.figures import run as run_figs
from fleet.figures.html import PageSection, render_page
from fleet.figures.study import kpi_ci_figure
from fleet.layout import load_layout
from fleet.study.results import summary_table
from planner.vehicle.parameters import rbk


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_results(tmp_path_factory.mktemp("run"))


def test_time_per_state_is_the_clipped_interval_lengths(folder: Path) -> None:
    run = read_run_folder(folder)
    times = rd.state_times(run.intervals, (WARMUP_S, HORIZON_S)).set_index(["agv", "state"])
    span = HORIZON_S - WARMUP_S
    # AGV1 idle: 40-50 clipped away, then 110-200, 270-330, 350-400 -> 90 + 60 + 50 s
    assert times.loc[("AGV1", "idle"), "time_s"] == pytest.approx(200.0)
    assert times.loc[("AGV1", "travel_empty"), "time_s"] == pytest.approx(10.0 + 20.0)
    assert times.loc[("AGV2", "blocked"), "share"] == pytest.approx(10.0 / span)
    shares = times.groupby(level="agv")["share"].sum()
    assert np.allclose(shares.to_numpy(), 1.0)


def test_queues_wip_and_throughput_follow_the_part_events(folder: Path) -> None:
    run = read_run_folder(folder)
    queues = rd.queue_series(run.events)
    load = queues[queues["station"] == "load"]
    # P1 released at 10 s and picked up at 60 s, P2 released at 120 s and picked up at 170 s
    assert load["length"].tolist() == [1, 0, 1, 0]
    m1_in = queues[queues["station"] == "M1-in"]
    # P1 delivered and started at 110 s; P2 delivered at 230 s, started at 300 s
    assert m1_in["time_s"].tolist() == [110.0, 110.0, 230.0, 300.0]
    assert m1_in["length"].max() == 1 and m1_in["length"].iloc[-1] == 0
    assert "unload" not in set(queues["station"])  # delivered and exited at once
    assert (queues["length"] >= 0).all()
    wip = rd.wip_series(run.events)
    assert wip["wip"].tolist() == [1, 2, 1]
    thr = rd.throughput_series(run.events, 100.0, HORIZON_S)
    assert thr["exits"].tolist() == [0, 0, 1, 0]
    assert thr["parts_per_h"].iloc[2] == pytest.approx(36.0)


def test_route_pairs_put_empty_beside_loaded(folder: Path) -> None:
    pairs = rd.route_pairs(read_run_folder(folder).route_table)
    row = pairs[(pairs["from_station"] == "load") & (pairs["to_station"] == "M1-in")]
    assert sorted(row["payload_kg"]) == [60.0, 120.0]
    assert row["time_empty_s"].isna().all()  # never driven empty
    assert row["energy_loaded_j"].tolist() == [1060.0, 1120.0]
    empty = pairs[(pairs["from_station"] == "park-1") & (pairs["to_station"] == "load")]
    assert empty["time_empty_s"].tolist() == [TRIP_S]
    assert empty["time_loaded_s"].isna().all()


def test_playback_frames_follow_the_thinning_rule() -> None:
    settings = rd.PlaybackSettings()
    times = settings.frame_times(86400.0)
    assert times[0] == 43200.0 and len(times) == 600  # half an hour, a frame every 3 s
    assert np.allclose(np.diff(times), 3.0)
    long = rd.PlaybackSettings(window_s=3600.0, step_s=1.0, max_frames=300).frame_times(86400.0)
    assert len(long) == 300 and long[-1] < 43200.0 + 3600.0
    assert np.allclose(np.diff(long), 12.0)
    short = rd.PlaybackSettings(start_s=0.0).frame_times(100.0)
    assert short[-1] == 99.0 and len(short) == 34


def test_playback_poses_follow_the_trajectory_closed_form(folder: Path) -> None:
    run = read_run_folder(folder)
    stations = {n: station_pose(n) for n in ("park-1", "load", "M1-in", "M1-out", "park-2")}
    times = np.array([20.0, 45.0, 50.0, 65.0, 207.0])
    motion = rd.playback(run.intervals, run.events, run.routes, stations, rbk(), times)
    j1, j2 = motion.agvs.index("AGV1"), motion.agvs.index("AGV2")
    p0, p1 = np.array(stations["park-1"][:2]), np.array(stations["load"][:2])
    for i, t in ((1, 45.0), (2, 50.0)):
        s = (t - 40.0) / TRIP_S
        expected = p0 + (p1 - p0) * (3 * s**2 - 2 * s**3)
        assert (motion.x[i, j1], motion.y[i, j1]) == pytest.approx(tuple(expected), abs=1e-6)
        heading = math.atan2(*(p1 - p0)[::-1])
        assert motion.heading[i, j1] == pytest.approx(heading, abs=1e-6)  # straight: psi = theta
        assert motion.states[i, j1] == "travel_empty"
    assert (motion.x[0, j1], motion.y[0, j1]) == stations["park-1"][:2]
    assert motion.states[3, j1] == "loading" and motion.x[3, j1] == stations["load"][0]
    assert motion.states[4, j2] == "blocked" and motion.y[4, j2] == stations["M1-in"][1]
    assert motion.straight_line_trips == 0
    # footprints to scale: every corner set spans the vehicle's length and width
    corners = motion.footprints[1, j1]
    sides = np.hypot(*np.diff(np.vstack([corners, corners[:1]]), axis=0).T)
    assert sorted(np.round(sides, 9)) == sorted(np.round([2.66, 1.23, 2.66, 1.23], 9))


def test_traffic_grid_holds_every_driving_second(folder: Path) -> None:
    run = read_run_folder(folder)
    layout = load_layout(run.meta["layout"])
    x0, y0, x1, y1 = (float(v) for v in layout.bounds)
    grid = rd.traffic_grid(run.intervals, run.routes, (x0, y0, x1, y1), cell_m=1.0)
    n_trips = sum(1 for plan in PLAN.values() for row in plan if row[0] in rd.TRAVEL_STATES)
    assert grid.seconds.sum() == pytest.approx(n_trips * TRIP_S)
    assert grid.seconds.shape == (round(y1 - y0), round(x1 - x0))


def test_fleet_dashboard_writes_every_figure_of_the_run(folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "d.html"
    assert main(["dashboard", str(folder), "--out", str(out), "--playback-start", "0"]) == 0
    html = out.read_text(encoding="utf-8")
    for key in (
        "timeline",
        "floor",
        "utilisation",
        "throughput",
        "queues",
        "route-times",
    ):
        assert f'id="fig-{key}"' in html
    assert 'id="route-table"' in html
    assert out.stat().st_size < 15e6
    assert "playback of 134 frames from 0:00:00 to 0:06:39" in html  # 400 s every 3 s
    assert (tmp_path / "plotly.min.js").is_file()  # loaded by the page, written beside it


def test_missing_results_are_clear_errors(folder: Path, tmp_path: Path) -> None:
    broken = write_results(tmp_path / "broken", with_meta=False)
    with pytest.raises(InputFileError, match="layout"):
        write_run_dashboard(broken)
    (broken / "events.parquet").unlink()
    with pytest.raises(InputFileError, match=r"events\.parquet.*missing"):
        read_run_folder(broken)
    assert main(["dashboard", str(tmp_path / "nowhere")]) == 2


def _study_runs() -> pd.DataFrame:
    rng = np.random.default_rng(7)
    rows = []
    for config, n in enumerate((2, 3, 4)):
        for rep in range(5):
            rows.append(
                {
                    "configuration": config,
                    "label": f"fleet.agvs.rbk={n}",
                    "replication": rep,
                    "seed": rep,
                    "fleet.agvs.rbk": n,
                    "throughput_per_h": 20.0 * n + rng.normal(0.0, 2.0),
                    "wait_mean_s": 100.0 / n + rng.normal(0.0, 3.0),
                }
            )
    return pd.DataFrame(rows)


def test_study_figures_show_the_student_t_interval_of_the_replications() -> None:
    runs = _study_runs()
    summary = summary_table(runs, ["fleet.agvs.rbk"])
    fig = kpi_ci_figure(summary, "throughput_per_h", runs=runs)
    means = next(tr for tr in fig.data if tr.name == "mean, 95% CI")
    for index, (_, group) in enumerate(runs.groupby("configuration")):
        values = group["throughput_per_h"].to_numpy(float)
        half = stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values))
        assert means.y[index] == pytest.approx(values.mean())
        assert means.error_y.array[index] == pytest.approx(half)
        assert means.error_y.arrayminus[index] == pytest.approx(half)
    reps = next(tr for tr in fig.data if tr.name == "replications")
    assert len(reps.y) == len(runs)


def test_study_dashboard_has_curves_with_the_analytic_estimate() -> None:
    runs = _study_runs()
    summary = summary_table(runs, ["fleet.agvs.rbk"])
    analytic = pd.DataFrame(
        {
            "configuration": [0, 1, 2],
            "vehicles_min": 2.5,
            "vehicles_random": 2.8,
            "throughput_analytic_per_h": [45.0, 60.0, 60.0],
            "wait_analytic_s": [math.inf, 40.0, 20.0],
        }
    )
    html = study_dashboard_html(summary, runs, analytic, title="s")
    for key in ("kpi-throughput-per-h", "curve-throughput-per-h", "curve-wait-mean-s"):
        assert f'id="fig-{key}"' in html
    assert "analytic estimate" in html


def test_polyline_poses_walk_the_path_by_length() -> None:
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    x, y, heading = rd.polyline_poses(path, np.array([0.0, 0.25, 0.75, 1.0]))
    assert x.tolist() == [0.0, 5.0, 10.0, 10.0]
    assert y.tolist() == [0.0, 0.0, 5.0, 10.0]
    assert heading.tolist() == pytest.approx([0.0, 0.0, math.pi / 2, math.pi / 2])


def test_constant_speed_trips_follow_the_shortest_free_path(tmp_path: Path) -> None:
    import json

    folder = write_results(tmp_path / "cs")
    doc = json.loads((folder / "routes.json").read_text())
    for route in doc["routes"]:
        route["trajectory"] = None
    (folder / "routes.json").write_text(json.dumps(doc))
    run = read_run_folder(folder)
    assert run.routes == {}
    layout = load_layout(run.meta["layout"])
    stations = {n: station_pose(n) for n in layout.stations}
    key = rd.route_key("park-1", "load", 0.0)
    paths = rd.shortest_paths([key], layout.world(), rbk(), stations)
    path = paths[key]
    assert np.allclose(path[0], stations["park-1"][:2]) and np.allclose(
        path[-1], stations["load"][:2]
    )
    motion = rd.playback(run.intervals, run.events, {}, stations, rbk(), np.array([50.0]), paths)
    j = motion.agvs.index("AGV1")
    px, py, _ = rd.polyline_poses(path, np.array([0.5]))  # 50 s is half-way through 40-60 s
    assert (motion.x[0, j], motion.y[0, j]) == pytest.approx((px[0], py[0]))


def test_timeline_buckets_hold_every_interval_second(folder: Path) -> None:
    """Hand-computed: AGV2 is blocked 205-215 s; with 60-s buckets and the warm-up (50 s) as an
    edge, that is 10 s in the bucket [180, 240)."""
    from fleet.dashboard.timeline import bucket_edges, state_buckets, timeline_data

    run = read_run_folder(folder)
    edges = bucket_edges(HORIZON_S, cuts=(WARMUP_S, HORIZON_S))
    assert edges.tolist() == [0, 50, 60, 120, 180, 240, 300, 360, HORIZON_S]
    buckets = state_buckets(run.intervals, edges)
    blocked = buckets[(buckets["agv"] == "AGV2") & (buckets["state"] == "blocked")]
    assert blocked[["start_s", "end_s", "seconds"]].values.tolist() == [[180.0, 240.0, 10.0]]
    # every AGV's buckets fill the run: bucket widths x AGVs
    per_bucket = buckets.groupby(["agv", "bucket"])["seconds"].sum()
    widths = np.diff(edges)
    for (agv, bucket), seconds in per_bucket.items():
        assert seconds == pytest.approx(widths[bucket]), (agv, bucket)
    # the KPI window's buckets add up to the time per state
    inside = buckets[buckets["start_s"] >= WARMUP_S].groupby(["agv", "state"])["seconds"].sum()
    times = rd.state_times(run.intervals, (WARMUP_S, HORIZON_S)).set_index(["agv", "state"])
    assert inside.to_dict() == pytest.approx(times["time_s"][times["time_s"] > 0].to_dict())
    data = timeline_data(run.intervals, ("idle", "travel_empty", "blocked"), cuts=(WARMUP_S,))
    assert data.exact["state"].count(-1) == sum(
        1 for s in run.intervals["state"] if s not in ("idle", "travel_empty", "blocked")
    )


def test_queue_buckets_are_time_means_of_the_queue(folder: Path) -> None:
    """Hand-computed from PART_EVENTS: M1-in holds P2 from 230 s to 300 s."""
    run = read_run_folder(folder)
    edges = np.array([0.0, 200.0, 260.0, 320.0, HORIZON_S])
    table = rd.queue_buckets(rd.queue_series(run.events), edges)
    m1 = table[table["station"] == "M1-in"]["mean_length"].tolist()
    assert m1 == pytest.approx([0.0, 30.0 / 60.0, 40.0 / 60.0, 0.0])


def test_the_floor_pages_frames_are_those_plotly_writes_for_its_graph_objects(
    folder: Path,
) -> None:
    """The run dashboard writes the playback's frames as plain dictionaries; plotly's own
    serialisation of the same frames as graph objects (``floor_figure``) is the reference."""
    run = read_run_folder(folder)
    stations = {n: station_pose(n) for n in ("park-1", "load", "M1-in", "M1-out", "park-2")}
    times = np.array([20.0, 45.0, 50.0, 65.0, 207.0])
    motion = rd.playback(run.intervals, run.events, run.routes, stations, rbk(), times)
    layout = load_layout(Path(__file__).resolve().parents[2] / "layouts" / "fmc-cell.yaml")
    fig, frames = run_figs.floor_figure_and_frames(layout, playback=motion)
    assert not fig.frames and len(frames) == len(times)
    reference = run_figs.floor_figure(layout, playback=motion)

    def page_frames(section: PageSection) -> list[object]:
        page = render_page("floor", [section])
        key = "Plotly.addFrames('fig-floor', "
        start = page.index(key) + len(key)
        value, _ = json.JSONDecoder().raw_decode(page[start:])
        return list(value)

    ours = page_frames(PageSection("floor", "The floor", fig, frames=frames))
    plotly_s = page_frames(PageSection("floor", "The floor", reference))
    assert ours == plotly_s
    assert ours[1]["data"][1]["x"]["dtype"] == "f8"  # typed arrays, as plotly writes them


def test_run_dashboard_of_a_run_without_its_layouts_zones_draws_none(tmp_path: Path) -> None:
    # run.json's speed_zones: false (a scenario that left the layout's zones out): the
    # dashboard, which reads the layout from its file, leaves them out too
    shown = {}
    for zones in (True, False):
        folder = write_results(tmp_path / f"zones-{zones}")
        meta = json.loads((folder / "run.json").read_text(encoding="utf-8"))
        (folder / "run.json").write_text(json.dumps({**meta, "speed_zones": zones}))
        page = write_run_dashboard(folder).read_text(encoding="utf-8")
        shown[zones] = "M1-in-dock: 1 m\\u002fs" in page  # (plotly escapes the slash)
    assert shown == {True: True, False: False}
