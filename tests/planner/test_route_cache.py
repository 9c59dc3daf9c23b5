"""The persistent route cache: content keys, hits and misses, parallel writers, corrupt files."""

from __future__ import annotations

import math
import multiprocessing as mp
import sqlite3
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.geometry.world import CircleObstacle, PolygonObstacle, World
from planner.route_cache import (
    CACHE_SCHEMA_VERSION,
    RouteCache,
    RouteCacheError,
    RouteCacheWarning,
    canonical_json,
    plan_many,
    route_key,
)
from planner.timing.feasibility import check_feasibility
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import rbk


@dataclass(frozen=True)
class Settings:
    """Stand-in for the planner's settings dataclass (any frozen dataclass keys the same way)."""

    samples_per_interval: int = 8
    tolerance: float = 1e-6


def cell(press_x: float = 10.0, pillar_y: float = 20.0) -> World:
    return World(
        bounds=(0.0, 0.0, 60.0, 40.0),
        obstacles=(
            PolygonObstacle("press-1", ((press_x, 5.0), (14.0, 5.0), (14.0, 9.0), (press_x, 9.0))),
            CircleObstacle("pillar-3", (20.0, pillar_y), 0.4),
        ),
    )


def parts(**changes: Any) -> dict[str, Any]:
    base: dict[str, Any] = {
        "world": cell(),
        "vehicle": rbk(),
        "payload_kg": 120.0,
        "start": (5.0, 30.0, 0.0),
        "goal": (50.0, 12.0, None),
        "settings": Settings(),
        "version": "test-1",
    }
    base.update(changes)
    return base


# ---------------------------------------------------------------------------------------- keys


def test_equal_content_gives_the_same_key() -> None:
    # Built separately, with float noise, ints for floats and lists for tuples.
    a = route_key(**parts())
    b = route_key(
        **parts(
            world=cell(press_x=10.000000000000002),
            payload_kg=0.1 * 1200,
            start=[5, 30, 0],
            settings=Settings(samples_per_interval=8, tolerance=1e-6),
        )
    )
    assert a == b
    assert len(a) == 64 and int(a, 16) >= 0


@pytest.mark.parametrize(
    ("name", "change"),
    [
        ("obstacle polygon moved 1 cm", {"world": cell(press_x=10.01)}),
        ("pillar moved 1 cm", {"world": cell(pillar_y=20.01)}),
        ("payload", {"payload_kg": 121.0}),
        ("vehicle parameter", {"vehicle": replace(rbk(), mass_kg=691.0)}),
        ("start pose", {"start": (5.0, 30.0, 0.01)}),
        ("goal heading given", {"goal": (50.0, 12.0, 0.0)}),
        ("planner settings", {"settings": Settings(samples_per_interval=9)}),
        ("planner version", {"version": "test-2"}),
    ],
)
def test_any_change_of_content_is_a_miss(tmp_path: Path, name: str, change: dict[str, Any]) -> None:
    cache = RouteCache(tmp_path / "routes.sqlite")
    cache.put(route_key(**parts()), {"status": "ok", "total_time": 33.9})
    changed = route_key(**parts(**change))
    assert changed != route_key(**parts()), name
    assert cache.get(changed) is None
    assert cache.stats().misses == 1


def test_key_json_is_canonical() -> None:
    # Key order and float formatting do not matter; the JSON names every part.
    assert canonical_json({"b": 1.0, "a": [0.30000000000000004, -0.0]}) == '{"a":[0.3,0],"b":1}'
    assert canonical_json({"x": math.inf, "y": np.float64(2.5), "z": np.arange(2)}) == (
        '{"x":"inf","y":2.5,"z":[0,1]}'
    )
    text = canonical_json(parts())
    for field in ("press-1", "pillar-3", "mass_kg", "samples_per_interval", "test-1"):
        assert field in text
    with pytest.raises(TypeError, match="cannot build a cache key"):
        route_key(world=object())


# ----------------------------------------------------------------------------- hits and misses


def test_hit_on_a_repeat_in_a_new_process_view(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "routes.sqlite"
    key = route_key(**parts())
    value = {"status": "ok", "total_time": 33.9, "energy_j": 1234.5, "distance_m": 47.1}
    first = RouteCache(path)
    assert first.get(key) is None
    first.put(key, value)
    again = RouteCache(path)  # a new object reads the file afresh
    assert again.get(key) == value
    assert again.stats().hits == 1 and again.stats().misses == 0
    assert again.stats().entries == 1
    assert key in again and len(again) == 1
    # Replacing a value keeps one row.
    again.put(key, {**value, "total_time": 30.0})
    assert RouteCache(path).get(key) == {**value, "total_time": 30.0}
    assert len(again) == 1


def test_get_many_returns_only_present_keys(tmp_path: Path) -> None:
    cache = RouteCache(tmp_path / "routes.sqlite")
    cache.put_many({f"k{i}": {"i": i} for i in range(1200)})
    wanted = [f"k{i}" for i in range(0, 1500, 3)]
    found = cache.get_many(wanted)
    assert found == {f"k{i}": {"i": i} for i in range(0, 1200, 3)}
    stats = cache.stats()
    assert (stats.hits, stats.misses) == (400, 100)


def test_values_must_be_json_objects(tmp_path: Path) -> None:
    cache = RouteCache(tmp_path / "routes.sqlite")
    with pytest.raises(RouteCacheError, match="not JSON"):
        cache.put("k", {"bad": object()})
    with pytest.raises(RouteCacheError, match="mapping"):
        cache.put("k", [1, 2])  # type: ignore[arg-type]
    assert len(cache) == 0


def test_a_trajectory_survives_the_cache_exactly(tmp_path: Path) -> None:
    # A slow S-shaped trajectory, feasible for the RBK by a wide margin.
    points = np.array([[0.0, 0.0], [4.0, 1.0], [8.0, 0.0], [12.0, -1.0]])
    traj = Trajectory.from_points(points, [6.0, 5.0, 6.0])
    vehicle = rbk().with_payload(120.0)
    report = check_feasibility(traj, vehicle)
    assert report.feasible, report.violated()
    value = {
        "format": "agv-trajectory/1",
        "payload_kg": 120.0,
        "passing_points": points.tolist(),
        "intervals": traj.to_json_intervals(),
        "total_time": traj.total_time,
        "status": "ok",
    }
    key = route_key(**parts(start=(0.0, 0.0, 0.0), goal=(12.0, -1.0, None)))
    RouteCache(tmp_path / "r.sqlite").put(key, value)
    stored = RouteCache(tmp_path / "r.sqlite").get(key)
    assert stored is not None
    back = Trajectory.from_json_intervals(stored["passing_points"], stored["intervals"])
    np.testing.assert_array_equal(back.coeffs_x, traj.coeffs_x)
    np.testing.assert_array_equal(back.coeffs_y, traj.coeffs_y)
    np.testing.assert_array_equal(back.durations, traj.durations)
    again = check_feasibility(back, vehicle)
    assert again.feasible and again.worst == report.worst


# ----------------------------------------------------------------------------------- plan_many


def straight_line_route(request: tuple[tuple[float, float], tuple[float, float]]) -> dict[str, Any]:
    (x0, y0), (x1, y1) = request
    return {"status": "ok", "distance_m": math.hypot(x1 - x0, y1 - y0)}


def test_plan_many_plans_only_the_misses(tmp_path: Path) -> None:
    path = tmp_path / "routes.sqlite"
    requests = {
        route_key(start=(0.0, 0.0), goal=(float(i), 4.0)): ((0.0, 0.0), (float(i), 4.0))
        for i in range(5)
    }
    calls: list[Any] = []

    def plan(request: tuple[tuple[float, float], tuple[float, float]]) -> dict[str, Any]:
        calls.append(request)
        return straight_line_route(request)

    seen: list[tuple[int, int]] = []
    first = plan_many(requests, plan, RouteCache(path), lambda d, t: seen.append((d, t)))
    assert len(calls) == 5 and first.hits == 0 and len(first.planned) == 5
    assert seen == [(i, 5) for i in range(6)]
    for key, request in requests.items():
        (x0, y0), (x1, y1) = request
        assert first.values[key]["distance_m"] == pytest.approx(math.hypot(x1 - x0, y1 - y0))

    # A new cache object on the same file: everything hits, nothing is planned.
    calls.clear()
    second = plan_many(requests, plan, RouteCache(path))
    assert calls == [] and second.hits == 5 and second.planned == ()
    assert second.values == first.values

    # One more route: only that one is planned, here on a thread pool.
    extra_key = route_key(start=(0.0, 0.0), goal=(3.0, 0.0))
    more = {**requests, extra_key: ((0.0, 0.0), (3.0, 0.0))}
    with ThreadPoolExecutor(max_workers=2) as pool:
        third = plan_many(more, plan, RouteCache(path), executor=pool)
    assert third.planned == (extra_key,) and third.hits == 5
    assert third.values[extra_key]["distance_m"] == 3.0
    assert list(third.values) == list(more)


def test_plan_many_keeps_what_was_planned_before_a_failure(tmp_path: Path) -> None:
    cache = RouteCache(tmp_path / "routes.sqlite")

    def plan(n: int) -> dict[str, Any]:
        if n == 2:
            raise ValueError("no route for 2")
        return {"n": n}

    with pytest.raises(ValueError, match="no route for 2"):
        plan_many({f"k{n}": n for n in range(4)}, plan, cache)
    assert cache.keys() == ["k0", "k1"]


# --------------------------------------------------------------------------- parallel writers


def _writer(path: str, writer: int, start: Any, errors: Any) -> None:
    try:
        start.wait(timeout=30)
        cache = RouteCache(path, timeout_s=30.0)  # both open (and create) the file at once
        for n in range(150):
            cache.put(f"w{writer}-{n}", {"writer": writer, "n": n, "pad": "x" * 500})
            if n % 10 == 0:  # shared keys, written by both in batches
                cache.put_many(
                    {f"shared-{n + i}": {"writer": writer, "n": n + i} for i in range(10)}
                )
        for n in range(150):
            if cache.get(f"w{writer}-{n}") != {"writer": writer, "n": n, "pad": "x" * 500}:
                errors.put(f"writer {writer}: row {n} wrong")
    except Exception as exc:  # reported to the parent, which fails the test
        errors.put(f"writer {writer}: {exc!r}")


def test_two_processes_writing_at_once_leave_it_consistent(tmp_path: Path) -> None:
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    path = str(tmp_path / "routes.sqlite")
    start = ctx.Event()
    errors = ctx.Queue()
    procs = [ctx.Process(target=_writer, args=(path, w, start, errors)) for w in (1, 2)]
    for p in procs:
        p.start()
    start.set()
    for p in procs:
        p.join(timeout=120)
    assert [p.exitcode for p in procs] == [0, 0]
    problems = []
    while not errors.empty():
        problems.append(errors.get())
    assert problems == []

    cache = RouteCache(path)
    assert cache.integrity_check() == ["ok"]
    keys = cache.keys()
    assert len(keys) == 2 * 150 + 150
    values = cache.get_many(keys)
    assert len(values) == len(keys)  # every row readable
    for w in (1, 2):
        for n in range(150):
            assert values[f"w{w}-{n}"] == {"writer": w, "n": n, "pad": "x" * 500}
    for n in range(150):
        assert values[f"shared-{n}"]["n"] == n and values[f"shared-{n}"]["writer"] in (1, 2)


# ------------------------------------------------------------------------------ corrupt files


def _filled(path: Path, n: int = 300) -> None:
    cache = RouteCache(path)
    cache.put_many({f"k{i}": {"i": i, "pad": "y" * 300} for i in range(n)})


def _rebuilt(path: Path) -> RouteCache:
    with pytest.warns(RouteCacheWarning, match="moved it to"):
        cache = RouteCache(path)
    assert cache.moved_aside is not None and cache.moved_aside.exists()
    assert cache.moved_aside.name.startswith(path.name + ".corrupt-")
    assert len(cache) == 0 and cache.integrity_check() == ["ok"]
    cache.put("fresh", {"ok": True})
    assert RouteCache(path).get("fresh") == {"ok": True}
    return cache


def test_garbage_file_is_moved_aside_and_rebuilt(tmp_path: Path) -> None:
    path = tmp_path / "routes.sqlite"
    garbage = np.random.default_rng(5).bytes(10_000)
    path.write_bytes(garbage)
    cache = _rebuilt(path)
    assert cache.moved_aside is not None and cache.moved_aside.read_bytes() == garbage


def test_damaged_pages_are_detected_and_rebuilt(tmp_path: Path) -> None:
    path = tmp_path / "routes.sqlite"
    _filled(path)
    assert not Path(str(path) + "-wal").exists()  # all pages are in the main file
    size = path.stat().st_size
    assert size > 8 * 4096
    with open(path, "r+b") as handle:  # keep the header page, overwrite the rest
        handle.seek(4096)
        handle.write(np.random.default_rng(6).bytes(size - 4096))
    _rebuilt(path)


def test_wrong_schema_version_is_rebuilt(tmp_path: Path) -> None:
    path = tmp_path / "routes.sqlite"
    _filled(path, 3)
    with sqlite3.connect(path) as conn:
        conn.execute(
            "UPDATE meta SET value = ? WHERE name = 'schema_version'",
            (str(CACHE_SCHEMA_VERSION + 1),),
        )
    conn.close()
    _rebuilt(path)


def test_another_database_is_not_taken_for_a_cache(tmp_path: Path) -> None:
    path = tmp_path / "routes.sqlite"
    with sqlite3.connect(path) as conn:
        conn.execute("CREATE TABLE parts (id INTEGER)")
    conn.close()
    _rebuilt(path)


def test_a_value_that_is_not_json_is_a_miss(tmp_path: Path) -> None:
    path = tmp_path / "routes.sqlite"
    RouteCache(path).put("k", {"a": 1})
    with sqlite3.connect(path) as conn:
        conn.execute("UPDATE routes SET value = '{broken' WHERE key = 'k'")
    conn.close()
    cache = RouteCache(path)
    with pytest.warns(RouteCacheWarning, match="not JSON"):
        assert cache.get("k") is None
    assert cache.stats().misses == 1


def _opener(path: str, start: Any, errors: Any) -> None:
    import warnings

    try:
        start.wait(timeout=30)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RouteCacheWarning)
            cache = RouteCache(path, timeout_s=30.0)
        cache.put(f"pid-{mp.current_process().name}", {"ok": True})
    except Exception as exc:
        errors.put(repr(exc))


def test_processes_opening_a_corrupt_file_at_once_rebuild_it_once(tmp_path: Path) -> None:
    path = tmp_path / "routes.sqlite"
    path.write_bytes(b"not a database at all" * 100)
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    start = ctx.Event()
    errors = ctx.Queue()
    procs = [
        ctx.Process(target=_opener, args=(str(path), start, errors), name=f"p{i}") for i in range(3)
    ]
    for p in procs:
        p.start()
    start.set()
    for p in procs:
        p.join(timeout=60)
    assert [p.exitcode for p in procs] == [0, 0, 0]
    assert errors.empty()
    moved = sorted(tmp_path.glob("routes.sqlite.corrupt-*"))
    assert len(moved) == 1  # one process repaired it; the others found a sound cache
    cache = RouteCache(path)
    assert cache.keys() == ["pid-p0", "pid-p1", "pid-p2"]
    assert cache.integrity_check() == ["ok"]
