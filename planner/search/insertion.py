"""The paper's insertion search (section 3), the building block of ``method="seed"`` and of the
graph method's fallback (:mod:`planner.search.route`).

From the minimum-time trajectory through some passing positions: on the first colliding
configuration, the configuration before it gives four adjacent positions (``± step`` in x and in
y) far enough from every obstacle; each makes an offspring with that position inserted into the
colliding interval; the offspring go into a best-first queue ordered by total time, until one
is collision-free. The graph method's refinement then buys time by dropping and splitting
intervals.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from planner.errors import (
    PlannerError,
    SearchLimitError,
    TrajectoryInputError,
)
from planner.geometry.collision import Footprint, check_trajectory
from planner.geometry.world import World
from planner.search.lattice import LatticePath
from planner.search.roadmap_seed import (
    relead,
    roadmap_for,
)
from planner.timing.guess import trapezoid_durations
from planner.timing.leads import meet_headings
from planner.timing.min_time import (
    MinTimeResult,
    solve_min_time,
    speed_limit,
)
from planner.timing.trajectory import Trajectory
from planner.vehicle.parameters import Vehicle

if TYPE_CHECKING:
    from planner.search.route import RouteSettings

Pose = tuple[float, float, float | None]
Method = Literal["graph", "seed"]


def usable(r: MinTimeResult) -> bool:
    """A solve whose trajectory passed the dense feasibility check (converged or not).

    An SQP stopped by its iteration limit may still return a feasible trajectory; the route is
    then valid, only its time is not proven locally minimal (``min_time.status`` says so).
    """
    if r.ok and r.trajectory is not None:
        return True
    return (
        r.trajectory is not None
        and r.feasibility is not None
        and r.feasibility.feasible
        and math.isfinite(r.total_time)
    )


class Search:
    """State shared by one planning call: budget, solve cache, checks."""

    def __init__(
        self,
        world: World,
        vehicle: Vehicle,
        start: tuple[float, float, float],
        goal_heading: float | None,
        settings: RouteSettings,
        method: str,
    ) -> None:
        self.world = world
        self.vehicle = vehicle
        self.start = start
        self.goal_heading = goal_heading
        self.settings = settings
        self.method = method
        self.began = time.perf_counter()
        self.expansions = 0
        self.solves = 0
        self.lattice_message = ""
        self.base_world: World | None = None
        self.seed_path: LatticePath | None = None
        self._solved: dict[tuple[tuple[float, float], ...], MinTimeResult] = {}
        fp = Footprint.of(vehicle)
        self.tight = roadmap_for(world, fp.half_width_m + world.clearance_m)

    # --- budget -------------------------------------------------------------------------------
    def out_of_time(self) -> bool:
        return time.perf_counter() - self.began > self.settings.time_limit_s

    def elapsed(self) -> float:
        return time.perf_counter() - self.began

    # --- building blocks ----------------------------------------------------------------------
    def solve(self, points: NDArray[np.float64]) -> MinTimeResult:
        key = tuple((round(float(x), 6), round(float(y), 6)) for x, y in points)
        if key not in self._solved:
            self.solves += 1
            began = time.perf_counter()
            try:
                points, guess = self._with_flat_ends(points)
                res = solve_min_time(
                    points,
                    self.vehicle,
                    start_heading=self.start[2],
                    goal_heading=self.goal_heading,
                    settings=self.settings.planner,
                    initial_durations=guess,
                    deadline=self.began + self.settings.time_limit_s,
                    zones=self.world.zone_map,
                )
            except SearchLimitError:
                raise  # the route's wall-time safety net, not a failed offspring
            except (
                np.linalg.LinAlgError,
                FloatingPointError,
                MemoryError,
                OverflowError,
                PlannerError,
            ) as exc:
                # A diverged solve of one candidate (non-finite times, an iterate beyond the
                # critical speed): the search treats it as a failed offspring, with the reason.
                res = MinTimeResult(
                    status="failed",
                    total_time=math.nan,
                    durations=np.zeros(len(points) - 1),
                    iterations=0,
                    solve_time_s=time.perf_counter() - began,
                    active_constraints=(),
                    trajectory=None,
                    feasibility=None,
                    refinements=0,
                    message=f"the solver diverged ({type(exc).__name__}: {exc})",
                )
            if not res.ok and usable(res) and not self.out_of_time():
                # Stopped by the iteration limit at a feasible point: restart from there.
                self.solves += 1
                try:
                    assert res.trajectory is not None
                    again = solve_min_time(
                        res.trajectory.points,
                        self.vehicle,
                        start_heading=self.start[2],
                        goal_heading=self.goal_heading,
                        settings=self.settings.planner,
                        initial_durations=res.trajectory.durations,
                        zones=self.world.zone_map,
                    )
                    if usable(again) and again.total_time < res.total_time:
                        res = again
                except (np.linalg.LinAlgError, FloatingPointError, OverflowError, PlannerError):
                    pass  # the restart diverged: the first, feasible result stands
            self._solved[key] = res
        return self._solved[key]

    def _with_flat_ends(
        self, points: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """The points with their leads fixed for the headings at the trapezoid guess's times
        (zero curvature at both ends), or unchanged with no guess where they are too few."""
        cfg = self.settings.planner
        guess = trapezoid_durations(points, self.vehicle, speed_limit(self.vehicle, cfg), 1.0)
        try:
            return meet_headings(points, guess, self.start[2], self.goal_heading), guess
        except TrajectoryInputError:
            return points, None

    def first_collision(self, traj: Trajectory) -> tuple[int, NDArray[np.float64], float] | None:
        """(index, poses, time) of the first colliding dense sample, or None if free."""
        rep = check_trajectory(self.world, self.vehicle, traj, spacing_m=self.settings.spacing_m)
        if not rep.collides or rep.first_index is None or rep.first_time is None:
            return None
        return rep.first_index, rep.poses, rep.first_time

    def adjacent(
        self, poses: NDArray[np.float64], index: int, normal: bool
    ) -> list[tuple[float, float]]:
        """Free adjacent positions of the configuration before ``index``.

        The paper's four (± step in x and in y); if none is far enough from the obstacles, those
        of a configuration one step further back, recursively. The configurations one and two
        steps back contribute theirs too (more offspring when those of c_a are all infeasible),
        and with ``normal`` (graph method) positions across the body heading as well.
        """
        step = self.settings.step_m
        back = max(1, round(step / max(self.settings.spacing_m, 1e-6)))
        k = max(index - 1, 0)
        found: list[tuple[float, float]] = []
        extra = 0
        while k >= 0 and extra < 3:
            x, y, psi = poses[k]
            dirs = [(step, 0.0), (-step, 0.0), (0.0, step), (0.0, -step)]
            if normal:
                nx_, ny_ = -math.sin(psi), math.cos(psi)
                for f in (0.5, 1.0, 2.0):
                    dirs += [(f * step * nx_, f * step * ny_), (-f * step * nx_, -f * step * ny_)]
            free = [(x + dx, y + dy) for dx, dy in dirs if self.tight.is_free((x + dx, y + dy))]
            found += free
            if found:
                extra += 1
            k = k - back if k > 0 else -1
        return found

    def insertion_search(
        self, points: NDArray[np.float64], first: MinTimeResult, normal: bool
    ) -> tuple[MinTimeResult | None, str]:
        """Best-first insertion search from ``points`` (the paper's steps c-g)."""
        counter = itertools.count()
        queue: list[tuple[float, int, NDArray[np.float64], MinTimeResult]] = []
        seen: set[tuple[tuple[float, float], ...]] = set()
        heapq.heappush(queue, (first.total_time, next(counter), points, first))
        while queue:
            if self.expansions >= self.settings.max_expansions:
                return None, f"search limit reached: {self.expansions} expansions"
            if self.out_of_time():
                return None, f"search limit reached: {self.settings.time_limit_s:g} s wall time"
            _, _, pts, res = heapq.heappop(queue)
            self.expansions += 1
            assert res.trajectory is not None
            hit = self.first_collision(res.trajectory)
            if hit is None:
                return res, ""
            index, poses, t_hit = hit
            if index == 0:
                continue
            interval = int(np.searchsorted(res.trajectory.knot_times, t_hit, side="right")) - 1
            # Insert after the lead-out point and before the lead-in point.
            last = len(pts) - (3 if self.goal_heading is not None else 2)
            interval = min(max(interval, 1), max(last, 1))
            for cand in self.adjacent(poses, index, normal):
                if float(np.min(np.hypot(*(pts - np.asarray(cand)).T))) < 0.5:
                    continue
                child = relead(
                    np.insert(pts, interval + 1, cand, axis=0),
                    self.start[2],
                    self.goal_heading,
                    self.settings.lead_m,
                )
                key = tuple((round(float(x), 3), round(float(y), 3)) for x, y in child)
                if key in seen:
                    continue
                seen.add(key)
                r = self.solve(child)
                if r.ok if self.method == "seed" else usable(r):
                    heapq.heappush(queue, (r.total_time, next(counter), child, r))
                if self.out_of_time():
                    break
        return None, "search exhausted: every offspring collides or is infeasible"

    def accept(self, points: NDArray[np.float64], best: MinTimeResult) -> MinTimeResult | None:
        """The solve of ``points`` if it is ok, collision-free and faster than ``best``."""
        r = self.solve(points)
        if not usable(r) or r.trajectory is None or r.total_time >= best.total_time - 1e-6:
            return None
        if self.first_collision(r.trajectory) is not None:
            return None
        return r

    def refine(
        self, points: NDArray[np.float64], best: MinTimeResult
    ) -> tuple[NDArray[np.float64], MinTimeResult]:
        """Drop unneeded passing positions, then split long intervals, while it buys time."""
        improved = True
        while improved and not self.out_of_time():
            improved = False
            for i in range(len(points) - 2, 0, -1):
                if self.out_of_time():
                    break
                trial = np.delete(points, i, axis=0)
                r = self.accept(trial, best)
                if r is not None:
                    points, best, improved = trial, r, True
                    break
        for _ in range(3):
            if self.out_of_time():
                break
            seg = np.hypot(*np.diff(points, axis=0).T)
            j = int(np.argmax(seg))
            if seg[j] <= self.settings.split_length_m:
                break
            trial = np.insert(points, j + 1, (points[j] + points[j + 1]) / 2.0, axis=0)
            r = self.accept(trial, best)
            if r is None:
                break
            points, best = trial, r
        return points, best
