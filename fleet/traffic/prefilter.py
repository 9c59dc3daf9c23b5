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

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from fleet.traffic.spacetime import Motion, Placed


@dataclass(frozen=True, eq=False)
class SweptBoxes:
    """Boxes swept by a motion from its start up to each chunk, and from each chunk to its end.

    Attributes
    ----------
    starts, ends : ndarray, shape (k,)
        Own start and end times (s) of the chunks.
    prefix, suffix : ndarray, shape (k, 4)
        ``prefix[c]``: box (x0, y0, x1, y1) of chunks 0..c; ``suffix[c]``: of chunks c..k-1.
    goal : ndarray, shape (4,)
        Box of the footprint held at the end pose.
    """

    starts: NDArray[np.float64]
    ends: NDArray[np.float64]
    prefix: NDArray[np.float64]
    suffix: NDArray[np.float64]
    goal: NDArray[np.float64]

    @classmethod
    def of(cls, motion: Motion) -> SweptBoxes:
        b = motion.chunk_boxes
        lo = np.minimum.accumulate(b[:, :2], axis=0)
        hi = np.maximum.accumulate(b[:, 2:], axis=0)
        lo_r = np.minimum.accumulate(b[::-1, :2], axis=0)[::-1]
        hi_r = np.maximum.accumulate(b[::-1, 2:], axis=0)[::-1]
        return cls(
            starts=motion.chunk_t[:, 0],
            ends=motion.chunk_t[:, 1],
            prefix=np.hstack((lo, hi)),
            suffix=np.hstack((lo_r, hi_r)),
            goal=np.asarray(motion.goal.box, dtype=float),
        )

    def until(self, tau: float) -> NDArray[np.float64] | None:
        """Box swept over own times [0, tau] (None when ``tau < 0``)."""
        if tau < 0.0:
            return None
        k = int(np.searchsorted(self.starts, tau, side="right")) - 1
        return self.prefix[max(k, 0)]

    def since(self, tau: float) -> NDArray[np.float64] | None:
        """Box swept over own times [tau, end] (None when the motion has ended by then)."""
        k = int(np.searchsorted(self.ends, tau, side="left"))
        return None if k >= self.ends.size else self.suffix[k]


def _meet(a: NDArray[np.float64] | None, b: NDArray[np.float64] | None) -> bool:
    if a is None or b is None:
        return False
    return bool(a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3])


def may_meet(cand: SweptBoxes, other: SweptBoxes, placed: Placed, now: float) -> bool:
    """Whether a trip departing at ``now`` or later may meet the committed motion ``placed``.

    False is certain: no departure from ``now`` on lets the trip's footprint (moving, or held at
    its goal after arrival) meet ``placed``'s footprint while it moves.
    """
    rest = other.since(now - placed.start_s)
    if rest is None:
        return False
    return _meet(cand.until(placed.end_s - now), rest) or _meet(cand.goal, rest)
