"""The route pipeline on the default cell: routes that used to crawl, reproducibility, bad docks.

Every route is checked with the dense feasibility check (creep rule of docs/model.md: below 0.2 m/s
only within the first and last 0.3 m) and the dense collision check, and its time is compared
with the lower bound of docs/model.md.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fleet.layout import load_layout
from planner import plan_route, rbk
from planner.errors import PlannerError
from planner.geometry import PolygonObstacle, World, check_trajectory
from planner.search.lattice_types import LatticePath
from planner.search.lower_bound import lower_bound
from planner.search.pipeline import PipelineSettings, _seed
from planner.search.route import RouteSettings
from planner.timing import check_feasibility

ROOT = Path(__file__).resolve().parents[2]
CELL = ROOT / "layouts" / "fmc-cell.yaml"

# Routes of the default cell that used to pass their bends below the creep speed, 4-8x too slow
# (route times then: 98.0, 108.8, 62.1 and 63.2 s).
CRAWLED = [
    ("load", "M1-in", 120.0, 98.0),
    ("M6-in", "M6-out", 500.0, 108.8),
    ("park-1", "M1-out", 0.0, 62.1),
    ("park-5", "M5-out", 0.0, 63.2),
]


def _assert_passes_the_dense_checks(traj, world, vehicle, start, goal) -> None:
    """The dense feasibility check with the creep rule, the dense collision check, and a time
    not below the lower bound of docs/model.md."""
    feas = check_feasibility(
        traj, vehicle, start_heading=start[2], goal_heading=goal[2], zones=world.zone_map
    )
    assert feas.feasible, feas.violated()
    assert feas.worst["creep"] <= 1.0
    assert not check_trajectory(world, vehicle, traj).collides
    assert lower_bound(world, vehicle, start[:2], goal[:2]).time_s <= traj.total_time


def _plan_and_check(layout_path: Path, a: str, b: str, kg: float) -> None:
    """Plan a -> b of a shipped layout with ``kg`` on board and check the route densely. The
    budgets in expansions and iterations decide; the wall-time safety net is set far out of
    reach, so a busy machine cannot fail the test."""
    layout = load_layout(layout_path)
    vehicle = rbk().with_payload(kg)
    world = layout.route_world(a, b, rbk())
    start, goal = layout.stations[a].pose, layout.stations[b].pose
    settings = RouteSettings(time_limit_s=3600.0)
    r = plan_route(world, vehicle, start, goal, settings=settings, base_world=layout.world())
    assert r.ok, r.message
    _assert_passes_the_dense_checks(r.require(), world, vehicle, start, goal)


@pytest.mark.parametrize(
    ("a", "b", "kg", "crawled_s"), CRAWLED, ids=[f"{a}-{b}" for a, b, _, _ in CRAWLED]
)
def test_routes_that_crawled_now_pass_the_creep_rule(
    a: str, b: str, kg: float, crawled_s: float
) -> None:
    # on the cell they crawled in: without the speed zones it has since
    layout = load_layout(CELL).without_zones()
    vehicle = rbk().with_payload(kg)
    world = layout.route_world(a, b, rbk())
    start, goal = layout.stations[a].pose, layout.stations[b].pose
    r = plan_route(world, vehicle, start, goal)
    assert r.ok, r.message
    traj = r.require()
    _assert_passes_the_dense_checks(traj, world, vehicle, start, goal)
    assert traj.total_time < crawled_s / 3.0


_PLAN = """
import json, sys
from fleet.layout import load_layout
from planner import plan_route, rbk
from planner.search.route import prepare_goals
from planner.timing.min_time import build_solvers
layout = load_layout(sys.argv[1])
items = sys.argv[2:]
if items[0] == "--prepared":  # the per-layout stage and every solver first
    items = items[1:]
    prepare_goals(layout.world(), rbk(), [s.pose for _, s in sorted(layout.stations.items())])
    build_solvers()
out = []
for item in items:
    a, b, kg = item.split(":")
    world = layout.route_world(a, b, rbk())
    r = plan_route(world, rbk().with_payload(float(kg)), layout.stations[a].pose,
                   layout.stations[b].pose, base_world=layout.world())
    t = r.require()
    out.append({"pair": item, "points": t.points.tolist(), "durations": t.durations.tolist()})
print(json.dumps(sorted(out, key=lambda d: d["pair"])))
"""


def test_same_route_in_two_processes_two_orders_and_with_the_layout_stage_first() -> None:
    # Pairs sharing a goal share its cached heuristics in a process: whichever asks first, the
    # same route (they were once built from the asking pair's own keep-outs); and the same
    # where the per-layout stage computed them ahead and the solvers were built beforehand.
    pairs = ["M2-in:charge-2:0", "M4-in:charge-2:0", "load:M2-in:250", "M1-in:M2-in:0"]
    runs = []
    for order in (pairs, pairs[::-1], ["--prepared", *pairs]):
        done = subprocess.run(
            [sys.executable, "-c", _PLAN, str(CELL), *order],
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
        )
        runs.append(json.loads(done.stdout))
    assert runs[0] == runs[1] == runs[2]  # bit for bit: floats compare exactly through JSON


def test_a_dock_that_cannot_be_entered_forward_is_an_error_before_any_solve() -> None:
    # A pocket open to the west whose docked heading points west: a forward-only vehicle would
    # have to drive in backwards.
    walls = (
        PolygonObstacle("north", ((20, 12.2), (26, 12.2), (26, 13), (20, 13))),
        PolygonObstacle("south", ((20, 7), (26, 7), (26, 7.8), (20, 7.8))),
        PolygonObstacle("back", ((24.5, 7.8), (26, 7.8), (26, 12.2), (24.5, 12.2))),
    )
    world = World((0.0, 0.0, 40.0, 20.0), walls, clearance_m=0.1)
    goal = (23.0, 10.0, math.pi)
    with pytest.raises(PlannerError, match="cannot be entered driving forward"):
        plan_route(world, rbk(), (5.0, 10.0, 0.0), goal)
    # the same pocket with the heading into it is a route
    assert plan_route(world, rbk(), (5.0, 10.0, 0.0), (22.5, 10.0, 0.0)).ok


def test_moving_the_passing_positions_gives_a_faster_feasible_collision_free_route() -> None:
    """Stage 7 (route_settings.move_points, here on every route): the same pair, the positions
    moved once the times are optimal. The moved route passes both dense checks (run here,
    independently of the pipeline's own: shapely's polygon test), keeps the stations' poses
    and is faster than the fixed-position route by more than noise; the positions did move off
    the fixed route."""
    import numpy as np

    layout = load_layout(CELL)
    vehicle = rbk()
    a, b = "M3-out", "M6-out"
    world = layout.route_world(a, b, vehicle)
    start, goal = layout.stations[a].pose, layout.stations[b].pose
    fixed = plan_route(
        world, vehicle, start, goal, settings=RouteSettings(move_points=False)
    ).require()
    moved = plan_route(world, vehicle, start, goal, settings=RouteSettings(move_above_profile=0.0))
    traj = moved.require()
    feas = check_feasibility(traj, vehicle, start_heading=start[2], goal_heading=goal[2])
    assert feas.feasible, feas.violated()
    assert not check_trajectory(world, vehicle, traj).collides
    assert np.allclose(traj.points[0], start[:2]) and np.allclose(traj.points[-1], goal[:2])
    assert traj.total_time < 0.99 * fixed.total_time
    # some position lies off the fixed route's spline: not a re-timing of the same path
    off = [
        float(np.min(np.hypot(*(fixed.evaluate(fixed.dense_times(0.01)) - p).T)))
        for p in traj.points
    ]
    assert max(off) > 0.02


def _fixed_and_moved(layout, a: str, b: str, moving: RouteSettings):
    """(world, start, goal, fixed-position route, route planned with ``moving``) of a -> b,
    empty."""
    vehicle = rbk()
    world = layout.route_world(a, b, vehicle)
    start, goal = layout.stations[a].pose, layout.stations[b].pose
    base = layout.world()
    fixed = plan_route(
        world, vehicle, start, goal, settings=RouteSettings(move_points=False), base_world=base
    ).require()
    moved = plan_route(world, vehicle, start, goal, settings=moving, base_world=base).require()
    return world, start, goal, fixed, moved


def test_moved_positions_keep_the_speed_zones_limits() -> None:
    """In the zoned cell the moving solve keeps the samples' zone limits: the moved route
    passes the dense check with the zones and the polygon collision test, and is faster than
    the fixed-position route by more than noise (a moving solve timed without the zones was
    refused on most such routes)."""
    layout = load_layout(ROOT / "layouts" / "fmc-cell.yaml")
    vehicle = rbk()
    world, start, goal, fixed, moved = _fixed_and_moved(
        layout, "park-4", "M6-in", RouteSettings(move_above_profile=0.0)
    )
    feas = check_feasibility(
        moved, vehicle, start_heading=start[2], goal_heading=goal[2], zones=world.zone_map
    )
    assert feas.feasible, feas.violated()
    assert not check_trajectory(world, vehicle, moved).collides
    assert moved.total_time < 0.99 * fixed.total_time


@pytest.mark.parametrize(
    ("layout_name", "zones", "a", "b", "share"),
    [("fmc-cell", True, "M2-out", "M3-in", 0.98), ("warehouse", False, "A5-13", "A6-13", 0.95)],
)
def test_a_moved_spline_that_hits_something_is_moved_again_and_keeps_its_gain(
    layout_name: str, zones: bool, a: str, b: str, share: float
) -> None:
    """The moved spline (positions within half the room to the obstacles) hits something:
    M2-out -> M3-in in the zoned cell hits M3 on the way into its dock (as does a spline with
    half that room everywhere); A5-13 -> A6-13 in the warehouse without zones hits a rack
    between positions that have no room (holding positions changes nothing there). Moved again
    with the positions at the ends of the intervals that hit held, then with half the room
    too, each route keeps most of the moving's gain against the fixed-position route, and
    both dense checks (shapely's polygon test) pass."""
    layout = load_layout(ROOT / "layouts" / f"{layout_name}.yaml")
    if not zones:
        layout = layout.without_zones()
    world, start, goal, fixed, moved = _fixed_and_moved(layout, a, b, RouteSettings())
    _assert_passes_the_dense_checks(moved, world, rbk(), start, goal)
    assert moved.total_time < share * fixed.total_time


@pytest.mark.parametrize(
    ("a", "b"), [("M5-out", "unload"), ("charge-2", "M4-out"), ("M2-in", "M1-out")]
)
def test_positions_move_only_where_the_route_is_slower_than_its_paths_profile(
    a: str, b: str
) -> None:
    """By default a route's positions move only where its timed total exceeds the forward-
    backward profile along its lattice path (computed here from the path, with the limits of
    the profile's own module): a route at or under it is the fixed-position route to the bit;
    one over it comes out no slower, and both dense checks pass (shapely's polygon test)."""
    import numpy as np

    from planner.timing.profile import speed_profile

    layout = load_layout(CELL)
    vehicle = rbk()
    world = layout.route_world(a, b, vehicle)
    start, goal = layout.stations[a].pose, layout.stations[b].pose
    fixed = plan_route(world, vehicle, start, goal, settings=RouteSettings(move_points=False))
    auto = plan_route(world, vehicle, start, goal)
    path = fixed.seed_path
    assert path is not None and auto.seed_path is not None
    assert np.array_equal(auto.seed_path.arc_m, path.arc_m)  # the same lattice path
    baseline = speed_profile(path.arc_m, path.curvature, vehicle).total_time_s
    one, two = fixed.require(), auto.require()
    if one.total_time <= baseline:
        assert np.array_equal(two.points, one.points)
        assert np.array_equal(two.durations, one.durations)
    else:
        assert two.total_time <= one.total_time
    feas = check_feasibility(two, vehicle, start_heading=start[2], goal_heading=goal[2])
    assert feas.feasible, feas.violated()
    assert not check_trajectory(world, vehicle, two).collides


def test_a_moved_route_does_not_depend_on_what_the_solvers_ran_before() -> None:
    """The SQP's stall stop keeps a window of its run's iterates: every run starts it afresh.
    Here each cached solver's window is first filled with a flat, feasible history (as a run
    that ended stalled at the same total leaves it); the moved route is the same to the bit."""
    import casadi as ca
    import numpy as np

    from planner.timing import min_time_model

    layout = load_layout(CELL)
    vehicle = rbk()
    a, b = "M3-out", "M6-out"
    world = layout.route_world(a, b, vehicle)
    start, goal = layout.stations[a].pose, layout.stations[b].pose
    settings = RouteSettings(move_above_profile=0.0)
    first = plan_route(world, vehicle, start, goal, settings=settings).require()
    names = [str(n) for n in ca.nlpsol_out()]
    for built in min_time_model._SOLVERS.values():
        args = [ca.DM(0.0) for _ in names]
        args[names.index("f")] = ca.DM(1.0)
        met = np.maximum(np.where(np.isfinite(built.lbg), built.lbg, -np.inf), 0.0)
        args[names.index("g")] = ca.DM(np.minimum(met, built.ubg))
        for _ in range(5):
            built.stall.eval(args)
    again = plan_route(world, vehicle, start, goal, settings=settings).require()
    assert np.array_equal(again.points, first.points)
    assert np.array_equal(again.durations, first.durations)
    feas = check_feasibility(again, vehicle, start_heading=start[2], goal_heading=goal[2])
    assert feas.feasible, feas.violated()


def test_a_bend_that_needs_walking_pace_is_slowed_locally_not_the_whole_route() -> None:
    """Warehouse A3-13 -> A4-13 with 500 kg: its lattice spline has a bend that no uniform time
    scaling passes without the rest of the route crawling below the creep speed; the start
    point is slowed only where rows fail. The route passes the dense checks of docs/model.md."""
    _plan_and_check(ROOT / "layouts" / "warehouse.yaml", "A3-13", "A4-13", 500.0)


def test_a_route_whose_shortcut_path_cannot_be_timed_is_timed_on_the_search_path() -> None:
    """Cell charge-1 -> load with 500 kg: the shortcuts of its lattice path leave a junction the
    spline cannot follow at any time scaling; the search's own path is then timed. The route
    passes the dense checks of docs/model.md."""
    _plan_and_check(CELL, "charge-1", "load", 500.0)


def test_an_edge_dock_entered_on_the_tightest_arc_is_timed_at_the_maximum_payload() -> None:
    """Paper site garage -> ex3-start with 500 kg: ex3-start lies 5 m from the floor's north
    edge facing away from it, so the route enters it on about the tightest arc, which the spline
    passes only slowly; slowed uniformly until that holds, the route crawls below the creep speed
    after the start. The start point is then taken from that uniform slow-down and sped up only
    where it crawls. The route passes the dense checks of docs/model.md."""
    _plan_and_check(ROOT / "layouts" / "paper-site.yaml", "garage", "ex3-start", 500.0)


@pytest.mark.parametrize(("length_m", "spacing_m"), [(20.0, 2.0), (60.0, 3.0), (100.0, 4.0)])
def test_positions_on_a_straight_are_a_twentieth_of_its_length_apart_within_2_and_4_m(
    length_m: float, spacing_m: float
) -> None:
    """Between the leads, a straight path's passing positions lie length / 20 apart (at least
    2 m, at most 4 m: the settings' dense and sparse spacings), to the path's 1 cm samples."""
    arc = np.linspace(0.0, length_m, round(length_m / 0.01) + 1)
    path = LatticePath(
        poses=np.column_stack([arc, np.zeros_like(arc), np.zeros_like(arc)]),
        curvature=np.zeros_like(arc),
        arc_m=arc,
        expansions=0,
        compute_time_s=0.0,
    )
    cfg = PipelineSettings()
    arcs = _seed(path, cfg.spacing_m, cfg.lead_m, cfg)
    inner = np.diff(
        arcs[(arcs >= 2.0 * cfg.lead_m - 1e-9) & (arcs <= length_m - 2.0 * cfg.lead_m + 1e-9)]
    )
    assert inner.size >= 3
    # every gap is the spacing, but for the last one before the lead (at least a third of it)
    assert np.allclose(inner[:-1], spacing_m, atol=0.011)
    assert spacing_m / 3.0 - 0.011 <= inner[-1] <= 4.0 / 3.0 * spacing_m + 0.011
    # the second try's positions (every 2 m) only where the first's were sparser
    dense = _seed(path, cfg.dense_spacing_m, cfg.lead_m, cfg)
    assert np.array_equal(dense, arcs) == (spacing_m == cfg.dense_spacing_m)
