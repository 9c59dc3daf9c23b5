"""Shortcuts of a lattice path (:mod:`planner.search.lattice_shortcut`), against references built
here.

- A straight path with an S-bend detour (four arcs of the search radius, built by integrating
  the curvature) in an open floor: the detour goes, the path gets shorter by at least the
  detour's excess over the chord (computed in closed form), its ends and first and last
  ``keep_m`` are unchanged, it stays continuous in position and in unwrapped heading, its
  curvature stays within the search radius, and every pose is free by a shapely test of a
  footprint built here.
- A pillar on the chord: the shortcut keeps clear of it (shapely), shorter than the detour and
  longer than the shortcut that ignores the pillar.
- The same inputs give the same path (twice in one process, and after other shortcuts).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray
from shapely.geometry import Point, Polygon, box

from planner.geometry.dubins import advance
from planner.geometry.world import CircleObstacle, World
from planner.search.lattice import LatticePath, LatticePlanner
from planner.search.lattice_shortcut import shortcut_path
from planner.vehicle.parameters import Vehicle

V = Vehicle()
CLEAR = 0.1
KEEP = 2.0
STEP = 0.25
FLOOR = (0.0, 0.0, 40.0, 24.0)


def _path(pieces: list[tuple[float, float]], start: tuple[float, float, float]) -> LatticePath:
    """A path of (curvature, length) pieces from ``start``, sampled every STEP or less."""
    poses = [np.array([start])]
    curv = [np.zeros(1)]
    x, y, th = start
    for k, length in pieces:
        n = max(1, math.ceil(length / STEP))
        p = advance(x, y, th, k, np.linspace(length / n, length, n))
        poses.append(p)
        curv.append(np.full(n, k))
        x, y, th = (float(v) for v in p[-1])
    all_poses = np.vstack(poses)
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(all_poses[:, :2], axis=0).T))))
    return LatticePath(all_poses, np.concatenate(curv), arc, expansions=0, compute_time_s=0.0)


FRONT, REAR, HALF_W = V.length_m - V.cg_to_rear_end_m, V.cg_to_rear_end_m, V.width_m / 2.0


def _body(x: float, y: float, psi: float) -> Polygon:
    """The body rectangle from the vehicle's dimensions (not planner.geometry.collision)."""
    c, s = math.cos(psi), math.sin(psi)
    local = [(-REAR, -HALF_W), (FRONT, -HALF_W), (FRONT, HALF_W), (-REAR, HALF_W)]
    return Polygon([(x + c * u - s * v, y + s * u + c * v) for u, v in local])


def _blocked(world: World, path: LatticePath, lb: float) -> list[int]:
    """Poses whose footprint (turned by the low-speed sideslip atan(L_b κ)) is not free."""
    inner = box(*world.bounds).buffer(-world.clearance_m, join_style="mitre")
    obstacles = [Point(c.center).buffer(c.radius, 256) for c in world.circles]
    bad = []
    for i, (x, y, th) in enumerate(path.poses):
        body = _body(x, y, th - math.atan(lb * path.curvature[i]))
        if not inner.covers(body) or any(o.distance(body) < world.clearance_m for o in obstacles):
            bad.append(i)
    return bad


def _detour(radius: float, angle: float) -> list[tuple[float, float]]:
    """Straight, S-bend out and back (left, right, right, left, each ``angle``), straight."""
    arc = radius * angle
    k = 1.0 / radius
    return [(0.0, 4.0), (k, arc), (-k, arc), (-k, arc), (k, arc), (0.0, 12.0)]


def _continuous(path: LatticePath) -> None:
    steps = np.hypot(*np.diff(path.poses[:, :2], axis=0).T)
    assert steps.max() <= STEP + 1e-9 and steps.min() > 0.0
    # the unwrapped heading moves by at most what the curvature allows over one step
    assert np.abs(np.diff(path.poses[:, 2])).max() <= STEP * np.abs(path.curvature).max() + 1e-9
    assert np.allclose(path.arc_m, np.concatenate(([0.0], np.cumsum(steps))))


def test_an_s_bend_detour_is_cut_and_the_ends_stay() -> None:
    world = World(FLOOR, (), CLEAR)
    planner = LatticePlanner(world, V)
    radius, angle = planner.radius_m, 0.6
    start = (3.0, 12.0, 0.0)
    path = _path(_detour(radius, angle), start)
    # The S-bend's chord (closed form): each pair of opposite arcs moves 2 r sin(a) along and
    # 2 r (1 - cos(a)) across; the two pairs cancel across, so the detour's chord is 4 r sin(a).
    chord = 4.0 * radius * math.sin(angle)
    excess = 4.0 * radius * angle - chord
    assert np.allclose(path.poses[-1, :2], [start[0] + 16.0 + chord, start[1]], atol=1e-9)
    cut = shortcut_path(planner, path, keep_m=KEEP)
    assert cut.length_m <= path.length_m - 0.9 * excess
    assert np.allclose(cut.poses[0], path.poses[0]) and np.allclose(cut.poses[-1], path.poses[-1])
    for lo, hi in ((0.0, KEEP), (path.length_m - KEEP, path.length_m)):
        sel = (path.arc_m >= lo) & (path.arc_m <= hi)
        mine = (cut.arc_m >= lo + (cut.length_m - path.length_m) * (lo > 0)) & (
            cut.arc_m <= hi + (cut.length_m - path.length_m) * (lo > 0)
        )
        assert np.allclose(path.poses[sel][:, :2], cut.poses[mine][:, :2], atol=1e-9)
    _continuous(cut)
    assert np.abs(cut.curvature).max() <= 1.0 / radius + 1e-9
    assert not _blocked(world, cut, V.cg_to_rear_axle_m)


def test_a_pillar_on_the_chord_is_kept_clear_of() -> None:
    planner_free = LatticePlanner(World(FLOOR, (), CLEAR), V)
    radius, angle = planner_free.radius_m, 0.6
    start = (3.0, 12.0, 0.0)
    path = _path(_detour(radius, angle), start)
    chord_mid = (start[0] + 4.0 + 2.0 * radius * math.sin(angle), start[1])
    pillar = CircleObstacle("pillar", chord_mid, 0.3)
    world = World(FLOOR, (pillar,), CLEAR)
    planner = LatticePlanner(world, V)
    assert not _blocked(world, path, V.cg_to_rear_axle_m), "the detour must go round the pillar"
    cut = shortcut_path(planner, path, keep_m=KEEP)
    free_cut = shortcut_path(planner_free, path, keep_m=KEEP)
    # shorter than the detour, longer than the cut that ignores the pillar
    assert free_cut.length_m + 0.1 < cut.length_m < path.length_m - 0.1
    _continuous(cut)
    assert not _blocked(world, cut, V.cg_to_rear_axle_m)


@pytest.mark.parametrize("angle", [0.4, 0.6])
def test_shortcuts_are_reproducible(angle: float) -> None:
    planner = LatticePlanner(World(FLOOR, (), CLEAR), V)
    path = _path(_detour(planner.radius_m, angle), (3.0, 12.0, 0.0))
    first: NDArray[np.float64] = shortcut_path(planner, path, keep_m=KEEP).poses
    other = _path(_detour(planner.radius_m, 0.5), (5.0, 8.0, 0.3))
    shortcut_path(planner, other, keep_m=KEEP)
    again = shortcut_path(planner, path, keep_m=KEEP).poses
    assert np.array_equal(first, again)
