"""The reservation table: every AGV's committed trajectories and the poses it holds."""

from __future__ import annotations

import math
from collections.abc import Set as AbstractSet
from typing import Any

from fleet.traffic.spacetime import Placed, Pose, Standing
from planner.geometry.collision import Footprint


class ReservationTable:
    """Committed motions and standing footprints, per AGV.

    Each AGV has a timeline: it stands at a pose (open-ended), commits a trip departing at some
    time (its standing ends there), and stands at the trip's end pose from its arrival on. Closing
    a standing window only shrinks it, so every plan already checked against it stays valid.
    """

    def __init__(self) -> None:
        self._moving: dict[str, list[Placed]] = {}
        self._standing: dict[str, list[Standing]] = {}

    def stand(self, owner: str, footprint: Footprint, pose: Pose, start_s: float) -> None:
        """``owner`` holds ``pose`` from ``start_s`` (s) on, open-ended."""
        self._close(owner, start_s)
        self._standing.setdefault(owner, []).append(
            Standing(footprint, pose, start_s, math.inf, owner)
        )
        self._moving.setdefault(owner, [])

    def commit(self, placed: Placed) -> None:
        """``placed.owner`` departs at ``placed.start_s`` and then stands at the trip's end."""
        owner = placed.owner
        self._close(owner, placed.start_s)
        self._moving.setdefault(owner, []).append(placed)
        self._standing.setdefault(owner, []).append(
            placed.motion.goal.held(placed.end_s, math.inf, owner)
        )

    def _close(self, owner: str, t: float) -> None:
        held = self._standing.get(owner)
        if held and math.isinf(held[-1].end_s):
            held[-1] = held[-1].until(t)

    def open_standing(self, owner: str) -> Standing | None:
        """The pose ``owner`` holds open-ended (None while no such pose is held)."""
        held = self._standing.get(owner)
        if held and math.isinf(held[-1].end_s):
            return held[-1]
        return None

    def others(
        self, owner: str, now: float, skip_standing: AbstractSet[str] = frozenset()
    ) -> tuple[list[Placed], list[Standing]]:
        """Reservations of every other AGV that end at or after ``now`` (s).

        ``skip_standing`` names AGVs whose standing footprints are left out.
        """
        moving: list[Placed] = []
        for o, ps in self._moving.items():
            if o != owner and ps and ps[-1].end_s >= now:
                if len(ps) == 1 or ps[-2].end_s < now:
                    moving.append(ps[-1])  # the usual case: only the last one is live
                else:
                    moving += _live(ps, now)
        standing: list[Standing] = []
        for o, ss in self._standing.items():
            if o != owner and o not in skip_standing and ss and ss[-1].end_s >= now:
                if len(ss) == 1 or ss[-2].end_s < now:
                    standing.append(ss[-1])
                else:
                    standing += _live(ss, now)
        return moving, standing

    def prune(self, before_s: float) -> None:
        """Forget reservations that ended before ``before_s`` (s)."""
        for o in self._moving:
            self._moving[o] = [p for p in self._moving[o] if p.end_s >= before_s]
        for o in self._standing:
            self._standing[o] = [s for s in self._standing[o] if s.end_s >= before_s]

    def owners(self) -> list[str]:
        return sorted(set(self._moving) | set(self._standing))


def _live(items: list[Placed] | list[Standing], now: float) -> list[Any]:
    """The items of one AGV's timeline (in order, so ending in order) that end at or after now."""
    k = len(items)
    while k and items[k - 1].end_s >= now:
        k -= 1
    return items[k:]
