"""Passing positions along a lattice path and the time guess through them (stages 2-4 of
:mod:`planner.search.pipeline`): positions on the path (on the tangents next to the ends), the
forward-backward profile's times (slowed for the speed zones), the lead fix of the headings,
and the path positions added where the guess's spline bends beyond the steering limit or cuts
into an obstacle (:func:`insert_arc`, the paper's insertion idea with the collision-free
lattice path as the only candidate)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planner.geometry.zones import ZoneMap
from planner.search.corner_widening import widened_corners
from planner.search.lattice import LatticePath
from planner.timing.guess import base_samples
from planner.timing.leads import meet_headings
from planner.timing.profile import SpeedProfile, speed_profile
from planner.timing.settings import PlannerSettings, speed_limit
from planner.timing.trajectory import Trajectory
from planner.timing.zone_caps import path_caps, sample_caps, slowed_for_zones, zone_guess
from planner.vehicle.parameters import Vehicle


def path_positions(
    path: LatticePath, arcs: NDArray[np.float64], tangent_m: float = 0.0
) -> NDArray[np.float64]:
    """Positions (n, 2) of the path at arc lengths ``arcs`` (m).

    Within ``tangent_m`` of either end, on the tangent line there instead (the start heading
    ahead of the start, the arrival heading behind the goal): the spline leaves and arrives with
    zero curvature, and a path that turns at once (no room for a straight lead) is left a few
    centimetres for it.
    """
    a = np.asarray(arcs, dtype=float)
    x = np.interp(a, path.arc_m, path.poses[:, 0])
    y = np.interp(a, path.arc_m, path.poses[:, 1])
    if tangent_m > 0.0:
        total = path.length_m
        for end, dist in ((0, a), (-1, total - a)):
            near = (dist > 0.0) & (dist <= tangent_m + 1e-9)
            x0, y0, th = path.poses[end]
            sign = 1.0 if end == 0 else -1.0
            x[near] = x0 + sign * dist[near] * math.cos(th)
            y[near] = y0 + sign * dist[near] * math.sin(th)
    return np.column_stack([x, y])


def path_profile_time(
    path: LatticePath, vehicle: Vehicle, settings: PlannerSettings, zones: ZoneMap | None = None
) -> float:
    """Time (s) of the forward-backward speed profile along ``path`` (stage 3's, the zones'
    limits included): the path-velocity plan a route along this path should not be slower than."""
    caps = path_caps(path.poses, vehicle, zones) if zones else None
    if caps is not None and not np.any(np.isfinite(caps)):
        caps = None
    profile = speed_profile(
        path.arc_m, path.curvature, vehicle, speed_limit(vehicle, settings), caps
    )
    return float(profile.total_time_s)


def timed_points(
    path: LatticePath,
    arcs: NDArray[np.float64],
    vehicle: Vehicle,
    start_heading: float,
    goal_heading: float | None,
    settings: PlannerSettings,
    max_inserts: int = 6,
    tangent_m: float = 0.0,
    zones: ZoneMap | None = None,
    zone_profile: bool = True,
    room_m: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None,
    fixed_end_m: float = 1.5,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Passing positions with the lead positions fixed for the headings, the times guess, and
    the arc lengths of the positions on the path.

    With ``room_m`` (poses → radius, m), the interior positions farther than ``fixed_end_m``
    from the ends are first moved within that room to widen the corners
    (:func:`planner.search.corner_widening.widened_corners`).

    With ``zones``, the guess is the profile without them slowed by the factor of the profile
    that keeps to them, graded per interval (:func:`planner.timing.zone_caps.zone_guess`);
    with ``zone_profile`` False only where the spline's samples exceed their limits (slower
    and farther from the optimum, but a different spline: the fallback where the first finds
    no start). Either way, the intervals whose samples still exceed their limits are slowed.
    Passing positions are added where the zones bend the speed profile (:func:`with_zone_edges`).

    Where the spline of the guess bends tighter than 0.95 of the turning curvature (it cuts or
    overshoots the path's arcs between sparse positions), the path position nearest the bend is
    added, a few times at most: the steering limit holds at every speed there, so no time
    scaling could otherwise make the start point feasible.
    """
    v_lim = speed_limit(vehicle, settings)
    profile = speed_profile(path.arc_m, path.curvature, vehicle, v_lim)
    caps = path_caps(path.poses, vehicle, zones) if zones else None
    capped = None
    if zone_profile and caps is not None and np.any(np.isfinite(caps)):
        capped = speed_profile(path.arc_m, path.curvature, vehicle, v_lim, caps)
    # (the single-track model steers δ = L κ at low speed: the bound is δ_max / L, not tan)
    kappa_max = 0.95 * vehicle.max_steering_angle_rad / vehicle.wheelbase_m
    arcs = np.asarray(arcs, dtype=float)
    if capped is not None and caps is not None:
        arcs = with_zone_edges(arcs, profile, capped, tangent_m)

    def timed(arcs: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        durations = np.maximum(np.diff(profile.time_at(arcs)), 1e-3)
        if capped is not None:
            slow = np.maximum(np.diff(capped.time_at(arcs)), durations)
            durations = zone_guess(durations, slow)
        positions = path_positions(path, arcs, tangent_m)
        if room_m is not None:
            positions = widened_corners(path, arcs, positions, room_m, fixed_end_m)
        fixed = meet_headings(positions, durations, start_heading, goal_heading)
        if zones:
            samples = base_samples(durations.size, settings.samples_per_interval)
            traj = Trajectory.from_points(fixed, durations)
            limits = sample_caps(traj, samples, vehicle, zones, v_lim)
            slowed = slowed_for_zones(fixed, durations, samples, limits)
            if not np.array_equal(slowed, durations):
                durations = slowed
                fixed = meet_headings(positions, durations, start_heading, goal_heading)
        return fixed, durations

    for _ in range(max_inserts + 1):
        fixed, durations = timed(arcs)
        more = arcs
        for j, xy in _tight_bends(fixed, durations, kappa_max):
            # the bend's interval, on the arcs of this round (earlier inserts shift indices)
            k = int(np.searchsorted(more, arcs[j], side="right")) - 1
            grown = insert_arc(path, more, k, xy)
            more = grown if grown is not None else more
        if more.size == arcs.size:
            break
        arcs = more
    else:  # out of inserts: the positions and times of the last arcs
        fixed, durations = timed(arcs)
    return fixed, durations, arcs


def with_zone_edges(
    arcs: NDArray[np.float64],
    free: SpeedProfile,
    capped: SpeedProfile,
    tangent_m: float,
    min_gap_m: float = 0.8,
    ramp_m: float = 0.6,
    jump_mps2: float = 1.0,
    window_m: float = 0.3,
) -> NDArray[np.float64]:
    """``arcs`` with passing positions where the zones bend the speed profile (m).

    A cubic spline's acceleration is linear within an interval and continuous across the
    positions, so it changes fast only across short intervals: where the profile that keeps to
    the zones (``capped``) changes its acceleration by more than ``jump_mps2`` (its mean over
    ``window_m`` before and after; it starts braking for a zone, reaches a zone's limit, leaves
    it, meets the final braking), a spline with intervals of metres brakes early and
    accelerates late, and the minimum-time solve cannot make up for it (an optimum of fixed
    positions). Such a bend gets a passing position (the nearest one within ``min_gap_m`` is
    moved onto it) and one ``ramp_m`` before and after it. Only where the zones shape the
    profile (it differs from the one without them, ``free``, within 0.5 m): the bends of
    the free profile are the turns', where the seed is dense already. Not within
    ``tangent_m`` + ``min_gap_m`` of the ends (the leads).
    """
    s = capped.arc_m
    v2 = capped.speed_mps**2
    before = (v2 - np.interp(s - window_m, s, v2)) / (2.0 * window_m)
    after = (np.interp(s + window_m, s, v2) - v2) / (2.0 * window_m)
    jump = np.abs(after - before)
    bent = jump > jump_mps2
    slowed = capped.speed_mps < free.speed_mps - 1e-3
    # slowed anywhere within 0.5 m: the running count over the samples' arc lengths
    count = np.concatenate([[0], np.cumsum(slowed)])
    lo = np.searchsorted(s, s - 0.5, side="left")
    hi = np.searchsorted(s, s + 0.5, side="right")
    marks: list[float] = []
    idx = np.flatnonzero(bent & (count[hi] > count[lo]))
    if idx.size:
        for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
            marks.append(float(s[run[int(np.argmax(jump[run]))]]))
    first, last = tangent_m + min_gap_m, float(s[-1]) - tangent_m - min_gap_m
    out = [float(a) for a in np.asarray(arcs, dtype=float)]
    placed: list[float] = []
    for a in marks:
        if not first < a < last:
            continue
        k = int(np.argmin(np.abs(np.asarray(out) - a)))
        if abs(out[k] - a) >= min_gap_m:
            out.append(a)
        elif first < out[k] < last and out[k] not in placed:
            out[k] = a
        else:
            continue
        placed.append(a)
    for a in placed:
        for b in (a - ramp_m, a + ramp_m):
            if first < b < last and np.min(np.abs(np.asarray(out) - b)) >= 0.5 * ramp_m:
                out.append(b)
    return np.unique(np.asarray(out))


def insert_arc(
    path: LatticePath,
    arcs: NDArray[np.float64],
    interval: int,
    xy: NDArray[np.float64] | tuple[float, float],
    min_gap_m: float = 0.3,
) -> NDArray[np.float64] | None:
    """``arcs`` with the path position nearest ``xy`` within ``interval`` added (m of arc).

    Within the interval's stretch of the path only (a path that passes near itself has other
    samples as close); when that position is within ``min_gap_m`` of a passing position, the
    middles of the intervals next to that position instead. None when nothing can be added.
    """
    lo, hi = float(arcs[interval]), float(arcs[interval + 1])
    inside = np.flatnonzero((path.arc_m > lo) & (path.arc_m < hi))
    added: list[float] = []
    if inside.size:
        pos = path.poses[inside, :2]
        k = inside[int(np.argmin(np.hypot(pos[:, 0] - xy[0], pos[:, 1] - xy[1])))]
        s = float(path.arc_m[k])
        if min(s - lo, hi - s) >= min_gap_m:
            added = [s]
        else:
            near = interval if s - lo < hi - s else interval + 1
            added = [
                0.5 * (arcs[i] + arcs[i + 1])
                for i in (near - 1, near)
                if 0 <= i < arcs.size - 1 and arcs[i + 1] - arcs[i] > 2.0 * min_gap_m
            ]
    if not added:
        return None
    return np.sort(np.concatenate([arcs, added]))


def _tight_bends(
    points: NDArray[np.float64], durations: NDArray[np.float64], kappa_max: float
) -> list[tuple[int, NDArray[np.float64]]]:
    """(interval, position) of the sharpest sample of every stretch where the spline's
    |κ| > kappa_max."""
    traj = Trajectory.from_points(points, durations)
    t = traj.dense_times(0.05)
    vel, acc = traj.evaluate(t, 1), traj.evaluate(t, 2)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    kappa = np.abs(vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]) / np.maximum(speed, 1e-9) ** 3
    pos = traj.evaluate(t)
    travelled = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pos, axis=0).T))])
    inner = (travelled > 0.05) & (travelled < travelled[-1] - 0.05)
    over = np.flatnonzero(inner & (kappa > kappa_max))
    if over.size == 0:
        return []
    runs = np.split(over, np.flatnonzero(np.diff(over) > 1) + 1)
    out = []
    last = len(durations) - 1
    for r in runs:
        k = r[int(np.argmax(kappa[r]))]
        j = int(np.clip(np.searchsorted(traj.knot_times, t[k], side="right") - 1, 0, last))
        out.append((j, pos[k]))
    return out
