"""A cheap, conservative prefilter of the committed motions a trip's reservation must be checked
against: by time window and swept bounding box.

A trip departing at ``dep >= now`` can meet another AGV's committed motion (placed from ``s`` to
``e``) only while both move: at own times ``tau <= e - now`` of the trip and ``t >= now - s`` of
the other. So the box swept by the trip's first ``e - now`` seconds must meet the box swept by the
other's remainder; or, since the trip then holds its goal, the goal footprint must meet that
remainder. The boxes are the motions' chunk boxes
(:attr:`fleet.traffic.spacetime.Motion.chunk_boxes`,
which hold the footprint between samples too), accumulated from the start (prefix) and from the
end (suffix) once per motion, so one test costs two binary searches.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fleet.traffic.spacetime import Motion, Placed

#: An axis-aligned box (x0, y0, x1, y1), m.
Box = tuple[float, ...]


@dataclass(frozen=True, eq=False)
class SweptBoxes:
    """Boxes swept by a motion from its start up to each chunk, and from each chunk to its end.

    Plain lists (the tests look up one chunk at a time: bisect on a list is cheaper than numpy
    on a scalar).

    Attributes
    ----------
    starts, ends : list of float, length k
        Own start and end times (s) of the chunks.
    prefix, suffix : list of (x0, y0, x1, y1), length k
        ``prefix[c]``: box of chunks 0..c; ``suffix[c]``: of chunks c..k-1.
    goal : (x0, y0, x1, y1)
        Box of the footprint held at the end pose.
    """

    starts: list[float]
    ends: list[float]
    prefix: list[Box]
    suffix: list[Box]
    goal: Box

    @classmethod
    def of(cls, motion: Motion) -> SweptBoxes:
        b = motion.chunk_boxes
        lo = np.minimum.accumulate(b[:, :2], axis=0)
        hi = np.maximum.accumulate(b[:, 2:], axis=0)
        lo_r = np.minimum.accumulate(b[::-1, :2], axis=0)[::-1]
        hi_r = np.maximum.accumulate(b[::-1, 2:], axis=0)[::-1]
        return cls(
            starts=motion.chunk_t[:, 0].tolist(),
            ends=motion.chunk_t[:, 1].tolist(),
            prefix=[tuple(r) for r in np.hstack((lo, hi)).tolist()],
            suffix=[tuple(r) for r in np.hstack((lo_r, hi_r)).tolist()],
            goal=tuple(np.asarray(motion.goal.box, dtype=float).tolist()),
        )

    def until(self, tau: float) -> Box | None:
        """Box swept over own times [0, tau] (None when ``tau < 0``)."""
        if tau < 0.0:
            return None
        k = bisect_right(self.starts, tau) - 1
        return self.prefix[max(k, 0)]

    def since(self, tau: float) -> Box | None:
        """Box swept over own times [tau, end] (None when the motion has ended by then)."""
        k = bisect_left(self.ends, tau)
        return None if k >= len(self.ends) else self.suffix[k]


def _meet(a: Box | None, b: Box | None) -> bool:
    if a is None or b is None:
        return False
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def may_meet(cand: SweptBoxes, other: SweptBoxes, placed: Placed, now: float) -> bool:
    """Whether a trip departing at ``now`` or later may meet the committed motion ``placed``.

    False is certain: no departure from ``now`` on lets the trip's footprint (moving, or held at
    its goal after arrival) meet ``placed``'s footprint while it moves.
    """
    rest = other.since(now - placed.start_s)
    if rest is None:
        return False
    return _meet(cand.until(placed.end_s - now), rest) or _meet(cand.goal, rest)


def near_motions(
    cand: SweptBoxes, swept: dict[int, SweptBoxes], moving: list[Placed], now: float
) -> list[Placed]:
    """The motions of ``moving`` that :func:`may_meet` keeps (those without boxes in ``swept``,
    keyed by the id of their motion, too): its test inlined, as this runs for every leg."""
    out = []
    starts, prefix, goal = cand.starts, cand.prefix, cand.goal
    gx0, gy0, gx1, gy1 = goal
    for p in moving:
        other = swept.get(id(p.motion))
        if other is None:
            out.append(p)
            continue
        k = bisect_left(other.ends, now - p.start_s)  # other.since
        if k >= len(other.ends):
            continue
        ox0, oy0, ox1, oy1 = other.suffix[k]
        tau = p.end_s - now  # cand.until
        if tau >= 0.0:
            j = bisect_right(starts, tau) - 1
            x0, y0, x1, y1 = prefix[max(j, 0)]
            if x0 <= ox1 and ox0 <= x1 and y0 <= oy1 and oy0 <= y1:
                out.append(p)
                continue
        if gx0 <= ox1 and ox0 <= gx1 and gy0 <= oy1 and oy0 <= gy1:
            out.append(p)
    return out
