"""The SQP whose QPs hold only the rows near their limits: the optimum of the problem of all
rows, against a closed form and against CasADi's ``sqpmethod`` on a route."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from planner import rbk
from planner.timing import check_feasibility
from planner.timing.min_time import solve_min_time
from planner.timing.screened_sqp import ScreenedSQP
from planner.timing.settings import PlannerSettings


def test_many_rows_far_from_their_limits_leave_the_optimum_of_all_rows() -> None:
    """min −x − 2y on the unit disc, given as the disc and 400 of its tangents (all but a few
    far from active at the optimum): the optimum is (1, 2)/√5, with a QP of a few rows."""
    z = ca.MX.sym("z", 2)
    p = ca.MX.sym("p", 0)
    angles = np.linspace(0.0, 2.0 * math.pi, 400, endpoint=False)
    normals = ca.DM(np.column_stack([np.cos(angles), np.sin(angles)]))
    g = ca.vertcat(ca.sumsqr(z) - 1.0, ca.mtimes(normals, z) - 1.0)
    f = -z[0] - 2.0 * z[1]
    fg = ca.Function("fg", [z, p], [f, g])
    jac_fg = ca.Function("jac_fg", [z, p], [f, ca.gradient(f, z), g, ca.jacobian(g, z)])
    sqp = ScreenedSQP(fg, jac_fg, 50, 1e-10, 1e-8, 20, 1e-14)
    lbg, ubg = np.full(401, -np.inf), np.zeros(401)
    sol = sqp(np.array([0.1, 0.0]), np.zeros(0), np.full(2, -5.0), np.full(2, 5.0), lbg, ubg)
    assert sqp.stats()["success"], sqp.stats()
    np.testing.assert_allclose(sol["x"], np.array([1.0, 2.0]) / math.sqrt(5.0), atol=1e-7)
    assert np.max(sol["g"]) <= 1e-9
    assert max(sqp.last.qp_rows) < 200  # of 401: the rows near the path of iterates


def test_a_route_comes_out_as_with_casadis_sqpmethod(monkeypatch: pytest.MonkeyPatch) -> None:
    """A quarter circle of 8 m radius between straights, at 500 kg: the screened SQP's
    route time is ``sqpmethod``'s (an independent implementation of the same SQP, every row in
    every QP) to 1e-4, and both routes pass the dense check."""
    vehicle = rbk().with_payload(500.0)
    straight = np.column_stack([np.linspace(-6.0, 0.0, 4), np.zeros(4)])
    angles = np.linspace(0.0, 0.5 * math.pi, 5)[1:]
    arc = np.column_stack([8.0 * np.sin(angles), 8.0 - 8.0 * np.cos(angles)])
    exit_ = np.column_stack([np.full(3, 8.0), 8.0 + np.linspace(2.0, 6.0, 3)])
    points = np.vstack([straight, arc, exit_])

    def solve() -> float:
        r = solve_min_time(
            points,
            vehicle,
            start_heading=0.0,
            goal_heading=0.5 * math.pi,
            settings=PlannerSettings(),
        )
        assert r.ok and r.trajectory is not None
        feas = check_feasibility(
            r.trajectory, vehicle, start_heading=0.0, goal_heading=0.5 * math.pi
        )
        assert feas.feasible, feas.violated()
        return r.total_time

    screened = solve()
    spec = PlannerSettings.solver_spec
    monkeypatch.setattr(
        PlannerSettings, "solver_spec", lambda self: replace(spec(self), screened=False)
    )
    reference = solve()
    assert screened == pytest.approx(reference, rel=1e-4)


def test_a_variable_held_by_its_bounds_stays_and_leaves_the_others_optimum() -> None:
    """The disc problem with a third variable held at 0.3 by its bounds (it enters the disc
    row): the optimum of the other two on the disc of radius √(1 − 0.09), closed form."""
    z = ca.MX.sym("z", 3)
    p = ca.MX.sym("p", 0)
    g = ca.sumsqr(z) - 1.0
    f = -z[0] - 2.0 * z[1] + z[2]
    fg = ca.Function("fg", [z, p], [f, g])
    jac_fg = ca.Function("jac_fg", [z, p], [f, ca.gradient(f, z), g, ca.jacobian(g, z)])
    sqp = ScreenedSQP(fg, jac_fg, 50, 1e-10, 1e-8, 20, 1e-14)
    lbx, ubx = np.array([-5.0, -5.0, 0.3]), np.array([5.0, 5.0, 0.3])
    sol = sqp(np.array([0.1, 0.0, 0.3]), np.zeros(0), lbx, ubx, np.full(1, -np.inf), np.zeros(1))
    assert sqp.stats()["success"], sqp.stats()
    radius = math.sqrt(1.0 - 0.09)
    np.testing.assert_allclose(
        sol["x"], [radius / math.sqrt(5.0), 2.0 * radius / math.sqrt(5.0), 0.3], atol=1e-7
    )


def test_the_jacobians_factors_give_the_assembled_jacobian() -> None:
    """The chain rule's factors (the screened SQP's Jacobian) against the Jacobian CasADi
    assembles for sqpmethod, on a 16-interval problem with moved positions: its rows, J·dx and
    Jᵀλ, to rounding."""
    from planner.timing.guess import base_samples
    from planner.timing.min_time_model import SolverSpec, build_solver, parameter_vector
    from planner.timing.nlp_rows import vehicle_vector

    m, k = 16, 12
    built = build_solver(m, k, True, SolverSpec(), move=True)
    assert built.screened is not None
    s = np.linspace(0.0, 1.0, m + 1)
    points = np.column_stack([40.0 * s, 6.0 * np.sin(math.pi * s)])
    normals = np.column_stack([np.zeros(m - 1), np.ones(m - 1)])
    par = parameter_vector(
        points,
        vehicle_vector(rbk(), 8.0),
        0.3,
        -0.3,
        0.2,
        base_samples(m, k),
        30.0,
        normals=normals,
    )
    rng = np.random.default_rng(5)
    p = np.concatenate([par, rng.uniform(0.6, 1.2, m)])
    x = np.concatenate([0.1 * rng.standard_normal(m), 0.2 * rng.standard_normal(m - 1)])
    _, _, g, factored = built.screened._jac(x, p)
    assembled = np.array(built.solver.get_function("nlp_jac_fg")(x, p)[3])
    scale = np.max(np.abs(assembled))
    idx = np.arange(g.size)
    np.testing.assert_allclose(factored.take(idx), assembled, atol=1e-12 * scale)
    dx, lam = rng.standard_normal(x.size), rng.standard_normal(g.size)
    np.testing.assert_allclose(factored.dot(dx), assembled @ dx, atol=1e-10 * scale)
    np.testing.assert_allclose(factored.tdot(lam), assembled.T @ lam, atol=1e-10 * scale)
