"""``fleet bench traffic``: what traffic management costs in wall time, and what it measures.

The run of ``fleet bench sim`` (24 simulated hours of the shipped cell, warm route cache) with
traffic management off and on, same seed, for each fleet size asked (default 6 and 10 AGVs),
after an untimed warm-up of each, the two alternating: the wall and CPU time of each (medians
over the repeats; CPU time is the fairer figure on a shared machine), their ratio (the median of
the repeats' own ratios, target ≤ 2×), the throughputs and the measured traffic factor, the share
of delayed trips and their mean delay, the blocked share of AGV time, stops at holding points on
the way, cycles of waits resolved, forced departures, the load average while it ran, and
(``--check``) the whole-run overlap check at the scenario's clearance.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from fleet.bench.sim import DEFAULT_SCENARIO

if TYPE_CHECKING:
    from fleet.routes import RouteTable
    from fleet.scenario import Scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="scenario YAML")
    parser.add_argument(
        "--agvs", type=str, default="6,10", help="fleet sizes, comma-separated (default 6,10)"
    )
    parser.add_argument("--hours", type=float, default=24.0, help="simulated hours (default 24)")
    parser.add_argument(
        "--repeats", type=int, default=5, help="timed repeats after a warm-up (median reported)"
    )
    parser.add_argument(
        "--cache", type=Path, default=Path(".cache") / "routes.sqlite", help="warm route cache"
    )
    parser.add_argument("--workers", type=int, default=None, help="planning processes")
    parser.add_argument(
        "--check", action="store_true", help="also run the whole-run overlap check (timed)"
    )


def _sizes(text: str) -> list[int]:
    from fleet.errors import FleetError

    try:
        sizes = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) < 1:
        raise FleetError(f"--agvs: fleet sizes must be positive integers, got {text!r}")
    return sizes


def run(args: argparse.Namespace) -> int:
    from fleet.bench.sim import _scenario
    from fleet.routes import build_route_table

    print("fleet bench traffic")
    for n in _sizes(args.agvs):
        base = _scenario(args.scenario, n, args.hours, "dynamic")
        table = build_route_table(base, cache_path=args.cache, workers=args.workers)
        rows = _bench(base, table, n, args)
        width = max(len(key) for key, _ in rows)
        for key, value in rows:
            print(f"  {key:<{width}}  {value}")
    return 0


def _bench(
    base: Scenario, table: RouteTable, n_agvs: int, args: argparse.Namespace
) -> list[tuple[str, str]]:
    """The rows of one fleet size."""
    import os
    import statistics
    import time
    from dataclasses import replace

    from fleet.sim import run_scenario
    from fleet.traffic import check_no_overlap

    results = {}
    walls: dict[bool, list[float]] = {False: [], True: []}
    cpus: dict[bool, list[float]] = {False: [], True: []}
    scenarios = {}
    for on in (False, True):
        traffic = base.spec.traffic.model_copy(update={"enabled": on})
        scenarios[on] = replace(base, spec=base.spec.model_copy(update={"traffic": traffic}))
    for on in (False, True):  # warm-up, untimed: the legs' motions built, kernels loaded
        run_scenario(scenarios[on], table)
    load_before = os.getloadavg()[0]
    # Off and on alternate, so that a machine that speeds up or slows down during the benchmark
    # weighs on both alike; each repeat's ratio is of its own pair.
    for _ in range(max(1, args.repeats)):
        for on in (False, True):
            started, cpu = time.perf_counter(), time.process_time()
            results[on] = run_scenario(scenarios[on], table)
            walls[on].append(time.perf_counter() - started)
            cpus[on].append(time.process_time() - cpu)
    ratios = [b / a for a, b in zip(walls[False], walls[True], strict=True)]
    cpu_ratios = [b / a for a, b in zip(cpus[False], cpus[True], strict=True)]
    wall_off, wall_on = statistics.median(walls[False]), statistics.median(walls[True])
    off, on_ = results[False], results[True]
    k = on_.kpis
    thr_off, thr_on = off.kpis["throughput_per_h"], k["throughput_per_h"]
    record = on_.traffic
    rows = [
        ("scenario", f"{base.name}, {n_agvs} AGVs, {args.hours:g} h, dynamic travel model"),
        ("transport requests", f"{off.n_requests} without traffic, {on_.n_requests} with"),
        ("wall time, traffic off", f"{wall_off:.2f} s (median of {len(ratios)}, alternating)"),
        ("wall time, traffic on", f"{wall_on:.2f} s"),
        (
            "ratio on / off",
            f"{statistics.median(ratios):.2f} (target ≤ 2; median of the repeats' ratios, "
            f"{min(ratios):.2f}-{max(ratios):.2f})",
        ),
        (
            "CPU time, off / on",
            f"{statistics.median(cpus[False]):.2f} s / {statistics.median(cpus[True]):.2f} s",
        ),
        (
            "CPU ratio on / off",
            f"{statistics.median(cpu_ratios):.2f} ({min(cpu_ratios):.2f}-{max(cpu_ratios):.2f})",
        ),
        ("load average", f"{load_before:.2f} before, {os.getloadavg()[0]:.2f} after"),
        ("throughput", f"{thr_off:.1f} -> {thr_on:.1f} parts/h"),
        ("traffic factor", f"{thr_on / thr_off:.3f}" if thr_off else "nan"),
        ("trips delayed", f"{k['traffic_delayed_share']:.1%} of {k['traffic_trips']:.0f}"),
        ("mean delay", f"{k['traffic_delay_mean_s']:.1f} s"),
        ("blocked share", f"{k['traffic_blocked_share']:.2%} of AGV time"),
        ("holds on the way", f"{k['traffic_holds']:.0f} stops at holding points"),
        (
            "deadlocks resolved",
            f"{record.n_deadlocks if record is not None else 0} cycles of waits (whole run)",
        ),
        ("forced departures", f"{k['traffic_forced']:.0f}"),
    ]
    if args.check:
        clearance = base.spec.traffic.clearance_m
        started = time.perf_counter()
        report = check_no_overlap(on_.agv_intervals, table, base, clearance_m=clearance)
        rows.append(
            ("overlap check", f"{time.perf_counter() - started:.2f} s: {report.summary(2)}")
        )
    return rows
