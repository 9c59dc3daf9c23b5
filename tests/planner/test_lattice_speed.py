"""The lattice search's fast paths against independent references.

- :func:`planner.geometry.dubins.shortest_length` and
:func:`planner.geometry.dubins.shortest_or_none` equal the
  first path of :func:`planner.geometry.dubins.dubins_paths` (bit for bit) on random and degenerate
  pairs.
- :meth:`planner.search.lattice_heuristic.HeadingField.distance` is the field at the pose's cell and
  nearest heading bin (indices computed here with numpy).
- The distance grid's bounds hold: below and above the exact (shapely) distance to the obstacles.
- :meth:`planner.search.lattice.LatticePlanner.collides` equals the exact
  :func:`planner.geometry.collision.pose_collisions` on thousands of poses near polygons (convex,
  not
  convex, small enough to lie inside the footprint), circles and the floor edge, and its grid
  decisions (surely hit, surely free) are exercised.
- ``_children`` equals the children built one primitive at a time with the exact check.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
import shapely
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Point, Polygon

from planner.geometry.collision import pose_collisions
from planner.geometry.dubins import (
    _linspace,
    dubins_paths,
    length_upper_bound,
    shortest_length,
    shortest_or_none,
)
from planner.geometry.world import CircleObstacle, PolygonObstacle, World
from planner.search.lattice import LatticePlanner, _Node
from planner.search.lattice_heuristic import HeadingField
from planner.vehicle.parameters import Vehicle

V = Vehicle()


def _pairs(rng: np.random.Generator, n: int) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    pairs = []
    for _ in range(n):
        s = tuple(float(v) for v in rng.uniform(-8.0, 8.0, 3))
        g = tuple(float(v) for v in rng.uniform(-8.0, 8.0, 3))
        pairs.append((s, g))
    # Degenerate ones: same position, same heading, straight ahead, behind, a lattice-like
    # heading multiple of pi/2 and a short hop.
    pairs += [
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        ((1.0, 2.0, 0.3), (1.0, 2.0, 2.0)),
        ((0.0, 0.0, 0.0), (5.0, 0.0, 0.0)),
        ((0.0, 0.0, 0.0), (-5.0, 0.0, 0.0)),
        ((0.0, 0.0, math.pi / 2), (3.0, 3.0, -math.pi / 2)),
        ((0.0, 0.0, 1.0), (0.01, 0.0, 1.0)),
        ((2.0, 1.0, -1.5708), (2.0, -6.0, -1.5708)),
    ]
    return pairs


@pytest.mark.parametrize("radius", [0.7, 2.9, 3.6])
def test_shortest_dubins_length_equals_the_first_of_dubins_paths(radius: float) -> None:
    rng = np.random.default_rng(11)
    for s, g in _pairs(rng, 1500):
        ref = dubins_paths(s, g, radius)[0]  # type: ignore[arg-type]
        assert shortest_length(s, g, radius) == ref.length_m  # type: ignore[arg-type]
        got = shortest_or_none(s, g, radius)  # type: ignore[arg-type]
        assert got is not None
        assert (got.word, got.segments_m, got.start) == (ref.word, ref.segments_m, ref.start)


@pytest.mark.parametrize("radius", [0.7, 3.6])
def test_length_upper_bound_is_the_shortest_csc_path_never_below_the_shortest(
    radius: float,
) -> None:
    rng = np.random.default_rng(12)
    tight = 0
    for s, g in _pairs(rng, 1500):
        paths = dubins_paths(s, g, radius)  # type: ignore[arg-type]
        bound = length_upper_bound(s, g, radius)  # type: ignore[arg-type]
        assert bound >= paths[0].length_m
        csc = [p.length_m for p in paths if p.word[1] == "S"]
        assert len(csc) >= 2  # LSL and RSR always exist
        assert bound == pytest.approx(min(csc), rel=1e-8, abs=2e-6 * radius)
        tight += bound < min(p.length_m for p in paths if p.word in ("LSL", "RSR")) - 1e-3
    assert tight > 300  # the inner tangents (LSR, RSL) count too


def test_dubins_samples_use_numpys_linspace_arithmetic() -> None:
    rng = np.random.default_rng(8)
    for _ in range(3000):
        n = int(rng.integers(1, 80))
        seg = float(rng.choice([rng.uniform(1e-6, 40.0), rng.uniform(1e-6, 1e-3)]))
        assert np.array_equal(_linspace(seg / n, seg, n), np.linspace(seg / n, seg, n))
    # The samples bit for bit as numpy's linspace and the arc closed forms give them.
    for s, g in _pairs(rng, 300):
        path = shortest_or_none(s, g, 2.9)  # type: ignore[arg-type]
        assert path is not None
        poses, _ = path.sample(0.25)
        x, y, th = path.start
        ref = [np.array([[x, y, th]])]
        for letter, seg in zip(path.word, path.segments_m, strict=True):
            if seg <= 1e-6:
                continue
            n = max(1, math.ceil(seg / 0.25))
            arc = np.linspace(seg / n, seg, n)
            if letter == "S":
                block = np.column_stack(
                    (x + arc * math.cos(th), y + arc * math.sin(th), np.full(n, th))
                )
            else:
                k = 1.0 / 2.9 if letter == "L" else -1.0 / 2.9
                t = th + k * arc
                block = np.column_stack(
                    (
                        x + (1.0 / k) * (np.sin(t) - math.sin(th)),
                        y - (1.0 / k) * (np.cos(t) - math.cos(th)),
                        t,
                    )
                )
            ref.append(block)
            x, y, th = (float(v) for v in block[-1])
        assert np.array_equal(poses, np.vstack(ref))


def test_heading_field_distance_is_the_field_at_the_cell_and_nearest_bin() -> None:
    bounds = (0.0, 0.0, 20.0, 14.0)

    def free(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.hypot(x - 8.0, y - 7.0) - 2.0  # a pillar of 2 m radius

    f = HeadingField(bounds, free, 0.7, 3.0, (15.0, 7.0, 0.5), cell_m=0.5, n_headings=24)
    rng = np.random.default_rng(5)
    pts = rng.uniform((-1.0, -1.0, -10.0), (21.0, 15.0, 10.0), (3000, 3))
    ny, nx, nh = f.shape
    ix = np.clip(np.floor(pts[:, 0] / 0.5).astype(int), 0, nx - 1)
    iy = np.clip(np.floor(pts[:, 1] / 0.5).astype(int), 0, ny - 1)
    bin_rad = 2.0 * math.pi / nh
    k = np.rint(np.mod(pts[:, 2], 2.0 * math.pi) / bin_rad).astype(int) % nh
    ref = f._dist[iy, ix, k]
    got = np.array([f.distance(*p) for p in pts])
    assert np.array_equal(got, ref)
    assert np.isfinite(got).sum() > 1000  # most of the floor reaches the goal


def _reference_field(
    bounds: tuple[float, float, float, float],
    free_distance: Callable[[np.ndarray, np.ndarray], np.ndarray],
    need_m: float,
    radius_m: float,
    goal: tuple[float, float, float],
    cell_m: float,
    n_headings: int,
) -> np.ndarray:
    """The coarse field computed state by state (every state's own moves, no broadcasting)."""
    x0, y0, x1, y1 = bounds
    nx, ny = max(1, math.ceil((x1 - x0) / cell_m)), max(1, math.ceil((y1 - y0) / cell_m))
    shape = (ny, nx, n_headings)
    gx, gy = np.meshgrid(x0 + cell_m * (np.arange(nx) + 0.5), y0 + cell_m * (np.arange(ny) + 0.5))
    free2 = free_distance(gx.ravel(), gy.ravel()).reshape(ny, nx) >= need_m - 0.5 * cell_m
    bin_rad = 2.0 * math.pi / n_headings
    length = radius_m * bin_rad
    iy, ix, k = np.meshgrid(np.arange(ny), np.arange(nx), np.arange(n_headings), indexing="ij")
    src = np.ravel_multi_index((iy, ix, k), shape)
    th = k * bin_rad
    rows, cols, wts = [], [], []
    for turn, step in ((-1, length), (0, length), (0, cell_m), (1, length)):
        if turn == 0:
            dx, dy = step * np.cos(th), step * np.sin(th)
        else:
            chord = 2.0 * radius_m * math.sin(0.5 * bin_rad)
            mid = th + 0.5 * turn * bin_rad
            dx, dy = chord * np.cos(mid), chord * np.sin(mid)
        jx = ix + np.rint(dx / cell_m).astype(int)
        jy = iy + np.rint(dy / cell_m).astype(int)
        inside = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
        ok = inside & free2[iy, ix]
        ok[inside] &= free2[jy[inside], jx[inside]]
        mx = np.clip(ix + np.rint(0.5 * dx / cell_m).astype(int), 0, nx - 1)
        my = np.clip(iy + np.rint(0.5 * dy / cell_m).astype(int), 0, ny - 1)
        ok &= free2[my, mx]
        dst = np.ravel_multi_index(
            (np.clip(jy, 0, ny - 1), np.clip(jx, 0, nx - 1), (k + turn) % n_headings), shape
        )
        ok &= dst != src
        rows.append(dst[ok])
        cols.append(src[ok])
        if turn == 0:
            wts.append(np.maximum(cell_m * np.hypot(jx - ix, jy - iy), 0.5 * step)[ok])
        else:
            wts.append(np.full(int(ok.sum()), length))
    n = ny * nx * n_headings
    # Two moves between the same states are one edge of their summed length.
    summed: dict[tuple[int, int], float] = {}
    edges = zip(
        np.concatenate(rows).tolist(),
        np.concatenate(cols).tolist(),
        np.concatenate(wts).tolist(),
        strict=True,
    )
    for r, c, w in edges:
        summed[(r, c)] = summed.get((r, c), 0.0) + w
    ends = np.array(list(summed.keys()), dtype=int).reshape(-1, 2)
    graph = csr_matrix((list(summed.values()), (ends[:, 0], ends[:, 1])), shape=(n, n))
    kx = min(max(int((goal[0] - x0) / cell_m), 0), nx - 1)
    ky = min(max(int((goal[1] - y0) / cell_m), 0), ny - 1)
    gk = round((goal[2] % (2.0 * math.pi)) / bin_rad) % n_headings
    goals = [int(np.ravel_multi_index((ky, kx, (gk + d) % n_headings), shape)) for d in (-1, 0, 1)]
    return np.asarray(dijkstra(graph, directed=True, indices=goals, min_only=True)).reshape(shape)


@pytest.mark.parametrize(("radius", "cell", "bins"), [(2.9, 0.5, 24), (3.6, 1.0, 16)])
def test_heading_field_equals_the_state_by_state_construction(
    radius: float, cell: float, bins: int
) -> None:
    world = _world()
    lp = LatticePlanner(world, V)
    need = lp.footprint.half_width_m + world.clearance_m
    for goal in ((17.0, 2.0, 0.3), (2.0, 6.0, -1.5708), (8.0, 10.5, 3.0)):
        got = HeadingField(world.bounds, lp.obstacle_distance, need, radius, goal, cell, bins)
        ref = _reference_field(world.bounds, lp.obstacle_distance, need, radius, goal, cell, bins)
        assert np.array_equal(got._dist, ref)
        assert np.isfinite(ref).mean() > 0.3


def _world() -> World:
    obstacles = (
        PolygonObstacle("rack", ((3.0, 3.0), (12.0, 3.0), (12.0, 4.2), (3.0, 4.2))),
        # Not convex: an L.
        PolygonObstacle(
            "ell", ((14.0, 6.0), (18.0, 6.0), (18.0, 7.0), (15.0, 7.0), (15.0, 10.0), (14.0, 10.0))
        ),
        # Small enough to lie wholly inside the footprint.
        PolygonObstacle("crate", ((6.0, 8.0), (6.4, 8.0), (6.2, 8.3))),
        CircleObstacle("pillar", (10.0, 8.0), 0.3),
        CircleObstacle("pin", (3.0, 9.0), 0.05),
    )
    return World((0.0, 0.0, 20.0, 12.0), obstacles, clearance_m=0.1)


def _near_poses(rng: np.random.Generator, world: World, n: int) -> np.ndarray:
    """Poses (n, 3) whose footprints are mostly within about a metre of an obstacle or edge."""
    union = world.union(0.0, quad_segs=32)
    x0, y0, x1, y1 = world.bounds
    out: list[tuple[float, float, float]] = []
    while len(out) < n:
        x, y = rng.uniform(x0 - 0.5, x1 + 0.5), rng.uniform(y0 - 0.5, y1 + 0.5)
        edge = min(x - x0, x1 - x, y - y0, y1 - y)
        if min(union.distance(Point(x, y)), edge) < 2.5:
            out.append((x, y, rng.uniform(-math.pi, math.pi)))
    return np.array(out)


def test_distance_grid_equals_the_one_from_every_grid_point() -> None:
    world = _world()
    lp = LatticePlanner(world, V)
    e = lp.settings.distance_cell_m
    ny, nx = lp._dist.shape
    gx, gy = np.meshgrid(e * np.arange(nx), e * np.arange(ny))
    grown = world.union(e * math.sqrt(0.5), quad_segs=8, outer=True)
    occ = shapely.contains_xy(grown, gx, gy)  # every point, no bounding boxes
    assert np.array_equal(lp._dist, ndimage.distance_transform_edt(~occ) * e)


def test_grid_bounds_hold_against_exact_distances() -> None:
    world = _world()
    lp = LatticePlanner(world, V)
    rng = np.random.default_rng(2)
    pts = rng.uniform((0.0, 0.0), (20.0, 12.0), (20000, 2))
    exact = np.full(len(pts), np.inf)
    for o in world.polygons:
        exact = np.minimum(exact, shapely.distance(Polygon(o.vertices), shapely.points(pts)))
    for c in world.circles:
        gap = np.maximum(np.hypot(pts[:, 0] - c.center[0], pts[:, 1] - c.center[1]) - c.radius, 0)
        exact = np.minimum(exact, gap)
    e = lp.settings.distance_cell_m
    ix = np.rint(pts[:, 0] / e).astype(int)
    iy = np.rint(pts[:, 1] / e).astype(int)
    grid = lp._dist[iy, ix]
    assert np.all(grid - lp._dist_err <= exact + 1e-12)
    assert np.all(grid + lp._dist_up >= exact - 1e-12)
    # The band between them is a little over two cell diagonals wide.
    assert lp._dist_up + lp._dist_err < 3.0 * e * math.sqrt(2.0)


@pytest.mark.parametrize("clearance", [0.1, 0.2, 0.0])
def test_collides_equals_the_exact_check_near_obstacles(
    clearance: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    import planner.search.clearance_grid as grid_module

    world = _world()
    lp = LatticePlanner(world, V)
    rng = np.random.default_rng(7 + int(10 * clearance))
    poses = _near_poses(rng, world, 2500)
    curv = rng.choice([0.0, 1.0 / lp.radius_m, -1.0 / lp.radius_m, 0.5 / lp.radius_m], len(poses))
    psi = poses[:, 2] - np.arctan(V.cg_to_rear_axle_m * curv)
    ref = pose_collisions(world, V, poses[:, 0], poses[:, 1], psi, clearance)
    exact_poses = []

    def counted(*args: object, **kwargs: object) -> np.ndarray:
        exact_poses.append(len(args[2]))  # type: ignore[arg-type]
        return pose_collisions(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(grid_module, "pose_collisions", counted)
    got = lp.collides(poses, curv, clearance)
    assert np.array_equal(got, ref)
    assert 0.2 * len(poses) < ref.sum() < 0.8 * len(poses)  # both answers are common
    # The grid decided most of the poses the disc cover could not clear, both ways: few are
    # left to the exact test.
    assert sum(exact_poses) < 0.5 * len(poses)


def test_collides_with_a_clearance_per_pose_equals_the_exact_check() -> None:
    world = _world()
    lp = LatticePlanner(world, V)
    rng = np.random.default_rng(9)
    poses = _near_poses(rng, world, 1500)
    curv = np.zeros(len(poses))
    clear = rng.choice([0.1, 0.2], len(poses))
    got = lp.collides(poses, curv, clear)
    for value in (0.1, 0.2):
        sel = clear == value
        p = poses[sel]
        ref = pose_collisions(world, V, p[:, 0], p[:, 1], p[:, 2], value)
        assert np.array_equal(got[sel], ref)


def test_children_equal_the_primitives_one_at_a_time_with_the_exact_check() -> None:
    world = _world()
    lp = LatticePlanner(world, V)
    s = lp.settings
    rng = np.random.default_rng(4)
    ends = np.array([[2.0, 6.0], [17.0, 2.0]])
    compared = 0
    for x, y, th in _near_poses(rng, world, 150):
        node = _Node(float(x), float(y), float(th), 1.5, 1.0 / lp.radius_m, 3, np.zeros((0, 3)))
        got = lp._children(node, 7, ends)
        ref = []
        for p in lp._primitives:
            loc = p.local
            glob = np.column_stack(
                (
                    x + math.cos(th) * loc[:, 0] - math.sin(th) * loc[:, 1],
                    y + math.sin(th) * loc[:, 0] + math.cos(th) * loc[:, 1],
                    th + loc[:, 2],
                )
            )
            near = np.zeros(len(glob), dtype=bool)
            for ex, ey in ends:
                near |= np.hypot(glob[:, 0] - ex, glob[:, 1] - ey) < s.relax_radius_m
            psi = glob[:, 2] - np.arctan(V.cg_to_rear_axle_m * p.curvature)
            hit = np.zeros(len(glob), dtype=bool)
            for value, sel in ((0.1, near), (0.2, ~near)):
                hit[sel] = pose_collisions(world, V, glob[sel, 0], glob[sel, 1], psi[sel], value)
            if not hit.any():
                cost = p.length_m * (1.0 + (s.turn_penalty if p.curvature != 0.0 else 0.0))
                cost += s.switch_penalty_m if p.curvature != node.curvature else 0.0
                ref.append((glob, 1.5 + cost, p.curvature))
        assert len(got) == len(ref)
        for child, (glob, g, k) in zip(got, ref, strict=True):
            assert np.array_equal(child.samples, glob)
            assert (child.x, child.y, child.th) == tuple(glob[-1])
            assert (child.g, child.curvature, child.parent) == (g, k, 7)
        compared += len(ref)
    assert 150 < compared < 0.9 * 150 * len(lp._primitives)  # both kinds of primitive
