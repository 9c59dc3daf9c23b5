"""The lattice search's settings, its path and its error (:mod:`planner.search.lattice`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import RouteError


class NoLatticePathError(RouteError):
    """The lattice search exhausted every reachable pose without reaching the goal pose."""


@dataclass(frozen=True)
class LatticeSettings:
    """Settings of :class:`LatticePlanner`.

    Attributes
    ----------
    radius_factor : float
        Arc radius of the primitives and of the Dubins shots, in units of L / tan δ_max.
    arc_lengths_m : tuple of float
        Lengths of the primitives (m).
    curvature_fractions : tuple of float
        Curvatures of the primitives as fractions of the largest (1 = tightest left, -1 = right).
    xy_cell_m, heading_cell_rad : float
        Closed-set cell (m, rad).
    check_step_m : float
        Spacing of the footprint checks along primitives and shots (m).
    extra_clearance_m : float
        Margin added to the world's clearance during the search (m), for the spline's deviation.
    relax_radius_m : float
        Within this distance (m) of the start and the goal the margin is dropped (docking).
    turn_penalty : float
        Extra cost per metre of arc (dimensionless).
    switch_penalty_m : float
        Extra cost per change of curvature (m).
    shot_every : int
        A Dubins shot is tried every this many expansions (and at every expansion near the goal).
    goal_headings : int
        Number of candidate arrival headings tried by a shot when the goal heading is free.
    heuristic_weight : float
        Weight of the heuristic in the queue order (weighted A*: > 1 is faster, less short).
    heuristic_cell_m : float
        Cell of the 2-D Dijkstra heuristic grid (m).
    distance_cell_m : float
        Cell of the obstacle distance grid (m).
    max_expansions : int
        Expansion limit.
    heading_field_weight : float
        With a given goal heading, the heuristic is at least this times the coarse heading-aware
        distance of :mod:`planner.search.lattice_heuristic` (0 switches it off).
    heading_field_cell_m, heading_field_bins : float, int
        Cell (m) and heading bins of that coarse lattice.
    heading_field_snug : bool
        Whether the search first takes the coarse field of its own clearance (the world's plus
        ``extra_clearance_m``) with a quarter cell of slack, and the optimistic one (the world's
        clearance, half a cell) only where that finds no way from the start: the optimistic
        field passes gaps the search cannot thread, and the search floods the way to them.
    time_limit_s : float
        Wall-time limit of one query (s).
    """

    radius_factor: float = 1.3
    arc_lengths_m: tuple[float, ...] = (1.5, 3.0)
    curvature_fractions: tuple[float, ...] = (1.0, 0.5, 0.0, -0.5, -1.0)
    xy_cell_m: float = 0.5
    heading_cell_rad: float = math.radians(10.0)
    check_step_m: float = 0.25
    extra_clearance_m: float = 0.1
    relax_radius_m: float = 4.0
    turn_penalty: float = 0.05
    switch_penalty_m: float = 0.1
    shot_every: int = 4
    goal_headings: int = 16
    heuristic_cell_m: float = 0.25
    distance_cell_m: float = 0.05
    heuristic_weight: float = 2.0
    max_expansions: int = 20000
    time_limit_s: float = 3.0
    heading_field_weight: float = 0.9
    heading_field_cell_m: float = 0.5
    heading_field_bins: int = 36
    heading_field_snug: bool = True

    def __post_init__(self) -> None:
        positive = ("radius_factor", "xy_cell_m", "heading_cell_rad", "check_step_m")
        for name in (*positive, "heuristic_cell_m", "distance_cell_m", "time_limit_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not self.arc_lengths_m or min(self.arc_lengths_m) <= 0.0:
            raise ValueError("arc_lengths_m must be a non-empty tuple of positive lengths")
        if not self.curvature_fractions or max(abs(f) for f in self.curvature_fractions) > 1.0:
            raise ValueError("curvature_fractions must be non-empty, each within [-1, 1]")
        if self.shot_every < 1 or self.goal_headings < 1 or self.max_expansions < 1:
            raise ValueError("shot_every, goal_headings and max_expansions must be >= 1")


@dataclass(frozen=True)
class LatticePath:
    """A forward-only path of bounded curvature from the start pose to the goal.

    Attributes
    ----------
    poses : ndarray, shape (n, 3)
        CG x, y (m) and path heading θ (rad, unwrapped), at most ``check_step_m`` apart.
    curvature : ndarray, shape (n,)
        Signed curvature of the CG path at each pose (1/m, left positive).
    arc_m : ndarray, shape (n,)
        Arc length from the start (m).
    expansions : int
        Search expansions used.
    compute_time_s : float
        Wall time of the query (s).
    eased : bool
        Whether the curvature is continuous, zero at both ends (:mod:`planner.search.eased_path`)
        rather than the search's straights and arcs.
    """

    poses: NDArray[np.float64]
    curvature: NDArray[np.float64]
    arc_m: NDArray[np.float64]
    expansions: int
    compute_time_s: float
    eased: bool = False

    @property
    def length_m(self) -> float:
        return float(self.arc_m[-1])
