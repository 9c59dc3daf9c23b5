"""The reservation table: every AGV's committed trajectories and the poses it holds."""

from __future__ import annotations

import math
from collections.abc import Set as AbstractSet
from typing import Any

from fleet.traffic.spacetime import Placed, Pose, Standing
from planner.geometry.collision import Footprint

#: Items a timeline holds before a commit forgets those that are over.
_KEPT = 4


class ReservationTable:
    """Committed motions and standing footprints, per AGV.

    Each AGV has a timeline: it stands at a pose (open-ended), commits a trip departing at some
    time (its standing ends there), and stands at the trip's end pose from its arrival on. Closing
    a standing window only shrinks it, so every plan already checked against it stays valid.

    Each AGV's timeline is one entry, its motions and its held poses side by side, in the order
    the AGVs first reserved: :meth:`others` lists the live reservations of a request in one pass.
    """

    def __init__(self) -> None:
        # owner -> (its committed motions, its held poses), each list in time order
        self._timelines: dict[str, tuple[list[Placed], list[Standing]]] = {}

    def _timeline(self, owner: str) -> tuple[list[Placed], list[Standing]]:
        line = self._timelines.get(owner)
        if line is None:
            line = self._timelines[owner] = ([], [])
        return line

    def stand(self, owner: str, footprint: Footprint, pose: Pose, start_s: float) -> None:
        """``owner`` holds ``pose`` from ``start_s`` (s) on, open-ended."""
        held = self._timeline(owner)[1]
        _close(held, start_s)
        held.append(Standing(footprint, pose, start_s, math.inf, owner))

    def commit(self, placed: Placed, forget_before_s: float = -math.inf) -> None:
        """``placed.owner`` departs at ``placed.start_s`` and then stands at the trip's end.

        The owner's reservations that ended before ``forget_before_s`` (s) are forgotten: a run
        forgets what is over as it goes, so that a reservation lives about as long as its trip
        (and the garbage collector seldom meets one).
        """
        owner = placed.owner
        line = self._timelines.get(owner)
        moving, held = line if line is not None else self._timeline(owner)
        # Forgotten in batches: a timeline keeps its last few items (which :meth:`others` reads
        # from the end), and a commit seldom pays for the scan.
        if len(moving) > _KEPT:
            _forget(moving, forget_before_s)
        if len(held) > _KEPT:
            _forget(held, forget_before_s)
        _close(held, placed.start_s)
        moving.append(placed)
        held.append(placed.motion.goal.held(placed.end_s, math.inf, owner))

    def open_standing(self, owner: str) -> Standing | None:
        """The pose ``owner`` holds open-ended (None while no such pose is held)."""
        line = self._timelines.get(owner)
        if line and line[1] and math.isinf(line[1][-1].end_s):
            return line[1][-1]
        return None

    def others(
        self, owner: str, now: float, skip_standing: AbstractSet[str] = frozenset()
    ) -> tuple[list[Placed], list[Standing]]:
        """Reservations of every other AGV that end at or after ``now`` (s).

        ``skip_standing`` names AGVs whose standing footprints are left out.
        """
        moving: list[Placed] = []
        standing: list[Standing] = []
        for o, (ps, ss) in self._timelines.items():
            if o == owner:
                continue
            if ps and ps[-1].end_s >= now:
                if len(ps) == 1 or ps[-2].end_s < now:
                    moving.append(ps[-1])  # the usual case: only the last one is live
                else:
                    moving += _live(ps, now)
            if ss and ss[-1].end_s >= now and o not in skip_standing:
                if len(ss) == 1 or ss[-2].end_s < now:
                    standing.append(ss[-1])
                else:
                    standing += _live(ss, now)
        return moving, standing

    def owners(self) -> list[str]:
        return sorted(self._timelines)


def _close(held: list[Standing], t: float) -> None:
    """End the open-ended pose of a timeline at ``t`` (s; not before its start)."""
    if held:
        last = held[-1]
        if last.end_s == math.inf:
            held[-1] = last.held(last.start_s, max(t, last.start_s), last.owner)


def _forget(items: list[Placed] | list[Standing], before_s: float) -> None:
    """Drop the items of one AGV's timeline (in order, so ending in order) that ended before
    ``before_s`` (s)."""
    k = 0
    while k < len(items) and items[k].end_s < before_s:
        k += 1
    if k:
        del items[:k]


def _live(items: list[Placed] | list[Standing], now: float) -> list[Any]:
    """The items of one AGV's timeline (in order, so ending in order) that end at or after now."""
    k = len(items)
    while k and items[k - 1].end_s >= now:
        k -= 1
    return items[k:]
