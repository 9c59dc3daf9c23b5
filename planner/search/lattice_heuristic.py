"""A heading-aware distance-to-goal field for the lattice search (a coarse backward Dijkstra).

The 2-D Dijkstra field of :class:`planner.search.lattice.LatticePlanner` ignores the arrival
heading: a
goal that must be entered from the south looks just as close from the north, and the search then
floods every heading around the goal before it finds the way round (in a narrow-aisle warehouse,
tens of thousands of expansions). This field is the length of the shortest forward path on a
coarse (x, y, heading) lattice of arcs of the search's own radius, from every coarse state to the
goal pose: a cheap estimate that knows which side a goal is entered from.

The coarse lattice: cells of ``cell_m`` (m), ``n_headings`` heading bins, and from every state four
moves: one heading bin of turn left or right at radius R (arc length ``R · 2π / n_headings``), and
straight over that length or over one cell, each ending in the cell and bin it reaches. A state
is free when the centres of discs of the vehicle's half-width along its body axis (``offsets_m``
from the CG: the body's length, not just its width), placed at the cell centre and the bin's
heading, are at least the half-width plus the clearance from every obstacle, less what a pose
elsewhere in the cell and bin can gain (half a cell, and the chord a disc sweeps over half a bin):
optimistic, so a state that some free pose lies in is free. Discs of the half-width centred at
least the half-width from the body's ends lie inside the footprint. With a smaller ``slack_cells``
than half a cell the field is no longer optimistic in gaps a few centimetres wider than the
body: it then passes only the gaps a pose near the cell centre fits through, as those of the
fine search, whose poses in such a gap must lie within centimetres of its middle.
The field is the backward Dijkstra from the goal state and its two neighbouring heading bins
(:mod:`planner.search.bucket_dijkstra`: every move is at least half a cell long).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix

from planner.search.bucket_dijkstra import bucket_distances

Bounds = tuple[float, float, float, float]


class HeadingGraph:
    """The coarse (x, y, heading) lattice of one world and arc radius, for every goal.

    Its edges (reversed: the Dijkstra runs from the goal backwards) do not depend on the goal,
    so a planner builds the graph once and each goal costs one Dijkstra (:meth:`field`).
    Parameters as those of :class:`HeadingField` without the goal.
    """

    def __init__(
        self,
        bounds: Bounds,
        free_distance: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]],
        need_m: float,
        radius_m: float,
        cell_m: float = 1.0,
        n_headings: int = 16,
        offsets_m: tuple[float, ...] = (0.0,),
        slack_cells: float = 0.5,
    ) -> None:
        x0, y0, x1, y1 = bounds
        self.bounds, self.cell_m, self.n_headings = bounds, cell_m, n_headings
        nx, ny = max(1, math.ceil((x1 - x0) / cell_m)), max(1, math.ceil((y1 - y0) / cell_m))
        self.shape = (ny, nx, n_headings)
        cx = x0 + cell_m * (np.arange(nx) + 0.5)
        cy = y0 + cell_m * (np.arange(ny) + 0.5)
        gx, gy = np.meshgrid(cx, cy)
        bin_rad = 2.0 * math.pi / n_headings
        centre_th = np.arange(n_headings) * bin_rad
        free3 = np.ones((ny, nx, n_headings), dtype=bool)
        for offset in offsets_m:
            px = gx[:, :, None] + offset * np.cos(centre_th)
            py = gy[:, :, None] + offset * np.sin(centre_th)
            # a disc centre `offset` from the CG moves by a chord 2·|offset|·sin(bin/4) when the
            # heading turns by half a bin
            slack = slack_cells * cell_m + 2.0 * abs(offset) * math.sin(0.25 * bin_rad)
            d = free_distance(px.ravel(), py.ravel()).reshape(ny, nx, n_headings)
            free3 &= d >= need_m - slack
        length = radius_m * bin_rad
        # Every move depends on the heading bin only: offsets per bin, broadcast over the cells
        # (iy, ix, k: shapes (ny, 1, 1), (1, nx, 1), (1, 1, nh); arrays in C order of states).
        iy = np.arange(ny).reshape(ny, 1, 1)
        ix = np.arange(nx).reshape(1, nx, 1)
        k = np.arange(n_headings).reshape(1, 1, n_headings)
        src = (iy * nx + ix) * n_headings + k  # (ny, nx, nh), C order
        th = k * bin_rad
        rows, cols, wts = [], [], []
        # Straight moves of one cell as well as of the arc's length: every cell on a straight
        # line to the goal is then reachable along it (the arc-length step alone, rounded to
        # cells, skips some and makes them loop round).
        for turn, step in ((-1, length), (0, length), (0, cell_m), (1, length)):
            if turn == 0:
                dx, dy = step * np.cos(th), step * np.sin(th)
            else:  # chord of an arc of one bin at radius R
                chord = 2.0 * radius_m * math.sin(0.5 * bin_rad)
                mid = th + 0.5 * turn * bin_rad
                dx, dy = chord * np.cos(mid), chord * np.sin(mid)
            ox, oy = np.rint(dx / cell_m).astype(int), np.rint(dy / cell_m).astype(int)
            jx, jy = ix + ox, iy + oy  # (1, nx, nh), (ny, 1, nh)
            jk = (k + turn) % n_headings
            jxc, jyc = np.clip(jx, 0, nx - 1), np.clip(jy, 0, ny - 1)
            inside = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
            ok = inside & free3 & free3[jyc, jxc, jk]
            # The move's midpoint must be free too (a move that jumps a thin wall is no move),
            # at the heading of either end.
            mx = np.clip(ix + np.rint(0.5 * dx / cell_m).astype(int), 0, nx - 1)
            my = np.clip(iy + np.rint(0.5 * dy / cell_m).astype(int), 0, ny - 1)
            ok &= free3[my, mx, k] | free3[my, mx, jk]
            dst = (jyc * nx + jxc) * n_headings + jk
            ok &= dst != src
            rows.append(dst[ok])  # reversed edges: the Dijkstra runs from the goal backwards
            cols.append(src[ok])
            if turn == 0:  # the snapped displacement, so a move never counts less than it goes
                snapped = cell_m * np.hypot(ox, oy)
                wts.append(np.broadcast_to(np.maximum(snapped, 0.5 * step), ok.shape)[ok])
            else:
                wts.append(np.full(int(ok.sum()), length))
        n = ny * nx * n_headings
        self.free_states = free3  # (ny, nx, n_headings): which coarse states are free
        self._graph = _summed_edges(
            np.concatenate(rows), np.concatenate(cols), np.concatenate(wts), n
        )

    def field(self, goal: tuple[float, float, float]) -> HeadingField:
        """The field to ``goal`` (x, y, θ): the backward Dijkstra from the goal state and its
        two neighbouring heading bins."""
        gi = _state_index(self.bounds, self.shape, self.cell_m, goal[0], goal[1], goal[2])
        nh = self.n_headings
        gk = gi % nh
        base = gi - gk
        goals = [base + (gk + d) % nh for d in (-1, 0, 1)]
        g = self._graph
        dist = bucket_distances(g.indptr, g.indices, g.data, np.array(goals, dtype=np.int64))
        return HeadingField.of_distances(
            self.bounds, self.cell_m, np.asarray(dist, dtype=float).reshape(self.shape)
        )


class HeadingField:
    """Coarse forward-path distances (m) to one goal pose from every (x, y, heading).

    Parameters
    ----------
    bounds : (x0, y0, x1, y1)
        Floor bounds (m).
    free_distance : callable
        Lower bounds of the distance (m) from points (x, y arrays) to the obstacles and floor edge.
    need_m : float
        Distance a cell centre needs to be free (half-width plus clearance, m).
    radius_m : float
        Arc radius of the moves (m).
    goal : (x, y, theta)
        The goal pose (m, m, rad).
    cell_m : float
        Cell size (m).
    n_headings : int
        Heading bins.
    offsets_m : tuple of float
        Centres (m, along the body axis from the CG) of the discs of the half-width whose
        clearance makes a state free.
    slack_cells : float
        What a pose elsewhere in a cell may gain, in cells (half a cell: optimistic).
    """

    def __init__(
        self,
        bounds: Bounds,
        free_distance: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]],
        need_m: float,
        radius_m: float,
        goal: tuple[float, float, float],
        cell_m: float = 1.0,
        n_headings: int = 16,
        offsets_m: tuple[float, ...] = (0.0,),
        slack_cells: float = 0.5,
    ) -> None:
        graph = HeadingGraph(
            bounds, free_distance, need_m, radius_m, cell_m, n_headings, offsets_m, slack_cells
        )
        self._set(bounds, cell_m, graph.field(goal)._dist)

    @classmethod
    def of_distances(cls, bounds: Bounds, cell_m: float, dist: NDArray[np.float64]) -> HeadingField:
        """The field of a computed distance array (ny, nx, n_headings)."""
        field = cls.__new__(cls)
        field._set(bounds, cell_m, dist)
        return field

    def _set(self, bounds: Bounds, cell_m: float, dist: NDArray[np.float64]) -> None:
        self.bounds, self.cell_m = bounds, cell_m
        self.shape = dist.shape
        self.n_headings = dist.shape[2]
        self._dist = dist
        self._flat = self._dist.reshape(-1)  # a view; .item() gives a Python float cheaply

    @property
    def nbytes(self) -> int:
        """Memory of the distances (bytes)."""
        return int(self._dist.nbytes)

    def distance(self, x: float, y: float, th: float) -> float:
        """Coarse forward-path length (m) from pose (x, y, th) to the goal; inf if none."""
        return float(self._flat.item(_state_index(self.bounds, self.shape, self.cell_m, x, y, th)))


def _summed_edges(
    rows: NDArray[np.int_], cols: NDArray[np.int_], weights: NDArray[np.float64], n: int
) -> csr_matrix:
    """The (n, n) CSR graph of the moves; two moves that join the same two states are one edge
    of their summed length.

    Two moves do on near-diagonal headings, where the straight of one cell and the straight of
    the arc's length snap to the same neighbour (a quarter of the paper site's moves): the field
    then counts those straights at twice their length, which steers the search towards straights
    along the floor's axes. Measured against one edge of the shorter length over seeded pairs of
    the shipped layouts: route-time sums 0.5 % lower on the paper site, 0.2 % in the warehouse,
    0.1 % higher in the cell; the paper site's median compute 210 ms instead of 290.
    """
    order = np.lexsort((cols, rows))
    r, c, w = rows[order], cols[order], weights[order]
    first = np.ones(r.size, dtype=bool)
    first[1:] = (r[1:] != r[:-1]) | (c[1:] != c[:-1])
    starts = np.flatnonzero(first)
    return csr_matrix((np.add.reduceat(w, starts), (r[starts], c[starts])), shape=(n, n))


def _state_index(
    bounds: Bounds, shape: tuple[int, ...], cell_m: float, x: float, y: float, th: float
) -> int:
    """Flat index of the coarse state of pose (x, y, th): C order of (ny, nx, nh), in range."""
    x0, y0, _, _ = bounds
    ny, nx, nh = shape
    ix = min(max(int((x - x0) / cell_m), 0), nx - 1)
    iy = min(max(int((y - y0) / cell_m), 0), ny - 1)
    k = round((th % (2.0 * math.pi)) / (2.0 * math.pi / nh)) % nh
    return (iy * nx + ix) * nh + k
