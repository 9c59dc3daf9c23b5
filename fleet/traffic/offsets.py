"""What the exact conflict test of two routes will answer, worked out once per pair of routes.

Whether a candidate motion ``a`` departing at ``dep`` meets a committed motion ``b`` placed at
``s`` depends only on the offset ``δ = dep − s`` (and the two routes). Routes come from a finite
table, so the same pair is tested again and again at new offsets. :class:`PairOffsets` holds, per
pair, two sets of offsets: outside ``maybe`` the exact test
(:func:`fleet.traffic.conflicts._moving_conflict`, samples at most ``h = spacing_m / rate`` s
apart) certainly finds no conflict, and inside ``sure`` it certainly finds one. Only offsets in
between (a band at the edges of each conflict, about a coarse sample wide) are left to the exact
test, so its answers, and with them every wait of a run, stay exactly what they were.

Both sets come from coarse samples of the two motions (:meth:`Motion.coarse`): every time in a
sample's span lies within ``g`` of footprint motion of it. Footprints grown by ``g`` hold the
footprint over the whole span (a superset: ``maybe``); footprints shrunk by ``g`` lie inside it
over the whole span, so where the shrunk one of span ``i`` meets those of a run of consecutive
spans ``j..j'`` of the other, the footprints meet at every pair of times of span ``i`` and of the
run, and at an offset that keeps them together for ``h`` s or longer one of the exact test's
samples falls among those times (``sure``). The goal the
candidate holds after arriving is met at an offset iff the other still meets it afterwards: a
threshold on the offset, from the cached samples of the other meeting it.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from fleet.traffic.rects import Rects, rects_intersect
from fleet.traffic.spacetime import box_overlap
from planner.geometry.collision import Footprint

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from fleet.traffic.spacetime import Motion

#: Coarse sample spacing (m of footprint motion) of the two sets: finer narrows the band left to
#: the exact test and costs more pairs of samples once per pair of routes.
COARSE_M = 0.4
#: Slack (s, m) kept against rounding on every bound.
_EPS = 1e-6


def _resized(fp: Footprint, g: float) -> Footprint | None:
    """``fp`` grown by ``g`` (m) on every side (shrunk for ``g < 0``; None when nothing is left)."""
    front, rear, half = fp.front_m + g, fp.rear_m + g, fp.half_width_m + g
    if min(front + rear, half) <= 0.0:
        return None
    return Footprint(front_m=front, rear_m=rear, half_width_m=half)


def _box_of(fp: Footprint, poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """Axis-aligned boxes (n, 4) of ``fp`` at poses (n, 3)."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    off = fp.center_offset_m
    cx, cy = poses[:, 0] + off * c, poses[:, 1] + off * s
    ex = fp.half_length_m * np.abs(c) + fp.half_width_m * np.abs(s)
    ey = fp.half_length_m * np.abs(s) + fp.half_width_m * np.abs(c)
    return np.column_stack((cx - ex, cy - ey, cx + ex, cy + ey))


def _merged(
    lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Union of closed intervals [lo, hi] as sorted disjoint tuples of starts and ends."""
    if lo.size == 0:
        return (), ()
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    run_hi = np.maximum.accumulate(hi)
    start = np.ones(lo.size, dtype=bool)
    start[1:] = lo[1:] > run_hi[:-1]
    ends = np.maximum.reduceat(hi, np.flatnonzero(start))
    return tuple(lo[start].tolist()), tuple(ends.tolist())


def _start(interval: tuple[float, float]) -> float:
    return interval[0]


def _runs(
    i: NDArray[np.intp], j: NDArray[np.intp]
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Pairs (i, j) sorted by i, then j, as runs of consecutive j with the same i: each run's
    i, first j and last j."""
    head = np.ones(i.size, dtype=bool)
    head[1:] = (i[1:] != i[:-1]) | (j[1:] != j[:-1] + 1)
    first = np.flatnonzero(head)
    last = np.append(first[1:] - 1, i.size - 1) if first.size else first
    return i[first], j[first], j[last]


@dataclass(frozen=True, eq=False)
class PairOffsets:
    """Offsets ``δ = dep − s`` of a pair of motions at which the exact test's answer is known.

    Attributes
    ----------
    maybe_lo, maybe_hi : tuple of float
        Sorted disjoint closed intervals (s): outside them no conflict.
    sure_lo, sure_hi : tuple of float
        Sorted disjoint closed intervals (s): inside them a conflict.
    witness_lo, witness_reach : tuple of float, length w
        The pairs (a span of the candidate, a run of spans of the other) the ``sure`` intervals
        are the union of: their intervals' starts (sorted) and the running maximum of their ends
        (plain tuples: :meth:`conflict` looks up one offset at a time, and tuples of floats
        are left alone by the garbage collector).
    witness_arg : tuple of int, length w
        For each w, the pair (of the first ``w + 1``) whose end is ``witness_reach[w]``.
    witness_a0, witness_b0 : tuple of float, length w
        Starts of each pair's span and run (own times, s): at offset δ in the pair's interval
        the footprints meet at the candidate's own time ``max(a0, b0 − δ)``.
    runs : ndarray, shape (r, 6)
        The pairs (a span of the candidate, a run of spans of the other) whose grown footprints
        meet, the ``maybe`` intervals' union: each one's interval of offsets (lo, hi), the span
        (a0, a1) and the run (b0, b1), own times (s).
    held_tau : float
        The last own time (s) of the other at which it meets the candidate's goal held
        (-inf: never, or the goal is not held): they meet iff ``δ <= held_tau − duration``.
    duration : float
        The candidate's duration (s).
    """

    maybe_lo: tuple[float, ...]
    maybe_hi: tuple[float, ...]
    sure_lo: tuple[float, ...]
    sure_hi: tuple[float, ...]
    witness_lo: tuple[float, ...]
    witness_reach: tuple[float, ...]
    witness_arg: tuple[int, ...]
    witness_a0: tuple[float, ...]
    witness_b0: tuple[float, ...]
    runs: NDArray[np.float64]
    held_tau: float
    duration: float

    def conflict(self, dep: float, start_s: float) -> float | bool | None:
        """The exact test's answer for the candidate departing at ``dep`` (s) and the other
        placed at ``start_s`` (s): the absolute time (s) of a conflict, None (no conflict), or
        False (not known: run the exact test)."""
        d = dep - start_s
        held = self.held_tau - self.duration
        if d <= held - _EPS:
            return start_s + self.held_tau  # the other meets the goal after the arrival
        k = bisect_right(self.sure_lo, d) - 1
        if k >= 0 and d <= self.sure_hi[k]:
            # A pair of spans whose interval holds d: the first of those sorted by start whose
            # end reaches d (the running maximum of the ends says which).
            m = self.witness_arg[bisect_right(self.witness_lo, d) - 1]
            return dep + max(self.witness_a0[m], self.witness_b0[m] - d)
        if d <= held + _EPS:
            return False
        k = bisect_right(self.maybe_lo, d) - 1
        if k >= 0 and d <= self.maybe_hi[k]:
            return False
        return None

    def moving_windows(self, d: float) -> list[tuple[float, float]]:
        """Own times of the candidate (sorted disjoint closed intervals, s) outside which its
        moving footprint cannot meet the other's at offset ``d`` (s): the footprints meet at
        (τ, τ + d) only if the grown ones of the spans holding τ and τ + d do."""
        r = self.runs
        sel = r[(r[:, 0] <= d) & (d <= r[:, 1])].tolist()
        # A handful of runs: plain floats (the same arithmetic, and _merged's union, which
        # sorts stably by start, as sorted() does).
        out: list[tuple[float, float]] = []
        rows = [(max(a0, b0 - d) - _EPS, min(a1, b1 - d) + _EPS) for _, _, a0, a1, b0, b1 in sel]
        for lo, hi in sorted(rows, key=_start):
            if out and lo <= out[-1][1]:
                if hi > out[-1][1]:
                    out[-1] = (out[-1][0], hi)
            else:
                out.append((lo, hi))
        return out

    @classmethod
    def of(cls, a: Motion, b: Motion, held_tau: float | None, spacing_m: float) -> PairOffsets:
        """The sets of candidate ``a`` against ``b``.

        ``held_tau``: the last own time (s) of ``b`` at which it meets ``a``'s goal held (None:
        the goal is not held, or ``b`` never meets it); ``spacing_m`` as in the exact test.
        """
        sets = _PairSets.cached(a, b, spacing_m)
        lo, hi = sets.lo, sets.hi
        reach = np.maximum.accumulate(hi) if hi.size else hi
        arg = np.maximum.accumulate(np.where(hi == reach, np.arange(hi.size), 0))
        sure_lo, sure_hi = _merged(lo, hi)
        return cls(
            sets.maybe_lo,
            sets.maybe_hi,
            sure_lo,
            sure_hi,
            tuple(lo.tolist()),
            tuple(reach.tolist()),
            tuple(arg.tolist()),
            tuple(sets.a0.tolist()),
            tuple(sets.b0.tolist()),
            sets.runs,
            -math.inf if held_tau is None else held_tau,
            a.duration,
        )


@dataclass(frozen=True, eq=False)
class _PairSets:
    """The offsets of a pair of motions, the candidate's goal aside (see :class:`PairOffsets`):
    the ``maybe`` intervals, the ``sure`` pairs sorted by start (lo, hi, a0, b0) and the runs.

    Symmetric: the candidate ``b`` against ``a`` meets at offset −δ where ``a`` against ``b``
    meets at δ, in the same pairs of spans; so the sets of (b, a) are those of (a, b) negated,
    with the roles of span and run swapped (the arguments hold either way round).
    """

    maybe_lo: tuple[float, ...]
    maybe_hi: tuple[float, ...]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    a0: NDArray[np.float64]
    b0: NDArray[np.float64]
    runs: NDArray[np.float64]

    @classmethod
    def cached(cls, a: Motion, b: Motion, spacing_m: float) -> _PairSets:
        """The sets of (a, b): cached per pair, worked out from those of (b, a) when known."""
        hit = a._cache.get(("pair sets", id(b), spacing_m))
        if hit is not None and hit[0] is b:
            return cast("_PairSets", hit[1])
        back = b._cache.get(("pair sets", id(a), spacing_m))
        if back is not None and back[0] is a:
            sets = cast("_PairSets", back[1]).reversed()
        else:
            sets = cls.of(a, b, spacing_m)
        a._cache[("pair sets", id(b), spacing_m)] = (b, sets)
        return sets

    def reversed(self) -> _PairSets:
        """The sets of the other way round."""
        order = np.argsort(-self.hi, kind="stable")
        r = self.runs
        return _PairSets(
            tuple([-v for v in reversed(self.maybe_hi)]),
            tuple([-v for v in reversed(self.maybe_lo)]),
            -self.hi[order],
            -self.lo[order],
            self.b0[order],
            self.a0[order],
            np.column_stack((-r[:, 1], -r[:, 0], r[:, 4], r[:, 5], r[:, 2], r[:, 3])),
        )

    @classmethod
    def of(cls, a: Motion, b: Motion, spacing_m: float) -> _PairSets:
        ca, cb = _Coarse.of(a), _Coarse.of(b)
        # Footprints meet only where their chunk boxes do: only samples whose spans reach such a
        # chunk can meet (the pairs of the others are left out, not merely filtered).
        near = box_overlap(a.chunk_boxes, b.chunk_boxes)
        ka = np.flatnonzero(ca.reaching(np.any(near, axis=1)))
        kb = np.flatnonzero(cb.reaching(np.any(near, axis=0)))
        ii, jj = np.nonzero(box_overlap(ca.boxes[ka], cb.boxes[kb]))
        ii, jj = ka[ii], kb[jj]
        meet = rects_intersect(ca.big, ii, cb.big, jj)
        ii, jj = ii[meet], jj[meet]
        sa, sb = ca.spans, cb.spans
        # Spans i (own times of a) and j (of b) hold (τ, τ + δ) for δ in [b0 − a1, b1 − a0].
        # The pairs come by i, then j: the intervals of a run of consecutive j with the same i
        # overlap one another (b's spans are contiguous), so the run is one interval.
        i, j, j_end = _runs(ii, jj)
        runs = np.column_stack(
            (
                sb[j, 0] - sa[i, 1] - _EPS,
                sb[j_end, 1] - sa[i, 0] + _EPS,
                sa[i, 0],
                sa[i, 1],
                sb[j, 0],
                sb[j_end, 1],
            )
        )
        maybe_lo, maybe_hi = _merged(runs[:, 0], runs[:, 1])
        lo = hi = a0 = b0 = np.zeros(0)
        if ca.small is not None and cb.small is not None and ii.size:
            sure = rects_intersect(ca.small, ii, cb.small, jj)
            # The shrunk footprints meet over a run of consecutive spans j.. of b (with the same
            # span i of a): the footprints meet at every (τ, τ + δ) with τ in span i and τ + δ
            # in the run's spans, together for at least the exact test's sample spacing when δ is
            # in [h + b0 − a1, b1 − a0 − h] (b0, b1: the run's start and end; some slack in h).
            i, j, j_end = _runs(ii[sure], jj[sure])
            h = spacing_m / max(a.interior_rate_mps, b.interior_rate_mps, 1e-9) + _EPS
            lo = h + sb[j, 0] - sa[i, 1]
            hi = sb[j_end, 1] - sa[i, 0] - h
            keep = (lo <= hi) & (sa[i, 1] - sa[i, 0] >= h) & (sb[j_end, 1] - sb[j, 0] >= h)
            order = np.argsort(lo[keep], kind="stable")
            lo, hi = lo[keep][order], hi[keep][order]
            a0, b0 = sa[i[keep][order], 0], sb[j[keep][order], 0]
        return cls(maybe_lo, maybe_hi, lo, hi, a0, b0, runs)


@dataclass(frozen=True, eq=False)
class _Coarse:
    """A motion's coarse samples with their footprints grown and shrunk by the samples' reach."""

    spans: NDArray[np.float64]  # (k, 2) own times each sample stands for
    big: Rects
    small: Rects | None
    boxes: NDArray[np.float64]  # (k, 4) boxes of the grown footprints
    first_chunk: NDArray[np.intp]  # (k,) the first chunk each sample's span reaches
    stop_chunk: NDArray[np.intp]  # (k,) one past the last (at least first_chunk)

    @classmethod
    def of(cls, m: Motion) -> _Coarse:
        key = ("offsets", COARSE_M)
        hit = m._cache.get(key)
        if hit is None:
            t, spans, g = m.coarse(COARSE_M)
            poses = m.poses_at(t)
            big = _resized(m.footprint, g + _EPS)
            assert big is not None
            small = _resized(m.footprint, -g - _EPS)
            ct = m.chunk_t
            first = np.searchsorted(ct[:, 1], spans[:, 0], side="left")
            last = np.searchsorted(ct[:, 0], spans[:, 1], side="right") - 1
            hit = m._cache[key] = cls(
                spans,
                Rects.of(big, poses),
                None if small is None else Rects.of(small, poses),
                _box_of(big, poses),
                first,
                np.maximum(last + 1, first),
            )
        return cast("_Coarse", hit)

    def reaching(self, chunks: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Which samples' spans reach one of the motion's ``chunks`` (a mask over its chunks)."""
        count = np.concatenate(([0], np.cumsum(chunks)))
        out: NDArray[np.bool_] = count[self.stop_chunk] > count[self.first_chunk]
        return out
