"""The SQP's row function compiled to machine code: the same values and the same routes as
CasADi's virtual machine."""

from pathlib import Path

import numpy as np
import pytest

from fleet.layout import load_layout
from planner import plan_route, rbk
from planner.geometry import check_trajectory
from planner.timing import check_feasibility, compiled, min_time_model, nlp_blocks
from planner.timing.nlp_rows import N_VEHICLE

CELL = Path(__file__).resolve().parents[2] / "layouts" / "fmc-cell.yaml"

pytestmark = pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler")


def test_the_compiled_row_function_gives_the_virtual_machines_values_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    for k in (1, 12):
        fn = nlp_blocks.interval_function(k)
        machine = compiled.compiled(fn)
        assert machine is not None
        for _ in range(50):
            args = [
                rng.normal(0.0, 2.0, 6),
                rng.uniform(0.0, 0.1),
                rng.uniform(0.5, 3.0),
                np.sort(rng.uniform(0.0, 1.0, k)),
                rng.uniform(1.0, 9.0, k),
                np.concatenate([rng.uniform(0.5, 2.0, N_VEHICLE), [0.2]]),
            ]
            for vm, mc in zip(fn(*args), machine(*args), strict=True):
                assert np.array_equal(np.array(vm), np.array(mc))


def test_a_route_timed_with_the_compiled_rows_is_the_virtual_machines_route(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The same pair planned with the compiled rows and with CasADi's virtual machine (the
    solvers built again): every interval time and passing position equal; the route passes the
    dense checks."""
    layout = load_layout(CELL)
    vehicle = rbk().with_payload(500.0)
    a, b = "M6-in", "M6-out"
    world = layout.route_world(a, b, rbk())
    start, goal = layout.stations[a].pose, layout.stations[b].pose

    def plan() -> tuple[np.ndarray, np.ndarray]:
        min_time_model._SOLVERS.clear()
        traj = plan_route(world, vehicle, start, goal, base_world=layout.world()).require()
        return traj.durations, traj.points

    fast = plan()
    monkeypatch.setenv("FLEET_COMPILE", "0")
    compiled.compiled.cache_clear()
    slow = plan()
    compiled.compiled.cache_clear()
    min_time_model._SOLVERS.clear()
    assert np.array_equal(fast[0], slow[0]) and np.array_equal(fast[1], slow[1])
    traj = plan_route(world, vehicle, start, goal, base_world=layout.world()).require()
    feas = check_feasibility(traj, vehicle, start_heading=start[2], goal_heading=goal[2])
    assert feas.feasible, feas.violated()
    assert not check_trajectory(world, vehicle, traj).collides
