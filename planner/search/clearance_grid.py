"""The lattice planner's clearance grid: distances to the obstacles and fast footprint tests.

A Euclidean distance grid of the obstacles decides most footprint tests at once: a cover of five
discs along the body clears the poses that are surely free, the footprint perimeter's bounds
settle most of the rest both ways, and only the poses left go to the exact test of
:func:`planner.geometry.collision.pose_collisions`. :meth:`ClearanceGrid.with_obstacles` patches
the grid for a world with more polygons (a station pair's keep-outs) in milliseconds.
"""

from __future__ import annotations

import copy
import math
import weakref
from typing import TYPE_CHECKING, Self

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy import ndimage

from planner.geometry.collision import Footprint, pose_collisions
from planner.geometry.world import PolygonObstacle, World
from planner.search.footprint_kernel import classify_poses
from planner.vehicle.parameters import Vehicle

if TYPE_CHECKING:
    from planner.search.lattice import LatticeSettings

_NO_GROUPS = np.zeros(0, dtype=np.intp)  # every pose its own group
#: Grids of derived planners that were collected, by shape, for the next derived planner: a
#: fresh grid (23 MB on the paper site) is first touched page by page, and the page faults of
#: two processes at once cost tens of times their system time on the 2-core VMs measured
#: (2-worker bench: 44,600 faults over the paper site's 20 routes, 81 % of them filling a fresh
#: grid; 1.6-1.8 s of system time against 0.05 s in one process alone).
_SPARE_GRIDS: dict[tuple[int, ...], list[NDArray[np.float64]]] = {}
_MAX_SPARE = 2


class ClearanceGrid:
    """Distance grid and footprint tests of one world (the base of the lattice planner).

    The subclass sets ``world``, ``settings``, ``footprint``, the disc cover (``_disc_offsets``,
    ``_disc_radius``) and ``_lb`` (CG to rear axle), then calls ``_build_distance_grid`` and
    ``_build_footprint_bounds``.
    """

    world: World
    vehicle: Vehicle
    settings: LatticeSettings
    footprint: Footprint
    _disc_offsets: NDArray[np.float64]
    _disc_radius: float
    _lb: float

    def with_obstacles(self, world: World, cap_m: float = 1.5) -> Self:
        """This planner in ``world``: the same floor and clearance with more polygon obstacles.

        The heuristics (the 2-D grid distances and the heading-aware fields, with their caches)
        are shared with this planner: more obstacles only lengthen paths, so they stay lower
        bounds. The distance grid takes the exact distance to each added polygon within
        ``cap_m`` of it (every value is capped at ``cap_m``, far above any clearance the
        search tests, so each stays a lower bound); the exact collision tests use ``world``.
        Deriving the planner of every station pair of a layout from the layout's own costs a few
        milliseconds instead of a new distance transform and new heuristics.
        """
        if world.bounds != self.world.bounds or world.clearance_m != self.world.clearance_m:
            raise ValueError("with_obstacles: the floor and the clearance must be the same")
        base = set(self.world.obstacles)
        extra = [o for o in world.obstacles if o not in base]
        if len(extra) + len(base) != len(world.obstacles) or any(
            not isinstance(o, PolygonObstacle) for o in extra
        ):
            raise ValueError("with_obstacles: the world must add polygons to this planner's")
        other = copy.copy(self)
        other.world = world
        spare = _SPARE_GRIDS.setdefault(self._dist.shape, [])
        dist = np.minimum(self._dist, cap_m, out=spare.pop() if spare else None)
        weakref.finalize(other, _keep_spare, spare, dist)
        for o in extra:
            assert isinstance(o, PolygonObstacle)
            patch = self._polygon_patch(tuple(map(tuple, o.vertices)), cap_m)
            if patch is None:
                continue
            (i0, i1, j0, j1), d = patch
            np.minimum(dist[i0:i1, j0:j1], d, out=dist[i0:i1, j0:j1])
        other._dist = dist
        other._dist_flat = dist.ravel()
        other._build_footprint_bounds()
        return other

    def _polygon_patch(
        self, vertices: tuple[tuple[float, ...], ...], cap_m: float
    ) -> tuple[tuple[int, int, int, int], NDArray[np.float64]] | None:
        """The grid window (i0, i1, j0, j1) within ``cap_m`` of a polygon and the exact distances
        there, computed once per polygon and kept (the station keep-outs of a layout recur in
        every pair's world; the patch depends only on the polygon and the grid)."""
        cache = self.__dict__.setdefault("_patches", {})
        key = (vertices, cap_m)
        if key not in cache:
            e = self.settings.distance_cell_m
            x0, y0 = self.world.bounds[0], self.world.bounds[1]
            ny, nx = self._dist.shape
            v = np.asarray(vertices, dtype=float)
            lo, hi = v.min(axis=0) - cap_m, v.max(axis=0) + cap_m
            j0, i0 = max(0, math.floor((lo[0] - x0) / e)), max(0, math.floor((lo[1] - y0) / e))
            j1 = min(nx, math.ceil((hi[0] - x0) / e) + 1)
            i1 = min(ny, math.ceil((hi[1] - y0) / e) + 1)
            if j1 <= j0 or i1 <= i0:
                cache[key] = None
            else:
                gx, gy = np.meshgrid(x0 + e * np.arange(j0, j1), y0 + e * np.arange(i0, i1))
                cache[key] = ((i0, i1, j0, j1), _polygon_distance(v, gx, gy))
        result: tuple[tuple[int, int, int, int], NDArray[np.float64]] | None = cache[key]
        return result

    # --- precomputation ---------------------------------------------------------------------
    def _build_distance_grid(self) -> None:
        e = self.settings.distance_cell_m
        x0, y0, x1, y1 = self.world.bounds
        nx, ny = math.ceil((x1 - x0) / e) + 1, math.ceil((y1 - y0) / e) + 1
        xs, ys = x0 + e * np.arange(nx), y0 + e * np.arange(ny)
        occ = np.zeros((ny, nx), dtype=bool)
        if self.world.obstacles:
            # Grown by half a cell diagonal: every cell that meets an obstacle is occupied.
            grown = self.world.union(e * math.sqrt(0.5), quad_segs=8, outer=True)
            shapely.prepare(grown)
            # Only the grid points within a part's bounding box can be in it.
            near = np.zeros((ny, nx), dtype=bool)
            for bx0, by0, bx1, by1 in shapely.bounds(shapely.get_parts(grown)):
                i0, i1 = np.searchsorted(ys, by0, "left"), np.searchsorted(ys, by1, "right")
                j0, j1 = np.searchsorted(xs, bx0, "left"), np.searchsorted(xs, bx1, "right")
                near[i0:i1, j0:j1] = True
            gx, gy = np.meshgrid(xs, ys)
            occ[near] = shapely.contains_xy(grown, gx[near], gy[near])
        if occ.any():
            dist = ndimage.distance_transform_edt(~occ) * e
        else:
            dist = np.full((ny, nx), math.inf)
        self._dist = np.asarray(dist, dtype=float)
        self._dist_err = e * math.sqrt(2.0)
        # (the lower bounds are the grid minus _dist_err, subtracted where they are read: one
        # full grid fewer per route world)
        self._dist_flat = self._dist.ravel()
        # Upper bound: a point is within half a cell diagonal of its cell centre, that centre is
        # the grid distance from an occupied centre, and an occupied centre lies in an obstacle
        # grown by the outer 8-segment buffer of half a cell diagonal (of a circle of radius r:
        # (r + grow) / cos(pi / 32) from its centre).
        grow = e * math.sqrt(0.5)
        widen = 1.0 / math.cos(math.pi / 32.0)
        out = [grow * widen] + [(c.radius + grow) * widen - c.radius for c in self.world.circles]
        self._dist_up = grow + max(out) * (1.0 + 1e-9) + 1e-9

    def _build_footprint_bounds(self, spacing_m: float = 0.1) -> None:
        """Perimeter samples of the footprint and one point of each obstacle (fast decisions).

        A footprint is surely hit when a perimeter sample's upper bound of the obstacle distance
        is below the clearance, and surely free when every sample's lower bound exceeds the
        clearance plus half the sample spacing and no obstacle lies wholly inside (its anchor
        point, a vertex or the centre, is not in the rectangle).
        """
        fp = self.footprint
        rear, front, hw = fp.rear_m, fp.front_m, fp.half_width_m
        corners = [(-rear, -hw), (front, -hw), (front, hw), (-rear, hw)]
        us, vs, gap = [], [], 0.0
        for (u0, v0), (u1, v1) in zip(corners, corners[1:] + corners[:1], strict=True):
            side = math.hypot(u1 - u0, v1 - v0)
            n = max(1, math.ceil(side / spacing_m))
            f = np.arange(n) / n
            us.append(u0 + f * (u1 - u0))
            vs.append(v0 + f * (v1 - v0))
            gap = max(gap, side / n)
        self._perim_u = np.concatenate(us)
        self._perim_v = np.concatenate(vs)
        self._perim_half_gap = 0.5 * gap
        # Only an obstacle no wider (in x or y) than the rectangle's diagonal can lie inside.
        diag = math.hypot(front + rear, 2.0 * hw)
        anchors = []
        for o in self.world.polygons:
            xs, ys = [v[0] for v in o.vertices], [v[1] for v in o.vertices]
            if max(max(xs) - min(xs), max(ys) - min(ys)) <= diag + 1e-9:
                anchors.append(o.vertices[0])
        anchors += [c.center for c in self.world.circles if 2.0 * c.radius <= diag + 1e-9]
        self._anchors = np.array(anchors, dtype=float).reshape(-1, 2)
        self._bounds = np.array(self.world.bounds, dtype=float)

    def obstacle_distance(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Lower bounds (n,) on the distance (m) from points to the obstacles and the floor edge."""
        x0, y0, x1, y1 = self.world.bounds
        d = self._dist_flat[self._cells(x, y)] - self._dist_err
        edge = np.minimum(np.minimum(x - x0, x1 - x), np.minimum(y - y0, y1 - y))
        return np.asarray(np.minimum(d, edge), dtype=float)

    def _cells(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.intp]:
        """Flat indices (same shape as x, y) of the distance grid cells nearest the points."""
        e = self.settings.distance_cell_m
        x0, y0 = self.world.bounds[0], self.world.bounds[1]
        ny, nx = self._dist.shape
        ix = np.rint((x - x0) / e).astype(np.intp)
        iy = np.rint((y - y0) / e).astype(np.intp)
        np.minimum(np.maximum(ix, 0, out=ix), nx - 1, out=ix)
        np.minimum(np.maximum(iy, 0, out=iy), ny - 1, out=iy)
        iy *= nx
        iy += ix
        return iy

    def collides(
        self,
        poses: NDArray[np.float64],
        curvature: NDArray[np.float64],
        clearance_m: float | NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        """Which path poses (n, 3: x, y, θ) with curvatures (n,) put the footprint too close.

        ``clearance_m`` is one gap (m) or one per pose (n,). The answer is exact (that of
        :func:`planner.geometry.collision.pose_collisions`): the distance grid decides the poses it
        can
        (the disc cover for the surely free ones, then the footprint perimeter's bounds both
        ways), the rest go to the exact test.
        """
        psi = poses[:, 2] - np.arctan(self._lb * curvature)
        return self._collides_at(poses, psi, clearance_m)

    def any_collides(
        self,
        poses: NDArray[np.float64],
        curvature: NDArray[np.float64],
        clearance_m: float | NDArray[np.float64],
    ) -> bool:
        """Whether any pose of :meth:`collides` hits: the same answer, but the tests stop at
        the first sure hit (a rejected shortcut typically has dozens of poses near a wall)."""
        psi = poses[:, 2] - np.arctan(self._lb * curvature)
        one = np.zeros(poses.shape[0], dtype=np.intp)
        return bool(self._collides_at(poses, psi, clearance_m, one, 1)[0])

    def body_collisions(
        self, poses: NDArray[np.float64], psi: NDArray[np.float64], clearance_m: float
    ) -> NDArray[np.bool_]:
        """Exact footprint test of poses (n, 3: CG x, y, anything) at body headings ``psi``
        (n,) (a :data:`planner.geometry.collision.PoseTest` of this planner's world)."""
        return self._collides_at(poses, psi, clearance_m)

    def body_distance(self, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """Lower bounds (n,) of the distance (m) from the footprint at poses (n, 3: CG x, y,
        body heading) to the obstacles and the floor edge (negative: it overlaps one): the
        nearest of the discs that cover the body."""
        c, sn = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        dx = poses[:, 0:1] + self._disc_offsets[None, :] * c[:, None]
        dy = poses[:, 1:2] + self._disc_offsets[None, :] * sn[:, None]
        d = self.obstacle_distance(dx.ravel(), dy.ravel()).reshape(dx.shape)
        return np.asarray(d.min(axis=1) - self._disc_radius, dtype=float)

    def _collides_at(
        self,
        poses: NDArray[np.float64],
        psi: NDArray[np.float64],
        clearance_m: float | NDArray[np.float64],
        group: NDArray[np.intp] | None = None,
        n_groups: int = 0,
    ) -> NDArray[np.bool_]:
        """:meth:`collides` for poses (n, 3) with their body headings ``psi`` (n,) given (rad).

        With ``group`` (n,) (group numbers 0 .. ``n_groups`` - 1 of the poses), whether any
        pose of each group hits (``n_groups``,): the poses of a group already hit are skipped.
        """
        n = poses.shape[0]
        clear = np.asarray(clearance_m, dtype=float).reshape(-1)
        ny, nx = self._dist.shape
        fp = self.footprint
        # (contiguous float64 and intp arrays: one compiled signature serves every call)
        hit, rest = classify_poses(
            np.ascontiguousarray(poses, dtype=float),
            np.ascontiguousarray(psi, dtype=float),
            clear,
            _NO_GROUPS if group is None else np.ascontiguousarray(group, dtype=np.intp),
            n if group is None else n_groups,
            self._bounds,
            self._dist_flat,
            nx,
            ny,
            self.settings.distance_cell_m,
            self._dist_err,
            self._dist_up,
            self._disc_offsets,
            self._disc_radius,
            self._perim_u,
            self._perim_v,
            self._perim_half_gap,
            self._anchors,
            fp.front_m,
            fp.rear_m,
            fp.half_width_m,
        )
        if rest.size == 0:
            return hit
        if group is None:
            group = np.arange(n)
        rest_clear = np.broadcast_to(clear, (n,))[rest]
        for value in np.unique(rest_clear):
            sel = rest[rest_clear == value]
            p = poses[sel]
            exact = pose_collisions(
                self.world, self.vehicle, p[:, 0], p[:, 1], psi[sel], float(value)
            )
            hit[group[sel[exact]]] = True
        return hit

    def search_clearance(
        self, poses: NDArray[np.float64], ends: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Search clearance per pose (n,): the world's within ``relax_radius_m`` of an end."""
        s = self.settings
        gap = np.hypot(poses[:, 0:1] - ends[None, :, 0], poses[:, 1:2] - ends[None, :, 1])
        near = (gap < s.relax_radius_m).any(axis=1)
        c = self.world.clearance_m
        return np.where(near, c, c + s.extra_clearance_m)

    # --- search -------------------------------------------------------------------------------


def _polygon_distance(
    vertices: NDArray[np.float64], x: NDArray[np.float64], y: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Euclidean distance (m) from points (x, y, any shape) to a simple polygon (0 inside)."""
    best = np.full(x.shape, np.inf)
    inside = np.zeros(x.shape, dtype=bool)
    for (ax, ay), (bx, by) in zip(vertices, np.roll(vertices, -1, axis=0), strict=True):
        dx, dy = bx - ax, by - ay
        length2 = dx * dx + dy * dy
        t = np.clip(((x - ax) * dx + (y - ay) * dy) / length2, 0.0, 1.0)
        np.minimum(best, np.hypot(x - (ax + t * dx), y - (ay + t * dy)), out=best)
        # even-odd rule: edges crossing the horizontal ray to the right of the point
        crosses = (ay > y) != (by > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            at = ax + (y - ay) * dx / dy
        inside ^= crosses & (x < at)
    best[inside] = 0.0
    return best


def _keep_spare(spare: list[NDArray[np.float64]], grid: NDArray[np.float64]) -> None:
    """A collected derived planner's grid, kept for the next one (every value is rewritten)."""
    if len(spare) < _MAX_SPARE:
        spare.append(grid)
