"""Meeting the start and arrival headings by moving the lead positions, not the interval times.

A rest-to-rest clamped spline leaves along its first acceleration 2 d₁ ∝ 3 Δ₀ / t₀ − v₁ and
arrives against its last one (∝ 3 Δ_{m−1} / t_{m−1} − v_{m−1}), where the knot velocities v solve
a linear system whose right-hand side is linear in the passing positions. For fixed interval times
both directions are therefore linear in the positions, and so is the heading error in the
direction form of docs/model.md (d_x sin θ − d_y cos θ = 0). Sliding the first interior position p₁
across the start heading and the last one p_{m−1} across the arrival heading is a 2 × 2 linear
solve that meets both headings exactly at the given times: the times stay as the speed profile
set them (the start point of the minimum-time solve), and the path moves by centimetres.

Meeting the heading is not enough for a car-like vehicle. Near a rest point the cubic is
x ≈ d τ² + e τ³, whose curvature κ ≈ ¾ (d × e) / (|d|³ τ) grows without bound as τ → 0: the
start-up needs a steering angle of about L κ at the creep speed, often several times δ_max. With
the second lead position also sliding across the heading, e is made parallel to d as well (a 4 × 4
solve with both ends): the spline then leaves and arrives with zero curvature, as a vehicle that
starts and stops with straight wheels does.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.errors import TrajectoryInputError
from planner.timing.trajectory import Trajectory, knot_velocities


def end_directions(
    points: NDArray[np.float64], durations: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Direction the spline starts moving in (2 d₁) and arrives in (minus the last acceleration)."""
    return _directions(Trajectory.from_points(points, durations))


def _directions(traj: Trajectory) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    start = 2.0 * np.array([traj.coeffs_x[0, 2], traj.coeffs_y[0, 2]])
    h = float(traj.durations[-1])
    cx, cy = traj.coeffs_x[-1], traj.coeffs_y[-1]
    arrive = -np.array([2.0 * cx[2] + 6.0 * cx[3] * h, 2.0 * cy[2] + 6.0 * cy[3] * h])
    return start, arrive


def end_jerks(
    points: NDArray[np.float64], durations: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The cubic coefficients e of the first and of the last interval (x and y)."""
    return _jerks(Trajectory.from_points(points, durations))


def _jerks(traj: Trajectory) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return (
        np.array([traj.coeffs_x[0, 3], traj.coeffs_y[0, 3]]),
        np.array([traj.coeffs_x[-1, 3], traj.coeffs_y[-1, 3]]),
    )


def _cross(u: NDArray[np.float64], heading: float) -> NDArray[np.float64]:
    """u × the heading's direction, per row of u (k, 2): zero where u points along it."""
    return u[:, 0] * math.sin(heading) - u[:, 1] * math.cos(heading)


def _end_errors(
    stack: NDArray[np.float64],
    durations: NDArray[np.float64],
    start_heading: float,
    goal_heading: float | None,
    flat: bool,
) -> NDArray[np.float64]:
    """Cross products of the end directions (and end jerks) with the headings, zero when met,
    for each point set of ``stack`` (k, m+1, 2): (k, number of errors).

    The spline's knot velocities of every point set in one banded solve
    (:func:`planner.timing.trajectory.knot_velocities`), and only the first and last
    intervals' coefficients, with the arithmetic of :meth:`Trajectory.from_points`.
    """
    m = stack.shape[1] - 1
    h = durations
    v = knot_velocities(stack, h)
    slope = np.diff(stack, axis=1) / h[None, :, None]  # (k, m, 2)

    def coefficients(j: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        hh = h[j : j + 1, None]  # (1, 1): the spline's array arithmetic, not a scalar's
        d = (3.0 * slope[:, j] - 2.0 * v[:, j] - v[:, j + 1]) / hh
        e = (v[:, j] + v[:, j + 1] - 2.0 * slope[:, j]) / hh**2
        return d, e

    d0, e0 = coefficients(0)
    out = [_cross(2.0 * d0, start_heading)]
    if flat:
        out.append(_cross(e0, start_heading))
    if goal_heading is not None:
        dl, el = coefficients(m - 1)
        hl = h[-1]
        out.append(_cross(-(2.0 * dl + 6.0 * el * hl), goal_heading))
        if flat:
            out.append(_cross(el, goal_heading))
    return np.column_stack(out)


def meet_headings(
    points: NDArray[np.float64],
    durations: NDArray[np.float64],
    start_heading: float,
    goal_heading: float | None,
    flat: bool = True,
) -> NDArray[np.float64]:
    """``points`` with the lead positions moved so that the spline meets both headings.

    p₁ moves across the start heading, p_{m−1} across the arrival heading (with two intervals the
    single interior point moves in the plane). With ``flat``, p₂ and p_{m−2} move across them too
    and the spline leaves and arrives with zero curvature (needs m ≥ 3 without a goal heading,
    m ≥ 5 with one). The end directions then point along the start
    heading and against the arrival heading, provided they did roughly so before (a lead that
    points backwards cannot be fixed by a sideways move: check with :func:`end_directions`).

    Parameters
    ----------
    points : ndarray, shape (m+1, 2)
        Passing positions (m), m ≥ 2.
    durations : ndarray, shape (m,)
        Interval times (s), kept.
    start_heading : float
        Heading at the start (rad).
    goal_heading : float or None
        Arrival heading (rad), or None (then only the start's leads move).
    flat : bool
        Also zero curvature at both ends (see the module docstring).

    Raises
    ------
    TrajectoryInputError
        Too few intervals, or lead moves that cannot change the errors (a singular system).
    """
    p = np.array(points, dtype=float)
    t = np.asarray(durations, dtype=float)
    m = p.shape[0] - 1
    need = (5 if goal_heading is not None else 3) if flat else 2
    if m < need:
        raise TrajectoryInputError(f"meeting the headings needs at least {need} intervals, got {m}")
    moves: list[tuple[int, NDArray[np.float64]]] = []
    across_start = np.array([-math.sin(start_heading), math.cos(start_heading)])
    moves.append((1, across_start))
    if flat:
        moves.append((2, across_start))
    if goal_heading is not None:
        if m == 2:
            moves = [(1, np.array([1.0, 0.0])), (1, np.array([0.0, 1.0]))]
        else:
            across_goal = np.array([-math.sin(goal_heading), math.cos(goal_heading)])
            moves.append((m - 1, across_goal))
            if flat:
                moves.append((m - 2, across_goal))
    stack = np.repeat(p[None], len(moves) + 1, axis=0)
    for c, (i, u) in enumerate(moves):  # exact columns: the errors are linear in the points
        stack[c + 1, i] += u
    errors = _end_errors(stack, t, start_heading, goal_heading, flat)
    base = errors[0]
    jac = (errors[1:] - base).T
    if np.linalg.cond(jac) > 1e12:
        raise TrajectoryInputError("the lead positions cannot change the heading errors")
    step = np.linalg.solve(jac, -base)
    for c, (i, u) in enumerate(moves):
        p[i] += step[c] * u
    return p
