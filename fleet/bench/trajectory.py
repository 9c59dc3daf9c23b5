"""``fleet bench trajectory``: solve time of the minimum-time planner on random passing points.

For each number of intervals, ``--cases`` seeded random routes in a 90 m × 80 m area: a random start
point and direction, then passing points along a random curve from there (straight or circular
pieces, consecutive points 3–15 m apart along the curve, each piece turning at most 60° on a radius
of at least 6 m, no point outside the area). Not every start heading can be met by a spline through
given points (with two intervals the first acceleration lies between the first chord and the
reverse of the second), so the start heading is the direction of the first acceleration of the
spline through the points with random times (the trapezoidal-profile guess times 0.7–1.5 each):
some interval times meet it, and slowing those down uniformly meets every other limit, so every
route has a solution. With one interval the start heading is the chord's direction (a single
cubic interval is a straight line). Each size's CasADi solvers (base and refinement sample
counts) are built and cached first; that time is reported separately and not counted.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

AREA_M = (90.0, 80.0)
DEFAULT_INTERVALS = "1,2,4,6,8,12"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cases", type=int, default=20, help="random routes per size [20]")
    parser.add_argument("--seed", type=int, default=2026, help="seed of the random routes")
    parser.add_argument(
        "--intervals",
        default=DEFAULT_INTERVALS,
        help=f"comma-separated numbers of intervals [{DEFAULT_INTERVALS}]",
    )
    parser.add_argument(
        "--samples",
        type=int,
        default=None,
        help="constraint samples per interval [planner default]",
    )


def random_route(m: int, rng: Any) -> tuple[Any, float]:
    """Passing points (m+1, 2) and start heading (rad) of one random route (see module doc)."""
    from planner.timing.feasibility import start_direction
    from planner.timing.guess import trapezoid_durations
    from planner.timing.trajectory import Trajectory
    from planner.vehicle.parameters import rbk

    width, height = AREA_M
    while True:
        x, y = rng.uniform(5.0, width - 5.0), rng.uniform(5.0, height - 5.0)
        heading = rng.uniform(0.0, 2.0 * math.pi)
        pts = _curve_points(m, x, y, heading, rng)
        inside = (pts[:, 0] >= 0) & (pts[:, 0] <= width) & (pts[:, 1] >= 0) & (pts[:, 1] <= height)
        if not inside.all():
            continue
        if m == 1:
            chord = pts[1] - pts[0]
            return pts, math.atan2(chord[1], chord[0])
        # A start heading that some interval times can meet: the first acceleration's direction
        # of the spline with randomly perturbed trapezoidal-profile times.
        times = trapezoid_durations(pts, rbk(), 8.0, 1.0) * rng.uniform(0.7, 1.5, m)
        d = start_direction(Trajectory.from_points(pts, times))
        start = math.atan2(d[1], d[0])
        chord = pts[1] - pts[0]
        if abs(math.remainder(start - math.atan2(chord[1], chord[0]), 2.0 * math.pi)) > math.pi / 3:
            continue  # facing away from the route: a U-turn from rest, not a benchmark case
        return pts, start % (2.0 * math.pi)


def _curve_points(m: int, x: float, y: float, heading: float, rng: Any) -> Any:
    import numpy as np

    out = [(x, y)]
    th = heading
    for _ in range(m):
        length = rng.uniform(3.0, 15.0)
        turn = (
            0.0 if rng.random() < 0.3 else rng.uniform(-1.0, 1.0) * min(math.pi / 3, length / 6.0)
        )
        if abs(turn) < 1e-9:
            x, y = x + length * math.cos(th), y + length * math.sin(th)
        else:
            radius = length / turn  # signed
            x += radius * (math.sin(th + turn) - math.sin(th))
            y -= radius * (math.cos(th + turn) - math.cos(th))
            th += turn
        out.append((x, y))
    return np.array(out)


def run(args: argparse.Namespace) -> int:
    import os
    import time

    import numpy as np

    from planner.timing.feasibility import check_feasibility
    from planner.timing.knots import bucket_size
    from planner.timing.min_time import PlannerSettings, solve_min_time
    from planner.timing.min_time_model import build_solver
    from planner.vehicle.parameters import rbk

    sizes = [int(s) for s in str(args.intervals).split(",") if s.strip()]
    settings = PlannerSettings() if args.samples is None else PlannerSettings(args.samples)
    vehicle = rbk()
    rows = []
    for m in sizes:
        rng = np.random.default_rng([args.seed, m])
        routes = [random_route(m, rng) for _ in range(args.cases)]
        built = time.perf_counter()
        spec = settings.solver_spec()
        k = settings.samples_per_interval
        build_solver(bucket_size(m), k, False, spec)  # the base and the first refinement size
        build_solver(bucket_size(bucket_size(m) + 1), k, False, spec)
        build_s = time.perf_counter() - built
        times, cpu, iters, conv, dense, refine = [], [], [], [], [], []
        for pts, heading in routes:
            c0 = time.process_time()
            r = solve_min_time(pts, vehicle, start_heading=heading, settings=settings)
            cpu.append(time.process_time() - c0)
            times.append(r.solve_time_s)
            iters.append(r.iterations)
            conv.append(r.converged)
            refine.append(r.refinements)
            ok = (
                r.trajectory is not None
                and check_feasibility(r.trajectory, vehicle, start_heading=heading).feasible
            )
            dense.append(bool(ok))
        t_ms = 1e3 * np.array(times)
        rows.append(
            (
                m,
                len(routes),
                float(np.median(t_ms)),
                float(np.percentile(t_ms, 95)),
                1e3 * float(np.median(cpu)),
                float(np.median(iters)),
                float(np.mean(refine)),
                100.0 * float(np.mean(conv)),
                100.0 * float(np.mean(dense)),
                1e3 * build_s,
            )
        )
    header = (
        "intervals",
        "cases",
        "median ms",
        "p95 ms",
        "median cpu",
        "median iter",
        "mean refine",
        "converged %",
        "dense ok %",
        "build ms",
    )
    print(" | ".join(f"{h:>11}" for h in header))
    for row in rows:
        print(
            f"{row[0]:>11d} | {row[1]:>11d} | {row[2]:>11.1f} | {row[3]:>11.1f} | "
            f"{row[4]:>11.1f} | {row[5]:>11.1f} | {row[6]:>11.2f} | {row[7]:>11.0f} | "
            f"{row[8]:>11.0f} | {row[9]:>11.0f}"
        )
    print(
        f"\nvehicle rbk (empty), seed {args.seed}, {os.cpu_count()} CPUs, load average "
        f"{os.getloadavg()[0]:.1f}. ms: wall time of solve_min_time (feasible start, SQP, dense "
        "check at 1 cm, refinements); cpu: its process CPU time (less sensitive to a busy "
        "machine); converged: the last SQP run converged (its tolerances, or a feasible run "
        "that changed the total time by < 0.01 %); build: building the two CasADi "
        "solvers of the size once per process (not in the other columns). Routes: random start "
        "in a 90 m x 80 m area; passing points along a "
        "random curve (pieces 3-15 m long turning <= 60 deg on radii >= 6 m); start heading = "
        "first-acceleration direction of the spline with random times (0.7-1.5 x guess), so a "
        "solution exists; one interval: heading along the chord. Dense ok: "
        "check_feasibility at 1 cm, tolerance 1%, start heading within 1 mrad."
    )
    return 0
