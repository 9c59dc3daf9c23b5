"""Conflicts between footprints placed in time (:mod:`fleet.traffic.spacetime`), cheap to exact.

Conflict detection goes from cheap to exact: time-window overlap; then boxes around the footprint
swept over short time chunks (each grown by the largest sample step, so they hold the footprint
between samples too); then, on time-aligned samples of the overlapping chunks, a bounding-circle
test of the rectangle centres; then an exact intersection test of the remaining rectangles
(:func:`fleet.traffic.spacetime.footprints_intersect`: separating axes in closed form, vectorised;
touching counts as meeting, as in shapely). :func:`earliest_conflict_free_departure` searches a
grid of departures, starting from cheap supersets of the departures that may conflict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from fleet.traffic.offsets import PairOffsets
from fleet.traffic.spacetime import (
    Conflict,
    Departure,
    Motion,
    Placed,
    Standing,
    box_overlap,
    footprints_intersect,
)
from planner.errors import PlannerError
from planner.geometry.collision import Footprint

if TYPE_CHECKING:
    from collections.abc import Sequence

_EMPTY = np.zeros(0)


# --- exact tests -----------------------------------------------------------------------------
#: Every how many samples the quick pass of an existence test looks (see _windows_conflict).
_STRIDE = 16


def _windows_conflict(
    a: Motion,
    sa: float,
    b: Motion,
    sb: float,
    windows: NDArray[np.float64],
    spacing_m: float,
    earliest: bool = True,
) -> float | None:
    """First absolute time in ``windows`` (k, 2, sorted) at which the two footprints intersect.

    With ``earliest=False`` any time at which they do (None when they never do, as without it):
    every ``_STRIDE``-th sample is tested before the others, and a conflict that lasts longer
    than a few samples is found there.
    """
    # Uniform samples spaced by the footprints' speed away from their fast steps, plus the
    # pieces of those steps (:meth:`Motion.fast_times`): no point of either footprint moves more
    # than spacing_m between two consecutive samples.
    rate = max(a.interior_rate_mps, b.interior_rate_mps, 1e-9)
    h = spacing_m / rate
    w0, w1 = windows[:, 0], windows[:, 1]
    counts = np.maximum(2, np.ceil((w1 - w0) / h).astype(np.intp) + 1)
    if counts.size == 1:  # the usual case, the same times as below
        tt = w0[0] + (w1 - w0)[0] * (np.arange(counts[0]) / (counts[0] - 1))
    else:
        idx = np.repeat(np.arange(counts.size), counts)
        j = np.arange(idx.size) - np.repeat(np.cumsum(counts) - counts, counts)
        tt = w0[idx] + (w1 - w0)[idx] * (j / (counts[idx] - 1))
    extra = np.concatenate((a.fast_times(spacing_m) + sa, b.fast_times(spacing_m) + sb))
    k = np.searchsorted(w0, extra, side="right") - 1
    kk = np.maximum(k, 0)
    extra = extra[(k >= 0) & (extra <= w1[kk])]
    if extra.size:
        tt = np.union1d(tt, extra)
    if earliest or tt.size <= 2 * _STRIDE:
        return _samples_conflict(a, sa, b, sb, tt)
    quick = np.zeros(tt.size, dtype=bool)
    quick[::_STRIDE] = True
    hit = _samples_conflict(a, sa, b, sb, tt[quick])
    return hit if hit is not None else _samples_conflict(a, sa, b, sb, tt[~quick])


def _samples_conflict(
    a: Motion, sa: float, b: Motion, sb: float, tt: NDArray[np.float64]
) -> float | None:
    """The first of the absolute times ``tt`` (increasing) at which the footprints intersect."""
    fa, fb = a.footprint, b.footprint
    ta, tb = tt - sa, tt - sb
    xa, ya, qa = np.interp(ta, a.t, a.x), np.interp(ta, a.t, a.y), np.interp(ta, a.t, a.psi)
    xb, yb, qb = np.interp(tb, b.t, b.x), np.interp(tb, b.t, b.y), np.interp(tb, b.t, b.psi)
    dx = (xb + fb.center_offset_m * np.cos(qb)) - (xa + fa.center_offset_m * np.cos(qa))
    dy = (yb + fb.center_offset_m * np.sin(qb)) - (ya + fa.center_offset_m * np.sin(qa))
    radius = fa.bounding_radius_m + fb.bounding_radius_m
    near = np.flatnonzero(dx * dx + dy * dy <= radius * radius)
    if near.size == 0:
        return None
    pa = np.column_stack((xa[near], ya[near], qa[near]))
    pb = np.column_stack((xb[near], yb[near], qb[near]))
    hit = footprints_intersect(fa, pa, fb, pb)
    if not hit.any():
        return None
    return float(tt[near[int(np.argmax(hit))]])


def _standing_hits(m: Motion, s: Standing, chunks: NDArray[np.intp]) -> NDArray[np.float64]:
    """Own times (s) of the samples in ``chunks`` at which ``m`` intersects the standing one."""
    if chunks.size == 0:
        return _EMPTY
    sel = np.unique(np.concatenate([np.arange(a, b + 1) for a, b in m.chunk_idx[chunks]]))
    radius = m.footprint.bounding_radius_m + s.footprint.bounding_radius_m
    near = sel[np.sum((m.centers[sel] - s.center) ** 2, axis=1) <= radius * radius]
    if near.size == 0:
        return _EMPTY
    poses = np.column_stack((m.x[near], m.y[near], m.psi[near]))
    hit = footprints_intersect(m.footprint, poses, s.footprint, np.array([s.pose]))
    return m.t[near[hit]]


def _merge(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Union of open intervals (lo, hi) as sorted disjoint (k, 2)."""
    if lo.size == 0:
        return np.zeros((0, 2))
    order = np.argsort(lo)
    lo, hi = lo[order], hi[order]
    run_hi = np.maximum.accumulate(hi)
    start = np.ones(lo.size, dtype=bool)
    start[1:] = lo[1:] >= run_hi[:-1]
    out_lo = lo[start]
    out_hi = np.maximum.reduceat(hi, np.flatnonzero(start))
    return np.column_stack((out_lo, out_hi))


def _inside(d: NDArray[np.float64], merged: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which of ``d`` lie strictly inside one of the disjoint sorted open intervals."""
    if merged.shape[0] == 0:
        return np.zeros(d.shape, dtype=bool)
    k = np.searchsorted(merged[:, 0], d, side="left") - 1
    ok = k >= 0
    kk = np.maximum(k, 0)
    return ok & (d > merged[kk, 0]) & (d < merged[kk, 1])


def _deep_inside(
    d: NDArray[np.float64], merged: NDArray[np.float64], margin: float
) -> NDArray[np.bool_]:
    """Which of ``d`` lie inside one of the disjoint sorted intervals, farther than ``margin``
    from both of its ends."""
    if merged.shape[0] == 0:
        return np.zeros(d.shape, dtype=bool)
    k = np.maximum(np.searchsorted(merged[:, 0], d, side="left") - 1, 0)
    return (d > merged[k, 0] + margin) & (d < merged[k, 1] - margin)


@dataclass(frozen=True)
class _Pairs:
    """Chunk pairs of the candidate and one committed motion whose boxes overlap."""

    other: Placed
    cand_chunk: NDArray[np.float64]  # (p, 2) own chunk times of the candidate (end may be inf)
    other_t: NDArray[np.float64]  # (p, 2) absolute chunk times of the other
    goal: NDArray[np.bool_]  # (p,) the candidate's pair element is its held goal pose


def _pairs(cand: Motion, other: Placed, hold_goal: bool) -> _Pairs:
    key = ("pairs", id(other.motion), hold_goal)
    hit = cand._cache.get(key)
    if hit is None or hit[0] is not other.motion:
        boxes, times = cand.chunk_boxes, cand.chunk_t
        goal = np.zeros(boxes.shape[0], dtype=bool)
        if hold_goal:
            boxes = np.vstack((boxes, cand.goal.box))
            times = np.vstack((times, [[cand.duration, math.inf]]))
            goal = np.append(goal, True)
        ii, jj = np.nonzero(box_overlap(boxes, other.motion.chunk_boxes))
        hit = (other.motion, times[ii], other.motion.chunk_t[jj], goal[ii])
        cand._cache[key] = hit
    return _Pairs(other, hit[1], hit[2] + other.start_s, hit[3])


def _moving_conflict(
    cand: Motion, dep: float, pairs: _Pairs, spacing_m: float, earliest: bool = True
) -> float | None:
    """Exact check of the candidate departing at ``dep`` against one committed motion: the time
    of the first conflict (with ``earliest=False``: of any conflict), None when there is none."""
    c0 = pairs.cand_chunk[:, 0] + dep
    c1 = pairs.cand_chunk[:, 1] + dep
    w0 = np.maximum(c0, pairs.other_t[:, 0])
    w1 = np.minimum(c1, pairs.other_t[:, 1])
    live = w0 <= w1
    if not live.any():
        return None
    other = pairs.other
    first: float | None = None
    moving = live & ~pairs.goal
    if moving.any():
        windows = _merge(w0[moving], w1[moving])
        first = _windows_conflict(
            cand, dep, other.motion, other.start_s, windows, spacing_m, earliest
        )
        if first is not None and not earliest:
            return first
    held = live & pairs.goal
    if held.any():
        # The candidate stands at its goal: the other's samples against that fixed rectangle.
        m = other.motion
        t0 = float(w0[held].min()) - other.start_s
        hits = _standing_tau(m, cand.goal)[0]
        hits = hits[hits >= t0] + other.start_s
        if hits.size:
            t_hit = float(hits.min())
            first = t_hit if first is None else min(first, t_hit)
    return first


def _standing_tau(m: Motion, s: Standing) -> tuple[NDArray[np.float64], bool]:
    """Own times of ``m``'s samples meeting ``s``'s footprint, and whether its end pose does.

    Independent of the time window of ``s``: cached per motion and standing pose.
    """
    key = ("standing", s.key)
    hit = m._cache.get(key)
    if hit is None:
        chunks = np.flatnonzero(box_overlap(m.chunk_boxes, s.box[None, :])[:, 0])
        tau = _standing_hits(m, s, chunks)
        end = footprints_intersect(
            m.footprint, np.array([m.end_pose]), s.footprint, np.array([s.pose])
        )
        hit = (tau, bool(end[0]))
        m._cache[key] = hit
    return hit


def _standing_bad(cand: Motion, s: Standing, hold_goal: bool) -> NDArray[np.float64]:
    """Departures (merged open intervals) at which the candidate meets the standing footprint."""
    tau, end_hit = _standing_tau(cand, s)
    margin = 2.0 * cand.max_step_m / max(cand.max_rate_mps, 1e-9)
    lo = s.start_s - tau - margin
    hi = s.end_s - tau + margin
    if hold_goal and end_hit:
        lo = np.append(lo, -math.inf)
        hi = np.append(hi, s.end_s - cand.duration)
    return _merge(lo, hi)


def _grown(fp: Footprint, g: float) -> Footprint:
    return Footprint(front_m=fp.front_m + g, rear_m=fp.rear_m + g, half_width_m=fp.half_width_m + g)


def _pair_bad(cand: Motion, other: Motion, hold_goal: bool, coarse_m: float) -> NDArray[np.float64]:
    """Departure offsets (merged open intervals, relative to the other's start) that may conflict.

    A superset of the departures d (candidate departing at ``d`` after the other) at which the two
    footprints meet: both motions are sampled every ``coarse_m`` of footprint motion
    (:meth:`Motion.coarse`), each footprint grown to cover its motion over a sample's span, so
    any true meeting at (τ, τ + d) shows as a meeting of grown samples (i, j) whose spans hold τ
    and τ + d.
    Only sample pairs of overlapping chunk boxes are tested. Cached per pair of motions: the
    other's start time only shifts the set.
    """
    key = ("bad", id(other), hold_goal, coarse_m)
    hit = cand._cache.get(key)
    if hit is not None and hit[0] is other:
        return hit[1]
    near = box_overlap(cand.chunk_boxes, other.chunk_boxes)  # (ka, kb)
    lo_list: list[NDArray[np.float64]] = []
    hi_list: list[NDArray[np.float64]] = []
    if near.any():
        ta, sa, g_a = cand.coarse(coarse_m)
        tb, sb, g_b = other.coarse(coarse_m)
        ga, gb = _grown(cand.footprint, g_a), _grown(other.footprint, g_b)
        # A coarse sample stands for a span of time that may reach into the neighbouring chunks.
        grow = near.copy()
        grow[1:] |= near[:-1]
        grow[:-1] |= near[1:]
        near = grow.copy()
        near[:, 1:] |= grow[:, :-1]
        near[:, :-1] |= grow[:, 1:]
        ca = np.minimum((ta / cand.chunk_s).astype(np.intp), near.shape[0] - 1)
        cb = np.minimum((tb / other.chunk_s).astype(np.intp), near.shape[1] - 1)
        si, sj = np.nonzero(near[ca][:, cb])
        meet = footprints_intersect(ga, cand.poses_at(ta[si]), gb, other.poses_at(tb[sj]))
        si, sj = si[meet], sj[meet]
        # τ in the candidate's span i and t in the other's span j: d = t − τ.
        lo_list.append(sb[sj, 0] - sa[si, 1] - 1e-6)
        hi_list.append(sb[sj, 1] - sa[si, 0] + 1e-6)
    if hold_goal:
        # The candidate holds its goal from d + T on: bad while the other still meets it after.
        tau = _standing_tau(other, cand.goal)[0]
        if tau.size:
            margin = 2.0 * other.max_step_m / max(other.max_rate_mps, 1e-9)
            lo_list.append(np.array([-math.inf]))
            hi_list.append(np.array([float(tau.max()) - cand.duration + margin]))
    merged = _merge(
        np.concatenate(lo_list) if lo_list else _EMPTY,
        np.concatenate(hi_list) if hi_list else _EMPTY,
    )
    cand._cache[key] = (other, merged)
    return merged


# --- public API ------------------------------------------------------------------------------
def may_conflict(candidate: Placed, other: Placed | Standing, coarse_m: float = 0.25) -> bool:
    """A cheap, conservative test: False means the two footprints certainly never meet.

    The candidate is taken without its held goal (``hold_goal=False``). Uses the cached
    supersets of :func:`earliest_conflict_free_departure`; True calls for an exact check
    (:func:`first_conflict`).
    """
    if isinstance(other, Placed):
        bad = _pair_bad(candidate.motion, other.motion, False, coarse_m) + other.start_s
    else:
        bad = _standing_bad(candidate.motion, other, False)
    return bool(_inside(np.array([candidate.start_s]), bad)[0])


def first_conflict(
    candidate: Placed,
    committed: Sequence[Placed],
    standing: Sequence[Standing] = (),
    *,
    hold_goal: bool = True,
    spacing_m: float = 0.02,
) -> Conflict | None:
    """The earliest conflict of ``candidate`` with committed motions and standing footprints.

    Parameters
    ----------
    candidate : Placed
        The trajectory to check, placed at its departure time.
    committed : sequence of Placed
        Other AGVs' trajectories.
    standing : sequence of Standing
        Other AGVs' held poses.
    hold_goal : bool
        Also check the candidate standing at its goal from its arrival on (open-ended).
    spacing_m : float
        Largest displacement (m) of either footprint between time-aligned samples.
    """
    found = _first_conflicts(
        candidate.motion,
        candidate.start_s,
        committed,
        standing,
        hold_goal,
        spacing_m,
        stop_first=False,
    )
    return min(found, key=lambda c: c.time_s) if found else None


def conflict_free(
    candidate: Placed,
    committed: Sequence[Placed],
    standing: Sequence[Standing] = (),
    *,
    hold_goal: bool = True,
    spacing_m: float = 0.02,
) -> bool:
    """Whether :func:`first_conflict` finds no conflict (cheaper: it stops at the first one
    found, and does not look for the earliest)."""
    return not _first_conflicts(
        candidate.motion,
        candidate.start_s,
        committed,
        standing,
        hold_goal,
        spacing_m,
        stop_first=True,
    )


def _offsets(cand: Motion, other: Motion, hold_goal: bool, spacing_m: float) -> PairOffsets:
    """The offsets at which the exact test's answer is known, cached per pair of motions."""
    key = ("offsets", id(other), hold_goal, spacing_m)
    hit = cand._cache.get(key)
    if hit is None or hit[0] is not other:
        held = None
        if hold_goal:
            tau = _standing_tau(other, cand.goal)[0]
            held = float(tau.max()) if tau.size else None
        hit = (other, PairOffsets.of(cand, other, held, spacing_m))
        cand._cache[key] = hit
    return hit[1]


def _first_conflicts(
    cand: Motion,
    dep: float,
    committed: Sequence[Placed],
    standing: Sequence[Standing],
    hold_goal: bool,
    spacing_m: float,
    stop_first: bool,
    pairs: dict[int, _Pairs] | None = None,
) -> list[Conflict]:
    out: list[Conflict] = []
    end = math.inf if hold_goal else dep + cand.duration
    for k, other in enumerate(committed):
        if other.end_s < dep or other.start_s > end:
            continue
        if stop_first:
            known = _offsets(cand, other.motion, hold_goal, spacing_m).conflict(dep, other.start_s)
            if known is None:
                continue
            if known is not False:
                out.append(Conflict(float(known), other.owner, "moving"))
                return out
        pr = pairs.get(k) if pairs is not None else None
        if pr is None:
            pr = _pairs(cand, other, hold_goal)
            if pairs is not None:
                pairs[k] = pr
        t = _moving_conflict(cand, dep, pr, spacing_m, earliest=not stop_first)
        if t is not None:
            out.append(Conflict(t, other.owner, "moving"))
            if stop_first:
                return out
    for s in standing:
        if s.end_s < dep or s.start_s > end:
            continue
        tau, end_hit = _standing_tau(cand, s)
        tau = tau + dep
        tau = tau[(tau >= s.start_s) & (tau <= s.end_s)]
        times = list(tau[:1])
        if hold_goal and end_hit and max(s.start_s, dep + cand.duration) <= s.end_s:
            times.append(max(s.start_s, dep + cand.duration))
        if times:
            out.append(Conflict(float(min(times)), s.owner, "standing"))
            if stop_first:
                return out
    return out


def earliest_conflict_free_departure(
    candidate: Motion,
    committed: Sequence[Placed],
    standing: Sequence[Standing],
    earliest: float,
    latest: float,
    step: float = 0.5,
    *,
    hold_goal: bool = True,
    spacing_m: float = 0.02,
    coarse_m: float = 0.25,
    edge_s: float = 1.0,
) -> Departure:
    """The earliest departure in ``earliest + k·step ≤ latest`` free of conflicts.

    For each committed motion a superset of the departures that may meet it is computed once per
    pair of routes (coarse samples every ``coarse_m`` of motion, footprints grown to cover the
    motion between them; cached, shifted by the other's start) and for each standing footprint
    from the candidate's samples that meet it. The first departure on the grid outside all of them
    is checked exactly (time-aligned samples every ``spacing_m`` of footprint motion) and
    returned, and so are those inside a superset but within ``edge_s`` of one of its ends (where
    the superset is loose), in order; a departure that fails the exact check is skipped. The
    answer is never earlier than the true earliest and later only where a free gap lies deeper
    than ``edge_s`` inside a superset.

    Parameters
    ----------
    candidate : Motion
        The trip to place.
    committed, standing : sequences of Placed, Standing
        The other AGVs' reservations.
    earliest, latest : float
        Window of departure times (s); ``latest`` may equal ``earliest`` (a single check).
    step : float
        Spacing of the departures tried (s), positive.
    hold_goal : bool
        The candidate stands at its goal after arrival, open-ended (see :func:`first_conflict`).
    spacing_m, coarse_m : float
        Sample spacings (m of footprint motion) of the exact check and of the superset.
    edge_s : float
        Departures this close (s) to an end of a superset interval are checked exactly.

    Returns
    -------
    Departure
    """
    if not (math.isfinite(step) and step > 0.0):
        raise PlannerError(f"departure step must be positive, got {step}")
    if not (math.isfinite(earliest) and latest >= earliest):
        raise PlannerError(f"departure window [{earliest}, {latest}] is empty")
    n = math.floor((latest - earliest) / step + 1e-9) + 1
    deps: NDArray[np.float64] = earliest + step * np.arange(n, dtype=float)
    horizon_end = math.inf if hold_goal else latest + candidate.duration
    live = [c for c in committed if c.end_s >= earliest and c.start_s <= horizon_end]
    live_standing = [s for s in standing if s.end_s >= earliest and s.start_s <= horizon_end]
    pairs = {k: _pairs(candidate, c, hold_goal) for k, c in enumerate(live)}
    # Departures that may meet each committed motion (a superset) and each standing footprint.
    moving_bad = [
        (c.owner, _pair_bad(candidate, c.motion, hold_goal, coarse_m) + c.start_s) for c in live
    ]
    standing_bad = [(s.owner, _standing_bad(candidate, s, hold_goal)) for s in live_standing]
    rows = [(owner, _inside(deps, bad)) for owner, bad in (*moving_bad, *standing_bad)]
    blocked = np.zeros(n, dtype=bool)
    for _, row in rows[len(moving_bad) :]:
        blocked |= row
    # Inside the moving supersets, only departures near an edge (within the coarse margin) may
    # be free: check those exactly, skip the others.
    maybe = _merge(
        np.concatenate([b[:, 0] for _, b in moving_bad]) if moving_bad else _EMPTY,
        np.concatenate([b[:, 1] for _, b in moving_bad]) if moving_bad else _EMPTY,
    )
    blocked |= _deep_inside(deps, maybe, edge_s)
    found: list[tuple[int, Conflict]] = []
    checks = 0
    answer: int | None = None
    for k in np.flatnonzero(~blocked):
        dep = float(deps[k])
        checks += 1
        final = _first_conflicts(
            candidate, dep, live, live_standing, hold_goal, spacing_m, stop_first=True, pairs=pairs
        )
        if final:  # the sets above are sampled: a rare miss, keep searching
            found.append((int(k), final[0]))
            continue
        answer = int(k)
        break
    end = n if answer is None else answer
    kinds = ["moving"] * len(moving_bad) + ["standing"] * len(standing_bad)
    for (owner, row), kind in zip(rows, kinds, strict=True):
        if end and row[:end].any():
            first = int(np.argmax(row[:end]))
            found.append((first, Conflict(float(deps[first]), owner, kind)))
    seen: dict[str, Conflict] = {}
    for _, c in sorted(found, key=lambda kc: kc[0]):
        seen.setdefault(c.owner, c)
    departure = None if answer is None else float(deps[answer])
    return Departure(departure, float(earliest), tuple(seen.values()), checks)
