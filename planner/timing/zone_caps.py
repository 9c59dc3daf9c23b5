"""The speed limit of speed zones along a trajectory, for the minimum-time NLP and the checks.

The NLP samples each interval at fixed shares of its time, so where a sample lies depends on the
interval times: its speed limit is a parameter of the solve, computed here from the trajectory
of the current times, and computed again after every solve (the dense check decides). Two
margins keep the optimum of one solve inside the zones' limits between its samples:

- a sample carries the lowest limit met anywhere between its two neighbouring samples, so the
  samples on both sides of a zone's edge hold the zone's limit (the speed is monotone across an
  edge the vehicle brakes for, so it stays below the limit in between);
- the footprint is grown by ``margin_m`` for this test (the samples move a little when the times
  change).

The dense check (:func:`planner.timing.feasibility.check_feasibility`) tests the exact footprint.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.geometry.collision import Footprint
from planner.geometry.zones import ZoneMap
from planner.timing.trajectory import Trajectory
from planner.vehicle.dynamics import DynamicsSamples, evaluate_dynamics
from planner.vehicle.parameters import Vehicle

#: Travel between the poses whose zone limits are looked up (m).
CAP_SPACING_M = 0.05
#: Growth of the footprint for the samples' limits (m). Route sums over 40 seeded pairs each of
#: the cell (empty, 500 kg) and the warehouse, the edges located to 5 mm: 0.05 m 0.8 / 0.7 /
#: 0.4 % slower than 0.01 m (the routes brake that much earlier for a zone), 0.02 m 0.5 / 0.3
#: / 0.0 %, 0.005 m and 0 as fast as 0.01 m.
CAP_MARGIN_M = 0.01
#: Where two neighbouring dense poses have different limits (a zone's edge lies between
#: them), the gap is split into this many steps, so the samples' limits hold from within
#: 5 mm of the edge, not from up to one spacing before it.
EDGE_STEPS = 10
#: Largest travel between the samples of a path's speed profile either side of a zone's edge
#: (m): see :func:`path_at_zone_edges`.
PATH_EDGE_STEP_M = 0.01


def trajectory_poses(
    traj: Trajectory, vehicle: Vehicle, times: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Poses (n, 3): CG x, y (m) and the body heading ψ (rad) at ``times`` (s), as the dense
    check tests them.

    ψ differs from the direction of motion by the sideslip, which in a tight bend at low speed
    turns the body enough to move its rear corners by a decimetre: with the direction of
    motion the samples' limits miss zones that the dense check then finds, again after every
    refinement. Where the dynamics refuse the times (the critical speed, on a start far from
    feasible) the direction of motion instead; at rest the direction of the acceleration (its
    opposite at the stop).
    """
    pos = traj.evaluate(times)
    try:
        dyn = evaluate_dynamics(traj, vehicle, times)
    except PlannerError:
        pass
    else:
        return np.column_stack([pos, np.where(np.isfinite(dyn.psi), dyn.psi, dyn.theta)])
    vel = traj.evaluate(times, 1)
    acc = traj.evaluate(times, 2)
    still = np.hypot(vel[:, 0], vel[:, 1]) < 1e-9
    sign = np.where(times > 0.5 * traj.total_time, -1.0, 1.0)[:, None]
    direction = np.where(still[:, None], sign * acc, vel)
    return np.column_stack([pos, np.arctan2(direction[:, 1], direction[:, 0])])


def zone_caps_at(
    zones: ZoneMap,
    vehicle: Vehicle,
    poses: NDArray[np.float64],
    grow_m: float = 0.0,
    lengthen_m: float = 0.0,
) -> NDArray[np.float64]:
    """Zone speed limit (m/s) at each pose (n, 3: x, y, heading), ``inf`` outside every zone.

    The footprint is grown by ``grow_m`` on every side and by ``lengthen_m`` more at the front
    and the rear (m), for margins.
    """
    fp = Footprint.of(vehicle)
    if lengthen_m:
        fp = replace(fp, front_m=fp.front_m + lengthen_m, rear_m=fp.rear_m + lengthen_m)
    return zones.caps(fp, poses, grow_m)


def path_caps(
    poses: NDArray[np.float64],
    vehicle: Vehicle,
    zones: ZoneMap,
    grow_m: float = CAP_MARGIN_M,
) -> NDArray[np.float64]:
    """The zone speed limit (m/s) at each pose (n, 3: x, y, path heading) of a path, for the
    time guess's profile, with the samples' margin ``grow_m`` (m).

    Not more: a route that passes a docked AGV at the clearance passes 0.085 m from the
    shipped dock boxes, and a wider margin would slow its guess there for nothing.
    """
    return zone_caps_at(zones, vehicle, poses, grow_m)


def path_at_zone_edges(
    arc_m: NDArray[np.float64],
    poses: NDArray[np.float64],
    curvature: NDArray[np.float64],
    vehicle: Vehicle,
    zones: ZoneMap,
    grow_m: float = CAP_MARGIN_M,
    step_m: float = PATH_EDGE_STEP_M,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """A path's samples (arc m, curvature 1/m) with more between the two either side of every
    change of the zones' limit, at most ``step_m`` apart, and the limit (m/s) at each (the
    footprint grown by ``grow_m``, at the path heading).

    A speed profile's limits hold at its samples, its acceleration constant in between: on a
    lattice path's samples (0.25 m apart) it would reach a zone's limit only at the first sample
    inside the zone, up to a sample's travel after the footprint has met the zone, at up to
    twice the limit (braking from the sample before). A new sample takes the curvature of the
    sample that ends its stretch (a lattice path's curvature is that of the motion arriving at
    a sample)."""
    caps = zone_caps_at(zones, vehicle, poses, grow_m)
    edges = np.flatnonzero(caps[1:] != caps[:-1])
    if edges.size == 0:
        return arc_m, curvature, caps
    gap = arc_m[edges + 1] - arc_m[edges]
    counts = np.maximum(np.ceil(gap / step_m).astype(np.intp), 1)
    # the k-th new sample of a gap split into c steps lies at share k / c of it (0 < k < c)
    extra = counts - 1
    at = np.repeat(edges, extra)
    k = np.arange(at.size) - np.repeat(np.cumsum(extra) - extra, extra) + 1
    share = k / np.repeat(counts, extra)
    unwrapped = np.column_stack([poses[:, :2], np.unwrap(poses[:, 2])])
    new = unwrapped[at] + share[:, None] * (unwrapped[at + 1] - unwrapped[at])
    new_caps = zone_caps_at(zones, vehicle, new, grow_m)
    arc = np.concatenate([arc_m, arc_m[at] + share * np.repeat(gap, extra)])
    order = np.argsort(arc, kind="stable")
    curv = np.concatenate([curvature, curvature[at + 1]])
    return arc[order], curv[order], np.concatenate([caps, new_caps])[order]


def sample_caps(
    traj: Trajectory,
    samples: NDArray[np.float64],
    vehicle: Vehicle,
    zones: ZoneMap,
    speed_limit_mps: float,
    spacing_m: float = CAP_SPACING_M,
    margin_m: float = CAP_MARGIN_M,
    edge_steps: int = EDGE_STEPS,
) -> NDArray[np.float64]:
    """The speed limit (m/s) of every NLP sample, shape (m, k) like ``samples``.

    ``samples`` (m, k) are the normalised sample positions of each interval of ``traj`` (the
    shares of its time); the limit is ``speed_limit_mps`` where no zone is near (see the module
    docstring for the margins).
    """
    m, k = samples.shape
    out = np.full((m, k), float(speed_limit_mps))
    if not zones:
        return out
    dense = traj.dense_times(spacing_m)
    caps = zone_caps_at(zones, vehicle, trajectory_poses(traj, vehicle, dense), margin_m)
    if not np.any(np.isfinite(caps)):
        return out
    dense, caps = _refined_at_edges(traj, vehicle, zones, dense, caps, margin_m, edge_steps)
    at = traj.knot_times[:m, None] + samples * traj.durations[:m, None]
    flat = at.ravel()
    order = np.argsort(flat, kind="stable")
    times = flat[order]
    n = times.size
    # lowest limit met between consecutive samples (the dense poses between them and one beyond)
    lo = np.clip(np.searchsorted(dense, times[:-1], side="left") - 1, 0, dense.size - 1)
    hi = np.clip(np.searchsorted(dense, times[1:], side="right") + 1, 1, dense.size)
    gaps = _range_mins(caps, lo, hi)
    per_sample = np.full(n, math.inf)
    if n > 1:
        per_sample[:-1] = gaps
        per_sample[1:] = np.minimum(per_sample[1:], gaps)
    else:
        per_sample[0] = caps.min()
    result = np.empty(n)
    result[order] = np.minimum(per_sample, speed_limit_mps)
    return result.reshape(m, k)


def _refined_at_edges(
    traj: Trajectory,
    vehicle: Vehicle,
    zones: ZoneMap,
    dense: NDArray[np.float64],
    caps: NDArray[np.float64],
    margin_m: float,
    steps: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``dense`` times and their ``caps`` with ``steps`` − 1 more poses between every two
    neighbours whose limits differ (a zone's edge lies between them): the samples' limits then
    hold from within the lookups' spacing / ``steps`` of the edge, not from up to one spacing
    before it."""
    edges = np.flatnonzero(caps[1:] != caps[:-1])
    if steps < 2 or edges.size == 0:
        return dense, caps
    share = np.arange(1, steps) / steps
    fine = (dense[edges, None] + (dense[edges + 1] - dense[edges])[:, None] * share).ravel()
    fine_caps = zone_caps_at(zones, vehicle, trajectory_poses(traj, vehicle, fine), margin_m)
    times = np.concatenate([dense, fine])
    order = np.argsort(times, kind="stable")
    return times[order], np.concatenate([caps, fine_caps])[order]


def _range_mins(
    values: NDArray[np.float64], lo: NDArray[np.intp], hi: NDArray[np.intp]
) -> NDArray[np.float64]:
    """min(values[lo[i]:hi[i]]) for every i (inf for an empty range), from a sparse table of
    the minima over windows of 2^k values: two lookups a range (a Python loop over the ranges
    cost 0.7 ms a call, the largest part of the samples' limits)."""
    out = np.full(lo.size, math.inf)
    span = hi - lo
    some = span > 0
    if not np.any(some) or values.size == 0:
        return out
    levels = [values]
    while 2 ** len(levels) <= int(span.max()):
        prev, half = levels[-1], 2 ** (len(levels) - 1)
        levels.append(np.minimum(prev[:-half], prev[half:]))
    a, width = lo[some], span[some]
    k = np.floor(np.log2(width)).astype(np.intp)
    reach = a + width - (1 << k)
    mins = np.empty(a.size)
    for level in np.unique(k):
        at = k == level
        table = levels[level]
        mins[at] = np.minimum(table[a[at]], table[reach[at]])
    out[some] = mins
    return out


def zones_met(
    traj: Trajectory, vehicle: Vehicle, zones: ZoneMap, spacing_m: float = 0.01
) -> list[str]:
    """Names of the zones the footprint touches along ``traj`` (sampled every ``spacing_m`` of
    travel, body heading ψ), in order of first contact."""
    if not zones:
        return []
    from planner.geometry.collision import trajectory_poses as body_poses

    _, poses = body_poses(traj, vehicle, spacing_m)
    return zones.met(Footprint.of(vehicle), poses)


def slowed_for_zones(
    points: NDArray[np.float64],
    durations: NDArray[np.float64],
    samples: NDArray[np.float64],
    caps: NDArray[np.float64],
    ratio: float = 1.25,
    rounds: int = 4,
) -> NDArray[np.float64]:
    """Interval times slowed where the samples exceed their speed limits ``caps`` (m, k).

    Each interval is slowed by the factor its fastest sample needs, and its neighbours by at
    least that factor over ``ratio`` per interval (a spline through times that jump swings off
    its positions): a start the minimum-time solve can speed up from, rather than one slowed
    uniformly (the rest of the route would crawl). Repeated ``rounds`` times, as slowing an
    interval changes the spline's speeds nearby.
    """
    t = np.asarray(durations, dtype=float).copy()
    m = t.size
    for _ in range(rounds):
        traj = Trajectory.from_points(points, t)
        at = traj.knot_times[:m, None] + samples * t[:, None]
        speed = np.hypot(*traj.evaluate(at.ravel(), 1).T).reshape(m, -1)
        need = np.max(speed / caps, axis=1)
        if np.all(need <= 1.0):
            break
        t = t * graded(need, ratio)
    return t


def graded(factor: NDArray[np.float64], ratio: float) -> NDArray[np.float64]:
    """Slow-down factors (m,), at least 1 and ``factor``, that change by at most ``ratio``
    from one interval to the next (a spline through times that jump swings off its
    positions)."""
    out = np.maximum(np.asarray(factor, dtype=float), 1.0)
    for j in range(1, out.size):
        out[j] = max(out[j], out[j - 1] / ratio)
    for j in range(out.size - 2, -1, -1):
        out[j] = max(out[j], out[j + 1] / ratio)
    return out


def zone_guess(
    free: NDArray[np.float64], capped: NDArray[np.float64], ratio: float = 1.25
) -> NDArray[np.float64]:
    """Interval times (m,) of the time guess with speed zones.

    ``free`` are the times of the speed profile without the zones, ``capped`` those of the
    profile that keeps to them (each at least ``free``): the free times slowed by the capped
    profile's factor, graded by ``ratio`` per interval (:func:`graded`), so the spline slows
    where and as much as the zones ask without the jumps in time a capped profile has at a
    zone's edge.
    """
    return np.asarray(free, dtype=float) * graded(np.asarray(capped) / np.asarray(free), ratio)


def zone_limits_along(
    samples: DynamicsSamples, vehicle: Vehicle, zones: ZoneMap
) -> NDArray[np.float64]:
    """The zones' speed limit (m/s) at every dynamics sample (body heading ψ), ``inf`` outside."""
    psi = np.where(np.isfinite(samples.psi), samples.psi, samples.theta)
    return zone_caps_at(zones, vehicle, np.column_stack([samples.x, samples.y, psi]))
