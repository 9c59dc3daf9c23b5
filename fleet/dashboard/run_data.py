"""Everything the run dashboard shows, computed from a results folder (no plotting here).

A results folder (the "Simulation results" contract) holds ``events.parquet``,
``agv_intervals.parquet``, ``kpis.csv``, ``route_table.csv`` and ``routes.json``. The functions here
turn those tables into the series the figures draw: time per state per AGV, throughput and work in
progress, queue lengths per station, the route table by station pair, the traffic density on the
floor and the AGV poses of the playback.

Positions come from the planned trajectories: during a trip (``travel_empty``, ``travel_loaded``,
``parking``) an AGV follows the trajectory of its route (from, to, payload), its local time scaled
by the trip's recorded duration over the trajectory's total time (1 unless traffic stretched the
trip); trips without a trajectory (the constant-speed travel model) follow the shortest
collision-free path of the disc of the vehicle's half width (the model's distance, from
:func:`shortest_paths`) at uniform progress, heading along the path. In every other state an AGV
stands at the station where the state began, with that station's heading.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fleet.dashboard.geometry import footprint_polygons
from planner.vehicle.dynamics import evaluate_dynamics

if TYPE_CHECKING:
    from planner.timing.trajectory import Trajectory
    from planner.vehicle.parameters import Vehicle

TRAVEL_STATES = ("travel_empty", "travel_loaded", "parking")
"""AGV states in which the AGV drives a planned route."""

# Part events that add a part to the station's queue, and those that take one away.
QUEUE_IN = ("release", "deliver", "output")
QUEUE_OUT = ("pickup", "start", "exit")

RouteKey = tuple[str, str, float]


def route_key(from_station: str, to_station: str, payload_kg: float) -> RouteKey:
    """The key of a route: stations and payload rounded to the gram (kg)."""
    return (str(from_station), str(to_station), round(float(payload_kg), 3))


@dataclass(frozen=True)
class PlannedRoute:
    """A route of the results folder: its trajectory and the vehicle (with payload) it is for."""

    key: RouteKey
    trajectory: Trajectory
    vehicle: Vehicle | None


def polyline_poses(
    points: NDArray[np.float64], fraction: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Positions and headings at fractions (n,) of the length of a polyline (k, 2) (m, rad)."""
    pts = np.asarray(points, dtype=float)
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    s = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0) * cum[-1]
    j = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    local = np.where(lengths[j] > 0, (s - cum[j]) / np.where(lengths[j] > 0, lengths[j], 1.0), 0.0)
    x = pts[j, 0] + local * seg[j, 0]
    y = pts[j, 1] + local * seg[j, 1]
    return x, y, np.arctan2(seg[j, 1], seg[j, 0])


def shortest_paths(
    keys: list[RouteKey],
    world: Any,
    vehicle: Vehicle,
    station_poses: Mapping[str, tuple[float, float, float]],
) -> dict[RouteKey, NDArray[np.float64]]:
    """The shortest collision-free CG path (k, 2) (m) of each route, for the disc of the half width.

    The path the constant-speed travel model measures (``planner.search.lower_bound``); routes whose
    path cannot be found are left out.
    """
    from planner.errors import PlannerError
    from planner.search.lower_bound import lower_bound_roadmap

    if not keys:
        return {}
    roadmap = lower_bound_roadmap(world, vehicle)
    out: dict[RouteKey, NDArray[np.float64]] = {}
    for key in keys:
        a, b = station_poses.get(key[0]), station_poses.get(key[1])
        if a is None or b is None:
            continue
        try:
            out[key] = np.asarray(roadmap.shortest_path(a[:2], b[:2]).points, dtype=float)
        except PlannerError:
            continue
    return out


# --- time per state, throughput, WIP, queues --------------------------------------------------
def state_times(intervals: pd.DataFrame, window: tuple[float, float] | None = None) -> pd.DataFrame:
    """Time each AGV spent in each state within ``window`` (s), and its share of the window.

    Parameters
    ----------
    intervals : DataFrame
        ``agv_intervals`` (columns ``agv, state, start_s, end_s``).
    window : (start_s, end_s), optional
        Observation window (s); by default from the first interval start to the last end.

    Returns
    -------
    DataFrame
        Columns ``agv, state, time_s, share`` (share of the window, 0..1), one row per pair that
        occurs.
    """
    if window is None:
        window = (float(intervals["start_s"].min()), float(intervals["end_s"].max()))
    lo, hi = window
    start = intervals["start_s"].clip(lower=lo, upper=hi)
    end = intervals["end_s"].clip(lower=lo, upper=hi)
    frame = pd.DataFrame(
        {"agv": intervals["agv"], "state": intervals["state"], "time_s": end - start}
    )
    out = frame.groupby(["agv", "state"], sort=True)["time_s"].sum().reset_index()
    out["share"] = out["time_s"] / (hi - lo) if hi > lo else np.nan
    return out


MACHINE_STATES = ("processing", "blocked", "down", "idle")
"""A machine's states in the run dashboard, from its ``machine_*`` KPIs (idle: the rest)."""


def machine_state_shares(kpis: pd.DataFrame) -> pd.DataFrame:
    """``machine, state, share`` per machine from ``kpis.csv`` (:data:`MACHINE_STATES`).

    Processing, blocked and down are the ``machine_utilisation``, ``machine_blocked`` and
    ``machine_down`` KPIs (down is 0 in results written before breakdowns existed); idle (no part
    to work on) is what remains of the window.
    """
    import pandas as pd

    value = dict(zip(kpis["kpi"], kpis["value"], strict=True))
    machines = sorted(
        str(k).split(".", 1)[1] for k in value if str(k).startswith("machine_utilisation.")
    )
    rows: list[dict[str, object]] = []
    for m in machines:
        shares = {
            "processing": float(value[f"machine_utilisation.{m}"]),
            "blocked": float(value.get(f"machine_blocked.{m}", 0.0)),
            "down": float(value.get(f"machine_down.{m}", 0.0)),
        }
        shares["idle"] = max(0.0, 1.0 - sum(shares.values()))
        rows.extend({"machine": m, "state": s, "share": shares[s]} for s in MACHINE_STATES)
    return pd.DataFrame(rows, columns=["machine", "state", "share"])


def part_events(events: pd.DataFrame, event: str) -> pd.DataFrame:
    """The part rows of one event kind (``release``, ``exit``, ...), sorted by time."""
    rows = events[(events["kind"] == "part") & (events["event"] == event)]
    return rows.sort_values("time_s", kind="stable")


def throughput_series(events: pd.DataFrame, bin_s: float, end_s: float) -> pd.DataFrame:
    """Parts leaving the cell per time bin.

    Parameters
    ----------
    events : DataFrame
        The events table.
    bin_s : float
        Bin width (s).
    end_s : float
        End of the run (s); bins cover [0, end_s).

    Returns
    -------
    DataFrame
        Columns ``start_s, end_s, exits`` (count) and ``parts_per_h`` (rate in the bin).
    """
    n_bins = max(1, math.ceil(end_s / bin_s))
    edges = np.arange(n_bins + 1) * bin_s
    counts, _ = np.histogram(part_events(events, "exit")["time_s"].to_numpy(float), bins=edges)
    widths = np.minimum(edges[1:], end_s) - edges[:-1]
    return pd.DataFrame(
        {
            "start_s": edges[:-1],
            "end_s": edges[1:],
            "exits": counts,
            "parts_per_h": counts / np.maximum(widths, 1e-9) * 3600.0,
        }
    )


def wip_series(events: pd.DataFrame) -> pd.DataFrame:
    """Work in progress (parts released and not yet gone) after every release and exit.

    Returns
    -------
    DataFrame
        Columns ``time_s, wip`` (a step function: the value holds until the next row).
    """
    rel = part_events(events, "release")["time_s"].to_numpy(float)
    ext = part_events(events, "exit")["time_s"].to_numpy(float)
    times = np.concatenate([rel, ext])
    steps = np.concatenate([np.ones(len(rel)), -np.ones(len(ext))])
    # at equal times, count exits first so WIP never overshoots
    order = np.lexsort((steps, times))
    return pd.DataFrame({"time_s": times[order], "wip": np.cumsum(steps[order]).astype(int)})


def queue_series(events: pd.DataFrame) -> pd.DataFrame:
    """Parts waiting at each station over time (input buffers, output buffers, sources).

    A part joins a station's queue when it is released there, delivered there, or put in the
    machine's output buffer there; it leaves when an AGV picks it up, the machine starts it, or it
    exits the cell. Only stations where a part ever waits for a positive time appear.

    Returns
    -------
    DataFrame
        Columns ``station, time_s, length`` (a step function per station).
    """
    parts = events[(events["kind"] == "part") & events["event"].isin(QUEUE_IN + QUEUE_OUT)]
    parts = parts.sort_values("time_s", kind="stable")  # the log is in time order already
    step = np.where(parts["event"].isin(QUEUE_IN), 1, -1)
    frame = pd.DataFrame(
        {"station": parts["station"].to_numpy(), "time_s": parts["time_s"].to_numpy(float)}
    )
    frame["step"] = step
    # equal times keep the log's (causal) order: a part delivered and started at once never
    # leaves before it came
    frame = frame.sort_values(["station", "time_s"], kind="stable")
    frame["length"] = frame.groupby("station")["step"].cumsum().astype(int)
    held = frame.groupby("station")["time_s"].shift(-1).fillna(np.inf) - frame["time_s"]
    waiting = ((frame["length"] > 0) & (held > 0)).groupby(frame["station"]).transform("any")
    return frame.loc[waiting, ["station", "time_s", "length"]].reset_index(drop=True)


def queue_buckets(queues: pd.DataFrame, edges: NDArray[np.float64]) -> pd.DataFrame:
    """Time-mean queue length of each station in each time bucket.

    Parameters
    ----------
    queues : DataFrame
        ``station, time_s, length`` step functions (:func:`queue_series`; 0 before the first row).
    edges : ndarray, shape (b + 1,)
        Bucket edges (s), increasing.

    Returns
    -------
    DataFrame
        ``station, start_s, end_s, mean_length``, a row per station and bucket.
    """
    rows = []
    for station, group in queues.groupby("station", sort=True):
        t = group["time_s"].to_numpy(float)
        n = group["length"].to_numpy(float)
        # integral of the step function from t[0] to each t[k], then to each edge
        cum = np.concatenate([[0.0], np.cumsum(n[:-1] * np.diff(t))])
        k = np.searchsorted(t, edges, side="right") - 1
        inside = k >= 0
        kk = np.clip(k, 0, len(t) - 1)
        integral = np.where(inside, cum[kk] + n[kk] * (edges - t[kk]), 0.0)
        width = np.diff(edges)
        rows.append(
            pd.DataFrame(
                {
                    "station": station,
                    "start_s": edges[:-1],
                    "end_s": edges[1:],
                    "mean_length": np.diff(integral) / np.where(width > 0, width, 1.0),
                }
            )
        )
    if not rows:
        return pd.DataFrame(columns=["station", "start_s", "end_s", "mean_length"])
    return pd.concat(rows, ignore_index=True)


def route_pairs(route_table: pd.DataFrame) -> pd.DataFrame:
    """The route table by station pair: empty beside loaded, planned beside constant-speed.

    Parameters
    ----------
    route_table : DataFrame
        Columns ``from_station, to_station, payload_kg, time_s, distance_m, energy_j,
        constant_speed_time_s, status``.

    Returns
    -------
    DataFrame
        One row per (pair, loaded payload): ``from_station, to_station, distance_m, time_empty_s,
        energy_empty_j, const_empty_s, payload_kg, time_loaded_s, energy_loaded_j,
        const_loaded_s``; pairs never driven loaded have NaN in the loaded columns and payload 0.
    """
    table = route_table.copy()
    empty = table[table["payload_kg"] == 0.0]
    loaded = table[table["payload_kg"] > 0.0]
    cols = ["from_station", "to_station"]
    left = empty[[*cols, "distance_m", "time_s", "energy_j", "constant_speed_time_s"]].rename(
        columns={
            "time_s": "time_empty_s",
            "energy_j": "energy_empty_j",
            "constant_speed_time_s": "const_empty_s",
        }
    )
    right = loaded[[*cols, "payload_kg", "time_s", "energy_j", "constant_speed_time_s"]].rename(
        columns={
            "time_s": "time_loaded_s",
            "energy_j": "energy_loaded_j",
            "constant_speed_time_s": "const_loaded_s",
        }
    )
    pairs = left.merge(right, on=cols, how="outer")
    if pairs["distance_m"].isna().any():
        dist = loaded.groupby(cols)["distance_m"].first()
        missing = pairs["distance_m"].isna()
        pairs.loc[missing, "distance_m"] = [
            dist.get((a, b), np.nan)
            for a, b in zip(
                pairs.loc[missing, "from_station"], pairs.loc[missing, "to_station"], strict=True
            )
        ]
    pairs["payload_kg"] = pairs["payload_kg"].fillna(0.0)
    order = [
        *cols,
        "distance_m",
        "time_empty_s",
        "energy_empty_j",
        "const_empty_s",
        "payload_kg",
        "time_loaded_s",
        "energy_loaded_j",
        "const_loaded_s",
    ]
    return pairs[order].sort_values([*cols, "payload_kg"], kind="stable").reset_index(drop=True)


# --- positions on the floor ---------------------------------------------------------------------
def interval_stations(intervals: pd.DataFrame, events: pd.DataFrame) -> pd.Series:
    """The station where each interval began (from the AGV's state event at its start)."""
    agv_rows = events[events["kind"] == "agv"][["agv", "state", "time_s", "station"]]
    agv_rows = agv_rows.drop_duplicates(["agv", "state", "time_s"], keep="last")
    merged = intervals[["agv", "state", "start_s"]].merge(
        agv_rows,
        left_on=["agv", "state", "start_s"],
        right_on=["agv", "state", "time_s"],
        how="left",
    )
    return pd.Series(merged["station"].to_numpy(), index=intervals.index, name="station")


def trips(intervals: pd.DataFrame) -> pd.DataFrame:
    """The travel intervals with their route key (column ``key``)."""
    travel = intervals[intervals["state"].isin(TRAVEL_STATES)].copy()
    travel["key"] = [
        route_key(a, b, p)
        for a, b, p in zip(
            travel["from_station"], travel["to_station"], travel["payload_kg"], strict=True
        )
    ]
    return travel


def driven_routes(intervals: pd.DataFrame) -> pd.DataFrame:
    """How often each route was driven (``key, from_station, to_station, payload_kg, count``)."""
    travel = trips(intervals)
    counts = travel.groupby("key", sort=True).size()
    return pd.DataFrame(
        {
            "key": list(counts.index),
            "from_station": [k[0] for k in counts.index],
            "to_station": [k[1] for k in counts.index],
            "payload_kg": [k[2] for k in counts.index],
            "count": counts.to_numpy(),
        }
    )


@dataclass(frozen=True)
class TrafficGrid:
    """Time spent by AGV centres of gravity per floor cell over the run.

    Attributes
    ----------
    x_centers, y_centers : ndarray, shapes (nx,), (ny,)
        Cell centres (m).
    seconds : ndarray, shape (ny, nx)
        AGV-seconds spent with the CG in the cell (s).
    cell_m : float
        Cell size (m).
    """

    x_centers: NDArray[np.float64]
    y_centers: NDArray[np.float64]
    seconds: NDArray[np.float64]
    cell_m: float


def traffic_grid(
    intervals: pd.DataFrame,
    routes: Mapping[RouteKey, PlannedRoute],
    bounds: tuple[float, float, float, float],
    *,
    cell_m: float = 1.0,
    dt_s: float = 0.25,
    paths: Mapping[RouteKey, NDArray[np.float64]] | None = None,
) -> TrafficGrid:
    """Traffic density: AGV-seconds of driving per floor cell, from the planned trajectories.

    Each driven route is sampled every ``dt_s`` of its own time and counted once per trip, with
    the trip's recorded duration; standing AGVs are not counted. A route without a trajectory
    is sampled along its path in ``paths`` (uniform progress), or else left out.
    """
    x0, y0, x1, y1 = bounds
    x_edges = np.arange(x0, x1 + cell_m * 0.999, cell_m)
    y_edges = np.arange(y0, y1 + cell_m * 0.999, cell_m)
    total = np.zeros((len(y_edges) - 1, len(x_edges) - 1))
    travel = trips(intervals)
    travel = travel.assign(duration=travel["end_s"] - travel["start_s"])
    for key, seconds in travel.groupby("key")["duration"].sum().items():
        route = routes.get(key)  # type: ignore[call-overload]
        path = (paths or {}).get(key)  # type: ignore[call-overload]
        if route is not None:
            traj = route.trajectory
            n = max(2, math.ceil(traj.total_time / dt_s))
            xy = traj.evaluate((np.arange(n) + 0.5) * (traj.total_time / n))
        elif path is not None:
            trip_s = float(seconds) / max(1, int((travel["key"] == key).sum()))
            n = max(2, math.ceil(trip_s / dt_s))
            px, py, _ = polyline_poses(path, (np.arange(n) + 0.5) / n)
            xy = np.column_stack([px, py])
        else:
            continue
        hist, _, _ = np.histogram2d(xy[:, 1], xy[:, 0], bins=[y_edges, x_edges])
        total += hist * (float(seconds) / n)
    return TrafficGrid(
        x_centers=0.5 * (x_edges[1:] + x_edges[:-1]),
        y_centers=0.5 * (y_edges[1:] + y_edges[:-1]),
        seconds=total,
        cell_m=cell_m,
    )


@dataclass(frozen=True)
class PlaybackSettings:
    """How the floor playback is thinned.

    The rule: the playback covers ``window_s`` of simulated time starting at ``start_s`` (by
    default the middle of the run, rounded down to a whole minute, so that it shows the cell in
    steady state; the window ends at the end of the run at the latest), with one frame every
    ``step_s`` (frames at start + k·step, k = 0, 1, …, the window's end excluded); if that would
    exceed ``max_frames`` frames the step grows to ``window_s / max_frames``. The defaults
    (1800 s, 3 s, 600 frames) give 600 frames over half an hour, each holding every AGV's pose,
    footprint and state, whatever the run's length.
    """

    window_s: float = 1800.0
    step_s: float = 3.0
    max_frames: int = 600
    start_s: float | None = None

    def __post_init__(self) -> None:
        if not (self.window_s > 0 and self.step_s > 0 and self.max_frames >= 2):
            raise ValueError("window_s, step_s must be positive and max_frames at least 2")

    def frame_times(self, run_end_s: float) -> NDArray[np.float64]:
        """The frame times (s) for a run ending at ``run_end_s`` (s)."""
        start = self.start_s
        if start is None:
            start = math.floor(run_end_s / 2.0 / 60.0) * 60.0
        start = min(max(0.0, start), run_end_s)
        span = min(self.window_s, run_end_s - start)
        step = self.step_s
        n = max(1, math.ceil(span / step - 1e-9))  # k * step < span
        if n > self.max_frames:
            n, step = self.max_frames, span / self.max_frames
        return np.asarray(start + step * np.arange(n), dtype=np.float64)


@dataclass(frozen=True)
class Playback:
    """AGV poses at the frame times.

    Attributes
    ----------
    times : ndarray, shape (f,)
        Frame times (s).
    agvs : tuple of str
        AGV names (columns of the arrays).
    x, y, heading : ndarray, shape (f, a)
        CG position (m) and body heading (rad).
    states : ndarray of str, shape (f, a)
        The AGV's state at the frame time.
    notes : ndarray of str, shape (f, a)
        For an AGV ``blocked`` by traffic: where it waits and the AGVs it yields to ("" else).
    footprints : ndarray, shape (f, a, 4, 2)
        Footprint corners (m).
    straight_line_trips : int
        Frame poses drawn on the straight line between stations because their route had neither
        a trajectory nor a path.
    """

    times: NDArray[np.float64]
    agvs: tuple[str, ...]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    heading: NDArray[np.float64]
    states: NDArray[Any]
    notes: NDArray[Any]
    footprints: NDArray[np.float64]
    straight_line_trips: int


def playback(
    intervals: pd.DataFrame,
    events: pd.DataFrame,
    routes: Mapping[RouteKey, PlannedRoute],
    station_poses: Mapping[str, tuple[float, float, float]],
    vehicle: Vehicle,
    times: NDArray[np.float64],
    paths: Mapping[RouteKey, NDArray[np.float64]] | None = None,
) -> Playback:
    """Every AGV's pose, state and footprint at the given times (see the module docstring).

    Parameters
    ----------
    intervals, events : DataFrame
        The run's ``agv_intervals`` and ``events``.
    routes : mapping RouteKey -> PlannedRoute
        The planned trajectories (``routes.json``).
    station_poses : mapping str -> (x, y, theta)
        Docked pose of every station (m, m, rad).
    vehicle : Vehicle
        Gives the footprint (and the model for the body heading when a route has no vehicle).
    times : ndarray, shape (f,)
        Frame times (s).
    paths : mapping RouteKey -> ndarray (k, 2), optional
        Paths of routes without a trajectory (:func:`shortest_paths`).
    """
    paths = paths or {}
    frame = intervals.copy()
    frame["station"] = interval_stations(intervals, events)
    agvs = tuple(sorted(frame["agv"].unique()))
    f, a = len(times), len(agvs)
    x = np.full((f, a), np.nan)
    y = np.full((f, a), np.nan)
    heading = np.full((f, a), np.nan)
    states = np.full((f, a), "", dtype=object)
    notes = np.full((f, a), "", dtype=object)
    has_waits = "waits_on" in frame
    straight = 0
    # (route key) -> list of (frame index, agv index, local time)
    wanted: dict[RouteKey, list[tuple[int, int, float]]] = {}
    for j, agv in enumerate(agvs):
        rows = frame[frame["agv"] == agv].sort_values("start_s", kind="stable")
        starts = rows["start_s"].to_numpy(float)
        idx = np.searchsorted(starts, times, side="right") - 1
        for i, k in enumerate(idx):
            if k < 0:
                continue
            row = rows.iloc[k]
            states[i, j] = row["state"]
            waits = row["waits_on"] if has_waits else ""
            if row["state"] == "blocked" and isinstance(waits, str) and waits:
                notes[i, j] = f"at {row['from_station']}, yields to {waits}"
            if row["state"] in TRAVEL_STATES:
                key = route_key(row["from_station"], row["to_station"], row["payload_kg"])
                route = routes.get(key)
                span = float(row["end_s"] - row["start_s"])
                frac = 0.0 if span <= 0 else (times[i] - float(row["start_s"])) / span
                frac = min(max(frac, 0.0), 1.0)
                if route is not None:
                    wanted.setdefault(key, []).append((i, j, frac * route.trajectory.total_time))
                    continue
                if key in paths:
                    px, py, ph = polyline_poses(paths[key], np.array([frac]))
                    x[i, j], y[i, j], heading[i, j] = px[0], py[0], ph[0]
                    continue
                straight += 1
                p0, p1 = station_poses[row["from_station"]], station_poses[row["to_station"]]
                x[i, j] = p0[0] + frac * (p1[0] - p0[0])
                y[i, j] = p0[1] + frac * (p1[1] - p0[1])
                heading[i, j] = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
            else:
                pose = station_poses.get(str(row["station"]))
                if pose is not None:
                    x[i, j], y[i, j], heading[i, j] = pose
    for key, items in wanted.items():
        route = routes[key]
        total = route.trajectory.total_time
        # keep clear of the exact rest ends, where the heading is undefined
        tau = np.clip(np.array([t for _, _, t in items]), 1e-3 * total, total * (1 - 1e-3))
        dyn = evaluate_dynamics(route.trajectory, route.vehicle or vehicle, tau)
        psi = np.where(np.isfinite(dyn.psi), dyn.psi, dyn.theta)
        for (i, j, _), xi, yi, pi in zip(items, dyn.x, dyn.y, psi, strict=True):
            x[i, j], y[i, j], heading[i, j] = xi, yi, pi
    corners = footprint_polygons(vehicle, x.ravel(), y.ravel(), heading.ravel())
    return Playback(
        times=np.asarray(times, dtype=float),
        agvs=agvs,
        x=x,
        y=y,
        heading=heading,
        states=states,
        notes=notes,
        footprints=corners.reshape(f, a, 4, 2),
        straight_line_trips=straight,
    )
