"""Conflicts between footprints placed in time (:mod:`fleet.traffic.spacetime`), cheap to exact.

Conflict detection goes from cheap to exact: time-window overlap; then boxes around the footprint
swept over short time chunks (each grown by the largest sample step, so they hold the footprint
between samples too); then, on time-aligned samples of the overlapping chunks, a bounding-circle
test of the rectangle centres; then an exact intersection test of the remaining rectangles
(:func:`fleet.traffic.spacetime.footprints_intersect`: separating axes in closed form, vectorised;
touching counts as meeting, as in shapely). Where the answer of a pair of routes at a departure
offset is already known (:mod:`fleet.traffic.offsets`) the existence test takes it from there;
at the offsets in between it runs the exact test's samples inside the times left open, compiled
(:func:`fleet.traffic.kernels.band_conflict`, the same answers). The search for a departure is
in :mod:`fleet.traffic.departures`.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from fleet.traffic.kernels import band_conflict
from fleet.traffic.offsets import PairOffsets
from fleet.traffic.rects import rect_meets, rectangles_meet
from fleet.traffic.spacetime import (
    Conflict,
    Motion,
    Placed,
    Standing,
    box_overlap,
    footprints_intersect,
)

if TYPE_CHECKING:
    from collections.abc import Sequence

_EMPTY = np.zeros(0)


# --- exact tests -----------------------------------------------------------------------------
def _windows_conflict(
    a: Motion,
    sa: float,
    b: Motion,
    sb: float,
    windows: NDArray[np.float64],
    spacing_m: float,
) -> float | None:
    """First absolute time in ``windows`` (k, 2, sorted) at which the two footprints intersect."""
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
    return _samples_conflict(a, sa, b, sb, tt)


def _samples_conflict(
    a: Motion, sa: float, b: Motion, sb: float, tt: NDArray[np.float64]
) -> float | None:
    """The first of the absolute times ``tt`` (increasing) at which the footprints intersect.

    The bounding-circle test, then :func:`footprints_intersect`'s separating axes on the
    samples it keeps, with the cosines, sines and centre offsets computed once for both.
    """
    fa, fb = a.footprint, b.footprint
    ta, tb = tt - sa, tt - sb
    xa, ya, qa = np.interp(ta, a.t, a.x), np.interp(ta, a.t, a.y), np.interp(ta, a.t, a.psi)
    xb, yb, qb = np.interp(tb, b.t, b.x), np.interp(tb, b.t, b.y), np.interp(tb, b.t, b.psi)
    ca, sa_, cb, sb_ = np.cos(qa), np.sin(qa), np.cos(qb), np.sin(qb)
    dx = (xb + fb.center_offset_m * cb) - (xa + fa.center_offset_m * ca)
    dy = (yb + fb.center_offset_m * sb_) - (ya + fa.center_offset_m * sa_)
    radius = fa.bounding_radius_m + fb.bounding_radius_m
    near = np.flatnonzero(dx * dx + dy * dy <= radius * radius)
    if near.size == 0:
        return None
    if near.size == tt.size:  # every sample (as in a band test, often): no copies
        hit = rectangles_meet(fa, fb, dx, dy, ca, sa_, cb, sb_)
    else:
        hit = rectangles_meet(fa, fb, dx[near], dy[near], ca[near], sa_[near], cb[near], sb_[near])
    if not hit.any():
        return None
    return float(tt[near[int(np.argmax(hit))]])


def _standing_hits(m: Motion, s: Standing, chunks: NDArray[np.intp]) -> NDArray[np.float64]:
    """Own times (s) of the samples in ``chunks`` at which ``m`` intersects the standing one."""
    if chunks.size == 0:
        return _EMPTY
    # The samples of those chunks (sorted, once each): chunk c holds samples lo..hi.
    ranges = m.chunk_idx[chunks]
    cover = np.zeros(m.t.size + 1, dtype=np.intp)
    np.add.at(cover, ranges[:, 0], 1)
    np.add.at(cover, ranges[:, 1] + 1, -1)
    sel = np.flatnonzero(np.cumsum(cover[:-1]) > 0)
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


@dataclass(frozen=True)
class _Pairs:
    """Chunk pairs of the candidate and one committed motion whose boxes overlap."""

    other: Placed
    cand_chunk: NDArray[np.float64]  # (p, 2) own chunk times of the candidate (end may be inf)
    other_t: NDArray[np.float64]  # (p, 2) absolute chunk times of the other
    goal: NDArray[np.bool_]  # (p,) the candidate's pair element is its held goal pose


def _pairs(cand: Motion, other: Placed, hold_goal: bool) -> _Pairs:
    hit = _chunk_pairs(cand, other.motion, hold_goal)
    return _Pairs(other, hit[1], hit[2] + other.start_s, hit[3])


def _chunk_pairs(
    cand: Motion, other: Motion, hold_goal: bool
) -> tuple[Motion, NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """The chunk pairs of the two motions whose boxes overlap (own times of each; the
    candidate's goal held as a chunk [T, inf]), cached per pair."""
    key = ("pairs", id(other), hold_goal)
    hit = cand._cache.get(key)
    if hit is None or hit[0] is not other:
        boxes, times = cand.chunk_boxes, cand.chunk_t
        goal = np.zeros(boxes.shape[0], dtype=bool)
        if hold_goal:
            boxes = np.vstack((boxes, cand.goal.box))
            times = np.vstack((times, [[cand.duration, math.inf]]))
            goal = np.append(goal, True)
        ii, jj = np.nonzero(box_overlap(boxes, other.chunk_boxes))
        hit = (other, times[ii], other.chunk_t[jj], goal[ii])
        cand._cache[key] = hit
    return hit


def _samples(m: Motion, spacing_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The motion's samples as rows (t, x, y, ψ) and its fast steps' times, for the kernels."""
    key = ("kernel samples", spacing_m)
    hit = m._cache.get(key)
    if hit is None:
        hit = (np.vstack((m.t, m.x, m.y, m.psi)), np.array(m.fast_times(spacing_m)))
        m._cache[key] = hit
    return hit


def _band_args(
    cand: Motion, other: Motion, hold_goal: bool, spacing_m: float, offsets: PairOffsets
) -> tuple[Any, ...]:
    """The arguments of :func:`fleet.traffic.kernels.band_conflict` after the two departures,
    cached per pair of motions."""
    key = ("band", id(other), hold_goal, spacing_m)
    hit = cand._cache.get(key)
    if hit is None or hit[0] is not other:
        _, cand_chunk, other_chunk, goal = _chunk_pairs(cand, other, hold_goal)
        rate = max(cand.interior_rate_mps, other.interior_rate_mps, 1e-9)
        (a, fast_a), (b, fast_b) = _samples(cand, spacing_m), _samples(other, spacing_m)
        fa, fb = cand.footprint, other.footprint
        geo = np.array(
            [
                fa.center_offset_m,
                fb.center_offset_m,
                fa.bounding_radius_m + fb.bounding_radius_m,
                fa.half_length_m,
                fa.half_width_m,
                fb.half_length_m,
                fb.half_width_m,
            ]
        )
        held = _standing_tau(other, cand.goal)[0] if hold_goal else _EMPTY
        args = (cand_chunk, other_chunk, goal, offsets.runs, spacing_m / rate, a, b, fast_a)
        hit = (other, (*args, fast_b, geo, held))
        cand._cache[key] = hit
    return hit[1]


def _moving_conflict(
    cand: Motion,
    dep: float,
    pairs: _Pairs,
    spacing_m: float,
) -> float | None:
    """Exact check of the candidate departing at ``dep`` against one committed motion: the time
    of the first conflict, None when there is none."""
    w0, w1, live = _overlap_windows(dep, pairs)
    if not live.any():
        return None
    other = pairs.other
    first: float | None = None
    moving = live & ~pairs.goal
    if moving.any():
        windows = _merge(w0[moving], w1[moving])
        first = _windows_conflict(cand, dep, other.motion, other.start_s, windows, spacing_m)
    t_hit = _held_goal_conflict(cand, pairs, w0, live)
    if t_hit is not None:
        first = t_hit if first is None else min(first, t_hit)
    return first


def _overlap_windows(
    dep: float, pairs: _Pairs
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Absolute time windows (start, end) where each chunk pair's times overlap, and which do."""
    w0 = np.maximum(pairs.cand_chunk[:, 0] + dep, pairs.other_t[:, 0])
    w1 = np.minimum(pairs.cand_chunk[:, 1] + dep, pairs.other_t[:, 1])
    return w0, w1, w0 <= w1


def _held_goal_conflict(
    cand: Motion, pairs: _Pairs, w0: NDArray[np.float64], live: NDArray[np.bool_]
) -> float | None:
    """The first time the other's samples meet the candidate standing at its goal (the fixed
    rectangle it holds after arriving), from the earliest live window of the goal's pairs on."""
    held = live & pairs.goal
    if not held.any():
        return None
    other = pairs.other
    t0 = float(w0[held].min()) - other.start_s
    hits = _standing_tau(other.motion, cand.goal)[0]
    hits = hits[hits >= t0] + other.start_s
    return float(hits.min()) if hits.size else None


def _standing_tau(m: Motion, s: Standing) -> tuple[NDArray[np.float64], bool]:
    """Own times of ``m``'s samples meeting ``s``'s footprint, and whether its end pose does.

    Independent of the time window of ``s``: cached per motion and standing pose.
    """
    key = ("standing", s.key)
    hit = m._cache.get(key)
    if hit is None:
        (mx0, my0, mx1, my1), (sx0, sy0, sx1, sy1) = m.box.tolist(), s.box.tolist()
        if mx0 <= sx1 and sx0 <= mx1 and my0 <= sy1 and sy0 <= my1:
            chunks = np.flatnonzero(box_overlap(m.chunk_boxes, s.box[None, :])[:, 0])
            tau = _standing_hits(m, s, chunks)
        else:  # no chunk box can meet it (the motion's box holds them all)
            tau = _EMPTY
        hit = (tau, rect_meets(m.goal.rect, s.rect))
        m._cache[key] = hit
    return hit


def _standing_tau_list(m: Motion, s: Standing) -> tuple[tuple[float, ...], bool]:
    """:func:`_standing_tau` with the times as a tuple of floats (cached beside it; the garbage
    collector leaves such tuples alone)."""
    key = ("standing list", s.key)
    hit = m._cache.get(key)
    if hit is None:
        tau, end_hit = _standing_tau(m, s)
        hit = m._cache[key] = (tuple(tau.tolist()), end_hit)
    return hit


# --- public API ------------------------------------------------------------------------------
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
) -> list[Conflict]:
    out: list[Conflict] = []
    end = math.inf if hold_goal else dep + cand.duration
    cache = cand._cache
    for other in committed:
        if other.end_s < dep or other.start_s > end:
            continue
        if stop_first:
            om = other.motion
            hit = cache.get(("offsets", id(om), hold_goal, spacing_m))  # _offsets', inline
            offsets = (
                hit[1]
                if hit is not None and hit[0] is om
                else _offsets(cand, om, hold_goal, spacing_m)
            )
            known = offsets.conflict(dep, other.start_s)
            if known is None:
                continue
            if known is False:  # in the band: the exact test on the samples left open
                args = _band_args(cand, other.motion, hold_goal, spacing_m, offsets)
                known = band_conflict(dep, other.start_s, *args)
                if known != known:  # NaN: no conflict
                    continue
            out.append(Conflict(float(known), other.owner, "moving"))
            return out
        t = _moving_conflict(cand, dep, _pairs(cand, other, hold_goal), spacing_m)
        if t is not None:
            out.append(Conflict(t, other.owner, "moving"))
    for s in standing:
        if s.end_s < dep or s.start_s > end:
            continue
        tau, end_hit = _standing_tau_list(cand, s)
        # The first sample of the candidate at or after the start of the window (the samples'
        # times are sorted), if it is not after its end: plain floats, the same sums.
        i = bisect_left(tau, s.start_s, key=lambda t: t + dep)
        times = [tau[i] + dep] if i < len(tau) and tau[i] + dep <= s.end_s else []
        if hold_goal and end_hit and max(s.start_s, dep + cand.duration) <= s.end_s:
            times.append(max(s.start_s, dep + cand.duration))
        if times:
            out.append(Conflict(float(min(times)), s.owner, "standing"))
            if stop_first:
                return out
    return out
