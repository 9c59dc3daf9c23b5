"""Bounded Levenberg-Marquardt against scipy's bounded trust-region solver and a closed form."""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from planner.search.box_lm import box_least_squares


def test_an_exponential_fit_with_a_bound_that_holds_matches_scipy() -> None:
    """y = a exp(b t) + c fitted to noisy samples with b bounded below its free optimum: the
    same fit as scipy's ``trf`` (an independent solver), the bound active."""
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 2.0, 40)
    y = 1.5 * np.exp(-1.3 * t) + 0.2 + 0.01 * rng.standard_normal(t.size)

    def residuals(v: np.ndarray) -> np.ndarray:
        return v[0] * np.exp(v[1] * t) + v[2] - y

    def jacobian(v: np.ndarray) -> np.ndarray:
        e = np.exp(v[1] * t)
        return np.column_stack([e, v[0] * t * e, np.ones_like(t)])

    lower, upper = np.array([0.0, -1.0, -1.0]), np.array([5.0, 0.0, 1.0])
    x0 = np.array([1.0, -0.5, 0.0])
    ours = box_least_squares(residuals, jacobian, x0, lower, upper, tol=1e-10)
    ref = least_squares(
        residuals, x0, jac=jacobian, bounds=(lower, upper), ftol=1e-12, xtol=1e-12, gtol=1e-12
    )
    assert ours.success
    assert ours.x[1] == -1.0  # held at its bound
    np.testing.assert_allclose(ours.x, ref.x, atol=1e-6)
    assert ours.cost <= ref.cost + 1e-12


def test_a_linear_problem_inside_the_box_is_solved_exactly() -> None:
    """A linear least-squares problem whose solution lies inside the box: the normal
    equations' solution (closed form)."""
    rng = np.random.default_rng(3)
    a = rng.standard_normal((30, 5))
    b = rng.standard_normal(30)
    exact = np.linalg.lstsq(a, b, rcond=None)[0]
    fit = box_least_squares(
        lambda v: a @ v - b, lambda v: a, np.zeros(5), np.full(5, -10.0), np.full(5, 10.0)
    )
    assert fit.success
    np.testing.assert_allclose(fit.x, exact, atol=1e-6)
