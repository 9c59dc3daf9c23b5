"""The search heuristics of :class:`planner.search.lattice.LatticePlanner`: the distance fields
to a goal that guide its A*, computed once per goal and shared by the planners derived from one.

- The grid distance (m) to the goal position over the free space of a disc of the half-width
  plus clearance: a Dijkstra over a fine 2-D grid (8-connected).
- The heading-aware distance to the goal pose (:mod:`planner.search.lattice_heuristic`): one
  backward Dijkstra over the coarse (x, y, heading) lattice of the search's arc radius, built
  once per radius and kind (optimistic, or snug: of the search's own clearance).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planner.geometry.collision import Footprint
from planner.geometry.dubins import Pose3
from planner.geometry.world import World
from planner.search.clearance_grid import ClearanceGrid
from planner.search.lattice_heuristic import HeadingField, HeadingGraph
from planner.search.lattice_types import LatticeSettings

# The slack of the snug coarse field, in cells. Over every ordered pair of the shipped layouts
# a quarter cell found every pair with 19% fewer expansions in the cell, 18% in the warehouse
# and 62% on the paper site than the optimistic field alone; no slack at all, one fewer pair.
_SNUG_SLACK_CELLS = 0.25
#: Bytes of fields a planner keeps per kind (grid distances; heading-aware): a cache that would
#: grow past it is emptied first. 512 MiB hold 61 heading-aware fields of the paper's site
#: (90 m x 80 m, 8.3 MB each) and 196 of the cell's.
_FIELD_BYTES = 512 * 2**20


class LatticeFields(ClearanceGrid):
    """The goal-distance fields of a lattice planner (its base class: the world, settings,
    footprint, radius and body-axis discs are set by :class:`planner.search.lattice.LatticePlanner`,
    which then calls :meth:`_init_fields`)."""

    world: World
    settings: LatticeSettings
    footprint: Footprint
    radius_m: float
    _axis_offsets: tuple[float, ...]

    def _init_fields(self) -> None:
        """The 2-D grid of the distance fields and the empty caches of every kind of field."""
        self._build_heuristic_graph()
        self._goal_cache: dict[tuple[int, int, float], NDArray[np.float64]] = {}
        self._heading_cache: dict[tuple[float, ...], HeadingField] = {}
        self._heading_graphs: dict[tuple[float, bool], HeadingGraph] = {}
        # The heuristics are built from this planner's obstacle distances, also in the planners
        # derived from it (with_obstacles), which share the caches: a field must not depend on
        # which derived planner asked for it first.
        self._heuristic_distance: Callable[
            [NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]
        ] = self.obstacle_distance

    def _build_heuristic_graph(self) -> None:
        h = self.settings.heuristic_cell_m
        x0, y0, x1, y1 = self.world.bounds
        nx, ny = math.ceil((x1 - x0) / h), math.ceil((y1 - y0) / h)
        cx = x0 + h * (np.arange(nx) + 0.5)
        cy = y0 + h * (np.arange(ny) + 0.5)
        gx, gy = np.meshgrid(cx, cy)
        need = self.footprint.half_width_m + self.world.clearance_m
        free = self.obstacle_distance(gx.ravel(), gy.ravel()).reshape(ny, nx) >= need - 0.5 * h
        idx = np.arange(nx * ny).reshape(ny, nx)
        rows, cols, wts = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            # Pairs (row r, col q) -> (r + dy, q + dx) inside the grid.
            q0, q1 = max(0, -dx), nx - max(0, dx)
            a, ia = free[: ny - dy, q0:q1], idx[: ny - dy, q0:q1]
            b, ib = free[dy:, q0 + dx : q1 + dx], idx[dy:, q0 + dx : q1 + dx]
            both = a & b
            rows.append(ia[both])
            cols.append(ib[both])
            wts.append(np.full(int(both.sum()), h * math.hypot(dx, dy)))
        r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
        self._graph = csr_matrix(
            (np.concatenate((w, w)), (np.concatenate((r, c)), np.concatenate((c, r)))),
            shape=(nx * ny, nx * ny),
        )
        self._hshape = (ny, nx)
        self._hfree = free

    def _hcell(self, x: float, y: float) -> tuple[int, int]:
        h = self.settings.heuristic_cell_m
        x0, y0, _, _ = self.world.bounds
        ny, nx = self._hshape
        return (
            min(max(int((y - y0) / h), 0), ny - 1),
            min(max(int((x - x0) / h), 0), nx - 1),
        )

    def _goal_field(self, gx: float, gy: float) -> NDArray[np.float64]:
        """Grid distance (ny, nx) to the goal (m); inf where unreachable."""
        iy, ix = self._hcell(gx, gy)
        key = (iy, ix, 0.0)
        if key not in self._goal_cache:
            ny, nx = self._hshape
            if not self._hfree[iy, ix]:
                # A goal close to a wall: start from the nearest free cell within 1.5 m.
                r = math.ceil(1.5 / self.settings.heuristic_cell_m)
                ys, xs = np.nonzero(
                    self._hfree[max(iy - r, 0) : iy + r + 1, max(ix - r, 0) : ix + r + 1]
                )
                if ys.size:
                    k = int(
                        np.argmin((ys + max(iy - r, 0) - iy) ** 2 + (xs + max(ix - r, 0) - ix) ** 2)
                    )
                    iy, ix = int(ys[k]) + max(iy - r, 0), int(xs[k]) + max(ix - r, 0)
            dist = dijkstra(self._graph, directed=False, indices=iy * nx + ix).reshape(ny, nx)
            # Poses near a wall sit in cells the disc does not clear: take their neighbours'.
            filled = np.where(np.isfinite(dist), dist, 1e18)
            filled = ndimage.grey_erosion(filled, size=(5, 5))
            dist = np.where(np.isfinite(dist), dist, np.where(filled < 1e17, filled, math.inf))
            _make_room(self._goal_cache, dist.nbytes)
            self._goal_cache[key] = dist
        return self._goal_cache[key]

    def _heading_field(
        self, gx: float, gy: float, gth: float, snug: bool = False
    ) -> HeadingField | None:
        """The coarse heading-aware field to the goal pose (cached per goal, radius and kind):
        optimistic, or with ``snug`` of the search's own clearance and a quarter cell of slack
        (:attr:`LatticeSettings.heading_field_snug`)."""
        s = self.settings
        if s.heading_field_weight <= 0.0:
            return None
        key = (round(gx, 3), round(gy, 3), round(gth % (2.0 * math.pi), 4), self.radius_m, snug)
        if key not in self._heading_cache:
            graph = self.heading_graph(snug)
            field_ = graph.field((gx, gy, gth))
            _make_room(self._heading_cache, field_.nbytes)
            self._heading_cache[key] = field_
        return self._heading_cache[key]

    def heading_graph(self, snug: bool) -> HeadingGraph:
        """The coarse lattice of the heading-aware fields of this radius, optimistic or
        ``snug`` (built once: it depends on the world and the radius only, and each goal's
        field is one Dijkstra over it)."""
        graph = self._heading_graphs.get((self.radius_m, snug))
        if graph is None:
            s = self.settings
            extra = s.extra_clearance_m if snug else 0.0
            graph = HeadingGraph(
                self.world.bounds,
                self._heuristic_distance,
                self.footprint.half_width_m + self.world.clearance_m + extra,
                self.radius_m,
                cell_m=s.heading_field_cell_m,
                n_headings=s.heading_field_bins,
                offsets_m=self._axis_offsets,
                slack_cells=_SNUG_SLACK_CELLS if snug else 0.5,
            )
            self._heading_graphs[(self.radius_m, snug)] = graph
        return graph

    def prepare_goals(self, requests: list[tuple[Pose3, bool]]) -> int:
        """Compute the heuristics of searches to goal poses ahead: for each (pose, snug) of
        ``requests``, in order, the grid distance field to the pose's position and its
        heading-aware field (snug or optimistic), as the first search to it would; the searches
        to these goals then look them up, in this planner and the ones derived from it. The
        same fields as computed lazily, so no route depends on whether they were prepared.
        Returns how many requests were prepared: those that fill three quarters of the caches
        (:data:`_FIELD_BYTES`); the rest is left for the fields only some routes ask for."""
        room = 3 * _FIELD_BYTES // 4
        done = 0
        for (gx, gy, gth), snug in requests:
            if max(_cached_bytes(self._heading_cache), _cached_bytes(self._goal_cache)) >= room:
                break
            self._goal_field(float(gx), float(gy))
            self._heading_field(float(gx), float(gy), float(gth), snug)  # None when switched off
            done += 1
        return done

    def _search_field(self, start: Pose3, gx: float, gy: float, gth: float) -> HeadingField | None:
        """The coarse field a search to the goal pose from ``start`` is guided by: the snug one
        where it joins the start to the goal, else the optimistic one where that does, else
        none (the coarse lattice misses a passage the fine one may find)."""
        kinds = (True, False) if self.settings.heading_field_snug else (False,)
        for snug in kinds:
            field_ = self._heading_field(gx, gy, gth, snug)
            if field_ is not None and math.isfinite(field_.distance(*start)):
                return field_
        return None

    def coarsely_joined(self, start: Pose3, goal: Pose3) -> bool:
        """Whether the coarse heading-aware lattice of this radius joins ``start`` to the ``goal``
        pose (True when that lattice is switched off).

        Coarse cells and heading bins make it a hint, not a proof: the route pipeline uses it to
        skip a search variant that would most likely spend its whole budget.
        """
        if self.settings.heading_field_weight <= 0.0:
            return True
        # The snug field's free states and moves are a subset of the optimistic one's: where it
        # joins the two, so does the optimistic one, and the search asks the snug one first too
        # (one Dijkstra per goal instead of two).
        pose = (float(start[0]), float(start[1]), float(start[2]))
        return self._search_field(pose, float(goal[0]), float(goal[1]), float(goal[2])) is not None


def _cached_bytes(cache: dict[Any, Any]) -> int:
    return sum(int(v.nbytes) for v in cache.values())


def _make_room(cache: dict[Any, Any], nbytes: int) -> None:
    """Empty ``cache`` if adding ``nbytes`` would take it past :data:`_FIELD_BYTES` (fields are
    pure functions of the planner and the goal: emptying only costs time)."""
    if cache and _cached_bytes(cache) + nbytes > _FIELD_BYTES:
        cache.clear()
