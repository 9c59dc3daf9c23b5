"""The search for the earliest conflict-free departure of a trip, from cheap supersets of the
departures that may conflict down to the exact test (:mod:`fleet.traffic.conflicts`).

For each committed motion a superset of the departures that may meet it is computed once per
pair of routes (coarse samples, footprints grown to cover the motion between them; cached,
shifted by the other's start), and for each standing footprint from the candidate's samples that
meet it; the departures on the search grid outside them, and those near their edges, are
checked exactly, in order (which ones: :func:`fleet.traffic.kernels.grid_candidates`, a
compiled loop). :func:`may_conflict` is the same superset as a cheap yes/no.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from fleet.traffic.conflicts import _EMPTY, _first_conflicts, _merge, _standing_tau
from fleet.traffic.kernels import grid_candidates
from fleet.traffic.rects import Rects, rects_intersect
from fleet.traffic.spacetime import (
    Conflict,
    Departure,
    Motion,
    Placed,
    Standing,
    box_overlap,
)
from planner.errors import PlannerError
from planner.geometry.collision import Footprint

if TYPE_CHECKING:
    from collections.abc import Sequence


def _inside(d: NDArray[np.float64], merged: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which of ``d`` lie strictly inside one of the disjoint sorted open intervals."""
    if merged.shape[0] == 0:
        return np.zeros(d.shape, dtype=bool)
    k = np.searchsorted(merged[:, 0], d, side="left") - 1
    ok = k >= 0
    kk = np.maximum(k, 0)
    return ok & (d > merged[kk, 0]) & (d < merged[kk, 1])


def _standing_bad(cand: Motion, s: Standing, hold_goal: bool) -> NDArray[np.float64]:
    """Departures (merged open intervals) at which the candidate meets the standing footprint."""
    tau, end_hit = _standing_tau(cand, s)
    margin = 2.0 * cand.max_step_m / max(cand.max_rate_mps, 1e-9)
    if math.isinf(s.end_s) and tau.size:  # held for good: one interval, from the earliest start
        # The earliest start s - τ - margin is that of the last τ (rounding keeps the order).
        start = -math.inf if hold_goal and end_hit else s.start_s - float(tau[-1]) - margin
        return np.array([[start, math.inf]])
    lo = s.start_s - tau - margin
    hi = s.end_s - tau + margin
    if hold_goal and end_hit:
        lo = np.append(lo, -math.inf)
        hi = np.append(hi, s.end_s - cand.duration)
    return _merge(lo, hi)


def _grown(fp: Footprint, g: float) -> Footprint:
    return Footprint(front_m=fp.front_m + g, rear_m=fp.rear_m + g, half_width_m=fp.half_width_m + g)


def _coarse_rects(
    m: Motion, coarse_m: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], Rects]:
    """The coarse samples' times and spans (:meth:`Motion.coarse`), and the footprint grown by
    their reach at each (cached per motion and spacing)."""
    key = ("coarse rects", coarse_m)
    hit = m._cache.get(key)
    if hit is None:
        t, spans, g = m.coarse(coarse_m)
        hit = m._cache[key] = (t, spans, Rects.of(_grown(m.footprint, g), m.poses_at(t)))
    return hit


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
        ta, sa, ra = _coarse_rects(cand, coarse_m)
        tb, sb, rb = _coarse_rects(other, coarse_m)
        # A coarse sample stands for a span of time that may reach into the neighbouring chunks.
        grow = near.copy()
        grow[1:] |= near[:-1]
        grow[:-1] |= near[1:]
        near = grow.copy()
        near[:, 1:] |= grow[:, :-1]
        near[:, :-1] |= grow[:, 1:]
        ca = np.minimum((ta / cand.chunk_s).astype(np.intp), near.shape[0] - 1)
        cb = np.minimum((tb / other.chunk_s).astype(np.intp), near.shape[1] - 1)
        # Only the samples in a chunk near one of the other's (the same pairs, in the same order).
        rows = np.any(near, axis=1)
        cols = np.any(near, axis=0)
        ka, kb = np.flatnonzero(rows[ca]), np.flatnonzero(cols[cb])
        si, sj = np.nonzero(near[ca[ka]][:, cb[kb]])
        si, sj = ka[si], kb[sj]
        meet = rects_intersect(ra, si, rb, sj)
        si, sj = si[meet], sj[meet]
        # τ in the candidate's span i and t in the other's span j: d = t − τ. The intervals of
        # consecutive spans j with the same i overlap (the spans are contiguous): one per run.
        head = np.ones(si.size, dtype=bool)
        head[1:] = (si[1:] != si[:-1]) | (sj[1:] != sj[:-1] + 1)
        first = np.flatnonzero(head)
        last = np.append(first[1:] - 1, si.size - 1) if first.size else first
        lo_list.append(sb[sj[first], 0] - sa[si[first], 1] - 1e-6)
        hi_list.append(sb[sj[last], 1] - sa[si[first], 0] + 1e-6)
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
    at_earliest: Conflict | None = None,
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
    at_earliest : Conflict, optional
        The conflict the exact check already found at ``earliest`` with these reservations
        (the caller tried that departure first): taken as that check's answer.

    Returns
    -------
    Departure
    """
    if not (math.isfinite(step) and step > 0.0):
        raise PlannerError(f"departure step must be positive, got {step}")
    if not (math.isfinite(earliest) and latest >= earliest):
        raise PlannerError(f"departure window [{earliest}, {latest}] is empty")
    n = math.floor((latest - earliest) / step + 1e-9) + 1
    horizon_end = math.inf if hold_goal else latest + candidate.duration
    live = [c for c in committed if c.end_s >= earliest and c.start_s <= horizon_end]
    live_standing = [s for s in standing if s.end_s >= earliest and s.start_s <= horizon_end]
    # Departures that may meet each committed motion (a superset, relative to its start) and
    # each standing footprint: sorted disjoint open intervals per reservation. Those strictly
    # inside a standing one's, or deeper than edge_s inside the union of the moving ones, are
    # skipped (near an edge of a moving superset, which is loose, a departure may be free).
    bads = [_pair_bad(candidate, c.motion, hold_goal, coarse_m) for c in live]
    rows = np.concatenate(bads) if len(bads) > 1 else bads[0] if bads else np.zeros((0, 2))
    sizes = np.array([b.shape[0] for b in bads], dtype=np.int64)
    shifts = np.array([c.start_s for c in live], dtype=float)
    held = [_standing_tau(candidate, s) for s in live_standing]
    taus = np.concatenate([tau for tau, _ in held]) if held else _EMPTY
    tau_sizes = np.array([tau.size for tau, _ in held], dtype=np.int64)
    windows = np.array(
        [(s.start_s, s.end_s, float(hit)) for s, (_, hit) in zip(live_standing, held, strict=True)]
    ).reshape(-1, 3)
    margin = 2.0 * candidate.max_step_m / max(candidate.max_rate_mps, 1e-9)
    todo, deps, first_inside = grid_candidates(
        earliest,
        step,
        n,
        edge_s,
        rows,
        sizes,
        shifts,
        taus,
        tau_sizes,
        windows,
        margin,
        candidate.duration,
        hold_goal,
    )
    owners = [c.owner for c in live] + [s.owner for s in live_standing]
    found: list[tuple[int, Conflict]] = []
    checks = 0
    answer: int | None = None
    for k in todo.tolist():
        dep = float(deps[k])
        checks += 1
        if k == 0 and at_earliest is not None:
            final = [at_earliest]
        else:
            final = _first_conflicts(
                candidate,
                dep,
                live,
                live_standing,
                hold_goal,
                spacing_m,
                stop_first=True,
            )
        if final:  # the sets above are sampled: a rare miss, keep searching
            found.append((k, final[0]))
            continue
        answer = k
        break
    end = n if answer is None else answer
    # The first departure of the grid inside each reservation's superset, before the answer.
    for r, first in enumerate(first_inside.tolist()):
        if first < end:
            kind = "moving" if r < len(live) else "standing"
            found.append((first, Conflict(float(deps[first]), owners[r], kind)))
    seen: dict[str, Conflict] = {}
    for _, c in sorted(found, key=lambda kc: kc[0]):
        seen.setdefault(c.owner, c)
    departure = None if answer is None else float(deps[answer])
    return Departure(departure, float(earliest), tuple(seen.values()), checks)
