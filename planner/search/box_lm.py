"""Levenberg-Marquardt for small dense least-squares problems with bounds on the unknowns.

The eased path's fit (:mod:`planner.search.eased_path`) has 50-130 unknowns and a dense
Jacobian that costs a quarter of a millisecond. scipy's bounded trust-region solver (``trf``)
reached its optimum in about ten evaluations there, but spent three quarters of each fit in its
own iteration (12-15 ms of a fit whose residuals and Jacobians took 2.5 ms, measured on the
paper site's routes); ``lm`` takes no bounds. This is the textbook method with Marquardt's
scaling: a damped Gauss-Newton step on the normal equations of the unknowns that are not held
at a bound (an unknown at a bound whose gradient points outwards stays there), projected onto
the box, accepted when it lowers the cost; scipy's stopping rules (relative cost change, step,
scaled gradient).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class BoxFit:
    """The result: unknowns, cost ½‖r‖², evaluations and whether a stopping rule was met."""

    x: Vector
    cost: float
    evaluations: int
    success: bool


def box_least_squares(
    residuals: Callable[[Vector], Vector],
    jacobian: Callable[[Vector], NDArray[np.float64]],
    x0: Vector,
    lower: Vector,
    upper: Vector,
    tol: float = 1e-6,
    max_evaluations: int = 200,
) -> BoxFit:
    """Minimise ½‖residuals(x)‖² over lower ≤ x ≤ upper from ``x0`` (clipped into the box).

    Stops when the cost falls by less than ``tol`` of itself in an accepted step, the step is
    under ``tol`` (relative to ‖x‖ + tol), or the largest scaled gradient of the free unknowns
    is under ``tol``; ``success`` is False when ``max_evaluations`` residual evaluations ran
    out first.
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    r = residuals(x)
    cost = 0.5 * float(r @ r)
    evaluations = 1
    jac = jacobian(x)
    damping, grow = 1e-3, 2.0  # damping relative to the diagonal (Marquardt's scaling)
    while evaluations < max_evaluations:
        grad = jac.T @ r
        normal = jac.T @ jac
        scale = np.maximum(np.diag(normal), 1e-12)
        held = ((x <= lower) & (grad > 0.0)) | ((x >= upper) & (grad < 0.0))
        free = ~held
        if float(np.max(np.abs(grad[free]) / np.sqrt(scale[free]), initial=0.0)) < tol * max(
            np.sqrt(2.0 * cost), 1e-300
        ):
            return BoxFit(x, cost, evaluations, True)
        step = _step_in_box(normal, grad, scale, damping, x, lower, upper, held)
        r_new = residuals(x + step)
        evaluations += 1
        cost_new = 0.5 * float(r_new @ r_new)
        # Nielsen's damping update from the gain ratio (actual over predicted fall)
        predicted = -float(grad @ step) - 0.5 * float(step @ normal @ step)
        gain = (cost - cost_new) / predicted if predicted > 0.0 else -1.0
        small_step = float(np.linalg.norm(step)) < tol * (tol + float(np.linalg.norm(x)))
        if np.isfinite(cost_new) and cost_new < cost and gain > 0.0:
            small_fall = cost - cost_new < tol * cost
            x, r, cost = x + step, r_new, cost_new
            if small_step or small_fall:
                return BoxFit(x, cost, evaluations, True)
            jac = jacobian(x)
            damping *= max(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3)
            grow = 2.0
        else:
            if small_step:
                return BoxFit(x, cost, evaluations, True)  # no smaller step lowers the cost
            damping *= grow
            grow *= 2.0
    return BoxFit(x, cost, evaluations, False)


def _step_in_box(
    normal: NDArray[np.float64],
    grad: Vector,
    scale: Vector,
    damping: float,
    x: Vector,
    lower: Vector,
    upper: Vector,
    held: NDArray[np.bool_],
) -> Vector:
    """The damped Gauss-Newton step of the unknowns not held, where one would leave the box
    held at the bound it crosses and the step of the others solved again."""
    held = held.copy()
    step = np.zeros_like(x)
    for _ in range(x.size):
        free = ~held
        step = np.zeros_like(x)
        a = normal[np.ix_(free, free)] + damping * np.diag(scale[free])
        # the held unknowns move to their bounds: their share of the gradient on the others
        step[held] = np.where(grad[held] > 0.0, lower[held], upper[held]) - x[held]
        rhs = -grad[free] - normal[np.ix_(free, held)] @ step[held]
        step[free] = np.linalg.solve(a, rhs)
        out = free & ((x + step < lower) | (x + step > upper))
        if not out.any():
            return step
        held |= out
        grad = np.where(out, np.where(x + step < lower, 1.0, -1.0), grad)
    return np.clip(x + step, lower, upper) - x
