"""Which leg of a trip is free: the space-time tests of the traffic manager, cheap to exact.

The checks go from cheap to exact: the held poses a leg meets at all (cached per route and pose);
an AGV held at the leg's goal, or arriving there to stay, blocks without a search; committed
motions by time window and swept box (:mod:`fleet.traffic.prefilter`); one exact test
(:func:`fleet.traffic.conflicts.conflict_free`'s) of leaving at the time asked; the search for the
earliest conflict-free departure (:func:`fleet.traffic.departures.earliest_conflict_free_departure`)
only when that fails. Motions and their cached pair tests are shared by every run of a route
table (pure functions of the routes).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from fleet.errors import FleetError
from fleet.traffic.conflicts import _first_conflicts, _standing_tau
from fleet.traffic.departures import earliest_conflict_free_departure
from fleet.traffic.holding import next_legs
from fleet.traffic.prefilter import SweptBoxes, near_motions
from fleet.traffic.rects import rect_meets
from fleet.traffic.spacetime import (
    Conflict,
    Motion,
    Placed,
    Standing,
)

if TYPE_CHECKING:
    from fleet.routes import RouteTable
    from fleet.traffic.spec import TrafficSpec
    from planner.vehicle.parameters import Vehicle

#: A leg: its goal (station or holding point), its footprint motion, its departure (s).
Leg = tuple[str, Motion, float]


class LegTests:
    """The footprint motions of a route table's legs, and the tests of whether one is free.

    Parameters
    ----------
    route_table : RouteTable
        The planned trajectories (its ``memo`` keeps the motions for every run in the process).
    vehicles : mapping
        Vehicle type -> vehicle.
    spec : TrafficSpec
        Clearance, sample spacings, search step and lookahead.
    """

    def __init__(
        self, route_table: RouteTable, vehicles: dict[str, Vehicle], spec: TrafficSpec
    ) -> None:
        self.routes = route_table
        self.vehicles = vehicles
        self.spec = spec
        memo = route_table.memo.setdefault(
            ("traffic", spec.clearance_m, spec.spacing_m), ({}, {}, {}, {}, {})
        )
        self._motions: dict[tuple[str, str, str, float], Motion] = memo[0]
        self._swept: dict[int, SweptBoxes] = memo[1]  # by id of a motion of self._motions
        # id of a motion -> {pose key: whether the motion meets the pose}
        self._meets_cache: dict[int, dict[bytes, bool]] = memo[2]
        # (id of a motion, pose key) -> whether its goal pose meets the pose
        self._goal_cache: dict[tuple[int, bytes], bool] = memo[3]
        # (vehicle type, here, destination, holds, payload) -> the legs offered from there
        self._options: dict[
            tuple[str, str, str, tuple[str, ...], float], list[tuple[str, Motion, Motion | None]]
        ] = memo[4]

    def motion(self, vehicle_type: str, origin: str, destination: str, payload_kg: float) -> Motion:
        """The sampled footprint motion of a trip (built once per route table and process)."""
        key = (vehicle_type, origin, destination, float(payload_kg))
        m = self._motions.get(key)
        if m is None:
            traj = self.routes.trajectory(origin, destination, payload_kg, vehicle_type)
            if traj is None:
                raise FleetError(f"no planned trajectory for {origin} -> {destination}")
            vehicle = self.vehicles[vehicle_type].with_payload(payload_kg)
            m = Motion.from_trajectory(
                traj, vehicle, self.spec.kept_gap_m, spacing_m=self.spec.spacing_m
            )
            self._motions[key] = m
            self._swept[id(m)] = SweptBoxes.of(m)
        return m

    def options(
        self,
        vehicle_type: str,
        here: str,
        destination: str,
        holds: tuple[str, ...],
        payload_kg: float,
    ) -> list[tuple[str, Motion, Motion | None]]:
        """The legs offered from ``here``, as (goal, motion, then): the rest of the way in one,
        then to the next of the trip's ``holds`` (with the rest of the way from there).

        The same list for the same arguments (built once per route table and process): it is
        only read.
        """
        key = (vehicle_type, here, destination, holds, payload_kg)
        out = self._options.get(key)
        if out is None:
            out = [(destination, self.motion(vehicle_type, here, destination, payload_kg), None)]
            nxt, _ = next_legs(here, destination, holds)
            if nxt is not None:
                rest = self.motion(vehicle_type, nxt, destination, payload_kg)
                out.append((nxt, self.motion(vehicle_type, here, nxt, payload_kg), rest))
            self._options[key] = out
        return out

    def try_legs(
        self,
        name: str,
        offered: list[tuple[str, Motion, Motion | None]],
        moving: list[Placed],
        standing: list[Standing],
        t0: float,
        search: bool,
    ) -> tuple[Leg | None, tuple[str, ...]]:
        """The first offered leg free at ``t0`` (s), else (with ``search``) the one that can leave
        earliest; and the AGVs in the way (of the last leg offered when none is found).

        ``offered`` holds (goal, motion, then): ``then`` is the rest of the way from a holding
        point. A leg to a holding point is not granted while the rest of the way meets an AGV
        standing for good (at the goal, or at another holding point): an AGV stops on the way to
        let moving traffic pass, not to stand in the aisle in front of a standing one (which
        would leave a knot of waits no order of departures can undo).
        """
        spec = self.spec
        # (goal, motion, held poses it meets, motions near, AGVs held for good, the conflict at
        # t0) of each offered leg not granted at t0
        prepared: list[
            tuple[str, Motion, list[Standing], list[Placed], tuple[str, ...], Conflict | None]
        ] = []
        swept, meets_cache = self._swept, self._meets_cache
        for goal, motion, then in offered:
            # Prefilters: the held poses the leg meets at all (exact, cached), and the committed
            # motions it may meet by time window and swept box.
            meets = meets_cache.get(id(motion))
            if meets is None:
                meets = meets_cache[id(motion)] = {}
            get = meets.get
            mine = [
                s
                for s in standing
                if (hit := get(s.key)) or (hit is None and self._meets(motion, s))
            ]
            # Held for good: met already (the leg cannot get past it), or at the leg's goal when
            # the leg would arrive (it stays there longer than the goal is free).
            held: tuple[str, ...] = ()
            if mine:
                held = tuple(
                    s.owner
                    for s in mine
                    if s.end_s == math.inf and (s.start_s <= t0 or self._at_goal(motion, s))
                )
            if then is not None and not held:
                held = tuple(
                    s.owner for s in standing if math.isinf(s.end_s) and self._meets(then, s)
                )
            if held:  # waits on those AGVs, whatever moves: no motion tested
                prepared.append((goal, motion, mine, [], held, None))
                continue
            near = near_motions(swept[id(motion)], swept, moving, t0) if moving else []
            if not (near or mine):
                return (goal, motion, t0), ()
            # Most legs: at most this one exact test (conflict_free's, keeping the conflict
            # found for the search, whose first departure is this one).
            found = _first_conflicts(motion, t0, near, mine, True, spec.spacing_m, True)
            if not found:
                return (goal, motion, t0), ()
            prepared.append((goal, motion, mine, near, held, found[0]))
        if not search:
            return None, ()
        best: tuple[Leg, tuple[str, ...]] | None = None
        blockers: tuple[str, ...] = ()
        for goal, motion, mine, near, held, at_t0 in prepared:
            if held:
                blockers = held
                continue
            dep = earliest_conflict_free_departure(
                motion,
                near,
                mine,
                t0,
                t0 + spec.lookahead_s,
                spec.step_s,
                spacing_m=spec.spacing_m,
                coarse_m=spec.coarse_m,
                at_earliest=at_t0,
            )
            owners = dep.blockers
            if dep.departure_s is not None:
                if best is None or dep.departure_s < best[0][2]:
                    best = ((goal, motion, float(dep.departure_s)), owners)
            else:
                blockers = owners
        if best is not None:
            return best
        return None, blockers

    def _at_goal(self, motion: Motion, s: Standing) -> bool:
        """Whether the footprint ``motion`` holds at its goal meets the pose ``s`` holds."""
        key = (id(motion), s.key)
        hit = self._goal_cache.get(key)
        if hit is None:
            hit = self._goal_cache[key] = rect_meets(motion.goal.rect, s.rect)
        return hit

    def _meets_of(self, motion: Motion) -> dict[bytes, bool]:
        """The answers of :meth:`_meets` for ``motion`` so far, by the pose's key."""
        return self._meets_cache.setdefault(id(motion), {})

    def _meets(self, motion: Motion, s: Standing) -> bool:
        """Whether ``motion`` (or its goal held after it) ever meets the pose ``s`` holds."""
        meets = self._meets_of(motion)
        hit = meets.get(s.key)
        if hit is None:
            # What first_conflict finds against the pose held from 0 on: a sample of the motion
            # meeting it, or its goal held after arrival meeting it.
            tau, end_hit = _standing_tau(motion, s)
            hit = meets[s.key] = bool(tau.size) or end_hit
        return hit
