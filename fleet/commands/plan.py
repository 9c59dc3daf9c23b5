"""``fleet plan``: one minimum-time trajectory, written as trajectory JSON and an HTML page.

Free form: ``--start X,Y,THETA --via X,Y ... --goal X,Y[,THETA]`` plans through the given passing
positions (no obstacles).

Layout form: ``--layout FILE --from STATION|X,Y,THETA --to STATION|X,Y[,THETA] [--method
seed|graph]`` plans a collision-free route among the layout's obstacles (:func:`plan_layout_route`);
a station name means its docked pose, so the route leaves with the station's heading and arrives
with the destination's heading. Between two stations the route also keeps clear of the docked
footprints of all the other stations (:meth:`fleet.layout.Layout.route_world`), as the route
table of a run does; from or to a free pose it is planned among the obstacles only.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any


def parse_numbers(text: str, counts: tuple[int, ...], what: str) -> tuple[float, ...]:
    """Parse ``"1.5,2,3.14"`` into floats, accepting only the given counts of values."""
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        message = f"{what} {text!r}: expected numbers separated by commas"
        raise argparse.ArgumentTypeError(message) from None
    if len(values) not in counts:
        forms = " or ".join(str(c) for c in counts)
        raise argparse.ArgumentTypeError(f"{what} {text!r}: expected {forms} values")
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{what} {text!r}: values must be finite")
    return values


def _pose(text: str) -> tuple[float, ...]:
    return parse_numbers(text, (3,), "pose X,Y,THETA")


def _point(text: str) -> tuple[float, ...]:
    return parse_numbers(text, (2,), "point X,Y")


def _goal(text: str) -> tuple[float, ...]:
    return parse_numbers(text, (2, 3), "goal X,Y[,THETA]")


def _seconds(text: str) -> float:
    (value,) = parse_numbers(text, (1,), "time limit")
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"time limit {text!r}: must be positive (s)")
    return value


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "plan",
        help="plan one minimum-time trajectory",
        description="Plan a minimum-time trajectory through passing positions and write it as "
        "trajectory JSON (and optionally an HTML page with the paper's figures).",
    )
    parser.add_argument("--start", type=_pose, help="start pose X,Y,THETA (m, m, rad)")
    parser.add_argument(
        "--via", type=_point, action="append", default=[], help="passing position X,Y (repeatable)"
    )
    parser.add_argument("--goal", type=_goal, help="goal X,Y or X,Y,THETA (arrival heading)")
    parser.add_argument("--payload", type=float, default=0.0, help="payload carried (kg)")
    parser.add_argument(
        "--vehicle", default=None, help="vehicle type as FILE:NAME or NAME (default: rbk)"
    )
    parser.add_argument("--json", type=Path, required=True, help="trajectory JSON to write")
    parser.add_argument("--html", type=Path, default=None, help="HTML page with the figures")
    parser.add_argument("--layout", type=Path, default=None, help="layout YAML (layout form)")
    parser.add_argument(
        "--from", dest="from_", default=None, help="layout form: start STATION or X,Y,THETA"
    )
    parser.add_argument("--to", default=None, help="layout form: goal STATION or X,Y[,THETA]")
    parser.add_argument(
        "--method",
        choices=("graph", "seed"),
        default="graph",
        help="layout form: roadmap-seeded search (graph, default) or the paper's search (seed)",
    )
    parser.add_argument(
        "--time-limit",
        type=_seconds,
        default=None,
        help="layout form: wall-time limit of the route search (s) [20]",
    )
    parser.set_defaults(handler=run)


def plan_layout_route(
    layout_path: Path,
    origin: str,
    destination: str,
    *,
    payload_kg: float = 0.0,
    method: str = "graph",
    vehicle_spec: str | None = None,
    time_limit_s: float | None = None,
) -> tuple[Any, Any, Any, tuple[float, float, float], tuple[float, float, float | None]]:
    """Plan a route in a layout between stations or poses.

    Between two stations the world is the layout's route world (the other stations kept out).
    ``time_limit_s`` replaces the search's wall-time limit (None: the planner's default).

    Returns
    -------
    (layout, vehicle, RouteResult, start pose, goal pose)
    """
    from fleet.layout import load_layout
    from fleet.vehicles import load_vehicle
    from planner.search.route import RouteSettings, plan_route

    vehicle = load_vehicle(vehicle_spec).with_payload(payload_kg)
    layout = load_layout(layout_path, vehicle)
    sx, sy, sh = layout.resolve(origin)
    assert sh is not None
    gx, gy, gh = layout.resolve(destination, heading_optional=True)
    start, goal = (sx, sy, sh), (gx, gy, gh)
    world = layout.route_world(
        origin if origin in layout.stations else None,
        destination if destination in layout.stations else None,
        vehicle,
    )
    settings = RouteSettings() if time_limit_s is None else RouteSettings(time_limit_s=time_limit_s)
    result = plan_route(
        world,
        vehicle,
        start,
        goal,
        method=method,  # type: ignore[arg-type]
        settings=settings,
        base_world=layout.world(),  # as the route table plans it: the same route
    )
    return layout, vehicle, result, start, goal


def _run_layout(args: argparse.Namespace) -> int:
    from planner.errors import SearchLimitError

    if args.from_ is None or args.to is None:
        print("fleet plan: error: --layout needs --from and --to", file=sys.stderr)
        return 2
    layout, vehicle, result, start, goal = plan_layout_route(
        args.layout,
        args.from_,
        args.to,
        payload_kg=args.payload,
        method=args.method,
        vehicle_spec=args.vehicle,
        time_limit_s=args.time_limit,
    )
    if not result.ok:
        hint = " (a longer --time-limit may find it)" if result.status == "limit" else ""
        raise SearchLimitError(f"no route from {args.from_} to {args.to}: {result.message}{hint}")
    traj = result.trajectory
    write_outputs(
        args,
        traj,
        vehicle,
        start=start,
        goal=goal,
        compute_time_s=result.compute_time_s,
        extra={
            "layout": layout.name,
            "layout_hash": layout.content_hash(),
            "from": args.from_,
            "to": args.to,
            "stations_kept_out": _kept_out(layout, args.from_, args.to),
            "method": result.method,
            "expansions": result.expansions,
            "solves": result.solves,
        },
        layout=layout,
    )
    print(
        f"{args.from_} -> {args.to}: total time {traj.total_time:.2f} s over "
        f"{traj.n_intervals} intervals, {traj.length():.1f} m, computed in "
        f"{result.compute_time_s * 1000:.0f} ms ({result.method}, {result.expansions} expansions, "
        f"{result.solves} solves)"
    )
    return 0


def _zones_met(trajectory: Any, vehicle: Any, layout: Any) -> list[dict[str, Any]]:
    """The layout's speed zones the route's footprint touches, in order, with their limits."""
    from planner.timing.zone_caps import zones_met

    world = layout.world()
    limits = {z.name: z.max_speed_mps for z in world.zones}
    names = zones_met(trajectory, vehicle, world.zone_map)
    return [{"name": name, "max_speed_mps": limits[name]} for name in names]


def _kept_out(layout: Any, origin: str, destination: str) -> list[str]:
    """The stations a layout route kept clear of (none unless both ends are stations)."""
    if not layout.keep_out or origin not in layout.stations or destination not in layout.stations:
        return []
    return [n for n in layout.stations if n not in (origin, destination)]


def _check_form(args: argparse.Namespace) -> None:
    """Options of the other form are an error, not silently ignored; outputs checked first."""
    from fleet.errors import FleetError
    from fleet.files import check_output_file

    if args.layout is not None:
        given = [
            o for o, v in (("--start", args.start), ("--via", args.via), ("--goal", args.goal)) if v
        ]
        if given:
            raise FleetError(
                f"{', '.join(given)}: free-form options; the layout form (--layout) takes "
                "--from and --to"
            )
    else:
        given = [
            o
            for o, v in (
                ("--from", args.from_),
                ("--to", args.to),
                ("--time-limit", args.time_limit),
            )
            if v is not None
        ]
        if given:
            raise FleetError(f"{', '.join(given)}: layout-form options; they need --layout FILE")
    if not math.isfinite(args.payload) or args.payload < 0:
        raise FleetError(f"--payload: must be a non-negative number of kg, got {args.payload}")
    check_output_file(args.json, "--json")
    if args.html is not None:
        check_output_file(args.html, "--html")


def run(args: argparse.Namespace) -> int:
    _check_form(args)
    if args.layout is not None:
        return _run_layout(args)
    from fleet.vehicles import load_vehicle
    from planner.timing.min_time import solve_min_time

    if args.start is None or args.goal is None:
        print("fleet plan: error: --start and --goal are required", file=sys.stderr)
        return 2
    vehicle = load_vehicle(args.vehicle).with_payload(args.payload)
    start = (args.start[0], args.start[1], args.start[2])
    goal_heading = args.goal[2] if len(args.goal) == 3 else None
    goal = (args.goal[0], args.goal[1], goal_heading)
    points = [start[:2], *args.via, goal[:2]]
    began = time.perf_counter()
    result = solve_min_time(points, vehicle, start_heading=start[2], goal_heading=goal_heading)
    compute_time = time.perf_counter() - began
    if not result.ok or result.trajectory is None:
        print(f"fleet plan: no feasible trajectory: {result.message}", file=sys.stderr)
        return 1
    write_outputs(
        args,
        result.trajectory,
        vehicle,
        start=start,
        goal=goal,
        compute_time_s=compute_time,
        extra={"iterations": result.iterations, "active_constraints": result.active_constraints},
    )
    print(
        f"total time {result.trajectory.total_time:.2f} s over {len(result.durations)} intervals, "
        f"computed in {compute_time * 1000:.0f} ms; active: {', '.join(result.active_constraints)}"
    )
    return 0


def write_outputs(
    args: argparse.Namespace,
    trajectory: Any,
    vehicle: Any,
    *,
    start: tuple[float, float, float],
    goal: tuple[float, float, float | None],
    compute_time_s: float,
    extra: dict[str, Any],
    layout: Any = None,
) -> None:
    """Write the trajectory JSON and, if asked, the HTML page with the figures."""
    from fleet.trajectory_io import trajectory_document, write_trajectory_json
    from planner.vehicle.dynamics import evaluate_dynamics, traction_energy_j

    energy = traction_energy_j(trajectory, vehicle)
    if layout is not None:  # the speed zones the route met, with their limits
        extra = {**extra, "zones": _zones_met(trajectory, vehicle, layout)}
    doc = trajectory_document(
        trajectory,
        vehicle,
        start=start,
        goal=goal,
        compute_time_s=compute_time_s,
        status="ok",
        extra={**extra, "length_m": trajectory.length(), "traction_energy_j": energy},
    )
    write_trajectory_json(args.json, doc)
    print(f"wrote {args.json}")
    if args.html is not None:
        from fleet.figures.trajectory import trajectory_page

        samples = evaluate_dynamics(trajectory, vehicle, trajectory.dense_times(0.05))
        zone_limit = None
        if layout is not None and layout.zones:
            from planner.timing.zone_caps import zone_limits_along

            zone_limit = zone_limits_along(samples, vehicle, layout.world().zone_map)
        html = trajectory_page(
            trajectory,
            samples,
            vehicle,
            title=f"Route {start[:2]} -> {goal[:2]}",
            layout=layout,
            zone_limit_mps=zone_limit,
        )
        args.html.parent.mkdir(parents=True, exist_ok=True)
        args.html.write_text(html, encoding="utf-8")
        print(f"wrote {args.html}")
