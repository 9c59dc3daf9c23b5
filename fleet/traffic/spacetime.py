"""Space-time reservations: vehicle footprints placed in time, and conflicts between them.

A :class:`Motion` is a trajectory sampled densely in its own time (0 = departure): CG positions and
body headings ψ at samples close enough that no point of the footprint moves more than
``spacing_m`` (a few cm) between two of them. Placed at a start time it is a :class:`Placed`
reservation; an AGV holding a pose over a time window (possibly open-ended) is a
:class:`Standing` one.

Footprints are the vehicle rectangle of :class:`planner.geometry.collision.Footprint` grown by half
the
clearance on every side, so two footprints that do not intersect keep at least ``clearance_m``
between the bodies (the corners are square: slightly conservative).

Conflict detection goes from cheap to exact: time-window overlap; then boxes around the footprint
swept over short time chunks (each grown by the largest sample step, so they hold the footprint
between samples too); then, on time-aligned samples of the overlapping chunks, a bounding-circle
test of the rectangle centres; then an exact intersection test of the remaining rectangles
(separating axes in closed form, vectorised; touching counts as meeting, as in shapely).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.geometry.collision import Footprint, trajectory_poses

if TYPE_CHECKING:
    from collections.abc import Sequence

    from planner.timing.trajectory import Trajectory
    from planner.vehicle.parameters import Vehicle

Pose = tuple[float, float, float]
_EMPTY = np.zeros(0)
#: A heading change per sample above this (rad) is a jump, not motion (see Motion).
_JUMP_RAD = 0.05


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


def _box_overlap(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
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
    centers: NDArray[np.float64] = field(init=False, repr=False)
    chunk_t: NDArray[np.float64] = field(init=False, repr=False)
    chunk_idx: NDArray[np.intp] = field(init=False, repr=False)
    chunk_boxes: NDArray[np.float64] = field(init=False, repr=False)
    box: NDArray[np.float64] = field(init=False, repr=False)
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
        boxes = _range_boxes(sample_boxes, lo_i, hi_i) + np.array([-grow, -grow, grow, grow])
        for name, value in (("t", t), ("x", x), ("y", y), ("psi", psi)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "duration", float(t[-1]))
        object.__setattr__(self, "max_step_m", float(step[smooth].max(initial=0.0)))
        object.__setattr__(self, "max_rate_mps", float(rate.max(initial=1e-9)))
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


@dataclass(frozen=True, eq=False)
class Placed:
    """A motion placed in time: it departs at ``start_s`` (s) and ends at ``end_s``."""

    motion: Motion
    start_s: float
    owner: str = ""

    @property
    def end_s(self) -> float:
        return self.start_s + self.motion.duration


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

    def until(self, end_s: float) -> Standing:
        """The same footprint held only until ``end_s`` (s, not before the start)."""
        return Standing(
            self.footprint, self.pose, self.start_s, max(end_s, self.start_s), self.owner
        )

    @cached_property
    def corners(self) -> NDArray[np.float64]:
        """Corners (4, 2) of the held footprint."""
        x, y, psi = self.pose
        return self.footprint.corners([x], [y], [psi])[0]

    @cached_property
    def polygon(self) -> shapely.Polygon:
        """The held footprint as a (prepared) shapely polygon."""
        poly = shapely.polygons(self.corners)
        shapely.prepare(poly)
        return poly


@dataclass(frozen=True)
class Conflict:
    """Two footprints meet: the candidate and ``owner`` at absolute time ``time_s`` (s)."""

    time_s: float
    owner: str
    kind: str  # "moving" (a committed trajectory) or "standing"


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


# --- exact tests -----------------------------------------------------------------------------
def _windows_conflict(
    a: Motion, sa: float, b: Motion, sb: float, windows: NDArray[np.float64], spacing_m: float
) -> float | None:
    """First absolute time in ``windows`` (k, 2, sorted) at which the two footprints intersect."""
    rate = max(a.max_rate_mps, b.max_rate_mps, 1e-9)
    h = spacing_m / rate
    w0, w1 = windows[:, 0], windows[:, 1]
    counts = np.maximum(2, np.ceil((w1 - w0) / h).astype(np.intp) + 1)
    idx = np.repeat(np.arange(counts.size), counts)
    j = np.arange(idx.size) - np.repeat(np.cumsum(counts) - counts, counts)
    tt = w0[idx] + (w1 - w0)[idx] * (j / (counts[idx] - 1))
    fa, fb = a.footprint, b.footprint
    ta, tb = tt - sa, tt - sb
    xa, ya, qa = np.interp(ta, a.t, a.x), np.interp(ta, a.t, a.y), np.interp(ta, a.t, a.psi)
    xb, yb, qb = np.interp(tb, b.t, b.x), np.interp(tb, b.t, b.y), np.interp(tb, b.t, b.psi)
    dx = (xb + fb.center_offset_m * np.cos(qb)) - (xa + fa.center_offset_m * np.cos(qa))
    dy = (yb + fb.center_offset_m * np.sin(qb)) - (ya + fa.center_offset_m * np.sin(qa))
    radius = fa.bounding_radius_m + fb.bounding_radius_m
    near = np.flatnonzero(dx * dx + dy * dy <= radius * radius)
    if near.size == 0:
        return None
    pa = np.column_stack((xa[near], ya[near], qa[near]))
    pb = np.column_stack((xb[near], yb[near], qb[near]))
    hit = footprints_intersect(fa, pa, fb, pb)
    if not hit.any():
        return None
    return float(tt[near[int(np.argmax(hit))]])


def _standing_hits(m: Motion, s: Standing, chunks: NDArray[np.intp]) -> NDArray[np.float64]:
    """Own times (s) of the samples in ``chunks`` at which ``m`` intersects the standing one."""
    if chunks.size == 0:
        return _EMPTY
    sel = np.unique(np.concatenate([np.arange(a, b + 1) for a, b in m.chunk_idx[chunks]]))
    radius = m.footprint.bounding_radius_m + s.footprint.bounding_radius_m
    near = sel[np.sum((m.centers[sel] - s.center) ** 2, axis=1) <= radius * radius]
    if near.size == 0:
        return _EMPTY
    poses = np.column_stack((m.x[near], m.y[near], m.psi[near]))
    hit = footprints_intersect(m.footprint, poses, s.footprint, np.array([s.pose]))
    return m.t[near[hit]]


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
    c = np.abs(cxa * cxb + sya * syb)  # |cos Δψ|
    s = np.abs(cxa * syb - sya * cxb)  # |sin Δψ|
    la, wa, lb, wb = fa.half_length_m, fa.half_width_m, fb.half_length_m, fb.half_width_m
    sep = np.abs(dx * cxa + dy * sya) > la + lb * c + wb * s
    sep |= np.abs(dy * cxa - dx * sya) > wa + lb * s + wb * c
    sep |= np.abs(dx * cxb + dy * syb) > lb + la * c + wa * s
    sep |= np.abs(dy * cxb - dx * syb) > wb + la * s + wa * c
    out: NDArray[np.bool_] = ~sep
    return out


def _merge(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Union of open intervals (lo, hi) as sorted disjoint (k, 2)."""
    if lo.size == 0:
        return np.zeros((0, 2))
    order = np.argsort(lo)
    lo, hi = lo[order], hi[order]
    run_hi = np.maximum.accumulate(hi)
    start = np.ones(lo.size, dtype=bool)
    start[1:] = lo[1:] >= run_hi[:-1]
    out_lo = lo[start]
    out_hi = np.maximum.reduceat(hi, np.flatnonzero(start))
    return np.column_stack((out_lo, out_hi))


def _inside(d: NDArray[np.float64], merged: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which of ``d`` lie strictly inside one of the disjoint sorted open intervals."""
    if merged.shape[0] == 0:
        return np.zeros(d.shape, dtype=bool)
    k = np.searchsorted(merged[:, 0], d, side="left") - 1
    ok = k >= 0
    kk = np.maximum(k, 0)
    return ok & (d > merged[kk, 0]) & (d < merged[kk, 1])


def _deep_inside(
    d: NDArray[np.float64], merged: NDArray[np.float64], margin: float
) -> NDArray[np.bool_]:
    """Which of ``d`` lie inside one of the disjoint sorted intervals, farther than ``margin``
    from both of its ends."""
    if merged.shape[0] == 0:
        return np.zeros(d.shape, dtype=bool)
    k = np.maximum(np.searchsorted(merged[:, 0], d, side="left") - 1, 0)
    return (d > merged[k, 0] + margin) & (d < merged[k, 1] - margin)


@dataclass(frozen=True)
class _Pairs:
    """Chunk pairs of the candidate and one committed motion whose boxes overlap."""

    other: Placed
    cand_chunk: NDArray[np.float64]  # (p, 2) own chunk times of the candidate (end may be inf)
    other_t: NDArray[np.float64]  # (p, 2) absolute chunk times of the other
    goal: NDArray[np.bool_]  # (p,) the candidate's pair element is its held goal pose


def _pairs(cand: Motion, other: Placed, hold_goal: bool) -> _Pairs:
    key = ("pairs", id(other.motion), hold_goal)
    hit = cand._cache.get(key)
    if hit is None or hit[0] is not other.motion:
        boxes, times = cand.chunk_boxes, cand.chunk_t
        goal = np.zeros(boxes.shape[0], dtype=bool)
        if hold_goal:
            boxes = np.vstack((boxes, cand.goal.box))
            times = np.vstack((times, [[cand.duration, math.inf]]))
            goal = np.append(goal, True)
        ii, jj = np.nonzero(_box_overlap(boxes, other.motion.chunk_boxes))
        hit = (other.motion, times[ii], other.motion.chunk_t[jj], goal[ii])
        cand._cache[key] = hit
    return _Pairs(other, hit[1], hit[2] + other.start_s, hit[3])


def _moving_conflict(cand: Motion, dep: float, pairs: _Pairs, spacing_m: float) -> float | None:
    """Exact check of the candidate departing at ``dep`` against one committed motion."""
    c0 = pairs.cand_chunk[:, 0] + dep
    c1 = pairs.cand_chunk[:, 1] + dep
    w0 = np.maximum(c0, pairs.other_t[:, 0])
    w1 = np.minimum(c1, pairs.other_t[:, 1])
    live = w0 <= w1
    if not live.any():
        return None
    other = pairs.other
    first: float | None = None
    moving = live & ~pairs.goal
    if moving.any():
        windows = _merge(w0[moving], w1[moving])
        first = _windows_conflict(cand, dep, other.motion, other.start_s, windows, spacing_m)
    held = live & pairs.goal
    if held.any():
        # The candidate stands at its goal: the other's samples against that fixed rectangle.
        m = other.motion
        t0 = float(w0[held].min()) - other.start_s
        hits = _standing_tau(m, cand.goal)[0]
        hits = hits[hits >= t0] + other.start_s
        if hits.size:
            t_hit = float(hits.min())
            first = t_hit if first is None else min(first, t_hit)
    return first


def _standing_tau(m: Motion, s: Standing) -> tuple[NDArray[np.float64], bool]:
    """Own times of ``m``'s samples meeting ``s``'s footprint, and whether its end pose does.

    Independent of the time window of ``s``: cached per motion and standing pose.
    """
    key = ("standing", s.pose, s.footprint)
    hit = m._cache.get(key)
    if hit is None:
        chunks = np.flatnonzero(_box_overlap(m.chunk_boxes, s.box[None, :])[:, 0])
        tau = _standing_hits(m, s, chunks)
        end = footprints_intersect(
            m.footprint, np.array([m.end_pose]), s.footprint, np.array([s.pose])
        )
        hit = (tau, bool(end[0]))
        m._cache[key] = hit
    return hit


def _standing_bad(cand: Motion, s: Standing, hold_goal: bool) -> NDArray[np.float64]:
    """Departures (merged open intervals) at which the candidate meets the standing footprint."""
    tau, end_hit = _standing_tau(cand, s)
    margin = 2.0 * cand.max_step_m / max(cand.max_rate_mps, 1e-9)
    lo = s.start_s - tau - margin
    hi = s.end_s - tau + margin
    if hold_goal and end_hit:
        lo = np.append(lo, -math.inf)
        hi = np.append(hi, s.end_s - cand.duration)
    return _merge(lo, hi)


def _grown(fp: Footprint, g: float) -> Footprint:
    return Footprint(front_m=fp.front_m + g, rear_m=fp.rear_m + g, half_width_m=fp.half_width_m + g)


def _pair_bad(cand: Motion, other: Motion, hold_goal: bool, coarse_m: float) -> NDArray[np.float64]:
    """Departure offsets (merged open intervals, relative to the other's start) that may conflict.

    A superset of the departures d (candidate departing at ``d`` after the other) at which the two
    footprints meet: both motions are sampled every ``coarse_m`` of footprint motion
    (:meth:`Motion.coarse`), each footprint grown to cover its motion over a sample's span, so
    any true meeting at (τ, τ + d) shows as a meeting of grown samples (i, j) whose spans hold τ
    and τ + d.
    Only sample pairs of overlapping chunk boxes are tested. Cached per pair of motions: the
    other's start time only shifts the set.
    """
    key = ("bad", id(other), hold_goal, coarse_m)
    hit = cand._cache.get(key)
    if hit is not None and hit[0] is other:
        return hit[1]
    near = _box_overlap(cand.chunk_boxes, other.chunk_boxes)  # (ka, kb)
    lo_list: list[NDArray[np.float64]] = []
    hi_list: list[NDArray[np.float64]] = []
    if near.any():
        ta, sa, g_a = cand.coarse(coarse_m)
        tb, sb, g_b = other.coarse(coarse_m)
        ga, gb = _grown(cand.footprint, g_a), _grown(other.footprint, g_b)
        # A coarse sample stands for a span of time that may reach into the neighbouring chunks.
        grow = near.copy()
        grow[1:] |= near[:-1]
        grow[:-1] |= near[1:]
        near = grow.copy()
        near[:, 1:] |= grow[:, :-1]
        near[:, :-1] |= grow[:, 1:]
        ca = np.minimum((ta / cand.chunk_s).astype(np.intp), near.shape[0] - 1)
        cb = np.minimum((tb / other.chunk_s).astype(np.intp), near.shape[1] - 1)
        si, sj = np.nonzero(near[ca][:, cb])
        meet = footprints_intersect(ga, cand.poses_at(ta[si]), gb, other.poses_at(tb[sj]))
        si, sj = si[meet], sj[meet]
        # τ in the candidate's span i and t in the other's span j: d = t − τ.
        lo_list.append(sb[sj, 0] - sa[si, 1] - 1e-6)
        hi_list.append(sb[sj, 1] - sa[si, 0] + 1e-6)
    if hold_goal:
        # The candidate holds its goal from d + T on: bad while the other still meets it after.
        tau = _standing_tau(other, cand.goal)[0]
        if tau.size:
            margin = 2.0 * other.max_step_m / max(other.max_rate_mps, 1e-9)
            lo_list.append(np.array([-math.inf]))
            hi_list.append(np.array([float(tau.max()) - cand.duration + margin]))
    merged = _merge(
        np.concatenate(lo_list) if lo_list else _EMPTY,
        np.concatenate(hi_list) if hi_list else _EMPTY,
    )
    cand._cache[key] = (other, merged)
    return merged


# --- public API ------------------------------------------------------------------------------
def may_conflict(candidate: Placed, other: Placed | Standing, coarse_m: float = 0.25) -> bool:
    """A cheap, conservative test: False means the two footprints certainly never meet.

    The candidate is taken without its held goal (``hold_goal=False``). Uses the cached
    supersets of :func:`earliest_conflict_free_departure`; True calls for an exact check
    (:func:`first_conflict`).
    """
    if isinstance(other, Placed):
        bad = _pair_bad(candidate.motion, other.motion, False, coarse_m) + other.start_s
    else:
        bad = _standing_bad(candidate.motion, other, False)
    return bool(_inside(np.array([candidate.start_s]), bad)[0])


def first_conflict(
    candidate: Placed,
    committed: Sequence[Placed],
    standing: Sequence[Standing] = (),
    *,
    hold_goal: bool = True,
    spacing_m: float = 0.02,
) -> Conflict | None:
    """The earliest conflict of ``candidate`` with committed motions and standing footprints.

    Parameters
    ----------
    candidate : Placed
        The trajectory to check, placed at its departure time.
    committed : sequence of Placed
        Other AGVs' trajectories.
    standing : sequence of Standing
        Other AGVs' held poses.
    hold_goal : bool
        Also check the candidate standing at its goal from its arrival on (open-ended).
    spacing_m : float
        Largest displacement (m) of either footprint between time-aligned samples.
    """
    found = _first_conflicts(
        candidate.motion,
        candidate.start_s,
        committed,
        standing,
        hold_goal,
        spacing_m,
        stop_first=False,
    )
    return min(found, key=lambda c: c.time_s) if found else None


def _first_conflicts(
    cand: Motion,
    dep: float,
    committed: Sequence[Placed],
    standing: Sequence[Standing],
    hold_goal: bool,
    spacing_m: float,
    stop_first: bool,
    pairs: dict[int, _Pairs] | None = None,
) -> list[Conflict]:
    out: list[Conflict] = []
    end = math.inf if hold_goal else dep + cand.duration
    for k, other in enumerate(committed):
        if other.end_s < dep or other.start_s > end:
            continue
        pr = pairs.get(k) if pairs is not None else None
        if pr is None:
            pr = _pairs(cand, other, hold_goal)
            if pairs is not None:
                pairs[k] = pr
        t = _moving_conflict(cand, dep, pr, spacing_m)
        if t is not None:
            out.append(Conflict(t, other.owner, "moving"))
            if stop_first:
                return out
    for s in standing:
        if s.end_s < dep or s.start_s > end:
            continue
        tau, end_hit = _standing_tau(cand, s)
        tau = tau + dep
        tau = tau[(tau >= s.start_s) & (tau <= s.end_s)]
        times = list(tau[:1])
        if hold_goal and end_hit and max(s.start_s, dep + cand.duration) <= s.end_s:
            times.append(max(s.start_s, dep + cand.duration))
        if times:
            out.append(Conflict(float(min(times)), s.owner, "standing"))
            if stop_first:
                return out
    return out


def earliest_conflict_free_departure(
    candidate: Motion,
    committed: Sequence[Placed],
    standing: Sequence[Standing],
    earliest: float,
    latest: float,
    step: float = 0.5,
    *,
    hold_goal: bool = True,
    spacing_m: float = 0.02,
    coarse_m: float = 0.25,
    edge_s: float = 1.0,
) -> Departure:
    """The earliest departure in ``earliest + k·step ≤ latest`` free of conflicts.

    For each committed motion a superset of the departures that may meet it is computed once per
    pair of routes (coarse samples every ``coarse_m`` of motion, footprints grown to cover the
    motion between them; cached, shifted by the other's start) and for each standing footprint
    from the candidate's samples that meet it. The first departure on the grid outside all of them
    is checked exactly (time-aligned samples every ``spacing_m`` of footprint motion) and
    returned, and so are those inside a superset but within ``edge_s`` of one of its ends (where
    the superset is loose), in order; a departure that fails the exact check is skipped. The
    answer is never earlier than the true earliest and later only where a free gap lies deeper
    than ``edge_s`` inside a superset.

    Parameters
    ----------
    candidate : Motion
        The trip to place.
    committed, standing : sequences of Placed, Standing
        The other AGVs' reservations.
    earliest, latest : float
        Window of departure times (s); ``latest`` may equal ``earliest`` (a single check).
    step : float
        Spacing of the departures tried (s), positive.
    hold_goal : bool
        The candidate stands at its goal after arrival, open-ended (see :func:`first_conflict`).
    spacing_m, coarse_m : float
        Sample spacings (m of footprint motion) of the exact check and of the superset.
    edge_s : float
        Departures this close (s) to an end of a superset interval are checked exactly.

    Returns
    -------
    Departure
    """
    if not (math.isfinite(step) and step > 0.0):
        raise PlannerError(f"departure step must be positive, got {step}")
    if not (math.isfinite(earliest) and latest >= earliest):
        raise PlannerError(f"departure window [{earliest}, {latest}] is empty")
    n = math.floor((latest - earliest) / step + 1e-9) + 1
    deps: NDArray[np.float64] = earliest + step * np.arange(n, dtype=float)
    horizon_end = math.inf if hold_goal else latest + candidate.duration
    live = [c for c in committed if c.end_s >= earliest and c.start_s <= horizon_end]
    live_standing = [s for s in standing if s.end_s >= earliest and s.start_s <= horizon_end]
    pairs = {k: _pairs(candidate, c, hold_goal) for k, c in enumerate(live)}
    # Departures that may meet each committed motion (a superset) and each standing footprint.
    moving_bad = [
        (c.owner, _pair_bad(candidate, c.motion, hold_goal, coarse_m) + c.start_s) for c in live
    ]
    standing_bad = [(s.owner, _standing_bad(candidate, s, hold_goal)) for s in live_standing]
    rows = [(owner, _inside(deps, bad)) for owner, bad in (*moving_bad, *standing_bad)]
    blocked = np.zeros(n, dtype=bool)
    for _, row in rows[len(moving_bad) :]:
        blocked |= row
    # Inside the moving supersets, only departures near an edge (within the coarse margin) may
    # be free: check those exactly, skip the others.
    maybe = _merge(
        np.concatenate([b[:, 0] for _, b in moving_bad]) if moving_bad else _EMPTY,
        np.concatenate([b[:, 1] for _, b in moving_bad]) if moving_bad else _EMPTY,
    )
    blocked |= _deep_inside(deps, maybe, edge_s)
    found: list[tuple[int, Conflict]] = []
    checks = 0
    answer: int | None = None
    for k in np.flatnonzero(~blocked):
        dep = float(deps[k])
        checks += 1
        final = _first_conflicts(
            candidate, dep, live, live_standing, hold_goal, spacing_m, stop_first=True, pairs=pairs
        )
        if final:  # the sets above are sampled: a rare miss, keep searching
            found.append((int(k), final[0]))
            continue
        answer = int(k)
        break
    end = n if answer is None else answer
    kinds = ["moving"] * len(moving_bad) + ["standing"] * len(standing_bad)
    for (owner, row), kind in zip(rows, kinds, strict=True):
        if end and row[:end].any():
            first = int(np.argmax(row[:end]))
            found.append((first, Conflict(float(deps[first]), owner, kind)))
    seen: dict[str, Conflict] = {}
    for _, c in sorted(found, key=lambda kc: kc[0]):
        seen.setdefault(c.owner, c)
    departure = None if answer is None else float(deps[answer])
    return Departure(departure, float(earliest), tuple(seen.values()), checks)
