"""Adding passing positions on a spline without changing it: local refinement and size buckets.

A clamped cubic spline is the unique C² piecewise cubic with zero end velocities that passes
through its points at its knot times. The spline S itself is such a function for any finer set of
knots, so inserting the point q = S(τ*) at the time τ* (splitting that interval's time at τ*)
gives exactly the same trajectory. The minimum-time problem of the finer set has more interval
times to move and more samples where the point was inserted: the dense check's failures are
refined there, from the last optimum, without changing the route anywhere else.

The same insertion pads a problem up to a size bucket (:func:`bucket_size`), so that one built
solver serves every problem of nearby size and a process builds few.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.timing.trajectory import Trajectory

#: Interval counts the solver is built for (a problem is padded to the next one).
BUCKETS = (1, 2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 20, 24, 28, 32, 40, 48, 56, 64)


def bucket_size(m: int) -> int:
    """The smallest bucket ≥ m (multiples of 16 beyond the table)."""
    for b in BUCKETS:
        if b >= m:
            return b
    return -(-m // 16) * 16


def split_at_times(
    traj: Trajectory, times: NDArray[np.float64], min_piece_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points and durations of ``traj`` with a knot inserted at each of ``times`` (s).

    A time closer than ``min_piece_s`` to a knot splits its interval in the middle instead (the
    samples there become twice as dense), or nothing if that piece would be shorter too. The
    spline of the returned points and durations is ``traj``.
    """
    knots = list(traj.knot_times)
    for t in sorted(float(x) for x in np.asarray(times, dtype=float).ravel()):
        if min(abs(t - k) for k in knots) < min_piece_s:
            j = int(np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2))
            t = 0.5 * (knots[j] + knots[j + 1])
            if knots[j + 1] - knots[j] < 2.0 * min_piece_s:
                continue
        knots.append(t)
        knots.sort()
    knots_a = np.array(knots)
    points = traj.evaluate(knots_a)
    points[0], points[-1] = traj.points[0], traj.points[-1]
    # Old knots keep their exact positions (evaluation rounds them by an ulp or so).
    for i, k in enumerate(traj.knot_times):
        points[int(np.searchsorted(knots_a, k))] = traj.points[i]
    return points, np.diff(knots_a)


def padded_to(
    points: NDArray[np.float64], durations: NDArray[np.float64], m: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The same spline with ``m`` intervals: the longest intervals halved in time, one by one.

    The first and the last interval are split only when nothing else is left: the start-up and
    the stop (below the creep speed) lie within them.
    """
    pts, dur = np.asarray(points, dtype=float), np.asarray(durations, dtype=float)
    while dur.size < m:
        traj = Trajectory.from_points(pts, dur)
        inner = dur.copy()
        if inner.size > 2:
            inner[0] = inner[-1] = -1.0
        j = int(np.argmax(inner))
        pts, dur = split_at_times(traj, np.array([traj.knot_times[j] + 0.5 * dur[j]]), 0.0)
    return pts, dur


def violation_split_times(
    traj: Trajectory, violation_times: NDArray[np.float64], per_run: int = 1
) -> NDArray[np.float64]:
    """Times (s) to insert knots at: the middle of every run of failing dense samples.

    A run is a stretch of failing samples with no gap longer than 2 % of its interval between
    them; ``per_run`` > 1 spreads that many times over the run.
    """
    vt = np.sort(np.asarray(violation_times, dtype=float))
    if vt.size == 0:
        return vt
    gap = 0.02 * float(np.min(traj.durations))
    runs = np.split(vt, np.flatnonzero(np.diff(vt) > gap) + 1)
    out: list[float] = []
    for r in runs:
        if per_run == 1 or r.size == 1:
            out.append(float(r[r.size // 2]))
        else:
            out.extend(np.linspace(float(r[0]), float(r[-1]), per_run).tolist())
    return np.array(out)
