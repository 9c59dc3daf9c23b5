"""Shortest-path distances from a few sources over a graph whose edges are no shorter than a
known length, as one compiled loop (numba): Dial's bucket queue instead of a heap.

The heading-aware fields of the lattice search (:mod:`planner.search.lattice_heuristic`) are
one backward Dijkstra per goal over a million coarse states on a large floor: scipy's heap
Dijkstra took 0.13 s there, the largest share of a route's compute on the paper's site
(profiled). Every edge of that lattice is at least half a cell long, so a queue of buckets
narrower than the shortest edge is exact: a state taken from the current bucket cannot lower
the distance of another one in it (the edge it would need is longer than the bucket), so
each bucket's states are final in any order, and the distances are those of a heap Dijkstra
(the same sums of the same edge weights, bit for bit; tested against scipy's).

Compiled once per machine (``cache=True`` keeps the machine code beside this file).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

# The buckets' width as a share of the shortest edge: below 1, so that rounding never puts a
# state reached over the shortest edge into the bucket it was reached from.
_WIDTH_SHARE = 0.99


def bucket_distances(
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    weights: NDArray[np.float64],
    sources: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Distances (inf where unreachable) from the nearest of ``sources`` along the edges of a
    CSR graph (row u's entries are the edges u → v with their weights, all > 0), as
    ``scipy.sparse.csgraph.dijkstra(graph, directed=True, indices=sources, min_only=True)``."""
    if weights.size == 0:
        dist = np.full(indptr.size - 1, math.inf)
        dist[sources] = 0.0
        return dist
    shortest = float(weights.min())
    if not shortest > 0.0:
        raise ValueError("bucket_distances: every edge weight must be positive")
    width = _WIDTH_SHARE * shortest
    n_buckets = math.ceil(float(weights.max()) / width) + 2
    return _dial(indptr, indices, weights, sources.astype(np.int64), width, n_buckets)


@njit(cache=True, nogil=True)
def _dial(
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    weights: NDArray[np.float64],
    sources: NDArray[np.int64],
    width: float,
    n_buckets: int,
) -> NDArray[np.float64]:  # pragma: no cover - compiled
    n = indptr.size - 1
    dist = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    # The buckets as linked lists in one pool of entries (a state may sit in several buckets,
    # once per time its distance fell; its lowest one comes first and settles it). A circular
    # array of heads: no edge reaches further than n_buckets − 1 buckets ahead.
    capacity = weights.size + sources.size + 1
    entry_state = np.empty(capacity, dtype=np.int64)
    entry_next = np.empty(capacity, dtype=np.int64)
    head = np.full(n_buckets, -1, dtype=np.int64)
    used = 0
    pending = 0
    for s in sources:
        if dist[s] > 0.0:
            dist[s] = 0.0
            entry_state[used] = s
            entry_next[used] = head[0]
            head[0] = used
            used += 1
            pending += 1
    current = 0
    while pending > 0:
        slot = current % n_buckets
        e = head[slot]
        head[slot] = -1
        while e >= 0:
            u = entry_state[e]
            e = entry_next[e]
            pending -= 1
            if done[u]:
                continue  # an earlier entry of the same state, settled already
            done[u] = True
            du = dist[u]
            for j in range(indptr[u], indptr[u + 1]):
                # (a settled state keeps its distance: it is below du + the bucket width)
                v = indices[j]
                dv = du + weights[j]
                if dv < dist[v]:
                    dist[v] = dv
                    b = int(dv / width)
                    if used >= capacity:  # never: each edge lowers a distance at most once
                        raise RuntimeError("bucket queue overflow")
                    entry_state[used] = v
                    entry_next[used] = head[b % n_buckets]
                    head[b % n_buckets] = used
                    used += 1
                    pending += 1
        current += 1
    return dist
