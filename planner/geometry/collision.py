"""Exact collision checks of the vehicle footprint against the floor edge and the obstacles.

The footprint is the rectangle ``length_m`` × ``width_m`` whose rear end lies ``cg_to_rear_end_m``
behind the centre of gravity, turned by the body heading ψ (= θ − β, from
:func:`planner.vehicle.dynamics.evaluate_dynamics`). A pose is *free* when the gap between the
footprint and
every obstacle, and between the footprint and the floor edge, is at least the clearance; a footprint
that just touches an obstacle is free at zero clearance.

The tests are exact: circles analytically (distance from the centre to the rectangle), polygons with
shapely's exact distance on the polygons themselves, the floor edge from the rectangle's corners. A
bounding-circle prefilter (an STRtree query by distance) limits the exact polygon tests to samples
near an obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import Polygon

from planner.geometry.world import World
from planner.vehicle.parameters import Vehicle

if TYPE_CHECKING:
    from planner.timing.trajectory import Trajectory

FLOOR = "floor edge"


@dataclass(frozen=True)
class Footprint:
    """The body rectangle in the vehicle frame (x forward from the CG, y to the left), in m."""

    front_m: float
    rear_m: float
    half_width_m: float

    @classmethod
    def of(cls, vehicle: Vehicle) -> Footprint:
        return cls(
            front_m=vehicle.length_m - vehicle.cg_to_rear_end_m,
            rear_m=vehicle.cg_to_rear_end_m,
            half_width_m=vehicle.width_m / 2.0,
        )

    @property
    def center_offset_m(self) -> float:
        """Distance of the rectangle's centre ahead of the CG (m)."""
        return (self.front_m - self.rear_m) / 2.0

    @property
    def half_length_m(self) -> float:
        return (self.front_m + self.rear_m) / 2.0

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the circle around the rectangle's centre that holds the rectangle (m)."""
        return math.hypot(self.half_length_m, self.half_width_m)

    def centers(
        self, x: NDArray[np.float64], y: NDArray[np.float64], psi: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Rectangle centres (n, 2) for CG positions x, y (n,) and body headings psi (n,)."""
        off = self.center_offset_m
        return np.column_stack((x + off * np.cos(psi), y + off * np.sin(psi)))

    def corners(self, x: ArrayLike, y: ArrayLike, psi: ArrayLike) -> NDArray[np.float64]:
        """Corners (n, 4, 2), counter-clockwise from rear right, for CG poses (n,) each."""
        xa, ya, pa = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, psi))
        local = np.array(
            [
                [-self.rear_m, -self.half_width_m],
                [self.front_m, -self.half_width_m],
                [self.front_m, self.half_width_m],
                [-self.rear_m, self.half_width_m],
            ]
        )
        c, s = np.cos(pa)[:, None], np.sin(pa)[:, None]
        gx = xa[:, None] + c * local[:, 0] - s * local[:, 1]
        gy = ya[:, None] + s * local[:, 0] + c * local[:, 1]
        return np.stack((gx, gy), axis=-1)

    def polygon(self, x: float, y: float, psi: float) -> Polygon:
        """The footprint at one pose as a shapely polygon."""
        return Polygon(self.corners(x, y, psi)[0])


@dataclass(frozen=True)
class CollisionReport:
    """Result of a dense collision check along a trajectory.

    Attributes
    ----------
    collides : bool
        True if any sample is not free.
    first_index : int | None
        Index of the first colliding sample in ``times`` (None if free).
    first_time : float | None
        Its time (s).
    first_obstacle : str | None
        Name of an obstacle hit at the first colliding sample (or ``"floor edge"``).
    times : ndarray, shape (n,)
        Sample times (s).
    poses : ndarray, shape (n, 3)
        Sampled CG x, y (m) and body heading ψ (rad).
    """

    collides: bool
    first_index: int | None
    first_time: float | None
    first_obstacle: str | None
    times: NDArray[np.float64]
    poses: NDArray[np.float64]

    @property
    def n_samples(self) -> int:
        return int(self.times.size)


def pose_collisions(
    world: World,
    vehicle: Vehicle,
    x: ArrayLike,
    y: ArrayLike,
    psi: ArrayLike,
    clearance_m: float | None = None,
) -> NDArray[np.bool_]:
    """Which poses are not free (n,) for CG positions ``x``, ``y`` (m) and body headings ``psi``."""
    hits = _hits(world, Footprint.of(vehicle), x, y, psi, clearance_m, names=False)
    return hits[0]


def pose_obstacles(
    world: World,
    vehicle: Vehicle,
    pose: tuple[float, float, float],
    clearance_m: float | None = None,
) -> list[str]:
    """Names of the obstacles (and ``"floor edge"``) closer to the footprint at ``pose``."""
    _, names = _hits(
        world, Footprint.of(vehicle), [pose[0]], [pose[1]], [pose[2]], clearance_m, True
    )
    return names[0]


def first_collision(
    world: World,
    vehicle: Vehicle,
    x: ArrayLike,
    y: ArrayLike,
    psi: ArrayLike,
    clearance_m: float | None = None,
    chunk: int = 2048,
) -> int | None:
    """Index of the first pose that is not free (None if all are), checked in chunks in order."""
    xa, ya, pa = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, psi))
    fp = Footprint.of(vehicle)
    for start in range(0, xa.size, chunk):
        sl = slice(start, start + chunk)
        hit = _hits(world, fp, xa[sl], ya[sl], pa[sl], clearance_m, names=False)[0]
        if hit.any():
            return start + int(np.argmax(hit))
    return None


def trajectory_poses(
    traj: Trajectory, vehicle: Vehicle, spacing_m: float = 0.01
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Dense sample times (n,) and poses (n, 3: x, y, ψ) along ``traj`` (feasibility's sampling)."""
    from planner.vehicle.dynamics import evaluate_dynamics

    times = traj.dense_times(spacing_m)
    dyn = evaluate_dynamics(traj, vehicle, times)
    psi = np.where(np.isfinite(dyn.psi), dyn.psi, dyn.theta)
    return times, np.column_stack((dyn.x, dyn.y, psi))


#: An exact footprint test: (poses (n, 3), body headings (n,), clearance (m)) → hits (n,).
PoseTest = Callable[[NDArray[np.float64], NDArray[np.float64], float], NDArray[np.bool_]]


def check_trajectory(
    world: World,
    vehicle: Vehicle,
    traj: Trajectory,
    *,
    spacing_m: float = 0.01,
    clearance_m: float | None = None,
    pose_test: PoseTest | None = None,
) -> CollisionReport:
    """Dense collision check: the footprint every ``spacing_m`` of travel and at interval ends.

    ``pose_test`` (poses (n, 3), ψ (n,), clearance) → hits (n,) is an exact test of ``world``
    that is faster than the polygon one (the lattice planner's distance grid decides most poses
    at once); the obstacle named at the first hit is still found here.
    """
    times, poses = trajectory_poses(traj, vehicle, spacing_m)
    if pose_test is None:
        idx = first_collision(world, vehicle, poses[:, 0], poses[:, 1], poses[:, 2], clearance_m)
    else:
        gap = world.clearance_m if clearance_m is None else float(clearance_m)
        hits = pose_test(poses, poses[:, 2], gap)
        idx = int(np.argmax(hits)) if hits.any() else None
    if idx is None:
        return CollisionReport(False, None, None, None, times, poses)
    names = pose_obstacles(
        world, vehicle, (poses[idx, 0], poses[idx, 1], poses[idx, 2]), clearance_m
    )
    return CollisionReport(True, idx, float(times[idx]), names[0] if names else None, times, poses)


def _hits(
    world: World,
    fp: Footprint,
    x: ArrayLike,
    y: ArrayLike,
    psi: ArrayLike,
    clearance_m: float | None,
    names: bool,
) -> tuple[NDArray[np.bool_], list[list[str]]]:
    """Per-pose collision flags, and optionally the names hit per pose."""
    c = world.clearance_m if clearance_m is None else float(clearance_m)
    xa, ya, pa = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, psi))
    n = xa.size
    hit = np.zeros(n, dtype=bool)
    hit_names: list[list[str]] = [[] for _ in range(n)] if names else []
    if n == 0:
        return hit, hit_names
    corners = fp.corners(xa, ya, pa)

    # Floor edge: the rectangle is convex, so its gap to the edge is set by its corners.
    x0, y0, x1, y1 = world.bounds
    gx = np.minimum(corners[..., 0] - x0, x1 - corners[..., 0]).min(axis=1)
    gy = np.minimum(corners[..., 1] - y0, y1 - corners[..., 1]).min(axis=1)
    off_floor = np.minimum(gx, gy) < c
    hit |= off_floor
    if names:
        for i in np.flatnonzero(off_floor):
            hit_names[i].append(FLOOR)

    centers = fp.centers(xa, ya, pa)
    # Circles, exactly: distance from each centre to the rectangle in the body frame.
    circ = world.circle_array
    if circ.shape[0]:
        dx = circ[None, :, 0] - centers[:, 0:1]
        dy = circ[None, :, 1] - centers[:, 1:2]
        cs, sn = np.cos(pa)[:, None], np.sin(pa)[:, None]
        u = np.abs(dx * cs + dy * sn) - fp.half_length_m
        v = np.abs(-dx * sn + dy * cs) - fp.half_width_m
        gap = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0)) - circ[None, :, 2]
        circle_hit = gap < c
        hit |= circle_hit.any(axis=1)
        if names:
            for i, j in zip(*np.nonzero(circle_hit), strict=True):
                hit_names[i].append(world.circles[j].name)

    # Polygons: bounding-circle prefilter through the STRtree, then exact distances.
    if world.polygons:
        pts = shapely.points(centers)
        cand = world.polygon_tree.query(pts, predicate="dwithin", distance=fp.bounding_radius_m + c)
        if cand.shape[1]:
            samples, polys = cand[0], cand[1]
            rects = shapely.polygons(corners[samples])
            geoms = world.polygon_geometries[polys]
            if c > 0.0:
                poly_hit = shapely.distance(rects, geoms) < c
            else:
                # Touching is free at zero clearance: only interiors that overlap collide.
                poly_hit = shapely.relate_pattern(rects, geoms, "T********")
            hit[samples[poly_hit]] = True
            if names:
                for i, j in zip(samples[poly_hit], polys[poly_hit], strict=True):
                    hit_names[i].append(world.polygons[j].name)
    return hit, hit_names
