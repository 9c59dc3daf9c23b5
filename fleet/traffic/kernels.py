"""Compiled kernels of the conflict tests (numba): the arithmetic of the numpy exact test
(:mod:`fleet.traffic.conflicts`) and of the search's supersets, in the same order, so the same
answers bit for bit.

A band test or a departure search handles a few dozen samples or intervals: in numpy that is
some sixty calls of a few microseconds each whatever their size, compiled it is a loop of a few
microseconds in all. Every sum, product and comparison below is the one of the numpy version
(numba does not fuse a product and a sum into one rounding unless asked), the sines and cosines
are the C library's, as numpy's, and positions between samples are found as ``np.interp`` finds
them. Compiled once per machine (``cache=True``: later processes load the compiled code; numpy's
own sort and search routines are left out, their compiled versions would double the compile).

:func:`band_conflict` is the exact test of a departure offset in the band of a pair of routes
(:mod:`fleet.traffic.offsets`): the samples of :func:`fleet.traffic.conflicts._windows_conflict`
that lie inside the candidate's own times left open there; :func:`grid_candidates` picks the
departures that :func:`fleet.traffic.departures.earliest_conflict_free_departure` checks exactly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Slack (s) of the moving windows, as in :mod:`fleet.traffic.offsets`.
_EPS = 1e-6
#: Layout of the geometry argument of :func:`band_conflict`.
GEOMETRY = (
    "centre offset a",
    "centre offset b",
    "sum of bounding radii",
    "half length a",
    "half width a",
    "half length b",
    "half width b",
)


@njit(cache=True)
def _pose_at(v, t, x, y, q):
    """The pose at own time ``v`` as ``np.interp`` gives it (linear between samples, held
    outside): the same search (t[j] <= v < t[j + 1]) and the same slope times offset plus
    value."""
    n = t.size
    if v < t[0]:
        return x[0], y[0], q[0]
    if v >= t[n - 1]:
        return x[n - 1], y[n - 1], q[n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if t[mid] <= v:
            lo = mid
        else:
            hi = mid
    if t[lo] == v:
        return x[lo], y[lo], q[lo]
    dt = t[lo + 1] - t[lo]
    u = v - t[lo]
    return (
        (x[lo + 1] - x[lo]) / dt * u + x[lo],
        (y[lo + 1] - y[lo]) / dt * u + y[lo],
        (q[lo + 1] - q[lo]) / dt * u + q[lo],
    )


@njit(cache=True)
def _meet(tt, sa, sb, a, b, geo):
    """Whether the footprints of motions ``a`` and ``b`` (t, x, y, ψ rows), departed at ``sa``
    and ``sb``, meet at absolute time ``tt``: the bounding circles, then the separating axes
    (:func:`fleet.traffic.conflicts._samples_conflict`)."""
    xa, ya, qa = _pose_at(tt - sa, a[0], a[1], a[2], a[3])
    xb, yb, qb = _pose_at(tt - sb, b[0], b[1], b[2], b[3])
    ca, sna = math.cos(qa), math.sin(qa)
    cb, snb = math.cos(qb), math.sin(qb)
    dx = (xb + geo[1] * cb) - (xa + geo[0] * ca)
    dy = (yb + geo[1] * snb) - (ya + geo[0] * sna)
    radius = geo[2]
    if not dx * dx + dy * dy <= radius * radius:
        return False
    la, wa, lb, wb = geo[3], geo[4], geo[5], geo[6]
    c = abs(ca * cb + sna * snb)
    s = abs(ca * snb - sna * cb)
    if abs(dx * ca + dy * sna) > la + lb * c + wb * s:
        return False
    if abs(dy * ca - dx * sna) > wa + lb * s + wb * c:
        return False
    if abs(dx * cb + dy * snb) > lb + la * c + wa * s:
        return False
    return not abs(dy * cb - dx * snb) > wb + la * s + wa * c


@njit(cache=True)
def _sorted_by_start(lo, hi, k, by_end):
    """Indices of the first ``k`` intervals sorted by start (ties: by end when ``by_end``, as
    ``sorted`` sorts tuples; else in their order, as a stable sort by start)."""
    order = np.arange(k)
    for i in range(1, k):
        j = i
        while j > 0:
            p, q = order[j - 1], order[j]
            if lo[p] < lo[q] or (lo[p] == lo[q] and (not by_end or hi[p] <= hi[q])):
                break
            order[j - 1], order[j] = q, p
            j -= 1
    return order


@njit(cache=True)
def _merged(lo, hi, order, k, touching):
    """The first ``k`` intervals in ``order`` (sorted by start) merged where they overlap, and
    with ``touching`` where one starts at another's end: (starts, ends, count)."""
    out_lo = np.empty(k)
    out_hi = np.empty(k)
    m = 0
    for i in range(k):
        a, b = lo[order[i]], hi[order[i]]
        if m and (a < out_hi[m - 1] or (touching and a == out_hi[m - 1])):
            if b > out_hi[m - 1]:
                out_hi[m - 1] = b
        else:
            out_lo[m], out_hi[m] = a, b
            m += 1
    return out_lo, out_hi, m


@njit(cache=True)
def _moving_windows(runs, d):
    """:meth:`fleet.traffic.offsets.PairOffsets.moving_windows` at offset ``d`` (s), as arrays
    (starts, ends, count)."""
    r = runs.shape[0]
    lo = np.empty(r)
    hi = np.empty(r)
    k = 0
    for i in range(r):
        if runs[i, 0] <= d and d <= runs[i, 1]:
            lo[k] = max(runs[i, 2], runs[i, 4] - d) - _EPS
            hi[k] = min(runs[i, 3], runs[i, 5] - d) + _EPS
            k += 1
    return _merged(lo, hi, _sorted_by_start(lo, hi, k, False), k, True)


@njit(cache=True)
def band_conflict(
    dep,
    start,
    cand_chunk,
    other_chunk,
    goal,
    runs,
    h,
    a,
    b,
    fast_a,
    fast_b,
    geo,
    held_tau,
):
    """The band test of the candidate ``a`` departing at ``dep`` against motion ``b`` placed at
    ``start`` (s): the time of a conflict, NaN when there is none.

    Parameters
    ----------
    dep, start : float
        Departures (s) of the candidate and of the other.
    cand_chunk, other_chunk : ndarray, shape (p, 2)
        Own times of the chunk pairs whose boxes overlap (the candidate's goal held: [T, inf]).
    goal : ndarray of bool, shape (p,)
        Which pairs are of the candidate's goal held.
    runs : ndarray, shape (r, 6)
        :attr:`fleet.traffic.offsets.PairOffsets.runs` of the pair.
    h : float
        Spacing (s) of the uniform samples.
    a, b : ndarray, shape (4, n)
        Sample times, x, y and ψ of the two motions.
    fast_a, fast_b : ndarray
        :meth:`fleet.traffic.spacetime.Motion.fast_times` of each (own times).
    geo : ndarray, shape (7,)
        The footprints' numbers in the order of :data:`GEOMETRY`.
    held_tau : ndarray
        Own times (sorted) of ``b``'s samples that meet the candidate's goal held.
    """
    p = cand_chunk.shape[0]
    w0 = np.empty(p)
    w1 = np.empty(p)
    n_live = 0
    for i in range(p):
        w0[i] = max(cand_chunk[i, 0] + dep, other_chunk[i, 0] + start)
        w1[i] = min(cand_chunk[i, 1] + dep, other_chunk[i, 1] + start)
        if w0[i] <= w1[i]:
            n_live += 1
    if n_live == 0:
        return math.nan
    v_lo, v_hi, n_v = _moving_windows(runs, dep - start)
    if n_v:
        first = _within(dep, start, w0, w1, goal, v_lo, v_hi, n_v, h, a, b, fast_a, fast_b, geo)
        if not math.isnan(first):
            return first
    # The goal held after arriving: the other's samples that meet it, from the earliest live
    # window of the goal's pairs on.
    t0 = math.inf
    for i in range(p):
        if goal[i] and w0[i] <= w1[i] and w0[i] < t0:
            t0 = w0[i]
    if t0 == math.inf:
        return math.nan
    t0 = t0 - start
    for tau in held_tau:
        if tau >= t0:
            return tau + start
    return math.nan


@njit(cache=True)
def _within(dep, start, w0, w1, goal, v_lo, v_hi, n_v, h, a, b, fast_a, fast_b, geo):
    """The first of the exact test's samples inside the moving windows ``v`` (own times of the
    candidate) at which the footprints meet, NaN when none: the uniform samples of each merged
    window of the live moving pairs near each window ``v``, in order, and the fast steps' own
    samples (:meth:`fleet.traffic.spacetime.Motion.fast_times`) inside them, if any (then the
    earliest of all that meet)."""
    p = w0.size
    lo = np.empty(p)
    hi = np.empty(p)
    k = 0
    for i in range(p):
        if w0[i] <= w1[i] and not goal[i]:
            lo[k], hi[k] = w0[i], w1[i]
            k += 1
    if k == 0:
        return math.nan
    # Merged by start, then end; touching windows stay apart (their ends are sampled by both).
    win_lo, win_hi, m = _merged(lo, hi, _sorted_by_start(lo, hi, k, True), k, False)
    n_fast = fast_a.size + fast_b.size
    best = math.inf
    pieces_lo = np.empty(m * n_v)
    pieces_hi = np.empty(m * n_v)
    n_pieces = 0
    for wi in range(m):
        u0, u1 = win_lo[wi], win_hi[wi]
        span = u1 - u0
        count = max(2, math.ceil(span / h) + 1)
        per = (count - 1) / span if span > 0.0 else 0.0
        for vi in range(n_v):
            v0, v1 = v_lo[vi] + dep, v_hi[vi] + dep
            plo, phi = max(u0, v0), min(u1, v1)
            if plo > phi:
                continue
            pieces_lo[n_pieces], pieces_hi[n_pieces] = plo, phi
            n_pieces += 1
            if per == 0.0:
                j0, j1 = 0, count - 1
            else:
                j0 = max(0, math.floor((plo - u0) * per) - 2)
                j1 = min(count - 1, math.ceil((phi - u0) * per) + 2)
            for j in range(j0, j1 + 1):
                tt = u0 + span * (j / (count - 1))
                if tt >= v0 and tt <= v1 and _meet(tt, dep, start, a, b, geo):
                    if n_fast == 0:
                        return tt  # the samples in order: the first hit
                    best = min(best, tt)
                    break  # the samples of a piece increase: the rest are later
    if n_pieces == 0 or n_fast == 0:
        return math.nan
    # The fast steps' own samples inside a piece.
    for f in range(n_fast):
        tt = fast_a[f] + dep if f < fast_a.size else fast_b[f - fast_a.size] + start
        if tt >= best:
            continue
        inside = False
        for q in range(n_pieces):
            if tt >= pieces_lo[q] and tt <= pieces_hi[q]:
                inside = True
                break
        if inside and _meet(tt, dep, start, a, b, geo):
            best = tt
    return best if best < math.inf else math.nan


@njit(cache=True)
def _first_above(deps, v, n):
    """The first index of the increasing ``deps[:n]`` with ``deps[i] > v``
    (``np.searchsorted(deps, v, side="right")``)."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) >> 1
        if deps[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _first_from(deps, v, n):
    """The first index with ``deps[i] >= v`` (``np.searchsorted(deps, v, side="left")``)."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) >> 1
        if deps[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _mark(deps, n, lo, hi, blocked):
    """Mark the departures strictly inside (lo, hi) as blocked; the first of them (n: none)."""
    first, stop = _first_above(deps, lo, n), _first_from(deps, hi, n)
    if first >= stop:
        return n
    blocked[first:stop] = True
    return first


@njit(cache=True)
def grid_candidates(
    earliest,
    step,
    n,
    edge_s,
    rows,
    sizes,
    shifts,
    taus,
    tau_sizes,
    held,
    margin,
    duration,
    hold_goal,
):
    """The departures of the grid ``earliest + k·step`` (k < n) to check exactly, in order,
    and the grid itself, and for each reservation the first departure strictly inside its
    superset of conflicting departures (n when none): those of the moving ones first, then
    those of the standing ones.

    Parameters
    ----------
    earliest, step : float
        The grid (s).
    n : int
        Its size.
    edge_s : float
        Departures this close (s) to an end of the union of the moving supersets are checked.
    rows : ndarray, shape (m, 2)
        The moving reservations' supersets (open intervals relative to the other's start,
        sorted and disjoint per reservation), one after the other.
    sizes : ndarray of int, shape (q,)
        Rows per moving reservation.
    shifts : ndarray, shape (q,)
        Starts (s) of the moving reservations.
    taus : ndarray
        Per standing reservation, the candidate's own times (sorted) of the samples that meet
        it, one after the other.
    tau_sizes : ndarray of int, shape (r,)
        Times per standing reservation.
    held : ndarray, shape (r, 3)
        Start (s), end (s, inf: for good) and whether the candidate's goal meets it (1.0), per
        standing reservation.
    margin : float
        Slack (s) of a standing superset (two sample steps at the candidate's top speed).
    duration : float
        The candidate's duration (s).
    hold_goal : bool
        The candidate holds its goal after arriving.
    """
    deps = np.empty(n)
    for i in range(n):
        deps[i] = earliest + step * float(i)
    blocked = np.zeros(n, dtype=np.bool_)
    q = sizes.size
    first_inside = np.empty(q + tau_sizes.size, dtype=np.int64)
    first_inside[:] = n
    # The departures inside a standing one's superset certainly conflict: the candidate's
    # sample at own time τ meets it while departures d + τ lie in its window (widened by the
    # margin), and its goal held meets it if it is still there at the arrival.
    at = 0
    for i in range(tau_sizes.size):
        start, end, goal_hit = held[i, 0], held[i, 1], held[i, 2] > 0.0 and hold_goal
        k = tau_sizes[i]
        first = n
        if end == math.inf and k:  # held for good: one interval, from the earliest start
            lo = -math.inf if goal_hit else start - taus[at + k - 1] - margin
            first = _mark(deps, n, lo, math.inf, blocked)
        else:
            for j in range(at, at + k):
                lo, hi = start - taus[j] - margin, end - taus[j] + margin
                first = min(first, _mark(deps, n, lo, hi, blocked))
            if goal_hit:
                first = min(first, _mark(deps, n, -math.inf, end - duration, blocked))
        first_inside[q + i] = first
        at += k
    # The moving supersets: the first departure inside each; inside their union only those
    # near an edge may be free.
    m = rows.shape[0]
    lo = np.empty(m)
    hi = np.empty(m)
    r = 0
    for i in range(q):
        for _ in range(sizes[i]):
            lo[r], hi[r] = rows[r, 0] + shifts[i], rows[r, 1] + shifts[i]
            if first_inside[i] == n:
                first, stop = _first_above(deps, lo[r], n), _first_from(deps, hi[r], n)
                if first < stop:
                    first_inside[i] = first
            r += 1
    if q == 1:  # one reservation's: merged already
        order = np.arange(m)
    else:
        order = _sorted_by_start(lo, hi, m, False)
    k = 0
    while k < m:
        c_lo, c_hi = lo[order[k]], hi[order[k]]
        k += 1
        while q > 1 and k < m and lo[order[k]] < c_hi:
            c_hi = max(c_hi, hi[order[k]])
            k += 1
        _mark(deps, n, c_lo + edge_s, c_hi - edge_s, blocked)
    todo = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        if not blocked[i]:
            todo[k] = i
            k += 1
    return todo[:k], deps, first_inside
