"""``fleet bench routes``: collision-free routes between every ordered pair of stations.

For each shipped layout (or ``--layout FILE``), each payload (empty and the vehicle's maximum) and
each method (``graph``, ``seed``): plan every ordered pair of stations (station poses: the route
leaves with the start station's heading and arrives with the goal station's) and report the share
found, the median and 95th percentile of the compute time, the mean route time and the median ratio
of the route time to the lower bound of docs/model.md (shortest disc path driven with the 1-D
profile).
A pair that raises a route error (unreachable goal) or ends at a search limit counts as not found.
The CasADi solvers are built on first use; one warm-up route per layout is planned and not counted.

``--paper`` instead runs the paper's examples 1-3 on ``layouts/paper-site.yaml`` (free arrival
heading, as in the paper) and prints ours beside the paper's 33.91 s / 32.71 s / 59.34 s and
281 / 922 / 437 ms.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import math
import sys
import time
from pathlib import Path
from typing import Any

LAYOUT_DIR = Path(__file__).resolve().parents[2] / "layouts"
SHIPPED = ("fmc-cell", "paper-site", "warehouse")
PAPER = (
    # name, start station, goal (x, y), paper's time (s), paper's compute time (ms), intervals
    ("example 1", "ex1-start", (70.0, 64.4), 33.91, 281.25, 6),
    ("example 2", "ex1-start", (63.5, 73.0), 32.71, 921.87, 6),
    ("example 3", "ex3-start", (81.5, 21.7), 59.34, 437.50, 6),
)

#: --move-points: as route_settings' default (routes slower than their path's profile), every
#: route, none.
MOVE_CHOICES = ("profile", "all", "off")
#: A run's route time limit (s), --move-points and whether the layouts keep their speed zones.
Limits = tuple[float, str, bool]


def route_settings(time_limit_s: float, move: str) -> Any:
    """The route settings of a bench run: the default ones but for the limit and the moving."""
    from planner.search.route import RouteSettings

    if move == "off":
        return RouteSettings(time_limit_s=time_limit_s, move_points=False)
    if move == "all":
        return RouteSettings(time_limit_s=time_limit_s, move_above_profile=0.0)
    return RouteSettings(time_limit_s=time_limit_s)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--layout", type=Path, action="append", default=None, help="layout file (repeatable)"
    )
    parser.add_argument(
        "--methods",
        default="graph",
        help="methods to run: graph, seed (the paper's search) [graph]",
    )
    parser.add_argument(
        "--payloads", default="0,max", help="payloads in kg, 'max' for the vehicle's [0,max]"
    )
    parser.add_argument(
        "--max-pairs", type=int, default=0, help="plan at most this many pairs (seeded sample)"
    )
    parser.add_argument("--seed", type=int, default=2026, help="seed of the pair sample")
    parser.add_argument(
        "--time-limit", type=float, default=20.0, help="wall-time limit of one route (s) [20]"
    )
    parser.add_argument("--paper", action="store_true", help="run the paper's examples 1-3")
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="plan pairs in this many processes (each route's compute time is still its own) [1]",
    )
    parser.add_argument("--verbose", action="store_true", help="list the pairs not found")
    parser.add_argument(
        "--move-points",
        choices=MOVE_CHOICES,
        default="profile",
        help="moving the passing positions once timed: where a route is slower than the profile "
        "along its lattice path (route_settings' default), on every route, or off [profile]",
    )
    parser.add_argument(
        "--without-zones",
        action="store_true",
        help="leave the layouts' speed zones out (what they cost, beside a run with them)",
    )


def _percentile(values: list[float], q: float) -> float:
    import numpy as np

    return float(np.percentile(values, q)) if values else math.nan


def run(args: argparse.Namespace) -> int:
    if args.paper:
        return run_paper(args)
    from concurrent.futures import ProcessPoolExecutor

    import numpy as np

    from planner.vehicle.parameters import rbk

    paths = args.layout or [LAYOUT_DIR / f"{n}.yaml" for n in SHIPPED]
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    base = rbk()
    payloads = [
        base.max_payload_kg if p.strip() == "max" else float(p) for p in args.payloads.split(",")
    ]
    header = (
        f"{'layout':<12} {'method':<6} {'payload':>8} {'pairs':>6} {'found':>7} "
        f"{'median ms':>10} {'p95 ms':>9} {'mean time s':>12} {'median ratio':>13} "
        f"{'crawls':>7} {'vs baseline':>13} {'p95 baseline':>13} {'warm-up s':>9}"
    )
    print(
        "ratio: route time / lower bound (docs/model.md: the disc's shortest path in the layout, "
        "driven with the 1-D profile, capped where a station's pose is in a speed zone); "
        "crawls: found routes below the creep speed mid-route or "
        "failing the dense check; baseline: route time / the forward-backward speed profile "
        "along the route's own lattice path (same limits, quasi-steady), median and 95th "
        "percentile; warm-up s: once per process, before its first route is timed, not in the "
        "routes' compute: the per-layout stage (the search heuristics to every station) and the "
        "solvers of every size"
    )
    print(header)
    print("-" * len(header))
    limits = (args.time_limit, args.move_points, not args.without_zones)
    if args.move_points != "profile":
        print(f"passing positions moved: {args.move_points}")
    if args.without_zones:
        print("speed zones: left out (the layouts' routes as if they had none)")
    runs = []
    for path in paths:
        layout = _layout(str(path), not args.without_zones)
        pairs = list(itertools.permutations(sorted(layout.stations), 2))
        if args.max_pairs and len(pairs) > args.max_pairs:
            rng = np.random.default_rng(args.seed)
            pick = rng.choice(len(pairs), size=args.max_pairs, replace=False)
            pairs = [pairs[i] for i in sorted(pick)]
        runs.append((path, layout, pairs))
    for path, layout, pairs in runs:
        # Each layout in processes of its own, readied for it alone (as `fleet run` plans one
        # layout's routes): in workers that had planned the cell's 1,104 routes first, the
        # paper site's routes took up to twice their compute (a worker's heap after another
        # layout's routes; in one process the same sequence cost 15 %).
        plan = [
            (str(path), payload, method, limits, pairs[0])
            for payload in payloads
            for method in methods
        ]
        pool = (
            ProcessPoolExecutor(args.workers, initializer=_prepare_worker, initargs=(plan,))
            if args.workers > 1
            else None
        )
        try:
            for payload in payloads:
                for method in methods:
                    _run_rows(args, pool, layout.name, str(path), payload, method, limits, pairs)
        finally:
            if pool is not None:
                pool.shutdown()
    return 0


def _run_rows(
    args: argparse.Namespace,
    pool: Any,
    name: str,
    path: str,
    payload: float,
    method: str,
    limits: Limits,
    pairs: list[tuple[str, str]],
) -> None:
    """Plan and print one row of the table (a layout, payload and method)."""
    tasks = [(path, a, b, payload, method, limits, pairs[0]) for a, b in pairs]
    rows = []
    for row in pool.map(plan_pair, tasks) if pool else map(plan_pair, tasks):
        rows.append(row)
        if args.verbose:  # as they arrive: a long row shows its progress
            state = "found" if row["ok"] else f"NOT FOUND: {row['message']}"
            print(
                f"  [{len(rows)}/{len(tasks)}] {row['from']} -> {row['to']}: "
                f"{row['compute_s']:.1f} s, {state}",
                file=sys.stderr,
                flush=True,
            )
    _print_row(name, method, payload, rows)
    for row in rows:
        if not row["ok"] and args.verbose:
            print(f"    not found: {row['from']} -> {row['to']}: {row['message']}")


_WARMED: set[tuple[str, float, str]] = set()
_PREPARED: set[str] = set()

_WARM_UP_S: dict[str, float] = {}


def _prepared(
    path: str, payload: float, method: str, limits: Limits, warm: tuple[str, str]
) -> float:
    """Make this process ready to time routes of (layout, payload, method); the seconds of the
    layout's stage if this call did it (NaN otherwise).

    Once per process and layout: the per-layout stage (the search heuristics to every station)
    and the solvers of every size a route may need; once per (layout, payload, method): the
    warm-up pair, uncounted.
    """
    from planner.errors import RouteError
    from planner.search.route import prepare_goals
    from planner.timing.min_time import build_solvers
    from planner.timing.move_points import build_move_solvers
    from planner.vehicle.parameters import rbk

    layout = _layout(path, limits[2])
    vehicle = rbk().with_payload(payload)
    settings = route_settings(*limits[:2])
    seconds = math.nan
    if path not in _PREPARED:
        _PREPARED.add(path)
        began = time.perf_counter()
        poses = [st.pose for _, st in sorted(layout.stations.items())]
        prepare_goals(layout.world(), vehicle, poses)
        build_solvers(settings.planner)
        if settings.move_points:
            build_move_solvers(settings.planner)
        seconds = time.perf_counter() - began
    key = (path, payload, method)
    if key not in _WARMED:
        _WARMED.add(key)
        a, b = warm
        try:
            _plan(layout, vehicle, settings, method, a, b, layout.route_world(a, b, vehicle))
        except RouteError:
            pass
    return seconds


def _plan(layout: Any, vehicle: Any, settings: Any, method: str, a: str, b: str, world: Any) -> Any:
    """The route from station ``a`` to ``b`` of ``layout`` in its route ``world``."""
    from planner.search.route import plan_route

    return plan_route(
        world,
        vehicle,
        layout.stations[a].pose,
        layout.stations[b].pose,
        method="seed" if method == "seed" else "graph",
        settings=settings,
        base_world=layout.world(),
    )


Prepare = tuple[str, float, str, Limits, tuple[str, str]]


def _prepare_worker(plan: list[Prepare]) -> None:
    """A worker's initializer: every (layout, payload, method) of the run made ready before
    the first route is timed, so no route's compute shares the machine with another worker's
    warm-up. The layout stages' seconds are reported by the worker's first route of each."""
    for path, payload, method, limits, warm in plan:
        seconds = _prepared(path, payload, method, limits, warm)
        if math.isfinite(seconds):
            _WARM_UP_S[path] = seconds


@functools.lru_cache(maxsize=8)
def _layout(path: str, zones: bool = True) -> Any:
    """The layout of ``path``, without its speed zones unless ``zones``."""
    from fleet.layout import load_layout

    layout = load_layout(Path(path))
    return layout if zones else layout.without_zones()


def plan_pair(
    task: tuple[str, str, str, float, str, Limits, tuple[str, str]],
) -> dict[str, Any]:
    """Plan one ordered station pair in its route world (a process-pool task).

    The process is made ready first where its initializer has not done so (:func:`_prepared`):
    the layout's stage, the solvers, the warm-up pair, all uncounted.
    """
    from planner.errors import RouteError
    from planner.search.lower_bound import profile_time, zoned_profile_time
    from planner.timing.feasibility import check_feasibility
    from planner.timing.profile import speed_profile
    from planner.timing.zone_caps import path_at_zone_edges
    from planner.vehicle.parameters import rbk

    path, a, b, payload, method, limits, warm = task
    time_limit, move, zoned = limits
    warm_up = _prepared(path, payload, method, limits, warm)
    if not math.isfinite(warm_up):  # done by this worker's initializer, reported once
        warm_up = _WARM_UP_S.pop(path, math.nan)
    layout = _layout(path, zoned)
    vehicle = rbk().with_payload(payload)
    settings = route_settings(time_limit, move)
    stations = layout.stations
    world = layout.route_world(a, b, vehicle)
    began = time.perf_counter()
    try:
        r = _plan(layout, vehicle, settings, method, a, b, world)
        ok, message = r.ok, r.message
    except RouteError as exc:
        ok, message, r = False, str(exc), None
    compute = time.perf_counter() - began
    row: dict[str, Any] = {
        "from": a,
        "to": b,
        "ok": ok,
        "compute_s": compute,
        "message": message,
        "warm_up_s": warm_up,
    }
    if ok and r is not None and r.trajectory is not None:
        distance = _bound_distance(path, *sorted((a, b)))
        bound = profile_time(distance, vehicle)[0]
        if world.zone_map:  # the zones the two stations' poses are in (docs/model.md)
            ends = [_end_zone_cap(path, x) for x in (a, b)]
            bound = max(bound, zoned_profile_time(distance, vehicle, *ends))
        traj = r.trajectory
        # The dense check again, here, with docs/model.md's creep rule: a route that crawls between
        # its first and last 0.3 m of travel counts, whatever the planner's own check said.
        feas = check_feasibility(
            traj,
            vehicle,
            start_heading=stations[a].pose[2],
            goal_heading=stations[b].pose[2],
            zones=world.zone_map,
        )
        baseline = math.nan
        if r.seed_path is not None:
            p = r.seed_path
            # the same limits, the speed zones' included (the footprint along the path, its
            # edges between the path's samples sampled 1 cm apart)
            arc, curvature, caps = p.arc_m, p.curvature, None
            if world.zones:
                arc, curvature, caps = path_at_zone_edges(
                    arc, p.poses, curvature, vehicle, world.zone_map, grow_m=0.0
                )
            baseline = speed_profile(arc, curvature, vehicle, None, caps).total_time_s
        row.update(
            route_s=r.total_time,
            ratio=r.total_time / bound,
            crawls=feas.worst["creep"] > 1.0,
            feasible=feas.feasible,
            baseline_ratio=r.total_time / baseline,
        )
    return row


@functools.lru_cache(maxsize=1024)
def _bound_distance(path: str, a: str, b: str) -> float:
    """Length (m) of the disc's shortest path between two stations of a layout.

    On the layout without the station keep-outs (fewer obstacles: never longer than in the
    route's own world, so still a lower bound), the same for both directions and every payload.
    """
    layout = _layout(path)
    rm = _bound_roadmap(path)
    st = layout.stations
    return float(rm.shortest_path(st[a].pose[:2], st[b].pose[:2]).length_m)


@functools.lru_cache(maxsize=1024)
def _end_zone_cap(path: str, station: str) -> tuple[float, float]:
    """The zone limit a station's pose keeps a route to near it, and over how far
    (:func:`planner.search.lower_bound.end_zone_cap`): on the layout without the station
    keep-outs, as the bound's disc path; the same for every pair and payload."""
    from planner.search.lower_bound import end_zone_cap
    from planner.vehicle.parameters import rbk

    layout = _layout(path)
    return end_zone_cap(layout.world(), 0.5 * rbk().width_m, layout.stations[station].pose[:2])


@functools.lru_cache(maxsize=8)
def _bound_roadmap(path: str) -> Any:
    from planner.search.lower_bound import lower_bound_roadmap
    from planner.vehicle.parameters import rbk

    return lower_bound_roadmap(_layout(path).world(), rbk())


def _print_row(layout: str, method: str, payload: float, rows: list[dict[str, Any]]) -> None:
    times = [r["compute_s"] for r in rows]
    found = [r for r in rows if r["ok"]]
    route_times = [r["route_s"] for r in found]
    ratios = [r["ratio"] for r in found]
    baseline = [r["baseline_ratio"] for r in found if math.isfinite(r["baseline_ratio"])]
    crawls = sum(1 for r in found if r["crawls"] or not r["feasible"])
    mean_time = sum(route_times) / len(route_times) if route_times else math.nan
    warm_up = [r["warm_up_s"] for r in rows if math.isfinite(r["warm_up_s"])]
    warm_up_col = f"{max(warm_up):>9.2f}" if warm_up else f"{'(done)':>9}"
    print(
        f"{layout:<12} {method:<6} {payload:>8.0f} {len(rows):>6} "
        f"{100.0 * len(found) / len(rows):>6.1f}% "
        f"{1000 * _percentile(times, 50):>10.0f} {1000 * _percentile(times, 95):>9.0f} "
        f"{mean_time:>12.2f} {_percentile(ratios, 50):>13.3f} {crawls:>7d} "
        f"{_percentile(baseline, 50):>13.3f} {_percentile(baseline, 95):>13.3f} {warm_up_col}",
        flush=True,
    )


def run_paper(args: argparse.Namespace) -> int:
    """The paper's examples 1-3 beside its published route and compute times."""
    from fleet.layout import load_layout
    from planner.errors import RouteError
    from planner.search.lower_bound import lower_bound
    from planner.search.route import plan_route
    from planner.timing.min_time import build_solvers
    from planner.vehicle.parameters import rbk

    layout = load_layout(args.layout[0] if args.layout else LAYOUT_DIR / "paper-site.yaml")
    world = layout.world()
    vehicle = rbk()
    settings = route_settings(args.time_limit, args.move_points)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    header = (
        f"{'example':<10} {'method':<6} {'time s':>8} {'paper s':>8} {'compute ms':>11} "
        f"{'paper ms':>9} {'intervals':>10} {'paper m':>8} {'bound s':>8} {'status':<8}"
    )
    # The process's warm-up, outside the compute, as a route table's planning process has it
    # after its first routes: the solvers of every size (free arrival heading) and the
    # layout's planner and coarse graphs, by one uncounted route between two stations that no
    # example starts from.
    began = time.perf_counter()
    build_solvers(settings.planner, has_goal=False)
    starts = {start for _, start, *_ in PAPER}
    a, b = [n for n in sorted(layout.stations) if n not in starts][:2]
    try:
        plan_route(world, vehicle, layout.stations[a].pose, layout.stations[b].pose)
    except RouteError:
        pass
    print(
        f"warm-up: {time.perf_counter() - began:.1f} s (the solvers of every size, the "
        f"layout's planner: one route {a} -> {b}, uncounted)"
    )
    print(header)
    print("-" * len(header))
    for method in methods:
        for name, start_name, goal_xy, paper_t, paper_ms, paper_m in PAPER:
            start = layout.stations[start_name].pose
            goal: Any = (goal_xy[0], goal_xy[1], None)
            bound = lower_bound(world, vehicle, start[:2], goal_xy).time_s
            began = time.perf_counter()
            try:
                r = plan_route(world, vehicle, start, goal, method=method, settings=settings)
                status = r.status
                total, m = r.total_time, (r.trajectory.n_intervals if r.trajectory else 0)
            except RouteError as exc:
                status, total, m = f"error: {exc}", math.nan, 0
            ms = 1000 * (time.perf_counter() - began)
            print(
                f"{name:<10} {method:<6} {total:>8.2f} {paper_t:>8.2f} {ms:>11.0f} "
                f"{paper_ms:>9.0f} {m:>10d} {paper_m:>8d} {bound:>8.2f} {status:<8}",
                flush=True,
            )
    return 0
