"""A curvature-continuous copy of a lattice path, for the bends a spline cannot follow.

The lattice path is made of straights and arcs: its curvature jumps where they meet. A cubic
spline through positions on it is curvature-continuous, so at a jump it overshoots on both
sides, and a rest-to-rest spline starts and stops straight (the lead fix makes its first and
last intervals straight lines). Where the path turns near the limit, at a junction of opposite
arcs or on an arc that runs into a dock with no room for a straight before it, the overshoot
exceeds the steering limit at every speed: no time scaling makes such a spline feasible.

:func:`eased_path` fits a path whose curvature is piecewise linear in arc length (clothoid
pieces), zero at both ends, within a curvature bound, to the lattice path's positions, with the
end poses kept: a regularised least-squares fit (Levenberg-Marquardt within bounds,
:mod:`planner.search.box_lm`) of the curvature at knots every ``knot_m``, plus the path
length. The fit trades closeness to the lattice path (which is collision-free) against the
curvature's rate of change; the result is collision-tested by the caller's test, and used only
where the lattice path's own timing fails.
A hand-written fit, because the libraries that fit clothoids (the G1/G2 Hermite solvers of the
Clothoids library) join two poses with three pieces and bound neither the curvature nor the
distance to an obstacle-free path.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planner.search.box_lm import box_least_squares
from planner.search.lattice_types import LatticePath

PathTest = Callable[[NDArray[np.float64], NDArray[np.float64]], bool]
"""Whether any pose (n, 3) with its curvature (n,) of a path collides."""

_SUBSTEPS = 5  # integration steps per knot interval
_END_WEIGHT = 100.0  # of the end pose's miss against the distance to the lattice path
_FIT_TOL = 1e-6  # the fit's relative tolerances (cost, step, gradient)


class _Fit:
    """Poses along the eased path and their derivatives in its knot curvatures and length.

    The curvature is linear between ``n + 1`` knots spread evenly over the length, integrated
    in ``substeps`` steps per knot interval: the heading exactly (trapezoid rule of a linear
    curvature), the positions with each step's middle heading (second order). Everything that
    does not depend on the unknowns (the interpolation and summation matrices) is built once.
    """

    def __init__(self, start: NDArray[np.float64], n: int, substeps: int) -> None:
        self.start, self.n, self.substeps = start, n, substeps
        m = n * substeps
        t = np.arange(m + 1) / substeps  # sub-step positions in knot intervals
        lo = np.minimum(t.astype(int), n - 1)
        frac = t - lo
        interp = np.zeros((m + 1, n + 1))
        interp[np.arange(m + 1), lo] = 1.0 - frac
        interp[np.arange(m + 1), lo + 1] += frac
        self.interp = interp  # curvature at the sub-steps = interp @ knots
        trap = np.vstack([np.zeros((1, n + 1)), np.cumsum(0.5 * (interp[1:] + interp[:-1]), 0)])
        # middle headings, per unit step: θ_mid = θ0 + ds · mid @ knots
        self.mid = trap[:-1] + 0.5 * (0.75 * interp[:-1] + 0.25 * interp[1:])
        self.trap = trap
        self.m = m

    def poses(
        self, kappa: NDArray[np.float64], length_m: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Poses (m+1, 3) and curvatures (m+1,) at the sub-steps."""
        ds = length_m / self.m
        th = self.start[2] + ds * (self.trap @ kappa)
        th_mid = self.start[2] + ds * (self.mid @ kappa)
        x = self.start[0] + np.concatenate([[0.0], np.cumsum(np.cos(th_mid)) * ds])
        y = self.start[1] + np.concatenate([[0.0], np.cumsum(np.sin(th_mid)) * ds])
        return np.column_stack([x, y, th]), self.interp @ kappa

    def jacobian(
        self, kappa: NDArray[np.float64], length_m: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """d(x, y) at the knots 1 .. n (each (n, n+2)) and dθ at the end ((n+2,)), by the knot
        curvatures and the length: the positions' derivatives summed per knot interval, then
        over the intervals (the fit needs no sub-step rows)."""
        n, s = self.n, self.substeps
        ds = length_m / self.m
        th_mid = self.start[2] + ds * (self.mid @ kappa)
        c, sn = np.cos(th_mid), np.sin(th_mid)
        dmid = np.hstack([ds * self.mid, (self.mid @ kappa)[:, None] / self.m])  # dθ_mid

        def per_knot(w: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.cumsum((w[:, None] * dmid).reshape(n, s, n + 2).sum(axis=1), axis=0)

        dx, dy = per_knot(-sn * ds), per_knot(c * ds)
        dx[:, -1] += np.cumsum(c.reshape(n, s).sum(axis=1)) / self.m
        dy[:, -1] += np.cumsum(sn.reshape(n, s).sum(axis=1)) / self.m
        dth = np.concatenate([ds * self.trap[-1], [(self.trap[-1] @ kappa) / self.m]])
        return dx, dy, dth


def turns_near_ends(path: LatticePath, within_m: float) -> bool:
    """Whether ``path`` turns within ``within_m`` of its start or of its goal (between them)."""
    near = (path.arc_m <= within_m) | (path.arc_m >= path.length_m - within_m)
    inner = near & (path.arc_m > 0.0) & (path.arc_m < path.length_m)
    return bool(np.any(np.abs(path.curvature[inner]) > 1e-9))


def eased_path(
    path: LatticePath,
    kappa_max: float,
    collides: PathTest | None = None,
    knot_m: float = 0.5,
    smoothness_m: tuple[float, ...] = (12.0, 3.0),
    end_tolerance_m: float = 0.01,
    window_m: float = 25.0,
) -> LatticePath | None:
    """The smoothest collision-free curvature-continuous path near ``path`` with its end poses,
    or None.

    On a path longer than three ``window_m``, only its ends are eased where it can be cut on a
    straight: from the start to the first straight sample ``window_m`` or more along, and from
    the last one ``window_m`` or more before the goal (a fit's cost grows with the square of its
    knots, and the bends a spline cannot follow are the docks'; the eased pieces leave and
    meet the straights at zero curvature, so the joins are curvature-continuous too). The
    whole path is fitted where it has no such straights or the ends' fits fail.

    Parameters
    ----------
    path : LatticePath
        The lattice path (its poses' headings unwrapped).
    kappa_max : float
        Bound on the eased path's |curvature| (1/m).
    collides : callable, optional
        Whether any eased pose (poses, curvatures) hits; a fit with a colliding pose is not
        returned.
    knot_m : float
        Spacing of the curvature knots (m).
    smoothness_m : tuple of float
        Weights of the curvature's rate of change against the distance to ``path``, as lengths
        (about the length of the curvature ramps the fit prefers), tried in turn: a smoother
        path strays farther from the lattice path, which is collision-free.
    end_tolerance_m : float
        Largest miss of the end pose (m, and in radians for the heading) accepted.
    """
    cuts = None
    if window_m > 0.0 and path.length_m > 3.0 * window_m:
        cuts = _straight_cuts(path, window_m)
    if cuts is not None:
        a, b = cuts
        ends = [
            eased_path(
                _piece(path, i, j), kappa_max, collides, knot_m, smoothness_m, end_tolerance_m, 0.0
            )
            for i, j in ((0, a), (b, path.poses.shape[0] - 1))
        ]
        if ends[0] is not None and ends[1] is not None:
            return _joined(ends[0], path, a, b, ends[1])
    for smoothness in smoothness_m:
        fit = _fitted(path, kappa_max, knot_m, smoothness)
        if fit is None:
            continue
        poses, k = fit
        goal = path.poses[-1]
        miss = float(np.hypot(poses[-1, 0] - goal[0], poses[-1, 1] - goal[1]))
        if miss > end_tolerance_m or abs(poses[-1, 2] - goal[2]) > end_tolerance_m:
            continue
        # the last millimetres of miss spread along the path, so that it ends on the goal pose
        share = np.linspace(0.0, 1.0, poses.shape[0])[:, None]
        poses = poses + share * (goal - poses[-1])[None, :]
        if collides is not None and collides(poses, k):
            continue
        return _eased(poses, k, path)
    return None


def _straight_cuts(path: LatticePath, window_m: float) -> tuple[int, int] | None:
    """Indices of the first straight sample ``window_m`` or more after the start and of the
    last one as far before the goal (straight: zero curvature on both sides), or None."""
    k = np.abs(path.curvature)
    straight = np.flatnonzero((k[1:-1] < 1e-9) & (k[:-2] < 1e-9) & (k[2:] < 1e-9)) + 1
    after = straight[path.arc_m[straight] >= window_m]
    before = straight[path.arc_m[straight] <= path.length_m - window_m]
    if after.size == 0 or before.size == 0 or after[0] >= before[-1]:
        return None
    return int(after[0]), int(before[-1])


def _piece(path: LatticePath, i: int, j: int) -> LatticePath:
    """Samples ``i`` .. ``j`` of ``path`` as a path of their own."""
    return LatticePath(
        poses=path.poses[i : j + 1],
        curvature=path.curvature[i : j + 1],
        arc_m=path.arc_m[i : j + 1] - path.arc_m[i],
        expansions=path.expansions,
        compute_time_s=path.compute_time_s,
    )


def _joined(head: LatticePath, path: LatticePath, a: int, b: int, tail: LatticePath) -> LatticePath:
    """The eased ``head`` (up to sample ``a``), ``path`` between ``a`` and ``b``, the eased
    ``tail`` (from ``b``): one path (the pieces end on the cut samples' poses)."""
    poses = np.vstack([head.poses, path.poses[a + 1 : b], tail.poses])
    kappa = np.concatenate([head.curvature, path.curvature[a + 1 : b], tail.curvature])
    return _eased(poses, kappa, path)


def _eased(
    poses: NDArray[np.float64], kappa: NDArray[np.float64], path: LatticePath
) -> LatticePath:
    """An eased path of ``poses`` and curvatures ``kappa`` (arc lengths summed over the poses),
    with the search figures of the lattice ``path`` it eases."""
    steps = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
    return LatticePath(
        poses=poses,
        curvature=kappa,
        arc_m=np.concatenate([[0.0], np.cumsum(steps)]),
        expansions=path.expansions,
        compute_time_s=path.compute_time_s,
        eased=True,
    )


def _fitted(
    path: LatticePath, kappa_max: float, knot_m: float, smoothness_m: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Poses (n, 3) and curvatures (n,) of the least-squares fit, or None if it failed."""
    total = path.length_m
    n = max(4, math.ceil(total / knot_m))
    s_knots = np.linspace(0.0, total, n + 1)
    start, goal = path.poses[0].astype(float), path.poses[-1].astype(float)
    ref = np.column_stack(
        [
            np.interp(s_knots, path.arc_m, path.poses[:, 0]),
            np.interp(s_knots, path.arc_m, path.poses[:, 1]),
        ]
    )
    # the lattice curvature averaged over each knot's neighbourhood: the start of the fit
    fine = np.linspace(0.0, total, n * _SUBSTEPS + 1)
    k_fine = np.interp(fine, path.arc_m, path.curvature)
    kernel = np.ones(_SUBSTEPS) / _SUBSTEPS
    k0 = np.interp(s_knots, fine, np.convolve(k_fine, kernel, mode="same"))
    bound = 0.999 * kappa_max
    x0 = np.concatenate([np.clip(k0[1:-1], -bound, bound), [total]])
    h = total / n
    fit = _Fit(start, n, _SUBSTEPS)
    knots = np.arange(1, n) * _SUBSTEPS
    # the unknowns v = (κ_1 .. κ_{n-1}, length); the knots κ = embed @ v (κ_0 = κ_n = 0)
    embed = np.zeros((n + 1, n))
    embed[np.arange(1, n), np.arange(n - 1)] = 1.0
    rate = smoothness_m * knot_m / h * np.diff(embed, axis=0)  # linear in v

    def split(v: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
        return np.concatenate([[0.0], v[:-1], [0.0]]), float(v[-1])

    def residuals(v: NDArray[np.float64]) -> NDArray[np.float64]:
        kappa, length = split(v)
        poses, _ = fit.poses(kappa, length)
        miss = (poses[knots, :2] - ref[1:-1]).ravel()  # at the same fractions of the length
        end = _END_WEIGHT * (poses[-1] - goal)
        return np.concatenate([miss, rate @ v, end])

    def jacobian(v: NDArray[np.float64]) -> NDArray[np.float64]:
        kappa, length = split(v)
        dx, dy, dth = fit.jacobian(kappa, length)
        cols = np.r_[1:n, n + 1]  # the free knots and the length
        miss = np.empty((2 * (n - 1), n))
        miss[0::2], miss[1::2] = dx[:-1, cols], dy[:-1, cols]  # knots 1 .. n-1
        end = _END_WEIGHT * np.vstack([dx[-1, cols], dy[-1, cols], dth[cols]])
        return np.vstack([miss, rate, end])

    lower = np.concatenate([np.full(n - 1, -kappa_max), [0.5 * total]])
    upper = np.concatenate([np.full(n - 1, kappa_max), [1.5 * total]])
    sol = box_least_squares(residuals, jacobian, x0, lower, upper, tol=_FIT_TOL)
    if not sol.success:
        return None
    kappa, length = split(sol.x)
    return fit.poses(kappa, length)
