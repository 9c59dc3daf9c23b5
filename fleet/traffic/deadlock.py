"""Cycles of waits between AGVs, and an order of departures that breaks one.

A blocked AGV waits on the AGVs whose reservations keep its next leg from being free (who waits on
whom: :attr:`fleet.traffic.manager.TrafficManager.waiting`). A cycle of that relation, of any
length, is a deadlock when the AGVs of it stand still: each keeps the next one's way taken.
:func:`find_cycle` finds one through a given AGV; :func:`rotation` looks for departures that let
every AGV of the cycle leave (each leaves the pose it holds before the AGV waiting on it reaches
that pose), which are then reserved at once.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from fleet.traffic.conflicts import first_conflict
from fleet.traffic.departures import earliest_conflict_free_departure
from fleet.traffic.spacetime import (
    Motion,
    Placed,
    Standing,
)

if TYPE_CHECKING:
    from fleet.traffic.reservations import ReservationTable
    from fleet.traffic.spec import TrafficSpec


def find_cycle(waiting: Mapping[str, Sequence[str]], start: str) -> tuple[str, ...]:
    """A cycle of waits through ``start``: ``(start, b1, ..., bk)`` with ``start`` waiting on
    ``b1``, ..., ``bk`` on ``start``; empty when there is none.

    Depth first, the blockers in the order they are recorded, so the answer is reproducible.
    """
    path: list[str] = [start]
    seen: set[str] = {start}

    def visit(a: str) -> bool:
        for b in waiting.get(a, ()):
            if b == start:
                return True
            if b in seen:
                continue
            seen.add(b)
            path.append(b)
            if visit(b):
                return True
            path.pop()
        return False

    return tuple(path) if visit(start) else ()


@dataclass(frozen=True)
class Leave:
    """One AGV's way out of a cycle: its pending leg (``motion`` to ``goal``) at ``time_s`` (s)."""

    agv: str
    motion: Motion
    goal: str
    time_s: float


def rotation(
    cycle: Sequence[str],
    pending: Mapping[str, tuple[Motion, str]],
    table: ReservationTable,
    ghosts: Mapping[str, set[str]],
    now: float,
    spec: TrafficSpec,
) -> list[Leave] | None:
    """Departures for every AGV of ``cycle`` (in its order) that break it, or None.

    The first AGV departs at its earliest time free of every reservation except the pose its
    successor holds; the successor then must leave that pose before the first one reaches it (one
    search step earlier), on its own pending leg, clear of what is already placed and of the
    poses the earlier AGVs held until they left, and so on round the cycle; the last one's
    successor is the first, whose pose is free from its departure on. Each placed leg also holds
    its goal from its arrival on.

    Parameters
    ----------
    cycle : sequence of str
        ``(a0, a1, ..., ak)``: each waits on the next, ``ak`` on ``a0``.
    pending : mapping
        AGV -> the leg it waits to drive (footprint motion, goal station or holding point).
    table : ReservationTable
        The reservations so far.
    ghosts : mapping
        AGV -> AGVs whose poses it ignores (started on top of each other).
    now : float
        The time (s).
    spec : TrafficSpec
        Search step, lookahead and sample spacings.
    """
    out: list[Leave] = []
    placed: list[Placed] = []
    goals: list[Standing] = []
    left: dict[str, float] = {}
    latest = now + spec.lookahead_s
    n = len(cycle)
    for i, agv in enumerate(cycle):
        leg = pending.get(agv)
        if leg is None:
            return None
        motion, goal = leg
        succ = cycle[(i + 1) % n]
        moving, standing = table.others(agv, now, frozenset(ghosts.get(agv, ())))
        kept: list[Standing] = []
        for s in standing:
            if s.owner in left:
                if s.start_s >= left[s.owner]:
                    continue  # a goal it held before (superseded by its new leg)
                s = s.until(left[s.owner]) if math.isinf(s.end_s) else s
            elif s.owner == succ and math.isinf(s.end_s):
                continue  # it leaves in time (the next step's constraint)
            kept.append(s)
        dep = earliest_conflict_free_departure(
            motion,
            [*moving, *placed],
            [*kept, *goals],
            now,
            latest,
            spec.step_s,
            spacing_m=spec.spacing_m,
            coarse_m=spec.coarse_m,
        )
        if dep.departure_s is None:
            return None
        here = Placed(motion, float(dep.departure_s), agv)
        held = table.open_standing(succ)
        latest = now + spec.lookahead_s
        if succ not in left and i < n - 1 and held is not None:
            touch = first_conflict(here, (), [held], spacing_m=spec.spacing_m)
            if touch is not None:
                latest = touch.time_s - spec.step_s
                if latest < now:
                    return None
        out.append(Leave(agv, motion, goal, here.start_s))
        placed.append(here)
        goals.append(Standing(motion.footprint, motion.end_pose, here.end_s, math.inf, agv))
        left[agv] = here.start_s
    return out


def describe_waits(
    waiting: Mapping[str, tuple[str, ...]], station_of: Mapping[str, str], start: str
) -> str:
    """Who waits on whom from ``start`` on, in words (``A waits on B, B waits on C``).

    ``waiting``: AGV -> the AGVs it waits on; ``station_of``: where each AGV stands or is bound.
    """
    parts: list[str] = []
    seen = {start}
    todo = [start]
    while todo:
        a = todo.pop(0)
        blockers = waiting.get(a, ())
        if not blockers:
            continue
        on = ", ".join(f"{b} (at or bound for {station_of.get(b, '?')})" for b in blockers)
        parts.append(f"{a} waits on {on}")
        for b in blockers:
            if b not in seen:
                seen.add(b)
                todo.append(b)
    return "; ".join(parts) or f"{start} waits on no AGV"


def free_parking(
    travel: Mapping[tuple[str, str, float], float],
    parking: Sequence[str],
    taken: set[str],
    origin: str,
    destination: str,
) -> str | None:
    """The parking station of the quickest empty detour ``origin`` -> it -> ``destination``.

    Free: not in ``taken`` (claimed, or where another AGV stands or is bound: an AGV waiting to
    leave it after giving up its claim, say), and both trips in the AGV's ``travel`` times (s).
    Ties go to the station name.
    """
    best: tuple[float, str] | None = None
    for station in parking:
        if station in taken or station in (origin, destination):
            continue
        legs = ((origin, station, 0.0), (station, destination, 0.0))
        if not all(leg in travel for leg in legs):
            continue
        t = travel[legs[0]] + travel[legs[1]]
        if best is None or (t, station) < best:
            best = (t, station)
    return None if best is None else best[1]
