"""A visibility roadmap of the free space for a disc (networkx), and shortest paths through it.

The obstacles are grown by a radius ``r`` and the floor shrunk by ``r``; the centre of a disc of
radius ``r`` is free exactly where it lies in the remaining region. Shortest paths of such a centre
bend only at reflex corners of that region, so the graph holds those corners and every segment
between two of them that stays in the region. Grown circles and rounded corners are polygons: with
``outer=True`` they circumscribe the exact grown shapes (conservative: every roadmap path is free),
with ``outer=False`` they are inscribed (optimistic: the path length is a lower bound).
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, field
from functools import cached_property
from itertools import pairwise

import networkx as nx
import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import LineString, Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from planner.errors import PoseError, UnreachableGoalError
from planner.geometry.world import World


@dataclass(frozen=True)
class RoadmapPath:
    """A shortest path of the disc centre.

    Attributes
    ----------
    points : ndarray, shape (k, 2)
        Start, bend points, goal (m).
    length_m : float
        Path length (m).
    """

    points: NDArray[np.float64]
    length_m: float


@dataclass(frozen=True)
class Roadmap:
    """Visibility graph of the free space of a disc of radius ``radius_m`` in ``world``.

    Parameters
    ----------
    world : World
    radius_m : float
        Disc radius (m): obstacles are grown and the floor shrunk by it.
    quad_segs : int
        Segments per quarter circle of the grown shapes.
    outer : bool
        Circumscribe (True, conservative) or inscribe (False, optimistic) the grown shapes.
    grid_m : float
        If positive, free points of a square grid of this spacing (m) join the corners as nodes
        (room for paths that turn gently, not only at obstacle corners).
    max_edge_m : float
        If positive, only edges up to this length (m) are kept.
    """

    world: World
    radius_m: float
    quad_segs: int = 3
    outer: bool = True
    grid_m: float = 0.0
    max_edge_m: float = 0.0
    free: BaseGeometry = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        x0, y0, x1, y1 = self.world.bounds
        r = self.radius_m
        floor = (
            box(x0 + r, y0 + r, x1 - r, y1 - r) if (x1 - x0 > 2 * r and y1 - y0 > 2 * r) else None
        )
        if floor is None:
            free: BaseGeometry = Polygon()
        else:
            free = floor.difference(self.world.union(r, self.quad_segs, self.outer))
        free = shapely.orient_polygons(free) if not free.is_empty else free
        shapely.prepare(free)
        object.__setattr__(self, "free", free)

    @cached_property
    def nodes(self) -> NDArray[np.float64]:
        """Graph nodes (n, 2): reflex corners of the free region, and the free grid points."""
        x0, y0, x1, y1 = self.world.bounds
        free = self.free
        nodes = _reflex_vertices(free)
        if self.grid_m > 0.0 and not free.is_empty:
            gx = np.arange(x0 + self.grid_m / 2, x1, self.grid_m)
            gy = np.arange(y0 + self.grid_m / 2, y1, self.grid_m)
            grid = np.array(np.meshgrid(gx, gy)).reshape(2, -1).T
            inside = shapely.contains_xy(free, grid[:, 0], grid[:, 1])
            nodes = np.concatenate((nodes, grid[inside]))
        return nodes

    @cached_property
    def graph(self) -> nx.Graph:
        """Visibility graph of the nodes (built on first use: n² segment tests)."""
        nodes, free = self.nodes, self.free
        graph = nx.Graph()
        for i, p in enumerate(nodes):
            graph.add_node(i, pos=(float(p[0]), float(p[1])))
        n = len(nodes)
        if n >= 2:
            ii, jj = np.triu_indices(n, k=1)
            lines = shapely.linestrings(np.stack((nodes[ii], nodes[jj]), axis=1))
            ok = shapely.covers(free, lines)
            lengths = np.hypot(*(nodes[jj] - nodes[ii]).T)
            if self.max_edge_m > 0.0:
                ok &= lengths <= self.max_edge_m
            for a, b, d in zip(ii[ok], jj[ok], lengths[ok], strict=True):
                graph.add_edge(int(a), int(b), weight=float(d))
        return graph

    # --- queries ----------------------------------------------------------------------------
    def is_free(self, point: tuple[float, float]) -> bool:
        """Whether the disc centred at ``point`` (m) is free."""
        return bool(self.free.covers(Point(point)))

    def visible(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """Whether the straight segment a-b lies in the free region."""
        return bool(self.free.covers(LineString([a, b])))

    def component_of(self, point: tuple[float, float]) -> BaseGeometry | None:
        """The connected part of the free region holding ``point`` (None if not free)."""
        pt = Point(point)
        for part in getattr(self.free, "geoms", [self.free]):
            if part.covers(pt):
                return part
        return None

    def shortest_path(self, start: tuple[float, float], goal: tuple[float, float]) -> RoadmapPath:
        """Shortest free path of the disc centre from ``start`` to ``goal`` (both free).

        Raises
        ------
        PoseError
            If the start or the goal is not free for the disc.
        UnreachableGoalError
            If the goal lies in another connected part of the free space.
        """
        for label, p in (("start", start), ("goal", goal)):
            if not self.is_free(p):
                raise PoseError(
                    f"{label} ({p[0]:.3f}, {p[1]:.3f}) is closer than {self.radius_m:.3f} m to an "
                    "obstacle or the floor edge"
                )
        if self.visible(start, goal):
            pts = np.array([start, goal], dtype=float)
            return RoadmapPath(pts, float(math.dist(start, goal)))
        comp = self.component_of(start)
        if comp is None or not comp.covers(Point(goal)):
            raise UnreachableGoalError(
                f"goal ({goal[0]:.3f}, {goal[1]:.3f}) is not reachable from start "
                f"({start[0]:.3f}, {start[1]:.3f}): it lies in a part of the floor enclosed by "
                "obstacles"
            )
        g = self.graph
        s_id, g_id = "start", "goal"
        try:
            for key, p in ((s_id, start), (g_id, goal)):
                g.add_node(key, pos=p)
                if len(self.nodes):
                    lines = shapely.linestrings(
                        [[p, (float(q[0]), float(q[1]))] for q in self.nodes]
                    )
                    ok = np.flatnonzero(shapely.covers(self.free, lines))
                    for j in ok:
                        g.add_edge(key, int(j), weight=float(math.dist(p, self.nodes[j])))

            def h(u: object, v: object) -> float:
                return math.dist(g.nodes[u]["pos"], g.nodes[v]["pos"])

            try:
                ids = nx.astar_path(g, s_id, g_id, heuristic=h, weight="weight")
            except nx.NetworkXNoPath:
                raise UnreachableGoalError(
                    f"no roadmap path from ({start[0]:.3f}, {start[1]:.3f}) to "
                    f"({goal[0]:.3f}, {goal[1]:.3f})"
                ) from None
            pts = np.array([g.nodes[i]["pos"] for i in ids], dtype=float)
        finally:
            for key in (s_id, g_id):
                if key in g:
                    g.remove_node(key)
        length = float(sum(math.dist(a, b) for a, b in pairwise(pts)))
        return RoadmapPath(pts, length)


def turn_aware_path(
    roadmap: Roadmap,
    start: tuple[float, float],
    start_heading: float,
    goal: tuple[float, float],
    goal_heading: float | None,
    radius_m: float,
    penalty: float = 100.0,
    max_end_turn: float = math.radians(100.0),
    end_free: BaseGeometry | None = None,
) -> RoadmapPath:
    """Shortest roadmap path that a car with turning radius ``radius_m`` can follow.

    A Dijkstra search over directed edges (state = last leg), so each bend's cost can depend on
    its turning angle φ: the arc tangent to both legs needs ``radius_m·tan(φ/2)`` of each leg (half
    of an inner leg, all of a leg at the start or goal); a shortfall costs ``penalty`` per metre.
    The first leg must leave the start's two turning circles (tangent to the start heading), the
    last must arrive from outside the goal's (if a goal heading is given), which rules out paths
    that begin or end by turning on the spot. The legs from the start and to the goal are checked
    in ``end_free`` if given (a less grown free region: stations may lie close to obstacles).

    Raises
    ------
    UnreachableGoalError
        If no such path exists in the roadmap.
    """
    g = roadmap.graph
    pos = {n: np.asarray(g.nodes[n]["pos"], dtype=float) for n in g.nodes}
    s_xy, g_xy = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    hs = np.array([math.cos(start_heading), math.sin(start_heading)])
    n_s = np.array([-hs[1], hs[0]])

    def outside_circles(
        p: NDArray[np.float64], c: NDArray[np.float64], n: NDArray[np.float64]
    ) -> bool:
        r = radius_m * 0.98
        return bool(
            np.hypot(*(p - (c + radius_m * n))) >= r and np.hypot(*(p - (c - radius_m * n))) >= r
        )

    region = roadmap.free if end_free is None else end_free
    pts_all = np.array([pos[n] for n in g.nodes]) if len(g) else np.zeros((0, 2))
    ids = list(g.nodes)

    def visible_from(p: NDArray[np.float64]) -> list[int]:
        if not ids:
            return []
        lines = shapely.linestrings(np.stack((np.broadcast_to(p, pts_all.shape), pts_all), axis=1))
        return [ids[k] for k in np.flatnonzero(shapely.covers(region, lines))]

    def ahead(d: NDArray[np.float64], h: NDArray[np.float64]) -> bool:
        # Leaving (arriving) within max_end_turn of the heading: no loop at the ends.
        return bool(np.dot(d, h) >= math.cos(max_end_turn) * float(np.hypot(*d)))

    start_nb = [
        n
        for n in visible_from(s_xy)
        if outside_circles(pos[n], s_xy, n_s) and ahead(pos[n] - s_xy, hs)
    ]
    hg = n_g = np.zeros(2)
    if goal_heading is not None:
        hg = np.array([math.cos(goal_heading), math.sin(goal_heading)])
        n_g = np.array([-hg[1], hg[0]])
    goal_nb = set(visible_from(g_xy))
    if goal_heading is not None:
        goal_nb = {
            n for n in goal_nb if outside_circles(pos[n], g_xy, n_g) and ahead(g_xy - pos[n], hg)
        }

    S, G = "__start__", "__goal__"
    xy: dict[object, tuple[float, float]] = {n: (float(p[0]), float(p[1])) for n, p in pos.items()}
    xy[S], xy[G] = (float(s_xy[0]), float(s_xy[1])), (float(g_xy[0]), float(g_xy[1]))
    gx, gy = xy[G]
    max_phi = math.radians(170.0)
    adj: dict[object, list[object]] = {n: list(g.neighbors(n)) for n in g.nodes}
    for n in goal_nb:
        adj[n] = [*adj[n], G]

    def h(n: object) -> float:
        x, y = xy[n]
        return math.hypot(gx - x, gy - y)

    counter = itertools.count()
    heap: list[tuple[float, float, int, object, object]] = []
    best: dict[tuple[object, object], float] = {}
    parent: dict[tuple[object, object], tuple[object, object] | None] = {}
    # A direct leg if the start can see the goal.
    if (
        bool(region.covers(LineString([start, goal])))
        and outside_circles(g_xy, s_xy, n_s)
        and ahead(g_xy - s_xy, hs)
        and (goal_heading is None or (outside_circles(s_xy, g_xy, n_g) and ahead(g_xy - s_xy, hg)))
    ):
        c0 = float(np.hypot(*(g_xy - s_xy)))
        heapq.heappush(heap, (c0, c0, next(counter), S, G))
        best[(S, G)] = c0
        parent[(S, G)] = None

    def end_turn(phi: float, leg: float) -> float:
        # Leaving (arriving) at rest along the heading: the arc must fit in half of the leg.
        need = radius_m * math.tan(min(abs(phi), 1.4) / 2.0)
        return penalty * max(0.0, need - 0.5 * leg) + 0.1 * radius_m * abs(phi)

    def angle(d: NDArray[np.float64], h: NDArray[np.float64]) -> float:
        return math.atan2(float(d[0] * h[1] - d[1] * h[0]), float(np.dot(d, h)))

    for n in start_nb:
        leg = float(np.hypot(*(pos[n] - s_xy)))
        c0 = leg + end_turn(angle(pos[n] - s_xy, hs), leg)
        best[(S, n)] = c0
        parent[(S, n)] = None
        heapq.heappush(heap, (c0 + h(n), c0, next(counter), S, n))
    found: tuple[object, object] | None = None
    while heap:
        _, cost, _, u, v = heapq.heappop(heap)
        if cost > best.get((u, v), math.inf):
            continue
        if v == G:
            found = (u, v)
            break
        ux, uy = xy[u]
        vx, vy = xy[v]
        ex, ey = vx - ux, vy - uy
        lu = math.hypot(ex, ey)
        share_in = lu * (1.0 if u == S else 0.5)
        for w in adj.get(v, ()):
            if w == u:
                continue
            wx, wy = xy[w]
            fx, fy = wx - vx, wy - vy
            lw = math.hypot(fx, fy)
            if lu < 1e-9 or lw < 1e-9:
                tc = 0.0
            else:
                cosphi = max(-1.0, min(1.0, (ex * fx + ey * fy) / (lu * lw)))
                phi = math.acos(cosphi)
                if phi > max_phi:
                    continue
                need = radius_m * math.tan(phi / 2.0)
                share_out = lw * (1.0 if w == G else 0.5)
                short = max(0.0, need - share_in) + max(0.0, need - share_out)
                tc = penalty * short + 0.1 * radius_m * phi
            if w == G and goal_heading is not None:
                tc += end_turn(angle(g_xy - np.array(xy[v]), hg), lw)
            c = cost + lw + tc
            if c < best.get((v, w), math.inf):
                best[(v, w)] = c
                parent[(v, w)] = (u, v)
                heapq.heappush(heap, (c + h(w), c, next(counter), v, w))
    if found is None:
        raise UnreachableGoalError(
            f"no roadmap path a car can follow from ({start[0]:.3f}, {start[1]:.3f}) to "
            f"({goal[0]:.3f}, {goal[1]:.3f})"
        )
    chain: list[object] = []
    state: tuple[object, object] | None = found
    while state is not None:
        chain.append(state[1])
        state = parent[state]
        if state is None:
            break
    chain.append(S)
    pts = np.array([xy[n] for n in reversed(chain)], dtype=float)
    length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
    return RoadmapPath(pts, length)


def _reflex_vertices(free: BaseGeometry, min_turn: float = 1e-9) -> NDArray[np.float64]:
    """Reflex corners (right turns of oriented rings) of a polygon or multipolygon, shape (k, 2)."""
    out: list[NDArray[np.float64]] = []
    polys = getattr(free, "geoms", [free]) if not free.is_empty else []
    for poly in polys:
        if not isinstance(poly, Polygon):
            continue
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)[:-1]
            if len(c) < 3:
                continue
            prev = np.roll(c, 1, axis=0)
            nxt = np.roll(c, -1, axis=0)
            d1, d2 = c - prev, nxt - c
            cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
            out.append(c[cross < -min_turn])
    if not out:
        return np.zeros((0, 2))
    return np.concatenate(out)
