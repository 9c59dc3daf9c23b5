"""Corners widened: passing positions moved into the free corridor before the timing.

Positions on a lattice path follow its arcs, and the spline through sparse positions on an arc
bends tighter than the arc (it overshoots between them), so the friction circles cap the corner
speeds below what the path itself allows. Here the interior positions move, each within the room
the distance grid leaves the body there, to the places that make the polyline through them as
straight as that room allows: the least squares of its second differences (a discrete ∫κ² ds),
with a small pull back to the path, bounded by a box per position. The corners widen, the
straights stay straight (their second differences are already zero), and the timing stage then
times the moved positions like any others (the collision check of the timed spline decides, as
for every route).

A bounded linear least squares per coordinate, solved as the QP of its normal equations by
DAQP (the pull back makes the Hessian positive definite): deterministic, tens of microseconds
for the 20-60 positions of a route (SciPy's ``lsq_linear``, bounded-variable least squares in
Python loops, took 2.4 ms a coordinate), where moving the positions inside the minimum-time NLP
(:mod:`planner.timing.move_points`) costs a second SQP.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import daqp
import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.search.lattice import LatticePath

#: Weight of the pull back to the path's positions (against the squared second differences,
#: which are about κ² times the spacing): small, it only picks one of equally straight answers.
PULL_WEIGHT = 1e-3


def widened_corners(
    path: LatticePath,
    arcs: NDArray[np.float64],
    positions: NDArray[np.float64],
    room_m: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    fixed_end_m: float,
) -> NDArray[np.float64]:
    """``positions`` (n, 2, at arc lengths ``arcs`` of ``path``), the interior ones moved to
    widen the corners.

    Parameters
    ----------
    room_m : callable
        Poses (k, 3: x, y, heading of the path) → radius (m, ≥ 0) of the disc each position may
        move within (a box inscribed in it bounds the move).
    fixed_end_m : float
        Positions within this arc length of either end stay put: the leads that make the spline
        leave and arrive along the headings.
    """
    a = np.asarray(arcs, dtype=float)
    n = positions.shape[0]
    free = np.flatnonzero((a > fixed_end_m) & (a < path.length_m - fixed_end_m))
    free = free[(free > 0) & (free < n - 1)]
    if n < 5 or free.size == 0:
        return positions
    heading = np.interp(a[free], path.arc_m, np.unwrap(path.poses[:, 2]))
    room = np.maximum(np.asarray(room_m(np.column_stack([positions[free], heading])), float), 0.0)
    half = room / math.sqrt(2.0)
    movable = half > 1e-6
    if not np.any(movable):
        return positions
    free, half = free[movable], half[movable]
    second = _second_differences(np.maximum(np.diff(a), 1e-3))
    design = np.vstack([second[:, free], math.sqrt(PULL_WEIGHT) * np.eye(free.size)])
    hess = design.T @ design
    no_rows = np.zeros((0, free.size))
    plain = np.zeros(free.size, dtype=np.int32)
    out = positions.copy()
    for c in range(2):
        target = np.concatenate([-second @ positions[:, c], np.zeros(free.size)])
        x, _, flag, _ = daqp.solve(hess, -design.T @ target, no_rows, half, -half, plain)
        if flag < 1:
            raise PlannerError(f"corner widening: DAQP found no bounded least squares ({flag})")
        out[free, c] += np.clip(x, -half, half)
    return out


def _second_differences(h: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n-2, n) matrix of the slope changes at the interior positions, each weighted by
    1/√(mean spacing) so that its square sums to about ∫κ² ds."""
    n = h.size + 1
    rows = np.arange(n - 2)
    w = 1.0 / np.sqrt(0.5 * (h[:-1] + h[1:]))
    out = np.zeros((n - 2, n))
    out[rows, rows] = w / h[:-1]
    out[rows, rows + 1] = -w * (1.0 / h[:-1] + 1.0 / h[1:])
    out[rows, rows + 2] = w / h[1:]
    return out
