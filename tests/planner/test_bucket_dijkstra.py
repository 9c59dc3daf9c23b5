"""The bucket-queue Dijkstra of the heading-aware fields against scipy's heap Dijkstra, and the
coarse lattice's edges against the moves they stand for.

- Random graphs (weights with and without ties, unreachable states, several sources) and the
  coarse lattice of a shipped layout: the same distances as
  ``scipy.sparse.csgraph.dijkstra(..., min_only=True)``, bit for bit.
- Two moves that join the same two states give one edge of their summed length, and in an open
  floor every edge has the length of one move or of two such moves.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from fleet.layout import load_layout
from planner.geometry.world import World
from planner.search.bucket_dijkstra import bucket_distances
from planner.search.lattice_heuristic import HeadingGraph, _summed_edges
from planner.search.route import lattice_planner_for
from planner.vehicle.parameters import Vehicle, rbk

ROOT = Path(__file__).resolve().parents[2]


def _random_graph(rng: np.random.Generator, n: int, edges: int, ties: bool) -> csr_matrix:
    rows = rng.integers(0, n, edges)
    cols = rng.integers(0, n, edges)
    keep = rows != cols
    rows, cols = rows[keep], cols[keep]
    if ties:  # a few distinct lengths, as the lattice's moves
        w = rng.choice([0.5, 0.75, 0.805, 1.0, 1.25], rows.size)
    else:
        w = rng.uniform(0.3, 3.0, rows.size)
    return _summed_edges(rows, cols, w, n)


@pytest.mark.parametrize("ties", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_bucket_distances_equal_scipys_dijkstra(seed: int, ties: bool) -> None:
    rng = np.random.default_rng(seed)
    n = 400 + 150 * seed
    graph = _random_graph(rng, n, 3 * n, ties)  # sparse enough to leave some states unreached
    sources = rng.choice(n, size=1 + seed % 3, replace=False)
    want = dijkstra(graph, directed=True, indices=sources, min_only=True)
    got = bucket_distances(graph.indptr, graph.indices, graph.data, sources)
    assert np.isinf(want).any() and np.isfinite(want).sum() > n // 2
    assert np.array_equal(got, want)


def test_bucket_distances_without_edges_are_zero_at_the_sources_only() -> None:
    graph = csr_matrix((5, 5))
    got = bucket_distances(graph.indptr, graph.indices, graph.data, np.array([2]))
    assert got[2] == 0.0 and np.isinf(np.delete(got, 2)).all()


def test_bucket_distances_on_the_coarse_lattice_of_a_shipped_layout() -> None:
    layout = load_layout(ROOT / "layouts" / "fmc-cell.yaml")
    planner = lattice_planner_for(layout.world(), rbk())
    graph = planner.heading_graph(snug=False)._graph
    ny, nx, nh = planner.heading_graph(snug=False).shape
    free = np.flatnonzero(np.diff(graph.indptr) > 0)  # states with moves out of them
    rng = np.random.default_rng(3)
    for state in rng.choice(free, size=3, replace=False):
        base = state - state % nh
        sources = np.array([base + (state % nh + d) % nh for d in (-1, 0, 1)])
        want = dijkstra(graph, directed=True, indices=sources, min_only=True)
        got = bucket_distances(graph.indptr, graph.indices, graph.data, sources)
        assert np.isfinite(want).sum() > ny * nx  # a real field, not a walled-in state
        assert np.array_equal(got, want)


def test_two_moves_between_the_same_states_give_one_edge_of_their_summed_length() -> None:
    rows = np.array([1, 1, 2, 3])
    cols = np.array([0, 0, 0, 2])
    weights = np.array([0.9, 0.5, 0.7, 1.1])
    graph = _summed_edges(rows, cols, weights, 4)
    assert graph.nnz == 3
    assert graph[1, 0] == 1.4 and graph[2, 0] == 0.7 and graph[3, 2] == 1.1


@pytest.mark.parametrize("factor", [1.3, 1.6])
def test_every_edge_of_the_open_floor_lattice_is_one_move_or_two_that_coincide(
    factor: float,
) -> None:
    """A turn of one bin (its arc length), a straight of the arc's length or of one cell (its
    displacement snapped to cells, at least half the step), or both straights where they snap
    to the same neighbour (their sum)."""
    vehicle = Vehicle()
    cell, bins = 0.5, 36
    radius = factor * vehicle.wheelbase_m / math.tan(vehicle.max_steering_angle_rad)
    arc = radius * 2.0 * math.pi / bins
    world = World((0.0, 0.0, 30.0, 20.0), (), 0.1)

    def free(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.full(np.shape(x), 10.0)

    graph = HeadingGraph(world.bounds, free, 0.5, radius, cell_m=cell, n_headings=bins)
    moves = {round(arc, 9)}
    coincide = 0
    for k in range(bins):
        th = k * 2.0 * math.pi / bins
        straights = {}
        for step in (arc, cell):
            ox, oy = round(step * math.cos(th) / cell), round(step * math.sin(th) / cell)
            if (ox, oy) != (0, 0):
                length = max(cell * math.hypot(ox, oy), 0.5 * step)
                straights.setdefault((ox, oy), []).append(length)
        for lengths in straights.values():
            moves.add(round(sum(lengths), 9))
            coincide += len(lengths) > 1
    assert coincide > 0  # near-diagonal headings, where the sum is what the field counts
    lengths = set(np.round(graph._graph.data, 9).tolist())
    assert lengths <= moves, sorted(lengths - moves)
