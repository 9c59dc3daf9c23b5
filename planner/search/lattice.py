"""Heading-aware seed paths: a hybrid-A* search over (x, y, θ) with forward-only arcs.

The roadmap's shortest path ignores the start and arrival headings; a car-like AGV that drives
forward only cannot follow it near the stations. This module searches, as in hybrid A* (Dolgov et
al. 2008), over continuous poses expanded by motion primitives (straight and left/right arcs of
radius ``radius_factor`` × the minimum turning radius L / tan δ_max), with a discretised closed
set, cost = path length (+ a small penalty for turning and for changing the curvature), and the
heuristic max(Euclidean distance, Dubins length to the goal pose, a 2-D grid Dijkstra distance
over the free space of a disc of the half-width plus clearance). Every few expansions a Dubins
shot to the goal is tried and accepted if collision-free, so paths end exactly at the goal pose.

Collision checks use the footprint at the body heading ψ = θ − atan(L_b κ) (the low-speed
sideslip on an arc of curvature κ): a cover of three discs is tested against a Euclidean distance
grid of the obstacles (conservative), and only the poses it cannot clear go to the exact test of
:func:`planner.geometry.collision.pose_collisions`. The per-world precomputation lives in a
:class:`LatticePlanner`; build one per world and vehicle and reuse it for many queries.
"""

from __future__ import annotations

import copy
import heapq
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import PoseError, SearchLimitError, UnreachableGoalError
from planner.geometry.collision import Footprint, pose_obstacles
from planner.geometry.dubins import (
    DubinsPath,
    Pose3,
    advance,
    length_upper_bound,
    shortest_length,
    shortest_or_none,
)
from planner.geometry.world import World
from planner.search.lattice_fields import LatticeFields
from planner.search.lattice_types import LatticePath, LatticeSettings, NoLatticePathError
from planner.vehicle.parameters import Vehicle


@dataclass(frozen=True)
class _Primitive:
    curvature: float
    length_m: float
    local: NDArray[np.float64]  # (k, 3) end-inclusive samples in the start frame, start excluded


@dataclass(frozen=True)
class _PrimitiveSet:
    """Every primitive's samples stacked (n = total samples), transformed in one broadcast."""

    lx: NDArray[np.float64]  # (n,) local x (m)
    ly: NDArray[np.float64]  # (n,) local y (m)
    lth: NDArray[np.float64]  # (n,) local heading (rad)
    body_offset: NDArray[np.float64]  # (n,) sideslip angle atan(L_b κ) at each sample (rad)
    starts: NDArray[np.intp]  # (P,) first sample of each primitive
    group: NDArray[np.intp]  # (n,) primitive of each sample
    ends: list[int]  # (P,) last sample of each primitive
    costs: list[float]  # (P,) cost without the switch penalty (m)
    reach_m: float  # the longest primitive (m): every sample lies within it of the node

    @classmethod
    def of(cls, prims: list[_Primitive], lb_m: float, turn_penalty: float) -> _PrimitiveSet:
        local = np.vstack([p.local for p in prims])
        curv = np.concatenate([np.full(p.local.shape[0], p.curvature) for p in prims])
        sizes = np.array([p.local.shape[0] for p in prims])
        starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.intp)
        return cls(
            lx=np.ascontiguousarray(local[:, 0]),
            ly=np.ascontiguousarray(local[:, 1]),
            lth=np.ascontiguousarray(local[:, 2]),
            body_offset=np.arctan(lb_m * curv),
            starts=starts,
            group=np.repeat(np.arange(len(prims)), sizes).astype(np.intp),
            ends=[int(v) for v in starts + sizes - 1],
            costs=[
                p.length_m * (1.0 + (turn_penalty if p.curvature != 0.0 else 0.0)) for p in prims
            ],
            reach_m=max(p.length_m for p in prims),
        )


@dataclass
class _Node:
    x: float
    y: float
    th: float
    g: float
    curvature: float
    parent: int
    samples: NDArray[np.float64] = field(repr=False)  # (k, 3) poses from the parent, end incl.


class LatticePlanner(LatticeFields):
    """Hybrid-A* seed paths in one world for one vehicle (holds the per-world precomputation).

    Parameters
    ----------
    world : World
        Floor, obstacles and clearance.
    vehicle : Vehicle
        Footprint and steering geometry.
    settings : LatticeSettings, optional
    """

    def __init__(
        self, world: World, vehicle: Vehicle, settings: LatticeSettings | None = None
    ) -> None:
        self.world = world
        self.vehicle = vehicle
        self.settings = s = settings if settings is not None else LatticeSettings()
        self.footprint = fp = Footprint.of(vehicle)
        self.min_radius_m = vehicle.wheelbase_m / math.tan(vehicle.max_steering_angle_rad)
        self.radius_m = s.radius_factor * self.min_radius_m
        self._lb = vehicle.cg_to_rear_axle_m
        # Disc cover of the footprint: five discs along the body axis.
        k = 5
        seg = (fp.front_m + fp.rear_m) / k
        self._disc_offsets = np.asarray(-fp.rear_m + seg * (np.arange(k) + 0.5), dtype=float)
        self._disc_radius = math.hypot(seg / 2.0, fp.half_width_m)
        # Discs of the half-width inside the footprint, for the coarse heading-aware field: at
        # both ends (the half-width in from them) and between, at most a half-width apart.
        first, last = -fp.rear_m + fp.half_width_m, fp.front_m - fp.half_width_m
        if last > first:
            n_axis = 1 + math.ceil((last - first) / fp.half_width_m)
            self._axis_offsets = tuple(float(v) for v in np.linspace(first, last, n_axis))
        else:  # a body no longer than it is wide: one disc, at its middle
            self._axis_offsets = (0.5 * (first + last),)
        self._build_distance_grid()
        self._build_footprint_bounds()
        self._init_fields()
        self._primitives = self._build_primitives()
        self._pset = _PrimitiveSet.of(self._primitives, self._lb, s.turn_penalty)
        # A time.perf_counter() value past which every query stops (the route's deadline).
        self.deadline: float | None = None

    def with_radius_factor(
        self, radius_factor: float, time_limit_s: float | None = None
    ) -> LatticePlanner:
        """A planner with another arc radius (and time limit) sharing this one's grids."""
        other = copy.copy(self)
        limit = self.settings.time_limit_s if time_limit_s is None else time_limit_s
        other.settings = replace(self.settings, radius_factor=radius_factor, time_limit_s=limit)
        other.radius_m = radius_factor * self.min_radius_m
        other._primitives = other._build_primitives()
        other._pset = _PrimitiveSet.of(other._primitives, other._lb, other.settings.turn_penalty)
        return other

    def _build_primitives(self) -> list[_Primitive]:
        s = self.settings
        prims = []
        for frac in s.curvature_fractions:
            k = frac / self.radius_m
            for length in s.arc_lengths_m:
                n = max(1, math.ceil(length / s.check_step_m))
                local = advance(0.0, 0.0, 0.0, k, np.linspace(length / n, length, n))
                prims.append(_Primitive(k, length, local))
        return prims

    # --- collision ----------------------------------------------------------------------------
    def plan(self, start: Pose3, goal: tuple[float, float, float | None]) -> LatticePath:
        """A collision-free forward path from ``start`` to ``goal``.

        Parameters
        ----------
        start : (x, y, theta)
            Start pose of the CG (m, m, rad).
        goal : (x, y, theta or None)
            Goal position (m) and arrival heading (rad), or None for any heading.

        Raises
        ------
        PoseError
            The start or goal footprint is not free.
        UnreachableGoalError
            The goal lies in a part of the floor the start cannot reach.
        NoLatticePathError
            Every reachable pose was expanded without reaching the goal (no forward path).
        SearchLimitError
            The expansion or wall-time limit was reached.
        """
        began = time.perf_counter()
        s = self.settings
        # The wall-time safety net: the query's own limit, or the route's deadline if sooner.
        stop = began + s.time_limit_s
        if self.deadline is not None:
            stop = min(stop, self.deadline)
        sx, sy, sth = (float(v) for v in start)
        gx, gy = float(goal[0]), float(goal[1])
        gth = None if goal[2] is None else float(goal[2])
        self._check_pose("start", (sx, sy, sth))
        if gth is not None:
            self._check_pose("goal", (gx, gy, gth))
        ends = np.array([[sx, sy], [gx, gy]])
        field_ = self._goal_field(gx, gy)
        iy, ix = self._hcell(sx, sy)
        if not math.isfinite(field_[iy, ix]):
            raise UnreachableGoalError(
                f"goal ({gx:.3f}, {gy:.3f}) cannot be reached from start ({sx:.3f}, {sy:.3f}): "
                "it lies in a part of the floor enclosed by obstacles"
            )

        coarse = self._search_field((sx, sy, sth), gx, gy, gth) if gth is not None else None

        # _hcell and the field lookup inlined (Python floats from a flat view).
        cell, bx0, by0 = s.heuristic_cell_m, self.world.bounds[0], self.world.bounds[1]
        hny, hnx = self._hshape
        flat = field_.reshape(-1)
        radius, weight = self.radius_m, s.heading_field_weight

        def heuristic(x: float, y: float, th: float, lazy: bool = False) -> tuple[float, bool]:
            """The heuristic (m), exact; or with ``lazy`` maybe a lower bound (then False)."""
            cy = min(max(int((y - by0) / cell), 0), hny - 1)
            cx = min(max(int((x - bx0) / cell), 0), hnx - 1)
            h = max(math.hypot(gx - x, gy - y), flat.item(cy * hnx + cx))
            weighted, exact = None, True
            if coarse is not None:
                hc = coarse.distance(x, y, th)
                weighted = weight * hc if math.isfinite(hc) else None
            if gth is not None:
                # max(h, dubins, weighted) is max(h, weighted) when the Dubins length cannot
                # exceed it: the exact length only when its upper bound says it might.
                other = h if weighted is None else max(h, weighted)
                if lazy:  # every step below is monotone: without the length, a lower bound
                    exact = False
                elif length_upper_bound((x, y, th), (gx, gy, gth), radius) > other:
                    h = max(h, shortest_length((x, y, th), (gx, gy, gth), radius))
            if coarse is not None:
                # Coarse cells and bins make it a little long or short; inf: a dead end there.
                h = max(h, weighted if weighted is not None else 4.0 * h + 50.0)
            return h, exact

        nodes = [_Node(sx, sy, sth, 0.0, 0.0, -1, np.zeros((0, 3)))]
        counter = 0
        heap: list[tuple[float, int, int]] = [(heuristic(sx, sy, sth)[0], counter, 0)]
        closed: set[tuple[int, int, int]] = set()
        # Nodes queued under a lower bound of their key (the Dubins length left out): popped,
        # they get the exact key, and are queued again unless it is the same. An entry is
        # popped under its exact key just when the plain search pops it (every other entry's
        # exact key is at least its own key), so the expansion order does not change, and the
        # Dubins length is computed only for the nodes that come near the front.
        pending: set[int] = set()
        weight_h = s.heuristic_weight
        expansions = 0
        while heap:
            f, tie, i = heapq.heappop(heap)
            node = nodes[i]
            key = self._key(node.x, node.y, node.th)
            if key in closed:
                continue
            if i in pending:
                pending.discard(i)
                exact_f = node.g + weight_h * heuristic(node.x, node.y, node.th)[0]
                if exact_f != f:
                    heapq.heappush(heap, (exact_f, tie, i))
                    continue
            closed.add(key)
            expansions += 1
            if expansions > s.max_expansions or time.perf_counter() > stop:
                raise SearchLimitError(
                    f"lattice search from ({sx:.3f}, {sy:.3f}) to ({gx:.3f}, {gy:.3f}) reached "
                    f"its limit ({expansions - 1} expansions, "
                    f"{time.perf_counter() - began:.2f} s)"
                )
            near = math.hypot(gx - node.x, gy - node.y) < 2.0 * self.radius_m
            shots: list[DubinsPath] = []
            if near or expansions % s.shot_every == 1:
                cy, cx = self._hcell(node.x, node.y)
                shots = self._shot_candidates(node, gx, gy, gth, float(field_[cy, cx]))
            # The children are checked with the first shot (one batch); a free shot ends it.
            children, shot = self._expand(node, i, ends, shots, closed)
            if shot is not None:
                return self._path(nodes, i, shot, expansions, began)
            for child in children:
                if self._key(child.x, child.y, child.th) in closed:
                    continue
                nodes.append(child)
                counter += 1
                h, exact = heuristic(child.x, child.y, child.th, lazy=True)
                if not exact:
                    pending.add(len(nodes) - 1)
                heapq.heappush(heap, (child.g + weight_h * h, counter, len(nodes) - 1))
        raise NoLatticePathError(
            f"no forward path of radius {self.radius_m:.2f} m from ({sx:.3f}, {sy:.3f}, "
            f"{sth:.3f}) to ({gx:.3f}, {gy:.3f}) ({expansions} poses expanded)"
        )

    def _check_pose(self, what: str, pose: Pose3) -> None:
        hits = pose_obstacles(self.world, self.vehicle, pose)
        if hits:
            raise PoseError(
                f"{what} ({pose[0]:.3f}, {pose[1]:.3f}, {pose[2]:.3f}): the footprint "
                + ("leaves the floor" if hits[0] == "floor edge" else f"hits obstacle '{hits[0]}'")
            )

    def _key(self, x: float, y: float, th: float) -> tuple[int, int, int]:
        s = self.settings
        return (
            math.floor(x / s.xy_cell_m),
            math.floor(y / s.xy_cell_m),
            math.floor((th % (2.0 * math.pi)) / s.heading_cell_rad),
        )

    def _children(self, node: _Node, index: int, ends: NDArray[np.float64]) -> list[_Node]:
        """The collision-free children of ``node`` (index ``index``), in primitive order."""
        return self._expand(node, index, ends, [])[0]

    def _expand(
        self,
        node: _Node,
        index: int,
        ends: NDArray[np.float64],
        shots: list[DubinsPath],
        closed: set[tuple[int, int, int]] | None = None,
    ) -> tuple[list[_Node], tuple[NDArray[np.float64], NDArray[np.float64]] | None]:
        """The children of ``node``, or the samples and curvatures of the first free shot.

        The first shot's samples are checked in one batch with the children's. Children
        ending in a ``closed`` cell are left out unchecked (the search drops them anyway).
        """
        s = self.settings
        ps = self._pset
        c, sn = math.cos(node.th), math.sin(node.th)
        # All primitives at once (the same arithmetic per sample as one primitive at a time).
        allp = np.empty((ps.lx.shape[0], 3))
        allp[:, 0] = node.x + c * ps.lx - sn * ps.ly
        allp[:, 1] = node.y + sn * ps.lx + c * ps.ly
        allp[:, 2] = node.th + ps.lth
        last = allp[ps.ends].tolist()
        n_prims = len(self._primitives)
        wanted = [closed is None or self._key(*e) not in closed for e in last]
        if all(wanted):
            rows, psi, group = allp, allp[:, 2] - ps.body_offset, ps.group
        else:
            mask = np.array(wanted)[ps.group]
            rows, group = allp[mask], ps.group[mask]
            psi = rows[:, 2] - ps.body_offset[mask]
        far = s.relax_radius_m + ps.reach_m + 1e-6
        if all(math.hypot(node.x - ex, node.y - ey) > far for ex, ey in ends.tolist()):
            clear: float | NDArray[np.float64] = self.world.clearance_m + s.extra_clearance_m
        else:
            clear = self.search_clearance(rows, ends)
        if shots:
            shot, shot_psi = self._shot_samples(shots[0])
            n = rows.shape[0]
            blocked_all = self._collides_at(
                np.concatenate((rows, shot[0])),
                np.concatenate((psi, shot_psi)),
                np.concatenate(
                    (np.broadcast_to(clear, (n,)), self.search_clearance(shot[0], ends))
                ),
                np.concatenate((group, np.full(shot[0].shape[0], n_prims, dtype=np.intp))),
                n_prims + 1,
            )
            if not blocked_all[n_prims]:
                return [], shot
            for path in shots[1:]:
                shot, shot_psi = self._shot_samples(path)
                one = np.zeros(shot[0].shape[0], dtype=np.intp)
                gap = self.search_clearance(shot[0], ends)
                if not self._collides_at(shot[0], shot_psi, gap, one, 1)[0]:
                    return [], shot
            blocked = blocked_all[:n_prims].tolist()
        elif rows.shape[0]:
            blocked = self._collides_at(rows, psi, clear, group, n_prims).tolist()
        else:
            return [], None
        out = []
        for k, p in enumerate(self._primitives):
            if wanted[k] and not blocked[k]:
                cost = ps.costs[k]
                if p.curvature != node.curvature:
                    cost += s.switch_penalty_m
                end = last[k]
                a, b = int(ps.starts[k]), ps.ends[k] + 1
                out.append(
                    _Node(end[0], end[1], end[2], node.g + cost, p.curvature, index, allp[a:b])
                )
        return out, None

    def _shot_candidates(
        self, node: _Node, gx: float, gy: float, gth: float | None, grid_m: float
    ) -> list[DubinsPath]:
        """Dubins paths to the goal worth sampling, shortest first (the first free one is taken).

        A Dubins path much shorter than the grid distance ``grid_m`` (m) around the obstacles
        must cross one, so it is not sampled.
        """
        s = self.settings
        if gth is not None:
            headings = [gth]
        else:
            headings = list(2.0 * math.pi * np.arange(s.goal_headings) / s.goal_headings)
        cands = []
        for h in headings:
            best = shortest_or_none((node.x, node.y, node.th), (gx, gy, h), self.radius_m)
            cands += [] if best is None else [best]
        h_cell = self.settings.heuristic_cell_m
        return [
            path
            for path in sorted(cands, key=lambda p: p.length_m)
            if not path.length_m < 0.92 * grid_m - 2.0 * h_cell
        ]

    def _shot_samples(
        self, path: DubinsPath
    ) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]:
        """A shot's samples (m, 3) and curvatures (m,) after its start, and their body headings."""
        poses, curv = path.sample(self.settings.check_step_m)
        curv[-1] = 0.0  # at rest at the goal the body is along the path (pose checked)
        p, k = poses[1:], curv[1:]
        return (p, k), p[:, 2] - np.arctan(self._lb * k)

    def _path(
        self,
        nodes: list[_Node],
        last: int,
        shot: tuple[NDArray[np.float64], NDArray[np.float64]],
        expansions: int,
        began: float,
    ) -> LatticePath:
        chain = []
        i = last
        while i >= 0:
            chain.append(nodes[i])
            i = nodes[i].parent
        chain.reverse()
        root = chain[0]
        poses = [np.array([[root.x, root.y, root.th]])]
        curv = [np.zeros(1)]
        for n in chain[1:]:
            poses.append(n.samples)
            curv.append(np.full(n.samples.shape[0], n.curvature))
        poses.append(shot[0])
        curv.append(shot[1])
        all_poses = np.vstack(poses)
        all_curv = np.concatenate(curv)
        if all_curv.size > 1:
            all_curv[0] = all_curv[1]
        steps = np.hypot(np.diff(all_poses[:, 0]), np.diff(all_poses[:, 1]))
        arc = np.concatenate(([0.0], np.cumsum(steps)))
        keep = np.concatenate(([True], steps > 1e-9))
        return LatticePath(
            poses=all_poses[keep],
            curvature=all_curv[keep],
            arc_m=arc[keep],
            expansions=expansions,
            compute_time_s=time.perf_counter() - began,
        )
