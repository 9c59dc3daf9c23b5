"""Space-time reservations: vehicle footprints placed in time, and conflicts between them.

A :class:`Motion` is a trajectory sampled densely in its own time (0 = departure): CG positions and
body headings ψ at samples close enough that no point of the footprint moves more than
``spacing_m`` (a few cm) between two of them. Placed at a start time it is a :class:`Placed`
reservation; an AGV holding a pose over a time window (possibly open-ended) is a
:class:`Standing` one.

Footprints are the vehicle rectangle of :class:`planner.geometry.collision.Footprint` grown by half
the clearance on every side, so two footprints that do not intersect keep at least
``clearance_m`` between the bodies (the corners are square: slightly conservative);
:func:`footprints_intersect` is the exact test of two of them. The conflict tests between placed
motions and standing footprints are in :mod:`fleet.traffic.conflicts`.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray

from fleet.traffic.rects import Rect, rectangles_meet
from planner.errors import PlannerError
from planner.geometry.collision import Footprint, trajectory_poses

if TYPE_CHECKING:
    from planner.timing.trajectory import Trajectory
    from planner.vehicle.parameters import Vehicle

Pose = tuple[float, float, float]
_EMPTY = np.zeros(0)
#: A heading change per sample above this (rad) is a jump, not motion (see Motion).
_JUMP_RAD = 0.05
#: Sample steps faster than this many times the 90th percentile of the motion's step speeds are
#: sampled one by one by the exact test instead of setting its spacing (see Motion.fast_times).
_FAST_FACTOR = 1.5


def grown_footprint(vehicle: Vehicle, clearance_m: float) -> Footprint:
    """The vehicle's rectangle grown by ``clearance_m / 2`` on every side (m).

    Raises
    ------
    PlannerError
        A negative or non-finite clearance.
    """
    if not (math.isfinite(clearance_m) and clearance_m >= 0.0):
        raise PlannerError(f"traffic clearance_m must be a non-negative number, got {clearance_m}")
    fp = Footprint.of(vehicle)
    g = 0.5 * clearance_m
    return Footprint(front_m=fp.front_m + g, rear_m=fp.rear_m + g, half_width_m=fp.half_width_m + g)


def _boxes(corners: NDArray[np.float64]) -> NDArray[np.float64]:
    """Axis-aligned boxes (n, 4: x0, y0, x1, y1) of corner sets (n, k, 2)."""
    return np.column_stack(
        (
            corners[..., 0].min(axis=1),
            corners[..., 1].min(axis=1),
            corners[..., 0].max(axis=1),
            corners[..., 1].max(axis=1),
        )
    )


def _range_boxes(
    boxes: NDArray[np.float64], lo: NDArray[np.intp], hi: NDArray[np.intp]
) -> NDArray[np.float64]:
    """Boxes (k, 4) holding ``boxes[lo[c] : hi[c] + 1]`` for each range c (lo[c] <= hi[c])."""
    padded = np.vstack((boxes, boxes[-1:]))
    idx = np.column_stack((lo, hi + 1)).ravel()
    return np.column_stack(
        (
            np.minimum.reduceat(padded[:, 0], idx)[::2],
            np.minimum.reduceat(padded[:, 1], idx)[::2],
            np.maximum.reduceat(padded[:, 2], idx)[::2],
            np.maximum.reduceat(padded[:, 3], idx)[::2],
        )
    )


def box_overlap(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Pairwise overlap (na, nb) of boxes a (na, 4) and b (nb, 4)."""
    return (
        (a[:, None, 0] <= b[None, :, 2])
        & (b[None, :, 0] <= a[:, None, 2])
        & (a[:, None, 1] <= b[None, :, 3])
        & (b[None, :, 1] <= a[:, None, 3])
    )


@dataclass(frozen=True, eq=False)
class Motion:
    """A footprint moving through sampled poses in its own time, departure at t = 0.

    Parameters
    ----------
    footprint : Footprint
        Body rectangle, already grown by the clearance (see :func:`grown_footprint`).
    t : ndarray, shape (n,)
        Increasing sample times (s), ``t[0] == 0``; n ≥ 2.
    x, y, psi : ndarray, shape (n,)
        CG position (m) and body heading (rad) at the samples; a heading flip by π (the
        velocity reversing) is taken as driving backwards.
    chunk_s : float
        Length (s) of the time chunks whose swept boxes prefilter the conflict tests.

    Attributes
    ----------
    duration : float
        ``t[-1]`` (s).
    max_step_m : float
        Largest displacement of any footprint point between consecutive samples (m), heading
        jumps excepted.
    max_rate_mps : float
        Largest speed of any footprint point (m/s), from the samples, heading jumps excepted.
    interior_rate_mps : float
        The same over the steps that are not fast: at the knots of the spline the sideslip
        angle, and so ψ, steps by a few degrees within milliseconds, and the footprint's
        speed there is several times its speed anywhere else. The exact test spaces its
        samples by this speed and samples the fast steps themselves (:meth:`fast_times`).
    chunk_t : ndarray, shape (k, 2)
        Start and end (s) of each chunk.
    chunk_boxes : ndarray, shape (k, 4)
        Box of the footprint over each chunk (the poses between samples included).
    """

    footprint: Footprint
    t: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    psi: NDArray[np.float64]
    chunk_s: float = 0.5
    duration: float = field(init=False)
    max_step_m: float = field(init=False)
    max_rate_mps: float = field(init=False)
    interior_rate_mps: float = field(init=False)
    centers: NDArray[np.float64] = field(init=False, repr=False)
    chunk_t: NDArray[np.float64] = field(init=False, repr=False)
    chunk_idx: NDArray[np.intp] = field(init=False, repr=False)
    chunk_boxes: NDArray[np.float64] = field(init=False, repr=False)
    box: NDArray[np.float64] = field(init=False, repr=False)
    _fast: tuple[NDArray[np.intp], NDArray[np.float64]] = field(init=False, repr=False)
    _cache: dict[Any, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        t, x, y = (np.asarray(a, dtype=float).ravel() for a in (self.t, self.x, self.y))
        # Period π: where the velocity reverses (a spline that overshoots and backs up) the
        # model's heading flips by π, but the body keeps its heading and drives backwards.
        psi = np.unwrap(np.asarray(self.psi, dtype=float).ravel(), period=math.pi)
        if not (t.size == x.size == y.size == psi.size) or t.size < 2:
            raise PlannerError("motion: t, x, y, psi need the same length, at least 2")
        if t[0] != 0.0 or not np.all(np.diff(t) > 0.0):
            raise PlannerError("motion: sample times must increase from 0")
        if not (np.isfinite(x).all() and np.isfinite(y).all() and np.isfinite(psi).all()):
            raise PlannerError("motion: poses must be finite")
        if not (math.isfinite(self.chunk_s) and self.chunk_s > 0.0):
            raise PlannerError(f"motion: chunk_s must be positive, got {self.chunk_s}")
        fp = self.footprint
        reach = math.hypot(max(fp.front_m, fp.rear_m), fp.half_width_m)
        step = np.hypot(np.diff(x), np.diff(y)) + np.abs(np.diff(psi)) * reach
        corners = fp.corners(x, y, psi)
        n_chunks = max(1, math.ceil(t[-1] / self.chunk_s))
        edges = np.minimum(np.arange(n_chunks + 1) * self.chunk_s, t[-1])
        idx = np.searchsorted(t, edges, side="left")
        idx[-1] = t.size - 1
        # Chunk c holds samples idx[c] - 1 .. idx[c + 1]: neighbours cover the gaps between samples.
        lo_i = np.maximum(idx[:-1] - 1, 0)
        hi_i = np.maximum(idx[1:], lo_i + 1)
        sample_boxes = _boxes(corners)
        # A heading jump (the model's sideslip switches on at the creep speed) is interpolated
        # linearly; the chunk boxes hold both ends of every step, so they need only the small bulge
        # of a rotating corner (chord vs arc) plus half a smooth step.
        dpsi = np.abs(np.diff(psi))
        smooth = dpsi < _JUMP_RAD
        grow = float(np.max(reach * (1.0 - np.cos(0.5 * dpsi)))) + 0.5 * float(
            step[smooth].max(initial=0.0)
        )
        rate = step[smooth] / np.diff(t)[smooth]
        speed = step / np.diff(t)
        fast = ~smooth | (speed > _FAST_FACTOR * float(np.percentile(speed, 90.0)))
        boxes = _range_boxes(sample_boxes, lo_i, hi_i) + np.array([-grow, -grow, grow, grow])
        for name, value in (("t", t), ("x", x), ("y", y), ("psi", psi)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "duration", float(t[-1]))
        object.__setattr__(self, "max_step_m", float(step[smooth].max(initial=0.0)))
        object.__setattr__(self, "max_rate_mps", float(rate.max(initial=1e-9)))
        object.__setattr__(self, "interior_rate_mps", float(speed[~fast].max(initial=1e-9)))
        object.__setattr__(self, "_fast", (np.flatnonzero(fast), step[fast]))
        object.__setattr__(self, "centers", fp.centers(x, y, psi))
        object.__setattr__(self, "chunk_t", np.column_stack((t[lo_i], t[hi_i])))
        object.__setattr__(self, "chunk_idx", np.column_stack((lo_i, hi_i)))
        object.__setattr__(self, "chunk_boxes", boxes)
        object.__setattr__(
            self,
            "box",
            np.array([boxes[:, 0].min(), boxes[:, 1].min(), boxes[:, 2].max(), boxes[:, 3].max()]),
        )

    @classmethod
    def from_trajectory(
        cls,
        traj: Trajectory,
        vehicle: Vehicle,
        clearance_m: float,
        *,
        spacing_m: float = 0.02,
        chunk_s: float = 0.5,
    ) -> Motion:
        """Sample ``traj`` for ``vehicle`` (body heading ψ from the single-track model).

        Samples are ``spacing_m`` (m) of CG travel apart (every interval end included), refined
        where the body's rotation moves a corner farther than that. The model's sideslip is zero
        below the creep speed, so ψ jumps by the sideslip angle where the speed crosses it (a few
        degrees); that step is interpolated linearly between its two samples.
        """
        times, poses = trajectory_poses(traj, vehicle, spacing_m)
        fp = grown_footprint(vehicle, clearance_m)
        reach = math.hypot(max(fp.front_m, fp.rear_m), fp.half_width_m)
        psi = np.unwrap(poses[:, 2], period=math.pi)
        step = np.hypot(*np.diff(poses[:, :2], axis=0).T) + np.abs(np.diff(psi)) * reach
        jump = np.abs(np.diff(psi)) >= _JUMP_RAD
        split = np.where(jump, 1, np.maximum(1, np.ceil(step / spacing_m).astype(int)))
        if np.any(split > 1):
            dt = np.diff(times)
            idx = np.repeat(np.arange(split.size), split)
            j = np.arange(idx.size) - np.repeat(np.cumsum(split) - split, split)
            times = np.append(times[idx] + dt[idx] * j / split[idx], times[-1])
            times, poses = _poses_at(traj, vehicle, times)
        return cls(fp, times, poses[:, 0], poses[:, 1], poses[:, 2], chunk_s)

    def coarse(self, coarse_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """Coarse samples: times (k,), the time span (k, 2) each stands for, and a growth (m).

        Samples are about ``coarse_m / 2`` of footprint motion apart (measured along the samples,
        heading jumps included); every time in a sample's span is within the returned growth
        (half the largest gap between consecutive samples) of motion of it. Cached per spacing.
        """
        key = ("coarse", coarse_m)
        hit = self._cache.get(key)
        if hit is None:
            fp = self.footprint
            reach = math.hypot(max(fp.front_m, fp.rear_m), fp.half_width_m)
            step = np.hypot(np.diff(self.x), np.diff(self.y)) + np.abs(np.diff(self.psi)) * reach
            dist = np.concatenate(([0.0], np.cumsum(step)))
            # Every sample where the travelled distance crosses a multiple of coarse_m / 2 ...
            marks = np.arange(0.0, dist[-1], 0.5 * coarse_m)
            idx = np.unique(np.concatenate(([0], np.searchsorted(dist, marks), [dist.size - 1])))
            idx = idx[idx < dist.size]
            times = self.t[idx]
            # ... stands for the times until halfway (in distance) to its neighbours.
            mid = np.interp(0.5 * (dist[idx][1:] + dist[idx][:-1]), dist, self.t)
            spans = np.column_stack(
                (np.concatenate(([0.0], mid)), np.concatenate((mid, [self.duration])))
            )
            gap = float(np.diff(dist[idx]).max(initial=0.0))
            hit = (times, spans, 0.5 * gap + 1e-9)
            self._cache[key] = hit
        return hit

    def fast_times(self, spacing_m: float) -> NDArray[np.float64]:
        """Own times (sorted) that cut every fast step into pieces of at most ``spacing_m`` of
        footprint motion, both ends of each step included. Cached per spacing.

        Between two of these times inside a fast step, or between two times ``spacing_m /
        interior_rate_mps`` apart that hold no end of a fast step, no footprint point moves more
        than ``spacing_m`` (the poses are linear between samples).
        """
        key = ("fast", spacing_m)
        hit = self._cache.get(key)
        if hit is None:
            idx, step = self._fast
            pieces = np.maximum(1, np.ceil(step / spacing_m).astype(np.intp))
            row = np.repeat(np.arange(idx.size), pieces + 1)
            j = np.arange(row.size) - np.repeat(np.cumsum(pieces + 1) - (pieces + 1), pieces + 1)
            t0, t1 = self.t[idx], self.t[idx + 1]
            hit = np.unique(t0[row] + (t1 - t0)[row] * (j / pieces[row]))
            hit.setflags(write=False)
            self._cache[key] = hit
        return hit

    @cached_property
    def goal(self) -> Standing:
        """The footprint held at the end pose (its window is not used)."""
        return Standing(self.footprint, self.end_pose, 0.0)

    @property
    def start_pose(self) -> Pose:
        return (float(self.x[0]), float(self.y[0]), float(self.psi[0]))

    @property
    def end_pose(self) -> Pose:
        return (float(self.x[-1]), float(self.y[-1]), float(self.psi[-1]))

    def poses_at(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Poses (n, 3: x, y, ψ) at own times ``t`` (n,), linear between samples, held outside."""
        return np.column_stack(
            (
                np.interp(t, self.t, self.x),
                np.interp(t, self.t, self.y),
                np.interp(t, self.t, self.psi),
            )
        )


def _poses_at(
    traj: Trajectory, vehicle: Vehicle, times: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    from planner.vehicle.dynamics import evaluate_dynamics

    dyn = evaluate_dynamics(traj, vehicle, times)
    psi = np.where(np.isfinite(dyn.psi), dyn.psi, dyn.theta)
    return times, np.column_stack((dyn.x, dyn.y, psi))


@dataclass(frozen=True, eq=False, init=False)
class Placed:
    """A motion placed in time: it departs at ``start_s`` (s) and ends at ``end_s``."""

    motion: Motion
    start_s: float
    owner: str = ""
    end_s: float = field(init=False)

    def __init__(self, motion: Motion, start_s: float, owner: str = "") -> None:
        # One update of the instance's dict, not the frozen dataclass's setattr per field: a run
        # places one per leg and per cycle of waits.
        end_s = start_s + motion.duration
        self.__dict__.update(motion=motion, start_s=start_s, owner=owner, end_s=end_s)


@dataclass(frozen=True, eq=False)
class Standing:
    """A footprint holding ``pose`` (x, y, ψ) from ``start_s`` to ``end_s`` (s; inf: open-ended)."""

    footprint: Footprint
    pose: Pose
    start_s: float
    end_s: float = math.inf
    owner: str = ""
    box: NDArray[np.float64] = field(init=False, repr=False)
    center: NDArray[np.float64] = field(init=False, repr=False)
    #: The pose and footprint as the bytes of their six floats: the key of caches by pose and
    #: footprint (bytes keep their hash, a tuple of floats hashes them again at every lookup).
    key: bytes = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.end_s >= self.start_s:
            raise PlannerError(
                f"standing {self.owner!r}: end {self.end_s} before start {self.start_s}"
            )
        x, y, psi = (float(v) for v in self.pose)
        fp = self.footprint
        c, s = math.cos(psi), math.sin(psi)
        off = fp.center_offset_m
        cx, cy = x + off * c, y + off * s
        ex = fp.half_length_m * abs(c) + fp.half_width_m * abs(s)
        ey = fp.half_length_m * abs(s) + fp.half_width_m * abs(c)
        object.__setattr__(self, "pose", (x, y, psi))
        object.__setattr__(self, "box", np.array([cx - ex, cy - ey, cx + ex, cy + ey]))
        object.__setattr__(self, "center", np.array([cx, cy]))
        key = struct.pack("<6d", x, y, psi, fp.front_m, fp.rear_m, fp.half_width_m)
        object.__setattr__(self, "key", key)

    def until(self, end_s: float) -> Standing:
        """The same footprint held only until ``end_s`` (s, not before the start)."""
        return self.held(self.start_s, max(end_s, self.start_s), self.owner)

    def held(self, start_s: float, end_s: float = math.inf, owner: str = "") -> Standing:
        """The same footprint and pose held by ``owner`` from ``start_s`` to ``end_s`` (s)."""
        if not end_s >= start_s:
            raise PlannerError(f"standing {owner!r}: end {end_s} before start {start_s}")
        out = object.__new__(Standing)
        # The pose's box, centre and polygon stay as they are (a copy without __init__).
        out.__dict__.update(self.__dict__, start_s=start_s, end_s=end_s, owner=owner)
        return out

    @cached_property
    def corners(self) -> NDArray[np.float64]:
        """Corners (4, 2) of the held footprint."""
        x, y, psi = self.pose
        return self.footprint.corners([x], [y], [psi])[0]

    @cached_property
    def rect(self) -> Rect:
        """The held footprint prepared for :func:`fleet.traffic.rects.rect_meets`."""
        return Rect.at(self.footprint, self.pose)

    @cached_property
    def polygon(self) -> shapely.Polygon:
        """The held footprint as a (prepared) shapely polygon."""
        poly = shapely.polygons(self.corners)
        shapely.prepare(poly)
        return poly


@dataclass(frozen=True, init=False)
class Conflict:
    """Two footprints meet: the candidate and ``owner`` at absolute time ``time_s`` (s)."""

    time_s: float
    owner: str
    kind: str  # "moving" (a committed trajectory) or "standing"

    def __init__(self, time_s: float, owner: str, kind: str) -> None:
        # As Placed: one dict update (the conflict tests make thousands a run).
        self.__dict__.update(time_s=time_s, owner=owner, kind=kind)


@dataclass(frozen=True)
class Departure:
    """Answer of :func:`earliest_conflict_free_departure`.

    Attributes
    ----------
    departure_s : float | None
        Earliest conflict-free departure (s), None if there is none in the searched window.
    earliest_s : float
        The earliest departure asked for (s).
    conflicts : tuple of Conflict
        The first conflict met with each other owner at a rejected departure, in order.
    n_checks : int
        Departures checked exactly.
    """

    departure_s: float | None
    earliest_s: float
    conflicts: tuple[Conflict, ...]
    n_checks: int

    @property
    def found(self) -> bool:
        return self.departure_s is not None

    @property
    def delay_s(self) -> float:
        """Wait before departure (s); inf when no departure was found."""
        return math.inf if self.departure_s is None else self.departure_s - self.earliest_s

    @property
    def blockers(self) -> tuple[str, ...]:
        """Owners the candidate had to wait for (or is still blocked by)."""
        return tuple(c.owner for c in self.conflicts)


def footprints_intersect(
    fa: Footprint, pa: NDArray[np.float64], fb: Footprint, pb: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Whether footprint ``fa`` at poses ``pa[i]`` meets ``fb`` at ``pb[i]`` (touching counts).

    Parameters
    ----------
    fa, fb : Footprint
        The two rectangles.
    pa, pb : ndarray, shape (n, 3) (or broadcastable)
        CG poses x, y (m), ψ (rad).

    Returns
    -------
    ndarray of bool, shape (n,)
        Exact, by the separating-axis theorem: two rectangles are disjoint iff their projections
        on one of the four edge directions are disjoint.
    """
    pa, pb = np.atleast_2d(pa), np.atleast_2d(pb)
    cxa, sya = np.cos(pa[:, 2]), np.sin(pa[:, 2])
    cxb, syb = np.cos(pb[:, 2]), np.sin(pb[:, 2])
    dx = (pb[:, 0] + fb.center_offset_m * cxb) - (pa[:, 0] + fa.center_offset_m * cxa)
    dy = (pb[:, 1] + fb.center_offset_m * syb) - (pa[:, 1] + fa.center_offset_m * sya)
    return rectangles_meet(fa, fb, dx, dy, cxa, sya, cxb, syb)
