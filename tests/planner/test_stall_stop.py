"""The SQP's stall stop: a feasible run whose objective no longer moves ends."""

import casadi as ca
import numpy as np

from planner.timing.stall_stop import StallStop


def _iterate(stop: StallStop, f: float, g: list[float]) -> int:
    names = [str(n) for n in ca.nlpsol_out()]
    sizes = {"x": 2, "f": 1, "g": len(g), "lam_x": 2, "lam_g": len(g), "lam_p": 3}
    args = [ca.DM.zeros(sizes[n], 1) for n in names]
    args[names.index("f")] = ca.DM(f)
    args[names.index("g")] = ca.DM(g)
    return int(stop.eval(args)[0])


def test_stops_after_the_window_of_feasible_iterates_that_barely_move() -> None:
    stop = StallStop("t", 2, np.array([-np.inf, 0.0]), np.zeros(2), 3, rel_tol=1e-6, window=3)
    # progress of 1e-3 per iteration: never stops
    assert [_iterate(stop, 1.0 - 1e-3 * i, [-0.5, 0.0]) for i in range(6)] == [0] * 6
    stop.reset()
    # flat to 1e-7 per iteration: the fourth iterate closes a window of three
    out = [_iterate(stop, 0.9 - 1e-7 * i, [-0.5, 0.0]) for i in range(5)]
    assert out == [0, 0, 0, 1, 1] and stop.stopped


def test_an_infeasible_iterate_restarts_the_window() -> None:
    stop = StallStop("t", 2, np.array([-np.inf, 0.0]), np.zeros(2), 3, rel_tol=1e-6, window=2)
    assert _iterate(stop, 0.9, [-0.5, 0.0]) == 0
    assert _iterate(stop, 0.9, [0.01, 0.0]) == 0  # a row over by 1e-2 (> 1e-4)
    assert _iterate(stop, 0.9, [-0.5, -0.02]) == 0  # under its lower bound
    assert _iterate(stop, 0.9, [-0.5, 0.0]) == 0
    assert _iterate(stop, 0.9, [-0.5, 0.0]) == 0
    assert _iterate(stop, 0.9, [-0.5, 0.0]) == 1
    stop.reset()
    assert not stop.stopped and _iterate(stop, 0.9, [-0.5, 0.0]) == 0
