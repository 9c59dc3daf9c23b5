"""Shortcuts of a lattice path: Dubins paths between its poses where they are shorter and free.

The lattice search expands primitives of fixed lengths and curvatures over a grid of 10° headings
with a weighted heuristic, so its paths carry small S-bends and detours that no driver would make
(a 2 m zigzag in an open aisle). Each costs route time, and passing positions where the spline
swings (the timing's hardest places). The shortcut pass replaces a stretch of the path by the
shortest Dubins path between its end poses (same radius as the search, so the curvature stays
that of the primitives) where that is shorter and passes the search's own collision test.
Greedy from the start, farthest end first: deterministic, bounded in checks.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.geometry.dubins import shortest_or_none
from planner.search.lattice import LatticePath, LatticePlanner


def shortcut_path(
    planner: LatticePlanner,
    path: LatticePath,
    keep_m: float,
    anchor_step_m: float = 1.0,
    min_gain_m: float = 0.05,
    max_checks: int = 24,
) -> LatticePath:
    """``path`` with stretches replaced by shorter free Dubins paths of the planner's radius.

    The first and last ``keep_m`` of the path stay as they are (the straight leads at the
    stations). Stretches run between anchor poses ``anchor_step_m`` of arc apart; from each
    anchor the farthest anchor is tried first, then halfway there, and so on; a shortcut is
    taken when it saves at least ``min_gain_m`` and its poses are free by the planner's test
    (the search clearance: the world's, plus the search margin away from the stations). At
    most ``max_checks`` collision tests in all.
    """
    arc = path.arc_m
    total = path.length_m
    if total <= 2.0 * keep_m + anchor_step_m:
        return path
    marks = np.arange(keep_m, total - keep_m + 1e-9, anchor_step_m)
    anchors = np.unique(np.searchsorted(arc, marks))
    anchors = anchors[(anchors > 0) & (anchors < arc.size - 1)]
    if anchors.size < 2:
        return path
    ends = path.poses[[0, -1], :2]
    step = planner.settings.check_step_m
    pieces: list[tuple[int, int, NDArray[np.float64], NDArray[np.float64]]] = []
    checks = 0
    a = 0
    while a < anchors.size - 1 and checks < max_checks:
        i = int(anchors[a])
        b = anchors.size - 1
        taken = False
        while b > a and checks < max_checks:
            j = int(anchors[b])
            start = (float(path.poses[i, 0]), float(path.poses[i, 1]), float(path.poses[i, 2]))
            goal = (float(path.poses[j, 0]), float(path.poses[j, 1]), float(path.poses[j, 2]))
            dubins = shortest_or_none(start, goal, planner.radius_m)
            if dubins is not None and dubins.length_m < arc[j] - arc[i] - min_gain_m:
                poses, curv = dubins.sample(step)
                checks += 1
                if not planner.any_collides(poses, curv, planner.search_clearance(poses, ends)):
                    pieces.append((i, j, poses, curv))
                    a, taken = b, True
                    break
            b = a + (b - a) // 2 if b - a > 1 else a
        if not taken:
            a += 1
    return _spliced(path, pieces) if pieces else path


def _spliced(
    path: LatticePath, pieces: list[tuple[int, int, NDArray[np.float64], NDArray[np.float64]]]
) -> LatticePath:
    """``path`` with poses i..j of each piece (in order, disjoint) replaced by its samples."""
    poses: list[NDArray[np.float64]] = []
    curv: list[NDArray[np.float64]] = []
    shift = 0.0  # the unwrapped heading of the rest of the path follows the shortcut's turning
    last = 0
    for i, j, p, k in pieces:
        kept = path.poses[last:i].copy()
        kept[:, 2] += shift
        poses.append(kept)
        curv.append(path.curvature[last:i])
        p = p.copy()
        p[:, 2] += path.poses[i, 2] + shift - p[0, 2]
        poses.append(p[:-1])
        curv.append(k[:-1])
        shift += p[-1, 2] - (path.poses[j, 2] + shift)
        shift = 2.0 * math.pi * round(shift / (2.0 * math.pi))
        last = j
    tail = path.poses[last:].copy()
    tail[:, 2] += shift
    poses.append(tail)
    curv.append(path.curvature[last:])
    all_poses = np.vstack(poses)
    steps = np.hypot(np.diff(all_poses[:, 0]), np.diff(all_poses[:, 1]))
    keep = np.concatenate(([True], steps > 1e-9))
    all_poses = all_poses[keep]
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(all_poses[:, :2], axis=0).T))))
    return LatticePath(
        poses=all_poses,
        curvature=np.concatenate(curv)[keep],
        arc_m=arc,
        expansions=path.expansions,
        compute_time_s=path.compute_time_s,
    )
